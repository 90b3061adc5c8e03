"""Quadrupeds from any floating-base URDF: foot frames, foot radius, leg length, standing posture.

:func:`load_quadruped` turns a URDF (a file path, or the short name of a robot of
``example-robot-data`` found through :func:`~ompl_taskspace.robots.packages.python_share_dirs`)
into a :class:`Quadruped`, what the crawl (:mod:`ompl_taskspace.locomotion.quadruped.crawl`)
needs. Every quantity follows a documented rule, so a URDF the package has never seen works
the same way as the known ones:

* **Feet.** Given by name (``feet=``, in any order), or found: the URDF's kinematic tree below the
  free-flyer has leaf joints (joints no other joint hangs from); a quadruped has exactly four,
  one per leg, and on each the foot is the link (Pinocchio ``BODY`` frame) farthest from the
  base origin in the neutral configuration. Any other number of leaf joints, or two links tied
  for farthest (within 0.1 mm), is refused with the candidate links listed (name them with
  ``feet=``). The four feet are then sorted into the controller's order front-left, front-right,
  hind-left, hind-right by their positions in the base frame at the neutral configuration
  (x forward, y left; two must lie ahead of the other two and, in each pair, one left of the
  other).
* **Foot radius** ``r`` (foot frame to contact point): the foot frame's height above the lowest
  point of the collision geometry of the foot's link that lies within ``0.1 L0`` of the frame
  (``L0``: the leg length without the foot), at the neutral configuration; lowest points are a
  sphere's bottom, a box's corners, a cylinder's rims, a mesh's vertices; 0 if there is none.
* **Leg length** ``L = |hip - knee| + |knee - foot| + r``, the knee being the leg's last joint
  and the hip the one before (the two links that carry the weight; for LittleDog 0.187 m).
* **Standing posture**: the SRDF's ``standing`` configuration (``pinocchio.loadReferenceConfigurations``)
  when an SRDF with one is given; otherwise the neutral configuration with every knee bent by
  1.2 rad (to the side its limits allow, positive first) and its hip by -0.6 rad (the foot back
  under the hip). Then the base is moved vertically so that the mean contact point is at
  ``z = 0``, and each leg's inverse kinematics puts its foot exactly on its foothold
  ``(x, y, r)`` (the posture's foot ``x, y``), so all four feet touch flat ground.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import ControllerError, RobotModelError, UnknownNameError
from ompl_taskspace.robots.floating_base import FloatingBaseRobot

FloatArray = NDArray[np.float64]

#: Short names of ``example-robot-data`` quadrupeds: (URDF, SRDF) under its ``robots`` folder.
KNOWN_QUADRUPEDS: dict[str, tuple[str, str]] = {
    "solo12": ("solo_description/robots/solo12.urdf", "solo_description/srdf/solo.srdf"),
    "go1": ("go1_description/urdf/go1.urdf", "go1_description/srdf/go1.srdf"),
    "a1": ("a1_description/urdf/a1.urdf", "a1_description/srdf/a1.srdf"),
    "anymal": ("anymal_b_simple_description/robots/anymal.urdf", "anymal_b_simple_description/srdf/anymal.srdf"),
    "hyq": ("hyq_description/robots/hyq_no_sensors.urdf", "hyq_description/srdf/hyq.srdf"),
}
#: The built-in LittleDog (robots/littledog.py), always available.
BUILTIN = "littledog"
#: Knee bend [rad] of the standing rule without an SRDF (the hip takes minus half of it).
KNEE_BEND = 1.2
#: Links within this distance [m] of each other's distance from the base are a tie.
TIE = 1e-4


@dataclass(frozen=True)
class Quadruped:
    """A floating-base quadruped ready for the crawl.

    Attributes:
        robot: The robot (Pinocchio model and coal geometry).
        foot_frames: Foot frames in the order front-left, front-right, hind-left, hind-right.
        foot_radius: Foot frame to ground contact [m].
        leg_length: Hip-knee plus knee-foot plus the foot radius [m] (module docstring).
        standing: Standing configuration ``q`` on flat ground at ``z = 0``, all feet touching.
        joint_guess: Each foot's leg joints in ``standing`` (the leg IK's initial guess).
        posture_source: Where the standing posture came from (the SRDF's ``standing`` or the rule).
    """

    robot: FloatingBaseRobot
    foot_frames: tuple[str, str, str, str]
    foot_radius: float
    leg_length: float
    standing: FloatArray
    joint_guess: dict[str, tuple[float, ...]] = field(default_factory=dict)
    posture_source: str = ""

    @property
    def name(self) -> str:
        return self.robot.name


def erd_robots_dir() -> Path | None:
    """The ``example-robot-data/robots`` folder of the running Python, or None when it is not installed."""
    from ompl_taskspace.robots.packages import python_share_dirs

    for share in python_share_dirs():
        d = share / "example-robot-data" / "robots"
        if d.is_dir():
            return d
    return None


def known_names() -> list[str]:
    """The short robot names that resolve here: LittleDog and the installed ``example-robot-data`` quadrupeds."""
    root = erd_robots_dir()
    names = [BUILTIN]
    if root is not None:
        names += [n for n, (u, _) in KNOWN_QUADRUPEDS.items() if (root / u).is_file()]
    return names


def resolve_robot(spec: str | Path, srdf: str | Path | None = None) -> tuple[Path | None, Path | None, str]:
    """``(urdf, srdf, name)`` of a short name or a URDF path (``urdf`` None for the built-in LittleDog).

    Raises:
        UnknownNameError: ``spec`` is neither an existing file nor a known name (the valid names listed).
    """
    text = str(spec)
    if text == BUILTIN:
        return None, Path(srdf) if srdf else None, BUILTIN
    root = erd_robots_dir()
    if text in KNOWN_QUADRUPEDS and root is not None and (root / KNOWN_QUADRUPEDS[text][0]).is_file():
        urdf_rel, srdf_rel = KNOWN_QUADRUPEDS[text]
        default_srdf = root / srdf_rel
        return root / urdf_rel, Path(srdf) if srdf else (default_srdf if default_srdf.is_file() else None), text
    path = Path(text).expanduser()
    if path.is_file() or path.suffix.lower() == ".urdf" or "/" in text:
        if not path.is_file():
            raise RobotModelError("no such URDF file", path)
        return path, Path(srdf) if srdf else None, path.stem
    hint = "" if root is not None else " (example-robot-data is not installed: pip install ompl-taskspace[robots])"
    raise UnknownNameError("robot", text, [*known_names(), "a URDF file path"], where=f"crawl{hint}")


def _leaf_joints(model: Any) -> list[int]:
    has_child = {int(model.parents[j]) for j in range(1, model.njoints)}
    return [j for j in range(2, model.njoints) if j not in has_child]


def detect_feet(model: Any, where: str = "robot") -> list[str]:
    """The four foot frames of a floating-base model by the rule of the module docstring (unsorted).

    Raises:
        RobotModelError: Not four leaf joints, or two links tied for farthest on one (the candidates listed).
    """
    import pinocchio as pin

    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    base = np.array(data.oMi[1].translation)
    leaves = _leaf_joints(model)
    bodies = {j: [f for f in range(model.nframes) if model.frames[f].parentJoint == j] for j in leaves}
    bodies = {j: [f for f in fs if model.frames[f].type == pin.FrameType.BODY] for j, fs in bodies.items()}
    candidates = ", ".join(model.frames[f].name for fs in bodies.values() for f in fs) or "(none)"
    if len(leaves) != 4:
        raise RobotModelError(
            f"{where}: not a quadruped by the foot rule: {len(leaves)} leaf joints "
            f"({', '.join(model.names[j] for j in leaves) or 'none'}), a quadruped has 4; "
            f"name the feet (--feet FL,FR,HL,HR) among its links: {candidates}"
        )
    feet: list[str] = []
    for j in leaves:
        if not bodies[j]:
            raise RobotModelError(f"{where}: the leaf joint '{model.names[j]}' carries no link; name the feet (--feet)")
        dist = [float(np.linalg.norm(data.oMf[f].translation - base)) for f in bodies[j]]
        order = np.argsort(dist)[::-1]
        if len(order) > 1 and dist[order[0]] - dist[order[1]] < TIE:
            tied = ", ".join(model.frames[bodies[j][k]].name for k in order if dist[order[0]] - dist[k] < TIE)
            raise RobotModelError(
                f"{where}: the foot on leaf joint '{model.names[j]}' is ambiguous: links {tied} are equally far "
                "from the base; name the feet (--feet FL,FR,HL,HR)"
            )
        feet.append(model.frames[bodies[j][int(order[0])]].name)
    return feet


def sort_feet(model: Any, feet: Sequence[str], where: str = "robot") -> tuple[str, str, str, str]:
    """The feet in the order front-left, front-right, hind-left, hind-right (positions at neutral, base frame).

    Raises:
        RobotModelError: The feet are not two ahead of two, each pair one left of the other.
    """
    import pinocchio as pin

    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    M = data.oMi[1]
    p = {f: np.array(M.actInv(data.oMf[model.getFrameId(f)]).translation) for f in feet}
    by_x = sorted(feet, key=lambda f: -p[f][0])
    front, hind = by_x[:2], by_x[2:]
    if min(p[f][0] for f in front) - max(p[f][0] for f in hind) < 1e-6:
        raise RobotModelError(f"{where}: the feet {', '.join(feet)} are not two ahead of two (x forward)")
    out = []
    for pair in (front, hind):
        left, right = sorted(pair, key=lambda f: -p[f][1])
        if p[left][1] - p[right][1] < 1e-6:
            raise RobotModelError(f"{where}: the feet {', '.join(pair)} are not one left of the other (y left)")
        out += [left, right]
    return out[0], out[1], out[2], out[3]


def _lowest_points(geometry: Any, M: Any) -> FloatArray:
    """World points of a coal geometry at placement ``M`` among which its lowest point is (module docstring)."""
    kind = type(geometry).__name__
    R, t = np.asarray(M.rotation), np.asarray(M.translation)
    if kind == "Sphere":
        return (t - np.array([0.0, 0.0, geometry.radius]))[None]
    if kind == "Box":
        h = np.asarray(geometry.halfSide)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        return corners @ R.T + t
    if kind in ("Cylinder", "Capsule"):
        a = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        pts = []
        for z in (-geometry.halfLength, geometry.halfLength):
            if kind == "Cylinder":
                pts.append(np.c_[geometry.radius * np.cos(a), geometry.radius * np.sin(a), np.full(len(a), z)])
            else:
                pts.append(np.array([[0.0, 0.0, z]]))
        P = np.vstack(pts) @ R.T + t
        if kind == "Capsule":
            P = P - np.array([0.0, 0.0, geometry.radius])
        return P
    if hasattr(geometry, "vertices"):
        V = np.asarray(geometry.vertices(), dtype=float).reshape(-1, 3)
        return V @ R.T + t
    if hasattr(geometry, "points"):
        V = np.asarray(geometry.points(), dtype=float).reshape(-1, 3)
        return V @ R.T + t
    return np.zeros((0, 3))


def _foot_radius(robot: FloatingBaseRobot, foot: str, reach: float, q: FloatArray) -> float:
    import pinocchio as pin

    model = robot.model
    gmodel = robot.collision_model
    data = model.createData()
    gdata = pin.GeometryData(gmodel)
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, gmodel, gdata, q)
    fid = model.getFrameId(foot)
    p = np.array(data.oMf[fid].translation)
    joint = model.frames[fid].parentJoint
    lowest = np.inf
    for gi, g in enumerate(gmodel.geometryObjects):
        if g.parentJoint != joint:
            continue
        P = _lowest_points(g.geometry, gdata.oMg[gi])
        near = P[np.linalg.norm(P - p, axis=1) <= reach]
        if len(near):
            lowest = min(lowest, float(near[:, 2].min()))
    return max(0.0, float(p[2] - lowest)) if np.isfinite(lowest) else 0.0


def _segments(model: Any, feet: Sequence[str], where: str) -> list[float]:
    """``|hip - knee| + |knee - foot|`` of each leg at the neutral configuration."""
    import pinocchio as pin

    from ompl_taskspace.controllers.quadruped import find_legs

    legs = find_legs(model, feet, where=where)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    out = []
    for leg in legs:
        if len(leg.joints) < 2 or any(model.nvs[j] != 1 for j in leg.joints):
            raise RobotModelError(f"{where}: the leg of '{leg.foot}' needs at least two one-axis joints (hip, knee)")
        hip, knee = (np.array(data.oMi[j].translation) for j in leg.joints[-2:])
        foot = np.array(data.oMf[leg.frame_id].translation)
        out.append(float(np.linalg.norm(knee - hip) + np.linalg.norm(foot - knee)))
    return out


def _bent_posture(model: Any, feet: Sequence[str], where: str) -> FloatArray:
    """Neutral, every knee bent by :data:`KNEE_BEND` (the side its limits allow) and its hip by minus half."""
    import pinocchio as pin

    from ompl_taskspace.controllers.quadruped import find_legs

    q = np.array(pin.neutral(model))
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for leg in find_legs(model, feet, where=where):
        i_hip, i_knee = leg.q_idx[-2], leg.q_idx[-1]
        for sign in (1.0, -1.0):
            knee = q[i_knee] + sign * KNEE_BEND
            hip = q[i_hip] - sign * KNEE_BEND / 2
            if lo[i_knee] <= knee <= hi[i_knee] and lo[i_hip] <= hip <= hi[i_hip]:
                q[i_knee], q[i_hip] = knee, hip
                break
    return q


def make_quadruped(
    robot: FloatingBaseRobot,
    feet: Sequence[str] | None = None,
    *,
    foot_radius: float | None = None,
) -> Quadruped:
    """A :class:`Quadruped` of a floating-base robot by the rules of the module docstring.

    Args:
        robot: The robot (its ``srdf`` gives the standing posture when it names ``standing``).
        feet: The four foot frames in any order (None: found by the rule).
        foot_radius: Foot frame to contact [m] (None: by the rule).

    Raises:
        RobotModelError: Not a quadruped (feet not found, ambiguous or badly placed, legs too short).
        UnknownNameError: A given foot is not a frame of the model (the frames listed).
        ControllerError: The standing footholds are out of the legs' reach.
    """
    import pinocchio as pin

    from ompl_taskspace.controllers.quadruped import QuadrupedController, find_legs

    model = robot.model
    where = f"robot '{robot.name}' ({robot.source})"
    if model.nq < 7 or model.njoints < 3:
        raise RobotModelError(f"{where}: not a floating-base robot with legs (no joint below the base)")
    if feet is None:
        found = detect_feet(model, where)
    else:
        found = [f.strip() for f in feet]
        find_legs(model, found, where=where)
    order = sort_feet(model, found, where)
    seg = _segments(model, order, where)
    if min(seg) <= 0:
        raise RobotModelError(f"{where}: a leg has zero length")
    neutral = np.array(pin.neutral(model))
    radius = (
        float(foot_radius)
        if foot_radius is not None
        else max(_foot_radius(robot, f, 0.1 * s, neutral) for f, s in zip(order, seg, strict=True))
    )
    leg_length = float(np.mean(seg)) + radius
    refs = robot.reference_configurations()
    if "standing" in refs:
        q = refs["standing"].copy()
        source = f"SRDF {Path(robot.srdf or '').name} 'standing'"
    else:
        q = _bent_posture(model, order, where)
        source = f"rule (neutral, knees bent {KNEE_BEND} rad)"
    legs = find_legs(model, order, where=where)
    guess = {leg.foot: tuple(float(x) for x in q[leg.q_idx]) for leg in legs}
    ctl = QuadrupedController(robot, order, joint_guess=guess)
    p = ctl.foot_positions(q)
    footholds = np.c_[p[:, :2], np.full(4, radius)]
    base = np.array(q[:3]) - np.array([0.0, 0.0, float(np.mean(p[:, 2])) - radius])
    R = ctl.base_rotation(q)
    try:
        standing = ctl.standing_configuration(base, R, footholds)
    except ControllerError as exc:
        raise ControllerError(f"{where}: cannot stand on flat ground from the {source} posture: {exc}") from None
    guess = {leg.foot: tuple(float(x) for x in standing[leg.q_idx]) for leg in legs}
    return Quadruped(robot, order, radius, leg_length, standing, guess, source)


def load_quadruped(
    spec: str | Path,
    *,
    srdf: str | Path | None = None,
    feet: Sequence[str] | None = None,
    package_dirs: Sequence[str] = (),
) -> Quadruped:
    """A quadruped by short name (:func:`known_names`) or URDF path, with its feet and standing posture.

    Args:
        spec: ``littledog``, an installed ``example-robot-data`` quadruped (``solo12``, ``go1``,
            ``a1``, ``anymal``, ``hyq``) or a URDF file.
        srdf: An SRDF file (a known robot's own SRDF is used when omitted).
        feet: The four foot frames (None: found by the rule of the module docstring).
        package_dirs: Extra folders for ``package://`` mesh URIs.

    Raises:
        UnknownNameError: An unknown short name (the valid names listed).
        RobotModelError: A file that is missing or not a floating-base quadruped.
    """
    urdf, srdf_path, name = resolve_robot(spec, srdf)
    if urdf is None and srdf_path is None and feet is None:
        return littledog_quadruped()
    if urdf is None:
        from ompl_taskspace.robots.littledog import FOOT_FRAMES, FOOT_RADIUS, make_littledog

        ld = make_littledog()
        robot = FloatingBaseRobot(ld.name, ld.urdf, source=ld.source, metadata=ld.metadata, srdf=srdf_path)
        return make_quadruped(robot, feet or FOOT_FRAMES, foot_radius=FOOT_RADIUS)
    robot = FloatingBaseRobot.from_file(urdf, name=name, srdf=srdf_path, package_dirs=package_dirs)
    return make_quadruped(robot, feet)


def littledog_quadruped(body_height: float | None = None) -> Quadruped:
    """The built-in LittleDog standing on its nominal footholds with the body at ``body_height`` [m].

    Args:
        body_height: Body height above flat ground (default: LittleDog's ``CRAWL_BODY_HEIGHT``).
    """
    from ompl_taskspace.controllers.quadruped import QuadrupedController
    from ompl_taskspace.robots import littledog as ld

    robot = ld.make_littledog()
    guess = {f"{leg}_foot": tuple(ld.JOINT_GUESS[leg]) for leg in ld.LEGS}
    ctl = QuadrupedController(robot, ld.FOOT_FRAMES, joint_guess=guess)
    height = ld.CRAWL_BODY_HEIGHT if body_height is None else float(body_height)
    standing = ctl.standing_configuration(np.array([0.0, 0.0, height]), np.eye(3), ld.NOMINAL_FOOTHOLDS)
    frames = (ld.FOOT_FRAMES[0], ld.FOOT_FRAMES[1], ld.FOOT_FRAMES[2], ld.FOOT_FRAMES[3])
    return Quadruped(
        robot, frames, ld.FOOT_RADIUS, ld.LEG_LENGTH, standing, guess, f"nominal footholds, body {height} m"
    )
