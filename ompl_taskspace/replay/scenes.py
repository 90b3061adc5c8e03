"""Which replay draws a problem's planned motion, chosen by the problem's ``replay_scene``.

A problem says which scene it is drawn in (its ``replay_scene``, plain data); it does not know
the writer, which lives here, a layer above the problems. ``ompl-taskspace plan --rrd`` and
``demo`` call :func:`write_problem_replay`.

=============  ===========================================================================
``generic``    :func:`~ompl_taskspace.replay.writer.write_rrd`: the robot, the world, the goal,
               the path and the controls
``bounding``   :func:`~ompl_taskspace.replay.bounding.write_trajectory_rrd`: the plan's
               primitives re-simulated over the terrain, with the contact phases and ground forces
=============  ===========================================================================
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ompl_taskspace.core.exceptions import UnknownNameError
from ompl_taskspace.replay.writer import write_rrd

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.trajectory import Trajectory


def _bounding(path: str | Path, problem: Problem, trajectory: Trajectory) -> Path:
    # imported here, not above: ``python -m ompl_taskspace.replay.bounding`` runs that module as a
    # script, which must not be imported already when the package is
    from ompl_taskspace.replay.bounding import write_trajectory_rrd

    return write_trajectory_rrd(path, problem, trajectory)


#: the writer of each scene: ``(path, problem, trajectory) -> absolute path of the file``
SCENES: dict[str, Callable[[str | Path, Problem, Trajectory], Path]] = {
    "generic": write_rrd,
    "bounding": _bounding,
}


def write_problem_replay(path: str | Path, problem: Problem, trajectory: Trajectory) -> Path:
    """Write the replay of a planned motion in the problem's own scene (``problem.replay_scene``).

    Args:
        path: The ``.rrd`` file to write (parent directories are created).
        problem: The problem the motion was planned for.
        trajectory: The planned motion.

    Returns:
        The absolute path of the written file.

    Raises:
        UnknownNameError: The problem names a scene that has no writer.
    """
    scene = problem.replay_scene
    if scene not in SCENES:
        raise UnknownNameError("replay scene", scene, SCENES, f"problem '{problem.name}'")
    return SCENES[scene](path, problem, trajectory)
