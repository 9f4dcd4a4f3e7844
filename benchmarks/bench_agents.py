"""Update steps per second of every agent (issue 4): the fused loop against the common loop.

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
from hr.agents import AGENTS, OFFLINE_AGENTS, agent_config  # noqa: E402
from hr.train import make_chunk, make_sampler, sampling_config  # noqa: E402

# puzzle-4x5 widths: observations 99, button-state goals 20, actions 5
OBS, GOAL, ACT = 99, 20, 5


def matmul_flops_per_second(n: int = 2048, reps: int = 10) -> float:
    a = jax.random.normal(jax.random.PRNGKey(0), (n, n))
    b = jax.random.normal(jax.random.PRNGKey(1), (n, n))
    f = jax.jit(lambda a, b: a @ b)
    f(a, b).block_until_ready()
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for _ in range(reps):
            out = f(a, b)
        out.block_until_ready()
        best = min(best, (time.perf_counter() - t) / reps)
    return 2 * n**3 / best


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


def bench_agent(name, width, batch, arrays, ds, steps, key, trials=3):
    cls = AGENTS[name]
    cfg = agent_config(name, "puzzle-4x5", actor_hidden=(width,) * 4, value_hidden=(width,) * 4)
    sample = make_sampler(cls, cfg, batch)
    agent = cls.create(key, jax.jit(sample)(key, ds), cfg)

    # Fused: compile on a 1-step call (the trip count is traced).
    chunk = make_chunk(sample)
    t = time.perf_counter()
    fused_agent = chunk(agent, ds, key, jnp.int32(0), jnp.int32(1))[0]
    jax.block_until_ready(fused_agent)
    compile_s = time.perf_counter() - t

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
    done = 1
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
            r = bench_agent(name, width, width, arrays, ds, steps, key, args.trials)
            r["fraction_of_matmul_peak"] = (
                r["flops_per_step"] * r["fused_steps_per_s"] / peak if r["flops_per_step"] else None)
            rows.append(r)
            print(f"{name:8s} [{width}]*4 b{width}: fused {r['fused_steps_per_s']:.2f}/s, "
                  f"per-step {r['per_step_steps_per_s']:.2f}/s (x{r['speedup']:.2f}), "
                  f"{(r['flops_per_step'] or 0) / 1e9:.2f} GFLOP/step, "
                  f"{100 * (r['fraction_of_matmul_peak'] or 0):.0f}% of matmul peak", flush=True)

    lines = [
        "# Agent update speed (issue 4)",
        "",
        "Fused: `K` steps per jitted call with on-device sampling (`hr.train.make_chunk`). "
        "Per-step: host NumPy sampler + `device_put` + jitted `update` per step (the common "
        "loop). Same config (puzzle-4x5 paper settings, widths as listed), same data "
        f"({args.episodes} episodes x 1001 rows, puzzle-4x5 widths), same process. "
        f"Dense matmul throughput measured here: {peak / 1e9:.1f} GFLOP/s (2048x2048 float32).",
        "",
        "| agent | network / batch | fused steps/s | per-step steps/s | ratio (medians) "
        "| ratio (best of each) | GFLOP/step | % of matmul peak |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r['agent']} | [{r['width']}]*4 / {r['batch']} | {r['fused_steps_per_s']:.2f} "
            f"| {r['per_step_steps_per_s']:.2f} | {r['speedup']:.2f} | {r['speedup_best']:.2f} "
            f"| {(r['flops_per_step'] or 0) / 1e9:.2f} "
            f"| {100 * (r['fraction_of_matmul_peak'] or 0):.0f} |")
    lines += ["", f"Each loop timed {args.trials} times, alternating with the other (the machine "
              "is shared and its load drifts); the table gives medians. Steps per timing: "
              f"{args.steps_256} at width 256, {args.steps_1024} at width 1024, after compiling."]
    _record.write("agents", {"rows": rows, "matmul_flops_per_s": peak, "args": vars(args)},
                  "\n".join(lines))


if __name__ == "__main__":
    main()
