"""Calibration of the combination-lock study's ``cpu`` preset (a record, not a test).

Trains 1-step and n-step DQN groups exactly as the notebook does (the study's fused
scan + vmap loop, its datasets and metrics) for one setting and appends one row per run to
``cache/toy_calibration/runs.jsonl``: success, Q error, TD error, the TD error's relative
change over the last 20% of training (the notebook's convergence check), and the wall time
of the group. Finished groups are cached, so a rerun skips them. ``--report`` writes the
record ``results/benchmarks/toy_calibration.{md,json}`` from every row collected so far.

    python benchmarks/calibrate_toy.py --tag A --horizons 32 64 128 256 --steps 100000 \\
        --width 64 --batch 128 --seeds 2
    python benchmarks/calibrate_toy.py --report
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import _record
import numpy as np

from hr import provenance, sweep
from hr.studies import toy_horizon as toy

CACHE = provenance.repo_root() / "cache" / "toy_calibration"
ROWS = CACHE / "runs.jsonl"


def calibrate(args) -> None:
    cfg = toy.ToyStudyConfig(
        horizons=tuple(args.horizons), n_step=args.n_step, width=args.width, depth=args.depth,
        batch_size=args.batch, lr=args.lr, tau=args.tau, lr_schedule=args.lr_schedule, steps=args.steps,
        eval_interval=args.eval_interval, seeds=args.seeds, ablation_horizons=(),
        dataset_horizons=(), cache_dir=args.cache)
    cfg.validate()
    CACHE.mkdir(parents=True, exist_ok=True)
    for h in args.horizons:
        for method, ns, data in (("1-step DQN", 1, "1step"), ("n-step DQN", args.n_step, "nstep")):
            if method.split()[0] not in args.methods:
                continue
            members = [toy.Run(method, ns, h, data, args.width, args.depth, args.lr, args.tau, s)
                       for s in range(args.seeds)]
            t0 = time.time()
            out = toy.train_group(cfg, members, provenance.repo_root() / args.cache)
            wall = time.time() - t0
            with open(ROWS, "a") as f:
                for run, row, cur in zip(out["members"], out["rows"], out["curves"]):
                    rec = {"tag": args.tag, "method": method, "horizon": h, "seed": run.seed,
                           "n_step": args.n_step, "width": args.width, "depth": args.depth,
                           "batch_size": args.batch, "lr": args.lr, "tau": args.tau,
                           "lr_schedule": args.lr_schedule,
                           "steps": args.steps, **row,
                           "td_change_last20": toy.td_change(cur["loss"], cur["step"], args.steps),
                           "group_train_s": round(out.get("train_seconds", float("nan")), 1),
                           "group_wall_s": round(wall, 1), "from_cache": bool(out.get("from_cache")),
                           "load": [round(x, 2) for x in os.getloadavg()]}
                    f.write(json.dumps(rec) + "\n")
            r = out["rows"]
            print(f"[{args.tag}] {method} H={h}: success {np.mean([x['success'] for x in r]):.2f} "
                  f"Q err {np.mean([x['q_error'] for x in r]):.3f} TD {np.mean([x['td_error'] for x in r]):.3g} "
                  f"TD change {np.mean([toy.td_change(c['loss'], c['step'], args.steps) for c in out['curves']]):+.2f} "
                  f"({wall:.0f} s)", flush=True)


def report() -> None:
    import pandas as pd

    df = pd.read_json(ROWS, lines=True)
    df = df[df.steps >= 50_000]  # the 10K-step timing probe has no last-20% window to judge
    # The TD change and final success as the notebook computes them now, from the cached groups.
    fresh = {}
    for folder in {CACHE / "groups", provenance.repo_root() / "cache" / "toy_horizon"}:
        for done in folder.glob(f"*/{sweep.DONE}"):
            if sweep.verify_run(done.parent) is not None:
                continue  # a damaged group: the next run of it trains it again
            out = toy.load_group(done.parent)
            spec = out["group"]
            for run, row, cur in zip(spec["runs"], out["rows"], out["curves"]):
                steps = int(cur["step"][-1])
                key = (spec["method"], spec["horizon"], spec["dqn"]["width"], round(run["lr"], 9),
                       round(run["tau"], 9), run["seed"], steps, spec["lr_schedule"])
                fresh[key] = (toy.td_change(cur["loss"], cur["step"], steps), row["final_success"])
    keys_run = ["method", "horizon", "width", "lr", "tau", "seed", "steps", "lr_schedule"]
    df["lr_schedule"] = df.get("lr_schedule", pd.Series("constant", index=df.index)).fillna("constant")
    df["lr"], df["tau"] = df.lr.round(9), df.tau.round(9)  # JSON reads 3e-4 back as 0.00030000000000000003
    got = [fresh.get(tuple(r[k] for k in keys_run)) for _, r in df.iterrows()]
    df["td_change_last20"] = [g[0] if g else np.nan for g in got]
    df["final_success"] = [g[1] if g else r.final_success for g, (_, r) in zip(got, df.iterrows())]
    df = df.drop_duplicates(["tag"] + keys_run, keep="last")
    keys = ["tag", "width", "depth", "batch_size", "n_step", "lr", "lr_schedule", "tau", "steps", "horizon"]
    g = df.groupby(keys + ["method"]).agg(
        seeds=("seed", "nunique"), success=("success", "mean"), final_success=("final_success", "mean"),
        td_error=("td_error", "mean"), td_change=("td_change_last20", lambda v: float(np.max(np.abs(v)))),
        solved=("final_success", "min"),
        q_error=("q_error", "mean"), group_train_s=("group_train_s", "first")).reset_index()
    one = g[g.method == "1-step DQN"].set_index(keys)
    nst = g[g.method == "n-step DQN"].set_index(keys)
    both = one.add_suffix("_1").join(nst.add_suffix("_n"), how="inner").reset_index()
    lines = ["# Calibration of the combination-lock `cpu` preset", "",
             "Each row: one horizon of one setting, both learners, mean over seeds. `TD change` is the",
             "largest |relative change| of the TD loss over the last 20% of training across the seeds",
             "(mean loss of steps (0.8T, 0.85T] vs (0.95T, T]), as the notebook computes it; the notebook calls",
             f"a horizon converged when it is below {toy.CONVERGED_TD_CHANGE:.0%} for both and every run solves the",
             "lock at the end (`solved`). `Q ratio` = 1-step Q error / n-step Q error. Wall time is",
             "the training time of a group (all seeds of one learner) on this machine, shared with other",
             "work (load average in the JSON record).", "",
             "| tag | width x depth | batch | n | lr | steps | H | seeds | success 1-step / n-step | TD error 1 / n "
             "| TD change 1 / n | solved 1 / n | Q error 1 / n | Q ratio | train s 1 / n |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for _, r in both.iterrows():
        lines.append(
            f"| {r.tag} | {r.width}x{r.depth} | {r.batch_size} | {r.n_step} | {r.lr:g} {r.lr_schedule} | {r.steps} "
            f"| {r.horizon} | "
            f"{r.seeds_1} | {r.success_1:.2f} / {r.success_n:.2f} | {r.td_error_1:.3g} / {r.td_error_n:.3g} | "
            f"{r.td_change_1:.2f} / {r.td_change_n:.2f} | {r.solved_1:.0f} / {r.solved_n:.0f} | "
            f"{r.q_error_1:.3g} / {r.q_error_n:.3g} | "
            f"{r.q_error_1 / r.q_error_n:.2f} | {r.group_train_s_1:.0f} / {r.group_train_s_n:.0f} |")
    notes = Path(__file__).with_name("calibrate_toy_notes.md")
    if notes.exists():
        lines += ["", notes.read_text().rstrip()]
    _record.write("toy_calibration", {"rows": df.to_dict("records")}, "\n".join(lines))
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tag", default="A")
    ap.add_argument("--horizons", type=int, nargs="+", default=[32, 64, 128, 256])
    ap.add_argument("--methods", nargs="+", default=["1-step", "n-step"])
    ap.add_argument("--n-step", type=int, default=16)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--depth", type=int, default=3)
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--tau", type=float, default=0.005)
    ap.add_argument("--lr-schedule", choices=list(toy.LR_SCHEDULES), default="constant")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--eval-interval", type=int, default=1000)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--cache", default="cache/toy_calibration/groups",
                    help="group cache; the notebook's (cache/toy_horizon) lets it reuse these groups")
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args()
    report() if args.report else calibrate(args)


if __name__ == "__main__":
    main()
