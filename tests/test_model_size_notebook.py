"""model_size as a user meets it: presets, the paper's ladder, runs shared with data_scaling,
a full `ci` run."""

import json

import notebook_checks as checks
import pandas as pd
import pytest

from hr import workbook
from hr.config import build
from hr.studies import data_scaling, model_size
from hr.studies.model_size import StudyConfig

NAME = "model_size"
FIGURES = ["size_scaling", "sacbc_size", "flat_abl_size", "model_size_bars"]
TABLES = ["results_model_size"]
DATA_KEYS = checks.SHARED_RUN_KEYS


def preset(name, notebook="model_size"):
    return build(StudyConfig, workbook.load_preset(notebook, name))


def test_notebook_parameters_are_the_config_fields():
    checks.check_parameters_are_the_config_fields(NAME)


def test_cpu_preset_is_the_notebook_default():
    checks.check_cpu_preset_is_the_notebook_default(NAME)


@pytest.mark.parametrize("name", ["ci", "cpu", "paper"])
def test_presets_are_valid_and_resolve_to_runs(name):
    runs = checks.check_preset_resolves_to_distinct_runs(NAME, name)
    assert {r.variant for r in runs} == set(preset(name).variants)  # no two variants are the same run


def test_cpu_preset_shares_data_scalings_runs():
    cpu, ds = preset("cpu"), preset("cpu", "data_scaling")
    for key in DATA_KEYS:
        assert getattr(cpu, key) == getattr(ds, key), key
    assert cpu.sizes == (1,) and cpu.seeds == 2
    runs = model_size.study_runs(cpu)
    ds_ids = {(r.agent, r.num_shards, r.seed): r.id for r in data_scaling.study_runs(ds)}
    default = [r for r in runs if r.variant == "MLP [256]x4"]
    assert len(default) == ds.seeds == 3  # one run set, one number: all of data_scaling's seeds
    for r in default:
        assert r.id == ds_ids["sacbc", 1, r.seed]
    for v, agent in (("n-SAC+BC", "nsacbc"), ("SHARSA", "sharsa")):
        mine = [r for r in runs if r.variant == v]
        assert len(mine) == ds.seeds and all(r.id == ds_ids[agent, 1, r.seed] for r in mine), v
    # A ladder of small networks: MLPs, ResMLPs and Transformers, all SAC+BC.
    networks = {r.agent_config["network"] for r in runs if r.agent == "sacbc"}
    assert networks == {"mlp", "resmlp", "transformer"}
    assert all(max(r.agent_config["value_hidden"]) <= 512 for r in runs)


def test_paper_preset_is_the_papers_ablation():
    cfg = preset("paper")
    expected = model_size.ladder_variants(model_size.paper_ladder(), train={"Transformer 41M": {"batch_size": 256}})
    expected.update({"n-SAC+BC": {"methods": ["nsacbc"]}, "SHARSA": {"methods": ["sharsa"]}})
    assert cfg.variants == expected
    runs = model_size.study_runs(cfg)
    assert len(runs) == len(expected) * 4 * 4
    assert {r.task for r in runs} == {"cube-octuple", "puzzle-4x5", "puzzle-4x6", "humanoidmaze-giant"}
    assert {r.size for r in runs} == {1_001_000_000, 1_000_250_000}  # the 1B datasets
    by = {(r.task, r.variant): r for r in runs}
    for r in runs:
        assert (r.train["eval_interval"], r.train["eval_episodes"], r.train["steps"]) == (250_000, 15, 5_000_000)
        assert r.train["batch_size"] == (256 if r.variant == "Transformer 41M" else 1024)
        assert r.agent_config["lr"] == (1e-4 if r.variant in ("MLP [4096]x8", "ResMLP [4096]x3") else 3e-4)
    assert by["puzzle-4x6", "MLP [1024]x4"].agent_config["value_hidden"] == [1024] * 4
    assert by["puzzle-4x6", "SHARSA"].agent_config["value_hidden"] == [1024] * 4
    assert by["cube-octuple", "MLP [4096]x8"].agent_config["alpha"] == 10
    big = model_size.param_counts("sacbc", "puzzle-4x6", by["puzzle-4x6", "MLP [4096]x8"].agent_config,
                                  dims=(115, 5, 24))
    assert round(big["total"] / 1e6) == 591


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
    counts = pd.read_csv(out / "param_counts.csv")
    assert list(counts.variant) == list(cfg.variants)
    row = counts.set_index("variant").loc["MLP [32]x2"]
    assert row.params == model_size.param_counts("sacbc", "puzzle-3x3", {"actor_hidden": [32, 32],
                                                                        "value_hidden": [32, 32]})["total"]
    assert "MLP [32]x2" in (out / "param_counts.md").read_text()
    assert r"\begin{tabular}" in (out / "param_counts.tex").read_text()
    evals = pd.read_csv(out / "evals.csv")
    assert evals.run.nunique() == len(cfg.variants)
    status = pd.read_csv(out / "sweep_status.csv")
    assert (status.status == "finished").all()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and len(prov["run_ids"]) == len(cfg.variants)
    assert prov["param_counts"]["puzzle-3x3 / MLP [32]x2"] == row.params
    assert (out / "model_size.ipynb").exists()


def test_reading_compares_sizes_and_the_horizon_reduction_reference():
    cfg = preset("cpu")
    rows = [("MLP [128]x4", "MLP", 0.3e6, [0.10, 0.12] * 2), ("MLP [512]x4", "MLP", 4.0e6, [0.30, 0.34] * 2),
            ("ResMLP [256]x2", "ResMLP", 1.0e6, [0.10, 0.14] * 2),
            ("ResMLP [256]x4", "ResMLP", 2.0e6, [0.12, 0.12] * 2),
            ("SHARSA", "horizon reduction", 1.5e6, [0.40, 0.42] * 2)]
    counts = pd.DataFrame([{"task": "puzzle-3x3", "variant": v, "family": f, "params": n} for v, f, n, _ in rows])
    pts = pd.DataFrame([{"task": "puzzle-3x3", "variant": v, "size": 100_100, "seed": s, "success": x}
                        for v, _, _, xs in rows for s, x in enumerate(xs)])
    text = model_size.reading(cfg, pts, counts, ["MLP", "ResMLP"], model_size.study_runs(cfg))
    assert "SAC+BC networks best MLP [512]x4 (32.0%, above every other one)" in text
    assert "MLP: from 300K to 4.0M parameters (13x): MLP [512]x4 is above MLP [128]x4 (+21.0 points" in text
    assert "ResMLP: from 1.0M to 2.0M parameters (2x): ResMLP [256]x4 and ResMLP [256]x2 are equal" in text
    assert "Horizon reduction: SHARSA (1.5M) 41.0% [" in text
    assert "reach it (above it, or equal to within 5 points): 0 of 4; shown below it: 4 of 4." in text
