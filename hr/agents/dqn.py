"""1-step and n-step DQN for the combination lock (appendix E.1, equations 1dqn / ndqn).

    L(theta) = E[(Q_theta(s_h, a_h) - sum_{i<n} r_{h+i} - mask * Q_target(s_{h+n}, a'))^2],
    a' = argmax_a Q_theta(s_{h+n}, a)                      (double Q-learning)

with ``gamma = 1``, the sum truncated at the goal (``mask = 0`` there), and ``Q_target`` a
Polyak average of ``Q_theta`` with rate ``tau``. ``n = 1`` gives 1-step DQN. The learning
rate and ``tau`` live in the state as arrays, so runs that differ only in them are batched
with ``jax.vmap``. The learning rate is constant (the paper's), or with ``lr_decay_steps = T > 0``
follows a cosine from ``lr`` at step 0 to ``lr_final * lr`` at step ``T`` and stays there:
``lr_t = lr * (f + (1 - f) * (1 + cos(pi * min(t, T) / T)) / 2)``, ``f = lr_final``.
"""

from __future__ import annotations

from dataclasses import dataclass

import flax
import flax.linen as nn
import jax
import jax.numpy as jnp
import optax

from hr.config import require
from hr.losses import n_step_target, polyak
from hr.networks import MLP


@dataclass(frozen=True)
class DQNConfig:
    n_step: int = 64
    width: int = 512
    depth: int = 3
    batch_size: int = 512
    lr: float = 3e-4
    tau: float = 0.005
    double_q: bool = True
    lr_decay_steps: int = 0  # 0: constant lr (the paper's); T > 0: cosine decay until step T ...
    lr_final: float = 0.0  # ... to this fraction of lr, held after T

    def validate(self):
        require(self.n_step >= 1, "n_step", f"must be at least 1, got {self.n_step}")
        require(self.width >= 1, "width", f"must be positive, got {self.width}")
        require(self.depth >= 1, "depth", f"must be positive, got {self.depth}")
        require(self.batch_size >= 1, "batch_size", f"must be positive, got {self.batch_size}")
        require(self.lr > 0, "lr", f"must be positive, got {self.lr}")
        require(0 < self.tau <= 1, "tau", f"must be in (0, 1], got {self.tau}")
        require(self.lr_decay_steps >= 0, "lr_decay_steps",
                f"must be >= 0 (0: constant lr), got {self.lr_decay_steps}")
        require(0 <= self.lr_final <= 1, "lr_final", f"must be in [0, 1], got {self.lr_final}")


def cosine_lr(lr, step, decay_steps: int, final: float = 0.0):
    """``lr * (f + (1 - f) * (1 + cos(pi * min(step, T) / T)) / 2)`` for ``T = decay_steps > 0``
    and ``f = final`` (optax's cosine decay), else ``lr``."""
    if decay_steps <= 0:
        return lr
    return lr * optax.cosine_decay_schedule(1.0, decay_steps, alpha=final)(step)


def q_network(cfg: DQNConfig) -> nn.Module:
    return MLP(hidden=(cfg.width,) * cfg.depth, out=2)


def dqn_target(ret, mask, q_next_online, q_next_target, double_q: bool = True):
    """``y = ret + mask * Q_target(s', a')``, ``a' = argmax Q_online(s')`` (double) or of
    ``Q_target`` (plain DQN); ``ret`` is the summed reward of the window (``gamma = 1``, so
    the shared n-step target's ``gamma^steps`` is 1)."""
    chooser = q_next_online if double_q else q_next_target
    a_next = jnp.argmax(chooser, axis=-1)
    bootstrap = jnp.take_along_axis(q_next_target, a_next[..., None], axis=-1)[..., 0]
    return n_step_target(ret, mask, 1, bootstrap, discount=1.0)


class DQNState(flax.struct.PyTreeNode):
    params: dict
    target_params: dict
    opt_state: optax.OptState
    lr: jnp.ndarray  # the base learning rate (the optimizer's is this, decayed if configured)
    tau: jnp.ndarray
    step: jnp.ndarray
    cfg: DQNConfig = flax.struct.field(pytree_node=False)

    @classmethod
    def create(cls, key, obs_dim: int, cfg: DQNConfig, lr=None, tau=None):
        params = q_network(cfg).init(key, jnp.zeros((1, obs_dim)))
        lr = jnp.asarray(cfg.lr if lr is None else lr, jnp.float32)
        opt = optax.inject_hyperparams(optax.adam)(learning_rate=lr)
        return cls(
            params=params, target_params=params, opt_state=opt.init(params), lr=lr,
            tau=jnp.asarray(cfg.tau if tau is None else tau, jnp.float32),
            step=jnp.zeros((), jnp.int32), cfg=cfg,
        )

    def state(self) -> dict:
        """The leaves as a plain dict (what a checkpoint stores, as :meth:`hr.agents.base.Agent.state`)."""
        return {"params": self.params, "target_params": self.target_params, "opt_state": self.opt_state,
                "lr": self.lr, "tau": self.tau, "step": self.step}

    def with_state(self, state: dict) -> DQNState:
        """This state with its leaves replaced by ``state`` (from :meth:`state`)."""
        return self.replace(**state)

    def q_values(self, obs, params=None):
        return q_network(self.cfg).apply(self.params if params is None else params, obs)

    def loss(self, params, batch):
        """Squared TD error on a batch of windows (fields of ``combination_lock.Segments``)."""
        q = self.q_values(batch.obs, params)
        q_sa = jnp.take_along_axis(q, batch.action[:, None], axis=-1)[:, 0]
        y = dqn_target(
            batch.ret, batch.mask, self.q_values(batch.next_obs), self.q_values(batch.next_obs, self.target_params),
            self.cfg.double_q,
        )
        return jnp.mean((q_sa - jax.lax.stop_gradient(y)) ** 2)

    def update(self, batch):
        loss, grads = jax.value_and_grad(self.loss)(self.params, batch)
        opt = optax.inject_hyperparams(optax.adam)(learning_rate=self.cfg.lr)
        # The optimizer reads its learning rate from the state: this step's (decayed) value.
        lr_t = cosine_lr(self.lr, self.step, self.cfg.lr_decay_steps, self.cfg.lr_final)
        opt_state = self.opt_state._replace(
            hyperparams={**self.opt_state.hyperparams, "learning_rate": jnp.asarray(lr_t, jnp.float32)})
        updates, opt_state = opt.update(grads, opt_state, self.params)
        params = optax.apply_updates(self.params, updates)
        return self.replace(
            params=params, opt_state=opt_state,
            target_params=polyak(params, self.target_params, self.tau), step=self.step + 1,
        ), loss
