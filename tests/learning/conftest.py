"""Shared fixtures: corridor demonstrations and a skill learned from them (built once)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from _corridor import demonstrate

from priamos.learning.learn_config import LearnConfig, RBFConfig
from priamos.learning.pipeline import learn_skill

FAST = LearnConfig(rbf=RBFConfig(epochs=50))


@pytest.fixture(scope="session")
def corridor_demos():
    return [demonstrate(seed) for seed in range(6)]


@pytest.fixture(scope="session")
def corridor_skill(corridor_demos):
    skill, report = learn_skill(corridor_demos, config=FAST)
    return skill, report
