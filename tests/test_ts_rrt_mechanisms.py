"""TS-RRT's mechanisms against getting stuck (issue 33), tested by invariants with fixed seeds.

* the dynamic domain: an open domain becomes ``domain_radius`` at a node's first failed
  extension, halves at every further one and doubles back (open again above 16 radii) at every
  extension from the node that adds a node;
* a sample outside its nearest node's domain goes to the nearest node whose domain holds it
  (the brute-force answer over the tree), and only a sample no domain holds is rejected;
* a posture move keeps the task value to first order (its task-space displacement shrinks as the
  square of its length) and adds a valid node whose edge re-propagates;
* a joint-window command moves only the window's joints and takes the task value toward its
  target to first order; a posture move changes only a window of the last joints; a blocked
  command is retried on the last half of the joints it moved (never fewer than p + 2, at most
  ``window_retries`` times), and the tree the retries grow is valid and re-propagates;
* on OMPL's corridor at N = 20, which TSRRT with all-joint extensions only (before the joint
  windows) left unsolved after 2000 termination checks on seed 6 (1694 iterations, 1168 nodes),
  the planner solves within that budget, its plan satisfies the invariants, and the same seed
  grows the same tree;
* on a scene where the node nearest the goal used to stay stuck (a straight arm facing a wide box
  with the goal just behind it: TSRRT before these mechanisms left seed 4 at 0.085 m from the
  goal after 19 500 controller commands), the planner solves within a call budget, its plan
  satisfies the invariants of ``test_ts_rrt.check_plan``, and the same seed grows the same tree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import solve_tsrrt
from test_ts_rrt import check_plan

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.planners.ts_rrt import DOMAIN_FACTOR
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup

#: the goal just behind a wide box that the straight arm's hand faces (tolerance 0.01 m)
BEHIND = {
    "start_angle": "0",
    "obstacles": "rect(0.6, 0.3, 0.5, 0.06, 0); circle(-0.4, 0.4, 0.15)",
    "goal_position": "0.6 0.4",
    "goal_radius": "0.01",
}


@pytest.fixture(scope="module")
def behind20():
    problem = make_problem("arm", {**BEHIND, "n_links": "20"})
    return problem, make_setup(problem)


def test_posture_step_is_validated():
    with pytest.raises(InvalidValueError, match="posture_step"):
        TSRRTOptions(posture_step=-0.1)
    with pytest.raises(InvalidValueError, match="posture_step"):
        TSRRTOptions(posture_step=math.inf)


def test_domain_halves_at_each_failure_and_grows_back_at_each_success(behind20):
    _, setup = behind20
    planner = solve_tsrrt(setup, {"seed": 1}, 50)
    radius = planner.options.domain_radius
    node = 0
    planner.domain.view[node] = math.inf
    planner._blocked(node)
    assert planner.domain[node] == radius
    planner._blocked(node)
    planner._blocked(node)
    assert planner.domain[node] == pytest.approx(radius / DOMAIN_FACTOR**2)
    for k in range(1, 7):  # x2 per success: radius/4 -> radius/2 -> radius -> ... -> 16 radius -> open
        planner._extended(node)
        expected = radius * DOMAIN_FACTOR ** (k - 2)
        assert planner.domain[node] == (pytest.approx(expected) if expected <= 16 * radius else math.inf)


def test_a_sample_outside_its_nearest_domain_goes_to_the_nearest_node_that_holds_it(behind20):
    _, setup = behind20
    planner = solve_tsrrt(setup, {"seed": 2}, 400)
    n = planner.tree_size
    assert n > 20
    rng = np.random.default_rng(7)
    planner.domain.view[:] = np.where(rng.random(n) < 0.7, rng.uniform(0.0, 0.2, n), math.inf)
    Y = planner.tree_task_points()
    for _ in range(50):
        y = rng.uniform(planner.task_low, planner.task_high)
        d = np.linalg.norm(Y - y, axis=1)
        holds = d <= planner.domain.view
        got = planner._nearest_open(y)
        if not holds.any():
            assert got == -1
        else:
            assert holds[got] and d[got] == d[holds].min()
    planner.domain.view[:] = 0.0
    assert planner._nearest_open(np.zeros(2) + 0.3) == -1  # no domain holds it: rejected


def test_posture_move_keeps_the_task_value_to_first_order(behind20):
    _, setup = behind20
    si = setup.getSpaceInformation()
    moved = []
    for length in (0.02, 0.01):
        planner = solve_tsrrt(setup, {"seed": 3, "posture_step": length}, 30)
        node = planner.tree_size - 1
        size = planner.tree_size
        planner.rng = np.random.default_rng(11)  # the same random posture for both lengths
        planner._posture_move(node)
        assert planner.tree_size == size + 1 and planner.parent[size] == node
        x0, x1 = planner.X[node], planner.X[size]
        assert planner._metric.distance(x1, x0) == pytest.approx(length, rel=1e-9)
        # the edge re-propagates through OMPL to the stored state, and the state is valid
        space, cspace = si.getStateSpace(), si.getControlSpace()
        a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
        planner.system.write(x0, a)
        planner.system.write_control(planner.U[size], u)
        si.propagate(a, u, int(planner.steps[size]), b)
        np.testing.assert_allclose(planner.system.read(b), x1, atol=1e-12)
        assert si.isValid(b)
        moved.append(float(np.linalg.norm(planner.nn.points[size] - planner.nn.points[node])))
    assert moved[1] < 0.35 * moved[0]  # second order: half the length, a quarter of the displacement


def test_the_stuck_near_the_goal_scene_is_solved_within_a_call_budget(behind20):
    problem, setup = behind20
    si = setup.getSpaceInformation()
    for seed in (3, 4):
        planner = solve_tsrrt(setup, {"seed": seed}, 5000)
        assert setup.haveExactSolutionPath(), seed
        check_plan(si, setup.getSolutionPath(), problem.start, setup.goal.distance, 0.01)
        stats = planner.progress()
        assert stats["posture moves"] > 0 and stats["reassigned samples"] > 0
        assert stats["graph states"] == planner.tree_size


def test_same_seed_grows_the_same_tree_with_posture_moves(behind20):
    _, setup = behind20
    trees = []
    for _ in range(2):
        planner = solve_tsrrt(setup, {"seed": 5}, 600)
        assert planner.stats["posture moves"] > 0
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.domain.view.copy()))
    for a, b in zip(trees[0], trees[1], strict=True):
        np.testing.assert_array_equal(a, b)


def test_posture_step_zero_turns_posture_moves_off(behind20):
    _, setup = behind20
    planner = solve_tsrrt(setup, {"seed": 5, "posture_step": 0.0}, 600)
    assert planner.stats["posture moves"] == 0


@pytest.fixture(scope="module")
def corridor20():
    problem = make_problem("corridor", {"n_links": "20"})
    return problem, make_setup(problem)


def test_window_retries_is_validated():
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(InvalidValueError, match="window_retries"):
            TSRRTOptions(window_retries=bad)


def test_window_fraction_is_validated():
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(InvalidValueError, match="window_fraction"):
            TSRRTOptions(window_fraction=bad)


def test_a_window_command_moves_only_the_window_toward_the_target(behind20):
    _, setup = behind20
    planner = solve_tsrrt(setup, {"seed": 3}, 30)
    node = planner.tree_size - 1
    x = planner.X[node].copy()
    y = planner.nn.points[node].copy()
    n_q = planner.task_space.n_q
    for first in (0, n_q - 6, n_q - 3):
        moved = []
        for size in (0.004, 0.002):
            target = y + np.array([0.6, -0.8]) * size
            cmd = planner._window_command(x, target, first)
            assert cmd is not None
            assert np.all(cmd.control[:first] == 0.0)
            x1 = x.copy()
            for _ in range(cmd.steps):
                x1 = planner.system.propagate(x1, cmd.control)
            moved.append(float(np.linalg.norm(planner.task_space.project(x1) - target)))
        # to first order the task value lands on the target: half the step, a quarter of the miss
        assert moved[1] < 0.35 * moved[0] + 1e-12, first


def test_a_posture_move_changes_only_a_window_of_the_last_joints(behind20):
    _, setup = behind20
    planner = solve_tsrrt(setup, {"seed": 3}, 30)
    node = planner.tree_size - 1
    firsts = []
    for rng_seed in range(8):
        size = planner.tree_size
        planner.rng = np.random.default_rng(rng_seed)
        planner._posture_move(node)
        if planner.tree_size == size + 1:
            changed = np.flatnonzero(planner.X[size] - planner.X[node])
            assert changed.size >= planner.task_dim + 1  # a window has at least p + 1 joints
            # the joints it changes are a window of the last ones: the joints before it are held
            assert changed[-1] == planner.task_space.n_q - 1
            firsts.append(int(changed[0]))
    assert firsts and max(firsts) > 0  # windows of several lengths: some moves held the first joints


def test_the_corridor_all_joint_extensions_failed_is_solved_within_a_call_budget(corridor20):
    problem, setup = corridor20
    planner = solve_tsrrt(setup, {"seed": 6, "window_retries": "0", "follow_fraction": "0"}, 2000)  # the windows alone
    assert setup.haveExactSolutionPath()
    check_plan(setup.getSpaceInformation(), setup.getSolutionPath(), problem.start, setup.goal.distance, 1e-3)
    stats = planner.progress()
    assert stats["window extensions"] > 0 and stats["posture moves"] > 0


def test_a_blocked_command_is_retried_on_the_last_half_of_the_joints_it_moved(corridor20):
    _, setup = corridor20
    planner = solve_tsrrt(setup, {"seed": 6}, 5)
    n_q, p = planner.task_space.n_q, planner.task_dim
    first, windows = None, []
    while (first := planner._narrower_window(first)) is not None:
        windows.append(first)
    # all joints (None) -> the last half -> its last half ..., while more than p + 1 joints move
    assert windows == [10, 15] and n_q == 20
    for a, b in zip([0, *windows], windows, strict=False):
        assert b == a + (n_q - a) // 2 and n_q - b > p + 1
    off = solve_tsrrt(setup, {"seed": 6, "window_retries": "0"}, 300)
    assert off.stats["window retries"] == 0 and off.stats["blocked commands"] > 0
    once = solve_tsrrt(setup, {"seed": 6, "window_retries": "1"}, 300)
    assert 0 < once.stats["window retries"] <= once.stats["blocked commands"]
    # in the corridor the retries happen, and the tree they grow is valid and re-propagates
    planner = solve_tsrrt(setup, {"seed": 6}, 300)
    assert planner.stats["window retries"] > 0
    sysm = planner.system
    X, parent = planner.X.view, planner.parent.view
    for i in range(1, planner.tree_size):
        assert sysm.is_valid(X[i])
        x = X[parent[i]].copy()
        for _ in range(int(planner.steps.view[i])):
            x = sysm.propagate(x, planner.U.view[i])
        np.testing.assert_allclose(x, X[i], atol=1e-12)


def test_same_seed_grows_the_same_tree_with_joint_windows(corridor20):
    _, setup = corridor20
    trees = []
    for _ in range(2):
        planner = solve_tsrrt(setup, {"seed": 6}, 150)
        assert planner.stats["window extensions"] > 0
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()))
    for a, b in zip(trees[0], trees[1], strict=True):
        np.testing.assert_array_equal(a, b)
