"""``passive-arm``: the N-link vertical arm with a passive base joint, swung up from hanging to upright.

The base joint has no actuator, the other ``n_links - 1`` joints do; the state is the ``2 N``
positions and velocities with all zeros hanging at rest, and the goal the weighted state
distance to ``(pi, 0, ..., 0)`` (positions weighted 1, velocities ``goal_velocity_weight``). The
optional task space is a phase of the centre of mass (``task_space = com``: the polar COM;
``com_hip``: the COM angle and the actuated joint nearest the fraction ``hip`` of the chain), see
:func:`~ompl_taskspace.spaces.com_task_space.com_phase_space`.

**Integration step.** The chain integrates with RK4 by default. Explicit integration is stable
on the joint damping only below ``c / lambda_max(M^-1 B)`` (``c = 2.785`` for RK4, 2 for
semi-implicit Euler; :func:`~ompl_taskspace.robots.passive_arm.damping_step_bound`), and the light
tip links of a long chain make that rate large: at damping 0.01 N m s/rad it is 60 ms at N = 5,
6.3 ms at N = 10, 0.74 ms at N = 20 and 0.047 ms at N = 50. A fixed 10 ms sub-step therefore
diverged from N = 10 on. Unset, ``integration_step`` is 10 ms or half the bound of the chain
(at the straight chain and the start, the larger of the two rates), whichever is smaller; the
half keeps the damped mode's factor per step positive (``R(-1.39) = 0.28``) with room for the
velocity-dependent terms the bound leaves out. A step set above the bound is refused, naming it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, register_problem
from ompl_taskspace.problems.common import (
    com_task_params,
    com_task_space,
    common_params,
    finish_problem,
    nlink_dynamics,
    nlink_model_param,
    param_vector,
    timing_params,
)
from ompl_taskspace.robots import make_passive_arm
from ompl_taskspace.robots.passive_arm import damping_step_bound
from ompl_taskspace.robots.robot import Robot
from ompl_taskspace.spaces.state_space import StateLayout

#: the default integration sub-step where the damping allows it [s]
DEFAULT_INTEGRATION_STEP = 0.01
#: the default sub-step's fraction of the damping's stability bound (see the module docstring)
STABILITY_MARGIN = 0.5


def passive_arm_integration_params() -> list[Param]:
    """The integrator and its sub-step (default: from the chain's own stability bound)."""
    return [
        Param(
            "integrator",
            "choice",
            "rk4",
            "integrator of the dynamics",
            choices=("semi_implicit_euler", "rk4"),
        ),
        Param(
            "integration_step",
            "float",
            None,
            f"largest integration sub-step [s]; default {DEFAULT_INTEGRATION_STEP:g} s or {STABILITY_MARGIN:g} of the "
            "joint damping's stability bound c / lambda_max(M^-1 B), whichever is smaller (steps above the bound "
            "are refused)",
            low=1e-6,
        ),
    ]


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
        *com_task_params(8.0, 0.5, 3.0, "near the straight chain: the held chain swings as a two-link acrobot"),
        *common_params(0.5),
        *passive_arm_integration_params(),
        *nlink_model_param(),
        *timing_params(0.05, 1, 10),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The passive-base arm problem from its parameter values (see the registered schema)."""
    n = v["n_links"]
    robot = make_passive_arm(
        n, v["total_length"], v["total_mass"], v["velocity_limit"], v["effort_limit"], v["damping"]
    )
    return build_passive_chain("passive-arm", robot, v, f"{n}-link passive-base arm swing-up")


def build_passive_chain(name: str, robot: Robot, v: dict[str, Any], description: str, **extras: Any) -> Problem:
    """The swing-up problem of a passive-base chain: the passive-arm's start, goal, task space and integration.

    Args:
        name: The problem's registered name.
        robot: The chain (passive base joint first).
        v: The problem's parameter values (the passive-arm's schema but for the arm's shape).
        description: One line for logs.
        **extras: Passed to :func:`~ompl_taskspace.problems.common.finish_problem`.

    Raises:
        InvalidValueError: ``integration_step`` is above the damping's stability bound.
    """
    n = robot.n_dofs
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = param_vector(v, "start", np.zeros(2 * n), 2 * n, layout.names)
    values = dict(v)
    values["integration_step"] = integration_step(robot, v, start[:n])
    dyn = nlink_dynamics(robot, values)
    upright = np.zeros(2 * n)
    upright[0] = math.pi
    weights = np.concatenate([np.ones(n), np.full(n, v["goal_velocity_weight"])])
    goal = StateGoal(param_vector(v, "goal", upright, 2 * n, layout.names), v["goal_radius"], weights)
    ts = com_task_space(robot, v, v["hip"])
    return finish_problem(name, robot, dyn, layout, v, start, goal, ts, description, **extras)


def integration_step(robot: Robot, v: dict[str, Any], q_start: np.ndarray) -> float:
    """The sub-step [s] of ``v["integration_step"]``, or its default for this chain (module docstring).

    Raises:
        InvalidValueError: The set step, or the propagation step when it is shorter, is above the
            damping's stability bound: every propagation would diverge to NaN.
    """
    bound = damping_step_bound(robot.metadata["links"], v["integrator"], q_start)
    auto = min(DEFAULT_INTEGRATION_STEP, STABILITY_MARGIN * bound)
    step = v.get("integration_step")
    if step is None:
        return auto
    if min(step, v["propagation_step"]) > bound:
        raise InvalidValueError(
            "integration_step",
            step,
            f"at most {bound:.3g} s: {v['integrator']} is unstable on this chain's joint damping above "
            f"c / lambda_max(M^-1 B) = {bound:.3g} s (every propagation diverges); unset, it is {auto:.3g} s",
        )
    return float(step)
