"""The scene export of benchmarks/ts_rrt_vs_ompl_cpp.py, and the optional C++ TSRRT tool when it is built.

The export is tested without the C++ build: the JSON scene of a problem holds the problem's geometry (obstacles,
chain, start, goal) so exactly that a checker rebuilt from the JSON alone agrees with the problem's own. The C++
tests run only where ``benchmarks/ompl_cpp/build/tsrrt_planar`` exists (the tool is optional: built by the
benchmark script or by CMake); they check that its validity equals the package's and run it once, briefly.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import benchmark_script

from ompl_taskspace.core.collision import PlanarChainChecker, segment_rect_distance
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots.planar_kinematics import PlanarChain

vs = benchmark_script("ts_rrt_vs_ompl_cpp")

#: an arm with both obstacle kinds, a rotated box, a shifted start and self collision on: every field of a scene
MIXED = {
    "n_links": "12",
    "obstacles": "circle(0.3, 0.5, 0.1); rect(0.6, -0.3, 0.3, 0.1, yaw=0.7); rect(-0.4, 0.2, 0.2, 0.4)",
    "start": "0.3 " + " ".join(["0.1"] * 11),
    "goal_position": "0.2 -0.6",
    "goal_radius": "0.02",
    "self_collision": "true",
}


def _scenes() -> list[tuple[str, object, dict[str, str], object]]:
    """(label, problem, overrides, world box) of the exported problems."""
    name, overrides = vs.open_scene_overrides()
    return [
        ("corridor", "corridor", {"n_links": "10"}, vs.corridor_world_box(10)),
        ("open scene", name, {**dict(overrides), "n_links": "10"}, None),  # coal checks the package's side
        ("open scene 100", name, {**dict(overrides), "n_links": "100"}, None),  # the planar checker, self collision
        ("mixed", "arm", MIXED, None),
    ]


def _states(n: int, rng: np.random.Generator, start: np.ndarray) -> np.ndarray:
    """Random postures: uniform ones and ones near the start (both collide with something, often)."""
    near = start + rng.normal(0.0, 0.4, (150, n))
    return np.clip(np.concatenate([rng.uniform(-math.pi, math.pi, (150, n)), near]), -math.pi, math.pi)


@pytest.mark.parametrize("label,name,overrides,box", _scenes(), ids=[s[0] for s in _scenes()])
def test_scene_export_round_trips_the_problem_geometry(label: str, name: str, overrides: dict, box: object) -> None:
    problem = make_problem(name, overrides)
    scene = json.loads(json.dumps(vs.scene_of(problem, seed=7, time_limit=3.0, world_box=box)))
    chain = problem.robot.chain
    n = chain.n_links
    assert scene["format"] == vs.SCENE_FORMAT and scene["n_links"] == n
    assert scene["seed"] == 7 and scene["time_limit"] == 3.0
    assert scene["link_lengths"] == chain.lengths.tolist() and scene["base"] == list(chain.base)
    assert scene["start"] == problem.start[:n].tolist()
    assert scene["goal"] == problem.goal.center.tolist() and scene["tolerance"] == problem.goal.radius
    assert scene["joint_lower"] == problem.layout.low.tolist() and scene["joint_upper"] == problem.layout.high.tolist()
    assert scene["self_collision"] == problem.params["self_collision"]
    world = vs.scene_world(scene)
    assert [o.kind for o in world.obstacles] == [o.kind for o in problem.world.obstacles]
    np.testing.assert_array_equal(world.rects, problem.world.rects)
    np.testing.assert_array_equal(world.circles, problem.world.circles)
    low, high = scene["task_bounds"]["low"], scene["task_bounds"]["high"]
    assert all(lo < hi for lo, hi in zip(low, high, strict=True))
    # a checker built from the JSON alone judges every posture as the problem's own checker does
    rebuilt = PlanarChainChecker(
        PlanarChain(np.array(scene["link_lengths"]), tuple(scene["base"]), scene["base_angle"]),
        scene["link_radius"],
        world,
        scene["self_collision"],
    )
    q = _states(n, np.random.default_rng(3), problem.start[:n])
    ours = np.array([problem.checker.is_free(x) for x in q])
    theirs = np.array([rebuilt.is_free(x) for x in q])
    assert 0 < ours.sum() < len(q), "the sample holds valid and invalid postures"
    np.testing.assert_array_equal(theirs, ours)
    assert rebuilt.is_free(np.array(scene["start"]))


def test_open_scene_is_the_issues_scene() -> None:
    """Two boxes, start straight along +x, the goal behind a box from the start's end effector, tolerance 0.01."""
    name, overrides = vs.open_scene_overrides()
    for n in (10, 1500):
        problem = make_problem(name, {**dict(overrides), "n_links": str(n)})
        scene = vs.scene_of(problem, seed=1, time_limit=1.0)
        assert [o["kind"] for o in scene["obstacles"]] == ["box", "box"]
        assert scene["start"] == [0.0] * n and scene["base_angle"] == 0.0 and scene["tolerance"] == 0.01
        hand = problem.robot.chain.points(problem.start)[-1]
        np.testing.assert_allclose(hand, [1.0, 0.0], atol=1e-12)
        sight = segment_rect_distance(hand[None, :], problem.goal.center[None, :], problem.world.rects)[0]
        assert (sight == 0.0).sum() >= 1, "the goal is hidden behind a box"
        assert problem.checker.is_free(problem.start)


def test_scene_export_takes_self_collision_from_the_checker() -> None:
    """``self_collision`` unset means on for N <= 200 in the arm problems: the scene says what is checked."""
    for n, expected in ((10, True), (60, True), (300, False)):
        problem = make_problem("arm-scene", {"scene": "3", "n_links": str(n)})
        assert problem.params["self_collision"] is None
        assert vs.scene_of(problem, 1, 1.0)["self_collision"] is expected
    assert (
        vs.scene_of(make_problem("arm", {"n_links": "20", "self_collision": "false"}), 1, 1.0)["self_collision"]
        is False
    )


def test_scene_export_refuses_what_the_tool_cannot_model() -> None:
    with pytest.raises(vs.ToolError, match="kinematic"):
        vs.scene_of(make_problem("arm", {"n_links": "3", "mode": "dynamic"}), 1, 1.0)
    with pytest.raises(vs.ToolError, match="bounded joints"):
        vs.scene_of(make_problem("arm", {"n_links": "3", "joint_limit": "inf"}), 1, 1.0)


def test_missing_cmake_is_named(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(vs.shutil, "which", lambda name: None)
    with pytest.raises(vs.ToolError, match="cmake.*libompl-dev"):
        vs.build_cpp(vs.CPP_SOURCE, tmp_path / "build")


needs_binary = pytest.mark.skipif(not vs.CPP_BINARY.exists(), reason="the optional C++ TSRRT tool is not built")


@needs_binary
def test_cpp_validity_and_end_effector_equal_the_packages() -> None:
    suite = [("arm-scene 60", "arm-scene", {"scene": "17", "n_links": "60"}, None)]  # discs, a random start
    for label, name, overrides, box in _scenes() + suite:
        problem = make_problem(name, overrides)
        n = problem.robot.chain.n_links
        q = _states(n, np.random.default_rng(5), problem.start[:n])
        out = vs.check_cpp(vs.CPP_BINARY, vs.scene_of(problem, 1, 1.0, box), q.tolist())
        ours = [bool(problem.checker.is_free(x)) for x in q]
        assert 0 < sum(ours) < len(q)
        assert out["valid"] == ours, label
        ends = np.array([problem.robot.chain.points(x)[-1] for x in q])
        np.testing.assert_allclose(np.array(out["end_effector"]), ends, atol=1e-12)


@needs_binary
def test_cpp_tsrrt_runs_once_on_the_corridor() -> None:
    problem = make_problem("corridor", {"n_links": "10"})
    scene = vs.scene_of(problem, seed=2, time_limit=5.0, world_box=vs.corridor_world_box(10))
    out = vs.run_cpp(vs.CPP_BINARY, scene, timeout=60.0)
    assert out["n_links"] == 10 and out["seed"] == 2 and 0.0 <= out["time"] <= 5.0 + 1.0
    assert out["nodes"] >= 1 and out["ompl_version"].count(".") == 2
    # every iteration (a lift or a goal sample) adds at most one node to the start; every one checks something
    assert out["iterations"] == out["lifts"] + out["goal_samples"] >= out["nodes"] - 1
    assert out["validity_checks"] >= out["nodes"] - 1 and out["lift_failures"] <= out["lifts"]
    if out["solved"]:
        assert out["path_valid"], "every state and motion of the C++ path re-checks"
    if out["exact"]:
        assert 0.0 <= out["goal_distance"] <= scene["tolerance"]


def _run(scene: str, planner: str, seed: int, exact: bool, cpu: float) -> dict:
    return {
        "scene": scene, "n_links": 10, "planner": planner, "seed": seed, "time_limit": 60.0, "exact": exact,
        "solved": exact, "time": 2 * cpu, "cpu_time": cpu, "nodes": 5, "goal_distance": 0.0, "iterations": 10,
        "validity_checks": 20, "load": 1.0, "ompl_version": "1.5.2",
    }  # fmt: skip


def _verdict(text: str, scene: str) -> str:
    row = next(line for line in text.splitlines() if line.startswith(f"| {scene} | 10 | ") and "/" in line)
    return row.rstrip(" |").rsplit("| ", 1)[1]


def test_report_verdicts_follow_the_target() -> None:
    runs = []
    for seed in (1, 2, 3):
        runs += [_run("a", "cpp", seed, True, 1.0), _run("a", "py", seed, True, 2.9)]  # ratio 2.9: met
        runs += [_run("b", "cpp", seed, True, 1.0), _run("b", "py", seed, True, 3.1)]  # ratio 3.1: missed
        runs += [_run("c", "cpp", seed, True, 1.0), _run("c", "py", seed, seed != 1, 0.5)]  # fewer successes
        runs += [_run("d", "cpp", seed, False, 60.0), _run("d", "py", seed, False, 60.0)]  # C++ solves none
        runs += [_run("e", "cpp", seed, True, 1.0), _run("e", "py", seed, True, (2.0, 3.5, 4.0)[seed - 1])]
    text = vs.report(runs, "python benchmarks/ts_rrt_vs_ompl_cpp.py")
    assert [_verdict(text, s) for s in "abcde"] == [
        "met",
        "MISSED (time)",
        "MISSED (success)",
        "n/a (C++ solves none)",
        "undecided (the interval holds 3)",  # ratios 2, 3.5, 4 by seed: median 3.5, resampled medians 2-4
    ]
    assert "| a | 10 | 3/3 100% [44%, 100%] | 3/3 100% [44%, 100%] | 1 | 2.9 | 2.9 [2.9, 2.9] | 2 | 5.8 | 2.9 |" in text
    assert "target met in 1, missed in 2, undecided in 1." in text
    assert "Seeds 1-3: a DEVELOPMENT seed set" in text
    assert "Seeds 1-3: an EVALUATION seed set" in vs.report(
        runs, "python benchmarks/ts_rrt_vs_ompl_cpp.py", "evaluation"
    )


@pytest.mark.skipif(vs.shutil.which("cmake") is None, reason="needs cmake")
def test_a_library_cmake_cannot_find_is_named(tmp_path) -> None:
    """A project whose find_package fails for OMPL: the error says to install libompl-dev (CMake's own words aside)."""
    source = tmp_path / "src"
    source.mkdir()
    (source / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.16)\nproject(t NONE)\nfind_package(ompl_not_installed REQUIRED)\n"
    )
    with pytest.raises(vs.ToolError, match="install libompl-dev"):
        vs.build_cpp(source, tmp_path / "build")
    assert not (tmp_path / "build" / "CMakeCache.txt").exists()  # configured again on the next call
