"""BoundingRRT (issue 8): invariants of its plans on the bounding problem, with fixed seeds.

Path starts at the start and ends in the goal, every edge re-propagates through OMPL to its stored
state, every state is valid, controls are within bounds, the same seed gives the same plan, and
the ablations (no reachability guidance, no task-space bias, neither) run through the registry. The
planner and its ablations also run on a hand-built ``oc.SimpleSetup`` with a user's task space.
"""

from __future__ import annotations

import numpy as np
import pytest
from control_setups import check_path, double_integrator, read_double_integrator
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners.bounding_rrt import BoundingRRT, BoundingRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup, numpy_validity
from ompl_taskspace.spaces.conversions import Buffer

#: a goal one or two bounds ahead keeps the tests short
GOAL_X = 0.12


@pytest.fixture(scope="module")
def problem():
    return make_problem("bounding", {"terrain": "flat", "goal_x": GOAL_X})


def _plan(problem, options: BoundingRRTOptions, time: float = 30.0):
    ss = make_setup(problem)
    info = problem.extras["bounding"]
    planner = BoundingRRT(
        ss.getSpaceInformation(),
        problem.task_space,
        info["goal_task"],
        info["goal_state"],
        options,
        dynamics=problem.dynamics,
        validity=numpy_validity(ss),
    )
    ss.setPlanner(planner)
    status = ss.solve(time)
    return ss, planner, status


def _path(ss, problem):
    path = ss.getSolutionPath()
    layout = problem.layout
    states = [layout.to_numpy(path.getState(i)) for i in range(path.getStateCount())]
    ubuf = Buffer(ss.cspace)
    controls = [ubuf.read(path.getControl(i)).copy() for i in range(path.getControlCount())]
    durations = [path.getControlDuration(i) for i in range(path.getControlCount())]
    return states, controls, durations


def test_full_planner_plan_invariants(problem):
    ss, planner, status = _plan(problem, BoundingRRTOptions(seed=3))
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    _check_plan(ss, planner, problem)


def _check_plan(ss, planner, problem):
    states, controls, durations = _path(ss, problem)
    assert np.array_equal(states[0], problem.start)
    assert states[-1][0] >= GOAL_X  # the body is past the goal line
    si = ss.getSpaceInformation()
    layout = problem.layout
    low, high = problem.dynamics.control_low, problem.dynamics.control_high
    a, b = layout.alloc_state(), layout.alloc_state()
    control = ss.cspace.allocControl()
    ubuf = Buffer(ss.cspace)
    for x0, u, d, x1 in zip(states[:-1], controls, durations, states[1:], strict=True):
        assert np.all(u >= low) and np.all(u <= high)
        assert d == pytest.approx(1.0)  # one primitive per control step
        layout.from_numpy(x0, a)
        ubuf.write(u, control)
        si.propagate(a, control, 1, b)
        assert np.array_equal(layout.to_numpy(b), x1)  # every edge re-propagates exactly
        assert si.isValid(b)
    stats = planner.progress()
    assert stats["graph states"] == planner.tree_size >= len(states)
    assert stats["primitives"] >= stats["graph motions"]
    assert stats["distance covered mm"] >= 1000 * GOAL_X


def test_body_feet_task_space_is_the_body_and_pinocchios_feet(problem):
    from ompl_taskspace.spaces.bounding_task_space import BodyFeetTaskSpace

    space, goal = problem.extras["bounding"]["task_spaces"]["body_feet"]
    assert isinstance(space, BodyFeetTaskSpace) and space.dimension == 5
    cd = problem.dynamics.contact
    rng = np.random.default_rng(0)
    X = np.tile(problem.start, (20, 1))
    X[:, :7] += rng.uniform(-0.6, 0.6, (20, 7))
    Y = space.project_batch(X)
    for x, y in zip(X, Y, strict=True):
        cd.update_kinematics(x[:7], x[7:])  # Pinocchio's forward kinematics, frame by frame
        want = [cd.foot_position(leg)[0] - x[0] for leg in ("back", "front")]
        assert np.array_equal(y[:3], x[:3])
        assert y[3:] == pytest.approx(want, abs=1e-12)
        assert np.array_equal(space.project(x), y)
    J = space.jacobian(X[0])
    assert J.shape == (5, 7) and np.allclose(J[:3, :3], np.eye(3), atol=1e-8)
    # the goal point: the body's goal with the feet standing as at the start
    body, body_goal = problem.extras["bounding"]["task_spaces"]["body"]
    assert body is problem.task_space
    assert np.array_equal(goal[:3], body_goal)
    assert goal[3:] == pytest.approx(space.project(problem.start)[3:])
    low, high = space.bounds
    assert np.all(low <= goal) and np.all(goal <= high)
    assert np.array_equal(low[:3], body.low) and np.array_equal(high[:3], body.high)
    with pytest.raises(InvalidValueError, match="5 values"):
        BodyFeetTaskSpace(low[:3], high[:3])


def test_full_planner_in_the_body_feet_task_space(problem):
    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {"seed": "3"})  # the default task space
    assert planner.task_space is problem.extras["bounding"]["task_spaces"]["body_feet"][0]
    assert planner.parameters()["task space"] == planner.task_space.name
    ss.setPlanner(planner)
    assert ss.solve(30.0) == ob.PlannerStatus.EXACT_SOLUTION
    _check_plan(ss, planner, problem)
    # without the task-space bias the log says so, whatever task space was given
    off = make_planner("bounding_rrt", make_setup(problem), {"task_space_bias": "false"})
    assert off.parameters()["task space"] == "off (state space)"


def test_task_space_choice_is_checked_against_the_problem():
    from ompl_taskspace.core.exceptions import InvalidValueError as Invalid

    fresh = make_problem("bounding", {"terrain": "flat", "goal_x": GOAL_X})
    ss = make_setup(fresh)
    with pytest.raises(Invalid, match="one of body, body_feet"):
        make_planner("bounding_rrt", ss, {"task_space": "feet"})
    body = make_planner("bounding_rrt", ss, {"task_space": "body"})
    assert body.task_space is fresh.task_space
    assert body.parameters()["task space"] == "body (x, z, pitch)"
    del fresh.extras["bounding"]["task_spaces"]  # a bounding problem built without them
    assert make_planner("bounding_rrt", ss, {"task_space": "body"}).task_space is fresh.task_space
    with pytest.raises(PlannerError, match=r"no task space 'body_feet'; it has: body \(set task_space\)"):
        make_planner("bounding_rrt", ss)  # the default needs the feet


def test_same_seed_same_plan(problem):
    ss1, _, s1 = _plan(problem, BoundingRRTOptions(seed=5))
    ss2, _, s2 = _plan(problem, BoundingRRTOptions(seed=5))
    assert s1 == s2 == ob.PlannerStatus.EXACT_SOLUTION
    p1, p2 = _path(ss1, problem), _path(ss2, problem)
    assert len(p1[0]) == len(p2[0])
    for a, b in zip(p1[0], p2[0], strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize(
    "params",
    [
        {"reachability": "false"},
        {"task_space_bias": "false"},
        {"reachability": "false", "task_space_bias": "false", "extend_controls": "3"},
        {"control_sequence": "random"},
        {"reachability": "false", "control_sequence": "random"},
    ],
)
def test_ablations_run_through_the_registry(problem, params):
    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {**params, "seed": "1"})
    assert planner.getName() == "BoundingRRT"
    ss.setPlanner(planner)
    status = ss.solve(3.0)
    assert status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION)
    stats = planner.progress()
    assert stats["graph states"] >= 1 and stats["primitives"] >= 1
    if params.get("reachability") == "false":
        assert stats["reachable points"] == 0 and stats["rejected samples"] == 0


def test_planner_needs_the_bounding_problem():
    ss = make_setup(make_problem("pendulum"))
    with pytest.raises(PlannerError, match="bounding"):
        make_planner("bounding_rrt", ss)


def test_a_used_up_set_is_refilled_when_a_sample_selects_its_node(problem):
    options = BoundingRRTOptions(seed=2, lazy=True, extremes=False, sampled_controls=1, exhausted_refills=1)
    ss, planner, _ = _plan(problem, options, time=0.5)
    planner.clear()
    planner._threshold, planner._goal = 1e-9, planner.goal_distance_fn()
    root = planner._add_node(problem.start, -1, None)
    planner._guided_step(planner.goal_task.copy())  # the root's set of one primitive, used at once
    assert planner.tree_size == 2 and planner._live[root] == 0
    at_root = planner._point(problem.start)
    planner._guided_step(at_root)  # the root, used up: one new primitive, then the sample again
    stats = planner.progress()
    assert stats["refills"] == 1 and stats["primitives"] == 2 and stats["rejected samples"] == 1
    planner._live[root] = 0  # used up again (whatever the new primitive did)
    planner._guided_step(at_root)  # at most exhausted_refills per node: rejected, no primitive
    stats = planner.progress()
    assert stats["refills"] == 1 and stats["primitives"] == 2 and stats["rejected samples"] == 2
    with pytest.raises(InvalidValueError, match="exhausted_refills"):
        BoundingRRTOptions(exhausted_refills=-1)


def test_options_are_validated():
    from ompl_taskspace.core.exceptions import InvalidValueError

    with pytest.raises(InvalidValueError):
        BoundingRRTOptions(goal_bias=1.5)
    with pytest.raises(InvalidValueError):
        BoundingRRTOptions(extend_controls=0)
    with pytest.raises(InvalidValueError):
        BoundingRRTOptions(sampled_controls=-1)
    with pytest.raises(InvalidValueError, match="extremes"):
        BoundingRRTOptions(extremes="no")


def test_an_empty_reachable_set_is_refused(problem):
    empty = {"extremes": "false", "sampled_controls": "0"}
    with pytest.raises(InvalidValueError, match="at least one: extremes, grid_points or sampled_controls"):
        make_planner("bounding_rrt", make_setup(problem), empty)
    # without the guidance there are no reachable sets
    assert make_planner("bounding_rrt", make_setup(problem), {**empty, "reachability": "false"})


@pytest.mark.parametrize(
    "lazy, extremes, sampled, exhausted",
    [(False, True, 4, 0), (True, True, 4, 0), (True, False, 6, 0), (True, False, 6, 2), (True, False, 1, 8)],
    ids=["eager", "lazy", "lazy-random", "lazy-random-exhausted", "lazy-one-at-a-time"],
)
def test_reachable_sets_are_accounted_for(problem, lazy, extremes, sampled, exhausted):
    """Every primitive simulated with the guidance is a reachable-set primitive or a refill's."""
    options = BoundingRRTOptions(
        seed=3, lazy=lazy, extremes=extremes, sampled_controls=sampled, exhausted_refills=exhausted
    )
    ss, planner, status = _plan(problem, options)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    _check_plan(ss, planner, problem)
    stats = planner.progress()
    sets, refills = stats["reachable sets"], stats["refills"]
    per_refill = planner.controls.sampled or 1
    assert planner.controls.size == (8 if extremes else 0) + options.sampled_controls  # 3 primitive parameters
    assert stats["primitives"] == sets * planner.controls.size + refills * per_refill
    owners = set(planner.index.owner.view.tolist())
    assert owners <= planner._expanded and len(planner._expanded) == sets
    # each node's count of unused valid reachable points is the index's
    index = planner.index
    active = index.nn.active[index.entry.view]
    for node in owners:
        assert planner._live[node] == int(active[index.owner.view == node].sum())
    assert all(n <= exhausted for n in planner._exhausted.values())
    # eager: every node outside the goal has its set; lazy: only those a sample selected
    outside = int((planner.goal_dist.view > planner._threshold).sum())
    if lazy:
        assert 1 <= sets <= outside
    else:
        assert sets == outside


def test_lazy_reachable_sets_are_simulated_on_a_nodes_first_selection(problem):
    ss, planner, _ = _plan(problem, BoundingRRTOptions(seed=2, lazy=True, sampled_controls=4), time=0.5)
    planner.clear()
    planner._threshold, planner._goal = 1e-9, planner.goal_distance_fn()
    root = planner._add_node(problem.start, -1, None)
    assert planner.progress()["primitives"] == 0  # nothing simulated when the node is added
    sample = planner.goal_task.copy()  # ahead of the root, the only node
    planner._guided_step(sample)
    stats = planner.progress()
    assert stats["reachable sets"] == 1 and planner._expanded == {root}
    assert stats["primitives"] == planner.controls.size
    # the sample was looked up again among the new points and grew the tree by one of them: a
    # node with no set yet
    assert planner.tree_size == 2 and stats["rejected samples"] == 0
    assert planner.index.owner.view.tolist() == [root] * planner.index.n_reachable
    planner._guided_step(planner._point(problem.start))  # the root's own point: no second set
    assert planner.progress()["reachable sets"] == 1 and planner.progress()["rejected samples"] == 1
    planner._guided_step(planner._point(planner.X[1]))  # the child's first selection: its set
    assert planner.progress()["reachable sets"] == 2 and planner._expanded == {0, 1}
    with pytest.raises(InvalidValueError, match="lazy"):
        BoundingRRTOptions(lazy=1)
    assert make_planner("bounding_rrt", make_setup(problem), {"lazy": "true"}).options.lazy is True


# ---------------------------------------------------------------------------- any user's setup
class _PositionTaskSpace:
    """The double integrator's position ``(x, y)``: a task space as BoundingRRT reads one."""

    name = "position"
    bounds = (np.zeros(2), np.ones(2))

    def project(self, x):
        return np.asarray(x, dtype=float)[:2]

    def project_batch(self, X):
        return np.asarray(X, dtype=float)[:, :2]


def test_full_planner_on_a_hand_built_setup():
    """No package problem: OMPL's own propagator and validity checker, a GoalState, a user's task space.

    (Seeded: on this double integrator about half the seeds reach the goal ball within 8 s, with
    either control sequence.)
    """
    ss, goal = double_integrator()
    planner = BoundingRRT(
        ss.getSpaceInformation(), _PositionTaskSpace(), [0.9, 0.9], [0.9, 0.9, 0.0, 0.0], BoundingRRTOptions(seed=4)
    )
    assert planner.dynamics is None and planner.validity is None  # si.propagate / si.isValid
    ss.setPlanner(planner)
    assert ss.solve(30.0) == ob.PlannerStatus.EXACT_SOLUTION
    path = ss.getSolutionPath()
    assert np.array_equal(read_double_integrator(path.getState(0)), [0.1, 0.1, 0.0, 0.0])
    check_path(ss.getSpaceInformation(), goal, path, read_double_integrator)
    assert planner.stats["reachable sets"] > 0 and planner.stats["distance covered mm"] > 0


@pytest.mark.parametrize(
    "params",
    [{"reachability": False}, {"task_space_bias": False}, {"reachability": False, "task_space_bias": False}],
    ids=["noRG", "noTS", "neither"],
)
def test_ablations_on_a_hand_built_setup(params):
    """Each ablation grows a valid tree on the user's setup; its path (exact or not) re-propagates."""
    ss, goal = double_integrator()
    planner = BoundingRRT(
        ss.getSpaceInformation(),
        _PositionTaskSpace(),
        [0.9, 0.9],
        [0.9, 0.9, 0.0, 0.0],
        BoundingRRTOptions(seed=3, **params),
    )
    ss.setPlanner(planner)
    status = ss.solve(1.0)
    assert status in (ob.PlannerStatus.EXACT_SOLUTION, ob.PlannerStatus.APPROXIMATE_SOLUTION)
    assert planner.tree_size > 10
    path = ss.getSolutionPath()
    assert np.array_equal(read_double_integrator(path.getState(0)), [0.1, 0.1, 0.0, 0.0])
    exact = status == ob.PlannerStatus.EXACT_SOLUTION
    check_path(ss.getSpaceInformation(), goal, path, read_double_integrator, exact_in_goal=exact)


def test_a_goal_point_of_the_wrong_size_is_refused():
    ss, _ = double_integrator()
    planner = BoundingRRT(ss.getSpaceInformation(), _PositionTaskSpace(), [0.9, 0.9, 0.0], [0.9, 0.9, 0.0, 0.0])
    ss.setPlanner(planner)
    with pytest.raises(PlannerError, match="goal_task has 3 values; the task space has 2"):
        ss.setup()


def test_a_start_with_no_valid_primitive_is_reported_with_the_reasons(caplog):
    """Friction 0.2, hop-and-settle bounds: every bound from the standing start slips at touchdown; the
    warning says so. (Chaining bounds land their feet with impulses normal to the ground: they do not.)"""
    slippery = make_problem("bounding", {"terrain": "flat", "goal_x": GOAL_X, "friction": 0.2, "settle": "true"})
    with caplog.at_level("WARNING", logger="ompl_taskspace.planners"):
        ss, planner, status = _plan(slippery, BoundingRRTOptions(seed=1), time=1.0)
    assert status == ob.PlannerStatus.TIMEOUT and planner.tree_size == 1
    messages = [r.getMessage() for r in caplog.records]
    n = planner.stats["primitives"]
    assert n > 0 and any(f"all {n} primitives simulated from the start were invalid (slip" in m for m in messages)


def test_the_warning_needs_no_outcome_counts_from_the_dynamics(caplog):
    """A user's setup whose every motion is invalid: the warning, without reasons."""
    ss, _ = double_integrator(speed_limit=0.0)  # the start is at rest; any control moves it
    planner = BoundingRRT(
        ss.getSpaceInformation(), _PositionTaskSpace(), [0.9, 0.9], [0.9, 0.9, 0.0, 0.0], BoundingRRTOptions(seed=3)
    )
    ss.setPlanner(planner)
    with caplog.at_level("WARNING", logger="ompl_taskspace.planners"):
        assert ss.solve(0.5) == ob.PlannerStatus.TIMEOUT
    n = planner.stats["primitives"]
    assert any(r.getMessage().startswith(f"BoundingRRT: all {n} primitives simulated from the start were invalid;")
               for r in caplog.records)  # fmt: skip


# ---------------------------------------------------------------------------- node controls
def test_radical_inverse_mirrors_the_digits():
    from ompl_taskspace.planners.reachability import radical_inverse

    assert [radical_inverse(k, 2) for k in range(8)] == [0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875]
    assert radical_inverse(4, 3) == pytest.approx(1 / 3 + 1 / 9)  # 4 = 11 in base 3
    assert radical_inverse(7, 5) == pytest.approx(2 / 5 + 1 / 25)  # 7 = 12 in base 5
    with pytest.raises(InvalidValueError):
        radical_inverse(3, 1)


def test_a_nodes_halton_controls_spread_over_the_box():
    """Along the axis of base b the first b^j controls of a node are b^j evenly spaced values (cyclically)."""
    from ompl_taskspace.planners.reachability import NodeControls

    low, high = np.array([0.3, 0.2, -0.15]), np.array([1.2, 0.8, 0.3])
    nc = NodeControls(low, high, "halton")
    rng = np.random.default_rng(7)
    U = nc.draw(4, 25, rng)
    assert U.shape == (25, 3) and np.all(U >= low) and np.all(U <= high)
    assert nc.drawn(4) == 25 and nc.drawn(5) == 0
    for axis, count in ((0, 4), (0, 16), (1, 9), (2, 25)):  # bases 2, 3, 5
        u = np.sort((U[:count, axis] - low[axis]) / (high[axis] - low[axis]))
        gaps = np.diff(np.append(u, u[0] + 1.0))
        assert gaps == pytest.approx(np.full(count, 1.0 / count))
    # independent draws clump: the widest gap of 16 is far above 1/16 (seeded)
    R = NodeControls(low, high, "random").draw(4, 16, np.random.default_rng(7))
    r = np.sort((R[:, 0] - low[0]) / (high[0] - low[0]))
    assert np.max(np.diff(np.append(r, r[0] + 1.0))) > 2.0 / 16


def test_a_nodes_sequence_continues_across_draws_and_other_nodes():
    from ompl_taskspace.planners.reachability import NodeControls

    low, high = np.zeros(2), np.array([1.0, 2.0])
    a, b = NodeControls(low, high, "halton"), NodeControls(low, high, "halton")
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    first = a.draw(0, 3, rng_a)
    other = a.draw(1, 2, rng_a)  # another node draws its own offset in between
    rest = a.draw(0, 5, rng_a)
    assert np.allclose(np.vstack((first, rest)), b.draw(0, 8, rng_b))
    assert np.allclose(a.given(0), b.given(0)) and a.given(1).shape == (2, 2) and a.given(2).shape == (0, 2)
    assert not np.allclose(other, first[:2])  # nodes have their own offsets
    state = rng_a.bit_generator.state
    assert a.draw(0, 0, rng_a).shape == (0, 2) and rng_a.bit_generator.state == state  # nothing drawn
    a.clear()
    assert a.drawn(0) == 0


def test_each_halton_control_alone_is_uniform():
    """Over many nodes a node's k-th control is uniform in the box (the offset is): its mean and spread."""
    from ompl_taskspace.planners.reachability import NodeControls

    nc = NodeControls(np.array([-1.0]), np.array([3.0]), "halton")
    rng = np.random.default_rng(11)
    third = np.array([nc.draw(n, 3, rng)[2, 0] for n in range(4000)])
    assert third.mean() == pytest.approx(1.0, abs=0.06)
    assert third.std() == pytest.approx(4.0 / np.sqrt(12.0), rel=0.05)


def test_random_node_controls_are_independent_uniform_draws():
    from ompl_taskspace.planners.reachability import NodeControls

    low, high = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    U = NodeControls(low, high, "random").draw(9, 4, np.random.default_rng(5))
    assert np.array_equal(U, np.random.default_rng(5).uniform(low, high, size=(4, 2)))
    with pytest.raises(InvalidValueError, match="halton, random"):
        NodeControls(low, high, "sobol")


@pytest.mark.parametrize("reachability", [True, False], ids=["guided", "noRG"])
def test_halton_primitives_are_each_nodes_own_sequence(problem, reachability):
    """Every random primitive the search simulated came from its node's sequence; the plan's invariants hold."""
    options = BoundingRRTOptions(seed=3, control_sequence="halton", reachability=reachability)
    ss, planner, status = _plan(problem, options)
    assert status == ob.PlannerStatus.EXACT_SOLUTION
    _check_plan(ss, planner, problem)
    stats = planner.progress()
    drawn = sum(planner.node_controls.drawn(n) for n in range(planner.tree_size))
    assert drawn == stats["primitives"] - stats["reachable sets"] * len(planner.controls.fixed)
    # every edge's primitive is one of those its parent was given
    nc = planner.node_controls
    for child in range(1, planner.tree_size):
        given = nc.given(int(planner.parent[child]))
        assert np.any(np.all(np.abs(given - planner.U[child]) < 1e-12, axis=1))
    with pytest.raises(InvalidValueError, match="control_sequence"):
        BoundingRRTOptions(control_sequence="sobol")
    planner = make_planner("bounding_rrt", make_setup(problem), {"control_sequence": "halton"})
    assert planner.options.control_sequence == "halton"


def test_the_ablations_plans_are_measured_too(problem):
    """Without reachability guidance the goal node comes from a plain step: its plan's counters are made as
    the guided planner's are (they were 0 before: only a guided step kept the goal node)."""
    from conftest import check_budget

    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {"seed": "3", "reachability": "false"})
    ss.setPlanner(planner)
    assert ss.solve(check_budget(2000)) == ob.PlannerStatus.EXACT_SOLUTION
    stats = planner.progress()
    assert stats["plan motion ms"] > 0 and stats["plan speed mm per s"] > 0


def test_plan_counters_measure_the_plan_they_name(problem):
    """``plan motion ms``, ``plan speed mm per s``, ``plan slow nodes pct``: the plan's, re-simulated."""
    from conftest import check_budget

    from ompl_taskspace.locomotion.bounding.plan_record import record_plan
    from ompl_taskspace.planners.bounding_rrt import SLOW_SPEED

    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {"seed": "3"})
    ss.setPlanner(planner)
    assert planner.progress()["plan motion ms"] == 0  # no plan yet
    assert ss.solve(check_budget(300)) == ob.PlannerStatus.EXACT_SOLUTION
    counters = planner.progress()
    states, controls, _ = _path(ss, problem)
    seconds = sum(r.duration for r in record_plan(problem, states, controls, record=False))
    assert counters["plan motion ms"] == round(1000 * seconds)
    assert counters["plan speed mm per s"] == round(1000 * (states[-1][0] - states[0][0]) / seconds)
    speeds = [np.hypot(x[7], x[8]) for x in states[1:]]
    assert counters["plan slow nodes pct"] == round(100 * sum(s < SLOW_SPEED for s in speeds) / len(speeds))
    assert counters["plan node speed mm per s"] == round(1000 * float(np.median(speeds)))
    assert planner.progress() == counters  # measured once per solution
