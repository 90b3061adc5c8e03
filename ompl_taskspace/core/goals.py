"""Goal regions as OMPL goals: a ball around a state, or a ball around a task-space point.

* :class:`StateRegionGoal` (an OMPL ``GoalSampleableRegion``): ``||W (x - x*)|| <= r`` with
  angle coordinates compared the short way round and per-coordinate weights ``W``. It can be
  sampled, so OMPL's ``control::RRT`` goal bias works with it.
* :class:`TaskRegionGoal` (an OMPL ``GoalRegion``): ``||h(x) - y*|| <= r`` for a task space
  ``h``, optionally with a bound on the speed ``||x_v||`` of the velocity coordinates
  (``max_speed``; for "upright and at rest" goals). TS-RRT samples its goal bias in this ball when
  the goal's task space is the planner's (the second of TS-RRT's goal-point sources, see
  :class:`~ompl_taskspace.planners.ts_rrt.TSRRT`). ``layout`` may be None when a ``reader`` (an
  object with ``read(state) -> array``, e.g. :class:`~ompl_taskspace.spaces.conversions.Buffer`)
  is given: :class:`~ompl_taskspace.spaces.task_goal.TaskSpaceGoal` is this goal built from the
  task space and a point alone, for a user's own ``oc.SimpleSetup``.

Both hold their own conversion buffer, so ``distanceGoal`` costs one memcpy plus numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError

if TYPE_CHECKING:
    from ompl_taskspace.spaces.state_space import StateLayout
    from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


class StateRegionGoal(ob.GoalSampleableRegion):
    """Ball of weighted radius ``radius`` around the state ``center``.

    Args:
        si: The OMPL space information.
        layout: The state layout (for conversions and angle wrapping).
        center: Goal state ``x*``.
        radius: Threshold ``r`` of the weighted distance.
        weights: Per-coordinate weights ``W`` (default 1).
        seed: Seed of the goal sampler's own generator.
    """

    def __init__(
        self,
        si: Any,
        layout: StateLayout,
        center: Sequence[float] | FloatArray,
        radius: float,
        weights: Sequence[float] | FloatArray | None = None,
        seed: int = 0,
    ) -> None:
        super().__init__(si)
        self.layout = layout
        self.center = np.asarray(center, dtype=float).reshape(-1)
        if self.center.size != layout.dim:
            raise InvalidValueError("goal", list(center), f"{layout.dim} values ({', '.join(layout.names)})")
        if not (radius > 0 and math.isfinite(radius)):
            raise InvalidValueError("goal_radius", radius, "a positive finite radius")
        w = np.ones(layout.dim) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
        if w.size != layout.dim or np.any(w < 0) or not np.any(w > 0):
            raise InvalidValueError("goal_weights", weights, f"{layout.dim} non-negative weights, not all zero")
        self.weights = w
        self.radius = float(radius)
        self.setThreshold(self.radius)
        self._buf = layout.buffer()
        self._rng = np.random.default_rng(seed)

    def distance(self, x: FloatArray) -> float:
        """Weighted distance of the numpy state ``x`` to the centre."""
        d = self.layout.difference(x, self.center) * self.weights
        return float(np.sqrt(d @ d))

    def distanceGoal(self, state: Any) -> float:  # noqa: N802 (OMPL's name)
        return self.distance(self._buf.read(state))

    def sample(self, rng: np.random.Generator | None = None) -> FloatArray:
        """A uniformly random state of the goal ball (coordinates with weight 0 free in bounds)."""
        rng = rng or self._rng
        free = self.weights == 0
        active = ~free
        k = int(active.sum())
        direction = rng.normal(size=k)
        direction /= np.linalg.norm(direction) or 1.0
        rad = self.radius * rng.uniform() ** (1.0 / k)
        x = self.center.copy()
        x[active] += rad * direction / self.weights[active]
        x[free] = rng.uniform(self.layout.low[free], self.layout.high[free])
        x = np.clip(x, self.layout.low, self.layout.high)
        return self.layout.wrap(x)

    def sampleGoal(self, state: Any) -> None:  # noqa: N802 (OMPL's name)
        self._buf.write(self.sample(), state)

    def maxSampleCount(self) -> int:  # noqa: N802 (OMPL's name)
        return 2**31 - 1


class TaskRegionGoal(ob.GoalRegion):
    """Ball of radius ``radius`` around the task-space point ``center``.

    Args:
        si: The OMPL space information.
        layout: The state layout; None when ``reader`` is given (then ``max_speed`` is refused:
            without a layout the velocity coordinates are unknown).
        task_space: The task space ``h``.
        center: Goal point ``y*`` in the task space.
        radius: Threshold ``r`` [task-space units].
        max_speed: When given, also require ``||x_v||_inf <= max_speed`` for the velocity
            coordinates (the state counts as "at rest"); the distance adds the excess speed.
        reader: What turns an OMPL state into a numpy array (``read(state) -> array``); default
            ``layout.buffer()``.

    Raises:
        InvalidValueError: A point of the wrong size, a radius that is not positive and finite,
            a bad ``max_speed``, or neither a layout nor a reader.
    """

    def __init__(
        self,
        si: Any,
        layout: StateLayout | None,
        task_space: TaskSpace,
        center: Sequence[float] | FloatArray,
        radius: float,
        max_speed: float | None = None,
        *,
        reader: Any = None,
    ) -> None:
        super().__init__(si)
        if layout is None and reader is None:
            raise InvalidValueError("layout", None, "a StateLayout, or a reader with read(state) -> array")
        self.layout = layout
        self.task_space = task_space
        self.center = np.asarray(center, dtype=float).reshape(-1)
        if self.center.size != task_space.dimension:
            raise InvalidValueError(
                "goal", list(center), f"{task_space.dimension} task-space values ({task_space.name})"
            )
        if not (radius > 0 and math.isfinite(radius)):
            raise InvalidValueError("goal_radius", radius, "a positive finite radius")
        if max_speed is not None and not (max_speed > 0):
            raise InvalidValueError("goal_max_speed", max_speed, "a positive speed")
        if max_speed is not None and (layout is None or not layout.has_velocities):
            raise InvalidValueError("goal_max_speed", max_speed, "no speed bound: the state has no velocities")
        self.radius = float(radius)
        self.max_speed = max_speed
        self.setThreshold(self.radius)
        self._buf = reader if reader is not None else layout.buffer()  # type: ignore[union-attr]
        # the task space's angle coordinates (its angle_mask) are compared the short way round
        mask = np.asarray(getattr(task_space, "angle_mask", np.zeros(self.center.size, dtype=bool)), dtype=bool)
        self._angles = mask.reshape(-1) if mask.size == self.center.size and mask.any() else None

    def task_distance(self, y: FloatArray) -> FloatArray | float:
        """Distance of task-space point(s) ``y`` to the centre (angle coordinates the short way round)."""
        d = np.asarray(y, dtype=float) - self.center  # (a new array)
        if self._angles is not None:
            d[..., self._angles] = np.remainder(d[..., self._angles] + math.pi, 2 * math.pi) - math.pi
        return np.linalg.norm(d, axis=-1)

    def distance(self, x: FloatArray) -> float:
        """Goal distance of the numpy state ``x``."""
        dist = float(self.task_distance(self.task_space.project(x)))
        if self.max_speed is not None and self.layout is not None:
            n = self.layout.n_positions
            excess = float(np.max(np.abs(x[n:]))) - self.max_speed
            if excess > 0:
                dist = max(dist, self.radius) + excess
        return dist

    def distanceGoal(self, state: Any) -> float:  # noqa: N802 (OMPL's name)
        return self.distance(self._buf.read(state))
