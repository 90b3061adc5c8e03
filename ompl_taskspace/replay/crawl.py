"""The crawl replay with the robot's visual meshes (``ompl-taskspace crawl --rrd``).

:func:`~ompl_taskspace.locomotion.quadruped.crawl.write_crawl_rrd` draws the terrain, the COM,
the ZMP and the support polygon; this module gives it the robot: every link's URDF visual shapes
(meshes resolved by the robot's own :class:`~ompl_taskspace.robots.packages.MeshResolver` and
read by :func:`~ompl_taskspace.replay.meshes.load_mesh`, boxes, cylinders, spheres), logged once
at ``world/robot/<link>/<kind><i>`` in the link frame, and one ``Transform3D`` per link and
sample. A link whose visual shapes cannot all be read is drawn with its collision shapes (with
a warning); a link that has neither is not drawn. With ``max_triangles``, visual meshes of more
triangles than that in all are not drawn and every link is drawn with its collision shapes
instead (a file of a size one can share: Go1's visual meshes have 678 000 triangles, about 28 MB
per replay).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.crawl import CrawlResult, write_crawl_rrd
from ompl_taskspace.replay.geometry import quaternion
from ompl_taskspace.replay.meshes import load_mesh
from ompl_taskspace.replay.robot import material_color, shape_archetype

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")
COLOR = (90, 90, 105, 255)


def _archetype(rr: Any, robot: Any, shape: Any, cache: dict[Any, Any]) -> Any:
    color = COLOR if shape.color is None else material_color(shape.color, 255)

    def mesh(s: Any) -> Any:
        path = robot.mesh_resolver.find(s.mesh_path or "")
        if path is None:
            return None
        key = (str(path), tuple(s.size))
        if key not in cache:
            cache[key] = load_mesh(str(path), s.size, quiet=True)
        return cache[key]

    return shape_archetype(rr, shape, color, mesh)


def robot_drawer(robot: Any, max_triangles: int | None = None) -> Any:
    """``draw(rec, times, q)`` for :func:`write_crawl_rrd`: the robot's visual shapes per link (module docstring).

    Args:
        robot: The robot (``visual_shapes()``, ``mesh_resolver``, ``model``).
        max_triangles: Largest total of visual-mesh triangles drawn (None: no limit).
    """
    import pinocchio as pin
    import rerun as rr

    from ompl_taskspace.robots.robot import _shapes_from_urdf

    visual = robot.visual_shapes()
    collision = _shapes_from_urdf(robot.urdf, robot.base_dir, "collision")
    model = robot.model
    cache: dict[Any, Any] = {}
    links = list(dict.fromkeys(s.link for s in [*visual, *collision]))
    drawn: dict[str, list[tuple[Any, Any]]] = {}
    fallback = []
    for link in links:
        if not model.existFrame(link):
            continue
        vis = [(s, _archetype(rr, robot, s, cache)) for s in visual if s.link == link]
        if vis and all(a is not None for _, a in vis):
            drawn[link] = vis
            continue
        if vis:
            fallback.append(link)
        col = [(s, _archetype(rr, robot, s, cache)) for s in collision if s.link == link]
        drawn[link] = [(s, a) for s, a in col if a is not None]
    if max_triangles is not None:
        total = sum(len(cache[k][1]) for k in cache if cache[k] is not None)
        if total > max_triangles:
            log.info("replay: %d visual mesh triangles, more than %d: collision shapes drawn", total, max_triangles)
            drawn = {}
            for link in links:
                if model.existFrame(link):
                    col = [(s, _archetype(rr, robot, s, cache)) for s in collision if s.link == link]
                    drawn[link] = [(s, a) for s, a in col if a is not None]
            fallback = []
    if fallback:
        log.warning(
            "replay: the visual meshes of %d links (%s) cannot be read; their collision shapes are drawn "
            "(COLLADA .dae files need the pycollada package)",
            len(fallback),
            ", ".join(fallback),
        )

    def draw(rec: Any, times: FloatArray, qs: FloatArray) -> None:
        frames = {link: int(model.getFrameId(link)) for link in drawn}
        for link, shapes in drawn.items():
            base = f"world/robot/{rr.escape_entity_path_part(link)}"
            for i, (s, archetype) in enumerate(shapes):
                placement = rr.Transform3D(
                    translation=s.placement[:3, 3], quaternion=rr.Quaternion(xyzw=quaternion(s.placement[:3, :3]))
                )
                rec.log(f"{base}/{rr.escape_entity_path_part(f'{s.kind}{i}')}", placement, archetype, static=True)
        data = model.createData()
        trans = np.zeros((len(qs), len(frames), 3))
        quats = np.zeros((len(qs), len(frames), 4))
        for k, q in enumerate(qs):
            pin.framesForwardKinematics(model, data, q)
            for j, fid in enumerate(frames.values()):
                trans[k, j] = data.oMf[fid].translation
                quats[k, j] = quaternion(data.oMf[fid].rotation)
        for j, link in enumerate(frames):
            rec.send_columns(
                f"world/robot/{rr.escape_entity_path_part(link)}",
                indexes=[rr.TimeColumn("time", duration=np.asarray(times, dtype=float))],
                columns=rr.Transform3D.columns(translation=trans[:, j], quaternion=quats[:, j]),
            )

    return draw


def write_crawl_replay(
    path: str | Path,
    robot: Any,
    terrain: BlockTerrain,
    result: CrawlResult,
    *,
    every: int = 5,
    max_triangles: int | None = None,
) -> Path:
    """:func:`write_crawl_rrd` with the robot drawn by its visual shapes (module docstring)."""
    drawer = robot_drawer(robot, max_triangles)
    return write_crawl_rrd(path, robot, terrain, result, every=every, robot_drawer=drawer)
