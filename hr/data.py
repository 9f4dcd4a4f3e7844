"""OGBench datasets: shard folders, validation, compact form, oracle reps, device arrays, rotation.

Implements docs/data.md:

- a dataset is a folder of ``.npz`` shards, each with a ``-val.npz`` twin; shards are used in
  sorted order (natural order, so ``...-999`` comes before ``...-1000``);
- *compact form*: ``valids = 1 - terminals`` and ``terminals`` marks the last two rows of each
  episode, so the successor of valid row ``i`` is ``i + 1`` (as ``ogbench.load_dataset`` does);
- *oracle reps* for ``oraclerep`` tasks (:class:`hr.tasks.Task`), computed as ``ogbench.relabel_utils.add_oracle_reps``
  does: cube positions ``(xyz - [0.425, 0, 0]) * 10`` for ``cube``, button states for ``puzzle``,
  ``qpos[:, :2]`` for ``*maze``;
- actions clipped to ``[-1 + 1e-5, 1 - 1e-5]`` after loading;
- training keeps one shard on the device and replaces it with the next every
  ``replace_interval`` gradient steps, cycling in sorted order (:class:`ShardRotator`).

Every problem with a file raises :class:`DatasetError` naming the file and what is wrong.
Nothing here writes to a dataset folder.
"""

from __future__ import annotations

import functools
import hashlib
import re
import threading
import time
import zipfile
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import flax.struct
import jax
import numpy as np

from hr.envs.ogbench_envs import env_dims, make_env
from hr.tasks import Task

__all__ = [
    "ACTION_CLIP",
    "DatasetError",
    "DeviceDataset",
    "ShardRotator",
    "shard_paths",
    "val_path",
    "read_shard",
    "inspect_shard",
    "load_shard",
    "compact",
    "oracle_reps",
    "final_indices",
    "to_device",
    "from_episodes",
]

ACTION_CLIP = 1.0 - 1e-5
REQUIRED_KEYS = ("observations", "actions", "terminals")
# Layout of manipulation qpos (OGBench): 14 arm/gripper entries, then 7 per cube (xyz + quat).
_QPOS_OBJ_START = 14
_QPOS_CUBE_LEN = 7
_XYZ_CENTER = np.array([0.425, 0.0, 0.0], dtype=np.float64)
_XYZ_SCALER = 10.0


class DatasetError(ValueError):
    """A dataset file or folder is missing, corrupt or inconsistent. The message names it."""


# --------------------------------------------------------------------------------------------
# Folders


def _natural_key(path: Path):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def val_path(train_path: str | Path) -> Path:
    """The validation twin of a train shard (OGBench: ``name.npz`` -> ``name-val.npz``)."""
    p = Path(train_path)
    return p.with_name(p.name[: -len(".npz")] + "-val.npz")


def shard_paths(
    folder: str | Path, num_shards: int | None = None, split: str = "train"
) -> list[Path]:
    """Sorted shard files of a dataset folder; the first ``num_shards`` when given.

    ``split='train'`` lists the ``.npz`` files that are not ``-val.npz``; ``split='val'`` lists
    their validation twins (each must exist). ``num_shards = 1, 10, 100, 1000`` are the paper's
    1M / 10M / 100M / 1B datasets.
    """
    folder = Path(folder)
    if not folder.exists():
        raise DatasetError(f"{folder}: dataset folder does not exist")
    if not folder.is_dir():
        raise DatasetError(f"{folder}: not a folder (give the folder that holds the shards)")
    if split not in ("train", "val"):
        raise DatasetError(f"split must be 'train' or 'val', got {split!r}")
    train = sorted(
        (p for p in folder.glob("*.npz") if not p.name.endswith("-val.npz") and p.is_file()),
        key=_natural_key,
    )
    if not train:
        raise DatasetError(f"{folder}: no shards (no '*.npz' files other than '-val.npz' twins)")
    if num_shards is not None:
        if num_shards < 1:
            raise DatasetError(f"num_shards must be at least 1, got {num_shards}")
        if num_shards > len(train):
            raise DatasetError(
                f"{folder}: asked for the first {num_shards} shards but the folder holds "
                f"only {len(train)}"
            )
        train = train[:num_shards]
    if split == "train":
        return train
    vals = [val_path(p) for p in train]
    missing = [p for p in vals if not p.is_file()]
    if missing:
        raise DatasetError(f"{missing[0]}: validation twin of {missing[0].name} is missing")
    return vals


# What reading a damaged ``.npz`` raises (a truncated member, a bad zip, a short array).
CORRUPT_NPZ = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError)


def _corrupt(path: Path, e: Exception) -> DatasetError:
    """The error for a shard that reading found damaged (``e``: one of :data:`CORRUPT_NPZ`)."""
    return DatasetError(f"{path}: truncated or corrupt file ({type(e).__name__}: {e})")


def content_digest(paths: Sequence[str | Path]) -> str:
    """SHA-256 of the arrays of these shard files, in the order given: each array's name,
    dtype, shape and bytes, the arrays of a file in sorted name order. It names a dataset by
    what it holds, not by its files' bytes (an ``.npz`` records when it was written), so the
    same data regenerated on another machine or day has the same digest, and different data
    a different one."""
    h = hashlib.sha256()
    for path in map(Path, paths):
        try:
            with np.load(path, allow_pickle=False) as f:
                for k in sorted(f.files):
                    a = np.ascontiguousarray(f[k])
                    h.update(f"{k}|{a.dtype.str}|{a.shape}|".encode())
                    h.update(a.tobytes())
        except CORRUPT_NPZ as e:
            raise _corrupt(path, e) from e
    return h.hexdigest()


# --------------------------------------------------------------------------------------------
# One shard


def _needs(task: Task | None) -> tuple[str, ...]:
    """Extra keys a task needs for its goal reps or single-task rewards (read only those:
    decompression costs)."""
    if task is None:
        return ()
    if task.singletask:
        return ("qpos", "button_states") if task.domain == "puzzle" else ("qpos",)
    return (task.state_key,) if task.oraclerep else ()


def read_shard(
    path: str | Path,
    keys: Sequence[str] | None = None,
    task: Task | None = None,
    optional: Sequence[str] = (),
) -> dict[str, np.ndarray]:
    """Read and validate one shard file; returns the raw arrays (OGBench file layout).

    ``keys``: arrays to read besides the required ones and what ``task``'s oracle reps
    need; ``optional``: arrays read only if the file has them. Checks, each raising
    :class:`DatasetError` naming the file: file exists and is a readable, complete ``.npz``;
    required keys present; array ranks; equal lengths; at least one row; the last row
    terminal; finite floats; and, when ``task`` is given, observation / action /
    qpos widths equal to the environment's.
    """
    path = Path(path)
    _open_npz(path).close()  # a clear message for a missing, truncated or non-zip file
    wanted = list(dict.fromkeys([*REQUIRED_KEYS, *(keys or ()), *_needs(task)]))
    arrays: dict[str, np.ndarray] = {}
    try:
        with np.load(path, allow_pickle=False) as f:
            present = set(f.files)
            wanted += [k for k in optional if k in present and k not in wanted]
            for k in wanted:
                if k not in present:
                    raise DatasetError(
                        f"{path}: missing key '{k}' (has: {', '.join(sorted(present)) or 'none'})"
                    )
                arrays[k] = f[k]
    except DatasetError:
        raise
    except CORRUPT_NPZ as e:
        raise _corrupt(path, e) from e
    _validate(path, arrays, task)
    return arrays


def _check_shapes(path: Path, shapes: dict[str, tuple], task: Task | None) -> int:
    """Ranks, equal lengths, at least one row and (given ``task``) the widths the
    environment has; returns the number of rows."""
    for k, nd in (("observations", 2), ("actions", 2), ("terminals", 1)):
        if len(shapes[k]) != nd:
            raise DatasetError(f"{path}: '{k}' must have rank {nd}, got shape {shapes[k]}")
    lengths = {k: (s[0] if len(s) else None) for k, s in shapes.items()}
    if len(set(lengths.values())) != 1:
        desc = ", ".join(f"{k}={v}" for k, v in lengths.items())
        raise DatasetError(f"{path}: array lengths disagree ({desc})")
    n = lengths["observations"]
    if n == 0:
        raise DatasetError(f"{path}: the shard has no rows")
    if task is not None:
        ob_dim, act_dim = env_dims(task)
        if shapes["observations"][1] != ob_dim:
            raise DatasetError(
                f"{path}: observations have {shapes['observations'][1]} columns but "
                f"{task.env_name} observations have {ob_dim} (is this a {task.dataset_name} file?)"
            )
        if shapes["actions"][1] != act_dim:
            raise DatasetError(
                f"{path}: actions have {shapes['actions'][1]} columns but {task.env_name} "
                f"actions have {act_dim}"
            )
        if "qpos" in shapes and task.domain == "cube":
            need = _QPOS_OBJ_START + _QPOS_CUBE_LEN * task.num_cubes
            if len(shapes["qpos"]) != 2 or shapes["qpos"][1] != need:
                raise DatasetError(
                    f"{path}: qpos has shape {shapes['qpos']}, {task.env_name} has {need} columns"
                )
    return n


def _validate(path: Path, a: dict[str, np.ndarray], task: Task | None) -> None:
    _check_shapes(path, {k: v.shape for k, v in a.items()}, task)
    term = a["terminals"]
    if not term[-1]:
        raise DatasetError(
            f"{path}: the last row is not terminal (terminals[-1] = {term[-1]}); "
            "the file holds a cut-off episode"
        )
    for k, v in a.items():
        if np.issubdtype(v.dtype, np.floating) and not np.isfinite(v).all():
            bad = tuple(int(j) for j in np.argwhere(~np.isfinite(v))[0])
            raise DatasetError(f"{path}: non-finite value in '{k}' at index {bad}")


def _open_npz(path: Path) -> zipfile.ZipFile:
    if not path.is_file():
        raise DatasetError(f"{path}: shard file does not exist")
    try:
        return zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        size = path.stat().st_size
        raise DatasetError(f"{path}: truncated or corrupt file (not a complete .npz archive: "
                           f"{size} bytes with no zip directory)") from None
    except OSError as e:
        raise DatasetError(f"{path}: cannot be read ({e})") from None


def inspect_shard(
    path: str | Path, task: Task | None = None, keys: Sequence[str] = ()
) -> int:
    """Check one shard file from its headers alone (no array is decompressed) and return its
    number of rows: a complete ``.npz`` archive, the required keys (and ``keys``, and what
    ``task`` needs) present, ranks and lengths that agree, widths equal to the
    environment's. Cheap enough to run on every shard of a dataset before training; what
    only the values show (non-finite entries, a cut-off last episode) :func:`read_shard`
    finds when the shard is loaded. Raises :class:`DatasetError` naming the file."""
    path = Path(path)
    wanted = list(dict.fromkeys([*REQUIRED_KEYS, *keys, *_needs(task)]))
    shapes = {}
    with _open_npz(path) as z:
        present = {n[: -len(".npy")] for n in z.namelist() if n.endswith(".npy")}
        for k in wanted:
            if k not in present:
                raise DatasetError(
                    f"{path}: missing key '{k}' (has: {', '.join(sorted(present)) or 'none'})"
                )
            try:
                with z.open(f"{k}.npy") as m:
                    version = np.lib.format.read_magic(m)
                    read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                            else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read(m)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as e:
                raise DatasetError(f"{path}: array '{k}' is corrupt ({type(e).__name__}: {e})") from e
            if dtype.hasobject:
                raise DatasetError(f"{path}: array '{k}' holds Python objects, not numbers")
            shapes[k] = shape
    return _check_shapes(path, shapes, task)


def oracle_reps(task: Task, arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Oracle goal representation of every row, as OGBench's ``add_oracle_reps`` computes it.

    cube: ``(cube xyz - [0.425, 0, 0]) * 10`` for every cube, flattened; puzzle: button states;
    maze: ``qpos[:, :2]``. float32 ``[N, goal_dim]``.
    """
    if task.navigation:
        reps = arrays["qpos"][:, :2]
    elif task.domain == "cube":
        k = task.num_cubes
        qpos = arrays["qpos"]
        cols = [_QPOS_OBJ_START + i * _QPOS_CUBE_LEN + j for i in range(k) for j in range(3)]
        xyz = qpos[:, cols].reshape(-1, k, 3).astype(np.float64)
        reps = ((xyz - _XYZ_CENTER) * _XYZ_SCALER).reshape(-1, k * 3)
    else:  # puzzle
        reps = arrays["button_states"]
    return np.asarray(reps, dtype=np.float32)


def compact(terminals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(terminals, valids)`` of the compact form (docs/data.md, ``ogbench.load_dataset``).

    ``valids = 1 - terminals``; the new ``terminals`` is 1 on the last two rows of each episode
    (the last valid row and the invalid row after it). float32, like OGBench.
    """
    t = np.asarray(terminals, dtype=np.float32)
    valids = 1.0 - t
    shifted = np.concatenate([t[1:], np.ones(1, np.float32)])
    return np.minimum(t + shifted, 1.0).astype(np.float32), valids.astype(np.float32)


@functools.cache
def _relabel_env(task: Task):
    """The single-task env whose fixed task labels a shard's rewards (made once per task) and
    a lock: ``relabel_dataset`` resets it, and shards are prepared in a worker thread."""
    return make_env(task), threading.Lock()


def load_shard(
    path: str | Path,
    task: Task | None = None,
    *,
    compact_form: bool = True,
    clip_actions: bool = True,
    add_oracle_reps: bool | None = None,
    add_info: bool = False,
    env=None,
) -> dict[str, np.ndarray]:
    """Read, validate and prepare one shard on the host (NumPy arrays).

    Returns ``observations``, ``actions`` (clipped to ``±(1 - 1e-5)``), ``terminals`` and, in the
    compact form, ``valids``; otherwise ``next_observations`` with the invalid rows dropped, as
    ``ogbench.load_dataset(compact_dataset=False)`` does. ``oracle_reps`` is added for
    an ``oraclerep`` task (``add_oracle_reps=None``) or on request. ``add_info`` keeps
    ``qpos`` / ``qvel`` / ``button_states`` when the file has them.

    A single-task ``task`` adds ``rewards`` and ``masks`` of its fixed task, computed by
    OGBench's own ``relabel_dataset`` on the evaluation env (``env``, made when not given), as
    ``ogbench.make_env_and_datasets`` does.
    """
    if add_oracle_reps is None:
        add_oracle_reps = task is not None and task.oraclerep
    if add_oracle_reps and task is None:
        raise DatasetError("oracle reps need the task (e.g. Task.parse('cube-double'))")
    keys: list[str] = []
    if add_oracle_reps:
        keys.append(task.state_key)
    optional = ("qpos", "qvel", "button_states") if add_info else ()
    raw = read_shard(path, keys=keys, task=task, optional=optional)

    out: dict[str, np.ndarray] = {
        "observations": raw["observations"].astype(np.float32, copy=False),
        "actions": raw["actions"].astype(np.float32, copy=False),
    }
    if clip_actions:
        np.clip(out["actions"], -ACTION_CLIP, ACTION_CLIP, out=out["actions"])
    if add_oracle_reps:
        out["oracle_reps"] = oracle_reps(task, raw)
    if add_info:
        for k in ("qpos", "qvel", "button_states"):
            if k in raw:
                out[k] = raw[k]
    if task is not None and task.singletask:
        from ogbench.relabel_utils import relabel_dataset  # seconds to import: single-task shards only

        info = {k: raw[k] for k in ("qpos", "button_states") if k in raw}
        if env is not None:
            relabel_dataset(task.dataset_name, env, info)  # the name only selects the domain
        else:  # one env per task and process: a shard rotation would otherwise make one per shard
            env, lock = _relabel_env(task)
            with lock:
                relabel_dataset(task.dataset_name, env, info)
        out["rewards"], out["masks"] = info["rewards"], info["masks"]
    if compact_form:
        out["terminals"], out["valids"] = compact(raw["terminals"])
    else:
        term = raw["terminals"].astype(np.float32)
        keep = term == 0
        next_keep = np.concatenate([[False], keep[:-1]])
        new_term = np.concatenate([term[1:], [1.0]]).astype(np.float32)
        result = {k: v[keep] for k, v in out.items()}
        result["next_observations"] = out["observations"][next_keep]
        result["terminals"] = new_term[keep]
        out = result
    return out


# --------------------------------------------------------------------------------------------
# Device form


@flax.struct.dataclass
class DeviceDataset:
    """One shard in compact form as device arrays: the sampler's input (hr.sampling).

    ``goal_reps`` is ``oracle_reps`` when the dataset has them, else the very same buffer as
    ``observations`` (no copy). ``final_idx[i]`` is final(i) of docs/goals-and-targets.md: the first row
    ``>= i`` whose compact terminal is 1, i.e. the last valid row of i's episode. ``valid_idx``
    lists the valid rows so a uniform valid row is one gather. Shards of equal size give equal
    shapes, so a jitted update does not retrace when the rotator swaps them.
    """

    observations: jax.Array  # [N, obs_dim] float32
    actions: jax.Array  # [N, act_dim] float32
    terminals: jax.Array  # [N] float32, compact
    valids: jax.Array  # [N] float32
    goal_reps: jax.Array  # [N, goal_dim] float32
    final_idx: jax.Array  # [N] int32
    valid_idx: jax.Array  # [num_valid] int32
    # Single-task shards only: OGBench's per-row reward of the fixed task
    # (``relabel_dataset``: ``#parts at target - K``, of the row's own state) and
    # ``mask = 1 - success``; None for goal-conditioned data (hr.sampling.sample_reward_*).
    rewards: jax.Array | None = None  # [N] float32
    masks: jax.Array | None = None  # [N] float32

    @property
    def size(self) -> int:
        return int(self.observations.shape[0])

    @property
    def num_valid(self) -> int:
        return int(self.valid_idx.shape[0])


def final_indices(compact_terminals: np.ndarray) -> np.ndarray:
    """final(i) for every row: the first ``j >= i`` with ``terminals[j] == 1`` (int32)."""
    ends = np.flatnonzero(np.asarray(compact_terminals) > 0)
    if len(ends) == 0 or ends[-1] != len(compact_terminals) - 1:
        raise DatasetError("compact terminals must end with a terminal row")
    return ends[np.searchsorted(ends, np.arange(len(compact_terminals)))].astype(np.int32)


def to_device(arrays: dict[str, np.ndarray], device=None) -> DeviceDataset:
    """Compact host arrays (from :func:`load_shard`) -> :class:`DeviceDataset` on ``device``.

    Blocks until the copies are done, so the result is ready to use (the rotator relies on it).
    """
    if "valids" not in arrays:
        raise DatasetError("to_device needs the compact form (load_shard(..., compact_form=True))")
    valids = np.asarray(arrays["valids"])
    valid_idx = np.flatnonzero(valids > 0).astype(np.int32)
    if len(valid_idx) == 0:
        raise DatasetError("the dataset has no valid rows (every episode has a single row)")
    host = {
        "observations": arrays["observations"],
        "actions": arrays["actions"],
        "terminals": arrays["terminals"],
        "valids": valids,
        "final_idx": final_indices(arrays["terminals"]),
        "valid_idx": valid_idx,
    }
    if "oracle_reps" in arrays:
        host["goal_reps"] = arrays["oracle_reps"]
    for k in ("rewards", "masks"):
        if k in arrays:
            host[k] = np.asarray(arrays[k], np.float32)
    dev = jax.device_put(host, device)
    goal = dev.pop("goal_reps", dev["observations"])
    ds = DeviceDataset(goal_reps=goal, **dev)
    jax.block_until_ready(ds)
    return ds


def from_episodes(
    observations: np.ndarray,
    terminals: np.ndarray,
    actions: np.ndarray | None = None,
    goal_reps: np.ndarray | None = None,
    rewards: np.ndarray | None = None,
    masks: np.ndarray | None = None,
) -> DeviceDataset:
    """A :class:`DeviceDataset` from raw arrays in the file layout (for tests and toy data).

    ``terminals`` is the file's (1 on the last row of every episode); ``actions`` default to 0;
    ``rewards`` / ``masks``: per-row single-task rewards and masks (both or neither).
    """
    observations = np.asarray(observations, np.float32)
    if observations.ndim == 1:
        observations = observations[:, None]
    if actions is None:
        actions = np.zeros((len(observations), 1), np.float32)
    t, v = compact(np.asarray(terminals))
    arrays = {"observations": observations, "actions": np.asarray(actions, np.float32),
              "terminals": t, "valids": v}
    if goal_reps is not None:
        g = np.asarray(goal_reps, np.float32)
        arrays["oracle_reps"] = g[:, None] if g.ndim == 1 else g
    if (rewards is None) != (masks is None):
        raise DatasetError("give both rewards and masks, or neither")
    if rewards is not None:
        arrays["rewards"], arrays["masks"] = np.asarray(rewards), np.asarray(masks)
    return to_device(arrays)


# --------------------------------------------------------------------------------------------
# Rotation


class ShardRotator:
    """Cycle through shards during training; the next one is prepared in a background thread.

    Every ``replace_interval`` gradient steps (docs/data.md: 1000 for cube/puzzle, 4000 for
    humanoidmaze) the next shard in sorted order replaces the current one, wrapping around. The
    following shard is read, validated, prepared and copied to the device by a worker thread
    while training runs, so :meth:`maybe_swap` is a pointer change, unless the prefetch is not
    finished yet: then it waits, and the wait is recorded in :attr:`stall_seconds`.

    Two shards live on the device at a time (current and next). ``replace_interval=0`` or a
    single shard means no rotation.

    Usage::

        with ShardRotator(shard_paths(folder, k), Task.parse("puzzle-4x5"), 1000) as rot:
            for step in range(num_steps):
                data = rot.maybe_swap(step)
                state, info = update(state, data, key)
    """

    def __init__(
        self,
        paths: Sequence[str | Path],
        task: Task | None = None,
        replace_interval: int = 1000,
        *,
        prepare: Callable[[Path], Any] | None = None,
        start: int = 0,
        **load_kwargs,
    ):
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise DatasetError("ShardRotator needs at least one shard")
        if replace_interval < 0:
            raise DatasetError(f"replace_interval must be >= 0, got {replace_interval}")
        self.replace_interval = int(replace_interval)
        self._prepare = prepare or (
            lambda p: to_device(load_shard(p, task, **load_kwargs))
        )
        self.index = start % len(self.paths)
        self.current = self._prepare(self.paths[self.index])
        self.swaps = 0
        self.stall_seconds: list[float] = []
        self._lock = threading.Lock()
        self._rotates = self.replace_interval > 0 and len(self.paths) > 1
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="hr-shard") if self._rotates else None
        self._next: Future | None = self._submit(self.index + 1)
        self._period = 0  # index of the replace interval the current shard belongs to

    @property
    def current_path(self) -> Path:
        return self.paths[self.index]

    def _submit(self, index: int) -> Future | None:
        if not self._rotates:
            return None
        return self._pool.submit(self._prepare, self.paths[index % len(self.paths)])

    def maybe_swap(self, step: int):
        """The dataset for gradient step ``step`` (0-based, steps done so far).

        Swaps once when ``step`` enters a new multiple of ``replace_interval`` (step ``k *
        interval`` for a per-step loop). A fused loop that runs ``K`` steps per call passes the
        step count at each call; the swap then lands on the first call at or after each
        multiple. Calling again with the same step does not swap twice.
        """
        if not self._rotates:
            return self.current
        period = step // self.replace_interval
        if period <= self._period:
            return self.current
        self._period = period
        return self.swap()

    def swap(self):
        """Replace the current shard by the prefetched next one now; start the one after."""
        if not self._rotates:
            return self.current
        with self._lock:
            t0 = time.perf_counter()
            nxt = self._next.result()  # re-raises a DatasetError from the worker thread here
            self.stall_seconds.append(time.perf_counter() - t0)
            self.current = nxt
            self.index = (self.index + 1) % len(self.paths)
            self.swaps += 1
            self._next = self._submit(self.index + 1)
        return self.current

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._rotates = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
