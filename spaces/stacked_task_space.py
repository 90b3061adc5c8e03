"""Several task spaces side by side: ``y = (y_1, y_2, ...)``.

For instance the COM angle of a chain next to one of its joints: the phase of
``(theta_com, q_hip)`` is the state of the "virtual acrobot" that the swing-up controller makes
of an N-link chain (:mod:`ompl_taskspace.planners.ts_rrt_pfl`). Jacobians stack,
``H = [H_1; H_2; ...]``, and so do the drifts ``H' q'``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


class StackedTaskSpace(TaskSpace):
    """``y = (y_1, ..., y_k)`` of task spaces on the same state (see the module docstring).

    Args:
        spaces: The task spaces (same ``n_q``); each needs ``task_terms(x)`` or
            ``jacobian_and_drift(x)`` for the drift.
        name: Name used in logs (default the parts' names joined by ``+``).

    Attributes:
        parts: The task spaces.
        rows: The rows of ``y`` of each part.
        angle_mask: Angle coordinates of ``y`` (from the parts' ``angle_mask``).
    """

    def __init__(self, spaces: Sequence[TaskSpace], name: str | None = None) -> None:
        parts = list(spaces)
        if not parts or len({int(s.n_q) for s in parts}) != 1:
            raise InvalidValueError("spaces", [getattr(s, "name", s) for s in parts], "task spaces with the same n_q")
        self.parts = parts
        self.n_q = int(parts[0].n_q)
        self.name = name or " + ".join(str(getattr(s, "name", "task")) for s in parts)
        dims = [int(s.dimension) for s in parts]
        starts = np.cumsum([0, *dims])
        self.rows = [np.arange(a, b) for a, b in zip(starts[:-1], starts[1:], strict=True)]
        masks: list[Any] = [getattr(s, "angle_mask", np.zeros(d, dtype=bool)) for s, d in zip(parts, dims, strict=True)]
        self.angle_mask = np.concatenate([np.asarray(m, dtype=bool).reshape(-1) for m in masks])
        self._set_bounds(np.concatenate([s.low for s in parts]), np.concatenate([s.high for s in parts]))

    def project(self, x: FloatArray) -> FloatArray:
        return np.concatenate([np.asarray(s.project(x), dtype=float).reshape(-1) for s in self.parts])

    def project_batch(self, X: FloatArray) -> FloatArray:
        return np.concatenate([np.asarray(s.project_batch(X), dtype=float) for s in self.parts], axis=-1)

    def jacobian(self, x: FloatArray) -> FloatArray:
        return np.concatenate([np.asarray(s.jacobian(x), dtype=float) for s in self.parts], axis=0)

    def task_terms(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, H, H' q')`` at one state."""
        ys, Hs, ds = [], [], []
        for s in self.parts:
            if hasattr(s, "task_terms"):
                y, H, d = s.task_terms(x)
            else:
                H, d = s.jacobian_and_drift(x)
                y = s.project(x)
            ys.append(np.asarray(y, dtype=float).reshape(-1))
            Hs.append(np.asarray(H, dtype=float))
            ds.append(np.asarray(d, dtype=float).reshape(-1))
        return np.concatenate(ys), np.concatenate(Hs, axis=0), np.concatenate(ds)

    def jacobian_and_drift(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(H, H' q')``, also for a batch of states."""
        pairs = [s.jacobian_and_drift(x) for s in self.parts]
        return np.concatenate([p[0] for p in pairs], axis=-2), np.concatenate([p[1] for p in pairs], axis=-1)

    def jacobian_dot_times_v(self, x: FloatArray) -> FloatArray:
        return self.jacobian_and_drift(x)[1]
