"""The robot in the replay: its motion over the ``time`` timeline, and its ghost at a goal state.

* planar chains (pendulum, acrobot, arms up to 1500 links): one ``LineStrips2D``
  ``world/robot/links`` of link radius ``robot.link_radius``, from the chain's closed-form
  forward kinematics;
* the car: its oriented footprint and heading ``world/robot/body``;
* any other (URDF) robot in 3D: one entity per link ``world/robot/<link>`` animated by
  ``Transform3D`` (the link frame's world pose from Pinocchio's forward kinematics), with its
  shapes as static children placed in the link frame: the link's URDF ``<visual>`` geometry (with
  its material colour) when it has some and every piece of it can be read, else its
  ``<collision>`` shapes. Mesh URIs are resolved by the robot's own resolver
  (:func:`~ompl_taskspace.replay.meshes.resolve_mesh`), as for the collision geometry.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.geometry import flip, quaternion, rectangle
from ompl_taskspace.replay.meshes import load_mesh, resolve_mesh
from ompl_taskspace.replay.style import GHOST_COLOR, LINE, ROBOT_COLOR

if TYPE_CHECKING:
    from ompl_taskspace.replay.recording import Recording
    from ompl_taskspace.robots.robot import CollisionShape

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


def log_robot_motion(out: Recording, times: FloatArray, states: FloatArray) -> None:
    """The robot at every ``(times[i], states[i])``."""
    robot = out.robot
    if robot.chain is not None:
        _chain(out, times, states)
    elif "footprint" in robot.metadata:
        _car(out, times, states)
    else:
        _robot_3d(out, times, states)


def log_ghost(out: Recording, x: FloatArray) -> None:
    """The robot at state ``x``, static and translucent, under ``world/goal/robot``."""
    rr = out.rr
    robot = out.robot
    if robot.chain is not None:
        pts = _chain_strips(out, x)[0]
        out.log("world/goal/robot", rr.LineStrips2D([pts], radii=_link_radius(out), colors=[GHOST_COLOR]), static=True)
    elif "footprint" in robot.metadata:
        out.log(
            "world/goal/robot", rr.LineStrips2D(_car_outline(out, x), radii=LINE, colors=[GHOST_COLOR]), static=True
        )
    else:
        shapes, frames = _shapes(out)
        _log_shapes(out, "world/goal/robot", shapes, GHOST_COLOR)
        trans, quats = _poses(out, x, frames)
        for j, link in enumerate(frames):
            out.log(
                f"world/goal/robot/{rr.escape_entity_path_part(link)}",
                rr.Transform3D(translation=trans[0, j], quaternion=rr.Quaternion(xyzw=quats[0, j])),
                static=True,
            )


# ---------------------------------------------------------------------------- planar chains
def _chain_strips(out: Recording, states: FloatArray) -> FloatArray:
    """The chain's joint points ``(N, links + 1, 2)`` at each state, flipped for the screen."""
    chain = out.robot.chain
    assert chain is not None
    return flip(chain.points(np.atleast_2d(states)[:, : chain.n_links]))


def _link_radius(out: Recording) -> float:
    return out.robot.link_radius if out.robot.link_radius > 0 else LINE


def _chain(out: Recording, times: FloatArray, states: FloatArray) -> None:
    rr = out.rr
    points = _chain_strips(out, states)
    radius = _link_radius(out)
    for t, pts in zip(times, points, strict=True):
        out.rec.set_time("time", duration=float(t))
        out.log("world/robot/links", rr.LineStrips2D([pts], radii=radius, colors=[ROBOT_COLOR]))
    out.rec.reset_time()


# ---------------------------------------------------------------------------- the car
def _car_outline(out: Recording, state: FloatArray) -> list[FloatArray]:
    """The car's footprint at ``(x, y, theta)`` and a heading line from its centre, half its length long."""
    length, width = out.robot.metadata["footprint"]
    x, y, theta = (float(v) for v in state[:3])
    body = rectangle(np.array([x, y]), (length / 2, width / 2), theta)
    heading = np.array([[x, y], [x + 0.5 * length * math.cos(theta), y + 0.5 * length * math.sin(theta)]])
    return [flip(body), flip(heading)]


def _car(out: Recording, times: FloatArray, states: FloatArray) -> None:
    rr = out.rr
    for t, x in zip(times, np.atleast_2d(states), strict=True):
        out.rec.set_time("time", duration=float(t))
        out.log("world/robot/body", rr.LineStrips2D(_car_outline(out, x), radii=LINE, colors=[ROBOT_COLOR]))
    out.rec.reset_time()


# ---------------------------------------------------------------------------- 3D robots
def _mesh(out: Recording, shape: CollisionShape, quiet: bool = False) -> Any:
    """The loaded mesh of a mesh shape (cached per file and scale for the file being written), or None."""
    cache = out.meshes
    mesh_file = resolve_mesh(out.robot, shape.mesh_path or "")
    if mesh_file is None:
        return None
    key = (mesh_file, tuple(shape.size))
    if key not in cache:
        cache[key] = load_mesh(mesh_file, shape.size, quiet=quiet)
    return cache[key]


def _drawn_shapes(out: Recording) -> list[CollisionShape]:
    """Per link, its visual shapes when it has some and all can be drawn, else its collision shapes."""
    robot = out.robot
    collision = robot.collision_shapes()
    visual = robot.visual_shapes() if hasattr(robot, "visual_shapes") else []
    links: dict[str, None] = dict.fromkeys(s.link for s in [*visual, *collision])
    fallback: list[str] = []
    shapes: list[CollisionShape] = []
    for link in links:
        vis = [s for s in visual if s.link == link]
        if vis and all(s.kind != "mesh" or _mesh(out, s, quiet=True) is not None for s in vis):
            shapes += vis
            continue
        if vis:
            fallback.append(link)
        shapes += [s for s in collision if s.link == link]
    if fallback:
        log.warning(
            "replay: the visual meshes of %d links (%s) cannot be read; their collision shapes are drawn "
            "(COLLADA .dae files need the pycollada package)",
            len(fallback),
            ", ".join(fallback),
        )
    return shapes


def _shapes(out: Recording) -> tuple[list[CollisionShape], dict[str, int]]:
    """The shapes drawn (:func:`_drawn_shapes`) and the Pinocchio frame of each link that has some."""
    from ompl_taskspace.core.exceptions import UnknownNameError

    shapes = _drawn_shapes(out)
    frames: dict[str, int] = {}
    kept: list[CollisionShape] = []
    for s in shapes:
        if s.link not in frames:
            try:
                frames[s.link] = out.robot.frame_id(s.link)
            except UnknownNameError:
                log.warning("replay: link '%s' has no Pinocchio frame; its shapes are not drawn", s.link)
                continue
        kept.append(s)
    return kept, frames


def material_color(rgba: Sequence[float], alpha: int) -> tuple[int, int, int, int]:
    """A URDF material colour (components in [0, 1]) as 8-bit RGB with the given alpha."""
    r, g, b = (int(round(255 * min(max(v, 0.0), 1.0))) for v in rgba[:3])
    return (r, g, b, alpha)


def shape_archetype(
    rr: Any,
    shape: CollisionShape,
    color: tuple[int, int, int, int],
    mesh: Callable[[CollisionShape], tuple[Any, Any, Any] | None],
) -> Any:
    """The Rerun archetype of one shape, or None when its mesh cannot be drawn.

    Args:
        rr: The ``rerun`` module.
        shape: A collision or visual shape.
        color: Its colour (RGBA, 8 bit).
        mesh: Loads a mesh shape's vertex positions, triangle indices and normals (None: not found).
    """
    if shape.kind == "box":
        return rr.Boxes3D(half_sizes=[np.asarray(shape.size) / 2], colors=[color], fill_mode="Solid")
    if shape.kind == "cylinder":
        return rr.Cylinders3D(lengths=[shape.size[1]], radii=[shape.size[0]], colors=[color], fill_mode="Solid")
    if shape.kind == "sphere":
        return rr.Ellipsoids3D(half_sizes=[[shape.size[0]] * 3], colors=[color], fill_mode="Solid")
    loaded = mesh(shape)
    if loaded is None:
        return None
    return rr.Mesh3D(
        vertex_positions=loaded[0], triangle_indices=loaded[1], vertex_normals=loaded[2], albedo_factor=color
    )


def _log_shapes(
    out: Recording, root: str, shapes: list[CollisionShape], color: tuple[int, int, int, int], own_colors: bool = False
) -> None:
    """Each shape, static, at ``<root>/<link>/<kind><i>`` with its placement in the link frame.

    With ``own_colors``, a shape with a material colour (a visual shape) is drawn in it.
    """
    rr = out.rr
    for i, s in enumerate(shapes):
        c = material_color(s.color, color[3]) if own_colors and s.color is not None else color
        archetype = shape_archetype(rr, s, c, lambda shape: _mesh(out, shape))
        if archetype is None:
            continue
        placement = rr.Transform3D(
            translation=s.placement[:3, 3], quaternion=rr.Quaternion(xyzw=quaternion(s.placement[:3, :3]))
        )
        path = f"{root}/{rr.escape_entity_path_part(s.link)}/{rr.escape_entity_path_part(f'{s.kind}{i}')}"
        out.log(path, placement, archetype, static=True)


def _poses(out: Recording, states: FloatArray, frames: dict[str, int]) -> tuple[FloatArray, FloatArray]:
    """World translations ``(T, L, 3)`` and quaternions ``(T, L, 4)`` of the links in ``frames``."""
    import pinocchio as pin

    robot = out.robot
    model = robot.model
    data = robot.new_data()
    ids = list(frames.values())
    states = np.atleast_2d(states)
    trans = np.zeros((len(states), len(ids), 3))
    quats = np.zeros((len(states), len(ids), 4))
    for k, x in enumerate(states):
        pin.framesForwardKinematics(model, data, robot.q_from_x(x))
        for j, fid in enumerate(ids):
            oMf = data.oMf[fid]
            trans[k, j] = oMf.translation
            quats[k, j] = quaternion(oMf.rotation)
    return trans, quats


def _robot_3d(out: Recording, times: FloatArray, states: FloatArray) -> None:
    rr = out.rr
    shapes, frames = _shapes(out)
    _log_shapes(out, "world/robot", shapes, ROBOT_COLOR, own_colors=True)
    trans, quats = _poses(out, states, frames)
    for j, link in enumerate(frames):
        path = f"world/robot/{rr.escape_entity_path_part(link)}"
        out.columns(path, times, rr.Transform3D.columns(translation=trans[:, j], quaternion=quats[:, j]))
