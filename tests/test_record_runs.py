"""benchmarks/record_runs.py's training rate (hr.costs') and levelling rule (hr.stats')."""

import csv
import json
import sys
from pathlib import Path

import pytest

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


def _write_csv(path, rows):
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def test_a_run_seeded_from_a_shorter_one_gets_its_extension_check(tmp_path):
    # a 320K run seeded from a 240K one (hr.sweep.extend writes extended.json): 5 goals x 15
    # episodes an evaluation; the last three to 240K read 10, 20, 30% and after it 20% each
    d = tmp_path / "run"
    d.mkdir()
    (d / "config.json").write_text(json.dumps({
        "train": {"agent": "sacbc", "env": "puzzle-3x3", "shards": 30, "seed": 0, "eval_episodes": 15,
                  "steps": 320_000, "batch_size": 64, "data": "x"},
        "agent": {"actor_hidden": [8], "value_hidden": [8], "discount": 0.99}}))
    (d / "extended.json").write_text(json.dumps({"id": "abc", "step": 240_000, "commit": "c0"}))
    curve = [(120_000, 0.1), (140_000, 0.1), (160_000, 0.1), (180_000, 0.0), (200_000, 0.1), (220_000, 0.2),
             (240_000, 0.3), (260_000, 0.0), (280_000, 0.2), (300_000, 0.2), (320_000, 0.2)]
    _write_csv(d / "eval.csv", [{"step": s, "eval/overall_success": v,
                                 **{f"eval/task{i}_success": v for i in range(1, 6)}} for s, v in curve])
    _write_csv(d / "train.csv", [{"step": s, "time/elapsed_s": s / 100, "time/steps_per_s": 100.0}
                                 for s in range(10_000, 330_000, 10_000)])
    r = rr.summarise(d)
    e = r["extended_from"]
    assert (e["id"], e["step"]) == ("abc", 240_000)
    assert e["check"]["before_mean"] == pytest.approx(0.2) and e["check"]["after_mean"] == pytest.approx(0.2)
    assert e["check"]["verdict"] == "no change beyond evaluation error"
    # the curve to the budget is judged as the 240K run was: last third 160K-240K
    assert e["levelling_at_budget"]["last_third_steps"] == [160_000, 180_000, 200_000, 220_000, 240_000]
    table = "\n".join(rr.extension_table([r]))
    assert "| sacbc | puzzle-3x3 | 30 | 0 | abc | 240,000 |" in table
    # Welch's p of 0.2, 0.2, 0.2 against 0.1, 0.2, 0.3: equal means, p = 1
    assert "| 20.0 | 20.0 | 0.0 | ±7.4 | 1.000 | no change beyond evaluation error (280,000-320,000) |" in table
    assert rr.extension_table([{**r, "extended_from": None}]) == []
    # archived (results/runs keeps no extended.json): the provenance's extended_from names it
    (d / "extended.json").unlink()
    (d / "provenance.json").write_text(json.dumps({"extended_from": {"id": "abc", "step": 240_000}}))
    assert rr.summarise(d)["extended_from"]["check"] == e["check"]
