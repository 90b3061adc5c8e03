"""``make_setup(problem)``: a ready ``ompl.control.SimpleSetup`` for a :class:`Problem`.

The setup has

* the problem's state space (:class:`~ompl_taskspace.spaces.state_space.StateLayout`) and a
  bounded ``RealVectorControlSpace`` from the dynamics' control bounds;
* a state propagator: the single-state wrapper of the problem's
  :class:`~ompl_taskspace.core.dynamics.Dynamics` (a Python callable, the only propagator form the
  ompl 2.0.1 bindings accept); it never raises: a failing or diverging integration produces a
  NaN state, which the validity checker rejects;
* a state validity checker: finite, within bounds, collision-free (coal or the planar path);
* the start state (checked before planning: an invalid start is an
  :class:`~ompl_taskspace.core.exceptions.InvalidProblemError` that says why) and the goal region
  (a goal state must be valid, a task-space goal must not be provably out of reach:
  :func:`unreachable_task_goal`);
* a default projection for KPIECE1/EST: the task space when the problem has one, otherwise the
  first two state coordinates.

The returned object is a :class:`TaskspaceSetup`, a Python subclass of ``oc.SimpleSetup`` that
also keeps the problem, its layout and the counters (propagations, validity checks) alive and
at hand.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import control as oc

from ompl_taskspace.core.exceptions import InvalidProblemError
from ompl_taskspace.core.goals import StateRegionGoal, TaskRegionGoal
from ompl_taskspace.core.problem import Problem, StateGoal, TaskGoal
from ompl_taskspace.spaces.state_space import StateLayout, control_space
from ompl_taskspace.spaces.task_space import (
    FramePosition,
    FunctionTaskSpace,
    PlanarEndEffector,
    TaskSpace,
    TaskSpaceProjection,
)

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


@dataclass
class Counters:
    """Work counters of a setup, reset by :meth:`TaskspaceSetup.reset_counters`."""

    propagations: int = 0
    validity_checks: int = 0
    propagation_errors: int = 0


class TaskspaceSetup(oc.SimpleSetup):
    """An ``oc.SimpleSetup`` that remembers the :class:`Problem` it was made from.

    Attributes:
        problem: The problem.
        layout: The state layout (numpy <-> OMPL).
        counters: Propagation and validity-check counts.
        projection: The registered default projection.
    """

    def __init__(self, cspace: Any, problem: Problem) -> None:
        super().__init__(cspace)
        self.problem = problem
        self.layout: StateLayout = problem.layout
        self.cspace = cspace
        self.counters = Counters()
        self._keep: list[Any] = []

    def reset_counters(self) -> None:
        """Zero the counters in place (the propagator and checker hold the same object)."""
        self.counters.__init__()  # type: ignore[misc]

    def state_validity(self, x: FloatArray) -> tuple[bool, str]:
        """Whether the numpy state ``x`` is valid, and why not."""
        return _explain_validity(self.problem, x)


def _short(x: FloatArray, limit: int = 8) -> str:
    """A vector for a message: all of it when short, its head and size when long."""
    values = np.round(np.asarray(x, dtype=float), 4).tolist()
    if len(values) <= limit:
        return str(values)
    return "[" + ", ".join(map(str, values[:limit])) + f", ... ({len(values)} values)]"


def _explain_validity(problem: Problem, x: FloatArray) -> tuple[bool, str]:
    layout = problem.layout
    x = np.asarray(x, dtype=float)
    if x.shape != (layout.dim,):
        return False, f"has {x.size} values, the state has {layout.dim} ({', '.join(layout.names)})"
    if not np.all(np.isfinite(x)):
        return False, "has non-finite values"
    outside = np.flatnonzero(~((x >= layout.low - 1e-12) & (x <= layout.high + 1e-12)) & ~layout.angle_mask)
    if outside.size:
        i = int(outside[0])
        return (
            False,
            f"is outside the bounds: {layout.names[i]} = {x[i]:g} not in [{layout.low[i]:g}, {layout.high[i]:g}]",
        )
    q = x[: layout.n_positions]
    if not problem.checker.is_free(q):
        detail = ""
        pairs = getattr(problem.checker, "colliding_pairs", None)
        if pairs is not None:
            found = pairs(q)
            detail = ": " + ", ".join(f"{a} with {b}" for a, b in found[:3]) if found else ""
        else:
            first = getattr(problem.checker, "first_contact", None)
            if first is not None and problem.robot.chain is not None:
                what = first(problem.robot.chain.points(q))
                detail = f": {what}" if what else ""
        return False, f"is in collision{detail}"
    return True, ""


def _check_control_bounds(problem: Problem) -> None:
    """Refuse control bounds OMPL's sampler cannot use: each finite, low < high, ``high - low`` finite."""
    low = np.asarray(problem.dynamics.control_low, dtype=float).reshape(-1)
    high = np.asarray(problem.dynamics.control_high, dtype=float).reshape(-1)
    names = list(getattr(problem.dynamics, "control_names", None) or [f"u{i}" for i in range(low.size)])
    with np.errstate(over="ignore"):
        span = high - low
    for i in np.flatnonzero(~(np.isfinite(low) & np.isfinite(high) & np.isfinite(span) & (span > 0))):
        name = names[i] if i < len(names) else f"u{i}"
        raise InvalidProblemError(
            f"{problem.name}: the control bound of {name} is [{low[i]:g}, {high[i]:g}]: a sampler needs finite "
            "bounds low < high whose difference is finite (a torque, speed or rate limit near 1.8e308 overflows it)"
        )


def unreachable_task_goal(goal: TaskGoal) -> str:
    """Why no configuration can reach the task-space ``goal``, or ``""`` when this cannot be ruled out.

    Two sufficient conditions, both cheap and exact as bounds:

    * the goal ball (centre ``c``, radius ``r``) misses the task space's bounds box
      ``[low, high]``: its distance to the box, ``|max(low - c, 0, c - high)|``, exceeds ``r``;
    * for a point of a chain: the point is never farther from the chain's base than its reach
      ``R`` (the sum of the link lengths of a planar chain; for a frame of a revolute-only
      URDF, the sum of every joint placement's and fixed frame's offset, an upper bound on
      ``|p(q) - p_base|`` by the triangle inequality), and a selection of axes only shortens
      that distance, so ``|c - base| - r > R`` rules the goal out.

    Args:
        goal: The goal.
    """
    ts = goal.task_space
    c = np.asarray(goal.center, dtype=float).reshape(-1)
    r = float(goal.radius)
    low, high = (np.asarray(b, dtype=float).reshape(-1) for b in ts.bounds)
    if c.shape != low.shape:
        return f"has {c.size} coordinates, the task space ({ts.name}) has {low.size}"
    if not np.all(np.isfinite(c)):
        return "has non-finite coordinates"
    gap = float(np.linalg.norm(np.maximum(np.maximum(low - c, 0.0), c - high)))
    if gap > r:
        return f"is {gap:.4g} from the task space's bounds {_short(low)} to {_short(high)}, farther than its radius"
    reach = _point_reach(ts)
    if reach is not None:
        base, length = reach
        dist = float(np.linalg.norm(c - base))
        if dist - r > length:
            return f"is {dist:.4g} from the robot's base, which its {ts.name} never leaves by more than {length:.4g}"
    return ""


def _point_reach(ts: TaskSpace) -> tuple[FloatArray, float] | None:
    """``(base, R)``: the task-space point stays within ``R`` of ``base`` (None: no such bound known)."""
    if isinstance(ts, PlanarEndEffector):
        return np.asarray(ts.chain.base, dtype=float), float(ts.chain.total_length)
    if isinstance(ts, FramePosition):
        model = ts.model
        # the joints between the frame and the world: with revolute joints only, the first one's origin never
        # moves, and the frame stays within the sum of the later joints' offsets and its own from that origin
        frame = model.frames[int(ts.frame_id)]
        chain, j = [], int(frame.parentJoint)
        while j > 0:
            chain.append(j)
            j = int(model.parents[j])
        if not chain:  # a frame of the world itself
            point = np.asarray(frame.placement.translation, dtype=float)
            return point[ts.axes], 0.0
        if not all(model.joints[k].shortname().startswith("JointModelR") for k in chain):
            return None  # prismatic, planar or free joints: the base moves or links stretch
        chain.reverse()  # from the world to the frame
        # a joint whose origin lies on the axis of the one before stays where it is too: the base moves along
        fixed = 0
        while fixed + 1 < len(chain) and _on_axis(model, chain[fixed], chain[fixed + 1]):
            fixed += 1
        import pinocchio as pin

        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        base = np.asarray(data.oMi[chain[fixed]].translation, dtype=float)
        total = sum(float(np.linalg.norm(model.jointPlacements[k].translation)) for k in chain[fixed + 1 :])
        total += float(np.linalg.norm(frame.placement.translation))
        return base[ts.axes], total
    return None


def _on_axis(model: Any, joint: int, child: int) -> bool:
    """Whether the origin of joint ``child`` lies on the rotation axis of revolute joint ``joint`` (its parent)."""
    name = model.joints[joint].shortname()
    axes = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
    if name in axes:
        axis = np.array(axes[name])
    elif hasattr(model.joints[joint], "axis"):
        axis = np.asarray(model.joints[joint].axis, dtype=float).reshape(-1)
    else:
        return False
    p = np.asarray(model.jointPlacements[child].translation, dtype=float)
    return bool(np.linalg.norm(np.cross(axis, p)) <= 1e-12 * max(1.0, float(np.linalg.norm(p))))


def make_propagator(problem: Problem, layout: StateLayout, cspace: Any, counters: Counters) -> Any:
    """The OMPL propagator callable ``fn(start, control, duration, result)`` of a problem."""
    xbuf = layout.buffer()
    rbuf = layout.buffer()
    from ompl_taskspace.spaces.conversions import Buffer

    ubuf = Buffer(cspace)
    dyn = problem.dynamics
    nan = np.full(layout.dim, np.nan)

    def propagate(start: Any, control: Any, duration: float, result: Any) -> None:
        counters.propagations += 1
        try:
            x1 = dyn.propagate(xbuf.read(start), ubuf.read(control), duration)
        except Exception as exc:  # a propagator must never raise into OMPL
            counters.propagation_errors += 1
            if counters.propagation_errors == 1:
                log.warning("propagation failed (%s); the state is marked invalid", exc)
            x1 = nan
        rbuf.write(x1, result)

    return propagate


def make_validity_checker(setup: TaskspaceSetup) -> Any:
    """The OMPL validity callable ``fn(state) -> bool``: finite, in bounds, collision-free."""
    buf = setup.layout.buffer()
    check = numpy_validity(setup)

    def is_valid(state: Any) -> bool:
        return check(buf.read(state))

    return is_valid


def default_task_space(problem: Problem) -> TaskSpace:
    """The problem's task space, or the first two state coordinates as one."""
    if problem.task_space is not None:
        return problem.task_space
    layout = problem.layout
    k = min(2, layout.dim)
    idx = np.arange(k)
    return FunctionTaskSpace(
        lambda x: x[idx], layout.low[:k], layout.high[:k], layout.n_positions, name="first coordinates"
    )


def make_setup(problem: Problem) -> TaskspaceSetup:
    """Build a ready ``oc.SimpleSetup`` (a :class:`TaskspaceSetup`) for ``problem``.

    Raises:
        InvalidProblemError: The start state (or a goal state) is invalid: outside the bounds,
            in collision, or of the wrong size; or a task-space goal no configuration can reach.
    """
    layout = problem.layout
    ok, why = _explain_validity(problem, problem.start)
    if not ok:
        raise InvalidProblemError(f"{problem.name}: the start state {_short(problem.start)} {why}")
    if isinstance(problem.goal, StateGoal):
        ok, why = _explain_validity(problem, problem.goal.center)
        if not ok:
            raise InvalidProblemError(
                f"{problem.name}: the goal state {_short(problem.goal.center)} {why}: unreachable by construction"
            )
    elif isinstance(problem.goal, TaskGoal):
        why = unreachable_task_goal(problem.goal)
        if why:
            raise InvalidProblemError(
                f"{problem.name}: the task-space goal {_short(problem.goal.center)} (radius {problem.goal.radius:g}) "
                f"{why}: no configuration reaches it, so it is refused before planning"
            )
    dyn = problem.dynamics
    _check_control_bounds(problem)
    cspace = control_space(layout, dyn.control_low, dyn.control_high)
    ss = TaskspaceSetup(cspace, problem)
    si = ss.getSpaceInformation()
    propagate = make_propagator(problem, layout, cspace, ss.counters)
    is_valid = make_validity_checker(ss)
    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(is_valid)
    si.setPropagationStepSize(problem.propagation_step)
    si.setMinMaxControlDuration(problem.min_control_steps, problem.max_control_steps)
    start = layout.alloc_state(problem.start)
    ss.setStartState(start)
    goal: Any
    if isinstance(problem.goal, StateGoal):
        goal = StateRegionGoal(si, layout, problem.goal.center, problem.goal.radius, problem.goal.weights)
    elif isinstance(problem.goal, TaskGoal):
        goal = TaskRegionGoal(
            si, layout, problem.goal.task_space, problem.goal.center, problem.goal.radius, problem.goal.max_speed
        )
    else:  # pragma: no cover - Problem's type says this cannot happen
        raise InvalidProblemError(f"{problem.name}: unknown goal type {type(problem.goal).__name__}")
    ss.setGoal(goal)
    projection = TaskSpaceProjection(layout.space, default_task_space(problem))
    layout.space.registerDefaultProjection(projection)
    ss.projection = projection
    ss.goal = goal
    ss._keep += [propagate, is_valid, start, goal, projection, cspace]
    return ss


def numpy_validity(setup: TaskspaceSetup) -> Any:
    """``x -> bool`` computing exactly what the setup's OMPL validity checker computes.

    For planners that check many numpy states (no OMPL round trip); it shares the setup's
    counters. Its attribute ``batch`` checks the rows of an ``(k, n)`` array at once (bounds and
    finiteness vectorised, the collision checker per row unless the world is empty) and returns
    a boolean array.
    """
    problem = setup.problem
    layout = setup.layout
    low, high, angle = layout.low, layout.high, layout.angle_mask
    free = problem.checker.is_free
    n = layout.n_positions
    counters = setup.counters

    # "finite and (within the bounds or an angle)" as one interval test lo <= x <= hi: bounded
    # coordinates keep their (finite) bounds, angles get the whole finite range; NaN and +-inf
    # fail every comparison they need to pass
    big = np.finfo(float).max
    lo = np.where(angle, -big, low)
    hi = np.where(angle, big, high)
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):  # pragma: no cover - layouts bound every coordinate
        raise InvalidProblemError(f"{problem.name}: the state bounds are not finite: {low.tolist()}, {high.tolist()}")

    def is_valid(x: FloatArray) -> bool:
        counters.validity_checks += 1
        if not ((x >= lo) & (x <= hi)).all():
            return False
        return bool(free(x[:n]))

    from ompl_taskspace.core.collision import NoCollision

    empty = isinstance(problem.checker, NoCollision)

    def is_valid_batch(X: FloatArray) -> NDArray[np.bool_]:
        X = np.asarray(X, dtype=float).reshape(-1, layout.dim)
        counters.validity_checks += len(X)
        ok = np.asarray(((X >= lo) & (X <= hi)).all(axis=1), dtype=bool)
        if not empty:
            for i in np.flatnonzero(ok):
                ok[i] = bool(free(X[i, :n]))
        return ok

    is_valid.batch = is_valid_batch  # type: ignore[attr-defined]
    return is_valid
