"""``pendulum``: the torque-limited pendulum swing-up, from hanging at rest to upright at rest.

The state is ``(theta, omega)`` with ``theta = 0`` hanging down; the goal is the weighted state
distance to ``(pi, 0)`` within ``goal_radius``. With the default torque bound of 5 N m below
``m g l = 9.81 N m`` the pendulum cannot be lifted quasi-statically: a plan has to pump energy.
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
    common_params,
    dynamic_params,
    finish_problem,
    param_vector,
    timing_params,
)
from ompl_taskspace.robots import make_pendulum
from ompl_taskspace.spaces.state_space import StateLayout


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
        *common_params(0.15),
        *dynamic_params(),
        *closed_form_param(),
        *timing_params(0.05, 1, 10),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The pendulum problem from its parameter values (see the registered schema)."""
    robot = make_pendulum(v["mass"], v["length"], v["damping"], v["torque_limit"], v["velocity_limit"], v["model"])
    dyn = chain_dynamics(robot, v)
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=v["velocity_weight"])
    start = param_vector(v, "start", [0.0, 0.0], 2, layout.names)
    goal = StateGoal(
        param_vector(v, "goal", [math.pi, 0.0], 2, layout.names), v["goal_radius"], np.asarray(v["goal_weights"])
    )
    return finish_problem("pendulum", robot, dyn, layout, v, start, goal, None, "pendulum swing-up")
