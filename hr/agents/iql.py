"""Goal-conditioned implicit Q-learning (IQL) with a DDPG+BC actor, paper appendix D.

    L^V(theta_V) = E[ l^2_kappa( Q_bar(s, a, g) - V(s, g) ) ],          Q_bar: target critics (min)
    L^Q(theta_Q) = E[ (Q(s, a, g) - r(s, g) - gamma V(s', g))^2 ],        both critics
    J^pi         = E[ Q(s, mu(s, g), g) / stopgrad(mean |Q|) + alpha log pi(a | s, g) ]

with -1/0 rewards (regression), ``kappa = 0.9``, a Gaussian actor with constant std 1 whose
mean is clipped to ``[-1, 1]`` before the critic (docs/agents.md), and actor goals
drawn with the task's actor ratios. ``actor_loss='awr'`` gives the original AWR extraction
``E[min(exp(alpha (Q - V)), 100) log pi(a | s, g)]`` instead.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, AgentConfig, prefix
from hr.config import require
from hr.networks import GaussianActor, GCValue


@dataclasses.dataclass(frozen=True)
class IQLConfig(AgentConfig):
    expectile: float = 0.9
    alpha: float = 1.0  # puzzle-4x5 / 4x6; see hr.agents.agent_config for the other tasks
    actor_loss: Literal["ddpgbc", "awr"] = "ddpgbc"
    const_std: bool = True
    gc_negative: bool = True

    def validate(self) -> None:
        super().validate()
        require(0 < self.expectile < 1, "expectile", "must be in (0, 1)")
        require(self.alpha >= 0, "alpha", "must be >= 0")


class IQL(Agent):
    """IQL. Networks: ``value`` V(s, g), ``critic`` [Q_1, Q_2](s, a, g) (+ target), ``actor``."""

    Config = IQLConfig

    TARGETS = ("critic",)

    @classmethod
    def create(cls, key, example_batch, config: IQLConfig) -> IQL:
        obs, act, goal = (example_batch[k] for k in ("observations", "actions", "actor_goals"))
        nets = {
            "value": GCValue(config.value_hidden, 1, config.network, config.transformer_dims),
            "critic": GCValue(config.value_hidden, 2, config.network, config.transformer_dims),
            "actor": GaussianActor(config.actor_hidden, act.shape[-1], const_std=config.const_std,
                                   network=config.network,
                                   transformer_dims=config.transformer_dims),
        }
        args = {"value": (obs, goal), "critic": (obs, goal, act), "actor": (obs, goal)}
        return cls._build(key, config, nets, args, {"action_dim": act.shape[-1]})

    def value_loss(self, params, batch):
        s, g, a = batch["observations"], batch["value_goals"], batch["actions"]
        q = losses.aggregate(self.target("critic", s, g, a), "min")
        v = self.net("value", s, g, params=params)
        loss = losses.expectile_loss(q - v, self.config.expectile).mean()
        return loss, {"loss": loss, "v_mean": v.mean()}

    def critic_loss(self, params, batch):
        next_v = self.net("value", batch["next_observations"], batch["value_goals"])
        y = losses.n_step_target(batch["rewards"], batch["masks"], 1, next_v, self.config.discount)
        qs = self.net("critic", batch["observations"], batch["value_goals"], batch["actions"],
                      params=params)
        loss = losses.value_loss(qs, y, "squared")
        return loss, {"loss": loss, "q_mean": qs.mean()}

    def actor_loss(self, params, batch):
        s, g, a = batch["observations"], batch["actor_goals"], batch["actions"]
        mean, log_std = self.net("actor", s, g, params=params)
        log_prob = losses.gaussian_log_prob(a, mean, log_std)
        if self.config.actor_loss == "awr":
            adv = losses.aggregate(self.net("critic", s, g, a), "min") - self.net("value", s, g)
            loss = -(losses.awr_weights(adv, self.config.alpha) * log_prob).mean()
        else:
            q = losses.aggregate(self.net("critic", s, g, jnp.clip(mean, -1, 1)), "min")
            loss = losses.ddpg_bc_actor_loss(q, log_prob, self.config.alpha)
        mse = jnp.mean(jnp.square(mean - a))
        return loss, {"loss": loss, "log_prob": log_prob.mean(), "mse": mse}

    def total_loss(self, params, batch, key):
        v, v_info = self.value_loss(params, batch)
        q, q_info = self.critic_loss(params, batch)
        pi, pi_info = self.actor_loss(params, batch)
        info = {**prefix("value", v_info), **prefix("critic", q_info), **prefix("actor", pi_info)}
        return v + q + pi, info

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        mean, log_std = self.net("actor", observations, goals)
        return jnp.clip(losses.gaussian_sample(key, mean, log_std, temperature), -1.0, 1.0)


