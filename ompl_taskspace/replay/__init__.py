"""Replay files for the Rerun viewer: a problem, a planned motion and a planner's tree in one ``.rrd``.

:func:`write_rrd` writes the file with no viewer running, through a
``rerun.RecordingStream`` of its own (never Rerun's global recording), so that one process can
write many files without one leaking into the next. :func:`open_viewer` opens the viewer on a
file where one can start, and otherwise says where the file is and how to open it.

What is drawn (entity paths in the file):

==============================  ===============================================================
``world/obstacles/<name>``      the world's obstacles (static)
``world/goal``                  a task-space goal: disc (2D) or sphere (3D) of ``goal.radius``
                                around ``goal.center``; a state goal of a drawable robot: the goal
                                configuration, ghosted, under ``world/goal/robot``
``world/robot/...``             the robot over the timeline ``time`` [s]: planar chains
                                (pendulum, acrobot, arms up to 1500 links) as one
                                ``LineStrips2D`` ``world/robot/links`` of link radius
                                ``robot.link_radius``; the car as its oriented footprint
                                ``world/robot/body``; any other (URDF) robot in 3D, one entity per
                                link ``world/robot/<link>`` animated by ``Transform3D`` with its
                                URDF collision shapes as static children
``<canvas>/path``, ``/point``   the path in the task space (end-effector trace) when the problem
                                has one, else in the first two state coordinates, and the current
                                point over time
``<canvas>/tree``               the planner's tree edges (:class:`TreeSnapshot`), with its
                                reachable sets as points under ``<canvas>/tree/reachable``
``<canvas>/samples``            the planner's task-space samples
``controls``                    the controls, one scalar series per input (piecewise constant)
``info``                        a text document: problem, parameters, trajectory, extras
==============================  ===============================================================

``<canvas>`` is where task-space (or state-space) values are drawn:

* ``world/task``: task spaces that are positions in the world (the planar arm's end effector,
  a URDF frame position), drawn over the robot;
* ``world/trace``: the car, whose first two state coordinates are its position in the plane;
* ``state_space``: a phase portrait of the first two state coordinates when the problem has no
  task space (the pendulum's ``(theta, omega)``), with the state bounds and the goal region;
  edges that wrap across ``+-pi`` are split at the boundary instead of crossing the plot;
* ``task_space``: any other task space (its first two or three coordinates).

Rerun's 2D views have their y axis pointing down (rerun-io/rerun#1387: view coordinates are
ignored in 2D), so every 2D point ``(u, w)`` is logged as ``(u, -w)``: up in the robot's plane (or
a larger velocity in the phase portrait) is up on the screen, and the values the viewer shows
when hovering have the sign of their second coordinate flipped.
"""

from __future__ import annotations

import json
import logging
import math
import os
import shlex
import shutil
import subprocess
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.problem import StateGoal, TaskGoal
from ompl_taskspace.robots.planar_kinematics import PLANES

if TYPE_CHECKING:
    import rerun as rr

    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.core.world import Obstacle
    from ompl_taskspace.robots.robot import CollisionShape, Robot
    from ompl_taskspace.trajectory import Trajectory

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")

# colours (RGBA)
ROBOT_COLOR = (70, 130, 220, 255)
GHOST_COLOR = (60, 190, 90, 90)
GOAL_COLOR = (60, 190, 90, 200)
OBSTACLE_COLOR = (150, 150, 150, 255)
PATH_COLOR = (230, 80, 60, 255)
TREE_COLOR = (170, 170, 170, 160)
REACHABLE_COLOR = (120, 200, 230, 200)
SAMPLE_COLOR = (250, 170, 40, 220)
BOUNDS_COLOR = (110, 110, 110, 255)

#: line and point sizes in UI points (Rerun reads negative radii as UI points)
THIN = -0.6
LINE = -1.2
POINT = -1.8
CIRCLE_SEGMENTS = 64


# ---------------------------------------------------------------------------- tree snapshot
@dataclass(frozen=True)
class TreeSnapshot:
    """A planner's tree, for drawing.

    Attributes:
        states: ``(M, n)`` states of the nodes.
        parents: ``(M,)`` index of each node's parent, ``-1`` for the root(s).
        task: Optional ``(M, p)`` task-space values of the nodes (computed with the problem's
            task space when omitted).
        reachable: Optional ``(M, k, n)`` states of each node's reachable set (RG-RRT).
    """

    states: FloatArray
    parents: NDArray[np.intp]
    task: FloatArray | None = None
    reachable: FloatArray | None = None

    def __post_init__(self) -> None:
        states = np.asarray(self.states, dtype=float)
        if states.ndim != 2 or states.shape[0] == 0:
            raise InvalidValueError("tree.states", states.shape, "an (M, n) array with M >= 1 nodes")
        m = states.shape[0]
        parents = np.asarray(self.parents)
        if parents.shape != (m,) or not np.issubdtype(parents.dtype, np.integer):
            raise InvalidValueError("tree.parents", parents.shape, f"({m},) integer parent indices")
        parents = parents.astype(np.intp)
        if np.any((parents < -1) | (parents >= m)) or np.any(parents == np.arange(m)):
            raise InvalidValueError("tree.parents", "out-of-range or self indices", f"-1 or a node index in [0, {m})")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "parents", parents)
        if self.task is not None:
            task = np.asarray(self.task, dtype=float)
            if task.ndim != 2 or task.shape[0] != m:
                raise InvalidValueError("tree.task", task.shape, f"an ({m}, p) array")
            object.__setattr__(self, "task", task)
        if self.reachable is not None:
            reach = np.asarray(self.reachable, dtype=float)
            if reach.ndim != 3 or reach.shape[0] != m or reach.shape[2] != states.shape[1]:
                raise InvalidValueError("tree.reachable", reach.shape, f"an ({m}, k, {states.shape[1]}) array")
            object.__setattr__(self, "reachable", reach)

    def __len__(self) -> int:
        return int(self.states.shape[0])

    def edges(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(parent, child)`` node indices of every edge."""
        child = np.flatnonzero(self.parents >= 0)
        return self.parents[child], child


# ---------------------------------------------------------------------------- canvases
@dataclass
class _Canvas:
    """Where values of one space (task space or state space) are drawn.

    Attributes:
        prefix: Entity path prefix (``world/task``, ``world/trace``, ``state_space``, ``task_space``).
        dim: 2 or 3 (drawing dimension).
        embed: Values ``(N, k)`` -> drawing coordinates ``(N, dim)`` (y flipped in 2D).
        angles: For state-space canvases, which of the drawn coordinates are angles in [-pi, pi).
        in_world: Whether the coordinates are world coordinates (drawn over the robot).
        values: ``"task"`` (task-space values) or ``"state"`` (full states).
        width: Expected number of value columns (None: any).
    """

    prefix: str
    dim: int
    embed: Callable[[FloatArray], FloatArray]
    angles: NDArray[np.bool_] | None = None
    in_world: bool = False
    values: str = "task"
    width: int | None = None

    @property
    def root(self) -> str:
        return self.prefix.split("/")[0]


def _flip(uv: FloatArray) -> FloatArray:
    out = np.array(uv, dtype=float, copy=True)
    out[..., 1] *= -1.0
    return out


def _first_two(x: FloatArray) -> FloatArray:
    x = np.atleast_2d(np.asarray(x, dtype=float))
    out = np.zeros((x.shape[0], 2))
    k = min(2, x.shape[1])
    out[:, :k] = x[:, :k]
    return _flip(out)


def _generic(p: int) -> _Canvas:
    """A ``task_space`` canvas for task spaces that are not world positions."""
    if p >= 3:
        return _Canvas("task_space", 3, lambda y: np.atleast_2d(y)[:, :3].astype(float), width=p)
    return _Canvas("task_space", 2, _first_two, width=p)


def _is_planar(robot: Robot) -> bool:
    return robot.chain is not None or "footprint" in robot.metadata


def _task_canvas(problem: Problem) -> _Canvas | None:
    from ompl_taskspace.spaces.task_space import FramePosition, PlanarEndEffector

    ts = problem.task_space
    if ts is None:
        return None
    robot = problem.robot
    p = ts.dimension
    if isinstance(ts, PlanarEndEffector) and robot.chain is not None:
        return _Canvas("world/task", 2, lambda y: _flip(np.atleast_2d(y)), in_world=True, width=2)
    if isinstance(ts, FramePosition):
        axes = [int(a) for a in ts.axes]
        if _is_planar(robot):
            plane_axes = list(PLANES[robot.plane or "xy"])
            if axes == plane_axes:
                return _Canvas("world/task", 2, lambda y: _flip(np.atleast_2d(y)), in_world=True, width=2)
            return _generic(p)

        def embed(y: FloatArray) -> FloatArray:
            y = np.atleast_2d(np.asarray(y, dtype=float))
            out = np.zeros((y.shape[0], 3))
            out[:, axes] = y
            return out

        return _Canvas("world/task", 3, embed, in_world=True, width=p)
    return _generic(p)


def _state_canvas(problem: Problem) -> _Canvas:
    if "footprint" in problem.robot.metadata:
        return _Canvas("world/trace", 2, _first_two, in_world=True, values="state")
    mask = np.zeros(2, dtype=bool)
    k = min(2, problem.layout.dim)
    mask[:k] = problem.layout.angle_mask[:k]
    return _Canvas("state_space", 2, _first_two, angles=mask, values="state")


# ---------------------------------------------------------------------------- geometry helpers
def _wrap(a: FloatArray) -> FloatArray:
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


def _split_wrapped_segments(a: FloatArray, b: FloatArray, angles: NDArray[np.bool_]) -> FloatArray:
    """Segments ``a[i] -> b[i]`` in a space with angle coordinates, split where they wrap.

    An edge between two states is drawn the short way round: with ``d = wrap(b - a)`` on the
    angle coordinates, the motion is ``a + t d`` for ``t`` in [0, 1]. Where an angle leaves
    [-pi, pi) at ``t*`` (``a_i + t* d_i = +-pi``), the segment is cut there and the rest is
    shifted by ``-+2 pi``, so no line runs across the whole plot.

    Args:
        a, b: ``(E, k)`` segment ends.
        angles: ``(k,)`` mask of the angle coordinates.

    Returns:
        ``(E', 2, k)`` segments, ``E' >= E``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape[0] == 0:
        return np.zeros((0, 2, a.shape[1]))
    d = b - a
    mask = np.asarray(angles, dtype=bool)
    if not mask.any():
        return np.stack((a, b), axis=1)
    d[:, mask] = _wrap(d[:, mask])
    end = a + d
    crossing = np.any((end[:, mask] < -math.pi) | (end[:, mask] >= math.pi), axis=1)
    simple = np.stack((a[~crossing], b[~crossing]), axis=1)
    pieces: list[FloatArray] = [simple]
    for i in np.flatnonzero(crossing):
        ts = [0.0, 1.0]
        for j in np.flatnonzero(mask):
            if d[i, j] == 0.0:
                continue
            bound = math.pi if d[i, j] > 0 else -math.pi
            t = (bound - a[i, j]) / d[i, j]
            if 0.0 < t < 1.0:
                ts.append(float(t))
        ts.sort()
        for t0, t1 in zip(ts[:-1], ts[1:], strict=True):
            p0 = a[i] + t0 * d[i]
            p1 = a[i] + t1 * d[i]
            mid = 0.5 * (p0 + p1)
            shift = np.zeros_like(mid)
            shift[mask] = _wrap(mid[mask]) - mid[mask]
            pieces.append(np.stack((p0 + shift, p1 + shift))[None])
    return np.concatenate(pieces, axis=0)


def _circle(center: FloatArray, radius: float, n: int = CIRCLE_SEGMENTS) -> FloatArray:
    t = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.asarray(center, dtype=float) + radius * np.stack((np.cos(t), np.sin(t)), axis=1)


def _rectangle(center: FloatArray, half: tuple[float, float], yaw: float) -> FloatArray:
    """Closed outline (5 points) of a rectangle with half sizes ``half`` rotated by ``yaw``."""
    hu, hw = half
    corners = np.array([[hu, hw], [-hu, hw], [-hu, -hw], [hu, -hw], [hu, hw]])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(center, dtype=float) + corners @ np.array([[c, s], [-s, c]])


def _convex_hull(points: FloatArray) -> FloatArray:
    """Closed convex hull outline of 2D points (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=float).round(12), axis=0)
    if len(pts) < 3:
        return np.vstack((pts, pts[:1]))

    def cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[FloatArray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[FloatArray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    return np.vstack((hull, hull[:1]))


def _quaternion(R: FloatArray) -> FloatArray:
    """Unit quaternion ``(x, y, z, w)`` of a rotation matrix."""
    import pinocchio as pin

    return np.array(pin.Quaternion(np.asarray(R, dtype=float)).coeffs(), dtype=float)


def _load_mesh(path: str, scale: tuple[float, ...]) -> tuple[FloatArray, NDArray[np.int64], FloatArray] | None:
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


def _resolve_mesh(robot: Robot, filename: str) -> str | None:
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


# ---------------------------------------------------------------------------- the writer
class _Writer:
    """Logs one problem (and its motion, tree, samples) into a recording stream."""

    def __init__(self, rec: rr.RecordingStream, problem: Problem) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.problem = problem
        self.robot = problem.robot
        self.planar = _is_planar(problem.robot)

    # ------------------------------------------------------------- low level
    def log(self, path: str, *archetypes: Any, static: bool = False) -> None:
        self.rec.log(path, *archetypes, static=static, strict=True)

    def columns(self, path: str, times: FloatArray, columns: Any) -> None:
        rr = self.rr
        self.rec.send_columns(
            path, indexes=[rr.TimeColumn("time", duration=np.asarray(times))], columns=columns, strict=True
        )

    def canvas_strips(self, canvas: _Canvas, strips: Any, **kw: Any) -> Any:
        rr = self.rr
        return rr.LineStrips2D(strips, **kw) if canvas.dim == 2 else rr.LineStrips3D(strips, **kw)

    def canvas_points(self, canvas: _Canvas, points: FloatArray, **kw: Any) -> Any:
        rr = self.rr
        return rr.Points2D(points, **kw) if canvas.dim == 2 else rr.Points3D(points, **kw)

    # ------------------------------------------------------------- world
    def world(self) -> None:
        rr = self.rr
        if not self.planar:
            self.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        world = self.problem.world
        if not world.obstacles:
            return
        needs_pose = not self.planar or not world.all_planar
        poses = [pose for _, _, pose in world.coal_objects()] if needs_pose else [None] * len(world.obstacles)
        for ob, pose in zip(world.obstacles, poses, strict=True):
            path = f"world/obstacles/{rr.escape_entity_path_part(ob.name)}"
            if self.planar:
                self._obstacle_2d(path, ob, pose)
            else:
                self._obstacle_3d(path, ob, pose)

    def _obstacle_2d(self, path: str, ob: Obstacle, pose: Any) -> None:
        rr = self.rr
        if ob.kind == "circle":
            self.log(
                path,
                rr.Ellipses2D(
                    centers=_flip(np.array([[ob["u"], ob["w"]]])),
                    half_sizes=[[ob["r"], ob["r"]]],
                    colors=[OBSTACLE_COLOR],
                    line_radii=LINE,
                ),
                static=True,
            )
            return
        outline: FloatArray | None
        if ob.kind == "rect":
            outline = _rectangle(np.array([ob["u"], ob["w"]]), (ob["su"] / 2, ob["sw"] / 2), ob["yaw"])
        else:  # a 3D obstacle in a planar scene: its silhouette on the plane
            outline = self._silhouette(ob, pose)
            if outline is None:
                return
        self.log(path, rr.LineStrips2D([_flip(outline)], colors=[OBSTACLE_COLOR], radii=LINE), static=True)

    def _silhouette(self, ob: Obstacle, pose: Any) -> FloatArray | None:
        a, b = PLANES[self.robot.plane or "xy"]
        R = np.asarray(pose.rotation)
        p = np.asarray(pose.translation)
        if ob.kind == "sphere":
            return _circle(p[[a, b]], ob["r"])
        if ob.kind == "box":
            h = np.array([ob["sx"], ob["sy"], ob["sz"]]) / 2
            local = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float) * h
        elif ob.kind == "cylinder":
            t = np.linspace(0.0, 2 * math.pi, 33)[:-1]
            ring = np.stack((ob["r"] * np.cos(t), ob["r"] * np.sin(t)), axis=1)
            local = np.vstack([np.column_stack((ring, np.full(len(t), z))) for z in (-ob["h"] / 2, ob["h"] / 2)])
        else:  # mesh
            mesh_file = self._world_mesh_path(ob)
            loaded = _load_mesh(mesh_file, (ob["scale"],) * 3) if mesh_file else None
            if loaded is None:
                return None
            local = loaded[0]
        world_pts = local @ R.T + p
        return _convex_hull(world_pts[:, [a, b]])

    def _world_mesh_path(self, ob: Obstacle) -> str | None:
        path = Path(ob["file"])
        base = self.problem.world.base_dir
        if not path.is_absolute() and base:
            path = Path(base) / path
        if not path.is_file():
            log.warning("replay: mesh obstacle file %s not found; not drawn", path)
            return None
        return str(path)

    def _obstacle_3d(self, path: str, ob: Obstacle, pose: Any) -> None:
        rr = self.rr
        extrusion = self.problem.world.extrusion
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
            mesh_file = self._world_mesh_path(ob)
            loaded = _load_mesh(mesh_file, (ob["scale"],) * 3) if mesh_file else None
            if loaded is None:
                return
            shape = rr.Mesh3D(
                vertex_positions=loaded[0],
                triangle_indices=loaded[1],
                vertex_normals=loaded[2],
                albedo_factor=OBSTACLE_COLOR,
            )
        transform = rr.Transform3D(
            translation=np.asarray(pose.translation), quaternion=rr.Quaternion(xyzw=_quaternion(pose.rotation))
        )
        self.log(path, transform, shape, static=True)

    # ------------------------------------------------------------- robot
    def robot_motion(self, times: FloatArray, states: FloatArray) -> None:
        """The robot at every ``(times[i], states[i])``."""
        robot = self.robot
        if robot.chain is not None:
            self._chain(times, states)
        elif "footprint" in robot.metadata:
            self._car(times, states)
        else:
            self._robot_3d(times, states)

    def _chain_strips(self, states: FloatArray) -> FloatArray:
        chain = self.robot.chain
        assert chain is not None
        return _flip(chain.points(np.atleast_2d(states)[:, : chain.n_links]))

    def _link_radius(self) -> float:
        return self.robot.link_radius if self.robot.link_radius > 0 else LINE

    def _chain(self, times: FloatArray, states: FloatArray) -> None:
        rr = self.rr
        points = self._chain_strips(states)
        radius = self._link_radius()
        for t, pts in zip(times, points, strict=True):
            self.rec.set_time("time", duration=float(t))
            self.log("world/robot/links", rr.LineStrips2D([pts], radii=radius, colors=[ROBOT_COLOR]))
        self.rec.reset_time()

    def _car_outline(self, state: FloatArray) -> list[FloatArray]:
        length, width = self.robot.metadata["footprint"]
        x, y, theta = (float(v) for v in state[:3])
        body = _rectangle(np.array([x, y]), (length / 2, width / 2), theta)
        heading = np.array([[x, y], [x + 0.5 * length * math.cos(theta), y + 0.5 * length * math.sin(theta)]])
        return [_flip(body), _flip(heading)]

    def _car(self, times: FloatArray, states: FloatArray) -> None:
        rr = self.rr
        for t, x in zip(times, np.atleast_2d(states), strict=True):
            self.rec.set_time("time", duration=float(t))
            self.log("world/robot/body", rr.LineStrips2D(self._car_outline(x), radii=LINE, colors=[ROBOT_COLOR]))
        self.rec.reset_time()

    def _shapes(self) -> tuple[list[CollisionShape], dict[str, int]]:
        """The drawable collision shapes and the Pinocchio frame of each link that has some."""
        from ompl_taskspace.core.exceptions import UnknownNameError

        shapes = self.robot.collision_shapes()
        frames: dict[str, int] = {}
        kept: list[CollisionShape] = []
        for s in shapes:
            if s.link not in frames:
                try:
                    frames[s.link] = self.robot.frame_id(s.link)
                except UnknownNameError:
                    log.warning("replay: link '%s' has no Pinocchio frame; its shapes are not drawn", s.link)
                    continue
            kept.append(s)
        return kept, frames

    def _shape_archetype(self, shape: CollisionShape, color: tuple[int, int, int, int]) -> Any:
        rr = self.rr
        if shape.kind == "box":
            return rr.Boxes3D(half_sizes=[np.asarray(shape.size) / 2], colors=[color], fill_mode="Solid")
        if shape.kind == "cylinder":
            return rr.Cylinders3D(lengths=[shape.size[1]], radii=[shape.size[0]], colors=[color], fill_mode="Solid")
        if shape.kind == "sphere":
            return rr.Ellipsoids3D(half_sizes=[[shape.size[0]] * 3], colors=[color], fill_mode="Solid")
        mesh_file = _resolve_mesh(self.robot, shape.mesh_path or "")
        if mesh_file is None:
            log.warning("replay: mesh %s of link '%s' not found; not drawn", shape.mesh_path, shape.link)
            return None
        loaded = _load_mesh(mesh_file, shape.size)
        if loaded is None:
            return None
        return rr.Mesh3D(
            vertex_positions=loaded[0], triangle_indices=loaded[1], vertex_normals=loaded[2], albedo_factor=color
        )

    def _log_shapes(self, root: str, shapes: list[CollisionShape], color: tuple[int, int, int, int]) -> None:
        rr = self.rr
        for i, s in enumerate(shapes):
            archetype = self._shape_archetype(s, color)
            if archetype is None:
                continue
            placement = rr.Transform3D(
                translation=s.placement[:3, 3], quaternion=rr.Quaternion(xyzw=_quaternion(s.placement[:3, :3]))
            )
            path = f"{root}/{rr.escape_entity_path_part(s.link)}/{rr.escape_entity_path_part(f'{s.kind}{i}')}"
            self.log(path, placement, archetype, static=True)

    def _poses(self, states: FloatArray, frames: dict[str, int]) -> tuple[FloatArray, FloatArray]:
        """World translations ``(T, L, 3)`` and quaternions ``(T, L, 4)`` of the links in ``frames``."""
        import pinocchio as pin

        robot = self.robot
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
                quats[k, j] = _quaternion(oMf.rotation)
        return trans, quats

    def _robot_3d(self, times: FloatArray, states: FloatArray) -> None:
        rr = self.rr
        shapes, frames = self._shapes()
        self._log_shapes("world/robot", shapes, ROBOT_COLOR)
        trans, quats = self._poses(states, frames)
        for j, link in enumerate(frames):
            path = f"world/robot/{rr.escape_entity_path_part(link)}"
            self.columns(path, times, rr.Transform3D.columns(translation=trans[:, j], quaternion=quats[:, j]))

    def ghost(self, x: FloatArray) -> None:
        """The robot at state ``x``, static and translucent, under ``world/goal/robot``."""
        rr = self.rr
        robot = self.robot
        if robot.chain is not None:
            pts = self._chain_strips(x)[0]
            self.log(
                "world/goal/robot", rr.LineStrips2D([pts], radii=self._link_radius(), colors=[GHOST_COLOR]), static=True
            )
        elif "footprint" in robot.metadata:
            self.log(
                "world/goal/robot", rr.LineStrips2D(self._car_outline(x), radii=LINE, colors=[GHOST_COLOR]), static=True
            )
        else:
            shapes, frames = self._shapes()
            self._log_shapes("world/goal/robot", shapes, GHOST_COLOR)
            trans, quats = self._poses(x, frames)
            for j, link in enumerate(frames):
                self.log(
                    f"world/goal/robot/{rr.escape_entity_path_part(link)}",
                    rr.Transform3D(translation=trans[0, j], quaternion=rr.Quaternion(xyzw=quats[0, j])),
                    static=True,
                )

    # ------------------------------------------------------------- goal
    def goal(self, task: _Canvas | None, state: _Canvas) -> None:
        goal = self.problem.goal
        if isinstance(goal, TaskGoal):
            canvas = task if task is not None else _generic(goal.center.size)
            if canvas.width is not None and goal.center.size != canvas.width:
                return  # a goal in a task space of its own (not the one drawn): the info document states it
            path = "world/goal" if canvas.in_world else f"{canvas.prefix}/goal"
            self._ball(path, canvas, goal.center, goal.radius)
            return
        if isinstance(goal, StateGoal):
            weights = np.ones(goal.center.size) if goal.weights is None else np.asarray(goal.weights, dtype=float)
            # the car's ghost only when its heading counts (weight of theta > 0)
            if "footprint" not in self.robot.metadata or weights[2] > 0:
                self.ghost(goal.center)
            if task is None:
                self._state_region(state, goal)

    def _ball(self, path: str, canvas: _Canvas, center: FloatArray, radius: float) -> None:
        rr = self.rr
        c = canvas.embed(np.asarray(center, dtype=float)[None])[0]
        if canvas.dim == 2:
            self.log(
                path,
                rr.Ellipses2D(centers=[c], half_sizes=[[radius, radius]], colors=[GOAL_COLOR], line_radii=LINE),
                static=True,
            )
            return
        p = int(np.asarray(center).size)
        if p >= 3 or canvas.width is None:
            shape = rr.Ellipsoids3D(
                centers=[c], half_sizes=[[radius] * 3], colors=[GOAL_COLOR], fill_mode="MajorWireframe"
            )
        else:
            # a goal on fewer than 3 world axes is a cylinder (p = 2) or a slab (p = 1) in 3D
            ts = self.problem.task_space
            axes = [int(a) for a in getattr(ts, "axes", range(p))]
            free = [a for a in range(3) if a not in axes]
            extent = float(np.max(np.abs(np.concatenate(ts.bounds)))) if ts is not None else 1.0
            if p == 2:
                axis = np.zeros(3)
                axis[free[0]] = 1.0
                rot = _rotation_z_to(axis)
                shape = rr.Cylinders3D(
                    lengths=[2 * extent],
                    radii=[radius],
                    centers=[c],
                    quaternions=[rr.Quaternion(xyzw=_quaternion(rot))],
                    colors=[GOAL_COLOR],
                    fill_mode="MajorWireframe",
                )
            else:
                half = np.full(3, extent)
                half[axes[0]] = radius
                shape = rr.Boxes3D(centers=[c], half_sizes=[half], colors=[GOAL_COLOR], fill_mode="MajorWireframe")
        self.log(path, shape, static=True)

    def _state_region(self, canvas: _Canvas, goal: StateGoal) -> None:
        """The goal ball's section in the first two state coordinates (an ellipse)."""
        rr = self.rr
        layout = self.problem.layout
        k = min(2, layout.dim)
        weights = np.ones(layout.dim) if goal.weights is None else np.asarray(goal.weights, dtype=float)
        center = np.zeros(2)
        half = np.zeros(2)
        for i in range(k):
            if weights[i] > 0:
                center[i] = goal.center[i]
                half[i] = goal.radius / weights[i]
            else:  # free coordinate: the whole range
                center[i] = 0.5 * (layout.low[i] + layout.high[i])
                half[i] = 0.5 * (layout.high[i] - layout.low[i])
        if k == 1:
            half[1] = goal.radius
        centers = [center]
        mask = canvas.angles if canvas.angles is not None else np.zeros(2, dtype=bool)
        for i in (int(j) for j in np.flatnonzero(mask)):  # copies on the other side of +-pi
            if center[i] + half[i] > math.pi or center[i] - half[i] < -math.pi:
                shifted = center.copy()
                shifted[i] -= math.copysign(2 * math.pi, center[i])
                centers.append(shifted)
        path = "world/goal/region" if canvas.in_world else f"{canvas.prefix}/goal"
        self.log(
            path,
            rr.Ellipses2D(
                centers=_flip(np.array(centers)),
                half_sizes=[half] * len(centers),
                colors=[GOAL_COLOR],
                line_radii=LINE,
            ),
            static=True,
        )

    def state_bounds(self, canvas: _Canvas) -> None:
        if canvas.in_world:
            return
        layout = self.problem.layout
        lo = np.zeros(2)
        hi = np.zeros(2)
        k = min(2, layout.dim)
        lo[:k], hi[:k] = layout.low[:k], layout.high[:k]
        if not np.all(np.isfinite(np.concatenate((lo, hi)))):
            return
        outline = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]]])
        self.log(
            f"{canvas.prefix}/bounds",
            self.rr.LineStrips2D([_flip(outline)], colors=[BOUNDS_COLOR], radii=THIN),
            static=True,
        )

    # ------------------------------------------------------------- values in a canvas
    def values(self, canvas: _Canvas, states: FloatArray, task: FloatArray | None = None) -> FloatArray:
        """The values of ``states`` that ``canvas`` draws (task-space values or states)."""
        if canvas.values == "state":
            return np.atleast_2d(states)
        if task is not None:
            return np.atleast_2d(task)
        ts = self.problem.task_space
        assert ts is not None
        return ts.project_batch(np.atleast_2d(states))

    def segments(self, canvas: _Canvas, a: FloatArray, b: FloatArray) -> FloatArray:
        """Drawing segments ``(E, 2, dim)`` from values ``a[i]`` to ``b[i]``."""
        if canvas.values == "state" and canvas.angles is not None and canvas.angles.any():
            k = min(2, a.shape[1])
            a2 = np.zeros((len(a), 2))
            b2 = np.zeros((len(b), 2))
            a2[:, :k], b2[:, :k] = a[:, :k], b[:, :k]
            segs = _split_wrapped_segments(a2, b2, canvas.angles)
            return _flip(segs)
        pa = canvas.embed(a)
        pb = canvas.embed(b)
        return np.stack((pa, pb), axis=1)

    def path(self, canvas: _Canvas, times: FloatArray, values: FloatArray) -> None:
        rr = self.rr
        if len(values) >= 2:
            segs = self.segments(canvas, values[:-1], values[1:])
            if canvas.angles is not None and canvas.angles.any():
                strips: Any = segs
            else:
                strips = [canvas.embed(values)]
            self.log(
                f"{canvas.prefix}/path",
                self.canvas_strips(canvas, strips, radii=LINE, colors=[PATH_COLOR]),
                static=True,
            )
        points = canvas.embed(values)
        batch = rr.Points2D.columns if canvas.dim == 2 else rr.Points3D.columns
        self.columns(
            f"{canvas.prefix}/point",
            times,
            batch(positions=points, radii=[POINT] * len(points), colors=[PATH_COLOR] * len(points)),
        )

    def tree(self, canvas: _Canvas, tree: TreeSnapshot) -> None:
        values = self.values(canvas, tree.states, tree.task)
        parent, child = tree.edges()
        if len(child):
            segs = self.segments(canvas, values[parent], values[child])
            self.log(
                f"{canvas.prefix}/tree", self.canvas_strips(canvas, segs, radii=THIN, colors=[TREE_COLOR]), static=True
            )
        nodes = canvas.embed(values)
        self.log(
            f"{canvas.prefix}/tree/nodes",
            self.canvas_points(canvas, nodes, radii=THIN * 2, colors=[TREE_COLOR]),
            static=True,
        )
        if tree.reachable is not None and tree.reachable.shape[1] > 0:
            flat = tree.reachable.reshape(-1, tree.reachable.shape[2])
            pts = canvas.embed(self.values(canvas, flat))
            self.log(
                f"{canvas.prefix}/tree/reachable",
                self.canvas_points(canvas, pts, radii=THIN * 2, colors=[REACHABLE_COLOR]),
                static=True,
            )

    def samples(self, canvas: _Canvas, samples: FloatArray) -> None:
        pts = canvas.embed(samples)
        self.log(
            f"{canvas.prefix}/samples", self.canvas_points(canvas, pts, radii=POINT, colors=[SAMPLE_COLOR]), static=True
        )

    # ------------------------------------------------------------- controls and info
    def controls(self, trajectory: Trajectory) -> None:
        rr = self.rr
        k = len(trajectory)
        if k == 0:
            return
        names = list(self.problem.dynamics.control_names)
        m = trajectory.controls.shape[1]
        if len(names) != m:
            names = [f"u{i}" for i in range(m)]
        self.log("controls", rr.SeriesLines(names=names, interpolation_mode="StepAfter"), static=True)
        times = trajectory.times
        values = np.vstack((trajectory.controls, trajectory.controls[-1:]))  # hold the last control to the end
        self.columns("controls", times, rr.Scalars.columns(scalars=values))


def _rotation_z_to(axis: FloatArray) -> FloatArray:
    """A rotation taking +z onto the unit vector ``axis`` (one of the world axes here)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    s = float(np.linalg.norm(v))
    c = float(z @ axis)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / s**2)


def _info_text(
    problem: Problem,
    trajectory: Trajectory | None,
    tree: TreeSnapshot | None,
    samples: FloatArray | None,
    plain: Mapping[str, Any],
) -> str:
    lines = [f"# {problem.name}", "", problem.description or "", "", problem.summary(), ""]
    goal = problem.goal
    space = f"task space {type(goal.task_space).__name__}" if isinstance(goal, TaskGoal) else "state space"
    lines.append(f"goal: within {goal.radius:g} of {np.round(goal.center, 4).tolist()} in the {space}")
    if trajectory is not None:
        lines.append(
            f"trajectory: {len(trajectory)} segments, {trajectory.duration:g} s, propagation step {trajectory.step:g} s"
        )
    if tree is not None:
        lines.append(f"tree: {len(tree)} nodes")
    if samples is not None:
        lines.append(f"samples: {len(samples)}")
    if problem.params:
        lines += ["", "## parameters", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(problem.params.items())]
    if plain:
        lines += ["", "## extra", "", "```json", json.dumps(dict(plain), indent=2, default=str), "```"]
    return "\n".join(lines) + "\n"


def _blueprint(world_dim: int, canvases: list[_Canvas], has_controls: bool) -> Any:
    import rerun.blueprint as rrb

    world_view = rrb.Spatial2DView if world_dim == 2 else rrb.Spatial3DView
    side: list[Any] = []
    seen: set[str] = set()
    for c in canvases:
        if c.in_world or c.root in seen:
            continue
        seen.add(c.root)
        view = rrb.Spatial2DView if c.dim == 2 else rrb.Spatial3DView
        name = "state space (first two coordinates)" if c.root == "state_space" else "task space"
        side.append(view(origin=c.root, name=name))
    if has_controls:
        side.append(rrb.TimeSeriesView(origin="controls", name="controls"))
    side.append(rrb.TextDocumentView(origin="info", name="info"))
    return rrb.Blueprint(
        rrb.Horizontal(world_view(origin="world", name="world"), rrb.Vertical(*side), column_shares=[2, 1]),
        collapse_panels=False,
    )


def write_rrd(
    path: str | Path,
    problem: Problem,
    trajectory: Trajectory | None = None,
    *,
    tree: TreeSnapshot | None = None,
    samples: FloatArray | None = None,
    dense: bool = True,
    app_id: str = "ompl_taskspace",
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write a Rerun ``.rrd`` replay file of a problem and (optionally) a motion, tree and samples.

    No viewer is needed: the data go through a ``rerun.RecordingStream`` created here (not Rerun's
    global recording) into the file, which is complete when the function returns. See the module
    docstring for what is drawn and under which entity paths.

    Args:
        path: The ``.rrd`` file to write (parent directories are created; an existing file is replaced).
        problem: The problem (robot, world, goal, task space).
        trajectory: The motion to replay; without it the robot is drawn at the start state.
        tree: The planner's tree (node states, parents, optional task values and reachable sets).
        samples: ``(S, p)`` task-space samples of the planner (or ``(S, n)`` states when the
            problem has no task space: their first two coordinates are drawn).
        dense: Replay every propagation step (re-propagating each segment with
            ``problem.dynamics``) instead of the segment end states only.
        app_id: Rerun application id (the viewer groups recordings by it).
        extra: More to log: a Rerun archetype value is logged statically at its key (an entity
            path); any other value (text, numbers, dicts) is listed in the ``info`` document.

    Returns:
        The absolute path of the written file.

    Raises:
        InvalidValueError: A trajectory, tree or samples array of the wrong shape.
    """
    import rerun as rr

    p = Path(path).expanduser().resolve()
    layout = problem.layout
    if trajectory is not None and (trajectory.states.ndim != 2 or trajectory.states.shape[1] != layout.dim):
        raise InvalidValueError(
            "trajectory.states", trajectory.states.shape, f"(K + 1, {layout.dim}) states of problem '{problem.name}'"
        )
    if tree is not None and tree.states.shape[1] != layout.dim:
        raise InvalidValueError(
            "tree.states", tree.states.shape, f"(M, {layout.dim}) states of problem '{problem.name}'"
        )
    task_canvas = _task_canvas(problem)
    state_canvas = _state_canvas(problem)
    tree_canvas = task_canvas if task_canvas is not None else state_canvas
    if tree is not None and tree.task is not None and task_canvas is None:
        tree_canvas = _generic(tree.task.shape[1])
    if tree is not None and tree_canvas.values == "task" and tree.task is not None:
        if tree_canvas.width is not None and tree.task.shape[1] != tree_canvas.width:
            raise InvalidValueError("tree.task", tree.task.shape, f"(M, {tree_canvas.width}) task-space values")
    samples_canvas = None
    samples_arr = None
    if samples is not None:
        samples_arr = np.atleast_2d(np.asarray(samples, dtype=float))
        samples_canvas = tree_canvas
        width = samples_canvas.width
        if samples_canvas.values == "task" and width is not None and samples_arr.shape[1] != width:
            raise InvalidValueError("samples", samples_arr.shape, f"(S, {width}) task-space points")
        if samples_canvas.values == "state" and samples_arr.shape[1] < min(2, layout.dim):
            raise InvalidValueError("samples", samples_arr.shape, "(S, 2) points of the first two state coordinates")
    path_canvas = task_canvas if task_canvas is not None else state_canvas
    extra = dict(extra or {})
    archetypes = {k: v for k, v in extra.items() if hasattr(v, "as_component_batches")}
    plain = {k: v for k, v in extra.items() if k not in archetypes}

    # the motion
    if trajectory is None:
        times = np.zeros(1)
        states = np.asarray(problem.start, dtype=float)[None]
        task_values = None
    elif dense and len(trajectory):
        times, states = trajectory.dense(problem.dynamics)
        task_values = None
    else:
        times, states = trajectory.times, trajectory.states
        task_values = trajectory.task

    canvases = [c for c in (path_canvas, tree_canvas if tree is not None else None, samples_canvas) if c is not None]
    has_controls = trajectory is not None and len(trajectory) > 0
    world_dim = 2 if _is_planar(problem.robot) else 3

    rec = rr.RecordingStream(app_id, make_default=False, make_thread_default=False)
    p.parent.mkdir(parents=True, exist_ok=True)
    rec.save(p, default_blueprint=_blueprint(world_dim, canvases, has_controls))
    try:
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(problem.name)
        w = _Writer(rec, problem)
        w.log(
            "info",
            rr.TextDocument(
                _info_text(problem, trajectory, tree, samples_arr, plain), media_type=rr.MediaType.MARKDOWN
            ),
            static=True,
        )
        w.world()
        w.goal(task_canvas, state_canvas)
        if path_canvas.root == "state_space":
            w.state_bounds(path_canvas)
        w.robot_motion(times, states)
        values = w.values(path_canvas, states, task_values if path_canvas.values == "task" else None)
        w.path(path_canvas, times, values)
        if tree is not None:
            if tree_canvas.root == "state_space" and path_canvas.root != "state_space":
                w.state_bounds(tree_canvas)
            w.tree(tree_canvas, tree)
        if samples_canvas is not None and samples_arr is not None:
            w.samples(samples_canvas, samples_arr)
        if trajectory is not None:
            w.controls(trajectory)
        for key, value in archetypes.items():
            w.log(key, value, static=True)
        rec.flush()
    finally:
        rec.disconnect()
    log.info("replay: wrote %s (%d time steps)", p, len(times))
    return p


# ---------------------------------------------------------------------------- the viewer
def _viewer_command() -> list[str]:
    """The command that starts the Rerun viewer shipped with the ``rerun-sdk`` wheel."""
    exe = "rerun.exe" if sys.platform == "win32" else "rerun"
    beside = Path(sys.executable).parent / exe
    if beside.is_file():
        return [str(beside)]
    found = shutil.which("rerun")
    if found:
        return [found]
    return [sys.executable, "-m", "rerun_cli"]


def _no_display_reason() -> str | None:
    """Why no viewer window can open here, or None when a display seems available."""
    if sys.platform in ("win32", "darwin"):
        return None
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"


def open_viewer(path: str | Path, *, wait: float = 1.0) -> str:
    """Open the Rerun viewer on a replay file, or say where the file is and how to open it.

    The viewer is started in the background (``rerun FILE.rrd``) only where a window can open (on
    Linux: ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set); this function never waits for it to close
    and never raises because no viewer can start.

    Args:
        path: The ``.rrd`` file.
        wait: Seconds to watch the viewer for an immediate failure [s].

    Returns:
        One line for the user: that the viewer was opened, or where the file is and the
        command that opens it.

    Raises:
        InvalidValueError: ``path`` is not an existing file.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InvalidValueError(
            "replay file",
            str(p),
            "an existing .rrd file (write one with ompl_taskspace.replay.write_rrd or `ompl-taskspace plan ... --rrd FILE`)",
        )
    p = p.resolve()
    how = f"open it with: rerun {shlex.quote(str(p))}"
    reason = _no_display_reason()
    if reason is not None:
        return f"replay file: {p}; the viewer was not started: {reason}; {how}"
    command = [*_viewer_command(), str(p)]
    try:
        proc = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as exc:
        return f"replay file: {p}; the viewer could not start ({exc}); {how}"
    try:
        code = proc.wait(timeout=wait)
    except subprocess.TimeoutExpired:
        return f"opened the Rerun viewer on {p} (process {proc.pid})"
    if code != 0:
        return f"replay file: {p}; the viewer exited at once with code {code}; {how}"
    return f"handed {p} to the Rerun viewer"
