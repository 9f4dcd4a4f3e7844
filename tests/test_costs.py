"""The projected cost of unfinished runs (``hr.costs.project``, ``python -m hr.sweep
--estimate``): measured rates from archived runs, applied to a run's steps and evaluations."""

import csv
import json
from types import SimpleNamespace

import pytest

from hr import costs, provenance
from hr.studies import cli

AGENT = {"actor_hidden": [256, 256], "value_hidden": [256, 256], "network": "mlp", "alpha": 0.3}


def _archived(root, name, rate_rows, eval_seconds, batch=64, agent="sacbc", task="puzzle-3x3",
              agent_config=AGENT, platform="cpu", extended_from=None):
    """An archived run: train.csv rows (step, steps/s, elapsed), eval.csv rows every 20K steps."""
    folder = root / name
    folder.mkdir(parents=True)
    run = {"agent": agent, "task": task, "agent_config": agent_config,
           "train": {"batch_size": batch, "eval_episodes": 15, "steps": 120_000}}
    (folder / "run.json").write_text(json.dumps(run))
    summary = {"extended_from": {"step": extended_from}} if extended_from else {}
    (folder / "done.json").write_text(json.dumps({"wall_time_s": 1.0, "summary": summary}))
    (folder / "provenance.json").write_text(json.dumps({"device": {"platform": platform}}))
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


# train.csv rows (step, elapsed): a first session to 10K, a second one (elapsed restarts) to 20K,
# the session that finished (restarts again at 25K); the run resumed last from 20K
SESSIONS = [(5000, 100), (10000, 200), (15000, 50), (20000, 150), (25000, 30), (30000, 60)]


def test_earlier_sessions_are_each_sessions_last_elapsed_up_to_the_resumed_step():
    rows = [{"step": s, "time/elapsed_s": e} for s, e in SESSIONS]
    assert provenance.earlier_sessions_s(rows, 20000) == [200.0, 150.0]
    assert provenance.earlier_sessions_s(rows, 10000) == [200.0]
    assert provenance.earlier_sessions_s(rows, None) == []  # trained in one session
    # extended from a shorter run at 10K: the rows to 10K are that run's
    assert provenance.earlier_sessions_s(rows, 20000, since=10000) == [150.0]


def test_a_resumed_runs_wall_time_adds_the_sessions_an_older_record_left_out(tmp_path):
    folder = tmp_path / "run"
    folder.mkdir()
    with (folder / "train.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "time/elapsed_s"])
        w.writerows(SESSIONS)
    done = {"wall_time_s": 70.0, "summary": {"resumed_from": 20000}}
    (folder / "done.json").write_text(json.dumps(done))
    assert costs.run_seconds(folder) == 70.0 + 200.0 + 150.0  # the last session's, then the two before
    # a record with sessions_s already holds them all
    (folder / "done.json").write_text(json.dumps({**done, "wall_time_s": 420.0, "sessions_s": [200, 150, 70]}))
    assert costs.run_seconds(folder) == 420.0
    (folder / "done.json").write_text(json.dumps({"wall_time_s": 70.0, "summary": {"resumed_from": None}}))
    assert costs.run_seconds(folder) == 70.0


def test_projection_is_steps_over_the_median_rate_plus_evaluations_at_their_median_time(tmp_path):
    # run a: intervals at 40 and 60 steps/s (median 50); run b: 70 (its first row compiles)
    run = _archived(tmp_path, "a", [(5000, 1, 100), (10000, 40, 200), (15000, 60, 300)], [10, 20])
    _archived(tmp_path, "b", [(5000, 1, 100), (10000, 70, 200)], [30, 40])
    _archived(tmp_path, "c", [(5000, 1, 100), (10000, 999, 200)], [1], batch=256)  # other settings
    _archived(tmp_path, "d", [(5000, 1, 100), (10000, 999, 200)], [1], platform="gpu")  # not a CPU run
    _archived(tmp_path, "e", [(5000, 1, 100), (10000, 999, 200)], [1],
              agent_config={**AGENT, "num_qs": 10})  # 10 critics: another cost
    # extended from a shorter run at 25K: its rows to 25K are that run's (and its 20K evaluation);
    # its own are a resume (compiles: out) and one interval at 70 steps/s, and the 40K evaluation
    _archived(tmp_path, "g", [(5000, 1, 100), (10000, 999, 200), (25000, 999, 300), (30000, 1, 10),
                              (35000, 70, 110)], [999, 40], extended_from=25000)
    measured = costs.measured_costs(tmp_path)
    key = costs.cost_key(run)
    # runs a, b and g: medians of (50, 70, 70) steps/s and of 10, 20, 30, 40, 40 s (g's copied rows
    # would read 999; "c", "d" and "e" are other settings or another device)
    assert measured[key] == costs.Measured(steps_per_s=70.0, eval_s=30.0, runs=3)
    assert costs.cost_key({**run, "agent_config": {**AGENT, "num_qs": 10}}) != key
    assert costs.cost_key({**run, "agent_config": {**AGENT, "alpha": 3.0}}) == key  # alpha: same computation
    # 120K steps at 70 steps/s, 6 evaluations (20K .. 120K) plus one at 5K, 30 s each
    (p,) = costs.project([_planned(run, eval_at=(5000,)), _planned(run, eval_at=(5000,))], measured)
    assert p.runs == 2 and p.evaluations == 7 and p.measured_runs == 3
    assert p.core_hours == pytest.approx(2 * (120_000 / 70 + 7 * 30) / 3600)
    other = {**run, "agent": "sharsa"}
    (q,) = costs.project([_planned(other)], measured)
    assert q.core_hours is None and q.measured_runs == 0
    text = costs.projection_text([p, q], wall_hours=p.core_hours / 2, workers=2)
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
    assert costs.finish_times([one] * 3, 2) == pytest.approx([one, one, 2 * one])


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
    out = capsys.readouterr().out
    assert "--within 5: the first 0 of 4 unfinished run(s)" in out and "cannot be projected" in out
    assert not root.exists() or not any(root.iterdir())


def test_sweep_within_passes_the_runs_that_fit_to_the_sweep(tmp_path, capsys, monkeypatch):
    """With every run measured at 1 h, --within 1.5 at the ci preset's workers starts the
    prefix that ends by 1.5 h (one round of `workers` runs), and --max-runs caps it first."""
    seen = {}

    monkeypatch.setattr(cli.costs, "measured_costs", lambda archive=None: {})
    monkeypatch.setattr(cli.costs, "run_hours", lambda run, measured: 1.0)

    def fake_sweep(runs, root, **kw):
        seen["max_runs"] = kw["max_runs"]
        return SimpleNamespace(failed=[], __str__=lambda self: "done")

    monkeypatch.setattr(cli, "run_sweep", fake_sweep)
    args = ["--preset", "ci", f"runs_root={tmp_path / 'runs'}", f"runs_archive={tmp_path / 'archive'}"]
    _, runs = cli.notebook_runs("data_scaling", "ci", {})
    from hr import workbook

    workers = workbook.load_preset("data_scaling", "ci").get("workers", 1)
    assert len(runs) > workers > 1
    assert cli.main([*args, "--within", "1.5", "--allow-slow"]) == 0
    assert seen["max_runs"] == workers  # the next round would end at 2 h
    assert cli.main([*args, "--within", "1.5", "--max-runs", "1", "--allow-slow"]) == 0
    assert seen["max_runs"] == 1
    assert "the first 1 of 1 unfinished run(s) (--max-runs)" in capsys.readouterr().out


def test_status_does_not_go_with_within_or_estimate(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--preset", "ci", "--status", "--estimate"])
    assert "--status lists the runs" in capsys.readouterr().err
