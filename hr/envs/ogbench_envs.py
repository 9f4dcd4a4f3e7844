"""OGBench evaluation environments for a dataset name (docs/data.md and docs/evaluation.md).

A *dataset name* is what OGBench calls it: ``cube-double-play-oraclerep-v0``,
``pointmaze-medium-navigate-oraclerep-v0``, ``puzzle-4x4-play-singletask-task2-v0``, ... The
environment behind it is made by ``ogbench.make_env_and_datasets(name, env_only=True)``, so the
name parsing, ``use_oracle_rep`` and single-task wrapping are OGBench's own.

Evaluation protocol (docs/evaluation.md): every goal-conditioned task has evaluation goals
``task_id = 1..5``, reset with ``env.reset(options=dict(task_id=k))``; the goal vector is
``info['goal']`` (the oracle representation for ``oraclerep`` names). ``cube-double`` drops task 4
(the swap, paper appendix E.2). A single-task name evaluates its one fixed task.
"""

from __future__ import annotations

import dataclasses
import functools
import re

import numpy as np

__all__ = [
    "DatasetName",
    "EvalSetup",
    "parse_dataset_name",
    "make_env",
    "eval_task_ids",
    "task_goal",
    "task_goals",
    "episode_length",
    "env_dims",
    "make_eval_setup",
]

# Dataset types OGBench ships for the state-based tasks this project uses.
_DATASET_TYPES = ("play", "noisy", "navigate", "stitch", "explore")
# Evaluation goals left out per environment (paper appendix E.2: cube-double's swap task).
_EXCLUDED_TASKS = {"cube-double-v0": (4,)}


@dataclasses.dataclass(frozen=True)
class DatasetName:
    """A parsed OGBench dataset name.

    ``env_name`` is the registered gymnasium id of the plain goal-conditioned environment
    (``cube-double-v0``), which is also what data generation steps (docs/data.md).
    """

    name: str
    task: str  # e.g. "cube-double", "pointmaze-medium"
    dataset_type: str  # "play", "navigate", ...
    version: str  # "v0"
    oraclerep: bool
    singletask: bool
    singletask_id: int | None  # None: OGBench's default task of the single-task env

    @property
    def env_name(self) -> str:
        return f"{self.task}-{self.version}"

    @property
    def base_dataset_name(self) -> str:
        """The file stem OGBench downloads for this name (``cube-double-play-v0``)."""
        return f"{self.task}-{self.dataset_type}-{self.version}"

    @property
    def domain(self) -> str:
        return self.task.split("-")[0]


def parse_dataset_name(name: str) -> DatasetName:
    """Split ``<task>-<type>[-oraclerep|-singletask[-taskK]]-v<k>`` into its parts.

    Raises ``ValueError`` naming the part that does not fit.
    """
    splits = name.split("-")
    if len(splits) < 3 or not re.fullmatch(r"v\d+", splits[-1]):
        raise ValueError(
            f"dataset name {name!r} must look like '<task>-<type>[-oraclerep]-v0', "
            "e.g. 'cube-double-play-oraclerep-v0'"
        )
    version = splits[-1]
    body = splits[:-1]
    oraclerep = singletask = False
    singletask_id = None
    if "singletask" in body:
        pos = body.index("singletask")
        tail = body[pos + 1 :]
        if tail:
            m = re.fullmatch(r"task(\d+)", tail[0]) if len(tail) == 1 else None
            if m is None:
                raise ValueError(f"dataset name {name!r}: expected 'singletask[-taskK]'")
            singletask_id = int(m.group(1))
        singletask = True
        body = body[:pos]
    elif body[-1] == "oraclerep":
        oraclerep = True
        body = body[:-1]
    dataset_type = body[-1]
    if dataset_type not in _DATASET_TYPES:
        raise ValueError(
            f"dataset name {name!r}: unknown dataset type {dataset_type!r} "
            f"(expected one of {', '.join(_DATASET_TYPES)})"
        )
    task = "-".join(body[:-1])
    if not task:
        raise ValueError(f"dataset name {name!r} has no task part")
    return DatasetName(name, task, dataset_type, version, oraclerep, singletask, singletask_id)


def make_env(dataset_name: str, **env_kwargs):
    """The evaluation environment for ``dataset_name``, made by OGBench itself.

    Extra keyword arguments go to ``gymnasium.make`` (OGBench passes them through).
    """
    import ogbench

    parse_dataset_name(dataset_name)  # fail early with our message
    return ogbench.make_env_and_datasets(dataset_name, env_only=True, **env_kwargs)


def eval_task_ids(dataset_name: str, env=None) -> list[int]:
    """Evaluation ``task_id`` values for ``dataset_name`` (docs/evaluation.md).

    ``1..num_tasks`` without the excluded ones (cube-double: task 4); a single-task env has
    only its fixed task (OGBench resolves ``task0``/no suffix to the env's default task).
    """
    parsed = parse_dataset_name(dataset_name)
    env = env if env is not None else make_env(dataset_name)
    unwrapped = env.unwrapped
    if parsed.singletask:
        return [int(unwrapped._reward_task_id)]
    excluded = _EXCLUDED_TASKS.get(parsed.env_name, ())
    return [k for k in range(1, unwrapped.num_tasks + 1) if k not in excluded]


def task_goal(env, task_id: int, seed: int | None = None) -> np.ndarray:
    """Goal vector of evaluation task ``task_id``: ``info['goal']`` after the task's reset."""
    _, info = env.reset(seed=seed, options=dict(task_id=task_id))
    return np.asarray(info["goal"], dtype=np.float32)


def task_goals(dataset_name: str, env=None, seed: int = 0) -> dict[int, np.ndarray]:
    """``{task_id: goal vector}`` for every evaluation task of ``dataset_name``.

    With ``oraclerep`` names (the paper's) the vectors are reproducible. A full-observation
    goal of a manipulation env is not quite: OGBench settles the goal scene with a few random
    arm actions drawn from an unseeded action space, so its arm part varies between calls.
    """
    env = env if env is not None else make_env(dataset_name)
    return {k: task_goal(env, k, seed=seed) for k in eval_task_ids(dataset_name, env)}


def episode_length(dataset_name: str) -> int:
    """Evaluation episode length: ``max_episode_steps`` as the environment registers it."""
    import gymnasium
    import ogbench  # noqa: F401  (registers the environments)

    parsed = parse_dataset_name(dataset_name)
    env_id = parsed.env_name
    if parsed.singletask:
        suffix = "" if parsed.singletask_id is None else f"-task{parsed.singletask_id}"
        env_id = f"{parsed.task}-singletask{suffix}-{parsed.version}"
    return int(gymnasium.spec(env_id).max_episode_steps)


@functools.cache
def env_dims(env_name: str) -> tuple[int, int]:
    """``(observation dim, action dim)`` of a registered environment (cached: it builds one)."""
    import gymnasium
    import ogbench  # noqa: F401

    env = gymnasium.make(env_name)
    try:
        return int(env.observation_space.shape[0]), int(env.action_space.shape[0])
    finally:
        env.close()


@dataclasses.dataclass
class EvalSetup:
    """Everything an evaluation loop needs for one dataset name."""

    dataset_name: str
    env: object
    task_ids: list[int]
    goals: dict[int, np.ndarray]
    max_episode_steps: int


def make_eval_setup(dataset_name: str, seed: int = 0, **env_kwargs) -> EvalSetup:
    """Env, evaluation task ids, their goal vectors and the episode length, in one call."""
    env = make_env(dataset_name, **env_kwargs)
    return EvalSetup(
        dataset_name=dataset_name,
        env=env,
        task_ids=eval_task_ids(dataset_name, env),
        goals=task_goals(dataset_name, env, seed=seed),
        max_episode_steps=episode_length(dataset_name),
    )
