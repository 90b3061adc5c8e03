"""RG-RRT: planner invariants, the thesis's rejection rule, reachable sets, any user's setup.

Invariants (fixed seeds): the path starts at the start and ends in the goal, every segment
re-propagates through ``si.propagate`` to the stored state, every state on the way is valid,
controls lie within their bounds, the same seed gives the same tree. The rejection rule is
checked sample by sample against a brute-force evaluation of the tree as it was when the sample
was tested. A hand-built ``SimpleSetup`` (a 2-D double integrator with a Python propagator and an
obstacle, no package robot) shows the planner working on any control setup.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import check_budget
from control_setups import check_path, double_integrator, read_double_integrator
from ompl import base as ob
from plain_setups import single_integrator, unit_disc

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners import RGRRT, RGRRTOptions
from ompl_taskspace.planners.nearest import EmbeddedMetric, KDNearestNeighbors
from ompl_taskspace.planners.reachability import ControlSet
from ompl_taskspace.planners.tree import StateMetric
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup, numpy_validity

SEED = 2009


# ---------------------------------------------------------------------------- helpers
def _solve(setup, planner, calls=100_000):
    """Solve under a budget of ``calls`` termination checks (not a wall-clock limit: the same outcome on a
    loaded machine; the solves below end at their exact solution long before it)."""
    setup.setPlanner(planner)
    setup.setup()
    status = setup.solve(check_budget(calls))
    return status


def _numpy(space, state):
    n = space.getDimension() if hasattr(space, "getDimension") else None
    return np.array([state[i] for i in range(n)])


def _pendulum_setup(torque=3.0):
    return make_setup(make_problem("pendulum", {"torque_limit": torque}))


def _rgrrt(setup, **kw):
    kw.setdefault("seed", SEED)
    return RGRRT(
        setup.getSpaceInformation(),
        RGRRTOptions(**kw),
        dynamics=setup.problem.dynamics,
        validity=numpy_validity(setup),
    )


# ---------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    "kw",
    [
        {"goal_bias": 1.5},
        {"grid_points": -1},
        {"sampled_controls": 2.5},
        {"extremes": "no"},
        {"reachable_steps": 0},
        {"max_extension_steps": 0},
        {"metric_weights": (0.0, 0.0)},
        {"metric_weights": (1.0, -1.0)},
        {"batch_size": 0},
        {"seed": -3},
        # a bool is no number, a truthy string no bool (each was accepted and misread before)
        {"goal_check_reachable": "no"},
        {"record_samples": 1},
        {"reachable_steps": True},
        {"max_extension_steps": True},
        {"batch_size": True},
        {"seed": True},
        {"goal_bias": True},
    ],
)
def test_options_are_validated(kw):
    with pytest.raises(InvalidValueError):
        RGRRTOptions(**kw)


def test_control_set_extremes_grid_and_samples():
    cs = ControlSet(np.array([-1.0, 0.0]), np.array([1.0, 2.0]))
    assert {tuple(r) for r in cs.fixed} == {(-1.0, 0.0), (-1.0, 2.0), (1.0, 0.0), (1.0, 2.0)}
    cs = ControlSet(np.array([-1.0, 0.0]), np.array([1.0, 2.0]), grid_points=3)
    assert len(cs.fixed) == 9 and (0.0, 1.0) in {tuple(r) for r in cs.fixed}  # corners not repeated
    cs = ControlSet(np.array([-2.0]), np.array([2.0]), grid_points=1, sampled=4)
    U = cs.draw(np.random.default_rng(0))
    assert U.shape == (7 - 4 + 4, 1) and cs.size == 7 - 4 + 4
    assert np.all(np.abs(U) <= 2.0) and {-2.0, 0.0, 2.0} <= set(U[:, 0].tolist())


def test_control_set_of_a_high_dimensional_control_space():
    """A grid of grid_points^m controls is refused with a way out for large m (the 2^m corners are drawn, below);
    sampled controls alone work for any m."""
    m = 24
    with pytest.raises(InvalidValueError, match=r"grid_points\^m for a 24-D.*extremes = False and sampled_controls"):
        ControlSet(-np.ones(m), np.ones(m), grid_points=2)
    with pytest.raises(InvalidValueError, match=r"2\^m corners \+ grid_points\^m"):
        ControlSet(-np.ones(m), np.ones(m), grid_points=2, corners=1 << m)
    cs = ControlSet(-np.ones(m), np.ones(m), sampled=16, extremes=False)
    U = cs.draw(np.random.default_rng(0))
    assert U.shape == (16, m) and np.all(np.abs(U) <= 1.0)
    assert RGRRTOptions(extremes=False, sampled_controls=16).extremes is False


def test_control_set_corner_subsets_are_antipodal_pairs_of_distinct_corners():
    """``corners = k < 2^m``: k distinct corners of the box per node, k // 2 antipodal pairs (each pair
    sums to low + high) and one more when k is odd; over many nodes every corner is drawn."""
    low, high = np.array([-1.0, 0.0, -3.0]), np.array([1.0, 2.0, 3.0])
    rng = np.random.default_rng(SEED)
    for k in (1, 2, 3, 5, 7):
        cs = ControlSet(low, high, corners=k)
        assert cs.size == k and len(cs.fixed) == 0
        seen = set()
        for _ in range(200):
            U = cs.draw(rng)
            assert U.shape == (k, 3) and np.all((U == low) | (U == high))
            assert len({tuple(r) for r in U}) == k
            pairs = k // 2
            np.testing.assert_array_equal(U[:pairs] + U[pairs : 2 * pairs], np.broadcast_to(low + high, (pairs, 3)))
            seen |= {tuple(r) for r in U}
        assert len(seen) == 8, k
    for k in (0, 8, 20):  # all the corners, as without the option
        cs = ControlSet(low, high, corners=k)
        assert cs.size == 8 and len(cs.fixed) == 8
    cs = ControlSet(np.array([-2.0]), np.array([2.0]), corners=2)  # a 1-D control space: both extremes
    assert {tuple(r) for r in cs.draw(rng)} == {(-2.0,), (2.0,)}
    cs = ControlSet(-np.ones(30), np.ones(30), corners=4)  # 2^30 corners need not be listed
    U = cs.draw(rng)
    assert U.shape == (4, 30) and np.all(np.abs(U) == 1.0)
    with pytest.raises(InvalidValueError):
        RGRRTOptions(corners=-1)
    # an explicit count may go past the automatic 4096, up to the fixed-set cap
    assert RGRRTOptions(corners=8192).corners == 8192
    with pytest.raises(InvalidValueError, match=r"\[0, 1048576\]"):
        RGRRTOptions(corners=(1 << 20) + 1)


def test_by_default_a_large_control_box_gives_each_node_a_bounded_random_set_of_its_corners():
    """``corners = 0`` (the default) lists all ``2^m`` corners up to ``MAX_ALL_CORNERS`` and draws that many per node
    above it, in antipodal pairs, instead of half a million controls per node for a 19-D control space; a grid
    or an explicit ``corners`` still decide."""
    from ompl_taskspace.planners.reachability import MAX_ALL_CORNERS

    assert MAX_ALL_CORNERS == 4096
    m_all = MAX_ALL_CORNERS.bit_length() - 1  # 12: 2^12 corners, all listed
    cs = ControlSet(-np.ones(m_all), np.ones(m_all))
    assert not cs.auto_corners and cs.size == len(cs.fixed) == MAX_ALL_CORNERS
    rng = np.random.default_rng(SEED)
    for m in (m_all + 1, 19):
        cs = ControlSet(-np.ones(m), 2.0 * np.ones(m))
        assert cs.auto_corners and cs.size == MAX_ALL_CORNERS and len(cs.fixed) == 0
        U = cs.draw(rng)
        assert U.shape == (MAX_ALL_CORNERS, m) and np.all((U == -1.0) | (U == 2.0))
        assert len({tuple(r) for r in U}) == MAX_ALL_CORNERS
        half = MAX_ALL_CORNERS // 2
        np.testing.assert_array_equal(U[:half] + U[half:], np.ones((half, m)))
        assert {tuple(r) for r in cs.draw(rng)} != {tuple(r) for r in U}  # drawn again for the next node
    cs = ControlSet(-np.ones(19), np.ones(19), corners=6)
    assert not cs.auto_corners and cs.size == 6
    cs = ControlSet(-np.ones(19), np.ones(19), grid_points=1)  # the centre beside the drawn corners
    assert cs.auto_corners and cs.size == MAX_ALL_CORNERS + 1 and len(cs.fixed) == 1
    assert not ControlSet(-np.ones(19), np.ones(19), extremes=False, sampled=8).auto_corners


def test_corner_subsets_keep_the_invariants_on_a_hand_built_double_integrator():
    """``corners = 2`` on a user's 2-D double integrator: every reachable point is si.propagate of its
    owner with its control (a corner) and duration; the path re-propagates; same seed, same tree. (No refills:
    they add random controls of the whole box, which a tree whose points are all used gets.)"""
    trees = []
    for _ in range(2):
        ss, goal = double_integrator()
        si = ss.getSpaceInformation()
        planner = RGRRT(si, RGRRTOptions(seed=7, corners=2, goal_refill=0))
        ss.setPlanner(planner)
        ss.setup()
        ss.solve(check_budget(3000))
        trees.append((planner.X.view.copy(), planner.index.states.view.copy()))
    np.testing.assert_array_equal(trees[0][0], trees[1][0])
    np.testing.assert_array_equal(trees[0][1], trees[1][1])
    idx = planner.index
    assert np.all(np.abs(idx.controls.view) == 1.0)
    states, owner = planner.reachable_points()
    control = si.getControlSpace().allocControl()
    start, result = si.allocState(), si.allocState()
    for r in range(0, len(states), 7):
        for i, v in enumerate(planner.X[int(owner[r])]):
            start[i] = float(v)
        control[0], control[1] = (float(v) for v in idx.controls[r])
        si.propagate(start, control, int(idx.steps[r]), result)
        assert np.array_equal(read_double_integrator(result), states[r]), r
    assert ss.haveSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read_double_integrator, exact_in_goal=ss.haveExactSolutionPath())


# ---------------------------------------------------------------------------- nearest neighbours
def _spaces():
    acro = ob.CompoundStateSpace()
    acro.addSubspace(ob.SO2StateSpace(), 1.0)
    acro.addSubspace(ob.SO2StateSpace(), 1.0)
    v = ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    b.setLow(-10)
    b.setHigh(10)
    v.setBounds(b)
    acro.addSubspace(v, 0.5)
    car = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0)
    b.setHigh(10)
    car.setBounds(b)
    return {
        "acrobot": (acro, [-math.pi, -math.pi, -10, -10], [math.pi, math.pi, 10, 10]),
        "se2": (car, [0, 0, -math.pi], [10, 10, math.pi]),
    }


@pytest.mark.parametrize("name", ["acrobot", "se2"])
def test_embedded_metric_equals_ompl_distance(name):
    space, lo, hi = _spaces()[name]
    space.setup()
    em = EmbeddedMetric(StateMetric(space))
    rng = np.random.default_rng(SEED)
    a_s, b_s = space.allocState(), space.allocState()
    for _ in range(200):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if name == "se2":
            a_s.setXY(a[0], a[1]), a_s.setYaw(a[2]), b_s.setXY(b[0], b[1]), b_s.setYaw(b[2])
        else:
            for s, x in ((a_s, a), (b_s, b)):
                s[0].value, s[1].value = x[0], x[1]
                s[2][0], s[2][1] = x[2], x[3]
        ref = space.distance(a_s, b_s)
        assert em.distance(a, b) == pytest.approx(ref, rel=1e-12, abs=1e-12)
        assert em.pair(a, b) == pytest.approx(ref, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("use_tree", [True, False], ids=["kd-tree", "brute-force"])
@pytest.mark.parametrize("name", ["acrobot", "se2"])
def test_kd_index_is_exact_with_deactivated_points(name, use_tree):
    """The periodic k-d tree (scipy) and the brute-force index used without scipy agree exactly."""
    if use_tree:
        pytest.importorskip("scipy")
    space, lo, hi = _spaces()[name]
    em = EmbeddedMetric(StateMetric(space))
    kd = KDNearestNeighbors(em, min_tail=64, tail_factor=1.0, use_tree=use_tree)
    rng = np.random.default_rng(SEED)
    pts = np.zeros((0, len(lo)))
    for _ in range(12):  # clustered growth, like a tree, plus uniform queries
        centre = rng.uniform(lo, hi)
        new = np.clip(centre + rng.normal(scale=0.3, size=(150, len(lo))), lo, hi)
        kd.extend(new)
        pts = np.vstack((pts, new))
        for i in rng.integers(0, len(kd), 20):
            kd.deactivate(int(i))
        Q = rng.uniform(lo, hi, (40, len(lo)))
        idx, dist = kd.nearest_many(Q)
        D = em.distance(pts[None], Q[:, None])
        D[:, ~kd.active] = np.inf
        np.testing.assert_array_equal(idx, np.argmin(D, axis=1))
        np.testing.assert_allclose(dist, D.min(axis=1), rtol=1e-12)
    assert kd.use_tree is use_tree
    if use_tree:
        assert kd.rebuilds >= 2


# ---------------------------------------------------------------------------- invariants
def test_pendulum_invariants_and_reachable_points_equal_si_propagate():
    ss = _pendulum_setup(3.0)
    planner = _rgrrt(ss, reachable_steps=4, grid_points=1)
    status = _solve(ss, planner)
    assert status == ob.PlannerStatus.EXACT_SOLUTION and ss.haveExactSolutionPath()
    si = ss.getSpaceInformation()
    layout = ss.layout
    path = ss.getSolutionPath()
    assert np.array_equal(layout.to_numpy(path.getState(0)), ss.problem.start)
    check_path(si, ss.goal, path, layout.to_numpy)
    # every reachable point is si.propagate of its owner with its control and duration
    states, owner = planner.reachable_points()
    idx = planner.index
    control = si.getControlSpace().allocControl()
    start, result = si.allocState(), si.allocState()
    for r in range(0, len(states), max(1, len(states) // 60)):
        layout.from_numpy(planner.X[int(owner[r])], start)
        control[0] = float(idx.controls[r][0])
        si.propagate(start, control, int(idx.steps[r]), result)
        assert np.array_equal(layout.to_numpy(result), states[r])
    st = planner.progress()
    assert st["graph states"] == planner.tree_size and st["propagations"] > 0 and st["rejected samples"] > 0
    assert st["iterations"] >= st["graph motions"]
    assert st["reused path states"] > 0  # points taken over from a parent's path are checked above too


def test_same_seed_same_tree_whatever_the_batch_size():
    trees = []
    for batch in (1, 7, 64):
        ss = _pendulum_setup(2.0)
        planner = _rgrrt(ss, reachable_steps=3, sampled_controls=1, batch_size=batch)
        _solve(ss, planner)
        trees.append((planner.tree_states(), planner.tree_parents(), planner.stats["iterations"]))
    for states, parents, iterations in trees[1:]:
        assert np.array_equal(states, trees[0][0]) and np.array_equal(parents, trees[0][1])
        assert iterations == trees[0][2]
    ss = _pendulum_setup(2.0)
    other = _rgrrt(ss, reachable_steps=3, sampled_controls=1, seed=SEED + 1)
    _solve(ss, other)
    assert other.tree_size != len(trees[0][0]) or not np.array_equal(other.tree_states(), trees[0][0])


def test_rejection_rule_sample_by_sample():
    """A sample nearer to a node than to every reachable point is never used to extend, and an
    accepted one extends from the owner of the nearest reachable point with its control."""
    ss = _pendulum_setup(2.0)
    planner = _rgrrt(ss, reachable_steps=3, grid_points=3, batch_size=16, record_samples=True)
    ss.setPlanner(planner)
    ss.setup()
    planner.index.nn.min_tail = 32  # exercise the k-d tree, not only the brute-force tail
    planner.index.nn.tail_factor = 1.0
    ss.solve(check_budget(100_000))
    idx = planner.index
    metric = planner.metric  # the planner's own distance (OMPL's; with normalize_metric divided by the ranges)
    X = planner.X.view
    kinds, refs = idx.kind.view, idx.ref.view
    R = idx.states.view
    entry_of_reach = idx.entry.view
    used = set()
    n_roots = int(np.sum(planner.parent.view < 0))
    accepted = 0
    assert len(planner.samples) == planner.stats["iterations"] > 50
    for sample, reach, n_nodes, n_entries in planner.samples:
        nd = metric.distance(X[:n_nodes], sample).min()
        reach_ids = refs[:n_entries][kinds[:n_entries] == idx.REACHABLE]
        live = np.array([r for r in reach_ids if int(entry_of_reach[r]) not in used], dtype=int)
        rd_all = metric.distance(R[live], sample)
        rd = rd_all.min()
        if abs(rd - nd) < 1e-12:
            continue  # a tie: not closer, either decision is within rounding
        if reach < 0:
            assert rd > nd, "rejected although a reachable point is closer than every node"
            continue
        assert rd < nd, "extended although a node is at least as close as every reachable point"
        assert metric.distance(R[reach], sample) == pytest.approx(rd, abs=1e-12)
        node = n_roots + accepted
        assert planner.parent[node] == idx.owner[reach]
        assert np.array_equal(planner.U[node], idx.controls[reach])
        # a used path point takes its owner's other points of the same control with it
        same = (idx.owner.view == idx.owner[reach]) & np.all(idx.controls.view == idx.controls[reach], axis=1)
        used.update(int(e) for e in entry_of_reach[np.flatnonzero(same)])
        accepted += 1
    assert accepted > 10 and planner.stats["rejected samples"] > 10
    assert planner.index.nn.rebuilds >= 3


def test_approximate_solution_and_prompt_termination():
    ss = make_setup(make_problem("pendulum", {"torque_limit": 0.4}))
    planner = _rgrrt(ss, reachable_steps=1)
    ss.setPlanner(planner)
    ss.setup()
    t0 = time.perf_counter()
    status = ss.solve(0.3)
    elapsed = time.perf_counter() - t0
    assert elapsed < 0.3 + 0.25, elapsed
    assert status == ob.PlannerStatus.APPROXIMATE_SOLUTION
    path = ss.getSolutionPath()
    check_path(ss.getSpaceInformation(), ss.goal, path, ss.layout.to_numpy, exact_in_goal=False)
    # solving again continues the same tree; clear() empties it
    n = planner.tree_size
    ss.solve(0.1)
    assert planner.tree_size > n
    planner.clear()
    assert planner.tree_size == 0 and planner.stats["graph states"] == 0


def test_car_with_obstacles_invariants_and_registry():
    ss = make_setup(make_problem("car"))
    planner = make_planner("rgrrt", ss, {"seed": "5", "reachable_steps": "4", "grid_points": "3"})
    assert isinstance(planner, RGRRT) and planner.dynamics is ss.problem.dynamics
    assert planner.parameters()["grid_points"] == "3"
    assert _solve(ss, planner) == ob.PlannerStatus.EXACT_SOLUTION
    check_path(ss.getSpaceInformation(), ss.goal, ss.getSolutionPath(), ss.layout.to_numpy)


def test_invalid_start_and_unsupported_goal():
    ss = _pendulum_setup()
    si = ss.getSpaceInformation()
    bad = ss.layout.alloc_state(np.array([0.0, 50.0]))  # beyond the velocity bound
    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(bad)
    pdef.setGoal(ss.goal)
    planner = _rgrrt(ss)
    planner.setProblemDefinition(pdef)
    planner.setup()
    assert planner.solve(ob.timedPlannerTerminationCondition(0.1)) == ob.PlannerStatus.INVALID_START

    class NotARegion(ob.Goal):
        def isSatisfied(self, state):  # noqa: N802
            return False

    pdef = ob.ProblemDefinition(si)
    pdef.addStartState(ss.layout.alloc_state(np.zeros(2)))
    goal = NotARegion(si)
    pdef.setGoal(goal)
    planner = _rgrrt(ss)
    planner.setProblemDefinition(pdef)
    planner.setup()
    status = planner.solve(ob.timedPlannerTerminationCondition(0.1))
    assert status == ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE


# ---------------------------------------------------------------------------- any user's setup
def test_hand_built_double_integrator_setup():
    ss, goal = double_integrator()
    planner = make_planner("rgrrt", ss, {"seed": str(SEED), "reachable_steps": "2"})
    assert planner.dynamics is None and planner.validity is None  # si.propagate / si.isValid
    status = _solve(ss, planner)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    si = ss.getSpaceInformation()
    space = si.getStateSpace()
    path = ss.getSolutionPath()
    read = read_double_integrator
    assert np.array_equal(read(path.getState(0)), [0.1, 0.1, 0.0, 0.0])
    check_path(si, goal, path, read)
    assert space.getDimension() == 4 and planner.stats["propagations"] > 0


def test_a_tree_without_valid_reachable_points_stops_with_a_warning(caplog):
    """Every corner control leaves the valid states and there are no goal refills: RG-RRT can never accept a
    sample, says so, stops."""
    # the corners reach |v| = 0.1 after one step (the first path point) and 0.2 after reachable_steps = 2
    ss, _ = double_integrator(speed_limit=0.08)
    planner = make_planner("rgrrt", ss, {"seed": str(SEED), "reachable_steps": "2", "goal_refill": "0"})
    t0 = time.perf_counter()
    with caplog.at_level("WARNING", logger="ompl_taskspace.planners"):
        status = _solve(ss, planner)
    assert time.perf_counter() - t0 < 300.0  # it stopped by itself, long before the budget
    assert status == ob.PlannerStatus.TIMEOUT and planner.tree_size == 1
    assert planner.stats["iterations"] == 0
    assert any("no tree node has an unused valid reachable point" in r.getMessage() for r in caplog.records)
    # with controls small enough to stay valid for a step (the grid of 5 values has +-0.5: |v| = 0.05), it plans
    planner = make_planner("rgrrt", ss, {"seed": str(SEED), "reachable_steps": "2", "grid_points": "5"})
    ss.clear()
    status = _solve(ss, planner, 2000)
    assert planner.tree_size > 1


def test_a_tree_without_valid_reachable_points_grows_from_its_samples(caplog):
    """The same corners with refills (the default goal_refill = 1): in a tree without an unused valid point every
    sample gives its nearest node random controls from the whole box, some small enough to stay valid, so the
    planner goes on (a random extension, as control::RRT makes) instead of stopping at once; once nodes have
    points again only goal samples are refilled."""
    ss, _ = double_integrator(speed_limit=0.08)
    planner = make_planner("rgrrt", ss, {"seed": str(SEED), "reachable_steps": "2"})
    with caplog.at_level("INFO", logger="ompl_taskspace.planners"):
        _solve(ss, planner, 5000)
    assert any("every sample gives its nearest node new random controls" in r.getMessage() for r in caplog.records)
    assert not any(
        r.levelname == "WARNING" and "unused valid reachable point" in r.getMessage() for r in caplog.records
    )
    assert planner.stats["exhausted refills"] > 0 and planner.tree_size > 1


def test_a_tree_boxed_in_by_walls_grows_again_from_random_extensions():
    """rg-family double integrator 1013 on the seed of its stalled evaluation run: its 47 nodes used every valid
    reachable point, and goal refills alone (new controls for the node nearest the goal, which lead away from
    it) never gave a uniform sample a point again: 3488887 of 3488933 samples rejected in 60 s. Refills from
    every sample in that state free the tree; it solves within the budget."""
    ss = make_setup(make_problem("rg-family", {"class": "double_integrator", "member": 1013}))
    planner = make_planner("rgrrt", ss, {"seed": "761454669"})
    assert _solve(ss, planner, 400_000) == ob.PlannerStatus.EXACT_SOLUTION
    assert planner.stats["exhausted refills"] > 0


def test_a_new_goal_is_measured_on_the_existing_tree():
    from ompl_taskspace.core.goals import StateRegionGoal

    ss = _pendulum_setup(3.0)
    planner = _rgrrt(ss, reachable_steps=4)
    assert _solve(ss, planner) == ob.PlannerStatus.EXACT_SOLUTION
    n = planner.tree_size
    other = StateRegionGoal(ss.getSpaceInformation(), ss.layout, [1.0, 0.0], 0.2, [1.0, 0.25])
    ss.setGoal(other)
    ss._keep.append(other)
    assert ss.solve(check_budget(100_000)) == ob.PlannerStatus.EXACT_SOLUTION
    last = ss.layout.to_numpy(ss.getSolutionPath().getState(ss.getSolutionPath().getStateCount() - 1))
    assert other.distance(last) <= 0.2 and planner.tree_size >= n


@pytest.mark.parametrize("name", ["pendulum", "acrobot", "car"])
def test_numpy_validity_and_its_batch_equal_the_checker_definition(name):
    """finite, within the bounds (angles: any finite value), collision-free: per state and in batch."""
    ss = make_setup(make_problem(name))
    valid = numpy_validity(ss)
    layout, free = ss.layout, ss.problem.checker.is_free
    rng = np.random.default_rng(SEED)
    X = rng.uniform(layout.low - 2, layout.high + 2, (600, layout.dim))
    X[::7, 0], X[::11, -1], X[::13, 0], X[::17, 0] = np.nan, np.inf, -np.inf, 1e305
    expected = [
        bool(
            np.isfinite(x).all()
            and (((x >= layout.low) & (x <= layout.high)) | layout.angle_mask).all()
            and free(x[: layout.n_positions])
        )
        for x in X
    ]
    assert [valid(x) for x in X] == expected
    assert valid.batch(X).tolist() == expected
    si = ss.getSpaceInformation()
    state = si.allocState()
    for x in X[:100]:
        layout.from_numpy(x, state)
        assert si.isValid(state) == valid(x)


# ---------------------------------------------------------------------------- termination and solve's argument
def test_a_large_reachable_set_is_built_in_chunks_and_cut_by_the_termination_condition():
    """A 13-D control box: 4096 corners per node, built SET_CHUNK at a time with the termination condition read
    in between, so a solve stopped during the first node's set stops after one chunk, not after all 4096
    controls (seconds through a Python propagator); without a stop the whole set is built."""
    from ompl_taskspace.planners.rg_rrt import SET_CHUNK

    ss = single_integrator(3, 13)
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1, reachable_steps=2))
    ss.setPlanner(planner)
    ss.setup()
    assert planner.controls.size == 4096 > SET_CHUNK
    planner.solve(ob.PlannerTerminationCondition(lambda: True))  # stop at once: the start's set, one chunk
    assert planner.index.n_reachable == 2 * SET_CHUNK and planner.tree_size == 1
    planner.clear()
    ss.getProblemDefinition().clearSolutionPaths()
    calls = iter(range(8))  # the start's set reads it 7 times (between its 8 chunks), then the loop once
    planner.solve(ob.PlannerTerminationCondition(lambda: next(calls, 99) >= 7))
    assert planner.stats["expanded nodes"] == 1 and planner.index.n_reachable == 2 * 4096


def test_a_slow_reachable_set_reads_the_termination_condition_inside_it(monkeypatch):
    """A few controls of long durations through a slow propagator are seconds within one chunk: once a set has
    propagated for SET_READ_AFTER seconds (0 here: at once) it reads the condition before each control (each
    step in the batch form). A solve stopped inside the start's set leaves the start with no points, marked
    unexpanded; the next solve builds its set and plans."""
    from ompl_taskspace.planners import rg_rrt

    monkeypatch.setattr(rg_rrt, "SET_READ_AFTER", 0.0)
    ss = single_integrator(2, 2)
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1, reachable_steps=10))
    ss.setPlanner(planner)
    ss.setup()
    reads = iter(range(1000))
    planner.solve(ob.PlannerTerminationCondition(lambda: next(reads) >= 3))  # the 4th read says stop
    assert planner.tree_size == 1 and planner.index.n_reachable == 0
    assert planner.index.unexpanded == 1 and planner.stats["expanded nodes"] == 1
    assert 0 < planner.system.propagations < planner.controls.size * 10
    ss.getProblemDefinition().clearSolutionPaths()
    assert planner.solve(check_budget(100_000)) == ob.PlannerStatus.EXACT_SOLUTION
    assert planner.stats["expanded nodes"] >= 2 and planner.index.expanded[0]  # the start's set, built now


def test_the_duration_probe_skips_states_where_the_propagator_raises():
    """The reachable-set duration is measured from states drawn in the bounds, valid or not; a propagation
    that raises there counts as one that reached no finite state (before: the setup raised the user's
    ValueError, outside solve's crash guard, and ended an ompl.tools.Benchmark)."""
    ss = unit_disc()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
    assert _solve(ss, planner) == ob.PlannerStatus.EXACT_SOLUTION
    assert planner.duration_probe is not None and planner.duration_probe["steps"] >= 1
    assert planner.last_error is None


def test_unset_control_bounds_are_named_and_a_geometric_setup_is_refused(caplog):
    ss = single_integrator(2, 2)
    ss.getControlSpace().setBounds(ob.RealVectorBounds(2))  # low = high = 0: as if never set
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
    ss.setPlanner(planner)
    with caplog.at_level("WARNING", logger="ompl_taskspace.planners"):
        ss.setup()
    assert any("admit one control only" in r.getMessage() for r in caplog.records)
    with pytest.raises(PlannerError, match="needs an ompl.control.SpaceInformation"):
        RGRRT(ob.SpaceInformation(ss.getStateSpace()), RGRRTOptions(seed=1))


def test_solve_takes_a_time_limit_or_a_termination_condition_and_refuses_anything_else():
    ss = single_integrator(2, 2)
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
    ss.setPlanner(planner)
    ss.setup()
    status = planner.solve(2.0)  # a number: seconds, as Planner::solve(double)
    assert status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION, ob.PlannerStatus.TIMEOUT)
    assert planner.last_error is None
    with pytest.raises(TypeError, match="PlannerTerminationCondition or a time limit"):
        planner.solve("2")
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="finite number >= 0"):
            planner.solve(bad)


def test_a_plain_ompl_setup_imports_no_robot_model_while_solving():
    """The planners' lazy imports (the state-space layout, through the robots package) load no robot model,
    yourdfpy or trimesh: a first solve on a user's plain-OMPL setup spends its time limit planning."""
    import subprocess
    import sys

    code = """
import sys
from ompl import base as ob
from plain_setups import single_integrator
from ompl_taskspace.planners import RGRRT, RGRRTOptions
ss = single_integrator(2, 2)
planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=1))
ss.setPlanner(planner)
ss.setup()
before = set(sys.modules)
calls = iter(range(100))
planner.solve(ob.PlannerTerminationCondition(lambda: next(calls, 100) >= 50))
new = sorted(set(sys.modules) - before)
heavy = [m for m in sys.modules if m.split(".")[0] in ("yourdfpy", "trimesh", "pinocchio", "coal")]
heavy += [m for m in sys.modules if m.startswith(("ompl_taskspace.robots.", "ompl_taskspace.problems."))
          and not m.endswith((".robot", ".planar_kinematics"))]
print(len(new), heavy)
"""
    here = str(Path(__file__).resolve().parent)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=here, check=True, timeout=300
    ).stdout.split("\n")[-2]
    count, heavy = out.split(" ", 1)
    assert heavy == "[]", heavy
    assert int(count) <= 10, out
