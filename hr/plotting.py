"""The one visual language of the workbook's figures, and the plot kinds several studies draw.

Nothing here computes a result, and nothing here knows a study: a study's own figures live in
its module (``hr/studies/<notebook>.py``) and are drawn with the parts below.

- **One style per method** (:data:`METHOD_STYLES`, by the name figures show): standard (flat)
  offline RL in blues and purples with dashed lines, horizon reduction in reds and oranges with
  solid lines, the same in every notebook. The default a variant is compared with is its
  method, in the method's style (``SAC+BC (default)`` is SAC+BC's blue); other variants (an
  ablation, a network, a network family) take colours and markers that no method has
  (:func:`styles_for`, :data:`GROUP_STYLES`), so a colour or a marker never means two things.
- **Coinciding lines stay visible**: hollow markers of different shapes, every line the same
  width (:func:`lines`: no line is emphasised by its drawing order).
- **A bar at zero is visible**: every bar is labelled with its value to one decimal
  (:func:`bars`).
- **One interval**: bands and whiskers are :func:`hr.stats.interval`'s 95% Student-t interval of
  the mean over seeds, clipped to the values' range (0-100% for success), the same as the
  tables' and the readings'; where a mean has 2 seeds or more, with the seeds drawn as points
  where it has 2 (the figure's caption line says which, :func:`spread_note`).
- **Panels wrap** at :data:`PANELS_PER_ROW` a row on a :data:`PAGE_WIDTH` x :data:`ROW_HEIGHT`
  inch row (:func:`panel_grid`), readable at 100% when saved at :data:`DPI`; **one legend** per
  figure, above the panels (:func:`finish`); step and size axes read ``10K``, ``1M``
  (:func:`short_number`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import re
from collections.abc import Mapping, Sequence

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import seaborn as sns

from hr import methods as method_table
from hr import stats

DPI = 150  # what hr.workbook.ResultsWriter saves at
PAGE_WIDTH = 7.0  # inches: a figure row fits a page
ROW_HEIGHT = 2.5  # inches per row of panels
PANELS_PER_ROW = 4
MIN_SEEDS_FOR_SPREAD = 2  # a t interval exists from 2 seeds (and is wide there)
PERCENT = (0.0, 100.0)  # the range of a success axis in percent: intervals are clipped to it
LINE_WIDTH = 1.4
MARKER_SIZE = 5.0

STANDARD, REDUCED = method_table.STANDARD, method_table.REDUCED
DEFAULT, VARIANT = "default", "variant"


@dataclasses.dataclass(frozen=True)
class Style:
    """How one method (or variant) is drawn: colour, marker, line style, and its family."""

    colour: str
    marker: str
    linestyle: str
    family: str

    def line_kw(self) -> dict:
        return {"color": self.colour, "marker": self.marker, "linestyle": self.linestyle}


# Every method the workbook draws, by the name its figures show: the method table's rows
# (hr.methods: colour, marker, family), and two settings the studies draw as methods of their
# own (flat_ablations' SARSA value learning, singletask's SHARSA at expectile 0.7).
def _row_style(m: method_table.Method) -> Style:
    return Style(m.colour, m.marker, m.linestyle, m.family)


METHOD_STYLES: dict[str, Style] = {
    **{m.label: _row_style(m) for m in method_table.METHODS.values()},
    "SARSA": Style("#9e9ac8", "P", "--", STANDARD),
    "SHARSA (κ 0.7)": Style("#fb6a4a", "X", "-", REDUCED),
}
# The same method under the name of its setting (table singletask's default SHARSA).
METHOD_ALIASES = {"SHARSA (κ 0.5)": "SHARSA"}
# Variants that are not methods (an ablation's change, a network), per family: shades no method
# has, one per variant of a figure, with markers no method has.
VARIANT_COLOURS = {STANDARD: ["#1b9e77", "#66a61e", "#88419d", "#02818a", "#8c96c6", "#006d2c",
                              "#4eb3d3", "#810f7c"],
                   REDUCED: ["#fec44f", "#e7298a", "#993404", "#fa9fb5", "#ae017e", "#cc4c02"]}
VARIANT_MARKERS = ["<", ">", "h", "p", "d", "H", "8"]
# Groups drawn as one line (model_size's network families): their own colours and markers.
GROUP_STYLES = {"MLP": Style("#525252", "*", "--", VARIANT), "ResMLP": Style("#8c6d31", "1", "--", VARIANT),
                "Transformer": Style("#bcbd22", "2", "--", VARIANT)}


def style():
    """The workbook's matplotlib look: seaborn's white grid at paper size (text readable on a
    page-wide figure)."""
    sns.set_theme(style="whitegrid", context="paper", font_scale=0.95)
    plt.rcParams.update({"axes.titlesize": 8, "axes.labelsize": 8, "xtick.labelsize": 7,
                         "ytick.labelsize": 7, "legend.fontsize": 7, "legend.frameon": False})


def method_style(label: str) -> Style | None:
    """The style of a method by the name figures show (``'SHARSA'``, ``'flow BC'``; a row
    :func:`hr.methods.register` added included), or None."""
    label = METHOD_ALIASES.get(label, label)
    if label in METHOD_STYLES:
        return METHOD_STYLES[label]
    return next((_row_style(m) for m in method_table.METHODS.values() if m.label == label), None)


def method_of(label: str) -> str | None:
    """The method a figure's label names: the method itself (``'SAC+BC'``), or its default
    under another name (``'SAC+BC (default)'``, ``'SHARSA default (SARSA, ...)'``, ``'SARSA
    (SHARSA default)'``); None for a label that is no method (a variant, a network)."""
    if method_style(label) is not None:
        return METHOD_ALIASES.get(label, label)
    m = re.fullmatch(r"(.+) \(default\)", label) or re.search(r"(?:^|\()([^()]+?) default\b", label)
    return m.group(1) if m and method_style(m.group(1)) is not None else None


def styles_for(labels: Sequence[str], default: Sequence[str] = (), family: str = STANDARD,
               methods: Mapping[str, str] | None = None, default_method: str | None = None) -> dict[str, Style]:
    """``{label: Style}`` for the labels of one figure: a method's own style (``methods`` maps
    a label to the method it names, e.g. ``{'16-step DQN': 'n-step DQN'}``), the style of
    ``default_method`` (the method the defaults are) for the labels in ``default``, a group's
    (:data:`GROUP_STYLES`), and for every other label a variant style of ``family``
    (:data:`STANDARD` or :data:`REDUCED`), each its own."""
    out: dict[str, Style] = {}
    k = 0
    if default and method_style(default_method or "") is None:
        raise ValueError(f"styles_for: the defaults {list(default)} need the method they are "
                         f"(default_method), got {default_method!r}")
    for label in dict.fromkeys(labels):
        st = method_style((methods or {}).get(label, label))
        if label in default:
            out[label] = method_style(default_method)
        elif label in GROUP_STYLES:
            out[label] = GROUP_STYLES[label]
        elif st is not None:
            out[label] = st
        else:
            cols = VARIANT_COLOURS[family]
            out[label] = Style(cols[k % len(cols)], VARIANT_MARKERS[k % len(VARIANT_MARKERS)],
                               "--" if family == STANDARD else "-", VARIANT)
            k += 1
    return out


def method_order(methods) -> list[str]:
    """Method keys (``'sacbc'``) in the order of the method table (:data:`hr.methods.METHODS`)."""
    paper = {m: i for i, m in enumerate(method_table.METHODS)}
    return sorted(dict.fromkeys(methods), key=lambda m: (paper.get(m, len(paper)), m))


def labelled_methods(df: pd.DataFrame, methods=None):
    """``(frame, order, styles)``: the rows of ``methods`` (default: every method of ``df``, in
    the paper's order) with a ``label`` column (the method's name as the paper writes it), the
    labels in that order, and ``{label: Style}``."""
    method_label = method_table.label
    methods = [m for m in (methods or method_order(set(df["method"]))) if m in set(df["method"])]
    df = df[df["method"].isin(methods)].copy()
    df["label"] = df["method"].map(method_label)
    order = [method_label(m) for m in methods]
    return df, order, styles_for(order)


# --------------------------------------------------------------------------------------------
# Axes, panels, legend
# --------------------------------------------------------------------------------------------


def short_number(v: float) -> str:
    """``20000 -> '20K'``, ``2_500_000 -> '2.5M'``, ``1e9 -> '1B'``, ``180_000 -> '180K'``."""
    v = float(v)
    for scale, unit in ((1e9, "B"), (1e6, "M"), (1e3, "K")):
        if abs(v) >= scale:
            return f"{float(f'{v / scale:.3g}'):g}{unit}"
    return f"{v:g}"


def steps_axis(ax, label: str = "gradient steps") -> None:
    """An x axis of training steps: at most five ticks, read ``0, 5K, 10K``."""
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: short_number(v)))
    ax.set_xlabel(label)


def log_count_axis(ax, values, label: str) -> None:
    """A log x axis of counts (dataset sizes, parameters): ticks at the values when they are
    few and far apart, else at 1, 2 and 5 times the powers of ten; read ``0.1M``, ``180K``."""
    values = sorted(set(float(v) for v in values if v > 0))
    ax.set_xscale("log")
    ax.minorticks_off()
    apart = all(b / a >= 2.5 for a, b in zip(values, values[1:]))
    if values and apart and len(values) <= 6:
        ax.set_xticks(values)
    else:
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: short_number(v)))
    if values:
        lo, hi = values[0], values[-1]
        pad = (hi / lo) ** 0.08 if hi > lo else 1.5
        ax.set_xlim(lo / pad, hi * pad)
    ax.set_xlabel(label)


def percent_axis(ax, label: str = "") -> None:
    """A success axis in percent, 0 to 100, with room for the markers at 0 and 100."""
    ax.set_ylim(-4, 104)
    ax.set_yticks([0, 25, 50, 75, 100])
    ax.set_ylabel(label)


def panel_grid(n: int, ncols: int = PANELS_PER_ROW, sharey: bool = True, sharex: bool = False,
               width: float | None = None, row_height: float = ROW_HEIGHT):
    """``(fig, axes)``: ``n`` panels wrapping at ``ncols`` a row, each row ``row_height`` inches
    of a ``width``-inch figure (default: the page width for 3 or more panels a row, less for
    fewer); unused cells are hidden."""
    rows = math.ceil(n / max(1, min(n, ncols)))
    cols = max(1, math.ceil(n / rows))  # balanced rows: as few empty cells as the rows allow
    if width is None:
        width = PAGE_WIDTH if cols >= 3 else {1: 3.6, 2: 5.4}[cols]
    fig, axes = plt.subplots(rows, cols, figsize=(width, row_height * rows), squeeze=False,
                             sharey=sharey, sharex=sharex)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


@dataclasses.dataclass(frozen=True)
class Seeds:
    """The fewest and the most seeds behind the drawn means of a panel (:func:`lines`,
    :func:`bars`), and whether some mean has exactly 2 (drawn with its seeds): they differ
    while a sweep is partway, or when one group has more seeds."""

    fewest: int
    most: int
    two: bool = False

    @classmethod
    def of(cls, counts) -> Seeds:
        """One ``Seeds`` from an int, a ``Seeds`` or an iterable of those (a figure's panels);
        an empty panel (no mean) counts for nothing."""
        if isinstance(counts, Seeds):
            return counts
        if isinstance(counts, numbers.Integral):
            return cls(int(counts), int(counts), int(counts) == 2)
        parts = [p for p in (cls.of(c) for c in counts) if p.most > 0]
        if not parts:
            return cls(0, 0)
        return cls(min(p.fewest for p in parts), max(p.most for p in parts), any(p.two for p in parts))


def spread_note(counts, bounded: bool = True, mark: str = "band") -> str:
    """What the figure's spread is, for its caption line; ``counts``: the seeds behind its
    means (:class:`Seeds`, an int, or a list of them, one a panel); ``mark``: how an interval
    is drawn (``'band'``, :func:`lines`; ``'whisker'``, :func:`bars`)."""
    rule = stats.INTERVAL_RULE if bounded else stats.INTERVAL_RULE.split(", clipped")[0]
    seeds = Seeds.of(counts)
    a, b = seeds.fewest, seeds.most
    if b <= 1:
        return "1 seed (no spread)"
    if a == b:
        if a == 2:
            return f"mean and {rule} (2 seeds: wide), small points: each seed"
        return f"mean and {rule} ({a} seeds)"
    parts = [f"{a} to {b} seeds a point"]
    if a <= 1:  # no band beside points of 1 seed: lines() draws a whisker
        lone = ", a whisker at a point whose neighbours have 1" if mark == "band" else ""
        parts.append(f"no {mark} at 1 seed{lone}")
    if seeds.two:
        parts.append(f"at 2 a wide {mark}" + (", small points: each seed" if mark == "band" else ""))
    return f"mean and {rule} ({'; '.join(parts)})"


def finish(fig, styles: Mapping[str, Style] | None = None, note: str | None = None,
           ncol: int | None = None):
    """Lay the figure out with its one legend (``styles``: the labels it names, in order) above
    the panels and a caption line ``note`` below them."""
    fig.tight_layout(pad=0.4, h_pad=0.8, w_pad=0.6)
    if styles:
        handles = [matplotlib.lines.Line2D([], [], markerfacecolor="none", markersize=5, lw=1.3,
                                           label=lab, **st.line_kw()) for lab, st in styles.items()]
        ncol = ncol or min(len(handles), 4)
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=ncol,
                   frameon=False, fontsize=7, handlelength=2.6, columnspacing=1.2)
    if note:
        fig.text(0.5, -0.01, note, ha="center", va="top", fontsize=6.5, color="#444444", wrap=True)
    return fig


# --------------------------------------------------------------------------------------------
# Plot kinds
# --------------------------------------------------------------------------------------------


def seed_count(df: pd.DataFrame, by: Sequence[str], y: str) -> Seeds:
    """The fewest and the most values of ``y`` (NaN is none) of any group of ``df`` by ``by``
    (the seeds behind each drawn mean), and whether some group has exactly 2."""
    if df.empty:
        return Seeds(0, 0)
    count = df.groupby(list(by))[y].count()
    return Seeds(int(count.min()), int(count.max()), bool((count == 2).any()))


def band(values, bounds=PERCENT) -> tuple[float, float, float]:
    """``(mean, low, high)`` of ``values`` over seeds: :func:`hr.stats.interval` within ``bounds``
    (the mean itself for low and high when one seed gives no interval)."""
    iv = stats.interval(values, bounds)
    return (iv.mean, iv.low, iv.high) if iv.known else (iv.mean, iv.mean, iv.mean)


def lines(ax, df: pd.DataFrame, x: str, y: str, by: str, order: Sequence[str],
          styles: Mapping[str, Style], markevery=None, bounds=PERCENT) -> Seeds:
    """One line per label of ``order`` (column ``by``): the mean of ``y`` at each ``x`` and its
    interval as a band (:func:`band`, within ``bounds``) where a mean has
    :data:`MIN_SEEDS_FOR_SPREAD` seeds or more, the seeds as points where it has 2. Every line
    has the same width, with hollow markers of its own shape, so coinciding lines stay visible.
    Returns the fewest and the most seeds behind a point (:class:`Seeds`)."""
    n = seed_count(df[df[by].isin(order)], [by, x], y)
    drawn = [lab for lab in order if (df[by] == lab).any()]
    for k, label in enumerate(drawn):
        sub = df[df[by] == label]
        g = sub.groupby(x)[y]
        mean, count = g.mean(), g.count()
        st = styles[label]
        ax.plot(mean.index, mean.values, lw=LINE_WIDTH, markersize=MARKER_SIZE,
                markerfacecolor="none", markeredgewidth=1.1, zorder=2 + k, markevery=markevery,
                label=label, **st.line_kw())
        spread = (count >= MIN_SEEDS_FOR_SPREAD).to_numpy()
        if spread.any():  # no band into or out of a mean of one seed
            lows_highs = np.array([band(v, bounds)[1:] for _, v in g])
            ax.fill_between(mean.index, lows_highs[:, 0], lows_highs[:, 1], where=spread, color=st.colour,
                            alpha=0.15, lw=0, zorder=1)
            # a mean with spread between two without: a band of no width there, so a whisker
            alone = spread & ~np.r_[False, spread[:-1]] & ~np.r_[spread[1:], False]
            for i in np.flatnonzero(alone):
                ax.errorbar(mean.index[i], mean.iloc[i], yerr=[[mean.iloc[i] - lows_highs[i, 0]],
                            [lows_highs[i, 1] - mean.iloc[i]]], color=st.colour, alpha=0.5, lw=1.0,
                            capsize=2, zorder=1)
        xs = mean.index[::markevery] if isinstance(markevery, numbers.Integral) else mean.index
        seeds = sub[sub[x].isin(xs) & sub[x].isin(count.index[count == 2])]
        if len(seeds):
            ax.scatter(seeds[x], seeds[y], s=7, color=st.colour, alpha=0.6, lw=0, zorder=2 + k)
    return n


def bars(ax, df: pd.DataFrame, x: str, y: str, order: Sequence[str], styles: Mapping[str, Style],
         fmt: str = "{:.1f}", names: Mapping[str, str] | None = None, bounds=PERCENT) -> Seeds:
    """One bar per label of ``order`` (column ``x``): the mean of ``y``, labelled with its value
    (so that a bar at zero is seen); the seeds as black points; the interval (:func:`band`,
    within ``bounds``) as a whisker where a bar has :data:`MIN_SEEDS_FOR_SPREAD` seeds or more;
    ``names`` renames tick labels. Returns the fewest and the most seeds behind a bar
    (:class:`Seeds`)."""
    order = [lab for lab in order if (df[x] == lab).any()]
    n = seed_count(df[df[x].isin(order)], [x], y)
    top = max(float(df[y].max()) if len(df) else 0.0, 1e-9)
    for i, label in enumerate(order):
        vals = df.loc[df[x] == label, y].to_numpy(float)
        mean, low, high = band(vals, bounds)
        st = styles[label]
        ax.bar(i, mean, width=0.7, color=st.colour, alpha=0.85, edgecolor=st.colour, lw=0.8, zorder=2)
        if len(vals) >= MIN_SEEDS_FOR_SPREAD and high > low:
            ax.errorbar(i, mean, yerr=[[mean - low], [high - mean]], color="k", lw=0.8, capsize=2, zorder=4)
        else:
            high = mean
        offsets = np.linspace(-0.15, 0.15, len(vals)) if len(vals) > 1 else np.zeros(1)
        ax.scatter(i + offsets, vals, s=6, color="k", alpha=0.7, lw=0, zorder=5)
        ax.annotate(fmt.format(mean), (i, max(high, float(vals.max()))), xytext=(0, 2),
                    textcoords="offset points", ha="center", va="bottom", fontsize=6.5, zorder=6)
    ax.set_xticks(range(len(order)))
    ax.set_xticklabels([(names or {}).get(lab, lab) for lab in order], rotation=35, ha="right",
                       rotation_mode="anchor", fontsize=6.5)
    ax.set_xlim(-0.6, len(order) - 0.4)
    ax.margins(y=0.12)
    ax.set_ylim(bottom=min(0.0, -0.02 * top))
    ax.grid(axis="x", visible=False)
    return n


# --------------------------------------------------------------------------------------------
# Variants of one sweep (the ablations): one line or bar per *variant* (the ``variant`` column
# of hr.sweep.load_evals), horizon reduction as the reference.
# --------------------------------------------------------------------------------------------


def _panels_by_task(panels: Mapping[str, Sequence[str]], tasks) -> list[tuple[str, str, list[str]]]:
    return [(title if len(tasks) == 1 else f"{title}: {task}", task, list(labels))
            for task in tasks for title, labels in panels.items()]


def _variant_panels(df, panels, tasks, reference):
    """``(fig, axes, cells)``: the panel grid of ``panels`` x ``tasks`` and, per panel, its
    axes (titled), the variants it draws (its own, then the references) and their rows."""
    cells = [(title, task, [*labels, *[r for r in reference if r not in labels]])
             for title, task, labels in _panels_by_task(panels, tasks)]
    fig, axes = panel_grid(len(cells))
    for ax, (title, _, _) in zip(axes, cells):
        ax.set_title(title)
    return fig, axes, [(ax, order, df[(df["task"] == task) & df["variant"].isin(order)])
                       for ax, (_, task, order) in zip(axes, cells)]


def _variant_setup(df, panels, tasks, reference, default_labels, default, family, default_method):
    have = set(df["variant"])
    panels = {t: [v for v in labs if v in have] for t, labs in panels.items()}
    panels = {t: labs for t, labs in panels.items() if labs}
    reference = [v for v in reference if v in have]
    tasks = [t for t in (tasks or list(dict.fromkeys(df["task"]))) if t in set(df["task"])]
    labels = [v for labs in panels.values() for v in labs] + reference
    styles = styles_for(labels, default=default_labels, family=family, default_method=default_method)
    legend = {}
    for lab, st in styles.items():
        name = default if (lab in default_labels and default) else lab
        legend.setdefault(name, st)
    return panels, reference, tasks, styles, legend


def variant_curves(evals: pd.DataFrame, panels: Mapping[str, Sequence[str]], tasks=None, reference=(),
                   default_labels: Sequence[str] = (), default: str | None = None, family: str = STANDARD,
                   value: str = "success", note: str | None = None, default_method: str | None = None):
    """Training curves of variants: one panel per entry of ``panels`` (``{title: [variant
    labels]}``) and task, wrapping at four a row; ``reference`` variants (horizon reduction)
    in every panel. The labels of ``default_labels`` are drawn as the default (one legend entry,
    ``default``) in the style of ``default_method``; methods in their own style, other variants
    in shades of ``family``."""
    df = evals.copy()
    df[value] = 100 * df[value]
    panels, reference, tasks, styles, legend = _variant_setup(df, panels, tasks, reference,
                                                              default_labels, default, family, default_method)
    if not panels or not tasks:
        raise ValueError("variant_curves: no evaluations for the requested variants")
    fig, axes, cells = _variant_panels(df, panels, tasks, reference)
    n = []
    for ax, order, sub in cells:
        n.append(lines(ax, sub, "step", value, "variant", order, styles))
        percent_axis(ax, "success (%)" if ax.get_subplotspec().is_first_col() else "")
        steps_axis(ax)
    return finish(fig, legend, note=_join(spread_note(n), note))


def variant_bars(points: pd.DataFrame, panels: Mapping[str, Sequence[str]], value: str = "success",
                 reference=(), tasks=None, ylabel: str = "success (%)",
                 default_labels: Sequence[str] = (), default: str | None = None, family: str = STANDARD,
                 note: str | None = None, default_method: str | None = None):
    """Success per variant as bars: one panel per entry of ``panels`` (``{title: [variant
    labels]}``) and task, wrapping at four a row; ``reference`` variants added to every panel.
    Bars are labelled under the axis, so the figure has no legend; styles as
    :func:`variant_curves`. ``points``: one row per run with a ``variant`` column."""
    df = points.copy()
    df[value] = 100 * df[value]
    panels, reference, tasks, styles, _ = _variant_setup(df, panels, tasks, reference, default_labels,
                                                         default, family, default_method)
    if not panels or not tasks:
        raise ValueError("variant_bars: no points for the requested variants")
    # the default under its name in a panel: marked as its method's default
    names = {lab: lab if "default" in lab else f"{lab} ({default_method} default)" for lab in default_labels}
    fig, axes, cells = _variant_panels(df, panels, tasks, reference)
    n = []
    for ax, order, sub in cells:
        n.append(bars(ax, sub, "variant", value, order, styles, names=names))
        ax.set_ylabel(ylabel if ax.get_subplotspec().is_first_col() else "")
    # percent: a scale of at least 0 to 10, with room for every whisker and its value label
    highs = [band(g, PERCENT)[2] for _, g in df.groupby(["task", "variant"])[value]]
    top = max([float(df[value].max()), 10.0, *highs])
    for ax in axes:
        ax.set_ylim(-0.02 * top, 1.12 * top)
    return finish(fig, note=_join(spread_note(n, mark="whisker"), note))


def _join(*parts) -> str:
    return "; ".join(p for p in parts if p)
