"""Double SHARSA, paper appendix D (algorithm "Double SHARSA").

SHARSA (:mod:`hr.agents.sharsa`) plus low-level one-step SARSA towards the subgoal,

    L^v(theta_v) = E[ D( V^l(s_h, w), Q_bar^l(s_h, a_h, w) ) ],
    L^q(theta_q) = E[ D( Q^l(s_h, a_h, w), r(s_h, w) + gamma_tilde V^l(s_{h+1}, w) ) ],
    gamma_tilde = 1 - 1/n,

with low-level goals ``w`` drawn with the value ratios but geometric offsets at
``gamma_tilde`` and the one-step reward / mask of section 2 (``low_value_goals``,
``low_value_rewards``, ``low_value_masks``; docs/goals-and-targets.md). Acting: rejection
sampling at both levels, ``N`` subgoals scored by ``Q^h`` then ``N`` actions scored by ``Q^l``.

SHARSA's ablation options carry over: ``value_learning='iql'`` fits both ``V^h`` and ``V^l``
with the expectile-weighted loss (:meth:`SHARSA.fit_value`), and ``high_extraction`` replaces
the high level's rejection sampling (the low level keeps its own).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import prefix
from hr.agents.sharsa import SHARSA, SHARSAConfig
from hr.networks import GCValue


@dataclasses.dataclass(frozen=True)
class DSHARSAConfig(SHARSAConfig):
    @property
    def low_discount(self) -> float:
        """``gamma_tilde = 1 - 1/n``."""
        return 1.0 - 1.0 / self.subgoal_steps


class DSHARSA(SHARSA):
    """Double SHARSA. Networks: SHARSA's, plus ``low_value`` V^l(s, w) and ``low_critic``
    [Q^l_1, Q^l_2](s, a, w) (+ target)."""

    Config = DSHARSAConfig

    TARGETS = ("high_critic", "low_critic")

    @classmethod
    def create(cls, key, example_batch, config: DSHARSAConfig) -> DSHARSA:
        nets, args, dims = cls._flow_nets(example_batch, config)
        value_nets, value_args = cls._value_nets(example_batch, config)
        obs, act = example_batch["observations"], example_batch["actions"]
        goal = example_batch["high_actor_goals"]
        low_nets = {
            "low_value": GCValue(config.value_hidden, 1, config.network, config.transformer_dims),
            "low_critic": GCValue(config.value_hidden, 2, config.network,
                                  config.transformer_dims),
        }
        low_args = {"low_value": (obs, goal), "low_critic": (obs, goal, act)}
        ext_nets, ext_args = cls._extraction_nets(example_batch, config)
        return cls._build(key, config, {**nets, **value_nets, **low_nets, **ext_nets},
                          {**args, **value_args, **low_args, **ext_args}, dims)

    def low_value_loss(self, params, batch):
        """``D(V^l(s_h, w), Q_bar^l(s_h, a_h, w))``: towards the target low critic."""
        s, w, a = batch["observations"], batch["low_value_goals"], batch["actions"]
        q = losses.aggregate(self.value_of(self.target("low_critic", s, w, a)), self.config.q_agg)
        v = self.net("low_value", s, w, params=params)
        loss = self.fit_value(v, q)
        return loss, {"loss": loss, "v_mean": self.value_of(v).mean()}

    def low_critic_loss(self, params, batch):
        """``D(Q^l(s_h, a_h, w), r + (1 - 1/n) mask V^l(s_{h+1}, w))``: online V, no grad."""
        w = batch["low_value_goals"]
        next_v = self.value_of(self.net("low_value", batch["next_observations"], w))
        y = losses.n_step_target(batch["low_value_rewards"], batch["low_value_masks"], 1, next_v,
                                 self.config.low_discount)
        q = self.net("low_critic", batch["observations"], w, batch["actions"], params=params)
        loss = losses.value_loss(q, y, self.config.value_loss)
        return loss, {"loss": loss, "q_mean": self.value_of(q).mean()}

    def total_loss(self, params, batch, key):
        loss, info = super().total_loss(params, batch, key)
        v, v_info = self.low_value_loss(params, batch)
        q, q_info = self.low_critic_loss(params, batch)
        return loss + v + q, {**info, **prefix("low_value", v_info),
                              **prefix("low_critic", q_info)}

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        high_key, low_key = jax.random.split(key)
        subgoals = self.choose_subgoal(observations, goals, high_key, temperature)
        n = self.config.num_samples
        candidates = self.sample_low_actions(observations, subgoals, low_key, n)
        s = jnp.broadcast_to(observations, (n, *observations.shape))
        w = jnp.broadcast_to(subgoals, (n, *subgoals.shape))
        scores = losses.aggregate(
            self.value_of(self.net("low_critic", s, w, jnp.clip(candidates, -1, 1))),
            self.config.q_agg)
        return jnp.clip(losses.rejection_sample(candidates, scores), -1.0, 1.0)
