"""``urdf``: any robot from parts: a URDF file or a built-in robot, a world, a start, a goal, a task space.

``robot`` is a URDF file (a path, relative to the ``.cfg`` file that names it) or one of
:data:`BUILTIN_ROBOTS` with its default parameters. In ``kinematic`` mode the controls are joint
velocities; in ``dynamic`` mode they are torques (Pinocchio's ABA). ``frame`` makes the position
of that link's frame along ``task_axes`` the task space; the goal is either a task-space point
(``goal_position``, optionally with a largest joint speed) or a state (``goal``). Without
``start``, every bounded joint starts at 0 when 0 is within its limits and at mid-range otherwise.

Robots as users bring them: ``robot`` and ``srdf`` may be ``package://`` URIs too, and
``package_dirs`` are the folders searched first for ``package://`` URIs (then
``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``, the installed Python packages' ``share`` folders and
the URDF's ancestors, :mod:`~ompl_taskspace.robots.packages`); ``srdf``
disables its collision pairs for ``self_collision`` and names configurations, so that
``start = <group_state>`` starts there; ``locked_joints = j1 j2=0.02`` removes joints from the
model (Pinocchio's ``buildReducedModel``), each at its value, else at the named ``start``'s, else
at 0 (or mid-range). URDF ``<mimic>`` joints follow their leader (no coordinate of their own);
Pinocchio's ABA does not support them, so ``mode = dynamic`` needs them locked.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ompl_taskspace.core.dynamics import ArticulatedDynamics, Dynamics, KinematicJoints
from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.core.params import Param, eval_number
from ompl_taskspace.core.problem import Problem, StateGoal, TaskGoal, register_problem
from ompl_taskspace.core.world import World
from ompl_taskspace.problems.common import common_params, dynamic_params, finish_problem, param_vector, timing_params
from ompl_taskspace.robots import load_urdf, make_acrobot, make_passive_arm, make_pendulum, make_planar_arm
from ompl_taskspace.robots.robot import Robot
from ompl_taskspace.spaces.state_space import StateLayout
from ompl_taskspace.spaces.task_space import FramePosition, TaskSpace

log = logging.getLogger(__name__)
_WARNED: set[tuple[str, str, float, float]] = set()

#: the built-in robots the ``robot`` parameter names (with their default parameters)
BUILTIN_ROBOTS = ("pendulum", "acrobot", "planar_arm", "passive_arm")


class StartParam(Param):
    """``start``: a state (numbers, like every problem's), or the name of a configuration of the SRDF."""

    def parse(self, value: Any, where: str = "") -> Any:
        """The state's numbers, or the name (text that is no number and starts with a letter)."""
        try:
            return super().parse(value, where)
        except InvalidValueError:
            if isinstance(value, str) and value.strip()[:1].isalpha() and len(value.split()) == 1:
                return value.strip()
            raise


def _common_params_with_named_start() -> list[Param]:
    params = common_params(0.05)
    return [
        StartParam(
            "start",
            "floats",
            None,
            "start state (positions, then velocities) [rad, m, rad/s], or the name of an SRDF group_state",
        )
        if p.name == "start"
        else p
        for p in params
    ]


def parse_locked_joints(text: str) -> dict[str, float | None]:
    """``"j1 j2=0.02 j3=pi/4"`` as ``{"j1": None, "j2": 0.02, "j3": 0.785...}`` [rad or m].

    Raises:
        InvalidValueError: An empty name, a value that is no number, or a joint named twice.
    """
    out: dict[str, float | None] = {}
    for item in text.split():
        name, eq, value = item.partition("=")
        if not name:
            raise InvalidValueError("locked_joints", item, "joint names, each optionally =value, e.g. j1 j2=0.02")
        if name in out:
            raise InvalidValueError("locked_joints", text, f"each joint once ('{name}' is named twice)")
        if eq:
            try:
                out[name] = float(eval_number(value))
            except (ValueError, TypeError, OmplTaskspaceError):
                raise InvalidValueError("locked_joints", item, f"a number after '{name}='") from None
        else:
            out[name] = None
    return out


def _path(text: str, base_dir: str | None, packages: Sequence[str] = ()) -> Path:
    """A file path relative to ``base_dir``, or a ``package://`` URI found by the mesh resolver's search."""
    if text.startswith("package://"):
        from ompl_taskspace.robots.packages import MeshResolver

        return MeshResolver(tuple(packages), base_dir).resolve(text, "file")
    path = Path(text).expanduser()
    return path if path.is_absolute() or not base_dir else Path(base_dir) / path


@register_problem(
    "urdf",
    "any robot from parts: a URDF file (or built-in robot), world, start, goal, task space",
    [
        Param(
            "robot",
            "str",
            None,
            "URDF file path (relative to the .cfg file, or package://pkg/path) or a built-in robot name",
        ),
        Param(
            "mode",
            "choice",
            "kinematic",
            "kinematic (joint velocities) or dynamic (torques, Pinocchio ABA)",
            choices=("kinematic", "dynamic"),
        ),
        Param("passive_joints", "str", "", "space-separated joints without actuator"),
        Param(
            "package_dirs",
            "str",
            "",
            "space-separated folders searched first for package:// meshes (relative to the .cfg file)",
        ),
        Param(
            "srdf",
            "str",
            None,
            "SRDF file (or package://pkg/path): disabled collision pairs, named start configurations",
        ),
        Param("locked_joints", "str", "", "joints fixed out of the model, e.g. j1 j2=0.02 (default value: start's)"),
        Param("velocity_limit", "float", None, "joint velocity bound [rad/s] (default: the URDF's)", low=1e-9),
        Param("effort_limit", "float", None, "joint torque bound [N m] (default: the URDF's)", low=1e-9),
        Param("frame", "str", None, "task-space frame (its position is the task space)"),
        Param("task_axes", "str", "xyz", "world axes of the task space, e.g. xy"),
        Param("goal", "floats", None, "goal state (positions, then velocities)"),
        Param("goal_position", "floats", None, "task-space goal point (needs frame)"),
        Param("goal_max_speed", "float", None, "with goal_position: largest joint speed at the goal [rad/s]", low=1e-9),
        *_common_params_with_named_start(),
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
    base_dir = v.get("_base_dir")
    named_start = v.get("start") if isinstance(v.get("start"), str) else None
    robot: Robot
    if spec in BUILTIN_ROBOTS:
        robot = {
            "pendulum": make_pendulum,
            "acrobot": make_acrobot,
            "planar_arm": make_planar_arm,
            "passive_arm": make_passive_arm,
        }[spec]()
        for key in ("package_dirs", "srdf", "locked_joints"):
            if v.get(key):
                raise InvalidValueError(key, v[key], f"a URDF robot ('{spec}' is built in and has none)")
    elif spec.endswith(".urdf") or "/" in spec:
        packages = [str(_path(d, base_dir)) for d in v["package_dirs"].split()]
        srdf = _path(v["srdf"], base_dir, packages) if v.get("srdf") else None
        if srdf is not None and not srdf.is_file():
            raise InvalidValueError("srdf", v["srdf"], f"an SRDF file ({srdf} does not exist)")
        robot = load_urdf(
            _path(spec, base_dir, packages),
            passive_joints=passive,
            package_dirs=packages,
            srdf=srdf,
            locked_joints=parse_locked_joints(v["locked_joints"]),
            lock_reference=named_start,
        )
    else:
        raise UnknownNameError("robot", spec, [*BUILTIN_ROBOTS, "<path>.urdf"])
    dynamic = v["mode"] == "dynamic"
    mimic_left = [j for j in robot.mimic_joints if j in list(robot.model.names)] if dynamic else []
    if mimic_left:
        raise InvalidValueError(
            "mode",
            "dynamic",
            f"kinematic mode, or the mimic joints {', '.join(mimic_left)} locked (locked_joints): Pinocchio's ABA "
            "does not support mimic joints",
        )
    dyn: Dynamics
    if dynamic:
        dyn = ArticulatedDynamics(robot, v["integrator"], v["integration_step"], v["effort_limit"])
    else:
        dyn = KinematicJoints(robot, v["velocity_limit"])
    unbounded = [d.name for d in robot.dofs if not d.wraps and not (math.isfinite(d.lower) and math.isfinite(d.upper))]
    if unbounded:
        raise InvalidValueError(
            "robot",
            spec,
            f"position limits on every sliding joint: {', '.join(unbounded)} have none (a URDF planar joint's x "
            "and y never do, and the urdf problem has no key to give them): model the base as two prismatic "
            "joints with limits and a continuous joint",
        )
    layout = StateLayout(
        robot.dofs, velocities=dynamic, velocity_limit=v["velocity_limit"], velocity_weight=v["velocity_weight"]
    )
    default_start = np.zeros(layout.dim)
    for i, d in enumerate(robot.dofs):  # mid-range of bounded joints
        if not d.wraps:
            default_start[i] = 0.0 if d.lower <= 0.0 <= d.upper else 0.5 * (d.lower + d.upper)
    if named_start is not None:
        refs = robot.reference_configurations()
        if named_start not in refs:
            where = f"the SRDF {robot.srdf}" if robot.srdf else "no SRDF (set srdf = <file>)"
            raise UnknownNameError("named start configuration", named_start, sorted(refs), where=where)
        default_start[: robot.n_dofs] = refs[named_start]
        v = {**v, "start": None}
    start = param_vector(v, "start", default_start, layout.dim, layout.names)
    ts: TaskSpace | None = None
    if v.get("frame"):
        axes_txt = v["task_axes"].lower()
        if not axes_txt or any(c not in "xyz" for c in axes_txt) or len(set(axes_txt)) != len(axes_txt):
            raise InvalidValueError("task_axes", v["task_axes"], "letters among x, y, z, each at most once, e.g. xy")
        ts = FramePosition(robot, v["frame"], ["xyz".index(c) for c in axes_txt])
    goal: StateGoal | TaskGoal
    if v.get("goal_position") is not None and v.get("goal") is not None:
        raise InvalidValueError("goal", v["goal"], "either goal (a state) or goal_position (a task point), not both")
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
    problem = finish_problem("urdf", robot, dyn, layout, v, start, goal, ts, f"robot {robot.name} from {robot.source}")
    speeds = dyn.control_high if not dynamic else layout.high[robot.n_dofs :]
    warn_if_step_skips_obstacles(robot, problem.world, speeds, problem.propagation_step)
    return problem


def thinnest_obstacle(world: World) -> tuple[str, float] | None:
    """The obstacle with the smallest extent along its own axes (its local bounding box), and that extent [m]."""
    thinnest: tuple[str, float] | None = None
    for name, geometry, _ in world.coal_objects():
        geometry.computeLocalAABB()
        box = geometry.aabb_local
        extent = float(np.min(np.asarray(box.max_) - np.asarray(box.min_)))
        if thinnest is None or extent < thinnest[1]:
            thinnest = (name, extent)
    return thinnest


def warn_if_step_skips_obstacles(robot: Robot, world: World, joint_speeds: Any, step: float) -> float | None:
    """Warn when a point of the robot can move further than the thinnest obstacle between two checked states.

    OMPL checks a control path's validity at its propagation steps only, so a link that moves
    more than an obstacle's thickness in one step can pass through it unseen.
    :meth:`~ompl_taskspace.robots.robot.Robot.max_point_speed` bounds every point's speed at the
    joints' speed bounds; the warning names the step that keeps that motion within half the
    thinnest obstacle.

    Returns:
        The largest motion of a point in one step [m], or None when there is no obstacle.
    """
    thinnest = thinnest_obstacle(world)
    if thinnest is None:
        return None
    motion = step * robot.max_point_speed(joint_speeds)
    name, extent = thinnest
    key = (robot.source, name, round(step, 12), round(motion, 12))
    if motion > extent and key not in _WARNED:  # once per robot, obstacle and step: a benchmark builds it per run
        _WARNED.add(key)
        safe = 0.5 * extent / (motion / step)
        log.warning(
            "propagation_step %.3g s lets a point of %s move up to %.3g m between checked states, more than "
            "'%s' is thick (%.3g m): a link can pass through it unseen; propagation_step = %.2g keeps it "
            "within half that (with max_control_steps scaled to keep the control durations)",
            step,
            robot.name,
            motion,
            name,
            extent,
            safe,
        )
    return motion
