"""A robot: a URDF description, its Pinocchio model and coal collision geometry, and its limits.

The planning state of a robot uses *minimal coordinates*, one per velocity degree of freedom
(:class:`Dof`): a continuous revolute joint is one angle (Pinocchio stores it as ``(cos, sin)``),
a planar joint is ``(x, y, theta)``. :meth:`Robot.q_from_x` and :meth:`Robot.x_from_q` convert
between these coordinates and Pinocchio's configuration vector.

Pinocchio's ``Data`` grows steeply with the number of joints (1.8 GB at 300 joints, see
docs/ompl_bindings.md, "Pinocchio on long chains"), so the model is built lazily, and planar serial chains also
carry a closed-form :class:`~ompl_taskspace.robots.planar_kinematics.PlanarChain` that every
long-chain code path uses instead.

Robots as users bring them (:func:`~ompl_taskspace.robots.urdf.load_urdf`):

* **meshes**: every mesh URI (``package://``, ``file://``, relative) is resolved by one
  :class:`~ompl_taskspace.robots.packages.MeshResolver`; the collision geometry handed to
  Pinocchio has its meshes rewritten to the files found, and the replay draws from the same files;
* **SRDF** (``srdf``): its ``disable_collisions`` pairs are removed from the self-collision pairs
  (:meth:`Robot.remove_disabled_pairs`, Pinocchio's ``removeCollisionPairs``) and its
  ``group_state`` configurations are named configurations (:meth:`Robot.reference_configurations`,
  Pinocchio's ``loadReferenceConfigurations``);
* **locked joints** (``locked_joints``): the model, and the collision geometry with it, is
  Pinocchio's ``buildReducedModel`` of the full model with those joints fixed at their values;
  they are no degree of freedom of the planning state;
* **mimic joints** (URDF ``<mimic joint= multiplier= offset=>``): the model is built with
  Pinocchio's mimic support, so a mimic joint is no coordinate of its own: its position is
  ``multiplier * leader + offset`` in every kinematic quantity (frames, Jacobians, collision).
  Pinocchio's ABA does not support mimic joints, so such a robot plans in kinematic mode, or with
  its mimic joints locked (locking a leader locks its mimic joints too).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError, RobotModelError, UnknownNameError
from ompl_taskspace.robots.planar_kinematics import PlanarChain

FloatArray = NDArray[np.float64]

#: Above this many degrees of freedom, building Pinocchio ``Data`` is refused (memory).
DEFAULT_MAX_PINOCCHIO_DOFS = 200


@dataclass(frozen=True)
class Dof:
    """One velocity degree of freedom of a robot, in minimal coordinates.

    Attributes:
        name: Joint name (``joint/x``, ``joint/y``, ``joint/theta`` for planar joints).
        kind: ``"angle"`` (unbounded, wraps to [-pi, pi): an SO2 coordinate), ``"revolute"``
            (bounded angle) or ``"linear"`` (bounded translation).
        lower, upper: Position limits [rad or m]; ``-inf``/``inf`` for ``"angle"``.
        velocity: Velocity limit [rad/s or m/s]; ``inf`` when the description gives none.
        effort: Effort limit [N m or N]; 0 for a passive (unactuated) degree of freedom.
        damping: Viscous damping [N m s/rad or N s/m].
        actuated: Whether a control input drives this degree of freedom.
    """

    name: str
    kind: str
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float = 0.0
    actuated: bool = True

    @property
    def wraps(self) -> bool:
        return self.kind == "angle"


@dataclass(frozen=True)
class CollisionShape:
    """One collision primitive of a robot link, for drawing and for the fast planar checks.

    Attributes:
        link: The link (Pinocchio frame) the shape is attached to.
        kind: ``"box"``, ``"cylinder"``, ``"sphere"`` or ``"mesh"``.
        size: Box full extents (3), cylinder (radius, length), sphere (radius,), mesh scale (3).
        placement: 4x4 pose of the shape in the link frame.
        mesh_path: The mesh URI of a mesh shape, as the URDF writes it (resolve it with
            :attr:`Robot.mesh_resolver`).
        color: RGBA colour in [0, 1] of a visual shape's material, when the URDF gives one.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    placement: FloatArray
    mesh_path: str | None = None
    color: tuple[float, float, float, float] | None = None


class Robot:
    """A robot model: URDF, Pinocchio model (lazy), coal geometry (lazy), limits.

    Args:
        name: Robot name.
        urdf: URDF XML text, or a callable producing it (for generated robots; called lazily).
        source: Where the description comes from (a file path or the generating module),
            reported in errors and logs.
        dofs: Degrees of freedom in minimal coordinates. When omitted they are read from the
            Pinocchio model (which is then built at once).
        chain: Closed-form kinematics when the robot is a planar serial chain of revolute joints.
        link_radius: Radius of the chain's capsule links [m] (planar chains only).
        package_dirs: Directories to resolve ``package://`` mesh paths.
        passive_joints: Names of joints to treat as unactuated whatever their effort limit.
        max_pinocchio_dofs: Refuse to build Pinocchio ``Data`` above this size (memory).
        base_dir: Directory relative mesh paths are resolved from.
        srdf: An SRDF file: its disabled collision pairs and named configurations.
        locked_joints: Joints fixed at a value [rad or m] (None: at the ``lock_reference``
            configuration's value, else 0 when within the joint's limits, else mid-range).
        lock_reference: The SRDF configuration (``group_state``) locked joints take their
            value from when they have none.
    """

    def __init__(
        self,
        name: str,
        urdf: str | Callable[[], str],
        *,
        source: str = "",
        dofs: Sequence[Dof] | None = None,
        chain: PlanarChain | None = None,
        link_radius: float = 0.0,
        package_dirs: Sequence[str] = (),
        passive_joints: Sequence[str] = (),
        max_pinocchio_dofs: int = DEFAULT_MAX_PINOCCHIO_DOFS,
        base_dir: str | None = None,
        metadata: dict[str, Any] | None = None,
        srdf: str | Path | None = None,
        locked_joints: Mapping[str, float | None] | None = None,
        lock_reference: str | None = None,
    ) -> None:
        self.name = name
        self._urdf = urdf
        self.source = source or name
        self.chain = chain
        self.link_radius = float(link_radius)
        self.package_dirs = list(package_dirs)
        self.passive_joints = tuple(passive_joints)
        self.max_pinocchio_dofs = int(max_pinocchio_dofs)
        self.base_dir = base_dir
        self.metadata: dict[str, Any] = dict(metadata or {})
        self.srdf = str(srdf) if srdf is not None else None
        if self.srdf is not None:  # checked now: it is read only for self collision or a named start
            _check_srdf(self.srdf)
        self.locked_joints: dict[str, float | None] = dict(locked_joints or {})
        self.lock_reference = lock_reference
        self._resolver: Any = None
        self._mimic: dict[str, tuple[str, float, float]] | None = None
        self._full_model: Any = None
        self._lock_q: FloatArray | None = None
        self._full_references: dict[str, FloatArray] | None = None
        self._model: Any = None
        self._collision_model: Any = None
        self._q_map: _QMap | None = None
        if dofs is None:
            self._dofs = tuple(_dofs_from_model(self.model, self.passive_joints, self.source))
        else:
            self._dofs = tuple(dofs)
        if not self._dofs:
            raise RobotModelError("the robot has no movable joint", self.source)

    # ----------------------------------------------------------------- description
    @property
    def urdf(self) -> str:
        """The URDF XML text."""
        if callable(self._urdf):
            self._urdf = self._urdf()
        if isinstance(self._urdf, bytes):  # yourdfpy's write_xml_string() returns bytes
            self._urdf = self._urdf.decode("utf-8")
        return self._urdf

    @property
    def dofs(self) -> tuple[Dof, ...]:
        return self._dofs

    @property
    def n_dofs(self) -> int:
        return len(self._dofs)

    @property
    def actuated(self) -> NDArray[np.bool_]:
        """Mask of actuated degrees of freedom."""
        return np.array([d.actuated for d in self._dofs], dtype=bool)

    @property
    def plane(self) -> str | None:
        """``"xy"`` or ``"xz"`` for planar chains (drawn and checked in 2D), else None."""
        return self.chain.plane if self.chain is not None else self.metadata.get("plane")

    # ----------------------------------------------------------------- Pinocchio
    @property
    def full_model(self) -> Any:
        """The Pinocchio model of every joint of the URDF, locked ones included (mimic joints follow their leader)."""
        if self._full_model is None:
            import pinocchio as pin

            try:
                self._full_model = pin.buildModelFromXML(self.urdf, mimic=bool(self.mimic_joints))
            except ValueError as exc:  # validated before, so this is Pinocchio's own refusal
                raise RobotModelError(f"Pinocchio cannot build the model: {exc}", self.source) from exc
            gravity = self.metadata.get("gravity")
            if gravity is not None:
                self._full_model.gravity.linear = np.asarray(gravity, dtype=float)
        return self._full_model

    @property
    def model(self) -> Any:
        """The Pinocchio model (built on first use): :attr:`full_model` with the locked joints removed."""
        if self._model is None:
            if not self.locked_joints:
                self._model = self.full_model
            else:
                import pinocchio as pin

                ids, q_lock = self._lock()
                self._model = pin.buildReducedModel(self.full_model, ids, q_lock)
        return self._model

    @property
    def mimic_joints(self) -> dict[str, tuple[str, float, float]]:
        """Every URDF mimic joint: ``{name: (leader, multiplier, offset)}``."""
        if self._mimic is None:
            self._mimic = _mimic_joints(self.urdf)
        return dict(self._mimic)

    def _lock(self) -> tuple[list[int], FloatArray]:
        """The full model's ids of the locked joints (mimic joints of locked leaders added) and ``q`` to lock at."""
        full = self.full_model
        names = list(full.names)
        unknown = [j for j in self.locked_joints if j not in names[1:]]
        if unknown:
            raise UnknownNameError("joint", unknown[0], names[1:], where=f"locked_joints of {self.source}")
        locked = dict(self.locked_joints)
        for mimic, (leader, _, _) in self.mimic_joints.items():
            if leader in locked and mimic not in locked and mimic in names:
                locked[mimic] = None
        if self._lock_q is None:
            import pinocchio as pin

            if self.lock_reference is not None:
                refs = self._references()
                if self.lock_reference not in refs:
                    where = f"the SRDF {self.srdf}" if self.srdf else "no SRDF (set srdf = <file>)"
                    raise UnknownNameError("named configuration", self.lock_reference, sorted(refs), where=where)
                q = refs[self.lock_reference].copy()
            else:
                q = np.array(pin.neutral(full))
                for joint in list(full.joints)[1:]:
                    if joint.nq == 1 and _joint_kind(joint.shortname()) in ("revolute", "prismatic"):
                        lo, hi = full.lowerPositionLimit[joint.idx_q], full.upperPositionLimit[joint.idx_q]
                        if np.isfinite(lo) and np.isfinite(hi) and not lo <= 0.0 <= hi:
                            q[joint.idx_q] = 0.5 * (lo + hi)
            for jname, value in locked.items():
                if value is None:
                    continue
                joint = full.joints[full.getJointId(jname)]
                if joint.nq != 1:
                    raise RobotModelError(
                        f"locked_joints: joint '{jname}' has {joint.nq} coordinates; only one-coordinate joints "
                        "take a value (lock it without one)",
                        self.source,
                    )
                q[joint.idx_q] = float(value)
            self._lock_q = q
        ids = sorted(int(full.getJointId(j)) for j in locked)
        return ids, self._lock_q

    def _references(self) -> dict[str, FloatArray]:
        """The SRDF's named configurations as full-model ``q`` vectors."""
        if self._full_references is None:
            if self.srdf is None:
                self._full_references = {}
            else:
                import pinocchio as pin

                full = self.full_model.copy() if hasattr(self.full_model, "copy") else self.full_model
                _check_srdf(self.srdf, full)
                try:
                    pin.loadReferenceConfigurations(full, self.srdf, False)
                except (ValueError, RuntimeError) as exc:
                    raise RobotModelError(f"cannot read its named configurations: {exc}", self.srdf) from exc
                self._full_references = {
                    str(e.key()): np.array(e.data(), dtype=float) for e in full.referenceConfigurations
                }
        return self._full_references

    def reference_configurations(self) -> dict[str, FloatArray]:
        """The SRDF's named configurations (``group_state``) in this robot's minimal coordinates.

        A joint the group state does not name keeps its neutral value (Pinocchio's rule); locked
        joints are not coordinates, so their values are dropped.
        """
        out: dict[str, FloatArray] = {}
        full = self.full_model
        model = self.model
        for name, q_full in self._references().items():
            q = np.array(_neutral(model))
            for jid, joint in enumerate(list(model.joints)[1:], start=1):
                if joint.nq == 0:
                    continue
                fj = full.joints[full.getJointId(model.names[jid])]
                q[joint.idx_q : joint.idx_q + joint.nq] = q_full[fj.idx_q : fj.idx_q + fj.nq]
            out[name] = self.x_from_q(q)
        return out

    def remove_disabled_pairs(self, geometry_model: Any) -> int:
        """Remove the SRDF's ``disable_collisions`` pairs from ``geometry_model``; return how many went.

        ``geometry_model`` is a ``GeometryModel`` of this robot's :attr:`model` (the collision
        model, possibly with obstacles added); without an SRDF nothing changes.
        """
        if self.srdf is None:
            return 0
        import pinocchio as pin

        _check_srdf(self.srdf, self.full_model)
        before = len(geometry_model.collisionPairs)
        try:
            pin.removeCollisionPairs(self.model, geometry_model, self.srdf, False)
        except (ValueError, RuntimeError) as exc:
            raise RobotModelError(f"cannot apply its disabled collision pairs: {exc}", self.srdf) from exc
        return before - len(geometry_model.collisionPairs)

    def check_pinocchio_size(self) -> None:
        """Raise if Pinocchio ``Data`` for this robot would need too much memory."""
        if self.n_dofs > self.max_pinocchio_dofs:
            raise RobotModelError(
                f"{self.n_dofs} degrees of freedom exceed the Pinocchio limit of "
                f"{self.max_pinocchio_dofs} (Pinocchio Data needs about 1.8 GB at 300 joints); "
                "use the closed-form planar kinematics (kinematic mode) for long chains, or raise "
                "max_pinocchio_dofs",
                self.source,
            )

    def new_data(self) -> Any:
        """A fresh Pinocchio ``Data`` (one per thread/planner; refused above the size limit)."""
        self.check_pinocchio_size()
        return self.model.createData()

    @property
    def collision_model(self) -> Any:
        """The Pinocchio ``GeometryModel`` with the robot's coal collision geometry."""
        if self._collision_model is None:
            import pinocchio as pin

            self.check_pinocchio_size()
            try:
                urdf = _resolved_meshes(self.urdf, self.mesh_resolver, "collision")
            except RobotModelError as exc:
                raise RobotModelError(f"cannot load the collision geometry: {exc}", self.source) from None
            try:
                geometry = pin.buildGeomFromUrdfString(
                    self.full_model, urdf, pin.GeometryType.COLLISION, None, self._mesh_dirs()
                )
                if self.locked_joints:
                    ids, q_lock = self._lock()
                    _, (geometry,) = pin.buildReducedModel(self.full_model, [geometry], ids, q_lock)
            except (ValueError, RuntimeError) as exc:
                raise RobotModelError(f"cannot load the collision geometry: {exc}", self.source) from exc
            self._collision_model = geometry
        return self._collision_model

    @property
    def mesh_resolver(self) -> Any:
        """The :class:`~ompl_taskspace.robots.packages.MeshResolver` of this robot's mesh URIs."""
        if self._resolver is None:
            from ompl_taskspace.robots.packages import MeshResolver

            self._resolver = MeshResolver(tuple(self.package_dirs), self.base_dir)
        return self._resolver

    def _mesh_dirs(self) -> list[str]:
        dirs = list(self.package_dirs)
        if self.base_dir:
            dirs.append(self.base_dir)
        return dirs

    @property
    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames]

    @property
    def link_names(self) -> list[str]:
        import pinocchio as pin

        return [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``; an :class:`UnknownNameError` lists the frames."""
        model = self.model
        if not model.existFrame(name):
            raise UnknownNameError("frame", name, self.frame_names, where=f"robot '{self.name}'")
        return int(model.getFrameId(name))

    def dof_index(self, name: str) -> int:
        for i, d in enumerate(self._dofs):
            if d.name == name or d.name.split("/")[0] == name:
                return i
        raise UnknownNameError("joint", name, [d.name for d in self._dofs], where=f"robot '{self.name}'")

    # ----------------------------------------------------------------- coordinates
    def _qmap(self) -> _QMap:
        if self._q_map is None:
            self._q_map = _QMap(self.model)
        return self._q_map

    def q_from_x(self, x: FloatArray) -> FloatArray:
        """Pinocchio configuration ``q`` from minimal coordinates (the first ``n_dofs`` of x)."""
        return self._qmap().q_from_x(np.asarray(x, dtype=float)[: self.n_dofs])

    def x_from_q(self, q: FloatArray) -> FloatArray:
        """Minimal coordinates from a Pinocchio configuration ``q``."""
        return self._qmap().x_from_q(np.asarray(q, dtype=float))

    # ----------------------------------------------------------------- geometry
    def collision_shapes(self) -> list[CollisionShape]:
        """The collision primitives of every link, from the URDF (for drawing)."""
        return _shapes_from_urdf(self.urdf, self.base_dir)

    def visual_shapes(self) -> list[CollisionShape]:
        """The visual geometry of every link (``<visual>``), with material colours where given."""
        return _shapes_from_urdf(self.urdf, self.base_dir, "visual")

    def max_point_speed(self, joint_speeds: Sequence[float] | FloatArray) -> float:
        """A bound on the speed [m/s] of every point of the collision geometry, whatever the configuration.

        With joint ``j`` moving at ``w_j`` (angular) and ``l_j`` (linear), a point of geometry ``g``
        moves at most ``sum_j l_j + w_j r_jg`` (the velocity of a point of a serial chain is the sum
        of its joints' contributions), where ``r_jg`` bounds the distance from joint ``j``'s origin to
        any point of ``g``: the lengths of the joint placements between them, the travel of the
        prismatic joints between them, the offset of ``g``'s bounding-sphere centre in its joint's
        frame and that sphere's radius (triangle inequality, so ``r_jg`` holds in every
        configuration). ``step * max_point_speed`` then bounds how far any point of the robot moves
        between two states checked ``step`` apart. Mimic joints move at their multiplier times
        their leader's speed; a prismatic joint without limits makes the bound infinite.

        Args:
            joint_speeds: Speed bound of every degree of freedom [rad/s or m/s], in ``dofs`` order.

        Raises:
            InvalidValueError: Not one finite non-negative speed per degree of freedom.
        """
        speeds = np.abs(np.asarray(joint_speeds, dtype=float).reshape(-1))
        if speeds.shape != (self.n_dofs,) or not np.all(np.isfinite(speeds)):
            raise InvalidValueError("joint_speeds", joint_speeds, f"{self.n_dofs} finite speeds (one per dof)")
        model, geometry = self.model, self.collision_model
        names = list(model.names)
        mimic = self.mimic_joints
        linear = np.zeros(model.njoints)  # per joint: bound on its linear and angular speed
        angular = np.zeros(model.njoints)
        travel = np.zeros(model.njoints)  # how far a prismatic joint moves its child from the origin
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            kind = _joint_kind(joint.shortname())  # PX, PY, PZ are prismatic too ("Prismatic" is not in their name)
            if joint.nv == 0:  # a mimic joint: its leader's motion times the multiplier, counted as either kind
                leader, multiplier, offset = mimic.get(names[jid], ("", 1.0, 0.0))
                lid = names.index(leader) if leader in names else 0
                w = abs(multiplier) * (max(linear[lid], angular[lid]) if lid else float(speeds.max()))
                linear[jid] = angular[jid] = w
                travel[jid] = abs(multiplier) * travel[lid] + abs(offset) if lid and travel[lid] else 0.0
                continue
            v = speeds[joint.idx_v : joint.idx_v + joint.nv]
            if kind == "prismatic":
                linear[jid] = float(v[0])
                lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
                travel[jid] = max(abs(lo), abs(hi))
            elif kind == "planar":
                linear[jid], angular[jid] = math.hypot(v[0], v[1]), float(v[2])
                lo = np.abs(model.lowerPositionLimit[joint.idx_q : joint.idx_q + 2])
                hi = np.abs(model.upperPositionLimit[joint.idx_q : joint.idx_q + 2])
                travel[jid] = float(np.hypot(*np.maximum(lo, hi)))
            else:  # revolute, continuous
                angular[jid] = float(v[0])
        bound = 0.0
        for g in geometry.geometryObjects:
            g.geometry.computeLocalAABB()
            centre = g.placement.act(np.asarray(g.geometry.aabb_center, dtype=float))
            reach = float(np.linalg.norm(centre)) + float(g.geometry.aabb_radius)  # from the parent joint's origin
            speed, jid = 0.0, int(g.parentJoint)
            while jid > 0:
                speed += linear[jid] + angular[jid] * reach
                reach += float(np.linalg.norm(model.jointPlacements[jid].translation)) + travel[jid]
                jid = int(model.parents[jid])
            bound = max(bound, speed)
        return bound if math.isfinite(bound) else math.inf

    def __repr__(self) -> str:
        return f"Robot(name={self.name!r}, dofs={self.n_dofs}, source={self.source!r})"


# ---------------------------------------------------------------------------- helpers
@dataclass
class _QMap:
    """Index maps between minimal coordinates and Pinocchio's ``q``."""

    model: Any
    nq: int = 0
    direct_x: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    direct_q: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    circle_x: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    circle_q: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))

    def __post_init__(self) -> None:
        direct_x: list[int] = []
        direct_q: list[int] = []
        circle_x: list[int] = []
        circle_q: list[int] = []
        for joint in list(self.model.joints)[1:]:
            kind = _joint_kind(joint.shortname())
            iq, iv = joint.idx_q, joint.idx_v
            if kind in ("revolute", "prismatic"):
                direct_x.append(iv)
                direct_q.append(iq)
            elif kind == "continuous":
                circle_x.append(iv)
                circle_q.append(iq)
            elif kind == "planar":
                direct_x += [iv, iv + 1]
                direct_q += [iq, iq + 1]
                circle_x.append(iv + 2)
                circle_q.append(iq + 2)
        self.nq = int(self.model.nq)
        self.direct_x = np.array(direct_x, dtype=np.intp)
        self.direct_q = np.array(direct_q, dtype=np.intp)
        self.circle_x = np.array(circle_x, dtype=np.intp)
        self.circle_q = np.array(circle_q, dtype=np.intp)
        self.identity = (
            self.circle_x.size == 0
            and np.array_equal(self.direct_x, np.arange(self.nq))
            and np.array_equal(self.direct_q, np.arange(self.nq))
        )

    def q_from_x(self, x: FloatArray) -> FloatArray:
        if self.identity:
            return x.copy()
        q = np.empty(self.nq)
        q[self.direct_q] = x[self.direct_x]
        angles = x[self.circle_x]
        q[self.circle_q] = np.cos(angles)
        q[self.circle_q + 1] = np.sin(angles)
        return q

    def x_from_q(self, q: FloatArray) -> FloatArray:
        x = np.empty(self.direct_x.size + self.circle_x.size)
        x[self.direct_x] = q[self.direct_q]
        x[self.circle_x] = np.arctan2(q[self.circle_q + 1], q[self.circle_q])
        return x


_SUPPORTED = "revolute, continuous, prismatic, planar"


def workspace_bounds(bounds: Sequence[float]) -> tuple[float, float, float, float]:
    """A planar robot's workspace ``(xmin, xmax, ymin, ymax)`` [m] as floats.

    Raises:
        InvalidValueError: Not four numbers with ``xmin < xmax`` and ``ymin < ymax``.
    """
    try:
        xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise InvalidValueError("bounds", bounds, "four numbers (xmin, xmax, ymin, ymax)") from None
    if not (xmin < xmax and ymin < ymax):
        raise InvalidValueError("bounds", bounds, "(xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax")
    return xmin, xmax, ymin, ymax


def _joint_kind(shortname: str) -> str:
    s = shortname.removeprefix("JointModel")
    if s.startswith("RUB") or s.startswith("RevoluteUnbounded"):
        return "continuous"
    if s in ("RX", "RY", "RZ") or s.startswith("RevoluteUnaligned"):
        return "revolute"
    if s in ("PX", "PY", "PZ") or s.startswith("PrismaticUnaligned"):
        return "prismatic"
    if s == "Planar":
        return "planar"
    return s


def _limit(value: float) -> float:
    v = float(value)
    return math.inf if (not math.isfinite(v) or abs(v) >= 1e300) else v


def _dofs_from_model(model: Any, passive: Sequence[str], source: str) -> list[Dof]:
    names = list(model.names)
    unknown = [p for p in passive if p not in names]
    if unknown:
        raise UnknownNameError("joint", unknown[0], names[1:], where=source)
    dofs: list[Dof] = []
    for jid, joint in enumerate(list(model.joints)[1:], start=1):
        if joint.nq == 0 and joint.nv == 0:  # a mimic joint: its leader's coordinate moves it
            continue
        kind = _joint_kind(joint.shortname())
        name = names[jid]
        iq, iv = joint.idx_q, joint.idx_v
        is_passive = name in passive

        def make(
            dname: str, dkind: str, lo: float, hi: float, k: int, iv: int = iv, is_passive: bool = is_passive
        ) -> Dof:
            effort = 0.0 if is_passive else _limit(model.effortLimit[iv + k])
            return Dof(
                name=dname,
                kind=dkind,
                lower=lo,
                upper=hi,
                velocity=_limit(model.velocityLimit[iv + k]),
                effort=effort,
                damping=float(model.damping[iv + k]),
                actuated=effort > 0.0,
            )

        if kind in ("revolute", "prismatic"):
            lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            dofs.append(make(name, "revolute" if kind == "revolute" else "linear", lo, hi, 0))
        elif kind == "continuous":
            dofs.append(make(name, "angle", -math.inf, math.inf, 0))
        elif kind == "planar":
            for k, axis in enumerate("xy"):
                lo = float(model.lowerPositionLimit[iq + k])
                hi = float(model.upperPositionLimit[iq + k])
                dofs.append(make(f"{name}/{axis}", "linear", lo, hi, k))
            dofs.append(make(f"{name}/theta", "angle", -math.inf, math.inf, 2))
        else:
            raise RobotModelError(
                f"joint '{name}' has type {joint.shortname()}, which a planning state cannot "
                f"represent; supported joint types are: {_SUPPORTED} (a fixed base is assumed)",
                source,
            )
    return dofs


def _shapes_from_urdf(urdf: str, base_dir: str | None, tag: str = "collision") -> list[CollisionShape]:
    """Collision (or, with ``tag = "visual"``, visual) primitives per link, read with the standard library."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf)
    materials = {m.get("name"): _rgba(m) for m in root.findall("material")}
    shapes: list[CollisionShape] = []
    for link in root.findall("link"):
        lname = link.get("name", "")
        for col in link.findall(tag):
            color = None
            mat = col.find("material")
            if mat is not None:
                color = _rgba(mat) or materials.get(mat.get("name"))
            placement = _origin(col.find("origin"))
            geom = col.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            g = geom[0]
            if g.tag == "box":
                size = tuple(float(v) for v in g.get("size", "0 0 0").split())
                shapes.append(CollisionShape(lname, "box", size, placement, color=color))
            elif g.tag == "cylinder":
                size = (float(g.get("radius", 0)), float(g.get("length", 0)))
                shapes.append(CollisionShape(lname, "cylinder", size, placement, color=color))
            elif g.tag == "sphere":
                shapes.append(CollisionShape(lname, "sphere", (float(g.get("radius", 0)),), placement, color=color))
            elif g.tag == "mesh":
                fname = g.get("filename", "")
                if fname.startswith("file://"):
                    fname = fname[len("file://") :]
                if base_dir and not fname.startswith(("/", "package://")):
                    fname = str(Path(base_dir) / fname)
                scale = tuple(float(v) for v in g.get("scale", "1 1 1").split())
                if len(scale) == 1:
                    scale = scale * 3
                shapes.append(CollisionShape(lname, "mesh", scale, placement, fname, color))
    return shapes


def _rgba(material: Any) -> tuple[float, float, float, float] | None:
    el = material.find("color")
    if el is None or not el.get("rgba"):
        return None
    try:
        values = [float(v) for v in el.get("rgba").split()]
    except ValueError:
        return None
    return (values[0], values[1], values[2], values[3]) if len(values) == 4 else None


def _mimic_joints(urdf: str) -> dict[str, tuple[str, float, float]]:
    """``{joint: (leader, multiplier, offset)}`` of every ``<mimic>`` of the URDF text."""
    import xml.etree.ElementTree as ET

    out: dict[str, tuple[str, float, float]] = {}
    if "<mimic" not in urdf:
        return out
    for joint in ET.fromstring(urdf).findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name"):
            out[str(joint.get("name"))] = (
                str(mimic.get("joint", "")),
                float(mimic.get("multiplier", 1.0)),
                float(mimic.get("offset", 0.0)),
            )
    return out


def _resolved_meshes(urdf: str, resolver: Any, tag: str) -> str:
    """The URDF text with the mesh URIs under every ``<tag>`` replaced by the files ``resolver`` finds.

    Raises:
        RobotModelError: A mesh that cannot be found (naming its URI and every folder searched).
    """
    if "<mesh" not in urdf:
        return urdf
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf)
    for link in root.findall("link"):
        for el in link.findall(tag):
            for mesh in el.iter("mesh"):
                uri = mesh.get("filename")
                if uri:
                    mesh.set("filename", str(resolver.resolve(uri, f"{tag} mesh of link '{link.get('name')}':")))
    return ET.tostring(root, encoding="unicode")


def _check_srdf(path: str, model: Any = None) -> None:
    """Refuse an SRDF file that does not exist or is not XML (naming the file and line); with ``model``, also one
    that names what the model lacks (:func:`_check_srdf_names`)."""
    import xml.etree.ElementTree as ET

    p = Path(path)
    if not p.is_file():
        raise RobotModelError("no such SRDF file", p)
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise RobotModelError(f"malformed XML at line {line}, column {col}: {exc}", p) from None
    if root.tag != "robot":
        raise RobotModelError(f"the root element is <{root.tag}>, an SRDF needs <robot>", p)
    if model is not None:
        _check_srdf_names(root, p, model)


def _check_srdf_names(root: Any, path: Path, model: Any) -> None:
    """Refuse an SRDF (its parsed ``root``) whose group states name a joint the model lacks or give it a value that is
    not its coordinates, or whose ``disable_collisions`` name a link the model lacks (Pinocchio prints such a line and
    goes on without the value: a start from the wrong configuration, a pair never removed)."""
    joints = {str(name): model.joints[i] for i, name in enumerate(model.names)}
    links = {str(f.name) for f in model.frames}
    for state in root.iter("group_state"):
        sname = state.get("name", "?")
        for joint in state.iter("joint"):
            jname = joint.get("name")
            if jname not in joints:
                raise RobotModelError(
                    f"group_state '{sname}' names joint '{jname}', which the robot does not have "
                    f"(its joints: {', '.join(n for n in joints if n != 'universe')})",
                    path,
                )
            text = joint.get("value", "")
            try:
                values = [float(v) for v in text.split()]
            except ValueError:
                values = []
            nq, nv = int(joints[jname].nq), int(joints[jname].nv)  # a continuous joint: its angle, or cos and sin
            if len(values) not in (nq, nv) or not all(math.isfinite(v) for v in values):
                counts = f"{nv}" if nq == nv else f"{nv} or {nq}"
                raise RobotModelError(
                    f"group_state '{sname}': joint '{jname}' has value {text!r}; it takes {counts} finite number(s)",
                    path,
                )
    for pair in root.iter("disable_collisions"):
        for key in ("link1", "link2"):
            link = pair.get(key)
            if link not in links:
                raise RobotModelError(
                    f"disable_collisions names link '{link}' ({key}), which the robot does not have", path
                )


def _neutral(model: Any) -> FloatArray:
    import pinocchio as pin

    return np.array(pin.neutral(model))


def _origin(el: Any) -> FloatArray:
    T = np.eye(4)
    if el is None:
        return T
    xyz = [float(v) for v in el.get("xyz", "0 0 0").split()]
    r, p, y = (float(v) for v in el.get("rpy", "0 0 0").split())
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T
