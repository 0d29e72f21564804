"""Offline skill learning (paper, Sections 4 and 5): demonstrations in, a `Skill` and a report."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from learning import preprocess as pp
from learning.rbf import RBFNetwork
from learning.regions import ERROR, GOAL, RegionList
from learning.skill import Skill

DEFAULT_GOAL_ACCURACY = 0.1  # [m] where neither the task nor the user gives one


def _is_int(v: object) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


@dataclass(frozen=True)
class RBFConfig:
    """Settings of the resource-allocating construction and the gradient descent after it.

    dist_tol None: `sensor_resolution * sqrt(2 * n_x)`, the typical distance between two readings
    of the same situation under noise of that size, so closer states never get separate units.
    """

    dist_tol: float | None = None
    err_tol: float = 0.1  # fraction of the output range
    overlap: float = 0.5  # delta of the insertion width during construction
    lms_rate: float = 0.5
    epochs: int = 200
    lr: float = 0.005

    def __post_init__(self) -> None:
        if self.dist_tol is not None and not (math.isfinite(self.dist_tol) and self.dist_tol >= 0):
            raise ValueError(
                f"rbf.dist_tol: expected None or a finite value >= 0, got {self.dist_tol!r}"
            )
        if not (math.isfinite(self.err_tol) and self.err_tol >= 0):
            raise ValueError(f"rbf.err_tol: expected a finite value >= 0, got {self.err_tol!r}")
        if not 0 < self.overlap < 1:
            raise ValueError(f"rbf.overlap: expected 0 < overlap < 1, got {self.overlap!r}")
        if not (math.isfinite(self.lms_rate) and 0 <= self.lms_rate <= 1):
            raise ValueError(f"rbf.lms_rate: expected 0 <= lms_rate <= 1, got {self.lms_rate!r}")
        if not _is_int(self.epochs) or self.epochs < 0:
            raise ValueError(f"rbf.epochs: expected an integer >= 0, got {self.epochs!r}")
        if not (math.isfinite(self.lr) and self.lr >= 0):
            raise ValueError(f"rbf.lr: expected a finite value >= 0, got {self.lr!r}")


@dataclass(frozen=True)
class LearnConfig:
    """Every setting of offline learning, with the paper's values as defaults (Section 7)."""

    min_valid: int = 4  # MIN_S
    # Null-action threshold on ||u|| (Section 4.3); the paper's symbol, hence the name.
    delta_R: float = 0.05
    delta: float = 0.95  # share of sum ||u|| the relevant actions must reach (Section 4.1)
    r_plus: float = 0.7
    r_minus: float = 0.2
    d: int = 1  # reaction time t_r [samples]
    p: int = 0  # perceptual history [samples]
    action_weights: tuple[float, ...] = pp.DEFAULT_ACTION_WEIGHTS
    valid_lo: float = pp.VALID_LO
    valid_hi: float = pp.VALID_HI
    smoothing_epsilon: float = 0.25  # footnote 3
    # [m] widening of the e_S hyperinterval. None: `sensor_resolution` plus the longest
    # translation of one sample in the demonstrations (`translation`), the most a reading of a
    # wall facing its sensor can change in one sample at the demonstrated speeds, so that a
    # state one demonstrated step beyond every demonstrated one is still known. 0.1: the old
    # fixed margin.
    error_margin: float | None = None
    sensor_resolution: float = 0.05  # [m]
    # [m] desired positioning accuracy (Section 5: the t_S width is resolution + accuracy). One
    # number per task, the one its goal region uses: `experiments.learn` takes it from the task.
    # None: 0.1 m, for demonstrations with no task to say.
    goal_accuracy: float | None = None
    translation: tuple[int, ...] = (0, 1)  # the action components that move the robot (m)
    # A lost echo (valid_hi) in states, regions and distances: "raw", the maximum range as
    # read (the paper's); "farthest", the farthest valid reading the demonstrations gave on that
    # sensor: it says "far" without the metres nobody measured, which otherwise let one lost
    # echo outweigh every measured reading in the distance to a unit.
    lost_echo: str = "raw"
    # t_S: a cube around each demonstration's goal state ("cubes") or one around them all ("box")
    goal_shape: str = "cubes"
    action_lo: tuple[float, ...] | None = None  # None: from the demonstrations (and 0)
    action_hi: tuple[float, ...] | None = None
    critic_bounds: tuple[float, float] = (-1.0, 1.0)  # the range of the user's evaluation
    rbf: RBFConfig = field(default_factory=RBFConfig)
    seed: int = 0

    @property
    def accuracy(self) -> float:
        """The positioning accuracy in use (m): `goal_accuracy`, or 0.1 where none is given."""
        return DEFAULT_GOAL_ACCURACY if self.goal_accuracy is None else float(self.goal_accuracy)

    def margin(self, translation: float) -> float:
        """e_S's margin (m) given the longest demonstrated translation of one sample."""
        if self.error_margin is not None:
            return float(self.error_margin)
        return float(self.sensor_resolution + translation)

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> ValueError:
            return ValueError(f"{name}: expected {expected}, got {getattr(self, name)!r}")

        if not _is_int(self.min_valid) or self.min_valid < 0:
            raise bad("min_valid", "an integer >= 0 (MIN_S)")
        if not (math.isfinite(self.delta_R) and self.delta_R > 0):
            raise bad("delta_R", "a finite value > 0")
        if not 0 < self.delta <= 1:
            raise bad("delta", "0 < delta <= 1 (the paper uses 0.9 to 1)")
        for name in ("r_plus", "r_minus"):
            if not math.isfinite(getattr(self, name)):
                raise bad(name, "a finite reward")
        if not self.r_minus < self.r_plus:
            raise ValueError(
                f"r_minus, r_plus: expected r_minus < r_plus, got {self.r_minus!r}, {self.r_plus!r}"
            )
        for name in ("d", "p"):
            if not _is_int(getattr(self, name)) or getattr(self, name) < 0:
                raise bad(name, "an integer >= 0")
        w = self.action_weights
        if len(w) == 0 or not all(math.isfinite(x) and x > 0 for x in w):
            raise bad("action_weights", "one finite positive factor per action component")
        if not (0 <= self.valid_lo < self.valid_hi):
            raise ValueError(
                f"valid_lo, valid_hi: expected 0 <= lo < hi, "
                f"got {self.valid_lo!r}, {self.valid_hi!r}"
            )
        if not (math.isfinite(self.smoothing_epsilon) and self.smoothing_epsilon >= 0):
            raise bad("smoothing_epsilon", "a finite value >= 0")
        if self.error_margin is not None and not (
            isinstance(self.error_margin, int | float)
            and math.isfinite(self.error_margin)
            and self.error_margin > 0
        ):
            raise bad("error_margin", "None (derived) or a finite value > 0")
        for name in ("sensor_resolution", "goal_accuracy"):
            v = getattr(self, name)
            if name == "goal_accuracy" and v is None:
                continue
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise bad(name, "a finite value >= 0")
        if self.goal_shape not in pp.GOAL_SHAPES:
            raise bad("goal_shape", f"one of {list(pp.GOAL_SHAPES)}")
        if self.lost_echo not in ("raw", "farthest"):
            raise bad("lost_echo", "'raw' or 'farthest'")
        if not all(_is_int(i) and 0 <= i < len(w) for i in self.translation):
            raise bad("translation", f"indices of action components in 0..{len(w) - 1}")
        if self.sensor_resolution + self.accuracy <= 0:
            raise ValueError(
                "sensor_resolution, goal_accuracy: expected a positive sum (the t_S width)"
            )
        for name in ("action_lo", "action_hi"):
            v = getattr(self, name)
            if v is not None and (len(v) != len(w) or not all(math.isfinite(x) for x in v)):
                raise bad(name, f"None or {len(w)} finite bounds")
        if (
            self.action_lo is not None
            and self.action_hi is not None
            and any(a > b for a, b in zip(self.action_lo, self.action_hi, strict=True))
        ):
            raise ValueError(
                f"action_lo, action_hi: expected lo <= hi, got {self.action_lo}, {self.action_hi}"
            )
        lo, hi = self.critic_bounds
        if not (lo <= self.r_minus and self.r_plus <= hi and lo < hi):
            raise bad("critic_bounds", "(lo, hi) with lo <= r_minus < r_plus <= hi")
        if not isinstance(self.rbf, RBFConfig):
            raise bad("rbf", "an RBFConfig")
        if not _is_int(self.seed):
            raise bad("seed", "an integer")


@dataclass
class DemoReport:
    """What preprocessing did to one demonstration."""

    name: str
    samples: int  # T + 1
    states: int  # samples with a full history (t >= d + p)
    null_dropped: int  # ||u|| <= delta_R, before or after smoothing
    smoothed_pairs: int  # corrective motions averaged
    kept: int  # training samples for C_S and r_S
    r_plus: int  # of the kept samples, how many start with r+


@dataclass
class LearnReport:
    """What preprocessing kept and dropped, per file, and how large the networks came out."""

    demos: list[DemoReport]
    contributions: list[float]  # K_i
    relevant_actions: list[int]
    allowed: list[int]
    sensors: list[int]
    start_sensors: list[int]  # allowed sensors valid in the final state y(T) of every demo
    control_units: int
    critic_units: int
    goal_dims: list[int]  # sensor indices (of the full reading) t_S is defined over
    goal_indistinguishable: int
    dist_tol: float

    @property
    def kept(self) -> int:
        return sum(d.kept for d in self.demos)

    def to_dict(self) -> dict:
        out = asdict(self)
        out["kept"] = self.kept
        return out

    def __str__(self) -> str:
        lines = ["demonstration         samples  states  null  smoothed  kept  r+"]
        for d in self.demos:
            lines.append(
                f"{d.name[:20]:<20} {d.samples:>9} {d.states:>7} {d.null_dropped:>5} "
                f"{d.smoothed_pairs:>9} {d.kept:>5} {d.r_plus:>3}"
            )
        total = sum(d.samples for d in self.demos)
        lines.append(f"{'total':<20} {total:>9} {'':>7} {'':>5} {'':>9} {self.kept:>5}")
        k = ", ".join(f"K_{i}={c:.3f}" for i, c in enumerate(self.contributions))
        lines += [
            f"relevant actions: {self.relevant_actions} ({k})",
            f"sensors: {len(self.sensors)} of {len(self.allowed)} allowed: {self.sensors} "
            f"(start set from y(T): {self.start_sensors})",
            f"C_S: {self.control_units} units, r_S: {self.critic_units} units "
            f"for {self.kept} samples (dist_tol {self.dist_tol:.3f})",
            f"t_S over sensors {self.goal_dims}"
            + (
                f" ({self.goal_indistinguishable} state(s) indistinguishable from the goal)"
                if self.goal_indistinguishable
                else ""
            ),
        ]
        return "\n".join(lines)


Demo = tuple[np.ndarray, np.ndarray]


@dataclass
class TrainingSet:
    """What the networks of a skill learn from (Sections 2 and 4), and how it was obtained.

    `states` (N, n_x) are x(t) = (y(t-d), ..., y(t-d-p)) over the selected `sensors`;
    `control_targets` (N, |U|) the preprocessed actions on the relevant components `actions`;
    `critic_targets` (N,) the initial rewards r+ / r-. `percepts` holds every demonstration's
    readings over the selected sensors (for e_S and t_S), `report` the per-file counts.
    """

    states: np.ndarray
    control_targets: np.ndarray
    critic_targets: np.ndarray
    sensors: list[int]
    actions: list[int]
    allowed: list[int]
    start_sensors: list[int]
    contributions: list[float]
    percepts: list[np.ndarray]
    demos: list[DemoReport]
    action_lo: np.ndarray  # full-size action bounds (all components)
    action_hi: np.ndarray
    n_sensors: int
    n_actions: int
    # The longest translation of one sample in the demonstrations (m), before preprocessing.
    translation: float = 0.0
    # What a lost echo reads as, per selected sensor (LearnConfig.lost_echo "farthest"), or None.
    echo_cap: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        return int(self.states.shape[0])


def _check_demos(
    demos: Sequence[Demo], names: Sequence[str] | None, cfg: LearnConfig
) -> tuple[list[str], list[np.ndarray], list[np.ndarray]]:
    if len(demos) == 0:
        raise ValueError("demos: expected at least one demonstration, got none")
    names = [f"demo {k}" for k in range(len(demos))] if names is None else [str(n) for n in names]
    if len(names) != len(demos):
        raise ValueError(f"names: expected {len(demos)} names, got {len(names)}")
    min_samples = max(2, cfg.d + cfg.p + 1)
    ys, us = [], []
    for name, demo in zip(names, demos, strict=True):
        if not isinstance(demo, tuple | list) or len(demo) != 2:
            raise ValueError(f"{name}: expected a (readings, actions) pair")
        y, u = pp.check_demonstration(demo[0], demo[1], name, min_samples)
        ys.append(y)
        us.append(u)
    n, m = ys[0].shape[1], us[0].shape[1]
    for name, y, u in zip(names, ys, us, strict=True):
        if y.shape[1] != n or u.shape[1] != m:
            raise ValueError(
                f"{name}: expected {n} sensors and {m} action components like {names[0]}, "
                f"got {y.shape[1]} and {u.shape[1]}"
            )
    if len(cfg.action_weights) != m:
        raise ValueError(
            f"config.action_weights: expected {m} factors (one per component), "
            f"got {len(cfg.action_weights)}"
        )
    return names, ys, us


def _config(config: LearnConfig | None) -> LearnConfig:
    cfg = LearnConfig() if config is None else config
    if not isinstance(cfg, LearnConfig):
        raise TypeError(f"config: expected a LearnConfig, got {type(cfg).__name__}")
    return cfg


def training_set(
    demos: Sequence[Demo],
    allowed: Sequence[int] | None = None,
    config: LearnConfig | None = None,
    names: Sequence[str] | None = None,
) -> TrainingSet:
    """Preprocess demonstrations (readings (T+1, n), actions (T+1, m)) of one skill.

    Order as in the paper: relevant actions (4.1) and relevant sensors (4.2, Figure 4) over all
    demonstrations together; per demonstration the states (Section 2), null-action removal and
    smoothing (4.3; a smoothed pair whose mean is itself a null action is dropped too, so no
    target has ||u|| <= delta_R), initial rewards (4.4). `allowed` is the set A (None: every
    sensor). The baselines learn from the same set.
    """
    cfg = _config(config)
    names, ys, us = _check_demos(demos, names, cfg)
    n, m = ys[0].shape[1], us[0].shape[1]
    weights = np.asarray(cfg.action_weights)
    A = pp.check_allowed(allowed, n)

    all_u = np.concatenate(us)
    K = pp.action_contributions(all_u, weights)
    U = pp.relevant_actions(all_u, weights, cfg.delta)
    R = pp.select_sensors_combined(ys, A, cfg.min_valid, cfg.valid_lo, cfg.valid_hi)
    start = pp.start_set(ys, A, cfg.valid_lo, cfg.valid_hi)

    cap = echo_cap([y[:, R] for y in ys], cfg) if cfg.lost_echo == "farthest" else None
    X_parts, U_parts, r_parts, reports, percepts = [], [], [], [], []
    for name, y, u in zip(names, ys, us, strict=True):
        ysel = y[:, R]
        # What the networks and regions see; validity (the rewards' sensors) is the raw reading's.
        seen = ysel if cap is None else np.where(ysel >= cfg.valid_hi, cap, ysel)
        percepts.append(seen)
        states, t = pp.make_states(seen, cfg.d, cfg.p)
        rewards = pp.initial_rewards(ysel, cfg.r_plus, cfg.r_minus, cfg.valid_lo, cfg.valid_hi)
        rewards = rewards[t - cfg.d]  # r of y(t-d), the reading the action answered
        try:
            keep = pp.remove_null_actions(u[t], cfg.delta_R, weights, U)
        except pp.NullActionsError as e:
            raise pp.NullActionsError(f"{name}: {e}") from None
        smoothed, pairs = pp.smooth_corrections(u[t][keep], cfg.smoothing_epsilon, U)
        # A wrong move undone exactly averages to a null action: not something to learn.
        moving = pp.action_norm(smoothed, weights, U) > cfg.delta_R
        X_parts.append(states[keep][moving])
        U_parts.append(smoothed[moving][:, U])
        r_parts.append(rewards[keep][moving])
        reports.append(
            DemoReport(
                name=name,
                samples=int(y.shape[0]),
                states=int(t.size),
                null_dropped=int((~keep).sum() + (~moving).sum()),
                smoothed_pairs=len(pairs),
                kept=int(moving.sum()),
                r_plus=int((rewards[keep][moving] == cfg.r_plus).sum()),
            )
        )
    X = np.concatenate(X_parts)
    if X.shape[0] == 0:
        raise pp.NullActionsError(
            "demos: no sample is left after removing null actions and undone moves; "
            "lower delta_R or check the action units"
        )
    a_lo = (
        np.minimum(all_u.min(axis=0), 0.0)
        if cfg.action_lo is None
        else np.asarray(cfg.action_lo, float)
    )
    a_hi = (
        np.maximum(all_u.max(axis=0), 0.0)
        if cfg.action_hi is None
        else np.asarray(cfg.action_hi, float)
    )
    return TrainingSet(
        states=X,
        control_targets=np.concatenate(U_parts),
        critic_targets=np.concatenate(r_parts),
        sensors=R,
        actions=U,
        allowed=A,
        start_sensors=start,
        contributions=[float(k) for k in K],
        percepts=percepts,
        demos=reports,
        action_lo=a_lo,
        action_hi=a_hi,
        n_sensors=n,
        n_actions=m,
        translation=float(np.linalg.norm(all_u[:, list(cfg.translation)], axis=1).max()),
        echo_cap=cap,
    )


def echo_cap(readings: Sequence[np.ndarray], cfg: LearnConfig) -> np.ndarray:
    """Per sensor, the farthest valid reading over the demonstrations (valid_hi where none)."""
    y = np.concatenate(readings)
    valid = (y >= cfg.valid_lo) & (y < cfg.valid_hi)
    farthest = np.where(valid, y, -np.inf).max(axis=0)
    return np.where(np.isfinite(farthest), farthest, cfg.valid_hi)


def build_networks(
    data: TrainingSet, config: LearnConfig | None = None
) -> tuple[RBFNetwork, RBFNetwork, float]:
    """C_S and r_S from a training set (Section 5); returns (control, critic, dist_tol)."""
    cfg = _config(config)
    X = data.states
    dist_tol = (
        cfg.rbf.dist_tol
        if cfg.rbf.dist_tol is not None
        else cfg.sensor_resolution * math.sqrt(2 * X.shape[1])
    )
    common = dict(
        dist_tol=dist_tol,
        err_tol=cfg.rbf.err_tol,
        overlap=cfg.rbf.overlap,
        lms_rate=cfg.rbf.lms_rate,
        epochs=cfg.rbf.epochs,
        lr=cfg.rbf.lr,
        seed=cfg.seed,
    )
    U = data.actions
    control = RBFNetwork.build(
        X, data.control_targets, out_lo=data.action_lo[U], out_hi=data.action_hi[U], **common
    )
    critic = RBFNetwork.build(
        X,
        data.critic_targets[:, None],
        out_lo=[cfg.critic_bounds[0]],
        out_hi=[cfg.critic_bounds[1]],
        **common,
    )
    return control, critic, float(dist_tol)


def criteria(
    data: TrainingSet, config: LearnConfig | None = None
) -> tuple[RegionList, RegionList, pp.GoalDescription]:
    """t_S (a hypercube around the goal states) and e_S (the encountered states), Section 5."""
    cfg = _config(config)
    dim = len(data.sensors)
    error = RegionList(dim, default=ERROR)
    margin = cfg.margin(data.translation)
    e_lo, e_hi = pp.encountered_interval(np.concatenate(data.percepts), margin)
    error.insert(e_lo, e_hi, None)
    g = pp.goal_region(
        data.percepts,
        cfg.sensor_resolution,
        cfg.accuracy,
        cfg.valid_lo,
        cfg.valid_hi,
        cfg.goal_shape,
    )
    goal = RegionList(dim, default=None)
    for lo, hi in zip(g.lo, g.hi, strict=True):
        goal.insert(lo, hi, GOAL)
    return goal, error, g


def learn_skill(
    demos: Sequence[Demo],
    allowed: Sequence[int] | None = None,
    config: LearnConfig | None = None,
    names: Sequence[str] | None = None,
) -> tuple[Skill, LearnReport]:
    """Learn one skill from several demonstrations (readings (T+1, n), actions (T+1, m)) of it.

    `training_set` (Sections 2 and 4), then `build_networks` (C_S and r_S, Section 5) and
    `criteria` (e_S around every state seen, t_S around the goal states). `allowed` is the set A
    (None: every sensor).
    """
    cfg = _config(config)
    data = training_set(demos, allowed, cfg, names)
    control, critic, dist_tol = build_networks(data, cfg)
    goal, error, g = criteria(data, cfg)
    R = data.sensors
    report = LearnReport(
        demos=data.demos,
        contributions=data.contributions,
        relevant_actions=data.actions,
        allowed=data.allowed,
        sensors=R,
        start_sensors=data.start_sensors,
        control_units=control.n_units,
        critic_units=critic.n_units,
        goal_dims=[R[i] for i in g.dims],
        goal_indistinguishable=g.indistinguishable,
        dist_tol=dist_tol,
    )
    skill = Skill(
        control=control,
        critic=critic,
        goal=goal,
        error=error,
        sensors=R,
        actions=data.actions,
        n_sensors=data.n_sensors,
        n_actions=data.n_actions,
        d=cfg.d,
        p=cfg.p,
        action_weights=tuple(cfg.action_weights),
        action_lo=data.action_lo,
        action_hi=data.action_hi,
        echo_cap=data.echo_cap,
        lost_echo=cfg.valid_hi,
        info={
            "config": asdict(cfg),
            "report": report.to_dict(),
            # The widths t_S and e_S were built with, for the regions refinement adds to them.
            "criteria": {
                "sensor_resolution": float(cfg.sensor_resolution),
                "goal_half_width": float(cfg.sensor_resolution + cfg.accuracy),
                "error_margin": cfg.margin(data.translation),
            },
        },
    )
    return skill, report
