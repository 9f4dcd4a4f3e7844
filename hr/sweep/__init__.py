"""Sweeps: a grid of training runs, cached by identity, run locally or on a Ray cluster.

A *run* is one (agent, task, number of shards, seed, config variant). :func:`expand` turns a grid
into runs with their **fully resolved** configs (the agent's paper config for the task with the
overrides applied, the training-loop settings, the dataset's generation settings); the run's
identity is a hash of all of it (:attr:`Run.id`), so changing any setting makes a new run and
nothing stale is ever reused. Each run lives in its own folder ``<root>/<id>/``:

``run.json``
    the run's spec (written before it starts);
``train.csv``, ``eval.csv``, ``checkpoints/``, ``config.json``
    written by the training function (:func:`train_run`, which calls :func:`hr.train.train`;
    ``eval.csv`` has one row per evaluation with ``step`` and the overall success); the
    training function resumes from ``checkpoints/`` when called again;
``done.json``, ``provenance.json``
    written when the run has finished; ``done.json`` records the rows, last step and SHA-256
    of ``train.csv`` and ``eval.csv`` (:func:`verify_run`). A run is finished only when its
    files match that record (older ``done.json`` files, without it, are checked against the
    steps the run's settings log): a finished run is never run again, a cached one that fails
    the check is moved aside (``<id>.damaged-<time>``, named in the sweep's output) and run
    again, an archived one that fails it is refused (:class:`DamagedRunError`);
``error.txt``
    the traceback of the latest failure (removed when the run finishes);
``sessions.json``
    the :func:`hr.provenance.git_commit` record (and ``started_at``) of each session that
    trained in the folder, appended as it starts: a run resumed across sessions names in its
    ``provenance.json`` the code of the earlier ones (``earlier_sessions``), and
    ``changed_during_run`` compares each with the code at its finish;
``extended.json``
    ``{"id", "step"}`` of the finished shorter run this one started from, with that run's
    provenance (``commit``, ``dirty``, ``dirty_files``, ``versions``, ``device``)
    (:mod:`hr.sweep.extend`: a run with no checkpoint of its own, or only ones before that
    step, starts from the final checkpoint of a finished run in the same root that is the same
    but for fewer ``steps``, when its logs up to there are the longer run's; recorded, with
    ``code_changed``, as ``extended_from`` in ``done.json``'s summary and in
    ``provenance.json`` when the training resumed from it).

:func:`run_sweep` (i) skips finished runs, (ii) generates the datasets the other runs need and
that do not exist yet, once per dataset folder (:func:`ensure_datasets`, through
:func:`hr.envs.generate.generate`), (iii) runs what is left on a backend:

- ``local``: one run at a time in this process (``workers=1``, the default), or ``workers=N``
  spawned worker processes;
- ``ray``: each run is a Ray task with its resource request (``resources``, e.g.
  ``{"num_cpus": 1, "num_gpus": 1}``), on ``ray.init(address=ray_address)``; with no address,
  ``RAY_ADDRESS`` or else a local Ray instance. On a multi-node cluster ``root`` and the dataset
  folders must be on a filesystem every node sees.

A run that raises is reported with its error and the sweep goes on; the returned
:class:`SweepReport` says which runs failed and why. :func:`load_evals` / :func:`load_train`
read whatever has finished into one frame for the tables and figures.

The package is the engine only: it knows no study. Its parts, by what a reader looks for:
:mod:`hr.sweep.runs` (what a run is: settings, identity, the grid), :mod:`hr.sweep.execute` (how
runs execute: folders, verification, archive, datasets, backends) and :mod:`hr.sweep.results`
(reading results back); this module names their public parts. The studies build their runs
with :func:`expand` (``hr/studies/``), and ``python -m hr.sweep --notebook NB``
(``hr/sweep/__main__.py``, the command line of :mod:`hr.studies.cli`) advances the runs of
named notebooks.

Importing it does not import JAX, so spawned workers can set threading flags before JAX starts.
"""

from hr.sweep.execute import (
    DamagedRunError,
    RunResult,
    SweepReport,
    archive_run,
    damage,
    ensure_datasets,
    execute_run,
    extendable,
    files_record,
    finish_run,
    finished_dir,
    run_dir,
    run_status,
    run_sweep,
    runs_to_start,
    set_aside,
    train_run,
    verify_run,
)
from hr.sweep.results import hyperparameter_table, load_evals, load_train
from hr.sweep.runs import (
    ARCHIVED_FILES,
    DONE,
    ERROR,
    NEUTRAL_SETTINGS,
    SPEC,
    SWEEP_VERSION,
    DataSpec,
    Run,
    dataset_for_task,
    default_train_config,
    digest,
    expand,
)

__all__ = [
    "DONE", "SPEC", "ERROR", "ARCHIVED_FILES", "SWEEP_VERSION", "DataSpec", "Run", "RunResult",
    "SweepReport", "dataset_for_task", "expand",
    "run_dir", "run_status", "runs_to_start", "extendable", "finished_dir", "archive_run", "set_aside",
    "DamagedRunError",
    "digest", "files_record", "verify_run", "damage", "NEUTRAL_SETTINGS", "execute_run",
    "finish_run", "train_run", "default_train_config", "ensure_datasets", "run_sweep",
    "load_evals", "load_train", "hyperparameter_table",
]
