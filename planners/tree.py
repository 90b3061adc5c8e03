"""Shared tree pieces: the search tree and its solution path, array storage, metrics, nearest neighbours.

* :class:`Tree`: the nodes of a tree grown by controls (TS-RRT, RG-RRT and BoundingRRT grow
  one): states, parents, the control and duration of the edge into each node, goal distances,
  as growing numpy arrays; :meth:`Tree.path_to` walks the parent links back to the root.
* :class:`TreePlanner`: a :class:`~ompl_taskspace.planners.base.PlannerBase` that searches with
  one :class:`Tree`: access to its arrays and the report of the result to OMPL (an exact
  solution, or the node nearest the goal as an approximate one).
* :class:`GrowingArray`: rows appended to a preallocated array that doubles when full (amortised
  O(1) append, contiguous storage for vectorised queries).
* :class:`StateMetric`: OMPL's distance of a state space, computed on numpy arrays for many
  states at once. It reads the space's structure (compound subspaces and their weights;
  ``SO2StateSpace`` = shortest arc, ``RealVectorStateSpace`` = Euclidean norm, nested compounds
  such as ``SE2StateSpace`` included), so it works on any user's space built from those; other
  subspaces raise a :class:`~ompl_taskspace.core.exceptions.PlannerError` that lists what is supported.
  :meth:`StateMetric.real_vector` is the metric of a plain real vector (a task space) without an
  OMPL space.
* :class:`NearestNeighbors`: exact nearest neighbour by one vectorised distance evaluation over
  the stored points: O(n d) arithmetic in numpy and no Python loop per query. For the task
  spaces (2-4 dimensions) and trees (10^3-10^5 nodes) of this package one query costs tens of
  microseconds.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.planners.base import PlannerBase

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace.planners")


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

    Attributes:
        exact: Whether the metric is OMPL's distance of ``space``. A subclass of one of those spaces with a
            distance of its own (``DubinsStateSpace``, ``ReedsSheppStateSpace``: a car's shortest path length)
            gets the metric of the space it extends (``SE2StateSpace``'s), which is not its distance: then
            ``exact`` is False and :attr:`inexact` names the space.
    """

    #: the spaces whose distance the metric computes (the weighted sum of its parts' norms)
    EXACT_TYPES = (ob.SO2StateSpace, ob.RealVectorStateSpace, ob.SE2StateSpace, ob.CompoundStateSpace)

    def __init__(self, space: Any, weights: FloatArray | None = None) -> None:
        self.parts: list[_Part] = []
        self.inexact: str | None = None
        self._layout(self._walk(space, 0, 1.0), weights)

    @property
    def exact(self) -> bool:
        """Whether the metric is OMPL's distance of the space (class docstring)."""
        return self.inexact is None

    @classmethod
    def real_vector(cls, dim: int, weights: FloatArray | None = None) -> StateMetric:
        """The metric of a plain real vector space ``R^dim``, with no OMPL space built.

        It is the metric the constructor reads from ``RealVectorStateSpace(dim)`` (one
        Euclidean part of weight 1, no angle): ``d(a, b) = ||w * (a - b)||_2`` for the
        per-coordinate ``weights`` ``w`` (default 1). The space's bounds do not enter OMPL's
        distance, so none are needed.

        Args:
            dim: Dimension of the vectors.
            weights: Optional per-coordinate weights (``dim`` values).
        """
        if not (isinstance(dim, int | np.integer) and dim >= 1):
            raise PlannerError(f"a real vector metric needs a dimension >= 1, not {dim!r}")
        metric = cls.__new__(cls)
        metric.parts = [_Part("rv", 0, int(dim), 1.0)]
        metric._layout(int(dim), weights)
        return metric

    def _layout(self, size: int, weights: FloatArray | None) -> None:
        """Set the dimension, the angle coordinates of the parts and the per-coordinate weights."""
        self.dim = size
        self.angle_mask = np.zeros(size, dtype=bool)
        for p in self.parts:
            if p.kind == "so2":
                self.angle_mask[p.start] = True
        self.weights = np.ones(size) if weights is None else np.asarray(weights, dtype=float).reshape(size)

    def _walk(self, space: Any, offset: int, weight: float) -> int:
        if type(space) not in self.EXACT_TYPES and self.inexact is None:  # a subclass with a distance of its own
            self.inexact = f"{type(space).__name__} '{space.getName()}'"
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


class Tree:
    """The nodes of a tree grown by controls, stored as growing numpy arrays.

    Node ``i`` has a state ``X[i]``, a parent ``parent[i]`` (-1 for a root) and the edge that
    reached it from its parent: the control ``U[i]`` held for ``steps[i]`` propagation steps
    (zeros for a root); ``goal_dist[i]`` is its distance to the goal. Nodes are numbered in
    the order they were added, so a parent always has a smaller index than its children.

    The path to node ``n`` is its chain of parents ``n, parent[n], parent[parent[n]], ...`` up to
    a root, reversed: the states ``X[c_0], ..., X[c_K]`` of the chain ``c_0 (root), ..., c_K = n``
    and the ``K`` edges into ``c_1, ..., c_K`` (controls and durations). Walking it costs
    O(depth); adding a node is an amortised O(1) append per array.

    Args:
        state_dim: State dimension ``n``.
        control_dim: Control dimension ``m``.
        capacity: Initial capacity [nodes] (the arrays double when full).
    """

    def __init__(self, state_dim: int, control_dim: int, capacity: int = 1024) -> None:
        self.X = GrowingArray(state_dim, capacity)
        self.parent = GrowingArray((), capacity, dtype=np.int64)
        self.U = GrowingArray(control_dim, capacity)
        self.steps = GrowingArray((), capacity, dtype=np.int64)
        self.goal_dist = GrowingArray((), capacity)

    def __len__(self) -> int:
        return len(self.X)

    def add(self, x: FloatArray, parent: int, u: FloatArray | None, steps: int, goal_dist: float) -> int:
        """Add a node; return its index.

        Args:
            x: Its state.
            parent: Its parent's index (-1: a root).
            u: The control of the edge from the parent (None: zeros, for a root).
            steps: The edge's duration [propagation steps] (0 for a root).
            goal_dist: Its distance to the goal.
        """
        node = self.X.append(x)
        self.parent.append(parent)
        self.U.append(0.0 if u is None else u)
        self.steps.append(steps)
        self.goal_dist.append(goal_dist)
        return node

    def chain(self, node: int) -> list[int]:
        """The node indices from a root to ``node`` (root first)."""
        out = []
        par = self.parent.view
        while node >= 0:
            out.append(node)
            node = int(par[node])
        out.reverse()
        return out

    def path_to(self, node: int) -> tuple[list[FloatArray], list[FloatArray], list[int]]:
        """States (root first), controls and durations [steps] of the tree path ending at ``node`` (copies)."""
        chain = self.chain(node)
        states = [self.X[i].copy() for i in chain]
        controls = [self.U[i].copy() for i in chain[1:]]
        steps = [int(self.steps[i]) for i in chain[1:]]
        return states, controls, steps

    def edges(self) -> NDArray[np.int64]:
        """``(parent, child)`` index pairs of every edge ``(n - roots, 2)``."""
        par = self.parent.view
        child = np.flatnonzero(par >= 0)
        return np.stack((par[child], child), axis=1)

    def nearest_to_goal(self) -> int:
        """The node nearest to the goal among those reached by an edge (-1 if there is none).

        A root alone is no motion, so it is never the answer; ties go to the earliest node.
        """
        motions = np.flatnonzero(self.parent.view >= 0)
        if motions.size == 0:
            return -1
        return int(motions[np.argmin(self.goal_dist.view[motions])])


class TreePlanner(PlannerBase):
    """A planner that searches with one :class:`Tree` (TS-RRT, RG-RRT, BoundingRRT).

    Subclasses make :attr:`tree` in :meth:`_reset_tree` (``Tree(system.dim, system.control_dim)``,
    with their own node indices beside it), start ``solve`` with :meth:`_start_solve`, add nodes
    through :meth:`_grow` and end ``solve`` with :meth:`_finish`; ``clear`` makes a new tree and
    zeroes :attr:`counters`. The tree's arrays are also the planner's (``X``, ``U``, ``parent``,
    ``steps``, ``goal_dist``), and so are its path and edges (:meth:`path_to`, :meth:`tree_edges`).

    Attributes:
        tree: The search tree (None until the planner is set up).
        solution_edges: What an edge is called in the log line of an exact solution
            (``"motions"``, ``"primitives"``; None: no such line).
        counters: The planner's own counters in :attr:`stats`, next to the standard ones.
    """

    tree: Tree | None = None
    solution_edges: str | None = None
    counters: tuple[str, ...] = ()

    def _reset_tree(self) -> None:
        """Make an empty :attr:`tree` (and whatever else indexes the planner's nodes)."""
        raise NotImplementedError

    def _clear(self) -> None:
        if self.system is not None:
            self._reset_tree()
        self._reset_counters()

    def _reset_counters(self) -> None:
        for key in self.counters:
            self.stats[key] = 0

    def _the_tree(self) -> Tree:
        if self.tree is None:
            raise PlannerError(f"{self.getName()} has no tree yet: set it up first (setup() or solve())")
        return self.tree

    @property
    def X(self) -> GrowingArray:
        """Every node's state (rows)."""
        return self._the_tree().X

    @property
    def U(self) -> GrowingArray:
        """The control of the edge into every node (zeros for roots)."""
        return self._the_tree().U

    @property
    def parent(self) -> GrowingArray:
        """Every node's parent (-1 for roots)."""
        return self._the_tree().parent

    @property
    def steps(self) -> GrowingArray:
        """The duration of the edge into every node [propagation steps] (0 for roots)."""
        return self._the_tree().steps

    @property
    def goal_dist(self) -> GrowingArray:
        """Every node's distance to the goal."""
        return self._the_tree().goal_dist

    @property
    def tree_size(self) -> int:
        return 0 if self.tree is None else len(self.tree)

    def tree_states(self) -> FloatArray:
        """Every node's state ``(n, dim)`` (a copy)."""
        return self.X.view.copy()

    def tree_parents(self) -> NDArray[np.int64]:
        """Every node's parent (-1 for roots) (a copy)."""
        return self.parent.view.copy()

    def tree_controls(self) -> FloatArray:
        """The control of the edge into every node ``(n, m)`` (a copy)."""
        return self.U.view.copy()

    def tree_edges(self) -> NDArray[np.int64]:
        """``(parent, child)`` index pairs of every motion ``(n - roots, 2)``."""
        return self._the_tree().edges()

    def path_to(self, node: int) -> tuple[list[FloatArray], list[FloatArray], list[int]]:
        """States (root first), controls and step counts of the tree path ending at ``node``."""
        return self._the_tree().path_to(node)

    def _start_solve(self) -> Any:
        """The problem's goal at the start of ``solve``, the tree made again if ``clear`` removed it.

        Returns:
            The goal, or None (logged as an error) when the problem definition has none.
        """
        if self.tree is None:
            self._reset_tree()
        pdef = self.getProblemDefinition()
        goal = pdef.getGoal() if pdef is not None else None
        if goal is None:
            log.error("%s: the problem definition has no goal", self.getName())
        return goal

    def _grow(self, x: FloatArray, parent: int, u: FloatArray | None, steps: int, goal_dist: float) -> int:
        """Add a node to the tree (see :meth:`Tree.add`) and count it; return its index."""
        tree = self._the_tree()
        node = tree.add(x, parent, u, steps, goal_dist)
        self.stats["graph states"] = len(tree)
        if parent >= 0:
            self.stats["graph motions"] += 1
        return node

    def _finish(self, solution: int) -> Any:
        """Report the search's result to the problem definition, the OMPL way.

        A goal node (``solution >= 0``) gives an exact solution: the path to it, difference 0.
        Otherwise the node nearest to the goal (:meth:`Tree.nearest_to_goal`) gives an
        approximate one whose difference is its goal distance, as OMPL's ``control::RRT`` does;
        a tree without a single motion gives none (``TIMEOUT``). The path goes to the problem
        definition through :meth:`~ompl_taskspace.planners.base.PlannerBase.add_solution`
        (an ``oc.PathControl`` and ``addSolutionPath(path, approximate, difference, name)``).

        Args:
            solution: The goal node, or -1.

        Returns:
            The ``ob.PlannerStatus``: exact, approximate or timeout.
        """
        tree = self._the_tree()
        approximate = solution < 0
        node = solution
        difference = 0.0
        if approximate:
            node = tree.nearest_to_goal()
            if node < 0:
                return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
            difference = float(tree.goal_dist[node])
        states, controls, steps = tree.path_to(node)
        self.add_solution(states, controls, steps, approximate, difference)
        if approximate:
            log.info("%s: approximate solution, %.4g from the goal", self.getName(), difference)
            return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)
        if self.solution_edges is not None:
            log.info("%s: found a solution of %d %s", self.getName(), len(controls), self.solution_edges)
        return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
