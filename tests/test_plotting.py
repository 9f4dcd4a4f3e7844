"""The visual language, checked on every figure function of every study, drawn from small
synthetic frames: one colour, marker and line per method across all figures (standard methods
cool, horizon reduction warm, a method's default in the method's style, variants in colours and
markers no method has), one line width, one legend per figure, a pixel size that fits a page, no
colliding tick labels, bars labelled with their value to one decimal (a zero bar is seen), the
interval of hr.stats from 2 seeds."""

from __future__ import annotations

import colorsys
import io

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from hr import methods, plotting
from hr.envs import combination_lock as cl
from hr.studies import data_scaling, flat_ablations, model_size, sharsa_ablations, singletask, toy_horizon

matplotlib.use("Agg")

METHODS = ["fbc", "iql", "crl", "sacbc", "fql", "nsacbc", "hfbc", "hiql", "sharsa", "dsharsa"]
TASKS = ["puzzle-4x5", "cube-octuple"]
SIZES = [1_001_000, 10_010_000, 100_100_000, 1_001_000_000]
STEPS = [1, 5_000, 10_000, 15_000, 20_000]


def _success(rng, n):
    return np.where(rng.random(n) < 0.4, 0.0, rng.uniform(0, 1, n))


def evals_frame(labels, column, seeds, tasks=("puzzle-4x5",), sizes=(1_001_000,), seed=0):
    rng = np.random.default_rng(seed)
    rows = [{"task": t, column: lab, "size": s, "seed": k, "step": step, "method": lab}
            for t in tasks for lab in labels for s in sizes for k in range(seeds) for step in STEPS]
    df = pd.DataFrame(rows)
    df["success"] = _success(rng, len(df))
    if column == "variant":
        df["method"] = "sacbc"
    return df


def points_frame(labels, column, seeds, tasks=("puzzle-4x5",), sizes=(1_001_000,), seed=1):
    df = evals_frame(labels, column, seeds, tasks, sizes, seed)
    return df[df.step == STEPS[-1]].drop(columns="step").reset_index(drop=True)


def toy_frames(seeds):
    rng = np.random.default_rng(2)
    summary, positions = [], []
    one, big, slow, nst = (("1-step DQN", 1, 128, 3e-4, "1step"), ("1-step DQN", 1, 256, 3e-4, "1step"),
                           ("1-step DQN", 1, 128, 1e-4, "1step"), ("n-step DQN", 16, 128, 3e-4, "nstep"))
    one_nstep_data = ("1-step DQN", 1, 128, 3e-4, "nstep")
    for study, variants in (("horizon", [one, nst]), ("ablation", [one, big, slow, nst]),
                            ("dataset", [one, one_nstep_data])):
        for method, n, width, lr, dataset in variants:
            for h in ((64, 256, 1024) if study == "horizon" else (256,)):
                for seed in range(seeds):
                    label = {128: "", 256: " (width 256)"}[width] + (" (lr 0.0001)" if lr == 1e-4 else "")
                    variant = "16-step DQN" if method == "n-step DQN" else f"1-step DQN{label}"
                    summary.append({"study": study, "method": method, "n_step": n, "horizon": h, "seed": seed,
                                    "width": width, "depth": 3, "lr": lr, "tau": 0.005, "dataset": dataset,
                                    "variant": variant, "success": float(rng.choice([0.0, 1.0])),
                                    "td_error": rng.uniform(1e-4, 1e-2), "q_error": rng.uniform(0.01, 2)})
                    if study == "horizon":
                        positions.append(pd.DataFrame({"method": method, "horizon": h, "dataset": dataset,
                                                       "width": width, "lr": lr, "tau": 0.005, "seed": seed,
                                                       "steps_to_goal": np.arange(h - 1, 0, -1),
                                                       "q_error": rng.uniform(0, 1, h - 1)}))
    return pd.DataFrame(summary), pd.concat(positions, ignore_index=True)


def every_figure(seeds: int) -> dict:
    """Every figure function of every study, on synthetic frames with ``seeds`` seeds."""
    plotting.style()
    figs = {}
    summary, positions = toy_frames(seeds)
    figs["toy_env"] = toy_horizon.toy_env(cl.make_lock(512, 0))
    figs["toy_horizon"] = toy_horizon.toy_horizon(summary)
    figs["toy_accumulation"] = toy_horizon.toy_accumulation(positions, summary, [64, 256, 1024])
    figs["toy_abl"] = toy_horizon.toy_abl(summary)
    figs["toy_data_abl"] = toy_horizon.toy_data_abl(summary, 16)

    pts = points_frame(METHODS, "method", seeds, TASKS, SIZES)
    ev = evals_frame(METHODS, "method", seeds, TASKS, SIZES[:2])
    figs["flat_data"] = data_scaling.scaling(pts, [m for m in METHODS if m in methods.FLAT], TASKS)
    figs["hrl_data"] = data_scaling.scaling(pts, METHODS, TASKS)
    figs["teaser"] = data_scaling.teaser(pts, METHODS)
    figs["hrl_main"] = data_scaling.training_curves(ev, METHODS, TASKS)

    flat = ["SAC+BC (default)", "FQL", "10 critics", "weight decay 0.01", "lr 1e-4", "tau 0.001", "batch 1024",
            "5x steps (100K)", "n-SAC+BC", "SHARSA"]
    ev, pts = evals_frame(flat, "variant", seeds), points_frame(flat, "variant", seeds)
    pts.loc[pts.variant == "10 critics", "success"] = 0.0  # a bar at zero
    args = (flat[0], flat[1:8], flat[8:])
    figs["flat_abl"] = flat_ablations.curves(ev, *args)
    figs["flat_abl_bars"] = flat_ablations.bars(pts, *args)

    sizes = ["MLP [128]x3", "MLP [256]x3", "MLP [128]x6", "ResMLP [128]x3", "ResMLP [256]x3",
             "Transformer (256, 8, 32, 2, 64)", "n-SAC+BC", "SHARSA"]
    ev, pts = evals_frame(sizes, "variant", seeds), points_frame(sizes, "variant", seeds)
    counts = pd.DataFrame({"task": "puzzle-4x5", "variant": sizes,
                           "family": ["MLP"] * 3 + ["ResMLP"] * 2 + ["Transformer"] + ["horizon reduction"] * 2,
                           "params": [180_000, 420_000, 350_000, 400_000, 1_100_000, 2_100_000, 200_000, 900_000]})
    ref = sizes[6:]
    figs["size_scaling"] = model_size.size_scaling(pts, counts, tasks=["puzzle-4x5"], reference=ref)
    figs["sacbc_size"] = model_size.sacbc_size(ev, counts, sizes, reference=ref)
    figs["flat_abl_size"] = model_size.flat_abl_size(ev, counts, sizes, reference=ref)
    figs["model_size_bars"] = model_size.bars(pts, counts, sizes, reference=ref)

    labels = [v for g in sharsa_ablations.GROUPS.values() for v in g]
    ev, pts = evals_frame(labels, "variant", seeds), points_frame(labels, "variant", seeds)
    figs["sharsa_abl"] = sharsa_ablations.bars(pts, sharsa_ablations.GROUPS)
    figs["sharsa_abl_curves"] = sharsa_ablations.curves(ev, sharsa_ablations.GROUPS)

    st = data_scaling.StudyConfig(
        tasks=("puzzle-4x5-singletask-task1",), early_step=20_000, eval_interval=5_000,
        variants={"SARSA": {"methods": ["iql"]}, "IQL": {"methods": ["iql"]}, "SAC+BC": {"methods": ["sacbc"]},
                  "n-SAC+BC": {"methods": ["nsacbc"]}, "SHARSA (κ 0.5)": {"methods": ["sharsa"]},
                  "SHARSA (κ 0.7)": {"methods": ["sharsa"]}})
    ev = evals_frame(list(st.variants), "variant", seeds, tasks=st.tasks)
    pts = points_frame(list(st.variants), "variant", seeds, tasks=st.tasks)
    figs["singletask_bars"] = singletask.bars(pts, st)
    figs["singletask_curves"] = singletask.curves(ev, st)
    return figs


NOTEBOOK_FIGURES = {"toy_horizon": ["toy_horizon", "toy_accumulation", "toy_abl", "toy_data_abl"],
                    "data_scaling": ["flat_data", "hrl_data", "teaser", "hrl_main"],
                    "flat_ablations": ["flat_abl", "flat_abl_bars"],
                    "model_size": ["size_scaling", "sacbc_size", "flat_abl_size", "model_size_bars"],
                    "sharsa_ablations": ["sharsa_abl", "sharsa_abl_curves"],
                    "singletask": ["singletask_bars", "singletask_curves"]}


@pytest.fixture(scope="module")
def figures():
    figs = every_figure(seeds=2)
    yield figs
    plt.close("all")


def _png_size(fig) -> tuple[int, int]:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=plotting.DPI, bbox_inches="tight")
    buf.seek(0)
    h, w = plt.imread(buf).shape[:2]
    return w, h


def _legends(fig):
    return list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]


def _drawn_styles(fig) -> dict[str, set]:
    """``{label: {(colour, marker, linestyle)}}`` of a figure's legend entries."""
    out: dict[str, set] = {}
    for leg in _legends(fig):
        for handle, text in zip(leg.legend_handles, leg.get_texts()):
            if isinstance(handle, matplotlib.lines.Line2D):
                out.setdefault(text.get_text(), set()).add(
                    (matplotlib.colors.to_hex(handle.get_color()), handle.get_marker(), handle.get_linestyle()))
    return out


def _drawn_colours(fig) -> dict[str, set]:
    """``{label: {colour}}`` as a reader sees them: legend entries, and bars by their tick label."""
    out: dict[str, set] = {}
    for leg in _legends(fig):
        for handle, text in zip(leg.legend_handles, leg.get_texts()):
            if isinstance(handle, matplotlib.lines.Line2D):
                out.setdefault(text.get_text(), set()).add(matplotlib.colors.to_hex(handle.get_color()))
    for ax in fig.axes:
        rects = [p for p in ax.patches if isinstance(p, matplotlib.patches.Rectangle)]
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        if rects and len(rects) == len(ticks):
            for rect, label in zip(sorted(rects, key=lambda r: r.get_x()), ticks):
                out.setdefault(label, set()).add(matplotlib.colors.to_hex(rect.get_facecolor()))
    return out


def test_the_palette_is_one_mapping_and_keeps_the_families_apart():
    colours = [st.colour for st in plotting.METHOD_STYLES.values()]
    assert len(set(colours)) == len(colours)  # no two methods share a colour
    variant = {c for cols in plotting.VARIANT_COLOURS.values() for c in cols}
    groups = {st.colour for st in plotting.GROUP_STYLES.values()}
    assert not variant & set(colours) and not groups & (set(colours) | variant)
    # a marker never means a method and a variant, nor a variant and a group
    markers = {st.marker for st in plotting.METHOD_STYLES.values()}
    group_markers = {st.marker for st in plotting.GROUP_STYLES.values()}
    assert not set(plotting.VARIANT_MARKERS) & markers and not group_markers & (markers | set(plotting.VARIANT_MARKERS))
    for label in (m.label for m in methods.METHODS.values()):
        assert plotting.method_style(label) is not None, label
    for st in plotting.METHOD_STYLES.values():
        r, g, b = matplotlib.colors.to_rgb(st.colour)
        hue = 360 * colorsys.rgb_to_hsv(r, g, b)[0]
        if st.family == plotting.STANDARD:  # blues and purples
            assert 170 <= hue <= 290 and st.linestyle == "--", st
        else:  # reds and oranges
            assert (hue <= 45 or hue >= 330) and st.linestyle == "-", st


def test_every_method_has_one_colour_across_every_figure(figures):
    seen: dict[str, set] = {}
    for name, fig in figures.items():
        for label, cols in _drawn_colours(fig).items():
            seen.setdefault(label, set()).update(cols)
            st = plotting.method_style(label)
            if st is not None:
                assert cols == {st.colour}, (name, label, cols)
    for label in ("flow BC", "SAC+BC", "SHARSA", "n-SAC+BC", "1-step DQN", "16-step DQN", "SARSA"):
        assert label in seen, label
    for label, cols in seen.items():
        assert len(cols) == 1, (label, cols)
    # the default an ablation is compared with: its method's colour, in every figure
    assert seen["SAC+BC (default)"] == {plotting.METHOD_STYLES["SAC+BC"].colour}
    assert seen[sharsa_ablations.DEFAULT] == {plotting.METHOD_STYLES["SHARSA"].colour}
    assert seen["SARSA (SHARSA default)"] == {plotting.METHOD_STYLES["SHARSA"].colour}
    assert seen["16-step DQN"] == {plotting.METHOD_STYLES["n-step DQN"].colour}
    # any label naming a method (or its default) has that method's colour
    method_colours = {st.colour: m for m, st in plotting.METHOD_STYLES.items()}
    for label, cols in seen.items():
        m = plotting.method_of(label) or ("n-step DQN" if label == "16-step DQN" else None)
        if m is not None:
            assert cols == {plotting.METHOD_STYLES[m].colour}, (label, cols)
        else:  # a variant never wears a method's colour
            assert not cols & set(method_colours), (label, cols)


def test_one_style_per_label_and_one_line_width_in_every_figure(figures):
    seen: dict[str, set] = {}
    for name, fig in figures.items():
        for label, st in _drawn_styles(fig).items():
            seen.setdefault(label, set()).update(st)
        widths = {ln.get_linewidth() for ax in fig.axes for ln in ax.get_lines() if ln.get_label()[:1] != "_"}
        assert len(widths) <= 1, (name, widths)  # no line emphasised by its drawing order
    for label, st in seen.items():
        assert len(st) == 1, (label, st)  # colour, marker and line mean one thing everywhere
        m = plotting.method_of(label)
        if m is not None:
            ms = plotting.METHOD_STYLES[m]
            assert st == {(ms.colour, ms.marker, ms.linestyle)}, (label, st)
    # within a notebook's figures a variant's colour and marker mean that variant alone (a
    # method's mean that method in every notebook)
    for notebook, names in NOTEBOOK_FIGURES.items():
        styles = {}
        for name in names:
            for label, st in _drawn_styles(figures[name]).items():
                for colour, marker, _ in st:
                    styles.setdefault((colour, marker), set()).add(plotting.method_of(label) or label)
        assert all(len(v) == 1 for v in styles.values()), (notebook, styles)


def test_each_figure_fits_a_page_with_one_legend_and_no_colliding_ticks(figures):
    for name, fig in figures.items():
        w, h = _png_size(fig)
        rows = len({round(ax.get_position().y0, 3) for ax in fig.axes if ax.get_visible()})
        assert 400 <= w <= 1100, (name, w)
        if name == "toy_env":  # a drawing of the lock, not panels
            assert h <= 0.75 * w, (name, w, h)
        else:
            assert h <= plotting.DPI * (plotting.ROW_HEIGHT * rows + 1.6), (name, h, rows)
        assert len(_legends(fig)) <= 1, name
        assert all(ax.get_legend() is None for ax in fig.axes), name
        fig.canvas.draw()
        for ax in fig.axes:
            boxes = [t.get_window_extent() for t in ax.get_xticklabels()  # level ones: numbers
                     if t.get_text() and t.get_visible() and t.get_rotation() == 0]
            for a, b in zip(boxes, boxes[1:]):
                assert not a.overlaps(b), (name, [t.get_text() for t in ax.get_xticklabels()])
        assert sum(ax.get_visible() for ax in fig.axes) <= 3 * plotting.PANELS_PER_ROW, name
    # seven ablations wrap at four panels a row: two rows, not seven
    rows = {round(ax.get_position().y0, 3) for ax in figures["flat_abl"].axes if ax.get_visible()}
    assert len(rows) == 2


def test_bars_are_labelled_so_a_zero_bar_is_seen(figures):
    fig = figures["flat_abl_bars"]
    panel = next(ax for ax in fig.axes if ax.get_title() == "10 critics")
    ticks = [t.get_text() for t in panel.get_xticklabels()]
    values = [t.get_text() for t in panel.texts]
    assert ticks[1] == "10 critics" and values[1] == "0.0"
    # no dark stub at a bar's base: the bars are the only patches, and no line sits at y = 0
    assert not [ln for ln in panel.get_lines() if list(ln.get_ydata()) == [0, 0]]
    assert len(values) == len(ticks) == 4


def test_singletask_bars_keep_the_two_families_in_their_own_panels(figures):
    fig = figures["singletask_bars"]
    panels = {ax.get_title(): [t.get_text() for t in ax.get_xticklabels()] for ax in fig.axes if ax.get_visible()}
    assert panels["standard"] == ["SARSA", "IQL", "SAC+BC"]
    assert panels["horizon reduction"] == ["n-SAC+BC", "SHARSA (κ 0.5)", "SHARSA (κ 0.7)"]


def test_transformer_labels_are_explained_where_one_is_drawn(figures):
    for name in ("size_scaling", "flat_abl_size", "model_size_bars"):
        texts = [t.get_text() for t in figures[name].texts]
        assert any("T_l tokens of width T_k" in t for t in texts), name
    # sacbc_size draws the MLP ladder only: no footer about a Transformer it does not have
    assert not any("T_l tokens" in t.get_text() for t in figures["sacbc_size"].texts)


def test_teaser_names_its_task_and_toy_bars_are_linear(figures):
    ax = figures["teaser"].axes[0]
    assert "mean over" in ax.get_ylabel() or ax.get_title()
    for ax in figures["toy_abl"].axes:
        assert ax.get_yscale() == "linear"
    # panels fill their rows: at most one empty cell
    for name, fig in figures.items():
        hidden = sum(not ax.get_visible() for ax in fig.axes)
        assert hidden <= 1 or name == "toy_env", (name, hidden)


def _bands(fig) -> int:
    return sum(isinstance(c, matplotlib.collections.PolyCollection) for ax in fig.axes for c in ax.collections)


def _band_range(fig):
    ys = [p.vertices[:, 1] for ax in fig.axes for c in ax.collections
          if isinstance(c, matplotlib.collections.PolyCollection) for p in c.get_paths()]
    return (min(y.min() for y in ys), max(y.max() for y in ys)) if ys else None


def test_the_interval_of_hr_stats_from_two_seeds_within_the_range(figures):
    two = figures["hrl_main"]
    assert _bands(two) > 0 and any("2 seeds: wide" in t.get_text() for t in two.texts)
    assert any("Student-t" in t.get_text() for t in two.texts)
    for name in ("hrl_main", "flat_data", "flat_abl", "sacbc_size", "singletask_curves"):
        lo, hi = _band_range(figures[name])
        assert 0 <= lo and hi <= 100, (name, lo, hi)
    errbars = [c for ax in figures["flat_abl_bars"].axes for c in ax.containers
               if isinstance(c, matplotlib.container.ErrorbarContainer)]
    assert errbars
    for c in errbars:
        seg = c.lines[2][0].get_segments()[0]
        assert 0 <= seg[:, 1].min() and seg[:, 1].max() <= 100
    one = every_figure(seeds=1)
    try:
        assert _bands(one["hrl_main"]) == 0 and any("1 seed" in t.get_text() for t in one["hrl_main"].texts)
    finally:
        plt.close("all")


def test_short_numbers():
    assert [plotting.short_number(v) for v in (0, 5_000, 12_500, 20_000, 2_500_000, 1e9, 180_000)] == \
        ["0", "5K", "12.5K", "20K", "2.5M", "1B", "180K"]
