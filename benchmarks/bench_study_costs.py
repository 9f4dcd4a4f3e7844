"""Cost per gradient step of every setting of a sweep notebook's preset, as a ratio to one
baseline setting timed in the same process, alternating with it.

The settings are the notebook's own runs (``hr.studies.registry.notebook_runs``: the preset's
variants, seed 0), so the record prices exactly what the sweep will train: each run's agent
config, batch size and steps. Each setting's fused training loop (``hr.train.make_chunk``,
what ``hr.train`` runs) is compiled and warmed up on a synthetic dataset with the task's
widths, then timed for ``--seconds`` per trial, alternating with the baseline (the machine's
load drifts: a ratio from alternated trials in one process holds under load where an
absolute rate does not). The minutes per run are the ratio times an anchor rate: the
baseline's median steps/s in finished runs of the archive (``results/runs``, training rows
only), when there are any, else the rate measured here. Evaluation is priced separately (the
anchor runs' evaluation seconds).

    python benchmarks/bench_study_costs.py --notebook model_size [--notebook flat_ablations]

Writes ``results/benchmarks/study_costs.{json,md}`` (``--name``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _record  # noqa: E402
from bench_sampling import make_arrays  # noqa: E402

from hr import data, provenance  # noqa: E402
from hr.methods import AGENTS, agent_config  # noqa: E402
from hr.studies.model_size import task_dims  # noqa: E402
from hr.studies.registry import notebook_runs  # noqa: E402
from hr.sweep import Run, load_evals, load_train  # noqa: E402
from hr.tasks import Task  # noqa: E402
from hr.train import make_chunk, make_sampler  # noqa: E402


def _setting(run) -> str:
    """A run's identity without its seed: what sets its cost."""
    return json.dumps({k: v for k, v in run.identity().items() if k != "seed"}, sort_keys=True, default=str)


def settings(notebooks, preset):
    """``{label: run}``: one run (seed 0) per distinct setting of the notebooks' presets, labelled
    by its variant (or agent); a variant that several agents run is labelled ``variant agent``."""
    runs, seen = [], set()
    for nb in notebooks:
        for r in notebook_runs(nb, preset)[1]:
            if r.seed == 0 and _setting(r) not in seen:
                seen.add(_setting(r))
                runs.append(r)
    agents = {}
    for r in runs:
        agents.setdefault(r.variant, set()).add(r.agent)
    return {(f"{r.variant} {r.agent}" if r.variant and len(agents[r.variant]) > 1 else r.variant or r.agent): r
            for r in runs}


class Timed:
    """One setting's compiled fused loop on a synthetic dataset with its task's widths."""

    def __init__(self, run, ds):
        cls = AGENTS[run.agent]
        self.cfg = agent_config(run.agent, Task.parse(run.task), **dict(run.agent_config))
        self.batch = int(run.train["batch_size"])
        sample = make_sampler(cls, self.cfg, self.batch)
        key = jax.random.PRNGKey(0)
        self.agent = cls.create(key, jax.jit(sample)(key, ds), self.cfg)
        self.chunk, self.ds, self.key, self.done = make_chunk(sample), ds, key, 0
        t = time.perf_counter()
        self.steps(1)
        self.compile_s = time.perf_counter() - t

    def steps(self, n):
        self.agent = self.chunk(self.agent, self.ds, self.key, jnp.int32(self.done), jnp.int32(n))[0]
        jax.block_until_ready(self.agent)
        self.done += n

    def rate(self, seconds):
        """Steps per second over at least ``seconds`` (chunks of a size from a short probe)."""
        t = time.perf_counter()
        self.steps(5)
        per = (time.perf_counter() - t) / 5
        n = max(5, int(seconds / max(per, 1e-6)))
        t = time.perf_counter()
        self.steps(n)
        return n / (time.perf_counter() - t)


def archive_anchor(run, archive):
    """Median training steps/s and mean evaluation seconds of the archive's finished runs with
    ``run``'s setting, any seed (read by ``hr.sweep.load_train`` / ``load_evals``), or
    ``(None, None, 0)``. A run's first row (compilation) and each row whose interval holds an
    evaluation are left out of the rate."""
    archive = Path(archive)
    peers = [p for p in (Run.from_json(json.loads(f.read_text())) for f in sorted(archive.glob("*/run.json")))
             if _setting(p) == _setting(run)]
    if not peers:
        return None, None, 0
    train = load_train(peers, archive, archive=archive)
    evals = load_evals(peers, archive, archive=archive)
    rates = []
    for rid, t in train.groupby("run"):
        at = set(evals.loc[evals["run"] == rid, "step"])
        prev = t["step"].shift()
        keep = [p == p and not any(p <= e < s for e in at) for p, s in zip(prev, t["step"])]
        rates += list(t.loc[keep, "time/steps_per_s"])
    if not rates:
        return None, None, 0
    eval_s = float(evals["time/eval_s"].mean()) if "time/eval_s" in evals else None
    return float(np.median(rates)), eval_s, int(train["run"].nunique())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--notebook", action="append", required=True)
    p.add_argument("--preset", default="cpu")
    p.add_argument("--baseline", default=None, help="label of the baseline setting (default: the first)")
    p.add_argument("--only", default=None, help="comma-separated labels to time (default: all)")
    p.add_argument("--seconds", type=float, default=8.0, help="timed seconds per trial")
    p.add_argument("--trials", type=int, default=2)
    p.add_argument("--archive", default=str(provenance.repo_root() / "results" / "runs"))
    p.add_argument("--name", default="study_costs")
    args = p.parse_args(argv)

    runs = settings(args.notebook, args.preset)
    base_label = args.baseline or next(iter(runs))
    if base_label not in runs:
        p.error(f"--baseline {base_label!r} is not a setting; choose from {list(runs)}")
    chosen = [s for s in (args.only.split(",") if args.only else runs) if s != base_label]
    unknown = [s for s in chosen if s not in runs]
    if unknown:
        p.error(f"unknown setting(s) {unknown}; choose from {list(runs)}")
    tasks = {r.task for r in runs.values()}
    if len(tasks) != 1:
        p.error(f"the settings span several tasks {sorted(tasks)}; time one task at a time")
    task = tasks.pop()
    obs, act, goal = task_dims(task)
    r0 = runs[base_label]
    rows_per_shard = r0.data.shard_transitions
    arrays = make_arrays(max(1, rows_per_shard // r0.data.episode_length), r0.data.episode_length, obs, goal, act)
    ds = data.to_device(arrays)

    base = Timed(r0, ds)
    base.rate(args.seconds)  # warm-up
    anchor, eval_s, n_anchor = archive_anchor(r0, args.archive)
    rows = []
    for label in chosen:
        run = runs[label]
        t = Timed(run, ds)
        t.rate(args.seconds)  # warm-up
        mine, theirs = [], []
        for _ in range(args.trials):
            theirs.append(base.rate(args.seconds))
            mine.append(t.rate(args.seconds))
        ratio = float(np.median(np.array(theirs) / np.array(mine)))  # time per step vs baseline
        rows.append(dict(label=label, agent=run.agent, batch=t.batch, steps=int(run.train["steps"]),
                         steps_per_s=mine, baseline_steps_per_s=theirs, cost_ratio=ratio,
                         compile_s=t.compile_s, run_id=run.id))
        print(f"{label:34s} {ratio:5.2f}x the time per step of {base_label} "
              f"({np.median(mine):.1f} vs {np.median(theirs):.1f} steps/s here)", flush=True)
        del t

    here = [x for r in rows for x in r["baseline_steps_per_s"]] or [base.rate(args.seconds)]
    rate0 = anchor or float(np.median(here))
    for r in rows:
        r["train_min_est"] = r["steps"] / (rate0 / r["cost_ratio"]) / 60
    base_steps = int(r0.train["steps"])
    lines = [
        f"# Cost per step of the settings of {', '.join(args.notebook)} (preset `{args.preset}`)",
        "",
        f"Each setting's fused training loop timed against **{base_label}** in one process, "
        f"{args.trials} alternating trials of >= {args.seconds:g} s each, on synthetic data with "
        f"{task}'s widths (observation {obs}, action {act}, goal {goal}). `cost` is the setting's "
        "time per step over the baseline's (median over trials). "
        + (f"Minutes of training per run: `steps / (anchor / cost)`, the anchor being the baseline's "
           f"median rate in {n_anchor} finished archived run(s), {anchor:.1f} steps/s"
           + (f" (their evaluations took {eval_s:.0f} s each on average, on top)" if eval_s else "")
           + "." if anchor else
           f"No archived run of the baseline: minutes use the rate measured here, {rate0:.1f} steps/s."),
        "",
        "| setting | agent | batch | steps | cost (x baseline) | steps/s here | baseline steps/s here "
        "| est. training min |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        f"| {base_label} (baseline) | {r0.agent} | {base.batch} | {base_steps:,} | 1.00 | | | "
        f"{base_steps / rate0 / 60:.0f} |",
    ]
    for r in rows:
        lines.append(f"| {r['label']} | {r['agent']} | {r['batch']} | {r['steps']:,} | {r['cost_ratio']:.2f} "
                     f"| {np.median(r['steps_per_s']):.1f} | {np.median(r['baseline_steps_per_s']):.1f} "
                     f"| {r['train_min_est']:.0f} |")
    lines += ["", "The machine may have been running other work: the steps/s columns are the rates "
              "seen here (loaded or not); the ratios come from alternated trials."]
    _record.write(args.name, {"rows": rows, "baseline": base_label, "anchor_steps_per_s": anchor,
                              "anchor_runs": n_anchor, "anchor_eval_s": eval_s, "task": task,
                              "args": vars(args)}, "\n".join(lines))


if __name__ == "__main__":
    main()
