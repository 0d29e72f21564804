"""Options are named and checked before any work; errors are one line, never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from priamos.cli import main as cli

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
        (["learn", "d.hdf5", "--out", "s.safetensors", "--reaction-time", "-1"], "--reaction-time"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--history", "-1"], "--history"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--delta-r", "-1"], "--delta-r"),
        (["learn", "d.hdf5", "--out", "s.safetensors", "--delta-r", "nan"], "--delta-r"),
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
        [*PRIAMOS, "demo", "record", "--task", "docking", "--episodes", "2", "--out", str(demos)],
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
