"""Batch sampling speed: hr's on-device sampler inside ``jit`` against the usual host
NumPy sampler followed by a transfer to the device.

device: ``jax.jit(hr.sampling.sample_flat / sample_hierarchical)``, one call per batch, and
        ``lax.scan`` over 100 batches in one call (how the training loop fuses steps);
host:   the same relabelling in NumPy (the reference code's way: ``np.random``, ``searchsorted``
        for final(i), fancy indexing), then ``jax.device_put`` of the batch.

Same dataset (one shard's shape: 1000 episodes of 1001 rows, cube-double widths), same batch
size, same process; trials alternate. Writes ``results/benchmarks/sampling.{json,md}``.

    python benchmarks/bench_sampling.py [--episodes 1000 --batch 1024 --iters 200]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402

from hr import data, sampling  # noqa: E402


class HostSampler:
    """NumPy goal relabelling on the host (docs/goals-and-targets.md), as the reference code does it."""

    def __init__(self, arrays, cfg: sampling.SamplingConfig):
        self.a, self.cfg = arrays, cfg
        self.valid_idx = np.flatnonzero(arrays["valids"] > 0)
        self.terminal_locs = np.flatnonzero(arrays["terminals"] > 0)

    def _goals(self, idx, p_cur, p_traj, discount, geom):
        n = len(idx)
        rand = self.valid_idx[np.random.randint(len(self.valid_idx), size=n)]
        final = self.terminal_locs[np.searchsorted(self.terminal_locs, idx)]
        if geom:
            traj = np.minimum(idx + np.random.geometric(1 - discount, size=n), final)
        else:
            d = np.random.rand(n)
            traj = np.round(np.minimum(idx + 1, final) * d + final * (1 - d)).astype(int)
        if p_cur == 1.0:
            return idx
        g = np.where(np.random.rand(n) < p_traj / (1 - p_cur), traj, rand)
        return np.where(np.random.rand(n) < p_cur, idx, g)

    def flat(self, batch_size):
        c, a = self.cfg, self.a
        idx = self.valid_idx[np.random.randint(len(self.valid_idx), size=batch_size)]
        vg = self._goals(idx, c.value_p_curgoal, c.value_p_trajgoal, c.discount,
                         c.value_geom_sample)
        ag = self._goals(idx, c.actor_p_curgoal, c.actor_p_trajgoal, c.discount,
                         c.actor_geom_sample)
        success = (idx == vg).astype(np.float32)
        batch = {
            "observations": a["observations"][idx], "actions": a["actions"][idx],
            "next_observations": a["observations"][idx + 1],
            "value_goals": a["oracle_reps"][vg], "actor_goals": a["oracle_reps"][ag],
            "rewards": success - float(c.gc_negative), "masks": 1.0 - success,
        }
        return batch, idx, vg, ag

    def hierarchical(self, batch_size):
        c, a = self.cfg, self.a
        batch, idx, vg, ag = self.flat(batch_size)
        final = self.terminal_locs[np.searchsorted(self.terminal_locs, idx)]
        n, g = c.subgoal_steps, c.discount

        def n_step(goal, steps_max):
            steps = np.minimum(steps_max, final - idx)
            off = goal - idx
            reached = (off >= 0) & (off < steps)
            steps = np.where(reached, off, steps)
            return steps, idx + steps, (steps < steps_max).astype(np.float32)

        steps, nxt, succ = n_step(vg, n)
        _, anext, _ = n_step(ag, c.actor_steps)
        lg = self._goals(idx, c.value_p_curgoal, c.value_p_trajgoal, c.low_discount, True)
        ls = (lg == idx).astype(np.float32)
        batch.update(
            high_value_goals=batch["value_goals"], high_value_subgoals=a["oracle_reps"][nxt],
            high_value_next_observations=a["observations"][nxt], high_value_steps=steps,
            high_value_rewards=(g**steps * succ).astype(np.float32), high_value_masks=1 - succ,
            high_actor_goals=batch["actor_goals"], high_actor_targets=a["oracle_reps"][anext],
            low_actor_goals=a["oracle_reps"][np.minimum(idx + c.actor_steps, final)],
            low_value_goals=a["oracle_reps"][lg], low_value_rewards=ls - float(c.gc_negative),
            low_value_masks=1 - ls,
        )
        return batch


def make_arrays(episodes, length, obs_dim, goal_dim, act_dim, seed=0):
    rng = np.random.default_rng(seed)
    n = episodes * length
    term = np.zeros(n, bool)
    term[length - 1 :: length] = True
    t, v = data.compact(term)
    return {
        "observations": rng.normal(size=(n, obs_dim)).astype(np.float32),
        "actions": rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32),
        "oracle_reps": rng.normal(size=(n, goal_dim)).astype(np.float32),
        "terminals": t, "valids": v,
    }


def rate(fn, iters):
    t = time.perf_counter()
    for _ in range(iters):
        out = fn()
    jax.block_until_ready(out)
    return iters / (time.perf_counter() - t)


def bench(kind, ds, cfg, host, args, chunk=100):
    sample = getattr(sampling, f"sample_{kind}")
    dev_fn = jax.jit(sample, static_argnums=(2, 3))
    host_fn = getattr(host, kind)

    @jax.jit
    def scanned(key, ds):
        def body(acc, k):
            b = sample(k, ds, cfg, args.batch)
            return acc + sum(jnp.sum(x) for x in jax.tree_util.tree_leaves(b)), None

        return jax.lax.scan(body, 0.0, jax.random.split(key, chunk))[0]

    keys = iter(jax.random.split(jax.random.key(0), 10**6))
    jax.block_until_ready(dev_fn(next(keys), ds, cfg, args.batch))  # compile
    jax.block_until_ready(scanned(next(keys), ds))
    dev, dev_scan, hst, hst_only = [], [], [], []
    for _ in range(args.trials):
        dev.append(rate(lambda: jax.block_until_ready(dev_fn(next(keys), ds, cfg, args.batch)),
                        args.iters))
        dev_scan.append(chunk * rate(lambda: scanned(next(keys), ds), max(1, args.iters // chunk)))
        hst.append(rate(lambda: jax.block_until_ready(jax.device_put(host_fn(args.batch))),
                        args.iters))
        hst_only.append(rate(lambda: host_fn(args.batch), args.iters))
    r = {
        "device_jit_batches_per_s": statistics.median(dev),
        "device_scan_batches_per_s": statistics.median(dev_scan),
        "host_numpy_plus_transfer_batches_per_s": statistics.median(hst),
        "host_numpy_only_batches_per_s": statistics.median(hst_only),
        "speedup_jit": statistics.median(dev) / statistics.median(hst),
        "speedup_scan": statistics.median(dev_scan) / statistics.median(hst),
        "trials": {"device_jit": dev, "device_scan": dev_scan, "host": hst,
                   "host_only": hst_only},
    }
    print(f"{kind}: device jit {r['device_jit_batches_per_s']:.0f}/s, device scan "
          f"{r['device_scan_batches_per_s']:.0f}/s, host+transfer "
          f"{r['host_numpy_plus_transfer_batches_per_s']:.0f}/s", flush=True)
    return r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--length", type=int, default=1001)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--iters", type=int, default=200)
    ap.add_argument("--trials", type=int, default=3)
    args = ap.parse_args()

    arrays = make_arrays(args.episodes, args.length, obs_dim=37, goal_dim=6, act_dim=5)
    ds = data.to_device(arrays)
    cfg = sampling.SamplingConfig(discount=0.99, subgoal_steps=25)
    host = HostSampler(arrays, cfg)
    results = {kind: bench(kind, ds, cfg, host, args) for kind in ("flat", "hierarchical")}
    dev = jax.devices()[0]
    lines = [
        "# Sampling benchmark", "",
        f"Batches per second, batch {args.batch}, one shard of {args.episodes} x {args.length} "
        f"rows (obs 37, goal 6, action 5), device = {dev.platform} ({dev.device_kind}); "
        f"medians of {args.trials} alternating trials.", "",
        "| batch | device, jit per batch | device, lax.scan x100 | host NumPy + transfer | "
        "speedup (jit / scan) | host NumPy alone |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for kind, r in results.items():
        lines.append(
            f"| {kind} | {r['device_jit_batches_per_s']:.0f} | "
            f"{r['device_scan_batches_per_s']:.0f} | "
            f"{r['host_numpy_plus_transfer_batches_per_s']:.0f} | "
            f"{r['speedup_jit']:.1f}x / {r['speedup_scan']:.1f}x | "
            f"{r['host_numpy_only_batches_per_s']:.0f} |")
    if dev.platform == "cpu":
        lines += ["", "On a CPU-only machine the device is the host, so the 'transfer' is a "
                  "memory copy; on a GPU the host path also pays PCIe and a host round trip."]
    md = "\n".join(lines)
    print(md)
    print("wrote", *_record.write("sampling", {"results": results, "args": vars(args)}, md))


if __name__ == "__main__":
    main()
