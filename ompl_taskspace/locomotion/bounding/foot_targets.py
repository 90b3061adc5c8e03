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
  meets the ground: at the Raibert foothold of its hip at touchdown, moved off terrain that would
  meet the foot's shank or rim (:meth:`FootTargets.clear_foothold`), approached over a riser that
  lies before it (:meth:`FootTargets.approach_height`);
* **reachable** (:meth:`FootTargets.reachable`): any target moved onto the annulus
  ``r_min <= |p - hip| <= r_max`` below the hip;
* **joint targets** (:meth:`FootTargets.joint_targets`): the IK of a foot target, kept just
  inside the joint limits.
* **ground slope** (:meth:`FootTargets.ground_slope`): the ground's median slope under a span
  (the pitch a chaining bound's body keeps, :attr:`~ompl_taskspace.locomotion.bounding.bound_phases.BoundPhases.pitch`).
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

#: spacing of the terrain samples under a foothold's window and of the shifted footholds tried [m]
FOOTHOLD_STEP = 0.005
#: the farthest a foothold is shifted to clear the terrain, as a share of ``r_touchdown``
MAX_FOOTHOLD_SHIFT = 0.4


def _median(values: FloatArray) -> float:
    """``np.median`` of a 1-D float array, the same number without its general-purpose wrapper.

    The middle one of the sorted values, or for an even count the mean of the middle two,
    ``(a + b) / 2`` (what ``np.median`` computes, ``np.mean`` of the two: their sum halved).
    """
    s = values.tolist()
    s.sort()
    k = len(s) // 2
    return s[k] if len(s) % 2 else (s[k - 1] + s[k]) / 2.0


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

    def reachable(self, hip: FloatArray | tuple[float, float], x: float, z: float) -> tuple[float, float]:
        """``(x, z)`` moved onto the annulus ``r_min <= |p - hip| <= r_max`` (below the hip)."""
        o = self.options
        dx, dz = x - float(hip[0]), min(z - float(hip[1]), -1e-3)
        d = math.hypot(dx, dz)
        k = min(max(d, o.r_min), o.r_max) / d
        return float(hip[0]) + k * dx, float(hip[1]) + k * dz

    def tuck(self, hip: FloatArray | tuple[float, float], angle: float) -> tuple[float, float]:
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
        self,
        q: FloatArray,
        v: FloatArray,
        leg: str,
        angle: float,
        target_speed: float,
        ballistic: bool,
        current: bool = False,
    ) -> tuple[float, float, float, tuple[float, float]]:
        """When and where a landing foot of a chaining bound meets the ground.

        ``ballistic`` (the first foot down, in flight): the hip ``(x_h, z_h)`` moving at
        ``(x_h', z_h')`` falls ballistically; the foot lands ``d`` ahead of the hip, the Raibert
        foothold ``d = x' T_s / 2 + k (x' - x'_d) + r sin(angle)`` (``T_s`` = ``stance_time``, ``k`` =
        ``placement_gain``, ``x'_d`` = ``target_speed``, ``r`` = ``r_touchdown``, ``|d| <= 0.8 r``;
        then moved clear of the terrain by :meth:`clear_foothold`),
        when the hip is ``sqrt(r^2 - d^2)`` above the ground there: the later root ``T`` of
        ``z_h + z_h' T - g T^2 / 2 = ground + sqrt(r^2 - d^2)`` (0 when it has none),
        at ``x_h + x_h' T + d``. Otherwise (the second foot, the body carried by the other leg) the
        foot's gap is closed at ``touchdown_speed`` (``T = gap / touchdown_speed``) and it lands
        ``d`` ahead of where the hip will then be, ``x_h + x_h' T + d``.

        ``current``: the contact dynamics' kinematics are already those of ``(q, v)``.

        Returns:
            ``(T [s] from now, x [m], z [m] of the foot centre at touchdown, ground normal there)``.
        """
        o = self.options
        cd = self.contact
        if not current:
            cd.update_kinematics(q, v)
        ph = cd.hip_xz(leg)
        vx, vz = cd.frame_velocity_xz(cd.hip_id[leg])
        r = o.r_touchdown
        d = float(v[0]) * 0.5 * o.stance_time + o.placement_gain * (float(v[0]) - target_speed) + r * math.sin(angle)
        d = min(max(d, -0.8 * r), 0.8 * r)
        if not ballistic:
            p = cd.foot_xz(leg)
            ground = self.terrain.height(float(p[0])) + cd.foot_radius
            T = max(float(p[1]) - ground, 0.0) / o.touchdown_speed
            x = self.clear_foothold(leg, float(ph[0]) + vx * T + d, float(ph[0]) + vx * T)
            z = self.terrain.height(x) + cd.foot_radius
            return T, x, z, self.terrain.closest(x, z - cd.foot_radius).normal
        above = math.sqrt(r * r - d * d)
        T = T_x = 0.0
        x = z = 0.0
        for _ in range(2):  # the ground under the foothold depends on when the foot lands
            x_hip = float(ph[0]) + vx * T
            x = self.clear_foothold(leg, x_hip + d, x_hip)
            z = ground = self.terrain.height(x) + cd.foot_radius
            disc = vz * vz + 2.0 * 9.81 * (float(ph[1]) - ground - above)
            T_x, T = T, max((vz + math.sqrt(disc)) / 9.81, 0.0) if disc >= 0.0 else 0.0
        if T != T_x:  # (else the foothold of the last pass: the same arguments, the same answer)
            x = self.clear_foothold(leg, float(ph[0]) + vx * T + d, float(ph[0]) + vx * T)
            z = self.terrain.height(x) + cd.foot_radius
        return T, x, z, self.terrain.closest(x, z - cd.foot_radius).normal

    def approach_height(self, foot: FloatArray | tuple[float, float], x_td: float, z_td: float) -> float:
        """The height [m] a landing foot at ``foot`` ``(x, z)`` is steered to before its touchdown point ``(x_td, z_td)``.

        Terrain between the foot and the point (from under the foot to the point) that rises more
        than a foot radius ``r_f`` above the ground line under the foot (through the ground under it,
        with the span's median slope: an even ramp does not rise above it, a riser does) is passed over: while the foot's bottom is less than ``clearance / 2`` above its top ``h_max``,
        the foot is steered to ``x_td`` at ``h_max + r_f + clearance / 2``, then down onto the point
        (a foot on the straight line into a point just past a riser's edge met the riser's corner: a
        stumble). Otherwise ``z_td`` (on flat ground always). The terrain is read through
        :class:`Terrain` only.
        """
        rf = self.contact.foot_radius
        px, pz = float(foot[0]), float(foot[1])
        lo, hi = (0.0, x_td - px) if x_td > px else (x_td - px, 0.0)
        if self._excess(px, lo, hi) <= rf:
            return z_td
        top = self.terrain.max_height(px + lo, px + hi)
        margin = 0.5 * self.options.clearance
        if pz - rf >= top + margin:
            return z_td
        return max(z_td, top + rf + margin)

    def ground_slope(self, x0: float, x1: float) -> float:
        """The ground's slope over ``[x0, x1]`` [m/m]: the median rise per metre between samples ``FOOTHOLD_STEP`` apart.

        The median (a ramp's slope; 0 over level pieces beside a step's riser or a gap's wall, whose
        jumps are a few of the window's differences) rather than the line between the ends, which a
        riser between them would tilt. Fewer than three differences: 0. Read through
        :meth:`Terrain.heights` only.
        """
        xs = np.arange(x0, x1 + 0.5 * FOOTHOLD_STEP, FOOTHOLD_STEP)
        if len(xs) < 4:
            return 0.0
        heights = self.terrain.heights(xs)
        return _median(heights[1:] - heights[:-1]) / FOOTHOLD_STEP

    def _excess(self, x: float, lo: float, hi: float) -> float:
        """How far the terrain over ``[x + lo, x + hi]`` rises above the ground line through the foothold [m].

        The ground line passes through ``(x, h(x))`` with the window's median slope (a ramp's
        slope; zero beside a step or a gap, whose faces are a few samples of the window), so a
        riser or a wall rises above it and an even slope does not.
        """
        h = self.terrain
        h0 = h.height(x)
        if h.max_height(x + lo, x + hi) <= h0:  # nothing above the foothold: clear on any slope it has
            return 0.0
        offsets = np.arange(lo, hi + 0.5 * FOOTHOLD_STEP, FOOTHOLD_STEP)
        heights = h.heights(x + offsets)
        # (a median of fewer than three differences does not reject a riser's one jump: level then)
        # (np.diff and np.max as the slice difference and the array method: the same numbers)
        slope = _median(heights[1:] - heights[:-1]) / FOOTHOLD_STEP if len(heights) > 3 else 0.0
        return float((heights - h0 - slope * offsets).max())

    def clear_foothold(self, leg: str, x: float, x_hip: float) -> float:
        """A foothold near ``x`` [m] whose leg clears the terrain, the hip then at ``x_hip`` [m].

        A foot on the ground has its shank rising from it toward the knee's side (ahead of a hind
        foot, behind a front one: ``LegIK.sign``) over about the shank's length ``L2``, lower as
        the leg bends, and its rim reaching a foot radius ``r_f`` on each side. Terrain rising
        more than ``r_f`` above the ground line under the window ``[-2 r_f, L2]`` (knee ahead; mirrored
        for a knee behind) meets the shank at the next push (the riser ahead of a hind foot) or
        the rim at touchdown (a stumble on a riser's face or a gap's wall; a foot in a gap sees
        both walls above it). Such a foothold is moved to the nearest one, in steps of
        ``FOOTHOLD_STEP`` up to ``MAX_FOOTHOLD_SHIFT r_touchdown`` either way and within ``0.8
        r_touchdown`` of the hip, whose window clears (else the one of least excess). Terrain is
        read through :class:`Terrain` only; a foothold that clears is returned unchanged (on flat
        ground every foothold).
        """
        rf = self.contact.foot_radius
        ik = self.ik[leg]
        lo, hi = (-2.0 * rf, ik.L2) if ik.sign > 0 else (-ik.L2, 2.0 * rf)
        best, least = x, self._excess(x, lo, hi)
        if least <= rf:
            return x
        r = self.options.r_touchdown
        n = int(MAX_FOOTHOLD_SHIFT * r / FOOTHOLD_STEP)
        shifted = [
            c
            for k in range(1, n + 1)
            for c in (x - k * FOOTHOLD_STEP, x + k * FOOTHOLD_STEP)
            if not abs(c - x_hip) > 0.8 * r
        ]
        # the nearest first (each shift behind, then ahead), their excesses computed together
        for c, e in zip(shifted, self._excesses(shifted, lo, hi), strict=True):
            if e <= rf:
                return c
            if e < least:
                best, least = c, e
        return best

    def _excesses(self, xs: list[float], lo: float, hi: float) -> list[float]:
        """:meth:`_excess` of many footholds at once: the same numbers, one foothold per row."""
        if not xs:
            return []
        h = self.terrain
        x = np.array(xs)
        h0 = h.heights(x)
        offsets = np.arange(lo, hi + 0.5 * FOOTHOLD_STEP, FOOTHOLD_STEP)
        heights = h.heights(x[:, None] + offsets)
        m = offsets.size - 1  # differences per row
        if m + 1 > 3:
            d = heights[:, 1:] - heights[:, :-1]
            d.sort(axis=1)
            k = m // 2
            median = d[:, k] if m % 2 else (d[:, k - 1] + d[:, k]) / 2.0
            slope = median / FOOTHOLD_STEP
        else:
            slope = np.zeros(len(xs))
        excess = (heights - h0[:, None] - slope[:, None] * offsets).max(axis=1)
        # nothing above the foothold: clear on any slope it has
        excess[h.max_heights(x + lo, x + hi) <= h0] = 0.0
        return excess.tolist()
