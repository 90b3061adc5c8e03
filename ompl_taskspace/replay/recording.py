"""The recording stream one replay file is written through, with the calls every part of the replay uses."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.canvas import is_planar

if TYPE_CHECKING:
    import rerun as rr

    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.replay.canvas import Canvas

FloatArray = NDArray[np.float64]


class Recording:
    """One problem's ``rerun.RecordingStream``: what the scene, tree and motion loggers draw into.

    Attributes:
        rr: The ``rerun`` module (imported when a file is written, not when the package is).
        rec: The stream the file is written through.
        problem: The problem drawn.
        robot: Its robot.
        planar: Whether the scene is drawn in 2D (a planar chain, or the car's footprint).
        meshes: The robot's mesh files read for this file, by (file, scale) (each is read once).
    """

    def __init__(self, rec: rr.RecordingStream, problem: Problem) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.problem = problem
        self.robot = problem.robot
        self.planar = is_planar(problem.robot)
        self.meshes: dict[tuple[str, tuple[float, ...]], Any] = {}

    def log(self, path: str, *archetypes: Any, static: bool = False) -> None:
        """Log archetypes at an entity path (at the current time, or static); Rerun checks them strictly."""
        self.rec.log(path, *archetypes, static=static, strict=True)

    def columns(self, path: str, times: FloatArray, columns: Any) -> None:
        """Send a batch of rows at once, one per time of ``times`` [s] on the ``time`` timeline."""
        rr = self.rr
        self.rec.send_columns(
            path, indexes=[rr.TimeColumn("time", duration=np.asarray(times))], columns=columns, strict=True
        )

    def strips(self, canvas: Canvas, strips: Any, **kw: Any) -> Any:
        """Line strips of the canvas's dimension."""
        rr = self.rr
        return rr.LineStrips2D(strips, **kw) if canvas.dim == 2 else rr.LineStrips3D(strips, **kw)

    def points(self, canvas: Canvas, points: FloatArray, **kw: Any) -> Any:
        """Points of the canvas's dimension."""
        rr = self.rr
        return rr.Points2D(points, **kw) if canvas.dim == 2 else rr.Points3D(points, **kw)
