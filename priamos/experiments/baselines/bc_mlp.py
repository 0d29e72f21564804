"""Behaviour cloning with a small MLP: the baseline the paper argues against.

It learns from exactly what C_S learns from (`priamos.learning.pipeline.training_set`): the states
x(t) = y(t-d) over the selected sensors and the preprocessed actions on the relevant
components. Nothing else of the skill is used by the network; termination is given to it from
outside (the skill's t_S, in `priamos.experiments.comparison.methods`), because an action regressor
has
no notion of being done. Inputs are standardised with the training set's mean and spread,
targets scaled to [-1, 1] by the action bounds, so that one learning rate suits every task; the
output is clipped to the bounds when acting, as C_S's is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn


@dataclass(frozen=True)
class MLPConfig:
    """Settings of the MLP and of its full-batch training (Adam on the mean squared error)."""

    hidden: tuple[int, ...] = (64, 64)
    epochs: int = 400
    lr: float = 3e-3
    weight_decay: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in self.hidden
        ):
            raise ValueError(f"hidden: expected layer sizes >= 1, got {self.hidden!r}")
        if isinstance(self.epochs, bool) or not isinstance(self.epochs, int) or self.epochs < 0:
            raise ValueError(f"epochs: expected an integer >= 0, got {self.epochs!r}")
        for name in ("lr", "weight_decay"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: expected a finite value >= 0, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed: expected an integer, got {self.seed!r}")


class BCPolicy:
    """An MLP from states to the relevant action components; `build`, `train`, `act`.

    `actions` are the relevant components (indices into the full action of `n_actions`),
    `action_lo` / `action_hi` the full-size bounds (as in a `TrainingSet`).
    """

    def __init__(
        self,
        n_inputs: int,
        actions: Sequence[int],
        n_actions: int,
        action_lo: Sequence[float] | np.ndarray,
        action_hi: Sequence[float] | np.ndarray,
        config: MLPConfig | None = None,
    ) -> None:
        self.config = config or MLPConfig()
        self.n_inputs = int(n_inputs)
        self.actions = [int(i) for i in actions]
        self.n_actions = int(n_actions)
        self.action_lo = np.asarray(action_lo, dtype=np.float64).reshape(-1)
        self.action_hi = np.asarray(action_hi, dtype=np.float64).reshape(-1)
        if self.n_inputs < 1 or not self.actions:
            raise ValueError(
                f"expected at least one input and one action, got {n_inputs} and {actions!r}"
            )
        if self.action_lo.shape != (self.n_actions,) or self.action_hi.shape != (self.n_actions,):
            raise ValueError(f"action_lo, action_hi: expected {self.n_actions} bounds each")
        lo, hi = self.action_lo[self.actions], self.action_hi[self.actions]
        self._mid = torch.as_tensor((lo + hi) / 2)
        self._half = torch.as_tensor(np.maximum((hi - lo) / 2, 1e-9))
        self._mean = torch.zeros(self.n_inputs, dtype=torch.float64)
        self._std = torch.ones(self.n_inputs, dtype=torch.float64)
        self.net: nn.Module | None = None
        self.samples = 0

    def build(self) -> BCPolicy:
        """A fresh network, its weights drawn from the config's seed alone."""
        gen = torch.Generator().manual_seed(self.config.seed)
        layers: list[nn.Module] = []
        width = self.n_inputs
        for h in self.config.hidden:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        layers.append(nn.Linear(width, len(self.actions)))
        net = nn.Sequential(*layers).double()
        with torch.no_grad():
            for layer in net:  # PyTorch's default range, drawn from our generator
                if isinstance(layer, nn.Linear):
                    bound = 1.0 / math.sqrt(layer.in_features)
                    layer.weight.uniform_(-bound, bound, generator=gen)
                    layer.bias.uniform_(-bound, bound, generator=gen)
        self.net = net
        return self

    def train(self, states: np.ndarray, targets: np.ndarray) -> list[float]:
        """Fit states (N, n_inputs) to targets (N, |U|) from a fresh build; returns the losses."""
        X = np.asarray(states, dtype=np.float64)
        Y = np.asarray(targets, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_inputs or X.shape[0] == 0:
            raise ValueError(f"states: expected shape (N >= 1, {self.n_inputs}), got {X.shape}")
        if Y.shape != (X.shape[0], len(self.actions)):
            raise ValueError(
                f"targets: expected shape ({X.shape[0]}, {len(self.actions)}), got {Y.shape}"
            )
        if not (np.isfinite(X).all() and np.isfinite(Y).all()):
            raise ValueError("states, targets: expected finite values")
        self.build()
        assert self.net is not None
        Xt = torch.as_tensor(X)
        self._mean = Xt.mean(dim=0)
        self._std = Xt.std(dim=0, unbiased=False).clamp_min(1e-3)
        Xn = (Xt - self._mean) / self._std
        Yn = (torch.as_tensor(Y) - self._mid) / self._half
        opt = torch.optim.Adam(
            self.net.parameters(), lr=self.config.lr, weight_decay=self.config.weight_decay
        )
        losses = []
        for _ in range(self.config.epochs):
            opt.zero_grad()
            loss = torch.mean((self.net(Xn) - Yn) ** 2)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        self.samples = int(X.shape[0])
        return losses

    @torch.no_grad()
    def predict(self, states: np.ndarray) -> np.ndarray:
        """The relevant components for states (N, n_inputs), unclipped, shape (N, |U|)."""
        if self.net is None:
            raise RuntimeError("the policy is not built: call build() or train() first")
        X = torch.as_tensor(np.asarray(states, dtype=np.float64).reshape(-1, self.n_inputs))
        out = self.net((X - self._mean) / self._std) * self._half + self._mid
        return out.numpy()

    def act(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """The full-size action for state x: irrelevant components zero, clipped to the bounds."""
        u = np.zeros(self.n_actions)
        u[self.actions] = self.predict(np.asarray(x, dtype=np.float64))[0]
        return np.clip(u, self.action_lo, self.action_hi)
