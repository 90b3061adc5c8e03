"""Planar five-link LittleDog for bounding: body and two two-link legs in the sagittal (x, z) plane.

The thesis (ch. 6) and Shkolnik, Levashov, Manchester & Tedrake, "Bounding on rough terrain with
the LittleDog robot" (IJRR 2011) model LittleDog in the sagittal plane: the two front legs move
together and so do the two hind legs, so each pair is one planar leg (hip and knee) and the
robot is five links on a floating planar base.

Coordinates (minimal, all :class:`~ompl_taskspace.robots.robot.Dof` of kind revolute/linear):

=============  ======================================================================================
``x``          prismatic joint along world +x: forward position of the body frame origin (= body COM) [m]
``z``          prismatic joint along world +z: height of the body frame origin [m]
``pitch``      revolute joint about world +y: body pitch [rad]; **positive pitch is nose down**
               (a rotation about +y takes +x towards -z)
``back_hip``   hind hip, about +y, at (-0.101, 0) m in the body frame [rad]
``back_knee``  hind knee, about +y, 0.0751 m below the hip along the thigh [rad]
``front_hip``  front hip, at (+0.101, 0) m [rad]
``front_knee`` front knee [rad]
=============  ======================================================================================

The three base joints are passive (effort 0); the four leg joints are actuated. All joints
rotate about +y, so a leg's absolute angle in the plane is ``pitch + hip (+ knee)``, and a zero
angle points the link straight down.

Every number of the real robot is the one of :mod:`ompl_taskspace.robots.littledog` (the 3D
LittleDog of issue 7), whose source is the MIT LittleDog simulator description ``little_dog.sd``
as converted in Drake's LittleDog model (RobotLocomotion/LittleDog, ``PlanarLittleDog.urdf``);
the planar model lumps each left/right pair:

=======================  ===================  =======================================================
quantity                 value                source / reasoning
=======================  ===================  =======================================================
body mass                2.0492 kg            1.8 kg body + 4 x 0.0623 kg hip-roll links (the planar
                                              model has no hip roll, so those links ride on the body)
body inertia about y     0.011776 kg m^2      0.009178 (body) + 4 x (15e-6 + 0.0623 x 0.101^2) (hips
                                              at x = +-0.101 m, parallel-axis theorem)
hip positions            x = +-0.101 m, z = 0  hip-roll joint positions in the body frame (the hip-pitch
                                              offset is lateral, y only)
thigh length             0.0751 m             hip pitch to knee
thigh (pair)             0.2558 kg, COM 0.0166 m below the hip, I_yy 2 x 89e-6 kg m^2
shank (pair)             0.0928 kg, COM 0.0202 m below the knee, I_yy 2 x 35e-6 kg m^2
foot centre              (-+0.0265, -0.0985) m from the knee (front: -x, hind: +x), so the shank is
                         0.1020 m and the leg thigh + shank + foot radius = 0.187 m ("about 0.19 m")
foot radius              0.0103 m
joint limits             front hip [-3.5, 2.4], front knee [-3.1, 1.0], hind hip [-2.4, 3.5],
                         hind knee [-1.0, 3.1] rad (the 3D model's hip-pitch and knee limits)
total mass               2.746 kg             ("about 3 kg"; published 2.9 kg with battery)
=======================  ===================  =======================================================

Chosen (not from a source), with the reasoning:

* **torque limit 6 N m per planar joint**: the 3D model's placeholder of 3 N m per motor, times
  the two motors of a left/right pair. LittleDog's actuator limits are not published in the
  sources above; 6 N m at the knee (lever about 0.08 m) gives about 75 N of foot force, 2.8 times
  the robot's weight, which is what a bound's stance needs.
* **joint velocity bound 40 rad/s**: the 3D model's 12 rad/s is a placeholder for walking; a
  bound's push and swing move the light legs faster. The torque limit is the physical limit
  here; the velocity bound only closes the planning state space (the controllers command at
  most 20 rad/s, :class:`~ompl_taskspace.locomotion.bounding.bound_options.BoundOptions`).
* **motor armature 5e-4 kg m^2 per leg joint** (``model.armature``): the reflected rotor inertia of
  geared motors, which LittleDog has but the sources do not quantify. Without it a leg's knee is
  nearly free under an impact, and a foot landing at 1 m/s would need a tangential impulse close
  to the friction cone even when it falls straight down; with it the impact is carried by the
  body, as on a geared robot. It doubles the knee's effective inertia (6e-4 kg m^2).
* **base velocity bounds**: 3 m/s (x and z), 15 rad/s (pitch); state-space bounds for planning.
* **base position limits**: x in [-1, 6] m, z in [-1, 2] m, pitch in [-1.2, 1.2] rad (URDF
  limits; problems narrow them).
* **collision geometry** (coal, through the URDF): the 3D model's, in the plane: the body box
  0.23 x 0.08 x 0.05 m; thigh capsules of radius 0.012 m; shank capsules of radius 0.010 m from
  the knee to 0.015 m short of the foot centre; the foot sphere (radius 0.0103 m). The foot
  spheres are named ``*_foot_sphere``: ground contact of the feet is modelled by the hybrid
  dynamics (:mod:`ompl_taskspace.locomotion.bounding.contact_dynamics`), so the terrain checker leaves them out.

:func:`bounding_dog_urdf` generates the URDF text with yourdfpy; :func:`make_bounding_dog`
returns the :class:`~ompl_taskspace.robots.robot.Robot`, with the leg geometry in ``metadata``;
:class:`LegIK` is the closed-form kinematics of one leg (hip and knee angles of a foot position,
and the foot position of joint angles), used by the bound controllers and the task spaces.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import yourdfpy as yd
from numpy.typing import NDArray

from ompl_taskspace.robots.robot import Robot

#: Legs, hind first (the order of the leg joints in the state).
LEGS = ("back", "front")
#: Joint (degree of freedom) names in state order.
JOINTS = ("x", "z", "pitch", "back_hip", "back_knee", "front_hip", "front_knee")
#: Index of each named coordinate in the 7 positions.
X, Z, PITCH, BACK_HIP, BACK_KNEE, FRONT_HIP, FRONT_KNEE = range(7)
#: Indices ``(hip, knee)`` of each leg's joints in the 7 positions.
LEG_JOINTS = {"back": (BACK_HIP, BACK_KNEE), "front": (FRONT_HIP, FRONT_KNEE)}
#: Foot frames (sphere centres) and hip frames (the thigh links' origins).
FOOT_FRAMES = {"back": "back_foot", "front": "front_foot"}
HIP_FRAMES = {"back": "back_thigh", "front": "front_thigh"}

BODY_MASS = 1.8 + 4 * 0.0623
BODY_INERTIA_YY = 0.009178 + 4 * (15e-6 + 0.0623 * 0.101**2)
#: LittleDog's body inertia about x and z (not used by the planar dynamics; written for completeness).
BODY_INERTIA_XX, BODY_INERTIA_ZZ = 0.001625, 0.008794
HIP_X = 0.101
THIGH_LENGTH = 0.0751
THIGH = (2 * 0.1279, -0.0166, 2 * 89e-6)  # mass [kg], COM z [m], I_yy [kg m^2]
SHANK = (2 * 0.0464, -0.0202, 2 * 35e-6)
SHANK_OFFSET = (0.0265, 0.0985)  # |x|, |z| of the foot centre from the knee (front: -x, hind: +x)
SHANK_LENGTH = float(np.hypot(*SHANK_OFFSET))
FOOT_RADIUS = 0.0103
LEG_LENGTH = THIGH_LENGTH + SHANK_LENGTH + FOOT_RADIUS
TOTAL_MASS = BODY_MASS + 2 * (THIGH[0] + SHANK[0])
BODY_BOX = (0.23, 0.08, 0.05)
THIGH_RADIUS = 0.012
SHANK_RADIUS = 0.010
SHANK_GAP = 0.015
TORQUE_LIMIT = 6.0
ARMATURE = 5e-4
JOINT_VELOCITY_LIMIT = 40.0
HIP_LIMITS = {"front": (-3.5, 2.4), "back": (-2.4, 3.5)}
KNEE_LIMITS = {"front": (-3.1, 1.0), "back": (-1.0, 3.1)}
BASE_LIMITS = {"x": (-1.0, 6.0, 3.0), "z": (-1.0, 2.0, 3.0), "pitch": (-1.2, 1.2, 15.0)}  # lower, upper, velocity
#: A standing posture (hip, knee) per leg: knees bent towards each other as on the robot.
STANCE_POSTURE = {"back": (-0.6, 1.2), "front": (0.6, -1.2)}


@dataclass(frozen=True)
class LegGeometry:
    """The planar geometry of one leg, in its hip frame (z down the thigh at zero angles).

    Attributes:
        hip_x: Hip x in the body frame [m].
        thigh: Thigh length [m].
        foot: Foot centre ``(x, z)`` from the knee at a zero knee angle [m].
    """

    hip_x: float
    thigh: float
    foot: tuple[float, float]


def leg_geometry(leg: str) -> LegGeometry:
    """The :class:`LegGeometry` of ``"back"`` or ``"front"``."""
    sx = 1.0 if leg == "front" else -1.0
    return LegGeometry(sx * HIP_X, THIGH_LENGTH, (-sx * SHANK_OFFSET[0], -SHANK_OFFSET[1]))


class LegIK:
    """Closed-form inverse kinematics of one planar leg (hip and knee about +y).

    The thigh (length ``L1``) and the hip-to-foot part of the shank (length ``L2``, at the
    fixed angle ``beta`` from the shank's axis) make a two-link chain whose link angles from the
    downward vertical are ``hip`` and ``hip + knee + beta``; in the body frame the foot is at
    ``-L1 (sin hip, cos hip) - L2 (sin(hip + knee + beta), cos(hip + knee + beta))``.

    The inverse (:meth:`solve`): the foot at distance ``rho`` from the hip needs the angle
    ``kappa = hip-to-foot link angle - thigh angle`` with ``cos kappa = (rho^2 - L1^2 - L2^2) / (2 L1 L2)``
    (law of cosines; the front knee bends backwards, ``kappa < 0``, the hind knee forwards), and
    the hip angle that turns this triangle onto the foot's direction ``psi`` (in the joints' sense,
    positive with the foot behind the hip): ``hip = psi - atan2(L2 sin kappa, L1 + L2 cos kappa)``;
    the knee is ``kappa - beta``.

    Args:
        leg: ``"back"`` or ``"front"``.
    """

    def __init__(self, leg: str) -> None:
        g = leg_geometry(leg)
        self.leg = leg
        self.L1 = g.thigh
        fx, fz = g.foot
        self.L2 = math.hypot(fx, fz)
        self.beta = math.atan2(-fx, -fz)
        # front knees point backwards (kappa < 0), hind knees forwards (kappa > 0)
        self.sign = -1.0 if leg == "front" else 1.0

    def solve(self, phi: float, rho: float) -> tuple[float, float]:
        """Joint angles ``(hip, knee)`` putting the foot at body-frame angle ``phi`` and distance ``rho``.

        ``phi`` is the angle of the hip-to-foot vector from the body's downward axis, positive
        with the foot ahead (+x); ``rho`` is clipped to the reachable ``(|L1 - L2|, L1 + L2)``.
        """
        L1, L2 = self.L1, self.L2
        rho = min(max(rho, abs(L1 - L2) + 1e-4), L1 + L2 - 1e-4)
        c = (rho * rho - L1 * L1 - L2 * L2) / (2 * L1 * L2)
        kappa = self.sign * math.acos(min(1.0, max(-1.0, c)))
        psi = -phi  # angle of the hip-to-foot vector from the downward vertical, positive backwards
        hip = psi - math.atan2(L2 * math.sin(kappa), L1 + L2 * math.cos(kappa))
        return hip, kappa - self.beta

    def foot(
        self, hip: NDArray[np.float64] | float, knee: NDArray[np.float64] | float
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Body-frame foot position relative to the hip (of one angle pair, or of arrays of them)."""
        a2 = np.add(hip, knee) + self.beta
        return (-self.L1 * np.sin(hip) - self.L2 * np.sin(a2), -self.L1 * np.cos(hip) - self.L2 * np.cos(a2))


def _T(xyz: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0), R: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = xyz
    return T


def _align_z(d: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto the unit vector ``d`` (cylinders along ``d``)."""
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(np.dot(z, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _capsule(name: str, a: np.ndarray, b: np.ndarray, radius: float) -> list[yd.Collision]:
    """A capsule from ``a`` to ``b`` as URDF primitives: a cylinder and two end spheres."""
    d = b - a
    return [
        yd.Collision(
            name=f"{name}_cylinder",
            origin=_T((a + b) / 2, _align_z(d)),
            geometry=yd.Geometry(cylinder=yd.Cylinder(radius=radius, length=float(np.linalg.norm(d)))),
        ),
        yd.Collision(name=f"{name}_proximal", origin=_T(a), geometry=yd.Geometry(sphere=yd.Sphere(radius=radius))),
        yd.Collision(name=f"{name}_distal", origin=_T(b), geometry=yd.Geometry(sphere=yd.Sphere(radius=radius))),
    ]


def _inertial(mass: float, com_z: float, iyy: float, ixx: float | None = None, izz: float | None = None) -> yd.Inertial:
    # The planar dynamics only feel I_yy; the other two axes get the same value (a valid inertia).
    ixx = iyy if ixx is None else ixx
    izz = iyy if izz is None else izz
    return yd.Inertial(origin=_T((0.0, 0.0, com_z)), mass=mass, inertia=np.diag([ixx, iyy, izz]))


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: tuple[float, float, float],
    axis: tuple[float, float, float],
    lower: float,
    upper: float,
    effort: float,
    velocity: float,
) -> yd.Joint:
    return yd.Joint(
        name=name,
        type=kind,
        parent=parent,
        child=child,
        origin=_T(xyz),
        axis=np.array(axis, dtype=float),
        limit=yd.Limit(effort=effort, velocity=velocity, lower=lower, upper=upper),
    )


def bounding_dog_urdf(torque_limit: float = TORQUE_LIMIT, joint_velocity_limit: float = JOINT_VELOCITY_LIMIT) -> str:
    """The planar LittleDog URDF (see the module docstring for every number's source)."""
    links = [
        yd.Link(name="world"),
        yd.Link(name="base_x"),
        yd.Link(name="base_z"),
        yd.Link(
            name="body",
            inertial=_inertial(BODY_MASS, 0.0, BODY_INERTIA_YY, BODY_INERTIA_XX, BODY_INERTIA_ZZ),
            collisions=[yd.Collision(name="body_box", origin=_T(), geometry=yd.Geometry(box=yd.Box(size=BODY_BOX)))],
        ),
    ]
    lx, lz, lp = BASE_LIMITS["x"], BASE_LIMITS["z"], BASE_LIMITS["pitch"]
    joints = [
        _joint("x", "prismatic", "world", "base_x", (0, 0, 0), (1, 0, 0), lx[0], lx[1], 0.0, lx[2]),
        _joint("z", "prismatic", "base_x", "base_z", (0, 0, 0), (0, 0, 1), lz[0], lz[1], 0.0, lz[2]),
        _joint("pitch", "revolute", "base_z", "body", (0, 0, 0), (0, 1, 0), lp[0], lp[1], 0.0, lp[2]),
    ]
    for leg in LEGS:
        g = leg_geometry(leg)
        foot = np.array([g.foot[0], 0.0, g.foot[1]])
        shank_end = foot * (1.0 - SHANK_GAP / SHANK_LENGTH)
        links += [
            yd.Link(
                name=f"{leg}_thigh",
                inertial=_inertial(THIGH[0], THIGH[1], THIGH[2]),
                collisions=_capsule(f"{leg}_thigh", np.zeros(3), np.array([0.0, 0.0, -g.thigh]), THIGH_RADIUS),
            ),
            yd.Link(
                name=f"{leg}_shank",
                inertial=_inertial(SHANK[0], SHANK[1], SHANK[2]),
                collisions=_capsule(f"{leg}_shank", np.zeros(3), shank_end, SHANK_RADIUS)
                + [
                    yd.Collision(
                        name=f"{leg}_foot_sphere",
                        origin=_T(foot),
                        geometry=yd.Geometry(sphere=yd.Sphere(radius=FOOT_RADIUS)),
                    )
                ],
            ),
            yd.Link(name=f"{leg}_foot"),
        ]
        hip_lo, hip_hi = HIP_LIMITS[leg]
        knee_lo, knee_hi = KNEE_LIMITS[leg]
        v = joint_velocity_limit
        joints += [
            _joint(
                f"{leg}_hip",
                "revolute",
                "body",
                f"{leg}_thigh",
                (g.hip_x, 0, 0),
                (0, 1, 0),
                hip_lo,
                hip_hi,
                torque_limit,
                v,
            ),
            _joint(
                f"{leg}_knee",
                "revolute",
                f"{leg}_thigh",
                f"{leg}_shank",
                (0, 0, -g.thigh),
                (0, 1, 0),
                knee_lo,
                knee_hi,
                torque_limit,
                v,
            ),
            yd.Joint(
                name=f"{leg}_foot_joint", type="fixed", parent=f"{leg}_shank", child=f"{leg}_foot", origin=_T(foot)
            ),
        ]
    robot = yd.Robot(name="bounding_dog", links=links, joints=joints)
    xml = yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()
    root = ET.fromstring(xml)
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def make_bounding_dog(torque_limit: float = TORQUE_LIMIT, joint_velocity_limit: float = JOINT_VELOCITY_LIMIT) -> Robot:
    """The planar five-link LittleDog as a :class:`Robot` (state order :data:`JOINTS`).

    Args:
        torque_limit: Torque bound of each leg joint [N m] (default 6 N m, see the module docstring).
        joint_velocity_limit: Velocity bound of each leg joint [rad/s].
    """
    from ompl_taskspace.core.exceptions import InvalidValueError

    for key, value in (("torque_limit", torque_limit), ("joint_velocity_limit", joint_velocity_limit)):
        if not (value > 0 and np.isfinite(value)):
            raise InvalidValueError(key, value, "a positive finite number")
    robot = Robot(
        "bounding_dog",
        lambda: bounding_dog_urdf(torque_limit, joint_velocity_limit),
        source="ompl_taskspace.robots.bounding_dog",
        metadata={
            "plane": "xz",
            "foot_frames": dict(FOOT_FRAMES),
            "hip_frames": dict(HIP_FRAMES),
            "foot_radius": FOOT_RADIUS,
            "leg_length": LEG_LENGTH,
            "body_box": BODY_BOX,
            "total_mass": TOTAL_MASS,
        },
    )
    names = [d.name for d in robot.dofs]
    if tuple(names) != JOINTS:  # pragma: no cover - the URDF above fixes the order
        raise RuntimeError(f"unexpected joint order {names}")
    robot.model.armature[3:] = ARMATURE  # the leg joints' motors (not expressible in URDF)
    return robot
