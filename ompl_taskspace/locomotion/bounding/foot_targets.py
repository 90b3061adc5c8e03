"""Where the feet not in stance go during a bound: tucked, lifted, or reaching for a foothold.

A leg that does not push or carry the body tracks a foot target, turned into joint targets by the
closed-form leg IK (:class:`~ompl_taskspace.robots.bounding_dog.LegIK`). World angles of legs are
angles of the hip-to-foot vector from the downward vertical, positive with the foot ahead (+x) of
the hip; the body frame's angle is the world angle plus the pitch (positive pitch is nose down).

* **tuck** (:meth:`FootTargets.tuck`): ``r_retract`` from the hip at a world angle, raised to
  ``clearance`` above the highest terrain the foot is about to pass over;
* **foothold** (:meth:`FootTargets.foothold`, hop-and-settle bounds): where a falling leg will
  meet the ground at its touchdown angle after a ballistic fall of the hip;
* **touchdown** (:meth:`FootTargets.touchdown`, chaining bounds): when and where a landing foot
  meets the ground: at the Raibert foothold of its hip at touchdown;
* **reachable** (:meth:`FootTargets.reachable`): any target moved onto the annulus
  ``r_min <= |p - hip| <= r_max`` below the hip;
* **joint targets** (:meth:`FootTargets.joint_targets`): the IK of a foot target, kept just
  inside the joint limits.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.robots.bounding_dog import LEG_JOINTS, LegIK

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
    from ompl_taskspace.locomotion.bounding.contact_dynamics import ContactDynamics
    from ompl_taskspace.locomotion.bounding.terrain import Terrain

FloatArray = NDArray[np.float64]


class FootTargets:
    """Foot and joint targets of the legs not in stance (module docstring).

    Args:
        options: Primitive options (leg lengths, clearances, look-ahead).
        terrain: The terrain the feet clear and land on.
        contact: The contact dynamics (its kinematics give the hips; its foot radius).
        ik: Leg IK per leg.
        q_low, q_high: Joint position limits (7,) [m, rad].
    """

    def __init__(
        self,
        options: BoundOptions,
        terrain: Terrain,
        contact: ContactDynamics,
        ik: dict[str, LegIK],
        q_low: FloatArray,
        q_high: FloatArray,
    ) -> None:
        self.options = options
        self.terrain = terrain
        self.contact = contact
        self.ik = ik
        self.q_low = q_low
        self.q_high = q_high

    def joint_targets(self, leg: str, phi_world: float, rho: float, pitch: float) -> tuple[float, float]:
        """Joint targets ``(hip, knee)`` of the foot at world angle ``phi_world`` and distance ``rho``.

        The body-frame angle is ``phi_world + pitch``; the IK's angles are clipped to 1 mrad inside
        the joint limits.
        """
        hip, knee = self.ik[leg].solve(phi_world + pitch, rho)
        i, j = LEG_JOINTS[leg]
        return (
            min(max(hip, self.q_low[i] + 1e-3), self.q_high[i] - 1e-3),
            min(max(knee, self.q_low[j] + 1e-3), self.q_high[j] - 1e-3),
        )

    def reachable(self, hip: FloatArray, x: float, z: float) -> tuple[float, float]:
        """``(x, z)`` moved onto the annulus ``r_min <= |p - hip| <= r_max`` (below the hip)."""
        o = self.options
        dx, dz = x - float(hip[0]), min(z - float(hip[1]), -1e-3)
        d = math.hypot(dx, dz)
        k = min(max(d, o.r_min), o.r_max) / d
        return float(hip[0]) + k * dx, float(hip[1]) + k * dz

    def tuck(self, hip: FloatArray, angle: float) -> tuple[float, float]:
        """World target of a tucked foot: ``r_retract`` from the hip at the world angle ``angle``,
        raised to ``clearance`` above the highest terrain from 3 cm behind it to ``look_ahead``
        ahead of it (what the foot will pass over) when the hip is low (but kept at least
        ``r_min`` below the hip)."""
        o = self.options
        r = o.r_retract
        x = float(hip[0]) + r * math.sin(angle)
        z = float(hip[1]) - r * math.cos(angle)
        ground = self.terrain.max_height(x - 0.03, x + o.look_ahead) + self.contact.foot_radius
        z = max(z, min(ground + o.clearance, float(hip[1]) - o.r_min))
        return x, z

    def foothold(self, q: FloatArray, v: FloatArray, leg: str, angle: float) -> tuple[float, float]:
        """Foot target ``(x_foot, z_foot - z_hip)`` for the descent of a swing leg.

        The hip falls ballistically from its apex height to ``r_touchdown cos(angle)`` above the
        terrain under it (plus the foot radius) in ``T = sqrt(2 dz / g)``; the foothold is where
        the leg, at the touchdown angle, then meets the ground: ``x_hip + v_x T + r sin(angle)``.
        """
        o = self.options
        cd = self.contact
        cd.update_kinematics(q, v)
        ph = cd.hip_position(leg)
        vx = float(v[0])
        r = o.r_touchdown
        dz_leg = r * math.cos(angle)
        x_land = float(ph[0]) + r * math.sin(angle)
        ground = self.terrain.height(x_land) + cd.foot_radius
        drop = max(float(ph[1]) - dz_leg - ground, 0.0)
        T = math.sqrt(2.0 * drop / 9.81)
        return x_land + vx * T, -dz_leg

    def touchdown(
        self, q: FloatArray, v: FloatArray, leg: str, angle: float, target_speed: float, ballistic: bool
    ) -> tuple[float, float, float, tuple[float, float]]:
        """When and where a landing foot of a chaining bound meets the ground.

        ``ballistic`` (the first foot down, in flight): the hip ``(x_h, z_h)`` moving at
        ``(x_h', z_h')`` falls ballistically; the foot lands ``d`` ahead of the hip, the Raibert
        foothold ``d = x' T_s / 2 + k (x' - x'_d) + r sin(angle)`` (``T_s`` = ``stance_time``, ``k`` =
        ``placement_gain``, ``x'_d`` = ``target_speed``, ``r`` = ``r_touchdown``, ``|d| <= 0.8 r``),
        when the hip is ``sqrt(r^2 - d^2)`` above the ground there: the later root ``T`` of
        ``z_h + z_h' T - g T^2 / 2 = ground + sqrt(r^2 - d^2)`` (0 when it has none),
        at ``x_h + x_h' T + d``. Otherwise (the second foot, the body carried by the other leg) the
        foot's gap is closed at ``touchdown_speed`` (``T = gap / touchdown_speed``) and it lands
        ``d`` ahead of where the hip will then be, ``x_h + x_h' T + d``.

        Returns:
            ``(T [s] from now, x [m], z [m] of the foot centre at touchdown, ground normal there)``.
        """
        import pinocchio as pin

        o = self.options
        cd = self.contact
        cd.update_kinematics(q, v)
        ph = cd.hip_position(leg)
        vh = pin.getFrameVelocity(cd.model, cd.data, cd.hip_id[leg], pin.LOCAL_WORLD_ALIGNED).linear
        vx, vz = float(vh[0]), float(vh[2])
        r = o.r_touchdown
        d = float(v[0]) * 0.5 * o.stance_time + o.placement_gain * (float(v[0]) - target_speed) + r * math.sin(angle)
        d = min(max(d, -0.8 * r), 0.8 * r)
        if not ballistic:
            p = cd.foot_position(leg)
            ground = self.terrain.height(float(p[0])) + cd.foot_radius
            T = max(float(p[1]) - ground, 0.0) / o.touchdown_speed
            x = float(ph[0]) + vx * T + d
            z = self.terrain.height(x) + cd.foot_radius
            return T, x, z, self.terrain.closest(x, z - cd.foot_radius).normal
        above = math.sqrt(r * r - d * d)
        T = 0.0
        for _ in range(2):  # the ground under the foothold depends on when the foot lands
            ground = self.terrain.height(float(ph[0]) + vx * T + d) + cd.foot_radius
            disc = vz * vz + 2.0 * 9.81 * (float(ph[1]) - ground - above)
            T = max((vz + math.sqrt(disc)) / 9.81, 0.0) if disc >= 0.0 else 0.0
        x = float(ph[0]) + vx * T + d
        z = self.terrain.height(x) + cd.foot_radius
        return T, x, z, self.terrain.closest(x, z - cd.foot_radius).normal
