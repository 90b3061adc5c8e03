"""OMPL spaces: numpy <-> OMPL conversions, angle wrapping, distances, task-space projections.

The conversions go through OMPL's serialization into a numpy buffer; the tests compare them with
the bindings' element access (``state[i]``, ``state[k].value``), which is independent of it.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ompl import base as ob
from ompl import control as oc

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots import make_acrobot, make_car, make_passive_arm, make_pendulum, make_planar_arm
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer, from_numpy, to_numpy
from ompl_taskspace.spaces.state_space import StateLayout, control_space
from ompl_taskspace.spaces.task_space import FunctionTaskSpace, PlanarEndEffector, TaskSpaceProjection

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True)
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)


@functools.cache
def layouts():
    """Built on first use, not at import: setting up a real-vector space of more than two
    dimensions creates OMPL's RNG (its random default projection), after which
    ``ou.RNG.setSeed`` in test_setup.py could no longer take effect."""
    return {
        "arm_rv": StateLayout(make_planar_arm(6).dofs),
        "arm_so2": StateLayout(make_planar_arm(3, joint_limit=math.inf).dofs),
        "arm_dynamic": StateLayout(make_planar_arm(4).dofs, velocities=True, velocity_weight=0.3),
        "pendulum": StateLayout(make_pendulum().dofs, velocities=True),
        "acrobot": StateLayout(make_acrobot().dofs, velocities=True, velocity_weight=0.7),
        "passive_arm": StateLayout(make_passive_arm(4).dofs, velocities=True),
        "car": StateLayout(make_car(bounds=(-2.0, 3.0, 1.0, 4.0)).dofs),
    }


LAYOUT_NAMES = ["arm_rv", "arm_so2", "arm_dynamic", "pendulum", "acrobot", "passive_arm", "car"]


def _element_values(layout, state):
    """Coordinates of an OMPL state read element by element (no serialization)."""
    if len(layout.groups) == 1 and layout.groups[0].kind == "rv":
        return np.array([state[i] for i in range(layout.dim)])
    out = []
    for k, g in enumerate(layout.groups):
        sub = state[k]
        if g.kind == "so2":
            out.append(sub.value)
        else:
            out += [sub[i] for i in range(g.stop - g.start)]
    return np.array(out)


def _uniform(layout, rng, size=None):
    return layout.sample_uniform(rng, size)


# ---------------------------------------------------------------------------- raw OMPL spaces
@SETTINGS
@given(st.lists(finite, min_size=1, max_size=40))
def test_real_vector_round_trip(values):
    n = len(values)
    space = ob.RealVectorStateSpace(n)
    space.setBounds(-1e7, 1e7)
    space.setup()
    state = space.allocState()
    x = np.array(values)
    from_numpy(space, x, state)
    np.testing.assert_array_equal([state[i] for i in range(n)], x)
    np.testing.assert_array_equal(to_numpy(space, state), x)


@SETTINGS
@given(
    st.floats(-50, 50, allow_nan=False),
    st.lists(finite, min_size=1, max_size=6),
    st.floats(-50, 50, allow_nan=False),
)
def test_compound_so2_real_vector_round_trip(angle1, values, angle2):
    rv = ob.RealVectorStateSpace(len(values))
    rv.setBounds(-1e7, 1e7)
    space = ob.CompoundStateSpace()
    space.addSubspace(ob.SO2StateSpace(), 1.0)
    space.addSubspace(rv, 0.5)
    space.addSubspace(ob.SO2StateSpace(), 1.0)
    space.setup()
    state = space.allocState()
    x = np.array([angle1, *values, angle2])
    buf = Buffer(space)
    assert buf.size == len(values) + 2
    buf.write(x, state)
    assert state[0].value == angle1  # serialization does not wrap
    assert state[2].value == angle2
    np.testing.assert_array_equal([state[1][i] for i in range(len(values))], values)
    np.testing.assert_array_equal(buf.read(state), x)
    # writing element-wise is seen by the buffer read
    state[1][0] = 42.0
    assert buf.read(state)[1] == 42.0


def test_buffer_read_is_a_reused_view_and_to_numpy_a_copy():
    layout = layouts()["acrobot"]
    buf = layout.buffer()
    s1 = layout.alloc_state(np.array([0.1, 0.2, 0.3, 0.4]))
    s2 = layout.alloc_state(np.array([1.0, 2.0, 3.0, 4.0]))
    view = buf.read(s1)
    assert buf.read(s2) is view
    np.testing.assert_array_equal(view, [1.0, 2.0, 3.0, 4.0])
    copy = layout.to_numpy(s1)
    layout.from_numpy(np.zeros(4), s1)
    np.testing.assert_array_equal(copy, [0.1, 0.2, 0.3, 0.4])


def test_buffer_rejects_empty_spaces():
    with pytest.raises(OmplTaskspaceError):
        Buffer(ob.CompoundStateSpace())


# ---------------------------------------------------------------------------- layouts
def test_layout_structure():
    assert list(layouts()) == LAYOUT_NAMES
    assert isinstance(layouts()["arm_rv"].space, ob.RealVectorStateSpace)
    assert [g.kind for g in layouts()["arm_so2"].groups] == ["so2"] * 3
    assert [g.kind for g in layouts()["pendulum"].groups] == ["so2", "rv"]
    assert [g.kind for g in layouts()["acrobot"].groups] == ["so2", "so2", "rv"]
    assert [g.kind for g in layouts()["car"].groups] == ["rv", "so2"]
    assert layouts()["arm_dynamic"].dim == 8 and layouts()["arm_dynamic"].n_positions == 4
    car = layouts()["car"]
    np.testing.assert_array_equal(car.low, [-2.0, 1.0, -math.pi])
    np.testing.assert_array_equal(car.high, [3.0, 4.0, math.pi])
    pend = layouts()["pendulum"]
    np.testing.assert_array_equal(pend.high, [math.pi, 8.0])
    assert pend.names == ["joint0", "joint0/velocity"]
    # OMPL's bounds are the layout's
    rv = car.space.getSubspace(0)
    assert list(rv.getBounds().low) == [-2.0, 1.0] and list(rv.getBounds().high) == [3.0, 4.0]


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_layout_round_trip_and_element_access(name):
    layout = layouts()[name]
    rng = np.random.default_rng(7)
    for x in _uniform(layout, rng, 20):
        state = layout.alloc_state(x)
        np.testing.assert_array_equal(layout.to_numpy(state), x)
        np.testing.assert_array_equal(_element_values(layout, state), x)
        assert layout.space.satisfiesBounds(state)
        assert layout.satisfies_bounds(x)


@SETTINGS
@given(st.sampled_from(LAYOUT_NAMES), st.lists(st.floats(0.0, 1.0), min_size=12, max_size=12))
def test_layout_round_trip_hypothesis(name, unit):
    """Any in-bounds state (bounds included) survives numpy -> OMPL -> numpy unchanged."""
    layout = layouts()[name]
    t = np.array(unit[: layout.dim])
    x = layout.low + t * (layout.high - layout.low)
    x[layout.angle_mask] = np.minimum(x[layout.angle_mask], math.pi - 1e-12)  # SO2 is [-pi, pi)
    state = layout.alloc_state(x)
    np.testing.assert_array_equal(layout.to_numpy(state), x)
    np.testing.assert_array_equal(_element_values(layout, state), x)
    assert layout.space.satisfiesBounds(state)


def test_layout_rejects_unbounded_linear_coordinates_and_bad_velocity_limits():
    from ompl_taskspace.robots.robot import Dof

    free = Dof("slider", "linear", -math.inf, math.inf, 1.0, 1.0)
    with pytest.raises(InvalidValueError, match="slider"):
        StateLayout([free])
    assert StateLayout([free], position_bounds={"slider": (-1.0, 2.0)}).high[0] == 2.0
    with pytest.raises(InvalidValueError, match="velocity_limit"):
        StateLayout(make_pendulum().dofs, velocities=True, velocity_limit=0.0)
    with pytest.raises(InvalidValueError, match="velocity_weight"):
        StateLayout(make_pendulum().dofs, velocities=True, velocity_weight=0.0)


# ---------------------------------------------------------------------------- wrapping
@SETTINGS
@given(st.lists(st.floats(-1e4, 1e4, allow_nan=False), min_size=3, max_size=3))
def test_wrap_into_half_open_interval_and_agree_with_ompl_so2(angles):
    layout = layouts()["arm_so2"]
    x = np.array(angles)
    w = layout.wrap(x.copy())
    assert np.all((w >= -math.pi) & (w < math.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-9)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-9)
    so2 = ob.SO2StateSpace()
    s = so2.allocState()
    for a, b in zip(x, w, strict=True):
        s.value = float(a)
        so2.enforceBounds(s)
        diff = (s.value - b + math.pi) % (2 * math.pi) - math.pi
        assert abs(diff) < 1e-9


def test_wrap_boundaries_and_linear_coordinates_untouched():
    layout = layouts()["pendulum"]
    x = np.array([[math.pi, 100.0], [-math.pi, -5.0], [3 * math.pi, 0.0], [2 * math.pi, 1.0]])
    w = layout.wrap(x.copy())
    np.testing.assert_allclose(w[:, 0], [-math.pi, -math.pi, -math.pi, 0.0], atol=1e-12)
    np.testing.assert_array_equal(w[:, 1], x[:, 1])  # velocities are not angles
    np.testing.assert_allclose(layout.difference(np.array([3.0, 0.0]), np.array([-3.0, 0.0]))[0], 6.0 - 2 * math.pi)


# ---------------------------------------------------------------------------- distances
@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_distance_equals_ompl_distance(name):
    layout = layouts()[name]
    rng = np.random.default_rng(11)
    A = _uniform(layout, rng, 50)
    B = _uniform(layout, rng, 50)
    sa, sb = layout.space.allocState(), layout.space.allocState()
    for a, b in zip(A, B, strict=True):
        layout.from_numpy(a, sa)
        layout.from_numpy(b, sb)
        assert layout.distance(a, b) == pytest.approx(layout.space.distance(sa, sb), rel=1e-12, abs=1e-14)
    # broadcasting over a batch gives the same numbers
    batch = layout.distance(A, B[0])
    assert batch.shape == (50,)
    np.testing.assert_allclose(batch, [layout.distance(a, B[0]) for a in A], rtol=1e-15)


@pytest.mark.parametrize("name", LAYOUT_NAMES)
def test_distance_axioms(name):
    layout = layouts()[name]
    rng = np.random.default_rng(13)
    X = _uniform(layout, rng, (3 * 40)).reshape(3, 40, layout.dim)
    a, b, c = X
    dab, dba = layout.distance(a, b), layout.distance(b, a)
    np.testing.assert_array_equal(layout.distance(a, a), 0.0)
    np.testing.assert_allclose(dab, dba, rtol=1e-14)
    assert np.all(dab >= 0)
    assert np.all(dab <= layout.distance(a, c) + layout.distance(c, b) + 1e-12)
    assert np.all(dab > 0)  # random states differ
    # wrap: adding full turns to angle coordinates does not move a state
    turns = rng.integers(-3, 4, size=a.shape) * 2 * math.pi * layout.angle_mask
    np.testing.assert_allclose(layout.distance(a + turns, a), 0.0, atol=1e-12)
    np.testing.assert_allclose(layout.distance(a + turns, b), dab, atol=1e-12)


def test_so2_distance_is_the_short_way_round():
    layout = layouts()["arm_so2"]
    a = np.array([3.0, 0.0, 0.0])
    b = np.array([-3.0, 0.0, 0.0])
    assert layout.distance(a, b) == pytest.approx(2 * math.pi - 6.0, abs=1e-14)
    assert layout.distance(np.array([math.pi - 1e-9, 0, 0]), np.array([-math.pi, 0, 0])) < 1e-8


# ---------------------------------------------------------------------------- controls
def test_control_conversions_round_trip():
    layout = layouts()["acrobot"]
    low, high = np.array([-2.0, -5.0, 0.0]), np.array([2.0, 5.0, 1.0])
    cspace = control_space(layout, low, high)
    assert cspace.getDimension() == 3
    b = cspace.getBounds()
    assert list(b.low) == list(low) and list(b.high) == list(high)
    buf = Buffer(cspace)
    assert buf.size == 3
    control = cspace.allocControl()
    rng = np.random.default_rng(17)
    for _ in range(20):
        u = rng.uniform(low, high)
        buf.write(u, control)
        np.testing.assert_array_equal([control[i] for i in range(3)], u)
        np.testing.assert_array_equal(buf.read(control), u)
    control[1] = -4.5
    assert buf.read(control)[1] == -4.5


@pytest.mark.parametrize(
    ("low", "high"), [([0.0], [0.0]), ([1.0], [-1.0]), ([0.0, 0.0], [1.0]), ([], []), ([np.nan], [1.0])]
)
def test_control_space_rejects_bad_bounds(low, high):
    with pytest.raises(InvalidValueError, match="control bounds"):
        control_space(layouts()["pendulum"], np.array(low), np.array(high))


def test_control_space_is_usable_by_oc_space_information():
    layout = layouts()["pendulum"]
    cspace = control_space(layout, np.array([-1.0]), np.array([1.0]))
    si = oc.SpaceInformation(layout.space, cspace)
    assert si.getStateDimension() == 2 and si.getControlSpace().getDimension() == 1


# ---------------------------------------------------------------------------- projections
def _cell(y, sizes):
    return np.floor(np.asarray(y) / np.asarray(sizes)).astype(int)


@pytest.mark.parametrize(("problem", "overrides"), [("arm", {"n_links": "5"}), ("arm", {"n_links": "2"})])
def test_task_space_projection_survives_setup_and_projects_through_ompl(problem, overrides):
    """After ``SimpleSetup.setup()`` the default projection is still the task space (not OMPL's own)."""
    p = make_problem(problem, overrides)
    ss = make_setup(p)
    ss.setPlanner(oc.KPIECE1(ss.getSpaceInformation()))
    ss.setup()
    proj = p.layout.space.getDefaultProjection()
    assert isinstance(proj, TaskSpaceProjection)
    assert proj.task_space is p.task_space
    assert proj.getDimension() == 2
    low, high = p.task_space.bounds
    np.testing.assert_allclose(proj.getCellSizes(), (high - low) / 20)
    rng = np.random.default_rng(19)
    state = p.layout.space.allocState()
    for x in _uniform(p.layout, rng, 20):
        p.layout.from_numpy(x, state)
        coord = np.zeros(2, dtype=np.int32)
        proj.computeCoordinates(state, coord)  # C++ calls the Python project()
        np.testing.assert_array_equal(coord, _cell(p.task_space.project(x), proj.getCellSizes()))
        out = np.zeros(2)
        proj.project(state, out)
        np.testing.assert_allclose(out, p.robot.chain.end_effector(x), atol=1e-14)


def test_function_task_space_projection_on_a_compound_space():
    layout = layouts()["acrobot"]
    ts = FunctionTaskSpace(lambda x: np.array([math.sin(x[0]), x[2]]), [-1.0, -10.0], [1.0, 10.0], n_q=2)
    proj = TaskSpaceProjection(layout.space, ts, cells=10)
    layout.space.registerDefaultProjection(proj)
    layout.space.setup()
    assert layout.space.getDefaultProjection() is proj
    np.testing.assert_allclose(proj.getCellSizes(), [0.2, 2.0])
    x = np.array([0.5, -1.0, 3.3, 0.0])
    state = layout.alloc_state(x)
    coord = np.zeros(2, dtype=np.int32)
    proj.computeCoordinates(state, coord)
    np.testing.assert_array_equal(coord, _cell([math.sin(0.5), 3.3], [0.2, 2.0]))
    with pytest.raises(InvalidValueError, match="cells"):
        TaskSpaceProjection(layout.space, ts, cells=0)


def test_function_task_space_jacobian_defaults_to_finite_differences():
    ts = FunctionTaskSpace(lambda x: np.array([x[0] * x[1], math.sin(x[1])]), [-1, -1], [1, 1], n_q=2)
    x = np.array([0.3, 0.8])
    np.testing.assert_allclose(ts.jacobian(x), [[0.8, 0.3], [0.0, math.cos(0.8)]], atol=1e-8)
    with pytest.raises(InvalidValueError, match="task-space bounds"):
        FunctionTaskSpace(lambda x: x, [1.0], [0.0], n_q=1)


def test_planar_end_effector_default_bounds_are_the_reach_square():
    ts = PlanarEndEffector(make_planar_arm(4, total_length=2.0).chain)
    np.testing.assert_array_equal(ts.low, [-2.0, -2.0])
    np.testing.assert_array_equal(ts.high, [2.0, 2.0])
    assert ts.dimension == 2


def test_a_function_task_space_returning_a_view_of_the_state_has_its_jacobian():
    """``lambda x: x[:2]`` returns a view of its argument: the finite differences must not see it change under
    them (before: an all-zero Jacobian), and the projection is the planner's own copy."""
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace

    first = FunctionTaskSpace(lambda x: x[:2], [-2, -2], [2, 2], n_q=3)
    x = np.array([0.1, 0.2, 0.3])
    np.testing.assert_allclose(first.jacobian(x), [[1, 0, 0], [0, 1, 0]], atol=1e-9)
    y = first.project(x)
    x[0] = 9.0
    assert y[0] == 0.1


def test_a_task_space_goal_compares_angle_coordinates_the_short_way():
    """A goal on the COM angle at pi: a state 0.01 rad past the seam is 0.01 from it (before: 2 pi - 0.01)."""
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup
    from ompl_taskspace.spaces.com_task_space import PolarCom
    from ompl_taskspace.spaces.task_goal import TaskSpaceGoal

    problem = make_problem("pendulum", {})
    setup = make_setup(problem)
    theta = PolarCom.from_robot(problem.robot, components=("theta",))
    assert theta.angle_mask.tolist() == [True]
    goal = TaskSpaceGoal(setup.getSpaceInformation(), theta, [math.pi], 0.1)
    for th in (math.pi - 0.01, -math.pi + 0.01):
        x = np.array([th, 0.0])
        assert goal.distance(x) == pytest.approx(0.01, abs=1e-9)
        assert goal.isSatisfied(setup.layout.alloc_state(x))


def test_buffers_refuse_integer_parts_and_values_of_the_wrong_length():
    from ompl import base as ob

    from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
    from ompl_taskspace.spaces.conversions import Buffer, from_numpy

    pair = ob.CompoundStateSpace()
    pair.addSubspace(ob.DiscreteStateSpace(0, 5), 1.0)
    pair.addSubspace(ob.DiscreteStateSpace(0, 5), 1.0)  # 8 bytes: not one double
    with pytest.raises(OmplTaskspaceError, match="a part of integers"):
        Buffer(pair)
    rv = ob.RealVectorStateSpace(3)
    state = rv.allocState()
    with pytest.raises(InvalidValueError, match="expected 3 values"):
        from_numpy(rv, [0.7], state)  # a one-value list was spread over the three coordinates
    with pytest.raises(InvalidValueError, match="expected 3 values"):
        from_numpy(rv, 0.2, state)
    from_numpy(rv, [1.0, 2.0, 3.0], state)
    assert [state[i] for i in range(3)] == [1.0, 2.0, 3.0]


def test_joint_task_space_refuses_a_short_angle_mask_and_an_empty_trajectory_is_empty():
    from ompl_taskspace.core.exceptions import InvalidValueError
    from ompl_taskspace.spaces.joint_task_space import JointTaskSpace
    from ompl_taskspace.trajectory import Trajectory

    with pytest.raises(InvalidValueError, match="one flag per position coordinate"):
        JointTaskSpace(3, [0, 2], angle_mask=[True])  # an IndexError before
    assert JointTaskSpace(3, [0, 2], angle_mask=[True, False, False]).angle_mask.tolist() == [True, False]
    empty = Trajectory(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros(0), 0.1)
    assert empty.times.shape == (0,)  # as many times as states
    times, states = empty.dense(None)  # type: ignore[arg-type]
    assert times.shape == (0,) and states.shape == (0, 2)
