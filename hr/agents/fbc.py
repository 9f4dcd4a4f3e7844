"""Goal-conditioned flow behavioural cloning (flow BC), paper appendix D.

A vector field ``v_theta(t, s, x, g)`` is fitted by flow matching,

    L(theta) = E || v_theta(t, s, a^t, g) - (a - z) ||^2,   a^t = (1 - t) z + t a,
               z ~ N(0, I), t ~ U[0, 1], g ~ p^D(g | s) (actor goals),

and actions are the Euler solution (10 steps) of ``dx/dt = v_theta(t, s, x, g)`` from noise,
clipped to ``[-1, 1]``. Goals use the BC ratios ``(0, 1, 0, 0)``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, AgentConfig, Ratios
from hr.config import require
from hr.networks import VectorField


@dataclasses.dataclass(frozen=True)
class FBCConfig(AgentConfig):
    actor_goals: Ratios = (0.0, 1.0, 0.0, 0.0)
    flow_steps: int = 10

    def validate(self) -> None:
        super().validate()
        require(self.flow_steps >= 1, "flow_steps", "must be >= 1")


class FBC(Agent):
    """Flow BC. Networks: ``actor`` (the BC vector field)."""

    Config = FBCConfig

    @classmethod
    def create(cls, key, example_batch, config: FBCConfig) -> FBC:
        obs, act, goal = (example_batch[k] for k in ("observations", "actions", "actor_goals"))
        actor = VectorField(config.actor_hidden, act.shape[-1], config.network,
                            config.transformer_dims)
        return cls._build(key, config, {"actor": actor},
                          {"actor": (obs, goal, act, act[..., :1])},
                          {"action_dim": act.shape[-1]})

    def total_loss(self, params, batch, key):
        def velocity(x, t):
            return self.net("actor", batch["observations"], batch["actor_goals"], x, t,
                            params=params)

        loss = losses.flow_matching_loss(velocity, key, batch["actions"])
        return loss, {"actor/flow_loss": loss}

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        """Euler-integrated flow from ``z ~ N(0, I)``; flows have no temperature (the noise
        is the policy's randomness), as in the reference code."""
        noise = jax.random.normal(key, (*observations.shape[:-1], self.dims["action_dim"]))
        actions = losses.euler_sample(
            lambda x, t: self.net("actor", observations, goals, x, t), noise,
            self.config.flow_steps)
        return jnp.clip(actions, -1.0, 1.0)
