"""SHARSA's ablation options (figure sharsa_abl): IQL value learning, DDPG+BC / FQL high-level
extraction, regression value loss; each trains, and each changed loss matches its equation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_agents import _norm, _perturbed_targets, act, dataset, goals_of, make_agent  # noqa: F401

from hr import losses, sweep
from hr.checkpoints import restore_agent, same_state, save_agent
from hr.config import ConfigError
from hr.methods import agent_config
from hr.train import make_chunk

OPTIONS = [
    ("sharsa", dict(value_learning="iql", value_expectile=0.9)),
    ("sharsa", dict(high_extraction="ddpgbc", high_alpha=2.0)),
    ("sharsa", dict(high_extraction="fql", high_alpha=3.0)),
    ("sharsa", dict(value_loss="squared")),
    ("sharsa", dict(value_learning="iql", value_loss="squared", high_extraction="fql")),
    ("dsharsa", dict(value_learning="iql", high_extraction="ddpgbc")),
    ("dsharsa", dict(high_extraction="fql")),
]


def _apply(agent, name, *args, target=False):
    params = (agent.target_params if target else agent.params)[name]
    return agent.nets[name].apply({"params": params}, *args)


@pytest.mark.slow  # minutes on 2 cores: in the slow test command
@pytest.mark.parametrize("name,options", OPTIONS, ids=[f"{n}-{'-'.join(map(str, o.values()))}" for n, o in OPTIONS])
def test_option_trains_acts_and_restores(name, options, dataset, tmp_path):  # noqa: F811
    agent, sample, batch = make_agent(name, dataset, **options)
    extraction = options.get("high_extraction", "rejection")
    extra = {"ddpgbc": {"high_gaussian"}, "fql": {"high_onestep"}}.get(extraction, set())
    assert extra <= set(agent.params)
    agent, info, bad_step, _ = make_chunk(sample)(agent, dataset, jax.random.PRNGKey(1), jnp.int32(0),
                                                  jnp.int32(20))
    assert int(agent.step) == 20 and int(bad_step) == -1
    assert all(np.isfinite(np.asarray(v)).all() for v in info.values()), info
    if extraction != "rejection":
        assert np.isfinite(float(info[f"high_{extraction}/loss"]))
    obs, goals = batch["observations"], goals_of(agent, batch)
    key = jax.random.PRNGKey(7)
    actions = np.asarray(act(agent, obs, goals, key, 0.0))
    assert actions.shape == batch["actions"].shape and np.all(np.abs(actions) <= 1)
    assert np.all(np.abs(np.asarray(act(agent, obs, goals, key, 1.0))) <= 1)
    save_agent(tmp_path / "ckpt", agent)
    blank = agent.with_state(jax.tree_util.tree_map(jnp.zeros_like, agent.state()))
    restored = restore_agent(tmp_path / "ckpt", blank)
    assert same_state(restored, agent)


def test_defaults_are_the_papers_sharsa_and_keep_run_ids(dataset):  # noqa: F811
    c = agent_config("sharsa", "puzzle-4x5")
    assert (c.value_learning, c.value_expectile, c.high_extraction, c.high_alpha, c.value_loss) == (
        "sarsa", 0.7, "rejection", 1.0, "bce")
    agent, _, _ = make_agent("sharsa", dataset)
    assert set(agent.params) == {"high_actor", "low_actor", "high_value", "high_critic"}
    # Spelling the neutral values out is the same run as leaving them out.
    neutral = {"value_learning": "sarsa", "value_expectile": 0.7, "high_extraction": "rejection",
               "high_alpha": 1.0}
    kw = dict(train={"steps": 10}, data={"episodes_per_shard": 2})
    [plain] = sweep.expand(["sharsa"], ["puzzle-3x3"], [1], [0], **kw)
    [spelled] = sweep.expand(["sharsa"], ["puzzle-3x3"], [1], [0], variants={"x": neutral}, **kw)
    assert plain.id == spelled.id
    [iql] = sweep.expand(["sharsa"], ["puzzle-3x3"], [1], [0], variants={"x": {"value_learning": "iql"}}, **kw)
    assert iql.id != plain.id


@pytest.mark.parametrize("values,key", [
    ({"value_learning": "expectile"}, "value_learning"),
    ({"value_expectile": 1.0}, "value_expectile"),
    ({"high_extraction": "awr"}, "high_extraction"),
    ({"high_alpha": -1.0}, "high_alpha"),
])
def test_bad_options_name_the_key(values, key):
    for name in ("sharsa", "dsharsa"):
        with pytest.raises(ConfigError, match=f"'{key}'"):
            agent_config(name, **values)


# ---- equations on hand-computed values ----------------------------------------------------


def test_expectile_value_loss_by_hand():
    kappa = 0.7
    # regression: u = Q - V = (1, -1): kappa * 1 and (1 - kappa) * 1
    np.testing.assert_allclose(losses.expectile_value_loss(jnp.array([0.0, 1.0]), jnp.array([1.0, 0.0]),
                                                           "squared", kappa), (0.7 + 0.3) / 2, rtol=1e-6)
    # BCE on logits: V = sigma(0) = 1/2 below Q = 0.8 (weight kappa), V = sigma(log 3) = 3/4
    # above Q = 0.25 (weight 1 - kappa)
    x, q = jnp.array([0.0, np.log(3.0)]), jnp.array([0.8, 0.25])
    bce = [np.log(2.0), -(0.25 * np.log(0.75) + 0.75 * np.log(0.25))]
    np.testing.assert_allclose(losses.expectile_value_loss(x, q, "bce", kappa),
                               (0.7 * bce[0] + 0.3 * bce[1]) / 2, rtol=1e-5)
    # the weight is a constant: d/dx = w (sigma(x) - Q) / B
    g = jax.grad(lambda x: losses.expectile_value_loss(x, q, "bce", kappa))(x)
    np.testing.assert_allclose(g, [0.7 * (0.5 - 0.8) / 2, 0.3 * (0.75 - 0.25) / 2], rtol=1e-5)
    # kappa = 1/2 is half of SARSA's D(V, Q); an ensemble axis is summed like value_loss's
    for kind in ("bce", "squared"):
        np.testing.assert_allclose(losses.expectile_value_loss(x, q, kind, 0.5),
                                   0.5 * losses.value_loss(x, q, kind), rtol=1e-6)
    two = jnp.stack([x, x + 1.0])
    np.testing.assert_allclose(losses.expectile_value_loss(two, q, "bce", kappa),
                               losses.expectile_value_loss(x, q, "bce", kappa)
                               + losses.expectile_value_loss(x + 1.0, q, "bce", kappa), rtol=1e-6)
    with pytest.raises(ValueError, match="unknown value loss"):
        losses.expectile_value_loss(x, q, "huber", kappa)


def test_expectile_weighted_bce_fits_the_expectile():
    """Minimised over one logit, the weighted BCE puts sigma(x) at the kappa-expectile of Q."""
    q = jnp.array([0.1, 0.2, 0.9])
    for kappa in (0.5, 0.7, 0.9):
        lo, hi = 0.0, 1.0  # the expectile: E[|kappa - 1[q < v]| (q - v)] = 0, by bisection
        for _ in range(60):
            v = (lo + hi) / 2
            w = np.where(np.asarray(q) >= v, kappa, 1 - kappa)
            lo, hi = (v, hi) if np.sum(w * (np.asarray(q) - v)) > 0 else (lo, v)
        grad = jax.jit(jax.grad(lambda x, k=kappa: losses.expectile_value_loss(jnp.full(3, x), q, "bce", k)))
        x = 0.0
        for _ in range(3000):
            x = x - 5.0 * float(grad(x))
        assert float(jax.nn.sigmoid(x)) == pytest.approx(v, abs=1e-3), kappa
    assert v > float(q.mean())  # kappa = 0.9 sits above the mean (in-sample maximisation)


def test_iql_in_sharsa_value_loss(dataset):  # noqa: F811
    for kind in ("bce", "squared"):
        agent, _, batch = make_agent("sharsa", dataset, batch_size=32, value_learning="iql",
                                     value_expectile=0.9, value_loss=kind)
        agent = _perturbed_targets(agent)

        @jax.jit
        def check(agent, batch):
            s, g, w = batch["observations"], batch["high_value_goals"], batch["high_value_subgoals"]
            q = _apply(agent, "high_critic", s, g, w, target=True)
            v = _apply(agent, "high_value", s, g)
            grads = jax.grad(lambda p: agent.high_value_loss(p, batch)[0])(agent.params)
            return (agent.high_value_loss(agent.params, batch)[0], agent.high_critic_loss(agent.params, batch)[0],
                    q, v, _norm(grads["high_critic"]))

        loss, critic_loss, q, v, into_critic = check(agent, batch)
        q, v = np.asarray(q, np.float64), np.asarray(v, np.float64)
        if kind == "bce":
            sig = lambda x: 1 / (1 + np.exp(-x))  # noqa: E731
            qt, vp = sig(q).min(0), sig(v)
            per = -(qt * np.log(vp) + (1 - qt) * np.log(1 - vp))
        else:
            qt, vp = q.min(0), v
            per = (qt - vp) ** 2
        expected = np.mean(np.where(qt >= vp, 0.9, 0.1) * per)
        np.testing.assert_allclose(float(loss), expected, rtol=1e-4)
        assert float(into_critic) == 0
        # IQL's Q loss is SARSA's: the same as with value_learning='sarsa'
        sarsa = agent.replace(config=agent_config("sharsa", **{**_cfg(agent), "value_learning": "sarsa"}))
        np.testing.assert_allclose(float(critic_loss), float(jax.jit(
            lambda a, b: a.high_critic_loss(a.params, b)[0])(sarsa, batch)), rtol=1e-6)


def _cfg(agent):
    import dataclasses

    return {f.name: getattr(agent.config, f.name) for f in dataclasses.fields(agent.config)}


def test_regression_value_loss_in_sharsa(dataset):  # noqa: F811
    agent, _, batch = make_agent("sharsa", dataset, batch_size=32, value_loss="squared")
    agent = _perturbed_targets(agent)

    @jax.jit
    def check(agent, batch):
        s, g, w = batch["observations"], batch["high_value_goals"], batch["high_value_subgoals"]
        return dict(v_loss=agent.high_value_loss(agent.params, batch)[0],
                    q_loss=agent.high_critic_loss(agent.params, batch)[0],
                    q_target=_apply(agent, "high_critic", s, g, w, target=True),
                    v=_apply(agent, "high_value", s, g), q=_apply(agent, "high_critic", s, g, w),
                    v_next=_apply(agent, "high_value", batch["high_value_next_observations"], g))

    r = {k: np.asarray(v, np.float64) for k, v in check(agent, batch).items()}
    b = {k: np.asarray(v, np.float64) for k, v in batch.items()}
    # raw outputs, no sigmoid: V towards min_i Q_bar_i, each Q_i towards R + gamma^steps mask V(s_{h+n})
    np.testing.assert_allclose(r["v_loss"], np.mean((r["v"] - r["q_target"].min(0)) ** 2), rtol=1e-4)
    y = b["high_value_rewards"] + agent.config.discount ** b["high_value_steps"] * b["high_value_masks"] * r["v_next"]
    np.testing.assert_allclose(r["q_loss"], sum(np.mean((r["q"][e] - y) ** 2) for e in range(2)), rtol=1e-4)
    # ... and rejection sampling scores raw values
    assert agent.value_of(jnp.float32(-2.0)) == -2.0


def test_ddpgbc_high_level_actor_loss(dataset):  # noqa: F811
    agent, _, batch = make_agent("sharsa", dataset, batch_size=32, high_extraction="ddpgbc",
                                 high_alpha=2.0)
    # a mean away from zero, so the Q term is not degenerate
    agent = agent.replace(params={**agent.params, "high_gaussian": jax.tree_util.tree_map(
        lambda p: p + 0.05, agent.params["high_gaussian"])})
    key = jax.random.PRNGKey(0)

    @jax.jit
    def check(agent, batch):
        s, g = batch["observations"], batch["high_actor_goals"]
        mean, log_std = _apply(agent, "high_gaussian", s, g)
        q = _apply(agent, "high_critic", s, g, mean)
        grads = jax.grad(lambda p: agent.high_policy_loss(p, batch, key)[0])(agent.params)
        return (agent.high_policy_loss(agent.params, batch, key)[0], mean, log_std, q,
                {k: _norm(v) for k, v in grads.items()},
                agent.choose_subgoal(s, g, key, temperature=0.0))

    loss, mean, log_std, q, grads, chosen = check(agent, batch)
    mean, q = np.asarray(mean, np.float64), np.asarray(q, np.float64)
    w = np.asarray(batch["high_actor_targets"], np.float64)
    assert np.all(np.asarray(log_std) == 0)  # N(mu, I)
    log_prob = -0.5 * np.sum((w - mean) ** 2, -1) - 0.5 * w.shape[-1] * np.log(2 * np.pi)
    q_min = q.min(0)  # logits of the BCE critic, aggregated by q_agg = min (puzzle)
    expected = -q_min.mean() / np.abs(q_min).mean() - 2.0 * log_prob.mean()
    np.testing.assert_allclose(float(loss), expected, rtol=1e-4)
    # only the Gaussian learns from it (the critic and the BC flows are constants)
    assert grads["high_gaussian"] > 0
    assert all(float(v) == 0 for k, v in grads.items() if k != "high_gaussian")
    np.testing.assert_allclose(np.asarray(chosen), mean, rtol=1e-5, atol=1e-6)  # acting: the mean


def test_fql_high_level_actor_loss(dataset):  # noqa: F811
    agent, _, batch = make_agent("sharsa", dataset, batch_size=32, high_extraction="fql",
                                 high_alpha=3.0, q_agg="mean")
    key = jax.random.PRNGKey(4)

    @jax.jit
    def check(agent, batch):
        s, g, w = batch["observations"], batch["high_actor_goals"], batch["high_actor_targets"]
        z = jax.random.normal(key, w.shape, w.dtype)
        x = z
        for k in range(agent.config.flow_steps):  # the BC flow's Euler steps, unrolled
            x = x + _apply(agent, "high_actor", s, g, x, jnp.full((*x.shape[:-1], 1), k / 10)) / 10
        mu = _apply(agent, "high_onestep", s, g, z)
        q = _apply(agent, "high_critic", s, g, mu)
        grads = jax.grad(lambda p: agent.high_policy_loss(p, batch, key)[0])(agent.params)
        return (agent.high_policy_loss(agent.params, batch, key)[0], x, mu, q,
                {k: _norm(v) for k, v in grads.items()})

    loss, flow, mu, q, grads = check(agent, batch)
    flow, mu, q = (np.asarray(a, np.float64) for a in (flow, mu, q))
    q_mean = q.mean(0)  # q_agg = mean (humanoidmaze's)
    expected = 3.0 * np.mean((mu - flow) ** 2) - q_mean.mean() / np.abs(q_mean).mean()
    np.testing.assert_allclose(float(loss), expected, rtol=1e-4)
    assert grads["high_onestep"] > 0
    assert all(float(v) == 0 for k, v in grads.items() if k != "high_onestep")  # flow target: no grad
    # acting: the one-step policy from fresh noise, one subgoal per row
    s, g = batch["observations"], batch["high_actor_goals"]
    chosen = jax.jit(lambda a: a.choose_subgoal(s, g, key))(agent)
    z = jax.random.normal(key, (s.shape[0], agent.dims["goal_dim"]))
    np.testing.assert_allclose(np.asarray(chosen), np.asarray(_apply(agent, "high_onestep", s, g, z)),
                               rtol=1e-5, atol=1e-6)


def test_dsharsa_iql_fits_the_low_value_with_the_expectile(dataset):  # noqa: F811
    agent, _, batch = make_agent("dsharsa", dataset, batch_size=32, value_learning="iql",
                                 value_expectile=0.9)
    agent = _perturbed_targets(agent)

    @jax.jit
    def check(agent, batch):
        s, w, a = batch["observations"], batch["low_value_goals"], batch["actions"]
        q = jax.nn.sigmoid(_apply(agent, "low_critic", s, w, a, target=True)).min(0)
        v = _apply(agent, "low_value", s, w)
        return agent.low_value_loss(agent.params, batch)[0], losses.expectile_value_loss(v, q, "bce", 0.9)

    loss, expected = check(agent, batch)
    np.testing.assert_allclose(float(loss), float(expected), rtol=1e-6)
