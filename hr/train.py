"""One training loop for every agent: ``python -m hr.train`` or :func:`train`.

- ``K`` gradient steps per host round trip: sampling (:mod:`hr.sampling`, on the device) and
  the update are fused in one jitted loop (``jax.lax.fori_loop`` with a traced trip count,
  which XLA runs as the same loop ``lax.scan`` lowers to, but one compilation serves every
  chunk length, so logging, evaluation, checkpoints and shard swaps can fall on any step);
- shard rotation from the data layer (:class:`hr.data.ShardRotator`), each shard paired with
  its ``-val`` twin, on which the validation losses are computed at every logging step;
- metrics to ``train.csv`` (one row per logging step) and ``eval.csv`` (step 1 and every
  ``eval_interval``, from ``eval_from`` on, and the steps of ``eval_at``), checkpoints with
  orbax (:mod:`hr.checkpoints`), and resume: started again with the same command, a run
  continues from its newest checkpoint, the CSV rows written after that checkpoint are dropped
  and rewritten, so the files have neither gaps nor duplicates, and the numbers equal an
  uninterrupted run's (the batch of step ``i`` is drawn with ``fold_in(key, i)``, every other
  random number lives in the checkpointed agent);
- a non-finite loss stops the run with :class:`NonFiniteLossError` naming the loss and step;
- a progress bar with steps per second.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import dataclasses
import difflib
import functools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hr import locks, sampling
from hr import progress as hr_progress
from hr.agents.base import Agent, AgentConfig, HierarchicalConfig
from hr.checkpoints import Manager, latest_step
from hr.config import (
    NEUTRAL_SETTINGS,
    ConfigError,
    build,
    catches_interrupts,
    exit_status,
    logged_steps,  # noqa: F401 - re-exported: hr.train.logged_steps is the loop's schedule
    naming_file,
    parse_override,
    read_yaml,
    require,
    require_seed,
    to_dict,
)
from hr.data import DatasetError, ShardRotator, inspect_shard, load_shard, shard_paths, to_device, val_path
from hr.envs.ogbench_envs import eval_task_ids
from hr.evaluation import VecEnv, agent_policy, evaluate
from hr.methods import AGENTS, agent_config
from hr.sampling import RewardSamplingConfig, SamplingConfig
from hr.tasks import Task

# --------------------------------------------------------------------------------------------
# Config
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """A training run. ``env`` is the OGBench dataset name, or a task name (parsed once into
    :attr:`task`, a :class:`hr.tasks.Task`); it picks the evaluation env and the task's paper
    settings. A ``*-singletask-*`` name such as ``puzzle-3x3-play-singletask-task1-v0`` trains
    on the play shards' single-task rewards with no goals and evaluates the fixed task.
    ``data`` is the folder of shards, ``shards`` how many of them (1, 10, 100, 1000 = 1M .. 1B
    transitions; None: all)."""

    env: str = "puzzle-3x3-play-oraclerep-v0"
    data: str = "cache/datasets/puzzle-3x3-play-v0"  # where `python -m hr.envs.generate puzzle-3x3` writes
    agent: str = "sharsa"
    shards: int | None = None
    out: str = "cache/runs/default"
    seed: int = 0
    steps: int = 1_000_000
    batch_size: int = 1024
    log_interval: int = 10_000
    eval_interval: int = 250_000  # 0: no evaluation
    eval_from: int = 1  # evaluate at step 1 (if eval_from <= 1) and every eval_interval from this step on
    eval_at: tuple[int, ...] = ()  # extra evaluation steps, besides the eval_interval schedule
    save_interval: int = 250_000
    replace_interval: int | None = None  # None: the task's (1000, 4000 for humanoidmaze)
    steps_per_call: int = 1000  # K: gradient steps fused in one jitted call (at most)
    eval_episodes: int = 15
    eval_temperature: float = 0.0
    eval_workers: int = 0
    eval_max_steps: int | None = None  # None: the registered episode length
    progress: bool = True

    @functools.cached_property
    def task(self) -> Task:
        """The task ``env`` names, parsed once (here, when the config is checked)."""
        try:
            return Task.parse(self.env)
        except ConfigError as e:
            raise ConfigError(f"parameter 'env': {e}") from None

    def validate(self) -> None:
        trainable = [k for k, v in AGENTS.items() if isinstance(v, type) and issubclass(v, Agent)]
        require(self.agent in trainable, "agent",
                f"is unknown: '{self.agent}' (known: {', '.join(trainable)})")
        _check_env(self.task)
        for name in ("steps", "batch_size", "log_interval", "save_interval", "steps_per_call",
                     "eval_episodes"):
            require(getattr(self, name) >= 1, name, f"must be >= 1, got {getattr(self, name)}")
        require(self.eval_interval >= 0, "eval_interval", "must be >= 0")
        require(self.eval_from >= 1, "eval_from", f"must be >= 1, got {self.eval_from}")
        at = list(self.eval_at)
        require(all(isinstance(s, int) and not isinstance(s, bool) and 1 <= s <= self.steps for s in at),
                "eval_at", f"must be steps from 1 to steps ({self.steps}), got {at}")
        require(at == sorted(set(at)), "eval_at", f"must be in increasing order without repeats, got {at}")
        require_seed(self.seed)
        require(self.eval_temperature >= 0, "eval_temperature",
                f"must be >= 0 (0: the mean action), got {self.eval_temperature}")
        require(self.eval_max_steps is None or self.eval_max_steps >= 1, "eval_max_steps",
                f"must be >= 1 (or None: the registered episode length), got {self.eval_max_steps}")
        require(self.eval_workers >= 0, "eval_workers", "must be >= 0")
        require(self.replace_interval is None or self.replace_interval >= 0, "replace_interval",
                "must be >= 0")
        require(self.shards is None or self.shards >= 1, "shards", "must be >= 1")

    @property
    def rotation_interval(self) -> int:
        if self.replace_interval is not None:
            return self.replace_interval
        return self.task.replace_interval


def _check_env(task: Task) -> None:
    import gymnasium  # with OGBench: only when an environment name is checked
    import ogbench  # noqa: F401  (registers the environments)

    if task.env_name not in gymnasium.registry:
        raise ConfigError(f"parameter 'env': unknown environment '{task.dataset_name}' "
                          f"(no registered environment '{task.env_name}')")


def resolve(values: Mapping[str, Any] | None = None, overrides: Sequence[str] = ()):
    """``(TrainConfig, agent config)`` from a mapping (a YAML file's content) and
    ``key=value`` overrides. Train keys are :class:`TrainConfig` fields; agent keys go under
    ``agent_config:`` in the mapping, or as ``agent.key=value`` / bare ``key=value``
    overrides. Anything unknown or mistyped raises :class:`ConfigError` naming it."""
    values = dict(values or {})
    agent_values = values.pop("agent_config", None) or {}
    if not isinstance(agent_values, Mapping):
        raise ConfigError(f"parameter 'agent_config' must be a mapping of agent setting: value, "
                          f"got {agent_values!r}")
    agent_values = dict(agent_values)
    train_fields = {f.name for f in dataclasses.fields(TrainConfig)}
    train_values = dict(values)
    pending = []
    for text in overrides:
        key, value = parse_override(text)
        if key.startswith("agent."):
            agent_values[key[len("agent."):]] = value
        elif key in train_fields:
            train_values[key] = value
        else:
            pending.append((key, value))
    cfg = build(TrainConfig, train_values)
    agent_fields = {f.name for f in dataclasses.fields(AGENTS[cfg.agent].Config)}
    for key, value in pending:
        if key not in agent_fields:
            close = difflib.get_close_matches(key, sorted(train_fields | agent_fields), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(f"unknown parameter '{key}'{hint} for the run or agent "
                              f"'{cfg.agent}'")
        agent_values[key] = value
    return cfg, agent_config(cfg.agent, cfg.task, **agent_values)


# --------------------------------------------------------------------------------------------
# Batches on the device
# --------------------------------------------------------------------------------------------


def sampling_config(cfg: AgentConfig):
    """The data layer's :class:`hr.sampling.SamplingConfig` for an agent config: the paper's
    ``(cur, geom, traj, rand)`` ratios become ``(p_cur, p_traj, p_rand, geom_sample)``."""

    def ratios(r):
        cur, geom, traj, rand = r
        return cur, geom + traj, rand, geom > 0

    vc, vt, vr, vg = ratios(cfg.value_goals)
    ac, at, ar, ag = ratios(cfg.actor_goals)
    kwargs = dict(discount=cfg.discount, value_p_curgoal=vc, value_p_trajgoal=vt,
                  value_p_randomgoal=vr, value_geom_sample=vg, actor_p_curgoal=ac,
                  actor_p_trajgoal=at, actor_p_randomgoal=ar, actor_geom_sample=ag,
                  gc_negative=cfg.gc_negative)
    if isinstance(cfg, HierarchicalConfig):
        kwargs.update(subgoal_steps=cfg.subgoal_steps, actor_subgoal_steps=cfg.actor_subgoal_steps)
    return SamplingConfig(**kwargs)


def reward_sampling_config(cfg: AgentConfig, task: Task):
    """The reward-based sampler's settings for an agent on a single-task ``task`` (whose runs
    train on the shards' single-task rewards with no goals, :func:`hr.sampling.sample_reward_flat`):
    the agent's discount and ``n``, and the reward form its value loss needs (``'unit'`` values
    in [0, 1] for BCE critics, OGBench's raw rewards for regression ones; see
    :class:`hr.sampling.RewardSamplingConfig`)."""

    kwargs = dict(discount=cfg.discount, num_components=task.reward_components,
                  reward_form="unit" if getattr(cfg, "value_loss", None) == "bce" else "raw")
    if isinstance(cfg, HierarchicalConfig):
        kwargs.update(subgoal_steps=cfg.subgoal_steps, actor_subgoal_steps=cfg.actor_subgoal_steps)
    return RewardSamplingConfig(**kwargs)


def make_sampler(agent_cls, cfg: AgentConfig, batch_size: int, reward=None) -> Callable:
    """``sample(key, data) -> batch``: the data layer's flat or hierarchical sampler with the
    agent's goal ratios; pure and jittable. ``reward`` (a
    :class:`hr.sampling.RewardSamplingConfig`) gives the reward-based (single-task) samplers
    instead."""

    if reward is not None:
        fn = (sampling.sample_reward_hierarchical if agent_cls.HIERARCHICAL
              else sampling.sample_reward_flat)
        return lambda key, data: fn(key, data, reward, batch_size)
    scfg = sampling_config(cfg)
    fn = sampling.sample_hierarchical if agent_cls.HIERARCHICAL else sampling.sample_flat
    return lambda key, data: fn(key, data, scfg, batch_size)


def without_goals(policy: Callable, width: int) -> Callable:
    """A policy that ignores the environment's goal and passes the constant zero goal of
    ``width`` columns the reward-based batches gave the agent."""

    def no_goal_policy(observations, goals, keys):
        return policy(observations, np.zeros((len(observations), width), np.float32), keys)

    return no_goal_policy


def step_key(base_key, step):
    """The batch key of gradient step ``step`` (1-based): ``fold_in(base, step)``."""
    return jax.random.fold_in(base_key, step)


def make_chunk(sample: Callable):
    """``run(agent, data, base_key, start, num) -> (agent, info, bad_step, bad_info)``.

    Runs gradient steps ``start + 1 .. start + num`` in one jitted loop; ``info`` is the last
    step's metrics, ``bad_step`` the first step with a non-finite metric (-1: none) and
    ``bad_info`` its metrics. ``num`` is traced, so one compilation serves every length.
    """

    def one(agent, data, key):
        return agent.update(sample(key, data))

    def run(agent, data, base_key, start, num):
        info0 = jax.tree_util.tree_map(
            lambda s: jnp.zeros(s.shape, s.dtype),
            jax.eval_shape(one, agent, data, base_key)[1])

        def body(i, carry):
            agent, info, bad_step, bad_info = carry
            step = start + i + 1
            agent, info = one(agent, data, step_key(base_key, step))
            finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(v)) for v in info.values()]))
            first_bad = (bad_step < 0) & ~finite
            bad_step = jnp.where(first_bad, step, bad_step)
            bad_info = jax.tree_util.tree_map(lambda b, v: jnp.where(first_bad, v, b),
                                              bad_info, info)
            return agent, info, bad_step, bad_info

        carry = (agent, info0, jnp.int32(-1), info0)
        return jax.lax.fori_loop(0, num, body, carry)

    donate = (0,) if jax.default_backend() != "cpu" else ()
    return jax.jit(run, donate_argnums=donate)


def make_validation(sample: Callable):
    """``val(agent, val_data, key) -> info``: the losses on a batch of the ``-val`` shard."""

    def val(agent, data, key):
        batch_key, loss_key = jax.random.split(key)
        _, info = agent.total_loss(agent.params, sample(batch_key, data), loss_key)
        return info

    return jax.jit(val)


@functools.lru_cache(maxsize=16)
def compiled_functions(agent_cls, agent_cfg, batch_size: int, reward=None):
    """``(sample, jitted sample, chunk, validation)`` for an agent class, config and batch
    size (and reward-based sampling settings); cached, so runs of the same agent in one
    process (resume, sweeps, notebooks) reuse the compiled programs instead of compiling them
    again."""
    sample = make_sampler(agent_cls, agent_cfg, batch_size, reward)
    return sample, jax.jit(sample), make_chunk(sample), make_validation(sample)


# --------------------------------------------------------------------------------------------
# CSV logs that survive a kill
# --------------------------------------------------------------------------------------------


class CsvLog:
    """Rows keyed by ``step``; written with a flush per row. :meth:`truncate` drops the rows
    after a step (atomically: temporary file + rename), which is what resume needs."""

    def __init__(self, path: Path):
        self.path = path
        self.fields: list[str] | None = None
        if path.exists():
            with path.open(newline="") as f:
                reader = csv.reader(f)
                self.fields = next(reader, None)

    def rows(self) -> list[dict]:
        if not self.path.exists():
            return []
        with self.path.open(newline="") as f:
            return list(csv.DictReader(f))

    def truncate(self, last_step: int) -> None:
        if not self.path.exists():
            return
        # Complete rows only (a kill can cut the last line short), up to ``last_step``.
        keep = [r for r in self.rows()
                if None not in r.values() and None not in r and (r.get("step") or "").isdigit()
                and int(r["step"]) <= last_step]
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        with tmp.open("w", newline="") as f:
            if self.fields:
                w = csv.DictWriter(f, self.fields)
                w.writeheader()
                w.writerows(keep)
        os.replace(tmp, self.path)
        if not keep and not self.fields:
            self.path.unlink()

    def write(self, row: dict) -> None:
        if self.fields is None:
            self.fields = list(row)
            with self.path.open("w", newline="") as f:
                csv.DictWriter(f, self.fields).writeheader()
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, self.fields, extrasaction="ignore").writerow(row)
            f.flush()
            os.fsync(f.fileno())


# --------------------------------------------------------------------------------------------
# The loop
# --------------------------------------------------------------------------------------------


class NonFiniteLossError(FloatingPointError):
    """A loss or metric became NaN or infinite. The message names it and the step."""


@dataclasses.dataclass
class RunResult:
    out: Path
    steps: int
    agent: Any
    train_rows: list[dict]
    eval_rows: list[dict]
    resumed_from: int | None
    seconds: float


def _is_eval_step(step: int, cfg: TrainConfig) -> bool:
    """Evaluations: step 1 (unless ``eval_from`` is later) and every ``eval_interval`` steps from
    ``eval_from`` on (figures that read only late evaluations need not pay for early ones), and
    the steps of ``eval_at`` (an early step a table reads, say, with the interval schedule kept
    for the late ones). :func:`hr.config.evaluation_steps` lists the same steps without JAX."""
    if step in cfg.eval_at:
        return True
    if cfg.eval_interval <= 0:
        return False
    if step == 1:
        return cfg.eval_from <= 1
    return step >= cfg.eval_from and step % cfg.eval_interval == 0


def _events(cfg: TrainConfig, rotation: int) -> Callable[[int], bool]:
    extra = frozenset(cfg.eval_at)

    def is_event(step: int) -> bool:
        return (step == 1 or step == cfg.steps or step % cfg.log_interval == 0
                or step % cfg.save_interval == 0
                or (cfg.eval_interval > 0 and step % cfg.eval_interval == 0)
                or (rotation > 0 and step % rotation == 0) or step in extra)

    return is_event


def _next_stop(step: int, cfg: TrainConfig, is_event) -> int:
    """The end of the chunk that starts after ``step``: the next event, at most K steps on."""
    end = min(step + cfg.steps_per_call, cfg.steps)
    for s in range(step + 1, end + 1):
        if is_event(s):
            return s
    return end


def _scalars(info: Mapping, prefix: str) -> dict:
    return {f"{prefix}{k}": float(np.asarray(v)) for k, v in info.items()}


def check_data(cfg: TrainConfig) -> list[Path]:
    """The shards a run uses, each checked from its headers with its ``-val`` twin (present,
    complete archives, the keys the run needs, lengths that agree, widths equal to the
    environment's): before any compilation and before anything is written to ``out``.
    Raises :class:`hr.data.DatasetError` naming the file."""

    paths = shard_paths(cfg.data, cfg.shards)
    shard_paths(cfg.data, cfg.shards, split="val")  # names a missing twin as such
    for p in paths:
        inspect_shard(p, cfg.task)
        inspect_shard(val_path(p), cfg.task)
    return paths


def _open_data(cfg: TrainConfig, rotation: int, start_index: int, paths: list[Path]):
    def prepare(p):
        return (to_device(load_shard(p, cfg.task)), to_device(load_shard(val_path(p), cfg.task)))

    return ShardRotator(paths, cfg.task, rotation, prepare=prepare, start=start_index)


def _run_config(cfg: TrainConfig, agent_cfg) -> dict:
    return {"train": to_dict(cfg), "agent": to_dict(agent_cfg)}


def _check_same_run(out: Path, record: dict) -> None:
    path = out / "config.json"
    if not path.exists():
        return
    try:
        old = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"{path}: unreadable run config ({e}); use another 'out' folder "
                          "or delete it") from None
    new = json.loads(json.dumps(record))
    ignore = {"progress", "eval_workers", "out"}
    # A setting added after the folder's run started reads as its neutral value there (the one
    # that reproduces the earlier behaviour, hr.config.NEUTRAL_SETTINGS).
    neutral = json.loads(json.dumps({"train": NEUTRAL_SETTINGS["train"], "agent": NEUTRAL_SETTINGS["agent_config"]}))
    missing = object()

    def value(settings: dict, part: str, k: str):
        v = settings.get(part, {}).get(k, missing)
        return neutral[part].get(k, missing) if v is missing else v

    diffs = [f"{part}.{k}" for part in ("train", "agent")
             for k in set(old.get(part, {})) | set(new.get(part, {}))
             if k not in ignore and value(old, part, k) != value(new, part, k)]
    if diffs:
        raise ConfigError(f"{out} holds a run with other settings ({', '.join(sorted(diffs))}); "
                          "use another 'out' folder or delete it")


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _check_logs_reach(out: Path, step: int, cfg: TrainConfig) -> None:
    """A checkpoint of ``step`` is saved after the rows of every logging step up to it, so
    ``train.csv`` must reach the last one; a gap (left by two processes that once shared the
    folder) cannot be filled by resuming, and is refused rather than kept."""
    want = step if step == cfg.steps else step - step % cfg.log_interval
    if want <= 0:
        return
    steps = [int(r["step"]) for r in CsvLog(out / "train.csv").rows()
             if (r.get("step") or "").isdigit()]
    if want not in steps:
        last = max((s for s in steps if s <= step), default=None)
        where = "has no rows" if last is None else f"stops at step {last}"
        raise ConfigError(
            f"{out}: train.csv {where} but the newest checkpoint is of step {step}: "
            f"the rows in between are lost and resuming cannot write them; delete {out} to start "
            "the run again")


def _latest_checkpoint(out: Path) -> int | None:
    return latest_step(out / "checkpoints")


def train(
    config: TrainConfig | Mapping[str, Any],
    agent: AgentConfig | Mapping[str, Any] | None = None,
    *,
    stop_after: int | None = None,
) -> RunResult:
    """Train ``config.agent`` on ``config.data`` and evaluate it on ``config.env``.

    ``agent`` is the agent's config (or overrides of the task's paper config). Resumes from
    the newest checkpoint in ``config.out`` when there is one. ``stop_after`` ends the
    session after that step, as if killed there (for tests of resume).

    One process at a time trains in ``config.out`` (:func:`hr.locks.hold`; a second one gets a
    :class:`hr.locks.LockedError` naming the first, a dead one's lock is taken over). The data
    are checked (:func:`check_data`, then the first shard in full) before anything is written
    there; ``config.json`` is written atomically.
    """
    cfg = config if isinstance(config, TrainConfig) else build(TrainConfig, config)
    if agent is None or isinstance(agent, Mapping):
        agent_cfg = agent_config(cfg.agent, cfg.task, **dict(agent or {}))
    else:
        agent_cfg = agent
    agent_cls = AGENTS[cfg.agent]
    if not isinstance(agent_cfg, agent_cls.Config):
        raise ConfigError(f"agent config {type(agent_cfg).__name__} does not belong to "
                          f"'{cfg.agent}' ({agent_cls.Config.__name__})")
    rotation = cfg.rotation_interval
    out = Path(cfg.out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with locks.hold(out, f"training {cfg.agent} on {cfg.env}"):
            return _train(cfg, agent_cfg, agent_cls, rotation, out, stop_after)
    finally:
        if created:  # a run that failed before writing anything leaves no folder behind
            with contextlib.suppress(OSError):
                out.rmdir()


def _train(cfg: TrainConfig, agent_cfg, agent_cls, rotation: int, out: Path,
           stop_after: int | None) -> RunResult:

    # Everything that can refuse the run does so before the first write to `out`.
    record = _run_config(cfg, agent_cfg)
    _check_same_run(out, record)
    paths = check_data(cfg)
    t_start = time.perf_counter()
    resumed_from = _latest_checkpoint(out)
    step = resumed_from or 0
    # Open one shard before the one of `step` and let the rotator's own swap land on it, so
    # its count of replace intervals matches the step (a resumed run then swaps on time).
    period = step // rotation if rotation > 0 else 0
    if resumed_from is not None:
        _check_logs_reach(out, resumed_from, cfg)
    rotator = _open_data(cfg, rotation, max(period - 1, 0), paths)
    try:
        rotator.maybe_swap(step)
        _write_atomic(out / "config.json", json.dumps(record, indent=1))
        ckpts = Manager(out / "checkpoints")
    except BaseException:
        rotator.close()
        raise
    train_log, eval_log = CsvLog(out / "train.csv"), CsvLog(out / "eval.csv")
    train_log.truncate(step)
    eval_log.truncate(step)

    key = jax.random.PRNGKey(cfg.seed)
    init_key, batch_key, val_key, eval_key = jax.random.split(key, 4)
    reward = reward_sampling_config(agent_cfg, cfg.task) if cfg.task.singletask else None
    sample, sample_jit, chunk, validate = compiled_functions(agent_cls, agent_cfg, cfg.batch_size,
                                                             reward)
    data, val_data = rotator.current
    example = sample_jit(init_key, data)
    agent = agent_cls.create(init_key, example, agent_cfg)
    # Reward-based runs: the agent saw constant zero goals; the env's goal is not shown to it.
    goal_width = None
    if reward is not None:
        goal_width = int(example["high_actor_goals" if agent_cls.HIERARCHICAL
                                 else "actor_goals"].shape[-1])
    if resumed_from is not None:
        agent, _ = ckpts.restore(resumed_from, agent)
    is_event = _events(cfg, rotation)
    venv = None
    if (cfg.eval_interval > 0 or cfg.eval_at) and cfg.eval_workers > 0:
        venv = VecEnv(cfg.task, len(eval_task_ids(cfg.task)) * cfg.eval_episodes, cfg.eval_workers)

    # Without progress (e.g. a run inside a sweep) nothing is printed; a side channel, when
    # hr.workbook set one, still gets the step counts (hr.progress).
    bar = hr_progress.bar(total=cfg.steps, initial=step, quiet=not cfg.progress, unit="steps",
                          dynamic_ncols=True, desc=f"{cfg.agent} {cfg.task.base} seed {cfg.seed}",
                          interval=30.0)
    last_log_time, last_log_step = time.perf_counter(), step
    try:
        while step < cfg.steps:
            data, val_data = rotator.maybe_swap(step)
            stop = _next_stop(step, cfg, is_event)
            t0 = time.perf_counter()
            agent, info, bad_step, bad_info = chunk(agent, data, batch_key, jnp.int32(step),
                                                    jnp.int32(stop - step))
            bad_step = int(bad_step)
            if bad_step >= 0:
                bad = {k: float(np.asarray(v)) for k, v in bad_info.items()}
                names = [k for k, v in bad.items() if not math.isfinite(v)]
                raise NonFiniteLossError(
                    f"non-finite loss at step {bad_step}: "
                    + ", ".join(f"'{k}' = {bad[k]}" for k in names)
                    + f" ({cfg.agent} on {cfg.env}, out={out})")
            dt = time.perf_counter() - t0
            bar.update(stop - step)
            bar.set_postfix(steps_per_s=f"{(stop - step) / max(dt, 1e-9):.1f}")
            step = stop

            if step % cfg.log_interval == 0 or step == cfg.steps:
                now = time.perf_counter()
                row = {"step": step, **_scalars(info, "train/"),
                       **_scalars(validate(agent, val_data, jax.random.fold_in(val_key, step)),
                                  "val/"),
                       "time/steps_per_s": (step - last_log_step) / max(now - last_log_time, 1e-9),
                       "time/elapsed_s": now - t_start,
                       "shard": rotator.index}
                train_log.write(row)
                last_log_time, last_log_step = now, step
            if _is_eval_step(step, cfg):
                policy = agent_policy(agent, cfg.eval_temperature)
                if goal_width is not None:
                    policy = without_goals(policy, goal_width)
                result = evaluate(policy, cfg.task,
                                  jax.random.fold_in(eval_key, step), episodes=cfg.eval_episodes,
                                  seed=cfg.seed * 7919 + step, workers=cfg.eval_workers,
                                  max_steps=cfg.eval_max_steps, venv=venv)
                eval_log.write({"step": step, **result.metrics(),
                                "time/eval_s": result.wall_seconds,
                                "time/episodes_per_s": result.episodes_per_second})
                bar.write(f"step {step}: overall success {result.overall:.3f} "
                          + " ".join(f"{k}:{v:.2f}" for k, v in result.per_goal.items()))
            if step % cfg.save_interval == 0 or step == cfg.steps:
                ckpts.save(step, agent, {"step": step, "shard": rotator.index})
            if stop_after is not None and step >= stop_after:
                break
    finally:
        bar.close()
        rotator.close()
        ckpts.close()
        if venv is not None:
            venv.close()
    return RunResult(out, step, agent, train_log.rows(), eval_log.rows(), resumed_from,
                     time.perf_counter() - t_start)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m hr.train",
        description="Train an offline goal-conditioned RL agent on OGBench-format shards.",
        epilog="Overrides: key=value for run settings (steps=100000) or agent settings "
               "(alpha=0.3, agent.actor_hidden=[256,256]). A YAML file holds run settings at "
               "the top level and agent settings under 'agent_config:'.",
    )
    p.add_argument("--env", help="OGBench dataset name, e.g. puzzle-3x3-play-oraclerep-v0")
    p.add_argument("--data", help="dataset folder (shards + -val twins)")
    p.add_argument("--shards", type=int, help="use the first k shards (default: all)")
    p.add_argument("--agent", help=f"one of {', '.join(AGENTS)}")
    p.add_argument("--out", help="run folder (CSV logs, checkpoints); rerun to resume")
    p.add_argument("--config", help="YAML file with settings")
    p.add_argument("overrides", nargs="*", help="key=value settings")
    return p


def _given(args) -> set[str]:
    """The settings the command line sets (over a ``--config`` file's), as the file's keys
    (:func:`hr.config.yaml_lines`): an override ``alpha=`` may be a run or an agent setting."""
    given = {name for name in ("env", "data", "shards", "agent", "out") if getattr(args, name) is not None}
    for text in args.overrides:
        key = text.split("=", 1)[0].strip()
        given |= {f"agent_config.{key[len('agent.'):]}"} if key.startswith("agent.") else {key, f"agent_config.{key}"}
    return given


@catches_interrupts
def main(argv: Sequence[str] | None = None) -> int:
    """The command line. Every error a user can cause (settings, data, a held run folder)
    ends as one line ``error: ...`` and exit status 2; a non-finite loss with status 3."""

    args = _parser().parse_intermixed_args(argv)
    values: dict = {}
    try:
        if args.config:
            values = read_yaml(args.config)
        for name in ("env", "data", "shards", "agent", "out"):
            if getattr(args, name) is not None:
                values[name] = getattr(args, name)
        cfg, agent_cfg = resolve(values, args.overrides)
    except ValueError as e:  # ConfigError, and the env name parser's errors
        message = str(e)
        if args.config and isinstance(e, ConfigError):
            message = naming_file(message, args.config, _given(args), prefixes=("", "agent_config."))
        print(f"error: {message}", file=sys.stderr)
        return 2
    try:
        check_data(cfg)  # fail before any work on a bad folder or shard
        result = train(cfg, agent_cfg)
    except NonFiniteLossError as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    except (ConfigError, DatasetError, locks.LockedError, OSError, KeyboardInterrupt) as e:
        if isinstance(e, OSError):
            # A failed checkpoint write leaves orbax futures whose error (reported here) asyncio
            # would log again at exit.
            import logging

            logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        return exit_status(e, f"train in {cfg.out}", f"interrupted; {cfg.out} resumes from its "
                           "last checkpoint when the same command is run again",
                           known=(DatasetError, locks.LockedError))
    last = result.eval_rows[-1] if result.eval_rows else {}
    print(f"{cfg.agent} on {cfg.env}: {result.steps} steps in {result.seconds:.0f} s; "
          f"logs in {result.out}"
          + (f"; last overall success {float(last['eval/overall_success']):.3f}" if last else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
