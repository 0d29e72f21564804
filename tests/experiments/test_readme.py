"""The README's Python snippets run as pasted."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

README = Path(__file__).parents[2] / "README.md"


def snippet(heading: str) -> str:
    text = README.read_text()
    section = text[text.index(f"## {heading}\n") :]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_learning_side_on_plain_arrays_runs_as_pasted(tmp_path):
    done = subprocess.run(
        [sys.executable, "-c", snippet("The learning side on plain arrays")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "training pairs" in done.stdout and " steps" in done.stdout
    assert (tmp_path / "corner.safetensors").stat().st_size > 0
