"""TS-RRT's restarts (issue 33, round 8), tested by properties and invariants with fixed seeds and call budgets.

* the option is validated, off in TSRRT's own defaults and on in the corridor's (500), and reaches the planner
  through the registry;
* the stall rule: no progress for ``max(restart_patience * 2^k, t)`` iterations, ``t`` the iterations the tree
  took to its last progress, ``k`` the restarts made;
* a restart grows a new tree from the start state: one root, the start; every edge re-propagates through OMPL
  and every state is valid; the path kept from the trees set aside re-propagates as well, and the approximate
  solution is the nearer of it and the last tree's; the same seed gives the same trees;
* on OMPL's corridor at N = 50, development seed 22 (the corridor's defaults leave it 0.2195 m from the goal
  after 8000 checks), restarts solve it within 2000 checks, the planner without them does not.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_tree_replays, solve_tsrrt, tsrrt_planner

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def corridor20():
    problem = make_problem("corridor", {"n_links": "20"})
    return problem, make_setup(problem)


@pytest.fixture(scope="module")
def corridor50():
    problem = make_problem("corridor", {"n_links": "50"})
    return problem, make_setup(problem)


def test_restart_option_is_validated_and_off_by_default(corridor20):
    for bad in (-1, True, 1.5, "3"):
        with pytest.raises(InvalidValueError, match="restart_patience"):
            TSRRTOptions(restart_patience=bad)  # type: ignore[arg-type]
    assert TSRRTOptions().restart_patience == 0
    setup = make_setup(make_problem("constricted", {"n_links": "20"}))  # TSRRT's own default: off
    planner = solve_tsrrt(setup, {"seed": "2"}, 100)
    assert planner.options.restart_patience == 0 and planner.stats["restarts"] == 0
    _, setup = corridor20  # the corridor's default (problems/planar_manipulator.py)
    assert tsrrt_planner(setup, {"seed": "2"}).options.restart_patience == 500
    planner = tsrrt_planner(setup, {"seed": "2", "restart_patience": "300"})
    assert planner.options.restart_patience == 300


def test_the_stall_rule(corridor20):
    _, setup = corridor20
    planner = solve_tsrrt(setup, {"seed": "1", "restart_patience": "50"}, 1)
    planner._tree_start, planner._progress_at, planner.stats["restarts"] = 0, 100, 0
    for iterations, stalled in ((200, False), (201, True)):  # t = 100 > 50: 100 iterations more
        planner.stats["iterations"] = iterations
        assert planner._stalled() is stalled
    planner._progress_at = 10
    for iterations, stalled in ((60, False), (61, True)):  # t = 10 < 50: the patience
        planner.stats["iterations"] = iterations
        assert planner._stalled() is stalled
    planner.stats["restarts"] = 2  # the patience doubled twice: 200
    for iterations, stalled in ((210, False), (211, True)):
        planner.stats["iterations"] = iterations
        assert planner._stalled() is stalled


def test_a_restart_grows_a_new_tree_from_the_start(corridor50):
    problem, setup = corridor50
    si = setup.getSpaceInformation()
    planner = solve_tsrrt(setup, {"seed": "1", "restart_patience": "20"}, 1000)
    assert planner.stats["restarts"] >= 1 and not setup.haveExactSolutionPath()
    roots = np.flatnonzero(planner.parent.view < 0)
    assert roots.tolist() == [0]
    np.testing.assert_array_equal(planner.X[0][: problem.robot.chain.n_links], 0.0)  # OMPL's straight start
    assert_tree_replays(setup, planner)
    # the path kept from the trees set aside: from the start, every edge re-propagating to a valid state
    kept, states, controls, steps = planner._set_aside
    sysm = planner.system
    space, cspace = si.getStateSpace(), si.getControlSpace()
    a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
    np.testing.assert_array_equal(states[0], planner.X[0])
    for k, (control, n_steps) in enumerate(zip(controls, steps, strict=True)):
        sysm.write(states[k], a)
        sysm.write_control(control, u)
        si.propagate(a, u, int(n_steps), b)
        np.testing.assert_allclose(sysm.read(b), states[k + 1], rtol=0, atol=1e-12)
        assert si.isValid(b)
    assert kept == pytest.approx(float(planner._dist(states[-1], planner._memo_task.project(states[-1]))))
    # the approximate solution: the nearer of the kept path and the last tree's nearest node
    ours = float(planner.goal_dist[planner.tree.nearest_to_goal()])
    difference = setup.getProblemDefinition().getSolutionDifference()
    assert difference == pytest.approx(min(kept, ours), abs=1e-12)
    # the same seed: the same trees
    restarts, X = planner.stats["restarts"], planner.X.view.copy()
    again = solve_tsrrt(setup, {"seed": "1", "restart_patience": "20"}, 1000)
    assert again.stats["restarts"] == restarts
    np.testing.assert_array_equal(again.X.view, X)
    assert again._set_aside[0] == kept
    planner.clear()  # the restarts (and the patience's doublings) start again from none
    assert planner.stats["restarts"] == 0 and planner._set_aside is None


def test_restarts_solve_a_corridor_run_whose_tree_turned_back_the_wrong_way(corridor50):
    _, setup = corridor50
    without = solve_tsrrt(setup, {"seed": "22", "restart_patience": "0"}, 2000)
    assert not setup.haveExactSolutionPath() and without.stats["restarts"] == 0
    planner = solve_tsrrt(setup, {"seed": "22", "restart_patience": "500"}, 2000)
    assert setup.haveExactSolutionPath() and planner.stats["restarts"] >= 1
    assert_tree_replays(setup, planner)
