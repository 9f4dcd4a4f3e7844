"""Evaluation episodes per second: lockstep batched evaluation against one episode
at a time.

batched:    ``hr.evaluation.evaluate``: every episode of every goal in lockstep, one batched
            policy call per environment step; environments in this process, and in 2 worker
            processes;
sequential: ``hr.evaluation.evaluate_sequential``: one episode after the other, one policy
            call per step (the reference code's loop).

Same agents (SAC+BC and SHARSA at ``[256] * 4``, untrained: every episode runs to the
horizon, so both sides step the same number of times), same seeds and keys; the successes
are checked equal. Writes ``results/benchmarks/eval.{json,md}``.

    python benchmarks/bench_eval.py [--env cube-single-play-oraclerep-v0 --episodes 3]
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

from hr.envs.ogbench_envs import env_dims, episode_length  # noqa: E402
from hr.evaluation import VecEnv, agent_policy, evaluate, evaluate_sequential  # noqa: E402
from hr.methods import AGENTS, agent_config  # noqa: E402
from hr.tasks import Task  # noqa: E402


def make_agent(name, task, width):
    obs_dim, act_dim = env_dims(task)
    from hr.envs.ogbench_envs import make_eval_setup

    goal_dim = len(next(iter(make_eval_setup(task).goals.values())))
    b = 4
    batch = {"observations": jnp.zeros((b, obs_dim)), "actions": jnp.zeros((b, act_dim)),
             "actor_goals": jnp.zeros((b, goal_dim)), "high_actor_goals": jnp.zeros((b, goal_dim))}
    cfg = agent_config(name, task, actor_hidden=(width,) * 4, value_hidden=(width,) * 4)
    return AGENTS[name].create(jax.random.PRNGKey(0), batch, cfg)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="cube-single-play-oraclerep-v0")
    p.add_argument("--agents", default="sacbc,sharsa")
    p.add_argument("--episodes", type=int, default=3, help="episodes per goal")
    p.add_argument("--width", type=int, default=256)
    p.add_argument("--max-steps", type=int, default=None)
    args = p.parse_args(argv)
    task = Task.parse(args.env)

    horizon = episode_length(task) if args.max_steps is None else args.max_steps
    rows = []
    for name in args.agents.split(","):
        policy = agent_policy(make_agent(name, task, args.width), temperature=0.0)
        key = jax.random.PRNGKey(1)
        kw = dict(episodes=args.episodes, seed=0, max_steps=args.max_steps)
        # compile both batch shapes first (1 row; all episodes of the round)
        evaluate_sequential(policy, task, key, episodes=1, max_steps=2)
        evaluate(policy, task, key, episodes=args.episodes, max_steps=2)
        seq = evaluate_sequential(policy, task, key, **kw)
        bat = evaluate(policy, task, key, **kw)
        # Workers are started once per run (hr.train reuses them across rounds): time their
        # start-up apart from the round.
        t = time.perf_counter()
        venv = VecEnv(task, len(seq.task_ids) * args.episodes, workers=2)
        venv.reset(np.zeros(venv.num_envs, int), np.repeat(seq.task_ids, args.episodes))
        startup = time.perf_counter() - t
        try:
            wrk = evaluate(policy, task, key, venv=venv, **kw)
        finally:
            venv.close()
        same = bool(np.array_equal(seq.success, bat.success)
                    and np.array_equal(seq.success, wrk.success))
        row = dict(agent=name, episodes=int(seq.success.size), env_steps=seq.env_steps,
                   sequential_eps=seq.episodes_per_second, batched_eps=bat.episodes_per_second,
                   workers2_eps=wrk.episodes_per_second,
                   batched_speedup=bat.episodes_per_second / seq.episodes_per_second,
                   workers2_speedup=wrk.episodes_per_second / seq.episodes_per_second,
                   same_successes=same, workers2_startup_s=startup,
                   seconds=dict(sequential=seq.wall_seconds, batched=bat.wall_seconds,
                                workers2=wrk.wall_seconds))
        rows.append(row)
        print(f"{name}: sequential {row['sequential_eps']:.3f} ep/s, batched "
              f"{row['batched_eps']:.3f} (x{row['batched_speedup']:.1f}), 2 workers "
              f"{row['workers2_eps']:.3f} (x{row['workers2_speedup']:.1f}); same: {same}",
              flush=True)

    lines = [
        "# Evaluation speed",
        "",
        f"`{args.env}`, {args.episodes} episodes per goal, horizon {horizon}, agents at "
        f"[{args.width}]*4 (untrained: every episode runs to the horizon). Sequential: one "
        "episode at a time, one policy call per step. Batched: all episodes in lockstep, one "
        "batched policy call per step (environments in-process, or in 2 worker processes, "
        "started once per run as the training loop does; their start-up time is listed "
        "apart).",
        "",
        "| agent | episodes | sequential ep/s | batched ep/s | ratio | 2 workers ep/s | ratio "
        "| workers start-up s | same successes |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        lines.append(f"| {r['agent']} | {r['episodes']} | {r['sequential_eps']:.3f} "
                     f"| {r['batched_eps']:.3f} | {r['batched_speedup']:.1f} "
                     f"| {r['workers2_eps']:.3f} | {r['workers2_speedup']:.1f} "
                     f"| {r['workers2_startup_s']:.1f} | {r['same_successes']} |")
    _record.write("eval", {"rows": rows, "args": vars(args), "horizon": horizon},
                  "\n".join(lines))


if __name__ == "__main__":
    main()
