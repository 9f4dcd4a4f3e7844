"""SHARSA, paper section 5.2 and appendix D (algorithm "SHARSA").

Hierarchical flow BC (:mod:`hr.agents.hfbc`: ``L^h``, ``L^l``) plus high-level n-step SARSA:

    L^V(theta_V) = E[ D( V^h(s_h, g), Q_bar^h(s_h, w, g) ) ],                   (eq. sharsa_v_high)
    L^Q(theta_Q) = E[ D( Q^h(s_h, w, g), sum_{i<n} gamma^i r(s_{h+i}, g)
                                          + gamma^n V^h(s_{h+n}, g) ) ],          (eq. sharsa_q_high)

with ``w = phi_g(s_{h+n})`` the subgoal taken (``high_value_subgoals``), ``D`` the BCE loss on
logits (or regression), ``Q_bar^h`` the Polyak-averaged target critic aggregated by ``q_agg``,
and ``V^h(s_{h+n}, g)`` the *online* value without gradient (semantics.md section 4). The
segment is truncated at the goal and at the trajectory end (section 3: ``high_value_rewards``,
``high_value_masks``, ``high_value_steps``).

Acting (eq. sharsa): ``N = 32`` subgoals from the high-level BC flow, the one with the highest
aggregated ``Q^h(s, w_i, g)`` is kept (rejection sampling), then the low-level BC flow acts.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Ratios, prefix
from hr.agents.hfbc import HFBC, HFBCConfig
from hr.config import require
from hr.networks import GCValue


@dataclasses.dataclass(frozen=True)
class SHARSAConfig(HFBCConfig):
    actor_goals: Ratios = (0.0, 0.5, 0.0, 0.5)
    value_loss: Literal["bce", "squared"] = "bce"
    q_agg: Literal["min", "mean"] = "min"
    num_samples: int = 32

    def validate(self) -> None:
        super().validate()
        require(self.num_samples >= 1, "num_samples", "must be >= 1")


class SHARSA(HFBC):
    """SHARSA. Networks: ``high_actor``, ``low_actor`` (flows), ``high_value`` V^h(s, g),
    ``high_critic`` [Q^h_1, Q^h_2](s, w, g) (+ target)."""

    TARGETS = ("high_critic",)

    @classmethod
    def _value_nets(cls, example_batch, config):
        obs, goal = example_batch["observations"], example_batch["high_actor_goals"]
        nets = {
            "high_value": GCValue(config.value_hidden, 1, config.network, config.transformer_dims),
            "high_critic": GCValue(config.value_hidden, 2, config.network,
                                   config.transformer_dims),
        }
        return nets, {"high_value": (obs, goal), "high_critic": (obs, goal, goal)}

    @classmethod
    def create(cls, key, example_batch, config: SHARSAConfig) -> SHARSA:
        nets, args, dims = cls._flow_nets(example_batch, config)
        value_nets, value_args = cls._value_nets(example_batch, config)
        return cls._build(key, config, {**nets, **value_nets}, {**args, **value_args}, dims)

    def value_of(self, pred):
        return losses.to_value(pred, self.config.value_loss)

    def high_value_loss(self, params, batch):
        """``D(V^h(s_h, g), Q_bar^h(s_h, w, g))``: towards the *target* critic."""
        s, g, w = batch["observations"], batch["high_value_goals"], batch["high_value_subgoals"]
        q = losses.aggregate(self.value_of(self.target("high_critic", s, g, w)), self.config.q_agg)
        v = self.net("high_value", s, g, params=params)
        loss = losses.value_loss(v, q, self.config.value_loss)
        return loss, {"loss": loss, "v_mean": self.value_of(v).mean()}

    def high_critic_loss(self, params, batch):
        """``D(Q^h(s_h, w, g), R + gamma^steps mask V^h(s_{h+n}, g))``: *online* V, no grad."""
        g = batch["high_value_goals"]
        next_v = self.value_of(self.net("high_value", batch["high_value_next_observations"], g))
        y = losses.n_step_target(batch["high_value_rewards"], batch["high_value_masks"],
                                 batch["high_value_steps"], next_v, self.config.discount)
        q = self.net("high_critic", batch["observations"], g, batch["high_value_subgoals"],
                     params=params)
        loss = losses.value_loss(q, y, self.config.value_loss)
        return loss, {"loss": loss, "q_mean": self.value_of(q).mean(), "target_mean": y.mean()}

    def total_loss(self, params, batch, key):
        bc, bc_info = self.flow_bc_loss(params, batch, key)
        v, v_info = self.high_value_loss(params, batch)
        q, q_info = self.high_critic_loss(params, batch)
        info = {**bc_info, **prefix("high_value", v_info), **prefix("high_critic", q_info)}
        return bc + v + q, info

    def best_subgoal(self, observations, goals, key):
        """``argmax_{w_1..w_N ~ pi^h_beta(s, g)} Q^h(s, w_i, g)`` (rejection sampling)."""
        candidates = self.sample_subgoals(observations, goals, key, self.config.num_samples)
        s = jnp.broadcast_to(observations, (*candidates.shape[:-1], observations.shape[-1]))
        g = jnp.broadcast_to(goals, (*candidates.shape[:-1], goals.shape[-1]))
        scores = losses.aggregate(self.value_of(self.net("high_critic", s, g, candidates)),
                                  self.config.q_agg)
        return losses.rejection_sample(candidates, scores)

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        high_key, low_key = jax.random.split(key)
        subgoals = self.best_subgoal(observations, goals, high_key)
        return jnp.clip(self.sample_low_actions(observations, subgoals, low_key), -1.0, 1.0)
