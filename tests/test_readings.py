"""Verdicts of comparisons on hand-made per-seed values (intervals derived by hand)."""

import numpy as np
import pytest

from hr import readings


def test_clear_gap_holds_and_its_reverse_is_reversed():
    a, b = [0.5, 0.6, 0.7], [0.0, 0.1, 0.0]
    c = readings.compare(a, b)
    # Any resample's mean of a is in [0.5, 0.7] and of b in [0, 0.1]: the difference in [0.4, 0.7].
    assert c.verdict == "holds" and c.diff == pytest.approx(0.6 - 1 / 30)
    assert 0.4 <= c.low < c.high <= 0.7
    r = readings.compare(b, a)
    assert r.verdict == "reversed" and -0.7 <= r.low < r.high <= -0.4


def test_two_seeds_interval_is_exact():
    # Resampling [0.2, 0.4] gives means 0.2, 0.3, 0.4 with probabilities 1/4, 1/2, 1/4; b is all 0:
    # the 2.5% and 97.5% points of the difference are 0.2 and 0.4.
    c = readings.compare([0.2, 0.4], [0.0, 0.0])
    assert c.verdict == "holds" and (c.low, c.high) == pytest.approx((0.2, 0.4))
    assert c.n_a == c.n_b == 2 and "2 vs 2 seeds" in str(c)
    assert c.says("SHARSA", "SAC+BC") == ("SHARSA is above SAC+BC (+30.0 points, 95% interval "
                                          "[+20.0, +40.0]; 2 vs 2 seeds)")


def test_all_zero_is_never_a_tie_or_a_success():
    c = readings.compare([0.0, 0.0, 0.0], [0.0, 0.0])
    assert c.verdict == "cannot tell" and "every value is 0" in c.reason
    assert np.isnan(c.low)
    assert c.says("flow BC", "SAC+BC") == "cannot tell flow BC from SAC+BC (every value is 0)"


def test_tie_within_the_margin_and_cannot_tell_when_wide():
    # Differences of resampled means lie in [0.30 - 0.31, 0.32 - 0.31] = [-0.01, 0.01].
    tie = readings.compare([0.30, 0.32], [0.31, 0.31])
    assert tie.verdict == "tie" and tie.says("a", "b").startswith("a and b are equal to within 5 points (")
    assert readings.compare([0.30, 0.32], [0.31, 0.31], tie_margin=0.005).verdict == "cannot tell"
    # [0, 1, 0] vs [0, 0, 1]: the interval reaches beyond ±0.5.
    assert readings.compare([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]).verdict == "cannot tell"


def test_one_seed_cannot_tell():
    c = readings.compare([0.2], [0.0, 0.0])
    assert c.verdict == "cannot tell" and "fewer than 2 seeds" in c.reason
    with pytest.raises(ValueError, match="no values"):
        readings.compare([], [0.1])


def test_best_names_a_leader_only_when_it_is_above_every_other():
    lead = readings.best({"SHARSA": [0.5, 0.6, 0.7], "SAC+BC": [0.0, 0.1, 0.0], "flow BC": [0.1, 0.0, 0.0]})
    assert lead.label == "SHARSA" and lead.contenders == () and str(lead).startswith("best SHARSA (60.0%")
    close = readings.best({"SHARSA": [0.5, 0.6, 0.7], "n-SAC+BC": [0.5, 0.6, 0.6], "SAC+BC": [0.0, 0.0, 0.1]})
    assert close.label is None and close.top == "SHARSA" and close.contenders == ("n-SAC+BC",)
    assert "no clear best" in str(close)
    zero = readings.best({"flow BC": [0.0, 0.0], "SAC+BC": [0.0, 0.0]})
    assert zero.label is None and zero.all_zero and str(zero) == "no best: every value is 0"
    single = readings.best({"a": [0.2], "b": [0.0]})
    assert single.label is None and single.contenders == ("b",)


def test_by_groups_per_seed_values_in_order():
    import pandas as pd

    pts = pd.DataFrame({"variant": ["b", "a", "b", "a", "c"], "success": [0.1, 0.2, 0.3, 0.4, 0.5]})
    g = readings.by(pts, "variant")
    assert list(g) == ["b", "a", "c"] and g["a"].tolist() == [0.2, 0.4]
    assert list(readings.by(pts, "variant", order=["c", "x", "a"])) == ["c", "a"]
