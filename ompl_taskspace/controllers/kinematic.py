"""The kinematic task-space controller: damped pseudo-inverse plus a null-space objective.

For a kinematic system (state = joint positions ``q``, control = joint velocities ``u = q'``)
and a task space ``y = h(q)`` with Jacobian ``J = dy/dq`` (``p x n``, ``p << n``), one command
toward the task value ``y_d`` is the joint displacement (Liegeois 1977; Nakamura 1991)

    dy   = y_d - h(q)
    dq   = J#_lam dy + P dq_ref,        J#_lam = J^T (J J^T + lam^2 I)^-1,
    P    = I - J^T (J J^T)^+ J          (orthogonal projector onto the null space of J)

computed in O(n p^2) without forming an ``n x n`` matrix: ``A = J J^T`` is ``p x p``, its
eigen-decomposition gives both the damped inverse and the pseudo-inverse ``A^+`` of the
projector (eigenvalues below ``1e-12 max`` count as zero), and ``P z = z - J^T (A^+ (J z))``.
Because ``P`` is the exact projector, ``J P dq_ref = 0``: the secondary objective does not
change the task-space step to first order, whatever the damping.

Damping near singularities (variable damping in the style of Nakamura & Hanafusa 1986): with
``s_max``, ``s_min`` the largest and smallest singular values of ``J`` and ``eps`` the
``damping`` option,

    lam^2 = max(0, (eps s_max)^2 - s_min^2),

zero while ``J``'s condition number is below ``1 / eps`` and growing smoothly as it loses
rank, so the joint step stays bounded at a straight (singular) arm.

The secondary objective ``dq_ref`` (``null_space`` option, gain ``k = null_gain`` [-], the
fraction of the objective's error removed per command):

* ``"none"``: ``dq_ref = 0`` (minimum-norm steps);
* ``"posture"``: ``dq_ref = -k (q - q_c)``, centring on a reference posture ``q_c`` (default the
  middle of the joint bounds: the straight arm for symmetric limits);
* ``"joint_limits"``: ``dq_ref = -k grad H``, ``H(q) = 1/2 sum_i ((q_i - qbar_i) / (q_max,i - q_min,i))^2``
  scaled by ``(2 pi)^2`` so that ``k`` means the same as for ``"posture"`` on +-pi joints
  (joints without finite bounds get no term);
* ``"clearance"``: obstacle avoidance in the null space (Maciejewski & Klein 1985, as gradient
  projection): the descent of a clearance potential ``U(q) >= 0`` [m^2] that the *caller* supplies
  as a callback ``clearance(q) -> (U, dU/dq)`` (e.g. a problem's
  :class:`~ompl_taskspace.problems.free_space.ChainClearance`; the controller knows no geometry).
  With the projected gradient ``g = P dU/dq`` the reference is the first-order step that removes
  the fraction ``k`` of ``U`` while the task stays put, ``U(q + dq) ~ U + g . dq = (1 - k) U``:

      dq_ref = -k U g / |g|^2,

  at most ``null_limit`` (the largest joint displacement one command can make, ``v_max T_max``)
  in any joint; zero where ``U = 0`` (every point clear) or ``g = 0``. Being in the null space
  already, it leaves the task step unchanged to first order, as the other objectives do.

The command's duration is the fewest propagation steps that keep ``|dq_i| / T`` within the
velocity bounds (between the setup's minimum and maximum control durations), ``u = dq / T``;
if ``dq`` still needs more than the maximum duration, ``u`` is scaled down uniformly (keeping
its direction, hence the task direction) to the control bounds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.controllers.base import Command
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]

#: null-space objectives of :class:`KinematicTaskController`
NULL_SPACE_OBJECTIVES = ("none", "posture", "joint_limits", "clearance")


@dataclass(frozen=True)
class KinematicControllerOptions:
    """Options of :class:`KinematicTaskController`.

    Attributes:
        null_space: Secondary objective: ``"none"``, ``"posture"``, ``"joint_limits"`` or ``"clearance"``
            (the last needs the controller's ``clearance`` callback).
        null_gain: Fraction of the secondary objective's error removed per command [-], in [0, 1].
        damping: ``eps``: damping starts when ``s_min < eps s_max`` [-], in [0, 1).
    """

    null_space: str = "posture"
    null_gain: float = 0.1
    damping: float = 0.02

    def __post_init__(self) -> None:
        if self.null_space not in NULL_SPACE_OBJECTIVES:
            raise InvalidValueError("null_space", self.null_space, f"one of {', '.join(NULL_SPACE_OBJECTIVES)}")
        if not (0.0 <= self.null_gain <= 1.0):
            raise InvalidValueError("null_gain", self.null_gain, "a fraction in [0, 1]")
        if not (0.0 <= self.damping < 1.0):
            raise InvalidValueError("damping", self.damping, "a number in [0, 1)")


class KinematicTaskController:
    """``Δq = J⁺Δy + (I − J⁺J)Δq_ref`` as joint-velocity commands (see the module docstring).

    Args:
        task_space: The task space (``project``, ``jacobian`` with respect to ``q = x[:n_q]``).
        control_low, control_high: Joint velocity bounds [rad/s], length ``n_q``.
        step: Propagation step size [s].
        min_steps, max_steps: Shortest and longest command duration [propagation steps].
        joint_low, joint_high: Joint bounds [rad] (needed by ``"joint_limits"``; their middle
            is the default posture of ``"posture"``). Non-finite entries mean "unbounded".
        angle_mask: Which joints wrap around (differences taken the short way round).
        posture: Reference posture ``q_c`` of ``"posture"`` [rad] (default the middle of the
            joint bounds, or zero for unbounded joints).
        options: :class:`KinematicControllerOptions`.
        clearance: ``q -> (U, dU/dq)``, the clearance potential [m^2] and its gradient ``(n_q,)``
            [m^2/rad] of ``"clearance"`` (module docstring); required by that objective only.

    Attributes:
        last_sigma_min: Smallest singular value of ``J`` at the last command.
        last_damping: ``lam`` used at the last command.
    """

    def __init__(
        self,
        task_space: TaskSpace,
        control_low: Sequence[float] | FloatArray,
        control_high: Sequence[float] | FloatArray,
        step: float,
        *,
        min_steps: int = 1,
        max_steps: int = 1,
        joint_low: Sequence[float] | FloatArray | None = None,
        joint_high: Sequence[float] | FloatArray | None = None,
        angle_mask: Sequence[bool] | NDArray[np.bool_] | None = None,
        posture: Sequence[float] | FloatArray | None = None,
        options: KinematicControllerOptions | None = None,
        clearance: Callable[[FloatArray], tuple[float, Any]] | None = None,
    ) -> None:
        self.task_space = task_space
        self.options = options or KinematicControllerOptions()
        n = int(task_space.n_q)
        self.n_q = n
        low = np.asarray(control_low, dtype=float).reshape(-1)
        high = np.asarray(control_high, dtype=float).reshape(-1)
        if low.size != n or high.size != n:
            raise ControllerError(
                f"the kinematic controller commands joint velocities: the control space has {low.size} "
                f"controls but the task space '{task_space.name}' has {n} joint coordinates (n_q)"
            )
        if not (np.all(low <= 0) and np.all(high >= 0) and np.all(low < high)):
            raise InvalidValueError("control bounds", (low.tolist(), high.tolist()), "low <= 0 <= high, low < high")
        self.control_low, self.control_high = low, high
        if not (step > 0 and math.isfinite(step)):
            raise InvalidValueError("step", step, "a positive propagation step [s]")
        self.step = float(step)
        if not (1 <= int(min_steps) <= int(max_steps)):
            raise InvalidValueError("min_steps, max_steps", (min_steps, max_steps), "1 <= min_steps <= max_steps")
        self.min_steps, self.max_steps = int(min_steps), int(max_steps)
        self.joint_low = np.full(n, -np.inf) if joint_low is None else np.asarray(joint_low, dtype=float).reshape(n)
        self.joint_high = np.full(n, np.inf) if joint_high is None else np.asarray(joint_high, dtype=float).reshape(n)
        self.angle_mask = np.zeros(n, dtype=bool) if angle_mask is None else np.asarray(angle_mask, dtype=bool)[:n]
        bounded = np.isfinite(self.joint_low) & np.isfinite(self.joint_high) & ~self.angle_mask
        middle = np.zeros(n)  # the middle of each bounded joint's range (unbounded joints: 0)
        middle[bounded] = 0.5 * (self.joint_low[bounded] + self.joint_high[bounded])
        self.posture = middle if posture is None else np.asarray(posture, dtype=float).reshape(n)
        # joint-limit objective: grad H_i = (q_i - qbar_i) / range_i^2, scaled by (2 pi)^2
        rng = np.where(bounded, self.joint_high - self.joint_low, np.inf)
        self._limit_weight = (2 * math.pi / rng) ** 2
        if self.options.null_space == "joint_limits" and not bounded.any():
            raise ControllerError(
                "null_space = 'joint_limits' needs joint bounds (joint_low, joint_high); none are finite"
            )
        if self.options.null_space == "clearance" and clearance is None:
            raise ControllerError(
                "null_space = 'clearance' needs a clearance callback clearance(q) -> (U, dU/dq) (a problem's "
                "extras['clearance'], or TSRRT(..., clearance=fn) on a hand-built setup)"
            )
        if clearance is not None and not callable(clearance):
            raise ControllerError(f"the clearance callback must be callable as clearance(q); got {clearance!r}")
        self.clearance = clearance
        self._any_angle = bool(self.angle_mask.any())
        symmetric = bool(np.all(high > 0) and np.array_equal(low, -high))
        self._inv_vmax_dt = 1.0 / (high * self.step) if symmetric else None
        #: the largest joint displacement one command can make [rad]: the bound of "clearance"'s step
        self.null_limit = np.maximum(high, -low) * self.step * self.max_steps
        self.last_sigma_min = math.nan
        self.last_damping = 0.0
        self.commands = 0

    @classmethod
    def from_space_information(
        cls,
        si: Any,
        task_space: TaskSpace,
        options: KinematicControllerOptions | None = None,
        posture: Sequence[float] | FloatArray | None = None,
        clearance: Callable[[FloatArray], tuple[float, Any]] | None = None,
    ) -> KinematicTaskController:
        """The controller for a kinematic ``oc.SpaceInformation`` (control = joint velocities).

        Reads the control bounds, the propagation step, the control durations and, from the
        state space (real-vector and SO2 parts), the joint bounds.
        """
        cspace = si.getControlSpace()
        if not hasattr(cspace, "getBounds"):
            raise ControllerError(
                f"the control space is a {type(cspace).__name__}; joint velocities need a RealVectorControlSpace"
            )
        b = cspace.getBounds()
        low, high, angle = state_bounds(si.getStateSpace())
        n = task_space.n_q
        return cls(
            task_space,
            np.asarray(b.low, dtype=float),
            np.asarray(b.high, dtype=float),
            float(si.getPropagationStepSize()),
            min_steps=max(1, int(si.getMinControlDuration())),
            max_steps=max(1, int(si.getMaxControlDuration()), int(si.getMinControlDuration())),
            joint_low=low[:n],
            joint_high=high[:n],
            angle_mask=angle[:n],
            posture=posture,
            options=options,
            clearance=clearance,
        )

    # ------------------------------------------------------------------ the maths
    def joint_step(self, x: FloatArray, dy: FloatArray) -> FloatArray:
        """``Δq = J#_lam Δy + P Δq_ref`` at state ``x`` for the task displacement ``Δy``."""
        x = np.asarray(x, dtype=float)
        J = np.asarray(self.task_space.jacobian(x), dtype=float)
        w, V = np.linalg.eigh(J @ J.T)  # ascending eigenvalues of A = J J^T = squared singular values of J
        w = np.maximum(w, 0.0)
        s2max = float(w[-1])
        eps = self.options.damping
        lam2 = max(0.0, eps * eps * s2max - float(w[0]))
        self.last_sigma_min = math.sqrt(float(w[0]))
        self.last_damping = math.sqrt(lam2)
        # dq = J^T c + z with c = (A + lam^2 I)^-1 dy - A^+ J z: one O(n) product with J^T for both terms
        coef = V @ ((V.T @ np.asarray(dy, dtype=float)) / np.maximum(w + lam2, 1e-300))
        inv = np.where(w > 1e-12 * max(s2max, 1e-300), 1.0 / np.maximum(w, 1e-300), 0.0)
        if self.options.null_space == "clearance":
            x_pred = np.array(x, dtype=float)
            x_pred[: self.n_q] += J.T @ coef  # where the task step alone would take the joints
            z = self.clearance_step(x_pred, J, V, inv)
        else:
            z = self._null_space_reference(x)
        if z is None:
            return J.T @ coef
        coef -= V @ (inv * (V.T @ (J @ z)))
        z += J.T @ coef
        return z

    def clearance_step(
        self, x_pred: FloatArray, J: FloatArray, V: FloatArray | None = None, inv: FloatArray | None = None
    ) -> FloatArray | None:
        """``dq_ref = -k U g / |g|^2`` of ``"clearance"`` (``g = P dU/dq``, at most :attr:`null_limit`), or None.

        ``U`` and its gradient are taken at ``x_pred``, the state the command's task step alone
        leads to, so that the null-space motion corrects where the task step takes the links (the
        links a step pushes toward a wall are in ``U`` before they touch it); ``J`` is the task
        Jacobian of the command; ``V``, ``inv``: the eigenvectors and inverted eigenvalues of
        ``J J^T`` when the caller has them.
        """
        if self.clearance is None or self.options.null_gain == 0:
            return None
        U, grad = self.clearance_gradient(x_pred)
        return self.projected_descent(U, grad, J, V, inv)

    def window_null_step(self, x_pred: FloatArray, J: FloatArray, first: int) -> FloatArray | None:
        """The ``"clearance"`` step of the joints ``first .. n_q`` alone (the others held), or None.

        ``x_pred``: the state the window's task step alone leads to (:meth:`clearance_step`); ``J``:
        the task Jacobian's columns ``first .. n_q``. For a planner's joint-window commands
        (TSRRT's); the other objectives give None here (window commands have no posture term).
        """
        if self.options.null_space != "clearance" or self.clearance is None or self.options.null_gain == 0:
            return None
        U, grad = self.clearance_gradient(x_pred)
        return self.projected_descent(U, grad[first:], J, limit=self.null_limit[first:])

    def clearance_gradient(self, x: FloatArray) -> tuple[float, FloatArray]:
        """``U`` [m^2] and ``dU/dq`` ``(n_q,)`` [m^2/rad] from the clearance callback (zero without one)."""
        if self.clearance is None:
            return 0.0, np.zeros(self.n_q)
        U, grad = self.clearance(np.asarray(x, dtype=float)[: self.n_q])
        return float(U), np.asarray(grad, dtype=float).reshape(-1)[: self.n_q]

    def projected_descent(
        self,
        U: float,
        grad: FloatArray,
        J: FloatArray,
        V: FloatArray | None = None,
        inv: FloatArray | None = None,
        limit: FloatArray | None = None,
    ) -> FloatArray | None:
        """``-k U g / |g|^2`` with ``g = P grad`` the gradient projected into ``J``'s null space, or None.

        Scaled down uniformly so that no joint moves more than ``limit`` (default :attr:`null_limit`
        of the gradient's joints).
        """
        if not (U > 0 and math.isfinite(U)) or not np.all(np.isfinite(grad)):
            return None
        if V is None or inv is None:
            w, V = np.linalg.eigh(J @ J.T)
            w = np.maximum(w, 0.0)
            inv = np.where(w > 1e-12 * max(float(w[-1]), 1e-300), 1.0 / np.maximum(w, 1e-300), 0.0)
        g = grad - J.T @ (V @ (inv * (V.T @ (J @ grad))))
        gg = float(g @ g)
        if not gg > 0:
            return None
        dq = g * (-self.options.null_gain * U / gg)
        bound = self.null_limit[: len(dq)] if limit is None else limit
        over = float(np.max(np.abs(dq) / bound))
        if over > 1:
            dq /= over
        return dq

    def _null_space_reference(self, x: FloatArray) -> FloatArray | None:
        """``Δq_ref`` of the secondary objective (a new array), or None for ``"none"``."""
        mode = self.options.null_space
        if mode == "none" or self.options.null_gain == 0:
            return None
        err = x[: self.n_q] - self.posture
        if self._any_angle:
            err[self.angle_mask] = np.remainder(err[self.angle_mask] + math.pi, 2 * math.pi) - math.pi
        err *= -self.options.null_gain
        if mode == "joint_limits":
            err *= self._limit_weight
        return err

    def command_for_step(self, dq: FloatArray) -> Command:
        """The joint-velocity command that executes ``Δq`` (see the module docstring)."""
        dt = self.step
        if self._inv_vmax_dt is not None:  # symmetric bounds: |u_i| <= v_i
            ratio = np.abs(dq) * self._inv_vmax_dt  # |dq_i| / (v_i dt): steps needed per joint
        else:
            vmax = np.where(dq >= 0, self.control_high, -self.control_low)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(dq != 0, np.abs(dq) / (np.maximum(vmax, 1e-300) * dt), 0.0)
        need = float(ratio.max(initial=0.0))
        if not math.isfinite(need):  # a non-finite step (a NaN task value or Jacobian): a refusal, not a crash
            raise ControllerError(f"{type(self).__name__}: the joint step is not finite ({dq.tolist()})")
        steps = min(max(int(math.ceil(need - 1e-9)), self.min_steps), self.max_steps)
        u = dq * (1.0 / (steps * dt))
        if need > steps:  # still too fast at the longest duration: scale down, keeping the direction
            u *= steps / need
        np.clip(u, self.control_low, self.control_high, out=u)
        return Command(u, steps)

    def __call__(self, x: FloatArray, target: FloatArray) -> Command:
        """A command moving the task value of ``x`` toward ``target`` (the whole way, to first order)."""
        self.commands += 1
        dy = np.asarray(target, dtype=float) - self.task_space.project(x)
        return self.command_for_step(self.joint_step(x, dy))

    def configuration_command(self, x: FloatArray, x_target: FloatArray) -> Command:
        """A command moving the joints of ``x`` straight toward those of ``x_target`` (C-space steps)."""
        self.commands += 1
        dq = np.asarray(x_target, dtype=float)[: self.n_q] - np.asarray(x, dtype=float)[: self.n_q]
        if self.angle_mask.any():
            dq[self.angle_mask] = np.remainder(dq[self.angle_mask] + math.pi, 2 * math.pi) - math.pi
        return self.command_for_step(dq)

    def parameters(self) -> dict[str, str]:
        """The controller's options as text (for benchmark logs)."""
        return {f.name: str(getattr(self.options, f.name)) for f in fields(self.options)}


def state_bounds(space: Any) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Per-coordinate bounds and angle mask of a space built from real-vector and SO2 parts.

    SO2 coordinates get ``[-pi, pi)`` and are marked as angles; other subspace kinds raise a
    :class:`ControllerError` naming them.
    """
    from ompl import base as ob

    lows: list[float] = []
    highs: list[float] = []
    angle: list[bool] = []

    def walk(s: Any) -> None:
        if isinstance(s, ob.SO2StateSpace):
            lows.append(-math.pi)
            highs.append(math.pi)
            angle.append(True)
        elif isinstance(s, ob.RealVectorStateSpace):
            b = s.getBounds()
            lows.extend(float(v) for v in b.low)
            highs.extend(float(v) for v in b.high)
            angle.extend([False] * int(s.getDimension()))
        elif s.isCompound():
            for i in range(s.getSubspaceCount()):
                walk(s.getSubspace(i))
        else:
            raise ControllerError(
                f"state space '{s.getName()}' ({type(s).__name__}) has no numpy bounds; "
                "supported: SO2StateSpace, RealVectorStateSpace and compound spaces of them"
            )

    walk(space)
    return np.asarray(lows), np.asarray(highs), np.asarray(angle, dtype=bool)
