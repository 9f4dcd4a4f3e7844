"""Dataset folders, validation, compact form, oracle reps, device form and shard rotation
(docs/data.md). Shards are written by the tests themselves."""

from __future__ import annotations

import hashlib
import threading
import types

import jax
import numpy as np
import ogbench
import pytest
from ogbench.relabel_utils import add_oracle_reps

from hr import data
from hr.tasks import Task


def _episodes(n_eps=3, length=6, obs_dim=2, seed=0, nq=None, buttons=None, start=0.0):
    rng = np.random.default_rng(seed)
    n = n_eps * length
    term = np.zeros(n, bool)
    term[length - 1 :: length] = True
    a = {
        "observations": (start + rng.normal(size=(n, obs_dim))).astype(np.float32),
        "actions": rng.uniform(-1, 1, size=(n, 2)).astype(np.float32),
        "terminals": term,
    }
    if nq is not None:
        a["qpos"] = rng.normal(size=(n, nq)).astype(np.float32)
        a["qvel"] = rng.normal(size=(n, nq)).astype(np.float32)
    if buttons is not None:
        a["button_states"] = rng.integers(0, 2, size=(n, buttons)).astype(np.int64)
    return a


def _write(folder, name, arrays, val=True):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.npz"
    np.savez_compressed(path, **arrays)
    if val:
        np.savez_compressed(folder / f"{name}-val.npz", **arrays)
    return path


def _snapshot(folder):
    return {p.name: (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
            for p in sorted(folder.iterdir())}


# ----------------------------------------------------------------------------- folders


def test_shard_paths_sorted_val_apart_first_k(tmp_path):
    for i in (10, 2, 1, 0):
        _write(tmp_path, f"ds-v0-{i}", _episodes())
    names = [p.name for p in data.shard_paths(tmp_path)]
    assert names == ["ds-v0-0.npz", "ds-v0-1.npz", "ds-v0-2.npz", "ds-v0-10.npz"]  # natural order
    assert [p.name for p in data.shard_paths(tmp_path, 2)] == names[:2]
    assert [p.name for p in data.shard_paths(tmp_path, 2, split="val")] == [
        "ds-v0-0-val.npz", "ds-v0-1-val.npz"]
    with pytest.raises(data.DatasetError, match="only 4"):
        data.shard_paths(tmp_path, 5)
    (tmp_path / "ds-v0-1-val.npz").unlink()
    with pytest.raises(data.DatasetError, match="ds-v0-1-val.npz.*missing"):
        data.shard_paths(tmp_path, split="val")


# ----------------------------------------------------------------------------- validation


def _bad_cases():
    def missing_key(a):
        del a["actions"]

    def lengths(a):
        a["actions"] = a["actions"][:-1]

    def last_not_terminal(a):
        for k in a:
            a[k] = a[k][:-2]

    def nan(a):
        a["observations"][4, 1] = np.nan

    def rank(a):
        a["terminals"] = a["terminals"][:, None]

    return {
        "missing key 'actions'": missing_key,
        "lengths disagree": lengths,
        "last row is not terminal": last_not_terminal,
        r"non-finite value in 'observations' at index \(4, 1\)": nan,
        "'terminals' must have rank 1": rank,
    }


@pytest.mark.parametrize("message", list(_bad_cases()))
def test_bad_arrays_raise_clear_error_and_touch_nothing(tmp_path, message):
    a = _episodes()
    _bad_cases()[message](a)
    path = _write(tmp_path, "ds-v0-0", a)
    before = _snapshot(tmp_path)
    with pytest.raises(data.DatasetError, match=message) as err:
        data.load_shard(path)
    assert str(path) in str(err.value)
    assert isinstance(err.value, ValueError)
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("damage", ["truncated", "garbage"])
def test_truncated_or_corrupt_file(tmp_path, damage):
    path = _write(tmp_path, "ds-v0-0", _episodes(n_eps=20, length=50), val=False)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2] if damage == "truncated" else b"\x00junk" * 100)
    before = _snapshot(tmp_path)
    with pytest.raises(data.DatasetError, match="truncated or corrupt") as err:
        data.load_shard(path)
    assert str(path) in str(err.value)
    assert _snapshot(tmp_path) == before


def test_content_digest_names_the_arrays_not_the_file(tmp_path):
    # The format, by hand: name|dtype|shape| then the bytes, names sorted, files in order.
    np.savez_compressed(tmp_path / "tiny.npz", b=np.array([2, 3], np.int8), a=np.array([1], np.int8))
    want = hashlib.sha256(b"a||i1|(1,)|\x01" + b"b||i1|(2,)|\x02\x03").hexdigest()
    assert data.content_digest([tmp_path / "tiny.npz"]) == want
    arrays = _episodes()
    first = data.content_digest([_write(tmp_path / "one", "s-0", arrays, val=False)])
    # Written again later, its keys in another order: the file's bytes differ, the digest not.
    again = _write(tmp_path / "two", "s-0", dict(reversed(list(arrays.items()))), val=False)
    assert data.content_digest([again]) == first
    changed = {**arrays, "actions": arrays["actions"].copy()}
    changed["actions"][0, 0] += 1e-3
    assert data.content_digest([_write(tmp_path / "three", "s-0", changed, val=False)]) != first
    other = _write(tmp_path / "one", "s-1", _episodes(seed=1), val=False)
    both = data.content_digest([tmp_path / "one" / "s-0.npz", other])
    assert both not in (first, data.content_digest([other, tmp_path / "one" / "s-0.npz"]))
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(data.DatasetError, match="bad.npz: truncated or corrupt"):
        data.content_digest([tmp_path / "bad.npz"])


def test_missing_folder_no_shards_missing_file(tmp_path):
    with pytest.raises(data.DatasetError, match="does not exist"):
        data.shard_paths(tmp_path / "nope")
    _write(tmp_path, "only", _episodes())
    (tmp_path / "only.npz").unlink()  # only the -val twin is left
    with pytest.raises(data.DatasetError, match="no shards"):
        data.shard_paths(tmp_path)
    with pytest.raises(data.DatasetError, match="shard file does not exist"):
        data.load_shard(tmp_path / "gone.npz")


def test_observations_that_do_not_match_the_environment(tmp_path):
    # pointmaze observations are 2-D; a 5-D observation cannot be a pointmaze file.
    path = _write(tmp_path, "pm-0", _episodes(obs_dim=5, nq=2))
    before = _snapshot(tmp_path)
    with pytest.raises(data.DatasetError, match="observations have 5 columns.*have 2"):
        data.load_shard(path, Task.parse("pointmaze-medium"))
    assert _snapshot(tmp_path) == before
    good = _write(tmp_path, "pm-1", _episodes(obs_dim=2, nq=2))
    assert data.load_shard(good, Task.parse("pointmaze-medium-navigate-oraclerep-v0"))[
        "oracle_reps"].shape == (18, 2)


def test_oracle_reps_need_their_key(tmp_path):
    path = _write(tmp_path, "pz", _episodes(obs_dim=4))
    with pytest.raises(data.DatasetError, match="missing key 'button_states'"):
        data.load_shard(path, Task.parse("puzzle-3x3"))


# ----------------------------------------------------------------------------- compact form


def test_compact_form_matches_ogbench(tmp_path):
    a = _episodes(n_eps=3, length=5)
    a["actions"][0, 0] = 1.0
    a["actions"][1, 1] = -1.0
    path = _write(tmp_path, "ds-v0-0", a)
    ref = ogbench.load_dataset(str(path), compact_dataset=True)
    mine = data.load_shard(path)
    np.testing.assert_array_equal(mine["terminals"], ref["terminals"])
    np.testing.assert_array_equal(mine["valids"], ref["valids"])
    np.testing.assert_array_equal(mine["observations"], ref["observations"])
    # Terminal on the last two rows of every episode, the last row invalid.
    assert mine["terminals"].tolist() == [0, 0, 0, 1, 1] * 3
    assert mine["valids"].tolist() == [1, 1, 1, 1, 0] * 3
    # Actions clipped to 1 - 1e-5 (and only those that were outside).
    assert mine["actions"][0, 0] == np.float32(1 - 1e-5)
    assert mine["actions"][1, 1] == np.float32(-1 + 1e-5)
    inside = np.abs(a["actions"]) < 1 - 1e-5
    np.testing.assert_array_equal(mine["actions"][inside], a["actions"][inside])
    assert np.array_equal(data.load_shard(path, clip_actions=False)["actions"], a["actions"])

    flat = data.load_shard(path, compact_form=False)
    ref = ogbench.load_dataset(str(path), compact_dataset=False)
    for k in ("observations", "next_observations", "terminals"):
        np.testing.assert_array_equal(flat[k], ref[k])


def test_final_indices():
    t, _ = data.compact(np.array([0, 0, 0, 1, 0, 0, 1], bool))
    assert data.final_indices(t).tolist() == [2, 2, 2, 3, 5, 5, 6]


# ----------------------------------------------------------------------------- oracle reps


@pytest.mark.parametrize(
    "name, keys, n_cubes",
    [
        ("cube-triple-play-oraclerep-v0", dict(nq=14 + 7 * 3), 3),
        ("cube-octuple-play-oraclerep-v0", dict(nq=14 + 7 * 8), 8),
        ("puzzle-4x5-play-oraclerep-v0", dict(buttons=20), 0),
        ("pointmaze-giant-navigate-oraclerep-v0", dict(nq=2), 0),
        ("humanoidmaze-giant-navigate-oraclerep-v0", dict(nq=30), 0),
    ],
)
def test_oracle_reps_match_ogbench(name, keys, n_cubes):
    a = _episodes(**keys)
    ref = {k: v.copy() for k, v in a.items()}
    stub = types.SimpleNamespace(unwrapped=types.SimpleNamespace(_num_cubes=n_cubes))
    task = Task.parse(name)
    add_oracle_reps(task.env_name, stub, ref)
    mine = data.oracle_reps(task, a)
    assert mine.dtype == np.float32
    np.testing.assert_array_equal(mine, ref["oracle_reps"])


# ----------------------------------------------------------------------------- device form


def test_to_device_goal_reps_and_indices(tmp_path):
    path = _write(tmp_path, "ds-v0-0", _episodes(n_eps=2, length=4))
    ds = data.to_device(data.load_shard(path))
    assert ds.goal_reps is ds.observations  # no oracle reps: the same buffer, no copy
    assert ds.final_idx.tolist() == [2, 2, 2, 3, 6, 6, 6, 7]
    assert ds.valid_idx.tolist() == [0, 1, 2, 4, 5, 6]
    assert ds.size == 8 and ds.num_valid == 6
    assert isinstance(ds.observations, jax.Array)
    leaves = jax.tree_util.tree_leaves(ds)
    assert len(leaves) == 7  # a PyTree: passes through jit as one argument


# ----------------------------------------------------------------------------- rotation


def _shard_folder(tmp_path, n):
    for i in range(n):  # shard i's observations all equal i, so the current one is visible
        a = _episodes(n_eps=2, length=4)
        a["observations"][:] = i
        _write(tmp_path, f"ds-v0-{i:04d}", a)
    return data.shard_paths(tmp_path)


def test_rotation_cycles_in_sorted_order(tmp_path):
    paths = _shard_folder(tmp_path, 3)
    seen = []
    with data.ShardRotator(paths, replace_interval=2) as rot:
        for step in range(13):
            ds = rot.maybe_swap(step)
            seen.append(int(ds.observations[0, 0]))
        assert rot.swaps == 6 and len(rot.stall_seconds) == 6
    assert seen == [0, 0, 1, 1, 2, 2, 0, 0, 1, 1, 2, 2, 0]


def test_rotation_with_fused_chunks_swaps_once_per_interval(tmp_path):
    # A loop running 3 steps per call asks at steps 0, 3, 6, ...; interval 4: the swaps land
    # on the first call at or after 4, 8, 12 (steps 6, 9, 12), one each; repeats do not swap.
    paths = _shard_folder(tmp_path, 3)
    with data.ShardRotator(paths, replace_interval=4) as rot:
        seen = [int(rot.maybe_swap(s).observations[0, 0]) for s in (0, 3, 3, 6, 6, 9, 12, 15)]
    assert seen == [0, 0, 0, 1, 1, 2, 0, 0]


def test_rotation_prefetches_in_a_background_thread(tmp_path):
    paths = _shard_folder(tmp_path, 2)
    calls, ready = [], threading.Event()

    def prepare(path):
        calls.append((path.name, threading.current_thread().name))
        ds = data.to_device(data.load_shard(path))
        if len(calls) == 2:
            ready.set()
        return ds

    rot = data.ShardRotator(paths, replace_interval=5, prepare=prepare)
    # The next shard is already being prepared before any swap, off the training thread.
    assert ready.wait(30)
    assert calls[0] == ("ds-v0-0000.npz", threading.current_thread().name)
    assert calls[1][0] == "ds-v0-0001.npz" and calls[1][1].startswith("hr-shard")
    before = rot.current
    assert rot.maybe_swap(4) is before  # not at a multiple of the interval
    swapped = rot.maybe_swap(5)
    assert swapped is not before and int(swapped.observations[0, 0]) == 1
    rot.close()


def test_rotation_surfaces_a_bad_next_shard_at_the_swap(tmp_path):
    paths = _shard_folder(tmp_path, 2)
    paths[1].write_bytes(b"corrupt")
    rot = data.ShardRotator(paths, replace_interval=1)
    with pytest.raises(data.DatasetError, match="ds-v0-0001.npz: truncated or corrupt"):
        rot.maybe_swap(1)
    rot.close()


def test_no_rotation_for_one_shard_or_zero_interval(tmp_path):
    paths = _shard_folder(tmp_path, 2)
    for rot in (data.ShardRotator(paths[:1], replace_interval=1),
                data.ShardRotator(paths, replace_interval=0)):
        first = rot.current
        assert all(rot.maybe_swap(s) is first for s in range(5))
        assert rot.swaps == 0
        rot.close()
