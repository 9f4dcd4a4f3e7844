"""The one interval and the one claim rule (hr.stats), and that the tables, the figures' bands
and the readings print the same interval for the same seeds (fixtures of 2, 3 and 5 seeds)."""

import math

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from hr import plotting, readings, stats, tables

matplotlib.use("Agg")

# t quantiles at 97.5% (tables of Student's t): 1, 2 and 4 degrees of freedom
T975 = {2: 12.7062, 3: 4.3027, 5: 2.7764}


def test_interval_is_the_student_t_interval_clipped_to_the_range():
    v = [0.30, 0.40, 0.50]
    iv = stats.interval(v)
    half = T975[3] * 0.1 / math.sqrt(3)  # sd 0.1
    assert (iv.mean, iv.n) == (pytest.approx(0.4), 3)
    assert (iv.low, iv.high) == pytest.approx((0.4 - half, 0.4 + half), abs=1e-4)
    # 3 seeds: the t interval is 4.30 / 1.96 = 2.2x the normal one
    assert (iv.high - iv.low) / (2 * 1.96 * 0.1 / math.sqrt(3)) == pytest.approx(2.195, abs=1e-3)
    # clipped: the SHARSA (κ 0.7) seeds of singletask would reach past 100%
    wide = stats.interval([0.333, 0.8, 0.933])
    assert wide.high == 1.0 and wide.low == 0.0
    assert stats.interval([0.0, 0.013, 0.0]).low == 0.0


def test_interval_of_one_seed_is_unknown_and_of_equal_seeds_a_point():
    one = stats.interval([0.2, float("nan")])
    assert one.n == 1 and not one.known and one.text() == "[n/a]"
    same = stats.interval([0.2, 0.2, 0.2])
    assert same.low == same.high == same.mean == pytest.approx(0.2)
    with pytest.raises(ValueError):
        stats.interval([])


def test_claims_need_four_seeds_per_side_whatever_the_gap():
    c = stats.compare([0.9, 0.95, 1.0], [0.0, 0.05, 0.0])
    assert c.verdict == "cannot tell" and c.few and c.p < 0.05  # the test is reported, not claimed
    assert c.says("A", "B").startswith("cannot tell A from B at 3 vs 3 seeds (+93.3 points; Welch p ")
    assert c.says("A", "B").endswith("a claim needs 4 seeds per side)")
    four = stats.compare([0.9, 0.95, 1.0, 0.9], [0.0, 0.05, 0.0, 0.1])
    assert four.verdict == "holds" and four.says("A", "B").startswith("A is above B (+90.0 points, Welch p 0.000")
    assert stats.compare([0.0, 0.05, 0.0, 0.1], [0.9, 0.95, 1.0, 0.9]).verdict == "reversed"


def test_welch_decides_at_five_percent():
    # the README's singletask claim, with a fourth seed each: Welch p 0.055, not below 5%
    a, b = [0.333, 0.8, 0.933, 0.9], [0.333, 0.267, 0.4, 0.3]
    c = stats.compare(a, b)
    assert c.p == pytest.approx(0.0547, abs=1e-3) and c.verdict == "cannot tell"
    assert stats.compare([0.333, 0.8, 0.933], [0.333, 0.267, 0.4]).p == pytest.approx(0.186, abs=1e-3)


def test_tie_and_all_zero():
    tie = stats.compare([0.30, 0.31, 0.32, 0.31], [0.31, 0.30, 0.31, 0.32])
    assert tie.verdict == "tie" and -0.05 <= tie.low < tie.high <= 0.05
    assert stats.compare([0.30, 0.31, 0.32, 0.31], [0.31, 0.30, 0.31, 0.32], tie_margin=0.001).verdict == "cannot tell"
    zero = stats.compare([0.0] * 5, [0.0] * 5)
    assert zero.verdict == "cannot tell" and "every value is 0" in str(zero)
    exact = stats.compare([0.2] * 4, [0.1] * 4)  # no spread on either side: the means are exact
    assert exact.verdict == "holds"


def _fixture(seeds: int) -> pd.DataFrame:
    rng = np.random.default_rng(seeds)
    rows = [{"task": "t", "method": m, "size": 1, "seed": k, "success": float(v)}
            for m, loc in (("sharsa", 0.8), ("sacbc", 0.1))
            for k, v in enumerate(np.clip(rng.normal(loc, 0.2, seeds), 0, 1))]
    return pd.DataFrame(rows)


@pytest.mark.parametrize("seeds", [2, 3, 5])
def test_tables_bands_and_readings_print_one_interval(seeds):
    pts = _fixture(seeds)
    sh = pts[pts.method == "sharsa"].success.to_numpy()
    iv = stats.interval(sh)
    # the table's cell
    means, errs = tables.results_table(tables.seed_stats(pts))
    cell = tables.format_cells(means, errs).loc[("t", 1), "sharsa"]
    assert cell.endswith(iv.text()) and iv.text() != "[n/a]"
    # the reading's number
    assert readings.describe("SHARSA", sh) == f"SHARSA {100 * iv.mean:.1f}% {iv.text()} ({seeds} seeds)"
    # the figure's band (percent) and whisker
    fig, ax = plt.subplots()
    df = pts.assign(success=100 * pts.success, x=1)
    plotting.lines(ax, pd.concat([df, df.assign(x=2)]), "x", "success", "method", ["sharsa"],
                   {"sharsa": plotting.METHOD_STYLES["SHARSA"]})
    band = [c for c in ax.collections if isinstance(c, matplotlib.collections.PolyCollection)]
    ys = band[0].get_paths()[0].vertices[:, 1]
    assert (ys.min(), ys.max()) == pytest.approx((100 * iv.low, 100 * iv.high))
    fig2, ax2 = plt.subplots()
    plotting.bars(ax2, df, "method", "success", ["sharsa"], {"sharsa": plotting.METHOD_STYLES["SHARSA"]})
    (bar,) = [c for c in ax2.containers if isinstance(c, matplotlib.container.ErrorbarContainer)]
    seg = bar.lines[2][0].get_segments()[0]
    assert (seg[:, 1].min(), seg[:, 1].max()) == pytest.approx((100 * iv.low, 100 * iv.high))
    assert 0 <= seg[:, 1].min() and seg[:, 1].max() <= 100
    plt.close("all")
    # and the CSV keeps the same numbers
    long = tables.long_form(means, errs)
    row = long[long.method == "sharsa"].iloc[0]
    assert (row["low"], row["high"], row["n"]) == pytest.approx((iv.low, iv.high, seeds))


def test_no_band_leaves_the_success_range():
    fig, ax = plt.subplots()
    df = pd.DataFrame({"x": [1, 1, 1, 2, 2, 2], "m": "a", "y": [0.0, 0.0, 50.0, 100.0, 100.0, 40.0]})
    plotting.lines(ax, df, "x", "y", "m", ["a"], {"a": plotting.METHOD_STYLES["SHARSA"]})
    ys = np.concatenate([p.vertices[:, 1] for c in ax.collections for p in c.get_paths()])
    assert ys.min() >= 0 and ys.max() <= 100
    plt.close(fig)
