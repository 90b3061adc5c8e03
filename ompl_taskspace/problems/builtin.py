"""The built-in planning problems and the "from parts" problem (any URDF).

Every problem's parameters are listed by ``ompl-taskspace list --params`` and in the README
(generated from this module by ``python -m ompl_taskspace.cli.docs``). Problem names: ``pendulum``,
``acrobot``, ``arm``, ``passive-arm``, ``car`` and ``urdf`` (a robot from a file or a built-in
robot name, with a world, start, goal and task space given as parts).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.collision import make_checker
from ompl_taskspace.core.dynamics import ArticulatedDynamics, Dynamics, KinematicJoints
from ompl_taskspace.core.exceptions import InvalidProblemError, InvalidValueError, UnknownNameError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, TaskGoal, register_problem
from ompl_taskspace.core.world import World
from ompl_taskspace.robots import (
    KinematicCar,
    make_acrobot,
    make_car,
    make_passive_arm,
    make_pendulum,
    make_planar_arm,
)
from ompl_taskspace.robots.chain_dynamics import ClosedFormChainDynamics
from ompl_taskspace.robots.robot import Robot
from ompl_taskspace.spaces.com_task_space import com_phase_space
from ompl_taskspace.spaces.state_space import StateLayout
from ompl_taskspace.spaces.task_space import FramePosition, PlanarEndEffector, TaskSpace

POS = 0.0  # lower bound of positive quantities (exclusive checks happen in the builders)


def _timing(step: float, min_steps: int, max_steps: int) -> list[Param]:
    return [
        Param("propagation_step", "float", step, "OMPL propagation step size [s]", low=1e-6),
        Param("min_control_steps", "int", min_steps, "shortest control duration, in propagation steps", low=1),
        Param("max_control_steps", "int", max_steps, "longest control duration, in propagation steps", low=1),
    ]


def _dynamic_params(step: float = 0.005, integrator: str = "semi_implicit_euler") -> list[Param]:
    return [
        Param(
            "integrator",
            "choice",
            integrator,
            "integrator of the Pinocchio dynamics",
            choices=("semi_implicit_euler", "rk4"),
        ),
        Param("integration_step", "float", step, "largest integration sub-step [s]", low=1e-6),
    ]


def _closed_form_param() -> list[Param]:
    return [
        Param(
            "dynamics_model",
            "choice",
            "closed_form",
            "closed-form equations (fast, batch; cross-checked against Pinocchio) or Pinocchio ABA",
            choices=("closed_form", "pinocchio"),
        )
    ]


def _chain_dynamics(robot: Robot, v: dict[str, Any]) -> Dynamics:
    cls = ClosedFormChainDynamics if v["dynamics_model"] == "closed_form" else ArticulatedDynamics
    return cls(robot, v["integrator"], v["integration_step"])


def _nlink_model_param() -> list[Param]:
    return [
        Param(
            "dynamics_model",
            "choice",
            "auto",
            "Pinocchio ABA, closed-form planar chain dynamics (any N, batched), or auto (Pinocchio up to "
            "max_pinocchio_dofs links)",
            choices=("auto", "pinocchio", "closed_form"),
        )
    ]


def _nlink_dynamics(robot: Robot, v: dict[str, Any]) -> Dynamics:
    from ompl_taskspace.robots.planar_dynamics import PlanarChainDynamics

    model = v["dynamics_model"]
    if model == "auto":
        model = "pinocchio" if robot.n_dofs <= robot.max_pinocchio_dofs else "closed_form"
    if model == "closed_form":
        return PlanarChainDynamics(robot, v["integrator"], v["integration_step"])
    return ArticulatedDynamics(robot, v["integrator"], v["integration_step"])


def _common(goal_radius: float, obstacles: str = "") -> list[Param]:
    return [
        Param(
            "goal_radius",
            "float",
            goal_radius,
            "goal threshold (weighted state distance or task-space distance)",
            low=1e-9,
        ),
        Param("obstacles", "obstacles", obstacles, "obstacles, e.g. circle(u, w, r); rect(u, w, su, sw, yaw)"),
        Param("self_collision", "bool", False, "check the robot's links against each other"),
        Param(
            "collision_checker",
            "choice",
            "auto",
            "coal (any robot), planar (vectorised 2D chains) or auto",
            choices=("auto", "coal", "planar"),
        ),
        Param("velocity_weight", "float", 0.5, "weight of the velocity subspace in OMPL's state distance", low=1e-9),
        Param("start", "floats", None, "start state (positions, then velocities) [rad, m, rad/s]"),
    ]


def _timing_check(v: dict[str, Any]) -> None:
    if v["min_control_steps"] > v["max_control_steps"]:
        raise InvalidValueError(
            "min_control_steps", v["min_control_steps"], f"at most max_control_steps = {v['max_control_steps']}"
        )


def _vector(v: dict[str, Any], key: str, default: Any, n: int, names: list[str]) -> np.ndarray:
    value = v.get(key)
    x = np.asarray(default if value is None else value, dtype=float).reshape(-1)
    if x.size != n:
        raise InvalidValueError(key, value, f"{n} values ({', '.join(names)})")
    return x


def _finish(
    name: str,
    robot: Robot,
    dynamics: Dynamics,
    layout: StateLayout,
    v: dict[str, Any],
    start: np.ndarray,
    goal: StateGoal | TaskGoal,
    task_space: TaskSpace | None,
    description: str,
    **extras: Any,
) -> Problem:
    _timing_check(v)
    world = World(list(v.get("obstacles") or []), plane=robot.plane or "xy", base_dir=v.get("_base_dir"))
    checker = make_checker(robot, world, bool(v.get("self_collision")), v.get("collision_checker", "auto"))
    return Problem(
        name=name,
        robot=robot,
        dynamics=dynamics,
        layout=layout,
        world=world,
        checker=checker,
        start=layout.wrap(start.copy()),
        goal=goal,
        task_space=task_space,
        propagation_step=v["propagation_step"],
        min_control_steps=v["min_control_steps"],
        max_control_steps=v["max_control_steps"],
        description=description,
        extras=extras,
    )


def _com_task_params(com_speed: float, hip_range: float, hip_speed: float, why: str) -> list[Param]:
    """The sampling bounds of the COM phase spaces (``task_space = com`` or ``com_hip``)."""
    return [
        Param(
            "task_com_speed",
            "float",
            com_speed,
            "task_space = com or com_hip: sampling bound of the COM angle's rate [rad/s]",
            low=1e-9,
        ),
        Param(
            "task_hip_range",
            "float",
            hip_range,
            f"task_space = com_hip: sampling bound of the hip angle [rad] ({why})",
            low=1e-9,
            high=math.pi,
        ),
        Param(
            "task_hip_speed",
            "float",
            hip_speed,
            "task_space = com_hip: sampling bound of the hip's rate [rad/s]",
            low=1e-9,
        ),
    ]


def _com_task_space(robot: Robot, v: dict[str, Any], hip: float = 0.5) -> TaskSpace | None:
    """The problem's COM task space: none, the polar COM phase, or the (COM angle, hip joint) phase."""
    kind = v["task_space"]
    if kind == "none":
        return None
    if kind == "com":
        return com_phase_space(robot, angular_speed=v["task_com_speed"])
    return com_phase_space(
        robot,
        hip=hip,
        angular_speed=v["task_com_speed"],
        hip_range=v["task_hip_range"],
        hip_speed=v["task_hip_speed"],
    )


# ---------------------------------------------------------------------------- pendulum
@register_problem(
    "pendulum",
    "torque-limited pendulum swing-up: hanging at rest -> upright at rest",
    [
        Param("mass", "float", 1.0, "bob mass [kg]", low=1e-9),
        Param("length", "float", 1.0, "pendulum length [m]", low=1e-9),
        Param("damping", "float", 0.1, "viscous damping [N m s/rad]", low=0.0),
        Param(
            "torque_limit", "float", 5.0, "torque bound [N m] (m g l = 9.81 N m lifts it quasi-statically)", low=1e-9
        ),
        Param("velocity_limit", "float", 8.0, "angular velocity bound [rad/s]", low=1e-9),
        Param("model", "choice", "point", "point mass at the tip or uniform rod", choices=("point", "rod")),
        Param("goal", "floats", None, "goal state (theta, omega); default upright at rest (pi, 0)", length=2),
        Param("goal_weights", "floats", [1.0, 0.25], "weights of (theta, omega) in the goal distance", length=2),
        *_common(0.15),
        *_dynamic_params(),
        *_closed_form_param(),
        *_timing(0.05, 1, 10),
    ],
)
def _pendulum(v: dict[str, Any]) -> Problem:
    robot = make_pendulum(v["mass"], v["length"], v["damping"], v["torque_limit"], v["velocity_limit"], v["model"])
    dyn = _chain_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = _vector(v, "start", [0.0, 0.0], 2, layout.names)
    goal = StateGoal(
        _vector(v, "goal", [math.pi, 0.0], 2, layout.names), v["goal_radius"], np.asarray(v["goal_weights"])
    )
    return _finish("pendulum", robot, dyn, layout, v, start, goal, None, "pendulum swing-up")


# ---------------------------------------------------------------------------- acrobot
@register_problem(
    "acrobot",
    "Spong's acrobot swing-up: hanging at rest -> both links upright at rest",
    [
        Param(
            "torque_limit",
            "float",
            2.0,
            "elbow torque bound [N m] (gravity torque on the elbow link up to m2 g lc2 = 9.81 N m)",
            low=1e-9,
        ),
        Param("damping", "float", 0.1, "viscous damping of both joints [N m s/rad]", low=0.0),
        Param("velocity_limit_1", "float", 10.0, "shoulder velocity bound [rad/s]", low=1e-9),
        Param("velocity_limit_2", "float", 15.0, "elbow velocity bound [rad/s]", low=1e-9),
        Param("goal", "floats", None, "goal state (q1, q2, v1, v2); default upright at rest (pi, 0, 0, 0)", length=4),
        Param(
            "goal_weights",
            "floats",
            [1.0, 1.0, 0.2, 0.2],
            "weights of (q1, q2, v1, v2) in the goal distance (with goal_radius 0.3: |v| <= 1.5 rad/s at the goal)",
            length=4,
        ),
        Param(
            "task_space",
            "choice",
            "none",
            "task space (TS-RRT, KPIECE/EST projection): none; com = phase of the polar centre of mass; "
            "com_hip = phase of (COM angle, elbow)",
            choices=("none", "com", "com_hip"),
        ),
        *_com_task_params(
            20.0,
            math.pi,
            15.0,
            "the elbow's whole turn: an energy-pumping swing-up whirls the elbow through it",
        ),
        *_common(0.3),
        *_dynamic_params(),
        *_closed_form_param(),
        *_timing(0.05, 1, 10),
    ],
)
def _acrobot(v: dict[str, Any]) -> Problem:
    robot = make_acrobot(v["torque_limit"], v["velocity_limit_1"], v["velocity_limit_2"], v["damping"])
    dyn = _chain_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = _vector(v, "start", [0.0, 0.0, 0.0, 0.0], 4, layout.names)
    goal = StateGoal(
        _vector(v, "goal", [math.pi, 0.0, 0.0, 0.0], 4, layout.names), v["goal_radius"], np.asarray(v["goal_weights"])
    )
    ts = _com_task_space(robot, v)
    return _finish("acrobot", robot, dyn, layout, v, start, goal, ts, "acrobot swing-up")


# ---------------------------------------------------------------------------- planar arm
#: the default obstacle field of the arm problem: between the start posture (straight up)
#: and the goal disc (lower right), leaving gaps the arm can reach through
ARM_OBSTACLES = (
    "circle(0.45, 0.55, 0.12); circle(0.7, 0.15, 0.1); circle(0.25, 0.2, 0.08); rect(0.5, -0.2, 0.4, 0.06, 0.3)"
)


@register_problem(
    "arm",
    "N-link planar arm: bring the end effector into a disc among obstacles",
    [
        Param("n_links", "int", 10, "number of links N (fixed total length)", low=1, high=5000),
        Param(
            "mode",
            "choice",
            "kinematic",
            "kinematic (controls: joint velocities) or dynamic (controls: torques)",
            choices=("kinematic", "dynamic"),
        ),
        Param("total_length", "float", 1.0, "arm length L [m]", low=1e-9),
        Param("total_mass", "float", 1.0, "arm mass [kg] (dynamic mode)", low=1e-9),
        Param("joint_limit", "float", math.pi, "symmetric joint limit [rad]; inf for continuous joints", low=1e-9),
        Param("velocity_limit", "float", 1.0, "joint velocity bound [rad/s]", low=1e-9),
        Param("effort_limit", "float", 1.0, "joint torque bound [N m] (dynamic mode)", low=1e-9),
        Param("damping", "float", 0.0, "joint damping [N m s/rad] (dynamic mode)", low=0.0),
        Param("link_radius", "float", None, "capsule radius [m] (default min(0.01, L/(4N)))", low=1e-9),
        Param(
            "start_angle",
            "float",
            math.pi / 2,
            "direction of the straight start posture [rad] (when start is not given)",
        ),
        Param("goal_position", "floats", [0.55, -0.45], "end-effector goal point (x, y) [m]", length=2),
        Param("max_pinocchio_dofs", "int", 200, "largest N for which Pinocchio data is built", low=1),
        *[p for p in _common(0.05, ARM_OBSTACLES) if p.name != "self_collision"],
        Param("self_collision", "bool", None, "check links against each other (default: on for N <= 200)"),
        *_dynamic_params(0.01, "rk4"),
        *_nlink_model_param(),
        *_timing(0.1, 1, 5),
    ],
)
def _arm(v: dict[str, Any]) -> Problem:
    n = v["n_links"]
    robot = make_planar_arm(
        n,
        v["total_length"],
        v["total_mass"],
        v["joint_limit"],
        v["velocity_limit"],
        v["effort_limit"],
        v["damping"],
        v["link_radius"],
        v["max_pinocchio_dofs"],
    )
    if v["self_collision"] is None:
        v["self_collision"] = n <= 200
    dynamic = v["mode"] == "dynamic"
    dyn: Dynamics = _nlink_dynamics(robot, v) if dynamic else KinematicJoints(robot)
    layout = StateLayout(robot.dofs, velocities=dynamic, velocity_weight=v["velocity_weight"])
    default_start = np.zeros(layout.dim)
    default_start[0] = v["start_angle"]
    start = _vector(v, "start", default_start, layout.dim, layout.names)
    assert robot.chain is not None
    ts = PlanarEndEffector(robot.chain)
    goal_point = np.asarray(v["goal_position"], dtype=float)
    reach = robot.chain.total_length
    if np.linalg.norm(goal_point - np.asarray(robot.chain.base)) > reach + v["goal_radius"]:
        raise InvalidProblemError(
            f"goal_position {goal_point.tolist()} is {np.linalg.norm(goal_point):.3f} m from the base, "
            f"beyond the arm's reach of {reach:g} m (+ goal_radius): unreachable by construction"
        )
    goal = TaskGoal(ts, goal_point, v["goal_radius"])
    return _finish("arm", robot, dyn, layout, v, start, goal, ts, f"{n}-link planar arm, end-effector goal")


# ---------------------------------------------------------------------------- passive arm
@register_problem(
    "passive-arm",
    "N-link arm with a passive base joint: swing-up from hanging at rest to upright",
    [
        Param("n_links", "int", 5, "number of links N >= 2 (fixed total length)", low=2, high=200),
        Param("total_length", "float", 1.0, "arm length [m]", low=1e-9),
        Param("total_mass", "float", 1.0, "arm mass [kg]", low=1e-9),
        Param("effort_limit", "float", 1.0, "torque bound of the actuated joints [N m]", low=1e-9),
        Param("velocity_limit", "float", 12.0, "joint velocity bound [rad/s]", low=1e-9),
        Param("damping", "float", 0.01, "joint damping [N m s/rad]", low=0.0),
        Param("goal", "floats", None, "goal state; default upright at rest (pi, 0, ..., 0)"),
        Param("goal_velocity_weight", "float", 0.1, "weight of velocities in the goal distance", low=0.0),
        Param(
            "task_space",
            "choice",
            "none",
            "task space (TS-RRT, KPIECE/EST projection): none; com = phase of the polar centre of mass; "
            "com_hip = phase of (COM angle, hip joint)",
            choices=("none", "com", "com_hip"),
        ),
        Param(
            "hip",
            "float",
            0.4,
            "task_space = com_hip: the hip is the actuated joint nearest this fraction of the chain "
            "(0.4: at mid-chain the free hip reaches the 12 rad/s bound within 0.5 s of a swing at N = 10)",
            low=0.0,
            high=1.0,
        ),
        *_com_task_params(8.0, 0.5, 3.0, "near the straight chain: the held chain swings as a two-link acrobot"),
        *_common(0.5),
        *_dynamic_params(0.01, "rk4"),
        *_nlink_model_param(),
        *_timing(0.05, 1, 10),
    ],
)
def _passive_arm(v: dict[str, Any]) -> Problem:
    n = v["n_links"]
    robot = make_passive_arm(
        n, v["total_length"], v["total_mass"], v["velocity_limit"], v["effort_limit"], v["damping"]
    )
    dyn = _nlink_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = _vector(v, "start", np.zeros(2 * n), 2 * n, layout.names)
    upright = np.zeros(2 * n)
    upright[0] = math.pi
    weights = np.concatenate([np.ones(n), np.full(n, v["goal_velocity_weight"])])
    goal = StateGoal(_vector(v, "goal", upright, 2 * n, layout.names), v["goal_radius"], weights)
    ts = _com_task_space(robot, v, v["hip"])
    return _finish("passive-arm", robot, dyn, layout, v, start, goal, ts, f"{n}-link passive-base arm swing-up")


# ---------------------------------------------------------------------------- car
#: default car world: two walls (0.3 m thick) across a 10 m x 10 m square, each with one narrow
#: door 0.35 m wide (the car is 0.4 m x 0.2 m, so it must pass nearly aligned), at opposite
#: ends (y = 8.5 m, then 1.5 m), so that the car must drive an S from (1, 1) to (9, 9)
CAR_OBSTACLES = (
    "rect(5, 4.1625, 0.3, 8.325); rect(5, 9.3375, 0.3, 1.325); "
    "rect(7.5, 0.6625, 0.3, 1.325); rect(7.5, 5.8375, 0.3, 8.325)"
)


@register_problem(
    "car",
    "kinematic car through narrow doors in walls",
    [
        Param("bounds", "floats", [0.0, 10.0, 0.0, 10.0], "workspace (xmin, xmax, ymin, ymax) [m]", length=4),
        Param(
            "steering",
            "choice",
            "angle",
            "controls (speed, steering angle) or (speed, turn rate)",
            choices=("angle", "turn_rate"),
        ),
        Param("speed_limit", "float", 1.0, "speed bound [m/s]", low=1e-9),
        Param("steering_limit", "float", 0.6, "steering angle bound [rad]", low=1e-9, high=1.5),
        Param("turn_rate_limit", "float", 2.0, "turn rate bound [rad/s]", low=1e-9),
        Param("wheelbase", "float", 0.3, "wheelbase [m]", low=1e-9),
        Param("reverse", "bool", True, "allow negative speeds"),
        Param("goal", "floats", [9.0, 9.0, 0.0], "goal pose (x, y, theta) [m, m, rad]", length=3),
        Param("goal_weights", "floats", [1.0, 1.0, 0.0], "weights of (x, y, theta) in the goal distance", length=3),
        *_common(0.3, CAR_OBSTACLES),
        *_timing(0.1, 1, 20),
    ],
)
def _car(v: dict[str, Any]) -> Problem:
    robot = make_car(tuple(v["bounds"]))  # type: ignore[arg-type]
    dyn = KinematicCar(
        v["wheelbase"], v["speed_limit"], v["steering"], v["steering_limit"], v["turn_rate_limit"], v["reverse"]
    )
    layout = StateLayout(robot.dofs, velocity_weight=v["velocity_weight"])
    start = _vector(v, "start", [1.0, 1.0, 0.0], 3, layout.names)
    goal = StateGoal(_vector(v, "goal", None, 3, layout.names), v["goal_radius"], np.asarray(v["goal_weights"]))
    return _finish("car", robot, dyn, layout, v, start, goal, None, "kinematic car through narrow passages")


# ---------------------------------------------------------------------------- from parts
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
        *_common(0.05),
        *_dynamic_params(),
        *_timing(0.05, 1, 10),
    ],
)
def _from_parts(v: dict[str, Any]) -> Problem:
    from ompl_taskspace.robots.urdf import load_urdf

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
        from pathlib import Path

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
    start = _vector(v, "start", default_start, layout.dim, layout.names)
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
            _vector(v, "goal_position", None, ts.dimension, list(v["task_axes"])),
            v["goal_radius"],
            v["goal_max_speed"],
        )
    elif v.get("goal") is not None:
        goal = StateGoal(_vector(v, "goal", None, layout.dim, layout.names), v["goal_radius"])
    else:
        raise InvalidValueError("goal", None, "a goal: goal = <state> or goal_position = <point> (with frame)")
    return _finish("urdf", robot, dyn, layout, v, start, goal, ts, f"robot {robot.name} from {robot.source}")
