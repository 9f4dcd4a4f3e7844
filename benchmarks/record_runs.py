"""Summarise training runs (``hr.train`` output folders, finished or still going) into
``results/benchmarks/<name>.{json,md}``: the command's settings, the evaluation curve, whether
the curve has levelled off (:func:`hr.stats.levelling`, the criterion in
:data:`hr.stats.LEVELLING`), the training rate, the final losses and the wall time.

    python benchmarks/record_runs.py cpu_runs cache/runs/cube-single-sharsa cache/runs/cube-single-sacbc
    python benchmarks/record_runs.py data_scaling_budget results/runs/<id> \\
        --runs-of data_scaling:calibration \\
        --note-file benchmarks/data_scaling_budget_note.md --load-log cache/load.log

``--runs-of NOTEBOOK:PRESET`` adds the runs of a sweep notebook's preset (``python -m hr.sweep
--notebook NOTEBOOK --preset PRESET``) in the sweep's order: each finished one from
``cache/runs`` or the archive ``results/runs``, each started one from ``cache/runs`` (its
curve so far), none not yet started.

``--load-log``: lines ``<unix time> <1-min> <5-min> <15-min load average>`` sampled while the
runs trained (e.g. ``while true; do echo "$(date +%s) $(cut -d' ' -f1-3 /proc/loadavg)";
sleep 60; done >> cache/load.log``); each run's row then gives the mean 1-minute load over its
wall time, so that a rate measured beside other jobs says so.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402

from hr.costs import training_rate  # noqa: E402
from hr.evaluation import goal_columns  # noqa: E402
from hr.stats import EXTENSION, LEVELLING, extension_check, levelling  # noqa: E402


def _load_during(load_log: Path | None, start: str | None, end: str | None) -> float | None:
    """Mean 1-minute load average of ``load_log`` between two ISO times (end: now)."""
    if load_log is None or start is None:
        return None
    t0 = _dt.datetime.fromisoformat(start).timestamp()
    t1 = _dt.datetime.fromisoformat(end).timestamp() if end else _dt.datetime.now(_dt.UTC).timestamp()
    loads = [float(f[1]) for f in (line.split() for line in load_log.read_text().splitlines())
             if len(f) >= 2 and t0 <= float(f[0]) <= t1]
    return sum(loads) / len(loads) if loads else None


def summarise(folder: Path, load_log: Path | None = None) -> dict:
    cfg = json.loads((folder / "config.json").read_text())
    train = list(csv.DictReader((folder / "train.csv").open()))
    evals = list(csv.DictReader((folder / "eval.csv").open())) if (folder / "eval.csv").is_file() else []
    last = train[-1]
    done = folder / "done.json"
    run = folder / "run.json"  # a sweep run (hr.sweep) also names its variant
    prov = folder / "provenance.json"  # a finished sweep run's start and end
    prov = json.loads(prov.read_text()) if prov.is_file() else {}
    eval_rows = [{k: float(v) for k, v in r.items()} for r in evals]
    goals = len(goal_columns(evals[0] if evals else {}))
    episodes = int(cfg["train"]["eval_episodes"]) * max(goals, 1)
    curve = [(r["step"], r["eval/overall_success"]) for r in eval_rows]
    # seeded from a shorter finished run (hr.sweep.extend): extended.json while in the cache, the
    # provenance's extended_from once archived
    ext = folder / "extended.json"
    source = json.loads(ext.read_text()) if ext.is_file() else prov.get("extended_from")
    extended = None
    if source:
        n = int(source["step"])
        extended = {"id": source["id"], "step": n, "commit": source.get("commit"),
                    "levelling_at_budget": levelling([c for c in curve if c[0] <= n], episodes),
                    "check": extension_check(curve, n, episodes)}
    start = prov.get("started_at")
    if start is None and (folder / "config.json").is_file():  # still going: the folder's start
        start = _dt.datetime.fromtimestamp((folder / "config.json").stat().st_mtime, _dt.UTC).isoformat()
    return {
        "variant": json.loads(run.read_text()).get("variant") if run.is_file() else None,
        "finished": done.is_file(),
        "wall_time_s": json.loads(done.read_text())["wall_time_s"] if done.is_file() else None,
        "folder": str(folder),
        "config": cfg,
        "eval": eval_rows,
        "episodes_per_evaluation": episodes,
        "levelling": levelling(curve, episodes),
        "extended_from": extended,
        "training_steps_per_s": training_rate(train, [int(r["step"]) for r in eval_rows]),
        "mean_load": _load_during(load_log, start, prov.get("finished_at")),
        "final_losses": {k: float(v) for k, v in last.items() if "loss" in k},
        "elapsed_s": float(last["time/elapsed_s"]),
        "steps": int(last["step"]),
    }


def summary_table(runs: list[dict]) -> list[str]:
    """One row per run: agent (and the sweep's variant label, if any), task, seed, network,
    batch, overall success (%) at each evaluation and the mean of the last three, the levelling
    verdict, the training rate (and the mean load while it ran, when known), evaluation time
    and the run's wall time (of this session, for a run still going)."""
    steps = sorted({int(e["step"]) for r in runs for e in r["eval"]})
    lines = ["| agent | task | shards | seed | network | batch | " + " | ".join(f"success @ {s:,}" for s in steps)
             + " | mean of last 3 | levelled off? | training steps/s | mean load | evaluation (min) "
             "| wall (min) |",
             "| --- | --- | ---: | ---: | --- | ---: |" + " ---: |" * (len(steps) + 1) + " --- |" + " ---: |" * 4]
    for r in runs:
        t, a = r["config"]["train"], r["config"]["agent"]
        at = {int(e["step"]): 100 * e["eval/overall_success"] for e in r["eval"]}
        last = [at[s] for s in sorted(at)[-3:]]
        wall = r["wall_time_s"] if r["wall_time_s"] is not None else r["elapsed_s"]
        agent = f"{t['agent']} ({r['variant']})" if r.get("variant") else t["agent"]
        rate, load = r.get("training_steps_per_s"), r.get("mean_load")
        verdict = r["levelling"]["verdict"] if "levelling" in r else ""
        if r.get("finished") is False:
            verdict += f" (running, at step {r['steps']:,})"
        lines.append(f"| {agent} | {t['env']} | {t.get('shards') or ''} | {t['seed']} | "
                     f"{a.get('network', 'mlp')} {a['value_hidden']} | "
                     f"{t['batch_size']} | "
                     + " | ".join(f"{at[s]:.1f}" if s in at else "" for s in steps)
                     + f" | {f'{sum(last) / len(last):.1f}' if last else ''} | {verdict} | "
                     + (f"{rate:.1f}" if rate is not None else "") + " | "
                     + (f"{load:.1f}" if load is not None else "") + " | "
                     f"{sum(e.get('time/eval_s', 0) for e in r['eval']) / 60:.1f} | {wall / 60:.1f} |")
    return lines + [""]


def extension_table(runs: list[dict]) -> list[str]:
    """For each run seeded from a shorter finished one: the shorter run's budget, the levelling
    verdict of the curve up to it, the mean of the last three there and after the extension
    (%), their difference against its binomial error, Welch's p on the evaluations and the
    verdict (:data:`EXTENSION`)."""
    rows = [r for r in runs if r.get("extended_from")]
    if not rows:
        return []
    lines = ["## Extension check", "",
             "| agent | task | shards | seed | extended from | budget | levelled off at the budget? "
             "| mean of last 3 at the budget | after the extension | difference | binomial error "
             "| Welch p (3 v 3 evaluations) | extension check | levelled off after? |",
             "| --- | --- | ---: | ---: | --- | ---: | --- |" + " ---: |" * 5 + " --- | --- |"]
    for r in rows:
        t, e = r["config"]["train"], r["extended_from"]
        c = e["check"]
        welch = "-" if "gain" not in c or c["welch_p"] != c["welch_p"] else f"{c['welch_p']:.3f}"  # NaN: no spread
        nums = (" | ".join(f"{100 * c[k]:.1f}" for k in ("before_mean", "after_mean", "gain"))
                + f" | ±{100 * c['allowed']:.1f} | {welch}") if "gain" in c else " |  |  |  | "
        steps = f"{min(c['after_steps']):,}-{max(c['after_steps']):,}" if c["after_steps"] else ""
        lines.append(f"| {t['agent']} | {t['env']} | {t.get('shards') or ''} | {t['seed']} | {e['id']} | "
                     f"{e['step']:,} | {e['levelling_at_budget']['verdict']} | {nums} | "
                     f"{c['verdict']}{f' ({steps})' if steps else ''} | {r['levelling']['verdict']} |")
    return lines + ["", EXTENSION, ""]


def preset_folders(spec: str) -> list[Path]:
    """The folders of the finished or started runs of ``NOTEBOOK:PRESET`` (``--runs-of``)."""
    from hr import workbook
    from hr.studies.registry import notebook_runs
    from hr.sweep import finished_dir, run_dir

    notebook, _, preset = spec.partition(":")
    cfg, runs = notebook_runs(notebook, preset or "cpu")
    root = workbook.resolve(cfg.runs_root)
    archive = workbook.resolve(cfg.runs_archive) if cfg.runs_archive else None
    out = []
    for r in runs:
        d = finished_dir(root, r, archive) or run_dir(root, r)
        if (d / "train.csv").is_file():
            out.append(d)
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("name")
    p.add_argument("folders", nargs="*")
    p.add_argument("--runs-of", action="append", default=[], metavar="NOTEBOOK:PRESET",
                   help="add the finished and started runs of a sweep notebook's preset")
    p.add_argument("--note", default="", help="a paragraph put under the title")
    p.add_argument("--note-file", default=None, help="a Markdown file put under the title (after --note)")
    p.add_argument("--load-log", default=None, help="load averages sampled while the runs trained")
    p.add_argument("--title", default="Training runs")
    args = p.parse_args(argv)
    load_log = Path(args.load_log) if args.load_log else None
    folders = [Path(f) for f in args.folders] + [d for spec in args.runs_of for d in preset_folders(spec)]
    if not folders:
        p.error("no run folders (give folders or --runs-of)")
    runs = [summarise(f, load_log) for f in folders]
    note = "\n\n".join(x for x in (args.note, Path(args.note_file).read_text().strip() if args.note_file else "")
                        if x)
    lines = ([f"# {args.title}", ""] + ([note, ""] if note else []) + summary_table(runs) + [LEVELLING, ""]
             + extension_table(runs))
    for r in (r for r in runs if r["eval"]):
        t, a = r["config"]["train"], r["config"]["agent"]
        lines += [
            f"## {t['agent']}{f' ({v})' if (v := r.get('variant')) else ''} on {t['env']}",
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
    criteria = {"levelling_criterion": LEVELLING}
    if any(r["extended_from"] for r in runs):
        criteria["extension_check"] = EXTENSION
    _record.write(args.name, {"runs": runs, "note": note, **criteria}, "\n".join(lines))


if __name__ == "__main__":
    main()
