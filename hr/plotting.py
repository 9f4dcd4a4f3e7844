"""Figures drawn from results tables (pandas frames). Nothing here computes a result."""

from __future__ import annotations

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

CI = ("ci", 95)


def style():
    sns.set_theme(style="whitegrid", context="notebook", font_scale=0.95)


def toy_env(lock, ax=None, cols: int = 32):
    """The combination lock drawn as its chain: positions in reading order (snake layout),
    each cell coloured by its answer action, the start and goal marked."""
    H = lock.horizon
    answers = np.asarray(lock.answers).astype(float)
    rows = int(np.ceil(H / cols))
    grid = np.full((rows, cols), np.nan)
    coords = []
    for k in range(H):
        r, c = divmod(k, cols)
        c = c if r % 2 == 0 else cols - 1 - c
        grid[r, c] = answers[k]
        coords.append((r, c))
    if ax is None:
        _, ax = plt.subplots(figsize=(min(12, cols * 0.35), rows * 0.35 + 1.2))
    cmap = matplotlib.colors.ListedColormap(["#4C72B0", "#DD8452"])
    ax.imshow(grid, cmap=cmap, vmin=0, vmax=1, aspect="equal")
    ys, xs = zip(*coords)
    ax.plot(xs, ys, color="k", lw=0.6, alpha=0.5)
    ax.scatter([xs[0]], [ys[0]], marker="o", s=80, c="white", edgecolors="k", zorder=3, label="start")
    ax.scatter([xs[-1]], [ys[-1]], marker="*", s=200, c="gold", edgecolors="k", zorder=3, label="goal")
    ax.set_xticks([])
    ax.set_yticks([])
    handles = [matplotlib.patches.Patch(color="#4C72B0", label="answer: action 0"),
               matplotlib.patches.Patch(color="#DD8452", label="answer: action 1")]
    ax.legend(handles=handles + ax.get_legend_handles_labels()[0], loc="upper left",
              bbox_to_anchor=(1.01, 1), frameon=False)
    ax.set_title(f"combination-lock, H = {H}: the correct action moves one cell along the "
                 f"chain, the wrong one returns to the start", fontsize=9)
    return ax.figure


def _log2_x(ax, values):
    ax.set_xscale("log", base=2)
    ax.set_xticks(sorted(set(values)))
    ax.get_xaxis().set_major_formatter(matplotlib.ticker.ScalarFormatter())


def toy_horizon(summary: pd.DataFrame):
    """Success, TD error and Q error against the horizon, per method (mean, 95% CI over seeds)."""
    df = summary[summary.study == "horizon"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for ax, (col, label) in zip(axes, [("success", "success rate"), ("td_error", "TD error"),
                                       ("q_error", "Q error |Q - Q*|")]):
        sns.lineplot(df, x="horizon", y=col, hue="variant", style="variant", markers=True,
                     dashes=False, errorbar=CI, ax=ax)
        _log2_x(ax, df.horizon)
        ax.set_xlabel("horizon H")
        ax.set_ylabel(label)
        if col != "success":
            ax.set_yscale("log")
        else:
            ax.set_ylim(-0.05, 1.05)
        if ax is not axes[0]:
            ax.get_legend().remove()
    fig.tight_layout()
    return fig


def toy_accumulation(positions: pd.DataFrame, summary: pd.DataFrame, horizons):
    """Q error at the correct action against the distance to the goal, per horizon, for the
    runs of the horizon study (default settings)."""
    keys = ["method", "horizon", "dataset", "width", "lr", "tau", "seed"]
    runs = summary[summary.study == "horizon"][keys + ["variant"]].drop_duplicates()
    df = positions.merge(runs, on=keys)
    df = df[df.horizon.isin(horizons)]
    hs = sorted(set(df.horizon))
    fig, axes = plt.subplots(1, len(hs), figsize=(4.3 * len(hs), 3.4), squeeze=False)
    for ax, h in zip(axes[0], hs):
        sub = df[df.horizon == h]
        sns.lineplot(sub, x="steps_to_goal", y="q_error", hue="variant", errorbar=CI, ax=ax)
        ax.set_title(f"H = {h}")
        ax.set_xlabel("steps to the goal from the state")
        ax.set_ylabel("Q error at the correct action")
        if ax is not axes[0][0]:
            ax.get_legend().remove()
    fig.tight_layout()
    return fig


def _bars(df, x, hue, metrics, title=None, order=None, xlabel=""):
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.6 * len(metrics), 4.0))
    for ax, (col, label) in zip(np.atleast_1d(axes), metrics):
        sns.barplot(df, x=x, y=col, hue=hue, errorbar=CI, ax=ax, capsize=0.1, order=order)
        sns.stripplot(df, x=x, y=col, hue=hue, dodge=True, ax=ax, palette="dark:k", size=3,
                      legend=False, alpha=0.6, order=order)
        ax.set_ylabel(label)
        ax.set_xlabel(xlabel)
        for tick in ax.get_xticklabels():
            tick.set_rotation(25)
            tick.set_ha("right")
        if col == "success":
            ax.set_ylim(0, 1.05)
        if title:
            ax.set_title(title)
    fig.tight_layout()
    return fig


def toy_abl(summary: pd.DataFrame):
    """1-step DQN under larger models, smaller lr and smaller tau, against n-step DQN."""
    df = summary[summary.study == "ablation"].copy()
    df["horizon"] = "H = " + df.horizon.astype(str)
    # Default 1-step first, then its variants, then n-step DQN.
    order = sorted(set(df.variant), key=lambda v: (not v.startswith("1-step"), v != "1-step DQN", v))
    return _bars(df, "variant", "horizon", [("success", "success rate"), ("q_error", "Q error")],
                 order=order)


def toy_data_abl(summary: pd.DataFrame, n_step: int):
    """1-step DQN trained on the 1-step vs the n-step uniform dataset."""
    df = summary[summary.study == "dataset"].copy()
    df["dataset"] = df.dataset.map({"1step": "1-step uniform", "nstep": f"{n_step}-step uniform"})
    return _bars(df, "horizon", "dataset", [("success", "success rate"), ("q_error", "Q error")],
                 title="1-step DQN", xlabel="horizon H")


# --------------------------------------------------------------------------------------------
# Data scaling (section 5-6): figures teaser, flat_data / hrl_data, flat_main / hrl_main,
# flat_easy. Inputs are the frames of hr.sweep.load_evals and hr.tables.last_k_average.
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


def _labelled(df: pd.DataFrame, methods):
    from hr.tables import METHOD_LABELS, method_label

    paper_order = {m: i for i, m in enumerate(METHOD_LABELS)}
    default = sorted(set(df["method"]), key=lambda m: (paper_order.get(m, len(paper_order)), m))
    methods = [m for m in (methods or default) if m in set(df["method"])]
    df = df[df["method"].isin(methods)].copy()
    df["label"] = df["method"].map(method_label)
    order = [method_label(m) for m in methods]
    pal = {method_label(m): c for m, c in method_palette(methods).items()}
    return df, order, pal


def _size_axis(ax, sizes):
    from hr.tables import size_label

    sizes = sorted(set(int(s) for s in sizes))
    ax.set_xscale("log")
    ax.set_xticks(sizes)
    ax.set_xticklabels([size_label(s) for s in sizes])
    ax.minorticks_off()
    ax.set_xlabel("dataset size (transitions)")


def data_scaling(points: pd.DataFrame, methods=None, tasks=None, value: str = "success",
                 ylabel: str = "success (%), last three evaluations"):
    """Success against dataset size (log scale), one panel per task, one line per method:
    mean and 95% bootstrap CI over seeds. ``points``: one row per run (task, method, size,
    seed, value), e.g. from :func:`hr.tables.last_k_average`."""
    df, order, pal = _labelled(points, methods)
    if df.empty:
        raise ValueError("data_scaling: no points for the requested methods")
    df[value] = 100 * df[value]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.3 * len(tasks) + 1.6, 3.4), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        sub = df[df["task"] == task]
        sns.lineplot(sub, x="size", y=value, hue="label", hue_order=order, palette=pal, marker="o",
                     errorbar=CI, seed=0, ax=ax, legend=ax is axes[0][-1])
        _size_axis(ax, sub["size"])
        ax.set_ylim(-3, 103)
        ax.set_title(task)
        ax.set_ylabel(ylabel if ax is axes[0][0] else "")
    leg = axes[0][-1].get_legend()
    if leg is not None:
        leg.set_title("")
        sns.move_legend(axes[0][-1], "upper left", bbox_to_anchor=(1.02, 1), frameon=False)
    fig.tight_layout()
    return fig


def training_curves(evals: pd.DataFrame, methods=None, tasks=None, value: str = "success"):
    """Success against gradient steps: one row of panels per task, one panel per dataset size,
    one line per method (mean and 95% CI over seeds). ``evals``: :func:`hr.sweep.load_evals`."""
    from hr.tables import size_label

    df, order, pal = _labelled(evals, methods)
    if df.empty:
        raise ValueError("training_curves: no evaluations for the requested methods")
    df[value] = 100 * df[value]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    sizes = sorted(set(int(s) for s in df["size"]))
    fig, axes = plt.subplots(len(tasks), len(sizes), figsize=(3.6 * len(sizes) + 1.6, 3.0 * len(tasks)),
                             squeeze=False, sharey=True)
    for i, task in enumerate(tasks):
        for j, size in enumerate(sizes):
            ax = axes[i][j]
            sub = df[(df["task"] == task) & (df["size"] == size)]
            if len(sub):
                sns.lineplot(sub, x="step", y=value, hue="label", hue_order=order, palette=pal,
                             errorbar=CI, seed=0, ax=ax, legend=(i == 0 and j == len(sizes) - 1))
            ax.set_title(f"{task}, {size_label(size)}", fontsize=9)
            ax.set_ylim(-3, 103)
            ax.set_xlabel("gradient steps" if i == len(tasks) - 1 else "")
            ax.set_ylabel("success (%)" if j == 0 else "")
    leg = axes[0][-1].get_legend()
    if leg is not None:
        leg.set_title("")
        sns.move_legend(axes[0][-1], "upper left", bbox_to_anchor=(1.02, 1), frameon=False)
    fig.tight_layout()
    return fig


def teaser(points: pd.DataFrame, methods=None, value: str = "success"):
    """The aggregate: success averaged over the tasks against dataset size, standard methods
    dashed and horizon reduction solid (mean and 95% CI over seeds of the task average)."""
    from hr.tables import FLAT_METHODS

    df, order, pal = _labelled(points, methods)
    if df.empty:
        raise ValueError("teaser: no points for the requested methods")
    n_tasks = df["task"].nunique()
    agg = df.groupby(["method", "label", "size", "seed"], as_index=False)[value].mean()
    agg[value] = 100 * agg[value]
    dashes = {lab: (4, 2) if m in FLAT_METHODS else "" for m, lab in zip(agg["method"], agg["label"])}
    fig, ax = plt.subplots(figsize=(5.8, 3.8))
    sns.lineplot(agg, x="size", y=value, hue="label", hue_order=order, palette=pal, style="label",
                 style_order=order, dashes=dashes, marker="o", errorbar=CI, seed=0, ax=ax)
    _size_axis(ax, agg["size"])
    ax.set_ylim(-3, 103)
    ax.set_ylabel(f"success (%), mean over {n_tasks} task{'s' if n_tasks > 1 else ''}")
    ax.set_title("standard offline RL (dashed) vs horizon reduction (solid)", fontsize=10)
    ax.get_legend().set_title("")
    sns.move_legend(ax, "upper left", bbox_to_anchor=(1.02, 1), frameon=False)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------
# Ablations (appendix C: figures sacbc_size and flat_abl): one line or point per *variant*
# (the ``variant`` column of hr.sweep.load_evals), horizon reduction as the reference.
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


def size_scaling(points: pd.DataFrame, counts: pd.DataFrame, families=None, tasks=None, reference=(),
                 value: str = "success"):
    """Success against parameter count (log x), one line per network family, one panel per task
    (figure ``sacbc_size`` as a scaling curve). ``points``: one row per run with ``variant``;
    ``counts``: ``variant, family, params`` (the parameter counts, read from the models);
    ``reference`` variants are horizontal blue lines (their mean over seeds) over a band
    spanning their seeds."""
    from hr.model_size import count_label

    df = points.merge(counts[["variant", "family", "params"]], on="variant", how="inner")
    if df.empty:
        raise ValueError("size_scaling: no points for the counted variants")
    df[value] = 100 * df[value]
    families = [f for f in (families or list(dict.fromkeys(counts["family"]))) if f in set(df["family"])]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.6 * len(tasks) + 2.0, 3.6), squeeze=False)
    pal = dict(zip(families, sns.color_palette("Set2", max(len(families), 3))))
    for ax, task in zip(axes[0], tasks):
        sub = df[(df["task"] == task) & df["family"].isin(families)]
        sns.lineplot(sub, x="params", y=value, hue="family", hue_order=families, palette=pal, marker="o",
                     errorbar=CI, seed=0, ax=ax, legend=ax is axes[0][-1])
        for k, ref in enumerate(reference):
            r = points[(points["task"] == task) & (points["variant"] == ref)][value] * 100
            if len(r):
                m = float(r.mean())
                lo, hi = (float(r.min()), float(r.max())) if len(r) > 1 else (m, m)
                ax.axhline(m, color=REFERENCE_COLOUR, ls=["--", ":", "-."][k % 3], lw=1.5,
                           label=f"{ref} (reference)")
                ax.axhspan(lo, hi, color=REFERENCE_COLOUR, alpha=0.08, lw=0)
        ax.set_xscale("log")
        ticks = sorted(set(int(p) for p in sub["params"]))
        ax.set_xticks(ticks)
        ax.set_xticklabels([count_label(t) for t in ticks], rotation=35, ha="right", fontsize=8)
        ax.minorticks_off()
        ax.set_ylim(-3, 103)
        ax.set_title(task)
        ax.set_xlabel("parameters (with target networks)")
        ax.set_ylabel("success (%), last three evaluations" if ax is axes[0][0] else "")
    handles, labels = axes[0][-1].get_legend_handles_labels()
    if axes[0][-1].get_legend() is not None:
        axes[0][-1].get_legend().remove()
    axes[0][-1].legend(handles, labels, loc="upper left", bbox_to_anchor=(1.02, 1), frameon=False, fontsize=8)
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
