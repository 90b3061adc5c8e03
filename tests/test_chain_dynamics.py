"""Closed-form pendulum/acrobot dynamics vs Pinocchio, and batch rows vs single states bit for bit.

:class:`~ompl_taskspace.robots.chain_dynamics.ClosedFormChainDynamics` is the propagator of the
``pendulum`` and ``acrobot`` problems; Pinocchio's ABA (``ArticulatedDynamics``) is the
reference. Planners store batch-propagated reachable points as tree states, so a batch row must
equal the single-state propagation (the OMPL propagator) exactly, not approximately.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.core.dynamics import ArticulatedDynamics
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots import make_acrobot, make_car, make_pendulum, make_planar_arm
from ompl_taskspace.robots.chain_dynamics import ClosedFormChainDynamics
from ompl_taskspace.setup import make_setup

SEED = 2009

ROBOTS = {
    "pendulum": lambda: make_pendulum(),
    "pendulum_rod": lambda: make_pendulum(model="rod", length=0.7, mass=1.3, damping=0.3),
    "acrobot": lambda: make_acrobot(),
    "acrobot_other": lambda: make_acrobot(torque_limit=2.0, m1=0.8, m2=1.7, l1=1.3, l2=0.9, lc1=0.4, lc2=0.6),
}


def _states(dyn, rng, count):
    n = dyn.nv
    return np.concatenate([rng.uniform(-math.pi, math.pi, (count, n)), rng.uniform(-6, 6, (count, n))], axis=1)


@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_closed_form_matches_pinocchio(name, integrator):
    robot = ROBOTS[name]()
    cf = ClosedFormChainDynamics(robot, integrator)
    ref = ArticulatedDynamics(robot, integrator)
    rng = np.random.default_rng(SEED)
    X = _states(cf, rng, 40)
    U = rng.uniform(cf.control_low, cf.control_high, (40, cf.control_dim))
    for x, u in zip(X, U, strict=True):
        for duration in (0.005, 0.05, 0.3):
            a, b = cf.propagate(x, u, duration), ref.propagate(x, u, duration)
            d = a - b
            d[: cf.nv] = np.remainder(d[: cf.nv] + math.pi, 2 * math.pi) - math.pi
            assert np.max(np.abs(d)) < 1e-10, (x, u, duration, a, b)


@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
@pytest.mark.parametrize("name", ["pendulum", "acrobot"])
def test_batch_rows_equal_single_states_bit_for_bit(name, integrator):
    cf = ClosedFormChainDynamics(ROBOTS[name](), integrator)
    rng = np.random.default_rng(SEED + 1)
    for rows in (1, 3, cf.vectorise_from - 1, cf.vectorise_from, 57):
        X = _states(cf, rng, rows)
        U = rng.uniform(cf.control_low, cf.control_high, (rows, cf.control_dim))
        single = np.array([cf.propagate(x, u, 0.05) for x, u in zip(X, U, strict=True)])
        assert np.array_equal(cf.propagate_batch(X, U, 0.05), single)
        # one state under many controls, as a reachable set is computed
        single = np.array([cf.propagate(X[0], u, 0.05) for u in U])
        assert np.array_equal(cf.propagate_batch(X[0], U, 0.05), single)


def test_numpy_and_math_sine_agree_on_this_platform():
    """What the bit-for-bit equality rests on (fails loudly on a platform where they differ)."""
    x = np.random.default_rng(SEED).uniform(-50, 50, 20000)
    assert np.array_equal(np.sin(x), np.array([math.sin(v) for v in x]))
    assert np.array_equal(np.cos(x), np.array([math.cos(v) for v in x]))


def test_diverging_integration_gives_nan_both_ways():
    cf = ClosedFormChainDynamics(make_acrobot())
    x = np.array([0.1, 0.2, 1e308, -1e308])
    u = np.array([1.0])
    assert np.isnan(cf.propagate(x, u, 0.05)).all()
    X = np.tile(x, (cf.vectorise_from, 1))
    assert np.isnan(cf.propagate_batch(X, np.tile(u, (len(X), 1)), 0.05)).all()


def test_angles_are_wrapped_like_the_pinocchio_path():
    cf = ClosedFormChainDynamics(make_pendulum())
    x = cf.propagate(np.array([math.pi - 0.01, 7.0]), np.array([0.0]), 0.05)
    assert -math.pi <= x[0] < math.pi and x[0] < 0


def test_rejects_other_robots():
    for robot in (make_car(), make_planar_arm(3)):
        with pytest.raises(InvalidValueError):
            ClosedFormChainDynamics(robot)


@pytest.mark.parametrize("name", ["pendulum", "acrobot"])
def test_problems_propagate_through_the_closed_form_and_ompl_agrees(name):
    problem = make_problem(name)
    assert isinstance(problem.dynamics, ClosedFormChainDynamics)
    assert isinstance(make_problem(name, {"dynamics_model": "pinocchio"}).dynamics, ArticulatedDynamics)
    ss = make_setup(problem)
    si = ss.getSpaceInformation()
    layout = problem.layout
    x = problem.start.copy()
    x[0] = 0.4
    u = problem.dynamics.control_high * 0.7
    start, result = layout.alloc_state(x), layout.alloc_state()
    control = si.getControlSpace().allocControl()
    control[0] = float(u[0])
    si.propagate(start, control, 3, result)
    expected = x
    for _ in range(3):
        expected = problem.dynamics.propagate(expected, u, problem.propagation_step)
    assert np.array_equal(layout.to_numpy(result), expected)


@pytest.mark.parametrize("name", ["pendulum", "acrobot"])
def test_propagate_steps_equals_repeated_single_steps(name):
    cf = ClosedFormChainDynamics(ROBOTS[name]())
    rng = np.random.default_rng(SEED + 2)
    for rows in (2, cf.vectorise_from + 3):
        X = _states(cf, rng, rows)
        U = rng.uniform(cf.control_low, cf.control_high, (rows, cf.control_dim))
        seq = cf.propagate_steps(X, U, 0.05, 6)
        assert seq.shape == (6, rows, 2 * cf.nv)
        for i in range(rows):
            x = X[i]
            for k in range(6):
                x = cf.propagate(x, U[i], 0.05)
                assert np.array_equal(seq[k, i], x)
        assert np.array_equal(
            cf.propagate_steps(X[0], U, 0.05, 2)[1], [cf.propagate(cf.propagate(X[0], u, 0.05), u, 0.05) for u in U]
        )
