"""Networks shared by every agent (paper appendix E, docs/agents.md)."""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

default_init = nn.initializers.variance_scaling(1.0, "fan_avg", "uniform")


class MLP(nn.Module):
    """``x -> [Dense -> GELU -> LayerNorm] * len(hidden) -> Dense(out)``.

    Kernel init: variance scaling (fan_avg, uniform), as in the paper's networks. ``out=None``
    leaves out the linear head (the MLP then returns the last hidden features).
    """

    hidden: Sequence[int]
    out: int | None = None
    layer_norm: bool = True
    final_init_scale: float | None = None

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        for width in self.hidden:
            x = nn.Dense(width, kernel_init=default_init)(x)
            x = nn.gelu(x)
            if self.layer_norm:
                x = nn.LayerNorm()(x)
        if self.out is not None:
            init = (
                default_init
                if self.final_init_scale is None
                else nn.initializers.variance_scaling(self.final_init_scale, "fan_avg", "uniform")
            )
            x = nn.Dense(self.out, kernel_init=init)(x)
        return x


def param_count(params) -> int:
    return int(sum(x.size for x in jax.tree_util.tree_leaves(params)))


# --------------------------------------------------------------------------------------------
# Trunks: MLP, ResMLP (appendix C), Transformer on vectors (appendix C), chosen by name.
# --------------------------------------------------------------------------------------------


def scaled_init(scale: float):
    """Variance scaling (fan_avg, uniform) with a given scale: the paper's init, scaled."""
    return nn.initializers.variance_scaling(scale, "fan_avg", "uniform")


class ResMLP(nn.Module):
    """Residual MLP of the model-size ablation (appendix C, "Larger networks").

    ``x -> Dense(h) -> LayerNorm -> GELU``, then one residual block per hidden layer,
    ``x <- x + LN(Dense(GELU(LN(Dense(x)))))``, then ``LayerNorm`` and ``Dense(out)`` (the
    reference code's block count: 4 blocks for ``[1024] * 4``). All widths must be equal.
    With ``out=None`` it ends after the final LayerNorm (used as a feature trunk).
    """

    hidden: Sequence[int]
    out: int | None = None
    final_init_scale: float | None = None

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        width = self.hidden[0]
        if any(w != width for w in self.hidden):
            raise ValueError(f"ResMLP needs equal widths, got {tuple(self.hidden)}")
        x = nn.gelu(nn.LayerNorm()(nn.Dense(width, kernel_init=default_init)(x)))
        for _ in range(len(self.hidden)):
            residual = x
            x = nn.gelu(nn.LayerNorm()(nn.Dense(width, kernel_init=default_init)(x)))
            x = nn.LayerNorm()(nn.Dense(width, kernel_init=default_init)(x))
            x = x + residual
        x = nn.LayerNorm()(x)
        if self.out is not None:
            scale = 1.0 if self.final_init_scale is None else self.final_init_scale
            x = nn.Dense(self.out, kernel_init=scaled_init(scale))(x)
        return x


class VectorTransformer(nn.Module):
    """Transformer on a vector input (appendix C, "Transformers").

    ``x -> Dense(T_r) -> reshape (T_l, T_k)`` (so ``T_r = T_l * T_k``), then ``T_n`` pre-LN
    blocks ``h <- h + MHA_4(LN(h))``, ``h <- h + MLP_{T_m}(LN(h))``, then flatten (the
    concatenation of the ``T_l`` tokens) and ``Dense(out)``. The paper's sizes are
    ``(T_r, T_l, T_k, T_n, T_m) = (2048, 16, 128, 4, 128)`` (3M) and ``(2048, 8, 256, 10, 1024)``.
    """

    dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128)
    out: int | None = None
    num_heads: int = 4
    final_init_scale: float | None = None

    @nn.compact
    def __call__(self, x: jnp.ndarray) -> jnp.ndarray:
        t_r, t_l, t_k, t_n, t_m = self.dims
        if t_r != t_l * t_k:
            raise ValueError(f"VectorTransformer: T_r={t_r} must equal T_l * T_k = {t_l * t_k}")
        h = nn.Dense(t_r, kernel_init=default_init)(x)
        h = h.reshape(*h.shape[:-1], t_l, t_k)
        for _ in range(t_n):
            y = nn.LayerNorm()(h)
            y = nn.MultiHeadDotProductAttention(
                num_heads=self.num_heads, kernel_init=default_init, deterministic=True
            )(y, y)
            h = h + y
            y = nn.LayerNorm()(h)
            y = nn.Dense(t_m, kernel_init=default_init)(y)
            y = nn.Dense(t_k, kernel_init=default_init)(nn.gelu(y))
            h = h + y
        h = nn.LayerNorm()(h).reshape(*h.shape[:-2], t_l * t_k)
        if self.out is not None:
            scale = 1.0 if self.final_init_scale is None else self.final_init_scale
            h = nn.Dense(self.out, kernel_init=scaled_init(scale))(h)
        return h


TRUNKS = ("mlp", "resmlp", "transformer")


def make_trunk(
    kind: str,
    hidden: Sequence[int],
    out: int | None = None,
    transformer_dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128),
    final_init_scale: float | None = None,
) -> nn.Module:
    """The network named ``kind`` (``mlp``, ``resmlp`` or ``transformer``) with output ``out``."""
    if kind == "mlp":
        return MLP(hidden=tuple(hidden), out=out, final_init_scale=final_init_scale)
    if kind == "resmlp":
        return ResMLP(hidden=tuple(hidden), out=out, final_init_scale=final_init_scale)
    if kind == "transformer":
        return VectorTransformer(dims=tuple(transformer_dims), out=out,
                                 final_init_scale=final_init_scale)
    raise ValueError(f"unknown network '{kind}'; known: {', '.join(TRUNKS)}")


# --------------------------------------------------------------------------------------------
# Ensembles with vmapped parameters.
# --------------------------------------------------------------------------------------------


def ensemble(module_cls: type[nn.Module], num: int) -> type[nn.Module]:
    """``module_cls`` with ``num`` independent copies of its parameters, run by ``nn.vmap``.

    The parameters get a leading axis of size ``num`` (independently initialised), the inputs
    are shared, and the outputs get a leading ensemble axis: ``[num, ...]``.
    """
    return nn.vmap(
        module_cls,
        variable_axes={"params": 0},
        split_rngs={"params": True},
        in_axes=None,
        out_axes=0,
        axis_size=num,
    )


class GCValue(nn.Module):
    """Goal-conditioned value ``V(s, g)`` or critic ``Q(s, a, g)`` (a for actions or subgoals).

    The inputs are concatenated, ``[s, g, a]``, and fed to the trunk with a scalar head.
    With ``num_ensembles > 1`` the output is ``[num_ensembles, batch...]`` (vmapped
    parameters); otherwise ``[batch...]``. For BCE value losses the output is a logit.
    """

    hidden: Sequence[int]
    num_ensembles: int = 1
    network: str = "mlp"
    transformer_dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128)

    @nn.compact
    def __call__(self, observations, goals=None, actions=None):
        inputs = [observations]
        if goals is not None:
            inputs.append(goals)
        if actions is not None:
            inputs.append(actions)
        x = jnp.concatenate(inputs, axis=-1)
        if self.num_ensembles > 1:
            net = ensemble(_Trunk, self.num_ensembles)(
                self.network, tuple(self.hidden), 1, self.transformer_dims
            )
        else:
            net = _Trunk(self.network, tuple(self.hidden), 1, self.transformer_dims)
        return net(x)[..., 0]


class _Trunk(nn.Module):
    kind: str
    hidden: tuple
    out: int | None
    transformer_dims: tuple = (2048, 16, 128, 4, 128)
    final_init_scale: float | None = None

    @nn.compact
    def __call__(self, x):
        return make_trunk(self.kind, self.hidden, self.out, self.transformer_dims,
                          self.final_init_scale)(x)


class BilinearCritic(nn.Module):
    """CRL's inner-product critic ``f(s, a, g) = psi_1(s, a)^T psi_2(g) / sqrt(k)``.

    Paper appendix D (CRL), ``k = latent_dim``; the ``1 / sqrt(k)`` keeps logits O(1) at init,
    as in the reference code. With ``num_ensembles > 1`` every output gets a leading ensemble
    axis. Returns ``(f, psi_1, psi_2)``.
    """

    hidden: Sequence[int]
    latent_dim: int = 1024
    num_ensembles: int = 2

    @nn.compact
    def __call__(self, observations, goals, actions):
        make = (
            ensemble(_Trunk, self.num_ensembles) if self.num_ensembles > 1 else _Trunk
        )
        phi = make("mlp", tuple(self.hidden), self.latent_dim, name="psi_1")(
            jnp.concatenate([observations, actions], axis=-1)
        )
        psi = make("mlp", tuple(self.hidden), self.latent_dim, name="psi_2")(goals)
        f = (phi * psi).sum(-1) / jnp.sqrt(self.latent_dim)
        return f, phi, psi


# --------------------------------------------------------------------------------------------
# Actors.
# --------------------------------------------------------------------------------------------


class GaussianActor(nn.Module):
    """Goal-conditioned Gaussian actor ``pi(a | s, g) = N(mu(s, g), diag(sigma^2))``.

    docs/agents.md: a trunk (``[Dense, GELU, LayerNorm] * L``), then a Dense mean
    head with final-layer init scale ``final_init_scale`` (0.01). ``log sigma`` is either
    constant 0 (``const_std``, IQL/CRL/HIQL), a free parameter vector, or a second Dense head
    (``state_dependent_std``, SAC+BC); it is clipped to ``[log_std_min, log_std_max]``.
    Returns ``(mean, log_std)``; squashing (``tanh``) is up to the caller (see
    :func:`hr.losses.tanh_gaussian_sample`).
    """

    hidden: Sequence[int]
    action_dim: int
    state_dependent_std: bool = False
    const_std: bool = True
    final_init_scale: float = 0.01
    log_std_min: float = -5.0
    log_std_max: float = 2.0
    network: str = "mlp"
    transformer_dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128)

    @nn.compact
    def __call__(self, observations, goals=None):
        x = observations if goals is None else jnp.concatenate([observations, goals], axis=-1)
        h = make_trunk(self.network, self.hidden, None, self.transformer_dims)(x)
        mean = nn.Dense(self.action_dim, kernel_init=scaled_init(self.final_init_scale))(h)
        if self.state_dependent_std:
            log_std = nn.Dense(self.action_dim, kernel_init=scaled_init(self.final_init_scale))(h)
        elif self.const_std:
            log_std = jnp.zeros_like(mean)
        else:
            log_std = jnp.broadcast_to(
                self.param("log_stds", nn.initializers.zeros, (self.action_dim,)), mean.shape
            )
        return mean, jnp.clip(log_std, self.log_std_min, self.log_std_max)


class VectorField(nn.Module):
    """Flow vector field ``v(t, s, x, g)`` (or a one-step policy ``mu(s, z, g)`` without ``t``).

    Inputs concatenated as ``[s, g, x, t]``; an MLP with a linear head of size ``out_dim``.
    Used for flow BC (appendix D, eq. flow BC), FQL's BC flow and one-step policy, and the
    high-level (subgoal) and low-level flows of HFBC / SHARSA / double SHARSA.
    """

    hidden: Sequence[int]
    out_dim: int
    network: str = "mlp"
    transformer_dims: tuple[int, int, int, int, int] = (2048, 16, 128, 4, 128)

    @nn.compact
    def __call__(self, observations, goals, x, times=None):
        inputs = [observations]
        if goals is not None:
            inputs.append(goals)
        inputs.append(x)
        if times is not None:
            inputs.append(times)
        return make_trunk(self.network, self.hidden, self.out_dim, self.transformer_dims)(
            jnp.concatenate(inputs, axis=-1)
        )


class GoalRep(nn.Module):
    """HIQL's subgoal representation ``psi([s; g])``: an MLP to ``rep_dim``, length-normalised
    to norm ``sqrt(rep_dim)`` (appendix D, HIQL: ``V(s, g) = V~(s, psi(s, g))``)."""

    hidden: Sequence[int]
    rep_dim: int = 128

    @nn.compact
    def __call__(self, observations, goals):
        z = MLP(hidden=tuple(self.hidden), out=self.rep_dim)(
            jnp.concatenate([observations, goals], axis=-1)
        )
        return length_normalize(z)


def length_normalize(z: jnp.ndarray) -> jnp.ndarray:
    """``z / ||z|| * sqrt(dim)``."""
    return z / jnp.linalg.norm(z, axis=-1, keepdims=True) * jnp.sqrt(z.shape[-1])


class LogParam(nn.Module):
    """A positive scalar ``exp(log_value)`` (SAC's entropy coefficient ``lambda``). Its
    parameter is a strongly typed float32: a weakly typed one (what ``jnp.log`` of a Python
    float gives) comes out of the first update strongly typed, and the jitted training chunk
    then compiled again for the new input type."""

    init_value: float = 1.0

    @nn.compact
    def __call__(self):
        log_value = self.param("log_value",
                               lambda _: jnp.full((), jnp.log(self.init_value), dtype=jnp.float32))
        return jnp.exp(log_value)


class RepValue(nn.Module):
    """HIQL's value ``V(s, g) = V~(s, psi(s, g))`` (appendix D, HIQL): the representation
    ``psi`` (:class:`GoalRep`) is part of the value network, shared by the ``num_ensembles``
    heads ``V~`` (vmapped). ``represent(s, g)`` gives ``psi(s, g)`` alone."""

    hidden: Sequence[int]
    rep_dim: int = 128
    num_ensembles: int = 2

    def setup(self):
        self.rep = GoalRep(tuple(self.hidden), self.rep_dim)
        self.heads = ensemble(_Trunk, self.num_ensembles)("mlp", tuple(self.hidden), 1)

    def __call__(self, observations, goals):
        z = self.rep(observations, goals)
        return self.heads(jnp.concatenate([observations, z], axis=-1))[..., 0]

    def represent(self, observations, goals):
        return self.rep(observations, goals)
