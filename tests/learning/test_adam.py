"""The learner's Adam: `torch.optim.Adam`'s weights bit for bit, without importing torch's
compiler."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import torch

from priamos.learning.adam import Adam
from priamos.learning.rbf import RBFNetwork


def _descend(net: RBFNetwork, x, y, s, epochs: int, opt) -> None:
    """`RBFNetwork._descend`'s loop with the given optimiser."""
    with torch.no_grad():
        g = torch.softmax(net.log_activations(x), dim=1)
    for _ in range(epochs):
        opt.zero_grad()
        loss = (((g @ net.weights - y) / s) ** 2).mean()
        loss.backward()
        opt.step()


def test_the_same_weights_as_torchs_adam():
    rng = np.random.default_rng(3)
    x = torch.as_tensor(rng.normal(size=(300, 6)))
    y = torch.as_tensor(rng.normal(size=(300, 3)))
    s = torch.as_tensor([0.5, 1.0, 2.0], dtype=torch.float64)
    centers, widths = rng.normal(size=(40, 6)), rng.uniform(0.5, 2.0, 40)
    weights = rng.normal(size=(40, 3))
    for lr in (0.01, 0.3):
        ours, theirs = (RBFNetwork(centers, widths, weights) for _ in range(2))
        _descend(ours, x, y, s, 150, Adam(ours.weights, lr=lr))
        _descend(theirs, x, y, s, 150, torch.optim.Adam([theirs.weights], lr=lr))
        assert ours.weights.detach().numpy().tobytes() == theirs.weights.detach().numpy().tobytes()
        assert not torch.equal(ours.weights, torch.as_tensor(weights))  # it did descend


def test_a_step_without_a_gradient_changes_nothing():
    w = torch.nn.Parameter(torch.ones(3, dtype=torch.float64))
    opt = Adam(w, lr=0.1)
    opt.step()
    assert torch.equal(w.detach(), torch.ones(3, dtype=torch.float64)) and opt.steps == 0


def test_learning_imports_no_compiler():
    # A fresh process: building a network (with its descent) leaves torch._dynamo unloaded.
    code = textwrap.dedent(
        """
        import sys
        import numpy as np
        from priamos.learning.rbf import RBFNetwork
        x = np.random.default_rng(0).normal(size=(50, 4))
        RBFNetwork.build(x, x[:, :2], epochs=20)
        print("torch._dynamo" in sys.modules)
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
