"""Goals as OMPL users write them: TS-RRT and BoundingRRT on plain ``ob.GoalRegion`` subclasses.

* TS-RRT's goal bias takes its task-space point from one documented source: the option
  ``goal_point``, a ``TaskRegionGoal``/``TaskSpaceGoal`` on the planner's task space, or the samples
  of a sampleable goal projected by the task space; with none it warns once in OMPL's log that
  the goal bias is off, and counts no goal sample;
* ``TaskSpaceGoal`` needs only the task space and a point, and measures ``||h(x) - y*||``;
* ``ss.setGoal(new)`` after a solve re-measures the tree (TS-RRT and BoundingRRT): no node is
  reported in the goal unless it is in the goal that is set, and every node's goal distance is
  the new goal's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget
from control_setups import EndEffectorDisc, arm_fk, check_path, real_vector_setup, three_link_arm
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planners import TSRRT, BoundingRRT, BoundingRRTOptions, TSRRTOptions
from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.spaces.task_goal import TaskSpaceGoal
from ompl_taskspace.spaces.task_space import FunctionTaskSpace

BUDGET = 40_000


fk = arm_fk


def PlainDisc(si, point, radius):  # noqa: N802 (reads as the goal class it makes)
    """A user's own goal: the end effector within ``radius`` of ``point``; nothing the planner could read."""
    return EndEffectorDisc(si, arm_fk, point, radius)


def arm_setup():
    """A 3-link arm built with plain OMPL (joint velocities in [-1, 1], 0.1 s steps, a disc obstacle)."""
    return three_link_arm()


def read3(state):
    return np.array([state[i] for i in range(3)])


def solve(ss, planner, budget=BUDGET):
    ss.setPlanner(planner)
    status = ss.solve(check_budget(budget))
    assert planner.last_error is None, planner.last_error
    return status


# ---------------------------------------------------------------------------- goal-point sources
def test_plain_goal_region_warns_once_that_the_goal_bias_is_off(capfd):
    ss, si, task = arm_setup()
    goal = PlainDisc(si, [-0.3, 0.6], 0.05)
    ss.setGoal(goal)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3))
    solve(ss, planner, 3000)
    solve(ss, planner, 3000)  # the same goal: no second warning
    err = capfd.readouterr().err
    assert err.count("TSRRT: the goal bias is off") == 1, err
    assert "goal_point" in err
    assert planner.goal_point_source == "none"
    assert planner.stats["goal samples"] == 0
    ss.setGoal(PlainDisc(si, [-0.3, 0.6], 0.05))  # a new goal without a point: said again
    solve(ss, planner, 100)
    assert capfd.readouterr().err.count("the goal bias is off") == 1


def test_visibility_without_a_hook_is_said_at_setup(capfd):
    ss, si, task = arm_setup()
    ss.setGoal(PlainDisc(si, [-0.3, 0.6], 0.05))
    plain = TSRRT(si, task, None, TSRRTOptions(seed=3, goal_point=(-0.3, 0.6)))
    solve(ss, plain, 300)
    assert "task_visible" not in capfd.readouterr().err
    tree = plain.X.view.copy()
    ss.clear()
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3, goal_point=(-0.3, 0.6), goal_visibility=True))
    solve(ss, planner, 300)
    err = capfd.readouterr().err
    assert err.count("TSRRT: task_visibility/goal_visibility is on but the planner has no task_visible hook") == 1, err
    assert tree.shape[0] > 1 and np.array_equal(planner.X.view, tree)  # and nothing else changes


def test_goal_point_option_biases_toward_the_point_with_a_plain_goal(capfd):
    ss, si, task = arm_setup()
    goal = PlainDisc(si, [-0.3, 0.6], 0.05)
    ss.setGoal(goal)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3, goal_point=(-0.3, 0.6)))
    solve(ss, planner)
    assert planner.goal_point_source == "option"
    assert planner.stats["goal samples"] > 0
    assert ss.haveExactSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read3)
    assert "goal bias is off" not in capfd.readouterr().err


def test_task_space_goal_needs_only_the_task_space_and_a_point():
    ss, si, task = arm_setup()
    goal = TaskSpaceGoal(si, task, [-0.3, 0.6], 0.05)
    rng = np.random.default_rng(0)
    state = si.allocState()
    buf = Buffer(si.getStateSpace())
    for _ in range(20):  # its distance is ||h(x) - y*||, read through OMPL's state
        x = rng.uniform(-math.pi, math.pi, 3)
        buf.write(x, state)
        assert goal.distanceGoal(state) == pytest.approx(np.linalg.norm(fk(x) - [-0.3, 0.6]), abs=1e-12)
    ss.setGoal(goal)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3))
    solve(ss, planner)
    assert planner.goal_point_source == "goal region"
    assert planner.stats["goal samples"] > 0
    assert ss.haveExactSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read3)
    with pytest.raises(InvalidValueError, match="task-space values"):
        TaskSpaceGoal(si, task, [0.1, 0.2, 0.3], 0.05)


def test_a_task_space_goal_on_another_task_space_is_not_read_as_the_planners(capfd):
    ss, si, task = arm_setup()
    other = FunctionTaskSpace(lambda x: fk(x)[::-1], [-1.0, -1.0], [1.0, 1.0], n_q=3, name="swapped")
    ss.setGoal(TaskSpaceGoal(si, other, [0.6, -0.3], 0.05))
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3))
    solve(ss, planner, 200)
    assert planner.goal_point_source == "none"
    assert "another task space" in capfd.readouterr().err


class SampledDisc(ob.GoalSampleableRegion):
    """A sampleable user goal: states whose end effector lies near ``point`` (IK by rejection, offline)."""

    def __init__(self, si, point, radius, seed=0):
        super().__init__(si)
        self._p = np.asarray(point, dtype=float)
        self._buf = Buffer(si.getStateSpace())
        rng = np.random.default_rng(seed)
        xs = rng.uniform(-math.pi, math.pi, (20000, 3))
        ys = np.array([fk(x) for x in xs])
        self.postures = xs[np.linalg.norm(ys - self._p, axis=1) < radius]
        self._k = 0
        self.setThreshold(radius)

    def distanceGoal(self, state):  # noqa: N802 (OMPL's name)
        return float(np.linalg.norm(fk(self._buf.read(state)) - self._p))

    def sampleGoal(self, state):  # noqa: N802 (OMPL's name)
        self._buf.write(self.postures[self._k % len(self.postures)], state)
        self._k += 1

    def maxSampleCount(self):  # noqa: N802 (OMPL's name)
        return len(self.postures)


def test_a_sampleable_goal_gives_its_samples_projected_by_the_task_space():
    ss, si, task = arm_setup()
    goal = SampledDisc(si, [-0.3, 0.6], 0.05)
    assert len(goal.postures) > 0
    ss.setGoal(goal)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3))
    solve(ss, planner)
    assert planner.goal_point_source == "goal samples"
    assert planner.stats["goal samples"] > 0
    # each goal sample of the task-space bias and of the configuration-space steps' bias is one sampleGoal
    assert goal._k == planner.stats["goal samples"] + planner.stats["configuration-space goal samples"]
    assert ss.haveExactSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read3)


def test_a_goal_state_biases_the_configuration_space_steps():
    """An ``ob.GoalState`` of the 3-link arm (joint-space threshold 0.1): the task-space bias has its hand, and
    the configuration-space steps (most of a 3-link arm's iterations) go to the goal state with probability
    goal_bias, as control::RRT's do, so the joint-space ball is reached (before: 20 s, 0.138 left)."""
    ss, si, task = arm_setup()
    space = si.getStateSpace()
    target = space.allocState()
    for i, v in enumerate([0.6, 0.3, 0.2]):
        target[i] = v
    goal = ob.GoalState(si)
    goal.setState(target)
    goal.setThreshold(0.1)
    ss.setGoal(goal)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=1))
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(check_budget(4000))
    assert planner.last_error is None
    assert planner.stats["configuration-space goal samples"] > 0
    assert ss.haveExactSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read3)


def test_goal_point_validation():
    ss, si, task = arm_setup()
    with pytest.raises(InvalidValueError, match="goal_point"):
        TSRRTOptions(goal_point=(0.1, math.nan))
    with pytest.raises(InvalidValueError, match="goal_point"):
        TSRRTOptions(goal_point="near")
    with pytest.raises(PlannerError, match="goal_point has 3 values"):
        TSRRT(si, task, None, TSRRTOptions(goal_point=(0.1, 0.2, 0.3)))
    assert TSRRTOptions(goal_point=[1, 2]).goal_point == (1.0, 2.0)


# ---------------------------------------------------------------------------- setGoal after a solve
def test_tsrrt_setgoal_after_a_solve_remeasures_the_tree():
    ss, si, task = arm_setup()
    first = TaskSpaceGoal(si, task, [-0.3, 0.6], 0.05)
    ss.setGoal(first)
    planner = TSRRT(si, task, None, TSRRTOptions(seed=3))
    solve(ss, planner)
    assert ss.haveExactSolutionPath()
    second = PlainDisc(si, [0.9, -0.3], 0.05)  # far from the first: the old goal node is not in it
    ss.setGoal(second)
    status = solve(ss, planner, 50)
    buf = Buffer(si.getStateSpace())
    state = si.allocState()
    for i, x in enumerate(planner.tree_states()):  # every node measured against the goal that is set
        buf.write(x, state)
        assert planner.goal_dist[i] == pytest.approx(second.distanceGoal(state), abs=1e-12)
    path = ss.getProblemDefinition().getSolutionPath()
    end = path.getState(path.getStateCount() - 1)
    exact = status == ob.PlannerStatus.EXACT_SOLUTION
    assert exact == (second.distanceGoal(end) <= 0.05)


def point_setup():
    """A kinematic point in the unit square (velocities in [-1, 1], 0.1 s steps), built with plain OMPL."""
    ss, space, cspace = real_vector_setup([(0.0, 1.0), (0.0, 1.0)], 2)
    sbuf, rbuf, cbuf = Buffer(space), Buffer(space), Buffer(cspace)

    def propagate(start, control, duration, result):
        rbuf.write(sbuf.read(start) + duration * cbuf.read(control), result)

    si = ss.getSpaceInformation()
    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda state: si.satisfiesBounds(state))
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 1)
    start = space.allocState()
    sbuf.write(np.array([0.1, 0.1]), start)
    ss.setStartState(start)
    ss._keep = [propagate, start, space, cspace]
    return ss, si


def state_goal(si, x, threshold, keep):
    goal = ob.GoalState(si)
    state = si.allocState()
    Buffer(si.getStateSpace()).write(np.asarray(x, dtype=float), state)
    goal.setState(state)
    goal.setThreshold(threshold)
    keep += [goal, state]
    return goal


def test_bounding_rrt_setgoal_after_a_solve_remeasures_the_tree():
    ss, si = point_setup()
    task = FunctionTaskSpace(lambda x: x[:2], [0.0, 0.0], [1.0, 1.0], n_q=2, name="xy")
    first = state_goal(si, [0.3, 0.3], 0.1, ss._keep)
    ss.setGoal(first)
    planner = BoundingRRT(si, task, [0.3, 0.3], [0.3, 0.3], BoundingRRTOptions(seed=2))
    solve(ss, planner)
    assert ss.haveExactSolutionPath()
    check_path(si, first, ss.getSolutionPath(), lambda s: np.array([s[0], s[1]]))
    far = state_goal(si, [0.9, 0.9], 0.02, ss._keep)
    ss.setGoal(far)
    status = solve(ss, planner, 20)
    state = si.allocState()
    buf = Buffer(si.getStateSpace())
    for i, x in enumerate(planner.tree_states()):
        buf.write(x, state)
        assert planner.goal_dist[i] == pytest.approx(far.distanceGoal(state), abs=1e-12)
    path = ss.getProblemDefinition().getSolutionPath()
    end = path.getState(path.getStateCount() - 1)
    assert (status == ob.PlannerStatus.EXACT_SOLUTION) == (far.distanceGoal(end) <= 0.02)
    assert status != ob.PlannerStatus.EXACT_SOLUTION  # 20 checks cannot cross the square
