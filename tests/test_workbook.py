"""Where a notebook's results go: a preset's folder holds that preset's own settings only."""

import dataclasses
import json
import shutil
import subprocess
import sys

import pytest

from hr import workbook
from hr.config import build
from hr.studies.data_scaling import StudyConfig
from hr.studies.toy_horizon import ToyStudyConfig

NOTEBOOKS = ["toy_horizon", "data_scaling", "flat_ablations", "model_size", "sharsa_ablations",
             "singletask"]


def resolved(notebook, preset, **changes):
    """The notebook's config for a preset (defaults, then the preset file), as the notebook's
    ResultsWriter gets it."""
    cls = ToyStudyConfig if notebook == "toy_horizon" else StudyConfig
    values = {**workbook.notebook_defaults(notebook), **workbook.load_preset(notebook, preset)}
    return dataclasses.asdict(build(cls, {**values, **changes}))


@pytest.mark.parametrize("notebook", NOTEBOOKS)
@pytest.mark.parametrize("preset", ["ci", "cpu", "paper"])
def test_a_presets_own_run_has_no_overrides(notebook, preset):
    assert workbook.run_overrides(notebook, preset, resolved(notebook, preset)) == {}


def test_what_counts_as_an_override():
    own = resolved("sharsa_ablations", "cpu")
    assert workbook.run_overrides("sharsa_ablations", "cpu", {**own, "steps": 100}) == {"steps": 100}
    # where and how it runs: no difference ...
    execution = {**own, "max_runs": 4, "workers": 1, "runs_root": "/tmp/r", "ray_address": "auto"}
    assert workbook.run_overrides("sharsa_ablations", "cpu", execution) == {}
    # ... unless the study did not finish
    partial = {**own, "max_runs": 4, "require_complete": False}
    assert workbook.run_overrides("sharsa_ablations", "cpu", partial, complete=False) == {
        "complete": False}
    assert workbook.run_overrides("sharsa_ablations", "cpu", partial, complete=True) == {}
    # a preset name without a file is the user's own folder
    assert workbook.run_overrides("toy_horizon", "mine", {"steps": 3}) == {}
    name = workbook.results_folder_name("cpu", {"steps": 100})
    assert name.startswith("cpu+") and len(name) == 12
    assert name == workbook.results_folder_name("cpu", {"steps": 100})
    assert name != workbook.results_folder_name("cpu", {"steps": 101})
    assert workbook.results_folder_name("cpu", {}) == "cpu"


@pytest.fixture()
def results_root(tmp_path):
    """A copy of the committed results of toy_horizon's cpu preset (small files only), with a
    sentinel file."""
    root = tmp_path / "results"
    src = workbook.ROOT / "results" / "toy_horizon" / "cpu"
    dst = root / "toy_horizon" / "cpu"
    dst.mkdir(parents=True)
    for p in src.glob("*.csv"):
        shutil.copyfile(p, dst / p.name)
    (dst / "SENTINEL").write_text("the committed study\n")
    return root


def snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def test_results_writer_never_replaces_the_presets_folder_with_other_settings(results_root):
    committed = results_root / "toy_horizon" / "cpu"
    before = snapshot(committed)
    own = resolved("toy_horizon", "cpu", results_root=str(results_root))
    for params, complete in (({**own, "horizons": [8], "steps": 100}, None),
                             ({**own, "require_complete": False}, None)):
        writer = workbook.ResultsWriter("toy_horizon", "cpu", params, root=results_root)
        writer.path("summary.csv").write_text("a 24-second run\n")
        final = writer.commit(complete=complete)
        assert final.parent == committed.parent and final.name.startswith("cpu+")
        assert (final / "summary.csv").read_text() == "a 24-second run\n"
        assert json.loads((final / "provenance.json").read_text())["overrides"]
        assert snapshot(committed) == before
    # The preset's own settings (and where it runs) do replace it.
    writer = workbook.ResultsWriter("toy_horizon", "cpu", {**own, "cache_dir": "/elsewhere"},
                                    root=results_root)
    writer.path("summary.csv").write_text("the cpu preset again\n")
    assert writer.commit() == committed
    assert not (committed / "SENTINEL").exists()
    assert json.loads((committed / "provenance.json").read_text())["overrides"] == {}


@pytest.mark.slow
def test_papermill_and_the_runner_with_overrides_leave_the_committed_folder(results_root,
                                                                            tmp_path):
    """The real commands (issue 13, case 2): plain papermill -p and hr.workbook key=value."""
    committed = results_root / "toy_horizon" / "ci"
    committed.mkdir(parents=True)
    (committed / "SENTINEL").write_text("the committed ci results\n")
    before = snapshot(committed)
    cache = tmp_path / "cache"
    small = ["horizons=[8]", "steps=100", "eval_interval=50", "seeds=1", "ablation_horizons=[8]",
             "dataset_horizons=[8]", "ablation_widths=[16]", "env_horizon=16"]
    executed = tmp_path / "out.ipynb"
    params = [a for kv in small for a in ("-y", kv.replace("=", ": ", 1))]
    proc = subprocess.run(
        [sys.executable, "-m", "papermill", str(workbook.ROOT / "notebooks" / "toy_horizon.ipynb"),
         str(executed), "-f", str(workbook.preset_path("toy_horizon", "ci")),
         "-p", "results_root", str(results_root),
         "-p", "cache_dir", str(cache), *params, "--cwd", str(workbook.ROOT / "notebooks")],
        capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    folders = sorted(p.name for p in committed.parent.iterdir() if not p.name.startswith("."))
    assert folders == ["ci", f"ci+{folders[1][3:]}", "cpu"] and len(folders[1]) == 11
    assert snapshot(committed) == before
    by_papermill = committed.parent / folders[1]
    prov = json.loads((by_papermill / "provenance.json").read_text())
    assert prov["overrides"]["steps"] == 100 and prov["overrides"]["horizons"] == [8]
    # hr.workbook with the same overrides: the same run, so the same folder (its cache reused)
    out = subprocess.run(
        [sys.executable, "-m", "hr.workbook", "toy_horizon", "--preset", "ci",
         f"results_root={results_root}", f"cache_dir={cache}", *small],
        capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"in {by_papermill}" in out.stdout
    assert (by_papermill / "toy_horizon.ipynb").exists()
    assert snapshot(committed) == before


def test_shown_path_is_relative_to_the_checkout_inside_it_and_unchanged_outside(tmp_path):
    from hr.provenance import shown_path

    root = tmp_path / "clone"
    (root / "cache" / "datasets").mkdir(parents=True)
    assert shown_path(root / "cache" / "datasets" / "x", root=root) == "cache/datasets/x"
    assert shown_path(str(tmp_path / "elsewhere"), root=root) == str(tmp_path / "elsewhere")
