"""URDF generation (with yourdfpy) for planar serial chains: pendulum, acrobot, N-link arms.

Every chain is built the same way so that Pinocchio, coal and the closed-form kinematics of
:mod:`~ompl_taskspace.robots.planar_kinematics` describe exactly the same robot:

* joint ``k`` sits at the distal end of link ``k - 1`` (the first at the base, the origin);
* link ``k`` points along its frame's direction ``d`` (``+x`` in the horizontal ``"xy"`` plane,
  ``-z``, hanging down, in the vertical ``"xz"`` plane), and has length ``l_k``;
* joints rotate about ``+z`` (``"xy"``) or ``-y`` (``"xz"``), so positive angles turn
  counter-clockwise in the plane's (u, w) coordinates in both cases;
* each link's collision geometry is a capsule of radius ``r``, written in URDF (which has no
  capsule) as a cylinder plus a sphere at each end; their union is exactly the capsule that the
  vectorised planar checker uses;
* inertia: a uniform rod (COM at ``l/2``, ``I = m l^2 / 12`` about the COM) or a point mass at the
  distal end, as the caller chooses per link.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import yourdfpy as yd

from ompl_taskspace.core.exceptions import InvalidValueError

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Dof, Robot


@dataclass(frozen=True)
class ChainLink:
    """Parameters of one link and of the joint that drives it.

    Attributes:
        length: Link length [m].
        mass: Link mass [kg].
        com: Distance of the centre of mass from the joint along the link [m].
        inertia: Moment of inertia about the COM, about the joint axis [kg m^2].
        continuous: Continuous joint (no position limits) or revolute with ``limit``.
        limit: Symmetric position limit [rad] for a revolute joint.
        velocity: Velocity limit [rad/s].
        effort: Torque limit [N m]; 0 makes the joint passive.
        damping: Viscous damping [N m s/rad].
    """

    length: float
    mass: float
    com: float
    inertia: float
    continuous: bool = True
    limit: float = math.pi
    velocity: float = 10.0
    effort: float = 1.0
    damping: float = 0.0


def rod(length: float, mass: float, **kw: float | bool) -> ChainLink:
    """A uniform rod: COM at the middle, ``I = m l^2 / 12`` about the COM."""
    return ChainLink(length=length, mass=mass, com=length / 2, inertia=mass * length**2 / 12, **kw)  # type: ignore[arg-type]


def point_mass(length: float, mass: float, **kw: float | bool) -> ChainLink:
    """A point mass at the distal end of a massless link."""
    return ChainLink(length=length, mass=mass, com=length, inertia=0.0, **kw)  # type: ignore[arg-type]


def _T(xyz: Sequence[float] | np.ndarray = (0, 0, 0), R: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = xyz
    return T


#: largest torque [N m] and velocity [rad/s] bound a generated chain may have: the URDF and the
#: control sampler need finite numbers, and a bound near the largest double (1e308) overflows
#: the sampled range ``high - low`` to infinity
MAX_LIMIT = 1e9


def _check_link(k: int, lk: ChainLink) -> None:
    """Refuse a link the URDF writer would turn into an invalid file or a singular model."""
    checks = (
        ("length", lk.length, lk.length > 0, "a positive finite length [m]"),
        ("mass", lk.mass, lk.mass >= 0, "a non-negative finite mass [kg]"),
        ("com", lk.com, True, "a finite distance [m]"),
        ("inertia", lk.inertia, lk.inertia >= 0, "a non-negative finite inertia [kg m^2]"),
        ("effort", lk.effort, 0 <= lk.effort <= MAX_LIMIT, f"a finite torque bound in [0, {MAX_LIMIT:g}] [N m]"),
        ("velocity", lk.velocity, 0 < lk.velocity <= MAX_LIMIT, f"a velocity bound in (0, {MAX_LIMIT:g}] [rad/s]"),
        ("damping", lk.damping, lk.damping >= 0, "a non-negative finite damping [N m s/rad]"),
        ("limit", lk.limit, lk.continuous or lk.limit > 0, "a positive finite joint limit [rad]"),
    )
    for key, value, ok, expected in checks:
        if not (ok and math.isfinite(value)) and not (key == "limit" and lk.continuous):
            raise InvalidValueError(f"link {k}.{key}", value, expected)


def chain_urdf(name: str, links: Sequence[ChainLink], plane: str = "xy", radius: float = 0.02) -> str:
    """URDF text of a planar serial chain (see the module docstring for the conventions)."""
    if plane not in ("xy", "xz"):
        raise InvalidValueError("plane", plane, "'xy' or 'xz'")
    if not links:
        raise InvalidValueError("links", links, "at least one link")
    if plane == "xy":
        d = np.array([1.0, 0.0, 0.0])
        axis = np.array([0.0, 0.0, 1.0])
        # cylinder's local z onto +x: rotate +90 deg about y
        R_cyl = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    else:
        d = np.array([0.0, 0.0, -1.0])
        axis = np.array([0.0, -1.0, 0.0])
        R_cyl = np.eye(3)  # a cylinder along z covers -z as well
    # principal axes in the link frame: along d (tiny), and the two perpendicular ones
    ulinks = [yd.Link(name="base")]
    ujoints = []
    for k, lk in enumerate(links):
        _check_link(k, lk)
        Ivec = np.full(3, lk.inertia)
        Ivec[np.argmax(np.abs(d))] = 0.0
        inertial = yd.Inertial(origin=_T(lk.com * d), mass=lk.mass, inertia=np.diag(Ivec))
        cols = [
            yd.Collision(
                name=f"link{k}_cylinder",
                origin=_T(0.5 * lk.length * d, R_cyl),
                geometry=yd.Geometry(cylinder=yd.Cylinder(radius=radius, length=lk.length)),
            ),
            yd.Collision(name=f"link{k}_proximal", origin=_T(), geometry=yd.Geometry(sphere=yd.Sphere(radius=radius))),
            yd.Collision(
                name=f"link{k}_distal", origin=_T(lk.length * d), geometry=yd.Geometry(sphere=yd.Sphere(radius=radius))
            ),
        ]
        ulinks.append(yd.Link(name=f"link{k}", inertial=inertial, collisions=cols))
        parent = "base" if k == 0 else f"link{k - 1}"
        origin = _T() if k == 0 else _T(links[k - 1].length * d)
        limit = yd.Limit(
            effort=lk.effort,
            velocity=lk.velocity,
            lower=None if lk.continuous else -lk.limit,
            upper=None if lk.continuous else lk.limit,
        )
        ujoints.append(
            yd.Joint(
                name=f"joint{k}",
                type="continuous" if lk.continuous else "revolute",
                parent=parent,
                child=f"link{k}",
                origin=origin,
                axis=axis,
                limit=limit,
                dynamics=yd.Dynamics(damping=lk.damping, friction=0.0),
            )
        )
    # a massless tip frame at the end effector
    ulinks.append(yd.Link(name="tip"))
    ujoints.append(
        yd.Joint(
            name="tip_joint", type="fixed", parent=f"link{len(links) - 1}", child="tip", origin=_T(links[-1].length * d)
        )
    )
    robot = yd.Robot(name=name, links=ulinks, joints=ujoints)
    return yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()


def chain_dofs(links: Sequence[ChainLink]) -> list[Dof]:
    """The :class:`~ompl_taskspace.robots.robot.Dof` list Pinocchio reads from :func:`chain_urdf`.

    Used for chains too long to build Pinocchio data for; a test checks that both agree.
    """
    from ompl_taskspace.robots.robot import Dof

    return [
        Dof(
            name=f"joint{k}",
            kind="angle" if lk.continuous else "revolute",
            lower=-math.inf if lk.continuous else -lk.limit,
            upper=math.inf if lk.continuous else lk.limit,
            velocity=lk.velocity,
            effort=lk.effort,
            damping=lk.damping,
            actuated=lk.effort > 0,
        )
        for k, lk in enumerate(links)
    ]


def chain_robot(
    name: str,
    links: Sequence[ChainLink],
    *,
    plane: str,
    radius: float,
    source: str,
    metadata: dict | None = None,
    max_pinocchio_dofs: int | None = None,
) -> Robot:
    """A :class:`~ompl_taskspace.robots.robot.Robot` for a planar chain, with closed-form kinematics.

    The URDF is generated on first use (so a 1500-link arm costs nothing until something asks
    for its Pinocchio model), and the degrees of freedom come from :func:`chain_dofs`.
    """
    from ompl_taskspace.robots.planar_kinematics import PlanarChain
    from ompl_taskspace.robots.robot import DEFAULT_MAX_PINOCCHIO_DOFS, Robot

    links = list(links)
    for k, lk in enumerate(links):  # now, not when the lazy URDF is first written
        _check_link(k, lk)
    chain = PlanarChain(
        np.array([lk.length for lk in links]),
        base_angle=0.0 if plane == "xy" else -math.pi / 2,
        plane=plane,
    )
    meta = {"links": links, "plane": plane}
    meta.update(metadata or {})
    return Robot(
        name,
        lambda: chain_urdf(name, links, plane=plane, radius=radius),
        source=source,
        dofs=chain_dofs(links),
        chain=chain,
        link_radius=radius,
        max_pinocchio_dofs=max_pinocchio_dofs or DEFAULT_MAX_PINOCCHIO_DOFS,
        metadata=meta,
    )
