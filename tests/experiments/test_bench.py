"""The benchmark reports ratios measured in one run: schema and sanity, no timing assertions."""

import json
import math

import pytest

from priamos.cli import main as cli
from priamos.experiments import bench
from priamos.experiments.bench import report as bench_report
from priamos.sim import suite


@pytest.fixture(scope="module")
def result():
    # Few repeats, one task, two demonstrations: the schema is the same, the run short.
    return bench.run_bench(
        repeats=bench.MIN_REPEATS, tasks=["corner_t"], demonstrations=2, replication=False
    )


def test_every_ratio_is_a_finite_positive_number(result):
    ratios = result["ratios"]
    assert set(ratios) == {
        "env_step_over_physics",
        "batch_over_physics",
        "sonar_over_physics",
        "laser_over_physics",
        "rbf_forward_batch_over_loop",
        "skill_step_over_physics",
        "learn_over_physics",
    }
    per_task = ("env_step_over_physics", "batch_over_physics")
    for name in per_task:
        assert set(ratios[name]) == {"corner_t"}
    values = [v for name in per_task for v in ratios[name].values()]
    values += [v for k, v in ratios.items() if k not in per_task]
    for value in values:
        assert isinstance(value, float) and math.isfinite(value) and value > 0


def test_the_step_and_the_sonar_are_also_timed_as_before(result):
    before = result["before_ratios"]
    assert set(before) == {
        "env_step_over_physics",
        "batch_over_physics",
        "sonar_over_physics",
        "skill_step_over_physics",
    }
    assert set(before["env_step_over_physics"]) == {"corner_t"}
    seconds = result["seconds_this_machine"]
    for value, figure in [
        (before["env_step_over_physics"]["corner_t"], seconds["env_step_over_physics"]["corner_t"]),
        (before["batch_over_physics"]["corner_t"], seconds["batch_over_physics"]["corner_t"]),
        (before["sonar_over_physics"], seconds["sonar_over_physics"]),
    ]:
        assert isinstance(value, float) and math.isfinite(value) and value > 0
        assert figure["before_ratio"] == value and figure["before_numerator_s"] > 0
    # The report shows both columns.
    line = next(
        row for row in bench.format_report(result).splitlines() if row.startswith("sonar_over")
    )
    assert f"{before['sonar_over_physics']:.3f}" in line
    assert f"{result['ratios']['sonar_over_physics']:.3f}" in line


def test_schema_names_repeats_versions_times_and_the_profile(result):
    assert result["schema"] == bench.SCHEMA
    assert result["repeats"] == bench.MIN_REPEATS
    assert set(result["targets"]) == {
        "env_step_over_physics",
        "sonar_over_physics",
        "laser_over_physics",
        "replicate_over_physics",
    }
    assert result["targets_at_least"] == {"parallel_speedup": 1.8}
    for name in ("python", "mujoco", "numpy", "torch"):
        assert result["versions"][name]
    seconds = result["seconds_this_machine"]
    figures = [seconds["env_step_over_physics"]["corner_t"]]
    figures += [seconds[k] for k in ("sonar_over_physics", "laser_over_physics")]
    figures += [seconds["learn_over_physics"]]
    figures += [seconds["rbf_forward_batch_over_loop"], seconds["skill_step_over_physics"]]
    for figure in figures:
        assert figure["numerator_s"] > 0 and figure["denominator_s"] > 0
    period_steps = round(1.0 / suite.load("corner_t").physics.timestep())  # 125 at 8 ms
    step = seconds["env_step_over_physics"]["corner_t"]
    assert step["sub_steps"] == period_steps
    # Over the fixed 5 ms reference too: the same step's time over the fine model's period.
    assert step["fine_physics_s"] > 0
    assert step["over_fine_physics"] == pytest.approx(
        step["numerator_s"] / step["fine_physics_s"], rel=0.5
    )
    assert f"a fixed reference: corner_t {step['over_fine_physics']:.3f}" in bench.format_report(
        result
    )
    assert seconds["learn_over_physics"]["demonstrations"] == 2
    assert result["profile_corner_t_control_step"]
    for entry in result["profile_corner_t_control_step"]:
        assert entry["function"] and entry["calls_per_step"] > 0
    # Figures not measured in this run are left out, not filled with placeholders.
    assert not set(bench.REPLICATION_FIGURES) & set(ratios_and_seconds(result))
    json.dumps(result)  # what --out writes


def ratios_and_seconds(result):
    return {*result["ratios"], *result["seconds_this_machine"]}


def test_the_batch_is_timed_over_the_physics_of_its_own_sub_steps(result):
    batch = result["seconds_this_machine"]["batch_over_physics"]["corner_t"]
    assert batch["starts"] == 20 and batch["skill_learned_in"] == "corner_t"
    assert batch["sub_steps"] >= 20 * 125  # every start ran at least one 1 s period of 8 ms
    assert any(
        row.startswith("batch_over_physics") for row in bench.format_report(result).splitlines()
    )


def test_report_is_a_table_that_names_the_missing_figures(result):
    text = bench.format_report(result)
    assert "env_step_over_physics" in text and "corner_t" in text
    assert "not measured (--no-replication)" in text and "replicate_over_physics" in text
    assert "where one control step of corner_t goes" in text


@pytest.mark.parametrize("speedup, mark", [(1.98, ">=1.8 ok"), (1.5, ">=1.8 under")])
def test_the_parallel_speedup_is_held_to_its_floor(result, speedup, mark):
    seconds = {
        **result["seconds_this_machine"],
        "replicate_over_physics": {
            "ratio": 30.0, "numerator_s": 3.0, "denominator_s": 0.1, "sub_steps": 200
        },
        "parallel_speedup": {"ratio": speedup, "numerator_s": 1.0, "denominator_s": 1.0},
    }  # fmt: skip
    text = bench.format_report({**result, "seconds_this_machine": seconds})
    (line,) = [row for row in text.splitlines() if row.startswith("parallel_speedup")]
    assert mark in line


@pytest.mark.parametrize("repeats", [0, 4])
def test_fewer_than_five_repeats_are_refused_before_any_work(repeats, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["bench", "--repeats", str(repeats)])
    assert exit_info.value.code == 2  # argparse's status for a bad option
    err = capsys.readouterr().err
    assert f"argument --repeats: expected an integer >= 5, got {repeats}" in err


def test_out_naming_a_folder_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit):
        cli.main(["bench", "--out", str(tmp_path)])
    assert "--out must name a file" in capsys.readouterr().err


def test_out_gets_the_json_and_stdout_the_table(result, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(bench_report, "run_bench", lambda repeats, tasks, replication: result)
    out = tmp_path / "new" / "bench.json"
    assert cli.run(["bench", "--repeats", "5", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == json.loads(json.dumps(result))
    assert "env_step_over_physics" in capsys.readouterr().out


@pytest.mark.slow
def test_replication_figures_are_finite_positive_ratios():
    figures = bench.replication_figures(seeds=2)
    assert set(figures) == set(bench.REPLICATION_FIGURES)
    for figure in figures.values():
        assert math.isfinite(figure["ratio"]) and figure["ratio"] > 0
        assert figure["numerator_s"] > 0 and figure["denominator_s"] > 0
    # A seed records, learns, refines and evaluates: many control periods of 200 sub-steps.
    assert figures["replicate_over_physics"]["sub_steps"] > 200 * 500
    # The fixed reference spans the seed's simulated time at the fine 5 ms step.
    fine = figures["replicate_over_fine_physics"]
    step = fine["physics_step_s"]
    assert fine["simulated_s"] == pytest.approx(
        figures["replicate_over_physics"]["sub_steps"] * step
    )
