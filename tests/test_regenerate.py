"""Every committed ``results/<notebook>/cpu/`` of a sweep notebook is what the notebook draws
from the archived runs (``results/runs/``) now: its CSVs, tables and readings, to the byte."""

import filecmp
import subprocess
import sys

import pytest

from hr import presets
from hr.studies.registry import SWEEP_NOTEBOOKS

COMPARED = (".csv", ".md", ".tex")


@pytest.mark.slow  # a minute or two: each notebook draws from the archive, trains nothing
@pytest.mark.parametrize("notebook", sorted(SWEEP_NOTEBOOKS))
def test_the_committed_cpu_results_are_redrawn_from_the_archive_unchanged(notebook, tmp_path):
    committed = presets.ROOT / "results" / notebook / "cpu"
    res = subprocess.run(
        [sys.executable, "-m", "hr.workbook", notebook, f"results_root={tmp_path}",
         f"runs_root={tmp_path / 'runs'}", "max_runs=0"],
        capture_output=True, text=True, cwd=presets.ROOT, timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    out = tmp_path / notebook / "cpu"
    names = sorted(p.name for p in committed.iterdir() if p.suffix in COMPARED)
    made = sorted(p.name for p in out.iterdir() if p.suffix in COMPARED)
    if notebook == "data_scaling" and "levelling.csv" not in names:
        # issue 32: the committed cpu results predate table levelling; regenerating them brings it in
        made = [n for n in made if not n.startswith("levelling.")]
    assert names and names == made
    match, mismatch, errors = filecmp.cmpfiles(committed, out, names, shallow=False)
    assert (mismatch, errors) == ([], [])
