"""The committed results as a reader meets them: executed notebooks without warnings,
tracebacks, ANSI codes or stray prints; LaTeX tables that compile; provenance from a clean tree.

These check what is committed under ``results/``, not the code: a result executed with older
code fails them until it is executed again (``python -m hr.workbook <notebook>`` re-draws a sweep
notebook from the run archive without training). ``HR_SKIP_RESULTS=1`` skips them.
"""

import json
import os
import re

import latex_check
import notebook_checks
import pytest

from hr import provenance, workbook

RESULTS = workbook.ROOT / "results"
pytestmark = pytest.mark.skipif(bool(os.environ.get("HR_SKIP_RESULTS")), reason="HR_SKIP_RESULTS is set")

# Archived runs known to come from a tree with uncommitted changes: the SHARSA regression runs of
# sharsa_ablations' cpu preset, trained at d8e7e01 with uncommitted edits to the sweep, notebooks
# and presets (not to the training code). Strict: the check fails once they are retrained clean,
# so this list has to shrink with them.
# And the n-SAC+BC and SHARSA runs of data_scaling's calibration (seed 0 at 0.1M): started at
# 4ee0de4 with the new presets uncommitted, their provenance was then taken at the end of the run,
# when notebooks, presets and study modules (not hr/train.py, hr/agents or their inputs) had
# uncommitted edits.
# And SHARSA at 1M extended to 240K (data_scaling's calibration_budget, issue 32): its session
# started at 43ca310; the worktree was checked out at c499716 under it (commits 222122d-c499716:
# the extension's provenance and checks, the schedule moved to hr.config, the levelling rule),
# after its training process had imported the code it trained with.
KNOWN_DIRTY = {"runs/07c17e736fb0cc86/provenance.json", "runs/522c4723cbbc6152/provenance.json",
               "runs/cf0415a782e466f9/provenance.json", "runs/a882a2c2f2bf9381/provenance.json",
               "runs/22e39c5e5673cd07/provenance.json"}

NOTEBOOKS = sorted(RESULTS.glob("*/*/*.ipynb"))
TABLES = sorted(p for p in RESULTS.glob("*/*/*.tex"))
PROVENANCE = sorted(RESULTS.glob("*/*/provenance.json"))


def _id(p):
    return str(p.relative_to(RESULTS))


def test_there_are_committed_results():
    assert NOTEBOOKS and TABLES and PROVENANCE


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_id)
def test_executed_notebook_is_clean(path):
    notebook_checks.check_clean(path)


@pytest.mark.parametrize("path", TABLES, ids=_id)
def test_table_compiles(path, tmp_path):
    rc, log = latex_check.compile_tables([path], tmp_path)
    assert rc == 0, log


@pytest.mark.parametrize("path", [
    pytest.param(p, marks=pytest.mark.xfail(strict=True, reason="known: trained from a dirty tree; retrain"))
    if _id(p) in KNOWN_DIRTY else p for p in PROVENANCE], ids=_id)
def test_results_come_from_a_clean_tree(path):
    prov = json.loads(path.read_text())
    assert prov.get("dirty") is False, f"{_id(path)}: made from a tree with uncommitted changes"
    # A new commit while it ran that touched no code (results, records) is no change.
    # A training run reads only the library while it runs (its settings are resolved first).
    # A run resumed in a later session holds steps of each session's tree (earlier_sessions).
    code = provenance.RUN_CODE if "run" in prov else provenance.CODE
    tree = ("commit", "dirty", "dirty_files")
    start = {k: prov[k] for k in tree}
    finish = prov.get("at_finish") or start
    changed = prov.get("changed_during_run") and [
        s["commit"] for s in [*prov.get("earlier_sessions", []), start]
        if provenance.code_changed({k: s.get(k) for k in tree}, finish, code=code)]
    assert not changed, f"{_id(path)}: the code changed while it ran: {changed} -> {finish['commit']}"


# An absolute path of a machine's file system: '/work/x', '/home/u/x', '/tmp/x', '/root/x', ...
ABSOLUTE = re.compile(r"(?<![\w.~:/])/(?:work|home|root|tmp|Users|mnt|opt|srv|var|data|scratch)/[\w.-]")
TEXT_SUFFIXES = {".json", ".md", ".csv", ".tex", ".ipynb", ".txt", ".yaml"}


def test_committed_results_name_no_absolute_path():
    """Results are free of the machine that made them: folders relative to the checkout."""
    found = []
    for path in sorted(RESULTS.rglob("*")):
        if path.suffix in TEXT_SUFFIXES and path.is_file():
            for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if ABSOLUTE.search(line):
                    found.append(f"{path.relative_to(RESULTS)}:{n}: {line.strip()[:120]}")
    assert not found, "\n".join(found[:20])


def test_the_absolute_path_check_sees_one():
    assert ABSOLUTE.search('"data": "/work/run/cache/datasets/x"')
    assert ABSOLUTE.search("results in /tmp/tmpab12/out")
    assert not ABSOLUTE.search('"data": "cache/datasets/x"')
    assert not ABSOLUTE.search("1/2 of runs; see https://example.org/work/x")


def test_archived_runs_of_one_dataset_trained_on_the_same_data():
    """A dataset is regenerated from its seed by each session (machine) that trains on it: the
    runs that record what they read (``data_sha256`` in provenance.json, hr.data.content_digest)
    agree for each dataset folder and number of shards, so a study's seeds and sessions saw the
    same transitions."""
    seen: dict[tuple, dict[str, list[str]]] = {}
    for prov_path in sorted(RESULTS.glob("runs/*/provenance.json")):
        digest = json.loads(prov_path.read_text()).get("data_sha256")
        if digest is None:
            continue
        spec = json.loads((prov_path.parent / "run.json").read_text())
        key = (spec["data"]["folder"], spec["num_shards"])
        seen.setdefault(key, {}).setdefault(digest, []).append(prov_path.parent.name)
    differ = {k: v for k, v in seen.items() if len(v) > 1}
    assert not differ, f"runs of one dataset read different data: {differ}"
