"""benchmarks/pfl_plan_accuracy.py: a plan's segments propagated again on a finer reference; a plan propagated
by the setting itself reproduces its states, and one of a coarser integration than the reference differs."""

from __future__ import annotations

import math

import numpy as np
from conftest import benchmark_script

from ompl_taskspace.plan import load_problem

accuracy = benchmark_script("pfl_plan_accuracy")
CFG = accuracy.HERE / "pfl_swingup_eval_n5.cfg"


def test_a_plan_is_measured_against_the_finer_reference():
    r = accuracy.measure(CFG, 0, 400, 5, 20)
    assert r["segments"] > 0 and r["motion [s]"] > 0
    for key in ("angle error [rad]", "rate error [rad/s]", "energy error", "summed energy error"):
        assert math.isfinite(r[key]) and r[key] >= 0
    assert r["summed energy error"] >= r["energy error"]
    # refine = 1: the reference is the setting itself, so every segment is reproduced exactly
    same = accuracy.measure(CFG, 0, 400, 5, 1)
    assert same["angle error [rad]"] == 0.0 and same["energy error"] == 0.0
    assert r["angle error [rad]"] > 0.0  # a finer integration differs from the 10 ms setting


def test_the_settings_are_the_configs():
    problem, params = accuracy._settings(CFG)
    assert problem["integrator"] == "rk4" and float(problem["integration_step"]) == 0.01
    assert "member" not in problem and float(params["max_state_rate"]) == 12
    p = load_problem("passive-arm-family", {**problem, "member": "0"})
    assert np.isclose(float(p.params["integration_step"]), 0.01)
