"""RG-RRT's extrapolated reachable sets (``extrapolate_sets``): on, exact and cheaper where the motion
under a constant control is quadratic in time; off, with the same trees, anywhere else; a system that
is quadratic only in part turns it off at the first propagation that contradicts it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget
from control_setups import check_path, double_integrator, hand_acrobot, read_double_integrator, real_vector_setup
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import RGRRT, RGRRTOptions
from ompl_taskspace.planners.rg_rrt import EXTRAPOLATION_CHECKS

SEED = 7


def _solve(ss, budget, **options):
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=SEED, **options))
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(check_budget(budget))
    return planner


def _edges_repropagate(si, planner, read):
    """Every tree node is ``si.propagate`` of its parent with its control and duration, bit for bit."""
    control = si.getControlSpace().allocControl()
    start, result = si.allocState(), si.allocState()
    m = si.getControlSpace().getDimension()
    X, parent, U, steps = planner.X.view, planner.parent.view, planner.U.view, planner.steps.view
    for node in range(len(X)):
        if parent[node] < 0:
            continue
        for i, v in enumerate(X[parent[node]]):
            start[i] = float(v)
        for i in range(m):
            control[i] = float(U[node, i])
        si.propagate(start, control, int(steps[node]), result)
        assert np.array_equal(read(result), X[node]), node


def _accounted(planner):
    """Every propagation is the duration probe's, a reachable set's, a realized point's or an extension's."""
    st = planner.progress()
    probe = 16 if planner.duration_probe is not None else 0
    parts = st["set propagations"] + st["realized steps"] + st["extension propagations"]
    assert st["propagations"] == probe + parts


def test_extrapolated_sets_on_a_hand_built_double_integrator_are_exact_and_cheaper():
    """On a user's double integrator (plain OMPL, its own propagator) the first sets agree with their
    extrapolation, so later ones are extrapolated: every node still re-propagates bit for bit, every
    reachable point equals si.propagate to rounding (those of the first two steps exactly), nothing is
    missed, and the same tree grows (the same decisions) with fewer propagations."""
    ss, goal = double_integrator()
    si = ss.getSpaceInformation()
    on = _solve(ss, 3000)
    assert on._extrapolate is True and on._checked_sets == EXTRAPOLATION_CHECKS
    st = on.progress()
    assert st["extrapolated points"] > 0 and st["realized steps"] > 0 and st["extrapolation misses"] == 0
    _edges_repropagate(si, on, read_double_integrator)
    _accounted(on)
    idx = on.index
    states, owner = on.reachable_points()
    control = si.getControlSpace().allocControl()
    start, result = si.allocState(), si.allocState()
    for r in range(0, len(states), 5):
        for i, v in enumerate(on.X[int(owner[r])]):
            start[i] = float(v)
        control[0], control[1] = (float(v) for v in idx.controls[r])
        si.propagate(start, control, int(idx.steps[r]), result)
        real = read_double_integrator(result)
        if idx.steps[r] <= 2:
            assert np.array_equal(real, states[r]), r
        else:
            np.testing.assert_allclose(states[r], real, rtol=0, atol=1e-12)
    if ss.haveSolutionPath():
        check_path(si, goal, ss.getSolutionPath(), read_double_integrator, exact_in_goal=ss.haveExactSolutionPath())

    ss_off, _ = double_integrator()
    off = _solve(ss_off, 3000, extrapolate_sets=False)
    assert off._extrapolate is False and off.progress()["extrapolated points"] == 0
    _accounted(off)
    assert on.tree_size == off.tree_size
    np.testing.assert_allclose(on.X.view, off.X.view, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(on.parent.view, off.parent.view)
    so = off.progress()
    assert st["propagations"] < so["propagations"]
    # two propagations per control and node, and the realized steps of the points that became nodes
    assert st["set propagations"] < so["set propagations"] and st["extension propagations"] > 0


def test_no_extrapolation_where_the_motion_is_not_quadratic():
    """On an acrobot the first set already disagrees with its extrapolation: nothing is extrapolated and
    the tree, its reachable points and every count are those of extrapolate_sets = False."""
    runs = []
    for flag in (True, False):
        ss, _ = hand_acrobot()
        planner = _solve(ss, 400, extrapolate_sets=flag)
        runs.append(planner)
    on, off = runs
    assert on._extrapolate is False and on.progress()["extrapolated points"] == 0
    for a, b in ((on.X, off.X), (on.parent, off.parent), (on.U, off.U), (on.index.states, off.index.states)):
        np.testing.assert_array_equal(a.view, b.view)
    assert on.progress() == off.progress()
    _accounted(on)


def _mud_integrator():
    """A double integrator that is quadratic in time only left of x = 0.7: beyond, a drag on the velocity."""
    ss, space, _ = real_vector_setup([(0.0, 1.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)], 2)
    si = ss.getSpaceInformation()

    def propagate(start, control, duration, result):
        drag = 2.0 if start[0] > 0.7 else 0.0
        for i in (0, 1):
            p, v, a = start[i], start[i + 2], control[i] - drag * start[i + 2]
            result[i] = p + v * duration + 0.5 * a * duration * duration
            result[i + 2] = v + a * duration

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda s: si.satisfiesBounds(s))
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 5)
    start, goal_state = space.allocState(), space.allocState()
    for i, (a, b) in enumerate(zip([0.1, 0.1, 0.0, 0.0], [0.9, 0.9, 0.0, 0.0], strict=True)):
        start[i], goal_state[i] = a, b
    goal = ob.GoalState(si)
    goal.setState(goal_state)
    goal.setThreshold(0.1)
    ss.setStartState(start)
    ss.setGoal(goal)
    ss._keep = [propagate, start, goal_state, goal, space]
    return ss, goal


def test_a_propagation_that_contradicts_the_extrapolation_turns_it_off():
    """Quadratic near the start, not beyond x = 0.7: the first sets pass the check, the first chosen
    point beyond contradicts it (a miss), later sets are propagated, and the tree's invariants hold."""
    ss, goal = _mud_integrator()
    si = ss.getSpaceInformation()
    planner = _solve(ss, 3000)
    st = planner.progress()
    assert st["extrapolated points"] > 0 and st["extrapolation misses"] >= 1
    assert planner._extrapolate is False
    _edges_repropagate(si, planner, read_double_integrator)
    _accounted(planner)
    assert np.all(planner.X.view[:, 0] <= 1.0) and np.all(np.isfinite(planner.X.view))
    if ss.haveSolutionPath():
        check_path(si, goal, ss.getSolutionPath(), read_double_integrator, exact_in_goal=ss.haveExactSolutionPath())


def test_the_extrapolation_is_the_quadratic_through_three_states_angles_the_short_way():
    """x_j = x + j d1 + j (j - 1) / 2 (d2 - d1), differences and results of angle coordinates wrapped."""
    ss, _ = hand_acrobot()
    planner = _solve(ss, 1)
    K = planner.reach_steps
    x = np.array([3.0, 0.0, 0.0, 0.0])
    v, a = np.array([0.2, -0.1, 0.0, 0.5]), np.array([0.05, 0.0, 0.0, -0.1])
    path = [x + j * v + 0.5 * j * j * a for j in range(1, K + 1)]
    wrapped = [np.concatenate((np.remainder(p[:2] + math.pi, 2 * math.pi) - math.pi, p[2:])) for p in path]
    pred = planner._extrapolate_from(x, wrapped[0][None], wrapped[1][None])
    assert pred.shape == (K - 2, 1, 4)
    for j in range(3, K + 1):
        np.testing.assert_allclose(pred[j - 3, 0], wrapped[j - 1], rtol=0, atol=1e-12)
        assert np.all(pred[j - 3, 0, :2] >= -math.pi) and np.all(pred[j - 3, 0, :2] < math.pi)


def test_option_is_validated():
    with pytest.raises(InvalidValueError, match="extrapolate_sets"):
        RGRRTOptions(extrapolate_sets=1)


def test_a_realized_point_that_leaves_the_valid_states_early_makes_no_edge_below_the_shortest_control():
    """A user's double integrator whose velocity bound the extrapolated points meet exactly (the propagated ones
    pass it by rounding), durations 20 to 100 steps, sets of 4 x 6 steps: where the real motion leaves the valid
    states before step 20 the point makes no node (counter ``short realizations``), so every edge of the tree
    lasts at least the setup's shortest control (before: an exact path with a 19-step edge)."""
    ss, space, _ = real_vector_setup([(-5.0, 5.0), (-5.0, 5.0), (-2.0, 2.0), (-2.0, 2.0)], 2)
    si = ss.getSpaceInformation()

    def propagate(start, control, duration, result):
        for i in range(2):
            result[i] = start[i] + start[2 + i] * duration + 0.5 * control[i] * duration * duration
            result[2 + i] = start[2 + i] + control[i] * duration

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda state: si.satisfiesBounds(state))
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(20, 100)
    start, goal = space.allocState(), space.allocState()
    for i, (a, b) in enumerate(zip([-3, -3, 0, 0], [3, 3, 0, 0], strict=True)):
        start[i], goal[i] = float(a), float(b)
    ss.setStartAndGoalStates(start, goal, 0.5)
    planner = RGRRT(si, RGRRTOptions(seed=1, reachable_steps=4, max_extension_steps=6))
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(check_budget(4000))
    assert planner.last_error is None
    assert planner.stats["extrapolation misses"] >= 1 and planner.stats["short realizations"] >= 1
    steps = planner.steps.view[planner.parent.view >= 0]
    assert steps.size and int(steps.min()) >= 20
    _edges_repropagate(si, planner, lambda s: np.array([s[i] for i in range(4)]))
