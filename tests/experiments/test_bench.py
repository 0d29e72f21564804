"""The benchmark reports ratios measured in one run (no timing assertions)."""

from experiments.bench import sonar_vs_physics


def test_bench_reports_positive_times_and_consistent_ratios():
    result = sonar_vs_physics("corner_t", repeats=3)
    assert result["sub_steps_per_control_step"] == 200
    for key in ("sonar_read_s", "physics_period_s", "raw_mj_step_period_s", "control_step_s"):
        assert result[key] > 0
    assert result["sonar_to_physics_ratio"] == result["sonar_read_s"] / result["physics_period_s"]
