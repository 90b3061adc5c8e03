"""RG-RRT's own cost per propagation: the reachable sets through OMPL's propagator and the
nearest-neighbour index's rebuild rule give the same answers as the forms they replace."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_setups import double_integrator, hand_acrobot
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import reachability
from ompl_taskspace.planners.base import System
from ompl_taskspace.planners.nearest import EmbeddedMetric, KDNearestNeighbors
from ompl_taskspace.planners.reachability import propagate_reachable, propagate_reachable_path
from ompl_taskspace.planners.tree import StateMetric

SEED = 34


def _both_forms(make_system, x, U, K, monkeypatch):
    """``propagate_reachable_path`` through OMPL state by state and in the batch form, with the counters."""
    out = []
    for chain in (True, False):
        system = make_system()
        with monkeypatch.context() as m:
            if not chain:
                m.setattr(reachability, "_through_ompl", lambda s: False)
            else:
                assert reachability._through_ompl(system)
            timing = {"propagation": 0.0, "validity": 0.0}
            seq, ok = propagate_reachable_path(system, x, U, K, timing)
            end, end_ok = propagate_reachable(system, x, U, K)
        out.append((seq, ok, end, end_ok, system.propagations, system.validity_checks))
    return out


@pytest.mark.parametrize("user_validity", [False, True], ids=["si-isValid", "numpy-validity"])
def test_reachable_paths_through_ompl_equal_the_batch_form(user_validity, monkeypatch):
    """Same states (every valid one and each control's first invalid one), validity and counts."""
    ss, _ = double_integrator(speed_limit=0.35)  # fast controls leave the speed bound on the way
    si = ss.getSpaceInformation()
    ss.setup()
    valid_fn = None
    if user_validity:

        def valid_fn(x):
            return bool(abs(x[2]) <= 0.35 and abs(x[3]) <= 0.35 and (x[0] - 0.5) ** 2 + (x[1] - 0.5) ** 2 > 0.04)

    rng = np.random.default_rng(SEED)
    for _ in range(20):
        x = np.array([*rng.uniform(0.05, 0.95, 2), *rng.uniform(-0.3, 0.3, 2)])
        U = rng.uniform(-1.0, 1.0, (6, 2))
        a, b = _both_forms(lambda: System(si, validity=valid_fn), x, U, 5, monkeypatch)
        seq_a, ok_a, end_a, end_ok_a, props_a, checks_a = a
        seq_b, ok_b, end_b, end_ok_b, props_b, checks_b = b
        np.testing.assert_array_equal(ok_a, ok_b)
        computed = np.vstack([np.ones((1, len(U)), bool), ok_b[:-1]])  # a row is computed when the one before was valid
        np.testing.assert_array_equal(seq_a[computed], seq_b[computed])
        np.testing.assert_array_equal(end_a, end_b)
        np.testing.assert_array_equal(end_ok_a, end_ok_b)
        assert (props_a, checks_a) == (props_b, checks_b)


def test_some_reachable_paths_leave_the_valid_states():
    """The comparison above covers invalid states: with speed limit 0.35 some controls leave it."""
    ss, _ = double_integrator(speed_limit=0.35)
    si = ss.getSpaceInformation()
    ss.setup()
    system = System(si)
    _, ok = propagate_reachable_path(system, np.array([0.2, 0.2, 0.3, 0.3]), np.array([[1.0, 1.0], [-1.0, -1.0]]), 5)
    assert ok[:, 1].all() and not ok[:, 0].all()


def test_hand_acrobot_counts_its_propagator_calls_alike(monkeypatch):
    """On the hand-built acrobot the user's propagator is called as often in both forms."""
    counts = []
    for chain in (True, False):
        ss, _ = hand_acrobot()
        ss.setup()
        with monkeypatch.context() as m:
            if not chain:
                m.setattr(reachability, "_through_ompl", lambda s: False)
            seq, ok = propagate_reachable_path(
                System(ss.getSpaceInformation()), np.array([0.3, -0.2, 1.0, 0.0]), np.array([[4.0], [-4.0]]), 5
            )
        counts.append((ss.propagator_calls[0], seq.tolist(), ok.tolist()))
    assert counts[0] == counts[1] and counts[0][0] == 10


# ---------------------------------------------------------------------------- the index
def _acrobot_metric():
    acro = ob.CompoundStateSpace()
    acro.addSubspace(ob.SO2StateSpace(), 1.0)
    acro.addSubspace(ob.SO2StateSpace(), 1.0)
    v = ob.RealVectorStateSpace(2)
    b = ob.RealVectorBounds(2)
    b.setLow(-10)
    b.setHigh(10)
    v.setBounds(b)
    acro.addSubspace(v, 0.5)
    return EmbeddedMetric(StateMetric(acro)), [-math.pi, -math.pi, -10, -10], [math.pi, math.pi, 10, 10]


@pytest.mark.parametrize("rule", ["work", "sqrt"])
def test_ties_go_to_the_lowest_index_whatever_the_rebuild_rule(rule):
    """Points stored two and three times: the answer is the lowest active index at the least distance."""
    pytest.importorskip("scipy")
    em, lo, hi = _acrobot_metric()
    kd = KDNearestNeighbors(em, min_tail=32, tail_factor=1.0, rebuild_rule=rule)
    rng = np.random.default_rng(SEED)
    pts = np.zeros((0, 4))
    for _ in range(10):
        new = np.clip(rng.uniform(lo, hi) + rng.normal(scale=0.4, size=(60, 4)), lo, hi)
        again = pts[rng.integers(0, len(pts), 40)] if len(pts) else new[:20]  # duplicates of older points
        batch = np.vstack((new, again, new[:10]))
        kd.extend(batch)
        pts = np.vstack((pts, batch))
        for i in rng.integers(0, len(kd), 15):
            kd.deactivate(int(i))
        Q = np.vstack((rng.uniform(lo, hi, (30, 4)), pts[rng.integers(0, len(pts), 10)]))
        idx, dist = kd.nearest_many(Q)
        D = em.distance(pts[None], Q[:, None])
        D[:, ~kd.active] = np.inf
        np.testing.assert_array_equal(idx, np.argmin(D, axis=1))  # argmin: the first of equal minima
        np.testing.assert_allclose(dist, D.min(axis=1), rtol=1e-12)
    assert kd.rebuilds >= 1


def test_ties_in_a_ball_search_go_to_the_lowest_index():
    """A query the tree cannot certify with its candidates is settled by a ball search: scipy returns a
    single point's ball unsorted, so of the points stored six times over the lowest index must still win."""
    pytest.importorskip("scipy")
    em, lo, hi = _acrobot_metric()
    kd = KDNearestNeighbors(em, candidates=1, min_tail=0, tail_factor=0.01, rebuild_rule="sqrt")
    rng = np.random.default_rng(SEED)
    pts = rng.uniform(lo, hi, (400, 4))
    copies = np.vstack([pts[rng.permutation(len(pts))] for _ in range(6)])  # each point at six indices
    kd.extend(copies)
    kd.nearest_many(pts[:1])  # builds the tree over every point (too many points for the small brute force)
    assert kd.rebuilds == 1
    idx, dist = kd.nearest_many(pts)
    assert kd.ball_searches > 0
    D = em.distance(copies[None], pts[:, None])
    np.testing.assert_array_equal(idx, np.argmin(D, axis=1))  # the first (lowest) index of the equal copies
    np.testing.assert_array_equal(dist, 0.0)


def test_work_rule_rebuilds_by_the_queries_it_pays_for():
    """Few queries per stored point: fewer rebuilds than the sqrt rule; many: it still rebuilds."""
    pytest.importorskip("scipy")
    em, lo, hi = _acrobot_metric()
    rebuilds = {}
    for rule in ("work", "sqrt"):
        for queries in (2, 400):
            kd = KDNearestNeighbors(em, min_tail=64, rebuild_rule=rule)
            rng = np.random.default_rng(SEED)
            for _ in range(40):
                kd.extend(np.clip(rng.uniform(lo, hi) + rng.normal(scale=0.4, size=(200, 4)), lo, hi))
                kd.nearest_many(rng.uniform(lo, hi, (queries, 4)))
            rebuilds[rule, queries] = kd.rebuilds
    assert rebuilds["work", 2] < rebuilds["sqrt", 2]
    assert rebuilds["work", 400] >= rebuilds["work", 2] and rebuilds["work", 400] >= 5


def test_unknown_rebuild_rule_lists_the_rules():
    em, _, _ = _acrobot_metric()
    with pytest.raises(InvalidValueError, match="work, sqrt"):
        KDNearestNeighbors(em, rebuild_rule="never")


def _grow(make, budget, known_stops, monkeypatch, screen=True, reuse_ahead=True):
    from conftest import check_budget

    from ompl_taskspace.planners import RGRRT, RGRRTOptions

    ss, _ = make()
    # every set propagated: these mechanisms reuse propagated paths (extrapolated sets: test_rg_extrapolation.py)
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=SEED, extrapolate_sets=False))
    with monkeypatch.context() as m:
        m.setattr(RGRRT, "_known_stops", known_stops)
        m.setattr(RGRRT, "_reuse_ahead", reuse_ahead)
        if not screen:
            m.setattr(RGRRT, "_screen_for", lambda self, goal: None)
        ss.setPlanner(planner)
        ss.setup()
        planner.solve(check_budget(budget))
    arrays = [a.view.copy() for a in (planner.X, planner.parent, planner.U, planner.steps, planner.goal_dist)]
    return arrays, planner.index.states.view.copy(), planner.progress()


@pytest.mark.parametrize("make", [hand_acrobot, double_integrator], ids=["hand-acrobot", "double-integrator"])
def test_known_extension_stops_and_the_goal_screen_grow_the_same_tree(make, monkeypatch):
    """An extension from a path point whose next stored point is no nearer stops without propagating,
    and a plain GoalState is screened in numpy: the same tree and reachable points as propagating the
    step and asking OMPL's goal for every state, one propagation and one check fewer per known stop."""
    # without handing the step past a node to it (the test below), which would save some of these steps too
    tree, points, fast = _grow(make, 400, True, monkeypatch, reuse_ahead=False)
    tree_b, points_b, slow = _grow(make, 400, False, monkeypatch, screen=False, reuse_ahead=False)
    for a, b in zip(tree, tree_b, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(points, points_b)
    assert fast["known extension stops"] > 0 and slow["known extension stops"] == 0
    assert slow["propagations"] - fast["propagations"] == fast["known extension stops"]
    assert slow["collision checks"] - fast["collision checks"] == fast["known extension stops"]


@pytest.mark.parametrize("make", [hand_acrobot, double_integrator], ids=["hand-acrobot", "double-integrator"])
def test_a_step_propagated_past_a_new_node_is_its_first_state_of_that_control(make, monkeypatch):
    """The step of its control an extension propagated past a new node and did not keep (no nearer
    to the sample, or invalid) is the node's first state of that control: the same tree and reachable
    points as propagating it again, one propagation and one check fewer each."""
    tree, points, fast = _grow(make, 400, True, monkeypatch)
    tree_b, points_b, slow = _grow(make, 400, True, monkeypatch, reuse_ahead=False)
    for a, b in zip(tree, tree_b, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(points, points_b)
    saved = fast["reused path states"] - slow["reused path states"]
    assert saved > 0
    assert slow["propagations"] - fast["propagations"] == saved
    assert slow["collision checks"] - fast["collision checks"] == saved


def test_one_state_is_embedded_bit_for_bit_as_in_a_batch():
    """The plain-Python embedding of one state equals the numpy embedding of many, bit for bit
    (angles far outside [-pi, pi), exact multiples of pi, signed zeros, a zero-weight angle)."""
    ss, _ = hand_acrobot()
    rng = np.random.default_rng(SEED)
    X = np.vstack(
        (
            rng.uniform(-20.0, 20.0, (2000, 4)),
            [[math.pi, -math.pi, 0.0, -0.0], [3 * math.pi, -5 * math.pi, 1e-300, -1e-300], [-0.0, 0.0, 7.0, -7.0]],
        )
    )
    for weights in (None, np.array([0.5, 0.0, 2.0, 1.0])):
        em = EmbeddedMetric(StateMetric(ss.getStateSpace(), weights))
        one = np.array([em.embed(x) for x in X])
        np.testing.assert_array_equal(one.view(np.int64), em.embed(X).view(np.int64))


def test_goal_state_screen_equals_ompl_distance_to_rounding():
    """The numpy distance that screens a plain GoalState's candidates is OMPL's (angles outside
    [-pi, pi] included, where OMPL's SO2 rule is applied as it is)."""
    from conftest import check_budget

    from ompl_taskspace.planners import RGRRT, RGRRTOptions

    ss, goal = hand_acrobot()
    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=SEED))
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(check_budget(5))
    screen = planner._goal_screen
    assert screen is not None
    rng = np.random.default_rng(SEED)
    X = np.column_stack((rng.uniform(-4.0, 4.0, (300, 2)), rng.uniform(-9.0, 9.0, (300, 2))))
    sysm = planner.system
    state = sysm.space.allocState()
    exact = []
    for x in X:
        sysm.write(x, state)
        exact.append(goal.distanceGoal(state))
    np.testing.assert_allclose(screen(X), exact, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------- the per-node shortcuts (round 5b)
def _pendulum_planner():
    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup

    ss = make_setup(problem_spec("rg-family").make({"class": "pendulum", "member": "1"}, where="test"))
    planner = make_planner("rgrrt", ss, {"seed": str(SEED)})
    ss.setPlanner(planner)
    ss.setup()
    return ss, planner


@pytest.mark.parametrize("dynamics", ["closed-form pendulum", "ompl propagator"])
def test_paths_checked_in_one_batch_equal_separate_calls(dynamics):
    """propagate_reachable_paths: the states, validity and counts of one propagate_reachable_path per job
    (every computed state: a row is computed when the one before it was valid)."""
    rng = np.random.default_rng(SEED)
    for _ in range(10 if dynamics == "closed-form pendulum" else 1):
        x, y = rng.uniform([-3, -6], [3, 6]), rng.uniform([-3, -6], [3, 6])
        results = []
        for together in (True, False):
            if dynamics == "ompl propagator":  # fast controls leave the speed bound on the way
                ss, _ = double_integrator(speed_limit=0.35)
                ss.setup()
                system = System(ss.getSpaceInformation())
                x, y = np.array([0.3, 0.4, 0.3, -0.2]), np.array([0.6, 0.5, -0.3, 0.3])
                U = np.array([[1.0, 1.0], [-1.0, 1.0], [1.0, -1.0]])
            else:
                _, planner = _pendulum_planner()
                system = planner.system
                U = np.array([[-1.5], [0.7], [1.5]])
            jobs = [(x, U[:2], 5), (y, U[2:], 3)]
            if together:
                out = reachability.propagate_reachable_paths(system, jobs, {"propagation": 0.0, "validity": 0.0})
            else:
                out = [propagate_reachable_path(system, *job) for job in jobs]
            paths = []
            for seq, ok in out:
                computed = np.vstack([np.ones((1, ok.shape[1]), bool), ok[:-1]])
                paths.append((seq[computed].tolist(), ok.tolist()))
            results.append((paths, system.propagations, system.validity_checks))
        assert results[0] == results[1]
        assert results[0][1] > 0


def test_small_queries_by_brute_force_give_the_trees_answers(monkeypatch):
    """A query of few query-point pairs skips the k-d tree: the same index (ties: the lowest) and distance."""
    pytest.importorskip("scipy")
    from ompl_taskspace.planners import nearest

    em, lo, hi = _acrobot_metric()
    rng = np.random.default_rng(SEED)
    pts = np.clip(rng.uniform(lo, hi, (700, 4)) + rng.normal(scale=0.3, size=(700, 4)), lo, hi)
    pts = np.vstack((pts, pts[rng.integers(0, 700, 200)]))  # duplicates: ties
    Q = np.vstack((rng.uniform(lo, hi, (20, 4)), pts[rng.integers(0, 900, 20)]))
    assert 2 * len(pts) * 4 <= nearest._SMALL_BRUTE  # two queries at a time: below the rule's bound
    answers = []
    for small in (True, False):
        with monkeypatch.context() as m:
            if not small:
                m.setattr(nearest, "_SMALL_BRUTE", 0)
            kd = KDNearestNeighbors(em, min_tail=32, rebuild_rule="sqrt")
            kd.extend(pts[:600])
            kd.nearest_many(pts[:50])  # builds the tree
            kd.extend(pts[600:])  # a tail
            for i in range(0, 900, 7):
                kd.deactivate(i)
            got = [kd.nearest_many(Q[i : i + 2]) for i in range(0, len(Q), 2)]
            answers.append(([g[0].tolist() for g in got], [g[1].tolist() for g in got]))
            assert kd._tree is not None
    assert answers[0] == answers[1]


def test_state_region_goal_batch_distance_equals_the_layouts_difference():
    """goal_batch_distance on a StateRegionGoal: bit for bit StateLayout.difference's arithmetic."""
    ss, planner = _pendulum_planner()
    goal = ss.getProblemDefinition().getGoal()
    batch = reachability.goal_batch_distance(goal, lambda x: 0.0)
    rng = np.random.default_rng(SEED)
    X = rng.uniform([-9, -8], [9, 8], (200, 2))  # angles beyond +-pi too
    d = goal.layout.difference(X, goal.center) * goal.weights
    np.testing.assert_array_equal(batch(X), np.sqrt(np.einsum("ij,ij->i", d, d)))
