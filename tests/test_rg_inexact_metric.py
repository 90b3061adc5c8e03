"""A state space whose OMPL distance is not the norm of its parts (a Dubins car): RG-RRT says so and judges the
goal by OMPL's distance, not by the numpy screen of the space it extends (which dismissed goal states before)."""

from __future__ import annotations

import math

from ompl import base as ob
from ompl import control as oc

from ompl_taskspace.planners import RGRRT, RGRRTOptions
from ompl_taskspace.planners.tree import StateMetric


def _dubins_setup():
    space = ob.DubinsStateSpace(1.0)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-5)
    bounds.setHigh(5)
    space.setBounds(bounds)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, 0.2)
    cb.setHigh(0, 1.0)
    cb.setLow(1, -1.0)
    cb.setHigh(1, 1.0)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()

    def propagate(start, control, duration, result):  # a unicycle's exact arc, turning rate v * w
        x, y, th = start.getX(), start.getY(), start.getYaw()
        v, w = control[0], control[1]
        th2 = th + v * w * duration
        if abs(w) < 1e-12:
            x, y = x + v * duration * math.cos(th), y + v * duration * math.sin(th)
        else:
            x, y = x + (math.sin(th2) - math.sin(th)) / w, y - (math.cos(th2) - math.cos(th)) / w
        result.setX(x)
        result.setY(y)
        result.setYaw(math.remainder(th2, 2 * math.pi))

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda s: si.satisfiesBounds(s))
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 10)
    start, goal = space.allocState(), space.allocState()
    start.setX(0.0)
    start.setY(0.0)
    start.setYaw(0.0)
    goal.setX(math.sin(1.0))  # the end of a unit-radius left arc of 1 rad
    goal.setY(1.0 - math.cos(1.0))
    goal.setYaw(1.0)
    ss.setStartAndGoalStates(start, goal, 0.45)
    return ss, space, start, goal


def test_the_metric_says_when_it_is_not_the_spaces_distance():
    assert StateMetric(ob.SE2StateSpace()).exact
    dubins = StateMetric(ob.DubinsStateSpace(1.0))
    assert not dubins.exact and "DubinsStateSpace" in dubins.inexact
    assert not StateMetric(ob.ReedsSheppStateSpace(1.0)).exact


def test_a_dubins_goal_state_is_judged_by_ompls_distance(caplog):
    ss, space, start, goal = _dubins_setup()
    si = ss.getSpaceInformation()
    # the start's reachable point after 6 steps of (1, 1) is in the goal by OMPL's (Dubins) distance, not by SE2's
    c = si.allocControl()
    c[0], c[1] = 1.0, 1.0
    r = space.allocState()
    si.propagate(start, c, 6, r)
    assert ss.getProblemDefinition().getGoal().isSatisfied(r)
    planner = RGRRT(si, RGRRTOptions(seed=1, reachable_steps=6))
    ss.setPlanner(planner)
    ss.solve(0.0)  # the start and its reachable set only
    assert planner.last_error is None
    assert ss.haveExactSolutionPath()
    path = ss.getSolutionPath()
    assert ss.getProblemDefinition().getGoal().isSatisfied(path.getState(path.getStateCount() - 1))
    assert any("is not the norm of its parts" in r.getMessage() for r in caplog.records)
