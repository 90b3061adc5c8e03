"""RG-RRT's lazy validity checks (``lazy_validity``): an extrapolated set's states inside the bounds are
checked only when a sample chooses one; every decision, and so every tree, is the one of checking them
when the set is built, with fewer checks; where nothing is extrapolated nothing changes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import check_budget
from control_setups import double_integrator, read_double_integrator
from test_rg_extrapolation import _accounted, _edges_repropagate

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import RGRRT, RGRRTOptions

SEED = 7


def _solve(ss, budget, seed=SEED, **options):
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=seed, **options))
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(check_budget(budget))
    return planner


def _same_tree(a, b):
    assert a.tree_size == b.tree_size > 1
    for x, y in ((a.X, b.X), (a.parent, b.parent), (a.U, b.U), (a.steps, b.steps), (a.goal_dist, b.goal_dist)):
        np.testing.assert_array_equal(x.view, y.view)


def _states_valid(si, planner, read):
    state = si.allocState()
    for x in planner.X.view:
        for i, v in enumerate(x):
            state[i] = float(v)
        assert si.isValid(state), x
        np.testing.assert_array_equal(read(state), x)


@pytest.mark.parametrize("seed", [7, 8])
def test_lazy_checks_grow_the_same_tree_with_fewer_checks_on_a_hand_built_double_integrator(seed):
    """A user's double integrator (plain OMPL, a disc obstacle inside the bounds): with lazy checks the
    chosen points that the disc makes invalid are dropped and their samples decided again, and the tree
    is the eager tree, node for node, with fewer validity checks; every edge re-propagates bit for bit,
    every tree state is valid, and the same seed gives the same tree."""
    ss, _ = double_integrator()
    eager = _solve(ss, 3000, seed)
    ss2, _ = double_integrator()
    si = ss2.getSpaceInformation()
    lazy = _solve(ss2, 3000, seed, lazy_validity=True)
    assert lazy._extrapolate is True
    _same_tree(eager, lazy)
    se, sl = eager.progress(), lazy.progress()
    assert sl["point checks"] > 0 and sl["invalid chosen points"] > 0  # the drop and the decision again ran
    assert se["point checks"] == se["invalid chosen points"] == 0
    assert sl["collision checks"] < se["collision checks"]
    assert sl["chosen points"] == se["chosen points"] == eager.tree_size - 1
    _edges_repropagate(si, lazy, read_double_integrator)
    _states_valid(si, lazy, read_double_integrator)
    _accounted(lazy)
    ss3, _ = double_integrator()
    again = _solve(ss3, 3000, seed, lazy_validity=True)
    _same_tree(lazy, again)
    assert again.progress() == sl


def test_lazy_checks_follow_a_checker_that_accepts_states_outside_the_bounds():
    """Out-of-bounds states are checked at once but decided by the user's checker, not by the bounds:
    with a checker that accepts them (a speed limit only, no bounds test) they are valid reachable
    points, and the lazy tree is still the eager one."""
    trees = []
    for lazy in (False, True):
        ss, _ = double_integrator()
        si = ss.getSpaceInformation()

        def valid(state):  # no satisfiesBounds: a state beyond the bounds can be valid
            return (
                abs(state[2]) <= 0.8 and abs(state[3]) <= 0.8 and (state[0] - 0.5) ** 2 + (state[1] - 0.5) ** 2 > 0.04
            )

        ss.setStateValidityChecker(valid)
        ss._keep.append(valid)
        trees.append(_solve(ss, 2000, lazy_validity=lazy))
        _states_valid(si, trees[-1], read_double_integrator)
    _same_tree(*trees)
    assert trees[1].progress()["point checks"] > 0


def test_lazy_checks_change_nothing_where_sets_are_propagated():
    """On a system whose motion is not quadratic in time (a pendulum of the rg-family) no set is
    extrapolated, so every set is checked when it is built: the same tree and the same counts."""
    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup

    runs = []
    for lazy in ("false", "true"):
        ss = make_setup(problem_spec("rg-family").make({"class": "pendulum", "member": "1"}, where="test"))
        planner = make_planner("rgrrt", ss, {"seed": "3", "lazy_validity": lazy})
        ss.setPlanner(planner)
        ss.setup()
        planner.solve(check_budget(600))
        runs.append(planner)
    _same_tree(*runs)
    assert runs[0].progress() == runs[1].progress()
    assert runs[1].progress()["point checks"] == 0


def test_the_option_is_validated():
    with pytest.raises(InvalidValueError, match="lazy_validity"):
        RGRRTOptions(lazy_validity=1)
