"""Radial-basis-function networks (paper, Sections 5 and 6) in torch.

Units are Gaussians phi_i(x) = exp(-||x - c_i||^2 / sigma_i^2): the form for which the paper's
insertion width sigma = ||x - x_k|| / sqrt(-ln delta) gives the nearest existing centre exactly the
activation delta. `activations(x)` exposes the phi_i, which is how the skill knows whether it has
seen a situation before (Section 6, the novelty test phi_i(x) < r_min for every i).

Output form: NORMALISED, f(x) = sum_i phi_i(x) w_i / sum_j phi_j(x). Why:
- f(x) is a convex combination of the unit weights, so the output stays inside the range of the
  demonstrated actions (or rewards) wherever x is; clipping to the bounds is only a safeguard.
- Far from every centre a plain network decays to zero (the robot would stop dead where it knows
  least); the normalised one continues the nearest unit's action, which is also what the paper's
  refinement does when it clones the nearest unit's action into a new unit.
- It is computed as softmax(-||x - c||^2 / sigma^2) @ W, which stays finite even where every
  phi_i underflows to 0.
Novelty is judged on the raw phi_i, not on the normalised weights.

Construction (`build`): the paper uses the clustering algorithm of its reference [3], which we
could not obtain. We use a resource-allocating construction (Platt 1991): samples are presented
once in a seeded order; a new unit is placed at x when x is far from every centre (distance >
`dist_tol`) AND the network's current error there is large (> `err_tol` of the output range),
with the insertion width of Section 6; otherwise the weights take a least-mean-squares step. The
number of units therefore comes from the data: many where the demonstrated actions change, few
where they repeat, and few for a critic whose targets take two values.

Locality. Section 6 finds new situations by "every activation below r_min", which works only if a
unit answers to the states near its centre and not to the whole corridor. Two things would break
that: units placed early in the construction take their width from the few centres that existed
then (the second unit of a corridor may get a width of metres), and gradient descent on the widths
widens units to smooth the fit. So, once every unit is placed, each width is set by the paper's
own insertion rule applied to the finished network (unit i gives its nearest other centre exactly
the activation `overlap`), and the gradient descent that follows trains the output weights only;
centres and widths stay where the construction put them. Everything is float64 and seeded, hence
deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import nn

from priamos.learning.adam import Adam

ArrayLike = np.ndarray | torch.Tensor | Sequence[float] | Sequence[Sequence[float]]


def _median_nn_distance(x: np.ndarray) -> float:
    """Median distance from each sample to its nearest other sample (0 when all coincide)."""
    if x.shape[0] < 2:
        return 0.0
    # A k-d tree, not an (N, N, n) difference array: memory stays linear in the samples.
    distances, _ = cKDTree(x).query(x, k=2)
    return float(np.median(distances[:, 1]))


class RBFNetwork(nn.Module):
    """A normalised Gaussian RBF network R^n -> R^m, batched, float64 by default."""

    def __init__(
        self,
        centers: ArrayLike,
        widths: ArrayLike,
        weights: ArrayLike,
        out_lo: ArrayLike | None = None,
        out_hi: ArrayLike | None = None,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__()
        c = torch.as_tensor(np.asarray(centers, dtype=np.float64), dtype=dtype)
        s = torch.as_tensor(np.asarray(widths, dtype=np.float64), dtype=dtype).reshape(-1)
        w = torch.as_tensor(np.asarray(weights, dtype=np.float64), dtype=dtype)
        if c.ndim != 2:
            raise ValueError(f"centers: expected shape (units, inputs), got {tuple(c.shape)}")
        if w.ndim != 2 or w.shape[0] != c.shape[0]:
            raise ValueError(
                f"weights: expected shape ({c.shape[0]}, outputs), got {tuple(w.shape)}"
            )
        if s.shape != (c.shape[0],):
            raise ValueError(f"widths: expected {c.shape[0]} widths, got {tuple(s.shape)}")
        if not (torch.isfinite(c).all() and torch.isfinite(w).all() and torch.isfinite(s).all()):
            raise ValueError("centers, widths, weights: expected finite values")
        if (s <= 0).any():
            raise ValueError(f"widths: expected positive widths, got minimum {float(s.min())}")
        m = w.shape[1]
        lo = (
            torch.full((m,), -math.inf, dtype=dtype)
            if out_lo is None
            else torch.as_tensor(np.asarray(out_lo, dtype=np.float64).reshape(-1), dtype=dtype)
        )
        hi = (
            torch.full((m,), math.inf, dtype=dtype)
            if out_hi is None
            else torch.as_tensor(np.asarray(out_hi, dtype=np.float64).reshape(-1), dtype=dtype)
        )
        if lo.shape != (m,) or hi.shape != (m,) or (lo > hi).any() or lo.isnan().any():
            raise ValueError(f"out_lo, out_hi: expected {m} bounds each with lo <= hi")
        self.centers = nn.Parameter(c.clone())
        self.widths = nn.Parameter(s.clone())
        self.weights = nn.Parameter(w.clone())
        self.register_buffer("out_lo", lo.clone())
        self.register_buffer("out_hi", hi.clone())

    # ---------------------------------------------------------------------------------------
    @property
    def n_units(self) -> int:
        return int(self.centers.shape[0])

    @property
    def n_inputs(self) -> int:
        return int(self.centers.shape[1])

    @property
    def n_outputs(self) -> int:
        return int(self.weights.shape[1])

    def extra_repr(self) -> str:
        return f"units={self.n_units}, inputs={self.n_inputs}, outputs={self.n_outputs}"

    def _input(self, x: ArrayLike) -> torch.Tensor:
        centers = self.centers
        if (
            type(x) is np.ndarray
            and x.dtype == np.float64
            and centers.dtype == torch.float64
            and x.shape == (centers.shape[1],)
        ):
            # One state, as a skill asks every step: the same tensor as below, with the
            # finiteness checked on Python floats (a torch call costs more than the 13 checks).
            if not all(map(math.isfinite, x.tolist())):
                raise ValueError("x: expected finite inputs")
            return torch.from_numpy(x)[None]
        t = torch.as_tensor(np.asarray(x) if not isinstance(x, torch.Tensor) else x)
        t = t.to(self.centers.dtype)
        if t.ndim == 1:
            t = t[None]
        if t.ndim != 2 or t.shape[1] != self.n_inputs:
            raise ValueError(
                f"x: expected shape (batch, {self.n_inputs}) or ({self.n_inputs},), "
                f"got {tuple(torch.as_tensor(x).shape)}"
            )
        if not torch.isfinite(t).all():
            raise ValueError("x: expected finite inputs")
        return t

    def log_activations(self, x: ArrayLike, fast: bool = False) -> torch.Tensor:
        """-||x - c_i||^2 / sigma_i^2, shape (batch, units).

        `fast` expands ||x||^2 - 2 x.c + ||c||^2 into a matrix product (for training: many
        times quicker backward); the default forms the differences, exact for nearby points.
        """
        t = self._input(x)
        if fast:
            c = self.centers
            d2 = (t.pow(2).sum(1, keepdim=True) - 2.0 * t @ c.T + c.pow(2).sum(1)).clamp(min=0.0)
        else:
            d2 = (t[:, None, :] - self.centers[None, :, :]).pow(2).sum(-1)
        return -d2 / self.widths.pow(2)[None, :]

    def activations(self, x: ArrayLike) -> torch.Tensor:
        """phi_i(x) = exp(-||x - c_i||^2 / sigma_i^2), shape (batch, units)."""
        return self.log_activations(x).exp()

    def raw_forward(self, x: ArrayLike, fast: bool = False) -> torch.Tensor:
        """The normalised output before clipping (what gradient descent trains)."""
        if self.n_units == 0:
            raise ValueError("RBFNetwork has no units; insert one or build it from data")
        g = torch.softmax(self.log_activations(x, fast), dim=1)
        return g @ self.weights

    def forward(self, x: ArrayLike) -> torch.Tensor:
        """Output for x (batch, inputs) or (inputs,), clipped to [out_lo, out_hi]: (batch, m)."""
        return torch.clamp(self.raw_forward(x), self.out_lo, self.out_hi)

    # --- one state, in numpy: what a skill asks every control step. A torch call costs a few
    # microseconds whatever its size, and a forward is a dozen of them on a few hundred units:
    # a skill's action, activations and evaluation of one state cost 87 us in numpy against
    # 139 us through torch (`priamos bench`, skill_step_over_physics). The arithmetic is the
    # same, in float64, but the sums may add in another order than torch's: the last bit can
    # differ.
    def _one_state(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.n_inputs,):
            raise ValueError(f"x: expected one state of shape ({self.n_inputs},), got {x.shape}")
        if not all(map(math.isfinite, x.tolist())):
            raise ValueError("x: expected finite inputs")
        if self.n_units == 0:
            raise ValueError("RBFNetwork has no units; insert one or build it from data")
        return x

    def log_activations_one(self, x: np.ndarray) -> np.ndarray:
        """`log_activations` of one state (n,), as numpy: shape (units,)."""
        x = self._one_state(x)
        d = x - self.centers.detach().numpy()
        w = self.widths.detach().numpy()
        return -np.einsum("ij,ij->i", d, d) / (w * w)

    def activations_one(self, x: np.ndarray) -> np.ndarray:
        """`activations` of one state (n,), as numpy: shape (units,)."""
        return np.exp(self.log_activations_one(x))

    def forward_one(self, x: np.ndarray) -> np.ndarray:
        """`forward` of one state (n,), as numpy: shape (outputs,), clipped to the bounds."""
        a = self.log_activations_one(x)
        g = np.exp(a - a.max())  # softmax, as torch forms it: shifted by the maximum
        g /= g.sum()
        out = g @ self.weights.detach().numpy()
        # minimum(maximum()) is np.clip's result at a third of its cost on three values
        return np.minimum(np.maximum(out, self.out_lo.numpy()), self.out_hi.numpy())

    def is_novel(self, x: ArrayLike, r_min: float) -> torch.Tensor:
        """True where every activation is below r_min (Section 6), shape (batch,)."""
        a = self.activations(x)
        if self.n_units == 0:
            return torch.ones(a.shape[0], dtype=torch.bool)
        return (a < r_min).all(dim=1)

    @torch.no_grad()
    def insert(
        self, x: ArrayLike, output: ArrayLike, delta: float, width: float | None = None
    ) -> int:
        """Add a unit at x with weight `output` and return its index (Section 6).

        The width is sigma = ||x - x_k|| / sqrt(-ln delta), k the nearest unit, so the new
        Gaussian has exactly activation delta at the nearest existing centre. `width` is used
        only for the first unit of an empty network.
        """
        if not (0.0 < float(delta) < 1.0):
            raise ValueError(f"delta: expected 0 < delta < 1, got {delta!r}")
        t = self._input(x)
        if t.shape[0] != 1:
            raise ValueError(f"x: expected one input vector, got a batch of {t.shape[0]}")
        out = torch.as_tensor(np.asarray(output, dtype=np.float64), dtype=self.weights.dtype)
        out = out.reshape(-1)
        if out.shape != (self.n_outputs,) or not torch.isfinite(out).all():
            raise ValueError(
                f"output: expected {self.n_outputs} finite values, got {tuple(out.shape)}"
            )
        if self.n_units == 0:
            if width is None or not width > 0:
                raise ValueError(
                    "width: an empty network needs a positive width for its first unit"
                )
            sigma = torch.tensor([float(width)], dtype=self.widths.dtype)
        else:
            dist = (self.centers - t).pow(2).sum(-1).sqrt()
            d_k = dist.min()
            if not d_k > 0:
                raise ValueError(
                    "x: coincides with an existing centre; a new unit would have zero width"
                )
            sigma = (d_k / math.sqrt(-math.log(delta))).reshape(1)
        self.centers = nn.Parameter(torch.cat([self.centers.detach(), t]))
        self.widths = nn.Parameter(torch.cat([self.widths.detach(), sigma]))
        self.weights = nn.Parameter(torch.cat([self.weights.detach(), out[None]]))
        return self.n_units - 1

    # ---------------------------------------------------------------------------------------
    def to_tensors(self) -> dict[str, torch.Tensor]:
        """The network as named, contiguous tensors (for safetensors)."""
        return {
            "centers": self.centers.detach().clone().contiguous(),
            "widths": self.widths.detach().clone().contiguous(),
            "weights": self.weights.detach().clone().contiguous(),
            "out_lo": self.out_lo.clone().contiguous(),
            "out_hi": self.out_hi.clone().contiguous(),
        }

    @classmethod
    def from_tensors(cls, tensors: dict[str, torch.Tensor]) -> RBFNetwork:
        """Inverse of `to_tensors`; bit-identical parameters."""
        net = cls(
            tensors["centers"].numpy(),
            tensors["widths"].numpy(),
            tensors["weights"].numpy(),
            tensors["out_lo"].numpy(),
            tensors["out_hi"].numpy(),
            dtype=tensors["centers"].dtype,
        )
        return net

    # ---------------------------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        inputs: ArrayLike,
        targets: ArrayLike,
        *,
        out_lo: ArrayLike | None = None,
        out_hi: ArrayLike | None = None,
        dist_tol: float | None = None,
        err_tol: float = 0.1,
        overlap: float = 0.5,
        lms_rate: float = 0.5,
        epochs: int = 200,
        lr: float = 0.01,
        seed: int = 0,
    ) -> RBFNetwork:
        """Build a network from (inputs (N, n), targets (N, m)) by resource allocation + descent.

        dist_tol: an input farther than this from every centre may get a unit (default: the
        median nearest-neighbour distance of the inputs). err_tol: ... and does when the error
        max_j |y_j - f_j(x)| / range_j exceeds it (range_j: the output bounds, else the target
        range). overlap: the delta of the insertion width, and of the final widths (each unit
        gives its nearest other centre the activation `overlap`). lms_rate: step of the weight
        update for samples that get no unit. epochs, lr: full-batch Adam on the output weights
        afterwards (0 epochs skips it). seed: the presentation order.
        """
        X = np.asarray(
            inputs.detach() if isinstance(inputs, torch.Tensor) else inputs, dtype=np.float64
        )
        Y = np.asarray(
            targets.detach() if isinstance(targets, torch.Tensor) else targets, dtype=np.float64
        )
        if X.ndim != 2 or X.shape[0] == 0 or X.shape[1] == 0:
            raise ValueError(f"inputs: expected a non-empty (samples, inputs) array, got {X.shape}")
        if Y.ndim == 1:
            Y = Y[:, None]
        if Y.ndim != 2 or Y.shape[0] != X.shape[0] or Y.shape[1] == 0:
            raise ValueError(f"targets: expected shape ({X.shape[0]}, outputs), got {Y.shape}")
        if not (np.isfinite(X).all() and np.isfinite(Y).all()):
            raise ValueError("inputs, targets: expected finite values")
        for name, v in (("err_tol", err_tol), ("lms_rate", lms_rate), ("lr", lr)):
            if not v >= 0:
                raise ValueError(f"{name}: expected >= 0, got {v!r}")
        if not 0.0 < overlap < 1.0:
            raise ValueError(f"overlap: expected 0 < overlap < 1, got {overlap!r}")
        if not isinstance(epochs, int) or epochs < 0:
            raise ValueError(f"epochs: expected an integer >= 0, got {epochs!r}")
        m = Y.shape[1]
        lo = np.full(m, -np.inf) if out_lo is None else np.asarray(out_lo, np.float64).reshape(-1)
        hi = np.full(m, np.inf) if out_hi is None else np.asarray(out_hi, np.float64).reshape(-1)
        if lo.shape != (m,) or hi.shape != (m,):
            raise ValueError(f"out_lo, out_hi: expected {m} bounds each")
        scale = hi - lo
        data_range = Y.max(axis=0) - Y.min(axis=0)
        scale = np.where(np.isfinite(scale) & (scale > 0), scale, data_range)
        scale = np.where(scale > 0, scale, 1.0)  # a constant target: measure errors in its units
        nn_dist = _median_nn_distance(X)
        tol = nn_dist if dist_tol is None else float(dist_tol)
        if not tol >= 0:
            raise ValueError(f"dist_tol: expected >= 0, got {dist_tol!r}")
        # Inputs closer than rounding noise are one point; a unit between them would get a width
        # whose cube underflows in the gradient.
        tol = max(tol, 1e-9 * (1.0 + float(np.abs(X).max())))
        # The first unit has no neighbour to take its width from: make it cover a typical gap.
        first_width = max(nn_dist, tol, 1e-3 * (np.linalg.norm(X.std(axis=0)) + 1.0))
        first_width /= math.sqrt(-math.log(overlap))

        rng = np.random.default_rng(seed)
        order = rng.permutation(X.shape[0])
        C = [X[order[0]]]
        S = [first_width]
        W = [Y[order[0]].copy()]
        for idx in order[1:]:
            x, y = X[idx], Y[idx]
            Ca = np.asarray(C)
            d2 = ((Ca - x) ** 2).sum(axis=1)
            logits = -d2 / np.asarray(S) ** 2
            g = np.exp(logits - logits.max())
            g /= g.sum()
            err = y - g @ np.asarray(W)
            d_min = math.sqrt(float(d2.min()))
            if d_min > tol and d_min > 0 and np.max(np.abs(err) / scale) > err_tol:
                C.append(x.copy())
                S.append(d_min / math.sqrt(-math.log(overlap)))
                W.append(y.copy())
            else:
                for i in np.flatnonzero(g > 1e-12):
                    W[i] = W[i] + lms_rate * g[i] * err
        C_arr = np.asarray(C)
        if len(C) > 1:
            # The paper's insertion width over the finished network: local units (see above).
            d_nn, _ = cKDTree(C_arr).query(C_arr, k=2)
            S = d_nn[:, 1] / math.sqrt(-math.log(overlap))
        net = cls(C_arr, np.asarray(S), np.asarray(W), lo, hi)
        if epochs > 0 and lr > 0:
            net._descend(X, Y, scale, epochs, lr)
        return net

    def _descend(
        self, X: np.ndarray, Y: np.ndarray, scale: np.ndarray, epochs: int, lr: float
    ) -> None:
        """Full-batch gradient descent (Adam) of the scaled squared error on the output weights.

        Centres and widths keep the construction's values so that the units stay local.
        """
        x = torch.as_tensor(X, dtype=self.centers.dtype)
        y = torch.as_tensor(Y, dtype=self.centers.dtype)
        s = torch.as_tensor(scale, dtype=self.centers.dtype)
        # torch.optim.Adam's arithmetic, without the compiler it imports (priamos.learning.adam).
        opt = Adam(self.weights, lr=lr)
        # Far units' softmax weights are subnormal numbers, which make CPU arithmetic crawl;
        # flushing them to zero changes nothing that matters and is restored afterwards.
        flushed = torch.set_flush_denormal(True)
        # These tensors are small: threads only contend (5x slower on a busy 2-core machine),
        # and one thread makes the sums' order, hence the result, independent of the machine.
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            # Centres and widths are fixed, so the normalised activations are computed once.
            with torch.no_grad():
                g = torch.softmax(self.log_activations(x), dim=1)
            for _ in range(epochs):
                opt.zero_grad()
                loss = (((g @ self.weights - y) / s) ** 2).mean()
                loss.backward()
                opt.step()
        finally:
            torch.set_num_threads(threads)
            if flushed:
                torch.set_flush_denormal(False)
        if not all(torch.isfinite(p).all() for p in self.parameters()):
            raise FloatingPointError("RBF training produced non-finite parameters")
