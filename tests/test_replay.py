"""Replay files: written with no viewer, read back with Rerun's own reader (``rerun.chunk.RrdReader``).

Every test writes an ``.rrd`` and then checks what is in it: the entity paths, the ``time``
timeline's range against the trajectory's duration, and a few values against the robot's own
kinematics (the chain's tip, the car's pose, a URDF frame recomposed from the logged link
transforms), so that a file that merely exists but draws the wrong thing fails.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.core.problem import Problem, TaskGoal
from ompl_taskspace.problems import make_problem
from ompl_taskspace.replay import TreeSnapshot, open_viewer, write_problem_replay, write_rrd
from ompl_taskspace.replay.geometry import split_wrapped_segments
from ompl_taskspace.spaces.task_space import FunctionTaskSpace
from ompl_taskspace.trajectory import Trajectory

rr = pytest.importorskip("rerun")
from rrd_contents import Contents, read_rrd  # noqa: E402


# ---------------------------------------------------------------------------- helpers
def constant_controls(problem: Problem, controls: list[list[float]], steps: list[int]) -> Trajectory:
    """A trajectory made by propagating each constant control for ``steps[k]`` propagation steps."""
    h = problem.propagation_step
    states = [problem.start.copy()]
    for u, n in zip(controls, steps, strict=True):
        x = states[-1]
        for _ in range(n):
            x = problem.dynamics.propagate(x, np.asarray(u, dtype=float), h)
        states.append(x)
    states_arr = np.array(states)
    task = problem.task_space.project_batch(states_arr) if problem.task_space is not None else None
    return Trajectory(
        states_arr, np.array(controls, dtype=float), np.array(steps) * h, h, task, list(problem.layout.names)
    )


def assert_time_range(contents: Contents, entity: str, trajectory: Trajectory, rows: int) -> None:
    t = contents.times[entity]
    assert len(t) == rows
    assert t.min() == pytest.approx(0.0)
    assert t.max() == pytest.approx(trajectory.duration, abs=1e-9)


def flip(uv: Any) -> np.ndarray:
    """The replay's 2D convention: (u, w) is logged as (u, -w)."""
    return np.asarray(uv) * np.array([1.0, -1.0])


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v`` by the unit quaternion ``q = (x, y, z, w)``."""
    u, w = np.asarray(q[:3]), float(q[3])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


# ---------------------------------------------------------------------------- planar robots
def test_pendulum_motion_tree_and_wrapped_edges(tmp_path: Path) -> None:
    problem = make_problem("pendulum")
    traj = constant_controls(problem, [[5.0], [-5.0], [2.0]], [4, 2, 3])
    # a tree with an edge across +-pi (3.0 -> -3.0 is 0.28 rad the short way) and ordinary ones
    states = np.array([[3.0, 0.0], [-3.0, 1.0], [0.5, -2.0], [-2.9, 0.5], [2.0, 3.0]])
    parents = np.array([-1, 0, 0, 1, 0])
    reachable = states[:, None, :] + np.array([[0.0, 0.1], [0.0, -0.1]])[None]
    tree = TreeSnapshot(states, parents, reachable=reachable)
    samples = np.array([[0.0, 0.0], [1.0, -1.0], [-2.0, 2.0]])
    path = write_rrd(tmp_path / "pendulum.rrd", problem, traj, tree=tree, samples=samples, extra={"planner": "rrt"})
    assert path.is_file() and path.stat().st_size > 0
    c = read_rrd(path)
    for entity in (
        "world/robot/links",
        "world/goal/robot",
        "state_space/path",
        "state_space/point",
        "state_space/goal",
        "state_space/bounds",
        "state_space/tree",
        "state_space/tree/nodes",
        "state_space/tree/reachable",
        "state_space/samples",
        "controls",
        "info",
    ):
        assert entity in c.entities, entity
    assert not c.under("world/obstacles")
    dense_times, dense_states = traj.dense(problem.dynamics)
    assert_time_range(c, "world/robot/links", traj, rows=len(dense_times))
    assert_time_range(c, "controls", traj, rows=len(traj) + 1)

    # the link strip at every step is the chain's closed-form FK of the dense state
    _, strips = c.series("world/robot/links", "LineStrips2D:strips")
    chain = problem.robot.chain
    for x, strip in zip(dense_states, strips, strict=True):
        np.testing.assert_allclose(np.array(strip[0]), flip(chain.points(x[:1])), atol=1e-6)
    # the pendulum hangs down at the start: on screen (y down) the tip is below the pivot
    assert np.array(strips[0][0])[-1, 1] > 0

    # the goal ghost is the goal configuration (upright)
    ghost = np.array(c.static["world/goal/robot"]["LineStrips2D:strips"][0])
    np.testing.assert_allclose(ghost, flip(chain.points(problem.goal.center[:1])), atol=1e-6)

    # tree edges: the wrapping edge is split at +-pi, no segment crosses the plot
    segs = np.array(c.static["state_space/tree"]["LineStrips2D:strips"])
    assert segs.shape == (len(states) - 1 + 1, 2, 2)
    assert np.all(np.abs(segs[:, 1, 0] - segs[:, 0, 0]) <= math.pi)
    assert np.all(np.abs(segs[..., 0]) <= math.pi + 1e-6)
    assert np.sum(np.isclose(np.abs(segs[..., 0]), math.pi, atol=1e-6)) == 2
    assert len(c.static["state_space/tree/reachable"]["Points2D:positions"]) == 10

    # controls: the torques, held until the end
    _, values = c.series("controls", "Scalars:scalars")
    np.testing.assert_allclose(np.array(values)[:, 0], [5.0, -5.0, 2.0, 2.0])
    assert c.static["controls"]["SeriesLines:names"] == problem.dynamics.control_names
    assert "planner" in c.static["info"]["TextDocument:text"][0]


def test_split_wrapped_segments_cuts_at_the_boundary() -> None:
    a = np.array([[3.0, 0.0], [0.0, 0.0]])
    b = np.array([[-3.0, 1.0], [1.0, 1.0]])
    segs = split_wrapped_segments(a, b, np.array([True, False]))
    assert segs.shape == (3, 2, 2)
    np.testing.assert_allclose(segs[0], [[0.0, 0.0], [1.0, 1.0]])
    # 3.0 -> pi, then -pi -> -3.0; the second coordinate is interpolated at the crossing
    t = (math.pi - 3.0) / (2 * math.pi - 6.0)
    np.testing.assert_allclose(segs[1], [[3.0, 0.0], [math.pi, t]], atol=1e-12)
    np.testing.assert_allclose(segs[2], [[-math.pi, t], [-3.0, 1.0]], atol=1e-12)


@pytest.mark.parametrize("n_links", [10, 1500])
def test_planar_arm(tmp_path: Path, n_links: int) -> None:
    problem = make_problem("arm", {"n_links": n_links})
    rng = np.random.default_rng(0)
    m = problem.dynamics.control_dim
    traj = constant_controls(problem, [list(rng.uniform(-1, 1, m)) for _ in range(2)], [2, 1])
    tree = TreeSnapshot(problem.layout.sample_uniform(rng, 6), np.array([-1, 0, 0, 1, 2, 2]))
    samples = rng.uniform(-1, 1, (4, 2))
    path = write_rrd(tmp_path / f"arm{n_links}.rrd", problem, traj, tree=tree, samples=samples)
    assert path.stat().st_size > 0
    c = read_rrd(path)
    assert len(c.under("world/obstacles")) == len(problem.world.obstacles) == 4
    for entity in (
        "world/robot/links",
        "world/goal",
        "world/task/path",
        "world/task/point",
        "world/task/tree",
        "world/task/samples",
        "controls",
    ):
        assert entity in c.entities, entity
    assert not c.under("state_space")
    dense_times, dense_states = traj.dense(problem.dynamics)
    assert_time_range(c, "world/robot/links", traj, rows=len(dense_times))
    _, strips = c.series("world/robot/links", "LineStrips2D:strips")
    assert len(strips[0][0]) == n_links + 1
    assert c.static["world/robot/links"] == {}  # nothing static on the animated entity
    # the end-effector point over time is the task space's value of the dense states
    _, points = c.series("world/task/point", "Points2D:positions")
    assert problem.task_space is not None
    expected = flip(problem.task_space.project_batch(dense_states))
    np.testing.assert_allclose(np.array(points)[:, 0], expected, atol=1e-5)
    np.testing.assert_allclose(np.array(strips[-1][0])[-1], expected[-1], atol=1e-5)
    # the goal disc: centre and radius of the task goal
    goal = c.static["world/goal"]
    np.testing.assert_allclose(goal["Ellipses2D:centers"][0], flip(problem.goal.center), atol=1e-6)
    np.testing.assert_allclose(goal["Ellipses2D:half_sizes"][0], [problem.goal.radius] * 2, atol=1e-6)
    # tree edges in the task space: one segment per non-root node
    assert len(c.static["world/task/tree"]["LineStrips2D:strips"]) == 5
    assert len(c.temporal["controls"]["Scalars:scalars"][0]) == n_links


def test_car(tmp_path: Path) -> None:
    problem = make_problem("car")
    traj = constant_controls(problem, [[1.0, 0.3], [0.5, -0.4], [-0.5, 0.0]], [5, 3, 2])
    path = write_rrd(tmp_path / "car.rrd", problem, traj, dense=False)
    c = read_rrd(path)
    assert len(c.under("world/obstacles")) == 4
    for entity in ("world/robot/body", "world/goal/region", "world/trace/path", "controls"):
        assert entity in c.entities, entity
    assert "world/goal/robot" not in c.entities  # the goal's heading has weight 0: no ghost
    assert not c.under("state_space")
    assert_time_range(c, "world/robot/body", traj, rows=len(traj) + 1)
    _, strips = c.series("world/robot/body", "LineStrips2D:strips")
    length, width = problem.robot.metadata["footprint"]
    for x, (body, heading) in zip(traj.states, strips, strict=True):
        body = np.array(body)
        assert body.shape == (5, 2)
        np.testing.assert_allclose(body[:4].mean(axis=0), flip(x[:2]), atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(body[0] - body[1]), length, rtol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(body[1] - body[2]), width, rtol=1e-5)
        d = np.array(heading[1]) - np.array(heading[0])
        np.testing.assert_allclose(math.atan2(-d[1], d[0]), x[2], atol=1e-5)


def test_a_task_space_that_is_not_a_world_position_gets_its_own_canvas(tmp_path: Path) -> None:
    base = make_problem("acrobot")
    # polar coordinates (angle, radius) of the elbow: not a point of the world plane
    polar = FunctionTaskSpace(lambda x: np.array([x[0], 1.0 + 0.1 * x[1]]), [-math.pi, 0.5], [math.pi, 1.5], n_q=2)
    problem = dataclasses.replace(base, task_space=polar, goal=TaskGoal(polar, np.array([1.0, 1.0]), 0.2))
    traj = constant_controls(problem, [[1.0], [-1.0]], [2, 2])
    tree = TreeSnapshot(np.zeros((3, 4)), np.array([-1, 0, 0]), task=np.array([[0.0, 1.0], [0.5, 1.2], [-0.5, 0.9]]))
    c = read_rrd(write_rrd(tmp_path / "polar.rrd", problem, traj, tree=tree, samples=np.array([[0.1, 1.1]])))
    for entity in ("task_space/path", "task_space/point", "task_space/goal", "task_space/tree", "task_space/samples"):
        assert entity in c.entities, entity
    assert not c.under("world/task") and not c.under("state_space")
    np.testing.assert_allclose(c.static["task_space/goal"]["Ellipses2D:centers"], [flip([1.0, 1.0])], atol=1e-6)
    segs = np.array(c.static["task_space/tree"]["LineStrips2D:strips"])
    np.testing.assert_allclose(segs[:, 1], flip(tree.task[1:]), atol=1e-6)
    with pytest.raises(InvalidValueError, match="samples"):
        write_rrd(tmp_path / "bad.rrd", problem, samples=np.zeros((2, 3)))


def test_without_trajectory_the_start_is_drawn(tmp_path: Path) -> None:
    problem = make_problem("arm", {"n_links": 3})
    c = read_rrd(write_rrd(tmp_path / "start.rrd", problem))
    t, strips = c.series("world/robot/links", "LineStrips2D:strips")
    np.testing.assert_allclose(t, [0.0])
    np.testing.assert_allclose(np.array(strips[0][0]), flip(problem.robot.chain.points(problem.start)), atol=1e-6)
    assert "controls" not in c.entities


# ---------------------------------------------------------------------------- a 3D URDF robot
URDF = """<?xml version="1.0"?>
<robot name="three_link">
  <link name="base_link">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.2 0.2 0.1"/></geometry></collision>
  </link>
  <link name="link1">
    <inertial><origin xyz="0 0 0.2"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.04" length="0.4"/></geometry></collision>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0"/><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></collision>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.2"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.04 0.04"/></geometry></collision>
  </link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="2"/></joint>
  <joint name="j3" type="continuous"><parent link="link2"/><child link="link3"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 1 0"/><limit effort="5" velocity="2"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>
</robot>
"""
OBSTACLES_3D = "sphere(0.4, 0, 0.3, 0.05); box(-0.4, 0, 0.2, 0.1, 0.1, 0.4); cylinder(0, 0.4, 0.2, 0.05, 0.4)"
SHAPES = {
    "base_link": ["box0"],
    "link1": ["cylinder1"],
    "link2": ["sphere2", "cylinder3"],
    "link3": ["box4"],
}


@pytest.fixture
def urdf_file(tmp_path: Path) -> Path:
    path = tmp_path / "three_link.urdf"
    path.write_text(URDF)
    return path


def test_urdf_robot_in_3d(tmp_path: Path, urdf_file: Path) -> None:
    problem = make_problem(
        "urdf",
        {"robot": str(urdf_file), "frame": "tool", "goal_position": "0.3 0.2 0.5", "obstacles": OBSTACLES_3D},
    )
    traj = constant_controls(problem, [[1.0, 0.5, -1.0], [-0.5, 1.0, 1.0]], [4, 3])
    rng = np.random.default_rng(2)
    tree = TreeSnapshot(problem.layout.sample_uniform(rng, 5), np.array([-1, 0, 1, 1, 0]))
    path = write_rrd(tmp_path / "urdf.rrd", problem, traj, tree=tree, samples=rng.uniform(-0.5, 0.5, (3, 3)))
    c = read_rrd(path)
    assert "ViewCoordinates:xyz" in c.static["world"]
    kinds = {
        e: next(k.split(":")[0] for k in comps if not k.startswith("Transform3D"))
        for e, comps in c.static.items()
        if e.startswith("world/obstacles/")
    }
    assert sorted(kinds.values()) == ["Boxes3D", "Cylinders3D", "Ellipsoids3D"]
    dense_times, dense_states = traj.dense(problem.dynamics)
    archetypes = {"box": "Boxes3D", "cylinder": "Cylinders3D", "sphere": "Ellipsoids3D"}
    for link, shapes in SHAPES.items():
        assert_time_range(c, f"world/robot/{link}", traj, rows=len(dense_times))
        assert "Transform3D:translation" in c.temporal[f"world/robot/{link}"]
        for shape in shapes:
            comps = c.static[f"world/robot/{link}/{shape}"]
            assert f"{archetypes[shape.rstrip('0123456789')]}:fill_mode" in comps
    # the logged sphere/box sizes are the URDF's
    np.testing.assert_allclose(c.static["world/robot/link2/sphere2"]["Ellipsoids3D:half_sizes"], [[0.05] * 3])
    np.testing.assert_allclose(c.static["world/robot/base_link/box0"]["Boxes3D:half_sizes"], [[0.1, 0.1, 0.05]])
    for entity in ("world/goal", "world/task/path", "world/task/point", "world/task/tree", "world/task/samples"):
        assert entity in c.entities, entity
    np.testing.assert_allclose(c.static["world/goal"]["Ellipsoids3D:centers"], [[0.3, 0.2, 0.5]], atol=1e-6)

    # the tool frame recomposed from link3's logged pose is the task space's value (checks the
    # quaternion convention and the time alignment of two entities)
    _, trans = c.series("world/robot/link3", "Transform3D:translation")
    _, quats = c.series("world/robot/link3", "Transform3D:quaternion")
    _, points = c.series("world/task/point", "Points3D:positions")
    assert problem.task_space is not None
    expected = problem.task_space.project_batch(dense_states)
    for tr, q, p, y in zip(trans, quats, points, expected, strict=True):
        tool = np.array(tr[0]) + quat_rotate(np.array(q[0]), np.array([0.2, 0.0, 0.0]))
        np.testing.assert_allclose(tool, y, atol=1e-5)
        np.testing.assert_allclose(p[0], y, atol=1e-5)
    assert not np.allclose(expected[0], expected[-1])  # the arm did move


def test_urdf_state_goal_is_a_ghost(tmp_path: Path, urdf_file: Path) -> None:
    problem = make_problem("urdf", {"robot": str(urdf_file), "goal": "1 0.5 0.3"})
    c = read_rrd(write_rrd(tmp_path / "ghost.rrd", problem))
    for link, shapes in SHAPES.items():
        assert "Transform3D:quaternion" in c.static[f"world/goal/robot/{link}"]
        for shape in shapes:
            assert f"world/goal/robot/{link}/{shape}" in c.entities
    # no task space: the goal region and the (start) point in the phase portrait of (j1, j2)
    assert "state_space/goal" in c.entities and "state_space/point" in c.entities
    np.testing.assert_allclose(c.static["state_space/goal"]["Ellipses2D:centers"], [flip([1.0, 0.5])], atol=1e-6)


# ---------------------------------------------------------------------------- files and viewer
def test_two_files_in_one_process_do_not_mix(tmp_path: Path) -> None:
    before = rr.get_global_data_recording()
    arm = make_problem("arm", {"n_links": 2})
    car = make_problem("car")
    a = read_rrd(write_rrd(tmp_path / "a.rrd", arm))
    b = read_rrd(write_rrd(tmp_path / "b.rrd", car))
    assert "world/robot/links" in a.entities and "world/robot/links" not in b.entities
    assert "world/robot/body" in b.entities and "world/robot/body" not in a.entities
    assert rr.get_global_data_recording() is before
    # writing again replaces the file
    again = read_rrd(write_rrd(tmp_path / "a.rrd", car))
    assert again.entities == b.entities


def test_a_problem_is_replayed_in_the_scene_it_names(tmp_path: Path) -> None:
    """The replay layer picks the writer by the problem's ``replay_scene``; an unknown one is refused."""
    problem = make_problem("car")
    assert problem.replay_scene == "generic"
    traj = constant_controls(problem, [[1.0, 0.3]], [3])
    scene = read_rrd(write_problem_replay(tmp_path / "scene.rrd", problem, traj))
    generic = read_rrd(write_rrd(tmp_path / "generic.rrd", problem, traj))
    assert scene.entities == generic.entities
    assert scene.static["info"] == generic.static["info"]
    with pytest.raises(UnknownNameError, match="unknown replay scene 'moon' .*bounding, generic"):
        write_problem_replay(tmp_path / "x.rrd", dataclasses.replace(problem, replay_scene="moon"), traj)
    assert not (tmp_path / "x.rrd").exists()


def test_bad_shapes_are_refused(tmp_path: Path) -> None:
    problem = make_problem("car")
    bad = Trajectory(np.zeros((2, 2)), np.zeros((1, 2)), np.array([0.1]), 0.1)
    with pytest.raises(InvalidValueError, match="trajectory.states"):
        write_rrd(tmp_path / "x.rrd", problem, bad)
    with pytest.raises(InvalidValueError, match="tree.parents"):
        TreeSnapshot(np.zeros((3, 3)), np.array([-1, 0, 5]))
    with pytest.raises(InvalidValueError, match="tree.reachable"):
        TreeSnapshot(np.zeros((2, 3)), np.array([-1, 0]), reachable=np.zeros((2, 4, 2)))
    with pytest.raises(InvalidValueError, match="tree.states"):
        write_rrd(tmp_path / "x.rrd", problem, tree=TreeSnapshot(np.zeros((2, 2)), np.array([-1, 0])))


class _NoPopen:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        raise AssertionError("no viewer must be started without a display")


def test_open_viewer_without_display_says_where_the_file_is(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_rrd(tmp_path / "view.rrd", make_problem("arm", {"n_links": 2}))
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(subprocess, "Popen", _NoPopen)
    message = open_viewer(path)
    assert str(path) in message
    assert f"rerun {path}" in message
    assert "DISPLAY" in message


def test_open_viewer_with_display_starts_it_in_the_background(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write_rrd(tmp_path / "view.rrd", make_problem("arm", {"n_links": 2}))
    started: list[list[str]] = []

    class FakeViewer:
        pid = 4242

        def __init__(self, command: list[str], **kwargs: Any) -> None:
            assert kwargs.get("start_new_session") is True
            started.append(command)

        def wait(self, timeout: float | None = None) -> int:
            raise subprocess.TimeoutExpired("rerun", timeout or 0)

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(subprocess, "Popen", FakeViewer)
    message = open_viewer(path, wait=0.01)
    assert started and started[0][-1] == str(path)
    assert "rerun" in " ".join(started[0][:-1])
    assert "4242" in message and str(path) in message


def test_open_viewer_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nothing.rrd"
    with pytest.raises(OmplTaskspaceError, match="nothing.rrd"):
        open_viewer(missing)
    other = tmp_path / "robot.urdf"
    other.write_text("<robot/>")
    with pytest.raises(OmplTaskspaceError, match=r"a Rerun recording \(.rrd\), not a .urdf"):
        open_viewer(other)
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    with pytest.raises(OmplTaskspaceError, match="is empty"):
        open_viewer(empty)
    garbage = tmp_path / "garbage.rrd"
    garbage.write_text("garbage")
    with pytest.raises(OmplTaskspaceError, match="does not start like one"):
        open_viewer(garbage)
