"""Whole-body task-space control of a statically stable point-foot quadruped.

Shkolnik's thesis, ch. 3; A. Shkolnik and R. Tedrake, "Inverse kinematics for a point-foot
quadruped robot with dynamic redundancy resolution", ICRA 2007.

The robot has a free-flyer base and three (or more) joints per leg; Pinocchio's coordinates
are used directly: ``q`` (``nq = 7 + n``) and ``v = (v_base, omega_base, qdot_joints)``
(``nv = 6 + n``, base twist in the base frame). The controller works for any quadruped URDF
given its four foot frame names; the joints of each leg are read from the kinematic tree.

Tasks and their Jacobians (all ``3 x nv``, world axes, with respect to every joint *and* the
floating base):

* stance constraint: every stance foot ``i`` stays at its anchor ``p_i*``, ``J_i v = 0``
  (``J_i`` = linear part of the foot frame's ``LOCAL_WORLD_ALIGNED`` Jacobian); stacked
  ``J_c`` (``3k x nv``, ``k`` = 3 or 4 stance feet);
* COM: ``c_dot = J_com v`` (``pinocchio.jacobianCenterOfMass``);
* swing foot (when three feet are in stance): ``p_s_dot = J_s v``;
* posture: the redundancy-resolution strategy's reference ``v_ref`` (below).

Because the base is unactuated, there is no forward-kinematics map from the actuated joints
to the COM; but with at least three feet held, ``J_c v = 0`` determines the base twist from
the joint rates, and the constrained whole-body Jacobians ``J_com N_c``, ``J_s N_c`` are well
defined (the ICRA 2007 paper's observation). With three stance feet ``nv - 9 - 3 - 3 = 3``
degrees of freedom remain (four feet: ``nv - 12 - 3 = 3``): the body's rotation.

Hierarchical priorities (stance > COM > swing foot > posture) by successive null-space
projection (:func:`~ompl_taskspace.controllers.priority.prioritized_solve`, the solver PFL uses
too), for tasks ``(J_k, b_k)``::

    x_0 = 0,  N_0 = I
    x_k = x_{k-1} + (J_k N_{k-1})^+ (b_k - J_k x_{k-1})
    N_k = N_{k-1} - (J_k N_{k-1})^+ (J_k N_{k-1})
    x   = x_K + N_K x_ref

(exact pseudo-inverses, singular values below ``rcond`` times the largest dropped;
``N_k`` is the orthogonal projector onto the null space of tasks ``1..k``)

so a task is met exactly if the higher ones leave it the freedom, and otherwise in the
least-squares sense inside their null space. Velocity level: ``x = v``,
``b_c = k (p* - p)`` (drift correction; 0 on the anchors), ``b_com = c_dot_d + k (c_d - c)``,
``b_s = p_s_dot_d + k (p_s_d - p_s)``. Acceleration level: ``x = a`` (``v_dot``),
``b = x_ddot_d + k_d (x_dot_d - J v) + k_p (x_d - x) - J_dot v`` (``J_dot v`` = the frames'
classical acceleration at ``a = 0``, ``pinocchio.getFrameClassicalAcceleration``, and
``data.acom[0]`` for the COM).

Redundancy resolution: the lowest-priority reference ``x_ref`` built from a posture error ``e``
(a tangent vector, ``pinocchio.difference(q, q_ref)``) (:meth:`QuadrupedController.posture_reference`):

* ``"pinv"``: ``x_ref = 0`` (velocity level: the minimum-norm solution) or ``-k_d,post v``
  (acceleration level: minimum-norm acceleration with null-space damping);
* ``"centering"``: workspace centering: ``e = difference(q, q_c)`` with the base part 0, a PD
  pull of every joint toward the centre posture ``q_c`` (default: the middle of each joint's
  range; the benchmark uses the nominal standing posture, the centre of each leg's workspace):
  ``x_ref = k_post e`` (velocity) or ``k_p,post e - k_d,post v`` (acceleration);
* ``"single_leg"``: the thesis's method. Solve each leg's inverse kinematics *alone*, for a
  body that has the desired COM position and the reference orientation ``R_ref`` (no
  rotation): base ``p_b,ref = p_b + (c_d - c)``, ``R_b,ref = R_ref``, and for each leg the
  joints ``q_leg`` that put its foot at its target (the anchor for a stance foot, the swing
  target for the swing foot) with the base fixed there (Newton iterations on the leg's own
  ``3 x 3`` Jacobian, :meth:`QuadrupedController.leg_ik`). The whole-body ``q_ik`` so built
  is the reference, tracked with its own rates ``v_ik``, ``a_ik`` (the base translating with
  the desired COM without rotating, each leg's joint rates from its own Jacobian,
  :meth:`QuadrupedController.single_leg_reference`): ``e = difference(q, q_ik)``,
  ``x_ref = v_ik + k_post e`` (velocity) or ``a_ik + k_d,post (v_ik - v) + k_p,post e``
  (acceleration); the thesis's discrete form ``dq = J^+ dx + (I - J^+ J)(q_ik(t + dt) - q)``
  is the velocity-level one with ``k_post = 1 / dt``. Projected into the null space of the
  stance, COM and swing tasks, it (1) removes body rotation (its base orientation is
  ``R_ref``), (2) keeps each stance leg on its own single-leg solution (no twisting of the
  stance legs against the fixed feet) and (3) lets the swing leg reach its target by itself
  instead of involving the whole body. Less body rotation means a smaller rate of change of
  the centroidal angular momentum, so the ZMP stays closer to the COM projection
  (:mod:`ompl_taskspace.locomotion.quadruped.zmp`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ompl_taskspace.controllers.priority import prioritized_solve
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, UnknownNameError

FloatArray = NDArray[np.float64]

#: The redundancy-resolution strategies.
STRATEGIES = ("pinv", "centering", "single_leg")

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class QuadrupedControllerOptions:
    """Gains and numerics of :class:`QuadrupedController`.

    Attributes:
        strategy: Redundancy resolution, one of :data:`STRATEGIES`.
        task_gain: Velocity-level feedback gain of the stance, COM and swing tasks [1/s].
        task_kp, task_kd: Acceleration-level PD gains of those tasks [1/s^2], [1/s].
        posture_gain: Velocity-level gain of the posture reference [1/s].
        posture_kp, posture_kd: Acceleration-level PD gains of the posture reference.
        rcond: Singular values below ``rcond * largest`` are dropped in every pseudo-inverse.
        ik_iterations: Newton iterations of the single-leg IK (per call, warm-started).
        ik_tolerance: Foot position tolerance of the single-leg IK [m].
    """

    strategy: str = "single_leg"
    task_gain: float = 20.0
    task_kp: float = 400.0
    task_kd: float = 40.0
    posture_gain: float = 10.0
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    rcond: float = 1e-6
    ik_iterations: int = 20
    ik_tolerance: float = 1e-9

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise UnknownNameError("strategy", self.strategy, STRATEGIES, where="QuadrupedControllerOptions")
        for key in ("task_gain", "task_kp", "task_kd", "posture_gain", "posture_kp", "posture_kd"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidValueError(key, value, "a non-negative finite gain")
        if not 0 < self.rcond < 1:
            raise InvalidValueError("rcond", self.rcond, "a number in (0, 1)")
        if self.ik_iterations < 1:
            raise InvalidValueError("ik_iterations", self.ik_iterations, "at least 1")
        if not self.ik_tolerance > 0:
            raise InvalidValueError("ik_tolerance", self.ik_tolerance, "a positive length [m]")


@dataclass(frozen=True)
class TaskTargets:
    """Desired COM and swing-foot motion at one instant (world frame).

    Attributes:
        com: COM position [m], shape (3,).
        com_velocity: [m/s]; com_acceleration: [m/s^2].
        swing: Swing-foot position [m] (required when a foot is in swing), or None.
        swing_velocity: [m/s]; swing_acceleration: [m/s^2].
        body_rotation: Reference body orientation (3x3) of the single-leg strategy; None keeps
            the controller's :attr:`QuadrupedController.reference_rotation`.
    """

    com: FloatArray
    com_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    com_acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))
    swing: FloatArray | None = None
    swing_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    swing_acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))
    body_rotation: FloatArray | None = None

    def __post_init__(self) -> None:
        for key in ("com", "com_velocity", "com_acceleration", "swing", "swing_velocity", "swing_acceleration"):
            value = getattr(self, key)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise InvalidValueError(key, value, "three finite numbers")
            object.__setattr__(self, key, arr)
        if self.body_rotation is not None:
            R = np.asarray(self.body_rotation, dtype=float)
            if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
                raise InvalidValueError("body_rotation", self.body_rotation, "a 3x3 rotation matrix")
            object.__setattr__(self, "body_rotation", R)


class Leg(NamedTuple):
    """One leg: its foot frame and the joints between the base and the foot.

    Attributes:
        foot: Foot frame name.
        frame_id: Pinocchio frame index of the foot.
        joints: Pinocchio joint indices of the leg (base to foot).
        q_idx: Indices of the leg's joints in ``q``.
        v_idx: Indices of the leg's joints in ``v``.
    """

    foot: str
    frame_id: int
    joints: tuple[int, ...]
    q_idx: NDArray[np.intp]
    v_idx: NDArray[np.intp]


class TaskJacobians(NamedTuple):
    """Whole-body Jacobians (world axes, w.r.t. all of ``v``) at a configuration.

    Attributes:
        stance: Stacked stance-foot Jacobians, ``(3k, nv)``.
        com: COM Jacobian, ``(3, nv)``.
        swing: Swing-foot Jacobian ``(3, nv)``, or None with four feet in stance.
    """

    stance: FloatArray
    com: FloatArray
    swing: FloatArray | None


class Resolution(NamedTuple):
    """Result of one resolution step.

    Attributes:
        command: The resolved joint-space vector: ``v`` (velocity level) or ``a`` (acceleration).
        residuals: ``|J_k x - b_k|`` of every task level (stance, COM[, swing]).
        ranks: Rank of ``J_k N_{k-1}`` of every level.
        posture: The strategy's posture reference ``x_ref`` before projection.
    """

    command: FloatArray
    residuals: tuple[float, ...]
    ranks: tuple[int, ...]
    posture: FloatArray


def _dls(J: FloatArray, b: FloatArray, damping: float = 1e-6) -> FloatArray:
    """Damped least squares ``J^T (J J^T + damping I)^-1 b``."""
    return J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), b)


def find_legs(model: Any, foot_frames: Sequence[str], where: str = "quadruped") -> list[Leg]:
    """The legs of a floating-base model, one per foot frame (joints read from the tree).

    Raises:
        UnknownNameError: A foot frame is not a frame of the model (the error lists the frames).
        InvalidValueError: Feet repeated, fewer or more than four, a foot on the base, or two feet
            sharing a joint.
    """
    names = list(foot_frames)
    if len(names) != 4 or len(set(names)) != 4:
        raise InvalidValueError("foot_frames", names, "four distinct foot frame names", where=where)
    legs: list[Leg] = []
    used: set[int] = set()
    frames = [f.name for f in model.frames]
    for foot in names:
        if not model.existFrame(foot):
            raise UnknownNameError("frame", foot, frames, where=where)
        fid = int(model.getFrameId(foot))
        jid = int(model.frames[fid].parentJoint)
        chain: list[int] = []
        while jid > 1:  # 0 is the universe, 1 the free flyer
            chain.append(jid)
            jid = int(model.parents[jid])
        if jid != 1:
            raise InvalidValueError("foot_frames", foot, "frames below the free-flyer root joint", where=where)
        if not chain:
            raise InvalidValueError("foot_frames", foot, "a foot on a leg (this frame is on the base)", where=where)
        chain.reverse()
        if used & set(chain):
            raise InvalidValueError("foot_frames", foot, "feet on separate legs (this one shares joints)", where=where)
        used |= set(chain)
        q_idx = np.concatenate([np.arange(model.idx_qs[j], model.idx_qs[j] + model.nqs[j]) for j in chain])
        v_idx = np.concatenate([np.arange(model.idx_vs[j], model.idx_vs[j] + model.nvs[j]) for j in chain])
        legs.append(Leg(foot, fid, tuple(chain), q_idx.astype(np.intp), v_idx.astype(np.intp)))
    return legs


class QuadrupedController:
    """Hierarchical whole-body controller: stance feet > COM > swing foot > posture.

    Args:
        model: Pinocchio model with a free-flyer root (or anything with a ``.model``, such as
            :class:`~ompl_taskspace.robots.floating_base.FloatingBaseRobot`).
        foot_frames: The four foot frame names.
        options: Gains, strategy and numerics.
        center: Centre posture ``q_c`` of the ``"centering"`` strategy (default: joint-range midpoints).
        joint_guess: Per-foot initial joint values for the leg IK (default: the neutral posture).

    Use: :meth:`set_contacts` (which feet hold, where), then per control step
    :meth:`resolve_velocity` or :meth:`resolve_acceleration` with :class:`TaskTargets`.
    """

    def __init__(
        self,
        model: Any,
        foot_frames: Sequence[str],
        options: QuadrupedControllerOptions | None = None,
        *,
        center: FloatArray | None = None,
        joint_guess: Mapping[str, Sequence[float]] | None = None,
    ) -> None:
        self.model = getattr(model, "model", model)
        if self.model.nq < 7 or self.model.joints[1].shortname() != "JointModelFreeFlyer":
            raise InvalidValueError(
                "model", getattr(model, "name", "model"), "a Pinocchio model with a free-flyer root joint"
            )
        self.data = self.model.createData()
        self._ik_data = self.model.createData()
        self.options = options or QuadrupedControllerOptions()
        self.legs = find_legs(self.model, foot_frames, where=f"model '{self.model.name}'")
        self.foot_frames = tuple(foot_frames)
        self.mass = float(pin.computeTotalMass(self.model))
        lo, hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        self._lower = np.where(np.isfinite(lo) & (np.abs(lo) < 1e10), lo, -np.inf)
        self._upper = np.where(np.isfinite(hi) & (np.abs(hi) < 1e10), hi, np.inf)
        if center is None:
            center = pin.neutral(self.model)
            finite = np.isfinite(self._lower) & np.isfinite(self._upper)
            finite[:7] = False
            center[finite] = 0.5 * (self._lower[finite] + self._upper[finite])
        self.center = np.asarray(center, dtype=float).copy()
        if self.center.shape != (self.model.nq,):
            raise InvalidValueError("center", center, f"a configuration of {self.model.nq} values")
        self.joint_guess = pin.neutral(self.model)
        for leg in self.legs:
            if joint_guess and leg.foot in joint_guess:
                guess = np.asarray(joint_guess[leg.foot], dtype=float)
                if guess.shape != leg.q_idx.shape:
                    raise InvalidValueError(f"joint_guess[{leg.foot}]", guess, f"{leg.q_idx.size} joint values")
                self.joint_guess[leg.q_idx] = guess
        self.stance: tuple[int, ...] = (0, 1, 2, 3)
        self.swing: int | None = None
        self.anchors = np.zeros((4, 3))
        self.reference_rotation = np.eye(3)
        self._ik_q: FloatArray | None = None

    # ------------------------------------------------------------------ kinematics
    @property
    def nv(self) -> int:
        return int(self.model.nv)

    def foot_index(self, foot: str) -> int:
        """Index (0..3) of a foot frame name; unknown names raise :class:`UnknownNameError`."""
        if foot not in self.foot_frames:
            raise UnknownNameError("foot", foot, self.foot_frames, where="QuadrupedController")
        return self.foot_frames.index(foot)

    def foot_positions(self, q: FloatArray) -> FloatArray:
        """World positions of the four feet [m], shape (4, 3)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMf[leg.frame_id].translation for leg in self.legs])

    def com(self, q: FloatArray) -> FloatArray:
        """Whole-body centre of mass [m]."""
        return np.array(pin.centerOfMass(self.model, self.data, q))

    def base_rotation(self, q: FloatArray) -> FloatArray:
        """Body orientation (3x3) of configuration ``q``."""
        return pin.Quaternion(np.asarray(q[3:7])).normalized().toRotationMatrix()

    def jacobians(self, q: FloatArray) -> TaskJacobians:
        """Stance, COM and swing-foot Jacobians at ``q`` for the current contacts."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        feet = [pin.getFrameJacobian(model, data, leg.frame_id, _LWA)[:3] for leg in self.legs]
        J_com = pin.jacobianCenterOfMass(model, data, q, False)
        J_c = np.vstack([feet[i] for i in self.stance])
        J_s = feet[self.swing] if self.swing is not None else None
        return TaskJacobians(J_c, np.array(J_com), J_s)

    # ------------------------------------------------------------------ contacts
    def set_contacts(
        self,
        q: FloatArray,
        stance: Sequence[str] | None = None,
        anchors: FloatArray | None = None,
        reference_rotation: FloatArray | None = None,
    ) -> None:
        """Choose the stance feet (three or four) and where they are held.

        Args:
            q: Current configuration (anchors default to the feet's positions there).
            stance: Stance foot frame names (default: all four); the remaining foot swings.
            anchors: Positions (4, 3) to hold the feet at [m] (rows of swing feet are ignored).
            reference_rotation: Body orientation of the single-leg strategy (default: keep).
        """
        names = list(self.foot_frames if stance is None else stance)
        idx = tuple(sorted(self.foot_index(n) for n in names))
        if len(set(idx)) not in (3, 4) or len(set(idx)) != len(idx):
            raise InvalidValueError("stance", names, "three or four distinct foot frames")
        self.stance = idx
        rest = [i for i in range(4) if i not in idx]
        self.swing = rest[0] if rest else None
        feet = self.foot_positions(q)
        if anchors is None:
            self.anchors = feet
        else:
            a = np.asarray(anchors, dtype=float)
            if a.shape != (4, 3) or not np.all(np.isfinite(a)):
                raise InvalidValueError("anchors", anchors, "a (4, 3) array of finite positions")
            self.anchors = a.copy()
        if reference_rotation is not None:
            self.reference_rotation = np.asarray(reference_rotation, dtype=float).copy()

    # ------------------------------------------------------------------ single-leg IK
    def leg_ik(
        self,
        base_position: FloatArray,
        base_rotation: FloatArray,
        foot_targets: FloatArray,
        q_guess: FloatArray | None = None,
    ) -> FloatArray:
        """Whole-body configuration from one inverse-kinematics solution per leg.

        The base is fixed at ``(base_position, base_rotation)``; every leg's joints are found by
        damped Newton iterations ``q_leg += J_leg^+ (p_target - p_foot)`` on the leg's own
        Jacobian (its columns of the foot Jacobian), clamped to the joint limits.

        Args:
            base_position: Base origin [m].
            base_rotation: Base orientation (3x3).
            foot_targets: Target positions of the four feet [m], shape (4, 3).
            q_guess: Start of the iterations (default: the controller's joint guess).

        Returns:
            The configuration ``q`` (a leg whose target is out of reach ends at its closest point).
        """
        model, data = self.model, self._ik_data
        q = (self.joint_guess if q_guess is None else np.asarray(q_guess, dtype=float)).copy()
        q[:3] = base_position
        q[3:7] = pin.Quaternion(np.asarray(base_rotation)).normalized().coeffs()
        targets = np.asarray(foot_targets, dtype=float)
        for _ in range(self.options.ik_iterations):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            worst = 0.0
            for leg, target in zip(self.legs, targets, strict=True):
                err = target - data.oMf[leg.frame_id].translation
                worst = max(worst, float(np.abs(err).max()))
                J = pin.getFrameJacobian(model, data, leg.frame_id, _LWA)[:3, leg.v_idx]
                # damped least squares: well behaved at the boundary of the leg's workspace
                step = _dls(J, err)
                q[leg.q_idx] = np.clip(q[leg.q_idx] + step, self._lower[leg.q_idx], self._upper[leg.q_idx])
            if worst < self.options.ik_tolerance:
                break
        return q

    def standing_configuration(
        self, base_position: FloatArray, base_rotation: FloatArray, footholds: FloatArray
    ) -> FloatArray:
        """A configuration with the base at the given pose and the feet on ``footholds`` (4, 3)."""
        q = self.leg_ik(base_position, base_rotation, footholds)
        err = np.abs(self.foot_positions(q) - np.asarray(footholds)).max()
        if err > 1e-6:
            raise ControllerError(f"the footholds are out of reach of the legs (foot error {err:.4f} m)")
        return q

    # ------------------------------------------------------------------ redundancy
    def single_leg_reference(self, q: FloatArray, targets: TaskTargets) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The single-leg IK reference: configuration ``q_ik`` and its velocity and acceleration.

        ``q_ik``: base at ``p_b + (c_d - c)`` with orientation ``R_ref``, each leg by
        :meth:`leg_ik` (stance feet on their anchors, the swing foot on its target). Its rates
        follow from the targets: the base translates with the desired COM
        (``v_b = R^T c_dot_d``, ``a_b = R^T c_ddot_d``) without rotating, and each leg's joint
        rates solve ``J_leg q_dot_leg = p_dot_foot - J_base v_b`` and
        ``J_leg q_ddot_leg = p_ddot_foot - J_base a_b - J_dot v_ik`` (0 for stance feet).

        Returns:
            ``(q_ik, v_ik, a_ik)``.
        """
        R_ref = self.reference_rotation if targets.body_rotation is None else targets.body_rotation
        base = np.asarray(q[:3]) + (targets.com - self.com(q))
        feet = self.anchors.copy()
        foot_vel = np.zeros((4, 3))
        foot_acc = np.zeros((4, 3))
        if self.swing is not None:
            if targets.swing is None:
                raise InvalidValueError("targets.swing", None, "a swing-foot target (a foot is in swing)")
            feet[self.swing] = targets.swing
            foot_vel[self.swing] = targets.swing_velocity
            foot_acc[self.swing] = targets.swing_acceleration
        guess = q if self._ik_q is None else self._ik_q
        q_ik = self.leg_ik(base, R_ref, feet, guess)
        self._ik_q = q_ik
        model, data = self.model, self._ik_data
        R_t = np.asarray(R_ref).T
        v_ik = np.zeros(self.nv)
        a_ik = np.zeros(self.nv)
        v_ik[:3] = R_t @ targets.com_velocity
        a_ik[:3] = R_t @ targets.com_acceleration
        pin.computeJointJacobians(model, data, q_ik)
        jac = [pin.getFrameJacobian(model, data, leg.frame_id, _LWA)[:3] for leg in self.legs]
        for leg, J, pv in zip(self.legs, jac, foot_vel, strict=True):
            v_ik[leg.v_idx] = _dls(J[:, leg.v_idx], pv - J[:, :6] @ v_ik[:6])
        pin.forwardKinematics(model, data, q_ik, v_ik, np.zeros(self.nv))
        for leg, J, pa in zip(self.legs, jac, foot_acc, strict=True):
            drift = pin.getFrameClassicalAcceleration(model, data, leg.frame_id, _LWA).linear
            a_ik[leg.v_idx] = _dls(J[:, leg.v_idx], pa - J[:, :6] @ a_ik[:6] - drift)
        return q_ik, v_ik, a_ik

    def posture_reference(self, q: FloatArray, v: FloatArray | None, targets: TaskTargets) -> FloatArray:
        """The strategy's lowest-priority reference ``x_ref`` (module docstring).

        Args:
            q: Configuration.
            v: Velocity for the acceleration level; None for the velocity level.
            targets: Current task targets.

        Returns:
            Velocity level (``v is None``): ``pinv`` 0, ``centering`` ``k e``, ``single_leg``
            ``v_ik + k e``. Acceleration level: ``pinv`` ``-k_d v``, ``centering``
            ``k_p e - k_d v``, ``single_leg`` ``a_ik + k_d (v_ik - v) + k_p e``.
        """
        o = self.options
        strategy = o.strategy
        if strategy == "pinv":
            return np.zeros(self.nv) if v is None else -o.posture_kd * np.asarray(v)
        if strategy == "centering":
            q_c = self.center.copy()
            q_c[:7] = q[:7]
            e = np.asarray(pin.difference(self.model, q, q_c))
            return o.posture_gain * e if v is None else o.posture_kp * e - o.posture_kd * np.asarray(v)
        q_ik, v_ik, a_ik = self.single_leg_reference(q, targets)
        e = np.asarray(pin.difference(self.model, q, q_ik))
        if v is None:
            return v_ik + o.posture_gain * e
        return a_ik + o.posture_kd * (v_ik - np.asarray(v)) + o.posture_kp * e

    # ------------------------------------------------------------------ resolution
    def _task_refs(self, targets: TaskTargets) -> tuple[FloatArray, FloatArray, FloatArray | None]:
        if self.swing is not None and targets.swing is None:
            raise InvalidValueError("targets.swing", None, "a swing-foot target (a foot is in swing)")
        anchors = self.anchors[list(self.stance)].reshape(-1)
        return anchors, targets.com, targets.swing if self.swing is not None else None

    def _check_state(self, q: FloatArray, v: FloatArray | None = None) -> None:
        if not np.all(np.isfinite(q)) or (v is not None and not np.all(np.isfinite(v))):
            raise ControllerError("the state is not finite (the motion diverged)")

    def resolve_velocity(self, q: FloatArray, targets: TaskTargets) -> Resolution:
        """Velocity-level resolution: ``v`` for stance > COM > swing > posture (module docstring).

        Raises:
            ControllerError: The state is not finite.
        """
        self._check_state(q)
        k = self.options.task_gain
        anchors, com_d, swing_d = self._task_refs(targets)
        J = self.jacobians(q)
        feet = np.array([self.data.oMf[leg.frame_id].translation for leg in self.legs])
        tasks = [(J.stance, k * (anchors - feet[list(self.stance)].reshape(-1)))]
        tasks.append((J.com, targets.com_velocity + k * (com_d - self.data.com[0])))
        if J.swing is not None and swing_d is not None:
            tasks.append((J.swing, targets.swing_velocity + k * (swing_d - feet[self.swing])))
        x_ref = self.posture_reference(q, None, targets)
        v, ranks, _ = prioritized_solve(tasks, x_ref, self.options.rcond)
        residuals = tuple(float(np.linalg.norm(Jk @ v - bk)) for Jk, bk in tasks)
        return Resolution(v, residuals, ranks, x_ref)

    def drift(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``J_dot v`` of the four feet (4, 3) and of the COM (3,) [m/s^2], i.e. the accelerations at ``a = 0``."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, np.zeros(self.nv))
        pin.updateFramePlacements(model, data)
        feet = np.array(
            [pin.getFrameClassicalAcceleration(model, data, leg.frame_id, _LWA).linear for leg in self.legs]
        )
        pin.centerOfMass(model, data, q, v, np.zeros(self.nv))
        return feet, np.array(data.acom[0])

    def resolve_acceleration(self, q: FloatArray, v: FloatArray, targets: TaskTargets) -> Resolution:
        """Acceleration-level resolution: ``a = v_dot`` for stance > COM > swing > posture.

        Raises:
            ControllerError: The state is not finite.
        """
        self._check_state(q, v)
        o = self.options
        anchors, com_d, swing_d = self._task_refs(targets)
        feet_drift, com_drift = self.drift(q, v)
        J = self.jacobians(q)  # also refreshes data.oMf and data.com[0] at q
        feet = np.array([self.data.oMf[leg.frame_id].translation for leg in self.legs])
        com = np.array(self.data.com[0])
        st = list(self.stance)
        b_c = o.task_kp * (anchors - feet[st].reshape(-1)) - o.task_kd * (J.stance @ v) - feet_drift[st].reshape(-1)
        b_com = (
            targets.com_acceleration
            + o.task_kd * (targets.com_velocity - J.com @ v)
            + o.task_kp * (com_d - com)
            - com_drift
        )
        tasks = [(J.stance, b_c), (J.com, b_com)]
        if J.swing is not None and swing_d is not None:
            s = self.swing
            b_s = (
                targets.swing_acceleration
                + o.task_kd * (targets.swing_velocity - J.swing @ v)
                + o.task_kp * (swing_d - feet[s])
                - feet_drift[s]
            )
            tasks.append((J.swing, b_s))
        x_ref = self.posture_reference(q, v, targets)
        a, ranks, _ = prioritized_solve(tasks, x_ref, o.rcond)
        residuals = tuple(float(np.linalg.norm(Jk @ a - bk)) for Jk, bk in tasks)
        return Resolution(a, residuals, ranks, x_ref)
