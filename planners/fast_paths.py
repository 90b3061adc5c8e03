"""What the planners' numpy fast paths must provide: the ``dynamics=`` and ``validity=`` arguments.

Every package planner (:class:`~ompl_taskspace.planners.TSRRT`, ``RGRRT``, ``BoundingRRT``,
``KinodynamicTSRRT``) runs on the ``oc.SpaceInformation`` alone: it propagates through
``si.propagate`` and checks states through ``si.isValid``. Two optional arguments replace those
OMPL round trips by numpy calls; they are typed by the protocols below, which is all an object
needs (no base class of the package; :class:`~ompl_taskspace.core.dynamics.Dynamics` satisfies
:class:`PlannerDynamics` and :class:`BatchDynamics`).

``dynamics`` (:class:`PlannerDynamics`)
    ``propagate(x, u, duration) -> x_next``: the state reached from the numpy state ``x``
    (shape ``(n,)``, OMPL's serialization order) under the constant control ``u`` (``(m,)``)
    after ``duration`` [s]. The planner calls it with ``duration`` = the propagation step size,
    once per step, exactly as OMPL's propagator is called by ``si.propagate(s, u, 1, out)``; the
    result must equal, to the last bit, what the setup's own propagator writes for that step
    (otherwise a planned path would not re-propagate through OMPL to its stored states). It
    must not modify ``x`` or ``u`` and should not raise: return a state with NaN for a failed
    integration (every validity check rejects it).

    Optional, used when present:

    * ``propagate_batch(X, U, duration) -> (k, n)`` (:class:`BatchDynamics`): row ``i`` is
      ``propagate(X[i], U[i], duration)``; ``X`` is ``(k, n)`` or one ``(n,)`` state (the same
      start for every control), ``U`` is ``(k, m)``. Without it the planner calls ``propagate``
      row by row.
    * ``propagate_steps(X, U, duration, steps) -> (steps, k, n)`` (:class:`MultiStepDynamics`):
      ``steps`` successive ``propagate_batch`` calls in one (for integrators that keep state on
      the way); entry ``j`` is the state after ``j + 1`` steps.

``validity`` (:class:`PlannerValidity`)
    ``validity(x) -> bool``: whether the numpy state ``x`` is valid, exactly as the setup's
    ``si.isValid`` answers (bounds, finiteness and collisions alike). Optional attribute
    ``batch(X) -> (k,) bool array`` (:class:`BatchValidity`): the same for every row of
    ``X`` ``(k, n)``.

:func:`check_dynamics` and :func:`check_validity` refuse, when a planner is constructed, an
object that lacks what is required, with an error naming what is missing.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import PlannerError

FloatArray = NDArray[np.float64]

__all__ = [
    "BatchDynamics",
    "BatchValidity",
    "MultiStepDynamics",
    "PlannerDynamics",
    "PlannerValidity",
    "check_dynamics",
    "check_validity",
]


@runtime_checkable
class PlannerDynamics(Protocol):
    """``propagate(x, u, duration) -> x_next`` equal to the setup's propagator (module docstring)."""

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray: ...


@runtime_checkable
class BatchDynamics(PlannerDynamics, Protocol):
    """:class:`PlannerDynamics` with ``propagate_batch(X, U, duration) -> (k, n)``."""

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray: ...


@runtime_checkable
class MultiStepDynamics(BatchDynamics, Protocol):
    """:class:`BatchDynamics` with ``propagate_steps(X, U, duration, steps) -> (steps, k, n)``."""

    def propagate_steps(self, X: FloatArray, U: FloatArray, duration: float, steps: int) -> FloatArray: ...


@runtime_checkable
class PlannerValidity(Protocol):
    """``validity(x) -> bool`` equal to the setup's ``si.isValid`` (module docstring)."""

    def __call__(self, x: FloatArray) -> bool: ...


@runtime_checkable
class BatchValidity(PlannerValidity, Protocol):
    """:class:`PlannerValidity` with ``batch(X) -> (k,) bool array``."""

    batch: Any


def check_dynamics(dynamics: Any, planner: str) -> None:
    """Refuse a ``dynamics=`` argument that is not a :class:`PlannerDynamics` (None is allowed).

    Raises:
        PlannerError: ``propagate`` is missing or not callable, or an optional method is there
            but not callable.
    """
    if dynamics is None:
        return
    if not callable(getattr(dynamics, "propagate", None)):
        raise PlannerError(
            f"{planner}: dynamics = {type(dynamics).__name__} has no propagate(x, u, duration) method; "
            "see ompl_taskspace.planners.fast_paths.PlannerDynamics"
        )
    for optional in ("propagate_batch", "propagate_steps"):
        method = getattr(dynamics, optional, None)
        if method is not None and not callable(method):
            raise PlannerError(f"{planner}: dynamics.{optional} is a {type(method).__name__}, not a method")


def check_validity(validity: Any, planner: str) -> None:
    """Refuse a ``validity=`` argument that is not a :class:`PlannerValidity` (None is allowed).

    Raises:
        PlannerError: It is not callable, or it has a ``batch`` attribute that is not callable.
    """
    if validity is None:
        return
    if not callable(validity):
        raise PlannerError(
            f"{planner}: validity = {type(validity).__name__} is not callable as validity(x) -> bool; "
            "see ompl_taskspace.planners.fast_paths.PlannerValidity"
        )
    batch = getattr(validity, "batch", None)
    if batch is not None and not callable(batch):
        raise PlannerError(f"{planner}: validity.batch is a {type(batch).__name__}, not callable")
