"""Task-space controllers: ``controller(x, target) -> Command(control, steps)``.

* :class:`KinematicTaskController`: ``Δq = J⁺Δy + (I − J⁺J)Δq_ref`` for kinematic systems
  (joint-velocity controls), the extension of TS-RRT on the N-link arm.
* :class:`TaskSpacePFL`: task-space partial feedback linearization for underactuated robots
  with hierarchical redundancy resolution and the rank condition (:mod:`.pfl`), and
  :class:`PFLSteeringController`, TS-RRT's extension through it (:mod:`.pfl_steering`).
* :func:`factorize` / :func:`prioritized_solve`: strict task priorities by successive null-space
  projection (:mod:`.priority`), the one solver behind PFL's hierarchy and the quadruped's
  whole-body controller (:mod:`.quadruped`).
"""

from ompl_taskspace.controllers.base import Command, TaskSpaceController, as_command
from ompl_taskspace.controllers.kinematic import (
    NULL_SPACE_OBJECTIVES,
    KinematicControllerOptions,
    KinematicTaskController,
    state_bounds,
)
from ompl_taskspace.controllers.pfl import PFLOptions, PFLResult, PFLTask, TaskSpacePFL
from ompl_taskspace.controllers.pfl_steering import PFLSteeringController, PFLSteeringOptions
from ompl_taskspace.controllers.priority import Hierarchy, factorize, prioritized_solve

__all__ = [
    "NULL_SPACE_OBJECTIVES",
    "Command",
    "KinematicControllerOptions",
    "KinematicTaskController",
    "TaskSpaceController",
    "as_command",
    "state_bounds",
]
__all__ += ["PFLOptions", "PFLResult", "PFLSteeringController", "PFLSteeringOptions", "PFLTask", "TaskSpacePFL"]
__all__ += ["Hierarchy", "factorize", "prioritized_solve"]
