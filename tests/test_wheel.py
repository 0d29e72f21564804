"""The wheel is the product: built from the repository and installed into a clean virtual
environment, run from a folder outside the checkout, it holds everything the main job needs
(the MJCF scenes included) and installs nothing at the top level but `priamos`."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONSTRAINTS = ROOT / "requirements" / "constraints.txt"
# What a copy of the source leaves out: the environment, builds, outputs, caches, git.
IGNORED = shutil.ignore_patterns(
    ".venv", ".git", "build", "dist", "outputs", "*.egg-info", "__pycache__", "*.so"
)

pytestmark = pytest.mark.slow


def run(*command: str | Path, cwd: Path, timeout: int = 1200) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MUJOCO_GL"] = "egl"
    done = subprocess.run(
        [str(c) for c in command],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert done.returncode == 0, f"{' '.join(map(str, command))}:\n{done.stdout}\n{done.stderr}"
    return done.stdout + done.stderr


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the work tree (the checkout itself is left as it is)."""
    source = tmp_path_factory.mktemp("source") / "priamos"
    shutil.copytree(ROOT, source, ignore=IGNORED)
    dist = tmp_path_factory.mktemp("dist")
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", dist, source, cwd=source)
    (found,) = dist.glob("priamos-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh virtual environment with the wheel and its dependencies; its bin folder."""
    env = tmp_path_factory.mktemp("venv") / "env"
    venv.create(env, with_pip=True)
    bin_dir = env / "bin"
    run(bin_dir / "python", "-m", "pip", "install", "-q", "-c", CONSTRAINTS, wheel, cwd=env)
    return bin_dir


def test_the_wheel_holds_one_package_with_its_scenes(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"priamos"}, f"top-level entries besides priamos: {tops}"
    for scene in ("priamos.xml", "scene_t_corner.xml", "scene_l_corner.xml", "scene_docking.xml"):
        assert f"priamos/models/{scene}" in names
    assert not any("tests/" in n or n.startswith("tools/") for n in names)


def test_the_installed_wheel_runs_the_main_job_outside_the_checkout(installed, tmp_path):
    where = run(
        installed / "python", "-c", "import priamos; print(priamos.__file__)", cwd=tmp_path
    ).strip()
    assert Path(where).is_relative_to(installed.parent), f"imports {where}, not the wheel's"
    assert not Path(where).is_relative_to(ROOT)
    run(installed / "priamos", "scenes", "--out", tmp_path / "scenes", cwd=tmp_path)
    assert sorted(p.name for p in (tmp_path / "scenes").glob("*.png"))
    out = tmp_path / "replication"
    run(
        installed / "priamos",
        "replicate",
        "--seeds",
        "1",
        "--tables",
        "1",
        "--out",
        out,
        cwd=tmp_path,
    )
    results = json.loads((out / "results.json").read_text())
    assert results["versions"]["priamos"] != "unknown"
    assert "1" in results
