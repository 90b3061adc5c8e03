"""A goal object changed in place between two solves (``GoalState.setState``): TS-RRT and RG-RRT measure their
trees against the goal as it is at each solve, so the second solve claims no exact solution that is not in the
goal (before, they re-measured only for a new goal object and claimed the old goal's node)."""

from __future__ import annotations

import numpy as np
from conftest import check_budget
from ompl import base as ob

from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer


def _moved_goal_run(problem_name: str, params: dict, planner_name: str, planner_params: dict, budget: int) -> None:
    setup = make_setup(make_problem(problem_name, params))
    si = setup.getSpaceInformation()
    space = si.getStateSpace()
    buf = Buffer(space)
    planner = make_planner(planner_name, setup, planner_params)
    setup.setPlanner(planner)
    setup.solve(check_budget(budget))
    assert planner.last_error is None
    # a goal around a node of the grown tree: the first solve ends there at once
    target = planner.X[planner.tree_size - 1].copy()
    goal, near, far = ob.GoalState(si), space.allocState(), space.allocState()
    buf.write(target, near)
    far_x = target.copy()
    far_x[0] = -target[0] if abs(target[0]) > 0.5 else target[0] + 1.0
    buf.write(far_x, far)
    goal.setState(near)
    goal.setThreshold(1e-6)
    setup.setGoal(goal)
    setup.solve(check_budget(1))
    assert setup.haveExactSolutionPath()
    goal.setState(far)  # the same goal object, moved
    setup.getProblemDefinition().clearSolutionPaths()
    setup.solve(check_budget(1))
    state = space.allocState()
    expected = []
    for x in planner.X.view:
        buf.write(x, state)
        expected.append(goal.distanceGoal(state))
    np.testing.assert_allclose(planner.goal_dist.view, expected, rtol=0, atol=1e-12)
    if setup.haveExactSolutionPath():
        path = setup.getSolutionPath()
        assert goal.isSatisfied(path.getState(path.getStateCount() - 1))
    else:
        assert min(expected) > goal.getThreshold()


def test_tsrrt_measures_a_goal_moved_in_place():
    _moved_goal_run("arm", {"n_links": "3"}, "tsrrt", {"seed": "1"}, 200)


def test_rgrrt_measures_a_goal_moved_in_place():
    _moved_goal_run("pendulum", {"torque_limit": "3"}, "rgrrt", {"seed": "1"}, 200)
