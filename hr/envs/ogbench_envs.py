"""OGBench evaluation environments of a task (docs/data.md and docs/evaluation.md).

A task (:class:`hr.tasks.Task`) names an OGBench dataset: ``cube-double-play-oraclerep-v0``,
``pointmaze-medium-navigate-oraclerep-v0``, ``puzzle-4x4-play-singletask-task2-v0``, ... The
environment behind it is made by ``ogbench.make_env_and_datasets(task.dataset_name,
env_only=True)``, so ``use_oracle_rep`` and single-task wrapping are OGBench's own.

Evaluation protocol (docs/evaluation.md): every goal-conditioned task has evaluation goals
``task_id = 1..5``, reset with ``env.reset(options=dict(task_id=k))``; the goal vector is
``info['goal']`` (the oracle representation for ``oraclerep`` names). ``cube-double`` drops task 4
(the swap, paper appendix E.2). A single-task name evaluates its one fixed task.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from hr.tasks import Task

__all__ = [
    "EvalSetup",
    "make_env",
    "eval_task_ids",
    "task_goal",
    "task_goals",
    "episode_length",
    "env_dims",
    "make_eval_setup",
]

# Evaluation goals left out per environment (paper appendix E.2: cube-double's swap task).
_EXCLUDED_TASKS = {"cube-double-v0": (4,)}


def make_env(task: Task, **env_kwargs):
    """The evaluation environment of ``task``, made by OGBench itself.

    Extra keyword arguments go to ``gymnasium.make`` (OGBench passes them through).
    """
    import ogbench  # seconds to import (MuJoCo, every environment): only when an env is made

    return ogbench.make_env_and_datasets(task.dataset_name, env_only=True, **env_kwargs)


def eval_task_ids(task: Task, env=None) -> list[int]:
    """Evaluation ``task_id`` values of ``task`` (docs/evaluation.md).

    ``1..num_tasks`` without the excluded ones (cube-double: task 4); a single-task env has
    only its fixed task (OGBench resolves ``task0``/no suffix to the env's default task).
    """
    env = env if env is not None else make_env(task)
    unwrapped = env.unwrapped
    if task.singletask:
        return [int(unwrapped._reward_task_id)]
    excluded = _EXCLUDED_TASKS.get(task.env_name, ())
    return [k for k in range(1, unwrapped.num_tasks + 1) if k not in excluded]


def task_goal(env, task_id: int, seed: int | None = None) -> np.ndarray:
    """Goal vector of evaluation task ``task_id``: ``info['goal']`` after the task's reset."""
    _, info = env.reset(seed=seed, options=dict(task_id=task_id))
    return np.asarray(info["goal"], dtype=np.float32)


def task_goals(task: Task, env=None, seed: int = 0) -> dict[int, np.ndarray]:
    """``{task_id: goal vector}`` for every evaluation task of ``task``.

    With ``oraclerep`` names (the paper's) the vectors are reproducible. A full-observation
    goal of a manipulation env is not quite: OGBench settles the goal scene with a few random
    arm actions drawn from an unseeded action space, so its arm part varies between calls.
    """
    env = env if env is not None else make_env(task)
    return {k: task_goal(env, k, seed=seed) for k in eval_task_ids(task, env)}


def episode_length(task: Task) -> int:
    """Evaluation episode length: ``max_episode_steps`` as the environment registers it."""
    import gymnasium  # with ogbench, only when an environment is asked about
    import ogbench  # noqa: F401  (registers the environments)

    return int(gymnasium.spec(task.eval_env_name).max_episode_steps)


@functools.cache
def env_dims(task: Task) -> tuple[int, int]:
    """``(observation dim, action dim)`` of the task's registered environment
    (:attr:`hr.tasks.Task.env_name`; cached: it builds one)."""
    import gymnasium  # with ogbench, only when an environment is asked about
    import ogbench  # noqa: F401  (registers the environments)

    env = gymnasium.make(task.env_name)
    try:
        return int(env.observation_space.shape[0]), int(env.action_space.shape[0])
    finally:
        env.close()


@dataclasses.dataclass
class EvalSetup:
    """Everything an evaluation loop needs for one task."""

    task: Task
    env: object
    task_ids: list[int]
    goals: dict[int, np.ndarray]
    max_episode_steps: int


def make_eval_setup(task: Task, seed: int = 0, **env_kwargs) -> EvalSetup:
    """Env, evaluation task ids, their goal vectors and the episode length, in one call."""
    env = make_env(task, **env_kwargs)
    return EvalSetup(
        task=task,
        env=env,
        task_ids=eval_task_ids(task, env),
        goals=task_goals(task, env, seed=seed),
        max_episode_steps=episode_length(task),
    )
