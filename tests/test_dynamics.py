"""Dynamics: Pinocchio ABA vs the textbook equations, integrator energy behaviour, exact kinematics.

References:

* pendulum: ``I theta'' + b theta' + m g l_c sin(theta) = tau`` with ``I`` about the pivot
  (point mass: ``I = m l^2``, ``l_c = l``; uniform rod: ``I = m l^2 / 3``, ``l_c = l / 2``);
* acrobot (Spong 1995, ``q = 0`` hanging down, shoulder passive, viscous damping ``b q'``):
  ``M(q) q'' + C(q, q') q' + G(q) + b q' = (0, tau)``;
* kinematic car: the bicycle ODE ``x' = v cos th, y' = v sin th, th' = v tan(phi) / L`` (or
  ``th' = omega``), integrated here by a fine fixed-step RK4 as the reference.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from conftest import benchmark_script

from ompl_taskspace.core.dynamics import ArticulatedDynamics, KinematicJoints, wrap_angles
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots import KinematicCar, make_acrobot, make_passive_arm, make_pendulum, make_planar_arm

G = 9.81
SEED = 1995


# ---------------------------------------------------------------------------- pendulum
@pytest.mark.parametrize(
    ("model", "mass", "length", "damping"),
    [("point", 1.0, 1.0, 0.1), ("point", 2.5, 0.6, 0.0), ("rod", 1.0, 1.0, 0.1), ("rod", 0.7, 1.8, 0.3)],
)
def test_pendulum_aba_matches_equation_of_motion(model, mass, length, damping):
    robot = make_pendulum(mass=mass, length=length, damping=damping, torque_limit=10.0, model=model)
    dyn = ArticulatedDynamics(robot)
    inertia, lc = (mass * length**2, length) if model == "point" else (mass * length**2 / 3, length / 2)
    rng = np.random.default_rng(SEED)
    for _ in range(50):
        th, om, tau = rng.uniform(-math.pi, math.pi), rng.uniform(-8, 8), rng.uniform(-10, 10)
        acc = dyn.acceleration(robot.q_from_x(np.array([th])), np.array([om]), np.array([tau]))
        expected = (tau - damping * om - mass * G * lc * math.sin(th)) / inertia
        assert acc[0] == pytest.approx(expected, rel=1e-10, abs=1e-10)


def test_pendulum_hangs_still_at_the_bottom_and_falls_from_the_side():
    dyn = ArticulatedDynamics(make_pendulum())
    np.testing.assert_allclose(dyn.propagate(np.zeros(2), np.zeros(1), 1.0), 0.0, atol=1e-14)
    # released horizontally (theta = pi/2), it swings back towards theta = 0
    x = dyn.propagate(np.array([math.pi / 2, 0.0]), np.zeros(1), 0.1)
    assert x[0] < math.pi / 2 and x[1] < 0


# ---------------------------------------------------------------------------- acrobot
def _spong(p, q, v, tau):
    """Spong's closed-form acrobot model: returns ``(M, C q' + G + b q', q'')``."""
    m1, m2, l1, lc1, lc2, I1, I2 = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2"))
    b = np.array([p["b1"], p["b2"]])
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    M = np.array(
        [
            [I1 + I2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2), I2 + m2 * (lc2**2 + l1 * lc2 * c2)],
            [I2 + m2 * (lc2**2 + l1 * lc2 * c2), I2 + m2 * lc2**2],
        ]
    )
    h = m2 * l1 * lc2 * s2
    Cv = np.array([-2 * h * v[0] * v[1] - h * v[1] ** 2, h * v[0] ** 2])
    Gq = np.array([(m1 * lc1 + m2 * l1) * G * s1 + m2 * G * lc2 * s12, m2 * G * lc2 * s12])
    bias = Cv + Gq + b * v
    acc = np.linalg.solve(M, np.array([0.0, tau]) - bias)
    return M, bias, acc


@pytest.mark.parametrize(
    "overrides",
    [{}, {"m1": 0.8, "m2": 1.7, "l1": 1.3, "l2": 0.9, "lc1": 0.4, "lc2": 0.6, "I1": 0.2, "I2": 0.05}],
    ids=["spong", "other"],
)
def test_acrobot_aba_matches_spong_closed_form(overrides):
    robot = make_acrobot(torque_limit=5.0, **overrides)
    p = robot.metadata["params"]
    dyn = ArticulatedDynamics(robot)
    assert dyn.control_dim == 1  # the shoulder is passive
    data = robot.model.createData()
    rng = np.random.default_rng(SEED + 1)
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 2)
        v = rng.uniform(-6, 6, 2)
        tau = rng.uniform(-5, 5)
        M, bias, acc = _spong(p, q, v, tau)
        qp = robot.q_from_x(q)
        np.testing.assert_allclose(pin.crba(robot.model, data, qp), M, rtol=1e-12, atol=1e-12)
        nle = pin.nonLinearEffects(robot.model, data, qp, v)
        np.testing.assert_allclose(nle + np.array([p["b1"], p["b2"]]) * v, bias, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(dyn.acceleration(qp, v, np.array([tau])), acc, rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------------------- energy
def _energy_errors(robot, integrator, x0, step=0.005, seconds=10.0, every=0.05):
    """Relative energy errors ``|E(t) - E(0)| / (E(0) - E_rest)`` sampled every ``every`` seconds.

    ``E_rest`` is the energy hanging at rest (q = 0, v = 0), so the denominator is the energy
    the motion has above its lowest state (never near zero for the starts used here).
    """
    dyn = ArticulatedDynamics(robot, integrator, step)
    e_rest = dyn.energy(np.zeros_like(x0))
    e0 = dyn.energy(x0)
    assert e0 - e_rest > 1.0
    x = x0.copy()
    u = np.zeros(dyn.control_dim)
    errs = []
    for _ in range(round(seconds / every)):
        x = dyn.propagate(x, u, every)
        errs.append(dyn.energy(x) - e0)
    return np.abs(np.array(errs)) / (e0 - e_rest)


def test_pendulum_energy_semi_implicit_euler_bounded_rk4_tight():
    """Undamped pendulum, zero torque, 10 s, sub-step 5 ms, released from theta = 2 rad.

    Bounds: semi-implicit Euler keeps the relative energy error below 1 % (measured 0.65 %) and
    it does not grow (the last 2 s are no worse than the first 2 s: symplectic, constant
    inertia); it is first order (halving the step halves it, ratio in [1.6, 2.4]).
    RK4 stays below 1e-8 (measured 5e-10).
    """
    robot = make_pendulum(damping=0.0)
    x0 = np.array([2.0, 0.0])
    sie = _energy_errors(robot, "semi_implicit_euler", x0)
    assert sie.max() < 1e-2
    assert sie[-40:].max() <= 1.05 * sie[:40].max()
    sie_half = _energy_errors(robot, "semi_implicit_euler", x0, step=0.0025)
    assert 1.6 < sie.max() / sie_half.max() < 2.4
    rk4 = _energy_errors(robot, "rk4", x0)
    assert rk4.max() < 1e-8
    assert rk4.max() < 1e-5 * sie.max()


def test_acrobot_energy_semi_implicit_euler_bounded_rk4_tight():
    """Undamped acrobot, zero torque, 10 s, sub-step 5 ms, from q = (1, 0.5) at rest.

    Bounds: semi-implicit Euler (in velocity form, not symplectic for a configuration-dependent
    mass matrix) stays below 10 % relative energy error over 10 s (measured 5.1 %) and is first
    order (a 5x smaller step gives a 3.5x-7x smaller error). RK4 stays below 1e-6 (measured 1.1e-7).
    """
    robot = make_acrobot(damping=0.0)
    x0 = np.array([1.0, 0.5, 0.0, 0.0])
    sie = _energy_errors(robot, "semi_implicit_euler", x0)
    assert sie.max() < 0.10
    sie_fine = _energy_errors(robot, "semi_implicit_euler", x0, step=0.001)
    assert 3.5 < sie.max() / sie_fine.max() < 7.0
    rk4 = _energy_errors(robot, "rk4", x0)
    assert rk4.max() < 1e-6


def test_passive_arm_energy_rk4_tight():
    """Undamped 5-link passive arm, zero torque, 10 s, sub-step 5 ms: RK4 below 5e-3 (measured 7.7e-4)."""
    robot = make_passive_arm(5, damping=0.0)
    x0 = np.r_[1.0, 0.3, -0.2, 0.1, 0.4, np.zeros(5)]
    assert _energy_errors(robot, "rk4", x0).max() < 5e-3


@pytest.mark.xfail(
    strict=True,
    reason="known: velocity-form semi-implicit Euler gains energy on multi-link chains; the undamped "
    "5-link passive arm diverges within 10 s at a 5 ms sub-step, which is why rk4 is the default of every "
    "multi-link chain problem (acrobot, arm, passive-arm) and of the E3 benchmark configs",
)
def test_passive_arm_energy_semi_implicit_euler_bounded():
    """Undamped 5-link passive arm, zero torque, 10 s, default 5 ms sub-step: below 10 % (fails today)."""
    robot = make_passive_arm(5, damping=0.0)
    x0 = np.r_[1.0, 0.3, -0.2, 0.1, 0.4, np.zeros(5)]
    errs = _energy_errors(robot, "semi_implicit_euler", x0)
    assert np.all(np.isfinite(errs)) and errs.max() < 0.10


def _swing_drift(dyn, n: int, seconds: float = 5.0, angle: float = 1.0) -> float:
    """Largest relative energy error of an undamped swing (``benchmarks/chain_energy_drift.py``'s measure)."""
    return benchmark_script("chain_energy_drift").swing_drift(dyn, n, seconds, angle)[0]


def test_e3_integration_keeps_the_energy_of_an_undamped_n20_swing():
    """Issue 34: the integration of the N = 20 swing-up benchmark, undamped, 5 s: energy error below 0.5 %.

    The config's own [problem] section (RK4, 1 ms sub-steps) with damping 0 (measured 1.2e-6 relative,
    benchmarks/results/energy/ENERGY_DRIFT.md); the same swing with the old setting, semi-implicit Euler
    at 1 ms, gains more than 5 % (measured +7.2 %): the test tells the two apart.
    """
    from pathlib import Path

    from ompl_taskspace.plan import load_problem

    cfg = Path(__file__).resolve().parents[1] / "benchmarks" / "pfl_swingup_n20.cfg"
    problem = load_problem(str(cfg), {"damping": "0"})
    assert problem.dynamics.integrator == "rk4"
    assert _swing_drift(problem.dynamics, 20) < 5e-3
    old = load_problem(str(cfg), {"damping": "0", "integrator": "semi_implicit_euler", "integration_step": "0.001"})
    assert _swing_drift(old.dynamics, 20) > 0.05


@pytest.mark.parametrize(
    ("name", "overrides", "n"),
    [("passive-arm", {"n_links": "20", "damping": "0"}, 20), ("acrobot", {"damping": "0"}, 2)],
)
def test_chain_problem_defaults_keep_the_energy_of_an_undamped_swing(name, overrides, n):
    """Every multi-link chain problem's default integration keeps a 5 s undamped swing within 0.5 % of its energy.

    passive-arm at N = 20: RK4 at 10 ms (measured 0.10 %); acrobot: RK4 at 5 ms.
    """
    from ompl_taskspace.plan import load_problem

    problem = load_problem(name, overrides)
    assert problem.dynamics.integrator == "rk4"
    assert _swing_drift(problem.dynamics, n) < 5e-3


def test_damping_dissipates_energy():
    robot = make_acrobot(damping=0.1)
    dyn = ArticulatedDynamics(robot, "rk4")
    x = np.array([1.0, 0.5, 0.0, 0.0])
    energies = [dyn.energy(x)]
    for _ in range(20):
        x = dyn.propagate(x, np.zeros(1), 0.1)
        energies.append(dyn.energy(x))
    assert np.all(np.diff(energies) < 1e-9)
    assert energies[-1] < energies[0] - 0.1


def test_propagation_splits_into_the_same_sub_steps():
    """Two half-durations with the same sub-step give the same state as one full duration."""
    robot = make_acrobot()
    for integrator in ("semi_implicit_euler", "rk4"):
        dyn = ArticulatedDynamics(robot, integrator, 0.005)
        x = np.array([0.3, -0.2, 1.0, 2.0])
        u = np.array([1.5])
        one = dyn.propagate(x, u, 0.05)
        two = dyn.propagate(dyn.propagate(x, u, 0.025), u, 0.025)
        np.testing.assert_allclose(one, two, atol=1e-12)
        assert not np.allclose(one, x)


def test_articulated_batch_equals_single_and_wraps_angles():
    robot = make_acrobot()
    dyn = ArticulatedDynamics(robot)
    rng = np.random.default_rng(SEED + 2)
    X = np.c_[rng.uniform(-math.pi, math.pi, (6, 2)), rng.uniform(-9, 9, (6, 2))]
    U = rng.uniform(-5, 5, (6, 1))
    B = dyn.propagate_batch(X, U, 0.3)
    for i in range(6):
        np.testing.assert_allclose(B[i], dyn.propagate(X[i], U[i], 0.3), atol=0)
    assert np.all((B[:, :2] >= -math.pi) & (B[:, :2] < math.pi))


def test_articulated_rejects_bad_options():
    robot = make_pendulum()
    with pytest.raises(InvalidValueError, match="integrator"):
        ArticulatedDynamics(robot, "euler")
    with pytest.raises(InvalidValueError, match="integration_step"):
        ArticulatedDynamics(robot, integration_step=0.0)
    with pytest.raises(InvalidValueError, match="effort_limit"):
        ArticulatedDynamics(robot, effort_limit=-1.0)


# ---------------------------------------------------------------------------- non-finite
@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "rk4"])
def test_non_finite_inputs_give_nan_state_and_never_raise(integrator):
    robot = make_passive_arm(3)
    dyn = ArticulatedDynamics(robot, integrator)
    good_x = np.zeros(6)
    good_u = np.zeros(2)
    cases = [
        (np.full(6, np.nan), good_u),
        (np.r_[np.zeros(3), np.inf, 0.0, 0.0], good_u),
        (good_x, np.array([np.inf, 0.0])),
        (good_x, np.array([np.nan, 1.0])),
        (np.r_[np.zeros(3), np.full(3, 1e200)], good_u),  # overflows inside the integration
    ]
    for x, u in cases:
        out = dyn.propagate(x, u, 0.05)
        assert out.shape == (6,)
        assert np.all(np.isnan(out)), (x, u, out)
    # a finite input still integrates afterwards (no state was corrupted)
    assert np.all(np.isfinite(dyn.propagate(good_x, good_u, 0.05)))


@pytest.mark.filterwarnings("error")
def test_kinematic_models_propagate_non_finite_without_raising():
    """Not even a numpy warning (which ``-W error`` would turn into an exception)."""
    kin = KinematicJoints(make_planar_arm(3))
    assert not np.all(np.isfinite(kin.propagate(np.array([np.nan, 0, 0]), np.zeros(3), 0.1)))
    car = KinematicCar()
    out = car.propagate(np.array([1.0, 1.0, 0.0]), np.array([np.inf, 0.1]), 0.1)
    assert not np.all(np.isfinite(out))


# ---------------------------------------------------------------------------- kinematic joints
def test_kinematic_joints_integrate_exactly():
    rng = np.random.default_rng(SEED + 3)
    arm = make_planar_arm(6)  # revolute joints with limits: no wrapping
    kin = KinematicJoints(arm)
    np.testing.assert_array_equal(kin.control_high, 1.0)
    np.testing.assert_array_equal(kin.control_low, -1.0)
    assert not kin.angle_mask.any()
    x = rng.uniform(-1, 1, 6)
    u = rng.uniform(-1, 1, 6)
    np.testing.assert_allclose(kin.propagate(x, u, 0.37), x + 0.37 * u, atol=1e-15)
    X = rng.uniform(-1, 1, (5, 6))
    U = rng.uniform(-1, 1, (5, 6))
    np.testing.assert_allclose(kin.propagate_batch(X, U, 0.2), X + 0.2 * U, atol=1e-15)
    # composition is exact
    np.testing.assert_allclose(kin.propagate(kin.propagate(x, u, 0.1), u, 0.3), kin.propagate(x, u, 0.4), atol=1e-14)


def test_kinematic_joints_wrap_continuous_joints():
    arm = make_planar_arm(3, joint_limit=math.inf, velocity_limit=2.0)
    kin = KinematicJoints(arm)
    assert kin.angle_mask.all()
    x = np.array([3.0, -3.0, 0.0])
    u = np.array([2.0, -2.0, 2.0])
    out = kin.propagate(x, u, 1.0)
    expected = np.array([5.0 - 2 * math.pi, -5.0 + 2 * math.pi, 2.0])
    np.testing.assert_allclose(out, expected, atol=1e-14)
    assert np.all((out >= -math.pi) & (out < math.pi))


def test_kinematic_joints_need_velocity_limits():
    with pytest.raises(InvalidValueError):
        KinematicJoints(make_planar_arm(3), velocity_limit=0.0)


def test_wrap_angles_is_half_open():
    x = np.array([math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 7.0, 0.5])
    out = wrap_angles(x.copy(), np.ones(6, dtype=bool))
    assert np.all((out >= -math.pi) & (out < math.pi))
    np.testing.assert_allclose(np.cos(out), np.cos(x), atol=1e-14)
    np.testing.assert_allclose(np.sin(out), np.sin(x), atol=1e-14)
    assert out[0] == -math.pi


# ---------------------------------------------------------------------------- car
def _bicycle_rk4(x, u, duration, wheelbase, steering, steps=2000):
    """Fixed-step RK4 of the bicycle ODE for a batch of states and controls."""
    v = u[:, 0]
    rate = v * np.tan(u[:, 1]) / wheelbase if steering == "angle" else u[:, 1]

    def f(s):
        return np.stack((v * np.cos(s[:, 2]), v * np.sin(s[:, 2]), rate), axis=1)

    h = duration / steps
    s = x.copy()
    for _ in range(steps):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


@pytest.mark.parametrize("steering", ["angle", "turn_rate"])
def test_kinematic_car_matches_fine_integration_of_the_bicycle_ode(steering):
    car = KinematicCar(wheelbase=0.3, steering=steering)
    rng = np.random.default_rng(SEED + 4)
    B = 64
    X = np.c_[rng.uniform(0, 10, (B, 2)), rng.uniform(-math.pi, math.pi, B)]
    U = rng.uniform(car.control_low, car.control_high, (B, 2))
    U[:4, 1] = 0.0  # straight lines
    U[4:8, 1] = 1e-12  # almost straight (the exact formula's small-curvature branch)
    U[8:12, 0] = 0.0  # standing still
    for duration in (0.1, 1.0):
        exact = car.propagate_batch(X, U, duration)
        ref = _bicycle_rk4(X, U, duration, 0.3, steering)
        np.testing.assert_allclose(exact[:, :2], ref[:, :2], atol=1e-9)
        dth = wrap_angles(exact[:, 2] - ref[:, 2], np.array(True))
        np.testing.assert_allclose(dth, 0.0, atol=1e-9)
        assert np.all((exact[:, 2] >= -math.pi) & (exact[:, 2] < math.pi))
        for i in range(0, B, 9):
            np.testing.assert_allclose(car.propagate(X[i], U[i], duration), exact[i], atol=1e-15)


def test_kinematic_car_control_bounds():
    fwd = KinematicCar(speed_limit=2.0, steering_limit=0.5, reverse=False)
    np.testing.assert_array_equal(fwd.control_low, [0.0, -0.5])
    np.testing.assert_array_equal(fwd.control_high, [2.0, 0.5])
    tr = KinematicCar(steering="turn_rate", turn_rate_limit=3.0)
    np.testing.assert_array_equal(tr.control_low, [-1.0, -3.0])
    with pytest.raises(InvalidValueError, match="steering_limit"):
        KinematicCar(steering_limit=2.0)
    with pytest.raises(InvalidValueError, match="steering"):
        KinematicCar(steering="ackermann")
