"""flat_ablations as a user meets it: presets, the paper's ablations, runs shared with
data_scaling, a full `ci` run."""

import json

import notebook_checks as checks
import pandas as pd
import pytest

from hr import workbook
from hr.config import build
from hr.studies import data_scaling, flat_ablations
from hr.studies.flat_ablations import StudyConfig

NAME = "flat_ablations"
FIGURES = ["flat_abl", "flat_abl_bars"]
TABLES = ["results_flat_abl"]
DATA_KEYS = checks.SHARED_RUN_KEYS


def preset(name, notebook="flat_ablations"):
    return build(StudyConfig, workbook.load_preset(notebook, name))


def by_variant(runs):
    return {r.variant: r for r in runs}


def test_notebook_parameters_are_the_config_fields():
    checks.check_parameters_are_the_config_fields(NAME)


def test_cpu_preset_is_the_notebook_default():
    checks.check_cpu_preset_is_the_notebook_default(NAME)


@pytest.mark.parametrize("name", ["ci", "cpu", "paper"])
def test_presets_are_valid_and_resolve_to_runs(name):
    runs = checks.check_preset_resolves_to_distinct_runs(NAME, name)
    assert {r.variant for r in runs} == set(preset(name).variants)  # no two variants are the same run


def ablation_checks(runs, default_batch, default_steps, longer_factor=5):
    v = by_variant(runs)
    base = v["SAC+BC (default)"]
    assert base.agent == "sacbc" and v["FQL"].agent == "fql"
    assert v["10 critics"].agent_config["num_qs"] == 10 and base.agent_config["num_qs"] == 2
    assert v["weight decay 0.01"].agent_config["weight_decay"] == 0.01 and base.agent_config["weight_decay"] == 0
    assert v["lr 1e-4"].agent_config["lr"] == 1e-4 < base.agent_config["lr"] == 3e-4
    assert v["tau 0.001"].agent_config["tau"] == 0.001 < base.agent_config["tau"] == 0.005
    assert base.train["batch_size"] == default_batch and base.train["steps"] == default_steps
    larger = [r for r in runs if r.train["batch_size"] > default_batch]
    assert len({r.variant for r in larger}) == 1 and larger[0].agent == "sacbc"
    longer = [r for r in runs if r.train["steps"] > default_steps]
    assert {r.train["steps"] for r in longer} == {longer_factor * default_steps} and longer[0].agent == "sacbc"
    # Each ablation changes one thing: its config differs from the default's only there.
    for name in ("10 critics", "weight decay 0.01", "lr 1e-4", "tau 0.001"):
        diff = {k for k in base.agent_config if base.agent_config[k] != v[name].agent_config[k]}
        assert len(diff) == 1 and v[name].train == base.train, name
    assert {v["n-SAC+BC"].agent, v["SHARSA"].agent} == {"nsacbc", "sharsa"}


def test_cpu_preset_shares_data_scalings_runs():
    cpu, ds = preset("cpu"), preset("cpu", "data_scaling")
    for key in DATA_KEYS:
        assert getattr(cpu, key) == getattr(ds, key), key
    assert cpu.sizes == (1,) and cpu.seeds == 2
    runs = flat_ablations.study_runs(cpu)
    ds_ids = {(r.agent, r.num_shards, r.seed): r.id for r in data_scaling.study_runs(ds)}
    for v, agent in (("SAC+BC (default)", "sacbc"), ("n-SAC+BC", "nsacbc"), ("SHARSA", "sharsa")):
        mine = [r for r in runs if r.variant == v]
        # one run set, one number: the shared variants take all of data_scaling's seeds
        assert len(mine) == ds.seeds == 3 and all(r.id == ds_ids[agent, 1, r.seed] for r in mine), v
    ablation_checks([r for r in runs if r.seed == 0], 256, 30_000, longer_factor=3)


def test_paper_preset_is_the_papers_ablation():
    cfg = preset("paper")
    runs = flat_ablations.study_runs(cfg)
    assert len(runs) == len(cfg.variants) * 4 * 4
    assert {r.task for r in runs} == {"cube-octuple", "puzzle-4x5", "puzzle-4x6", "humanoidmaze-giant"}
    assert {r.size for r in runs} == {1_001_000_000, 1_000_250_000}  # the 1B datasets
    for task in cfg.tasks:
        ablation_checks([r for r in runs if r.task == task and r.seed == 0], 1024, 5_000_000)
    for r in runs:
        assert r.agent_config["value_hidden"] == [1024] * 4
        assert (r.train["eval_interval"], r.train["eval_episodes"]) == (250_000, 15)
    fql = [r for r in runs if r.agent == "fql"]
    assert {r.agent_config["alpha"] for r in fql} == {3}
    assert max(r.train["steps"] for r in runs) == 25_000_000


@pytest.mark.slow
def test_ci_preset_runs_and_writes_every_figure_and_table(tmp_path):
    out = checks.run_ci(NAME, tmp_path, FIGURES)
    cfg = preset("ci")
    for name in TABLES:
        long = pd.read_csv(out / f"{name}.csv")
        assert list(long.columns) == ["task", "size", "method", "mean", "std", "n", "low", "high", "bold"]
        assert set(long.method) == set(cfg.variants) and long["mean"].between(0, 1).all()
        assert r"\begin{tabular}" in (out / f"{name}.tex").read_text()
        assert "| task | size |" in (out / f"{name}.md").read_text()
    evals = pd.read_csv(out / "evals.csv")
    assert evals.run.nunique() == len(cfg.variants)
    points = pd.read_csv(out / "points.csv")
    assert len(points) == len(cfg.variants)
    assert points.set_index("variant").loc["5x steps (1K)", "last_step"] == 1000
    status = pd.read_csv(out / "sweep_status.csv")
    assert (status.status == "finished").all()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and len(prov["run_ids"]) == len(cfg.variants)
    assert (out / "flat_ablations.ipynb").exists()


def test_reading_judges_each_ablation_against_the_default_and_horizon_reduction():
    cfg = preset("cpu")
    runs = flat_ablations.study_runs(cfg)
    seeds = {v: [0.10, 0.12] * 2 for v in cfg.variants}  # 4 seeds a side: claims can be made
    seeds.update({"FQL": [0.30, 0.32] * 2, "lr 1e-4": [0.0, 0.02] * 2, "n-SAC+BC": [0.20, 0.22] * 2,
                  "SHARSA": [0.40, 0.42] * 2})
    pts = pd.DataFrame([{"task": "puzzle-3x3", "variant": v, "size": 100_100, "seed": s, "success": x}
                        for v, xs in seeds.items() for s, x in enumerate(xs)])
    text = flat_ablations.reading(cfg, pts, runs)
    assert "- **puzzle-3x3**: SAC+BC (default) 11.0% [" in text and "(4 seeds)." in text
    assert "FQL is above the default (+20.0 points" in text and "  - FQL 31.0% [" in text
    assert "lr 1e-4 is below the default (-10.0 points" in text
    assert "10 critics and the default are equal to within 5 points" in text
    assert "Ablations shown to be above the default: FQL." in text
    # SHARSA (41%) is the best reference; every ablation is shown below it
    assert "Horizon reduction: SHARSA 41.0% [" in text and "ablations shown to reach it" in text
    assert "): none; shown below it: FQL, 10 critics" in text
    # the same numbers at 2 seeds: no claim
    two = flat_ablations.reading(cfg, pts[pts.seed < 2], runs)
    assert "Ablations shown to be above the default: none." in two
    assert "cannot tell FQL from the default at 2 vs 2 seeds (+20.0 points; Welch p" in two
