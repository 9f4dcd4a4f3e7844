"""The flat ablations (``notebooks/flat_ablations.ipynb``; appendix C, rows 3-9 of figure
``flat_abl``): SAC+BC with one thing changed at a time (FQL, 10 critics, weight decay, lr, tau,
batch, longer training) against its default and horizon reduction.

Every change is a variant of the data-scaling grid (:func:`study_runs`); the first variant is
the default the others are compared with, and the variants that run only horizon-reduction
methods are the reference (:func:`roles`).
"""

from __future__ import annotations

from hr import plotting, tables
from hr.studies.data_scaling import StudyConfig, study_runs, variant_order

__all__ = ["StudyConfig", "study_runs", "roles", "curves", "bars"]


def roles(cfg: StudyConfig, runs) -> tuple[str, list[str], list[str]]:
    """``(default, ablations, reference)`` variant labels: the first variant, the others, and
    those whose runs are all horizon-reduction methods (n-SAC+BC, SHARSA)."""
    order = variant_order(cfg, runs)
    reduced = set(tables.HORIZON_REDUCTION_METHODS)
    reference = [v for v in order if {r.agent for r in runs if r.variant == v} <= reduced]
    baseline = order[0]
    return baseline, [v for v in order if v != baseline and v not in reference], reference




# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def curves(evals, baseline: str, ablations, reference, tasks=None):
    """Figure ``flat_abl`` (rows 3-9): one panel per ablation, the default SAC+BC (grey) and the
    changed one, horizon reduction in every panel."""
    return plotting.variant_curves(evals, {v: [baseline, v] for v in ablations}, tasks=tasks,
                                   reference=reference, default_labels=[baseline], default=baseline)


def bars(points, baseline: str, ablations, reference, tasks=None):
    """Success per ablation: the default (grey), the changed SAC+BC, horizon reduction."""
    return plotting.variant_bars(points, {v: [baseline, v] for v in ablations}, reference=reference,
                                 tasks=tasks, default_labels=[baseline], default=baseline)
