"""``arm``: the N-link planar arm that brings its end effector into a disc among obstacles.

The arm has ``n_links`` equal links of fixed total length; it starts straight (direction
``start_angle``) and must bring its end effector within ``goal_radius`` of ``goal_position``
(the task space is the end effector's ``(x, y)``,
:class:`~ompl_taskspace.spaces.task_space.PlanarEndEffector`). In ``kinematic`` mode the controls
are joint velocities and the state the joint angles; in ``dynamic`` mode the controls are torques
and the state holds the velocities too. A goal beyond the arm's reach is refused when the problem
is built.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.dynamics import Dynamics, KinematicJoints
from ompl_taskspace.core.exceptions import InvalidProblemError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, TaskGoal, register_problem
from ompl_taskspace.problems.common import (
    common_params,
    dynamic_params,
    finish_problem,
    nlink_dynamics,
    nlink_model_param,
    param_vector,
    timing_params,
)
from ompl_taskspace.problems.free_space import ChainClearance, FreeHandSampler
from ompl_taskspace.robots import make_planar_arm
from ompl_taskspace.spaces.state_space import StateLayout
from ompl_taskspace.spaces.task_space import PlanarEndEffector

#: the default obstacle field of the arm problem: between the start posture (straight up)
#: and the goal disc (lower right), leaving gaps the arm can reach through
ARM_OBSTACLES = (
    "circle(0.45, 0.55, 0.12); circle(0.7, 0.15, 0.1); circle(0.25, 0.2, 0.08); rect(0.5, -0.2, 0.4, 0.06, 0.3)"
)


#: the arm's parameters (the scene suite and OMPL's PlanarManipulator problems reuse them)
ARM_PARAMS: tuple[Param, ...] = (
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
    Param(
        "joint_limit",
        "float",
        math.pi,
        "symmetric joint limit [rad]; inf for continuous joints",
        low=1e-9,
        finite=False,
    ),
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
    Param(
        "clearance_distance",
        "float",
        None,
        "influence distance d_0 of the joints' clearance potential, TSRRT's null_space = clearance [m] (default 2 L/N)",
        low=1e-9,
    ),
    Param(
        "task_sampler",
        "choice",
        "uniform",
        "TSRRT's task samples: uniform in the reach square, or free: only hand positions within reach and "
        "clear of the obstacles (problems/free_space.py)",
        choices=("uniform", "free"),
    ),
    *[p for p in common_params(0.05, ARM_OBSTACLES) if p.name != "self_collision"],
    Param("self_collision", "bool", None, "check links against each other (default: on for N <= 200)"),
    *dynamic_params(0.01, "rk4"),
    *nlink_model_param(),
    *timing_params(0.1, 1, 5),
)


@register_problem("arm", "N-link planar arm: bring the end effector into a disc among obstacles", ARM_PARAMS)
def build(v: dict[str, Any]) -> Problem:
    """The planar arm problem from its parameter values (see the registered schema).

    Raises:
        InvalidProblemError: ``goal_position`` is farther from the base than the arm's length
            plus ``goal_radius``.
    """
    return build_arm(v, "arm", f"{v['n_links']}-link planar arm, end-effector goal")


def arm_params(drop: tuple[str, ...] = (), **defaults: Any) -> list[Param]:
    """:data:`ARM_PARAMS` without the names in ``drop``, with some defaults replaced.

    Args:
        drop: Parameters the caller sets itself (e.g. ``obstacles``, ``start``).
        **defaults: New defaults, by parameter name.
    """
    from dataclasses import replace

    out = []
    for p in ARM_PARAMS:
        if p.name in drop:
            continue
        out.append(replace(p, default=defaults[p.name]) if p.name in defaults else p)
    return out


def build_arm(v: dict[str, Any], name: str, description: str) -> Problem:
    """The planar arm from the values of :data:`ARM_PARAMS` (``v``), registered as ``name``.

    Raises:
        InvalidProblemError: ``goal_position`` is farther from the base than the arm's length
            plus ``goal_radius``.
    """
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
    dyn: Dynamics = nlink_dynamics(robot, v) if dynamic else KinematicJoints(robot)
    layout = StateLayout(robot.dofs, velocities=dynamic, velocity_weight=v["velocity_weight"])
    default_start = np.zeros(layout.dim)
    default_start[0] = v["start_angle"]
    start = param_vector(v, "start", default_start, layout.dim, layout.names)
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
    problem = finish_problem(name, robot, dyn, layout, v, start, goal, ts, description)
    if problem.world.all_planar:  # the potential of TSRRT's null_space = clearance (used by nothing else)
        influence = v.get("clearance_distance") or 2.0 * reach / n
        problem.extras["clearance"] = ChainClearance(robot.chain, problem.world, influence)
    if v.get("task_sampler", "uniform") == "free":  # hand positions within reach and clear of the obstacles
        low, high = ts.bounds
        problem.extras["task_sampler"] = FreeHandSampler(
            low, high, robot.chain.base, reach, problem.world, float(robot.link_radius)
        )
    return problem
