"""How runs execute: run folders, their verification and archive, datasets, backends.

Each run lives in its own folder ``<root>/<id>/`` (the files are listed in :mod:`hr.sweep`).
:func:`run_sweep` skips finished runs, generates the datasets the others need
(:func:`ensure_datasets`) and runs what is left on a backend (``local`` processes or Ray),
reporting each failure and going on (:class:`SweepReport`). :func:`execute_run` /
:func:`finish_run` run one folder in this process.

JAX is imported lazily (the training function, :func:`train_run`, imports :mod:`hr.train`
when it runs), so that spawned workers can set threading flags before JAX starts.
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import datetime as _dt
import hashlib
import importlib
import json
import multiprocessing as mp
import os
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import pandas as pd

from hr import locks, provenance
from hr import progress as hr_progress
from hr.config import ConfigError, build, logged_steps
from hr.envs.generate import generate
from hr.locks import LockedError as _Busy
from hr.provenance import shown_path
from hr.sweep import extend
from hr.sweep.runs import ARCHIVED_FILES, DONE, ERROR, LOCK, SESSIONS, SPEC, DataSpec, Run, RunFn, _jsonable
from hr.tasks import Task

__all__ = [
    "run_dir", "DamagedRunError", "files_record", "verify_run", "damage", "finished_dir",
    "run_status", "set_aside", "archive_run", "RunResult", "execute_run", "finish_run", "train_run",
    "ensure_datasets", "SweepReport", "run_sweep",
]

# --------------------------------------------------------------------------------------------
# Run folders
# --------------------------------------------------------------------------------------------


def run_dir(root: str | os.PathLike, run: Run) -> Path:
    return Path(root) / run.id


class DamagedRunError(ConfigError):
    """An archived run is marked finished but its files do not match its ``done.json``."""


# The files of a finished run that done.json vouches for.
VERIFIED_FILES = ("train.csv", "eval.csv")


def _csv_record(path: Path) -> dict:
    """Rows (without the header), last step and SHA-256 of a run's CSV log."""

    data = path.read_bytes()
    header, *rows = list(csv.reader(data.decode("utf-8", errors="replace").splitlines())) or [[]]
    rows = [r for r in rows if r]
    col = header.index("step") if "step" in header else 0
    last = rows[-1][col] if rows and len(rows[-1]) > col else None
    return {"rows": len(rows), "last_step": int(last) if last and last.isdigit() else None,
            "sha256": hashlib.sha256(data).hexdigest()}


def files_record(d: Path, names: Sequence[str] = VERIFIED_FILES) -> dict:
    """What ``done.json`` records of a finished run's logs: ``{name: {rows, last_step,
    sha256}}`` for each of ``names`` (CSV files with a header) that exists."""
    return {name: _csv_record(d / name) for name in names if (d / name).is_file()}


def _steps_of(path: Path) -> list[int] | None:
    try:
        with path.open(newline="") as f:
            return [int(r["step"]) for r in csv.DictReader(f)]
    except (OSError, KeyError, TypeError, ValueError):
        return None


def _verify_old_format(d: Path, train: Mapping[str, Any]) -> str | None:
    """A done.json written before it recorded the logs: the logs must hold exactly the steps
    the run's settings write (:func:`hr.config.logged_steps`). Settings without ``steps``,
    ``log_interval`` and ``eval_interval`` (a custom training function's) cannot be checked."""
    if not all(isinstance(train.get(k), int) for k in ("steps", "log_interval", "eval_interval")):
        return None
    want = dict(zip(("train.csv", "eval.csv"), logged_steps(
        train["steps"], train["log_interval"], train["eval_interval"], int(train.get("eval_from", 1)),
        train.get("eval_at") or ())))
    for name, steps in want.items():
        got = _steps_of(d / name)
        if got is None:
            return f"{name} is missing or unreadable"
        if got != steps:
            return (f"{name} has {len(got)} rows up to step {got[-1] if got else '-'}, the run's "
                    f"settings write {len(steps)} up to step {steps[-1] if steps else '-'}")
    return None


def verify_run(d: str | os.PathLike, run: Run | None = None) -> str | None:
    """Why the run folder ``d`` that has a ``done.json`` is not a finished run (None: it is):
    its logs must match what ``done.json`` records of them (rows, last step, SHA-256), or, for
    a ``done.json`` from before that record, hold the steps the run's settings (``run``, else
    its ``run.json``) write."""
    d = Path(d)
    try:
        done = json.loads((d / DONE).read_text())
        if not isinstance(done, dict):
            raise ValueError("not a mapping")
    except (OSError, ValueError) as e:
        return f"{DONE} is unreadable ({e})"
    record = done.get("files")
    if record is None:
        if run is not None:
            train = dict(run.train)
        else:
            try:
                train = json.loads((d / SPEC).read_text())["train"]
            except (OSError, ValueError, KeyError, TypeError):
                return None
        return _verify_old_format(d, train)
    for name, want in record.items():
        path = d / name
        if not path.is_file():
            return f"{name} is missing ({DONE} records {want.get('rows')} rows)"
        got = _csv_record(path)
        for key, what in (("rows", "rows"), ("last_step", "as its last step")):
            if got[key] != want.get(key):
                return f"{name} has {got[key]} {what}, {DONE} records {want.get(key)}"
        if got["sha256"] != want.get("sha256"):
            return f"{name} differs from the file {DONE} records (SHA-256)"
    return None


def damage(root: str | os.PathLike, run: Run) -> str | None:
    """Why the cached run under ``root`` is marked finished but is not (None: it is finished,
    or not marked so)."""
    d = run_dir(root, run)
    return verify_run(d, run) if (d / DONE).is_file() else None


def finished_dir(root: str | os.PathLike, run: Run, archive: str | os.PathLike | None = None):
    """The folder holding the finished run: ``<root>/<id>`` or else ``<archive>/<id>`` (the
    copy of its small files kept in git, see :func:`archive_run`); None if it is not
    finished. A folder counts only when its files pass :func:`verify_run`; an archived run
    that fails it raises :class:`DamagedRunError` (a cached one is not finished: the sweep
    runs it again)."""
    d = run_dir(root, run)
    if (d / DONE).is_file() and verify_run(d, run) is None:
        return d
    if archive is not None and (run_dir(archive, run) / DONE).is_file():
        d = run_dir(archive, run)
        why = verify_run(d, run)
        if why is not None:
            shown = shown_path(d, root=Path.cwd())
            raise DamagedRunError(
                f"archived run {run.id} ({run.label}) in {shown} is damaged: {why}; restore it "
                f"(git checkout -- {shown}) or delete that folder to train the run again")
        return d
    return None


def run_status(root: str | os.PathLike, run: Run, archive: str | os.PathLike | None = None) -> str:
    """``'finished'`` (a verified ``done.json`` under ``root`` or ``archive``), ``'damaged'``
    (marked finished under ``root``, failing :func:`verify_run`: it is run again),
    ``'partial'`` (started: its folder exists) or ``'new'``. A damaged archived run raises
    :class:`DamagedRunError`."""
    if finished_dir(root, run, archive) is not None:
        return "finished"
    if damage(root, run) is not None:
        return "damaged"
    return "partial" if run_dir(root, run).exists() else "new"


def runs_to_start(runs: Sequence[Run], status: Mapping[str, str], max_runs: int | None = None) -> list[Run]:
    """The runs a sweep starts, in the order given: those whose ``status`` (run id to
    :func:`run_status`) is not ``'finished'``, the first ``max_runs`` of them when that is set."""
    todo = [r for r in runs if status[r.id] != "finished"]
    return todo if max_runs is None else todo[: max(0, int(max_runs))]


def extendable(runs: Sequence[Run], root: str | os.PathLike, status: Mapping[str, str]) -> list[Run]:
    """The unfinished ``runs``, in the order given, that extend a finished run under ``root``
    (:func:`hr.sweep.extend.extension_source`) without training its steps again: that run's
    final checkpoint is kept and it can seed them, or their own newest checkpoint is already at
    or past its last step (seeded, then cut short). A checkpoint lives only in the cache of
    the machine that wrote it, so these are the extensions to train while it is there."""
    from hr.checkpoints import latest_step  # JAX: lazily

    out = []
    for r in runs:
        if status[r.id] == "finished":
            continue
        found = extend.extension_source(r, root, verify_run)
        if found is None:
            continue
        short, _, why = found
        own = latest_step(run_dir(root, r) / "checkpoints") if status[r.id] == "partial" else None
        if why is None or (own is not None and own >= int(short.train["steps"])):
            out.append(r)
    return out


def set_aside(root: str | os.PathLike, run: Run) -> Path | None:
    """Move a damaged cached run's folder to ``<root>/<id>.damaged-<UTC time>`` (nothing is
    deleted), so that it is trained again from the start; returns where it went (None: it
    was not damaged, or another process moved it first)."""
    d = run_dir(root, run)
    if damage(root, run) is None:
        return None
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%S")
    dst = d.with_name(f"{d.name}.damaged-{stamp}-{os.getpid()}")
    try:
        os.rename(d, dst)
    except FileNotFoundError:
        return None
    return dst


def archive_run(root: str | os.PathLike, run: Run, archive: str | os.PathLike) -> Path | None:
    """Copy the small files of a finished run (:data:`ARCHIVED_FILES`: spec, CSVs, provenance;
    no checkpoints) to ``<archive>/<id>/``, atomically (``done.json`` last). Committed to git,
    the archive lets a sweep on a fresh machine (empty cache) skip the run and the notebooks
    draw it. Returns the archived folder, or None if the run is not finished under ``root``."""

    src = run_dir(root, run)
    if not (src / DONE).is_file() or verify_run(src, run) is not None:
        return None
    dst = run_dir(archive, run)
    dst.mkdir(parents=True, exist_ok=True)
    for name in sorted(ARCHIVED_FILES, key=lambda n: n == DONE):
        if (src / name).is_file():
            tmp = dst / f".{name}.{os.getpid()}.tmp"
            # folders of this checkout are written relative to it
            if not (name.endswith(".json") and provenance.rewrite_json_paths(src / name, tmp)):
                shutil.copyfile(src / name, tmp)
            os.replace(tmp, dst / name)
    return dst


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_jsonable(obj), indent=2, default=str) + "\n")
    os.replace(tmp, path)


def _run_lock(d: Path):
    """Keep two sweeps from training the same run at once (:func:`hr.locks.hold`). A lock left
    by a dead process on this host is taken over; a lock from another host is taken over too
    (a crashed node would otherwise block the run forever), so do not start two sweeps of one
    grid on two nodes."""
    return locks.hold(d, "a sweep run", name=LOCK, other_hosts="take over")


@dataclasses.dataclass
class RunResult:
    """What happened to one run in a sweep."""

    run_id: str
    label: str
    status: str  # "finished" (ran now), "skipped" (already finished), "failed", "busy"
    seconds: float = 0.0
    error: str | None = None
    traceback: str | None = None
    summary: dict | None = None


def _session_records(d: Path) -> list[dict]:
    """The records in ``d``'s :data:`SESSIONS` of the sessions that trained there before."""
    try:
        records = json.loads((d / SESSIONS).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return []
    return [r for r in records if isinstance(r, dict)] if isinstance(records, list) else []


def _resolve_fn(run_fn: RunFn | str | None) -> RunFn:
    if run_fn is None:
        run_fn = "hr.sweep.execute:train_run"
    if isinstance(run_fn, str):
        module, _, attr = run_fn.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise ConfigError(f"run function '{run_fn}' cannot be imported: {e}") from e
    return run_fn


def execute_run(run: Run, root: str | os.PathLike, run_fn: RunFn | str | None = None,
                env: Mapping[str, str] | None = None,
                verified: Sequence[str] = VERIFIED_FILES) -> RunResult:
    """Train (or resume) one run in its folder and mark it finished; never raises for a
    failure of the run itself: it is returned (and written to ``error.txt``).

    ``run_fn(run, run_dir)`` does the work: it writes ``train.csv`` / ``eval.csv`` and keeps
    checkpoints in ``run_dir``, resuming from them, and returns a small dict of summary values.
    ``done.json`` then vouches for the CSV logs named in ``verified`` (:func:`verify_run`).
    ``run`` may be any object with ``id``, ``label`` and ``to_json()`` whose folder's logs are
    listed in ``verified`` (the toy study's training groups are).
    """
    for k, v in (env or {}).items():
        os.environ.setdefault(k, v)
    d = run_dir(root, run)
    set_aside(root, run)  # a damaged finished run is trained again from the start
    if (d / DONE).is_file():
        return RunResult(run.id, run.label, "skipped")
    t0 = time.time()
    try:
        d.mkdir(parents=True, exist_ok=True)
        with _run_lock(d):
            if (d / DONE).is_file():  # finished by another sweep while we waited
                return RunResult(run.id, run.label, "skipped")
            _write_json(d / SPEC, run.to_json())

            # The tree the run started from is the code it ran; a change while it trained is
            # recorded beside it (changed_during_run, with the tree at the end). Each session's
            # tree is kept in sessions.json before it trains, so that a run resumed later names
            # the code of every session it holds steps of.
            started = provenance.git_commit()
            started_at = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            earlier = _session_records(d)
            _write_json(d / SESSIONS, [*earlier, {**started, "started_at": started_at}])
            fn = _resolve_fn(run_fn)
            summary = fn(run, d) or {}
            seconds = time.time() - t0
            ended = provenance.git_commit()
            # a run that started over (no checkpoint to resume) holds nothing of earlier sessions
            earlier = earlier if isinstance(summary, Mapping) and summary.get("resumed_from") else []
            sessions = [*provenance.resumed_sessions_s(d, summary), seconds]  # a resumed run's, then this one
            timing = {"wall_time_s": round(sum(sessions), 2), "sessions_s": [round(x, 2) for x in sessions]}
            _write_json(d / "provenance.json", {
                **started, "run": run.id, "versions": provenance.package_versions(),
                "device": provenance.device_info(), **timing,
                "started_at": started_at,  # the last session's (sessions_s has each one's time)
                "finished_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                **({"earlier_sessions": earlier} if earlier else {}),
                "changed_during_run": any(extend.code_changed(s, ended) for s in [*earlier, started]),
                **({"at_finish": ended} if ended != started else {}),
                # what a training run read (train_run: the SHA-256 of its shards' arrays) and
                # a run seeded from a shorter finished one (hr.sweep.extend)
                **{k: summary[k] for k in ("data_sha256", "extended_from")
                   if isinstance(summary, Mapping) and k in summary}})
            files = files_record(d, verified)
            _write_json(d / DONE, {"id": run.id, "label": run.label, "summary": summary, **timing,
                                   "last_step": max((f["last_step"] or 0 for f in files.values()),
                                                    default=None),
                                   "files": files})
            with contextlib.suppress(FileNotFoundError):
                (d / ERROR).unlink()
            return RunResult(run.id, run.label, "finished", seconds, summary=_jsonable(summary))
    except _Busy as e:
        return RunResult(run.id, run.label, "busy", time.time() - t0, error=str(e))
    except Exception as e:  # noqa: BLE001 - a failed run is reported, the sweep goes on
        tb = traceback.format_exc()
        with contextlib.suppress(OSError):
            (d / ERROR).write_text(tb)
        return RunResult(run.id, run.label, "failed", time.time() - t0,
                         error=f"{type(e).__name__}: {e}", traceback=tb)


def finish_run(run: Run, root: str | os.PathLike, run_fn: RunFn,
               verified: Sequence[str] = VERIFIED_FILES) -> tuple[Path, bool]:
    """The folder of ``run`` under ``root``, finished, and whether it was already (``True``:
    a verified ``done.json``, :func:`finished_dir`); else trained now, in this process, by
    :func:`execute_run`. For callers that train in-process (the toy study's groups): a failure
    of the run raises its own exception, a folder held by another process :class:`LockedError`."""
    root = Path(root)
    if finished_dir(root, run) is not None:
        return run_dir(root, run), True
    raised: list[Exception] = []

    def fn(r, d):
        try:
            return run_fn(r, d)
        except Exception as e:
            raised.append(e)
            raise

    res = execute_run(run, root, fn, verified=verified)
    if res.status == "failed":
        raise raised[0] if raised else RuntimeError(f"{run.label}: {res.error}")
    if res.status == "busy":
        raise _Busy(f"{run.label}: {res.error}")
    return run_dir(root, run), res.status == "skipped"


# --------------------------------------------------------------------------------------------
# Datasets
# --------------------------------------------------------------------------------------------


def ensure_datasets(runs: Iterable[Run], workers: int = 1, backend: str = "local",
                    ray_address: str | None = None, progress: bool = True) -> dict[str, str]:
    """Make the shards the runs need that do not exist yet: once per dataset folder, up to the
    largest number of shards any run asks of it. Returns ``{folder: error}`` for the folders
    that could not be made or found (their runs cannot run); empty when all is well."""
    from hr import data as hr_data  # JAX: lazily, after a worker's thread flags (module docstring)

    need: dict[str, tuple[DataSpec, int]] = {}
    for r in runs:
        spec, k = need.get(r.data.folder, (r.data, 0))
        # The goal-conditioned and single-task names of a task read the same shards.
        if dataclasses.replace(spec, dataset_name="") != dataclasses.replace(r.data, dataset_name=""):
            raise ConfigError(f"dataset folder {r.data.folder} is used with two different "
                              f"settings: {spec} and {r.data}")
        need[r.data.folder] = (spec, max(k, int(r.num_shards)))
    errors = {}
    for folder, (spec, k) in need.items():
        try:
            if spec.generate:
                generate(Task.parse(spec.task), folder, num_shards=k, episodes_per_shard=spec.episodes_per_shard,
                         episode_length=spec.episode_length, seed=spec.seed, workers=workers,
                         backend=backend, ray_address=ray_address, progress=progress)
            hr_data.shard_paths(folder, k)
            hr_data.shard_paths(folder, k, split="val")
        except Exception as e:  # noqa: BLE001 - reported per dependent run
            errors[folder] = f"dataset {spec.dataset_name} in {folder}: {type(e).__name__}: {e}"
    return errors


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------


def _thread_env(threads: int | None) -> dict[str, str]:
    """Environment that limits one run's JAX/XLA CPU threads (for several runs per machine)."""
    if not threads:
        return {}
    flags = os.environ.get("XLA_FLAGS", "")
    flags += f" --xla_cpu_multi_thread_eigen={'true' if threads > 1 else 'false'}"
    flags += f" intra_op_parallelism_threads={threads}"
    return {"XLA_FLAGS": flags.strip(), "OMP_NUM_THREADS": str(threads),
            "OPENBLAS_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}


def _init_worker(env: Mapping[str, str], parent_pid: int | None = None) -> None:
    """A local worker's set-up: the thread settings, and a watchdog that ends the worker when
    the sweep process that started it is gone (killed, or stopped with Ctrl-C): without it the
    orphaned workers would go on through the runs queued for them. A run stopped this way
    resumes from its last checkpoint next time."""
    os.environ.update(env)
    if parent_pid is None:
        return

    def watch():
        while True:
            time.sleep(_WATCHDOG_S)
            if os.getppid() != parent_pid:
                os._exit(3)

    threading.Thread(target=watch, name="sweep-parent-watchdog", daemon=True).start()


_WATCHDOG_S = 1.0  # how often a local worker checks that its sweep process is alive


def _run_local(runs, root, run_fn, workers, env, on_result):
    """Run ``runs`` here, ``workers`` at a time (each in its own process when more than one),
    calling ``on_result`` with each run's :class:`RunResult` as it ends. A worker that dies
    (killed, out of memory) breaks the pool: its run and the pool's other unfinished runs are
    reported as failed, naming the dead worker, its signal and its run (:func:`_worker_death`)."""
    if workers <= 1:
        for r in runs:
            on_result(execute_run(r, root, run_fn))
        return

    ctx = mp.get_context("spawn")  # JAX and MuJoCo must not be forked
    with ProcessPoolExecutor(max_workers=min(workers, len(runs)), mp_context=ctx,
                             initializer=_init_worker, initargs=(dict(env), os.getpid())) as pool:
        futures = {pool.submit(execute_run, r, str(root), run_fn): r for r in runs}
        order = {f: i for i, f in enumerate(futures)}
        pending, deaths, woken = set(futures), None, False
        while pending:
            done, pending = wait(pending, timeout=_POOL_POLL_S, return_when=FIRST_COMPLETED)
            if not done and not woken and _a_worker_exited(pool):
                # The pool's manager thread learns of a death from the workers' sentinels, but
                # it can have started waiting before it knew of the worker it started last
                # (CPython starts a worker on demand just after waking that thread, and with
                # no run left to submit nothing wakes it again): it would not see that
                # worker's death until another run ends, hours later. A submission wakes it,
                # it looks at every worker, finds the dead one and fails the unfinished runs.
                with contextlib.suppress(BrokenProcessPool, RuntimeError):
                    pool.submit(int)  # a no-op
                woken = True
            for f in sorted(done, key=order.get):
                r = futures[f]
                try:
                    on_result(f.result())
                except Exception as e:  # noqa: BLE001 - a worker died (killed, out of memory)
                    deaths = deaths if deaths is not None else _pool_deaths(pool)
                    on_result(RunResult(r.id, r.label, "failed",
                                        error=_worker_death(deaths, root, r, e),
                                        traceback=traceback.format_exc()))


_POOL_POLL_S = 1.0  # how often a local sweep checks that its workers are alive


def _a_worker_exited(pool) -> bool:
    """Whether a worker process of ``pool`` has ended (they only end when the pool shuts down
    or when they die)."""
    return any(p.exitcode is not None for p in list((getattr(pool, "_processes", None) or {}).values()))


def _pool_deaths(pool, wait: float = 10.0) -> dict[int, int]:
    """``{pid: exitcode}`` of the workers of a broken pool that were killed: the pool learns
    of a death from the process's pipe, a moment before its exit status can be read, and then
    stops the other workers (SIGTERM), so this waits up to ``wait`` seconds for every worker's
    exit status; those the pool stopped are left out when another death explains the break."""

    procs = dict(getattr(pool, "_processes", None) or {})
    deadline = time.monotonic() + wait
    while True:
        for p in procs.values():
            p.join(timeout=0.05)
        if all(p.exitcode is not None for p in procs.values()) or time.monotonic() > deadline:
            break
    dead = {pid: p.exitcode for pid, p in procs.items() if p.exitcode not in (None, 0)}
    killed = {pid: code for pid, code in dead.items() if code != -signal.SIGTERM}
    return killed or dead


def _worker_death(dead: Mapping[int, int], root, run: Run, error: BaseException) -> str:
    """What a run that a worker process did not return says: which worker died (``dead``:
    :func:`_pool_deaths`), of which signal (or exit status), and which run it was running (its
    run folder's lock names the worker's process id). The other runs of a pool that broke are
    named as stopped by it."""
    if not dead:
        return f"worker died: {type(error).__name__}: {error}"
    holder = locks.holder(run_dir(root, run), LOCK) or {}
    if holder.get("pid") in dead:
        pid = holder["pid"]
        return (f"worker process {pid} running run {run.id} was killed by "
                f"{locks.describe_exit(dead[pid])}; run the sweep again to resume it")
    killed = []
    for pid, code in sorted(dead.items()):
        ran = [d.name for d in Path(root).iterdir()
               if d.is_dir() and (locks.holder(d, LOCK) or {}).get("pid") == pid]
        killed.append(f"process {pid}" + (f" (run {ran[0]})" if ran else "")
                      + f" by {locks.describe_exit(code)}")
    return (f"stopped: the sweep's worker pool broke when a worker was killed ({'; '.join(killed)}); "
            "run the sweep again to resume it")


def _import_ray():
    try:
        import ray  # optional dependency (pip install '.[ray]')
    except ImportError as e:
        raise ConfigError("backend 'ray' needs Ray, an optional extra: pip install -e '.[ray]' "
                          "(or pip install 'ray[default]')") from e
    return ray


def _ensure_ray(ray_address: str | None):
    ray = _import_ray()
    if not ray.is_initialized():
        # address=None: RAY_ADDRESS if set, else a local instance (stopped at exit).
        ray.init(address=ray_address, ignore_reinit_error=True, log_to_driver=False)
    return ray


def _run_ray(runs, root, run_fn, resources, env, ray_address, on_result):
    ray = _ensure_ray(ray_address)
    resources = dict(resources or {"num_cpus": 1})
    opts = {k: v for k, v in resources.items() if k in ("num_cpus", "num_gpus", "memory", "resources")}
    extra = set(resources) - set(opts)
    if extra:
        raise ConfigError(f"unknown Ray resource key(s) {sorted(extra)}; "
                          "known: num_cpus, num_gpus, memory, resources")
    if env:
        opts["runtime_env"] = {"env_vars": dict(env)}
    task = ray.remote(max_retries=0)(execute_run).options(**opts)
    refs = {task.remote(r, str(root), run_fn): r for r in runs}
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        r = refs[done[0]]
        try:
            on_result(ray.get(done[0]))
        except Exception as e:  # noqa: BLE001 - the task's worker died, or Ray lost it
            on_result(RunResult(r.id, r.label, "failed", error=f"ray task failed: {type(e).__name__}: {e}",
                                traceback=traceback.format_exc()))


@dataclasses.dataclass
class SweepReport:
    """The outcome of :func:`run_sweep`, one :class:`RunResult` per run of the grid."""

    results: list[RunResult]
    wall_seconds: float = 0.0

    def by_status(self, status: str) -> list[RunResult]:
        return [r for r in self.results if r.status == status]

    @property
    def failed(self) -> list[RunResult]:
        return self.by_status("failed")

    @property
    def ran(self) -> list[RunResult]:
        return self.by_status("finished")

    @property
    def skipped(self) -> list[RunResult]:
        return self.by_status("skipped")

    @property
    def ok(self) -> bool:
        return not self.failed and not self.by_status("busy")

    def frame(self):
        return pd.DataFrame([{"run": r.run_id, "label": r.label, "status": r.status,
                              "seconds": round(r.seconds, 1), "error": r.error or ""}
                             for r in self.results],
                            columns=["run", "label", "status", "seconds", "error"])

    def __str__(self) -> str:
        counts = {s: len(self.by_status(s)) for s in ("finished", "skipped", "failed", "busy")}
        lines = [f"{len(self.results)} run(s): {counts['finished']} ran, {counts['skipped']} already "
                 f"finished, {counts['failed']} failed, {counts['busy']} busy elsewhere "
                 f"({self.wall_seconds:.0f} s)"]
        for r in self.failed + self.by_status("busy"):
            lines.append(f"  {r.status.upper()} {r.run_id} {r.label}: {r.error}")
        return "\n".join(lines)


def run_sweep(
    runs: Sequence[Run],
    root: str | os.PathLike = "cache/runs",
    *,
    backend: str = "local",
    workers: int = 1,
    ray_address: str | None = None,
    resources: Mapping[str, Any] | None = None,
    threads_per_run: int | None = None,
    run_fn: RunFn | str | None = None,
    generate_workers: int | None = None,
    max_runs: int | None = None,
    progress: bool = True,
    archive: str | os.PathLike | None = None,
) -> SweepReport:
    """Run every unfinished run of ``runs`` (see the module docstring); returns the report.

    ``max_runs`` caps how many unfinished runs this call starts (the rest stay for the next
    call), so a long sweep can be spread over sessions; finished runs are never redone.
    ``run_fn`` is the per-run training function (default :func:`train_run`), a callable or
    ``'module:function'``; it must be importable by the workers for ``workers > 1`` or Ray.
    ``archive``: a folder (e.g. ``results/runs``, kept in git) where each run that finishes is
    archived (:func:`archive_run`) and where finished runs are also looked up.
    """
    if backend not in ("local", "ray"):
        raise ConfigError(f"parameter 'backend' must be 'local' or 'ray', got {backend!r}")
    if int(workers) < 1:
        raise ConfigError(f"parameter 'workers' must be >= 1, got {workers}")
    if backend == "ray":
        _import_ray()  # fail before any work
    if isinstance(run_fn, str) or run_fn is None:
        _resolve_fn(run_fn)  # an unimportable function fails here, not once per run
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    results: dict[str, RunResult] = {}
    todo = []
    by_id = {r.id: r for r in runs}

    for r in runs:
        status = run_status(root, r, archive)
        if status == "finished":
            if archive is not None and finished_dir(root, r) is not None:
                archive_run(root, r, archive)  # finished before archiving was asked for
            results[r.id] = RunResult(r.id, r.label, "skipped")
            continue
        if status == "damaged":
            why = damage(root, r)
            moved = set_aside(root, r)
            if moved is not None:
                hr_progress.note(f"run {r.id} ({r.label}) failed its check ({why}): moved to "
                                 f"{moved} and run again", desc="sweep")
        todo.append(r)
    if max_runs is not None:
        todo = todo[: max(0, int(max_runs))]
    if results and progress:  # finished work is one line, not a bar
        hr_progress.note(f"{len(results)} of {len(runs)} runs already finished (skipped)", desc="sweep")
    bar = hr_progress.bar(total=len(todo), desc=f"sweep: {len(todo)} runs to do", unit="runs",
                          disable=not progress or not todo)
    # Runs start in the order given, `workers` at a time (Ray: as resources allow): the first
    # unfinished ones are those running now.
    pending = list(todo)
    at_once = len(todo) if backend == "ray" else int(workers)

    def show_running():
        now = [r.label for r in pending[:at_once]]
        queued = len(pending) - len(now)
        bar.set_postfix_str(f"running: {'; '.join(now)}" + (f" (+{queued} queued)" if queued else "")
                            if now else "")

    def on_result(res: RunResult):
        results[res.run_id] = res
        if archive is not None and res.status == "finished":
            archive_run(root, by_id[res.run_id], archive)
        pending[:] = [r for r in pending if r.id != res.run_id]
        show_running()
        bar.update(1)
        if res.status != "finished":
            bar.write(f"{res.status}: {res.label} ({res.run_id}): {res.error}")

    if todo:
        errors = ensure_datasets(todo, workers=generate_workers or workers, backend=backend,
                                 ray_address=ray_address, progress=progress)
        ready = []
        for r in todo:
            if r.data.folder in errors:
                on_result(RunResult(r.id, r.label, "failed", error=errors[r.data.folder]))
            else:
                ready.append(r)
        env = _thread_env(threads_per_run)
        show_running()
        if ready and backend == "ray":
            _run_ray(ready, root, run_fn, resources, env, ray_address, on_result)
        elif ready:
            if workers <= 1 and env:
                os.environ.update(env)
            _run_local(ready, root, run_fn, int(workers), env, on_result)
    bar.close()
    order = [r.id for r in runs]
    listed = [results[i] for i in order if i in results]
    return SweepReport(listed, time.time() - t0)



def train_run(run: Run, d: Path, stop_after: int | None = None) -> dict:
    """The per-run function of a sweep: :func:`hr.train.train` with the run's settings, its
    folder as ``out`` (train.csv, eval.csv, checkpoints/), resuming from its newest checkpoint.
    A run with no checkpoint of its own, or only ones before the last step ``N`` of a finished
    run in the same root that is the same but shorter, starts from that run's checkpoint of
    ``N`` (:mod:`hr.sweep.extend`) and says so in one line (naming the commit that trained the
    first ``N`` steps when it is not this one); its summary (done.json, provenance.json) then
    has ``extended_from``: ``{id, step}``, that run's provenance and ``code_changed``, when the
    training did resume from that step (or from a later checkpoint of a session that did).
    ``stop_after`` ends the session early as if killed there (tests); the run is then not
    finished and this raises."""
    # JAX: lazily, after a worker's thread flags (module docstring)
    from hr import data as hr_data
    from hr import train
    from hr.methods import AGENTS

    current = provenance.git_commit()  # the tree this session trains with
    own = train._latest_checkpoint(d)
    extended = _read_extended(d / extend.EXTENDED)
    if extended is not None and "commit" not in extended:  # a seed recorded before origins were
        extended = {**extended, **extend.origin(d.parent / str(extended.get("id")))}
    if own is None or (extended is not None and own < extended["step"]):
        # A seed whose checkpoint never landed, or one this folder no longer descends from.
        with contextlib.suppress(FileNotFoundError):
            (d / extend.EXTENDED).unlink()
        extended = None
    found = extend.extension_source(run, d.parent, verify_run)
    if found is not None:
        short, src, why = found
        n = int(short.train["steps"])
        start = "the start" if own is None else f"its own checkpoint of step {own:,}"
        if why is None and (own is None or own < n):
            try:
                extended = extend.seed(d, short, src)
            except extend.SeedRefused as e:
                hr_progress.note(f"run {run.id} ({run.label}) trains from {start}, not from the "
                                 f"finished run {short.id} of {n:,} steps: {e}", desc="sweep")
            else:
                replaced = "" if own is None else f", in place of its own checkpoint of step {own:,}"
                hr_progress.note(f"run {run.id} ({run.label}) extends the finished run {short.id} "
                                 f"from its step {n:,}{replaced}"
                                 f"{extend.trained_at(extended, current)}", desc="sweep")
        elif why is not None and own is None:
            hr_progress.note(f"run {run.id} ({run.label}) trains from the start, not from the "
                             f"finished run {short.id} of {n:,} steps: {why}", desc="sweep")

    values = {**run.train, **dict(run.execution), "env": run.data.dataset_name,
              "data": run.data.folder, "agent": run.agent, "shards": run.num_shards,
              "out": str(d), "seed": run.seed}
    cfg = build(train.TrainConfig, values)
    agent_cfg = build(AGENTS[run.agent].Config, dict(run.agent_config))
    # What the run trains on, by content: runs of one dataset trained in different sessions
    # (each regenerates it from its seed) can be checked to have seen the same data.
    data_sha256 = hr_data.content_digest([*hr_data.shard_paths(cfg.data, cfg.shards),
                                          *hr_data.shard_paths(cfg.data, cfg.shards, split="val")])
    res = train.train(cfg, agent_cfg, stop_after=stop_after)
    if extended is not None and (res.resumed_from is None or res.resumed_from < extended["step"]):
        # Not resumed from the seed after all (its checkpoint was not the newest complete one).
        with contextlib.suppress(FileNotFoundError):
            (d / extend.EXTENDED).unlink()
        extended = None
    if res.steps < cfg.steps:
        raise RuntimeError(f"training stopped at step {res.steps} of {cfg.steps}")
    last = res.eval_rows[-1] if res.eval_rows else {}
    if extended is not None:
        extended = {**extended, "code_changed": extend.code_changed(extended, current)}
    return {"steps": res.steps, "resumed_from": res.resumed_from, "seconds": round(res.seconds, 1),
            "final_success": float(last["eval/overall_success"]) if last else None,
            "data_sha256": data_sha256,
            **({"extended_from": extended} if extended else {})}


def _read_extended(path: Path) -> dict | None:
    """The record of a seed (:data:`hr.sweep.extend.EXTENDED`), None when there is none or it
    is unreadable."""
    try:
        record = json.loads(path.read_text())
        return record if isinstance(record, dict) and isinstance(record.get("step"), int) else None
    except (OSError, ValueError):
        return None
