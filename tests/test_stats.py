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


def test_a_comparison_on_the_log10_scale_reads_as_a_factor():
    # log10 errors about -1 and -3 (sd 0.0816 a side): a difference of 2, x100; standard error
    # 0.0577, t 34.6 on 6 degrees of freedom: p 3.86e-08, written to 3 digits, not as 0.000
    a, b = [-0.9, -1.0, -1.1, -1.0], [-2.9, -3.0, -3.1, -3.0]
    c = stats.compare(a, b, tie_margin=np.log10(3.0), scale="log10")
    assert c.verdict == "holds" and c.diff == pytest.approx(2.0)
    assert c.says("A", "B") == "A is above B (100x by geometric mean, Welch p 3.86e-08, 4 vs 4 seeds)"
    tie = stats.compare(a, [v + 0.05 for v in a], tie_margin=np.log10(3.0), scale="log10")
    assert tie.verdict == "tie" and tie.says("A", "B").startswith("A and B are equal to within a factor 3 (0.891x")
    with pytest.raises(ValueError, match="scale"):
        stats.compare(a, b, scale="percent")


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


def test_a_method_with_one_seed_does_not_hide_the_band_of_another_with_four():
    """A sweep partway: SHARSA has 4 seeds at each size, SAC+BC 1. SHARSA keeps its band, SAC+BC
    has none, and the caption says 1 to 4 seeds, not '1 seed (no spread)'."""
    sharsa = [10.0, 20.0, 30.0, 40.0]  # mean 25, sd 12.910: t(0.975, 3) 3.1824 x 6.455 = 20.54
    df = pd.DataFrame([{"x": x, "m": "SHARSA", "y": v + x} for x in (1, 2) for v in sharsa]
                      + [{"x": x, "m": "SAC+BC", "y": 5.0} for x in (1, 2)])
    styles = {m: plotting.METHOD_STYLES[m] for m in ("SHARSA", "SAC+BC")}

    def drawn(frame, order=("SHARSA", "SAC+BC")):
        fig, ax = plt.subplots()
        n = plotting.lines(ax, frame, "x", "y", "m", list(order), styles)
        polys = [c for c in ax.collections if isinstance(c, matplotlib.collections.PolyCollection)]
        dots = [c for c in ax.collections if isinstance(c, matplotlib.collections.PathCollection)]
        whiskers = [c for c in ax.containers if isinstance(c, matplotlib.container.ErrorbarContainer)]
        plt.close(fig)
        return n, polys, dots, whiskers

    n, (band,), dots, whiskers = drawn(df)
    assert n == plotting.Seeds(1, 4) and not dots and not whiskers  # no mean has 2 seeds
    ys = band.get_paths()[0].vertices[:, 1]
    assert (ys.min(), ys.max()) == pytest.approx((26 - 20.54, 27 + 20.54), abs=0.01)
    caption = plotting.spread_note([n, plotting.Seeds(4, 4), plotting.Seeds(0, 0)])  # an empty panel: nothing
    assert caption.endswith("(1 to 4 seeds a point; no band at 1 seed, a whisker at a point whose neighbours have 1)")
    # a band stops at a mean of one seed: SHARSA with 4 seeds at x = 1 and 2, 1 seed at x = 3
    _, (band,), _, _ = drawn(pd.concat([df, pd.DataFrame([{"x": 3, "m": "SHARSA", "y": 50.0}])]))
    assert band.get_paths()[0].vertices[:, 0].max() == 2
    # a mean with 4 seeds between two of one seed gets a whisker (a band there has no width);
    # a NaN is no seed: 3 values and a NaN at x = 2 are 3 seeds (no seed points)
    lone = pd.DataFrame([{"x": 1, "m": "SHARSA", "y": 5.0}, {"x": 3, "m": "SHARSA", "y": 9.0}]
                        + [{"x": 2, "m": "SHARSA", "y": v} for v in sharsa])
    n, _, dots, (whisker,) = drawn(lone, ["SHARSA"])
    seg = whisker.lines[2][0].get_segments()[0]
    assert (seg[:, 1].min(), seg[:, 1].max()) == pytest.approx((25 - 20.54, 25 + 20.54), abs=0.01)
    n, _, dots, _ = drawn(pd.concat([lone.iloc[:5], pd.DataFrame([{"x": 2, "m": "SHARSA", "y": np.nan}])]),
                          ["SHARSA"])
    assert n == plotting.Seeds(1, 3) and not dots
    two = plotting.Seeds.of([plotting.Seeds(1, 1), 2])
    assert plotting.spread_note(two).endswith("(1 to 2 seeds a point; no band at 1 seed, a whisker at a point "
                                              "whose neighbours have 1; at 2 a wide band, "
                                              "small points: each seed)")
    assert plotting.spread_note(two, mark="whisker").endswith("no whisker at 1 seed; at 2 a wide whisker)")
    assert plotting.spread_note([plotting.Seeds(3, 4)]).endswith("(3 to 4 seeds a point)")
    assert plotting.spread_note(4).endswith("(4 seeds)") and plotting.spread_note(1) == "1 seed (no spread)"
    # bars: the whisker is each bar's own
    fig, ax = plt.subplots()
    assert plotting.bars(ax, df[df.x == 1], "m", "y", ["SHARSA", "SAC+BC"], styles) == plotting.Seeds(1, 4)
    assert len([c for c in ax.containers if isinstance(c, matplotlib.container.ErrorbarContainer)]) == 1
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# Levelling (hr.stats.levelling), on hand-made curves
# --------------------------------------------------------------------------------------------


def curve(*successes, every=20_000):
    return [(every * (i + 1), s) for i, s in enumerate(successes)]


def test_a_climbing_curve_is_still_climbing():
    # the committed cpu preset's SHARSA seed 0 at 10K, 20K, 30K
    out = stats.levelling(curve(0.027, 0.16, 0.333, every=10_000), 75)
    assert out["verdict"] == "still climbing"
    assert out["last_third_steps"] == [20_000, 30_000] and out["middle_third_steps"] == [10_000]
    # 0.173 apart, beyond q(0.95, 2) sqrt(p (1 - p) / 75) = 1.96 sqrt(2 p (1 - p) / 75) at p = (0.16 + 0.333) / 2
    p = (0.16 + 0.333) / 2
    assert out["allowed_spread"] == pytest.approx(1.96 * math.sqrt(2 * p * (1 - p) / 75), rel=1e-4)
    assert out["spread"] == pytest.approx(0.173) and out["spread"] > out["allowed_spread"]


def test_a_plateau_within_binomial_error_is_levelled_by_hand():
    out = stats.levelling(curve(0.1, 0.4, 0.45, 0.5, 0.44, 0.49), 75)
    assert out["last_third_steps"] == [80_000, 100_000, 120_000]
    assert out["middle_third_steps"] == [40_000, 60_000]
    assert out["verdict"] == "levelled since the middle third", out
    # by hand: last third p = 1.43 / 3, spread 0.06 within q(0.95, 3) sqrt(p (1 - p) / 75) =
    # 3.3145 * 0.05767 = 0.1912;
    # middle third 0.425; pooled (225 and 150 episodes) 171 / 375 = 0.456, so the allowed climb is
    # 1.96 sqrt(0.456 * 0.544 * (1/225 + 1/150)) = 0.1029 > 0.0517
    assert out["last_third_mean"] == pytest.approx(1.43 / 3)
    assert (out["spread"], out["allowed_spread"]) == pytest.approx((0.06, 0.19115), abs=1e-4)
    assert (out["middle_third_mean"], out["climb"]) == pytest.approx((0.425, 0.05167), abs=1e-4)
    assert out["allowed_climb"] == pytest.approx(0.10290, abs=1e-4)
    # a curve that rose into its last third (0.14 -> 0.423, beyond 0.09) and agrees within it
    rose = stats.levelling(curve(0.05, 0.08, 0.2, 0.36, 0.44, 0.47), 75)
    assert rose["verdict"] == "levelled in the last third" and rose["climb"] > rose["allowed_climb"]


def test_spread_and_flat_and_short_curves():
    # 0.3 vs 0.6 at 75 episodes is beyond q(0.95, 3) sqrt(p (1 - p) / 75) ~ 0.19
    # three evaluations in the last third are too few to call a spread past its rise
    assert stats.levelling(curve(0.1, 0.5, 0.6, 0.6, 0.3, 0.6), 75)["verdict"] == "spread beyond binomial error"
    past = stats.levelling(curve(0.0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.55, 0.6, 0.3, 0.6, 0.45, 0.5, every=10_000), 75)
    assert past["verdict"] == stats.PAST_RISE == "past its rise (varies beyond binomial error)"
    # by hand: last third 0.6, 0.3, 0.6, 0.45, 0.5 at 80K-120K (range 0.3 > 3.86 sqrt(0.49 * 0.51 /
    # 75) = 0.223); steps centred -20K .. 20K (sum of squares 1000 in 1K units), cross products
    # -20 * 0.11 - 10 * -0.19 + 0 + 10 * -0.04 + 20 * 0.01 = -0.5, slope -0.0005 per 1K, trend
    # -0.0005 * 40 = -0.02: flat or down
    assert past["last_third_trend"] == pytest.approx(-0.02)
    # rose into the last third, then down through it (0.6, 0.3, 0.62, 0.35, 0.5: trend -0.06)
    rose = stats.levelling(curve(0.0, 0.1, 0.1, 0.1, 0.1, 0.12, 0.1, 0.6, 0.3, 0.62, 0.35, 0.5, every=10_000), 75)
    assert rose["verdict"] == stats.PAST_RISE and rose["last_third_trend"] == pytest.approx(-0.06)
    # the same rise with the last third trending up (0.3, 0.35, 0.6, 0.45, 0.6: +0.28): still climbing
    climbing = stats.levelling(curve(0.0, 0.1, 0.1, 0.1, 0.1, 0.12, 0.1, 0.3, 0.35, 0.6, 0.45, 0.6,
                                     every=10_000), 75)
    assert climbing["verdict"] == "still climbing" and climbing["last_third_trend"] == pytest.approx(0.28)
    # a last third with no trend but rounding's (0.6, 0.3, 0.6, 0.3, 0.6 and 0.5, 0.2, ... give
    # -1e-16 and +7.5e-19 by least squares) is flat either way
    for hi, lo in ((0.6, 0.3), (0.5, 0.2)):
        zigzag = stats.levelling(curve(0.0, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, hi, lo, hi, lo, hi, every=10_000), 75)
        assert zigzag["verdict"] == stats.PAST_RISE and abs(zigzag["last_third_trend"]) < 1e-9
    # two evaluations in the last third, spread and not rising: too few to call it past its rise
    assert stats.levelling(curve(0.1, 0.6, 0.3, every=10_000), 75)["verdict"] == "spread beyond binomial error"
    assert stats.levelling(curve(0.1, 0.2, 0.3, 0.3, 0.4, 0.6), 75)["verdict"] == "still climbing"
    assert stats.levelling(curve(0, 0, 0, 0, 0, 0), 75)["verdict"] == "flat at 0"
    assert stats.levelling(curve(0.1, 0.2), 75)["verdict"] == "too short"
    # two evaluations in the last third that agree cannot tell (the cpu preset's SAC+BC seed 0)
    assert stats.levelling(curve(0.0, 0.053, 0.12, every=10_000), 75)["verdict"] == "too short"
    assert stats.levelling([], 75) == {"verdict": "too short"}


def test_levelling_reads_the_episodes_and_sorts_the_curve():
    c = curve(0.1, 0.4, 0.45, 0.5, 0.44, 0.49)
    # the same curve from 100x the episodes: 0.06 apart is beyond q(0.95, 3) sqrt(p (1 - p) / 7500) = 0.019,
    # and its last third does not rise from first to last (0.49 < 0.5), but three evaluations are
    # too few for a trend to tell a rise from variation: spread, not past its rise
    many = stats.levelling(c, 7500)
    assert many["verdict"] == "spread beyond binomial error"
    assert many["allowed_spread"] == pytest.approx(0.19115 / 10, abs=1e-4)
    assert stats.levelling(list(reversed(c)), 75) == stats.levelling(c, 75)
    assert "last third" in stats.LEVELLING and stats.Z95 == 1.96


def test_the_range_bound_is_the_studentized_ranges_quantile():
    # two evaluations: the two-sample bound 1.96 sqrt 2; more: the studentized range's quantile
    assert stats.range_quantile(2) == pytest.approx(1.96 * math.sqrt(2), abs=1e-3)
    assert [round(stats.range_quantile(k), 2) for k in (3, 4, 5, 6)] == [3.31, 3.63, 3.86, 4.03]


@pytest.mark.parametrize("k", [3, 5])
def test_a_flat_curve_fails_the_levelling_rule_about_5_percent_of_the_time(k):
    """Binomial draws around a flat 40%: the rule's false 'not levelled' rate is near its 5%,
    whatever the number k of evaluations in the last third (a pairwise 1.96 sqrt 2 bound on the
    range would fail 12% of flat curves at k = 3 and 29% at k = 5)."""
    rng = np.random.default_rng(0)
    head = [(s, 0.4) for s in range(1, 2 * k)]  # steps 1 .. 2k - 1: the last third is the k draws
    fails = sum(stats.levelling(head + [(2 * k + i, x / 75) for i, x in enumerate(rng.binomial(75, 0.4, k))],
                                75)["verdict"] not in ("levelled since the middle third", "levelled in the last third")
                for _ in range(4000))
    assert 0.03 < fails / 4000 < 0.075


def test_past_its_rise_passes_varying_plateaus_and_few_rising_curves():
    """Evaluations varying beyond binomial error from checkpoint to checkpoint (each one's true
    rate drawn around the curve with sd 0.08, then 75 binomial episodes), 12 evaluations: most
    plateaus that the range bound refuses are past their rise, and a curve still rising from 0.1
    to 0.5 is rarely called so (it is 'still climbing' when its last-third trend is up)."""
    rng = np.random.default_rng(0)
    steps = [20_000 * (i + 1) for i in range(12)]

    def verdicts(means, n=1000):
        true = np.clip(means + rng.normal(0, 0.08, (n, 12)), 0, 1)
        return [stats.levelling(list(zip(steps, rng.binomial(75, t) / 75)), 75)["verdict"] for t in true]

    flat = verdicts(np.full(12, 0.45))
    rising = verdicts(np.linspace(0.1, 0.5, 12))
    refused = [v for v in flat if v not in ("levelled since the middle third", "levelled in the last third")]
    assert 0.4 < refused.count(stats.PAST_RISE) / len(refused) < 0.65  # about half: those trending down
    assert rising.count(stats.PAST_RISE) / len(rising) < 0.1
    assert rising.count("still climbing") / len(rising) > 0.5


# --------------------------------------------------------------------------------------------
# Scaling with data (hr.stats.scaling): slopes over log10 dataset size, on hand-made points
# --------------------------------------------------------------------------------------------

SIZES = (100_000, 1_000_000, 10_000_000, 100_000_000)  # one decade apart


def lines(slopes, base=0.1, sizes=SIZES):
    """Points of seeds whose success is exactly ``base + slope * decades above the smallest``."""
    return pd.DataFrame([{"size": s, "seed": k, "success": base + b * i} for k, b in enumerate(slopes)
                         for i, s in enumerate(sizes)])


def test_a_rising_method_rises_by_hand():
    sc = stats.scaling(lines([0.08, 0.10, 0.12, 0.10]))
    # slopes exactly 0.08, 0.10, 0.12, 0.10 per decade: mean 0.1, sd sqrt(0.0008 / 3) = 0.016330,
    # t = 0.1 / (0.016330 / 2) = 12.25 on 3 degrees of freedom (p 0.0012), half-width
    # t(0.975, 3) = 3.1824 times 0.0081650 = 0.025984
    assert sc.verdict == "rises" and sc.n == 4 and sc.sizes == SIZES
    assert (sc.slope.mean, sc.slope.std) == pytest.approx((0.1, 0.016330), abs=1e-6)
    assert (sc.slope.low, sc.slope.high) == pytest.approx((0.1 - 0.025984, 0.1 + 0.025984), abs=1e-5)
    assert sc.p == pytest.approx(0.00117, abs=5e-5)
    text = sc.says("SHARSA")
    assert text.startswith("SHARSA rises with data (+10.0 points per decade [+7.4, +12.6], t test p 0.001, "
                           "4 seeds at 4 sizes); ")
    # every size is above the one before it: no plateau within the sizes
    assert sc.plateau == 100_000_000
    assert text.endswith("shown to improve up to the largest size, 100,000,000: no plateau within the sizes run")
    falls = stats.scaling(lines([-0.08, -0.10, -0.12, -0.10], base=0.5))
    assert falls.verdict == "falls" and falls.says("a").startswith("a falls with data (-10.0 points per decade")
    assert falls.plateau == SIZES[0]


def test_flat_and_wide_slopes():
    flat = stats.scaling(lines([0.01, -0.01, 0.0, 0.0], base=0.3))
    # mean 0, sd sqrt(0.0002 / 3) = 0.0081650: half-width 3.1824 * 0.0040825 = 0.0130, within 5 points
    assert flat.verdict == "flat" and flat.p == pytest.approx(1.0)
    assert (flat.slope.low, flat.slope.high) == pytest.approx((-0.012992, 0.012992), abs=1e-5)
    assert flat.says("SAC+BC").startswith("SAC+BC is flat with data to within 5 points per decade (+0.0 points "
                                          "per decade [-1.3, +1.3], t test p 1.000, 4 seeds at 4 sizes); ")
    assert flat.plateau == SIZES[0] and "no larger size is shown above the smallest, 100,000" in flat.says("x")
    # the same slopes judged against a 1-point margin: the interval (+-1.3) is not within it
    assert stats.scaling(lines([0.01, -0.01, 0.0, 0.0], base=0.3), margin=0.01).verdict == "cannot tell"
    # spread slopes: sd 0.18257, half-width 0.2905 per decade
    wide = stats.scaling(lines([0.2, -0.2, 0.1, -0.1], base=0.5))
    assert wide.verdict == "cannot tell" and wide.slope.high == pytest.approx(0.2905, abs=1e-4)
    assert wide.says("x").startswith("cannot tell whether x rises or falls with data (+0.0 points per decade")
    # no spread: the slopes are exact
    assert stats.scaling(lines([0.05] * 4)).verdict == "rises"
    assert stats.scaling(lines([0.0] * 4, base=0.2)).verdict == "flat"


def test_three_seeds_or_two_sizes_cannot_tell():
    three = stats.scaling(lines([0.08, 0.10, 0.12]))
    assert three.verdict == "cannot tell" and three.few and three.p < 0.05  # reported, not claimed
    assert three.says("SHARSA").startswith("cannot tell whether SHARSA rises or falls with data at 3 seeds "
                                           "(+10.0 points per decade [")
    assert "; 4 sizes; a claim needs 4 seeds)" in three.says("SHARSA")
    assert three.plateau is None and three.says("SHARSA").endswith("plateau: cannot tell at 3 seeds")
    two = stats.scaling(lines([0.08, 0.10, 0.12, 0.10], sizes=SIZES[:2]))
    assert two.verdict == "cannot tell" and "4 seeds at 2 sizes; a slope needs 3 sizes" in str(two)
    # 3 sizes in all but seeds 1-3 run at 2 of them (a study part-way): no claim, though the
    # four slopes (0.10 each) would pass the t test
    part = lines([0.10] * 4)
    part = part[(part["seed"] == 0) & (part["size"] <= SIZES[2]) | (part["size"] <= SIZES[1])]
    assert sorted(set(part["size"])) == list(SIZES[:3]) and len(part) == 3 + 3 * 2
    partial = stats.scaling(part)
    assert partial.verdict == "cannot tell" and partial.n == 4
    assert "4 seeds at 3 sizes, 3 of them run at fewer than 3; a slope needs 3 sizes for every seed" in str(partial)
    assert stats.scaling(lines([0.10] * 4, sizes=SIZES[:3])).verdict == "rises"  # every seed at 3 sizes
    one = stats.scaling(pd.DataFrame({"size": 1, "seed": [0], "success": [0.2]}))
    assert one.n == 0 and not one.slope.known and one.says("a").endswith("plateau: one size only")
    # no slope at all: said so, not "+nan points per decade" nor "at 0 seeds"
    assert one.says("a") == ("cannot tell whether a rises or falls with data (no slope: no seed was run at "
                             "two sizes, 1 size in all); plateau: one size only")
    zero = stats.scaling(lines([0.0] * 4, base=0.0))
    assert zero.verdict == "cannot tell" and "every value is 0" in str(zero) and zero.plateau is None


def test_plateau_is_the_smallest_size_no_larger_one_is_shown_above():
    # 10% at 0.1M, then 30% from 1M on (seed offsets 0, +1, -1, 0 points)
    offsets = [0.0, 0.01, -0.01, 0.0]
    pts = pd.DataFrame([{"size": s, "seed": k, "success": (0.1 if s == SIZES[0] else 0.3) + o}
                        for k, o in enumerate(offsets) for s in SIZES])
    sc = stats.scaling(pts)
    assert stats.compare(pts[pts["size"] == SIZES[1]].success, pts[pts["size"] == SIZES[0]].success).verdict == "holds"
    assert sc.plateau == SIZES[1]
    assert sc.plateau_text(lambda s: f"{s / 1e6:g}M") == "plateaus from 1M (no larger size is shown above it)"
    # triples work the same, and a second point at one size and seed is an error
    triples = list(pts[["size", "seed", "success"]].itertuples(index=False, name=None))
    assert stats.scaling(triples).says("a") == sc.says("a")
    with pytest.raises(ValueError, match="two points at size"):
        stats.scaling(pd.concat([pts, pts.iloc[:1]]))


# --------------------------------------------------------------------------------------------
# Extension check (hr.stats.extension_check): the mean of the last k at the budget against the
# mean of the last k after training on
# --------------------------------------------------------------------------------------------


def test_an_extension_that_reads_the_same_did_not_need_the_steps():
    # 240K budget, extended to 320K; the last three up to 240K: 0.1, 0.2, 0.3 (mean 0.2); the
    # last three after it (280K-320K): 0.2 each (260K is neither)
    c = curve(0.1, 0.2, 0.3, 0.0, 0.2, 0.2, 0.2, every=20_000)
    c = [(s + 180_000, v) for s, v in c]
    out = stats.extension_check(c, 240_000, 75)
    assert out["before_steps"] == [200_000, 220_000, 240_000]
    assert out["after_steps"] == [280_000, 300_000, 320_000]
    # by hand: 1.96 sqrt((0.16 + 0.16) / 225) = 1.96 * 0.037712 = 0.07392
    assert (out["before_mean"], out["after_mean"], out["gain"]) == pytest.approx((0.2, 0.2, 0.0))
    assert out["allowed"] == pytest.approx(0.07392, abs=1e-5)
    assert out["verdict"] == "no change beyond evaluation error"


def test_an_extension_rose_only_beyond_both_binomial_error_and_the_spread_between_evaluations():
    # 0.12 -> 0.42: beyond 1.96 sqrt((0.12 * 0.88 + 0.42 * 0.58) / 225) = 1.96 * 0.039395 = 0.07721,
    # and Welch's t on 0.10, 0.12, 0.14 against 0.40, 0.42, 0.44 (sd 0.02 each side): t = 0.3 /
    # sqrt(2 * 0.0004 / 3) = 18.37 on 4 degrees of freedom, p = 5.1e-5
    c = [(200_000, 0.10), (220_000, 0.12), (240_000, 0.14), (280_000, 0.40), (300_000, 0.42), (320_000, 0.44)]
    out = stats.extension_check(c, 240_000, 75)
    assert out["gain"] == pytest.approx(0.3) and out["allowed"] == pytest.approx(0.07721, abs=1e-5)
    assert out["welch_p"] == pytest.approx(5.1e-5, rel=0.02)
    assert out["verdict"] == "rose"
    fell = stats.extension_check([(s, 0.54 - v) for s, v in c], 240_000, 75)
    assert fell["verdict"] == "fell"
    # 0.2 -> 0.4 is beyond the binomial error (1.96 sqrt((0.16 + 0.24) / 225) = 0.08264), but the
    # evaluations before spread 0.1, 0.2, 0.3: Welch's t = 0.2 / sqrt(0.01 / 3) = 3.46 on 2 degrees
    # of freedom, p = 0.074, so the rise is not shown
    wide = stats.extension_check([(200_000, 0.1), (220_000, 0.2), (240_000, 0.3), (280_000, 0.4), (300_000, 0.4),
                                  (320_000, 0.4)], 240_000, 75)
    assert wide["gain"] == pytest.approx(0.2) and wide["allowed"] == pytest.approx(0.08264, abs=1e-5)
    assert wide["welch_p"] == pytest.approx(0.074, abs=0.001)
    assert wide["verdict"] == stats.NO_CHANGE == "no change beyond evaluation error"
    # no spread on either side: the binomial error alone decides
    flat = stats.extension_check([(s, 0.2 if s <= 240_000 else 0.4) for s, _ in c], 240_000, 75)
    assert math.isnan(flat["welch_p"]) and flat["verdict"] == "rose"
    assert stats.extension_check(c[:5], 240_000, 75)["verdict"] == "too short"
    assert stats.extension_check(c[2:], 240_000, 75)["verdict"] == "too short"  # one evaluation before
    assert out["verdict"] in stats.EXTENSION_VERDICTS
    with pytest.raises(ValueError, match="k must be >= 2"):
        stats.extension_check(c, 240_000, 75, k=1)
