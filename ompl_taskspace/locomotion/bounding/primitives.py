"""Bounding motion primitives of the planar bounding dog, each one OMPL control step.

Following Shkolnik et al. (IJRR 2011, sec. 4) the planner does not search over torque signals
but over a few parameters of a motion primitive: three numbers instead of a torque trajectory,
and every planning edge ends in the natural state to plan from. A primitive here is one
*bound* of LittleDog's sagittal model, from a quasi-static double stance to the next:

1. **launch** (both feet on the ground, fully actuated): a task-space controller drives the body
   velocity to ``u[0]`` (push speed) along the direction ``u[1]`` (launch angle from the
   vertical, forward positive) and the pitch to level, with body accelerations bounded so that
   the net ground force stays inside the friction cone; the one remaining internal force (the
   hind hip torque) is set to the middle of the interval that keeps *both* feet inside their
   cones. When a leg has extended (to ``r_lift``, or ``min_stroke`` beyond its start length)
   and the body rises, the push ends: each foot first lifts straight up (``lift_height``, fast
   tracking), then tucks; the ground would have to pull, and the unilateral check releases the
   contacts (:mod:`ompl_taskspace.locomotion.bounding.contact_dynamics`): the robot is in **flight**;
2. in flight the hind leg stays tucked; the front leg stays tucked at the touchdown angle
   ``u[2]`` while the body rises, and once it falls goes to a foothold chosen then (where the
   leg meets the ground at that angle after a ballistic fall), fixed in the world: its joint-rate
   commands get the feedforward that holds the foot still along the ground, so that it lands
   without skidding (swing-leg retraction);
3. the first foot down (normally the front: **front stance**; the hind one if the body pitched
   nose up: **back stance**) catches the body: its length yields at ``catch_speed`` while its hip
   torque controls the pitch (partial feedback linearisation, limited to friction-safe torques);
   the other foot comes straight down where it is;
4. with both feet down (**double stance**) the body is brought to rest (friction-limited), until
   its vertical speed is below ``settle_speed`` and its forward speed below twice that (or after
   ``max_settle``), and the primitive ends there: the next launch starts from a quasi-static
   double stance.

From a single stance (a user's start state) the stance leg pushes with its length rate tracking
``u[0]``, the other leg swinging as above. Every touchdown is an impact (the impact map of
:class:`~ompl_taskspace.locomotion.bounding.contact_dynamics.ContactDynamics`); every contact change is reported in
:attr:`PrimitiveResult.events`.

The primitive is invalid (the propagated state is NaN, so every validity checker rejects it)
when a foot slips (friction cone, in stance or at an impact), a foot lands on a face steeper
than the contact model allows (a step's riser), a lifted foot falls back before it cleared the
terrain (a scuff), body or legs touch the terrain (coal, checked every ``collision_every``
integration steps and at the end), a joint leaves its limits or the state leaves the planning
bounds, a foot loses its footing while the body settles, or the bound does not end within
``max_duration``.

Controls ``u = (push speed [m/s], launch angle [rad], touchdown angle [rad])``. Angles of legs
are world-frame angles of the hip-to-foot vector from the downward vertical, positive with the
foot ahead (+x) of the hip; legs not in stance track joint targets from the closed-form leg IK
(:class:`~ompl_taskspace.robots.bounding_dog.LegIK`) of their world foot targets.

Task-space control (:meth:`BoundingDynamics.torques`). With outputs ``y`` (Jacobian ``J_y``,
drift ``J_y' v``), desired ``y''_d``, the stance feet's Jacobian ``J_c`` and a prescribed hip
torque ``s`` (direction ``e_s``), the torques of the other joints solve the square system

    [ M    -S_f^T  -J_c^T ] [v']     [ -h + S^T e_s s                        ]
    [ J_c   0       0     ] [tau_f]  = [ -J_c' v - K_d J_c v - K_p (p_c - p_a) ]
    [ J_y   0       0     ] [lam]    [ y''_d - J_y' v                        ]

solved for ``s = 0`` and ``s = 1``: accelerations and contact forces are affine in ``s``, so ``s``
is chosen (single stance: the value giving the desired pitch acceleration; double stance: the
middle of the friction-safe interval) and clipped to the friction-safe interval. Single stance:
the outputs are the stance leg's length ``r = |p_foot - p_hip|`` and the swing leg's joints,
leaving the rotation of the whole robot about its stance foot passive; double stance: the body's
``(x, z, pitch)``. The torques are clipped to the limits and then simulated by the contact
dynamics, so saturation shows as imperfect tracking, never as unphysical motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.dynamics import Dynamics
from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.locomotion.bounding.contact_dynamics import IMPULSE_SLACK, Contact, ContactDynamics, mode_name
from ompl_taskspace.robots.bounding_dog import LEG_JOINTS, LEGS, PITCH, LegIK

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

CONTROL_NAMES = ("push_speed", "launch_angle", "touchdown_angle")
GRAVITY = 9.81
#: a lifted foot can touch down again once it has been this high above the terrain [m]
ARM_CLEARANCE = 1e-3
#: a free foot this deep in the terrain makes the motion invalid [m]
PENETRATION = 5e-3


@dataclass(frozen=True)
class BoundOptions:
    """Parameters of the bound primitive and its simulation.

    Attributes:
        integration_step: Integration and control step [s].
        max_duration: Longest primitive [s]; a bound not over by then is invalid.
        collision_every: Terrain collision check every this many integration steps.
        r_lift: Stance-leg length at which the push ends [m] ...
        min_stroke: ... or this much longer than at the start of the push, if that is more [m].
        catch_speed: A leg that has landed first yields (shortens) at this speed [m/s] until the
            other lands: the body ends lower, with stroke for the next push.
        r_retract: Length of a tucked leg [m].
        r_touchdown: Length of the swing leg when it reaches for the ground [m].
        tuck_angle: World angle of a tucked leg after its push [rad].
        back_angle: Touchdown angle of the hind leg [rad] (the front leg's is ``u[2]``).
        pitch_omega: Natural frequency of the stance pitch control [rad/s] (critically damped).
        friction_margin: The stance controller keeps its forces inside this fraction of the friction cone.
        joint_omega: Natural frequency of the joint-space and foot tracking [rad/s] (critically damped).
        joint_speed: Largest commanded joint rate of the tracking [rad/s].
        max_push: Longest push phase [s].
        launch_gain: Gain of the launch velocity tracking [1/s].
        launch_accel: Largest upward body acceleration of a launch [m/s^2].
        clearance: Height of a tucked foot above the terrain under and ahead of it, when the hip
            allows [m]; ``look_ahead``: how far ahead of the foot the terrain is looked at [m].
        r_min, r_max: Shortest and longest leg (hip to foot) a swing-foot target may ask for [m].
        reach_down: A landing foot reaches for this far below the terrain surface [m].
        settle_speed, min_settle, max_settle: After both feet are down the body is brought to rest
            in double stance until its vertical speed is below ``settle_speed`` [m/s] and its
            forward speed below twice that (at least ``min_settle``, at most ``max_settle`` [s]):
            primitives end in a quasi-static double stance, the state the next launch starts from.
            ``settle_gain``: the velocity gain then [1/s].
        end_clearance: A primitive that ends with a foot in the air (from a user's single-stance
            start) needs it this high above the terrain [m] (the next primitive swings it).
        lift_height, lift_time, lift_omega: A released stance foot first rises straight up, to this
            height above its anchor [m] (or for this long [s]), tracked at this natural frequency
            [rad/s], before it tucks.
        push_gain, push_accel: The push ``r'' = sat(push_gain (u[0] - r'), push_accel)`` [1/s, m/s^2]:
            a bounded leg acceleration keeps the push's pitching moment within what the stance
            hip can balance (the hips are 0.1 m from the COM).
        push_speed: ``(low, high)`` of ``u[0]``, the launch's body speed (a single stance leg's
            extension speed) [m/s].
        launch: ``(low, high)`` of ``u[1]``, the launch direction from the vertical [rad].
        angle: ``(low, high)`` of ``u[2]`` [rad].
    """

    integration_step: float = 0.004
    max_duration: float = 0.6
    collision_every: int = 3
    r_lift: float = 0.15
    min_stroke: float = 0.03
    catch_speed: float = 0.3
    r_retract: float = 0.08
    r_touchdown: float = 0.13
    tuck_angle: float = 0.0
    back_angle: float = 0.0
    pitch_omega: float = 10.0
    friction_margin: float = 0.9
    joint_omega: float = 25.0
    joint_speed: float = 20.0
    max_push: float = 0.3
    launch_gain: float = 25.0
    launch_accel: float = 25.0
    clearance: float = 0.045
    look_ahead: float = 0.1
    r_min: float = 0.06
    r_max: float = 0.165
    lift_height: float = 0.03
    end_clearance: float = 0.002
    settle_speed: float = 0.08
    min_settle: float = 0.01
    max_settle: float = 0.15
    settle_gain: float = 25.0
    reach_down: float = 0.03
    lift_time: float = 0.08
    lift_omega: float = 60.0
    push_gain: float = 40.0
    push_accel: float = 12.0
    push_speed: tuple[float, float] = (0.3, 1.2)
    launch: tuple[float, float] = (0.2, 0.8)
    angle: tuple[float, float] = (-0.15, 0.3)

    def __post_init__(self) -> None:
        for key in ("integration_step", "max_duration", "r_lift", "r_retract", "r_touchdown", "max_push"):
            if not getattr(self, key) > 0:
                raise InvalidValueError(key, getattr(self, key), "a positive number")
        if self.collision_every < 1:
            raise InvalidValueError("collision_every", self.collision_every, "a positive number of steps")
        for key in ("push_speed", "launch", "angle"):
            lo, hi = getattr(self, key)
            if not lo < hi:
                raise InvalidValueError(key, (lo, hi), "low < high")

    @property
    def control_low(self) -> FloatArray:
        return np.array([self.push_speed[0], self.launch[0], self.angle[0]])

    @property
    def control_high(self) -> FloatArray:
        return np.array([self.push_speed[1], self.launch[1], self.angle[1]])


@dataclass
class PrimitiveResult:
    """What one primitive did.

    Attributes:
        status: ``"ok"`` or why the primitive is invalid (``"slip"``, ``"collision"``, ...).
        x: End state (14,), NaN when invalid.
        duration: Simulated time [s].
        stance: The contact mode it started from; ``landing``: the mode it ended in.
        events: ``(time [s], kind, leg)``, kind in ``liftoff``, ``touchdown``.
        times, states, modes, forces: The trajectory, when recorded: sample times, states
            ``(k, 14)``, contact mode names and ground forces ``leg -> (f_x, f_z)`` per sample.
    """

    status: str
    x: FloatArray
    duration: float
    stance: str = ""
    landing: str = ""
    events: list[tuple[float, str, str]] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    states: list[FloatArray] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    forces: list[dict[str, tuple[float, float]]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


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


def _tracking(error: float, rate: float, omega: float, max_rate: float, feedforward: float = 0.0) -> float:
    """Speed-limited critically damped tracking: ``y'' = 2 w (sat(w e / 2 + y'_ff) - y')``.

    Far from the target the commanded rate saturates at ``max_rate``; near it this is the
    critically damped PD ``y'' = w^2 e - 2 w (y' - y'_ff)`` around the feedforward rate ``y'_ff``.
    """
    want = min(max(0.5 * omega * error + feedforward, -max_rate), max_rate)
    return 2.0 * omega * (want - rate)


# ---------------------------------------------------------------------------- the primitive
class BoundingDynamics(Dynamics):
    """Hybrid bounding dynamics with bound primitives as controls (module docstring).

    ``propagate(x, u, duration)`` runs ``round(duration / step)`` primitives (one per OMPL
    propagation step; the problems use one step of "1" per control), each from the state the
    previous one ended in; an invalid primitive gives a NaN state.

    Args:
        robot: The planar bounding dog.
        terrain: The terrain.
        checker: Terrain collision checker (body and legs; the feet are the dynamics' own).
        options: Primitive options.
        friction: Friction coefficient of the feet.
        state_low, state_high: Planning-state bounds (14,): a primitive passing outside is invalid.
        propagation_step: The OMPL propagation step that stands for one primitive.
    """

    def __init__(
        self,
        robot: Robot,
        terrain: Terrain,
        checker: TerrainChecker | None = None,
        options: BoundOptions | None = None,
        friction: float = 1.0,
        state_low: FloatArray | None = None,
        state_high: FloatArray | None = None,
        propagation_step: float = 1.0,
    ) -> None:
        import pinocchio as pin

        self._pin = pin
        self.options = options or BoundOptions()
        self.robot = robot
        self.terrain = terrain
        self.contact = ContactDynamics(robot, terrain, friction)
        self.checker = checker
        self.model = robot.model
        self.data = self.model.createData()
        n = robot.n_dofs
        self.nq = n
        self.state_dim = 2 * n
        self.control_low = self.options.control_low
        self.control_high = self.options.control_high
        self.control_names = list(CONTROL_NAMES)
        self.angle_mask = np.zeros(2 * n, dtype=bool)
        self.q_low = np.array([d.lower for d in robot.dofs])
        self.q_high = np.array([d.upper for d in robot.dofs])
        vmax = np.array([d.velocity for d in robot.dofs])
        self.state_low = np.concatenate([self.q_low, -vmax]) if state_low is None else np.asarray(state_low, float)
        self.state_high = np.concatenate([self.q_high, vmax]) if state_high is None else np.asarray(state_high, float)
        self.tau_max = np.array([robot.dofs[i].effort for i in range(3, n)])
        self.propagation_step = float(propagation_step)
        self.ik = {leg: LegIK(leg) for leg in LEGS}
        self.primitives = 0
        self.outcomes: dict[str, int] = {}  # primitive results by status (diagnostics)
        self.debug = False
        self._S = np.zeros((n, 4))
        self._S[3:, :] = np.eye(4)
        self._E = np.eye(n)
        self._lower = np.tril_indices(n, -1)

    # ----------------------------------------------------------------- Dynamics API
    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        count = max(1, round(duration / self.propagation_step))
        x = np.asarray(x, dtype=float)
        for _ in range(count):
            res = self.simulate(x, u)
            self.outcomes[res.status] = self.outcomes.get(res.status, 0) + 1
            x = res.x
            if not res.ok:
                break
        return x

    def describe(self) -> str:
        o = self.options
        return (
            "planar bounding dog, hybrid contact dynamics (Pinocchio constraintDynamics + impulseDynamics, "
            f"semi-implicit Euler h = {o.integration_step:g} s, friction {self.contact.friction:g}), one bound "
            "primitive per control step"
        )

    # ----------------------------------------------------------------- controller
    def _leg_targets(self, leg: str, phi_world: float, rho: float, pitch: float) -> tuple[float, float]:
        hip, knee = self.ik[leg].solve(phi_world + pitch, rho)
        i, j = LEG_JOINTS[leg]
        return (
            min(max(hip, self.q_low[i] + 1e-3), self.q_high[i] - 1e-3),
            min(max(knee, self.q_low[j] + 1e-3), self.q_high[j] - 1e-3),
        )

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
        o = self.options
        wj = o.joint_omega
        n = self.nq
        M = pin.crba(model, data, q)
        M[self._lower] = M.T[self._lower]  # crba fills the upper triangle
        hvec = pin.nle(model, data, q, v)
        E = self._E
        rows: list[FloatArray] = []
        rhs: list[float] = []
        if stance or fixed:
            pin.forwardKinematics(model, data, q, v, np.zeros(n))
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
        rf = pin.LOCAL_WORLD_ALIGNED
        for leg, (th, tk) in targets.items():
            ij = LEG_JOINTS[leg]
            ff = (0.0, 0.0)
            if leg in fixed:
                J = pin.getFrameJacobian(model, data, self.contact.foot_id[leg], rf)
                a, b_, c, d_ = J[0, ij[0]], J[0, ij[1]], J[2, ij[0]], J[2, ij[1]]
                det = a * d_ - b_ * c
                if abs(det) > 2e-3:
                    wx = -(J[0, 0] * v[0] + J[0, 1] * v[1] + J[0, 2] * v[2])
                    wz = -(J[2, 0] * v[0] + J[2, 1] * v[1] + J[2, 2] * v[2])
                    ff = ((d_ * wx - b_ * wz) / det, (a * wz - c * wx) / det)
            w = o.lift_omega if leg in fast else wj
            for idx, tgt, f in zip(ij, (th, tk), ff, strict=True):
                rows.append(E[idx])
                rhs.append(_tracking(tgt - q[idx], v[idx], w, o.joint_speed, f))
        lengths: dict[str, float] = {}
        tau = np.zeros(4)
        prescribed: list[int] = []
        Jc_rows: list[FloatArray] = []
        c_rhs: list[FloatArray] = []
        servo = 0.0

        def frame(fid: int) -> tuple[FloatArray, FloatArray, FloatArray]:
            J = pin.getFrameJacobian(model, data, fid, rf)[[0, 2]]
            a0 = pin.getFrameClassicalAcceleration(model, data, fid, rf).linear[[0, 2]]
            return J, a0, data.oMf[fid].translation[[0, 2]]

        if stance:
            kp, kd = self.contact.baumgarte
            double = len(stance) == 2
            # single stance: the stance hip torque s controls the body pitch: the pitch acceleration
            # is affine in s (solved below), so s is chosen for pitch'' = w^2 (pitch* - pitch) - 2 w pitch'
            # (partial feedback linearisation of the pitch), then limited to the torques that keep
            # the stance force inside the friction cone.
            # double stance (a launch): the body is fully actuated; its velocity tracks the push
            # speed along the launch direction and its pitch the target; the hind hip torque (the
            # one free internal force) is set to the middle of the friction-safe interval.
            wp = o.pitch_omega
            pitch_acc = wp * wp * (pitch_target - q[PITCH]) - 2 * wp * v[PITCH]
            for c in stance:
                Jf, af, pf = frame(self.contact.foot_id[c.leg])
                Jh, ah, ph = frame(self.contact.hip_id[c.leg])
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
        lo, hi = self._friction_interval(sol[n + nf :, 0], sol[n + nf :, 1], stance)
        if len(stance) == 2:
            servo = 0.5 * (lo + hi)
        else:
            gain = sol[PITCH, 1]
            servo = (pitch_acc - sol[PITCH, 0]) / gain if abs(gain) > 1e-12 else 0.0
            servo = min(max(servo, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        tau *= servo
        tau[free] = sol[n : n + nf, 0] + servo * sol[n : n + nf, 1]
        return np.clip(tau, -self.tau_max, self.tau_max), lengths

    def _friction_interval(
        self, lam0: FloatArray, lam1: FloatArray, stance: tuple[Contact, ...]
    ) -> tuple[float, float]:
        """The hip torques ``s`` (within the torque limit) keeping ``lambda_0 + s lambda_1`` in the cones."""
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

    def _reachable(self, hip: FloatArray, x: float, z: float) -> tuple[float, float]:
        """``(x, z)`` moved onto the annulus ``r_min <= |p - hip| <= r_max`` (below the hip)."""
        o = self.options
        dx, dz = x - float(hip[0]), min(z - float(hip[1]), -1e-3)
        d = math.hypot(dx, dz)
        k = min(max(d, o.r_min), o.r_max) / d
        return float(hip[0]) + k * dx, float(hip[1]) + k * dz

    def _tuck(self, hip: FloatArray, angle: float) -> tuple[float, float]:
        """World target of a tucked foot: ``r_retract`` from the hip at the world angle ``angle``,
        raised to ``clearance`` above the highest terrain from 3 cm behind it to ``look_ahead``
        ahead of it (what the foot will pass over) when the hip is low (but kept at least
        ``r_min`` below the hip)."""
        o = self.options
        r = o.r_retract
        x = float(hip[0]) + r * math.sin(angle)
        z = float(hip[1]) - r * math.cos(angle)
        ground = self.terrain.max_height(x - 0.03, x + o.look_ahead) + self.contact.foot_radius
        z = max(z, min(ground + o.clearance, float(hip[1]) - o.r_min))
        return x, z

    def _foothold(self, q: FloatArray, v: FloatArray, leg: str, angle: float) -> tuple[float, float]:
        """Foot target ``(x_foot, z_foot - z_hip)`` for the descent of a swing leg.

        The hip falls ballistically from its apex height to ``r_touchdown cos(angle)`` above the
        terrain under it (plus the foot radius) in ``T = sqrt(2 dz / g)``; the foothold is where
        the leg, at the touchdown angle, then meets the ground: ``x_hip + v_x T + r sin(angle)``.
        """
        o = self.options
        cd = self.contact
        cd.update_kinematics(q, v)
        ph = cd.hip_position(leg)
        vx = float(v[0])
        r = o.r_touchdown
        dz_leg = r * math.cos(angle)
        x_land = float(ph[0]) + r * math.sin(angle)
        ground = self.terrain.height(x_land) + cd.foot_radius
        drop = max(float(ph[1]) - dz_leg - ground, 0.0)
        T = math.sqrt(2.0 * drop / 9.81)
        return x_land + vx * T, -dz_leg

    # ----------------------------------------------------------------- simulation
    def _state_ok(self, q: FloatArray, v: FloatArray) -> bool:
        n = self.nq
        lo, hi = self.state_low, self.state_high
        ok = bool((q >= lo[:n]).all() and (q <= hi[:n]).all() and (v >= lo[n:]).all() and (v <= hi[n:]).all())
        if not ok and self.debug:
            x = np.concatenate([q, v])
            bad = np.flatnonzero((x < lo) | (x > hi))
            print("out of bounds", [(int(i), round(float(x[i]), 3)) for i in bad])
        return ok

    def simulate(self, x: FloatArray, u: FloatArray, record: bool = False) -> PrimitiveResult:
        """Run one primitive from ``x`` with parameters ``u`` (module docstring)."""
        self.primitives += 1
        o = self.options
        n = self.nq
        x = np.asarray(x, dtype=float)
        u = np.clip(np.asarray(u, dtype=float), self.control_low, self.control_high)
        push_speed, launch_angle, front_angle = float(u[0]), float(u[1]), float(u[2])
        angles = {"front": front_angle, "back": o.back_angle}
        nan = np.full(2 * n, np.nan)
        q = x[:n].copy()
        v = x[n:].copy()
        cd = self.contact
        if not np.all(np.isfinite(x)):
            return PrimitiveResult("non-finite start", nan, 0.0)
        contacts = cd.contacts_of(q, v)
        if not contacts:
            return PrimitiveResult("no stance foot", nan, 0.0)
        res = PrimitiveResult("running", nan, 0.0, stance=mode_name(contacts))
        h = o.integration_step
        t = 0.0
        steps = 0
        # legs pushing off (every foot on the ground at the start), legs catching the body after a
        # touchdown (holding their length), legs lifting their foot after the push
        pushing = {c.leg for c in contacts}
        catching: set[str] = set()
        lifting: dict[str, tuple[float, float]] = {}
        lift_start: dict[str, float] = {}
        footholds: dict[str, float] = {}
        lift_length: float | None = None
        events_now = 0  # touchdowns in a row that took no time (a guard against chattering)
        settle: tuple[float, float] | None = None  # (time both feet were down, forward speed then)
        gaps = {leg: cd.gap(leg)[0] for leg in LEGS}  # kinematics updated by contacts_of
        in_contact = {c.leg for c in contacts}
        armed = {leg: leg not in in_contact and gaps[leg] > ARM_CLEARANCE for leg in LEGS}
        for leg in LEGS:  # a foot that starts close to the terrain first lifts straight up
            if leg not in in_contact and gaps[leg] < o.lift_height:
                p = cd.foot_position(leg)
                lifting[leg] = (float(p[0]), float(p[1]) - gaps[leg])
                lift_start[leg] = 0.0

        def fail(status: str) -> PrimitiveResult:
            res.status = status
            res.x = nan
            res.duration = t
            return res

        def sample(forces: dict[str, tuple[float, float]]) -> None:
            res.times.append(t)
            res.states.append(np.concatenate([q, v]))
            res.modes.append(mode_name(contacts))
            res.forces.append(dict(forces))

        if record:
            sample({})
        while True:
            if t >= o.max_duration - 1e-12:
                return fail("timeout")
            on_ground = {c.leg for c in contacts}
            pushing &= on_ground  # a foot that left the ground pushes and catches no more
            catching &= on_ground
            stance = tuple(c for c in contacts if c.leg in pushing or c.leg in catching)
            pitch = float(q[PITCH])
            targets: dict[str, tuple[float, float]] = {}
            feet: dict[str, tuple[float, float]] = {}  # hip-relative foot targets (tucks)
            direct: dict[str, tuple[float, float]] = {}  # world-fixed foot targets
            cd.update_kinematics(q, v)
            hips = {leg: cd.hip_position(leg) for leg in LEGS}
            landing = set()
            for leg in LEGS:
                if leg in pushing or leg in catching or leg in lifting:
                    continue
                hip = hips[leg]
                if pushing or (not catching and (v[1] >= 0.0 or leg != "front")):
                    # while a leg pushes and while the body rises, and the hind leg in flight:
                    # tucked at the touchdown angle (the front foot lands first)
                    feet[leg] = self._tuck(hip, angles[leg])
                    continue
                # once the body falls (or the other leg has landed): a foothold fixed in the world,
                # chosen then (where the leg meets the ground at its touchdown angle after a
                # ballistic fall; the second foot down: right below it); the foot holds still along
                # the ground (swing-leg retraction), so that its impact does not skid
                if leg not in footholds:
                    if catching:  # the second foot comes straight down where it is
                        footholds[leg] = float(cd.foot_position(leg)[0])
                    else:
                        footholds[leg] = self._foothold(q, v, leg, angles[leg])[0]
                z_cmd = self.terrain.height(footholds[leg]) + cd.foot_radius - o.reach_down
                direct[leg] = self._reachable(hip, footholds[leg], z_cmd)
                landing.add(leg)
            for leg, (x_lift, z_lift) in list(lifting.items()):
                # a released leg first lifts its foot straight up off the ground, high enough to
                # clear what is ahead of it (a step's edge), then tucks
                ahead = self.terrain.max_height(x_lift - 0.01, x_lift + o.look_ahead) + cd.foot_radius
                z_goal = max(z_lift + o.lift_height, ahead + 0.5 * o.clearance)
                risen = float(cd.foot_position(leg)[1]) > z_lift + 0.8 * (z_goal - z_lift)
                if t - lift_start[leg] > o.lift_time or risen:
                    del lifting[leg]
                    feet[leg] = self._tuck(hips[leg], o.tuck_angle)
                    continue
                direct[leg] = (x_lift, z_goal)
            for goals in (feet, direct):  # world foot targets -> joint targets (closed-form IK)
                for leg, (fx, fz) in goals.items():
                    dx, dz = fx - float(hips[leg][0]), fz - float(hips[leg][1])
                    rho = min(max(math.hypot(dx, dz), o.r_min), o.r_max)
                    targets[leg] = self._leg_targets(leg, math.atan2(dx, -dz), rho, pitch)
            push = {c.leg: (push_speed if c.leg in pushing else -o.catch_speed) for c in stance}
            # a launch tracks the push speed along the launch direction; a settling double stance
            # brings the body to rest
            body_target = (push_speed, launch_angle) if settle is None else (0.0, 0.0)
            tau, lengths = self.torques(
                q,
                v,
                stance,
                targets,
                push,
                0.0,
                frozenset(landing | set(lifting)),
                body_target,
                frozenset(lifting),
            )
            # the push ends when a stance leg is extended and the body rises (a foot released while
            # the body still falls would only scuff), or after max_push; every pushing leg is
            # released together
            pushed = [lengths[leg] for leg in pushing if leg in lengths]
            if pushed:
                longest = max(pushed)
                if lift_length is None:  # a leg that starts long still pushes over min_stroke
                    lift_length = min(max(o.r_lift, longest + o.min_stroke), o.r_max)
                if (longest >= lift_length and v[1] > 0.0) or t >= o.max_push:
                    for leg in list(pushing):
                        pushing.discard(leg)
                        anchor = next((c.anchor for c in contacts if c.leg == leg), None)
                        if anchor is not None:
                            lifting[leg] = anchor
                            lift_start[leg] = t
            before = contacts
            q1, v1, fw = cd.step(q, v, tau, before, h)
            if fw.slipping is not None:
                t += h
                return fail("slip")
            for leg in fw.released:
                res.events.append((t + h, "liftoff", leg))
                pushing.discard(leg)
                catching.discard(leg)
            contacts = fw.contacts
            # touchdown of a free foot moving into the terrain: locate it within the step, then the
            # impact map. A foot must have been clear of the terrain (armed) to land: one that was
            # just released and falls back scuffs (invalid).
            cd.update_kinematics(q1, v1)
            hit = None
            for leg in LEGS:
                if any(c.leg == leg for c in contacts):
                    continue
                g1, s1 = cd.gap(leg)
                if g1 < 0.0:
                    fv = cd.foot_velocity(leg)
                    if fv[0] * s1.normal[0] + fv[1] * s1.normal[1] < 0.0:
                        hit = (leg, g1)
                        break
                    if g1 < -PENETRATION:
                        t += h
                        return fail("foot penetration")
                elif g1 > ARM_CLEARANCE:
                    armed[leg] = True
                gaps[leg] = g1
            if hit is None:
                q, v = q1, v1
                t += h
                steps += 1
                if not self._state_ok(q, v):
                    return fail("out of bounds")
                if self.checker is not None and steps % o.collision_every == 0 and not self.checker.is_free(q):
                    return fail("collision")
                if record:
                    sample(fw.forces)
                if settle is not None:
                    if len(contacts) < len(LEGS):
                        return fail("lost footing")
                    still = abs(v[1]) < o.settle_speed and abs(v[0]) < 2 * o.settle_speed
                    if (still and t - settle[0] >= o.min_settle) or t - settle[0] >= o.max_settle:
                        return self._finish(res, q, v, t, contacts)
                continue
            leg, g_hi = hit
            lo, hi, g_lo = 0.0, 1.0, max(gaps[leg], 0.0)
            q_td, v_td, frac = q1, v1, 1.0
            for _ in range(4):  # regula falsi on the touchdown time within the step
                frac = lo + (hi - lo) * g_lo / (g_lo - g_hi) if g_lo != g_hi else hi
                q_td, v_td, _ = cd.step(q, v, tau, before, h * frac)
                cd.update_kinematics(q_td, v_td)
                g = cd.gap(leg)[0]
                if abs(g) < 1e-8:
                    break
                if g > 0.0:
                    lo, g_lo = frac, g
                else:
                    hi, g_hi = frac, g
            t += h * frac
            if not armed[leg]:
                return fail("scuff")  # a lifted foot fell back before it cleared the terrain
            cd.update_kinematics(q_td, v_td)
            _, s_td = cd.gap(leg)
            if not cd.touchdown_ok(s_td.normal):
                return fail("stumble")
            p_td = cd.foot_position(leg)
            new = Contact(leg, (float(p_td[0]), float(p_td[1])), s_td.normal)
            kept = tuple(c for c in before if any(k.leg == c.leg for k in contacts))
            imp = cd.impact(q_td, v_td, (*kept, new), leg)
            pn = imp.impulses[leg][0] * new.normal[0] + imp.impulses[leg][1] * new.normal[1]
            if imp.slipping is not None or (pn <= 0.0 and math.hypot(*imp.impulses[leg]) > IMPULSE_SLACK):
                # sticking would need a pulling or out-of-cone impulse: the foot would skid
                return fail("slip at touchdown")
            q, v = q_td, imp.v
            contacts = imp.contacts
            res.events.append((t, "touchdown", leg))
            armed[leg] = False  # a foot must clear the terrain again before it can land again
            for rel in imp.released:
                res.events.append((t, "liftoff", rel))
                catching.discard(rel)
                armed[rel] = False
            lifting.pop(leg, None)
            footholds.pop(leg, None)
            events_now = events_now + 1 if frac * h < 1e-9 else 0
            if events_now > 4:
                return fail("contact chatter")  # contact events without time passing
            if not self._state_ok(q, v):
                return fail("out of bounds")
            if record:
                sample(imp.impulses)
            if len(contacts) == len(LEGS):
                # both feet down: the body's fall is absorbed in double stance before the end
                settle = (t, float(v[0]))
                catching.update(LEGS)
                pushing.clear()
                continue
            catching.add(leg)  # the first foot down holds the body until the other lands

    def _finish(
        self, res: PrimitiveResult, q: FloatArray, v: FloatArray, t: float, contacts: tuple[Contact, ...]
    ) -> PrimitiveResult:
        nan = np.full(2 * self.nq, np.nan)
        res.duration = t
        if self.checker is not None and not self.checker.is_free(q):
            res.status = "collision"
            res.x = nan
            return res
        # a foot in the air is swung forward by the next primitive: it must be clear of the terrain
        self.contact.update_kinematics(q, v)
        for other in LEGS:
            if all(c.leg != other for c in contacts) and self.contact.gap(other)[0] < self.options.end_clearance:
                res.status = "low swing foot"
                res.x = nan
                return res
        leg = mode_name(contacts)
        res.status = "ok"
        res.x = np.concatenate([q, v])
        res.duration = t
        res.landing = leg
        return res
