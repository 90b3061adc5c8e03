"""Torque-limited simple pendulum in the vertical (x, z) plane.

Parameters and their source (R. Tedrake, *Underactuated Robotics*, ch. 2, "The simple
pendulum", whose numbers the RG-RRT paper's pendulum experiment also uses):

* mass ``m = 1 kg``, length ``l = 1 m``, viscous damping ``b = 0.1 N m s/rad``, ``g = 9.81 m/s^2``;
* ``model = "point"``: the mass sits at the tip of a massless rod, ``I = m l^2`` about the pivot;
  ``model = "rod"``: a uniform rod, COM at ``l/2``, ``I = m l^2 / 3`` about the pivot;
* the joint is continuous (an SO2 coordinate), ``theta = 0`` hanging down, positive
  counter-clockwise in the (x, z) plane, velocity bound 8 rad/s (a full swing from upright
  reaches ``sqrt(4 g / l) = 6.3 rad/s`` for the point mass);
* torque limit ``tau_max`` (default 5 N m; ``m g l = 9.81 N m`` is what a quasi-static lift
  needs, so anything below requires pumping swings).

Equation of motion (the test checks Pinocchio against it):
``I theta'' + b theta' + m g l_c sin(theta) = tau``, with ``l_c`` the COM distance.
"""

from __future__ import annotations

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import chain_robot, point_mass, rod
from ompl_taskspace.robots.robot import Robot


def make_pendulum(
    mass: float = 1.0,
    length: float = 1.0,
    damping: float = 0.1,
    torque_limit: float = 5.0,
    velocity_limit: float = 8.0,
    model: str = "point",
    radius: float = 0.03,
) -> Robot:
    """Build the pendulum robot (see the module docstring for every parameter's source).

    Args:
        mass: Bob (or rod) mass [kg].
        length: Pendulum length [m].
        damping: Viscous damping at the pivot [N m s/rad].
        torque_limit: Symmetric torque bound [N m].
        velocity_limit: Angular velocity bound of the state space [rad/s].
        model: ``"point"`` (point mass at the tip) or ``"rod"`` (uniform rod).
        radius: Collision capsule radius [m].
    """
    if model not in ("point", "rod"):
        raise InvalidValueError("model", model, "'point' or 'rod'")
    for key, value in (
        ("mass", mass),
        ("length", length),
        ("torque_limit", torque_limit),
        ("velocity_limit", velocity_limit),
    ):
        if not value > 0:
            raise InvalidValueError(key, value, "a positive number")
    if damping < 0:
        raise InvalidValueError("damping", damping, "a non-negative number")
    make = point_mass if model == "point" else rod
    link = make(length, mass, continuous=True, velocity=velocity_limit, effort=torque_limit, damping=damping)
    return chain_robot("pendulum", [link], plane="xz", radius=radius, source="ompl_taskspace.robots.pendulum")
