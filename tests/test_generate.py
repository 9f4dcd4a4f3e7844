"""Play-data generation (docs/data.md), on tiny shards."""

from __future__ import annotations

import hashlib
import json
import os
import platform
import signal
import subprocess
import sys
import time

import numpy as np
import ogbench
import pytest

from hr import data
from hr.envs import generate as gen
from hr.envs import ogbench_envs as oe
from hr.tasks import Task

T = Task.parse

EPISODES, VAL_EPISODES, LENGTH = 2, 1, 25


def _make(task, out, shards=2, seed=0, **kw):
    return gen.generate(task, out, num_shards=shards, episodes_per_shard=EPISODES,
                        val_episodes=VAL_EPISODES, episode_length=LENGTH, seed=seed,
                        progress=False, **kw)


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _arrays(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    out = tmp_path_factory.mktemp("cube-double")
    report = _make("cube-double", out)
    return out, report


def test_shards_have_ogbench_layout(cube):
    out, report = cube
    assert report.dataset_name == "cube-double-play-v0"
    assert [r.index for r in report.made] == [0, 1] and report.skipped == []
    for i in (0, 1):
        train, val = gen.shard_paths(out, T("cube-double"), i)
        for path, eps in ((train, EPISODES), (val, VAL_EPISODES)):
            a = _arrays(path)
            assert set(a) == {"observations", "actions", "terminals", "qpos", "qvel"}
            assert a["observations"].dtype == np.float32 and a["terminals"].dtype == bool
            assert len(a["terminals"]) == eps * LENGTH
            # Exactly one terminal per episode, on its last row (max_episode_steps rows).
            assert np.flatnonzero(a["terminals"]).tolist() == [
                (e + 1) * LENGTH - 1 for e in range(eps)
            ]
            assert np.abs(a["actions"]).max() <= 1.0
            # qpos is the state *before* the step: its cube xyz must be the cube xyz inside the
            # same row's observation (cube 0 sits at observation columns 19:22, scaled).
            rep = (a["qpos"][:, 14:17] - np.array([0.425, 0.0, 0.0])) * 10.0
            np.testing.assert_allclose(rep, a["observations"][:, 19:22], atol=1e-5)
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary files


def test_ogbench_loads_generated_shard_unchanged(cube):
    out, _ = cube
    train, _ = gen.shard_paths(out, T("cube-double"), 0)
    raw = ogbench.load_dataset(str(train), compact_dataset=True)
    assert raw["observations"].shape == (EPISODES * LENGTH, 37)
    env, tr, va = ogbench.make_env_and_datasets(
        "cube-double-play-oraclerep-v0", dataset_path=str(train), compact_dataset=True
    )
    assert va["observations"].shape == (VAL_EPISODES * LENGTH, 37)
    assert tr["oracle_reps"].shape == (EPISODES * LENGTH, 6)
    # hr's loader gives the same arrays (actions additionally clipped to 1 - 1e-5).
    mine = data.load_shard(train, T("cube-double-play-oraclerep-v0"))
    for k in ("observations", "terminals", "valids", "oracle_reps"):
        np.testing.assert_array_equal(mine[k], tr[k])
    np.testing.assert_array_equal(mine["actions"], np.clip(tr["actions"], -1 + 1e-5, 1 - 1e-5))
    assert env.observation_space.shape == (37,)


def test_same_seed_same_arrays_other_seed_differs(cube, tmp_path):
    out, _ = cube
    _make("cube-double", tmp_path / "again", shards=1)
    _make("cube-double", tmp_path / "seed1", shards=1, seed=1)
    a = _arrays(gen.shard_paths(out, T("cube-double"), 0)[0])
    b = _arrays(gen.shard_paths(tmp_path / "again", T("cube-double"), 0)[0])
    c = _arrays(gen.shard_paths(tmp_path / "seed1", T("cube-double"), 0)[0])
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["observations"], c["observations"])
    # The runs' record of their data (hr.data.content_digest): the same for the regenerated
    # shard, another for the other seed.
    first = [gen.shard_paths(d, T("cube-double"), 0)[0] for d in (out, tmp_path / "again", tmp_path / "seed1")]
    digests = [data.content_digest([p]) for p in first]
    assert digests[0] == digests[1] != digests[2]
    # Shards of one dataset differ from each other (seeded from (seed, i)).
    d = _arrays(gen.shard_paths(out, T("cube-double"), 1)[0])
    assert not np.array_equal(a["observations"], d["observations"])


def test_shard_seed_depends_only_on_seed_and_index(tmp_path):
    # Shard 1 made alone (as on another machine) equals shard 1 made after shard 0.
    assert gen.shard_seeds(0, 1) == gen.shard_seeds(0, 1) != gen.shard_seeds(0, 2)
    assert gen.shard_seeds(0, 1) != gen.shard_seeds(1, 0)


def test_rerun_rebuilds_only_the_deleted_shard(cube):
    out, _ = cube
    t0, v0 = gen.shard_paths(out, T("cube-double"), 0)
    t1, v1 = gen.shard_paths(out, T("cube-double"), 1)
    before = {p: (_digest(p), p.stat().st_mtime_ns) for p in (t0, v0, t1, v1)}
    t1.unlink()
    report = _make("cube-double", out)
    assert [r.index for r in report.made] == [1] and report.skipped == [0]
    for p in (t0, v0):  # untouched: same bytes, same modification time
        assert (_digest(p), p.stat().st_mtime_ns) == before[p]
    assert _digest(t1) == before[t1][0]  # rebuilt identically
    # A partial shard (val twin only, plus a stale temporary file) is redone.
    t1.unlink()
    (out / f".{t1.name}.999.tmp").write_bytes(b"half a file")
    report = _make("cube-double", out)
    assert [r.index for r in report.made] == [1]
    assert _digest(t1) == before[t1][0] and not list(out.glob(".*.tmp"))
    # Nothing to do on a complete folder.
    assert _make("cube-double", out).made == []


def test_folder_refuses_other_settings(cube):
    out, _ = cube
    with pytest.raises(gen.GenerationError, match="other settings.*seed"):
        _make("cube-double", out, seed=5)


def test_workers_give_the_same_shards(cube, tmp_path):
    out, _ = cube
    report = _make("cube-double", tmp_path / "w2", shards=2, workers=2)
    assert sorted(r.index for r in report.made) == [0, 1]
    for i in (0, 1):
        for a, b in zip(gen.shard_paths(out, T("cube-double"), i),
                        gen.shard_paths(tmp_path / "w2", T("cube-double"), i)):
            assert _digest(a) == _digest(b)


# puzzle-3x3's shard 0 of 2 episodes of 101 rows (+1 val), seed 0 (hr.data.content_digest of
# its two files): what machines without AVX-512 make, and what an AVX-512 machine made before
# generation turned NumPy's AVX-512 kernels off (566b3f893186c1fb...): the same seed, other data.
CANONICAL_TINY_PUZZLE = "3a4277078c87bc51"

_TINY_PUZZLE = ("import sys; from pathlib import Path; from hr.envs import generate as gen; "
                "from hr.data import content_digest; "
                "gen.generate('puzzle-3x3', sys.argv[1], num_shards=1, episodes_per_shard=2, val_episodes=1, "
                "episode_length=101, seed=0, workers=1, progress=False); "
                "print(content_digest(sorted(Path(sys.argv[1]).glob('*.npz'))))")


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"), reason="x86-64's NumPy kernels")
def test_a_shard_is_the_same_on_machines_with_and_without_avx512(tmp_path):
    # a process as a user starts it, with NumPy's kernels as the machine has them (this
    # session's conftest turns the AVX-512 ones off): its shard is the canonical one
    env = {k: v for k, v in os.environ.items() if k != "NPY_DISABLE_CPU_FEATURES"}
    out = subprocess.run([sys.executable, "-c", _TINY_PUZZLE, str(tmp_path / "d")], env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(CANONICAL_TINY_PUZZLE)


def test_the_test_session_and_the_generator_turn_off_the_same_kernels():
    import conftest

    assert conftest.KERNELS_OFF == gen.NUMPY_KERNELS_OFF
    assert gen.numpy_kernels_refusal() is None  # so the tests generate in their own process


def test_a_process_with_numpys_avx512_kernels_on_makes_no_shard(monkeypatch, tmp_path):
    features = {"X86_V3": True, "X86_V4": True, "AVX512_ICL": False}
    monkeypatch.setattr(gen, "_numpy_cpu_features", lambda: (features, ["X86_V3", "X86_V4", "AVX512_ICL"]))
    why = gen.numpy_kernels_refusal()
    assert why.startswith("NumPy's X86_V4 kernels are on in this process") and "NPY_DISABLE_CPU_FEATURES=" in why
    job = gen.ShardJob(T("puzzle-3x3"), 0, 0, str(tmp_path), EPISODES, VAL_EPISODES, LENGTH)
    with pytest.raises(gen.GenerationError, match="shard 0: NumPy's X86_V4 kernels"):
        gen._make_shard_in_worker(job)
    assert not any(tmp_path.iterdir())
    features["X86_V4"] = False  # an AVX2 machine's NumPy, or one started with them off
    assert gen.numpy_kernels_refusal() is None


def test_workers_get_the_kernels_off_and_the_callers_environment_back(monkeypatch):
    monkeypatch.setenv("NPY_DISABLE_CPU_FEATURES", "AVX2")
    with gen._workers_without_numpy_kernels() as off:
        assert os.environ["NPY_DISABLE_CPU_FEATURES"] == off == " ".join(("AVX2", *gen.NUMPY_KERNELS_OFF))
    assert os.environ["NPY_DISABLE_CPU_FEATURES"] == "AVX2"
    monkeypatch.delenv("NPY_DISABLE_CPU_FEATURES")
    with gen._workers_without_numpy_kernels():
        pass
    assert "NPY_DISABLE_CPU_FEATURES" not in os.environ


def test_puzzle_stores_button_states(tmp_path):
    _make("puzzle-3x3", tmp_path, shards=1)
    train, _ = gen.shard_paths(tmp_path, T("puzzle-3x3"), 0)
    a = _arrays(train)
    assert a["button_states"].dtype == np.int64 and a["button_states"].shape == (
        EPISODES * LENGTH, 9)
    env, tr, _ = ogbench.make_env_and_datasets(
        "puzzle-3x3-play-oraclerep-v0", dataset_path=str(train), compact_dataset=True
    )
    mine = data.load_shard(train, T("puzzle-3x3-play-oraclerep-v0"))
    np.testing.assert_array_equal(mine["oracle_reps"], tr["oracle_reps"])
    # Single-task rewards and masks are OGBench's own, for the same file.
    name = "puzzle-3x3-play-singletask-task4-v0"
    env, tr, _ = ogbench.make_env_and_datasets(name, dataset_path=str(train),
                                               compact_dataset=True)
    mine = data.load_shard(train, T(name), env=env)
    assert mine["rewards"].shape == (EPISODES * LENGTH,) and "oracle_reps" not in mine
    np.testing.assert_array_equal(mine["rewards"], tr["rewards"])
    np.testing.assert_array_equal(mine["masks"], tr["masks"])


def test_pointmaze_navigate(tmp_path):
    report = _make("pointmaze-medium", tmp_path, shards=1)
    assert report.dataset_name == "pointmaze-medium-navigate-v0"
    train, _ = gen.shard_paths(tmp_path, T("pointmaze-medium"), 0)
    a = _arrays(train)
    # The point's observation is its x-y, and qpos is the state before the step.
    np.testing.assert_allclose(a["observations"], a["qpos"], atol=1e-6)
    # Each step moves by 0.2 * action (the point env's dynamics), within an episode.
    step = np.diff(a["observations"][:LENGTH], axis=0)
    np.testing.assert_allclose(step, 0.2 * a["actions"][: LENGTH - 1], atol=1e-4)
    _, tr, _ = ogbench.make_env_and_datasets(
        "pointmaze-medium-navigate-oraclerep-v0", dataset_path=str(train), compact_dataset=True
    )
    np.testing.assert_array_equal(tr["oracle_reps"], a["qpos"][:, :2])


@pytest.mark.parametrize("task", ["humanoidmaze-giant", "antmaze-large-navigate-v0"])
def test_learned_expert_tasks_are_refused(task, tmp_path):
    with pytest.raises(gen.GenerationError, match="learned SAC expert.*download"):
        _make(task, tmp_path)
    assert not any(tmp_path.iterdir())


def test_unknown_tasks_and_sizes(tmp_path):
    with pytest.raises(gen.GenerationError, match="unknown cube variant"):
        gen.generatable_task("cube-nonuple")
    with pytest.raises(gen.GenerationError, match="only 'play'"):
        gen.generatable_task("cube-double-noisy-v0")
    assert gen.generatable_task("cube-double-play-oraclerep-v0") == T("cube-double")
    with pytest.raises(gen.GenerationError, match="exactly one"):
        gen.generate("cube-double", tmp_path, progress=False)


def test_transitions_round_up_to_shards(tmp_path):
    report = gen.generate("pointmaze-medium", tmp_path, num_transitions=EPISODES * LENGTH + 1,
                          episodes_per_shard=EPISODES, val_episodes=1, episode_length=LENGTH,
                          progress=False)
    assert report.shards == [0, 1]


def test_ray_backend_needs_ray(tmp_path):
    try:
        import ray  # noqa: F401

        pytest.skip("ray is installed")
    except ImportError:
        pass
    with pytest.raises(gen.GenerationError, match="pip install"):
        _make("cube-double", tmp_path, backend="ray")
    assert not any(tmp_path.iterdir())  # refused before touching the folder


@pytest.mark.slow  # minutes on 2 cores: in the slow test command
def test_ray_backend_makes_the_same_shards(cube, tmp_path):
    ray = pytest.importorskip("ray")
    out, _ = cube
    started = not ray.is_initialized()
    if started:  # a small local cluster; generate() would otherwise start one on all cores
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        report = _make("cube-double", tmp_path, shards=2, backend="ray")
    finally:
        if started:
            ray.shutdown()
    assert sorted(r.index for r in report.made) == [0, 1]
    for i in (0, 1):
        for a, b in zip(gen.shard_paths(out, T("cube-double"), i),
                        gen.shard_paths(tmp_path, T("cube-double"), i)):
            assert _digest(a) == _digest(b)


def test_cli(tmp_path, capsys):
    rc = gen.main(["pointmaze-medium", "--out", str(tmp_path), "--shards", "1", "--episodes",
                   "1", "--val-episodes", "1", "--length", "10", "--no-progress"])
    assert rc == 0
    assert "made 1 shard(s)" in capsys.readouterr().out
    assert data.shard_paths(tmp_path) == [tmp_path / "pointmaze-medium-navigate-v0-0000.npz"]
    assert gen.main(["humanoidmaze-giant", "--out", str(tmp_path / "h"), "--shards", "1"]) == 2
    assert "expert" in capsys.readouterr().err


ALL_TASKS = [f"cube-{k}" for k in ("single", "double", "triple", "quadruple", "octuple")] + [
    f"puzzle-{k}" for k in ("3x3", "4x4", "4x5", "4x6")] + [
    f"pointmaze-{k}" for k in ("medium", "large", "giant", "teleport")]


@pytest.mark.slow
@pytest.mark.parametrize("task", ALL_TASKS)
def test_every_task_generates_validates_and_loads(task, tmp_path):
    gen.generate(task, tmp_path, num_shards=1, episodes_per_shard=1, val_episodes=1,
                 episode_length=8, progress=False)
    name = T(task)
    (path,) = data.shard_paths(tmp_path)
    mine = data.load_shard(path, name)  # validates widths against the environment
    ref = ogbench.load_dataset(str(path), compact_dataset=True, add_info=True)
    np.testing.assert_array_equal(mine["observations"], ref["observations"])
    assert mine["oracle_reps"].shape[0] == 8 and np.isfinite(mine["oracle_reps"]).all()
    assert data.load_shard(data.shard_paths(tmp_path, split="val")[0], name)[
        "observations"].shape[0] == 8


# ----------------------------------------------------------------------------- evaluation envs


@pytest.mark.parametrize("name, steps", [
    ("cube-double-play-oraclerep-v0", 500), ("puzzle-3x3-play-oraclerep-v0", 500),
    ("puzzle-4x4-play-oraclerep-v0", 500), ("puzzle-4x5-play-oraclerep-v0", 1000),
    ("puzzle-4x6-play-oraclerep-v0", 1000), ("cube-octuple-play-oraclerep-v0", 1500),
    ("humanoidmaze-giant-navigate-oraclerep-v0", 4000),
    ("cube-double-play-singletask-task2-v0", 500),
])
def test_episode_lengths(name, steps):
    assert oe.episode_length(T(name)) == steps


def test_eval_setup_goals():
    s = oe.make_eval_setup(T("cube-double-play-oraclerep-v0"))
    assert s.task_ids == [1, 2, 3, 5]  # the swap task 4 is left out (paper appendix E.2)
    assert set(s.goals) == {1, 2, 3, 5} and all(g.shape == (6,) for g in s.goals.values())
    assert s.max_episode_steps == 500
    # The goal is the oracle rep of the task's goal scene: 2 cubes' xyz, scaled as the data.
    np.testing.assert_allclose(
        oe.task_goal(s.env, 1),
        ((s.env.unwrapped.task_infos[0]["goal_xyzs"] - [0.425, 0, 0]) * 10).reshape(-1),
        atol=0.05)
    p = oe.make_eval_setup(T("puzzle-4x4-play-oraclerep-v0"))
    assert p.task_ids == [1, 2, 3, 4, 5]
    np.testing.assert_array_equal(p.goals[3], p.env.unwrapped.task_infos[2]["goal_button_states"])
    t = oe.make_eval_setup(T("puzzle-4x4-play-singletask-task4-v0"))
    assert t.task_ids == [4] and t.goals[4].shape == (83,)


# --------------------------------------------------------------------------------------------
# Issue 13: checked arguments, a settings file only with a shard, verified shards, several
# writers on one folder


@pytest.mark.parametrize("argv, message", [
    (["--seed", "-1"], "seed must be in [0, 2^32)"),
    (["--seed", str(2**32)], "seed must be in [0, 2^32)"),
    (["--episodes", "1000000000"], "more than a shard can hold"),
    (["--val-episodes", "0"], "val_episodes must be at least 1"),
    (["--length", "1"], "episode_length must be at least 2"),
])
def test_bad_arguments_are_one_error_line_and_write_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "ds"
    assert gen.main(["pointmaze-medium", "--out", str(out), "--shards", "1", "--no-progress",
                     *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_settings_file_without_shards_does_not_poison_the_folder(tmp_path):
    (tmp_path / gen.MANIFEST).write_text(json.dumps({"seed": 7, "task": "pointmaze-medium"}))
    report = _make("pointmaze-medium", tmp_path, shards=1, seed=0)
    assert [r.index for r in report.made] == [0]
    assert json.loads((tmp_path / gen.MANIFEST).read_text())["seed"] == 0
    with pytest.raises(gen.GenerationError, match="other settings.*seed"):
        _make("pointmaze-medium", tmp_path, shards=1, seed=7)  # now it holds a shard


def test_a_killed_generator_leaves_no_settings_file_and_no_shard(tmp_path):
    """SIGKILL before the first shard is complete: the folder takes any settings next."""
    out = tmp_path / "ds"
    proc = subprocess.Popen([sys.executable, "-m", "hr.envs.generate", "pointmaze-medium",
                             "--out", str(out), "--shards", "1", "--episodes", "200",
                             "--length", "200", "--seed", "3", "--no-progress"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not list(out.glob(".*.lock")) and time.time() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / gen.MANIFEST).exists() and not list(out.glob("*.npz"))
    assert [r.index for r in _make("pointmaze-medium", out, shards=1, seed=0).made] == [0]
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # stale lock, temp files


def test_a_truncated_or_short_shard_is_made_again(tmp_path, capsys):
    _make("pointmaze-medium", tmp_path, shards=2)
    t1, v1 = gen.shard_paths(tmp_path, T("pointmaze-medium"), 1)
    good = {p: _digest(p) for p in (t1, v1)}
    t1.write_bytes(t1.read_bytes()[:200])  # cut short (a full disk, a partial copy)
    report = _make("pointmaze-medium", tmp_path, shards=2)
    assert [r.index for r in report.made] == [1] and report.skipped == [0]
    assert "shard 1 is incomplete and is made again" in capsys.readouterr().err
    assert {p: _digest(p) for p in (t1, v1)} == good
    arrays = _arrays(v1)  # a whole file of the wrong length
    with v1.open("wb") as f:
        np.savez(f, **{k: v[:-5] for k, v in arrays.items()})
    assert [r.index for r in _make("pointmaze-medium", tmp_path, shards=2).made] == [1]
    assert {p: _digest(p) for p in (t1, v1)} == good


def test_a_shard_that_does_not_read_back_is_not_called_complete(tmp_path, monkeypatch):
    real = gen._write_npz

    def cut(tmp, arrays):
        real(tmp, arrays)
        tmp.write_bytes(tmp.read_bytes()[:-50])

    monkeypatch.setattr(gen, "_write_npz", cut)
    with pytest.raises(gen.GenerationError, match="does not read back"):
        _make("pointmaze-medium", tmp_path, shards=1)
    assert not list(tmp_path.glob("*.npz")) and not (tmp_path / gen.MANIFEST).exists()
    assert not list(tmp_path.glob(".*"))


def test_a_live_processs_temporary_files_are_left_alone(tmp_path):
    t0, _ = gen.shard_paths(tmp_path, T("pointmaze-medium"), 0)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    try:
        theirs = tmp_path / f".{t0.name}.{live.pid}.tmp"
        stale = tmp_path / f".{t0.name}.{dead.pid}.tmp"
        for p in (theirs, stale):
            p.write_bytes(b"in flight")
        assert gen.remove_stale_tmp(tmp_path, t0.name) == [stale]
        assert theirs.read_bytes() == b"in flight"
    finally:
        live.kill()
        live.wait()


def test_two_generators_on_one_folder(tmp_path):
    """Overlapping ranges started together (a notebook and a sweep, or --first-shard on two
    machines): both finish, each shard is made once, and equals a lone run's."""
    out = tmp_path / "shared"
    command = [sys.executable, "-m", "hr.envs.generate", "pointmaze-medium", "--out", str(out),
               "--episodes", "3", "--val-episodes", "1", "--length", "50", "--no-progress"]
    procs = [subprocess.Popen(command + extra, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True)
             for extra in (["--shards", "2"], ["--shards", "2", "--first-shard", "1"])]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    made = [int(o.split("made ")[1].split()[0]) for o, _ in outs]
    assert sum(made) == 3  # shard 1 made by one of them; the other waited and skipped it
    alone = tmp_path / "alone"
    gen.generate("pointmaze-medium", alone, num_shards=3, episodes_per_shard=3, val_episodes=1,
                 episode_length=50, progress=False)
    for i in range(3):
        for a, b in zip(gen.shard_paths(out, T("pointmaze-medium"), i),
                        gen.shard_paths(alone, T("pointmaze-medium"), i)):
            assert _digest(a) == _digest(b)
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
