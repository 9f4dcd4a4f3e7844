"""Committed records name folders relative to the checkout, never one machine's layout."""

import json
import os
import threading
from pathlib import Path

from hr import provenance, workbook


def test_relative_paths_rewrites_only_paths_inside_the_checkout(tmp_path):
    root = tmp_path / "clone"
    (root / "cache").mkdir(parents=True)
    record = {"data": f"{root}/cache/datasets/x", "out": [f"{root}/cache/runs/a"],
              "elsewhere": "/mnt/shared/data", "note": "not a path", "n": 3}
    assert provenance.relative_paths(record, root) == {
        "data": "cache/datasets/x", "out": ["cache/runs/a"], "elsewhere": "/mnt/shared/data",
        "note": "not a path", "n": 3}


def test_rewrite_json_paths_keeps_the_layout(tmp_path):
    src, dst = tmp_path / "a.json", tmp_path / "b.json"
    src.write_text(json.dumps({"out": f"{provenance.repo_root()}/cache/runs/x", "k": [1]}, indent=1))
    assert provenance.rewrite_json_paths(src, dst)
    assert dst.read_text() == json.dumps({"out": "cache/runs/x", "k": [1]}, indent=1)
    src.write_text(json.dumps({"out": "cache/runs/x"}, indent=2) + "\n")
    assert not provenance.rewrite_json_paths(src, tmp_path / "c.json")
    assert not (tmp_path / "c.json").exists()


def test_executed_notebook_is_written_without_the_checkouts_folder(tmp_path):
    root = tmp_path / "clone"
    (root / "results" / "t" / "cpu").mkdir(parents=True)
    nb = {"cells": [{"cell_type": "code", "source": ["x"], "outputs": [
        {"output_type": "stream", "name": "stdout", "text": [f"results in {root}/results/t/cpu (2 s)\n"]},
        {"output_type": "execute_result", "data": {"text/plain": f"'{root}/cache/x'",
                                                    "image/png": "iVBOR"}}]}],
          "metadata": {"papermill": {"input_path": f"{root}/notebooks/t.ipynb",
                                     "output_path": "/tmp/tmpab12/t.ipynb"}}}
    executed = tmp_path / "t.ipynb"
    executed.write_text(json.dumps(nb))
    final = root / "results" / "t" / "cpu" / "t.ipynb"
    workbook.write_executed(executed, final, source=root / "notebooks" / "t.ipynb", root=root)
    written = Path(f"{final}.tmp").read_text()
    out = json.loads(written)
    assert out["cells"][0]["outputs"][0]["text"] == ["results in results/t/cpu (2 s)\n"]
    assert out["cells"][0]["outputs"][1]["data"] == {"text/plain": "'cache/x'", "image/png": "iVBOR"}
    assert out["metadata"]["papermill"] == {"input_path": "notebooks/t.ipynb",
                                            "output_path": "results/t/cpu/t.ipynb"}
    assert str(root) not in written and "/tmp/" not in written


def test_archived_run_records_name_the_checkouts_folders_relatively(tmp_path, monkeypatch):
    from test_sweep import toy_runs, toy_train

    from hr import sweep

    monkeypatch.setattr(provenance, "repo_root", lambda: tmp_path)
    runs = toy_runs(tmp_path)
    root, archive = tmp_path / "cache" / "runs", tmp_path / "results" / "runs"
    assert sweep.run_sweep(runs, root, run_fn=toy_train, progress=False, archive=archive).ok
    for r in runs:
        spec = (sweep.run_dir(root, r) / "run.json").read_text()
        assert str(tmp_path) in spec  # the cache holds the machine's folders ...
        for f in sweep.run_dir(archive, r).glob("*.json"):  # ... the archive does not
            assert str(tmp_path) not in f.read_text(), f.name
        kept = json.loads((sweep.run_dir(archive, r) / "run.json").read_text())
        assert kept["data"]["folder"] == provenance.shown_path(r.data.folder, tmp_path)
        assert kept["id"] == r.id


def test_code_changed_only_when_the_code_differs_between_commits(tmp_path):
    import subprocess

    def git(*args):
        return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=tmp_path,
                              check=True, capture_output=True, text=True).stdout.strip()

    git("init", "-q")
    (tmp_path / "hr").mkdir()
    (tmp_path / "hr" / "a.py").write_text("x = 1\n")
    git("add", "-A"), git("commit", "-qm", "code")
    first = provenance.git_commit(tmp_path)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "r.csv").write_text("1\n")
    git("add", "-A"), git("commit", "-qm", "a result")
    second = provenance.git_commit(tmp_path)
    (tmp_path / "hr" / "a.py").write_text("x = 2\n")
    git("add", "-A"), git("commit", "-qm", "new code")
    third = provenance.git_commit(tmp_path)
    assert first["commit"] != second["commit"]
    assert not provenance.code_changed(first, second, tmp_path)  # only a result was committed
    assert provenance.code_changed(second, third, tmp_path)
    assert provenance.code_changed(first, {**first, "dirty": True}, tmp_path)  # files not listed
    preset = {**first, "dirty": True, "dirty_files": ["papermill_params/data_scaling/cpu.yaml"]}
    assert not provenance.code_changed(first, preset, tmp_path, code=provenance.RUN_CODE)  # not read by a run
    assert provenance.code_changed(first, preset, tmp_path)  # but a notebook's result reads it
    assert provenance.code_changed(preset, {**third, "dirty": False}, tmp_path, code=provenance.RUN_CODE)
    assert provenance.code_changed(first, {**first, "dirty": True, "dirty_files": ["hr/a.py"]}, tmp_path,
                                   code=provenance.RUN_CODE)
    assert not provenance.code_changed(preset, second, tmp_path, code=provenance.RUN_CODE)
    # a module that only reads results (statistics here) is no training code: a commit or an
    # uncommitted change of it alone leaves a run's code as it was; it is a result's code
    (tmp_path / "hr" / "stats.py").write_text("ALPHA = 0.05\n")
    git("add", "-A"), git("commit", "-qm", "statistics")
    fourth = provenance.git_commit(tmp_path)
    assert not provenance.code_changed(third, fourth, tmp_path, code=provenance.RUN_CODE)
    assert provenance.code_changed(third, fourth, tmp_path)
    stats_dirty = {**fourth, "dirty": True, "dirty_files": ["hr/stats.py"]}
    assert not provenance.code_changed(fourth, stats_dirty, tmp_path, code=provenance.RUN_CODE)
    assert provenance.code_changed(fourth, {**stats_dirty, "dirty_files": ["hr/stats.py", "hr/a.py"]}, tmp_path,
                                   code=provenance.RUN_CODE)


# Starts recording the source file of every Python function called, in any thread, into `seen`.
PROFILE = """
import sys, threading
seen = set()
def profile(frame, event, arg):
    if event == "call":
        seen.add(frame.f_code.co_filename)
threading.setprofile(profile)
sys.setprofile(profile)
"""
TRACE = PROFILE + """
import json
from pathlib import Path
from hr import sweep  # traced from here: what a worker imports runs too
tmp = Path(sys.argv[1])
(run,) = sweep.expand(["sacbc"], ["puzzle-3x3"], [1], [0],
                      common_overrides={"actor_hidden": [16, 16], "value_hidden": [16, 16]},
                      train=dict(steps=40, batch_size=8, log_interval=20, eval_interval=20, save_interval=20,
                                 steps_per_call=20, eval_episodes=1, eval_max_steps=10),
                      data=dict(episodes_per_shard=2, episode_length=40, seed=0), dataset_root=tmp / "datasets",
                      execution={"progress": False, "eval_workers": 1})
assert sweep.ensure_datasets([run], progress=False) == {}
d = sweep.run_dir(tmp / "runs", run)
d.mkdir(parents=True)
try:
    sweep.train_run(run, d, stop_after=20)  # a session cut short: the run resumes from its checkpoint
except RuntimeError as e:
    assert "stopped at step 20" in str(e), e
assert sweep.execute_run(run, tmp / "runs").status == "finished"
sys.setprofile(None)
threading.setprofile(None)
print(json.dumps(sorted(seen)))
"""


def _repo_files(paths) -> set[str]:
    root = provenance.repo_root().resolve()
    return {Path(f).resolve().relative_to(root).as_posix() for f in paths
            if Path(f).resolve().is_relative_to(root)}


def test_a_training_run_and_a_toy_group_execute_none_of_what_run_code_leaves_out(tmp_path):
    """RUN_CODE leaves out the modules that read results or resolve a run's settings before it
    starts. A real (tiny) OGBench run in a fresh process, cut short, resumed and finished by the
    sweep with an evaluation worker, imports and calls nothing of theirs (the evaluation
    worker's own process, which the trace cannot see, imports only the evaluation's modules); a
    toy group, trained into its folder, calls no function of theirs (its module imports
    hr.stats and hr.plotting for the notebook's readings and figures). So a change to them
    cannot reach a run."""
    import subprocess
    import sys

    from hr.studies import toy_horizon as toy

    out = subprocess.run([sys.executable, "-c", TRACE, str(tmp_path)], capture_output=True, text=True,
                         env={**os.environ, "JAX_PLATFORMS": "cpu"}, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    ran = _repo_files(json.loads(out.stdout.strip().splitlines()[-1]))
    assert {"hr/train.py", "hr/evaluation.py", "hr/checkpoints.py"} <= ran  # the trace sees the training
    assert sorted(ran & set(provenance.NOT_RUN_CODE)) == []

    cfg = toy.ToyStudyConfig(horizons=(20,), n_step=4, steps=60, eval_interval=20, seeds=1, ablation_horizons=(),
                             dataset_horizons=(), checkpoint_every=20)
    (member,) = [r for r in toy.expand_runs(cfg) if r.method == "n-step DQN"]
    traced = {}
    exec(PROFILE, traced)  # noqa: S102 - the same recorder as the subprocess's, in this process
    try:
        assert not toy.train_group(cfg, [member], cache_dir=tmp_path / "toy")["from_cache"]
    finally:
        sys.setprofile(None)
        threading.setprofile(None)
    ran = _repo_files(traced["seen"])
    assert "hr/studies/toy_horizon.py" in ran
    assert sorted(ran & set(provenance.NOT_RUN_CODE)) == []
