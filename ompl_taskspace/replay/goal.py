"""The goal in the replay (static), and the state bounds of a phase portrait.

A task-space goal is a disc (2D) or sphere (3D) of ``goal.radius`` around ``goal.center`` at
``world/goal`` (or ``<canvas>/goal``); on fewer than three world axes of a 3D robot it is a
cylinder (two axes) or a slab (one axis). A state goal of a drawable robot is the goal
configuration, ghosted, under ``world/goal/robot``; without a task space its region is also
drawn in the phase portrait of the first two state coordinates.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.problem import StateGoal, TaskGoal
from ompl_taskspace.replay.canvas import generic_canvas
from ompl_taskspace.replay.geometry import flip, quaternion, rotation_z_to
from ompl_taskspace.replay.robot import log_ghost
from ompl_taskspace.replay.style import BOUNDS_COLOR, GOAL_COLOR, LINE, THIN

if TYPE_CHECKING:
    from ompl_taskspace.replay.canvas import Canvas
    from ompl_taskspace.replay.recording import Recording

FloatArray = NDArray[np.float64]


def log_goal(out: Recording, task: Canvas | None, state: Canvas) -> None:
    """The problem's goal, in the task-space canvas ``task`` or around the robot and in ``state``."""
    goal = out.problem.goal
    if isinstance(goal, TaskGoal):
        canvas = task if task is not None else generic_canvas(goal.center.size)
        if canvas.width is not None and goal.center.size != canvas.width:
            return  # a goal in a task space of its own (not the one drawn): the info document states it
        path = "world/goal" if canvas.in_world else f"{canvas.prefix}/goal"
        _ball(out, path, canvas, goal.center, goal.radius)
        return
    if isinstance(goal, StateGoal):
        weights = np.ones(goal.center.size) if goal.weights is None else np.asarray(goal.weights, dtype=float)
        # the car's ghost only when its heading counts (weight of theta > 0)
        if "footprint" not in out.robot.metadata or weights[2] > 0:
            log_ghost(out, goal.center)
        if task is None:
            _state_region(out, state, goal)


def _ball(out: Recording, path: str, canvas: Canvas, center: FloatArray, radius: float) -> None:
    """The task goal's ball; on ``p < 3`` world axes of a 3D scene, the set of points within ``radius`` on them.

    With ``p = 2`` the free axis is unconstrained, so the region is a cylinder along it (turned
    from +z onto that axis); with ``p = 1`` it is a slab ``2 radius`` thick across the axis. Both
    extend as far as the task space's largest bound.
    """
    rr = out.rr
    c = canvas.embed(np.asarray(center, dtype=float)[None])[0]
    if canvas.dim == 2:
        out.log(
            path,
            rr.Ellipses2D(centers=[c], half_sizes=[[radius, radius]], colors=[GOAL_COLOR], line_radii=LINE),
            static=True,
        )
        return
    p = int(np.asarray(center).size)
    if p >= 3 or canvas.width is None:
        shape = rr.Ellipsoids3D(centers=[c], half_sizes=[[radius] * 3], colors=[GOAL_COLOR], fill_mode="MajorWireframe")
    else:
        # a goal on fewer than 3 world axes is a cylinder (p = 2) or a slab (p = 1) in 3D
        ts = out.problem.task_space
        axes = [int(a) for a in getattr(ts, "axes", range(p))]
        free = [a for a in range(3) if a not in axes]
        extent = float(np.max(np.abs(np.concatenate(ts.bounds)))) if ts is not None else 1.0
        if p == 2:
            axis = np.zeros(3)
            axis[free[0]] = 1.0
            rot = rotation_z_to(axis)
            shape = rr.Cylinders3D(
                lengths=[2 * extent],
                radii=[radius],
                centers=[c],
                quaternions=[rr.Quaternion(xyzw=quaternion(rot))],
                colors=[GOAL_COLOR],
                fill_mode="MajorWireframe",
            )
        else:
            half = np.full(3, extent)
            half[axes[0]] = radius
            shape = rr.Boxes3D(centers=[c], half_sizes=[half], colors=[GOAL_COLOR], fill_mode="MajorWireframe")
    out.log(path, shape, static=True)


def _state_region(out: Recording, canvas: Canvas, goal: StateGoal) -> None:
    """The goal ball's section in the first two state coordinates (an ellipse).

    The goal is ``sum_i (w_i (x_i - c_i))^2 <= r^2``; in the plane of coordinates 0 and 1 it is
    the ellipse of half axes ``r / w_i``. A coordinate of weight 0 is free: the ellipse spans its
    whole range. Where the ellipse reaches past ``+-pi`` on an angle, a copy is drawn shifted by
    ``2 pi`` on the other side.
    """
    rr = out.rr
    layout = out.problem.layout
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
    out.log(
        path,
        rr.Ellipses2D(
            centers=flip(np.array(centers)),
            half_sizes=[half] * len(centers),
            colors=[GOAL_COLOR],
            line_radii=LINE,
        ),
        static=True,
    )


def log_state_bounds(out: Recording, canvas: Canvas) -> None:
    """The rectangle of the first two state coordinates' bounds at ``<canvas>/bounds`` (finite bounds only)."""
    if canvas.in_world:
        return
    layout = out.problem.layout
    lo = np.zeros(2)
    hi = np.zeros(2)
    k = min(2, layout.dim)
    lo[:k], hi[:k] = layout.low[:k], layout.high[:k]
    if not np.all(np.isfinite(np.concatenate((lo, hi)))):
        return
    outline = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]], [lo[0], lo[1]]])
    out.log(
        f"{canvas.prefix}/bounds",
        out.rr.LineStrips2D([flip(outline)], colors=[BOUNDS_COLOR], radii=THIN),
        static=True,
    )
