"""The paper's method against what a researcher would use instead (`priamos compare`, the
command in `priamos.cli.commands.compare`).

Per seed and task, from the same demonstration files (recorded as `priamos replicate` does: 10
in the T corner, 2 for docking; the corner skill serves corner_t and, unknown to it, corner_l):
- `rbf`: the skill as learned, no refinement;
- `rbf+refine`: after the refinement trials (4, the paper's) with the simulated user, as
  `priamos refine` runs them (`priamos.experiments.suite_refinement.refine_in_suite`), exploration
  off after;
- `bc-mlp`: a small torch MLP trained on C_S's training set
(`priamos.learning.pipeline.training_set`:
  the same states x(t) = y(t-d) over the same selected sensors, the same relevant actions);
- `bc-mlp+dagger`: that MLP with DAgger relabelling by the scripted teacher over as many runs as
  the refinement had trials, from the same start poses (an upper reference: a teacher in the
  loop, which the paper's user is not);
- `ppo`: stable-baselines3's PPO from the user's evaluation alone (optional extra `[rl]`),
  measured after as many runs as the refinement used and at checkpoints up to a budget.

The same observation for all (the sonar, as x(t) over the skill's selected sensors), the same
1 s sample period, the same starts (`priamos.experiments.suite_refinement.trial_seed(seed, 100 +
j)`), the
task not ending at the goal. Termination: the skill's t_S and e_S for rbf; the MLPs and PPO are
given the same skill's t_S (an action regressor has no stop of its own) and no e_S, which can
only end a run as a failure; otherwise a collision or the time limit ends the run. Success: the
method's own stop (t_S) ended the run with the true pose in the goal region and no collision.

`config` holds the settings (`CompareConfig`), `methods` the methods and one seed in one task
(`compare_task`), `report` the pooled figures and the three files, `runner` many seeds on a
backend (`compare`).
"""

from priamos.experiments.comparison.config import (
    LEARNED_IN,
    METHODS,
    PPO_OFFSET,
    START_OFFSET,
    TASKS,
    CompareConfig,
)
from priamos.experiments.comparison.methods import (
    METHOD_FUNCTIONS,
    compare_task,
    demonstrations,
    evaluate,
    evaluate_policy,
    expert,
    method_bc,
    method_dagger,
    method_ppo,
    method_rbf,
    method_rbf_refine,
    run_policy,
    run_skill,
)
from priamos.experiments.comparison.report import markdown, plot, pooled, summarize, write_outputs
from priamos.experiments.comparison.runner import compare, run_jobs

__all__ = [
    "LEARNED_IN",
    "METHODS",
    "METHOD_FUNCTIONS",
    "PPO_OFFSET",
    "START_OFFSET",
    "TASKS",
    "CompareConfig",
    "compare",
    "compare_task",
    "demonstrations",
    "evaluate",
    "evaluate_policy",
    "expert",
    "markdown",
    "method_bc",
    "method_dagger",
    "method_ppo",
    "method_rbf",
    "method_rbf_refine",
    "plot",
    "pooled",
    "run_jobs",
    "run_policy",
    "run_skill",
    "summarize",
    "write_outputs",
]
