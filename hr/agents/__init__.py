"""The agents, by name, and their per-task configs (docs/tasks.md, paper tables
"Common hyperparameters" and "Policy extraction hyperparameters"; the per-task settings that
are not policy extraction are the task's, :class:`hr.tasks.Task`).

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
from hr.tasks import Task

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


def _alpha(name: str, task: Task) -> float:
    """The paper's alpha for ``name`` on ``task``; for a task it did not tune (cube-single,
    puzzle-3x3, pointmaze, ...), the value of the tuned task that stands in for it
    (:attr:`hr.tasks.Task.tuned_stand_ins`: the domain's easier tuned task when it has one,
    the short-horizon setting, else the domain's main task)."""
    for source in task.tuned_stand_ins:
        if source in _ALPHA and name in _ALPHA[source]:
            return _ALPHA[source][name]
    raise ConfigError(f"no alpha for '{name}' on '{task.base}'")


def agent_config(name: str, task: Task | str | None = None, **overrides) -> AgentConfig:
    """The config of agent ``name`` on ``task`` (paper values), with ``overrides`` applied.

    ``agent_config('sharsa', 'puzzle-4x5')`` is SHARSA as the paper ran it on puzzle-4x5
    (``task``: a :class:`hr.tasks.Task`, or a name, parsed here, for a call from outside a run);
    ``task=None`` gives the class defaults. Unknown names and keys raise :class:`ConfigError`.
    """
    if name not in AGENTS:
        raise ConfigError(f"unknown agent '{name}'; known: {', '.join(AGENTS)}")
    cls = AGENTS[name].Config
    values: dict[str, Any] = {}
    if task is not None:
        t = Task.parse(task)
        fields = {f.name for f in dataclasses.fields(cls)}
        values["discount"] = t.discount
        if "subgoal_steps" in fields:
            values["subgoal_steps"] = t.subgoal_steps
        if "q_agg" in fields:
            values["q_agg"] = t.q_agg
        if name not in ("fbc", "hfbc"):  # BC methods keep the BC ratios (0, 1, 0, 0)
            values["actor_goals"] = t.actor_goals
        if name == "hiql":
            values["expectile"] = t.hiql_expectile
            values["low_alpha"] = values["high_alpha"] = _alpha("hiql", t)
        elif name in ("iql", "crl", "sacbc", "fql", "nsacbc"):
            values["alpha"] = _alpha(name, t)
    values.update(overrides)
    return build(cls, values)


__all__ = ["AGENTS", "OFFLINE_AGENTS", "Agent", "AgentConfig", "HierarchicalConfig",
           "agent_config"]
