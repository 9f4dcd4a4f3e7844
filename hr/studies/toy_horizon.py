"""The combination-lock study of section 4.1 (``notebooks/toy_horizon.ipynb``): 1-step vs n-step
DQN across horizons; its config, runs, training, reading and figures (``toy_env``,
``toy_horizon``, ``toy_accumulation``, ``toy_abl``, ``toy_data_abl``).

One *run* is (method, horizon, dataset, width, depth, lr, tau, seed). Runs that share every
shape-determining setting (method, horizon, dataset, width, depth) form a *group* that trains
as one program: ``jax.lax.scan`` over steps inside ``jax.jit``, ``jax.vmap`` over the runs'
(lr, tau, seed). The host only collects metrics between chunks of ``eval_interval`` steps,
checkpoints the group, and resumes it from the checkpoint when started again. The group is
the unit of the cache, on the sweep's machinery: its folder ``<cache_dir>/<id>/`` is a run
folder (:func:`hr.sweep.finish_run`: identity :func:`hr.sweep.digest` of its resolved settings,
a verified ``done.json``, one writer at a time), checkpointed by :class:`hr.checkpoints.Manager`
(orbax), its steps on an :mod:`hr.progress` bar.

Metrics (appendix E.1): success of the greedy policy averaged over evaluations; TD error
(the critic loss averaged over the last 20% of steps); Q error ``|Q(s, a*) - Q*(s, a*)|`` at
the correct action of every position before the goal, at the end, averaged over positions and
kept per position.
"""

from __future__ import annotations

import json
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from hr import checkpoints, plotting, provenance, stats, sweep
from hr import progress as hr_progress
from hr.agents.dqn import DQNConfig, DQNState
from hr.config import ConfigError, build, require
from hr.envs import combination_lock as cl
from hr.presets import load_preset, notebook_defaults

METHODS = {"1-step DQN": 1, "n-step DQN": None}  # None: the study's n
# name: (fraction of the steps the cosine decay lasts, fraction of lr it ends at and then holds);
# see hr.agents.dqn.cosine_lr. "cosine-hold" leaves the last fifth, the window of the TD-convergence
# check (td_change), at a fixed small rate, so the check asks whether the fit has settled at that rate.
LR_SCHEDULES = {"constant": None, "cosine": (1.0, 0.0), "cosine-hold": (0.8, 0.01)}


@dataclass(frozen=True)
class ToyStudyConfig:
    """Parameters of ``notebooks/toy_horizon.ipynb``. Defaults are the ``cpu`` preset."""

    preset: str = "cpu"
    """papermill_params/toy_horizon/<preset>.yaml, and the results folder's name"""
    horizons: tuple[int, ...] = (20, 40, 80, 160, 320)
    """H of the main study (figure toy_horizon)"""
    n_step: int = 16
    """n of n-step DQN and of the n-step dataset"""
    width: int = 64
    """MLP width"""
    depth: int = 3
    """MLP hidden layers"""
    batch_size: int = 128
    """transitions per gradient step"""
    lr: float = 3e-4
    """Adam's learning rate"""
    tau: float = 0.005
    """target network update rate"""
    lr_schedule: str = "cosine-hold"
    """LR_SCHEDULES: cosine-hold anneals to 1% of lr by 80% of the steps, then holds"""
    steps: int = 150_000
    """gradient steps per run"""
    eval_interval: int = 1_000
    """steps between Q-error evaluations"""
    seeds: int = 4
    """seeds per point (the paper's count: the fewest a claim needs)"""
    lock_seed: int = 0
    """fixes the layout of every lock"""
    ablation_horizons: tuple[int, ...] = (320,)
    """figure toy_abl: 1-step DQN with larger models, smaller lr, smaller tau"""
    ablation_widths: tuple[int, ...] = (128,)
    """figure toy_abl's larger models"""
    ablation_lrs: tuple[float, ...] = (1e-4,)
    """figure toy_abl's smaller learning rates"""
    ablation_taus: tuple[float, ...] = (0.001,)
    """figure toy_abl's smaller target update rates"""
    dataset_horizons: tuple[int, ...] = (320,)
    """figure toy_data_abl: 1-step DQN on the 1-step vs the n-step dataset"""
    env_horizon: int = 512
    """figure toy_env (a drawing of the lock)"""
    cache_dir: str = "cache/toy_horizon"
    """finished groups and checkpoints (relative to the repository)"""
    results_root: str = "results"
    """where results/toy_horizon/<preset>/ is written"""
    checkpoint_every: int = 10
    """evaluations between checkpoints of a group"""
    workers: int = 2
    """training groups at once (threads; a group's fused loop keeps about one core busy)"""

    def validate(self):
        every_h = [("horizons", h) for h in self.horizons]
        every_h += [("ablation_horizons", h) for h in self.ablation_horizons]
        every_h += [("dataset_horizons", h) for h in self.dataset_horizons]
        require(len(self.horizons) > 0, "horizons", "must list at least one horizon")
        for name, h in every_h:
            require(h >= 2, name, f"must hold horizons of at least 2 states, got {h}")
            require(self.n_step < h, "n_step",
                    f"must be smaller than every horizon (n_step={self.n_step}, {name} has {h})")
        require(self.n_step >= 1, "n_step", f"must be at least 1, got {self.n_step}")
        require(self.steps > 0, "steps", f"must be positive, got {self.steps}")
        require(self.eval_interval > 0, "eval_interval", f"must be positive, got {self.eval_interval}")
        require(self.steps % self.eval_interval == 0, "steps",
                f"must be a multiple of eval_interval ({self.steps} vs {self.eval_interval})")
        require(self.seeds >= 1, "seeds", f"must be at least 1, got {self.seeds}")
        require(self.lr_schedule in LR_SCHEDULES, "lr_schedule",
                f"must be one of {', '.join(LR_SCHEDULES)}, got '{self.lr_schedule}'")
        require(self.env_horizon >= 2, "env_horizon", f"must be at least 2, got {self.env_horizon}")
        require(self.checkpoint_every >= 1, "checkpoint_every", "must be at least 1")
        require(self.workers >= 1, "workers", f"must be at least 1, got {self.workers}")
        for w in self.ablation_widths:
            require(w >= 1, "ablation_widths", f"must be positive, got {w}")
        for v in self.ablation_lrs:
            require(v > 0, "ablation_lrs", f"must be positive, got {v}")
        for v in self.ablation_taus:
            require(0 < v <= 1, "ablation_taus", f"must be in (0, 1], got {v}")
        DQNConfig(n_step=self.n_step, width=self.width, depth=self.depth,
                  batch_size=self.batch_size, lr=self.lr, tau=self.tau).validate()

    @property
    def lr_decay(self) -> dict:
        """:class:`DQNConfig`'s ``lr_decay_steps`` and ``lr_final`` for this schedule."""
        shape = LR_SCHEDULES[self.lr_schedule]
        if shape is None:
            return {"lr_decay_steps": 0, "lr_final": 0.0}
        return {"lr_decay_steps": max(1, round(shape[0] * self.steps)), "lr_final": shape[1]}

    @property
    def q_windows(self):
        """The windows of the Q-levelling check (:func:`q_change`): :data:`TD_WINDOWS` when the lr
        is held at its annealed value over the whole last fifth, else :data:`Q_WINDOWS`."""
        d = self.lr_decay["lr_decay_steps"]
        return TD_WINDOWS if 0 < d <= TD_WINDOWS[0][0] * self.steps else Q_WINDOWS


@dataclass(frozen=True)
class Run:
    method: str
    n_step: int
    horizon: int
    dataset: str
    width: int
    depth: int
    lr: float
    tau: float
    seed: int
    studies: tuple[str, ...] = field(default=(), compare=False)

    @property
    def group_key(self):
        return (self.method, self.n_step, self.horizon, self.dataset, self.width, self.depth)


def expand_runs(cfg: ToyStudyConfig) -> list[Run]:
    """Every run the three studies need; a run shared by several studies appears once."""
    runs: dict[Run, set] = {}
    n = cfg.n_step
    ndata = "nstep"

    def add(study, method, h, dataset, width=cfg.width, lr=cfg.lr, tau=cfg.tau):
        ns = 1 if method == "1-step DQN" else n
        for seed in range(cfg.seeds):
            r = Run(method, ns, h, dataset, width, cfg.depth, lr, tau, seed)
            runs.setdefault(r, set()).add(study)

    for h in cfg.horizons:
        add("horizon", "1-step DQN", h, "1step")
        add("horizon", "n-step DQN", h, ndata)
    for h in cfg.ablation_horizons:
        add("ablation", "1-step DQN", h, "1step")
        add("ablation", "n-step DQN", h, ndata)
        for w in cfg.ablation_widths:
            add("ablation", "1-step DQN", h, "1step", width=w)
        for v in cfg.ablation_lrs:
            add("ablation", "1-step DQN", h, "1step", lr=v)
        for v in cfg.ablation_taus:
            add("ablation", "1-step DQN", h, "1step", tau=v)
    for h in cfg.dataset_horizons:
        add("dataset", "1-step DQN", h, "1step")
        add("dataset", "1-step DQN", h, ndata)
    return [Run(**{**asdict(r), "studies": tuple(sorted(s))}) for r, s in runs.items()]


# --------------------------------------------------------------------------------------------
# Training groups: a group is a run folder of hr.sweep (identity, done.json, lock) with orbax
# checkpoints (hr.checkpoints); what is the study's own is the fused loop and its metrics.
# --------------------------------------------------------------------------------------------

GROUP_VERSION = 2  # bump when what a group's folder holds changes meaning (1: the pickled groups)
# A finished group's logs, vouched for by its done.json (hr.sweep.verify_run). Floats are written
# as float64, the exact values of the float32 metrics, so reading them back is bit-exact.
GROUP_FILES = ("curves.csv", "q_error_per_position.csv")


@dataclass(frozen=True)
class Group:
    """Runs that share every shape-determining setting (:attr:`Run.group_key`) and train as one
    program; the unit of the cache. Its folder ``<cache_dir>/<id>/`` is a sweep run folder
    (:func:`hr.sweep.execute_run`): ``run.json``, the logs :data:`GROUP_FILES`, ``done.json``
    vouching for them, ``provenance.json``, and ``checkpoints/`` while it trains. ``id`` is
    :func:`hr.sweep.digest` of :meth:`identity`, the resolved settings."""

    members: tuple[Run, ...]
    dqn: DQNConfig  # the runs' network and update; ``lr`` and ``tau`` are each run's own
    lock_seed: int
    n_data: int  # n of the n-step dataset
    steps: int
    eval_interval: int
    lr_schedule: str = field(default="constant", compare=False)  # the name; its decay is in ``dqn``

    @property
    def key(self) -> tuple:
        return self.members[0].group_key

    def identity(self) -> dict:
        method, _, horizon, dataset, _, _ = self.key
        # The config's lr and tau are only the defaults: each run trains with its own.
        dqn = {k: v for k, v in asdict(self.dqn).items() if k not in ("lr", "tau")}
        return {"study": "toy_horizon", "group_version": GROUP_VERSION, "method": method,
                "horizon": horizon, "dataset": dataset, "n_data": self.n_data, "lock_seed": self.lock_seed,
                "steps": self.steps, "eval_interval": self.eval_interval, "dqn": dqn,
                "runs": [{"lr": r.lr, "tau": r.tau, "seed": r.seed} for r in self.members]}

    @property
    def id(self) -> str:
        return sweep.digest(self.identity())

    @property
    def label(self) -> str:
        method, _, horizon, dataset, width, _ = self.key
        return f"{method} H={horizon} {dataset} w={width} x{len(self.members)} runs"

    def to_json(self) -> dict:
        return {"id": self.id, "label": self.label, "lr_schedule": self.lr_schedule, **self.identity()}


def group_of(cfg: ToyStudyConfig, members) -> Group:
    """The group of ``members`` (runs of one :attr:`Run.group_key`) under ``cfg``'s settings."""
    if len({r.group_key for r in members}) != 1:
        raise ValueError(f"a group's runs share one group key, got {sorted({r.group_key for r in members})}")
    _, n_step, _, _, width, depth = members[0].group_key
    dqn = DQNConfig(n_step=n_step, width=width, depth=depth, batch_size=cfg.batch_size,
                    lr=cfg.lr, tau=cfg.tau, **cfg.lr_decay)
    return Group(tuple(members), dqn, cfg.lock_seed, cfg.n_step, cfg.steps, cfg.eval_interval, cfg.lr_schedule)


def groups_of(cfg: ToyStudyConfig) -> list[Group]:
    """Every group of the study, in the order of :func:`expand_runs`."""
    groups: dict[tuple, list[Run]] = {}
    for r in expand_runs(cfg):
        groups.setdefault(r.group_key, []).append(r)
    return [group_of(cfg, members) for members in groups.values()]


def make_chunk_fn(lock: cl.Lock, dqn: DQNConfig, dataset: str, n_data: int, chunk: int):
    """A jitted, vmapped function running ``chunk`` updates for every run of a group.

    Batches are sampled inside the scan from the dataset distribution; returns the new states,
    the mean loss of the chunk, and the Q values at every position after the chunk.
    """

    def one(state: DQNState, key):
        def body(st, k):
            batch = cl.sample(lock, k, dqn.batch_size, dataset, dqn.n_step, n_data)
            return st.update(batch)

        state, losses = jax.lax.scan(body, state, jax.random.split(key, chunk))
        return state, losses.mean(), state.q_values(lock.codes)

    return jax.jit(jax.vmap(one), donate_argnums=0)


def init_states(lock, dqn: DQNConfig, members):
    keys = jnp.stack([jax.random.key_data(jax.random.key(r.seed)) for r in members])
    lrs = jnp.asarray([r.lr for r in members], jnp.float32)
    taus = jnp.asarray([r.tau for r in members], jnp.float32)

    def init(k, lr, tau):
        return DQNState.create(jax.random.wrap_key_data(k), lock.bits, dqn, lr=lr, tau=tau)

    return jax.jit(jax.vmap(init))(keys, lrs, taus)


@dataclass(frozen=True)
class _Progress:
    """What a group's checkpoint holds (:class:`hr.checkpoints.Manager` saves ``state()`` and
    restores into a template with ``with_state``): the runs' DQN states, vmapped, and the
    metrics of every chunk so far: TD losses ``[chunks, runs]``, Q values ``[chunks, runs, H, 2]``
    (zeros from the chunk reached on)."""

    dqn: DQNState
    loss: jnp.ndarray
    q: jnp.ndarray

    def state(self) -> dict:
        return {"dqn": self.dqn.state(), "loss": self.loss, "q": self.q}

    def with_state(self, state: dict) -> _Progress:
        return _Progress(self.dqn.with_state(state["dqn"]), state["loss"], state["q"])


def _train(group: Group, folder: Path | None, checkpoint_every: int, progress=None):
    """Train ``group``, resuming from ``folder/checkpoints`` and checkpointing there every
    ``checkpoint_every`` chunks (no folder: neither). Returns its metrics
    (:func:`summarize_group`) and the training seconds, those before a resume included."""
    method, n_step, horizon, dataset, width, depth = group.key
    lock = cl.make_lock(horizon, group.lock_seed)
    n_chunks = group.steps // group.eval_interval
    chunk_fn = make_chunk_fn(lock, group.dqn, dataset, group.n_data, group.eval_interval)
    runs = len(group.members)
    saved = _Progress(init_states(lock, group.dqn, group.members), jnp.zeros((n_chunks, runs), jnp.float32),
                      jnp.zeros((n_chunks, runs, lock.horizon, 2), jnp.float32))
    start, seconds = 0, 0.0
    mgr = checkpoints.Manager(folder / "checkpoints") if folder is not None else None
    try:
        step = mgr.latest_step() if mgr is not None else None
        if step is not None:
            saved, loop = mgr.restore(step, saved)
            start, seconds = int(loop["chunk"]), float(loop["train_seconds"])
            if progress is not None:
                progress.update(start * group.eval_interval)
        t0 = time.time() - seconds
        states, loss_hist, q_hist = saved.dqn, np.array(saved.loss), np.array(saved.q)
        train_keys = jnp.stack([jax.random.key_data(jax.random.fold_in(jax.random.key(r.seed), 1))
                                for r in group.members])
        fold = jax.jit(jax.vmap(lambda k, c: jax.random.fold_in(jax.random.wrap_key_data(k), c), in_axes=(0, None)))
        for c in range(start, n_chunks):
            states, loss, q = chunk_fn(states, fold(train_keys, c))
            loss_hist[c], q_hist[c] = np.asarray(loss), np.asarray(q)
            if not np.all(np.isfinite(loss_hist[c])):
                raise FloatingPointError(f"non-finite TD loss in group {group.key} at step "
                                         f"{(c + 1) * group.eval_interval}")
            if progress is not None:
                progress.update(group.eval_interval)
            if mgr is not None and (c + 1) % checkpoint_every == 0 and c + 1 < n_chunks:
                mgr.save((c + 1) * group.eval_interval, _Progress(states, loss_hist, q_hist),
                         {"chunk": c + 1, "train_seconds": time.time() - t0})
    finally:
        if mgr is not None:
            mgr.close()
    # One [runs] / [runs, H, 2] array per chunk, stacked as they come from the loop.
    metrics = summarize_group(lock, group.eval_interval, np.stack(list(loss_hist), 1), np.stack(list(q_hist), 1))
    return metrics, time.time() - t0


def summarize_group(lock: cl.Lock, eval_interval: int, losses, qs) -> dict:
    """Per run, from per-chunk losses ``[R, C]`` and Q values ``[R, C, H, 2]``: the curves
    (step, success of the greedy policy, chunk loss, Q error at the correct actions averaged
    over positions) and the final Q error per position before the goal."""
    qstar = np.asarray(cl.q_star(lock))
    answers = np.asarray(lock.answers)
    pos = np.arange(lock.horizon - 1)
    eval_steps = eval_interval * np.arange(1, losses.shape[1] + 1)
    per_pos, curves = [], []
    for r in range(losses.shape[0]):
        succ = np.array([float(cl.greedy_success(lock, jnp.asarray(q))) for q in qs[r]])
        q_at = qs[r][:, pos, answers[:-1]]                       # [C, H-1]
        err = np.abs(q_at - qstar[pos, answers[:-1]][None])      # [C, H-1]
        per_pos.append(err[-1])
        curves.append({"step": eval_steps, "success": succ, "loss": losses[r], "q_error": err.mean(axis=1)})
    return {"per_position": per_pos, "curves": curves}


def run_rows(metrics: dict, steps: int) -> list[dict]:
    """Each run's summary: success averaged over evaluations and at the last one, TD error (mean
    chunk loss over the last 20% of steps), Q error (at the end, averaged over positions)."""
    rows = []
    for cur, err in zip(metrics["curves"], metrics["per_position"]):
        late = cur["step"] > 0.8 * steps
        rows.append({"success": float(cur["success"].mean()), "final_success": float(cur["success"][-1]),
                     "td_error": float(cur["loss"][late].mean()), "q_error": float(err.mean())})
    return rows


def _write_logs(folder: Path, group: Group, metrics: dict) -> None:
    curves, per_pos = [], []
    for i, (run, cur, err) in enumerate(zip(group.members, metrics["curves"], metrics["per_position"])):
        ids = {"run": i, "seed": run.seed, "lr": run.lr, "tau": run.tau}
        curves.append(pd.DataFrame({**ids, "step": cur["step"], "success": cur["success"].astype(np.float64),
                                    "td_loss": cur["loss"].astype(np.float64),
                                    "q_error": cur["q_error"].astype(np.float64)}))
        per_pos.append(pd.DataFrame({**ids, "step": group.steps, "position": np.arange(len(err)),
                                     "q_error": err.astype(np.float64)}))
    pd.concat(curves).to_csv(folder / GROUP_FILES[0], index=False)
    pd.concat(per_pos).to_csv(folder / GROUP_FILES[1], index=False)


def load_group(folder: str | Path) -> dict:
    """A finished group's folder read back: ``group`` (its ``run.json``), per run ``rows``
    (:func:`run_rows`), ``curves`` and ``per_position`` (the float32 metrics, exactly as
    trained), ``train_seconds`` and ``trained_at`` (the commit it trained at)."""
    folder = Path(folder)
    spec = json.loads((folder / sweep.SPEC).read_text())
    done = json.loads((folder / sweep.DONE).read_text())
    commit = json.loads((folder / "provenance.json").read_text()).get("commit", "unknown")
    # pandas' default float parser reads back exactly what to_csv wrote (round trip)
    curves, per_pos = (pd.read_csv(folder / name) for name in GROUP_FILES)
    metrics = {"curves": [], "per_position": []}
    for i in range(len(spec["runs"])):
        c = curves[curves.run == i].sort_values("step")
        metrics["curves"].append({"step": c.step.to_numpy(), "success": c.success.to_numpy(np.float64),
                                  "loss": c.td_loss.to_numpy(np.float32), "q_error": c.q_error.to_numpy(np.float32)})
        p = per_pos[per_pos.run == i].sort_values("position")
        metrics["per_position"].append(p.q_error.to_numpy(np.float32))
    return {"group": spec, "rows": run_rows(metrics, spec["steps"]), **metrics,
            "train_seconds": float(done["summary"]["train_seconds"]), "trained_at": commit}


def train_group(cfg: ToyStudyConfig, members: list[Run], cache_dir: str | Path | None = None,
                progress=None) -> dict:
    """Train the group of ``members`` and return, for them, ``rows``, ``curves`` and
    ``per_position`` (see :func:`load_group`), ``train_seconds``, ``trained_at`` and
    ``from_cache``. With ``cache_dir``, the group is read back from its folder there when it
    has finished (its done.json verified; possibly trained for runs of another study or script
    with the same settings), else trained into it (:func:`hr.sweep.finish_run`: one writer, a
    damaged folder set aside), resuming from its checkpoints. ``progress``: a bar of
    :mod:`hr.progress` the steps are added to."""
    group = group_of(cfg, members)
    if cache_dir is None:
        metrics, seconds = _train(group, None, cfg.checkpoint_every, progress)
        return {"rows": run_rows(metrics, group.steps), **metrics, "members": members, "train_seconds": seconds,
                "trained_at": provenance.git_commit()["commit"], "from_cache": False}

    def work(g: Group, folder: Path) -> dict:
        metrics, seconds = _train(g, folder, cfg.checkpoint_every, progress)
        _write_logs(folder, g, metrics)
        shutil.rmtree(folder / "checkpoints", ignore_errors=True)  # a finished group keeps its logs only
        return {"train_seconds": seconds, "runs": len(g.members)}

    folder, cached = sweep.finish_run(group, cache_dir, work, verified=GROUP_FILES)
    return {**load_group(folder), "members": members, "from_cache": cached}


CONVERGED_TD_CHANGE = 0.20  # levelled off: the TD loss moved by less than a fifth over the last fifth


def _window_change(values, step, early: tuple[float, float], late: tuple[float, float]) -> float:
    """``(mean over late - mean over early) / mean over early`` of a curve, the windows given as
    ``(a, b]`` in steps; nan when a window has no point."""
    v, step = np.asarray(values, float), np.asarray(step)
    e = v[(step > early[0]) & (step <= early[1])]
    lt = v[(step > late[0]) & (step <= late[1])]
    if len(e) == 0 or len(lt) == 0:
        return float("nan")
    return float((lt.mean() - e.mean()) / max(e.mean(), 1e-12))


# (early, late) windows as fractions of the steps T: (a, b] and (c, T].
TD_WINDOWS = ((0.8, 0.85), (0.95, 1.0))  # the TD-convergence check: the ends of the last fifth
Q_WINDOWS = ((0.6, 0.8), (0.8, 1.0))  # the Q-levelling check at a constant lr: wider, Q errors fluctuate more


def _windows_change(values, step, steps: int, windows) -> float:
    (a, b), (c, _) = windows
    return _window_change(values, step, (a * steps, b * steps), (c * steps, np.inf))


def windows_label(windows) -> str:
    """``"60-80% to 80-100%"`` for :data:`Q_WINDOWS`."""
    return " to ".join(f"{round(100 * a)}-{round(100 * b)}%" for a, b in windows)


def td_change(loss, step, steps: int) -> float:
    """Relative change of the TD loss over the last 20% of training, ``(late - early) / early``
    (negative while it still falls): ``early`` is the mean chunk loss over steps
    ``(0.8T, 0.85T]``, ``late`` over the last 5%, ``(0.95T, T]`` (:data:`TD_WINDOWS`). ``loss``
    and ``step`` are per-chunk arrays of one run."""
    return _windows_change(loss, step, steps, TD_WINDOWS)


def q_change(q_error, step, steps: int, windows=Q_WINDOWS) -> float:
    """Relative change of the Q error between two windows, ``(late - early) / early``: whether
    the Q error itself has levelled off (pass a seed-mean curve). At a constant lr the windows
    are ``(0.6T, 0.8T]`` and ``(0.8T, T]`` (:data:`Q_WINDOWS`: the Q error fluctuates at its floor
    more than the TD loss does); when the lr is held at its annealed value over the last fifth,
    the study passes :data:`TD_WINDOWS` (:attr:`ToyStudyConfig.q_windows`), so that the check asks
    whether the Q error still moves at that fixed rate, not how it fell while the rate did."""
    return _windows_change(q_error, step, steps, windows)


def run_study(cfg: ToyStudyConfig, cache_dir: str | Path | None = None, progress: bool = True):
    """Train every group of the study (``cfg.workers`` at a time) and return three tables:
    ``summary`` (one row per run and study), ``positions`` (Q error per position),
    ``curves`` (per evaluation)."""
    groups = groups_of(cfg)
    cache = Path(cache_dir) if cache_dir is not None else None
    cached = {g.id for g in groups if cache is not None and sweep.finished_dir(cache, g) is not None}
    if cached and progress:  # cached work is one line, not a bar that never moves
        hr_progress.note(f"{len(cached)} of {len(groups)} training groups read back from the cache",
                         desc="toy_horizon")
    todo = len(groups) - len(cached)
    bar = hr_progress.bar(total=cfg.steps * todo, unit="steps", desc=f"toy_horizon: {todo} groups to train",
                          disable=not progress or todo == 0, smoothing=0.05, parts=todo, parts_unit="groups",
                          doing="training")

    def one(group: Group):
        if group.id in cached:
            return train_group(cfg, list(group.members), cache, progress=None)
        with bar.running(group.label):
            return train_group(cfg, list(group.members), cache, progress=bar)

    # Groups are independent programs: ``workers`` of them train at once in threads (jitted
    # calls release the GIL), the results are read back in the groups' order.
    with ThreadPoolExecutor(max_workers=max(1, min(cfg.workers, todo or 1))) as pool:
        outs = [pool.submit(one, g) for g in groups]
        outs = [f.result() for f in outs]
    bar.close()
    summary, positions, curves = [], [], []
    for out in outs:
        for run, row, err, cur in zip(out["members"], out["rows"], out["per_position"], out["curves"]):
            base = {"method": run.method, "n_step": run.n_step, "horizon": run.horizon,
                    "seed": run.seed, "width": run.width, "depth": run.depth, "lr": run.lr,
                    "tau": run.tau, "dataset": run.dataset, "steps": cfg.steps,
                    "batch_size": cfg.batch_size}
            for study in run.studies:
                summary.append({"study": study, **base, **row})
            positions.append(pd.DataFrame({**base, "position": np.arange(len(err)),
                                           "steps_to_goal": len(err) - np.arange(len(err)),
                                           "q_error": err}))
            curves.append(pd.DataFrame({**base, "step": cur["step"], "success": cur["success"],
                                        "td_loss": cur["loss"], "q_error": cur["q_error"]}))
    summary = pd.DataFrame(summary)
    summary["variant"] = summary.apply(lambda r: variant_label(cfg, r), axis=1)
    # Training time of every group, also when it was read back from the cache.
    summary.attrs["train_seconds"] = sum(out["train_seconds"] for out in outs)
    summary.attrs["groups"] = len(groups)
    summary.attrs["groups_from_cache"] = sum(bool(out["from_cache"]) for out in outs)
    summary.attrs["trained_at_commits"] = sorted({out["trained_at"] for out in outs})
    return summary, pd.concat(positions, ignore_index=True), pd.concat(curves, ignore_index=True)


def variant_label(cfg: ToyStudyConfig, row) -> str:
    """Name of a run's configuration for the ablation figure ("default", "width 1024", ...)."""
    if row["method"] != "1-step DQN":
        return f"{cfg.n_step}-step DQN"
    parts = []
    if row["width"] != cfg.width:
        parts.append(f"width {row['width']}")
    if row["lr"] != cfg.lr:
        parts.append(f"lr {row['lr']:g}")
    if row["tau"] != cfg.tau:
        parts.append(f"tau {row['tau']:g}")
    if row["dataset"] != "1step":
        parts.append(f"{cfg.n_step}-step data")
    return "1-step DQN" + (f" ({', '.join(parts)})" if parts else "")


def check_cfg(cfg) -> None:
    if not isinstance(cfg, ToyStudyConfig):
        raise ConfigError("expected a ToyStudyConfig")


RUN_KEYS = ["method", "horizon", "dataset", "width", "lr", "tau", "seed"]  # the columns naming one run


def convergence(curves: pd.DataFrame, summary: pd.DataFrame, steps: int) -> pd.DataFrame:
    """Per run of the horizon study: its TD loss's relative change over the last 20% of
    training (:func:`td_change`), whether that is within ``CONVERGED_TD_CHANGE``, and whether
    its greedy policy solved the lock at the last evaluation (the targets crossed the chain)."""
    keys = RUN_KEYS
    runs = summary[summary.study == "horizon"][keys + ["final_success"]].drop_duplicates(keys)
    rows = []
    for key, g in curves.merge(runs[keys], on=keys).groupby(keys):
        g = g.sort_values("step")
        rows.append({**dict(zip(keys, key)), "td_change": td_change(g.td_loss, g.step, steps)})
    out = pd.DataFrame(rows).merge(runs, on=keys)
    out["levelled_off"] = out.td_change.abs() < CONVERGED_TD_CHANGE
    return out


def horizon_table(summary: pd.DataFrame, curves: pd.DataFrame, steps: int, q_windows=Q_WINDOWS) -> pd.DataFrame:
    """Per horizon of the main study (means over seeds): success, TD error and Q error of
    both learners, the ratios 1-step / n-step of the TD and Q errors, the largest |TD change|
    over the last 20% of training among each learner's runs, and ``converged``: every run of
    both learners levelled off and solved the lock at the end."""
    hz = summary[summary.study == "horizon"]
    m = hz.groupby(["horizon", "method"])[["success", "final_success", "td_error", "q_error"]].mean().unstack()
    conv = convergence(curves, summary, steps)
    worst = conv.groupby(["horizon", "method"]).td_change.apply(lambda v: float(v.abs().max())).unstack()
    ok = conv.groupby("horizon").apply(lambda g: bool(g.levelled_off.all() and (g.final_success == 1).all()))
    t = pd.DataFrame(index=m.index)
    for col in ("success", "td_error", "q_error"):
        t[f"{col}_1step"], t[f"{col}_nstep"] = m[(col, "1-step DQN")], m[(col, "n-step DQN")]
    t["td_ratio"] = t.td_error_1step / t.td_error_nstep
    t["q_ratio"] = t.q_error_1step / t.q_error_nstep
    t["td_change_1step"], t["td_change_nstep"] = worst["1-step DQN"], worst["n-step DQN"]
    t["converged"] = ok.reindex(t.index).fillna(False).astype(bool)
    qc = {}
    if "q_error" in curves:
        main = curves.merge(hz[RUN_KEYS].drop_duplicates(), on=RUN_KEYS)
        for (h, method), g in main.groupby(["horizon", "method"]):
            mean = g.groupby("step").q_error.mean()
            qc[h, method] = q_change(mean.to_numpy(), mean.index.to_numpy(), steps, q_windows)
    for col, method in (("q_change_1step", "1-step DQN"), ("q_change_nstep", "n-step DQN")):
        t[col] = [qc.get((h, method), float("nan")) for h in t.index]
    t["q_levelled"] = (t.q_change_1step.abs() < CONVERGED_TD_CHANGE) & (t.q_change_nstep.abs() < CONVERGED_TD_CHANGE)
    return t


def lr_label(cfg: ToyStudyConfig) -> str:
    """The learning rate and its schedule in words."""
    d = cfg.lr_decay
    if not d["lr_decay_steps"]:
        return f"constant lr {cfg.lr:g}"
    return (f"lr {cfg.lr:g}, cosine-annealed to {d['lr_final']:.0%} of it by step {d['lr_decay_steps']:,}"
            + (" and held there" if d["lr_decay_steps"] < cfg.steps else ""))


def preset_scope(cfg: ToyStudyConfig) -> str:
    """One Markdown bullet saying what a preset trains, every number from its parameters."""
    short = plotting.short_number
    hs = ", ".join(str(h) for h in cfg.horizons)
    abl = (f"ablations at H = {', '.join(str(h) for h in cfg.ablation_horizons)} (widths "
           f"{', '.join(str(w) for w in cfg.ablation_widths)}, lr {', '.join(f'{v:g}' for v in cfg.ablation_lrs)}, "
           f"tau {', '.join(f'{v:g}' for v in cfg.ablation_taus)}), the {cfg.n_step}-step dataset at H = "
           f"{', '.join(str(h) for h in cfg.dataset_horizons)}")
    return (f"- **`{cfg.preset}`**: H = {hs}; n = {cfg.n_step}; [{cfg.width}] x {cfg.depth} networks, batch "
            f"{cfg.batch_size}, {short(cfg.steps)} steps, evaluated every {short(cfg.eval_interval)}; {lr_label(cfg)}, "
            f"tau {cfg.tau:g}; {cfg.seeds} seeds; {abl}.")


def scope(cfg: ToyStudyConfig) -> str:
    """This run's preset and, when it is not the ``paper`` preset, the paper's (the notebook's
    defaults under ``papermill_params/toy_horizon/paper.yaml``), from their parameters."""
    lines = [preset_scope(cfg)]
    if cfg.preset != "paper":
        lines.append(preset_scope(build(ToyStudyConfig, {**notebook_defaults("toy_horizon"),
                                                          **load_preset("toy_horizon", "paper")})))
    return "\n".join(lines)


def _pct(v: float) -> str:
    return "n/a (too few evaluations)" if v != v else f"{v:.0%}"


def _signed(v: float) -> str:
    return "n/a" if v != v else f"{v:+.0%}"


def falloff(table: pd.DataFrame, method: str, level: float = 0.5):
    """The smallest horizon at which ``method``'s success (averaged over training) is below
    ``level``; None if it stays at or above it at every horizon of the study."""
    col = "success_1step" if method.startswith("1") else "success_nstep"
    below = table.index[table[col] < level]
    return int(below.min()) if len(below) else None


# A run that did not fit its own targets: its TD error at the end of training is this large (a
# trained run's is about 1e-3 or less on the lock) and says nothing about the change it tests.
UNTRAINED_TD_ERROR = 0.01


def untrained(summary: pd.DataFrame) -> pd.DataFrame:
    """Per study, variant and horizon of the ablation and dataset studies: the mean success,
    TD error and Q error over seeds and ``trained``: every seed's TD error below
    :data:`UNTRAINED_TD_ERROR`."""
    df = summary[summary.study.isin(["ablation", "dataset"])]
    if df.empty or "variant" not in df:
        return pd.DataFrame(columns=["study", "variant", "horizon", "success", "final_success", "td_error",
                                     "q_error", "trained"])
    g = df.groupby(["study", "variant", "horizon"], sort=False)
    out = g[["success", "final_success", "td_error", "q_error"]].mean()
    out["trained"] = g.td_error.max() < UNTRAINED_TD_ERROR
    return out.reset_index()


def ablation_reading(summary: pd.DataFrame) -> list[str]:
    """The ablations' lines of the reading: per variant its success, TD and Q error, and, for
    a variant whose runs did not train (:func:`untrained`), that caveat instead of a result."""
    t = untrained(summary)
    if t.empty:
        return []
    lines = ["\nAblations (figures `toy_abl`, `toy_data_abl`):"]
    for r in t.itertuples(index=False):
        head = (f"- {r.study}, {r.variant}, H = {r.horizon}: success {r.success:.2f}, TD error {r.td_error:.3g}, "
                f"Q error {r.q_error:.3g}")
        if r.trained:
            lines.append(head + ".")
        else:
            lines.append(head + f": **did not train** (a seed's TD error at the end of training is at least "
                         f"{UNTRAINED_TD_ERROR:g}: the network never fit its own targets), so this says "
                         "nothing about the setting; not a result that it leaves the lock unsolved.")
    return lines


# The claim tests on errors: hr.stats' claim rule (Welch's t, 4 seeds a side) on log10 of the
# per-seed errors, since they span orders of magnitude and the paper reads them as ratios; equal
# to within a factor 3 (the tie band), and for the trend of the Q-error ratio over horizons
# flat to within a factor 2 per decade of H.
ERROR_TIE = float(np.log10(3.0))
RATIO_TREND_MARGIN = float(np.log10(2.0))
ERROR_RULE = ("errors are compared on log10 of each seed's value by the claim rule (Welch's t at 5%, at least "
              f"{stats.MIN_SEEDS} seeds a side; equal when the interval of the difference lies within a "
              "factor 3); the Q-error ratio's trend is each seed's least-squares slope of log10(1-step Q error / "
              "n-step Q error), seed k of each learner paired, on log10 H, by the one-sample t test (flat "
              "within a factor 2 per decade)")


def error_claims(summary: pd.DataFrame, horizon: int) -> dict[str, stats.Comparison]:
    """At ``horizon`` of the main study: ``{"q": ..., "td": ...}``, the claim "1-step DQN's
    error is above n-step DQN's" judged by :data:`ERROR_RULE` (:func:`hr.stats.compare` of
    the per-seed log10 errors)."""
    hz = summary[(summary.study == "horizon") & (summary.horizon == horizon)]
    side = {m: hz[hz.method == m] for m in ("1-step DQN", "n-step DQN")}
    return {k: stats.compare(np.log10(side["1-step DQN"][col].to_numpy(float)),
                             np.log10(side["n-step DQN"][col].to_numpy(float)), tie_margin=ERROR_TIE,
                             scale="log10")
            for k, col in (("q", "q_error"), ("td", "td_error"))}


def ratio_trend(summary: pd.DataFrame) -> tuple[str, stats.Interval | None, float]:
    """Whether the Q-error ratio grows with the horizon (:data:`ERROR_RULE`): the verdict of
    :func:`hr.stats.one_sample` ("above": it grows), the interval of the mean slope (log10 of
    the ratio per decade of H) and p; ``("cannot tell", None, nan)`` when no seed has both
    learners at 3 horizons or more."""
    hz = summary[summary.study == "horizon"]
    q = hz.pivot_table(index=["seed", "horizon"], columns="method", values="q_error")
    ratio = np.log10(q["1-step DQN"] / q["n-step DQN"]).dropna().reset_index(name="r")
    slopes, _, spans = stats.seed_slopes(ratio.rename(columns={"horizon": "size"}), "r")  # per decade of H
    slopes = [b for b, k in zip(slopes, spans) if k >= stats.MIN_SIZES]
    return stats.one_sample(slopes, RATIO_TREND_MARGIN) if slopes else ("cannot tell", None, float("nan"))


def claims_table(summary: pd.DataFrame, horizons: pd.DataFrame) -> pd.DataFrame:
    """The reading's claim tests as a table (``claims.csv``), one row each: 1-step DQN's Q and
    TD error against n-step DQN's at the largest converged horizon of ``horizons``
    (:func:`horizon_table`; none converged: no such rows), and the Q-error ratio's trend over
    the horizons; the verdict, the factor (1-step over n-step by geometric mean, or the ratio's
    change per decade of H) with its 95% interval, p and the seeds (:data:`ERROR_RULE`)."""
    cols = ["claim", "horizon", "verdict", "factor", "low", "high", "p", "seeds"]
    rows = []
    conv = horizons[horizons.converged]
    if len(conv):
        h = int(conv.index.max())
        for key, what in (("q", "Q error"), ("td", "TD error")):
            c = error_claims(summary, h)[key]
            rows.append({"claim": f"1-step DQN's {what} above n-step DQN's", "horizon": h, "verdict": c.verdict,
                         "factor": 10 ** c.diff, "low": 10 ** c.low, "high": 10 ** c.high, "p": c.p,
                         "seeds": min(c.n_a, c.n_b)})
    verdict, iv, p = ratio_trend(summary)
    rows.append({"claim": "Q-error ratio grows with H (per decade)", "horizon": float("nan"), "verdict": verdict,
                 "factor": 10 ** iv.mean if iv else float("nan"), "low": 10 ** iv.low if iv else float("nan"),
                 "high": 10 ** iv.high if iv else float("nan"), "p": p, "seeds": iv.n if iv else 0})
    return pd.DataFrame(rows, columns=cols)


def reading(cfg: ToyStudyConfig, summary: pd.DataFrame, curves: pd.DataFrame) -> str:
    """What this run shows, in Markdown, computed from its numbers: per horizon both TD errors,
    the ratio of the Q errors and whether both learners converged; the paper's three claims
    (similar TD errors, a Q error of 1-step DQN that grows with H relative to n-step DQN's, and
    1-step DQN's success falling off first) checked at the largest converged horizon."""
    t = horizon_table(summary, curves, cfg.steps, cfg.q_windows)
    qw = windows_label(cfg.q_windows)
    n = cfg.n_step
    lines = [f"Per horizon (converged: every run of both learners has a TD loss that moved by less than "
             f"{CONVERGED_TD_CHANGE:.0%} over the last 20% of training, and solves the lock at the end):"]
    for h, r in t.iterrows():
        lines.append(
            f"- H = {h}: TD error {r.td_error_1step:.3g} (1-step) vs {r.td_error_nstep:.3g} ({n}-step), "
            f"ratio {r.td_ratio:.2f}; Q error {r.q_error_1step:.3g} vs {r.q_error_nstep:.3g}, ratio "
            f"**{r.q_ratio:.2f}**; success {r.success_1step:.2f} vs {r.success_nstep:.2f}; largest |TD change| over "
            f"the last 20% {_pct(r.td_change_1step)} / {_pct(r.td_change_nstep)}: "
            f"{'converged' if r.converged else 'not converged'}; mean Q error moved "
            f"{_signed(r.q_change_1step)} / {_signed(r.q_change_nstep)} from {qw} of training.")
    conv = t[t.converged]
    if len(conv):
        h = int(conv.index.max())
        r = conv.loc[h]
        td_alike = 1 / 3 <= r.td_ratio <= 3
        lines.append(f"\nLargest converged horizon: H = {h}. TD errors {'are' if td_alike else 'are not'} "
                     f"within a factor 3 of each other (ratio {r.td_ratio:.2f}); 1-step DQN's Q error is "
                     f"{r.q_ratio:.2f}x n-step DQN's ({'at least' if r.q_ratio >= 3 else 'less than'} 3x).")
        claims = error_claims(summary, h)
        q_says, td_says = (claims[k].says(f"1-step DQN's {what}", "n-step DQN's")
                           for k, what in (("q", "Q error"), ("td", "TD error")))
        lines.append(f"Claim tests there: {q_says}; {td_says}.")
        if not r.q_levelled:
            lines.append(f"There the seed-mean Q errors still move ({_signed(r.q_change_1step)} 1-step, "
                         f"{_signed(r.q_change_nstep)} {n}-step, from {qw} of training) while the TD losses "
                         "have settled: a small TD error with a Q error still being corrected, so the ratio "
                         "is where training left it, not a floor.")
    else:
        lines.append("\nNo horizon converged by this criterion: the Q errors above mix bias with training "
                     "that has not finished, and the TD errors are not yet those of fitted learners.")
    lev = t[t.q_levelled]
    if len(lev):
        lines.append(f"Q errors levelled off for both learners (seed-mean Q error moved by less than "
                     f"{CONVERGED_TD_CHANGE:.0%} from {qw} of training) at "
                     f"H = {', '.join(str(h) for h in lev.index)}: there the Q-error ratio is "
                     f"{', '.join(f'{v:.2f}' for v in lev.q_ratio)} (what the learners settle at, not "
                     "training still crossing the chain).")
    else:
        lines.append(f"At no horizon have both learners' Q errors levelled off (seed-mean Q error moved by "
                     f"{CONVERGED_TD_CHANGE:.0%} or more from {qw} of training).")
    ratios = t.q_ratio.to_numpy()
    grows = bool(np.all(np.diff(ratios) > 0))
    rho = pd.Series(ratios).corr(pd.Series(np.log(t.index.to_numpy(float))), method="spearman")
    trend, iv, p = ratio_trend(summary)
    says = {"above": "it grows with H", "below": "it shrinks with H", "within": "it is flat with H (within a factor 2 "
            "per decade)", "cannot tell": "cannot tell whether it grows with H"}[trend]
    n_seeds = 0 if iv is None else iv.n
    per_decade = (f"x{10 ** iv.mean:.3g} per decade of H [x{10 ** iv.low:.3g}, x{10 ** iv.high:.3g}]"
                  if n_seeds >= 2 else f"x{10 ** iv.mean:.3g} per decade of H" if n_seeds
                  else "no seed at 3 horizons or more")
    lines.append(f"Q-error ratio across H = {', '.join(str(h) for h in t.index)}: "
                 f"{', '.join(f'{v:.2f}' for v in ratios)} ({'grows at every step' if grows else 'not monotone'}; "
                 f"Spearman rank correlation with H {rho:+.2f}); claim test: {says} ({per_decade}"
                 + ("" if np.isnan(p) else f", t test p {p:.3g}") + f", {stats.count(n_seeds, 'seed')}"
                 + (f"; a claim needs {stats.MIN_SEEDS}" if n_seeds < stats.MIN_SEEDS else "") + ").")
    f1, fn = falloff(t, "1-step"), falloff(t, "n-step")
    say = lambda f: f"H = {f}" if f is not None else f"no horizon up to {int(t.index.max())}"  # noqa: E731
    lines.append(f"Success (averaged over training) first falls below 0.5 at {say(f1)} for 1-step DQN and at "
                 f"{say(fn)} for {n}-step DQN.")
    lines += ablation_reading(summary)
    lines.append(f"\n(preset `{cfg.preset}`: {cfg.steps:,} steps, [{cfg.width}] x {cfg.depth}, batch "
                 f"{cfg.batch_size}, n = {n}, {cfg.seeds} seeds, {lr_label(cfg)}; {ERROR_RULE}.)")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def toy_env(lock, cols: int = 32):
    """The combination lock drawn as its chain: positions in reading order (snake layout),
    each cell coloured by its answer action, the start and goal marked."""
    H = lock.horizon
    answers = np.asarray(lock.answers).astype(float)
    cols = min(cols, H)
    rows = int(np.ceil(H / cols))
    grid = np.full((rows, cols), np.nan)
    coords = []
    for k in range(H):
        r, c = divmod(k, cols)
        c = c if r % 2 == 0 else cols - 1 - c
        grid[r, c] = answers[k]
        coords.append((r, c))
    colours = ("#d9f0d3", "#e7d4e8")  # the two actions (pale: no method's colour)
    fig, ax = plt.subplots(figsize=(plotting.PAGE_WIDTH, plotting.PAGE_WIDTH * rows / cols + 0.5))
    ax.imshow(grid, cmap=matplotlib.colors.ListedColormap(colours), vmin=0, vmax=1, aspect="equal")
    ys, xs = zip(*coords)
    ax.plot(xs, ys, color="k", lw=0.6, alpha=0.5)
    ax.scatter([xs[0]], [ys[0]], marker="o", s=60, c="white", edgecolors="k", zorder=3, label="start")
    ax.scatter([xs[-1]], [ys[-1]], marker="*", s=150, c="gold", edgecolors="k", zorder=3, label="goal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.grid(False)
    handles = [matplotlib.patches.Patch(color=colours[0], label="answer: action 0"),
               matplotlib.patches.Patch(color=colours[1], label="answer: action 1")]
    fig.tight_layout(pad=0.3)
    fig.legend(handles=handles + ax.get_legend_handles_labels()[0], loc="lower center",
               bbox_to_anchor=(0.5, 1.0), ncol=4, frameon=False, fontsize=7)
    fig.text(0.5, -0.01, f"combination lock, H = {H}, read along the chain from the start: the correct "
             "action moves one cell on, the wrong one returns to the start", ha="center", va="top", fontsize=7)
    return fig


def _styles(cfg_n_step: int, labels) -> dict:
    """1-step DQN and n-step DQN in their method styles, other 1-step variants in shades."""
    return plotting.styles_for(labels, methods={f"{cfg_n_step}-step DQN": "n-step DQN"})


def _n_step(summary: pd.DataFrame) -> int:
    n = summary.loc[summary.method == "n-step DQN", "n_step"]
    return int(n.iloc[0]) if len(n) else 0


def toy_horizon(summary: pd.DataFrame):
    """Success, TD error and Q error against the horizon, per method (mean over seeds and its
    95% interval over them)."""
    df = summary[summary.study == "horizon"]
    order = sorted(set(df.variant), key=lambda v: (v != "1-step DQN", v))
    styles = _styles(_n_step(summary), order)
    fig, axes = plotting.panel_grid(3, sharey=False)
    n = []
    for ax, (col, label) in zip(axes, [("success", "success rate"), ("td_error", "TD error"),
                                       ("q_error", "Q error |Q - Q*|")]):
        n.append(plotting.lines(ax, df, "horizon", col, "variant", order, styles, bounds=_bounds(col)))
        ax.set_xscale("log", base=2)
        ax.set_xticks(sorted(set(df.horizon)))
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.minorticks_off()
        ax.set_xlabel("horizon H")
        ax.set_ylabel(label)
        if col != "success":
            ax.set_yscale("log")
        else:
            ax.set_ylim(-0.05, 1.05)
    return plotting.finish(fig, styles, note=plotting.spread_note(n, bounded=False))


def _bounds(col: str) -> tuple[float, float]:
    """The range of a toy metric, for its intervals: a success rate in [0, 1], errors >= 0."""
    return (0.0, 1.0) if col in ("success", "final_success") else (0.0, float("inf"))


def toy_accumulation(positions: pd.DataFrame, summary: pd.DataFrame, horizons):
    """Q error at the correct action against the distance to the goal, per horizon, for the
    runs of the horizon study (default settings)."""
    keys = ["method", "horizon", "dataset", "width", "lr", "tau", "seed"]
    runs = summary[summary.study == "horizon"][keys + ["variant"]].drop_duplicates()
    df = positions.merge(runs, on=keys)
    df = df[df.horizon.isin(horizons)]
    hs = sorted(set(df.horizon))
    order = sorted(set(df.variant), key=lambda v: (v != "1-step DQN", v))
    styles = _styles(_n_step(summary), order)
    fig, axes = plotting.panel_grid(len(hs), sharey=False)
    n = []
    for ax, h in zip(axes, hs):
        n.append(plotting.lines(ax, df[df.horizon == h], "steps_to_goal", "q_error", "variant", order,
                                styles, markevery=max(1, h // 8), bounds=_bounds("q_error")))
        ax.set_title(f"H = {h}")
        ax.set_xlabel("steps to the goal")
        ax.set_ylabel("Q error at the correct action" if ax.get_subplotspec().is_first_col() else "")
    return plotting.finish(fig, styles, note=plotting.spread_note(n, bounded=False))


def _metric_bars(df, x, order, styles, title):
    """Bars of success and Q error, one panel per metric and horizon."""
    cells = [(h, col, label) for h in sorted(set(df.horizon)) for col, label in
             (("success", "success rate"), ("q_error", "Q error"))]
    fig, axes = plotting.panel_grid(len(cells), sharey=False)
    n = []
    for ax, (h, col, label) in zip(axes, cells):
        # a linear axis: bars are lengths (each labelled with its value, so a small one is read)
        n.append(plotting.bars(ax, df[df.horizon == h], x, col, order, styles,
                               fmt="{:.2f}" if col == "success" else "{:.3g}", bounds=_bounds(col)))
        ax.set_ylabel(label)
        ax.set_title(f"{title}, H = {h}")
        if col == "success":
            ax.set_ylim(0, 1.15)
    return plotting.finish(fig, note=plotting.spread_note(n, bounded=False, mark="whisker"))


def toy_abl(summary: pd.DataFrame):
    """1-step DQN under larger models, smaller lr and smaller tau, against n-step DQN."""
    df = summary[summary.study == "ablation"]
    # Default 1-step first, then its variants, then n-step DQN.
    order = sorted(set(df.variant), key=lambda v: (not v.startswith("1-step"), v != "1-step DQN", v))
    return _metric_bars(df, "variant", order, _styles(_n_step(summary), order), "ablations")


def toy_data_abl(summary: pd.DataFrame, n_step: int):
    """1-step DQN trained on the 1-step vs the n-step uniform dataset."""
    df = summary[summary.study == "dataset"].copy()
    # the 1-step dataset's runs are the default 1-step DQN: its name and style
    names = {"1step": "1-step DQN", "nstep": f"1-step DQN ({n_step}-step data)"}
    df["data"] = df.dataset.map(names)
    order = [names["1step"], names["nstep"]]
    styles = plotting.styles_for(order)
    return _metric_bars(df, "data", order, styles, "1-step DQN")


def redraw(folder: str | Path) -> list[str]:
    """Redraw a committed results folder's figures, its reading (``reading.md``) and its derived
    tables (``horizons.csv``, ``convergence.csv``) from its own CSVs (``summary.csv``,
    ``q_error_per_position.csv``, ``curves.csv``) and ``provenance.json``'s parameters, without
    training: the figures' style changes reach the committed results in seconds, where the
    notebook would retrain for lack of a cache. ``provenance.json`` gains a ``redrawn`` entry
    (the commit that drew them). Returns the files written."""
    folder = Path(folder)
    prov = json.loads((folder / "provenance.json").read_text())
    cfg = build(ToyStudyConfig, prov["parameters"])
    summary = pd.read_csv(folder / "summary.csv")
    positions = pd.read_csv(folder / "q_error_per_position.csv")
    # The notebook's curves are float32 (as trained): read back as such, the derived tables are its own.
    curves = pd.read_csv(folder / "curves.csv").astype({"td_loss": np.float32, "q_error": np.float32})
    plotting.style()
    figs = {"toy_env": toy_env(cl.make_lock(cfg.env_horizon, cfg.lock_seed)), "toy_horizon": toy_horizon(summary),
            "toy_accumulation": toy_accumulation(positions, summary, cfg.horizons), "toy_abl": toy_abl(summary),
            "toy_data_abl": toy_data_abl(summary, cfg.n_step)}
    written = []
    for name, fig in figs.items():
        for ext in ("png", "pdf"):
            fig.savefig(folder / f"{name}.{ext}", bbox_inches="tight", dpi=plotting.DPI)
            written.append(f"{name}.{ext}")
        plt.close(fig)
    horizon_table(summary, curves, cfg.steps, cfg.q_windows).to_csv(folder / "horizons.csv")
    convergence(curves, summary, cfg.steps).to_csv(folder / "convergence.csv", index=False)
    (folder / "reading.md").write_text(scope(cfg) + "\n\n" + reading(cfg, summary, curves) + "\n")
    written += ["horizons.csv", "convergence.csv", "reading.md"]
    prov["redrawn"] = {**provenance.git_commit(), "files": written,
                       "how": "hr.studies.toy_horizon.redraw: from this folder's CSVs, no training"}
    (folder / "provenance.json").write_text(json.dumps(prov, indent=2, default=str))
    return written
