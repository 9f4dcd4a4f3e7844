"""Contrastive RL (CRL) with a DDPG+BC actor, paper appendix D.

    J^f = E[ log sigma(f(s, a, g)) + log(1 - sigma(f(s, a, g^-))) ],
    f(s, a, g) = psi_1(s, a)^T psi_2(g) / sqrt(k),   k = 1024,

binary NCE where the other goals of the batch are the negatives ``g^-``; value goals are
geometric future states ``(0, 1, 0, 0)``. The policy is extracted with DDPG+BC,

    J^pi = E[ f(s, mu(s, g), g) / stopgrad(mean |f|) + alpha log pi(a | s, g) ],

``f`` taken as the min of the two critics, the Gaussian actor's mean clipped to ``[-1, 1]``.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from hr import losses
from hr.agents.base import Agent, AgentConfig, Ratios, prefix
from hr.config import require
from hr.networks import BilinearCritic, GaussianActor


@dataclasses.dataclass(frozen=True)
class CRLConfig(AgentConfig):
    alpha: float = 1.0
    latent_dim: int = 1024
    value_goals: Ratios = (0.0, 1.0, 0.0, 0.0)
    const_std: bool = True

    def validate(self) -> None:
        super().validate()
        require(self.latent_dim >= 1, "latent_dim", "must be >= 1")
        require(self.alpha >= 0, "alpha", "must be >= 0")


class CRL(Agent):
    """CRL. Networks: ``critic`` (two bilinear critics), ``actor``. No target networks."""

    Config = CRLConfig

    @classmethod
    def create(cls, key, example_batch, config: CRLConfig) -> CRL:
        obs, act, goal = (example_batch[k] for k in ("observations", "actions", "actor_goals"))
        nets = {
            "critic": BilinearCritic(config.value_hidden, config.latent_dim, 2),
            "actor": GaussianActor(config.actor_hidden, act.shape[-1], const_std=config.const_std,
                                   network=config.network,
                                   transformer_dims=config.transformer_dims),
        }
        args = {"critic": (obs, goal, act), "actor": (obs, goal)}
        return cls._build(key, config, nets, args, {"action_dim": act.shape[-1]})

    def critic_loss(self, params, batch):
        _, phi, psi = self.net("critic", batch["observations"], batch["value_goals"],
                               batch["actions"], params=params)
        # logits[e, i, j] = f_e(s_i, a_i, g_j): positives on the diagonal.
        logits = jnp.einsum("eik,ejk->eij", phi, psi) / jnp.sqrt(phi.shape[-1])
        loss = losses.contrastive_loss(logits)
        eye = jnp.eye(logits.shape[-1])
        accuracy = jnp.mean(jnp.argmax(logits.mean(0), axis=1) == jnp.arange(logits.shape[-1]))
        return loss, {
            "loss": loss,
            "logits_pos": jnp.sum(logits.mean(0) * eye) / eye.sum(),
            "logits_neg": jnp.sum(logits.mean(0) * (1 - eye)) / (1 - eye).sum(),
            "categorical_accuracy": accuracy,
        }

    def actor_loss(self, params, batch):
        s, g, a = batch["observations"], batch["actor_goals"], batch["actions"]
        mean, log_std = self.net("actor", s, g, params=params)
        f, _, _ = self.net("critic", s, g, jnp.clip(mean, -1, 1))
        log_prob = losses.gaussian_log_prob(a, mean, log_std)
        loss = losses.ddpg_bc_actor_loss(losses.aggregate(f, "min"), log_prob, self.config.alpha)
        return loss, {"loss": loss, "log_prob": log_prob.mean(),
                      "mse": jnp.mean(jnp.square(mean - a))}

    def total_loss(self, params, batch, key):
        f, f_info = self.critic_loss(params, batch)
        pi, pi_info = self.actor_loss(params, batch)
        return f + pi, {**prefix("critic", f_info), **prefix("actor", pi_info)}

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        mean, log_std = self.net("actor", observations, goals)
        return jnp.clip(losses.gaussian_sample(key, mean, log_std, temperature), -1.0, 1.0)
