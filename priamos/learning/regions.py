"""Region lists (paper, Section 5, Figure 5): ordered, labelled hyperintervals for t_S and e_S."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

GOAL = "goal"
ERROR = "error"


class RegionList:
    """An ordered list of labelled hyperintervals; the first region containing x decides.

    Regions inserted later take precedence (Figure 5 draws the list "in reverse order"), so a
    refinement can carve a goal, error or unlabelled region out of an older one. A label may be
    None: an unlabelled region that excludes its volume from whatever lies under it (Section 6).
    Points outside every region get `default` (None unless told): t_S uses None (not a goal
    outside the goal cube), e_S uses "error" (all outside the encountered states is an error).
    Bounds are closed and may be +-inf for dimensions a region does not restrict.
    """

    def __init__(self, dim: int, default: str | None = None) -> None:
        if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
            raise ValueError(f"dim: expected a positive integer, got {dim!r}")
        self.dim = int(dim)
        self.default = default
        self._lo = np.empty((0, self.dim))
        self._hi = np.empty((0, self.dim))
        self._labels: list[str | None] = []  # index 0 is consulted first

    def __len__(self) -> int:
        return len(self._labels)

    def __repr__(self) -> str:
        return f"RegionList(dim={self.dim}, regions={len(self)}, labels={self._labels})"

    @property
    def lo(self) -> np.ndarray:
        """Lower bounds (regions, dim), in precedence order (first one consulted first)."""
        return self._lo.copy()

    @property
    def hi(self) -> np.ndarray:
        """Upper bounds (regions, dim), in precedence order."""
        return self._hi.copy()

    @property
    def labels(self) -> list[str | None]:
        """Labels in precedence order."""
        return list(self._labels)

    def insert(
        self, lo: Sequence[float] | np.ndarray, hi: Sequence[float] | np.ndarray, label: str | None
    ) -> int:
        """Insert a region that takes precedence over all existing ones; returns its index (0)."""
        lo_ = np.asarray(lo, dtype=np.float64).reshape(-1)
        hi_ = np.asarray(hi, dtype=np.float64).reshape(-1)
        if lo_.shape != (self.dim,) or hi_.shape != (self.dim,):
            raise ValueError(
                f"lo, hi: expected {self.dim} bounds each, got shapes {lo_.shape} and {hi_.shape}"
            )
        if np.isnan(lo_).any() or np.isnan(hi_).any():
            raise ValueError("lo, hi: expected bounds without NaN")
        if (lo_ > hi_).any():
            i = int(np.flatnonzero(lo_ > hi_)[0])
            raise ValueError(f"lo, hi: expected lo <= hi, dimension {i} has {lo_[i]} > {hi_[i]}")
        if label is not None and not isinstance(label, str):
            raise ValueError(f"label: expected a string or None, got {label!r}")
        self._lo = np.concatenate([lo_[None], self._lo])
        self._hi = np.concatenate([hi_[None], self._hi])
        self._labels.insert(0, label)
        return 0

    def replace(
        self, index: int, lo: Sequence[float] | np.ndarray, hi: Sequence[float] | np.ndarray
    ) -> None:
        """Change the bounds of region `index` (precedence order), keeping its label and place."""
        if not 0 <= index < len(self):
            raise IndexError(f"index: expected 0..{len(self) - 1}, got {index}")
        lo_ = np.asarray(lo, dtype=np.float64).reshape(-1)
        hi_ = np.asarray(hi, dtype=np.float64).reshape(-1)
        if lo_.shape != (self.dim,) or hi_.shape != (self.dim,):
            raise ValueError(f"lo, hi: expected {self.dim} bounds each")
        if np.isnan(lo_).any() or np.isnan(hi_).any() or (lo_ > hi_).any():
            raise ValueError("lo, hi: expected bounds without NaN and lo <= hi")
        self._lo[index] = lo_
        self._hi[index] = hi_

    def contains(self, x: Sequence[float] | np.ndarray) -> np.ndarray:
        """Which regions contain x, as a boolean array in precedence order."""
        x_ = np.asarray(x, dtype=np.float64).reshape(-1)
        if x_.shape != (self.dim,):
            raise ValueError(f"x: expected {self.dim} values, got shape {np.shape(x)}")
        return ((x_ >= self._lo) & (x_ <= self._hi)).all(axis=1)

    def find(self, x: Sequence[float] | np.ndarray) -> int | None:
        """Index of the first region containing x, or None."""
        hits = np.flatnonzero(self.contains(x))
        return int(hits[0]) if hits.size else None

    def classify(self, x: Sequence[float] | np.ndarray) -> str | None:
        """The label of the first region containing x, else `default`; NaN in x is never inside."""
        k = self.find(x)
        return self.default if k is None else self._labels[k]

    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict]:
        """(arrays, JSON-safe metadata) that `from_arrays` turns back into an equal list."""
        arrays = {"lo": self._lo.copy(), "hi": self._hi.copy()}
        meta = {"dim": self.dim, "default": self.default, "labels": list(self._labels)}
        return arrays, meta

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict) -> RegionList:
        """Rebuild a list from `to_arrays` output, checking that the pieces fit together."""
        out = cls(int(meta["dim"]), meta.get("default"))
        lo = np.asarray(arrays["lo"], dtype=np.float64)
        hi = np.asarray(arrays["hi"], dtype=np.float64)
        labels = list(meta["labels"])
        if lo.shape != (len(labels), out.dim) or hi.shape != lo.shape:
            raise ValueError(
                f"region list: bounds of shape {lo.shape}/{hi.shape} do not match "
                f"{len(labels)} labels over {out.dim} dimensions"
            )
        # Insert from the back so that precedence order is preserved.
        for k in range(len(labels) - 1, -1, -1):
            out.insert(lo[k], hi[k], labels[k])
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RegionList):
            return NotImplemented
        return (
            self.dim == other.dim
            and self.default == other.default
            and self._labels == other._labels
            and np.array_equal(self._lo, other._lo)
            and np.array_equal(self._hi, other._hi)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable
