"""The `priamos` command line: thin parsing; the work lives in the modules it calls."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

_EPILOG = """examples:
  priamos scenes --out outputs/scenes
  priamos demo record --task corner_t --episodes 10 --seed 0 --out demos/corner_t.hdf5
  priamos demo show demos/corner_t.hdf5
  priamos learn demos/corner_t.hdf5 --out skills/corner.safetensors
  priamos apply skills/corner.safetensors --task corner_t --episodes 20
  priamos refine skills/corner.safetensors --task corner_l --trials 4 --out skills/l.safetensors
  priamos replicate --out outputs/replication     # the paper's Tables 1-3, many seeds
  priamos review outputs/replication --table 2 --seed 0
  priamos bench
"""


def _parser() -> argparse.ArgumentParser:
    from priamos_mj.suite import ALL_TASKS

    parser = argparse.ArgumentParser(
        prog="priamos",
        description="PRIAMOS skill acquisition from human demonstration, in MuJoCo.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scenes = commands.add_parser("scenes", help="render every scene and print what the sonar sees")
    scenes.add_argument("--out", default="outputs/scenes", help="folder for the PNG pictures")
    scenes.add_argument("--seed", type=int, default=0, help="seed of the start poses")

    demo = commands.add_parser("demo", help="record, show or drive demonstrations")
    demo_commands = demo.add_subparsers(dest="demo_command", required=True, metavar="ACTION")
    record = demo_commands.add_parser("record", help="record demonstrations to an HDF5 file")
    record.add_argument("--task", required=True, choices=ALL_TASKS)
    record.add_argument(
        "--teacher",
        default="scripted",
        choices=["scripted"],
        help="who drives: the scripted human-like teacher",
    )
    record.add_argument("--episodes", type=int, default=10, help="number of demonstrations")
    record.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    record.add_argument("--out", required=True, help="HDF5 file to write")
    record.add_argument("--overwrite", action="store_true", help="replace an existing file")
    record.add_argument(
        "--operator-side",
        choices=["left", "right"],
        default="left",
        help="where the operator walks beside the robot",
    )
    record.add_argument("--no-operator", action="store_true", help="record without an operator")
    show = demo_commands.add_parser("show", help="summarise a demonstration file")
    show.add_argument("path", help="HDF5 demonstration file")
    teleop = demo_commands.add_parser(
        "teleop",
        help="drive the robot by keyboard in a window and record (needs a display)",
        description="Drive the robot by keyboard in MuJoCo's viewer; the window lists the keys. "
        "A run is recorded from its first movement key; Enter keeps it, Escape ends.",
    )
    teleop.add_argument("--task", required=True, choices=ALL_TASKS)
    teleop.add_argument("--seed", type=int, default=0, help="seed of the start poses")
    teleop.add_argument("--out", default=None, help="HDF5 file to write (default demos/TASK.hdf5)")
    teleop.add_argument("--overwrite", action="store_true", help="replace an existing file")
    teleop.add_argument(
        "--view",
        choices=["follow", "top"],
        default="follow",
        help="first view: a camera following the robot, or the scene's top camera "
        "(the period key switches)",
    )

    learn = commands.add_parser("learn", help="learn a skill from demonstration files")
    learn.add_argument("demos", nargs="+", help="HDF5 demonstration files of one skill")
    learn.add_argument("--out", required=True, help="skill file to write (.safetensors)")
    learn.add_argument(
        "--allowed",
        default="auto",
        help="allowed sensors A: 'auto' (detect the operator), 'all', or a list like '0,1,2'",
    )
    learn.add_argument("--min-valid", type=int, default=4, help="MIN_S (paper: 4)")
    learn.add_argument("--delta-r", type=float, default=0.05, help="null-action threshold delta_R")
    learn.add_argument(
        "--reaction-time",
        type=int,
        default=1,
        help="d: samples between seeing and acting (paper: 1)",
    )
    learn.add_argument("--history", type=int, default=0, help="p: perceptual history in samples")
    learn.add_argument("--seed", type=int, default=0, help="seed of the network construction")
    learn.add_argument("--overwrite", action="store_true", help="replace an existing skill file")

    apply = commands.add_parser("apply", help="apply a skill (no refinement) in a suite task")
    apply.add_argument("skill", help="skill file written by `priamos learn`")
    apply.add_argument("--task", required=True, choices=ALL_TASKS)
    apply.add_argument("--episodes", type=int, default=10)
    apply.add_argument("--seed", type=int, default=100, help="seed of the first run")
    apply.add_argument("--max-steps", type=int, default=200)

    from experiments import refine as refine_command
    from experiments import replicate as replicate_command
    from experiments import review as review_command

    refine_command.add_parser(commands)
    replicate_command.add_parser(commands)
    review_command.add_parser(commands)

    bench = commands.add_parser(
        "bench", help="cost of a control step, the sonar and learning, as ratios to the physics"
    )
    bench.add_argument("--repeats", type=int, default=10, help="repeats per figure (at least 5)")
    bench.add_argument("--out", default=None, help="JSON file to write the figures to")
    bench.add_argument(
        "--task",
        action="append",
        choices=ALL_TASKS,
        help="time env_step_over_physics only on this task (repeatable; default: every task)",
    )
    return parser


def _demo(args: argparse.Namespace) -> int:
    from priamos_mj import demos

    if args.demo_command == "show":
        print(demos.summarize(demos.load(args.path)))
        return 0
    if args.demo_command == "record":
        from tqdm import tqdm

        from priamos_mj.operator import OperatorConfig
        from priamos_mj.recording import record

        operator = OperatorConfig(enabled=not args.no_operator, side=args.operator_side)
        recording = record(
            args.task,
            args.episodes,
            args.seed,
            args.out,
            overwrite=args.overwrite,
            operator=operator,
        )
        samples = []
        progress = tqdm(total=args.episodes, desc=f"recording {args.task}", unit="demo")
        for episode in recording:
            samples.append(episode.num_samples)
            progress.update(1)
            progress.set_postfix(samples=episode.num_samples)
        progress.close()
        print(
            f"wrote {len(samples)} demonstrations ({sum(samples)} samples: "
            f"{min(samples)}-{max(samples)} each) to {args.out}"
        )
        return 0
    if args.demo_command == "teleop":
        from priamos_mj.teleop import run_viewer

        return run_viewer(
            args.task,
            args.seed,
            args.out or f"demos/{args.task}.hdf5",
            overwrite=args.overwrite,
            view=args.view,
        )
    raise AssertionError(args.demo_command)


def run(argv: list[str] | None = None) -> int:
    """Parse `argv` and run the command; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "scenes":
        from experiments.scenes import render_scenes

        render_scenes(args.out, seed=args.seed)
        return 0
    if args.command == "demo":
        return _demo(args)
    if args.command == "learn":
        from experiments.learn import learn_from_files
        from learning.pipeline import LearnConfig

        if Path(args.out).exists() and not args.overwrite:
            raise FileExistsError(f"{args.out} exists; pass --overwrite to replace it")
        config = LearnConfig(
            min_valid=args.min_valid,
            delta_R=args.delta_r,
            d=args.reaction_time,
            p=args.history,
            seed=args.seed,
        )
        skill, report, allowed_line, task = learn_from_files(args.demos, args.allowed, config)
        print(f"task: {task}")
        print(allowed_line)
        print(report)
        skill.save(args.out, overwrite=args.overwrite)
        print(f"wrote {args.out}")
        return 0
    if args.command == "apply":
        from experiments.learn import apply_in_suite, summarize_runs
        from learning.skill import Skill

        if args.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
        skill = Skill.load(args.skill)
        print(f"skill learned for {skill.info.get('task', 'an unrecorded task')}")
        seeds = range(args.seed, args.seed + args.episodes)
        print(summarize_runs(args.task, apply_in_suite(skill, args.task, seeds, args.max_steps)))
        return 0
    if args.command == "review":
        from experiments import review as review_command

        return review_command.run(args)
    if args.command == "replicate":
        from experiments import replicate as replicate_command

        return replicate_command.run(args)
    if args.command == "refine":
        from experiments import refine as refine_command

        return refine_command.run(args)
    if args.command == "bench":
        from experiments.bench import main_bench

        main_bench(args.repeats, args.out, args.task)
        return 0
    raise AssertionError(args.command)


def main(argv: list[str] | None = None) -> None:
    """Entry point: errors in the user's input become one line on stderr and exit status 1."""
    try:
        status = run(argv)
    except (ValueError, FileNotFoundError, FileExistsError, RuntimeError, OSError) as error:
        print(f"priamos: error: {error}", file=sys.stderr)
        status = 1
    sys.exit(status)


if __name__ == "__main__":
    main()
