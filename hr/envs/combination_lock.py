"""The combination-lock task of section 4.1 (appendix E.1, docs/combination-lock.md), in pure JAX.

``H`` states lie on a chain. A fixed seed draws which state id sits at each position and the
correct ("answer") action of each position. The agent starts at position 0; the answer moves
it one position forward, the other action sends it back to position 0. Every step costs -1;
reaching the last position (the goal) ends the episode. With ``gamma = 1``:

    Q*(s_k, answer_k) = -(H - 1 - k),    Q*(s_k, wrong) = -H.

A state is shown as the ``ceil(log2 H)``-bit binary code of its id.

Datasets are distributions sampled on the fly inside the jitted training step (the paper's
uniform-coverage datasets, with no finite-sample effects):

* ``'1step'``: ``(s, a)`` uniform over all ``2H`` pairs, one transition each;
* ``'nstep'``: a uniform start position, then ``n`` consecutive correct actions (p = 0.5) or
  ``n`` consecutive wrong actions (p = 0.5), cut at the goal.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class Lock(NamedTuple):
    """A combination lock: a PyTree of arrays, so it can be closed over or passed to jit."""

    order: jnp.ndarray    # [H] int32: state id at each position
    answers: jnp.ndarray  # [H] int32: correct action at each position (last one unused)
    codes: jnp.ndarray    # [H, bits] float32: binary code of the state at each position

    @property
    def horizon(self) -> int:
        return int(self.order.shape[0])

    @property
    def bits(self) -> int:
        return int(self.codes.shape[1])


def n_bits(horizon: int) -> int:
    return max(1, math.ceil(math.log2(horizon)))


def make_lock(horizon: int, seed: int = 0) -> Lock:
    """The lock with ``horizon`` states whose layout is fixed by ``seed``."""
    if horizon < 2:
        raise ValueError(f"parameter 'horizon' must be at least 2, got {horizon}")
    rng = np.random.default_rng(seed)
    order = rng.permutation(horizon).astype(np.int32)
    answers = rng.integers(0, 2, size=horizon).astype(np.int32)
    bits = n_bits(horizon)
    codes = ((order[:, None] >> np.arange(bits - 1, -1, -1)[None, :]) & 1).astype(np.float32)
    return Lock(jnp.asarray(order), jnp.asarray(answers), jnp.asarray(codes))


def step(lock: Lock, pos: jnp.ndarray, action: jnp.ndarray):
    """One environment step from ``pos``: ``(next_pos, reward, done)``.

    The goal position is absorbing with reward 0 (the episode has already ended there).
    """
    goal = lock.horizon - 1
    at_goal = pos == goal
    correct = action == lock.answers[pos]
    nxt = jnp.where(at_goal, pos, jnp.where(correct, pos + 1, 0))
    reward = jnp.where(at_goal, 0.0, -1.0)
    return nxt, reward, nxt == goal


def q_star(lock: Lock) -> jnp.ndarray:
    """Exact ``Q*[k, a]`` for every position ``k`` and action ``a`` (``[H, 2]``).

    ``-(H - 1 - k)`` for the answer, ``-H`` for the wrong action; 0 at the goal.
    """
    H = lock.horizon
    k = jnp.arange(H)
    correct = -(H - 1 - k).astype(jnp.float32)
    a = jnp.arange(2)[None, :]
    q = jnp.where(a == lock.answers[:, None], correct[:, None], -float(H))
    return q.at[H - 1].set(0.0)


def value_iteration(lock: Lock, iters: int | None = None) -> np.ndarray:
    """Tabular value iteration on the lock (a check on :func:`q_star`), ``gamma = 1``."""
    H = lock.horizon
    answers = np.asarray(lock.answers)
    q = np.zeros((H, 2))
    for _ in range(iters or 2 * H + 2):
        v = q.max(axis=1)
        v[H - 1] = 0.0
        new = np.empty_like(q)
        for k in range(H - 1):
            for a in range(2):
                nxt = k + 1 if a == answers[k] else 0
                new[k, a] = -1.0 + (0.0 if nxt == H - 1 else v[nxt])
        new[H - 1] = 0.0
        q = new
    return q


def greedy_success(lock: Lock, q_values: jnp.ndarray) -> jnp.ndarray:
    """Does the greedy policy of ``q_values`` ([H, 2], per position) reach the goal from 0?

    The policy and the dynamics are deterministic, so a wrong action sends it back to 0 and it
    loops forever: it succeeds exactly when its action is the answer at every position before
    the goal (the same as a rollout of ``H - 1`` steps).
    """
    greedy = jnp.argmax(q_values[:-1], axis=-1)
    return jnp.all(greedy == lock.answers[:-1]).astype(jnp.float32)


def rollout_success(lock: Lock, q_values: jnp.ndarray, max_steps: int | None = None) -> bool:
    """A literal greedy rollout from position 0 (slow; for tests of :func:`greedy_success`)."""
    pos, q = 0, np.asarray(q_values)
    for _ in range(max_steps or lock.horizon - 1):
        pos, _, done = step(lock, jnp.asarray(pos), jnp.asarray(int(np.argmax(q[pos]))))
        pos = int(pos)
        if bool(done):
            return True
    return False


class Segments(NamedTuple):
    """A batch of training windows: ``obs``, ``action`` at the first state, the ``ret`` summed over
    ``length`` steps, the ``next_obs`` reached, and ``mask = 0`` when the goal ended the window."""

    pos: jnp.ndarray
    obs: jnp.ndarray
    action: jnp.ndarray
    ret: jnp.ndarray
    length: jnp.ndarray
    next_pos: jnp.ndarray
    next_obs: jnp.ndarray
    mask: jnp.ndarray


def _window(lock, start, correct, n_data, n_step, key):
    """Positions of a window of up to ``n_step`` actions inside a dataset segment.

    A segment is ``L`` actions from ``start`` (``L = min(n_data, H - 1 - start)`` for a correct
    segment, ``n_data`` for a wrong one, 0 from the goal). The window starts at an offset drawn
    uniformly from the offsets where a full ``n_step`` window fits (0 when the segment is
    shorter, i.e. cut by the goal) and runs ``min(n_step, L - offset)`` steps.
    """
    goal = lock.horizon - 1
    seg_len = jnp.where(start == goal, 0, jnp.where(correct, jnp.minimum(n_data, goal - start), n_data))
    hi = jnp.maximum(seg_len - n_step, 0)
    offset = jax.random.randint(key, start.shape, 0, hi + 1)
    length = jnp.minimum(n_step, seg_len - offset)
    # Along a correct segment the position advances by one per step; along a wrong one the
    # first wrong action sends the agent to 0, where every further wrong action keeps it.
    pos = jnp.where(correct, start + offset, jnp.where(offset > 0, 0, start))
    next_pos = jnp.where(correct, pos + length, jnp.where(length > 0, 0, pos))
    return pos, length, next_pos


def sample(lock: Lock, key: jax.Array, batch: int, dataset: str, n_step: int, n_data: int = 1) -> Segments:
    """Sample ``batch`` training windows for an ``n_step`` learner from a dataset.

    ``dataset='1step'`` draws ``(s, a)`` uniformly over all ``2H`` pairs (only ``n_step=1``
    is meaningful there); ``dataset='nstep'`` draws segments of ``n_data`` actions as described
    in the module docstring. The goal state is included: from it the window is empty, the
    return 0 and the mask 0, so ``Q(goal, .)`` is trained towards 0.
    """
    goal = lock.horizon - 1
    k_pos, k_act, k_off = jax.random.split(key, 3)
    if dataset == "1step":
        if n_step != 1:
            raise ValueError("the 1-step dataset has no n-step segments: use dataset='nstep'")
        pos = jax.random.randint(k_pos, (batch,), 0, lock.horizon)
        action = jax.random.randint(k_act, (batch,), 0, 2)
        next_pos, reward, done = step(lock, pos, action)
        length = jnp.where(pos == goal, 0, 1)
        ret, mask = reward, jnp.where(pos == goal, 0.0, 1.0 - done)
    elif dataset == "nstep":
        if n_step > n_data:
            raise ValueError(f"n_step={n_step} is longer than the dataset's segments (n_data={n_data})")
        start = jax.random.randint(k_pos, (batch,), 0, lock.horizon)
        correct = jax.random.bernoulli(k_act, 0.5, (batch,))
        pos, length, next_pos = _window(lock, start, correct, n_data, n_step, k_off)
        action = jnp.where(correct, lock.answers[pos], 1 - lock.answers[pos])
        ret = -length.astype(jnp.float32)
        mask = jnp.where(next_pos == goal, 0.0, 1.0)
    else:
        raise ValueError(f"parameter 'dataset' must be '1step' or 'nstep', got {dataset!r}")
    return Segments(pos, lock.codes[pos], action, ret, length, next_pos, lock.codes[next_pos], mask)
