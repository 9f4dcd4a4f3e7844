"""Which notebook is which study: the sweep notebooks and how each builds its runs from its
preset, as the notebook itself does (its parameters cell's defaults, the preset, then
``key=value`` overrides, through its study module). ``python -m hr.sweep``
(:mod:`hr.studies.cli`), the runner's time projection (:mod:`hr.workbook`) and the parameters
cells (:mod:`hr.parameters`) read it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hr.config import ConfigError, build
from hr.presets import load_preset, notebook_defaults, preset_error
from hr.studies import data_scaling, flat_ablations, model_size, sharsa_ablations, singletask
from hr.studies.data_scaling import StudyConfig

__all__ = ["SWEEP_NOTEBOOKS", "notebook_runs"]

# The notebooks whose runs `python -m hr.sweep` can advance, and how each builds its runs.
SWEEP_NOTEBOOKS = {"data_scaling": data_scaling.study_runs, "flat_ablations": flat_ablations.study_runs,
                   "model_size": model_size.study_runs, "sharsa_ablations": sharsa_ablations.study_runs,
                   "singletask": singletask.singletask_runs}


def notebook_runs(notebook: str, preset: str = "cpu", overrides: Mapping[str, Any] | None = None):
    """``(cfg, runs)`` of a sweep notebook's preset (plus ``key=value`` overrides) on top of
    its parameters cell's defaults, as the notebook itself builds them."""
    if notebook not in SWEEP_NOTEBOOKS:
        raise ConfigError(f"notebook '{notebook}' has no sweep; choose from {sorted(SWEEP_NOTEBOOKS)}")
    params = {**notebook_defaults(notebook), **load_preset(notebook, preset),
              **(overrides or {})}
    params.pop("results_root", None)
    try:
        cfg = build(StudyConfig, params)
        return cfg, SWEEP_NOTEBOOKS[notebook](cfg)
    except ConfigError as e:  # a value of the preset file: its file and line too
        raise ConfigError(preset_error(str(e), notebook, preset, overrides)) from None
