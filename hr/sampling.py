"""Goal-conditioned batch sampling in JAX, run inside the jitted update (docs/goals-and-targets.md).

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

Reward-based (``*-singletask-*``) batches (:func:`sample_reward_flat`,
:func:`sample_reward_hierarchical`) have the same keys, but rewards and masks come from the
shard's single-task labels (``DeviceDataset.rewards`` / ``masks``, OGBench's
``relabel_dataset``) instead of hindsight goals, and every goal key holds a constant zero goal
(width 0 for flat batches; the subgoal width for hierarchical ones, whose agents size their
subgoal networks from the goal width), so the agents get no goal information.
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
    "RewardSamplingConfig",
    "step_rewards",
    "reward_n_step_targets",
    "sample_reward_flat",
    "sample_reward_hierarchical",
]

FLAT_KEYS = (
    "observations", "actions", "next_observations", "value_goals", "actor_goals", "rewards",
    "masks",
)
HIERARCHICAL_KEYS = FLAT_KEYS + (
    "high_value_goals", "high_value_subgoals", "high_value_next_observations",
    "high_value_steps", "high_value_rewards", "high_value_masks", "high_actor_goals",
    "high_actor_targets", "high_actor_next_observations", "low_actor_goals", "low_value_goals", "low_value_rewards",
    "low_value_masks",
)

# Geometric offsets beyond this are clipped to the episode end anyway; the cap keeps the float
# -> int32 cast defined when 1 - discount is tiny.
_MAX_OFFSET = 2**30


@dataclasses.dataclass(frozen=True)
class SamplingConfig:
    """Goal-relabelling settings; defaults are the paper's (docs/tasks.md).

    Value goals ``(cur, traj, rand) = (0.2, 0.5, 0.3)`` with uniform trajectory offsets; actor
    goals for BC ``(0, 1, 0)`` with geometric offsets; ``discount`` 0.999 (0.99 for cube-double
    and puzzle-4x4). ``subgoal_steps`` is ``n`` of the n-step targets (25 for puzzle, 50 for cube-octuple and
    humanoidmaze); ``actor_subgoal_steps`` (HIQL) defaults to ``n``.
    ``bootstrap_at_episode_end=False`` reproduces the paper's trajectory-end edge case
    (docs/goals-and-targets.md).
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
    """Goal rows for rows ``idx`` from the mixture of docs/goals-and-targets.md (hindsight relabelling).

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
    """docs/goals-and-targets.md: ``success = (goal == i)``; ``mask = 1 - success``;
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
    """Steps, next row, reward and mask of the n-step target (docs/goals-and-targets.md).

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


def _transitions(data: DeviceDataset, idx: jax.Array) -> dict[str, jax.Array]:
    """``(s_i, a_i, s_{i+1})`` of valid rows ``idx`` (compact form: valid ``i`` has ``i + 1``)."""
    return {"observations": data.observations[idx], "actions": data.actions[idx],
            "next_observations": data.observations[idx + 1]}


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
        **_transitions(data, idx),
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
    """A flat goal-conditioned batch (docs/goals-and-targets.md).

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
    """A hierarchical batch: the flat keys plus the n-step / subgoal keys (docs/goals-and-targets.md).

    With ``n = config.subgoal_steps`` and ``n_a = config.actor_steps``:

    - ``high_value_goals``: the value goal (the same draw as ``value_goals``);
      ``high_value_steps / _rewards / _masks`` from :func:`n_step_targets` with ``n``;
      ``high_value_next_observations = observations[next]`` and ``high_value_subgoals``, the
      goal rep of ``next`` (the subgoal "action" of SHARSA's high-level value).
    - ``high_actor_goals``: the actor goal (the same draw as ``actor_goals``);
      ``high_actor_targets``: the goal rep of ``i + steps`` for that goal with ``n_a``, the
      same clipping as the value's (so ``min(i + n_a, g)`` for a goal later in the episode);
      ``high_actor_next_observations``: that row's observation (HIQL's ``V(s_{h+n}, g)``; a
      gather no other agent reads, so the jitted update drops it).
    - ``low_actor_goals``: the goal rep of ``min(i + n_a, final(i))``, never clipped to the goal.
      (``n_a = n`` unless ``actor_subgoal_steps`` is set: the low level follows the targets the
      high-level actor is trained to emit.)
    - ``low_value_goals``: double SHARSA's low-level goals, drawn with the value ratios but
      geometric offsets at ``low_discount = 1 - 1/n``; ``low_value_rewards / _masks`` are the
      one-step ones (docs/goals-and-targets.md).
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
        high_actor_next_observations=data.observations[actor_next],
        low_actor_goals=data.goal_reps[jnp.minimum(idx + n_a, final)],
        low_value_goals=data.goal_reps[low_goal],
        low_value_rewards=low_rew,
        low_value_masks=low_mask,
    )
    return batch


# --------------------------------------------------------------------------------------------
# Reward-based (single-task) batches
# --------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RewardSamplingConfig:
    """Settings of reward-based batches (``*-singletask-*`` tasks: no hindsight relabelling).

    ``reward_form``:

    - ``'raw'``: OGBench's rewards and masks as they are: ``r_i = (#parts at target) - K`` of
      row ``i``'s state, ``m_i = 1 - success_i``, target ``r_i + gamma m_i V(s_{i+1})``, so
      values lie in ``[-K / (1 - gamma), 0]`` (regression losses: IQL, SARSA);
    - ``'unit'``: the same values mapped affinely into ``[0, 1]`` for BCE losses,
      ``V' = 1 + (1 - gamma) V / K``. ``V = r + gamma m V_next`` holds for every policy's value
      exactly when ``V' = r' + gamma m V'_next`` with ``r' = 1 + (1 - gamma) r / K - gamma m``
      (so ``r' = 1`` at success, ``0`` with every part wrong); masks are unchanged. An affine
      map with positive slope leaves the order of values, hence every argmax, unchanged.

    ``num_components`` is ``K`` (:attr:`hr.tasks.Task.reward_components`); ``subgoal_steps`` is
    ``n`` of the n-step targets, ``actor_subgoal_steps`` (default ``n``) that of the high-level
    actor targets. Frozen and hashable (a static argument of ``jax.jit``).
    """

    discount: float = 0.99
    subgoal_steps: int = 25
    actor_subgoal_steps: int | None = None
    reward_form: str = "raw"
    num_components: int = 1

    def __post_init__(self):
        require(0.0 < self.discount <= 1.0, "discount", f"must be in (0, 1], got {self.discount}")
        require(self.reward_form in ("raw", "unit"), "reward_form",
                f"must be 'raw' or 'unit', got {self.reward_form!r}")
        require(self.reward_form == "raw" or self.discount < 1.0, "reward_form",
                "'unit' needs discount < 1")
        require(self.num_components >= 1, "num_components", "must be >= 1")
        require(self.subgoal_steps >= 1, "subgoal_steps", f"must be >= 1, got {self.subgoal_steps}")
        require(self.actor_subgoal_steps is None or self.actor_subgoal_steps >= 1,
                "actor_subgoal_steps", "must be >= 1")

    @property
    def actor_steps(self) -> int:
        return self.subgoal_steps if self.actor_subgoal_steps is None else self.actor_subgoal_steps


def _require_rewards(data: DeviceDataset) -> None:
    if data.rewards is None or data.masks is None:
        raise ValueError("reward-based sampling needs a single-task dataset (rewards and masks: "
                         "load the shard with a '*-singletask-*' name)")


def step_rewards(data: DeviceDataset, rows: jax.Array, config: RewardSamplingConfig):
    """One-step ``(reward, mask)`` of ``rows`` in ``config.reward_form`` (see the config)."""
    _require_rewards(data)
    r, m = data.rewards[rows], data.masks[rows]
    if config.reward_form == "unit":
        g = config.discount
        r = 1.0 + (1.0 - g) * r / config.num_components - g * m
    return r, m


def reward_n_step_targets(data: DeviceDataset, idx: jax.Array, n: int,
                          config: RewardSamplingConfig):
    """The n-step segment of rows ``idx`` with the single-task rewards: the one-step target
    ``y_i = r_i + gamma m_i y_{i+1}`` unrolled ``L = min(n, final(i) + 1 - i)`` times::

        reward = sum_{k<L} gamma^k (prod_{j<k} m_{i+j}) r_{i+k}
        mask   = prod_{k<L} m_{i+k}
        target = reward + gamma^L mask V(s_{i+L})

    The segment stops at the episode end (``s_{final(i)+1}``, the episode's last row, is
    bootstrapped: play episodes are cut by time, not ended by the task) and at the first
    success row ``j`` (``m_j = 0``: nothing after it counts). ``next`` is ``i + L``, or ``j``
    when the task is solved inside the segment (the subgoal then is the success state).
    Returns ``(steps int32, next int32, reward float32, mask float32)``; ``steps`` is ``L``
    (``j - i + 1`` when solved; unused then, as the mask is 0).
    """
    final = data.final_idx[idx]
    length = jnp.minimum(n, final + 1 - idx)  # >= 1 for a valid row
    ks = jnp.arange(n, dtype=jnp.int32)
    rows = jnp.minimum(idx[:, None] + ks[None, :], final[:, None])
    r, m = step_rewards(data, rows, config)
    inside = ks[None, :] < length[:, None]
    m_in = jnp.where(inside, m, 1.0)
    alive_after = jnp.cumprod(m_in, axis=1)
    alive = jnp.concatenate([jnp.ones_like(alive_after[:, :1]), alive_after[:, :-1]], axis=1)
    disc = jnp.float32(config.discount) ** ks.astype(jnp.float32)
    reward = jnp.sum(jnp.where(inside, disc[None, :] * alive * r, 0.0), axis=1)
    mask = alive_after[:, -1]
    solved = inside & (m == 0)
    has = solved.any(axis=1)
    first = jnp.argmax(solved, axis=1).astype(jnp.int32)
    steps = jnp.where(has, first + 1, length)
    nxt = jnp.where(has, idx + first, idx + length)
    return steps.astype(jnp.int32), nxt.astype(jnp.int32), reward, mask


def _zero_goals(batch_size: int, width: int) -> jax.Array:
    return jnp.zeros((batch_size, width), jnp.float32)


def _reward_flat(key, data, config, batch_size, idx, goal_width):
    if idx is None:
        idx = sample_rows(key, data, batch_size)
    rewards, masks = step_rewards(data, idx, config)
    goals = _zero_goals(idx.shape[0], goal_width)
    batch = {
        **_transitions(data, idx),
        "value_goals": goals,
        "actor_goals": goals,
        "rewards": rewards,
        "masks": masks,
    }
    return batch, idx


def sample_reward_flat(
    key: jax.Array,
    data: DeviceDataset,
    config: RewardSamplingConfig,
    batch_size: int,
    idx: jax.Array | None = None,
) -> dict[str, jax.Array]:
    """A flat reward-based batch: uniform valid rows (or ``idx``), their successors, the
    one-step single-task ``rewards`` / ``masks`` (:func:`step_rewards`), and zero-width
    ``value_goals`` / ``actor_goals`` (no goal)."""
    return _reward_flat(key, data, config, batch_size, idx, 0)[0]


def sample_reward_hierarchical(
    key: jax.Array,
    data: DeviceDataset,
    config: RewardSamplingConfig,
    batch_size: int,
    idx: jax.Array | None = None,
) -> dict[str, jax.Array]:
    """A hierarchical reward-based batch: the keys of :func:`sample_hierarchical`, with

    - ``high_value_*`` from :func:`reward_n_step_targets` with ``n``
      (``high_value_subgoals``: the goal rep of ``next``);
    - ``high_actor_targets``: the goal rep of ``next`` with ``n_a`` (clipped at the success
      state like the value's); ``low_actor_goals``: that of ``i + min(n_a, final(i) + 1 - i)``,
      never clipped at success;
    - every goal key (``value_goals``, ``actor_goals``, ``high_*_goals``, ``low_*_goals``) a
      constant zero goal of the goal-rep width; ``low_value_rewards / _masks`` the one-step
      ones.
    """
    width = data.goal_reps.shape[-1]
    batch, idx = _reward_flat(key, data, config, batch_size, idx, width)
    final = data.final_idx[idx]
    steps, nxt, h_rew, h_mask = reward_n_step_targets(data, idx, config.subgoal_steps, config)
    _, actor_next, _, _ = reward_n_step_targets(data, idx, config.actor_steps, config)
    low_next = idx + jnp.minimum(config.actor_steps, final + 1 - idx)
    goals = batch["value_goals"]
    batch.update(
        high_value_goals=goals,
        high_value_subgoals=data.goal_reps[nxt],
        high_value_next_observations=data.observations[nxt],
        high_value_steps=steps,
        high_value_rewards=h_rew,
        high_value_masks=h_mask,
        high_actor_goals=goals,
        high_actor_targets=data.goal_reps[actor_next],
        high_actor_next_observations=data.observations[actor_next],
        low_actor_goals=data.goal_reps[low_next],
        low_value_goals=goals,
        low_value_rewards=batch["rewards"],
        low_value_masks=batch["masks"],
    )
    return batch
