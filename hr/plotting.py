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
        sns.lineplot(df, x="horizon", y=col, hue="method", style="method", markers=True,
                     dashes=False, errorbar=CI, ax=ax)
        _log2_x(ax, df.horizon)
        ax.set_xlabel("horizon H")
        ax.set_ylabel(label)
        if col != "success":
            ax.set_yscale("symlog", linthresh=1e-2)
        else:
            ax.set_ylim(-0.05, 1.05)
        if ax is not axes[0]:
            ax.get_legend().remove()
    fig.tight_layout()
    return fig


def toy_accumulation(positions: pd.DataFrame, horizons):
    """Q error at the correct action against the distance to the goal, per horizon."""
    df = positions[positions.horizon.isin(horizons) & (positions.dataset != "mixed")]
    df = df[(df["method"] == "n-step DQN") | (df["dataset"] == "1step")]
    hs = sorted(set(df.horizon))
    fig, axes = plt.subplots(1, len(hs), figsize=(4.3 * len(hs), 3.4), squeeze=False)
    for ax, h in zip(axes[0], hs):
        sub = df[df.horizon == h]
        sub = sub[sub.width == sub.width.min()]
        sns.lineplot(sub, x="steps_to_goal", y="q_error", hue="method", errorbar=CI, ax=ax)
        ax.set_title(f"H = {h}")
        ax.set_xlabel("steps to the goal from the state")
        ax.set_ylabel("Q error at the correct action")
        if ax is not axes[0][0]:
            ax.get_legend().remove()
    fig.tight_layout()
    return fig


def _bars(df, x, hue, metrics, title=None, order=None):
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.6 * len(metrics), 4.0))
    for ax, (col, label) in zip(np.atleast_1d(axes), metrics):
        sns.barplot(df, x=x, y=col, hue=hue, errorbar=CI, ax=ax, capsize=0.1, order=order)
        sns.stripplot(df, x=x, y=col, hue=hue, dodge=True, ax=ax, color="k", size=3,
                      legend=False, alpha=0.6, order=order)
        ax.set_ylabel(label)
        ax.set_xlabel("")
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
                 title="1-step DQN")
