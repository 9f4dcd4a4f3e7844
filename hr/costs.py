"""What each committed ``cpu`` study cost, read from its results (the README's cost table), and
what a sweep's unfinished runs will cost, projected from the archived runs' measured rates
(:func:`project`, ``python -m hr.sweep --preset P --estimate``).

A sweep study's ``provenance.json`` lists its runs (``run_ids``); each archived run's
``done.json`` has its wall time (every session of a resumed run, :func:`run_seconds`), one run
on one core (runs go two at a time on the 2 cores), so the sum over a study's runs is its cost
in core-hours. Runs shared with a study listed earlier
(the ablations reuse ``data_scaling``'s 0.1M runs) are counted once, where first listed. The
toy study records the sum of its training groups' wall times (``training_wall_time_s``, one group
on one core, two at a time).

    python -m hr.costs            # the markdown table, as the README shows it
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from hr import provenance
from hr.config import evaluation_steps

STUDIES = ("toy_horizon", "data_scaling", "sharsa_ablations", "model_size", "flat_ablations", "singletask")


@dataclass(frozen=True)
class StudyCost:
    notebook: str
    runs: int  # training runs (sweep studies) or training groups (the toy study)
    new_runs: int  # not shared with a study listed before it
    core_hours: float  # of the new runs
    note: str


def run_seconds(folder: Path) -> float:
    """The wall time of one archived run's own training, all its sessions (one core): its
    ``done.json``'s ``wall_time_s``, which holds every session since ``sessions_s`` is recorded
    beside it; a run archived before that and resumed recorded only its last session, and its
    earlier ones are read from its ``train.csv`` (:func:`hr.provenance.resumed_sessions_s`)."""
    done = json.loads((Path(folder) / "done.json").read_text())
    earlier = [] if "sessions_s" in done else provenance.resumed_sessions_s(folder, done.get("summary"))
    return float(done["wall_time_s"]) + sum(earlier)


def study_costs(results: Path | None = None, preset: str = "cpu",
                studies: tuple[str, ...] = STUDIES) -> list[StudyCost]:
    results = Path(results) if results is not None else provenance.repo_root() / "results"
    seen: set[str] = set()
    out = []
    for nb in studies:
        prov = json.loads((results / nb / preset / "provenance.json").read_text())
        if "run_ids" in prov:
            ids = list(prov["run_ids"])
            new = [i for i in ids if i not in seen]
            seconds = sum(run_seconds(results / "runs" / i) for i in new)
            seen.update(ids)
            out.append(StudyCost(nb, len(ids), len(new), seconds / 3600, "sum of the runs' wall times"))
        else:
            seconds = float(prov["training_wall_time_s"])
            out.append(StudyCost(nb, int(prov["groups"]), int(prov["groups"]), seconds / 3600,
                                 "sum of the training groups' wall times"))
    return out


def markdown(costs: list[StudyCost]) -> str:
    rows = ["| notebook | runs (new) | core-hours | how counted |", "| --- | ---: | ---: | --- |"]
    rows += [f"| `{c.notebook}` | {c.runs} ({c.new_runs}) | {c.core_hours:.1f} | {c.note} |" for c in costs]
    rows.append(f"| all six | {sum(c.new_runs for c in costs)} | {sum(c.core_hours for c in costs):.1f} | |")
    return "\n".join(rows)


# --------------------------------------------------------------------------------------------
# Projected cost of runs not yet trained
# --------------------------------------------------------------------------------------------

def training_rate(train: Iterable[Mapping], eval_steps: Iterable[int]) -> float | None:
    """Median steps/s of the logged training intervals (``train.csv`` rows) that hold no
    evaluation, no checkpoint restore and no compilation: the first interval of each session
    (elapsed time restarts at a resume) and an interval that starts at an evaluated step (the
    evaluation runs after that step's log row) are left out. None when no interval is left."""
    evals = {int(s) for s in eval_steps}
    rates, prev = [], None
    for row in train:
        step, elapsed = int(float(row["step"])), float(row["time/elapsed_s"])
        if prev is not None and elapsed > prev[1] and prev[0] not in evals:
            rates.append(float(row["time/steps_per_s"]))
        prev = (step, elapsed)
    return statistics.median(rates) if rates else None


# Settings that change a step's numbers but not its computation (or only when, what and how often
# a run logs, saves and evaluates, which the projection counts itself): left out of cost_key.
COST_NEUTRAL = {
    "agent_config": frozenset({"lr", "weight_decay", "discount", "tau", "alpha", "low_alpha", "high_alpha",
                               "value_goals", "actor_goals", "gc_negative", "target_entropy",
                               "target_entropy_multiplier", "actor_init_scale", "expectile", "value_expectile",
                               "q_agg", "value_loss"}),
    "train": frozenset({"steps", "seed", "eval_interval", "eval_from", "eval_at", "save_interval",
                        "log_interval", "out", "data", "shards", "progress"}),
}


def cost_key(run: Mapping) -> tuple:
    """What a run's cost per step and per evaluation depends on (a sweep run's ``run.json``, or
    :meth:`hr.sweep.runs.Run.to_json`): its agent, task, and every agent and training setting
    but those of :data:`COST_NEUTRAL` (the dataset's size and the seed are not in it either), so
    that a setting not known to be neutral (10 critics, a transformer, another batch) keys
    apart and is not projected from runs that lack it."""
    def kept(section):
        return json.dumps({k: v for k, v in (run.get(section) or {}).items() if k not in COST_NEUTRAL[section]},
                          sort_keys=True)

    return run["agent"], run["task"], kept("agent_config"), kept("train")


@dataclass(frozen=True)
class Measured:
    steps_per_s: float  # median over the runs of each run's training_rate
    eval_s: float | None  # median seconds of one evaluation over all their evaluations
    runs: int  # archived runs measured


def _measure(folder: Path) -> tuple[tuple, float, list[float]] | None:
    """``(cost_key, training rate, evaluation seconds)`` of one archived run, or None when it
    cannot say (unreadable, trained on an accelerator, no training interval). A run extended
    from a shorter one (``done.json``'s ``extended_from``) counts only its own steps: the rows up
    to the shorter run's last step are that run's, archived and counted on their own."""
    try:
        run = json.loads((folder / "run.json").read_text())
        done = json.loads((folder / "done.json").read_text())
        prov = json.loads((folder / "provenance.json").read_text()) if (folder / "provenance.json").is_file() else {}
        if (prov.get("device") or {}).get("platform", "cpu") != "cpu":
            return None
        since = float(((done.get("summary") or {}).get("extended_from") or {}).get("step", 0))
        train = [r for r in csv.DictReader((folder / "train.csv").open()) if float(r["step"]) > since]
        rows = ([r for r in csv.DictReader((folder / "eval.csv").open()) if float(r["step"]) > since]
                if (folder / "eval.csv").is_file() else [])
        rate = training_rate(train, [int(float(r["step"])) for r in rows])
        seconds = [float(r["time/eval_s"]) for r in rows if r.get("time/eval_s")]
        key = cost_key(run)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return None if rate is None else (key, rate, seconds)


def measured_costs(archive: Path | None = None) -> dict[tuple, Measured]:
    """:class:`Measured` per :func:`cost_key`, from the finished runs archived in ``archive``
    (default: the checkout's ``results/runs``), trained on CPU (their ``provenance.json``'s
    device). The rates are those the runs had, most of them beside another run on the 2 cores
    (a sweep's two workers)."""
    archive = Path(archive) if archive is not None else provenance.repo_root() / "results" / "runs"
    rates: dict[tuple, list[float]] = {}
    evals: dict[tuple, list[float]] = {}
    for done in sorted(archive.glob("*/done.json")):
        m = _measure(done.parent)
        if m is not None:
            key, rate, seconds = m
            rates.setdefault(key, []).append(rate)
            evals.setdefault(key, []).extend(seconds)
    return {k: Measured(statistics.median(v), statistics.median(evals[k]) if evals[k] else None, len(v))
            for k, v in rates.items()}


@dataclass(frozen=True)
class Projection:
    label: str  # what the runs share (agent, variant, task)
    runs: int
    evaluations: int  # per run
    measured_runs: int  # archived runs the rates come from (0: none has these settings)
    core_hours: float | None  # all the runs' training and evaluation, one run on one core


def evaluations(run) -> int:
    """The evaluations a run makes (its ``eval.csv`` rows, :func:`hr.config.evaluation_steps`)."""
    t = run.train
    return len(evaluation_steps(int(t["steps"]), int(t.get("eval_interval", 0)), int(t.get("eval_from", 1)),
                                t.get("eval_at", ())))


def run_hours(run, measured: Mapping[tuple, Measured]) -> float | None:
    """One run's projected hours on one core (training and evaluations; see :func:`project`),
    None when no archived run measured its :func:`cost_key`."""
    m = measured.get(cost_key(run.to_json()))
    if m is None:
        return None
    return (int(run.train["steps"]) / m.steps_per_s + evaluations(run) * (m.eval_s or 0.0)) / 3600


def finish_times(hours: Sequence[float], workers: int) -> list[float]:
    """When each of runs of ``hours`` ends, started in order ``workers`` at a time, each as soon
    as a worker is free."""
    free, out = [0.0] * max(workers, 1), []
    for h in hours:
        start = min(free)
        free[free.index(start)] = start + h
        out.append(start + h)
    return out


def runs_within(runs: Sequence, measured: Mapping[tuple, Measured], hours: float, workers: int) -> int:
    """How many of ``runs``, started in their order ``workers`` at a time (:func:`finish_times`),
    are projected to finish within ``hours`` of wall time: the longest such prefix, which ends
    before the first run that would finish later or that no archived run measured. For a
    machine that will not outlive the session: a run stopped midway resumes only where its
    checkpoints are."""
    known = []
    for r in runs:
        h = run_hours(r, measured)
        if h is None:
            break
        known.append(h)
    return next((i for i, end in enumerate(finish_times(known, workers)) if end > hours), len(known))


def project(runs: Sequence, measured: Mapping[tuple, Measured]) -> list[Projection]:
    """The cost of ``runs`` (:class:`hr.sweep.runs.Run`, the unfinished ones of a sweep),
    grouped by agent, variant and task: steps over the measured training rate plus evaluations
    times the measured seconds of one, for the runs' :func:`cost_key`. A group no archived run
    measured has ``core_hours`` None."""
    groups: dict[tuple, list] = {}
    for r in runs:
        groups.setdefault((r.agent, r.variant, r.task, cost_key(r.to_json())), []).append(r)
    out = []
    for (agent, variant, task, key), rs in groups.items():
        m = measured.get(key)
        rounds = max(evaluations(r) for r in rs)
        v = f" [{variant}]" if variant else ""
        out.append(Projection(f"{agent}{v} {task}", len(rs), rounds, m.runs if m else 0,
                              sum(run_hours(r, measured) for r in rs) if m is not None else None))
    return out


def projection_text(projections: Sequence[Projection], wall_hours: float | None = None,
                    workers: int = 1) -> str:
    """The projection as lines of text, with the total and, given ``wall_hours`` (the last
    :func:`finish_times` of the projected runs), its wall time at ``workers`` runs at a time."""
    lines = []
    for p in projections:
        cost = (f"{p.core_hours:.1f} core-hours (rates of {p.measured_runs} archived run(s))"
                if p.core_hours is not None else "not projected: no archived run has these settings")
        lines.append(f"  {p.runs:3d} x {p.label}, {p.evaluations} evaluations each: {cost}")
    total = sum(p.core_hours for p in projections if p.core_hours is not None)
    missing = sum(p.runs for p in projections if p.core_hours is None)
    wall = f", {wall_hours:.1f} h of wall time at {workers} run(s) at a time" if wall_hours is not None else ""
    lines.append(f"  total: {total:.1f} core-hours{wall}, each run from step 0 (a run's own checkpoints, or "
                 "a shorter run it extends, shorten it)" + (f"; {missing} run(s) not projected" if missing else ""))
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default=None, help="results folder (default: the checkout's)")
    p.add_argument("--preset", default="cpu")
    args = p.parse_args(argv)
    print(markdown(study_costs(args.results, args.preset)))


if __name__ == "__main__":
    main()
