"""Tasks: one parser from a task's name to a frozen :class:`Task` (docs/tasks.md).

A task is named in one of three ways, all read by :meth:`Task.parse`:

- a *base task*, ``<domain>-<variant>``: ``puzzle-3x3``, ``cube-double``,
  ``humanoidmaze-giant``. It stands for the paper's goal-conditioned dataset with oracle goal
  representations (``puzzle-3x3-play-oraclerep-v0``);
- a *single-task* (reward-based) task, ``<base>-singletask[-taskK]``: ``puzzle-3x3-singletask-task2``
  (no ``taskK``: OGBench's default task of the environment). It trains on the base task's
  shards with the fixed task's rewards (``puzzle-3x3-play-singletask-task2-v0``);
- a full OGBench name: a dataset ``<base>-<type>[-oraclerep|-singletask[-taskK]]-v<k>``
  (``puzzle-4x5-play-oraclerep-v0``, ``humanoidmaze-giant-navigate-v0``), or an environment
  ``<base>[-singletask[-taskK]]-v<k>`` (``cube-double-v0``), which means the base task.

A name is parsed once, where it enters (a run's config, a study's grid, a command line); the
:class:`Task` is what the data, sampling, evaluation, environment and generation code take.
Run identities and the files of a run keep the names as strings (:attr:`Task.name`,
:attr:`Task.dataset_name`).

The paper's per-task settings (tables "Common hyperparameters", appendix E) are attributes of
the task (:attr:`Task.discount`, :attr:`Task.subgoal_steps`, ...; all of them in
:meth:`Task.settings`). Policy-extraction alphas belong to the methods (``hr.agents``); a task
says which tuned task stands in for it (:attr:`Task.tuned_stand_ins`).

This module is the ground floor: it imports nothing from ``hr`` but :class:`hr.config.ConfigError`.
"""

from __future__ import annotations

import dataclasses
import functools
import re

from hr.config import ConfigError

__all__ = ["Task", "parse_task", "DOMAINS", "DATASET_TYPES", "VARIANTS", "PAPER_TASKS",
           "EASY_TASKS", "SCRIPTED_DOMAINS", "CUBE_COUNTS"]

# The dataset types OGBench ships for each domain this project knows; the first is the
# goal-conditioned dataset a base task names (and the one OGBench's scripted oracles make).
DOMAINS: dict[str, tuple[str, ...]] = {
    "cube": ("play", "noisy"),
    "puzzle": ("play", "noisy"),
    "pointmaze": ("navigate", "stitch"),
    "antmaze": ("navigate", "stitch", "explore"),
    "humanoidmaze": ("navigate", "stitch"),
}
# The one list of dataset types.
DATASET_TYPES: tuple[str, ...] = tuple(dict.fromkeys(t for ts in DOMAINS.values() for t in ts))
# Number of cubes of each cube environment.
CUBE_COUNTS = {"single": 1, "double": 2, "triple": 3, "quadruple": 4, "octuple": 8}
_MAZES = ("medium", "large", "giant", "teleport")
# The variants (second part of a base task) of each domain.
VARIANTS: dict[str, tuple[str, ...]] = {
    "cube": tuple(CUBE_COUNTS),
    "puzzle": ("3x3", "4x4", "4x5", "4x6"),
    "pointmaze": _MAZES,
    "antmaze": _MAZES,
    "humanoidmaze": _MAZES,
}
# Domains whose data OGBench's scripted oracles make (hr.envs.generate); antmaze and
# humanoidmaze data need OGBench's learned expert.
SCRIPTED_DOMAINS = ("cube", "puzzle", "pointmaze")
_NAVIGATION = ("pointmaze", "antmaze", "humanoidmaze")

# The paper's tasks (it tuned every method on them), and those of its short-horizon appendix
# (gamma 0.99, 2.5M steps).
PAPER_TASKS = ("cube-octuple", "puzzle-4x5", "puzzle-4x6", "humanoidmaze-giant", "cube-double",
               "puzzle-4x4")
EASY_TASKS = ("cube-double", "puzzle-4x4")
# For a task the paper did not tune, the tuned tasks of its domain that stand in for it, in
# order: the easier one (the short-horizon setting), then the domain's main task.
_DOMAIN_EASY = {"cube": "cube-double", "puzzle": "puzzle-4x4"}
_DOMAIN_MAIN = {"cube": "cube-octuple", "puzzle": "puzzle-4x5", "humanoidmaze": "humanoidmaze-giant",
                "antmaze": "humanoidmaze-giant", "pointmaze": "humanoidmaze-giant"}

_FORMS = ("'<domain>-<variant>' (e.g. 'puzzle-3x3'), '<task>-singletask[-taskK]' (e.g. "
          "'puzzle-3x3-singletask-task2') or an OGBench dataset name '<task>-<type>"
          "[-oraclerep|-singletask[-taskK]]-v0' (e.g. 'puzzle-4x5-play-oraclerep-v0')")


@dataclasses.dataclass(frozen=True)
class Task:
    """One parsed task: what its name says, the names derived from it, and its settings.

    Build it with :meth:`Task.parse`; the fields are the parts of the name.
    """

    domain: str  # "puzzle", "cube", "pointmaze", "antmaze", "humanoidmaze"
    variant: str  # "4x5", "double", "giant", ...
    dataset_type: str  # one of DOMAINS[domain]: "play", "navigate", ...
    oraclerep: bool  # goals are oracle representations (the paper's datasets)
    singletask: bool  # reward-based: one fixed task, no goals
    singletask_id: int | None = None  # None: OGBench's default task of the single-task env
    version: str = "v0"

    # ---------------------------------------------------------------------------- parsing

    @classmethod
    def parse(cls, name: str) -> Task:
        """The task a name gives (the forms of the module docstring). Raises
        :class:`ConfigError` saying which part does not fit and which forms are accepted."""
        if isinstance(name, Task):
            return name
        if isinstance(name, str):
            return _parse(cls, name)  # once per name and process
        return cls._parse(name)

    @classmethod
    def _parse(cls, name) -> Task:
        if not isinstance(name, str) or not name.strip():
            raise ConfigError(f"task {name!r}: a task is named {_FORMS}")
        parts = name.strip().split("-")
        version = None
        if re.fullmatch(r"v\d+", parts[-1]):
            version, parts = parts[-1], parts[:-1]
        oraclerep = singletask = False
        singletask_id = None
        if "singletask" in parts:
            pos = parts.index("singletask")
            tail = parts[pos + 1:]
            m = re.fullmatch(r"task(\d+)", tail[0]) if len(tail) == 1 else None
            if len(tail) > 1 or (tail and m is None):
                raise ConfigError(f"task {name!r}: a reward-based task ends in 'singletask' or "
                                  "'singletask-taskK' (e.g. 'puzzle-4x5-singletask-task1')")
            singletask, singletask_id = True, (int(m.group(1)) if m else None)
            parts = parts[:pos]
        elif parts and parts[-1] == "oraclerep":
            oraclerep, parts = True, parts[:-1]
        dataset_type = None
        if parts and parts[-1] in DATASET_TYPES:
            dataset_type, parts = parts[-1], parts[:-1]
        elif oraclerep:
            raise ConfigError(f"task {name!r}: 'oraclerep' follows a dataset type "
                              f"({', '.join(DATASET_TYPES)})")
        if dataset_type is not None and version is None:
            # '<task>-play' would mean the dataset without oracle goals: say it in full.
            raise ConfigError(f"task {name!r}: a dataset name ends in its version, e.g. "
                              f"'{name}-v0' (or name the task alone: '{'-'.join(parts)}')")
        if len(parts) != 2:
            raise ConfigError(f"task {name!r}: a task is named {_FORMS}")
        domain, variant = parts
        if domain not in DOMAINS:
            raise ConfigError(f"task {name!r}: unknown domain '{domain}' "
                              f"(known: {', '.join(DOMAINS)})")
        if variant not in VARIANTS[domain]:
            raise ConfigError(f"task {name!r}: unknown {domain} variant '{variant}' "
                              f"(known: {', '.join(f'{domain}-{v}' for v in VARIANTS[domain])})")
        if dataset_type is None:  # a base task, a single-task task or an env name
            dataset_type = DOMAINS[domain][0]
            # A base task names the paper's dataset (oracle goals); an env name names its task.
            oraclerep = not singletask
        elif dataset_type not in DOMAINS[domain]:
            raise ConfigError(f"task {name!r}: OGBench has no '{dataset_type}' data for {domain} "
                              f"(it has {', '.join(DOMAINS[domain])})")
        return cls(domain, variant, dataset_type, oraclerep, singletask, singletask_id,
                   version or "v0")

    # ---------------------------------------------------------------------------- names

    @property
    def base(self) -> str:
        """The base task: ``'puzzle-4x5'`` (the key of the paper's per-task tables)."""
        return f"{self.domain}-{self.variant}"

    @property
    def _single(self) -> str:
        return "singletask" + ("" if self.singletask_id is None else f"-task{self.singletask_id}")

    @property
    def name(self) -> str:
        """The short name a study uses: ``'puzzle-4x5'`` or ``'puzzle-4x5-singletask-task1'``."""
        return f"{self.base}-{self._single}" if self.singletask else self.base

    @property
    def dataset_name(self) -> str:
        """OGBench's dataset name: ``'puzzle-4x5-play-oraclerep-v0'``,
        ``'puzzle-4x5-play-singletask-task1-v0'``, ``'humanoidmaze-giant-navigate-v0'``."""
        suffix = f"-{self._single}" if self.singletask else "-oraclerep" if self.oraclerep else ""
        return f"{self.base}-{self.dataset_type}{suffix}-{self.version}"

    @property
    def env_name(self) -> str:
        """The registered goal-conditioned environment: ``'puzzle-4x5-v0'`` (what data
        generation steps and whose observation and action widths the shards have)."""
        return f"{self.base}-{self.version}"

    @property
    def eval_env_name(self) -> str:
        """The registered environment evaluation runs: :attr:`env_name`, or the single-task one
        (``'puzzle-4x5-singletask-task1-v0'``)."""
        return f"{self.base}-{self._single}-{self.version}" if self.singletask else self.env_name

    @property
    def files_name(self) -> str:
        """The stem of the dataset's files: ``'puzzle-4x5-play-v0'`` (OGBench's download and
        the generator's shards; a single-task task reads its base task's files)."""
        return f"{self.base}-{self.dataset_type}-{self.version}"

    def __str__(self) -> str:
        return self.dataset_name

    # ---------------------------------------------------------------------------- data

    @property
    def generatable(self) -> bool:
        """Can this project make the data (OGBench's scripted oracles, hr.envs.generate)?
        cube and puzzle ``play``, pointmaze ``navigate``; not antmaze / humanoidmaze (a learned
        expert) nor the other dataset types."""
        return self.domain in SCRIPTED_DOMAINS and self.dataset_type == DOMAINS[self.domain][0]

    @property
    def navigation(self) -> bool:
        return self.domain in _NAVIGATION

    @property
    def num_cubes(self) -> int | None:
        """Cubes of a cube task (None for the other domains)."""
        return CUBE_COUNTS[self.variant] if self.domain == "cube" else None

    @property
    def num_buttons(self) -> int | None:
        """Buttons of a puzzle ``RxC`` (``R * C``; None for the other domains)."""
        if self.domain != "puzzle":
            return None
        rows, cols = self.variant.split("x")
        return int(rows) * int(cols)

    @property
    def reward_components(self) -> int:
        """``K``, the parts a single-task reward counts (OGBench ``relabel_dataset``): the
        reward of a row is ``(parts at their target) - K`` in ``[-K, 0]``; puzzle: its buttons,
        cube: its cubes, a maze: 1 (at the goal or not)."""
        return self.num_buttons or self.num_cubes or 1

    @property
    def state_key(self) -> str:
        """The shard array the oracle goals and single-task rewards are computed from:
        ``'button_states'`` (puzzle) or ``'qpos'``."""
        return "button_states" if self.domain == "puzzle" else "qpos"

    # ---------------------------------------------------------------------------- settings

    @property
    def paper_tuned(self) -> bool:
        """Is the base task one the paper tuned its methods on (:data:`PAPER_TASKS`)?"""
        return self.base in PAPER_TASKS

    @property
    def tuned_stand_ins(self) -> tuple[str, ...]:
        """Where to look up a per-task value the paper tuned (an alpha): the task itself, then
        its domain's easier tuned task (when it has one), then its domain's main task."""
        return tuple(t for t in (self.base, _DOMAIN_EASY.get(self.domain), _DOMAIN_MAIN[self.domain])
                     if t is not None)

    @property
    def discount(self) -> float:
        """0.999 on the paper's long-horizon tasks, 0.99 on its easy ones and on every other
        task (this repository's choice for untuned tasks: the short-horizon setting)."""
        return 0.999 if self.paper_tuned and self.base not in EASY_TASKS else 0.99

    @property
    def subgoal_steps(self) -> int:
        """Horizon reduction ``n``: 25 for puzzle, 50 otherwise."""
        return 25 if self.domain == "puzzle" else 50

    @property
    def q_agg(self) -> str:
        """Critic ensemble aggregation: mean for navigation, min for manipulation."""
        return "mean" if self.navigation else "min"

    @property
    def actor_goals(self) -> tuple[float, float, float, float]:
        """Actor goal ratios ``(cur, geometric, trajectory, random)`` of the value-based methods."""
        return {"cube": (0.0, 1.0, 0.0, 0.0), "puzzle": (0.0, 0.5, 0.0, 0.5)}.get(
            self.domain, (0.0, 0.0, 1.0, 0.0))

    @property
    def hiql_expectile(self) -> float:
        return 0.7 if self.domain == "puzzle" else 0.5

    @property
    def train_steps(self) -> int:
        """5M on the paper's tasks (2.5M on its easy ones); 1M on any other task (our choice)."""
        if not self.paper_tuned:
            return 1_000_000
        return 2_500_000 if self.base in EASY_TASKS else 5_000_000

    @property
    def replace_interval(self) -> int:
        """Gradient steps between shard swaps: 4000 for humanoidmaze, 1000 otherwise."""
        return 4000 if self.domain == "humanoidmaze" else 1000

    def settings(self) -> dict:
        """The per-task settings that are not policy extraction, by name."""
        return {k: getattr(self, k) for k in ("discount", "subgoal_steps", "q_agg", "actor_goals",
                                              "hiql_expectile", "train_steps", "replace_interval")}


@functools.cache
def _parse(cls, name: str) -> Task:
    return cls._parse(name)


def parse_task(name: str) -> Task:
    """:meth:`Task.parse`."""
    return Task.parse(name)
