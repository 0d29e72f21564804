"""`priamos demo import` and `priamos demo export`: a robot's ROS bags to and from our files."""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments import interrupts

_IMPORT_EPILOG = """topics expected (defaults), one bag per demonstration:
  /sonar/0 ... /sonar/23  sensor_msgs/msg/Range, sensor 0 facing forward, then every 15
                          degrees counter-clockwise (or --scan-topic: one LaserScan)
  /odom                   nav_msgs/msg/Odometry (the poses; the actions unless --cmd-topic)
  --cmd-topic T           geometry_msgs/msg/Twist or TwistStamped (optional)
example:
  priamos demo import run1.bag run2.bag --out demos/dock.hdf5
  priamos learn demos/dock.hdf5 --out skills/dock.safetensors
"""


def _sensors(text: str) -> tuple[int, ...]:
    from priamos_mj.sonar import NUM_SENSORS

    if text == "all":
        return tuple(range(NUM_SENSORS))
    try:
        chosen = sorted({int(v) for v in text.split(",") if v.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected 'all' or comma-separated sensor numbers like '0,1,2', got {text!r}"
        ) from None
    if not chosen or any(not 0 <= i < NUM_SENSORS for i in chosen):
        raise argparse.ArgumentTypeError(
            f"sensor numbers must lie in 0..{NUM_SENSORS - 1}, got {text!r}"
        )
    return tuple(chosen)


def _period(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _written(path: str, wanted: int) -> str:
    from experiments.files import episodes_kept

    return episodes_kept(path, wanted, "demonstrations")


def add_parsers(demo_commands: argparse._SubParsersAction) -> None:
    """Add `import` and `export` to `priamos demo`."""
    from priamos_mj import rosbag

    imp = demo_commands.add_parser(
        "import",
        help="turn ROS 1 / ROS 2 bags (one demonstration each) into a demonstration file",
        description="Read each bag's range (or laser) readings, odometry and optionally\n"
        "velocity commands by header stamp, sample them every --period seconds, and write\n"
        "the demonstrations to an HDF5 file that `priamos demo show` and `priamos learn`\n"
        "read. Needs the [ros] extra (the rosbags library).",
        epilog=_IMPORT_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    imp.add_argument("bags", nargs="+", help="ROS 1 .bag files, ROS 2 bag folders or .mcap files")
    imp.add_argument("--out", required=True, help="HDF5 demonstration file to write")
    imp.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    imp.add_argument(
        "--period", type=_period, default=1.0, help="sample period in s (paper: 1.0, the default)"
    )
    imp.add_argument(
        "--range-topics",
        default=rosbag.DEFAULT_RANGE_TOPICS,
        help="the Range topics: a pattern with {i} (default /sonar/{i}; /sonar/{i:02d} pads) "
        "or a comma-separated list in sensor order",
    )
    imp.add_argument(
        "--scan-topic", default=None, help="read one LaserScan, reduced to 24 sectors, instead"
    )
    imp.add_argument("--odom-topic", default=rosbag.DEFAULT_ODOM_TOPIC, help="Odometry topic")
    imp.add_argument(
        "--cmd-topic",
        default=None,
        help="Twist or TwistStamped topic: actions from the commands, not the odometry",
    )
    imp.add_argument(
        "--task", default="imported", help="the skill's name in the file (default: imported)"
    )
    imp.add_argument(
        "--allowed",
        type=_sensors,
        default="all",
        help="the sensors the bags provide, 'all' (default) or a list like '0,1,2'; the others "
        "are stored as lost echoes, which no skill selects",
    )
    imp.add_argument(
        "--layout",
        default=None,
        help="JSON with the sensors' 'positions' and 'directions' (24 x [x, y, z], robot "
        "frame); without it the layout is stored as unknown",
    )

    exp = demo_commands.add_parser(
        "export",
        help="write a demonstration file's episodes as ROS bags (one per episode)",
        description="Write each demonstration as a bag with /sonar/<i> (Range), /odom "
        "(Odometry) and /cmd_vel (TwistStamped that integrate to its actions). Needs the "
        "[ros] extra.",
    )
    exp.add_argument("path", help="HDF5 demonstration file")
    exp.add_argument("--out", required=True, help="folder for the bags")
    exp.add_argument(
        "--format",
        choices=rosbag.FORMATS,
        default="rosbag2",
        help="rosbag2 (sqlite3 folder, default), mcap (ROS 2 folder with MCAP storage) or "
        "rosbag1 (.bag)",
    )
    exp.add_argument(
        "--task",
        default=None,
        help="also write this suite scene's walls (/scene/walls, a MarkerArray) and put them "
        "and the odometry in the scene's frame, map",
    )


def run(args: argparse.Namespace) -> int:
    """Run `priamos demo import` or `priamos demo export`."""
    from priamos_mj import demos, rosbag

    rosbag.require_rosbags()
    if args.demo_command == "import":
        from experiments.files import check_distinct_inputs, check_output

        check_output(args.out, "demonstration", args.overwrite, "--out")
        check_distinct_inputs(args.bags, "bags")
        config = rosbag.ImportConfig(
            period=args.period,
            range_topics=args.range_topics,
            scan_topic=args.scan_topic,
            odom_topic=args.odom_topic,
            cmd_topic=args.cmd_topic,
            sensors=args.allowed,
        )
        if Path(args.out).exists():
            interrupts.keep(f"{args.out} unchanged; the new import was discarded")
        else:
            # Each demonstration reaches the disk as it is added, after every bag was read.
            interrupts.keep(lambda: _written(args.out, len(args.bags)))
        imported = rosbag.import_bags(
            args.bags,
            args.out,
            config,
            task=args.task,
            layout=args.layout,
            overwrite=args.overwrite,
        )
        for item in imported:
            print(f"{item.source['bag']}: {item.episode.num_samples} samples")
        total = sum(i.episode.num_samples for i in imported)
        print(f"wrote {len(imported)} demonstrations ({total} samples) to {args.out}")
        return 0
    if args.demo_command == "export":
        demo_set = demos.load(args.path)
        walls = None
        if args.task is not None:
            from priamos_mj import scene_geometry, suite

            if args.task not in suite.ALL_TASKS:
                raise ValueError(
                    f"--task: unknown task {args.task!r}; expected one of {list(suite.ALL_TASKS)}"
                )
            walls = scene_geometry.wall_outlines(suite.load(args.task).physics)
        interrupts.keep(f"bags written so far are in {args.out}")
        paths = rosbag.export_bags(demo_set, args.out, args.format, walls=walls)
        for p in paths:
            print(f"wrote {p}")
        return 0
    raise AssertionError(args.demo_command)
