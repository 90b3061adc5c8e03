"""A kinematic car (x, y, heading) in the horizontal plane, with bounded speed and steering.

Model (the standard kinematic bicycle, S. M. LaValle, *Planning Algorithms*, sec. 13.1.2.1):

    x' = v cos(theta),   y' = v sin(theta),   theta' = v tan(phi) / L      (steering = "angle")
    theta' = omega                                                       (steering = "turn_rate")

with speed ``v`` in ``[-speed_limit, speed_limit]`` (``[0, speed_limit]`` when
``reverse = False``), steering angle ``phi`` in ``[-steering_limit, steering_limit]`` or turn
rate ``omega`` in ``[-turn_rate_limit, turn_rate_limit]``. Controls are constant over a
propagation step, so the motion is a straight segment or a circular arc and is integrated
exactly: with curvature ``k = tan(phi) / L`` and ``theta_1 = theta + v k t``,

    x_1 = x + (sin theta_1 - sin theta) / k,   y_1 = y - (cos theta_1 - cos theta) / k.

Parameters (chosen; a small car-like robot): body 0.4 m x 0.2 m x 0.1 m (collision box),
wheelbase ``L = 0.3 m``, ``speed_limit = 1 m/s``, ``steering_limit = 0.6 rad``,
``turn_rate_limit = 2 rad/s``. The URDF has a planar joint (x, y, theta) from the world to the
body; its position bounds are the workspace bounds given to :func:`make_car` (URDF planar
joints carry none that Pinocchio reads).
"""

from __future__ import annotations

import math

import numpy as np
import yourdfpy as yd

from ompl_taskspace.core.dynamics import Dynamics, FloatArray, wrap_angles
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.robot import Dof, Robot, workspace_bounds


def car_urdf(length: float, width: float, height: float) -> str:
    """URDF text of the car: a box body on a planar joint."""
    T = np.eye(4)
    T[2, 3] = height / 2
    body = yd.Link(
        name="body",
        inertial=yd.Inertial(origin=np.eye(4), mass=1.0, inertia=np.diag([0.005, 0.015, 0.017])),
        collisions=[
            yd.Collision(
                name="chassis", origin=T, geometry=yd.Geometry(box=yd.Box(size=np.array([length, width, height])))
            )
        ],
    )
    joint = yd.Joint(
        name="base", type="planar", parent="world", child="body", origin=np.eye(4), axis=np.array([0.0, 0.0, 1.0])
    )
    robot = yd.Robot(name="car", links=[yd.Link(name="world"), body], joints=[joint])
    return yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()


def make_car(
    bounds: tuple[float, float, float, float] = (0.0, 10.0, 0.0, 10.0),
    length: float = 0.4,
    width: float = 0.2,
    height: float = 0.1,
) -> Robot:
    """Build the car robot with workspace ``bounds = (xmin, xmax, ymin, ymax)`` [m]."""
    xmin, xmax, ymin, ymax = workspace_bounds(bounds)
    for key, value in (("length", length), ("width", width), ("height", height)):
        if not value > 0:
            raise InvalidValueError(key, value, "a positive size [m]")
    dofs = [
        Dof("base/x", "linear", xmin, xmax, math.inf, 0.0, actuated=False),
        Dof("base/y", "linear", ymin, ymax, math.inf, 0.0, actuated=False),
        Dof("base/theta", "angle", -math.inf, math.inf, math.inf, 0.0, actuated=False),
    ]
    return Robot(
        "car",
        car_urdf(length, width, height),
        source="ompl_taskspace.robots.car",
        dofs=dofs,
        metadata={"plane": "xy", "footprint": (length, width)},
    )


class KinematicCar(Dynamics):
    """Exact integration of the kinematic car (see the module docstring).

    Args:
        wheelbase: ``L`` [m] (steering = "angle").
        speed_limit: Largest speed [m/s].
        steering: ``"angle"`` (controls ``(v, phi)``) or ``"turn_rate"`` (controls ``(v, omega)``).
        steering_limit: Largest steering angle [rad].
        turn_rate_limit: Largest turn rate [rad/s].
        reverse: Whether negative speeds are allowed.
    """

    kinematic = True

    def __init__(
        self,
        wheelbase: float = 0.3,
        speed_limit: float = 1.0,
        steering: str = "angle",
        steering_limit: float = 0.6,
        turn_rate_limit: float = 2.0,
        reverse: bool = True,
    ) -> None:
        if steering not in ("angle", "turn_rate"):
            raise InvalidValueError("steering", steering, "'angle' or 'turn_rate'")
        if not wheelbase > 0:
            raise InvalidValueError("wheelbase", wheelbase, "a positive length [m]")
        if not speed_limit > 0:
            raise InvalidValueError("speed_limit", speed_limit, "a positive speed [m/s]")
        if steering == "angle" and not 0 < steering_limit < math.pi / 2:
            raise InvalidValueError("steering_limit", steering_limit, "an angle in (0, pi/2) [rad]")
        if steering == "turn_rate" and not turn_rate_limit > 0:
            raise InvalidValueError("turn_rate_limit", turn_rate_limit, "a positive rate [rad/s]")
        self.wheelbase = float(wheelbase)
        self.steering = steering
        second = steering_limit if steering == "angle" else turn_rate_limit
        self.control_low = np.array([-speed_limit if reverse else 0.0, -second])
        self.control_high = np.array([speed_limit, second])
        self.control_names = ["speed", "steering_angle" if steering == "angle" else "turn_rate"]
        self.state_dim = 3
        self.angle_mask = np.array([False, False, True])

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        return self.propagate_batch(np.asarray(x, dtype=float)[None], np.asarray(u, dtype=float)[None], duration)[0]

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        U = np.atleast_2d(np.asarray(U, dtype=float))
        if X.shape[0] == 1 and U.shape[0] > 1:
            X = np.broadcast_to(X, (U.shape[0], 3))
        v = U[:, 0]
        rate = v * np.tan(U[:, 1]) / self.wheelbase if self.steering == "angle" else U[:, 1]
        th0 = X[:, 2]
        th1 = th0 + rate * duration
        out = np.empty_like(X)
        straight = np.abs(rate * duration) < 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(straight, 0.0, v / np.where(straight, 1.0, rate))
            out[:, 0] = np.where(
                straight, X[:, 0] + v * duration * np.cos(th0), X[:, 0] + r * (np.sin(th1) - np.sin(th0))
            )
            out[:, 1] = np.where(
                straight, X[:, 1] + v * duration * np.sin(th0), X[:, 1] - r * (np.cos(th1) - np.cos(th0))
            )
        out[:, 2] = th1
        return wrap_angles(out, self.angle_mask)

    def describe(self) -> str:
        return f"kinematic car ({self.steering} steering), exact arc integration"
