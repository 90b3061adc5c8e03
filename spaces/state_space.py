"""OMPL state and control spaces built from a robot's degrees of freedom.

A :class:`StateLayout` is the bridge between a numpy state vector and an OMPL state:

* positions in :class:`~ompl_taskspace.robots.robot.Dof` order, then (for dynamic robots)
  velocities in the same order;
* an unbounded angle (continuous revolute joint, planar heading) becomes an ``SO2StateSpace``;
  consecutive bounded coordinates are grouped into one bounded ``RealVectorStateSpace``; the
  velocities are one bounded ``RealVectorStateSpace``;
* when everything is one bounded real vector (a kinematic arm with joint limits) the space is
  a plain ``RealVectorStateSpace`` (no compound overhead, even at 1500 dimensions).

OMPL's serialization of such a space is exactly the numpy vector above, so the conversion is a
single memcpy (:mod:`~ompl_taskspace.spaces.conversions`).

The layout's :meth:`StateLayout.distance` equals the OMPL space's ``distance`` (a weighted sum
over subspaces of SO2 arc lengths and Euclidean norms), so planners that work on numpy arrays
measure exactly what OMPL measures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import control as oc

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.robot import Dof
from ompl_taskspace.spaces.conversions import Buffer

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _Group:
    kind: str  # "so2" | "rv"
    start: int
    stop: int
    weight: float


class StateLayout:
    """The OMPL state space of a robot, and the numpy view of its states.

    Args:
        dofs: The robot's degrees of freedom.
        velocities: Include velocity coordinates (dynamic robots).
        velocity_limit: Override of the velocity bounds (scalar or per dof) [rad/s or m/s].
        velocity_weight: Weight of the velocity subspace in the distance (position weight 1).
        position_bounds: Override of the bounds of linear coordinates ``{dof name: (lo, hi)}``.
    """

    def __init__(
        self,
        dofs: Sequence[Dof],
        *,
        velocities: bool = False,
        velocity_limit: float | Sequence[float] | None = None,
        velocity_weight: float = 0.5,
        position_bounds: dict[str, tuple[float, float]] | None = None,
    ) -> None:
        self.dofs = tuple(dofs)
        n = len(self.dofs)
        self.n_positions = n
        self.has_velocities = velocities
        self.dim = 2 * n if velocities else n
        if not velocity_weight > 0:
            raise InvalidValueError("velocity_weight", velocity_weight, "a positive weight")
        bounds = dict(position_bounds or {})
        low = np.empty(self.dim)
        high = np.empty(self.dim)
        angle = np.zeros(self.dim, dtype=bool)
        names: list[str] = []
        for i, d in enumerate(self.dofs):
            names.append(d.name)
            if d.wraps:
                angle[i] = True
                low[i], high[i] = -math.pi, math.pi
            else:
                lo, hi = bounds.get(d.name, (d.lower, d.upper))
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise InvalidValueError(
                        f"bounds of '{d.name}'", (lo, hi), "finite lower < upper bounds for a bounded coordinate"
                    )
                low[i], high[i] = lo, hi
        if velocities:
            if velocity_limit is None:
                vmax = np.array([d.velocity for d in self.dofs])
            else:
                vmax = np.broadcast_to(np.asarray(velocity_limit, dtype=float), (n,)).copy()
            bad = [d.name for d, v in zip(self.dofs, vmax, strict=True) if not (math.isfinite(v) and v > 0)]
            if bad:
                raise InvalidValueError(
                    "velocity_limit", velocity_limit, f"finite positive velocity bounds (missing for {bad})"
                )
            low[n:] = -vmax
            high[n:] = vmax
            names += [f"{d.name}/velocity" for d in self.dofs]
        self.low = low
        self.high = high
        self.angle_mask = angle
        self.names = names
        self.velocity_weight = float(velocity_weight)
        self.groups = self._groups()
        self.space = self._build()
        self.space.setup()
        self._buffer = Buffer(self.space)
        if self._buffer.size != self.dim:
            raise InvalidValueError("state layout", self.names, "a space serializing to one double per coordinate")

    # ----------------------------------------------------------------- construction
    def _groups(self) -> list[_Group]:
        groups: list[_Group] = []
        n = self.n_positions
        i = 0
        while i < n:
            if self.angle_mask[i]:
                groups.append(_Group("so2", i, i + 1, 1.0))
                i += 1
            else:
                j = i
                while j < n and not self.angle_mask[j]:
                    j += 1
                groups.append(_Group("rv", i, j, 1.0))
                i = j
        if self.has_velocities:
            groups.append(_Group("rv", n, 2 * n, self.velocity_weight))
        return groups

    def _real_vector(self, start: int, stop: int) -> ob.RealVectorStateSpace:
        space = ob.RealVectorStateSpace(stop - start)
        b = ob.RealVectorBounds(stop - start)
        for k in range(stop - start):
            b.setLow(k, float(self.low[start + k]))
            b.setHigh(k, float(self.high[start + k]))
        space.setBounds(b)
        return space

    def _build(self) -> ob.StateSpace:
        if len(self.groups) == 1 and self.groups[0].kind == "rv":
            g = self.groups[0]
            return self._real_vector(g.start, g.stop)
        space = ob.CompoundStateSpace()
        for g in self.groups:
            sub = ob.SO2StateSpace() if g.kind == "so2" else self._real_vector(g.start, g.stop)
            space.addSubspace(sub, g.weight)
        return space

    # ----------------------------------------------------------------- conversions
    def buffer(self) -> Buffer:
        """A new reusable conversion buffer for this space (one per thread of use)."""
        return Buffer(self.space)

    def to_numpy(self, state: ob.State) -> FloatArray:
        """A new array with the coordinates of an OMPL state."""
        return self._buffer.read(state).copy()

    def from_numpy(self, x: FloatArray, state: ob.State) -> None:
        """Write the coordinates ``x`` into an OMPL state."""
        self._buffer.write(np.asarray(x, dtype=float), state)

    def alloc_state(self, x: FloatArray | None = None) -> ob.State:
        """Allocate an OMPL state, filled with ``x`` when given."""
        state = self.space.allocState()
        if x is not None:
            self.from_numpy(x, state)
        return state

    # ----------------------------------------------------------------- geometry
    def wrap(self, x: FloatArray) -> FloatArray:
        """Wrap the angle coordinates of ``x`` (``(..., dim)``) into [-pi, pi), in place."""
        m = self.angle_mask
        if m.any():
            x[..., m] = np.remainder(x[..., m] + math.pi, 2 * math.pi) - math.pi
        return x

    def difference(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """``a - b`` with angle coordinates taken the short way round (in [-pi, pi))."""
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        return self.wrap(d)

    def distance(self, a: FloatArray, b: FloatArray) -> FloatArray | float:
        """OMPL's distance between ``a`` and ``b`` (broadcasting over leading axes)."""
        d = np.abs(self.difference(a, b))
        total: FloatArray | float = 0.0
        for g in self.groups:
            part = d[..., g.start : g.stop]
            total = total + g.weight * (part[..., 0] if g.kind == "so2" else np.sqrt((part * part).sum(-1)))
        return total

    def satisfies_bounds(self, x: FloatArray) -> bool | np.bool_ | NDArray[np.bool_]:
        """Whether ``x`` (``(..., dim)``) lies in the bounds (angles always do)."""
        x = np.asarray(x, dtype=float)
        inside = (x >= self.low - 1e-12) & (x <= self.high + 1e-12)
        inside |= self.angle_mask
        return inside.all(-1)

    def sample_uniform(self, rng: np.random.Generator, size: int | None = None) -> FloatArray:
        """Uniform samples inside the bounds."""
        shape = (self.dim,) if size is None else (size, self.dim)
        return rng.uniform(self.low, self.high, size=shape)


def control_space(layout: StateLayout, low: FloatArray, high: FloatArray) -> oc.RealVectorControlSpace:
    """A bounded ``RealVectorControlSpace`` over ``layout.space``."""
    low = np.asarray(low, dtype=float)
    high = np.asarray(high, dtype=float)
    if low.shape != high.shape or low.ndim != 1 or low.size == 0 or np.any(~(low < high)):
        raise InvalidValueError("control bounds", (low, high), "1-D arrays with low < high")
    cs = oc.RealVectorControlSpace(layout.space, int(low.size))
    b = ob.RealVectorBounds(int(low.size))
    for k in range(low.size):
        b.setLow(k, float(low[k]))
        b.setHigh(k, float(high[k]))
    cs.setBounds(b)
    cs.setup()
    return cs
