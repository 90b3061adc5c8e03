"""A task-space goal for any ``oc.SimpleSetup``: a ball around a point of a task space.

:class:`TaskSpaceGoal` is :class:`~ompl_taskspace.core.goals.TaskRegionGoal` built from what an
OMPL user has: the space information, a task space and a point. It reads OMPL states through a
:class:`~ompl_taskspace.spaces.conversions.Buffer` of the state space (one memcpy), so it needs no
:class:`~ompl_taskspace.spaces.state_space.StateLayout`::

    goal = TaskSpaceGoal(ss.getSpaceInformation(), task_space, [0.7, 0.2], 1e-3)
    ss.setGoal(goal)
    ss.setPlanner(TSRRT(ss.getSpaceInformation(), task_space))   # goal bias toward (0.7, 0.2)

Its distance is ``||h(x) - y*||`` [task-space units]; the threshold is ``radius``. Because it is a
``TaskRegionGoal``, TS-RRT takes its goal point from it (the planner's second goal-point source)
when the goal's task space is the planner's task space object.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.goals import TaskRegionGoal
from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]

__all__ = ["TaskSpaceGoal"]


class TaskSpaceGoal(TaskRegionGoal):
    """Ball of radius ``radius`` around the point ``center`` of ``task_space`` (an ``ob.GoalRegion``).

    Args:
        si: The OMPL space information (its state space must be set up or have a final
            serialization length, as for any :class:`~ompl_taskspace.spaces.conversions.Buffer`).
        task_space: The task space ``h`` (``project(x)`` of a numpy state, ``dimension``).
        center: Goal point ``y*`` [task-space units].
        radius: Threshold ``r`` [task-space units].

    Raises:
        InvalidValueError: ``center`` does not have ``task_space.dimension`` values, or ``radius``
            is not positive and finite.
    """

    def __init__(self, si: Any, task_space: TaskSpace, center: Sequence[float] | FloatArray, radius: float) -> None:
        super().__init__(si, None, task_space, center, radius, reader=Buffer(si.getStateSpace()))
