"""The training loop: resume, learning, the command line, non-finite losses."""

import csv
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr import methods
from hr.agents.fbc import FBC
from hr.checkpoints import same_state
from hr.config import ConfigError
from hr.methods import Method
from hr.train import (
    NonFiniteLossError,
    TrainConfig,
    _events,
    _next_stop,
    main,
    resolve,
    sampling_config,
    train,
)

ENV = "pointmaze-medium-navigate-oraclerep-v0"
TINY = dict(actor_hidden=[32, 32], value_hidden=[32, 32], subgoal_steps=5)  # n-step SAC+BC
SHARSA_TINY = dict(TINY, num_samples=4)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    """Two generated pointmaze shards of 6 episodes x 101 rows (+ 1 validation episode)."""
    from hr.envs.generate import generate

    out = tmp_path_factory.mktemp("pointmaze")
    generate("pointmaze-medium", out, num_shards=2, episodes_per_shard=6, episode_length=101,
             seed=0, progress=False)
    return out


def run_cfg(data_dir, out, **kw):
    base = dict(env=ENV, data=str(data_dir), agent="nsacbc", out=str(out), steps=60,
                batch_size=16, log_interval=10, save_interval=20, eval_interval=30,
                replace_interval=25, steps_per_call=1000, eval_episodes=1, eval_max_steps=15,
                progress=False)
    base.update(kw)
    return TrainConfig(**base)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: v for k, v in r.items() if not k.startswith("time/")} for r in rows]


@pytest.mark.slow  # minutes on 2 cores: in the slow test command
def test_resume_matches_uninterrupted_run(data_dir, tmp_path):
    whole = train(run_cfg(data_dir, tmp_path / "whole"), TINY)
    # Killed after step 50: the checkpoint is at 40 and the CSV already has the row of 50.
    part = train(run_cfg(data_dir, tmp_path / "part"), TINY, stop_after=50)
    assert part.steps == 50
    assert [int(r["step"]) for r in read_csv(tmp_path / "part" / "train.csv")][-1] == 50
    again = train(run_cfg(data_dir, tmp_path / "part"), TINY)
    assert again.resumed_from == 40 and again.steps == 60

    for name in ("train.csv", "eval.csv"):
        a, b = read_csv(tmp_path / "whole" / name), read_csv(tmp_path / "part" / name)
        steps = [int(r["step"]) for r in b]
        assert steps == sorted(set(steps)), f"{name}: gaps or duplicates {steps}"
        assert a == b, name
    assert [int(r["step"]) for r in read_csv(tmp_path / "whole" / "eval.csv")] == [1, 30, 60]
    assert {r["shard"] for r in read_csv(tmp_path / "whole" / "train.csv")} == {"0", "1"}
    assert same_state(whole.agent, again.agent)

    # A finished run started again does nothing and keeps its files.
    done = train(run_cfg(data_dir, tmp_path / "part"), TINY)
    assert done.resumed_from == 60 and read_csv(tmp_path / "part" / "train.csv") == \
        read_csv(tmp_path / "whole" / "train.csv")


def test_resume_refuses_other_settings(data_dir, tmp_path):
    train(run_cfg(data_dir, tmp_path / "r", steps=10, eval_interval=0), TINY)
    with pytest.raises(ConfigError, match="train.seed"):
        train(run_cfg(data_dir, tmp_path / "r", steps=10, eval_interval=0, seed=3), TINY)


@pytest.mark.slow  # minutes on 2 cores: in the slow test command
def test_sharsa_losses_fall(data_dir, tmp_path):
    result = train(run_cfg(data_dir, tmp_path / "learn", agent="sharsa", steps=400,
                           log_interval=50, batch_size=64, eval_interval=0, save_interval=400),
                   dict(SHARSA_TINY, actor_hidden=[64, 64], value_hidden=[64, 64]))
    rows = result.train_rows
    first, last = rows[0], rows[-1]
    for k in ("train/high_actor/flow_loss", "train/low_actor/flow_loss",
              "val/high_actor/flow_loss"):
        assert float(last[k]) < 0.8 * float(first[k]), (k, first[k], last[k])
    # BCE value losses have a floor (the targets' entropy): they fall, by less
    for k in ("train/high_value/loss", "train/high_critic/loss"):
        assert float(last[k]) < 0.95 * float(first[k]), (k, first[k], last[k])


class _NaNAfterThree(FBC):
    """Flow BC whose loss turns NaN from its 4th update on."""

    def total_loss(self, params, batch, key):
        loss, info = super().total_loss(params, batch, key)
        bad = jnp.where(self.step >= 3, jnp.nan, 1.0)
        return loss * bad, {**info, "actor/flow_loss": info["actor/flow_loss"] * bad}


def test_non_finite_loss_stops_naming_loss_and_step(data_dir, tmp_path):
    methods.register(Method("nanfbc", "NaN flow BC", _NaNAfterThree, methods.STANDARD, "-",
                            "#000000", "x", task_actor_goals=False))
    try:
        with pytest.raises(NonFiniteLossError, match=r"step 4: 'actor/flow_loss' = nan"):
            train(run_cfg(data_dir, tmp_path / "nan", agent="nanfbc", eval_interval=0),
                  dict(actor_hidden=[8]))
    finally:
        methods.unregister("nanfbc")


def test_chunks_end_on_every_event():
    cfg = TrainConfig(env=ENV, steps=100, log_interval=30, save_interval=40, eval_interval=45,
                      replace_interval=25, steps_per_call=1000, progress=False)
    is_event = _events(cfg, 25)
    stops, step = [], 0
    while step < cfg.steps:
        step = _next_stop(step, cfg, is_event)
        stops.append(step)
    assert stops == [1, 25, 30, 40, 45, 50, 60, 75, 80, 90, 100]
    small = TrainConfig(env=ENV, steps=10, log_interval=100, save_interval=100,
                        eval_interval=0, replace_interval=0, steps_per_call=4)
    is_event = _events(small, 0)
    assert [_next_stop(s, small, is_event) for s in (0, 1, 5, 9)] == [1, 5, 9, 10]


def test_sampling_config_maps_paper_ratios():
    from hr.methods import agent_config

    s = sampling_config(agent_config("sharsa", "puzzle-4x5"))
    assert (s.value_p_curgoal, s.value_p_trajgoal, s.value_p_randomgoal) == (0.2, 0.5, 0.3)
    assert not s.value_geom_sample and s.actor_geom_sample
    assert (s.actor_p_trajgoal, s.actor_p_randomgoal, s.subgoal_steps) == (0.5, 0.5, 25)
    c = sampling_config(agent_config("crl", "cube-octuple"))
    assert c.value_geom_sample and c.value_p_trajgoal == 1.0 and c.discount == 0.999
    assert sampling_config(agent_config("iql")).gc_negative


@pytest.mark.parametrize("overrides, message", [
    (["--agent", "sarsa"], "unknown: 'sarsa'"),
    (["--env", "cube-nonuple-play-oraclerep-v0"], "unknown cube variant 'nonuple'"),
    (["--env", "cube-double-play-oraclerep-v7"], "unknown environment"),
    (["--env", "puzzle-3x3-play"], "parameter 'env'"),
    (["alpah=0.3"], "unknown parameter 'alpah'"),
    (["num_samples=many"], "'num_samples' must be an integer"),
    (["steps=ten"], "'steps' must be an integer"),
    (["agent.actor_hidden=3"], "'actor_hidden' must be a list"),
    # Meaningless values (issue 13, case 5): each named, nothing run
    (["eval_max_steps=-5"], "'eval_max_steps' must be >= 1"),
    (["eval_temperature=.nan"], "'eval_temperature' must be a finite number, got nan"),
    (["eval_temperature=-1"], "'eval_temperature' must be >= 0"),
    (["weight_decay=.inf"], "'weight_decay' must be a finite number, got inf"),
    (["high_alpha=.inf"], "'high_alpha' must be a finite number"),
    (["lr=-.inf"], "'lr' must be a finite number"),
    (["seed=4294967296"], "'seed' must be in [0, 2^32)"),
    (["seed=-1"], "'seed' must be in [0, 2^32)"),
    (["--agent", "sacbc", "actor_init_scale=.nan"], "'actor_init_scale' must be a finite"),
    (["--agent", "sacbc", "actor_init_scale=0"], "'actor_init_scale' must be > 0"),
    (["--agent", "sacbc", "alpha=.inf"], "'alpha' must be a finite number"),
    (["--agent", "fql", "alpha=-1"], "'alpha' must be >= 0"),
    (["--agent", "hiql", "low_alpha=-1"], "'low_alpha' must be >= 0"),
])
def test_cli_rejects_bad_settings_before_any_work(data_dir, tmp_path, capsys, overrides,
                                                  message):
    out = tmp_path / "never"
    argv = ["--env", ENV, "--data", str(data_dir), "--agent", "sharsa", "--out", str(out)]
    code = main(argv + overrides)
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("error: ") and err.count("\n") == 1
    assert not out.exists()


def test_cli_rejects_missing_data_and_yaml_keys(tmp_path, capsys):
    assert main(["--env", ENV, "--data", str(tmp_path / "nope"), "--agent", "fbc"]) == 2
    assert "does not exist" in capsys.readouterr().err
    cfg = tmp_path / "run.yaml"
    cfg.write_text("agent: fbc\nagent_config:\n  flow_stepz: 3\n")
    assert main(["--config", str(cfg), "--env", ENV, "--data", str(tmp_path)]) == 2
    assert "flow_stepz" in capsys.readouterr().err


def test_resolve_routes_keys():
    cfg, agent = resolve({"agent": "sacbc", "env": ENV, "agent_config": {"alpha": 0.5}},
                         ["steps=7", "agent.num_qs=4", "value_loss=squared"])
    assert cfg.steps == 7 and agent.alpha == 0.5 and agent.num_qs == 4
    assert agent.value_loss == "squared" and agent.q_agg == "mean"  # navigation: mean


def test_cli_trains_from_the_command_line(data_dir, tmp_path):
    out = tmp_path / "cli"
    proc = subprocess.run(
        [sys.executable, "-m", "hr.train", "--env", ENV, "--data", str(data_dir), "--shards",
         "1", "--agent", "fbc", "--out", str(out), "steps=5", "log_interval=5",
         "eval_interval=0", "batch_size=8", "progress=false", "actor_hidden=[16]"],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "5 steps" in proc.stdout
    assert [r["step"] for r in read_csv(out / "train.csv")] == ["5"]


def test_csv_log_truncates_and_drops_cut_off_rows(tmp_path):
    from hr.train import CsvLog

    path = tmp_path / "t.csv"
    log = CsvLog(path)
    for step in (1, 10, 20):
        log.write({"step": step, "loss": step / 10})
    with path.open("a") as f:
        f.write("2")  # a row cut short by a kill
    log = CsvLog(path)
    log.truncate(10)
    assert [r["step"] for r in log.rows()] == ["1", "10"]
    log.write({"step": 20, "loss": 2.0})
    assert [r["step"] for r in CsvLog(path).rows()] == ["1", "10", "20"]


@pytest.mark.slow
def test_sigkill_at_any_moment_then_restart_matches(data_dir, tmp_path):
    """The real thing: ``kill -9`` a command-line run mid-way, start it again, compare."""
    import os
    import signal
    import time

    from hr.checkpoints import Manager

    def command(out):
        return [sys.executable, "-m", "hr.train", "--env", ENV, "--data", str(data_dir),
                "--agent", "fbc", "--out", str(out), "steps=300", "log_interval=10",
                "save_interval=50", "eval_interval=0", "batch_size=16", "steps_per_call=10",
                "replace_interval=70", "actor_hidden=[16]", "progress=false"]

    whole, cut = tmp_path / "whole", tmp_path / "cut"
    subprocess.run(command(whole), check=True, capture_output=True, timeout=600)
    proc = subprocess.Popen(command(cut), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 600
    while not (cut / "checkpoints" / "100").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # somewhere after the checkpoint of 100, mid-chunk or mid-write
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (cut / "checkpoints").exists()
    subprocess.run(command(cut), check=True, capture_output=True, timeout=600)

    assert read_csv(whole / "train.csv") == read_csv(cut / "train.csv")
    steps = [int(r["step"]) for r in read_csv(cut / "train.csv")]
    assert steps == list(range(10, 301, 10))
    a, b = Manager(whole / "checkpoints"), Manager(cut / "checkpoints")
    la = jax.tree_util.tree_leaves(a.raw_state(300))
    lb = jax.tree_util.tree_leaves(b.raw_state(300))
    assert len(la) == len(lb) and all(np.array_equal(x, y) for x, y in zip(la, lb))


def test_evaluations_start_at_eval_from():
    from hr.train import _is_eval_step

    def steps(**kw):
        cfg = TrainConfig(env=ENV, steps=100, eval_interval=20, **kw)
        return [s for s in range(1, 101) if _is_eval_step(s, cfg)]

    assert steps() == [1, 20, 40, 60, 80, 100]
    assert steps(eval_from=50) == [60, 80, 100]
    assert steps(eval_from=60) == [60, 80, 100]
    with pytest.raises(ConfigError, match="eval_from"):
        TrainConfig(env=ENV, eval_from=0).validate()


def test_eval_at_adds_evaluations_to_the_schedule():
    from hr.train import _is_eval_step, logged_steps

    def steps(**kw):
        cfg = TrainConfig(**{"env": ENV, "steps": 120, "eval_interval": 20, **kw})
        cfg.validate()
        got = [s for s in range(1, 121) if _is_eval_step(s, cfg)]
        assert got == logged_steps(120, 10, cfg.eval_interval, cfg.eval_from, cfg.eval_at)[1]
        return got

    assert steps(eval_from=80, eval_at=(20,)) == [20, 80, 100, 120]
    assert steps(eval_at=(5, 20)) == [1, 5, 20, 40, 60, 80, 100, 120]
    assert steps(eval_interval=0, eval_at=(7, 120)) == [7, 120]
    cfg = TrainConfig(env=ENV, steps=100, log_interval=50, save_interval=50, eval_interval=0,
                      replace_interval=0, eval_at=(7, 33))
    is_event = _events(cfg, 0)
    stops, step = [], 0
    while step < cfg.steps:
        step = _next_stop(step, cfg, is_event)
        stops.append(step)
    assert stops == [1, 7, 33, 50, 100]
    for bad in ((0,), (121,), (30, 20), (20, 20), (True,)):
        with pytest.raises(ConfigError, match="parameter 'eval_at'"):
            TrainConfig(env=ENV, steps=120, eval_at=bad).validate()


def test_a_run_with_eval_at_evaluates_at_exactly_those_steps(data_dir, tmp_path):
    import json

    cfg = run_cfg(data_dir, tmp_path / "r", steps=40, eval_interval=20, eval_from=40, eval_at=(10,),
                  save_interval=40)
    train(cfg, TINY)
    assert [int(r["step"]) for r in read_csv(tmp_path / "r" / "eval.csv")] == [10, 40]
    with pytest.raises(ConfigError, match="train.eval_at"):
        train(run_cfg(data_dir, tmp_path / "r", steps=40, eval_interval=20, eval_from=40,
                      save_interval=40), TINY)
    # A run folder from before eval_at existed (no such key in its config.json) is the same run
    # as one at its neutral value (): started again, the finished run does nothing.
    path = tmp_path / "r" / "config.json"
    record = json.loads(path.read_text())
    record["train"].pop("eval_at")
    record["train"]["eval_from"] = 1
    path.write_text(json.dumps(record))
    again = train(run_cfg(data_dir, tmp_path / "r", steps=40, eval_interval=20, eval_from=1,
                          save_interval=40), TINY)
    assert again.resumed_from == 40 and again.steps == 40


# --------------------------------------------------------------------------------------------
# Issue 13: one writer per run folder, checked inputs, one-line errors (exit 2)


HOLD = """
import sys, time
from hr import locks
with locks.hold(sys.argv[1], "training elsewhere"):
    print("held", flush=True)
    time.sleep(600)
"""


def test_a_run_folder_held_by_a_live_process_is_refused_and_a_killed_ones_taken_over(
        data_dir, tmp_path, capsys):
    import os
    import signal

    out = tmp_path / "run"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD, str(out)], stdout=subprocess.PIPE,
                              text=True)
    assert holder.stdout.readline().strip() == "held"
    argv = ["--env", ENV, "--data", str(data_dir), "--agent", "fbc", "--out", str(out),
            "steps=5", "log_interval=5", "eval_interval=0", "batch_size=8", "progress=false",
            "actor_hidden=[16]"]
    try:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"in use by process {holder.pid} (training elsewhere" in err
        assert err.startswith("error: ") and err.count("\n") == 1
        assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing written
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert main(argv) == 0  # the dead holder's lock is stale: taken over
    assert [r["step"] for r in read_csv(out / "train.csv")] == ["5"]
    assert not (out / ".lock").exists() and os.getpid()


@pytest.fixture()
def bad_data(data_dir, tmp_path):
    """A copy of the dataset folder and a function that rewrites one array of its shard 0."""
    import shutil

    folder = tmp_path / "data"
    shutil.copytree(data_dir, folder)
    shard = sorted(p for p in folder.glob("*.npz") if not p.name.endswith("-val.npz"))[0]

    def rewrite(change):
        with np.load(shard) as f:
            arrays = {k: f[k] for k in f.files}
        change(arrays)
        with open(shard, "wb") as f:
            np.savez(f, **arrays)

    return folder, shard, rewrite


def _cli_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


def _argv(data, out, *extra):
    return ["--env", ENV, "--data", str(data), "--agent", "fbc", "--out", str(out), "steps=5",
            "eval_interval=0", "batch_size=8", "progress=false", "actor_hidden=[16]", *extra]


def _set(key, value):
    def change(arrays):
        arrays[key] = value(arrays[key])
    return change


@pytest.mark.parametrize("change, message", [
    (_set("observations", lambda a: np.concatenate([a, a[:, :1]], 1)),
     "observations have 3 columns but pointmaze-medium-v0 observations have 2"),
    (_set("observations", lambda a: np.where(np.arange(len(a))[:, None] == 7, np.nan, a)),
     "non-finite value in 'observations' at index (7, 0)"),
    (_set("actions", lambda a: a[:-3]), "array lengths disagree"),
    (lambda arrays: arrays.pop("terminals"), "missing key 'terminals'"),
    (lambda arrays: arrays.pop("qpos"), "missing key 'qpos'"),  # the oracle reps need it
])
def test_bad_data_is_one_error_line_and_nothing_is_written(bad_data, tmp_path, capsys,
                                                          change, message):
    folder, shard, rewrite = bad_data
    rewrite(change)
    out = tmp_path / "out"
    err = _cli_error(_argv(folder, out), capsys)
    assert str(shard) in err and message in err
    assert not out.exists()


def test_wrong_width_fails_before_compiling(bad_data, tmp_path, monkeypatch, capsys):
    import hr.train

    folder, _, rewrite = bad_data
    rewrite(_set("observations", lambda a: a[:, :1]))
    monkeypatch.setattr(hr.train, "compiled_functions", lambda *a: pytest.fail("compiled"))
    assert "observations have 1 columns" in _cli_error(_argv(folder, tmp_path / "o"), capsys)


def test_files_that_are_not_shards(bad_data, tmp_path, capsys):
    folder, shard, _ = bad_data
    out = tmp_path / "out"
    size = shard.stat().st_size
    shard.write_bytes(shard.read_bytes()[: size // 2])  # truncated
    err = _cli_error(_argv(folder, out), capsys)
    assert f"{shard}: truncated or corrupt file (not a complete .npz archive" in err
    shard.write_text("observations,actions\n1,2\n")  # a text file named .npz
    assert f"{shard}: truncated or corrupt file (not a complete .npz archive" in _cli_error(_argv(folder, out), capsys)
    shard.unlink()  # the train file gone, its val twin left: the next shard is the first
    (folder / "extra.npz").write_bytes(b"")
    (folder / "extra-val.npz").write_bytes(b"")
    assert "extra.npz: truncated or corrupt file (not a complete .npz" in _cli_error(_argv(folder, out), capsys)
    assert not out.exists()


def test_a_missing_validation_twin(bad_data, tmp_path, capsys):
    folder, shard, _ = bad_data
    from hr.data import val_path

    val_path(shard).unlink()
    assert "validation twin" in _cli_error(_argv(folder, tmp_path / "o"), capsys)


def test_bad_data_found_at_rotation_is_one_error_line(bad_data, tmp_path, capsys):
    folder, _, _ = bad_data
    second = sorted(p for p in folder.glob("*.npz") if not p.name.endswith("-val.npz"))[1]
    with np.load(second) as f:
        arrays = {k: f[k] for k in f.files}
    arrays["actions"][3] = np.inf
    with open(second, "wb") as f:
        np.savez(f, **arrays)
    err = _cli_error(_argv(folder, tmp_path / "o", "steps=30", "replace_interval=10",
                           "log_interval=10"), capsys)
    assert f"{second}: non-finite value in 'actions' at index (3, 0)" in err


def test_malformed_yaml_and_other_settings_in_the_folder(data_dir, tmp_path, capsys):
    cfg = tmp_path / "run.yaml"
    cfg.write_text("agent: fbc\nsteps: [5\n")
    err = _cli_error(["--config", str(cfg), "--env", ENV, "--data", str(data_dir)], capsys)
    assert f"{cfg}: malformed YAML at line" in err
    cfg.write_bytes(b"\xff\xfe steps: 3")
    assert "run.yaml" in _cli_error(["--config", str(cfg)], capsys)
    out = tmp_path / "r"
    assert main(_argv(data_dir, out)) == 0
    config = (out / "config.json").read_text()
    err = _cli_error(_argv(data_dir, out, "seed=3"), capsys)
    assert "holds a run with other settings (train.seed)" in err
    assert (out / "config.json").read_text() == config
    assert not list(out.glob(".*.tmp"))
    # A log with a gap before the newest checkpoint (two writers once shared the folder)
    rows = (out / "train.csv").read_text().splitlines()
    (out / "train.csv").write_text(rows[0] + "\n")
    err = _cli_error(_argv(data_dir, out), capsys)
    assert "train.csv has no rows but the newest checkpoint is of step 5" in err


@pytest.mark.slow
def test_two_processes_started_together_on_one_folder(data_dir, tmp_path):
    """Issue 13, case 1 as reported: one trains, the other stops with one error line naming
    it, and the CSV has every step once, in order."""
    out = tmp_path / "both"
    command = [sys.executable, "-m", "hr.train", "--env", ENV, "--data", str(data_dir),
               "--agent", "fbc", "--out", str(out), "steps=200", "log_interval=10",
               "save_interval=50", "eval_interval=0", "batch_size=16", "steps_per_call=10",
               "actor_hidden=[16]", "progress=false"]
    procs = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    results = [(p.pid, p.wait(timeout=600), p.stderr.read()) for p in procs]
    codes = sorted(code for _, code, _ in results)
    assert codes == [0, 2], results
    winner = next(pid for pid, code, _ in results if code == 0)
    (loser_err,) = [err for _, code, err in results if code == 2]
    assert loser_err.startswith(f"error: {out} is in use by process {winner} (training")
    assert loser_err.count("\n") == 1
    assert [int(r["step"]) for r in read_csv(out / "train.csv")] == list(range(10, 201, 10))
