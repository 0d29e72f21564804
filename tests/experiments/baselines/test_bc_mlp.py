"""The BC-MLP baseline: it learns (better than a constant), deterministically for a seed."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.experiments.baselines.bc_mlp import BCPolicy, MLPConfig


def _hand_made(n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Two readings in, two action components out, a smooth nonlinear map."""
    rng = np.random.default_rng(7)
    X = rng.uniform(0.2, 3.0, size=(n, 2))
    Y = np.c_[0.1 * np.tanh(X[:, 0] - X[:, 1]), 0.2 * np.sin(X[:, 0])]
    return X, Y


def _policy(seed: int = 0, epochs: int = 300) -> BCPolicy:
    # Relevant components 0 and 2 of a 3-component action, bounds as a task's.
    return BCPolicy(
        2, [0, 2], 3, [-0.2, -0.1, -0.35], [0.2, 0.1, 0.35], MLPConfig(epochs=epochs, seed=seed)
    )


def test_fits_a_hand_made_training_set_far_better_than_a_constant():
    X, Y = _hand_made()
    policy = _policy()
    losses = policy.train(X, Y)
    mse = float(np.mean((policy.predict(X) - Y) ** 2))
    constant = float(np.mean((Y - Y.mean(axis=0)) ** 2))  # the best constant's error
    assert mse < 0.05 * constant
    assert losses[-1] < losses[0]
    untrained = _policy(epochs=0)
    untrained.train(X, Y)
    assert float(np.mean((untrained.predict(X) - Y) ** 2)) > 10 * mse


def test_training_is_deterministic_for_a_seed_and_differs_between_seeds():
    X, Y = _hand_made()
    a, b, c = _policy(1), _policy(1), _policy(2)
    assert a.train(X, Y) == b.train(X, Y)
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    c.train(X, Y)
    assert not np.array_equal(a.predict(X), c.predict(X))


def test_act_is_full_size_with_irrelevant_components_zero_and_clipped():
    X, Y = _hand_made()
    policy = _policy()
    policy.train(X, Y * 10)  # targets beyond the bounds: the action must still be inside
    for x in X[:20]:
        u = policy.act(x)
        assert u.shape == (3,) and u[1] == 0.0
        assert np.all(u >= policy.action_lo) and np.all(u <= policy.action_hi)


def test_bad_input_names_what_was_expected():
    policy = _policy()
    with pytest.raises(RuntimeError, match="not built"):
        policy.predict(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="states"):
        policy.train(np.zeros((5, 3)), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="targets"):
        policy.train(np.zeros((5, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="finite"):
        policy.train(np.full((5, 2), np.nan), np.zeros((5, 2)))
    with pytest.raises(ValueError, match="hidden"):
        MLPConfig(hidden=())
    with pytest.raises(ValueError, match="epochs"):
        MLPConfig(epochs=-1)
