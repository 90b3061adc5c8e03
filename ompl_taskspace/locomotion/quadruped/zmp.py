"""Zero-moment point from Pinocchio's centroidal dynamics, support polygons and stability margins.

Centroidal dynamics (``pinocchio.computeCentroidalMomentumTimeVariation(model, data, q, v, a)``):
``data.hg = (m c_dot, L_G)`` and ``data.dhg = (m c_ddot, L_G_dot)``, the linear and angular
momentum about the COM ``c`` and their rates. The ground must supply the total wrench

    f   = m c_ddot - m g                  (g = model.gravity.linear, (0, 0, -9.81) m/s^2)
    n_G = L_G_dot                         (moment about the COM)

Its moment about a ground point ``p`` (height ``z_g``) is ``n_p = n_G + (c - p) x f``; the ZMP
is the point of the ground plane where the horizontal components of ``n_p`` vanish:

    p_x = c_x - ((c_z - z_g) f_x + n_G,y) / f_z
    p_y = c_y - ((c_z - z_g) f_y - n_G,x) / f_z

On flat ground with ``f = m (c_ddot + g e_z)`` this is the familiar
``p_zmp = c_xy - (c_z - z_g) / (g + z_ddot_c) (x_ddot_c, y_ddot_c) + (-L_dot_y, L_dot_x) / (m (g + z_ddot_c))``:
the ZMP leaves the COM projection in proportion to the COM's horizontal acceleration and to
the rate of change of the angular momentum about the COM (body rotation, swinging legs).
For a static robot (``v = a = 0``) it is exactly the COM projection. When ``f_z <= 0`` the
ground cannot push (the robot is falling faster than gravity) and the ZMP is undefined (NaN).

The robot is statically/dynamically stable in the ZMP sense while the ZMP lies in the support
polygon, the convex hull of the stance feet (:func:`support_polygon`); :func:`polygon_margin`
is the signed distance of a point to its boundary (positive inside).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

FloatArray = NDArray[np.float64]


class Zmp(NamedTuple):
    """The ZMP and the quantities it was computed from.

    Attributes:
        point: ZMP ``(x, y)`` on the plane ``z = ground_height`` [m] (NaN if ``force[2] <= 0``).
        com: Centre of mass [m].
        force: Ground reaction force ``m c_ddot - m g`` [N].
        moment: Rate of change of the angular momentum about the COM, ``L_G_dot`` [N m].
    """

    point: FloatArray
    com: FloatArray
    force: FloatArray
    moment: FloatArray

    @property
    def offset(self) -> FloatArray:
        """ZMP minus COM projection ``(x, y)`` [m]."""
        return self.point - self.com[:2]


def zmp_from_wrench(com: FloatArray, force: FloatArray, moment: FloatArray, ground_height: float = 0.0) -> FloatArray:
    """ZMP on the plane ``z = ground_height`` of the wrench ``(force, moment about com)`` (module docstring)."""
    c = np.asarray(com, dtype=float)
    f = np.asarray(force, dtype=float)
    n = np.asarray(moment, dtype=float)
    if f[2] <= 1e-9:
        return np.array([np.nan, np.nan])
    h = c[2] - ground_height
    return np.array([c[0] - (h * f[0] + n[1]) / f[2], c[1] - (h * f[1] - n[0]) / f[2]])


def compute_zmp(model: Any, data: Any, q: FloatArray, v: FloatArray, a: FloatArray, ground_height: float = 0.0) -> Zmp:
    """ZMP of the motion ``(q, v, a)`` from Pinocchio's centroidal momentum rate.

    Args:
        model, data: Pinocchio model (free-flyer root) and a data of it.
        q, v, a: Configuration, velocity, acceleration.
        ground_height: Height of the ground plane the ZMP is taken on [m].
    """
    dhg = pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
    mass = float(data.mass[0])
    com = np.array(data.com[0])
    force = np.array(dhg.linear) - mass * np.asarray(model.gravity.linear)
    moment = np.array(dhg.angular)
    return Zmp(zmp_from_wrench(com, force, moment, ground_height), com, force, moment)


def support_polygon(points: FloatArray | Sequence[Sequence[float]]) -> FloatArray:
    """Convex hull (counter-clockwise, no repeated vertex) of the feet's ``(x, y)`` (Andrew's monotone chain).

    Args:
        points: Foot positions, shape ``(k, 2)`` or ``(k, 3)`` (z is ignored), ``k >= 1``.
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[0] < 1 or P.shape[1] < 2 or not np.all(np.isfinite(P)):
        raise InvalidValueError("points", points, "a (k, 2) or (k, 3) array of finite positions, k >= 1")
    pts = sorted({(float(x), float(y)) for x, y in P[:, :2]})
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    d = b - a
    L2 = float(d @ d)
    t = 0.0 if L2 == 0 else float(np.clip((p - a) @ d / L2, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


def polygon_margin(polygon: FloatArray, point: FloatArray) -> float:
    """Signed distance [m] of ``point`` to the boundary of a convex polygon: ``> 0`` inside, ``< 0`` outside.

    A degenerate polygon (one point or a segment, e.g. two feet) has no interior: the margin is
    minus the distance to it. A NaN point (undefined ZMP) has margin ``-inf``.

    Args:
        polygon: Counter-clockwise vertices ``(k, 2)`` as returned by :func:`support_polygon`.
        point: ``(x, y)``.
    """
    p = np.asarray(point, dtype=float)[:2]
    if not np.all(np.isfinite(p)):
        return -np.inf
    V = np.asarray(polygon, dtype=float)
    k = len(V)
    if k == 1:
        return -float(np.linalg.norm(p - V[0]))
    if k == 2:
        return -_segment_distance(p, V[0], V[1])
    edges = np.roll(V, -1, axis=0) - V
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]  # outward
    signed = ((p - V) * normals).sum(axis=1)  # > 0 outside an edge's line
    if np.all(signed <= 0):
        return float(-signed.max())
    return -min(_segment_distance(p, V[i], V[(i + 1) % k]) for i in range(k))
