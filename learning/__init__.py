"""The paper's skill acquisition method on plain arrays: preprocessing, RBF networks, region lists.

Nothing in this package imports MuJoCo or `priamos_mj`; skills are applied against any
`dm_env.Environment`, so the same code runs on a real robot's logs.
"""

from learning.pipeline import LearnConfig, LearnReport, learn_skill
from learning.rbf import RBFNetwork
from learning.regions import RegionList
from learning.skill import Skill, SkillFileError

__all__ = [
    "LearnConfig",
    "LearnReport",
    "RBFNetwork",
    "RegionList",
    "Skill",
    "SkillFileError",
    "learn_skill",
]
