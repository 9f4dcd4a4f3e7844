"""The combination-lock study's own code: a short run solves a short lock, groups cached by the
study's earlier module are read back."""

import dataclasses
import pickle
import sys
import types

import pytest

from hr.config import build
from hr.studies import toy_horizon as toy
from hr.studies.toy_horizon import ToyStudyConfig, run_study


def test_short_run_solves_h8():
    cfg = build(ToyStudyConfig, dict(horizons=[8], n_step=4, width=64, depth=2, batch_size=128,
                                     steps=2000, eval_interval=500, seeds=1, ablation_horizons=[],
                                     dataset_horizons=[]))
    summary, positions, curves = run_study(cfg, cache_dir=None, progress=False)
    assert set(summary.method) == {"1-step DQN", "n-step DQN"}
    assert (summary.final_success == 1.0).all(), summary
    assert (summary.q_error < 0.5).all(), summary
    assert len(positions) == 2 * 7  # one Q error per position before the goal, per run


def test_groups_cached_when_the_study_was_hr_toy_study_are_read_back(tmp_path, monkeypatch):
    cfg = build(ToyStudyConfig, dict(horizons=[8], n_step=4, seeds=1, steps=100, eval_interval=50,
                                     ablation_horizons=[], dataset_horizons=[]))
    (run,) = [r for r in toy.expand_runs(cfg) if r.method == "1-step DQN"]
    # A finished group as the earlier module pickled it: its runs are hr.toy_study.Run.
    old = types.ModuleType("hr.toy_study")
    old.Run = type("Run", (toy.Run,), {"__module__": "hr.toy_study", "__qualname__": "Run"})
    monkeypatch.setitem(sys.modules, "hr.toy_study", old)
    blob = pickle.dumps({"members": [old.Run(**dataclasses.asdict(run))], "rows": [{"success": 0.25}],
                         "per_position": [], "curves": [], "train_seconds": 3.0})
    monkeypatch.setitem(sys.modules, "hr.toy_study", None)  # the module is gone
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(blob)  # what a plain unpickler makes of it now
    gid = toy._group_id(cfg, run.group_key, [run])
    (tmp_path / f"{gid}.done.pkl").write_bytes(blob)
    out = toy.train_group(cfg, run.group_key, [run], cache_dir=tmp_path)
    assert out["from_cache"] and out["rows"] == [{"success": 0.25}]
    assert type(out["members"][0]) is toy.Run and out["members"][0] == run

