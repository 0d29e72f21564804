"""`priamos refine`: apply a skill trial after trial and refine it from the user's verdicts.

A thin command over `priamos.experiments.suite_refinement.refine_in_suite` with a suite task and a
user: the
simulated one (`priamos.sim.users.simulated.SimulatedUser`, judging from the true pose) or, with
`--interactive`, a person: in MuJoCo's viewer window where there is a display
(`priamos.sim.users.window_user.WindowUser`), else at the terminal
(`priamos.sim.users.terminal.TerminalUser`). Both ask the same questions; the report keeps, per
trial, who answered, every answer and every action the person gave, with its step.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import (
    add_out_argument,
    add_sensor_argument,
    add_user_horizon_argument,
    at_least,
    base_tree,
    seed_type,
)
from priamos.cli.settings_tree import add_tree_help
from priamos.data.atomic import write_json_atomic
from priamos.experiments.runs import interrupts
from priamos.experiments.runs.paths import check_output
from priamos.experiments.suite_refinement import (
    MAX_SEED,
    describe_end,
    person_record,
    record_trial,
    refine_in_suite,
    report,
    rerun_path,
    table,
    trial_end,
)
from priamos.experiments.suite_skills import check_skill_sensor
from priamos.learning.refine import RefineConfig, TrialResult
from priamos.learning.skill import Skill
from priamos.sim import suite
from priamos.sim.slip import MECANUM, task_settings
from priamos.sim.users import SimulatedUser, TerminalUser, UserConfig, WindowConfig, WindowUser
from priamos.sim.users.simulated import WATCHING_HORIZON
from priamos.sim.window.display import has_display

# The base this command drives, by its dotted settings (--base.slip 0: the exact base).
TREE = base_tree("priamos refine")


def add_parser(commands: argparse._SubParsersAction) -> None:
    p = commands.add_parser(
        "refine",
        help=SUMMARIES["refine"],
        description="Apply SKILL in TASK trial after trial (each from another start), ask the "
        "user after each run, and refine C_S, r_S, t_S and e_S; print the paper's table.",
    )
    p.add_argument("skill", help="skill file written by `priamos learn` (never modified)")
    p.add_argument("--task", required=True, choices=suite.ALL_TASKS, help="where to refine")
    p.add_argument(
        "--trials", type=at_least(1), default=4, help="number of trials (default 4, the paper's)"
    )
    p.add_argument(
        "--seed",
        type=seed_type(MAX_SEED),
        default=0,
        help="seed of the starts and exploration (default 0)",
    )
    add_sensor_argument(p, of_skill=True)
    add_tree_help(p, TREE)
    add_out_argument(p, "refined skill file to write (.safetensors)", required=True)
    p.add_argument(
        "--report",
        default=None,
        metavar="FILE",
        help="JSON file to write the per-trial results to",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument(
        "--interactive",
        action="store_true",
        help="you are the user: in the viewer window where there is a display (Delete stops the "
        "robot, keys answer), else at the terminal (Ctrl-C stops it, answers are typed)",
    )
    p.add_argument(
        "--pace",
        type=float,
        default=None,
        metavar="SECONDS",
        help="with --interactive in the window: seconds the window takes to show one step "
        "(default: the sample period, real time)",
    )
    p.add_argument(
        "--rerun",
        default=None,
        metavar="FILE.rrd",
        help="write each trial as a rerun recording, FILE_trial_<k>.rrd, answers as events",
    )
    p.add_argument("--no-explore", action="store_true", help="execute C_S's action as it is")
    p.add_argument("--r-min", type=float, default=RefineConfig.r_min, help="novelty threshold")
    p.add_argument(
        "--user-actions",
        action="store_true",
        help="a new unit takes the user's action (the simulated user: an expert teacher's) "
        "instead of the nearest unit's",
    )
    add_user_horizon_argument(p, WATCHING_HORIZON)


def run(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise ValueError(f"--trials: expected an integer >= 1, got {args.trials}")
    out = Path(args.out)
    if out.resolve() == Path(args.skill).resolve():
        raise ValueError("--out: must differ from the input skill file, which is never touched")
    check_output(out, "skill", args.overwrite, "--out")
    if args.report is not None:
        check_output(args.report, "JSON", args.overwrite, "--report")
    rerun = None if args.rerun is None else _check_rerun(Path(args.rerun), args)
    if args.pace is not None and not (math.isfinite(args.pace) and args.pace >= 0):
        raise ValueError(f"--pace: expected seconds >= 0, got {args.pace}")
    interrupts.keep(f"nothing was written; {args.skill} is unchanged")
    skill = Skill.load(args.skill)
    sensor = check_skill_sensor(skill, args.sensor, args.skill)
    config = RefineConfig(
        seed=args.seed,
        explore=not args.no_explore,
        r_min=args.r_min,
        ask_user_action=args.user_actions,
    )
    if args.interactive:
        user = _person(args.pace)
    else:
        user = SimulatedUser(
            UserConfig(teacher=args.task if args.user_actions else None, horizon=args.user_horizon)
        )
    print(
        f"refining a skill learned for {skill.info.get('task', '?')} from the {sensor} "
        f"in {args.task}"
    )
    answers: list[dict] = []

    ends: list[dict] = []

    def after_trial(k: int, result: TrialResult) -> None:
        interrupts.check()  # a Ctrl-C Python dropped stops before this trial is kept
        ends.append(trial_end(result, user))
        if args.interactive:
            answers.append(person_record(user))
        if rerun is not None:
            kept = record_trial(rerun_path(rerun, k + 1), args.task, k + 1, result, user, sensor)
            print(f"wrote {kept}")
            interrupts.keep(
                f"the recordings of trials 1-{k + 1} ({rerun_path(rerun, 1)}, ...); no skill "
                f"or report was written, {args.skill} is unchanged"
            )

    if args.interactive:
        previous = signal.signal(signal.SIGINT, lambda *_: user.interrupt())
    try:
        refined, results = refine_in_suite(
            skill,
            args.task,
            args.trials,
            args.seed,
            user,
            config,
            after_trial,
            # The skill, the user's look-ahead and a person's runs on the slipping base.
            task_settings(TREE.parse(getattr(args, "tree_argv", []), MECANUM)),
        )
    except EOFError:  # stdin closed (a pipe or /dev/null ran out): no verdict, no refinement
        print(
            f"priamos refine: no more answers on standard input; the trial was abandoned and "
            f"nothing written ({args.skill} is unchanged)",
            file=sys.stderr,
        )
        return 1
    finally:
        if args.interactive:
            signal.signal(signal.SIGINT, previous)
            getattr(user, "close", lambda: None)()
    for k, (r, end) in enumerate(zip(results, ends, strict=True)):
        print(
            f"trial {k + 1}: {describe_end(end)} after {r.steps} steps, evaluation "
            f"{r.evaluation:+.2f}, {'success' if r.success else 'no success'}; inserted C_S "
            f"{r.C_S}, r_S {r.r_S}, t_S {r.t_S}, e_S {r.e_S}"
        )
    print(table(results))
    refined.save(out, overwrite=args.overwrite)
    print(f"wrote {out}")
    if args.report is not None:
        answers_or_none = answers if args.interactive else None
        data = report(args.task, args.seed, config, results, ends, answers_or_none)
        write_json_atomic(Path(args.report), data)
        print(f"wrote {args.report}")
    return 0


def _check_rerun(path: Path, args: argparse.Namespace) -> Path:
    """`--rerun FILE.rrd`, refused before any work if a trial's recording would replace one."""
    if path.suffix.lower() != ".rrd" or path.is_dir():
        raise ValueError(f"--rerun: expected a file name ending in .rrd, got {path}")
    for k in range(1, args.trials + 1):
        if rerun_path(path, k).exists() and not args.overwrite:
            raise FileExistsError(
                f"--rerun: {rerun_path(path, k)} exists; pass --overwrite to replace it"
            )
    return path


def _person(pace: float | None):
    """The person as the user: at the window where there is a display, else at the terminal."""
    if has_display():
        return WindowUser(WindowConfig(pace=pace))
    if sys.stdin is None or sys.stdin.closed:
        # Found before any step runs: otherwise input() fails at the first question, mid-trial.
        raise ValueError(
            "--interactive: no display and no terminal input (stdin is closed) to answer the "
            "questions; run it in a terminal, or under a display for the window"
        )
    return TerminalUser()
