"""The measured figures in the README and docs/ are rendered from committed data
(tools/render_docs.py, `make docs`): a table or a quoted figure that differs from its data, or
that has no data, fails here."""

from __future__ import annotations

import hashlib
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "render_docs.py"

# Tables with measured-looking figures that are not rendered, each with why. Any other table on
# a page whose cells hold decimals outside a block (and outside a quote) fails the test below.
HAND_TABLES = {
    # Settings and keys, not measurements.
    ("commands.md", "flag | meaning | commands"),
    ("task-suite.md", "task | scene | start | goal | time limit"),
    ("teaching.md", "Key | Keypad | What it does"),
    ("teaching.md", "Key | Keypad | When | What it does"),
    # Targets against their measurements: the learner's quotes its tables, except the rotation
    # errors, which no committed table holds.
    ("learner.md", "target | measured | holds? | the layer that holds it back"),
    # Not yet from data: each states its run and date on the page.
    # The batched fresh starts' bench run of 2026-12-25 (machine shared); its JSON was not kept.
    ("speed.md", "figure | over | target | before | now | hit?"),
    ("replication.md", "aim | measured (exact base) | held back by"),
    ("replication.md", "setting (10 seeds) | Table 1 | Table 2 | Table 3"),
    ("replication.md", "settings | retraced | what ended the rest"),
    (
        "replication.md",
        "Table 3, 30 seeds | own starts (60) | fresh, unrefined (600) | refined, clo",
    ),
    ("slip.md", "target | measured at slip 1 (exact base; range over slip 0-2) | holds? | the lay"),
}


def _tool():
    spec = importlib.util.spec_from_file_location("render_docs", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _digests() -> dict[str, str]:
    tool = _tool()
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in tool.pages()}


def test_every_rendered_figure_is_its_data_and_the_check_changes_nothing():
    before = _digests()
    done = subprocess.run([sys.executable, str(TOOL), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "stale: 0 figure(s)" in done.stdout
    assert _digests() == before


def test_the_readme_and_the_pages_hold_their_blocks():
    tool = _tool()
    readme = (ROOT / "README.md").read_text()
    for name in ("replication-trials", "replication-fresh"):
        assert f"<!-- figures: {name} -->" in readme
    assert "<!-- figures: slip-study -->" in (ROOT / "docs" / "slip.md").read_text()
    # Every block a page names renders from data that says where it is from.
    for page in tool.pages():
        for m in tool.BLOCK.finditer(page.read_text()):
            assert tool.rendered(m["name"]).strip(), (page, m["name"])
    for name in ("make_run", "make_run_exact"):
        data = tool.load(name)
        assert data["date"] and data["commit"] and data["command"] and data["machine"]


def test_a_copied_table_says_on_its_page_that_it_is_not_a_runs_data():
    tool = _tool()
    for prefix, path in tool.TRANSCRIBED.items():
        assert tool.read(path)["transcribed"], path
        on = [p for p in tool.pages() if f"<!-- figures: {prefix}-" in p.read_text()]
        assert len(on) == 1, (prefix, on)
        text = on[0].read_text()
        assert f"<!-- figures: {prefix}-source -->" in text, on[0]
        assert "Not yet from a run's data" in tool.rendered(f"{prefix}-source")


def test_no_measured_table_outside_a_block():
    tool = _tool()
    found = set()
    for page in tool.pages():
        text = re.sub(r"```.*?```", "", tool.BLOCK.sub("", page.read_text()), flags=re.S)
        for head, rows in tool.tables(text):
            if any(re.search(r"\d\.\d", tool.QUOTE.sub("", " ".join(r))) for r in rows):
                found.add((page.name, " | ".join(head)))
    # A header stands for its table; the list above gives each header's beginning.
    stray = {f for f in found if not any(f[0] == p and f[1].startswith(h) for p, h in HAND_TABLES)}
    assert not stray, f"tables with figures but no data: {sorted(stray)}"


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


def test_a_quoted_figure_changed_by_hand_is_caught():
    tool = _tool()
    page = (ROOT / "docs" / "learner.md").read_text()
    quote = next(m for m in tool.QUOTE.finditer(page) if m["spec"].startswith("range"))
    edited = page.replace(quote[0], quote["open"] + "6-13" + quote["close"], 1)
    rendered, changed = tool.render(edited, "docs/learner.md")
    assert len(changed) == 1 and "'6-13'" in changed[0]
    assert rendered == page


def test_a_quote_computes_from_the_rows_it_names():
    tool = _tool()
    rows = "; ".join(f"{a} @ user's" for a in ("15°", "20°", "25°"))
    # The page's 10° row (0.48) lies outside the principle's range and stays out of it.
    assert tool.quote(f"range sonar-critical-angle-2: {rows}", "t") == "0.37-0.46"
    assert tool.quote("list replication-table-2: success, user's actions @ trial *", "t") == (
        "0.10, 0.47, 0.50, 0.67"
    )
    assert tool.quote("value[1] replication-table-2: C_S @ trial 1", "t") == "12"
    assert tool.quote("range:2 slip-study: 3 unrefined @ slip *", "t") == "0.13-0.18"
    assert tool.rounded("0.175", 2) == "0.18" and tool.rounded("+0.057", 2) == "+0.06"
    path = "docs/slip/known_policy.json: bases/slip 1/summary/docking/departed/median_sample"
    assert tool.quote(f"value:0 {path}", "t") == "16"
    assert tool.quote("value docs/results/make_run.json: date", "t") == "2026-12-25"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<!-- figures: nothing -->\nx\n<!-- /figures -->", "unknown figures block 'nothing'"),
        ("<!-- figures: sonar-nothing -->\nx\n<!-- /figures -->", "no table 'nothing'"),
        ("<!-- fig: value docs/results/none.json: date -->x<!-- /fig -->", "none.json: no such"),
        ("<!-- fig: value nothing: a @ b -->x<!-- /fig -->", "unknown figures block 'nothing'"),
        (
            "<!-- fig: value replication-fresh: Mars @ refined -->x<!-- /fig -->",
            "rows named 'Mars'",
        ),
        ("<!-- fig: value replication-fresh: T corner @ moon -->x<!-- /fig -->", "named 'moon'"),
        ("<!-- fig: value replication-fresh: T corner -->x<!-- /fig -->", "ROW @ COLUMN"),
        ("<!-- fig: mean replication-fresh: T corner @ refined -->x<!-- /fig -->", "unknown kind"),
        ("<!-- fig: nothing -->x<!-- /fig -->", "unknown quote 'nothing'"),
        ("<!-- fig: value docs/results/make_run.json: 1/moon -->x<!-- /fig -->", "no 'moon'"),
        ("<!-- fig: value docs/results/make_run.json: wall_seconds_measured -->x<!-- /fig -->", ""),
    ],
)
def test_bad_input_is_refused_naming_the_page_and_what(text, message):
    tool = _tool()
    if not message:  # a string is quoted as written, only by `value`
        assert tool.render(text, "page.md")[0].count("the whole command") == 1
        return
    with pytest.raises(tool.FigureError, match=re.escape(message)) as e:
        tool.render(text, "page.md")
    assert "page.md" in str(e.value) or "none.json" in str(e.value)


def test_a_data_file_without_its_run_is_refused(tmp_path, monkeypatch):
    tool = _tool()
    (tmp_path / "bare.json").write_text('{"date": "2026-12-25"}')
    monkeypatch.setattr(tool, "ROOT", tmp_path)
    tool.read.cache_clear()
    with pytest.raises(tool.FigureError, match=r"bare.json: expected where .* missing"):
        tool.read("bare.json")
    tool.read.cache_clear()


def test_the_readme_is_a_front_page_that_lists_every_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 250
    index = readme[readme.index("## Documentation") :]
    missing = [
        p.name for p in sorted((ROOT / "docs").glob("*.md")) if f"docs/{p.name}" not in index
    ]
    assert not missing, f"the README's index leaves out {missing}"
