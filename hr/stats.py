"""The workbook's statistics of per-seed results: one interval and one claim rule, used by the
tables (:mod:`hr.tables`), the figures' bands and whiskers (:mod:`hr.plotting`) and the readings
(:mod:`hr.readings`) alike. Both are scipy.stats' (docs/evaluation.md says why these):

- **The interval** of a mean over seeds (:func:`interval`) is Student's t 95% interval,
  ``mean ± t(0.975, n - 1) * sd / sqrt(n)``, clipped to the values' range (``[0, 1]`` for a
  success rate, :data:`UNIT`). It widens as seeds get few (the t quantile is 12.7 at 2 seeds,
  4.30 at 3, 2.78 at 5), so 2 or 3 seeds give the wide interval they deserve; one seed has none.
- **The claim rule** (:func:`compare`): "``a`` is above ``b``" *holds* only with at least
  :data:`MIN_SEEDS` seeds on each side (the paper's count) and Welch's t test (unequal
  variances) rejecting equal means at :data:`ALPHA` (two-sided), ``a``'s mean the larger;
  *reversed* the same way round; a *tie* when, with as many seeds, the 95% Welch interval of
  the difference lies within ``± tie_margin``; otherwise *cannot tell*, and with fewer seeds
  always "cannot tell at N vs M seeds".
- **Scaling with data** (:func:`scaling`): each seed's least-squares slope of success on
  log10(dataset size), their mean's interval (the one interval, unbounded) and a verdict by the
  claim rule's standard: *rises* / *falls* only with :data:`MIN_SEEDS` seeds, :data:`MIN_SIZES`
  sizes and a one-sample t test at :data:`ALPHA`; *flat* within ``± SLOPE_MARGIN`` per decade;
  and where it plateaus (the smallest size no larger size is shown above).
- **Levelling** (:func:`levelling`, the criterion in :data:`LEVELLING`): whether one run's
  learning curve has levelled off, its last third's evaluations agreeing within their binomial
  95% error (:data:`Z95`), or is past its rise (varying beyond that error, with no upward trend
  through its last third); a rule on one curve, not on seeds.

Nothing here knows a study, a table or a figure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.stats

__all__ = ["LEVEL", "ALPHA", "MIN_SEEDS", "TIE_MARGIN", "UNIT", "VERDICTS", "Interval", "interval",
           "seed_intervals", "Comparison", "compare", "compare_stats", "welch", "values", "INTERVAL_RULE",
           "CLAIM_RULE", "SLOPE_MARGIN", "MIN_SIZES", "SLOPE_VERDICTS", "SLOPE_RULE",
           "Scaling", "scaling", "one_sample", "Z95", "LEVELLING", "levelling", "range_quantile", "PAST_RISE",
           "PAST_RISE_EVALS", "LEVELLED", "EXTENSION", "EXTENSION_VERDICTS", "NO_CHANGE",
           "extension_check",
           "least_squares_slope", "seed_slopes"]

LEVEL = 0.95  # the interval's coverage
ALPHA = 0.05  # the claim test's level
MIN_SEEDS = 4  # per side, for any claim (the paper's seed count)
TIE_MARGIN = 0.05  # success rates: 5 points
UNIT = (0.0, 1.0)  # the range of a success rate: intervals are clipped to it
VERDICTS = ("holds", "reversed", "tie", "cannot tell")
INTERVAL_RULE = "95% Student-t interval of the mean over seeds, clipped to [0, 100]%"
CLAIM_RULE = (f"a difference is claimed only with at least {MIN_SEEDS} seeds per side and Welch's t test "
              f"at {ALPHA:.0%} (two-sided)")


def values(x) -> np.ndarray:
    """The per-seed values of ``x`` (a sequence or one number) as floats, NaNs dropped."""
    v = np.asarray([x] if np.isscalar(x) else list(x), float)
    return v[~np.isnan(v)]


@dataclass(frozen=True)
class Interval:
    """A mean over ``n`` seeds, its standard deviation (ddof 1; NaN for one seed) and its
    interval ``[low, high]`` (NaN for one seed: no spread is known)."""

    mean: float
    std: float
    n: int
    low: float
    high: float

    @property
    def known(self) -> bool:
        return not math.isnan(self.low)

    def text(self, scale: float = 100.0, digits: int = 1) -> str:
        """``'[22.1, 41.9]'`` (in percent by default), ``'[n/a]'`` for one seed."""
        if not self.known:
            return "[n/a]"
        return f"[{self.low * scale:.{digits}f}, {self.high * scale:.{digits}f}]"


def interval(x, bounds: tuple[float, float] = UNIT, level: float = LEVEL) -> Interval:
    """The mean of ``x`` over seeds and its Student-t interval (module docstring), clipped to
    ``bounds``; NaN bounds for fewer than 2 values, a point interval when every value is equal."""
    v = values(x)
    if len(v) == 0:
        raise ValueError("interval: no values")
    mean = float(v.mean())
    if len(v) < 2:
        return Interval(mean, float("nan"), 1, float("nan"), float("nan"))
    std = float(v.std(ddof=1)) if np.ptp(v) > 0 else 0.0  # equal values: exactly no spread
    if std == 0:
        low = high = mean
    else:
        low, high = scipy.stats.t.interval(level, len(v) - 1, loc=mean, scale=std / math.sqrt(len(v)))
    lo, hi = bounds
    return Interval(mean, std, len(v), float(np.clip(low, lo, hi)), float(np.clip(high, lo, hi)))


def seed_intervals(points: pd.DataFrame, by: Sequence[str], value: str = "success",
                   bounds: tuple[float, float] = UNIT) -> pd.DataFrame:
    """One row per group of ``points`` by ``by``: ``mean, std, n, low, high`` (:func:`interval`)."""
    rows = []
    for key, g in points.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        iv = interval(g[value], bounds)
        rows.append({**dict(zip(by, key)), "mean": iv.mean, "std": iv.std, "n": iv.n, "low": iv.low,
                     "high": iv.high})
    return pd.DataFrame(rows, columns=[*by, "mean", "std", "n", "low", "high"])


@dataclass(frozen=True)
class Comparison:
    """The claim "``a`` is above ``b``" judged (:func:`compare`): ``verdict`` (one of
    :data:`VERDICTS`), the difference of means, its 95% Welch interval and ``p`` (NaN when there
    is none), the seed counts and why."""

    verdict: str
    diff: float
    low: float
    high: float
    p: float
    n_a: int
    n_b: int
    reason: str
    margin: float = TIE_MARGIN
    scale: str = "points"

    def says(self, a: str, b: str) -> str:
        """The verdict as a sentence about ``a`` and ``b``: ``'SHARSA is above SAC+BC (+12.0
        points, Welch p 0.003, 4 vs 4 seeds)'``, ``'cannot tell SHARSA from SAC+BC at 3 vs 3
        seeds (+12.0 points; a claim needs 4 per side)'``; on the ``"log10"`` scale the
        difference reads as a factor (``'100x by geometric mean'``)."""
        within = (f"{100 * self.margin:.0f} points" if self.scale == "points"
                  else f"a factor {10 ** self.margin:.3g}")
        what = {"holds": f"{a} is above {b}", "reversed": f"{a} is below {b}",
                "tie": f"{a} and {b} are equal to within {within}",
                "cannot tell": f"cannot tell {a} from {b}"}[self.verdict]
        if self.verdict == "cannot tell" and self.few:
            what += f" at {self.n_a} vs {self.n_b} seeds"
        return f"{what} ({self.detail()})"

    @property
    def few(self) -> bool:
        return min(self.n_a, self.n_b) < MIN_SEEDS

    def detail(self) -> str:
        if self.scale == "points":
            diff, p_format = f"{100 * self.diff:+.1f} points", ".3f"
        else:
            diff, p_format = f"{10 ** self.diff:.3g}x by geometric mean", ".3g"
        if self.reason:
            return f"{diff}; {self.reason}"
        p = "" if math.isnan(self.p) else f", Welch p {self.p:{p_format}}"
        return f"{diff}{p}, {self.n_a} vs {self.n_b} seeds"

    def __str__(self) -> str:
        return f"{self.verdict} ({self.detail()})"


def welch(mean_a: float, std_a: float, n_a: int, mean_b: float, std_b: float, n_b: int) -> tuple[float, float, float]:
    """``(low, high, p)``: the 95% Welch interval of ``mean_a - mean_b`` and Welch's two-sided p
    (scipy.stats); NaN where a side has one seed or neither side has any spread."""
    nan = float("nan")
    va, vb = std_a ** 2 / n_a, std_b ** 2 / n_b
    if min(n_a, n_b) < 2 or va + vb == 0:
        return nan, nan, nan
    res = scipy.stats.ttest_ind_from_stats(mean_a, std_a, n_a, mean_b, std_b, n_b, equal_var=False)
    dof = (va + vb) ** 2 / (va ** 2 / (n_a - 1) + vb ** 2 / (n_b - 1))
    half = float(scipy.stats.t.ppf(1 - ALPHA / 2, dof)) * math.sqrt(va + vb)
    diff = mean_a - mean_b
    return float(diff - half), float(diff + half), float(res.pvalue)


def compare_stats(mean_a: float, std_a: float, n_a: int, mean_b: float, std_b: float, n_b: int,
                  tie_margin: float = TIE_MARGIN, scale: str = "points") -> Comparison:
    """Judge "``a`` is above ``b``" from each side's mean, standard deviation and seed count
    (the claim rule of the module docstring; Welch's test from scipy.stats). ``scale`` says
    how the values read: ``"points"`` (success rates) or ``"log10"`` (log10 of a positive
    quantity, whose difference is a factor)."""
    if tie_margin < 0:
        raise ValueError(f"tie_margin must be >= 0, got {tie_margin}")
    if scale not in ("points", "log10"):
        raise ValueError(f"scale must be 'points' or 'log10', got {scale!r}")
    if n_a < 1 or n_b < 1:
        raise ValueError(f"compare: a side has no values (a: {n_a}, b: {n_b})")
    diff, nan = float(mean_a - mean_b), float("nan")

    def out(verdict, low=nan, high=nan, p=nan, reason=""):
        return Comparison(verdict, diff, float(low), float(high), float(p), n_a, n_b, reason, tie_margin, scale)

    if mean_a == 0 and mean_b == 0:
        return out("cannot tell", reason="every value is 0")
    low, high, p = welch(mean_a, std_a, n_a, mean_b, std_b, n_b)
    if min(n_a, n_b) < MIN_SEEDS:  # the test is reported, never claimed
        test = "" if math.isnan(p) else f"Welch p {p:.3f}, "
        return out("cannot tell", low, high, p, reason=f"{test}a claim needs {MIN_SEEDS} seeds per side")
    if std_a == 0 and std_b == 0:  # no spread on either side: the means are exact
        return out("holds" if diff > 0 else "reversed" if diff < 0 else "tie", diff, diff, float(diff == 0))
    if p < ALPHA:
        return out("holds" if diff > 0 else "reversed", low, high, p)
    if -tie_margin <= low and high <= tie_margin:
        return out("tie", low, high, p)
    return out("cannot tell", low, high, p)


def compare(a, b, tie_margin: float = TIE_MARGIN, scale: str = "points") -> Comparison:
    """Judge "``a`` is above ``b``" from their per-seed values (:func:`compare_stats`)."""
    a, b = values(a), values(b)
    if len(a) == 0 or len(b) == 0:
        raise ValueError(f"compare: a side has no values (a: {len(a)}, b: {len(b)})")
    sd = lambda v: float(v.std(ddof=1)) if len(v) > 1 and np.ptp(v) > 0 else 0.0  # noqa: E731
    return compare_stats(float(a.mean()), sd(a), len(a), float(b.mean()), sd(b), len(b), tie_margin, scale)


def count(n: int, noun: str) -> str:
    """``'1 seed'``, ``'3 seeds'``: a count and its noun, plural unless it is 1."""
    return f"{n} {noun}{'s' * (n != 1)}"

# --------------------------------------------------------------------------------------------
# Scaling with data: the slope of success over log10 dataset size, judged by the claim rule.
# --------------------------------------------------------------------------------------------

SLOPE_MARGIN = 0.05  # success per decade of data: 5 points per decade is "flat"
MIN_SIZES = 3  # dataset sizes for any verdict on a slope
SLOPE_VERDICTS = ("rises", "falls", "flat", "cannot tell")
SLOPE_RULE = (f"slope: each seed's least-squares slope of success on log10(dataset size), in points per "
              f"decade; 'rises' / 'falls' only with at least {MIN_SEEDS} seeds, each run at {MIN_SIZES} sizes "
              f"or more, and a one-sample t test of the seed slopes rejecting 0 at {ALPHA:.0%} (two-sided), 'flat' "
              f"when the mean slope's 95% Student-t interval lies within ±{100 * SLOPE_MARGIN:.0f} points per "
              f"decade; plateau: the smallest size that no larger size is shown to be above (Welch, as "
              f"above)")


def _size(s) -> str:
    return f"{int(s):,}" if float(s).is_integer() else f"{s:g}"


@dataclass(frozen=True)
class Scaling:
    """How one method's success on one task moves with dataset size (:func:`scaling`).

    ``verdict`` is one of :data:`SLOPE_VERDICTS`; ``slope`` the mean over seeds of each seed's
    slope (success per decade of data, a success rate: 0.1 is 10 points per decade) with its
    Student-t interval, unclipped; ``p`` the one-sample t test's two-sided p (NaN when there is
    none); ``sizes`` the dataset sizes run; ``plateau`` the size it plateaus from (None when
    unknown) and ``plateau_reason`` why it is unknown; ``reason`` why the verdict is what it is
    when that is not the test itself."""

    verdict: str
    slope: Interval
    p: float
    sizes: tuple
    reason: str
    plateau: float | None
    plateau_reason: str
    margin: float = SLOPE_MARGIN

    @property
    def n(self) -> int:
        return self.slope.n

    @property
    def few(self) -> bool:
        return self.n < MIN_SEEDS

    def detail(self) -> str:
        iv = self.slope
        if iv.n == 0:  # a slope needs a seed run at two sizes
            k = len(self.sizes)
            return f"no slope: no seed was run at two sizes, {count(k, 'size')} in all"
        pts = lambda x: f"{round(100 * x, 1) + 0.0:+.1f}"  # noqa: E731 (no '-0.0')
        text = f"{pts(iv.mean)} points per decade"
        if iv.known:
            text += f" [{pts(iv.low)}, {pts(iv.high)}]"
        counts = f"{count(iv.n, 'seed')} at {count(len(self.sizes), 'size')}"
        p = "" if math.isnan(self.p) else f", t test p {self.p:.3f}"
        if self.reason:
            return f"{text}{p}; {self.reason}"
        return f"{text}{p}, {counts}"

    def plateau_text(self, size_text=_size) -> str:
        """Where it plateaus, as a clause: ``'plateaus from 1M (no larger size is shown above
        it)'``, ``'shown to improve up to the largest size, 1B: no plateau within the sizes'``,
        ``'plateau: cannot tell at 3 seeds'``."""
        if self.plateau is None:
            return f"plateau: {self.plateau_reason}"
        if len(self.sizes) > 1 and self.plateau == self.sizes[-1]:
            return (f"shown to improve up to the largest size, {size_text(self.plateau)}: no plateau "
                    f"within the sizes run")
        if self.plateau == self.sizes[0]:
            return f"no larger size is shown above the smallest, {size_text(self.plateau)}"
        return f"plateaus from {size_text(self.plateau)} (no larger size is shown above it)"

    def says(self, label: str, size_text=_size) -> str:
        """The verdict and the plateau as a sentence about ``label``: ``'SHARSA rises with data
        (+10.0 points per decade [+6.1, +13.9], t test p 0.004, 4 seeds at 4 sizes); plateaus
        from 1M (no larger size is shown above it)'``; ``size_text`` writes a size (default
        ``'1,000,000'``)."""
        what = {"rises": f"{label} rises with data", "falls": f"{label} falls with data",
                "flat": f"{label} is flat with data to within {100 * self.margin:.0f} points per decade",
                "cannot tell": f"cannot tell whether {label} rises or falls with data"}[self.verdict]
        if self.verdict == "cannot tell" and self.few and self.n:
            what += f" at {count(self.n, 'seed')}"
        return f"{what} ({self.detail()}); {self.plateau_text(size_text)}"

    def __str__(self) -> str:
        return f"{self.verdict} ({self.detail()})"


def seed_slopes(points: pd.DataFrame, value: str) -> tuple[np.ndarray, tuple, tuple]:
    """Each seed's least-squares slope of ``value`` on log10(size), rounded to 1e-12 (seeds with
    fewer than two sizes have none), the sizes of the points, and how many sizes each slope
    spans."""
    if points.duplicated(["size", "seed"]).any():
        row = points[points.duplicated(["size", "seed"])].iloc[0]
        raise ValueError(f"scaling: two points at size {row['size']}, seed {row['seed']} (one method and task only)")
    slopes, spans = [], []
    for _, g in points.groupby("seed", sort=True):
        x, y = np.log10(g["size"].to_numpy(float)), g[value].to_numpy(float)
        keep = ~np.isnan(y)
        x, y = x[keep], y[keep]
        if len(np.unique(x)) < 2:
            continue
        slopes.append(least_squares_slope(x, y))
        spans.append(len(np.unique(x)))
    return np.asarray(slopes, float), tuple(sorted(set(points["size"].tolist()))), tuple(spans)


def least_squares_slope(x, y) -> float:
    """The least-squares slope of ``y`` on ``x``, rounded to 1e-12 (what floating point leaves
    below that is noise, not a slope); 0 when ``x`` does not vary."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx = x - x.mean()
    sxx = float(np.sum(dx * dx))
    return round(float(np.sum(dx * (y - y.mean()))) / sxx, 12) + 0.0 if sxx > 0 else 0.0


def one_sample(x, margin: float, bounds: tuple[float, float] = (-math.inf, math.inf)) -> tuple[str, Interval, float]:
    """Judge the mean of per-seed values ``x`` against 0: ``(verdict, interval, p)``, the
    interval :func:`interval`'s (clipped to ``bounds``) and ``p`` the one-sample t test's
    (scipy.stats; NaN without spread). The verdict: "cannot tell" with fewer than
    :data:`MIN_SEEDS` values (the test is reported, never claimed); equal values with no spread:
    their sign, exactly ("above", "below", "within" at 0); "above" / "below" when the test
    rejects a zero mean at :data:`ALPHA`; "within" when the interval lies within ``± margin``;
    else "cannot tell". The slope of :func:`scaling` and a study's paired gains use it."""
    v = values(x)
    iv = interval(v, bounds=bounds)
    p = float(scipy.stats.ttest_1samp(v, 0.0).pvalue) if iv.n >= 2 and iv.std > 0 else float("nan")
    if iv.n < MIN_SEEDS:
        return "cannot tell", iv, p
    if iv.std == 0:  # equal values: the mean is exact
        return ("above" if iv.mean > 0 else "below" if iv.mean < 0 else "within"), iv, p
    if p < ALPHA:
        return ("above" if iv.mean > 0 else "below"), iv, p
    if -margin <= iv.low and iv.high <= margin:
        return "within", iv, p
    return "cannot tell", iv, p


def scaling(points, value: str = "success", margin: float = SLOPE_MARGIN) -> Scaling:
    """Whether success rises with dataset size, for one method on one task (:data:`SLOPE_RULE`).

    ``points``: one row per run, a frame with columns ``size``, ``seed`` and ``value`` (or
    ``(size, seed, value)`` triples). Each seed's slope is the least-squares slope of its
    values on log10(size) (a seed run at fewer than two sizes has none); the mean slope's
    interval is :func:`interval`'s, unbounded. The verdict: with fewer than :data:`MIN_SEEDS`
    seed slopes always "cannot tell at N seeds" (the test is reported, never claimed); with
    fewer than :data:`MIN_SIZES` sizes, or a seed whose slope spans fewer, "cannot tell" (a
    two-point slope cannot show a trend);
    every value 0, "cannot tell" (it never started); else *rises* / *falls* when the one-sample
    t test (scipy.stats) of the seed slopes rejects a zero mean at :data:`ALPHA` (two-sided),
    the sign of the mean deciding (equal slopes with no spread: their sign, exactly); *flat*
    when the interval lies within ``± margin`` per decade; otherwise *cannot tell*.

    **Where it plateaus** (``plateau``): with sizes ``s_1 < ... < s_k``, the smallest ``s_i``
    such that no larger size is above it by the claim rule (:func:`compare` of the values at
    each ``s_j``, ``j > i``, against those at ``s_i`` is not "holds"). So the plateau is where
    improvement stops being *shown*, not where it is shown to stop: ``s_1`` when no size is
    shown above the smallest, ``s_k`` when the largest is above the one before it (no plateau
    within the sizes run). None, with the reason, when some size has fewer than
    :data:`MIN_SEEDS` seeds ("cannot tell at N seeds"), only one size was run, or every value
    is 0."""
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
    if not isinstance(points, pd.DataFrame):
        points = pd.DataFrame(list(points), columns=["size", "seed", value])
    points = points[points[value].notna()]
    if points.empty:
        raise ValueError("scaling: no points")
    slopes, sizes, spans = seed_slopes(points, value)
    nan = float("nan")
    judged, iv, p = one_sample(slopes, margin) if len(slopes) else ("cannot tell", Interval(nan, nan, 0, nan, nan), nan)
    at = {s: values(points.loc[points["size"] == s, value]) for s in sizes}
    fewest = min(len(v) for v in at.values())
    zero = not points[value].any()

    if zero:
        plateau, plateau_reason = None, "none (every value is 0)"
    elif len(sizes) < 2:
        plateau, plateau_reason = None, "one size only"
    elif fewest < MIN_SEEDS:
        plateau, plateau_reason = None, f"cannot tell at {count(fewest, 'seed')}"
    else:
        plateau = next(s for i, s in enumerate(sizes)
                       if all(compare(at[t], at[s]).verdict != "holds" for t in sizes[i + 1:]))
        plateau_reason = ""

    def out(verdict, reason=""):
        return Scaling(verdict, iv, p, sizes, reason, plateau, plateau_reason, margin)

    if iv.n < MIN_SEEDS:  # the test is reported, never claimed
        return out("cannot tell", f"{count(len(sizes), 'size')}; a claim needs {MIN_SEEDS} seeds")
    if len(sizes) < MIN_SIZES:
        return out("cannot tell", f"{iv.n} seeds at {count(len(sizes), 'size')}; "
                   f"a slope needs {MIN_SIZES} sizes")
    short = sum(k < MIN_SIZES for k in spans)
    if short:  # a seed's two-point slope would enter the test as if it showed a trend
        return out("cannot tell", f"{iv.n} seeds at {count(len(sizes), 'size')}, {short} of them run at "
                   f"fewer than {MIN_SIZES}; a slope needs {MIN_SIZES} sizes for every seed")
    if zero:
        return out("cannot tell", "every value is 0")
    return out({"above": "rises", "below": "falls", "within": "flat"}.get(judged, "cannot tell"))


# --------------------------------------------------------------------------------------------
# Levelling: whether one run's learning curve has stopped rising, judged against the binomial
# error of its evaluations (a rule on one curve, not on seeds; benchmarks/record_runs.py and the
# data-scaling study's levelling table use it).
# --------------------------------------------------------------------------------------------

Z95 = 1.96  # 95% two-sided normal quantile (the binomial error of one evaluation)

LEVELLING = (
    "Levelling criterion (hr.stats.levelling): a run meets it (it was not stopped mid-climb) when "
    "its curve is 'levelled since the middle third', 'levelled in the last third' or 'past its "
    "rise'. Levelled: the evaluations of its last third (steps >= 2/3 of its last evaluated step; "
    "at least three evaluations) agree within their binomial 95% error: their range (largest "
    "minus smallest) is at most the range bound q(0.95, k) sqrt(p (1 - p) / n), q being the "
    "studentized range's 95% quantile for k evaluations (large-sample: 2.77 for 2, 3.31 for 3, "
    "3.86 for 5; for two it is 1.96 sqrt 2), p their pooled success and n the episodes of one "
    "evaluation, so that a flat curve with binomial noise alone exceeds the range bound 5% of the "
    "time whatever k. 'levelled' also says whether the plateau reaches back into the middle third "
    "(evaluations at steps in [1/3, 2/3) of the last step): 'levelled since the middle third' "
    "when the last third's pooled success is at most 1.96 sqrt(p (1 - p) (1/N_last + 1/N_mid)) "
    "above the middle third's (pooled p, N the episodes of each third), 'levelled in the last "
    "third' when it is significantly above (the curve rose into its last third, and a climb "
    "smaller than one evaluation's error there cannot be ruled out). A last third whose range "
    "exceeds the range bound varies more than binomial error (from checkpoint to checkpoint, or "
    "because it climbs): with at least four evaluations it is 'past its rise' when its "
    "least-squares trend over its steps (the fitted change from its first step to its last) is "
    "flat or down, and 'still climbing' when it is up; with fewer, 'still climbing' when its last "
    "evaluation is above its first by more than 1.96 sqrt(2 p (1 - p) / n) (the two-evaluation "
    "error), else 'spread beyond binomial error' (it does not meet the criterion). A study should "
    "read such a run through the mean of several last evaluations (last_k). A curve at 0 "
    "throughout its last third is 'flat at 0' (it never started), not levelled; one with no "
    "evaluation in its middle third is 'too short', and so is one with fewer than three in its "
    "last third that agree.")


PAST_RISE = "past its rise (varies beyond binomial error)"
PAST_RISE_EVALS = 4  # the fewest last-third evaluations whose trend tells a rise from variation
# The verdicts that meet the criterion (not stopped mid-climb).
LEVELLED = ("levelled since the middle third", "levelled in the last third", PAST_RISE)


def range_quantile(k: int) -> float:
    """The 95% quantile of the studentized range of ``k`` normal values with known spread
    (scipy.stats.studentized_range, infinite degrees of freedom): 1.96 sqrt 2 = 2.77 for two."""
    return float(scipy.stats.studentized_range.ppf(1 - ALPHA, k, math.inf))


def levelling(curve: list[tuple[int, float]], episodes: int) -> dict:
    """Whether a learning curve has levelled off, by :data:`LEVELLING`. ``curve``: (step,
    success in [0, 1]) per evaluation; ``episodes``: the episodes of one evaluation. Returns the
    verdict (``levelled since the middle third``, ``levelled in the last third``, ``still
    climbing``, :data:`PAST_RISE`, ``spread beyond binomial error``, ``flat at 0``, ``too
    short``) and the numbers it was judged from."""
    curve = sorted((int(s), float(v)) for s, v in curve)
    if not curve:
        return {"verdict": "too short"}
    end = curve[-1][0]
    last = [v for s, v in curve if 3 * s >= 2 * end]
    mid = [v for s, v in curve if end <= 3 * s < 2 * end]
    out = {"last_third_steps": [s for s, _ in curve if 3 * s >= 2 * end],
           "middle_third_steps": [s for s, _ in curve if end <= 3 * s < 2 * end]}
    if len(last) < 2 or not mid:
        return {**out, "verdict": "too short"}
    p = sum(last) / len(last)
    spread = max(last) - min(last)
    allowed_spread = range_quantile(len(last)) * math.sqrt(p * (1 - p) / episodes)
    allowed_pair = Z95 * math.sqrt(2 * p * (1 - p) / episodes)
    p_mid = sum(mid) / len(mid)
    n_last, n_mid = episodes * len(last), episodes * len(mid)
    pooled = (p * n_last + p_mid * n_mid) / (n_last + n_mid)
    allowed_climb = Z95 * math.sqrt(pooled * (1 - pooled) * (1 / n_last + 1 / n_mid))
    out.update(last_third_mean=p, spread=spread, allowed_spread=allowed_spread,
               middle_third_mean=p_mid, climb=p - p_mid, allowed_climb=allowed_climb)
    if max(last) == 0:
        verdict = "flat at 0"
    elif spread > allowed_spread:
        steps = out["last_third_steps"]
        out["last_third_trend"] = least_squares_slope(steps, last) * (steps[-1] - steps[0])
        if len(last) >= PAST_RISE_EVALS:
            verdict = "still climbing" if out["last_third_trend"] > 0 else PAST_RISE
        else:
            verdict = "still climbing" if last[-1] - last[0] > allowed_pair else "spread beyond binomial error"
    elif len(last) < 3:
        verdict = "too short"
    else:
        verdict = ("levelled since the middle third" if p - p_mid <= allowed_climb
                   else "levelled in the last third")
    return {**out, "verdict": verdict}


EXTENSION = (
    "Extension check (hr.stats.extension_check): a run trained on from its final checkpoint "
    "(hr.sweep.extend) tests its budget N directly. Its mean of the last k evaluations at N "
    "(steps <= N), what a study reads of the N-step run, is set against the mean of its last k "
    "evaluations after the extension (all at steps > N). An evaluation's success varies by two "
    "errors: the binomial error of its n episodes, and the policy's change from checkpoint to "
    "checkpoint (what the levelling criterion calls varying beyond binomial error). So the "
    "difference counts only when it is beyond both: beyond its binomial 95% error "
    "1.96 sqrt(p1 (1 - p1) / (k n) + p2 (1 - p2) / (k n)) (p1, p2 the two means), and significant "
    "by Welch's t test at 5% on the k evaluations before against the k after (the spread between "
    "evaluations; the workbook's claim test; skipped when neither side varies). 'rose' when the "
    "extension's mean is above the budget's by both (the budget stopped the run mid-climb), 'fell' "
    "when below by both, else 'no change beyond evaluation error' (a rise, if any, is smaller than "
    "the k evaluations can show: not evidence that the run levelled off); 'too short' when either "
    "side has fewer than k evaluations. k is at least 2 (Welch's test needs spread to measure). A "
    "run whose check is 'rose' does not meet the levelling criterion, whatever its curve's "
    "verdict; that it does meet it needs more than one run's check can show (a study asks its "
    "seeds together: hr.studies.data_scaling.extension_cells).")
NO_CHANGE = "no change beyond evaluation error"
EXTENSION_VERDICTS = ("rose", "fell", NO_CHANGE, "too short")


def extension_check(curve: list[tuple[int, float]], budget: int, episodes: int, k: int = 3) -> dict:
    """Whether training on past ``budget`` steps moved the mean of the last ``k`` evaluations,
    by :data:`EXTENSION`. ``curve``: (step, success in [0, 1]) per evaluation of the extended
    run, those up to ``budget`` included; ``episodes``: the episodes of one evaluation."""
    if k < 2:
        raise ValueError(f"extension_check: k must be >= 2 (Welch's test), got {k}")
    curve = sorted((int(s), float(v)) for s, v in curve)
    before = [v for s, v in curve if s <= budget][-k:]
    after = [v for s, v in curve if s > budget][-k:]
    out = {"budget": budget, "k": k, "before_steps": [s for s, _ in curve if s <= budget][-k:],
           "after_steps": [s for s, _ in curve if s > budget][-k:]}
    if len(before) < k or len(after) < k:
        return {**out, "verdict": "too short"}
    p1, p2 = float(np.mean(before)), float(np.mean(after))
    allowed = Z95 * math.sqrt((p1 * (1 - p1) + p2 * (1 - p2)) / (k * episodes))
    gain = p2 - p1
    p = (welch(p2, float(np.std(after, ddof=1)), k, p1, float(np.std(before, ddof=1)), k)[2]
         if len(set(before)) > 1 or len(set(after)) > 1 else float("nan"))  # else neither varies
    shown = math.isnan(p) or p < ALPHA
    verdict = ("rose" if gain > allowed and shown else "fell" if gain < -allowed and shown else NO_CHANGE)
    return {**out, "before_mean": p1, "after_mean": p2, "gain": gain, "allowed": allowed, "welch_p": p,
            "verdict": verdict}
