"""The SHARSA ablations (``notebooks/sharsa_ablations.ipynb``; appendix, figure ``sharsa_abl``):
value learning (SARSA vs IQL), high-level policy extraction (rejection sampling vs DDPG+BC vs
FQL) and value loss (BCE vs regression), one choice changed at a time.

Every choice is a variant of the data-scaling grid (:func:`study_runs`). The default SHARSA
appears in each panel under the name of its choice there (``SARSA``, ``rejection sampling``,
``BCE``): labels with the same settings name the same runs, which are trained once
(:func:`label_runs`), and their evaluations are copied once per label (:func:`label_evals`).
"""

from __future__ import annotations

import dataclasses

import pandas as pd

from hr import plotting, readings, stats, tables
from hr.studies.data_scaling import StudyConfig, episodes_text, footnote, points_label, points_what, scope, study_runs

__all__ = ["StudyConfig", "scope", "points_what", "episodes_text",
           "study_runs", "points_label", "GROUPS", "DEFAULT", "label_runs", "panels", "label_evals",
           "CLAIMS", "reading", "bars", "curves"]

# The three ablations, each a panel; the first label of a panel is the default it is compared with.
GROUPS = {"value learning": ["SARSA", "IQL κ=0.7", "IQL κ=0.9"],
          "high-level policy extraction": ["rejection sampling", "DDPG+BC (Gaussian)", "FQL (flow)"],
          "value loss": ["BCE", "regression"]}
# The default SHARSA, named after its choice in each panel: one legend entry.
DEFAULT = "SHARSA default (SARSA, rejection sampling, BCE)"


def label_runs(cfg: StudyConfig) -> dict[str, list[str]]:
    """``{label: [run id, ...]}``: the runs each variant label names (labels with the same
    settings, the default under three names, name the same runs)."""
    return {label: [r.id for r in study_runs(dataclasses.replace(cfg, variants={label: v}))]
            for label, v in cfg.variants.items()}


def panels(cfg: StudyConfig) -> dict[str, list[str]]:
    """The panels of :data:`GROUPS` with the labels ``cfg`` has, those with at least two."""
    groups = {t: [v for v in labs if v in cfg.variants] for t, labs in GROUPS.items()}
    return {t: labs for t, labs in groups.items() if len(labs) > 1}


def label_evals(runs_evals: pd.DataFrame, by_label: dict[str, list[str]]) -> pd.DataFrame:
    """One copy of a run's evaluation rows per label that names it, ``variant`` set to it."""
    return pd.concat([runs_evals[runs_evals.run.isin(ids)].assign(variant=label)
                      for label, ids in by_label.items()], ignore_index=True)


# The paper's claim per panel: its default is at least as good as every alternative.
CLAIMS = {"value learning": "SARSA is at least as good as IQL value learning",
          "high-level policy extraction": "rejection sampling is at least as good as DDPG+BC and FQL",
          "value loss": "BCE is at least as good as regression"}


def _claim_verdict(comparisons: dict) -> str:
    """The panel's claim judged from "default above alternative" comparisons: contradicted when
    an alternative is shown above the default, holds when every alternative is shown below it or
    tied with it (at least one shown below), a tie when all are ties, else cannot tell."""
    v = [c.verdict for c in comparisons.values()]
    if not v:
        return "cannot tell (no alternative ran)"
    if "reversed" in v:
        return "does not hold here (an alternative is shown above the default)"
    if all(x == "holds" for x in v):
        return "holds (the default is shown above every alternative)"
    if all(x in ("holds", "tie") for x in v):
        return ("holds (the default is above or equal to within the margin to every alternative)"
                if "holds" in v else "a tie (every alternative equal to the default within the margin)")
    few = [c for c in comparisons.values() if c.few]
    if few:
        k = min(min(c.n_a, c.n_b) for c in few)
        return f"cannot tell at {stats.count(k, 'seed')} (a claim needs {stats.MIN_SEEDS} per side)"
    return "cannot tell (Welch's test does not separate them)"


def reading(cfg: StudyConfig, points: pd.DataFrame, groups: dict[str, list[str]]) -> str:
    """The notebook's reading (Markdown) computed from ``points`` (one row per run and label:
    task, variant, size, seed, success): per task, whether the default SHARSA is above 0, and per
    panel of ``groups`` each alternative against the default (hr.readings) and the paper's claim
    (:data:`CLAIMS`) judged."""
    lines = []
    for task in cfg.tasks:
        g = readings.by(points[points.task == task], "variant")
        default = next((labs[0] for labs in groups.values() if labs[0] in g), None)
        if default is None:
            lines.append(f"- **{task}**: the default SHARSA has no finished runs.")
            continue
        d = g[default]
        lines.append(f"- **{task}**: {readings.describe('the default SHARSA', d)} "
                     f"(seeds {', '.join(f'{100 * x:.1f}' for x in d)}; "
                     f"{'above 0 in every seed' if (d > 0).all() else 'not above 0 in every seed'}).")
        for title, labels in groups.items():
            base = labels[0]
            comps = {v: readings.compare(g[base], g[v]) for v in labels[1:] if v in g}
            parts = [f"{readings.describe(v, g[v])}: {c.says(base, v)}" for v, c in comps.items()]
            claim = CLAIMS.get(title, f"{base} is at least as good as the alternatives")
            lines.append(f"  - {title}: {readings.describe(base + ' (default)', g[base])}; " + "; ".join(parts)
                         + f". The paper's claim, {claim}: {_claim_verdict(comps)}.")
    sizes = sorted({int(s) for s in points["size"]}) if len(points) else []
    lines.append(footnote(cfg, f"{', '.join(tables.size_label(s) for s in sizes)} transitions"))
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def bars(points, groups, tasks=None):
    """Figure ``sharsa_abl``: one panel per ablation, the default SHARSA (SHARSA's red) first."""
    return plotting.variant_bars(points, groups, tasks=tasks, default_labels=[g[0] for g in groups.values()],
                                 default=DEFAULT, family=plotting.REDUCED, default_method="SHARSA")


def curves(evals, groups, tasks=None):
    """The training curves of figure ``sharsa_abl``: one panel per ablation."""
    return plotting.variant_curves(evals, groups, tasks=tasks, default_labels=[g[0] for g in groups.values()],
                                   default=DEFAULT, family=plotting.REDUCED, default_method="SHARSA")
