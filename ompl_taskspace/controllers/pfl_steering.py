"""TS-RRT's extension for underactuated robots: steer the task toward a sample through PFL.

Shkolnik & Tedrake, IROS 2008 (thesis ch. 4): under task-space PFL the task ``y`` of an
underactuated robot behaves as a double integrator ``y'' = y''_d`` (while the rank condition and
the torque limits hold), whatever the number of joints. TS-RRT can therefore extend its tree
toward a task-space sample with a controller that knows nothing of the robot but the task:

* the planning space is the phase ``z = (w y, s w y')`` of a task ``y``
  (:class:`~ompl_taskspace.spaces.phase_task_space.PhaseTaskSpace`) or the task position ``y``;
  ``task_rows`` says which coordinates of ``y`` each *steered* PFL task tracks (``steered_tasks``,
  default the first task tracking all of ``y``); coordinates steered by no task (and PFL tasks
  not steered, with their own PD laws) still shape the nearest-neighbour metric;
* toward a target ``z_t``, per coordinate the constant acceleration ``a`` over the horizon ``T``
  that lands nearest to it in the planning metric,

      a = argmin_a (y + y' T + a T^2 / 2 - y_t)^2 + s^2 (y' + a T - y'_t)^2
        = (T^2 / 2 e_p + s^2 T e_v) / (T^4 / 4 + s^2 T^2),   e_p = (y_t - y) - y' T,  e_v = y'_t - y'

  (``y_t - y`` taken the short way round for angles; with a position-only planning space
  ``s = 0`` and ``a = 2 e_p / T^2``), clipped to ``||a|| <= max_task_acceleration`` per task;
* kept near the task's *drift*: with the actuated joints not accelerating the task accelerates
  by ``c`` (gravity, Coriolis: ``y'' = Hbar q2'' + c``), and commanding far from it costs large
  joint accelerations (it folds a chain). The deviation ``a - c`` is bounded by
  ``max_task_deviation`` ``delta`` (``||a - c|| <= delta``) and by a joint-acceleration budget
  ``alpha`` (``max_joint_acceleration``: ``||Hbar^+ (a - c)|| <= alpha``, which near a rank
  failure shrinks the task's authority instead of spinning the joints up);
* the PFL controller (:class:`~ompl_taskspace.controllers.pfl.TaskSpacePFL`) turns the steered
  tasks' ``y''_d = a``, the other tasks' PD laws and the posture objective into torques within
  the torque limits.

*Unsteered coordinates* (``unsteered_weight`` ``mu > 0``, off by default): planning coordinates that no
PFL task steers (the hip of the swing-up's ``(theta_com, q_hip)``) still move with the steered ones:
``q''`` is affine in the steered residuals ``r = y''_d - c`` (:meth:`~TaskSpacePFL.acceleration_map`
``G``), so an unsteered coordinate ``u = h_u(q)`` accelerates by ``u'' = a0_u + H_u G r`` with ``a0_u``
its acceleration with the steered tasks at their drifts (:meth:`~TaskSpacePFL.linear_accelerations`).
Over the horizon the planning metric's cost of constant accelerations ``a`` is, per coordinate,
``w_k^2 (T^4 / 4 + s^2 T^2) (a_k - a*_k)^2`` plus a constant (``a*`` the optima above), so the steered
accelerations are the weighted least squares
``min_r sum_steered w_k^2 (c_k + r_k - a*_k)^2 + mu sum_unsteered w_k^2 (a0_u + H_u G r - a*_u)^2``,
then bounded as above. With ``mu = 1`` the steering aims at the whole planning-space sample; with a
weak coupling (a small ``Hbar``: a little COM motion moves the hip a lot) the unsteered rows dominate.

A *capture* controller (optional) takes over inside its basin whatever the target: a swing-up
ends with a balancing controller (an LQR about the upright), which the task-space search alone
would have to imitate by chance.

The command is re-planned every ``steps`` propagation steps (default 1): TS-RRT asks for one
command per step, so each tree edge carries one constant torque over one step and the
``oc.PathControl`` re-propagates exactly through the OMPL propagator.

*Lead* (``lead_time`` ``t_l > 0``, off by default): a torque held over a step of length ``dt``
meets the states of the whole step, not only its first, and where the plant has fast modes
(a light chain balanced upright) the linearizing torque of the step's first state leaves a
growing error. With a lead the command is computed twice: first at ``x`` (its joint
accelerations ``q''`` under the model), then at the state predicted ``t_l`` ahead,
``(q + q' t_l + q'' t_l^2 / 2, q' + q'' t_l)``, whose torques are returned (``t_l = dt / 2``: the
midpoint of the hold). It doubles the cost of a command. A
:class:`~ompl_taskspace.core.exceptions.RankConditionError` from the PFL propagates to TS-RRT, which
counts it as a refusal and ends the extension.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.controllers.base import Command
from ompl_taskspace.controllers.pfl import TaskSpacePFL, task_terms
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError
from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace, position_velocity

FloatArray = NDArray[np.float64]


def predict_state(x: FloatArray, qdd: FloatArray, t: float) -> FloatArray:
    """The state ``t`` ahead of ``x = (q, q')`` under constant joint accelerations ``qdd``:
    ``(q + q' t + q'' t^2 / 2, q' + q'' t)`` (a new array)."""
    n = int(np.size(qdd))
    out = np.array(x, dtype=float)
    v = out[n : 2 * n].copy()
    out[:n] += v * t + 0.5 * qdd * t * t
    out[n : 2 * n] += qdd * t
    return out


@dataclass(frozen=True)
class PFLSteeringOptions:
    """Options of :class:`PFLSteeringController`.

    Attributes:
        horizon: Steering horizon ``T`` [s].
        max_task_acceleration: Bound on ``||y''_d||`` [task units/s^2].
        max_joint_acceleration: Budget ``alpha`` on ``||Hbar^+ (y''_d - c)||`` [rad/s^2] (inf: none).
        max_task_deviation: Bound ``delta`` on ``||y''_d - c||`` [task units/s^2] (inf: none).
        steps: Propagation steps per command (1: torques recomputed at every step).
        max_joint_rate: Joint rate bound [rad/s] the deviation ``y''_d - c`` must not push a joint
            past within ``rate_horizon`` (inf: none; module docstring).
        rate_horizon: The look-ahead of that bound [s].
        lead_time: The torques are those of the state predicted this far ahead [s] (0: of the
            state itself; module docstring).
        unsteered_weight: Weight ``mu`` of the planning coordinates no task steers in the choice of
            the steered accelerations, relative to the planning metric's (0: they are ignored;
            module docstring, "Unsteered coordinates") [-].
    """

    horizon: float = 0.5
    max_task_acceleration: float = 30.0
    max_joint_acceleration: float = math.inf
    max_task_deviation: float = math.inf
    steps: int = 1
    max_joint_rate: float = math.inf
    rate_horizon: float = 0.05
    lead_time: float = 0.0
    unsteered_weight: float = 0.0

    def __post_init__(self) -> None:
        if not (self.horizon > 0 and math.isfinite(self.horizon)):
            raise InvalidValueError("horizon", self.horizon, "a positive duration [s]")
        if not self.max_task_acceleration > 0:
            raise InvalidValueError("max_task_acceleration", self.max_task_acceleration, "a positive bound")
        if not self.max_joint_acceleration > 0:
            raise InvalidValueError(
                "max_joint_acceleration", self.max_joint_acceleration, "a positive bound (inf: none)"
            )
        if not self.max_task_deviation > 0:
            raise InvalidValueError("max_task_deviation", self.max_task_deviation, "a positive bound (inf: none)")
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise InvalidValueError("steps", self.steps, "an integer >= 1")
        if not self.max_joint_rate > 0:
            raise InvalidValueError("max_joint_rate", self.max_joint_rate, "a positive rate [rad/s] (inf: none)")
        if not (self.rate_horizon > 0 and math.isfinite(self.rate_horizon)):
            raise InvalidValueError("rate_horizon", self.rate_horizon, "a positive duration [s]")
        if not (self.lead_time >= 0 and math.isfinite(self.lead_time)):
            raise InvalidValueError("lead_time", self.lead_time, "a non-negative duration [s] (0: off)")
        if not (self.unsteered_weight >= 0 and math.isfinite(self.unsteered_weight)):
            raise InvalidValueError("unsteered_weight", self.unsteered_weight, "a finite weight >= 0 (0: off)")


class PFLSteeringController:
    """``controller(x, target) -> Command(u, steps)``: PFL toward a task-space target.

    Args:
        pfl: The PFL controller; its first task is the one steered.
        planning_space: The space TS-RRT samples: a :class:`PhaseTaskSpace` of a position task
            space, or a position task space itself.
        options: :class:`PFLSteeringOptions`.
        task_rows: For each of the first PFL tasks, which coordinates of the planning space's
            task it tracks (default: the first PFL task is the planning task itself). E.g. a
            planning task ``(theta_com, r_com)`` with PFL tasks ``theta_com`` then ``r_com``:
            ``[[0], [1]]``. PFL tasks not steered use their own PD laws.
        steered_tasks: Which PFL tasks the ``task_rows`` drive (default the first ones), e.g.
            ``[1]`` when a posture task has the highest priority.
        capture: A terminal controller with ``cost(x)`` and ``__call__(x) -> u`` (e.g. the
            :class:`~ompl_taskspace.controllers.lqr.EquilibriumLQR` of the goal) that replaces the
            steering wherever ``cost(x) <= capture_cost``, whatever the target.
        capture_cost: Its basin threshold.

    Attributes:
        commands: Commands computed.
        saturated: Commands whose torques were clipped.
        last_acceleration: ``y''_d`` of the last command.
    """

    def __init__(
        self,
        pfl: TaskSpacePFL,
        planning_space: Any,
        options: PFLSteeringOptions | None = None,
        *,
        task_rows: Sequence[Sequence[int]] | None = None,
        steered_tasks: Sequence[int] | None = None,
        capture: Any | None = None,
        capture_cost: float = 0.0,
    ) -> None:
        if not pfl.tasks:
            raise ControllerError("the PFL controller has no task to steer")
        self.pfl = pfl
        self.options = PFLSteeringOptions() if options is None else options
        if isinstance(planning_space, PhaseTaskSpace):
            task = planning_space.task
            self.scale = planning_space.velocity_scale
            self.weights = planning_space.weights
        else:
            task = planning_space
            self.scale = 0.0
            self.weights = np.ones(int(task.dimension))
        self.planning_space = planning_space
        self.task = task
        self.p = int(task.dimension)
        if steered_tasks is None:
            steered_tasks = list(range(len(task_rows) if task_rows is not None else 1))
        self.steered = [int(i) for i in steered_tasks]
        if any(not 0 <= i < len(pfl.tasks) for i in self.steered) or len(set(self.steered)) != len(self.steered):
            raise ControllerError(f"steered_tasks {self.steered} must be distinct PFL task indices < {len(pfl.tasks)}")
        if task_rows is None:
            if task is not pfl.tasks[self.steered[0]].space:
                raise ControllerError(
                    f"the planning space's task '{task.name}' is not the steered PFL task "
                    f"'{pfl.tasks[self.steered[0]].name}': "
                    "give task_rows (which planning-task coordinates each PFL task tracks)"
                )
            task_rows = [list(range(self.p))]
        rows = [np.asarray(r, dtype=int).reshape(-1) for r in task_rows]
        if len(rows) != len(self.steered):
            raise ControllerError(f"task_rows names {len(rows)} tasks but steered_tasks {len(self.steered)}")
        for r, i in zip(rows, self.steered, strict=True):
            if r.size != pfl.tasks[i].dimension or np.any((r < 0) | (r >= self.p)):
                raise ControllerError(
                    f"task_rows {r.tolist()} must pick {pfl.tasks[i].dimension} of the planning task's "
                    f"{self.p} coordinates for PFL task '{pfl.tasks[i].name}'"
                )
        self.task_rows = rows
        steered_rows = {int(k) for r in rows for k in r}
        #: planning-task coordinates no PFL task steers, and the task spaces that give their terms
        self.unsteered = np.array([k for k in range(self.p) if k not in steered_rows], dtype=int)
        self._unsteered_parts = _row_parts(task, self.unsteered)
        mask = getattr(task, "angle_mask", None)
        self._angles = np.zeros(self.p, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        self.capture = capture
        self.capture_cost = float(capture_cost)
        self.captures = 0
        self.commands = 0
        self.saturated = 0
        self.last_acceleration = np.zeros(self.p)

    def _task_state(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        if isinstance(self.planning_space, PhaseTaskSpace):
            return self.planning_space.task_state(x)
        return position_velocity(self.task, x)

    def acceleration_toward(self, x: FloatArray, target: FloatArray, reduced: Any = None) -> list[FloatArray]:
        """The constant task accelerations toward ``target``, one per steered PFL task (module docstring).

        Args:
            x: State ``(q, q')``.
            target: Planning-space target.
            reduced: The PFL's :meth:`~TaskSpacePFL.reduced` of ``x`` (computed when omitted).
        """
        y, ydot = self._task_state(x)
        target = np.asarray(target, dtype=float).reshape(-1)
        p, T, s = self.p, self.options.horizon, self.scale
        dy = target[:p] / self.weights - y
        dy[self._angles] = np.remainder(dy[self._angles] + math.pi, 2 * math.pi) - math.pi
        e_p = dy - ydot * T
        if s > 0:
            e_v = target[p : 2 * p] / (s * self.weights) - ydot
            a = (0.5 * T * T * e_p + s * s * T * e_v) / (0.25 * T**4 + s * s * T * T)
        else:
            a = 2.0 * e_p / (T * T)
        out = []
        amax = self.options.max_task_acceleration
        alpha = self.options.max_joint_acceleration
        delta = self.options.max_task_deviation
        rate = self.options.max_joint_rate
        Hbars, cs = (None, None)
        fit = self.options.unsteered_weight > 0 and self.unsteered.size > 0
        if math.isfinite(alpha) or math.isfinite(delta) or math.isfinite(rate) or fit:
            reduced = self.pfl.reduced(x) if reduced is None else reduced
            Hbars, cs, _ = reduced
        steered_a = [a[rows] for rows in self.task_rows]
        if fit:
            steered_a = self._fit_unsteered(x, a, reduced)
        for i, ai in zip(self.steered, steered_a, strict=True):
            norm = math.sqrt(float(ai @ ai))
            if norm > amax:
                ai = ai * (amax / norm)
            if Hbars is not None and cs is not None:
                dev = ai - cs[i]
                dn = math.sqrt(float(dev @ dev))
                if dn > delta:
                    dev = dev * (delta / dn)
                if math.isfinite(alpha):
                    w = np.linalg.lstsq(Hbars[i], dev, rcond=None)[0]  # Hbar^+ (a - c)
                    wn = math.sqrt(float(w @ w))
                    if wn > alpha:
                        dev = dev * (alpha / wn)
                if math.isfinite(rate):
                    dev = dev * self._rate_scale(x, self.pfl.acceleration_map(x, i, reduced) @ dev, rate)
                ai = cs[i] + dev
            out.append(ai)
        return out

    def _fit_unsteered(self, x: FloatArray, a: FloatArray, reduced: Any) -> list[FloatArray]:
        """The steered tasks' accelerations that land the whole planning task nearest to the target
        (module docstring, "Unsteered coordinates"); ``a`` the per-coordinate optimum ``a*``."""
        pfl = self.pfl
        _, cs, _ = reduced
        acc: list[FloatArray | None] = [None] * len(pfl.tasks)
        for i in self.steered:
            acc[i] = cs[i]
        q0 = pfl.linear_accelerations(x, acc, reduced)  # the steered tasks at their drifts
        H_u, d_u = _rows_terms(self._unsteered_parts, x, self.unsteered.size)
        a0_u = H_u @ q0 + d_u
        maps = [pfl.acceleration_map(x, i, reduced) for i in self.steered]
        sizes = [G.shape[1] for G in maps]
        B_u = H_u @ np.hstack(maps)  # d(unsteered y'')/d(r), r the steered residuals stacked
        w = self.weights
        mu = math.sqrt(self.options.unsteered_weight)
        rows_s = np.concatenate(self.task_rows)
        A = np.vstack([np.diag(w[rows_s]), mu * w[self.unsteered][:, None] * B_u])
        c_s = np.concatenate([cs[i] for i in self.steered])
        rhs = np.concatenate([w[rows_s] * (a[rows_s] - c_s), mu * w[self.unsteered] * (a[self.unsteered] - a0_u)])
        r = np.linalg.lstsq(A, rhs, rcond=None)[0]
        out, k = [], 0
        for i, size in zip(self.steered, sizes, strict=True):
            out.append(cs[i] + r[k : k + size])
            k += size
        return out

    def _rate_scale(self, x: FloatArray, qdd: FloatArray, rate: float) -> float:
        """The largest ``lam`` in [0, 1] keeping ``|q' + tau lam q''| <= rate`` where ``q''`` pushes outward."""
        n = self.pfl.n
        v = np.asarray(x, dtype=float)[n : 2 * n]
        tau = self.options.rate_horizon
        lam = 1.0
        up, down = qdd > 0, qdd < 0
        if up.any():
            lam = min(lam, float(np.maximum(0.0, (rate - v[up]) / (tau * qdd[up])).min()))
        if down.any():
            lam = min(lam, float(np.maximum(0.0, (-rate - v[down]) / (tau * qdd[down])).min()))
        return lam

    def __call__(self, x: FloatArray, target: FloatArray) -> Command:
        x = np.asarray(x, dtype=float)
        self.commands += 1
        if self.capture is not None and self.capture.cost(x) <= self.capture_cost:
            self.captures += 1  # inside the balancing controller's basin: it takes over
            return Command(self.capture(x), self.options.steps)
        result = self._pfl_command(x, target)
        lead = self.options.lead_time
        if lead > 0:  # the torques of the state predicted `lead` ahead under these accelerations
            result = self._pfl_command(predict_state(x, result.qdd, lead), target)
        self.saturated += result.saturated
        return Command(result.u, self.options.steps)

    def _pfl_command(self, x: FloatArray, target: FloatArray) -> Any:
        """The PFL result for the steered accelerations toward ``target`` at ``x``."""
        reduced = self.pfl.reduced(x)
        steered = self.acceleration_toward(x, target, reduced)
        self.last_acceleration = steered[0]
        acc: list[FloatArray | None] = [None] * len(self.pfl.tasks)
        for i, a in zip(self.steered, steered, strict=True):
            acc[i] = a
        return self.pfl.compute(x, acc, reduced=reduced)

    def with_options(self, **changes: Any) -> PFLSteeringController:
        """A steering controller like this one (the same PFL, rows and capture) with ``changes`` to its options."""
        other = copy.copy(self)
        other.options = dataclasses.replace(self.options, **changes)
        other.commands = other.saturated = other.captures = 0
        return other

    def parameters(self) -> dict[str, str]:
        """The steering and PFL options as text (for benchmark logs)."""
        out = {f.name: str(getattr(self.options, f.name)) for f in fields(self.options)}
        out.update(self.pfl.parameters())
        return out


def _row_parts(task: Any, rows: NDArray[np.int64]) -> list[tuple[Any, NDArray[np.int64], NDArray[np.int64]]]:
    """``(task space, its rows, their places in rows)`` giving the terms of ``rows`` of ``task``: the parts of
    a stacked task space that hold them (each evaluated alone), else the task itself."""
    if rows.size == 0:
        return []
    parts = getattr(task, "parts", None)
    if parts is None:
        return [(task, rows, np.arange(rows.size))]
    out, start = [], 0
    for part in parts:
        stop = start + int(part.dimension)
        mine = np.flatnonzero((rows >= start) & (rows < stop))
        if mine.size:
            out.append((part, rows[mine] - start, mine))
        start = stop
    return out


def _rows_terms(parts: Any, x: FloatArray, count: int) -> tuple[FloatArray, FloatArray]:
    """``(H, H' q')`` of the rows :func:`_row_parts` chose, in their order."""
    H = np.empty((count, int(np.size(x)) // 2))
    d = np.empty(count)
    for space, rows, places in parts:
        _, Hp, dp = task_terms(space, x)
        H[places] = Hp[rows]
        d[places] = dp[rows]
    return H, d
