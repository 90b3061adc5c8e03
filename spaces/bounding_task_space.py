"""Task spaces of the planar bounding dog: body position and pitch, with the feet, and body x alone.

The thesis (ch. 6) biases the bounding planner's Voronoi regions in a low-dimensional task
space instead of the 14-D (16-D with the foot positions) state space: what matters for crossing
a terrain is where the body goes, not how its legs are folded. The body task spaces read the
floating base coordinates of :mod:`ompl_taskspace.robots.bounding_dog` (``x``, ``z``, ``pitch``:
the first three state coordinates), so their ``J = dy/dq`` is constant; the body-and-feet one adds
where the feet are (on the gaps of the bounding benchmarks the body alone was not enough:
``benchmarks/results/bounding_feet``).

* :class:`BodyTaskSpace`: ``y = (x, z, pitch)`` [m, m, rad];
* :class:`BodyFeetTaskSpace`: ``y = (x, z, pitch, back foot x - x, front foot x - x)`` [m, m,
  rad, m, m]: the body and where each foot is along the terrain, from the legs' closed-form
  kinematics. Two touchdown states with the body at one place but the feet at different places
  are far apart in it; where a gap or a step edge is, where the feet are decides the next bound;
* :class:`BodyXTaskSpace`: ``y = (x,)``, the progress along the terrain (the goal region).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


class BodyTaskSpace(TaskSpace):
    """Body position and pitch ``(x, z, pitch)`` of the planar bounding dog.

    Args:
        low, high: Sampling bounds ``(x, z, pitch)`` [m, m, rad].
        n_q: Number of position coordinates of the state (7).
    """

    name = "body (x, z, pitch)"
    index: tuple[int, ...] = (0, 1, 2)

    def __init__(self, low: Sequence[float], high: Sequence[float], n_q: int = 7) -> None:
        self.n_q = int(n_q)
        self._set_bounds(low, high)
        self._idx = np.array(self.index, dtype=np.intp)

    def project(self, x: FloatArray) -> FloatArray:
        return np.asarray(x, dtype=float)[self._idx].copy()

    def project_batch(self, X: FloatArray) -> FloatArray:
        return np.atleast_2d(np.asarray(X, dtype=float))[:, self._idx].copy()

    def jacobian(self, x: FloatArray) -> FloatArray:
        J = np.zeros((len(self._idx), self.n_q))
        J[np.arange(len(self._idx)), self._idx] = 1.0
        return J


class BodyXTaskSpace(BodyTaskSpace):
    """Body progress ``x`` [m] alone (the goal region of the bounding problems)."""

    name = "body x"
    index = (0,)


class BodyFeetTaskSpace(TaskSpace):
    """Body position and pitch, and each foot's ``x`` relative to the body's [m] (back, front).

    The foot centres are those of the legs' closed-form kinematics
    (:class:`~ompl_taskspace.robots.bounding_dog.LegIK`), rotated by the pitch: ``y[3]`` and
    ``y[4]`` are the back and front foot's ``x`` minus the body's, so a touchdown state's feet
    count along with its body. ``J`` by central differences.

    Args:
        low, high: Sampling bounds ``(x, z, pitch, back foot, front foot)`` [m, m, rad, m, m].
        n_q: Number of position coordinates of the state (7).
    """

    name = "body (x, z, pitch) + feet x"

    def __init__(self, low: Sequence[float], high: Sequence[float], n_q: int = 7) -> None:
        from ompl_taskspace.robots.bounding_dog import BACK_HIP, BACK_KNEE, FRONT_HIP, FRONT_KNEE, LegIK, leg_geometry

        self.n_q = int(n_q)
        self._set_bounds(low, high)
        if self.dimension != 5:
            raise InvalidValueError(
                "task-space bounds", (low, high), "5 values each (x, z, pitch, back foot, front foot)"
            )
        self._legs = [
            (LegIK(leg), leg_geometry(leg).hip_x, hip, knee)
            for leg, hip, knee in (("back", BACK_HIP, BACK_KNEE), ("front", FRONT_HIP, FRONT_KNEE))
        ]

    def project(self, x: FloatArray) -> FloatArray:
        return self.project_batch(x)[0]

    def project_batch(self, X: FloatArray) -> FloatArray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        Y = np.empty((len(X), 5))
        Y[:, :3] = X[:, :3]
        c, s = np.cos(X[:, 2]), np.sin(X[:, 2])
        for k, (ik, hip_x, hip, knee) in enumerate(self._legs):
            fx, fz = ik.foot(X[:, hip], X[:, knee])
            Y[:, 3 + k] = c * (hip_x + fx) + s * fz
        return Y
