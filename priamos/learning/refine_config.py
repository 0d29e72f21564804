"""The settings of online refinement (paper, Section 6) and their checks, in `RefineConfig`."""

from __future__ import annotations

import math
from dataclasses import dataclass

from priamos.learning.skill import Skill


def _finite(name: str, v: float, lo: float = -math.inf, hi: float = math.inf) -> None:
    if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name}: expected a finite number in [{lo}, {hi}], got {v!r}")


KNOWN_REGIONS = ("grow", "cube")  # what a wrong e_S makes known (`RefineConfig.known_region`)


@dataclass(frozen=True)
class RefineConfig:
    """Every setting of refinement, with the principle each default follows.

    r_min: novelty threshold on C_S's (and r_S's) raw activations. Default = delta: a state is
        new when it lies farther from every centre than that centre's own neighbour does (each
        unit gives its nearest neighbour the activation delta after offline learning).
    delta: overlap of a new unit with its nearest centre; the offline construction's 0.5.
    eta0: the adaptation rate at the last step; 0.5 moves C_S halfway toward the executed action
        there (a full step would copy one noisy action).
    gamma: discount of the rate back in time; 0.95 halves it over 13.5 samples, about 2.7 m at the
        demonstrations' 0.2 m steps: the length of the corner manoeuvre.
    critic_rate: r_S's rate toward the evaluation, discounted with gamma as well.
    explore_max, explore_min: spread s of the SRV unit per relevant component in action units
        (m, m, rad); s = explore_min + (explore_max - explore_min) * (1 - r_hat), r_hat the
        critic's expectation scaled to [0, 1]. 5 cm and 5 degrees: the teacher's smallest
        deliberate key steps (6 cm, 5 degrees), so exploration tries corrections of that size.
    explore, extend, adapt: switch exploration, insertion of units, adaptation on or off.
    adapt_after_abort: adapt C_S and r_S after an abort too (see `priamos.learning.refine`'s
    docstring).
    ask_user_action: a new unit's action is asked of the user instead of cloned (reported apart).
    max_resumes: how many wrong criteria one trial may correct and go on from.
    max_steps: actions per trial at most (the user's patience is the real limit).
    goal_half_width: half-width of a goal region inserted by rule 1, in metres of reading.
        None: the skill's own t_S cube's (sensor resolution + the task's positioning accuracy,
        `skill.info["criteria"]`). It bounds the dimensions t_S describes goals by
        (`goal_dimensions`).
    error_half_width: half-width of an error region inserted by rule 1, on every dimension.
        None: the sensor resolution, as for an exclusion: the state the user called an error,
        and what the sensors cannot tell from it, and no more (an error region as wide as a
        goal cube reaches across a docking bay's 12 cm of play into the goal itself).
    exclusion_half_width: half-width of an unlabelled region that corrects a wrong t_S, on the
        dimensions t_S describes goals by: the sensor resolution, the smallest difference in a
        reading that tells two states apart.
    known_margin: how far past the final state a wrong e_S grows the known interval (or the
        half-width of the known cube, `known_region="cube"`). None: e_S's own margin
        (`skill.info["criteria"]`).
    known_region: what a wrong e_S makes known. "cube" (the default, the paper's Section 6: "a
        new unlabelled region covering the current state is inserted, thereby excluding a part
        of the old region from the error ... criterion"): an unlabelled cube around the final
        state alone. "grow", the earlier set-up: the known interval grows to include the final
        state, so every state between the demonstrated ones and it becomes known too, and the
        next run drives on through states no one called safe.
    goal_from_run: a rule-1 goal region is built from the whole run as Section 5 builds t_S from a
        demonstration (dimensions chosen to tell the final state from the run's other states),
        instead of a cube on the dimensions of the initial t_S.
    seed: seeds the exploration.
    """

    r_min: float = 0.5
    delta: float = 0.5
    eta0: float = 0.5
    gamma: float = 0.95
    critic_rate: float = 0.5
    explore_max: tuple[float, ...] = (0.05, 0.05, math.radians(5.0))
    explore_min: tuple[float, ...] = (0.0, 0.0, 0.0)
    explore: bool = True
    extend: bool = True
    adapt: bool = True
    adapt_after_abort: bool = True
    ask_user_action: bool = False
    max_resumes: int = 5
    max_steps: int = 200
    goal_half_width: float | None = None
    error_half_width: float | None = None
    exclusion_half_width: float = 0.05
    known_margin: float | None = None
    known_region: str = "cube"
    goal_from_run: bool = False
    # What a region t_S gains in refinement (a rule-1 goal region, an exclusion) bounds: "goal",
    # the dimensions t_S describes goals by (the terms of its initial cubes); "all", every
    # selected sensor, a region around the final state as a whole.
    region_dims: str = "goal"
    seed: int = 0

    def __post_init__(self) -> None:
        _finite("r_min", self.r_min, 0.0, 1.0)
        if not 0.0 < self.delta < 1.0:
            raise ValueError(f"delta: expected 0 < delta < 1, got {self.delta!r}")
        _finite("eta0", self.eta0, 0.0, 1.0)
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma: expected 0 < gamma <= 1, got {self.gamma!r}")
        _finite("critic_rate", self.critic_rate, 0.0, 1.0)
        for name in ("explore_max", "explore_min"):
            v = getattr(self, name)
            if not all(isinstance(s, int | float) and math.isfinite(s) and s >= 0 for s in v):
                raise ValueError(f"{name}: expected finite spreads >= 0, got {v!r}")
        if len(self.explore_max) != len(self.explore_min) or any(
            a < b for a, b in zip(self.explore_max, self.explore_min, strict=True)
        ):
            raise ValueError(
                f"explore_max, explore_min: expected equal lengths and max >= min, got "
                f"{self.explore_max!r}, {self.explore_min!r}"
            )
        for name in ("max_resumes", "max_steps", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name}: expected an integer >= 0, got {v!r}")
        if self.known_region not in KNOWN_REGIONS:
            raise ValueError(
                f"known_region: expected one of {KNOWN_REGIONS}, got {self.known_region!r}"
            )
        if self.region_dims not in ("goal", "all"):
            raise ValueError(f"region_dims: expected 'goal' or 'all', got {self.region_dims!r}")
        for name in ("goal_half_width", "error_half_width", "exclusion_half_width", "known_margin"):
            v = getattr(self, name)
            if v is None and name != "exclusion_half_width":
                continue
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a finite value > 0 (m), got {v!r}")

    def widths(self, skill: Skill) -> dict[str, float]:
        """The half-widths and margin in use for `skill`: set here, else the skill's own."""
        built = skill.info.get("criteria", {})
        resolution = float(built.get("sensor_resolution", self.exclusion_half_width))
        pick = {
            "goal": (self.goal_half_width, built.get("goal_half_width", 0.15)),
            "error": (self.error_half_width, resolution),
            "known": (self.known_margin, built.get("error_margin", 0.1)),
        }
        out = {k: float(default if v is None else v) for k, (v, default) in pick.items()}
        return {**out, "exclusion": float(self.exclusion_half_width)}
