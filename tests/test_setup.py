"""make_setup: OMPL's control::RRT solves the built-in problems; bad problems are refused clearly.

The OMPL RNG is seeded at import, before any OMPL sampler or planner exists in this process
(``ou.RNG.setSeed`` has no effect afterwards; if another module created one first, the runs are
merely not reproducible, every assertion here still holds).
"""

from __future__ import annotations

import math

from ompl import util as ou

ou.RNG.setSeed(2010)

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from ompl import control as oc  # noqa: E402

from ompl_taskspace.core.exceptions import InvalidProblemError, InvalidValueError  # noqa: E402
from ompl_taskspace.core.problem import StateGoal, TaskGoal  # noqa: E402
from ompl_taskspace.problems import make_problem  # noqa: E402
from ompl_taskspace.setup import TaskspaceSetup, make_setup  # noqa: E402
from ompl_taskspace.trajectory import Trajectory  # noqa: E402

SOLVE_CASES = [
    ("pendulum", {"torque_limit": "20"}),
    ("arm", {"n_links": "5"}),
    ("car", {"goal": "4 4 0"}),
]


@pytest.fixture(scope="module", params=SOLVE_CASES, ids=[c[0] for c in SOLVE_CASES])
def solved(request):
    name, overrides = request.param
    problem = make_problem(name, overrides)
    ss = make_setup(problem)
    ss.setPlanner(oc.RRT(ss.getSpaceInformation()))
    status = ss.solve(10.0)
    return problem, ss, status


def test_rrt_finds_an_exact_solution(solved):
    problem, ss, status = solved
    assert isinstance(ss, TaskspaceSetup)
    assert bool(status)
    assert ss.haveExactSolutionPath()
    assert ss.getSolutionPath().getStateCount() >= 2


def test_path_starts_at_the_start_and_ends_in_the_goal(solved):
    problem, ss, _ = solved
    path = ss.getSolutionPath()
    tr = Trajectory.from_path(path, ss)
    np.testing.assert_allclose(tr.states[0], problem.start, atol=1e-12)
    goal = ss.getGoal()
    last = path.getState(path.getStateCount() - 1)
    assert goal.isSatisfied(last)
    assert goal.distance(tr.states[-1]) <= problem.goal.radius
    if isinstance(problem.goal, TaskGoal):
        y = problem.goal.task_space.project(tr.states[-1])
        assert np.linalg.norm(y - problem.goal.center) <= problem.goal.radius
        np.testing.assert_allclose(tr.task[-1], y, atol=1e-14)
    else:
        d = problem.layout.difference(tr.states[-1], problem.goal.center)
        w = np.ones_like(d) if problem.goal.weights is None else problem.goal.weights
        assert np.linalg.norm(w * d) <= problem.goal.radius


def test_path_repropagates_to_its_states(solved):
    problem, ss, _ = solved
    tr = Trajectory.from_path(ss.getSolutionPath(), ss)
    errors = tr.repropagate(problem.dynamics)
    assert errors.shape == (len(tr),)
    assert np.max(errors) <= 1e-9
    # the check is sharp: the first segment with its control flipped to the far bound does not match
    dyn = problem.dynamics
    bad = Trajectory(tr.states, tr.controls.copy(), tr.durations, tr.step)
    mid = 0.5 * (dyn.control_low + dyn.control_high)
    bad.controls[0] = np.where(bad.controls[0] > mid, dyn.control_low, dyn.control_high)
    assert bad.repropagate(dyn)[0] > 1e-6


def test_every_path_state_is_valid_and_controls_within_bounds(solved):
    problem, ss, _ = solved
    si = ss.getSpaceInformation()
    path = ss.getSolutionPath()
    for i in range(path.getStateCount()):
        assert si.isValid(path.getState(i))
    tr = Trajectory.from_path(path, ss)
    for x in tr.states:
        ok, why = ss.state_validity(x)
        assert ok, why
    dyn = problem.dynamics
    assert np.all(tr.controls >= dyn.control_low - 1e-12)
    assert np.all(tr.controls <= dyn.control_high + 1e-12)
    steps = tr.durations / problem.propagation_step
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.all(np.round(steps) >= problem.min_control_steps)
    assert np.all(np.round(steps) <= problem.max_control_steps)
    np.testing.assert_allclose(tr.times[-1], tr.duration)


def test_counters_counted_the_planning_work(solved):
    _, ss, _ = solved
    assert ss.counters.propagations > 0
    assert ss.counters.validity_checks > 0
    assert ss.counters.propagation_errors == 0


# ---------------------------------------------------------------------------- counters
def test_counters_count_each_call_and_reset():
    problem = make_problem("pendulum")
    ss = make_setup(problem)
    si = ss.getSpaceInformation()
    ss.reset_counters()
    assert (ss.counters.propagations, ss.counters.validity_checks) == (0, 0)
    layout = problem.layout
    start = layout.alloc_state(np.array([0.1, 0.0]))
    result = layout.space.allocState()
    control = si.getControlSpace().allocControl()
    control[0] = 1.0
    si.propagate(start, control, 4, result)
    assert ss.counters.propagations == 4
    for _ in range(3):
        si.isValid(result)
    assert ss.counters.validity_checks == 3
    x = layout.to_numpy(result)
    expected = np.array([0.1, 0.0])
    for _ in range(4):
        expected = problem.dynamics.propagate(expected, np.array([1.0]), problem.propagation_step)
    np.testing.assert_allclose(x, expected, atol=1e-14)
    ss.reset_counters()
    assert (ss.counters.propagations, ss.counters.validity_checks) == (0, 0)


def test_propagator_never_raises_and_non_finite_states_are_invalid():
    problem = make_problem("pendulum")
    ss = make_setup(problem)
    si = ss.getSpaceInformation()
    layout = problem.layout
    result = layout.space.allocState()
    control = si.getControlSpace().allocControl()
    control[0] = 0.0
    nan_start = layout.alloc_state(np.array([np.nan, 0.0]))
    si.propagate(nan_start, control, 1, result)
    assert np.all(np.isnan(layout.to_numpy(result)))
    assert not si.isValid(result)
    assert not si.isValid(nan_start)

    def broken(x, u, duration):
        raise RuntimeError("integration blew up")

    problem.dynamics.propagate = broken  # the setup calls the problem's dynamics
    good = layout.alloc_state(np.array([0.1, 0.0]))
    si.propagate(good, control, 2, result)
    assert ss.counters.propagation_errors == 2
    assert np.all(np.isnan(layout.to_numpy(result)))
    assert not si.isValid(result)


def test_out_of_bounds_states_are_invalid():
    problem = make_problem("pendulum")
    ss = make_setup(problem)
    si = ss.getSpaceInformation()
    assert si.isValid(problem.layout.alloc_state(np.array([3.0, 7.9])))
    assert not si.isValid(problem.layout.alloc_state(np.array([3.0, 8.1])))
    ok, why = ss.state_validity(np.array([0.0, -9.0]))
    assert not ok and "outside the bounds" in why and "joint0/velocity" in why


# ---------------------------------------------------------------------------- bad problems
def test_start_in_collision_is_refused_with_the_contact():
    # the straight start posture at angle atan2(0.55, 0.45) runs through circle(0.45, 0.55, 0.12)
    problem = make_problem("arm", {"n_links": "5", "start_angle": str(math.atan2(0.55, 0.45))})
    with pytest.raises(InvalidProblemError) as info:
        make_setup(problem)
    msg = str(info.value)
    assert "start state" in msg and "in collision" in msg
    assert "link" in msg and "obstacle" in msg


def test_start_in_collision_is_refused_by_the_planar_checker_too():
    problem = make_problem(
        "arm", {"n_links": "60", "start_angle": str(math.atan2(0.55, 0.45)), "self_collision": "false"}
    )
    with pytest.raises(InvalidProblemError, match=r"in collision: link\d+ and circle"):
        make_setup(problem)


def test_start_out_of_bounds_is_refused_with_the_coordinate():
    problem = make_problem("pendulum", {"start": "0 100"})
    with pytest.raises(InvalidProblemError) as info:
        make_setup(problem)
    msg = str(info.value)
    assert "outside the bounds" in msg and "joint0/velocity = 100" in msg and "[-8, 8]" in msg


def test_start_of_wrong_length_is_refused():
    with pytest.raises(InvalidValueError, match=r"2 values \(joint0, joint0/velocity\)"):
        make_problem("pendulum", {"start": "0 0 0"})
    problem = make_problem("pendulum")
    problem.start = np.zeros(3)
    with pytest.raises(InvalidProblemError, match="has 3 values, the state has 2"):
        make_setup(problem)


def test_non_finite_start_is_refused():
    problem = make_problem("pendulum")
    problem.start = np.array([0.0, np.inf])
    with pytest.raises(InvalidProblemError, match="non-finite"):
        make_setup(problem)


def test_invalid_goal_state_is_refused_as_unreachable():
    problem = make_problem("pendulum", {"goal": "pi 100"})
    assert isinstance(problem.goal, StateGoal)
    with pytest.raises(InvalidProblemError, match="goal state.*outside the bounds.*unreachable"):
        make_setup(problem)


def test_unreachable_arm_goal_is_refused():
    with pytest.raises(InvalidProblemError, match="beyond the arm's reach"):
        make_problem("arm", {"n_links": "5", "goal_position": "2 0"})
    # just inside reach + goal radius is accepted
    make_problem("arm", {"n_links": "5", "goal_position": "1.04 0", "obstacles": "none"})


def test_setup_has_the_problem_and_its_goal():
    problem = make_problem("arm", {"n_links": "3", "obstacles": "none"})
    ss = make_setup(problem)
    assert ss.problem is problem and ss.layout is problem.layout
    si = ss.getSpaceInformation()
    assert si.getPropagationStepSize() == pytest.approx(problem.propagation_step)
    assert si.getMinControlDuration() == problem.min_control_steps
    assert si.getMaxControlDuration() == problem.max_control_steps
    goal = ss.getGoal()
    assert goal.getThreshold() == pytest.approx(problem.goal.radius)
    at_goal = problem.layout.alloc_state(problem.start)
    assert goal.distanceGoal(at_goal) == pytest.approx(
        np.linalg.norm(problem.robot.chain.end_effector(problem.start) - problem.goal.center)
    )


def test_a_trajectory_from_a_hand_built_setup():
    """Trajectory.from_path on a plain oc.SimpleSetup (no layout, no problem): the arrays from the path, the
    coordinates unnamed, the task projected by the task space given (before: AttributeError 'layout')."""
    from control_setups import EndEffectorDisc, arm_fk, three_link_arm

    ss, si, task = three_link_arm()
    ss.setGoal(EndEffectorDisc(si, arm_fk, [-0.3, 0.6], 0.05))
    ss.setPlanner(oc.RRT(si))
    assert ss.solve(5.0)
    traj = Trajectory.from_path(ss.getSolutionPath(), ss, task)
    path = ss.getSolutionPath()
    assert traj.states.shape == (path.getStateCount(), 3) and traj.controls.shape == (path.getControlCount(), 3)
    assert traj.names == [] and traj.task is not None and traj.task.shape == (path.getStateCount(), 2)
    np.testing.assert_allclose(traj.task[-1], arm_fk(traj.states[-1]))


REACH_URDF = """<?xml version="1.0"?>
<robot name="mast">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.15"/><geometry><box size="0.05 0.05 0.3"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0 0 0.15"/><geometry><box size="0.04 0.04 0.3"/></geometry></collision></link>
  <link name="tool"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="10"/></joint>
  <joint name="pitch" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" velocity="1" effort="10"/></joint>
  <joint name="tip" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0 0 0.3"/></joint>
</robot>
"""


def test_a_task_goal_beyond_the_arm_from_its_fixed_shoulder_is_refused(tmp_path):
    """The yaw joint's axis passes through the pitch joint's origin (0, 0, 0.5), which no configuration moves: the
    tool stays within 0.3 m of it. A goal 0.54 m from that shoulder (0.49 m from the world origin, within the sum of
    all the offsets, 0.8 m) is refused before planning; one within reach is planned."""
    urdf = tmp_path / "mast.urdf"
    urdf.write_text(REACH_URDF)
    base = {"robot": str(urdf), "frame": "tool", "goal_radius": "0.02"}
    with pytest.raises(InvalidProblemError, match="never leaves by more than 0.3"):
        make_setup(make_problem("urdf", {**base, "goal_position": "0.45 0 0.2"}))
    make_setup(make_problem("urdf", {**base, "goal_position": "0.2 0 0.6"}))


def test_a_task_axis_given_twice_is_refused(tmp_path):
    urdf = tmp_path / "mast.urdf"
    urdf.write_text(REACH_URDF)
    with pytest.raises(InvalidValueError, match="each at most once"):
        make_problem("urdf", {"robot": str(urdf), "frame": "tool", "task_axes": "xx", "goal_position": "0.3 -0.3"})
