"""Readings: verdicts by the claim rule of hr.stats, and the leader of several groups."""

import pandas as pd

from hr import readings


def test_compare_is_the_claim_rule():
    c = readings.compare([0.5, 0.6, 0.7, 0.6], [0.0, 0.1, 0.0, 0.1])
    assert c.verdict == "holds" and c.n_a == c.n_b == 4 and "4 vs 4 seeds" in str(c)
    few = readings.compare([0.5, 0.6, 0.7], [0.0, 0.1, 0.0])
    assert few.verdict == "cannot tell" and "at 3 vs 3 seeds" in few.says("a", "b")


def test_best_names_a_leader_only_when_it_is_above_every_other():
    lead = readings.best({"SHARSA": [0.5, 0.6, 0.7, 0.6], "SAC+BC": [0.0, 0.1, 0.0, 0.1],
                          "flow BC": [0.1, 0.0, 0.0, 0.1]})
    assert lead.label == "SHARSA" and lead.contenders == () and str(lead).startswith("best SHARSA (60.0%")
    close = readings.best({"SHARSA": [0.5, 0.6, 0.7, 0.6], "n-SAC+BC": [0.5, 0.6, 0.6, 0.5],
                           "SAC+BC": [0.0, 0.0, 0.1, 0.0]})
    assert close.label is None and close.top == "SHARSA" and close.contenders == ("n-SAC+BC",)
    assert "no clear best" in str(close)
    few = readings.best({"SHARSA": [0.5, 0.6, 0.7], "SAC+BC": [0.0, 0.1, 0.0]})
    assert few.label is None and str(few).startswith("cannot tell the best at 3 seeds: SHARSA")
    one = readings.best({"SHARSA": [0.5, 0.6, 0.7, 0.6], "SAC+BC": [0.1]})
    assert str(one) == "cannot tell the best at 1 seed: SHARSA has the highest mean (60.0%)"
    zero = readings.best({"flow BC": [0.0, 0.0], "SAC+BC": [0.0, 0.0]})
    assert zero.label is None and zero.all_zero and str(zero) == "no best: every value is 0"


def test_describe_and_rule():
    assert readings.describe("SHARSA", [0.3, 0.4, 0.5]).startswith("SHARSA 40.0% [15.2, 64.8] (3 seeds)")
    assert readings.describe("a", [0.2]) == "a 20.0% [n/a] (1 seed)"
    assert "4 seeds per side" in readings.rule() and "Student-t" in readings.rule()


def test_by_groups_per_seed_values_in_order():
    pts = pd.DataFrame({"variant": ["b", "a", "b", "a", "c"], "success": [0.1, 0.2, 0.3, 0.4, 0.5]})
    g = readings.by(pts, "variant")
    assert list(g) == ["b", "a", "c"] and g["a"].tolist() == [0.2, 0.4]
    assert list(readings.by(pts, "variant", order=["c", "x", "a"])) == ["c", "a"]
