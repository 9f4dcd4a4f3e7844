"""What every agent shares: the config fields common to all, and the update step.

An agent is an immutable ``flax.struct.PyTreeNode`` holding its parameters, target
parameters, optimizer state, random key and step count; the network definitions and the typed
config are static (part of the tree's structure, not its leaves). Subclasses define
``create``, ``total_loss`` and ``sample_actions``; ``update`` (one Adam step on the summed
losses, then Polyak averaging of the target networks) is written once here.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, ClassVar, Literal

import flax
import jax
import jax.numpy as jnp
import optax
from flax.core import FrozenDict

from hr import losses
from hr.config import require

Ratios = tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    """Settings every agent has; defaults are the paper's (table "Common hyperparameters").

    Goal ratios are ``(p_cur, p_geom, p_traj, p_rand)`` as in the paper's tables: ``geom``
    and ``traj`` are both future states of the same trajectory, geometric or uniform
    (docs/goals-and-targets.md); at most one of the two may be non-zero.
    """

    lr: float = 3e-4
    weight_decay: float = 0.0  # > 0: AdamW (appendix C "Regularization": 0.01)
    actor_hidden: tuple[int, ...] = (1024, 1024, 1024, 1024)
    value_hidden: tuple[int, ...] = (1024, 1024, 1024, 1024)
    network: Literal["mlp", "resmlp", "transformer"] = "mlp"
    transformer_dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128)
    discount: float = 0.999
    tau: float = 0.005
    value_goals: Ratios = (0.2, 0.0, 0.5, 0.3)
    actor_goals: Ratios = (0.0, 0.5, 0.0, 0.5)
    gc_negative: bool = False  # reward convention: False 0/1 (BCE), True -1/0 (regression)

    def validate(self) -> None:
        require(self.lr > 0, "lr", f"must be positive, got {self.lr}")
        require(0 <= self.discount <= 1, "discount", f"must be in [0, 1], got {self.discount}")
        require(0 < self.tau <= 1, "tau", f"must be in (0, 1], got {self.tau}")
        require(self.weight_decay >= 0, "weight_decay", f"must be >= 0, got {self.weight_decay}")
        require(len(self.actor_hidden) > 0 and all(w > 0 for w in self.actor_hidden),
                "actor_hidden", f"must be positive widths, got {self.actor_hidden}")
        require(len(self.value_hidden) > 0 and all(w > 0 for w in self.value_hidden),
                "value_hidden", f"must be positive widths, got {self.value_hidden}")
        for name in ("value_goals", "actor_goals"):
            r = getattr(self, name)
            require(all(p >= 0 for p in r) and abs(sum(r) - 1) < 1e-6, name,
                    f"must be 4 non-negative ratios (cur, geom, traj, rand) summing to 1, got {r}")
            require(not (r[1] > 0 and r[2] > 0), name,
                    f"cannot mix geometric and uniform trajectory goals, got {r}")
        t_r, t_l, t_k, _, _ = self.transformer_dims
        require(t_r == t_l * t_k, "transformer_dims", f"needs T_r = T_l * T_k, got {self}")


@dataclasses.dataclass(frozen=True)
class CriticConfig(AgentConfig):
    """Agents with an ensemble of ``num_qs`` action-value critics ``Q(s, a, g)`` trained with
    the loss ``D = value_loss`` (BCE on logits, or squared error), whose targets aggregate the
    ensemble by ``q_agg`` (min for cube / puzzle, mean for navigation)."""

    value_loss: Literal["bce", "squared"] = "bce"
    q_agg: Literal["min", "mean"] = "min"
    num_qs: int = 2

    def validate(self) -> None:
        super().validate()
        require(self.num_qs >= 2, "num_qs", "must be >= 2 (an ensemble)")


@dataclasses.dataclass(frozen=True)
class HierarchicalConfig(AgentConfig):
    """Agents trained on hierarchical (n-step) batches (docs/goals-and-targets.md)."""

    subgoal_steps: int = 25  # n: 25 puzzle, 50 cube / humanoidmaze
    actor_subgoal_steps: int | None = None  # None: the same as subgoal_steps

    def validate(self) -> None:
        super().validate()
        require(self.subgoal_steps >= 1, "subgoal_steps", "must be >= 1")
        require(self.actor_subgoal_steps is None or self.actor_subgoal_steps >= 1,
                "actor_subgoal_steps", "must be >= 1")


def make_optimizer(config: AgentConfig) -> optax.GradientTransformation:
    """Adam with the paper's learning rate (AdamW when ``weight_decay > 0``)."""
    if config.weight_decay > 0:
        return optax.adamw(config.lr, weight_decay=config.weight_decay)
    return optax.adam(config.lr)


@functools.lru_cache(maxsize=64)
def _initializer(nets: FrozenDict, config):
    """One jitted initialisation of all networks and the optimizer (eager inits compile every
    op alone); cached, so agents of the same structure share the compiled program."""

    def init(keys, init_args):
        params = {name: net.init(k, *init_args[name])["params"]
                  for k, (name, net) in zip(keys, nets.items())}
        return params, make_optimizer(config).init(params)

    return jax.jit(init)


class Agent(flax.struct.PyTreeNode):
    """Base of the ten agents. Leaves: ``params``, ``target_params``, ``opt_state``, ``rng``,
    ``step``; static: ``nets`` (name -> flax module), ``config``, ``dims``."""

    params: Any
    target_params: Any
    opt_state: Any
    rng: jax.Array
    step: jax.Array
    nets: FrozenDict = flax.struct.field(pytree_node=False)
    config: Any = flax.struct.field(pytree_node=False)
    dims: FrozenDict = flax.struct.field(pytree_node=False)

    # The agent's typed config (each agent file sets its own; defaults are the paper's).
    Config: ClassVar[type] = AgentConfig
    # Names of the networks that have Polyak-averaged targets (subclasses override).
    TARGETS: ClassVar[tuple[str, ...]] = ()
    # What the agent needs from the sampler: flat batches, or hierarchical (n-step / subgoal)
    # ones (hr.sampling.sample_hierarchical: every key any hierarchical agent reads).
    HIERARCHICAL: ClassVar[bool] = False

    # ---- construction -------------------------------------------------------------------

    @classmethod
    def _build(cls, key, config, nets: dict, init_args: dict, dims: dict):
        """Initialise every network in ``nets`` on ``init_args[name]``, copy the target
        networks, set up the optimizer."""
        keys = jax.random.split(key, len(nets) + 1)
        nets = FrozenDict(nets)
        params, opt_state = _initializer(nets, config)(keys[1:], init_args)
        target_params = {name: params[name] for name in cls.TARGETS}
        return cls(
            params=params,
            target_params=target_params,
            opt_state=opt_state,
            rng=keys[0],
            step=jnp.zeros((), jnp.int32),
            nets=FrozenDict(nets),
            config=config,
            dims=FrozenDict(dims),
        )

    # ---- network calls ------------------------------------------------------------------

    def net(self, name: str, *args, params=None, **kwargs):
        """Apply network ``name`` with ``params`` (the agent's own when ``None``).

        Pass the params being differentiated to let gradients flow; leaving ``params=None``
        inside a loss uses the current parameters as constants.
        """
        p = self.params if params is None else params
        if params is None:
            p = jax.lax.stop_gradient(p)
        return self.nets[name].apply({"params": p[name]}, *args, **kwargs)

    def target(self, name: str, *args, **kwargs):
        """Apply the target (Polyak-averaged) copy of network ``name``."""
        p = jax.lax.stop_gradient(self.target_params[name])
        return self.nets[name].apply({"params": p}, *args, **kwargs)

    # ---- learning -----------------------------------------------------------------------

    def total_loss(self, params, batch, key) -> tuple[jnp.ndarray, dict]:
        raise NotImplementedError

    def update(self, batch) -> tuple[Agent, dict]:
        """One gradient step on ``total_loss``; then ``theta_bar <- polyak(theta, theta_bar)``
        for the networks in ``TARGETS``. Returns the new agent and the loss metrics."""
        rng, key = jax.random.split(self.rng)
        grad_fn = jax.grad(self.total_loss, has_aux=True)
        grads, info = grad_fn(self.params, batch, key)
        tx = make_optimizer(self.config)
        updates, opt_state = tx.update(grads, self.opt_state, self.params)
        params = optax.apply_updates(self.params, updates)
        target_params = {
            name: losses.polyak(params[name], self.target_params[name], self.config.tau)
            for name in self.TARGETS
        }
        agent = self.replace(params=params, target_params=target_params, opt_state=opt_state,
                             rng=rng, step=self.step + 1)
        return agent, info

    def sample_actions(self, observations, goals, key, temperature: float = 1.0):
        """Actions in ``[-1, 1]`` for a batch of observations ``[B, obs]`` and goals
        ``[B, goal]``; ``temperature = 0`` removes the Gaussian actors' noise (evaluation)."""
        raise NotImplementedError

    # ---- serialisation ------------------------------------------------------------------

    def state(self) -> dict:
        """The agent's leaves as a plain dict (what a checkpoint stores)."""
        return {
            "params": self.params,
            "target_params": self.target_params,
            "opt_state": self.opt_state,
            "rng": self.rng,
            "step": self.step,
        }

    def with_state(self, state: dict) -> Agent:
        """This agent with its leaves replaced by ``state`` (from :meth:`state`)."""
        return self.replace(**state)


def prefix(name: str, info: dict) -> dict:
    """``{'name/key': value}``: metric names grouped by the loss they belong to."""
    return {f"{name}/{k}": v for k, v in info.items()}


def goal_dim(batch, hierarchical: bool) -> int:
    key = "high_actor_goals" if hierarchical else "actor_goals"
    return int(batch[key].shape[-1])
