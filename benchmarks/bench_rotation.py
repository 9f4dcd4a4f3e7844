"""Shard rotation stall: the training loop's wait at a shard swap.

A jitted update (flat goal-conditioned batch from ``hr.sampling`` + an MLP regression step)
runs over ``--swaps`` shard swaps, every ``--interval`` steps. ``hr.data.ShardRotator``
prepares the next shard (read, validate, oracle reps, compact form, copy to the device) in a
background thread; the stall is the time ``maybe_swap`` takes at a swap step. For comparison,
the same loop with a synchronous swap (prepare on the training thread at the swap).

Reported: stall per swap, total stall as a fraction of the steps' time (target < 1%), and the
step time while the background thread is busy versus idle (on a CPU-only machine the
prefetch competes with training for the same cores).

Writes ``results/benchmarks/rotation.{json,md}``.

    python benchmarks/bench_rotation.py [--episodes 100 --interval 500 --swaps 4]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402

from hr import data, sampling  # noqa: E402
from hr.networks import MLP  # noqa: E402
from hr.tasks import Task  # noqa: E402

TASK = Task.parse("cube-double-play-oraclerep-v0")  # widths: obs 37, action 5, qpos 28, qvel 26


def write_shards(folder: Path, k: int, episodes: int, length: int):
    rng = np.random.default_rng(0)
    n = episodes * length
    term = np.zeros(n, bool)
    term[length - 1 :: length] = True
    for i in range(k):
        # Random walks compress about as well as real trajectories (white noise would not).
        walk = lambda d: np.cumsum(rng.normal(scale=0.01, size=(n, d)), 0).astype(np.float32)  # noqa: E731
        np.savez_compressed(folder / f"synthetic-{i:04d}.npz", observations=walk(37),
                            actions=np.clip(walk(5), -1, 1), terminals=term, qpos=walk(28),
                            qvel=walk(26))


def make_update(batch_size, width):
    cfg = sampling.SamplingConfig(discount=0.99)
    net = MLP([width, width], out=5)
    opt = optax.adam(3e-4)

    @jax.jit
    def update(params, opt_state, key, ds):
        batch = sampling.sample_flat(key, ds, cfg, batch_size)
        x = jnp.concatenate([batch["observations"], batch["actor_goals"]], -1)

        def loss(p):
            return jnp.mean((net.apply(p, x) - batch["actions"]) ** 2)

        val, grads = jax.value_and_grad(loss)(params)
        updates, opt_state = opt.update(grads, opt_state, params)
        return optax.apply_updates(params, updates), opt_state, val

    params = net.init(jax.random.key(0), jnp.zeros((1, 37 + 6)))
    return update, params, opt.init(params)


def run(paths, args, background: bool):
    update, params, opt_state = make_update(args.batch, args.width)
    prepare = lambda p: data.to_device(data.load_shard(p, TASK))  # noqa: E731
    if background:
        rot = data.ShardRotator(paths, TASK, args.interval)
        get = rot.maybe_swap
    else:
        state = {"i": 0, "ds": prepare(paths[0])}

        def get(step):
            if step and step % args.interval == 0:
                state["i"] = (state["i"] + 1) % len(paths)
                state["ds"] = prepare(paths[state["i"]])
            return state["ds"]

    ds = get(0)
    key = jax.random.key(1)
    params, opt_state, loss = update(params, opt_state, key, ds)  # compile
    jax.block_until_ready(loss)
    steps = args.interval * args.swaps + args.interval // 2
    step_s, stall_s, busy = [], [], []
    t_loop = time.perf_counter()
    for step in range(steps):
        t0 = time.perf_counter()
        ds = get(step)
        t1 = time.perf_counter()
        key, sub = jax.random.split(key)
        params, opt_state, loss = update(params, opt_state, sub, ds)
        jax.block_until_ready(loss)
        t2 = time.perf_counter()
        if step and step % args.interval == 0:
            stall_s.append(t1 - t0)
        step_s.append(t2 - t1)
        busy.append(bool(background and rot._next is not None and not rot._next.done()))
    total = time.perf_counter() - t_loop
    if background:
        rot.close()
    step_s = np.array(step_s)
    busy = np.array(busy)
    return {
        "steps": steps, "swaps": len(stall_s), "loop_seconds": total,
        "median_step_ms": 1e3 * float(np.median(step_s)),
        "stall_ms_per_swap": [1e3 * s for s in stall_s],
        "median_stall_ms": 1e3 * statistics.median(stall_s),
        "max_stall_ms": 1e3 * max(stall_s),
        "stall_fraction_of_step_time": float(sum(stall_s) / step_s.sum()),
        "median_step_ms_while_prefetching": (1e3 * float(np.median(step_s[busy]))
                                             if busy.any() else None),
        "median_step_ms_while_idle": 1e3 * float(np.median(step_s[~busy])),
        "steps_while_prefetching": int(busy.sum()),
        # Extra time the steps took while the prefetch thread shared the cores with them.
        "prefetch_contention_fraction": (float(np.sum(step_s[busy] - np.median(step_s[~busy]))
                                               / step_s.sum()) if busy.any() else 0.0),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=100, help="episodes per synthetic shard")
    ap.add_argument("--length", type=int, default=1001)
    ap.add_argument("--shards", type=int, default=3)
    ap.add_argument("--interval", type=int, default=500)
    ap.add_argument("--swaps", type=int, default=4)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--width", type=int, default=256)
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="hr-bench-rot-"))
    try:
        write_shards(tmp, args.shards, args.episodes, args.length)
        paths = data.shard_paths(tmp)
        data.load_shard(paths[0], TASK)  # warm the env-dims cache outside the timings
        t = time.perf_counter()
        data.to_device(data.load_shard(paths[0], TASK))
        prepare_s = time.perf_counter() - t
        bg = run(paths, args, background=True)
        sync = run(paths, args, background=False)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    rows = args.episodes * args.length
    md = "\n".join([
        "# Shard rotation benchmark", "",
        f"{args.shards} synthetic shards of {args.episodes} x {args.length} = {rows} rows "
        f"({TASK.dataset_name} widths); preparing one takes {prepare_s:.2f} s on the training thread. "
        f"Update: flat batch {args.batch} + MLP [{args.width}, {args.width}] Adam step; a swap "
        f"every {args.interval} steps, {bg['swaps']} swaps.", "",
        "| swap | median step (ms) | stall per swap, median / max (ms) | "
        "total stall / steps' time (target < 1%) |",
        "| --- | ---: | ---: | ---: |",
        f"| background thread (ShardRotator) | {bg['median_step_ms']:.2f} | "
        f"{bg['median_stall_ms']:.3f} / {bg['max_stall_ms']:.3f} | "
        f"{100 * bg['stall_fraction_of_step_time']:.3f}% |",
        f"| synchronous (for comparison) | {sync['median_step_ms']:.2f} | "
        f"{sync['median_stall_ms']:.1f} / {sync['max_stall_ms']:.1f} | "
        f"{100 * sync['stall_fraction_of_step_time']:.2f}% |",
        "",
        f"While the background thread prepares a shard ({bg['steps_while_prefetching']} steps) "
        f"the median step takes {bg['median_step_ms_while_prefetching'] or float('nan'):.2f} ms "
        f"against {bg['median_step_ms_while_idle']:.2f} ms otherwise: "
        f"{100 * bg['prefetch_contention_fraction']:.1f}% of the steps' time. On a CPU-only "
        "machine the prefetch competes with the update for the same cores; on a GPU it uses "
        "host cores the update does not need, and only the swap itself (above) remains.",
    ])
    print(md)
    print("wrote", *_record.write("rotation", {"background": bg, "synchronous": sync,
                                               "prepare_seconds": prepare_s,
                                               "args": vars(args)}, md))


if __name__ == "__main__":
    main()
