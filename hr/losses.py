"""Losses, targets and samplers shared by every agent (paper appendix D, docs/goals-and-targets.md and docs/agents.md).

Each function is small and pure, takes arrays (or a velocity function) and returns arrays, and
names in its docstring the equation it implements. Agents compose these; none of them is
re-implemented in an agent file.

Conventions: ``pred``/``logits`` are network outputs; for BCE value losses the networks model
logits and targets are probabilities in ``[0, 1]`` (docs/agents.md). Ensembles put
their members on axis 0.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp

LOG_2 = 0.6931471805599453

# --------------------------------------------------------------------------------------------
# Value losses
# --------------------------------------------------------------------------------------------


def bce_with_logits(logits: jnp.ndarray, targets: jnp.ndarray) -> jnp.ndarray:
    """Elementwise ``BCE(sigma(x), y) = -y log sigma(x) - (1 - y) log(1 - sigma(x))``.

    Paper eq. (bce) with ``x`` the logit of ``Q``; computed with ``log_sigmoid`` for stability
    (``log(1 - sigma(x)) = log_sigmoid(-x)``). ``targets`` may be soft (any value in [0, 1]).
    """
    return -(targets * jax.nn.log_sigmoid(logits) + (1.0 - targets) * jax.nn.log_sigmoid(-logits))


def value_loss(pred: jnp.ndarray, target: jnp.ndarray, kind: str) -> jnp.ndarray:
    """``D(pred, target)`` of appendix D, averaged: ``kind='bce'`` (``pred`` is a logit) or
    ``'squared'`` (``Reg(x, y) = (x - y)^2``).

    ``pred`` may carry a leading ensemble axis; ``target`` broadcasts against it. The loss is
    summed over ensemble members and averaged over the batch, as in the reference code
    (``mean(D(Q_1, y)) + mean(D(Q_2, y))``).
    """
    if kind == "bce":
        per = bce_with_logits(pred, target)
    elif kind == "squared":
        per = jnp.square(pred - target)
    else:
        raise ValueError(f"unknown value loss '{kind}' (known: bce, squared)")
    if pred.ndim > jnp.ndim(target):  # ensemble axis first
        return per.mean(axis=tuple(range(1, per.ndim))).sum()
    return per.mean()


def to_value(pred: jnp.ndarray, kind: str) -> jnp.ndarray:
    """Network output -> value: ``sigmoid(logit)`` for BCE critics, identity for regression."""
    return jax.nn.sigmoid(pred) if kind == "bce" else pred


def aggregate(qs: jnp.ndarray, how: str) -> jnp.ndarray:
    """Aggregate an ensemble ``[E, ...]``: ``min_i Q_i`` (cube, puzzle) or ``mean_i Q_i``
    (humanoidmaze) (paper table "Common hyperparameters", double Q aggregation)."""
    if how == "min":
        return qs.min(axis=0)
    if how == "mean":
        return qs.mean(axis=0)
    raise ValueError(f"unknown Q aggregation '{how}' (known: min, mean)")


def expectile_loss(diff: jnp.ndarray, expectile: float, adv: jnp.ndarray | None = None):
    """Elementwise expectile loss ``l^2_kappa(u) = |kappa - 1[u < 0]| u^2`` (appendix D, IQL).

    ``diff = u = target - prediction`` (``Q - V`` in IQL): with ``kappa > 0.5`` errors where the
    target is above the prediction weigh more, so ``V`` tracks an upper expectile of ``Q``.
    (The paper writes the argument as ``V - Q``; the reference code and the IQL paper use
    ``Q - V`` with weight ``kappa`` on positive ``u``, which is what the tuned ``kappa`` values
    mean.) ``adv``, when given, picks the weight instead of ``diff`` (HIQL's IVL uses the
    target network's advantage for the weight and the online error for the square).
    """
    sign_source = diff if adv is None else adv
    weight = jnp.where(sign_source >= 0, expectile, 1.0 - expectile)
    return weight * jnp.square(diff)


def expectile_value_loss(pred: jnp.ndarray, target: jnp.ndarray, kind: str,
                         expectile: float) -> jnp.ndarray:
    """IQL's value loss in either value parameterisation (SHARSA's ``value_learning='iql'``):

    - ``kind='squared'``: ``E[ l^2_kappa(Q - V) ] = E[ |kappa - 1[Q < V]| (Q - V)^2 ]``;
    - ``kind='bce'`` (``pred`` a logit, ``V = sigma(pred)``, ``Q`` a probability):
      ``E[ |kappa - 1[Q < V]| BCE(V, Q) ]``, the expectile-weighted BCE.

    Why the weighted BCE: ``d BCE(sigma(x), Q) / dx = sigma(x) - Q = V - Q``, so the weighted
    loss's stationary point, ``E[|kappa - 1[Q < V]| (V - Q)] = 0``, is that of the expectile
    regression on probabilities: ``V`` goes to the ``kappa``-expectile of ``Q`` over the data,
    as in IQL, while keeping BCE's emphasis on small values. ``kappa = 0.5`` is half of
    :func:`value_loss` (plain SARSA). The weight's side is ``Q >= V`` (weight ``kappa``), with
    ``V`` a constant there (as in :func:`expectile_loss`, ``diff = Q - V``). ``pred`` may carry
    a leading ensemble axis (summed over members, averaged over the batch, as
    :func:`value_loss`).
    """
    if kind == "bce":
        v = jax.lax.stop_gradient(jax.nn.sigmoid(pred))
        weight = jnp.where(target >= v, expectile, 1.0 - expectile)
        per = weight * bce_with_logits(pred, target)
    elif kind == "squared":
        per = expectile_loss(target - pred, expectile)
    else:
        raise ValueError(f"unknown value loss '{kind}' (known: bce, squared)")
    if pred.ndim > jnp.ndim(target):
        return per.mean(axis=tuple(range(1, per.ndim))).sum()
    return per.mean()


# --------------------------------------------------------------------------------------------
# Targets
# --------------------------------------------------------------------------------------------


def n_step_target(rewards, masks, steps, next_values, discount: float):
    """``y = r + gamma^steps * mask * V(s_{h+steps}, g)`` (docs/goals-and-targets.md).

    ``rewards`` is the segment's discounted return (``gamma^steps * success`` in the 0/1
    convention, ``-(1 - gamma^steps) / (1 - gamma)`` in the -1/0 one), ``masks = 1 - success``
    cuts the bootstrap at the goal, ``steps`` is the per-row segment length (``n`` or fewer at
    the goal or the trajectory end). With ``steps = 1`` this is the one-step target
    ``r + gamma * mask * V(s', g)``.
    """
    return rewards + jnp.power(discount, steps) * masks * next_values


def clip_target(target, discount: float, gc_negative: bool):
    """Clip a value target to the range of true values: ``[0, 1]`` for 0/1 rewards,
    ``[-1 / (1 - gamma), 0]`` for -1/0 rewards (reference code, SAC+BC / FQL critics)."""
    if gc_negative:
        return jnp.clip(target, -1.0 / (1.0 - discount), 0.0)
    return jnp.clip(target, 0.0, 1.0)


def polyak(params, target_params, tau: float):
    """Target update ``theta_bar <- tau * theta + (1 - tau) * theta_bar`` (``tau = 0.005``)."""
    return jax.tree_util.tree_map(lambda p, t: tau * p + (1.0 - tau) * t, params, target_params)


# --------------------------------------------------------------------------------------------
# Flow matching
# --------------------------------------------------------------------------------------------


def flow_matching_loss(velocity_fn: Callable, key, x1: jnp.ndarray) -> jnp.ndarray:
    """Flow-matching loss of flow BC (appendix D, eq. flow BC):

    ``E_{z ~ N(0, I), t ~ U[0, 1]} || v(t, x^t) - (x_1 - z) ||^2`` with
    ``x^t = (1 - t) z + t x_1``; ``velocity_fn(x_t, t)`` gets ``t`` of shape ``[B, 1]``.
    Averaged over batch and dimensions (the reference code's ``mean``).
    """
    z_key, t_key = jax.random.split(key)
    z = jax.random.normal(z_key, x1.shape, x1.dtype)
    t = jax.random.uniform(t_key, (*x1.shape[:-1], 1), x1.dtype)
    x_t = (1.0 - t) * z + t * x1
    return jnp.mean(jnp.square(velocity_fn(x_t, t) - (x1 - z)))


def euler_sample(velocity_fn: Callable, noise: jnp.ndarray, steps: int = 10) -> jnp.ndarray:
    """Integrate ``dx/dt = v(t, x)`` from ``x_0 = noise`` at ``t = 0`` to ``t = 1`` with
    ``steps`` Euler steps: ``x_{k+1} = x_k + v(k / steps, x_k) / steps`` (docs/agents.md: 10
    steps). Not clipped; callers clip actions to ``[-1, 1]``.
    """
    def step(x, k):
        t = jnp.full((*x.shape[:-1], 1), k / steps, x.dtype)
        return x + velocity_fn(x, t) / steps, None

    # A scan, not a Python loop: one copy of the network in the compiled program.
    return jax.lax.scan(step, noise, jnp.arange(steps, dtype=noise.dtype))[0]


# --------------------------------------------------------------------------------------------
# Rejection sampling
# --------------------------------------------------------------------------------------------


def rejection_sample(candidates: jnp.ndarray, scores: jnp.ndarray) -> jnp.ndarray:
    """``argmax_{w_1..w_N} Q(s, w_i, g)`` (paper eq. sharsa): pick, per batch element, the
    candidate with the highest score.

    ``candidates``: ``[N, B..., d]``; ``scores``: ``[N, B...]`` (the aggregated critic of each
    candidate). Returns ``[B..., d]``.
    """
    best = jnp.argmax(scores, axis=0)  # [B...]
    return jnp.take_along_axis(candidates, best[None, ..., None], axis=0)[0]


# --------------------------------------------------------------------------------------------
# Gaussian policies
# --------------------------------------------------------------------------------------------


def gaussian_log_prob(x, mean, log_std):
    """``log N(x; mu, diag(sigma^2))`` summed over the last axis."""
    z = (x - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * jnp.square(z) - log_std - 0.5 * jnp.log(2.0 * jnp.pi), axis=-1)


def tanh_log_det_jacobian(u):
    """``sum_i log(1 - tanh(u_i)^2) = sum_i 2 (log 2 - u_i - softplus(-2 u_i))`` (stable)."""
    return jnp.sum(2.0 * (LOG_2 - u - jax.nn.softplus(-2.0 * u)), axis=-1)


def tanh_gaussian_sample(key, mean, log_std, temperature: float = 1.0):
    """Reparameterised sample of ``a = tanh(u)``, ``u ~ N(mu, (temperature sigma)^2)`` and its
    log-density ``log pi(a) = log N(u) - sum log(1 - tanh(u)^2)`` (SAC's squashed Gaussian).

    ``temperature = 0`` gives the mode ``tanh(mu)`` (the log-density is then meaningless).
    """
    std = jnp.exp(log_std) * temperature
    u = mean + std * jax.random.normal(key, mean.shape, mean.dtype)
    log_prob = gaussian_log_prob(u, mean, log_std + jnp.log(jnp.maximum(temperature, 1e-12)))
    return jnp.tanh(u), log_prob - tanh_log_det_jacobian(u)


def gaussian_sample(key, mean, log_std, temperature: float = 1.0):
    """``a = mu + temperature * sigma * eps``; ``temperature = 0`` gives the mean."""
    return mean + temperature * jnp.exp(log_std) * jax.random.normal(key, mean.shape, mean.dtype)


# --------------------------------------------------------------------------------------------
# Policy-extraction losses
# --------------------------------------------------------------------------------------------


def awr_weights(advantages, alpha: float, max_weight: float = 100.0):
    """AWR weights ``min(exp(alpha * A), 100)`` (docs/agents.md)."""
    return jnp.minimum(jnp.exp(alpha * advantages), max_weight)


def normalized_q_loss(q):
    """``-mean(Q) / stopgrad(mean |Q|)``: the scale-free Q term of DDPG+BC and FQL."""
    return -q.mean() / jax.lax.stop_gradient(jnp.abs(q).mean() + 1e-6)


def ddpg_bc_actor_loss(q, log_prob_data, alpha: float):
    """DDPG+BC actor loss (appendix D, IQL/CRL; docs/agents.md), to minimise:

    ``-Q(s, mu(s, g), g) / stopgrad(mean |Q|) - alpha * log pi(a | s, g)``, averaged.
    ``q``: critic at the (clipped) mean action; ``log_prob_data``: ``log pi(a_data | s, g)``.
    """
    return normalized_q_loss(q) - alpha * log_prob_data.mean()


def sac_bc_actor_loss(q, log_prob_pi, actions_pi, actions_data, lam, alpha: float):
    """SAC+BC actor loss (appendix D eq. sacbc_actor; docs/agents.md), to minimise:

    ``lambda * log pi(a_pi) - Q(s, a_pi) + alpha * stopgrad(mean |Q|) * ||a_pi - a||^2``,
    averaged over the batch; ``q`` is the mean of the critics (logits for BCE critics), the BC
    term is scaled by ``mean |Q|`` to make ``alpha`` scale-free, ``lam`` is the (non-trained
    here) entropy coefficient.
    """
    mse = jnp.sum(jnp.square(actions_pi - actions_data), axis=-1)
    scale = jax.lax.stop_gradient(jnp.abs(q).mean())
    return (lam * log_prob_pi - q).mean() + alpha * scale * mse.mean()


def entropy_coef_loss(lam, log_prob_pi, target_entropy: float):
    """Dual loss for SAC's entropy coefficient: ``lambda * (H - H_target)``, with
    ``H = -mean(stopgrad(log pi(a_pi)))``: lowers ``lambda`` when the entropy is above target.
    The target is ``-0.5 * dim(A)`` (docs/agents.md)."""
    entropy = -jax.lax.stop_gradient(log_prob_pi).mean()
    return lam * (entropy - target_entropy)


def fql_actor_loss(flow_loss, onestep_actions, flow_actions, q, alpha: float):
    """FQL actor loss (appendix D, FQL; docs/agents.md), to minimise:

    ``L_flow + alpha * ||mu_w(s, z) - mu_flow(s, z)||^2 - Q(s, clip(mu_w(s, z))) / stopgrad(mean |Q|)``

    ``flow_actions`` are the BC flow's Euler samples from the same noise ``z`` (no gradient);
    the distillation term is averaged over batch and action dimensions, as in the reference
    code, so that the paper's tuned ``alpha = 3`` means the same thing.
    """
    distill = jnp.mean(jnp.square(onestep_actions - jax.lax.stop_gradient(flow_actions)))
    return flow_loss + alpha * distill + normalized_q_loss(q)


def contrastive_loss(logits: jnp.ndarray) -> jnp.ndarray:
    """CRL's binary NCE (appendix D, CRL), to minimise:

    ``-[log sigma(f(s_i, a_i, g_i)) + sum_{j != i} log(1 - sigma(f(s_i, a_i, g_j)))]``, as the
    mean BCE of the ``[B, B]`` logit matrix ``f(s_i, a_i, g_j)`` against the identity (the
    other goals in the batch are the negatives). A leading ensemble axis is averaged too.
    """
    b = logits.shape[-1]
    return bce_with_logits(logits, jnp.eye(b, dtype=logits.dtype)).mean()
