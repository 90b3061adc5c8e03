"""Colours and line sizes of the generic replay (:func:`~ompl_taskspace.replay.write_rrd`).

Colours are RGBA. Sizes are in UI points: Rerun reads a negative radius as a size on the screen
rather than in scene units, so a line stays visible whatever the scale of the robot.
"""

from __future__ import annotations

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
#: segments of a circle's outline
CIRCLE_SEGMENTS = 64
