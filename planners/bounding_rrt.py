"""BoundingRRT: reachability guidance over motion primitives plus a task-space Voronoi bias.

A. Shkolnik, M. Levashov, I. R. Manchester and R. Tedrake, "Bounding on rough terrain with the
LittleDog robot", IJRR 30(2), 2011; A. Shkolnik, *Sample-Based Motion Planning in
High-Dimensional and Differentially-Constrained Systems*, PhD thesis, MIT 2010, ch. 6.

The planner grows a tree of touchdown states, each edge one motion primitive (one OMPL control
step: :class:`~ompl_taskspace.locomotion.bounding.primitives.BoundingDynamics`). It combines the thesis's
two ideas, each switchable for ablations:

* **task-space Voronoi bias** (``task_space_bias``): samples are drawn in a low-dimensional task
  space ``y = h(x)`` and nearest neighbours are found there. The registry's ``bounding_rrt``
  takes the bounding problem's task space by name (``task_space``): ``body_feet``, the default,
  is the body's ``x``, ``z`` and pitch plus each foot's ``x`` from the body
  (:class:`~ompl_taskspace.spaces.bounding_task_space.BodyFeetTaskSpace`); ``body`` is the body
  alone (:class:`~ompl_taskspace.spaces.bounding_task_space.BodyTaskSpace`, the problem's
  ``task_space``). Across steps and gaps the feet matter: where the body is says nothing of
  whether the back foot has crossed (``benchmarks/results/bounding_feet``). Distances are
  Euclidean there, the pitch weighted by ``pitch_weight`` [m/rad], so the tree spreads over where
  the body and feet can be, not over the 14-D state space. Off: samples are
  uniform in the state space's bounds and distances are OMPL's state distance;
* **reachability guidance** (``reachability``): every node keeps its reachable set, the end
  states of a set of primitives (:class:`~ompl_taskspace.planners.reachability.ControlSet`: the
  corners of the primitive-parameter box (``extremes``), a grid, random parameters per node; by
  default one random primitive, grown as below), simulated when a sample first finds the node
  itself nearest (``lazy``, the default; the sample is then looked up again among the new points,
  so nodes no sample selects cost nothing; off: when the node is added, as the thesis does). A
  sample is used only if some node's reachable point is nearer to it than the nearest node; the
  tree then grows by that primitive, whose end state is already known (the primitive's outcome is
  discontinuous in its parameters, at touchdowns: reachable sets measure where the primitives
  actually go). Off: the nearest node is extended with the best of
  ``extend_controls`` random primitives (the one ending nearest the sample), as OMPL's
  ``control::RRT`` does with a directed control sampler.

A used reachable point is deactivated, so reachable sets run out (or are all invalid, where the
terrain is hard): after ``refill_after`` rejected samples in a row the node nearest to the last
sample gets ``sampled_controls`` new random primitives (without this the guided tree can reject
every sample forever). With ``exhausted_refills`` (default 8) a sample that finds nearest a node
whose set is used up refills that node at once with ``sampled_controls`` more (at most that many
times per node). Both on is the thesis's planner; both off is an RRT over motion primitives. The
defaults grow a node's set one random primitive at a time: one when a sample first selects the
node, one more each time a sample selects it with every point used or invalid, up to 9 (besides
the refills after ``refill_after`` rejected samples), each node's primitives drawn from its own
randomly shifted Halton sequence (``control_sequence``), so that a node selected again tries
parameters unlike those it tried, where independent draws clump: fewer primitives in all on every
terrain, faster on the flat, the slope and the rough boards, not distinguishable on the steps and
the gaps (``benchmarks/results/bounding_control_sequence/BOUNDING_REPORT.md``). Sets grown one at
a time simulated fewer primitives than lazy sets of 4 random primitives refilled twice on every
terrain, were faster on the flat and not distinguishable from them elsewhere
(``benchmarks/results/bounding_one_at_a_time/BOUNDING_REPORT.md``); those, the defaults before,
were faster than the thesis's eager sets (the corners + 4 random primitives per node) on the
steps and the slope, and not distinguishable from them on the flat, the gaps and the rough boards
(``benchmarks/results/bounding_refills/BOUNDING_REPORT.md``).
Nodes and reachable points share one exact nearest-neighbour index
(:class:`~ompl_taskspace.planners.reachability.ReachabilityIndex`, from RG-RRT) in the metric of
the chosen space.

The goal is an ``ompl.base.GoalRegion`` (the bounding problems: body ``x`` past the course);
a node inside it ends the search. Otherwise the node nearest to the goal is returned as an
approximate solution, and ``distance covered mm`` (the largest body progress along x in the
tree, [mm]) goes into the run's counters.

The nodes are full states with velocities: with primitives that chain (a bound starting from the
moving state the last one left), the reachable set of each node is simulated from its own state,
so nodes at the same place but moving differently reach different places. Given the plan's
``motion_time`` and a ``speed`` of a state, the counters also measure an exact solution's plan
(in :meth:`BoundingRRT.progress`, after the search, outside its time): ``plan motion ms``, its
length in time; ``plan speed mm per s``, its progress along x per second of motion; and
``plan slow nodes pct``, the share of its nodes after the start slower than ``SLOW_SPEED``;
``plan node speed mm per s``, the median speed of those nodes (each 0 without an exact solution).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError, checked_options
from ompl_taskspace.planners.reachability import (
    CONTROL_SEQUENCES,
    ControlSet,
    NodeControls,
    ReachabilityIndex,
    space_bounds,
)
from ompl_taskspace.planners.tree import GrowingArray, NearestNeighbors, StateMetric, Tree, TreePlanner

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace.planners")

#: BoundingRRT's own counters in :attr:`BoundingRRT.stats`
PLANNER_COUNTERS = (
    "rejected samples",
    "goal samples",
    "reachable points",
    "reachable sets",
    "primitives",
    "invalid primitives",
    "distance covered mm",
    "refills",
    "plan motion ms",
    "plan speed mm per s",
    "plan slow nodes pct",
    "plan node speed mm per s",
)
#: a plan's node slower than this counts in ``plan slow nodes pct`` [m/s]
SLOW_SPEED = 0.05
TIMING_KEYS = ("nearest neighbour", "propagation", "validity", "total")


@checked_options
@dataclass(frozen=True)
class BoundingRRTOptions:
    """Options of :class:`BoundingRRT` (all recorded in benchmark logs).

    Attributes:
        reachability: Reachability guidance on (the thesis) or off (ablation).
        task_space_bias: Sample and measure in the task space (the thesis) or in the state space.
        extremes: Reachable-set primitives: the ``2^m`` corners of the primitive-parameter box
            (off by default; on, with ``lazy`` off: the thesis's reachable sets).
        grid_points: Reachable-set primitives: grid values per parameter axis besides the corners.
        sampled_controls: Reachable-set primitives: random parameters per node, and per refill
            (default 1: with ``exhausted_refills``, a node's set grows one primitive at a time).
        extend_controls: Without reachability guidance: random primitives tried per extension.
        refill_after: With reachability guidance: after this many rejected samples in a row, the
            node nearest to the last one gets ``sampled_controls`` new random primitives (used
            reachable points are deactivated, and a tree whose reachable sets are used up or all
            invalid would reject every sample).
        exhausted_refills: With reachability guidance: a sample that finds nearest a node whose
            reachable set is used up (no unused valid point) gives the node ``sampled_controls``
            new random primitives at once, at most this many times per node, and is looked up
            again (0: off; such samples are rejected). Counted in ``refills``. Default 8: lazy
            sets without it ran out on the gaps and were slower there than eager sets
            (``benchmarks/results/bounding_reachable_sets``); with it they were as fast
            (``benchmarks/results/bounding_refills``), and sets grown one primitive at a time
            (``sampled_controls`` 1) simulated fewer primitives than sets of 4 refilled twice
            (``benchmarks/results/bounding_one_at_a_time``).
        lazy: With reachability guidance: simulate a node's reachable set when a sample first
            finds the node itself nearest, not when the node is added (nodes no sample ever
            selects cost no primitives). On by default; off: the thesis's eager reachable sets.
        control_sequence: Where a node's random primitives come from, one draw after another (its
            reachable set's, its refills', its plain extensions'): ``"halton"`` (default), the
            node's own randomly shifted Halton sequence
            (:class:`~ompl_taskspace.planners.reachability.NodeControls`): each primitive as
            uniform, a node's primitives together spread over the box; ``"random"``, independent
            uniform draws (the default before). With the guidance, the default simulated fewer
            primitives in all on every terrain and was faster on the flat, the slope and the rough
            boards, not distinguishable on the steps and the gaps
            (``benchmarks/results/bounding_control_sequence/BOUNDING_REPORT.md``).
        goal_bias: Probability of sampling the goal point instead of a random one.
        pitch_weight: Weight of the pitch in the task-space distance [m/rad].
        seed: Seed of the planner's random generator (None: from OMPL's seed).
    """

    reachability: bool = True
    task_space_bias: bool = True
    extremes: bool = False
    grid_points: int = 0
    sampled_controls: int = 1
    extend_controls: int = 1
    refill_after: int = 20
    exhausted_refills: int = 8
    lazy: bool = True
    control_sequence: str = "halton"
    goal_bias: float = 0.05
    pitch_weight: float = 0.1
    seed: int | None = None

    def __post_init__(self) -> None:
        for key in ("grid_points", "sampled_controls", "exhausted_refills"):
            value = getattr(self, key)
            if not (isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 1000):
                raise InvalidValueError(key, value, "an integer in [0, 1000]")
        if not (isinstance(self.refill_after, int) and self.refill_after >= 1):
            raise InvalidValueError("refill_after", self.refill_after, "a positive integer")
        if not (isinstance(self.extend_controls, int) and 1 <= self.extend_controls <= 1000):
            raise InvalidValueError("extend_controls", self.extend_controls, "an integer in [1, 1000]")
        for key in ("extremes", "lazy"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidValueError(key, getattr(self, key), "true or false")
        if self.control_sequence not in CONTROL_SEQUENCES:
            raise InvalidValueError("control_sequence", self.control_sequence, f"one of {', '.join(CONTROL_SEQUENCES)}")
        if self.reachability and not self.extremes and self.grid_points == 0 and self.sampled_controls == 0:
            raise InvalidValueError(
                "reachable-set primitives", 0, "at least one: extremes, grid_points or sampled_controls"
            )
        if not (0.0 <= self.goal_bias <= 1.0):
            raise InvalidValueError("goal_bias", self.goal_bias, "a probability in [0, 1]")
        if not (self.pitch_weight >= 0 and math.isfinite(self.pitch_weight)):
            raise InvalidValueError("pitch_weight", self.pitch_weight, "a non-negative weight [m/rad]")
        if self.seed is not None and not (isinstance(self.seed, int) and self.seed >= 0):
            raise InvalidValueError("seed", self.seed, "a non-negative integer or None")


class BoundingRRT(TreePlanner):
    """Reachability-guided, task-space-biased RRT over motion primitives (module docstring).

    Args:
        si: The ``oc.SpaceInformation`` (one primitive per propagation step).
        task_space: The task space (``project``, ``project_batch``, ``bounds``).
        goal_task: Task-space point sampled as the goal (goal bias with ``task_space_bias``).
        goal_state: State sampled as the goal without the task-space bias.
        options: :class:`BoundingRRTOptions`.
        dynamics: The problem's dynamics (equal to the setup's propagator).
        validity: ``x -> bool`` equal to the setup's validity checker.
        progress: ``x -> progress`` [m] recorded as the distance covered (default: ``x[0]``).
        motion_time: ``(states (K + 1, n), controls (K, m)) -> seconds`` a plan's motion lasts
            (None: the plan counters stay 0).
        speed: ``x -> speed`` [m/s] of a state, for ``plan slow nodes pct`` (None: that counter stays 0).
        name: The planner's name.
    """

    solution_edges = "primitives"
    counters = PLANNER_COUNTERS

    def __init__(
        self,
        si: Any,
        task_space: Any,
        goal_task: Sequence[float],
        goal_state: Sequence[float],
        options: BoundingRRTOptions | None = None,
        *,
        dynamics: Any | None = None,
        validity: Callable[[FloatArray], bool] | None = None,
        progress: Callable[[FloatArray], float] | None = None,
        motion_time: Callable[[FloatArray, FloatArray], float] | None = None,
        speed: Callable[[FloatArray], float] | None = None,
        name: str = "BoundingRRT",
    ) -> None:
        options = BoundingRRTOptions() if options is None else options
        if not isinstance(options, BoundingRRTOptions):
            raise PlannerError(f"options must be a BoundingRRTOptions, not {type(options).__name__}")
        super().__init__(si, name, options, dynamics, validity)
        self.task_space = task_space
        self.goal_task = np.asarray(goal_task, dtype=float).reshape(-1)
        self.goal_state = np.asarray(goal_state, dtype=float).reshape(-1)
        self.progress_of = progress or (lambda x: float(x[0]))
        self.motion_time = motion_time
        self.speed_of = speed
        self._measured: tuple[int, int] | None = None  # (goal node, tree size) the plan counters are of
        self.timing = dict.fromkeys(TIMING_KEYS, 0.0)
        self._make_streams()
        self._reset_counters()

    # ----------------------------------------------------------------- lifecycle
    def set_seed(self, seed: int) -> None:
        super().set_seed(seed)
        self._make_streams()

    def _make_streams(self) -> None:
        samples, controls = np.random.SeedSequence(self.seed).spawn(2)
        self.rng = np.random.default_rng(samples)
        self.control_rng = np.random.default_rng(controls)

    def _setup(self) -> None:
        sysm = self.system
        assert sysm is not None
        opts = self.options
        if opts.task_space_bias:
            low, high = (np.asarray(b, dtype=float) for b in self.task_space.bounds)
            weights = np.ones(len(low))
            if len(low) >= 3:
                weights[2] = opts.pitch_weight
            self.metric = StateMetric.real_vector(len(low), weights)
            self.low, self.high = low, high
            if self.goal_task.size != len(low):
                raise PlannerError(f"goal_task has {self.goal_task.size} values; the task space has {len(low)}")
        else:
            self.metric = StateMetric(sysm.space)
            self.low, self.high, _ = space_bounds(sysm.space)
            if self.goal_state.size != sysm.dim:
                raise PlannerError(f"goal_state has {self.goal_state.size} values; the state has {sysm.dim}")
        self.controls = ControlSet(
            sysm.control_low, sysm.control_high, opts.grid_points, opts.sampled_controls, opts.extremes
        )
        self.node_controls = NodeControls(sysm.control_low, sysm.control_high, opts.control_sequence)
        self._reset_tree()

    def _reset_tree(self) -> None:
        sysm = self.system
        assert sysm is not None
        self.index = ReachabilityIndex(self.metric, sysm.control_dim)
        self.nodes_nn = NearestNeighbors(self.metric.dim, self.metric)
        self.tree = Tree(sysm.dim, sysm.control_dim, 1024)
        self.reach_states = GrowingArray(sysm.dim, 4096)
        self.node_controls.clear()
        self.timing = dict.fromkeys(TIMING_KEYS, 0.0)
        self.best_progress = -math.inf
        self._goal_node = -1
        self._measured = None
        self._goal_seen: Any = None  # the goal the tree's goal distances were measured against
        self._rejections = 0
        self._expanded: set[int] = set()  # the nodes whose reachable sets are simulated
        self._live: dict[int, int] = {}  # node -> its unused valid reachable points
        self._exhausted: dict[int, int] = {}  # node -> refills given because its set was used up

    # ----------------------------------------------------------------- registry
    def parameters(self) -> dict[str, str]:
        """The options, and the task space sampled in (written into benchmark logs)."""
        space = getattr(self.task_space, "name", type(self.task_space).__name__)
        return {
            **super().parameters(),
            "task space": str(space) if self.options.task_space_bias else "off (state space)",
        }

    def profile(self) -> dict[str, float]:
        return dict(self.timing)

    def progress(self) -> dict[str, float]:
        """The counters; with an exact solution also its plan's (module docstring), measured once per solution."""
        goal = getattr(self, "_goal_node", -1)  # -1 before the first setup
        if goal >= 0 and self.tree_size and self._measured != (goal, self.tree_size):
            self._measured = (goal, self.tree_size)
            self._measure_plan(goal)
        return super().progress()

    def _measure_plan(self, node: int) -> None:
        """The plan counters (module docstring) of the path to ``node``."""
        states, controls, _ = self.tree.path_to(node)
        S, U = np.asarray(states, dtype=float), np.asarray(controls, dtype=float)
        if self.motion_time is not None and len(U):
            seconds = float(self.motion_time(S, U))
            self.stats["plan motion ms"] = int(round(1000.0 * seconds))
            if seconds > 0:
                mm = 1000.0 * (self.progress_of(S[-1]) - self.progress_of(S[0]))
                self.stats["plan speed mm per s"] = int(round(mm / seconds))
        if self.speed_of is not None and len(S) > 1:
            speeds = [float(self.speed_of(x)) for x in S[1:]]
            slow = sum(v < SLOW_SPEED for v in speeds)
            self.stats["plan slow nodes pct"] = int(round(100.0 * slow / len(speeds)))
            self.stats["plan node speed mm per s"] = int(round(1000.0 * float(np.median(speeds))))

    # ----------------------------------------------------------------- geometry
    def _point(self, x: FloatArray) -> FloatArray:
        """The point of a state in the metric's space (task space or the state itself)."""
        if self.options.task_space_bias:
            return np.asarray(self.task_space.project(x), dtype=float)
        return np.asarray(x, dtype=float)

    def _points(self, X: FloatArray) -> FloatArray:
        if self.options.task_space_bias:
            return np.asarray(self.task_space.project_batch(X), dtype=float)
        return np.asarray(X, dtype=float)

    def _sample(self) -> FloatArray:
        if self.rng.random() < self.options.goal_bias:
            self.stats["goal samples"] += 1
            return (self.goal_task if self.options.task_space_bias else self.goal_state).copy()
        return self.rng.uniform(self.low, self.high)

    # ----------------------------------------------------------------- solve
    def _solve(self, ptc: Any) -> Any:
        t_start = time.perf_counter()
        sysm = self.system
        assert sysm is not None
        goal = self._start_solve()
        if goal is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        if not isinstance(goal, ob.GoalRegion):
            log.error("%s: the goal is a %s; BoundingRRT needs an ompl.base.GoalRegion", self.getName(), type(goal))
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        self._threshold = float(goal.getThreshold())
        self._goal = self.goal_distance_fn()
        # a tree grown before this solve is measured again: a new goal (ss.setGoal), or the same goal object
        # changed in place (a user's own region), makes its distances and its goal node stale
        new_goal, self._goal_seen = goal is not self._goal_seen, goal
        if self.tree_size:
            self._remeasure(new_goal)
        solution = self._goal_node
        for x0 in self.new_start_states():
            if not sysm.is_valid(x0):
                log.warning("%s: skipping an invalid start state %s", self.getName(), np.round(x0, 4).tolist())
                continue
            node = self._add_node(x0, -1, None)
            solution = node if self.goal_dist[node] <= self._threshold else solution
            if solution < 0 and self._goal_node >= 0:
                solution = self._goal_node
        if self.tree_size == 0:
            log.error("%s: there are no valid initial states", self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        stats = self.stats
        outcomes = dict(getattr(self.dynamics, "outcomes", None) or {})  # primitive results by status so far
        while solution < 0 and not ptc():
            stats["iterations"] += 1
            sample = self._sample()
            if self.options.reachability:
                solution = self._guided_step(sample)
            else:
                solution = self._plain_step(sample)
            if solution < 0 and self._goal_node >= 0:
                solution = self._goal_node
        if solution >= 0:  # the goal node of a plain step too (the ablation): its plan is measured (progress)
            self._goal_node = solution
        status = self._finish(solution)
        self.timing["total"] += time.perf_counter() - t_start
        self._sync_counters()
        if solution < 0 and stats["graph motions"] == 0 and stats["primitives"] > 0:
            self._warn_dead_start(outcomes)
        log.info(
            "%s: created %d states (%d iterations, %d rejected samples, %d primitives)",
            self.getName(),
            self.tree_size,
            stats["iterations"],
            stats["rejected samples"],
            stats["primitives"],
        )
        return status

    def _warn_dead_start(self, before: dict[str, int]) -> None:
        """Every primitive from the start was invalid: say so, with why where the dynamics counts it."""
        why = ""
        after = getattr(self.dynamics, "outcomes", None)
        if isinstance(after, dict):
            failed = {k: n - before.get(k, 0) for k, n in after.items() if k != "ok" and n > before.get(k, 0)}
            if failed:
                why = " (" + ", ".join(f"{k} {n}" for k, n in sorted(failed.items(), key=lambda kv: -kv[1])) + ")"
        log.warning(
            "%s: all %d primitives simulated from the start were invalid%s; the tree never grew "
            "(the start state, the primitives' bounds or the problem's limits leave no valid motion)",
            self.getName(),
            self.stats["primitives"],
            why,
        )

    def _guided_step(self, sample: FloatArray) -> int:
        """The reachability rule: extend by the nearest reachable point, or reject the sample."""
        t0 = time.perf_counter()
        entry, _ = self.index.nearest(sample[None, :])
        self.timing["nearest neighbour"] += time.perf_counter() - t0
        e = int(entry[0])
        if e >= 0 and self.index.kind[e] == ReachabilityIndex.NODE:
            near = int(self.index.ref[e])
            extra = None  # primitives to simulate for the node: 0 is its whole reachable set
            if self.options.lazy and near not in self._expanded:
                extra = 0  # the node's first selection: its reachable set now
            elif (
                near in self._expanded
                and self._live.get(near, 0) == 0
                and self._exhausted.get(near, 0) < self.options.exhausted_refills
            ):
                # the node's set is used up: the rule cannot tell whether the sample is out of its
                # reach, so the node gets new primitives at once
                self._exhausted[near] = self._exhausted.get(near, 0) + 1
                self.stats["refills"] += 1
                extra = self.controls.sampled or 1
            if extra is not None:
                self._expand(near, extra)
                if self._goal_node >= 0:
                    return self._goal_node
                # the sample again: only the new points can be nearer than the node was
                t0 = time.perf_counter()
                entry, _ = self.index.nearest(sample[None, :])
                self.timing["nearest neighbour"] += time.perf_counter() - t0
                e = int(entry[0])
        if e < 0 or self.index.kind[e] != ReachabilityIndex.REACHABLE:
            self.stats["rejected samples"] += 1
            self._rejections += 1
            if self._rejections >= self.options.refill_after:
                # the reachable sets near the samples are used up (or all invalid): the node the
                # last sample was nearest to gets new random primitives
                self._rejections = 0
                near = int(self.index.ref[e]) if e >= 0 else int(self.nodes_nn.nearest(sample)[0])
                self._expand(near, self.controls.sampled or 1)
                self.stats["refills"] += 1
            return -1
        self._rejections = 0
        reach = int(self.index.ref[e])
        owner = int(self.index.owner[reach])
        u = self.index.controls[reach].copy()
        x = self.reach_states[reach].copy()
        self.index.use(reach)
        self._live[owner] -= 1
        node = self._add_node(x, owner, u)
        return node if self.goal_dist[node] <= self._threshold else -1

    def _plain_step(self, sample: FloatArray) -> int:
        """Nearest node, the best of ``extend_controls`` of its primitives toward the sample."""
        t0 = time.perf_counter()
        near, _ = self.nodes_nn.nearest(sample)
        self.timing["nearest neighbour"] += time.perf_counter() - t0
        x = self.X[near]
        U = self.node_controls.draw(near, self.options.extend_controls, self.control_rng)
        states, valid = self._propagate(x, U)
        if not valid.any():
            return -1
        states, U = states[valid], U[valid]
        d = self.metric.distance(self._points(states), sample)
        i = int(np.argmin(d))
        node = self._add_node(states[i], near, U[i])
        return node if self.goal_dist[node] <= self._threshold else -1

    def _propagate(self, x: FloatArray, U: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """End states of the primitives ``U`` from ``x`` and which are valid."""
        sysm = self.system
        assert sysm is not None
        t0 = time.perf_counter()
        states = sysm.propagate_batch(x, U)
        t1 = time.perf_counter()
        valid = np.fromiter((sysm.is_valid(s) for s in states), dtype=bool, count=len(states))
        self.timing["propagation"] += t1 - t0
        self.timing["validity"] += time.perf_counter() - t1
        self.stats["primitives"] += len(U)
        self.stats["invalid primitives"] += int((~valid).sum())
        return states, valid

    def _add_node(self, x: FloatArray, parent: int, u: FloatArray | None) -> int:
        """Add a node reached by primitive ``u`` (one propagation step) from ``parent``; index it."""
        gd = float(self._goal(x))
        node = self._grow(x, parent, u, 0 if parent < 0 else 1, gd)
        point = self._point(x)
        self.nodes_nn.add(point)
        self.best_progress = max(self.best_progress, self.progress_of(x))
        if self.options.reachability:
            self.index.add_node(point)
            if gd > self._threshold and not self.options.lazy:
                self._expand(node)
        return node

    def _remeasure(self, new_goal: bool = True) -> None:
        """Every node's goal distance against the goal as it is now; the goal node is one of that goal.

        A node that lay in the old goal was never expanded (a goal node ends the search); outside
        the new goal it gets its reachable set now, as it would have when it was added. Nothing changes
        when the goal is the same object and every distance is the same.
        """
        d = np.array([float(self._goal(x)) for x in self.X.view], dtype=float)
        if not new_goal and np.array_equal(d, self.goal_dist.view):
            return
        self.goal_dist.view[:] = d
        inside = np.flatnonzero(d <= self._threshold)
        self._goal_node = int(inside[0]) if inside.size else -1
        if self._goal_node < 0 and self.options.reachability and not self.options.lazy:
            for node in range(len(d)):
                if node not in self._expanded:
                    self._expand(node)
                    if self._goal_node >= 0:
                        break

    def _expand(self, node: int, extra: int = 0) -> None:
        """Simulate node ``node``'s reachable set (or ``extra`` more random primitives) and index it."""
        x = self.X[node]
        if extra:
            U = self.node_controls.draw(node, extra, self.control_rng)
        else:
            self._expanded.add(node)
            self.stats["reachable sets"] += 1
            U = self.node_controls.draw(node, self.controls.sampled, self.control_rng)
            if len(self.controls.fixed):
                U = np.vstack((self.controls.fixed, U))
        states, valid = self._propagate(x, U)
        if not valid.any():
            return
        states, U = states[valid], U[valid]
        ids = self.index.add_reachable(node, self._points(states), U, 1)
        self._live[node] = self._live.get(node, 0) + len(ids)
        for i, s in zip(ids, states, strict=True):
            if int(i) != len(self.reach_states):  # pragma: no cover - ids are consecutive
                raise PlannerError("reachable ids out of order")
            self.reach_states.append(s)
        # a reachable point in the goal becomes a node at once (the search ends there)
        for i, s in zip(ids, states, strict=True):
            if self._goal(s) <= self._threshold:
                self.index.use(int(i))
                self._live[node] -= 1
                # a node in the goal is never expanded, so this adds it and nothing more
                self._goal_node = self._add_node(s, node, U[int(i) - int(ids[0])])
                return

    def _sync_counters(self) -> None:
        sysm = self.system
        assert sysm is not None
        self.stats["propagations"] = sysm.propagations
        self.stats["collision checks"] = sysm.validity_checks
        self.stats["nearest-neighbour queries"] = self.index.nn.queries + self.nodes_nn.queries
        self.stats["reachable points"] = self.index.n_reachable
        start = self.progress_of(self.X[0]) if len(self.X) else 0.0
        self.stats["distance covered mm"] = int(round(1000.0 * max(self.best_progress - start, 0.0)))
