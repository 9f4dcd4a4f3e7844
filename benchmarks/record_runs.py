"""Summarise finished training runs (``hr.train`` output folders) into
``results/benchmarks/<name>.{json,md}``: the command's settings, the evaluation curve, the
final losses and the wall time.

    python benchmarks/record_runs.py cpu_runs cache/runs/cube-single-sharsa cache/runs/cube-single-sacbc
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402


def summarise(folder: Path) -> dict:
    cfg = json.loads((folder / "config.json").read_text())
    train = list(csv.DictReader((folder / "train.csv").open()))
    evals = list(csv.DictReader((folder / "eval.csv").open()))
    last = train[-1]
    done = folder / "done.json"
    run = folder / "run.json"  # a sweep run (hr.sweep) also names its variant
    return {
        "variant": json.loads(run.read_text()).get("variant") if run.is_file() else None,
        "wall_time_s": json.loads(done.read_text())["wall_time_s"] if done.is_file() else None,
        "folder": str(folder),
        "config": cfg,
        "eval": [{k: float(v) for k, v in r.items()} for r in evals],
        "final_losses": {k: float(v) for k, v in last.items() if "loss" in k},
        "elapsed_s": float(last["time/elapsed_s"]),
        "steps": int(last["step"]),
    }


def summary_table(runs: list[dict]) -> list[str]:
    """One row per run: agent (and the sweep's variant label, if any), task, seed, network,
    overall success (%) at each evaluation and the mean of the last three, evaluation time and
    the run's wall time."""
    steps = sorted({int(e["step"]) for r in runs for e in r["eval"]})
    lines = ["| agent | task | seed | network | " + " | ".join(f"success @ {s:,}" for s in steps)
             + " | mean of last 3 | evaluation (min) | wall (min) |",
             "| --- | --- | ---: | --- |" + " ---: |" * (len(steps) + 3)]
    for r in runs:
        t, a = r["config"]["train"], r["config"]["agent"]
        at = {int(e["step"]): 100 * e["eval/overall_success"] for e in r["eval"]}
        last = [at[s] for s in sorted(at)[-3:]]
        wall = r["wall_time_s"] if r["wall_time_s"] is not None else r["elapsed_s"]
        agent = f"{t['agent']} ({r['variant']})" if r.get("variant") else t["agent"]
        lines.append(f"| {agent} | {t['env']} | {t['seed']} | {a.get('network', 'mlp')} {a['value_hidden']} | "
                     + " | ".join(f"{at[s]:.1f}" if s in at else "" for s in steps)
                     + f" | {sum(last) / len(last):.1f} | "
                     f"{sum(e.get('time/eval_s', 0) for e in r['eval']) / 60:.1f} | {wall / 60:.1f} |")
    return lines + [""]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("name")
    p.add_argument("folders", nargs="+")
    p.add_argument("--note", default="", help="a paragraph put under the title")
    args = p.parse_args(argv)
    runs = [summarise(Path(f)) for f in args.folders]
    lines = ["# Training runs", ""] + ([args.note, ""] if args.note else []) + summary_table(runs)
    for r in runs:
        t, a = r["config"]["train"], r["config"]["agent"]
        lines += [
            f"## {t['agent']} on {t['env']}",
            "",
            f"Data `{t['data']}` ({t['shards'] or 'all'} shard(s)), {t['steps']} steps, batch "
            f"{t['batch_size']}, networks {a['actor_hidden']} / {a['value_hidden']}, "
            f"discount {a['discount']}, seed {t['seed']}; {r['elapsed_s'] / 60:.0f} min of wall "
            f"time (this session, when resumed); {t['eval_episodes']} episodes per goal.",
            "",
            "| step | " + " | ".join(k.split("/")[1] for k in r["eval"][0] if k.startswith("eval/"))
            + " |",
            "| ---: |" + " ---: |" * sum(k.startswith("eval/") for k in r["eval"][0]),
        ]
        for e in r["eval"]:
            lines.append(f"| {int(e['step'])} | "
                         + " | ".join(f"{v:.2f}" for k, v in e.items() if k.startswith("eval/"))
                         + " |")
        lines.append("")
    _record.write(args.name, {"runs": runs, "note": args.note}, "\n".join(lines))


if __name__ == "__main__":
    main()
