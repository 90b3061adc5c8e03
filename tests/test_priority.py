"""The prioritized (null-space) solver shared by PFL and the quadruped controller, tested by its properties."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_taskspace.controllers.priority import Level, damped_inverse, factorize, prioritized_solve, thin_svd
from ompl_taskspace.core.exceptions import InvalidValueError

SEED = 20070410


def _stack(rng: np.random.Generator, n: int, rows: tuple[int, ...]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [rng.standard_normal((p, n)) for p in rows], [rng.standard_normal(p) for p in rows]


@pytest.mark.parametrize("rows", [(1,), (3,), (2, 3), (1, 1, 4), (4, 5)])
def test_top_task_is_met_exactly_when_feasible(rows: tuple[int, ...]) -> None:
    """A full-row-rank top task with p <= n is met exactly, whatever follows it (conflicting or not)."""
    rng = np.random.default_rng(SEED)
    n = 7
    for _ in range(20):
        Js, bs = _stack(rng, n, rows)
        x = factorize(Js, n, 1e-10).solve(bs, rng.standard_normal(n))
        np.testing.assert_allclose(Js[0] @ x, bs[0], atol=1e-10)


def test_lower_tasks_do_not_disturb_higher_ones() -> None:
    """Changing a lower task's target (or adding a task, or the reference) leaves every higher task's ``J x``."""
    rng = np.random.default_rng(SEED + 1)
    n = 6
    for _ in range(20):
        Js, bs = _stack(rng, n, (2, 3, 4))  # 2 + 3 + 4 > 6: the last task conflicts
        h = factorize(Js, n, 1e-10)
        x = h.solve(bs)
        x_moved = h.solve([bs[0], bs[1], bs[2] + rng.standard_normal(4)], rng.standard_normal(n))
        for J in Js[:2]:
            np.testing.assert_allclose(J @ x_moved, J @ x, atol=1e-10)
        x_two = factorize(Js[:2], n, 1e-10).solve(bs[:2])
        for J in Js[:2]:
            np.testing.assert_allclose(J @ x, J @ x_two, atol=1e-10)
        # each level's correction lies in the null space of the levels above it
        d = h.sensitivity(2)
        np.testing.assert_allclose(np.vstack(Js[:2]) @ d, 0.0, atol=1e-10)


def test_null_space_projector_is_an_orthogonal_projector() -> None:
    """``P_k`` is idempotent and symmetric, annihilates every task and has rank ``n - sum(ranks)``."""
    rng = np.random.default_rng(SEED + 2)
    n = 9
    for rows in [(2,), (3, 2), (1, 2, 3), (4, 4, 4)]:
        Js, _ = _stack(rng, n, rows)
        h = factorize(Js, n, 1e-10)
        P = h.projector
        np.testing.assert_allclose(P @ P, P, atol=1e-12)
        np.testing.assert_allclose(P, P.T, atol=1e-12)
        for J in Js:
            np.testing.assert_allclose(J @ P, 0.0, atol=1e-12)
        assert round(float(np.trace(P))) == n - sum(h.ranks)
        assert sum(h.ranks) == min(n, sum(rows))


def test_two_tasks_agree_with_the_closed_form() -> None:
    """By hand: x_1 = J1^+ b1, x = x_1 + (J2 N1)^+ (b2 - J2 x_1) + N2 x_ref, N_i = I - A_i^+ A_i."""
    # a worked example: x in R^3, task 1 fixes x0 + x1 = 2, task 2 asks x1 = 3 and x2 = -1
    J1, b1 = np.array([[1.0, 1.0, 0.0]]), np.array([2.0])
    J2, b2 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), np.array([3.0, -1.0])
    x, ranks, P = prioritized_solve([(J1, b1), (J2, b2)], np.zeros(3))
    np.testing.assert_allclose(x, [-1.0, 3.0, -1.0], atol=1e-14)  # both met: they do not conflict
    assert ranks == (1, 2)
    np.testing.assert_allclose(P, 0.0, atol=1e-14)
    # conflicting: task 2 asks x0 = 0 and x1 = 0 too; inside x0 + x1 = 2 the closest is x0 = x1 = 1
    J2c, b2c = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), np.zeros(2)
    x, ranks, P = prioritized_solve([(J1, b1), (J2c, b2c)], np.array([0.0, 0.0, 5.0]))
    np.testing.assert_allclose(x, [1.0, 1.0, 5.0], atol=1e-14)
    assert ranks == (1, 1)
    np.testing.assert_allclose(P, np.diag([0.0, 0.0, 1.0]), atol=1e-14)
    # random tasks against the textbook formula with numpy's pseudo-inverse
    rng = np.random.default_rng(SEED + 4)
    n = 6
    for rows in [(2, 3), (3, 5), (1, 1)]:
        (J1, J2), (b1, b2) = _stack(rng, n, rows)
        x_ref = rng.standard_normal(n)
        J1p = np.linalg.pinv(J1)
        N1 = np.eye(n) - J1p @ J1
        A2p = np.linalg.pinv(J2 @ N1)
        N2 = N1 - A2p @ (J2 @ N1)
        want = J1p @ b1 + A2p @ (b2 - J2 @ J1p @ b1) + N2 @ x_ref
        x, _, P = prioritized_solve([(J1, b1), (J2, b2)], x_ref, 1e-10)
        np.testing.assert_allclose(x, want, atol=1e-10)
        np.testing.assert_allclose(P, N2, atol=1e-10)


def test_prioritized_solve_conflicting_tasks():
    """The higher task exactly; the lower one least-squares inside its null space; x_ref in the rest."""
    rng = np.random.default_rng(SEED + 3)
    n = 8
    J1, b1 = rng.standard_normal((3, n)), rng.standard_normal(3)
    J2, b2 = rng.standard_normal((7, n)), rng.standard_normal(7)  # 3 + 7 > 8: conflict
    x, ranks, N = prioritized_solve([(J1, b1), (J2, b2)], np.zeros(n))
    assert ranks == (3, 5)
    np.testing.assert_allclose(J1 @ x, b1, atol=1e-10)
    # reference: x = x1 + Z y with Z a basis of null(J1), y the least-squares solution
    x1 = np.linalg.lstsq(J1, b1, rcond=None)[0]
    Z = np.linalg.svd(J1)[2][3:].T
    y = np.linalg.lstsq(J2 @ Z, b2 - J2 @ x1, rcond=None)[0]
    np.testing.assert_allclose(x, x1 + Z @ y, atol=1e-9)
    # nothing is left for the posture: 3 + 5 = 8 directions are used
    x_ref = rng.standard_normal(n)
    x2, _, _ = prioritized_solve([(J1, b1), (J2, b2)], x_ref)
    np.testing.assert_allclose(x2, x, atol=1e-9)
    # with a smaller second task the posture acts only in the common null space
    x3, _, N3 = prioritized_solve([(J1, b1), (J2[:2], b2[:2])], x_ref)
    x4, _, _ = prioritized_solve([(J1, b1), (J2[:2], b2[:2])], np.zeros(n))
    np.testing.assert_allclose(J1 @ (x3 - x4), 0.0, atol=1e-10)
    np.testing.assert_allclose(J2[:2] @ (x3 - x4), 0.0, atol=1e-10)
    np.testing.assert_allclose(x3 - x4, N3 @ x_ref, atol=1e-10)
    np.testing.assert_allclose(N3 @ N3, N3, atol=1e-10)


def test_rank_deficient_task_is_solved_in_the_least_squares_sense() -> None:
    """Dropped singular values count neither in the rank nor in the projector; the solution is minimum norm."""
    rng = np.random.default_rng(SEED + 5)
    n = 5
    J = rng.standard_normal((3, n))
    J[2] = 2.0 * J[0] - J[1]  # rank 2
    b = rng.standard_normal(3)
    x, ranks, P = prioritized_solve([(J, b)], np.zeros(n))
    assert ranks == (2,)
    np.testing.assert_allclose(x, np.linalg.lstsq(J, b, rcond=None)[0], atol=1e-10)
    assert round(float(np.trace(P))) == n - 2


def test_damping_below_the_margin_and_exact_inverse_above() -> None:
    """Below ``min_margin``: ``A^# = A^T (A A^T + lam^2 I)^-1`` with ``lam^2 = min_margin^2 - sigma_min^2``,
    every gain below ``1 / min_margin``; at or above it the exact pseudo-inverse."""
    rng = np.random.default_rng(SEED + 6)
    U, _ = np.linalg.qr(rng.standard_normal((2, 2)))
    V, _ = np.linalg.qr(rng.standard_normal((4, 4)))
    A = U @ np.diag([2.0, 1e-3]) @ V[:2]  # sigma_min = 1e-3
    e = rng.standard_normal(2)
    lv = damped_inverse(A, 1e-10, min_margin=0.1)
    assert lv.damped and lv.margin == pytest.approx(1e-3) and lv.rank == 2
    lam2 = 0.1**2 - 1e-3**2
    np.testing.assert_allclose(lv.apply(e), A.T @ np.linalg.solve(A @ A.T + lam2 * np.eye(2), e), atol=1e-12)
    assert lv.gain.max() <= 1.0 / 0.1
    exact = damped_inverse(A, 1e-10, min_margin=1e-4)
    assert not exact.damped
    np.testing.assert_allclose(exact.apply(e), np.linalg.pinv(A) @ e, rtol=1e-9)
    never = damped_inverse(A, 1e-10)  # min_margin = 0: never damped
    assert not never.damped
    np.testing.assert_allclose(never.gain, exact.gain)
    # a task with more rows than unknowns has margin 0 (it cannot be met in general)
    assert damped_inverse(rng.standard_normal((5, 3)), 1e-10).margin == 0.0


def test_sensitivity_is_the_derivative_of_the_solution() -> None:
    """``x`` is linear in each ``b_i``: ``x(b_t + e) - x(b_t) = sensitivity(t) e``, damped levels included."""
    rng = np.random.default_rng(SEED + 7)
    n = 6
    Js, bs = _stack(rng, n, (2, 3, 3))
    Js[1][2] = Js[0][0] + 1e-4 * rng.standard_normal(n)  # nearly dependent: damped with min_margin 0.05
    h = factorize(Js, n, 1e-10, min_margin=0.05)
    assert any(h.damped)
    x = h.solve(bs)
    for t in range(3):
        e = rng.standard_normal(bs[t].size)
        moved = [b + e if i == t else b for i, b in enumerate(bs)]
        np.testing.assert_allclose(h.solve(moved) - x, h.sensitivity(t) @ e, atol=1e-10)


def test_closed_form_top_level_equals_the_svd() -> None:
    """A top task selecting coordinates (``J_1 = E``) given in closed form solves as its SVD does."""
    rng = np.random.default_rng(SEED + 8)
    n = 5
    sel = np.array([1, 3])
    E = np.eye(n)[sel]
    P1 = np.eye(n)
    P1[sel, sel] = 0.0
    J2, bs = rng.standard_normal((2, n)), [rng.standard_normal(2), rng.standard_normal(2)]
    top = (Level(np.eye(2), np.ones(2), E, 1.0, 2, False), P1)
    fast = factorize([E, J2], n, 1e-10, top=top)
    svd = factorize([E, J2], n, 1e-10)
    x_ref = rng.standard_normal(n)
    np.testing.assert_allclose(fast.solve(bs, x_ref), svd.solve(bs, x_ref), atol=1e-12)
    np.testing.assert_allclose(fast.projector, svd.projector, atol=1e-12)
    assert fast.ranks == svd.ranks == (2, 2)


def test_single_row_svd_without_lapack() -> None:
    rng = np.random.default_rng(SEED + 9)
    a = rng.standard_normal((1, 4))
    U, s, Vt = thin_svd(a)
    np.testing.assert_allclose(U @ np.diag(s) @ Vt, a, atol=1e-15)
    np.testing.assert_allclose(s, np.linalg.svd(a, compute_uv=False), rtol=1e-14)
    U, s, Vt = thin_svd(np.zeros((1, 3)))
    assert s[0] == 0.0 and not np.any(Vt)


def test_no_task_leaves_the_reference_and_bad_numerics_are_refused() -> None:
    x_ref = np.array([1.0, -2.0])
    x, ranks, P = prioritized_solve([], x_ref)
    np.testing.assert_array_equal(x, x_ref)
    assert ranks == ()
    np.testing.assert_array_equal(P, np.eye(2))
    with pytest.raises(InvalidValueError, match="rank_tol"):
        factorize([np.eye(2)], 2, 0.0)
    with pytest.raises(InvalidValueError, match="min_margin"):
        factorize([np.eye(2)], 2, 1e-6, min_margin=-1.0)
    with pytest.raises(InvalidValueError, match="columns"):
        factorize([np.eye(3)], 2, 1e-6)
