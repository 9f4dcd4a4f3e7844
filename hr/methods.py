"""The method table: every method the workbook trains or draws, one row each.

A row says what the paper says of a method and how the workbook shows it: its agent class (and
through it the typed config), the paper's name, its family (flat, or horizon reduction and which
horizon it reduces), its colour and marker in every figure, and the paper's per-task
policy-extraction coefficients (table ``policy_hyp``). Tables (:mod:`hr.tables`), figures
(:mod:`hr.plotting`), configs (:func:`agent_config`), the sweep and ``hr.train`` all read it.

Adding a method is one agent file plus one row of :data:`METHODS` (docs/extending.md); at run
time :func:`register` adds a row (a test does).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from hr.agents.base import AgentConfig
from hr.agents.crl import CRL
from hr.agents.dsharsa import DSHARSA
from hr.agents.fbc import FBC
from hr.agents.fql import FQL
from hr.agents.hfbc import HFBC
from hr.agents.hiql import HIQL
from hr.agents.iql import IQL
from hr.agents.nsacbc import NSACBC
from hr.agents.sacbc import SACBC
from hr.agents.sharsa import SHARSA
from hr.config import ConfigError, build
from hr.tasks import Task

__all__ = ["Method", "METHODS", "AGENTS", "OFFLINE_AGENTS", "FLAT", "HORIZON_REDUCTION",
           "STANDARD", "REDUCED", "register", "unregister", "label", "is_reduced", "reduces", "alpha", "agent_config"]

STANDARD, REDUCED = "standard", "horizon reduction"  # the two families


@dataclasses.dataclass(frozen=True)
class Method:
    """One row of the method table.

    ``agent`` is the agent class (None for a method that is not an offline GCRL agent, such as
    the combination lock's DQN pair, which :mod:`hr.studies.toy_horizon` trains itself);
    its config is ``agent.Config``. ``reduces`` is the horizon a horizon-reduction method
    shortens (``'value'``, ``'policy'``, ``'value & policy'``; ``'-'`` for a flat method).
    ``alphas`` maps a tuned task to the paper's coefficient, set on the config fields
    ``alpha_fields``. ``task_actor_goals``: does the method take the task's actor goal ratios
    (behaviour cloning keeps its own, the trajectory-goal ratios (0, 1, 0, 0)).
    ``task_fields`` maps a config field to the per-task setting that sets it
    (:meth:`hr.tasks.Task.settings`).
    """

    name: str
    label: str
    agent: Any
    family: str
    reduces: str
    colour: str
    marker: str
    alphas: Mapping[str, float] = dataclasses.field(default_factory=dict)
    alpha_fields: tuple[str, ...] = ()
    task_actor_goals: bool = True
    task_fields: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if self.family not in (STANDARD, REDUCED):
            raise ValueError(f"method {self.name}: family must be {STANDARD!r} or {REDUCED!r}")
        if (self.family == STANDARD) != (self.reduces == "-"):
            raise ValueError(f"method {self.name}: a flat method reduces '-', a horizon-reduction "
                             f"method names the horizon it reduces (got {self.reduces!r})")
        if bool(self.alphas) != bool(self.alpha_fields):
            raise ValueError(f"method {self.name}: alphas and alpha_fields go together")

    @property
    def linestyle(self) -> str:
        """Flat methods are drawn dashed, horizon reduction solid."""
        return "--" if self.family == STANDARD else "-"


def _alphas(**by_task: float) -> dict:
    return {task.replace("_", "-"): a for task, a in by_task.items()}


# The rows, in the paper's order (standard methods, then horizon reduction). Colours: flat
# methods in blues and purples, horizon reduction in reds and oranges. Alphas: the paper's
# table policy_hyp (cube-octuple, puzzle-4x5/4x6, humanoidmaze-giant; appendix A's cube-double
# and puzzle-4x4).
_ROWS = (
    Method("fbc", "flow BC", FBC, STANDARD, "-", "#6baed6", "o", task_actor_goals=False),
    Method("iql", "IQL", IQL, STANDARD, "-", "#41b6c4", "s",
           _alphas(cube_octuple=10, puzzle_4x5=1, puzzle_4x6=1, humanoidmaze_giant=0.3,
                   cube_double=3, puzzle_4x4=1), ("alpha",)),
    Method("crl", "CRL", CRL, STANDARD, "-", "#253494", "^",
           _alphas(cube_octuple=3, puzzle_4x5=1, puzzle_4x6=1, humanoidmaze_giant=0.3,
                   cube_double=10, puzzle_4x4=3), ("alpha",)),
    Method("sacbc", "SAC+BC", SACBC, STANDARD, "-", "#1f78b4", "D",
           _alphas(cube_octuple=10, puzzle_4x5=0.3, puzzle_4x6=0.3, humanoidmaze_giant=0.1,
                   cube_double=1, puzzle_4x4=0.3), ("alpha",)),
    Method("fql", "FQL", FQL, STANDARD, "-", "#7570b3", "v",
           _alphas(cube_octuple=3, puzzle_4x5=3, puzzle_4x6=3, humanoidmaze_giant=3), ("alpha",)),
    Method("nsacbc", "n-SAC+BC", NSACBC, REDUCED, "value", "#fd8d3c", "s",
           _alphas(cube_octuple=0.1, puzzle_4x5=0.1, puzzle_4x6=0.1, humanoidmaze_giant=0.03),
           ("alpha",)),
    Method("hfbc", "HFBC", HFBC, REDUCED, "policy", "#fdae6b", "^", task_actor_goals=False),
    Method("hiql", "HIQL", HIQL, REDUCED, "policy", "#d94801", "v",
           _alphas(cube_octuple=10, puzzle_4x5=3, puzzle_4x6=3, humanoidmaze_giant=3),
           ("low_alpha", "high_alpha"), task_fields={"expectile": "hiql_expectile"}),
    Method("sharsa", "SHARSA", SHARSA, REDUCED, "value & policy", "#cb181d", "o"),
    Method("dsharsa", "double SHARSA", DSHARSA, REDUCED, "value & policy", "#67000d", "D"),
    # The combination lock's learners (hr.studies.toy_horizon; agent hr.agents.dqn).
    Method("dqn", "1-step DQN", None, STANDARD, "-", "#2b8cbe", "o"),
    Method("ndqn", "n-step DQN", None, REDUCED, "value", "#e6550d", "s"),
)

METHODS: dict[str, Method] = {m.name: m for m in _ROWS}
# name -> agent class: the offline GCRL agents hr.train can run (register() adds to it).
AGENTS: dict[str, Any] = {n: m.agent for n, m in METHODS.items() if m.agent is not None}
# The paper's ten, in its order, and its two families of them.
OFFLINE_AGENTS: tuple[str, ...] = tuple(AGENTS)
FLAT: tuple[str, ...] = tuple(n for n in OFFLINE_AGENTS if METHODS[n].family == STANDARD)
HORIZON_REDUCTION: tuple[str, ...] = tuple(n for n in OFFLINE_AGENTS if METHODS[n].family == REDUCED)


def register(method: Method) -> None:
    """Add a row (a method defined outside the workbook). Its name, label, colour and marker
    pair must be new: one name, one look."""
    taken = [(what, other.name) for other in METHODS.values() for what, same in (
        ("name", other.name == method.name), ("label", other.label == method.label),
        ("colour and marker", (other.colour, other.marker) == (method.colour, method.marker)))
        if same]
    if taken:
        raise ConfigError(f"method '{method.name}': its " + ", ".join(
            f"{what} is {other}'s" for what, other in taken))
    METHODS[method.name] = method
    if method.agent is not None:
        AGENTS[method.name] = method.agent


def unregister(name: str) -> None:
    """Remove a row :func:`register` added (tests)."""
    if name in (m.name for m in _ROWS):
        raise ConfigError(f"method '{name}' is one of the workbook's own; it cannot be removed")
    METHODS.pop(name, None)
    AGENTS.pop(name, None)


def label(name: str) -> str:
    """The paper's name of a method (``'sacbc' -> 'SAC+BC'``); unknown names unchanged."""
    return METHODS[name].label if name in METHODS else name


def is_reduced(name: str) -> bool:
    """Is ``name`` a horizon-reduction method (False for a flat one or one not in the table)?"""
    return name in METHODS and METHODS[name].family == REDUCED


def reduces(name: str) -> str:
    """The horizon a method reduces (``'-'`` for a flat method or one not in the table)."""
    return METHODS[name].reduces if name in METHODS else "-"


def alpha(name: str, task: Task | str) -> float:
    """The paper's policy-extraction coefficient of method ``name`` on ``task`` (a
    :class:`hr.tasks.Task`, or a name such as ``'puzzle-4x5'``); for a task the paper did not tune
    (cube-single, puzzle-3x3, pointmaze, ...), the value of the tuned task that stands in for it
    (:attr:`hr.tasks.Task.tuned_stand_ins`: its domain's easier tuned task when that has one,
    the short-horizon setting, else its main task)."""
    task = Task.parse(task)
    alphas = METHODS[name].alphas
    for source in task.tuned_stand_ins:
        if source in alphas:
            return alphas[source]
    raise ConfigError(f"no alpha for '{name}' on '{task.base}'")


def agent_config(name: str, task: Task | str | None = None, **overrides) -> AgentConfig:
    """The config of agent ``name`` on ``task`` (paper values), with ``overrides`` applied.

    ``agent_config('sharsa', 'puzzle-4x5')`` is SHARSA as the paper ran it on puzzle-4x5
    (``task``: a :class:`hr.tasks.Task`, or a name, parsed here, for a call from outside a run);
    ``task=None`` gives the class defaults. Unknown names and keys raise :class:`ConfigError`.
    """
    if name not in AGENTS:
        raise ConfigError(f"unknown agent '{name}'; known: {', '.join(AGENTS)}")
    method = METHODS[name]
    cls = method.agent.Config
    values: dict[str, Any] = {}
    if task is not None:
        task = Task.parse(task)
        t = task.settings()
        fields = {f.name for f in dataclasses.fields(cls)}
        for key in ("discount", "subgoal_steps", "q_agg"):
            if key in fields:
                values[key] = t[key]
        if method.task_actor_goals:
            values["actor_goals"] = t["actor_goals"]
        for field, setting in method.task_fields.items():
            values[field] = t[setting]
        if method.alpha_fields:
            a = alpha(name, task)
            values.update(dict.fromkeys(method.alpha_fields, a))
    values.update(overrides)
    return build(cls, values)
