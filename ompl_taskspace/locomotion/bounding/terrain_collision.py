"""Robot vs terrain collision with coal: a planar robot's URDF geometry against a :class:`Terrain`'s pieces.

The robot's collision shapes (from its URDF, placed by Pinocchio) are tested with ``coal.collide``
against the terrain's convex pieces (:meth:`~ompl_taskspace.locomotion.bounding.terrain.Terrain.coal_pieces`). Shapes
listed in ``exclude`` are left out: the feet of a legged robot, whose ground contact is the hybrid
dynamics' business (:mod:`ompl_taskspace.locomotion.bounding.contact_dynamics`), not a collision.

:meth:`TerrainChecker.is_free` skips the narrow phase for pairs that cannot touch: a shape whose
bounding sphere lies above the highest point of every piece it overlaps along x. A shape whose
sphere is above the terrain's highest point is passed over with one comparison; for the others,
the pieces are contiguous along x and sorted, so the ones the sphere overlaps along x are an
index range found by bisection. The test suite checks it against
:meth:`TerrainChecker.is_free_reference`, which runs Pinocchio's ``computeCollisions`` over
every pair.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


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

    def _free_at_placements(self) -> bool:
        """The narrow phase (coal) on the pairs whose shape's bounding sphere (centre ``(x, z)``,
        radius ``r``) overlaps the piece along x (``x0 <= x + r`` and ``x1 >= x - r``) and is not
        above its top (``top >= z - r``), shape by shape, pieces in order along x."""
        coal = self._coal
        top, x0s, x1s, tops = self._top, self._x0s, self._x1s, self._tops
        for k, r in enumerate(self._radii):
            x, _, z = self._translations[k].tolist()
            low = z - r
            if low > top:  # above the whole terrain
                continue
            for j in range(bisect_left(x1s, x - r), bisect_right(x0s, x + r)):
                if tops[j] < low:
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
