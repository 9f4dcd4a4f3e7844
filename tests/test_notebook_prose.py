"""No hand-written numbers in the notebooks' prose: every number a notebook states is formatted
in code from its parameters or results, and the committed results say what that code says now.

- A markdown cell states no number outside code (backticks, fences), names (``puzzle-3x3``,
  ``1-step DQN``) and references (section 4.1, appendix C): a setting or a count in prose would
  go stale when the preset changes, so it is rendered by a ``prose`` code cell instead.
- Each ``prose`` cell and each reading, run again on the ``cpu`` preset and the committed CSVs,
  prints exactly what the committed executed notebook shows: a stale committed number fails.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest

from hr import workbook
from hr.config import build

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
SWEEPS = ["data_scaling", "flat_ablations", "model_size", "sharsa_ablations", "singletask"]


def prose_numbers(text: str) -> list[str]:
    """The numbers ``text`` (a markdown cell) states in prose, with some context each."""
    text = re.sub(r"```.*?```", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\b(?:sections?|appendix|figure|table)\s+[\dA-Z][\d.\-]*", " ", text, flags=re.I)
    # names: a hyphenated word with letters (puzzle-3x3, 1-step DQN, cube-octuple), not 10-50
    text = re.sub(r"\b\w*[A-Za-z]\w*(?:-\w+)+\b|\b\w+(?:-\w+)*-\w*[A-Za-z]\w*\b", " ", text)
    return [m.group(0).strip() for m in re.finditer(r"[^\n]{0,30}\d[^\n]{0,30}", text)]


def cells(notebook: str) -> list[dict]:
    return json.loads((ROOT / "notebooks" / f"{notebook}.ipynb").read_text())["cells"]


def test_the_scanner_finds_a_number_in_prose():
    assert prose_numbers("3 seeds, 30K steps") and prose_numbers("averaged over the last three (k = 3)")
    assert prose_numbers("moved by 10-50% over the last fifth")
    assert not prose_numbers("`python -m hr.workbook x --preset cpu`, on puzzle-3x3 (section 4.1), 1-step DQN")


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_markdown_states_no_number(notebook):
    found = [(i, n) for i, c in enumerate(cells(notebook)) if c["cell_type"] == "markdown"
             for n in prose_numbers("".join(c["source"]))]
    assert not found, f"numbers in {notebook}'s markdown (render them from the parameters): {found}"


def _markdown_outputs(cell: dict) -> str:
    return "".join("".join(o.get("data", {}).get("text/markdown", "")) for o in cell.get("outputs", []))


def _executed(notebook: str) -> dict[str, str]:
    """``{cell source: its markdown output}`` of the committed executed notebook."""
    path = ROOT / "results" / notebook / "cpu" / f"{notebook}.ipynb"
    if not path.exists():
        pytest.skip(f"no committed results for {notebook}")
    return {"".join(c["source"]).strip(): _markdown_outputs(c) for c in json.loads(path.read_text())["cells"]
            if c["cell_type"] == "code"}


def _context(notebook: str) -> dict:
    """What the notebook's prose cells and reading read: its cpu config, runs and results."""
    import importlib

    study = importlib.import_module(f"hr.studies.{notebook}")
    cfg = build(study.StudyConfig, workbook.notebook_defaults(notebook))
    runs = study.singletask_runs(cfg) if notebook == "singletask" else study.study_runs(cfg)
    return {"study": study, "cfg": cfg, "runs": runs, "NOTEBOOK": notebook}


def _render(source: str, ns: dict) -> str:
    shown = []
    exec(source, {**ns, "display": lambda m: shown.append(m.data), "Markdown": lambda t: type("M", (), {"data": t})})
    return "".join(shown)


@pytest.mark.parametrize("notebook", SWEEPS)
def test_prose_cells_and_readings_are_what_the_committed_notebook_shows(notebook):
    executed = _executed(notebook)
    ns = _context(notebook)
    prose = [c for c in cells(notebook) if "prose" in c.get("metadata", {}).get("tags", [])]
    assert prose, f"{notebook} has no prose cell"
    for c in prose:
        src = "".join(c["source"]).strip()
        assert src in executed, f"the committed {notebook} notebook predates its prose cell: regenerate it"
        assert _render(src, ns) == executed[src], f"{notebook}: committed prose is stale"
    # the reading, from the committed points
    out = ROOT / "results" / notebook / "cpu"
    study, cfg, runs = ns["study"], ns["cfg"], ns["runs"]
    points = pd.read_csv(out / "points.csv")
    if notebook == "data_scaling":
        if not (out / "levelling.csv").exists():
            # issue 32: the committed cpu results predate the levelling table and the slope reading
            # (the prose cells above are still checked); regenerating them brings this check back
            pytest.skip("the committed data_scaling cpu results predate table levelling: regenerate them")
        text = study.reading(cfg, points, pd.read_csv(out / "levelling.csv"))
    elif notebook == "singletask":
        text = study.reading(cfg, points)
    elif notebook == "flat_ablations":
        text = study.reading(cfg, points, runs)
    elif notebook == "sharsa_ablations":
        text = study.reading(cfg, points, study.panels(cfg))
    else:
        counts = pd.read_csv(out / "param_counts.csv")
        text = study.reading(cfg, points, counts, study.families(counts), runs)
    assert text in executed.values(), f"{notebook}: the committed reading is not what its points give now"


def test_toy_prose_is_what_the_committed_reading_says():
    from hr.studies import toy_horizon

    cfg = build(toy_horizon.ToyStudyConfig, workbook.notebook_defaults("toy_horizon"))
    out = ROOT / "results" / "toy_horizon" / "cpu"
    reading = (out / "reading.md").read_text() if (out / "reading.md").exists() else pytest.skip("no reading.md")
    summary, curves = pd.read_csv(out / "summary.csv"), pd.read_csv(out / "curves.csv")
    assert reading == toy_horizon.scope(cfg) + "\n\n" + toy_horizon.reading(cfg, summary, curves) + "\n"
