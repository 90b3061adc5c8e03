"""The passive arm's integration step: stable on the joint damping for every N (issue 34).

Explicit RK4 on ``M v' = -B v`` is stable for ``h <= 2.785 / lambda_max(M^-1 B)``; the tip links
of a long chain make that rate large, and the passive-arm's old fixed 10 ms step diverged from
N = 10 on. The problem's default step now comes from the chain's own bound.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.dynamics import ArticulatedDynamics
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.plan import load_problem
from ompl_taskspace.robots import make_passive_arm
from ompl_taskspace.robots.passive_arm import (
    STABILITY_LIMITS,
    _mass_matrix,
    damping_rate,
    damping_step_bound,
    holding_torques,
    make_passive_chain,
)

SEED = 3434


def _amplification(A: np.ndarray, h: float, integrator: str) -> float:
    """Spectral radius of one step of ``integrator`` on ``v' = A v`` with step ``h``."""
    Z = h * A
    eye = np.eye(len(A))
    R = eye + Z if integrator == "semi_implicit_euler" else eye + Z + Z @ Z / 2 + Z @ Z @ Z / 6 + Z @ Z @ Z @ Z / 24
    return float(np.abs(np.linalg.eigvals(R)).max())


@pytest.mark.parametrize("n", [3, 10, 20])
def test_mass_matrix_is_pinocchios(n):
    robot = make_passive_arm(n)
    q = np.random.default_rng(SEED).uniform(-3, 3, n)
    M = np.array(pin.crba(robot.model, robot.new_data(), robot.q_from_x(q)))
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(_mass_matrix(robot.metadata["links"], q), M, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("integrator", sorted(STABILITY_LIMITS))
@pytest.mark.parametrize("n", [5, 10, 20])
def test_the_bound_separates_stable_from_growing_damping_modes(n, integrator):
    """Just below the bound the damped modes decay every step, just above it the fastest one grows."""
    rng = np.random.default_rng(SEED + n)
    masses, lengths = rng.uniform(0.7, 1.3, (2, n)) / n
    robot = make_passive_chain("chain", masses, lengths, 1.0, damping=0.01)
    links = robot.metadata["links"]
    bound = damping_step_bound(links, integrator)
    assert bound == pytest.approx(STABILITY_LIMITS[integrator] / damping_rate(links))
    A = -np.linalg.solve(_mass_matrix(links, np.zeros(n)), np.diag([lk.damping for lk in links]))
    assert _amplification(A, 0.99 * bound, integrator) <= 1.0
    assert _amplification(A, 1.02 * bound, integrator) > 1.0


def test_no_damping_has_no_bound():
    assert damping_step_bound(make_passive_arm(10, damping=0.0).metadata["links"], "rk4") == np.inf


def _free_motion(dynamics, n, seconds, step=0.05):
    x = np.zeros(2 * n)
    x[0], x[1 : n - 1] = 1.2, 0.3  # swung out and bent, at rest
    energies, states = [dynamics.energy(x)], [x]
    for _ in range(round(seconds / step)):
        x = dynamics.propagate(x, np.zeros(n - 1), step)
        energies.append(dynamics.energy(x) if np.isfinite(x).all() else np.nan)
        states.append(x)
    return np.array(energies), np.array(states)


@pytest.mark.parametrize("n", [10, 20])
def test_default_free_motion_stays_bounded_and_loses_energy_monotonically(n):
    """Free motion at the problem's defaults (RK4, damping 0.01): finite, bounded, and its energy never rises."""
    problem = load_problem("passive-arm", {"n_links": str(n)})
    assert problem.dynamics.integrator == "rk4"
    energies, states = _free_motion(problem.dynamics, n, 2.0)
    assert np.isfinite(states).all()
    assert np.all(np.diff(energies) <= 1e-9 * abs(energies[0]))
    # bounded: the kinetic energy never exceeds what the fall from the start to hanging at rest can give
    lowest = problem.dynamics.energy(np.zeros(2 * n))
    kinetic = energies - [problem.dynamics.energy(np.concatenate([x[:n], np.zeros(n)])) for x in states]
    assert kinetic.max() <= energies[0] - lowest
    assert energies[-1] < energies[0] - 1e-4  # the damping takes energy


def test_the_old_fixed_step_diverged_at_ten_links():
    """What the default step replaces: RK4 at 10 ms is above the bound (6.3 ms) and the motion diverges."""
    robot = make_passive_arm(10)
    assert damping_step_bound(robot.metadata["links"], "rk4") == pytest.approx(6.27e-3, rel=1e-2)
    energies, _ = _free_motion(ArticulatedDynamics(robot, "rk4", 0.01), 10, 2.0)
    assert not np.isfinite(energies[-1])


def test_a_step_above_the_bound_is_refused_naming_it():
    with pytest.raises(InvalidValueError, match=r"integration_step.*at most 0\.00627 s"):
        load_problem("passive-arm", {"n_links": "10", "integration_step": "0.01"})
    # a step above the bound is fine when the propagation step is below it (the sub-step is the shorter)
    load_problem("passive-arm", {"n_links": "10", "integration_step": "0.01", "propagation_step": "0.005"})
    # and the default stays 10 ms where the damping allows it (N = 5: bound 60 ms)
    assert load_problem("passive-arm", {}).dynamics.integration_step == 0.01


def test_holding_torques_are_the_gravity_forces_of_the_horizontal_chain():
    robot = make_passive_arm(6)
    q = np.zeros(6)
    q[0] = np.pi / 2  # the whole chain straight out horizontally
    g = np.array(pin.computeGeneralizedGravity(robot.model, robot.new_data(), robot.q_from_x(q)))
    np.testing.assert_allclose(np.abs(g), holding_torques(robot.metadata["links"]), rtol=1e-9)


@pytest.mark.parametrize("n", [3, 10, 20])
def test_the_straight_chain_has_the_fastest_damped_mode(n):
    """The default step's bound is taken at the straight chain: no configuration tried has a faster damped mode."""
    rng = np.random.default_rng(SEED + 7 * n)
    masses, lengths = rng.uniform(0.7, 1.3, (2, n)) / n
    links = make_passive_chain("chain", masses, lengths, 1.0, damping=0.01).metadata["links"]
    straight = damping_rate(links)
    for scale in (0.05, 0.5, np.pi):
        for q in rng.uniform(-scale, scale, (100, n)):
            assert damping_rate(links, q) <= straight * (1 + 1e-9)


@pytest.mark.parametrize(
    ("name", "params"),
    [("acrobot", {"damping": "1000"}), ("pendulum", {"damping": "100", "mass": "0.01"})],
)
def test_the_acrobot_and_pendulum_refuse_a_step_above_the_damping_bound(name: str, params: dict) -> None:
    """As the passive arm does: at that damping every propagation diverged to NaN (the acrobot) or to 1e81 (the
    pendulum) before; below the bound the same problem builds and propagates finitely."""
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.problems.common import damping_bound

    with pytest.raises(InvalidValueError, match="unstable on this robot's joint damping"):
        make_problem(name, params)
    ok = make_problem(name, {**params, "integration_step": "0.0001"})
    assert damping_bound(ok.dynamics) > 1e-4
    x = ok.dynamics.propagate(ok.start, np.zeros(ok.dynamics.control_dim), 0.25)
    assert np.all(np.isfinite(x))
