"""Exact nearest neighbours under OMPL's state metric, for a growing point set, many queries at once.

Two pieces:

* :class:`EmbeddedMetric`: OMPL's distance of a compound space of ``SO2`` and ``RealVector``
  parts (the metric a :class:`~ompl_taskspace.planners.tree.StateMetric` reads from the space),

      d(a, b) = sum_g ||s_g * (a_g - b_g)||_2,    angle parts: |da| -> min(|da|, 2 pi - |da|),

  evaluated on *embedded* coordinates ``w = s * wrap(x)`` (``s`` = subspace weight times
  per-coordinate weight, angles wrapped into [-pi, pi)). The angle rule is OMPL's own
  (``SO2StateSpace::distance``), so the result equals OMPL's distance to rounding; it costs a few
  numpy calls on contiguous slices, no modulo and no fancy indexing.
* :class:`KDNearestNeighbors`: the nearest *active* stored point for each of ``B`` queries,
  exactly for that metric. Points can be deactivated (RG-RRT's used reachable points).

How the index stays exact: the points go into a periodic k-d tree (``scipy.spatial.cKDTree``
with ``boxsize``: periods on angle coordinates only) queried in the L1 norm, in coordinates
where L1 brackets the metric, ``d <= L1 <= c d``: one-dimensional parts (angles, a pendulum's
velocity) as they are (exact); two-dimensional parts (a car's x-y, an acrobot's velocities) as
their projections on four directions 45 deg apart, scaled by ``1 / (1 + sqrt 2)`` (an octagonal
norm, ``c = 1.0824``); larger parts as they are (``c = sqrt(n_g)``). So ``c = 1`` for the
pendulum (L1 *is* the metric) and ``1.0824`` for the acrobot and the car.

The tree's ``k`` nearest in L1 are ranked by the exact metric; the best, at ``d*``, is
certified when the ``k``-th L1 distance exceeds ``c d*`` (nothing farther in L1 can be nearer
in ``d``). Uncertified queries are repeated with ``4 k`` neighbours, and the few still
uncertified search the L1 ball of radius ``c d*``. Points added since the last build sit in a
tail searched by vectorised brute force; points deactivated by then are left out of the tree.
When the tree is rebuilt (``rebuild_rule``): ``"work"`` (the default) rebuilds once the brute-force
work spent on the tail since the last build (query-point distance pairs) reaches the cost of a
build, counted as ``n log2 n`` pairs (a build of ``n`` points costs about ``log2 n`` pair distances
per point: 325 ns against 15 ns at 20 000 points, 441 ns against 28 ns at 100 000, the acrobot's
metric), and the tail holds at least ``min_tail`` points. This is the rent-or-buy rule: the
total cost is at most twice that of the best rebuild schedule for the queries that came, whether
a planner queries many times per point (TS-RRT) or a fraction of a time (RG-RRT: about 0.2
queries per stored point, most of its entries are reachable points). ``"sqrt"`` (the rule before)
rebuilds when the tail outgrows ``max(min_tail, tail_factor sqrt(n))`` whatever the queries
cost: on RG-RRT's hand-built acrobot (seeds 1 and 2 of ``benchmarks/rg_propagation_cost.py``,
up to 137 000 stored points) 285 and 307 rebuilds, against 71 and 74 with ``"work"``. Either rule
gives the same answers (ties included, see :class:`KDNearestNeighbors`). Without scipy everything is brute
force (same answers). A query of few query-point pairs (queries x points x coordinates up to
8192, up to 16 coordinates) skips the tree and takes every point by brute force as well: cheaper
than a scipy call and its certificate, the same answers (RG-RRT's re-searches of one or two pending
samples whose nearest entry was just used are most of them).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners.tree import GrowingArray, StateMetric

try:  # scipy comes with the `fast` extra (and `bench`, `test`); without it the index is brute force
    from scipy.spatial import cKDTree as _KDTree
except ImportError:  # pragma: no cover - exercised only without scipy
    _KDTree = None

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

_TWO_PI = 2.0 * math.pi
_BRUTE_ELEMENTS = 1 << 17  # largest temporary of a brute-force block (queries x points x dim)
#: queries x points x dim up to which a query skips the tree: brute force over every point (measured on
#: 2 queries, 2-4 coordinates: 26-97 us against a tree query's 72-209 us up to 2000 points)
_SMALL_BRUTE = 1 << 13
# 4 unit directions 45 deg apart, scaled so that sum_i |<u_i, v>| >= ||v|| (its minimum is 1 + sqrt 2)
_OCTAGON = np.array([[math.cos(k * math.pi / 4) for k in range(4)], [math.sin(k * math.pi / 4) for k in range(4)]]) / (
    1.0 + math.sqrt(2.0)
)
_OCTAGON_RATIO = 2.0 * (math.cos(math.pi / 8) + math.cos(3 * math.pi / 8)) / (1.0 + math.sqrt(2.0))  # 1.0824
_COLUMNWISE_DIM = 16  # up to this dimension distances are evaluated one coordinate at a time
_REL = 1e-9  # slack of the L1 certificate against rounding
#: when :class:`KDNearestNeighbors` rebuilds its tree (see the module docstring)
REBUILD_RULES = ("work", "sqrt")


def _runs(mask: NDArray[np.bool_]) -> list[slice]:
    """Contiguous runs of True in ``mask`` as slices."""
    out: list[slice] = []
    i, n = 0, len(mask)
    while i < n:
        if mask[i]:
            j = i
            while j < n and mask[j]:
                j += 1
            out.append(slice(i, j))
            i = j
        else:
            i += 1
    return out


class EmbeddedMetric:
    """OMPL's state distance on embedded coordinates (see the module docstring).

    Args:
        metric: The :class:`StateMetric` of the space (parts, weights, angle coordinates).
    """

    def __init__(self, metric: StateMetric) -> None:
        self.metric = metric
        self.dim = metric.dim
        scale = np.empty(self.dim)
        single = np.zeros(self.dim, dtype=bool)
        self.multi: list[slice] = []
        for p in metric.parts:
            scale[p.start : p.stop] = p.weight * metric.weights[p.start : p.stop]
            if p.stop - p.start == 1:
                single[p.start] = True
            else:
                self.multi.append(slice(p.start, p.stop))
        self.scale = scale
        self.singles = _runs(single)
        self.periodic = metric.angle_mask & (scale != 0)
        self._scale_list = scale.tolist()
        self._periodic_list = self.periodic.tolist()
        self.angle_runs = _runs(self.periodic)
        #: embedded period of every coordinate (0: not periodic)
        self.period = np.where(self.periodic, _TWO_PI * np.abs(scale), 0.0)
        self._half = 0.5 * self.period
        # the k-d tree's coordinates: 1-D parts as they are; 2-D parts (x-y, two velocities) as
        # their projections on 4 directions 45 deg apart over 1 + sqrt 2 (an octagonal norm:
        # ||v|| <= L1 <= 1.0824 ||v||); larger parts as they are (||v|| <= L1 <= sqrt(n) ||v||)
        self._blocks: list[tuple[bool, int, int, int]] = []  # (octagon, start, stop, tree column)
        column = 0
        cone = 1.0
        for p in metric.parts:
            g = p.stop - p.start
            octagon = g == 2
            self._blocks.append((octagon, p.start, p.stop, column))
            column += 4 if octagon else g
            cone = max(cone, _OCTAGON_RATIO if octagon else math.sqrt(g))
        self.tree_dim = column
        self.cone = cone  # d <= L1(tree coordinates) <= cone * d
        self.tree_period = np.zeros(column)
        for octagon, a, b, col in self._blocks:
            if not octagon:
                self.tree_period[col : col + b - a] = self.period[a:b]
        self._tree_angles = np.flatnonzero(self.tree_period > 0)
        #: the k-d tree's ``boxsize``: None without a periodic coordinate (scipy's periodic query, with a
        #: period of 0 on every axis, takes the same neighbours about a third slower on a double integrator)
        self.tree_boxsize = self.tree_period if self._tree_angles.size else None
        self._parts = [
            [(c, abs(float(scale[c])), bool(self.periodic[c])) for c in range(p.start, p.stop)] for p in metric.parts
        ]

    def embed(self, X: FloatArray) -> FloatArray:
        """Embedded coordinates ``s * wrap(x)`` (a new array; angles in [-pi s, pi s))."""
        if self.dim <= _COLUMNWISE_DIM and np.ndim(X) == 1:
            # one short state: plain Python (Python's float % is numpy's remainder: fmod, then the
            # divisor's sign), a few numbers instead of a few numpy calls
            pi = math.pi
            return np.array(
                [
                    ((v + pi) % _TWO_PI - pi) * s if a else v * s
                    for v, s, a in zip(
                        np.asarray(X, dtype=float).tolist(), self._scale_list, self._periodic_list, strict=True
                    )
                ]
            )
        W = np.array(X, dtype=float)
        for r in self.angle_runs:
            W[..., r] = np.remainder(W[..., r] + math.pi, _TWO_PI) - math.pi
        W *= self.scale
        return W

    def tree_coords(self, W: FloatArray) -> FloatArray:
        """The k-d tree's coordinates of embedded points ``W`` ``(n, dim)``: periodic ones in [0, p)."""
        W = np.asarray(W, dtype=float).reshape(-1, self.dim)
        Z = np.empty((len(W), self.tree_dim))
        for octagon, a, b, col in self._blocks:
            if octagon:
                Z[:, col : col + 4] = W[:, a:b] @ _OCTAGON
            else:
                Z[:, col : col + b - a] = W[:, a:b]
        for c in self._tree_angles:
            z = Z[:, c] + 0.5 * self.tree_period[c]
            z[z >= self.tree_period[c]] = 0.0  # w + p/2 may round up to p itself
            Z[:, c] = z
        return Z

    def between(self, A: FloatArray, B: FloatArray) -> FloatArray:
        """Distance between embedded points ``A`` and ``B`` (broadcasting over leading axes)."""
        if self.dim <= _COLUMNWISE_DIM:
            return self._between_columns(A, B)
        D = np.abs(A - B)
        for r in self.angle_runs:
            seg = D[..., r]
            np.minimum(seg, self.period[r] - seg, out=seg)
        total: Any = None
        for r in self.singles:
            part = D[..., r].sum(-1)
            total = part if total is None else total + part
        for r in self.multi:
            seg = D[..., r]
            part = np.sqrt(np.einsum("...i,...i->...", seg, seg))
            total = part if total is None else total + part
        return np.asarray(total, dtype=float)

    def _between_columns(self, A: FloatArray, B: FloatArray) -> FloatArray:
        # one coordinate at a time: contiguous temporaries, about 5x faster than strided slices
        cols = []
        for c in range(self.dim):
            d = np.abs(A[..., c] - B[..., c])
            if self.periodic[c]:
                d = np.minimum(d, self.period[c] - d)
            cols.append(d)
        total: Any = None
        for r in self.singles:
            for c in range(r.start, r.stop):
                total = cols[c] if total is None else total + cols[c]
        for r in self.multi:
            sq = cols[r.start] * cols[r.start]
            for c in range(r.start + 1, r.stop):
                sq += cols[c] * cols[c]
            part = np.sqrt(sq)
            total = part if total is None else total + part
        return np.asarray(total, dtype=float)

    def distance(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """OMPL's distance between states ``a`` and ``b`` (broadcasting)."""
        return self.between(self.embed(a), self.embed(b))

    def pair(self, a: FloatArray, b: FloatArray) -> float:
        """OMPL's distance between two single states, in plain Python (a few us for small spaces)."""
        return self.pair_lists(a.tolist(), b.tolist())

    def pair_lists(self, la: list[float], lb: list[float]) -> float:
        """:meth:`pair` of two states given as lists of floats."""
        total = 0.0
        for part in self._parts:
            sq = 0.0
            single = len(part) == 1
            for c, s, angle in part:
                d = abs(la[c] - lb[c])
                if angle:
                    d = math.fmod(d, _TWO_PI)
                    if d > math.pi:
                        d = _TWO_PI - d
                d *= s
                if single:
                    total += d
                else:
                    sq += d * d
            if not single:
                total += math.sqrt(sq)
        return total


class KDNearestNeighbors:
    """Exact nearest active point for batches of queries (see the module docstring).

    Ties: of the active points at the least distance the one with the lowest index is the
    answer, so an answer depends on the stored points alone, not on when the tree was rebuilt
    (the tree's candidates come in L1 order, the tail's in index order; equal states are
    common, e.g. a car's reachable points where different paths meet).

    Args:
        metric: The state metric of the stored points.
        capacity: Initial capacity.
        candidates: Tree neighbours ranked exactly per query (``k``).
        min_tail: Smallest tail size that triggers a rebuild.
        tail_factor: The tail may grow to ``tail_factor * sqrt(n)`` points before a rebuild.
        use_tree: Use the k-d tree (False: brute force only).
        rebuild_rule: One of :data:`REBUILD_RULES` (see the module docstring).
    """

    def __init__(
        self,
        metric: StateMetric | EmbeddedMetric,
        capacity: int = 1024,
        candidates: int = 8,
        min_tail: int = 256,
        tail_factor: float = 1.5,
        use_tree: bool = True,
        rebuild_rule: str = "work",
    ) -> None:
        if rebuild_rule not in REBUILD_RULES:
            raise InvalidValueError("rebuild_rule", rebuild_rule, f"one of {', '.join(REBUILD_RULES)}")
        self.rebuild_rule = rebuild_rule
        self._tail_work = 0  # brute-force query-point pairs on the tail since the last build
        self.embedding = metric if isinstance(metric, EmbeddedMetric) else EmbeddedMetric(metric)
        self.dim = self.embedding.dim
        self._w = GrowingArray(self.dim, capacity)
        self._active = GrowingArray((), capacity, dtype=bool)
        self._ones: dict[int, NDArray[np.bool_]] = {}
        self.candidates = int(candidates)
        self.min_tail = int(min_tail)
        self.tail_factor = float(tail_factor)
        self.use_tree = bool(use_tree) and _KDTree is not None
        self._tree: Any = None
        self._built = 0  # points [0, _built) were considered at the last build
        self._tree_ids = np.zeros(0, dtype=np.intp)  # the (then active) points in the tree
        self.escalations = 0  # queries repeated with more candidates
        self.ball_searches = 0  # queries settled by a ball search
        self.queries = 0
        self.rebuilds = 0
        self.inactive = 0

    # ----------------------------------------------------------------- storage
    def add(self, point: FloatArray) -> int:
        """Store one state; return its index."""
        self._active.append(True)
        return self._w.append(self.embedding.embed(point))

    def extend(self, points: FloatArray) -> IntArray:
        """Store several states (rows); return their indices."""
        W = self.embedding.embed(np.asarray(points, dtype=float).reshape(-1, self.dim))
        ones = self._ones.get(len(W))
        if ones is None:  # len(W) True values, one read-only array per length
            ones = self._ones[len(W)] = np.ones(len(W), dtype=bool)
            ones.flags.writeable = False
        self._active.extend(ones)
        return self._w.extend(W)

    def deactivate(self, index: int) -> None:
        """Exclude point ``index`` from future answers."""
        if self._active.view[index]:
            self._active.view[index] = False
            self.inactive += 1

    def deactivate_many(self, indices: IntArray) -> None:
        """Exclude the points ``indices`` (distinct) from future answers."""
        view = self._active.view
        indices = indices[view[indices]]
        view[indices] = False
        self.inactive += int(indices.size)

    @property
    def active(self) -> NDArray[np.bool_]:
        """Which stored points are active (a view)."""
        return self._active.view

    @property
    def embedded(self) -> FloatArray:
        """The stored points' embedded coordinates (a view)."""
        return self._w.view

    def __len__(self) -> int:
        return len(self._w)

    def clear(self) -> None:
        self._w.clear()
        self._active.clear()
        self._tree = None
        self._built = 0
        self._tree_ids = np.zeros(0, dtype=np.intp)
        self._tail_work = 0
        self.queries = 0
        self.inactive = 0

    def _maybe_rebuild(self) -> None:
        n = len(self._w)
        tail = n - self._built
        if not self.use_tree or tail <= self.min_tail:
            return
        if self.rebuild_rule == "work":
            if self._tail_work < (n - self.inactive) * math.log2(n):
                return
        elif tail <= self.tail_factor * math.sqrt(n):
            return
        ids = np.flatnonzero(self._active.view)  # deactivated points stay out of the new tree
        self._built = n
        self._tail_work = 0
        if ids.size == 0:
            self._tree, self._tree_ids = None, ids
            return
        data = self.embedding.tree_coords(self._w.view[ids])
        self._tree = _KDTree(
            data, leafsize=16, balanced_tree=False, compact_nodes=False, boxsize=self.embedding.tree_boxsize
        )
        self._tree_ids = ids
        self.rebuilds += 1

    # ----------------------------------------------------------------- queries
    def nearest(self, query: FloatArray) -> tuple[int, float]:
        """Index and distance of the active point nearest to ``query`` (``(-1, inf)`` if none)."""
        idx, dist = self.nearest_many(np.asarray(query, dtype=float)[None])
        return int(idx[0]), float(dist[0])

    def nearest_many(self, queries: FloatArray, embedded: bool = False) -> tuple[IntArray, FloatArray]:
        """For each row of ``queries`` ``(B, dim)``: the nearest active point's index and distance.

        Args:
            queries: States (or embedded coordinates when ``embedded``).
            embedded: The queries are already embedded (:meth:`EmbeddedMetric.embed`).

        Returns:
            Indices (-1 where no point is active) and distances (inf there).
        """
        Wq = np.asarray(queries, dtype=float).reshape(-1, self.dim)
        if not embedded:
            Wq = self.embedding.embed(Wq)
        B = len(Wq)
        self.queries += B
        n = len(self._w)
        if 0 < B * n * self.dim <= _SMALL_BRUTE and self.dim <= _COLUMNWISE_DIM:
            # few query-point pairs: every stored point by brute force costs less than a tree query (a
            # scipy call and its certificate); the same answers (exact distances, the lowest index of
            # the least distance), and the tree is left to be rebuilt when the tail's work asks for it
            D = self.embedding.between(self._w.view[None, :, :], Wq[:, None, :])  # (B, n)
            D[:, ~self._active.view] = np.inf
            j = D.argmin(axis=1)
            dj = D[np.arange(B), j]
            return np.where(np.isfinite(dj), j, -1).astype(np.intp, copy=False), dj
        self._maybe_rebuild()
        best_d = np.full(B, np.inf)
        best_i = np.full(B, -1, dtype=np.intp)
        n = len(self._w)
        if n == 0 or B == 0:
            return best_i, best_d
        W = self._w.view
        active = self._active.view
        m = self._built
        if self._tree is not None:
            best_i, best_d = self._tree_part(Wq, W, active)
        if m < n:
            self._tail_work += B * (n - m)
            tail = W[m:n]
            dead = ~active[m:n]
            chunk = max(1, _BRUTE_ELEMENTS // ((n - m) * self.dim))
            between = self.embedding.between
            for s in range(0, B, chunk):
                q = Wq[s : s + chunk]
                D = between(tail[None, :, :], q[:, None, :])  # (chunk, n - m)
                D[:, dead] = np.inf
                j = np.argmin(D, axis=1)
                dj = D[np.arange(len(q)), j]
                better = dj < best_d[s : s + chunk]
                best_d[s : s + chunk] = np.where(better, dj, best_d[s : s + chunk])
                best_i[s : s + chunk] = np.where(better, j + m, best_i[s : s + chunk])
        best_i[~np.isfinite(best_d)] = -1
        return best_i, best_d

    def _tree_part(self, Wq: FloatArray, W: FloatArray, active: NDArray[np.bool_]) -> tuple[IntArray, FloatArray]:
        ids = self._tree_ids
        m = ids.size
        B = len(Wq)
        between = self.embedding.between
        Zq = self.embedding.tree_coords(Wq)
        bd = np.full(B, np.inf)
        bi = np.full(B, -1, dtype=np.intp)
        rows = np.arange(B)
        k = min(self.candidates, m)
        cone = self.embedding.cone
        while rows.size:
            l1, ii = self._tree.query(Zq[rows], k=k, p=1)
            l1 = np.asarray(l1).reshape(rows.size, k)
            ii = ids[np.asarray(ii, dtype=np.intp).reshape(rows.size, k)]
            exact = between(W[ii], Wq[rows, None, :])
            exact[~active[ii]] = np.inf
            # the candidates come in L1 order: of those at the least exact distance take the lowest index
            dmin = exact.min(axis=1)
            bd[rows] = dmin
            bi[rows] = np.where(exact == dmin[:, None], ii, np.iinfo(np.intp).max).min(axis=1)
            if k == m:
                break
            # certified: nothing beyond the k-th L1 neighbour can be nearer in the exact metric
            unsure = ~(l1[:, -1] > cone * bd[rows] * (1.0 + _REL) + 1e-12)
            rows = rows[unsure]
            if k >= 4 * self.candidates:
                break
            self.escalations += rows.size
            k = min(4 * k, m)
        for q in rows.tolist():  # rare: search the L1 ball that must contain the nearest point
            self.ball_searches += 1
            radius = cone * float(bd[q]) * (1.0 + _REL) + 1e-12
            cand = (
                ids
                if not math.isfinite(radius)
                # sorted: scipy leaves a single point's ball unsorted, and argmin below needs index order
                else ids[np.sort(np.asarray(self._tree.query_ball_point(Zq[q], radius, p=1), dtype=np.intp))]
            )
            if cand.size == 0:
                continue
            d = between(W[cand], Wq[q])
            d[~active[cand]] = np.inf
            t = int(np.argmin(d))  # cand is in index order: the lowest index of the least distance
            if d[t] < bd[q] or (d[t] == bd[q] and cand[t] < bi[q]):
                bd[q], bi[q] = d[t], cand[t]
        return bi, bd
