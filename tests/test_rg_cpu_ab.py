"""benchmarks/rg_cpu_ab.py: an earlier commit's RG-RRT beside the working tree's, the same trees, the report."""

from __future__ import annotations

import subprocess

import pytest
from conftest import benchmark_script


def _script():
    ab = benchmark_script("rg_cpu_ab")
    try:
        ab.git("rev-parse", "HEAD")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return ab


def test_the_committed_planner_grows_the_working_trees_tree():
    """HEAD's RG-RRT modules, imported under the private name, beside the package's: the same tree (the
    speed work's contract; a hash of nodes, parents, controls and the index), each its own module."""
    from ompl_taskspace.planners import rg_rrt

    ab = _script()
    baseline = ab.load_baseline("HEAD")
    assert baseline is not rg_rrt and baseline.__name__ == "_rg_baseline.rg_rrt"
    assert baseline.ReachabilityIndex.__module__ == "_rg_baseline.reachability"
    a = ab.solve(baseline, "pendulum:2", 14, 2000)
    b = ab.solve(rg_rrt, "pendulum:2", 14, 2000)
    assert a["hash"] == b["hash"] and a["nodes"] == b["nodes"] > 1 and a["propagations"] == b["propagations"]


def test_report_pools_a_class_and_says_whether_the_trees_were_the_same():
    ab = benchmark_script("rg_cpu_ab")
    side = {"propagations": 1000, "nodes": 10, "hash": "h"}
    rows = [
        {"case": f"pendulum:{m}", "seed": s, "baseline": {**side, "cpu time": 0.2}, "current": {**side, "cpu time": t}}
        for m, s, t in ((0, 1, 0.1), (1, 1, 0.1), (1, 2, 0.1))
    ]
    text = ab.report(rows, "python benchmarks/rg_cpu_ab.py --baseline X", "abc", "def")
    assert "| pendulum | 3 | 0.600 | 0.300 | 0.500 | 0.500 [0.500, 0.500] | 200.0 / 100.0 |" in text
    assert "Same trees in every pair: yes." in text
    assert "Seed set: development (rg-family members below 1000" in text
    assert "Seed set: mixed" in ab.report([*rows, {**rows[0], "case": "pendulum:1000"}], "c", "abc", "def")
    rows[0]["current"] = {**rows[0]["current"], "hash": "other"}
    assert "Same trees in every pair: NO." in ab.report(rows, "c", "abc", "def")


def test_an_option_of_the_current_side_is_compared_on_the_tree_alone():
    """--set: the current side with lazy_validity grows HEAD's tree (the same tree hash) with another index
    (unchecked points in it) and fewer validity checks."""
    from ompl_taskspace.planners import rg_rrt

    ab = _script()
    baseline = ab.load_baseline("HEAD")
    a = ab.solve(baseline, "double_integrator:0", 11, 3000)
    b = ab.solve(rg_rrt, "double_integrator:0", 11, 3000, {"lazy_validity": True})
    assert a["tree hash"] == b["tree hash"] and a["nodes"] == b["nodes"] > 1
    assert a["hash"] != b["hash"] and b["validity checks"] < a["validity checks"]
