"""Free space of a planar chain: task samples where its hand can be, and a clearance potential of its joints.

Two callbacks TSRRT takes from a problem (``TSRRT(..., task_sampler=fn, clearance=fn)``; the
planner and its controller know no geometry): :class:`FreeHandSampler`, the task sampler below,
and :class:`ChainClearance`, the potential of the kinematic controller's ``null_space =
"clearance"`` objective (its section at the end).

**Task samples.**

TS-RRT draws its task samples uniformly in the task space's bounds unless it is given a task
sampler (``TSRRT(..., task_sampler=fn)``, ``fn(rng) -> y``). For an end-effector task space the
bounds are the reach disc's bounding square, and in a confined world most of that square is
obstacle: in OMPL's corridor at N = 50 (problems/planar_manipulator.py) about 96 % of the square
``[-1, 1]^2`` around the base is inside the boxes or the world's walls. A sample there is a hand
position no configuration has, and the node nearest it (by the task-space Voronoi bias) is pulled
straight into the wall between them. :class:`FreeHandSampler` draws instead from the *admissible
set*

    F = { y in [low, high] : |y - b| <= L,  d(y, O_k) > r  for every obstacle O_k },

``b`` the chain's base, ``L`` its length (every point within it is reached by some posture of a
chain with unbounded or +-pi joints), ``r`` the link capsules' radius (the hand is the last
capsule's end point, so it cannot come closer to an obstacle than ``r``), by rejection: points
uniform in the bounds, in batches, the first admissible one returned. ``F`` is a superset of the
hand positions of valid configurations (links other than the hand's may still collide), so the
draw is uniform over a set that contains every reachable hand position and little else of the
obstacles.

The distances are the exact point-to-shape distances of the planar obstacles (discs and rotated
rectangles, as the vectorised checker of ``core/collision.py`` sees them), vectorised over the
batch and the obstacles: a rectangle ``(c, h, yaw)`` gives ``|max(|R^T (y - c)| - h, 0)|`` (0
inside), a disc ``(c, rho)`` gives ``max(|y - c| - rho, 0)``.

**A clearance potential** (the obstacle-avoidance objective of Maciejewski & Klein, "Obstacle
avoidance for kinematically redundant manipulators in dynamically varying environments", IJRR
1985, as a gradient in the J⁺ null space). With the joint points ``p_1 .. p_{N-1}`` of the chain
(base ``p_0`` fixed; the hand ``p_N`` left out: it is the task point, which a null-space motion
cannot move, so its term would only add to ``U`` what no null-space step can remove, and the
controller's step, scaled by ``U``, would overshoot near a wall-side goal: in OMPL's corridor at
N = 10, whose goal lies 0.03 m from a box, that left 8 of 8 development seeds unsolved in 8000
checks, the best nodes a median 0.0042 m from the goal), their distances ``d_jk`` to the obstacles ``O_k`` and an influence distance ``d_0``,

    U(q) = 1/2 sum_{j < N} sum_k max(0, d_0 - d_jk)^2                         [m^2]

is zero when every joint keeps ``d_0`` from every obstacle and grows as one comes closer. Its
gradient in the point ``p_j`` is ``g_j = -sum_k max(0, d_0 - d_jk) n_jk`` (``n_jk`` the unit
normal pointing away from ``O_k``), and since joint ``i`` turns every point after it about ``p_i``,
``dp_j/dq_i = perp(p_j - p_i)`` for ``i < j`` (``perp`` the rotation by +90 degrees), so

    dU/dq_i = sum_{i < j < N} (p_j - p_i) x g_j = S_i - p_i x G_i,
    S_i = sum_{i < j < N} p_j x g_j,   G_i = sum_{i < j < N} g_j            [m^2/rad]

(``a x b = a_u b_w - a_w b_u``): two reverse cumulative sums, ``O(N M)`` numpy over the ``N`` joints
and ``M`` obstacles, no Python loop over links or obstacles. In a passage of half-width ``w``
(OMPL's corridor strip, the constricted problem's channel) ``d_0 = w`` makes ``U`` zero only on the
passage's centre line, so the null-space descent of ``U`` folds the chain along it instead of
bending it into the walls.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_taskspace.core.collision import point_segment_distance, segment_rect_pair_distance
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.world import World

FloatArray = NDArray[np.float64]


class _PlanarObstacles:
    """A world's planar obstacles as arrays, for the vectorised distances of the classes below."""

    def _set_obstacles(self, world: World) -> None:
        """Box centres ``(k, 2)``, half sizes ``(k, 2)`` and the cosines and sines of their yaws ``(k,)``; disc
        centres ``(m, 2)`` and radii ``(m,)`` [m, -]."""
        rects, circles = world.rects, world.circles
        self._rect_rows = rects  # (u, w, half_u, half_w, yaw), the planar checker's rows
        self._rect_centres, self._rect_half = rects[:, :2], rects[:, 2:4]
        self._rect_cos, self._rect_sin = np.cos(rects[:, 4]), np.sin(rects[:, 4])
        self._circle_centres, self._circle_radii = circles[:, :2], circles[:, 2]


class FreeHandSampler(_PlanarObstacles):
    """Uniform task samples in the admissible set of a planar chain's hand (module docstring).

    Args:
        low, high: The task space's sampling bounds [m].
        base: The chain's base position [m].
        reach: The chain's length ``L`` [m].
        world: The obstacles (planar kinds only: ``circle``, ``rect``).
        margin: Least distance of an admissible point from an obstacle [m] (the link radius).
        batch: Points drawn per rejection round.
        max_rounds: Rounds before giving up (then :class:`InvalidValueError`: the set is empty or
            too small to sample).

    Attributes:
        draws: Points drawn so far (admissible or not).
        samples: Admissible points returned so far.
    """

    name = "free hand"

    def __init__(
        self,
        low: ArrayLike,
        high: ArrayLike,
        base: ArrayLike,
        reach: float,
        world: World,
        margin: float,
        *,
        batch: int = 64,
        max_rounds: int = 10_000,
    ) -> None:
        self.low = np.asarray(low, dtype=float).reshape(2)
        self.high = np.asarray(high, dtype=float).reshape(2)
        self.base = np.asarray(base, dtype=float).reshape(2)
        if not (reach > 0 and math.isfinite(reach)):
            raise InvalidValueError("reach", reach, "a positive finite length [m]")
        if not (margin >= 0 and math.isfinite(margin)):
            raise InvalidValueError("margin", margin, "a finite distance >= 0 [m]")
        if not world.all_planar:
            kinds = sorted({o.kind for o in world.obstacles if not o.planar})
            raise InvalidValueError("obstacles", kinds, "planar obstacles (circle, rect) for the free-hand sampler")
        if not (isinstance(batch, int) and batch >= 1 and isinstance(max_rounds, int) and max_rounds >= 1):
            raise InvalidValueError("batch, max_rounds", (batch, max_rounds), "integers >= 1")
        self.reach = float(reach)
        self.margin = float(margin)
        self.batch = batch
        self.max_rounds = max_rounds
        self._set_obstacles(world)
        self.draws = 0
        self.samples = 0

    def clearance(self, Y: FloatArray) -> FloatArray:
        """The distance of each point ``Y`` ``(B, 2)`` to the nearest obstacle [m] (0 inside one; inf without any)."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        out = np.full(len(Y), np.inf)
        if len(self._rect_centres):
            d = Y[:, None, :] - self._rect_centres[None]
            c, s = self._rect_cos, self._rect_sin
            local = np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)
            q = np.maximum(np.abs(local) - self._rect_half[None], 0.0)
            out = np.minimum(out, np.sqrt((q * q).sum(-1)).min(axis=1))
        if len(self._circle_centres):
            d = np.linalg.norm(Y[:, None, :] - self._circle_centres[None], axis=-1) - self._circle_radii[None]
            out = np.minimum(out, np.maximum(d, 0.0).min(axis=1))
        return out

    def admissible(self, Y: FloatArray) -> NDArray[np.bool_]:
        """Whether each point ``Y`` ``(B, 2)`` is in the admissible set: in the bounds, in reach, clear."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        inside = np.all((Y >= self.low) & (Y <= self.high), axis=1)
        reach = ((Y - self.base) ** 2).sum(-1) <= self.reach * self.reach
        return inside & reach & (self.clearance(Y) > self.margin)

    def visible(self, Y: FloatArray, y: FloatArray) -> NDArray[np.bool_]:
        """Whether the straight segment from each point ``Y`` ``(B, 2)`` to ``y`` ``(2,)`` keeps more than the margin
        from every obstacle [-] (TSRRT's ``task_visible`` hook: which tree nodes' hands see a task sample).

        The segment-rectangle distances of the planar checker (``core/collision.py``), and for a disc
        ``(c, rho)`` the distance from ``c`` to the segment minus ``rho``; ``O(B M)`` numpy. A broad phase
        first: a segment can come within the margin of a rectangle only if its bounding box, in the
        rectangle's frame, overlaps the rectangle grown by the margin (plus ``1e-9`` m for rounding), so the
        exact distance is computed for those (segment, rectangle) pairs alone
        (``segment_rect_pair_distance``, the same arithmetic element by element): the same answers as the
        exact distances of every pair, at a fraction of their cost where most segments pass far from most
        rectangles.
        """
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        y = np.asarray(y, dtype=float).reshape(1, 2)
        ok = np.ones(len(Y), dtype=bool)
        if len(self._rect_rows):
            c, s = self._rect_cos, self._rect_sin
            dA = Y[:, None, :] - self._rect_centres[None]  # (B, M, 2)
            dB = y[:, None, :] - self._rect_centres[None]  # (1, M, 2)
            grown = self._rect_half + (self.margin + 1e-9)
            overlap = np.ones((len(Y), len(self._rect_rows)), dtype=bool)
            for u, v, h in ((c, s, grown[:, 0]), (-s, c, grown[:, 1])):  # the rectangle's two axes
                a, b = u * dA[..., 0] + v * dA[..., 1], u * dB[..., 0] + v * dB[..., 1]
                overlap &= (np.minimum(a, b) <= h) & (np.maximum(a, b) >= -h)
            i, k = np.nonzero(overlap)
            if i.size:
                d = segment_rect_pair_distance(
                    Y[i], np.broadcast_to(y, (i.size, 2)), self._rect_rows[k], self._rect_cos[k], self._rect_sin[k]
                )
                ok[i[d <= self.margin]] = False
        if len(self._circle_centres):
            d = point_segment_distance(self._circle_centres[None], Y[:, None, :], y[None]) - self._circle_radii[None]
            ok &= d.min(axis=1) > self.margin
        return ok

    def __call__(self, rng: np.random.Generator) -> FloatArray:
        """One admissible point, uniform in the admissible set (rejection from the bounds)."""
        for _ in range(self.max_rounds):
            Y = rng.uniform(self.low, self.high, size=(self.batch, 2))
            ok = np.flatnonzero(self.admissible(Y))
            self.draws += self.batch if not ok.size else int(ok[0]) + 1
            if ok.size:
                self.samples += 1
                return Y[ok[0]].copy()
        raise InvalidValueError(
            "task sampler",
            f"{self.max_rounds * self.batch} points drawn",
            "an admissible set (within reach, clear of the obstacles) large enough to sample",
        )


class ChainClearance(_PlanarObstacles):
    """The clearance potential ``U(q)`` of a planar chain's joints but the hand, and its gradient (module docstring).

    Args:
        chain: The chain's closed-form kinematics (``points(q)``: the ``N + 1`` joint positions).
        world: The obstacles (planar kinds only: ``circle``, ``rect``).
        influence: ``d_0``: the distance from an obstacle below which a joint adds to ``U`` [m].

    Attributes:
        calls: Evaluations so far.
    """

    name = "joint clearance"

    def __init__(self, chain: Any, world: World, influence: float) -> None:
        if not (influence > 0 and math.isfinite(influence)):
            raise InvalidValueError("influence", influence, "a positive finite distance [m]")
        if not world.all_planar:
            kinds = sorted({o.kind for o in world.obstacles if not o.planar})
            raise InvalidValueError("obstacles", kinds, "planar obstacles (circle, rect) for the clearance potential")
        self.chain = chain
        self.n_q = int(chain.n_links)
        self.influence = float(influence)
        self._set_obstacles(world)
        self.calls = 0

    def point_gradient(self, P: FloatArray) -> tuple[float, FloatArray]:
        """``U`` and ``dU/dp_j`` ``(B, 2)`` for the points ``P`` ``(B, 2)`` [m^2, m]."""
        d0 = self.influence
        U = 0.0
        g = np.zeros_like(P)
        if len(self._rect_centres):
            d = P[:, None, :] - self._rect_centres[None]
            c, s = self._rect_cos, self._rect_sin
            local = np.stack((c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]), axis=-1)
            out = np.sign(local) * np.maximum(np.abs(local) - self._rect_half[None], 0.0)  # box -> point, local
            dist = np.sqrt((out * out).sum(-1))
            push = np.maximum(d0 - dist, 0.0)
            push[dist <= 0] = 0.0  # inside a box (an invalid state): no direction
            U += 0.5 * float((push * push).sum())
            n_local = out / np.where(dist > 0, dist, 1.0)[..., None]
            n = np.stack((c * n_local[..., 0] - s * n_local[..., 1], s * n_local[..., 0] + c * n_local[..., 1]), -1)
            g -= (push[..., None] * n).sum(axis=1)
        if len(self._circle_centres):
            d = P[:, None, :] - self._circle_centres[None]
            r = np.sqrt((d * d).sum(-1))
            dist = r - self._circle_radii[None]
            push = np.where(dist > 0, np.maximum(d0 - dist, 0.0), 0.0)
            U += 0.5 * float((push * push).sum())
            g -= (push[..., None] * d / np.where(r > 0, r, 1.0)[..., None]).sum(axis=1)
        return U, g

    def __call__(self, q: ArrayLike) -> tuple[float, FloatArray]:
        """``U(q)`` [m^2] and ``dU/dq`` ``(N,)`` [m^2/rad] at the joint angles ``q`` (the first ``N`` values)."""
        self.calls += 1
        q = np.asarray(q, dtype=float)[: self.n_q]
        P = np.asarray(self.chain.points(q), dtype=float)
        U, g = self.point_gradient(P[1:-1])
        if U == 0.0:
            return 0.0, np.zeros(self.n_q)
        cross = P[1:-1, 0] * g[:, 1] - P[1:-1, 1] * g[:, 0]  # p_j x g_j, j = 1 .. N - 1
        S = np.zeros(self.n_q)
        G = np.zeros((self.n_q, 2))
        S[:-1] = np.cumsum(cross[::-1])[::-1]  # S_i = sum_{j > i} p_j x g_j (row i: points j = i + 1 .. N - 1)
        G[:-1] = np.cumsum(g[::-1], axis=0)[::-1]
        pi = P[:-1]
        return U, S - (pi[:, 0] * G[:, 1] - pi[:, 1] * G[:, 0])
