"""What a comparison of per-seed results supports: the verdicts the notebooks' readings print.

A reading such as "SHARSA is above SAC+BC" is a claim about two groups of per-seed values
(e.g. success rates). :func:`compare` classifies it from a bootstrap 95% interval of the
difference of the two means (seeds resampled with replacement within each group, a fixed
random seed so a reading is the same on every run):

- ``"holds"``: the interval lies above 0 (``a`` is above ``b``);
- ``"reversed"``: the interval lies below 0 (``a`` is below ``b``);
- ``"tie"``: the interval lies within ``± tie_margin`` (the two are equal to within it);
- ``"cannot tell"``: anything else: the interval straddles 0 and is wider than the margin,
  a side has fewer than 2 seeds (no spread, no interval), or every value of both sides is 0
  (nothing succeeded: a tie at 0 is no evidence for either side).

:func:`best` names the leader of several groups only when it is above every other one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Comparison", "Leader", "compare", "best", "by", "VERDICTS"]

VERDICTS = ("holds", "reversed", "tie", "cannot tell")
N_BOOT = 10_000
TIE_MARGIN = 0.05  # success rates: 5 points


@dataclass(frozen=True)
class Comparison:
    """The claim "``a`` is above ``b``" judged: ``verdict`` (one of :data:`VERDICTS`), the
    difference of means, its bootstrap 95% interval (NaN when there is none) and why."""

    verdict: str
    diff: float
    low: float
    high: float
    n_a: int
    n_b: int
    reason: str
    margin: float = TIE_MARGIN

    def says(self, a: str, b: str) -> str:
        """The verdict as a sentence about ``a`` and ``b``: ``'SHARSA is above SAC+BC (+12.0
        points, 95% interval [+5.0, +19.0]; 4 vs 4 seeds)'``, ``'cannot tell SHARSA from SAC+BC
        (every value is 0)'``."""
        what = {"holds": f"{a} is above {b}", "reversed": f"{a} is below {b}",
                "tie": f"{a} and {b} are equal to within {100 * self.margin:.0f} points",
                "cannot tell": f"cannot tell {a} from {b}"}[self.verdict]
        return f"{what} ({str(self).split(' (', 1)[1]}"

    def __str__(self) -> str:
        if np.isnan(self.low):
            return f"{self.verdict} ({self.reason})"
        return (f"{self.verdict} ({100 * self.diff:+.1f} points, 95% interval "
                f"[{100 * self.low:+.1f}, {100 * self.high:+.1f}]; {self.reason})")


def _values(x) -> np.ndarray:
    v = np.asarray(list(x) if not np.isscalar(x) else [x], float)
    return v[~np.isnan(v)]


def compare(a: Sequence[float], b: Sequence[float], tie_margin: float = TIE_MARGIN,
            n_boot: int = N_BOOT, seed: int = 0) -> Comparison:
    """Judge "``a`` is above ``b``" from their per-seed values (see the module docstring)."""
    if tie_margin < 0:
        raise ValueError(f"tie_margin must be >= 0, got {tie_margin}")
    a, b = _values(a), _values(b)
    if len(a) == 0 or len(b) == 0:
        raise ValueError(f"compare: a side has no values (a: {len(a)}, b: {len(b)})")
    diff = float(a.mean() - b.mean())
    nan = float("nan")
    if not (a.any() or b.any()):
        return Comparison("cannot tell", diff, nan, nan, len(a), len(b), "every value is 0", tie_margin)
    if min(len(a), len(b)) < 2:
        return Comparison("cannot tell", diff, nan, nan, len(a), len(b), "fewer than 2 seeds on a side",
                          tie_margin)
    rng = np.random.default_rng(seed)
    boot_a = a[rng.integers(0, len(a), (n_boot, len(a)))].mean(axis=1)
    boot_b = b[rng.integers(0, len(b), (n_boot, len(b)))].mean(axis=1)
    low, high = (float(q) for q in np.percentile(boot_a - boot_b, [2.5, 97.5]))
    seeds = f"{len(a)} vs {len(b)} seeds"
    if low > 0:
        verdict = "holds"
    elif high < 0:
        verdict = "reversed"
    elif -tie_margin <= low and high <= tie_margin:
        verdict = "tie"
    else:
        verdict = "cannot tell"
    return Comparison(verdict, diff, low, high, len(a), len(b), seeds, tie_margin)


def by(points, key: str, value: str = "success", order: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """Per-seed values of ``points`` (one row per run) grouped by column ``key``:
    ``{label: array}``, in ``order`` when given (labels without rows left out), else as they
    first appear."""
    groups = {k: g[value].to_numpy(float) for k, g in points.groupby(key, sort=False)}
    if order is None:
        return groups
    return {k: groups[k] for k in order if k in groups}


@dataclass(frozen=True)
class Leader:
    """The outcome of :func:`best`: ``label`` is the group above every other one, or None;
    ``top`` the highest mean's group; ``contenders`` the groups it is not shown to be above."""

    label: str | None
    top: str
    mean: float
    contenders: tuple[str, ...]
    all_zero: bool

    def __str__(self) -> str:
        if self.all_zero:
            return "no best: every value is 0"
        if self.label is not None:
            return f"best {self.label} ({100 * self.mean:.1f}%, above every other one)"
        if not self.contenders:
            return f"{self.top} ({100 * self.mean:.1f}%) alone: nothing to compare with"
        return (f"no clear best: {self.top} has the highest mean ({100 * self.mean:.1f}%) but is not "
                f"shown to be above {', '.join(self.contenders)}")


def best(groups: Mapping[str, Sequence[float]], **kw) -> Leader:
    """The group whose mean is highest *and* above every other group (:func:`compare` holds
    against each); ``label`` is None when no group is (ties, too few seeds, all zero)."""
    vals = {k: _values(v) for k, v in groups.items()}
    vals = {k: v for k, v in vals.items() if len(v)}
    if not vals:
        raise ValueError("best: no group has values")
    top = max(vals, key=lambda k: vals[k].mean())
    mean = float(vals[top].mean())
    if not any(v.any() for v in vals.values()):
        return Leader(None, top, mean, tuple(k for k in vals if k != top), True)
    contenders = tuple(k for k in vals if k != top and compare(vals[top], vals[k], **kw).verdict != "holds")
    label = top if not contenders and len(vals) > 1 else None
    return Leader(label, top, mean, contenders, False)
