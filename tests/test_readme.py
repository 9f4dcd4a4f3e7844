"""The README says what the committed results say: its cost table is ``hr.costs``' output, its
figures exist, every success rate a finding quotes is in that study's tables, and its test
commands are the ones ``.ci/run`` runs."""

import re

import pytest

from hr import costs, workbook

ROOT = workbook.ROOT
README = (ROOT / "README.md").read_text()


def _section(heading: str) -> str:
    start = README.index(heading)
    nxt = re.search(r"^#{2,3} ", README[start + len(heading):], re.M)
    return README[start:start + len(heading) + (nxt.start() if nxt else len(README))]


def test_the_cost_table_is_what_hr_costs_computes():
    assert costs.markdown(costs.study_costs()) in README


def test_every_embedded_figure_exists():
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert images, "the README shows no figure"
    assert [p for p in images if not (ROOT / p).is_file()] == []


FINDINGS = re.compile(r"^### `(\w+)`", re.M)


QUOTED = re.compile(r"(?<![\w.\[])(\d+\.\d+)(?![\w.\]])")  # 32.0(%), 0.284; not [256]x4, 0.1M, v0.2


def _quoted(text: str) -> set[str]:
    return set(QUOTED.findall(text))


def _computed(notebook: str, text: str = "") -> set[str]:
    """Every number of the study's committed tables and CSVs as a finding may quote it: as
    written, rounded to 1, 2 or 3 decimals or 3 significant digits, as a fraction or in percent.
    The folders read: ``results/<notebook>/cpu/`` and any other of its folders that ``text``
    (the finding) names, such as an unfinished study's interim results."""
    folders = {"cpu"} | set(re.findall(rf"results/{notebook}/([\w.+-]+)/", text))
    out = set()
    for path in (p for f in sorted(folders) for p in (ROOT / "results" / notebook / f).glob("*")):
        if path.suffix in (".md", ".csv"):
            for token in re.findall(r"-?\d+\.\d+(?:e-?\d+)?", path.read_text()):
                x = float(token)
                out |= {token, f"{x:.1f}", f"{x:.2f}", f"{x:.3f}", f"{x:.3g}", f"{100 * x:.1f}"}
    return out


@pytest.mark.parametrize("notebook", sorted(set(FINDINGS.findall(README))))
def test_every_number_a_finding_quotes_is_in_its_studys_results(notebook):
    section = _section(f"### `{notebook}`")
    quoted = _quoted(section)
    assert quoted, f"{notebook}: the finding quotes no number"
    missing = quoted - _computed(notebook, section)
    assert not missing, f"{notebook}: {sorted(missing)} quoted but not in its results folders"


def test_every_study_has_a_finding():
    assert sorted(FINDINGS.findall(README)) == sorted(costs.STUDIES)


def test_the_readme_test_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    commands = re.findall(r"`(python -m pytest -q[^`]*)`", README)
    assert commands and all(c in ci for c in commands), commands
