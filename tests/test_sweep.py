"""The sweep runner: identity, skipping, resuming after a kill, failures, datasets, backends.

Most tests use ``toy_train``, a stand-in for the training function with the same contract
(CSV logs, a checkpoint it resumes from, deterministic numbers), so that the sweep's own logic is
tested in seconds. ``test_real_*`` run the real training loop (``hr.train``) on a tiny
generated dataset.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from hr import sweep
from hr.config import ConfigError

HERE = Path(__file__).resolve().parent
TINY_DATA = dict(episodes_per_shard=2, episode_length=40, seed=0)


# --------------------------------------------------------------------------------------------
# A stand-in training function with the real one's contract


def toy_train(run: sweep.Run, d: Path) -> dict:
    """Counts to ``steps``; the 'model' is a number updated deterministically each step.
    Checkpoints every ``checkpoint_every`` steps and resumes from the latest checkpoint,
    dropping log rows written after it (as a killed real run would have)."""
    steps, every = int(run.train["steps"]), int(run.train["checkpoint_every"])
    if run.train.get("fail"):
        raise RuntimeError(f"planned failure of {run.agent}")
    ck = d / "checkpoints" / "state.json"
    state = json.loads(ck.read_text()) if ck.exists() else {"step": 0, "x": float(run.seed)}
    with open(d / "starts.txt", "a") as f:
        f.write(f"{state['step']}\n")
    (d / "pid.txt").write_text(str(os.getpid()))
    rows = pd.read_csv(d / "train.csv") if (d / "train.csv").exists() else pd.DataFrame()
    rows = rows[rows.step <= state["step"]] if len(rows) else rows
    evals = pd.read_csv(d / "eval.csv") if (d / "eval.csv").exists() else pd.DataFrame()
    evals = evals[evals.step <= state["step"]] if len(evals) else evals
    new_rows, new_evals = [], []
    for step in range(state["step"] + 1, steps + 1):
        state["x"] = state["x"] * 0.9 + 0.1 * step
        new_rows.append({"step": step, "loss": 1.0 / step})
        time.sleep(float(run.train.get("sleep", 0.0)))
        if step % every == 0:
            new_evals.append({"step": step, "success": min(1.0, state["x"] / steps)})
            state["step"] = step
            pd.concat([rows, pd.DataFrame(new_rows)]).to_csv(d / "train.csv", index=False)
            pd.concat([evals, pd.DataFrame(new_evals)]).to_csv(d / "eval.csv", index=False)
            ck.parent.mkdir(exist_ok=True)
            tmp = ck.with_suffix(".tmp")
            tmp.write_text(json.dumps(state))
            os.replace(tmp, ck)
    return {"x": state["x"]}


def toy_config(task, agent, overrides):
    return {"steps": 40, "checkpoint_every": 10, **overrides}


def toy_runs(tmp_path, agents=("fbc", "sacbc"), **train):
    return sweep.expand(agents, ["puzzle-3x3"], [1], [0], train=train, data=TINY_DATA,
                        dataset_root=tmp_path / "datasets", train_config=toy_config)


def starts(root, run):
    return [int(s) for s in (sweep.run_dir(root, run) / "starts.txt").read_text().split()]


# --------------------------------------------------------------------------------------------
# Identity and grid expansion


def test_run_identity_is_a_hash_of_the_full_resolved_config(tmp_path):
    a, b = toy_runs(tmp_path)
    assert a.id != b.id and len(a.id) == 16
    assert toy_runs(tmp_path)[0].id == a.id  # stable
    # Any setting changes the identity: a training setting, a config value, the seed, the data.
    assert toy_runs(tmp_path, steps=41)[0].id != a.id
    lr = sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], common_overrides={"lr": 1e-4}, data=TINY_DATA,
                      dataset_root=tmp_path / "datasets", train_config=toy_config)[0]
    assert lr.id != a.id and lr.agent_config["lr"] == 1e-4
    seed1 = sweep.expand(["fbc"], ["puzzle-3x3"], [1], [1], data=TINY_DATA,
                         dataset_root=tmp_path / "datasets", train_config=toy_config)[0]
    assert seed1.id != a.id
    other = sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], data={**TINY_DATA, "seed": 1},
                         dataset_root=tmp_path / "datasets", train_config=toy_config)[0]
    assert other.id != a.id and other.data.folder != a.data.folder
    # ... but not where the data is stored.
    moved = sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], data=TINY_DATA,
                         dataset_root=tmp_path / "elsewhere", train_config=toy_config)[0]
    assert moved.id == a.id
    # The resolved config holds the paper's per-task values, not only the overrides.
    assert a.agent_config["discount"] == 0.99 and b.agent_config["alpha"] == 0.3
    assert sweep.Run.from_json(json.loads(json.dumps(a.to_json()))).id == a.id


def test_expand_is_the_full_product_and_names_bad_input(tmp_path):
    runs = sweep.expand(["fbc", "sharsa"], ["puzzle-3x3", "cube-single"], [1, 3], [0, 1, 2],
                        variants={"": {}, "small lr": {"lr": 1e-4}}, data=TINY_DATA,
                        dataset_root=tmp_path, train_config=toy_config)
    assert len(runs) == 2 * 2 * 2 * 3 * 2 and len({r.id for r in runs}) == len(runs)
    assert {r.size for r in runs} == {80, 240}
    assert {r.data.dataset_name for r in runs} == {"puzzle-3x3-play-oraclerep-v0",
                                                   "cube-single-play-oraclerep-v0"}
    with pytest.raises(ConfigError, match="unknown agent.*'sharssa'"):
        sweep.expand(["sharssa"], ["puzzle-3x3"], [1], [0], train_config=toy_config)
    with pytest.raises(ConfigError, match="fbc on puzzle-3x3.*'subgoal_steps'"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], common_overrides={"subgoal_steps": 5},
                     train_config=toy_config)
    with pytest.raises(ConfigError, match="'num_shards' must be >= 1"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [0], [0], train_config=toy_config)
    with pytest.raises(ConfigError, match="'seeds' must be a non-empty list"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [1], [], train_config=toy_config)
    with pytest.raises(ConfigError, match="unknown domain 'cheese'"):
        sweep.expand(["fbc"], ["cheese-3x3"], [1], [0], train_config=toy_config)
    with pytest.raises(ConfigError, match="learned"):
        sweep.expand(["fbc"], ["humanoidmaze-giant"], [1], [0], train_config=toy_config)
    with pytest.raises(ConfigError, match="unknown data setting"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], data={"episodes": 3}, train_config=toy_config)


# --------------------------------------------------------------------------------------------
# The local backend


def test_two_run_sweep_local_then_nothing_to_do(tmp_path):
    runs = toy_runs(tmp_path)
    root = tmp_path / "runs"
    report = sweep.run_sweep(runs, root, run_fn=toy_train, progress=False)
    assert report.ok and len(report.ran) == 2 and not report.skipped
    for r in runs:
        d = sweep.run_dir(root, r)
        assert {"run.json", "train.csv", "eval.csv", "done.json", "provenance.json"} <= {
            p.name for p in d.iterdir()}
        assert json.loads((d / "run.json").read_text())["id"] == r.id
        assert starts(root, r) == [0]
    # The dataset both runs need was generated once, into one folder, with the shard they need.
    folder = Path(runs[0].data.folder)
    assert sorted(p.name for p in folder.glob("*.npz")) == [
        "puzzle-3x3-play-v0-0000-val.npz", "puzzle-3x3-play-v0-0000.npz"]
    mtime = (folder / "puzzle-3x3-play-v0-0000.npz").stat().st_mtime_ns
    # Second call: nothing runs, nothing is regenerated.
    again = sweep.run_sweep(runs, root, run_fn=toy_train, progress=False)
    assert len(again.skipped) == 2 and not again.ran
    assert all(starts(root, r) == [0] for r in runs)
    assert (folder / "puzzle-3x3-play-v0-0000.npz").stat().st_mtime_ns == mtime
    evals = sweep.load_evals(runs, root)
    assert len(evals) == 2 * 4 and set(evals.method) == {"fbc", "sacbc"}
    assert {"run", "method", "task", "size", "seed", "step", "success"} <= set(evals.columns)


def test_sweep_progress_on_the_side_channel(tmp_path, monkeypatch):
    """Under hr.workbook (HR_PROGRESS_FILE set) the sweep reports runs done / total and the runs
    now running, and finished runs as one line."""
    from hr import progress

    channel = tmp_path / "progress.jsonl"
    monkeypatch.setenv(progress.ENV, str(channel))
    runs = toy_runs(tmp_path, agents=("fbc", "sacbc", "iql"))
    root = tmp_path / "runs"
    sweep.run_sweep(runs[:1], root, run_fn=toy_train, progress=True)
    channel.unlink()
    sweep.run_sweep(runs, root, run_fn=toy_train, progress=True)
    recs = [json.loads(line) for line in channel.read_text().splitlines()]
    lines = [progress.format_line(r) for r in recs]
    assert lines[0] == "sweep: 1 of 3 runs already finished (skipped)"
    bars = [r for r in recs if "note" not in r and r["desc"].startswith("sweep")]
    assert bars[0]["current"] == f"running: {runs[1].label} (+1 queued)" and bars[0]["total"] == 2
    assert bars[-1]["final"] and bars[-1]["done"] == 2 and lines[-1].endswith("| done")


def test_a_failed_run_is_reported_and_the_sweep_goes_on(tmp_path):
    good, bad = toy_runs(tmp_path)
    bad = sweep.Run(**{**bad.__dict__, "train": {**bad.train, "fail": True}})
    root = tmp_path / "runs"
    report = sweep.run_sweep([bad, good], root, run_fn=toy_train, progress=False)
    assert not report.ok
    assert [r.run_id for r in report.failed] == [bad.id] and [r.run_id for r in report.ran] == [good.id]
    assert "planned failure of sacbc" in report.failed[0].error
    assert "FAILED" in str(report) and bad.label in str(report) and "1 failed" in str(report)
    assert "planned failure" in (sweep.run_dir(root, bad) / "error.txt").read_text()
    assert sweep.run_status(root, bad) == "partial" and sweep.run_status(root, good) == "finished"
    # Finished runs only are loaded.
    assert set(sweep.load_evals([bad, good], root).run) == {good.id}


def test_finish_run_trains_in_process_once_and_raises_a_runs_own_failure(tmp_path):
    root = tmp_path / "runs"
    good, bad = toy_runs(tmp_path, agents=("fbc",)) + toy_runs(tmp_path, agents=("sacbc",), fail=True)
    d, cached = sweep.finish_run(good, root, toy_train)
    assert d == sweep.run_dir(root, good) and not cached and sweep.verify_run(d) is None
    assert set(json.loads((d / sweep.DONE).read_text())["files"]) == {"train.csv", "eval.csv"}
    assert sweep.finish_run(good, root, toy_train) == (d, True)
    with pytest.raises(RuntimeError, match="planned failure of sacbc"):  # its own exception
        sweep.finish_run(bad, root, toy_train)
    assert "planned failure" in (sweep.run_dir(root, bad) / sweep.ERROR).read_text()
    # done.json vouches for the files named in ``verified``
    (other,) = toy_runs(tmp_path, agents=("iql",))
    d, _ = sweep.finish_run(other, root, toy_train, verified=("eval.csv",))
    assert set(json.loads((d / sweep.DONE).read_text())["files"]) == {"eval.csv"}


def test_missing_dataset_fails_its_runs_only(tmp_path):
    runs = toy_runs(tmp_path, agents=("fbc",))
    missing = sweep.Run(**{**runs[0].__dict__, "task": "humanoidmaze-giant", "data": sweep.DataSpec(
        "humanoidmaze-giant", "humanoidmaze-giant-navigate-oraclerep-v0", str(tmp_path / "nope"),
        generate=False)})
    report = sweep.run_sweep([missing, *runs], tmp_path / "runs", run_fn=toy_train, progress=False)
    assert [r.run_id for r in report.failed] == [missing.id]
    assert "does not exist" in report.failed[0].error and len(report.ran) == 1


def test_max_runs_spreads_a_sweep_over_calls(tmp_path):
    runs = toy_runs(tmp_path)
    root = tmp_path / "runs"
    first = sweep.run_sweep(runs, root, run_fn=toy_train, max_runs=1, progress=False)
    assert len(first.ran) == 1 and len(first.results) == 1
    second = sweep.run_sweep(runs, root, run_fn=toy_train, max_runs=1, progress=False)
    assert len(second.ran) == 1 and len(second.skipped) == 1
    assert second.ran[0].run_id != first.ran[0].run_id


def test_bad_backend_settings_fail_before_any_work(tmp_path):
    runs = toy_runs(tmp_path)
    with pytest.raises(ConfigError, match="'backend'"):
        sweep.run_sweep(runs, tmp_path / "runs", backend="slurm", run_fn=toy_train)
    with pytest.raises(ConfigError, match="'workers'"):
        sweep.run_sweep(runs, tmp_path / "runs", workers=0, run_fn=toy_train)
    with pytest.raises(ConfigError, match="cannot be imported"):
        sweep.run_sweep(runs, tmp_path / "runs", run_fn="hr.nope:train")
    assert not (tmp_path / "datasets").exists()


KILL_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {here!r})
    import test_sweep as t
    from pathlib import Path
    from hr import sweep
    runs = t.toy_runs(Path({tmp!r}), agents=("fbc",), sleep=0.05)
    sweep.run_sweep(runs, Path({tmp!r}) / "runs", run_fn=t.toy_train, progress=False)
""")


def test_a_resumed_runs_wall_time_holds_its_earlier_sessions(tmp_path):
    """done.json and provenance.json give the time of every session that trained the run: the
    earlier ones from train.csv's elapsed (restarting at each session), then this one."""
    (run,) = toy_runs(tmp_path, agents=("fbc",))

    def resumed_train(r, d):  # as hr.train leaves a run resumed at 20 after sessions to 10 and 20
        d.joinpath("train.csv").write_text("step,time/elapsed_s\n10,40.0\n20,25.0\n30,5.0\n40,9.0\n")
        return {"resumed_from": 20}

    (result,) = sweep.run_sweep([run], tmp_path / "runs", run_fn=resumed_train, progress=False).ran
    d = sweep.run_dir(tmp_path / "runs", run)
    for name in ("done.json", "provenance.json"):
        rec = json.loads((d / name).read_text())
        assert rec["sessions_s"][:2] == [40.0, 25.0] and len(rec["sessions_s"]) == 3
        assert rec["sessions_s"][2] == pytest.approx(result.seconds, abs=0.01)  # this session's
        assert rec["wall_time_s"] == pytest.approx(sum(rec["sessions_s"]), abs=0.02)


def test_a_run_killed_midway_is_resumed_not_restarted(tmp_path):
    (run,) = toy_runs(tmp_path, agents=("fbc",), sleep=0.05)
    root = tmp_path / "runs"
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT.format(here=str(HERE), tmp=str(tmp_path))])
    ck = sweep.run_dir(root, run) / "checkpoints" / "state.json"
    deadline = time.time() + 120
    while time.time() < deadline and not (ck.exists() and json.loads(ck.read_text())["step"] >= 20):
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert sweep.run_status(root, run) == "partial"
    killed_at = json.loads(ck.read_text())["step"]
    assert 20 <= killed_at < 40
    report = sweep.run_sweep([run], root, run_fn=toy_train, progress=False)
    assert len(report.ran) == 1
    assert starts(root, run) == [0, killed_at]  # resumed from the checkpoint, not from 0
    log = pd.read_csv(sweep.run_dir(root, run) / "train.csv")
    assert log.step.tolist() == list(range(1, 41))  # no step lost or logged twice
    # The same numbers as a run that was never interrupted.
    clean = tmp_path / "clean"
    sweep.run_sweep([run], clean, run_fn=toy_train, progress=False)
    a = json.loads((sweep.run_dir(root, run) / "done.json").read_text())["summary"]
    b = json.loads((sweep.run_dir(clean, run) / "done.json").read_text())["summary"]
    assert a == b


WORKERS_SCRIPT = textwrap.dedent("""
    import sys
    sys.path.insert(0, {here!r})
    import test_sweep as t
    from pathlib import Path
    from hr import sweep
    if __name__ == "__main__":
        runs = t.toy_runs(Path({tmp!r}), agents=("fbc", "sacbc"), sleep=0.05, steps=4000)
        sweep.run_sweep(runs, Path({tmp!r}) / "runs", workers=2, run_fn=t.toy_train, progress=False)
""")


def test_workers_stop_when_the_sweep_process_is_killed(tmp_path):
    script = tmp_path / "sweep_two.py"
    script.write_text(WORKERS_SCRIPT.format(here=str(HERE), tmp=str(tmp_path)))
    runs = toy_runs(tmp_path, agents=("fbc", "sacbc"), sleep=0.05, steps=4000)
    proc = subprocess.Popen([sys.executable, str(script)])
    pid_files = [sweep.run_dir(tmp_path / "runs", r) / "pid.txt" for r in runs]
    deadline = time.time() + 120
    while time.time() < deadline and not all(p.exists() for p in pid_files):
        time.sleep(0.05)
    workers = [int(p.read_text()) for p in pid_files]
    os.kill(proc.pid, signal.SIGKILL)  # no chance to clean up: only the watchdog can stop them
    proc.wait()

    def alive(pid):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True

    deadline = time.time() + 30
    while time.time() < deadline and any(alive(w) for w in workers):
        time.sleep(0.1)
    assert not any(alive(w) for w in workers)
    assert all(sweep.run_status(tmp_path / "runs", r) == "partial" for r in runs)


def test_local_worker_processes(tmp_path):
    runs = toy_runs(tmp_path)
    report = sweep.run_sweep(runs, tmp_path / "runs", workers=2, run_fn=toy_train, progress=False)
    assert report.ok and len(report.ran) == 2
    pids = {int((sweep.run_dir(tmp_path / "runs", r) / "pid.txt").read_text()) for r in runs}
    assert os.getpid() not in pids  # ran in worker processes


# --------------------------------------------------------------------------------------------
# The Ray backend


@pytest.fixture
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    import ray.cloudpickle

    # The test module is not importable from Ray's workers: send the toy function by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield ray
    ray.shutdown()


def test_two_run_sweep_on_a_local_ray_instance(tmp_path, local_ray):
    runs = toy_runs(tmp_path)
    root = tmp_path / "runs"
    report = sweep.run_sweep(runs, root, backend="ray", resources={"num_cpus": 1}, run_fn=toy_train,
                             progress=False)
    assert report.ok and len(report.ran) == 2, str(report)
    assert all(sweep.run_status(root, r) == "finished" for r in runs)
    again = sweep.run_sweep(runs, root, backend="ray", run_fn=toy_train, progress=False)
    assert len(again.skipped) == 2
    assert all(starts(root, r) == [0] for r in runs)
    with pytest.raises(ConfigError, match="unknown Ray resource"):
        sweep.run_sweep(toy_runs(tmp_path, steps=20), root, backend="ray", resources={"gpus": 1},
                        run_fn=toy_train, progress=False)


def test_hyperparameter_table_from_the_configs(tmp_path):
    runs = toy_runs(tmp_path)
    common, per = sweep.hyperparameter_table(runs)
    assert common.loc["agent.lr", "value"] == 3e-4
    assert "agent.alpha" in per.index  # SAC+BC has one, flow BC does not
    assert per.loc["agent.alpha", "puzzle-3x3 / sacbc"] == 0.3
    assert per.loc["agent.alpha", "puzzle-3x3 / fbc"] == "-"


# --------------------------------------------------------------------------------------------
# The real training loop (hr.train) on a tiny generated dataset

REAL_TRAIN = dict(steps=60, batch_size=32, log_interval=20, eval_interval=30, save_interval=30,
                  steps_per_call=30, eval_episodes=1, eval_max_steps=10)
SMALL_NETS = {"actor_hidden": [32, 32], "value_hidden": [32, 32]}


def real_runs(tmp_path):
    return sweep.expand(["fbc", "sharsa"], ["puzzle-3x3"], [1], [0], common_overrides=SMALL_NETS,
                        train=REAL_TRAIN, data=TINY_DATA, dataset_root=tmp_path / "datasets",
                        execution={"progress": False})


def killed_after_first_checkpoint(run, d):
    sweep.train_run(run, d, stop_after=30)


def test_real_train_config_is_resolved_and_checked(tmp_path):
    fbc, sharsa = real_runs(tmp_path)
    assert fbc.train["steps"] == 60 and fbc.train["replace_interval"] == 1000
    assert fbc.train["eval_temperature"] == 0.0  # a default, resolved into the identity
    assert "out" not in fbc.train and "progress" not in fbc.train
    assert sharsa.agent_config["subgoal_steps"] == 25 and fbc.execution == {"progress": False}
    with pytest.raises(ConfigError, match="training settings of fbc.*'stepz'"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], train={"stepz": 3})
    with pytest.raises(ConfigError, match=r"\['out'\] are set by the sweep"):
        sweep.expand(["fbc"], ["puzzle-3x3"], [1], [0], train={"out": "x"})


@pytest.mark.slow
def test_real_two_run_sweep_resumes_a_killed_run_then_does_nothing(tmp_path):
    runs = real_runs(tmp_path)
    root = tmp_path / "runs"
    # First call: the sharsa run "dies" after its checkpoint at step 30.
    first = sweep.run_sweep(runs[1:], root, run_fn=killed_after_first_checkpoint, progress=False)
    assert [r.run_id for r in first.failed] == [runs[1].id]
    assert "stopped at step 30 of 60" in first.failed[0].error
    assert sweep.run_status(root, runs[1]) == "partial"
    # Second call: fbc runs from scratch, sharsa resumes at 30.
    second = sweep.run_sweep(runs, root, progress=False)
    assert second.ok and len(second.ran) == 2, str(second)
    summary = {r.run_id: r.summary for r in second.ran}
    assert summary[runs[0].id]["resumed_from"] is None
    assert summary[runs[1].id]["resumed_from"] == 30
    # its wall time holds both sessions: the first one's is its elapsed at its last row (20)
    done = json.loads((sweep.run_dir(root, runs[1]) / "done.json").read_text())
    log = pd.read_csv(sweep.run_dir(root, runs[1]) / "train.csv")
    assert len(done["sessions_s"]) == 2
    assert done["sessions_s"][0] == round(log.loc[log.step == 20, "time/elapsed_s"].item(), 2)
    evals = sweep.load_evals(runs, root)
    assert sorted(evals[evals.method == "sharsa"].step) == [1, 30, 60]
    train = sweep.load_train(runs, root)
    assert sorted(train[train.method == "sharsa"].step) == [20, 40, 60]
    assert evals.success.between(0, 1).all()
    # Third call: nothing to do.
    third = sweep.run_sweep(runs, root, progress=False)
    assert len(third.skipped) == 2 and not third.ran


@pytest.mark.slow
def test_real_two_run_sweep_on_a_local_ray_instance(tmp_path, local_ray):
    runs = real_runs(tmp_path)
    report = sweep.run_sweep(runs, tmp_path / "runs", backend="ray", resources={"num_cpus": 1},
                             progress=False)
    assert report.ok and len(report.ran) == 2, str(report)
    evals = sweep.load_evals(runs, tmp_path / "runs")
    assert set(evals.method) == {"fbc", "sharsa"} and len(evals) == 6


def test_a_run_locked_by_a_live_process_is_left_alone_and_a_stale_lock_is_taken_over(tmp_path):
    import socket

    (run,) = toy_runs(tmp_path, agents=("fbc",))
    root = tmp_path / "runs"
    d = sweep.run_dir(root, run)
    d.mkdir(parents=True)
    (d / ".lock").write_text(json.dumps({"host": socket.gethostname(), "pid": os.getppid()}))
    report = sweep.run_sweep([run], root, run_fn=toy_train, progress=False)
    assert [r.status for r in report.results] == ["busy"] and not report.ok
    assert f"process {os.getppid()}" in report.results[0].error and not (d / "train.csv").exists()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (d / ".lock").write_text(json.dumps({"host": socket.gethostname(), "pid": dead.pid}))
    report = sweep.run_sweep([run], root, run_fn=toy_train, progress=False)
    assert [r.status for r in report.results] == ["finished"] and not (d / ".lock").exists()


def test_archived_runs_are_skipped_and_loaded_on_a_machine_with_an_empty_cache(tmp_path):
    runs = toy_runs(tmp_path)
    root, archive = tmp_path / "runs", tmp_path / "results" / "runs"
    report = sweep.run_sweep(runs, root, run_fn=toy_train, progress=False, archive=archive)
    assert report.ok and len(report.ran) == 2
    for r in runs:
        kept = {p.name for p in sweep.run_dir(archive, r).iterdir()}
        assert {"run.json", "done.json", "provenance.json", "train.csv", "eval.csv"} <= kept
        assert "checkpoints" not in kept and not any(n.startswith(".") for n in kept)
    before = sweep.load_evals(runs, root)
    # A fresh machine: the run cache is gone, the archive (in git) is there.
    import shutil

    shutil.rmtree(root)
    assert [sweep.run_status(root, r) for r in runs] == ["new", "new"]
    assert [sweep.run_status(root, r, archive) for r in runs] == ["finished", "finished"]
    again = sweep.run_sweep(runs, root, run_fn=toy_train, progress=False, archive=archive)
    assert len(again.skipped) == 2 and not again.ran
    after = sweep.load_evals(runs, root, archive=archive)
    pd.testing.assert_frame_equal(before, after)
    assert sweep.load_evals(runs, root).empty  # without the archive nothing is found


def test_a_neutral_setting_at_its_neutral_value_keeps_run_ids(tmp_path, monkeypatch):
    runs = toy_runs(tmp_path, agents=("sharsa",))
    run = runs[0]
    before = run.id
    # A setting added later at its neutral value (here: a made-up training field) is left out.
    monkeypatch.setitem(sweep.NEUTRAL_SETTINGS, "train", {"new_option": "old behaviour"})
    same = sweep.Run(**{**run.__dict__, "train": {**run.train, "new_option": "old behaviour"}})
    other = sweep.Run(**{**run.__dict__, "train": {**run.train, "new_option": "new behaviour"}})
    assert same.id == before and other.id != before


def test_provenance_is_the_tree_the_run_started_from(tmp_path, monkeypatch):
    """A run records the commit it started from; a tree changed while it trained is flagged."""
    from hr import provenance

    states = iter([{"commit": "aaa", "dirty": False, "dirty_files": []},
                   {"commit": "bbb", "dirty": True, "dirty_files": ["hr/train.py"]}])
    monkeypatch.setattr(provenance, "git_commit", lambda root=None: next(states))
    run = toy_runs(tmp_path, agents=("fbc",))[0]
    report = sweep.run_sweep([run], tmp_path / "runs", run_fn=toy_train, progress=False)
    assert report.ok
    prov = json.loads((sweep.run_dir(tmp_path / "runs", run) / "provenance.json").read_text())
    assert (prov["commit"], prov["dirty"]) == ("aaa", False)
    assert prov["changed_during_run"] is True
    assert prov["at_finish"] == {"commit": "bbb", "dirty": True, "dirty_files": ["hr/train.py"]}
    assert prov["started_at"] <= prov["finished_at"]


@pytest.mark.parametrize("second_tree, changed", [
    ({"commit": "aaa", "dirty": False, "dirty_files": []}, False),  # resumed on the same code
    ({"commit": "aaa", "dirty": True, "dirty_files": ["hr/agents/sacbc.py"]}, True),  # edited
])
def test_a_run_resumed_in_a_later_session_names_the_code_of_each(tmp_path, monkeypatch,
                                                                 second_tree, changed):
    """The first session's tree is kept before it trains (sessions.json), so that the
    provenance of a run resumed in a later session names it (earlier_sessions) and a change of
    the code between the sessions is flagged; a run that started over holds none of it."""
    from hr import provenance

    first_tree = {"commit": "aaa", "dirty": False, "dirty_files": []}
    trees = iter([first_tree, second_tree, second_tree, first_tree, first_tree, first_tree])
    monkeypatch.setattr(provenance, "git_commit", lambda root=None: next(trees))
    (run,) = toy_runs(tmp_path, agents=("fbc",))
    root = tmp_path / "runs"

    def killed(r, d):
        raise RuntimeError("session ended")

    assert not sweep.run_sweep([run], root, run_fn=killed, progress=False).ok
    resumed = sweep.run_sweep([run], root, run_fn=lambda r, d: {"resumed_from": 20}, progress=False)
    assert resumed.ok
    d = sweep.run_dir(root, run)
    prov = json.loads((d / "provenance.json").read_text())
    assert [s["commit"] for s in prov["earlier_sessions"]] == ["aaa"]
    assert prov["earlier_sessions"][0]["dirty"] is False and "started_at" in prov["earlier_sessions"][0]
    assert (prov["commit"], prov["dirty"]) == (second_tree["commit"], second_tree["dirty"])
    assert prov["changed_during_run"] is changed
    assert len(json.loads((d / "sessions.json").read_text())) == 2

    # started over (no checkpoint): the earlier sessions' code is not the run's
    (other,) = toy_runs(tmp_path, agents=("sacbc",))
    assert not sweep.run_sweep([other], root, run_fn=killed, progress=False).ok
    assert sweep.run_sweep([other], root, run_fn=lambda r, d: {"resumed_from": None},
                           progress=False).ok
    prov = json.loads((sweep.run_dir(root, other) / "provenance.json").read_text())
    assert "earlier_sessions" not in prov and prov["changed_during_run"] is False


def test_eval_at_empty_keeps_run_ids_and_is_verified_in_old_done_files(tmp_path):
    """``eval_at`` (extra evaluation steps) at its neutral value () leaves every run id as it was;
    a done.json from before the logs were recorded is checked against the steps it adds."""
    run = real_runs(tmp_path)[0]
    assert run.train["eval_at"] == [] and "eval_at" not in run.identity()["train"]
    without = sweep.Run(**{**run.__dict__, "train": {k: v for k, v in run.train.items() if k != "eval_at"}})
    with_at = sweep.Run(**{**run.__dict__, "train": {**run.train, "eval_at": [10]}})
    assert without.id == run.id and with_at.id != run.id

    d = tmp_path / "old"
    d.mkdir()
    pd.DataFrame({"step": [20, 40, 60], "loss": 1.0}).to_csv(d / "train.csv", index=False)
    pd.DataFrame({"step": [1, 10, 30, 60], "success": 0.0}).to_csv(d / "eval.csv", index=False)
    (d / "done.json").write_text(json.dumps({"id": with_at.id}))
    assert sweep.verify_run(d, with_at) is None
    assert "eval.csv has 4 rows" in sweep.verify_run(d, run)


# --------------------------------------------------------------------------------------------
# Extending a finished run (hr.sweep.extend): a longer run starts from a shorter one's end

# The 30-step run logs and evaluates at 30; two shards swapped every 20 steps (the resumed run
# is on the second one and swaps back at 40); an eval_at step in each run.
EXTEND_TRAIN = dict(REAL_TRAIN, log_interval=10, replace_interval=20, eval_at=[5])


def extend_runs(tmp_path, **train):
    """The fbc run of :data:`EXTEND_TRAIN` (60 steps) with ``train`` settings changed."""
    return sweep.expand(["fbc"], ["puzzle-3x3"], [2], [0], common_overrides=SMALL_NETS,
                        train={**EXTEND_TRAIN, **train}, data=TINY_DATA,
                        dataset_root=tmp_path / "datasets", execution={"progress": False})[0]


def snapshot(d: Path) -> dict:
    import hashlib

    return {p.relative_to(d).as_posix(): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(d.rglob("*")) if p.is_file()}


def csv_without_time(path: Path) -> pd.DataFrame:
    df = pd.read_csv(path, dtype=str)
    return df[[c for c in df.columns if not c.startswith("time/")]]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A finished 30-step run in ``root`` (with its checkpoint of step 30), and ``base``."""
    base = tmp_path_factory.mktemp("extend")
    short = extend_runs(base, steps=30)
    root = base / "runs"
    report = sweep.run_sweep([short], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    return base, root, short


def test_an_extended_run_is_the_longer_run_bit_for_bit(short_run, tmp_path, capsys):
    from hr.checkpoints import Manager

    base, root, short = short_run
    long = extend_runs(base, eval_at=[5, 45])
    assert long.id != short.id
    before = snapshot(sweep.run_dir(root, short))
    report = sweep.run_sweep([long], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    assert f"extends the finished run {short.id} from its step 30" in capsys.readouterr().err
    summary = report.ran[0].summary
    assert summary["resumed_from"] == 30
    # Steps 1-30 were trained by the short run: its provenance, and the code is this tree's.
    short_prov = json.loads((sweep.run_dir(root, short) / "provenance.json").read_text())
    assert summary["extended_from"] == {
        "id": short.id, "step": 30, "code_changed": False,
        **{k: short_prov[k] for k in ("commit", "dirty", "dirty_files", "versions", "device")}}
    d = sweep.run_dir(root, long)
    prov = json.loads((d / "provenance.json").read_text())
    assert prov["extended_from"] == summary["extended_from"]
    # Both trained on the same data, named by its content: the two shards and their val twins.
    from hr import data

    folder = long.data.folder
    assert prov["data_sha256"] == short_prov["data_sha256"] == summary["data_sha256"] == data.content_digest(
        [*data.shard_paths(folder, 2), *data.shard_paths(folder, 2, split="val")])
    assert not list(d.glob(".extend-*"))
    assert sweep.verify_run(d) is None and sweep.run_status(root, short) == "finished"
    assert snapshot(sweep.run_dir(root, short)) == before  # the short run is only read

    fresh = sweep.run_sweep([long], tmp_path / "fresh", progress=False)
    assert fresh.ok and fresh.ran[0].summary["resumed_from"] is None
    f = sweep.run_dir(tmp_path / "fresh", long)
    for name in ("train.csv", "eval.csv"):
        pd.testing.assert_frame_equal(csv_without_time(d / name), csv_without_time(f / name))
    assert list(pd.read_csv(d / "eval.csv").step) == [1, 5, 30, 45, 60]
    assert list(pd.read_csv(d / "train.csv").shard) == [0, 0, 1, 1, 0, 0]  # steps 1-20, 21-40, 41-60
    a, b = Manager(d / "checkpoints"), Manager(f / "checkpoints")
    try:
        import jax
        import numpy as np

        la, lb = (jax.tree_util.tree_leaves(m.raw_state(60)) for m in (a, b))
        assert len(la) == len(lb) and all(np.array_equal(x, y) for x, y in zip(la, lb))
    finally:
        a.close()
        b.close()


def test_no_extension_when_the_schedules_differ_or_the_checkpoint_is_gone(short_run, tmp_path):
    import shutil

    from hr.sweep import extend

    base, root, short = short_run
    src = sweep.run_dir(root, short)
    assert extend.extension_source(extend_runs(base), root, sweep.verify_run)[1:] == (src, None)
    # eval_at steps after the short run's end change nothing before it ...
    assert extend.extension_source(extend_runs(base, eval_at=[5, 40]), root, sweep.verify_run)[1:] == (src, None)
    # ... one before it would have been evaluated there; other settings are other runs.
    why = extend.extension_source(extend_runs(base, eval_at=[20]), root, sweep.verify_run)[2]
    assert "eval.csv steps up to 30 are not the longer run's (it has [5], it lacks [20])" in why
    assert extend.extension_source(extend_runs(base, eval_interval=20), root, sweep.verify_run) is None
    assert extend.extension_source(extend_runs(base, steps=30), root, sweep.verify_run) is None  # not longer
    # A copy without the checkpoint, or not finished, does not seed a run.
    other = tmp_path / "runs"
    shutil.copytree(src, other / short.id, ignore=shutil.ignore_patterns("checkpoints"))
    assert "checkpoint of step 30 is gone" in extend.extension_source(extend_runs(base), other, sweep.verify_run)[2]
    (other / short.id / "done.json").unlink()
    assert extend.extension_source(extend_runs(base), other, sweep.verify_run) is None


def test_extendable_keeps_the_extensions_a_kept_checkpoint_seeds(short_run, tmp_path):
    import shutil

    base, _, short = short_run
    runs = [short, extend_runs(base, eval_at=[5, 45]), extend_runs(base, eval_interval=20)]
    long = runs[1]  # the 60-step twin; runs[2] (other settings) extends nothing

    def kept(root):
        return sweep.extendable(runs, root, {r.id: sweep.run_status(root, r) for r in runs})

    here = tmp_path / "here"
    copied_short_run(short_run, here)
    assert kept(here) == [long]
    # on another machine the copy has no checkpoint: the twin would train steps 1-30 again
    gone = tmp_path / "gone"
    src = copied_short_run(short_run, gone)
    shutil.rmtree(src / "checkpoints")
    assert kept(gone) == []
    # a twin seeded and cut short (its own checkpoint at step 30) resumes from its own
    (gone / long.id).mkdir()
    shutil.copytree(sweep.run_dir(short_run[1], short) / "checkpoints", gone / long.id / "checkpoints")
    assert kept(gone) == [long]
    # finished runs are never started again
    assert sweep.extendable(runs, here, {r.id: "finished" for r in runs}) == []


def copied_short_run(short_run, root: Path, **provenance) -> Path:
    """A copy of the short run in ``root``, its provenance.json changed by ``provenance``."""
    import shutil

    _, src_root, short = short_run
    src = shutil.copytree(sweep.run_dir(src_root, short), root / short.id)
    prov = json.loads((src / "provenance.json").read_text())
    (src / "provenance.json").write_text(json.dumps({**prov, **provenance}))
    return src


def test_an_extension_names_another_commit_and_replaces_a_partial_session(short_run, tmp_path, capsys):
    """Steps 1-30 trained at another commit: the seed's line names it and extended_from records
    it (the code counts as changed: the commit is unknown here); a session of the longer run
    cut short before step 30 (its checkpoint of step 10, rows up to 40) is replaced by the seed,
    nothing of it left."""
    from hr.checkpoints import Manager

    base, _, short = short_run
    root = tmp_path / "runs"
    src = copied_short_run(short_run, root, commit="abc1234" + "0" * 33, dirty=False, dirty_files=[])
    long = extend_runs(base)
    d = sweep.run_dir(root, long)
    d.mkdir(parents=True)

    class Fake:
        def state(self):
            return {"w": [0.0, 1.0]}

    m = Manager(d / "checkpoints")
    m.save(10, Fake(), {"step": 10, "shard": 0})
    m.close()
    pd.DataFrame({"step": [10, 20, 30, 40], "train/loss": 9.0}).to_csv(d / "train.csv", index=False)
    pd.DataFrame({"step": [1, 5, 30], "eval/overall_success": 9.0}).to_csv(d / "eval.csv", index=False)

    report = sweep.run_sweep([long], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    err = capsys.readouterr().err
    assert (f"extends the finished run {short.id} from its step 30, in place of its own checkpoint of "
            "step 10 (its first 30 steps were trained at commit abc1234)") in err
    summary = report.ran[0].summary
    assert summary["resumed_from"] == 30
    ext = summary["extended_from"]
    assert (ext["id"], ext["step"], ext["commit"], ext["code_changed"]) == (short.id, 30, "abc1234" + "0" * 33, True)
    assert json.loads((d / "provenance.json").read_text())["extended_from"] == ext
    assert sorted(p.name for p in (d / "checkpoints").iterdir() if p.name.isdigit()) == ["30", "60"]
    assert not list(d.glob(".extend-*"))
    assert list(pd.read_csv(d / "train.csv").step) == [10, 20, 30, 40, 50, 60]
    assert list(pd.read_csv(d / "eval.csv").step) == [1, 5, 30, 60]
    for name in ("train.csv", "eval.csv"):  # rows 1-30 are the short run's, byte for byte
        rows = (d / name).read_text().splitlines()
        assert rows[:len((src / name).read_text().splitlines())] == (src / name).read_text().splitlines()
    assert sweep.verify_run(d) is None


def test_a_seed_recorded_before_origins_were_finishes_with_the_short_runs_origin(short_run, tmp_path):
    """A seed record of an older version holds only the short run's id and step: the run, resumed
    after it trained its last step, finishes and takes the commit, versions and device from the
    short run's own provenance (the folder beside it)."""
    _, _, short = short_run
    root = tmp_path / "runs"
    src = copied_short_run(short_run, root)
    long = extend_runs(short_run[0])
    assert sweep.run_sweep([long], root, progress=False).ok
    d = sweep.run_dir(root, long)
    for name in ("done.json", "provenance.json"):  # stopped after its last step, before it finished
        (d / name).unlink()
    (d / "extended.json").write_text(json.dumps({"id": short.id, "step": 30}) + "\n")
    report = sweep.run_sweep([long], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    ext = report.ran[0].summary["extended_from"]
    short_prov = json.loads((src / "provenance.json").read_text())
    assert (ext["id"], ext["step"], ext["code_changed"]) == (short.id, 30, False)
    assert {k: ext[k] for k in ("commit", "versions", "device")} == {
        k: short_prov[k] for k in ("commit", "versions", "device")}
    # without the short run's folder its origin is unknown, and the code counts as changed
    from hr.sweep import extend

    assert extend.code_changed({"id": short.id, "step": 30}, {"commit": short_prov["commit"], "dirty": False,
                                                              "dirty_files": []})


def test_a_seed_that_does_not_restore_trains_from_the_start(short_run, tmp_path, monkeypatch, capsys):
    """A copied checkpoint that is damaged (read back before it is used) or incomplete (the
    checkpoint manager does not see it) is not resumed from: the run trains from step 0 and its
    summary has no extended_from."""
    import shutil

    from hr.sweep import extend

    base, _, short = short_run
    long = extend_runs(base)

    def damaged(src, dst):
        shutil.copytree(src, dst)
        for p in (Path(dst) / "agent").rglob("*"):
            if p.is_file():
                p.write_bytes(b"")

    root = tmp_path / "damaged"
    copied_short_run(short_run, root)
    monkeypatch.setattr(extend, "_copy_checkpoint", damaged)
    report = sweep.run_sweep([long], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    assert "trains from the start, not from the finished run" in capsys.readouterr().err
    summary = report.ran[0].summary
    assert summary["resumed_from"] is None and "extended_from" not in summary
    d = sweep.run_dir(root, long)
    assert "extended_from" not in json.loads((d / "provenance.json").read_text())
    assert not (d / extend.EXTENDED).exists() and not list(d.glob(".extend-*"))
    monkeypatch.undo()

    real_seed = extend.seed

    def incomplete(d, short, src):  # the copy lands as a checkpoint that was never finished
        record = real_seed(d, short, src)
        os.rename(d / "checkpoints" / "30", d / "checkpoints" / "30.orbax-checkpoint-tmp-0")
        return record

    root = tmp_path / "incomplete"
    copied_short_run(short_run, root)
    monkeypatch.setattr(extend, "seed", incomplete)
    report = sweep.run_sweep([long], root, progress=False)
    assert report.ok and len(report.ran) == 1, str(report)
    summary = report.ran[0].summary
    assert summary["resumed_from"] is None and "extended_from" not in summary
    d = sweep.run_dir(root, long)
    assert not (d / extend.EXTENDED).exists()
    assert list(pd.read_csv(d / "eval.csv").step) == [1, 5, 30, 60] and sweep.verify_run(d) is None


def test_schedule_refusal_names_what_differs_before_the_short_runs_end():
    from hr.sweep.extend import schedule_refusal

    common = dict(log_interval=10_000, save_interval=10_000, eval_interval=20_000, eval_from=80_000,
                  replace_interval=1000)
    assert schedule_refusal({**common, "steps": 120_000, "eval_at": [20_000]},
                            {**common, "steps": 200_000, "eval_at": [20_000]}) is None
    assert "not fewer" in schedule_refusal({**common, "steps": 200_000}, {**common, "steps": 120_000})
    # The short run logged at its last step, the longer one does not log there.
    why = schedule_refusal({**common, "steps": 125_000}, {**common, "steps": 200_000})
    assert "train.csv steps up to 125,000" in why and "it has [125000]" in why
    why = schedule_refusal({**common, "steps": 120_000, "eval_at": [20_000]}, {**common, "steps": 200_000})
    assert "eval.csv" in why and "it has [20000]" in why
    assert "save_interval" in schedule_refusal({**common, "steps": 100}, {**common, "steps": 200,
                                                                          "save_interval": 50})


def test_a_seed_cut_short_leaves_no_checkpoint(short_run, tmp_path, monkeypatch):
    """The checkpoint is the last thing a seed puts in place: a seed that fails before leaves a
    folder that has none (the next start seeds it again) and the short run as it was."""
    from hr.sweep import extend

    base, root, short = short_run
    src = sweep.run_dir(root, short)
    before = snapshot(src)
    d = tmp_path / "long"
    d.mkdir()

    def fail(a, b):
        raise OSError("disk full")

    monkeypatch.setattr(extend.os, "rename", fail)
    with pytest.raises(OSError, match="disk full"):
        extend.seed(d, short, src)
    assert not (d / "checkpoints" / "30").exists() and not list(d.glob(".extend-*"))
    monkeypatch.undo()
    record = extend.seed(d, short, src)
    assert (record["id"], record["step"]) == (short.id, 30) and record == json.loads((d / extend.EXTENDED).read_text())
    assert record["commit"] == json.loads((src / "provenance.json").read_text())["commit"]
    assert (d / "checkpoints" / "30" / "agent").is_dir()
    assert (d / "train.csv").read_bytes() == (src / "train.csv").read_bytes()
    assert snapshot(src) == before
