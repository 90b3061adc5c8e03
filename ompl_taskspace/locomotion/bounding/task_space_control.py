"""The bound's task-space controller: leg torques from desired output accelerations under the contacts.

Every integration step of a bound (:mod:`ompl_taskspace.locomotion.bounding.bound_simulation`)
asks :meth:`TaskSpaceController.torques` for the four leg torques. The controller works on the
constrained dynamics of :mod:`ompl_taskspace.locomotion.bounding.contact_dynamics`: with the mass
matrix ``M``, the bias forces ``h`` (Coriolis, centrifugal, gravity), the actuation matrix ``S``
(the four leg joints), the stance feet's Jacobian ``J_c`` (the ``(x, z)`` rows, world-aligned) and
their ground forces ``lambda``,

    M v' + h = S^T tau + J_c^T lambda,    J_c v' = -J_c' v - K_d J_c v - K_p (p_c - p_a)

(the second line: the stance feet held at their anchors ``p_a``, Baumgarte-stabilised as in the
simulation). The controller asks for desired accelerations ``y''_d`` of outputs ``y`` (Jacobian
``J_y``, drift ``J_y' v``). With a prescribed hip torque ``s`` (the joint ``e_s`` of the stance
hip, or of the hind hip in double stance) the torques ``tau_f`` of the other joints, the
accelerations and the contact forces solve the square system

    [ M    -S_f^T  -J_c^T ] [v']      [ -h + S^T e_s s                        ]
    [ J_c   0       0     ] [tau_f] = [ -J_c' v - K_d J_c v - K_p (p_c - p_a) ]
    [ J_y   0       0     ] [lam]     [ y''_d - J_y' v                        ]

It is solved once for two right-hand sides, ``s = 0`` and ``s = 1``: accelerations, free torques
and contact forces are affine in ``s``, ``sol(s) = sol_0 + s sol_1``. Then ``s`` is chosen:

* **single stance**: the outputs are the stance leg's length ``r = |p_foot - p_hip|`` and the
  other leg's joints; the rotation of the whole robot about its stance foot is left to ``s``,
  which is chosen for the pitch acceleration ``pitch'' = w^2 (pitch* - pitch) - 2 w pitch'``
  (partial feedback linearisation of the pitch). The leg length's acceleration is
  ``r'' = e^T (J_f - J_h) v' + e^T (a_f - a_h) + (|d'|^2 - (e^T d')^2) / r`` with ``d = p_f - p_h``,
  ``e = d / r`` and ``a_f, a_h`` the feet's and hips' accelerations at ``v' = 0``;
* **double stance** (a launch, or the settling at the end of a bound): the body is fully
  actuated, its outputs ``(x, z, pitch)`` track a velocity along the launch direction and a
  level pitch, and ``s`` is the one internal force left: the middle of its friction-safe interval.

In both cases ``s`` is clipped to the interval in which every stance force stays inside the
friction cone (:meth:`TaskSpaceController.friction_interval`), so the controller never asks for a
slip; the torques are finally clipped to the joint limits and simulated by the contact dynamics,
so saturation shows as imperfect tracking, never as unphysical motion. Legs not in stance track
joint targets with the speed-limited critically damped law of :func:`tracking`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.robots.bounding_dog import LEG_JOINTS, PITCH

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
    from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact, ContactDynamics
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

GRAVITY = 9.81


def launch_force_bounds(az: float, mu: float, normals: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """The body's horizontal accelerations ``[ax_lo, ax_hi]`` whose net ground force per unit mass
    ``f = (ax, g + az)`` lies inside the friction cone ``|f . t| <= mu f . n`` about every ground
    normal ``n = (-sin th, cos th)`` (``t = (cos th, sin th)``; ``th`` the ground's slope under a
    foot, uphill toward +x positive). With ``G = g + az`` the two sides of the cone are the linear
    conditions ``ax (cos th + mu sin th) <= G (mu cos th - sin th)`` and
    ``ax (cos th - mu sin th) >= -G (mu cos th + sin th)``; on ground flatter than the cone's
    half-angle they bound ``ax`` above and below:

        -G (mu cos th + sin th) / (cos th - mu sin th) <= ax <= G (mu cos th - sin th) / (cos th + mu sin th)

    On level ground ``|ax| <= mu G``; uphill the forward bound shrinks, downhill the backward one,
    and on a slope steeper than the friction angle the forward bound is negative (the feet cannot
    hold the body still). No ``ax`` at all: ``lo > hi``.
    """
    G = GRAVITY + az
    lo, hi = -math.inf, math.inf
    for nx, nz in normals:
        c, s = nz, -nx  # cos th, sin th of the unit normal (-sin th, cos th)
        # a ax <= b, twice
        for a, b in ((c + mu * s, G * (mu * c - s)), (-(c - mu * s), G * (mu * c + s))):
            if a > 0:
                hi = min(hi, b / a)
            elif a < 0:
                lo = max(lo, b / a)
            elif b < 0:
                return math.inf, -math.inf
    return lo, hi


def tracking(error: float, rate: float, omega: float, max_rate: float, feedforward: float = 0.0) -> float:
    """Speed-limited critically damped tracking: ``y'' = 2 w (sat(w e / 2 + y'_ff) - y')``.

    Far from the target the commanded rate saturates at ``max_rate``; near it this is the
    critically damped PD ``y'' = w^2 e - 2 w (y' - y'_ff)`` around the feedforward rate ``y'_ff``.
    """
    want = min(max(0.5 * omega * error + feedforward, -max_rate), max_rate)
    return 2.0 * omega * (want - rate)


class TaskSpaceController:
    """Leg torques of the planar bounding dog from task-space outputs under its contacts (module docstring).

    Args:
        robot: The planar bounding dog (its leg joints' efforts are the torque limits).
        contact: Its contact dynamics (foot and hip frames, friction, constraint stabilisation).
        options: Primitive options (gains, speed limits, friction margin).

    Attributes:
        tau_max: Torque limits of the four leg joints (hind hip, hind knee, front hip, front knee) [N m].
    """

    def __init__(self, robot: Robot, contact: ContactDynamics, options: BoundOptions) -> None:
        import pinocchio as pin

        self._pin = pin
        self.options = options
        self.contact = contact
        self.model = robot.model
        self.data = self.model.createData()
        n = robot.n_dofs
        self.nq = n
        self.tau_max = np.array([robot.dofs[i].effort for i in range(3, n)])
        self._S = np.zeros((n, 4))
        self._S[3:, :] = np.eye(4)
        self._E = np.eye(n)
        self._lower = np.tril_indices(n, -1)

    def torques(
        self,
        q: FloatArray,
        v: FloatArray,
        stance: tuple[Contact, ...],
        targets: dict[str, tuple[float, float]],
        push: dict[str, float],
        pitch_target: float,
        fixed: frozenset[str] = frozenset(),
        launch: tuple[float, float] = (0.0, 0.0),
        fast: frozenset[str] = frozenset(),
    ) -> tuple[FloatArray, dict[str, float]]:
        """Leg torques of the task-space controller (module docstring).

        With one stance leg, its length's rate tracks ``push[leg]`` (an output of the task-space
        controller) and its hip torque controls the body pitch; with two (a launch), the body's
        velocity tracks ``launch`` and its pitch the target; every other leg tracks its joint
        targets.

        Args:
            q, v: State.
            stance: The pushing contacts (empty: no stance output).
            targets: Joint targets ``leg -> (hip, knee)`` of joint-tracked legs.
            push: Desired extension speed of each stance leg [m/s] (0: hold the length).
            pitch_target: Desired body pitch [rad].
            launch: ``(speed [m/s], direction from the vertical [rad])`` of a double-stance launch.
            fast: Joint-tracked legs tracked at ``lift_omega`` instead of ``joint_omega`` (lifting feet).
            fixed: Joint-tracked legs whose foot target is fixed in the world: their joint-rate
                command gets the feedforward ``J_leg^-1 (-J_base v_base)`` that holds the foot still
                in the world while the body moves (so a landing foot has no ground speed).

        Returns:
            Clipped torques (4,) and the length of each stance leg ``leg -> r`` [m].
        """
        pin = self._pin
        model, data = self.model, self.data
        n = self.nq
        M = pin.crba(model, data, q)
        M[self._lower] = M.T[self._lower]  # crba fills the upper triangle
        hvec = pin.nle(model, data, q, v)
        rows: list[FloatArray] = []
        rhs: list[float] = []
        if stance or fixed:
            pin.forwardKinematics(model, data, q, v, np.zeros(n))
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
        self._joint_rows(q, v, targets, fixed, fast, rows, rhs)
        tau = np.zeros(4)
        lengths, prescribed, Jc_rows, c_rhs, pitch_acc = self._stance_rows(
            q, v, stance, push, pitch_target, launch, tau, rows, rhs
        )
        free = [k for k in range(4) if k not in prescribed]
        nf, nc = len(free), 2 * len(stance)
        size = n + nf + nc
        A = np.zeros((size, size))
        A[:n, :n] = M
        A[:n, n : n + nf] = -self._S[:, free]
        b = np.zeros((size, 2))  # right-hand sides for servo torque 0 and for a unit servo torque
        b[:n, 0] = -hvec
        b[:n, 1] = self._S @ tau
        row = n
        if stance:
            Jc = np.vstack(Jc_rows)
            A[:n, n + nf :] = -Jc.T
            A[row : row + nc, :n] = Jc
            b[row : row + nc, 0] = np.concatenate(c_rhs)
            row += nc
        A[row:, :n] = np.array(rows)
        b[row:, 0] = rhs
        try:
            sol = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            sol = np.linalg.lstsq(A, b, rcond=None)[0]
        if not stance:
            tau[free] = sol[n : n + nf, 0]
            return np.clip(tau, -self.tau_max, self.tau_max), lengths
        # accelerations and contact forces are affine in the prescribed hip torque s:
        # sol(s) = sol_0 + s sol_1; s is chosen (pitch control, or the middle of the safe interval)
        # and clipped to the interval that keeps every stance force inside the friction cone (with
        # a safety factor) before it is applied: the controller never asks for a slip
        lo, hi = self.friction_interval(sol[n + nf :, 0], sol[n + nf :, 1], stance)
        if len(stance) == 2:
            servo = 0.5 * (lo + hi)
        else:
            gain = sol[PITCH, 1]
            servo = (pitch_acc - sol[PITCH, 0]) / gain if abs(gain) > 1e-12 else 0.0
            servo = min(max(servo, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        tau *= servo
        tau[free] = sol[n : n + nf, 0] + servo * sol[n : n + nf, 1]
        return np.clip(tau, -self.tau_max, self.tau_max), lengths

    def _joint_rows(
        self,
        q: FloatArray,
        v: FloatArray,
        targets: dict[str, tuple[float, float]],
        fixed: frozenset[str],
        fast: frozenset[str],
        rows: list[FloatArray],
        rhs: list[float],
    ) -> None:
        """Append the joint-tracking outputs ``q_j'' = tracking(...)`` of the joint-tracked legs.

        A leg whose foot target is fixed in the world gets the joint-rate feedforward that cancels
        the foot's velocity from the base motion: with the foot Jacobian's ``(x, z)`` rows split into
        base columns ``J_b`` and the leg's own 2 x 2 block ``J_l``, ``q_l'_ff = J_l^-1 (-J_b v_b)``
        (skipped when ``J_l`` is near singular).
        """
        pin = self._pin
        o = self.options
        wj = o.joint_omega
        E = self._E
        rf = pin.LOCAL_WORLD_ALIGNED
        for leg, (th, tk) in targets.items():
            ij = LEG_JOINTS[leg]
            ff = (0.0, 0.0)
            if leg in fixed:
                J = pin.getFrameJacobian(self.model, self.data, self.contact.foot_id[leg], rf)
                a, b_, c, d_ = J[0, ij[0]], J[0, ij[1]], J[2, ij[0]], J[2, ij[1]]
                det = a * d_ - b_ * c
                if abs(det) > 2e-3:
                    wx = -(J[0, 0] * v[0] + J[0, 1] * v[1] + J[0, 2] * v[2])
                    wz = -(J[2, 0] * v[0] + J[2, 1] * v[1] + J[2, 2] * v[2])
                    ff = ((d_ * wx - b_ * wz) / det, (a * wz - c * wx) / det)
            w = o.lift_omega if leg in fast else wj
            for idx, tgt, f in zip(ij, (th, tk), ff, strict=True):
                rows.append(E[idx])
                rhs.append(tracking(tgt - q[idx], v[idx], w, o.joint_speed, f))

    def _frame(self, fid: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(x, z)`` rows of a frame's Jacobian, its acceleration at ``v' = 0`` and its position."""
        pin = self._pin
        rf = pin.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(self.model, self.data, fid, rf)[[0, 2]]
        a0 = pin.getFrameClassicalAcceleration(self.model, self.data, fid, rf).linear[[0, 2]]
        return J, a0, self.data.oMf[fid].translation[[0, 2]]

    def _stance_rows(
        self,
        q: FloatArray,
        v: FloatArray,
        stance: tuple[Contact, ...],
        push: dict[str, float],
        pitch_target: float,
        launch: tuple[float, float],
        tau: FloatArray,
        rows: list[FloatArray],
        rhs: list[float],
    ) -> tuple[dict[str, float], list[int], list[FloatArray], list[FloatArray], float]:
        """Append the stance outputs and build the contact rows (module docstring).

        Marks the prescribed hip torque's joint with 1 in ``tau``.

        Returns:
            The stance legs' lengths, the prescribed joints (indices into the four torques), the
            stance feet's Jacobian rows and constraint right-hand sides, and the desired pitch
            acceleration.
        """
        o = self.options
        E = self._E
        lengths: dict[str, float] = {}
        prescribed: list[int] = []
        Jc_rows: list[FloatArray] = []
        c_rhs: list[FloatArray] = []
        pitch_acc = 0.0
        if not stance:
            return lengths, prescribed, Jc_rows, c_rhs, pitch_acc
        kp, kd = self.contact.baumgarte
        double = len(stance) == 2
        # single stance: the stance hip torque s controls the body pitch: the pitch acceleration
        # is affine in s (solved by torques), so s is chosen for pitch'' = w^2 (pitch* - pitch) - 2 w pitch'
        # (partial feedback linearisation of the pitch), then limited to the torques that keep
        # the stance force inside the friction cone.
        # double stance (a launch): the body is fully actuated; its velocity tracks the push
        # speed along the launch direction and its pitch the target; the hind hip torque (the
        # one free internal force) is set to the middle of the friction-safe interval.
        wp = o.pitch_omega
        pitch_acc = wp * wp * (pitch_target - q[PITCH]) - 2 * wp * v[PITCH]
        for c in stance:
            Jf, af, pf = self._frame(self.contact.foot_id[c.leg])
            Jh, ah, ph = self._frame(self.contact.hip_id[c.leg])
            # leg length r = |p_f - p_h|: r'' = u^T (J_f - J_h) v' + u^T (a_f - a_h) + (|d'|^2 - (u^T d')^2) / r
            d = pf - ph
            length = float(np.hypot(d[0], d[1]))
            lengths[c.leg] = length
            Jc_rows.append(Jf)
            c_rhs.append(-af - kd * (Jf @ v) - kp * (pf - np.array(c.anchor)))
            if double:
                continue
            uvec = d / length
            Jd = Jf - Jh
            dd = Jd @ v
            drift_r = float(uvec @ (af - ah) + (dd @ dd - (uvec @ dd) ** 2) / length)
            rows.append(uvec @ Jd)
            # the extension speed fades to zero over the last 2 cm before full extension (where the
            # knee would have to spin ever faster)
            want = push[c.leg] * min(max((o.r_max + 0.005 - length) / 0.02, 0.0), 1.0)
            acc = min(max(o.push_gain * (want - float(uvec @ dd)), -o.push_accel), o.push_accel)
            rhs.append(acc - drift_r)
            hip = LEG_JOINTS[c.leg][0] - 3
            tau[hip] = 1.0
            prescribed.append(hip)
        if double:
            speed, beta = launch
            gain = o.launch_gain if abs(beta - 0.5 * math.pi) > 1e-9 else o.settle_gain
            # body accelerations of the launch, bounded so that the net ground force (about
            # m (a + g)) points inside the friction cone with margin, and never pulls down
            mu = o.friction_margin * self.contact.friction
            az = min(max(gain * (speed * math.cos(beta) - v[1]), -0.8 * GRAVITY), o.launch_accel)
            ax_lo, ax_hi = launch_force_bounds(az, 0.8 * mu, [c.normal for c in stance])
            ax = min(max(gain * (speed * math.sin(beta) - v[0]), ax_lo), ax_hi)
            for idx, rate in (
                (0, ax),
                (1, az),
                (PITCH, wp * wp * (pitch_target - q[PITCH]) - 2 * wp * v[PITCH]),
            ):
                rows.append(E[idx])
                rhs.append(rate)
            tau[0] = 1.0
            prescribed.append(0)
        return lengths, prescribed, Jc_rows, c_rhs, pitch_acc

    def friction_interval(self, lam0: FloatArray, lam1: FloatArray, stance: tuple[Contact, ...]) -> tuple[float, float]:
        """The hip torques ``s`` (within the torque limit) keeping ``lambda_0 + s lambda_1`` in the cones.

        Each stance force's normal and tangential parts ``f_n = f . n``, ``f_t = f . t`` are affine
        in ``s``; the cone ``|f_t| <= mu' f_n`` (``mu'`` the friction coefficient times
        ``friction_margin``) is the two conditions ``mu' f_n -+ f_t >= 0``, each ``a0 + a1 s >= 0``:
        a lower bound on ``s`` when ``a1 > 0``, an upper one when ``a1 < 0``.
        """
        o = self.options
        mu = o.friction_margin * self.contact.friction
        lo, hi = -float(self.tau_max[0]), float(self.tau_max[0])
        for k, c in enumerate(stance):
            nx, nz = c.normal
            f0 = lam0[2 * k : 2 * k + 2]
            f1 = lam1[2 * k : 2 * k + 2]
            fn0, fn1 = f0[0] * nx + f0[1] * nz, f1[0] * nx + f1[1] * nz
            ft0, ft1 = f0[0] * nz - f0[1] * nx, f1[0] * nz - f1[1] * nx
            # mu fn - ft >= 0 and mu fn + ft >= 0, each a0 + a1 s >= 0
            for a0, a1 in ((mu * fn0 - ft0, mu * fn1 - ft1), (mu * fn0 + ft0, mu * fn1 + ft1)):
                if abs(a1) < 1e-12:
                    continue
                bound = -a0 / a1
                if a1 > 0:
                    lo = max(lo, bound)
                else:
                    hi = min(hi, bound)
        return lo, hi
