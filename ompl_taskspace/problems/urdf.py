"""``urdf``: any robot from parts: a URDF file or a built-in robot, a world, a start, a goal, a task space.

``robot`` is a URDF file (a path, relative to the ``.cfg`` file that names it) or one of
:data:`BUILTIN_ROBOTS` with its default parameters. In ``kinematic`` mode the controls are joint
velocities; in ``dynamic`` mode they are torques (Pinocchio's ABA). ``frame`` makes the position
of that link's frame along ``task_axes`` the task space; the goal is either a task-space point
(``goal_position``, optionally with a largest joint speed) or a state (``goal``). Without
``start``, every bounded joint starts at 0 when 0 is within its limits and at mid-range otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ompl_taskspace.core.dynamics import ArticulatedDynamics, Dynamics, KinematicJoints
from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, TaskGoal, register_problem
from ompl_taskspace.problems.common import common_params, dynamic_params, finish_problem, param_vector, timing_params
from ompl_taskspace.robots import load_urdf, make_acrobot, make_passive_arm, make_pendulum, make_planar_arm
from ompl_taskspace.robots.robot import Robot
from ompl_taskspace.spaces.state_space import StateLayout
from ompl_taskspace.spaces.task_space import FramePosition, TaskSpace

#: the built-in robots the ``robot`` parameter names (with their default parameters)
BUILTIN_ROBOTS = ("pendulum", "acrobot", "planar_arm", "passive_arm")


@register_problem(
    "urdf",
    "any robot from parts: a URDF file (or built-in robot), world, start, goal, task space",
    [
        Param("robot", "str", None, "URDF file path (relative to the .cfg file) or a built-in robot name"),
        Param(
            "mode",
            "choice",
            "kinematic",
            "kinematic (joint velocities) or dynamic (torques, Pinocchio ABA)",
            choices=("kinematic", "dynamic"),
        ),
        Param("passive_joints", "str", "", "space-separated joints without actuator"),
        Param("velocity_limit", "float", None, "joint velocity bound [rad/s] (default: the URDF's)", low=1e-9),
        Param("effort_limit", "float", None, "joint torque bound [N m] (default: the URDF's)", low=1e-9),
        Param("frame", "str", None, "task-space frame (its position is the task space)"),
        Param("task_axes", "str", "xyz", "world axes of the task space, e.g. xy"),
        Param("goal", "floats", None, "goal state (positions, then velocities)"),
        Param("goal_position", "floats", None, "task-space goal point (needs frame)"),
        Param("goal_max_speed", "float", None, "with goal_position: largest joint speed at the goal [rad/s]", low=1e-9),
        *common_params(0.05),
        *dynamic_params(),
        *timing_params(0.05, 1, 10),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The problem from parts, from its parameter values (see the registered schema).

    Raises:
        InvalidValueError: No ``robot``, bad ``task_axes``, ``goal_position`` without ``frame``,
            or no goal at all.
        UnknownNameError: ``robot`` is neither a built-in robot nor a URDF path.
    """
    spec = v.get("robot")
    if not spec:
        raise InvalidValueError("robot", spec, "a URDF file path or a built-in robot name")
    passive = tuple(v["passive_joints"].split())
    robot: Robot
    if spec in BUILTIN_ROBOTS:
        robot = {
            "pendulum": make_pendulum,
            "acrobot": make_acrobot,
            "planar_arm": make_planar_arm,
            "passive_arm": make_passive_arm,
        }[spec]()
    elif spec.endswith(".urdf") or "/" in spec:
        path = Path(spec)
        if not path.is_absolute() and v.get("_base_dir"):
            path = Path(v["_base_dir"]) / path
        robot = load_urdf(path, passive_joints=passive)
    else:
        raise UnknownNameError("robot", spec, [*BUILTIN_ROBOTS, "<path>.urdf"])
    dynamic = v["mode"] == "dynamic"
    dyn: Dynamics
    if dynamic:
        dyn = ArticulatedDynamics(robot, v["integrator"], v["integration_step"], v["effort_limit"])
    else:
        dyn = KinematicJoints(robot, v["velocity_limit"])
    layout = StateLayout(
        robot.dofs, velocities=dynamic, velocity_limit=v["velocity_limit"], velocity_weight=v["velocity_weight"]
    )
    default_start = np.zeros(layout.dim)
    for i, d in enumerate(robot.dofs):  # mid-range of bounded joints
        if not d.wraps:
            default_start[i] = 0.0 if d.lower <= 0.0 <= d.upper else 0.5 * (d.lower + d.upper)
    start = param_vector(v, "start", default_start, layout.dim, layout.names)
    ts: TaskSpace | None = None
    if v.get("frame"):
        axes_txt = v["task_axes"].lower()
        if not axes_txt or any(c not in "xyz" for c in axes_txt):
            raise InvalidValueError("task_axes", v["task_axes"], "letters among x, y, z, e.g. xy")
        ts = FramePosition(robot, v["frame"], ["xyz".index(c) for c in axes_txt])
    goal: StateGoal | TaskGoal
    if v.get("goal_position") is not None:
        if ts is None:
            raise InvalidValueError("goal_position", v["goal_position"], "a task space: set frame = <link name> too")
        goal = TaskGoal(
            ts,
            param_vector(v, "goal_position", None, ts.dimension, list(v["task_axes"])),
            v["goal_radius"],
            v["goal_max_speed"],
        )
    elif v.get("goal") is not None:
        goal = StateGoal(param_vector(v, "goal", None, layout.dim, layout.names), v["goal_radius"])
    else:
        raise InvalidValueError("goal", None, "a goal: goal = <state> or goal_position = <point> (with frame)")
    return finish_problem("urdf", robot, dyn, layout, v, start, goal, ts, f"robot {robot.name} from {robot.source}")
