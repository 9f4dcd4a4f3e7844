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
- **Levelling** (:func:`levelling`, the criterion in :data:`LEVELLING`): whether one run's
  learning curve has levelled off, its last third's evaluations agreeing within their binomial
  95% error (:data:`Z95`); a rule on one curve, not on seeds.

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
           "CLAIM_RULE", "Z95", "LEVELLING", "levelling"]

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

    def says(self, a: str, b: str) -> str:
        """The verdict as a sentence about ``a`` and ``b``: ``'SHARSA is above SAC+BC (+12.0
        points, Welch p 0.003, 4 vs 4 seeds)'``, ``'cannot tell SHARSA from SAC+BC at 3 vs 3
        seeds (+12.0 points; a claim needs 4 per side)'``."""
        what = {"holds": f"{a} is above {b}", "reversed": f"{a} is below {b}",
                "tie": f"{a} and {b} are equal to within {100 * self.margin:.0f} points",
                "cannot tell": f"cannot tell {a} from {b}"}[self.verdict]
        if self.verdict == "cannot tell" and self.few:
            what += f" at {self.n_a} vs {self.n_b} seeds"
        return f"{what} ({self.detail()})"

    @property
    def few(self) -> bool:
        return min(self.n_a, self.n_b) < MIN_SEEDS

    def detail(self) -> str:
        diff = f"{100 * self.diff:+.1f} points"
        if self.reason:
            return f"{diff}; {self.reason}"
        p = "" if math.isnan(self.p) else f", Welch p {self.p:.3f}"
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
                  tie_margin: float = TIE_MARGIN) -> Comparison:
    """Judge "``a`` is above ``b``" from each side's mean, standard deviation and seed count
    (the claim rule of the module docstring; Welch's test from scipy.stats)."""
    if tie_margin < 0:
        raise ValueError(f"tie_margin must be >= 0, got {tie_margin}")
    if n_a < 1 or n_b < 1:
        raise ValueError(f"compare: a side has no values (a: {n_a}, b: {n_b})")
    diff, nan = float(mean_a - mean_b), float("nan")

    def out(verdict, low=nan, high=nan, p=nan, reason=""):
        return Comparison(verdict, diff, float(low), float(high), float(p), n_a, n_b, reason, tie_margin)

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


def compare(a, b, tie_margin: float = TIE_MARGIN) -> Comparison:
    """Judge "``a`` is above ``b``" from their per-seed values (:func:`compare_stats`)."""
    a, b = values(a), values(b)
    if len(a) == 0 or len(b) == 0:
        raise ValueError(f"compare: a side has no values (a: {len(a)}, b: {len(b)})")
    sd = lambda v: float(v.std(ddof=1)) if len(v) > 1 and np.ptp(v) > 0 else 0.0  # noqa: E731
    return compare_stats(float(a.mean()), sd(a), len(a), float(b.mean()), sd(b), len(b), tie_margin)


# --------------------------------------------------------------------------------------------
# Levelling: whether one run's learning curve has stopped rising, judged against the binomial
# error of its evaluations (a rule on one curve, not on seeds; benchmarks/record_runs.py and the
# data-scaling study's levelling table use it).
# --------------------------------------------------------------------------------------------

Z95 = 1.96  # 95% two-sided normal quantile (the binomial error of one evaluation)

LEVELLING = (
    "Levelling criterion (benchmarks/record_runs.py, `levelling`): a run's curve has levelled off "
    "when the evaluations of its last third (steps >= 2/3 of its last evaluated step; at least "
    "three evaluations) agree within their binomial 95% error, every pair differing by at most "
    "1.96 sqrt(2 p (1 - p) / n), p being their pooled success and n the episodes of one "
    "evaluation. 'levelled' also says whether the plateau reaches back into the middle third "
    "(evaluations at steps in [1/3, 2/3) of the last step): 'levelled since the middle third' "
    "when the last third's pooled success is at most 1.96 sqrt(p (1 - p) (1/N_last + 1/N_mid)) "
    "above the middle third's (pooled p, N the episodes of each third), 'levelled in the last "
    "third' when it is significantly above (the curve rose into its last third, and a climb "
    "smaller than one evaluation's error there cannot be ruled out). Otherwise 'still climbing' "
    "(the last third rises beyond that error from its first to its last evaluation) or 'spread "
    "beyond binomial error'. A curve at 0 throughout its last third is 'flat at 0' (it never "
    "started), not levelled; one with none in its middle third, or fewer than three evaluations "
    "in its last third that do not show a climb, is 'too short'.")


def levelling(curve: list[tuple[int, float]], episodes: int) -> dict:
    """Whether a learning curve has levelled off, by :data:`LEVELLING`. ``curve``: (step,
    success in [0, 1]) per evaluation; ``episodes``: the episodes of one evaluation. Returns the
    verdict (``levelled since the middle third``, ``levelled in the last third``, ``still
    climbing``, ``spread beyond binomial error``, ``flat at 0``, ``too short``) and the numbers
    it was judged from."""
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
    allowed_spread = Z95 * math.sqrt(2 * p * (1 - p) / episodes)
    p_mid = sum(mid) / len(mid)
    n_last, n_mid = episodes * len(last), episodes * len(mid)
    pooled = (p * n_last + p_mid * n_mid) / (n_last + n_mid)
    allowed_climb = Z95 * math.sqrt(pooled * (1 - pooled) * (1 / n_last + 1 / n_mid))
    out.update(last_third_mean=p, spread=spread, allowed_spread=allowed_spread,
               middle_third_mean=p_mid, climb=p - p_mid, allowed_climb=allowed_climb)
    if max(last) == 0:
        verdict = "flat at 0"
    elif spread > allowed_spread:
        verdict = "still climbing" if last[-1] - last[0] > allowed_spread else "spread beyond binomial error"
    elif len(last) < 3:
        verdict = "too short"
    else:
        verdict = ("levelled since the middle third" if p - p_mid <= allowed_climb
                   else "levelled in the last third")
    return {**out, "verdict": verdict}
