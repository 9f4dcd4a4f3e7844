"""singletask as a user meets it: presets, the paper's table, a full `ci` run."""

import json

import latex_check
import notebook_checks as checks
import pandas as pd
import pytest

from hr import tables, workbook
from hr.config import build
from hr.studies import data_scaling, singletask
from hr.studies.singletask import StudyConfig

NB = workbook.ROOT / "notebooks" / "singletask.ipynb"
FIGURES = ["singletask_bars", "singletask_curves"]
TABLES = ["singletask", "singletask_last3"]


def _defaults():
    return checks.notebook_defaults("singletask")


def _cfg(preset):
    return build(StudyConfig, {**_defaults(), **workbook.load_preset("singletask", preset)})


def test_notebook_parameters_are_the_config_fields():
    checks.check_parameters_are_the_config_fields("singletask")


def test_cpu_preset_is_the_notebook_default():
    checks.check_cpu_preset_is_the_notebook_default("singletask", complete=False)


@pytest.mark.parametrize("preset", ["ci", "cpu", "paper"])
def test_presets_are_valid_and_resolve_to_runs(preset):
    runs = singletask.singletask_runs(_cfg(preset))
    assert len({r.id for r in runs}) == len(runs) > 0
    assert all(r.data.dataset_name.split("-")[-3] == "singletask" or "singletask" in r.data.dataset_name
               for r in runs)


def test_cpu_preset_is_on_the_shared_cpu_footing():
    """The cpu preset trains on the very 0.1M shard of data_scaling's cpu preset, at its network,
    batch, steps and evaluation settings: six methods, three seeds, on single-task 1."""
    runs = singletask.singletask_runs(_cfg("cpu"))
    ds = build(data_scaling.DataScalingConfig, workbook.load_preset("data_scaling", "cpu"))
    gc = [r for r in data_scaling.study_runs(ds) if r.num_shards == 1]
    assert {r.data.folder for r in runs} == {gc[0].data.folder}
    assert {dataclasses_without_name(r.data) for r in runs} == {dataclasses_without_name(gc[0].data)}
    assert {r.size for r in runs} == {100_100} and len(runs) == 18  # six methods, three seeds
    assert {r.data.dataset_name for r in runs} == {"puzzle-3x3-play-singletask-task1-v0"}
    for r in runs:
        assert r.agent_config["value_hidden"] == gc[0].agent_config["value_hidden"] == [256] * 4
        for k in ("steps", "batch_size", "eval_interval", "eval_episodes", "eval_from"):
            assert r.train[k] == gc[0].train[k], k


def dataclasses_without_name(spec):
    import dataclasses

    return dataclasses.replace(spec, dataset_name="")


def test_paper_preset_is_the_papers_table():
    cfg = _cfg("paper")
    runs = singletask.singletask_runs(cfg)
    assert len(runs) == 4 * 6 * 4
    assert {r.data.dataset_name for r in runs} == {
        "cube-quadruple-play-singletask-task1-v0", "puzzle-4x5-play-singletask-task1-v0",
        "puzzle-4x6-play-singletask-task1-v0", "humanoidmaze-giant-navigate-singletask-task1-v0"}
    by = {(r.task.split("-")[0], r.variant): r for r in runs}
    assert by["cube", "SAC+BC"].size == 100 * 1001 * 1000  # 100M
    assert by["puzzle", "SAC+BC"].size == 1000 * 1001 * 1000  # 1B
    assert by["humanoidmaze", "SAC+BC"].size == 250 * 4001 * 1000
    assert by["humanoidmaze", "SAC+BC"].agent_config["alpha"] == 0.01
    assert by["humanoidmaze", "n-SAC+BC"].agent_config["alpha"] == 0.01
    assert by["puzzle", "n-SAC+BC"].agent_config["alpha"] == 0.1
    for dom in ("cube", "puzzle", "humanoidmaze"):
        sarsa, iql = by[dom, "SARSA"].agent_config, by[dom, "IQL"].agent_config
        assert (sarsa["expectile"], sarsa["actor_loss"], sarsa["alpha"]) == (0.5, "awr", 10.0)
        assert (iql["expectile"], iql["actor_loss"], iql["alpha"]) == (0.7, "awr", 10.0)
        assert by[dom, "SHARSA (κ 0.7)"].agent_config["value_learning"] == "iql"
        assert by[dom, "SHARSA (κ 0.7)"].agent_config["value_expectile"] == 0.7
    for r in runs:
        assert r.train["steps"] == 1_000_000 and r.agent_config["value_hidden"] == [1024] * 4
        assert (r.train["batch_size"], r.train["eval_episodes"]) == (1024, 15)
    assert cfg.early_step == 1_000_000 and cfg.seeds == 4


@pytest.mark.slow
def test_ci_preset_runs_and_writes_every_figure_and_table(tmp_path):
    out = checks.run_ci("singletask", tmp_path, FIGURES)
    cfg = _cfg("ci")
    for name in TABLES:
        long = pd.read_csv(out / f"{name}.csv")
        assert len(long) == len(cfg.variants) and long["mean"].between(0, 1).all()
        assert "SARSA" in (out / f"{name}.md").read_text()
        assert r"\begin{tabular}" in (out / f"{name}.tex").read_text()
        # The paper's row of horizon reduction types, under the header.
        types = [tables.horizon_reduction_type(v.get("methods", cfg.methods)) for v in cfg.variants.values()]
        assert "| *horizon reduction type* | " + " | ".join(types) + " |" in (out / f"{name}.md").read_text()
    rc, log = latex_check.compile_tables([out / f"{name}.tex" for name in TABLES], tmp_path)
    assert rc == 0, log
    evals = pd.read_csv(out / "evals.csv")
    assert evals.run.nunique() == len(cfg.variants)
    assert sorted(set(evals.step)) == [1, 25, 50, 75, 100]
    assert list((tmp_path / "datasets").iterdir())[0].name == "puzzle-3x3-play-v0-e2-l101-s0"
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and len(prov["run_ids"]) == len(cfg.variants)
    assert (out / "singletask.ipynb").exists()


def test_reading_judges_the_papers_comparisons():
    cfg = _cfg("cpu")
    seeds = {"SARSA": [0.0, 0.0], "IQL": [0.10, 0.12], "SAC+BC": [0.20, 0.40],
             "n-SAC+BC": [0.0, 0.30], "SHARSA (κ 0.5)": [0.50, 0.52], "SHARSA (κ 0.7)": [0.11, 0.12]}
    seeds = {v: xs * 2 for v, xs in seeds.items()}  # 4 seeds a side: claims can be made
    task = cfg.tasks[0]
    pts = pd.DataFrame([{"task": task, "variant": v, "size": 100_100, "seed": s, "success": x}
                        for v, xs in seeds.items() for s, x in enumerate(xs)])
    text = singletask.reading(cfg, pts)
    assert f"- **{task}**: best SHARSA (κ 0.5) (51.0%, above every other one)" in text
    assert "SAC+BC 30.0% [" in text and "(4 seeds): seeds 20.0, 40.0, 20.0, 40.0" in text
    lines = text.splitlines()
    assert any("above 0 in every seed: SHARSA (κ 0.5), SHARSA (κ 0.7) (of n-SAC+BC, SHARSA (κ 0.5), "
               "SHARSA (κ 0.7))" in ln for ln in lines)
    said = {ln.split(":")[1].strip(): ln for ln in lines if ln.strip().startswith("- paper:")}
    assert "SHARSA (κ 0.5) is above SARSA" in said["SHARSA (κ 0.5) above SARSA"]
    assert "equal to within 5 points" in said["SHARSA (κ 0.7) above IQL"]
    assert "cannot tell" in said["n-SAC+BC above SAC+BC"]
    assert "the best horizon-reduction method against the best standard one: SHARSA (κ 0.5) is above SAC+BC" in text
    assert "(preset `cpu`: 3 seeds, 15 episodes per goal per evaluation" in text
    assert "Welch's t test at 5%" in text
    three = singletask.reading(cfg, pts[pts.seed < 3])
    assert " is above " not in three and "cannot tell SHARSA (κ 0.5) from SARSA at 3 vs 3 seeds" in three
    empty = singletask.reading(cfg, pts.assign(success=0.0))
    assert "no method solved the task in any evaluated episode" in empty
