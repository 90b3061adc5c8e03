"""Selected joint coordinates as a task space: ``y = q[idx]``.

The task of collocated (``y = q2``, the actuated joints) and non-collocated (``y = q1``, the
passive joints; Spong's "strong inertial coupling") partial feedback linearization, and of
posture tasks: ``H = dy/dq`` is the selection matrix ``E_idx`` and ``H' q' = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


class JointTaskSpace(TaskSpace):
    """``y = q[indices]``, as the state holds them (not wrapped: the coordinates ``angle_mask`` marks as
    unbounded angles are compared the short way round where a difference is taken, by the PD laws and goals).

    Args:
        n_q: Number of position coordinates of the state.
        indices: Which joints form the task (in order).
        angle_mask: Which of the ``n_q`` joints are unbounded angles (default none).
        bounds: Sampling bounds; default ``[-pi, pi]`` per coordinate.
        name: Name used in logs.
    """

    def __init__(
        self,
        n_q: int,
        indices: Sequence[int] | NDArray[np.integer],
        *,
        angle_mask: Sequence[bool] | NDArray[np.bool_] | None = None,
        bounds: tuple[Sequence[float] | FloatArray, Sequence[float] | FloatArray] | None = None,
        name: str = "joints",
    ) -> None:
        idx = np.asarray(indices, dtype=int).reshape(-1)
        if idx.size == 0 or np.any((idx < 0) | (idx >= n_q)) or np.unique(idx).size != idx.size:
            raise InvalidValueError("indices", list(indices), f"distinct joint indices in [0, {n_q})")
        self.n_q = int(n_q)
        self.indices = idx
        mask = np.zeros(n_q, dtype=bool) if angle_mask is None else np.asarray(angle_mask, dtype=bool).reshape(-1)
        if mask.size < n_q:
            raise InvalidValueError("angle_mask", mask.tolist(), f"one flag per position coordinate ({n_q})")
        mask = mask[:n_q]
        self.angle_mask = mask[idx]
        self.name = name
        self._H = np.zeros((idx.size, n_q))
        self._H[np.arange(idx.size), idx] = 1.0
        self._H.setflags(write=False)
        if bounds is None:
            bounds = (np.full(idx.size, -math.pi), np.full(idx.size, math.pi))
        self._set_bounds(*bounds)

    @classmethod
    def passive(cls, robot: Robot) -> JointTaskSpace:
        """``y = q1``: the robot's passive joints (non-collocated PFL)."""
        return cls._select(robot, ~robot.actuated, "passive joints")

    @classmethod
    def actuated(cls, robot: Robot) -> JointTaskSpace:
        """``y = q2``: the robot's actuated joints (collocated PFL, posture tasks)."""
        return cls._select(robot, robot.actuated, "actuated joints")

    @classmethod
    def _select(cls, robot: Robot, mask: NDArray[np.bool_], name: str) -> JointTaskSpace:
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            raise InvalidValueError("robot", robot.name, f"a robot with {name}")
        wraps = np.array([d.wraps for d in robot.dofs], dtype=bool)
        lo = np.array([-math.pi if d.wraps else d.lower for d in robot.dofs])[idx]
        hi = np.array([math.pi if d.wraps else d.upper for d in robot.dofs])[idx]
        lo = np.where(np.isfinite(lo), lo, -math.pi)
        hi = np.where(np.isfinite(hi), hi, math.pi)
        return cls(robot.n_dofs, idx, angle_mask=wraps, bounds=(lo, hi), name=name)

    def project(self, x: FloatArray) -> FloatArray:
        return np.asarray(x, dtype=float)[self.indices].copy()

    def project_batch(self, X: FloatArray) -> FloatArray:
        return np.atleast_2d(np.asarray(X, dtype=float))[:, self.indices].copy()

    def jacobian(self, x: FloatArray) -> FloatArray:
        return self._H.copy()

    def jacobian_and_drift(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(H, H' q') = (E_idx, 0)`` (broadcast over the leading axes of ``x``)."""
        lead = np.shape(x)[:-1]
        return np.broadcast_to(self._H, lead + self._H.shape).copy(), np.zeros(lead + (self.indices.size,))

    def jacobian_dot_times_v(self, x: FloatArray) -> FloatArray:
        return np.zeros(self.indices.size)

    def task_terms(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, H, H' q') = (q[idx], E_idx, 0)`` at one state."""
        return np.asarray(x, dtype=float)[self.indices].copy(), self._H, np.zeros(self.indices.size)
