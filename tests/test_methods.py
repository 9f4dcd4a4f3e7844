"""The method table (hr.methods): the paper's facts per method, and a new method added through
it (docs/extending.md) reaching configs, tables, figures and training."""

import dataclasses

import matplotlib
import pandas as pd
import pytest

from hr import methods, plotting, tables
from hr.agents.fbc import FBC, FBCConfig
from hr.config import ConfigError
from hr.methods import AGENTS, Method, agent_config, alpha, register, unregister

matplotlib.use("Agg")


def test_alphas_are_the_papers_and_untuned_tasks_take_their_domains():
    # table policy_hyp, read by hand
    assert alpha("sacbc", "cube-octuple") == 10 and alpha("sacbc", "humanoidmaze-giant") == 0.1
    assert alpha("nsacbc", "humanoidmaze-giant") == 0.03 and alpha("hiql", "puzzle-4x6") == 3
    # puzzle-3x3: the domain's easier tuned task (puzzle-4x4) where the method was tuned there,
    # else the main task (puzzle-4x5)
    assert alpha("sacbc", "puzzle-3x3") == 0.3 and alpha("crl", "puzzle-3x3") == 3
    assert alpha("fql", "puzzle-3x3") == 3 and alpha("nsacbc", "puzzle-3x3") == 0.1
    assert alpha("iql", "cube-single") == 3  # cube-double's
    with pytest.raises(ConfigError, match="no alpha for 'sharsa'"):
        alpha("sharsa", "puzzle-4x5")
    hiql = agent_config("hiql", "puzzle-4x5")
    assert hiql.low_alpha == hiql.high_alpha == 3 and hiql.expectile == 0.7
    assert agent_config("fbc", "puzzle-4x5").actor_goals == (0.0, 1.0, 0.0, 0.0)  # BC keeps its own
    assert agent_config("sacbc", "puzzle-4x5").actor_goals == (0.0, 0.5, 0.0, 0.5)


def test_families_and_horizons():
    assert methods.FLAT == ("fbc", "iql", "crl", "sacbc", "fql")
    assert methods.HORIZON_REDUCTION == ("nsacbc", "hfbc", "hiql", "sharsa", "dsharsa")
    assert [methods.reduces(m) for m in ("sacbc", "nsacbc", "hiql", "sharsa")] == [
        "-", "value", "policy", "value & policy"]
    assert tables.horizon_reduction_type(["sharsa", "dsharsa"]) == "value & policy"
    assert methods.label("nsacbc") == "n-SAC+BC" and methods.label("other") == "other"


def test_every_agent_states_its_config_in_its_own_class():
    for name, cls in AGENTS.items():
        assert "Config" in vars(cls), name
        assert isinstance(agent_config(name), cls.Config)


def test_a_row_must_be_consistent_and_new():
    with pytest.raises(ValueError, match="flat method reduces '-'"):
        Method("x", "X", FBC, methods.STANDARD, "value", "#000001", "o")
    sharsa = methods.METHODS["sharsa"]
    with pytest.raises(ConfigError, match="label is sharsa's"):
        register(dataclasses.replace(sharsa, name="sharsa2", colour="#000002"))
    with pytest.raises(ConfigError, match="one of the workbook's own"):
        unregister("sharsa")


@dataclasses.dataclass(frozen=True)
class _ScaledBCConfig(FBCConfig):
    noise_scale: float = 0.5


class _ScaledBC(FBC):
    """A flow BC of its own: the recipe's new agent file."""

    Config = _ScaledBCConfig


@pytest.fixture
def new_method():
    row = Method("scaledbc", "scaled BC", _ScaledBC, methods.REDUCED, "policy", "#123456", "*",
                 alphas={}, task_actor_goals=True)
    register(row)
    yield row
    unregister(row.name)


def test_a_new_method_reaches_configs_tables_and_figures(new_method):
    cfg = agent_config("scaledbc", "puzzle-3x3", noise_scale=0.25)
    assert isinstance(cfg, _ScaledBCConfig) and cfg.noise_scale == 0.25
    assert cfg.discount == 0.99 and cfg.actor_goals == (0.0, 0.5, 0.0, 0.5)
    assert tables.horizon_reduction_type(["scaledbc"]) == "policy"
    style = plotting.method_style("scaled BC")
    assert style.colour == "#123456" and style.linestyle == "-"
    df = pd.DataFrame({"method": ["scaledbc", "sacbc"], "success": [0.1, 0.2]})
    _, order, styles = plotting.labelled_methods(df)
    assert order == ["SAC+BC", "scaled BC"] and styles["scaled BC"] == style


def test_a_new_method_trains_from_the_command_line_config(new_method, tmp_path):
    from hr.envs.generate import generate
    from hr.train import TrainConfig, train

    data = tmp_path / "data"
    generate("pointmaze-medium", data, num_shards=1, episodes_per_shard=4, episode_length=51,
             seed=0, progress=False)
    cfg = TrainConfig(env="pointmaze-medium-navigate-oraclerep-v0", data=str(data),
                      agent="scaledbc", out=str(tmp_path / "run"), steps=4, batch_size=8,
                      log_interval=2, save_interval=4, eval_interval=0, progress=False)
    result = train(cfg, dict(actor_hidden=[8], noise_scale=0.1))
    assert [int(r["step"]) for r in result.train_rows] == [2, 4]
