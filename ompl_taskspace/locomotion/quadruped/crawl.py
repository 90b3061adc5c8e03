"""A statically stable crawl gait over flat or rough terrain, executed with the whole-body controller.

One gait cycle moves the legs one at a time in the crawl order (a hind leg, then the front leg
on the same side, then the other hind and front legs). Each step has two phases:

1. **COM shift** (four feet in stance): the COM moves, with a minimum-jerk profile, into the
   triangle of the three feet that will stay, by the least motion that leaves it
   ``stability_margin`` inside (towards the incentre, the point farthest from the edges); its
   height follows the terrain (mean foothold height plus the nominal COM height), kept within
   reach of every foot it stands on during the step, the swing foot's old foothold included
   (:func:`com_goal_height`), and the body orientation reference follows the plane fitted
   through the four footholds.
2. **Swing** (three feet in stance, COM held): the free foot rises to ``clearance`` above the
   highest terrain under its path, moves over, and comes down on its new foothold; vertical
   and horizontal parts are minimum-jerk pieces, so the foot's acceleration is continuous.

Footholds are chosen by a simple terrain cost over a grid of candidates around the nominal
foothold (the previous one advanced by one stride):
``cost = w_edge max(0, d_safe - d_edge) / d_safe + w_pit (h_around - h) / h_max + w_height |h - h_ref| / h_max + w_dist |p - p_nom| / r``
(``d_edge``: distance to the nearest block edge; ``h_around``: highest terrain within
``pit_radius``, so a foot in a pit, whose shank would lean on the walls, is penalised;
``h_ref``: mean height of the other feet), so feet land on block interiors, not in pits, on
blocks of similar height, near their nominal place. A candidate is taken only if the body pose
it sets (the COM height and orientation of the step) keeps every leg within reach, away from its
stretched singular configuration (:func:`leg_singular_values`) and clear of the terrain, both at
the end of the COM shift (the swing leg still on its old foothold) and at the touchdown, and
its own leg also with the body half a stride and a stride further; if no candidate nearby passes,
the cheapest one that passes without the clearance (reach is a hard limit, the clearance margin
is not).

Execution: the acceleration-level :class:`~ompl_taskspace.controllers.quadruped.QuadrupedController`
(default: the thesis's single-leg null-space strategy) integrated with semi-implicit Euler.
Every sample records the ZMP (:mod:`ompl_taskspace.locomotion.quadruped.zmp`, on the plane of the stance feet's
contact points), the support polygon and the margin; every ``collision_every`` samples the
robot's coal geometry is checked against the terrain's coal boxes (:class:`TerrainChecker`; the
contacts of feet in stance, which touch the ground by design, are left out; a swing foot's
count in the middle 70 % of its swing). :func:`write_crawl_rrd` writes a 3D Rerun replay.
:meth:`CrawlOptions.for_robot` scales the gait from LittleDog to another robot.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ompl_taskspace.controllers.quadruped import QuadrupedController, QuadrupedControllerOptions, TaskTargets
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.zmp import compute_zmp, polygon_margin, support_polygon
from ompl_taskspace.robots.littledog import LEG_LENGTH

FloatArray = NDArray[np.float64]

#: LittleDog's leg length and standing COM height in the crawl posture [m], the reference of
#: :meth:`CrawlOptions.for_robot` (the defaults were set on LittleDog).
LITTLEDOG_LEG_LENGTH = LEG_LENGTH
LITTLEDOG_COM_HEIGHT = 0.1156


@dataclass(frozen=True)
class CrawlOptions:
    """Parameters of the crawl gait (lengths [m], times [s]).

    Attributes:
        cycles: Gait cycles (each moves all four legs once).
        stride: Foot advance per cycle.
        shift_time: Duration of each COM shift.
        swing_time: Duration of each swing.
        clearance: Swing-foot height above the highest terrain under its path.
        dt: Control and integration step.
        order: Leg order by foot index (0..3 in the controller's foot order).
        search_radius: Half-width of the square of foothold candidates.
        search_grid: Candidates per side of that square.
        edge_safe: Distance from a block edge below which a foothold is penalised.
        pit_radius: Radius of the neighbourhood of the pit term.
        w_edge, w_pit, w_height, w_dist: Foothold cost weights.
        stability_margin: Distance the COM is moved inside the next support triangle before a
            swing (the least COM motion that gives this margin).
        min_com_height: Lowest COM height above the highest foothold (clearance of the thighs over
            high ground); otherwise the COM is the start's height above the footholds' mean.
        max_com_height: Highest COM height above the lowest foothold the robot stands on during
            the step, the swing leg's old one included (every leg within reach).
        min_leg_singular_value: Smallest singular value a planned leg Jacobian may have [m/rad]
            (keeps legs away from full stretch, where the IK branch can flip).
        tilt: Fraction of the footholds' plane's roll and pitch the body reference follows
            (0: level body; 1: parallel to the footholds; LittleDog's hind knees point forward, so
            pitching the nose up folds the hind legs into the ground ahead of them).
        planning_margin: Clearance a foothold's leg must keep from the terrain when planned [m].
        collision_every: Check collisions every this many samples.
        strategy: Redundancy-resolution strategy of the controller.
        foot_zone: Radius around a foot frame whose terrain contacts are the foot's own [m]
            (:class:`TerrainChecker`; twice LittleDog's foot radius).
        terrain_collision: The terrain's coal representation, ``"boxes"`` (any geometry) or
            ``"heightfield"`` (primitive geometry only).

    The defaults are LittleDog's (leg length 0.187 m); :meth:`for_robot` scales them to another robot.
    """

    cycles: int = 2
    stride: float = 0.06
    shift_time: float = 0.8
    swing_time: float = 0.8
    clearance: float = 0.025
    dt: float = 0.004
    order: tuple[int, ...] = (3, 1, 2, 0)
    search_radius: float = 0.04
    search_grid: int = 7
    edge_safe: float = 0.02
    pit_radius: float = 0.045
    w_edge: float = 2.0
    w_pit: float = 3.0
    w_height: float = 1.0
    w_dist: float = 0.5
    stability_margin: float = 0.025
    min_com_height: float = 0.09
    max_com_height: float = 0.14
    min_leg_singular_value: float = 0.03
    tilt: float = 0.0
    planning_margin: float = 0.005
    collision_every: int = 5
    strategy: str = "single_leg"
    foot_zone: float = 0.0206
    terrain_collision: str = "boxes"

    def __post_init__(self) -> None:
        for key in ("stride", "shift_time", "swing_time", "clearance", "dt", "search_radius", "edge_safe"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise InvalidValueError(key, value, "a positive number")
        for key in ("cycles", "search_grid", "collision_every"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise InvalidValueError(key, value, "a positive integer")
        for key in (
            "pit_radius",
            "w_edge",
            "w_pit",
            "w_height",
            "w_dist",
            "stability_margin",
            "min_com_height",
            "min_leg_singular_value",
            "planning_margin",
            "foot_zone",
        ):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidValueError(key, value, "a finite number >= 0")
        if not (np.isfinite(self.max_com_height) and self.max_com_height > self.min_com_height):
            raise InvalidValueError(
                "max_com_height", self.max_com_height, f"a height above min_com_height ({self.min_com_height:g} m)"
            )
        if not (np.isfinite(self.tilt) and 0.0 <= self.tilt <= 1.0):
            raise InvalidValueError("tilt", self.tilt, "a fraction in [0, 1]")
        if sorted(self.order) != [0, 1, 2, 3]:
            raise InvalidValueError("order", self.order, "a permutation of the foot indices 0..3")
        if self.terrain_collision not in ("boxes", "heightfield"):
            raise UnknownNameError("terrain_collision", self.terrain_collision, ("boxes", "heightfield"))

    @classmethod
    def for_robot(cls, leg_length: float, com_height: float, **overrides: Any) -> CrawlOptions:
        """The defaults scaled from LittleDog to a robot of leg length ``L`` and standing COM height ``h0``.

        Geometric similarity with ``s = L / 0.187 m`` (LittleDog's leg): every length (stride,
        clearance, foothold search and cost radii, stability and planning margins, the foot
        zone, the smallest leg singular value [m/rad]) is multiplied by ``s``; every time
        (shift, swing, control step) by ``sqrt(s)`` (Froude similarity: the same motion relative
        to gravity, the same number of control steps per phase). The COM height bounds keep
        LittleDog's distances from its standing COM height (0.1156 m) scaled by ``s``:
        ``min_com_height = h0 - s (0.1156 - 0.09)``, ``max_com_height = h0 + s (0.14 - 0.1156)``.

        Args:
            leg_length: ``L`` [m] (hip-knee plus knee-foot plus the foot radius).
            com_height: ``h0``, the standing COM height above the ground [m].
            overrides: Fields set after scaling (e.g. ``cycles``).
        """
        if not (np.isfinite(leg_length) and leg_length > 0 and np.isfinite(com_height) and com_height > 0):
            raise InvalidValueError("leg_length/com_height", (leg_length, com_height), "positive lengths [m]")
        d = cls()
        sc = leg_length / LITTLEDOG_LEG_LENGTH
        st = math.sqrt(sc)
        lengths = (
            "stride",
            "clearance",
            "search_radius",
            "edge_safe",
            "pit_radius",
            "stability_margin",
            "min_leg_singular_value",
            "planning_margin",
            "foot_zone",
        )
        values: dict[str, Any] = {k: getattr(d, k) * sc for k in lengths}
        values.update({k: getattr(d, k) * st for k in ("shift_time", "swing_time", "dt")})
        values["min_com_height"] = com_height - sc * (LITTLEDOG_COM_HEIGHT - d.min_com_height)
        values["max_com_height"] = com_height + sc * (d.max_com_height - LITTLEDOG_COM_HEIGHT)
        values.update(overrides)
        return cls(**values)


@dataclass
class CrawlResult:
    """What a crawl execution produced (one row per control sample).

    Attributes:
        times: [s]; q: configurations ``(n, nq)``; com: ``(n, 3)``; zmp: ``(n, 2)``; margin: ``(n,)`` [m];
        stance: stance foot indices per sample; polygons: support polygon per sample;
        footholds: every foothold used, ``(k, 3)``; phases: ``(start_time, name)`` of each phase;
        collisions: number of checked samples with a robot-terrain contact; checks: samples checked;
        min_swing_clearance: lowest swing-foot height above the terrain in mid-swing [m];
        max_tracking_error: largest COM or swing-foot tracking error [m];
        failure: why the crawl stopped early (empty when it ran to the end);
        collision_seconds, collision_calls: time spent in and calls of the terrain checker
        (foothold planning included).
    """

    times: FloatArray
    q: FloatArray
    com: FloatArray
    zmp: FloatArray
    margin: FloatArray
    stance: list[tuple[int, ...]]
    polygons: list[FloatArray]
    footholds: FloatArray
    phases: list[tuple[float, str]] = field(default_factory=list)
    collisions: int = 0
    checks: int = 0
    min_swing_clearance: float = math.inf
    max_tracking_error: float = 0.0
    failure: str = ""
    collision_seconds: float = 0.0
    collision_calls: int = 0


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk profile ``p(s) = 10 s^3 - 15 s^4 + 6 s^5`` and its first two derivatives in s."""
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4, 60 * s - 180 * s**2 + 120 * s**3


def _piece(t: float, t0: float, t1: float) -> tuple[float, float, float]:
    """Minimum-jerk blend from 0 to 1 over ``[t0, t1]`` with its time derivatives."""
    T = t1 - t0
    p, dp, ddp = _min_jerk((t - t0) / T)
    inside = t0 < t < t1
    return p, dp / T if inside else 0.0, ddp / T**2 if inside else 0.0


def swing_point(t: float, T: float, start: FloatArray, end: FloatArray, apex: float) -> tuple[FloatArray, ...]:
    """Swing-foot position, velocity and acceleration at time ``t`` of a swing of duration ``T``.

    Up from ``start`` to height ``apex`` over ``[0, 0.3 T]``, across over ``[0.25 T, 0.75 T]``,
    down to ``end`` over ``[0.7 T, T]`` (nearly vertical lift-off and touch-down, so that the
    shank does not sweep over the edge of a block it steps onto).
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    ph, dph, ddph = _piece(t, 0.25 * T, 0.75 * T)
    pu, dpu, ddpu = _piece(t, 0.0, 0.3 * T)
    pd, dpd, ddpd = _piece(t, 0.7 * T, T)
    pos = start + ph * (end - start)
    vel = dph * (end - start)
    acc = ddph * (end - start)
    z_up, z_down = apex - start[2], apex - end[2]
    pos[2] = start[2] + pu * z_up - pd * z_down
    vel[2] = dpu * z_up - dpd * z_down
    acc[2] = ddpu * z_up - ddpd * z_down
    return pos, vel, acc


def incenter(triangle: FloatArray) -> FloatArray:
    """Incentre of a triangle ``(3, 2+)`` in xy: the point farthest from its edges."""
    P = np.asarray(triangle, dtype=float)[:, :2]
    a = np.linalg.norm(P[1] - P[2])
    b = np.linalg.norm(P[0] - P[2])
    c = np.linalg.norm(P[0] - P[1])
    return (a * P[0] + b * P[1] + c * P[2]) / (a + b + c)


def shift_target(triangle: FloatArray, current: FloatArray, margin: float) -> FloatArray:
    """Where to shift the COM before a swing: the point nearest ``current`` on the segment from
    ``current`` to the triangle's incentre whose margin in the triangle is at least ``margin``
    (the incentre itself if the triangle is too small for that margin)."""
    poly = support_polygon(np.asarray(triangle)[:, :2])
    center = incenter(triangle)
    start = np.asarray(current, dtype=float)[:2]
    need = min(margin, polygon_margin(poly, center))
    if polygon_margin(poly, start) >= need:
        return start
    lo, hi = 0.0, 1.0  # fraction of the way to the incentre
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if polygon_margin(poly, start + mid * (center - start)) >= need:
            hi = mid
        else:
            lo = mid
    return start + hi * (center - start)


def fit_rotation(footholds: FloatArray, tilt: float = 1.0) -> FloatArray:
    """Body orientation (yaw 0) with ``tilt`` times the roll and pitch of the least-squares plane through the footholds."""
    P = np.asarray(footholds, dtype=float)
    A = np.c_[P[:, 0], P[:, 1], np.ones(len(P))]
    gx, gy, _ = np.linalg.lstsq(A, P[:, 2], rcond=None)[0]
    pitch = -math.atan(gx)
    roll = math.atan(gy * math.cos(pitch))
    return pin.rpy.rpyToMatrix(tilt * roll, tilt * pitch, 0.0)


def choose_foothold(
    terrain: BlockTerrain,
    nominal: FloatArray,
    reference_height: float,
    options: CrawlOptions,
    foot_radius: float,
    feasible: Callable[[FloatArray], bool] | Sequence[Callable[[FloatArray], bool]] | None = None,
) -> tuple[FloatArray, float]:
    """The lowest-cost foothold near ``nominal`` (xy), see the module docstring.

    Args:
        terrain: The terrain.
        nominal: Nominal foothold ``(x, y)``.
        reference_height: Terrain height the cost prefers (the other feet's mean) [m].
        options: Cost weights and the candidate grid.
        foot_radius: Height of the foot frame above the contact point [m].
        feasible: Optional test of a candidate (e.g. reachable and collision-free), or tests from
            the strictest to the weakest (e.g. the same without the clearance): the cheapest
            candidate passing the first test that any candidate passes; the cheapest of all if
            every candidate fails every test.

    Returns:
        ``(foothold, cost)``: the foot-frame position (on the terrain plus ``foot_radius``) and its cost.
    """
    o = options
    offsets = np.linspace(-o.search_radius, o.search_radius, o.search_grid) if o.search_grid > 1 else np.zeros(1)
    h_max = max(float(terrain.heights.max()), 1e-3)
    angles = np.linspace(0.0, 2 * math.pi, 16, endpoint=False)
    ring = np.concatenate([r * np.c_[np.cos(angles), np.sin(angles)] for r in (o.pit_radius / 2, o.pit_radius)], axis=0)
    candidates: list[tuple[float, FloatArray]] = []
    for dx in offsets:
        for dy in offsets:
            x, y = float(nominal[0] + dx), float(nominal[1] + dy)
            h = float(terrain.height(x, y))
            d_edge = terrain.edge_distance(x, y)
            h_around = float(terrain.height(x + ring[:, 0], y + ring[:, 1]).max())
            cost = (
                o.w_edge * max(0.0, o.edge_safe - d_edge) / o.edge_safe
                + o.w_pit * max(0.0, h_around - h) / h_max
                + o.w_height * abs(h - reference_height) / h_max
                + o.w_dist * math.hypot(dx, dy) / o.search_radius
            )
            candidates.append((cost, np.array([x, y, h + foot_radius])))
    candidates.sort(key=lambda c: c[0])
    tests = [] if feasible is None else [feasible] if callable(feasible) else list(feasible)
    for test in tests:
        for cost, p in candidates:
            if test(p):
                return p, cost
    return candidates[0][1], candidates[0][0]


def _foot_jacobian(ctl: QuadrupedController, q: FloatArray, leg: int) -> FloatArray:
    """Linear foot Jacobian (world axes) of one leg, ``(3, nv)``."""
    model, data = ctl.model, ctl.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return pin.getFrameJacobian(model, data, ctl.legs[leg].frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]


def leg_singular_values(ctl: QuadrupedController, q: FloatArray) -> FloatArray:
    """Smallest singular value of each leg's foot Jacobian (its own joints' columns) at ``q`` [m/rad], ``(4,)``.

    Near zero when a leg is fully stretched (knee straight): there the leg cannot push its foot
    further and its IK solution can flip branch.
    """
    return np.array(
        [np.linalg.svd(_foot_jacobian(ctl, q, k)[:, leg.v_idx], compute_uv=False)[-1] for k, leg in enumerate(ctl.legs)]
    )


def com_goal_height(
    standing: FloatArray, future: FloatArray, nominal_height: float, options: CrawlOptions, foot_radius: float = 0.0
) -> float:
    """COM height for one step (shift, then swing with the COM held).

    ``nominal_height`` above the mean of the ``future`` contacts (after the touchdown), at least
    ``options.min_com_height`` above the highest of them, and at most ``options.max_com_height``
    above the lowest contact the robot stands on from the start of the shift to the touchdown:
    the ``standing`` footholds (which still include the swing leg's old one, under the body
    during the whole shift) and the ``future`` ones. The upper bound wins if they conflict.

    Args:
        standing: Foot-frame positions before the step ``(4, 3)``.
        future: Foot-frame positions after it ``(4, 3)``.
        nominal_height: Preferred COM height above the footholds' mean contact height [m].
        options: ``min_com_height`` and ``max_com_height``.
        foot_radius: Height of the foot frame above its contact point [m].
    """
    contacts_z = np.asarray(future, dtype=float)[:, 2] - foot_radius
    lowest = min(float(contacts_z.min()), float(np.asarray(standing, dtype=float)[:, 2].min()) - foot_radius)
    z = max(float(contacts_z.mean()) + nominal_height, float(contacts_z.max()) + options.min_com_height)
    return min(z, lowest + options.max_com_height)


class TerrainChecker:
    """The robot's coal geometry against the terrain, with the feet's own contacts left out.

    The terrain is the boxes of :meth:`BlockTerrain.coal_boxes` (any geometry, meshes included)
    or, with ``representation="heightfield"``, the height field of :meth:`BlockTerrain.coal_object`
    (primitives only: coal does not collide meshes with height fields). Broad phase: each robot
    geometry's world AABB (its local AABB turned by the placement, ``|R| h``) against the boxes'
    bounds (numpy); narrow phase: ``coal.collide`` on the overlapping pairs.

    A foot touches the ground by design: on the link that carries a foot frame (its parent
    joint), a contact within ``foot_zone`` of that foot frame is the foot's and does not count,
    unless that foot is the one being checked in mid-swing. Every other contact counts. (With the
    height field, coal 3.0 gives contact points in the height field's frame, turned into world
    axes here, and some of them far from both geometries, up to 0.2 m on LittleDog: the foot
    filter is reliable on the boxes only, the default.) Any
    error coal raises is re-raised as an :class:`~ompl_taskspace.core.exceptions.OmplTaskspaceError`
    naming the geometry pair.

    Args:
        robot: The robot (``.collision_model``).
        controller: Its controller (the model and the foot frames).
        terrain: The terrain.
        foot_zone: Radius around a foot frame whose contacts are the foot's [m].
        representation: ``"boxes"`` or ``"heightfield"``.
    """

    MAX_CONTACTS = 64

    def __init__(
        self,
        robot: Any,
        controller: QuadrupedController,
        terrain: BlockTerrain,
        foot_zone: float,
        representation: str = "boxes",
    ) -> None:
        import coal

        if representation not in ("boxes", "heightfield"):
            raise UnknownNameError("terrain representation", representation, ("boxes", "heightfield"))
        self.coal = coal
        self.model = controller.model
        self.gmodel = robot.collision_model
        self.gdata = pin.GeometryData(self.gmodel)
        self.data = self.model.createData()
        self.foot_zone = float(foot_zone)
        self.representation = representation
        if representation == "boxes":
            objects, self.lower, self.upper = terrain.coal_boxes()
        else:
            hf, T = terrain.coal_object()
            objects = [(hf, T)]
            x0, x1, y0, y1 = terrain.extent
            m = terrain.margin
            self.lower = np.array([[x0 - m, y0 - m, -0.05]])
            self.upper = np.array([[x1 + m, y1 + m, float(terrain.heights.max())]])
        self.objects = objects
        self.leg_of_joint: dict[int, list[int]] = {}
        for k, leg in enumerate(controller.legs):
            self.leg_of_joint.setdefault(int(self.model.frames[leg.frame_id].parentJoint), []).append(k)
        self.foot_ids = [leg.frame_id for leg in controller.legs]
        self.local_aabb = []
        for g in self.gmodel.geometryObjects:
            g.geometry.computeLocalAABB()
            box = g.geometry.aabb_local
            lo, hi = np.array(box.min_), np.array(box.max_)
            self.local_aabb.append(((lo + hi) / 2, (hi - lo) / 2))
        self.checks = 0
        self.seconds = 0.0

    def collides(self, q: FloatArray, swing_checked: int | None, margin: float = 0.0) -> bool:
        """Whether any geometry is within ``margin`` of the terrain (the feet's own contacts excluded).

        Args:
            q: Configuration.
            swing_checked: The foot (0..3) whose contacts all count (a foot in mid-swing), or None.
            margin: Security margin [m].
        """
        import time

        t0 = time.perf_counter()
        try:
            return self._collides(q, swing_checked, margin)
        finally:
            self.checks += 1
            self.seconds += time.perf_counter() - t0

    def _collides(self, q: FloatArray, swing_checked: int | None, margin: float) -> bool:
        coal = self.coal
        pin.framesForwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.gmodel, self.gdata)
        feet = [np.array(self.data.oMf[f].translation) for f in self.foot_ids]
        for gi, g in enumerate(self.gmodel.geometryObjects):
            M = self.gdata.oMg[gi]
            R, t = np.asarray(M.rotation), np.asarray(M.translation)
            c_loc, h_loc = self.local_aabb[gi]
            center = R @ c_loc + t
            half = np.abs(R) @ h_loc + margin
            near = np.flatnonzero(
                np.all(self.lower <= center + half, axis=1) & np.all(self.upper >= center - half, axis=1)
            )
            if not len(near):
                continue
            own = [k for k in self.leg_of_joint.get(int(g.parentJoint), []) if k != swing_checked]
            req = coal.CollisionRequest()
            req.security_margin = margin
            if own:
                req.num_max_contacts = self.MAX_CONTACTS
            T = coal.Transform3s(R, t)
            for i in near:
                obj, T_obj = self.objects[int(i)]
                res = coal.CollisionResult()
                try:
                    hit = coal.collide(g.geometry, T, obj, T_obj, req, res)
                except Exception as exc:  # coal raises bare exceptions; the pair must be named
                    raise OmplTaskspaceError(
                        f"coal cannot test the robot geometry '{g.name}' ({type(g.geometry).__name__}) against the "
                        f"terrain {self.representation} ({type(obj).__name__}): {exc}"
                    ) from None
                if not hit:
                    continue
                if not own:
                    return True
                for c in res.getContacts():
                    p = np.asarray(c.pos)
                    if self.representation == "heightfield":  # coal 3.0 gives these in the height field's frame
                        p = np.asarray(T_obj.getRotation()) @ p + np.asarray(T_obj.getTranslation())
                    if all(np.linalg.norm(p - feet[k]) > self.foot_zone for k in own):
                        return True
        return False


def execute_crawl(
    robot: Any,
    foot_frames: Sequence[str],
    terrain: BlockTerrain,
    q0: FloatArray,
    options: CrawlOptions | None = None,
    *,
    foot_radius: float = 0.0,
    joint_guess: dict[str, Sequence[float]] | None = None,
    controller_options: QuadrupedControllerOptions | None = None,
    stop_on_loss: bool = False,
) -> CrawlResult:
    """Plan footholds and execute a crawl with the whole-body controller.

    Args:
        robot: A floating-base robot (``.model``, ``.collision_model``).
        foot_frames: Its four foot frames (front-left, front-right, back-left, back-right order
            is assumed by the default leg ``order``).
        terrain: The terrain.
        q0: Start configuration, all four feet on the terrain.
        options: Gait parameters.
        foot_radius: Distance from the foot frame down to the contact point [m].
        joint_guess: Initial guesses for the leg IK per foot frame.
        controller_options: Controller gains (the strategy is taken from ``options``).
        stop_on_loss: When the controller loses track, return what was executed so far with
            :attr:`CrawlResult.failure` saying where, instead of raising.

    Raises:
        ControllerError: The controller lost track (COM or foot error above 2 cm times
            ``stride / 0.06 m``, the scale of the gait; a diverged state), unless ``stop_on_loss``.
        OmplTaskspaceError: coal cannot test a pair of geometries (the pair named).
    """
    o = options or CrawlOptions()
    copts = controller_options or QuadrupedControllerOptions()
    copts = QuadrupedControllerOptions(**{**copts.__dict__, "strategy": o.strategy})
    ctl = QuadrupedController(robot, foot_frames, copts, center=q0, joint_guess=joint_guess)
    checker = TerrainChecker(robot, ctl, terrain, o.foot_zone, o.terrain_collision)
    lost_at = 0.02 * o.stride / CrawlOptions.stride
    model = ctl.model
    zdata = model.createData()
    q = np.asarray(q0, dtype=float).copy()
    v = np.zeros(ctl.nv)
    ctl.set_contacts(q)
    feet = ctl.anchors.copy()
    com_height = float(ctl.com(q)[2] - (feet[:, 2].mean() - foot_radius))
    nominal_offsets = feet[:, :2] - ctl.com(q)[:2]
    rows: dict[str, list[Any]] = {k: [] for k in ("t", "q", "com", "zmp", "margin", "stance", "poly")}
    phases: list[tuple[float, str]] = []
    footholds = [f.copy() for f in feet]
    t = 0.0
    collisions = checks = 0
    min_clear = math.inf
    max_err = 0.0
    sample = 0
    body_x = float(ctl.com(q)[0])

    def run_phase(duration: float, name: str, target_fn: Any, swing_leg: int | None) -> None:
        nonlocal q, v, t, collisions, checks, min_clear, max_err, sample
        phases.append((t, name))
        n = max(1, int(round(duration / o.dt)))
        stance = ctl.stance
        poly = support_polygon(ctl.anchors[list(stance)])
        ground = float(ctl.anchors[list(stance), 2].mean() - foot_radius)
        for k in range(n):
            tau = k * o.dt
            targets = target_fn(tau)
            res = ctl.resolve_acceleration(q, v, targets)
            a = res.command
            z = compute_zmp(model, zdata, q, v, a, ground)
            rows["t"].append(t)
            rows["q"].append(q.copy())
            rows["com"].append(z.com)
            rows["zmp"].append(z.point)
            rows["margin"].append(polygon_margin(poly, z.point))
            rows["stance"].append(stance)
            rows["poly"].append(poly)
            err = float(np.linalg.norm(z.com - targets.com))
            if swing_leg is not None and targets.swing is not None:
                p_sw = ctl.foot_positions(q)[swing_leg]
                err = max(err, float(np.linalg.norm(p_sw - targets.swing)))
                if 0.15 * duration < tau < 0.85 * duration:
                    clear = p_sw[2] - foot_radius - float(terrain.height(p_sw[0], p_sw[1]))
                    min_clear = min(min_clear, clear)
            max_err = max(max_err, err)
            if err > lost_at:
                raise ControllerError(f"crawl: the controller lost track in phase '{name}' (error {err:.3f} m)")
            if sample % o.collision_every == 0:
                checks += 1
                mid = swing_leg if (swing_leg is not None and 0.15 * duration < tau < 0.85 * duration) else None
                if checker.collides(q, mid):
                    collisions += 1
            sample += 1
            v = v + a * o.dt
            q = pin.integrate(model, q, v * o.dt)
            t += o.dt

    def walk() -> None:
        nonlocal body_x
        for cycle in range(o.cycles):
            body_x += o.stride
            for leg in o.order:
                others = [i for i in range(4) if i != leg]
                # foothold for this leg: nominal place relative to the body after this cycle
                nominal = np.array([body_x + nominal_offsets[leg, 0], nominal_offsets[leg, 1]])
                h_ref = float(np.mean(feet[others, 2]) - foot_radius)
                c_now = ctl.com(q)
                shift_xy = np.r_[shift_target(feet[others], c_now, o.stability_margin) - c_now[:2], 0.0]

                def feasible(
                    p: FloatArray,
                    clear: bool = True,
                    leg: int = leg,
                    shift_xy: FloatArray = shift_xy,
                    c_now: FloatArray = c_now,
                ) -> bool:
                    # p sets the body pose of this step (its height and orientation), so every leg in
                    # it must be within reach, away from its singular (stretched) configurations, and
                    # collision-free: all four at the end of the COM shift, the swing leg still on its
                    # old foothold, and at the touchdown on p; then the leg on p with the body half a
                    # stride and a stride further (the foot stays there for a whole cycle); with
                    # clear=False the terrain clearance is not checked (the fallback when no foothold
                    # nearby has it: reach is a hard limit, the clearance margin is not)
                    targets = feet.copy()
                    targets[leg] = p
                    R = fit_rotation(targets, o.tilt)
                    dz = com_goal_height(feet, targets, com_height, o, foot_radius) - c_now[2]
                    poses = [(feet, 0.0, list(range(4))), (targets, 0.0, list(range(4)))]
                    poses += [(targets, ahead, [leg]) for ahead in (0.5 * o.stride, o.stride)]
                    for stand, ahead, legs in poses:
                        base = q[:3] + shift_xy + np.array([ahead, 0.0, dz])
                        q_try = ctl.leg_ik(base, R, stand, q)
                        if np.abs(ctl.foot_positions(q_try)[legs] - stand[legs]).max() > 1e-3:
                            return False
                        if leg_singular_values(ctl, q_try)[legs].min() < o.min_leg_singular_value:
                            return False
                        if clear and checker.collides(q_try, None, o.planning_margin):
                            return False
                    return True

                tests = (feasible, lambda p, feasible=feasible: feasible(p, clear=False))
                new_foot, _ = choose_foothold(terrain, nominal, h_ref, o, foot_radius, tests)
                # 1. COM shift on four feet to the incentre of the remaining triangle
                c_start = ctl.com(q)
                c_goal = np.empty(3)
                c_goal[:2] = shift_target(feet[others], c_start, o.stability_margin)
                future = feet.copy()
                future[leg] = new_foot
                c_goal[2] = com_goal_height(feet, future, com_height, o, foot_radius)
                R_ref = fit_rotation(future, o.tilt)
                ctl.set_contacts(q, [ctl.foot_frames[i] for i in range(4)], feet, reference_rotation=R_ref)

                def shift(tau: float, c_start: FloatArray = c_start, c_goal: FloatArray = c_goal) -> TaskTargets:
                    p, dp, ddp = _piece(tau, 0.0, o.shift_time)
                    d = c_goal - c_start
                    return TaskTargets(com=c_start + p * d, com_velocity=dp * d, com_acceleration=ddp * d)

                run_phase(o.shift_time, f"cycle {cycle} shift for {ctl.foot_frames[leg]}", shift, None)
                # 2. swing
                ctl.set_contacts(q, [ctl.foot_frames[i] for i in others], feet)
                start = feet[leg].copy()
                apex = max(terrain.max_height_along(start, new_foot), start[2] - foot_radius, new_foot[2] - foot_radius)
                apex += foot_radius + o.clearance

                def swing(
                    tau: float,
                    start: FloatArray = start,
                    end: FloatArray = new_foot,
                    apex: float = apex,
                    c_goal: FloatArray = c_goal,
                ) -> TaskTargets:
                    p, dp, ddp = swing_point(tau, o.swing_time, start, end, apex)
                    return TaskTargets(com=c_goal, swing=p, swing_velocity=dp, swing_acceleration=ddp)

                run_phase(o.swing_time + o.dt, f"cycle {cycle} swing {ctl.foot_frames[leg]}", swing, leg)
                feet[leg] = new_foot
                footholds.append(new_foot.copy())

    failure = ""
    try:
        walk()
    except (ControllerError, np.linalg.LinAlgError) as exc:
        if not stop_on_loss:
            raise
        failure = str(exc) if isinstance(exc, ControllerError) else f"crawl: the controller failed ({exc})"
    return CrawlResult(
        times=np.array(rows["t"]),
        q=np.array(rows["q"]),
        com=np.array(rows["com"]),
        zmp=np.array(rows["zmp"]),
        margin=np.array(rows["margin"]),
        stance=rows["stance"],
        polygons=rows["poly"],
        footholds=np.array(footholds),
        phases=phases,
        collisions=collisions,
        checks=checks,
        min_swing_clearance=min_clear,
        max_tracking_error=max_err,
        failure=failure,
        collision_seconds=checker.seconds,
        collision_calls=checker.checks,
    )


def write_crawl_rrd(
    path: str | Path,
    robot: Any,
    terrain: BlockTerrain,
    result: CrawlResult,
    *,
    every: int = 5,
    application_id: str = "ompl_taskspace_crawl",
    robot_drawer: Callable[[Any, FloatArray, FloatArray], None] | None = None,
) -> Path:
    """A 3D Rerun recording of a crawl: terrain, robot geometry, COM, ZMP and support polygon.

    Entities: ``world/terrain`` (static boxes), ``world/robot/{spheres,cylinders,boxes}`` (the
    robot's primitive collision geometry), ``world/com`` and ``world/com_ground`` (COM and its projection),
    ``world/zmp``, ``world/support_polygon``, ``world/footholds``, and the scalar
    ``plots/zmp_margin``; timeline ``time`` [s]. Written with a ``RecordingStream`` and no viewer.
    ``robot_drawer(rec, times, q)``, when given, draws the robot instead of the primitives (the
    replay layer's visual meshes: ``ompl_taskspace.replay.crawl``).
    """
    import rerun as rr

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id)
    rec.save(out)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    centers, sizes = terrain.block_boxes()
    if len(centers):
        rec.log("world/terrain", rr.Boxes3D(centers=centers, sizes=sizes, colors=[150, 120, 90]), static=True)
    x_min, x_max, y_min, y_max = terrain.extent
    rec.log(
        "world/ground",
        rr.Boxes3D(
            centers=[[(x_min + x_max) / 2, (y_min + y_max) / 2, -0.0005]],
            sizes=[[x_max - x_min + 0.4, y_max - y_min + 0.4, 0.001]],
            colors=[200, 200, 200],
        ),
        static=True,
    )
    rec.log("world/footholds", rr.Points3D(result.footholds, radii=0.006, colors=[40, 160, 40]), static=True)
    model = robot.model
    gmodel = robot.collision_model
    gdata = pin.GeometryData(gmodel)
    data = model.createData()
    kinds: dict[str, list[int]] = {"sphere": [], "cylinder": [], "box": []}
    for gi, g in enumerate(gmodel.geometryObjects):
        name = type(g.geometry).__name__.lower()
        if name in kinds and robot_drawer is None:
            kinds[name].append(gi)
    if robot_drawer is not None:
        picked = np.arange(0, len(result.times), max(1, every))
        robot_drawer(rec, result.times[picked], result.q[picked])
    for k in range(0, len(result.times), max(1, every)):
        rec.set_time("time", duration=float(result.times[k]))
        q = result.q[k]
        pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
        pos = {gi: np.array(gdata.oMg[gi].translation) for gi in range(len(gmodel.geometryObjects))}
        quat = {gi: pin.Quaternion(gdata.oMg[gi].rotation).coeffs() for gi in range(len(gmodel.geometryObjects))}
        if kinds["sphere"]:
            ids = kinds["sphere"]
            rec.log(
                "world/robot/spheres",
                rr.Points3D(
                    [pos[i] for i in ids],
                    radii=[gmodel.geometryObjects[i].geometry.radius for i in ids],
                    colors=[60, 60, 70],
                ),
            )
        if kinds["cylinder"]:
            ids = kinds["cylinder"]
            rec.log(
                "world/robot/cylinders",
                rr.Cylinders3D(
                    lengths=[2 * gmodel.geometryObjects[i].geometry.halfLength for i in ids],
                    radii=[gmodel.geometryObjects[i].geometry.radius for i in ids],
                    centers=[pos[i] for i in ids],
                    quaternions=[quat[i] for i in ids],
                    colors=[60, 60, 70],
                ),
            )
        if kinds["box"]:
            ids = kinds["box"]
            rec.log(
                "world/robot/boxes",
                rr.Boxes3D(
                    half_sizes=[gmodel.geometryObjects[i].geometry.halfSide for i in ids],
                    centers=[pos[i] for i in ids],
                    quaternions=[quat[i] for i in ids],
                    colors=[30, 30, 40],
                ),
            )
        poly = result.polygons[k]
        ground = float(np.min(result.footholds[:, 2])) if len(result.footholds) else 0.0
        z_draw = ground + 0.001
        com = result.com[k]
        rec.log("world/com", rr.Points3D([com], radii=0.008, colors=[220, 60, 60]))
        rec.log("world/com_ground", rr.Points3D([[com[0], com[1], z_draw]], radii=0.006, colors=[220, 60, 60]))
        if np.all(np.isfinite(result.zmp[k])):
            rec.log("world/zmp", rr.Points3D([[*result.zmp[k], z_draw]], radii=0.007, colors=[40, 90, 230]))
        loop = np.vstack([poly, poly[:1]]) if len(poly) else poly
        rec.log(
            "world/support_polygon",
            rr.LineStrips3D([np.c_[loop, np.full(len(loop), z_draw)]], colors=[40, 160, 40], radii=0.002),
        )
        rec.log("plots/zmp_margin", rr.Scalars(float(result.margin[k])))
    rec.flush()
    return out
