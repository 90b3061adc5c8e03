"""TS-RRT's follow-the-leader commands (issue 33), tested by invariants with fixed seeds and call budgets.

* the options are validated, and the commands run only where the task Jacobian is a planar
  revolute chain's (the problem's end effector: yes; the same arm with a task value whose "base"
  moves with the first joint: no, and no extension follows);
* a follow-the-leader command moves only its window's joints, takes the hand toward its target to
  first order, and among the joint motions that move the hand the same (to first order) it is the
  one whose joints advance best along their links (checked with the chain's own point Jacobians,
  not with the task Jacobian the command reads its geometry from);
* only an extension toward a goal sample whose command was blocked goes on following the leader,
  at most once per extension; the tree that they grow in OMPL's corridor is valid and
  re-propagates, and the same seed grows the same tree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget, solve_tsrrt

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import TSRRT, TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.task_space import FunctionTaskSpace


@pytest.fixture(scope="module")
def corridor20():
    problem = make_problem("corridor", {"n_links": "20"})
    return problem, make_setup(problem)


def test_follow_options_are_validated():
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(InvalidValueError, match="follow_fraction"):
            TSRRTOptions(follow_fraction=bad)
    for bad in (1, 0, 2.5, True):
        with pytest.raises(InvalidValueError, match="follow_joints"):
            TSRRTOptions(follow_joints=bad)


def test_follow_commands_run_only_on_a_planar_chain_jacobian(corridor20):
    problem, setup = corridor20
    assert solve_tsrrt(setup, {"seed": 1, "follow_fraction": "1"}, 20)._follow_ok
    assert not solve_tsrrt(setup, {"seed": 1}, 20)._follow_ok  # off by default
    chain, task = problem.robot.chain, problem.task_space

    def project(x):  # the hand plus a point that moves with the first joint: no fixed base
        return task.project(x) + np.array([0.05 * math.sin(x[0]), 0.0])

    def jacobian(x):
        J = np.array(task.jacobian(x), dtype=float)
        J[0, 0] += 0.05 * math.cos(x[0])
        return J

    moved = FunctionTaskSpace(project, task.low, task.high, chain.n_links, jacobian)
    planner = TSRRT(setup.getSpaceInformation(), moved, None, TSRRTOptions(seed=1, follow_fraction=1.0))
    setup.setPlanner(planner)
    setup.clear()
    setup.solve(check_budget(30))
    assert planner.last_error is None
    assert not planner._follow_ok
    assert planner.stats["follow extensions"] == 0


def _objective(chain, q, dq, first, s):
    """``sum_b |dp_b - s u_b|^2`` over the window's joints ``b`` behind the hand, by the chain's own kinematics."""
    pts = chain.points(q)
    total = 0.0
    for j in range(first + 1, chain.n_links):
        u = pts[j + 1] - pts[j]
        u = u / np.linalg.norm(u)
        total += float(np.sum((chain.point_jacobian(q, j) @ dq - s * u) ** 2))
    return total


def test_a_follow_command_moves_the_hand_and_slides_the_joints_along_their_links(corridor20):
    problem, setup = corridor20
    planner = solve_tsrrt(setup, {"seed": 6}, 60)
    chain = problem.robot.chain
    n_q = chain.n_links
    dt = setup.getSpaceInformation().getPropagationStepSize()
    rng = np.random.default_rng(4)
    for node in (planner.tree_size // 2, planner.tree_size - 1):
        x = planner.X[node].copy()
        y = planner.nn.points[node].copy()
        for first in (0, n_q - 10):
            misses = []
            for size in (0.004, 0.002):
                target = y + np.array([0.6, -0.8]) * size
                cmd = planner._follow_command(x, target, first)
                assert cmd is not None
                assert np.all(cmd.control[:first] == 0.0)  # the joints before the window are held
                x1 = x.copy()
                for _ in range(cmd.steps):
                    x1 = planner.system.propagate(x1, cmd.control)
                misses.append(float(np.linalg.norm(problem.task_space.project(x1) - target)))
                # the joint motion, and the other motions that move the hand the same to first order
                dq = cmd.control[:n_q] * (cmd.steps * dt)
                K = chain.jacobian(x[:n_q])[:, first:]
                null = np.eye(n_q - first) - np.linalg.pinv(K) @ K
                best = _objective(chain, x[:n_q], dq, first, size)
                for _ in range(10):
                    other = dq.copy()
                    other[first:] += null @ rng.normal(scale=float(np.abs(dq).max()), size=n_q - first)
                    assert best <= _objective(chain, x[:n_q], other, first, size) + 1e-6 * size * size
            # to first order the hand lands on the target: half the step, a quarter of the miss
            assert misses[1] < 0.35 * misses[0] + 1e-12, (node, first)


def test_follow_extensions_grow_a_valid_tree_that_re_propagates_and_repeats(corridor20):
    _, setup = corridor20
    trees = []
    for _ in range(2):
        planner = solve_tsrrt(setup, {"seed": 6, "follow_fraction": "1", "goal_bias": "0.5"}, 150)
        stats = planner.progress()
        assert stats["follow extensions"] > 0 and planner.tree_size > 20
        # only a blocked extension toward a goal sample follows, at most once per extension
        assert stats["follow extensions"] <= min(stats["goal samples"], stats["blocked commands"])
        sysm = planner.system
        X, parent = planner.X.view, planner.parent.view
        for i in range(1, planner.tree_size):
            assert sysm.is_valid(X[i])
            x = X[parent[i]].copy()
            for _ in range(int(planner.steps.view[i])):
                x = sysm.propagate(x, planner.U.view[i])
            np.testing.assert_allclose(x, X[i], rtol=0, atol=1e-12)
        trees.append((X.copy(), parent.copy(), planner.U.view.copy()))
    for a, b in zip(trees[0], trees[1], strict=True):
        np.testing.assert_array_equal(a, b)
