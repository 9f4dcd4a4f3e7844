"""The agents (one file each: its equations, its typed ``Config`` with the paper's defaults)
and the per-task settings of docs/tasks.md that are not policy extraction.

Every class of the ten offline GCRL agents has the interface

- ``Agent.create(key, example_batch, config) -> agent``
- ``agent.update(batch) -> (agent, info)``  (jittable; ``info`` maps loss names to scalars)
- ``agent.total_loss(params, batch, key) -> (loss, info)``  (validation losses)
- ``agent.sample_actions(observations, goals, key, temperature=1.0) -> actions in [-1, 1]``

and a typed config class ``Agent.Config`` whose defaults are the paper's (puzzle-4x5 where
they depend on the task). Which agents there are, their names and per-task coefficients, is
the method table :mod:`hr.methods` (``hr.methods.AGENTS``, ``hr.methods.agent_config``).
"""

from __future__ import annotations

from hr.config import ConfigError

# Tasks the paper ran (their own discount and step budget); appendix A's easier two.
_PAPER_TASKS = ("cube-octuple", "puzzle-4x5", "puzzle-4x6", "humanoidmaze-giant", "cube-double",
                "puzzle-4x4")
_EASY = ("cube-double", "puzzle-4x4")  # appendix A: gamma 0.99, 2.5M steps
_DOMAINS = ("cube", "puzzle", "humanoidmaze", "antmaze", "pointmaze")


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
    tasks (and their alphas where tuned, see :func:`hr.methods.alpha`); this is our choice, named here
    so that it can be changed in one place.
    """
    task = task_of(task)
    domain = task.split("-")[0]
    if domain not in _DOMAINS:
        raise ConfigError(f"unknown task '{task}' (known domains: {', '.join(_DOMAINS)})")
    navigation = domain in ("humanoidmaze", "antmaze", "pointmaze")
    paper_task = task in _PAPER_TASKS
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


__all__ = ["task_settings", "task_of"]
