"""The bound's task-space controller: leg torques from desired output accelerations under the contacts.

Every control step of a bound (:mod:`ompl_taskspace.locomotion.bounding.bound_simulation`: every
``control_every`` integration steps, and the step after a contact event) asks
:meth:`TaskSpaceController.torques` for the four leg torques, held until the next control step (a
zero-order hold, ``torques(hold=True)``). The controller works on the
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
  (partial feedback linearisation of the pitch), or, in the catch of a chaining bound, for the
  least-squares compromise between that and a forward acceleration that keeps the launch's
  forward speed (:meth:`TaskSpaceController._catch_servo`). The leg length's acceleration is
  ``r'' = e^T (J_f - J_h) v' + e^T (a_f - a_h) + (|d'|^2 - (e^T d')^2) / r`` with ``d = p_f - p_h``,
  ``e = d / r`` and ``a_f, a_h`` the feet's and hips' accelerations at ``v' = 0``;
* **double stance** (a launch, or the settling at the end of a bound): the body is fully
  actuated, its outputs ``(x, z, pitch)`` track a velocity along the launch direction and a
  level pitch, and ``s`` is the one internal force left: the middle of its friction-safe interval.

In both cases ``s`` is clipped to the interval in which every stance force stays inside the
friction cone (:meth:`TaskSpaceController.friction_interval`), so the controller never asks for a
slip; the torques are finally clipped to the joint limits and simulated by the contact dynamics,
so saturation shows as imperfect tracking, never as unphysical motion. Legs not in stance track
joint targets with the speed-limited critically damped law of :func:`tracking`, but for the landing
feet of chaining bounds, whose outputs are their world positions: each is steered into its
touchdown point with the velocity whose impact impulse (the contact dynamics' impact map) is
normal to the ground (:meth:`TaskSpaceController._touchdown_rows`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.locomotion.bounding.contact_dynamics import solve
from ompl_taskspace.robots.bounding_dog import LEG_JOINTS, PITCH

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
    from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact, ContactDynamics
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

GRAVITY = 9.81
#: shortest time-to-go of a landing foot's cubic [s] (its gains 6 / tau^2, 4 / tau stay stable at the 4 ms step)
TOUCHDOWN_TAU = 0.02
#: largest world acceleration of a landing foot [m/s^2] (the cubic's, scaled down beyond it)
TOUCHDOWN_ACCEL = 100.0
#: deceleration [m/s^2] a landing foot's approach speed allows for: at a distance ``D`` from its point it is at most
#: ``|v_td| + sqrt(2 TOUCHDOWN_BRAKE D)`` (and the swing speed), the speed it can still brake from to ``v_td``
TOUCHDOWN_BRAKE = 25.0
#: share of the friction coefficient whose cone a landing foot's impulse is kept in, near the ground
TOUCHDOWN_CONE_SHARE = 0.5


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


def landing_inertia(M: FloatArray, Jf: FloatArray, Jc: FloatArray | None) -> FloatArray:
    """The landing foot's inverse inertia ``G`` (2 x 2) of the impact map (:func:`impact_free_velocity`).

    ``G = Jf M^-1 Jf^T`` without stance feet, else the Schur complement ``G = K_ff - K_fs K_ss^-1 K_sf``
    of ``K = [Jc; Jf] M^-1 [Jc; Jf]^T`` (the stance feet ``Jc`` kept in contact).
    """
    if Jc is None:
        return Jf @ solve(M, np.ascontiguousarray(Jf.T))
    J = np.vstack((Jc, Jf))
    K = J @ solve(M, np.ascontiguousarray(J.T))
    k = Jc.shape[0]
    return K[k:, k:] - K[k:, :k] @ solve(K[:k, :k], np.ascontiguousarray(K[:k, k:]))


def impact_free_velocity(
    M: FloatArray,
    Jf: FloatArray,
    Jc: FloatArray | None,
    normal: tuple[float, float],
    speed: float,
    G: FloatArray | None = None,
) -> tuple[float, float]:
    """The velocity ``v_td`` of a landing foot whose impact impulse is normal to the ground [m/s].

    The perfectly inelastic impact map ``M (v+ - v-) = J^T Lambda``, ``J v+ = 0`` gives the landing
    foot (its ``(x, z)`` Jacobian rows ``Jf``; the stance feet ``Jc``, at rest, kept in contact) the
    impulse ``Lambda = -G^-1 v_f``, ``G`` its inverse inertia: ``G = Jf M^-1 Jf^T`` without stance
    feet, else the Schur complement ``G = K_ff - K_fs K_ss^-1 K_sf`` of ``K = [Jc; Jf] M^-1 [Jc; Jf]^T``.
    ``Lambda = lambda n`` for ``v_td = -lambda G n``; ``lambda = speed / (n^T G n)`` makes the speed into
    the ground ``-v_td . n`` equal ``speed``.

    Args:
        M: Joint-space mass matrix (symmetric, full).
        Jf: The landing foot's ``(x, z)`` Jacobian rows (2, n).
        Jc: The stance feet's rows (2 k, n), or None.
        normal: The ground's unit normal ``(n_x, n_z)`` at the touchdown point.
        speed: Speed into the ground [m/s].
        G: The foot's inverse inertia if already computed (:func:`landing_inertia`).
    """
    if G is None:
        G = landing_inertia(M, Jf, Jc)
    nx, nz = normal
    gx, gz = G[0, 0] * nx + G[0, 1] * nz, G[1, 0] * nx + G[1, 1] * nz
    scale = speed / (nx * gx + nz * gz)
    return -scale * gx, -scale * gz


def impact_cone_velocity(
    G: FloatArray, normal: tuple[float, float], v: tuple[float, float], mu: float, speed: float
) -> tuple[float, float]:
    """The landing foot velocity nearest ``v`` whose impact impulse lies in the friction cone ``mu`` [m/s].

    The impact stops the foot with the impulse ``Lambda = -G^-1 v_f`` (``G`` its inverse inertia,
    :func:`landing_inertia`). ``Lambda`` lies in the cone spanned by ``n + mu t`` and ``n - mu t``
    (``n`` the ground normal, ``t = (n_z, -n_x)`` its tangent) exactly when ``v_f`` lies in the cone
    spanned by ``w+ = -G (n + mu t)`` and ``w- = -G (n - mu t)`` (the image of a cone under a linear
    map): ``v`` itself when ``v = a w+ + b w-`` with ``a, b >= 0``, else its projection onto the nearer
    edge ray. A speed into the ground ``-v . n`` below ``speed`` is raised to it along the same ray
    (along ``-G n``, the impact-free direction, if the projection is 0).
    """
    nx, nz = normal
    tx, tz = nz, -nx
    g00, g01, g10, g11 = G[0, 0], G[0, 1], G[1, 0], G[1, 1]
    edges = []
    for s in (mu, -mu):
        ex, ez = nx + s * tx, nz + s * tz
        edges.append((-(g00 * ex + g01 * ez), -(g10 * ex + g11 * ez)))
    (px, pz), (mx, mz) = edges
    vx, vz = float(v[0]), float(v[1])
    det = px * mz - mx * pz
    a, b = (vx * mz - mx * vz) / det, (px * vz - pz * vx) / det  # v = a w+ + b w-
    if min(a, b) < 0.0:
        best = None
        for ex, ez in edges:
            k = max((vx * ex + vz * ez) / (ex * ex + ez * ez), 0.0)
            c = (k * ex, k * ez)
            d = math.hypot(vx - c[0], vz - c[1])
            if best is None or d < best[0]:
                best = (d, c)
        assert best is not None
        vx, vz = best[1]
    vn = -(vx * nx + vz * nz)
    if vn < speed:
        if vn > 1e-9:
            vx, vz = vx * speed / vn, vz * speed / vn
        else:
            gx, gz = g00 * nx + g01 * nz, g10 * nx + g11 * nz
            k = speed / (nx * gx + nz * gz)
            vx, vz = -k * gx, -k * gz
    return vx, vz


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
        # np.clip's ufunc without np.clip's wrapper (the same ufunc: the same bits)
        self._neg_tau_max = -self.tau_max
        self._clip = np._core.umath.clip  # type: ignore[attr-defined]
        self._zero = np.zeros(n)
        self._free_cache: dict[tuple[int, ...], tuple[list[int], FloatArray]] = {}
        # frame placements' translations as views of the data's storage, which updateFramePlacements
        # rewrites in place: taken once, they read every step's positions (fid -> (x, y, z))
        self._translation = {
            fid: self.data.oMf[fid].translation for fid in (*contact.foot_id.values(), *contact.hip_id.values())
        }
        self._lwa = pin.LOCAL_WORLD_ALIGNED
        # the parts of the system that depend on its layout only (torques), built once per layout
        self._layouts: dict[tuple[tuple[int, ...], int, tuple[int, ...]], tuple[FloatArray, FloatArray, list[int]]] = {}
        self._held: tuple[FloatArray, dict[str, float]] | None = None  # the last torques (``torques(hold=True)``)
        self._period = options.control_every * options.integration_step  # the control period [s]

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
        forward: float | None = None,
        touchdown: dict[str, tuple[float, float, float, tuple[float, float]]] | None = None,
        hold: bool = False,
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
            forward: In a single stance, the forward body speed [m/s] the hip torque regulates
                (with the pitch, weighted by ``catch_pitch_weight``); None: the pitch alone.
            fixed: Joint-tracked legs whose foot target is fixed in the world: their joint-rate
                command gets the feedforward ``J_leg^-1 (-J_base v_base)`` that holds the foot still
                in the world while the body moves (so a landing foot has no ground speed).
            touchdown: Landing feet tracked in the world (chaining bounds), ``leg -> (x_td, z_td,
                time left [s], ground normal)``: their outputs are the foot's world position, along
                the line that meets the ground at ``(x_td, z_td)`` with the impact-free velocity
                (:meth:`_touchdown_rows`).
            hold: Return the last call's torques and lengths, the other arguments unused: between two
                control steps of a control period the torques are held (a zero-order hold,
                ``BoundOptions.control_every``). The first call computes them whatever ``hold`` says.

        Returns:
            Clipped torques (4,) and the length of each stance leg ``leg -> r`` [m].
        """
        if hold and self._held is not None:
            return self._held
        self._held = held = self._torques(
            q, v, stance, targets, push, pitch_target, fixed, launch, fast, forward, touchdown
        )
        return held

    def _torques(
        self,
        q: FloatArray,
        v: FloatArray,
        stance: tuple[Contact, ...],
        targets: dict[str, tuple[float, float]],
        push: dict[str, float],
        pitch_target: float,
        fixed: frozenset[str],
        launch: tuple[float, float],
        fast: frozenset[str],
        forward: float | None,
        touchdown: dict[str, tuple[float, float, float, tuple[float, float]]] | None,
    ) -> tuple[FloatArray, dict[str, float]]:
        """:meth:`torques` computed (its arguments)."""
        pin = self._pin
        model, data = self.model, self.data
        n = self.nq
        # crba's binding returns M with its lower triangle filled from the upper: symmetric
        M = pin.crba(model, data, q)
        hvec = pin.nle(model, data, q, v)
        if stance or fixed or touchdown:
            pin.forwardKinematics(model, data, q, v, self._zero)
            pin.computeJointJacobians(model, data)  # at the placements forwardKinematics just computed
            pin.updateFramePlacements(model, data)
        ql, vl = q.tolist(), v.tolist()
        # the outputs' rows of the system: a joint index (the row e_j, joint tracking) or a row vector
        rows: list[int | FloatArray] = []
        rhs: list[float] = []
        self._joint_rows(ql, vl, targets, fixed, fast, rows, rhs)
        lengths, prescribed, Jc, c_rhs, pitch_acc = self._stance_rows(
            q, v, ql, vl, stance, push, pitch_target, launch, rows, rhs
        )
        if touchdown:
            self._touchdown_rows(M, v, Jc, touchdown, rows, rhs)
        nc = 2 * len(stance)
        A0, b0, free = self._layout(prescribed, nc, rows)
        nf = len(free)
        A = A0.copy()
        A[:n, :n] = M
        b = b0.copy()  # right-hand sides for servo torque 0 and for a unit servo torque
        b[:n, 0] = -hvec
        if Jc is not None:  # stance
            A[:n, n + nf :] = -Jc.T
            A[n : n + nc, :n] = Jc
        row = n + nc
        for r in rows:
            if not isinstance(r, int):  # (the joint rows e_j are in the layout)
                A[row, :n] = r
            row += 1
        b[n:, 0] = c_rhs + rhs
        try:
            sol = solve(A, b)
        except np.linalg.LinAlgError:
            sol = np.asarray(np.linalg.lstsq(A, b, rcond=None)[0], dtype=float)
        tau = [0.0] * 4
        sl = sol.tolist()
        if not stance:
            for k, (t0, _) in zip(free, sl[n : n + nf], strict=True):
                tau[k] = t0
            return self._clip(np.array(tau), self._neg_tau_max, self.tau_max), lengths
        # accelerations and contact forces are affine in the prescribed hip torque s:
        # sol(s) = sol_0 + s sol_1; s is chosen (pitch control, or the middle of the safe interval)
        # and clipped to the interval that keeps every stance force inside the friction cone (with
        # a safety factor) before it is applied: the controller never asks for a slip
        lam = sl[n + nf :]
        lo, hi = self.friction_interval([f[0] for f in lam], [f[1] for f in lam], stance)
        if len(stance) == 2:
            servo = 0.5 * (lo + hi)
        elif forward is not None:
            servo = self._catch_servo(sol, forward, float(v[0]), pitch_acc)
            servo = min(max(servo, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        else:
            gain = float(sol[PITCH, 1])
            servo = (pitch_acc - float(sol[PITCH, 0])) / gain if abs(gain) > 1e-12 else 0.0
            servo = min(max(servo, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        for k in prescribed:
            tau[k] = servo
        for k, (t0, t1) in zip(free, sl[n : n + nf], strict=True):  # tau_f(s) = tau_f0 + s tau_f1
            tau[k] = t0 + servo * t1
        return self._clip(np.array(tau), self._neg_tau_max, self.tau_max), lengths

    def _catch_servo(self, sol: FloatArray, forward: float, vx: float, pitch_acc: float) -> float:
        """Hip torque [N m] of a single-stance catch that keeps the forward speed ``forward`` [m/s].

        The base's forward and pitch accelerations are affine in ``s``: ``x''(s) = a_0 + a_1 s``,
        ``pitch''(s) = p_0 + p_1 s``; the least-squares ``s`` of the two wishes
        ``x''_d = launch_gain (forward - x')`` and ``pitch''_d`` with weight ``w`` on the pitch
        (``catch_pitch_weight`` [m]) is ``s = (a_1 (x''_d - a_0) + w^2 p_1 (pitch''_d - p_0)) /
        (a_1^2 + w^2 p_1^2)``. (The caller clips it to the friction-safe interval.)
        """
        o = self.options
        ax = o.launch_gain * (forward - vx)
        a0, a1 = float(sol[0, 0]), float(sol[0, 1])
        p0, p1 = float(sol[PITCH, 0]), float(sol[PITCH, 1])
        w2 = o.catch_pitch_weight**2
        den = a1 * a1 + w2 * p1 * p1
        if den < 1e-24:
            return 0.0
        return (a1 * (ax - a0) + w2 * p1 * (pitch_acc - p0)) / den

    def _touchdown_rows(
        self,
        M: FloatArray,
        v: FloatArray,
        Jc: FloatArray | None,
        touchdown: dict[str, tuple[float, float, float, tuple[float, float]]],
        rows: list[int | FloatArray],
        rhs: list[float],
    ) -> None:
        """Append the world-position outputs of landing feet (chaining bounds).

        A foot meeting the ground with velocity ``v_f`` (the stance feet at rest) gets the impulse
        of the perfectly inelastic impact map (the one the contact dynamics applies); it is along the
        ground normal, inside every friction cone however small the friction, for the velocity
        ``v_td`` of :func:`impact_free_velocity` (speed into the ground ``touchdown_speed``). The
        foot is steered onto it by the cubic that goes from
        its present position and velocity ``(p, p')`` to ``(p_1, v_td)`` in the time ``tau`` left
        (re-planned every step, a time-to-go law): ``p'' = (6 (p_1 - p) - (4 p' + 2 v_td) tau) / tau^2``,
        ``p_1`` the touchdown point; once less than ``TOUCHDOWN_TAU`` is left, ``tau = TOUCHDOWN_TAU``
        and ``p_1`` the point of the line ``p_td + v_td (t - t_td)`` that much later (the foot goes on
        into the ground at ``v_td`` if the ground is not there yet), kept on the leg's reachable annulus
        ``r_min <= |p_1 - p_hip| <= r_max`` about where the hip will be then (``p_hip + p_hip' tau``, less
        ``g tau^2 / 2`` in flight). The time-to-go is at least ``1.5 D / (joint_speed r_touchdown)``, ``D`` the
        foot's distance to ``p_1``: the cubic from rest covers ``D`` with a peak speed ``1.5 D / tau``, here at
        most the speed of a leg of the touchdown length turning at the joint tracking's largest commanded
        rate (a plan due at once, a foot 10-15 cm behind it, asked for several metres per second: the hip
        rate left its bound), and, since this floor is re-evaluated every step (a plan due at once stays
        due), at least ``1.5 D / (|v_td| + sqrt(2 TOUCHDOWN_BRAKE D))``: the speed the cubic asks for then
        shrinks with the distance like a braking curve, to about ``v_td`` at the point (with the swing
        speed alone it was the same at every distance: a foot 6 cm behind a plan due at once cruised at
        about 2 m/s into the ground). The cubic's acceleration is scaled down to at most
        ``TOUCHDOWN_ACCEL`` (a foot far behind its plan would otherwise whip its knee past the joint-rate
        bound).

        Near the ground the landing velocity is made admissible where the foot actually lands: with the
        foot's clearance ``g`` above the terrain (:meth:`Terrain.closest` at the foot, its normal ``n_l``
        there, not the plan's) and its speed into it ``s = -p_f' . n_l``, once the contact is less than
        ``TOUCHDOWN_TAU`` away (``g < TOUCHDOWN_TAU s``), the velocity the cubic's acceleration would
        reach at contact, ``w = p_f' + p_f'' t_c`` (``t_c = g / s``, at least a control period, over which
        the torques of this acceleration are held: ``control_every`` integration steps), is replaced by the
        nearest one whose impulse lies in the friction cone of ``TOUCHDOWN_CONE_SHARE`` times the
        friction coefficient (:func:`impact_cone_velocity`, at least ``touchdown_speed`` into the
        ground): ``p_f'' += (w* - w) / t_c``. A plan re-planned from the body's motion can be late or
        its point off the terrain the foot meets first (a hind foot landing on a rising ramp while still
        swinging forward: too shallow a descent, its impulse outside the cone); the correction changes
        the velocity at contact least, and not at all when it is admissible. The output is the foot's
        world acceleration, ``p_f'' = J_f v' + a_f`` with its drift ``a_f`` (its acceleration at ``v' = 0``).
        """
        o = self.options
        # M is symmetric (crba's binding fills its lower triangle from the upper), so the full matrix
        # built from the upper triangle, np.triu(M) + np.triu(M, 1).T, is M + 0.0 entry by entry
        # (either sum turns a negative zero positive)
        Ms = M + 0.0
        swing = o.joint_speed * o.r_touchdown  # the foot speed of the joint tracking's fastest turn [m/s]
        for leg, (x_td, z_td, t_left, normal) in touchdown.items():
            Jf, af, pf = self._frame(self.contact.foot_id[leg])
            G = landing_inertia(Ms, Jf, Jc)
            vtx, vtz = impact_free_velocity(Ms, Jf, Jc, normal, o.touchdown_speed, G)
            tau = max(t_left, TOUCHDOWN_TAU)
            late = tau - t_left  # how far past the touchdown point the target lies on the line [s]
            px, pz = x_td + vtx * late, z_td + vtz * late
            # kept on the leg's reachable annulus about where the hip will be then (ballistic in flight)
            Jh, ph = self._jacobian_position(self.contact.hip_id[leg])
            hvx, hvz = (Jh @ v).tolist()
            fall = 0.5 * GRAVITY * tau * tau if Jc is None else 0.0
            hx, hz = ph[0] + hvx * tau, ph[1] + hvz * tau - fall
            dx, dz = px - hx, min(pz - hz, -1e-3)
            d = math.hypot(dx, dz)
            k_r = min(max(d, o.r_min), o.r_max) / d
            px, pz = hx + k_r * dx, hz + k_r * dz
            vfx, vfz = (Jf @ v).tolist()
            # a foot far from its target (a plan due at once) gets the time to reach it at a bounded speed
            # (the approach speed bounded by the swing and by the braking curve to v_td)
            D = math.hypot(px - pf[0], pz - pf[1])
            tau = max(tau, 1.5 * D / min(swing, math.hypot(vtx, vtz) + math.sqrt(2.0 * TOUCHDOWN_BRAKE * D)))
            ax = (6.0 * (px - pf[0]) - (4.0 * vfx + 2.0 * vtx) * tau) / (tau * tau)
            az = (6.0 * (pz - pf[1]) - (4.0 * vfz + 2.0 * vtz) * tau) / (tau * tau)
            cap = min(1.0, TOUCHDOWN_ACCEL / max(math.hypot(ax, az), 1e-12))
            ax, az = cap * ax, cap * az
            # near the ground: the velocity at contact moved into the impulse's friction cone there
            surface = self.contact.terrain.closest(pf[0], pf[1])
            gap = surface.distance - self.contact.foot_radius
            nlx, nlz = surface.normal
            into = -(vfx * nlx + vfz * nlz)
            if into > 0.0 and gap < TOUCHDOWN_TAU * into:
                tc = max(gap / into, self._period)
                wx, wz = vfx + ax * tc, vfz + az * tc
                mu = TOUCHDOWN_CONE_SHARE * self.contact.friction
                sx, sz = impact_cone_velocity(G, surface.normal, (wx, wz), mu, o.touchdown_speed)
                ax, az = ax + (sx - wx) / tc, az + (sz - wz) / tc
                cap = min(1.0, TOUCHDOWN_ACCEL / max(math.hypot(ax, az), 1e-12))
                ax, az = cap * ax, cap * az
            rows.append(Jf[0])
            rhs.append(ax - af[0])
            rows.append(Jf[1])
            rhs.append(az - af[1])

    def _layout(
        self, prescribed: list[int], nc: int, rows: list[int | FloatArray]
    ) -> tuple[FloatArray, FloatArray, list[int]]:
        """The system's parts that depend on its layout only, built once per layout (cached).

        The layout is the prescribed joints, the number of contact rows ``nc`` and which output
        rows are joint rows ``e_j`` (and of which joint). Returns the matrix with the columns
        ``-S_f^T`` and the joint rows' ones (zero elsewhere), the right-hand sides with the unit
        servo torque's ``S^T e_s`` (zero elsewhere), and the free torques' indices.
        """
        key = (tuple(prescribed), nc, tuple(r if isinstance(r, int) else -1 for r in rows))
        cached = self._layouts.get(key)
        if cached is None:
            n = self.nq
            free, minus_s = self._free_columns(prescribed)
            nf = len(free)
            size = n + nf + nc
            A = np.zeros((size, size))
            A[:n, n : n + nf] = minus_s
            for row, r in enumerate(key[2], start=n + nc):
                if r >= 0:
                    A[row, r] = 1.0
            b = np.zeros((size, 2))
            for k in prescribed:  # S^T e_s: the unit servo torque on each prescribed joint
                b[3 + k, 1] = 1.0
            cached = self._layouts[key] = (A, b, free)
        return cached

    def _free_columns(self, prescribed: list[int]) -> tuple[list[int], FloatArray]:
        """The torques not prescribed and the columns ``-S_f^T`` of the system (cached per choice)."""
        key = tuple(prescribed)
        cached = self._free_cache.get(key)
        if cached is None:
            free = [k for k in range(4) if k not in prescribed]
            cached = self._free_cache[key] = (free, -self._S[:, free])
        return cached

    def _joint_rows(
        self,
        q: list[float],
        v: list[float],
        targets: dict[str, tuple[float, float]],
        fixed: frozenset[str],
        fast: frozenset[str],
        rows: list[int | FloatArray],
        rhs: list[float],
    ) -> None:
        """Append the joint-tracking outputs ``q_j'' = tracking(...)`` of the joint-tracked legs.

        A leg whose foot target is fixed in the world gets the joint-rate feedforward that cancels
        the foot's velocity from the base motion: with the foot Jacobian's ``(x, z)`` rows split into
        base columns ``J_b`` and the leg's own 2 x 2 block ``J_l``, ``q_l'_ff = J_l^-1 (-J_b v_b)``
        (skipped when ``J_l`` is near singular). ``q``, ``v`` as lists; each output's row is its
        joint index.
        """
        pin = self._pin
        o = self.options
        wj = o.joint_omega
        rf = pin.LOCAL_WORLD_ALIGNED
        for leg, (th, tk) in targets.items():
            i, j = LEG_JOINTS[leg]
            ff0 = ff1 = 0.0
            if leg in fixed:
                J = pin.getFrameJacobian(self.model, self.data, self.contact.foot_id[leg], rf)
                Jx, Jz = J[0].tolist(), J[2].tolist()
                a, b_, c, d_ = Jx[i], Jx[j], Jz[i], Jz[j]
                det = a * d_ - b_ * c
                if abs(det) > 2e-3:
                    wx = -(Jx[0] * v[0] + Jx[1] * v[1] + Jx[2] * v[2])
                    wz = -(Jz[0] * v[0] + Jz[1] * v[1] + Jz[2] * v[2])
                    ff0, ff1 = (d_ * wx - b_ * wz) / det, (a * wz - c * wx) / det
            w = o.lift_omega if leg in fast else wj
            rows.append(i)
            rhs.append(tracking(th - q[i], v[i], w, o.joint_speed, ff0))
            rows.append(j)
            rhs.append(tracking(tk - q[j], v[j], w, o.joint_speed, ff1))

    def _frame(self, fid: int) -> tuple[FloatArray, list[float], list[float]]:
        """``(x, z)`` rows of a frame's Jacobian, its acceleration at ``v' = 0`` and its position."""
        pin = self._pin
        J = pin.getFrameJacobian(self.model, self.data, fid, self._lwa)[0:3:2]
        ax, _, az = pin.getFrameClassicalAcceleration(self.model, self.data, fid, self._lwa).linear.tolist()
        x, _, z = self._translation[fid].tolist()
        return J, [ax, az], [x, z]

    def _jacobian_position(self, fid: int) -> tuple[FloatArray, list[float]]:
        """``(x, z)`` rows of a frame's Jacobian and its position (:meth:`_frame` without the acceleration)."""
        J = self._pin.getFrameJacobian(self.model, self.data, fid, self._lwa)[0:3:2]
        x, _, z = self._translation[fid].tolist()
        return J, [x, z]

    def _stance_rows(
        self,
        q: FloatArray,
        v: FloatArray,
        ql: list[float],
        vl: list[float],
        stance: tuple[Contact, ...],
        push: dict[str, float],
        pitch_target: float,
        launch: tuple[float, float],
        rows: list[int | FloatArray],
        rhs: list[float],
    ) -> tuple[dict[str, float], list[int], FloatArray | None, list[float], float]:
        """Append the stance outputs and build the contact rows (module docstring).

        Returns:
            The stance legs' lengths, the prescribed joints (indices into the four torques), the
            stance feet's Jacobian rows ``(2 k, n)`` (None without stance) and constraint
            right-hand sides, and the desired pitch acceleration.
        """
        o = self.options
        lengths: dict[str, float] = {}
        prescribed: list[int] = []
        c_rhs: list[float] = []
        if not stance:
            return lengths, prescribed, None, c_rhs, 0.0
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
        pitch_acc = wp * wp * (pitch_target - ql[PITCH]) - 2 * wp * vl[PITCH]
        Jc = np.empty((2 * len(stance), self.nq))
        for k, c in enumerate(stance):
            Jf, af, pf = self._frame(self.contact.foot_id[c.leg])
            if double:  # only the hip's position
                hx, _, hz = self._translation[self.contact.hip_id[c.leg]].tolist()
                ph = [hx, hz]
            else:
                Jh, ah, ph = self._frame(self.contact.hip_id[c.leg])
            # leg length r = |p_f - p_h|: r'' = u^T (J_f - J_h) v' + u^T (a_f - a_h) + (|d'|^2 - (u^T d')^2) / r
            d0, d1 = pf[0] - ph[0], pf[1] - ph[1]
            length = float(np.hypot(d0, d1))
            lengths[c.leg] = length
            Jc[2 * k : 2 * k + 2] = Jf
            jv0, jv1 = (Jf @ v).tolist()
            c_rhs.append(-af[0] - kd * jv0 - kp * (pf[0] - c.anchor[0]))
            c_rhs.append(-af[1] - kd * jv1 - kp * (pf[1] - c.anchor[1]))
            if double:
                continue
            u0, u1 = d0 / length, d1 / length
            Jd = Jf - Jh
            dd0, dd1 = (Jd @ v).tolist()
            ud = u0 * dd0 + u1 * dd1
            drift_r = u0 * (af[0] - ah[0]) + u1 * (af[1] - ah[1]) + (dd0 * dd0 + dd1 * dd1 - ud**2) / length
            rows.append(np.array((u0, u1)) @ Jd)
            # the extension speed fades to zero over the last 2 cm before full extension (where the
            # knee would have to spin ever faster)
            want = push[c.leg] * min(max((o.r_max + 0.005 - length) / 0.02, 0.0), 1.0)
            acc = min(max(o.push_gain * (want - ud), -o.push_accel), o.push_accel)
            rhs.append(acc - drift_r)
            prescribed.append(LEG_JOINTS[c.leg][0] - 3)
        if double:
            speed, beta = launch
            gain = o.launch_gain if abs(beta - 0.5 * math.pi) > 1e-9 else o.settle_gain
            # body accelerations of the launch, bounded so that the net ground force (about
            # m (a + g)) points inside the friction cone with margin, and never pulls down
            mu = o.friction_margin * self.contact.friction
            az = min(max(gain * (speed * math.cos(beta) - vl[1]), -0.8 * GRAVITY), o.launch_accel)
            ax_lo, ax_hi = launch_force_bounds(az, 0.8 * mu, [c.normal for c in stance])
            ax = min(max(gain * (speed * math.sin(beta) - vl[0]), ax_lo), ax_hi)
            rows.extend((0, 1, PITCH))
            rhs.extend((ax, az, wp * wp * (pitch_target - ql[PITCH]) - 2 * wp * vl[PITCH]))
            prescribed.append(0)
        return lengths, prescribed, Jc, c_rhs, pitch_acc

    def friction_interval(
        self, lam0: FloatArray | list[float], lam1: FloatArray | list[float], stance: tuple[Contact, ...]
    ) -> tuple[float, float]:
        """The hip torques ``s`` (within the torque limit) keeping ``lambda_0 + s lambda_1`` in the cones.

        Each stance force's normal and tangential parts ``f_n = f . n``, ``f_t = f . t`` are affine
        in ``s``; the cone ``|f_t| <= mu' f_n`` (``mu'`` the friction coefficient times
        ``friction_margin``) is the two conditions ``mu' f_n -+ f_t >= 0``, each ``a0 + a1 s >= 0``:
        a lower bound on ``s`` when ``a1 > 0``, an upper one when ``a1 < 0``.
        """
        o = self.options
        mu = o.friction_margin * self.contact.friction
        lo, hi = -float(self.tau_max[0]), float(self.tau_max[0])
        if isinstance(lam0, np.ndarray):
            lam0, lam1 = lam0.tolist(), np.asarray(lam1).tolist()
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
