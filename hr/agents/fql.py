"""Goal-conditioned flow Q-learning (FQL) with a BCE critic, paper appendix D.

    L^pi(theta_pi) = E || v_pi(t, s, a^t, g) - (a - z) ||^2                       (BC flow)
    L^Q(theta_Q)   = E[ BCE( Q(s, a, g), r(s, g) + gamma Q_bar(s', mu_w(s', z, g), g) ) ]
    L^mu(theta_mu) = E[ -Q(s, mu_w(s, z, g), g) / stopgrad(mean |Q|)
                        + alpha || mu_w(s, z, g) - mu_pi(s, z, g) ||^2 ]

``mu_pi(s, z, g)`` is the BC flow's 10-step Euler solution from noise ``z`` (no gradient),
``mu_w`` the one-step policy, whose action is clipped to ``[-1, 1]`` before the critic
(docs/agents.md); the policy that acts is ``mu_w``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, CriticConfig, prefix
from hr.config import require
from hr.networks import GCValue, VectorField


@dataclasses.dataclass(frozen=True)
class FQLConfig(CriticConfig):
    alpha: float = 3.0
    flow_steps: int = 10

    def validate(self) -> None:
        super().validate()
        require(self.flow_steps >= 1, "flow_steps", "must be >= 1")
        require(self.alpha >= 0, "alpha", f"must be >= 0, got {self.alpha}")


class FQL(Agent):
    """FQL. Networks: ``critic`` (+ target), ``actor_flow`` (BC flow), ``actor_onestep``."""

    Config = FQLConfig

    TARGETS = ("critic",)

    @classmethod
    def create(cls, key, example_batch, config: FQLConfig) -> FQL:
        obs, act, goal = (example_batch[k] for k in ("observations", "actions", "actor_goals"))
        d = act.shape[-1]
        nets = {
            "critic": GCValue(config.value_hidden, config.num_qs, config.network,
                              config.transformer_dims),
            "actor_flow": VectorField(config.actor_hidden, d, config.network,
                                      config.transformer_dims),
            "actor_onestep": VectorField(config.actor_hidden, d, config.network,
                                         config.transformer_dims),
        }
        args = {"critic": (obs, goal, act), "actor_flow": (obs, goal, act, act[..., :1]),
                "actor_onestep": (obs, goal, act)}
        return cls._build(key, config, nets, args, {"action_dim": d})

    def onestep(self, observations, goals, noise, params=None):
        """``clip(mu_w(s, z, g), -1, 1)`` and the unclipped output."""
        raw = self.net("actor_onestep", observations, goals, noise, params=params)
        return jnp.clip(raw, -1.0, 1.0), raw

    def critic_loss(self, params, batch, key):
        next_s, g = batch["next_observations"], batch["value_goals"]
        noise = jax.random.normal(key, batch["actions"].shape)
        next_a, _ = self.onestep(next_s, g, noise)
        next_q = losses.aggregate(
            losses.to_value(self.target("critic", next_s, g, next_a), self.config.value_loss),
            self.config.q_agg)
        y = losses.n_step_target(batch["rewards"], batch["masks"], 1, next_q,
                                 self.config.discount)
        y = losses.clip_target(y, self.config.discount, self.config.gc_negative)
        q = self.net("critic", batch["observations"], g, batch["actions"], params=params)
        loss = losses.value_loss(q, y, self.config.value_loss)
        return loss, {"loss": loss, "q_mean": losses.to_value(q, self.config.value_loss).mean()}

    def actor_loss(self, params, batch, key):
        s, g, a = batch["observations"], batch["actor_goals"], batch["actions"]
        flow_key, noise_key = jax.random.split(key)
        flow_loss = losses.flow_matching_loss(
            lambda x, t: self.net("actor_flow", s, g, x, t, params=params), flow_key, a)
        noise = jax.random.normal(noise_key, a.shape)
        flow_actions = jnp.clip(losses.euler_sample(
            lambda x, t: self.net("actor_flow", s, g, x, t), noise, self.config.flow_steps),
            -1.0, 1.0)
        actions, raw = self.onestep(s, g, noise, params=params)
        q = self.net("critic", s, g, actions).mean(axis=0)
        loss = losses.fql_actor_loss(flow_loss, raw, flow_actions, q, self.config.alpha)
        return loss, {"loss": loss, "flow_loss": flow_loss, "q": q.mean(),
                      "distill_loss": jnp.mean(jnp.square(raw - flow_actions))}

    def total_loss(self, params, batch, key):
        critic_key, actor_key = jax.random.split(key)
        q, q_info = self.critic_loss(params, batch, critic_key)
        pi, pi_info = self.actor_loss(params, batch, actor_key)
        return q + pi, {**prefix("critic", q_info), **prefix("actor", pi_info)}

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        noise = jax.random.normal(key, (*observations.shape[:-1], self.dims["action_dim"]))
        return self.onestep(observations, goals, noise)[0]
