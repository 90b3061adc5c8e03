"""How far a robot moves between two checked states: the point-speed bound and the warning it drives.

OMPL checks a control path only at its propagation steps, so the ``urdf`` problem warns when a
point of the robot can move further than the thinnest obstacle in one step. The bound
(:meth:`Robot.max_point_speed`) is checked against finite differences of the collision geometry's
points on random configurations and joint velocities, for revolute, prismatic and mimic joints,
and against its closed form on the straight two-link arm, where it is reached.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots import load_urdf

TWO_LINK = Path(__file__).resolve().parents[1] / "benchmarks" / "problems" / "two_link.urdf"

# a 3D arm: yaw, pitch, a prismatic slide, a box on the slide and a finger mimicking the pitch joint
THREE_D = """<?xml version="1.0"?>
<robot name="slide_arm">
  <link name="base"/>
  <link name="l1"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.04" length="0.3"/></geometry>
    </collision></link>
  <link name="l2"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.05 0.05"/></geometry></collision>
    </link>
  <link name="l3"><collision><origin xyz="0.05 0 0"/><geometry><box size="0.1 0.08 0.03"/></geometry></collision>
    </link>
  <link name="finger"><collision><origin xyz="0.03 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    </link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="1.5"/></joint>
  <joint name="pitch" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="5" velocity="2.5"/></joint>
  <joint name="slide" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-0.1" upper="0.2" effort="5" velocity="0.3"/></joint>
  <joint name="curl" type="revolute"><parent link="l3"/><child link="finger"/><origin xyz="0.1 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="5" velocity="2"/>
    <mimic joint="pitch" multiplier="0.5" offset="0.1"/></joint>
</robot>
"""


def _sphere_points(geometry: Any, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points of a coal geometry's bounding sphere (the six axis points, its bounding box's corners and ``n``
    points of that box, each pulled onto the sphere when outside it), in the geometry's frame."""
    geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    centre, radius = np.asarray(geometry.aabb_center), float(geometry.aabb_radius)
    corners = np.array([[(lo, hi)[(k >> i) & 1][i] for i in range(3)] for k in range(8)])
    pts = np.vstack(
        [centre + radius * np.vstack([np.eye(3), -np.eye(3)]), corners, lo + rng.random((n, 3)) * (hi - lo)]
    )
    offset = pts - centre
    norm = np.linalg.norm(offset, axis=1, keepdims=True)
    return centre + offset * np.minimum(1.0, radius / np.maximum(norm, 1e-12))


def _fastest_point(robot: Any, q: np.ndarray, qdot: np.ndarray, rng: np.random.Generator, eps: float = 1e-6) -> float:
    """The largest finite-difference speed of points on the geometry at ``q`` moving at ``qdot`` [m/s]."""
    model, geom = robot.model, robot.collision_model
    data, gdata = model.createData(), geom.createData()
    placements = []
    for qq in (q, pin.integrate(model, q, eps * qdot)):
        pin.updateGeometryPlacements(model, data, geom, gdata, qq)
        placements.append([pin.SE3(p) for p in gdata.oMg])
    fastest = 0.0
    for g, obj in enumerate(geom.geometryObjects):
        pts = _sphere_points(obj.geometry, 20, rng)
        a = pts @ placements[0][g].rotation.T + placements[0][g].translation
        b = pts @ placements[1][g].rotation.T + placements[1][g].translation
        fastest = max(fastest, float(np.max(np.linalg.norm(b - a, axis=1)) / eps))
    return fastest


def test_the_bound_is_reached_on_the_straight_two_link_arm() -> None:
    robot = load_urdf(TWO_LINK)
    # the hand's sphere (radius 0.04) 1 m from the shoulder and 0.5 m from the elbow, both at 2 rad/s
    bound = robot.max_point_speed([2.0, 2.0])
    assert bound == pytest.approx(2.0 * (1.0 + 0.04) + 2.0 * (0.5 + 0.04))
    fastest = _fastest_point(robot, np.zeros(2), np.array([2.0, 2.0]), np.random.default_rng(0))
    assert fastest == pytest.approx(bound, rel=1e-5)  # the sphere's far point


# a cart on a rail along x (Pinocchio's JointModelPX, whose name has no "Prismatic") carrying a 0.3 m arm
RAIL = """<?xml version="1.0"?>
<robot name="rail">
  <link name="base"/>
  <link name="cart"><inertial><mass value="2.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial><collision><geometry><box size="0.1 0.1 0.05"/></geometry></collision></link>
  <link name="arm"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.15 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.02" length="0.3"/></geometry>
    </collision></link>
  <link name="tip"/>
  <joint name="rail" type="prismatic"><parent link="base"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="2" effort="20" velocity="1"/></joint>
  <joint name="pivot" type="revolute"><parent link="cart"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="1"/></joint>
  <joint name="tipj" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""
URDFS = {"slide_arm": THREE_D, "rail": RAIL}


@pytest.mark.parametrize("urdf", ["two_link", "slide_arm", "rail"])
def test_no_point_moves_faster_than_the_bound(urdf: str, tmp_path: Path) -> None:
    path = TWO_LINK
    if urdf in URDFS:
        path = tmp_path / f"{urdf}.urdf"
        path.write_text(URDFS[urdf])
    robot = load_urdf(path)
    speeds = np.array([d.velocity for d in robot.dofs])
    bound = robot.max_point_speed(speeds)
    rng = np.random.default_rng(1)
    fastest = 0.0
    for _ in range(60):
        q = pin.randomConfiguration(robot.model)
        qdot = speeds * rng.choice([-1.0, 1.0], size=len(speeds)) * rng.uniform(0.5, 1.0, size=len(speeds))
        # points of the bounding spheres the bound is made of (they hold the geometry)
        fastest = max(fastest, _fastest_point(robot, q, qdot, rng))
    assert 0.3 * bound < fastest <= bound * (1 + 1e-6)


def test_an_axis_aligned_slider_counts_as_linear_motion(tmp_path: Path) -> None:
    """The rail alone at 1 m/s moves every point at 1 m/s (the bound was 0.303: its speed read as an angular rate
    about the cart, its travel left out); the default task-space bounds of the tip reach over the rail's 2 m."""
    from ompl_taskspace.spaces.task_space import FramePosition

    path = tmp_path / "rail.urdf"
    path.write_text(RAIL)
    robot = load_urdf(path)
    assert robot.max_point_speed([1.0, 0.0]) >= 1.0
    assert robot.max_point_speed([1.0, 1.0]) >= 1.0 + 0.3
    low, high = FramePosition(robot, "tip", (0, 1)).bounds
    assert np.all(high >= 2.3) and np.all(low <= -2.3)


def test_bad_speeds_are_refused() -> None:
    robot = load_urdf(TWO_LINK)
    for speeds in ([1.0], [1.0, float("inf")]):
        with pytest.raises(InvalidValueError, match="2 finite speeds"):
            robot.max_point_speed(speeds)


def _warnings(caplog: pytest.LogCaptureFixture, **values: str) -> list[str]:
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="ompl_taskspace.problems.urdf"):
        make_problem("urdf", {"robot": str(TWO_LINK), "goal": "1 1", **values})
    return [r.getMessage() for r in caplog.records if "propagation_step" in r.getMessage()]


def test_a_step_that_can_cross_a_thin_obstacle_is_warned_with_a_step_that_cannot(
    caplog: pytest.LogCaptureFixture,
) -> None:
    plate = "box(0.6, 0.3, 0, 0.021, 0.4, 0.2)"  # 2.1 cm thick; at 0.05 s a point moves up to 0.158 m
    (message,) = _warnings(caplog, obstacles=plate)
    assert "'obstacle0_box' is thick (0.021 m)" in message and "0.158 m" in message
    safe = message.split("propagation_step = ")[1].split()[0]
    assert 0.003 < float(safe) < 0.0034  # half the thickness at the bound's 3.16 m/s
    assert _warnings(caplog, obstacles=plate, propagation_step=safe) == []
    assert _warnings(caplog, obstacles="box(0.6, 0.3, 0, 0.3, 0.4, 0.2)") == []  # thicker than a step's motion
    assert _warnings(caplog) == []  # no obstacle
