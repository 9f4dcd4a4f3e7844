"""sharsa_ablations as a user meets it: presets, the run shared with data_scaling, the paper's
grid, a full `ci` run writing every figure and table."""

import json

import notebook_checks as checks
import pandas as pd
import pytest
import yaml

from hr import workbook
from hr.config import build
from hr.studies import data_scaling, sharsa_ablations
from hr.studies.sharsa_ablations import StudyConfig

NAME = "sharsa_ablations"
NB = workbook.ROOT / "notebooks" / f"{NAME}.ipynb"
FIGURES = ["sharsa_abl", "sharsa_abl_curves"]
TABLES = ["results_sharsa_abl", "results_sharsa_abl_early"]
DEFAULT_LABELS = ("SARSA", "rejection sampling", "BCE")
OPTIONS = {"IQL κ=0.7": {"value_learning": "iql", "value_expectile": 0.7},
           "IQL κ=0.9": {"value_learning": "iql", "value_expectile": 0.9},
           "DDPG+BC (Gaussian)": {"high_extraction": "ddpgbc"},
           "FQL (flow)": {"high_extraction": "fql"},
           "regression": {"value_loss": "squared"}}


def _cfg(preset):
    return build(StudyConfig, workbook.load_preset(NAME, preset))


def test_notebook_parameters_are_the_config_fields():
    assert workbook.notebook_parameters(NB) == set(StudyConfig.__dataclass_fields__)


def _notebook_defaults() -> dict:
    """The parameters cell, executed (papermill's inspection reads one line per value)."""
    cell = next(c for c in json.loads(NB.read_text())["cells"]
                if "parameters" in c.get("metadata", {}).get("tags", []))
    namespace: dict = {}
    exec("".join(cell["source"]), {}, namespace)
    return namespace


def test_cpu_preset_is_the_notebook_default():
    defaults = _notebook_defaults()
    assert set(defaults) == set(StudyConfig.__dataclass_fields__)
    cpu = yaml.safe_load(workbook.preset_path(NAME, "cpu").read_text())
    assert set(cpu) <= set(defaults)
    for key, value in cpu.items():
        assert build(StudyConfig, {key: value}) == build(StudyConfig, {key: defaults[key]}), key
    assert build(StudyConfig, cpu) == build(StudyConfig, defaults)


@pytest.mark.parametrize("preset", ["ci", "cpu", "paper"])
def test_presets_are_valid_and_resolve_to_the_ablation_runs(preset):
    cfg = _cfg(preset)
    runs = sharsa_ablations.study_runs(cfg)
    assert len({r.id for r in runs}) == len(runs) > 0
    assert {r.agent for r in runs} == {"sharsa"}
    # six settings: the default (named three times, with its own seed count where it sets one)
    # and the five options
    cells = sum(len(cfg.task_sizes.get(t, cfg.sizes)) for t in cfg.tasks)
    default_seeds = cfg.variants["SARSA"].get("seeds", cfg.seeds)
    assert len(runs) == (5 * cfg.seeds + default_seeds) * cells
    assert set(cfg.variants) == {*DEFAULT_LABELS, *OPTIONS}
    by_label = {r.variant: r for r in runs if r.seed == 0 and r.task == cfg.tasks[0]}
    assert set(by_label) == {"SARSA", *OPTIONS}  # the default's aliases share SARSA's runs
    default = by_label["SARSA"].agent_config
    assert (default["value_learning"], default["high_extraction"], default["value_loss"]) == (
        "sarsa", "rejection", "bce")
    for label, options in OPTIONS.items():
        cfg_of = by_label[label].agent_config
        assert all(cfg_of[k] == v for k, v in options.items()), label
        # one choice changed at a time
        assert {k for k in default if default[k] != cfg_of[k]} == {k for k in options if default[k] != options[k]}


def test_cpu_default_variant_is_data_scalings_sharsa_run():
    ours = {(r.variant, r.seed): r for r in sharsa_ablations.study_runs(_cfg("cpu"))}
    scaling = data_scaling.study_runs(build(StudyConfig, workbook.load_preset("data_scaling", "cpu")))
    theirs = {r.seed: r for r in scaling if r.agent == "sharsa" and r.num_shards == 1}
    assert set(theirs) == {0, 1, 2}  # all of data_scaling's seeds: one run set, one number
    for seed, r in theirs.items():
        assert ours["SARSA", seed].id == r.id
    assert all(r.size == 100_100 and r.task == "puzzle-3x3" for r in ours.values())
    assert {r.train["eval_episodes"] for r in ours.values()} == {15}
    assert {r.train["steps"] for r in ours.values()} == {r.train["steps"] for r in scaling}


def test_paper_preset_is_the_papers():
    cfg = _cfg("paper")
    runs = sharsa_ablations.study_runs(cfg)
    assert set(cfg.tasks) == {"cube-octuple", "puzzle-4x5", "puzzle-4x6", "humanoidmaze-giant"}
    assert len(runs) == 6 * 4 * 4 and {r.seed for r in runs} == set(range(4))
    assert {r.size for r in runs if r.task != "humanoidmaze-giant"} == {1_001_000_000}  # 1B
    assert {r.size for r in runs if r.task == "humanoidmaze-giant"} == {250 * 1000 * 4001}  # 1B
    by = {(r.task, r.variant, r.seed): r for r in runs}
    assert by["puzzle-4x5", "SARSA", 0].agent_config["subgoal_steps"] == 25
    assert by["cube-octuple", "SARSA", 0].agent_config["subgoal_steps"] == 50
    assert by["humanoidmaze-giant", "SARSA", 0].agent_config["q_agg"] == "mean"
    assert by["cube-octuple", "SARSA", 0].agent_config["num_samples"] == 32
    for r in runs:
        assert r.agent_config["value_hidden"] == [1024] * 4 and r.agent_config["actor_hidden"] == [1024] * 4
        assert (r.train["batch_size"], r.train["eval_interval"], r.train["eval_episodes"]) == (1024, 250_000, 15)
        assert r.train["steps"] == 5_000_000
    # the default variant is data_scaling's paper SHARSA run at 1B
    ds = build(StudyConfig, workbook.load_preset("data_scaling", "paper"))
    scaling = {r.id for r in data_scaling.study_runs(ds)}
    assert {r.id for r in runs if r.variant == "SARSA"} <= scaling
    assert cfg.backend == "ray" and cfg.early_step == 1_000_000


@pytest.mark.slow
def test_ci_preset_runs_and_writes_every_figure_and_table(tmp_path):
    out = checks.run_ci(NAME, tmp_path, FIGURES)
    cfg = _cfg("ci")
    labels = list(cfg.variants)
    for name in TABLES:
        long = pd.read_csv(out / f"{name}.csv")
        assert list(long.columns) == ["task", "size", "method", "mean", "std", "n", "low", "high", "bold"]
        assert list(long["method"]) == labels  # one column per label, in order
        assert long["mean"].between(0, 1).all()
        checks.check_bold_follows_the_rule(long)
        # the default's three names are the same runs
        m = long.set_index("method")["mean"]
        assert m["SARSA"] == m["rejection sampling"] == m["BCE"]
        assert "| task | size | SARSA |" in (out / f"{name}.md").read_text()
        assert r"\begin{tabular}" in (out / f"{name}.tex").read_text()
    evals = pd.read_csv(out / "evals.csv")
    assert evals.run.nunique() == 6 and set(evals.variant) == set(labels)
    assert sorted(set(evals.step)) == [1, 50, 100, 150, 200]
    points = pd.read_csv(out / "points.csv")
    assert len(points) == len(labels) and (points.last_step == 200).all()
    status = pd.read_csv(out / "sweep_status.csv")
    assert len(status) == 6 and (status.status == "finished").all()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and prov["wall_time_s"] > 0 and len(prov["run_ids"]) == 6
    assert prov["variant_runs"]["BCE"] == prov["variant_runs"]["SARSA"]
    assert {"commit", "versions", "device"} <= set(prov)
    executed = (out / f"{NAME}.ipynb").read_text()
    assert "The paper's claim, SARSA is at least as good as IQL value learning:" in executed  # the reading
    assert len(list((tmp_path / "runs").glob("*/done.json"))) == 6


def test_reading_judges_each_panels_claim():
    cfg = _cfg("cpu")
    seeds = {"SARSA": [0.40, 0.42], "IQL κ=0.7": [0.20, 0.22], "IQL κ=0.9": [0.10, 0.12],
             "rejection sampling": [0.40, 0.42], "DDPG+BC (Gaussian)": [0.40, 0.43], "FQL (flow)": [0.41, 0.42],
             "BCE": [0.40, 0.42], "regression": [0.60, 0.62]}
    seeds = {v: xs * 2 for v, xs in seeds.items()}  # 4 seeds a side: claims can be made
    pts = pd.DataFrame([{"task": "puzzle-3x3", "variant": v, "size": 100_100, "seed": s, "success": x}
                        for v, xs in seeds.items() for s, x in enumerate(xs)])
    text = sharsa_ablations.reading(cfg, pts, sharsa_ablations.panels(cfg))
    assert "the default SHARSA 41.0% [" in text and "(seeds 40.0, 42.0, 40.0, 42.0; above 0 in every seed)" in text
    lines = {ln.split(":")[0].strip(" -"): ln for ln in text.splitlines()}
    assert "SARSA is above IQL κ=0.7 (+20.0 points" in lines["value learning"]
    assert "holds (the default is shown above every alternative)" in lines["value learning"]
    assert "a tie (every alternative equal to the default within the margin)" in lines[
        "high-level policy extraction"]
    assert "BCE is below regression" in lines["value loss"]
    assert "does not hold here" in lines["value loss"]
