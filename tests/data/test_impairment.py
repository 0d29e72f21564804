"""Operator-impairment detector on synthetic sonar readings with known ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from priamos.data.demos.impairment import agreement, detect_impaired_sensors, impairment_evidence

MAX_RANGE = 5.0
SENSOR_ANGLES = np.arange(24) * np.deg2rad(15.0)
BEAM_OFFSETS = np.deg2rad([-10.0, 0.0, 10.0])  # a few rays per sensor stand in for the cone
ROOM = [((-5, -4), (5, -4)), ((5, -4), (5, 4)), ((5, 4), (-5, 4)), ((-5, 4), (-5, -4))]
OBSTACLE = [((1, 1), (2, 1)), ((2, 1), (2, 2)), ((2, 2), (1, 2)), ((1, 2), (1, 1))]
WALLS = np.array(ROOM + OBSTACLE, dtype=float)
OPERATOR_RADIUS = 0.25


CORRIDOR = np.array([((-6, -0.75), (6, -0.75)), ((-6, 0.75), (6, 0.75)), ((4, -1), (4, 1))])


def _ray_walls(
    origin: np.ndarray, d: np.ndarray, critical: float, walls: np.ndarray
) -> tuple[float, float]:
    """(geometric distance to the nearest wall along d, its echo: MAX_RANGE if specular)."""
    best, best_cos = np.inf, 1.0
    for p, q in walls:
        e = q - p
        den = d[0] * -e[1] + d[1] * e[0]
        if abs(den) < 1e-12:
            continue
        w = p - origin
        t = (w[0] * -e[1] + w[1] * e[0]) / den
        s = (d[0] * w[1] - d[1] * w[0]) / den
        if t > 1e-9 and 0.0 <= s <= 1.0 and t < best:
            n = np.array([-e[1], e[0]]) / np.linalg.norm(e)
            best, best_cos = t, abs(d @ n)
    # A smooth wall hit beyond the critical angle reflects the pulse away.
    echo = best if best < MAX_RANGE and best_cos >= np.cos(critical) else MAX_RANGE
    return best, echo


def _ray_circle(origin: np.ndarray, d: np.ndarray, centre: np.ndarray, r: float) -> float:
    w = origin - centre
    b = w @ d
    disc = b * b - (w @ w - r * r)
    if disc < 0:
        return np.inf
    t = -b - np.sqrt(disc)
    return t if t > 0 else np.inf


def simulate(
    rng: np.random.Generator,
    T: int,
    operator: tuple[float, float] | None,
    *,
    start=None,
    heading=None,
    turn_rate: float = 0.08,
    speed: float = 0.12,
    noise: float = 0.02,
    dropout: float = 0.05,
    critical_deg: float = 25.0,
    walls: np.ndarray = WALLS,
    bounds=(3.8, 2.8),
    yaw=None,
) -> tuple[np.ndarray, set[int]]:
    """Readings (T, 24) of a robot driving around the room; operator at (bearing deg, distance).

    Returns the readings and the sensors whose rays hit the operator in most samples.
    """
    pos = np.array(start if start is not None else rng.uniform([-3, -2.5], [0, -1]), float)
    yaw = rng.uniform(-np.pi, np.pi) if yaw is None else yaw
    head = heading if heading is not None else rng.uniform(0, 2 * np.pi)
    readings = np.empty((T, 24))
    hits = np.zeros(24)
    lag = 0.0
    for t in range(T):
        # Bang-bang driving: a fixed step, occasional turns, now and then a pause.
        if rng.random() > 0.1:
            pos = pos + speed * np.array([np.cos(head), np.sin(head)])
        dyaw = turn_rate * rng.choice([-1, 0, 0, 1])
        yaw += dyaw
        head += rng.normal(0, 0.1)
        if np.any(np.abs(pos) > bounds):  # keep away from the walls: turn back
            head += np.pi
            pos = np.clip(pos, -np.array(bounds), bounds)
        centre = None
        if operator is not None:
            bearing, dist = operator
            # The person lags a little behind a turn and does not keep a perfect distance.
            lag = 0.6 * lag + 0.8 * dyaw
            a = yaw + np.deg2rad(bearing) - lag
            r = dist + rng.normal(0, 0.03)
            centre = pos + r * np.array([np.cos(a), np.sin(a)])
        for j in range(24):
            first, saw_operator = MAX_RANGE, False
            for off in BEAM_OFFSETS:
                a = yaw + SENSOR_ANGLES[j] + off
                d = np.array([np.cos(a), np.sin(a)])
                origin = pos + 0.3 * np.array(
                    [np.cos(yaw + SENSOR_ANGLES[j]), np.sin(yaw + SENSOR_ANGLES[j])]
                )
                wall, echo = _ray_walls(origin, d, np.deg2rad(critical_deg), walls)
                person = np.inf
                if centre is not None:
                    person = _ray_circle(origin, d, centre, OPERATOR_RADIUS)
                # Clothing echoes from any angle; the first echo over the beam wins.
                if person < wall and person < first:
                    first, saw_operator = person, True
                elif person >= wall and echo < first:
                    first, saw_operator = echo, False
            hits[j] += saw_operator
            readings[t, j] = first
    valid = readings < MAX_RANGE
    readings[valid] += rng.normal(0, noise, np.count_nonzero(valid))
    readings[rng.random(readings.shape) < dropout] = MAX_RANGE
    readings = np.clip(readings, 0.0, MAX_RANGE)
    return readings, {int(j) for j in np.flatnonzero(hits > T / 2)}


def demo_set(seed: int, n: int, operator, T=(40, 55), **kw) -> tuple[list[np.ndarray], list[int]]:
    rng = np.random.default_rng(seed)
    readings, truth = [], set()
    for _ in range(n):
        r, t = simulate(rng, int(rng.integers(*T)), operator, **kw)
        readings.append(r)
        truth |= t
    return readings, sorted(truth)


@pytest.mark.parametrize(
    ("seed", "n", "operator"),
    [
        (0, 10, (90.0, 0.8)),  # corner-like: ten demonstrations, operator on the left
        (1, 10, (-90.0, 1.1)),  # on the right, further away
        (2, 2, (130.0, 0.85)),  # docking-like: two demonstrations, diagonally behind
        (3, 1, (-75.0, 0.9)),  # a single demonstration
    ],
)
def test_detects_the_operator(seed: int, n: int, operator) -> None:
    readings, truth = demo_set(seed, n, operator)
    assert 2 <= len(truth) <= 4
    found = detect_impaired_sensors(readings)
    a = agreement(found, truth)
    # The central sensors must be found and nothing far from the operator flagged.
    assert a["recall"] == 1.0, (found, truth)
    assert all(min(abs(j - t) % 24 for t in truth) <= 1 for j in found), (found, truth)
    assert a["jaccard"] >= 0.6, (found, truth)


def test_no_operator_detects_nothing() -> None:
    for seed in range(5):
        readings, truth = demo_set(100 + seed, 5, None)
        assert truth == []
        assert detect_impaired_sensors(readings) == [], seed


def test_heavy_dropouts_and_noise() -> None:
    readings, truth = demo_set(7, 6, (90.0, 0.8), dropout=0.2, noise=0.05)
    found = detect_impaired_sensors(readings)
    assert set(found) >= {6} and agreement(found, truth)["precision"] >= 0.6


def test_wall_followed_in_one_demo_is_not_the_operator() -> None:
    rng = np.random.default_rng(11)
    readings = [simulate(rng, 45, None)[0] for _ in range(4)]
    # A fifth demonstration drives straight along the bottom wall, 1 m away, without turning:
    # the sensor facing that wall reads a steady 1 m throughout.
    along, _ = simulate(rng, 45, None, start=(-3.5, -2.7), heading=0.0, turn_rate=0.0)
    readings.append(along)
    assert detect_impaired_sensors(readings) == []


def test_corridor_walls_are_not_the_operator() -> None:
    """Driving down a 1.5 m corridor: side walls at 0.45 m +- the robot's lateral wander."""
    rng = np.random.default_rng(21)
    for operator in (None, (180.0, 0.9)):
        readings, truth = [], set()
        for _ in range(10):
            start = (-3.0, rng.uniform(-0.15, 0.15))
            r, t = simulate(
                rng,
                45,
                operator,
                start=start,
                heading=0.0,
                yaw=0.0,
                turn_rate=0.0,
                walls=CORRIDOR,
                bounds=(3.0, 0.3),
            )
            readings.append(r)
            truth |= t
        found = detect_impaired_sensors(readings)
        assert found == sorted(truth), (operator, found, sorted(truth))


def test_constant_far_reading_is_not_the_operator() -> None:
    readings, _ = demo_set(12, 3, None)
    for r in readings:
        r[:, 12] = 3.0 + np.random.default_rng(0).normal(0, 0.01, len(r))
    assert 12 not in detect_impaired_sensors(readings)


def test_robot_that_does_not_move_tells_nothing() -> None:
    # Every sensor is steady, so the operator cannot be told apart from a wall: refuse to guess.
    rng = np.random.default_rng(13)
    still = [simulate(rng, 30, (90.0, 0.8), speed=0.0, turn_rate=0.0)[0] for _ in range(3)]
    with pytest.raises(ValueError, match="min_changing=4 sensors whose readings change"):
        detect_impaired_sensors(still)
    # A still demonstration among moving ones is left out, not counted against the others.
    readings, truth = demo_set(14, 2, (90.0, 0.8))
    ev = impairment_evidence([*readings, still[0]])
    assert ev.usable.tolist() == [True, True, False]
    assert agreement(ev.impaired, truth)["recall"] == 1.0


def test_operator_in_the_blind_zone_is_found() -> None:
    # 0.6 m from the centre puts the person 0.05 m from the sensors: invalid, yet impaired.
    readings, truth = demo_set(15, 3, (90.0, 0.6))
    assert min(np.median(r[:, 6]) for r in readings) < 0.15
    found = detect_impaired_sensors(readings)
    # So close, the person fills five beams; the outer two graze them and flicker, but the
    # three facing the person must be found, and nothing else.
    assert {5, 6, 7} <= set(found) and agreement(found, truth)["precision"] == 1.0


def test_evidence_is_reported() -> None:
    readings, _ = demo_set(0, 4, (90.0, 0.8))
    ev = impairment_evidence(readings)
    assert ev.median.shape == ev.score.shape == (24,)
    assert ev.usable.all()
    assert ev.score[6] > 0.85 and np.sort(ev.score)[-4] < 0.3
    # Seen from the sensor (0.3 m from the centre) to the person's surface (radius 0.25 m).
    assert abs(ev.median[6] - (0.8 - 0.3 - OPERATOR_RADIUS)) < 0.05
    assert np.all(ev.changing >= 4)
    assert ev.impaired == detect_impaired_sensors(readings)


def test_settings_change_the_result() -> None:
    readings, _ = demo_set(0, 4, (90.0, 0.8))
    assert detect_impaired_sensors(readings, max_distance=0.2) == []
    assert detect_impaired_sensors(readings, min_fraction=1.0, neighbour_fraction=1.0) == []


# --------------------------------------------------------------------------- bad input


def test_bad_input_is_refused_clearly() -> None:
    good = np.full((20, 24), 1.0)
    with pytest.raises(ValueError, match="empty list"):
        detect_impaired_sensors([])
    with pytest.raises(ValueError, match="got a single array of shape"):
        detect_impaired_sensors(good)
    with pytest.raises(
        ValueError, match=r"readings_list\[1\]: expected shape \(T, 24\).*\(20, 23\)"
    ):
        detect_impaired_sensors([good, good[:, :23]])
    with pytest.raises(ValueError, match=r"readings_list\[0\]: expected shape .*\(24,\)"):
        detect_impaired_sensors([good[0]])
    with pytest.raises(ValueError, match=r"readings_list\[0\]: expected shape .*\(0, 24\)"):
        detect_impaired_sensors([good[:0]])
    bad = good.copy()
    bad[3, 7] = np.nan
    with pytest.raises(
        ValueError, match=r"readings_list\[1\]: expected finite.*sample 3, sensor 7"
    ):
        detect_impaired_sensors([good, bad])
    with pytest.raises(ValueError, match=">= 0"):
        detect_impaired_sensors([-good])
    with pytest.raises(ValueError, match="expected a list"):
        detect_impaired_sensors("readings")
    with pytest.raises(ValueError, match="min_samples=10"):
        detect_impaired_sensors([good[:5], good[:9]])


@pytest.mark.parametrize(
    "kw",
    [
        {"band": 0.0},
        {"max_distance": 6.0},
        {"min_fraction": 0.0},
        {"neighbour_fraction": 1.5},
        {"min_changing": -1},
        {"min_samples": 0},
        {"band": float("nan")},
    ],
)
def test_bad_settings_are_refused(kw) -> None:
    with pytest.raises(ValueError, match=next(iter(kw))):
        detect_impaired_sensors([np.ones((20, 24))], **kw)


def test_stacked_array_of_demonstrations_is_accepted() -> None:
    readings, _ = demo_set(0, 3, (90.0, 0.8), T=(40, 41))
    assert detect_impaired_sensors(np.stack(readings)) == detect_impaired_sensors(readings)


# --------------------------------------------------------------------------- agreement


def test_agreement() -> None:
    assert agreement([5, 6, 7], [5, 6]) == {"precision": 2 / 3, "recall": 1.0, "jaccard": 2 / 3}
    assert agreement([5], [5, 6]) == {"precision": 1.0, "recall": 0.5, "jaccard": 0.5}
    assert agreement([], []) == {"precision": 1.0, "recall": 1.0, "jaccard": 1.0}
    assert agreement([], [3]) == {"precision": 1.0, "recall": 0.0, "jaccard": 0.0}
    assert agreement([3], []) == {"precision": 0.0, "recall": 1.0, "jaccard": 0.0}
    assert agreement(np.array([1, 2]), (2, 1)) == {"precision": 1.0, "recall": 1.0, "jaccard": 1.0}
    with pytest.raises(ValueError, match=r"truth: expected sensor indices 0\.\.23"):
        agreement([1], [24])
    with pytest.raises(ValueError, match="detected"):
        agreement([1.5], [1])
