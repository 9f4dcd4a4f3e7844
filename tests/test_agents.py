"""The ten agents: interface, equations on hand-computed values, learning, save / restore."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr import losses
from hr.checkpoints import restore_agent, same_state, save_agent
from hr.data import from_episodes
from hr.methods import AGENTS, OFFLINE_AGENTS, agent_config
from hr.train import make_chunk, make_sampler

TINY = dict(actor_hidden=(32, 32), value_hidden=(32, 32))
EXTRA = {"crl": dict(latent_dim=16), "hiql": dict(rep_dim=8), "sharsa": dict(num_samples=4),
         "dsharsa": dict(num_samples=4)}


def tiny_config(name, **kw):
    return agent_config(name, "puzzle-3x3", **TINY, **EXTRA.get(name, {}),
                        **({"subgoal_steps": 5} if "subgoal_steps" in _fields(name) else {}), **kw)


def _fields(name):
    return {f.name for f in dataclasses.fields(AGENTS[name].Config)}


@pytest.fixture(scope="module")
def dataset():
    """A tiny generated dataset: 6 random-walk episodes of 40 rows, 6-dim observations whose
    first 3 dims are the goal representation, actions in [-1, 1] pointing along the walk."""
    rng = np.random.default_rng(0)
    episodes, length = 6, 40
    steps = rng.normal(scale=0.1, size=(episodes, length, 6))
    obs = np.cumsum(steps, axis=1).reshape(-1, 6)
    actions = np.clip(np.roll(steps, -1, axis=1)[..., :2] * 5, -1, 1).reshape(-1, 2)
    terminals = np.zeros(episodes * length)
    terminals[length - 1::length] = 1
    return from_episodes(obs, terminals, actions, goal_reps=obs[:, :3])


def make_agent(name, dataset, seed=0, batch_size=16, **kw):
    cls = AGENTS[name]
    cfg = tiny_config(name, **kw)
    sample = make_sampler(cls, cfg, batch_size)
    batch = sample(jax.random.PRNGKey(seed), dataset)
    return cls.create(jax.random.PRNGKey(seed), batch, cfg), sample, batch


def goals_of(agent, batch):
    return batch["high_actor_goals" if agent.HIERARCHICAL else "actor_goals"]


@jax.jit
def act(agent, obs, goals, key, temperature):
    return agent.sample_actions(obs, goals, key, temperature=temperature)


def weak_leaves(agent):
    """Paths of the weakly typed leaves of an agent's state (a weak leaf becomes strong in the
    first update, and the jitted chunk then compiles again for the new input type)."""
    return [jax.tree_util.keystr(path) for path, x in jax.tree_util.tree_leaves_with_path(agent.state())
            if getattr(x, "weak_type", False)]


def test_sacbc_chunk_compiles_once(dataset):
    """SAC+BC's entropy coefficient once started weakly typed: its chunk compiled three times."""
    agent, sample, _ = make_agent("sacbc", dataset)
    chunk = make_chunk(sample)
    for start in (0, 2, 4):
        agent, _, _, _ = chunk(agent, dataset, jax.random.PRNGKey(1), jnp.int32(start), jnp.int32(2))
    assert chunk._cache_size() == 1


@pytest.mark.parametrize("name", OFFLINE_AGENTS)
def test_agent_trains_acts_and_restores(name, dataset, tmp_path):
    agent, sample, batch = make_agent(name, dataset)
    assert not weak_leaves(agent), weak_leaves(agent)
    chunk = make_chunk(sample)
    agent, info, bad_step, _ = chunk(agent, dataset, jax.random.PRNGKey(1), jnp.int32(0),
                                     jnp.int32(20))
    assert int(agent.step) == 20
    assert int(bad_step) == -1
    assert info and all(np.isfinite(np.asarray(v)).all() for v in info.values()), info
    assert any("loss" in k for k in info)

    obs, goals = batch["observations"], goals_of(agent, batch)
    key = jax.random.PRNGKey(7)
    actions = np.asarray(act(agent, obs, goals, key, 0.0))
    assert actions.shape == batch["actions"].shape
    assert np.all(actions >= -1) and np.all(actions <= 1)
    noisy = np.asarray(act(agent, obs, goals, key, 1.0))
    assert noisy.shape == actions.shape and np.all(np.abs(noisy) <= 1)

    save_agent(tmp_path / "ckpt", agent)
    blank = agent.with_state(jax.tree_util.tree_map(jnp.zeros_like, agent.state()))
    assert not same_state(blank, agent)
    restored = restore_agent(tmp_path / "ckpt", blank)
    assert same_state(restored, agent)
    np.testing.assert_array_equal(np.asarray(act(restored, obs, goals, key, 0.0)), actions)
    # the restored agent keeps training (same tree structure, optimizer state included)
    again, _, _, _ = chunk(restored, dataset, jax.random.PRNGKey(1), jnp.int32(20), jnp.int32(1))
    assert int(again.step) == 21


def test_registry_and_paper_configs():
    assert set(OFFLINE_AGENTS) <= set(AGENTS)
    c = agent_config("sharsa", "puzzle-4x5")
    assert (c.subgoal_steps, c.num_samples, c.discount, c.q_agg) == (25, 32, 0.999, "min")
    assert c.actor_goals == (0.0, 0.5, 0.0, 0.5) and c.value_goals == (0.2, 0.0, 0.5, 0.3)
    assert c.actor_hidden == (1024,) * 4 and c.lr == 3e-4 and c.tau == 0.005
    h = agent_config("sacbc", "humanoidmaze-giant")
    assert (h.alpha, h.q_agg, h.actor_goals) == (0.1, "mean", (0.0, 0.0, 1.0, 0.0))
    assert agent_config("hiql", "cube-octuple").expectile == 0.5
    assert agent_config("hiql", "puzzle-4x6").expectile == 0.7
    assert agent_config("iql", "cube-double").discount == 0.99
    assert agent_config("crl", "cube-double").alpha == 10
    assert agent_config("crl").value_goals == (0.0, 1.0, 0.0, 0.0)
    assert agent_config("fbc", "puzzle-4x5").actor_goals == (0.0, 1.0, 0.0, 0.0)
    assert agent_config("nsacbc", "cube-octuple").subgoal_steps == 50
    assert agent_config("dsharsa", "humanoidmaze-giant").num_samples == 32


def test_bad_configs_name_the_key():
    from hr.config import ConfigError

    with pytest.raises(ConfigError, match="'alpah'"):
        agent_config("sacbc", alpah=1.0)
    with pytest.raises(ConfigError, match="'num_samples'"):
        agent_config("sharsa", num_samples="many")
    with pytest.raises(ConfigError, match="unknown agent 'sarsa'"):
        agent_config("sarsa")
    with pytest.raises(ConfigError, match="'value_goals'"):
        agent_config("iql", value_goals=(0.5, 0.5, 0.5, 0.0))


def _perturbed_targets(agent):
    """Target networks made clearly different from the online ones."""
    bumped = jax.tree_util.tree_map(lambda p: p + 0.3, agent.target_params)
    return agent.replace(target_params=bumped)


def _norm(tree):
    return sum(jnp.abs(x).sum() for x in jax.tree_util.tree_leaves(tree))


def test_sharsa_value_target_is_target_critic_and_critic_target_is_online_value(dataset):
    agent, _, batch = make_agent("sharsa", dataset, batch_size=32)
    agent = _perturbed_targets(agent)

    @jax.jit  # one compiled program: eager flax calls compile op by op
    def check(agent, batch):
        p, c = agent.params, agent.config
        s, g, w = batch["observations"], batch["high_value_goals"], batch["high_value_subgoals"]

        def apply(name, params, *a):
            return agent.nets[name].apply({"params": params}, *a)

        # V^h towards min_i sigmoid(Q_bar_i(s, w, g)), the *target* critic
        q_target = jax.nn.sigmoid(apply("high_critic", agent.target_params["high_critic"],
                                        s, g, w))
        v_logit = apply("high_value", p["high_value"], s, g)
        v_expected = jnp.mean(losses.bce_with_logits(v_logit, q_target.min(0)))
        q_online = jax.nn.sigmoid(apply("high_critic", p["high_critic"], s, g, w))
        v_wrong = jnp.mean(losses.bce_with_logits(v_logit, q_online.min(0)))

        # Q^h towards R + gamma^steps * mask * sigmoid(V^h(s_{h+n}, g)), the *online* value
        v_next = jax.nn.sigmoid(apply("high_value", p["high_value"],
                                      batch["high_value_next_observations"], g))
        y = batch["high_value_rewards"] + c.discount ** batch["high_value_steps"] * \
            batch["high_value_masks"] * v_next
        q_logits = apply("high_critic", p["high_critic"], s, g, w)
        q_expected = sum(jnp.mean(losses.bce_with_logits(q_logits[e], y)) for e in range(2))

        g_crit = jax.grad(lambda q: agent.high_critic_loss(q, batch)[0])(p)
        g_val = jax.grad(lambda q: agent.high_value_loss(q, batch)[0])(p)
        return dict(v=agent.high_value_loss(p, batch)[0], v_expected=v_expected,
                    v_wrong=v_wrong, q=agent.high_critic_loss(p, batch)[0],
                    q_expected=q_expected,
                    crit_into_value=_norm(g_crit["high_value"]),
                    crit_into_critic=_norm(g_crit["high_critic"]),
                    value_into_critic=_norm(g_val["high_critic"]),
                    value_into_value=_norm(g_val["high_value"]))

    r = {k: float(v) for k, v in check(agent, batch).items()}
    assert r["v"] == pytest.approx(r["v_expected"], rel=1e-5)
    assert abs(r["v_wrong"] - r["v_expected"]) > 1e-3  # the two choices are distinguishable
    assert r["q"] == pytest.approx(r["q_expected"], rel=1e-5)
    # no gradient from the critic's target into V^h, nor from V^h's target into Q^h
    assert r["crit_into_value"] == 0 and r["crit_into_critic"] > 0
    assert r["value_into_critic"] == 0 and r["value_into_value"] > 0


def test_sharsa_rejection_sampling_picks_the_best_subgoal(dataset):
    agent, _, batch = make_agent("sharsa", dataset, batch_size=8)
    s, g = batch["observations"], batch["high_actor_goals"]
    key = jax.random.PRNGKey(3)

    @jax.jit
    def check(agent, s, g):
        cands = agent.sample_subgoals(s, g, key, agent.config.num_samples)  # [N, B, goal]
        n = cands.shape[0]
        scores = jax.nn.sigmoid(agent.nets["high_critic"].apply(
            {"params": agent.params["high_critic"]}, jnp.broadcast_to(s, (n, *s.shape)),
            jnp.broadcast_to(g, (n, *g.shape)), cands)).min(0)  # [N, B]
        return cands, scores, agent.best_subgoal(s, g, key)

    cands, scores, chosen = (np.asarray(x) for x in check(agent, s, g))
    best = scores.argmax(0)
    np.testing.assert_allclose(chosen, cands[best, np.arange(s.shape[0])], rtol=1e-6)
    assert len(set(best.tolist())) > 1  # not trivially the first candidate


def test_dsharsa_low_level_discount_is_one_minus_one_over_n(dataset):
    agent, _, batch = make_agent("dsharsa", dataset, batch_size=32)
    assert agent.config.subgoal_steps == 5
    assert agent.config.low_discount == pytest.approx(1 - 1 / 5)
    assert agent_config("dsharsa", "puzzle-4x5").low_discount == pytest.approx(0.96)

    @jax.jit
    def check(agent, batch):
        p = agent.params
        w, s, a = batch["low_value_goals"], batch["observations"], batch["actions"]

        def apply(name, *x):
            return agent.nets[name].apply({"params": p[name]}, *x)

        v_next = jax.nn.sigmoid(apply("low_value", batch["next_observations"], w))
        q = apply("low_critic", s, w, a)

        def expected(gamma):
            y = batch["low_value_rewards"] + gamma * batch["low_value_masks"] * v_next
            return sum(jnp.mean(losses.bce_with_logits(q[e], y)) for e in range(2))

        return agent.low_critic_loss(p, batch)[0], expected(0.8), expected(agent.config.discount)

    loss, right, wrong = (float(x) for x in check(agent, batch))
    assert loss == pytest.approx(right, rel=1e-5)
    assert abs(right - wrong) > 1e-4


def test_iql_value_is_expectile_of_target_critic(dataset):
    agent, _, batch = make_agent("iql", dataset, batch_size=32)
    agent = _perturbed_targets(agent)

    @jax.jit
    def check(agent, batch):
        s, g, a = batch["observations"], batch["value_goals"], batch["actions"]
        q = agent.nets["critic"].apply({"params": agent.target_params["critic"]}, s, g, a).min(0)
        v = agent.nets["value"].apply({"params": agent.params["value"]}, s, g)
        return agent.value_loss(agent.params, batch)[0], q - v

    loss, u = check(agent, batch)
    u = np.asarray(u)
    expected = np.mean(np.where(u >= 0, 0.9, 0.1) * u**2)
    np.testing.assert_allclose(loss, expected, rtol=1e-5)


def test_flow_bc_fits_a_deterministic_dataset():
    """a = tanh(W s + U g): flow BC's Euler samples land on it from any noise."""
    rng = np.random.default_rng(0)
    w, u = rng.normal(size=(4, 2)), rng.normal(size=(3, 2))
    cfg = agent_config("fbc", actor_hidden=(128, 128), lr=1e-3)

    def batch_of(key, b=256):
        ks, kg = jax.random.split(key)
        s = jax.random.normal(ks, (b, 4))
        g = jax.random.normal(kg, (b, 3))
        return {"observations": s, "actor_goals": g, "actions": jnp.tanh(s @ w + g @ u)}

    agent = AGENTS["fbc"].create(jax.random.PRNGKey(0), batch_of(jax.random.PRNGKey(0)), cfg)

    @jax.jit
    def fit(agent):
        def body(i, a):
            return a.update(batch_of(jax.random.fold_in(jax.random.PRNGKey(1), i)))[0]
        return jax.lax.fori_loop(0, 2000, body, agent)

    agent = fit(agent)
    test = batch_of(jax.random.PRNGKey(99), 512)
    pred = agent.sample_actions(test["observations"], test["actor_goals"], jax.random.PRNGKey(5))
    err = float(jnp.mean(jnp.abs(pred - test["actions"])))
    assert err < 0.06, err
