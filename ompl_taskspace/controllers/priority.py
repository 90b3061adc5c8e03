"""Strict task priorities by successive null-space projection (one solver for every controller).

Tasks ``J_i x = b_i`` (``i = 1..k``, highest priority first, every ``J_i`` with ``n`` columns)
are solved one after the other, each inside what the ones before it leave free:

    x_0 = 0,   P_0 = I_n
    A_i = J_i P_{i-1}                                   (task i restricted to the free directions)
    x_i = x_{i-1} + A_i^# (b_i - J_i x_{i-1})
    P_i = P_{i-1} - V_i V_i^T                           (V_i: the kept right singular vectors of A_i)
    x   = x_k + P_k x_ref

``P_i`` is the orthogonal projector onto the null space of tasks ``1..i``. The rows of ``V_i^T``
lie in the range of ``P_{i-1}`` (``A_i = A_i P_{i-1}``), so ``P_i`` stays an orthogonal
projector (``P_i^2 = P_i = P_i^T``) and ``J_j P_i = 0`` for ``j <= i``; ``A_i^#`` maps into the
range of ``P_{i-1}``, so a lower task's correction ``x_i - x_{i-1}`` never changes a higher
task's ``J_j x`` (exactly, not only to first order). A task is met exactly when the higher ones
leave it the freedom (``A_i`` of full row rank), and otherwise in the least-squares sense
inside their null space. ``x_ref`` acts only in the null space of every task.

**The inverse.** With the thin SVD ``A_i = U diag(s) V^T`` (``s`` decreasing),

    A_i^# e = V diag(s / (s^2 + lam^2)) U^T e,

the Moore-Penrose pseudo-inverse for ``lam = 0`` and the damped least-squares inverse
``A^T (A A^T + lam^2 I)^-1`` otherwise. Two thresholds decide, per level:

* ``rank_tol``: singular values ``s_j <= rank_tol * s_max`` count as zero: the pseudo-inverse
  drops them (gain 0) and they stay in the projector (``V_i`` holds only the kept vectors; the
  level's rank is their number);
* ``min_margin``: the level's margin is ``sigma_min(A_i)`` (its smallest singular value, 0 when
  the task has more rows than ``x`` has entries). Below ``min_margin`` the inverse is damped
  with ``lam^2 = min_margin^2 - sigma_min^2`` (every singular value, the dropped ones too, gets
  the gain ``s / (s^2 + lam^2) <= 1 / min_margin``); at or above it ``lam = 0`` and the
  inverse is the exact one. ``min_margin = 0`` never damps (the plain pseudo-inverse).

Cost: one thin SVD of a ``p_i x n`` matrix per level (none for a single row: ``A = 1 |a| (a /
|a|)``), ``O(n^2 p_i)`` products per level for the projector, ``O(n p_i)`` per solve.
:class:`Hierarchy` keeps the factors, so several right-hand sides (e.g. PFL's torque scaling)
and the sensitivities :meth:`Hierarchy.sensitivity` cost no further factorisation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

FloatArray = NDArray[np.float64]

__all__ = ["Hierarchy", "Level", "damped_inverse", "factorize", "prioritized_solve", "thin_svd"]


class Level(NamedTuple):
    """The factors of one level's inverse ``A^# = V diag(gain) U^T``.

    Attributes:
        U: Left singular vectors of ``A = J P_{i-1}``, ``(p, r)``.
        gain: ``s / (s^2 + lam^2)`` per singular value (0 for a dropped one), ``(r,)``.
        Vt: Right singular vectors ``V^T``, ``(r, n)``.
        margin: ``sigma_min(A)`` (0 when ``p > n``) [-].
        rank: Number of singular values above ``rank_tol * s_max``.
        damped: Whether ``lam > 0`` (the margin is below ``min_margin``).
    """

    U: FloatArray
    gain: FloatArray
    Vt: FloatArray
    margin: float
    rank: int
    damped: bool

    def apply(self, e: FloatArray) -> FloatArray:
        """``A^# e`` for a vector ``e`` of the task's ``p`` rows."""
        return self.Vt.T @ (self.gain * (self.U.T @ e))


class Hierarchy(NamedTuple):
    """The factorised priority list: the tasks' ``J_i``, their levels and the final projector.

    Attributes:
        jacobians: ``J_i`` in priority order.
        levels: One :class:`Level` per task.
        projector: ``P_k``, the orthogonal projector onto the null space of every task, ``(n, n)``.
    """

    jacobians: tuple[FloatArray, ...]
    levels: tuple[Level, ...]
    projector: FloatArray

    @property
    def margins(self) -> tuple[float, ...]:
        """``sigma_min(A_i)`` per level."""
        return tuple(lv.margin for lv in self.levels)

    @property
    def ranks(self) -> tuple[int, ...]:
        """The rank of ``A_i`` per level."""
        return tuple(lv.rank for lv in self.levels)

    @property
    def damped(self) -> tuple[bool, ...]:
        """Per level, whether its inverse was damped."""
        return tuple(lv.damped for lv in self.levels)

    def solve(self, targets: Sequence[FloatArray], x_ref: FloatArray | None = None) -> FloatArray:
        """``x_k`` for the right-hand sides ``b_i`` (one per task), plus ``P_k x_ref`` when given."""
        x = np.zeros(self.projector.shape[0])
        for level, J, b in zip(self.levels, self.jacobians, targets, strict=True):
            x = x + level.apply(b - J @ x)
        return x if x_ref is None else x + self.projector @ x_ref

    def sensitivity(self, task: int) -> FloatArray:
        """``dx/db_task`` (``(n, p_task)``): task ``task``'s inverse followed by every lower level's correction.

        ``x`` is linear in each ``b_i``: ``D = A_t^#``, then ``D <- D - A_j^# J_j D`` for ``j > t``.
        """
        lv = self.levels[task]
        D = lv.Vt.T @ (lv.gain[:, None] * lv.U.T)
        for low, J in zip(self.levels[task + 1 :], self.jacobians[task + 1 :], strict=True):
            D = D - low.Vt.T @ (low.gain[:, None] * (low.U.T @ (J @ D)))
        return D


def thin_svd(A: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Thin SVD ``A = U diag(s) V^T``; a single row (the common 1-D task) without LAPACK: ``A = 1 |A| (A / |A|)``."""
    if A.shape[0] == 1:
        norm = math.sqrt(float(A[0] @ A[0]))
        return np.ones((1, 1)), np.array([norm]), A / norm if norm > 0 else np.zeros_like(A)
    return np.linalg.svd(A, full_matrices=False)


def damped_inverse(A: FloatArray, rank_tol: float, min_margin: float = 0.0) -> Level:
    """The factors of ``A^#`` by the rank and margin rules of the module docstring."""
    U, sv, Vt = thin_svd(A)
    margin = float(sv[-1]) if sv.size and A.shape[0] <= A.shape[1] else 0.0
    lam2 = min_margin**2 - margin**2 if margin < min_margin else 0.0
    keep = sv > rank_tol * max(float(sv[0]) if sv.size else 0.0, 1e-300)
    gain = np.where(keep | (lam2 > 0), sv / np.maximum(sv * sv + lam2, 1e-300), 0.0)
    return Level(U, gain, Vt, margin, int(keep.sum()), lam2 > 0)


def factorize(
    jacobians: Sequence[FloatArray],
    n: int,
    rank_tol: float,
    min_margin: float = 0.0,
    *,
    top: tuple[Level, FloatArray] | None = None,
) -> Hierarchy:
    """Factorise the priority list ``J_1 > J_2 > ...`` (module docstring).

    Args:
        jacobians: ``J_i`` in priority order, each ``(p_i, n)``; may be empty (then ``P_k = I``).
        n: Number of unknowns (the columns of every ``J_i``).
        rank_tol: Relative singular-value cut-off, in (0, 1).
        min_margin: Margin below which a level is damped (0: never).
        top: The first level and ``P_1`` when the caller knows them in closed form (e.g. a row
            selection ``J_1 = E``: ``U = I``, gains 1, ``V^T = E``, ``P_1 = I - E^T E``); no SVD then.

    Raises:
        InvalidValueError: ``rank_tol`` outside (0, 1), ``min_margin`` negative, or a ``J_i``
            without ``n`` columns.
    """
    if not 0 < rank_tol < 1:
        raise InvalidValueError("rank_tol", rank_tol, "a relative tolerance in (0, 1)")
    if not (min_margin >= 0 and math.isfinite(min_margin)):
        raise InvalidValueError("min_margin", min_margin, "a non-negative finite singular value")
    Js = tuple(jacobians)
    for J in Js:
        if J.ndim != 2 or J.shape[1] != n:
            raise InvalidValueError("jacobians", J.shape, f"matrices with {n} columns")
    P = np.eye(n)
    levels: list[Level] = []
    for i, J in enumerate(Js):
        if i == 0 and top is not None:
            level, P = top
        else:
            level = damped_inverse(J @ P, rank_tol, min_margin)
            Vk = level.Vt[: level.rank].copy()  # s is decreasing: the kept vectors come first
            P = P - Vk.T @ Vk
        levels.append(level)
    return Hierarchy(Js, tuple(levels), P)


def prioritized_solve(
    tasks: Sequence[tuple[FloatArray, FloatArray]], x_ref: FloatArray, rank_tol: float = 1e-6
) -> tuple[FloatArray, tuple[int, ...], FloatArray]:
    """Solve ``J_1 x = b_1 > J_2 x = b_2 > ... > x = x_ref`` with exact pseudo-inverses (no damping).

    Args:
        tasks: ``(J_i, b_i)`` in priority order (highest first); every ``J_i`` has ``n`` columns.
        x_ref: Lowest-priority reference, shape ``(n,)``.
        rank_tol: Relative singular-value cut-off of the pseudo-inverses.

    Returns:
        ``(x, ranks, P_k)``: the solution, the rank of every ``A_i``, the final projector.
    """
    x_ref = np.asarray(x_ref, dtype=float)
    h = factorize([J for J, _ in tasks], x_ref.size, rank_tol)
    return h.solve([b for _, b in tasks], x_ref), h.ranks, h.projector
