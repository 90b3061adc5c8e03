"""Collision checking: coal through Pinocchio (any robot), and a vectorised planar fast path.

* :class:`CoalCollisionChecker` is the general checker: the robot's URDF collision geometry and
  the world's obstacles as coal objects in one Pinocchio ``GeometryModel``; one call of
  ``pinocchio.computeCollisions`` (C++, stops at the first contact) per state. Optional self
  collision between links that are not parent and child.
* :class:`PlanarChainChecker` is the fast path for planar chains of capsules against planar
  obstacles (discs and rectangles), for chains too long for Pinocchio (1500 links): every
  capsule against every obstacle in a few numpy operations, and self collision through a
  uniform-grid broad phase over the link segments (no O(N^2) pair loop). It describes exactly
  the same geometry as the coal model of the same chain (each URDF link is a cylinder plus two
  end spheres, i.e. a capsule; obstacles are extruded along the plane normal), and the tests
  cross-check the two on random configurations.

Both count their checks in :attr:`checks`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.core.world import World
    from ompl_taskspace.robots.planar_kinematics import PlanarChain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


class CollisionChecker(Protocol):
    """Anything that says whether a configuration is collision-free."""

    checks: int

    def is_free(self, q: FloatArray) -> bool:
        """Whether the robot at positions ``q`` (minimal coordinates) touches nothing."""
        ...


class NoCollision:
    """The checker of an empty world without self collision."""

    def __init__(self) -> None:
        self.checks = 0

    def is_free(self, q: FloatArray) -> bool:
        self.checks += 1
        return True


class CoalCollisionChecker:
    """Robot vs world (and optionally self) collision with coal, through Pinocchio.

    Args:
        robot: The robot (its Pinocchio model and URDF collision geometry are used).
        world: The obstacles.
        self_collision: Also check pairs of links that are not parent and child, less the pairs
            the robot's SRDF disables (``Robot.remove_disabled_pairs``).
    """

    def __init__(self, robot: Robot, world: World, self_collision: bool = False) -> None:
        import pinocchio as pin

        self._pin = pin
        self.robot = robot
        self.model = robot.model
        self.data = robot.new_data()
        gm = robot.collision_model.copy()
        n_robot = gm.ngeoms
        obstacle_ids = []
        for name, geom, placement in world.coal_objects():
            obstacle_ids.append(gm.addGeometryObject(pin.GeometryObject(name, 0, placement, geom)))
        for i in range(n_robot):
            for j in obstacle_ids:
                gm.addCollisionPair(pin.CollisionPair(i, j))
        self.self_pairs = 0
        if self_collision:
            joint_of, parents = _full_model_joints(robot, gm, n_robot)
            for i in range(n_robot):
                for j in range(i + 1, n_robot):
                    ji, jj = joint_of[i], joint_of[j]
                    if ji == jj or parents[ji] == jj or parents[jj] == ji:
                        continue
                    gm.addCollisionPair(pin.CollisionPair(i, j))
                    self.self_pairs += 1
            remove = getattr(robot, "remove_disabled_pairs", None)  # the SRDF's disabled pairs
            if remove is not None:
                self.self_pairs -= remove(gm)
        self.geometry_model = gm
        self.geometry_data = pin.GeometryData(gm)
        _disable_cached_gjk_guess(self.geometry_data)
        self.has_pairs = len(gm.collisionPairs) > 0
        self.checks = 0

    def is_free(self, q: FloatArray) -> bool:
        self.checks += 1
        if not self.has_pairs:
            return True
        qp = self.robot.q_from_x(q)
        hit = self._pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, qp, True)
        return not hit

    def colliding_pairs(self, q: FloatArray) -> list[tuple[str, str]]:
        """Names of every colliding pair at ``q`` (for error messages)."""
        pin = self._pin
        qp = self.robot.q_from_x(q)
        pin.computeCollisions(self.model, self.data, self.geometry_model, self.geometry_data, qp, False)
        objs = self.geometry_model.geometryObjects
        out = []
        for k, pair in enumerate(self.geometry_model.collisionPairs):
            if self.geometry_data.collisionResults[k].isCollision():
                out.append((objs[pair.first].name, objs[pair.second].name))
        return out


def _full_model_joints(robot: Robot, gm: Any, n_robot: int) -> tuple[list[int], Any]:
    """The joint of each robot geometry in the robot's full model (locked joints included), and its parents.

    Self collision skips geometries on one joint or on a parent and a child joint *of the URDF's
    own tree*: locking a joint (a reduced model) merges links onto one joint, but must not stop
    checking a pair the full model checks. Without locked joints this is the model itself.
    """
    model = robot.model
    full = getattr(robot, "full_model", model)
    objs = gm.geometryObjects
    joints = []
    for i in range(n_robot):
        obj = objs[i]
        name = model.frames[obj.parentFrame].name
        joints.append(int(full.frames[full.getFrameId(name)].parentJoint) if full.existFrame(name) else obj.parentJoint)
    return joints, full.parents


def _disable_cached_gjk_guess(geometry_data: Any) -> None:
    """Start every GJK query from coal's default guess instead of the previous query's result.

    Pinocchio's ``GeometryData`` enables coal's cached GJK guess, which makes a check depend on
    the configurations checked before it: with the cache, deeply crossing capsules (two links
    in an X) were reported free after unrelated queries, while a fresh checker found the
    contact. ``enable_cached_gjk_guess`` is deprecated in coal 3 but is the flag Pinocchio sets.
    """
    import warnings

    import coal

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for request in geometry_data.collisionRequests:
            request.enable_cached_gjk_guess = False
            request.gjk_initial_guess = coal.GJKInitialGuess.DefaultGuess


# ---------------------------------------------------------------------------- planar fast path
def point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from points ``p`` to segments ``[a, b]`` (broadcasting, last axis = 2)."""
    ab = b - a
    denom = (ab * ab).sum(-1)
    t = (((p - a) * ab).sum(-1) / np.where(denom > 0, denom, 1.0)).clip(0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.sqrt(((p - closest) ** 2).sum(-1))


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segment_segment_distance(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Distance between segments ``[a, b]`` and ``[c, d]`` in the plane (broadcasting).

    Zero when they cross (proper orientation test); otherwise the smallest of the four
    endpoint-to-segment distances, which is exact for two non-crossing segments. For ``P`` pairs
    (four ``(P, 2)`` arrays, a broad phase's candidates) the four orientations and the four
    endpoint distances are each evaluated in one batch: the same arithmetic element by element.
    """
    if a.ndim == 2 and a.shape == b.shape == c.shape == d.shape:
        p = len(a)
        ba, dc = b - a, d - c
        orient = _cross(np.concatenate((ba, ba, dc, dc)), np.concatenate((c - a, d - a, a - c, b - c))).reshape(4, p)
        crossing = (orient[0] * orient[1] < 0) & (orient[2] * orient[3] < 0)
        four = point_segment_distance(
            np.concatenate((a, b, c, d)), np.concatenate((c, c, a, a)), np.concatenate((d, d, b, b))
        )
        return np.where(crossing, 0.0, np.minimum.reduce(four.reshape(4, p), axis=0))
    d1 = _cross(b - a, c - a)
    d2 = _cross(b - a, d - a)
    d3 = _cross(d - c, a - c)
    d4 = _cross(d - c, b - c)
    crossing = (d1 * d2 < 0) & (d3 * d4 < 0)
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    return np.where(crossing, 0.0, dist)


def _to_local(p: FloatArray, centre: FloatArray, c: FloatArray, s: FloatArray) -> FloatArray:
    """Points ``p - centre`` rotated by ``-yaw`` (``c, s``: its cosine and sine), last axis 2."""
    d = p - centre  # (..., 2), the shape of the result (c and s broadcast over its leading axes)
    out = np.empty(d.shape)
    d0, d1 = d[..., 0], d[..., 1]
    out[..., 0] = c * d0 + s * d1
    out[..., 1] = -s * d0 + c * d1
    return out


def segment_rect_distance(a: FloatArray, b: FloatArray, rects: FloatArray) -> FloatArray:
    """Distance from segments ``a, b`` ``(N, 2)`` to rectangles ``(M, 5)`` = (u, w, hu, hw, yaw).

    Returns ``(N, M)``; zero when a segment enters a rectangle. Computed in each rectangle's
    frame: a slab (Liang-Barsky) test for intersection, otherwise the minimum of the segment
    endpoints' distances to the box and the box corners' distances to the segment (exact for a
    segment and a convex polygon that do not intersect).
    """
    centre = rects[None, :, :2]
    c, s = np.cos(rects[:, 4]), np.sin(rects[:, 4])
    return _segment_box_distance(
        _to_local(a[:, None, :], centre, c, s), _to_local(b[:, None, :], centre, c, s), rects[None, :, 2:4]
    )


def segment_rect_pair_distance(
    a: FloatArray, b: FloatArray, rects: FloatArray, cos: FloatArray | None = None, sin: FloatArray | None = None
) -> FloatArray:
    """Distance from each segment ``a[i], b[i]`` ``(P, 2)`` to its own rectangle ``rects[i]`` ``(P, 5)``.

    The same computation as :func:`segment_rect_distance`, element by element (``(P,)``), for
    the few (link, rectangle) pairs a broad phase keeps; ``cos``, ``sin``: the rectangles' yaw
    cosines and sines when the caller has them (the same values it would compute).
    """
    c = np.cos(rects[:, 4]) if cos is None else cos
    s = np.sin(rects[:, 4]) if sin is None else sin
    centre = rects[:, :2]
    return _segment_box_distance(_to_local(a, centre, c, s), _to_local(b, centre, c, s), rects[:, 2:4])


def _segment_box_distance(la: FloatArray, lb: FloatArray, half: FloatArray) -> FloatArray:
    """Distance from segments ``[la, lb]`` to the boxes ``|x| <= half`` in the boxes' frames (broadcasting, last axis 2).

    Intersection: the parametric clip of ``a + t (b - a)`` against ``|x| <= hu`` and ``|y| <= hw``
    (both axes in one evaluation: ``t0 = max(0, lo_u, lo_w) <= t1 = min(1, hi_u, hi_w)``); otherwise
    the least of the endpoints' distances to the box and the corners' distances to the segment (the
    two endpoints and the four corners each in one evaluation; minima are exact, so the order of the
    comparisons changes no value).
    """
    d = lb - la
    if half.shape != la.shape:
        half = np.broadcast_to(half, la.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        ta = (-half - la) * inv
        tb = (half - la) * inv
    moving = d != 0
    inside = np.abs(la) <= half
    lo = np.where(moving, np.minimum(ta, tb), np.where(inside, -np.inf, np.inf))
    hi = np.where(moving, np.maximum(ta, tb), np.where(inside, np.inf, -np.inf))
    t0 = np.maximum(np.maximum(0.0, lo[..., 0]), lo[..., 1])
    t1 = np.minimum(np.minimum(1.0, hi[..., 0]), hi[..., 1])
    hit = t0 <= t1
    q = np.maximum(np.abs(np.array((la, lb))) - half, 0.0)
    ends = np.sqrt((q * q).sum(-1))
    # the four corners' distances to the segments in one evaluation (the same arithmetic element by element)
    corners = _CORNER_SIGNS.reshape((4,) + (1,) * (la.ndim - 1) + (2,)) * half
    dist = np.minimum(np.minimum(ends[0], ends[1]), np.minimum.reduce(point_segment_distance(corners, la, lb), axis=0))
    return np.where(hit, 0.0, dist)


_CORNER_SIGNS = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=float)


class PlanarChainChecker:
    """Vectorised capsule-chain collision checking in the plane.

    Each check is a conservative broad phase followed by the exact narrow phase on the few
    survivors, all in numpy over the whole chain (no per-link Python loop):

    * obstacles: a link (length ``l``, radius ``r``) can touch an obstacle only if one of its
      end points lies within ``r + l/2`` of it (every point of a segment is within ``l/2`` of
      its nearer end), so the joint points are tested against each disc's circle and each
      rectangle's box inflated by ``r + l_max/2`` (``O(N M)`` cheap comparisons), and the exact
      capsule distance is computed for the flagged links only;
    * self collision: a uniform grid over the link midpoints with cell size
      ``D = l_max + 2 r`` (two capsules can touch only if their midpoints are within
      ``l_i/2 + l_j/2 + 2r <= D``), pairs from each cell and half of its neighbours found by
      ``searchsorted`` on the sorted cell keys (``O(N log N)``, no ``O(N^2)`` pair loop; chains of
      at most :attr:`BRUTE_FORCE_LINKS` links compare the midpoints of every pair at once instead, one
      ``N x N`` evaluation, which is cheaper there: the same pairs in the same order, whose contacts
      the grid never misses), then the exact segment-segment distance on the candidate pairs.

    Args:
        chain: The chain's closed-form kinematics.
        radius: Capsule radius of every link [m].
        world: The obstacles; only planar kinds (``circle``, ``rect``) are allowed.
        self_collision: Check links at least two apart against each other.
    """

    #: up to this many links the self-collision broad phase takes every pair instead of the grid
    BRUTE_FORCE_LINKS = 128
    #: neighbour cells visited from each cell (with the cell itself: every adjacent pair once)
    _HALF_NEIGHBOURS = ((1, 0), (-1, 1), (0, 1), (1, 1))

    def __init__(self, chain: PlanarChain, radius: float, world: World, self_collision: bool = False) -> None:
        from ompl_taskspace.core.exceptions import InvalidValueError

        if not world.all_planar:
            kinds = sorted({o.kind for o in world.obstacles if not o.planar})
            raise InvalidValueError("obstacles", kinds, "planar obstacles (circle, rect) for the planar checker")
        self.chain = chain
        self.radius = float(radius)
        self.circles = world.circles
        self.rects = world.rects
        self.self_collision = self_collision
        lmax = float(chain.lengths.max())
        self.cell = lmax + 2 * self.radius  # midpoint grid cell = largest midpoint distance of touching links
        # broad-phase margins (slightly inflated so that rounding never drops a contact)
        margin = (self.radius + 0.5 * lmax) * (1 + 1e-9) + 1e-12
        self._circle_centres = np.ascontiguousarray(self.circles[:, :2])
        self._circle_reach2 = (self.circles[:, 2] + margin) ** 2
        self._rect_centres = np.ascontiguousarray(self.rects[:, :2])
        self._rect_cos = np.cos(self.rects[:, 4])
        self._rect_sin = np.sin(self.rects[:, 4])
        self._rect_reach = self.rects[:, 2:4] + margin
        n = chain.n_links
        # short chains: every pair (i, j >= i + 2) is cheaper than building the grid
        self._pair_mask = np.triu(np.ones((n, n), dtype=bool), k=2) if n <= self.BRUTE_FORCE_LINKS else None
        self.checks = 0

    def is_free(self, q: FloatArray) -> bool:
        self.checks += 1
        return self.first_contact(self.chain.points(np.asarray(q, dtype=float)[: self.chain.n_links])) is None

    def first_contact(self, pts: FloatArray) -> str | None:
        """What the chain with joint points ``pts`` ``(N + 1, 2)`` touches, or None."""
        a, b = pts[:-1], pts[1:]
        r = self.radius
        if len(self.circles):
            d = pts[:, None, :] - self._circle_centres[None, :, :]
            near = (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) <= self._circle_reach2
            seg = near[:-1] | near[1:]
            if seg.any():
                k, j = np.nonzero(seg)  # row-major: lowest link first, as a full (N, M) scan
                dist = point_segment_distance(self._circle_centres[j], a[k], b[k])
                hit = np.flatnonzero(dist <= self.circles[j, 2] + r)
                if hit.size:
                    return f"link{k[hit[0]]} and circle {j[hit[0]]}"
        if len(self.rects):
            d = pts[:, None, :] - self._rect_centres[None, :, :]
            c, s = self._rect_cos, self._rect_sin
            lu = c * d[..., 0] + s * d[..., 1]
            lw = c * d[..., 1] - s * d[..., 0]
            near = (np.abs(lu) <= self._rect_reach[:, 0]) & (np.abs(lw) <= self._rect_reach[:, 1])
            seg = near[:-1] | near[1:]
            if seg.any():
                k, j = np.nonzero(seg)  # row-major: lowest link first, then lowest rectangle
                dist = segment_rect_pair_distance(a[k], b[k], self.rects[j], c[j], s[j])
                hit = np.flatnonzero(dist <= r)
                if hit.size:
                    return f"link{k[hit[0]]} and rect {j[hit[0]]}"
        if self.self_collision and len(a) > 2:
            pair = self._self_contact(a, b)
            if pair is not None:
                return f"link{pair[0]} and link{pair[1]}"
        return None

    def candidate_pairs(self, a: FloatArray, b: FloatArray) -> NDArray[np.intp]:
        """Link pairs ``(i, j)``, ``j >= i + 2``, whose midpoints are within ``l_max + 2 r`` (grid broad phase)."""
        n = len(a)
        mid = 0.5 * (a + b)
        size = self.cell * (1 + 1e-9) + 1e-12
        if self._pair_mask is not None and n == self.chain.n_links:
            # every pair j >= i + 2 at once, in row-major order (sorted as the grid's pairs are); the grid
            # below keeps only pairs in adjacent cells, which holds every pair closer than the cell size
            mu, mw = mid[:, 0], mid[:, 1]
            du = mu[:, None] - mu[None, :]
            dw = mw[:, None] - mw[None, :]
            close = (du * du + dw * dw) <= size * size
            close &= self._pair_mask
            return np.stack(np.nonzero(close), axis=1)
        cells = np.floor(mid / size).astype(np.int64)
        cells -= cells.min(axis=0)
        width = int(cells[:, 1].max()) + 2
        key = cells[:, 0] * width + cells[:, 1]
        order = np.argsort(key, kind="stable")
        sorted_key = key[order]
        rank = np.arange(n)
        firsts, seconds = [], []
        for dx, dy in ((0, 0), *self._HALF_NEIGHBOURS):
            target = sorted_key + (dx * width + dy)  # sorted, so the searches are fast merges
            lo = np.searchsorted(sorted_key, target, "left")
            hi = np.searchsorted(sorted_key, target, "right")
            if dx == 0 and dy == 0:
                lo = rank + 1  # same cell: only later members, each pair once
            counts = np.maximum(hi - lo, 0)
            total = int(counts.sum())
            if total == 0:
                continue
            rep = np.repeat(rank, counts)
            within = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
            first = order[rep]
            partner = order[np.repeat(lo, counts) + within]
            keep = np.abs(partner - first) >= 2
            firsts.append(first[keep])
            seconds.append(partner[keep])
        if not firsts:
            return np.zeros((0, 2), dtype=np.intp)
        i = np.concatenate(firsts)
        j = np.concatenate(seconds)
        dm = mid[i] - mid[j]
        close = (dm[:, 0] * dm[:, 0] + dm[:, 1] * dm[:, 1]) <= size * size
        i, j = i[close], j[close]
        out = np.empty((len(i), 2), dtype=np.intp)
        np.minimum(i, j, out=out[:, 0])
        np.maximum(i, j, out=out[:, 1])
        return out[np.argsort(out[:, 0] * n + out[:, 1], kind="stable")]

    def _self_contact(self, a: FloatArray, b: FloatArray) -> tuple[int, int] | None:
        pairs = self.candidate_pairs(a, b)
        if len(pairs) == 0:
            return None
        i, j = pairs[:, 0], pairs[:, 1]
        dist = segment_segment_distance(a[i], b[i], a[j], b[j])
        hit = np.flatnonzero(dist <= 2 * self.radius)
        if hit.size:
            return int(i[hit[0]]), int(j[hit[0]])
        return None


#: with self collision, ``make_checker("auto")`` prefers the planar checker above this many links
AUTO_PLANAR_SELF_LINKS = 16


def make_checker(robot: Robot, world: World, self_collision: bool = False, prefer: str = "auto") -> Any:
    """The right checker for a robot and world.

    ``prefer = "auto"``: the vectorised planar checker for planar chains with planar
    obstacles when Pinocchio data would be large (more than 50 links) or impossible, or with
    self collision beyond :data:`AUTO_PLANAR_SELF_LINKS` links (coal's pair list grows as N^2:
    at 50 links one coal check with self collision took about 1.6 ms against 0.3 ms planar,
    at 10 links 24 us against 85 us); coal otherwise; ``"coal"`` or ``"planar"`` force one.
    """
    from ompl_taskspace.core.exceptions import InvalidValueError

    if prefer not in ("auto", "coal", "planar"):
        raise InvalidValueError("collision_checker", prefer, "'auto', 'coal' or 'planar'")
    planar_ok = robot.chain is not None and world.all_planar and world.plane == robot.chain.plane
    long_chain = robot.n_dofs > 50 or (self_collision and robot.n_dofs > AUTO_PLANAR_SELF_LINKS)
    if prefer == "planar" or (prefer == "auto" and planar_ok and long_chain):
        if robot.chain is None:
            raise InvalidValueError("collision_checker", prefer, "a planar chain robot for the planar checker")
        return PlanarChainChecker(robot.chain, robot.link_radius, world, self_collision)
    if not world.obstacles and not self_collision:
        return NoCollision()
    return CoalCollisionChecker(robot, world, self_collision)
