"""The flat ablations (``notebooks/flat_ablations.ipynb``; appendix C, rows 3-9 of figure
``flat_abl``): SAC+BC with one thing changed at a time (FQL, 10 critics, weight decay, lr, tau,
batch, longer training) against its default and horizon reduction.

Every change is a variant of the data-scaling grid (:func:`study_runs`); the first variant is
the default the others are compared with, and the variants that run only horizon-reduction
methods are the reference (:func:`roles`).
"""

from __future__ import annotations

import pandas as pd

from hr import methods, plotting, readings
from hr.studies.data_scaling import (
    StudyConfig,
    episodes_text,
    footnote,
    points_label,
    points_what,
    scope,
    study_runs,
    variant_order,
)

__all__ = ["StudyConfig", "scope", "points_what", "episodes_text",
           "study_runs", "points_label", "roles", "reading", "curves", "bars"]


def roles(cfg: StudyConfig, runs) -> tuple[str, list[str], list[str]]:
    """``(default, ablations, reference)`` variant labels: the first variant, the others, and
    those whose runs are all horizon-reduction methods (n-SAC+BC, SHARSA)."""
    order = variant_order(cfg, runs)
    reference = [v for v in order if all(methods.is_reduced(r.agent) for r in runs if r.variant == v)]
    baseline = order[0]
    return baseline, [v for v in order if v != baseline and v not in reference], reference


def reading(cfg: StudyConfig, points: pd.DataFrame, runs) -> str:
    """The notebook's reading (Markdown) from ``points`` (one row per run: task, variant, seed,
    success): per task, each ablation against the default SAC+BC, and which ablations reach
    the best horizon-reduction reference (above it, or equal to within the tie margin); each
    judged by the claim rule of :mod:`hr.stats`. The paper's claim: none of
    them closes the gap to horizon reduction."""
    baseline, ablations, reference = roles(cfg, runs)
    order = variant_order(cfg, runs)
    lines = []
    for task in cfg.tasks:
        g = readings.by(points[points.task == task], "variant", order=order)
        if baseline not in g:
            lines.append(f"- **{task}**: the default has no finished runs.")
            continue
        lines.append(f"- **{task}**: {readings.describe(baseline, g[baseline])}.")
        above = []
        for v in ablations:
            if v in g:
                c = readings.compare(g[v], g[baseline])
                above += [v] if c.verdict == "holds" else []
                lines.append(f"  - {readings.describe(v, g[v])}; {c.says(v, 'the default')}.")
        lines.append(f"  - Ablations shown to be above the default: {', '.join(above) or 'none'}.")
        refs = [v for v in reference if v in g]
        if refs:
            rv = max(refs, key=lambda v: g[v].mean())
            reach = [v for v in ablations if v in g and readings.compare(g[v], g[rv]).verdict in ("holds", "tie")]
            below = [v for v in ablations if v in g and readings.compare(g[v], g[rv]).verdict == "reversed"]
            lines.append(f"  - Horizon reduction: {readings.describe(rv, g[rv])}; ablations shown to reach it "
                         f"(above it, or equal to within {100 * readings.TIE_MARGIN:.0f} points): "
                         f"{', '.join(reach) or 'none'}; shown below it: {', '.join(below) or 'none'} of "
                         f"{sum(v in g for v in ablations)}.")
    lines.append(footnote(cfg, f"{len(runs)} runs, {sorted(set(r.train['steps'] for r in runs))} steps"))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def curves(evals, baseline: str, ablations, reference, tasks=None):
    """Figure ``flat_abl`` (rows 3-9): one panel per ablation, the default SAC+BC (its blue) and the
    changed one, horizon reduction in every panel."""
    return plotting.variant_curves(evals, {v: [baseline, v] for v in ablations}, tasks=tasks,
                                   reference=reference, default_labels=[baseline], default=baseline,
                                   default_method="SAC+BC")


def bars(points, baseline: str, ablations, reference, tasks=None):
    """Success per ablation: the default (SAC+BC's blue), the changed SAC+BC, horizon reduction."""
    return plotting.variant_bars(points, {v: [baseline, v] for v in ablations}, reference=reference,
                                 tasks=tasks, default_labels=[baseline], default=baseline, default_method="SAC+BC")
