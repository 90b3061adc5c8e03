"""Replay files for the Rerun viewer: a problem, a planned motion and a planner's tree in one ``.rrd``.

The public API:

* :func:`write_rrd` writes the generic replay (robot, world, goal, path, tree, samples, controls)
  with no viewer running; :class:`TreeSnapshot` is the tree it draws;
* :func:`write_problem_replay` writes a planned motion in the scene its problem names
  (``problem.replay_scene``: the generic replay, or the bounding replay over the terrain);
* :func:`open_viewer` opens the viewer on a file where one can start, and otherwise says where
  the file is and how to open it.

The modules: :mod:`~ompl_taskspace.replay.writer` (the file, the ``info`` document, the
viewer's layout, and the table of what is drawn where), :mod:`~ompl_taskspace.replay.canvas`
(where task-space or state-space values are drawn), :mod:`~ompl_taskspace.replay.obstacles`,
:mod:`~ompl_taskspace.replay.robot`, :mod:`~ompl_taskspace.replay.goal`,
:mod:`~ompl_taskspace.replay.motion`, :mod:`~ompl_taskspace.replay.tree` (what each part of the
scene logs), :mod:`~ompl_taskspace.replay.geometry`, :mod:`~ompl_taskspace.replay.meshes`,
:mod:`~ompl_taskspace.replay.style` (helpers), :mod:`~ompl_taskspace.replay.recording` (the
stream they log into), :mod:`~ompl_taskspace.replay.scenes` (the writer of each scene),
:mod:`~ompl_taskspace.replay.bounding` (the bounding scene, and a script that plans and replays
a bound) and :mod:`~ompl_taskspace.replay.viewer`.
"""

from ompl_taskspace.replay.scenes import SCENES, write_problem_replay
from ompl_taskspace.replay.tree import TreeSnapshot
from ompl_taskspace.replay.viewer import open_viewer
from ompl_taskspace.replay.writer import write_rrd

__all__ = ["SCENES", "TreeSnapshot", "open_viewer", "write_problem_replay", "write_rrd"]
