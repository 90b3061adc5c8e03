"""A point mass in the plane with bounded acceleration: the planar double integrator.

Model: state ``(x, y, vx, vy)``, control the acceleration ``(ax, ay)`` in
``[-accel_limit, accel_limit]^2`` [m/s^2], held constant over a propagation step of duration
``t`` and integrated exactly:

    p_1 = p + v t + a t^2 / 2,   v_1 = v + a t.

The body is a disc of radius ``radius`` [m] (a sphere in the URDF, so coal checks it against
obstacles extruded from the plane); the URDF has two prismatic joints ``x`` and ``y`` whose
limits are the workspace bounds and the velocity bound given to :func:`make_point_mass`.
"""

from __future__ import annotations

import numpy as np
import yourdfpy as yd

from ompl_taskspace.core.dynamics import Dynamics, FloatArray
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.robot import Robot, workspace_bounds


def point_mass_urdf(
    bounds: tuple[float, float, float, float], radius: float, velocity_limit: float, force_limit: float
) -> str:
    """URDF text of the point mass: a sphere on two prismatic joints (x, then y)."""
    xmin, xmax, ymin, ymax = bounds
    inertia = np.diag([1e-4, 1e-4, 1e-4])
    carriage = yd.Link(name="carriage", inertial=yd.Inertial(origin=np.eye(4), mass=1e-3, inertia=inertia))
    body = yd.Link(
        name="body",
        inertial=yd.Inertial(origin=np.eye(4), mass=1.0, inertia=inertia),
        collisions=[yd.Collision(name="disc", origin=np.eye(4), geometry=yd.Geometry(sphere=yd.Sphere(radius=radius)))],
    )

    def prismatic(name: str, parent: str, child: str, axis: list[float], lo: float, hi: float) -> yd.Joint:
        limit = yd.Limit(effort=force_limit, velocity=velocity_limit, lower=lo, upper=hi)
        return yd.Joint(
            name=name, type="prismatic", parent=parent, child=child, origin=np.eye(4), axis=np.array(axis), limit=limit
        )

    joints = [
        prismatic("x", "world", "carriage", [1.0, 0.0, 0.0], xmin, xmax),
        prismatic("y", "carriage", "body", [0.0, 1.0, 0.0], ymin, ymax),
    ]
    robot = yd.Robot(name="point_mass", links=[yd.Link(name="world"), carriage, body], joints=joints)
    return yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()


def make_point_mass(
    bounds: tuple[float, float, float, float] = (0.0, 10.0, 0.0, 10.0),
    radius: float = 0.1,
    velocity_limit: float = 1.0,
    accel_limit: float = 1.0,
) -> Robot:
    """The point-mass robot in the workspace ``bounds = (xmin, xmax, ymin, ymax)`` [m].

    Args:
        bounds: Workspace [m].
        radius: Radius of the body [m].
        velocity_limit: Speed bound per axis [m/s] (the state space's velocity bounds).
        accel_limit: Acceleration bound per axis [m/s^2] (a 1 kg body: also the force bound [N]).

    Raises:
        InvalidValueError: Empty bounds or a non-positive size or limit.
    """
    xmin, xmax, ymin, ymax = workspace_bounds(bounds)
    for key, value in (("radius", radius), ("velocity_limit", velocity_limit), ("accel_limit", accel_limit)):
        if not (np.isfinite(value) and value > 0):
            raise InvalidValueError(key, value, "a positive finite number")
    urdf = point_mass_urdf((xmin, xmax, ymin, ymax), float(radius), float(velocity_limit), float(accel_limit))
    return Robot("point_mass", urdf, source="ompl_taskspace.robots.point_mass", metadata={"plane": "xy"})


class DoubleIntegrator(Dynamics):
    """Exact integration of the planar double integrator (see the module docstring).

    Args:
        accel_limit: Acceleration bound per axis [m/s^2].
    """

    def __init__(self, accel_limit: float = 1.0) -> None:
        if not (np.isfinite(accel_limit) and accel_limit > 0):
            raise InvalidValueError("accel_limit", accel_limit, "a positive finite acceleration [m/s^2]")
        self.control_low = np.full(2, -float(accel_limit))
        self.control_high = np.full(2, float(accel_limit))
        self.control_names = ["ax", "ay"]
        self.state_dim = 4
        self.angle_mask = np.zeros(4, dtype=bool)

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        return self.propagate_batch(np.asarray(x, dtype=float)[None], np.asarray(u, dtype=float)[None], duration)[0]

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        U = np.atleast_2d(np.asarray(U, dtype=float))
        if X.shape[0] == 1 and U.shape[0] > 1:
            X = np.broadcast_to(X, (U.shape[0], 4))
        out = np.empty((max(X.shape[0], U.shape[0]), 4))
        t = float(duration)
        out[:, :2] = X[:, :2] + X[:, 2:] * t + 0.5 * U * t * t
        out[:, 2:] = X[:, 2:] + U * t
        return out

    def describe(self) -> str:
        return "planar double integrator, exact integration"
