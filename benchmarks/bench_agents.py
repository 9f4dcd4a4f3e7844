"""Update steps per second of every agent: the fused loop against the common loop.

fused:    ``hr.train.make_chunk``: ``K`` steps per jitted call, each sampling its batch on the
          device (``hr.sampling``) and updating the agent;
per-step: the usual loop: a NumPy goal-relabelling sampler on the host (the data layer's
          benchmark sampler, the reference code's way), ``jax.device_put`` of the batch, then
          a jitted ``agent.update`` per step.

Same agent config, same dataset arrays, same process. Also the FLOPs of one step (XLA's cost
analysis of the compiled update) and the fraction of the machine's
measured dense matmul throughput that the fused loop reaches. Sizes: ``[256] * 4`` with batch
256 and the paper's ``[1024] * 4`` with batch 1024 (a step there takes about half a second
on 2 CPU cores, so few steps are timed). Writes ``results/benchmarks/agents.{json,md}``.

    python benchmarks/bench_agents.py [--agents sharsa,sacbc] [--sizes 256,1024]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402
from bench_sampling import HostSampler, make_arrays  # noqa: E402

from hr import data  # noqa: E402
from hr.methods import AGENTS, OFFLINE_AGENTS, agent_config  # noqa: E402
from hr.train import make_chunk, make_sampler, sampling_config  # noqa: E402

# puzzle-4x5 widths: observations 99, button-state goals 20, actions 5
OBS, GOAL, ACT = 99, 20, 5


def matmul_flops_per_second(n: int = 2048, reps: int = 10) -> float:
    """Dense matmul throughput: the best of a plain ``n x n`` matmul and of the gradient of a
    4-layer ``1024``-wide GELU chain at batch 1024 (dense matmuls only, FLOPs counted by hand:
    3 x 4 x 2 x 1024^3). XLA on the CPU runs the second faster than the first, so a plain
    matmul alone would understate what the machine does and give fractions above 100%."""

    def best_time(f, *args, reps=reps):
        jax.block_until_ready(f(*args))
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter()
            for _ in range(reps):
                out = f(*args)
            jax.block_until_ready(out)
            best = min(best, (time.perf_counter() - t) / reps)
        return best

    a = jax.random.normal(jax.random.PRNGKey(0), (n, n))
    b = jax.random.normal(jax.random.PRNGKey(1), (n, n))
    plain = 2 * n**3 / best_time(jax.jit(lambda a, b: a @ b), a, b)

    m = 1024
    ws = [0.03 * jax.random.normal(jax.random.PRNGKey(2 + i), (m, m)) for i in range(4)]
    x = jax.random.normal(jax.random.PRNGKey(9), (m, m))

    def chain(ws, x):
        for w in ws:
            x = jax.nn.gelu(x @ w)
        return (x**2).mean()

    grad = 3 * 4 * 2 * m**3 / best_time(jax.jit(jax.grad(chain)), ws, x, reps=3)
    return max(plain, grad)


def _flops(compiled) -> float | None:
    cost = compiled.cost_analysis()
    if isinstance(cost, list | tuple):
        cost = cost[0] if cost else {}
    return float(cost.get("flops", 0.0)) or None


class _HostBatches:
    """Host NumPy batches with the keys the agent needs."""

    def __init__(self, arrays, cfg, hierarchical: bool, batch: int):
        self.host = HostSampler(arrays, sampling_config(cfg))
        self.hierarchical, self.batch, self.a = hierarchical, batch, arrays

    def __call__(self):
        if not self.hierarchical:
            return self.host.flat(self.batch)[0]
        b = self.host.hierarchical(self.batch)
        # HIQL also reads s_{h+n} (same cost as the sampler's other gathers).
        b["high_actor_next_observations"] = b["high_value_next_observations"]
        return b


def bench_agent(name, width, batch, arrays, ds, steps, key, trials=3, warmup=100):
    cls = AGENTS[name]
    cfg = agent_config(name, "puzzle-4x5", actor_hidden=(width,) * 4, value_hidden=(width,) * 4)
    sample = make_sampler(cls, cfg, batch)
    agent = cls.create(key, jax.jit(sample)(key, ds), cfg)

    # Fused: compile on a 1-step call (the trip count is traced), then warm up: the first
    # tens of steps of some agents (SAC+BC) run several times slower on CPU in any loop, so
    # both loops are timed from the same warmed-up agent.
    chunk = make_chunk(sample)
    t = time.perf_counter()
    agent = chunk(agent, ds, key, jnp.int32(0), jnp.int32(1))[0]
    jax.block_until_ready(agent)
    compile_s = time.perf_counter() - t
    agent = chunk(agent, ds, key, jnp.int32(1), jnp.int32(warmup))[0]
    jax.block_until_ready(agent)
    fused_agent = agent

    # Per step: host NumPy sampling + transfer + jitted update. The compiled update also
    # gives the FLOPs of a step (XLA's cost analysis; the sampler's gathers add ~none).
    host = _HostBatches(arrays, cfg, cls.HIERARCHICAL, batch)
    np.random.seed(0)
    first = jax.device_put(host())
    update = jax.jit(lambda a, b: a.update(b)).lower(agent, first).compile()
    flops = _flops(update)
    host_agent, info = update(agent, first)
    jax.block_until_ready(info)

    # Alternate the two loops `trials` times (the machine is shared: its load drifts).
    fused, per_step = [], []
    done = 1 + warmup
    for _ in range(trials):
        t = time.perf_counter()
        fused_agent = chunk(fused_agent, ds, key, jnp.int32(done), jnp.int32(steps))[0]
        jax.block_until_ready(fused_agent)
        fused.append(steps / (time.perf_counter() - t))
        done += steps
        t = time.perf_counter()
        for _ in range(steps):
            host_agent, info = update(host_agent, jax.device_put(host()))
        jax.block_until_ready((host_agent, info))
        per_step.append(steps / (time.perf_counter() - t))
    fused_med, per_med = float(np.median(fused)), float(np.median(per_step))
    return dict(agent=name, width=width, batch=batch, steps=steps, trials=trials,
                fused_steps_per_s=fused_med, per_step_steps_per_s=per_med,
                speedup=fused_med / per_med, fused_trials=fused, per_step_trials=per_step,
                speedup_best=max(fused) / max(per_step), flops_per_step=flops,
                compile_s=compile_s)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", default=",".join(OFFLINE_AGENTS))
    p.add_argument("--sizes", default="256,1024", help="widths; batch = width")
    p.add_argument("--episodes", type=int, default=200, help="episodes of 1001 rows")
    p.add_argument("--steps-256", type=int, default=40)
    p.add_argument("--steps-1024", type=int, default=4)
    p.add_argument("--trials", type=int, default=3, help="alternating trials of each loop")
    p.add_argument("--warmup", type=int, default=100, help="steps before timing (width 256)")
    p.add_argument("--warmup-1024", type=int, default=10, help="steps before timing (width 1024)")
    p.add_argument("--name", default="agents", help="record name under results/benchmarks/")
    args = p.parse_args(argv)

    arrays = make_arrays(args.episodes, 1001, OBS, GOAL, ACT)
    ds = data.to_device(arrays)
    peak = matmul_flops_per_second()
    print(f"dense matmul: {peak / 1e9:.1f} GFLOP/s", flush=True)
    rows = []
    key = jax.random.PRNGKey(0)
    for width in (int(w) for w in args.sizes.split(",")):
        steps = args.steps_1024 if width >= 1024 else args.steps_256
        for name in args.agents.split(","):
            peak = max(peak, matmul_flops_per_second())  # the machine is shared: best seen
            r = bench_agent(name, width, width, arrays, ds, steps, key, args.trials,
                            args.warmup_1024 if width >= 1024 else args.warmup)
            rows.append(r)
            print(f"{name:8s} [{width}]*4 b{width}: fused {r['fused_steps_per_s']:.2f}/s, "
                  f"per-step {r['per_step_steps_per_s']:.2f}/s (x{r['speedup']:.2f}), "
                  f"{(r['flops_per_step'] or 0) / 1e9:.2f} GFLOP/step, "
                  f"{(r['flops_per_step'] or 0) * r['fused_steps_per_s'] / 1e9:.1f} GFLOP/s "
                  f"(matmul so far {peak / 1e9:.1f})", flush=True)

    for r in rows:
        r["fused_flops_per_s"] = r["flops_per_step"] * r["fused_steps_per_s"] if r["flops_per_step"] else None
        # Against the best dense rate measured over the whole run: a measured reference, not the
        # hardware's peak, so on a shared machine it can exceed 1 (the table prints rates only).
        r["fraction_of_dense_reference"] = r["fused_flops_per_s"] / peak if r["fused_flops_per_s"] else None
    lines = [
        "# Agent update speed",
        "",
        "Fused: `K` steps per jitted call with on-device sampling (`hr.train.make_chunk`). "
        "Per-step: host NumPy sampler + `device_put` + jitted `update` per step (the common "
        "loop). Same config (puzzle-4x5 paper settings, widths as listed), same data "
        f"({args.episodes} episodes x 1001 rows, puzzle-4x5 widths), same process. "
        f"Dense reference rate: {peak / 1e9:.1f} GFLOP/s (float32; the best of a 2048x2048 "
        "matmul and a [1024]*4 forward+backward chain, measured before every agent: "
        "`matmul_flops_per_second`; a measured rate, not the hardware's peak). "
        "`fused GFLOP/s` is GFLOP/step x fused steps/s. Both loops start from the "
        f"same agent after {args.warmup} (width 256) / {args.warmup_1024} (width 1024) warm-up "
        "steps.",
        "",
        "| agent | network / batch | fused steps/s | per-step steps/s | ratio (medians) "
        "| ratio (best of each) | GFLOP/step | fused GFLOP/s |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['agent']} | [{r['width']}]*4 / {r['batch']} | {r['fused_steps_per_s']:.2f} "
            f"| {r['per_step_steps_per_s']:.2f} | {r['speedup']:.2f} | {r['speedup_best']:.2f} "
            f"| {(r['flops_per_step'] or 0) / 1e9:.2f} "
            f"| {(r['fused_flops_per_s'] or 0) / 1e9:.1f} |")
    lines += ["", f"Each loop timed {args.trials} times, alternating with the other (the machine "
              "is shared and its load drifts); the table gives medians. Steps per timing: "
              f"{args.steps_256} at width 256, {args.steps_1024} at width 1024, after compiling."]
    _record.write(args.name, {"rows": rows, "matmul_flops_per_s": peak, "args": vars(args)},
                  "\n".join(lines))


if __name__ == "__main__":
    main()
