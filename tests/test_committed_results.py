"""The committed results as a reader meets them: executed notebooks without warnings,
tracebacks, ANSI codes or stray prints; LaTeX tables that compile; provenance from a clean tree.

These check what is committed under ``results/``, not the code: results executed before the
code that keeps notebooks clean fail them until they are executed again. Run with
``HR_CHECK_RESULTS=1 python -m pytest -q tests/test_committed_results.py``.
"""

import json
import os

import latex_check
import notebook_checks
import pytest

from hr import workbook

RESULTS = workbook.ROOT / "results"
pytestmark = pytest.mark.skipif(
    not os.environ.get("HR_CHECK_RESULTS"),
    reason="checks the committed results/ (set HR_CHECK_RESULTS=1; results executed with older code fail)")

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


@pytest.mark.parametrize("path", PROVENANCE, ids=_id)
def test_results_come_from_a_clean_tree(path):
    prov = json.loads(path.read_text())
    assert prov.get("dirty") is False, f"{_id(path)}: made from a tree with uncommitted changes"
