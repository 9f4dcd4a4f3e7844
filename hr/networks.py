"""Networks shared by every agent (paper appendix E, semantics.md section 4)."""

from __future__ import annotations

from collections.abc import Sequence

import flax.linen as nn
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
    import jax

    return int(sum(x.size for x in jax.tree_util.tree_leaves(params)))
