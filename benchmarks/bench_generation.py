"""Play-data generation speed: hr's worker against a plain loop, and 2 workers vs 1.

1. Per worker: transitions per second of ``hr.envs.generate.make_shard`` (the code every
   worker runs: seeded env, oracle, preallocated rows, compressed atomic write) against a plain
   single-process loop over the same oracle as OGBench's own script writes it (lists of rows,
   ``np.array`` at the end, ``savez_compressed``). Both include making the environment and
   writing the files. Trials alternate so a busy machine slows both alike. Target >= 0.95x.
2. Scaling: wall time of ``generate(..., workers=1)`` against ``workers=2`` on the same
   shards (spawned processes, their start-up included). Target >= 1.8x.

Writes ``results/benchmarks/generation.{json,md}``.

    python benchmarks/bench_generation.py [--tasks puzzle-4x4 cube-double --episodes 2]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402

from hr.envs import generate as gen  # noqa: E402
from hr.tasks import Task  # noqa: E402


def plain_loop(task: str, episodes: int, val_episodes: int, length: int, env_seed: int,
               np_seed: int, out: Path):
    """The straightforward loop (OGBench's script, manipulation and navigation branches).

    Seeded and drawing random numbers in the same order as hr's worker, so both make the very
    same trajectories (checked below): the comparison is of the code, not of the episodes.
    """
    import gymnasium
    import ogbench  # noqa: F401
    from ogbench.manipspace.oracles.plan.button_plan import ButtonPlanOracle
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    t0, c0 = time.perf_counter(), time.process_time()
    np.random.seed(np_seed)
    maze = task.startswith("pointmaze")
    if maze:
        env = gymnasium.make(f"{task}-v0", terminate_at_goal=False, max_episode_steps=length)
        m = env.unwrapped.maze_map
        cells, vertices = [], []
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                if m[i, j] == 0:
                    cells.append((i, j))
                    if not ((m[i - 1, j] == 0 and m[i + 1, j] == 0 and m[i, j - 1] == 1
                             and m[i, j + 1] == 1) or (m[i, j - 1] == 0 and m[i, j + 1] == 0
                                                       and m[i - 1, j] == 1 and m[i + 1, j] == 1)):
                        vertices.append((i, j))
    else:
        env = gymnasium.make(f"{task}-v0", terminate_at_goal=False, mode="data_collection",
                             max_episode_steps=length)
        if task.startswith("cube"):
            agents = {"cube": CubePlanOracle(env=env, noise=0.1, noise_smoothing=0.5)}
        else:
            agents = {"button": ButtonPlanOracle(env=env, noise=0.1, noise_smoothing=0.5,
                                                 gripper_always_closed=True)}
    if maze:
        env.reset(seed=env_seed, options=dict(task_info=dict(init_ij=cells[0],
                                                             goal_ij=vertices[0])))
    else:
        env.reset(seed=env_seed)
    dataset = defaultdict(list)
    n_train = 0
    for ep in range(episodes + val_episodes):
        if maze:
            init_ij = cells[np.random.randint(len(cells))]
            goal_ij = vertices[np.random.randint(len(vertices))]
            ob, info = env.reset(options=dict(task_info=dict(init_ij=init_ij, goal_ij=goal_ij)))
        else:
            ob, info = env.reset()
            p_stack = np.random.uniform(0.0, 0.25) if task.startswith("cube") else 0.5
            agent = agents[info["privileged/target_task"]]
            agent.reset(ob, info)
        done = False
        while not done:
            if maze:
                u = env.unwrapped
                sub, _ = u.get_oracle_subgoal(u.get_xy(), u.cur_goal_xy)
                d = sub - u.get_xy()
                action = d / (np.linalg.norm(d) + 1e-6) + np.random.normal(0, 0.2, 2)
            else:
                action = agent.select_action(ob, info)
            action = np.clip(action, -1, 1)
            next_ob, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if maze:
                if info["success"]:
                    env.unwrapped.set_goal(vertices[np.random.randint(len(vertices))])
            elif agent.done:
                agent_ob, agent_info = env.unwrapped.set_new_target(p_stack=p_stack)
                agent = agents[agent_info["privileged/target_task"]]
                agent.reset(agent_ob, agent_info)
            dataset["observations"].append(ob)
            dataset["actions"].append(action)
            dataset["terminals"].append(done)
            dataset["qpos"].append(info["prev_qpos"])
            dataset["qvel"].append(info["prev_qvel"])
            if "prev_button_states" in info:
                dataset["button_states"].append(info["prev_button_states"])
            ob = next_ob
            if ep < episodes:
                n_train += 1
    total = len(dataset["terminals"])
    for name, sl in (("train", slice(0, n_train)), ("val", slice(n_train, total))):
        arrays = {k: np.array(v[sl], dtype=bool if k == "terminals" else
                              np.int64 if k == "button_states" else np.float32)
                  for k, v in dataset.items()}
        np.savez_compressed(out / f"plain-{name}.npz", **arrays)
    env.close()
    return total, time.perf_counter() - t0, time.process_time() - c0


def per_worker(task, episodes, val_episodes, length, trials, tmp: Path):
    plain, mine, plain_cpu, mine_cpu = [], [], [], []
    warm = tmp / f"warm-{task}"  # first imports and MJCF parsing out of the timings
    warm.mkdir()
    plain_loop(task, 1, 1, 5, 0, 0, out=warm)
    for t in range(trials):
        d = tmp / f"pw-{task}-{t}"
        d.mkdir()
        # Alternate which goes first, so a load change mid-trial does not favour one side.
        order = ("plain", "hr") if t % 2 == 0 else ("hr", "plain")
        for who in order:
            if who == "plain":
                n, s, c = plain_loop(task, episodes, val_episodes, length,
                                     *gen.shard_seeds(0, t), out=d)
                plain.append(n / s)
                plain_cpu.append(n / c)
            else:
                job = gen.ShardJob(Task.parse(task), t, 0, str(d), episodes, val_episodes, length)
                c0 = time.process_time()
                r = gen.make_shard(job)
                mine.append(r.transitions / r.seconds)
                mine_cpu.append(r.transitions / (time.process_time() - c0))
        with np.load(d / "plain-train.npz") as a, np.load(gen.shard_paths(d, Task.parse(task), t)[0]) as b:
            same = sorted(a.files) == sorted(b.files) and all(
                np.array_equal(a[k], b[k]) for k in a.files)
        if not same:
            raise SystemExit(f"{task}: hr's worker and the plain loop made different data")
        shutil.rmtree(d)
        print(f"  {task} trial {t}: plain {plain[-1]:.0f} tr/s ({plain_cpu[-1]:.0f} per CPU-s), "
              f"hr {mine[-1]:.0f} tr/s ({mine_cpu[-1]:.0f} per CPU-s); identical arrays",
              flush=True)
    med = statistics.median
    return {
        "task": task, "episodes": episodes, "val_episodes": val_episodes, "length": length,
        "trials": trials, "plain_tr_per_s": plain, "hr_tr_per_s": mine,
        "plain_tr_per_cpu_s": plain_cpu, "hr_tr_per_cpu_s": mine_cpu,
        "plain_median": med(plain), "hr_median": med(mine),
        "ratio": med(mine) / med(plain), "ratio_cpu": med(mine_cpu) / med(plain_cpu),
        "identical_arrays": True,
    }


def scaling(task, episodes, length, tmp: Path):
    walls, cpu = {}, {}
    for workers in (1, 2):
        d = tmp / f"sc-{workers}"
        rep = gen.generate(task, d, num_shards=2, episodes_per_shard=episodes, val_episodes=1,
                           episode_length=length, workers=workers, progress=False)
        walls[workers] = rep.wall_seconds
        cpu[workers] = sum(r.cpu_seconds for r in rep.made)
        n = rep.transitions_made
        print(f"  {task} 2 shards, {workers} worker(s): {rep.wall_seconds:.1f} s "
              f"({n / rep.wall_seconds:.0f} tr/s overall, worker CPU {cpu[workers]:.1f} s)",
              flush=True)
        shutil.rmtree(d)
    return {"task": task, "shards": 2, "episodes": episodes, "val_episodes": 1,
            "length": length, "transitions": n, "wall_1_worker_s": walls[1],
            "wall_2_workers_s": walls[2], "speedup": walls[1] / walls[2],
            "worker_cpu_1_s": cpu[1], "worker_cpu_2_s": cpu[2],
            # CPU time the workers got per wall second: 2.0 means two free cores.
            "cores_obtained_2_workers": cpu[2] / walls[2]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", nargs="+", default=["puzzle-4x4", "cube-double"])
    ap.add_argument("--episodes", type=int, default=2, help="train episodes per trial")
    ap.add_argument("--length", type=int, default=1001)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--scaling-task", default="cube-double")
    ap.add_argument("--scaling-episodes", type=int, default=4)
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="hr-bench-gen-"))
    try:
        print("per worker (hr worker vs plain loop, same oracle):", flush=True)
        pw = [per_worker(t, args.episodes, 1, args.length, args.trials, tmp) for t in args.tasks]
        print("scaling (2 workers vs 1):", flush=True)
        sc = scaling(args.scaling_task, args.scaling_episodes, args.length, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    lines = [
        "# Generation benchmark", "",
        "Per worker: transitions/s of hr's shard worker vs a plain single-process loop over the "
        "same OGBench oracle, seeded alike so both make identical arrays (checked). Both include "
        "env construction and the compressed file write; "
        f"{args.trials} alternating trials of {args.episodes} + 1 episodes of {args.length} rows; "
        "medians. 'per CPU-s' divides by the process's CPU time instead of wall time, which a "
        "shared machine's load does not inflate.", "",
        "| task | plain loop (tr/s) | hr worker (tr/s) | ratio (target >= 0.95) | "
        "plain / hr per CPU-s | ratio per CPU-s |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in pw:
        lines.append(
            f"| {r['task']} | {r['plain_median']:.0f} | {r['hr_median']:.0f} | "
            f"{r['ratio']:.2f} | {statistics.median(r['plain_tr_per_cpu_s']):.0f} / "
            f"{statistics.median(r['hr_tr_per_cpu_s']):.0f} | {r['ratio_cpu']:.2f} |")
    lines += [
        "", f"Scaling: {sc['task']}, 2 shards of {sc['episodes']} + 1 episodes "
        f"({sc['transitions']} transitions), wall time including worker start-up. 'cores "
        "obtained' is the workers' CPU time per wall second (2.0 = two free cores).", "",
        "| 1 worker (s) | 2 workers (s) | speedup (target >= 1.8) | cores obtained by 2 workers |"
        " worker CPU s, 1 / 2 workers |",
        "| ---: | ---: | ---: | ---: | ---: |",
        f"| {sc['wall_1_worker_s']:.1f} | {sc['wall_2_workers_s']:.1f} | {sc['speedup']:.2f} | "
        f"{sc['cores_obtained_2_workers']:.2f} | {sc['worker_cpu_1_s']:.1f} / "
        f"{sc['worker_cpu_2_s']:.1f} |",
    ]
    md = "\n".join(lines)
    print(md)
    jpath, mpath = _record.write("generation", {"per_worker": pw, "scaling": sc,
                                                "args": vars(args)}, md)
    print(f"wrote {jpath} and {mpath}")


if __name__ == "__main__":
    main()
