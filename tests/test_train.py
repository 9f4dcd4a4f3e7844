"""The training loop: resume, learning, the command line, non-finite losses."""

import csv
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr.agents import AGENTS
from hr.agents.fbc import FBC
from hr.checkpoints import same_state
from hr.config import ConfigError
from hr.train import (
    NonFiniteLossError,
    TrainConfig,
    _actor_next_observations,
    _events,
    _next_stop,
    main,
    make_sampler,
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


def test_non_finite_loss_stops_naming_loss_and_step(data_dir, tmp_path, monkeypatch):
    monkeypatch.setitem(AGENTS, "nanfbc", _NaNAfterThree)
    _NaNAfterThree.Config = FBC.Config
    with pytest.raises(NonFiniteLossError, match=r"step 4: 'actor/flow_loss' = nan"):
        train(run_cfg(data_dir, tmp_path / "nan", agent="nanfbc", eval_interval=0),
              dict(actor_hidden=[8]))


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
    from hr.agents import agent_config

    s = sampling_config(agent_config("sharsa", "puzzle-4x5"))
    assert (s.value_p_curgoal, s.value_p_trajgoal, s.value_p_randomgoal) == (0.2, 0.5, 0.3)
    assert not s.value_geom_sample and s.actor_geom_sample
    assert (s.actor_p_trajgoal, s.actor_p_randomgoal, s.subgoal_steps) == (0.5, 0.5, 25)
    c = sampling_config(agent_config("crl", "cube-octuple"))
    assert c.value_geom_sample and c.value_p_trajgoal == 1.0 and c.discount == 0.999
    assert sampling_config(agent_config("iql")).gc_negative


def test_hiql_actor_next_observations_match_the_sampler():
    from hr.data import from_episodes

    rng = np.random.default_rng(1)
    obs = rng.normal(size=(120, 5)).astype(np.float32)
    term = np.zeros(120)
    term[39::40] = 1
    data = from_episodes(obs, term, goal_reps=obs[:, :2])
    from hr.agents import agent_config

    cfg = agent_config("hiql", "puzzle-4x5", subgoal_steps=7)
    sample = make_sampler(AGENTS["hiql"], cfg, 64)
    key = jax.random.PRNGKey(4)
    batch = sample(key, data)
    nxt = _actor_next_observations(key, data, sampling_config(cfg), 64)
    np.testing.assert_array_equal(np.asarray(nxt)[:, :2], batch["high_actor_targets"])
    np.testing.assert_array_equal(nxt, batch["high_actor_next_observations"])


@pytest.mark.parametrize("overrides, message", [
    (["--agent", "sarsa"], "unknown: 'sarsa'"),
    (["--env", "cube-nonuple-play-oraclerep-v0"], "unknown environment"),
    (["--env", "puzzle-3x3-play"], "parameter 'env'"),
    (["alpah=0.3"], "unknown parameter 'alpah'"),
    (["num_samples=many"], "'num_samples' must be an integer"),
    (["steps=ten"], "'steps' must be an integer"),
    (["agent.actor_hidden=3"], "'actor_hidden' must be a list"),
])
def test_cli_rejects_bad_settings_before_any_work(data_dir, tmp_path, capsys, overrides,
                                                  message):
    out = tmp_path / "never"
    argv = ["--env", ENV, "--data", str(data_dir), "--agent", "sharsa", "--out", str(out)]
    code = main(argv + overrides)
    assert code == 2
    assert message in capsys.readouterr().err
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
