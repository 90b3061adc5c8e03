"""Discrete-time LQR about an equilibrium of a rigid-body model: the balancing controller that
takes over from a swing-up near the upright (as the thesis's swing-ups end).

The model ``M(q) q'' + b(q, q') = S^T u`` (a :class:`~ompl_taskspace.controllers.pfl.RigidBodyModel`)
is linearised by central differences about ``(x*, u*)`` (``u*`` the torques that hold the
equilibrium: ``S^T u* = b(q*, 0)`` restricted to the actuated joints, which requires the passive
rows of ``b(q*, 0)`` to vanish),

    dx' = A dx + B du,     A = [[0, I], [dq'' / dq, dq'' / dq']],   B = [[0], [M^-1 S^T]],

and discretised for a zero-order hold of the propagation step ``dt`` (``A_d = I + A dt +
A^2 dt^2 / 2``, ``B_d = (I dt + A dt^2 / 2) B``, second order). The gain is the discrete
LQR ``K = (R + B_d^T P B_d)^-1 B_d^T P A_d`` with ``P`` the stabilising solution of the discrete
algebraic Riccati equation (structure-preserving doubling: quadratic convergence, numpy only).
The control is ``u = clip(u* - K dx)``, ``dx`` with angles taken the short way round; the
cost-to-go ``V(x) = dx^T P dx`` measures how deep a state is in the controller's basin.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError

FloatArray = NDArray[np.float64]


def dare(A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, iterations: int = 60) -> FloatArray:
    """Stabilising solution ``P`` of ``P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q``.

    Structure-preserving doubling algorithm (Chu, Fan, Lin & Wang 2004).

    Raises:
        ControllerError: No convergence (the pair is not stabilisable/detectable).
    """
    Ak = A.copy()
    Gk = B @ np.linalg.solve(R, B.T)
    Hk = Q.copy()
    n = A.shape[0]
    eye = np.eye(n)
    for _ in range(iterations):
        W = np.linalg.solve(eye + Gk @ Hk, np.concatenate([Ak, Gk], axis=1))
        W1, W2 = W[:, :n], W[:, n:]
        H_new = Hk + Ak.T @ Hk @ W1
        G_new = Gk + Ak @ W2 @ Ak.T
        Ak = Ak @ W1
        if np.linalg.norm(H_new - Hk) <= 1e-12 * max(1.0, float(np.linalg.norm(H_new))):
            return 0.5 * (H_new + H_new.T)
        Hk, Gk = H_new, G_new
    if not np.all(np.isfinite(Hk)):
        raise ControllerError("the discrete Riccati equation did not converge (is the linearisation stabilisable?)")
    return 0.5 * (Hk + Hk.T)


class EquilibriumLQR:
    """``u = clip(u* - K dx)`` about the equilibrium ``x*`` (see the module docstring).

    Args:
        model: ``mass_and_bias(x) -> (M, b)`` of the robot.
        actuated: Mask of the actuated joints.
        x_eq: The equilibrium state ``(q*, 0)``.
        dt: Propagation (hold) step [s].
        control_low, control_high: Torque bounds [N m].
        angle_mask: Which joints wrap (differences the short way round).
        q_weight, v_weight: Diagonal state weights of angles and rates.
        r_weight: Control weight.

    Attributes:
        K: The gain ``(m, 2n)``.
        P: The cost-to-go matrix ``(2n, 2n)``.
        u_eq: The holding torques ``u*``.
    """

    def __init__(
        self,
        model: object,
        actuated: Sequence[bool] | NDArray[np.bool_],
        x_eq: Sequence[float] | FloatArray,
        dt: float,
        control_low: Sequence[float] | FloatArray,
        control_high: Sequence[float] | FloatArray,
        *,
        angle_mask: Sequence[bool] | NDArray[np.bool_] | None = None,
        q_weight: float = 10.0,
        v_weight: float = 1.0,
        r_weight: float = 1.0,
    ) -> None:
        self.model = model
        mask = np.asarray(actuated, dtype=bool)
        n = int(mask.size)
        self.n = n
        self.actuated = np.flatnonzero(mask)
        x_eq = np.asarray(x_eq, dtype=float).reshape(-1)
        if x_eq.size != 2 * n or not np.all(np.isfinite(x_eq)) or np.any(x_eq[n:] != 0):
            raise InvalidValueError("x_eq", x_eq.tolist(), f"a finite equilibrium (q*, 0) of {2 * n} values")
        if not (dt > 0 and math.isfinite(dt)):
            raise InvalidValueError("dt", dt, "a positive step [s]")
        # the cost x^T Q x + u^T R u must be positive definite (a negative weight gave an indefinite P)
        for key, value in (("q_weight", q_weight), ("v_weight", v_weight), ("r_weight", r_weight)):
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Real)
                or not (math.isfinite(value) and value > 0)
            ):
                raise InvalidValueError(key, value, "a positive finite cost weight")
        self.x_eq = x_eq
        self.control_low = np.asarray(control_low, dtype=float)
        self.control_high = np.asarray(control_high, dtype=float)
        self.angles = np.zeros(n, dtype=bool) if angle_mask is None else np.asarray(angle_mask, dtype=bool)[:n]
        M, b = model.mass_and_bias(x_eq)  # type: ignore[attr-defined]
        passive = np.flatnonzero(~mask)
        if passive.size and np.max(np.abs(b[passive])) > 1e-9 * max(1.0, float(np.max(np.abs(b)))):
            raise ControllerError(
                f"x_eq is not an equilibrium of the passive joints (their generalised forces are {b[passive]})"
            )
        self.u_eq = b[self.actuated].copy()
        A, B = self._linearise(x_eq, self.u_eq)
        I2 = np.eye(2 * n)
        Ad = I2 + A * dt + A @ A * (dt * dt / 2)
        Bd = (I2 * dt + A * (dt * dt / 2)) @ B
        Q = np.diag(np.r_[np.full(n, q_weight), np.full(n, v_weight)])
        R = np.eye(self.actuated.size) * r_weight
        self.P = dare(Ad, Bd, Q, R)
        self.K = np.linalg.solve(R + Bd.T @ self.P @ Bd, Bd.T @ self.P @ Ad)
        self.A, self.B = A, B

    def _accel(self, x: FloatArray, u: FloatArray) -> FloatArray:
        M, b = self.model.mass_and_bias(x)  # type: ignore[attr-defined]
        tau = -b
        tau[self.actuated] += u
        return np.linalg.solve(M, tau)

    def _linearise(self, x: FloatArray, u: FloatArray, eps: float = 1e-6) -> tuple[FloatArray, FloatArray]:
        n, m = self.n, self.actuated.size
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        B = np.zeros((2 * n, m))
        for j in range(2 * n):
            d = np.zeros(2 * n)
            d[j] = eps
            A[n:, j] = (self._accel(x + d, u) - self._accel(x - d, u)) / (2 * eps)
        for j in range(m):
            d = np.zeros(m)
            d[j] = eps
            B[n:, j] = (self._accel(x, u + d) - self._accel(x, u - d)) / (2 * eps)
        return A, B

    def error(self, x: FloatArray) -> FloatArray:
        """``dx = x - x*`` with angles the short way round."""
        dx = np.asarray(x, dtype=float)[: 2 * self.n] - self.x_eq
        a = self.angles
        dx[: self.n][a] = np.remainder(dx[: self.n][a] + math.pi, 2 * math.pi) - math.pi
        return dx

    def cost(self, x: FloatArray) -> float:
        """``V(x) = dx^T P dx``."""
        dx = self.error(x)
        return float(dx @ self.P @ dx)

    def __call__(self, x: FloatArray) -> FloatArray:
        """The clipped LQR torques at ``x``."""
        return np.clip(self.u_eq - self.K @ self.error(x), self.control_low, self.control_high)
