"""Gradient steps per second of the toy study's fused loop against a plain per-step loop.

fused:    ``lax.scan`` over K steps inside one ``jit``, ``vmap`` over S seeds (hr.studies.toy_horizon);
per-step: a Python loop calling a jitted single update (sampling included) once per step,
          one seed after the other (the common way).

Same model, same data distribution, same process; trials alternate between the two so that
a busy machine slows both alike. Writes ``results/benchmarks/toy_loop.json``.

    python benchmarks/bench_toy_loop.py [--horizon 256 --width 128 --batch 256 --seeds 4]
"""

from __future__ import annotations

import argparse
import json
import time

import _record
import jax
import numpy as np

from hr.agents.dqn import DQNConfig
from hr.envs import combination_lock as cl
from hr.studies.toy_horizon import Run, init_states, make_chunk_fn


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--horizon", type=int, default=256)
    ap.add_argument("--n-step", type=int, default=16)
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--depth", type=int, default=3)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--chunk", type=int, default=500)
    ap.add_argument("--per-step-steps", type=int, default=300)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--name", default="toy_loop", help="record name under results/benchmarks/")
    args = ap.parse_args()

    lock = cl.make_lock(args.horizon, 0)
    dqn = DQNConfig(n_step=args.n_step, width=args.width, depth=args.depth, batch_size=args.batch)
    members = [Run("n-step DQN", args.n_step, args.horizon, "nstep", args.width, args.depth, dqn.lr, dqn.tau, s)
               for s in range(args.seeds)]

    # Fused: K steps x S seeds per call.
    fused = make_chunk_fn(lock, dqn, "nstep", args.n_step, args.chunk)
    states = init_states(lock, dqn, members)
    keys = jax.random.split(jax.random.key(1), args.seeds)

    # Per-step: one jitted update per Python iteration, one seed at a time.
    @jax.jit
    def update(state, key):
        batch = cl.sample(lock, key, dqn.batch_size, "nstep", dqn.n_step, args.n_step)
        return state.update(batch)

    single = jax.tree_util.tree_map(lambda x: x[0], init_states(lock, dqn, members[:1]))

    def run_fused(states, keys):
        states, loss, _ = fused(states, keys)
        jax.block_until_ready(loss)
        return states

    def run_per_step(state, seeds, steps):
        for _ in range(seeds):
            k = jax.random.key(2)
            for _i in range(steps):
                k, sub = jax.random.split(k)
                state, loss = update(state, sub)
            jax.block_until_ready(loss)
        return state

    states = run_fused(states, keys)                       # compile
    single = run_per_step(single, 1, 2)                    # compile
    fused_rates, step_rates = [], []
    for _ in range(args.trials):
        t = time.perf_counter()
        states = run_fused(states, keys)
        fused_rates.append(args.chunk * args.seeds / (time.perf_counter() - t))
        t = time.perf_counter()
        single = run_per_step(single, 1, args.per_step_steps)
        step_rates.append(args.per_step_steps / (time.perf_counter() - t))

    fused_rate, step_rate = float(np.median(fused_rates)), float(np.median(step_rates))
    record = {
        "benchmark": "toy_loop",
        "what": "gradient steps/s (summed over seeds): fused scan+vmap vs per-step jitted update loop",
        "settings": vars(args),
        "fused_steps_per_s": round(fused_rate, 1),
        "per_step_loop_steps_per_s": round(step_rate, 1),
        "ratio": round(fused_rate / step_rate, 2),
        "trials": {"fused": [round(x, 1) for x in fused_rates], "per_step": [round(x, 1) for x in step_rates]},
    }
    print(json.dumps({k: record[k] for k in ("fused_steps_per_s", "per_step_loop_steps_per_s", "ratio")}))
    md = (
        "# Combination-lock training loop: fused vs per-step\n\n"
        f"n-step DQN, H = {args.horizon}, n = {args.n_step}, MLP [{args.width}] * {args.depth}, "
        f"batch {args.batch}, {args.seeds} seeds.\n\n"
        "| loop | gradient steps / s |\n| --- | --- |\n"
        f"| fused: lax.scan over {args.chunk} steps, vmap over {args.seeds} seeds | {fused_rate:.0f} |\n"
        f"| per-step Python loop over a jitted update, one seed at a time | {step_rate:.0f} |\n\n"
        f"Ratio: **{fused_rate / step_rate:.2f}x** (median of {args.trials} alternating trials).\n"
    )
    _record.write(args.name, record, md)


if __name__ == "__main__":
    main()
