"""A task space with its velocity: ``z = (w y, s w y')`` for planning dynamic systems in task space.

Kinodynamic TS-RRT samples and finds nearest neighbours in the *phase* of the task, not only in
its position: for a swing-up the tree must spread over ``(theta_com, theta_com')`` as a pendulum's
tree spreads over its phase plane. With a position task space ``y = h(q)`` (Jacobian ``H``) and
the state ``x = (q, q')``,

    z = (w * h(q), s w * H(q) q'),

where ``w`` (per coordinate, [1/task unit]) makes the coordinates commensurable (an angle in
rad next to a COM radius in m) and ``s`` [s] scales velocities into position units, so that the
Euclidean distance in ``z`` is ``sum_k w_k^2 (dy_k^2 + s^2 dy_k'^2)``. The sampling bounds are
``w`` times the position bounds and ``s w`` times the velocity bounds.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


def position_velocity(task: Any, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(h(q), H(q) q')`` of a position task space at one state ``x = (q, q')`` (one pass when the
    space has ``task_terms``)."""
    x = np.asarray(x, dtype=float)
    n = int(task.n_q)
    if hasattr(task, "task_terms"):
        y, H, _ = task.task_terms(x)
    else:
        y, H = task.project(x), task.jacobian(x)
    return np.asarray(y, dtype=float), H @ x[n : 2 * n]


class PhaseTaskSpace(TaskSpace):
    """``z = (w y, s w y')`` of a position task space (see the module docstring).

    Args:
        task: The position task space (``project``, ``jacobian``).
        velocity_low, velocity_high: Bounds of ``y'`` used for sampling [task units/s].
        velocity_scale: ``s`` [s].
        weights: ``w`` per task coordinate (default 1).
        position_low, position_high: Sampling bounds of ``y`` (default the task's bounds).

    Attributes:
        task: The position task space.
        angle_mask: Angle coordinates of ``z`` (those of ``y``; velocities never wrap).
    """

    def __init__(
        self,
        task: TaskSpace,
        velocity_low: Sequence[float] | FloatArray,
        velocity_high: Sequence[float] | FloatArray,
        velocity_scale: float = 0.25,
        *,
        weights: Sequence[float] | FloatArray | None = None,
        position_low: Sequence[float] | FloatArray | None = None,
        position_high: Sequence[float] | FloatArray | None = None,
    ) -> None:
        if not velocity_scale > 0:
            raise InvalidValueError("velocity_scale", velocity_scale, "a positive time scale [s]")
        p = task.dimension
        vlo = np.broadcast_to(np.asarray(velocity_low, dtype=float), (p,))
        vhi = np.broadcast_to(np.asarray(velocity_high, dtype=float), (p,))
        w = np.ones(p) if weights is None else np.broadcast_to(np.asarray(weights, dtype=float), (p,)).copy()
        if np.any(~(w > 0)) or not np.all(np.isfinite(w)):
            raise InvalidValueError("weights", weights, f"{p} positive finite weights")
        plo = task.low if position_low is None else np.broadcast_to(np.asarray(position_low, dtype=float), (p,))
        phi = task.high if position_high is None else np.broadcast_to(np.asarray(position_high, dtype=float), (p,))
        self.task = task
        self.n_q = task.n_q
        self._last_key: bytes | None = None
        self._last: tuple[FloatArray, FloatArray] = (np.zeros(0), np.zeros(0))
        self.velocity_scale = float(velocity_scale)
        self.weights = w
        self.name = f"phase of {task.name}"
        base_mask: Any = getattr(task, "angle_mask", np.zeros(p, dtype=bool))
        self.angle_mask = np.concatenate([np.asarray(base_mask, dtype=bool), np.zeros(p, dtype=bool)])
        sw = self.velocity_scale * w
        self._set_bounds(np.concatenate([w * plo, sw * vlo]), np.concatenate([w * phi, sw * vhi]))

    def split(self, z: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(y, y')`` of a phase point ``z``."""
        p = self.task.dimension
        z = np.asarray(z, dtype=float)
        return z[..., :p] / self.weights, z[..., p:] / (self.velocity_scale * self.weights)

    def phase(self, y: FloatArray, ydot: FloatArray) -> FloatArray:
        """The phase point ``z`` of a task position and velocity."""
        return np.concatenate([self.weights * y, (self.velocity_scale * self.weights) * ydot], axis=-1)

    def task_state(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(y, y') = (h(q), H(q) q')`` at one state ``x = (q, q')`` (read-only arrays).

        The last state's pair is kept: the planner projects each new state and the controller's
        next command from it asks for the same pair.
        """
        x = np.asarray(x, dtype=float)
        n = self.n_q
        key = x[: 2 * n].tobytes()
        if self._last_key == key:
            return self._last
        y, ydot = position_velocity(self.task, x)
        y = np.array(y, dtype=float)
        y.setflags(write=False)
        ydot.setflags(write=False)
        self._last_key, self._last = key, (y, ydot)
        return self._last

    def project(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=float)
        if x.ndim > 1:
            return self.project_batch(x)
        return self.phase(*self.task_state(x))

    def project_batch(self, X: FloatArray) -> FloatArray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        n = self.n_q
        if hasattr(self.task, "jacobian_and_drift"):
            H, _ = self.task.jacobian_and_drift(X)
            Y = self.task.project_batch(X)
            return self.phase(Y, np.einsum("bpn,bn->bp", H, X[:, n : 2 * n]))
        return super().project_batch(X)
