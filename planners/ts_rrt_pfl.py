"""Kinodynamic TS-RRT for underactuated robots: task-space PFL extensions (thesis ch. 4).

Shkolnik, A. and Tedrake, R., "High-dimensional underactuated motion planning via task space
control", IEEE/RSJ IROS 2008; A. Shkolnik, PhD thesis, MIT 2010, ch. 4 (contributions 3 and 4).

:class:`~ompl_taskspace.planners.ts_rrt.TSRRT` searches in a task space and extends with a
task-space controller. For an underactuated robot the controller is task-space partial feedback
linearization (:class:`~ompl_taskspace.controllers.pfl.TaskSpacePFL`), which makes the task a
double integrator whatever the number of joints, and the task space is a *phase*: here the polar
centre of mass ``z = (theta_com, w r_com, s theta_com', s w r_com')`` or of the COM angle and
the free joint ``z = (theta_com, q_hip, s theta_com', s q_hip')``
(:func:`~ompl_taskspace.spaces.com_task_space.com_phase_space`). One extension toward a sample
``z_rand`` runs :class:`~ompl_taskspace.controllers.pfl_steering.PFLSteeringController` for up to
``max_extension_steps`` propagation steps, recomputing the torques at every step (each step is one
``oc.PathControl`` segment with one constant torque, so the path re-propagates exactly through the
OMPL propagator).

The swing-up controller of :func:`make_swingup_controller` (for a planar chain on a passive pivot):

1. *shape* (highest priority, required): every actuated joint except one "hip" joint (at the
   fraction ``hip`` of the chain) held straight, ``q'' = kp (0 - q) - kd q'``;
2. *COM angle* (required): ``theta_com'' = a`` with ``a`` the steering acceleration toward the
   sample, through the hip alone (what the shape task leaves), i.e. the chain moves as a two-link
   acrobot whatever N (its rank condition: the hip's column of ``Hbar``);
3. the posture objective in what is left (nothing for this task list).

Only ``theta_com`` is steered; the second coordinate takes part in the nearest-neighbour metric
only. With ``q_hip`` (the problem's ``task_space = com_hip``) the planning space is the whole
state of the virtual acrobot, 4-D whatever N: the hip is the zero dynamics of the COM-angle
PFL, and a goal "upright at rest" needs it straight and still too, which nodes chosen by
``(theta_com, theta_com')`` alone rarely are. With ``r_com`` (``task_space = com``) its sampling
band near the straight chain keeps folded nodes far from every sample.

**Search nodes** (:class:`KinodynamicTSRRT`): a PFL loop must run much faster than the time over
which the task should move (the chain's fast modes: a 20-link arm needs a 2 ms control step), so
one extension has hundreds of steps. Every step is a tree node (a path segment), but only every
``node_every``-th step of an extension is a *search node* that nearest-neighbour queries see;
the others stay in the tree as the states between them (as OMPL's ``control::RRT`` keeps one
motion per control duration). Queries scan a set of the search nodes alone, so their cost grows
with the search nodes, not with every state of the tree. The planner reports ``search nodes``
next to ``graph states``.

**Goal approach** (``approach_distance > 0``, off by default): an extension step from a state
whose goal distance (the goal's own ``distanceGoal``, which the planner evaluates for every node)
is at most ``approach_distance`` is computed by the ``approach`` controller, toward the same
target. The search's steering is made for reaching the goal's neighbourhood in task space; the
approach is the step from "near" to "in", where the states the task space does not see (for the
swing-up, the held joints' shape) must settle too. The targets stay the search's: near the goal
they are what selects the coordinates the controller does not steer (the swing-up's hip).
``tsrrt_pfl``'s approach controller is the steering with a lead of half a propagation step
(:class:`~ompl_taskspace.controllers.pfl_steering.PFLSteeringOptions`): at the upright of a long
chain the held torque of a step otherwise excites the chain's fast modes, which the search, away
from the upright, does not need to pay for. The planner reports ``approach commands``.

**Rate bound** (``max_state_rate < inf``, off by default): an extension ends before a state whose
largest joint rate (the state's second half, the velocities of the package's state layouts)
exceeds ``max_state_rate``, as if the state were invalid. The planner's own pruning, apart from the
problem's velocity bound: a swing-up whose PFL holds the chain's shape has no use for states in
which the light tip links whirl, and a problem whose velocity bound is loose enough for random
controls (the E3 evaluation's) would otherwise let extensions run on through them. ``rate_joints``
names the joints it bounds (default every joint; ``tsrrt_pfl`` bounds all but the hip, whose rate is
what the COM-angle steering asks of it). The planner counts the states it stopped at as
``rate-bound stops``.

**Energy bound** (``max_energy < inf``, off by default): an extension ends before a state whose mechanical
energy ``E(x) = T(x) + V(x)`` (``energy``, e.g. the PFL model's :meth:`~ompl_taskspace.controllers.pfl.PinocchioModel.energy`:
Pinocchio's kinetic plus potential energy) exceeds ``max_energy``, as if the state were invalid; the planner
counts these as ``energy-bound stops``. A swing-up's goal has a known energy, the upright's at rest, ``E_g``.
The energy changes only at the rate of the torques' power less the damping's loss,
``E' = u^T q2' - q'^T B q'``, so a state far above ``E_g`` reaches the goal (near the upright with small rates)
only after its surplus has been spent; a chain that passes over the top with it goes round. A state at the
bottom of the swing with about ``E_g`` is what the swing-up needs, however fast its passive base turns there,
and a joint-rate bound on that base (``rate_joints = unsteered``) cuts that swing for an arm with the torque
to swing hard. :func:`energy_cap` gives the bound as ``E_g + margin |E_g - E_s|`` (``E_s`` the start's energy):
``tsrrt_pfl``'s ``energy_margin``, which bounds the swing by the energy it carries and not by its rate. Not
the default: on development members of the E3 family (docs/experiments.md E3, round 6) the swings the rate
bound on the base cuts carry more energy than the upright's (a swing-up that solved passed 1.37 times the
swing-up's energy), so a margin of 0.25 cut the same swings, and the runs that missed the goal did so at about
the upright's energy, their posture and joint rates off.

**Torque budget** (``torque_ratio < inf``, off by default): the steering computes its torques
within ``+-torque_ratio tau_hold``, cut from the robot's bounds, where ``tau_hold`` is the chain's
own holding torque (:func:`holding_torque`: the largest static torque that holds the straight
chain out horizontally). The swing-up's settings (the COM angle's deviation bound
``max_task_deviation``, the shape gains, the extension length) were chosen on arms whose torque
bound is a given fraction of their holding torque, and at that fraction a share of the commands
exceed the bound even with the COM angle at its drift: the PFL then scales every torque down
(``saturation = "scale"``'s uniform fallback), the chain moves partly passively, and the COM
angle departs from its drift by more than ``max_task_deviation``. That departure pumps the swing.
An arm with more torque than that fraction follows the exact PFL, whose COM angle stays within
``max_task_deviation`` of its drift: the swing hardly grows while the hip (the zero dynamics of
the COM-angle PFL) whirls and the passive base reaches the rate bound near the bottom. More
torque then made the planner fail; with the budget the steering works at the fraction of each
arm's own holding torque its settings were chosen at, and torque above the budget changes
nothing (the same seed grows the same tree). ``tsrrt_pfl``'s ``torque_ratio``. On development
members of the E3 family, at the uniform arms' own ratio, it took some runs away from the bottom
and cost others that had solved with more torque (docs/experiments.md E3): the swing's pumping
still rests on saturation.

**Capture** (``capture_cost > 0``, off by default): an LQR about the goal state
(:class:`~ompl_taskspace.controllers.lqr.EquilibriumLQR`) replaces the steering wherever its
cost-to-go is below ``capture_cost``, the thesis's "swing up, then balance".

**Goal capture rollouts** (``capture_time > 0``; off in :class:`KinodynamicTSRRT` by default, 0.1 s in
``tsrrt_pfl``, whose default it is since docs/experiments.md E3's round 7): the step from near the goal into it, made
by the planner from the problem's own propagator, whatever the robot and controller (:class:`GoalCapture`).
The search's steering reaches the goal's neighbourhood in its task space; the coordinates it does not
steer (a swing-up's passive base, its hip, the rates of the held joints) miss the goal there. At the
first solve on a goal with a state centre ``x_g`` (a ``center`` attribute of the state's size, as
:class:`~ompl_taskspace.core.goals.StateRegionGoal` has, or an ``ob.GoalState``) the planner

1. finds the control ``u_g`` that holds ``x_g`` (Gauss-Newton on ``f(x_g, u) = x_g``, ``f`` one control
   step of the propagator; a goal no control holds, a moving one, gets no capture, said once in OMPL's log);
2. linearizes the step there by central differences of the propagator itself,
   ``A = df/dx``, ``B = df/du`` (``dx`` with angles the short way round): the integrator, its sub-steps and the
   damping are in ``A`` and ``B`` as they are in every edge of the tree;
3. solves the finite-horizon discrete LQR over ``H = capture_time`` that minimises the goal distance at the
   horizon, in radii, plus the torque it costs: ``min ||W dx_H||^2 + sum_t du_t^T R du_t`` with Bryson's
   weights from the goal itself, ``W = diag(w / r)`` (``w`` the goal's weights, ``r`` its radius) and
   ``R = diag(1 / u_max)^2`` (``u_max`` the larger magnitude of each control's bounds): time-varying gains
   ``K_t`` from the backward Riccati recursion, and the least cost ``V(x) = dx^T P_0 dx``.

The horizon is short and the aim is the goal ball, not a balance: the infinite-horizon LQR (which
:class:`GoalCapture` also makes, ``horizon = None``) spends the torque on the passive base's unstable mode,
saturates, and throws the light links out of the ball (on the uniform 5-link passive arm at 3 N m it leaves
the ball within 0.5 s from the upright with the base 0.05 rad off, where the capture's 0.1 s law keeps the
state in it: ``tests/test_ts_rrt_pfl_capture.py``), while the goal ball admits the base ten times that far off
at rest.
After every extension, of the nodes it added whose goal distance is within ``capture_radius`` goal
thresholds, the one with the least ``V`` starts a closed-loop rollout ``u_t = clip(u_g - K_t dx)``,
``t = 0 .. H - 1``: one command per control step, each an ordinary edge (the control recorded as the tree's
controls are: the rollout re-propagates through OMPL like any extension), every state checked as the
extensions' are (the rate and energy bounds included), one termination-condition call per step. It ends
in the goal (the solution), at an invalid state, once its goal distance is above twice the capture radius,
or at the horizon; the tree keeps its states up to the one nearest the goal, if that is nearer than where
it started, and none otherwise. No node starts two rollouts and rollout states start none. Counters:
``capture rollouts``, ``capture steps`` (propagation steps of every rollout), ``capture states`` (kept)
and ``capture goals`` (rollouts that ended in the goal).

*The rates on the way* (``capture_rate_weight = c > 0``, off by default; needs a finite ``max_state_rate``): the
law above is charged only for where it ends, so on a long chain it may drive the light links past the
planner's rate bound before the horizon, where the rollout is cut as at any invalid state. With ``c`` the LQR
also pays a running cost ``sum_t dx_t^T Q dx_t`` over the horizon, ``Q`` diagonal with ``(c / max_state_rate)^2 / H``
on each rate the bound covers (``rate_joints``) and 0 elsewhere: a rollout that holds one joint at the bound
for the whole horizon pays ``c^2``, as much as ending ``c`` goal radii away (Bryson's rule again, the bound as
the largest acceptable rate). The same weights enter ``V``, so a node already at high rates is a worse start.

*More than one horizon* (``capture_segments = k > 1``, off by default): a rollout that reaches its horizon nearer
the goal than where it started runs the law again from where it ended (its gains from ``t = 0``: a receding
horizon, re-started every ``H`` steps), up to ``k`` horizons in all, each only after one that came nearer; for a
state the 0.1 s law moves toward the goal but cannot bring in within it (a passive base far off the upright at
low rates). The counter ``capture segments`` counts the horizons started after the first. Not the default: on
development members at N = 20 it solved none of the runs left unsolved with ``capture_rate_weight``, its further
horizons coming no nearer (docs/experiments.md E3, round 10).

**Rank margins along the plan**: when a solution is added, the planner evaluates the
controller's rank-condition margins along the path (every ``node_every``-th state and the last)
and records them as run properties: ``plan rank margin min`` / ``median`` (``sigma_min`` of the steered task's ``A_i`` in
the hierarchy, the quantity the controller checks) and ``plan hbar margin min``
(``sigma_min(Hbar)`` of the COM-angle task alone), plus ``plan saturated fraction`` (share of
path controls at a torque limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import util as ou

from ompl_taskspace.controllers.lqr import dare
from ompl_taskspace.controllers.pfl import (
    PFLOptions,
    PFLTask,
    PinocchioModel,
    PlanarChainModel,
    TaskSpacePFL,
)
from ompl_taskspace.controllers.pfl_steering import PFLSteeringController, PFLSteeringOptions
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, PlannerError
from ompl_taskspace.planners.tree import GrowingArray, NearestNeighbors, StateMetric
from ompl_taskspace.planners.ts_rrt import TSRRT, TSRRTOptions
from ompl_taskspace.spaces.com_task_space import PolarCom, nearest_actuated_joint
from ompl_taskspace.spaces.joint_task_space import JointTaskSpace
from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace
from ompl_taskspace.spaces.stacked_task_space import StackedTaskSpace

FloatArray = NDArray[np.float64]

#: run properties :class:`KinodynamicTSRRT` adds: per run (search nodes, approach commands, rate-bound
#: stops) and for each returned plan (margins, saturation, plan states)
PLAN_COUNTERS = (
    "search nodes",
    "plan rank margin min",
    "plan rank margin median",
    "plan hbar margin min",
    "plan saturated fraction",
    "plan states",
    "approach commands",
    "rate-bound stops",
    "energy-bound stops",
    "capture rollouts",
    "capture steps",
    "capture states",
    "capture goals",
    "capture segments",
)

#: the margins and fractions among them (floats in the logs)
_FLOAT_COUNTERS = ("plan rank margin min", "plan rank margin median", "plan hbar margin min", "plan saturated fraction")
#: the counts among them: every other counter
_INT_COUNTERS = tuple(name for name in PLAN_COUNTERS if name not in _FLOAT_COUNTERS)


# ---------------------------------------------------------------------------- goal capture (module docstring)
Step = Callable[[FloatArray, FloatArray], FloatArray]
Difference = Callable[[FloatArray, FloatArray], FloatArray]


def propagator_linearization(
    step: Step,
    x: FloatArray,
    u: FloatArray,
    difference: Difference,
    eps: float = 1e-6,
) -> tuple[FloatArray, FloatArray]:
    """``(A, B) = (df/dx, df/du)`` of a discrete step ``x+ = f(x, u)`` at ``(x, u)``, by central differences.

    ``A[:, j] = (f(x + e_j h) - f(x - e_j h)) / (2 h)`` with the difference of the two states taken by
    ``difference`` (angles the short way round), so a state near an angle's wrap point linearizes as any other;
    the error is ``O(h^2)`` of the third derivatives plus ``O(eps_machine / h)`` of rounding.

    Args:
        step: One step of the system, ``f(x, u) -> x+`` (e.g. the planner's propagator over one control step).
        x: The state ``(n,)``.
        u: The control ``(m,)``.
        difference: ``a - b`` of two states.
        eps: The step ``h`` of the differences [state and control units].

    Returns:
        ``A (n, n)`` and ``B (n, m)``.
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    n, m = x.size, u.size
    A = np.empty((n, n))
    B = np.empty((n, m))
    for j in range(n):
        d = np.zeros(n)
        d[j] = eps
        A[:, j] = difference(step(x + d, u), step(x - d, u)) / (2 * eps)
    for j in range(m):
        d = np.zeros(m)
        d[j] = eps
        B[:, j] = difference(step(x, u + d), step(x, u - d)) / (2 * eps)
    return A, B


def holding_control(
    step: Step,
    x: FloatArray,
    difference: Difference,
    low: FloatArray,
    high: FloatArray,
    iterations: int = 4,
) -> tuple[FloatArray, FloatArray]:
    """The control within ``[low, high]`` that holds ``x`` over a step, and what is left of ``f(x, u) - x``.

    Gauss-Newton on the residual ``r(u) = f(x, u) - x`` from ``u = clip(0)``:
    ``u <- clip(u - B^+ r(u))``, ``B = df/du`` by central differences, until ``||r|| <= 1e-12 max(1, ||x||)``.
    An equilibrium that some control holds ends with ``r ~ 0``; a state no control holds (moving, or held only
    beyond the bounds) leaves ``r``.

    Args:
        step: One step of the system, ``f(x, u) -> x+``.
        x: The state to hold.
        difference: ``a - b`` of two states.
        low, high: The control bounds.
        iterations: Gauss-Newton steps.

    Returns:
        ``(u, r(u))``.
    """
    low = np.asarray(low, dtype=float)
    high = np.asarray(high, dtype=float)
    u = np.clip(np.zeros(low.size), low, high)
    r = difference(step(x, u), x)
    small = 1e-12 * max(1.0, float(np.linalg.norm(x)))
    for _ in range(iterations):
        if float(np.linalg.norm(r)) <= small:
            break
        _, B = propagator_linearization(step, x, u, difference)
        u = np.clip(u - np.linalg.lstsq(B, r, rcond=None)[0], low, high)
        r = difference(step(x, u), x)
    return u, r


class GoalCapture:
    """The discrete LQR toward a goal state from the system's own step (module docstring, "Goal capture rollouts").

    Linear model ``dx+ = A dx + B du`` about the held goal (``dx = x - x_g``, ``du = u - u_g``), goal weights
    ``W = diag(w / r)`` (the goal distance in radii), control weights ``R = diag(1 / u_max)^2``. With a horizon
    of ``H`` steps the controller minimises ``||W dx_H||^2 + sum_t du_t^T R du_t``: the goal distance ``H`` steps
    ahead, the torque it costs beside it; the backward Riccati recursion from ``P_H = W^2``,

        K_t = (R + B^T P_{t+1} B)^-1 B^T P_{t+1} A,     P_t = A^T P_{t+1} (A - B K_t),

    gives the time-varying gains, and ``dx_0^T P_0 dx_0`` is the least cost from ``dx_0``. A running cost
    ``sum_t dx_t^T Q dx_t`` (``stage_weights``) adds ``Q`` to each ``P_t``. Without a horizon it
    is the infinite-horizon LQR of the stage cost ``||W dx||^2 + du^T R du`` (``P`` the stabilising solution of the
    discrete algebraic Riccati equation, :func:`~ompl_taskspace.controllers.lqr.dare`; ``1e-6`` of ``W^2``'s
    largest entry is added on its diagonal), one constant gain that balances at the goal.
    The control is ``clip(u_g - K_t dx)`` (``K_t`` the last gain beyond the horizon).

    Args:
        step: One control step of the system, ``f(x, u) -> x+``.
        x_goal: The goal state ``(n,)``.
        difference: ``a - b`` of two states (angles the short way round).
        weights: The goal distance's per-coordinate weights ``w`` (``(n,)``).
        radius: The goal's radius ``r`` (its distance threshold).
        low, high: The control bounds.
        horizon: ``H`` in steps (None: the infinite-horizon LQR).
        stage_weights: A running cost ``sum_t dx_t^T Q dx_t`` over the horizon's steps ``t = 0 .. H - 1`` beside the
            goal distance at its end, ``Q = diag(stage_weights)`` (``(n,)``, non-negative; None: none, the law
            above). The planner puts its rate bound here (``capture_rate_weight``): a law that aims only at the
            goal ``H`` steps ahead may whip light links past rates the planner rejects on the way.
        tolerance: The largest weighted residual ``||w (f(x_g, u_g) - x_g)||`` of the holding control, as a
            fraction of ``radius``, at which ``x_goal`` counts as held.

    Raises:
        PlannerError: No control within the bounds holds ``x_goal`` (the message gives the residual), or
            the weights, radius, bounds or horizon are unusable.

    Attributes:
        u_goal: The holding control ``u_g``.
        A, B: The step's Jacobians at ``(x_g, u_g)``.
        gains: ``K_t`` for ``t = 0 .. H - 1`` ``(H, m, n)`` (one gain without a horizon).
        P: The cost-to-go matrix ``P_0`` ``(n, n)``.
    """

    def __init__(
        self,
        step: Step,
        x_goal: FloatArray,
        difference: Difference,
        weights: FloatArray,
        radius: float,
        low: FloatArray,
        high: FloatArray,
        *,
        horizon: int | None = None,
        stage_weights: FloatArray | None = None,
        tolerance: float = 1e-3,
    ) -> None:
        self.x_goal = np.asarray(x_goal, dtype=float).reshape(-1)
        self.difference = difference
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        w = np.asarray(weights, dtype=float).reshape(-1)
        if w.size != self.x_goal.size or not (radius > 0 and math.isfinite(radius)):
            raise PlannerError(
                f"the goal capture needs {self.x_goal.size} goal weights and a positive radius, not {w.size} and {radius}"
            )
        if horizon is not None and not (isinstance(horizon, int) and horizon >= 1):
            raise PlannerError(f"the goal capture's horizon must be a number of steps >= 1, not {horizon!r}")
        u_max = np.maximum(np.abs(self.low), np.abs(self.high))
        if u_max.size == 0 or np.any(~(u_max > 0)):
            raise PlannerError("the goal capture needs control bounds that are not all zero")
        Q = np.zeros(w.size) if stage_weights is None else np.asarray(stage_weights, dtype=float).reshape(-1)
        if Q.size != w.size or np.any(~(Q >= 0)) or np.any(~np.isfinite(Q)):
            raise PlannerError(
                f"the goal capture's stage weights must be {w.size} finite values >= 0, not {Q.tolist()}"
            )
        u, r = holding_control(step, self.x_goal, difference, self.low, self.high)
        residual = float(np.linalg.norm(w * r))
        if not residual <= tolerance * radius:
            raise PlannerError(
                f"no control within the bounds holds the goal state (a step from it moves {residual:.3g} in the goal's "
                f"distance, {residual / radius:.3g} of its radius): the goal capture needs an equilibrium"
            )
        self.u_goal = u
        self.A, self.B = propagator_linearization(step, self.x_goal, u, difference)
        A, B = self.A, self.B
        W2 = np.diag((w / radius) ** 2)
        R = np.diag(1.0 / u_max**2)
        self.horizon = horizon
        if horizon is None:
            self.P = dare(A, B, W2 + np.diag(Q) + 1e-6 * float(np.max(W2)) * np.eye(w.size), R)
            self.gains = np.linalg.solve(R + B.T @ self.P @ B, B.T @ self.P @ A)[None]
            return
        P = W2
        gains = np.empty((horizon, u.size, w.size))
        for t in range(horizon - 1, -1, -1):
            K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
            gains[t] = K
            P = A.T @ P @ (A - B @ K)
            if stage_weights is not None:
                P[np.diag_indices_from(P)] += Q
            P = 0.5 * (P + P.T)
        self.gains = gains
        self.P = P

    @property
    def K(self) -> FloatArray:
        """The first gain ``K_0`` ``(m, n)``."""
        return self.gains[0]

    def closed_loop_eigenvalues(self, t: int = 0) -> NDArray[np.complex128]:
        """The eigenvalues of ``A - B K_t`` (inside the unit circle: that gain stabilises the linear model)."""
        return np.linalg.eigvals(self.A - self.B @ self.gains[min(t, len(self.gains) - 1)])

    def error(self, x: FloatArray) -> FloatArray:
        """``dx = x - x_g`` (angles the short way round); rows of a ``(k, n)`` array too."""
        return self.difference(np.asarray(x, dtype=float), self.x_goal)

    def cost(self, X: FloatArray) -> FloatArray:
        """The least cost ``dx^T P_0 dx`` of the linear model from a state, or from each row of ``X``."""
        dX = self.error(X)
        return np.einsum("...i,ij,...j->...", dX, self.P, dX)

    def __call__(self, x: FloatArray, t: int = 0) -> FloatArray:
        """The saturated control ``clip(u_g - K_t dx)`` at ``x``, ``t`` steps into the horizon."""
        K = self.gains[min(t, len(self.gains) - 1)]
        return np.clip(self.u_goal - K @ self.error(x), self.low, self.high)


class KinodynamicTSRRT(TSRRT):
    """TS-RRT whose extensions run a feedback controller at every propagation step.

    See the module docstring. Arguments as :class:`~ompl_taskspace.planners.ts_rrt.TSRRT`, plus

    Args:
        node_every: Every how many propagation steps of an extension a search node is made.
        margins: ``x -> (hierarchy margin, Hbar margin)`` evaluated along returned plans
            (None: no margins recorded).
        approach: The goal-approach controller ``(x, target) -> Command`` (None: ``controller``).
        approach_distance: Goal distance within which extensions use ``approach`` (0: no
            approach phase; module docstring).
        max_state_rate: Largest joint rate of a state an extension may reach [rad/s] (inf: no
            bound but the problem's; module docstring).
        rate_joints: The joints (indices into the state's velocity half) whose rates
            ``max_state_rate`` bounds (None: every joint).
        energy: ``x -> (kinetic, potential)`` energy of a state [J] (needed with a finite ``max_energy``).
        max_energy: Largest mechanical energy ``T + V`` of a state an extension may reach [J] (inf: no
            bound; module docstring, "Energy bound"; :func:`energy_cap`).
        capture_time: The goal-capture rollouts' horizon ``H`` [s] (0: no rollouts; module docstring, "Goal
            capture rollouts").
        capture_radius: The goal distance within which an extension's nodes may start a rollout, in goal
            thresholds [-].
        capture_rate_weight: ``c`` of the rollouts' running cost on the joint rates ``max_state_rate`` bounds
            (module docstring, "Goal capture rollouts"; 0: none; needs a finite ``max_state_rate``).
        capture_segments: Most horizons a rollout runs, the law started again from where the last one ended
            as long as each came nearer the goal (module docstring; 1: one horizon).
    """

    _trees_supported = False  # its search nodes are indexed beside the tree (TSRRTOptions.trees)

    def __init__(
        self,
        si: Any,
        task_space: Any,
        controller: Callable[[FloatArray, FloatArray], Any],
        options: TSRRTOptions | None = None,
        *,
        node_every: int = 1,
        margins: Callable[[FloatArray], tuple[float, float]] | None = None,
        dynamics: Any | None = None,
        validity: Callable[[FloatArray], bool] | None = None,
        approach: Callable[[FloatArray, FloatArray], Any] | None = None,
        approach_distance: float = 0.0,
        max_state_rate: float = math.inf,
        rate_joints: Sequence[int] | None = None,
        energy: Callable[[FloatArray], tuple[float, float]] | None = None,
        max_energy: float = math.inf,
        capture_time: float = 0.0,
        capture_radius: float = 2.0,
        capture_rate_weight: float = 0.0,
        capture_segments: int = 1,
        name: str = "TSRRT+PFL",
    ) -> None:
        if not (isinstance(node_every, int) and node_every >= 1):
            raise InvalidValueError("node_every", node_every, "an integer >= 1")
        if not (approach_distance >= 0 and math.isfinite(approach_distance)):
            raise InvalidValueError("approach_distance", approach_distance, "a non-negative goal distance (0: off)")
        if not max_state_rate > 0:
            raise InvalidValueError("max_state_rate", max_state_rate, "a positive rate [rad/s] (inf: none)")
        if math.isnan(max_energy):
            raise InvalidValueError("max_energy", max_energy, "an energy [J] (inf: none)")
        if math.isfinite(max_energy) and energy is None:
            raise InvalidValueError("energy", None, "a function x -> (kinetic, potential) [J] with a finite max_energy")
        if not (capture_time >= 0 and math.isfinite(capture_time)):
            raise InvalidValueError("capture_time", capture_time, "a non-negative duration [s] (0: off)")
        if not (capture_radius > 0 and math.isfinite(capture_radius)):
            raise InvalidValueError("capture_radius", capture_radius, "a positive multiple of the goal threshold")
        if not (capture_rate_weight >= 0 and math.isfinite(capture_rate_weight)):
            raise InvalidValueError("capture_rate_weight", capture_rate_weight, "a non-negative weight (0: none)")
        if capture_rate_weight > 0 and not math.isfinite(max_state_rate):
            raise InvalidValueError(
                "capture_rate_weight", capture_rate_weight, "0 without a finite max_state_rate (the rates it weighs)"
            )
        self.capture_time = float(capture_time)
        self.capture_radius = float(capture_radius)
        self.capture_rate_weight = float(capture_rate_weight)
        if not (isinstance(capture_segments, int | np.integer) and capture_segments >= 1):
            raise InvalidValueError("capture_segments", capture_segments, "an integer >= 1 (1: one horizon)")
        self.capture_segments = int(capture_segments)
        self.capture: GoalCapture | None = None  # the goal's LQR, made at the first solve on a goal
        self._capture_goal: Any = None  # the (goal, threshold) it was made for
        self._capture_seen = 0  # nodes below this index never start a rollout
        self.node_every = node_every
        self.max_state_rate = float(max_state_rate)
        self.energy = energy
        self.max_energy = float(max_energy)
        self.rate_joints = None if rate_joints is None else np.asarray(rate_joints, dtype=np.int64).reshape(-1)
        self._margins = margins
        self.approach = approach
        self.approach_distance = float(approach_distance)
        self._threshold = -math.inf  # the goal threshold: no node is in the goal until a solve sets it
        if self.rate_joints is not None and np.any(self.rate_joints < 0):
            raise InvalidValueError("rate_joints", self.rate_joints.tolist(), "non-negative joint indices")
        if controller is None:  # TSRRT's default is a kinematic (joint-velocity) controller: no torques
            raise PlannerError(
                f"{name}: KinodynamicTSRRT needs a task-space controller of the dynamics (e.g. "
                "make_swingup_controller(...)[0]); None would command joint velocities as torques"
            )
        super().__init__(si, task_space, controller, options, dynamics=dynamics, validity=validity, name=name)

    def parameters(self) -> dict[str, str]:
        out = super().parameters()
        out["node_every"] = str(self.node_every)
        out["approach_distance"] = str(self.approach_distance)
        out["max_state_rate"] = str(self.max_state_rate)
        out["rate_joints"] = "all" if self.rate_joints is None else " ".join(str(int(j)) for j in self.rate_joints)
        out["max_energy"] = str(self.max_energy)
        out["capture_time"] = str(self.capture_time)
        out["capture_radius"] = str(self.capture_radius)
        out["capture_rate_weight"] = str(self.capture_rate_weight)
        out["capture_segments"] = str(self.capture_segments)
        lead = getattr(getattr(self.approach, "options", None), "lead_time", None)
        if lead is not None:
            out["approach lead_time"] = str(lead)
        given = getattr(self.controller, "parameters", None)
        if callable(given):
            out.update({f"controller {k}": v for k, v in given().items()})
        return out

    def _check_state_size(self, size: int | None) -> None:
        """TSRRT's check, and that ``rate_joints`` index the state's rates (when it is made, and at setup)."""
        super()._check_state_size(size)
        if self.rate_joints is not None and size is not None and np.any(self.rate_joints >= size // 2):
            half = size // 2
            raise PlannerError(
                f"rate_joints {self.rate_joints.tolist()}: the state has {half} joint rates (indices 0-{half - 1})"
            )

    # ----------------------------------------------------------------- search nodes
    def _reset_tree(self) -> None:
        super()._reset_tree()
        assert self.system is not None
        # the base class's `nn` keeps the task value of every node (read when an extension starts,
        # and by tree_task_points); queries go to the search nodes alone, in the order they were
        # added (their node indices in `_search`): node_every times fewer rows than the tree
        self._since = GrowingArray((), 1024, dtype=np.int64)  # steps since the last search node
        self._search_nn = NearestNeighbors(self.task_dim, None, 1024)
        self._search = GrowingArray((), 1024, dtype=np.int64)
        self.stats["search nodes"] = 0
        self._capture_seen = 0

    def _reset_counters(self) -> None:
        super()._reset_counters()
        for key in PLAN_COUNTERS:  # counts are ints, margins and fractions floats (the log's column types)
            self.stats[key] = 0 if key in _INT_COUNTERS else 0.0

    def _add_node(self, x: FloatArray, y: FloatArray, parent: int, u: FloatArray | None, k: int, d: float) -> int:
        since = 0 if parent < 0 else int(self._since[parent]) + int(k)
        search = parent < 0 or since >= self.node_every or d <= self._threshold
        if search:
            since = 0
            self.stats["search nodes"] += 1
        self._since.append(since)
        node = super()._add_node(x, y, parent, u, k, d)
        if search:
            self._search_nn.add(y)
            self._search.append(node)
        return node

    def _nearest(self, y: FloatArray) -> tuple[int, float]:
        # the states between search nodes are invisible to queries; ties go to the earliest node
        i, d = self._search_nn.nearest(y)
        return int(self._search[i]), d

    # ----------------------------------------------------------------- rate bound
    def _state_ok(self, x: FloatArray) -> bool:
        # the rate bound first: a state above it is not checked for validity
        if math.isfinite(self.max_state_rate):
            half = self.system.dim // 2  # type: ignore[union-attr]
            rates = x[half:] if self.rate_joints is None else x[half + self.rate_joints]
            if not np.all(np.abs(rates) <= self.max_state_rate):
                self.stats["rate-bound stops"] += 1
                return False
        if self.max_energy < math.inf and sum(self.energy(x)) > self.max_energy:  # type: ignore[misc]
            self.stats["energy-bound stops"] += 1
            return False
        return super()._state_ok(x)

    # ----------------------------------------------------------------- goal capture
    def _extend(self, i_near: int, y_rand: FloatArray, ptc: Any) -> int:
        first = self.tree_size
        out = super()._extend(i_near, y_rand, ptc)
        if out >= 0 or self.capture_time <= 0:
            return out
        return self._capture_after(max(first, self._capture_seen), ptc)

    def _capture_law(self) -> GoalCapture | None:
        """The goal's LQR (made once per goal and threshold; None, said once in OMPL's log, when the goal has no
        held state)."""
        goal = self.getProblemDefinition().getGoal()
        key = (goal, float(self._threshold))  # a new goal, or its threshold set again between solves
        if self._capture_goal is not None and key[0] is self._capture_goal[0] and key[1] == self._capture_goal[1]:
            return self.capture
        self._capture_goal, self.capture = key, None
        sysm = self.system
        assert sysm is not None
        center = getattr(goal, "center", None)
        if center is None and isinstance(goal, ob.GoalState):
            center = sysm.read(goal.getState())
        if center is None or np.size(center) != sysm.dim:
            ou.OMPL_WARN(
                f"{self.getName()}: capture_time is set but the goal has no state centre (a StateRegionGoal's "
                "center or an ob.GoalState): no goal capture"
            )
            return None
        weights = np.asarray(getattr(goal, "weights", np.ones(sysm.dim)), dtype=float).reshape(-1)
        metric = StateMetric(sysm.space)
        hold = max(1, sysm.min_steps)

        def step(x: FloatArray, u: FloatArray) -> FloatArray:
            for _ in range(hold):
                x = sysm.propagate(x, u)
            return x

        try:
            self.capture = GoalCapture(
                step,
                np.asarray(center, dtype=float),
                metric.difference,
                weights,
                float(self._threshold),
                sysm.control_low,
                sysm.control_high,
                horizon=self._capture_steps(),
                stage_weights=self._capture_stage_weights(),
            )
        except (PlannerError, ControllerError, np.linalg.LinAlgError) as exc:
            ou.OMPL_WARN(f"{self.getName()}: no goal capture: {exc}")
        return self.capture

    def _capture_stage_weights(self) -> FloatArray | None:
        """The rollouts' running cost on the bounded rates: ``(c / max_state_rate)^2 / H`` on each (None: c = 0)."""
        if self.capture_rate_weight <= 0:
            return None
        sysm = self.system
        assert sysm is not None
        half = sysm.dim // 2
        joints = np.arange(sysm.dim - half) if self.rate_joints is None else self.rate_joints
        q = np.zeros(sysm.dim)
        q[half + joints] = (self.capture_rate_weight / self.max_state_rate) ** 2 / self._capture_steps()
        return q

    def _capture_steps(self) -> int:
        """The rollout's horizon in control steps (of ``max(1, min_steps)`` propagation steps each)."""
        sysm = self.system
        assert sysm is not None
        return max(1, int(math.ceil(self.capture_time / (max(1, sysm.min_steps) * sysm.step) - 1e-9)))

    def _capture_after(self, first: int, ptc: Any) -> int:
        """A rollout from the best node of ``first..`` within the capture radius (module docstring); a goal node or -1."""
        last = self.tree_size
        self._capture_seen = last
        d = self.goal_dist.view[first:last]
        near = np.flatnonzero(d <= self.capture_radius * self._threshold)
        if near.size == 0:
            return -1
        law = self._capture_law()
        if law is None:
            return -1
        nodes = first + near
        start = int(nodes[int(np.argmin(law.cost(self.X.view[nodes])))])
        out = self._capture_rollout(law, start, ptc)
        self._capture_seen = self.tree_size
        return out

    def _capture_rollout(self, law: GoalCapture, node: int, ptc: Any) -> int:
        """The closed-loop LQR rollout from ``node``; the tree keeps it up to its state nearest the goal."""
        sysm = self.system
        assert sysm is not None
        self.stats["capture rollouts"] += 1
        hold = max(1, sysm.min_steps)
        project = self._memo_task.project
        leave = 2.0 * self.capture_radius * self._threshold
        x = self.X[node].copy()
        best_d, best = float(self.goal_dist[node]), -1
        run: list[tuple[FloatArray, FloatArray, FloatArray, float]] = []
        horizon = len(law.gains)
        segment_start = best_d  # the best goal distance when the current segment started
        for step in range(horizon * self.capture_segments):
            t = step % horizon
            if t == 0 and step > 0:  # a further segment only after one that came nearer the goal
                if not best_d < segment_start:
                    break
                segment_start = best_d
                self.stats["capture segments"] += 1
            if ptc():
                break
            u = law(x, t)
            x_new, k = self._propagate_while_valid(x, u, hold)
            self.stats["capture steps"] += k
            if k < hold:
                break
            y_new = np.asarray(project(x_new), dtype=float)
            d = self._dist(x_new, y_new)
            run.append((x_new, y_new, u, d))
            if d < best_d:
                best_d, best = d, len(run) - 1
            if d <= self._threshold or d > leave:
                break
            x = x_new
        parent = node
        for x_new, y_new, u, d in run[: best + 1]:
            parent = self._add_node(x_new, y_new, parent, u, hold, d)
            self.stats["capture states"] += 1
        if best >= 0 and best_d <= self._threshold:
            self.stats["capture goals"] += 1
            return parent
        return -1

    # ----------------------------------------------------------------- goal approach
    def _extension_command(self, node: int, x: FloatArray, target: FloatArray) -> Any:
        if self.approach_distance > 0 and self.goal_dist[node] <= self.approach_distance:
            self.stats["approach commands"] += 1
            return self._command(x, target, self.approach)
        return self._command(x, target)

    def search_node_mask(self) -> NDArray[np.bool_]:
        """Which nodes are search nodes."""
        return np.asarray(self._since.view == 0)

    # ----------------------------------------------------------------- plan margins
    def add_solution(
        self,
        states: Any,
        controls: Any,
        steps: Any,
        approximate: bool,
        difference: float,
    ) -> Any:
        if self._margins is not None and len(states):
            # every search node's spacing along the plan, and its last state (the margins cost a
            # model evaluation each, and count in the run's time)
            picks = sorted({*range(0, len(states), self.node_every), len(states) - 1})
            vals = np.array([self._margins(np.asarray(states[i], dtype=float)) for i in picks], dtype=float)
            self.stats["plan rank margin min"] = float(np.min(vals[:, 0]))
            self.stats["plan rank margin median"] = float(np.median(vals[:, 0]))
            self.stats["plan hbar margin min"] = float(np.min(vals[:, 1]))
            self.last_plan_margins = vals
        sysm = self.system
        if sysm is not None and len(controls):
            U = np.asarray(controls, dtype=float)
            limit = np.maximum(np.abs(sysm.control_low), np.abs(sysm.control_high))
            self.stats["plan saturated fraction"] = float(np.mean(np.any(np.abs(U) >= 0.999 * limit, axis=1)))
        self.stats["plan states"] = len(states)
        return super().add_solution(states, controls, steps, approximate, difference)


# ---------------------------------------------------------------------------- the swing-up controller
@dataclass(frozen=True)
class SwingUpOptions:
    """Options of :func:`make_swingup_controller` and of the ``tsrrt_pfl`` planner.

    Attributes:
        hip: Where the free joint sits, as a fraction of the chain [-] (joint ``round(hip N)``).
        hold_kp: Stiffness of the shape task [1/s^2].
        hold_kd: Damping of the shape task [1/s].
        horizon: Steering horizon [s].
        max_task_deviation: Bound on ``|theta_com'' - c|`` [rad/s^2].
        max_task_acceleration: Bound on ``|theta_com''|`` [rad/s^2].
        rank_policy: ``"damp"`` or ``"refuse"`` (:class:`~ompl_taskspace.controllers.pfl.PFLOptions`).
        min_margin: Rank-condition threshold [-].
        saturation: ``"scale"`` or ``"clip"``.
        scale_shape: Under saturation, scale the shape task's deviation (True) or the COM task's.
        max_joint_rate: Joint rate bound of the steering [rad/s] (inf: none;
            :class:`~ompl_taskspace.controllers.pfl_steering.PFLSteeringOptions`).
        rate_horizon: Its look-ahead [s].
        torque_ratio: The steering's torque budget as a multiple of the chain's holding torque
            (:func:`holding_torque`): the PFL's torque bounds are the robot's, cut to
            ``+-torque_ratio tau_hold`` [-] (inf: the robot's; module docstring).
        unsteered_weight: Weight of the planning coordinates the steering does not steer (the hip of
            ``com_hip``) in its choice of the COM angle's acceleration (0: ignored;
            :class:`~ompl_taskspace.controllers.pfl_steering.PFLSteeringOptions`) [-].
    """

    hip: float = 0.5
    hold_kp: float = 100.0
    hold_kd: float = 20.0
    horizon: float = 0.5
    max_task_deviation: float = 2.0
    max_task_acceleration: float = 30.0
    rank_policy: str = "damp"
    min_margin: float = 0.01
    saturation: str = "scale"
    scale_shape: bool = True
    max_joint_rate: float = math.inf
    rate_horizon: float = 0.05
    torque_ratio: float = math.inf
    unsteered_weight: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.hip <= 1.0:
            raise InvalidValueError("hip", self.hip, "a fraction of the chain in [0, 1]")
        if not (self.hold_kp >= 0 and self.hold_kd >= 0):
            raise InvalidValueError("hold_kp, hold_kd", (self.hold_kp, self.hold_kd), "non-negative gains")
        if not self.torque_ratio > 0:
            raise InvalidValueError("torque_ratio", self.torque_ratio, "a positive multiple of the holding torque")
        PFLOptions(rank_policy=self.rank_policy, min_margin=self.min_margin, saturation=self.saturation)
        self.steering_options()

    def steering_options(self) -> PFLSteeringOptions:
        """The options of the steering controller."""
        return PFLSteeringOptions(
            self.horizon,
            self.max_task_acceleration,
            max_task_deviation=self.max_task_deviation,
            max_joint_rate=self.max_joint_rate,
            rate_horizon=self.rate_horizon,
            unsteered_weight=self.unsteered_weight,
        )


def hip_joint(n_joints: int, actuated: NDArray[np.bool_], hip: float) -> int:
    """The actuated joint nearest to the fraction ``hip`` of the chain."""
    if not np.any(actuated):
        raise PlannerError("the robot has no actuated joint")
    return nearest_actuated_joint(actuated, hip, n_joints)


def holding_torque(model: Any, actuated: NDArray[np.bool_]) -> float:
    """The holding torque of a planar chain [N m]: the largest static torque an actuated joint needs to hold the
    straight chain out horizontally.

    ``tau_hold = max_j |g_j(q_h)|`` over the actuated joints ``j``, with ``g`` the model's gravity
    torques (``b`` of :meth:`~ompl_taskspace.controllers.pfl.RigidBodyModel.mass_and_bias` at rest)
    and ``q_h = (pi / 2, 0, ..., 0)``: the chain hanging straight at ``q = 0`` turned a quarter turn
    about its base joint. Joint ``j`` then carries ``g sum_{k >= j} m_k d_jk`` (``d_jk`` the distance of
    link ``k``'s centre of mass from joint ``j``), largest at the actuated joint nearest the base.

    Args:
        model: The rigid-body model (``n``, ``mass_and_bias``).
        actuated: Which joints are actuated.
    """
    n = int(model.n)
    x = np.zeros(2 * n)
    x[0] = 0.5 * math.pi
    _, b = model.mass_and_bias(x)
    return float(np.max(np.abs(np.asarray(b, dtype=float)[np.asarray(actuated, dtype=bool)])))


def energy_cap(
    energy: Callable[[FloatArray], tuple[float, float]],
    start: FloatArray,
    goal: FloatArray,
    margin: float,
) -> float:
    """The energy bound of a swing-up: ``E_g + margin |E_g - E_s|`` [J] (module docstring, "Energy bound").

    ``E = T + V`` of the goal state ``goal`` and the start state ``start``; ``|E_g - E_s|`` is the energy the
    swing-up has to gain (for the passive arm from hanging at rest to upright at rest: the weight times twice
    the centre of mass's distance from the base joint), so ``margin`` is a fraction of the swing's own energy
    and the same on arms of any mass and size.

    Args:
        energy: ``x -> (kinetic, potential)`` [J].
        start: The start state.
        goal: The goal state.
        margin: The surplus above the goal's energy allowed, as a fraction of ``|E_g - E_s|`` [-] (inf: no bound).

    Raises:
        InvalidValueError: ``margin`` is negative or NaN.
    """
    if not margin >= 0:
        raise InvalidValueError("energy_margin", margin, "a non-negative fraction of the swing's energy (inf: off)")
    if math.isinf(margin):
        return math.inf
    e_goal = float(sum(energy(np.asarray(goal, dtype=float))))
    e_start = float(sum(energy(np.asarray(start, dtype=float))))
    return e_goal + float(margin) * abs(e_goal - e_start)


def make_swingup_controller(
    robot: Any,
    phase: PhaseTaskSpace,
    options: SwingUpOptions | None = None,
    *,
    control_low: FloatArray | None = None,
    control_high: FloatArray | None = None,
) -> tuple[PFLSteeringController, TaskSpacePFL]:
    """The PFL steering controller of the swing-up (module docstring) for a planar chain.

    Args:
        robot: A planar chain robot with passive joints.
        phase: The planning space: the phase of the polar COM ``(theta, r)`` or of
            ``(theta, q_hip)`` (:func:`~ompl_taskspace.spaces.com_task_space.com_phase_space`);
            in the second case the hip is that joint, not ``options.hip``.
        options: :class:`SwingUpOptions`.
        control_low, control_high: Torque bounds (default the robot's effort limits).
    """
    opts = SwingUpOptions() if options is None else options
    theta, hip_from_space = _steered_space(phase)
    actuated = np.asarray(robot.actuated, dtype=bool)
    if actuated.all():
        raise PlannerError(f"robot '{robot.name}' has no passive joint: use TSRRT with a fully actuated controller")
    n = int(actuated.size)
    hip = hip_joint(n, actuated, opts.hip) if hip_from_space is None else hip_from_space
    hold = [int(k) for k in np.flatnonzero(actuated) if k != hip]
    tasks: list[PFLTask] = []
    if hold:
        wraps = np.array([d.wraps for d in robot.dofs], dtype=bool)
        shape = JointTaskSpace(n, hold, angle_mask=wraps, name="shape")
        tasks.append(PFLTask(shape, target=np.zeros(len(hold)), kp=opts.hold_kp, kd=opts.hold_kd, name="shape"))
    tasks.append(PFLTask(theta, name="com_angle"))
    pfl_opts = PFLOptions(
        rank_policy=opts.rank_policy,
        min_margin=opts.min_margin,
        saturation=opts.saturation,
        scaled_task=0 if opts.scale_shape else len(tasks) - 1,
    )
    model = PinocchioModel(robot) if robot.n_dofs <= robot.max_pinocchio_dofs else PlanarChainModel(robot)
    if math.isfinite(opts.torque_ratio):  # the torque budget (module docstring)
        budget = opts.torque_ratio * holding_torque(model, actuated)
        efforts = np.array([robot.dofs[i].effort for i in np.flatnonzero(actuated)], dtype=float)
        high = (
            efforts if control_high is None else np.broadcast_to(np.asarray(control_high, dtype=float), efforts.shape)
        )
        low = -high if control_low is None else np.broadcast_to(np.asarray(control_low, dtype=float), efforts.shape)
        control_high, control_low = np.minimum(high, budget), np.maximum(low, -budget)
    pfl = TaskSpacePFL(robot, tasks, pfl_opts, model=model, control_low=control_low, control_high=control_high)
    steer = PFLSteeringController(
        pfl,
        phase,
        opts.steering_options(),
        task_rows=[[0]],
        steered_tasks=[len(tasks) - 1],
    )
    return steer, pfl


def _steered_space(phase: PhaseTaskSpace) -> tuple[PolarCom, int | None]:
    """The COM-angle task space inside the planning space, and the hip joint it names (if any)."""
    task = phase.task
    if isinstance(task, PolarCom) and task.components[0] == "theta":
        return task.select(("theta",)), None
    if isinstance(task, StackedTaskSpace) and len(task.parts) == 2:
        first, second = task.parts
        if isinstance(first, PolarCom) and first.components == ("theta",) and isinstance(second, JointTaskSpace):
            return first, int(second.indices[0])
    raise PlannerError(
        f"the planning space is the phase of '{task.name}'; the swing-up controller needs the COM angle first "
        "(the polar COM, or the COM angle and one joint): use the problem's task_space = com or com_hip"
    )


def plan_margins(pfl: TaskSpacePFL, task: int) -> Callable[[FloatArray], tuple[float, float]]:
    """``x -> (margin of task in the hierarchy, sigma_min(Hbar) of the task alone)``."""

    def margins(x: FloatArray) -> tuple[float, float]:
        Hbars, _, _ = pfl.reduced(x)
        hier = pfl.margins(x)[task]
        s = np.linalg.svd(Hbars[task], compute_uv=False)
        return float(hier), float(s[-1]) if s.size else 0.0

    return margins
