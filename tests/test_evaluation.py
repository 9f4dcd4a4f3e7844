"""Batched evaluation against the one-episode-at-a-time loop, and the success semantics."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr.evaluation import (
    EvalResult,
    agent_policy,
    episode_keys,
    evaluate,
    evaluate_sequential,
    step_keys,
)
from hr.tasks import Task

MAZE = Task.parse("pointmaze-medium-navigate-oraclerep-v0")


def go_to_goal(observations, goals, keys):
    """A fixed stochastic policy: head for the goal in a straight line, plus key noise.
    Succeeds on the goals without a wall in the way, fails on the others."""
    noise = np.asarray(jax.vmap(lambda k: jax.random.normal(k, (2,)))(jnp.asarray(keys)))
    delta = goals - observations[:, :2]
    direction = delta / (np.linalg.norm(delta, axis=-1, keepdims=True) + 1e-6)
    return np.clip(0.8 * direction + 0.4 * noise, -1.0, 1.0)


@pytest.fixture(scope="module")
def sequential():
    return evaluate_sequential(go_to_goal, MAZE, jax.random.PRNGKey(0), episodes=2, seed=3,
                               max_steps=250)


def test_batched_equals_one_episode_at_a_time(sequential):
    batched = evaluate(go_to_goal, MAZE, jax.random.PRNGKey(0), episodes=2, seed=3,
                       max_steps=250)
    assert 0.0 < sequential.overall < 1.0  # some goals reached, some not: the check has teeth
    np.testing.assert_array_equal(batched.success, sequential.success)
    np.testing.assert_array_equal(batched.lengths, sequential.lengths)
    assert batched.per_goal == sequential.per_goal and batched.env_steps == sequential.env_steps


def test_worker_processes_give_the_same_episodes(sequential):
    workers = evaluate(go_to_goal, MAZE, jax.random.PRNGKey(0), episodes=2, seed=3,
                       max_steps=250, workers=2)
    np.testing.assert_array_equal(workers.success, sequential.success)
    np.testing.assert_array_equal(workers.lengths, sequential.lengths)


def test_other_keys_or_seeds_change_the_episodes(sequential):
    other = evaluate(go_to_goal, MAZE, jax.random.PRNGKey(1), episodes=2, seed=3, max_steps=250)
    assert not np.array_equal(other.lengths, sequential.lengths)
    other = evaluate(go_to_goal, MAZE, jax.random.PRNGKey(0), episodes=2, seed=4, max_steps=250)
    assert not np.array_equal(other.lengths, sequential.lengths)


def test_success_semantics(sequential):
    # OGBench evaluation envs terminate at the goal: a success ends early, a failure runs on to
    # the horizon; the success is info['success'] at the end of the episode.
    assert sequential.task_ids == [1, 2, 3, 4, 5]
    assert np.all(sequential.lengths[sequential.success] < 250)
    assert np.all(sequential.lengths[~sequential.success] == 250)
    m = sequential.metrics()
    assert m["eval/overall_success"] == pytest.approx(
        np.mean([m[f"eval/task{k}_success"] for k in range(1, 6)]))


def test_result_aggregates():
    r = EvalResult([1, 2], np.array([[True, False], [True, True]]), np.ones((2, 2), int), 2.0, 4)
    assert r.per_goal == {1: 0.5, 2: 1.0} and r.overall == 0.75
    assert r.episodes_per_second == 2.0


def test_cube_double_drops_the_swap_task():
    r = evaluate(lambda o, g, k: np.zeros((len(o), 5), np.float32),
                 Task.parse("cube-double-play-oraclerep-v0"), jax.random.PRNGKey(0), episodes=1,
                 max_steps=2)
    assert r.task_ids == [1, 2, 3, 5]
    assert r.success.shape == (4, 1) and not r.success.any()


def test_episode_and_step_keys_are_distinct_and_fixed():
    keys = episode_keys(jax.random.PRNGKey(0), [1, 2], 3).reshape(6, 2)
    assert len({tuple(k) for k in keys.tolist()}) == 6
    np.testing.assert_array_equal(step_keys(keys, 4), step_keys(keys, 4))
    assert not np.array_equal(step_keys(keys, 4), step_keys(keys, 5))


def test_agent_policy_rows_use_their_own_keys():
    from hr.methods import AGENTS, agent_config

    cfg = agent_config("sacbc", actor_hidden=(16,), value_hidden=(16,))
    batch = {"observations": jnp.ones((3, 4)), "actions": jnp.zeros((3, 2)),
             "actor_goals": jnp.ones((3, 2))}
    agent = AGENTS["sacbc"].create(jax.random.PRNGKey(0), batch, cfg)
    keys = np.asarray(jax.random.split(jax.random.PRNGKey(1), 3))
    noisy = agent_policy(agent, temperature=1.0)(np.ones((3, 4)), np.ones((3, 2)), keys)
    assert noisy.shape == (3, 2) and np.all(np.abs(noisy) <= 1)
    assert len({tuple(np.round(a, 6)) for a in noisy.tolist()}) == 3  # same input, own noise
    one = agent_policy(agent, temperature=1.0)(np.ones((1, 4)), np.ones((1, 2)), keys[1:2])
    np.testing.assert_allclose(one[0], noisy[1], rtol=1e-5, atol=1e-6)
    mode = agent_policy(agent, temperature=0.0)(np.ones((3, 4)), np.ones((3, 2)), keys)
    np.testing.assert_allclose(mode[0], mode[2], rtol=1e-6)  # no noise at temperature 0


@pytest.mark.parametrize("name", ["cube-single-play-oraclerep-v0", "puzzle-3x3-play-oraclerep-v0"])
def test_cloned_envs_share_models_and_match_fresh_ones(name):
    """A round keeps one env per episode (75 in the paper); manipulation envs are cloned from
    one (shared MuJoCo models, ~1 MB each instead of ~190 MB) and must act like fresh ones.
    (Up to ~1e-17: MuJoCo's results depend on the memory alignment of each MjData, so two
    fresh envs differ at that level too.)"""
    from hr.envs.ogbench_envs import make_env
    from hr.evaluation import clone_env, seeded_reset

    base = make_env(Task.parse(name))
    clones = [clone_env(base) for _ in range(2)]
    assert clones[0].unwrapped._model is base.unwrapped._model
    assert clones[0].unwrapped._data is not base.unwrapped._data
    dim = base.action_space.shape[0]
    for k, env in enumerate(clones, start=1):
        fresh = make_env(Task.parse(name))  # envs carry state across episodes: compare first episodes
        ob_c, info_c = seeded_reset(env, 20 + k, k)
        ob_f, info_f = seeded_reset(fresh, 20 + k, k)
        # Observations and goals alike up to MuJoCo's alignment-level differences (a cube goal
        # once differed by 2.8e-17 in a full-suite run).
        np.testing.assert_allclose(ob_c, ob_f, rtol=0, atol=1e-12)
        np.testing.assert_allclose(info_c["goal"], info_f["goal"], rtol=0, atol=1e-12)
        rng = np.random.default_rng(k)
        for _ in range(40):
            a = rng.uniform(-1, 1, dim)
            np.testing.assert_allclose(env.step(a)[0], fresh.step(a)[0], rtol=0, atol=1e-9)
    # stepping one clone leaves the others alone
    first, second, other = (clone_env(base) for _ in range(3))
    seeded_reset(first, 5, 2)
    x = first.step(np.zeros(dim))[0]
    seeded_reset(second, 5, 2)
    seeded_reset(other, 7, 1)
    other.step(np.ones(dim))
    np.testing.assert_allclose(second.step(np.zeros(dim))[0], x, rtol=0, atol=1e-9)
