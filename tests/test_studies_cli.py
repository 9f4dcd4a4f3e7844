"""The command line of the sweep notebooks (``python -m hr.sweep``, :mod:`hr.studies.cli`), and
the layering it relies on: the run engine and the shared plotting import no study."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from hr.studies import cli


@pytest.mark.parametrize("module", ["hr.sweep", "hr.plotting"])
def test_the_engine_and_the_shared_plotting_import_no_study(module):
    code = f"import sys, {module}; print(sorted(m for m in sys.modules if m.startswith('hr.studies')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "JAX_PLATFORMS": "cpu"})
    assert out.stdout.strip() == "[]"


def test_python_m_hr_sweep_runs_the_studies_command_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "hr.sweep", "--status", "--notebook", "data_scaling",
                          "--preset", "ci", f"runs_root={tmp_path}"], capture_output=True, text=True,
                         env={**os.environ, "JAX_PLATFORMS": "cpu"})
    assert out.returncode == 0, out.stderr
    assert "4 runs in" in out.stdout and out.stdout.count(" new ") >= 4
    assert not any(tmp_path.iterdir())


def test_command_line_shows_and_checks_a_preset(tmp_path, capsys):
    assert cli.main(["--status", "--preset", "ci", f"runs_root={tmp_path}"]) == 0
    out = capsys.readouterr().out
    assert "4 runs in" in out and "0 finished" in out and out.count(" new ") >= 4
    assert cli.main(["--preset", "ci", "stepz=3"]) == 2
    assert "'stepz'" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_command_line_advances_several_notebooks_runs_as_one_set(tmp_path, capsys):
    root = f"runs_root={tmp_path}"
    assert cli.main(["--status", "--notebook", "flat_ablations", "--preset", "ci", root]) == 0
    flat = capsys.readouterr().out
    assert cli.main(["--status", "--notebook", "model_size", "--preset", "ci", root]) == 0
    size = capsys.readouterr().out
    assert cli.main(["--status", "--notebook", "flat_ablations", "--notebook", "model_size",
                       "--preset", "ci", root]) == 0
    both = capsys.readouterr().out
    ids = {name: {line.split()[1] for line in out.splitlines() if line.startswith("  ")}
           for name, out in (("flat", flat), ("size", size), ("both", both))}
    assert ids["flat"] & ids["size"]  # the shared default runs ...
    assert ids["both"] == ids["flat"] | ids["size"]  # ... are listed (and run) once
    assert f"{len(ids['both'])} runs in" in both
    # singletask's runs come from its own builder (its variants are the notebook's defaults)
    assert cli.main(["--status", "--notebook", "singletask", "--preset", "ci", root]) == 0
    assert "singletask" in capsys.readouterr().out
    assert cli.main(["--status", "--notebook", "toy_horizon", root]) == 2
    assert "has no sweep" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_command_line_extend_kept_starts_no_run_without_a_checkpoint_to_extend(tmp_path, capsys):
    # nothing is finished here, so no run extends one: nothing is trained or generated
    args = ["--extend-kept", "--preset", "ci", f"runs_root={tmp_path / 'runs'}",
            f"dataset_root={tmp_path / 'data'}", "steps=400"]
    assert cli.main(args) == 0
    out = capsys.readouterr().out
    assert "--extend-kept: 0 of 4 unfinished run(s) extend a finished run" in out and "0 runs in" in out
    assert not any(tmp_path.rglob("*.npz")) and not any(tmp_path.rglob("run.json"))


@pytest.mark.slow  # two tiny training runs
def test_command_line_extend_kept_trains_the_twin_of_the_run_finished_here(tmp_path, capsys):
    # logs every 50 steps (ci's interval follows its steps), so that 200 steps are 400's first
    root = [f"runs_root={tmp_path / 'runs'}", f"dataset_root={tmp_path / 'data'}",
            "train_overrides={log_interval: 50}"]
    assert cli.main(["--preset", "ci", *root, "methods=[fbc]", "easy_tasks=[]", "sizes=[1]"]) == 0
    capsys.readouterr()
    # of the 4 runs at 400 steps only fbc's on 1 shard has a finished 200-step run to extend
    assert cli.main(["--extend-kept", "--preset", "ci", *root, "steps=400"]) == 0
    out = capsys.readouterr()
    assert "--extend-kept: 1 of 4 unfinished run(s)" in out.out
    assert cli.main(["--status", "--preset", "ci", *root, "steps=400"]) == 0
    (done,) = [line.split()[1] for line in capsys.readouterr().out.splitlines() if line.startswith("  finished")]
    # it started from the 200-step run's checkpoint: steps 1-200 were not trained again
    assert json.loads((tmp_path / "runs" / done / "extended.json").read_text())["step"] == 200


def test_command_line_makes_only_the_datasets_and_resumes_them(tmp_path, capsys):
    runs, data = tmp_path / "runs", tmp_path / "data"
    args = ["--datasets", "--preset", "ci", f"runs_root={runs}", f"dataset_root={data}"]
    assert cli.main(args) == 0
    out = capsys.readouterr()
    assert "making the datasets of 4 unfinished run(s)" in out.out
    (folder,) = data.iterdir()  # both sizes read the first shards of one folder
    made = sorted(p.name for p in folder.rglob("*.npz"))
    assert len([n for n in made if "-val" not in n]) == 2, made  # the larger size's 2 shards
    assert not runs.exists() or not any(runs.iterdir())  # nothing trained
    stamps = {p: p.stat().st_mtime_ns for p in folder.rglob("*.npz")}
    assert cli.main(args) == 0  # again: every shard is kept, none is made twice
    again = capsys.readouterr()
    assert "already complete" in again.out + again.err
    assert {p: p.stat().st_mtime_ns for p in folder.rglob("*.npz")} == stamps
    with pytest.raises(SystemExit):
        cli.main(["--datasets", "--status", "--preset", "ci", f"runs_root={runs}"])
    assert "does not go with --status" in capsys.readouterr().err
