"""TS-RRT's restarts on a goal long out of sight (``hidden_patience``, issue 33, round 9), by properties and
invariants with fixed seeds and call budgets.

* the option is validated, off by default (TSRRT's own and every problem's), and reaches the planner through the
  registry;
* the rule: ``hidden_patience * 2^k`` goal samples in a row that no node sees, ``k`` the restarts made; a goal
  sample some node sees starts the count again; a restart starts it again too;
* a restart grows a new tree from the start state (one root, every edge re-propagating through OMPL to a valid
  state); the same seed gives the same trees; with a patience no run of hidden goal samples reaches, the tree is
  the planner's without the option, state for state.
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
def constricted20():
    problem = make_problem("constricted", {"n_links": "20"})
    return problem, make_setup(problem)


def test_the_option_is_validated_and_off_by_default(constricted20):
    for bad in (-1, True, 2.5, "4"):
        with pytest.raises(InvalidValueError, match="hidden_patience"):
            TSRRTOptions(hidden_patience=bad)  # type: ignore[arg-type]
    assert TSRRTOptions().hidden_patience == 0
    _, setup = constricted20
    assert tsrrt_planner(setup, {"seed": "5"}).options.hidden_patience == 0  # the constricted defaults: off
    assert tsrrt_planner(setup, {"seed": "5", "hidden_patience": "40"}).options.hidden_patience == 40


def test_the_rule_counts_goal_samples_in_a_row(constricted20):
    _, setup = constricted20
    planner = solve_tsrrt(setup, {"seed": "5", "hidden_patience": "3"}, 1)
    planner._hidden_run, planner.stats["restarts"] = 0, 0
    assert [planner._hidden_stalled() for _ in range(3)] == [False, False, True]
    planner._hidden_run, planner.stats["restarts"] = 0, 2  # doubled twice: 12 in a row
    assert [planner._hidden_stalled() for _ in range(12)] == [False] * 11 + [True]
    off = solve_tsrrt(setup, {"seed": "5"}, 1)
    assert not any(off._hidden_stalled() for _ in range(1000))


def test_a_goal_long_out_of_sight_grows_a_new_tree(constricted20):
    problem, setup = constricted20
    # development seed 5: its tree under the plate drops goal samples no node sees (106 in 8000 checks)
    planner = solve_tsrrt(setup, {"seed": "5", "hidden_patience": "5"}, 3000)
    assert planner.stats["restarts"] >= 1
    assert planner.stats["hidden samples"] >= 5
    assert np.flatnonzero(planner.parent.view < 0).tolist() == [0]
    np.testing.assert_array_equal(planner.X[0][: problem.robot.chain.n_links], 0.0)  # OMPL's straight start
    assert_tree_replays(setup, planner)
    restarts, X = planner.stats["restarts"], planner.X.view.copy()
    again = solve_tsrrt(setup, {"seed": "5", "hidden_patience": "5"}, 3000)
    assert again.stats["restarts"] == restarts
    np.testing.assert_array_equal(again.X.view, X)


def test_a_patience_never_reached_leaves_the_tree_unchanged(constricted20):
    _, setup = constricted20
    without = solve_tsrrt(setup, {"seed": "5"}, 1500)
    hidden, X = without.stats["hidden samples"], without.X.view.copy()
    assert hidden > 0  # goal samples were dropped, none of their runs reached the patience
    planner = solve_tsrrt(setup, {"seed": "5", "hidden_patience": str(hidden + 1)}, 1500)
    assert planner.stats["restarts"] == 0 and planner.stats["hidden samples"] == hidden
    np.testing.assert_array_equal(planner.X.view, X)
