"""Which replay draws a problem's planned motion, chosen by the problem's ``replay_scene``.

A problem says which scene it is drawn in (its ``replay_scene``, plain data); it does not know
the writer, which lives here, a layer above the problems. ``ompl-taskspace plan --rrd`` and
``demo`` call :func:`write_problem_replay`. The generic scene also draws the planner's tree and
replays a motion that does not reach the goal (an approximate solution) or only the start state
(no solution), with a line in the file's ``info`` saying which.

=============  ===========================================================================
``generic``    :func:`~ompl_taskspace.replay.writer.write_rrd`: the robot, the world, the goal,
               the path and the controls
``bounding``   :func:`~ompl_taskspace.replay.bounding.write_trajectory_rrd`: the plan's
               primitives re-simulated over the terrain, with the contact phases and ground forces
=============  ===========================================================================
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.replay.tree import TreeSnapshot
from ompl_taskspace.replay.writer import write_rrd

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.trajectory import Trajectory

log = logging.getLogger("ompl_taskspace")


def _generic(
    path: str | Path,
    problem: Problem,
    trajectory: Trajectory | None,
    tree: TreeSnapshot | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    return write_rrd(path, problem, trajectory, tree=tree, extra=extra)


def _bounding(
    path: str | Path,
    problem: Problem,
    trajectory: Trajectory | None,
    tree: TreeSnapshot | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    # imported here, not above: ``python -m ompl_taskspace.replay.bounding`` runs that module as a
    # script, which must not be imported already when the package is
    from ompl_taskspace.replay.bounding import write_trajectory_rrd

    if trajectory is None:
        raise InvalidValueError("trajectory", None, "a planned motion: the bounding scene replays primitives")
    if tree is not None:
        log.info("replay: the bounding scene draws no tree (%d nodes left out)", len(tree))
    return write_trajectory_rrd(path, problem, trajectory)


#: the writer of each scene: ``(path, problem, trajectory, tree=None, extra=None) -> absolute path of the file``
SCENES: dict[str, Callable[..., Path]] = {
    "generic": _generic,
    "bounding": _bounding,
}


def write_problem_replay(
    path: str | Path,
    problem: Problem,
    trajectory: Trajectory | None,
    *,
    tree: TreeSnapshot | None = None,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write the replay of a planned motion in the problem's own scene (``problem.replay_scene``).

    Args:
        path: The ``.rrd`` file to write (parent directories are created).
        problem: The problem the motion was planned for.
        trajectory: The planned motion. None: the start state only, in the generic scene; the bounding
            scene, which replays a plan's primitives, needs one.
        tree: The planner's tree (the generic scene draws it).
        extra: Lines for the file's ``info`` (the generic scene lists them).

    Returns:
        The absolute path of the written file.

    Raises:
        UnknownNameError: The problem names a scene that has no writer.
        InvalidValueError: No trajectory for the bounding scene.
    """
    scene = problem.replay_scene
    if scene not in SCENES:
        raise UnknownNameError("replay scene", scene, SCENES, f"problem '{problem.name}'")
    return SCENES[scene](path, problem, trajectory, tree=tree, extra=extra)
