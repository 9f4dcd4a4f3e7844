"""benchmarks/record_runs.py's levelling criterion and training rate, on hand-made curves."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import record_runs as rr  # noqa: E402


def curve(*successes, every=20_000):
    return [(every * (i + 1), s) for i, s in enumerate(successes)]


def test_a_climbing_curve_is_still_climbing():
    # the committed cpu preset's SHARSA seed 0 at 10K, 20K, 30K
    out = rr.levelling(curve(0.027, 0.16, 0.333, every=10_000), 75)
    assert out["verdict"] == "still climbing"
    assert out["last_third_steps"] == [20_000, 30_000] and out["middle_third_steps"] == [10_000]


def test_a_plateau_within_binomial_error_is_levelled():
    out = rr.levelling(curve(0.1, 0.4, 0.45, 0.5, 0.44, 0.49), 75)
    assert out["last_third_steps"] == [80_000, 100_000, 120_000]
    assert out["middle_third_steps"] == [40_000, 60_000]
    assert out["verdict"] == "levelled since the middle third", out
    # a curve that rose into its last third and agrees within it
    assert rr.levelling(curve(0.05, 0.08, 0.2, 0.36, 0.44, 0.47), 75)["verdict"] == "levelled in the last third"


def test_spread_and_flat_and_short_curves():
    # 0.3 vs 0.6 at 75 episodes is beyond 1.96 sqrt(2 p (1 - p) / 75) ~ 0.16
    assert rr.levelling(curve(0.1, 0.5, 0.6, 0.6, 0.3, 0.6), 75)["verdict"] == "spread beyond binomial error"
    assert rr.levelling(curve(0.1, 0.2, 0.3, 0.3, 0.4, 0.6), 75)["verdict"] == "still climbing"
    assert rr.levelling(curve(0, 0, 0, 0, 0, 0), 75)["verdict"] == "flat at 0"
    assert rr.levelling(curve(0.1, 0.2), 75)["verdict"] == "too short"
    # two evaluations in the last third that agree cannot tell (the cpu preset's SAC+BC seed 0)
    assert rr.levelling(curve(0.0, 0.053, 0.12, every=10_000), 75)["verdict"] == "too short"
    assert rr.levelling([], 75)["verdict"] == "too short"


def test_training_rate_leaves_out_compilation_evaluation_and_resumes():
    rows = [{"step": s, "time/elapsed_s": e, "time/steps_per_s": r} for s, e, r in (
        (5000, 100, 10.0),     # first interval of the session: compilation
        (10000, 200, 50.0),
        (15000, 300, 50.0),    # evaluation at 15000 runs after this row...
        (20000, 600, 16.0),    # ...so this interval holds it
        (25000, 700, 50.0),
        (30000, 50, 20.0),     # resumed: elapsed restarts, the interval holds the restore
        (35000, 150, 52.0))]
    assert rr.training_rate(rows, [15000]) == 50.0
    assert rr.training_rate(rows[:1], []) is None
