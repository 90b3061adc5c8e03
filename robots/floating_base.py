"""A floating-base robot (legged robots): a URDF on a Pinocchio free-flyer, with coal geometry.

:class:`~ompl_taskspace.robots.robot.Robot` describes fixed-base robots in minimal planning
coordinates and refuses floating joints on purpose. Legged robots are controlled directly in
Pinocchio's coordinates instead, so this class is kept separate and small:

* ``q = (p_base [m], quat_base (x, y, z, w), joints...)``, ``nq = 7 + n_joints``;
* ``v = (v_base, omega_base, joint rates)``, ``nv = 6 + n_joints``, the base twist expressed in
  the *base* frame (Pinocchio's free-flyer convention), so configurations are perturbed and
  integrated with ``pinocchio.integrate(model, q, v)`` and compared with
  ``pinocchio.difference(model, q0, q1)``, never by adding vectors.

The model is built with ``pinocchio.buildModelFromXML(urdf, pinocchio.JointModelFreeFlyer())``;
the root joint is called ``root_joint``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import RobotModelError, UnknownNameError

FloatArray = NDArray[np.float64]


class FloatingBaseRobot:
    """A robot whose root link is attached to the world by a free-flyer joint.

    Args:
        name: Robot name.
        urdf: URDF XML text, or a callable producing it (called lazily).
        source: Where the description comes from (a file or the generating module), for errors.
        metadata: Free-form facts about the robot (e.g. ``foot_frames``, ``foot_radius``).
    """

    def __init__(
        self,
        name: str,
        urdf: str | Callable[[], str],
        *,
        source: str = "",
        metadata: dict[str, Any] | None = None,
        package_dirs: Sequence[str] = (),
        base_dir: str | None = None,
        srdf: str | Path | None = None,
    ) -> None:
        self.name = name
        self._urdf = urdf
        self.source = source or name
        self.metadata: dict[str, Any] = dict(metadata or {})
        self.package_dirs = tuple(str(d) for d in package_dirs)
        self.base_dir = base_dir
        self.srdf = str(srdf) if srdf is not None else None
        if self.srdf is not None:
            from ompl_taskspace.robots.robot import _check_srdf

            _check_srdf(self.srdf)
        self._model: Any = None
        self._collision_model: Any = None
        self._references: dict[str, FloatArray] | None = None

    @classmethod
    def from_file(cls, path: str | Path, name: str | None = None, **kw: Any) -> FloatingBaseRobot:
        """Load a URDF file (raises :class:`RobotModelError` if it does not exist).

        Its mesh URIs are resolved by :class:`~ompl_taskspace.robots.packages.MeshResolver` from
        the file's folder (and ``package_dirs``, the environment and the installed packages).
        """
        p = Path(path)
        if not p.is_file():
            raise RobotModelError("no such URDF file", p)
        try:
            text = p.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise RobotModelError(f"cannot read the file: {exc}", p) from None
        kw.setdefault("base_dir", str(p.resolve().parent))
        return cls(name or p.stem, text, source=str(p), **kw)

    @property
    def urdf(self) -> str:
        """The URDF XML text."""
        if callable(self._urdf):
            self._urdf = self._urdf()
        return self._urdf

    @property
    def model(self) -> Any:
        """The Pinocchio model with a free-flyer root joint (built on first use)."""
        if self._model is None:
            import pinocchio as pin

            try:
                self._model = pin.buildModelFromXML(self.urdf, pin.JointModelFreeFlyer())
            except (ValueError, RuntimeError) as exc:
                raise RobotModelError(f"Pinocchio cannot build the model: {exc}", self.source) from exc
        return self._model

    @property
    def collision_model(self) -> Any:
        """The Pinocchio ``GeometryModel`` holding the URDF's coal collision geometry."""
        if self._collision_model is None:
            import pinocchio as pin

            from ompl_taskspace.robots.robot import _resolved_meshes

            try:
                resolver = self.mesh_resolver
                urdf = _resolved_meshes(self.urdf, resolver, "collision")
            except RobotModelError as exc:
                raise RobotModelError(f"cannot load the collision geometry: {exc}", self.source) from None
            try:
                self._collision_model = pin.buildGeomFromUrdfString(self.model, urdf, pin.GeometryType.COLLISION)
            except (ValueError, RuntimeError) as exc:
                raise RobotModelError(f"cannot load the collision geometry: {exc}", self.source) from exc
        return self._collision_model

    @property
    def mesh_resolver(self) -> Any:
        """The :class:`~ompl_taskspace.robots.packages.MeshResolver` of this robot's mesh URIs."""
        from ompl_taskspace.robots.packages import MeshResolver

        return MeshResolver(self.package_dirs, self.base_dir)

    def visual_shapes(self) -> list[Any]:
        """The URDF's visual shapes per link (:class:`~ompl_taskspace.robots.robot.CollisionShape`)."""
        from ompl_taskspace.robots.robot import _shapes_from_urdf

        return _shapes_from_urdf(self.urdf, self.base_dir, "visual")

    def reference_configurations(self) -> dict[str, FloatArray]:
        """The SRDF's named configurations (``group_state``), full ``q`` vectors (empty without an SRDF).

        Read with ``pinocchio.loadReferenceConfigurations``; a joint a group state does not name
        keeps its neutral value.
        """
        if self._references is None:
            self._references = {}
            if self.srdf is not None:
                import pinocchio as pin

                model = self.model.copy()
                try:
                    pin.loadReferenceConfigurations(model, self.srdf, False)
                except (ValueError, RuntimeError) as exc:
                    raise RobotModelError(f"cannot read its named configurations: {exc}", self.srdf) from exc
                self._references = {
                    str(e.key()): np.array(e.data(), dtype=float) for e in model.referenceConfigurations
                }
        return dict(self._references)

    def new_data(self) -> Any:
        """A fresh Pinocchio ``Data``."""
        return self.model.createData()

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        import pinocchio as pin

        return float(pin.computeTotalMass(self.model))

    @property
    def frame_names(self) -> list[str]:
        return [f.name for f in self.model.frames]

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints (every joint but the universe and the free flyer)."""
        return list(self.model.names)[2:]

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``; an :class:`UnknownNameError` lists the frames."""
        if not self.model.existFrame(name):
            raise UnknownNameError("frame", name, self.frame_names, where=f"robot '{self.name}'")
        return int(self.model.getFrameId(name))

    def neutral(self) -> FloatArray:
        """Pinocchio's neutral configuration (base at the origin, identity orientation)."""
        import pinocchio as pin

        return np.asarray(pin.neutral(self.model), dtype=float)

    def __repr__(self) -> str:
        return f"FloatingBaseRobot(name={self.name!r}, nv={self.model.nv}, source={self.source!r})"
