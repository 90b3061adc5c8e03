"""TSRRT+PFL's goal capture rollouts (``capture_time``): the linearization of a propagator step against the
closed form of a pendulum, the LQR that stabilises the linear model, rollout edges that re-propagate to their
stored states, and the option off growing the default tree."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget, near_upright_settings

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners.ts_rrt_pfl import (
    GoalCapture,
    KinodynamicTSRRT,
    holding_control,
    propagator_linearization,
)
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup

G, LENGTH, MASS, DAMPING = 9.81, 0.8, 1.3, 0.1  # pendulum [m/s^2, m, kg, 1/s]
DT, SUB = 0.02, 4  # its step [s] and RK4 sub-steps


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


def _difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[..., 0] = _wrap(d[..., 0])
    return d


def _pendulum_rate(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """theta'' = -(g / l) sin(theta) - b theta' + u / (m l^2), theta = 0 hanging."""
    return np.array([x[1], -G / LENGTH * math.sin(x[0]) - DAMPING * x[1] + u[0] / (MASS * LENGTH**2)])


def _pendulum_step(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """RK4 over DT in SUB sub-steps, the angle wrapped into [-pi, pi) as an SO2 state is."""
    h = DT / SUB
    x = np.asarray(x, dtype=float).copy()
    for _ in range(SUB):
        k1 = _pendulum_rate(x, u)
        k2 = _pendulum_rate(x + 0.5 * h * k1, u)
        k3 = _pendulum_rate(x + 0.5 * h * k2, u)
        k4 = _pendulum_rate(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    x[0] = _wrap(np.array([x[0]]))[0]
    return x


def _rk4_linear_map(M: np.ndarray) -> np.ndarray:
    """RK4 of ``z' = M z`` over DT in SUB sub-steps: ``(I + hM + (hM)^2/2 + (hM)^3/6 + (hM)^4/24)^SUB``."""
    hM = M * (DT / SUB)
    step = np.eye(len(M)) + hM + hM @ hM / 2 + hM @ hM @ hM / 6 + hM @ hM @ hM @ hM / 24
    return np.linalg.matrix_power(step, SUB)


def test_linearization_of_a_pendulum_step_is_the_rk4_map_of_the_linearized_pendulum():
    """At the upright (theta = pi, the SO2 wrap point) and at a swinging state: explicit RK4 commutes with
    linearization, so ``df/dx, df/du`` of the step are RK4 of ``[x; u]' = [[A_c, B_c], [0, 0]] [x; u]``."""
    for x, u in ((np.array([math.pi, 0.0]), np.array([0.0])), (np.array([2.0, -1.5]), np.array([0.7]))):
        A, B = propagator_linearization(_pendulum_step, x, u, _difference)
        # the linearization along the step is of the state where each RK4 stage is evaluated: only at an
        # equilibrium is it the fixed A_c; elsewhere compare against central differences of a 2x finer h
        if x[1] == 0.0:
            M = np.zeros((3, 3))
            M[0, 1] = 1.0
            M[1, 0] = G / LENGTH  # -(g/l) cos(pi)
            M[1, 1] = -DAMPING
            M[1, 2] = 1.0 / (MASS * LENGTH**2)
            Phi = _rk4_linear_map(M)
            np.testing.assert_allclose(A, Phi[:2, :2], rtol=0, atol=1e-8)
            np.testing.assert_allclose(B, Phi[:2, 2:], rtol=0, atol=1e-8)
        else:
            A2, B2 = propagator_linearization(_pendulum_step, x, u, _difference, eps=5e-7)
            np.testing.assert_allclose(A, A2, rtol=0, atol=1e-7)
            np.testing.assert_allclose(B, B2, rtol=0, atol=1e-7)
    # the upright's neighbours on both sides of the wrap point linearize alike
    A_lo, _ = propagator_linearization(_pendulum_step, np.array([math.pi - 1e-9, 0.0]), np.zeros(1), _difference)
    A_hi, _ = propagator_linearization(_pendulum_step, np.array([-math.pi + 1e-9, 0.0]), np.zeros(1), _difference)
    np.testing.assert_allclose(A_lo, A_hi, rtol=0, atol=1e-7)


def test_the_lqr_of_the_upright_pendulum_stabilises_the_linear_model_and_solves_the_riccati_equation():
    capture = GoalCapture(
        _pendulum_step, np.array([math.pi, 0.0]), _difference, np.array([1.0, 0.1]), 0.5, [-2.0], [2.0]
    )
    assert capture.u_goal == pytest.approx([0.0], abs=1e-9)  # the upright needs no torque
    assert np.max(np.abs(capture.closed_loop_eigenvalues())) < 1.0
    # the open loop is unstable there: an eigenvalue of A outside the unit circle
    assert np.max(np.abs(np.linalg.eigvals(capture.A))) > 1.0
    A, B, P, K = capture.A, capture.B, capture.P, capture.K
    Q = np.diag(np.array([1.0, 0.1]) ** 2 / 0.5**2)
    Q += np.eye(2) * 1e-6 * Q.max()
    np.testing.assert_allclose(P, A.T @ P @ A - A.T @ P @ B @ K + Q, rtol=1e-9, atol=1e-9)
    # the saturated law: the linear gain inside the bounds, the bound outside them
    small = np.array([math.pi - 0.01, 0.02])
    assert capture(small) == pytest.approx(-K @ _difference(small, capture.x_goal), rel=1e-12)
    assert abs(float(capture(np.array([math.pi - 1.5, 3.0]))[0])) == 2.0
    assert capture.cost(np.stack([small, small])) == pytest.approx([capture.cost(small)] * 2, rel=1e-12)
    # from near the upright the saturated loop brings the pendulum to it
    x = np.array([math.pi - 0.2, 0.3])
    for _ in range(400):
        x = _pendulum_step(x, capture(x))
    assert np.max(np.abs(_difference(x, capture.x_goal))) < 1e-3


def test_the_finite_horizon_law_attains_the_least_cost_of_the_linear_model():
    """With a horizon of H steps, the unsaturated law run on the linear model ends with the cost
    ``||W dx_H||^2 + sum du^T R du = dx_0^T P_0 dx_0``, below any other control sequence's (the zero torque's, and
    the law's gains perturbed)."""
    W2 = np.diag(np.array([1.0, 0.1]) ** 2 / 0.5**2)
    R = np.diag([1 / 50.0**2])
    capture = GoalCapture(
        _pendulum_step, np.array([math.pi, 0.0]), _difference, np.array([1.0, 0.1]), 0.5, [-50.0], [50.0], horizon=15
    )
    assert capture.gains.shape == (15, 1, 2)
    A, B = capture.A, capture.B

    def linear_cost(dx: np.ndarray, gains: np.ndarray) -> float:
        total = 0.0
        for K in gains:
            du = -K @ dx
            total += float(du @ R @ du)
            dx = A @ dx + B @ du
        return total + float(dx @ W2 @ dx)

    rng = np.random.default_rng(1)
    for _ in range(5):
        dx0 = rng.normal(size=2) * [0.3, 1.0]
        best = linear_cost(dx0, capture.gains)
        assert best == pytest.approx(float(dx0 @ capture.P @ dx0), rel=1e-9)
        assert best <= linear_cost(dx0, np.zeros_like(capture.gains)) + 1e-12
        assert best <= linear_cost(dx0, capture.gains * (1 + 0.05 * rng.normal(size=capture.gains.shape))) + 1e-12
        x = capture.x_goal + dx0
        assert capture(x, 3) == pytest.approx(np.clip(-capture.gains[3] @ dx0, -50, 50), rel=1e-12)
        assert capture(x, 99) == pytest.approx(np.clip(-capture.gains[-1] @ dx0, -50, 50), rel=1e-12)
    with pytest.raises(PlannerError, match="horizon"):
        GoalCapture(_pendulum_step, np.array([math.pi, 0.0]), _difference, np.ones(2), 0.5, [-2.0], [2.0], horizon=0)


def test_a_state_no_control_holds_gets_no_capture():
    """Horizontal, the pendulum needs m g l = 10.2 N m: a bound of 2 N m holds it nowhere near, and a moving
    goal no control holds at all; within the bound the holding control is m g l sin(theta)."""
    with pytest.raises(PlannerError, match="holds the goal state"):
        GoalCapture(_pendulum_step, np.array([0.5 * math.pi, 0.0]), _difference, np.ones(2), 0.5, [-2.0], [2.0])
    with pytest.raises(PlannerError, match="holds the goal state"):
        GoalCapture(_pendulum_step, np.array([math.pi, 1.0]), _difference, np.ones(2), 0.5, [-20.0], [20.0])
    u, r = holding_control(_pendulum_step, np.array([0.3, 0.0]), _difference, [-20.0], [20.0])
    assert u == pytest.approx([MASS * G * LENGTH * math.sin(0.3)], rel=1e-6)
    assert np.max(np.abs(r)) < 1e-9


@pytest.fixture(scope="module")
def near():
    """A 3-link passive arm started near the upright (``conftest.near_upright_settings``) and its setup."""
    problem = make_problem("passive-arm", near_upright_settings())
    return problem, make_setup(problem)


def _run(setup, planner, calls: int):
    """Solve within ``calls`` checks. Each run gets its own setup: the goal's sampler keeps its own random stream
    across the solves of one setup, so a second solve on it would draw other goal samples."""
    setup.clear()
    setup.setPlanner(planner)
    planner.setProblemDefinition(setup.getProblemDefinition())
    planner.setup()
    return planner.solve(check_budget(calls))


def test_the_passive_arms_lqr_from_its_propagator_stabilises_the_linear_model(near):
    """The planner's capture (a horizon of capture_time over the 10 ms control step) and the infinite-horizon LQR
    made from the same propagator: the upright is unstable open loop, the LQR's closed loop is stable."""
    from ompl_taskspace.planners.tree import StateMetric

    problem, setup = near
    planner = make_planner("tsrrt_pfl", setup, {"seed": 2, "capture_time": 0.1})
    _run(setup, planner, 20)
    capture = planner.capture
    assert capture is not None and capture.gains.shape[0] == 10
    n = problem.layout.dim
    assert capture.A.shape == (n, n) and capture.K.shape == (problem.robot.n_dofs - 1, n)
    assert np.max(np.abs(capture.u_goal)) < 1e-9  # the straight upright chain needs no torque
    sysm = planner.system
    lqr = GoalCapture(
        sysm.propagate,
        problem.goal.center,
        StateMetric(sysm.space).difference,
        setup.goal.weights,
        problem.goal.radius,
        sysm.control_low,
        sysm.control_high,
    )
    np.testing.assert_allclose(lqr.A, capture.A, rtol=0, atol=1e-12)
    assert np.max(np.abs(lqr.closed_loop_eigenvalues())) < 1.0 < np.max(np.abs(np.linalg.eigvals(lqr.A)))


def test_on_the_5_link_arm_the_balancing_lqr_leaves_the_goal_where_the_finite_horizon_capture_stays():
    """Why the rollouts are finite-horizon: from the upright with the passive base 0.05 rad off (goal distance
    0.05 of the radius 0.5), the infinite-horizon LQR's saturated torques throw the light links out of the goal
    ball within 0.5 s; the capture's law over its horizon of 0.1 s keeps the state in it."""
    from ompl_taskspace.planners.tree import StateMetric

    problem = make_problem(
        "passive-arm",
        {
            "n_links": 5,
            "effort_limit": 3.0,
            "damping": 0.005,
            "integrator": "rk4",
            "integration_step": 0.01,
            "propagation_step": 0.01,
            "task_space": "com_hip",
        },
    )
    setup = make_setup(problem)
    planner = make_planner("tsrrt_pfl", setup, {"seed": 1})
    setup.setPlanner(planner)
    setup.setup()
    sysm, goal = planner.system, setup.goal
    args = (sysm.propagate, goal.center, StateMetric(sysm.space).difference, goal.weights, goal.radius)
    bounds = (sysm.control_low, sysm.control_high)
    balance, capture = GoalCapture(*args, *bounds), GoalCapture(*args, *bounds, horizon=10)
    x0 = np.array(goal.center, dtype=float)
    x0[0] -= 0.05

    def distances(law, steps: int) -> list[float]:
        x, out = x0.copy(), []
        for t in range(steps):
            x = sysm.propagate(x, law(x, t))
            out.append(goal.distance(x))
        return out

    assert max(distances(balance, 50)) > goal.radius
    assert max(distances(capture, 10)) <= goal.radius


def test_rollout_edges_re_propagate_to_their_stored_states_and_reach_the_goal(near):
    """From a start off the upright in every coordinate (base, hip, elbow, rates) the steering's extensions come
    near the goal; a rollout from the best of their nodes within the capture radius ends in it. Every edge of
    the tree, the rollout's included, re-propagates through OMPL to its stored state; the rollout started at the
    node of least cost-to-go among the extension's nodes within the radius."""
    problem, _ = near
    setup = make_setup(problem)
    starts: list[tuple[int, int]] = []
    planner = make_planner("tsrrt_pfl", setup, {"seed": 2, "capture_time": 0.1, "max_extension_steps": 40})
    windows: list[tuple[int, int]] = []
    inner, after = planner._capture_rollout, planner._capture_after

    def rollout(law, node, ptc):
        starts.append((node, planner.tree_size))
        return inner(law, node, ptc)

    def capture_after(first, ptc):
        windows.append((first, planner.tree_size))
        return after(first, ptc)

    planner._capture_rollout, planner._capture_after = rollout, capture_after
    _run(setup, planner, 400)
    assert planner.last_error is None, planner.last_error
    stats = planner.progress()
    assert setup.getProblemDefinition().hasExactSolution()
    assert stats["capture goals"] == 1 and stats["capture rollouts"] == len(starts) >= 1
    assert 0 < stats["capture states"] <= stats["capture steps"]
    assert_tree_replays(setup, planner)
    threshold = problem.goal.radius
    goal_dist = planner.goal_dist.view
    law = planner.capture
    for node, size in starts:  # the node of least cost among the extension's nodes within the radius
        first = next(lo for lo, hi in windows if hi == size)
        near_nodes = [k for k in range(first, size) if goal_dist[k] <= 2.0 * threshold]
        assert node == near_nodes[int(np.argmin(law.cost(planner.X.view[near_nodes])))]
    # no node is a candidate twice: each window starts at or after the end of the one before
    assert windows[0][0] == 1 and all(b[0] >= a[1] for a, b in zip(windows, windows[1:], strict=False))
    # the solution's last states are the rollout's: LQR torques, not the steering's
    last_start, first_rollout_node = starts[-1]
    path = planner.tree.chain(int(np.flatnonzero(goal_dist <= threshold)[0]))
    assert last_start in path and path[-1] >= first_rollout_node
    for t, k in enumerate(path[path.index(last_start) + 1 :]):
        np.testing.assert_allclose(planner.U[k], law(planner.X[int(planner.parent[k])], t), rtol=0, atol=1e-12)


def test_capture_off_grows_the_tree_without_rollouts_and_on_it_grows_it_up_to_the_first_rollout(near):
    """``capture_time = 0``: no rollout, and the tree of a KinodynamicTSRRT built without the option; the default
    (``capture_time = 0.1``) grows that tree up to its first rollout."""
    problem, _ = near
    params = {"seed": 3, "max_extension_steps": 40}
    setup = make_setup(problem)
    off = make_planner("tsrrt_pfl", setup, {**params, "capture_time": 0.0})
    _run(setup, off, 300)
    tree, controls = off.X.view, off.U.view
    assert off.capture is None and off.progress()["capture rollouts"] == 0
    setup = make_setup(problem)
    base = make_planner("tsrrt_pfl", setup, {**params, "capture_time": 0.0})
    plain = KinodynamicTSRRT(
        setup.getSpaceInformation(),
        problem.task_space,
        base.controller,
        base.options,
        node_every=base.node_every,
        dynamics=problem.dynamics,
        validity=base.validity,
        max_state_rate=base.max_state_rate,
        rate_joints=base.rate_joints,
    )
    _run(setup, plain, 300)
    np.testing.assert_array_equal(plain.X.view, tree)
    np.testing.assert_array_equal(plain.U.view, controls)
    starts: list[int] = []
    setup = make_setup(problem)
    on = make_planner("tsrrt_pfl", setup, params)
    assert on.capture_time == 0.1
    inner = on._capture_rollout

    def rollout(law, node, ptc):
        starts.append(on.tree_size)
        return inner(law, node, ptc)

    on._capture_rollout = rollout
    _run(setup, on, 300)
    assert starts, "no rollout: the case does not test the prefix"
    first = starts[0]
    assert 0 < first < len(tree)
    np.testing.assert_array_equal(on.X.view[:first], tree[:first])
    assert on.parameters()["capture_time"] == "0.1"


def test_capture_options_are_checked(near):
    problem, setup = near
    base = make_planner("tsrrt_pfl", setup, {"seed": 1})
    si = setup.getSpaceInformation()
    with pytest.raises(InvalidValueError, match="capture_time"):
        KinodynamicTSRRT(si, problem.task_space, base.controller, capture_time=-1.0)
    with pytest.raises(InvalidValueError, match="capture_radius"):
        KinodynamicTSRRT(si, problem.task_space, base.controller, capture_time=1.0, capture_radius=0.0)
    with pytest.raises(InvalidValueError, match="capture_time"):
        make_planner("tsrrt_pfl", setup, {"capture_time": -0.5})


def test_a_running_cost_is_attained_by_the_law_and_lowers_the_rates_it_pays_for():
    """With ``stage_weights`` the finite-horizon law run on the linear model ends with the cost
    ``||W dx_H||^2 + sum_t (dx_t^T Q dx_t + du_t^T R du_t) = dx_0^T P_0 dx_0``, below the law without the running
    cost's under that cost; and the rates' share of it, ``sum_t dx_t^T Q dx_t``, is no larger than the law
    without it gives (each law is optimal for its own cost: adding the two inequalities leaves this one).
    Zero weights are the law without them, bit for bit."""
    args = (_pendulum_step, np.array([math.pi, 0.0]), _difference, np.array([1.0, 0.1]), 0.5, [-50.0], [50.0])
    W2 = np.diag(np.array([1.0, 0.1]) ** 2 / 0.5**2)
    R = np.diag([1 / 50.0**2])
    Q = np.diag([0.0, 0.2])
    plain = GoalCapture(*args, horizon=15)
    rated = GoalCapture(*args, horizon=15, stage_weights=np.diag(Q))
    zero = GoalCapture(*args, horizon=15, stage_weights=np.zeros(2))
    np.testing.assert_array_equal(zero.gains, plain.gains)
    np.testing.assert_array_equal(zero.P, plain.P)
    A, B = rated.A, rated.B

    def costs(dx: np.ndarray, gains: np.ndarray) -> tuple[float, float]:
        total = rates = 0.0
        for K in gains:
            du = -K @ dx
            rates += float(dx @ Q @ dx)
            total += float(du @ R @ du)
            dx = A @ dx + B @ du
        return total + float(dx @ W2 @ dx) + rates, rates

    rng = np.random.default_rng(4)
    for _ in range(5):
        dx0 = rng.normal(size=2) * [0.3, 2.0]
        best, best_rates = costs(dx0, rated.gains)
        assert best == pytest.approx(float(dx0 @ rated.P @ dx0), rel=1e-9)
        other, other_rates = costs(dx0, plain.gains)
        assert best <= other + 1e-12
        assert best_rates <= other_rates + 1e-12
    assert not np.allclose(rated.gains, plain.gains)
    # without a horizon the running cost joins the stage cost of the Riccati equation
    balance = GoalCapture(*args, stage_weights=np.diag(Q))
    P, K = balance.P, balance.K
    stage = W2 + Q + np.eye(2) * 1e-6 * W2.max()
    np.testing.assert_allclose(P, A.T @ P @ A - A.T @ P @ B @ K + stage, rtol=1e-9, atol=1e-9)
    assert np.max(np.abs(balance.closed_loop_eigenvalues())) < 1.0
    with pytest.raises(PlannerError, match="stage weights"):
        GoalCapture(*args, horizon=15, stage_weights=np.array([0.0, -1.0]))
    with pytest.raises(PlannerError, match="stage weights"):
        GoalCapture(*args, horizon=15, stage_weights=np.ones(3))


def test_capture_rate_weight_charges_the_bounded_rates_over_the_horizon(near):
    """``capture_rate_weight = c`` puts ``(c / max_state_rate)^2 / H`` on each rate the bound covers and nothing
    elsewhere; the rollouts still re-propagate and the option needs a rate bound."""
    problem, _ = near
    setup = make_setup(problem)
    params = {"seed": 2, "capture_time": 0.1, "max_extension_steps": 40, "max_state_rate": 12.0}
    planner = make_planner("tsrrt_pfl", setup, {**params, "capture_rate_weight": 2.0})
    assert planner.parameters()["capture_rate_weight"] == "2.0"
    _run(setup, planner, 400)
    assert planner.last_error is None, planner.last_error
    q = planner._capture_stage_weights()
    n = problem.layout.dim
    half = n // 2
    expected = np.zeros(n)
    expected[half + planner.rate_joints] = (2.0 / 12.0) ** 2 / planner._capture_steps()
    np.testing.assert_array_equal(q, expected)
    assert planner.rate_joints.size >= 1 and np.count_nonzero(q) == planner.rate_joints.size
    assert planner.progress()["capture rollouts"] >= 1
    assert_tree_replays(setup, planner)
    setup = make_setup(problem)
    off = make_planner("tsrrt_pfl", setup, params)
    _run(setup, off, 20)
    assert off._capture_stage_weights() is None
    assert not np.allclose(off.capture.P, planner.capture.P)
    si = setup.getSpaceInformation()
    with pytest.raises(InvalidValueError, match="capture_rate_weight"):
        KinodynamicTSRRT(si, problem.task_space, off.controller, capture_time=0.1, capture_rate_weight=1.0)
    with pytest.raises(InvalidValueError, match="capture_rate_weight"):
        make_planner("tsrrt_pfl", setup, {"max_state_rate": 12.0, "capture_rate_weight": -1.0})


def test_capture_segments_restart_the_law_only_after_a_horizon_that_came_nearer(monkeypatch):
    """``capture_segments = k``: a rollout's commands are the law at ``t = 0 .. H - 1`` again and again, at most
    ``k`` horizons, a further one only after a horizon whose states came nearer the goal than where it started;
    the counter counts the horizons after the first, and every edge re-propagates. The near-upright arm with a
    goal of half the radius and a horizon of 2 steps, too short to bring it in: the rollout runs on."""
    problem = make_problem("passive-arm", {**near_upright_settings(), "goal_radius": 0.25})
    setup = make_setup(problem)
    params = {"seed": 2, "capture_time": 0.02, "capture_radius": 3.0, "max_extension_steps": 40, "capture_segments": 3}
    planner = make_planner("tsrrt_pfl", setup, params)
    assert planner.parameters()["capture_segments"] == "3"
    calls: list[list[int]] = []
    dists: list[list[float]] = []
    inner, law_call = planner._capture_rollout, GoalCapture.__call__

    def rollout(law, node, ptc):
        calls.append([])
        dists.append([float(planner.goal_dist[node])])
        dist = planner._dist

        def measured(x, y):  # the goal distance of each state the rollout reaches
            dists[-1].append(float(dist(x, y)))
            return dists[-1][-1]

        planner._dist = measured
        try:
            return inner(law, node, ptc)
        finally:
            planner._dist = dist

    def recorded(self, x, t=0):
        calls[-1].append(int(t))
        return law_call(self, x, t)

    monkeypatch.setattr(GoalCapture, "__call__", recorded)
    planner._capture_rollout = rollout
    _run(setup, planner, 1500)
    assert setup.getProblemDefinition().hasExactSolution()
    assert planner.last_error is None, planner.last_error
    H = planner._capture_steps()
    assert H == 2 and calls
    restarts = 0
    for ts, ds in zip(calls, dists, strict=True):
        assert len(ts) <= 3 * H
        assert ts == [j % H for j in range(len(ts))]
        for s in range(1, (len(ts) - 1) // H + 1):  # horizon s started: horizon s - 1 came nearer
            restarts += 1
            assert min(ds[: s * H + 1]) < min(ds[: (s - 1) * H + 1])
    assert restarts >= 1, "no rollout ran a second horizon: the case does not test the restarts"
    assert planner.progress()["capture segments"] == restarts
    assert_tree_replays(setup, planner)
    with pytest.raises(InvalidValueError, match="capture_segments"):
        make_planner("tsrrt_pfl", setup, {"capture_segments": 0})
