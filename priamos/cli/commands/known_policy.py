"""`priamos known-policy`: can the learner copy a teacher a skill could copy exactly?
(`priamos.experiments.known_policy`)."""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
from pathlib import Path

from tqdm import tqdm

from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import add_out_argument, add_seeds_arguments, chosen_seeds
from priamos.cli.settings_tree import Tree, add_tree_help
from priamos.data.atomic import write_json_atomic, write_text_atomic
from priamos.experiments.known_policy import (
    STOPS,
    TASKS,
    Disturbance,
    KnownPolicyConfig,
    check_seed,
    markdown,
    summarize,
)
from priamos.experiments.runs.backends import add_arguments as add_backend_arguments
from priamos.experiments.runs.backends import from_args as backend_from_args
from priamos.experiments.runs.backends import run_tasks
from priamos.experiments.runs.outfolder import check_folder, claim
from priamos.experiments.runs.scratch import remove_abandoned
from priamos.experiments.runs.seed_files import (
    OtherSettingsError,
    finished_jobs,
    job_path,
    job_record,
)
from priamos.experiments.settings import flat_values
from priamos.experiments.suite_refinement import MAX_SEED
from priamos.learning.learn_config import LearnConfig
from priamos.sim.slip import task_settings

# The check's settings by dotted name, but for those its own flags set; --history and
# --start-states are the learner's p and start_states now.
TREE = Tree(
    KnownPolicyConfig,
    owned=frozenset({"teacher_stop", "disturbance"}),
    prog="priamos known-policy",
    renamed=(("--history", "--learn.p"), ("--start-states", "--learn.start_states")),
)


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add `priamos known-policy`."""
    p = commands.add_parser(
        "known-policy",
        help=SUMMARIES["known-policy"],
        description="Per task and seed: learn a skill S0 from the scripted teacher, let S0 "
        "demonstrate (its actions a known function of the delayed sonar reading), learn S1 "
        "from those demonstrations with the learner settings given, and report S1's per-step "
        "action error at S0's states against the teacher's smallest key step, S1 retracing "
        "S0's demonstrations from their own starts and seeds, and S0 itself from them (the "
        "ceiling). It tells the learner's own losses apart from what a person's "
        "demonstrations hold that no state-to-action map can copy.",
    )
    p.add_argument(
        "--tasks",
        default=",".join(TASKS),
        metavar="TASK,...",
        help=f"tasks to demonstrate in (default {','.join(TASKS)})",
    )
    add_seeds_arguments(p, 10)
    p.add_argument(
        "--teacher-stop",
        choices=STOPS,
        default="aimed",
        help="where S0's demonstrations end: 'aimed' (default), where the scripted teacher "
        "watching would say the robot stands where it meant it to, as every demonstration of "
        "the replication ends; 'skill', at S0's own t_S, the edge of its goal region",
    )
    p.add_argument(
        "--disturbance",
        type=disturbance,
        default=Disturbance(),
        metavar="CM,DEG",
        help="S0 demonstrates under Gaussian noise of this standard deviation per sample "
        "(cm on each axis, degrees) added to what the robot is sent, while its own action is "
        "recorded: demonstrations that show the way back to the path (default 0,0: none; "
        "docs/learner.md measures 1,0.5 to 4,2)",
    )
    # "-1,0" reads as a value, not an unknown option, so that --disturbance -1,0 is refused by
    # its own check with its own words (argparse takes only plain negative numbers as values).
    p._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.]+,[-\d.e+]+$")
    add_out_argument(
        p,
        "folder to write known_policy.json, known_policy.md and runs/ (one file per task and "
        "seed, from which a killed run resumes) into",
        folder=True,
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="clear the folder's check first (needed to change the settings of a folder)",
    )
    add_backend_arguments(p)
    add_tree_help(p, TREE)


OUTPUTS = ("known_policy.json", "known_policy.md", "runs")  # what --overwrite clears


def disturbance(text: str) -> Disturbance:
    """`--disturbance CM,DEG` as a Disturbance (m, degrees)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        cm, deg = (float(v) for v in parts)
        return Disturbance(cm / 100.0, deg)
    except ValueError as e:
        why = f" ({e})" if str(e) else ""
        raise argparse.ArgumentTypeError(
            f"expected CM,DEG, two numbers in [0, 40] cm and [0, 30] degrees (e.g. 2,1), "
            f"got {text!r}{why}"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Run `priamos known-policy`."""
    remove_abandoned("known-policy")  # what a killed run's workers left in the temporary folder
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    bad = [t for t in tasks if t not in TASKS] or ([] if tasks else [args.tasks])
    if bad:
        raise ValueError(f"--tasks: expected some of {list(TASKS)}, got {bad}")
    seeds = chosen_seeds(args, MAX_SEED)
    out = check_folder(args.out) if args.out is not None else None
    config = TREE.parse(
        getattr(args, "tree_argv", []),
        KnownPolicyConfig(teacher_stop=args.teacher_stop, disturbance=args.disturbance),
    )
    learner, pushed, base = config.learn, config.disturbance, config.base
    settings = f"p = {'auto' if learner.p is None else learner.p}, start {learner.start_states}"
    settings += "".join(f", {name} = {value}" for name, value in _learner_changes(learner).items())
    settings += f", teacher stops {config.teacher_stop}"
    if pushed.active:
        settings += f", disturbed {100 * pushed.translation:g} cm, {pushed.rotation:g} deg"
    # Every driver of the check (the scripted teacher, S0 demonstrating, both retraces) on one
    # base: the mecanum slip by default, --base.slip 0 the exact base of the earlier checks.
    kwargs = task_settings(base) or None
    settings += f", base slip {base.slip:g}" if base.slips else ", exact base"
    jobs = {
        (task, seed): (task, seed, learner, None, kwargs, False, config.teacher_stop, pushed)
        for task in tasks
        for seed in seeds
    }
    record = config.record()
    if out is None:
        results = _check(jobs, {}, None, record, args)
    else:
        with claim(out, "known-policy", record, args.overwrite, OUTPUTS):
            try:
                done, redone = finished_jobs(list(jobs), record, out)
            except OtherSettingsError as e:
                raise ValueError(
                    f"--out: {e}; give another --out, or --overwrite to clear its results first"
                ) from None
            for line in redone:
                print(line)
            if done:
                finished = f"{len(done)} task x seed check(s)"
                print(f"resumed: {finished} already finished in {out / 'runs'}, not redone")
            results = _check(jobs, done, out, record, args)
            if results is None:
                return 130
    results.sort(key=lambda r: (tasks.index(r["task"]), r["seed"]))
    summary = summarize(results)
    text = markdown(summary, settings)
    print(text)
    if out is not None:
        data = {
            "learner": dataclasses.asdict(learner),
            "disturbance": dataclasses.asdict(pushed),
            "base": task_settings(base).get("base", {}),
            "seeds": seeds,
            "summary": summary,
            "runs": results,
        }
        # The Markdown first, the JSON (the record) last: each whole or not at all.
        write_text_atomic(out / "known_policy.md", text)
        write_json_atomic(out / "known_policy.json", data)
        print(f"wrote {out / 'known_policy.json'} and {out / 'known_policy.md'}")
    return 0


def _learner_changes(learner: LearnConfig) -> dict:
    """The learner's settings away from its defaults, p and start_states aside (named first)."""
    default = flat_values(LearnConfig())
    return {
        name: value
        for name, value in flat_values(learner).items()
        if name not in ("p", "start_states") and value != default[name]
    }


def _check(
    jobs: dict, done: dict, out: Path | None, record: dict, args: argparse.Namespace
) -> list[dict] | None:
    """Run the jobs not `done`, keeping each result in `out/runs/` as it ends; the results of
    every job, or None where an interrupt stopped it (what is kept is said)."""
    todo = {key: job for key, job in jobs.items() if key not in done}
    results = [done[key] for key in jobs if key in done]
    try:
        with tqdm(total=len(jobs), initial=len(done), desc="tasks x seeds", unit="check") as bar:
            for outcome in run_tasks(check_seed, todo, backend_from_args(args)):
                result = outcome.result()
                if out is not None:
                    task, seed = result["task"], result["seed"]
                    write_json_atomic(
                        job_path(out, task, seed), job_record(task, seed, record, result)
                    )
                results.append(result)
                bar.update(1)
    except KeyboardInterrupt:
        if out is None:
            raise
        kept = len(finished_jobs(list(jobs), record, out)[0])
        print(
            f"interrupted: {kept} finished check(s) of these settings kept in {out / 'runs'}; "
            "the same command resumes",
            file=sys.stderr,
        )
        return None
    return results
