"""The shared search tree (planners/tree.py): paths, parents, growth, the solution report, the metric.

``Tree`` alone: the path from a root and from a deep node, valid parent links, arrays that grow
past their capacity, edges, and the node nearest the goal. ``TreePlanner`` on a hand-built
``oc.SimpleSetup`` (the double integrator of ``control_setups``): the ``oc.PathControl`` it adds
to the problem definition has the states, controls and durations of the tree's chain, exact or
approximate, and a solved search's path is the chain of its last node.
``StateMetric.real_vector``: the same metric, distances and nearest neighbours (ties included)
as the metric read from an OMPL ``RealVectorStateSpace``.
"""

from __future__ import annotations

import numpy as np
import pytest
from control_setups import double_integrator
from ompl import base as ob

from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.planners.nearest import KDNearestNeighbors
from ompl_taskspace.planners.rg_rrt import RGRRT, RGRRTOptions
from ompl_taskspace.planners.tree import NearestNeighbors, StateMetric, Tree
from ompl_taskspace.spaces.conversions import Buffer


def _chain_tree(capacity: int = 2) -> tuple[Tree, list[int]]:
    """A root, a chain of 12 nodes below it and a side branch at every third node."""
    tree = Tree(3, 2, capacity)
    root = tree.add(np.zeros(3), -1, None, 0, 5.0)
    chain = [root]
    for depth in range(1, 13):
        parent = chain[-1]
        node = tree.add(
            np.full(3, float(depth)), parent, np.array([depth, -depth], float), depth % 4 + 1, 5.0 - depth / 4
        )
        chain.append(node)
        if depth % 3 == 0:
            tree.add(np.full(3, -float(depth)), parent, np.array([0.5, 0.5]), 1, 9.0)
    return tree, chain


def test_path_to_a_root_is_its_state_alone():
    tree, chain = _chain_tree()
    states, controls, steps = tree.path_to(chain[0])
    assert len(states) == 1 and np.array_equal(states[0], np.zeros(3))
    assert controls == [] and steps == []
    assert tree.chain(chain[0]) == [chain[0]]


def test_path_to_a_deep_node_follows_the_parents_from_the_root():
    tree, chain = _chain_tree()
    deep = chain[-1]
    assert tree.chain(deep) == chain
    states, controls, steps = tree.path_to(deep)
    assert len(states) == len(chain) and len(controls) == len(steps) == len(chain) - 1
    for k, node in enumerate(chain):
        assert np.array_equal(states[k], tree.X[node])
    for k, node in enumerate(chain[1:]):
        assert np.array_equal(controls[k], [k + 1, -(k + 1)])
        assert steps[k] == (k + 1) % 4 + 1 == tree.steps[node]
    states[0][:] = 42.0  # copies: the tree is unchanged
    assert np.array_equal(tree.X[chain[0]], np.zeros(3))


def test_parents_are_valid_and_the_arrays_grow_past_their_capacity():
    rng = np.random.default_rng(4)
    tree = Tree(2, 1, capacity=1)
    expected = []
    for i in range(300):
        parent = -1 if i == 0 or rng.random() < 0.02 else int(rng.integers(0, i))
        x, u, d = rng.normal(size=2), rng.normal(size=1), float(rng.random())
        k = 0 if parent < 0 else int(rng.integers(1, 6))
        assert tree.add(x, parent, None if parent < 0 else u, k, d) == i
        expected.append((x, parent, np.zeros(1) if parent < 0 else u, k, d))
    assert len(tree) == 300
    for arr, width in ((tree.X, 2), (tree.U, 1)):
        assert arr.view.shape == (300, width)
    par = tree.parent.view
    assert par[0] == -1
    children = np.flatnonzero(par >= 0)
    assert np.all(par[children] < children)  # a parent is added before its children
    for i, (x, parent, u, k, d) in enumerate(expected):  # nothing lost when the arrays grew
        assert np.array_equal(tree.X[i], x) and tree.parent[i] == parent and np.array_equal(tree.U[i], u)
        assert tree.steps[i] == k and tree.goal_dist[i] == d
    for node in range(300):  # every chain ends at a root
        assert tree.parent[tree.chain(node)[0]] == -1
    edges = tree.edges()
    assert edges.shape == (len(children), 2)
    assert np.array_equal(edges[:, 1], children) and np.array_equal(edges[:, 0], par[children])


def test_nearest_to_goal_skips_roots_and_takes_the_earliest_of_ties():
    tree = Tree(1, 1)
    assert tree.nearest_to_goal() == -1
    tree.add(np.zeros(1), -1, None, 0, 0.0)  # a root in the goal is no motion
    assert tree.nearest_to_goal() == -1
    tree.add(np.ones(1), 0, np.ones(1), 1, 0.5)
    tree.add(np.ones(1), 0, np.ones(1), 1, 0.25)
    tree.add(np.ones(1), 1, np.ones(1), 1, 0.25)
    assert tree.nearest_to_goal() == 2


# ---------------------------------------------------------------------------- the solution report
def _read_path(si, path):
    sbuf, ubuf = Buffer(si.getStateSpace()), Buffer(si.getControlSpace())
    states = [sbuf.read(path.getState(i)).copy() for i in range(path.getStateCount())]
    controls = [ubuf.read(path.getControl(i)).copy() for i in range(path.getControlCount())]
    durations = [path.getControlDuration(i) for i in range(path.getControlCount())]
    return states, controls, durations


def _assert_path_is_chain(si, path, planner, node):
    states, controls, durations = _read_path(si, path)
    want_states, want_controls, want_steps = planner.path_to(node)
    assert len(states) == len(want_states) and len(controls) == len(want_controls)
    for a, b in zip(states, want_states, strict=True):
        assert np.array_equal(a, b)
    for a, b in zip(controls, want_controls, strict=True):
        assert np.array_equal(a, b)
    step = si.getPropagationStepSize()
    assert durations == pytest.approx([k * step for k in want_steps], rel=1e-15, abs=0.0)


@pytest.fixture
def grown():
    """An RG-RRT planner set up on the double integrator, its tree grown by hand."""
    ss, goal = double_integrator()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
    assert planner.tree_size == 0
    with pytest.raises(PlannerError, match="no tree yet"):
        _ = planner.X
    ss.setPlanner(planner)
    ss.setup()
    root = planner._grow(np.array([0.1, 0.1, 0.0, 0.0]), -1, None, 0, 1.2)
    a = planner._grow(np.array([0.2, 0.1, 0.1, 0.0]), root, np.array([1.0, 0.0]), 3, 1.0)
    b = planner._grow(np.array([0.2, 0.3, 0.1, 0.2]), a, np.array([0.0, 1.0]), 5, 0.7)
    c = planner._grow(np.array([0.1, 0.2, 0.0, 0.1]), root, np.array([-1.0, 1.0]), 2, 0.9)
    assert planner.stats["graph states"] == 4 and planner.stats["graph motions"] == 3
    assert planner.tree_size == 4 and np.array_equal(planner.tree_edges(), [[root, a], [a, b], [root, c]])
    return ss, planner, (root, a, b, c)


def test_finish_adds_the_exact_chain_as_a_path_control(grown):
    ss, planner, (_, _, b, _) = grown
    status = planner._finish(b)
    pdef = ss.getProblemDefinition()
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    assert pdef.hasExactSolution() and pdef.getSolutionDifference() == 0.0
    _assert_path_is_chain(ss.getSpaceInformation(), ss.getSolutionPath(), planner, b)


def test_finish_without_a_goal_node_adds_the_node_nearest_the_goal(grown):
    ss, planner, (_, _, b, _) = grown
    status = planner._finish(-1)
    pdef = ss.getProblemDefinition()
    assert status == ob.PlannerStatus.APPROXIMATE_SOLUTION
    assert pdef.hasApproximateSolution() and pdef.getSolutionDifference() == pytest.approx(0.7)
    _assert_path_is_chain(ss.getSpaceInformation(), ss.getSolutionPath(), planner, b)


def test_finish_with_a_root_alone_is_a_timeout():
    ss, _ = double_integrator()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
    ss.setPlanner(planner)
    ss.setup()
    planner._grow(np.array([0.1, 0.1, 0.0, 0.0]), -1, None, 0, 1.2)
    assert planner._finish(-1) == ob.PlannerStatus.TIMEOUT
    assert not ss.getProblemDefinition().hasSolution()


def test_a_search_reports_the_chain_of_its_last_node():
    ss, goal = double_integrator()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=3, reachable_steps=2))
    ss.setPlanner(planner)
    ss.setup()
    calls = iter(range(300))  # a termination condition that counts its calls: the same tree every run
    status = planner.solve(lambda: next(calls, None) is None)
    assert status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION)
    si = ss.getSpaceInformation()
    states, _, _ = _read_path(si, ss.getSolutionPath())
    node = int(np.flatnonzero(np.all(planner.X.view == states[-1], axis=1))[0])
    if status == ob.PlannerStatus.EXACT_SOLUTION:
        assert planner.goal_dist[node] <= goal.getThreshold()
    else:
        assert node == planner.tree.nearest_to_goal()
    assert len(states) > 2  # a chain of several motions
    _assert_path_is_chain(si, ss.getSolutionPath(), planner, node)


# ---------------------------------------------------------------------------- the real-vector metric
@pytest.mark.parametrize("weights", [None, np.array([1.0, 1.0, 0.1, 1.0, 2.0])])
def test_real_vector_metric_is_the_metric_of_a_real_vector_space(weights):
    space = ob.RealVectorStateSpace(5)
    bounds = ob.RealVectorBounds(5)
    bounds.setLow(-2.0)
    bounds.setHigh(3.0)
    space.setBounds(bounds)
    built = StateMetric(space, weights)
    plain = StateMetric.real_vector(5, weights)
    assert plain.parts == built.parts and plain.dim == built.dim == 5
    assert np.array_equal(plain.angle_mask, built.angle_mask)
    assert np.array_equal(plain.weights, built.weights)
    rng = np.random.default_rng(11)
    P = np.round(rng.uniform(-2, 3, size=(400, 5)), 1)  # rounded: many equal distances (ties)
    P[200:] = P[:200]  # and duplicate points
    Q = np.round(rng.uniform(-2, 3, size=(50, 5)), 1)
    assert np.array_equal(plain.distance(P, Q[0]), built.distance(P, Q[0]))
    assert np.array_equal(plain.difference(P, Q[0]), built.difference(P, Q[0]))
    a, b = NearestNeighbors(5, plain), NearestNeighbors(5, built)
    a.extend(P)
    b.extend(P)
    assert [a.nearest(q) for q in Q] == [b.nearest(q) for q in Q]
    ka, kb = (
        KDNearestNeighbors(plain, min_tail=32, tail_factor=1.0),
        KDNearestNeighbors(built, min_tail=32, tail_factor=1.0),
    )
    ka.extend(P)
    kb.extend(P)
    ia, da = ka.nearest_many(Q)
    ib, db = kb.nearest_many(Q)
    assert np.array_equal(ia, ib) and np.array_equal(da, db)


def test_real_vector_metric_needs_a_dimension():
    with pytest.raises(PlannerError, match="dimension"):
        StateMetric.real_vector(0)
