"""benchmarks/record_runs.py's training rate (hr.costs') and levelling rule (hr.stats')."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import record_runs as rr  # noqa: E402


def test_the_levelling_rule_is_the_librarys():
    # the criterion lives in hr.stats (tests/test_stats.py pins its verdicts); the record uses it
    from hr import stats

    assert rr.levelling is stats.levelling and rr.LEVELLING == stats.LEVELLING


def test_the_training_rate_is_the_librarys():
    # the rate lives in hr.costs (tests/test_costs.py pins it), which also projects a sweep's cost
    from hr import costs

    assert rr.training_rate is costs.training_rate
