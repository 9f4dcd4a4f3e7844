"""The shared losses, targets and samplers against hand-computed values."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hr import losses


def close(a, b, tol=1e-5):
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=tol, atol=tol)


def test_bce_with_logits():
    # sigma(0) = 1/2: BCE = log 2 for any target; sigma(log 3) = 3/4.
    close(losses.bce_with_logits(jnp.float32(0.0), 0.3), np.log(2))
    y = 0.2
    expected = -(y * np.log(0.75) + (1 - y) * np.log(0.25))
    close(losses.bce_with_logits(jnp.float32(np.log(3)), y), expected)
    # Stable at large logits (no inf from log(0)).
    assert np.isfinite(losses.bce_with_logits(jnp.float32(100.0), 0.0))
    close(losses.bce_with_logits(jnp.float32(100.0), 0.0), 100.0, tol=1e-4)


def test_value_loss_sums_ensemble_members_and_averages_batch():
    pred = jnp.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    target = jnp.array([1.0, 1.0, 1.0])
    # member 1: (0 + 1 + 4) / 3; member 2: (1 + 1 + 1) / 3
    close(losses.value_loss(pred, target, "squared"), 5 / 3 + 1.0)
    close(losses.value_loss(pred[1], target, "squared"), 1.0)
    with pytest.raises(ValueError, match="unknown value loss"):
        losses.value_loss(pred, target, "huber")


def test_aggregate_and_to_value():
    qs = jnp.array([[1.0, 5.0], [3.0, 2.0]])
    close(losses.aggregate(qs, "min"), [1.0, 2.0])
    close(losses.aggregate(qs, "mean"), [2.0, 3.5])
    close(losses.to_value(jnp.float32(0.0), "bce"), 0.5)
    close(losses.to_value(jnp.float32(-3.0), "squared"), -3.0)


def test_expectile_loss():
    diff = jnp.array([2.0, -1.0, 0.0])
    # weight kappa where target > prediction, 1 - kappa below
    close(losses.expectile_loss(diff, 0.9), [0.9 * 4, 0.1 * 1, 0.0])
    close(losses.expectile_loss(diff, 0.5), [2.0, 0.5, 0.0])
    # the weight's side can come from another advantage (HIQL's IVL)
    close(losses.expectile_loss(diff, 0.9, adv=jnp.array([-1.0, 1.0, -1.0])), [0.1 * 4, 0.9, 0])


def test_n_step_target_with_masks_and_steps():
    g = 0.9
    rewards = jnp.array([0.0, g**3, 0.0, -1.0])
    masks = jnp.array([1.0, 0.0, 1.0, 1.0])
    steps = jnp.array([5, 3, 2, 1])
    v = jnp.array([0.5, 0.9, 0.2, -4.0])
    expected = [g**5 * 0.5, g**3, g**2 * 0.2, -1.0 + g * -4.0]
    close(losses.n_step_target(rewards, masks, steps, v, g), expected)
    # one-step target with a scalar step count
    close(losses.n_step_target(jnp.array([0.0]), jnp.array([1.0]), 1, jnp.array([0.5]), g),
          [0.45])


def test_clip_target():
    close(losses.clip_target(jnp.array([-0.1, 0.4, 1.2]), 0.99, False), [0.0, 0.4, 1.0])
    close(losses.clip_target(jnp.array([-150.0, -3.0, 0.5]), 0.99, True), [-100.0, -3.0, 0.0])


def test_polyak():
    params = {"w": jnp.array([1.0, 2.0])}
    target = {"w": jnp.array([0.0, 4.0])}
    close(losses.polyak(params, target, 0.1)["w"], [0.1, 0.1 * 2 + 0.9 * 4])


def test_euler_sample_reaches_target_of_exact_linear_flow():
    # The velocity of the straight path to x1 from x at time t is (x1 - x) / (1 - t); Euler
    # with 10 steps lands exactly on x1.
    x1 = jnp.array([[0.3, -0.7]])
    out = losses.euler_sample(lambda x, t: (x1 - x) / (1 - t), jnp.array([[2.0, 5.0]]), 10)
    close(out, x1, tol=1e-5)
    # A constant velocity c moves the noise by c.
    close(losses.euler_sample(lambda x, t: jnp.ones_like(x), jnp.zeros((1, 2)), 7), [[1.0, 1.0]])


def test_flow_matching_loss_expectation():
    # v = 0: E ||x1 - z||^2 per dimension = x1^2 + 1 = 5 for x1 = 2.
    x1 = jnp.full((100_000, 2), 2.0)
    loss = losses.flow_matching_loss(lambda x, t: jnp.zeros_like(x), jax.random.PRNGKey(0), x1)
    assert abs(float(loss) - 5.0) < 0.05
    # v = x1 - z is recoverable from (x_t, t) when x1 is constant: (x1 - x_t) / (1 - t).
    exact = losses.flow_matching_loss(lambda x, t: (x1 - x) / (1 - t), jax.random.PRNGKey(1), x1)
    assert float(exact) < 1e-6


def test_rejection_sample_picks_best_candidate_per_row():
    # 3 candidates for 2 batch rows, 2-dim each.
    candidates = jnp.array([[[0.0, 0.0], [1.0, 1.0]],
                            [[2.0, 2.0], [3.0, 3.0]],
                            [[4.0, 4.0], [5.0, 5.0]]])
    scores = jnp.array([[0.1, 0.9], [0.7, 0.2], [0.3, 0.4]])
    close(losses.rejection_sample(candidates, scores), [[2.0, 2.0], [1.0, 1.0]])


def test_gaussian_log_prob():
    mean, log_std = jnp.zeros((1, 2)), jnp.log(jnp.array([[1.0, 2.0]]))
    x = jnp.array([[1.0, 2.0]])
    expected = (-0.5 - 0.5 * np.log(2 * np.pi)) + (-0.5 - np.log(2) - 0.5 * np.log(2 * np.pi))
    close(losses.gaussian_log_prob(x, mean, log_std), [expected])


def test_tanh_gaussian_log_prob_is_change_of_variables():
    key = jax.random.PRNGKey(3)
    mean, log_std = jnp.array([[0.3, -1.0]]), jnp.array([[-0.5, 0.2]])
    a, logp = losses.tanh_gaussian_sample(key, mean, log_std)
    u = np.arctanh(np.asarray(a, np.float64))
    std = np.exp(np.asarray(log_std, np.float64))
    log_n = np.sum(-0.5 * ((u - np.asarray(mean)) / std) ** 2 - np.log(std)
                   - 0.5 * np.log(2 * np.pi), -1)
    expected = log_n - np.sum(np.log(1 - np.tanh(u) ** 2), -1)
    close(logp, expected, tol=1e-4)
    # temperature 0 gives the mode tanh(mean)
    mode, _ = losses.tanh_gaussian_sample(key, mean, log_std, temperature=0.0)
    close(mode, np.tanh(np.asarray(mean)))


def test_awr_weights_capped():
    close(losses.awr_weights(jnp.array([0.0, 1.0, 10.0]), 2.0), [1.0, np.exp(2.0), 100.0])


def test_ddpg_bc_actor_loss():
    q = jnp.array([1.0, 3.0])
    log_prob = jnp.array([-1.0, -2.0])
    # -mean(q) / mean|q| - alpha mean(log pi) = -2/2 - 2 * (-1.5) = 2
    close(losses.ddpg_bc_actor_loss(q, log_prob, 2.0), 2.0, tol=1e-5)
    # the normaliser carries no gradient: d/dq of -mean(q)/c = -1/(n c)
    grad = jax.grad(lambda q: losses.ddpg_bc_actor_loss(q, log_prob, 2.0))(q)
    close(grad, [-0.25, -0.25], tol=1e-5)


def test_sac_bc_actor_loss():
    q = jnp.array([1.0, -3.0])  # mean |Q| = 2
    log_prob = jnp.array([0.5, -0.5])
    a_pi = jnp.array([[0.5, 0.0], [0.0, 0.0]])
    a = jnp.array([[0.0, 0.0], [0.0, 1.0]])
    # mean(0.1 * logp - q) = mean(-0.95, 2.95) = 1; BC: 0.5 * 2 * mean(0.25, 1) = 0.625
    close(losses.sac_bc_actor_loss(q, log_prob, a_pi, a, 0.1, 0.5), 1.625)
    # the |Q| scale is a constant: the gradient wrt q is -1/n only
    grad = jax.grad(lambda q: losses.sac_bc_actor_loss(q, log_prob, a_pi, a, 0.1, 0.5))(q)
    close(grad, [-0.5, -0.5])


def test_entropy_coef_loss():
    # entropy = -mean(log pi) = -2, target -1: lambda (H - H*) = 2 * (-1) = -2
    close(losses.entropy_coef_loss(jnp.float32(2.0), jnp.array([1.0, 3.0]), -1.0), -2.0)


def test_fql_actor_loss_distillation_term():
    onestep = jnp.array([[1.0, 0.0]])
    flow = jnp.array([[0.0, 0.0]])
    q = jnp.array([2.0])
    # 0.7 + 3 * mean((1, 0)^2) - 2 / 2 = 0.7 + 1.5 - 1
    close(losses.fql_actor_loss(0.7, onestep, flow, q, 3.0), 1.2)
    # the flow target carries no gradient; the one-step policy gets 2 alpha (mu - flow) / d
    g_flow = jax.grad(lambda f: losses.fql_actor_loss(0.7, onestep, f, q, 3.0))(flow)
    close(g_flow, [[0.0, 0.0]])
    g_mu = jax.grad(lambda m: losses.fql_actor_loss(0.7, m, flow, q, 3.0))(onestep)
    close(g_mu, [[3.0, 0.0]])


def test_contrastive_loss_is_bce_against_identity():
    logits = jnp.array([[2.0, -1.0], [0.5, 1.0]])
    sp = lambda x: np.log1p(np.exp(x))  # noqa: E731  BCE(x, 1) = softplus(-x), BCE(x, 0) = softplus(x)
    expected = np.mean([sp(-2.0), sp(-1.0), sp(0.5), sp(-1.0)])
    close(losses.contrastive_loss(logits), expected)
