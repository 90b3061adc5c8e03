"""The planners' fast paths as documented protocols, and controller commands kept within the limits.

* a user's own objects satisfying :mod:`ompl_taskspace.planners.fast_paths` (a class with only
  ``propagate``, a validity callable with ``batch``) work as ``dynamics=``/``validity=``: TS-RRT
  and RG-RRT grow exactly the trees they grow through OMPL's propagator and checker, and an
  object lacking ``propagate`` is refused when the planner is built;
* ``as_command`` clips a command to the control bounds and the control durations and refuses, with
  the controller's name, what is no command; TS-RRT with a controller asking for too much plans
  with saturated controls only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget
from control_setups import check_path
from test_planner_goals import arm_setup, read3

from ompl_taskspace.controllers.base import Command, as_command
from ompl_taskspace.core.dynamics import KinematicJoints
from ompl_taskspace.core.exceptions import ControllerError, MalformedCommandError, PlannerError
from ompl_taskspace.planners import RGRRT, TSRRT, RGRRTOptions, TSRRTOptions
from ompl_taskspace.planners.fast_paths import BatchDynamics, BatchValidity, PlannerDynamics, PlannerValidity
from ompl_taskspace.spaces.task_goal import TaskSpaceGoal

LENGTHS = np.array([0.4, 0.3, 0.3])


class UserDynamics:
    """Only ``propagate``: the single integrator the setup's propagator computes (same arithmetic)."""

    def __init__(self):
        self.calls = 0

    def propagate(self, x, u, duration):
        self.calls += 1
        return x + duration * u


class UserValidity:
    """The setup's checker in numpy: joint bounds and the disc obstacle, with a batch form."""

    def __init__(self):
        self.calls = 0

    def __call__(self, x):
        self.calls += 1
        if not np.all(np.abs(x) <= math.pi):
            return False
        phi = np.cumsum(x)
        pts = np.cumsum(np.stack([LENGTHS * np.cos(phi), LENGTHS * np.sin(phi)], 1), 0)
        joints = np.vstack([np.zeros(2), pts])
        samples = np.concatenate([np.linspace(joints[i], joints[i + 1], 8) for i in range(3)])
        return bool(np.min(np.linalg.norm(samples - np.array([0.0, 0.75]), axis=1)) > 0.15)

    def batch(self, X):
        return np.array([self(x) for x in X], dtype=bool)


def test_the_protocols_describe_the_objects():
    assert isinstance(UserDynamics(), PlannerDynamics) and not isinstance(UserDynamics(), BatchDynamics)
    assert isinstance(UserValidity(), PlannerValidity) and isinstance(UserValidity(), BatchValidity)
    assert isinstance(lambda x: True, PlannerValidity)
    from ompl_taskspace.robots import make_planar_arm

    assert isinstance(KinematicJoints(make_planar_arm(3)), BatchDynamics)  # the package's own satisfy them


def grow(make_planner, fast):
    ss, si, task = arm_setup()
    ss.setGoal(TaskSpaceGoal(si, task, [-0.3, 0.6], 0.05))
    dyn, val = (UserDynamics(), UserValidity()) if fast else (None, None)
    planner = make_planner(si, task, dyn, val)
    ss.setPlanner(planner)
    ss.solve(check_budget(3000))
    assert planner.last_error is None, planner.last_error
    return planner.tree_states(), dyn, val, ss, si


@pytest.mark.parametrize(
    "make_planner",
    [
        lambda si, task, d, v: TSRRT(si, task, None, TSRRTOptions(seed=7), dynamics=d, validity=v),
        lambda si, task, d, v: RGRRT(si, RGRRTOptions(seed=7, reachable_steps=2), dynamics=d, validity=v),
    ],
    ids=["tsrrt", "rgrrt"],
)
def test_user_fast_paths_grow_the_tree_ompl_grows(make_planner):
    through_ompl, *_ = grow(make_planner, fast=False)
    fast, dyn, val, ss, si = grow(make_planner, fast=True)
    assert dyn.calls > 0 and val.calls > 0  # the fast paths were used
    assert len(fast) > 10
    np.testing.assert_array_equal(fast, through_ompl)
    if ss.haveSolutionPath():
        check_path(si, ss.getGoal(), ss.getSolutionPath(), read3, exact_in_goal=ss.haveExactSolutionPath())


def test_objects_lacking_what_the_protocols_require_are_refused():
    ss, si, task = arm_setup()
    with pytest.raises(PlannerError, match=r"has no propagate\(x, u, duration\)"):
        TSRRT(si, task, dynamics=object())
    with pytest.raises(PlannerError, match="not callable"):
        RGRRT(si, validity=42)


# ---------------------------------------------------------------------------- commands
LOW, HIGH = np.array([-1.0, -2.0]), np.array([1.0, 2.0])


def test_as_command_clips_to_the_bounds_and_durations():
    cmd = as_command(Command(np.array([5.0, -0.5]), 9), 1, 2, LOW, HIGH, 2, 4)
    np.testing.assert_array_equal(cmd.control, [1.0, -0.5])
    assert cmd.steps == 4
    cmd = as_command((np.array([-3.0, -7.0]), 1), 1, 2, LOW, HIGH, 2, 4)
    np.testing.assert_array_equal(cmd.control, [-1.0, -2.0])
    assert cmd.steps == 2
    inside = np.array([0.3, 1.9])
    cmd = as_command(inside, 3, 2, LOW, HIGH, 1, 5)  # a bare array: the default duration, unchanged control
    np.testing.assert_array_equal(cmd.control, inside)
    assert cmd.steps == 3
    rng = np.random.default_rng(1)
    for u in rng.normal(scale=3.0, size=(50, 2)):  # property: within bounds, and unchanged where it was
        c = as_command(u, 1, 2, LOW, HIGH).control
        assert np.all((c >= LOW) & (c <= HIGH))
        inb = (u >= LOW) & (u <= HIGH)
        np.testing.assert_array_equal(c[inb], u[inb])


def test_as_command_refuses_what_is_no_command_naming_the_controller():
    with pytest.raises(ControllerError, match="MyController returned a control of 3 values"):
        as_command(np.zeros(3), 1, 2, source="MyController")
    with pytest.raises(ControllerError, match="MyController returned a non-finite control"):
        as_command(np.array([0.0, math.nan]), 1, 2, source="MyController")
    with pytest.raises(ControllerError, match="duration of 0 steps"):
        as_command((np.zeros(2), 0), 1, 2, source="MyController")
    with pytest.raises(ControllerError, match="duration"):
        as_command((np.zeros(2), "long"), 1, 2, source="MyController")
    with pytest.raises(MalformedCommandError, match="MyController returned None, not a control vector"):
        as_command(None, 1, 2, source="MyController")
    with pytest.raises(MalformedCommandError, match="duration of 2.7 steps; durations are whole steps"):
        as_command((np.zeros(2), 2.7), 1, 2, source="MyController")
    assert as_command((np.zeros(2), 3.0), 1, 2, source="MyController").steps == 3  # a whole float is a duration


def test_tsrrt_applies_a_greedy_controller_saturated():
    ss, si, task = arm_setup()
    goal = TaskSpaceGoal(si, task, [-0.3, 0.6], 0.05)
    ss.setGoal(goal)
    asked = []

    def greedy(x, target):  # asks for 20x the velocity bound for 50 steps (the setup allows 4)
        u = np.linalg.pinv(task.jacobian(x)) @ (target - task.project(x))
        u = 20.0 * u / (np.max(np.abs(u)) or 1.0)
        asked.append(np.max(np.abs(u)))
        return Command(u, 50)

    planner = TSRRT(si, task, greedy, TSRRTOptions(seed=5, config_fraction=0.2))
    ss.setPlanner(planner)
    ss.solve(check_budget(40_000))
    assert planner.last_error is None, planner.last_error
    assert max(asked) > 1.0
    assert ss.haveExactSolutionPath()
    check_path(si, goal, ss.getSolutionPath(), read3)  # controls within [-1, 1], durations within [1, 4]
