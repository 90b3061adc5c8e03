"""``passive-arm``: the N-link vertical arm with a passive base joint, swung up from hanging to upright.

The base joint has no actuator, the other ``n_links - 1`` joints do; the state is the ``2 N``
positions and velocities with all zeros hanging at rest, and the goal the weighted state
distance to ``(pi, 0, ..., 0)`` (positions weighted 1, velocities ``goal_velocity_weight``). The
optional task space is a phase of the centre of mass (``task_space = com``: the polar COM;
``com_hip``: the COM angle and the actuated joint nearest the fraction ``hip`` of the chain), see
:func:`~ompl_taskspace.spaces.com_task_space.com_phase_space`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, register_problem
from ompl_taskspace.problems.common import (
    com_task_params,
    com_task_space,
    common_params,
    dynamic_params,
    finish_problem,
    nlink_dynamics,
    nlink_model_param,
    param_vector,
    timing_params,
)
from ompl_taskspace.robots import make_passive_arm
from ompl_taskspace.spaces.state_space import StateLayout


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
        *dynamic_params(0.01, "rk4"),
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
    dyn = nlink_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = param_vector(v, "start", np.zeros(2 * n), 2 * n, layout.names)
    upright = np.zeros(2 * n)
    upright[0] = math.pi
    weights = np.concatenate([np.ones(n), np.full(n, v["goal_velocity_weight"])])
    goal = StateGoal(param_vector(v, "goal", upright, 2 * n, layout.names), v["goal_radius"], weights)
    ts = com_task_space(robot, v, v["hip"])
    return finish_problem("passive-arm", robot, dyn, layout, v, start, goal, ts, f"{n}-link passive-base arm swing-up")
