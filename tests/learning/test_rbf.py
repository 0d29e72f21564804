"""RBF networks: shapes, the insertion width, novelty, determinism, bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from priamos.learning.rbf import RBFNetwork


def small_net() -> RBFNetwork:
    return RBFNetwork(
        centers=[[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]],
        widths=[1.0, 0.5, 2.0],
        weights=[[1.0], [-1.0], [3.0]],
        out_lo=[-2.0],
        out_hi=[2.0],
    )


def test_activations_are_gaussians_and_batched():
    net = small_net()
    x = torch.tensor([[0.5, 0.5], [0.0, 0.0]], dtype=torch.float64)
    a = net.activations(x)
    assert a.shape == (2, 3) and a.dtype == torch.float64
    expected = math.exp(-(0.25 + 0.25) / 1.0)
    assert a[0, 0].item() == pytest.approx(expected, rel=1e-15)
    assert a[1, 0].item() == 1.0
    assert net(x).shape == (2, 1)
    assert net.activations(np.zeros(2)).shape == (1, 3)


def test_forward_is_normalised_and_clipped():
    net = small_net()
    x = np.array([0.3, 0.4])
    a = net.activations(x)[0].detach()
    w = net.weights.detach()[:, 0]
    expected = float((a * w).sum() / a.sum())
    assert net(x).item() == pytest.approx(max(min(expected, 2.0), -2.0), rel=1e-12)
    # Far from every centre all phi_i underflow; the output is still finite and bounded.
    far = net(np.array([[1e6, -1e6], [0.0, 1e4]]))
    assert torch.isfinite(far).all() and (far.abs() <= 2.0).all()


def test_bad_inputs():
    net = small_net()
    with pytest.raises(ValueError, match=r"expected shape \(batch, 2\)"):
        net(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        net(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="positive widths"):
        RBFNetwork([[0.0]], [0.0], [[1.0]])


def test_one_state_in_numpy_agrees_with_the_batched_torch_forward_to_rounding():
    """What a skill asks every step (`forward_one`, `activations_one`) is the batched forward's
    arithmetic; only the order of the sums may differ, so the two agree to a few ulps."""
    rng = np.random.default_rng(0)
    centers = rng.normal(0.0, 1.0, (200, 13))
    net = RBFNetwork(
        centers, rng.uniform(0.2, 1.0, 200), rng.normal(0.0, 1.0, (200, 3)), [-1.0] * 3, [1.0] * 3
    )
    with torch.no_grad():
        for x in centers[:50] + rng.normal(0.0, 0.3, (50, 13)):
            np.testing.assert_allclose(
                net.forward_one(x), net(x)[0].numpy(), rtol=1e-12, atol=1e-15
            )
            np.testing.assert_allclose(
                net.activations_one(x), net.activations(x)[0].numpy(), rtol=1e-12, atol=1e-300
            )
        far = net.forward_one(np.full(13, 1e6))  # every phi_i underflows: still finite, bounded
        assert np.isfinite(far).all() and (np.abs(far) <= 1.0).all()
    x = centers[0]
    with pytest.raises(ValueError, match=r"one state of shape \(13,\)"):
        net.forward_one(np.zeros(12))
    with pytest.raises(ValueError, match="finite"):
        net.activations_one(np.where(np.arange(13) == 3, np.nan, x))
    empty = RBFNetwork(np.zeros((0, 13)), np.zeros(0), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="no units"):
        empty.forward_one(x)


@settings(max_examples=50, deadline=None)
@given(
    hnp.arrays(np.float64, (4, 3), elements=st.floats(-3, 3)),
    hnp.arrays(np.float64, (3,), elements=st.floats(-3, 3)),
    st.floats(0.01, 0.99),
)
def test_insertion_width_gives_nearest_centre_activation_delta(centers, x, delta):
    net = RBFNetwork(centers, np.ones(4), np.zeros((4, 2)))
    dist = np.linalg.norm(centers - x, axis=1)
    if dist.min() < 1e-6:
        return
    k = int(np.argmin(dist))
    i = net.insert(x, [1.0, 2.0], delta)
    assert i == 4 and net.n_units == 5
    assert net.widths[i].item() == pytest.approx(dist[k] / math.sqrt(-math.log(delta)), rel=1e-12)
    # The new Gaussian evaluated at the nearest existing centre is exactly delta.
    phi = net.activations(centers[k])[0, i].item()
    assert phi == pytest.approx(delta, rel=1e-9)
    # ...and at most delta at every other existing centre.
    assert (net.activations(centers)[:, i] <= delta * (1 + 1e-9)).all()
    assert net.activations(x)[0, i].item() == 1.0


def test_insert_edge_cases():
    net = RBFNetwork(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 1)))
    with pytest.raises(ValueError, match="width"):
        net.insert([1.0, 1.0], [0.5], 0.5)
    assert net.insert([1.0, 1.0], [0.5], 0.5, width=0.3) == 0
    with pytest.raises(ValueError, match="coincides"):
        net.insert([1.0, 1.0], [0.5], 0.5)
    with pytest.raises(ValueError, match="delta"):
        net.insert([2.0, 1.0], [0.5], 1.0)


def test_is_novel():
    net = small_net()
    novel = net.is_novel(np.array([[0.0, 0.0], [50.0, 50.0]]), r_min=0.1)
    assert novel.tolist() == [False, True]
    assert bool(net.is_novel(np.array([1.0, 0.0]), r_min=0.1)) is False


def step_data(n: int = 60):
    x = np.linspace(0, 3, n)[:, None]
    y = np.where(x[:, 0] < 1.5, -0.2, 0.3)[:, None]
    return x, y


def test_build_is_deterministic_and_fits():
    x, y = step_data()
    a = RBFNetwork.build(x, y, out_lo=[-0.5], out_hi=[0.5], epochs=100, seed=3)
    b = RBFNetwork.build(x, y, out_lo=[-0.5], out_hi=[0.5], epochs=100, seed=3)
    for k, v in a.to_tensors().items():
        assert torch.equal(v, b.to_tensors()[k]), k
    with torch.no_grad():
        err = (a(x) - torch.as_tensor(y)).abs()
    assert err.mean().item() < 0.05


def test_build_units_come_from_data():
    x = np.linspace(0, 3, 60)[:, None]
    const = RBFNetwork.build(x, np.full((60, 1), 0.4), epochs=0)
    assert const.n_units == 1  # one value needs one unit
    _, y = step_data()
    two = RBFNetwork.build(x, y, epochs=0)
    wavy = RBFNetwork.build(x, np.sin(4 * x), epochs=0)
    assert 1 < two.n_units < wavy.n_units <= 60


@settings(max_examples=20, deadline=None)
@given(
    hnp.arrays(np.float64, (12, 2), elements=st.floats(-2, 2)),
    hnp.arrays(np.float64, (12, 1), elements=st.floats(-1, 1)),
    st.integers(0, 5),
)
def test_built_outputs_finite_and_in_bounds(x, y, seed):
    net = RBFNetwork.build(x, y, out_lo=[-0.5], out_hi=[0.5], epochs=0, seed=seed)
    probe = np.concatenate([x, 100 * x + 1])
    with torch.no_grad():
        out = net.raw_forward(probe)  # before clipping: the normalised form alone
    # A convex combination of unit weights, each a target or an LMS step toward targets, stays
    # within the targets' range wherever the input is, however far from every centre.
    assert torch.isfinite(out).all()
    w = net.weights.detach()
    assert (out >= w.min() - 1e-12).all() and (out <= w.max() + 1e-12).all()


def test_built_units_are_local():
    # A corridor-like set: 1-D positions embedded in 6 readings, 80 samples, a changing target.
    rng = np.random.default_rng(0)
    s = np.sort(rng.uniform(0, 4, 80))
    x = np.stack([s, 4 - s, 1 + 0 * s, 0.5 * s, 2 + np.sin(s), np.cos(s)], axis=1)
    y = np.where(s < 2, 0.2, -0.1)[:, None] + 0.05 * np.sin(3 * s)[:, None]
    net = RBFNetwork.build(x, y, epochs=50, overlap=0.5, seed=1)
    c = net.centers.detach().numpy()
    sigma = net.widths.detach().numpy()
    d = np.linalg.norm(c[:, None] - c[None], axis=-1)
    np.fill_diagonal(d, np.inf)
    # Every unit gives its nearest other centre exactly the overlap (the paper's width rule).
    np.testing.assert_allclose(np.exp(-(d.min(axis=1) ** 2) / sigma**2), 0.5, rtol=1e-9)
    # A state 1 m past the end of the corridor is new: every activation is small.
    far = x[-1] + np.array([1.0, -1.0, 0, 0.5, 0, 0])
    with torch.no_grad():
        assert net.activations(far).max().item() < 0.1
    # Gradient descent trained the weights only: centres are samples, widths the rule's.
    assert all(np.isclose(x, ci).all(axis=1).any() for ci in c)


def test_build_rejects_bad_data():
    with pytest.raises(ValueError, match="inputs"):
        RBFNetwork.build(np.zeros((0, 2)), np.zeros((0, 1)))
    with pytest.raises(ValueError, match="targets"):
        RBFNetwork.build(np.zeros((3, 2)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="finite"):
        RBFNetwork.build(np.full((3, 2), np.nan), np.zeros((3, 1)))
