"""What a comparison of per-seed results supports: the verdicts the notebooks' readings print.

A reading such as "SHARSA is above SAC+BC" is a claim about two groups of per-seed values
(e.g. success rates), judged by the one claim rule of :mod:`hr.stats` (:func:`compare`: at
least four seeds per side and Welch's t test at 5%, else "cannot tell at N vs M seeds"); a
group's own number is printed with the one interval of :mod:`hr.stats` (:func:`describe`).
:func:`best` names the leader of several groups only when it is above every other one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hr import stats
from hr.stats import TIE_MARGIN, VERDICTS, Comparison, compare

__all__ = ["Comparison", "Leader", "compare", "best", "by", "describe", "VERDICTS", "TIE_MARGIN", "rule"]


def describe(label: str, x, unit: str = "%") -> str:
    """``'SHARSA 32.0% [22.1, 41.9] (3 seeds)'``: a group's mean and its interval
    (:func:`hr.stats.interval`, the same as the tables' and the figures')."""
    iv = stats.interval(x)
    return f"{label} {100 * iv.mean:.1f}{unit} {iv.text()} ({stats.count(iv.n, 'seed')})"


def rule() -> str:
    """The footnote every reading ends with: how its numbers and verdicts are made."""
    return (f"numbers: mean and {stats.INTERVAL_RULE}; verdicts: {stats.CLAIM_RULE}, "
            f"'cannot tell' otherwise")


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
    fewest: int = stats.MIN_SEEDS

    def __str__(self) -> str:
        if self.all_zero:
            return "no best: every value is 0"
        if self.label is not None:
            return f"best {self.label} ({100 * self.mean:.1f}%, above every other one)"
        if not self.contenders:
            return f"{self.top} ({100 * self.mean:.1f}%) alone: nothing to compare with"
        if self.fewest < stats.MIN_SEEDS:
            seeds = stats.count(self.fewest, 'seed')
            return f"cannot tell the best at {seeds}: {self.top} has the highest mean ({100 * self.mean:.1f}%)"
        return (f"no clear best: {self.top} has the highest mean ({100 * self.mean:.1f}%) but is not "
                f"shown to be above {', '.join(self.contenders)}")


def best(groups: Mapping[str, Sequence[float]], **kw) -> Leader:
    """The group whose mean is highest *and* above every other group (:func:`compare` holds
    against each); ``label`` is None when no group is (ties, too few seeds, all zero)."""
    vals = {k: stats.values(v) for k, v in groups.items()}
    vals = {k: v for k, v in vals.items() if len(v)}
    if not vals:
        raise ValueError("best: no group has values")
    top = max(vals, key=lambda k: vals[k].mean())
    mean = float(vals[top].mean())
    fewest = min(len(v) for v in vals.values())
    if not any(v.any() for v in vals.values()):
        return Leader(None, top, mean, tuple(k for k in vals if k != top), True, fewest)
    contenders = tuple(k for k in vals if k != top and compare(vals[top], vals[k], **kw).verdict != "holds")
    label = top if not contenders and len(vals) > 1 else None
    return Leader(label, top, mean, contenders, False, fewest)
