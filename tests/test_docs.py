"""The measured tables in the README and docs/ are rendered from committed data
(tools/render_docs.py, `make docs`): a table that differs from its data fails here."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "render_docs.py"


def _tool():
    spec = importlib.util.spec_from_file_location("render_docs", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_rendered_block_is_its_data():
    done = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "stale: 0 figure(s)" in done.stdout


def test_the_readme_and_the_slip_page_hold_their_blocks():
    tool = _tool()
    readme = (ROOT / "README.md").read_text()
    for name in ("replication-trials", "replication-fresh"):
        assert f"<!-- figures: {name} -->" in readme
    assert "<!-- figures: slip-study -->" in (ROOT / "docs" / "slip.md").read_text()
    # Every block a page names has a renderer, and every renderer's data says where it is from.
    for page in tool.pages():
        for m in tool.BLOCK.finditer(page.read_text()):
            assert m["name"] in tool.RENDERERS, (page, m["name"])
    for name in ("make_run", "make_run_exact"):
        data = tool.load(name)
        assert data["date"] and data["commit"] and data["command"]


def test_a_figure_copied_by_hand_and_changed_is_caught():
    tool = _tool()
    readme = (ROOT / "README.md").read_text()
    block = tool.BLOCK.search(readme)
    body = block["body"]
    number = next(w for w in body.split() if w[:1].isdigit() and "." in w)
    edited = readme.replace(body, body.replace(number, "9.99", 1), 1)
    rendered, changed = tool.render(edited, "README.md")
    assert changed == [block["name"]]
    assert rendered == readme  # rendering puts the data's figure back
    with pytest.raises(ValueError, match="unknown figures block 'nothing'"):
        tool.render("<!-- figures: nothing -->\nx\n<!-- /figures -->", "page.md")


def test_the_readme_is_a_front_page_that_lists_every_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    index = readme[readme.index("## Documentation") :]
    missing = [
        p.name for p in sorted((ROOT / "docs").glob("*.md")) if f"docs/{p.name}" not in index
    ]
    assert not missing, f"the README's index leaves out {missing}"
