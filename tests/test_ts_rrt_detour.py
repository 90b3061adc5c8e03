"""TS-RRT's detours after failed extensions (issue 33, round 4), tested by invariants with fixed seeds and call budgets.

* the option is validated, and off by default (no detour, no random draw for one);
* a detour starts at the node whose extension failed, toward a task point one task step away, and
  never follows the leader nor makes a detour of its own (the recursion stops at one level);
* the tree grown with detours in OMPL's corridor is valid, every edge re-propagates through OMPL
  to its stored state, and the same seed grows the same tree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget, solve_tsrrt, tsrrt_planner

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def corridor20():
    problem = make_problem("corridor", {"n_links": "20"})
    return problem, make_setup(problem)


def test_detour_fraction_is_validated():
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(InvalidValueError, match="detour_fraction"):
            TSRRTOptions(detour_fraction=bad)
    assert TSRRTOptions().detour_fraction == 0.0


def test_detours_are_off_by_default(corridor20):
    _, setup = corridor20
    planner = solve_tsrrt(setup, {"seed": 2}, 300)
    stats = planner.progress()
    assert stats["detours"] == 0 and stats["blocked commands"] > 0 and stats["posture moves"] > 0


def test_a_detour_leaves_the_failed_node_one_task_step_away_and_does_not_recurse(corridor20):
    _, setup = corridor20
    planner = tsrrt_planner(setup, {"seed": 2, "detour_fraction": "1", "follow_fraction": "1", "goal_bias": "0.3"})
    extend = type(planner)._extend
    calls = []  # (depth, node, its task value, target, goal sampled during the call)

    def recorder(i_near, y_rand, ptc):
        calls.append(
            (planner._detouring, i_near, planner.nn.points[i_near].copy(), y_rand.copy(), planner._goal_sampled)
        )
        return extend(planner, i_near, y_rand, ptc)

    planner._extend = recorder  # the planner's own calls, from solve and from its detours
    setup.solve(check_budget(400))
    assert planner.last_error is None
    detours = [c for c in calls if c[0]]
    stats = planner.progress()
    assert len(detours) == stats["detours"] > 0
    step = planner.options.task_step
    for _, _node, y, target, goal_sampled in detours:
        assert float(np.linalg.norm(target - y)) == pytest.approx(step, rel=1e-12)
        assert not goal_sampled  # a detour's target is no goal sample: it never follows the leader
    # each detour is called from an extension that failed at the node the sample chose (its i_near)
    tops = [c[1] for c in calls if not c[0]]
    for k, c in enumerate(calls):
        if c[0]:
            assert not calls[k - 1][0] and calls[k - 1][1] == c[1], "a detour starts where its extension failed"
    assert len(tops) == stats["iterations"] - stats["configuration-space samples"] - stats["rejected samples"]
    # a failed detour makes a posture move, not another detour
    assert stats["posture moves"] > 0


def test_detours_grow_a_valid_tree_that_re_propagates_and_repeats(corridor20):
    _, setup = corridor20
    si = setup.getSpaceInformation()
    space, cspace = si.getStateSpace(), si.getControlSpace()
    a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
    trees = []
    for _ in range(2):
        planner = solve_tsrrt(setup, {"seed": 4, "detour_fraction": "0.5", "follow_fraction": "1"}, 300)
        assert planner.stats["detours"] > 0 and planner.tree_size > 20
        sysm = planner.system
        X, parent = planner.X.view, planner.parent.view
        for i in range(1, planner.tree_size):
            assert sysm.is_valid(X[i])
            sysm.write(X[parent[i]], a)
            sysm.write_control(planner.U[i], u)
            si.propagate(a, u, int(planner.steps[i]), b)
            np.testing.assert_allclose(sysm.read(b), X[i], rtol=0, atol=1e-12)
            assert si.isValid(b)
        trees.append((X.copy(), parent.copy(), planner.U.view.copy()))
    for x, y in zip(trees[0], trees[1], strict=True):
        np.testing.assert_array_equal(x, y)
