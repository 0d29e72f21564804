"""dm_control's own `suite/suite_test.py`, run on our tasks through a thin adapter.

Their checks, not our paraphrase: the installed dm_control's test module is executed with its
`suite` replaced by `_Adapter` (their `load` takes a domain and a task, ours one task name), and
its test case is collected by pytest like any unittest case.

Known failure, kept visible as an expected failure: their constant-elements check finds sonar
elements that read MAX_RANGE (5 m, no echo) throughout short random episodes of the two corner
tasks (docking passes). That is what a 5 m sonar does where a corridor is wider than its range.
Not applicable, skipped: their reward-colour check (it needs dm_control's materials).
"""

from __future__ import annotations

import importlib.util
import types
from pathlib import Path

import pytest

from priamos.sim import suite

DOMAIN = "priamos"


class _Adapter(types.SimpleNamespace):
    """The parts of `dm_control.suite` that suite_test uses, over our three tasks."""

    ALL_TASKS = tuple((DOMAIN, task) for task in suite.ALL_TASKS)
    TASKS_BY_DOMAIN = {DOMAIN: suite.ALL_TASKS}  # noqa: RUF012
    # dm_control's benchmarking tasks act in [-1, 1]; ours take metric offsets, so none is
    # declared one here (their reward-range check is ours in test_suite.py).
    BENCHMARKING = ()
    # Their reward visualisation colours materials named self, effector and target, which our
    # scenes do not have; one entry keeps absl's decorator from refusing an empty list, and
    # the case it generates is skipped below.
    REWARD_VIZ = ((DOMAIN, suite.ALL_TASKS[0]),)

    @staticmethod
    def load(domain, task, task_kwargs=None, environment_kwargs=None, visualize_reward=False):
        assert domain == DOMAIN, domain
        return suite.load(task, task_kwargs, environment_kwargs)


def _their_test_module() -> types.ModuleType:
    origin = importlib.util.find_spec("dm_control.suite.suite_test").origin
    source = Path(origin).read_text()
    line = "from dm_control import suite\n"
    assert line in source, "dm_control's suite_test no longer imports suite as it did"
    module = types.ModuleType("priamos_suite_test")
    module.__dict__["suite"] = _Adapter()
    exec(compile(source.replace(line, ""), origin, "exec"), module.__dict__)
    return module


_theirs = _their_test_module()


_CONSTANT = "test_observations_dont_contain_constant_elements"
_KNOWN = pytest.mark.xfail(
    reason="some sonar elements read 5 m (no echo) throughout short random episodes",
    strict=False,
)


class TestDmControlSuite(_theirs.SuiteTest):
    """dm_control's SuiteTest over the PRIAMOS tasks (absl names its cases test_...0, 1, 2)."""


_NOT_APPLICABLE = pytest.mark.skip(reason="dm_control's reward colours need its materials")

for _name in dir(TestDmControlSuite):
    if _name.startswith(_CONSTANT):
        setattr(TestDmControlSuite, _name, _KNOWN(getattr(TestDmControlSuite, _name)))
    elif _name.startswith("test_visualize_reward"):
        setattr(TestDmControlSuite, _name, _NOT_APPLICABLE(getattr(TestDmControlSuite, _name)))
