"""The `priamos` command line: thin parsing; the work lives in the modules it calls."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from experiments import interrupts

_EPILOG = """examples:
  priamos scenes --out outputs/scenes
  priamos demo record --task corner_t --episodes 10 --seed 0 --out demos/corner_t.hdf5
  priamos demo show demos/corner_t.hdf5
  priamos demo import run1.bag run2.bag --out demos/robot.hdf5   # a robot's ROS bags
  priamos learn demos/corner_t.hdf5 --out skills/corner.safetensors
  priamos apply skills/corner.safetensors --task corner_t --episodes 20
  priamos refine skills/corner.safetensors --task corner_l --trials 4 --out skills/l.safetensors
  priamos replicate --out outputs/replication     # the paper's Tables 1-3, many seeds
  priamos review outputs/replication --table 2 --seed 0
  priamos bench
"""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("priamos")
    except PackageNotFoundError:
        return "unknown (not installed)"


def at_least(minimum: int):
    """An argparse type: an integer >= `minimum`, with one wording for every option."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return parse


SEED_MAX = 2**32 - 1  # an environment's random state takes seeds 0..2**32 - 1


def seed_type(maximum: int = SEED_MAX):
    """An argparse type: a seed, an integer 0..`maximum`."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or not 0 <= value <= maximum:
            raise argparse.ArgumentTypeError(f"expected an integer 0..{maximum}, got {text!r}")
        return value

    return parse


def non_negative(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


_TASK_HELP = "suite task: corner_t (T-junction), corner_l (L-bend) or docking"


def _parser() -> argparse.ArgumentParser:
    from priamos_mj.suite import ALL_TASKS

    parser = argparse.ArgumentParser(
        prog="priamos",
        description="PRIAMOS skill acquisition from human demonstration, in MuJoCo.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scenes = commands.add_parser(
        "scenes",
        help="render every scene and print what the sonar sees",
        description="Render each task's scene from its cameras at a seeded start pose (PNG "
        "pictures in --out) and print the 24 sonar readings there.",
    )
    scenes.add_argument(
        "--out",
        default="outputs/scenes",
        help="folder for the PNG pictures (default outputs/scenes)",
    )
    scenes.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the start poses (default 0)"
    )

    demo = commands.add_parser("demo", help="record, show, drive, import or export demonstrations")
    demo_commands = demo.add_subparsers(dest="demo_command", required=True, metavar="ACTION")
    record = demo_commands.add_parser("record", help="record demonstrations to an HDF5 file")
    record.add_argument("--task", required=True, choices=ALL_TASKS, help=_TASK_HELP)
    record.add_argument(
        "--teacher",
        default="scripted",
        choices=["scripted"],
        help="who drives: the scripted human-like teacher",
    )
    record.add_argument(
        "--episodes", type=at_least(1), default=10, help="number of demonstrations (default 10)"
    )
    record.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the recording (default 0)"
    )
    record.add_argument("--out", required=True, help="HDF5 file to write (.hdf5 or .h5)")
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
        epilog="keys: Up/Down forward/backward, Left/Right sideways, Home/End turn, keypad 5 "
        "waits a sample, =/- step size, Enter keeps the run, Delete discards it, period "
        "switches the view, Escape ends (the window lists them too)",
    )
    teleop.add_argument("--task", required=True, choices=ALL_TASKS, help=_TASK_HELP)
    teleop.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the start poses (default 0)"
    )
    teleop.add_argument("--out", default=None, help="HDF5 file to write (default demos/TASK.hdf5)")
    teleop.add_argument("--overwrite", action="store_true", help="replace an existing file")
    teleop.add_argument(
        "--view",
        choices=["follow", "top"],
        default="follow",
        help="first view: a camera following the robot, or the scene's top camera "
        "(the period key switches)",
    )
    from experiments import demo_bags

    demo_bags.add_parsers(demo_commands)

    learn = commands.add_parser("learn", help="learn a skill from demonstration files")
    learn.add_argument("demos", nargs="+", help="HDF5 demonstration files of one skill")
    learn.add_argument("--out", required=True, help="skill file to write (.safetensors)")
    learn.add_argument(
        "--allowed",
        default="auto",
        help="allowed sensors A: 'auto' (detect the operator), 'all', or a list like '0,1,2'",
    )
    learn.add_argument(
        "--min-valid", type=at_least(0), default=4, help="MIN_S (default 4, the paper's)"
    )
    learn.add_argument(
        "--delta-r",
        type=non_negative,
        default=0.05,
        help="null-action threshold delta_R (default 0.05, the paper's)",
    )
    learn.add_argument(
        "--reaction-time",
        type=at_least(0),
        default=1,
        help="d: samples between seeing and acting (default 1, the paper's)",
    )
    learn.add_argument(
        "--history",
        type=at_least(0),
        default=0,
        help="p: perceptual history in samples (default 0)",
    )
    learn.add_argument(
        "--seed", type=seed_type(), default=0, help="seed of the network construction (default 0)"
    )
    learn.add_argument("--overwrite", action="store_true", help="replace an existing skill file")

    apply = commands.add_parser("apply", help="apply a skill (no refinement) in a suite task")
    apply.add_argument("skill", help="skill file written by `priamos learn`")
    apply.add_argument("--task", required=True, choices=ALL_TASKS, help=_TASK_HELP)
    apply.add_argument(
        "--episodes", type=at_least(1), default=10, help="runs, each from another start"
    )
    apply.add_argument(
        "--seed",
        type=seed_type(),
        default=100,
        help="seed of the first run; run k uses seed + k (default 100, past the seeds of "
        "refinement trials 0-99)",
    )
    apply.add_argument(
        "--max-steps",
        type=at_least(1),
        default=200,
        help="actions before a run is stopped (one per sample period; default 200)",
    )
    apply.add_argument("--out", default=None, help="JSON file for the per-run results")
    apply.add_argument("--overwrite", action="store_true", help="replace an existing --out")

    from experiments import compare as compare_command
    from experiments import diagnose as diagnose_command
    from experiments import refine as refine_command
    from experiments import replicate as replicate_command
    from experiments import review as review_command
    from experiments import sweep as sweep_command

    refine_command.add_parser(commands)
    replicate_command.add_parser(commands)
    review_command.add_parser(commands)
    compare_command.add_parser(commands)
    sweep_command.add_parser(commands)
    diagnose_command.add_parser(commands)

    bench = commands.add_parser(
        "bench",
        help="cost of a control step, the sonar and learning, as ratios to the physics",
        description="Time the physics, the sonar, a control step, learning and the replication "
        "on this machine and report each as a ratio (to the physics, or 2 workers to 1), so "
        "that figures from different machines compare.",
    )
    bench.add_argument(
        "--repeats", type=at_least(5), default=10, help="repeats per figure (at least 5)"
    )
    bench.add_argument("--out", default=None, help="JSON file to write the figures to")
    bench.add_argument(
        "--no-replication",
        action="store_true",
        help="skip replicate_over_physics and parallel_speedup (about a minute)",
    )
    bench.add_argument(
        "--task",
        action="append",
        choices=ALL_TASKS,
        help="time env_step_over_physics only on this task (repeatable; default: every task)",
    )
    return parser


def _episodes_on_disk(path: str, wanted: int) -> str:
    from experiments.files import episodes_kept

    return episodes_kept(path, wanted)


def _demo(args: argparse.Namespace) -> int:
    from priamos_mj import demos

    if args.demo_command == "show":
        print(demos.summarize(demos.load(args.path)))
        return 0
    if args.demo_command in ("import", "export"):
        from experiments import demo_bags

        return demo_bags.run(args)
    if args.demo_command == "record":
        from tqdm import tqdm

        from experiments.files import check_output
        from priamos_mj.operator import OperatorConfig
        from priamos_mj.recording import record

        check_output(args.out, "demonstration", args.overwrite, "--out")
        replacing = Path(args.out).exists()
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
        if replacing:
            interrupts.keep(f"{args.out} unchanged; the new recording was discarded")
        else:
            # Counted from the file when asked: an interrupt may fall between an episode
            # reaching the disk and this loop hearing of it.
            interrupts.keep(lambda: _episodes_on_disk(args.out, args.episodes))
        try:
            for episode in recording:
                samples.append(episode.num_samples)
                progress.update(1)
                progress.set_postfix(samples=episode.num_samples)
                interrupts.check()
        finally:
            progress.close()
            recording.close()  # ends the writer now, not at garbage collection
        print(
            f"wrote {_count(len(samples), 'demonstration')} ({_count(sum(samples), 'sample')}: "
            f"{min(samples)}-{max(samples)} each) to {args.out}"
        )
        return 0
    if args.demo_command == "teleop":
        from experiments.files import check_output

        if not _has_display():
            print(
                "priamos: demo teleop needs a display (DISPLAY or WAYLAND_DISPLAY is unset); "
                "run it on a desktop, or record without one: priamos demo record --task "
                f"{args.task} --out demos/{args.task}.hdf5",
                file=sys.stderr,
            )
            return 1
        out = args.out or f"demos/{args.task}.hdf5"
        check_output(out, "demonstration", args.overwrite, "--out")
        from priamos_mj.teleop import run_viewer

        return run_viewer(
            args.task,
            args.seed,
            args.out or f"demos/{args.task}.hdf5",
            overwrite=args.overwrite,
            view=args.view,
        )
    raise AssertionError(args.demo_command)


def _has_display() -> bool:
    import os

    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _count(n: int, noun: str) -> str:
    """'1 demonstration', '2 demonstrations'."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


LEGEND = """\
legend: C_S the control function (state -> action), r_S the critic (state -> evaluation),
        t_S the goal (termination) regions, e_S the error regions (states never shown),
        U the relevant action components, r+/r- the initial evaluations of samples whose
        reading has/lacks enough valid sensors, K_i each action component's contribution"""

OUTCOMES = {
    "goal": "goal: t_S fired, the skill judged itself at its goal",
    "error": "error: e_S fired, the skill met a state outside what it was shown; "
    "refinement extends it",
    "episode_end": "episode end: the task ended the run (a collision or the time limit)",
    "step_limit": "step limit: --max-steps actions without t_S or e_S firing",
    "stopped": "stopped by the user",
}


def _learn(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from experiments.files import check_distinct_inputs, check_output
    from experiments.learn import learn_from_files
    from learning.pipeline import LearnConfig

    check_output(args.out, "skill", args.overwrite, "--out")
    check_distinct_inputs(args.demos, "demonstration files")
    config = LearnConfig(
        min_valid=args.min_valid,
        delta_R=args.delta_r,
        d=args.reaction_time,
        p=args.history,
        seed=args.seed,
    )
    stages = tqdm(total=3, desc="learning", unit="stage", bar_format="{l_bar}{bar}| {n}/{total}")

    def stage(name: str) -> None:
        stages.set_description(name)
        stages.update(1)

    try:
        skill, report, allowed_line, task = learn_from_files(
            args.demos, args.allowed, config, progress=stage
        )
    finally:
        stages.close()
    print(f"task: {task}")
    print(allowed_line)
    print(LEGEND)
    print(report)
    skill.save(args.out, overwrite=args.overwrite)
    print(f"wrote {args.out}")
    return 0


def _apply(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from experiments.files import check_output, write_json_atomic
    from experiments.learn import apply_in_suite, summarize_runs
    from learning.skill import Skill

    if args.seed + args.episodes - 1 > SEED_MAX:
        raise ValueError(
            f"--seed: runs use seeds {args.seed}..{args.seed + args.episodes - 1}, past "
            f"{SEED_MAX}; expected --seed at most {SEED_MAX - args.episodes + 1}"
        )
    if args.out is not None:
        check_output(args.out, "JSON", args.overwrite, "--out")
    skill = Skill.load(args.skill)
    print(f"skill learned for {skill.info.get('task', 'an unrecorded task')}")
    results = []
    for seed in tqdm(range(args.seed, args.seed + args.episodes), desc="runs", unit="run"):
        results += apply_in_suite(skill, args.task, [seed], args.max_steps)
        interrupts.check()
    print(summarize_runs(args.task, results))
    print("outcomes:")
    for outcome in sorted({r["outcome"] for r in results}):
        print(f"  {OUTCOMES.get(outcome, outcome)}")
    if args.out is not None:
        write_json_atomic(Path(args.out), {"skill": args.skill, "task": args.task, "runs": results})
        print(f"wrote {args.out}")
    return 0


def run(argv: list[str] | None = None) -> int:
    """Parse `argv` and run the command; returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "scenes":
        from experiments.outfolder import check_folder
        from experiments.scenes import render_scenes

        check_folder(args.out)
        render_scenes(args.out, seed=args.seed)
        return 0
    if args.command == "demo":
        return _demo(args)
    if args.command == "learn":
        return _learn(args)
    if args.command == "apply":
        return _apply(args)
    if args.command == "sweep":
        from experiments import sweep as sweep_command

        return sweep_command.run(args)
    if args.command == "compare":
        from experiments import compare as compare_command

        return compare_command.run(args)
    if args.command == "review":
        from experiments import review as review_command

        return review_command.run(args)
    if args.command == "replicate":
        from experiments import replicate as replicate_command

        return replicate_command.run(args)
    if args.command == "diagnose":
        from experiments import diagnose as diagnose_command

        return diagnose_command.run(args)
    if args.command == "refine":
        from experiments import refine as refine_command

        return refine_command.run(args)
    if args.command == "bench":
        from experiments.bench import check_out, main_bench
        from experiments.files import check_output

        if check_out(args.out) is not None:  # before the benchmark, not after it
            check_output(args.out, "JSON", True, "--out")
        main_bench(args.repeats, args.out, args.task, replication=not args.no_replication)
        return 0
    raise AssertionError(args.command)


def main(argv: list[str] | None = None) -> None:
    """Entry point: errors in the user's input become one line on stderr and exit status 1;
    Ctrl-C and SIGTERM one line saying what was kept, and exit status 130."""
    try:
        with interrupts.handled():
            status = run(argv)
            # A signal whose KeyboardInterrupt Python dropped after the command's last check:
            # the work is done, but the person asked to stop, and is told what is on disk.
            if interrupts.taken() and status != interrupts.EXIT_STATUS:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        print(interrupts.message(), file=sys.stderr)
        status = interrupts.EXIT_STATUS
    except (ValueError, FileNotFoundError, FileExistsError, RuntimeError, OSError) as error:
        print(f"priamos: error: {error}", file=sys.stderr)
        status = 1
    sys.exit(status)


if __name__ == "__main__":
    main()
