"""Polar centre of mass, joint and phase task spaces: Jacobians and drifts against finite
differences and against Pinocchio's centre-of-mass algorithms."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots import make_acrobot, make_passive_arm, make_planar_arm
from ompl_taskspace.spaces.com_task_space import PolarCom, com_phase_space
from ompl_taskspace.spaces.joint_task_space import JointTaskSpace
from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace
from ompl_taskspace.spaces.task_space import numerical_jacobian

ROBOTS = {
    "passive-arm-2": lambda: make_passive_arm(2),
    "passive-arm-7": lambda: make_passive_arm(7),
    "acrobot": lambda: make_acrobot(),  # unequal links, COM not at the middle
    "planar-arm-4": lambda: make_planar_arm(4),  # horizontal plane, base angle 0
}


def _states(n: int, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.concatenate([rng.uniform(-2.5, 2.5, n), rng.uniform(-2, 2, n)]) for _ in range(count)]


@pytest.mark.parametrize("name", list(ROBOTS))
def test_com_and_com_jacobian_equal_pinocchio(name: str) -> None:
    robot = ROBOTS[name]()
    ts = PolarCom.from_robot(robot)
    axes = [0, 2] if robot.chain.plane == "xz" else [0, 1]
    model = robot.model
    data = model.createData()
    n = robot.n_dofs
    for x in _states(n, 10, 1):
        q, v = x[:n], x[n:]
        qp = robot.q_from_x(q)
        com = pin.centerOfMass(model, data, qp, v, np.zeros(n))
        np.testing.assert_allclose(ts.com(q), np.asarray(com)[axes], atol=1e-12)
        np.testing.assert_allclose(ts.com_drift(q, v), np.asarray(data.acom[0])[axes], atol=1e-10)
        J = pin.jacobianCenterOfMass(model, data, qp)
        np.testing.assert_allclose(ts.com_jacobian(q), np.asarray(J)[axes], atol=1e-12)


@pytest.mark.parametrize("name", list(ROBOTS))
@pytest.mark.parametrize("components", [("theta", "r"), ("theta",), ("r",)])
def test_jacobian_and_drift_equal_finite_differences(name: str, components: tuple[str, ...]) -> None:
    robot = ROBOTS[name]()
    ts = PolarCom.from_robot(robot, components)
    n = robot.n_dofs
    for x in _states(n, 8, 2):
        H, drift = ts.jacobian_and_drift(x)
        assert H.shape == (len(components), n)
        np.testing.assert_allclose(H, numerical_jacobian(ts.project, x, n), atol=1e-7)
        # H' q' is the task's second derivative along q(t) = q + t q' (zero joint acceleration);
        # theta is unwrapped around t = 0 so that a value near +-pi differentiates correctly
        v = x[n:]

        def y(t: float, x: np.ndarray = x, v: np.ndarray = v) -> np.ndarray:
            return ts.project(np.concatenate([x[:n] + t * v, v]))

        h = 1e-4
        y0 = y(0.0)
        d2 = []
        for t in (h, -h):
            dy = y(t) - y0
            dy[ts.angle_mask] = np.remainder(dy[ts.angle_mask] + math.pi, 2 * math.pi) - math.pi
            d2.append(dy)
        np.testing.assert_allclose(drift, (d2[0] + d2[1]) / h**2, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(ts.jacobian_dot_times_v(x), drift)
        np.testing.assert_allclose(ts.velocity(x), H @ v)


def test_batch_equals_single_states_and_angle_convention() -> None:
    robot = make_passive_arm(5)
    ts = PolarCom.from_robot(robot)
    X = np.array(_states(5, 6, 3))
    Hb, db = ts.jacobian_and_drift(X)
    Y = ts.project_batch(X)
    for k, x in enumerate(X):
        H, d = ts.jacobian_and_drift(x)
        np.testing.assert_allclose(Hb[k], H, atol=1e-14)
        np.testing.assert_allclose(db[k], d, atol=1e-12)
        np.testing.assert_allclose(Y[k], ts.project(x), atol=1e-14)
    hanging = ts.project(np.zeros(10))
    assert hanging == pytest.approx([0.0, ts.r_max])  # theta = 0 hanging down, r_max straight
    upright = ts.project(np.r_[math.pi, np.zeros(9)])
    assert abs(abs(upright[0]) - math.pi) < 1e-12
    assert ts.r_max == pytest.approx(0.5)  # uniform 1 m arm: COM at the middle
    assert ts.project(np.r_[0.3, np.zeros(9)])[0] == pytest.approx(0.3)  # a rigid chain turns its COM with it


def test_select_shares_the_evaluation_and_the_values() -> None:
    ts = PolarCom.from_robot(make_passive_arm(4))
    theta, radius = ts.select(("theta",)), ts.select(("r",))
    x = _states(4, 1, 4)[0]
    y, H, d = ts.task_terms(x)
    for k, part in enumerate((theta, radius)):
        yk, Hk, dk = part.task_terms(x)
        np.testing.assert_array_equal(yk, y[[k]])
        np.testing.assert_array_equal(Hk, H[[k]])
        np.testing.assert_array_equal(dk, d[[k]])


def test_bad_inputs_say_what_is_valid() -> None:
    robot = make_passive_arm(3)
    with pytest.raises(InvalidValueError, match="components"):
        PolarCom.from_robot(robot, ("r", "theta"))
    with pytest.raises(InvalidValueError, match="masses"):
        PolarCom(robot.chain, [1.0, 1.0], [0.1, 0.1, 0.1])
    with pytest.raises(InvalidValueError, match="indices"):
        JointTaskSpace(3, [0, 3])
    with pytest.raises(InvalidValueError, match="positions and"):
        PolarCom.from_robot(robot).jacobian_and_drift(np.zeros(3))


def test_joint_task_space_is_a_selection() -> None:
    robot = make_acrobot()
    passive, actuated = JointTaskSpace.passive(robot), JointTaskSpace.actuated(robot)
    x = np.array([0.3, -1.2, 0.5, 0.7])
    assert passive.project(x) == pytest.approx([0.3]) and actuated.project(x) == pytest.approx([-1.2])
    np.testing.assert_array_equal(passive.jacobian(x), [[1.0, 0.0]])
    np.testing.assert_array_equal(actuated.jacobian_and_drift(x)[1], [0.0])
    np.testing.assert_allclose(actuated.jacobian(x), numerical_jacobian(actuated.project, x, 2))


def test_phase_task_space_scales_and_splits() -> None:
    robot = make_passive_arm(3)
    polar = PolarCom.from_robot(robot)
    phase = PhaseTaskSpace(polar, [-8, -1], [8, 1], 0.3, weights=[1.0, 5.0])
    x = _states(3, 1, 5)[0]
    z = phase.project(x)
    y, H, _ = polar.task_terms(x)
    np.testing.assert_allclose(z, np.concatenate([[1, 5] * y, 0.3 * np.array([1, 5]) * (H @ x[3:])]))
    y2, ydot = phase.split(z)
    np.testing.assert_allclose(y2, y)
    np.testing.assert_allclose(ydot, H @ x[3:])
    np.testing.assert_allclose(phase.project_batch(np.array([x, x]))[1], z, atol=1e-13)
    assert phase.dimension == 4 and phase.angle_mask.tolist() == [True, False, False, False]
    space = com_phase_space(robot)
    low, high = space.bounds
    assert low[1] == pytest.approx(5 * 0.9 * polar.r_max) and high[1] == pytest.approx(5 * polar.r_max)


def test_phase_task_state_is_kept_for_the_last_state_only() -> None:
    """The phase keeps ``(y, y')`` of its last state (planner and controller ask twice): equal
    states give the identical pair, another state a new one, and the kept arrays are read-only."""
    robot = make_passive_arm(4)
    polar = PolarCom.from_robot(robot)
    phase = PhaseTaskSpace(polar, [-8, -1], [8, 1], 0.3, weights=[1.0, 5.0])
    rng = np.random.default_rng(3)
    a, b = rng.uniform(-1, 1, 8), rng.uniform(-1, 1, 8)
    for x in (a, b, a.copy(), a, b):
        y, ydot = phase.task_state(x)
        np.testing.assert_array_equal(y, polar.project(x))
        np.testing.assert_array_equal(ydot, polar.jacobian(x) @ x[4:])
        np.testing.assert_array_equal(phase.project(x), phase.phase(y, ydot))
        with pytest.raises(ValueError):
            y[0] = 0.0
    assert phase.task_state(a)[0] is phase.task_state(a.copy())[0]
    # a batch of states projects row by row, past the one-state memo
    np.testing.assert_array_equal(phase.project(np.array([a, b])), np.array([phase.project(a), phase.project(b)]))
