"""``python -m hr.sweep``: advance the runs of the sweep notebooks without drawing anything.

Each named notebook's runs are built exactly as the notebook builds them (its parameters
cell's defaults, the preset, then ``key=value`` overrides, through its study module), and the
union is run once in one pool of workers. ``hr/sweep/__main__.py`` runs this module's :func:`main` when
it is started as a program; the engine itself knows no study.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence

from hr import costs, workbook
from hr.config import ConfigError, catches_interrupts, exit_status, parse_override
from hr.studies.registry import SWEEP_NOTEBOOKS, notebook_runs
from hr.sweep import damage, ensure_datasets, extendable, run_status, run_sweep, runs_to_start

__all__ = ["main"]

@catches_interrupts
def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hr.sweep [--notebook NB ...] --preset cpu [--max-runs N] [--extend-kept]
    [--status | --datasets] [key=value ...]``: advance (or show) the runs of one or more
    notebooks' presets (default: data_scaling) in one pool of workers, without drawing
    anything; runs that notebooks share are run once. ``--datasets`` only makes the shards the
    unfinished runs (the same filters) need, resuming shard by shard, so that a later session's
    runs start training at once. ``--extend-kept`` keeps only the unfinished runs that extend a
    finished run from its checkpoint on this machine (:func:`hr.sweep.extendable`): a levelling
    check trained before the cache that holds the checkpoint is gone.
    Each notebook run afterwards reuses every finished run. Execution settings
    (workers, backend, threads, archive) are the first notebook's."""
    ap = argparse.ArgumentParser(prog="python -m hr.sweep", description=main.__doc__.split("\n")[0])
    ap.add_argument("--notebook", action="append", default=None,
                    help=f"notebook whose runs to advance, repeatable (default: data_scaling; "
                         f"one of {', '.join(SWEEP_NOTEBOOKS)})")
    ap.add_argument("--preset", default="cpu", help="preset of the notebooks (default: cpu)")
    ap.add_argument("--max-runs", type=int, default=None, help="start at most this many unfinished runs")
    ap.add_argument("--status", action="store_true", help="only list the runs and their status")
    ap.add_argument("--datasets", action="store_true",
                    help="only make the datasets the unfinished runs need (shard by shard; no training)")
    ap.add_argument("--within", type=float, default=None, metavar="HOURS",
                    help="start only the unfinished runs projected (as --estimate) to finish within HOURS "
                         "of wall time, dataset generation not counted")
    ap.add_argument("--extend-kept", action="store_true",
                    help="start only the unfinished runs that extend a finished shorter run whose final "
                         "checkpoint this machine still has (steps=<longer> extension_steps=null; "
                         "hr.sweep.extend), so that none of them trains those steps again")
    ap.add_argument("--estimate", action="store_true",
                    help="only project the unfinished runs' cost from the archived runs' measured rates")
    ap.add_argument("--allow-slow", action="store_true",
                    help="start runs projected to take days even without a GPU")
    ap.add_argument("overrides", nargs="*", help="key=value parameters of the notebooks")
    args = ap.parse_intermixed_args(argv)
    if args.status and (args.within is not None or args.estimate):
        ap.error("--status lists the runs; it does not go with --within or --estimate")
    if args.datasets and (args.status or args.estimate):
        ap.error("--datasets makes the runs' datasets; it does not go with --status or --estimate")
    try:
        overrides = dict(parse_override(o) for o in args.overrides)
        if args.max_runs is not None:
            overrides["max_runs"] = args.max_runs
        cfg, runs_by_id = None, {}
        for nb in args.notebook or ["data_scaling"]:
            nb_cfg, nb_runs = notebook_runs(nb, args.preset, overrides)
            cfg = cfg or nb_cfg
            for r in nb_runs:
                runs_by_id.setdefault(r.id, r)
        runs = list(runs_by_id.values())
        root = workbook.resolve(cfg.runs_root)
        archive = workbook.resolve(cfg.runs_archive) if cfg.runs_archive else None
        status = {r.id: run_status(root, r, archive) for r in runs}
    except ConfigError as e:  # a damaged archived run too
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.extend_kept:
        keep = {r.id for r in extendable(runs, root, status)}
        print(f"--extend-kept: {len(keep)} of {sum(s != 'finished' for s in status.values())} unfinished "
              f"run(s) extend a finished run whose checkpoint is kept in {root}")
        runs = [r for r in runs if r.id in keep or status[r.id] == "finished"]
        status = {r.id: status[r.id] for r in runs}
    counts = {s: sum(v == s for v in status.values()) for s in ("finished", "damaged", "partial", "new")}
    print(f"{len(runs)} runs in {root}: " + ", ".join(f"{n} {s}" for s, n in counts.items()
                                                      if n or s != "damaged"))
    if args.status:
        for r in runs:
            why = damage(root, r) if status[r.id] == "damaged" else None
            print(f"  {status[r.id]:8s} {r.id} {r.label}" + (f": {why} (run again by a sweep)" if why else ""))
        return 0
    measured = costs.measured_costs(archive) if args.within is not None or args.estimate else {}
    if args.within is not None:
        todo = runs_to_start(runs, status, cfg.max_runs)
        fit = costs.runs_within(todo, measured, args.within, cfg.workers)
        blind = next((r for r in todo[fit:fit + 1] if costs.run_hours(r, measured) is None), None)
        print(f"--within {args.within:g}: the first {fit} of {len(todo)} unfinished run(s) "
              f"{'(--max-runs) ' if cfg.max_runs is not None else ''}are projected to finish within "
              f"{args.within:g} h at {cfg.workers} run(s) at a time"
              + (f"; the next, {blind.label}, cannot be projected: no archived run has its settings"
                 if blind is not None else ""))
        if not fit:
            return 0
        cfg = dataclasses.replace(cfg, max_runs=fit)
    if args.estimate:
        todo = runs_to_start(runs, status, cfg.max_runs)
        print(f"projected cost of the {len(todo)} unfinished run(s), at the training rates and evaluation "
              f"times of the CPU runs archived in {archive or 'results/runs'} with the same agent, task "
              "and cost-relevant settings (hr.costs.cost_key):")
        hours = [costs.run_hours(r, measured) for r in todo]
        wall = costs.finish_times([h for h in hours if h is not None], cfg.workers)
        print(costs.projection_text(costs.project(todo, measured), max(wall, default=0.0), cfg.workers))
        return 0
    if args.datasets:
        todo = runs_to_start(runs, status, cfg.max_runs)
        folders = sorted({r.data.folder for r in todo})
        print(f"making the datasets of {len(todo)} unfinished run(s): {', '.join(folders) or 'none'}")
        try:
            errors = ensure_datasets(todo, workers=cfg.generate_workers or cfg.workers, backend=cfg.backend,
                                     ray_address=cfg.ray_address)
        except KeyboardInterrupt as e:
            return exit_status(e, "make the datasets", "interrupted; the shards written so far are kept "
                               "and the next call makes only the rest")
        for why in errors.values():
            print(f"error: {why}", file=sys.stderr)
        return 1 if errors else 0
    try:
        if not args.allow_slow:
            todo = runs_to_start(runs, status, cfg.max_runs)
            workbook.check_time(f"the sweep of {', '.join(args.notebook or ['data_scaling'])} "
                                f"--preset {args.preset}", sum(int(r.train["steps"]) for r in todo),
                                *workbook.archived_cpu_rate())
        report = run_sweep(runs, root, backend=cfg.backend, workers=cfg.workers,
                           ray_address=cfg.ray_address, resources=cfg.resources(),
                           threads_per_run=cfg.threads_per_run, generate_workers=cfg.generate_workers,
                           max_runs=cfg.max_runs, archive=archive)
    except (ConfigError, OSError, KeyboardInterrupt) as e:
        return exit_status(e, f"run the sweep in {root}", "sweep interrupted; its unfinished runs "
                           f"resume from their last checkpoints in {root} next time")
    print(report)
    return 1 if report.failed else 0
