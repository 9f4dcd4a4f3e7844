"""Run the notebooks with their presets and write their results atomically.

``python -m hr.workbook toy_horizon`` runs ``notebooks/toy_horizon.ipynb`` with
``papermill_params/toy_horizon/cpu.yaml`` (``--preset`` picks another), and leaves the figures,
tables, executed notebook and provenance under ``results/toy_horizon/<preset>/``. A run that
fails leaves what was there before untouched: everything is written to a temporary folder
that replaces the old one only at the end.

While papermill runs, the library's long loops (toy-study groups, sweeps, data generation,
training runs in a sweep's workers) report their progress through a side channel
(:mod:`hr.progress`: a file named by ``HR_PROGRESS_FILE``, set here for the kernel), and this
runner prints it on the terminal: work done / total, what runs now, elapsed and remaining
time. One line at the end says where the results are.

``results/<notebook>/<preset>/`` holds the results of that preset's own settings only (the
notebook's defaults, then the preset file). A run whose settings differ (``key=value``
overrides, papermill ``-p``) writes to ``results/<notebook>/<preset>+<hash>/``, the hash of
its differences (:func:`run_overrides`), which are recorded in its ``provenance.json``; the
same overrides give the same folder. The decision is made in the notebook
(:class:`ResultsWriter`), from its resolved config, so plain papermill follows it too. Settings
that only say where or how the notebook runs (:data:`EXECUTION_KEYS`) are no difference; a
run that did not finish every part of its study (``require_complete=False``) is one. Give
``preset`` a name that has no preset file to choose the folder's name yourself.
"""

from __future__ import annotations

import signal

# Run as a command, a Ctrl-C during the imports below (a third of a second, longer on a busy
# machine) would end in Python's traceback: it is held here and delivered by main() once its
# one line can name the run (nothing has been written by then).
_HELD_SIGINT: list = []


def _hold_sigint(signum, frame) -> None:
    _HELD_SIGINT.append(signum)


if __name__ == "__main__" and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _hold_sigint)

import argparse
import contextlib
import dataclasses
import difflib
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from tqdm import tqdm

from hr import costs, locks, provenance
from hr import progress as hr_progress
from hr.config import ConfigError, Interrupts, build, exit_status, os_error, parse_override, require_name
from hr.presets import (
    ROOT,
    load_preset,
    notebook_defaults,
    notebook_parameters,
    plain,
    preset_error,
    preset_path,
    resolve,
)

# Settings that say where or how a notebook runs, never what it computes: a run that differs
# from its preset only in these still writes the preset's results folder.
EXECUTION_KEYS = frozenset({
    "results_root", "cache_dir", "checkpoint_every", "dataset_root", "runs_root", "runs_archive",
    "backend", "workers", "threads_per_run", "generate_workers", "ray_address", "ray_resources",
    "eval_workers", "max_runs", "progress",
})
# Set by hr.workbook.run for the notebook's kernel: where ResultsWriter says it writes (its
# temporary folder, from the start) and where its commit put the results.
RECEIPT_ENV = "HR_WORKBOOK_RECEIPT"
# The errors a notebook raises for something the user did (a setting, a folder, the data, a
# held run): the runner reports them as one line, not as papermill's traceback.
USER_ERRORS = frozenset({"ConfigError", "DamagedRunError", "DatasetError", "GenerationError",
                         "LockedError", "OSError", "PermissionError"})
# A run whose projected training time on this machine is longer than this needs --allow-slow
# when no accelerator is visible.
SLOW_S = 24 * 3600
# A temporary results folder without a lock (made by a writer of an earlier version, which did
# not lock it) is removed once nothing was written in it for this long.
UNLOCKED_STALE_S = 24 * 3600


def check_keys(nb_path: Path, params: dict) -> None:
    """Fail before any work when a parameter is not in the notebook's parameters cell."""

    known = notebook_parameters(nb_path)
    for key in params:
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(
                f"unknown parameter '{key}'{hint} for {nb_path.name}; known: {', '.join(sorted(known))}"
            )


class ProgressTail:
    """Prints the side-channel lines (:mod:`hr.progress`) written to ``path`` while it runs:
    a thread reads what was appended every ``poll`` seconds and prints it above papermill's
    bar; ``stop`` prints what is left."""

    def __init__(self, path: Path, label: str, poll: float = 1.0, file=None):
        self.path, self.label, self.poll = Path(path), label, poll
        self.file = file if file is not None else sys.stderr
        self.t0 = time.time()
        self.lines = 0
        self._pos = 0
        self._buf = b""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True, name="hr-progress-tail")

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(timeout=10)
        self._read()

    def _loop(self):
        while not self._stop.wait(self.poll):
            self._read()

    def _read(self):
        try:
            with open(self.path, "rb") as f:
                f.seek(self._pos)
                chunk = f.read()
        except FileNotFoundError:
            return
        self._pos += len(chunk)
        self._buf += chunk
        *lines, self._buf = self._buf.split(b"\n")
        for raw in lines:
            try:
                text = hr_progress.format_line(json.loads(raw))
            except (ValueError, TypeError, AttributeError):
                continue
            self._print(text)

    def _print(self, text: str) -> None:
        stamp = hr_progress.format_seconds(time.time() - self.t0)
        tqdm.write(f"[{self.label} {stamp}] {text}", file=self.file)
        self.lines += 1


def run(notebook: str, preset: str = "cpu", overrides: dict | None = None,
        kernel: str | None = None, progress: bool = True, allow_slow: bool = False) -> Path:
    """Execute a notebook with a preset; returns its results folder (the preset's own, or the
    folder named for the overrides: see the module's docstring).

    ``progress``: papermill's cell bar and the library's progress lines on stderr. A run that
    fails or is interrupted removes the temporary folder its notebook was writing. A run that
    would train for days on a machine without a GPU is refused (:func:`check_time`) unless
    ``allow_slow``.
    """
    import papermill as pm  # seconds to import: inside the code a Ctrl-C is handled in

    require_name(notebook, "notebook")
    nb_path = ROOT / "notebooks" / f"{notebook}.ipynb"
    if not nb_path.exists():
        raise ConfigError(f"no notebook {nb_path}")
    params = load_preset(notebook, preset)
    params.update(overrides or {})
    check_keys(nb_path, params)
    require_name(params.get("preset"), "preset")  # a folder name: checked before any work
    if not allow_slow:
        try:
            projection = projected_training(notebook, preset, dict(overrides or {}))
        except (OSError, KeyError, ValueError, TypeError, ZeroDivisionError) as e:
            if isinstance(e, ConfigError):
                raise  # what the notebook itself would stop on
            projection = (0, float("nan"), "")  # no measurement to project from: no check
        check_time(f"{notebook} --preset {preset}", *projection)
    with tempfile.TemporaryDirectory() as tmp:
        executed = Path(tmp) / f"{notebook}.ipynb"
        channel = Path(tmp) / "progress.jsonl"
        receipt = Path(tmp) / "receipt.json"
        # The kernel inherits the environment: the library's loops write their progress to the
        # side channel instead of the notebook (with progress off, they write nowhere), and the
        # notebook's ResultsWriter says in the receipt where it writes and where it committed.
        saved = {k: os.environ.get(k) for k in (hr_progress.ENV, RECEIPT_ENV)}
        os.environ[hr_progress.ENV] = str(channel) if progress else os.devnull
        os.environ[RECEIPT_ENV] = str(receipt)
        try:
            tail = (ProgressTail(channel, f"{notebook} {params['preset']}") if progress
                    else contextlib.nullcontext())
            with tail:
                pm.execute_notebook(str(nb_path), str(executed), parameters=params, kernel_name=kernel,
                                    progress_bar=progress, cwd=str(ROOT / "notebooks"),
                                    extra_arguments=quiet_kernel_arguments(kernel or _kernel_of(nb_path)))
        except BaseException:
            _remove_unfinished(_read_receipt(receipt))
            # A kernel stopped between making its temporary folder and announcing it: the
            # folder's lock names the kernel, which is gone by now.
            with contextlib.suppress(Exception):
                root = {**notebook_defaults(notebook), **params}.get("results_root", "results")
                remove_stale(resolve(root) / notebook, note=False)
            raise
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        final = _read_receipt(receipt).get("final")
        if final is None:
            raise ConfigError(f"{nb_path.name} finished without committing its results")
        # The notebook moved its results into place as its last step; add the executed copy.
        out_dir = Path(final)
        try:
            write_executed(executed, out_dir / f"{notebook}.ipynb", source=nb_path)
            os.replace(out_dir / f"{notebook}.ipynb.tmp", out_dir / f"{notebook}.ipynb")
        except OSError as e:
            raise os_error(e, f"write the executed notebook into {out_dir}") from None
    return out_dir


def _kernel_of(nb_path: Path) -> str | None:
    try:
        return json.loads(nb_path.read_text())["metadata"]["kernelspec"]["name"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def quiet_kernel_arguments(kernel: str | None) -> list[str]:
    """The command-line arguments that keep an IPython kernel's own log (its warning about TCP,
    and the errors it logs when it is shut down in the middle of a cell after a Ctrl-C) off the
    terminal, where the runner's lines are; a cell's errors are in the notebook and reported.
    None for another kind of kernel."""
    if kernel is None:
        return []
    try:
        from jupyter_client.kernelspec import KernelSpecManager  # only when a kernel is chosen

        argv = KernelSpecManager().get_kernel_spec(kernel).argv
    except Exception:  # noqa: BLE001 - an unknown kernel: papermill says so
        return []
    return ["--IPKernelApp.log_level=CRITICAL"] if any("ipykernel" in a for a in argv) else []


def archived_cpu_rate() -> tuple[float, str]:
    """Training steps per second of the sweep runs archived in ``results/runs`` (all trained
    on CPU: their settings' steps over their wall times, evaluations included)."""
    steps = seconds = 0.0
    for done in (ROOT / "results" / "runs").glob("*/done.json"):
        try:
            run = json.loads((done.parent / "run.json").read_text())
            record = json.loads(done.read_text())
        except (OSError, ValueError):
            continue
        prov = done.parent / "provenance.json"  # the device a run trained on
        device = json.loads(prov.read_text()).get("device") or {} if prov.is_file() else {}
        if device.get("platform", "cpu") == "cpu" and record.get("wall_time_s"):
            # a run extended from a shorter one (hr.sweep.extend) trained only the steps after it
            extended = (record.get("summary") or {}).get("extended_from") or {}
            steps += float(run["train"]["steps"]) - float(extended.get("step", 0))
            seconds += costs.run_seconds(done.parent)  # every session of a resumed run
    return (steps / seconds if seconds else float("nan")), "the CPU runs archived in results/runs"


def _toy_groups(values: dict) -> int:
    from hr.studies import toy_horizon  # the studies import JAX: only when a run's time is projected

    cfg = build(toy_horizon.ToyStudyConfig, {**notebook_defaults("toy_horizon"), **values})
    return len({r.group_key for r in toy_horizon.expand_runs(cfg)})


def projected_training(notebook: str, preset: str, overrides: dict) -> tuple[int, float, str]:
    """``(steps, steps per second, source)``: the gradient steps a run of ``notebook`` with
    ``preset`` and ``overrides`` still has to train (toy_horizon: every group's; a sweep: its
    unfinished runs', the first ``max_runs`` of them when that is set), and the rate this
    repository measured for that notebook on CPU (the committed ``cpu`` results). Their ratio
    is a lower bound of the time on a CPU: the rate is that of the cpu preset's networks, the
    paper's are larger."""
    if notebook == "toy_horizon":
        params = {**load_preset(notebook, preset), **overrides}
        groups = _toy_groups(params)
        source = ROOT / "results" / "toy_horizon" / "cpu" / "provenance.json"
        prov = json.loads(source.read_text())
        cpu_steps = _toy_groups(prov["parameters"]) * int(prov["parameters"]["steps"])
        rate = cpu_steps / float(prov["training_wall_time_s"])
        return groups * int(params["steps"]), rate, provenance.shown_path(source)
    from hr.studies.registry import (  # the studies import JAX: only when a run's time is projected
        SWEEP_NOTEBOOKS,
        notebook_runs,
    )
    from hr.sweep import run_status, runs_to_start  # with the studies, only when a run's time is projected

    if notebook not in SWEEP_NOTEBOOKS:
        return 0, float("nan"), ""
    cfg, runs = notebook_runs(notebook, preset, overrides)
    root = resolve(cfg.runs_root)
    archive = resolve(cfg.runs_archive) if cfg.runs_archive else None
    todo = runs_to_start(runs, {r.id: run_status(root, r, archive) for r in runs}, cfg.max_runs)
    return sum(int(r.train["steps"]) for r in todo), *archived_cpu_rate()


def accelerator() -> str | None:
    """The JAX backend the notebook's kernel will get when it is not the CPU (``'gpu'``,
    ``'tpu'``), else None; asked in a child process so that this one never claims the GPU."""

    env = {**os.environ, "XLA_PYTHON_CLIENT_PREALLOCATE": "false"}
    res = subprocess.run([sys.executable, "-c", "import jax; print(jax.default_backend())"],
                         capture_output=True, text=True, env=env, check=False)
    backend = (res.stdout.strip().splitlines() or ["cpu"])[-1]
    return None if backend == "cpu" else backend


def check_time(what: str, steps: int, rate: float, source: str) -> None:
    """Refuse, before any work, ``what`` (e.g. ``toy_horizon --preset paper``) when its
    ``steps`` at ``rate`` steps/s (measured on CPU, :func:`projected_training`) take more than
    :data:`SLOW_S` and this machine has no accelerator; the message gives the projection and
    the flag that starts it anyway."""
    if not steps or not rate > 0 or steps / rate <= SLOW_S or accelerator() is not None:
        return
    raise ConfigError(
        f"{what} trains {steps:,} steps; at the {rate:,.0f} steps/s measured on CPU ({source}) "
        f"that is at least {hr_progress.format_seconds(steps / rate)} ({steps / rate / 86400:,.1f} "
        "days), and this machine has no GPU (JAX backend cpu): run it on a GPU machine, or pass "
        "--allow-slow to start it here anyway")


def _read_receipt(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _remove_unfinished(receipt: dict) -> None:
    """After a failed or interrupted notebook: remove the temporary folder its ResultsWriter
    announced, unless it committed (the kernel is gone or going: nothing writes there)."""
    tmp = receipt.get("tmp")
    if tmp and not receipt.get("final") and Path(tmp).name.startswith(".tmp-"):
        shutil.rmtree(tmp, ignore_errors=True)


def write_executed(executed: Path, final: Path, source: Path, root: Path | None = None) -> None:
    """Write the executed notebook ``executed`` to ``final`` + ``.tmp`` as a committed result
    shows it: papermill's input and output paths, and every folder of the checkout that a cell
    printed, relative to the checkout ``root`` (default: this one): no machine's layout, no
    temporary folder."""
    nb = json.loads(Path(executed).read_text())
    meta = nb.get("metadata", {}).get("papermill")
    if meta is not None:
        meta["input_path"] = provenance.shown_path(source, root)
        meta["output_path"] = provenance.shown_path(final, root)
    def shown(text):  # a notebook's text: a string or a list of lines
        if isinstance(text, list):
            return [provenance.without_root(t, root) for t in text]
        return provenance.without_root(text, root)

    for cell in nb.get("cells", []):
        for output in cell.get("outputs", []):
            for key in ("text", "evalue"):
                if key in output:
                    output[key] = shown(output[key])
            data = output.get("data", {})
            for mime in data:
                if mime.startswith("text/"):
                    data[mime] = shown(data[mime])
    Path(f"{final}.tmp").write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n")


def summary_line(notebook: str, out_dir: Path, seconds: float) -> str:
    """What a finished run left and where: ``toy_horizon (cpu) finished in 24m13s: 5 figures,
    4 CSV files, the executed notebook and provenance.json in results/toy_horizon/cpu`` (the
    folder relative to the current directory when it is below it)."""
    counts = [(len(list(out_dir.glob(f"*.{ext}"))), what) for ext, what in
              (("png", "figure"), ("tex", "table"), ("csv", "CSV file"))]
    parts = [f"{n} {what}{'s' if n > 1 else ''}" for n, what in counts if n]
    shown = provenance.shown_path(out_dir, root=Path.cwd())
    return (f"{notebook} ({out_dir.name}) finished in {hr_progress.format_seconds(seconds)}: "
            + ", ".join(parts + ["the executed notebook and provenance.json"]) + f" in {shown}")


def results_dir(notebook: str, preset: str, root: str | Path = "results") -> Path:
    return resolve(root) / notebook / preset


def preset_settings(notebook: str, preset: str) -> dict | None:
    """The settings of a preset's own run: the notebook's defaults, then the preset file.
    None when ``preset`` has no file (a name the user chose)."""
    if not preset_path(notebook, preset).is_file():
        return None
    return {**notebook_defaults(notebook), **load_preset(notebook, preset)}


def run_overrides(notebook: str, preset: str, parameters: dict, complete: bool = True) -> dict:
    """What a run's resolved ``parameters`` change from its preset's own settings:
    ``{key: value}`` for every setting outside :data:`EXECUTION_KEYS` that differs, plus
    ``{"complete": False}`` for a run that did not finish its study. Empty: the run is the
    preset's (or ``preset`` names no preset file, so the folder is the user's own)."""
    base = preset_settings(notebook, preset)
    if base is None:
        return {}
    have, want = plain(parameters), plain(base)
    missing = object()
    diff = {k: parameters.get(k) for k in sorted(set(have) | set(want))
            if k not in EXECUTION_KEYS and k != "require_complete"
            and have.get(k, missing) != want.get(k, missing)}
    if not complete:
        diff["complete"] = False
    return diff


def results_folder_name(preset: str, overrides: dict) -> str:
    """``<preset>`` for the preset's own run, ``<preset>+<8 hex digits>`` (a hash of the
    overrides) for any other."""
    if not overrides:
        return preset
    digest = hashlib.sha256(json.dumps(plain(overrides), sort_keys=True).encode()).hexdigest()
    return f"{preset}+{digest[:8]}"


def notebook_config(cls, namespace: dict, before: set[str]):
    """Build the study config from the names the parameters cell (and papermill) defined.

    ``before`` is the set of global names that existed before the parameters cell ran, so a
    mistyped papermill parameter (a name the config does not know) is caught here too.
    """
    names = {k: v for k, v in namespace.items()
             if k not in before and not k.startswith("_") and k != "before"}
    names = {k: v for k, v in names.items() if not callable(v) and not hasattr(v, "__file__")}
    return build(cls, names)


class ResultsWriter:
    """Collects a notebook's outputs in a temporary folder, moved into place by ``commit``.

    ``parameters`` are the notebook's resolved settings: compared with the preset's own
    (:func:`run_overrides`), they decide the folder, ``<preset>`` or ``<preset>+<hash>``.

    ``notebook`` and ``preset`` must be folder names (:func:`hr.config.require_name`): the
    writer only ever creates, replaces or removes ``<root>/<notebook>/<folder>`` and its own
    hidden ``.tmp-*`` / ``.old-*`` folders beside it. The temporary folder holds a lock
    (:mod:`hr.locks`) naming its process; a later writer removes the ones of dead processes
    (an interrupted run's), and puts back a previous result a dead process had moved aside."""

    def __init__(self, notebook: str, preset: str, parameters: dict | None = None,
                 root: str | Path = "results"):
        self.notebook = require_name(notebook, "notebook")
        self.preset = require_name(preset, "preset")
        self.root = root
        self.parameters = parameters or {}
        self.overrides = run_overrides(notebook, preset, self.parameters, self._complete(None))
        self.final = results_dir(notebook, results_folder_name(preset, self.overrides), root)
        self._lock = contextlib.ExitStack()
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            remove_stale(self.final.parent)
            self.dir = Path(tempfile.mkdtemp(prefix=f".tmp-{preset}-", dir=self.final.parent))
            self._lock.enter_context(locks.hold(self.dir, f"writing the results of {notebook}"))
        except OSError as e:
            raise os_error(e, f"write results in {self.final.parent}") from None
        self._announce({"tmp": str(self.dir)})
        self.t0 = time.time()
        # The code that runs is the code at the start: later commits must not be credited.
        self.commit_at_start = provenance.git_commit()

    @staticmethod
    def _announce(record: dict) -> None:
        receipt = os.environ.get(RECEIPT_ENV)
        if receipt:
            Path(receipt).write_text(json.dumps(record))

    def path(self, name: str) -> Path:
        return self.dir / name

    def savefig(self, fig, name: str) -> None:
        for ext in ("png", "pdf"):
            fig.savefig(self.dir / f"{name}.{ext}", bbox_inches="tight", dpi=150)

    def _complete(self, complete: bool | None) -> bool:
        # Unless told, a run that did not require completeness may not have finished.
        if complete is None:
            return self.parameters.get("require_complete", True) is not False
        return bool(complete)

    def commit(self, complete: bool | None = None, **extra) -> Path:
        """Move the results into place; returns their folder. ``complete``: whether every part
        of the study finished (None: assumed unless the run had ``require_complete=False``);
        an incomplete run never replaces the preset's folder."""
        self.overrides = run_overrides(self.notebook, self.preset, self.parameters,
                                       self._complete(complete))
        self.final = results_dir(self.notebook, results_folder_name(self.preset, self.overrides),
                                 self.root)
        # Only ever the one folder this run owns, beside its temporary folder.
        if self.final.parent != self.dir.parent:
            raise ConfigError(f"results folder {self.final} is not beside {self.dir}")
        try:
            prov = provenance.collect(self.preset, time.time() - self.t0, self.parameters, **extra)
            prov.update(self.commit_at_start)
            prov["overrides"] = plain(self.overrides)
            (self.dir / "provenance.json").write_text(json.dumps(prov, indent=2, default=str))
            self._lock.close()  # the lock file is not part of the results
            old = None
            if self.final.exists():
                old = self.final.with_name(f".old-{self.final.name}-{os.getpid()}")
                os.replace(self.final, old)
            os.replace(self.dir, self.final)
        except OSError as e:
            raise os_error(e, f"write results in {self.final.parent}") from None
        if old is not None:
            # Keep the executed notebook of the previous run only until the runner writes the new one.
            shutil.rmtree(old, ignore_errors=True)
        self._announce({"tmp": str(self.dir), "final": str(self.final)})
        return self.final

    def abort(self) -> None:
        self._lock.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def newest_mtime(folder: Path) -> float:
    """The latest modification time of ``folder`` and of everything under it (links not
    followed): when something last wrote there."""
    newest = folder.lstat().st_mtime
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            with contextlib.suppress(OSError):
                newest = max(newest, os.lstat(os.path.join(dirpath, name)).st_mtime)
    return newest


def remove_stale(folder: Path, now: float | None = None, note: bool = True) -> list[Path]:
    """Remove what dead writers left in a notebook's results folder ``folder``, with one note
    (:func:`hr.progress.note`) naming what was removed:

    - ``.tmp-*`` folders whose lock names a process that is gone;
    - ``.tmp-*`` folders without a (readable) lock in which nothing was written for
      :data:`UNLOCKED_STALE_S` (24 hours): those of a writer of an earlier version, which did
      not lock its folder. A writer of this version locks its folder a moment after making it,
      so a fresh folder without a lock is left alone, and so is one written to within the day;
    - ``.old-<name>-<pid>`` copies of a dead process, which are put back as ``<name>`` when
      that folder is missing (the process died between its two renames).

    ``now``: the time the ages are measured at (default: now); ``note``: whether to say what
    was removed. Returns the folders removed or put back."""
    now = time.time() if now is None else now
    done, why = [], []
    for d in sorted(folder.glob(".tmp-*")):
        if not d.is_dir() or d.is_symlink():
            continue
        info = locks.holder(d)
        if info is not None:
            if not locks.is_stale(info):
                continue
            reason = f"its process {info.get('pid')} is gone"
        else:
            try:
                idle = now - newest_mtime(d)
            except OSError:
                continue
            if idle <= UNLOCKED_STALE_S:
                continue
            reason = f"no lock, nothing written for {hr_progress.format_seconds(idle)}"
        shutil.rmtree(d, ignore_errors=True)
        done.append(d)
        why.append(f"{d.name} ({reason})")
    for d in sorted(folder.glob(".old-*-*")):
        name, _, pid = d.name[len(".old-"):].rpartition("-")
        if not pid.isdigit() or locks.pid_alive(int(pid)) or not name:
            continue
        if not (folder / name).exists():
            os.replace(d, folder / name)
            why.append(f"{d.name} (put back as {name})")
        else:
            shutil.rmtree(d, ignore_errors=True)
            why.append(f"{d.name} (its process {pid} is gone)")
        done.append(d)
    if why and note:
        hr_progress.note(f"removed (or put back) what stopped runs left in {provenance.shown_path(folder)}: "
                         + "; ".join(why), desc="results")
    return done


def asdict(cfg) -> dict:
    return dataclasses.asdict(cfg)


def notebook_error(e) -> tuple[str, int] | None:
    """``(message, exit status)`` for a papermill execution error that the user caused (a
    :data:`USER_ERRORS` exception raised in the notebook: status 2) or an interrupt (130);
    None for anything else (a bug: papermill's traceback says where)."""
    ename, evalue = getattr(e, "ename", None), getattr(e, "evalue", "")
    if ename == "KeyboardInterrupt":
        return "interrupted", 130
    if ename in USER_ERRORS:
        return evalue, 2
    return None


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m hr.workbook", description=__doc__.split("\n")[0])
    ap.add_argument("notebook", help="notebook name in notebooks/ (e.g. toy_horizon)")
    ap.add_argument("--preset", default="cpu", help="ci, cpu or paper (default: cpu)")
    ap.add_argument("--kernel", default=None, help="Jupyter kernel (default: the notebook's)")
    ap.add_argument("--allow-slow", action="store_true",
                    help="start a run projected to take days even without a GPU")
    ap.add_argument("overrides", nargs="*", help="key=value parameter overrides")
    return ap


def _interrupted_line(where: str) -> str:
    return f"{where} interrupted; its results folder is left as it was"


def main(argv=None) -> int:
    """The command line. Every error a user can cause (a setting, a preset, a folder, the
    notebook's own checks) ends as one line ``error: ...`` and exit status 2; Ctrl-C, at any
    moment (:class:`hr.config.Interrupts`: also one that a library would lose or turn into
    another error), as one line and exit status 130, with the temporary results folder
    removed."""
    if signal.getsignal(signal.SIGINT) is _hold_sigint:  # Python's handler back, for Interrupts to replace
        signal.signal(signal.SIGINT, signal.default_int_handler)
    with Interrupts() as ctrl_c:
        where = "hr.workbook"
        try:
            args = _parser().parse_intermixed_args(argv)
            where = f"{args.notebook} ({args.preset})"
            if _HELD_SIGINT:  # the Ctrl-C held during the imports
                signal.raise_signal(signal.SIGINT)
            code = _command(args, where)
        except BaseException as e:
            if not ctrl_c.seen or isinstance(e, SystemExit):
                raise
            # The interrupt, or what it became (the ImportError of an extension it stopped).
            print(f"error: {_interrupted_line(where)}", file=sys.stderr)
            code = 130
    if code == 130:
        # An interrupted cell's task stays in papermill's event loop and ends with the kernel
        # (DeadKernelError); collected at exit, asyncio would log it as "Task exception was
        # never retrieved", with a traceback, after the one line.
        import logging

        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
    return code


def _preset_error(message: str, args, overrides: dict) -> str:
    try:
        require_name(args.notebook, "notebook")
        require_name(args.preset, "preset")
    except ConfigError:
        return message  # no preset file to name
    return preset_error(message, args.notebook, args.preset, overrides)


def _command(args, where: str) -> int:
    # seconds to import: inside the code a Ctrl-C is handled in
    from papermill.exceptions import PapermillExecutionError


    t0 = time.time()
    interrupted = _interrupted_line(where)
    overrides: dict = {}
    try:
        overrides = dict(parse_override(o) for o in args.overrides)
        out = run(args.notebook, args.preset, overrides, kernel=args.kernel,
                  allow_slow=args.allow_slow)
    except PapermillExecutionError as e:
        known = notebook_error(e)
        if known is None:
            raise
        message, code = known
        if code == 130:
            message = interrupted
        else:
            message = _preset_error(message, args, overrides)
        print(f"error: {message}", file=sys.stderr)
        return code
    except ConfigError as e:
        return exit_status(ConfigError(_preset_error(str(e), args, overrides)), f"run {where}", interrupted)
    except (OSError, KeyboardInterrupt) as e:
        return exit_status(e, f"run {where}", interrupted)
    print(summary_line(args.notebook, out, time.time() - t0))
    return 0


if __name__ == "__main__":
    status = main()
    if status == 130:
        # Interrupted: exit with 130 now. A Ctrl-C that stopped code run by an extension
        # (JAX's import runs Python code from C++) leaves a flag in CPython that makes a
        # `python -m` program kill itself by SIGINT at its very end, after its one line
        # (status -2 instead of 130); nothing is left to clean up here.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(status)
