"""What the package's Python planners share: the OMPL lifecycle, numpy access to the system,
a parameter registry, counters, seeding, crash safety and solution paths.

ompl 2.0.1's bindings let a Python class subclass ``ompl.base.Planner`` but expose neither
``declareParam`` nor planner progress properties, and overriding ``getPlannerData`` aborts the
process (docs/ompl_bindings.md, "A planner written in Python" and the sections after it). :class:`PlannerBase`
therefore keeps

* its own parameter registry (:meth:`PlannerBase.parameters`: the options dataclass as text),
* its own counters (:attr:`PlannerBase.stats`: ``graph states``, ``graph motions``,
  ``iterations``, ``propagations``, ``collision checks``, ``nearest-neighbour queries`` and any
  planner-specific ones), which the benchmark runner writes into the OMPL log,
* its own seeded ``numpy.random.Generator`` (:meth:`PlannerBase.set_seed`; by default seeded
  from OMPL's global seed alone, so ``ompl.util.RNG.setSeed(s)`` makes the Python planners
  repeatable exactly like OMPL's own, whatever else the process built before),

and turns any exception inside ``solve`` into ``PlannerStatus.CRASH`` (an exception escaping
``solve`` would abort a whole ``ompl.tools.Benchmark`` run), keeping the traceback in
:attr:`PlannerBase.last_error`.

:class:`System` is the planner's numpy view of an ``oc.SpaceInformation``: states and controls
as arrays (one memcpy each), one-step propagation and validity checks either through OMPL (any
user's setup and propagator) or through the problem's numpy fast paths when given
(``dynamics`` = any object with ``propagate(x, u, duration)``, e.g. a
:class:`~ompl_taskspace.core.dynamics.Dynamics`; ``validity`` = ``x -> bool``; what each must
provide, and the optional batch forms, are the protocols of
:mod:`~ompl_taskspace.planners.fast_paths`). Fast paths must compute exactly what the OMPL
propagator and checker compute, so that every edge of the tree re-propagates through OMPL to the
stored state: a step is always one ``dynamics.propagate(x, u, step)`` call, as OMPL's propagator
wrapper does.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.planners.fast_paths import PlannerDynamics, PlannerValidity, check_dynamics, check_validity
from ompl_taskspace.spaces.conversions import Buffer

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace.planners")

#: counter names written into benchmark logs (as "<name> INTEGER")
STANDARD_COUNTERS = (
    "graph states",
    "graph motions",
    "iterations",
    "propagations",
    "collision checks",
    "nearest-neighbour queries",
)


class PropagationInterrupted(Exception):
    """Raised by :meth:`System.propagate_batch` when :attr:`System.interrupt` says stop (a planner's
    own signal to leave a long batch of propagations; it never escapes the planner)."""


class System:
    """Numpy access to an ``oc.SpaceInformation``: conversions, propagation, validity.

    Args:
        si: The control space information (must be set up or have its propagation step set).
        dynamics: Optional dynamics equal to the setup's propagator
            (:class:`~ompl_taskspace.planners.fast_paths.PlannerDynamics`).
        validity: Optional ``x -> bool`` equal to the setup's validity checker
            (:class:`~ompl_taskspace.planners.fast_paths.PlannerValidity`).
    """

    def __init__(
        self,
        si: Any,
        dynamics: PlannerDynamics | None = None,
        validity: PlannerValidity | Callable[[FloatArray], bool] | None = None,
    ) -> None:
        self.si = si
        self.space = si.getStateSpace()
        self.cspace = si.getControlSpace()
        if not hasattr(self.cspace, "getBounds"):
            raise PlannerError(
                f"the control space is a {type(self.cspace).__name__}; this planner needs a RealVectorControlSpace"
            )
        bounds = self.cspace.getBounds()
        self.control_low = np.asarray(bounds.low, dtype=float)
        self.control_high = np.asarray(bounds.high, dtype=float)
        if np.any(~(self.control_low <= self.control_high)):
            raise PlannerError("the control space bounds are not set (low > high)")
        self.step = float(si.getPropagationStepSize())
        if not self.step > 0:
            raise PlannerError("the propagation step size is not set (si.setPropagationStepSize)")
        self.min_steps = int(si.getMinControlDuration())
        self.max_steps = max(int(si.getMaxControlDuration()), self.min_steps, 1)
        self.xbuf = Buffer(self.space)
        self.rbuf = Buffer(self.space)
        self.ubuf = Buffer(self.cspace)
        self.dim = self.xbuf.size
        self.control_dim = self.ubuf.size
        self._s0 = self.space.allocState()
        self._s1 = self.space.allocState()
        self._u = self.cspace.allocControl()  # reused: allocControl leaks (docs/ompl_bindings.md, controls)
        self.dynamics = dynamics
        self.validity = validity
        self.propagations = 0
        self.validity_checks = 0
        #: read before every batch step of :meth:`propagate_batch` when set: True raises
        #: :class:`PropagationInterrupted` (RG-RRT's reachable sets under a time limit)
        self.interrupt: Callable[[], bool] | None = None

    # ----------------------------------------------------------------- conversions
    def read(self, state: Any) -> FloatArray:
        """A copy of an OMPL state as an array."""
        return self.xbuf.read(state).copy()

    def write(self, x: FloatArray, state: Any) -> None:
        self.xbuf.write(x, state)

    def write_control(self, u: FloatArray, control: Any) -> None:
        self.ubuf.write(u, control)

    def distance(self, a: FloatArray, b: FloatArray) -> float:
        """OMPL's state distance between two arrays (through the state space)."""
        self.xbuf.write(a, self._s0)
        self.rbuf.write(b, self._s1)
        return float(self.space.distance(self._s0, self._s1))

    # ----------------------------------------------------------------- propagation
    def propagate(self, x: FloatArray, u: FloatArray) -> FloatArray:
        """The state one propagation step after ``x`` under ``u`` (a new array)."""
        self.propagations += 1
        if self.dynamics is not None:
            return np.asarray(self.dynamics.propagate(x, u, self.step), dtype=float)
        self.xbuf.write(x, self._s0)
        self.ubuf.write(u, self._u)
        self.si.propagate(self._s0, self._u, 1, self._s1)
        return self.rbuf.read(self._s1).copy()

    def propagate_batch(self, X: FloatArray, U: FloatArray) -> FloatArray:
        """One step from every row of ``X`` (or from one state) under every row of ``U``."""
        U = np.atleast_2d(U)
        if self.interrupt is not None and self.interrupt():
            raise PropagationInterrupted
        self.propagations += U.shape[0]
        batch = getattr(self.dynamics, "propagate_batch", None)
        if batch is not None:
            return np.asarray(batch(X, U, self.step), dtype=float)
        X = np.asarray(X, dtype=float)
        Xb = np.broadcast_to(X, (U.shape[0], self.dim)) if X.ndim == 1 else X
        if self.dynamics is not None:  # a dynamics without the batch form: row by row
            step = self.step
            return np.stack(
                [np.asarray(self.dynamics.propagate(x, u, step), dtype=float) for x, u in zip(Xb, U, strict=True)]
            )
        out = np.empty((U.shape[0], self.dim))
        for k in range(U.shape[0]):
            self.xbuf.write(Xb[k], self._s0)
            self.ubuf.write(U[k], self._u)
            self.si.propagate(self._s0, self._u, 1, self._s1)
            out[k] = self.rbuf.read(self._s1)
        return out

    def propagate_steps(self, X: FloatArray, U: FloatArray, steps: int) -> FloatArray:
        """``steps`` successive one-step propagations of every row, ``(steps, rows, n)``.

        Through the dynamics' ``propagate_steps`` when it has one (same states, one call),
        otherwise :meth:`propagate_batch` once per step.
        """
        U = np.atleast_2d(U)
        multi = getattr(self.dynamics, "propagate_steps", None)
        if multi is not None:
            self.propagations += steps * U.shape[0]
            return np.asarray(multi(X, U, self.step, steps), dtype=float)
        out = []
        for _ in range(steps):
            X = self.propagate_batch(X, U)
            out.append(X)
        return np.stack(out)

    def is_valid(self, x: FloatArray) -> bool:
        """Whether ``x`` is a valid state (the setup's validity checker)."""
        self.validity_checks += 1
        if self.validity is not None:
            return bool(self.validity(x))
        if not np.all(np.isfinite(x)):
            return False
        self.xbuf.write(x, self._s0)
        return bool(self.si.isValid(self._s0))

    def is_valid_batch(self, X: FloatArray) -> NDArray[np.bool_]:
        """Which rows of ``X`` are valid (the validity function's ``batch`` when it has one)."""
        batch = getattr(self.validity, "batch", None)
        if batch is not None:
            self.validity_checks += len(X)
            return np.asarray(batch(X), dtype=bool)
        return np.array([self.is_valid(x) for x in X], dtype=bool)

    def clip_control(self, u: FloatArray) -> FloatArray:
        return np.clip(u, self.control_low, self.control_high)

    def sample_control(self, rng: np.random.Generator, size: int | None = None) -> FloatArray:
        shape = (self.control_dim,) if size is None else (size, self.control_dim)
        return rng.uniform(self.control_low, self.control_high, size=shape)


class PlannerBase(ob.Planner):
    """Base class of the package's planners (see the module docstring).

    Subclasses implement :meth:`_setup`, :meth:`_clear` and :meth:`_solve`.

    The random generator's seed is ``options.seed`` when given; otherwise it is derived from
    OMPL's global seed ``s = ompl.util.RNG.getSeed()`` alone, as ``(1_000_003 s) mod 2**63``
    (the same integer for every planner built while OMPL has that seed, so two planners built
    after the same ``RNG.setSeed(s)`` draw the same stream; the factor keeps it apart from an
    explicit ``seed = s``). :meth:`set_seed` replaces it.

    Args:
        si: The ``oc.SpaceInformation``.
        name: Planner name (OMPL's ``getName``).
        options: A frozen dataclass of options (its fields are the parameter registry).
        dynamics: Optional dynamics equal to the setup's propagator
            (:class:`~ompl_taskspace.planners.fast_paths.PlannerDynamics`, see :class:`System`).
        validity: Optional numpy validity function equal to the setup's checker
            (:class:`~ompl_taskspace.planners.fast_paths.PlannerValidity`).

    Raises:
        PlannerError: ``dynamics`` or ``validity`` lacks what its protocol requires.
    """

    def __init__(
        self,
        si: Any,
        name: str,
        options: Any,
        dynamics: PlannerDynamics | None = None,
        validity: PlannerValidity | Callable[[FloatArray], bool] | None = None,
    ) -> None:
        if not callable(getattr(si, "getControlSpace", None)):
            raise PlannerError(
                f"{name} plans with controls: it needs an ompl.control.SpaceInformation "
                f"(oc.SimpleSetup(control_space).getSpaceInformation()), not {type(si).__name__}"
            )
        check_dynamics(dynamics, name)
        check_validity(validity, name)
        super().__init__(si, name)
        self.si = si
        self.options = options
        self.dynamics = dynamics
        self.validity = validity
        self.system: System | None = None
        self.stats: dict[str, float] = dict.fromkeys(STANDARD_COUNTERS, 0)
        self.last_error: str | None = None
        seed = getattr(options, "seed", None)
        if seed is None:
            seed = (int(ou.RNG.getSeed()) * 1_000_003) % 2**63
        self._seed = int(seed)
        self.rng = np.random.default_rng(self._seed)

    # ----------------------------------------------------------------- registry
    def parameters(self) -> dict[str, str]:
        """The planner's parameters as text (written into benchmark logs)."""
        out = {}
        for f in dataclasses.fields(self.options):
            value = getattr(self.options, f.name)
            out[f.name] = "" if value is None else (f"{value:g}" if isinstance(value, float) else str(value))
        return out

    def set_seed(self, seed: int) -> None:
        """Reseed the planner's random generator (the benchmark runner calls this per run)."""
        self._seed = int(seed)
        self.rng = np.random.default_rng(self._seed)

    @property
    def seed(self) -> int:
        return self._seed

    def progress(self) -> dict[str, float]:
        """The counters of the last ``solve`` (cumulative since the last ``clear``)."""
        out = dict(self.stats)
        if self.system is not None:
            out["propagations"] = self.system.propagations
            out["collision checks"] = self.system.validity_checks
        return out

    # ----------------------------------------------------------------- lifecycle
    def setup(self) -> None:
        super().setup()
        self.system = System(self.si, self.dynamics, self.validity)
        self._setup()

    def clear(self) -> None:
        super().clear()
        self.stats = dict.fromkeys(STANDARD_COUNTERS, 0)
        self.last_error = None
        if self.system is not None:
            self.system.propagations = 0
            self.system.validity_checks = 0
        self._clear()

    def solve(self, ptc: Any) -> Any:
        """Plan until ``ptc`` (an ``ob.PlannerTerminationCondition``, or any callable returning True to
        stop) says stop; a number is a time limit in seconds, as C++'s ``Planner::solve(double)``.

        Anything else raises ``TypeError`` before planning; an exception while planning is logged,
        kept in :attr:`last_error` and reported as ``PlannerStatus.CRASH`` (one escaping ``solve``
        would abort ``ompl.tools.Benchmark``).
        """
        if isinstance(ptc, int | float) and not isinstance(ptc, bool):
            if not math.isfinite(ptc) or ptc < 0:
                raise ValueError(f"{self.getName()}.solve: the time limit must be a finite number >= 0 s, not {ptc!r}")
            ptc = ob.timedPlannerTerminationCondition(float(ptc))
        elif not callable(ptc):
            raise TypeError(
                f"{self.getName()}.solve takes an ob.PlannerTerminationCondition or a time limit in seconds, "
                f"not {type(ptc).__name__}"
            )
        try:
            if self.system is None:
                self.setup()
            return self._solve(ptc)
        except Exception:  # an exception escaping solve() would abort ompl.tools.Benchmark
            self.last_error = traceback.format_exc()
            log.error("%s: crashed:\n%s", self.getName(), self.last_error)
            return ob.PlannerStatus(ob.PlannerStatus.CRASH)

    def _setup(self) -> None:
        """Allocate the planner's data structures (after :attr:`system` exists)."""

    def _clear(self) -> None:
        """Forget the tree and the last goal."""

    def _solve(self, ptc: Any) -> Any:
        raise NotImplementedError

    # ----------------------------------------------------------------- helpers
    def new_start_states(self) -> list[FloatArray]:
        """The start states not seen yet (``PlannerInputStates.nextStart``), as arrays."""
        assert self.system is not None
        pis = self.getPlannerInputStates()
        out = []
        while True:
            st = pis.nextStart()
            if st is None:
                break
            out.append(self.system.read(st))
        return out

    def add_solution(
        self,
        states: Sequence[FloatArray],
        controls: Sequence[FloatArray],
        steps: Sequence[int],
        approximate: bool,
        difference: float,
    ) -> Any:
        """Build an ``oc.PathControl`` and add it to the problem definition.

        Args:
            states: ``K + 1`` states, start first.
            controls: ``K`` controls.
            steps: ``K`` durations in propagation steps.
            approximate: Whether the path ends outside the goal.
            difference: Goal distance of the last state (0 for exact solutions).
        """
        sysm = self.system
        assert sysm is not None
        path = oc.PathControl(self.si)
        state = sysm.space.allocState()
        control = sysm.cspace.allocControl()
        sysm.write(states[0], state)
        path.append(state)
        for x, u, k in zip(states[1:], controls, steps, strict=True):
            sysm.write(x, state)
            sysm.write_control(u, control)
            path.append(state, control, k * sysm.step)
        self.getProblemDefinition().addSolutionPath(
            path, bool(approximate), float(difference) if math.isfinite(difference) else -1.0, self.getName()
        )
        return path

    def goal_distance_fn(self) -> Callable[[FloatArray], float]:
        """``x -> distanceGoal`` of the problem's goal (through OMPL's goal object)."""
        sysm = self.system
        assert sysm is not None
        goal = self.getProblemDefinition().getGoal()
        if goal is None:
            raise PlannerError(f"{self.getName()}: the problem definition has no goal")
        from ompl_taskspace.core.goals import StateRegionGoal, TaskRegionGoal

        if isinstance(goal, StateRegionGoal | TaskRegionGoal):
            return lambda x: float(goal.distance(x))  # the package's goals: no OMPL round trip
        scratch = sysm.space.allocState()

        def dist(x: FloatArray) -> float:
            sysm.write(x, scratch)
            return float(goal.distanceGoal(scratch))

        return dist
