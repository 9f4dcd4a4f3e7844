"""data_scaling as a user meets it: presets, the paper's grid, bad parameters, a full `ci` run."""

import json

import notebook_checks as checks
import pandas as pd
import papermill
import pytest
import yaml

from hr import readings, stats, workbook
from hr.config import ConfigError, build
from hr.studies import data_scaling
from hr.studies.data_scaling import DataScalingConfig

NB = workbook.ROOT / "notebooks" / "data_scaling.ipynb"
FIGURES = ["teaser", "flat_data", "hrl_data", "flat_main", "hrl_main", "flat_easy", "flat_easy_curves"]
TABLES = ["results_1", "results_2"]


def test_notebook_parameters_are_the_config_fields():
    assert workbook.notebook_parameters(NB) == set(DataScalingConfig.__dataclass_fields__)


def test_cpu_preset_is_the_notebook_default():
    defaults = {k: v["default"] for k, v in papermill.inspect_notebook(str(NB)).items()}
    cpu = yaml.safe_load(workbook.preset_path("data_scaling", "cpu").read_text())
    for key, value in cpu.items():
        assert build(DataScalingConfig, {key: value}) == build(DataScalingConfig, {key: eval(defaults[key])}), key
    assert build(DataScalingConfig, {k: eval(v) for k, v in defaults.items()}) == DataScalingConfig()


@pytest.mark.parametrize("preset", ["ci", "cpu", "paper", "calibration", "calibration_budget", "calibration_long",
                                    "calibration_alpha", "calibration_easy", "calibration_easy_budget",
                                    "calibration_sacbc_alpha", "calibration_easy_alpha", "cpu_levelled"])
def test_presets_are_valid_and_resolve_to_runs(preset):
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", preset))
    runs = data_scaling.study_runs(cfg)
    assert len({r.id for r in runs}) == len(runs) > 0


def test_cpu_preset_is_a_real_small_grid():
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "cpu"))
    runs = data_scaling.study_runs(cfg)
    assert len(runs) == 4 * 2 * 3  # methods x sizes x seeds
    assert sorted({r.size for r in runs}) == [100_100, 1_001_000]  # 0.1M and 1M
    assert {r.agent for r in runs} == {"fbc", "sacbc", "nsacbc", "sharsa"}
    assert {r.seed for r in runs} == {0, 1, 2}
    assert all(r.agent_config["value_hidden"] == [256] * 4 for r in runs)
    # 15 episodes per goal at every evaluation a figure reads (10K, 20K, 30K), none at step 1
    assert {(r.train["eval_episodes"], r.train["eval_from"], r.train["eval_interval"], r.train["steps"])
            for r in runs} == {(15, 10_000, 10_000, 30_000)}
    assert cfg.early_step == 10_000


def test_calibration_preset_trains_long_on_the_cpu_presets_data():
    """Issue #32's calibration: seed-0 SHARSA and SAC+BC on the cpu preset's 0.1M and 1M
    shards, each setting over a budget 4x the cpu preset's, cheaper than a batch-256 step."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration"))
    cpu = build(DataScalingConfig, workbook.load_preset("data_scaling", "cpu"))
    runs = data_scaling.study_runs(cfg)
    assert {r.data for r in runs} == {r.data for r in data_scaling.study_runs(cpu)}
    assert {r.num_shards for r in runs} == {1, 10}
    assert {r.agent for r in runs} == {"sharsa", "sacbc"} and {r.seed for r in runs} == {0}
    assert {(r.train["steps"], r.train["eval_from"], r.train["eval_interval"], r.train["eval_episodes"])
            for r in runs} == {(120_000, 20_000, 20_000, 15)}
    assert {(r.variant, r.train["batch_size"], len(r.agent_config["value_hidden"])) for r in runs} == {
        ("[256]x4 batch 64", 64, 4), ("[256]x2 batch 64", 64, 2)}
    assert cfg.workers == 1


def test_calibration_budget_preset_is_step_1s_kept_runs_at_twice_the_steps():
    """The budget doubled: the [256]x4 batch-64 runs of `calibration`, at 240K steps, same
    settings otherwise (so each can extend its finished 120K run), SHARSA at 1M first."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_budget"))
    step1 = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration"))
    runs = data_scaling.study_runs(cfg)
    kept = {(r.agent, r.num_shards): r for r in data_scaling.study_runs(step1) if r.variant == "[256]x4 batch 64"}
    assert [(r.agent, r.num_shards) for r in runs] == [("sharsa", 10), ("sharsa", 1), ("sacbc", 10), ("sacbc", 1)]
    for r in runs:
        short = kept[r.agent, r.num_shards]
        assert r.train["steps"] == 240_000 and short.train["steps"] == 120_000
        assert {**r.train, "steps": 0} == {**short.train, "steps": 0}
        assert r.agent_config == short.agent_config and r.data == short.data and r.seed == short.seed


def test_calibration_long_preset_is_sharsa_first_on_1m_of_puzzle_4x4():
    """Issue #32, step 3: the longer-horizon candidate, 1M transitions in shards of 10 episodes
    (so that the study's sizes can be 3 .. 100 shards), SHARSA first, 200K steps evaluated so
    that the last third holds three evaluations."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_long"))
    runs = data_scaling.study_runs(cfg)
    assert [r.agent for r in runs] == ["sharsa", "sacbc"]
    assert {(r.task, r.num_shards, r.size, r.seed) for r in runs} == {("puzzle-4x4", 100, 1_001_000, 0)}
    assert {(r.train["steps"], r.train["eval_from"], r.train["eval_interval"], r.train["batch_size"])
            for r in runs} == {(200_000, 25_000, 25_000, 64)}
    last_third = [s for s in range(25_000, 200_001, 25_000) if 3 * s >= 2 * 200_000]
    assert last_third == [150_000, 175_000, 200_000]


def test_calibration_easy_preset_is_sacbc_at_the_largest_and_smallest_size_of_cube_single():
    """Issue #32, step 3, the easier task: SAC+BC on cube-single at 1M then 0.03M (33x; shards
    of 10 episodes, nested), step 1's budget and setting, the last third three evaluations."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_easy"))
    runs = data_scaling.study_runs(cfg)
    assert [(r.agent, r.task, r.num_shards, r.size, r.seed) for r in runs] == [
        ("sacbc", "cube-single", 100, 1_001_000, 0), ("sacbc", "cube-single", 3, 30_030, 0)]
    assert {r.agent_config["alpha"] for r in runs} == {1.0}  # cube-double's, as the comment says
    assert {(r.train["steps"], r.train["eval_from"], r.train["eval_interval"], r.train["batch_size"])
            for r in runs} == {(120_000, 20_000, 20_000, 64)}


def test_calibration_easy_budget_preset_is_the_easy_runs_at_twice_the_steps():
    """The easier task's budget doubled: calibration_easy's two SAC+BC runs at 240K steps, same
    settings otherwise (so each can extend its finished 120K run), the largest size first."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_easy_budget"))
    short = {r.num_shards: r for r in data_scaling.study_runs(
        build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_easy")))}
    runs = data_scaling.study_runs(cfg)
    assert [(r.agent, r.task, r.num_shards) for r in runs] == [
        ("sacbc", "cube-single", 100), ("sacbc", "cube-single", 3)]
    for r in runs:
        s = short[r.num_shards]
        assert r.train["steps"] == 240_000 and s.train["steps"] == 120_000
        assert {**r.train, "steps": 0} == {**s.train, "steps": 0}
        assert r.agent_config == s.agent_config and r.data == s.data and r.seed == s.seed


def test_calibration_alpha_preset_is_a_grid_of_nsacbc_alphas_on_the_calibration_shard():
    """Issue #32, step 4: n-SAC+BC's alpha on puzzle-3x3 around the paper's 0.1, at the
    budget and setting of step 1, on the 0.1M shard its SHARSA and SAC+BC runs used."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_alpha"))
    step1 = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration"))
    runs = data_scaling.study_runs(cfg)
    assert {r.agent for r in runs} == {"nsacbc"}
    assert sorted(r.agent_config["alpha"] for r in runs) == [0.1, 0.3, 1.0, 3.0]
    kept = [r for r in data_scaling.study_runs(step1) if r.variant == "[256]x4 batch 64" and r.num_shards == 1]
    assert {r.data for r in runs} == {r.data for r in kept}
    assert {(r.train["steps"], r.train["eval_from"], r.train["eval_interval"], r.train["batch_size"])
            for r in runs} == {(r.train["steps"], r.train["eval_from"], r.train["eval_interval"],
                                r.train["batch_size"]) for r in kept}


def test_calibration_sacbc_alpha_preset_is_a_grid_of_sacbc_alphas_with_step_1s_run_in_it():
    """SAC+BC's inherited puzzle alpha (0.3) and its half-decade neighbours on the 0.1M shard at
    step 1's budget; the 0.3 run is step 1's SAC+BC run at 0.1M, the same run id."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_sacbc_alpha"))
    step1 = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration"))
    runs = data_scaling.study_runs(cfg)
    assert [(r.agent, r.agent_config["alpha"]) for r in runs] == [("sacbc", 0.3), ("sacbc", 1.0), ("sacbc", 0.1)]
    kept = [r for r in data_scaling.study_runs(step1)
            if r.variant == "[256]x4 batch 64" and r.num_shards == 1 and r.agent == "sacbc"]
    assert runs[0].id == kept[0].id


def test_calibration_easy_alpha_preset_is_a_grid_of_sacbc_alphas_on_cube_single_at_1m():
    """SAC+BC's inherited cube alpha (1) and its half-decade neighbours at the largest size and
    the levelled budget, then 10 (alpha 3 read best, at the grid's edge); the alpha-1 run is
    calibration_easy_budget's 1M run, the same run id."""
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_easy_alpha"))
    easy = build(DataScalingConfig, workbook.load_preset("data_scaling", "calibration_easy_budget"))
    runs = data_scaling.study_runs(cfg)
    assert [(r.agent, r.task, r.num_shards, r.agent_config["alpha"]) for r in runs] == [
        ("sacbc", "cube-single", 100, 1.0), ("sacbc", "cube-single", 100, 3.0), ("sacbc", "cube-single", 100, 0.3),
        ("sacbc", "cube-single", 100, 10.0)]
    # ids of the runs already made do not move with the added alpha
    assert [r.id for r in runs[1:3]] == ["2bc26ec3e1b12595", "53f180c9415c1b25"]
    assert runs[0].id == next(r.id for r in data_scaling.study_runs(easy) if r.num_shards == 100)
    assert {r.train["steps"] for r in runs} == {240_000}


def test_cpu_levelled_preset_is_the_calibrated_study():
    """Issue #32's study: 4 sizes spanning 33x, 4 seeds, the calibrated budget, evaluations at
    the early step results_1 reads and where the levelling check and the points need them."""
    from hr.config import evaluation_steps

    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "cpu_levelled"))
    runs = data_scaling.study_runs(cfg)
    sizes = sorted({r.size for r in runs})
    assert len(sizes) >= 4 and sizes[-1] / sizes[0] >= 30
    assert {r.seed for r in runs} == {0, 1, 2, 3}
    assert {(r.train["steps"], r.train["batch_size"], r.train["eval_episodes"]) for r in runs} == {(240_000, 64, 15)}
    (steps,) = {tuple(evaluation_steps(r.train["steps"], r.train["eval_interval"], r.train["eval_from"],
                                       r.train["eval_at"])) for r in runs}
    assert steps == (48_000, 120_000, 140_000, 160_000, 180_000, 200_000, 220_000, 240_000)
    assert cfg.early_step in steps and cfg.early_step * 5 == cfg.steps  # the paper's 1M of 5M
    check = stats.levelling([(s, 0.5) for s in steps], 75)  # the thirds as the levelling check takes them
    assert check["last_third_steps"] == [160_000, 180_000, 200_000, 220_000, 240_000]
    assert check["middle_third_steps"] == [120_000, 140_000]
    assert len(check["last_third_steps"]) >= stats.PAST_RISE_EVALS
    assert cfg.last_k == 3 and steps[-cfg.last_k:] == (200_000, 220_000, 240_000)
    # n-SAC+BC at the calibrated alpha (results/benchmarks/data_scaling_alpha.md)
    assert {r.agent_config["alpha"] for r in runs if r.agent == "nsacbc"} == {1.0}
    # SAC+BC at the inherited puzzle alpha, the best of its grid (data_scaling_sacbc_alpha.md), and
    # on the easier task, cube-single (flat_easy), at the best of its grid (data_scaling_easy_alpha.md)
    assert {(r.task, r.agent_config["alpha"]) for r in runs if r.agent == "sacbc"} == {("puzzle-3x3", 0.3),
                                                                                      ("cube-single", 3.0)}
    assert {(r.task, r.agent) for r in runs} == {("puzzle-3x3", m) for m in ("sharsa", "nsacbc", "sacbc")} | {
        ("cube-single", "sacbc")}
    assert len(runs) == 4 * 4 * 4
    # the runs are the same whichever methods and tasks join (their ids hash their own settings):
    # the puzzle-3x3 runs archived before cube-single joined keep their ids
    before = build(DataScalingConfig, {**workbook.load_preset("data_scaling", "cpu_levelled"),
                                       "easy_tasks": [], "task_agent_overrides": {}})
    assert {r.id for r in data_scaling.study_runs(before)} < {r.id for r in runs}
    assert {"597c89dc70557ccb", "d749d38d0a95b133", "9f2c7e23cad5e612"} <= {r.id for r in runs}
    fewer = build(DataScalingConfig, {**workbook.load_preset("data_scaling", "cpu_levelled"), "methods": ["sharsa"]})
    assert {r.id for r in data_scaling.study_runs(fewer)} < {r.id for r in runs}


def test_paper_preset_is_the_papers_grid():
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "paper"))
    runs = data_scaling.study_runs(cfg)
    main = [r for r in runs if r.task in cfg.tasks]
    assert len(main) == 9 * 4 * 4 * 4
    assert len(runs) == len(main) + 4 * 2 * 4 * 4  # + flat methods on the two easier tasks
    by = {(r.task, r.agent): r for r in runs}
    assert {r.size for r in runs if r.task == "puzzle-4x5"} == {1001 * 1000 * k for k in (1, 10, 100, 1000)}
    assert by["puzzle-4x5", "sharsa"].agent_config["subgoal_steps"] == 25
    assert by["cube-octuple", "sharsa"].agent_config["subgoal_steps"] == 50
    assert by["humanoidmaze-giant", "sharsa"].agent_config["q_agg"] == "mean"
    assert by["humanoidmaze-giant", "sharsa"].train["replace_interval"] == 4000
    assert by["humanoidmaze-giant", "sharsa"].data.generate is False
    assert by["cube-octuple", "sacbc"].agent_config["alpha"] == 10
    assert by["puzzle-4x6", "nsacbc"].agent_config["alpha"] == 0.1
    assert by["cube-double", "iql"].agent_config["alpha"] == 3
    assert by["puzzle-4x5", "iql"].train["steps"] == 5_000_000
    assert by["cube-double", "iql"].train["steps"] == 2_500_000
    assert by["cube-double", "iql"].agent_config["discount"] == 0.99
    assert by["puzzle-4x5", "crl"].agent_config["value_goals"] == [0.0, 1.0, 0.0, 0.0]
    for r in runs:
        assert r.agent_config["value_hidden"] == [1024] * 4 and r.agent_config["actor_hidden"] == [1024] * 4
        assert (r.train["batch_size"], r.train["eval_interval"], r.train["eval_episodes"]) == (1024, 250_000, 15)
        assert r.seed in range(4)
    assert cfg.early_step == 1_000_000 and cfg.backend == "ray"


@pytest.mark.parametrize("values,name", [
    ({"sizes": [0]}, "sizes"),
    ({"sizes": 3}, "sizes"),
    ({"methods": ["sharssa"]}, "methods"),
    ({"methods": []}, "methods"),
    ({"seeds": 0}, "seeds"),
    ({"steps": 100, "eval_interval": 50}, "steps"),
    ({"early_step": 4_000}, "early_step"),
    ({"backend": "slurm"}, "backend"),
    ({"workers": 0}, "workers"),
    ({"hidden": [0, 3]}, "hidden"),
    ({"task_data": {"puzzle-3x3": {"episodes": 3}}}, "task_data.puzzle-3x3"),
    ({"data_folders": {"cube-single": "x"}}, "data_folders"),
    ({"agent_overrides": {"nope": {}}}, "agent_overrides"),
    ({"task_agent_overrides": {"cube-single": {"sacbc": {"alpha": 3}}}}, "task_agent_overrides"),
    ({"task_agent_overrides": {"puzzle-3x3": {"nope": {}}}}, "task_agent_overrides.puzzle-3x3"),
    ({"task_agent_overrides": {"puzzle-3x3": {"sacbc": 3}}}, "task_agent_overrides.puzzle-3x3"),
    ({"step": 3}, "step"),  # a typo of 'steps'
])
def test_bad_parameters_name_the_parameter(values, name):
    with pytest.raises(ConfigError, match=f"'{name}"):
        build(DataScalingConfig, values)


def test_leaving_a_task_out_of_a_preset_says_which_entry_to_drop_too():
    """cpu_levelled tunes cube-single's SAC+BC alpha; running only its puzzle-3x3 runs
    (easy_tasks=[]) is refused with the way out, which gives the same puzzle-3x3 runs."""
    preset = workbook.load_preset("data_scaling", "cpu_levelled")
    with pytest.raises(ConfigError, match=r"'task_agent_overrides' names a task not in the grid: 'cube-single'"
                                          r".*drop its entry too, e\.g\. task_agent_overrides=\{\}"):
        build(DataScalingConfig, {**preset, "easy_tasks": []})
    only = build(DataScalingConfig, {**preset, "easy_tasks": [], "task_agent_overrides": {}})
    full = data_scaling.study_runs(build(DataScalingConfig, preset))
    assert {r.id for r in data_scaling.study_runs(only)} == {r.id for r in full if r.task == "puzzle-3x3"}


def test_an_early_step_of_eval_at_is_allowed_and_the_scope_lists_the_real_evaluations():
    """A preset that evaluates an early step (the table's) and the last third (the levelling
    check's) only: eval_at for the one, eval_from for the other."""
    values = {"steps": 120_000, "eval_interval": 20_000, "early_step": 20_000, "sizes": [1],
              "train_overrides": {"eval_from": 80_000, "eval_at": [20_000]}}
    cfg = build(DataScalingConfig, {**values, "early_step": 30_000, "train_overrides": {"eval_at": [30_000]}})
    assert cfg.early_step == 30_000
    cfg = build(DataScalingConfig, values)
    assert "evaluated at 20K, 80K, 100K and 120K with" in data_scaling.preset_scope(cfg)
    assert data_scaling.study_runs(cfg)[0].train["eval_at"] == [20_000]
    with pytest.raises(ConfigError, match="'early_step'.*eval_at"):
        build(DataScalingConfig, {**values, "early_step": 30_000})


def test_an_early_step_the_runs_do_not_evaluate_is_refused():
    """early_step must be an evaluation of the runs' schedule (hr.config.evaluation_steps): a
    multiple of eval_interval before eval_from is not one; eval_at must be a list."""
    values = {"steps": 120_000, "eval_interval": 20_000, "early_step": 20_000, "sizes": [1]}
    with pytest.raises(ConfigError, match=r"'early_step' .*: 80,000, 100,000, 120,000\), got 20,000"):
        build(DataScalingConfig, {**values, "train_overrides": {"eval_from": 80_000}})
    with pytest.raises(ConfigError, match="'train_overrides.eval_at' must be a list of steps, got 20000"):
        build(DataScalingConfig, {**values, "train_overrides": {"eval_at": 20_000}})
    cfg = build(DataScalingConfig, {**values, "train_overrides": {"eval_from": 60_000, "eval_at": [20_000]}})
    assert cfg.evaluated_steps(120_000) == [20_000, 60_000, 80_000, 100_000, 120_000]
    assert "evaluated at 20K, 60K, 80K, 100K and 120K with" in data_scaling.preset_scope(cfg)
    # Step 1 is evaluated (eval_from 1) but not listed in the scope: no figure reads it.
    cfg = build(DataScalingConfig, {**values, "early_step": 1, "train_overrides": {}})
    assert cfg.evaluated_steps(120_000)[:2] == [1, 20_000]
    assert "evaluated at 20K, 40K, 60K, 80K, 100K and 120K with" in data_scaling.preset_scope(cfg)


def test_an_override_for_one_task_changes_that_tasks_runs_only():
    """task_agent_overrides sets a method's setting on one task (an alpha tuned per task) over
    agent_overrides; the other task's runs keep theirs, run ids included."""
    values = {"tasks": ["puzzle-3x3"], "methods": ["sacbc", "nsacbc"], "easy_tasks": ["cube-single"],
              "easy_methods": ["sacbc"], "sizes": [1], "seeds": 1, "agent_overrides": {"nsacbc": {"alpha": 1.0}}}
    plain = {(r.task, r.agent): r for r in data_scaling.study_runs(build(DataScalingConfig, values))}
    tuned = {(r.task, r.agent): r for r in data_scaling.study_runs(build(DataScalingConfig, {
        **values, "task_agent_overrides": {"cube-single": {"sacbc": {"alpha": 3.0}},
                                           "puzzle-3x3": {"nsacbc": {"alpha": 0.3}}}}))}
    assert plain.keys() == tuned.keys()
    assert plain["cube-single", "sacbc"].agent_config["alpha"] == 1.0  # inherited (cube-double's)
    assert tuned["cube-single", "sacbc"].agent_config["alpha"] == 3.0
    assert tuned["puzzle-3x3", "nsacbc"].agent_config["alpha"] == 0.3  # over agent_overrides' 1
    assert tuned["puzzle-3x3", "sacbc"].id == plain["puzzle-3x3", "sacbc"].id
    assert tuned["cube-single", "sacbc"].id != plain["cube-single", "sacbc"].id


def test_bad_override_of_a_method_fails_before_any_work(tmp_path):
    cfg = build(DataScalingConfig, {"agent_overrides": {"fbc": {"alpha": 3}}, "dataset_root": str(tmp_path)})
    with pytest.raises(ConfigError, match="fbc on puzzle-3x3.*'alpha'"):
        data_scaling.study_runs(cfg)
    assert not any(tmp_path.iterdir())


def test_runner_rejects_unknown_parameter_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match="'stepz'"):
        workbook.run("data_scaling", "ci", {"stepz": 3, "results_root": str(tmp_path)})
    assert not any(tmp_path.iterdir())


def test_failed_run_leaves_results_untouched(tmp_path):
    old = tmp_path / "data_scaling" / "ci"
    old.mkdir(parents=True)
    (old / "results_2.csv").write_text("earlier results\n")
    # Passes the runner's key check, fails the notebook's range check.
    # The notebook's ConfigError comes back as itself (the runner's one error line), not papermill's.
    with pytest.raises(ConfigError, match="early_step"):
        workbook.run("data_scaling", "ci", {"early_step": 70, "results_root": str(tmp_path)}, progress=False)
    assert (old / "results_2.csv").read_text() == "earlier results\n"
    assert sorted(p.name for p in (tmp_path / "data_scaling").iterdir()) == ["ci"]


@pytest.mark.slow
def test_ci_preset_runs_and_writes_every_figure_and_table(tmp_path):
    params = {"results_root": str(tmp_path / "results"), "runs_root": str(tmp_path / "runs"),
              "dataset_root": str(tmp_path / "datasets")}
    out = workbook.run("data_scaling", "ci", params, progress=False)
    assert out == tmp_path / "results" / "data_scaling" / "ci"
    for fig in FIGURES:
        for ext in ("png", "pdf"):
            assert (out / f"{fig}.{ext}").stat().st_size > 1000, fig
    checks.check_clean(out / "data_scaling.ipynb")
    cfg = build(DataScalingConfig, workbook.load_preset("data_scaling", "ci"))
    n_runs = len(cfg.methods) * len(cfg.sizes) * cfg.seeds
    for name in TABLES:
        long = pd.read_csv(out / f"{name}.csv")
        assert list(long.columns) == ["task", "size", "method", "mean", "std", "n", "low", "high", "bold"]
        assert len(long) == len(cfg.sizes) * len(cfg.methods)
        assert long["mean"].between(0, 1).all()
        checks.check_bold_follows_the_rule(long)
        md = (out / f"{name}.md").read_text()
        assert "| task | size | flow BC | SHARSA |" in md and md.count("**") == 2 * int(long.bold.sum())
        assert r"\begin{tabular}" in (out / f"{name}.tex").read_text()
    evals = pd.read_csv(out / "evals.csv")
    assert evals.run.nunique() == n_runs
    assert sorted(set(evals.step)) == [1, 50, 100, 150, 200]
    points = pd.read_csv(out / "points.csv")
    assert len(points) == n_runs and (points.first_step == 100).all() and (points.last_step == 200).all()
    # the levelling check: one row per run, each judged by hr.stats.levelling on the episodes of
    # one evaluation (eval_episodes x the task's goals, its eval/taskN_success columns)
    levelling = pd.read_csv(out / "levelling.csv")
    assert "variant" not in levelling.columns  # the plain grid has none
    assert len(levelling) == n_runs and sorted(levelling.run) == sorted(evals.run.unique())
    verdicts = {*data_scaling.LEVELLED, "still climbing", "spread beyond binomial error", "flat at 0", "too short"}
    assert set(levelling.verdict) <= verdicts
    goals = sum(c.startswith("eval/task") and c.endswith("_success") for c in evals.columns)
    assert goals > 1 and (levelling.episodes == cfg.eval_episodes * goals).all()
    assert (levelling.last_third_steps == "150 200").all()  # steps >= 2/3 of 200
    md = (out / "levelling.md").read_text()
    assert md.count("\n| puzzle-3x3 |") == n_runs and f"of {n_runs} runs meet the criterion" in md
    hyp = pd.read_csv(out / "hyperparameters_per_method.csv", index_col=0)
    assert hyp.loc["agent.subgoal_steps", "puzzle-3x3 / sharsa"] == "25"
    status = pd.read_csv(out / "sweep_status.csv")
    assert (status.status == "finished").all() and (status["this call"] == "finished").all()
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["preset"] == "ci" and prov["wall_time_s"] > 0 and len(prov["run_ids"]) == n_runs
    assert {"commit", "versions", "device"} <= set(prov)
    assert (out / "data_scaling.ipynb").exists()
    # A second run reuses every finished run: nothing is trained again.
    out = workbook.run("data_scaling", "ci", params, progress=False)
    status = pd.read_csv(out / "sweep_status.csv")
    assert (status["this call"] == "skipped").all()
    assert len(list((tmp_path / "runs").glob("*/done.json"))) == n_runs


def _points(values):
    """One row per run from ``{(method, shards): [success per seed]}`` on puzzle-3x3."""
    return pd.DataFrame([{"task": "puzzle-3x3", "method": m, "size": 100_100 * k, "seed": s, "success": v,
                          "last_step": 30_000}
                         for (m, k), vals in values.items() for s, v in enumerate(vals)])


def test_reading_judges_the_papers_comparisons_and_data_scaling():
    cfg = DataScalingConfig()
    four = {("fbc", 1): [0.0, 0.0, 0.0, 0.0], ("sacbc", 1): [0.10, 0.12, 0.14, 0.12],
            ("nsacbc", 1): [0.10, 0.13, 0.13, 0.12], ("sharsa", 1): [0.30, 0.32, 0.34, 0.32],
            ("fbc", 10): [0.0, 0.0, 0.0, 0.0], ("sacbc", 10): [0.10, 0.12, 0.14, 0.12],
            ("nsacbc", 10): [0.10, 0.12, 0.14, 0.12], ("sharsa", 10): [0.50, 0.52, 0.54, 0.52]}
    pts = _points(four)
    text = data_scaling.reading(cfg, pts)
    assert readings.describe("SHARSA", four[("sharsa", 1)]) in text  # the one interval, as in the table
    small = text.split("- **puzzle-3x3, 1M")[0]
    assert "- **puzzle-3x3, 0.1M transitions**" in small
    assert "best SHARSA (32.0%, above every other one)" in small
    assert "SHARSA is above SAC+BC (+20.0 points" in small
    assert "SHARSA is above flow BC (+32.0 points" in small
    # n-SAC+BC vs SAC+BC: +0.0 mean, interval within +-5 points: a tie
    assert "n-SAC+BC and SAC+BC are equal to within 5 points" in small
    # SHARSA's multiple of SAC+BC's mean (32 / 12) and its lead over flow BC
    assert "SHARSA's mean success is 2.7x SAC+BC's and +32.0 points over flow BC's" in small
    scaling = text.split("from 0.1M to 1M")[1]
    assert "Shown to improve with more data: SHARSA (of 4 methods)" in scaling
    assert "flow BC cannot tell (+0.0 points; every value is 0)" in scaling
    # the update budget per size: 30K x 256 = 7.68M samples over 100,100 and 1,001,000 rows
    assert ("every size trains the same 30,000 steps of batch 256 (7.7M sampled transitions): "
            "76.7 passes over 0.1M, 7.7 passes over 1M") in scaling


    # the same gaps from 3 seeds: no claim, whatever the test says
    three = data_scaling.reading(cfg, _points({k: v[:3] for k, v in four.items()}))
    assert "is above" not in three and "are equal" not in three and "Shown to improve with more data: none" in three
    assert "cannot tell SHARSA from SAC+BC at 3 vs 3 seeds (+20.0 points; Welch p " in three
    assert "cannot tell the best at 3 seeds: SHARSA has the highest mean (32.0%)" in three


def test_reading_with_one_seed_cannot_tell():
    pts = _points({("sacbc", 1): [0.1], ("sharsa", 1): [0.4]})
    text = data_scaling.reading(DataScalingConfig(), pts)
    assert "cannot tell SHARSA from SAC+BC at 1 vs 1 seeds (+30.0 points; a claim needs 4 seeds per side)" in text
    assert "SHARSA's mean success is 4.0x SAC+BC's (means only, not a claim)." in text
    assert "improve with more data" not in text  # one size: no scaling reading


def test_reading_counts_one_method_in_the_singular():
    text = data_scaling.reading(DataScalingConfig(), _points({("sharsa", 1): [0.1], ("sharsa", 10): [0.3]}))
    assert "Shown to improve with more data: none (of 1 method)." in text
    assert "0 agree, 0 contradict, 1 cannot tell, of 1 method)." in text


def _lines(method, slopes, base, shards=(1, 10, 100, 1000)):
    """``{(method, shards): [success per seed]}`` whose seed k reads exactly ``base + slopes[k] * decades``."""
    return {(method, k): [base + b * i for b in slopes] for i, k in enumerate(shards)}


def test_reading_gives_each_methods_slope_and_sets_it_beside_the_paper():
    # 4 seeds x 4 sizes a decade apart: SHARSA rises 10 points per decade (seed slopes 8, 10, 12, 10),
    # SAC+BC is flat (seed slopes +1, -1, 0, 0 points per decade)
    pts = _points({**_lines("sharsa", [0.08, 0.10, 0.12, 0.10], 0.1), **_lines("sacbc", [0.01, -0.01, 0.0, 0.0], 0.3)})
    text = data_scaling.reading(DataScalingConfig(), pts)
    slope = text.split("**slope over log10 dataset size** (4 sizes, 0.1M to 100M), and where it plateaus:")[1]
    assert ("    - SAC+BC is flat with data to within 5 points per decade (+0.0 points per decade [-1.3, +1.3], "
            "t test p 1.000, 4 seeds at 4 sizes); no larger size is shown above the smallest, 0.1M.") in slope
    assert ("    - SHARSA rises with data (+10.0 points per decade [+7.4, +12.6], t test p 0.001, 4 seeds at 4 "
            "sizes); shown to improve up to the largest size, 100M: no plateau within the sizes run.") in slope
    # puzzle-3x3 is a main-grid task: flat SAC+BC is predicted to stop improving, SHARSA to keep improving
    assert "puzzle-3x3 is a main-grid task here (the paper's long-horizon role)" in slope
    assert ("This run: SAC+BC (predicted to stop improving) agrees (it is flat); SHARSA (predicted to improve) "
            "agrees (it rises) (2 agree, 0 contradict, 0 cannot tell, of 2 methods).") in slope
    # the same runs read as the easy task of figure flat_easy: a flat SAC+BC contradicts the paper
    easy = data_scaling.reading(DataScalingConfig(easy_tasks=("puzzle-3x3",)), pts)
    assert "an easy task here (figure flat_easy)" in easy
    assert "SAC+BC (predicted to improve) contradicts (it is flat)" in easy
    # 3 seeds: no slope is claimed and no plateau found
    three = data_scaling.reading(DataScalingConfig(), _points({k: v[:3] for k, v in _lines(
        "sharsa", [0.08, 0.10, 0.12, 0.10], 0.1).items()}))
    assert "cannot tell whether SHARSA rises or falls with data at 3 seeds" in three
    assert "plateau: cannot tell at 3 seeds" in three and "SHARSA (predicted to improve) cannot tell (" in three


def test_a_verdict_beside_the_paper_needs_the_runs_it_rests_on_to_level_off():
    # the runs of the test above; a run stopped mid-climb reads low: at the largest size it hides
    # a rise (SAC+BC's flat slope, 'agrees', is not shown) but cannot make one (SHARSA's rise stands)
    pts = _points({**_lines("sharsa", [0.08, 0.10, 0.12, 0.10], 0.1), **_lines("sacbc", [0.01, -0.01, 0.0, 0.0], 0.3)})

    def table(*short):
        return pd.DataFrame([{"task": "puzzle-3x3", "method": m, "size": 100_100 * k, "seed": s,
                              "levelled": (m, k, s) not in short,
                              "verdict": "still climbing" if (m, k, s) in short else stats.LEVELLED[0]}
                             for m in ("sharsa", "sacbc") for k in (1, 10, 100, 1000) for s in range(4)])

    text = data_scaling.reading(DataScalingConfig(), pts, levelling=table(("sacbc", 1000, 2), ("sharsa", 1000, 0)))
    assert ("This run: SAC+BC (predicted to stop improving) cannot tell (it is flat, but not every run at 100M "
            "meets the levelling criterion: a larger size stopped mid-climb can hide a rise); SHARSA (predicted to "
            "improve) agrees (it rises) (1 agree, 0 contradict, 1 cannot tell, of 2 methods).") in text
    # at a smaller size it can make a rise; at the smallest it cannot hide one
    text = data_scaling.reading(DataScalingConfig(), pts, levelling=table(("sharsa", 1, 3), ("sharsa", 10, 1),
                                                                          ("sacbc", 1, 0)))
    assert ("SAC+BC (predicted to stop improving) agrees (it is flat); SHARSA (predicted to improve) cannot tell "
            "(it rises, but not every run at 0.1M and 1M meets the levelling criterion: a smaller size stopped "
            "mid-climb can make a rise)") in text
    assert "stopped mid-climb reads below where it levels off" in text  # the rule, in the reading's footer
    assert data_scaling.levelling_caveat("cannot tell", stats.scaling(pts[pts.method == "sharsa"]), [100_100]) == ""


def test_levelling_table_has_one_row_per_run_and_the_reading_counts_it():
    # two runs of 5 goals at 15 episodes each (75 episodes an evaluation), evaluated at 10K, 20K, 30K
    goals = {f"eval/task{i}_success": 0.0 for i in range(1, 6)}
    rows = [{"run": run, "method": m, "variant": "", "task": "puzzle-3x3", "size": 100_100, "seed": 0, "step": st,
             "success": v, **goals}
            for run, m, curve in (("a", "sharsa", (0.027, 0.16, 0.333)),
                                  ("b", "sacbc", (0.1, 0.3, 0.31, 0.3, 0.32, 0.3)),
                                  # SHARSA's 1M calibration run to 240K, at half its steps
                                  ("c", "sharsa", (0.0, 0.17, 0.21, 0.27, 0.55, 0.40, 0.44, 0.73, 0.52,
                                                   0.60, 0.48, 0.47)))
            for st, v in zip(range(10_000, 130_000, 10_000), curve)]
    table = data_scaling.levelling_table(pd.DataFrame(rows), eval_episodes=15)
    assert list(table.run) == ["a", "b", "c"] and "variant" not in table.columns
    assert (table.episodes == 75).all()
    assert list(table.verdict) == ["still climbing", "levelled since the middle third", stats.PAST_RISE]
    assert list(table.levelled) == [False, True, True]
    assert table.loc[0, "last_third_steps"] == "20000 30000" and table.loc[0, "last_third_success"] == "0.1600 0.3330"
    summary = data_scaling.levelling_summary(table)
    assert summary.startswith("- **levelling** (hr.stats.levelling, table `levelling`): 2 of 3 runs meet the "
                              "criterion (1 levelled since the middle third, 1 past its rise (varies beyond "
                              "binomial error)); the others: 1 still climbing.")
    assert "puzzle-3x3 SHARSA 1/2; puzzle-3x3 SAC+BC 1/1" in summary
    md = data_scaling.levelling_markdown(table)
    assert "2 of 3 runs meet the criterion" in md and "| 20,000: 16.0, 30,000: 33.3 | still climbing |" in md
    assert md.count("\n| puzzle-3x3 |") == 3
    assert md.splitlines()[-3].endswith("| -22.4 |")  # run c's last-third trend: down
    text = data_scaling.reading(DataScalingConfig(), _points({("sharsa", 1): [0.3]}), levelling=table)
    assert "2 of 3 runs meet the criterion" in text
    # a variant, when a run has one, is a column of its own
    named = data_scaling.levelling_table(pd.DataFrame(rows).assign(variant="[256]x2"), eval_episodes=15)
    assert list(named.columns[:3]) == ["task", "method", "variant"] and set(named.variant) == {"[256]x2"}
    assert "| puzzle-3x3 | SHARSA | [256]x2 | 0.1M | 0 | 75 |" in data_scaling.levelling_markdown(named)


def test_a_run_trained_on_past_its_budget_is_judged_by_its_extension_check():
    # run a (seed 0): spread beyond binomial error by its curve at 60K; its twin a120 (trained on to
    # 120K) reads the same mean of the last three after it: no change, which alone does not show
    # that it levelled off. Run b (seed 1) levelled by its curve but its twin rose by 40 points: it
    # does not meet the criterion. Run c (seed 2) has no twin: its curve decides.
    goals = {f"eval/task{i}_success": 0.0 for i in range(1, 6)}

    def rows(run, curve, seed, every=10_000, **extra):
        return [{"run": run, "method": "sacbc", "variant": "", "task": "puzzle-3x3", "size": 300_300, "seed": seed,
                 "step": every * (i + 1), "success": v, **goals, **extra} for i, v in enumerate(curve)]

    a, b = (0.05, 0.1, 0.1, 0.2, 0.1, 0.25), (0.1, 0.3, 0.31, 0.3, 0.32, 0.3)
    evals = pd.DataFrame(rows("a", a, 0) + rows("b", b, 1) + rows("c", b, 2))
    ext = pd.DataFrame(rows("a120", a + (0.3, 0.15, 0.2, 0.2, 0.2, 0.15), 0, extends="a")
                       + rows("b120", b + (0.7,) * 6, 1, extends="b"))
    table = data_scaling.levelling_table(evals, eval_episodes=15, extensions=ext, last_k=3)
    assert list(table.verdict) == ["spread beyond binomial error", "levelled since the middle third",
                                   "levelled since the middle third"]
    assert list(table.extension_check) == ["no change beyond evaluation error", "rose", ""]
    assert list(table.levelled) == [False, False, True]
    assert list(table.extension_run) == ["a120", "b120", ""]
    # by hand, run a: 0.2, 0.1, 0.25 at 40K-60K (mean 0.1833) against 0.2, 0.2, 0.15 at 100K-120K
    # (0.1833): no change, within 1.96 sqrt(2 * 0.1833 * 0.8167 / 225) = 0.07150
    assert table.loc[0, "extension_gain"] == pytest.approx(0.0, abs=1e-12)
    assert table.loc[0, "extension_allowed"] == pytest.approx(0.07150, abs=1e-5)
    md = data_scaling.levelling_markdown(table)
    assert "| no change beyond evaluation error: 18.3 -> 18.3 (binomial error ±7.2, Welch p 1.000) | no |" in md
    assert "| rose: 30.7 -> 70.0 (binomial error ±" in md and stats.EXTENSION in md
    # run b's Welch p: 0.30, 0.32, 0.30 against 0.70 thrice
    assert table.loc[1, "extension_welch_p"] < 0.05
    summary = data_scaling.levelling_summary(table)
    assert ("1 of 3 runs meet the criterion (by their curves' verdicts: 2 levelled since the middle third, "
            "1 spread beyond binomial error); 2 runs trained on") in summary
    assert ("2 runs trained on past the budget to test it directly (hr.stats.extension_check): "
            "1 no change beyond evaluation error, 1 rose; with their cells' checks 0 whose curve's verdict did "
            "not meet the criterion meet it and 1 whose verdict did do not") in summary
    assert "per cell, the mean gain from training on (paired over seeds, 95% interval): puzzle-3x3 SAC+BC 0.3M " \
        "+19.7 points [-100.0, +100.0] over 2 seeds: cannot tell" in summary
    # without extensions the table has none of their columns
    assert "extension_check" not in data_scaling.levelling_table(evals, eval_episodes=15).columns


def test_a_cell_whose_seeds_show_no_gain_from_training_on_meets_the_criterion():
    # four seeds 'still climbing' by their curves (0.1, 0.3, 0.35 in the last third), each gaining
    # 0 to 1.3 points from training on: the cell's interval lies within ±5 points
    goals = {f"eval/task{i}_success": 0.0 for i in range(1, 6)}
    base = (0.05, 0.1, 0.1, 0.1, 0.3, 0.35)  # the last three's mean: 0.25
    rows, ext = [], []
    for seed, after in enumerate(((0.25, 0.26, 0.24), (0.26, 0.27, 0.25), (0.25, 0.25, 0.27), (0.27, 0.26, 0.26))):
        common = {"method": "sacbc", "variant": "", "task": "puzzle-3x3", "size": 300_300, "seed": seed, **goals}
        rows += [{"run": f"r{seed}", "step": 10_000 * (i + 1), "success": v, **common} for i, v in enumerate(base)]
        ext += [{"run": f"t{seed}", "extends": f"r{seed}", "step": 10_000 * (i + 1), "success": v, **common}
                for i, v in enumerate(base + (0.3, 0.3, 0.3) + after)]
    table = data_scaling.levelling_table(pd.DataFrame(rows), eval_episodes=15, extensions=pd.DataFrame(ext))
    assert set(table.verdict) == {"still climbing"}
    cells = data_scaling.extension_cells(table)
    assert list(cells.shows) == ["within ±5 points"] and cells.high[0] <= 0.05
    assert table.levelled.all()
    with pytest.raises(ValueError, match="two extended runs of one seed"):
        data_scaling.extension_cells(pd.concat([table, table]))


def test_extension_twins_are_the_same_runs_trained_longer():
    cfg = DataScalingConfig(steps=30_000, extension_steps=40_000, methods=("sacbc",), sizes=(1,), seeds=2)
    runs = data_scaling.study_runs(cfg)
    twins = data_scaling.extension_twins(cfg, runs)
    assert set(twins) == {r.id for r in runs}
    for r in runs:
        t = twins[r.id]
        assert t.id != r.id and t.train["steps"] == 40_000 and (t.task, t.agent, t.seed) == (r.task, r.agent, r.seed)
        assert {k: v for k, v in t.train.items() if k != "steps"} == {k: v for k, v in r.train.items() if k != "steps"}
    assert data_scaling.extension_twins(DataScalingConfig(), runs) == {}
    with pytest.raises(ConfigError, match="extension_steps"):
        build(DataScalingConfig, {"steps": 30_000, "extension_steps": 30_000})


def test_a_cell_rose_with_training_on_only_when_its_seeds_interval_excludes_0():
    def table(gains):
        return pd.DataFrame({"task": "puzzle-3x3", "method": "sacbc", "size": 300_300, "seed": range(len(gains)),
                             "extension_gain": gains})
    # gains 0.058, 0.058, 0.062, 0.05: mean 0.057, sd 0.005033, t(3) 3.182: [0.049, 0.065]
    cells = data_scaling.extension_cells(table([0.058, 0.058, 0.062, 0.05]))
    assert list(cells.shows) == ["rose"] and int(cells.seeds[0]) == 4
    assert (cells.low[0], cells.high[0]) == pytest.approx((0.049, 0.065), abs=5e-4)
    assert list(data_scaling.extension_cells(table([0.058, 0.058, 0.062])).shows) == ["cannot tell"]  # 3 seeds
    assert list(data_scaling.extension_cells(table([0.01, -0.01, 0.0, 0.005])).shows) == ["within ±5 points"]
    assert list(data_scaling.extension_cells(table([0.2, -0.2, 0.1, -0.05])).shows) == ["cannot tell"]
    assert list(data_scaling.extension_cells(table([-0.06, -0.05, -0.07, -0.06])).shows) == ["fell"]
    assert data_scaling.extension_cells(table([0.1]).drop(columns="extension_gain")).empty
