"""A robot: a URDF description, its Pinocchio model and coal collision geometry, and its limits.

The planning state of a robot uses *minimal coordinates*, one per velocity degree of freedom
(:class:`Dof`): a continuous revolute joint is one angle (Pinocchio stores it as ``(cos, sin)``),
a planar joint is ``(x, y, theta)``. :meth:`Robot.q_from_x` and :meth:`Robot.x_from_q` convert
between these coordinates and Pinocchio's configuration vector.

Pinocchio's ``Data`` grows steeply with the number of joints (1.8 GB at 300 joints, see
docs/ompl_bindings.md, "Pinocchio on long chains"), so the model is built lazily, and planar serial chains also
carry a closed-form :class:`~ompl_taskspace.robots.planar_kinematics.PlanarChain` that every
long-chain code path uses instead.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import RobotModelError, UnknownNameError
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
        mesh_path: File of a mesh shape.
    """

    link: str
    kind: str
    size: tuple[float, ...]
    placement: FloatArray
    mesh_path: str | None = None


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
    def model(self) -> Any:
        """The Pinocchio model (built on first use)."""
        if self._model is None:
            import pinocchio as pin

            try:
                self._model = pin.buildModelFromXML(self.urdf)
            except ValueError as exc:  # validated before, so this is Pinocchio's own refusal
                raise RobotModelError(f"Pinocchio cannot build the model: {exc}", self.source) from exc
            gravity = self.metadata.get("gravity")
            if gravity is not None:
                self._model.gravity.linear = np.asarray(gravity, dtype=float)
        return self._model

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
                self._collision_model = pin.buildGeomFromUrdfString(
                    self.model, self.urdf, pin.GeometryType.COLLISION, None, self._mesh_dirs()
                )
            except (ValueError, RuntimeError) as exc:
                raise RobotModelError(f"cannot load the collision geometry: {exc}", self.source) from exc
        return self._collision_model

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


def _shapes_from_urdf(urdf: str, base_dir: str | None) -> list[CollisionShape]:
    """Collision primitives per link, read from the URDF text with the standard library."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(urdf)
    shapes: list[CollisionShape] = []
    for link in root.findall("link"):
        lname = link.get("name", "")
        for col in link.findall("collision"):
            placement = _origin(col.find("origin"))
            geom = col.find("geometry")
            if geom is None or len(geom) == 0:
                continue
            g = geom[0]
            if g.tag == "box":
                size = tuple(float(v) for v in g.get("size", "0 0 0").split())
                shapes.append(CollisionShape(lname, "box", size, placement))
            elif g.tag == "cylinder":
                shapes.append(
                    CollisionShape(lname, "cylinder", (float(g.get("radius", 0)), float(g.get("length", 0))), placement)
                )
            elif g.tag == "sphere":
                shapes.append(CollisionShape(lname, "sphere", (float(g.get("radius", 0)),), placement))
            elif g.tag == "mesh":
                fname = g.get("filename", "")
                if fname.startswith("file://"):
                    fname = fname[len("file://") :]
                if base_dir and not fname.startswith(("/", "package://")):
                    fname = str(Path(base_dir) / fname)
                scale = tuple(float(v) for v in g.get("scale", "1 1 1").split())
                shapes.append(CollisionShape(lname, "mesh", scale, placement, fname))
    return shapes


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
