"""`priamos refine`: apply a skill trial after trial and refine it from the user's verdicts.

A thin command over `learning.refine.refine` with a suite task and a user: the simulated one
(`priamos_mj.user.SimulatedUser`, judging from the true pose) or, with `--interactive`, a person:
in MuJoCo's viewer window where there is a display (`priamos_mj.window_user.WindowUser`), else at
the terminal (`priamos_mj.user.TerminalUser`). Both ask the same questions; the report keeps, per
trial, who answered, every answer and every action the person gave, with its step.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from experiments import interrupts
from experiments.files import check_output, write_json_atomic
from learning.refine import RefineConfig, TrialResult, User, refine
from learning.skill import Skill
from priamos_mj import env_pool, suite

ROWS = ("C_S", "r_S", "t_S", "e_S", "success", "reached", "evaluation", "outcome", "steps")


def trial_seed(seed: int, trial: int) -> int:
    """The environment seed of trial `trial` (0-based) of a refinement seeded with `seed`.

    `priamos replicate` and `priamos compare` draw their starts from the same function, so that
    trial k of a seed starts in the same place in all three commands."""
    return 10_000 * int(seed) + int(trial)


def refine_in_suite(
    skill: Skill,
    task: str,
    trials: int,
    seed: int,
    user: User,
    config: RefineConfig | None = None,
    after_trial: Callable[[int, TrialResult], None] | None = None,
    task_kwargs: dict | None = None,
) -> tuple[Skill, list[TrialResult]]:
    """Refine `skill` over `trials` trials of `task`, each from another start; t_S ends a run.

    `after_trial(k, result)` is called as each trial ends (`learning.refine.refine`);
    `task_kwargs`: more task settings (e.g. `{"wide_start": True}` for docking)."""
    if task not in suite.ALL_TASKS:
        raise ValueError(f"unknown task {task!r}: expected one of {list(suite.ALL_TASKS)}")
    period = skill.info.get("sample_period")

    # Trials run one after another: each trial's environment is given back to the pool when
    # the next is asked for, and the last when refinement ends (the same runs as fresh ones).
    with contextlib.ExitStack() as leases:

        def make_env(k: int):
            leases.close()
            kwargs = {**(task_kwargs or {}), "random": trial_seed(seed, k), "end_at_goal": False}
            env = leases.enter_context(env_pool.lease(task, kwargs))
            if period is not None and period != env.control_timestep():
                raise ValueError(
                    f"the skill was demonstrated with a {period} s sample period, but {task} "
                    f"runs at {env.control_timestep()} s"
                )
            return env

        config = config or RefineConfig(seed=seed)
        return refine(skill, make_env, user, trials, config, after_trial)


def table(results: Sequence[TrialResult]) -> str:
    """The trials in the paper's form: one row per count, one column per trial."""
    head = "function   " + "".join(f"trial {k + 1:<4}" for k in range(len(results)))
    lines = [head]
    for name in ROWS:
        cells = []
        for r in results:
            v = r.row()[name]
            cells.append(
                f"{int(v):<10}"
                if isinstance(v, bool)
                else f"{v:<10.2f}"
                if isinstance(v, float)
                else f"{v!s:<10}"
            )
        lines.append(f"{name:<11}" + "".join(cells))
    return "\n".join(lines)


def report(
    task: str,
    seed: int,
    config: RefineConfig,
    results: Sequence[TrialResult],
    ends: Sequence[dict] | None = None,
    answers: Sequence[dict] | None = None,
) -> dict:
    """The JSON report: per trial its row and, given `ends`, how it ended (its `end` object);
    `answers[k]`, where given, is what the person said in trial k."""
    trials = [r.row() for r in results]
    if ends is not None:
        trials = [{**row, "end": end} for row, end in zip(trials, ends, strict=True)]
    for row, said in zip(trials, answers or [], strict=False):
        row["user"] = said
    return {"task": task, "seed": int(seed), "config": dataclasses.asdict(config), "trials": trials}


def trial_end(result: TrialResult, user: User) -> dict:
    """A trial's `end` object (`experiments.anatomy`): the skill's half from the result, the
    simulation's from the environment the user watched, and the user's reason for an abort."""
    from experiments.anatomy import end_object
    from priamos_mj.run_end import end_facts

    env = user.env  # type: ignore[attr-defined]  # the suite users keep the trial's env
    reason = getattr(user, "reason", None)
    return end_object(result.outcome, result.steps, result.anatomy, end_facts(env), reason)


def _ended(end: dict) -> str:
    """How a trial ended, in a few words (its `end` object)."""
    kind = end["kind"]
    if kind == "goal":
        where = "inside" if end["inside"] else f"outside, {end['distance']:.2f} m from its centre"
        return f"t_S fired ({where} the goal region)"
    if kind == "error":
        sensors = ", ".join(
            f"sensor {s['sensor']} read {s['reading']:.2f} m outside [{s['lo']:.2f}, {s['hi']:.2f}]"
            for s in end.get("sensors", [])[:3]
        )
        return f"e_S fired at step {end['step']} ({sensors or 'an error region'})"
    if kind == "aborted":
        return f"the user aborted ({end.get('reason')}, {end['clearance']:.2f} m from a wall)"
    return kind.replace("_", " ")


def person_record(user) -> dict:
    """Who answered in the trial that just ended, every answer, and the actions they gave."""
    answers = [dict(a) for a in user.answers]
    actions = [{"step": a["step"], "action": a["action"]} for a in answers if "action" in a]
    return {"who": user.who, "answers": answers, "actions": actions}


def rerun_path(path: Path, trial: int) -> Path:
    """Trial `trial` (1-based) of `--rerun FILE.rrd`: FILE_trial_<k>.rrd beside it."""
    return path.with_name(f"{path.stem}_trial_{trial}{path.suffix}")


def record_trial(path: Path, task: str, trial: int, result: TrialResult, user) -> Path:
    """The trial in rerun, the person's answers among its events."""
    from priamos_mj.rerun_log import log_trial

    rec = result.record
    last = len(rec.readings) - 1
    said = [
        {
            "step": min(int(a["step"]), last),
            "kind": "answer",
            "question": a["question"],
            "answer": a["answer"],
            "how": a["how"],
        }
        for a in getattr(user, "answers", [])
    ]
    return log_trial(
        path,
        task,
        np.asarray(user.poses),
        np.asarray(rec.readings),
        # From the lists: a trial stopped before its first action has none of them.
        activation_max=np.asarray(rec.activation_max, dtype=float),
        expected=np.asarray(rec.expected, dtype=float),
        evaluation=result.evaluation,
        events=[*rec.events, *said],
        title=f"refine in {task}, trial {trial}",
    )


# trial_seed(seed, k) = 10_000 * seed + k must stay an environment seed (< 2**32)
MAX_SEED = (2**32 - 10_000) // 10_000


def add_parser(commands: argparse._SubParsersAction) -> None:
    from experiments.cli import at_least, seed_type

    p = commands.add_parser(
        "refine",
        help="refine a skill over trials from the user's evaluations (the paper's Section 6)",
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
    p.add_argument("--out", required=True, help="refined skill file to write (.safetensors)")
    p.add_argument("--report", default=None, help="JSON file for the per-trial results")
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


def run(args: argparse.Namespace) -> int:
    from priamos_mj.user import SimulatedUser, UserConfig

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
    config = RefineConfig(
        seed=args.seed,
        explore=not args.no_explore,
        r_min=args.r_min,
        ask_user_action=args.user_actions,
    )
    if args.interactive:
        user = _person(args.pace)
    else:
        user = SimulatedUser(UserConfig(teacher=args.task if args.user_actions else None))
    print(f"refining a skill learned for {skill.info.get('task', '?')} in {args.task}")
    answers: list[dict] = []

    ends: list[dict] = []

    def after_trial(k: int, result: TrialResult) -> None:
        interrupts.check()  # a Ctrl-C Python dropped stops before this trial is kept
        ends.append(trial_end(result, user))
        if args.interactive:
            answers.append(person_record(user))
        if rerun is not None:
            print(f"wrote {record_trial(rerun_path(rerun, k + 1), args.task, k + 1, result, user)}")
            interrupts.keep(
                f"the recordings of trials 1-{k + 1} ({rerun_path(rerun, 1)}, ...); no skill "
                f"or report was written, {args.skill} is unchanged"
            )

    if args.interactive:
        import signal

        previous = signal.signal(signal.SIGINT, lambda *_: user.interrupt())
    try:
        refined, results = refine_in_suite(
            skill, args.task, args.trials, args.seed, user, config, after_trial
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
            f"trial {k + 1}: {_ended(end)} after {r.steps} steps, evaluation {r.evaluation:+.2f}, "
            f"{'success' if r.success else 'no success'}; inserted C_S {r.C_S}, r_S {r.r_S}, "
            f"t_S {r.t_S}, e_S {r.e_S}"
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
    import os

    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        from priamos_mj.window_user import WindowConfig, WindowUser

        return WindowUser(WindowConfig(pace=pace))
    from priamos_mj.user import TerminalUser

    return TerminalUser()
