"""LittleDog-like point-foot quadruped: floating base, 12 actuated joints, about 2.75 kg.

LittleDog is the Boston Dynamics research quadruped of the DARPA Learning Locomotion program
(2005-2009), the robot of Shkolnik's thesis (chs. 3 and 6). Every number below comes from the
MIT LittleDog simulator's description ``little_dog.sd``, as converted to URDF in Drake's
LittleDog model (RobotLocomotion/LittleDog, ``PlanarLittleDog.urdf``: body and left legs; the
right legs are its mirror images in the sagittal plane), unless marked *chosen*.

Body (link ``body``, the free-flyer's child; x forward, y left, z up):

* mass 1.8 kg, COM at the body origin, inertia diag(0.001625, 0.009178, 0.008794) kg m^2
  (source). A uniform box with that inertia measures 0.233 x 0.064 x 0.082 m
  (``a^2 = 6 (Iyy + Izz - Ixx) / m`` ...); the collision box is *chosen* as
  0.23 x 0.08 x 0.05 m: as long as the hip spacing (hips at x = +-0.101 m, plus the motor
  housings), narrower than the hip-pitch offset so that the upper legs (at y = +-0.060 m,
  radius 0.012 m) clear it, 5 cm thick.

Each leg (``front_left``, ``front_right``, ``back_left``, ``back_right``), three revolute joints:

* ``{leg}_hip_roll`` about x at (+-0.101, +-0.03625, 0) m in the body frame; limits +-0.6 rad;
  link ``{leg}_hip``: 0.0623 kg, COM (0, +-0.0029, 0) m, inertia diag(4, 15, 15) 1e-6 kg m^2;
* ``{leg}_hip_pitch`` about y at (0, +-0.0236, 0) m from the hip roll; limits [-3.5, 2.4] rad
  (front) and [-2.4, 3.5] rad (back); link ``{leg}_upper_leg``: 0.1279 kg, COM (0, 0, -0.0166) m,
  inertia diag(82, 89, 15) 1e-6 kg m^2, length 0.0751 m to the knee;
* ``{leg}_knee`` about y at (0, 0, -0.0751) m; limits [-3.1, 1.0] rad (front), [-1.0, 3.1] rad
  (back), so the front knees point backwards and the hind knees forwards, as on the robot;
  link ``{leg}_lower_leg``: 0.0464 kg, COM (0, 0, -0.0202) m, inertia diag(38, 35, 4) 1e-6 kg m^2;
* the point foot: a sphere of radius 0.0103 m centred at (-+0.0265, 0, -0.0985) m from the knee
  (source), the frame ``{leg}_foot`` at its centre. The shank is therefore 0.102 m long, and
  thigh + shank + foot radius = 0.0751 + 0.1020 + 0.0103 = 0.187 m, the "legs about 0.19 m"
  (so 40 % of the leg length, the tallest terrain blocks of the thesis, is 7.5 cm).

Totals: 1.8 + 4 (0.0623 + 0.1279 + 0.0464) = 2.746 kg ("about 3 kg"; the robot's published
mass, 2.9 kg, includes a battery and electronics the simulator lumps into the body).

Collision geometry (coal, through the URDF) is *chosen* to match the source's approximations:
the source models the shank as a capsule of radius 0.012 m; URDF has no capsule, so each leg
segment is a cylinder plus a sphere at each end (exactly a capsule): thigh radius 0.012 m,
shank radius 0.010 m from the knee to 0.015 m short of the foot centre, and the foot sphere.

Effort and velocity limits are not in the source; *chosen* placeholders (3 N m, 12 rad/s)
are written because URDF requires them; the kinematic whole-body controller does not use them.

:func:`littledog_urdf` generates the URDF (with yourdfpy); the package ships its output as
``robots/urdf/littledog.urdf`` (a test checks that both are identical), and
:func:`make_littledog` loads the shipped file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import yourdfpy as yd

from ompl_taskspace.robots.floating_base import FloatingBaseRobot

#: Leg names, in the order used for the foot frames.
LEGS = ("front_left", "front_right", "back_left", "back_right")
#: The four foot frames (sphere centres), the controller's foot frame names for LittleDog.
FOOT_FRAMES = tuple(f"{leg}_foot" for leg in LEGS)
#: Foot sphere radius [m]; the ground contact is this far below the foot frame.
FOOT_RADIUS = 0.0103
#: Thigh, shank and total leg length (thigh + shank + foot radius) [m].
THIGH_LENGTH = 0.0751
SHANK_OFFSET = (0.0265, 0.0985)  # (x, z) of the foot centre from the knee, front leg: (-x, -z)
SHANK_LENGTH = float(np.hypot(*SHANK_OFFSET))
LEG_LENGTH = THIGH_LENGTH + SHANK_LENGTH + FOOT_RADIUS
#: Hip-roll joint positions in the body frame [m].
HIP_X, HIP_Y = 0.101, 0.03625
#: Lateral offset of the hip-pitch joint from the hip roll [m].
HIP_PITCH_Y = 0.0236
#: Chosen nominal stance: body height above flat ground [m] and feet under the hip-pitch joints.
NOMINAL_BODY_HEIGHT = 0.13
NOMINAL_FOOTHOLDS = np.array(
    [[sx * HIP_X, sy * (HIP_Y + HIP_PITCH_Y), FOOT_RADIUS] for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
)
#: Chosen body height of the crawl [m] (1 cm below the nominal stance: more reach over rough ground).
CRAWL_BODY_HEIGHT = 0.12
#: Initial guess of (hip roll, hip pitch, knee) per leg for the leg IK: knees bent inwards.
JOINT_GUESS = {
    "front_left": (0.0, 0.6, -1.2),
    "front_right": (0.0, 0.6, -1.2),
    "back_left": (0.0, -0.6, 1.2),
    "back_right": (0.0, -0.6, 1.2),
}

URDF_PATH = Path(__file__).parent / "urdf" / "littledog.urdf"

_BODY_MASS = 1.8
_BODY_INERTIA = (0.001625, 0.009178, 0.008794)
_BODY_BOX = (0.23, 0.08, 0.05)
_HIP = (0.0623, 0.0029, (4e-6, 15e-6, 15e-6))
_UPPER = (0.1279, -0.0166, (82e-6, 89e-6, 15e-6))
_LOWER = (0.0464, -0.0202, (38e-6, 35e-6, 4e-6))
_THIGH_RADIUS = 0.012
_SHANK_RADIUS = 0.010
_SHANK_GAP = 0.015
_EFFORT, _VELOCITY = 3.0, 12.0


def _T(xyz: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0), R: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = xyz
    return T


def _align_z(d: np.ndarray) -> np.ndarray:
    """A rotation taking the z axis onto the unit vector ``d`` (for cylinders along d)."""
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(np.dot(z, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _capsule(name: str, a: np.ndarray, b: np.ndarray, radius: float) -> list[yd.Collision]:
    """A capsule from point a to b as URDF primitives: a cylinder and two end spheres."""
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


def _inertial(mass: float, com: tuple[float, float, float], diag: tuple[float, float, float]) -> yd.Inertial:
    return yd.Inertial(origin=_T(com), mass=mass, inertia=np.diag(diag))


def littledog_urdf() -> str:
    """The LittleDog URDF text (see the module docstring for every number's source)."""
    links = [
        yd.Link(
            name="body",
            inertial=_inertial(_BODY_MASS, (0.0, 0.0, 0.0), _BODY_INERTIA),
            collisions=[yd.Collision(name="body_box", origin=_T(), geometry=yd.Geometry(box=yd.Box(size=_BODY_BOX)))],
        )
    ]
    joints = []
    for leg in LEGS:
        sx = 1.0 if leg.startswith("front") else -1.0
        sy = 1.0 if leg.endswith("left") else -1.0
        pitch_limits = (-3.5, 2.4) if sx > 0 else (-2.4, 3.5)
        knee_limits = (-3.1, 1.0) if sx > 0 else (-1.0, 3.1)
        foot = np.array([-sx * SHANK_OFFSET[0], 0.0, -SHANK_OFFSET[1]])
        shank_end = foot * (1.0 - _SHANK_GAP / SHANK_LENGTH)
        links += [
            yd.Link(name=f"{leg}_hip", inertial=_inertial(_HIP[0], (0.0, sy * _HIP[1], 0.0), _HIP[2])),
            yd.Link(
                name=f"{leg}_upper_leg",
                inertial=_inertial(_UPPER[0], (0.0, 0.0, _UPPER[1]), _UPPER[2]),
                collisions=_capsule(f"{leg}_thigh", np.zeros(3), np.array([0.0, 0.0, -THIGH_LENGTH]), _THIGH_RADIUS),
            ),
            yd.Link(
                name=f"{leg}_lower_leg",
                inertial=_inertial(_LOWER[0], (0.0, 0.0, _LOWER[1]), _LOWER[2]),
                collisions=_capsule(f"{leg}_shank", np.zeros(3), shank_end, _SHANK_RADIUS)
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

        def joint(name: str, parent: str, child: str, xyz: tuple[float, float, float], axis: tuple, lim: tuple):
            return yd.Joint(
                name=name,
                type="revolute",
                parent=parent,
                child=child,
                origin=_T(xyz),
                axis=np.array(axis, dtype=float),
                limit=yd.Limit(effort=_EFFORT, velocity=_VELOCITY, lower=lim[0], upper=lim[1]),
            )

        joints += [
            joint(f"{leg}_hip_roll", "body", f"{leg}_hip", (sx * HIP_X, sy * HIP_Y, 0.0), (1, 0, 0), (-0.6, 0.6)),
            joint(
                f"{leg}_hip_pitch",
                f"{leg}_hip",
                f"{leg}_upper_leg",
                (0.0, sy * HIP_PITCH_Y, 0.0),
                (0, 1, 0),
                pitch_limits,
            ),
            joint(
                f"{leg}_knee", f"{leg}_upper_leg", f"{leg}_lower_leg", (0.0, 0.0, -THIGH_LENGTH), (0, 1, 0), knee_limits
            ),
            yd.Joint(
                name=f"{leg}_foot_joint", type="fixed", parent=f"{leg}_lower_leg", child=f"{leg}_foot", origin=_T(foot)
            ),
        ]
    robot = yd.Robot(name="littledog", links=links, joints=joints)
    xml = yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()
    root = ET.fromstring(xml)
    ET.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write_littledog_urdf(path: str | Path = URDF_PATH) -> Path:
    """Regenerate the shipped URDF file (run after changing a number in this module)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(littledog_urdf())
    return p


def make_littledog() -> FloatingBaseRobot:
    """The LittleDog robot, loaded from the shipped URDF, with its foot frames in ``metadata``."""
    return FloatingBaseRobot.from_file(
        URDF_PATH,
        name="littledog",
        metadata={
            "foot_frames": FOOT_FRAMES,
            "foot_radius": FOOT_RADIUS,
            "leg_length": LEG_LENGTH,
            "nominal_body_height": NOMINAL_BODY_HEIGHT,
            "nominal_footholds": NOMINAL_FOOTHOLDS.copy(),
            "joint_guess": dict(JOINT_GUESS),
        },
    )


if __name__ == "__main__":  # pragma: no cover - maintenance entry point
    print(f"wrote {write_littledog_urdf()}")
