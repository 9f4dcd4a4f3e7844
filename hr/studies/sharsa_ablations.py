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

from hr import plotting
from hr.studies.data_scaling import StudyConfig, study_runs

__all__ = ["StudyConfig", "study_runs", "GROUPS", "DEFAULT", "label_runs", "panels", "label_evals",
           "bars", "curves"]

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




# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def bars(points, groups, tasks=None):
    """Figure ``sharsa_abl``: one panel per ablation, the default SHARSA (grey) first."""
    return plotting.variant_bars(points, groups, tasks=tasks, default_labels=[g[0] for g in groups.values()],
                                 default=DEFAULT, family=plotting.REDUCED)


def curves(evals, groups, tasks=None):
    """The training curves of figure ``sharsa_abl``: one panel per ablation."""
    return plotting.variant_curves(evals, groups, tasks=tasks, default_labels=[g[0] for g in groups.values()],
                                   default=DEFAULT, family=plotting.REDUCED)
