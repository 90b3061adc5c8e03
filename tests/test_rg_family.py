"""The ``rg-family`` problems: seeded members, disjoint sets, valid starts, feasible torque limits.

Also RG-RRT on a setup whose control durations are shorter than its default reachable-set
duration (every edge stays within the setup's duration bounds), and the rejection mechanism on a
hand-built acrobot (plain OMPL, as a user builds one).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from conftest import check_budget
from control_setups import check_path, double_integrator, hand_acrobot, read_acrobot, read_double_integrator

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import RGRRT, RGRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.rg_family import CLASSES, DEVELOPMENT, EVALUATION, G, family_member
from ompl_taskspace.setup import make_setup, numpy_validity


@pytest.mark.parametrize("kind", CLASSES)
def test_members_are_deterministic_distinct_and_start_valid(kind):
    a, b = family_member(kind, 7), family_member(kind, 7)
    assert a == b
    assert family_member(kind, 8).values != a.values
    assert family_member(kind, 1007).values != a.values
    for member in (0, 1, 1000):
        setup = make_setup(make_problem("rg-family", {"class": kind, "member": str(member)}))
        assert numpy_validity(setup)(setup.problem.start), (kind, member)
        assert setup.problem.params["member"] == member


def test_development_and_evaluation_sets_are_disjoint():
    assert not set(DEVELOPMENT) & set(EVALUATION)
    assert len(DEVELOPMENT) == len(EVALUATION) == 100


@pytest.mark.parametrize("member", [0, 1, 2, 1000, 1001])
def test_pendulum_must_pump_and_can(member):
    """Torque below m g l (no quasi-static lift), and the bang-bang pump reaches the upright energy."""
    p = family_member("pendulum", member).values
    m, length, b, u = p["mass"], p["length"], p["damping"], p["torque_limit"]
    assert u < m * G * length
    theta, omega, dt, top = 0.0, 0.0, 1e-3, 2 * m * G * length
    for _ in range(int(60 / dt)):
        torque = u if omega >= 0 else -u
        omega += dt * (torque - b * omega - m * G * length * math.sin(theta)) / (m * length * length)
        theta += dt * omega
        if m * G * length * (1 - math.cos(theta)) + 0.5 * m * (length * omega) ** 2 >= top:
            break
    else:
        pytest.fail(f"member {member}: the pump never reaches the upright energy")
    assert abs(omega) < p["velocity_limit"]


@pytest.mark.parametrize("member", [0, 1000])
def test_acrobot_torque_is_below_the_elbow_gravity_torque(member):
    p = family_member("acrobot", member).values
    assert 0.25 * p["m2"] * G * p["lc2"] <= p["torque_limit"] <= 0.5 * p["m2"] * G * p["lc2"]


def test_car_walls_have_gaps_and_the_goal_is_behind_them():
    problem = make_problem("rg-family", {"class": "car", "member": 3})
    assert len(problem.world.obstacles) in (4, 6)
    assert problem.goal.center[0] == 9.0


def test_bad_class_and_member_are_refused():
    with pytest.raises(InvalidValueError, match="pendulum, acrobot, car"):
        make_problem("rg-family", {"class": "boat"})
    with pytest.raises(InvalidValueError):
        make_problem("rg-family", {"member": "-1"})


def test_reachable_steps_are_clamped_to_the_longest_control_duration():
    """The default reachable_steps (5) on a setup allowing at most 3 steps: every edge is 1..3 steps."""
    ss, goal = double_integrator()
    si = ss.getSpaceInformation()
    si.setMinMaxControlDuration(1, 3)
    planner = RGRRT(si, RGRRTOptions(seed=4))
    ss.setPlanner(planner)
    ss.setup()
    ss.solve(check_budget(4000))
    assert planner.reach_steps == 3
    steps = planner.tree.steps.view[1 : planner.tree_size]
    assert steps.size and steps.min() >= 1 and steps.max() <= 3
    assert ss.haveSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read_double_integrator, exact_in_goal=ss.haveExactSolutionPath())


def _solved_member(cls: str, member: int, seed: int) -> Any:
    """The setup of a family member after RG-RRT (default options, numpy fast paths) solved it exactly."""
    setup = make_setup(make_problem("rg-family", {"class": cls, "member": member}))
    planner = RGRRT(
        setup.getSpaceInformation(),
        RGRRTOptions(seed=seed),
        dynamics=setup.problem.dynamics,
        validity=numpy_validity(setup),
    )
    setup.setPlanner(planner)
    setup.setup()
    setup.solve(check_budget(20000))
    assert setup.haveExactSolutionPath()
    return setup


def test_rgrrt_solves_a_family_pendulum_with_its_invariants():
    setup = _solved_member("pendulum", 0, seed=1)
    si = setup.getSpaceInformation()
    path = setup.getSolutionPath()
    for i in range(path.getControlCount()):
        k = round(path.getControlDuration(i) / si.getPropagationStepSize())
        assert si.getMinControlDuration() <= k <= si.getMaxControlDuration()


def test_path_points_cut_the_rejections_on_a_hand_built_acrobot():
    """The mechanism behind RG-RRT's loss on a user's acrobot (plain OMPL, own RK4 propagator): with
    the end points alone the reachable points lie further from their nodes than the tree is dense
    and most samples are rejected; path points (the default) accept most of them."""
    shares = {}
    for path_points in (False, True):
        ss, _ = hand_acrobot()
        planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=3, path_points=path_points))
        ss.setPlanner(planner)
        ss.setup()
        ss.solve(check_budget(800))
        stats = planner.progress()
        shares[path_points] = stats["rejected samples"] / stats["iterations"]
        # every stored point was reached in 1 .. reach_steps steps of its control
        idx = planner.index
        assert idx.steps.view.min() >= 1 and idx.steps.view.max() <= planner.reach_steps
    assert shares[False] > 0.6 and shares[True] < 0.5, shares


def test_normalize_metric_divides_each_coordinate_by_its_range():
    ss, _ = hand_acrobot()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(normalize_metric=True, metric_weights=(2.0, 1.0, 1.0, 1.0)))
    ss.setPlanner(planner)
    ss.setup()
    expected = np.array([2.0 / (2 * math.pi), 1.0 / (2 * math.pi), 1.0 / 16.0, 1.0 / 24.0])
    assert np.allclose(planner.metric.weights, expected)


@pytest.mark.parametrize("member", [0, 1, 1000])
def test_double_integrator_members_brake_between_gapped_walls(member):
    """A point mass at rest between 2-3 gapped walls; the goal (at rest, behind the walls) is valid;
    its limits are in the drawn ranges; the exact integration composes (t1 then t2 = t1 + t2) and
    OMPL's propagator computes it."""
    problem = make_problem("rg-family", {"class": "double_integrator", "member": str(member)})
    p = family_member("double_integrator", member).values
    assert 0.5 <= p["accel_limit"] <= 1.5 and 1.0 <= p["velocity_limit"] <= 2.0
    assert len(problem.world.obstacles) in (4, 6)
    assert problem.start[0] == 1.0 and np.all(problem.start[2:] == 0.0)
    assert problem.goal.center[0] == 9.0 and np.all(problem.goal.center[2:] == 0.0)
    setup = make_setup(problem)
    valid = numpy_validity(setup)
    assert valid(problem.goal.center) and valid(problem.start)
    dyn = problem.dynamics
    x, u = np.array([2.0, 3.0, 0.4, -0.2]), np.array([p["accel_limit"], -0.3])
    assert np.allclose(dyn.propagate(dyn.propagate(x, u, 0.3), u, 0.5), dyn.propagate(x, u, 0.8))
    assert np.allclose(dyn.control_high, p["accel_limit"])
    # the walls block the straight line: a state inside a wall away from its gap is invalid
    gap, wall_x = p["wall0_gap"], p["wall0_x"]
    blocked_y = gap + 0.5 * p["wall0_width"] + 0.5 if gap < 5.0 else gap - 0.5 * p["wall0_width"] - 0.5
    assert not valid(np.array([wall_x, blocked_y, 0.0, 0.0]))
    assert valid(np.array([wall_x, gap, 0.0, 0.0]))


def test_rgrrt_solves_a_family_double_integrator_with_its_invariants():
    setup = _solved_member("double_integrator", 1, seed=2)
    si, layout = setup.getSpaceInformation(), setup.problem.layout
    check_path(si, setup.getProblemDefinition().getGoal(), setup.getSolutionPath(), lambda s: layout.to_numpy(s).copy())


def test_goal_samples_are_refilled_instead_of_rejected_on_a_hand_built_acrobot():
    """The goal-bias mechanism on a user's acrobot: the node nearest to the goal has reachable
    points that all lead away from it, so without refills almost every goal sample is rejected
    (the goal bias does nothing); with ``goal_refill`` (the default) each such goal sample gives
    that node a new random control and is decided again, and more goal samples grow the tree."""
    accepted, refills = {}, {}
    for refill in (0, 1):
        ss, goal = hand_acrobot()
        planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=3, goal_refill=refill, record_samples=True))
        ss.setPlanner(planner)
        ss.setup()
        ss.solve(check_budget(800))
        g = read_acrobot(goal.getState())
        fates = [reach >= 0 for sample, reach, _, _ in planner.samples if np.array_equal(sample, g)]
        assert len(fates) > 30
        accepted[refill] = sum(fates) / len(fates)
        refills[refill] = planner.progress()["goal refills"]
        refills[f"{refill} share"] = refills[refill] / len(fates)
    assert accepted[0] < 0.1 and refills[0] == 0, (accepted, refills)
    assert refills["1 share"] > 0.8 and accepted[1] > accepted[0], (accepted, refills)


def test_lazy_reachable_sets_keep_the_invariants():
    """``lazy_reachable``: a node's set is built only when a sample first has it nearest; fewer sets
    than nodes, and the path still re-propagates through si.propagate."""
    ss, goal = double_integrator()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=5, lazy_reachable=True))
    ss.setPlanner(planner)
    ss.setup()
    ss.solve(check_budget(6000))
    stats = planner.progress()
    assert 0 < stats["expanded nodes"] < stats["graph states"]
    assert ss.haveSolutionPath()
    si = ss.getSpaceInformation()
    check_path(si, goal, ss.getSolutionPath(), read_double_integrator, exact_in_goal=ss.haveExactSolutionPath())


def test_a_child_takes_over_its_parents_later_path_states_exactly():
    """A node grown from step k of its parent's control u starts where that path was: the parent's
    states at steps k + 1 .. K are the node's first K - k states of u, so they are reused, not
    propagated again. On a user's own setup (si.propagate only): every reachable point is still
    si.propagate of its owner with its control and duration, and the reused states are counted (every set
    propagated: extrapolated sets, tests/test_rg_extrapolation.py, are not taken over)."""
    ss, _ = double_integrator()
    si = ss.getSpaceInformation()
    planner = RGRRT(si, RGRRTOptions(seed=6, extrapolate_sets=False))
    ss.setPlanner(planner)
    ss.setup()
    ss.solve(check_budget(300))
    stats = planner.progress()
    assert stats["reused path states"] > 0
    states, owner = planner.reachable_points()
    idx = planner.index
    control = si.getControlSpace().allocControl()
    start, result = si.allocState(), si.allocState()
    for r in range(len(states)):
        for i, v in enumerate(planner.X[int(owner[r])]):
            start[i] = float(v)
        control[0], control[1] = (float(v) for v in idx.controls[r])
        si.propagate(start, control, int(idx.steps[r]), result)
        assert np.array_equal(read_double_integrator(result), states[r]), r
