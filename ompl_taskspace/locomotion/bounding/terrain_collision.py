"""Robot vs terrain collision with coal: a planar robot's URDF geometry against a :class:`Terrain`'s pieces.

The robot's collision shapes (from its URDF, placed by Pinocchio) are tested with ``coal.collide``
against the terrain's convex pieces (:meth:`~ompl_taskspace.locomotion.bounding.terrain.Terrain.coal_pieces`). Shapes
listed in ``exclude`` are left out: the feet of a legged robot, whose ground contact is the hybrid
dynamics' business (:mod:`ompl_taskspace.locomotion.bounding.contact_dynamics`), not a collision.

:meth:`TerrainChecker.is_free` skips the narrow phase for pairs that cannot touch: a shape whose
lowest point lies above the upper face of every piece it overlaps along x, over the part of the
face below the shape (the shape's exact extents along world x and z from its placement: spheres,
cylinders and boxes). A shape whose bounding sphere is above the terrain's highest point is passed
over with one comparison; for the others, the pieces are contiguous along x and sorted, so the ones
the shape overlaps along x are an index range found by bisection. The test suite checks it against
:meth:`TerrainChecker.is_free_reference`, which runs Pinocchio's ``computeCollisions`` over
every pair.
"""

from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

#: a piece whose upper face is this far below a shape's lowest point is not tested [m] (coal's answer
#: would be no contact; the margin keeps a shape barely above the face for coal to decide)
BROAD_MARGIN = 1e-6


def _bounding_radius(geom: Any) -> float:
    import coal

    if isinstance(geom, coal.Sphere):
        return float(geom.radius)
    if isinstance(geom, coal.Cylinder):
        return float(np.hypot(geom.halfLength, geom.radius))
    if isinstance(geom, coal.Box):
        return float(np.linalg.norm(geom.halfSide))
    geom.computeLocalAABB()
    return float(geom.aabb_radius + np.linalg.norm(geom.aabb_center))


def _planar_extent(geom: Any, radius: float) -> tuple[str, tuple[float, ...]]:
    """How a shape's extents along world x and z are computed from its placement (:meth:`TerrainChecker._extents`).

    ``("sphere", (r,))``, ``("cylinder", (half length, r))`` (axis the placement's z column),
    ``("box", (hx, hy, hz))``, or ``("bound", (radius,))``: the bounding sphere of other shapes.
    """
    import coal

    if isinstance(geom, coal.Sphere):
        return "sphere", (float(geom.radius),)
    if isinstance(geom, coal.Cylinder):
        return "cylinder", (float(geom.halfLength), float(geom.radius))
    if isinstance(geom, coal.Box):
        hx, hy, hz = (float(c) for c in geom.halfSide)
        return "box", (hx, hy, hz)
    return "bound", (radius,)


def foot_sphere_filter(foot_radius: float) -> Callable[[Any], bool]:
    """A predicate selecting a robot's foot spheres (spheres of radius ``foot_radius``)."""
    import coal

    def is_foot(obj: Any) -> bool:
        g = obj.geometry
        return isinstance(g, coal.Sphere) and abs(float(g.radius) - foot_radius) < 1e-9

    return is_foot


class TerrainChecker:
    """Whether a planar robot's configuration touches the terrain (coal).

    Args:
        robot: The robot (its Pinocchio model and URDF collision geometry).
        terrain: The terrain.
        exclude: Predicate on a Pinocchio ``GeometryObject``: True for shapes not checked.
    """

    def __init__(self, robot: Robot, terrain: Terrain, exclude: Callable[[Any], bool] | None = None) -> None:
        import coal
        import pinocchio as pin

        self._pin = pin
        self._coal = coal
        self.robot = robot
        self.terrain = terrain
        self.model = robot.model
        self.data = self.model.createData()
        self.geometry_model = robot.collision_model.copy()
        self.geometry_data = pin.GeometryData(self.geometry_model)
        objs = self.geometry_model.geometryObjects
        self.checked = [i for i, o in enumerate(objs) if exclude is None or not exclude(o)]
        self.names = [objs[i].name for i in self.checked]
        self.shapes = [objs[i].geometry for i in self.checked]
        self.radius = np.array([_bounding_radius(g) for g in self.shapes])
        self.pieces = terrain.coal_pieces()
        self.piece_tf = [coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy()) for _, _, T in self.pieces]
        self.extents = terrain.piece_extents()
        # the pieces' x ranges (both ends non-decreasing: the pieces tile the terrain along x), tops
        # and highest top, and the shapes' bounding radii, as floats for the broad phase
        self._x0s, self._x1s, self._tops = (self.extents[:, c].tolist() for c in range(3))
        self._top = max(self._tops)
        self._radii = self.radius.tolist()
        # the pieces' upper faces, the segment from (x0, z0) to (x1, z1) (the solid below it), and
        # how each shape's extents along x and z follow from its placement
        self._z0s, self._z1s = self._faces(terrain)
        self._kinds = [_planar_extent(g, r) for g, r in zip(self.shapes, self._radii, strict=True)]
        self._request = coal.CollisionRequest()
        self._result = coal.CollisionResult()
        # Pinocchio returns the placements' rotation and translation as views of geometry_data's
        # storage, which updateGeometryPlacements rewrites in place: taken once, they read every
        # check's placements without indexing the placement vector again
        oMg = self.geometry_data.oMg
        self._rotations = [oMg[i].rotation for i in self.checked]
        self._translations = [oMg[i].translation for i in self.checked]
        self.checks = 0
        self.narrow_phase = 0

    def _placements(self, q: FloatArray) -> None:
        pin = self._pin
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(self.model, self.data, self.geometry_model, self.geometry_data)

    def is_free(self, q: FloatArray) -> bool:
        """Whether the robot at ``q`` touches no terrain piece."""
        self.checks += 1
        self._placements(q)
        return self._free_at_placements()

    @staticmethod
    def _faces(terrain: Terrain) -> tuple[list[float], list[float]]:
        """The heights ``(z0, z1)`` at both ends of each piece's upper face (:meth:`Terrain.coal_pieces`' order)."""
        xs, zs = terrain.vertices[:, 0].tolist(), terrain.vertices[:, 1].tolist()
        z0s, z1s = [zs[0]], [zs[0]]
        for k in range(len(xs) - 1):
            if xs[k + 1] != xs[k]:
                z0s.append(zs[k])
                z1s.append(zs[k + 1])
        z0s.append(zs[-1])
        z1s.append(zs[-1])
        return z0s, z1s

    def _extents(self, k: int) -> tuple[float, float]:
        """Half extents ``(e_x, e_z)`` of shape ``k`` along world x and z at its placement [m].

        A sphere's are its radius; a cylinder's, with ``a`` its axis (unit) and ``h``, ``r`` its half
        length and radius, ``h |a_i| + r sqrt(1 - a_i^2)`` along axis ``i`` (the end discs' rims); a
        box's, with ``R`` its rotation and ``s`` its half sides, ``sum_j s_j |R_ij|``.
        """
        kind, p = self._kinds[k]
        if kind == "sphere" or kind == "bound":
            return p[0], p[0]
        R = self._rotations[k].tolist()
        if kind == "cylinder":
            h, r = p
            ax, az = R[0][2], R[2][2]
            return h * abs(ax) + r * math.sqrt(max(1.0 - ax * ax, 0.0)), h * abs(az) + r * math.sqrt(
                max(1.0 - az * az, 0.0)
            )
        hx, hy, hz = p
        (r00, r01, r02), _, (r20, r21, r22) = R
        return hx * abs(r00) + hy * abs(r01) + hz * abs(r02), hx * abs(r20) + hy * abs(r21) + hz * abs(r22)

    def _free_at_placements(self) -> bool:
        """The narrow phase (coal) on the pairs a shape can touch, shape by shape, pieces in order along x.

        A shape whose bounding sphere (centre ``(x, z)``, radius ``r``) is above the terrain's highest
        point is passed over. For the others, with the shape's exact half extents ``(e_x, e_z)`` along
        world x and z (:meth:`_extents`; at most ``r``), the pieces it overlaps along x (``x0 <= x + e_x``
        and ``x1 >= x - e_x``) are tested whose upper face, over the part ``[max(x0, x - e_x), min(x1,
        x + e_x)]`` of it the shape spans, reaches up to the shape's lowest point ``z - e_z`` (within
        ``BROAD_MARGIN``): the face is a segment, so its highest point there is an end of that part.
        Every other piece lies below the shape: coal's answer for it would be no contact.
        """
        coal = self._coal
        top, x0s, x1s, tops, z0s, z1s = self._top, self._x0s, self._x1s, self._tops, self._z0s, self._z1s
        for k, r in enumerate(self._radii):
            x, _, z = self._translations[k].tolist()
            if z - r > top:  # above the whole terrain
                continue
            ex, ez = self._extents(k)
            low = z - ez
            if low > top:
                continue
            for j in range(bisect_left(x1s, x - ex), bisect_right(x0s, x + ex)):
                if tops[j] < low:
                    continue
                z0, z1 = z0s[j], z1s[j]
                if z0 != z1:  # a ramp: its face's height at the higher end of the part under the shape
                    x0, x1 = x0s[j], x1s[j]
                    at = min(x1, x + ex) if z1 > z0 else max(x0, x - ex)
                    face = z0 + (z1 - z0) * (at - x0) / (x1 - x0)
                else:
                    face = z0
                if face + BROAD_MARGIN < low:
                    continue
                self.narrow_phase += 1
                self._result.clear()
                tf = coal.Transform3s(self._rotations[k], self._translations[k])
                if coal.collide(self.shapes[k], tf, self.pieces[j][1], self.piece_tf[j], self._request, self._result):
                    return False
        return True

    def colliding(self, q: FloatArray) -> list[tuple[str, str]]:
        """Every ``(robot shape, terrain piece)`` pair in contact at ``q``."""
        coal = self._coal
        self._placements(q)
        out = []
        oMg = self.geometry_data.oMg
        for k, i in enumerate(self.checked):
            tf = coal.Transform3s(oMg[i].rotation, oMg[i].translation)
            for j, (name, shape, _) in enumerate(self.pieces):
                self._result.clear()
                if coal.collide(self.shapes[k], tf, shape, self.piece_tf[j], self._request, self._result):
                    out.append((self.names[k], name))
        return out

    def is_free_reference(self, q: FloatArray) -> bool:
        """The same question through Pinocchio's ``computeCollisions`` over every pair (slow; tests)."""
        pin = self._pin
        gm = self.geometry_model.copy()
        n_robot = gm.ngeoms
        ids = []
        for name, shape, T in self.pieces:
            ids.append(gm.addGeometryObject(pin.GeometryObject(name, 0, pin.SE3(T[:3, :3], T[:3, 3]), shape)))
        for i in self.checked:
            if i < n_robot:
                for j in ids:
                    gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = pin.GeometryData(gm)
        return not pin.computeCollisions(self.model, self.data, gm, gd, np.asarray(q, dtype=float), True)
