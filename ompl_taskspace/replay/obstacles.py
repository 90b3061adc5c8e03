"""The world of the replay: its axes and its obstacles under ``world/obstacles/<name>`` (static).

In a planar scene a circle or rectangle is drawn as its outline, and a 3D obstacle as its
silhouette on the robot's plane (the convex hull of its projected vertices). In a 3D scene every
obstacle is a solid at its pose; a planar obstacle is extruded along the world's ``extrusion``.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.geometry import circle, convex_hull, flip, quaternion, rectangle
from ompl_taskspace.replay.meshes import load_mesh
from ompl_taskspace.replay.style import LINE, OBSTACLE_COLOR
from ompl_taskspace.robots.planar_kinematics import PLANES

if TYPE_CHECKING:
    from ompl_taskspace.core.world import Obstacle
    from ompl_taskspace.replay.recording import Recording

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


def log_world(out: Recording) -> None:
    """The world's axes (z up in 3D) and every obstacle, static."""
    rr = out.rr
    if not out.planar:
        out.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    world = out.problem.world
    if not world.obstacles:
        return
    needs_pose = not out.planar or not world.all_planar
    poses = [pose for _, _, pose in world.coal_objects()] if needs_pose else [None] * len(world.obstacles)
    for ob, pose in zip(world.obstacles, poses, strict=True):
        path = f"world/obstacles/{rr.escape_entity_path_part(ob.name)}"
        if out.planar:
            _obstacle_2d(out, path, ob, pose)
        else:
            _obstacle_3d(out, path, ob, pose)


def _obstacle_2d(out: Recording, path: str, ob: Obstacle, pose: Any) -> None:
    rr = out.rr
    if ob.kind == "circle":
        out.log(
            path,
            rr.Ellipses2D(
                centers=flip(np.array([[ob["u"], ob["w"]]])),
                half_sizes=[[ob["r"], ob["r"]]],
                colors=[OBSTACLE_COLOR],
                line_radii=LINE,
            ),
            static=True,
        )
        return
    outline: FloatArray | None
    if ob.kind == "rect":
        outline = rectangle(np.array([ob["u"], ob["w"]]), (ob["su"] / 2, ob["sw"] / 2), ob["yaw"])
    else:  # a 3D obstacle in a planar scene: its silhouette on the plane
        outline = _silhouette(out, ob, pose)
        if outline is None:
            return
    out.log(path, rr.LineStrips2D([flip(outline)], colors=[OBSTACLE_COLOR], radii=LINE), static=True)


def _silhouette(out: Recording, ob: Obstacle, pose: Any) -> FloatArray | None:
    """The outline of a 3D obstacle seen along the normal of the robot's plane.

    The obstacle's vertices (box corners, two rings of a cylinder, a mesh's vertices) are placed
    at its pose, ``p_world = R p_local + t``, and the convex hull of their in-plane coordinates
    is the silhouette; a sphere's is the circle of its radius around its projected centre.
    """
    a, b = PLANES[out.robot.plane or "xy"]
    R = np.asarray(pose.rotation)
    p = np.asarray(pose.translation)
    if ob.kind == "sphere":
        return circle(p[[a, b]], ob["r"])
    if ob.kind == "box":
        h = np.array([ob["sx"], ob["sy"], ob["sz"]]) / 2
        local = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float) * h
    elif ob.kind == "cylinder":
        t = np.linspace(0.0, 2 * math.pi, 33)[:-1]
        ring = np.stack((ob["r"] * np.cos(t), ob["r"] * np.sin(t)), axis=1)
        local = np.vstack([np.column_stack((ring, np.full(len(t), z))) for z in (-ob["h"] / 2, ob["h"] / 2)])
    else:  # mesh
        mesh_file = _world_mesh_path(out, ob)
        loaded = load_mesh(mesh_file, (ob["scale"],) * 3) if mesh_file else None
        if loaded is None:
            return None
        local = loaded[0]
    world_pts = local @ R.T + p
    return convex_hull(world_pts[:, [a, b]])


def _world_mesh_path(out: Recording, ob: Obstacle) -> str | None:
    """A mesh obstacle's file, relative paths resolved against the world's directory; None if missing."""
    path = Path(ob["file"])
    base = out.problem.world.base_dir
    if not path.is_absolute() and base:
        path = Path(base) / path
    if not path.is_file():
        log.warning("replay: mesh obstacle file %s not found; not drawn", path)
        return None
    return str(path)


def _obstacle_3d(out: Recording, path: str, ob: Obstacle, pose: Any) -> None:
    rr = out.rr
    extrusion = out.problem.world.extrusion
    shape: Any
    if ob.kind == "circle":
        shape = rr.Cylinders3D(lengths=[extrusion], radii=[ob["r"]], colors=[OBSTACLE_COLOR], fill_mode="Solid")
    elif ob.kind == "rect":
        shape = rr.Boxes3D(
            half_sizes=[[ob["su"] / 2, ob["sw"] / 2, extrusion / 2]], colors=[OBSTACLE_COLOR], fill_mode="Solid"
        )
    elif ob.kind == "sphere":
        shape = rr.Ellipsoids3D(half_sizes=[[ob["r"]] * 3], colors=[OBSTACLE_COLOR], fill_mode="Solid")
    elif ob.kind == "box":
        shape = rr.Boxes3D(
            half_sizes=[[ob["sx"] / 2, ob["sy"] / 2, ob["sz"] / 2]], colors=[OBSTACLE_COLOR], fill_mode="Solid"
        )
    elif ob.kind == "cylinder":
        shape = rr.Cylinders3D(lengths=[ob["h"]], radii=[ob["r"]], colors=[OBSTACLE_COLOR], fill_mode="Solid")
    else:
        mesh_file = _world_mesh_path(out, ob)
        loaded = load_mesh(mesh_file, (ob["scale"],) * 3) if mesh_file else None
        if loaded is None:
            return
        shape = rr.Mesh3D(
            vertex_positions=loaded[0],
            triangle_indices=loaded[1],
            vertex_normals=loaded[2],
            albedo_factor=OBSTACLE_COLOR,
        )
    transform = rr.Transform3D(
        translation=np.asarray(pose.translation), quaternion=rr.Quaternion(xyzw=quaternion(pose.rotation))
    )
    out.log(path, transform, shape, static=True)
