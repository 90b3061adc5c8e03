"""Closed-form planar kinematics vs Pinocchio, Jacobians vs finite differences.

Pinocchio is the reference model of every chain (it reads the generated URDF), and
:class:`~ompl_taskspace.robots.planar_kinematics.PlanarChain` is the closed form the long chains
use; both must describe the same robot. Frames: ``link{k}`` sits at joint ``k`` (point ``p_k``
of the chain), ``tip`` at the end effector ``p_N``. The vertical-plane chains (``"xz"``) map
in-plane ``(u, w)`` to world ``(x, z)``.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots import make_acrobot, make_car, make_passive_arm, make_pendulum, make_planar_arm
from ompl_taskspace.robots.chain import chain_dofs
from ompl_taskspace.robots.planar_kinematics import PLANES, PlanarChain
from ompl_taskspace.robots.robot import _dofs_from_model
from ompl_taskspace.robots.urdf import load_urdf
from ompl_taskspace.spaces.task_space import FramePosition, PlanarEndEffector, numerical_jacobian

RNG_SEED = 20100501


def _chain_robots():
    return {
        "arm2": make_planar_arm(2),
        "arm5": make_planar_arm(5),
        "arm20": make_planar_arm(20),
        "arm50": make_planar_arm(50),
        "arm5_continuous": make_planar_arm(5, joint_limit=math.inf),
        "pendulum": make_pendulum(),
        "pendulum_rod": make_pendulum(model="rod", length=0.7),
        "acrobot": make_acrobot(),
        "passive_arm3": make_passive_arm(3),
        "passive_arm7": make_passive_arm(7),
    }


ROBOTS = _chain_robots()


def _pinocchio_points(robot, data, x):
    """World positions of frames link0..link{N-1}, tip, projected on the chain's plane."""
    model = robot.model
    pin.framesForwardKinematics(model, data, robot.q_from_x(x))
    names = [f"link{k}" for k in range(robot.chain.n_links)] + ["tip"]
    a, b = PLANES[robot.chain.plane]
    pts3 = np.array([data.oMf[model.getFrameId(n)].translation for n in names])
    normal = 3 - a - b
    return pts3[:, [a, b]], pts3[:, normal]


def _pin_jacobian(J):
    """Pinocchio returns a (6,) vector for a one-dof model; always make it (6, nv)."""
    J = np.asarray(J)
    return J.reshape(6, -1)


def _random_q(robot, rng, size=None):
    n = robot.n_dofs
    shape = (n,) if size is None else (size, n)
    return rng.uniform(-math.pi, math.pi, size=shape)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_points_match_pinocchio_frames(name):
    robot = ROBOTS[name]
    data = robot.new_data()
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(20):
        q = _random_q(robot, rng)
        ref, off_plane = _pinocchio_points(robot, data, q)
        np.testing.assert_allclose(robot.chain.points(q), ref, atol=1e-12)
        np.testing.assert_allclose(robot.chain.end_effector(q), ref[-1], atol=1e-12)
        np.testing.assert_allclose(off_plane, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["pendulum", "acrobot", "passive_arm3"])
def test_vertical_chains_hang_down_and_turn_counter_clockwise(name):
    """q = 0 hangs along -z; a small positive angle moves the tip towards +x ((x, z) plane, CCW)."""
    robot = ROBOTS[name]
    chain = robot.chain
    assert chain.plane == "xz"
    tip0 = chain.end_effector(np.zeros(chain.n_links))
    np.testing.assert_allclose(tip0, [0.0, -chain.total_length], atol=1e-12)
    dq = np.zeros(chain.n_links)
    dq[0] = 1e-3
    assert chain.end_effector(dq)[0] > 0.0
    data = robot.new_data()
    ref, _ = _pinocchio_points(robot, data, dq)
    assert ref[-1, 0] > 0.0


def test_total_length_is_fixed_for_every_n():
    for n in (2, 5, 20, 50, 1500):
        chain = make_planar_arm(n).chain
        assert chain.n_links == n
        assert chain.total_length == pytest.approx(1.0, abs=1e-12)
        tip = chain.end_effector(np.zeros(n))
        np.testing.assert_allclose(tip, [1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_end_effector_jacobian_matches_finite_differences_and_pinocchio(name):
    robot = ROBOTS[name]
    chain = robot.chain
    model = robot.model
    data = robot.new_data()
    tip = model.getFrameId("tip")
    a, b = PLANES[chain.plane]
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(5):
        q = _random_q(robot, rng)
        J = chain.jacobian(q)
        assert J.shape == (2, chain.n_links)
        fd = numerical_jacobian(chain.end_effector, q, chain.n_links, eps=1e-6)
        np.testing.assert_allclose(J, fd, atol=1e-8)
        Jp = _pin_jacobian(pin.computeFrameJacobian(model, data, robot.q_from_x(q), tip, pin.LOCAL_WORLD_ALIGNED))
        np.testing.assert_allclose(J, Jp[[a, b]], atol=1e-12)
        # precomputed points give the same Jacobian
        np.testing.assert_allclose(chain.jacobian(q, points=chain.points(q)), J, atol=0)


@pytest.mark.parametrize("name", ["arm5", "arm20", "acrobot", "passive_arm7"])
def test_point_jacobian_matches_finite_differences_and_pinocchio(name):
    robot = ROBOTS[name]
    chain = robot.chain
    model = robot.model
    data = robot.new_data()
    n = chain.n_links
    a, b = PLANES[chain.plane]
    rng = np.random.default_rng(RNG_SEED + 2)
    q = _random_q(robot, rng)
    qp = robot.q_from_x(q)
    pin.computeJointJacobians(model, data, qp)
    pin.updateFramePlacements(model, data)
    for j in range(n + 1):
        Jj = chain.point_jacobian(q, j)
        fd = numerical_jacobian(lambda x, j=j: chain.points(x)[j], q, n, eps=1e-6)
        np.testing.assert_allclose(Jj, fd, atol=1e-8)
        frame = model.getFrameId("tip" if j == n else f"link{j}")
        Jp = _pin_jacobian(pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED))
        np.testing.assert_allclose(Jj, Jp[[a, b]], atol=1e-12)
        # a point does not move with the joints at or beyond it
        np.testing.assert_array_equal(Jj[:, j:], 0.0)
    np.testing.assert_allclose(chain.point_jacobian(q, n), chain.jacobian(q), atol=1e-15)
    for bad in (-1, n + 1):
        with pytest.raises(InvalidValueError):
            chain.point_jacobian(q, bad)


def test_batch_shapes_and_rows_equal_single_evaluations():
    chain = make_planar_arm(7).chain
    rng = np.random.default_rng(RNG_SEED + 3)
    Q = rng.uniform(-math.pi, math.pi, size=(4, 3, 7))
    P = chain.points(Q)
    E = chain.end_effector(Q)
    J = chain.jacobian(Q)
    phi = chain.absolute_angles(Q)
    assert P.shape == (4, 3, 8, 2)
    assert E.shape == (4, 3, 2)
    assert J.shape == (4, 3, 2, 7)
    assert phi.shape == (4, 3, 7)
    for i in range(4):
        for k in range(3):
            np.testing.assert_allclose(P[i, k], chain.points(Q[i, k]), atol=1e-15)
            np.testing.assert_allclose(E[i, k], chain.end_effector(Q[i, k]), atol=1e-15)
            np.testing.assert_allclose(J[i, k], chain.jacobian(Q[i, k]), atol=1e-15)
    np.testing.assert_allclose(E, P[..., -1, :], atol=1e-14)
    # task space batch == single
    ts = PlanarEndEffector(chain)
    X = Q.reshape(-1, 7)
    np.testing.assert_allclose(ts.project_batch(X), np.stack([ts.project(x) for x in X]), atol=1e-15)
    assert ts.project_batch(X).shape == (12, 2)


def test_chain_with_base_offset_and_angle():
    chain = PlanarChain(np.array([0.3, 0.5, 0.2]), base=(1.0, -2.0), base_angle=0.4)
    rng = np.random.default_rng(RNG_SEED + 4)
    q = rng.uniform(-2, 2, size=3)
    phi = 0.4 + np.cumsum(q)
    expected = np.array([1.0, -2.0]) + np.array(
        [(chain.lengths * np.cos(phi)).sum(), (chain.lengths * np.sin(phi)).sum()]
    )
    np.testing.assert_allclose(chain.end_effector(q), expected, atol=1e-14)
    np.testing.assert_allclose(chain.points(q)[0], [1.0, -2.0])
    np.testing.assert_allclose(chain.jacobian(q), numerical_jacobian(chain.end_effector, q, 3), atol=1e-8)
    np.testing.assert_allclose(chain.to_3d(chain.points(q))[:, 2], 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"lengths": np.array([])}, {"lengths": np.array([1.0, -0.1])}, {"lengths": np.array([np.nan])}],
)
def test_chain_rejects_bad_lengths(kwargs):
    with pytest.raises(InvalidValueError):
        PlanarChain(**kwargs)


def test_chain_rejects_unknown_plane():
    with pytest.raises(InvalidValueError, match="plane"):
        PlanarChain(np.ones(2), plane="yz")


# ---------------------------------------------------------------------------- FramePosition
URDF_3D = """<?xml version="1.0"?>
<robot name="spatial">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l4"><inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"/>
  <joint name="yaw" type="continuous">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="5" velocity="2"/>
  </joint>
  <joint name="pitch" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3" rpy="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="5" velocity="2"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.3" effort="5" velocity="1"/>
  </joint>
  <joint name="roll" type="revolute">
    <parent link="l3"/><child link="l4"/><origin xyz="0.1 0 0" rpy="0 0.3 0.5"/><axis xyz="1 1 0"/>
    <limit lower="-3" upper="3" effort="5" velocity="2"/>
  </joint>
  <joint name="hand_joint" type="fixed">
    <parent link="l4"/><child link="hand"/><origin xyz="0.05 0.2 -0.1"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def spatial_robot(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "spatial.urdf"
    path.write_text(URDF_3D)
    return load_urdf(path)


def test_frame_position_jacobian_matches_finite_differences_on_urdf(spatial_robot):
    robot = spatial_robot
    assert [d.kind for d in robot.dofs] == ["angle", "revolute", "linear", "revolute"]
    rng = np.random.default_rng(RNG_SEED + 5)
    for frame, axes in (("hand", (0, 1, 2)), ("l3", (0, 2)), ("l4", (1,))):
        ts = FramePosition(robot, frame, axes)
        for _ in range(5):
            x = np.array([rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(0, 0.3), rng.uniform(-3, 3)])
            J = ts.jacobian(x)
            assert J.shape == (len(axes), 4)
            np.testing.assert_allclose(J, numerical_jacobian(ts.project, x, 4, eps=1e-6), atol=1e-8)


def test_frame_position_project_equals_pinocchio_placement(spatial_robot):
    robot = spatial_robot
    ts = FramePosition(robot, "hand")
    data = robot.new_data()
    x = np.array([0.7, -0.4, 0.1, 1.2])
    pin.framesForwardKinematics(robot.model, data, robot.q_from_x(x))
    np.testing.assert_allclose(ts.project(x), data.oMf[robot.model.getFrameId("hand")].translation, atol=1e-14)
    # the continuous joint is an angle: x and x + 2 pi are the same configuration
    np.testing.assert_allclose(ts.project(x + np.array([2 * math.pi, 0, 0, 0])), ts.project(x), atol=1e-12)


def test_frame_position_jacobian_with_planar_joint():
    """The car's planar joint: minimal coordinates (x, y, theta) vs Pinocchio's body-frame velocity."""
    car = make_car()
    ts = FramePosition(car, "body", (0, 1))
    rng = np.random.default_rng(RNG_SEED + 6)
    for _ in range(5):
        x = np.array([rng.uniform(0, 10), rng.uniform(0, 10), rng.uniform(-math.pi, math.pi)])
        np.testing.assert_allclose(ts.project(x), x[:2], atol=1e-14)
        np.testing.assert_allclose(ts.jacobian(x), numerical_jacobian(ts.project, x, 3), atol=1e-8)


def test_frame_position_matches_planar_end_effector():
    robot = ROBOTS["arm5"]
    fp = FramePosition(robot, "tip", (0, 1))
    pe = PlanarEndEffector(robot.chain)
    rng = np.random.default_rng(RNG_SEED + 7)
    for _ in range(5):
        q = _random_q(robot, rng)
        np.testing.assert_allclose(fp.project(q), pe.project(q), atol=1e-12)
        np.testing.assert_allclose(fp.jacobian(q), pe.jacobian(q), atol=1e-12)


# ---------------------------------------------------------------------------- Dofs
@pytest.mark.parametrize("name", list(ROBOTS))
def test_chain_dofs_equal_the_dofs_pinocchio_reads(name):
    robot = ROBOTS[name]
    links = robot.metadata["links"]
    expected = chain_dofs(links)
    assert list(robot.dofs) == expected
    from_model = _dofs_from_model(robot.model, (), robot.source)
    assert len(from_model) == len(expected)
    for a, b in zip(from_model, expected, strict=True):
        assert a.name == b.name
        assert a.kind == b.kind
        assert a.actuated == b.actuated
        for field in ("lower", "upper", "velocity", "effort", "damping"):
            va, vb = getattr(a, field), getattr(b, field)
            assert va == pytest.approx(vb, rel=1e-12, abs=1e-12), (name, a.name, field, va, vb)


def test_passive_and_actuated_joints():
    assert list(ROBOTS["acrobot"].actuated) == [False, True]
    assert list(ROBOTS["passive_arm7"].actuated) == [False] + [True] * 6
    assert ROBOTS["arm5"].actuated.all()
    assert ROBOTS["pendulum"].actuated.all()


def test_q_x_round_trip_for_continuous_and_revolute_joints():
    rng = np.random.default_rng(RNG_SEED + 8)
    for name in ("arm5", "arm5_continuous", "acrobot"):
        robot = ROBOTS[name]
        x = rng.uniform(-3.1, 3.1, robot.n_dofs)
        q = robot.q_from_x(x)
        assert q.shape == (robot.model.nq,)
        np.testing.assert_allclose(robot.x_from_q(q), x, atol=1e-14)
