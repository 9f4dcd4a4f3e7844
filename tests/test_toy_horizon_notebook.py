"""toy_horizon as a user meets it: presets, bad parameters, and a full `ci` run."""

import json

import pandas as pd
import papermill
import pytest
import yaml

from hr import workbook
from hr.config import ConfigError, build
from hr.studies.toy_horizon import ToyStudyConfig

NB = workbook.ROOT / "notebooks" / "toy_horizon.ipynb"
REQUIRED = ["study", "method", "n_step", "horizon", "seed", "width", "depth", "lr", "tau",
            "dataset", "steps", "success", "td_error", "q_error"]
FIGURES = ["toy_env", "toy_horizon", "toy_accumulation", "toy_abl", "toy_data_abl"]


def test_notebook_parameters_are_the_config_fields():
    assert workbook.notebook_parameters(NB) == {f for f in ToyStudyConfig.__dataclass_fields__}


def test_cpu_preset_is_the_notebook_default():
    defaults = {k: v["default"] for k, v in papermill.inspect_notebook(str(NB)).items()}
    cpu = yaml.safe_load(workbook.preset_path("toy_horizon", "cpu").read_text())
    for key, value in cpu.items():
        assert build(ToyStudyConfig, {key: value}) == build(ToyStudyConfig, {key: eval(defaults[key])}), key
    # ... and the config class defaults are the notebook defaults too.
    assert build(ToyStudyConfig, {k: eval(v) for k, v in defaults.items()}) == ToyStudyConfig()


@pytest.mark.parametrize("preset", ["ci", "cpu", "paper"])
def test_presets_are_valid(preset):
    build(ToyStudyConfig, workbook.load_preset("toy_horizon", preset))


def test_paper_preset_is_the_papers_settings():
    cfg = build(ToyStudyConfig, workbook.load_preset("toy_horizon", "paper"))
    assert cfg.horizons == (256, 512, 1024, 2048, 4096)
    assert (cfg.n_step, cfg.width, cfg.depth, cfg.batch_size) == (64, 512, 3, 512)
    assert (cfg.steps, cfg.eval_interval, cfg.seeds, cfg.lr, cfg.tau) == (5_000_000, 100_000, 4, 3e-4, 0.005)
    assert cfg.lr_schedule == "constant"


@pytest.mark.parametrize("values,name", [
    ({"horizons": [1, 8]}, "horizons"),
    ({"n_step": 0}, "n_step"),
    ({"n_step": 64, "horizons": [64]}, "n_step"),
    ({"steps": 0}, "steps"),
    ({"steps": -5}, "steps"),
    ({"steps": "many"}, "steps"),
    ({"horizon": [8]}, "horizon"),       # a typo of 'horizons'
    ({"lr": "fast"}, "lr"),
    ({"horizons": 8}, "horizons"),
    ({"lr_schedule": "linear"}, "lr_schedule"),
])
def test_bad_parameters_name_the_parameter(values, name):
    with pytest.raises(ConfigError, match=f"'{name}"):
        build(ToyStudyConfig, values)


def test_typo_suggests_the_known_name():
    with pytest.raises(ConfigError, match="did you mean 'horizons'"):
        build(ToyStudyConfig, {"horizns": [8]})


def test_runner_rejects_unknown_parameter_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match="'stepz'"):
        workbook.run("toy_horizon", "ci", {"stepz": 3, "results_root": str(tmp_path)})
    assert not any(tmp_path.iterdir())
    assert workbook.main(["toy_horizon", "--preset", "nope"]) == 2


def test_failed_run_leaves_results_untouched(tmp_path):
    old = tmp_path / "toy_horizon" / "ci"
    old.mkdir(parents=True)
    (old / "summary.csv").write_text("earlier results\n")
    # Passes the runner's key check, fails the notebook's range check (n_step >= H).
    # The notebook's ConfigError comes back as itself (the runner's one error line), not papermill's.
    with pytest.raises(ConfigError, match="n_step"):
        workbook.run("toy_horizon", "ci", {"n_step": 99, "results_root": str(tmp_path)}, progress=False)
    assert (old / "summary.csv").read_text() == "earlier results\n"
    assert sorted(p.name for p in (tmp_path / "toy_horizon").iterdir()) == ["ci"]


@pytest.mark.slow
def test_ci_preset_runs_and_writes_everything(tmp_path):
    out = workbook.run("toy_horizon", "ci", {"results_root": str(tmp_path / "results"),
                                             "cache_dir": str(tmp_path / "cache")}, progress=False)
    assert out == tmp_path / "results" / "toy_horizon" / "ci"
    for fig in FIGURES:
        for ext in ("png", "pdf"):
            assert (out / f"{fig}.{ext}").stat().st_size > 1000, fig
    summary = pd.read_csv(out / "summary.csv")
    assert set(REQUIRED) <= set(summary.columns)
    assert set(summary.study) == {"horizon", "ablation", "dataset"}
    claims = pd.read_csv(out / "claims.csv")  # the reading's claim tests, as a table
    assert claims.claim.iloc[-1] == "Q-error ratio grows with H (per decade)" and claims.verdict.notna().all()
    cfg = build(ToyStudyConfig, workbook.load_preset("toy_horizon", "ci"))
    horizon_rows = summary[summary.study == "horizon"]
    assert len(horizon_rows) == 2 * len(cfg.horizons) * cfg.seeds
    assert summary[["success", "td_error", "q_error"]].notna().all().all()
    per_pos = pd.read_csv(out / "q_error_per_position.csv")
    assert {"position", "steps_to_goal", "q_error"} <= set(per_pos.columns)
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and prov["wall_time_s"] > 0
    assert {"commit", "versions", "device"} <= set(prov)
    assert prov["versions"]["jax"]
    assert (out / "toy_horizon.ipynb").exists()
    # A second run reuses the cached groups.
    workbook.run("toy_horizon", "ci", {"results_root": str(tmp_path / "results"),
                                       "cache_dir": str(tmp_path / "cache")}, progress=False)
    assert len(list((tmp_path / "cache").glob("*/done.json"))) >= 2 * len(cfg.horizons)


def test_cli_overrides_after_the_preset(monkeypatch):
    seen = {}
    monkeypatch.setattr(workbook, "run", lambda nb, preset, overrides, kernel=None, **kw: seen.update(
        nb=nb, preset=preset, overrides=overrides) or workbook.ROOT)
    assert workbook.main(["toy_horizon", "--preset", "ci", "steps=800", "horizons=[8,16]"]) == 0
    assert seen == {"nb": "toy_horizon", "preset": "ci", "overrides": {"steps": 800, "horizons": [8, 16]}}


def test_cached_group_reports_this_configs_runs(tmp_path):
    """A group cached by another caller (the calibration script: runs of no study) is read back
    with this config's runs, so its rows reach the study's tables."""
    from hr.studies.toy_horizon import Run, train_group

    cfg = ToyStudyConfig(horizons=(8,), n_step=2, width=8, depth=1, batch_size=8, steps=20,
                         eval_interval=10, seeds=1, ablation_horizons=(), dataset_horizons=())
    bare = [Run("1-step DQN", 1, 8, "1step", 8, 1, cfg.lr, cfg.tau, 0)]
    train_group(cfg, bare, tmp_path)
    mine = [Run("1-step DQN", 1, 8, "1step", 8, 1, cfg.lr, cfg.tau, 0, studies=("horizon",))]
    out = train_group(cfg, mine, tmp_path)
    assert out["from_cache"] and out["members"][0].studies == ("horizon",)


def test_td_change_compares_the_ends_of_the_last_fifth():
    import numpy as np

    from hr.studies.toy_horizon import td_change

    step = np.arange(1, 101) * 10  # 100 chunks of 10 steps, T = 1000
    loss = np.where(step <= 850, 2.0, 1.0)
    assert td_change(loss, step, 1000) == pytest.approx(-0.5)  # (1 - 2) / 2
    assert td_change(np.ones(100), step, 1000) == 0.0
    assert np.isnan(td_change([1.0, 1.0], [500, 1000], 1000))  # no chunk in (0.8T, 0.85T]
