"""Canvases: where the replay draws values of a task space or of the state space, and how.

A :class:`Canvas` is an entity path prefix, a drawing dimension and the map from values to
drawing coordinates:

* ``world/task``: task spaces that are positions in the world (the planar arm's end effector,
  a URDF frame position), drawn over the robot;
* ``world/trace``: the car, whose first two state coordinates are its position in the plane;
* ``state_space``: a phase portrait of the first two state coordinates when the problem has no
  task space (the pendulum's ``(theta, omega)``); edges that wrap across ``+-pi`` are split at
  the boundary instead of crossing the plot;
* ``task_space``: any other task space (its first two or three coordinates).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.geometry import first_two, flip, split_wrapped_segments
from ompl_taskspace.robots.planar_kinematics import PLANES

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


@dataclass
class Canvas:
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
        """The first part of the prefix: the view the canvas is shown in."""
        return self.prefix.split("/")[0]

    def values_of(self, problem: Problem, states: FloatArray, task: FloatArray | None = None) -> FloatArray:
        """The values of ``states`` this canvas draws: the states, or their task-space values.

        Args:
            problem: The problem (its task space projects the states when ``task`` is None).
            states: ``(N, n)`` states.
            task: ``(N, p)`` task-space values of the states, when known.
        """
        if self.values == "state":
            return np.atleast_2d(states)
        if task is not None:
            return np.atleast_2d(task)
        ts = problem.task_space
        assert ts is not None
        return ts.project_batch(np.atleast_2d(states))

    def segments(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Drawing segments ``(E, 2, dim)`` from values ``a[i]`` to ``b[i]`` (split where angles wrap)."""
        if self.values == "state" and self.angles is not None and self.angles.any():
            k = min(2, a.shape[1])
            a2 = np.zeros((len(a), 2))
            b2 = np.zeros((len(b), 2))
            a2[:, :k], b2[:, :k] = a[:, :k], b[:, :k]
            segs = split_wrapped_segments(a2, b2, self.angles)
            return flip(segs)
        pa = self.embed(a)
        pb = self.embed(b)
        return np.stack((pa, pb), axis=1)


def generic_canvas(p: int) -> Canvas:
    """A ``task_space`` canvas for task spaces that are not world positions."""
    if p >= 3:
        return Canvas("task_space", 3, lambda y: np.atleast_2d(y)[:, :3].astype(float), width=p)
    return Canvas("task_space", 2, first_two, width=p)


def is_planar(robot: Robot) -> bool:
    """Whether the robot is drawn in 2D: a planar chain, or a footprint in the plane (the car)."""
    return robot.chain is not None or "footprint" in robot.metadata


def task_canvas(problem: Problem) -> Canvas | None:
    """The canvas of the problem's task space, None when the problem has none.

    A planar end effector, or a frame position on the robot's plane, is drawn in the world's
    2D view; a frame position of a 3D robot on some world axes is drawn in the 3D world (the
    other axes at 0); any other task space gets a canvas of its own.
    """
    from ompl_taskspace.spaces.task_space import FramePosition, PlanarEndEffector

    ts = problem.task_space
    if ts is None:
        return None
    robot = problem.robot
    p = ts.dimension
    if isinstance(ts, PlanarEndEffector) and robot.chain is not None:
        return Canvas("world/task", 2, lambda y: flip(np.atleast_2d(y)), in_world=True, width=2)
    if isinstance(ts, FramePosition):
        axes = [int(a) for a in ts.axes]
        if is_planar(robot):
            plane_axes = list(PLANES[robot.plane or "xy"])
            if axes == plane_axes:
                return Canvas("world/task", 2, lambda y: flip(np.atleast_2d(y)), in_world=True, width=2)
            return generic_canvas(p)

        def embed(y: FloatArray) -> FloatArray:
            y = np.atleast_2d(np.asarray(y, dtype=float))
            out = np.zeros((y.shape[0], 3))
            out[:, axes] = y
            return out

        return Canvas("world/task", 3, embed, in_world=True, width=p)
    return generic_canvas(p)


def state_canvas(problem: Problem) -> Canvas:
    """The canvas of the states: the car's trace in the world, else the first two coordinates' phase portrait."""
    if "footprint" in problem.robot.metadata:
        return Canvas("world/trace", 2, first_two, in_world=True, values="state")
    mask = np.zeros(2, dtype=bool)
    k = min(2, problem.layout.dim)
    mask[:k] = problem.layout.angle_mask[:k]
    return Canvas("state_space", 2, first_two, angles=mask, values="state")
