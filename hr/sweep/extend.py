"""Extending a finished run: a longer run starts from the final checkpoint of a shorter one.

A study that trains until its learning curves level off may find that a run needs more steps
than it was given. The longer run is a new run (``train.steps`` is part of its identity), but
its first ``N`` steps are those of the finished ``N``-step run: when the sweep starts it with
no checkpoint of its own, :func:`extension_source` looks under the runs root for a finished
run that is the same in every setting but ``steps`` (and ``eval_at`` entries after step
``N``), and :func:`seed` copies that run's checkpoint of step ``N`` and its ``train.csv`` /
``eval.csv`` into the new folder, from which training resumes as after a kill
(:func:`hr.train.train`). The shorter run's folder is only read; it stays finished.

Why the result is the longer run's, bit for bit: the batch of step ``i`` is drawn with
``fold_in(key, i)``, every other random number lives in the checkpointed agent, the shard of a
step is a function of the step alone, and no agent reads the total number of steps (there is
no learning-rate schedule over ``steps``; target networks update every step). What ``steps``
does change before step ``N`` is the loop's events: the ``N``-step run logs, evaluates and
saves at ``N``, its last step. So an extension needs (:func:`schedule_refusal`) the shorter
run's ``train.csv`` and ``eval.csv`` steps to be exactly the longer run's up to ``N``; ``N``,
logged by both, is then an event of the longer run (its chunks of fused steps end at the same
steps; they give the same numbers either way, as resuming at any checkpoint does).

A run that holds a checkpoint of its own before ``N`` (a session cut short) is seeded the same
way, its own checkpoints and logs replaced. Steps ``1..N`` were trained by the shorter run,
perhaps at another commit: the seeded run's ``extended_from`` records that run's provenance
(:func:`origin`) and whether its training code differs (:func:`code_changed`); the run id does
not change with the code, as no run's does.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from hr import provenance
from hr.config import logged_steps
from hr.sweep.runs import DONE, SPEC, Run

__all__ = ["EXTENDED", "FREE_SETTINGS", "schedule_refusal", "extension_source", "origin", "code_changed",
           "trained_at", "SeedRefused", "seed"]

# What a run seeded from a shorter one records in its folder (and, through the training
# function's summary, in its done.json and provenance.json): {"id": ..., "step": N, and the
# short run's provenance: commit, dirty, dirty_files, versions, device}.
EXTENDED = "extended.json"
# The training settings in which a shorter finished run may differ from the run it seeds.
FREE_SETTINGS = ("steps", "eval_at")


def _reduced(run: Run) -> dict:
    identity = run.identity()
    identity["train"] = {k: v for k, v in identity["train"].items() if k not in FREE_SETTINGS}
    return identity


def _loop_config(train: Mapping[str, Any]):
    """The :class:`hr.train.TrainConfig` of the loop's schedule (not validated: only the
    intervals are read)."""
    from hr.train import TrainConfig  # JAX: lazily (hr.sweep's module docstring)

    fields = {f.name for f in dataclasses.fields(TrainConfig)}
    values = {k: (tuple(v) if k == "eval_at" else v) for k, v in train.items() if k in fields}
    return dataclasses.replace(TrainConfig(), **values)


def schedule_refusal(short: Mapping[str, Any], long: Mapping[str, Any]) -> str | None:
    """Why a finished run with the training settings ``short`` cannot seed a run with the
    settings ``long`` (None: it can): ``long`` must train longer and log and evaluate at exactly
    the steps ``short`` did up to its last step ``N``. ``short`` logged at ``N`` (its last step),
    so ``long`` then logs there too: ``N`` is an event of ``long`` (a chunk boundary). The other
    settings are compared by :func:`extension_source`."""
    s, lg = _loop_config(short), _loop_config(long)
    n = s.steps
    if n >= lg.steps:
        return f"it trains {n:,} steps, not fewer than {lg.steps:,}"
    # From extension_source these are equal (the run's identity but FREE_SETTINGS is); they
    # serve direct calls, whose other loop settings may differ.
    for k in ("log_interval", "save_interval", "eval_interval", "eval_from", "replace_interval"):
        if getattr(s, k) != getattr(lg, k):
            return f"its {k} is {getattr(s, k)}, not {getattr(lg, k)}"
    mine = logged_steps(n, s.log_interval, s.eval_interval, s.eval_from, s.eval_at)
    theirs = logged_steps(lg.steps, lg.log_interval, lg.eval_interval, lg.eval_from, lg.eval_at)
    for name, a, b in zip(("train.csv", "eval.csv"), mine, theirs):
        b = [x for x in b if x <= n]
        if a != b:
            extra, missing = sorted(set(a) - set(b)), sorted(set(b) - set(a))
            return (f"its {name} steps up to {n:,} are not the longer run's"
                    + (f" (it has {extra}" if extra else " (") + (", " if extra and missing else "")
                    + (f"it lacks {missing}" if missing else "") + ")")
    return None


def _checkpoint(d: Path, step: int) -> Path:
    return d / "checkpoints" / str(step)


def extension_source(run: Run, root: str | os.PathLike, verify: Callable[[Path, Run], Any]
                     ) -> tuple[Run, Path, str | None] | None:
    """The finished run under ``root`` that ``run`` can be seeded from: ``(short run, its
    folder, None)``, the one with the most steps; or ``(short run, folder, why not)`` for the
    closest that cannot (same settings but ``steps``: its schedule differs, its final checkpoint
    is gone); None when no finished run has ``run``'s settings but fewer steps.

    A candidate is a folder ``<root>/<id>`` (a set-aside damaged copy is not one) with a
    ``run.json`` of that id, the settings of ``run`` but :data:`FREE_SETTINGS`, fewer steps, a
    ``done.json`` that ``verify`` (:func:`hr.sweep.verify_run`, passed in by the executor that
    imports this module) accepts, a schedule :func:`schedule_refusal` accepts and, as the
    checkpoint manager sees its folder, its newest complete checkpoint of its last step."""
    from hr.checkpoints import latest_step  # JAX: lazily

    want = _reduced(run)
    steps = int(run.train["steps"])
    found, refused = [], []
    for spec in Path(root).glob(f"*/{SPEC}"):
        d = spec.parent
        if d.name == run.id or not (d / DONE).is_file():
            continue
        try:
            short = Run.from_json(json.loads(spec.read_text()))
            if short.id != d.name or _reduced(short) != want or int(short.train["steps"]) >= steps:
                continue
        except (OSError, ValueError, KeyError, TypeError):
            continue
        n = int(short.train["steps"])
        why = schedule_refusal(short.train, run.train)
        if why is None:
            damaged = verify(d, short)
            if damaged is not None:
                why = f"it fails its check ({damaged})"
            elif latest_step(d / "checkpoints") != n:
                why = f"its checkpoint of step {n:,} is gone"
        (refused if why else found).append((n, d.name, short, d, why))
    if found:
        return max(found, key=lambda c: (c[0], c[1]))[2:]
    if refused:
        return max(refused, key=lambda c: (c[0], c[1]))[2:]
    return None


def origin(src: Path) -> dict:
    """What the finished run in ``src`` says, in its ``provenance.json``, of the code and
    machine that trained it (``commit``, ``dirty``, ``dirty_files``, ``versions``, ``device``,
    and ``changed_during_run`` when it was): the first steps of a run seeded from it. A missing
    or unreadable record gives commit ``unknown`` (which :func:`hr.provenance.code_changed`
    counts as changed)."""
    try:
        prov = json.loads((src / "provenance.json").read_text())
    except (OSError, ValueError):
        prov = {}
    if not isinstance(prov, dict):
        prov = {}
    return {"commit": prov.get("commit") or "unknown", "dirty": bool(prov.get("dirty", False)),
            "dirty_files": list(prov.get("dirty_files") or []), "versions": prov.get("versions"),
            "device": prov.get("device"),
            **({"changed_during_run": True} if prov.get("changed_during_run") else {})}


def code_changed(record: Mapping[str, Any], current: Mapping[str, Any]) -> bool:
    """Whether the training code (:data:`hr.provenance.RUN_CODE`) that trained the first steps
    (``record``: :func:`origin`'s) differs from the tree ``current`` (a
    :func:`hr.provenance.git_commit` record)."""
    start = {"commit": record.get("commit") or "unknown", "dirty": bool(record.get("dirty")),
             "dirty_files": list(record.get("dirty_files") or [])}
    return (provenance.code_changed(start, dict(current), code=provenance.RUN_CODE)
            or bool(record.get("changed_during_run")))


def trained_at(record: Mapping[str, Any], current: Mapping[str, Any]) -> str:
    """For the line a seed prints: ``" (its first 120,000 steps were trained at commit
    abc1234)"`` when they were trained at another commit (or with uncommitted changes, or at
    an unknown one) than ``current``; empty when at this one."""
    commit, n = str(record.get("commit") or "unknown"), f"{int(record['step']):,}"
    other = commit != current.get("commit")
    if not (other or record.get("dirty") or record.get("changed_during_run")):
        return ""
    at = "an unknown commit" if commit == "unknown" else f"commit {commit[:7]}"
    if record.get("dirty"):
        at += " with uncommitted changes"
    same = other and commit != "unknown" and not code_changed(record, current)
    return (f" (its first {n} steps were trained at {at}"
            + ("; the training code is this tree's" if same else "") + ")")


def _copy_checkpoint(src: Path, dst: Path) -> None:
    shutil.copytree(src, dst)


def _copy_atomic(src: Path, dst: Path) -> None:
    tmp = dst.with_name(f".{dst.name}.{os.getpid()}.extend.tmp")
    shutil.copyfile(src, tmp)
    os.replace(tmp, dst)


class SeedRefused(Exception):
    """The copy of a shorter run's checkpoint cannot be restored; the folder is as it was."""


def seed(d: Path, short: Run, src: Path) -> dict:
    """Seed the run folder ``d`` from the finished run ``short`` in ``src``: its checkpoint of
    its last step ``N`` and its logs (every row is of a step up to ``N``) are copied; ``src``
    is only read. Returns the record written to ``d/extended.json``: ``{"id": short.id,
    "step": N}`` and the short run's :func:`origin`.

    The checkpoint is copied to a staging folder in ``d`` and read back in full there
    (:func:`hr.checkpoints.unreadable`) before anything else changes: a copy that cannot be
    restored raises :class:`SeedRefused` and leaves ``d`` as it was. Then the folder's own
    checkpoints (all of steps before ``N``, if any: a partial session) are removed, the logs
    replace its own (none of their rows is kept), and the checkpoint is put in place last, so
    that a seed cut short leaves no checkpoint and is made again next time."""
    from hr.checkpoints import unreadable  # JAX: lazily

    n = int(short.train["steps"])
    stage, old = d / f".extend-{n}.tmp", d / ".extend-old-checkpoints.tmp"
    shutil.rmtree(stage, ignore_errors=True)
    shutil.rmtree(old, ignore_errors=True)
    try:
        stage.mkdir()
        _copy_checkpoint(_checkpoint(src, n), stage / str(n))
        why = unreadable(stage, n)
        if why is not None:
            raise SeedRefused(f"its checkpoint of step {n:,} does not restore from a copy ({why})")
        if (d / "checkpoints").exists():  # its own, of earlier steps: out of the way at once
            os.rename(d / "checkpoints", old)
            shutil.rmtree(old)
        for name in ("train.csv", "eval.csv"):
            if (src / name).is_file():
                _copy_atomic(src / name, d / name)
            else:
                with contextlib.suppress(FileNotFoundError):
                    (d / name).unlink()
        record = {"id": short.id, "step": n, **origin(src)}
        (d / EXTENDED).write_text(json.dumps(record) + "\n")
        (d / "checkpoints").mkdir(exist_ok=True)
        os.rename(stage / str(n), _checkpoint(d, n))
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return record
