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
    return {
        "folder": str(folder),
        "config": cfg,
        "eval": [{k: float(v) for k, v in r.items()} for r in evals],
        "final_losses": {k: float(v) for k, v in last.items() if "loss" in k},
        "elapsed_s": float(last["time/elapsed_s"]),
        "steps": int(last["step"]),
    }


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("name")
    p.add_argument("folders", nargs="+")
    p.add_argument("--note", default="", help="a paragraph put under the title")
    args = p.parse_args(argv)
    runs = [summarise(Path(f)) for f in args.folders]
    lines = ["# Training runs", ""] + ([args.note, ""] if args.note else [])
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
