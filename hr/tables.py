"""Results tables from evaluation rows: the paper's reductions, bolding rule and writers.

Input is a long frame of evaluations, one row per run and evaluation step, with the run's
key columns (by default ``task, method, size, seed``), ``step`` and ``success`` (the overall
success rate of that evaluation, in [0, 1]). The reductions are the paper's (appendix,
"Evaluation"):

- a data-scaling point of a run is the mean success over its **last k evaluations**
  (:func:`last_k_average`; the paper: three, its 4.5M, 4.75M and 5M);
- table ``results_1`` takes each run at one evaluation step (:func:`at_step`; the paper's 1M);
- seeds are then averaged (:func:`seed_stats`: the mean and the one interval of
  :mod:`hr.stats`, a 95% Student-t interval clipped to [0, 100]%), and a table
  (:func:`results_table`) has one row per ``(task, size)`` and one column per method; a cell
  reads ``mean [low, high]`` (``[n/a]`` for one seed, whose spread is unknown).

Bold marks a best that the numbers support (:func:`bold_mask`, :data:`BOLD_RULE`): the paper
bolds every value within 95% of its row's best, which bolds a whole row of zeros and every
value of a single-seed run; here the cell with the row's highest mean is bold only when the
claim rule of :mod:`hr.stats` shows it above *every* other cell of the row (at least four seeds
a side, Welch's t test at 5%), so at most one cell a row, and none on a tie. A quoted table
(the paper's own numbers) passes its own bold (``bold=``).

Every table has a caption line (:func:`caption`: what the number is, at which step, over how
many seeds and episodes), in its Markdown as in its LaTeX.

Writers give the same table as CSV (long form, numbers), Markdown and LaTeX
(:func:`write_table`; labels are escaped for LaTeX, Greek letters and other non-ASCII
characters included). Nothing here draws or trains.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from hr import methods as methods_table
from hr import stats as hr_stats
from hr.stats import Interval

__all__ = [
    "RUN_KEYS",
    "BOLD_RULE",
    "horizon_reduction_type",
    "last_k_average",
    "at_step",
    "seed_stats",
    "results_table",
    "bold_mask",
    "size_label",
    "format_cells",
    "to_markdown",
    "to_latex",
    "tex_escape",
    "write_table",
    "caption",
    "seed_note",
]

RUN_KEYS = ("task", "method", "size", "seed")

BOLD_RULE = (f"bold: the row's highest mean when it is shown above every other value of the row "
             f"({hr_stats.CLAIM_RULE}); none on a tie or with fewer seeds")


def horizon_reduction_type(methods: Sequence[str]) -> str:
    """The horizon a column's method(s) reduce: ``'value'``, ``'policy'``, ``'value & policy'``
    or ``'-'`` (a flat method). Several methods in one column must agree."""
    types = {methods_table.reduces(m) for m in methods}
    if len(types) != 1:
        raise ValueError(f"methods {list(methods)} reduce different horizons: {sorted(types)}")
    return types.pop()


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
    """Mean, standard deviation (ddof 1), count and the interval ``low, high`` over seeds, per
    ``by`` (:func:`hr.stats.seed_intervals`).

    The spread of a single seed is unknown, not 0: its std and interval are NaN (``n/a``).
    """
    by = list(by)
    _check_columns(points, [*by, value], "seed_stats")
    return hr_stats.seed_intervals(points, by, value)


def results_table(stats: pd.DataFrame, rows: Sequence[str] = ("task", "size"), cols: str = "method",
                  col_order: Sequence[str] | None = None, row_order: Sequence | None = None,
                  mean: str = "mean", err: str | None = "interval") -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """``(means, errs)``: wide frames indexed by ``rows`` with one column per ``cols`` value.

    ``errs`` holds each cell's :class:`hr.stats.Interval` (``err='interval'``, the default:
    ``stats`` is :func:`seed_stats`'s), or the numbers of column ``err`` (a quoted table's std),
    or is None (``err=None``). ``col_order`` fixes (and restricts to) the method order; methods
    that have no value in a row are NaN there.
    """
    rows = list(rows)
    need = ["mean", "std", "n", "low", "high"] if err == "interval" else ([err] if err else [])
    _check_columns(stats, [*rows, cols, mean, *need], "results_table")
    if stats.duplicated([*rows, cols]).any():
        raise ValueError(f"results_table: more than one value per ({', '.join(rows)}, {cols}); "
                         "reduce over seeds first (seed_stats)")
    means = stats.pivot(index=rows, columns=cols, values=mean)
    if err == "interval":
        cells = stats.assign(_iv=[Interval(r["mean"], r["std"], int(r["n"]), r["low"], r["high"])
                                  for _, r in stats.iterrows()])
        errs = cells.pivot(index=rows, columns=cols, values="_iv")
    else:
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


def bold_mask(means: pd.DataFrame, errs: pd.DataFrame | None = None) -> pd.DataFrame:
    """True where a value is a best that the numbers support (:data:`BOLD_RULE`).

    Per row, the cell with the highest mean is bold when ``errs`` holds its
    :class:`hr.stats.Interval` and the claim rule (:func:`hr.stats.compare_stats`) holds for it
    against *every* other non-NaN cell of the row. So at most one cell a row is bold; none when
    two cells share the highest mean (a tie), when the best is 0, when the row has one value,
    or when a side has fewer than :data:`hr.stats.MIN_SEEDS` seeds. Without intervals (``errs``
    None or numbers: exact or quoted values) nothing is bold; a quoted table passes its own.
    """
    values = means.astype(float)
    if (values < 0).any().any():
        raise ValueError("bold_mask: the rule is for success rates (non-negative values)")
    bold = pd.DataFrame(False, index=values.index, columns=values.columns)
    if errs is None:
        return bold
    errs = errs.reindex(index=values.index, columns=values.columns)
    for r in values.index:
        row = values.loc[r].dropna()
        if len(row) < 2:
            continue
        cells = {c: errs.at[r, c] for c in row.index}
        if not all(isinstance(iv, Interval) for iv in cells.values()):
            continue
        top = row.idxmax()
        t = cells[top]
        if all(hr_stats.compare_stats(t.mean, _sd(t), t.n, o.mean, _sd(o), o.n).verdict == "holds"
               for c, o in cells.items() if c != top):
            bold.at[r, top] = True
    return bold


def _sd(iv: Interval) -> float:
    return 0.0 if pd.isna(iv.std) else float(iv.std)


def seed_note(errs: pd.DataFrame | None) -> str:
    """How many seeds a table's cells average: ``'3 seeds'``, ``'2-3 seeds (3: SAC+BC
    (default), SHARSA; 2: the others)'`` when columns differ, or each column's range,
    ``'1-4 seeds (SHARSA: 3-4; SAC+BC: 1)'``, when a column's cells differ among themselves."""
    if errs is None:
        return ""
    ns = {}
    for c in errs.columns:
        for iv in errs[c]:
            if isinstance(iv, Interval):
                ns.setdefault(c, set()).add(iv.n)
    counts = sorted({n for v in ns.values() for n in v})
    if not counts:
        return ""
    if len(counts) == 1:
        return hr_stats.count(counts[0], 'seed')
    if any(len(v) > 1 for v in ns.values()):
        spans = (str(min(v)) if len(v) == 1 else f"{min(v)}-{max(v)}" for v in ns.values())
        return f"{counts[0]}-{counts[-1]} seeds ({'; '.join(f'{c}: {n}' for c, n in zip(ns, spans))})"
    by_n = {n: [str(c) for c, v in ns.items() if n in v] for n in counts}
    common = max(by_n, key=lambda n: len(by_n[n]))
    parts = [f"{n}: {', '.join(cs)}" for n, cs in by_n.items() if n != common]
    return f"{counts[0]}-{counts[-1]} seeds ({'; '.join(parts)}; {common}: the others)"


def caption(title: str, what: str, errs: pd.DataFrame | None, episodes: str | None = None,
            extra: str | None = None) -> str:
    """A table's caption line, plain text: ``'<title>: success (%) at <what>, mean [95% t
    interval] over <seeds>, <episodes>; <bold rule>.'``, from the table's own cells."""
    seeds = seed_note(errs)
    parts = [f"{title}: success (%) at {what}, mean [{hr_stats.INTERVAL_RULE.replace(' of the mean over seeds', '')}]"
             + (f" over {seeds}" if seeds else "")]
    if episodes:
        parts.append(episodes)
    if extra:
        parts.append(extra)
    return "; ".join(parts) + f"; {BOLD_RULE}."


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
                 scale: float = 100.0, digits: int = 1, bold: pd.DataFrame | None = None) -> pd.DataFrame:
    """Cells as strings in percent by default: ``mean [low, high]`` for an interval cell,
    ``mean ± err`` for a number (a quoted std); bold per :func:`bold_mask`, or ``bold`` given.

    ``style``: ``'plain'`` (a ``*`` after a bold mean), ``'markdown'`` (``**mean** [low, high]``)
    or ``'latex'`` (``\\textbf{mean} {\\tiny [low, high]}``). Bold covers the mean only. A missing
    value is ``'-'``; an unknown spread (NaN, one seed) is ``n/a``.
    """
    if style not in ("plain", "markdown", "latex"):
        raise ValueError(f"style must be 'plain', 'markdown' or 'latex', got {style!r}")
    bold = bold_mask(means, errs) if bold is None else bold.reindex_like(means).fillna(False).astype(bool)
    out = pd.DataFrame(index=means.index, columns=means.columns, dtype=object)
    for r in means.index:
        for c in means.columns:
            v = means.at[r, c]
            if pd.isna(v):
                out.at[r, c] = "-"
                continue
            text = _fmt(v, scale, digits)
            if bold.at[r, c]:
                text = {"plain": f"{text}*", "markdown": f"**{text}**", "latex": rf"\textbf{{{text}}}"}[style]
            if errs is not None:
                e = errs.at[r, c]
                if isinstance(e, Interval):
                    e = e.text(scale, digits)
                    text = rf"{text} {{\tiny {e}}}" if style == "latex" else f"{text} {e}"
                else:
                    e = "n/a" if pd.isna(e) else _fmt(e, scale, digits)
                    text = rf"{text} {{\tiny $\pm$ {e}}}" if style == "latex" else f"{text} ± {e}"
            out.at[r, c] = text
    return out


def _row_labels(index: pd.Index) -> list[list[str]]:
    names = [n or "" for n in index.names]
    labels = []
    for key in index:
        key = key if isinstance(key, tuple) else (key,)
        labels.append([size_label(v) if name == "size" else str(v) for name, v in zip(names, key)])
    return labels


def _header_cells(header_rows: dict | None, columns) -> list[tuple[str, list[str]]]:
    """``{label: {column: text}}`` -> ``[(label, [text per column])]``; missing columns ``'-'``."""
    out = []
    for label, cells in (header_rows or {}).items():
        unknown = [c for c in cells if c not in columns]
        if unknown:
            raise ValueError(f"header row {label!r} names column(s) {unknown} not in the table {list(columns)}")
        out.append((str(label), [str(cells.get(c, "-")) for c in columns]))
    return out


def _md_escape(s: str) -> str:
    return s.replace("|", r"\|")


def to_markdown(means: pd.DataFrame, errs: pd.DataFrame | None = None,
                header_rows: dict | None = None, caption: str | None = None, **kw) -> str:
    """A GitHub Markdown table (bold per :func:`bold_mask`), after its ``caption`` line (plain
    text, in italics) when given.

    ``header_rows`` (``{label: {column: text}}``) adds descriptive rows above the values, as
    the paper's "Horizon Reduction Type" row of table ``singletask``.
    """
    cells = format_cells(means, errs, style="markdown", **kw)
    names = [n or "" for n in means.index.names]
    head = names + [str(c) for c in means.columns]
    lines = ["| " + " | ".join(_md_escape(h) for h in head) + " |",
             "| " + " | ".join(["---"] * len(head)) + " |"]
    for label, texts in _header_cells(header_rows, means.columns):
        lead = [f"*{label}*"] + [""] * (len(names) - 1)
        lines.append("| " + " | ".join(_md_escape(t) for t in lead + texts) + " |")
    for labels, (_, row) in zip(_row_labels(means.index), cells.iterrows()):
        lines.append("| " + " | ".join([_md_escape(x) for x in labels] + list(row)) + " |")
    head = [f"*{_md_escape(caption)}*", ""] if caption else []
    return "\n".join(head + lines) + "\n"


# LaTeX for characters pdflatex does not take as text (without extra packages).
_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "$": r"\$",
                "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
                "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}"}
_GREEK = ("alpha beta gamma delta epsilon zeta eta theta iota kappa lambda mu nu xi omicron pi rho "
          "final_sigma sigma tau upsilon phi chi psi omega").split()
_TEX_UNICODE = {chr(0x3B1 + i): (rf"$\{name}$" if name not in ("omicron", "final_sigma") else
                                 ("o" if name == "omicron" else r"$\varsigma$"))
                for i, name in enumerate(_GREEK)}
_TEX_UNICODE.update({"Γ": r"$\Gamma$", "Δ": r"$\Delta$", "Θ": r"$\Theta$", "Λ": r"$\Lambda$",
                     "Ξ": r"$\Xi$", "Π": r"$\Pi$", "Σ": r"$\Sigma$", "Φ": r"$\Phi$", "Ψ": r"$\Psi$",
                     "Ω": r"$\Omega$", "µ": r"$\mu$", "±": r"$\pm$", "×": r"$\times$", "÷": r"$\div$",
                     "≤": r"$\leq$", "≥": r"$\geq$", "≠": r"$\neq$", "≈": r"$\approx$", "→": r"$\rightarrow$",
                     "←": r"$\leftarrow$", "·": r"$\cdot$", "∞": r"$\infty$", "°": r"$^\circ$",
                     "²": r"$^2$", "³": r"$^3$", "–": "--", "—": "---", "‘": "`", "’": "'", "“": "``",
                     "”": "''", "…": r"\ldots{}", "\u00a0": "~", "§": r"\S{}", "ß": r"\ss{}", "æ": r"\ae{}",
                     "ø": r"\o{}", "å": r"\aa{}", "Æ": r"\AE{}", "Ø": r"\O{}", "Å": r"\AA{}"})
# Combining accents (after Unicode decomposition) and their LaTeX accent commands.
_TEX_ACCENTS = {"\u0301": "'", "\u0300": "`", "\u0302": "^", "\u0308": '"', "\u0303": "~", "\u0327": "c",
                "\u030c": "v", "\u0304": "=", "\u0306": "u", "\u030a": "r", "\u0307": ".", "\u030b": "H"}


def _tex_char(ch: str) -> str:
    if ch in _TEX_UNICODE:
        return _TEX_UNICODE[ch]
    base, *marks = unicodedata.normalize("NFD", ch)
    if base.isascii() and marks and all(m in _TEX_ACCENTS for m in marks):
        out = _TEX_SPECIAL.get(base, base)
        for m in marks:
            out = rf"\{_TEX_ACCENTS[m]}{{{out}}}"
        return out
    # Anything else is written as its code point, which every TeX prints.
    return f"[U+{ord(ch):04X}]"


def tex_escape(s: str) -> str:
    """Plain text as LaTeX that pdflatex compiles: special characters escaped, Greek letters
    and other non-ASCII characters as LaTeX (``'SHARSA (κ 0.5)' -> 'SHARSA ($\\kappa$ 0.5)'``)."""
    return "".join(_TEX_SPECIAL.get(ch, ch) if ch.isascii() else _tex_char(ch) for ch in str(s))


def to_latex(means: pd.DataFrame, errs: pd.DataFrame | None = None, caption: str | None = None,
             label: str | None = None, header_rows: dict | None = None, **kw) -> str:
    """A LaTeX ``tabular`` (booktabs rules), wrapped in a ``table`` when a caption is given.

    Row and column labels, ``header_rows`` and ``caption`` are plain text (escaped here).
    """
    cells = format_cells(means, errs, style="latex", **kw)
    names = [tex_escape(n or "") for n in means.index.names]
    lines = [r"\begin{tabular}{" + "l" * len(names) + "c" * len(means.columns) + "}", r"\toprule",
             " & ".join(names + [tex_escape(str(c)) for c in means.columns]) + r" \\", r"\midrule"]
    extra = _header_cells(header_rows, means.columns)
    for label_text, texts in extra:
        lead = [tex_escape(label_text)] + [""] * (len(names) - 1)
        lines.append(" & ".join(lead + [tex_escape(t) for t in texts]) + r" \\")
    if extra:
        lines.append(r"\midrule")
    previous = None
    for labels, (_, row) in zip(_row_labels(means.index), cells.iterrows()):
        shown = list(labels)
        if previous is not None and len(labels) > 1 and labels[0] == previous:
            shown[0] = ""  # the task name once per block of sizes
        elif previous is not None and len(labels) > 1:
            lines.append(r"\midrule")
        previous = labels[0]
        lines.append(" & ".join([tex_escape(x) for x in shown] + list(row)) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    body = "\n".join(lines)
    if caption is None:
        return body + "\n"
    head = [r"\begin{table}[t]", r"\centering", rf"\caption{{{tex_escape(caption)}}}"]
    if label:
        head.append(rf"\label{{{label}}}")
    return "\n".join(head + [body, r"\end{table}"]) + "\n"


def long_form(means: pd.DataFrame, errs: pd.DataFrame | None = None,
              bold: pd.DataFrame | None = None) -> pd.DataFrame:
    """The table as numbers, one row per cell in table order: the index columns, ``method``,
    ``mean``, then ``std, n, low, high`` for interval cells (empty for one seed) or ``std`` for
    numbers, and ``bold``."""
    ids = [n or f"level_{i}" for i, n in enumerate(means.index.names)]
    bold = bold_mask(means, errs) if bold is None else bold.reindex_like(means).fillna(False).astype(bool)
    rows = []
    for r in means.index:
        key = r if isinstance(r, tuple) else (r,)
        for c in means.columns:
            row = {**dict(zip(ids, key)), "method": c, "mean": means.at[r, c]}
            e = errs.at[r, c] if errs is not None else None
            if isinstance(e, Interval):
                row.update(std=e.std, n=e.n, low=e.low, high=e.high)
            elif errs is not None:
                row["std"] = e
            row["bold"] = bool(bold.at[r, c])
            rows.append(row)
    return pd.DataFrame(rows)


def write_table(means: pd.DataFrame, errs: pd.DataFrame | None, stem: str | Path,
                caption: str | None = None, label: str | None = None,
                header_rows: dict | None = None, **kw) -> list[Path]:
    """Write ``<stem>.csv`` (long form, numbers), ``<stem>.md`` and ``<stem>.tex``; returns the paths."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".csv"), stem.with_suffix(".md"), stem.with_suffix(".tex")]
    long_form(means, errs, kw.get("bold")).to_csv(paths[0], index=False)
    paths[1].write_text(to_markdown(means, errs, header_rows=header_rows, caption=caption, **kw))
    paths[2].write_text(to_latex(means, errs, caption=caption, label=label, header_rows=header_rows, **kw))
    return paths
