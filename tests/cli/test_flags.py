"""Options are named and checked before any work; errors are one line, never a traceback."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from priamos.cli import main as cli
from priamos.cli.commands import SUMMARIES
from priamos.cli.flags import chosen_tables
from priamos.experiments.rerun_files import TABLES

PRIAMOS = [sys.executable, "-c", "from priamos.cli.main import main; main()"]


def refused(capsys, *argv: str) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exit_info:
        cli.main(list(argv))
    err = capsys.readouterr().err
    assert exit_info.value.code in (1, 2) and "Traceback" not in err
    return exit_info.value.code, err.strip().splitlines()[-1]


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["apply", "S.safetensors", "--task", "corner_t", "--seed", "-1"], "--seed"),
        (["apply", "S.safetensors", "--task", "corner_t", "--seed", "4294967295"], "--seed"),
        (["demo", "record", "--task", "corner_t", "--out", "d.hdf5", "--seed", "-1"], "--seed"),
        (["scenes", "--seed", "-1"], "--seed"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--seed", "-1"], "--seed"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--learn.d", "-1"], "--learn.d"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--learn.p", "-1"], "--learn.p"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--learn.delta_R", "-1"], "--learn.delta_R"),
        (
            ["learn", "d.hdf5", "--out", "s.safetensors", "--learn.delta-R", "nan"],
            "--learn.delta_R",
        ),
        # A former spelling is refused under the name that replaces it.
        (["learn", "d.hdf5", "--out", "s.safetensors", "--reaction-time", "-1"], "--learn.d"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--history", "-1"], "--learn.p"),
        (
            [
                "refine",
                "S.safetensors",
                "--task",
                "corner_t",
                "--out",
                "o.safetensors",
                "--seed",
                "-1",
            ],
            "--seed",
        ),
        (
            [
                "refine",
                "S.safetensors",
                "--task",
                "corner_t",
                "--out",
                "o.safetensors",
                "--trials",
                "0",
            ],
            "--trials",
        ),
    ],
)
def test_a_bad_value_names_its_option_before_any_work(tmp_path, capsys, monkeypatch, argv, flag):
    monkeypatch.chdir(tmp_path)  # the files named need not exist: the option is checked first
    _, line = refused(capsys, *argv)
    assert flag in line and "expected" in line
    assert list(tmp_path.iterdir()) == []


def test_bench_out_is_checked_before_the_benchmark(tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    target = tmp_path / "FILE" / "b.json"
    _, line = refused(capsys, "bench", "--out", str(target))
    assert (
        line
        == f"priamos: error: --out: {tmp_path / 'FILE'} is a file, so {target} cannot be created"
    )
    if os.geteuid() == 0:
        return  # root writes in a read-only folder: nothing to refuse
    locked = tmp_path / "ro"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        _, line = refused(capsys, "bench", "--out", str(locked / "b.json"))
        assert line == f"priamos: error: --out: no permission to write in {locked}"
    finally:
        locked.chmod(0o755)


def test_scenes_out_on_a_file_says_so(tmp_path, capsys):
    (tmp_path / "FILE").write_text("x")
    _, line = refused(capsys, "scenes", "--out", str(tmp_path / "FILE"))
    assert line == f"priamos: error: --out: {tmp_path / 'FILE'} is a file; expected a folder"
    _, line = refused(capsys, "scenes", "--out", str(tmp_path / "FILE" / "pictures"))
    assert "is a file, so the folder" in line


def test_help_texts_describe_and_give_defaults():
    def help_of(*argv: str) -> str:
        text = subprocess.run(
            [*PRIAMOS, *argv, "--help"], capture_output=True, text=True, check=True
        ).stdout
        return text.split("\n\n", 1)[0] + "\n\n" + " ".join(text.split("\n\n", 1)[1].split())

    for command in ("bench", "scenes"):
        text = help_of(command)
        assert not text.split("\n\n")[1].startswith("options")  # a description comes first
    compare = help_of("compare")
    assert "issue" not in compare and "(default 20)" in compare and "(default 100" in compare
    assert "(1..4)" not in help_of("review")
    assert "default 100" in help_of("apply")


@pytest.fixture(scope="module")
def skill_file(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("skill")
    demos, skill = folder / "d.hdf5", folder / "s.safetensors"
    subprocess.run(
        [*PRIAMOS, "demo", "record", "--task", "docking", "--demos", "2", "--out", str(demos)],
        check=True,
        capture_output=True,
    )
    subprocess.run(
        [*PRIAMOS, "learn", str(demos), "--out", str(skill)], check=True, capture_output=True
    )
    return skill


def test_interactive_refine_with_no_more_answers_abandons_the_trial(skill_file, tmp_path):
    out = tmp_path / "r.safetensors"
    argv = [*PRIAMOS, "refine", str(skill_file), "--task", "docking", "--interactive"]
    argv += ["--trials", "1", "--out", str(out), "--report", str(tmp_path / "r.json")]
    with open("/dev/null") as nothing:
        done = subprocess.run(argv, stdin=nothing, capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert (
        done.stderr.strip()
        .splitlines()[-1]
        .startswith("priamos refine: no more answers on standard input; the trial was abandoned")
    )
    assert not out.exists() and not (tmp_path / "r.json").exists()


# --------------------------------------------------------------------------- one vocabulary

# (the command's words before the flag, old spelling, new spelling, a value, the dest it sets,
# what the value parses to)
RENAMED = [
    (("apply", "S.safetensors", "--task", "docking"), "--episodes", "--starts", "3", "starts", 3),
    (("replicate",), "--after-starts", "--starts", "5", "starts", 5),
    (
        ("diagnose", "S.safetensors", "--task", "docking"),
        "--bay",
        "--docking-bay",
        "narrow",
        "docking_bay",
        "narrow",
    ),
    (("review", "DIR"), "--table", "--tables", "2", "table", "2"),
    (("physics-step",), "--episodes", "--demos", "2", "demos", 2),
    (
        ("demo", "record", "--task", "docking", "--out", "d.hdf5"),
        "--episodes",
        "--demos",
        "2",
        "demos",
        2,
    ),
    (("physics-step",), "--steps", "--physics-steps", "0.01,0.02", "physics_steps", (0.01, 0.02)),
]
RENAMED_IDS = [
    f"{' '.join(w for w in r[0][:2] if not w.startswith(('-', 'S.', 'DIR')))} {r[1]}"
    for r in RENAMED
]
RETIRED = ("--episodes", "--after-starts", "--bay", "--table", "--steps")


def deprecation(old: str, new: str) -> str:
    return f"priamos: {old} is deprecated and will be removed in the next release; use {new}"


def parse(*argv: str) -> argparse.Namespace:
    """`priamos ARGV...` parsed by the command's own parser, nothing run."""
    parser = argparse.ArgumentParser(prog="priamos")
    cli.command_module(argv[0]).add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(list(argv))


def parsers() -> dict[str, argparse.ArgumentParser]:
    """Every subcommand's parser by its words (`apply`, `demo record`, ...)."""
    top = argparse.ArgumentParser(prog="priamos")
    commands = top.add_subparsers(dest="command")
    for name in SUMMARIES:
        cli.command_module(name).add_parser(commands)
    found: dict[str, argparse.ArgumentParser] = {}
    stack = list(commands.choices.items())
    while stack:
        words, parser = stack.pop()
        found[words] = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack += [(f"{words} {name}", sub) for name, sub in action.choices.items()]
    return found


def visible_options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """The options a parser's help shows, by option string."""
    return {
        option: action
        for action in parser._actions
        if action.help is not argparse.SUPPRESS
        for option in action.option_strings
    }


@pytest.mark.parametrize("words, old, new, value, dest, parsed", RENAMED, ids=RENAMED_IDS)
def test_an_old_spelling_still_works_and_says_once_what_replaces_it(
    capsys, words, old, new, value, dest, parsed
):
    args = parse(*words, old, value)
    assert getattr(args, dest) == parsed
    assert capsys.readouterr().err == deprecation(old, new) + "\n"
    assert getattr(parse(*words, new, value), dest) == parsed
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize(
    "argv, old, new, error",
    [
        (
            ("apply", "S.safetensors", "--task", "docking", "--episodes", "3"),
            "--episodes",
            "--starts",
            "skill file S.safetensors: no such file",
        ),
        (
            ("replicate", "--after-starts", "2", "--seed-list", "x"),
            "--after-starts",
            "--starts",
            "--seed-list: expected",
        ),
        (
            ("diagnose", "S.safetensors", "--task", "corner_t", "--bay", "narrow"),
            "--bay",
            "--docking-bay",
            "--docking-bay: only the docking task has a bay",
        ),
        (("review", "NOWHERE", "--table", "2"), "--table", "--tables", "NOWHERE: no such folder"),
        (
            ("physics-step", "--episodes", "1", "--out", "FILE/t.json"),
            "--episodes",
            "--demos",
            "--out: FILE is a file",
        ),
        (
            ("demo", "record", "--task", "docking", "--episodes", "1", "--out", "FILE/d.hdf5"),
            "--episodes",
            "--demos",
            "--out: FILE is a file",
        ),
        (
            ("physics-step", "--steps", "0.01", "--out", "FILE/t.json"),
            "--steps",
            "--physics-steps",
            "--out: FILE is a file",
        ),
    ],
    ids=RENAMED_IDS,
)
def test_the_command_line_takes_an_old_spelling_with_one_line_more(
    tmp_path, monkeypatch, priamos_cli, argv, old, new, error
):
    monkeypatch.chdir(tmp_path)  # no work is done: each stops at a check past the parsing
    (tmp_path / "FILE").write_text("x")
    status, _, err = priamos_cli(*argv)
    first, second = err.strip().splitlines()
    assert status == 1 and first == deprecation(old, new)
    assert second.startswith("priamos: error: ") and error in second


@pytest.mark.parametrize("words, old, new, value, dest, parsed", RENAMED, ids=RENAMED_IDS)
@pytest.mark.parametrize("new_first", [True, False], ids=["new-then-old", "old-then-new"])
def test_an_old_and_a_new_spelling_together_are_refused_naming_both(
    priamos_cli, words, old, new, value, dest, parsed, new_first
):
    pair = [new, value, old, value] if new_first else [old, value, new, value]
    status, _, err = priamos_cli(*words, *pair)
    line = err.strip().splitlines()[-1]
    assert status == 2 and "Traceback" not in err
    assert old in line and new in line and "deprecated" in line


@pytest.mark.parametrize("command", ["replicate", "compare"])
@pytest.mark.parametrize("seeds", ["30", "3", "7"])
def test_seeds_and_a_seed_list_are_one_or_the_other(priamos_cli, command, seeds):
    # 30 and 3 are the two commands' defaults: given, they are refused beside --seed-list too.
    for argv in (
        ["--seeds", seeds, "--seed-list", "0,1"],
        ["--seed-list", "0,1", "--seeds", seeds],
    ):
        status, _, err = priamos_cli(command, *argv)
        line = err.strip().splitlines()[-1]
        assert status == 2 and "--seeds" in line and "--seed-list" in line and "not allowed" in line


def test_compare_takes_a_seed_list_as_replicate_does(tmp_path, monkeypatch, capsys):
    compare_command = cli.command_module("compare")
    seen = {}

    def fake_compare(out, seeds, config, backend, progress):
        seen.update(seeds=seeds)
        for name in ("compare.md",):
            (out / name).write_text("")
        return {"wall_time_s": 0.0}

    monkeypatch.setattr(compare_command, "compare", fake_compare)
    argv = ["compare", "--out", str(tmp_path / "C"), "--seed-list", "0,5,9", "--workers", "1"]
    assert compare_command.run(parse(*argv)) == 0
    assert seen["seeds"] == [0, 5, 9]
    assert compare_command.run(parse("compare", "--out", str(tmp_path / "D"), "--seeds", "2")) == 0
    assert seen["seeds"] == [0, 1]
    for bad in ("0,0", "1,,2", " 1", "429496"):
        with pytest.raises(ValueError, match="--seed-list: expected distinct integers"):
            compare_command.run(parse("compare", "--out", str(tmp_path / "E"), "--seed-list", bad))
    capsys.readouterr()


def test_review_takes_one_table_and_refuses_more_naming_tables(tmp_path, priamos_cli):
    status, _, err = priamos_cli("review", str(tmp_path), "--tables", "1,2")
    line = err.strip().splitlines()[-1]
    assert status == 2 and "--tables" in line and "one table" in line
    assert parse("review", str(tmp_path), "--tables", "3").table == "3"
    assert chosen_tables(parse("replicate", "--tables", "1,3").tables, TABLES) == ("1", "3")
    assert chosen_tables(parse("replicate").tables, TABLES) == ("1", "2", "3")
    # replicate checks its tables as it checks its seeds, when it runs: one line, status 1.
    status, _, err = priamos_cli("replicate", "--out", str(tmp_path / "R"), "--tables", "1,1")
    assert status == 1 and err == "priamos: error: --tables: table 1 given twice in '1,1'\n"
    assert not (tmp_path / "R").exists()


def test_one_wording_for_a_seed_range_past_the_last_seed(priamos_cli):
    lines = set()
    for command in ("apply", "diagnose"):
        argv = [command, "S.safetensors", "--task", "docking", "--seed", "4294967295"]
        status, _, err = priamos_cli(*argv, "--starts", "2")
        assert status == 1
        lines.add(err.strip().splitlines()[-1])
    (line,) = lines
    assert line.startswith("priamos: error: --seed, --starts: the starts' seeds 4294967295..")
    assert "expected --seed at most 4294967294" in line


@pytest.mark.parametrize("command", list(SUMMARIES))
def test_no_help_shows_a_deprecated_spelling(priamos_cli, command):
    status, out, _ = priamos_cli(command, "--help")
    assert status == 0
    for old in RETIRED:
        assert not re.search(rf"(?<![\w-]){old}(?![\w-])", out), (command, old)


def test_every_command_speaks_one_vocabulary():
    found = parsers()
    options = {words: visible_options(parser) for words, parser in found.items()}
    for words, named in options.items():
        retired = set(RETIRED)
        assert not retired & set(named), (words, sorted(retired & set(named)))

    def holders(option: str) -> dict[str, argparse.Action]:
        return {words: named[option] for words, named in options.items() if option in named}

    # One definition of each shared flag: the same choices, type and help wherever it appears.
    for option in ("--docking-bay", "--sensor", "--physics-step", "--seed-list"):
        actions = list(holders(option).values())
        assert actions, option
        definitions = {(repr(a.choices), a.type, a.help.split("(default")[0]) for a in actions}
        assert len(definitions) == 1, option
    assert set(holders("--docking-bay")) == {"replicate", "diagnose"}
    assert set(holders("--physics-step")) == {"replicate"}
    assert (
        set(holders("--seeds"))
        == set(holders("--seed-list"))
        == {
            "replicate",
            "compare",
            "known-policy",
        }
    )
    # The settings trees: the learner's settings under learn. wherever a command has them.
    trees = {
        name: cli.command_module(name).TREE.options()
        for name in SUMMARIES
        if hasattr(cli.command_module(name), "TREE")
    }
    assert {n for n, opts in trees.items() if "--sonar.critical_angle_deg" in opts} == {"replicate"}
    assert {n for n, opts in trees.items() if "--learn.p" in opts} == {
        "replicate",
        "learn",
        "known-policy",
    }
    for tree_options in trees.values():  # the flags a tree replaced are none of its options
        assert not {"--history", "--start-states", "--sonar", "--base"} & set(tree_options)
    for words, action in holders("--starts").items():
        assert action.metavar == "N" and action.help.startswith("fresh starts"), words
        assert action.type("1") == 1 and action.dest == "starts", words
        with pytest.raises(argparse.ArgumentTypeError):
            action.type("0")
    assert set(holders("--starts")) == {"apply", "replicate", "diagnose", "compare"}
    for words, action in holders("--tables").items():
        assert action.metavar in ("T", "T,T,..."), words
    # --out: FILE where a command writes one file, DIR where it writes a folder of them.
    folders = {"scenes", "replicate", "compare", "sweep", "demo export", "known-policy"}
    for words, action in holders("--out").items():
        assert action.metavar == ("DIR" if words in folders else "FILE"), words
        assert ("folder" in action.help) == (words in folders), words


def test_known_policy_disturbance_reads_cm_and_degrees_and_names_its_form():
    from priamos.cli.commands.known_policy import disturbance

    pushed = disturbance("2,1")
    assert (pushed.translation, pushed.rotation) == (0.02, 1.0)
    for bad in ("2", "a,b", "2,1,0", "-1,2", "nan,1"):
        with pytest.raises(argparse.ArgumentTypeError, match=r"expected CM,DEG.*got"):
            disturbance(bad)
