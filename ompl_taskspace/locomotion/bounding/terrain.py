"""Terrain for planar legged robots: a 1-D height profile ``z = h(x)`` with coal collision geometry.

A :class:`Terrain` is a polyline of vertices ``(x_i, z_i)`` with non-decreasing ``x`` (two
vertices with the same ``x`` make a vertical face: a step or the wall of a gap), continued flat
beyond both ends. Everything below the polyline is solid, down to ``depth`` metres under its
lowest vertex. The robot's plane is ``(x, z)``; the terrain is extruded along ``y`` by ``width``.

* :meth:`Terrain.height` is ``h(x)``; :meth:`Terrain.closest` the signed distance of a point to
  the surface with the nearest surface point and the outward unit normal there (what foot contact
  needs: a foot sphere of radius ``r`` at ``p`` touches when ``closest(p).distance <= r``; the
  normal decides whether it stands on a tread or hits a riser);
* :meth:`Terrain.coal_pieces` is the solid as coal shapes, one convex prism per non-vertical
  segment (a ``coal.Box`` when the segment is flat, the convex hull of its eight corners
  otherwise) plus a box under each flat continuation. Their union is exactly the solid under
  the polyline.

Builders (:func:`flat`, :func:`steps`, :func:`gaps`, :func:`slope`, :func:`rough_boards`) make the
terrain suite of the bounding problems; :func:`make_terrain` builds one by name.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError

FloatArray = NDArray[np.float64]

#: answers of :meth:`Terrain.closest` kept (the memo is emptied when full)
CLOSEST_MEMO = 8


class SurfacePoint(NamedTuple):
    """The result of :meth:`Terrain.closest`.

    Attributes:
        distance: Signed distance of the query point to the surface [m] (negative inside the solid).
        point: The nearest surface point ``(x, z)``.
        normal: Outward unit normal of the surface at ``point`` towards the query point (for a
            point on a vertex, the direction from the vertex to the query point).
    """

    distance: float
    point: tuple[float, float]
    normal: tuple[float, float]


@dataclass(frozen=True)
class Terrain:
    """A height profile (see the module docstring).

    Args:
        vertices: ``(n, 2)`` polyline ``(x, z)`` [m], ``x`` non-decreasing, ``n >= 2``; no two
            consecutive vertical segments.
        name: Name (logs, replays).
        depth: Thickness of the solid below the lowest vertex [m].
        width: Extrusion along ``y`` [m] (coal geometry, drawing).
        margin: Extent of the flat continuations beyond the ends [m] (coal geometry, drawing).
    """

    vertices: FloatArray
    name: str = "terrain"
    depth: float = 0.5
    width: float = 0.6
    margin: float = 2.0
    _xs: list[float] = field(init=False, repr=False, compare=False)
    _zs: list[float] = field(init=False, repr=False, compare=False)
    _xa: FloatArray = field(init=False, repr=False, compare=False)
    _za: FloatArray = field(init=False, repr=False, compare=False)
    _inner_x: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dx: FloatArray = field(init=False, repr=False, compare=False)
    _seg_dz: FloatArray = field(init=False, repr=False, compare=False)
    _face_z: FloatArray = field(init=False, repr=False, compare=False)
    _has_faces: bool = field(init=False, repr=False, compare=False)
    _segments: list[tuple[float, float, float, float, float]] = field(init=False, repr=False, compare=False)
    _ends: tuple[tuple[float, float, float, float, float], ...] = field(init=False, repr=False, compare=False)
    _closest_memo: dict[tuple[float, float, float], SurfacePoint] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 2 or not np.all(np.isfinite(v)):
            raise InvalidValueError("terrain vertices", self.vertices, "an (n >= 2, 2) array of finite (x, z) points")
        dx = np.diff(v[:, 0])
        if np.any(dx < 0):
            raise InvalidValueError("terrain vertices", v[:, 0].tolist(), "non-decreasing x values")
        if np.any((dx[:-1] == 0) & (dx[1:] == 0)) or dx[0] == 0 or dx[-1] == 0:
            raise InvalidValueError(
                "terrain vertices", v.tolist(), "no two vertical segments in a row and non-vertical end segments"
            )
        for key in ("depth", "width", "margin"):
            if not getattr(self, key) > 0:
                raise InvalidValueError(key, getattr(self, key), "a positive length [m]")
        v.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        xs, zs = v[:, 0].tolist(), v[:, 1].tolist()
        object.__setattr__(self, "_xs", xs)
        object.__setattr__(self, "_zs", zs)
        # the arrays of heights(): vertices, the inner ones, each segment's differences, the height before a face
        object.__setattr__(self, "_xa", v[:, 0].copy())
        object.__setattr__(self, "_za", v[:, 1].copy())
        object.__setattr__(self, "_inner_x", v[1:-1, 0].copy())
        object.__setattr__(self, "_seg_dx", np.diff(v[:, 0]))
        object.__setattr__(self, "_seg_dz", np.diff(v[:, 1]))
        face_z = np.full(len(xs) - 1, -np.inf)
        for k in range(1, len(xs) - 1):
            if xs[k - 1] == xs[k]:
                face_z[k] = zs[k - 1]
        object.__setattr__(self, "_face_z", face_z)
        object.__setattr__(self, "_has_faces", bool(np.isfinite(face_z).any()))
        # the segments of closest(), each (a_x, a_z, u_x, u_z, |u|^2) from its start a along u,
        # then the flat continuations before and after the polyline
        segments = [(xs[k], zs[k], *self._direction(xs[k], zs[k], xs[k + 1], zs[k + 1])) for k in range(len(xs) - 1)]
        x0, x1 = xs[0] - self.margin, xs[-1] + self.margin
        ends = (
            (x0, zs[0], *self._direction(x0, zs[0], xs[0], zs[0])),
            (xs[-1], zs[-1], *self._direction(xs[-1], zs[-1], x1, zs[-1])),
        )
        object.__setattr__(self, "_segments", segments)
        object.__setattr__(self, "_ends", ends)
        object.__setattr__(self, "_closest_memo", {})

    @staticmethod
    def _direction(ax: float, az: float, cx: float, cz: float) -> tuple[float, float, float]:
        ux, uz = cx - ax, cz - az
        return ux, uz, ux * ux + uz * uz

    # ----------------------------------------------------------------- geometry
    @property
    def x_range(self) -> tuple[float, float]:
        return self._xs[0], self._xs[-1]

    @property
    def bottom(self) -> float:
        """Lowest z of the solid [m]."""
        return min(self._zs) - self.depth

    def height(self, x: float) -> float:
        """``h(x)``: the surface height at ``x`` [m] (the higher side exactly at a vertical face)."""
        xs, zs = self._xs, self._zs
        if x <= xs[0]:
            return zs[0]
        if x >= xs[-1]:
            return zs[-1]
        i = bisect.bisect_right(xs, x) - 1  # xs[i] <= x < xs[i + 1], a non-vertical segment
        x0, x1 = xs[i], xs[i + 1]
        h = zs[i] + (zs[i + 1] - zs[i]) * (x - x0) / (x1 - x0)
        if x == x0 and i > 0 and xs[i - 1] == x0:  # on a vertical face
            h = max(h, zs[i - 1])
        return h

    def heights(self, x: FloatArray) -> FloatArray:
        """:meth:`height` of many points (vectorised).

        The same arithmetic as :meth:`height`, element by element (so the same bits): the segment
        ``i`` with ``x_i <= x < x_{i+1}`` (``searchsorted``, the array form of the bisection),
        ``h = z_i + (z_{i+1} - z_i) (x - x_i) / (x_{i+1} - x_i)`` (the differences precomputed per
        segment, the same numbers), the higher side at a vertical face, the end heights beyond the ends.
        """
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1)
        # (array methods and ufuncs: the np.* wrappers cost more than the arithmetic on a few points)
        i = self._inner_x.searchsorted(flat, "right")  # bisect_right(xs, x) - 1, kept to a segment 0 .. n - 2
        x0 = self._xa[i]
        # (the points beyond the ends, set below, taken at the ends here: no inf - inf on the way)
        inside = np.minimum(np.maximum(flat, self._xs[0]), self._xs[-1])
        h = self._za[i] + self._seg_dz[i] * (inside - x0) / self._seg_dx[i]
        if self._has_faces:  # on a vertical face (x = x_i = x_{i-1}): the higher side
            zf = self._face_z[i]  # z_{i-1} where segment i starts at a face, else -inf
            face = (flat == x0) & (zf > h)
            h[face] = zf[face]
        h[flat >= self._xs[-1]] = self._zs[-1]
        h[flat <= self._xs[0]] = self._zs[0]
        return h.reshape(x.shape)

    def max_height(self, x0: float, x1: float) -> float:
        """Highest surface point over ``[x0, x1]`` [m]."""
        xs, zs = self._xs, self._zs
        lo = bisect.bisect_left(xs, x0)
        hi = bisect.bisect_right(xs, x1)
        best = max(self.height(x0), self.height(x1))
        for k in range(lo, hi):
            best = max(best, zs[k])
        return best

    def max_heights(self, x0: FloatArray, x1: FloatArray) -> FloatArray:
        """:meth:`max_height` of many intervals ``[x0_k, x1_k]`` (vectorised) [m].

        The highest of the heights at both ends and of the vertices in between (``x0 <= x_i <= x1``,
        the bisections' range), per interval.
        """
        x0, x1 = np.asarray(x0, dtype=float), np.asarray(x1, dtype=float)
        best = np.maximum(self.heights(x0), self.heights(x1))
        xs = self._xa
        between = (xs >= x0[..., None]) & (xs <= x1[..., None])
        vertex = np.where(between, self._za, -np.inf).max(axis=-1)
        return np.maximum(best, vertex)

    def risers(self, x0: float, x1: float) -> list[tuple[float, float, float]]:
        """The vertical faces (a step's riser, a gap's wall) at ``x0 <= x <= x1``: ``(x, z_low, z_high)`` [m],
        in order of x (two consecutive vertices with the same x)."""
        xs, zs = self._xs, self._zs
        lo, hi = bisect.bisect_left(xs, x0), bisect.bisect_right(xs, x1)
        return [(xs[k], min(zs[k - 1], zs[k]), max(zs[k - 1], zs[k])) for k in range(lo + 1, hi) if xs[k - 1] == xs[k]]

    def closest(self, px: float, pz: float, reach: float = 0.1) -> SurfacePoint:
        """Signed distance from ``(px, pz)`` to the surface, the nearest point and the normal.

        Only segments within ``reach`` of ``px`` along x are examined (enough for any point
        closer than ``reach`` to the surface); a point farther away gets its vertical distance
        to the surface at ``px``. The last few answers are kept (a primitive's step asks about
        the same foot twice: the touchdown search, then the landing foot's controller).
        """
        key = (px, pz, reach)
        memo = self._closest_memo
        found = memo.get(key)
        if found is not None:
            return found
        found = self._closest(px, pz, reach)
        if px != 0.0 and pz != 0.0:  # (a signed zero shares its key with the other zero)
            if len(memo) >= CLOSEST_MEMO:
                memo.clear()
            memo[key] = found
        return found

    def _closest(self, px: float, pz: float, reach: float) -> SurfacePoint:
        """:meth:`closest`, computed."""
        xs = self._xs
        n = len(xs)
        lo = max(bisect.bisect_left(xs, px - reach) - 1, 0)
        hi = min(bisect.bisect_right(xs, px + reach) + 1, n)
        best = math.inf
        bx = bz = 0.0
        # the flat continuations, then the segments lo .. hi - 2 (the nearest point of each
        # segment a + t u, t in [0, 1]; the first of equally near ones is kept)
        candidates = self._segments[lo : hi - 1]
        if px + reach > xs[-1]:
            candidates.insert(0, self._ends[1])
        if px - reach < xs[0]:
            candidates.insert(0, self._ends[0])
        for ax, az, ux, uz, L2 in candidates:
            t = 0.0 if L2 == 0.0 else min(1.0, max(0.0, ((px - ax) * ux + (pz - az) * uz) / L2))
            qx, qz = ax + t * ux, az + t * uz
            d2 = (px - qx) ** 2 + (pz - qz) ** 2
            if d2 < best:
                best, bx, bz = d2, qx, qz
        inside = pz < self.height(px)
        if not math.isfinite(best):  # far from every segment examined
            h = self.height(px)
            return SurfacePoint(pz - h, (px, h), (0.0, 1.0))
        d = math.sqrt(best)
        if d < 1e-12:
            return SurfacePoint(0.0, (bx, bz), self._segment_normal(px))
        nx, nz = (px - bx) / d, (pz - bz) / d
        if inside:
            return SurfacePoint(-d, (bx, bz), (-nx, -nz))
        return SurfacePoint(d, (bx, bz), (nx, nz))

    def _segment_normal(self, x: float) -> tuple[float, float]:
        xs, zs = self._xs, self._zs
        if x <= xs[0] or x >= xs[-1]:
            return (0.0, 1.0)
        i = bisect.bisect_right(xs, x) - 1
        ux, uz = xs[i + 1] - xs[i], zs[i + 1] - zs[i]
        L = math.hypot(ux, uz)
        return (-uz / L, ux / L)

    # ----------------------------------------------------------------- coal
    def coal_pieces(self) -> list[tuple[str, Any, FloatArray]]:
        """The solid as ``(name, coal shape, 4x4 placement)``: one convex prism per non-vertical segment."""
        import coal

        xs, zs = self._xs, self._zs
        zb = self.bottom
        w = self.width
        pieces: list[tuple[str, Any, FloatArray]] = []

        def box(name: str, x0: float, x1: float, top: float) -> None:
            T = np.eye(4)
            T[:3, 3] = ((x0 + x1) / 2, 0.0, (top + zb) / 2)
            pieces.append((name, coal.Box(x1 - x0, w, top - zb), T))

        box("terrain_before", xs[0] - self.margin, xs[0], zs[0])
        for k in range(len(xs) - 1):
            x0, x1, z0, z1 = xs[k], xs[k + 1], zs[k], zs[k + 1]
            if x1 == x0:
                continue
            name = f"terrain_{k}"
            if z0 == z1:
                box(name, x0, x1, z0)
                continue
            corners = coal.StdVec_Vec3s()
            for x, top in ((x0, z0), (x1, z1)):
                for y in (-w / 2, w / 2):
                    corners.append(np.array([x, y, top]))
                    corners.append(np.array([x, y, zb]))
            pieces.append((name, coal.ConvexBase.convexHull(corners, False, ""), np.eye(4)))
        box("terrain_after", xs[-1], xs[-1] + self.margin, zs[-1])
        return pieces

    def piece_extents(self) -> FloatArray:
        """``(n_pieces, 3)`` rows ``(x0, x1, top)`` of :meth:`coal_pieces`, in the same order."""
        xs, zs = self._xs, self._zs
        rows = [(xs[0] - self.margin, xs[0], zs[0])]
        for k in range(len(xs) - 1):
            if xs[k + 1] != xs[k]:
                rows.append((xs[k], xs[k + 1], max(zs[k], zs[k + 1])))
        rows.append((xs[-1], xs[-1] + self.margin, zs[-1]))
        return np.array(rows, dtype=float)

    def outline(self) -> FloatArray:
        """The surface polyline including the flat continuations (for drawing), ``(n + 2, 2)``."""
        v = self.vertices
        return np.vstack([[v[0, 0] - self.margin, v[0, 1]], v, [v[-1, 0] + self.margin, v[-1, 1]]])

    def spec(self) -> str:
        return f"{self.name}: " + " ".join(f"({x:g},{z:g})" for x, z in self.vertices)


# ---------------------------------------------------------------------------- builders
def _finish(points: list[tuple[float, float]], name: str, **kw: Any) -> Terrain:
    out: list[tuple[float, float]] = []
    for p in points:  # drop exact duplicates
        if not out or (abs(p[0] - out[-1][0]) > 1e-12 or abs(p[1] - out[-1][1]) > 1e-12):
            out.append((float(p[0]), float(p[1])))
    return Terrain(np.array(out), name=name, **kw)


def flat(start: float = -0.5, end: float = 2.5, name: str = "flat") -> Terrain:
    """Flat ground ``z = 0`` from ``start`` to ``end`` [m] (and beyond)."""
    return _finish([(start, 0.0), (end, 0.0)], name)


def steps(
    edges: Sequence[float], heights: Sequence[float], start: float = -0.5, end: float = 2.5, name: str = "steps"
) -> Terrain:
    """Piecewise-flat ground: height ``heights[k]`` from ``edges[k]`` on (``0`` before ``edges[0]``).

    Args:
        edges: Increasing x positions of the vertical faces [m].
        heights: Tread height after each edge [m] (absolute; a lower value is a step down).
    """
    if len(edges) != len(heights) or list(edges) != sorted(edges):
        raise InvalidValueError("steps", (list(edges), list(heights)), "as many increasing edges as heights")
    pts = [(start, 0.0)]
    z = 0.0
    for e, h in zip(edges, heights, strict=True):
        pts += [(e, z), (e, h)]
        z = h
    pts.append((end, z))
    return _finish(pts, name)


def gaps(
    starts: Sequence[float],
    widths: Sequence[float],
    depth: float = 0.3,
    start: float = -0.5,
    end: float = 2.5,
    name: str = "gaps",
) -> Terrain:
    """Flat ground with gaps (pits ``depth`` deep with vertical walls) at ``starts`` of ``widths`` [m]."""
    pts = [(start, 0.0)]
    for s, w in zip(starts, widths, strict=True):
        if not w > 0:
            raise InvalidValueError("gap width", w, "a positive width [m]")
        pts += [(s, 0.0), (s, -depth), (s + w, -depth), (s + w, 0.0)]
    pts.append((end, 0.0))
    return _finish(pts, name, depth=0.3)


def slope(
    begin: float, length: float, angle: float, start: float = -0.5, end: float = 2.5, name: str = "slope"
) -> Terrain:
    """Flat, then a ramp of ``angle`` [rad] over ``length`` [m] of x from ``begin``, then flat again."""
    top = length * math.tan(angle)
    return _finish([(start, 0.0), (begin, 0.0), (begin + length, top), (end, top)], name)


def rough_boards(
    begin: float,
    end_boards: float,
    max_height: float,
    seed: int = 0,
    board_width: tuple[float, float] = (0.06, 0.12),
    start: float = -0.5,
    end: float = 2.5,
    name: str = "rough",
) -> Terrain:
    """Random terrain boards: blocks of random width and random height in ``[0, max_height]``.

    LittleDog's terrain boards (Learning Locomotion program) were arrays of blocks with
    obstacles up to about 7.5 cm. The blocks here cover ``[begin, end_boards]``; the ground
    after them is at the last block's height. ``seed`` makes the board repeatable.
    """
    rng = np.random.default_rng(seed)
    pts = [(start, 0.0), (begin, 0.0)]
    x, z = begin, 0.0
    while x < end_boards - 1e-9:
        w = float(rng.uniform(*board_width))
        w = min(w, end_boards - x) if end_boards - x - w < board_width[0] else w
        h = float(np.round(rng.uniform(0.0, max_height), 4))
        pts += [(x, z), (x, h)]
        z = h
        x += w
    pts += [(x, z), (x, 0.0), (end, 0.0)]
    return _finish(pts, name)


#: the terrain suite of the bounding problems (see :func:`make_terrain`)
TERRAINS = ("flat", "steps", "gaps", "slope", "rough")


def make_terrain(
    kind: str,
    leg_length: float = 0.187,
    begin: float = 0.3,
    length: float = 0.8,
    seed: int = 0,
    end: float | None = None,
) -> Terrain:
    """A terrain of the suite by name, scaled to the leg length.

    * ``flat``: flat ground;
    * ``steps``: up 20 % of the leg length, up to 40 % (LittleDog's tallest board obstacles),
      then down to 20 %, treads a third of the course each;
    * ``gaps``: two gaps, 0.35 and 0.5 leg lengths wide, 0.3 m deep;
    * ``slope``: a 15 degree ramp up, then flat;
    * ``rough``: random boards with blocks up to 20 % of the leg length (``seed``).

    Args:
        kind: One of :data:`TERRAINS`.
        leg_length: Leg length used to scale obstacles [m].
        begin: x where the obstacles begin [m].
        length: Length of the obstacle course along x [m].
        seed: Seed of the random boards.
        end: x where the terrain ends [m] (it goes on flat at its last height beyond); None: 2.5 m, or 0.5 m
            past the course when the course ends later.
    """
    end = max(2.5, begin + length + 0.5) if end is None else float(end)
    if not end > begin + length:
        raise InvalidValueError("end", end, f"an x past the obstacle course's end ({begin + length:g} m)")
    if kind == "flat":
        return flat(end=end)
    if kind == "steps":
        third = length / 3
        hs = [0.2 * leg_length, 0.4 * leg_length, 0.2 * leg_length]
        return steps([begin, begin + third, begin + 2 * third], [round(h, 4) for h in hs], end=end)
    if kind == "gaps":
        w1, w2 = round(0.35 * leg_length, 4), round(0.5 * leg_length, 4)
        return gaps([begin + 0.1, begin + 0.5 * length + 0.05], [w1, w2], end=end)
    if kind == "slope":
        return slope(begin, 0.5 * length, math.radians(15.0), end=end)
    if kind == "rough":
        return rough_boards(begin, begin + length, round(0.2 * leg_length, 4), seed=seed, end=end)
    raise UnknownNameError("terrain", kind, TERRAINS)
