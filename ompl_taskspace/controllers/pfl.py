"""Task-space partial feedback linearization (PFL) for underactuated robots, with priorities.

Shkolnik, A. and Tedrake, R., "High-dimensional underactuated motion planning via task space
control", IEEE/RSJ IROS 2008; A. Shkolnik, PhD thesis, MIT 2010, ch. 4; M. W. Spong, "Partial
feedback linearization of underactuated mechanical systems", IROS 1994 (the special cases).

**Model.** ``M(q) q'' + b(q, q') = S^T u`` with ``b = C(q, q') q' + g(q) + B q'`` (Coriolis,
gravity and viscous damping; :class:`PinocchioModel` takes ``M`` from CRBA and ``C q' + g`` from
RNEA, :class:`PlanarChainModel` is the closed form of a planar chain). Joints split into the
``l`` passive ``q1`` and the ``m`` actuated ``q2`` (the robot's ``actuated`` mask); ``u`` are the
torques of ``q2`` in joint order. The passive rows have no actuator:

    M11 q1'' + M12 q2'' = tau1,        tau1 := -b1              =>   q1'' = M11^-1 (tau1 - M12 q2'')

**One task** ``y = h(q)`` (``p`` coordinates, ``H = dy/dq = [H1 H2]``, drift ``H' q'``):

    y''  = H q'' + H' q' = Hbar q2'' + c,
    Hbar = H2 - H1 M11^-1 M12,          c = H' q' + H1 M11^-1 tau1,

so for a desired ``y''_d`` (the code's ``Hbar``, ``c``, ``qdd2_ref``)

    q2'' = Hbar^+ (y''_d - H' q' - H1 M11^-1 tau1) + (I - Hbar^+ Hbar) q2''_ref
    q1'' = M11^-1 (tau1 - M12 q2''),    u = M21 q1'' + M22 q2'' + b2     (the actuated rows).

With the exact model the task then follows ``y''_d`` exactly (the test checks it with Pinocchio's
ABA), provided the **rank condition** ``rank Hbar = p`` holds. Its margin is the smallest
singular value ``sigma_min(Hbar)``, computed at every call and reported
(:attr:`PFLResult.margins`). Collocated PFL is ``y = q2`` (``Hbar = I``, always full rank);
non-collocated PFL is ``y = q1`` (``Hbar = -M11^-1 M12``: Spong's strong inertial coupling,
``rank M12 = l``). Use :class:`~ompl_taskspace.spaces.joint_task_space.JointTaskSpace` for both.

**Priorities** (the thesis's hierarchical redundancy resolution): tasks ``i = 1..k`` in priority
order, ``y_i'' = Hbar_i q2'' + c_i``, ``r_i = y''_d,i - c_i``:

    z_0 = 0,   P_0 = I_m
    A_i = Hbar_i P_{i-1}                                    (task i restricted to what is left)
    z_i = z_{i-1} + A_i^# (r_i - Hbar_i z_{i-1})
    P_i = P_{i-1} - V_i V_i^T                               (V_i: right singular vectors of A_i)
    q2'' = z_k + P_k q2''_ref

``P_i`` is the orthogonal projector onto the null space of tasks ``1..i``, so ``Hbar_j P_i = 0``
for ``j <= i``: a lower task never changes a higher task's acceleration (exactly, not only to
first order; the test checks it). For one task and the exact pseudo-inverse this is the formula
above. ``q2''_ref`` is the posture objective ``kp (q2* - q2) - kd q2'`` in the remaining null
space (:class:`PFLOptions`). The recursion is :func:`~ompl_taskspace.controllers.priority.factorize`
(shared with the quadruped's whole-body controller), with ``J_i = Hbar_i`` and ``b_i = r_i``.

**Weighted resolution** (``joint_weights`` ``W``, diagonal, positive): the same recursion on
``xi = W^1/2 q2''`` with ``Hbar_i W^-1/2`` in place of ``Hbar_i`` and ``W^1/2 q2''_ref``, i.e. the
minimum-``||q2''||_W`` solution of each task (Whitney's weighted pseudo-inverse
``W^-1 Hbar^T (Hbar W^-1 Hbar^T)^-1``). Large weights keep joints out of the task (they follow
the posture objective); margins are then those of the weighted ``Hbar_i W^-1/2``.

**Rank failure.** Each task is *required* or *best effort* (:class:`PFLTask`). For a required
task with margin ``sigma_min(A_i) < min_margin`` the controller, by ``rank_policy``,

* ``"refuse"``: raises :class:`~ompl_taskspace.core.exceptions.RankConditionError` (task, margin,
  threshold), which TS-RRT counts as a controller refusal and stops that extension;
* ``"damp"``: uses the damped inverse ``A^# = A^T (A A^T + lam^2 I)^-1`` with
  ``lam^2 = min_margin^2 - sigma_min^2`` (zero while the condition holds, so the exact PFL is
  unchanged; the gain ``sigma / (sigma^2 + lam^2)`` stays below ``1 / min_margin``) and reports
  :attr:`PFLResult.damped`. The task then no longer follows ``y''_d`` exactly.

Best-effort tasks are always damped the same way and never refuse. Singular values below
``rank_tol sigma_max`` count as zero in the projector.

**Torque limits.** When the linearizing torques ``u_raw`` leave the bounds
(:attr:`PFLResult.saturated`, :attr:`PFLResult.saturation` ``= max |u_raw,i| / u_max,i``), by
``saturation``:

* ``"scale"`` (default): the torques are affine in the residual ``r_j`` of task
  ``j = scaled_task`` (default the first); with ``u0`` the torques for ``r_j = 0`` (task ``j``
  following its drift ``c_j``, the other tasks and the posture unchanged), apply
  ``u = u0 + lam (u_raw - u0)`` with the largest ``lam`` in [0, 1] inside the bounds
  (:attr:`PFLResult.task_scale`). The PFL stays exact for the scaled task acceleration
  ``y_j'' = c_j + lam r_j``: the task slows down instead of the chain being torn apart by a few
  clipped joints. If even ``u0`` is out of bounds, ``u = u_raw / saturation`` (a uniform
  scaling: the accelerations become a blend of the linearized and the passive ones).
* ``"clip"``: each torque clipped on its own (cheap, but the joints then receive an
  inconsistent set of torques: with strong coupling the resulting accelerations can be far from
  both the commanded and the passive ones).

:attr:`PFLResult.qdd` is always the model's acceleration under the torques actually applied.

Cost per call (``n`` joints, ``k`` tasks of ``p_i`` rows): the model (CRBA + RNEA), one ``l x l``
Cholesky solve with ``m + 1`` right-hand sides, one SVD of a ``p_i x m`` matrix per task and
``O(n m)`` products.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.controllers.priority import Hierarchy, Level, factorize
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, RankConditionError
from ompl_taskspace.spaces.joint_task_space import JointTaskSpace

FloatArray = NDArray[np.float64]

#: what :class:`TaskSpacePFL` does when a required task fails the rank condition
RANK_POLICIES = ("refuse", "damp")
#: how :class:`TaskSpacePFL` meets the torque limits
SATURATION_POLICIES = ("scale", "clip")


class RigidBodyModel(Protocol):
    """``mass_and_bias(x) -> (M, b)`` of ``M(q) q'' + b(q, q') = S^T u`` at the state ``x = (q, q')``."""

    n: int

    def mass_and_bias(self, x: FloatArray) -> tuple[FloatArray, FloatArray]: ...


class PinocchioModel:
    """``M`` (CRBA) and ``b = C q' + g + B q'`` (RNEA) from the robot's Pinocchio model.

    Works for any fixed-base robot whose state uses the package's minimal coordinates
    (:meth:`~ompl_taskspace.robots.robot.Robot.q_from_x`).
    """

    def __init__(self, robot: Any) -> None:
        import pinocchio as pin

        self._pin = pin
        self.robot = robot
        self.model = robot.model
        self.data = robot.new_data()
        self.n = int(robot.n_dofs)
        if self.model.nv != self.n:
            raise InvalidValueError(
                "robot", robot.name, f"a fixed-base model with nv = {self.n} (it has {self.model.nv})"
            )
        self.damping = np.array([d.damping for d in robot.dofs])
        self._lower = np.tril_indices(self.n, -1)

    def mass_and_bias(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        pin = self._pin
        n = self.n
        x = np.asarray(x, dtype=float)
        q = self.robot.q_from_x(x[:n])
        v = x[n : 2 * n]
        M = np.array(pin.crba(self.model, self.data, q))
        M[self._lower] = M.T[self._lower]  # CRBA fills the upper triangle
        b = np.array(pin.nonLinearEffects(self.model, self.data, q, v)) + self.damping * v
        return M, b

    def energy(self, x: FloatArray) -> tuple[float, float]:
        """``(kinetic, potential)`` energy of the state ``x = (q, q')`` [J], from Pinocchio.

        ``T = 1/2 q'^T M(q) q'`` (``pin.computeKineticEnergy``) and ``V = -sum_k m_k g^T c_k(q)``
        (``pin.computePotentialEnergy``: ``c_k`` the world position of link ``k``'s centre of mass, ``g``
        the model's gravity), so ``T + V`` is the mechanical energy the damping dissipates and the torques
        change by their power ``u^T q2'``. ``V``'s zero is the model's origin.
        """
        pin = self._pin
        n = self.n
        x = np.asarray(x, dtype=float)
        q = self.robot.q_from_x(x[:n])
        v = np.ascontiguousarray(x[n : 2 * n])
        kinetic = float(pin.computeKineticEnergy(self.model, self.data, q, v))
        potential = float(pin.computePotentialEnergy(self.model, self.data, q))
        return kinetic, potential


class PlanarChainModel:
    """Closed-form ``M`` and ``b`` of a planar chain in joint coordinates (any N, no Pinocchio).

    From :class:`~ompl_taskspace.robots.planar_dynamics.PlanarChainDynamics`: in absolute angles
    ``phi = T q`` (``T`` lower-triangular ones, ``w = T q'``) the equations are
    ``A phi'' + S w^2 + G = tau_abs`` with ``T^T tau_abs = tau - B q'``, hence

        M = T^T A T,        b = T^T (S w^2 + G) + B q'

    (``T^T`` is a reversed cumulative sum, so both cost ``O(N^2)``).
    """

    def __init__(self, robot: Any, gravity: float | None = None) -> None:
        from ompl_taskspace.robots.planar_dynamics import GRAVITY, PlanarChainDynamics

        dyn = PlanarChainDynamics(robot, gravity=GRAVITY if gravity is None else gravity)
        self.a = dyn.a
        self.g_coeff = dyn.g_coeff
        self.base_angle = dyn.base_angle
        self.damping = dyn.damping
        self.n = dyn.n

    def mass_and_bias(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        n = self.n
        x = np.asarray(x, dtype=float)
        q, v = x[:n], x[n : 2 * n]
        phi = self.base_angle + np.cumsum(q)
        w = np.cumsum(v)
        dphi = phi[:, None] - phi[None, :]
        A = self.a * np.cos(dphi)
        S = self.a * np.sin(dphi)
        AT = np.flip(np.cumsum(np.flip(A, axis=1), axis=1), axis=1)  # A T
        M = np.flip(np.cumsum(np.flip(AT, axis=0), axis=0), axis=0)  # T^T A T
        f = S @ (w * w) + self.g_coeff * np.cos(phi)
        b = np.flip(np.cumsum(np.flip(f))) + self.damping * v
        return M, b

    def energy(self, x: FloatArray) -> tuple[float, float]:
        """``(kinetic, potential)`` energy of the state ``x = (q, q')`` [J], in closed form.

        ``T = 1/2 w^T A(phi) w`` in the absolute angles ``phi = phi0 + cumsum(q)``, ``w = cumsum(q')``
        (:mod:`~ompl_taskspace.robots.planar_dynamics`), and ``V = sum_k g (m_k c_k + l_k s_k) sin(phi_k)``, whose
        gradient is the model's gravity term ``G``: the heights of the centres of mass above the base joint
        times their weights, the zero at the base joint (Pinocchio's :meth:`PinocchioModel.energy` for a chain
        based at the origin).
        """
        n = self.n
        x = np.asarray(x, dtype=float)
        phi = self.base_angle + np.cumsum(x[:n])
        w = np.cumsum(x[n : 2 * n])
        A = self.a * np.cos(phi[:, None] - phi[None, :])
        return float(0.5 * w @ A @ w), float(self.g_coeff @ np.sin(phi))


@dataclass(frozen=True)
class PFLTask:
    """One task of the priority list.

    ``y''_d`` comes from the caller (:meth:`TaskSpacePFL.compute`) or, when the caller gives
    none, from the task's own PD law ``y''_d = kp (target - y) - kd y'`` (angle coordinates of
    the task, its ``angle_mask``, compared the short way round).

    Attributes:
        space: The task space: ``project(x)`` and ``jacobian_and_drift(x) -> (H, H' q')`` (or
            ``jacobian(x)`` and ``jacobian_dot_times_v(x)``).
        required: Whether the rank condition must hold (else: best effort, damped).
        target: Set point ``y*`` of the PD law (None: ``y''_d = -kd y'``).
        kp: Stiffness of the PD law [1/s^2].
        kd: Damping of the PD law [1/s].
        name: Name in messages (default the task space's name).
    """

    space: Any
    required: bool = True
    target: FloatArray | None = None
    kp: float = 0.0
    kd: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (hasattr(self.space, "jacobian_and_drift") or hasattr(self.space, "jacobian_dot_times_v")):
            raise InvalidValueError(
                "space", type(self.space).__name__, "a task space with jacobian_and_drift(x) or jacobian_dot_times_v(x)"
            )
        if not (self.kp >= 0 and self.kd >= 0):
            raise InvalidValueError("kp, kd", (self.kp, self.kd), "non-negative gains")
        if self.target is not None:
            object.__setattr__(self, "target", np.asarray(self.target, dtype=float).reshape(-1))
            dim = getattr(self.space, "dimension", None)
            if dim is not None and self.target.size != int(dim):
                raise InvalidValueError(
                    "target", self.target.tolist(), f"{int(dim)} values (the task space's dimension)"
                )
        if not self.name:
            object.__setattr__(self, "name", str(getattr(self.space, "name", "task")))

    @property
    def dimension(self) -> int:
        return int(self.space.dimension)

    def terms(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, H, H' q')`` at ``x`` (one pass when the space has ``task_terms``)."""
        return task_terms(self.space, x)

    def pd_acceleration(self, x: FloatArray, y: FloatArray, H: FloatArray, n: int) -> FloatArray:
        """``kp (target - y) - kd y'`` (zero gains give zero)."""
        ydot = H @ np.asarray(x, dtype=float)[n : 2 * n]
        out = -self.kd * ydot
        if self.target is not None and self.kp > 0:
            err = self.target - y
            mask = getattr(self.space, "angle_mask", None)
            if mask is not None and np.any(mask):
                err[mask] = np.remainder(err[mask] + math.pi, 2 * math.pi) - math.pi
            out = out + self.kp * err
        return out


@dataclass(frozen=True)
class PFLOptions:
    """Options of :class:`TaskSpacePFL`.

    Attributes:
        rank_policy: ``"refuse"`` or ``"damp"`` when a required task fails the rank condition.
        min_margin: Smallest accepted ``sigma_min`` of a required task's ``Hbar`` [-]; also the
            damping scale (see the module docstring).
        rank_tol: Relative tolerance below which singular values count as zero in the projector.
        posture_kp: Stiffness of the posture objective ``q2''_ref`` [1/s^2].
        posture_kd: Damping of the posture objective [1/s].
        posture: Posture ``q2*`` of the actuated joints [rad] (None: zero, the straight chain).
        saturation: What to do when the linearizing torques exceed the limits: ``"scale"`` or
            ``"clip"`` (see the module docstring).
        joint_weights: Weights ``W`` (one per actuated joint) of the weighted minimum-norm
            resolution (None: ``W = I``, the formula's ``Hbar^+``); see the module docstring.
        scaled_task: Index of the task whose commanded deviation ``"scale"`` shrinks (default 0,
            the first; e.g. 1 when a posture task holds the shape above the steered task).
    """

    rank_policy: str = "refuse"
    min_margin: float = 1e-3
    rank_tol: float = 1e-10
    posture_kp: float = 0.0
    posture_kd: float = 0.0
    posture: tuple[float, ...] | None = None
    saturation: str = "scale"
    joint_weights: tuple[float, ...] | None = None
    scaled_task: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.scaled_task, int) and self.scaled_task >= 0):
            raise InvalidValueError("scaled_task", self.scaled_task, "a task index >= 0")
        if self.joint_weights is not None and not all(w > 0 and math.isfinite(w) for w in self.joint_weights):
            raise InvalidValueError("joint_weights", self.joint_weights, "positive finite weights")
        if self.saturation not in SATURATION_POLICIES:
            raise InvalidValueError("saturation", self.saturation, f"one of {', '.join(SATURATION_POLICIES)}")
        if self.rank_policy not in RANK_POLICIES:
            raise InvalidValueError("rank_policy", self.rank_policy, f"one of {', '.join(RANK_POLICIES)}")
        if not (self.min_margin > 0 and math.isfinite(self.min_margin)):
            raise InvalidValueError("min_margin", self.min_margin, "a positive singular-value threshold")
        if not (0 < self.rank_tol < 1):
            raise InvalidValueError("rank_tol", self.rank_tol, "a relative tolerance in (0, 1)")
        if not (self.posture_kp >= 0 and self.posture_kd >= 0):
            raise InvalidValueError("posture_kp, posture_kd", (self.posture_kp, self.posture_kd), "non-negative gains")


class PFLResult(NamedTuple):
    """What one PFL call computed.

    Attributes:
        u: Torques of the actuated joints, clipped to the limits [N m].
        u_raw: The linearizing torques before clipping [N m].
        qdd: Joint accelerations ``q''`` under the model with the applied torques ``u`` [rad/s^2].
        margins: ``sigma_min(A_i)`` per task (``A_1 = Hbar_1``) [-].
        damped: Per task, whether its inverse was damped (rank condition below ``min_margin``).
        saturated: Whether the linearizing torques exceeded the limits.
        saturation: ``max_i |u_raw,i| / u_max,i`` [-] (above 1 when saturated).
        task_scale: Fraction ``lam`` of task ``scaled_task``'s commanded deviation from its drift that
            the applied torques realise (1 unsaturated; 0 when only the uniform scaling was
            feasible; NaN for ``saturation = "clip"``) [-].
    """

    u: FloatArray
    u_raw: FloatArray
    qdd: FloatArray
    margins: tuple[float, ...]
    damped: tuple[bool, ...]
    saturated: bool
    saturation: float
    task_scale: float = 1.0

    @property
    def margin(self) -> float:
        """The rank-condition margin of the first (highest-priority) task."""
        return self.margins[0]


@dataclass
class PFLStats:
    """Counters of a :class:`TaskSpacePFL` since construction (or :meth:`TaskSpacePFL.reset_stats`)."""

    calls: int = 0
    refusals: int = 0
    damped: int = 0
    saturated: int = 0
    min_margin: float = math.inf
    extra: dict[str, float] = field(default_factory=dict)


class TaskSpacePFL:
    """Task-space PFL with hierarchical redundancy resolution (see the module docstring).

    Args:
        robot: The robot (its ``actuated`` mask splits passive and actuated joints; its effort
            limits bound the torques unless ``control_low/high`` are given).
        tasks: Priority-ordered :class:`PFLTask` list (highest first); may be empty (then only the
            posture objective acts).
        options: :class:`PFLOptions`.
        model: ``M, b`` provider (default :class:`PinocchioModel` of ``robot``).
        control_low, control_high: Torque bounds of the actuated joints [N m].

    Attributes:
        passive, actuated: Joint indices of ``q1`` and ``q2``.
        last: The last :class:`PFLResult`.
        stats: :class:`PFLStats`.
    """

    def __init__(
        self,
        robot: Any,
        tasks: Sequence[PFLTask],
        options: PFLOptions | None = None,
        *,
        model: RigidBodyModel | None = None,
        control_low: Sequence[float] | FloatArray | None = None,
        control_high: Sequence[float] | FloatArray | None = None,
    ) -> None:
        self.robot = robot
        self.options = PFLOptions() if options is None else options
        if not isinstance(self.options, PFLOptions):
            raise ControllerError(f"options must be a PFLOptions, not {type(self.options).__name__}")
        self.tasks = tuple(tasks)
        for t in self.tasks:
            if not isinstance(t, PFLTask):
                raise ControllerError(f"tasks must be PFLTask objects, got {type(t).__name__}")
        mask = np.asarray(robot.actuated, dtype=bool)
        self.n = int(mask.size)
        self.passive = np.flatnonzero(~mask)
        self.actuated = np.flatnonzero(mask)
        self.m = int(self.actuated.size)
        if self.m == 0:
            raise ControllerError(f"robot '{robot.name}' has no actuated joint: nothing to feedback-linearize")
        for t in self.tasks:
            if getattr(t.space, "n_q", self.n) != self.n:
                raise ControllerError(f"task '{t.name}' is defined on {t.space.n_q} joints; the robot has {self.n}")
        self.model: RigidBodyModel = PinocchioModel(robot) if model is None else model
        if self.model.n != self.n:
            raise ControllerError(f"the dynamics model has {self.model.n} joints; the robot has {self.n}")
        if control_high is None:
            high = np.array([robot.dofs[i].effort for i in self.actuated], dtype=float)
        else:
            high = np.broadcast_to(np.asarray(control_high, dtype=float), (self.m,)).copy()
        low = -high if control_low is None else np.broadcast_to(np.asarray(control_low, dtype=float), (self.m,)).copy()
        if not (np.all(low < high) and np.all(low <= 0) and np.all(high >= 0)):
            raise InvalidValueError("torque bounds", (low.tolist(), high.tolist()), "low <= 0 <= high, low < high")
        self.control_low, self.control_high = low, high
        self._umax = np.maximum(np.maximum(-low, high), 1e-300)
        posture = self.options.posture
        if posture is not None and len(posture) != self.m:
            raise InvalidValueError("posture", posture, f"{self.m} values (one per actuated joint)")
        self._posture = np.zeros(self.m) if posture is None else np.asarray(posture, dtype=float)
        if self.options.saturation == "scale" and self.tasks and self.options.scaled_task >= len(self.tasks):
            # (the "scale" branch would silently clip instead)
            raise InvalidValueError(
                "scaled_task", self.options.scaled_task, f"the index of one of the {len(self.tasks)} tasks (0-based)"
            )
        weights = self.options.joint_weights
        if weights is not None and len(weights) != self.m:
            raise InvalidValueError("joint_weights", weights, f"{self.m} values (one per actuated joint)")
        # q2'' = W^-1/2 xi: the hierarchy runs on xi with Hbar W^-1/2 (None: unweighted)
        self._w_inv_sqrt = None if weights is None else 1.0 / np.sqrt(np.asarray(weights, dtype=float))
        self._wraps = np.array([d.wraps for d in robot.dofs], dtype=bool)[self.actuated]
        # a top task that selects actuated joints has Hbar = E (a row selection): constant factors,
        # no SVD (U = I, gains 1, P_1 = I - E^T E); they are kept read-only
        self._top_selection: tuple[FloatArray, FloatArray, FloatArray] | None = None
        pos = {int(j): k for k, j in enumerate(self.actuated)}
        top = self.tasks[0].space if self.tasks else None
        if isinstance(top, JointTaskSpace) and all(int(j) in pos for j in top.indices):
            sel = np.array([pos[int(j)] for j in top.indices], dtype=np.intp)
            P0 = np.eye(self.m)
            P0[sel, sel] = 0.0
            self._top_selection = (_frozen(np.eye(sel.size)), _frozen(np.ones(sel.size)), _frozen(P0))
        self._i11 = np.ix_(self.passive, self.passive)
        self._i12 = np.ix_(self.passive, self.actuated)
        self.last: PFLResult | None = None
        self.stats = PFLStats()

    def reset_stats(self) -> None:
        self.stats = PFLStats()

    # ----------------------------------------------------------------- the maths
    def reduced(self, x: FloatArray) -> tuple[list[FloatArray], list[FloatArray], dict[str, Any]]:
        """``Hbar_i`` and ``c_i`` of every task at ``x``, and the model and task terms (module docstring)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (2 * self.n,):
            raise InvalidValueError("x", x.tolist(), f"a state (q, q') of {2 * self.n} values")
        M, b = self.model.mass_and_bias(x)
        p, a = self.passive, self.actuated
        rhs = np.empty((p.size, self.m + 1))
        rhs[:, : self.m] = M[self._i12]  # M12
        rhs[:, self.m] = -b[p]  # tau1
        if p.size == 1:
            X = rhs / M[p[0], p[0]]  # M11^-1 [M12, tau1]
        elif p.size:
            L = np.linalg.cholesky(M[self._i11])
            X = np.linalg.solve(L.T, np.linalg.solve(L, rhs))
        else:
            X = rhs
        Hbars: list[FloatArray] = []
        cs: list[FloatArray] = []
        task_terms = []
        for t in self.tasks:
            y, H, d = t.terms(x)
            task_terms.append((y, H))
            H1, H2 = H[:, p], H[:, a]
            Hbars.append(H2 - H1 @ X[:, : self.m])
            cs.append(d + H1 @ X[:, self.m])
        return Hbars, cs, {"M": M, "b": b, "X": X, "tasks": task_terms}

    def rank_margin(self, x: FloatArray, task: int = 0) -> float:
        """``sigma_min(Hbar)`` of task ``task`` alone at ``x`` (0 when ``p > m``)."""
        Hbars, _, _ = self.reduced(x)
        return _sigma_min(Hbars[task])

    def compute(
        self,
        x: FloatArray,
        accelerations: Sequence[FloatArray | None] | None = None,
        qdd2_ref: FloatArray | None = None,
        reduced: tuple[list[FloatArray], list[FloatArray], dict[str, Any]] | None = None,
    ) -> PFLResult:
        """The PFL torques at ``x`` for desired task accelerations (highest priority first).

        Args:
            x: State ``(q, q')``.
            accelerations: ``y''_d`` per task; a missing or None entry uses the task's PD law.
            qdd2_ref: Null-space reference ``q2''_ref`` (default the posture objective).
            reduced: :meth:`reduced` of this same ``x``, when the caller has it already.

        Raises:
            RankConditionError: A required task fails the rank condition and ``rank_policy`` is ``"refuse"``.
        """
        x = np.asarray(x, dtype=float)
        n, m = self.n, self.m
        Hbars, cs, terms = self.reduced(x) if reduced is None else reduced
        rs = self._residuals(x, accelerations, (Hbars, cs, terms))
        self.stats.calls += 1
        ws = self._w_inv_sqrt
        hierarchy = self._factors((Hbars, cs, terms))
        margins, damped = hierarchy.margins, hierarchy.damped
        self._refuse_on_rank_failure(margins)
        if qdd2_ref is None:
            qdd2_ref = self._posture_reference(x)
        ref = np.asarray(qdd2_ref, dtype=float)
        P = hierarchy.projector
        null_term = P @ ref if ws is None else ws * (P @ (ref / ws))
        X = terms["X"]
        M, b = terms["M"], terms["b"]
        a_idx = self.actuated

        def joint_accelerations(residuals: list[FloatArray]) -> FloatArray:
            z = hierarchy.solve(residuals)
            qdd = np.empty(n)
            qdd2 = (z if ws is None else ws * z) + null_term
            qdd[a_idx] = qdd2
            qdd[self.passive] = X[:, m] - X[:, :m] @ qdd2
            return qdd

        qdd = joint_accelerations(rs)
        u_raw = M[a_idx] @ qdd + b[a_idx]
        low, high = self.control_low, self.control_high
        saturation = float((np.abs(u_raw) / self._umax).max())
        saturated = bool(((u_raw < low) | (u_raw > high)).any())
        task_scale = 1.0
        u = u_raw
        opts = self.options
        if saturated:
            j = opts.scaled_task
            if opts.saturation == "scale" and j < len(self.tasks):
                # task j following its drift (r_j = 0), everything else as computed
                qdd0 = joint_accelerations([np.zeros_like(r) if i == j else r for i, r in enumerate(rs)])
                u0 = M[a_idx] @ qdd0 + b[a_idx]
                if np.all((u0 >= low) & (u0 <= high)):
                    task_scale = _largest_step(u0, u_raw - u0, low, high)
                    u = u0 + task_scale * (u_raw - u0)
                else:
                    task_scale = 0.0
                    u = u_raw / saturation
            else:
                task_scale = math.nan
                u = np.clip(u_raw, low, high)
            u = np.clip(u, low, high)  # rounding
            tau = b.copy()
            tau[a_idx] -= u
            qdd = np.linalg.solve(M, -tau)  # the model's accelerations under the applied torques
        st = self.stats
        st.damped += any(damped)
        st.saturated += saturated
        if margins:
            st.min_margin = min(st.min_margin, margins[0])
        self.last = PFLResult(u, u_raw, qdd, margins, damped, saturated, saturation, task_scale)
        return self.last

    def _residuals(
        self,
        x: FloatArray,
        accelerations: Sequence[FloatArray | None] | None,
        reduced: tuple[list[FloatArray], list[FloatArray], dict[str, Any]],
    ) -> list[FloatArray]:
        """``r_i = y''_d,i - c_i`` of every task (a missing or None ``y''_d,i``: the task's PD law)."""
        _, cs, terms = reduced
        acc = list(accelerations or [])
        rs: list[FloatArray] = []
        for i, t in enumerate(self.tasks):
            ydd = acc[i] if i < len(acc) and acc[i] is not None else None
            if ydd is None:
                y, H = terms["tasks"][i]
                ydd = t.pd_acceleration(x, y, H, self.n) if (t.kp > 0 or t.kd > 0) else np.zeros(t.dimension)
            rs.append(np.asarray(ydd, dtype=float).reshape(-1) - cs[i])
        return rs

    def linear_accelerations(
        self,
        x: FloatArray,
        accelerations: Sequence[FloatArray | None] | None = None,
        reduced: tuple[list[FloatArray], list[FloatArray], dict[str, Any]] | None = None,
    ) -> FloatArray:
        """The joint accelerations ``q''`` (all ``n`` joints) the PFL resolves for ``accelerations`` at ``x``,
        torque limits left out (the ``qdd`` of :meth:`compute` before saturation; arguments as there).

        ``q2'' = z_k + P_k q2''_ref`` (the hierarchy's solution and the posture objective in what is left),
        ``q1'' = M11^-1 (tau1 - M12 q2'')``. It is affine in each task's ``y''_d`` with slope
        :meth:`acceleration_map`.
        """
        x = np.asarray(x, dtype=float)
        reduced = self.reduced(x) if reduced is None else reduced
        rs = self._residuals(x, accelerations, reduced)
        hierarchy = self._factors(reduced)
        ws = self._w_inv_sqrt
        ref = self._posture_reference(x)
        P = hierarchy.projector
        z = hierarchy.solve(rs)
        qdd2 = (z if ws is None else ws * z) + (P @ ref if ws is None else ws * (P @ (ref / ws)))
        X = reduced[2]["X"]
        qdd = np.empty(self.n)
        qdd[self.actuated] = qdd2
        qdd[self.passive] = X[:, self.m] - X[:, : self.m] @ qdd2
        return qdd

    def acceleration_map(
        self,
        x: FloatArray,
        task: int,
        reduced: tuple[list[FloatArray], list[FloatArray], dict[str, Any]] | None = None,
    ) -> FloatArray:
        """``G = dq''/dy''_d`` of task ``task`` at ``x``: the joint accelerations ``(n, p)`` per unit of
        that task's commanded acceleration, through the hierarchy as :meth:`compute` resolves it
        (the lower tasks' corrections included; torque saturation and rank refusal left out:
        damped inverses are used where the rank condition fails).

        ``q''`` is affine in each task's ``y''_d``, so ``q''(y''_d + e) = q''(y''_d) + G e`` while no
        torque saturates.
        """
        x = np.asarray(x, dtype=float)
        if not 0 <= task < len(self.tasks):
            raise ControllerError(f"task {task} is not one of the {len(self.tasks)} PFL tasks")
        reduced = self.reduced(x) if reduced is None else reduced
        terms = reduced[2]
        D = self._factors(reduced).sensitivity(task)  # dz/dr_task
        ws = self._w_inv_sqrt
        D2 = D if ws is None else ws[:, None] * D
        G = np.empty((self.n, D.shape[1]))
        G[self.actuated] = D2
        G[self.passive] = -terms["X"][:, : self.m] @ D2
        return G

    def _factors(self, reduced: tuple[list[FloatArray], list[FloatArray], dict[str, Any]]) -> Hierarchy:
        """:meth:`_hierarchy` of a :meth:`reduced` result, computed once per result (kept in it)."""
        terms = reduced[2]
        factors = terms.get("factors")
        if factors is None:
            factors = terms["factors"] = self._hierarchy(reduced[0])
        return factors

    def _refuse_on_rank_failure(self, margins: Sequence[float]) -> None:
        """Raise for the first required task below ``min_margin`` when ``rank_policy`` is ``"refuse"``."""
        opts = self.options
        if opts.rank_policy != "refuse":
            return
        for t, sig_min in zip(self.tasks, margins, strict=True):
            if sig_min < opts.min_margin and t.required:
                self.stats.refusals += 1
                self.stats.min_margin = min(self.stats.min_margin, sig_min)
                raise RankConditionError(t.name, sig_min, opts.min_margin, t.dimension, self.m)

    def _hierarchy(self, Hbars: list[FloatArray]) -> Hierarchy:
        """The recursion on the weighted ``Hbar_i W^-1/2`` (:func:`~ompl_taskspace.controllers.priority.factorize`:
        the factors of each ``A_i^#``, the final projector ``P_k``, the margins and the damping
        flags; module docstring). Tasks below ``min_margin`` are damped here;
        :meth:`_refuse_on_rank_failure` applies ``"refuse"``."""
        opts = self.options
        ws = self._w_inv_sqrt
        Hws = Hbars if ws is None else [Hb * ws for Hb in Hbars]
        top = None
        if self._top_selection is not None and ws is None:
            # A_1 = E (rows of the identity): U = I, singular values 1, V^T = E, P_1 = I - E^T E
            eye, ones, P1 = self._top_selection
            top = (Level(eye, ones, Hws[0], 1.0, int(ones.size), False), P1)
        return factorize(Hws, self.m, opts.rank_tol, opts.min_margin, top=top)

    def margins(self, x: FloatArray) -> tuple[float, ...]:
        """The rank-condition margins ``sigma_min(A_i)`` of every task at ``x`` (no torques, never raises)."""
        return self._factors(self.reduced(x)).margins

    def _posture_reference(self, x: FloatArray) -> FloatArray:
        opts = self.options
        if opts.posture_kp == 0 and opts.posture_kd == 0:
            return np.zeros(self.m)
        q2 = x[self.actuated]
        v2 = x[self.n + self.actuated]
        err = self._posture - q2
        err[self._wraps] = np.remainder(err[self._wraps] + math.pi, 2 * math.pi) - math.pi
        return opts.posture_kp * err - opts.posture_kd * v2

    def task_accelerations(self, x: FloatArray, qdd: FloatArray) -> list[FloatArray]:
        """``y_i'' = H_i q'' + H_i' q'`` of every task for joint accelerations ``qdd``."""
        out = []
        for t in self.tasks:
            _, H, d = t.terms(x)
            out.append(H @ qdd + d)
        return out

    def parameters(self) -> dict[str, str]:
        """The options as text (for benchmark logs)."""
        out = {f.name: str(getattr(self.options, f.name)) for f in fields(self.options)}
        out["tasks"] = " > ".join(f"{t.name}{'' if t.required else ' (best effort)'}" for t in self.tasks)
        return out


def task_terms(space: Any, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(y, H, H' q')`` of a task space at ``x``: its ``task_terms(x)``, else ``project`` with
    ``jacobian_and_drift(x)``, else ``project``, ``jacobian`` and ``jacobian_dot_times_v``."""
    if hasattr(space, "task_terms"):
        y, H, d = space.task_terms(x)
    elif hasattr(space, "jacobian_and_drift"):
        H, d = space.jacobian_and_drift(x)
        y = space.project(x)
    else:
        y, H, d = space.project(x), space.jacobian(x), space.jacobian_dot_times_v(x)
    return np.asarray(y, dtype=float), np.asarray(H, dtype=float), np.asarray(d, dtype=float).reshape(-1)


def _largest_step(u0: FloatArray, du: FloatArray, low: FloatArray, high: FloatArray) -> float:
    """The largest ``lam`` in [0, 1] with ``low <= u0 + lam du <= high`` (``u0`` inside the bounds)."""
    lam = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(du > 0, (high - u0) / du, np.inf)
        down = np.where(du < 0, (low - u0) / du, np.inf)
    lam = min(lam, float(up.min(initial=np.inf)), float(down.min(initial=np.inf)))
    return max(0.0, lam)


def _frozen(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


def _sigma_min(A: FloatArray) -> float:
    if A.shape[0] > A.shape[1]:
        return 0.0
    s = np.linalg.svd(A, compute_uv=False)
    return float(s[-1]) if s.size else 0.0
