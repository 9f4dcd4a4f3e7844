"""The agents, by name, and their per-task configs (docs/tasks.md, paper tables
"Common hyperparameters" and "Policy extraction hyperparameters").

``AGENTS`` is a plain dict ``name -> agent class``; others may add entries. Every class of the
ten offline GCRL agents has the interface

- ``Agent.create(key, example_batch, config) -> agent``
- ``agent.update(batch) -> (agent, info)``  (jittable; ``info`` maps loss names to scalars)
- ``agent.total_loss(params, batch, key) -> (loss, info)``  (validation losses)
- ``agent.sample_actions(observations, goals, key, temperature=1.0) -> actions in [-1, 1]``

and a typed config class ``Agent.Config`` whose defaults are the paper's (puzzle-4x5 where
they depend on the task). :func:`agent_config` gives the config of an agent on a task.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from hr.agents.base import Agent, AgentConfig, HierarchicalConfig
from hr.agents.crl import CRL, CRLConfig
from hr.agents.dsharsa import DSHARSA, DSHARSAConfig
from hr.agents.fbc import FBC, FBCConfig
from hr.agents.fql import FQL, FQLConfig
from hr.agents.hfbc import HFBC, HFBCConfig
from hr.agents.hiql import HIQL, HIQLConfig
from hr.agents.iql import IQL, IQLConfig
from hr.agents.nsacbc import NSACBC, NSACBCConfig
from hr.agents.sacbc import SACBC, SACBCConfig
from hr.agents.sharsa import SHARSA, SHARSAConfig
from hr.config import ConfigError, build

for _cls, _cfg in ((FBC, FBCConfig), (IQL, IQLConfig), (CRL, CRLConfig), (SACBC, SACBCConfig),
                   (FQL, FQLConfig), (NSACBC, NSACBCConfig), (HFBC, HFBCConfig),
                   (HIQL, HIQLConfig), (SHARSA, SHARSAConfig), (DSHARSA, DSHARSAConfig)):
    _cls.Config = _cfg

AGENTS: dict[str, Any] = {
    "fbc": FBC,
    "iql": IQL,
    "crl": CRL,
    "sacbc": SACBC,
    "fql": FQL,
    "nsacbc": NSACBC,
    "hfbc": HFBC,
    "hiql": HIQL,
    "sharsa": SHARSA,
    "dsharsa": DSHARSA,
}

# The ten offline GCRL agents of the paper, in its order (standard, then horizon reduction).
OFFLINE_AGENTS = ("fbc", "iql", "crl", "sacbc", "fql", "nsacbc", "hfbc", "hiql", "sharsa",
                  "dsharsa")

# Paper table "Policy extraction hyperparameters": alpha per task and method.
_ALPHA = {
    "cube-octuple": dict(iql=10, crl=3, sacbc=10, fql=3, nsacbc=0.1, hiql=10),
    "puzzle-4x5": dict(iql=1, crl=1, sacbc=0.3, fql=3, nsacbc=0.1, hiql=3),
    "puzzle-4x6": dict(iql=1, crl=1, sacbc=0.3, fql=3, nsacbc=0.1, hiql=3),
    "humanoidmaze-giant": dict(iql=0.3, crl=0.3, sacbc=0.1, fql=3, nsacbc=0.03, hiql=3),
    "cube-double": dict(iql=3, crl=10, sacbc=1),
    "puzzle-4x4": dict(iql=1, crl=3, sacbc=0.3),
}
# Tasks the paper tuned on; any other task of a domain takes its domain's main task's values.
_DOMAIN_MAIN = {"cube": "cube-octuple", "puzzle": "puzzle-4x5", "humanoidmaze": "humanoidmaze-giant",
                "antmaze": "humanoidmaze-giant", "pointmaze": "humanoidmaze-giant"}
_EASY = ("cube-double", "puzzle-4x4")  # appendix A: gamma 0.99, 2.5M steps
_DOMAIN_EASY = {"cube": "cube-double", "puzzle": "puzzle-4x4"}


def _alpha(name: str, task: str) -> float:
    """The paper's alpha for ``name`` on ``task``; for a task it did not tune (cube-single,
    puzzle-3x3, pointmaze, ...), the domain's easier tuned task's value when it has one (the
    short-horizon setting), else the domain's main task's."""
    domain = task.split("-")[0]
    for source in (task, _DOMAIN_EASY.get(domain), _DOMAIN_MAIN[domain]):
        if source in _ALPHA and name in _ALPHA[source]:
            return _ALPHA[source][name]
    raise ConfigError(f"no alpha for '{name}' on '{task}'")


def task_of(name: str) -> str:
    """``'puzzle-4x5-play-oraclerep-v0'`` or ``'puzzle-4x5'`` -> ``'puzzle-4x5'``."""
    parts = name.split("-")
    for i, p in enumerate(parts):
        if p in ("play", "navigate", "stitch", "explore", "noisy", "singletask") or (
            p.startswith("v") and p[1:].isdigit()
        ):
            return "-".join(parts[:i])
    return name


def task_settings(task: str) -> dict:
    """Per-task settings of docs/tasks.md that are not policy extraction: discount,
    horizon reduction ``n``, Q aggregation, actor goal ratios, HIQL's expectile, training
    steps and the shard replace interval.

    Tasks outside the paper's six keep their domain's values (cube, puzzle or navigation)
    with ``gamma = 0.99`` and 1M steps, the short-horizon setting of the paper's easier
    tasks (and their alphas where tuned, see :func:`_alpha`); this is our choice, named here
    so that it can be changed in one place.
    """
    task = task_of(task)
    domain = task.split("-")[0]
    if domain not in _DOMAIN_MAIN:
        raise ConfigError(f"unknown task '{task}' (known domains: {', '.join(_DOMAIN_MAIN)})")
    navigation = domain in ("humanoidmaze", "antmaze", "pointmaze")
    paper_task = task in _ALPHA
    return dict(
        discount=0.999 if paper_task and task not in _EASY else 0.99,
        subgoal_steps=25 if domain == "puzzle" else 50,
        q_agg="mean" if navigation else "min",
        actor_goals={"cube": (0.0, 1.0, 0.0, 0.0), "puzzle": (0.0, 0.5, 0.0, 0.5)}.get(
            domain, (0.0, 0.0, 1.0, 0.0)),
        hiql_expectile=0.7 if domain == "puzzle" else 0.5,
        train_steps=(5_000_000 if task not in _EASY else 2_500_000) if paper_task else 1_000_000,
        replace_interval=4000 if domain == "humanoidmaze" else 1000,
        episode_length_note="as the environment registers it (hr.envs.ogbench_envs)",
    )


def agent_config(name: str, task: str | None = None, **overrides) -> AgentConfig:
    """The config of agent ``name`` on ``task`` (paper values), with ``overrides`` applied.

    ``agent_config('sharsa', 'puzzle-4x5')`` is SHARSA as the paper ran it on puzzle-4x5;
    ``task=None`` gives the class defaults. Unknown names and keys raise :class:`ConfigError`.
    """
    if name not in AGENTS:
        raise ConfigError(f"unknown agent '{name}'; known: {', '.join(AGENTS)}")
    cls = AGENTS[name].Config
    values: dict[str, Any] = {}
    if task is not None:
        t = task_settings(task)
        fields = {f.name for f in dataclasses.fields(cls)}
        values["discount"] = t["discount"]
        if "subgoal_steps" in fields:
            values["subgoal_steps"] = t["subgoal_steps"]
        if "q_agg" in fields:
            values["q_agg"] = t["q_agg"]
        if name not in ("fbc", "hfbc"):  # BC methods keep the BC ratios (0, 1, 0, 0)
            values["actor_goals"] = t["actor_goals"]
        if name == "hiql":
            values["expectile"] = t["hiql_expectile"]
            values["low_alpha"] = values["high_alpha"] = _alpha("hiql", task_of(task))
        elif name in ("iql", "crl", "sacbc", "fql", "nsacbc"):
            values["alpha"] = _alpha(name, task_of(task))
    values.update(overrides)
    return build(cls, values)


__all__ = ["AGENTS", "OFFLINE_AGENTS", "Agent", "AgentConfig", "HierarchicalConfig",
           "agent_config", "task_settings", "task_of"]
