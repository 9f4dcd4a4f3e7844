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


def _percentages(text: str) -> set[str]:
    return set(re.findall(r"(?<![\d.])(\d+\.\d)%", text))


@pytest.mark.parametrize("notebook", sorted(set(FINDINGS.findall(README))))
def test_every_success_rate_a_finding_quotes_is_in_its_studys_results(notebook):
    text = _section(f"### `{notebook}`")
    tables = "\n".join(p.read_text() for p in (ROOT / "results" / notebook / "cpu").glob("*.md"))
    quoted = _percentages(text)
    missing = {q for q in quoted if not re.search(rf"(?<![\d.]){re.escape(q)}(?![\d])", tables)}
    assert not missing, f"{notebook}: {sorted(missing)} quoted but not in results/{notebook}/cpu/*.md"


def test_every_study_has_a_finding():
    assert sorted(FINDINGS.findall(README)) == sorted(costs.STUDIES)


def test_the_readme_test_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    commands = re.findall(r"`(python -m pytest -q[^`]*)`", README)
    assert commands and all(c in ci for c in commands), commands
