"""TS-RRT's fold moves (issue 33, round 7), tested by properties and invariants with fixed seeds and call budgets.

* the options are validated, and off by default (no fold move, no random draw for one); OMPL's corridor
  problem turns ``fold_fraction`` on (0.5);
* with ``fold_on_block`` a fold move follows only a posture move blocked at its first step;
* the target of a fold move is the chain with link ``a`` taken out and a straight link added at the
  hand: the chain beyond joint ``a`` translated back by link ``a``'s vector, the hand one link further
  along its heading (the chain's joint positions, by forward kinematics);
* fold moves are off for a task space that is not a planar revolute chain's;
* the tree grown with fold moves in OMPL's corridor is valid, every edge re-propagates through OMPL to
  its stored state, and the same seed grows the same tree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget, solve_tsrrt, tsrrt_planner

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def corridor20():
    problem = make_problem("corridor", {"n_links": "20"})
    return problem, make_setup(problem)


def test_fold_options_are_validated():
    for key in ("fold_fraction", "fold_on_block"):
        for bad in (-0.1, 1.5, math.nan):
            with pytest.raises(InvalidValueError, match=key):
                TSRRTOptions(**{key: bad})
    assert TSRRTOptions().fold_fraction == 0.0 and TSRRTOptions().fold_on_block == 0.0


def test_fold_moves_are_off_by_default_and_on_in_the_corridor(corridor20):
    setup = make_setup(make_problem("constricted", {"n_links": "20"}))  # (its own default since round 8: 0.5)
    planner = solve_tsrrt(setup, {"seed": 2, "fold_fraction": TSRRTOptions().fold_fraction}, 300)  # TSRRT's: off
    stats = planner.progress()
    assert planner.options.fold_fraction == 0 and stats["fold moves"] == 0 and stats["posture moves"] > 0
    _, setup = corridor20  # the corridor's default (problems/planar_manipulator.py): fold_fraction = 0.5
    planner = solve_tsrrt(setup, {"seed": 2}, 300)
    assert planner.options.fold_fraction == 0.5 and planner.stats["fold moves"] > 0


def test_a_fold_move_takes_link_a_out_and_adds_a_straight_link_at_the_hand(corridor20):
    problem, setup = corridor20
    chain = problem.robot.chain
    n = chain.n_links
    planner = tsrrt_planner(setup, {"seed": 3, "fold_fraction": "1"})
    setup.solve(check_budget(1))  # the planner set up, its tree holds the start
    assert planner._fold_ok
    rng = np.random.default_rng(5)
    targets = []
    planner._configuration_step = lambda parent, x, target: targets.append((x.copy(), target.copy())) or -1
    for _ in range(40):
        q = rng.uniform(-0.6, 0.6, n)
        planner.X.view[0][:n] = q
        size = planner.tree_size
        assert planner._fold_move(0) == -1 and planner.tree_size == size
    assert planner.stats["fold moves"] == 40
    planner.X.view[0][:n] = 0.0  # the straight chain: nothing to fold, no fold move (the posture move instead)
    assert planner._fold_move(0) is None and len(targets) == 40 and planner.stats["fold moves"] == 40
    lengths = np.full(n, 1.0 / n)
    checked = 0
    for x, target in targets:
        q, t = x[:n], target[:n]
        if np.array_equal(q, t):
            continue
        a = int(np.flatnonzero(q != t)[0])  # the first joint the move changes (a itself when q_{a+1} != 0)
        assert a <= n - 3
        P, Pn = np.asarray(chain.points(q)), np.asarray(chain.points(t))
        np.testing.assert_allclose(Pn[: a + 1], P[: a + 1], atol=1e-12)  # the chain up to joint a stays
        shift = P[a + 1] - P[a]
        np.testing.assert_allclose(Pn[a + 1 : n], P[a + 2 : n + 1] - shift, atol=1e-12)  # slid back by link a
        heading = (P[n] - P[n - 1]) / lengths[-1]
        np.testing.assert_allclose(Pn[n], P[n] - shift + lengths[-1] * heading, atol=1e-12)  # one link further
        checked += 1
    assert checked >= 30


def test_a_fold_on_block_follows_only_a_blocked_posture_move(corridor20):
    _, setup = corridor20
    planner = tsrrt_planner(setup, {"seed": 4, "fold_on_block": "1", "fold_fraction": "0"})
    events = []  # ("step", added a node) of every configuration-space step, ("fold",) of every fold move asked
    step, fold = planner._configuration_step, planner._fold_move

    def recorded_step(parent, x, target):
        size = planner.tree_size
        out = step(parent, x, target)
        events.append(("step", planner.tree_size > size))
        return out

    def recorded_fold(node):
        events.append(("fold",))
        return fold(node)

    planner._configuration_step, planner._fold_move = recorded_step, recorded_fold
    setup.solve(check_budget(300))
    assert planner.last_error is None and planner.stats["fold moves"] > 0
    folds = [k for k, e in enumerate(events) if e[0] == "fold"]
    assert all(events[k - 1] == ("step", False) for k in folds)  # right after the posture move's blocked step
    blocked_postures = sum(1 for k, e in enumerate(events[:-1]) if e == ("step", False) and events[k + 1] == ("fold",))
    assert blocked_postures == len(folds) >= planner.stats["fold moves"]
    assert_tree_replays(setup, planner)


def test_fold_moves_are_off_without_a_planar_chain(corridor20):
    _, setup = corridor20
    planner = tsrrt_planner(setup, {"seed": 3, "fold_fraction": "1"})
    planner._planar_chain_jacobian = lambda: False
    setup.solve(check_budget(200))
    assert not planner._fold_ok and planner.stats["fold moves"] == 0 and planner.stats["posture moves"] > 0
    planner = tsrrt_planner(setup, {"seed": 3, "fold_on_block": "1"})
    planner._planar_chain_jacobian = lambda: False
    setup.solve(check_budget(200))
    assert not planner._fold_ok and planner.stats["fold moves"] == 0 and planner.stats["posture moves"] > 0


def test_fold_moves_grow_a_valid_tree_that_re_propagates_and_repeats(corridor20):
    _, setup = corridor20
    trees = []
    for _ in range(2):
        planner = solve_tsrrt(setup, {"seed": 4, "fold_fraction": "0.5"}, 300)
        assert planner.stats["fold moves"] > 0 and planner.tree_size > 20
        assert_tree_replays(setup, planner)
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()))
    for x, y in zip(trees[0], trees[1], strict=True):
        np.testing.assert_array_equal(x, y)


def test_fold_moves_solve_a_corridor_seed_the_planner_without_them_does_not():
    """OMPL's corridor, N = 50, development seed 2 (benchmarks/ts_rrt_sampler_probe.py: solved in 665 checks with
    fold_fraction = 0.5, unsolved in 8000 without, the best node 0.117 m from the goal): 1000 checks."""
    setup = make_setup(make_problem("corridor", {"n_links": "50"}))
    solved = {}
    for fold in ("0.5", "0"):
        planner = solve_tsrrt(setup, {"seed": "2", "fold_fraction": fold}, 1000)
        solved[fold] = setup.haveExactSolutionPath()
        if fold != "0":
            assert planner.stats["fold moves"] > 0
            assert_tree_replays(setup, planner)
    assert solved == {"0.5": True, "0": False}
