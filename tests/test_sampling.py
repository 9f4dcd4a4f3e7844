"""Goal-conditioned batch sampling on device (docs/goals-and-targets.md).

Datasets here store the row index in the observation (and ``100 + index`` in the goal rep), so
every sampled goal, subgoal and next state can be decoded back to the row it came from.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr import data, sampling
from hr.config import ConfigError, build
from hr.sampling import SamplingConfig

OFFSET = 100.0  # goal rep of row i is OFFSET + i


def _dataset(lengths):
    """Episodes of the given lengths (rows, terminal on the last) in one shard."""
    n = sum(lengths)
    term = np.zeros(n, bool)
    term[np.cumsum(lengths) - 1] = True
    rows = np.arange(n, dtype=np.float32)
    return data.from_episodes(rows, term, actions=-rows[:, None], goal_reps=OFFSET + rows)


# Two short trajectories: A = rows 0..9 (valid 0..8, final 8), B = rows 10..15 (valid 10..14,
# final 14).
TWO = dict(lengths=(10, 6))
FINAL = np.array([8] * 9 + [9] + [14] * 5 + [15])
VALID = np.array([i for i in range(16) if i not in (9, 15)])


@pytest.fixture(scope="module")
def two():
    return _dataset(TWO["lengths"])


def _goals(key, ds, idx, p_cur, p_traj, p_rand, discount, geom):
    f = jax.jit(sampling.sample_goal_indices, static_argnums=(3, 4, 5, 6, 7))
    return np.asarray(f(key, ds, jnp.asarray(idx, jnp.int32), p_cur, p_traj, p_rand, discount,
                        geom))


# ----------------------------------------------------------------------------- section 2


@pytest.mark.parametrize("geom", [True, False])
def test_trajectory_goals_lie_between_next_row_and_final(two, geom):
    idx = np.repeat(VALID, 2000)
    g = _goals(jax.random.key(0), two, idx, 0.0, 1.0, 0.0, 0.9, geom)
    lo = np.minimum(idx + 1, FINAL[idx])
    assert np.all(g >= lo) and np.all(g <= FINAL[idx])
    # Both ends are reached (the bound is tight, not just respected).
    for i in (0, 10):
        assert g[idx == i].min() == i + 1 and g[idx == i].max() == FINAL[i]
    # At the last valid row the trajectory goal is the row itself.
    assert np.all(g[idx == 8] == 8) and np.all(g[idx == 14] == 14)


def test_current_goals_equal_rows(two):
    idx = np.repeat(VALID, 50)
    np.testing.assert_array_equal(_goals(jax.random.key(1), two, idx, 1.0, 0.0, 0.0, 0.9, True),
                                  idx)


def test_random_goals_cover_the_valid_rows_uniformly(two):
    idx = np.zeros(140_000, int)
    g = _goals(jax.random.key(2), two, idx, 0.0, 0.0, 1.0, 0.9, False)
    counts = np.bincount(g, minlength=16)
    assert set(np.flatnonzero(counts)) == set(VALID)  # every valid row, never a last row
    # Uniform: each of the 14 valid rows w.p. 1/14 (tolerance: 5 binomial sigmas).
    p = 1 / 14
    sigma = np.sqrt(len(g) * p * (1 - p))
    assert np.all(np.abs(counts[VALID] - len(g) * p) < 5 * sigma)


def test_mixture_ratios_match_their_definition():
    # 100 episodes of 20 rows; the categories overlap (a random goal can be i or later in i's
    # episode), so compare with the exact per-row probabilities of section 2's mixture.
    lengths = [20] * 100
    ds = _dataset(lengths)
    final = np.asarray(ds.final_idx)
    nv = ds.num_valid
    p_cur, p_traj, p_rand = 0.2, 0.5, 0.3
    cfg = SamplingConfig(value_p_curgoal=p_cur, value_p_trajgoal=p_traj,
                         value_p_randomgoal=p_rand)
    n = 200_000
    key_idx, key_goal = jax.random.split(jax.random.key(3))
    idx = np.asarray(sampling.sample_rows(key_idx, ds, n))
    g = _goals(key_goal, ds, idx, p_cur, p_traj, p_rand, cfg.discount, False)
    f = final[idx]
    expected = {
        "cur": p_cur + p_traj * (idx == f) + p_rand / nv,
        "later in episode": p_traj * (idx < f) + p_rand * (f - idx) / nv,
    }
    expected["elsewhere"] = 1 - expected["cur"] - expected["later in episode"]
    observed = {"cur": g == idx, "later in episode": (g > idx) & (g <= f)}
    observed["elsewhere"] = ~(observed["cur"] | observed["later in episode"])
    for k in expected:
        p = expected[k].mean()
        tol = 5 * np.sqrt(p * (1 - p) / n)  # 5 sigmas: about 0.005 here
        assert abs(observed[k].mean() - p) < tol, (k, observed[k].mean(), p)
    # Value and actor goals are independent draws with their own ratios.
    batch = jax.jit(sampling.sample_flat, static_argnums=(2, 3))(jax.random.key(4), ds, cfg, n)
    rows = np.asarray(batch["observations"])[:, 0].astype(int)
    actor = np.asarray(batch["actor_goals"])[:, 0].astype(int) - int(OFFSET)
    assert np.all((actor > rows) & (actor <= final[rows]) | (rows == final[rows]))


def test_geometric_offsets_match_geometric_distribution():
    ds = _dataset([6000])
    discount = 0.99
    n = 200_000
    g = _goals(jax.random.key(5), ds, np.zeros(n, int), 0.0, 1.0, 0.0, discount, True)
    k = g  # offsets from row 0; the episode end (5998) clips a (0.99)**5998 ~ 0 tail
    p = 1 - discount
    assert k.min() == 1
    for m in (1, 2, 5, 10, 50, 100, 300, 600):
        cdf = 1 - (1 - p) ** m
        assert abs(np.mean(k <= m) - cdf) < 5 * np.sqrt(cdf * (1 - cdf) / n) + 1e-4, m
    assert abs(k.mean() - 1 / p) < 5 * np.sqrt((1 - p) / p**2 / n)


def test_uniform_offsets_match_rounded_convex_combination(two):
    # i = 0, final 8: goal = round(1 * d + 8 * (1 - d)); the two ends get half the weight of
    # the inner rows (1/14 each, inner rows 1/7 each).
    n = 140_000
    g = _goals(jax.random.key(6), two, np.zeros(n, int), 0.0, 1.0, 0.0, 0.9, False)
    probs = np.array([0, 1 / 14] + [1 / 7] * 6 + [1 / 14])
    counts = np.bincount(g, minlength=9)
    sigma = np.sqrt(n * probs * (1 - probs))
    assert np.all(np.abs(counts - n * probs) <= 5 * sigma)


def test_flat_batch_keys_rewards_masks(two):
    for negative in (False, True):
        cfg = SamplingConfig(gc_negative=negative, value_p_curgoal=0.5, value_p_trajgoal=0.5,
                             value_p_randomgoal=0.0)
        b = jax.jit(sampling.sample_flat, static_argnums=(2, 3))(jax.random.key(7), two, cfg,
                                                                  4096)
        assert tuple(sorted(b)) == tuple(sorted(sampling.FLAT_KEYS))
        rows = np.asarray(b["observations"])[:, 0]
        assert set(rows.astype(int)) == set(VALID)  # only valid rows are sampled
        np.testing.assert_array_equal(np.asarray(b["next_observations"])[:, 0], rows + 1)
        np.testing.assert_array_equal(np.asarray(b["actions"])[:, 0], -rows)
        success = (np.asarray(b["value_goals"])[:, 0] - OFFSET) == rows
        assert 0.4 < success.mean() < 0.7
        np.testing.assert_array_equal(np.asarray(b["masks"]), 1.0 - success)
        np.testing.assert_array_equal(np.asarray(b["rewards"]), success - 1.0 * negative)


# ----------------------------------------------------------------------------- section 3


def _ref_n_step(i, g, final, n, discount, negative, bootstrap=False):
    """Section 3, written out for one row."""
    steps = min(n, final - i)
    reached = 0 <= g - i < steps
    if reached:
        steps = g - i
    success = reached if bootstrap else steps < n
    if negative:
        reward = -(1 - discount**steps) / (1 - discount)
    else:
        reward = discount**steps * success
    return steps, i + steps, reward, 1.0 - success


# (i, goal, steps, next, success by default, success when bootstrapping)
CASES = {
    "goal inside the segment": (2, 3, 1, 3, True, True),
    "goal is the row itself": (2, 2, 0, 2, True, True),
    "goal exactly n ahead": (2, 5, 3, 5, False, False),
    "goal beyond the segment": (2, 7, 3, 5, False, False),
    "goal earlier in the episode": (5, 2, 3, 8, False, False),
    "episode ends inside the segment, goal at its end": (7, 8, 1, 8, True, False),
    "episode ends inside the segment, goal in another trajectory": (7, 12, 1, 8, True, False),
    "goal in another trajectory": (11, 3, 3, 14, False, False),
    "other trajectory, episode ends inside the segment": (12, 3, 2, 14, True, False),
    "last valid row": (14, 2, 0, 14, True, False),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("negative", [False, True])
@pytest.mark.parametrize("bootstrap", [False, True])
def test_n_step_targets_by_hand(case, negative, bootstrap):
    i, g, steps, nxt, success_default, success_bootstrap = CASES[case]
    n, discount = 3, 0.9
    success = success_bootstrap if bootstrap else success_default
    s, x, r, m = sampling.n_step_targets(jnp.array([i]), jnp.array([g]), jnp.array([FINAL[i]]),
                                         n, discount, negative, bootstrap)
    assert int(s[0]) == steps and int(x[0]) == nxt
    assert float(m[0]) == 1.0 - success
    if negative:  # -(1 + 0.9 + ...) over the steps taken, whether or not the goal was reached
        assert float(r[0]) == pytest.approx(-sum(discount**k for k in range(steps)))
    else:
        assert float(r[0]) == pytest.approx(discount**steps if success else 0.0)


def test_n_step_targets_undiscounted_negative():
    s, _, r, m = sampling.n_step_targets(jnp.array([2]), jnp.array([7]), jnp.array([8]), 3, 1.0,
                                         True)
    assert int(s[0]) == 3 and float(r[0]) == -3.0 and float(m[0]) == 1.0


@pytest.mark.parametrize("bootstrap", [False, True])
@pytest.mark.parametrize("negative", [False, True])
def test_hierarchical_batch_matches_the_rules(bootstrap, negative):
    ds = _dataset([10, 6, 30, 3, 12])
    final = np.asarray(ds.final_idx)
    n, n_a = 4, 6
    cfg = SamplingConfig(discount=0.9, subgoal_steps=n, actor_subgoal_steps=n_a,
                         gc_negative=negative, bootstrap_at_episode_end=bootstrap,
                         actor_p_curgoal=0.1, actor_p_trajgoal=0.6, actor_p_randomgoal=0.3)
    f = jax.jit(sampling.sample_hierarchical, static_argnums=(2, 3))
    b = {k: np.asarray(v) for k, v in f(jax.random.key(8), ds, cfg, 5000).items()}
    assert tuple(sorted(b)) == tuple(sorted(sampling.HIERARCHICAL_KEYS))

    def rows(key):
        v = b[key][:, 0]
        return (v - OFFSET if "goal" in key or "subgoal" in key or "target" in key
                else v).astype(int)

    i, g, a = rows("observations"), rows("value_goals"), rows("actor_goals")
    ref = [_ref_n_step(ii, gg, final[ii], n, 0.9, negative, bootstrap) for ii, gg in zip(i, g)]
    steps, nxt, rew, mask = (np.array(x) for x in zip(*ref))
    np.testing.assert_array_equal(b["high_value_goals"], b["value_goals"])
    np.testing.assert_array_equal(b["high_value_steps"], steps)
    np.testing.assert_array_equal(rows("high_value_subgoals"), nxt)
    np.testing.assert_array_equal(rows("high_value_next_observations"), nxt)
    np.testing.assert_allclose(b["high_value_rewards"], rew, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(b["high_value_masks"], mask)
    # Every branch of the rule occurs in the sample (so the comparison above means something).
    assert {0, 1, n}.issubset(set(steps)) and (steps < n).mean() > 0.1 and (mask == 1).any()

    np.testing.assert_array_equal(b["high_actor_goals"], b["actor_goals"])
    actor_next = [_ref_n_step(ii, aa, final[ii], n_a, 0.9, negative)[1] for ii, aa in zip(i, a)]
    np.testing.assert_array_equal(rows("high_actor_targets"), actor_next)
    np.testing.assert_array_equal(rows("high_actor_next_observations"), actor_next)
    later = (a > i) & (a <= final[i])
    np.testing.assert_array_equal(rows("high_actor_targets")[later],
                                  np.minimum(i + n_a, a)[later])  # OGBench's HIQL target
    np.testing.assert_array_equal(rows("low_actor_goals"), np.minimum(i + n_a, final[i]))

    low = rows("low_value_goals")
    success = (low == i).astype(np.float32)
    np.testing.assert_array_equal(b["low_value_masks"], 1 - success)
    np.testing.assert_array_equal(b["low_value_rewards"], success - 1.0 * negative)


def test_low_value_goals_use_geometric_offsets_at_low_discount():
    ds = _dataset([4000])
    n = 10
    cfg = SamplingConfig(subgoal_steps=n, value_p_curgoal=0.0, value_p_trajgoal=1.0,
                         value_p_randomgoal=0.0, value_geom_sample=False)
    idx = jnp.zeros(100_000, jnp.int32)
    b = jax.jit(functools.partial(sampling.sample_hierarchical, idx=idx),
                static_argnums=(2, 3))(jax.random.key(9), ds, cfg, 100_000)
    k = np.asarray(b["low_value_goals"])[:, 0] - OFFSET
    p = 1 / n  # 1 - low_discount
    assert abs(k.mean() - 1 / p) < 5 * np.sqrt((1 - p) / p**2 / len(k))
    assert abs(np.mean(k == 1) - p) < 5 * np.sqrt(p * (1 - p) / len(k))
    # The value goals themselves stay uniform over the rest of the episode.
    v = np.asarray(b["value_goals"])[:, 0] - OFFSET
    assert v.mean() > 1000


def test_sampler_runs_inside_jit_and_scan(two):
    cfg = SamplingConfig(subgoal_steps=3)

    @jax.jit
    def many(key, ds):
        def body(carry, k):
            batch = sampling.sample_hierarchical(k, ds, cfg, 32)
            return carry + batch["high_value_rewards"].sum(), None

        return jax.lax.scan(body, 0.0, jax.random.split(key, 10))[0]

    assert np.isfinite(float(many(jax.random.key(10), two)))


def test_config_defaults_and_validation():
    cfg = SamplingConfig()
    assert (cfg.value_p_curgoal, cfg.value_p_trajgoal, cfg.value_p_randomgoal) == (0.2, 0.5, 0.3)
    assert not cfg.value_geom_sample and cfg.actor_geom_sample
    assert (cfg.actor_p_curgoal, cfg.actor_p_trajgoal, cfg.actor_p_randomgoal) == (0.0, 1.0, 0.0)
    assert cfg.actor_steps == cfg.subgoal_steps and not cfg.bootstrap_at_episode_end
    assert cfg.low_discount == pytest.approx(1 - 1 / cfg.subgoal_steps)
    assert build(SamplingConfig, {"subgoal_steps": 50}).subgoal_steps == 50
    with pytest.raises(ConfigError, match="sum to 1"):
        SamplingConfig(value_p_curgoal=0.5)
    with pytest.raises(ConfigError, match="subgoal_steps"):
        SamplingConfig(subgoal_steps=0)
    with pytest.raises(ConfigError, match="unknown parameter 'subgoal_step'"):
        build(SamplingConfig, {"subgoal_step": 5})
