"""Reward-based tasks (``notebooks/singletask.ipynb``; the paper's appendix "Additional results",
table ``singletask``): six methods on OGBench's ``*-singletask-*`` tasks, with the paper's
single-task BC strength of SAC+BC and n-SAC+BC (:data:`SINGLETASK_BC_ALPHA`).

Every method is a variant of the data-scaling grid, built per task (:func:`singletask_runs`).
"""

from __future__ import annotations

import dataclasses

from hr import plotting, tables
from hr.studies.data_scaling import StudyConfig, study_runs
from hr.sweep import Run

__all__ = ["StudyConfig", "SINGLETASK_BC_ALPHA", "SINGLETASK_BC_ALPHA_DEFAULT", "singletask_runs",
           "method_groups", "bars", "curves"]

# Table "singletask": the BC strength of SAC+BC and n-SAC+BC on reward-based tasks (paper,
# appendix "Additional results"): 0.01 on humanoidmaze, 0.1 elsewhere.
SINGLETASK_BC_ALPHA = {"humanoidmaze": 0.01}
SINGLETASK_BC_ALPHA_DEFAULT = 0.1


def singletask_runs(cfg: StudyConfig) -> list[Run]:
    """The runs of the reward-based study (notebooks/singletask.ipynb): :func:`study_runs` per
    task, with the paper's single-task BC ``alpha`` of SAC+BC and n-SAC+BC for that task's
    domain as their default (``cfg.agent_overrides`` and the variants' settings win)."""
    runs: dict[str, Run] = {}
    for task in list(cfg.tasks):
        alpha = SINGLETASK_BC_ALPHA.get(task.split("-")[0], SINGLETASK_BC_ALPHA_DEFAULT)
        over = {a: {"alpha": alpha, **dict(cfg.agent_overrides.get(a, {}))} for a in ("sacbc", "nsacbc")}
        over = {**dict(cfg.agent_overrides), **over}
        keep = {k: v for k, v in (("task_sizes", cfg.task_sizes), ("task_data", cfg.task_data),
                                  ("data_folders", cfg.data_folders))}
        one = dataclasses.replace(cfg, tasks=(task,), easy_tasks=(), agent_overrides=over,
                                  **{k: {t: v for t, v in m.items() if t == task} for k, m in keep.items()})
        for r in study_runs(one):
            runs.setdefault(r.id, r)
    return list(runs.values())


def method_groups(cfg: StudyConfig) -> tuple[list[str], list[str]]:
    """``(standard, horizon reduction)``: the variant labels whose methods are all flat, and
    the others (a label with a horizon-reduction method)."""
    flat = [v for v in cfg.variants if not any(m in tables.HORIZON_REDUCTION_METHODS
                                              for m in cfg.variants[v].get("methods", cfg.methods))]
    return flat, [v for v in cfg.variants if v not in flat]




# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _panels(cfg: StudyConfig) -> dict[str, list[str]]:
    flat, reduced = method_groups(cfg)
    return {k: v for k, v in (("standard", flat), ("horizon reduction", reduced)) if v}


def bars(points, cfg: StudyConfig):
    """Success per method at ``early_step``: the standard methods in one panel, horizon
    reduction in the other, every method in its style."""
    return plotting.variant_bars(points, _panels(cfg), tasks=list(cfg.tasks),
                                 ylabel=f"success (%) at step {plotting.short_number(cfg.early_step)}")


def curves(evals, cfg: StudyConfig):
    """Success at every evaluation, the standard methods in one panel, horizon reduction in the other."""
    return plotting.variant_curves(evals, _panels(cfg), tasks=list(cfg.tasks))
