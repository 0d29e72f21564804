"""`priamos rates`: two real replications arm by arm, Welch's interval against scipy's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from priamos.cli import main as cli
from priamos.experiments.replication.rates import load_results, rates_against, seed_rates
from priamos.experiments.statistics import difference_interval

TINY = ["--tables", "3", "--trials", "1", "--starts", "2", "--no-rerun", "--workers", "1"]


@pytest.fixture(scope="module")
def two_steps(tmp_path_factory) -> tuple[Path, Path]:
    """Docking over seeds 0-2 at the model's step and at the fine 5 ms one."""
    root = tmp_path_factory.mktemp("rates")
    folders = root / "model_step", root / "fine_step"
    for folder, extra in zip(folders, ([], ["--physics-step", "0.005"]), strict=True):
        with pytest.raises(SystemExit) as done:
            cli.main(["replicate", "--out", str(folder), "--seed-list", "0,1,2", *TINY, *extra])
        assert done.value.code == 0
    return folders


def test_welch_interval_is_scipys():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1, 30), rng.uniform(0.1, 1, 25)
    d = difference_interval(a, b)
    ci = stats.ttest_ind(b, a, equal_var=False).confidence_interval(0.95)
    assert d["difference"] == pytest.approx(b.mean() - a.mean())
    assert (d["lo"], d["hi"]) == pytest.approx((ci.low, ci.high), rel=1e-9)
    same = difference_interval([0.5, 0.5], [0.5, 0.5])
    assert same == {"difference": 0.0, "lo": 0.0, "hi": 0.0}
    with pytest.raises(ValueError, match="at least 2 values"):
        difference_interval([0.5], [0.5, 0.6])


def test_rates_sets_each_arm_of_one_replication_against_another(two_steps, priamos_cli):
    a, b = (load_results(f) for f in two_steps)
    rows = rates_against([a, b])
    arms = {
        "unrefined": ("before",),
        "refined": ("after",),
        "refined, user's actions": ("user_actions", "after"),
        "own demonstrations' starts, unrefined": ("reproduction",),
    }
    assert [r["arm"] for r in rows] == list(arms)

    def arm(results, keys):
        node = results["3"]["summary"]
        for key in keys:
            node = node[key]
        return node

    for row in rows:
        first, second = row["runs"]
        assert first["seeds"] == second["seeds"] == 3
        x, y = (seed_rates(arm(r, arms[row["arm"]])) for r in (a, b))
        assert first["rate"] == pytest.approx(x.mean()) and second["rate"] == pytest.approx(
            y.mean()
        )
        if x.std() + y.std() > 0:
            assert second["difference"] == pytest.approx(y.mean() - x.mean())
            assert second["lo"] <= second["difference"] <= second["hi"]
        assert second["differs"] == (not second["lo"] <= 0 <= second["hi"])
    code, out, err = priamos_cli("rates", *map(str, two_steps))
    assert code == 0, err
    assert out.splitlines()[0] == f"| table | arm | {two_steps[0]} | {two_steps[1]} |"
    assert "| 3 | refined | " in out
    # Against itself every difference is 0.
    same = rates_against([a, a])
    assert all(r["runs"][1]["difference"] == 0.0 for r in same)


def test_bad_folders_are_named(two_steps, tmp_path, priamos_cli):
    code, _, err = priamos_cli("rates", str(two_steps[0]))
    assert code == 2 and "at least two folders" in err
    code, _, err = priamos_cli("rates", str(two_steps[0]), str(tmp_path))
    assert code == 2 and f"{tmp_path}: no results.json" in err
    broken = tmp_path / "results.json"
    broken.write_text("{not json")
    code, _, err = priamos_cli("rates", str(two_steps[0]), str(broken))
    assert code == 2 and "not a readable results.json" in err
    broken.write_text(json.dumps({"config": {}}))
    code, _, err = priamos_cli("rates", str(two_steps[0]), str(broken))
    assert code == 2 and "expected a replication's results" in err
