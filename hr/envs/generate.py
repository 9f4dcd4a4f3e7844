"""Generate OGBench play / navigate datasets with OGBench's scripted oracles (docs/data.md).

The files are OGBench's own format (docs/data.md): each shard ``<dataset>-NNNN.npz`` holds
``episodes_per_shard`` episodes and its twin ``<dataset>-NNNN-val.npz`` holds
``val_episodes`` more, written with ``numpy.savez_compressed``; ``ogbench.load_dataset`` and
``ogbench.make_env_and_datasets(..., dataset_path=...)`` read them unchanged.

- Manipulation (``cube-*``, ``puzzle-*``): ``gymnasium.make(env, terminate_at_goal=False,
  mode='data_collection', max_episode_steps=L)``; plan oracles with ``noise=0.1``,
  ``noise_smoothing=0.5`` (``gripper_always_closed=True`` for buttons); a new random target
  when the oracle is done; per-episode ``p_stack`` ranges of docs/data.md.
- Navigation (``pointmaze-*``, ``navigate``): random free start cell, random vertex goal cell; the
  action is the unit vector towards ``get_oracle_subgoal`` plus Gaussian noise 0.2; a new vertex
  goal on success. Ant and humanoid mazes need OGBench's learned expert and are refused.

Shard ``i`` is seeded from ``SeedSequence([seed, i])`` (both the env's generator and NumPy's
global one, which OGBench's oracles draw from), so a shard is the same array wherever and
whenever it is made. "Wherever" needs one more thing: NumPy's AVX-512 kernels compute some
functions to another last bit than its AVX2 ones, and an oracle's noisy rollout carries that
bit into other episodes, so shards are made in worker processes with those kernels off
(:data:`NUMPY_KERNELS_OFF`; in this process only when it already has them off): the same
shards on any x86-64 machine with or without AVX-512. Files appear atomically (temporary file,
then ``os.replace``) and only after they are read back and checked (they load, their arrays
agree in length, every key is there); a rerun skips shards whose two files pass the same check
from their headers and redoes the rest.

Several processes may fill one folder at once (``--first-shard`` ranges on several machines, a
notebook and a sweep preparing the same data): each shard is made by one process at a time
(a per-shard lock, :mod:`hr.locks`; a process that finds a shard being made waits for it),
temporary files carry their process id and are removed only by their own process or when that
process is dead, and the settings file (``hr_generation.json``) is written together with the
first complete shard, under a folder lock, so a folder never mixes shards of two settings. The
arguments are checked before anything is written.

Usage::

    python -m hr.envs.generate cube-double --shards 10 --workers 2   # -> cache/datasets/...
    python -m hr.envs.generate puzzle-4x5 --out /data/puzzle-4x5-play-v0 --transitions 100000000 \\
        --first-shard 0 --backend ray --ray-address auto
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.metadata
import json
import math
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from hr import locks
from hr import progress as hr_progress
from hr.config import ConfigError, catches_interrupts, exit_status
from hr.locks import pid_alive
from hr.tasks import SCRIPTED_DOMAINS, Task

__all__ = [
    "GENERATOR_VERSION",
    "GenerationError",
    "ShardJob",
    "ShardResult",
    "GenerationReport",
    "refusal",
    "generatable_task",
    "shard_paths",
    "make_shard",
    "NUMPY_KERNELS_OFF",
    "numpy_kernels_refusal",
    "generate",
    "main",
]

GENERATOR_VERSION = 1
MANIFEST = "hr_generation.json"
SEED_LIMIT = 2**32
MAX_SHARD_ROWS = 2**31 - 1  # rows are indexed with int32 on the device (hr.data.DeviceDataset)

# p_stack ranges per episode (docs/data.md); single cube never stacks.
_P_STACK = {
    "single": (0.0, 0.0),
    "double": (0.0, 0.25),
    "triple": (0.05, 0.35),
    "quadruple": (0.1, 0.5),
    "octuple": (0.0, 0.35),
}
PLAN_NOISE = 0.1
PLAN_NOISE_SMOOTHING = 0.5
NAVIGATE_NOISE = 0.2


# NumPy's AVX-512 dispatch targets (numpy 2: X86_V4, AVX512_ICL, AVX512_SPR; numpy 1: the
# AVX512* names), off in generation workers (NPY_DISABLE_CPU_FEATURES; a name NumPy or the
# machine lacks is ignored). With them on, an AVX-512 machine made other puzzle-3x3 shards
# than the AVX2 machines before it, from the same seed (results/benchmarks/generation_cpu.md).
NUMPY_KERNELS_OFF = ("X86_V4", "AVX512_ICL", "AVX512_SPR", "AVX512F", "AVX512CD", "AVX512_KNL",
                     "AVX512_KNM", "AVX512_SKX", "AVX512_CLX", "AVX512_CNL")
_NUMPY_ENV = "NPY_DISABLE_CPU_FEATURES"


class GenerationError(ValueError):
    """The requested generation cannot be done (unknown task, learned expert needed, ...)."""


def _expert_message(task: Task) -> str:
    return (
        f"cannot generate '{task.base}' data here: OGBench's '{task.domain}' datasets are "
        "collected by a learned SAC expert controller (docs/data.md), which is not "
        "available in this project. Use downloaded OGBench files instead: "
        f"`ogbench.download_datasets(['{task.files_name}'], dataset_dir=...)` (or the paper's "
        "1B shards), then point `hr.data.shard_paths(<that folder>)` / "
        "`ogbench.make_env_and_datasets(..., dataset_path=<file>)` at them. "
        "For a navigation task that can be generated locally, use 'pointmaze-*'."
    )


def refusal(task: Task) -> str | None:
    """Why ``task``'s data cannot be generated here (None: it can, :attr:`hr.tasks.Task.generatable`)."""
    if task.generatable:
        return None
    if task.domain not in SCRIPTED_DOMAINS:
        return _expert_message(task)
    return (f"task {task.dataset_name!r}: only 'play' (cube, puzzle) and 'navigate' (pointmaze) "
            f"data can be generated, not {task.dataset_type!r}")


def generatable_task(task: Task | str) -> Task:
    """``task`` (a name is parsed: the command line's and a caller's entry point), checked to be
    one whose data this module makes; raises :class:`GenerationError` saying why not."""
    if not isinstance(task, Task):
        try:
            task = Task.parse(task)
        except ConfigError as e:
            raise GenerationError(str(e)) from None
    why = refusal(task)
    if why is not None:
        raise GenerationError(why)
    return task


def shard_paths(out_dir: str | os.PathLike, task: Task, index: int) -> tuple[Path, Path]:
    """``(train file, val file)`` of shard ``index``."""
    stem = f"{task.files_name}-{index:04d}"
    out = Path(out_dir)
    return out / f"{stem}.npz", out / f"{stem}-val.npz"


@dataclasses.dataclass(frozen=True)
class ShardJob:
    """What one worker needs to make one shard; plain data so it pickles to any backend."""

    task: Task
    index: int
    seed: int
    out_dir: str
    episodes: int
    val_episodes: int
    episode_length: int


@dataclasses.dataclass(frozen=True)
class ShardResult:
    index: int
    transitions: int
    seconds: float  # wall time of the worker, env construction and file writes included
    skipped: bool = False
    cpu_seconds: float = 0.0  # CPU time of the worker process over the same span


@dataclasses.dataclass
class GenerationReport:
    dataset_name: str
    out_dir: Path
    shards: list[int]
    made: list[ShardResult]
    skipped: list[int]
    wall_seconds: float

    @property
    def transitions_made(self) -> int:
        return sum(r.transitions for r in self.made)

    @property
    def transitions_per_second_per_worker(self) -> float:
        """Transitions over the summed busy time of the shards (one worker each)."""
        busy = sum(r.seconds for r in self.made)
        return self.transitions_made / busy if busy > 0 else float("nan")


def shard_seeds(seed: int, index: int) -> tuple[int, int]:
    """``(env seed, numpy global seed)`` of shard ``index``: a pure function of (seed, index)."""
    state = np.random.SeedSequence([int(seed), int(index)]).generate_state(2)
    return int(state[0]), int(state[1])


class _Buffers:
    """Preallocated rows for one split; a list-append loop costs more than the oracle saves."""

    def __init__(self, rows: int, obs_dim: int, act_dim: int, nq: int, nv: int, n_buttons: int):
        self.observations = np.empty((rows, obs_dim), np.float32)
        self.actions = np.empty((rows, act_dim), np.float32)
        self.terminals = np.zeros((rows,), bool)
        self.qpos = np.empty((rows, nq), np.float32)
        self.qvel = np.empty((rows, nv), np.float32)
        self.button_states = np.empty((rows, n_buttons), np.int64) if n_buttons else None
        self.n = 0

    def arrays(self) -> dict[str, np.ndarray]:
        out = {
            "observations": self.observations[: self.n],
            "actions": self.actions[: self.n],
            "terminals": self.terminals[: self.n],
            "qpos": self.qpos[: self.n],
            "qvel": self.qvel[: self.n],
        }
        if self.button_states is not None:
            out["button_states"] = self.button_states[: self.n]
        return out


class _ManipulationRollout:
    """Play episodes of ``cube-*`` / ``puzzle-*`` with the plan oracles (docs/data.md)."""

    def __init__(self, task: Task, episode_length: int):
        import gymnasium  # with OGBench's oracles: seconds to import, only in a generating process
        import ogbench  # noqa: F401  (registers the environments)

        # OGBench's oracles: seconds to import, only in a generating process
        from ogbench.manipspace.oracles.plan.button_plan import ButtonPlanOracle
        from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

        self.task = task
        self.env = gymnasium.make(
            task.env_name,
            terminate_at_goal=False,
            mode="data_collection",
            max_episode_steps=episode_length,
        )
        kw = dict(env=self.env, noise=PLAN_NOISE, noise_smoothing=PLAN_NOISE_SMOOTHING)
        if task.domain == "cube":
            self.oracles = {"cube": CubePlanOracle(**kw)}
            self.p_stack = _P_STACK[task.variant]
        else:
            self.oracles = {"button": ButtonPlanOracle(gripper_always_closed=True, **kw)}
            self.p_stack = None  # unused by the puzzle env
        self.has_buttons = task.domain == "puzzle"

    def dims(self, seed: int) -> tuple[int, int, int, int, int]:
        ob, _ = self.env.reset(seed=seed)
        model = self.env.unwrapped._model
        n_buttons = self.env.unwrapped._num_buttons if self.has_buttons else 0
        return ob.shape[0], self.env.action_space.shape[0], model.nq, model.nv, n_buttons

    def episode(self, buf: _Buffers) -> int:
        env = self.env
        ob, info = env.reset()
        # Drawn after the reset, as OGBench's script does, so the global stream matches.
        if self.p_stack is None:
            p_stack = 0.5
        else:
            lo, hi = self.p_stack
            p_stack = 0.0 if hi == 0.0 else np.random.uniform(lo, hi)
        agent = self.oracles[info["privileged/target_task"]]
        agent.reset(ob, info)
        start = buf.n
        done = False
        while not done:
            action = np.clip(agent.select_action(ob, info), -1, 1)
            next_ob, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if agent.done:
                agent_ob, agent_info = env.unwrapped.set_new_target(p_stack=p_stack)
                agent = self.oracles[agent_info["privileged/target_task"]]
                agent.reset(agent_ob, agent_info)
            k = buf.n
            buf.observations[k] = ob
            buf.actions[k] = action
            buf.terminals[k] = done
            buf.qpos[k] = info["prev_qpos"]
            buf.qvel[k] = info["prev_qvel"]
            if buf.button_states is not None:
                buf.button_states[k] = info["prev_button_states"]
            buf.n = k + 1
            ob = next_ob
        return buf.n - start


class _NavigationRollout:
    """Navigate episodes of ``pointmaze-*`` with the BFS subgoal oracle (docs/data.md)."""

    def __init__(self, task: Task, episode_length: int):
        import gymnasium  # with OGBench's oracles: seconds to import, only in a generating process
        import ogbench  # noqa: F401

        self.task = task
        self.env = gymnasium.make(
            task.env_name, terminate_at_goal=False, max_episode_steps=episode_length
        )
        maze = self.env.unwrapped.maze_map
        self.all_cells, self.vertex_cells = [], []
        for i in range(maze.shape[0]):
            for j in range(maze.shape[1]):
                if maze[i, j] != 0:
                    continue
                self.all_cells.append((i, j))
                # Straight hallway cells are not vertices: free on two opposite sides, walls on
                # the other two.
                vertical = maze[i - 1, j] == 0 and maze[i + 1, j] == 0 and (
                    maze[i, j - 1] == 1 and maze[i, j + 1] == 1
                )
                horizontal = maze[i, j - 1] == 0 and maze[i, j + 1] == 0 and (
                    maze[i - 1, j] == 1 and maze[i + 1, j] == 1
                )
                if not (vertical or horizontal):
                    self.vertex_cells.append((i, j))

    def dims(self, seed: int) -> tuple[int, int, int, int, int]:
        ob, _ = self.env.reset(
            seed=seed, options=dict(task_info=dict(init_ij=self.all_cells[0],
                                                   goal_ij=self.vertex_cells[0]))
        )
        model = self.env.unwrapped.model
        return ob.shape[0], self.env.action_space.shape[0], model.nq, model.nv, 0

    def episode(self, buf: _Buffers) -> int:
        env, u = self.env, self.env.unwrapped
        init_ij = self.all_cells[np.random.randint(len(self.all_cells))]
        goal_ij = self.vertex_cells[np.random.randint(len(self.vertex_cells))]
        ob, _ = env.reset(options=dict(task_info=dict(init_ij=init_ij, goal_ij=goal_ij)))
        start = buf.n
        done = False
        while not done:
            xy = u.get_xy()
            subgoal_xy, _ = u.get_oracle_subgoal(xy, u.cur_goal_xy)
            direction = subgoal_xy - xy
            direction = direction / (np.linalg.norm(direction) + 1e-6)
            action = np.clip(direction + np.random.normal(0, NAVIGATE_NOISE, direction.shape), -1, 1)
            next_ob, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if info["success"]:
                goal_ij = self.vertex_cells[np.random.randint(len(self.vertex_cells))]
                u.set_goal(goal_ij)
            k = buf.n
            buf.observations[k] = ob
            buf.actions[k] = action
            buf.terminals[k] = done
            buf.qpos[k] = info["prev_qpos"]
            buf.qvel[k] = info["prev_qvel"]
            buf.n = k + 1
            ob = next_ob
        return buf.n - start


def _rollout(task: Task, episode_length: int):
    if task.navigation:
        return _NavigationRollout(task, episode_length)
    return _ManipulationRollout(task, episode_length)


def _tmp_path(path: Path) -> Path:
    """This process's temporary name for ``path``: ``.<name>.<pid>.tmp``."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _write_npz(tmp: Path, arrays: dict[str, np.ndarray]) -> None:
    with open(tmp, "wb") as f:  # a file object keeps numpy from appending '.npz'
        np.savez_compressed(f, **arrays)
        f.flush()
        os.fsync(f.fileno())


def atomic_savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``savez_compressed`` to a temporary file in the same folder, then rename over ``path``.

    A reader (or a rerun) never sees a half-written shard: the name exists only when complete.
    """
    tmp = _tmp_path(path)
    try:
        _write_npz(tmp, arrays)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def remove_stale_tmp(folder: Path, name: str) -> list[Path]:
    """Remove the temporary files of ``name`` left by this process or by a dead process of
    this host (``.<name>.<pid>.tmp``); a live process's are left alone. Returns the removed."""

    removed = []
    prefix = f".{name}."
    for p in Path(folder).glob(f".{name}.*.tmp"):
        pid = p.name[len(prefix): -len(".tmp")]
        if pid.isdigit() and (int(pid) == os.getpid() or not pid_alive(int(pid))):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                removed.append(p)
    return removed


def _expected_keys(task: Task) -> tuple[str, ...]:
    keys = ("observations", "actions", "terminals", "qpos", "qvel")
    return keys + ("button_states",) if task.domain == "puzzle" else keys


def check_shard(job: ShardJob, full: bool = False) -> str | None:
    """Why shard ``job.index`` is not complete (None: it is). From the headers: both files are
    whole ``.npz`` archives with every key, arrays of one length, the episodes asked for;
    ``full`` also loads every array (finite values, the last row terminal)."""
    # JAX: only when shards are read back (hr.sweep imports this module before its workers set
    # thread flags)
    from hr import data

    for path, episodes in zip(shard_paths(job.out_dir, job.task, job.index),
                              (job.episodes, job.val_episodes)):
        if not path.is_file():
            return f"{path.name} is missing"
        try:
            rows = data.inspect_shard(path, keys=_expected_keys(job.task))
            if full:
                data.read_shard(path, keys=_expected_keys(job.task))
        except data.DatasetError as e:
            return str(e)
        if rows != episodes * job.episode_length:
            return (f"{path}: {rows} rows, expected {episodes} episodes x {job.episode_length} "
                    f"= {episodes * job.episode_length}")
    return None


def shard_complete(job: ShardJob) -> bool:
    return check_shard(job) is None


_PROGRESS_QUEUE = None  # set in worker processes; receives transition counts per episode


def _numpy_cpu_features() -> tuple[dict, list]:
    try:
        from numpy._core import _multiarray_umath as umath  # numpy 2's CPU tables (private; no public API)
    except ImportError:
        from numpy.core import _multiarray_umath as umath  # numpy 1's
    return dict(umath.__cpu_features__), list(umath.__cpu_dispatch__)


def numpy_kernels_refusal() -> str | None:
    """Why this process cannot make shards that are the same on every machine (None: it
    can): the :data:`NUMPY_KERNELS_OFF` kernels NumPy dispatches to here."""
    features, dispatch = _numpy_cpu_features()
    on = [t for t in dispatch if t in NUMPY_KERNELS_OFF and features.get(t)]
    if not on:
        return None
    return (f"NumPy's {', '.join(on)} kernels are on in this process, and they change the shards "
            f"(set {_NUMPY_ENV}={' '.join(NUMPY_KERNELS_OFF)!r} before NumPy is imported)")


def _kernels_off() -> str:
    """``NPY_DISABLE_CPU_FEATURES`` for a worker: what the caller's turns off, and
    :data:`NUMPY_KERNELS_OFF`."""
    return " ".join([*os.environ.get(_NUMPY_ENV, "").split(), *NUMPY_KERNELS_OFF])


@contextlib.contextmanager
def _workers_without_numpy_kernels():
    """Processes started inside get :func:`_kernels_off`; this process's environment is
    restored after."""
    old = os.environ.get(_NUMPY_ENV)
    os.environ[_NUMPY_ENV] = _kernels_off()
    try:
        yield os.environ[_NUMPY_ENV]
    finally:
        if old is None:
            os.environ.pop(_NUMPY_ENV, None)
        else:
            os.environ[_NUMPY_ENV] = old


def _make_shard_in_worker(job: ShardJob) -> ShardResult:
    """:func:`make_shard` in a worker process, refused where NumPy's kernels would change it."""
    why = numpy_kernels_refusal()
    if why is not None:
        raise GenerationError(f"shard {job.index}: {why}")
    return make_shard(job)


def _set_progress_queue(queue) -> None:
    global _PROGRESS_QUEUE
    _PROGRESS_QUEUE = queue


@contextlib.contextmanager
def _own_global_numpy_rng():
    """OGBench's oracles draw from NumPy's global generator; leave the caller's one as it was."""
    state = np.random.get_state()
    try:
        yield
    finally:
        np.random.set_state(state)


def _check_memory(job: ShardJob, dims: tuple[int, int, int, int, int]) -> None:
    """Refuse a shard whose buffers do not fit in this machine's memory (NumPy would allocate
    them lazily, and the kernel kill the process half-way)."""
    obs, act, nq, nv, buttons = dims
    rows = (job.episodes + job.val_episodes) * job.episode_length
    need = rows * (4 * (obs + act + nq + nv) + 1 + 8 * buttons)
    try:
        with open("/proc/meminfo") as f:
            avail = next(int(line.split()[1]) * 1024 for line in f
                         if line.startswith("MemAvailable:"))
    except (OSError, StopIteration, ValueError):
        return
    if need > avail:
        raise GenerationError(
            f"shard {job.index}: {job.episodes} + {job.val_episodes} episodes of "
            f"{job.episode_length} rows need {need / 2**30:.1f} GiB of memory, this machine has "
            f"{avail / 2**30:.1f} GiB available; use fewer episodes per shard (and more shards)")


def _shard_lock_name(job: ShardJob) -> str:
    return f".{shard_paths(job.out_dir, job.task, job.index)[0].stem}.lock"


def make_shard(job: ShardJob, progress=None) -> ShardResult:
    """Make shard ``job.index`` (train + val files) unless both files are already complete.

    ``progress`` (optional) is called with the number of transitions after every episode.
    One process at a time makes a shard (a process that finds it being made by another one of
    this host waits, then skips it if it is complete). Both files are written to this process's
    temporary names, read back and checked, and only then renamed into place, val first and
    train last (so the train file's presence marks a finished shard even for readers that look
    at it alone), together with the folder's settings file if it has none yet.
    """

    if shard_complete(job):
        return ShardResult(job.index, 0, 0.0, skipped=True)
    out = Path(job.out_dir)
    try:
        with locks.hold(out, f"making shard {job.index}", name=_shard_lock_name(job),
                        wait=float("inf"), poll=1.0):
            if shard_complete(job):  # made by the process we waited for
                return ShardResult(job.index, 0, 0.0, skipped=True)
            return _make_locked(job, out, progress)
    except locks.LockedError as e:
        raise GenerationError(f"shard {job.index}: {e}") from None


def _make_locked(job: ShardJob, out: Path, progress) -> ShardResult:
    train_path, val_path = shard_paths(job.out_dir, job.task, job.index)
    for p in (train_path, val_path):
        remove_stale_tmp(out, p.name)
    if progress is None and _PROGRESS_QUEUE is not None:
        progress = _PROGRESS_QUEUE.put
    t0, c0 = time.perf_counter(), time.process_time()
    env_seed, np_seed = shard_seeds(job.seed, job.index)
    with _own_global_numpy_rng():
        np.random.seed(np_seed)
        rollout = _rollout(job.task, job.episode_length)
        dims = rollout.dims(env_seed)  # the seeded reset; later resets continue its stream
        _check_memory(job, dims)
        splits = []
        for n_eps in (job.episodes, job.val_episodes):
            buf = _Buffers(n_eps * job.episode_length, *dims)
            for _ in range(n_eps):
                steps = rollout.episode(buf)
                if progress is not None:
                    progress(steps)
            splits.append(buf.arrays())
        rollout.env.close()
    tmps = {val_path: _tmp_path(val_path), train_path: _tmp_path(train_path)}
    try:
        for (path, tmp), arrays in zip(tmps.items(), (splits[1], splits[0])):
            _write_npz(tmp, arrays)
            _verify(tmp, path, job, arrays)  # read back what was written before calling it done
        with locks.hold(out, "writing the settings file", name=".settings.lock", wait=600,
                        poll=0.2):
            _check_manifest(out, manifest_of(job), write=True)
            for path, tmp in tmps.items():
                os.replace(tmp, path)
    except locks.LockedError as e:
        raise GenerationError(str(e)) from None
    finally:
        for tmp in tmps.values():
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
    n = sum(len(s["terminals"]) for s in splits)
    return ShardResult(job.index, n, time.perf_counter() - t0,
                       cpu_seconds=time.process_time() - c0)


def _verify(tmp: Path, path: Path, job: ShardJob, arrays: dict[str, np.ndarray]) -> None:
    """The file just written loads, has every key with the arrays' shapes and equal lengths."""
    from hr import data  # JAX: only when shards are read back (see check_shard)

    try:
        back = data.read_shard(tmp, keys=_expected_keys(job.task))
    except data.DatasetError as e:
        raise GenerationError(f"{path.name}: the file written does not read back ({e})") from None
    bad = [k for k, v in arrays.items() if k not in back or back[k].shape != v.shape]
    if bad:
        raise GenerationError(f"{path.name}: the file written differs from the data in {bad}")


def manifest_of(job: ShardJob) -> dict:
    """The settings file of a folder of ``job``'s shards."""

    return {
        "generator_version": GENERATOR_VERSION,
        "task": job.task.base,
        "dataset_name": job.task.files_name,
        "seed": int(job.seed),
        "episodes_per_shard": int(job.episodes),
        "val_episodes": int(job.val_episodes),
        "episode_length": int(job.episode_length),
        "ogbench_version": importlib.metadata.version("ogbench"),
    }


def _holds_shards(out_dir: Path) -> bool:
    return any(not p.name.endswith("-val.npz") for p in Path(out_dir).glob("*.npz"))


def _check_manifest(out_dir: Path, manifest: dict, write: bool = False) -> None:
    """Refuse to mix shards made with different settings in one folder. A settings file in a
    folder that holds no shard describes nothing (a run that failed before its first shard)
    and is replaced. ``write``: write the settings file when the folder has none (or that one)."""
    path = out_dir / MANIFEST
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            old = None
            if _holds_shards(out_dir):
                raise GenerationError(f"{path}: unreadable generation manifest ({e})") from e
        if old is not None:
            keys = [k for k in manifest if k != "ogbench_version"]
            diff = {k: (old.get(k), manifest[k]) for k in keys if old.get(k) != manifest[k]}
            if not diff:
                return
            if _holds_shards(out_dir):
                desc = ", ".join(f"{k}: {a!r} in the folder, {b!r} requested"
                                 for k, (a, b) in diff.items())
                raise GenerationError(
                    f"{out_dir} already holds shards made with other settings ({desc}); "
                    "use another folder or the same settings"
                )
    if not write:
        return
    remove_stale_tmp(out_dir, MANIFEST)
    tmp = _tmp_path(path)
    tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(tmp, path)


def _run_local(jobs: list[ShardJob], workers: int, bar) -> list[ShardResult]:
    if workers <= 1 and numpy_kernels_refusal() is None:
        return [make_shard(job, progress=bar.update) for job in jobs]

    # Spawned (MuJoCo / JAX state must not be forked), with NumPy's AVX-512 kernels off.
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    results = []
    with _workers_without_numpy_kernels(), ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)), mp_context=ctx,
        initializer=_set_progress_queue, initargs=(queue,),
    ) as pool:
        futures = [pool.submit(_make_shard_in_worker, job) for job in jobs]
        pending = set(futures)
        while pending:
            while not queue.empty():
                bar.update(queue.get_nowait())
            done = [f for f in pending if f.done()]
            for f in done:
                pending.discard(f)
                results.append(f.result())  # re-raises a worker's error here
            if pending:
                with contextlib.suppress(TimeoutError):
                    next(as_completed(pending, timeout=0.5))
        while not queue.empty():
            bar.update(queue.get_nowait())
    return sorted(results, key=lambda r: r.index)


def _import_ray():
    try:
        import ray  # optional dependency (pip install '.[ray]')
    except ImportError as e:
        raise GenerationError(
            "--backend ray needs Ray, an optional extra: pip install 'hr[ray]' "
            "(or pip install 'ray[default]')"
        ) from e
    return ray


def _run_ray(jobs: list[ShardJob], address: str | None, bar) -> list[ShardResult]:
    """Run shards as Ray tasks (one CPU each). Workers write into ``out_dir`` themselves, so on a
    multi-node cluster it must be a shared filesystem path."""
    ray = _import_ray()
    if not ray.is_initialized():
        # address=None: connect to RAY_ADDRESS if set, else start a local cluster.
        ray.init(address=address)
    task = ray.remote(num_cpus=1, runtime_env={"env_vars": {_NUMPY_ENV: _kernels_off()}})(_make_shard_in_worker)
    refs = [task.remote(job) for job in jobs]
    results = []
    while refs:
        done, refs = ray.wait(refs, num_returns=1)
        try:
            res = ray.get(done[0])
        except ray.exceptions.RayTaskError as e:
            if isinstance(e.cause, GenerationError):
                raise e.cause from None
            raise
        bar.update(res.transitions)
        results.append(res)
    return sorted(results, key=lambda r: r.index)


def generate(
    task: Task | str,
    out_dir: str | os.PathLike,
    *,
    num_shards: int | None = None,
    num_transitions: int | None = None,
    first_shard: int = 0,
    episodes_per_shard: int = 1000,
    val_episodes: int | None = None,
    episode_length: int = 1001,
    seed: int = 0,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
) -> GenerationReport:
    """Make shards ``first_shard .. first_shard + num_shards - 1`` of ``task``'s play data.

    Give the size as ``num_shards`` or as ``num_transitions`` (rounded up to whole shards of
    ``episodes_per_shard * episode_length`` training rows). ``val_episodes`` defaults to a tenth
    of ``episodes_per_shard`` (OGBench: 1000 + 100). ``workers`` local processes (spawned), or
    Ray tasks with ``backend='ray'``. Returns what was made and skipped, and the speed.
    ``task``: a :class:`hr.tasks.Task` or its name (``'cube-double'``, ``'cube-double-play-v0'``).
    """
    task = generatable_task(task)
    if (num_shards is None) == (num_transitions is None):
        raise GenerationError("give exactly one of num_shards and num_transitions")
    for name, value in (("episodes_per_shard", episodes_per_shard),
                        ("episode_length", episode_length), ("workers", workers),
                        ("first_shard", first_shard), ("seed", seed),
                        ("num_shards", num_shards), ("num_transitions", num_transitions),
                        ("val_episodes", val_episodes)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | np.integer)):
            raise GenerationError(f"{name} must be an integer, got {value!r}")
    for name, value, low in (
        ("episodes_per_shard", episodes_per_shard, 1), ("episode_length", episode_length, 2),
        ("workers", workers, 1), ("first_shard", first_shard, 0),
    ):
        if int(value) < low:
            raise GenerationError(f"{name} must be at least {low}, got {value}")
    if not 0 <= seed < SEED_LIMIT:
        raise GenerationError(f"seed must be in [0, 2^32) = [0, {SEED_LIMIT - 1}], got {seed}")
    if num_transitions is not None:
        if num_transitions < 1:
            raise GenerationError(f"num_transitions must be positive, got {num_transitions}")
        num_shards = math.ceil(num_transitions / (episodes_per_shard * episode_length))
    if num_shards < 1:
        raise GenerationError(f"num_shards must be positive, got {num_shards}")
    if val_episodes is None:
        val_episodes = max(1, episodes_per_shard // 10)
    if val_episodes < 1:
        raise GenerationError(
            f"val_episodes must be at least 1, got {val_episodes}: training computes its "
            "validation losses on every shard's -val twin")
    for name, episodes in (("episodes_per_shard", episodes_per_shard),
                           ("val_episodes", val_episodes)):
        if episodes * episode_length > MAX_SHARD_ROWS:
            raise GenerationError(
                f"{name} x episode_length = {episodes} x {episode_length} = "
                f"{episodes * episode_length:,} rows in one file, more than a shard can hold "
                f"({MAX_SHARD_ROWS:,}, int32 row indices); use more shards of fewer episodes")
    if backend not in ("local", "ray"):
        raise GenerationError(f"backend must be 'local' or 'ray', got {backend!r}")
    if backend == "ray":
        _import_ray()  # fail before touching the folder

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise GenerationError(f"{out} is a file, not a folder")
    indices = list(range(first_shard, first_shard + num_shards))
    jobs = [
        ShardJob(task, i, int(seed), str(out), int(episodes_per_shard), int(val_episodes),
                 int(episode_length))
        for i in indices
    ]
    if out.is_dir():
        _check_manifest(out, manifest_of(jobs[0]))  # before any work; written with a shard
    out.mkdir(parents=True, exist_ok=True)
    todo, skipped = [], []
    for j in jobs:
        why = check_shard(j)
        if why is None:
            skipped.append(j.index)
            continue
        if shard_paths(out, task, j.index)[0].exists():
            print(f"shard {j.index} is incomplete and is made again: {why}", file=sys.stderr)
        todo.append(j)


    total = len(todo) * (episodes_per_shard + val_episodes) * episode_length
    t0 = time.perf_counter()
    if skipped and progress:  # complete shards are one line, not a bar
        hr_progress.note(f"{len(skipped)} of {len(jobs)} shards already complete (skipped)",
                         desc=task.files_name)
    with hr_progress.bar(total=total, unit="transitions", unit_scale=True, disable=not progress or not todo,
                         desc=f"{task.files_name}: {len(todo)} shards to generate") as bar:
        if not todo:
            made = []
        elif backend == "ray":
            made = _run_ray(todo, ray_address, bar)
        else:
            made = _run_local(todo, workers, bar)
    # Shards another process finished while this one waited for them count as skipped.
    skipped = sorted(skipped + [r.index for r in made if r.skipped])
    return GenerationReport(
        dataset_name=task.files_name, out_dir=out, shards=indices,
        made=[r for r in made if not r.skipped], skipped=skipped,
        wall_seconds=time.perf_counter() - t0,
    )


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m hr.envs.generate",
        description="Generate OGBench play/navigate data shards with OGBench's scripted oracles.",
    )
    p.add_argument("task", help="cube-{single,double,triple,quadruple,octuple}, "
                   "puzzle-{3x3,4x4,4x5,4x6} or pointmaze-{medium,large,giant,teleport}")
    p.add_argument("--out", default=None,
                   help="output folder, one per dataset (default: cache/datasets/<dataset name>)")
    size = p.add_mutually_exclusive_group(required=True)
    size.add_argument("--shards", type=int, help="number of shards to make")
    size.add_argument("--transitions", type=int, help="training transitions (rounded up to shards)")
    p.add_argument("--first-shard", type=int, default=0,
                   help="index of the first shard (to split one dataset over machines)")
    p.add_argument("--episodes", type=int, default=1000, help="training episodes per shard")
    p.add_argument("--val-episodes", type=int, default=None,
                   help="validation episodes per shard (default: episodes // 10)")
    p.add_argument("--length", type=int, default=1001, help="rows per episode (max_episode_steps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="local worker processes")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--ray-address", default=None,
                   help="address of an existing Ray cluster (default: RAY_ADDRESS or a local one)")
    p.add_argument("--no-progress", action="store_true")
    return p


@catches_interrupts
def main(argv: Sequence[str] | None = None) -> int:
    """The command line. Every error a user can cause (settings, a folder of other settings, a
    read-only or full disk) ends as one line ``error: ...`` and exit status 2; Ctrl-C as one
    line and 130."""

    args = _parser().parse_args(argv)
    out = args.out
    try:
        task = generatable_task(args.task)
        out = args.out or str(Path("cache") / "datasets" / task.files_name)
        report = generate(
            task, out, num_shards=args.shards, num_transitions=args.transitions,
            first_shard=args.first_shard, episodes_per_shard=args.episodes,
            val_episodes=args.val_episodes, episode_length=args.length, seed=args.seed,
            workers=args.workers, backend=args.backend, ray_address=args.ray_address,
            progress=not args.no_progress,
        )
    except (GenerationError, OSError, KeyboardInterrupt) as e:
        return exit_status(e, f"generate {args.task} in {out}", "interrupted; the complete shards "
                           f"in {out} are kept and the same command makes the rest",
                           known=(GenerationError,))
    print(summary_line(report))
    return 0


def summary_line(report: GenerationReport) -> str:
    """What a generation did, in one line; the speed only when a shard was made."""
    line = (f"{report.dataset_name}: made {len(report.made)} shard(s), skipped "
            f"{len(report.skipped)} complete one(s) in {report.out_dir}")
    if not report.made:
        return line + "; nothing to make"
    rate = report.transitions_per_second_per_worker
    return (line + f"; {report.transitions_made} transitions in {report.wall_seconds:.1f} s "
            f"({rate:.0f} transitions/s per worker)")


if __name__ == "__main__":
    raise SystemExit(main())
