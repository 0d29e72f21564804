"""Atomic writes (`priamos.data.atomic`): the old file whole until the new one is, nothing left
behind on an error, the mode an ordinary new file gets."""

from __future__ import annotations

import json
import os

import pytest

from priamos.data.atomic import TEMP_RE, atomic_path, umask, write_json_atomic, write_text_atomic


def test_json_is_written_indented_and_sorted(tmp_path):
    path = write_json_atomic(tmp_path / "new" / "r.json", {"b": [1, 2], "a": 0.1})
    assert path.read_text() == json.dumps({"a": 0.1, "b": [1, 2]}, indent=1, sort_keys=True)
    assert os.listdir(path.parent) == ["r.json"]


def test_an_error_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "r.txt"
    write_text_atomic(path, "old")
    with pytest.raises(RuntimeError), atomic_path(path) as tmp:
        assert TEMP_RE.match(tmp.name) and tmp.parent == tmp_path
        tmp.write_text("half of the new")
        raise RuntimeError("killed mid-way")
    assert path.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["r.txt"]


def test_the_mode_is_an_ordinary_new_files(tmp_path):
    path = write_text_atomic(tmp_path / "r.txt", "x")
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask()
