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
that a plain function can be a controller. What a controller returns is clipped to the control
space's bounds and to the setup's control durations (``[min, max]`` steps) before it is applied
(:func:`as_command`): a controller may ask for more than the actuators give, and the plan then
holds the saturated control; a result that is not a command (wrong size, non-finite, a duration
below one step) is refused with an error naming the controller.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import ControllerError, MalformedCommandError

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


def as_command(
    result: Any,
    default_steps: int,
    control_dim: int,
    low: FloatArray | None = None,
    high: FloatArray | None = None,
    min_steps: int = 1,
    max_steps: int | None = None,
    source: str = "the controller",
) -> Command:
    """Normalise what a controller returned into a :class:`Command` the control space accepts.

    A command outside the system's limits is clipped, never passed on: each control coordinate
    to ``[low_i, high_i]`` (actuator saturation: the control space's bounds are the only controls
    OMPL's path and propagator accept), and the duration to ``[min_steps, max_steps]`` (OMPL's
    control durations). A result that cannot be a command at all (wrong size, a duration below
    one step, a non-finite value) is refused with a :class:`ControllerError` naming ``source``:
    a :class:`MalformedCommandError` for what is no command at all (wrong size, None or not a vector,
    a duration below one step, not a whole number of steps or not finite: a defect of the controller), the plain error for a
    non-finite control (a controller's numerical refusal, e.g. at a singularity).

    Args:
        result: A :class:`Command`, a ``(control, steps)`` pair or a control array.
        default_steps: Duration used for a bare control array [propagation steps].
        control_dim: Expected length of the control.
        low: Lower control bounds (None: unbounded).
        high: Upper control bounds (None: unbounded).
        min_steps: Shortest control duration [propagation steps].
        max_steps: Longest control duration [propagation steps] (None: unbounded).
        source: Who returned ``result``, for the error message (e.g. the controller's class name).

    Raises:
        MalformedCommandError: The result has the wrong size, is None or not a vector, or has a
            duration below one step, not whole or not finite.
        ControllerError: The control is not finite.
    """
    if isinstance(result, Command):
        u, steps = result
    elif isinstance(result, tuple) and len(result) == 2:
        u, steps = result
    else:
        u, steps = result, default_steps
    if u is None:  # np.asarray(None, float) is one NaN: name it for what it is
        raise MalformedCommandError(f"{source} returned None, not a control vector")
    try:
        u = np.asarray(u, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise MalformedCommandError(f"{source} returned {type(u).__name__}, not a control vector") from None
    if u.size != control_dim:
        raise MalformedCommandError(
            f"{source} returned a control of {u.size} values; the control space has {control_dim}"
        )
    if not np.all(np.isfinite(u)):
        raise ControllerError(f"{source} returned a non-finite control {u.tolist()}")
    try:
        steps_f = float(steps)
    except (TypeError, ValueError):
        raise MalformedCommandError(
            f"{source} returned a duration of {steps!r}; durations are whole steps >= 1"
        ) from None
    if not (math.isfinite(steps_f) and steps_f >= 1):
        raise MalformedCommandError(f"{source} returned a duration of {steps} steps; durations are >= 1 step")
    if steps_f != math.floor(steps_f):  # not rounded silently: 2.7 steps is no OMPL control duration
        raise MalformedCommandError(f"{source} returned a duration of {steps} steps; durations are whole steps")
    n = int(steps_f)
    n = max(n, int(min_steps))
    if max_steps is not None:
        n = min(n, int(max_steps))
    if low is not None or high is not None:
        u = np.clip(u, low if low is not None else -np.inf, high if high is not None else np.inf)
    return Command(u, n)
