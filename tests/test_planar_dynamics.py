"""Closed-form planar chain dynamics (any N, batched) against Pinocchio and against physics."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_taskspace.core.dynamics import ArticulatedDynamics
from ompl_taskspace.robots import make_acrobot, make_passive_arm, make_pendulum, make_planar_arm
from ompl_taskspace.robots.planar_dynamics import PlanarChainDynamics

ROBOTS = {
    "pendulum-point": lambda: make_pendulum(),
    "pendulum-rod": lambda: make_pendulum(model="rod"),
    "acrobot": lambda: make_acrobot(),
    "passive-arm-5": lambda: make_passive_arm(5),
    "planar-arm-7-damped": lambda: make_planar_arm(7, damping=0.1),
}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_accelerations_equal_pinocchio_aba(name: str) -> None:
    robot = ROBOTS[name]()
    closed = PlanarChainDynamics(robot)
    aba = ArticulatedDynamics(robot)
    rng = np.random.default_rng(7)
    n = robot.n_dofs
    for _ in range(25):
        q = rng.uniform(-3, 3, n)
        v = rng.uniform(-2, 2, n)
        u = rng.uniform(closed.control_low, closed.control_high)
        expected = aba.acceleration(robot.q_from_x(q), v, u)
        np.testing.assert_allclose(closed.acceleration(q, v, u), expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["pendulum-point", "acrobot", "passive-arm-5"])
def test_energy_equals_pinocchio(name: str) -> None:
    robot = ROBOTS[name]()
    closed, aba = PlanarChainDynamics(robot), ArticulatedDynamics(robot)
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = rng.uniform(-2, 2, 2 * robot.n_dofs)
        assert closed.energy(x) == pytest.approx(aba.energy(x), abs=1e-10)


@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
def test_trajectories_equal_pinocchio(integrator: str) -> None:
    robot = make_passive_arm(3)
    closed = PlanarChainDynamics(robot, integrator, 0.002)
    aba = ArticulatedDynamics(robot, integrator, 0.002)
    x = np.array([0.3, -0.2, 0.1, 0.0, 0.5, -0.5])
    y = x.copy()
    u = np.array([0.4, -0.3])
    for _ in range(20):
        x, y = closed.propagate(x, u, 0.05), aba.propagate(y, u, 0.05)
    d = closed.angle_mask
    diff = x - y
    diff[d] = np.remainder(diff[d] + np.pi, 2 * np.pi) - np.pi
    assert np.max(np.abs(diff)) < 1e-8


def test_batch_rows_equal_single_propagations() -> None:
    closed = PlanarChainDynamics(make_acrobot())
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (12, 4))
    U = rng.uniform(-5, 5, (12, 1))
    batch = closed.propagate_batch(X, U, 0.05)
    single = np.stack([closed.propagate(x, u, 0.05) for x, u in zip(X, U, strict=True)])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-12)
    from_one = closed.propagate_batch(X[0], U, 0.05)  # one state, many controls
    np.testing.assert_allclose(from_one[3], closed.propagate(X[0], U[3], 0.05), atol=1e-12)


def test_energy_conserved_without_torque_or_damping() -> None:
    """RK4 at h = 1 ms keeps the energy of a swinging 4-link chain within 1e-6 J over 2 s."""
    robot = make_passive_arm(4, damping=0.0)
    closed = PlanarChainDynamics(robot, "rk4", 0.001)
    x = np.concatenate([[1.0, -0.5, 0.4, 0.2], np.zeros(4)])
    e0 = closed.energy(x)
    for _ in range(40):
        x = closed.propagate(x, np.zeros(closed.control_dim), 0.05)
    assert abs(closed.energy(x) - e0) < 1e-6
    assert np.max(np.abs(x[4:])) > 0.5  # it really moved


def test_horizontal_arm_feels_no_gravity_and_long_chains_work() -> None:
    arm = make_planar_arm(1500)
    closed = PlanarChainDynamics(arm, integration_step=0.01)
    x = np.zeros(3000)
    x[:1500] = 0.001
    out = closed.propagate(x, np.zeros(1500), 0.01)
    np.testing.assert_allclose(out, x, atol=1e-12)  # at rest, no gravity in the plane: stays
    u = np.zeros(1500)
    u[0] = 1.0
    moved = closed.propagate(x, u, 0.01)
    assert np.all(np.isfinite(moved)) and moved[1500] > 0


def test_non_finite_state_gives_nan_not_an_exception() -> None:
    closed = PlanarChainDynamics(make_pendulum())
    out = closed.propagate(np.array([np.nan, 0.0]), np.array([0.0]), 0.05)
    assert np.all(np.isnan(out))


def test_rejects_robots_that_are_not_planar_chains() -> None:
    from ompl_taskspace.core.exceptions import InvalidValueError
    from ompl_taskspace.robots import make_car

    with pytest.raises(InvalidValueError, match="planar chain"):
        PlanarChainDynamics(make_car())
