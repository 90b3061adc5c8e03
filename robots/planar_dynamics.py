"""Closed-form, batch-vectorised dynamics of a planar serial chain (any N, many states at once).

Pinocchio is the reference model, but its data does not fit in memory beyond a few hundred
joints (docs/ompl_bindings.md, Pinocchio) and it integrates one state per call. For a planar chain the equations of
motion have a compact closed form in the *absolute* link angles ``phi_k = phi0 + sum_{j<=k} q_j``.
With link mass ``m_k``, length ``l_k``, COM distance ``c_k`` from its joint, inertia ``I_k`` about
its COM and ``s_k = sum_{i>k} m_i`` (the mass beyond link k), the kinetic energy is
``T = 1/2 w^T A(phi) w`` (``w = phi'``) with

    A_jk = a_jk cos(phi_j - phi_k),
    a_jj = I_j + m_j c_j^2 + l_j^2 s_j,
    a_jk = l_j (m_k c_k + l_k s_k)          for j < k (and symmetric),

and Lagrange's equations give

    A(phi) phi'' + S(phi) w^2 + G(phi) = tau_abs,
    S_jk = a_jk sin(phi_j - phi_k),   G_j = g (m_j c_j + l_j s_j) cos(phi_j)   (vertical plane).

In joint coordinates ``phi = T q`` (``T`` lower triangular of ones) the generalised forces are
``T^T tau_abs = tau - b q'``, i.e. ``tau_abs = T^{-T}(tau - b q')`` (a first difference), so

    A phi'' = T^{-T}(tau - b q') - S w^2 - G,     q'' = T^{-1} phi''   (a first difference).

``A`` is symmetric positive definite (LU solve); everything is batched over leading axes.
Gravity acts in the ``"xz"`` plane (along -w) and not in the horizontal ``"xy"`` plane. The
integrators are the same as :class:`~ompl_taskspace.core.dynamics.ArticulatedDynamics`
(semi-implicit Euler or RK4 sub-steps; angle coordinates integrate as plain numbers, which is what
Pinocchio's ``integrate`` does on SO2 joints), so both models give the same trajectories to
rounding; the tests compare them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.dynamics import INTEGRATORS, Dynamics, wrap_angles
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import ChainLink
from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]
GRAVITY = 9.81


class PlanarChainDynamics(Dynamics):
    """Closed-form planar chain dynamics with torque-limited actuated joints (batch-vectorised).

    Args:
        robot: A planar chain robot (``robot.chain`` set and ``robot.metadata["links"]`` holding
            its :class:`~ompl_taskspace.robots.chain.ChainLink` parameters).
        integrator: ``"semi_implicit_euler"`` or ``"rk4"``.
        integration_step: Largest integration sub-step [s].
        gravity: Gravitational acceleration [m/s^2] (applied in the vertical ``"xz"`` plane only).
    """

    def __init__(
        self,
        robot: Robot,
        integrator: str = "semi_implicit_euler",
        integration_step: float = 0.005,
        gravity: float = GRAVITY,
    ) -> None:
        links: Sequence[ChainLink] | None = robot.metadata.get("links")
        if robot.chain is None or not links:
            raise InvalidValueError(
                "robot", robot.name, "a planar chain robot (pendulum, acrobot, planar_arm, passive_arm)"
            )
        if integrator not in INTEGRATORS:
            raise InvalidValueError("integrator", integrator, f"one of {list(INTEGRATORS)}")
        if not (integration_step > 0 and math.isfinite(integration_step)):
            raise InvalidValueError("integration_step", integration_step, "a positive duration [s]")
        self.robot = robot
        self.integrator = integrator
        self.integration_step = float(integration_step)
        n = len(links)
        self.n = n
        m = np.array([lk.mass for lk in links])
        length = np.array([lk.length for lk in links])
        c = np.array([lk.com for lk in links])
        inertia = np.array([lk.inertia for lk in links])
        beyond = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])  # s_k
        a = np.empty((n, n))
        coupling = m * c + length * beyond  # m_k c_k + l_k s_k
        for j in range(n):
            a[j, j + 1 :] = length[j] * coupling[j + 1 :]
        a = np.triu(a, 1)
        a = a + a.T
        a[np.diag_indices(n)] = inertia + m * c**2 + length**2 * beyond
        self.a = a
        self.g_coeff = (gravity if robot.chain.plane == "xz" else 0.0) * coupling
        self.base_angle = robot.chain.base_angle
        self.damping = np.array([lk.damping for lk in links])
        self.actuated_index = np.flatnonzero([lk.effort > 0 for lk in links])
        if self.actuated_index.size == 0:
            raise InvalidValueError("robot", robot.name, "a chain with at least one actuated joint")
        emax = np.array([links[int(i)].effort for i in self.actuated_index])
        self.state_dim = 2 * n
        self.control_low = -emax
        self.control_high = emax.copy()
        self.control_names = [f"{robot.dofs[i].name}/torque" for i in self.actuated_index]
        self.angle_mask = np.concatenate([[d.wraps for d in robot.dofs], np.zeros(n, dtype=bool)])

    # ----------------------------------------------------------------- dynamics
    def acceleration(self, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
        """Joint accelerations ``q''`` for batched ``q, v`` ``(..., N)`` and controls ``(..., m)``."""
        phi = self.base_angle + np.cumsum(q, axis=-1)
        w = np.cumsum(v, axis=-1)
        dphi = phi[..., :, None] - phi[..., None, :]
        A = self.a * np.cos(dphi)
        S = self.a * np.sin(dphi)
        tau = np.zeros(np.broadcast_shapes(q.shape, v.shape))
        tau[..., self.actuated_index] = u
        tau -= self.damping * v
        tau_abs = tau.copy()
        tau_abs[..., :-1] -= tau[..., 1:]  # T^{-T} tau
        # gravity: V = g sum_k coupling_k sin(phi_k) (heights in the plane, hanging at phi0 = -pi/2)
        rhs = tau_abs - np.einsum("...jk,...k->...j", S, w * w) - self.g_coeff * np.cos(phi)
        ddphi = _spd_solve(A, rhs)
        ddq = ddphi.copy()
        ddq[..., 1:] -= ddphi[..., :-1]  # T^{-1}
        return ddq

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        return self.propagate_batch(np.asarray(x, dtype=float)[None], np.asarray(u, dtype=float)[None], duration)[0]

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        n = self.n
        X = np.atleast_2d(np.asarray(X, dtype=float))
        U = np.atleast_2d(np.asarray(U, dtype=float))
        if X.shape[0] == 1 and U.shape[0] > 1:
            X = np.broadcast_to(X, (U.shape[0], X.shape[1]))
        q = X[:, :n].copy()
        v = X[:, n:].copy()
        steps = max(1, math.ceil(duration / self.integration_step - 1e-9))
        h = duration / steps
        acc = self.acceleration
        with np.errstate(all="ignore"):
            if self.integrator == "semi_implicit_euler":
                for _ in range(steps):
                    v = v + h * acc(q, v, U)
                    q = q + h * v
            else:
                for _ in range(steps):
                    k1 = acc(q, v, U)
                    v2 = v + 0.5 * h * k1
                    k2 = acc(q + 0.5 * h * v, v2, U)
                    v3 = v + 0.5 * h * k2
                    k3 = acc(q + 0.5 * h * v2, v3, U)
                    v4 = v + h * k3
                    k4 = acc(q + h * v3, v4, U)
                    q = q + (h / 6.0) * (v + 2 * v2 + 2 * v3 + v4)
                    v = v + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        out = np.concatenate([q, v], axis=1)
        bad = ~np.isfinite(out).all(axis=1)
        out[bad] = np.nan
        return wrap_angles(out, self.angle_mask)

    def energy(self, x: FloatArray) -> float:
        """Kinetic plus potential energy [J] (potential zero with every link horizontal)."""
        n = self.n
        q, v = np.asarray(x[:n], dtype=float), np.asarray(x[n:], dtype=float)
        phi = self.base_angle + np.cumsum(q)
        w = np.cumsum(v)
        A = self.a * np.cos(phi[:, None] - phi[None, :])
        return float(0.5 * w @ A @ w + self.g_coeff @ np.sin(phi))

    def describe(self) -> str:
        return (
            f"closed-form planar chain dynamics, {self.integrator.replace('_', '-')} integration, "
            f"sub-step <= {self.integration_step:g} s, viscous damping"
        )


def _spd_solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """Solve ``A x = b`` for (batched) symmetric positive definite ``A``."""
    if A.shape[-1] == 1:
        return b / A[..., 0]
    # numpy's stub types solve() of float64 arrays as floating[Any]
    return np.linalg.solve(A, b[..., None])[..., 0]  # type: ignore[return-value]
