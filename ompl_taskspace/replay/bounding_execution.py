"""Rerun replays of a bounding plan beside its executions on a perturbed robot.

:func:`write_execution_rrd` draws, on one timeline, the plan (the nominal trajectory of
:func:`~ompl_taskspace.locomotion.bounding.execution.record_nominal`, coloured by its contact
mode as in :mod:`ompl_taskspace.replay.bounding`) and each execution of it
(:class:`~ompl_taskspace.locomotion.bounding.execution.Execution`: open loop, TVLQR, TVLQR with
the touchdown servo, the primitives re-run), each in its own colour, over the terrain:

=============================  ==================================================================
``world/terrain``              the terrain's surface (static)
``world/goal``                 the goal line ``x = goal_x`` (static)
``world/plan/body``, ``/legs``  the plan's robot, coloured by its contact mode
``world/plan/trace``           the plan's body path (static)
``world/<method>/body``, ...   each execution's robot and body path (static), in the method's colour; its
                               last pose stays where the run ended (a fall, a slip)
``events``                     text log: each execution's touchdowns and liftoffs, and how it ended
``error/<method>``             distance of the execution's body ``(x, z)`` from the plan's [m]
``info``                       a text document: the plan, the model error, each run's status
=============================  ==================================================================

Timeline ``time`` [s]; points ``(x, z)`` are logged as ``(x, -z)`` (Rerun's 2D y axis points down).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.replay.bounding import MODE_COLORS, _flip, _robot_lines, terrain_recording

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.locomotion.bounding.execution import Execution, NominalTrajectory

FloatArray = NDArray[np.float64]

#: colours of the executions, by method
METHOD_COLORS = {
    "open_loop": (220, 60, 60),
    "tvlqr": (30, 150, 150),
    "tvlqr_touchdown": (60, 90, 220),
    "tvlqr_stance": (150, 60, 200),
    "tvlqr_placement": (40, 170, 70),
    "tvlqr_landing": (230, 120, 170),
    "tvlqr_clearance": (120, 80, 40),
    "tvlqr_phase": (20, 110, 200),
    "primitives": (200, 150, 30),
    "nominal": (60, 60, 60),
}


def write_execution_rrd(
    path: str | Path,
    problem: Problem,
    nominal: NominalTrajectory,
    runs: Sequence[Execution],
    every: int = 2,
    title: str = "",
) -> Path:
    """Write the plan and its executions to ``path`` (module docstring).

    Args:
        path: Output ``.rrd`` file.
        problem: The bounding problem the plan was made on.
        nominal: The plan's nominal trajectory.
        runs: Executions of it (any methods).
        every: Log every ``every``-th sample of each trajectory (and its last).
        title: First line of the info document.

    Returns:
        The absolute path of the written file.
    """
    import rerun as rr

    out = Path(path)
    rec, info = terrain_recording(problem, out, "ompl_taskspace_bounding_execution")
    terrain = info["terrain"]
    data = problem.robot.model.createData()
    modes = [*nominal.modes, nominal.modes[-1]]
    _log_motion(rec, problem, data, "world/plan", nominal.times, nominal.states, modes, None, every)
    lines = [
        title or f"a plan on '{terrain.name}' and its executions",
        "",
        f"plan: {len(nominal.controls)} primitives, {nominal.duration:.3f} s, {len(nominal)} steps",
        "",
    ]
    for run in runs:
        color = METHOD_COLORS.get(run.method, (0, 0, 0))
        _log_motion(rec, problem, data, f"world/{run.method}", run.times, run.states, run.modes, color, every)
        idx = np.clip(np.searchsorted(nominal.times, run.times + 1e-12, side="right") - 1, 0, len(nominal.times) - 1)
        err = np.linalg.norm(run.states[:, :2] - nominal.states[idx, :2], axis=1)
        for i in range(0, len(run.times), every):
            rec.set_time("time", duration=float(run.times[i]))
            rec.log(f"error/{run.method}", rr.Scalars(float(err[i])))
        for t, kind, leg in run.events:
            rec.set_time("time", duration=float(t))
            rec.log("events", rr.TextLog(f"{run.method}: {kind} {leg}", level="DEBUG"))
        rec.set_time("time", duration=float(run.times[-1]))
        rec.log("events", rr.TextLog(f"{run.method}: {run.status}", level="INFO"))
        lines.append(
            f"{run.method}: {run.status} after {run.times[-1]:.3f} s; body tracking RMS {1000 * run.tracking_rms:.1f} mm, "
            f"work {run.work:.2f} J"
        )
    rec.reset_time()
    rec.log("info", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
    rec.flush()
    return out.resolve()


def _log_motion(
    rec: object,
    problem: Problem,
    data: object,
    entity: str,
    times: FloatArray,
    states: FloatArray,
    modes: Sequence[str],
    color: tuple[int, int, int] | None,
    every: int,
) -> None:
    """The robot of one trajectory under ``entity`` (``color`` None: by contact mode) and its body path."""
    import rerun as rr

    rec.log(  # type: ignore[attr-defined]
        f"{entity}/trace",
        rr.LineStrips2D([_flip(states[:, :2])], colors=[color or (0, 0, 0)], radii=0.001),
        static=True,
    )
    last = len(times) - 1
    for i in range(len(times)):
        if i % every and i != last:
            continue
        x = states[i]
        rec.set_time("time", duration=float(times[i]))  # type: ignore[attr-defined]
        body, legs, _ = _robot_lines(problem, data, x)
        c = color if color is not None else MODE_COLORS.get(modes[i], (0, 0, 0))
        rec.log(f"{entity}/body", rr.LineStrips2D([_flip(body)], colors=[c], radii=0.003))  # type: ignore[attr-defined]
        rec.log(f"{entity}/legs", rr.LineStrips2D([_flip(seg) for seg in legs], colors=[c], radii=0.004))  # type: ignore[attr-defined]
