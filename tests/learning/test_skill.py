"""Skill files: bit-identical round trip, atomic writes, and every kind of bad file refused."""

from __future__ import annotations

import json
import os
import pickle
import struct

import numpy as np
import pytest
import torch
from safetensors.torch import save as st_save

from learning.skill import FORMAT_VERSION, Skill, SkillFileError


def probe_states(skill: Skill, n: int = 40) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.uniform(0.2, 4.0, size=(n, skill.control.n_inputs))


def test_roundtrip_is_bit_identical(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    path = skill.save(tmp_path / "corner.skill")
    back = Skill.load(path)
    x = probe_states(skill)
    with torch.no_grad():
        for a, b in ((skill.control, back.control), (skill.critic, back.critic)):
            assert torch.equal(a(x), b(x))
            assert torch.equal(a.activations(x), b.activations(x))
    assert back.goal == skill.goal and back.error == skill.error
    assert back.sensors == skill.sensors and back.actions == skill.actions
    assert (back.d, back.p, back.action_weights) == (skill.d, skill.p, skill.action_weights)
    assert np.array_equal(back.action_lo, skill.action_lo)
    assert back.info == json.loads(json.dumps(skill.info))
    assert [np.array_equal(skill.act(s), back.act(s)) for s in x] == [True] * len(x)
    assert os.listdir(tmp_path) == ["corner.skill"]  # no temporary file left behind


def test_refuses_to_overwrite(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    path = tmp_path / "s.skill"
    path.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="overwrite=True"):
        skill.save(path)
    assert path.read_bytes() == b"precious"
    skill.save(path, overwrite=True)
    Skill.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(SkillFileError, match="no such skill file"):
        Skill.load(tmp_path / "nope.skill")


def test_truncated_files_are_refused(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    data = skill.to_bytes()
    for n in (0, 5, 8, 100, len(data) // 2, len(data) - 1):
        path = tmp_path / f"cut{n}.skill"
        path.write_bytes(data[:n])
        with pytest.raises(SkillFileError, match=rf"cut{n}\.skill"):
            Skill.load(path)


def test_flipped_bytes_are_refused(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    data = skill.to_bytes()
    (header_len,) = struct.unpack("<Q", data[:8])
    positions = sorted(
        {*range(0, len(data), max(1, len(data) // 150)), 8 + header_len + 3, len(data) - 1}
    )
    path = tmp_path / "flip.skill"
    for pos in positions:
        bad = bytearray(data)
        bad[pos] ^= 0x20
        path.write_bytes(bytes(bad))
        with pytest.raises(SkillFileError, match=r"flip\.skill"):
            Skill.load(path)


def rewrite_header(data: bytes, **changes: str) -> bytes:
    """The same tensors with some header metadata replaced."""
    from safetensors.torch import load

    (n,) = struct.unpack("<Q", data[:8])
    meta = json.loads(data[8 : 8 + n])["__metadata__"]
    meta.update(changes)
    return st_save(load(data), metadata=meta)


def test_newer_version_is_refused(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    path = tmp_path / "future.skill"
    path.write_bytes(rewrite_header(skill.to_bytes(), format_version=str(FORMAT_VERSION + 1)))
    with pytest.raises(SkillFileError, match=r"future.skill.*newer"):
        Skill.load(path)


def test_edited_metadata_is_refused(corridor_skill, tmp_path):
    skill, _ = corridor_skill
    data = skill.to_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    meta = json.loads(json.loads(data[8 : 8 + n])["__metadata__"]["skill"])
    meta["d"] = 3
    path = tmp_path / "edited.skill"
    path.write_bytes(rewrite_header(data, skill=json.dumps(meta, sort_keys=True)))
    with pytest.raises(SkillFileError, match="checksum"):
        Skill.load(path)


class _Boom:
    def __reduce__(self):
        return (os.system, ("touch pwned",))


def test_pickle_is_never_loaded(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "evil.skill"
    path.write_bytes(pickle.dumps(_Boom()))
    with pytest.raises(SkillFileError, match=r"evil\.skill"):
        Skill.load(path)
    torch.save({"x": _Boom()}, tmp_path / "evil.pt")
    with pytest.raises(SkillFileError):
        Skill.load(tmp_path / "evil.pt")
    assert not (tmp_path / "pwned").exists()


def test_skill_checks_readings(corridor_skill):
    skill, _ = corridor_skill
    with pytest.raises(ValueError, match="24 values"):
        skill.at_goal(np.ones(23))
    with pytest.raises(ValueError, match="finite"):
        skill.in_error(np.full(24, np.nan))
