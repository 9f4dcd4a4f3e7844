"""SHARSA, paper section 5.2 and appendix D (algorithm "SHARSA"), with the options of its
ablations (appendix "Ablation studies of SHARSA", figure ``sharsa_abl``).

Hierarchical flow BC (:mod:`hr.agents.hfbc`: ``L^h``, ``L^l``) plus high-level n-step SARSA:

    L^V(theta_V) = E[ D( V^h(s_h, g), Q_bar^h(s_h, w, g) ) ],                   (eq. sharsa_v_high)
    L^Q(theta_Q) = E[ D( Q^h(s_h, w, g), sum_{i<n} gamma^i r(s_{h+i}, g)
                                          + gamma^n V^h(s_{h+n}, g) ) ],          (eq. sharsa_q_high)

with ``w = phi_g(s_{h+n})`` the subgoal taken (``high_value_subgoals``), ``D`` the BCE loss on
logits, ``BCE(x, y) = -y log x - (1 - y) log(1 - x)`` (``value_loss='bce'``, the paper's), or
the regression ``Reg(x, y) = (x - y)^2`` on raw values (``value_loss='squared'``),
``Q_bar^h`` the Polyak-averaged target critic aggregated by ``q_agg``, and ``V^h(s_{h+n}, g)``
the *online* value without gradient (docs/agents.md). The segment is truncated at the
goal and at the trajectory end (section 3: ``high_value_rewards``, ``high_value_masks``,
``high_value_steps``).

Acting (eq. sharsa, ``high_extraction='rejection'``): ``N = 32`` subgoals from the high-level
BC flow, the one with the highest aggregated ``Q^h(s, w_i, g)`` is kept (rejection sampling),
then the low-level BC flow acts.

Ablation options (the defaults above are the paper's SHARSA):

``value_learning='iql'`` (IQL's expectile ``kappa = value_expectile`` inside SHARSA) replaces
``L^V`` by IQL's in-sample maximisation; ``L^Q`` is unchanged (IQL's ``Q`` target is SARSA's):

    L^V_IQL = E[ |kappa - 1[Q_bar^h < V^h]| D( V^h(s_h, g), Q_bar^h(s_h, w, g) ) ],

i.e. IQL's ``l^2_kappa(Q_bar - V)`` for the regression loss and the expectile-weighted BCE for
the BCE loss, whose fixed point is the ``kappa``-expectile of ``Q_bar^h`` over the data's
subgoals (:func:`hr.losses.expectile_value_loss`). ``kappa = 0.5`` is SARSA again (halved).

``high_extraction`` replaces rejection sampling by a reparameterised-gradient high-level
policy, trained beside the BC flows (which stay: the low level is goal-conditioned flow BC,
and ``'fql'`` distils the high-level BC flow), with ``alpha = high_alpha``, ``g`` the actor
goal and ``Q^h`` the critic's output (logits for BCE, as the paper's SAC+BC actor) aggregated
by ``q_agg``, at a constant critic:

- ``'ddpgbc'`` (DDPG+BC, a Gaussian ``pi^h(w | s, g) = N(mu^h(s, g), I)`` over subgoals)::

      L^{pi^h} = E[ -Q^h(s_h, mu^h(s_h, g), g) / stopgrad(mean |Q^h|)
                    - alpha log pi^h( phi_g(s_{h+n}) | s_h, g ) ];

  acting takes ``w = mu^h(s, g)`` at temperature 0 (a Gaussian sample otherwise);
- ``'fql'`` (FQL, a one-step flow policy ``mu^h_w(s, z, g)``, ``z ~ N(0, I_m)``)::

      L^{mu^h} = E[ alpha || mu^h_w(s_h, z, g) - mu^h_beta(s_h, z, g) ||^2
                    - Q^h(s_h, mu^h_w(s_h, z, g), g) / stopgrad(mean |Q^h|) ],

  ``mu^h_beta(s, z, g)`` the high-level BC flow's 10-step Euler solution from ``z`` (no
  gradient), the squared distance averaged over the subgoal's dimensions; acting takes
  ``w = mu^h_w(s, z, g)``.

Subgoals are not clipped (goal space is not ``[-1, 1]``). The critic never sees the extracted
policy in training (SARSA is decoupled from it), so these options change only which subgoal
the agent pursues.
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
from hr.networks import GaussianActor, GCValue, VectorField


@dataclasses.dataclass(frozen=True)
class SHARSAConfig(HFBCConfig):
    actor_goals: Ratios = (0.0, 0.5, 0.0, 0.5)
    value_loss: Literal["bce", "squared"] = "bce"
    q_agg: Literal["min", "mean"] = "min"
    num_samples: int = 32
    # Ablations (appendix "Ablation studies of SHARSA"); neutral defaults in hr.sweep.
    value_learning: Literal["sarsa", "iql"] = "sarsa"
    value_expectile: float = 0.7  # IQL's kappa when value_learning='iql'
    high_extraction: Literal["rejection", "ddpgbc", "fql"] = "rejection"
    high_alpha: float = 1.0  # BC strength of 'ddpgbc' / 'fql'

    def validate(self) -> None:
        super().validate()
        require(self.num_samples >= 1, "num_samples", "must be >= 1")
        require(0 < self.value_expectile < 1, "value_expectile",
                f"must be in (0, 1), got {self.value_expectile}")
        require(self.high_alpha >= 0, "high_alpha", f"must be >= 0, got {self.high_alpha}")


class SHARSA(HFBC):
    """SHARSA. Networks: ``high_actor``, ``low_actor`` (flows), ``high_value`` V^h(s, g),
    ``high_critic`` [Q^h_1, Q^h_2](s, w, g) (+ target); plus ``high_gaussian`` (DDPG+BC) or
    ``high_onestep`` (FQL) when ``high_extraction`` asks for it."""

    Config = SHARSAConfig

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
    def _extraction_nets(cls, example_batch, config):
        """The high-level policy that replaces rejection sampling (none for the default, so
        the default agent's networks and initialisation are the paper's SHARSA's)."""
        obs, goal = example_batch["observations"], example_batch["high_actor_goals"]
        m = goal.shape[-1]
        if config.high_extraction == "ddpgbc":
            return ({"high_gaussian": GaussianActor(config.actor_hidden, m, const_std=True,
                                                    network=config.network,
                                                    transformer_dims=config.transformer_dims)},
                    {"high_gaussian": (obs, goal)})
        if config.high_extraction == "fql":
            return ({"high_onestep": VectorField(config.actor_hidden, m, config.network,
                                                 config.transformer_dims)},
                    {"high_onestep": (obs, goal, goal)})
        return {}, {}

    @classmethod
    def create(cls, key, example_batch, config: SHARSAConfig) -> SHARSA:
        nets, args, dims = cls._flow_nets(example_batch, config)
        value_nets, value_args = cls._value_nets(example_batch, config)
        ext_nets, ext_args = cls._extraction_nets(example_batch, config)
        return cls._build(key, config, {**nets, **value_nets, **ext_nets},
                          {**args, **value_args, **ext_args}, dims)

    def value_of(self, pred):
        return losses.to_value(pred, self.config.value_loss)

    def fit_value(self, v_pred, q_target):
        """``D(V, Q_bar)`` (SARSA) or its expectile-weighted form (IQL, ``kappa``)."""
        c = self.config
        if c.value_learning == "iql":
            return losses.expectile_value_loss(v_pred, q_target, c.value_loss, c.value_expectile)
        return losses.value_loss(v_pred, q_target, c.value_loss)

    def high_value_loss(self, params, batch):
        """``D(V^h(s_h, g), Q_bar^h(s_h, w, g))``: towards the *target* critic."""
        s, g, w = batch["observations"], batch["high_value_goals"], batch["high_value_subgoals"]
        q = losses.aggregate(self.value_of(self.target("high_critic", s, g, w)), self.config.q_agg)
        v = self.net("high_value", s, g, params=params)
        loss = self.fit_value(v, q)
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

    def high_q(self, observations, goals, subgoals):
        """The critic's output at a policy's subgoal (logits for BCE), aggregated; the critic is
        a constant (its parameters get no gradient from the policy losses)."""
        return losses.aggregate(self.net("high_critic", observations, goals, subgoals),
                                self.config.q_agg)

    def high_policy_loss(self, params, batch, key):
        """The DDPG+BC or FQL loss of the high-level policy (module docstring)."""
        s, g, w = batch["observations"], batch["high_actor_goals"], batch["high_actor_targets"]
        alpha = self.config.high_alpha
        if self.config.high_extraction == "ddpgbc":
            mean, log_std = self.net("high_gaussian", s, g, params=params)
            log_prob = losses.gaussian_log_prob(w, mean, log_std)
            q = self.high_q(s, g, mean)
            loss = losses.ddpg_bc_actor_loss(q, log_prob, alpha)
            return loss, {"loss": loss, "q": q.mean(), "log_prob": log_prob.mean(),
                          "mse": jnp.mean(jnp.square(mean - w))}
        noise = jax.random.normal(key, w.shape, w.dtype)
        flow_subgoals = losses.euler_sample(lambda x, t: self.net("high_actor", s, g, x, t),
                                            noise, self.config.flow_steps)
        onestep = self.net("high_onestep", s, g, noise, params=params)
        q = self.high_q(s, g, onestep)
        # The flow's own loss is L^h of flow_bc_loss: not counted twice.
        loss = losses.fql_actor_loss(0.0, onestep, flow_subgoals, q, alpha)
        return loss, {"loss": loss, "q": q.mean(),
                      "distill_loss": jnp.mean(jnp.square(onestep - flow_subgoals))}

    def total_loss(self, params, batch, key):
        if self.config.high_extraction != "rejection":
            key, policy_key = jax.random.split(key)
        bc, bc_info = self.flow_bc_loss(params, batch, key)
        v, v_info = self.high_value_loss(params, batch)
        q, q_info = self.high_critic_loss(params, batch)
        info = {**bc_info, **prefix("high_value", v_info), **prefix("high_critic", q_info)}
        loss = bc + v + q
        if self.config.high_extraction != "rejection":
            pi, pi_info = self.high_policy_loss(params, batch, policy_key)
            info.update(prefix(f"high_{self.config.high_extraction}", pi_info))
            loss = loss + pi
        return loss, info

    def best_subgoal(self, observations, goals, key):
        """``argmax_{w_1..w_N ~ pi^h_beta(s, g)} Q^h(s, w_i, g)`` (rejection sampling)."""
        candidates = self.sample_subgoals(observations, goals, key, self.config.num_samples)
        s = jnp.broadcast_to(observations, (*candidates.shape[:-1], observations.shape[-1]))
        g = jnp.broadcast_to(goals, (*candidates.shape[:-1], goals.shape[-1]))
        scores = losses.aggregate(self.value_of(self.net("high_critic", s, g, candidates)),
                                  self.config.q_agg)
        return losses.rejection_sample(candidates, scores)

    def choose_subgoal(self, observations, goals, key, temperature: float = 1.0):
        """The subgoal the agent pursues, by ``high_extraction``: rejection sampling, the
        Gaussian's mean (a sample at ``temperature > 0``), or the one-step flow policy."""
        kind = self.config.high_extraction
        if kind == "ddpgbc":
            mean, log_std = self.net("high_gaussian", observations, goals)
            return losses.gaussian_sample(key, mean, log_std, temperature)
        if kind == "fql":
            noise = jax.random.normal(key, (*observations.shape[:-1], self.dims["goal_dim"]))
            return self.net("high_onestep", observations, goals, noise)
        return self.best_subgoal(observations, goals, key)

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        high_key, low_key = jax.random.split(key)
        subgoals = self.choose_subgoal(observations, goals, high_key, temperature)
        return jnp.clip(self.sample_low_actions(observations, subgoals, low_key), -1.0, 1.0)
