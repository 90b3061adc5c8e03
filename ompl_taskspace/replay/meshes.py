"""Mesh files of the replay: finding a robot's meshes and reading one (obstacles and URDF links).

A mesh that cannot be found or read is not drawn; the replay says so in a warning and goes on.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


def load_mesh(path: str, scale: tuple[float, ...]) -> tuple[FloatArray, NDArray[np.int64], FloatArray] | None:
    """Vertices (scaled), triangles and vertex normals of a mesh file; None (with a warning) if unreadable."""
    import trimesh

    try:
        mesh: Any = trimesh.load(path, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        log.warning("replay: cannot read mesh %s (%s); not drawn", path, exc)
        return None
    verts = np.asarray(mesh.vertices, dtype=np.float64) * np.broadcast_to(np.asarray(scale, dtype=float), (3,))
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0:
        log.warning("replay: mesh %s has no triangles; not drawn", path)
        return None
    normals = np.asarray(trimesh.Trimesh(verts, faces, process=False).vertex_normals, dtype=np.float64)
    return verts, faces, normals


def resolve_mesh(robot: Robot, filename: str) -> str | None:
    """A robot mesh path with ``package://`` resolved against the robot's package directories."""
    if not filename.startswith("package://"):
        return filename if Path(filename).is_file() else None
    rest = filename[len("package://") :]
    package, _, inner = rest.partition("/")
    for d in robot.package_dirs:
        base = Path(d)
        for candidate in (base / rest, base / inner, base.parent / rest, base.parent / package / inner):
            if candidate.is_file():
                return str(candidate)
    return None
