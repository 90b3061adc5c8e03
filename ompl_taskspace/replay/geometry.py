"""Plane and space geometry of the replay: the 2D screen convention, wrapped edges, outlines, rotations.

Rerun's 2D views have their y axis pointing down (rerun-io/rerun#1387: view coordinates are
ignored in 2D), so every 2D point ``(u, w)`` is logged as ``(u, -w)`` (:func:`flip`): up in the
robot's plane (or a larger velocity in the phase portrait) is up on the screen.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.style import CIRCLE_SEGMENTS

FloatArray = NDArray[np.float64]


def flip(uv: FloatArray) -> FloatArray:
    """A copy of 2D points ``(..., 2)`` with the second coordinate negated (Rerun's y points down)."""
    out = np.array(uv, dtype=float, copy=True)
    out[..., 1] *= -1.0
    return out


def first_two(x: FloatArray) -> FloatArray:
    """The first two coordinates of each row, zero-padded to ``(N, 2)`` and flipped for the screen."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    out = np.zeros((x.shape[0], 2))
    k = min(2, x.shape[1])
    out[:, :k] = x[:, :k]
    return flip(out)


def wrap(a: FloatArray) -> FloatArray:
    """Angles brought into [-pi, pi)."""
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


def split_wrapped_segments(a: FloatArray, b: FloatArray, angles: NDArray[np.bool_]) -> FloatArray:
    """Segments ``a[i] -> b[i]`` in a space with angle coordinates, split where they wrap.

    An edge between two states is drawn the short way round: with ``d = wrap(b - a)`` on the
    angle coordinates, the motion is ``a + t d`` for ``t`` in [0, 1]. Where an angle leaves
    [-pi, pi) at ``t*`` (``a_i + t* d_i = +-pi``), the segment is cut there and the rest is
    shifted by ``-+2 pi``, so no line runs across the whole plot.

    Args:
        a, b: ``(E, k)`` segment ends.
        angles: ``(k,)`` mask of the angle coordinates.

    Returns:
        ``(E', 2, k)`` segments, ``E' >= E``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape[0] == 0:
        return np.zeros((0, 2, a.shape[1]))
    d = b - a
    mask = np.asarray(angles, dtype=bool)
    if not mask.any():
        return np.stack((a, b), axis=1)
    d[:, mask] = wrap(d[:, mask])
    end = a + d
    crossing = np.any((end[:, mask] < -math.pi) | (end[:, mask] >= math.pi), axis=1)
    simple = np.stack((a[~crossing], b[~crossing]), axis=1)
    pieces: list[FloatArray] = [simple]
    for i in np.flatnonzero(crossing):
        ts = [0.0, 1.0]
        for j in np.flatnonzero(mask):
            if d[i, j] == 0.0:
                continue
            bound = math.pi if d[i, j] > 0 else -math.pi
            t = (bound - a[i, j]) / d[i, j]
            if 0.0 < t < 1.0:
                ts.append(float(t))
        ts.sort()
        for t0, t1 in zip(ts[:-1], ts[1:], strict=True):
            p0 = a[i] + t0 * d[i]
            p1 = a[i] + t1 * d[i]
            mid = 0.5 * (p0 + p1)
            shift = np.zeros_like(mid)
            shift[mask] = wrap(mid[mask]) - mid[mask]
            pieces.append(np.stack((p0 + shift, p1 + shift))[None])
    return np.concatenate(pieces, axis=0)


def circle(center: FloatArray, radius: float, n: int = CIRCLE_SEGMENTS) -> FloatArray:
    """Closed outline (``n + 1`` points) of a circle: ``center + radius (cos t, sin t)``."""
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.asarray(center, dtype=float) + radius * np.stack((np.cos(t), np.sin(t)), axis=1)


def rectangle(center: FloatArray, half: tuple[float, float], yaw: float) -> FloatArray:
    """Closed outline (5 points) of a rectangle with half sizes ``half`` rotated by ``yaw``.

    Each corner ``c`` (a row) becomes ``center + c R^T`` with ``R`` the rotation by ``yaw``.
    """
    hu, hw = half
    corners = np.array([[hu, hw], [-hu, hw], [-hu, -hw], [hu, -hw], [hu, hw]])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(center, dtype=float) + corners @ np.array([[c, s], [-s, c]])


def convex_hull(points: FloatArray) -> FloatArray:
    """Closed convex hull outline of 2D points (Andrew's monotone chain).

    The points, sorted by ``(u, w)``, are swept once left to right for the lower hull and once
    right to left for the upper one; a point is dropped while it and the last two kept make a
    clockwise (or straight) turn, i.e. while the cross product of the two edges is ``<= 0``.
    """
    pts = np.unique(np.asarray(points, dtype=float).round(12), axis=0)
    if len(pts) < 3:
        return np.vstack((pts, pts[:1]))

    def cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[FloatArray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[FloatArray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    return np.vstack((hull, hull[:1]))


def quaternion(R: FloatArray) -> FloatArray:
    """Unit quaternion ``(x, y, z, w)`` of a rotation matrix (Rerun's order; Pinocchio's conversion)."""
    import pinocchio as pin

    return np.array(pin.Quaternion(np.asarray(R, dtype=float)).coeffs(), dtype=float)


def rotation_z_to(axis: FloatArray) -> FloatArray:
    """A rotation taking +z onto the unit vector ``axis`` (one of the world axes here).

    Rodrigues' formula for the rotation about ``v = z x axis`` by the angle between them:
    ``R = I + [v]x + [v]x^2 (1 - c) / s^2`` with ``s = |v|`` and ``c = z . axis``; when the two
    are parallel (``s = 0``) it is the identity, or a half turn about x when they are opposite.
    """
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    s = float(np.linalg.norm(v))
    c = float(z @ axis)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / s**2)
