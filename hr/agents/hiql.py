"""Hierarchical implicit Q-learning (HIQL), paper appendix D.

One goal-conditioned value ``V(s, g) = V~(s, psi(s, g))`` (two heads, a shared subgoal
representation ``psi`` of dimension 128) trained by implicit V-learning (IVL) on -1/0 rewards,

    L^V = E[ l^2_kappa( r(s, g) + gamma V_bar(s', g) - V(s, g) ) ],

(each head against its own target head; the expectile's side is chosen by the target
network's advantage, as in the reference code), and two Gaussian policies extracted by AWR,

    J^h = E[ exp(alpha (V(s_{h+n}, g) - V(s_h, g))) log pi^h( psi(s_h, s_{h+n}) | s_h, g ) ],
    J^l = E[ exp(alpha (V(s_{h+1}, w) - V(s_h, w))) log pi^l( a_h | s_h, psi(s_h, w) ) ],

``w = phi_g(s_{h+n})`` (``low_actor_goals``), weights capped at 100, ``V`` the mean of the
heads, ``psi`` without gradient from the actors. Acting: ``z ~ pi^h(s, g)`` length-normalised,
then ``a ~ pi^l(s, z)``. The value uses the one-step keys (``value_goals``, ``rewards``,
``masks``, ``next_observations``); the high actor needs ``high_actor_next_observations``
(``s_{h+n}`` itself, for ``V(s_{h+n}, g)``) besides ``high_actor_targets``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, HierarchicalConfig, prefix
from hr.config import require
from hr.networks import GaussianActor, RepValue, length_normalize


@dataclasses.dataclass(frozen=True)
class HIQLConfig(HierarchicalConfig):
    expectile: float = 0.7  # 0.7 puzzle, 0.5 cube / humanoidmaze
    low_alpha: float = 3.0
    high_alpha: float = 3.0
    rep_dim: int = 128
    const_std: bool = True
    gc_negative: bool = True

    def validate(self) -> None:
        super().validate()
        require(0 < self.expectile < 1, "expectile", "must be in (0, 1)")
        require(self.rep_dim >= 1, "rep_dim", "must be >= 1")
        require(self.low_alpha >= 0, "low_alpha", f"must be >= 0, got {self.low_alpha}")
        require(self.high_alpha >= 0, "high_alpha", f"must be >= 0, got {self.high_alpha}")


class HIQL(Agent):
    """HIQL. Networks: ``value`` (psi + two heads, + target), ``high_actor``, ``low_actor``."""

    Config = HIQLConfig

    TARGETS = ("value",)
    HIERARCHICAL = True

    @classmethod
    def create(cls, key, example_batch, config: HIQLConfig) -> HIQL:
        obs, act = example_batch["observations"], example_batch["actions"]
        goal = example_batch["high_actor_goals"]
        rep = jnp.zeros((*obs.shape[:-1], config.rep_dim), obs.dtype)
        nets = {
            "value": RepValue(config.value_hidden, config.rep_dim, 2),
            "high_actor": GaussianActor(config.actor_hidden, config.rep_dim,
                                        const_std=config.const_std),
            "low_actor": GaussianActor(config.actor_hidden, act.shape[-1],
                                       const_std=config.const_std),
        }
        args = {"value": (obs, goal), "high_actor": (obs, goal), "low_actor": (obs, rep)}
        return cls._build(key, config, nets, args, {"action_dim": act.shape[-1]})

    def v(self, observations, goals):
        """``V(s, g)``: the mean of the two heads (current parameters, no gradient)."""
        return self.net("value", observations, goals).mean(axis=0)

    def rep(self, observations, goals):
        return self.net("value", observations, goals, method=RepValue.represent)

    def value_loss(self, params, batch):
        s, g, next_s = batch["observations"], batch["value_goals"], batch["next_observations"]
        r, m, gamma = batch["rewards"], batch["masks"], self.config.discount
        next_v_target = self.target("value", next_s, g)  # [2, B]
        q = losses.n_step_target(r, m, 1, next_v_target.min(axis=0), gamma)
        adv = q - self.target("value", s, g).mean(axis=0)
        q_heads = losses.n_step_target(r, m, 1, next_v_target, gamma)  # per head
        v = self.net("value", s, g, params=params)
        loss = losses.expectile_loss(q_heads - v, self.config.expectile, adv).mean(axis=1).sum()
        return loss, {"loss": loss, "v_mean": v.mean()}

    def low_actor_loss(self, params, batch):
        s, w, a = batch["observations"], batch["low_actor_goals"], batch["actions"]
        adv = self.v(batch["next_observations"], w) - self.v(s, w)
        mean, log_std = self.net("low_actor", s, self.rep(s, w), params=params)
        log_prob = losses.gaussian_log_prob(a, mean, log_std)
        loss = -(losses.awr_weights(adv, self.config.low_alpha) * log_prob).mean()
        return loss, {"loss": loss, "adv": adv.mean(), "mse": jnp.mean(jnp.square(mean - a))}

    def high_actor_loss(self, params, batch):
        s, g = batch["observations"], batch["high_actor_goals"]
        adv = self.v(batch["high_actor_next_observations"], g) - self.v(s, g)
        target = self.rep(s, batch["high_actor_targets"])
        mean, log_std = self.net("high_actor", s, g, params=params)
        log_prob = losses.gaussian_log_prob(target, mean, log_std)
        loss = -(losses.awr_weights(adv, self.config.high_alpha) * log_prob).mean()
        return loss, {"loss": loss, "adv": adv.mean(),
                      "mse": jnp.mean(jnp.square(mean - target))}

    def total_loss(self, params, batch, key):
        v, v_info = self.value_loss(params, batch)
        lo, lo_info = self.low_actor_loss(params, batch)
        hi, hi_info = self.high_actor_loss(params, batch)
        info = {**prefix("value", v_info), **prefix("low_actor", lo_info),
                **prefix("high_actor", hi_info)}
        return v + lo + hi, info

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        high_key, low_key = jax.random.split(key)
        mean, log_std = self.net("high_actor", observations, goals)
        z = length_normalize(losses.gaussian_sample(high_key, mean, log_std, temperature))
        mean, log_std = self.net("low_actor", observations, z)
        return jnp.clip(losses.gaussian_sample(low_key, mean, log_std, temperature), -1.0, 1.0)
