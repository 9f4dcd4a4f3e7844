"""Checks every sweep notebook's tests share: its parameters are the study config's fields, its
``cpu`` preset is its defaults, its presets resolve to distinct runs, and a ``ci`` run into temp
folders writes each figure (PNG and PDF)."""

from __future__ import annotations

import yaml

from hr import sweep, workbook
from hr.config import build
from hr.sweep import StudyConfig

notebook_defaults = workbook.notebook_defaults

# The settings an ablation's cpu preset keeps equal to data_scaling's so that its default runs
# are data_scaling's runs (seeds may be fewer: the shared runs are then a subset).
SHARED_RUN_KEYS = ("tasks", "episodes_per_shard", "episode_length", "data_seed", "batch_size",
                   "steps", "eval_interval", "eval_episodes", "eval_max_steps", "hidden",
                   "common_overrides", "agent_overrides", "train_overrides")


def preset(notebook: str, name: str) -> StudyConfig:
    return build(StudyConfig, workbook.load_preset(notebook, name))


def check_parameters_are_the_config_fields(notebook: str) -> None:
    nb = workbook.ROOT / "notebooks" / f"{notebook}.ipynb"
    assert workbook.notebook_parameters(nb) == set(StudyConfig.__dataclass_fields__)


def check_cpu_preset_is_the_notebook_default(notebook: str, complete: bool = True) -> None:
    """Every key of the cpu preset has the notebook's default value (checked one key at a time
    on top of the defaults, so that cross-field validation holds), and the whole preset is the
    defaults; ``complete``: the preset alone (the study config's defaults for what it does not
    name) is the notebook's defaults too."""
    defaults = notebook_defaults(notebook)
    cpu = yaml.safe_load(workbook.preset_path(notebook, "cpu").read_text())
    assert set(cpu) <= set(defaults)
    base = build(StudyConfig, defaults)
    for key, value in cpu.items():
        assert build(StudyConfig, {**defaults, key: value}) == base, key
    assert build(StudyConfig, {**defaults, **cpu}) == base
    if complete:
        assert preset(notebook, "cpu") == base


def check_preset_resolves_to_distinct_runs(notebook: str, name: str) -> list[sweep.Run]:
    cfg = preset(notebook, name)
    runs = sweep.study_runs(cfg)
    assert len({r.id for r in runs}) == len(runs) > 0
    return runs


def run_ci(notebook: str, tmp_path, figures) -> object:
    """Run the notebook's ci preset with every root in ``tmp_path``; check where it wrote and
    that each figure exists as PNG and PDF. Returns the results folder."""
    params = {"results_root": str(tmp_path / "results"), "runs_root": str(tmp_path / "runs"),
              "dataset_root": str(tmp_path / "datasets")}
    out = workbook.run(notebook, "ci", params, progress=False)
    assert out == tmp_path / "results" / notebook / "ci"
    for fig in figures:
        for ext in ("png", "pdf"):
            assert (out / f"{fig}.{ext}").stat().st_size > 1000, fig
    return out
