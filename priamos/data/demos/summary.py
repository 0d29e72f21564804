"""The text report of a demonstration file, for `priamos demo show`."""

from __future__ import annotations

import numpy as np

import priamos.data.demos.impairment as impairment
from priamos.data.demos.file_format import DemoSet
from priamos.data.readings import MAX_RANGE, MIN_VALID, NUM_SENSORS, valid
from priamos.data.sensors import SENSORS


def summarize(demo_set: DemoSet, *, detect: bool = True) -> str:
    """A human-readable summary for `priamos demo show`."""
    eps = demo_set.episodes
    lines = [
        f"demonstration file: {demo_set.path}",
        f"task: {demo_set.task}   seed: {demo_set.seed}   "
        f"sample period: {demo_set.sample_period:g} s"
        f"   format version: {demo_set.format_version}",
    ]
    n = len(eps)
    # Bags carry neither a success judgement nor the operator's true position; a Minari
    # dataset collected by someone else carries no operator's position.
    extra = demo_set.extra_attrs if isinstance(demo_set.extra_attrs, dict) else {}
    imported = extra.get("source") == "rosbag"
    no_truth = imported or extra.get("operator_ground_truth") == "none"
    origin = {"rosbag": "bags", "minari": "a Minari dataset"}.get(extra.get("source"), "elsewhere")
    if imported:
        lines.append(f"episodes: {n}   successful: not recorded (imported from bags)")
    else:
        lines.append(f"episodes: {n}   successful: {sum(e.success for e in eps)}/{n}")
    if not eps:
        return "\n".join(lines)
    counts = np.array([e.num_samples for e in eps])
    lines.append(
        f"samples per episode: min {counts.min()}, mean {counts.mean():.1f}, max {counts.max()}"
        f"   (total {counts.sum()})"
    )
    sonar = np.concatenate([e.sonar for e in eps])
    valid_counts = valid(sonar).sum(axis=0)
    lines.append(
        f"valid readings per sensor ({MIN_VALID} <= y < {MAX_RANGE} m, of {counts.sum()} samples):"
    )
    for row in range(0, NUM_SENSORS, 6):
        lines.append(
            "  " + "  ".join(f"s{j:02d} {valid_counts[j]:5d}" for j in range(row, row + 6))
        )
    if all(e.laser is not None for e in eps):
        name = demo_set.env_kwargs.get("sensor", "laser") if demo_set.env_kwargs else "laser"
        spec = SENSORS.get(name, SENSORS["laser"])
        laser = np.concatenate([e.laser for e in eps])
        laser_counts = valid(laser, spec.valid_lo, spec.valid_hi).sum(axis=0)
        lines.append(
            f"also recorded: {name} (learn with --sensor {name}); valid sectors "
            f"({spec.valid_lo:g} <= y < {spec.valid_hi:g} m):"
        )
        for row in range(0, NUM_SENSORS, 6):
            lines.append(
                "  " + "  ".join(f"s{j:02d} {laser_counts[j]:5d}" for j in range(row, row + 6))
            )
    truth = sorted({s for e in eps for s in e.operator_sensors})
    varies = len({tuple(e.operator_sensors) for e in eps}) > 1
    lines.append("operator-impaired sensors:")
    if no_truth:
        lines.append(f"  recorded (ground truth): none (imported from {origin})")
    else:
        lines.append(
            f"  recorded (ground truth): {truth}"
            + ("  (union; varies by episode)" if varies else "")
        )
    if detect:
        try:
            found = impairment.detect_impaired_sensors([e.sonar for e in eps])
        except ValueError as exc:
            lines.append(f"  detected from readings:  not available ({exc})")
        else:
            if no_truth:
                lines.append(f"  detected from readings:  {found}")
                return "\n".join(lines)
            a = impairment.agreement(found, truth)
            lines.append(
                f"  detected from readings:  {found}   (precision {a['precision']:.2f}, "
                f"recall {a['recall']:.2f}, jaccard {a['jaccard']:.2f})"
            )
    return "\n".join(lines)
