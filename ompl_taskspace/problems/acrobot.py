"""``acrobot``: Spong's acrobot swing-up, from hanging at rest to both links upright at rest.

The shoulder is passive, the elbow actuated; the state is ``(q1, q2, v1, v2)`` with ``q = 0``
hanging down and the goal the weighted state distance to ``(pi, 0, 0, 0)``. The optional task
space is a phase of the centre of mass (``task_space = com``: the polar COM; ``com_hip``: the COM
angle and the elbow), see :func:`~ompl_taskspace.spaces.com_task_space.com_phase_space`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, register_problem
from ompl_taskspace.problems.common import (
    chain_dynamics,
    closed_form_param,
    com_task_params,
    com_task_space,
    common_params,
    dynamic_params,
    finish_problem,
    param_vector,
    timing_params,
)
from ompl_taskspace.robots import make_acrobot
from ompl_taskspace.spaces.state_space import StateLayout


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
        *com_task_params(
            20.0,
            math.pi,
            15.0,
            "the elbow's whole turn: an energy-pumping swing-up whirls the elbow through it",
        ),
        *common_params(0.3),
        *dynamic_params(0.005, "rk4"),
        *closed_form_param(),
        *timing_params(0.05, 1, 10),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The acrobot problem from its parameter values (see the registered schema)."""
    robot = make_acrobot(v["torque_limit"], v["velocity_limit_1"], v["velocity_limit_2"], v["damping"])
    dyn = chain_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = param_vector(v, "start", [0.0, 0.0, 0.0, 0.0], 4, layout.names)
    goal = StateGoal(
        param_vector(v, "goal", [math.pi, 0.0, 0.0, 0.0], 4, layout.names),
        v["goal_radius"],
        np.asarray(v["goal_weights"]),
    )
    ts = com_task_space(robot, v)
    return finish_problem("acrobot", robot, dyn, layout, v, start, goal, ts, "acrobot swing-up")
