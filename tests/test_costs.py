"""The projected cost of unfinished runs (``hr.costs.project``, ``python -m hr.sweep
--estimate``): measured rates from archived runs, applied to a run's steps and evaluations."""

import csv
import json
from types import SimpleNamespace

import pytest

from hr import costs
from hr.studies import cli

AGENT = {"actor_hidden": [256, 256], "value_hidden": [256, 256], "network": "mlp", "alpha": 0.3}


def _archived(root, name, rate_rows, eval_seconds, batch=64, agent="sacbc", task="puzzle-3x3"):
    """An archived run: train.csv rows (step, steps/s, elapsed), eval.csv rows at 20K steps."""
    folder = root / name
    folder.mkdir(parents=True)
    run = {"agent": agent, "task": task, "agent_config": AGENT,
           "train": {"batch_size": batch, "eval_episodes": 15, "steps": 120_000}}
    (folder / "run.json").write_text(json.dumps(run))
    (folder / "done.json").write_text(json.dumps({"wall_time_s": 1.0}))
    with (folder / "train.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "time/steps_per_s", "time/elapsed_s"])
        w.writerows(rate_rows)
    with (folder / "eval.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "eval/overall_success", "time/eval_s"])
        w.writerows([(20_000 * (i + 1), 0.1, s) for i, s in enumerate(eval_seconds)])
    return run


def _planned(run, steps=120_000, eval_at=(), variant=""):
    train = {**run["train"], "steps": steps, "eval_interval": 20_000, "eval_from": 20_000, "eval_at": eval_at}
    return SimpleNamespace(agent=run["agent"], task=run["task"], variant=variant, train=train,
                           to_json=lambda: {**run, "train": train})


def test_training_rate_leaves_out_compilation_evaluation_and_resumes():
    rows = [{"step": s, "time/elapsed_s": e, "time/steps_per_s": r} for s, e, r in (
        (5000, 100, 10.0),     # first interval of the session: compilation
        (10000, 200, 50.0),
        (15000, 300, 50.0),    # evaluation at 15000 runs after this row...
        (20000, 600, 16.0),    # ...so this interval holds it
        (25000, 700, 50.0),
        (30000, 50, 20.0),     # resumed: elapsed restarts, the interval holds the restore
        (35000, 150, 52.0))]
    assert costs.training_rate(rows, [15000]) == 50.0
    assert costs.training_rate(rows[:1], []) is None


def test_projection_is_steps_over_the_median_rate_plus_evaluations_at_their_median_time(tmp_path):
    # run a: intervals at 40 and 60 steps/s (median 50); run b: 70 (its first row compiles)
    run = _archived(tmp_path, "a", [(5000, 1, 100), (10000, 40, 200), (15000, 60, 300)], [10, 20])
    _archived(tmp_path, "b", [(5000, 1, 100), (10000, 70, 200)], [30, 40])
    _archived(tmp_path, "c", [(5000, 1, 100), (10000, 999, 200)], [1], batch=256)  # other settings
    measured = costs.measured_costs(tmp_path)
    key = costs.cost_key(run)
    assert measured[key] == costs.Measured(steps_per_s=60.0, eval_s=25.0, runs=2)  # medians of 50, 70; 10..40
    # 120K steps at 60 steps/s, 6 evaluations (20K .. 120K) plus one at 5K, 25 s each
    (p,) = costs.project([_planned(run, eval_at=(5000,)), _planned(run, eval_at=(5000,))], measured)
    assert p.runs == 2 and p.evaluations == 7 and p.measured_runs == 2
    assert p.core_hours == pytest.approx(2 * (120_000 / 60 + 7 * 25) / 3600)
    other = {**run, "agent": "sharsa"}
    (q,) = costs.project([_planned(other)], measured)
    assert q.core_hours is None and q.measured_runs == 0
    text = costs.projection_text([p, q], workers=2)
    assert "not projected: no archived run has these settings" in text
    assert f"total: {p.core_hours:.1f} core-hours, {p.core_hours / 2:.1f} h of wall time at 2 run(s)" in text
    assert "1 run(s) not projected" in text


def test_runs_within_is_the_prefix_that_finishes_in_time_two_at_a_time(tmp_path):
    run = _archived(tmp_path, "a", [(5000, 1, 100), (10000, 60, 200)], [25])
    measured = costs.measured_costs(tmp_path)
    one = (120_000 / 60 + 7 * 25) / 3600  # 0.604 h a run: 120K steps at 60 steps/s, 7 evaluations of 25 s
    planned = [_planned(run, eval_at=(5000,)) for _ in range(3)]
    assert costs.run_hours(planned[0], measured) == pytest.approx(one)
    # two start at once and end at 0.604 h; the third starts then and ends at 1.208 h
    assert costs.runs_within(planned, measured, hours=1.0, workers=2) == 2
    assert costs.runs_within(planned, measured, hours=1.3, workers=2) == 3
    assert costs.runs_within(planned, measured, hours=1.3, workers=1) == 2
    assert costs.runs_within(planned, measured, hours=0.5, workers=2) == 0
    unknown = _planned({**run, "agent": "sharsa"})
    assert costs.runs_within([planned[0], unknown, planned[1]], measured, hours=9, workers=2) == 1


def test_sweep_estimate_lists_the_unfinished_runs_cost_and_trains_nothing(tmp_path, capsys):
    root = tmp_path / "runs"
    assert cli.main(["--preset", "ci", f"runs_root={root}", f"runs_archive={tmp_path / 'archive'}",
                     "--estimate"]) == 0
    out = capsys.readouterr().out
    assert "projected cost of the" in out and "total:" in out
    assert not root.exists() or not any(root.iterdir())


def test_sweep_within_starts_nothing_when_no_run_is_projected_to_fit(tmp_path, capsys):
    root = tmp_path / "runs"
    # the ci preset's runs (the smallest agents) are not among an empty archive's measurements
    assert cli.main(["--preset", "ci", f"runs_root={root}", f"runs_archive={tmp_path / 'archive'}",
                     "--within", "5"]) == 0
    assert "--within 5: 0 of the" in capsys.readouterr().out
    assert not root.exists() or not any(root.iterdir())
