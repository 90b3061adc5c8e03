"""System dynamics ``x' = f(x, u)`` integrated over a control duration, single and batch.

Every OMPL propagator of the package is the single-state wrapper of one of these classes, and
planners that want a node's whole reachable set call :meth:`Dynamics.propagate_batch` instead
of crossing into OMPL once per control.

* :class:`KinematicJoints`: state = joint positions ``q``, control = joint velocities ``q'``,
  integrated exactly (``q + u t``, angles wrapped), for kinematic planning.
* :class:`ArticulatedDynamics`: state = ``(q, v)``, control = torques of the actuated joints,
  accelerations from Pinocchio's articulated-body algorithm (ABA)
  ``v' = ABA(q, v, S^T u - b v)`` with viscous damping ``b`` and ``S`` the actuated rows.
  Integrator (stated, selectable):

  - ``"semi_implicit_euler"`` (the classes' default and the pendulum's): ``v_{k+1} = v_k + h a(q_k, v_k)``,
    ``q_{k+1} = q_k (+) h v_{k+1}``, one ABA per sub-step. For a constant inertia (the pendulum)
    it is symplectic: with zero torque and damping the energy error stays bounded (oscillates
    with amplitude O(h)) instead of drifting. When the inertia depends on the configuration
    (acrobot, multi-link arms) this velocity form is only first order and can gain energy
    (measured: the undamped acrobot drifts by 5 % in 10 s at h = 5 ms, an undamped 5-link arm
    diverges); damping or ``"rk4"`` is then the right choice.
  - ``"rk4"``: classical Runge-Kutta, four ABA per sub-step, local error O(h^5) (measured: the
    undamped 5-link arm keeps its energy within 0.1 % over 10 s at h = 10 ms, for the cost of
    semi-implicit Euler at h = 2.5 ms, which drifts by 10 %; a 5 s undamped swing of the 20-link
    passive arm: 0.1 % at 10 ms, 1e-4 % at 1 ms, against +7 % for semi-implicit Euler at 1 ms).
    The default of the multi-link chain problems (``acrobot``, ``passive-arm``, dynamic ``arm``).
    Being explicit, both integrators are stable on the joint damping only for
    ``h < c / lambda_max(M(q)^-1 B)`` (``c = 2`` for semi-implicit Euler, ``2.785`` for RK4, on the
    real axis): the light tip links of a long chain make ``lambda_max`` large (about 1900 1/s for
    the 20-link, 1 kg arm at ``b = 0.005`` N m s/rad, so RK4 needs ``h < 1.5`` ms there).

  ``(+)`` is Pinocchio's ``integrate`` (exact on SO2 joints). The sub-step is
  ``h = duration / ceil(duration / integration_step)``.

Non-finite results (a diverging integration) are returned as NaN states, which every validity
checker of the package rejects; nothing raises inside a propagation.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

if TYPE_CHECKING:
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

INTEGRATORS = ("semi_implicit_euler", "rk4")


def wrap_angles(x: FloatArray, mask: NDArray[np.bool_]) -> FloatArray:
    """Wrap the entries of ``x`` selected by ``mask`` (last axis) into [-pi, pi), in place."""
    if mask.any():
        with np.errstate(invalid="ignore"):  # non-finite values stay NaN (marked invalid later)
            x[..., mask] = np.remainder(x[..., mask] + math.pi, 2 * math.pi) - math.pi
    return x


class Dynamics(ABC):
    """A controlled system integrated over a duration.

    Attributes:
        state_dim: Dimension of the state vector.
        control_low, control_high: Control bounds.
        control_names: One name per control input.
        angle_mask: Which state coordinates are SO2 angles (wrapped to [-pi, pi)).
        kinematic: True when the control is a velocity (no dynamics).
    """

    state_dim: int
    control_low: FloatArray
    control_high: FloatArray
    control_names: list[str]
    angle_mask: NDArray[np.bool_]
    kinematic: bool = False

    @property
    def control_dim(self) -> int:
        return int(self.control_low.size)

    @abstractmethod
    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        """The state reached from ``x`` under the constant control ``u`` after ``duration`` [s]."""

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        """Row-wise :meth:`propagate` for ``X`` ``(B, n)`` (or one ``(n,)`` state) and ``U`` ``(B, m)``."""
        X = np.asarray(X, dtype=float)
        U = np.atleast_2d(np.asarray(U, dtype=float))
        if X.ndim == 1:
            X = np.broadcast_to(X, (U.shape[0], X.size))
        return np.stack([self.propagate(x, u, duration) for x, u in zip(X, U, strict=True)])

    def describe(self) -> str:
        """One line stating the model and the integrator (written into logs)."""
        return type(self).__name__


class KinematicJoints(Dynamics):
    """``q' = u``: joint velocities as controls, integrated exactly.

    Args:
        robot: The robot; its velocity limits bound the controls.
        velocity_limit: Overrides the robot's velocity limits [rad/s or m/s] (needed when the
            description gives none).
    """

    kinematic = True

    def __init__(self, robot: Robot, velocity_limit: float | Sequence[float] | None = None) -> None:
        self.robot = robot
        n = robot.n_dofs
        if velocity_limit is None:
            vmax = np.array([d.velocity for d in robot.dofs])
            missing = [d.name for d in robot.dofs if not math.isfinite(d.velocity)]
            if missing:
                raise InvalidValueError(
                    "velocity_limit", None, f"a velocity limit: joints {missing} of '{robot.name}' have none"
                )
        else:
            vmax = np.broadcast_to(np.asarray(velocity_limit, dtype=float), (n,)).copy()
        if np.any(vmax <= 0):
            if velocity_limit is None:  # the robot's own limits: name the joints and where they come from
                zero = [d.name for d in robot.dofs if not d.velocity > 0]
                source = getattr(robot, "source", None)
                raise InvalidValueError(
                    "velocity_limit",
                    None,
                    f"positive velocity limits: joints {zero} of '{robot.name}'"
                    + (f" ({source})" if source else "")
                    + " have velocity limit 0 (set velocity_limit)",
                )
            raise InvalidValueError("velocity_limit", velocity_limit, "positive velocity limits")
        self.state_dim = n
        self.control_low = -vmax
        self.control_high = vmax.copy()
        self.control_names = [f"{d.name}/velocity" for d in robot.dofs]
        self.angle_mask = np.array([d.wraps for d in robot.dofs], dtype=bool)

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        return wrap_angles(np.asarray(x, dtype=float) + duration * np.asarray(u, dtype=float), self.angle_mask)

    def propagate_batch(self, X: FloatArray, U: FloatArray, duration: float) -> FloatArray:
        return wrap_angles(np.asarray(X, dtype=float) + duration * np.asarray(U, dtype=float), self.angle_mask)

    def describe(self) -> str:
        return "kinematic: q' = u, exact integration"


class ArticulatedDynamics(Dynamics):
    """Rigid-body dynamics from Pinocchio's ABA with torque-limited actuated joints.

    Args:
        robot: The robot (fixed base); its effort limits bound the controls, its passive
            joints (effort 0) get no control input, its velocity limits bound the state.
        integrator: ``"semi_implicit_euler"`` or ``"rk4"`` (see the module docstring).
        integration_step: Largest integration sub-step [s].
        effort_limit: Overrides the robot's effort limits of the actuated joints [N m].
    """

    def __init__(
        self,
        robot: Robot,
        integrator: str = "semi_implicit_euler",
        integration_step: float = 0.005,
        effort_limit: float | Sequence[float] | None = None,
    ) -> None:
        import pinocchio as pin

        if integrator not in INTEGRATORS:
            raise InvalidValueError("integrator", integrator, f"one of {list(INTEGRATORS)}")
        if not (integration_step > 0 and math.isfinite(integration_step)):
            raise InvalidValueError("integration_step", integration_step, "a positive duration [s]")
        self.robot = robot
        self.model = robot.model
        mimic = [
            str(name) for name, j in zip(robot.model.names, robot.model.joints, strict=True) if "Mimic" in j.shortname()
        ]
        if mimic:  # Pinocchio's ABA refuses them at the first propagation
            raise InvalidValueError(
                "robot",
                robot.name,
                f"a robot without mimic joints for the dynamics (Pinocchio's ABA has none); {', '.join(mimic)} "
                "mimic other joints: lock them or use the kinematic mode",
            )
        self.data = robot.new_data()
        self._pin = pin
        self.integrator = integrator
        self.integration_step = float(integration_step)
        n = robot.n_dofs
        self.nv = n
        self.actuated_index = np.flatnonzero(robot.actuated)
        if self.actuated_index.size == 0:
            raise InvalidValueError("robot", robot.name, "a robot with at least one actuated joint")
        if effort_limit is None:
            emax = np.array([robot.dofs[i].effort for i in self.actuated_index])
        else:
            emax = np.broadcast_to(np.asarray(effort_limit, dtype=float), (self.actuated_index.size,)).copy()
        if np.any(~np.isfinite(emax)) or np.any(emax <= 0) or np.any(emax > 1e9):
            if effort_limit is None:  # the robot's own limits: name the joint
                i = int(np.flatnonzero(~(np.isfinite(emax) & (emax > 0) & (emax <= 1e9)))[0])
                dof = robot.dofs[int(self.actuated_index[i])]
                raise InvalidValueError(
                    f"effort limit of joint {dof.name}",
                    float(emax[i]),
                    "a finite positive torque bound up to 1e9 N m (or set effort_limit)",
                )
            raise InvalidValueError("effort_limit", effort_limit, "finite positive torque limits up to 1e9 N m")
        self.state_dim = 2 * n
        self.control_low = -emax
        self.control_high = emax.copy()
        self.control_names = [f"{robot.dofs[i].name}/torque" for i in self.actuated_index]
        self.damping = np.array([d.damping for d in robot.dofs])
        self.angle_mask = np.concatenate([[d.wraps for d in robot.dofs], np.zeros(n, dtype=bool)])
        self._tau = np.zeros(n)
        self._check_mass_matrix()
        self._vector_q = self._integrate_is_addition()

    def _check_mass_matrix(self) -> None:
        """Refuse a model whose joint-space inertia matrix ``M(q)`` is singular.

        ABA solves ``M(q) v' = tau - ...``: a joint whose moving subtree has no mass and no
        inertia about its axis (zero-mass links) makes ``M`` singular and every propagation
        NaN, a silent "no solution". ``M`` is positive definite exactly when its Cholesky
        factorisation exists; it is tried at the neutral configuration and, if that fails (a
        configuration can put a point mass on an axis), at a second fixed one.
        """
        pin = self._pin
        model, data = self.model, self.data
        q0 = pin.neutral(model)
        probes = (q0, pin.integrate(model, q0, 0.37 + 0.11 * np.arange(model.nv)))
        M = np.zeros((model.nv, model.nv))
        for q in probes:
            M = np.array(pin.crba(model, data, q))
            M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
            try:
                np.linalg.cholesky(M)
                return
            except np.linalg.LinAlgError:
                continue
        scale = max(1.0, float(np.max(np.abs(np.diag(M)), initial=0.0)))
        light = [i for i in range(model.nv) if M[i, i] <= 1e-12 * scale]
        names = [self.robot.dofs[i].name for i in light if i < len(self.robot.dofs)]
        raise InvalidValueError(
            "robot",
            self.robot.name,
            "a model whose joints all move some mass or inertia (links with positive mass) for the dynamics; "
            + (f"joints {', '.join(names)} move none" if names else "its inertia matrix is singular"),
        )

    def _integrate_is_addition(self) -> bool:
        """Whether Pinocchio's ``integrate(model, q, dq)`` is ``q + dq`` for this model, bit for bit.

        It is for joints whose configuration is their coordinate (revolute with limits, prismatic:
        ``nq == nv``, Pinocchio computes ``q + dq``); then the propagation adds in numpy instead of
        calling Pinocchio per RK4 stage (the same numbers). Checked on fixed configurations once.
        """
        pin, model = self._pin, self.model
        if model.nq != model.nv or any(j.nq != j.nv for j in model.joints):
            return False
        rng = np.random.default_rng(0)
        for _ in range(3):
            q, dq = rng.uniform(-3.0, 3.0, model.nq), rng.uniform(-1.0, 1.0, model.nv)
            if not np.array_equal(np.asarray(pin.integrate(model, q, dq)), q + dq):
                return False
        return True

    def acceleration(self, q: FloatArray, v: FloatArray, u: FloatArray) -> FloatArray:
        """``v'`` for Pinocchio configuration ``q``, velocity ``v`` and control ``u`` (a copy)."""
        tau = self._tau
        tau[:] = 0.0
        tau[self.actuated_index] = u
        tau -= self.damping * v
        return np.array(self._pin.aba(self.model, self.data, q, v, tau))

    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        n = self.nv
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        q = self.robot.q_from_x(x[:n])
        v = x[n:].copy()
        steps = max(1, math.ceil(duration / self.integration_step - 1e-9))
        h = duration / steps
        model = self.model
        if self._vector_q:  # integrate is q + dq (checked at construction): the same sums without the calls

            def integrate(_model: Any, q: FloatArray, dq: FloatArray) -> FloatArray:
                return q + dq

        else:
            integrate = self._pin.integrate
        # the torque of the held control, less the damping at each stage: the same as acceleration()'s
        aba, data = self._pin.aba, self.data
        tau_u = np.zeros(n)
        tau_u[self.actuated_index] = u
        damping = self.damping

        def fast_acc(q: FloatArray, v: FloatArray, _u: FloatArray) -> FloatArray:
            return np.array(aba(model, data, q, v, tau_u - damping * v))

        # a subclass's own acceleration (other forces) is used as it is
        acc = fast_acc if type(self).acceleration is ArticulatedDynamics.acceleration else self.acceleration

        with np.errstate(all="ignore"):
            if self.integrator == "semi_implicit_euler":
                for _ in range(steps):
                    v = v + h * acc(q, v, u)
                    q = integrate(model, q, h * v)
            else:
                for _ in range(steps):
                    k1v = acc(q, v, u)
                    k1q = v
                    q2 = integrate(model, q, 0.5 * h * k1q)
                    v2 = v + 0.5 * h * k1v
                    k2v = acc(q2, v2, u)
                    q3 = integrate(model, q, 0.5 * h * v2)
                    v3 = v + 0.5 * h * k2v
                    k3v = acc(q3, v3, u)
                    q4 = integrate(model, q, h * v3)
                    v4 = v + h * k3v
                    k4v = acc(q4, v4, u)
                    q = integrate(model, q, (h / 6.0) * (k1q + 2 * v2 + 2 * v3 + v4))
                    v = v + (h / 6.0) * (k1v + 2 * k2v + 2 * k3v + k4v)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                return np.full(2 * n, np.nan)
        out = np.empty(2 * n)
        out[:n] = self.robot.x_from_q(q)
        out[n:] = v
        return wrap_angles(out, self.angle_mask)

    def energy(self, x: FloatArray) -> float:
        """Total mechanical energy (kinetic + potential) [J] of state ``x``."""
        pin = self._pin
        n = self.nv
        q = self.robot.q_from_x(x[:n])
        v = np.asarray(x[n:], dtype=float)
        kin = pin.computeKineticEnergy(self.model, self.data, q, v)
        pot = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kin + pot)

    def describe(self) -> str:
        return (
            f"Pinocchio ABA, {self.integrator.replace('_', '-')} integration, "
            f"sub-step <= {self.integration_step:g} s, viscous damping"
        )
