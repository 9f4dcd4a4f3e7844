"""Each sweep notebook's parameters cell follows from its config's defaults (one docstring a
field) and its cpu preset (hr.parameters): a default is stated once."""

import dataclasses

import pytest

from hr import parameters, presets, workbook
from hr.config import build
from hr.studies.data_scaling import StudyConfig


@pytest.mark.parametrize("notebook", sorted(set(parameters.CONFIGS) - {"toy_horizon"}))
def test_the_committed_cell_follows_the_config_and_the_cpu_preset(notebook):
    assert parameters.current_cell(notebook) == parameters.expected_cell(notebook), (
        "run python -m hr.parameters")
    cfg = build(StudyConfig, workbook.notebook_defaults(notebook))
    assert cfg == build(StudyConfig, parameters.preset_values(notebook))


def test_the_toy_cell_follows_its_config_and_cpu_preset():
    from hr.studies.toy_horizon import ToyStudyConfig

    assert parameters.current_cell("toy_horizon") == parameters.expected_cell("toy_horizon")
    assert (build(ToyStudyConfig, workbook.notebook_defaults("toy_horizon"))
            == build(ToyStudyConfig, parameters.preset_values("toy_horizon")) == ToyStudyConfig())


def test_every_field_has_a_docstring_and_the_cell_names_the_papers_value():
    docs = parameters.field_docs(StudyConfig)
    assert set(docs) == {f.name for f in dataclasses.fields(StudyConfig)}
    cell = parameters.expected_cell("data_scaling")
    line = next(x for x in cell.splitlines() if x.startswith("seeds = "))
    assert line.startswith("seeds = 3 ") and line.endswith(f"# {docs['seeds']}; paper: 4")
    # the cpu preset's own comment-free value lines are only what differs from the config
    cpu = workbook.load_preset("flat_ablations", "cpu")
    defaults = StudyConfig()
    assert "steps" not in cpu and cpu["seeds"] != defaults.seeds


def test_a_stale_cell_is_found_and_rewritten(tmp_path, monkeypatch):
    nb = workbook.ROOT / "notebooks" / "singletask.ipynb"
    copy = tmp_path / "notebooks" / "singletask.ipynb"
    copy.parent.mkdir()
    copy.write_text(nb.read_text().replace('seeds = 3 ', 'seeds = 9 ', 1))
    (tmp_path / "papermill_params").symlink_to(workbook.ROOT / "papermill_params")
    monkeypatch.setattr(parameters, "ROOT", tmp_path)
    monkeypatch.setattr(presets, "ROOT", tmp_path)
    assert parameters.main(["singletask", "--check"]) == 1
    assert parameters.main(["singletask"]) == 0
    assert parameters.main(["singletask", "--check"]) == 0
    assert copy.read_text() == nb.read_text()


def test_literals_are_the_cells_own():
    assert parameters.literal(30000) == "30_000" and parameters.literal(256) == "256"
    assert parameters.literal((1, 10)) == "[1, 10]" and parameters.literal(None) == "None"
    assert parameters.literal({"a": [0.5, True]}) == '{"a": [0.5, True]}'
    assert parameters.literal("κ") == '"κ"'
