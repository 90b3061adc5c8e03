"""Task-space partial feedback linearization: exact tracking with the exact model, the rank
condition, Spong's collocated and non-collocated PFL, priorities, torque limits, steering."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.controllers.pfl import (
    PFLOptions,
    PFLTask,
    PinocchioModel,
    PlanarChainModel,
    TaskSpacePFL,
)
from ompl_taskspace.controllers.pfl_steering import PFLSteeringController, PFLSteeringOptions
from ompl_taskspace.core.dynamics import ArticulatedDynamics
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, RankConditionError
from ompl_taskspace.robots import make_acrobot, make_passive_arm
from ompl_taskspace.robots.acrobot import SPONG
from ompl_taskspace.spaces.com_task_space import PolarCom
from ompl_taskspace.spaces.joint_task_space import JointTaskSpace
from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace

BIG = 1e6  # torque bound that never binds


def _state(n: int, rng: np.random.Generator, spread: float = 1.0) -> np.ndarray:
    return np.concatenate([rng.uniform(-spread, spread, n), rng.uniform(-1.5, 1.5, n)])


def _realised(robot, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Joint accelerations under the torques u, from Pinocchio's ABA (the plant)."""
    aba = ArticulatedDynamics(robot, effort_limit=BIG)
    n = robot.n_dofs
    return aba.acceleration(robot.q_from_x(x[:n]), x[n:], u)


@pytest.mark.parametrize("n_links", [2, 5, 9])
def test_task_follows_the_desired_acceleration_exactly(n_links: int) -> None:
    robot = make_passive_arm(n_links, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    theta = polar.select(("theta",))
    tasks = [PFLTask(theta)] if n_links == 2 else [PFLTask(polar)]  # (theta, r) needs m >= 2
    pfl = TaskSpacePFL(robot, tasks, PFLOptions(posture_kp=5.0, posture_kd=1.0))
    rng = np.random.default_rng(n_links)
    for _ in range(10):
        x = _state(n_links, rng)
        ydd = rng.uniform(-3, 3, tasks[0].dimension)
        res = pfl.compute(x, [ydd])
        assert res.margin > 1e-3 and not res.saturated and not any(res.damped)
        qdd = _realised(robot, x, res.u)
        np.testing.assert_allclose(qdd, res.qdd, atol=1e-8)
        np.testing.assert_allclose(pfl.task_accelerations(x, qdd)[0], ydd, atol=1e-9)
        assert res.margin == pytest.approx(pfl.rank_margin(x))


def test_closed_loop_simulation_follows_the_double_integrator() -> None:
    """Recomputing the PFL torques every step (zero-order hold, RK4 plant), theta_com follows
    y'' = a with an error that shrinks in proportion to the control step."""
    robot = make_passive_arm(4, effort_limit=BIG)
    theta = PolarCom.from_robot(robot, ("theta",))
    pfl = TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(posture_kp=10.0, posture_kd=4.0))
    x0 = np.array([0.4, 0.2, -0.1, 0.1, 0.5, 0.0, 0.2, -0.3])
    y0, v0 = float(theta.project(x0)[0]), float(theta.velocity(x0)[0])
    a, t_end = 0.8, 0.2
    errors = []
    for dt in (2e-3, 1e-3):
        plant = ArticulatedDynamics(robot, "rk4", dt / 10, effort_limit=BIG)
        x = x0.copy()
        for _ in range(round(t_end / dt)):
            res = pfl.compute(x, [np.array([a])])
            assert res.margin > 1e-2
            x = plant.propagate(x, res.u, dt)
        errors.append(abs(float(theta.project(x)[0]) - (y0 + v0 * t_end + 0.5 * a * t_end**2)))
    assert errors[1] < 2e-3
    assert 1.6 < errors[0] / errors[1] < 2.4  # first order in the hold step


def test_rank_failure_is_detected_on_a_configuration_built_to_fail() -> None:
    """Non-collocated PFL (y = q1) of two uniform rods needs M12 != 0 (Spong's strong inertial
    coupling); M12 = m l^2 (1/3 + cos(q2) / 2) vanishes at cos q2 = -2/3."""
    robot = make_passive_arm(2, effort_limit=BIG)
    q2 = math.acos(-2.0 / 3.0)
    x = np.array([0.3, q2, 0.2, -0.4])
    task = PFLTask(JointTaskSpace.passive(robot))
    M, _ = PinocchioModel(robot).mass_and_bias(x)
    assert abs(M[0, 1]) < 1e-12
    refuse = TaskSpacePFL(robot, [task], PFLOptions(rank_policy="refuse", min_margin=1e-3))
    with pytest.raises(RankConditionError) as info:
        refuse.compute(x, [np.array([1.0])])
    err = info.value
    assert isinstance(err, ControllerError) and err.task == "passive joints" and err.margin < 1e-9
    assert "rank condition failed" in str(err) and refuse.stats.refusals == 1
    assert refuse.rank_margin(x) < 1e-9
    # away from it the same controller works, and its margin is |M12| / M11
    ok = x.copy()
    ok[1] = 0.5
    M, _ = PinocchioModel(robot).mass_and_bias(ok)
    assert refuse.compute(ok, [np.array([1.0])]).margin == pytest.approx(abs(M[0, 1]) / M[0, 0])
    # the damped policy degrades instead of refusing: finite, bounded, flagged
    damp = TaskSpacePFL(robot, [task], PFLOptions(rank_policy="damp", min_margin=1e-3))
    res = damp.compute(x, [np.array([1.0])])
    assert res.damped == (True,) and np.all(np.isfinite(res.u)) and damp.stats.damped == 1
    # a task with more coordinates than actuators can never hold
    with pytest.raises(RankConditionError, match="p > m"):
        TaskSpacePFL(robot, [PFLTask(PolarCom.from_robot(robot))], PFLOptions()).compute(x, [np.zeros(2)])


def test_shared_factors_of_one_state_keep_the_refusal_and_the_results() -> None:
    """The hierarchy's factors are computed once per :meth:`reduced` result and shared by the
    acceleration map, the margins and the torques: a refusal still refuses after the factors were
    made without raising, and shared results equal those of a fresh controller at every state."""
    robot = make_passive_arm(2, effort_limit=BIG)
    x = np.array([0.3, math.acos(-2.0 / 3.0), 0.2, -0.4])  # M12 = 0: the rank condition fails
    refuse = TaskSpacePFL(robot, [PFLTask(JointTaskSpace.passive(robot))], PFLOptions(rank_policy="refuse"))
    reduced = refuse.reduced(x)
    refuse.acceleration_map(x, 0, reduced)  # makes the (damped) factors without raising
    with pytest.raises(RankConditionError):
        refuse.compute(x, [np.array([1.0])], reduced=reduced)
    assert refuse.stats.refusals == 1
    n = 7
    arm = make_passive_arm(n, effort_limit=2.0)
    theta = PolarCom.from_robot(arm).select(("theta",))
    shape = JointTaskSpace(n, [1, 2, 4, 5, 6])

    def tasks() -> list[PFLTask]:
        return [PFLTask(shape, target=np.zeros(5), kp=100.0, kd=20.0), PFLTask(theta)]

    shared = TaskSpacePFL(arm, tasks())
    rng = np.random.default_rng(4)
    for _ in range(20):
        y = _state(n, rng, 2.0)
        r = shared.reduced(y)
        G = shared.acceleration_map(y, 1, r)
        got = shared.compute(y, [None, np.array([3.0])], reduced=r)
        fresh = TaskSpacePFL(arm, tasks())
        want = fresh.compute(y, [None, np.array([3.0])])
        np.testing.assert_array_equal(got.u, want.u)
        np.testing.assert_array_equal(got.qdd, want.qdd)
        np.testing.assert_array_equal(G, fresh.acceleration_map(y, 1))
        assert got.margins == want.margins == shared.margins(y)


def _spong_terms(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = SPONG
    g = 9.81
    m1, m2, l1, lc1, lc2, I1, I2 = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2"))
    c2 = math.cos(q[1])
    M11 = I1 + I2 + m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2)
    M12 = I2 + m2 * (lc2**2 + l1 * lc2 * c2)
    M22 = I2 + m2 * lc2**2
    h = m2 * l1 * lc2 * math.sin(q[1])
    Cv = np.array([-2 * h * v[0] * v[1] - h * v[1] ** 2, h * v[0] ** 2])
    G = np.array(
        [
            (m1 * lc1 + m2 * l1) * g * math.sin(q[0]) + m2 * g * lc2 * math.sin(q[0] + q[1]),
            m2 * g * lc2 * math.sin(q[0] + q[1]),
        ]
    )
    b = Cv + G + np.array([p["b1"], p["b2"]]) * v
    return np.array([[M11, M12], [M12, M22]]), b


def test_collocated_and_non_collocated_pfl_match_spong_on_the_acrobot() -> None:
    robot = make_acrobot(torque_limit=BIG)
    collocated = TaskSpacePFL(robot, [PFLTask(JointTaskSpace.actuated(robot))])
    noncollocated = TaskSpacePFL(robot, [PFLTask(JointTaskSpace.passive(robot))])
    rng = np.random.default_rng(11)
    for _ in range(10):
        x = _state(2, rng, 3.0)
        q, v = x[:2], x[2:]
        M, b = _spong_terms(q, v)
        w = rng.uniform(-5, 5)
        # collocated (Spong 1994): tau = Mbar22 w + bbar2, Mbar22 = M22 - M21 M12 / M11, bbar2 = b2 - M21 b1 / M11
        tau = (M[1, 1] - M[1, 0] * M[0, 1] / M[0, 0]) * w + b[1] - M[1, 0] * b[0] / M[0, 0]
        res = collocated.compute(x, [np.array([w])])
        assert res.u[0] == pytest.approx(tau, rel=1e-9, abs=1e-9)
        assert res.margin == pytest.approx(1.0)  # Hbar = I
        # non-collocated: q2'' = -(M11 w + b1) / M12, tau = M21 w + M22 q2'' + b2
        q2dd = -(M[0, 0] * w + b[0]) / M[0, 1]
        tau = M[1, 0] * w + M[1, 1] * q2dd + b[1]
        res = noncollocated.compute(x, [np.array([w])])
        assert res.u[0] == pytest.approx(tau, rel=1e-9, abs=1e-9)
        assert res.margin == pytest.approx(abs(M[0, 1]) / M[0, 0], rel=1e-9)


def test_lower_priority_tasks_do_not_disturb_higher_ones() -> None:
    robot = make_passive_arm(6, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    theta, radius = polar.select(("theta",)), polar.select(("r",))
    tip = JointTaskSpace(6, [4, 5])
    alone = TaskSpacePFL(robot, [PFLTask(theta)])
    stacked = TaskSpacePFL(
        robot,
        [PFLTask(theta), PFLTask(radius, required=False), PFLTask(tip, required=False)],
        PFLOptions(posture_kp=30.0, posture_kd=5.0),
    )
    rng = np.random.default_rng(5)
    for _ in range(10):
        x = _state(6, rng)
        a = np.array([rng.uniform(-2, 2)])
        lower = [a, np.array([rng.uniform(-2, 2)]), rng.uniform(-5, 5, 2)]
        with_lower = stacked.compute(x, lower)
        without = alone.compute(x, [a])
        # the highest-priority task's acceleration is the same with or without the lower tasks
        for res in (with_lower, without):
            assert stacked.task_accelerations(x, _realised(robot, x, res.u))[0] == pytest.approx(a, abs=1e-9)
        # each lower task changes nothing in the tasks above it: Hbar_j (z_i - z_{i-1}) = 0
        Hbars, _, _ = stacked.reduced(x)
        d_qdd2 = with_lower.qdd[stacked.actuated] - without.qdd[stacked.actuated]
        assert np.max(np.abs(Hbars[0] @ d_qdd2)) < 1e-9
        # and with enough actuators (m = 5 >= 1 + 1 + 2) every task is met exactly
        achieved = stacked.task_accelerations(x, with_lower.qdd)
        for got, want in zip(achieved, lower, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-7)
    # projected margins are reported for every task, the first one equal to sigma_min(Hbar_1)
    x = _state(6, rng)
    margins = stacked.margins(x)
    assert len(margins) == 3 and margins[0] == pytest.approx(stacked.rank_margin(x))


def test_weighted_resolution_stays_exact_and_moves_the_cheap_joint() -> None:
    robot = make_passive_arm(5, effort_limit=BIG)
    theta = PolarCom.from_robot(robot, ("theta",))
    weights = (100.0, 1.0, 100.0, 100.0)  # joint 2 does the work
    pfl = TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(joint_weights=weights))
    plain = TaskSpacePFL(robot, [PFLTask(theta)])
    x = _state(5, np.random.default_rng(9))
    a = np.array([1.5])
    for controller in (pfl, plain):
        res = controller.compute(x, [a])
        assert controller.task_accelerations(x, _realised(robot, x, res.u))[0] == pytest.approx(a, abs=1e-9)
    # the task's share of the joint accelerations goes (mostly) to the cheap joint
    share = pfl.compute(x, [a]).qdd[1:] - pfl.compute(x, [np.zeros(1)]).qdd[1:]
    assert np.argmax(np.abs(share)) == 1
    with pytest.raises(InvalidValueError, match="joint_weights"):
        TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(joint_weights=(1.0, 1.0)))


def test_torque_limits_are_respected_and_saturation_reported() -> None:
    robot = make_passive_arm(4, effort_limit=0.2)
    theta = PolarCom.from_robot(robot, ("theta",))
    x = np.array([0.8, 0.3, -0.2, 0.1, 1.0, -0.5, 0.5, 0.0])
    for policy in ("scale", "clip"):
        pfl = TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(saturation=policy))
        res = pfl.compute(x, [np.array([6.0])])
        assert res.saturated and res.saturation > 1 and pfl.stats.saturated == 1
        assert np.all(np.abs(res.u) <= 0.2 + 1e-12) and np.any(np.abs(res.u_raw) > 0.2)
        np.testing.assert_allclose(res.qdd, _realised(robot, x, res.u), atol=1e-8)  # what the plant does
    # "scale" keeps the PFL exact for a scaled task acceleration y'' = c + lam (a - c)
    pfl = TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(saturation="scale"))
    zero = pfl.compute(x, [np.array([0.0])])
    _, cs, _ = pfl.reduced(x)
    drift = float(cs[0][0])
    res = pfl.compute(x, [np.array([drift + 0.5])])
    if np.all(np.abs(pfl.compute(x, [np.array([drift])]).u_raw) <= 0.2):
        assert 0.0 <= res.task_scale <= 1.0
        got = pfl.task_accelerations(x, _realised(robot, x, res.u))[0][0]
        assert got == pytest.approx(drift + res.task_scale * 0.5, abs=1e-8)
    assert np.all(np.isfinite(zero.u))


def test_closed_form_model_equals_pinocchio() -> None:
    robot = make_passive_arm(6)
    pin_model, closed = PinocchioModel(robot), PlanarChainModel(robot)
    rng = np.random.default_rng(2)
    for _ in range(5):
        x = _state(6, rng, 3.0)
        (M1, b1), (M2, b2) = pin_model.mass_and_bias(x), closed.mass_and_bias(x)
        np.testing.assert_allclose(M2, M1, atol=1e-12)
        np.testing.assert_allclose(b2, b1, atol=1e-10)


def test_inputs_are_checked() -> None:
    robot = make_passive_arm(3)
    with pytest.raises(InvalidValueError, match="rank_policy"):
        PFLOptions(rank_policy="ignore")
    with pytest.raises(InvalidValueError, match="saturation"):
        PFLOptions(saturation="wrap")
    unactuated = type("Unactuated", (), {"actuated": np.zeros(3, bool), "name": "free chain", "dofs": ()})()
    with pytest.raises(ControllerError, match="no actuated joint"):
        TaskSpacePFL(unactuated, [])
    with pytest.raises(InvalidValueError, match="jacobian_and_drift"):
        PFLTask(object())
    with pytest.raises(ControllerError, match="defined on"):
        TaskSpacePFL(robot, [PFLTask(PolarCom.from_robot(make_passive_arm(4), ("theta",)))])


def test_steering_acceleration_toward_a_phase_target() -> None:
    robot = make_passive_arm(3, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    theta = polar.select(("theta",))
    pfl = TaskSpacePFL(robot, [PFLTask(theta)])
    phase = PhaseTaskSpace(polar, [-8, -1], [8, 1], 0.3, weights=[1.0, 5.0])
    x = np.array([0.2, 0.1, 0.0, 0.5, 0.0, 0.0])
    T = 0.5
    steer = PFLSteeringController(pfl, phase, PFLSteeringOptions(horizon=T), task_rows=[[0]])
    y, ydot = polar.project(x), polar.velocity(x)
    target = phase.phase(np.array([1.0, y[1]]), np.array([0.0, 0.0]))
    (a,) = steer.acceleration_toward(x, target)
    e_p, e_v = (1.0 - y[0]) - ydot[0] * T, -ydot[0]
    expected = (0.5 * T * T * e_p + 0.09 * T * e_v) / (0.25 * T**4 + 0.09 * T * T)
    assert a[0] == pytest.approx(expected)
    # the deviation budget bounds |a - c|
    bounded = PFLSteeringController(pfl, phase, PFLSteeringOptions(horizon=T, max_task_deviation=0.1), task_rows=[[0]])
    (b,) = bounded.acceleration_toward(x, target)
    _, cs, _ = pfl.reduced(x)
    assert abs(b[0] - cs[0][0]) == pytest.approx(0.1)
    cmd = bounded(x, target)
    assert cmd.steps == 1 and cmd.control.shape == (2,)
    with pytest.raises(ControllerError, match="task_rows"):
        PFLSteeringController(pfl, phase, task_rows=[[0, 1]])


@pytest.mark.parametrize("weighted", [False, True])
def test_acceleration_map_is_the_derivative_of_the_hierarchy(weighted: bool) -> None:
    """``G = dq''/dy''_d`` of each task matches finite differences of :meth:`TaskSpacePFL.compute`,
    the lower task's correction included (the map is exact: ``q''`` is affine in ``y''_d``)."""
    robot = make_passive_arm(6, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    tasks = [PFLTask(polar.select(("theta",))), PFLTask(JointTaskSpace(6, [4, 5]), target=np.zeros(2), kp=4.0, kd=1.0)]
    options = PFLOptions(joint_weights=(1.0, 3.0, 1.0, 2.0, 1.0)) if weighted else PFLOptions()
    pfl = TaskSpacePFL(robot, tasks, options)
    x = _state(6, np.random.default_rng(21))
    base = [np.array([0.7]), np.array([0.2, -0.4])]
    q0 = pfl.compute(x, base).qdd
    for task in range(2):
        G = pfl.acceleration_map(x, task)
        assert G.shape == (6, tasks[task].dimension)
        for j in range(G.shape[1]):
            moved = [a.copy() for a in base]
            moved[task][j] += 0.5
            np.testing.assert_allclose((pfl.compute(x, moved).qdd - q0) / 0.5, G[:, j], rtol=1e-9, atol=1e-9)
    with pytest.raises(ControllerError, match="not one of the 2"):
        pfl.acceleration_map(x, 2)


def test_steering_keeps_the_joints_it_drives_within_the_rate_bound() -> None:
    """``max_joint_rate``: the deviation ``a - c`` is scaled so that no joint it pushes outward passes
    the bound within ``rate_horizon``; a joint already at the bound leaves the task its drift."""
    robot = make_passive_arm(3, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    theta = polar.select(("theta",))
    pfl = TaskSpacePFL(robot, [PFLTask(theta)])
    phase = PhaseTaskSpace(polar, [-8, -1], [8, 1], 0.3)
    target = phase.phase(np.array([2.5, 0.5]), np.array([0.0, 0.0]))
    x = np.array([0.2, 0.1, 0.0, 0.0, 0.0, 0.0])
    free = PFLSteeringController(pfl, phase, task_rows=[[0]])
    (a_free,) = free.acceleration_toward(x, target)
    _, cs, _ = pfl.reduced(x)
    push = pfl.acceleration_map(x, 0) @ (a_free - cs[0])
    j = int(np.argmax(np.abs(push)))
    rate, tau = 2.0, 0.05
    bounded = PFLSteeringController(
        pfl, phase, PFLSteeringOptions(max_joint_rate=rate, rate_horizon=tau), task_rows=[[0]]
    )
    for v in (0.0, 0.9 * rate, 1.5 * rate):  # far from, near and past the bound, moving outward
        x[3 + j] = v * np.sign(push[j])
        _, cs, _ = pfl.reduced(x)
        (a,) = bounded.acceleration_toward(x, target)
        (unbounded,) = free.acceleration_toward(x, target)
        qdd = pfl.acceleration_map(x, 0) @ (a - cs[0])
        assert np.all(np.abs(x[3:] + tau * qdd) <= rate + 1e-9) or v > rate
        assert abs(a[0] - cs[0][0]) <= abs(unbounded[0] - cs[0][0]) + 1e-12
        if v > rate:
            assert a[0] == pytest.approx(cs[0][0])  # past the bound: the drift alone
    with pytest.raises(InvalidValueError, match="max_joint_rate"):
        PFLSteeringOptions(max_joint_rate=0.0)
    with pytest.raises(InvalidValueError, match="rate_horizon"):
        PFLSteeringOptions(rate_horizon=math.inf)


def test_steering_lead_is_the_command_of_the_predicted_state_and_the_hold_midpoint() -> None:
    """``lead_time``: the torques are the steering's own at the state predicted ``t_l`` ahead under
    the accelerations of its command at ``x``. At half the hold they are the mean of the torques a
    steering recomputed continuously over the hold would apply, up to second order in the hold
    (the plain command: first order), so halving the hold quarters the lead's gap and halves the
    plain command's."""
    from ompl_taskspace.planners.ts_rrt_pfl import SwingUpOptions, make_swingup_controller
    from ompl_taskspace.spaces.com_task_space import com_phase_space

    n = 6
    robot = make_passive_arm(n, effort_limit=BIG, damping=0.005)
    phase = com_phase_space(robot, hip=0.4)
    plain, pfl = make_swingup_controller(robot, phase, SwingUpOptions(hip=0.4))
    plant = ArticulatedDynamics(robot, "semi_implicit_euler", 1e-3, effort_limit=BIG)
    rng = np.random.default_rng(8)
    x = np.concatenate([rng.uniform(-0.3, 0.3, n), rng.uniform(-2.0, 2.0, n)])
    target = phase.phase(np.array([0.3, -0.2]), np.array([0.5, 0.0]))
    # the definition: the plain command's accelerations predict the state t_l ahead
    t_l = 1e-3
    u0 = plain(x, target).control
    qdd = pfl.last.qdd
    ahead = x.copy()
    ahead[:n] += x[n:] * t_l + 0.5 * qdd * t_l**2
    ahead[n:] += qdd * t_l
    led = plain.with_options(lead_time=t_l)
    np.testing.assert_array_equal(led(x, target).control, plain(ahead, target).control)
    assert led.pfl is pfl and led.options.lead_time == t_l and plain.options.lead_time == 0.0
    assert not np.array_equal(u0, led(x, target).control)

    def gaps(hold: float) -> tuple[float, float]:
        k = 400  # the continuously recomputed steering: k sub-steps, trapezoidal mean of its torques
        h = hold / k
        z, us = x.copy(), []
        for _ in range(k + 1):
            us.append(plain(z, target).control)
            z = plant.propagate(z, us[-1], h)
        mean = (0.5 * us[0] + np.sum(us[1:-1], axis=0) + 0.5 * us[-1]) / k
        lead = plain.with_options(lead_time=hold / 2)(x, target).control
        return float(np.linalg.norm(lead - mean)), float(np.linalg.norm(us[0] - mean))

    lead_1, plain_1 = gaps(4e-3)
    lead_2, plain_2 = gaps(2e-3)
    assert lead_1 < 0.2 * plain_1 and lead_2 < 0.1 * plain_2
    assert lead_2 / lead_1 < 0.35 and 0.4 < plain_2 / plain_1 < 0.6
    with pytest.raises(InvalidValueError, match="lead_time"):
        PFLSteeringOptions(lead_time=-1.0)


def test_lqr_balances_the_upright_and_solves_the_riccati_equation() -> None:
    from ompl_taskspace.controllers.lqr import EquilibriumLQR, dare

    robot = make_passive_arm(3, effort_limit=3.0, damping=0.005)
    plant = ArticulatedDynamics(robot, "semi_implicit_euler", 1e-3)
    upright = np.array([math.pi, 0.0, 0.0, 0.0, 0.0, 0.0])
    dt = 0.01
    lqr = EquilibriumLQR(
        PinocchioModel(robot), robot.actuated, upright, dt, plant.control_low, plant.control_high, angle_mask=[True] * 3
    )
    Ad = np.eye(6) + lqr.A * dt + lqr.A @ lqr.A * (dt * dt / 2)
    Bd = (np.eye(6) * dt + lqr.A * (dt * dt / 2)) @ lqr.B
    P, Q, R = lqr.P, np.diag([10.0] * 3 + [1.0] * 3), np.eye(2)
    residual = Ad.T @ P @ Ad - Ad.T @ P @ Bd @ np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad) + Q - P
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(P))
    np.testing.assert_allclose(dare(Ad, Bd, Q, R), P)
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ lqr.K))) < 1.0  # stable closed loop
    x = upright + np.array([0.01, -0.01, 0.01, 0.05, 0.0, -0.05])  # (its basin under 3 N m is small)
    x[0] -= 2 * math.pi  # the same upright seen from the other side: angles wrap
    for _ in range(300):
        x = plant.propagate(x, lqr(x), dt)
    assert lqr.cost(x) < 1e-4 and np.all(np.abs(lqr(x)) <= 3.0)
    with pytest.raises(ControllerError, match="not an equilibrium"):
        EquilibriumLQR(PinocchioModel(robot), robot.actuated, np.array([1.0, 0, 0, 0, 0, 0]), dt, [-3, -3], [3, 3])
    # weights that make the cost indefinite (a negative r_weight gave an indefinite P, a zero one a bare
    # LinAlgError) and a non-finite equilibrium are refused by name
    for key, bad in (("r_weight", -1.0), ("r_weight", 0.0), ("q_weight", -1.0), ("v_weight", math.nan)):
        with pytest.raises(InvalidValueError, match=key):
            EquilibriumLQR(PinocchioModel(robot), robot.actuated, upright, dt, [-3, -3], [3, 3], **{key: bad})
    with pytest.raises(InvalidValueError, match="x_eq"):
        EquilibriumLQR(PinocchioModel(robot), robot.actuated, upright * math.nan, dt, [-3, -3], [3, 3])


def test_linear_accelerations_are_the_pfl_solution_before_the_torque_limits() -> None:
    """:meth:`TaskSpacePFL.linear_accelerations` is ``compute``'s ``qdd`` while no torque binds, stays that
    solution when the torques saturate (``compute`` then returns the plant's accelerations under the
    applied torques), and is affine in a task's ``y''_d`` with slope :meth:`acceleration_map`."""
    robot = make_passive_arm(6, effort_limit=BIG)
    polar = PolarCom.from_robot(robot)
    tasks = [
        PFLTask(JointTaskSpace(6, [1, 2, 4, 5]), target=np.zeros(4), kp=100.0, kd=20.0),
        PFLTask(polar.select(("theta",))),
    ]
    free = TaskSpacePFL(robot, tasks)
    tight = TaskSpacePFL(robot, tasks, control_low=-0.05 * np.ones(5), control_high=0.05 * np.ones(5))
    rng = np.random.default_rng(34)
    for _ in range(5):
        x = _state(6, rng)
        acc = [None, rng.uniform(-3, 3, 1)]
        q = free.linear_accelerations(x, acc)
        np.testing.assert_allclose(q, free.compute(x, acc).qdd, rtol=1e-10, atol=1e-10)
        res = tight.compute(x, acc)
        assert res.saturated and not np.allclose(res.qdd, q)
        np.testing.assert_allclose(tight.linear_accelerations(x, acc), q, rtol=1e-10, atol=1e-10)
        moved = [None, acc[1] + 0.7]
        np.testing.assert_allclose(
            free.linear_accelerations(x, moved) - q, 0.7 * free.acceleration_map(x, 1)[:, 0], rtol=1e-9, atol=1e-9
        )


def _swingup_steering(weight: float):
    from ompl_taskspace.planners.ts_rrt_pfl import SwingUpOptions, make_swingup_controller
    from ompl_taskspace.spaces.com_task_space import com_phase_space

    robot = make_passive_arm(5, effort_limit=BIG)
    phase = com_phase_space(robot, hip=0.5)
    options = SwingUpOptions(max_task_deviation=math.inf, max_task_acceleration=math.inf, unsteered_weight=weight)
    steer, pfl = make_swingup_controller(robot, phase, options)
    return steer, pfl, phase


def test_steering_fits_the_unsteered_planning_coordinates_in_the_planning_metric() -> None:
    """``unsteered_weight`` ``mu``: the COM angle's acceleration ``a`` minimises
    ``(a - a*_theta)^2 + mu (q''_hip(a) - a*_hip)^2`` (the planning metric's per-coordinate optima ``a*``,
    both weights 1 in ``com_hip``), with ``q''_hip(a)`` the hip's acceleration the PFL resolves for ``a``
    (computed here from ``compute``); at ``mu = 0`` it is ``a*_theta``, and the larger ``mu`` the nearer the
    hip's acceleration comes to its own optimum."""
    from ompl_taskspace.controllers.pfl import task_terms

    x = np.array([0.3, 0.05, -0.02, 0.4, 0.01, 0.8, -0.2, 0.1, -1.5, 0.3])
    steer0, pfl, phase = _swingup_steering(0.0)
    target = phase.phase(np.array([1.2, -0.3]), np.array([2.0, 1.5]))
    (a_star,) = steer0.acceleration_toward(x, target)
    hip = int(steer0.task.parts[1].indices[0])
    _, H_hip, d_hip = task_terms(steer0.task.parts[1], x)
    # the hip's own optimum a*_hip, from the closed form of the module docstring
    T, s = steer0.options.horizon, steer0.scale
    q, v = x[hip], x[5 + hip]
    e_p, e_v = (-0.3 - q) - v * T, 1.5 - v
    a_hip = (0.5 * T * T * e_p + s * s * T * e_v) / (0.25 * T**4 + s * s * T * T)

    def hip_acc(a: float) -> float:
        qdd = pfl.compute(x, [None, np.array([a])]).qdd
        return float(H_hip[0] @ qdd + d_hip[0])

    last_gap = abs(hip_acc(float(a_star[0])) - a_hip)
    for mu in (0.01, 1.0, 100.0):
        steer, _, _ = _swingup_steering(mu)
        (a,) = steer.acceleration_toward(x, target)

        def cost(val: float, mu: float = mu) -> float:
            return (val - float(a_star[0])) ** 2 + mu * (hip_acc(val) - a_hip) ** 2

        for eps in (1e-3, -1e-3, 0.1, -0.1):
            assert cost(float(a[0])) <= cost(float(a[0]) + eps) + 1e-12
        gap = abs(hip_acc(float(a[0])) - a_hip)
        assert gap < last_gap
        last_gap = gap
    with pytest.raises(InvalidValueError, match="unsteered_weight"):
        PFLSteeringOptions(unsteered_weight=-1.0)
    with pytest.raises(InvalidValueError, match="unsteered_weight"):
        PFLSteeringOptions(unsteered_weight=math.inf)


def test_energy_is_pinocchios_and_equals_the_closed_form_of_a_two_link_chain() -> None:
    """``energy``: Pinocchio's kinetic and potential energy, against the textbook closed form of a 2-link chain
    of uniform rods hanging from a pivot (COM positions written out, velocities by differentiation), and the
    closed-form chain model against Pinocchio at N = 6; ``T + V`` is conserved by the undamped, unforced chain."""
    from ompl_taskspace.robots.passive_arm import make_passive_chain

    m, ell, g = np.array([0.7, 0.4]), np.array([0.6, 0.9]), 9.81
    robot = make_passive_chain("energy2", m, ell, 1.0, damping=0.0)
    pin_model, closed = PinocchioModel(robot), PlanarChainModel(robot)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q1, q2, w1, w2 = rng.uniform(-3.0, 3.0, 4)
        x = np.array([q1, q2, w1, w2])
        # q = 0 hangs straight down; the COMs at mid-link, heights along +z (gravity -z)
        p1 = 0.5 * ell[0] * np.array([math.sin(q1), -math.cos(q1)])
        p2 = ell[0] * np.array([math.sin(q1), -math.cos(q1)]) + 0.5 * ell[1] * np.array(
            [math.sin(q1 + q2), -math.cos(q1 + q2)]
        )
        v1 = 0.5 * ell[0] * w1 * np.array([math.cos(q1), math.sin(q1)])
        v2 = ell[0] * w1 * np.array([math.cos(q1), math.sin(q1)]) + 0.5 * ell[1] * (w1 + w2) * np.array(
            [math.cos(q1 + q2), math.sin(q1 + q2)]
        )
        inertia = m * ell**2 / 12.0
        kinetic = 0.5 * (m[0] * v1 @ v1 + m[1] * v2 @ v2 + inertia[0] * w1**2 + inertia[1] * (w1 + w2) ** 2)
        potential = g * (m[0] * p1[1] + m[1] * p2[1])
        assert pin_model.energy(x) == pytest.approx((kinetic, potential), rel=1e-12, abs=1e-12)
        assert closed.energy(x) == pytest.approx((kinetic, potential), rel=1e-12, abs=1e-12)
        M, _ = pin_model.mass_and_bias(x)
        assert kinetic == pytest.approx(0.5 * x[2:] @ M @ x[2:], rel=1e-12)
    six = make_passive_arm(6, effort_limit=1.0, damping=0.0)
    for _ in range(3):
        x = _state(6, rng, spread=3.0)
        assert PlanarChainModel(six).energy(x) == pytest.approx(PinocchioModel(six).energy(x), rel=1e-10, abs=1e-12)
    # conservation: a free swing of the undamped, unforced 2-link chain under RK4 at 1 ms
    dyn = ArticulatedDynamics(robot, effort_limit=BIG, integrator="rk4", integration_step=0.001)
    x = np.array([1.2, -0.8, 0.0, 2.0])
    e0 = sum(pin_model.energy(x))
    for _ in range(20):
        x = dyn.propagate(x, np.zeros(1), 0.05)
    assert sum(pin_model.energy(x)) == pytest.approx(e0, rel=1e-6)


def test_a_scaled_task_beyond_the_tasks_is_refused() -> None:
    # saturation = "scale" shrinks task scaled_task's deviation; an index past the tasks silently clipped instead
    robot = make_passive_arm(3, effort_limit=1.0)
    theta = PolarCom.from_robot(robot, ("theta",))
    with pytest.raises(InvalidValueError, match="scaled_task"):
        TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(scaled_task=5))
    TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(scaled_task=0))
    TaskSpacePFL(robot, [PFLTask(theta)], PFLOptions(scaled_task=5, saturation="clip"))  # not used: allowed


def test_a_state_or_target_of_the_wrong_size_is_named():
    # a short state reached Pinocchio's rnea (its own ValueError), a long one was truncated; a target of the wrong
    # size failed on a boolean index
    robot = make_passive_arm(3, effort_limit=1.0)
    theta = PolarCom.from_robot(robot, ("theta",))
    pfl = TaskSpacePFL(robot, [PFLTask(theta)])
    for x in (np.zeros(4), np.zeros(8)):
        with pytest.raises(InvalidValueError, match="a state \\(q, q'\\) of 6 values"):
            pfl.compute(x)
    with pytest.raises(InvalidValueError, match="1 values \\(the task space's dimension\\)"):
        PFLTask(theta, target=[1.0, 2.0, 3.0], kp=1.0)
