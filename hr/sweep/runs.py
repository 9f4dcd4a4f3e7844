"""What a run is: its fully resolved settings and their identity, and the grid of runs.

A *run* is one (agent, task, number of shards, seed, config variant). :func:`expand` turns a grid
into runs with their **fully resolved** configs (the agent's paper config for the task with the
overrides applied, the training-loop settings, the dataset's generation settings); the run's
identity is a hash of all of it (:attr:`Run.id`, :func:`digest`), so changing any setting makes
a new run and nothing stale is ever reused.

JAX is imported lazily here (inside :func:`expand` and :func:`default_train_config`, through
``hr.methods`` and ``hr.train``), so that spawned workers can set threading flags before it
starts (:mod:`hr.sweep.execute`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from hr import config
from hr.config import ConfigError, build
from hr.envs.generate import GENERATOR_VERSION, refusal
from hr.presets import resolve
from hr.tasks import Task

__all__ = [
    "DONE", "SPEC", "ERROR", "LOCK", "SESSIONS", "SWEEP_VERSION", "DataSpec", "Run", "RunFn", "digest",
    "NEUTRAL_SETTINGS", "ARCHIVED_FILES",
    "dataset_for_task", "default_train_config", "expand", "PER_RUN_FIELDS", "EXECUTION_FIELDS",
]

# Bump when the meaning of a run folder changes (what the training function writes): every run
# then gets a new identity instead of silently reusing folders of the old meaning.
SWEEP_VERSION = 1
DONE = "done.json"
SPEC = "run.json"
ERROR = "error.txt"
LOCK = ".lock"
SESSIONS = "sessions.json"  # the code each session that trained the folder started from

RunFn = Callable[["Run", Path], Any]

# Settings left out of a run's identity at the value that reproduces the earlier behaviour
# (hr.config.NEUTRAL_SETTINGS, where the training loop reads them too).
NEUTRAL_SETTINGS = config.NEUTRAL_SETTINGS
# The small files of a finished run that are archived (the checkpoints are not).
ARCHIVED_FILES = ("run.json", "done.json", "provenance.json", "config.json", "train.csv",
                  "eval.csv")


# --------------------------------------------------------------------------------------------
# What a run is
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class DataSpec:
    """Where a run's dataset lives and how it is made.

    ``generate=True``: shards are made by :func:`hr.envs.generate.generate` with these settings
    (``task`` is the generator's task name, ``cube-double``, ``pointmaze-medium``, ...);
    ``generate=False``: user-provided OGBench files (e.g. ``humanoidmaze``, whose data needs a
    learned expert) that must already be in ``folder``. A shard holds
    ``episodes_per_shard * episode_length`` training transitions.
    """

    task: str
    dataset_name: str
    folder: str
    episodes_per_shard: int = 1000
    episode_length: int = 1001
    seed: int = 0
    generate: bool = True

    @property
    def shard_transitions(self) -> int:
        return int(self.episodes_per_shard) * int(self.episode_length)

    def identity(self) -> dict:
        """What decides the data's content (not where it is stored)."""
        if not self.generate:
            return {"dataset_name": self.dataset_name, "files": Path(self.folder).name}
        return {"dataset_name": self.dataset_name, "task": self.task,
                "episodes_per_shard": int(self.episodes_per_shard),
                "episode_length": int(self.episode_length), "seed": int(self.seed),
                "generator_version": GENERATOR_VERSION}


def _jsonable(x):
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return _jsonable(dataclasses.asdict(x))
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if hasattr(x, "item") and callable(x.item):  # numpy scalars
        return x.item()
    return x


def _without_neutral(section: str, settings: Mapping[str, Any]) -> dict:
    neutral = _jsonable(NEUTRAL_SETTINGS.get(section, {}))
    return {k: v for k, v in _jsonable(settings).items() if not (k in neutral and v == neutral[k])}


def digest(obj) -> str:
    """The identity of a run: 16 hex digits of the SHA-256 of its resolved settings (JSON with
    sorted keys). Also names the toy study's training groups (:mod:`hr.studies.toy_horizon`)."""
    text = json.dumps(_jsonable(obj), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Run:
    """One training run with its fully resolved settings. ``id`` hashes all of them."""

    agent: str
    task: str
    num_shards: int
    seed: int
    agent_config: Mapping[str, Any]
    train: Mapping[str, Any]
    data: DataSpec
    variant: str = ""
    # How to run it, not what it computes (progress bars, evaluation worker processes):
    # not part of the identity.
    execution: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def identity(self) -> dict:
        return {"sweep_version": SWEEP_VERSION, "agent": self.agent, "task": self.task,
                "num_shards": int(self.num_shards), "seed": int(self.seed),
                "agent_config": _without_neutral("agent_config", self.agent_config),
                "train": _without_neutral("train", self.train), "data": self.data.identity()}

    @property
    def id(self) -> str:
        return digest(self.identity())

    @property
    def size(self) -> int:
        """Training transitions of the dataset this run trains on."""
        return int(self.num_shards) * self.data.shard_transitions

    @property
    def label(self) -> str:
        v = f" [{self.variant}]" if self.variant else ""
        return f"{self.agent}{v} {self.task} {self.num_shards} shard(s) seed {self.seed}"

    def to_json(self) -> dict:
        return {"id": self.id, "label": self.label, "variant": self.variant, "size": self.size,
                **self.identity(), "data": dataclasses.asdict(self.data),
                "execution": _jsonable(self.execution)}

    @classmethod
    def from_json(cls, d: Mapping) -> Run:
        return cls(agent=d["agent"], task=d["task"], num_shards=int(d["num_shards"]),
                   seed=int(d["seed"]), agent_config=d["agent_config"], train=d["train"],
                   data=DataSpec(**d["data"]), variant=d.get("variant", ""),
                   execution=d.get("execution", {}))


# --------------------------------------------------------------------------------------------
# Grid expansion
# --------------------------------------------------------------------------------------------

def dataset_for_task(task: Task, dataset_root: str | os.PathLike = "cache/datasets",
                     episodes_per_shard: int = 1000, episode_length: int = 1001, seed: int = 0,
                     folder: str | os.PathLike | None = None) -> DataSpec:
    """The dataset of ``task`` (``Task.parse('puzzle-3x3')``): OGBench's dataset name
    (:attr:`hr.tasks.Task.dataset_name`), and its folder ``<dataset_root>/<files name>``
    (``puzzle-3x3-play-v0``; for ``'puzzle-3x3-singletask-task1'``: the single-task name and the
    *same* folder as ``'puzzle-3x3'``, whose rewards are computed when a shard is loaded) (a
    suffix names non-default generation settings so that different settings never share a
    folder). A task whose data cannot be generated here (``humanoidmaze``, ``antmaze``) needs
    ``folder`` holding OGBench's files."""
    if not task.generatable and folder is None:
        raise ConfigError(f"task '{task.base}': {refusal(task)}")
    if folder is None:
        suffix = ""
        if (episodes_per_shard, episode_length, seed) != (1000, 1001, 0):
            suffix = f"-e{episodes_per_shard}-l{episode_length}-s{seed}"
        folder = resolve(dataset_root) / f"{task.files_name}{suffix}"
    # A single-task run reads its base task's shards: the data's task is the base task.
    return DataSpec(task=task.base, dataset_name=task.dataset_name, folder=str(folder),
                    episodes_per_shard=int(episodes_per_shard), episode_length=int(episode_length),
                    seed=int(seed), generate=task.generatable)


# TrainConfig fields the sweep sets per run, or that change how a run executes but not its
# numbers: they are not part of the resolved training settings that make a run's identity.
PER_RUN_FIELDS = ("env", "data", "agent", "shards", "out", "seed")
EXECUTION_FIELDS = ("progress", "eval_workers")


def default_train_config(task: Task, agent: str, overrides: Mapping[str, Any]) -> dict:
    """The training-loop settings (:class:`hr.train.TrainConfig`) of ``agent`` on ``task`` with
    ``overrides``, fully resolved (defaults included, so they are part of the run's identity).

    ``steps`` defaults to the task's paper value (:attr:`hr.tasks.Task.train_steps`) and
    ``replace_interval`` to the task's shard replace interval.
    """
    from hr import train  # JAX: lazily, after a worker's thread flags (module docstring)

    taken = sorted(set(overrides) & set(PER_RUN_FIELDS + EXECUTION_FIELDS))
    if taken:
        raise ConfigError(f"training setting(s) {taken} are set by the sweep per run "
                          f"({', '.join(PER_RUN_FIELDS)}) or are execution options "
                          f"({', '.join(EXECUTION_FIELDS)}: pass them as 'execution')")
    values = {"steps": task.train_steps, **overrides}
    values.update(env=task.dataset_name, agent=agent)
    try:
        cfg = build(train.TrainConfig, values)
    except ConfigError as e:
        raise ConfigError(f"training settings of {agent} on {task.name}: {e}") from e
    out = {k: v for k, v in dataclasses.asdict(cfg).items()
           if k not in PER_RUN_FIELDS + EXECUTION_FIELDS}
    out["replace_interval"] = cfg.rotation_interval
    return _jsonable(out)


def expand(
    agents: Sequence[str],
    tasks: Sequence[str | Task],
    num_shards: Sequence[int],
    seeds: Sequence[int],
    *,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    agent_overrides: Mapping[str, Mapping[str, Any]] | None = None,
    common_overrides: Mapping[str, Any] | None = None,
    train: Mapping[str, Any] | None = None,
    data: Mapping[str, Any] | None = None,
    data_folders: Mapping[str, str] | None = None,
    dataset_root: str | os.PathLike = "cache/datasets",
    train_config: Callable[[Task, str, Mapping[str, Any]], dict] | None = None,
    execution: Mapping[str, Any] | None = None,
) -> list[Run]:
    """Every combination of ``agents x tasks x num_shards x seeds x variants``, resolved.

    Each task name is parsed here, once (:meth:`hr.tasks.Task.parse`); the run records its
    short name (:attr:`hr.tasks.Task.name`).

    - the agent config is :func:`hr.agents.agent_config` ``(agent, task, **overrides)``, the
      overrides being ``common_overrides``, then ``agent_overrides[agent]``, then the variant's
      (``variants`` maps a label to overrides; default: one unnamed variant with none). A key
      an agent's config does not have is an error naming it;
    - the training settings are ``train`` resolved by ``train_config(task, agent, train)``
      (default: :func:`default_train_config`, the training module's config for the task);
    - the dataset is :func:`dataset_for_task` with ``data`` (``episodes_per_shard``,
      ``episode_length``, ``seed``) or the folder ``data_folders[task name]``;
    - ``execution`` (e.g. ``{"progress": False, "eval_workers": 2}``) goes to every run's
      training function but not into its identity.
    """
    from hr.methods import AGENTS, agent_config  # JAX: lazily (module docstring)

    for name, values in (("agents", agents), ("tasks", tasks), ("num_shards", num_shards),
                         ("seeds", seeds)):
        if isinstance(values, str | int) or not len(values):
            raise ConfigError(f"parameter '{name}' must be a non-empty list, got {values!r}")
    unknown = [a for a in agents if a not in AGENTS]
    if unknown:
        raise ConfigError(f"unknown agent(s) {unknown} in 'agents'; known: {', '.join(AGENTS)}")
    bad = [k for k in num_shards if int(k) < 1]
    if bad:
        raise ConfigError(f"parameter 'num_shards' must be >= 1, got {list(num_shards)}")
    for a in agent_overrides or {}:
        if a not in AGENTS:
            raise ConfigError(f"agent_overrides: unknown agent '{a}'; known: {', '.join(AGENTS)}")
    data = dict(data or {})
    unknown = set(data) - {"episodes_per_shard", "episode_length", "seed"}
    if unknown:
        raise ConfigError(f"unknown data setting(s) {sorted(unknown)}; "
                          "known: episodes_per_shard, episode_length, seed")
    variants = dict(variants) if variants else {"": {}}
    train_config = train_config or default_train_config
    runs = []
    for name in tasks:
        task = Task.parse(name)
        folders = data_folders or {}
        folder = folders.get(name, folders.get(task.name)) if isinstance(name, str) else folders.get(task.name)
        spec = dataset_for_task(task, dataset_root, folder=folder, **data)
        for agent in agents:
            for vname, vover in variants.items():
                over = {**(common_overrides or {}), **(agent_overrides or {}).get(agent, {}), **vover}
                try:
                    cfg = agent_config(agent, task, **over)
                except ConfigError as e:
                    raise ConfigError(f"{agent} on {task.name}{f' [{vname}]' if vname else ''}: {e}") from e
                tcfg = train_config(task, agent, dict(train or {}))
                for k in num_shards:
                    for seed in seeds:
                        runs.append(Run(agent=agent, task=task.name, num_shards=int(k), seed=int(seed),
                                        agent_config=_jsonable(cfg), train=tcfg, data=spec,
                                        variant=vname, execution=dict(execution or {})))
    ids = [r.id for r in runs]
    if len(set(ids)) != len(ids):
        raise ConfigError("the grid has duplicate runs (two variants with the same settings?)")
    return runs

