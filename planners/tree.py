"""Shared tree pieces: a growable array store, OMPL's state metric in numpy, nearest neighbours.

* :class:`GrowingArray`: rows appended to a preallocated array that doubles when full (amortised
  O(1) append, contiguous storage for vectorised queries).
* :class:`StateMetric`: OMPL's distance of a state space, computed on numpy arrays for many
  states at once. It reads the space's structure (compound subspaces and their weights;
  ``SO2StateSpace`` = shortest arc, ``RealVectorStateSpace`` = Euclidean norm, nested compounds
  such as ``SE2StateSpace`` included), so it works on any user's space built from those; other
  subspaces raise a :class:`~ompl_taskspace.core.exceptions.PlannerError` that lists what is supported.
* :class:`NearestNeighbors`: exact nearest neighbour by one vectorised distance evaluation over
  the stored points: O(n d) arithmetic in numpy and no Python loop per query. For the task
  spaces (2-4 dimensions) and trees (10^3-10^5 nodes) of this package one query costs tens of
  microseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import PlannerError

FloatArray = NDArray[np.float64]


class GrowingArray:
    """A ``(n, dim)`` array that grows by appending rows.

    Args:
        dim: Row length (0-d rows are allowed via ``dim = ()`` semantics of ``shape``).
        capacity: Initial capacity.
        dtype: Element type.
    """

    def __init__(self, dim: int | tuple[int, ...], capacity: int = 1024, dtype: Any = float) -> None:
        shape = (dim,) if isinstance(dim, int) else tuple(dim)
        self._data = np.empty((max(1, capacity), *shape), dtype=dtype)
        self.size = 0

    def append(self, row: Any) -> int:
        """Append a row; return its index."""
        if self.size == len(self._data):
            grown = np.empty((2 * len(self._data), *self._data.shape[1:]), dtype=self._data.dtype)
            grown[: self.size] = self._data[: self.size]
            self._data = grown
        self._data[self.size] = row
        self.size += 1
        return self.size - 1

    def extend(self, rows: Any) -> NDArray[np.intp]:
        """Append several rows; return their indices."""
        rows = np.asarray(rows, dtype=self._data.dtype)
        k = len(rows)
        while self.size + k > len(self._data):
            grown = np.empty((2 * len(self._data), *self._data.shape[1:]), dtype=self._data.dtype)
            grown[: self.size] = self._data[: self.size]
            self._data = grown
        self._data[self.size : self.size + k] = rows
        self.size += k
        return np.arange(self.size - k, self.size)

    @property
    def view(self) -> NDArray[Any]:
        """The stored rows (a view; valid until the next append)."""
        return self._data[: self.size]

    def __getitem__(self, i: Any) -> Any:
        return self.view[i]

    def __len__(self) -> int:
        return self.size

    def clear(self) -> None:
        self.size = 0


@dataclass(frozen=True)
class _Part:
    kind: str  # "so2" | "rv"
    start: int
    stop: int
    weight: float


class StateMetric:
    """OMPL's distance of a state space, vectorised over numpy states.

    Args:
        space: An OMPL state space built from ``SO2StateSpace``, ``RealVectorStateSpace`` and
            compound spaces of them (``SE2StateSpace`` too).
        weights: Optional extra per-coordinate weights (multiplying each coordinate's
            difference before the subspace norm); default 1.
    """

    def __init__(self, space: Any, weights: FloatArray | None = None) -> None:
        self.parts: list[_Part] = []
        size = self._walk(space, 0, 1.0)
        self.dim = size
        self.angle_mask = np.zeros(size, dtype=bool)
        for p in self.parts:
            if p.kind == "so2":
                self.angle_mask[p.start] = True
        self.weights = np.ones(size) if weights is None else np.asarray(weights, dtype=float).reshape(size)

    def _walk(self, space: Any, offset: int, weight: float) -> int:
        if isinstance(space, ob.SO2StateSpace):
            self.parts.append(_Part("so2", offset, offset + 1, weight))
            return offset + 1
        if isinstance(space, ob.RealVectorStateSpace):
            n = int(space.getDimension())
            self.parts.append(_Part("rv", offset, offset + n, weight))
            return offset + n
        if space.isCompound():
            for i in range(space.getSubspaceCount()):
                offset = self._walk(space.getSubspace(i), offset, weight * float(space.getSubspaceWeight(i)))
            return offset
        raise PlannerError(
            f"state space '{space.getName()}' ({type(space).__name__}) has no numpy metric; supported: "
            "SO2StateSpace, RealVectorStateSpace and compound spaces of them (e.g. SE2StateSpace)"
        )

    def difference(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """``a - b`` (broadcasting) with SO2 coordinates the short way round."""
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        m = self.angle_mask
        if m.any():
            d[..., m] = np.remainder(d[..., m] + math.pi, 2 * math.pi) - math.pi
        return d

    def distance(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Distance between ``a`` and ``b`` (broadcasting over leading axes)."""
        d = self.difference(a, b) * self.weights
        total: Any = 0.0
        for p in self.parts:
            seg = d[..., p.start : p.stop]
            total = total + p.weight * (np.abs(seg[..., 0]) if p.kind == "so2" else np.sqrt((seg * seg).sum(-1)))
        return np.asarray(total, dtype=float)


class NearestNeighbors:
    """Exact nearest neighbours over a growing point set (vectorised brute force).

    Args:
        dim: Point dimension.
        metric: A :class:`StateMetric` (any object with ``distance(points, query)``); default
            the Euclidean norm.
        capacity: Initial capacity.
    """

    def __init__(self, dim: int, metric: Any | None = None, capacity: int = 1024) -> None:
        self.points = GrowingArray(dim, capacity)
        self.metric = metric
        self.queries = 0

    def add(self, point: FloatArray) -> int:
        return self.points.append(point)

    def extend(self, points: FloatArray) -> NDArray[np.intp]:
        return self.points.extend(points)

    def distances(self, query: FloatArray) -> FloatArray:
        """Distance from every stored point to ``query``."""
        pts = self.points.view
        if self.metric is None:
            d = pts - query
            return np.sqrt(np.einsum("ij,ij->i", d, d))
        return self.metric.distance(pts, query)

    def nearest(self, query: FloatArray) -> tuple[int, float]:
        """Index of the stored point nearest to ``query`` and its distance."""
        if len(self.points) == 0:
            raise PlannerError("nearest neighbour query on an empty set")
        self.queries += 1
        d = self.distances(query)
        i = int(np.argmin(d))
        return i, float(d[i])

    def __len__(self) -> int:
        return len(self.points)

    def clear(self) -> None:
        self.points.clear()
        self.queries = 0
