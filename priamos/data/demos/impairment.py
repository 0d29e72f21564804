"""Find the sonar sensors impaired by the operator walking beside the robot, from readings alone.

The operator follows the robot at a roughly fixed body-frame offset (about 0.5-1.2 m), so the
sensors facing them read a short, nearly constant distance through most of every
demonstration, while the robot moves past walls: the other sensors' readings change, or drop
out to MAX_RANGE on specular walls. The detector pools the demonstrations and scores, per
sensor j:

1. ``m[j]``: the median of its echoes (readings below MAX_RANGE; echoes in the blind zone
   under 0.15 m count too, since an operator that close impairs the sensor just as well);
2. ``score[j]``: the fraction of ALL pooled samples with an echo within ``band`` metres of
   ``m[j]``. Drop-outs count against it (a person echoes from any angle, a smooth wall does
   not), and pooling makes it demand consistency across demonstrations: the operator keeps
   the same offset every time, while a wall passed at 0.5 m in one demonstration and 0.7 m in
   the next spreads out of the band.

A sensor is impaired when ``m[j] <= max_distance`` and ``score[j] >= min_fraction``. A person
is wider than one sensor's 15 degrees, so a sensor beside an impaired one, which sees the
operator only part of the time (beam edges, lag while turning), is added when its score
reaches the weaker ``neighbour_fraction`` (one step of growth, so the set cannot creep round
the robot along a wall).

Only demonstrations that carry evidence are pooled: at least ``min_samples`` samples, and at
least ``min_changing`` sensors whose readings change (fewer than half of the samples within
``band`` of that sensor's median reading), because when the robot hardly moves every nearby
wall looks like a person walking along.

Defaults, from the simulated corridor scenes: the operator's sensors score 0.95-1.0 and
corridor walls 0.4-0.6 with band 0.1 m (sonar noise 0.02 m); a person who jitters and lags
(the synthetic tests) scores 0.8-0.95 on the sensors facing them.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from priamos.data.readings import MAX_RANGE, NUM_SENSORS


@dataclass(frozen=True)
class DetectorSettings:
    """The detector's thresholds (see the module docstring); validated on construction."""

    band: float = 0.1  # m around a sensor's median that counts as "the same reading"
    max_distance: float = 1.5  # m: an operator walks closer than this
    min_fraction: float = 0.75
    neighbour_fraction: float = 0.65
    min_samples: int = 10
    min_changing: int = 4

    def __post_init__(self) -> None:
        if not (np.isfinite(self.band) and self.band > 0):
            raise ValueError(f"band: expected a positive number of metres, got {self.band!r}")
        if not (np.isfinite(self.max_distance) and 0 < self.max_distance < MAX_RANGE):
            raise ValueError(
                f"max_distance: expected a value in (0, {MAX_RANGE}) m, got {self.max_distance!r}"
            )
        for name in ("min_fraction", "neighbour_fraction"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(
                    f"{name}: expected a fraction in (0, 1], got {getattr(self, name)!r}"
                )
        for name, lo in (("min_samples", 1), ("min_changing", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < lo:
                raise ValueError(f"{name}: expected an int >= {lo}, got {v!r}")


@dataclass(frozen=True)
class ImpairmentEvidence:
    """Per-sensor statistics behind a detection, for reports and debugging."""

    median: np.ndarray  # (24,) pooled median echo, NaN if a sensor never echoed
    score: np.ndarray  # (24,) fraction of pooled samples within the band around the median
    changing: np.ndarray  # (K,) number of sensors whose readings change, per demonstration
    usable: np.ndarray  # (K,) bool, demonstrations pooled (long enough, robot moving)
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


def impairment_evidence(
    readings_list: Sequence[np.ndarray] | np.ndarray, **settings: float
) -> ImpairmentEvidence:
    """Compute the detector's statistics; `settings` are the fields of DetectorSettings."""
    readings = _as_readings(readings_list)
    cfg = DetectorSettings(**settings)
    band, max_distance = cfg.band, cfg.max_distance
    min_fraction, neighbour_fraction = cfg.min_fraction, cfg.neighbour_fraction
    min_samples, min_changing = cfg.min_samples, cfg.min_changing
    lengths = np.array([y.shape[0] for y in readings])
    # Median over all samples, drop-outs included: a sensor that keeps losing echoes changes.
    changing = np.array(
        [
            np.count_nonzero(np.mean(np.abs(y - np.median(y, axis=0)) <= band, axis=0) < 0.5)
            for y in readings
        ]
    )
    usable = (lengths >= min_samples) & (changing >= min_changing)
    if not usable.any():
        raise ValueError(
            f"readings_list: no demonstration to judge: each needs at least min_samples="
            f"{min_samples} samples (lengths {lengths.tolist()}) and at least min_changing="
            f"{min_changing} sensors whose readings change as the robot moves (counts "
            f"{changing.tolist()}); too little evidence to detect the operator"
        )
    pooled = np.concatenate([y for y, u in zip(readings, usable, strict=True) if u])
    median = np.full(NUM_SENSORS, np.nan)
    score = np.zeros(NUM_SENSORS)
    for j in range(NUM_SENSORS):
        echoes = pooled[pooled[:, j] < MAX_RANGE, j]
        if echoes.size:
            median[j] = np.median(echoes)
            score[j] = np.count_nonzero(np.abs(echoes - median[j]) <= band) / pooled.shape[0]
    with np.errstate(invalid="ignore"):  # NaN medians (never an echo) compare False, as wanted
        short = median <= max_distance
    strong = {j for j in range(NUM_SENSORS) if short[j] and score[j] >= min_fraction}
    grown = {
        n
        for j in strong
        for n in ((j - 1) % NUM_SENSORS, (j + 1) % NUM_SENSORS)
        if short[n] and score[n] >= neighbour_fraction
    }
    return ImpairmentEvidence(
        median=median,
        score=score,
        changing=changing,
        usable=usable,
        impaired=sorted(strong | grown),
    )


def detect_impaired_sensors(
    readings_list: Sequence[np.ndarray] | np.ndarray, **settings: float
) -> list[int]:
    """Sorted indices (0..23) of the sensors the operator impaired in `readings_list`.

    `readings_list` holds one (T, 24) array of post-processed readings (metres) per
    demonstration. Raises ValueError on bad input, or when no demonstration carries evidence
    (too short, or the robot hardly moved): an empty result would then wrongly claim that
    every sensor may be used.
    """
    return impairment_evidence(readings_list, **settings).impaired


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
