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

import argparse
import dataclasses
import hashlib
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from hr import progress as hr_progress
from hr import provenance
from hr.config import ConfigError, build

ROOT = provenance.repo_root()

# Settings that say where or how a notebook runs, never what it computes: a run that differs
# from its preset only in these still writes the preset's results folder.
EXECUTION_KEYS = frozenset({
    "results_root", "cache_dir", "checkpoint_every", "dataset_root", "runs_root", "runs_archive",
    "backend", "workers", "threads_per_run", "generate_workers", "ray_address", "ray_resources",
    "eval_workers", "max_runs", "progress",
})
# Set by hr.workbook.run for the notebook's kernel: where ResultsWriter.commit says it wrote.
RECEIPT_ENV = "HR_WORKBOOK_RECEIPT"


def preset_path(notebook: str, preset: str) -> Path:
    return ROOT / "papermill_params" / notebook / f"{preset}.yaml"


def load_preset(notebook: str, preset: str) -> dict:
    path = preset_path(notebook, preset)
    if not path.exists():
        known = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"no preset '{preset}' for {notebook} (known: {', '.join(known)})")
    values = yaml.safe_load(path.read_text()) or {}
    if not isinstance(values, dict):
        raise ConfigError(f"{path} must hold a mapping of parameter: value")
    values.setdefault("preset", preset)
    return values


def notebook_parameters(nb_path: Path) -> set[str]:
    import papermill

    return set(papermill.inspect_notebook(str(nb_path)))


def notebook_defaults(notebook: str) -> dict:
    """The values of a notebook's parameters cell (our own notebooks' Python literals and
    simple expressions such as ``[128] * 3``, over as many lines as they take)."""
    nb = json.loads((ROOT / "notebooks" / f"{notebook}.ipynb").read_text())
    cells = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    if len(cells) != 1:
        raise ConfigError(f"{notebook}.ipynb must have one cell tagged 'parameters'")
    namespace: dict = {}
    exec("".join(cells[0]["source"]), {"__builtins__": {}}, namespace)  # noqa: S102 (our notebooks)
    return namespace


def check_keys(nb_path: Path, params: dict) -> None:
    """Fail before any work when a parameter is not in the notebook's parameters cell."""
    import difflib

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
        from tqdm import tqdm

        stamp = hr_progress.format_seconds(time.time() - self.t0)
        tqdm.write(f"[{self.label} {stamp}] {text}", file=self.file)
        self.lines += 1


def run(notebook: str, preset: str = "cpu", overrides: dict | None = None,
        kernel: str | None = None, progress: bool = True) -> Path:
    """Execute a notebook with a preset; returns its results folder (the preset's own, or the
    folder named for the overrides: see the module's docstring).

    ``progress``: papermill's cell bar and the library's progress lines on stderr.
    """
    import papermill as pm

    nb_path = ROOT / "notebooks" / f"{notebook}.ipynb"
    if not nb_path.exists():
        raise ConfigError(f"no notebook {nb_path}")
    params = load_preset(notebook, preset)
    params.update(overrides or {})
    check_keys(nb_path, params)
    with tempfile.TemporaryDirectory() as tmp:
        executed = Path(tmp) / f"{notebook}.ipynb"
        channel = Path(tmp) / "progress.jsonl"
        receipt = Path(tmp) / "receipt.json"
        # The kernel inherits the environment: the library's loops write their progress to the
        # side channel instead of the notebook (with progress off, they write nowhere), and the
        # notebook's ResultsWriter says in the receipt where it committed.
        saved = {k: os.environ.get(k) for k in (hr_progress.ENV, RECEIPT_ENV)}
        os.environ[hr_progress.ENV] = str(channel) if progress else os.devnull
        os.environ[RECEIPT_ENV] = str(receipt)
        try:
            if progress:
                with ProgressTail(channel, f"{notebook} {params['preset']}"):
                    pm.execute_notebook(str(nb_path), str(executed), parameters=params, kernel_name=kernel,
                                        progress_bar=True, cwd=str(ROOT / "notebooks"))
            else:
                pm.execute_notebook(str(nb_path), str(executed), parameters=params, kernel_name=kernel,
                                    progress_bar=False, cwd=str(ROOT / "notebooks"))
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        if not receipt.is_file():
            raise ConfigError(f"{nb_path.name} finished without committing its results")
        # The notebook moved its results into place as its last step; add the executed copy.
        out_dir = Path(json.loads(receipt.read_text())["final"])
        write_executed(executed, out_dir / f"{notebook}.ipynb", source=nb_path)
        os.replace(out_dir / f"{notebook}.ipynb.tmp", out_dir / f"{notebook}.ipynb")
    return out_dir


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


def resolve(path: str | Path) -> Path:
    """A path from a parameter: absolute as given, relative to the repository otherwise."""
    path = Path(path)
    return path if path.is_absolute() else ROOT / path


def results_dir(notebook: str, preset: str, root: str | Path = "results") -> Path:
    return resolve(root) / notebook / preset


def _plain(value):
    """A value as JSON has it (tuples as lists, keys as strings), so that a resolved config
    and a preset file's YAML compare equal when they say the same."""
    return json.loads(json.dumps(value, sort_keys=True, default=str))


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
    have, want = _plain(parameters), _plain(base)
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
    digest = hashlib.sha256(json.dumps(_plain(overrides), sort_keys=True).encode()).hexdigest()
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
    (:func:`run_overrides`), they decide the folder, ``<preset>`` or ``<preset>+<hash>``."""

    def __init__(self, notebook: str, preset: str, parameters: dict | None = None,
                 root: str | Path = "results"):
        self.notebook, self.preset = notebook, preset
        self.root = root
        self.parameters = parameters or {}
        self.overrides = run_overrides(notebook, preset, self.parameters, self._complete(None))
        self.final = results_dir(notebook, results_folder_name(preset, self.overrides), root)
        self.final.parent.mkdir(parents=True, exist_ok=True)
        self.dir = Path(tempfile.mkdtemp(prefix=f".tmp-{preset}-", dir=self.final.parent))
        self.t0 = time.time()
        # The code that runs is the code at the start: later commits must not be credited.
        self.commit_at_start = provenance.git_commit()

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
        prov = provenance.collect(self.preset, time.time() - self.t0, self.parameters, **extra)
        prov.update(self.commit_at_start)
        prov["overrides"] = _plain(self.overrides)
        (self.dir / "provenance.json").write_text(json.dumps(prov, indent=2, default=str))
        old = None
        if self.final.exists():
            old = self.final.with_name(f".old-{self.preset}-{os.getpid()}")
            os.replace(self.final, old)
        os.replace(self.dir, self.final)
        if old is not None:
            # Keep the executed notebook of the previous run only until the runner writes the new one.
            shutil.rmtree(old, ignore_errors=True)
        receipt = os.environ.get(RECEIPT_ENV)
        if receipt:
            Path(receipt).write_text(json.dumps({"final": str(self.final)}))
        return self.final

    def abort(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def asdict(cfg) -> dict:
    return dataclasses.asdict(cfg)


def main(argv=None) -> int:
    from hr.config import parse_override

    ap = argparse.ArgumentParser(prog="python -m hr.workbook", description=__doc__.split("\n")[0])
    ap.add_argument("notebook", help="notebook name in notebooks/ (e.g. toy_horizon)")
    ap.add_argument("--preset", default="cpu", help="ci, cpu or paper (default: cpu)")
    ap.add_argument("--kernel", default=None, help="Jupyter kernel (default: the notebook's)")
    ap.add_argument("overrides", nargs="*", help="key=value parameter overrides")
    args = ap.parse_intermixed_args(argv)
    t0 = time.time()
    try:
        overrides = dict(parse_override(o) for o in args.overrides)
        out = run(args.notebook, args.preset, overrides, kernel=args.kernel)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(summary_line(args.notebook, out, time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
