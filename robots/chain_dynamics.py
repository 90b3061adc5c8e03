"""Closed-form dynamics of the pendulum and the acrobot, for one state or a whole batch at once.

:class:`ClosedFormChainDynamics` integrates exactly what
:class:`~ompl_taskspace.core.dynamics.ArticulatedDynamics` integrates (same equations, integrator,
sub-steps, damping, angle wrapping and NaN convention) for vertical-plane chains of one or two
continuous joints, without Pinocchio in the loop. Pinocchio stays the reference model: the
class *is* an ``ArticulatedDynamics`` (its ``acceleration`` and ``energy`` are Pinocchio's), and
``tests/test_chain_dynamics.py`` checks both against each other.

Equations (``q = 0`` hanging down, angles counter-clockwise, ``q2`` relative to link 1,
``g = 9.81 m/s^2``, viscous damping ``b``, inertias ``I`` about each COM):

* one link (pendulum): ``(I + m lc^2) q'' = tau - b q' - m g lc sin q``;
* two links (Spong's acrobot): ``M(q) q'' = tau - b q' - C(q, q') q' - G(q)`` with
  ``M11 = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2)``,
  ``M12 = I2 + m2 (lc2^2 + l1 lc2 cos q2)``, ``M22 = I2 + m2 lc2^2``,
  ``h = m2 l1 lc2 sin q2``, ``C q' = (-2 h q1' q2' - h q2'^2, h q1'^2)``,
  ``G = ((m1 lc1 + m2 l1) g sin q1 + m2 g lc2 sin(q1 + q2), m2 g lc2 sin(q1 + q2))``,
  solved by Cramer's rule (``det = M11 M22 - M12^2 > 0``).

Exactness between one state and a batch: the acceleration and integrator are written once, in
terms of ``+ - * /`` and a ``sin``/``cos`` passed in, and run either on Python floats
(``math.sin``) or on numpy arrays (``numpy.sin``). IEEE arithmetic gives the same doubles
either way, so a batch row equals the single-state result bit for bit (the test checks it,
including ``math.sin == numpy.sin`` on this platform). That is what lets a planner store a
reachable point computed in a batch as a tree state that re-propagates exactly through the
OMPL propagator (the single-state :meth:`propagate`). Small batches run the scalar code row by
row (cheaper than numpy's per-call overhead below about 10 rows for the pendulum and 20 for
the acrobot, measured), larger ones run vectorised (:attr:`ClosedFormChainDynamics.vectorise_from`).

Costs seen on this project's machine (one 0.05 s propagation step = 10 sub-steps of 5 ms):
pendulum about 5 us, acrobot about 9 us per state (RK4: 10 and 28 us), against about 58 us
through Pinocchio; a vectorised batch costs about 50 us (pendulum) or 200 us (acrobot) up to
about 100 rows.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_taskspace.core.dynamics import ArticulatedDynamics, FloatArray
from ompl_taskspace.core.exceptions import InvalidValueError

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Robot

_TWO_PI = 2.0 * math.pi


def _wrap(angle: Any) -> Any:
    """``angle`` wrapped into [-pi, pi) (``(a + pi) mod 2 pi - pi``, as ``wrap_angles``)."""
    return (angle + math.pi) % _TWO_PI - math.pi


class ClosedFormChainDynamics(ArticulatedDynamics):
    """Pendulum / acrobot dynamics in closed form (see the module docstring).

    Args:
        robot: A chain robot in the vertical ``"xz"`` plane with one or two continuous joints
            (:func:`~ompl_taskspace.robots.make_pendulum`, :func:`~ompl_taskspace.robots.make_acrobot`).
        integrator: ``"semi_implicit_euler"`` or ``"rk4"`` (as ``ArticulatedDynamics``).
        integration_step: Largest integration sub-step [s].
        effort_limit: Overrides the robot's effort limits of the actuated joints [N m].

    Raises:
        InvalidValueError: The robot is not such a chain.
    """

    def __init__(
        self,
        robot: Robot,
        integrator: str = "semi_implicit_euler",
        integration_step: float = 0.005,
        effort_limit: float | Any = None,
    ) -> None:
        links = robot.metadata.get("links") if robot.metadata else None
        if robot.chain is None or robot.plane != "xz" or not links or len(links) not in (1, 2):
            raise InvalidValueError(
                "robot", robot.name, "a vertical-plane ('xz') chain of 1 or 2 links (the pendulum or the acrobot)"
            )
        if not all(lk.continuous for lk in links):
            raise InvalidValueError("robot", robot.name, "a chain with continuous joints")
        super().__init__(robot, integrator, integration_step, effort_limit)
        self.links = list(links)
        self.g = float(-self.model.gravity.linear[2])
        n = self.nv
        self._last_duration = math.nan
        self._last_substeps = (1, 0.0)
        #: batches with at least this many rows run vectorised in numpy, smaller ones row by row
        self.vectorise_from = 10 if n == 1 else 20
        self._actuated = [i in set(self.actuated_index.tolist()) for i in range(n)]
        self._b = [float(d) for d in self.damping]
        if n == 1:
            lk = self.links[0]
            inv_inertia = 1.0 / (lk.inertia + lk.mass * lk.com * lk.com)
            mgl = lk.mass * self.g * lk.com
            b = self._b[0]

            def acc1(q: Any, v: Any, u: Any, sin: Callable[[Any], Any], cos: Callable[[Any], Any]) -> Any:
                return (u - b * v - mgl * sin(q)) * inv_inertia

            self._acc1 = acc1
        else:
            l1, l2 = self.links
            m1, m2 = l1.mass, l2.mass
            # constant parts of M, C and G
            a11 = l1.inertia + l2.inertia + m1 * l1.com * l1.com + m2 * (l1.length * l1.length + l2.com * l2.com)
            a12 = l2.inertia + m2 * l2.com * l2.com
            k = m2 * l1.length * l2.com
            g1 = (m1 * l1.com + m2 * l1.length) * self.g
            g2 = m2 * self.g * l2.com
            b1, b2 = self._b

            def acc2(
                q1: Any,
                q2: Any,
                v1: Any,
                v2: Any,
                t1: Any,
                t2: Any,
                sin: Callable[[Any], Any],
                cos: Callable[[Any], Any],
            ) -> tuple[Any, Any]:
                c2 = cos(q2)
                h = k * sin(q2)
                s12 = g2 * sin(q1 + q2)
                m11 = a11 + 2.0 * k * c2
                m12 = a12 + k * c2
                r1 = t1 - b1 * v1 + h * (2.0 * v1 * v2 + v2 * v2) - g1 * sin(q1) - s12
                r2 = t2 - b2 * v2 - h * v1 * v1 - s12
                det = m11 * a12 - m12 * m12
                return (a12 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

            self._acc2 = acc2

    # ----------------------------------------------------------------- integration
    def _run1(self, q: Any, v: Any, u: Any, steps: int, h: float, sin: Any, cos: Any) -> tuple[Any, Any]:
        acc = self._acc1
        if self.integrator == "semi_implicit_euler":
            for _ in range(steps):
                v = v + h * acc(q, v, u, sin, cos)
                q = q + h * v
            return q, v
        half = 0.5 * h
        sixth = h / 6.0
        for _ in range(steps):
            k1 = acc(q, v, u, sin, cos)
            v2 = v + half * k1
            k2 = acc(q + half * v, v2, u, sin, cos)
            v3 = v + half * k2
            k3 = acc(q + half * v2, v3, u, sin, cos)
            v4 = v + h * k3
            k4 = acc(q + h * v3, v4, u, sin, cos)
            q = q + sixth * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return q, v

    def _run2(
        self, q1: Any, q2: Any, v1: Any, v2: Any, t1: Any, t2: Any, steps: int, h: float, sin: Any, cos: Any
    ) -> tuple[Any, Any, Any, Any]:
        acc = self._acc2
        if self.integrator == "semi_implicit_euler":
            for _ in range(steps):
                a1, a2 = acc(q1, q2, v1, v2, t1, t2, sin, cos)
                v1 = v1 + h * a1
                v2 = v2 + h * a2
                q1 = q1 + h * v1
                q2 = q2 + h * v2
            return q1, q2, v1, v2
        half = 0.5 * h
        sixth = h / 6.0
        for _ in range(steps):
            k1a, k1b = acc(q1, q2, v1, v2, t1, t2, sin, cos)
            w1, w2 = v1 + half * k1a, v2 + half * k1b
            k2a, k2b = acc(q1 + half * v1, q2 + half * v2, w1, w2, t1, t2, sin, cos)
            x1, x2 = v1 + half * k2a, v2 + half * k2b
            k3a, k3b = acc(q1 + half * w1, q2 + half * w2, x1, x2, t1, t2, sin, cos)
            y1, y2 = v1 + h * k3a, v2 + h * k3b
            k4a, k4b = acc(q1 + h * x1, q2 + h * x2, y1, y2, t1, t2, sin, cos)
            q1 = q1 + sixth * (v1 + 2.0 * w1 + 2.0 * x1 + y1)
            q2 = q2 + sixth * (v2 + 2.0 * w2 + 2.0 * x2 + y2)
            v1 = v1 + sixth * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
            v2 = v2 + sixth * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
        return q1, q2, v1, v2

    def _substeps(self, duration: float) -> tuple[int, float]:
        if duration == self._last_duration:
            return self._last_substeps
        steps = max(1, math.ceil(duration / self.integration_step - 1e-9))
        self._last_duration, self._last_substeps = duration, (steps, duration / steps)
        return self._last_substeps

    def _torques(self, u: Any, count: int | None) -> list[Any]:
        """Joint torques ``S^T u`` (passive joints get 0) as floats or columns."""
        out: list[Any] = []
        k = 0
        for actuated in self._actuated:
            if actuated:
                out.append(u[k] if count is None else u[:, k])
                k += 1
            else:
                out.append(0.0)
        return out

    # ----------------------------------------------------------------- public API
    def _row(self, xs: list[float], us: list[float], duration: float) -> list[float]:
        """One state (plain floats) after ``duration``: the scalar code path."""
        steps, h = self._substeps(duration)
        n = self.nv
        tau = self._torques(us, None)
        try:
            if n == 1:
                q, v = self._run1(xs[0], xs[1], tau[0], steps, h, math.sin, math.cos)
                out = [q, v]
            else:
                q1, q2, v1, v2 = self._run2(xs[0], xs[1], xs[2], xs[3], tau[0], tau[1], steps, h, math.sin, math.cos)
                out = [q1, q2, v1, v2]
        except (ValueError, OverflowError, ZeroDivisionError):  # math.sin(inf), ...: a diverged integration
            return [math.nan] * (2 * n)
        if not all(math.isfinite(c) for c in out):
            return [math.nan] * (2 * n)
        for i in range(n):
            out[i] = _wrap(out[i])
        return out

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        """The state after ``duration`` [s] from ``x`` under the constant torque ``u`` (scalar code)."""
        xs = np.asarray(x, dtype=float).reshape(-1).tolist()
        us = np.asarray(u, dtype=float).reshape(-1).tolist()
        return np.array(self._row(xs, us, float(duration)))

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        """Row-wise :meth:`propagate`, bit-identical to it; vectorised from :attr:`vectorise_from` rows."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = np.broadcast_to(X, (U.shape[0], X.size))
        if U.shape[0] == 1 and X.shape[0] > 1:
            U = np.broadcast_to(U, (X.shape[0], U.shape[1]))
        rows = X.shape[0]
        if rows < self.vectorise_from:
            row = self._row
            d = float(duration)
            small = [row(x, u, d) for x, u in zip(X.tolist(), U.tolist(), strict=True)]
            return np.array(small, dtype=float).reshape(rows, 2 * self.nv)
        steps, h = self._substeps(duration)
        n = self.nv
        tau = self._torques(U, rows)
        with np.errstate(all="ignore"):
            if n == 1:
                cols = list(self._run1(X[:, 0].copy(), X[:, 1].copy(), tau[0], steps, h, np.sin, np.cos))
            else:
                cols = list(
                    self._run2(
                        X[:, 0].copy(),
                        X[:, 1].copy(),
                        X[:, 2].copy(),
                        X[:, 3].copy(),
                        tau[0],
                        tau[1],
                        steps,
                        h,
                        np.sin,
                        np.cos,
                    )
                )
            out = np.empty((rows, 2 * n))
            for i, c in enumerate(cols):
                out[:, i] = c
            bad = np.asarray(~np.isfinite(out).all(axis=1), dtype=bool)
            for i in range(n):
                out[:, i] = _wrap(out[:, i])
        out[bad] = np.nan
        return out

    def propagate_steps(self, X: FloatArray, U: FloatArray, duration: float, steps: int) -> FloatArray:
        """``steps`` successive :meth:`propagate_batch` calls of ``duration`` each, all states kept.

        Bit-identical to calling :meth:`propagate` ``steps`` times per row (so each returned state
        is what the OMPL propagator gives after that many steps), without the per-call overhead.

        Returns:
            ``(steps, rows, 2 n)``: the state after each step.
        """
        U = np.atleast_2d(np.asarray(U, dtype=float))
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = np.broadcast_to(X, (U.shape[0], X.size))
        rows = X.shape[0]
        out = np.empty((steps, rows, 2 * self.nv))
        if rows >= self.vectorise_from:
            for k in range(steps):
                X = out[k] = self.propagate_batch(X, U, duration)
            return out
        row = self._row
        d = float(duration)
        for i, (x, u) in enumerate(zip(X.tolist(), U.tolist(), strict=True)):
            for k in range(steps):
                x = row(x, u, d)
                out[k, i] = x
        return out

    def describe(self) -> str:
        kind = "pendulum" if self.nv == 1 else "Spong acrobot"
        return (
            f"closed-form {kind} equations (cross-checked against Pinocchio ABA), "
            f"{self.integrator.replace('_', '-')} integration, sub-step <= {self.integration_step:g} s, viscous damping"
        )
