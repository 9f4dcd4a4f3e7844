"""Goal-conditioned batch sampling in JAX, run inside the jitted update (semantics.md §2, §3).

Every function here is pure: it takes a ``jax.random`` key, a :class:`hr.data.DeviceDataset`
(device arrays), a static :class:`SamplingConfig` and a static batch size, and returns a dict
of arrays. Nothing goes through the host, so ``jax.jit`` / ``lax.scan`` can fuse sampling with
the gradient step. Each batch costs O(batch) gathers: ``final_idx`` and ``valid_idx`` are
precomputed per shard.

Batch keys (the agents code against exactly these names):

flat (:func:`sample_flat`)
    ``observations, actions, next_observations, value_goals, actor_goals, rewards, masks``
hierarchical (:func:`sample_hierarchical`): the flat keys plus
    ``high_value_goals, high_value_subgoals, high_value_next_observations, high_value_steps,
    high_value_rewards, high_value_masks, high_actor_goals, high_actor_targets,
    low_actor_goals, low_value_goals, low_value_rewards, low_value_masks``

Reward conventions (``gc_negative``): False gives 0/1 rewards (BCE value losses), True gives
-1/0 rewards (regression losses).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from hr.config import require
from hr.data import DeviceDataset

__all__ = [
    "SamplingConfig",
    "sample_rows",
    "sample_goal_indices",
    "one_step_reward_mask",
    "n_step_targets",
    "sample_flat",
    "sample_hierarchical",
    "FLAT_KEYS",
    "HIERARCHICAL_KEYS",
]

FLAT_KEYS = (
    "observations", "actions", "next_observations", "value_goals", "actor_goals", "rewards",
    "masks",
)
HIERARCHICAL_KEYS = FLAT_KEYS + (
    "high_value_goals", "high_value_subgoals", "high_value_next_observations",
    "high_value_steps", "high_value_rewards", "high_value_masks", "high_actor_goals",
    "high_actor_targets", "low_actor_goals", "low_value_goals", "low_value_rewards",
    "low_value_masks",
)

# Geometric offsets beyond this are clipped to the episode end anyway; the cap keeps the float
# -> int32 cast defined when 1 - discount is tiny.
_MAX_OFFSET = 2**30


@dataclasses.dataclass(frozen=True)
class SamplingConfig:
    """Goal-relabelling settings; defaults are the paper's (hyperparameters.md).

    Value goals ``(cur, traj, rand) = (0.2, 0.5, 0.3)`` with uniform trajectory offsets; actor
    goals for BC ``(0, 1, 0)`` with geometric offsets; ``discount`` 0.999 (0.99 for cube-double
    and puzzle-4x4). ``subgoal_steps`` is ``n`` of §3 (25 for puzzle, 50 for cube-octuple and
    humanoidmaze); ``actor_subgoal_steps`` (HIQL) defaults to ``n``.
    ``bootstrap_at_episode_end=False`` reproduces the paper's edge case (§3).
    Frozen and hashable, so it is a static argument of ``jax.jit``.
    """

    discount: float = 0.999
    value_p_curgoal: float = 0.2
    value_p_trajgoal: float = 0.5
    value_p_randomgoal: float = 0.3
    value_geom_sample: bool = False
    actor_p_curgoal: float = 0.0
    actor_p_trajgoal: float = 1.0
    actor_p_randomgoal: float = 0.0
    actor_geom_sample: bool = True
    gc_negative: bool = False
    subgoal_steps: int = 25
    actor_subgoal_steps: int | None = None
    bootstrap_at_episode_end: bool = False

    def validate(self) -> None:
        require(0.0 < self.discount <= 1.0, "discount", f"must be in (0, 1], got {self.discount}")
        for who in ("value", "actor"):
            ps = [getattr(self, f"{who}_p_{k}goal") for k in ("cur", "traj", "random")]
            for k, p in zip(("cur", "traj", "random"), ps):
                require(0.0 <= p <= 1.0, f"{who}_p_{k}goal", f"must be in [0, 1], got {p}")
            require(math.isclose(sum(ps), 1.0, abs_tol=1e-6), f"{who}_p_*goal",
                    f"ratios (cur, traj, random) must sum to 1, got {tuple(ps)}")
        require(self.subgoal_steps >= 1, "subgoal_steps", f"must be >= 1, got {self.subgoal_steps}")
        if self.actor_subgoal_steps is not None:
            require(self.actor_subgoal_steps >= 1, "actor_subgoal_steps",
                    f"must be >= 1, got {self.actor_subgoal_steps}")

    def __post_init__(self):
        self.validate()

    @property
    def actor_steps(self) -> int:
        return self.subgoal_steps if self.actor_subgoal_steps is None else self.actor_subgoal_steps

    @property
    def low_discount(self) -> float:
        """Double SHARSA's low-level discount ``1 - 1/n`` (paper appendix D)."""
        return 1.0 - 1.0 / self.subgoal_steps


def sample_rows(key: jax.Array, data: DeviceDataset, batch_size: int) -> jax.Array:
    """``batch_size`` valid rows, uniformly (int32)."""
    j = jax.random.randint(key, (batch_size,), 0, data.valid_idx.shape[0])
    return data.valid_idx[j]


def _geometric(key: jax.Array, p: float, shape) -> jax.Array:
    """``k ~ Geometric(p)`` on {1, 2, ...} by inversion: ``P(k > m) = (1 - p)**m``."""
    if p >= 1.0:
        return jnp.ones(shape, jnp.int32)
    u = 1.0 - jax.random.uniform(key, shape)  # (0, 1]: log(u) is finite
    if p <= 0.0:
        return jnp.full(shape, _MAX_OFFSET, jnp.int32)
    k = jnp.floor(jnp.log(u) / math.log1p(-p)) + 1.0
    return jnp.minimum(k, _MAX_OFFSET).astype(jnp.int32)


def sample_goal_indices(
    key: jax.Array,
    data: DeviceDataset,
    idx: jax.Array,
    p_curgoal: float,
    p_trajgoal: float,
    p_randomgoal: float,
    discount: float,
    geom_sample: bool,
) -> jax.Array:
    """Goal rows for rows ``idx`` from the mixture of semantics.md §2 (hindsight relabelling).

    - random: a uniformly random valid row of the shard;
    - trajectory, geometric: ``min(i + k, final(i))``, ``k ~ Geometric(1 - discount)``;
    - trajectory, uniform: uniform on ``[min(i + 1, final(i)), final(i)]`` as the rounded
      convex combination ``round(lo * d + final * (1 - d))``, ``d ~ U[0, 1)``;
    - ``p_cur == 1`` gives ``i``; otherwise trajectory w.p. ``p_traj / (1 - p_cur)``, else
      random, then ``i`` w.p. ``p_cur``.

    The probabilities are static Python floats; ``p_randomgoal`` is implied by the other two
    and only checked by :class:`SamplingConfig`.
    """
    del p_randomgoal
    if p_curgoal >= 1.0:
        return idx
    k_rand, k_traj, k_pick, k_cur = jax.random.split(key, 4)
    (n,) = idx.shape
    final = data.final_idx[idx]
    random_goal = sample_rows(k_rand, data, n)
    if geom_sample:
        traj_goal = jnp.minimum(idx + _geometric(k_traj, 1.0 - discount, (n,)), final)
    else:
        lo = jnp.minimum(idx + 1, final)
        d = jax.random.uniform(k_traj, (n,))
        mid = jnp.round(lo.astype(jnp.float32) * d + final.astype(jnp.float32) * (1.0 - d))
        # float32 rounding of the two products can step one row outside [lo, final].
        traj_goal = jnp.clip(mid.astype(jnp.int32), lo, final)
    pick_traj = jax.random.uniform(k_pick, (n,)) < p_trajgoal / (1.0 - p_curgoal)
    goal = jnp.where(pick_traj, traj_goal, random_goal)
    if p_curgoal > 0.0:
        goal = jnp.where(jax.random.uniform(k_cur, (n,)) < p_curgoal, idx, goal)
    return goal


def one_step_reward_mask(idx: jax.Array, goal: jax.Array, gc_negative: bool):
    """Semantics.md §2: ``success = (goal == i)``; ``mask = 1 - success``;
    ``reward = success`` (0/1) or ``success - 1`` (-1/0, ``gc_negative``)."""
    success = (idx == goal).astype(jnp.float32)
    reward = success - 1.0 if gc_negative else success
    return reward, 1.0 - success


def n_step_targets(
    idx: jax.Array,
    goal: jax.Array,
    final: jax.Array,
    n: int,
    discount: float,
    gc_negative: bool,
    bootstrap_at_episode_end: bool = False,
):
    """Steps, next row, reward and mask of the n-step target (semantics.md §3).

    ::

        steps = min(n, final(i) - i)
        if 0 <= g - i < steps: steps = g - i     # the goal is reached inside the segment
        next  = i + steps
        success = steps < n                      # default: the paper's edge case
        reward  = discount**steps * success       (0/1)
                = -(1 - discount**steps) / (1 - discount)   (-1/0; -steps when discount = 1)
        mask    = 1 - success
        target  = reward + discount**steps * mask * V(s_next, g)

    By default an episode ending within ``n`` steps counts as success even when ``g`` lies
    elsewhere (how the paper's numbers were produced). ``bootstrap_at_episode_end=True``
    counts success only when ``g`` is reached inside the segment and bootstraps otherwise.
    Returns ``(steps int32, next int32, reward float32, mask float32)``.
    """
    steps = jnp.minimum(n, final - idx)
    offset = goal - idx
    reached = (offset >= 0) & (offset < steps)
    steps = jnp.where(reached, offset, steps)
    nxt = idx + steps
    success = reached if bootstrap_at_episode_end else steps < n
    success = success.astype(jnp.float32)
    disc = jnp.float32(discount) ** steps.astype(jnp.float32)
    if gc_negative:
        if discount == 1.0:
            reward = -steps.astype(jnp.float32)
        else:
            reward = -(1.0 - disc) / (1.0 - discount)
    else:
        reward = disc * success
    return steps.astype(jnp.int32), nxt.astype(jnp.int32), reward, 1.0 - success


def _flat(key, data: DeviceDataset, config: SamplingConfig, batch_size: int, idx):
    k_idx, k_value, k_actor = jax.random.split(key, 3)
    if idx is None:
        idx = sample_rows(k_idx, data, batch_size)
    value_goal = sample_goal_indices(
        k_value, data, idx, config.value_p_curgoal, config.value_p_trajgoal,
        config.value_p_randomgoal, config.discount, config.value_geom_sample,
    )
    actor_goal = sample_goal_indices(
        k_actor, data, idx, config.actor_p_curgoal, config.actor_p_trajgoal,
        config.actor_p_randomgoal, config.discount, config.actor_geom_sample,
    )
    rewards, masks = one_step_reward_mask(idx, value_goal, config.gc_negative)
    batch = {
        "observations": data.observations[idx],
        "actions": data.actions[idx],
        "next_observations": data.observations[idx + 1],  # compact form: valid i has i + 1
        "value_goals": data.goal_reps[value_goal],
        "actor_goals": data.goal_reps[actor_goal],
        "rewards": rewards,
        "masks": masks,
    }
    return batch, idx, value_goal, actor_goal


def sample_flat(
    key: jax.Array,
    data: DeviceDataset,
    config: SamplingConfig,
    batch_size: int,
    idx: jax.Array | None = None,
) -> dict[str, jax.Array]:
    """A flat goal-conditioned batch (semantics.md §2).

    ``observations, actions, next_observations`` of uniformly sampled valid rows (or of the
    given ``idx``), ``value_goals`` / ``actor_goals`` drawn independently with the value / actor
    ratios, and the one-step ``rewards`` / ``masks`` of the value goal. ``config`` and
    ``batch_size`` must be static under ``jax.jit``.
    """
    return _flat(key, data, config, batch_size, idx)[0]


def sample_hierarchical(
    key: jax.Array,
    data: DeviceDataset,
    config: SamplingConfig,
    batch_size: int,
    idx: jax.Array | None = None,
) -> dict[str, jax.Array]:
    """A hierarchical batch: the flat keys plus the n-step / subgoal keys (semantics.md §3).

    With ``n = config.subgoal_steps`` and ``n_a = config.actor_steps``:

    - ``high_value_goals``: the value goal (the same draw as ``value_goals``);
      ``high_value_steps / _rewards / _masks`` from :func:`n_step_targets` with ``n``;
      ``high_value_next_observations = observations[next]`` and ``high_value_subgoals``, the
      goal rep of ``next`` (the subgoal "action" of SHARSA's high-level value).
    - ``high_actor_goals``: the actor goal (the same draw as ``actor_goals``);
      ``high_actor_targets``: the goal rep of ``i + steps`` for that goal with ``n_a``, the
      same clipping as the value's (so ``min(i + n_a, g)`` for a goal later in the episode).
    - ``low_actor_goals``: the goal rep of ``min(i + n_a, final(i))``, never clipped to the goal.
      (``n_a = n`` unless ``actor_subgoal_steps`` is set: the low level follows the targets the
      high-level actor is trained to emit.)
    - ``low_value_goals``: double SHARSA's low-level goals, drawn with the value ratios but
      geometric offsets at ``low_discount = 1 - 1/n``; ``low_value_rewards / _masks`` are the
      one-step ones of §2.
    """
    k_flat, k_low = jax.random.split(key)
    batch, idx, value_goal, actor_goal = _flat(k_flat, data, config, batch_size, idx)
    final = data.final_idx[idx]
    n, n_a, gamma = config.subgoal_steps, config.actor_steps, config.discount

    steps, nxt, h_rew, h_mask = n_step_targets(
        idx, value_goal, final, n, gamma, config.gc_negative, config.bootstrap_at_episode_end
    )
    _, actor_next, _, _ = n_step_targets(
        idx, actor_goal, final, n_a, gamma, config.gc_negative, config.bootstrap_at_episode_end
    )
    low_goal = sample_goal_indices(
        k_low, data, idx, config.value_p_curgoal, config.value_p_trajgoal,
        config.value_p_randomgoal, config.low_discount, True,
    )
    low_rew, low_mask = one_step_reward_mask(idx, low_goal, config.gc_negative)
    batch.update(
        high_value_goals=batch["value_goals"],
        high_value_subgoals=data.goal_reps[nxt],
        high_value_next_observations=data.observations[nxt],
        high_value_steps=steps,
        high_value_rewards=h_rew,
        high_value_masks=h_mask,
        high_actor_goals=batch["actor_goals"],
        high_actor_targets=data.goal_reps[actor_next],
        low_actor_goals=data.goal_reps[jnp.minimum(idx + n_a, final)],
        low_value_goals=data.goal_reps[low_goal],
        low_value_rewards=low_rew,
        low_value_masks=low_mask,
    )
    return batch
