"""Reward-based tasks (``notebooks/singletask.ipynb``; the paper's appendix "Additional results",
table ``singletask``): six methods on OGBench's ``*-singletask-*`` tasks, with the paper's
single-task BC strength of SAC+BC and n-SAC+BC (:data:`SINGLETASK_BC_ALPHA`).

Every method is a variant of the data-scaling grid, built per task (:func:`singletask_runs`).
"""

from __future__ import annotations

import dataclasses

import pandas as pd

from hr import methods, plotting, readings, tables
from hr.studies.data_scaling import StudyConfig, episodes_text, footnote, points_label, points_what, scope, study_runs
from hr.sweep import Run
from hr.tasks import Task

__all__ = ["StudyConfig", "scope", "points_what", "episodes_text",
           "points_label", "SINGLETASK_BC_ALPHA", "SINGLETASK_BC_ALPHA_DEFAULT", "singletask_runs",
           "method_groups", "METHOD_ROLES", "methods_table", "bars", "curves", "PAPER_TABLE", "paper_table",
           "PAPER_COMPARISONS", "reading"]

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
        alpha = SINGLETASK_BC_ALPHA.get(Task.parse(task).domain, SINGLETASK_BC_ALPHA_DEFAULT)
        over = {a: {"alpha": alpha, **dict(cfg.agent_overrides.get(a, {}))} for a in ("sacbc", "nsacbc")}
        over = {**dict(cfg.agent_overrides), **over}
        keep = {k: v for k, v in (("task_sizes", cfg.task_sizes), ("task_data", cfg.task_data),
                                  ("data_folders", cfg.data_folders),
                                  ("task_agent_overrides", cfg.task_agent_overrides))}
        one = dataclasses.replace(cfg, tasks=(task,), easy_tasks=(), agent_overrides=over,
                                  **{k: {t: v for t, v in m.items() if t == task} for k, m in keep.items()})
        for r in study_runs(one):
            runs.setdefault(r.id, r)
    return list(runs.values())


# The paper's table "singletask" (appendix "Additional results"), quoted for reference: success
# (%) at 1M gradient steps, mean and standard deviation over seeds, on 100M (cube) / 1B (others)
# transitions with the paper's networks, and the paper's own bold (True: ``\mathbf`` in its
# LaTeX). These are the paper's numbers, not runs of this workbook.
PAPER_TABLE = {
    "cube-quadruple-play-singletask-task1-v0":
        {"SARSA": (0, 0, False), "IQL": (7, 6, False), "SAC+BC": (0, 0, False), "n-SAC+BC": (0, 0, False),
         "SHARSA (κ 0.5)": (50, 9, False), "SHARSA (κ 0.7)": (60, 8, True)},
    "puzzle-4x5-play-singletask-task1-v0":
        {"SARSA": (4, 3, False), "IQL": (24, 7, False), "SAC+BC": (0, 0, False), "n-SAC+BC": (0, 0, False),
         "SHARSA (κ 0.5)": (94, 3, True), "SHARSA (κ 0.7)": (94, 2, True)},
    "puzzle-4x6-play-singletask-task1-v0":
        {"SARSA": (2, 2, False), "IQL": (5, 2, False), "SAC+BC": (0, 0, False), "n-SAC+BC": (0, 0, False),
         "SHARSA (κ 0.5)": (14, 6, True), "SHARSA (κ 0.7)": (14, 7, True)},
    "humanoidmaze-giant-navigate-singletask-task1-v0":
        {"SARSA": (0, 0, False), "IQL": (2, 2, False), "SAC+BC": (44, 35, False), "n-SAC+BC": (88, 3, True),
         "SHARSA (κ 0.5)": (26, 4, False), "SHARSA (κ 0.7)": (87, 3, True)},
}


def paper_table():
    """``(means, stds, bold)``: the paper's table :data:`PAPER_TABLE` as three frames (tasks x
    methods, success as a fraction, so they print with this workbook's table writers; ``bold``
    the paper's own, passed to them instead of this workbook's rule)."""
    frame = lambda k, f: pd.DataFrame({t: {m: f(v[k]) for m, v in row.items()}  # noqa: E731
                                       for t, row in PAPER_TABLE.items()}).T
    means, stds, bold = frame(0, lambda x: x / 100), frame(1, lambda x: x / 100), frame(2, bool)
    means.index.name = stds.index.name = bold.index.name = "task"
    return means, stds, bold.astype(bool)


# What each column of table singletask is (the paper's appendix), in words; its settings are
# the notebook's `variants` (:func:`methods_table`).
METHOD_ROLES = {
    "SARSA": ("IQL value learning at expectile 0.5 (`V` = the data's mean `Q`)", "AWR", "-"),
    "IQL": ("IQL value learning", "AWR", "-"),
    "SAC+BC": ("1-step, BCE", "SAC+BC", "-"),
    "n-SAC+BC": ("n-step, BCE", "SAC+BC", "value"),
    "SHARSA (κ 0.5)": ("high-level n-step SARSA, BCE", "rejection sampling + flow BC", "value & policy"),
    "SHARSA (κ 0.7)": ("high-level n-step IQL, BCE", "rejection sampling + flow BC", "value & policy"),
}


def methods_table(cfg: StudyConfig) -> str:
    """The columns of table singletask as a Markdown table: what each is (:data:`METHOD_ROLES`)
    and its settings, read from ``cfg.variants`` (and the single-task BC alpha of SAC+BC and
    n-SAC+BC per task, :data:`SINGLETASK_BC_ALPHA`)."""
    rows = ["| column | agent | value learning | policy extraction | horizon reduction | settings |",
            "| --- | --- | --- | --- | --- | --- |"]
    for label, v in cfg.variants.items():
        methods = v.get("methods", cfg.methods)
        settings = dict(v.get("agent", {}))
        if set(methods) & {"sacbc", "nsacbc"} and "alpha" not in settings:
            alphas = {t: SINGLETASK_BC_ALPHA.get(Task.parse(t).domain, SINGLETASK_BC_ALPHA_DEFAULT)
                      for t in cfg.tasks}
            settings["alpha"] = ", ".join(f"{a:g} ({t})" for t, a in alphas.items())
        value, policy, horizon = METHOD_ROLES.get(label, ("-", "-", tables.horizon_reduction_type(methods)))
        text = ", ".join(f"`{k} = {x}`" for k, x in settings.items()) or "the agent's defaults"
        rows.append(f"| {label} | {', '.join(methods)} | {value} | {policy} | {horizon} | {text} |")
    return "\n".join(rows) + "\n"


def method_groups(cfg: StudyConfig) -> tuple[list[str], list[str]]:
    """``(standard, horizon reduction)``: the variant labels whose methods are all flat, and
    the others (a label with a horizon-reduction method)."""
    flat = [v for v in cfg.variants if not any(methods.is_reduced(m)
                                              for m in cfg.variants[v].get("methods", cfg.methods))]
    return flat, [v for v in cfg.variants if v not in flat]


# --------------------------------------------------------------------------------------------
# The reading: the paper's comparisons judged from this run's numbers (hr.readings).
# --------------------------------------------------------------------------------------------

# Table singletask's comparisons as "a is above b", each adding horizon reduction to a flat
# method with the same value learning: SHARSA (κ 0.5) to SARSA, SHARSA (κ 0.7) to IQL (both
# expectile 0.7), n-step values to SAC+BC. In the paper the first two hold on the puzzles and
# cube (e.g. puzzle-4x5: 94% vs 4% and 94% vs 24%); n-SAC+BC above SAC+BC only on
# humanoidmaze-giant (88% vs 44%; 0% vs 0% on the puzzles).
PAPER_COMPARISONS = (("SHARSA (κ 0.5)", "SARSA"), ("SHARSA (κ 0.7)", "IQL"), ("n-SAC+BC", "SAC+BC"))


def reading(cfg: StudyConfig, points: pd.DataFrame) -> str:
    """The notebook's reading (Markdown) computed from ``points`` (one row per run: task,
    variant, seed, success): per task the leader, every method's mean and seeds, whether the
    horizon-reduction methods are above 0 in every seed, each of :data:`PAPER_COMPARISONS` whose
    two methods ran, and the best horizon-reduction method against the best standard one
    (holds / reversed / tie / cannot tell, by the claim rule of :mod:`hr.stats`)."""
    flat, reduced = method_groups(cfg)
    labels = list(cfg.variants)
    lines = []
    for task in cfg.tasks:
        g = readings.by(points[points.task == task], "variant", order=labels)
        if not g:
            lines.append(f"- **{task}**: no finished runs.")
            continue
        lines.append(f"- **{task}**: {readings.best(g)}; " + ", ".join(
            f"{readings.describe(v, x)}: seeds {', '.join(f'{100 * y:.1f}' for y in x)}" for v, x in g.items()) + ".")
        hr_runs = {v: x for v, x in g.items() if v in reduced}
        if hr_runs:
            above = [v for v, x in hr_runs.items() if (x > 0).all()]
            lines.append(f"  - above 0 in every seed: {', '.join(above) if above else 'no horizon-reduction method'}"
                         f" (of {', '.join(hr_runs)}).")
        for a, b in PAPER_COMPARISONS:
            if a in g and b in g:
                lines.append(f"  - paper: {a} above {b}: {readings.compare(g[a], g[b]).says(a, b)}.")
        f = {v: x for v, x in g.items() if v in flat}
        if f and hr_runs:
            fb = max(f, key=lambda v: f[v].mean())
            rb = max(hr_runs, key=lambda v: hr_runs[v].mean())
            lines.append(f"  - the best horizon-reduction method against the best standard one: "
                         f"{readings.compare(hr_runs[rb], f[fb]).says(rb, fb)}.")
        if not any(x.any() for x in g.values()):
            lines.append("  - no method solved the task in any evaluated episode: a null result at this budget.")
    lines.append(footnote(cfg, f"{cfg.steps:,} steps, table at step {cfg.early_step:,}"))
    return "\n".join(lines)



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
