"""Goal-conditioned SAC+BC with a BCE critic, paper appendix D (eq. bce, eq. sacbc_actor).

    L^Q  = E[ BCE( Q(s, a, g), r(s, g) + gamma Q_bar(s', a^pi, g) ) ],  a^pi ~ pi(. | s', g),
    J^pi = E[ Q(s, a^pi, g) - alpha stopgrad(mean |Q|) ||a^pi - a||^2 - lambda log pi(a^pi | s, g) ],

with ``Q`` the logits of the critics in the actor objective (the mean of the ensemble), the
target aggregated by ``q_agg`` (min for cube / puzzle, mean for humanoidmaze) and clipped to
the valid value range, a tanh-squashed Gaussian actor with state-dependent std, and
``lambda = exp(log lambda)`` tuned by dual descent towards the entropy ``-0.5 dim(A)``
(docs/agents.md). ``value_loss='squared'`` gives the regression variant.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, CriticConfig, prefix
from hr.config import require
from hr.networks import GaussianActor, GCValue, LogParam


@dataclasses.dataclass(frozen=True)
class SACBCConfig(CriticConfig):
    alpha: float = 0.3  # puzzle-4x5 / 4x6
    target_entropy: float | None = None  # None: -target_entropy_multiplier * dim(A)
    target_entropy_multiplier: float = 0.5
    actor_init_scale: float = 0.01

    def validate(self) -> None:
        super().validate()
        require(self.alpha >= 0, "alpha", f"must be >= 0, got {self.alpha}")
        require(self.actor_init_scale > 0, "actor_init_scale",
                f"must be > 0, got {self.actor_init_scale}")
        require(self.target_entropy_multiplier >= 0, "target_entropy_multiplier",
                f"must be >= 0, got {self.target_entropy_multiplier}")


class SACBC(Agent):
    """SAC+BC. Networks: ``critic`` (``num_qs`` Q logits, + target), ``actor``, ``lam``."""

    Config = SACBCConfig

    TARGETS = ("critic",)
    # Batch keys of the critic's bootstrap (overridden by n-step SAC+BC).
    CRITIC_KEYS = dict(goals="value_goals", next_observations="next_observations",
                       rewards="rewards", masks="masks", steps=None)
    ACTOR_GOALS = "actor_goals"

    @classmethod
    def create(cls, key, example_batch, config: SACBCConfig):
        obs, act = example_batch["observations"], example_batch["actions"]
        goal = example_batch[cls.ACTOR_GOALS]
        nets = {
            "critic": GCValue(config.value_hidden, config.num_qs, config.network,
                              config.transformer_dims),
            "actor": GaussianActor(config.actor_hidden, act.shape[-1], state_dependent_std=True,
                                   const_std=False, final_init_scale=config.actor_init_scale,
                                   network=config.network,
                                   transformer_dims=config.transformer_dims),
            "lam": LogParam(),
        }
        args = {"critic": (obs, goal, act), "actor": (obs, goal), "lam": ()}
        target_entropy = config.target_entropy
        if target_entropy is None:
            target_entropy = -config.target_entropy_multiplier * act.shape[-1]
        return cls._build(key, config, nets, args,
                          {"action_dim": act.shape[-1], "target_entropy": float(target_entropy)})

    def policy(self, observations, goals, key, params=None, temperature: float = 1.0):
        """``a ~ tanh(N(mu, sigma^2))`` and its log-density."""
        mean, log_std = self.net("actor", observations, goals, params=params)
        return losses.tanh_gaussian_sample(key, mean, log_std, temperature)

    def critic_loss(self, params, batch, key):
        k = self.CRITIC_KEYS
        g, next_s = batch[k["goals"]], batch[k["next_observations"]]
        next_a, _ = self.policy(next_s, g, key)
        next_q = losses.aggregate(
            losses.to_value(self.target("critic", next_s, g, next_a), self.config.value_loss),
            self.config.q_agg)
        steps = 1 if k["steps"] is None else batch[k["steps"]]
        y = losses.n_step_target(batch[k["rewards"]], batch[k["masks"]], steps, next_q,
                                 self.config.discount)
        y = losses.clip_target(y, self.config.discount, self.config.gc_negative)
        q = self.net("critic", batch["observations"], g, batch["actions"], params=params)
        loss = losses.value_loss(q, y, self.config.value_loss)
        return loss, {"loss": loss, "q_mean": losses.to_value(q, self.config.value_loss).mean(),
                      "target_mean": y.mean()}

    def actor_loss(self, params, batch, key):
        s, g, a = batch["observations"], batch[self.ACTOR_GOALS], batch["actions"]
        a_pi, log_prob = self.policy(s, g, key, params=params)
        q = self.net("critic", s, g, a_pi).mean(axis=0)
        lam = self.net("lam", params=params)
        actor = losses.sac_bc_actor_loss(q, log_prob, a_pi, a, jax.lax.stop_gradient(lam),
                                         self.config.alpha)
        lam_loss = losses.entropy_coef_loss(lam, log_prob, self.dims["target_entropy"])
        return actor + lam_loss, {"loss": actor, "lam_loss": lam_loss, "lam": lam,
                                  "entropy": -log_prob.mean(), "q": q.mean(),
                                  "mse": jnp.mean(jnp.sum(jnp.square(a_pi - a), -1))}

    def total_loss(self, params, batch, key):
        critic_key, actor_key = jax.random.split(key)
        q, q_info = self.critic_loss(params, batch, critic_key)
        pi, pi_info = self.actor_loss(params, batch, actor_key)
        return q + pi, {**prefix("critic", q_info), **prefix("actor", pi_info)}

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        actions, _ = self.policy(observations, goals, key, temperature=temperature)
        return jnp.clip(actions, -1.0, 1.0)
