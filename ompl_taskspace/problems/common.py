"""The parameters and building steps the built-in problems share.

Each built-in problem (:mod:`~ompl_taskspace.problems.pendulum`, ``acrobot``, ``arm``,
``passive_arm``, ``car``, ``urdf``) declares its own parameters and adds the shared groups from
here: the goal and world (:func:`common_params`), the control timing (:func:`timing_params`), the
integrator (:func:`dynamic_params`), the dynamics model of the chains (:func:`closed_form_param`,
:func:`nlink_model_param`) and the COM task space of the swing-ups (:func:`com_task_params`).
Its builder reads vectors with :func:`param_vector` and ends with :func:`finish_problem`, which
builds the world and the collision checker and assembles the :class:`~ompl_taskspace.core.problem.Problem`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.collision import make_checker
from ompl_taskspace.core.dynamics import ArticulatedDynamics, Dynamics
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, TaskGoal
from ompl_taskspace.core.world import World
from ompl_taskspace.robots.chain_dynamics import ClosedFormChainDynamics
from ompl_taskspace.robots.robot import Robot
from ompl_taskspace.spaces.com_task_space import com_phase_space
from ompl_taskspace.spaces.state_space import StateLayout
from ompl_taskspace.spaces.task_space import TaskSpace


def timing_params(step: float, min_steps: int, max_steps: int) -> list[Param]:
    """The control timing: OMPL's propagation step and the range of a control's duration.

    Args:
        step: Default propagation step [s].
        min_steps: Default shortest control duration, in propagation steps.
        max_steps: Default longest control duration, in propagation steps.
    """
    return [
        Param("propagation_step", "float", step, "OMPL propagation step size [s]", low=1e-6),
        Param("min_control_steps", "int", min_steps, "shortest control duration, in propagation steps", low=1),
        Param("max_control_steps", "int", max_steps, "longest control duration, in propagation steps", low=1),
    ]


def dynamic_params(step: float = 0.005, integrator: str = "semi_implicit_euler") -> list[Param]:
    """The integrator of the dynamics and its largest sub-step.

    Args:
        step: Default largest integration sub-step [s].
        integrator: Default integrator (``semi_implicit_euler`` or ``rk4``).
    """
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


def closed_form_param() -> list[Param]:
    """The ``dynamics_model`` choice of the small chains (pendulum, acrobot): closed form or Pinocchio."""
    return [
        Param(
            "dynamics_model",
            "choice",
            "closed_form",
            "closed-form equations (fast, batch; cross-checked against Pinocchio) or Pinocchio ABA",
            choices=("closed_form", "pinocchio"),
        )
    ]


def chain_dynamics(robot: Robot, v: dict[str, Any]) -> Dynamics:
    """The dynamics :func:`closed_form_param` chose: closed-form chain equations or Pinocchio's ABA.

    Args:
        robot: The pendulum or acrobot.
        v: The problem's parameter values (``dynamics_model``, ``integrator``, ``integration_step``).
    """
    cls = ClosedFormChainDynamics if v["dynamics_model"] == "closed_form" else ArticulatedDynamics
    dyn = cls(robot, v["integrator"], v["integration_step"])
    bound = damping_bound(dyn)
    if min(v["integration_step"], v.get("propagation_step", math.inf)) > bound:  # every propagation diverges
        raise InvalidValueError(
            "integration_step",
            v["integration_step"],
            f"at most {bound:.3g} s: {v['integrator']} is unstable on this robot's joint damping above "
            f"c / lambda_max(M^-1 B) = {bound:.3g} s (every propagation would diverge)",
        )
    return dyn


def damping_bound(dyn: ArticulatedDynamics) -> float:
    """The largest integration step [s] at which the explicit integrator is stable on the joint damping alone.

    The damped mode ``M v' = -B v`` decays at the rates ``lambda`` of ``M^-1 B``; an explicit step ``h`` keeps the
    fastest of them only for ``h lambda_max <= c`` (2 for semi-implicit Euler, 2.785 for RK4). Taken at the neutral
    (hanging) configuration; ``inf`` without damping.
    """
    from ompl_taskspace.robots.passive_arm import STABILITY_LIMITS

    B = np.diag(np.asarray(dyn.damping, dtype=float))
    if not np.any(B > 0):
        return math.inf
    import pinocchio as pin

    M = np.array(pin.crba(dyn.model, dyn.model.createData(), pin.neutral(dyn.model)))
    M = np.triu(M) + np.triu(M, 1).T
    rate = float(np.max(np.real(np.linalg.eigvals(np.linalg.solve(M, B)))))
    return math.inf if rate <= 0 else STABILITY_LIMITS[dyn.integrator] / rate


def nlink_model_param() -> list[Param]:
    """The ``dynamics_model`` choice of the N-link chains (dynamic arm, passive arm)."""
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


def nlink_dynamics(robot: Robot, v: dict[str, Any]) -> Dynamics:
    """The dynamics :func:`nlink_model_param` chose; ``auto`` is Pinocchio up to ``robot.max_pinocchio_dofs`` links.

    Args:
        robot: The N-link planar chain.
        v: The problem's parameter values (``dynamics_model``, ``integrator``, ``integration_step``).
    """
    from ompl_taskspace.robots.planar_dynamics import PlanarChainDynamics

    model = v["dynamics_model"]
    if model == "auto":
        model = "pinocchio" if robot.n_dofs <= robot.max_pinocchio_dofs else "closed_form"
    if model == "closed_form":
        return PlanarChainDynamics(robot, v["integrator"], v["integration_step"])
    return ArticulatedDynamics(robot, v["integrator"], v["integration_step"])


def common_params(goal_radius: float, obstacles: str = "") -> list[Param]:
    """The parameters every built-in problem has: goal threshold, obstacles, collision checking, start.

    Args:
        goal_radius: Default goal threshold.
        obstacles: Default obstacles, in the ``obstacles`` parameter's text form.
    """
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


def param_vector(v: dict[str, Any], key: str, default: Any, n: int, names: list[str]) -> np.ndarray:
    """The vector parameter ``v[key]`` (``default`` when it is not set), checked to have ``n`` values.

    Args:
        v: The problem's parameter values.
        key: The parameter's name.
        default: The value when ``v[key]`` is ``None``.
        n: The required number of values.
        names: The names of the values, for the error message.

    Raises:
        InvalidValueError: The vector does not have ``n`` values.
    """
    value = v.get(key)
    x = np.asarray(default if value is None else value, dtype=float).reshape(-1)
    if x.size != n:
        raise InvalidValueError(key, value, f"{n} values ({', '.join(names)})")
    return x


def finish_problem(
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
    """The problem from its parts: the world and collision checker from ``v``, the start wrapped into the layout.

    Args:
        name: The problem's registered name.
        robot: The robot.
        dynamics: Its dynamics.
        layout: The state layout.
        v: The problem's parameter values (timing, ``obstacles``, ``self_collision``,
            ``collision_checker``, ``_base_dir``).
        start: The start state.
        goal: The goal.
        task_space: The task space, if the problem has one.
        description: One line for logs.
        **extras: What the problem's own planners and replays need besides the above.

    Raises:
        InvalidValueError: ``min_control_steps`` exceeds ``max_control_steps``.
    """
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


def com_task_params(com_speed: float, hip_range: float, hip_speed: float, why: str) -> list[Param]:
    """The sampling bounds of the COM phase spaces (``task_space = com`` or ``com_hip``).

    Args:
        com_speed: Default bound of the COM angle's rate [rad/s].
        hip_range: Default bound of the hip angle [rad].
        hip_speed: Default bound of the hip's rate [rad/s].
        why: Why ``hip_range`` has its default, for the parameter's documentation.
    """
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


def com_task_space(robot: Robot, v: dict[str, Any], hip: float = 0.5) -> TaskSpace | None:
    """The problem's COM task space: none, the polar COM phase, or the (COM angle, hip joint) phase.

    Args:
        robot: The chain.
        v: The problem's parameter values (``task_space`` and the bounds of :func:`com_task_params`).
        hip: With ``task_space = com_hip``: the fraction of the chain whose nearest actuated joint is the hip.
    """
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
