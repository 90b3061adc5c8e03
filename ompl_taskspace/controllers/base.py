"""What every task-space controller gives a planner: a control and how long to apply it.

TS-RRT (and any planner that extends its tree with a task-space controller) talks to a
controller through one call::

    command = controller(x, target)        # -> Command(control, steps)

``x`` is the full planning state (numpy), ``target`` the desired task-space value (a point of
the controller's :class:`~ompl_taskspace.spaces.task_space.TaskSpace`, e.g. an end-effector
position, or a task position and velocity for a dynamic system). The controller returns the
control for the SpaceInformation's control space (joint velocities for the kinematic
controller, torques for a PFL controller) and its duration in propagation steps; the planner
propagates it step by step and checks every intermediate state.

Anything callable with that signature works; :func:`as_command` also accepts a bare control
array (applied for the setup's minimum control duration) or a ``(control, steps)`` pair, so
that a plain function can be a controller.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import ControllerError

FloatArray = NDArray[np.float64]


class Command(NamedTuple):
    """A controller's output: a control and its duration.

    Attributes:
        control: The control vector (the control space's coordinates).
        steps: Duration in propagation steps (``>= 1``).
    """

    control: FloatArray
    steps: int


@runtime_checkable
class TaskSpaceController(Protocol):
    """``controller(x, target) -> Command``: steer the state ``x`` toward the task value ``target``."""

    def __call__(self, x: FloatArray, target: FloatArray) -> Command: ...


def as_command(result: Any, default_steps: int, control_dim: int) -> Command:
    """Normalise what a controller returned into a :class:`Command`.

    Args:
        result: A :class:`Command`, a ``(control, steps)`` pair or a control array.
        default_steps: Duration used for a bare control array [propagation steps].
        control_dim: Expected length of the control.

    Raises:
        ControllerError: The result has the wrong shape or a non-positive duration.
    """
    if isinstance(result, Command):
        u, steps = result
    elif isinstance(result, tuple) and len(result) == 2:
        u, steps = result
    else:
        u, steps = result, default_steps
    u = np.asarray(u, dtype=float).reshape(-1)
    if u.size != control_dim:
        raise ControllerError(
            f"the controller returned a control of {u.size} values; the control space has {control_dim}"
        )
    steps = int(steps)
    if steps < 1:
        raise ControllerError(f"the controller returned a duration of {steps} steps; durations are >= 1 step")
    return Command(u, steps)
