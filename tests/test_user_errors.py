"""Nothing a user types deletes results or passes a wrong number (issue #29).

Folder names from user input, the integrity of finished runs (cached and archived), strict
YAML, and one ``error: ...`` line with exit status 2 (130 for Ctrl-C) from every entry point:
each case with the real thing where that is what is tested (a second process, a signal, a
read-only folder, a full file system).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import types
from pathlib import Path

import pytest

from hr import locks, presets, sweep, workbook
from hr.config import ConfigError, read_yaml, require_name

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from test_sweep import toy_runs, toy_train  # noqa: E402
from test_train import data_dir as data_dir  # noqa: E402 (a fixture)


def tree(folder: Path) -> dict:
    """Every file under ``folder`` with its bytes (what must stay untouched)."""
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(err: str) -> str:
    """The stderr of a command that failed for the user: its last line is ``error: ...``
    and no traceback precedes it."""
    assert "Traceback" not in err, err[-3000:]
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: "), err[-3000:]
    return last


# --------------------------------------------------------------------------------------------
# Folder names


@pytest.mark.parametrize("name", [".", "..", "", None, "../../escape", "a/b", ".tmp-ci-x",
                                  "-rf", "a\\b", "x" * 101])
def test_a_folder_name_is_a_name(name):
    with pytest.raises(ConfigError, match="must be a folder name"):
        require_name(name, "preset")


@pytest.mark.parametrize("name", ["ci", "cpu+0a1b2c3d", "my_run-2.1"])
def test_good_folder_names_pass(name):
    assert require_name(name, "preset") == name


@pytest.fixture()
def committed_results(tmp_path):
    """A results folder with a committed study (small files) and another run's folder."""
    root = tmp_path / "results"
    for sub in ("cpu", "ci+0a1b2c3d"):
        d = root / "toy_horizon" / sub
        d.mkdir(parents=True)
        (d / "summary.csv").write_text(f"the {sub} study\n")
    (root / "runs" / "0123456789abcdef").mkdir(parents=True)
    (root / "runs" / "0123456789abcdef" / "done.json").write_text("{}\n")
    return root


@pytest.mark.parametrize("preset", [".", "..", "../../escape", "", "cpu/..", "/tmp"])
def test_results_writer_refuses_a_path_as_preset_and_touches_nothing(committed_results, preset):
    before = tree(committed_results)
    with pytest.raises(ConfigError, match="'preset' must be a folder name"):
        workbook.ResultsWriter("toy_horizon", preset, {}, root=committed_results)
    assert tree(committed_results) == before
    assert sorted(p.name for p in (committed_results / "toy_horizon").iterdir()) == ["ci+0a1b2c3d", "cpu"]


def run_cli(module, *args, timeout=300, cwd=None):
    return subprocess.run([sys.executable, "-m", module, *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


@pytest.mark.parametrize("override", ["preset=.", "preset=../../escape", "preset="])
def test_workbook_refuses_a_path_as_preset_before_any_work(committed_results, override):
    before = tree(committed_results)
    res = run_cli("hr.workbook", "toy_horizon", "--preset", "ci", override,
                  f"results_root={committed_results}")
    assert res.returncode == 2, res.stderr[-2000:]
    assert "'preset' must be a folder name" in one_error_line(res.stderr)
    assert tree(committed_results) == before


def _dead_lock(folder: Path) -> None:
    """``folder/.lock`` held by a real second process that then exits (a killed writer)."""
    code = ("import sys, os\nfrom hr import locks\n"
            "ctx = locks.hold(sys.argv[1], 'writing results'); ctx.__enter__(); os._exit(0)")
    subprocess.run([sys.executable, "-c", code, str(folder)], check=True)
    assert (folder / ".lock").is_file()


def test_a_later_writer_removes_what_dead_writers_left(committed_results):
    parent = committed_results / "toy_horizon"
    dead = parent / ".tmp-cpu-dead"
    dead.mkdir()
    (dead / "half.csv").write_text("partial\n")
    _dead_lock(dead)
    alive = parent / ".tmp-cpu-alive"
    alive.mkdir()
    (alive / ".lock").write_text(json.dumps({**locks._me(), "purpose": "x"}))
    # A fresh folder without a lock (a writer between making its folder and locking it).
    unlocked = parent / ".tmp-cpu-unlocked"
    unlocked.mkdir()
    # A dead process moved the committed folder aside and never put the new one in its place.
    lost = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    os.replace(parent / "cpu", parent / f".old-cpu-{lost}")
    writer = workbook.ResultsWriter("toy_horizon", "mine", {}, root=committed_results)
    try:
        assert not dead.exists() and alive.exists() and unlocked.exists()
        assert (parent / "cpu" / "summary.csv").read_text() == "the cpu study\n"
        assert not list(parent.glob(".old-*"))
        assert locks.holder(writer.dir)["pid"] == os.getpid()
    finally:
        writer.abort()
    assert not writer.dir.exists()


def _age(folder: Path, seconds: float) -> None:
    """Every file and folder under ``folder`` (itself included) last written ``seconds`` ago."""
    when = time.time() - seconds
    for p in [*folder.rglob("*"), folder]:
        os.utime(p, (when, when))


def test_unlocked_temporary_folders_of_an_earlier_version_are_removed_after_a_day(
        committed_results, capsys):
    """An earlier version's writer did not lock its ``.tmp-*`` folder: one in which nothing
    was written for more than 24 hours is removed, with a note; a younger one is left."""
    parent = committed_results / "toy_horizon"
    old = parent / ".tmp-cpu-old"
    (old / "figures").mkdir(parents=True)
    (old / "figures" / "a.png").write_bytes(b"png")
    (old / "half.csv").write_text("partial\n")
    _age(old, 3 * 86400)
    recent_file = parent / ".tmp-cpu-recentfile"  # an old folder, one file written an hour ago
    (recent_file / "sub").mkdir(parents=True)
    (recent_file / "sub" / "new.csv").write_text("x\n")
    _age(recent_file, 3 * 86400)
    os.utime(recent_file / "sub" / "new.csv", (time.time() - 3600,) * 2)
    young = parent / ".tmp-cpu-young"  # just under a day
    young.mkdir()
    (young / "x.csv").write_text("x\n")
    _age(young, workbook.UNLOCKED_STALE_S - 600)
    before = tree(parent / "cpu")
    capsys.readouterr()
    writer = workbook.ResultsWriter("toy_horizon", "mine", {}, root=committed_results)
    try:
        assert not old.exists()
        assert recent_file.is_dir() and young.is_dir()
        assert tree(parent / "cpu") == before
    finally:
        writer.abort()
    note = [line for line in capsys.readouterr().err.splitlines() if ".tmp-cpu-old" in line]
    assert len(note) == 1, note
    assert "removed" in note[0] and "no lock, nothing written for 72h00m" in note[0]
    assert "recentfile" not in note[0] and "young" not in note[0]
    # Nothing to remove: no note.
    workbook.ResultsWriter("toy_horizon", "mine", {}, root=committed_results).abort()
    assert "removed" not in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# Finished runs verify


def _truncate(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]))


@pytest.mark.parametrize("name", ["train.csv", "eval.csv"])
def test_a_cached_run_whose_log_was_cut_is_reported_and_run_again(tmp_path, name, capsys):
    runs = toy_runs(tmp_path)
    root = tmp_path / "runs"
    assert sweep.run_sweep(runs, root, run_fn=toy_train, progress=False).ok
    done = json.loads((sweep.run_dir(root, runs[0]) / "done.json").read_text())
    assert done["last_step"] == 40 and done["files"][name]["rows"] == (40 if name == "train.csv" else 4)
    full = (sweep.run_dir(root, runs[0]) / name).read_text()
    _truncate(sweep.run_dir(root, runs[0]) / name)
    assert sweep.run_status(root, runs[0]) == "damaged"
    rows = 40 if name == "train.csv" else 4
    assert sweep.damage(root, runs[0]) == f"{name} has {rows - 1} rows, done.json records {rows}"
    assert sweep.load_evals(runs, root).run.unique().tolist() == [runs[1].id]
    capsys.readouterr()
    report = sweep.run_sweep(runs, root, run_fn=toy_train, progress=False)
    err = capsys.readouterr().err
    assert f"run {runs[0].id}" in err and "failed its check" in err and "run again" in err
    assert [r.status for r in report.results] == ["finished", "skipped"]
    assert (sweep.run_dir(root, runs[0]) / name).read_text() == full
    aside = list(root.glob(f"{runs[0].id}.damaged-*"))
    assert len(aside) == 1 and (aside[0] / "done.json").is_file()  # kept, not deleted
    assert sweep.run_status(root, runs[0]) == "finished"


@pytest.mark.parametrize("name", ["train.csv", "eval.csv"])
def test_a_damaged_archived_run_is_refused_by_id(tmp_path, name):
    runs = toy_runs(tmp_path)
    root, archive = tmp_path / "runs", tmp_path / "results" / "runs"
    assert sweep.run_sweep(runs, root, run_fn=toy_train, progress=False, archive=archive).ok
    shutil.rmtree(root)  # a fresh machine: only the archive
    path = sweep.run_dir(archive, runs[1]) / name
    path.write_text(path.read_text().replace("\n1", "\n9", 1))  # same rows, another number
    before = tree(archive)
    for call in (lambda: sweep.run_status(root, runs[1], archive),
                 lambda: sweep.load_evals(runs, root, archive=archive),
                 lambda: sweep.run_sweep(runs, root, run_fn=toy_train, progress=False,
                                         archive=archive)):
        with pytest.raises(sweep.DamagedRunError, match=f"archived run {runs[1].id} .*{name}"):
            call()
    assert tree(archive) == before
    assert sweep.run_status(root, runs[0], archive) == "finished"


@pytest.mark.parametrize("name", ["train.csv", "eval.csv"])
def test_committed_runs_of_the_old_format_are_checked_against_their_settings(tmp_path, name):
    """The archived runs in results/runs have a done.json without the record: their logs
    must hold the steps their settings write."""
    archived = sorted((workbook.ROOT / "results" / "runs").glob("*/done.json"))
    assert archived, "no archived runs"
    for done in archived:
        assert sweep.verify_run(done.parent) is None, done.parent
    old = [d.parent for d in archived if "files" not in json.loads(d.read_text())]
    assert old, "no archived run of the old format"
    src = old[0]
    copy = tmp_path / src.name
    shutil.copytree(src, copy)
    _truncate(copy / name)
    why = sweep.verify_run(copy)
    assert why is not None and why.startswith(f"{name} has ")


def test_logged_steps_are_what_the_training_loop_writes():
    from types import SimpleNamespace

    from hr.train import _is_eval_step, logged_steps

    for steps, log, every, start, at in ((60, 10, 30, 1, ()), (30000, 2500, 10000, 10000, ()),
                                         (7, 3, 0, 1, ()), (50, 7, 5, 12, ()), (1, 5, 5, 1, ()),
                                         (120, 10, 20, 80, (20,)), (50, 7, 0, 1, (3, 50)),
                                         (60, 10, 30, 1, (1, 30, 31))):
        cfg = SimpleNamespace(eval_interval=every, eval_from=start, eval_at=at)
        want_train = [s for s in range(1, steps + 1) if s % log == 0 or s == steps]
        want_eval = [s for s in range(1, steps + 1) if _is_eval_step(s, cfg)]
        assert logged_steps(steps, log, every, start, at) == (want_train, want_eval)


def test_sweep_status_names_a_damaged_run(tmp_path):
    """``python -m hr.sweep --status`` on a cache whose finished run lost rows."""
    runs_root = tmp_path / "runs"
    archive = workbook.ROOT / "results" / "runs"
    # One committed run of data_scaling's cpu preset, copied into an empty cache.
    from hr.studies.registry import notebook_runs

    _, runs = notebook_runs("data_scaling", "cpu")
    run = next(r for r in runs if (archive / r.id / "done.json").is_file())
    shutil.copytree(archive / run.id, runs_root / run.id)
    _truncate(runs_root / run.id / "eval.csv")
    res = run_cli("hr.sweep", "--notebook", "data_scaling", "--status", f"runs_root={runs_root}",
                  "runs_archive=")
    assert res.returncode == 0, res.stderr[-2000:]
    line = next(x for x in res.stdout.splitlines() if run.id in x)
    assert line.split()[0] == "damaged" and "eval.csv has 2 rows" in line, line


# --------------------------------------------------------------------------------------------
# A killed worker


def _sweep_in_a_thread(runs, root):
    import threading

    out = {}

    def target():
        try:
            out["report"] = sweep.run_sweep(runs, root, workers=2, run_fn=toy_train, progress=False)
        except BaseException as e:  # noqa: BLE001 - shown by the test
            out["error"] = e

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, out


def _wait_for(pred, timeout=180):
    deadline = time.time() + timeout
    while time.time() < deadline:
        got = pred()
        if got:
            return got
        time.sleep(0.05)
    raise AssertionError("timed out waiting")


def _pid_in(path: Path) -> int | None:
    try:
        return int(path.read_text())
    except (OSError, ValueError):
        return None  # not there yet, or being written


def _report(thread, out, within=60):
    thread.join(timeout=within)
    assert not thread.is_alive(), f"the sweep did not report the killed worker within {within} s"
    assert "error" not in out, repr(out.get("error"))
    return out["report"]


@pytest.mark.slow
def test_a_killed_worker_is_named_with_its_signal_and_run(tmp_path):
    runs = toy_runs(tmp_path, agents=("fbc", "sacbc"), sleep=0.05, steps=4000)  # 200 s a run
    root = tmp_path / "runs"
    thread, out = _sweep_in_a_thread(runs, root)
    pid_file = sweep.run_dir(root, runs[0]) / "pid.txt"
    pid = _wait_for(lambda: _pid_in(pid_file))
    os.kill(pid, signal.SIGKILL)
    report = _report(thread, out)
    errors = {r.run_id: r.error for r in report.results}
    assert errors[runs[0].id] == (f"worker process {pid} running run {runs[0].id} "
                                  "was killed by signal SIGKILL; run the sweep again to resume it")
    assert "SIGKILL" in errors[runs[1].id] and runs[0].id in errors[runs[1].id]
    assert "BrokenProcessPool" not in str(report)


@pytest.mark.slow
def test_the_death_of_the_worker_started_last_is_seen_at_once(tmp_path, monkeypatch):
    """The race behind a flaky failure (CPython 3.11): the pool starts its workers on demand,
    just after waking its manager thread, which can then wait on the workers' sentinels
    without the one started last; nothing wakes it again, so that worker's death went unseen
    until the other run ended. Forced here: the last worker is hidden from the manager thread
    while it re-enters its wait."""
    from concurrent.futures import process as cfp

    spawn = getattr(cfp.ProcessPoolExecutor, "_spawn_process", None)
    if spawn is None:
        pytest.skip("this Python's process pool starts its workers otherwise")
    last = []

    def spawn_unseen(self):
        spawn(self)
        if len(self._processes) == self._max_workers and self._executor_manager_thread is not None:
            pid, proc = self._processes.popitem()
            self._executor_manager_thread_wakeup.wakeup()
            time.sleep(0.5)  # the manager thread waits again, without this worker
            self._processes[pid] = proc
            last.append(pid)

    monkeypatch.setattr(cfp.ProcessPoolExecutor, "_spawn_process", spawn_unseen)
    runs = toy_runs(tmp_path, agents=("fbc", "sacbc"), sleep=0.05, steps=4000)
    root = tmp_path / "runs"
    thread, out = _sweep_in_a_thread(runs, root)
    pid_files = [sweep.run_dir(root, r) / "pid.txt" for r in runs]
    _wait_for(lambda: last and last[0] in [_pid_in(f) for f in pid_files])
    victim = runs[[_pid_in(f) for f in pid_files].index(last[0])]
    os.kill(last[0], signal.SIGKILL)
    report = _report(thread, out)
    errors = {r.run_id: r.error for r in report.results}
    assert errors[victim.id] == (f"worker process {last[0]} running run {victim.id} "
                                 "was killed by signal SIGKILL; run the sweep again to resume it")


# --------------------------------------------------------------------------------------------
# YAML and hr.train's command line


def test_yaml_with_a_duplicated_key_is_refused_with_both_lines(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("agent: fbc\nsteps: 100\nagent_config:\n  alpha: 1\nsteps: 200\n")
    with pytest.raises(ConfigError, match=r"duplicate key 'steps' at line 5 \(first at line 2\)"):
        read_yaml(path)
    path.write_text("agent_config:\n  alpha: 1\n  alpha: 2\n")
    with pytest.raises(ConfigError, match=r"duplicate key 'alpha' at line 3 \(first at line 2\)"):
        read_yaml(path)
    path.write_text("steps: 100\nseed: 1\n")
    assert read_yaml(path) == {"steps": 100, "seed": 1}


ENV = "pointmaze-medium-navigate-oraclerep-v0"


def train_main(capsys, *argv) -> str:
    from hr.train import main

    assert main(list(argv)) == 2
    return one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("text, message", [
    ("steps: 100\nsteps: 200\n", "duplicate key 'steps' at line 2 (first at line 1)"),
    ("agent_config: 5\n", "line 1: parameter 'agent_config' must be a mapping"),
    ("seed: 1\nsteps: abc\n", "line 2: parameter 'steps' must be an integer, got 'abc'"),
    ("seed: 1\nagent_config:\n  discount: abc\n", "line 3: parameter 'discount' must be a number"),
    ("agent_config:\n  actor_hidden: [64, x]\n", "line 2: parameter 'actor_hidden[1]' must be an integer"),
    ("stepz: 10\n", "line 1: unknown parameter 'stepz' (did you mean 'steps'?)"),
])
def test_train_config_files_are_read_strictly_and_name_the_file_and_line(tmp_path, capsys, text, message):
    cfg = tmp_path / "run.yaml"
    cfg.write_text(text)
    line = train_main(capsys, "--config", str(cfg), "--env", ENV, "--data", str(tmp_path))
    assert line.startswith(f"error: {cfg}") and message in line, line


@pytest.mark.parametrize("override", ["steps=abc", "agent.discount=abc", "discount=abc"])
def test_a_bad_value_given_on_the_command_line_is_not_blamed_on_the_config_file(tmp_path, capsys, override):
    cfg = tmp_path / "run.yaml"
    cfg.write_text("seed: 1\nsteps: 100\nagent_config:\n  discount: 0.99\n")
    line = train_main(capsys, "--config", str(cfg), "--env", ENV, "--data", str(tmp_path), override)
    assert line.startswith("error: parameter '") and "run.yaml" not in line, line


@pytest.fixture()
def own_preset(tmp_path, monkeypatch):
    """``own_preset(notebook, text)``: a preset file ``mine`` of ``notebook`` (in a folder of the
    test's: the checkout's papermill_params are not touched); returns its path."""
    def make(notebook, text):
        path = tmp_path / "papermill_params" / notebook / "mine.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path

    monkeypatch.setattr(presets, "preset_path",
                        lambda notebook, preset: tmp_path / "papermill_params" / notebook / f"{preset}.yaml")
    return make


def test_sweep_names_the_preset_file_and_line_of_a_bad_value(own_preset, capsys):
    from hr.studies import cli

    ci = (workbook.ROOT / "papermill_params" / "data_scaling" / "ci.yaml").read_text()
    path = own_preset("data_scaling", ci + "agent_overrides: 5\n")
    line_no = len(ci.splitlines()) + 1
    assert cli.main(["--notebook", "data_scaling", "--preset", "mine", "--status"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == (f"error: {path}, line {line_no}: parameter 'agent_overrides' must be a mapping, "
                    "got 5"), line
    # Given on the command line instead, the value is not the file's.
    assert cli.main(["--notebook", "data_scaling", "--preset", "mine", "--status", "agent_overrides=6"]) == 2
    assert one_error_line(capsys.readouterr().err) == "error: parameter 'agent_overrides' must be a mapping, got 6"


def test_workbook_names_the_preset_file_and_line_of_a_bad_value(own_preset, capsys, tmp_path):
    ci = (workbook.ROOT / "papermill_params" / "toy_horizon" / "ci.yaml").read_text()
    path = own_preset("toy_horizon", ci.replace("steps: 400", "steps: abc"))
    line_no = next(i for i, x in enumerate(path.read_text().splitlines(), 1) if x.startswith("steps:"))
    assert workbook.main(["toy_horizon", "--preset", "mine", f"results_root={tmp_path / 'results'}"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == f"error: {path}, line {line_no}: parameter 'steps' must be an integer, got 'abc'", line
    assert not (tmp_path / "results").exists()


def test_train_says_a_folder_given_as_config_is_a_folder(tmp_path, capsys):
    assert train_main(capsys, "--config", str(tmp_path)) == f"error: {tmp_path} is a folder, not a YAML file"


def test_train_accepts_overrides_after_options(tmp_path, capsys):
    """``steps=100 --out t5 seed=...``: both overrides are read (the bad seed is the error)."""
    line = train_main(capsys, "--env", ENV, "--data", str(tmp_path), "steps=100", "--out",
                      str(tmp_path / "t5"), "seed=-1")
    assert "parameter 'seed' must be in [0, 2^32)" in line
    assert not (tmp_path / "t5").exists()


# --------------------------------------------------------------------------------------------
# Real read-only and full file systems


@pytest.fixture()
def mount_tmpfs(tmp_path):
    """``mount(name, size, files, readonly)``: a real tmpfs of ``size`` (made read-only after
    ``files`` are written) at ``tmp_path/name``; unmounted afterwards."""
    mounted = []

    def mount(name, size="256k", files=None, readonly=False):
        point = tmp_path / name
        point.mkdir()
        res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(point)],
                             capture_output=True, text=True)
        if res.returncode:
            pytest.skip(f"cannot mount a tmpfs here (root and CAP_SYS_ADMIN needed): {res.stderr.strip()}")
        mounted.append(point)
        for rel, text in (files or {}).items():
            (point / rel).parent.mkdir(parents=True, exist_ok=True)
            (point / rel).write_text(text)
        if readonly:
            subprocess.run(["mount", "-o", "remount,ro", str(point)], check=True)
        return point

    yield mount
    for point in mounted:
        subprocess.run(["umount", "-l", str(point)], check=False)


def test_generation_into_a_read_only_folder_is_one_line(mount_tmpfs, capsys):
    from hr.envs import generate as gen

    ro = mount_tmpfs("ro", readonly=True)
    assert gen.main(["pointmaze-medium", "--out", str(ro / "ds"), "--shards", "1", "--episodes",
                     "1", "--length", "10", "--no-progress"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith("error: cannot generate pointmaze-medium in ") and "read-only file system" in line


def test_generation_with_nothing_to_make_says_so(tmp_path, capsys):
    from hr.envs import generate as gen

    argv = ["pointmaze-medium", "--out", str(tmp_path), "--shards", "1", "--episodes", "1",
            "--val-episodes", "1", "--length", "10", "--no-progress"]
    assert gen.main(argv) == 0 and "transitions/s" in capsys.readouterr().out
    assert gen.main(argv) == 0
    out = capsys.readouterr().out
    assert "nothing to make" in out and "nan" not in out and "skipped 1 complete" in out


def test_workbook_with_a_read_only_results_folder_is_one_line(mount_tmpfs):
    ro = mount_tmpfs("results", files={"toy_horizon/cpu/summary.csv": "committed\n"}, readonly=True)
    before = tree(ro)
    res = run_cli("hr.workbook", "toy_horizon", "--preset", "ci", f"results_root={ro}")
    assert res.returncode == 2, res.stderr[-3000:]
    line = one_error_line(res.stderr)
    assert line.startswith(f"error: cannot write results in {ro / 'toy_horizon'}: read-only file "
                           f"system ({ro / 'toy_horizon'}/.tmp-ci-"), line
    assert tree(ro) == before


def test_a_failed_saves_late_write_wakeups_are_dropped_and_nothing_else(monkeypatch):
    """A failed save's other tensorstore writes end later, each waking the asyncio loop that
    awaited it, which orbax has closed by then: tensorstore reports each as an unraisable
    exception (a bare traceback on stderr, at any time up to exit). After a failed save those
    are dropped; any other unraisable exception still reaches the hook that was there."""
    import asyncio

    import tensorstore as ts

    from hr import checkpoints

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    loop = asyncio.new_event_loop()
    loop.close()

    def late_writes():
        promise, future = ts.Promise.new()
        future.add_done_callback(lambda f: loop.call_soon_threadsafe(print))  # as asyncio's wrapper does
        threading.Thread(target=promise.set_result, args=(None,)).start()
        deadline = time.monotonic() + 10
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)  # the callback runs after done() turns true

    late_writes()
    assert [str(e) for e in seen] == ["Event loop is closed"]  # what a bare hook prints today
    checkpoints._quiet_closed_loop_wakeups()
    checkpoints._quiet_closed_loop_wakeups()  # once only, however many saves fail
    late_writes()
    assert len(seen) == 1
    sys.unraisablehook(types.SimpleNamespace(exc_value=RuntimeError("Event loop is closed")))  # not asyncio's
    sys.unraisablehook(types.SimpleNamespace(exc_value=ValueError("other")))
    assert [str(e) for e in seen] == ["Event loop is closed", "Event loop is closed", "other"]


@pytest.mark.slow
def test_training_on_a_full_disk_is_one_line_and_leaves_no_partial_checkpoint(mount_tmpfs, data_dir):
    full = mount_tmpfs("full", size="64k")
    res = run_cli("hr.train", "--env", ENV, "--data", str(data_dir), "--agent", "nsacbc",
                  "--out", str(full / "t"), "steps=40", "batch_size=16", "log_interval=10",
                  "save_interval=20", "eval_interval=0", "progress=false")
    assert res.returncode == 2, res.stderr[-3000:]
    assert res.stderr.strip().splitlines() == [
        f"error: cannot train in {full / 't'}: no space left on device ({full / 't' / 'checkpoints' / '20'})"]
    assert not list((full / "t" / "checkpoints").iterdir())  # no orbax temporary folder
    assert (full / "t" / "train.csv").is_file()  # the run resumes once there is room


def test_a_failed_checkpoint_write_leaves_no_warning_at_exit(tmp_path):
    """The full-disk case above, made certain: orbax may leave a write coroutine that is never
    awaited, in a reference cycle with the error; collected at exit, Python would warn about it
    after the one error line."""
    script = tmp_path / "full_disk.py"
    script.write_text(
        "import errno, gc, sys\n"
        "import hr.train as t\n"
        "from hr import checkpoints\n"
        "async def write_fragment():\n"
        "    pass\n"
        "def train(cfg, agent_cfg):\n"
        "    gc.disable()  # as when no collection comes before exit\n"
        "    checkpoints._quiet_closed_loop_wakeups()  # what a failed save does\n"
        "    e = OSError(errno.ENOSPC, 'No space left on device', 'checkpoints/20')\n"
        "    e.pending = [write_fragment(), e]\n"
        "    raise e\n"
        "t.check_data, t.train = (lambda cfg: None), train\n"
        f"sys.exit(t.main(['--env', {ENV!r}, '--data', {str(tmp_path)!r}, '--agent', 'nsacbc',"
        f" '--out', {str(tmp_path / 't')!r}]))\n")
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr[-3000:]
    assert res.stderr.strip().splitlines() == [
        f"error: cannot train in {tmp_path / 't'}: no space left on device (checkpoints/20)"]


# --------------------------------------------------------------------------------------------
# Errors raised inside the notebook, Ctrl-C, a GPU-less paper preset


@pytest.mark.parametrize("override, message", [
    ("steps=-1", "parameter 'steps' must be"),
    pytest.param("seeds=1.5", "parameter 'seeds' must be an integer, got 1.5", marks=pytest.mark.slow),
    pytest.param("lr=.nan", "parameter 'lr' must be a finite number, got nan", marks=pytest.mark.slow),
])
def test_a_config_error_inside_the_notebook_is_one_line(tmp_path, override, message):
    res = run_cli("hr.workbook", "toy_horizon", "--preset", "ci", override,
                  f"results_root={tmp_path / 'results'}")
    assert res.returncode == 2, res.stderr[-3000:]
    assert message in one_error_line(res.stderr)
    assert not list((tmp_path / "results").rglob(".tmp-*"))


@pytest.mark.slow
def test_backend_ray_without_ray_is_one_line(tmp_path):
    """Ray made unimportable for the notebook's kernel: a ``ray`` package that fails to import
    is first on its path."""
    fake = tmp_path / "noray" / "ray"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('No module named ray (test)')\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(fake.parent), os.environ.get("PYTHONPATH", "")])}
    res = subprocess.run([sys.executable, "-m", "hr.workbook", "sharsa_ablations", "--preset", "ci",
                          "backend=ray", f"results_root={tmp_path / 'results'}",
                          f"runs_root={tmp_path / 'runs'}", "runs_archive="],
                         capture_output=True, text=True, timeout=300, env=env)
    assert res.returncode == 2, res.stderr[-3000:]
    assert "backend 'ray' needs Ray" in one_error_line(res.stderr)


def start_workbook(tmp_path, *args):
    results = tmp_path / "results"
    # SIGINT as a terminal's foreground job has it: a pytest started in the background of a
    # non-interactive shell ignores SIGINT, and its children would inherit that. A handler
    # (not SIG_IGN) here is the default in the child.
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        # 20x the ci preset's steps, so that the interrupt lands before the notebook ends.
        proc = subprocess.Popen([sys.executable, "-m", "hr.workbook", "toy_horizon", "--preset", "ci",
                                 f"results_root={results}", f"cache_dir={tmp_path / 'cache'}", "steps=8000",
                                 *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)
    finally:
        signal.signal(signal.SIGINT, saved)
    return proc, results


def ctrl_c(proc, timeout=60) -> str:
    """One SIGINT to the process group (what Ctrl-C in a terminal does); its stderr."""
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate()
        pytest.fail(f"one Ctrl-C did not stop the workbook in {timeout} s: {err[-3000:]}")
    return err


INTERRUPTED = "error: toy_horizon (ci) interrupted; its results folder is left as it was"


@pytest.mark.slow
def test_ctrl_c_stops_the_workbook_cleanly_and_removes_its_temporary_folder(tmp_path):
    proc, results = start_workbook(tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline and not list(results.glob("toy_horizon/.tmp-*")):
        time.sleep(0.1)
    assert list(results.glob("toy_horizon/.tmp-*")), "the notebook never started writing"
    time.sleep(2)
    err = ctrl_c(proc)
    assert proc.returncode == 130, err[-3000:]
    assert one_error_line(err) == INTERRUPTED
    assert list((results / "toy_horizon").iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("after", [0.3, 1.5, 4.0, 8.0])
def test_ctrl_c_while_the_workbook_starts_is_one_line_too(tmp_path, after):
    """Ctrl-C during the imports (papermill's, JAX's: an interrupted extension import is an
    ImportError), the projection and the kernel's start: the same line and status."""
    proc, results = start_workbook(tmp_path)
    time.sleep(after)
    err = ctrl_c(proc)
    assert proc.returncode == 130, err[-3000:]
    assert one_error_line(err) == INTERRUPTED
    assert not list(results.rglob(".tmp-*"))


def test_ctrl_c_during_the_workbooks_own_imports_is_held_and_then_one_line(tmp_path):
    """A Ctrl-C while `python -m hr.workbook` imports its modules (before main(); a third of a
    second, more on a busy machine) once ended in Python's traceback and status -2. Here it
    arrives exactly there (at the import of tqdm): held, then the same one line and 130, and
    nothing written."""
    results = tmp_path / "results"
    code = (
        "import builtins, os, runpy, signal, sys\n"
        "real = builtins.__import__\n"
        "def imp(name, *a, **k):\n"
        "    if name == 'tqdm' and not hasattr(builtins, 'sent'):\n"
        "        builtins.sent = True\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = imp\n"
        f"sys.argv = ['hr.workbook', 'toy_horizon', '--preset', 'ci', 'results_root={results}']\n"
        "runpy.run_module('hr.workbook', run_name='__main__', alter_sys=True)\n")
    saved = signal.signal(signal.SIGINT, signal.default_int_handler)  # as start_workbook does
    try:
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    finally:
        signal.signal(signal.SIGINT, saved)
    assert res.returncode == 130, res.stderr[-3000:]
    assert one_error_line(res.stderr) == INTERRUPTED
    assert not results.exists()


def test_an_interrupt_lost_in_a_garbage_collector_callback_is_delivered_again():
    """JAX's gc callback runs at every collection; a KeyboardInterrupt raised in it is printed
    as "Exception ignored" and lost (seen: a Ctrl-C to the workbook that did nothing)."""
    import gc

    from hr.config import Interrupts

    armed = [True]

    def callback(phase, info):
        if phase == "start" and armed[0]:
            armed[0] = False
            signal.raise_signal(signal.SIGINT)
            for _ in range(1000):  # the handler runs here, inside the callback
                pass

    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    gc.callbacks.append(callback)
    try:
        with Interrupts() as interrupts:
            with pytest.raises(KeyboardInterrupt):
                gc.collect()
                for _ in range(10**7):  # where the main thread is next
                    pass
        assert interrupts.seen
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's again
    finally:
        gc.callbacks.remove(callback)
        signal.signal(signal.SIGINT, saved)
    assert signal.getsignal(signal.SIGINT) is saved


def test_an_interrupt_that_an_extension_prints_is_not_a_traceback(capsys):
    """numpy's import_array(), in a compiled extension whose import the Ctrl-C stopped inside
    numpy's, prints the interrupt with PyErr_Print (sys.excepthook) before raising ImportError:
    seen once as a traceback above the workbook's one line. PyErr_Print called here the same
    way prints nothing for the interrupt, and anything else as before."""
    import ctypes

    from hr.config import Interrupts

    def in_c(code: str) -> int:  # run by C, whose error goes to PyErr_Print, as the extension's
        return ctypes.pythonapi.PyRun_SimpleString(code.encode())

    saved = signal.signal(signal.SIGINT, signal.default_int_handler)
    hook = sys.excepthook
    try:
        with Interrupts() as interrupts:
            assert in_c("raise ValueError('not an interrupt')") == -1
            assert not interrupts.seen
            assert in_c("import signal\nsignal.raise_signal(signal.SIGINT)\nfor _ in range(1000): pass") == -1
            assert interrupts.seen
        assert sys.excepthook is hook
        assert in_c("raise KeyboardInterrupt") == -1  # out of the command: printed as before
    finally:
        signal.signal(signal.SIGINT, saved)
    err = capsys.readouterr().err
    assert err.count("Traceback") == 2, err
    assert "ValueError: not an interrupt" in err  # the hook that was there
    assert err.count("KeyboardInterrupt") == 1 and err.rstrip().endswith("KeyboardInterrupt"), err


def test_the_paper_preset_without_a_gpu_says_how_long_and_asks_for_a_flag(tmp_path):
    if workbook.accelerator() is not None:
        pytest.skip("this machine has an accelerator: the paper preset is not refused")
    res = run_cli("hr.workbook", "toy_horizon", "--preset", "paper", f"results_root={tmp_path}")
    assert res.returncode == 2, res.stderr[-3000:]
    line = one_error_line(res.stderr)
    steps, rate, source = workbook.projected_training("toy_horizon", "paper", {})
    assert steps == 17 * 5_000_000 and source == "results/toy_horizon/cpu/provenance.json"
    assert f"trains {steps:,} steps" in line and f"{steps / rate / 86400:,.1f} days" in line
    assert "no GPU" in line and "--allow-slow" in line
    assert not any(tmp_path.iterdir())
    # the ci preset is not slow: no projection stops it
    assert workbook.projected_training("toy_horizon", "ci", {})[0] == 6 * 400


def test_a_sweep_capped_by_max_runs_is_projected_for_the_runs_it_starts(tmp_path, monkeypatch):
    """max_runs=0 renders from finished runs and trains nothing: no projection refuses it (it
    once counted every unfinished run, 47 of cpu_levelled's, and asked for --allow-slow). The
    cap is taken after the finished runs are left out, as the sweep takes it."""
    from hr.studies.registry import notebook_runs

    over = {"runs_root": str(tmp_path), "runs_archive": None}
    runs = notebook_runs("data_scaling", "cpu", over)[1]
    finished = {r.id for r in runs[:3]}  # the sweep's first three runs have finished
    real = sweep.run_status
    monkeypatch.setattr(sweep, "run_status", lambda root, r, archive=None: "finished" if r.id in finished
                        else real(root, r, archive))
    steps = [int(r.train["steps"]) for r in runs[3:]]
    full, rate, _ = workbook.projected_training("data_scaling", "cpu", over)
    assert len(steps) > 3 and full == sum(steps) and rate > 0
    assert workbook.projected_training("data_scaling", "cpu", {**over, "max_runs": 3})[0] == sum(steps[:3])
    assert workbook.projected_training("data_scaling", "cpu", {**over, "max_runs": 50})[0] == sum(steps)
    nothing = workbook.projected_training("data_scaling", "cpu", {**over, "max_runs": 0})
    assert nothing[0] == 0
    workbook.check_time("data_scaling --preset cpu", *nothing)  # nothing to train: no refusal


def test_a_killed_evaluation_worker_is_named_not_a_broken_pipe():
    import numpy as np

    from hr.evaluation import VecEnv
    from hr.tasks import Task

    venv = VecEnv(Task.parse(ENV), num_envs=2, workers=1)
    try:
        venv.reset(np.array([0, 1]), np.array([1, 1]))  # it works before the kill
        pid = venv._procs[0].pid
        os.kill(pid, signal.SIGKILL)
        venv._procs[0].join(timeout=30)
        killed = rf"^an evaluation worker was killed \(process {pid} by signal SIGKILL\)$"
        with pytest.raises(RuntimeError, match=killed):
            venv.reset(np.array([0, 1]), np.array([1, 1]))
    finally:
        venv.close()
