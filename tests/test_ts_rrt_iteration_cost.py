"""benchmarks/ts_rrt_iteration_cost.py: TSRRT at an earlier commit beside the working tree's, same trees, the report.

The comparison itself (two worker processes, a worktree of the baseline) is run by the script, never here; the
tests check its pieces: a worker's tree hash (the same seed the same hash, another seed another), a worker process
answering a job with the package of a tree on its path, the ratio's interval and the report, the refusals.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from conftest import benchmark_script

cost = benchmark_script("ts_rrt_iteration_cost")


def test_the_same_seed_gives_the_same_hash_and_another_seed_another() -> None:
    setups: dict = {}
    a = cost.solve_once(setups, "corridor:10", 3, 120)
    b = cost.solve_once(setups, "corridor:10", 3, 120)
    c = cost.solve_once(setups, "corridor:10", 4, 120)
    assert a["hash"] == b["hash"] != c["hash"]
    assert a["iterations"] == b["iterations"] > 0 and a["nodes"] == b["nodes"] > 1
    assert a["cpu"] >= 0 and a["checks"] > 0 and a["commands"] > 0


def test_a_worker_process_answers_with_the_package_of_its_tree() -> None:
    try:
        cost.git("rev-parse", "HEAD")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    worker = cost.Worker(cost.REPO)
    try:
        out = worker.run("open:10", 2, 80)
    finally:
        worker.close()
    here = cost.solve_once({}, "open:10", 2, 80)
    assert out["hash"] == here["hash"] and out["nodes"] == here["nodes"]


def test_the_ratio_interval_collapses_when_every_pair_has_the_same_ratio() -> None:
    base = list(np.random.default_rng(5).lognormal(0.0, 0.7, size=12))
    ratio, lo, hi = cost.ratio_interval([0.4 * t for t in base], base)
    assert ratio == pytest.approx(0.4) and lo == pytest.approx(0.4) and hi == pytest.approx(0.4)
    noisy = [t * float(f) for t, f in zip(base, np.random.default_rng(6).lognormal(0.0, 0.4, size=12), strict=True)]
    ratio, lo, hi = cost.ratio_interval(noisy, base)
    assert lo < ratio < hi


def test_the_report_gives_the_cost_per_iteration_and_says_whether_the_trees_were_the_same() -> None:
    side = {"iterations": 100, "nodes": 50, "checks": 400, "commands": 250, "hash": "h"}
    rows = [
        {"case": case, "seed": s, "baseline": {**side, "cpu": 0.2}, "current": {**side, "cpu": 0.05}}
        for case in ("corridor:10", "open:10")
        for s in (1, 2)
    ]
    text = cost.report(rows, "python benchmarks/ts_rrt_iteration_cost.py --baseline X", "abc", "def", 3000)
    assert "| corridor:10 | 2 | 200 | 0.400 | 0.100 | 2000 | 500 | 0.250 [0.250, 0.250] |" in text
    assert "| all cases | 4 | 400 | 0.800 | 0.200 | 2000 | 500 | 0.250 [0.250, 0.250] |" in text
    assert "Same trees in every pair: yes." in text
    rows[0]["current"] = {**rows[0]["current"], "hash": "other"}
    assert "Same trees in every pair: NO." in cost.report(rows, "c", "abc", "def", 3000)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--cases", "corridor:10"], "--baseline is required"),
        (["--baseline", "HEAD", "--cases", "arm:10"], "--cases: arm:10: give corridor:N or open:N"),
        (["--baseline", "HEAD", "--seeds", "0"], "argument --seeds: '0' is not a seed list"),
    ],
)
def test_bad_arguments_are_refused_before_any_work(argv: list[str], message: str, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cost.main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_the_profile_charges_numpy_and_cpp_time_to_the_package_functions_that_called_them() -> None:
    prof = benchmark_script("ts_rrt_cpu_profile")
    kin = ("/x/robots/planar_kinematics.py", 10, "_single")
    ctrl = ("/x/ompl_taskspace/controllers/kinematic.py", 20, "joint_step")
    wrapper = ("/venv/numpy/_core/fromnumeric.py", 30, "cumsum")
    builtin = ("~", 0, "<method 'cumsum' of 'numpy.ndarray' objects>")
    orphan = ("~", 0, "<built-in method time.perf_counter>")
    # (calls, primitive calls, own time, cumulative time, callers: caller -> (.., .., own, cumulative))
    stats = {
        kin: (1, 1, 0.5, 2.5, {}),
        ctrl: (1, 1, 1.0, 2.0, {}),
        wrapper: (4, 4, 1.0, 3.0, {kin: (3, 3, 0.75, 2.0), ctrl: (1, 1, 0.25, 1.0)}),
        builtin: (4, 4, 2.0, 2.0, {wrapper: (4, 4, 2.0, 2.0)}),
        orphan: (1, 1, 0.5, 0.5, {}),
    }
    parts = prof.charge(stats)
    kinematics = "forward kinematics, task projection, Jacobian"
    controller = "kinematic controller (J+, null space, command)"
    assert parts[kinematics] == pytest.approx(0.5 + (2 / 3) * 3.0)
    assert parts[controller] == pytest.approx(1.0 + (1 / 3) * 3.0)
    assert parts[prof.OTHER] == pytest.approx(0.5)
    assert sum(parts.values()) == pytest.approx(5.0)
    assert prof.part_of("/site-packages/numpy/linalg/_linalg.py") is None
    assert prof.part_of("/repo/planners/ts_rrt.py").startswith("TSRRT's own loop")
