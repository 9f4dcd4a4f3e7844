"""The combination lock: dynamics, Q*, datasets, DQN targets, and a short learning run."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr.agents.dqn import DQNConfig, DQNState, cosine_lr, dqn_target
from hr.envs import combination_lock as cl
from hr.losses import polyak


@pytest.mark.parametrize("H,bits", [(2, 1), (3, 2), (8, 3), (9, 4), (256, 8), (1000, 10)])
def test_encoding_width_and_unique_codes(H, bits):
    lock = cl.make_lock(H, seed=3)
    assert lock.codes.shape == (H, bits)
    codes = np.asarray(lock.codes).astype(int)
    ids = codes @ (2 ** np.arange(bits - 1, -1, -1))
    np.testing.assert_array_equal(ids, np.asarray(lock.order))
    assert len(set(ids.tolist())) == H


def test_same_seed_same_layout_other_seed_other_layout():
    a, b, c = cl.make_lock(64, 1), cl.make_lock(64, 1), cl.make_lock(64, 2)
    np.testing.assert_array_equal(a.order, b.order)
    np.testing.assert_array_equal(a.answers, b.answers)
    assert not np.array_equal(a.order, c.order)
    assert sorted(np.asarray(a.order).tolist()) == list(range(64))


def test_dynamics_correct_wrong_and_goal():
    lock = cl.make_lock(6, 0)
    ans = np.asarray(lock.answers)
    for k in range(5):
        nxt, r, done = cl.step(lock, jnp.asarray(k), jnp.asarray(ans[k]))
        assert int(nxt) == k + 1 and float(r) == -1.0 and bool(done) == (k + 1 == 5)
        nxt, r, done = cl.step(lock, jnp.asarray(k), jnp.asarray(1 - ans[k]))
        assert int(nxt) == 0 and float(r) == -1.0 and not bool(done)
    # The goal is absorbing with reward 0.
    nxt, r, _ = cl.step(lock, jnp.asarray(5), jnp.asarray(0))
    assert int(nxt) == 5 and float(r) == 0.0


@pytest.mark.parametrize("H", [2, 3, 5, 8, 17])
def test_q_star_matches_value_iteration(H):
    lock = cl.make_lock(H, seed=H)
    np.testing.assert_allclose(np.asarray(cl.q_star(lock)), cl.value_iteration(lock))


def test_greedy_success_matches_rollout():
    lock = cl.make_lock(12, 0)
    assert float(cl.greedy_success(lock, cl.q_star(lock))) == 1.0
    assert cl.rollout_success(lock, cl.q_star(lock))
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = jnp.asarray(cl.q_star(lock)) + rng.normal(0, 0.7, (12, 2))
        assert bool(cl.greedy_success(lock, q)) == cl.rollout_success(lock, q, max_steps=40)


def test_one_step_dataset_covers_all_pairs_uniformly():
    H, N = 8, 64_000
    lock = cl.make_lock(H, 0)
    s = cl.sample(lock, jax.random.key(0), N, "1step", 1)
    counts = np.zeros((H, 2))
    np.add.at(counts, (np.asarray(s.pos), np.asarray(s.action)), 1)
    expected = N / (2 * H)
    # Binomial std is about sqrt(4000) = 63; 5 std is a generous bound.
    assert np.all(np.abs(counts - expected) < 5 * np.sqrt(expected))
    # Every transition is one true environment step.
    nxt, r, done = cl.step(lock, s.pos, s.action)
    np.testing.assert_array_equal(s.next_pos, nxt)
    goal = np.asarray(s.pos) == H - 1
    np.testing.assert_array_equal(np.asarray(s.ret), np.where(goal, 0.0, -1.0))
    np.testing.assert_array_equal(np.asarray(s.mask), np.where(goal | np.asarray(done), 0.0, 1.0))


@pytest.mark.parametrize("n_step", [1, 3, 5])
def test_nstep_windows_are_consecutive_and_stop_at_the_goal(n_step):
    H, n_data = 10, 5
    lock = cl.make_lock(H, 1)
    ans = np.asarray(lock.answers)
    s = cl.sample(lock, jax.random.key(1), 2000, "nstep", n_step, n_data)
    for i in range(2000):
        pos, a, length = int(s.pos[i]), int(s.action[i]), int(s.length[i])
        correct = a == ans[pos]
        # Replaying the window's actions (all correct or all wrong) through the dynamics.
        p, ret, done = pos, 0.0, pos == H - 1
        for _ in range(length):
            act = ans[p] if correct else 1 - ans[p]
            nxt, r, d = cl.step(lock, jnp.asarray(p), jnp.asarray(act))
            p, ret, done = int(nxt), ret + float(r), bool(d)
        assert p == int(s.next_pos[i]) and ret == float(s.ret[i])
        assert length <= n_step
        if done or pos == H - 1:
            assert float(s.mask[i]) == 0.0
        else:
            assert float(s.mask[i]) == 1.0 and length == n_step  # cut only at the goal
        np.testing.assert_array_equal(np.asarray(s.obs[i]), np.asarray(lock.codes[pos]))
    # Both kinds of segment appear about equally often.
    frac = np.mean(np.asarray(s.action) == ans[np.asarray(s.pos)])
    assert 0.45 < frac < 0.55


def test_one_step_dataset_refuses_nstep_learner():
    with pytest.raises(ValueError, match="nstep"):
        cl.sample(cl.make_lock(8), jax.random.key(0), 4, "1step", 4)


def test_dqn_targets_hand_computed():
    ret = jnp.array([-1.0, -3.0])
    mask = jnp.array([1.0, 0.0])
    online = jnp.array([[1.0, 2.0], [0.0, 5.0]])
    target = jnp.array([[30.0, 20.0], [7.0, 8.0]])
    # double Q: the online net picks action 1, the target net scores it: -1 + 20; masked: -3.
    np.testing.assert_allclose(dqn_target(ret, mask, online, target, double_q=True), [19.0, -3.0])
    # plain: the target net picks its own max, 30.
    np.testing.assert_allclose(dqn_target(ret, mask, online, target, double_q=False), [29.0, -3.0])


def test_dqn_loss_on_hand_computed_batch():
    lock = cl.make_lock(4, 0)
    cfg = DQNConfig(n_step=1, width=8, depth=1)
    st = DQNState.create(jax.random.key(0), lock.bits, cfg)
    batch = cl.sample(lock, jax.random.key(1), 16, "1step", 1)
    q = np.asarray(st.q_values(batch.obs))
    qn = np.asarray(st.q_values(batch.next_obs))
    y = np.asarray(batch.ret) + np.asarray(batch.mask) * qn[np.arange(16), qn.argmax(1)]
    expected = np.mean((q[np.arange(16), np.asarray(batch.action)] - y) ** 2)
    np.testing.assert_allclose(float(st.loss(st.params, batch)), expected, rtol=1e-5)


def test_polyak():
    t = {"w": jnp.array([0.0, 10.0])}
    o = {"w": jnp.array([1.0, 0.0])}
    np.testing.assert_allclose(polyak(o, t, 0.1)["w"], [0.1, 9.0])


def test_lr_lives_in_the_state():
    lock = cl.make_lock(8, 0)
    cfg = DQNConfig(n_step=1, width=8, depth=1)
    a = DQNState.create(jax.random.key(0), lock.bits, cfg, lr=1e-2)
    b = DQNState.create(jax.random.key(0), lock.bits, cfg, lr=1e-5)
    batch = cl.sample(lock, jax.random.key(1), 32, "1step", 1)
    da = jax.tree_util.tree_map(lambda x, y: float(jnp.abs(x - y).max()), a.update(batch)[0].params, a.params)
    db = jax.tree_util.tree_map(lambda x, y: float(jnp.abs(x - y).max()), b.update(batch)[0].params, b.params)
    assert max(jax.tree_util.tree_leaves(da)) > 100 * max(jax.tree_util.tree_leaves(db))


def test_cosine_lr_on_hand_computed_points():
    # lr * (1 + cos(pi * t / T)) / 2: 1 at 0, (1 + cos(pi/4)) / 2 at T/4, 1/2 at T/2, 0 at T and after.
    got = [float(cosine_lr(2.0, t, 100)) for t in (0, 25, 50, 100, 150)]
    np.testing.assert_allclose(got, [2.0, 1.0 + np.cos(np.pi / 4), 1.0, 0.0, 0.0], atol=1e-6)
    assert cosine_lr(2.0, 50, 0) == 2.0  # 0: constant
    # With a floor f = 0.01: 2 * (0.01 + 0.99 / 2) = 1.01 halfway, 0.02 at T and held after.
    got = [float(cosine_lr(2.0, t, 100, final=0.01)) for t in (0, 50, 100, 400)]
    np.testing.assert_allclose(got, [2.0, 1.01, 0.02, 0.02], atol=1e-6)


def test_lr_decay_reaches_zero_and_constant_lr_is_unchanged():
    lock = cl.make_lock(8, 0)
    batch = cl.sample(lock, jax.random.key(1), 32, "1step", 1)
    const = DQNState.create(jax.random.key(0), lock.bits, DQNConfig(n_step=1, width=8, depth=1), lr=1e-3)
    decay = DQNState.create(jax.random.key(0), lock.bits,
                            DQNConfig(n_step=1, width=8, depth=1, lr_decay_steps=4), lr=1e-3)
    for _ in range(4):
        const, _ = const.update(batch)
        decay, _ = decay.update(batch)
    # The optimizer's rate is this step's: constant stays at lr, the cosine has reached 0 ...
    assert float(const.opt_state.hyperparams["learning_rate"]) == pytest.approx(1e-3)
    assert float(decay.opt_state.hyperparams["learning_rate"]) == pytest.approx(
        1e-3 * (1 + np.cos(np.pi * 3 / 4)) / 2)  # the 4th update (t = 3) used this
    # ... so updates past T leave the weights as they are, while constant lr keeps moving them.
    moved = lambda a, b: max(jax.tree_util.tree_leaves(  # noqa: E731
        jax.tree_util.tree_map(lambda x, y: float(jnp.abs(x - y).max()), a.params, b.params)))
    assert moved(decay.update(batch)[0], decay) == 0.0
    assert moved(const.update(batch)[0], const) > 0.0
