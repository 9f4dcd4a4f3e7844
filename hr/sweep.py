"""Sweeps: a grid of training runs, cached by identity, run locally or on a Ray cluster.

A *run* is one (agent, task, number of shards, seed, config variant). :func:`expand` turns a grid
into runs with their **fully resolved** configs (the agent's paper config for the task with the
overrides applied, the training-loop settings, the dataset's generation settings); the run's
identity is a hash of all of it (:attr:`Run.id`), so changing any setting makes a new run and
nothing stale is ever reused. Each run lives in its own folder ``<root>/<id>/``:

``run.json``
    the run's spec (written before it starts);
``train.csv``, ``eval.csv``, ``checkpoints/``, ``config.json``
    written by the training function (:func:`train_run`, which calls :func:`hr.train.train`;
    ``eval.csv`` has one row per evaluation with ``step`` and the overall success); the
    training function resumes from ``checkpoints/`` when called again;
``done.json``, ``provenance.json``
    written when the run has finished; ``done.json`` records the rows, last step and SHA-256
    of ``train.csv`` and ``eval.csv`` (:func:`verify_run`). A run is finished only when its
    files match that record (older ``done.json`` files, without it, are checked against the
    steps the run's settings log): a finished run is never run again, a cached one that fails
    the check is moved aside (``<id>.damaged-<time>``, named in the sweep's output) and run
    again, an archived one that fails it is refused (:class:`DamagedRunError`);
``error.txt``
    the traceback of the latest failure (removed when the run finishes).

:func:`run_sweep` (i) skips finished runs, (ii) generates the datasets the other runs need and
that do not exist yet, once per dataset folder (:func:`ensure_datasets`, through
:func:`hr.envs.generate.generate`), (iii) runs what is left on a backend:

- ``local``: one run at a time in this process (``workers=1``, the default), or ``workers=N``
  spawned worker processes;
- ``ray``: each run is a Ray task with its resource request (``resources``, e.g.
  ``{"num_cpus": 1, "num_gpus": 1}``), on ``ray.init(address=ray_address)``; with no address,
  ``RAY_ADDRESS`` or else a local Ray instance. On a multi-node cluster ``root`` and the dataset
  folders must be on a filesystem every node sees.

A run that raises is reported with its error and the sweep goes on; the returned
:class:`SweepReport` says which runs failed and why. :func:`load_evals` / :func:`load_train`
read whatever has finished into one frame for the tables and figures.

This module is the engine only: it knows no study. The studies build their runs with
:func:`expand` (``hr/studies/``), and ``python -m hr.sweep --notebook NB`` (the command line of
:mod:`hr.studies.cli`) advances the runs of named notebooks.

This module imports JAX lazily, so spawned workers can set threading flags before JAX starts.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import hashlib
import importlib
import json
import os
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from hr import locks, provenance
from hr.config import ConfigError
from hr.locks import LockedError as _Busy

__all__ = [
    "SWEEP_VERSION",
    "DataSpec",
    "Run",
    "RunResult",
    "SweepReport",
    "dataset_for_task",
    "dataset_name_for_task",
    "split_singletask",
    "expand",
    "run_dir",
    "run_status",
    "finished_dir",
    "archive_run",
    "DamagedRunError",
    "verify_run",
    "damage",
    "NEUTRAL_SETTINGS",
    "execute_run",
    "train_run",
    "default_train_config",
    "ensure_datasets",
    "run_sweep",
    "load_evals",
    "load_train",
    "hyperparameter_table",
]

# Bump when the meaning of a run folder changes (what the training function writes): every run
# then gets a new identity instead of silently reusing folders of the old meaning.
SWEEP_VERSION = 1
DONE = "done.json"
SPEC = "run.json"
ERROR = "error.txt"
LOCK = ".lock"

RunFn = Callable[["Run", Path], Any]

# Settings added to the configs after runs were first made, with the value that reproduces the
# earlier behaviour: at that value a setting is left out of a run's identity, so runs finished
# (and archived in git) before it existed keep their ids. When you add a config field whose
# default changes nothing, list it here; never change the default of a field listed here.
NEUTRAL_SETTINGS: dict[str, dict[str, Any]] = {
    "agent_config": {
        # SHARSA options of the ablations (notebooks/sharsa_ablations.ipynb).
        "value_learning": "sarsa", "value_expectile": 0.7, "high_extraction": "rejection",
        "high_alpha": 1.0,
    },
    "train": {"eval_from": 1},
}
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
        from hr.envs.generate import GENERATOR_VERSION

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


def _digest(obj) -> str:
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
        return _digest(self.identity())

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

_GOAL_CONDITIONED_TYPE = {"cube": "play", "puzzle": "play", "pointmaze": "navigate",
                          "antmaze": "navigate", "humanoidmaze": "navigate"}


def split_singletask(task: str) -> tuple[str, str | None]:
    """``'puzzle-4x5-singletask-task1' -> ('puzzle-4x5', 'singletask-task1')``;
    ``'puzzle-4x5-singletask' -> ('puzzle-4x5', 'singletask')`` (OGBench's default task);
    a goal-conditioned task gives ``(task, None)``."""
    parts = task.split("-")
    if "singletask" not in parts:
        return task, None
    pos = parts.index("singletask")
    tail = parts[pos + 1:]
    if pos == 0 or len(tail) > 1 or (tail and not (tail[0].startswith("task") and tail[0][4:].isdigit())):
        raise ConfigError(f"task '{task}': a reward-based task is '<task>-singletask[-taskN]', "
                          "e.g. 'puzzle-4x5-singletask-task1'")
    return "-".join(parts[:pos]), "-".join(parts[pos:])


def dataset_name_for_task(task: str) -> str:
    """OGBench's goal-conditioned dataset name of ``task`` with oracle goal representations:
    ``'puzzle-4x5' -> 'puzzle-4x5-play-oraclerep-v0'``, ``'humanoidmaze-giant' ->
    'humanoidmaze-giant-navigate-oraclerep-v0'``; a reward-based task names OGBench's
    single-task dataset: ``'puzzle-4x5-singletask-task1' -> 'puzzle-4x5-play-singletask-task1-v0'``
    (trained on the base task's play shards with the fixed task's rewards)."""
    base, single = split_singletask(task)
    domain = base.split("-")[0]
    if domain not in _GOAL_CONDITIONED_TYPE:
        raise ConfigError(f"task '{task}': unknown domain '{domain}' "
                          f"(known: {', '.join(_GOAL_CONDITIONED_TYPE)})")
    if single is not None:
        return f"{base}-{_GOAL_CONDITIONED_TYPE[domain]}-{single}-v0"
    return f"{task}-{_GOAL_CONDITIONED_TYPE[domain]}-oraclerep-v0"


def dataset_for_task(task: str, dataset_root: str | os.PathLike = "cache/datasets",
                     episodes_per_shard: int = 1000, episode_length: int = 1001, seed: int = 0,
                     folder: str | os.PathLike | None = None) -> DataSpec:
    """The dataset of ``task`` (``'puzzle-3x3'``): OGBench's oraclerep dataset name, and its
    folder ``<dataset_root>/<task>-<type>-v0`` (for ``'puzzle-3x3-singletask-task1'``: the
    single-task name and the *same* folder as ``'puzzle-3x3'``, whose rewards are computed when
    a shard is loaded) (a suffix names non-default generation settings
    so that different settings never share a folder). ``humanoidmaze`` / ``antmaze`` cannot be
    generated here: give ``folder`` holding OGBench's files."""
    dataset_name = dataset_name_for_task(task)
    task = split_singletask(task)[0]  # a single-task run reads its base task's play shards
    domain, kind = task.split("-")[0], _GOAL_CONDITIONED_TYPE[task.split("-")[0]]
    generate = domain not in ("antmaze", "humanoidmaze")
    if not generate and folder is None:
        from hr.envs.generate import GenerationError, normalize_task

        try:
            normalize_task(task)
        except GenerationError as e:
            raise ConfigError(f"task '{task}': {e}") from e
    if folder is None:
        from hr.workbook import resolve

        suffix = ""
        if (episodes_per_shard, episode_length, seed) != (1000, 1001, 0):
            suffix = f"-e{episodes_per_shard}-l{episode_length}-s{seed}"
        folder = resolve(dataset_root) / f"{task}-{kind}-v0{suffix}"
    return DataSpec(task=task, dataset_name=dataset_name, folder=str(folder),
                    episodes_per_shard=int(episodes_per_shard), episode_length=int(episode_length),
                    seed=int(seed), generate=generate)


# TrainConfig fields the sweep sets per run, or that change how a run executes but not its
# numbers: they are not part of the resolved training settings that make a run's identity.
PER_RUN_FIELDS = ("env", "data", "agent", "shards", "out", "seed")
EXECUTION_FIELDS = ("progress", "eval_workers")


def default_train_config(task: str, agent: str, overrides: Mapping[str, Any]) -> dict:
    """The training-loop settings (:class:`hr.train.TrainConfig`) of ``agent`` on ``task`` with
    ``overrides``, fully resolved (defaults included, so they are part of the run's identity).

    ``steps`` defaults to the task's paper value (:func:`hr.agents.task_settings`) and
    ``replace_interval`` to the task's shard replace interval.
    """
    from hr import train
    from hr.agents import task_settings
    from hr.config import build

    taken = sorted(set(overrides) & set(PER_RUN_FIELDS + EXECUTION_FIELDS))
    if taken:
        raise ConfigError(f"training setting(s) {taken} are set by the sweep per run "
                          f"({', '.join(PER_RUN_FIELDS)}) or are execution options "
                          f"({', '.join(EXECUTION_FIELDS)}: pass them as 'execution')")
    values = {"steps": task_settings(task)["train_steps"], **overrides}
    values.update(env=dataset_name_for_task(task), agent=agent)
    try:
        cfg = build(train.TrainConfig, values)
    except ConfigError as e:
        raise ConfigError(f"training settings of {agent} on {task}: {e}") from e
    out = {k: v for k, v in dataclasses.asdict(cfg).items()
           if k not in PER_RUN_FIELDS + EXECUTION_FIELDS}
    out["replace_interval"] = cfg.rotation_interval
    return _jsonable(out)


def train_run(run: Run, d: Path, stop_after: int | None = None) -> dict:
    """The per-run function of a sweep: :func:`hr.train.train` with the run's settings, its
    folder as ``out`` (train.csv, eval.csv, checkpoints/), resuming from its newest checkpoint.
    ``stop_after`` ends the session early as if killed there (tests); the run is then not
    finished and this raises."""
    from hr import train
    from hr.agents import AGENTS
    from hr.config import build

    values = {**run.train, **dict(run.execution), "env": run.data.dataset_name,
              "data": run.data.folder, "agent": run.agent, "shards": run.num_shards,
              "out": str(d), "seed": run.seed}
    cfg = build(train.TrainConfig, values)
    agent_cfg = build(AGENTS[run.agent].Config, dict(run.agent_config))
    res = train.train(cfg, agent_cfg, stop_after=stop_after)
    if res.steps < cfg.steps:
        raise RuntimeError(f"training stopped at step {res.steps} of {cfg.steps}")
    last = res.eval_rows[-1] if res.eval_rows else {}
    return {"steps": res.steps, "resumed_from": res.resumed_from, "seconds": round(res.seconds, 1),
            "final_success": float(last["eval/overall_success"]) if last else None}


def expand(
    agents: Sequence[str],
    tasks: Sequence[str],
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
    train_config: Callable[[str, str, Mapping[str, Any]], dict] | None = None,
    execution: Mapping[str, Any] | None = None,
) -> list[Run]:
    """Every combination of ``agents x tasks x num_shards x seeds x variants``, resolved.

    - the agent config is :func:`hr.agents.agent_config` ``(agent, task, **overrides)``, the
      overrides being ``common_overrides``, then ``agent_overrides[agent]``, then the variant's
      (``variants`` maps a label to overrides; default: one unnamed variant with none). A key
      an agent's config does not have is an error naming it;
    - the training settings are ``train`` resolved by ``train_config`` (default: the training
      module's config for the task);
    - the dataset is :func:`dataset_for_task` with ``data`` (``episodes_per_shard``,
      ``episode_length``, ``seed``) or the folder ``data_folders[task]``;
    - ``execution`` (e.g. ``{"progress": False, "eval_workers": 2}``) goes to every run's
      training function but not into its identity.
    """
    from hr.agents import AGENTS, agent_config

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
    for task in tasks:
        spec = dataset_for_task(task, dataset_root, folder=(data_folders or {}).get(task), **data)
        for agent in agents:
            for vname, vover in variants.items():
                over = {**(common_overrides or {}), **(agent_overrides or {}).get(agent, {}), **vover}
                try:
                    cfg = agent_config(agent, task, **over)
                except ConfigError as e:
                    raise ConfigError(f"{agent} on {task}{f' [{vname}]' if vname else ''}: {e}") from e
                tcfg = train_config(task, agent, dict(train or {}))
                for k in num_shards:
                    for seed in seeds:
                        runs.append(Run(agent=agent, task=task, num_shards=int(k), seed=int(seed),
                                        agent_config=_jsonable(cfg), train=tcfg, data=spec,
                                        variant=vname, execution=dict(execution or {})))
    ids = [r.id for r in runs]
    if len(set(ids)) != len(ids):
        raise ConfigError("the grid has duplicate runs (two variants with the same settings?)")
    return runs


# --------------------------------------------------------------------------------------------
# Run folders
# --------------------------------------------------------------------------------------------


def run_dir(root: str | os.PathLike, run: Run) -> Path:
    return Path(root) / run.id


class DamagedRunError(ConfigError):
    """An archived run is marked finished but its files do not match its ``done.json``."""


# The files of a finished run that done.json vouches for.
VERIFIED_FILES = ("train.csv", "eval.csv")


def _csv_record(path: Path) -> dict:
    """Rows (without the header), last step and SHA-256 of a run's CSV log."""
    import csv

    data = path.read_bytes()
    header, *rows = list(csv.reader(data.decode("utf-8", errors="replace").splitlines())) or [[]]
    rows = [r for r in rows if r]
    col = header.index("step") if "step" in header else 0
    last = rows[-1][col] if rows and len(rows[-1]) > col else None
    return {"rows": len(rows), "last_step": int(last) if last and last.isdigit() else None,
            "sha256": hashlib.sha256(data).hexdigest()}


def files_record(d: Path) -> dict:
    """What ``done.json`` records of a finished run's logs: ``{name: {rows, last_step,
    sha256}}`` for each of :data:`VERIFIED_FILES` that exists."""
    return {name: _csv_record(d / name) for name in VERIFIED_FILES if (d / name).is_file()}


def _steps_of(path: Path) -> list[int] | None:
    import csv

    try:
        with path.open(newline="") as f:
            return [int(r["step"]) for r in csv.DictReader(f)]
    except (OSError, KeyError, TypeError, ValueError):
        return None


def _verify_old_format(d: Path, train: Mapping[str, Any]) -> str | None:
    """A done.json written before it recorded the logs: the logs must hold exactly the steps
    the run's settings write (:func:`hr.train.logged_steps`). Settings without ``steps``,
    ``log_interval`` and ``eval_interval`` (a custom training function's) cannot be checked."""
    if not all(isinstance(train.get(k), int) for k in ("steps", "log_interval", "eval_interval")):
        return None
    from hr.train import logged_steps

    want = dict(zip(("train.csv", "eval.csv"), logged_steps(
        train["steps"], train["log_interval"], train["eval_interval"], int(train.get("eval_from", 1)))))
    for name, steps in want.items():
        got = _steps_of(d / name)
        if got is None:
            return f"{name} is missing or unreadable"
        if got != steps:
            return (f"{name} has {len(got)} rows up to step {got[-1] if got else '-'}, the run's "
                    f"settings write {len(steps)} up to step {steps[-1] if steps else '-'}")
    return None


def verify_run(d: str | os.PathLike, run: Run | None = None) -> str | None:
    """Why the run folder ``d`` that has a ``done.json`` is not a finished run (None: it is):
    its logs must match what ``done.json`` records of them (rows, last step, SHA-256), or, for
    a ``done.json`` from before that record, hold the steps the run's settings (``run``, else
    its ``run.json``) write."""
    d = Path(d)
    try:
        done = json.loads((d / DONE).read_text())
        if not isinstance(done, dict):
            raise ValueError("not a mapping")
    except (OSError, ValueError) as e:
        return f"{DONE} is unreadable ({e})"
    record = done.get("files")
    if record is None:
        if run is not None:
            train = dict(run.train)
        else:
            try:
                train = json.loads((d / SPEC).read_text())["train"]
            except (OSError, ValueError, KeyError, TypeError):
                return None
        return _verify_old_format(d, train)
    for name, want in record.items():
        path = d / name
        if not path.is_file():
            return f"{name} is missing ({DONE} records {want.get('rows')} rows)"
        got = _csv_record(path)
        for key, what in (("rows", "rows"), ("last_step", "as its last step")):
            if got[key] != want.get(key):
                return f"{name} has {got[key]} {what}, {DONE} records {want.get(key)}"
        if got["sha256"] != want.get("sha256"):
            return f"{name} differs from the file {DONE} records (SHA-256)"
    return None


def damage(root: str | os.PathLike, run: Run) -> str | None:
    """Why the cached run under ``root`` is marked finished but is not (None: it is finished,
    or not marked so)."""
    d = run_dir(root, run)
    return verify_run(d, run) if (d / DONE).is_file() else None


def finished_dir(root: str | os.PathLike, run: Run, archive: str | os.PathLike | None = None):
    """The folder holding the finished run: ``<root>/<id>`` or else ``<archive>/<id>`` (the
    copy of its small files kept in git, see :func:`archive_run`); None if it is not
    finished. A folder counts only when its files pass :func:`verify_run`; an archived run
    that fails it raises :class:`DamagedRunError` (a cached one is not finished: the sweep
    runs it again)."""
    d = run_dir(root, run)
    if (d / DONE).is_file() and verify_run(d, run) is None:
        return d
    if archive is not None and (run_dir(archive, run) / DONE).is_file():
        d = run_dir(archive, run)
        why = verify_run(d, run)
        if why is not None:
            from hr.provenance import shown_path

            shown = shown_path(d, root=Path.cwd())
            raise DamagedRunError(
                f"archived run {run.id} ({run.label}) in {shown} is damaged: {why}; restore it "
                f"(git checkout -- {shown}) or delete that folder to train the run again")
        return d
    return None


def run_status(root: str | os.PathLike, run: Run, archive: str | os.PathLike | None = None) -> str:
    """``'finished'`` (a verified ``done.json`` under ``root`` or ``archive``), ``'damaged'``
    (marked finished under ``root``, failing :func:`verify_run`: it is run again),
    ``'partial'`` (started: its folder exists) or ``'new'``. A damaged archived run raises
    :class:`DamagedRunError`."""
    if finished_dir(root, run, archive) is not None:
        return "finished"
    if damage(root, run) is not None:
        return "damaged"
    return "partial" if run_dir(root, run).exists() else "new"


def set_aside(root: str | os.PathLike, run: Run) -> Path | None:
    """Move a damaged cached run's folder to ``<root>/<id>.damaged-<UTC time>`` (nothing is
    deleted), so that it is trained again from the start; returns where it went (None: it
    was not damaged, or another process moved it first)."""
    d = run_dir(root, run)
    if damage(root, run) is None:
        return None
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%S")
    dst = d.with_name(f"{d.name}.damaged-{stamp}-{os.getpid()}")
    try:
        os.rename(d, dst)
    except FileNotFoundError:
        return None
    return dst


def archive_run(root: str | os.PathLike, run: Run, archive: str | os.PathLike) -> Path | None:
    """Copy the small files of a finished run (:data:`ARCHIVED_FILES`: spec, CSVs, provenance;
    no checkpoints) to ``<archive>/<id>/``, atomically (``done.json`` last). Committed to git,
    the archive lets a sweep on a fresh machine (empty cache) skip the run and the notebooks
    draw it. Returns the archived folder, or None if the run is not finished under ``root``."""
    import shutil

    src = run_dir(root, run)
    if not (src / DONE).is_file() or verify_run(src, run) is not None:
        return None
    dst = run_dir(archive, run)
    dst.mkdir(parents=True, exist_ok=True)
    for name in sorted(ARCHIVED_FILES, key=lambda n: n == DONE):
        if (src / name).is_file():
            tmp = dst / f".{name}.{os.getpid()}.tmp"
            # folders of this checkout are written relative to it
            if not (name.endswith(".json") and provenance.rewrite_json_paths(src / name, tmp)):
                shutil.copyfile(src / name, tmp)
            os.replace(tmp, dst / name)
    return dst


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_jsonable(obj), indent=2, default=str) + "\n")
    os.replace(tmp, path)


def _run_lock(d: Path):
    """Keep two sweeps from training the same run at once (:func:`hr.locks.hold`). A lock left
    by a dead process on this host is taken over; a lock from another host is taken over too
    (a crashed node would otherwise block the run forever), so do not start two sweeps of one
    grid on two nodes."""
    return locks.hold(d, "a sweep run", name=LOCK, other_hosts="take over")


@dataclasses.dataclass
class RunResult:
    """What happened to one run in a sweep."""

    run_id: str
    label: str
    status: str  # "finished" (ran now), "skipped" (already finished), "failed", "busy"
    seconds: float = 0.0
    error: str | None = None
    traceback: str | None = None
    summary: dict | None = None


def _resolve_fn(run_fn: RunFn | str | None) -> RunFn:
    if run_fn is None:
        run_fn = "hr.sweep:train_run"
    if isinstance(run_fn, str):
        module, _, attr = run_fn.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise ConfigError(f"run function '{run_fn}' cannot be imported: {e}") from e
    return run_fn


def execute_run(run: Run, root: str | os.PathLike, run_fn: RunFn | str | None = None,
                env: Mapping[str, str] | None = None) -> RunResult:
    """Train (or resume) one run in its folder and mark it finished; never raises for a
    failure of the run itself: it is returned (and written to ``error.txt``).

    ``run_fn(run, run_dir)`` does the work: it writes ``train.csv`` / ``eval.csv`` and keeps
    checkpoints in ``run_dir``, resuming from them, and returns a small dict of summary values.
    """
    for k, v in (env or {}).items():
        os.environ.setdefault(k, v)
    d = run_dir(root, run)
    set_aside(root, run)  # a damaged finished run is trained again from the start
    if (d / DONE).is_file():
        return RunResult(run.id, run.label, "skipped")
    t0 = time.time()
    try:
        d.mkdir(parents=True, exist_ok=True)
        with _run_lock(d):
            if (d / DONE).is_file():  # finished by another sweep while we waited
                return RunResult(run.id, run.label, "skipped")
            _write_json(d / SPEC, run.to_json())

            # The tree the run started from is the code it ran; a change while it trained is
            # recorded beside it (changed_during_run, with the tree at the end).
            started = provenance.git_commit()
            started_at = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            fn = _resolve_fn(run_fn)
            summary = fn(run, d) or {}
            seconds = time.time() - t0
            ended = provenance.git_commit()
            _write_json(d / "provenance.json", {
                **started, "run": run.id, "versions": provenance.package_versions(),
                "device": provenance.device_info(), "wall_time_s": round(seconds, 2),
                "started_at": started_at,
                "finished_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "changed_during_run": provenance.code_changed(started, ended),
                **({"at_finish": ended} if ended != started else {})})
            files = files_record(d)
            _write_json(d / DONE, {"id": run.id, "label": run.label, "summary": summary,
                                   "wall_time_s": round(seconds, 2),
                                   "last_step": max((f["last_step"] or 0 for f in files.values()),
                                                    default=None),
                                   "files": files})
            with contextlib.suppress(FileNotFoundError):
                (d / ERROR).unlink()
            return RunResult(run.id, run.label, "finished", seconds, summary=_jsonable(summary))
    except _Busy as e:
        return RunResult(run.id, run.label, "busy", time.time() - t0, error=str(e))
    except Exception as e:  # noqa: BLE001 - a failed run is reported, the sweep goes on
        tb = traceback.format_exc()
        with contextlib.suppress(OSError):
            (d / ERROR).write_text(tb)
        return RunResult(run.id, run.label, "failed", time.time() - t0,
                         error=f"{type(e).__name__}: {e}", traceback=tb)


# --------------------------------------------------------------------------------------------
# Datasets
# --------------------------------------------------------------------------------------------


def ensure_datasets(runs: Iterable[Run], workers: int = 1, backend: str = "local",
                    ray_address: str | None = None, progress: bool = True) -> dict[str, str]:
    """Make the shards the runs need that do not exist yet: once per dataset folder, up to the
    largest number of shards any run asks of it. Returns ``{folder: error}`` for the folders
    that could not be made or found (their runs cannot run); empty when all is well."""
    from hr import data as hr_data

    need: dict[str, tuple[DataSpec, int]] = {}
    for r in runs:
        spec, k = need.get(r.data.folder, (r.data, 0))
        # The goal-conditioned and single-task names of a task read the same shards.
        if dataclasses.replace(spec, dataset_name="") != dataclasses.replace(r.data, dataset_name=""):
            raise ConfigError(f"dataset folder {r.data.folder} is used with two different "
                              f"settings: {spec} and {r.data}")
        need[r.data.folder] = (spec, max(k, int(r.num_shards)))
    errors = {}
    for folder, (spec, k) in need.items():
        try:
            if spec.generate:
                from hr.envs.generate import generate

                generate(spec.task, folder, num_shards=k, episodes_per_shard=spec.episodes_per_shard,
                         episode_length=spec.episode_length, seed=spec.seed, workers=workers,
                         backend=backend, ray_address=ray_address, progress=progress)
            hr_data.shard_paths(folder, k)
            hr_data.shard_paths(folder, k, split="val")
        except Exception as e:  # noqa: BLE001 - reported per dependent run
            errors[folder] = f"dataset {spec.dataset_name} in {folder}: {type(e).__name__}: {e}"
    return errors


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------


def _thread_env(threads: int | None) -> dict[str, str]:
    """Environment that limits one run's JAX/XLA CPU threads (for several runs per machine)."""
    if not threads:
        return {}
    flags = os.environ.get("XLA_FLAGS", "")
    flags += f" --xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'}"
    flags += f" intra_op_parallelism_threads={threads}"
    return {"XLA_FLAGS": flags.strip(), "OMP_NUM_THREADS": str(threads),
            "OPENBLAS_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}


def _init_worker(env: Mapping[str, str], parent_pid: int | None = None) -> None:
    """A local worker's set-up: the thread settings, and a watchdog that ends the worker when
    the sweep process that started it is gone (killed, or stopped with Ctrl-C): without it the
    orphaned workers would go on through the runs queued for them. A run stopped this way
    resumes from its last checkpoint next time."""
    os.environ.update(env)
    if parent_pid is None:
        return
    import threading

    def watch():
        while True:
            time.sleep(_WATCHDOG_S)
            if os.getppid() != parent_pid:
                os._exit(3)

    threading.Thread(target=watch, name="sweep-parent-watchdog", daemon=True).start()


_WATCHDOG_S = 1.0  # how often a local worker checks that its sweep process is alive


def _run_local(runs, root, run_fn, workers, env, on_result):
    """Run ``runs`` here, ``workers`` at a time (each in its own process when more than one),
    calling ``on_result`` with each run's :class:`RunResult` as it ends. A worker that dies
    (killed, out of memory) breaks the pool: its run and the pool's other unfinished runs are
    reported as failed, naming the dead worker, its signal and its run (:func:`_worker_death`)."""
    if workers <= 1:
        for r in runs:
            on_result(execute_run(r, root, run_fn))
        return
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")  # JAX and MuJoCo must not be forked
    with ProcessPoolExecutor(max_workers=min(workers, len(runs)), mp_context=ctx,
                             initializer=_init_worker, initargs=(dict(env), os.getpid())) as pool:
        futures = {pool.submit(execute_run, r, str(root), run_fn): r for r in runs}
        order = {f: i for i, f in enumerate(futures)}
        pending, deaths, woken = set(futures), None, False
        while pending:
            done, pending = wait(pending, timeout=_POOL_POLL_S, return_when=FIRST_COMPLETED)
            if not done and not woken and _a_worker_exited(pool):
                # The pool's manager thread learns of a death from the workers' sentinels, but
                # it can have started waiting before it knew of the worker it started last
                # (CPython starts a worker on demand just after waking that thread, and with
                # no run left to submit nothing wakes it again): it would not see that
                # worker's death until another run ends, hours later. A submission wakes it,
                # it looks at every worker, finds the dead one and fails the unfinished runs.
                with contextlib.suppress(BrokenProcessPool, RuntimeError):
                    pool.submit(int)  # a no-op
                woken = True
            for f in sorted(done, key=order.get):
                r = futures[f]
                try:
                    on_result(f.result())
                except Exception as e:  # noqa: BLE001 - a worker died (killed, out of memory)
                    deaths = deaths if deaths is not None else _pool_deaths(pool)
                    on_result(RunResult(r.id, r.label, "failed",
                                        error=_worker_death(deaths, root, r, e),
                                        traceback=traceback.format_exc()))


_POOL_POLL_S = 1.0  # how often a local sweep checks that its workers are alive


def _a_worker_exited(pool) -> bool:
    """Whether a worker process of ``pool`` has ended (they only end when the pool shuts down
    or when they die)."""
    return any(p.exitcode is not None for p in list((getattr(pool, "_processes", None) or {}).values()))


def _pool_deaths(pool, wait: float = 10.0) -> dict[int, int]:
    """``{pid: exitcode}`` of the workers of a broken pool that were killed: the pool learns
    of a death from the process's pipe, a moment before its exit status can be read, and then
    stops the other workers (SIGTERM), so this waits up to ``wait`` seconds for every worker's
    exit status; those the pool stopped are left out when another death explains the break."""
    import signal

    procs = dict(getattr(pool, "_processes", None) or {})
    deadline = time.monotonic() + wait
    while True:
        for p in procs.values():
            p.join(timeout=0.05)
        if all(p.exitcode is not None for p in procs.values()) or time.monotonic() > deadline:
            break
    dead = {pid: p.exitcode for pid, p in procs.items() if p.exitcode not in (None, 0)}
    killed = {pid: code for pid, code in dead.items() if code != -signal.SIGTERM}
    return killed or dead


def _worker_death(dead: Mapping[int, int], root, run: Run, error: BaseException) -> str:
    """What a run that a worker process did not return says: which worker died (``dead``:
    :func:`_pool_deaths`), of which signal (or exit status), and which run it was running (its
    run folder's lock names the worker's process id). The other runs of a pool that broke are
    named as stopped by it."""
    if not dead:
        return f"worker died: {type(error).__name__}: {error}"
    holder = locks.holder(run_dir(root, run), LOCK) or {}
    if holder.get("pid") in dead:
        pid = holder["pid"]
        return (f"worker process {pid} running run {run.id} was killed by "
                f"{locks.describe_exit(dead[pid])}; run the sweep again to resume it")
    killed = []
    for pid, code in sorted(dead.items()):
        ran = [d.name for d in Path(root).iterdir()
               if d.is_dir() and (locks.holder(d, LOCK) or {}).get("pid") == pid]
        killed.append(f"process {pid}" + (f" (run {ran[0]})" if ran else "")
                      + f" by {locks.describe_exit(code)}")
    return (f"stopped: the sweep's worker pool broke when a worker was killed ({'; '.join(killed)}); "
            "run the sweep again to resume it")


def _import_ray():
    try:
        import ray
    except ImportError as e:
        raise ConfigError("backend 'ray' needs Ray, an optional extra: pip install -e '.[ray]' "
                          "(or pip install 'ray[default]')") from e
    return ray


def _ensure_ray(ray_address: str | None):
    ray = _import_ray()
    if not ray.is_initialized():
        # address=None: RAY_ADDRESS if set, else a local instance (stopped at exit).
        ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
    return ray


def _run_ray(runs, root, run_fn, resources, env, ray_address, on_result):
    ray = _ensure_ray(ray_address)
    resources = dict(resources or {"num_cpus": 1})
    opts = {k: v for k, v in resources.items() if k in ("num_cpus", "num_gpus", "memory", "resources")}
    extra = set(resources) - set(opts)
    if extra:
        raise ConfigError(f"unknown Ray resource key(s) {sorted(extra)}; "
                          "known: num_cpus, num_gpus, memory, resources")
    if env:
        opts["runtime_env"] = {"env_vars": dict(env)}
    task = ray.remote(max_retries=0)(execute_run).options(**opts)
    refs = {task.remote(r, str(root), run_fn): r for r in runs}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        r = refs[done[0]]
        try:
            on_result(ray.get(done[0]))
        except Exception as e:  # noqa: BLE001 - the task's worker died, or Ray lost it
            on_result(RunResult(r.id, r.label, "failed", error=f"ray task failed: {type(e).__name__}: {e}",
                                traceback=traceback.format_exc()))


@dataclasses.dataclass
class SweepReport:
    """The outcome of :func:`run_sweep`, one :class:`RunResult` per run of the grid."""

    results: list[RunResult]
    wall_seconds: float = 0.0

    def by_status(self, status: str) -> list[RunResult]:
        return [r for r in self.results if r.status == status]

    @property
    def failed(self) -> list[RunResult]:
        return self.by_status("failed")

    @property
    def ran(self) -> list[RunResult]:
        return self.by_status("finished")

    @property
    def skipped(self) -> list[RunResult]:
        return self.by_status("skipped")

    @property
    def ok(self) -> bool:
        return not self.failed and not self.by_status("busy")

    def frame(self):
        import pandas as pd

        return pd.DataFrame([{"run": r.run_id, "label": r.label, "status": r.status,
                              "seconds": round(r.seconds, 1), "error": r.error or ""}
                             for r in self.results],
                            columns=["run", "label", "status", "seconds", "error"])

    def __str__(self) -> str:
        counts = {s: len(self.by_status(s)) for s in ("finished", "skipped", "failed", "busy")}
        lines = [f"{len(self.results)} run(s): {counts['finished']} ran, {counts['skipped']} already "
                 f"finished, {counts['failed']} failed, {counts['busy']} busy elsewhere "
                 f"({self.wall_seconds:.0f} s)"]
        for r in self.failed + self.by_status("busy"):
            lines.append(f"  {r.status.upper()} {r.run_id} {r.label}: {r.error}")
        return "\n".join(lines)


def run_sweep(
    runs: Sequence[Run],
    root: str | os.PathLike = "cache/runs",
    *,
    backend: str = "local",
    workers: int = 1,
    ray_address: str | None = None,
    resources: Mapping[str, Any] | None = None,
    threads_per_run: int | None = None,
    run_fn: RunFn | str | None = None,
    generate_workers: int | None = None,
    max_runs: int | None = None,
    progress: bool = True,
    archive: str | os.PathLike | None = None,
) -> SweepReport:
    """Run every unfinished run of ``runs`` (see the module docstring); returns the report.

    ``max_runs`` caps how many unfinished runs this call starts (the rest stay for the next
    call), so a long sweep can be spread over sessions; finished runs are never redone.
    ``run_fn`` is the per-run training function (default :func:`train_run`), a callable or
    ``'module:function'``; it must be importable by the workers for ``workers > 1`` or Ray.
    ``archive``: a folder (e.g. ``results/runs``, kept in git) where each run that finishes is
    archived (:func:`archive_run`) and where finished runs are also looked up.
    """
    if backend not in ("local", "ray"):
        raise ConfigError(f"parameter 'backend' must be 'local' or 'ray', got {backend!r}")
    if int(workers) < 1:
        raise ConfigError(f"parameter 'workers' must be >= 1, got {workers}")
    if backend == "ray":
        _import_ray()  # fail before any work
    if isinstance(run_fn, str) or run_fn is None:
        _resolve_fn(run_fn)  # an unimportable function fails here, not once per run
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    results: dict[str, RunResult] = {}
    todo = []
    by_id = {r.id: r for r in runs}
    from hr import progress as hr_progress

    for r in runs:
        status = run_status(root, r, archive)
        if status == "finished":
            if archive is not None and finished_dir(root, r) is not None:
                archive_run(root, r, archive)  # finished before archiving was asked for
            results[r.id] = RunResult(r.id, r.label, "skipped")
            continue
        if status == "damaged":
            why = damage(root, r)
            moved = set_aside(root, r)
            if moved is not None:
                hr_progress.note(f"run {r.id} ({r.label}) failed its check ({why}): moved to "
                                 f"{moved} and run again", desc="sweep")
        todo.append(r)
    if max_runs is not None:
        todo = todo[: max(0, int(max_runs))]
    if results and progress:  # finished work is one line, not a bar
        hr_progress.note(f"{len(results)} of {len(runs)} runs already finished (skipped)", desc="sweep")
    bar = hr_progress.bar(total=len(todo), desc=f"sweep: {len(todo)} runs to do", unit="runs",
                          disable=not progress or not todo)
    # Runs start in the order given, `workers` at a time (Ray: as resources allow): the first
    # unfinished ones are those running now.
    pending = list(todo)
    at_once = len(todo) if backend == "ray" else int(workers)

    def show_running():
        now = [r.label for r in pending[:at_once]]
        queued = len(pending) - len(now)
        bar.set_postfix_str(f"running: {'; '.join(now)}" + (f" (+{queued} queued)" if queued else "")
                            if now else "")

    def on_result(res: RunResult):
        results[res.run_id] = res
        if archive is not None and res.status == "finished":
            archive_run(root, by_id[res.run_id], archive)
        pending[:] = [r for r in pending if r.id != res.run_id]
        show_running()
        bar.update(1)
        if res.status != "finished":
            bar.write(f"{res.status}: {res.label} ({res.run_id}): {res.error}")

    if todo:
        errors = ensure_datasets(todo, workers=generate_workers or workers, backend=backend,
                                 ray_address=ray_address, progress=progress)
        ready = []
        for r in todo:
            if r.data.folder in errors:
                on_result(RunResult(r.id, r.label, "failed", error=errors[r.data.folder]))
            else:
                ready.append(r)
        env = _thread_env(threads_per_run)
        show_running()
        if ready and backend == "ray":
            _run_ray(ready, root, run_fn, resources, env, ray_address, on_result)
        elif ready:
            if workers <= 1 and env:
                os.environ.update(env)
            _run_local(ready, root, run_fn, int(workers), env, on_result)
    bar.close()
    order = [r.id for r in runs]
    listed = [results[i] for i in order if i in results]
    return SweepReport(listed, time.time() - t0)


# --------------------------------------------------------------------------------------------
# Reading results back
# --------------------------------------------------------------------------------------------


def _key_columns(run: Run) -> dict:
    return {"run": run.id, "method": run.agent, "variant": run.variant, "task": run.task,
            "dataset": run.data.dataset_name, "num_shards": run.num_shards, "size": run.size,
            "seed": run.seed}


def _load(runs: Iterable[Run], root, name: str, finished_only: bool, archive=None):
    import pandas as pd

    frames = []
    for r in runs:
        d = finished_dir(root, r, archive)
        if d is None:
            if finished_only:
                continue
            d = run_dir(root, r)
        path = d / name
        if not path.is_file():
            continue
        df = pd.read_csv(path)
        if "success" not in df.columns and "eval/overall_success" in df.columns:
            df["success"] = df["eval/overall_success"]
        for k, v in _key_columns(r).items():
            df[k] = v
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=list(_key_columns(runs[0]) if runs else []))
    df = pd.concat(frames, ignore_index=True)
    keys = list(_key_columns(runs[0]))
    return df[keys + [c for c in df.columns if c not in keys]]


def load_evals(runs: Sequence[Run], root: str | os.PathLike = "cache/runs",
               finished_only: bool = True, archive: str | os.PathLike | None = None):
    """The ``eval.csv`` rows of the runs (finished ones by default), with the run's keys
    (``run, method, variant, task, dataset, num_shards, size, seed``) as columns, and
    ``success`` (the overall success, ``eval/overall_success`` of :mod:`hr.train`)."""
    return _load(runs, root, "eval.csv", finished_only, archive)


def load_train(runs: Sequence[Run], root: str | os.PathLike = "cache/runs",
               finished_only: bool = True, archive: str | os.PathLike | None = None):
    """The ``train.csv`` rows of the runs, with the run's keys as columns."""
    return _load(runs, root, "train.csv", finished_only, archive)


def hyperparameter_table(runs: Sequence[Run]):
    """The settings of the runs as the paper's tables show them, from the resolved configs:
    ``(common, per_method)`` frames; ``common`` holds the settings with one value across every
    run (one column), ``per_method`` those that differ, one column per ``(task, method)``."""
    import pandas as pd

    cols = {}
    for r in runs:
        name = f"{r.task} / {r.agent}{f' [{r.variant}]' if r.variant else ''}"
        flat = {**{f"agent.{k}": v for k, v in r.agent_config.items()},
                **{f"train.{k}": v for k, v in r.train.items()},
                "data.episodes_per_shard": r.data.episodes_per_shard,
                "data.episode_length": r.data.episode_length}
        cols.setdefault(name, {k: str(v) if isinstance(v, list | tuple) else v for k, v in flat.items()})
    df = pd.DataFrame(cols)
    sizes = sorted({r.size for r in runs})
    one = df.apply(lambda row: row.dropna().astype(str).nunique() <= 1 and row.notna().all(), axis=1)
    common = df[one].iloc[:, :1].rename(columns={df.columns[0]: "value"}) if len(df.columns) else df
    per = df[~one].fillna("-")
    common = pd.concat([common, pd.DataFrame({"value": [", ".join(str(s) for s in sizes),
                                                        len({r.seed for r in runs})]},
                                             index=["dataset sizes (transitions)", "seeds"])])
    return common, per


if __name__ == "__main__":
    # The command line that names notebooks lives with the studies (hr.studies.cli); this
    # module knows no study. Imported here only when run as a program, so that the runs and
    # functions sent to worker processes are hr.sweep's own (not __main__'s).
    from hr.studies.cli import main as _main

    raise SystemExit(_main())
