"""`priamos refine`: apply a skill trial after trial and refine it from the user's verdicts.

A thin command over `learning.refine.refine` with a suite task and a user: the simulated one
(`priamos_mj.user.SimulatedUser`, judging from the true pose) or, with `--interactive`, a person
answering at the terminal (`priamos_mj.user.TerminalUser`).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from experiments import interrupts
from experiments.files import check_output, write_json_atomic
from learning.refine import RefineConfig, TrialResult, User, refine
from learning.skill import Skill
from priamos_mj import suite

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
) -> tuple[Skill, list[TrialResult]]:
    """Refine `skill` over `trials` trials of `task`, each from another start; t_S ends a run.

    `after_trial(k, result)` is called as each trial ends (`learning.refine.refine`)."""
    if task not in suite.ALL_TASKS:
        raise ValueError(f"unknown task {task!r}: expected one of {list(suite.ALL_TASKS)}")
    period = skill.info.get("sample_period")

    def make_env(k: int):
        env = suite.load(task, {"random": trial_seed(seed, k), "end_at_goal": False})
        if period is not None and period != env.control_timestep():
            raise ValueError(
                f"the skill was demonstrated with a {period} s sample period, but {task} runs "
                f"at {env.control_timestep()} s"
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


def report(task: str, seed: int, config: RefineConfig, results: Sequence[TrialResult]) -> dict:
    return {
        "task": task,
        "seed": int(seed),
        "config": dataclasses.asdict(config),
        "trials": [r.row() for r in results],
    }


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
        help="you are the user: follow the run as text, abort with Ctrl-C, answer the questions",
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
    from priamos_mj.user import SimulatedUser, TerminalUser, UserConfig

    if args.trials < 1:
        raise ValueError(f"--trials: expected an integer >= 1, got {args.trials}")
    out = Path(args.out)
    if out.resolve() == Path(args.skill).resolve():
        raise ValueError("--out: must differ from the input skill file, which is never touched")
    check_output(out, "skill", args.overwrite, "--out")
    if args.report is not None:
        check_output(args.report, "JSON", args.overwrite, "--report")
    interrupts.keep(f"nothing was written; {args.skill} is unchanged")
    skill = Skill.load(args.skill)
    config = RefineConfig(
        seed=args.seed,
        explore=not args.no_explore,
        r_min=args.r_min,
        ask_user_action=args.user_actions,
    )
    if args.interactive:
        user = TerminalUser()
    else:
        user = SimulatedUser(UserConfig(teacher=args.task if args.user_actions else None))
    print(f"refining a skill learned for {skill.info.get('task', '?')} in {args.task}")
    if args.interactive:
        import signal

        previous = signal.signal(signal.SIGINT, lambda *_: user.interrupt())
    try:
        refined, results = refine_in_suite(skill, args.task, args.trials, args.seed, user, config)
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
    for k, r in enumerate(results):
        print(
            f"trial {k + 1}: {r.outcome} after {r.steps} steps, evaluation {r.evaluation:+.2f}, "
            f"{'success' if r.success else 'no success'}; inserted C_S {r.C_S}, r_S {r.r_S}, "
            f"t_S {r.t_S}, e_S {r.e_S}"
        )
    print(table(results))
    refined.save(out, overwrite=args.overwrite)
    print(f"wrote {out}")
    if args.report is not None:
        write_json_atomic(Path(args.report), report(args.task, args.seed, config, results))
        print(f"wrote {args.report}")
    return 0
