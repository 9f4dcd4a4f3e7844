"""Results tables from evaluation rows: the paper's reductions, bolding rule and writers.

Input is a long frame of evaluations, one row per run and evaluation step, with the run's
key columns (by default ``task, method, size, seed``), ``step`` and ``success`` (the overall
success rate of that evaluation, in [0, 1]). The reductions follow semantics.md section 5:

- a data-scaling point of a run is the mean success over its **last three evaluations**
  (:func:`last_k_average`; the paper's 4.5M, 4.75M and 5M);
- table ``results_1`` takes each run at one evaluation step (:func:`at_step`; the paper's 1M);
- seeds are then averaged (:func:`seed_stats`), and a table (:func:`results_table`) has one
  row per ``(task, size)`` and one column per method; every value at or above 95% of its
  row's best is bold (:func:`bold_mask`).

Writers give the same table as CSV (long form, numbers), Markdown and LaTeX
(:func:`write_table`). Nothing here draws or trains.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = [
    "RUN_KEYS",
    "METHOD_LABELS",
    "FLAT_METHODS",
    "HORIZON_REDUCTION_METHODS",
    "method_label",
    "last_k_average",
    "at_step",
    "seed_stats",
    "results_table",
    "bold_mask",
    "size_label",
    "format_cells",
    "to_markdown",
    "to_latex",
    "write_table",
]

RUN_KEYS = ("task", "method", "size", "seed")
BOLD_FRACTION = 0.95

# The paper's names of the agents (hr.agents.AGENTS keys), standard methods first.
METHOD_LABELS = {
    "fbc": "flow BC", "iql": "IQL", "crl": "CRL", "sacbc": "SAC+BC", "fql": "FQL",
    "nsacbc": "n-SAC+BC", "hfbc": "HFBC", "hiql": "HIQL", "sharsa": "SHARSA",
    "dsharsa": "double SHARSA",
}
FLAT_METHODS = ("fbc", "iql", "crl", "sacbc", "fql")
HORIZON_REDUCTION_METHODS = ("nsacbc", "hfbc", "hiql", "sharsa", "dsharsa")


def method_label(name: str) -> str:
    """The paper's name of an agent (``'sacbc' -> 'SAC+BC'``); unknown names unchanged."""
    return METHOD_LABELS.get(name, name)


def _check_columns(df: pd.DataFrame, cols: Sequence[str], what: str) -> None:
    missing = [c for c in cols if c not in df.columns]
    if missing:
        raise ValueError(f"{what}: missing column(s) {missing}; the frame has {list(df.columns)}")


def _describe(key) -> str:
    return str(key if not isinstance(key, tuple) or len(key) != 1 else key[0])


def last_k_average(evals: pd.DataFrame, k: int = 3, keys: Sequence[str] = RUN_KEYS,
                   step: str = "step", value: str = "success", strict: bool = True) -> pd.DataFrame:
    """Per run (a group of ``keys``), the mean of ``value`` over its ``k`` latest evaluations.

    Returns one row per run: the keys, ``value``, ``n_evals`` (how many were averaged) and
    ``first_step`` / ``last_step`` (the span averaged). A run with fewer than ``k`` evaluations
    raises a ``ValueError`` naming it when ``strict``; otherwise it averages what it has.
    Two evaluations of one run at the same step are an error (a run was logged twice).
    """
    keys = list(keys)
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    _check_columns(evals, [*keys, step, value], "last_k_average")
    if evals.empty:
        raise ValueError("last_k_average: no evaluations")
    dup = evals.duplicated([*keys, step])
    if dup.any():
        row = evals[dup].iloc[0]
        raise ValueError(f"run {dict(row[keys])} has two evaluations at step {row[step]}")
    rows = []
    for key, g in evals.sort_values(step).groupby(keys, sort=True):
        tail = g.tail(k)
        if strict and len(tail) < k:
            raise ValueError(f"run {dict(zip(keys, key))} has {len(tail)} evaluation(s), "
                             f"fewer than the {k} to average (is it finished?)")
        rows.append({**dict(zip(keys, key)), value: float(tail[value].mean()),
                     "n_evals": len(tail), "first_step": int(tail[step].iloc[0]),
                     "last_step": int(tail[step].iloc[-1])})
    return pd.DataFrame(rows)


def at_step(evals: pd.DataFrame, at: int, keys: Sequence[str] = RUN_KEYS, step: str = "step",
            value: str = "success") -> pd.DataFrame:
    """Per run, ``value`` at evaluation step ``at`` (the paper's ``results_1``: ``at = 1M``).

    Every run must have an evaluation at exactly that step; the error names those that do not.
    """
    keys = list(keys)
    _check_columns(evals, [*keys, step, value], "at_step")
    runs = evals[keys].drop_duplicates()
    hit = evals[evals[step] == at]
    if hit.duplicated(keys).any():
        raise ValueError(f"a run has two evaluations at step {at}")
    missing = runs.merge(hit[keys], how="left", indicator=True)
    missing = missing[missing["_merge"] == "left_only"]
    if len(missing):
        have = sorted(set(int(s) for s in evals[step]))
        raise ValueError(f"{len(missing)} run(s) have no evaluation at step {at}, e.g. "
                         f"{dict(missing[keys].iloc[0])}; evaluated steps: {have[:8]}"
                         f"{' ...' if len(have) > 8 else ''}")
    return hit[[*keys, value]].reset_index(drop=True)


def seed_stats(points: pd.DataFrame, by: Sequence[str] = ("task", "method", "size"),
               value: str = "success") -> pd.DataFrame:
    """Mean, standard deviation (ddof 1; 0 for one seed) and count over seeds, per ``by``."""
    by = list(by)
    _check_columns(points, [*by, value], "seed_stats")
    g = points.groupby(by, sort=True)[value]
    out = g.agg(mean="mean", std="std", n="count").reset_index()
    out["std"] = out["std"].fillna(0.0)
    return out


def results_table(stats: pd.DataFrame, rows: Sequence[str] = ("task", "size"), cols: str = "method",
                  col_order: Sequence[str] | None = None, row_order: Sequence | None = None,
                  mean: str = "mean", err: str | None = "std") -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """``(means, errs)``: wide frames indexed by ``rows`` with one column per ``cols`` value.

    ``col_order`` fixes (and restricts to) the method order; methods that have no value in a
    row are NaN there. ``errs`` is None when ``err`` is None.
    """
    rows = list(rows)
    _check_columns(stats, [*rows, cols, mean] + ([err] if err else []), "results_table")
    if stats.duplicated([*rows, cols]).any():
        raise ValueError(f"results_table: more than one value per ({', '.join(rows)}, {cols}); "
                         "reduce over seeds first (seed_stats)")
    means = stats.pivot(index=rows, columns=cols, values=mean)
    errs = stats.pivot(index=rows, columns=cols, values=err) if err else None
    if col_order is not None:
        unknown = [c for c in col_order if c not in means.columns]
        if unknown and len(unknown) == len(col_order):
            raise ValueError(f"results_table: none of {list(col_order)} is in {list(means.columns)}")
        means = means.reindex(columns=list(col_order))
        errs = errs.reindex(columns=list(col_order)) if errs is not None else None
    if row_order is not None:
        means = means.reindex(row_order)
        errs = errs.reindex(row_order) if errs is not None else None
    means.columns.name = None
    if errs is not None:
        errs.columns.name = None
    return means, errs


def bold_mask(means: pd.DataFrame, fraction: float = BOLD_FRACTION) -> pd.DataFrame:
    """True where a value is at or above ``fraction`` (95%) of the best value of its row.

    NaN is never bold; a row of NaN has no bold value. Values are success rates (>= 0); with a
    best of 0, every 0 in the row is "at or above 95% of it" and is bold, as the rule reads.
    """
    if not 0 < fraction <= 1:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    values = means.astype(float)
    if (values < 0).any().any():
        raise ValueError("bold_mask: the 95%-of-best rule needs non-negative values")
    best = values.max(axis=1, skipna=True)
    # A small tolerance so that 0.95 * best computed in floating point does not miss a tie.
    return values.ge(best * fraction - 1e-12, axis=0) & values.notna()


def size_label(n: float) -> str:
    """Dataset size in transitions as the paper writes it: ``1000000 -> '1M'``, ``1e5 -> '0.1M'``,
    ``1e9 -> '1B'``."""
    n = float(n)
    if n >= 1e9:
        v, unit = n / 1e9, "B"
    elif n >= 1e5:
        v, unit = n / 1e6, "M"
    elif n >= 1e3:
        v, unit = n / 1e3, "K"
    else:
        return f"{n:g}"
    return f"{float(f'{v:.3g}'):g}{unit}"


def _fmt(v: float, scale: float, digits: int) -> str:
    return f"{v * scale:.{digits}f}"


def format_cells(means: pd.DataFrame, errs: pd.DataFrame | None = None, style: str = "plain",
                 fraction: float = BOLD_FRACTION, scale: float = 100.0, digits: int = 1) -> pd.DataFrame:
    """Cells as strings, ``mean ± err`` in percent by default, bold per :func:`bold_mask`.

    ``style``: ``'plain'`` (a ``*`` after bold values), ``'markdown'`` (``**...**``) or
    ``'latex'`` (``\\textbf{...}``, ``$\\pm$``). Missing values are ``'-'``.
    """
    if style not in ("plain", "markdown", "latex"):
        raise ValueError(f"style must be 'plain', 'markdown' or 'latex', got {style!r}")
    bold = bold_mask(means, fraction)
    pm = {"plain": " ± ", "markdown": " ± ", "latex": r" {\tiny $\pm$ "}[style]
    out = pd.DataFrame(index=means.index, columns=means.columns, dtype=object)
    for r in means.index:
        for c in means.columns:
            v = means.at[r, c]
            if pd.isna(v):
                out.at[r, c] = "-"
                continue
            text = _fmt(v, scale, digits)
            if errs is not None and not pd.isna(errs.at[r, c]):
                e = _fmt(errs.at[r, c], scale, digits)
                text = f"{text}{pm}{e}}}" if style == "latex" else f"{text}{pm}{e}"
            if bold.at[r, c]:
                text = {"plain": f"{text} *", "markdown": f"**{text}**",
                        "latex": rf"\textbf{{{text}}}"}[style]
            out.at[r, c] = text
    return out


def _row_labels(index: pd.Index) -> list[list[str]]:
    names = [n or "" for n in index.names]
    labels = []
    for key in index:
        key = key if isinstance(key, tuple) else (key,)
        labels.append([size_label(v) if name == "size" else str(v) for name, v in zip(names, key)])
    return labels


def to_markdown(means: pd.DataFrame, errs: pd.DataFrame | None = None, **kw) -> str:
    """A GitHub Markdown table (bold per :func:`bold_mask`)."""
    cells = format_cells(means, errs, style="markdown", **kw)
    names = [n or "" for n in means.index.names]
    head = names + [str(c) for c in means.columns]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join(["---"] * len(head)) + " |"]
    for labels, (_, row) in zip(_row_labels(means.index), cells.iterrows()):
        lines.append("| " + " | ".join(labels + list(row)) + " |")
    return "\n".join(lines) + "\n"


def _tex_escape(s: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#")):
        s = s.replace(a, b)
    return s


def to_latex(means: pd.DataFrame, errs: pd.DataFrame | None = None, caption: str | None = None,
             label: str | None = None, **kw) -> str:
    """A LaTeX ``tabular`` (booktabs rules), wrapped in a ``table`` when a caption is given."""
    cells = format_cells(means, errs, style="latex", **kw)
    names = [_tex_escape(n or "") for n in means.index.names]
    lines = [r"\begin{tabular}{" + "l" * len(names) + "c" * len(means.columns) + "}", r"\toprule",
             " & ".join(names + [_tex_escape(str(c)) for c in means.columns]) + r" \\", r"\midrule"]
    previous = None
    for labels, (_, row) in zip(_row_labels(means.index), cells.iterrows()):
        shown = list(labels)
        if previous is not None and len(labels) > 1 and labels[0] == previous:
            shown[0] = ""  # the task name once per block of sizes
        elif previous is not None and len(labels) > 1:
            lines.append(r"\midrule")
        previous = labels[0]
        lines.append(" & ".join([_tex_escape(s) for s in shown] + list(row)) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    body = "\n".join(lines)
    if caption is None:
        return body + "\n"
    head = [r"\begin{table}[t]", r"\centering", rf"\caption{{{caption}}}"]
    if label:
        head.append(rf"\label{{{label}}}")
    return "\n".join(head + [body, r"\end{table}"]) + "\n"


def long_form(means: pd.DataFrame, errs: pd.DataFrame | None = None,
              fraction: float = BOLD_FRACTION) -> pd.DataFrame:
    """The table as numbers, one row per cell in table order: the index columns, ``method``,
    ``mean``, ``std`` (when ``errs`` is given) and ``bold``."""
    ids = [n or f"level_{i}" for i, n in enumerate(means.index.names)]
    bold = bold_mask(means, fraction)
    rows = []
    for r in means.index:
        key = r if isinstance(r, tuple) else (r,)
        for c in means.columns:
            row = {**dict(zip(ids, key)), "method": c, "mean": means.at[r, c]}
            if errs is not None:
                row["std"] = errs.at[r, c]
            row["bold"] = bool(bold.at[r, c])
            rows.append(row)
    return pd.DataFrame(rows)


def write_table(means: pd.DataFrame, errs: pd.DataFrame | None, stem: str | Path,
                caption: str | None = None, label: str | None = None, **kw) -> list[Path]:
    """Write ``stem.csv`` (long form, numbers), ``stem.md`` and ``stem.tex``; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".csv"), stem.with_suffix(".md"), stem.with_suffix(".tex")]
    long_form(means, errs, kw.get("fraction", BOLD_FRACTION)).to_csv(paths[0], index=False)
    paths[1].write_text(to_markdown(means, errs, **kw))
    paths[2].write_text(to_latex(means, errs, caption=caption, label=label, **kw))
    return paths


def ci95_halfwidth(values: Sequence[float]) -> float:
    """Half-width of a normal-approximation 95% interval of the mean (1.96 * sem); 0 for n < 2."""
    v = np.asarray(values, float)
    v = v[~np.isnan(v)]
    if len(v) < 2:
        return 0.0
    return float(1.96 * v.std(ddof=1) / math.sqrt(len(v)))
