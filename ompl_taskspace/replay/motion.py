"""The planned motion in the replay besides the robot: its path in a canvas and its controls.

``<canvas>/path`` is the whole path (static), ``<canvas>/point`` the current point over the
``time`` timeline; ``controls`` has one scalar series per control input, piecewise constant
(each control held from its segment's start, the last one to the end of the motion).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.style import LINE, PATH_COLOR, POINT

if TYPE_CHECKING:
    from ompl_taskspace.replay.canvas import Canvas
    from ompl_taskspace.replay.recording import Recording
    from ompl_taskspace.trajectory import Trajectory

FloatArray = NDArray[np.float64]


def log_path(out: Recording, canvas: Canvas, times: FloatArray, values: FloatArray) -> None:
    """The path through ``values`` (one per time of ``times`` [s]) and the point moving along it."""
    rr = out.rr
    if len(values) >= 2:
        segs = canvas.segments(values[:-1], values[1:])
        if canvas.angles is not None and canvas.angles.any():
            strips: Any = segs
        else:
            strips = [canvas.embed(values)]
        out.log(
            f"{canvas.prefix}/path",
            out.strips(canvas, strips, radii=LINE, colors=[PATH_COLOR]),
            static=True,
        )
    points = canvas.embed(values)
    batch = rr.Points2D.columns if canvas.dim == 2 else rr.Points3D.columns
    out.columns(
        f"{canvas.prefix}/point",
        times,
        batch(positions=points, radii=[POINT] * len(points), colors=[PATH_COLOR] * len(points)),
    )


def log_controls(out: Recording, trajectory: Trajectory) -> None:
    """The controls, one step series per input, named after the dynamics' inputs when they match."""
    rr = out.rr
    k = len(trajectory)
    if k == 0:
        return
    names = list(out.problem.dynamics.control_names)
    m = trajectory.controls.shape[1]
    if len(names) != m:
        names = [f"u{i}" for i in range(m)]
    out.log("controls", rr.SeriesLines(names=names, interpolation_mode="StepAfter"), static=True)
    times = trajectory.times
    values = np.vstack((trajectory.controls, trajectory.controls[-1:]))  # hold the last control to the end
    out.columns("controls", times, rr.Scalars.columns(scalars=values))
