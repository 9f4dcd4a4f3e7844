"""The task parser (hr.tasks) on hand-written names, the paper's per-task settings, and the run
ids of the archived cpu runs (the sweep builds them from parsed tasks)."""

import json
from pathlib import Path

import pytest

from hr.config import ConfigError
from hr.tasks import DATASET_TYPES, PAPER_TASKS, Task, parse_task

REPO = Path(__file__).resolve().parents[1]


def fields(t: Task) -> tuple:
    return (t.domain, t.variant, t.dataset_type, t.oraclerep, t.singletask, t.singletask_id)


def test_a_base_task_names_the_papers_oraclerep_dataset():
    t = Task.parse("puzzle-3x3")
    assert fields(t) == ("puzzle", "3x3", "play", True, False, None)
    assert (t.base, t.name, t.dataset_name, t.env_name, t.eval_env_name, t.files_name) == (
        "puzzle-3x3", "puzzle-3x3", "puzzle-3x3-play-oraclerep-v0", "puzzle-3x3-v0",
        "puzzle-3x3-v0", "puzzle-3x3-play-v0")
    assert t.generatable and t.num_buttons == 9 and t.num_cubes is None
    h = Task.parse("humanoidmaze-giant")
    assert h.dataset_name == "humanoidmaze-giant-navigate-oraclerep-v0" and h.navigation
    assert not h.generatable  # OGBench's learned expert
    assert Task.parse("pointmaze-medium").dataset_name == "pointmaze-medium-navigate-oraclerep-v0"
    assert Task.parse("pointmaze-medium").generatable


@pytest.mark.parametrize("name, task_id", [
    ("puzzle-3x3-singletask-task2", 2), ("puzzle-3x3-singletask", None),
    ("puzzle-3x3-play-singletask-task2-v0", 2), ("puzzle-3x3-singletask-task2-v0", 2),
])
def test_single_task_forms(name, task_id):
    t = Task.parse(name)
    assert fields(t) == ("puzzle", "3x3", "play", False, True, task_id)
    suffix = "singletask" + ("" if task_id is None else f"-task{task_id}")
    assert t.name == f"puzzle-3x3-{suffix}"
    assert t.dataset_name == f"puzzle-3x3-play-{suffix}-v0"
    assert t.eval_env_name == f"puzzle-3x3-{suffix}-v0"
    # A single-task run reads its base task's play shards, with its base task's settings.
    assert t.files_name == "puzzle-3x3-play-v0" and t.env_name == "puzzle-3x3-v0"
    assert t.settings() == Task.parse("puzzle-3x3").settings()
    assert t.reward_components == 9


def test_full_dataset_and_env_names():
    t = Task.parse("puzzle-4x5-play-oraclerep-v0")
    assert fields(t) == ("puzzle", "4x5", "play", True, False, None) and t.name == "puzzle-4x5"
    h = Task.parse("humanoidmaze-giant-navigate-v0")  # plain observations as goals
    assert fields(h) == ("humanoidmaze", "giant", "navigate", False, False, None)
    assert h.dataset_name == "humanoidmaze-giant-navigate-v0"
    assert h.files_name == "humanoidmaze-giant-navigate-v0"
    n = Task.parse("cube-double-noisy-v0")
    assert n.dataset_type == "noisy" and not n.generatable
    assert Task.parse("antmaze-large-stitch-v0").dataset_type == "stitch"
    # An environment name means the task.
    assert Task.parse("cube-double-v0") == Task.parse("cube-double")
    # Every name the parser gives parses back to the same task.
    for name in ("cube-octuple", "puzzle-4x4-singletask-task4", "humanoidmaze-giant-navigate-v0",
                 "pointmaze-teleport-stitch-v0", "cube-single-play-singletask-v0"):
        t = Task.parse(name)
        assert Task.parse(t.dataset_name) == t and Task.parse(t.name).base == t.base
    assert parse_task("puzzle-4x5") is not None and Task.parse(t) is t
    assert set(DATASET_TYPES) == {"play", "noisy", "navigate", "stitch", "explore"}


def test_reward_components():
    assert Task.parse("puzzle-4x5-singletask-task1").reward_components == 20
    assert Task.parse("cube-quadruple-singletask-task1").reward_components == 4
    assert Task.parse("cube-octuple").num_cubes == 8
    assert Task.parse("humanoidmaze-giant-navigate-singletask-task1-v0").reward_components == 1
    assert Task.parse("cube-double").state_key == "qpos"
    assert Task.parse("puzzle-4x4").state_key == "button_states"


@pytest.mark.parametrize("name, message", [
    ("cheese-3x3", "unknown domain 'cheese'"),
    ("cube-nonuple", "unknown cube variant 'nonuple'"),
    ("puzzle-5x5", "unknown puzzle variant '5x5'"),
    ("cube-double-party-v0", "a task is named"),
    ("cube-double-navigate-v0", "no 'navigate' data for cube"),
    ("cube-double-play-singletask-x-v0", "'singletask-taskK'"),
    ("puzzle-4x5-oraclerep-v0", "'oraclerep' follows a dataset type"),
    ("puzzle-3x3-play", "ends in its version, e.g. 'puzzle-3x3-play-v0'"),
    ("puzzle-3x3-play-oraclerep", "ends in its version"),
    ("puzzle", "a task is named"),
    ("", "a task is named"),
])
def test_bad_names_say_what_is_wrong(name, message):
    with pytest.raises(ConfigError, match=message) as e:
        Task.parse(name)
    assert repr(name) in str(e.value)


def test_per_task_settings_of_the_paper():
    p = Task.parse("puzzle-4x5")
    assert p.settings() == dict(discount=0.999, subgoal_steps=25, q_agg="min",
                                actor_goals=(0.0, 0.5, 0.0, 0.5), hiql_expectile=0.7,
                                train_steps=5_000_000, replace_interval=1000)
    c = Task.parse("cube-double")  # the short-horizon appendix
    assert c.settings() == dict(discount=0.99, subgoal_steps=50, q_agg="min",
                                actor_goals=(0.0, 1.0, 0.0, 0.0), hiql_expectile=0.5,
                                train_steps=2_500_000, replace_interval=1000)
    h = Task.parse("humanoidmaze-giant")
    assert h.settings() == dict(discount=0.999, subgoal_steps=50, q_agg="mean",
                                actor_goals=(0.0, 0.0, 1.0, 0.0), hiql_expectile=0.5,
                                train_steps=5_000_000, replace_interval=4000)
    # An untuned task keeps its domain's values, with gamma 0.99 and 1M steps (our choice), and
    # takes its alphas from the domain's easier tuned task, else its main one.
    u = Task.parse("puzzle-3x3")
    assert u.settings() == dict(discount=0.99, subgoal_steps=25, q_agg="min",
                                actor_goals=(0.0, 0.5, 0.0, 0.5), hiql_expectile=0.7,
                                train_steps=1_000_000, replace_interval=1000)
    assert not u.paper_tuned and u.tuned_stand_ins == ("puzzle-3x3", "puzzle-4x4", "puzzle-4x5")
    assert Task.parse("pointmaze-medium").tuned_stand_ins == ("pointmaze-medium", "humanoidmaze-giant")


def test_the_paper_tasks_are_those_the_method_table_tunes():
    from hr.methods import METHODS, agent_config

    assert set(PAPER_TASKS) == {t for m in METHODS.values() for t in m.alphas}
    assert agent_config("sacbc", "puzzle-3x3").alpha == 0.3  # puzzle-4x4's
    assert agent_config("fql", "puzzle-3x3").alpha == 3  # puzzle-4x5's (4x4 has none)
    assert agent_config("iql", Task.parse("cube-double-play-oraclerep-v0")).alpha == 3


@pytest.mark.parametrize("notebook", ["data_scaling", "flat_ablations", "model_size",
                                      "sharsa_ablations", "singletask"])
def test_run_ids_of_the_cpu_presets_are_the_archived_ones(notebook):
    """The sweep builds its runs from parsed tasks; the runs of each cpu preset must keep the
    ids (and the settings) of the runs archived under results/runs/."""
    from hr.studies.registry import notebook_runs
    from hr.sweep import Run

    _, runs = notebook_runs(notebook, "cpu")
    assert runs
    for r in runs:
        spec = REPO / "results" / "runs" / r.id / "run.json"
        assert spec.is_file(), f"{notebook}: run {r.id} ({r.label}) is not archived"
        archived = json.loads(spec.read_text())
        assert archived["id"] == r.id and archived["task"] == r.task
        old = Run.from_json(archived)
        assert old.identity() == r.identity() and old.id == r.id
        assert archived["data"]["dataset_name"] == r.data.dataset_name
        assert archived["data"]["task"] == r.data.task


def test_every_archived_run_names_the_dataset_its_task_parses_to():
    """All archived runs (those of older presets too): the dataset name, the data's task and the
    dataset folder each run recorded are what its task's name parses to."""
    specs = sorted((REPO / "results" / "runs").glob("*/run.json"))
    assert specs
    for spec in specs:
        d = json.loads(spec.read_text())
        t = Task.parse(d["task"])
        assert t.name == d["task"]
        assert d["data"]["dataset_name"] == t.dataset_name, spec
        assert d["data"]["task"] == t.base and d["data"]["generate"] == t.generatable, spec
        assert Path(d["data"]["folder"]).name.startswith(t.files_name), spec


def test_a_task_name_is_parsed_once_however_many_runs_and_layers_read_it(monkeypatch):
    from hr import tasks
    from hr.studies.registry import notebook_runs
    from hr.train import TrainConfig

    seen = []
    real = tasks.Task._parse.__func__
    monkeypatch.setattr(tasks.Task, "_parse", classmethod(lambda cls, name: seen.append(name) or real(cls, name)))
    tasks._parse.cache_clear()
    _, runs = notebook_runs("data_scaling", "cpu")
    for run in runs:  # what each run's training reads again: its env name
        assert TrainConfig(env=run.data.dataset_name, agent=run.agent).task.base == "puzzle-3x3"
    assert len(runs) == 24 and sorted(seen) == sorted(set(seen))  # each name parsed once
    assert set(seen) <= {"puzzle-3x3", "puzzle-3x3-play-oraclerep-v0"}
    tasks._parse.cache_clear()
