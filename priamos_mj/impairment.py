"""Find the sonar sensors impaired by the operator walking beside the robot, from readings alone.

The operator follows the robot at a roughly fixed body-frame offset (about 0.5-1.2 m), so the
sensors facing them read a short, nearly constant distance through most of a demonstration,
while the robot moves past walls: the other sensors' readings change, or drop out to MAX_RANGE
on specular walls. The detector scores that, per sensor j and demonstration k:

1. ``m[k, j]``: the median of the echoes (readings below MAX_RANGE; echoes in the blind zone
   under 0.15 m count too, since an operator that close impairs the sensor just as well);
2. ``stability[k, j]``: the fraction of ALL samples with an echo within ``band`` metres of
   ``m[k, j]`` (drop-outs count against it: that separates a wall seen at a steady distance
   now and then from a person, who echoes from any angle);
3. a strong hit when ``m <= max_distance`` and ``stability >= min_fraction``.

Only demonstrations that carry evidence are judged: at least ``min_samples`` samples, and at
least ``min_changing`` sensors whose readings change (fewer than half of the samples within
``band`` of that sensor's overall median), because when the robot hardly moves every wall
looks like a person walking along.

Across demonstrations, a sensor is impaired when it hits in at least ``min_demo_fraction`` of
the judged demonstrations with per-demonstration medians within ``consistency`` metres of
their common median: the operator keeps the same offset in every demonstration, while walls
seen from randomised start poses do not. A person is wider than one sensor's 15 degrees, so
the sensors beside an impaired one, which see the operator only part of the time (beam edges,
lag while turning), are added when they pass the weaker ``neighbour_fraction`` threshold (one
step of growth, so the set cannot creep round the robot along a wall).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

NUM_SENSORS = 24
VALID_MIN = 0.15  # the paper's valid(): 0.15 <= y < 5.0
MAX_RANGE = 5.0


@dataclass(frozen=True)
class ImpairmentEvidence:
    """Per-sensor statistics behind a detection, for reports and debugging."""

    median: np.ndarray  # (K, 24) median echo per demonstration, NaN if no echo at all
    stability: np.ndarray  # (K, 24) fraction of samples within the band around the median
    changing: np.ndarray  # (K,) number of sensors whose readings change
    usable: np.ndarray  # (K,) bool, demonstrations judged (long enough, robot moving)
    hit_fraction: np.ndarray  # (24,) fraction of usable demos with a consistent strong hit
    weak_fraction: np.ndarray  # (24,) same with the neighbour threshold
    impaired: list[int]


def _as_readings(readings_list: Sequence[np.ndarray] | np.ndarray) -> list[np.ndarray]:
    if isinstance(readings_list, np.ndarray) and readings_list.ndim == 2:
        raise ValueError(
            "readings_list: expected a list of (T, 24) arrays, one per demonstration; got a "
            f"single array of shape {readings_list.shape} (wrap it in a list)"
        )
    if isinstance(readings_list, str | bytes) or not isinstance(
        readings_list, Sequence | np.ndarray
    ):
        raise ValueError(
            f"readings_list: expected a list of (T, 24) arrays, got {type(readings_list).__name__}"
        )
    if len(readings_list) == 0:
        raise ValueError("readings_list: expected at least one demonstration, got an empty list")
    out = []
    for k, r in enumerate(readings_list):
        try:
            arr = np.asarray(r, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"readings_list[{k}]: expected a (T, 24) float array: {exc}") from None
        if arr.ndim != 2 or arr.shape[1] != NUM_SENSORS or arr.shape[0] < 1:
            raise ValueError(
                f"readings_list[{k}]: expected shape (T, 24) with T >= 1, got {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            t, j = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(
                f"readings_list[{k}]: expected finite readings; "
                f"sample {t}, sensor {j} is {arr[t, j]}"
            )
        if np.any(arr < 0):
            raise ValueError(f"readings_list[{k}]: expected readings >= 0 m, min is {arr.min()}")
        out.append(arr)
    return out


def _consistent_fraction(
    hits: np.ndarray, median: np.ndarray, tol: float, n_usable: int
) -> np.ndarray:
    """Per sensor: fraction of usable demos that hit with a median near the hits' common median."""
    frac = np.zeros(NUM_SENSORS)
    for j in range(NUM_SENSORS):
        h = hits[:, j]
        if not h.any():
            continue
        ref = np.median(median[h, j])
        frac[j] = np.count_nonzero(h & (np.abs(median[:, j] - ref) <= tol)) / n_usable
    return frac


def impairment_evidence(
    readings_list: Sequence[np.ndarray] | np.ndarray,
    *,
    band: float = 0.15,
    max_distance: float = 1.5,
    min_fraction: float = 0.6,
    min_changing: int = 4,
    neighbour_fraction: float = 0.35,
    min_demo_fraction: float = 0.5,
    consistency: float = 0.3,
    min_samples: int = 10,
) -> ImpairmentEvidence:
    """Compute the detector's statistics (see the module docstring for the settings)."""
    readings = _as_readings(readings_list)
    for name, v, lo, hi in (
        ("band", band, 0.0, np.inf),
        ("max_distance", max_distance, VALID_MIN, MAX_RANGE),
        ("consistency", consistency, 0.0, np.inf),
    ):
        if not (np.isfinite(v) and lo < v <= hi):
            raise ValueError(f"{name}: expected a value in ({lo}, {hi}], got {v!r}")
    for name, v in (
        ("min_fraction", min_fraction),
        ("neighbour_fraction", neighbour_fraction),
        ("min_demo_fraction", min_demo_fraction),
    ):
        if not 0.0 < v <= 1.0:
            raise ValueError(f"{name}: expected a fraction in (0, 1], got {v!r}")
    for name, v, lo in (("min_samples", min_samples, 1), ("min_changing", min_changing, 0)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
            raise ValueError(f"{name}: expected an int >= {lo}, got {v!r}")

    K = len(readings)
    median = np.full((K, NUM_SENSORS), np.nan)
    stability = np.zeros((K, NUM_SENSORS))
    changing = np.zeros(K, dtype=int)
    for k, y in enumerate(readings):
        T = y.shape[0]
        echo = y < MAX_RANGE
        overall = np.median(y, axis=0)  # drop-outs included: a sensor that keeps losing echoes
        changing[k] = np.count_nonzero(np.mean(np.abs(y - overall) <= band, axis=0) < 0.5)
        for j in range(NUM_SENSORS):
            v = y[echo[:, j], j]
            if v.size:
                median[k, j] = np.median(v)
                stability[k, j] = np.count_nonzero(np.abs(v - median[k, j]) <= band) / T
    lengths = np.array([y.shape[0] for y in readings])
    usable = (lengths >= min_samples) & (changing >= min_changing)
    n_usable = int(usable.sum())
    if n_usable == 0:
        raise ValueError(
            f"readings_list: no demonstration to judge: each needs at least min_samples="
            f"{min_samples} samples (lengths {lengths.tolist()}) and at least min_changing="
            f"{min_changing} sensors whose readings change as the robot moves (counts "
            f"{changing.tolist()}); too little evidence to detect the operator"
        )

    with np.errstate(invalid="ignore"):  # NaN medians (never an echo) compare False, as wanted
        short = usable[:, None] & (median <= max_distance)
    strong_hits = short & (stability >= min_fraction)
    weak_hits = short & (stability >= neighbour_fraction)
    hit_fraction = _consistent_fraction(strong_hits, median, consistency, n_usable)
    weak_fraction = _consistent_fraction(weak_hits, median, consistency, n_usable)

    strong = {j for j in range(NUM_SENSORS) if hit_fraction[j] >= min_demo_fraction}
    grown = {
        n
        for j in strong
        for n in ((j - 1) % NUM_SENSORS, (j + 1) % NUM_SENSORS)
        if weak_fraction[n] >= min_demo_fraction
    }
    return ImpairmentEvidence(
        median=median,
        stability=stability,
        changing=changing,
        usable=usable,
        hit_fraction=hit_fraction,
        weak_fraction=weak_fraction,
        impaired=sorted(strong | grown),
    )


def detect_impaired_sensors(
    readings_list: Sequence[np.ndarray] | np.ndarray,
    *,
    band: float = 0.15,
    max_distance: float = 1.5,
    min_fraction: float = 0.6,
    min_changing: int = 4,
    neighbour_fraction: float = 0.35,
    min_demo_fraction: float = 0.5,
    consistency: float = 0.3,
    min_samples: int = 10,
) -> list[int]:
    """Sorted indices (0..23) of the sensors the operator impaired in `readings_list`.

    `readings_list` holds one (T, 24) array of post-processed readings (metres) per
    demonstration. Raises ValueError on bad input, or when no demonstration carries evidence
    (too short, or the robot hardly moved): an empty result would then wrongly claim that
    every sensor may be used.
    """
    return impairment_evidence(
        readings_list,
        band=band,
        max_distance=max_distance,
        min_fraction=min_fraction,
        min_changing=min_changing,
        neighbour_fraction=neighbour_fraction,
        min_demo_fraction=min_demo_fraction,
        consistency=consistency,
        min_samples=min_samples,
    ).impaired


def _index_set(name: str, values: Iterable[int]) -> set[int]:
    try:
        items = list(values)
        out = {int(v) for v in items}
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected sensor indices 0..23, got {values!r}") from None
    if any(float(v) != int(v) for v in items) or any(not 0 <= v < NUM_SENSORS for v in out):
        raise ValueError(f"{name}: expected sensor indices 0..23, got {sorted(items)}")
    return out


def agreement(detected: Iterable[int], truth: Iterable[int]) -> dict[str, float]:
    """Precision, recall and Jaccard index of `detected` against the ground-truth `truth`.

    Empty sets count as perfect where nothing could go wrong: precision is 1 with no
    detections (no false claim), recall is 1 with no truth, Jaccard is 1 when both are empty.
    """
    d = _index_set("detected", detected)
    t = _index_set("truth", truth)
    tp = len(d & t)
    union = len(d | t)
    return {
        "precision": tp / len(d) if d else 1.0,
        "recall": tp / len(t) if t else 1.0,
        "jaccard": tp / union if union else 1.0,
    }
