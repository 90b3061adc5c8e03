"""``car``: the kinematic car that drives through narrow doors in two walls.

The state is the pose ``(x, y, theta)`` in the workspace ``bounds``; the controls are the speed
and either the steering angle or the turn rate (:class:`~ompl_taskspace.robots.car.KinematicCar`).
The default world makes the car drive an S from ``(1, 1)`` to ``(9, 9)``; the goal is the
weighted pose distance (by default the position only) within ``goal_radius``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, StateGoal, register_problem
from ompl_taskspace.problems.common import common_params, finish_problem, param_vector, timing_params
from ompl_taskspace.robots import KinematicCar, make_car
from ompl_taskspace.spaces.state_space import StateLayout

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
        *common_params(0.3, CAR_OBSTACLES),
        *timing_params(0.1, 1, 20),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The car problem from its parameter values (see the registered schema)."""
    robot = make_car(tuple(v["bounds"]))  # type: ignore[arg-type]
    dyn = KinematicCar(
        v["wheelbase"], v["speed_limit"], v["steering"], v["steering_limit"], v["turn_rate_limit"], v["reverse"]
    )
    layout = StateLayout(robot.dofs, velocity_weight=v["velocity_weight"])
    start = param_vector(v, "start", [1.0, 1.0, 0.0], 3, layout.names)
    goal = StateGoal(param_vector(v, "goal", None, 3, layout.names), v["goal_radius"], np.asarray(v["goal_weights"]))
    return finish_problem("car", robot, dyn, layout, v, start, goal, None, "kinematic car through narrow passages")
