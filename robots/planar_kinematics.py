"""Closed-form, vectorised kinematics of a planar serial chain of revolute joints.

Pinocchio is the reference model of every chain in this package, but its data structures grow
steeply with the chain length (about 1.8 GB of memory at 300 joints, see docs/ompl_bindings.md, Pinocchio), so a
1500-link arm needs a closed form. For joint angles ``q`` (shape ``(N,)``), link lengths ``l``
and a base angle ``phi0``, the absolute link angles are the prefix sums

    phi_k = phi0 + sum_{i <= k} q_i

and the joint positions (``N + 1`` points, base first, end effector last) are

    p_0 = base,   p_{k+1} = p_k + l_k (cos phi_k, sin phi_k).

The end-effector Jacobian with respect to ``q`` has columns (O(N) with a reversed cumulative sum)

    J[:, i] = sum_{k >= i} l_k (-sin phi_k, cos phi_k) = R90 (p_N - p_i),

because joint ``i`` rotates everything beyond it about ``p_i``. The Jacobian of the point ``p_j``
is the same with ``p_N`` replaced by ``p_j`` for ``i < j`` and zero columns for ``i >= j``.

Everything works on a batch too: ``Q`` of shape ``(B, N)`` gives points of shape ``(B, N + 1, 2)``.
Coordinates are in the chain's plane; :attr:`PlanarChain.plane` says how they map to 3D.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

FloatArray = NDArray[np.float64]

#: Which 3D axes a planar chain's in-plane coordinates (u, w) map to, and the joint axis.
PLANES: dict[str, tuple[int, int]] = {"xy": (0, 1), "xz": (0, 2)}
#: single configurations :class:`PlanarChain` remembers (with their cosines, points, end effector, Jacobian)
MEMO_SIZE = 4


@dataclass(frozen=True)
class PlanarChain:
    """A planar serial chain: link lengths, base position and base angle.

    Args:
        lengths: Link lengths ``l_k`` [m], shape ``(N,)``.
        base: Position of the first joint in the plane [m].
        base_angle: Direction of the first link at ``q = 0`` [rad] (0: along +u; ``-pi/2``:
            hanging down, used by the vertical-plane robots).
        plane: ``"xy"`` (horizontal, joint axis +z) or ``"xz"`` (vertical, gravity along -z,
            joint axis -y so that positive angles turn counter-clockwise in the (x, z) plane).
    """

    lengths: FloatArray
    base: tuple[float, float] = (0.0, 0.0)
    base_angle: float = 0.0
    plane: str = "xy"
    #: the last few single configurations given to :meth:`points`, :meth:`end_effector` or :meth:`jacobian`
    #: (most recent first, at most :data:`MEMO_SIZE`), each ``[q, cos phi, sin phi, points, end effector,
    #: Jacobian]`` with the last three filled once asked for (:meth:`_single`)
    _memo: list = field(default_factory=list, init=False, repr=False, compare=False)
    _base: FloatArray = field(default=None, init=False, repr=False, compare=False)  # type: ignore[arg-type]

    def __post_init__(self) -> None:
        lengths = np.asarray(self.lengths, dtype=float).reshape(-1)
        if lengths.size < 1 or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise InvalidValueError("lengths", self.lengths, "one or more positive finite link lengths")
        if self.plane not in PLANES:
            raise InvalidValueError("plane", self.plane, f"one of {sorted(PLANES)}")
        object.__setattr__(self, "lengths", lengths)
        lengths.setflags(write=False)
        base = np.asarray(self.base, dtype=float)
        base.setflags(write=False)
        object.__setattr__(self, "_base", base)

    @property
    def n_links(self) -> int:
        return int(self.lengths.size)

    @property
    def total_length(self) -> float:
        return float(self.lengths.sum())

    def absolute_angles(self, q: FloatArray) -> FloatArray:
        """Absolute link angles ``phi`` for ``q`` of shape ``(..., N)``."""
        return self.base_angle + np.cumsum(q, axis=-1)

    def _single(self, q: FloatArray) -> list:
        """The memo of one configuration ``q`` (shape ``(N,)``): ``[q, cos phi, sin phi, points, end effector, J]``.

        One forward-kinematics evaluation per state, shared by everything that asks for that state:
        a planner's validity check (:meth:`points`), its task projection (:meth:`end_effector`) and
        its controller's Jacobian (:meth:`jacobian`, from the points) evaluate ``cos`` and ``sin`` of
        the ``N`` absolute angles once (the cost of FK: a 1500-link chain about 50 us) and compare
        ``q`` (about 2 us) for the others. The last :data:`MEMO_SIZE` configurations are kept, so a
        state asked for again after a few others (a planner's retry from a node after the states its
        blocked command reached) is not evaluated again. The values are those computed without the
        memo, bit for bit (the same expressions of the same cosines); a configuration with a NaN
        never equals one remembered and is evaluated each time.
        """
        memo = self._memo
        last = q[-1]
        for k, entry in enumerate(memo):
            seen = entry[0]
            # the last coordinate first: it differs between nearly all distinct states (a joint window
            # holds the first joints, never the last), which rejects them without a whole comparison
            if seen[-1] == last and seen.shape == q.shape and (seen == q).all():
                if k:
                    memo.insert(0, memo.pop(k))
                return entry
        phi = q.cumsum()  # absolute_angles(q), without np.cumsum's dispatch
        phi += self.base_angle
        entry = [q.copy(), np.cos(phi), np.sin(phi), None, None, None]
        memo.insert(0, entry)
        del memo[MEMO_SIZE:]
        return entry

    def points(self, q: FloatArray) -> FloatArray:
        """Joint positions ``(..., N + 1, 2)``: base first, end effector last.

        For one configuration (``q`` of shape ``(N,)``) the result is remembered (read-only):
        a repeated ``q`` (equal values) returns the same array without recomputing it, and the
        cosines and sines of its angles are shared with :meth:`end_effector` (:meth:`_single`).
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 1 and q.size:
            return self._entry_points(self._single(q))
        phi = self.absolute_angles(q)
        return self._points(np.cos(phi), np.sin(phi))

    def _entry_points(self, entry: list) -> FloatArray:
        """The (read-only) points of a memo entry of :meth:`_single`, computed once."""
        pts = entry[3]
        if pts is None:
            pts = entry[3] = self._points_one(entry[1], entry[2])
            pts.setflags(write=False)
        return pts

    def _points(self, cos: FloatArray, sin: FloatArray) -> FloatArray:
        """Joint positions from the cosines and sines of the absolute link angles."""
        steps = np.stack((cos, sin), axis=-1) * self.lengths[:, None]
        out = np.empty(cos.shape[:-1] + (self.n_links + 1, 2))
        out[..., 0, :] = self.base
        np.cumsum(steps, axis=-2, out=out[..., 1:, :])
        out[..., 1:, :] += self._base
        return out

    def _points_one(self, cos: FloatArray, sin: FloatArray) -> FloatArray:
        """:meth:`_points` of one configuration, the same products and sums without ``np.stack``."""
        n = cos.shape[0]
        steps = np.empty((n, 2))
        np.multiply(cos, self.lengths, out=steps[:, 0])
        np.multiply(sin, self.lengths, out=steps[:, 1])
        out = np.empty((n + 1, 2))
        out[0] = self._base
        steps.cumsum(axis=0, out=out[1:])
        out[1:] += self._base
        return out

    def end_effector(self, q: FloatArray) -> FloatArray:
        """End-effector position ``(..., 2)`` (for one ``q``, from the shared memo of :meth:`_single`)."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 1 and q.size:
            entry = self._single(q)
            ee = entry[4]
            if ee is None:
                lengths = self.lengths
                ee = entry[4] = np.array(((lengths * entry[1]).sum(), (lengths * entry[2]).sum())) + self._base
            return ee.copy()
        phi = self.absolute_angles(q)
        return self._end_effector(np.cos(phi), np.sin(phi))

    def _end_effector(self, cos: FloatArray, sin: FloatArray) -> FloatArray:
        """``base + (sum l cos phi, sum l sin phi)`` from the cosines and sines of the absolute angles."""
        return self._base + np.stack(((self.lengths * cos).sum(-1), (self.lengths * sin).sum(-1)), axis=-1)

    def jacobian(self, q: FloatArray, points: FloatArray | None = None) -> FloatArray:
        """End-effector Jacobian ``(..., 2, N)``: ``J[:, i] = R90 (p_N - p_i)``.

        For one configuration (without ``points``) it is remembered with the configuration's points
        (:meth:`_single`); the caller gets its own copy.

        Args:
            q: Joint angles ``(..., N)``.
            points: Optional precomputed :meth:`points` of ``q`` (saves one FK).
        """
        if points is None:
            q = np.asarray(q, dtype=float)
            if q.ndim == 1 and q.size:
                entry = self._single(q)
                jac = entry[5]
                if jac is None:
                    jac = entry[5] = self._jacobian_one(self._entry_points(entry))
                return jac.copy()
        p = self.points(q) if points is None else points
        d = p[..., -1:, :] - p[..., :-1, :]  # (..., N, 2): p_N - p_i
        return np.stack((-d[..., 1], d[..., 0]), axis=-2)

    @staticmethod
    def _jacobian_one(p: FloatArray) -> FloatArray:
        """:meth:`jacobian` from the points ``(N + 1, 2)`` of one configuration, without ``np.stack``."""
        d = p[-1] - p[:-1]
        jac = np.empty((2, d.shape[0]))
        np.negative(d[:, 1], out=jac[0])
        jac[1] = d[:, 0]
        return jac

    def point_jacobian(self, q: FloatArray, j: int) -> FloatArray:
        """Jacobian ``(2, N)`` of the joint position ``p_j`` (``0 <= j <= N``) for one ``q``."""
        if not 0 <= j <= self.n_links:
            raise InvalidValueError("j", j, f"a point index in [0, {self.n_links}]")
        p = self.points(q)
        jac = np.zeros((2, self.n_links))
        d = p[j] - p[:j]
        jac[0, :j] = -d[:, 1]
        jac[1, :j] = d[:, 0]
        return jac

    def to_3d(self, points_2d: FloatArray) -> FloatArray:
        """Map in-plane coordinates ``(..., 2)`` to 3D points ``(..., 3)`` of :attr:`plane`."""
        a, b = PLANES[self.plane]
        out = np.zeros(points_2d.shape[:-1] + (3,))
        out[..., a] = points_2d[..., 0]
        out[..., b] = points_2d[..., 1]
        return out
