"""The paper's skill acquisition method on plain arrays: preprocessing, RBF networks, region lists.

Nothing in this package imports MuJoCo or `priamos`; skills are applied against any
`dm_env.Environment`, so the same code runs on a real robot's logs.

Modules, one idea each:
- offline learning (Sections 4 and 5): `preprocess` (states, relevant actions and sensors, null
  actions, initial rewards), `training_set` (demonstrations to what C_S and r_S learn from),
  `rbf` (the networks), `regions` (region lists), `criteria` (how t_S and e_S are made),
  `learn_config` (its settings), `learn_report` (what it tells back), `pipeline` (the steps run
  in order: `learn_skill`);
- the skill: `skill` (S = (C_S, r_S, t_S, e_S) and its file), `files` (atomic writes), `apply`
  (running a skill in a dm_env), `anatomy` (what the skill knew of how a run ended);
- refinement (Section 6): `refine` (the trials), `refine_config` (its settings), `user` (what
  the user is asked, how a trial ends), `adaptation` (how C_S and r_S change), `trial_record`
  (what a trial recorded).
"""

from priamos.learning.learn_config import LearnConfig
from priamos.learning.learn_report import LearnReport
from priamos.learning.pipeline import learn_skill
from priamos.learning.rbf import RBFNetwork
from priamos.learning.regions import RegionList
from priamos.learning.skill import Skill, SkillFileError

__all__ = [
    "LearnConfig",
    "LearnReport",
    "RBFNetwork",
    "RegionList",
    "Skill",
    "SkillFileError",
    "learn_skill",
]
