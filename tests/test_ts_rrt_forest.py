"""TS-RRT's trees grown in turn (``trees``, issue 33, round 10), by invariants with fixed seeds and call budgets.

* the option is validated, 1 by default (TSRRT's own and every problem's but the constricted one's, 2), and reaches the planner through the
  registry; with one tree nothing of the forest is made;
* with ``k`` trees every tree grows from the start states, iteration ``i`` grows tree ``i mod k``, every edge of
  every tree re-propagates through OMPL to a valid state, and the same seed grows the same forest;
* the solve ends at the first tree in the goal, which becomes the planner's :attr:`tree`, and the solution path
  re-propagates into the goal; unsolved, the tree nearest the goal is the planner's and gives the approximate
  solution;
* ``setGoal`` between solves re-measures every tree; ``clear`` leaves one tree;
* KinodynamicTSRRT, whose search nodes are indexed beside the tree, refuses ``trees > 1`` with a clear error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import check_budget, passive_arm_settings, solve_tsrrt, tsrrt_planner

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.spaces.task_goal import TaskSpaceGoal


@pytest.fixture(scope="module")
def constricted10():
    problem = make_problem("constricted", {"n_links": "10"})
    return problem, make_setup(problem)


def _assert_tree_replays(setup, planner, tree) -> None:
    """Every edge of ``tree`` re-propagates through OMPL to its stored state, and every state is valid."""
    si = setup.getSpaceInformation()
    a, b, u = si.getStateSpace().allocState(), si.getStateSpace().allocState(), si.getControlSpace().allocControl()
    sysm = planner.system
    X, parent = tree.X.view, tree.parent.view
    for k in range(len(tree)):
        if parent[k] < 0:
            continue
        sysm.write(X[parent[k]], a)
        sysm.write_control(tree.U[k], u)
        si.propagate(a, u, int(tree.steps[k]), b)
        np.testing.assert_allclose(sysm.read(b), X[k], rtol=0, atol=1e-12)
        assert si.isValid(b)


def test_the_option_is_validated_and_one_tree_by_default(constricted10):
    for bad in (0, -1, True, 2.5, "2"):
        with pytest.raises(InvalidValueError, match="trees"):
            TSRRTOptions(trees=bad)  # type: ignore[arg-type]
    assert TSRRTOptions().trees == 1
    _, setup = constricted10
    assert tsrrt_planner(setup, {"seed": "1"}).options.trees == 2  # the constricted problem's default
    assert tsrrt_planner(setup, {"seed": "1", "trees": "3"}).options.trees == 3
    corridor = make_setup(make_problem("corridor", {"n_links": "10"}))
    assert tsrrt_planner(corridor, {"seed": "1"}).options.trees == 1
    one = solve_tsrrt(setup, {"seed": "2", "trees": "1"}, 300)
    assert one._forest == [] and one.forest == [one.tree]


def test_the_trees_grow_in_turn_from_the_start_and_replay(constricted10):
    problem, setup = constricted10
    planner = solve_tsrrt(setup, {"seed": "1", "trees": "2"}, 400)  # unsolved at 400 checks
    forest = planner.forest
    assert len(forest) == 2 and planner.tree in forest
    assert forest[0] is not forest[1]
    for tree in forest:
        assert len(tree) > 10  # both grew
        roots = np.flatnonzero(tree.parent.view < 0)
        assert roots.tolist() == [0]
        np.testing.assert_array_equal(tree.X[0][: problem.robot.chain.n_links], 0.0)  # OMPL's straight start
        _assert_tree_replays(setup, planner, tree)
    again = solve_tsrrt(setup, {"seed": "1", "trees": "2"}, 400)
    for a, b in zip(forest, again.forest, strict=True):
        np.testing.assert_array_equal(a.X.view, b.X.view)
        np.testing.assert_array_equal(a.parent.view, b.parent.view)


def test_an_unsolved_forest_answers_with_the_tree_nearest_the_goal(constricted10):
    _, setup = constricted10
    planner = solve_tsrrt(setup, {"seed": "1", "trees": "3"}, 200)
    assert not setup.haveExactSolutionPath()
    nearest = [float(t.goal_dist[t.nearest_to_goal()]) for t in planner.forest if t.nearest_to_goal() >= 0]
    assert float(planner.goal_dist[planner.tree.nearest_to_goal()]) == min(nearest)
    assert setup.getProblemDefinition().getSolutionDifference() == pytest.approx(min(nearest))


def test_the_first_tree_in_the_goal_ends_the_solve_with_a_path_into_it(constricted10):
    problem, setup = constricted10
    planner = solve_tsrrt(setup, {"seed": "1", "trees": "2"}, 3000)  # development seed 1: solved in 1210 checks
    assert setup.haveExactSolutionPath()
    si = setup.getSpaceInformation()
    path = setup.getSolutionPath()
    buf = Buffer(si.getStateSpace())
    end = path.getState(path.getStateCount() - 1)
    assert setup.getProblemDefinition().getGoal().isSatisfied(end)
    first = buf.read(path.getState(0))
    np.testing.assert_array_equal(first, planner.X[0])
    # the path is the planner's tree's, and every tree replays
    hits = np.flatnonzero(planner.goal_dist.view <= setup.getProblemDefinition().getGoal().getThreshold())
    assert hits.size >= 1
    for tree in planner.forest:
        _assert_tree_replays(setup, planner, tree)


def test_set_goal_between_solves_remeasures_every_tree(constricted10):
    _, setup = constricted10
    planner = solve_tsrrt(setup, {"seed": "3", "trees": "2"}, 300)
    si = setup.getSpaceInformation()
    original = setup.getProblemDefinition().getGoal()
    point = np.array([0.3, -0.4])
    goal = TaskSpaceGoal(si, planner.task_space, point, 0.001)
    setup.setGoal(goal)
    setup.solve(check_budget(1))
    state = si.getStateSpace().allocState()
    buf = Buffer(si.getStateSpace())
    for tree in planner.forest:
        expected = []
        for x in tree.X.view:
            buf.write(x, state)
            expected.append(goal.distanceGoal(state))
        np.testing.assert_allclose(tree.goal_dist.view, expected, rtol=0, atol=1e-12)
    setup.clear()
    assert planner._forest == [] and planner.forest == [planner.tree]
    setup.setGoal(original)


def test_the_kinodynamic_planner_refuses_more_than_one_tree():
    setup = make_setup(make_problem("passive-arm", passive_arm_settings(goal_radius=2.4, task_space="com_hip")))
    planner = make_planner("tsrrt_pfl", setup, {"seed": 1})
    planner.options = dataclasses.replace(planner.options, trees=2)
    setup.setPlanner(planner)
    planner.setProblemDefinition(setup.getProblemDefinition())
    with pytest.raises(PlannerError, match="trees = 2 is not supported by KinodynamicTSRRT"):
        planner.setup()
