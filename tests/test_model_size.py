"""The model-size ladder: parameter counts read from the models match their definitions."""

import jax
import pytest

from hr.methods import AGENTS, agent_config
from hr.networks import param_count
from hr.studies import model_size as ms

PUZZLE_4X6 = (115, 5, 24)  # observation, action, goal dims of puzzle-4x6-play-oraclerep-v0
PUZZLE_3X3 = (55, 5, 9)


def dense(n_in, n_out):
    return n_in * n_out + n_out


def layer_norm(n):
    return 2 * n


def mlp(n_in, hidden, out=None):
    """MLP: [Dense -> GELU -> LayerNorm] per hidden layer, then Dense(out)."""
    total, prev = 0, n_in
    for w in hidden:
        total += dense(prev, w) + layer_norm(w)
        prev = w
    return total + (dense(prev, out) if out else 0)


def resmlp(n_in, hidden, out=None):
    """ResMLP: Dense -> LN -> GELU, len(hidden) blocks of two Dense + LN, final LN, Dense(out)."""
    w = hidden[0]
    total = dense(n_in, w) + layer_norm(w)
    total += len(hidden) * 2 * (dense(w, w) + layer_norm(w))
    total += layer_norm(w)
    return total + (dense(w, out) if out else 0)


def transformer(n_in, dims, out=None):
    """Dense to T_r, T_n blocks of [LN, 4-head attention (q, k, v, out: T_k x T_k each), LN,
    MLP T_k -> T_m -> T_k] on T_l tokens of T_k, final LN, Dense(out) on the concatenation."""
    t_r, t_l, t_k, t_n, t_m = dims
    block = layer_norm(t_k) + 4 * dense(t_k, t_k) + layer_norm(t_k) + dense(t_k, t_m) + dense(t_m, t_k)
    total = dense(n_in, t_r) + t_n * block + layer_norm(t_k)
    return total + (dense(t_r, out) if out else 0)


def sacbc_by_hand(dims, network, hidden=None, tdims=None, num_qs=2):
    """SAC+BC: num_qs critics Q(s, g, a) and their targets, a Gaussian actor with mean and
    log-std heads, and the entropy coefficient."""
    obs, act, goal = dims
    trunk = {"mlp": mlp, "resmlp": resmlp, "transformer": transformer}[network]
    arg = tdims if network == "transformer" else hidden
    width = tdims[0] if network == "transformer" else hidden[-1]
    critic = num_qs * trunk(obs + goal + act, arg, 1)
    actor = trunk(obs + goal, arg) + 2 * dense(width, act)
    trainable = critic + actor + 1
    return {"critic": critic, "actor": actor, "lam": 1, "target/critic": critic,
            "trainable": trainable, "total": trainable + critic}


def by_hand(overrides, dims):
    network = overrides.get("network", "mlp")
    return sacbc_by_hand(dims, network, overrides.get("value_hidden"), overrides.get("transformer_dims"))


@pytest.mark.parametrize("name", list(ms.paper_ladder()))
def test_paper_ladder_counts_match_their_definitions(name):
    over = ms.paper_ladder()[name]
    assert ms.param_counts("sacbc", "puzzle-4x6", over, dims=PUZZLE_4X6) == by_hand(over, PUZZLE_4X6)


def test_the_largest_mlp_is_the_papers_591m_and_35x_the_default():
    ladder = ms.paper_ladder()
    big = ms.param_counts("sacbc", "puzzle-4x6", ladder["MLP [4096]x8"], dims=PUZZLE_4X6)["total"]
    default = ms.param_counts("sacbc", "puzzle-4x6", ladder["MLP [1024]x4"], dims=PUZZLE_4X6)["total"]
    assert round(big / 1e6) == 591
    assert 34 < big / default < 37  # "35x larger"
    assert ladder["MLP [4096]x8"]["lr"] == 1e-4 and "lr" not in ladder["MLP [1024]x4"]
    assert ladder["MLP [1024]x4"]["value_hidden"] == [1024] * 4
    assert all(ms.param_counts("sacbc", "puzzle-4x6", over, dims=PUZZLE_4X6)["total"] <= big
               for over in ladder.values())  # "up to 591M-sized models", ResMLPs included


@pytest.mark.parametrize("dims", [PUZZLE_4X6, (91, 5, 24)])  # puzzle-4x6, cube-octuple
def test_the_two_transformers_are_about_3m_and_41m(dims):
    small = ms.param_counts("sacbc", "puzzle-4x6", ms.paper_ladder()["Transformer 3M"], dims=dims)
    large = ms.param_counts("sacbc", "puzzle-4x6", ms.paper_ladder()["Transformer 41M"], dims=dims)
    assert 2.8e6 < small["total"] < 3.6e6
    assert 40e6 < large["total"] < 42e6
    assert small == by_hand({"network": "transformer", "transformer_dims": (2048, 16, 128, 4, 128)}, dims)
    assert large == by_hand({"network": "transformer", "transformer_dims": (2048, 8, 256, 10, 1024)}, dims)


def test_the_abstract_count_is_the_created_models_count():
    over = {"network": "resmlp", "actor_hidden": [32, 32], "value_hidden": [32, 32], "num_qs": 3}
    abstract = ms.param_counts("sacbc", "puzzle-3x3", over, dims=PUZZLE_3X3)
    concrete = ms.param_counts("sacbc", "puzzle-3x3", over, dims=PUZZLE_3X3, concrete=True)
    assert abstract == concrete
    assert abstract == sacbc_by_hand(PUZZLE_3X3, "resmlp", [32, 32], num_qs=3)
    cfg = agent_config("sacbc", "puzzle-3x3", **over)
    agent = AGENTS["sacbc"].create(jax.random.PRNGKey(1), ms.example_batch("sacbc", cfg, PUZZLE_3X3), cfg)
    assert param_count(agent.params) + param_count(agent.target_params) == abstract["total"]


def test_hierarchical_agents_are_counted_too():
    counts = ms.param_counts("sharsa", "puzzle-3x3", {"actor_hidden": [16], "value_hidden": [16]},
                             dims=PUZZLE_3X3)
    assert {"high_actor", "low_actor", "high_critic", "target/high_critic"} <= set(counts)
    assert counts["total"] == counts["trainable"] + counts["target/high_critic"]


def test_task_dims_come_from_the_environment():
    assert ms.task_dims("puzzle-3x3") == PUZZLE_3X3
    assert ms.task_dims("puzzle-3x3-play-oraclerep-v0") == PUZZLE_3X3


def test_ladder_variants_and_labels():
    rungs = ms.ladder(mlp=[(64, 2)], resmlp=[(64, 2)], transformers={"T": (64, 4, 16, 1, 32)},
                      low_lr=["MLP [64]x2"])
    assert rungs["MLP [64]x2"] == {"network": "mlp", "actor_hidden": [64, 64], "value_hidden": [64, 64],
                                   "lr": 1e-4}
    assert rungs["T"] == {"network": "transformer", "transformer_dims": [64, 4, 16, 1, 32]}
    v = ms.ladder_variants(rungs, train={"T": {"batch_size": 16}})
    assert v["T"] == {"methods": ["sacbc"], "agent": rungs["T"], "train": {"batch_size": 16}}
    assert "train" not in v["ResMLP [64]x2"]
    with pytest.raises(KeyError, match="nope"):
        ms.ladder(mlp=[(8, 1)], low_lr=["nope"])
    assert [ms.count_label(n) for n in (590_680_079, 3_493_000, 41_000, 12)] == ["591M", "3.5M", "41K", "12"]
