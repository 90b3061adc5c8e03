"""``benchmarks/pfl_acrobot_capture.py``: the acrobot config's own settings, and its two variants' capture."""

from __future__ import annotations

from conftest import benchmark_script

script = benchmark_script("pfl_acrobot_capture")


def test_settings_are_the_acrobot_configs_and_the_variants_differ_in_the_capture_alone() -> None:
    problem, planner = script.acrobot_settings()
    assert problem["torque_limit"] == "10" and problem["goal_radius"] == "0.3"
    assert planner["goal_bias"] == "0.5" and planner["max_task_deviation"] == "inf"
    held = script.run("held", 5, 300)
    capture = script.run("capture-held", 5, 300)
    assert held["rollouts"] == 0 and sum(held["rollout ends"].values()) == 0
    # the same seed grows the same tree up to a first rollout: none within 300 calls, so the same tree
    assert capture["rollouts"] == 0
    assert capture["states"] == held["states"] > 1 and capture["best"] == held["best"]
