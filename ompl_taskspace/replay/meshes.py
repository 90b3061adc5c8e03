"""Mesh files of the replay: finding a robot's meshes and reading one (obstacles and URDF links).

A robot's mesh URIs are resolved by the robot's own
:class:`~ompl_taskspace.robots.packages.MeshResolver`, the one its collision geometry was loaded
with, so a mesh Pinocchio found is a mesh the replay draws. A mesh that cannot be found or read
is not drawn; the replay says so in a warning and goes on.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


def load_mesh(
    path: str, scale: tuple[float, ...], quiet: bool = False
) -> tuple[FloatArray, NDArray[np.int64], FloatArray] | None:
    """Vertices (scaled), triangles and vertex normals of a mesh file; None (with a warning) if unreadable.

    Args:
        path: The mesh file (any format trimesh reads; COLLADA ``.dae`` needs the ``pycollada`` package).
        scale: Scale factors (one, or one per axis).
        quiet: Log an unreadable file at debug level instead of as a warning (the caller has a fallback).
    """
    import trimesh

    warn = log.debug if quiet else log.warning
    try:
        mesh: Any = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        warn("replay: cannot read mesh %s (%s); not drawn", path, exc)
        return None
    verts = np.asarray(mesh.vertices, dtype=np.float64) * np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0:
        warn("replay: mesh %s has no triangles; not drawn", path)
        return None
    normals = np.asarray(trimesh.Trimesh(verts, faces, process=False).vertex_normals, dtype=np.float64)
    return verts, faces, normals


def resolve_mesh(robot: Robot, filename: str) -> str | None:
    """A robot mesh URI resolved to a file by the robot's own resolver (the one its collision geometry used).

    ``package://`` URIs are searched as :mod:`~ompl_taskspace.robots.packages` says; None (with a
    warning that names the URI and every folder searched) when no file is found.
    """
    from ompl_taskspace.core.exceptions import RobotModelError

    try:
        return str(robot.mesh_resolver.resolve(filename))
    except RobotModelError as exc:
        log.warning("replay: %s; not drawn", exc)
        return None
