"""TS-RRT and the kinematic task-space controller, tested by invariants with fixed seeds.

* every returned plan starts at the start, ends in the task-space goal, re-propagates edge by
  edge through ``si.propagate`` to its stored states, is valid at every propagation step and
  has its controls within the bounds;
* the same seed grows the same tree;
* the null-space term of the controller does not change the task-space step to first order;
* ``solve`` returns within a small multiple of its time limit, even on a 1500-link arm;
* TS-RRT runs on a ``SimpleSetup`` built by hand (its own propagator, validity checker and
  goal) with a task space given as plain functions, and in ``ompl.tools.Benchmark``.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import check_budget
from control_setups import EndEffectorDisc, arm_fk, three_link_arm
from ompl import base as ob

from ompl_taskspace.controllers import Command, KinematicControllerOptions, KinematicTaskController
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners import TSRRT, TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots.planar_kinematics import PlanarChain
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.spaces.task_space import PlanarEndEffector

SEED = 20240611


# ---------------------------------------------------------------------------- helpers
def path_arrays(si, path):
    """States ``(K + 1, n)``, controls ``(K, m)`` and step counts ``(K,)`` of an ``oc.PathControl``."""
    sbuf, cbuf = Buffer(si.getStateSpace()), Buffer(si.getControlSpace())
    step = si.getPropagationStepSize()
    states = np.array([sbuf.read(path.getState(i)).copy() for i in range(path.getStateCount())])
    controls = np.array([cbuf.read(path.getControl(i)).copy() for i in range(path.getControlCount())])
    steps = np.array([round(path.getControlDuration(i) / step) for i in range(path.getControlCount())])
    return states, controls, steps


def check_plan(si, path, start, goal_distance, goal_radius):
    """The invariants every TS-RRT plan satisfies (see the module docstring)."""
    space, cspace = si.getStateSpace(), si.getControlSpace()
    states, controls, steps = path_arrays(si, path)
    np.testing.assert_array_equal(states[0], start)
    assert goal_distance(states[-1]) <= goal_radius
    bounds = cspace.getBounds()
    low, high = np.asarray(bounds.low), np.asarray(bounds.high)
    assert np.all(controls >= low) and np.all(controls <= high)
    assert np.all(steps >= si.getMinControlDuration()) and np.all(steps <= si.getMaxControlDuration())
    sbuf, cbuf = Buffer(space), Buffer(cspace)
    a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
    for k in range(len(controls)):
        sbuf.write(states[k], a)
        cbuf.write(controls[k], u)
        for _ in range(int(steps[k])):  # one step at a time: every intermediate state is valid
            si.propagate(a, u, 1, b)
            assert si.isValid(b)
            space.copyState(a, b)
        np.testing.assert_allclose(sbuf.read(a), states[k + 1], rtol=0, atol=1e-12)
    return states


@pytest.fixture(scope="module")
def arm10():
    problem = make_problem("arm", {"n_links": 10})
    return problem, make_setup(problem)


#: termination checks a solve may use: the planners here solve within a few thousand
BUDGET = 50_000


def solve_arm(setup, params):
    planner = make_planner("tsrrt", setup, params)
    setup.setPlanner(planner)
    setup.clear()
    status = setup.solve(check_budget(BUDGET))
    return planner, status


# ---------------------------------------------------------------------------- plans
def test_arm_plan_satisfies_the_invariants(arm10):
    problem, setup = arm10
    planner, status = solve_arm(setup, {"seed": 1})
    assert planner.last_error is None
    assert setup.haveExactSolutionPath(), str(status)
    si = setup.getSpaceInformation()
    states = check_plan(si, setup.getSolutionPath(), problem.start, setup.goal.distance, problem.goal.radius)
    assert len(states) >= 3
    # counters are kept and consistent
    stats = planner.progress()
    assert stats["graph states"] == planner.tree_size >= len(states)
    assert stats["graph motions"] == planner.tree_size - 1
    assert stats["propagations"] >= stats["graph motions"]
    assert stats["collision checks"] == stats["propagations"]
    assert stats["nearest-neighbour queries"] <= stats["iterations"]
    assert set(planner.parameters()) == {f for f in TSRRTOptions.__dataclass_fields__}


def test_same_seed_grows_the_same_tree(arm10):
    _, setup = arm10
    trees = []
    for _ in range(2):
        planner, _ = solve_arm(setup, {"seed": 0})
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()))
    other, _ = solve_arm(setup, {"seed": 1})
    np.testing.assert_array_equal(trees[0][0], trees[1][0])
    np.testing.assert_array_equal(trees[0][1], trees[1][1])
    np.testing.assert_array_equal(trees[0][2], trees[1][2])
    assert other.X.view.shape != trees[0][0].shape or not np.array_equal(other.X.view, trees[0][0])


def test_configuration_space_iterations_and_no_dynamic_domain_keep_the_invariants(arm10):
    problem, setup = arm10
    planner, _ = solve_arm(setup, {"seed": 2, "config_fraction": 0.5, "domain_radius": 0.0, "null_space": "none"})
    assert setup.haveExactSolutionPath()
    assert planner.stats["configuration-space samples"] > 0
    check_plan(setup.getSpaceInformation(), setup.getSolutionPath(), problem.start, setup.goal.distance, 0.05)


def test_solve_returns_promptly_on_a_1500_link_arm():
    """A goal inside an obstacle is never reached: solve must stop at its time limit."""
    problem = make_problem(
        "arm", {"n_links": 1500, "obstacles": "circle(0.5, -0.5, 0.1)", "goal_position": [0.5, -0.5]}
    )
    setup = make_setup(problem)
    planner = make_planner("tsrrt", setup, {"seed": 2, "max_extension_steps": 50})
    setup.setPlanner(planner)
    limit = 1.0
    t0 = time.perf_counter()
    status = setup.solve(limit)
    elapsed = time.perf_counter() - t0
    assert planner.last_error is None
    assert elapsed < 2 * limit + 0.5, elapsed  # a small multiple, with room for a loaded machine
    assert status == ob.PlannerStatus.APPROXIMATE_SOLUTION
    assert planner.tree_size > 1


# ---------------------------------------------------------------------------- the controller
def _controller(n, null_space, gain, damping=0.02, posture=None):
    chain = PlanarChain(np.full(n, 1.0 / n))
    ts = PlanarEndEffector(chain)
    opts = KinematicControllerOptions(null_space, gain, damping)
    low, high = np.full(n, -1.0), np.full(n, 1.0)
    ctrl = KinematicTaskController(
        ts,
        low,
        high,
        0.1,
        min_steps=1,
        max_steps=5,
        joint_low=-np.pi * np.ones(n),
        joint_high=np.pi * np.ones(n),
        posture=posture,
        options=opts,
    )
    return ctrl, ts


@pytest.mark.parametrize("null_space", ["posture", "joint_limits"])
def test_null_space_term_leaves_the_task_step_unchanged_to_first_order(null_space):
    rng = np.random.default_rng(SEED)
    n = 12
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, n)
        dy = rng.normal(size=2) * 0.01
        plain, ts = _controller(n, "none", 0.0)
        biased, _ = _controller(n, null_space, 0.5, posture=rng.uniform(-1, 1, n))
        dq0 = plain.joint_step(q, dy)
        dq1 = biased.joint_step(q, dy)
        null = dq1 - dq0
        assert np.linalg.norm(null) > 1e-3  # the objective does move the joints...
        J = ts.jacobian(q)
        assert np.linalg.norm(J @ null) < 1e-10 * np.linalg.norm(null)  # ...only in the null space of J
        # so scaling both steps by eps, their task-space results differ by O(eps^2)
        effects = []
        for eps in (1e-2, 1e-3):
            effects.append(np.linalg.norm(ts.project(q + eps * dq1) - ts.project(q + eps * dq0)) / eps)
        assert effects[1] < 0.2 * effects[0]
        # away from singularities the primary step is J's pseudo-inverse: J dq = dy
        np.testing.assert_allclose(J @ dq0, dy, atol=1e-12)


def test_damping_bounds_the_step_at_a_straight_arm():
    ctrl, ts = _controller(10, "none", 0.0, damping=0.05)
    q = np.zeros(10)  # straight: J has rank 1 (no radial motion)
    dq = ctrl.joint_step(q, np.array([-0.01, 0.0]))  # radial request
    assert np.all(np.isfinite(dq)) and np.linalg.norm(dq) < 1.0
    assert ctrl.last_sigma_min < 1e-6 and ctrl.last_damping > 0


def test_commands_respect_the_control_bounds_and_durations():
    ctrl, ts = _controller(6, "posture", 0.1)
    rng = np.random.default_rng(SEED + 1)
    for _ in range(20):
        q = rng.uniform(-2, 2, 6)
        cmd = ctrl(q, ts.project(q) + rng.normal(size=2) * rng.choice([0.01, 0.5]))
        assert isinstance(cmd, Command)
        assert np.all(np.abs(cmd.control) <= 1.0 + 1e-12)
        assert 1 <= cmd.steps <= 5


def test_controller_and_option_validation():
    with pytest.raises(InvalidValueError, match="null_space"):
        KinematicControllerOptions(null_space="random")
    with pytest.raises(InvalidValueError, match="null_gain"):
        KinematicControllerOptions(null_gain=2.0)
    chain = PlanarChain(np.full(4, 0.25))
    with pytest.raises(ControllerError, match="4 joint coordinates"):
        KinematicTaskController(PlanarEndEffector(chain), np.full(3, -1.0), np.full(3, 1.0), 0.1)
    with pytest.raises(InvalidValueError, match="goal_bias"):
        TSRRTOptions(goal_bias=1.5)
    with pytest.raises(InvalidValueError, match="task_step"):
        TSRRTOptions(task_step=0.0)
    with pytest.raises(InvalidValueError, match="max_extension_steps"):
        TSRRTOptions(max_extension_steps=0)
    with pytest.raises(InvalidValueError, match="damping"):
        TSRRTOptions(damping=1.0)


def test_registry_says_what_tsrrt_needs():
    pendulum = make_setup(make_problem("pendulum"))
    with pytest.raises(PlannerError, match="needs a task space"):
        make_planner("tsrrt", pendulum)
    dynamic = make_setup(make_problem("arm", {"n_links": 3, "mode": "dynamic"}))
    with pytest.raises(PlannerError, match="mode = kinematic"):
        make_planner("tsrrt", dynamic)


# ---------------------------------------------------------------------------- a setup built by hand
def hand_built_setup():
    """A 3-link arm (links 0.4, 0.3, 0.3 m) with its own propagator, checker and goal."""
    ss, si, task = three_link_arm()
    goal = EndEffectorDisc(si, arm_fk, [-0.3, 0.6], 0.05)
    ss.setGoal(goal)
    keep = (*ss._keep, goal)
    return ss, si, task, goal, arm_fk, keep


def test_tsrrt_on_a_hand_built_simple_setup_with_a_function_task_space():
    ss, si, task, goal, fk, _keep = hand_built_setup()
    planner = TSRRT(si, task, None, TSRRTOptions(seed=4))
    ss.setPlanner(planner)
    ss.solve(check_budget(BUDGET))
    assert planner.last_error is None
    assert ss.haveExactSolutionPath()
    check_plan(si, ss.getSolutionPath(), np.array([0.2, 0.0, 0.0]), lambda x: np.linalg.norm(fk(x) - goal.point), 0.05)
    assert planner.parameters()["null_space"] == "none"


def test_tsrrt_accepts_a_plain_function_as_controller():
    ss, si, task, goal, fk, _keep = hand_built_setup()
    jac = task.jacobian

    def controller(x, target):  # a minimal user controller: pinv(J) over one step, returned as a bare array
        u = np.linalg.pinv(jac(x)) @ (target - task.project(x)) / 0.1
        return np.clip(u, -1.0, 1.0)

    planner = TSRRT(si, task, controller, TSRRTOptions(seed=5, config_fraction=0.2))
    ss.setPlanner(planner)
    ss.solve(check_budget(BUDGET))
    assert planner.last_error is None
    assert ss.haveExactSolutionPath()
    check_plan(si, ss.getSolutionPath(), np.array([0.2, 0.0, 0.0]), lambda x: np.linalg.norm(fk(x) - goal.point), 0.05)
    assert planner.parameters()["damping"] == "n/a (custom controller)"


def test_a_controller_that_returns_no_command_at_all_stops_the_planner_with_its_message():
    """A control of the wrong size is the controller's defect, not a refusal: the solve ends at once as a
    crash whose error names the controller (before: every command counted as refused, silently, until the
    time limit)."""
    ss, si, task, goal, fk, _keep = hand_built_setup()

    def wrong_size(x, target):
        return np.zeros(2), 1  # the arm has 3 joints

    planner = TSRRT(si, task, wrong_size, TSRRTOptions(seed=5))
    ss.setPlanner(planner)
    status = ss.solve(check_budget(BUDGET))
    assert status == ob.PlannerStatus.CRASH
    assert "controller function returned a control of 2 values; the control space has 3" in planner.last_error
    assert planner.stats["controller commands"] == 1


def test_a_controller_that_refuses_every_command_is_reported(caplog):
    """A non-finite control is a refusal (a controller's numerical failure at some states); one that refuses
    every command the planner asked for gets a warning with its first refusal at the end of the solve."""
    ss, si, task, goal, fk, _keep = hand_built_setup()
    planner = TSRRT(si, task, lambda x, target: np.full(3, np.nan), TSRRTOptions(seed=5))
    ss.setPlanner(planner)
    with caplog.at_level("WARNING", logger="ompl_taskspace.planners"):
        status = ss.solve(check_budget(200))
    assert status != ob.PlannerStatus.EXACT_SOLUTION and planner.last_error is None
    assert planner.stats["controller commands"] > 0
    assert planner.stats["controller refusals"] == planner.stats["controller commands"]
    message = next(r.getMessage() for r in caplog.records if "refused all" in r.getMessage())
    assert "returned a non-finite control" in message


def test_a_geometric_space_information_is_refused_when_the_planner_is_made():
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    _ss, _si, task, _goal, _fk, _keep = hand_built_setup()
    with pytest.raises(PlannerError, match="needs an ompl.control.SpaceInformation"):
        TSRRT(si, task, None, TSRRTOptions(seed=1))


def test_tsrrt_runs_in_ompl_benchmark(tmp_path):
    from ompl import tools as ot

    problem = make_problem("arm", {"n_links": 10})
    setup = make_setup(problem)
    bench = ot.Benchmark(setup, "tsrrt-smoke")
    planner = make_planner("tsrrt", setup, {"seed": 1})
    bench.addPlanner(planner)
    request = ot.Request(1.0, 512.0, 2)
    request.saveConsoleOutput = False  # else OMPL writes ompl_<host>_<date>.console into the cwd
    bench.benchmark(request)
    out = tmp_path / "bench.log"
    bench.saveResultsToFile(str(out))
    text = out.read_text()
    assert "TSRRT" in text
    assert planner.last_error is None


def test_a_task_space_longer_than_the_state_is_refused_when_the_planner_is_built():
    """Refused in the constructor (the state's size is known there), not at setup: an error at setup would
    escape ompl.tools.Benchmark and end every planner's runs."""
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace

    _, si, _ = three_link_arm()
    hand5 = FunctionTaskSpace(lambda q: q[:2], [-1, -1], [1, 1], n_q=5, name="hand5")
    with pytest.raises(PlannerError, match="'hand5' has n_q = 5 position coordinates but the state has only 3"):
        TSRRT(si, hand5, None, TSRRTOptions(seed=1))


def test_a_task_space_of_the_wrong_shapes_is_named_in_the_crash():
    """A user's task space whose project returns more values than its bounds have, or whose Jacobian is a flat
    gradient: the solve ends as a crash whose error names the task space and the shape it should have."""
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace

    ss, si, _ = three_link_arm()
    ss.setGoal(EndEffectorDisc(si, arm_fk, [-0.3, 0.6], 0.05))
    long = FunctionTaskSpace(lambda q: np.append(arm_fk(q), 0.0), [-1, -1], [1, 1], n_q=3, name="long")
    planner = TSRRT(si, long, None, TSRRTOptions(seed=1, goal_point=(-0.3, 0.6)))
    ss.setPlanner(planner)
    assert ss.solve(check_budget(50)) == ob.PlannerStatus.CRASH
    assert "the task space 'long' returned 3 values from project; its bounds have 2" in planner.last_error

    class Flat:  # a duck-typed 1-D task space whose Jacobian is the gradient (n_q,), not (1, n_q)
        n_q, bounds, name = 3, ([-1.0], [1.0]), "flat"

        def project(self, x):
            return arm_fk(x)[:1]

        def jacobian(self, x):
            return np.ones(3)

    ss.clear()
    planner = TSRRT(si, Flat(), None, TSRRTOptions(seed=1, goal_point=(-0.3,)))
    ss.setPlanner(planner)
    assert ss.solve(check_budget(50)) == ob.PlannerStatus.CRASH
    assert "the task space 'flat' returned a Jacobian of shape (3,); expected (1, 3)" in planner.last_error


def test_a_non_finite_task_value_is_a_refusal_not_a_crash():
    """A user's task space that returns NaN in part of the state space: the J+ controller's command there is a
    refusal (counted; the search goes on), not a crash of the solve."""
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace

    ss, si, _ = three_link_arm()
    ss.setGoal(EndEffectorDisc(si, arm_fk, [-0.3, 0.6], 0.05))

    def hand(x):
        return arm_fk(x) if x[0] < 0.3 else np.full(2, np.nan)

    task = FunctionTaskSpace(hand, [-1, -1], [1, 1], n_q=3, name="patchy")
    planner = TSRRT(si, task, None, TSRRTOptions(seed=1, goal_point=(-0.3, 0.6)))
    ss.setPlanner(planner)
    status = ss.solve(check_budget(1500))
    assert planner.last_error is None and status != ob.PlannerStatus.CRASH
    assert planner.stats["controller refusals"] > 0
    with pytest.raises(ControllerError, match="not finite"):
        planner.controller(np.array([1.0, 0.0, 0.0]), np.array([0.1, 0.2]))
