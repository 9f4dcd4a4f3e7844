"""Reward-based (single-task) training: OGBench's rewards, the reward-based sampler, the agents."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr import losses, sampling
from hr.data import from_episodes, load_shard, shard_paths
from hr.methods import AGENTS, agent_config
from hr.tasks import Task
from hr.train import make_sampler, reward_sampling_config

NAME = "puzzle-3x3-play-singletask-task1-v0"
TASK = Task.parse(NAME)
TINY = dict(actor_hidden=[16, 16], value_hidden=[16, 16])


@pytest.fixture(scope="module")
def shard(tmp_path_factory):
    """One generated puzzle-3x3 play shard of 2 episodes x 101 rows (+ 1 validation episode)."""
    from hr.envs.generate import generate

    out = tmp_path_factory.mktemp("puzzle")
    generate("puzzle-3x3", out, num_shards=1, episodes_per_shard=2, episode_length=101, seed=0,
             progress=False)
    return shard_paths(out)[0]


def test_rewards_and_masks_equal_ogbench_own_singletask_dataset(shard):
    import ogbench

    ours = load_shard(shard, TASK)
    _, train, _ = ogbench.make_env_and_datasets(NAME, dataset_path=str(shard), compact_dataset=True)
    np.testing.assert_array_equal(ours["rewards"], train["rewards"])
    np.testing.assert_array_equal(ours["masks"], train["masks"])
    np.testing.assert_array_equal(ours["valids"], train["valids"])
    assert ours["rewards"].min() >= -9 and ours["rewards"].max() <= 0


def test_rewards_of_a_hand_built_trajectory(shard):
    """r = (buttons at the task's target) - 9, mask = 0 only where all nine are."""
    from hr.envs.ogbench_envs import make_env

    env = make_env(TASK)
    env.reset()
    target = env.unwrapped._target_button_states.astype(np.int64).copy()
    states = np.stack([1 - target, target, target.copy(), target])  # 0, 9, 8, 9 at target
    states[2, 0] = 1 - states[2, 0]
    raw = dict(np.load(shard))
    n = len(states)
    arrays = {k: v[:n].copy() for k, v in raw.items()}
    arrays["terminals"] = np.array([0, 0, 0, 1])
    arrays["button_states"] = states
    path = shard.parent / "hand" / "hand.npz"
    path.parent.mkdir()
    np.savez_compressed(path, **arrays)
    got = load_shard(path, TASK)
    np.testing.assert_array_equal(got["rewards"], [-9.0, 0.0, -1.0, 0.0])
    np.testing.assert_array_equal(got["masks"], [1.0, 0.0, 1.0, 0.0])
    assert TASK.reward_components == 9
    assert Task.parse("cube-quadruple-play-singletask-task1-v0").reward_components == 4
    assert Task.parse("humanoidmaze-giant-navigate-singletask-task1-v0").reward_components == 1


def _data():
    # Two episodes: rows 0..5 (valid 0..4) and 6..9 (valid 6..8). Success (mask 0) at row 3.
    rewards = np.array([-2, -1, -1, 0, -1, -2, -2, -1, -1, -2], np.float32)
    masks = np.array([1, 1, 1, 0, 1, 1, 1, 1, 1, 1], np.float32)
    terminals = np.array([0, 0, 0, 0, 0, 1, 0, 0, 0, 1])
    obs = np.arange(10, dtype=np.float32)[:, None] * np.ones((1, 3), np.float32)
    return from_episodes(obs, terminals, np.zeros((10, 2)), rewards=rewards, masks=masks), rewards, masks


def test_reward_n_step_targets_on_hand_computed_values():
    data, r, m = _data()
    g = 0.9
    cfg = sampling.RewardSamplingConfig(discount=g, subgoal_steps=3)
    idx = jnp.array([0, 1, 3, 4, 6, 7, 8])
    steps, nxt, rew, mask = (np.asarray(x) for x in sampling.reward_n_step_targets(data, idx, 3, cfg))
    # row 0: r0 + g r1 + g^2 r2, bootstrap at row 3 (mask 1: m0 m1 m2 = 1)
    # row 1: r1 + g r2 + g^2 r3, solved at row 3 -> mask 0, next = 3
    # row 3: the success row itself: r3, mask 0, next 3
    # row 4: the last valid row: one step, bootstrap at row 5 (the episode's last row)
    # row 6: r6 + g r7 + g^2 r8, bootstrap at 9; row 7: 2 steps to 9; row 8: 1 step to 9
    want_r = [r[0] + g * r[1] + g**2 * r[2], r[1] + g * r[2] + g**2 * r[3], r[3], r[4],
              r[6] + g * r[7] + g**2 * r[8], r[7] + g * r[8], r[8]]
    np.testing.assert_allclose(rew, want_r, rtol=1e-6)
    np.testing.assert_array_equal(mask, [1, 0, 0, 1, 1, 1, 1])
    np.testing.assert_array_equal(nxt, [3, 3, 3, 5, 9, 9, 9])
    np.testing.assert_array_equal(steps[mask == 1], [3, 1, 3, 2, 1])
    # n = 1 is the one-step target r_i + g m_i V(s_{i+1}).
    s1, n1, r1, m1 = (np.asarray(x) for x in sampling.reward_n_step_targets(data, idx, 1, cfg))
    live = m1 == 1  # at the success row (3) next is that row itself; the mask cuts it anyway
    np.testing.assert_array_equal(n1[live], (np.asarray(idx) + 1)[live])
    np.testing.assert_array_equal(r1, r[np.asarray(idx)])
    np.testing.assert_array_equal(m1, m[np.asarray(idx)])


def test_unit_form_is_the_affine_image_of_the_raw_values():
    """V' = 1 + (1 - g) V / K for every target: the n-step returns map the same way."""
    data, _, _ = _data()
    g, K = 0.9, 2
    raw = sampling.RewardSamplingConfig(discount=g, subgoal_steps=3, num_components=K)
    unit = dataclasses.replace(raw, reward_form="unit")
    idx = jnp.array([0, 1, 3, 4, 6, 7, 8])
    v_next = 0.37  # any bootstrap value V(s_next), and its image
    st, _, rr, mr = sampling.reward_n_step_targets(data, idx, 3, raw)
    su, _, ru, mu = sampling.reward_n_step_targets(data, idx, 3, unit)
    y_raw = losses.n_step_target(rr, mr, st, -v_next / (1 - g) * K, g)
    y_unit = losses.n_step_target(ru, mu, su, 1 + (1 - g) * (-v_next / (1 - g) * K) / K, g)
    np.testing.assert_allclose(np.asarray(y_unit), 1 + (1 - g) * np.asarray(y_raw) / K, rtol=1e-5)
    r1, _ = sampling.step_rewards(data, jnp.array([0, 3]), unit)
    np.testing.assert_allclose(np.asarray(r1), [0.0, 1.0], atol=1e-6)  # all wrong / success


def test_reward_batches_have_no_goals():
    data, r, m = _data()
    cfg = sampling.RewardSamplingConfig(discount=0.9, subgoal_steps=3)
    flat = sampling.sample_reward_flat(jax.random.PRNGKey(0), data, cfg, 8)
    assert set(flat) == set(sampling.FLAT_KEYS)
    assert flat["value_goals"].shape == (8, 0) and flat["actor_goals"].shape == (8, 0)
    hier = sampling.sample_reward_hierarchical(jax.random.PRNGKey(0), data, cfg, 8)
    assert set(hier) == set(sampling.HIERARCHICAL_KEYS)
    for k in ("value_goals", "actor_goals", "high_value_goals", "high_actor_goals"):
        assert hier[k].shape == (8, 3) and not np.asarray(hier[k]).any(), k
    rows = np.asarray(hier["observations"][:, 0]).astype(int)
    np.testing.assert_array_equal(np.asarray(hier["rewards"]), r[rows])
    np.testing.assert_array_equal(np.asarray(hier["masks"]), m[rows])
    with pytest.raises(ValueError, match="single-task"):
        sampling.sample_reward_flat(jax.random.PRNGKey(0), from_episodes(np.zeros(4), [0, 0, 0, 1]), cfg, 4)


# The six methods of table singletask (the notebook's variants).
METHODS = {
    "SARSA": ("iql", dict(expectile=0.5, actor_loss="awr", alpha=10.0)),
    "IQL": ("iql", dict(expectile=0.7, actor_loss="awr", alpha=10.0)),
    "SAC+BC": ("sacbc", dict(alpha=0.1)),
    "n-SAC+BC": ("nsacbc", dict(alpha=0.1, subgoal_steps=3)),
    "SHARSA (0.5)": ("sharsa", dict(subgoal_steps=3, num_samples=4)),
    "SHARSA (0.7)": ("sharsa", dict(subgoal_steps=3, num_samples=4, value_learning="iql",
                                    value_expectile=0.7)),
}


@pytest.mark.slow  # minutes on 2 cores: in the slow test command
@pytest.mark.parametrize("label", list(METHODS))
def test_every_singletask_method_trains_with_finite_losses(label):
    agent, over = METHODS[label]
    cls = AGENTS[agent]
    if "value_learning" in over and "value_learning" not in cls.Config.__dataclass_fields__:
        pytest.skip("SHARSA's value_learning option has not landed yet")
    cfg = agent_config(agent, "puzzle-3x3-singletask-task1", **TINY, **over)
    data, _, _ = _data()
    rcfg = reward_sampling_config(cfg, TASK)
    assert rcfg.reward_form == ("raw" if agent == "iql" else "unit")
    sample = jax.jit(make_sampler(cls, cfg, 8, rcfg))
    a = cls.create(jax.random.PRNGKey(0), sample(jax.random.PRNGKey(1), data), cfg)
    update = jax.jit(lambda a, k: a.update(sample(k, data)))
    for i in range(3):
        a, info = update(a, jax.random.PRNGKey(10 + i))
    assert all(np.isfinite(float(v)) for v in info.values()), info
    width = sample(jax.random.PRNGKey(1), data)["high_actor_goals" if cls.HIERARCHICAL else "actor_goals"].shape[-1]
    act = a.sample_actions(data.observations[:2], jnp.zeros((2, width)), jax.random.PRNGKey(2), 0.0)
    assert act.shape == (2, 2) and np.isfinite(np.asarray(act)).all()


def test_awr_actor_loss_on_hand_computed_values():
    """IQL's AWR loss: -mean(min(exp(alpha (min_i Q_i(s, a) - V(s))), 100) log pi(a | s))."""
    cfg = agent_config("iql", "puzzle-3x3-singletask-task1", **TINY, expectile=0.5,
                       actor_loss="awr", alpha=10.0)
    data, _, _ = _data()
    sample = make_sampler(AGENTS["iql"], cfg, 6, reward_sampling_config(cfg, TASK))
    batch = sample(jax.random.PRNGKey(0), data)
    agent = AGENTS["iql"].create(jax.random.PRNGKey(0), batch, cfg)
    loss, _ = agent.actor_loss(agent.params, batch)
    s, g, a = batch["observations"], batch["actor_goals"], batch["actions"]
    q = np.asarray(agent.net("critic", s, g, a)).min(axis=0)
    v = np.asarray(agent.net("value", s, g))
    mean, log_std = (np.asarray(x, np.float64) for x in agent.net("actor", s, g))
    a = np.asarray(a, np.float64)
    logp = np.sum(-0.5 * ((a - mean) / np.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi), -1)
    w = np.minimum(np.exp(10.0 * (q - v)), 100.0)
    np.testing.assert_allclose(float(loss), -np.mean(w * logp), rtol=1e-4)


def test_paper_table_is_the_papers_and_names_the_notebooks_methods():
    from hr import workbook
    from hr.studies import singletask as study

    means, stds, bold = study.paper_table()
    assert list(means.columns) == list(workbook.notebook_defaults("singletask")["variants"])
    assert means.loc["puzzle-4x5-play-singletask-task1-v0", "SHARSA (κ 0.7)"] == pytest.approx(0.94)
    assert stds.loc["humanoidmaze-giant-navigate-singletask-task1-v0", "SAC+BC"] == pytest.approx(0.35)
    assert means.shape == (4, 6) and (means.to_numpy() <= 1).all()


def test_paper_table_is_the_seed_texts_numbers_and_bold():
    """Every cell of the quoted table, bold included, is the paper's LaTeX (the seed text)."""
    import re
    from pathlib import Path

    from hr import tables
    from hr.studies import singletask as study

    tex = Path(__file__).resolve().parents[2] / "shared" / "paper" / "horizon_reduction.tex"
    if not tex.exists():
        pytest.skip("the paper's LaTeX is not here")
    means, stds, bold = study.paper_table()
    text = tex.read_text()
    for task in means.index:
        line = next(ln for ln in text.splitlines() if f"{{{task}}}" in ln and "tiny" in ln)
        cells = re.findall(r"\$(\\mathbf\{)?(\d+)\}?\$ \{\\tiny \$\\pm (\d+)\$\}", line)
        assert len(cells) == len(means.columns), line
        for col, (b, m, s) in zip(means.columns, cells):
            assert (round(100 * means.at[task, col]), round(100 * stds.at[task, col])) == (int(m), int(s)), (task, col)
            assert bool(bold.at[task, col]) == bool(b), (task, col)
    # the writers print the paper's bold, not this workbook's rule: 60 ± 8 bold, both 14s bold
    md = tables.to_markdown(means, stds, digits=0, bold=bold)
    assert "**60** ± 8" in md and "**14** ± 6" in md and "**14** ± 7" in md and "**88** ± 3" in md
