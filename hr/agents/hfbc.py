"""Hierarchical flow BC (HFBC), paper appendix D.

Two flow policies, fitted by flow matching:

    L^h(theta_h) = E || v^h(t, s_h, w^t, g) - (phi_g(s_{h+n}) - z) ||^2,  w^t = (1-t) z + t phi_g(s_{h+n})
    L^l(theta_l) = E || v^l(t, s_h, a^t, phi_g(s_{h+n})) - (a_h - z) ||^2,  a^t = (1-t) z + t a_h

The high level predicts the subgoal ``n`` steps ahead (``high_actor_targets``, clipped at the
actor goal and at the trajectory end) given the actor goal ``g`` (``high_actor_goals``, BC
ratios ``(0, 1, 0, 0)``); the low level predicts the action given the subgoal
(``low_actor_goals``: ``phi_g(s_{min(h+n, final)})``). Acting: one subgoal sample from the high
flow, then an action from the low flow, both by 10 Euler steps from noise.

Also the base of SHARSA and double SHARSA, which add value functions and rejection sampling.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, HierarchicalConfig, Ratios
from hr.config import require
from hr.networks import VectorField


@dataclasses.dataclass(frozen=True)
class HFBCConfig(HierarchicalConfig):
    actor_goals: Ratios = (0.0, 1.0, 0.0, 0.0)
    flow_steps: int = 10

    def validate(self) -> None:
        super().validate()
        require(self.flow_steps >= 1, "flow_steps", "must be >= 1")


class HFBC(Agent):
    """Hierarchical flow BC. Networks: ``high_actor`` (subgoal flow), ``low_actor``."""

    Config = HFBCConfig

    HIERARCHICAL = True

    @classmethod
    def _flow_nets(cls, example_batch, config):
        obs, act = example_batch["observations"], example_batch["actions"]
        goal = example_batch["high_actor_goals"]
        nets = {
            "high_actor": VectorField(config.actor_hidden, goal.shape[-1], config.network,
                                      config.transformer_dims),
            "low_actor": VectorField(config.actor_hidden, act.shape[-1], config.network,
                                     config.transformer_dims),
        }
        args = {"high_actor": (obs, goal, goal, act[..., :1]),
                "low_actor": (obs, goal, act, act[..., :1])}
        dims = {"action_dim": act.shape[-1], "goal_dim": goal.shape[-1]}
        return nets, args, dims

    @classmethod
    def create(cls, key, example_batch, config: HFBCConfig) -> HFBC:
        nets, args, dims = cls._flow_nets(example_batch, config)
        return cls._build(key, config, nets, args, dims)

    def flow_bc_loss(self, params, batch, key):
        """``L^h + L^l`` and their values."""
        high_key, low_key = jax.random.split(key)
        s = batch["observations"]
        high = losses.flow_matching_loss(
            lambda w, t: self.net("high_actor", s, batch["high_actor_goals"], w, t, params=params),
            high_key, batch["high_actor_targets"])
        low = losses.flow_matching_loss(
            lambda x, t: self.net("low_actor", s, batch["low_actor_goals"], x, t, params=params),
            low_key, batch["actions"])
        return high + low, {"high_actor/flow_loss": high, "low_actor/flow_loss": low}

    def total_loss(self, params, batch, key):
        return self.flow_bc_loss(params, batch, key)

    def sample_subgoals(self, observations, goals, key, num: int | None = None):
        """Subgoals ``w ~ pi^h_beta(. | s, g)``: ``[B, goal]``, or ``[num, B, goal]``."""
        shape = observations.shape[:-1] if num is None else (num, *observations.shape[:-1])
        noise = jax.random.normal(key, (*shape, self.dims["goal_dim"]))
        s = jnp.broadcast_to(observations, (*shape, observations.shape[-1]))
        g = jnp.broadcast_to(goals, (*shape, goals.shape[-1]))
        return losses.euler_sample(lambda w, t: self.net("high_actor", s, g, w, t), noise,
                                   self.config.flow_steps)

    def sample_low_actions(self, observations, subgoals, key, num: int | None = None):
        """Actions ``a ~ pi^l_beta(. | s, w)`` (unclipped): ``[B, act]`` or ``[num, B, act]``."""
        shape = observations.shape[:-1] if num is None else (num, *observations.shape[:-1])
        noise = jax.random.normal(key, (*shape, self.dims["action_dim"]))
        s = jnp.broadcast_to(observations, (*shape, observations.shape[-1]))
        w = jnp.broadcast_to(subgoals, (*shape, subgoals.shape[-1]))
        return losses.euler_sample(lambda x, t: self.net("low_actor", s, w, x, t), noise,
                                   self.config.flow_steps)

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        high_key, low_key = jax.random.split(key)
        subgoals = self.sample_subgoals(observations, goals, high_key)
        return jnp.clip(self.sample_low_actions(observations, subgoals, low_key), -1.0, 1.0)
