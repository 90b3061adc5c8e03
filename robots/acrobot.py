"""Spong's acrobot: two links in the vertical (x, z) plane, shoulder passive, elbow actuated.

Parameters (M. W. Spong, "The swing up control problem for the Acrobot", IEEE Control Systems
1995, as used by Drake's ``AcrobotPlant`` and by the RG-RRT paper's acrobot experiment):

* ``m1 = m2 = 1 kg``, ``l1 = 1 m``, ``l2 = 2 m``, ``lc1 = 0.5 m``, ``lc2 = 1 m``,
  ``I1 = 0.083 kg m^2``, ``I2 = 0.33 kg m^2`` (about each COM), ``b1 = b2 = 0.1 N m s/rad``,
  ``g = 9.81 m/s^2``;
* both joints continuous (SO2 coordinates), ``q = 0`` hanging down, angles positive
  counter-clockwise, ``q2`` relative to link 1;
* the shoulder has no actuator (effort 0); the elbow torque is bounded by ``torque_limit``
  (default 5 N m); velocity bounds 10 rad/s (shoulder) and 15 rad/s (elbow).

Equations of motion (Spong's form, the test checks Pinocchio against them):
``M(q) q'' + C(q, q') q' + G(q) + b q' = (0, tau)`` with
``M11 = I1 + I2 + m2 l1^2 + 2 m2 l1 lc2 cos q2 + m1 lc1^2 + m2 lc2^2`` (with the I's about the
COMs), ``M12 = I2 + m2 lc2^2 + m2 l1 lc2 cos q2``, ``M22 = I2 + m2 lc2^2``.
"""

from __future__ import annotations

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import ChainLink, chain_robot
from ompl_taskspace.robots.robot import Robot

SPONG = {
    "m1": 1.0,
    "m2": 1.0,
    "l1": 1.0,
    "l2": 2.0,
    "lc1": 0.5,
    "lc2": 1.0,
    "I1": 0.083,
    "I2": 0.33,
    "b1": 0.1,
    "b2": 0.1,
}


def make_acrobot(
    torque_limit: float = 5.0,
    velocity_limit_1: float = 10.0,
    velocity_limit_2: float = 15.0,
    damping: float | None = None,
    radius: float = 0.04,
    **overrides: float,
) -> Robot:
    """Build Spong's acrobot.

    Args:
        torque_limit: Elbow torque bound [N m].
        velocity_limit_1: Shoulder velocity bound [rad/s].
        velocity_limit_2: Elbow velocity bound [rad/s].
        damping: Viscous damping of both joints [N m s/rad] (default Spong/Drake's 0.1).
        radius: Collision capsule radius [m].
        **overrides: Any of Spong's parameters by name: ``m1, m2, l1, l2, lc1, lc2, I1, I2``.
    """
    p = dict(SPONG)
    for key, value in overrides.items():
        if key not in p:
            raise InvalidValueError(key, value, f"one of the acrobot parameters {sorted(p)}")
        p[key] = float(value)
    if damping is not None:
        p["b1"] = p["b2"] = float(damping)
    if not torque_limit > 0:
        raise InvalidValueError("torque_limit", torque_limit, "a positive number")
    links = [
        ChainLink(
            p["l1"], p["m1"], p["lc1"], p["I1"], continuous=True, velocity=velocity_limit_1, effort=0.0, damping=p["b1"]
        ),
        ChainLink(
            p["l2"],
            p["m2"],
            p["lc2"],
            p["I2"],
            continuous=True,
            velocity=velocity_limit_2,
            effort=torque_limit,
            damping=p["b2"],
        ),
    ]
    return chain_robot(
        "acrobot", links, plane="xz", radius=radius, source="ompl_taskspace.robots.acrobot", metadata={"params": p}
    )
