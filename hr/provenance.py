"""Where a result came from: commit, preset, package versions, device, wall time."""

from __future__ import annotations

import csv
import datetime as _dt
import importlib.metadata
import json
import os
import platform
import subprocess
from collections.abc import Iterable, Mapping
from pathlib import Path

PACKAGES = (
    "hr", "jax", "jaxlib", "flax", "optax", "numpy", "mujoco", "ogbench", "papermill",
    "pandas", "matplotlib", "seaborn", "scipy",
)


def repo_root() -> Path:
    """The checkout holding this package (editable install), else the working directory."""
    here = Path(__file__).resolve().parent.parent
    return here if (here / "pyproject.toml").exists() else Path.cwd()


def shown_path(path, root: Path | None = None) -> str:
    """``path`` relative to ``root`` (default: the checkout) when inside it, else unchanged: how
    committed results show folders (a clone's ``/work/clone/cache/datasets/x`` is
    ``cache/datasets/x`` on every machine) and how the runner names its output folder."""
    p = Path(path)
    try:
        return p.resolve().relative_to((root or repo_root()).resolve()).as_posix()
    except ValueError:
        return str(path)


def relative_paths(obj, root: Path | None = None):
    """``obj`` (JSON-like: dicts, lists, strings) with every absolute path inside ``root``
    (default: the checkout) written relative to it, by :func:`shown_path`: what committed
    records (archived runs' ``config.json`` / ``run.json``, benchmark records) hold, so that a
    clone shows no other machine's layout. Strings that are not such paths are unchanged."""
    root = (root or repo_root()).resolve()
    if isinstance(obj, dict):
        return {k: relative_paths(v, root) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [relative_paths(v, root) for v in obj]
    if isinstance(obj, str) and obj.startswith("/"):
        return shown_path(obj, root)
    return obj


def without_root(text: str, root: Path | None = None) -> str:
    """``text`` with the checkout's absolute prefix (``/work/clone/``) removed wherever it
    appears: for printed output (an executed notebook's cells) that names files of the
    checkout."""
    prefix = str((root or repo_root()).resolve()).rstrip("/") + "/"
    return text.replace(prefix, "")


def rewrite_json_paths(src: Path, dst: Path) -> bool:
    """Write the JSON file ``src`` to ``dst`` with :func:`relative_paths` applied, in the same
    layout (indent, final newline); False (nothing written) when it has no such path."""
    text = src.read_text()
    record = json.loads(text)
    shown = relative_paths(record)
    if shown == record:
        return False
    lines = text.splitlines()
    indent = len(lines[1]) - len(lines[1].lstrip()) if len(lines) > 1 else None
    dst.write_text(json.dumps(shown, indent=indent or None) + ("\n" if text.endswith("\n") else ""))
    return True


CODE = ("hr", "notebooks", "papermill_params", "pyproject.toml")  # what a result's code is
# What a training run executes while it trains. Its settings are resolved before it starts
# (presets, notebooks and the study modules that resolve them): those that decide what it
# computes are its identity (execution settings such as threads and evaluation workers are
# not, from a study module as from a preset). The modules that read results (statistics,
# tables, figures, readings, costs) never run in training. So a later change to either cannot
# reach a run. An OGBench run executes hr.train and what it imports; a toy group its study's
# fused loop (hr/studies/toy_horizon.py, kept in, with the hr/studies package it imports).
# tests/test_provenance.py traces a real run and a toy group and finds none of NOT_RUN_CODE.
NOT_RUN_CODE = ("hr/stats.py", "hr/tables.py", "hr/readings.py", "hr/plotting.py", "hr/costs.py",
                "hr/parameters.py", "hr/workbook.py", "hr/studies/cli.py", "hr/studies/registry.py",
                "hr/studies/data_scaling.py", "hr/studies/flat_ablations.py", "hr/studies/model_size.py",
                "hr/studies/sharsa_ablations.py", "hr/studies/singletask.py")
RUN_CODE = ("hr", "pyproject.toml", *(f"!{f}" for f in NOT_RUN_CODE))  # "!path": left out


def _git(root: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=False)


def git_commit(root: Path | None = None) -> dict:
    root = root or repo_root()
    commit = _git(root, "rev-parse", "HEAD").stdout.strip() or "unknown"
    changed = _git(root, "status", "--porcelain", "--untracked-files=no", "--", *CODE).stdout
    files = [line[3:] for line in changed.splitlines() if line.strip()]
    return {"commit": commit, "dirty": bool(files), "dirty_files": files}


def _within(path: str, folders: tuple[str, ...]) -> bool:
    """Whether a repository path is one of ``folders`` (or files) or lies under one, and under
    none of those written ``!folder`` (left out)."""
    def under(fs):
        return any(path == f or path.startswith(f.rstrip("/") + "/") for f in fs)
    return under([f for f in folders if not f.startswith("!")]) and not under(
        [f[1:] for f in folders if f.startswith("!")])


def _pathspec(code: tuple[str, ...]) -> list[str]:
    """``code`` as git pathspecs: ``!path`` becomes ``:(exclude)path``."""
    return [f":(exclude){f[1:]}" if f.startswith("!") else f for f in code]


def code_changed(start: dict, end: dict, root: Path | None = None, code: tuple[str, ...] = CODE) -> bool:
    """Whether the code (``code``: :data:`CODE`, or :data:`RUN_CODE` for a training run)
    differs between two :func:`git_commit` records: a new commit, or an uncommitted change, that
    touches only other files (results, benchmarks, docs; presets for a training run) is no
    change. Unknown commits, and a dirty record that does not list its files, count as changed."""
    if start == end:
        return False
    if "unknown" in (start.get("commit"), end.get("commit")):
        return True
    for record in (start, end):
        files = record.get("dirty_files") or []
        if record.get("dirty") and (not files or any(_within(f, code) for f in files)):
            return True
    if start.get("commit") == end.get("commit"):
        return False
    diff = _git(root or repo_root(), "diff", "--quiet", start["commit"], end["commit"], "--", *_pathspec(code))
    return diff.returncode != 0


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def device_info() -> dict:
    import jax  # the provenance of a run that uses JAX: the figures' own provenance needs none

    devs = jax.devices()
    return {
        "platform": devs[0].platform,
        "device_kind": devs[0].device_kind,
        "device_count": len(devs),
        "cpu": cpu_model(),
        "cpu_cores": os.cpu_count(),
        "host": platform.node(),
    }


def collect(preset: str, wall_time_s: float, parameters: dict | None = None, **extra) -> dict:
    """The provenance record written next to every committed result."""
    return {
        **git_commit(),
        "preset": preset,
        "parameters": parameters or {},
        "versions": package_versions(),
        "device": device_info(),
        "wall_time_s": round(float(wall_time_s), 2),
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "finished_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        **extra,
    }


def earlier_sessions_s(train: Iterable[Mapping], resumed_from: int | None, since: float = 0.0) -> list[float]:
    """Seconds each earlier session of a resumed run trained and kept, from its ``train.csv``
    rows: those after ``since`` (the step of a shorter run it was extended from, whose rows are
    that run's) up to ``resumed_from``, split where ``time/elapsed_s`` restarts (each session
    counts from its own start); a session's time is its last row's elapsed. What a session
    trained past its last checkpoint was lost with it and is not counted. Empty when the run
    did not resume."""
    if not resumed_from:
        return []
    sessions, prev = [], None
    for row in train:
        step, elapsed = float(row["step"]), float(row["time/elapsed_s"])
        if step <= since or step > resumed_from:
            continue
        if prev is not None and elapsed <= prev:
            sessions.append(prev)
        prev = elapsed
    return [*sessions, prev] if prev is not None else sessions


def resumed_sessions_s(folder: Path, summary: Mapping | None) -> list[float]:
    """The seconds of the earlier sessions of the run in ``folder`` that its ``summary`` (its
    ``done.json``'s) says it resumed from (``resumed_from``), by :func:`earlier_sessions_s` on
    its ``train.csv``; empty for a run trained in one session or whose log has no
    ``time/elapsed_s``."""
    summary = summary if isinstance(summary, Mapping) else {}
    if not summary.get("resumed_from") or not (Path(folder) / "train.csv").is_file():
        return []
    since = float((summary.get("extended_from") or {}).get("step", 0))
    with (Path(folder) / "train.csv").open() as f:
        rows = csv.DictReader(f)
        if "time/elapsed_s" not in (rows.fieldnames or ()):  # a log that does not time itself
            return []
        return earlier_sessions_s(rows, int(summary["resumed_from"]), since)
