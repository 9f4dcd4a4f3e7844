"""The shared look of the figures and the plot kinds several studies draw, from results tables
(pandas frames). Nothing here computes a result, and nothing here knows a study: a study's own
figures live in its module (``hr/studies/<notebook>.py``)."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import pandas as pd
import seaborn as sns

CI = ("ci", 95)


def style():
    sns.set_theme(style="whitegrid", context="notebook", font_scale=0.95)


# --------------------------------------------------------------------------------------------
# Methods: one colour per method, standard (flat) methods and horizon reduction apart
# --------------------------------------------------------------------------------------------

# Standard methods in cool colours, horizon reduction in warm ones (as the paper's figures).
_FLAT_COLOURS = ["#4C72B0", "#64B5CD", "#8172B3", "#55A868", "#937860"]
_REDUCED_COLOURS = ["#C44E52", "#DD8452", "#DA8BC3", "#E8A33D", "#B5493B"]


def method_palette(methods) -> dict:
    """``{method: colour}``: standard (flat) methods blue-green, horizon reduction red-orange."""
    from hr.tables import FLAT_METHODS

    flat = [m for m in methods if m in FLAT_METHODS]
    other = [m for m in methods if m not in FLAT_METHODS]
    pal = {m: _FLAT_COLOURS[i % len(_FLAT_COLOURS)] for i, m in enumerate(flat)}
    pal.update({m: _REDUCED_COLOURS[i % len(_REDUCED_COLOURS)] for i, m in enumerate(other)})
    return pal


def labelled_methods(df: pd.DataFrame, methods=None):
    """``(frame, order, palette)``: the rows of ``methods`` (default: every method of ``df``, in
    the paper's order) with a ``label`` column (the method's name as the paper writes it), the
    labels in that order, and ``{label: colour}``."""
    from hr.tables import METHOD_LABELS, method_label

    paper_order = {m: i for i, m in enumerate(METHOD_LABELS)}
    default = sorted(set(df["method"]), key=lambda m: (paper_order.get(m, len(paper_order)), m))
    methods = [m for m in (methods or default) if m in set(df["method"])]
    df = df[df["method"].isin(methods)].copy()
    df["label"] = df["method"].map(method_label)
    order = [method_label(m) for m in methods]
    pal = {method_label(m): c for m, c in method_palette(methods).items()}
    return df, order, pal


# --------------------------------------------------------------------------------------------
# Variants of one sweep (the ablations): one line or bar per *variant* (the ``variant`` column
# of hr.sweep.load_evals), horizon reduction as the reference.
# --------------------------------------------------------------------------------------------

REFERENCE_COLOUR = "#1f5fbf"  # the paper's blue line: horizon reduction


def _variant_palette(labels) -> dict:
    cols = sns.color_palette("flare", max(len(labels), 2))
    return {lab: cols[i] for i, lab in enumerate(labels)}


def variant_curves(evals: pd.DataFrame, rows: dict, tasks=None, reference=(), value: str = "success"):
    """Training curves of variants: one row of panels per entry of ``rows`` (``{title: [variant
    labels]}``), one column per task; mean and 95% CI over seeds (and dataset sizes, if
    several). ``reference`` variants (horizon reduction) are drawn dashed blue in every panel."""
    df = evals.copy()
    df[value] = 100 * df[value]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    rows = {t: [v for v in labs if v in set(df["variant"])] for t, labs in rows.items()}
    rows = {t: labs for t, labs in rows.items() if labs}
    if not rows or not tasks:
        raise ValueError("variant_curves: no evaluations for the requested variants")
    reference = [v for v in reference if v in set(df["variant"])]
    fig, axes = plt.subplots(len(rows), len(tasks), figsize=(4.2 * len(tasks) + 2.4, 2.9 * len(rows)),
                             squeeze=False, sharey=True)
    ref_styles = ["--", ":", "-."]
    for i, (title, labels) in enumerate(rows.items()):
        pal = _variant_palette(labels)
        for j, task in enumerate(tasks):
            ax = axes[i][j]
            sub = df[(df["task"] == task) & df["variant"].isin(labels)]
            if len(sub):
                sns.lineplot(sub, x="step", y=value, hue="variant", hue_order=labels, palette=pal,
                             errorbar=CI, seed=0, ax=ax, legend=False)
            for k, ref in enumerate(reference):
                r = df[(df["task"] == task) & (df["variant"] == ref)]
                if len(r):
                    sns.lineplot(r, x="step", y=value, color=REFERENCE_COLOUR, errorbar=CI, seed=0,
                                 ax=ax, linestyle=ref_styles[k % len(ref_styles)], legend=False)
            ax.set_ylim(-3, 103)
            ax.set_title(f"{title}: {task}" if len(tasks) > 1 else title, fontsize=9)
            ax.set_xlabel("gradient steps" if i == len(rows) - 1 else "")
            ax.set_ylabel("success (%)" if j == 0 else "")
        handles = [matplotlib.lines.Line2D([], [], color=pal[lab], label=lab) for lab in labels]
        handles += [matplotlib.lines.Line2D([], [], color=REFERENCE_COLOUR, label=ref,
                                            linestyle=ref_styles[k % len(ref_styles)])
                    for k, ref in enumerate(reference)]
        axes[i][-1].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1), frameon=False,
                           fontsize=8)
    fig.tight_layout()
    return fig


def variant_bars(points: pd.DataFrame, groups: dict, value: str = "success", reference=(), tasks=None,
                 ylabel: str = "success (%), last three evaluations"):
    """Success per variant as bars: one panel per entry of ``groups`` (``{title: [variant
    labels]}``) and one row of panels per task; bar = mean over seeds with its 95% bootstrap
    CI, dots = the seeds. ``reference`` variants (horizon reduction) are added to every panel
    as blue bars. ``points``: one row per run with a ``variant`` column (e.g.
    :func:`hr.tables.last_k_average` with ``variant`` among its keys)."""
    df = points.copy()
    df[value] = 100 * df[value]
    have = set(df["variant"])
    groups = {t: [v for v in labs if v in have] for t, labs in groups.items()}
    groups = {t: labs for t, labs in groups.items() if labs}
    reference = [v for v in reference if v in have]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    if not groups or not tasks:
        raise ValueError("variant_bars: no points for the requested variants")
    width = max(len(labs) + len(reference) for labs in groups.values())
    fig, axes = plt.subplots(len(tasks), len(groups), squeeze=False, sharey=True,
                             figsize=(max(2.4, 0.75 * width + 0.9) * len(groups) + 0.4, 3.5 * len(tasks)))
    for i, task in enumerate(tasks):
        for j, (title, labels) in enumerate(groups.items()):
            ax = axes[i][j]
            order = [*labels, *[r for r in reference if r not in labels]]
            pal = {**_variant_palette(labels), **{r: REFERENCE_COLOUR for r in reference}}
            if labels:
                pal[labels[0]] = "#9a9a9a"  # the first of a group: the default it is compared with
            sub = df[(df["task"] == task) & df["variant"].isin(order)]
            sns.barplot(sub, x="variant", y=value, order=order, hue="variant", hue_order=order,
                        palette=pal, errorbar=CI, seed=0, capsize=0.15, ax=ax, legend=False)
            sns.stripplot(sub, x="variant", y=value, order=order, color="k", size=3, alpha=0.6,
                          ax=ax, legend=False)
            ax.set_ylim(0, 103)
            ax.set_title(title if len(tasks) == 1 else f"{title}: {task}", fontsize=9)
            ax.set_xlabel("")
            ax.set_ylabel(ylabel if j == 0 else "")
            ax.tick_params(axis="x", labelrotation=35, labelsize=8)
            for tick in ax.get_xticklabels():
                tick.set_ha("right")
    fig.tight_layout()
    return fig
