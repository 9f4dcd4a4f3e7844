"""benchmarks/record_runs.py's training rate on hand-made logs, and its levelling rule (hr.stats')."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import record_runs as rr  # noqa: E402


def test_the_levelling_rule_is_the_librarys():
    # the criterion lives in hr.stats (tests/test_stats.py pins its verdicts); the record uses it
    from hr import stats

    assert rr.levelling is stats.levelling and rr.LEVELLING == stats.LEVELLING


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
