"""RG-RRT: the reachability-guided RRT as a generic OMPL control planner.

A. Shkolnik, M. Walter and R. Tedrake, "Reachability-guided sampling for planning under
differential constraints", ICRA 2009; A. Shkolnik, *Sample-Based Motion Planning in
High-Dimensional and Differentially-Constrained Systems*, PhD thesis, MIT 2010, ch. 5.

An RRT grown under differential constraints extends a node toward a sample with the best of a
few controls; its Voronoi bias then favours nodes that are near many samples but cannot move
toward them (a pendulum at its torque limit: the tree keeps pushing on states whose reachable
set points elsewhere). RG-RRT measures closeness to what a node can *reach*:

1. every node ``x`` keeps reachable points ``R(x) = {x(dt; x, u_i)}``: the states reached by a set
   of controls ``u_i`` (:class:`~ompl_taskspace.planners.reachability.ControlSet`: the extremes of
   the control box, optionally a grid and random controls) held for ``dt`` = ``reachable_steps``
   propagation steps (by default 5, lengthened where the system moves slowly, ``reachable_spread``;
   clamped to the setup's control durations), computed as soon as the node is
   added, in one batch per step, and by default every state on the way (``path_points``);
2. each iteration draws a sample ``s`` (the goal with probability ``goal_bias`` when the goal
   can be sampled), finds the nearest node ``x_near`` and the nearest reachable point ``r`` of any
   node; if ``d(s, r) >= d(s, x_near)`` the sample is **rejected** and a new one drawn (a goal
   sample is first given a second chance: ``x_near`` gets ``goal_refill`` new random controls,
   see "Goal samples" below);
3. otherwise the tree grows from ``r``'s owner with ``r``'s control: the new state is ``r``
   itself (already propagated and checked), extended further with the same control, one
   propagation step at a time, while the distance to ``s`` decreases, the states stay valid and
   the motion stays within ``max_extension_steps`` (and OMPL's control duration bounds);
4. the new node gets its reachable set; a reachable point inside the goal becomes a node at
   once (``goal_check_reachable``), and a node inside the goal ends the search with an exact
   solution. Otherwise, when time runs out, the node nearest to the goal gives an approximate
   solution, as OMPL's ``control::RRT`` does.

The metric. ``d`` is OMPL's distance of the state space (SO2 the short way round, subspace
weights), with optional extra per-coordinate weights (``metric_weights``) and, optionally, each
coordinate's difference divided by its sampling range (``normalize_metric``: 2 pi for an angle,
``high - low`` for a bounded real coordinate), so that a coordinate's units alone (velocity
bounds of +-8 and +-12 rad/s against angles of range 2 pi) do not decide the search. On the
development members of the ``rg-family`` problems the division did not help (with path points:
about the same on the pendulums, mixed on the acrobots, 1.2-1.3x the propagations on the cars),
so it is off by default.

Reachable sets along the path (``path_points``). The thesis's reachable set holds only the end
points of the controls. Measured on an acrobot a user builds with plain OMPL (the tests'
``hand_acrobot``: other masses and lengths than Spong's, velocity bounds +-8 and +-12 rad/s, own
RK4 propagator, elbow torque <= 4 N m, OMPL's distance, 5-step sets), the end points lay a median 4.9 distance units from their node while a uniform sample's nearest
entry was a median 1.5 away: the sets reach three times further than the tree is dense, so a
sample near any node is nearer to the node than to its end points and is rejected (79-82 % of
the samples), and an accepted one grows a 5-step edge past it (extension steps were 1-2 % of
the nodes). The states a control passes through on the way are computed anyway; kept as
reachable points (each with its own duration, from the setup's minimum control duration), they
span the distances from the node to the end, a sample between a node and its end points is no
longer rejected, and the edge it grows is as long as the sample asks for: on the same runs the
rejected share fell to 51-53 % (29-44 % with ``normalize_metric`` too), for the same propagations
per node. Using one of them deactivates every point of its control from that node (the earlier
ones lie on the new edge, the later ones are the new node's own path points), so no state stands
twice in the index.

Goal samples (``goal_refill``). A uniform sample that is rejected is replaced by another; a goal
sample (``ob.GoalState``: always the same state) meets the same nearest node every time, and that
node is typically the tree's closest state to the goal, reached by the reachable point that was
closest: its own reachable points (the same few controls) lead away from the goal. So the rule
rejects the goal samples again and again and the goal bias does nothing. On the tests'
``hand_acrobot`` (an exploratory run, seed 2, 15 s; the test
``test_goal_samples_are_refilled_instead_of_rejected_on_a_hand_built_acrobot`` pins the same
effect under a call budget): 3 of 1625 goal samples were accepted, while the best node stayed
at goal distance 0.70 against the goal's 0.5. OMPL's ``control::RRT`` tries a new random control
from the nearest node at every goal sample, a local random search that ends up in the goal. RG-RRT
now does the same within its rule: a goal sample whose nearest entry is a node gives that node
``goal_refill`` random controls (uniform in the control box, their points along the path added to
the node's reachable set, the same propagations as a node's own control) and is decided again;
it is rejected only if the node is still nearer. Uniform samples are not refilled (they are the
rule's saving), but for one case: a tree in which no node has an unused valid reachable point rejects
every sample, and there every sample refills its nearest node the same way (a random extension, as
``control::RRT`` makes) until a node has points again. An rg-family double integrator boxed in by walls
(member 1013, ``tests/test_rg_rrt.py::test_a_tree_boxed_in_by_walls_grows_again_from_random_extensions``)
had stalled there for a whole 60 s run with 47 nodes: goal refills alone give the node nearest the goal
controls that lead away from it. With ``goal_refill = 0`` such a tree stops with a warning.

Lazy reachable sets (``lazy_reachable``, off by default). A node's set can instead be built only
when a sample first has the node as its nearest entry (the nodes no sample comes near never pay
for one). In exploratory runs 64 % of the hand-built acrobot's nodes got a set, but the rule, blind
to the points of the nodes without one, let more samples through, and on the ``rg-family``
double integrators (development members 0-2, ``ompl-taskspace plan ... --seed 3``) the trees
grew 2.3-13 times larger with 1.3-6.6 times the propagations, so it is off. Why: RG-RRT grows
mostly from reachable sets of nodes that are *not* the sample's nearest node (a set lies ahead
of its node, where its drift and controls take it): of the accepted samples, 0.91 on the
hand-built acrobot, 0.88 on development acrobots, 0.74 on cars, 0.62 on a pendulum and 0.54-0.57
on double integrators (``benchmarks/rg_counters.py``). A set built only when a sample comes near
its node is missing exactly where it would have been used, so the tree grows from older sets
instead; building it when the node is first a sample's nearest *node* (an exploratory variant,
not kept) grew larger trees still.

The reachable sets' duration (``reachable_spread``). How far ``reachable_steps`` propagation steps
take a state differs between systems by an order of magnitude: on the ``rg-family`` development
members one step moves a state by a median 0.02-0.04 of the state space's median pair distance on
a double integrator (accelerations of 0.5-1.5 m/s^2 in a 10 m x 10 m world, steps of 0.1 s), 0.05
on a car, 0.06-0.08 on a pendulum, 0.20-0.25 on an acrobot (0.10 on the hand-built acrobot), so the
thesis's 5 steps leave a double integrator's sets half as far from their nodes, relative to the
space, as a pendulum's and an eighth as far as an acrobot's. The duration is
therefore measured once at setup on the user's system
(:func:`~ompl_taskspace.planners.reachability.spread_duration`: 16 probe states, one propagation
step each, the separation taken as growing linearly with the duration) and extended from 5 steps
until the sets' points lie a median ``reachable_spread`` (0.25) of that pair distance from their
nodes, up to the setup's longest control duration; it is never shortened. A ``reachable_steps``
given explicitly is used as it is. On
the development members this gives the pendulums, acrobots and the hand-built acrobot their 5
steps (the same trees, 16 propagations more), the cars 6 and the double integrators 7-10.
Measured on development members and seeds, side by side with ``control::RRT`` under call budgets
(``benchmarks/rg_variants.py``; docs/experiments.md E2, "Round 5"; double integrators 0-5, seeds
11-16): the class's median propagations fell from 0.69 to 0.49 of RRT's and its median CPU time
from 1.28 to 0.66 of RRT's; on the cars (members 0-3) from 0.44 to 0.36 and from 0.50 to 0.37.
Shortening the sets of fast systems as well (an exploratory form without the floor: 2 steps on
acrobot member 0) grew 2-3 times the nodes there (seeds 11-13: 6840, 3695, 8549 against 3492,
1883, 2567) and 1.7-3.1 times the CPU time, so the duration is only ever lengthened.

Extrapolated reachable sets (``extrapolate_sets``). A node's set costs ``controls x K``
propagations, most of them for points that are never used: on the ``rg-family`` double integrators
(4 corners, 7-10 steps) a node paid 28-40 propagations for its set against about 6 propagations per
node of ``control::RRT``, and only the one point a sample picks becomes a node. Where the motion
under a constant control is a polynomial of degree two or less in time (a double integrator, whose
exact step is ``p + v t + a t^2 / 2``; a kinematic point or a joint-velocity arm), a control's states
after ``3 .. K`` steps are the quadratic through the node and its first two steps,
``x_j = x + j d1 + j (j - 1) / 2 (d2 - d1)`` with ``d1 = x_1 - x``, ``d2 = x_2 - x_1``, equal to the
propagated states to rounding. The planner does not assume it: the first
:data:`EXTRAPOLATION_CHECKS` sets are propagated step by step as before and compared with their
extrapolation (every valid state, per coordinate, to a relative :data:`EXTRAPOLATION_TOLERANCE`,
angles the short way round); on a pendulum, an acrobot or a car the first set already disagrees,
and nothing changes (the same trees and counts). When all agree, later sets propagate each control
two steps and extrapolate the rest; the extrapolated points are checked for validity as propagated
ones are (step by step, a control's path ending at its first invalid state), so the rejection rule
sees the same points (to rounding) and decides as before. Only a point a sample picks is propagated (from its
control's real second state, ``k - 2`` steps, each checked): the node is the propagated state, so
every edge re-propagates exactly. A propagated state that differs from its extrapolation (or an
invalid one) is an ``extrapolation miss``: the system is quadratic only in part (a drag, a
saturation), and later sets are propagated again. Extrapolated paths are not taken over by a
child (``reused path states``), since they are not propagated states. Measured on the ``rg-family``
development double integrators 0-19, seeds 11-16, side by side with ``control::RRT`` under call
budgets (``benchmarks/rg_variants.py``; docs/experiments.md E2, "Round 6"): the class's median
propagations fell from 0.51 to 0.27 of RRT's and its median CPU time from 0.64 to 0.58 of RRT's
(paired run by run, propagating every set took 1.85 times the propagations and 1.09 times the CPU
time); the cars, pendulums and acrobots grew the same trees with the same counts.

Lazy validity (``lazy_validity``, off by default). An extrapolated set's states are all checked for
validity when the set is built (4 controls x 7-10 steps on a double integrator), while a node uses one
or two of them: on the ``rg-family`` development double integrators about 3 checks per propagation
against ``control::RRT``'s one, for a check that costs both planners the same. With the option the
states of an extrapolated set that lie inside the state bounds enter the index unchecked (those
outside are checked at once: a bounds test in the package's checkers, and a path ends at its first
invalid state, so most of them never enter), and a point is checked, with the unchecked states before
it on its control's path, only when it is the nearest entry of a pending sample. The rule, exactly: a
sample's nearest entry is decided only once it is a node or a point known valid; an unchecked one is
checked (all pending samples' at once, in one batch); if its path leaves the valid states at step
``f``, the control's points at steps ``f ..`` are deactivated and the samples that had them are searched
again. The nearest entry that survives is the nearest of the points a set checked when built would have
held (the same states; ties go to the lowest index, and the order of the valid entries is the same), so
a sample is rejected, as in the thesis, exactly when its nearest entry is a node, and every decision and
tree is the eager one: the option changes which states are checked and when, never what is decided.
Its cost is the index: unchecked invalid points stay in it until a sample reaches them, and each one
reached is a search again (see docs/experiments.md E2, "Round 8").

Implementation and cost. Nodes and reachable points live in one exact nearest-neighbour index
(:class:`~ompl_taskspace.planners.reachability.ReachabilityIndex`, a periodic k-d tree), so step
2 is one query: the nearest entry is either a reachable point (use it) or a node (reject). Samples
are drawn and tested in batches (:class:`~ompl_taskspace.planners.reachability.PendingSamples`):
one vectorised query per batch, and after each extension only the pending samples' distances to
the new entries are computed, which reproduces the one-sample-at-a-time decisions exactly. A
used reachable point is deactivated (its state is now a node, or lies on the new edge). The
planner needs only an ``oc.SpaceInformation`` with a ``RealVectorControlSpace``; with the
problem's batch ``dynamics`` and numpy ``validity`` (which must equal the setup's propagator and
checker) a reachable set costs one vectorised call per step instead of one OMPL call per point.
Every stored edge is a sequence of single propagation steps, so it re-propagates exactly
through ``si.propagate``. A node grown from its parent's path point at step ``k`` of control ``u`` (with no
extension past it) starts where that path was, so when ``u`` is among its own controls the
parent's states at steps ``k + 1 .. K`` are its first ``K - k`` states of ``u`` and are taken
over instead of propagated again (the counter ``reused path states``; the same states, on the
tests' same-tree cases 7-16 % fewer propagations). Likewise an extension from a path point at step
``k < K`` would first propagate one more step of the same control, which gives the owner's stored
point at step ``k + 1``; the sample's nearest entry being the chosen point, that state is no
nearer (checked on the stored point), so the extension stops there without the propagation (the
counter ``known extension stops``; the same trees, one propagation and one check fewer each). An
extension that stops because its next step came no nearer to the sample, or left the valid
states, has propagated and checked that step: it is the new node's first state of the same
control, so the node's set starts from it instead of propagating it again (counted among the
``reused path states``; the same trees, 2-6 % fewer propagations on rg-family members). On
a plain ``ob.GoalState`` the goal distances of a new reachable set are screened in numpy (OMPL's
distance up to rounding), and only the states within the threshold plus a rounding slack are
measured by the goal itself.

Usage, on any ``oc.SimpleSetup`` (your own propagator and validity checker included)::

    from ompl_taskspace.planners import RGRRT, RGRRTOptions

    planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(reachable_steps=10, seed=1))
    ss.setPlanner(planner)
    ss.solve(10.0)
    print(planner.progress())   # graph states, iterations, rejected samples, propagations, ...

or by name, ``make_planner("rgrrt", setup, {"reachable_steps": "10"})`` (which passes a package
problem's batch dynamics and numpy validity checker along).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError, checked_options
from ompl_taskspace.planners.base import PropagationInterrupted
from ompl_taskspace.planners.nearest import EmbeddedMetric
from ompl_taskspace.planners.reachability import (
    MAX_FIXED_CONTROLS,
    ControlSet,
    PendingSamples,
    ReachabilityIndex,
    goal_batch_distance,
    propagate_reachable,
    propagate_reachable_path,
    propagate_reachable_paths,
    space_bounds,
    spread_duration,
)
from ompl_taskspace.planners.tree import GrowingArray, StateMetric, Tree, TreePlanner

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace.planners")

#: Controls of a node's reachable set built in one go; a larger set is built this many at a time with the
#: termination condition read in between (:meth:`RGRRT._expand`)
SET_CHUNK = 512
#: Seconds a reachable set may propagate before the termination condition is read between its propagation
#: steps too (:meth:`RGRRT._expand`): a set of long durations through a slow propagator is seconds even
#: within one chunk. Sets that are quicker read it as before (a condition counting its reads sees the same).
SET_READ_AFTER = 0.25

#: RGRRT's own counters in :attr:`RGRRT.stats` (next to the standard ones)
PLANNER_COUNTERS = (
    "rejected samples",
    "goal samples",
    "reachable points",
    "extension steps",
    "expanded nodes",
    "goal refills",
    "exhausted refills",
    "reused path states",
    "known extension stops",
    "set propagations",
    "extension propagations",
    "extrapolated points",
    "realized steps",
    "extrapolation misses",
    "short realizations",
    "invalid extension steps",
    "set checks",
    "chosen points",
    "point checks",
    "invalid chosen points",
)
#: the first reachable sets compared with their extrapolation before later sets are extrapolated
EXTRAPOLATION_CHECKS = 4
#: an extrapolated state equals the propagated one when every coordinate is within this, relative [-]
EXTRAPOLATION_TOLERANCE = 1e-9
#: the reachable sets' duration when ``reachable_steps`` is None, before ``reachable_spread`` lengthens it [steps]
DEFAULT_REACHABLE_STEPS = 5
#: the profile categories of :attr:`RGRRT.timing` [s]
TIMING_KEYS = ("nearest neighbour", "propagation", "validity", "goal", "total")


@checked_options
@dataclass(frozen=True)
class RGRRTOptions:
    """Options of :class:`RGRRT` (all recorded in benchmark logs).

    Attributes:
        goal_bias: Probability of sampling the goal region (when the goal can be sampled) [-].
        grid_points: Reachable-set controls: grid values per control axis, added to the corners
            of the control box (0: corners only; 1: also the centre; 3: ``{low, mid, high}^m``).
        sampled_controls: Reachable-set controls: random controls drawn for each node.
        extremes: Reachable-set controls: include the ``2^m`` corners of the control box (the
            thesis's bang-bang set; for a large control dimension ``m`` use False and sampled
            controls: at most 2^20 fixed controls per node are accepted).
        corners: With ``extremes``: each node's reachable set takes ``corners`` of the ``2^m``
            corners, drawn at random per node in antipodal pairs ``(c, -c)`` (one more random
            corner when odd), instead of all of them (``>= 2^m``: all; 0, the default: all up to
            ``m = 12``, 4096 drawn per node above, where all of them would cost minutes of propagation
            for one node; at most 2^20, the cap of a fixed control set). Fewer
            propagations per node for a control space of 2 or more dimensions, but more nodes: on
            the development double integrators and cars (``benchmarks/rg_variants.py``, seeds
            11-16) 2 corners of 4 grew 1.4-2.7 times the nodes and took more CPU time everywhere;
            3 of 4 took fewer propagations than all 4 but more CPU time on all five members, so
            it is off.
        reachable_steps: Duration ``dt`` of the reachable-set controls [propagation steps]
            (raised to the setup's minimum control duration if below it, lowered to its maximum
            control duration if above it, so every edge's duration is within the setup's
            bounds). None (the default): :data:`DEFAULT_REACHABLE_STEPS` (5, the mean duration
            of ``control::RRT``'s random controls with OMPL's usual 1..10 steps), lengthened per
            system by ``reachable_spread``; an integer: that duration as it is. Longer makes the
            reachable sets spread further from their nodes (which helps most when the dynamics
            are slow, e.g. the pendulum at a tight torque limit).
        reachable_spread: With ``reachable_steps = None``: the 5 steps are lengthened, up to the
            setup's longest control duration, until the reachable points lie a median
            ``reachable_spread`` times the state space's median pair distance from their nodes
            (measured once at setup on a few probe states,
            :func:`~ompl_taskspace.planners.reachability.spread_duration`; see "The reachable sets'
            duration" in the module docstring) [-]. 0: 5 steps as they are.
        max_extension_steps: Longest extension [propagation steps]: after reaching the chosen
            reachable point the control is held while the distance to the sample decreases, up to
            this duration (None: the setup's maximum control duration; ``reachable_steps`` or
            less: exactly one reachable-set duration, the thesis's basic step).
        metric_weights: Extra per-coordinate weights of the distance (None: OMPL's metric).
        normalize_metric: Divide each coordinate's difference by its sampling range (SO2: 2 pi;
            a real-vector coordinate: high - low of its bounds) before OMPL's subspace norms, so
            that no coordinate dominates the nearest-neighbour and rejection decisions by its
            units alone (see "The metric" in the module docstring). False (the default, chosen on
            the development members of the ``rg-family`` problems, where it did no better): OMPL's
            distance.
        goal_check_reachable: Make a reachable point that lies in the goal a node at once.
        path_points: Keep a reachable point at every step of each reachable-set control (from the
            setup's minimum control duration up to ``reachable_steps``), not only at its end: the
            same propagations, and a reachable set that spans the distances from its node up to
            the full duration, so a sample between a node and its end points is not rejected
            (see "Reachable sets along the path" in the module docstring). False: the thesis's
            end points only.
        extrapolate_sets: With ``path_points``: where the system's motion under a constant control
            is measured to be quadratic in time (each of the first reachable sets, propagated step by
            step, equals its extrapolation from the first two steps to rounding: a double integrator,
            a kinematic point or joint-velocity arm), later sets propagate each control two steps
            and extrapolate the rest, and a chosen extrapolated point is propagated only when it
            becomes a node (see "Extrapolated reachable sets" in the module docstring). On any other
            system the check fails on the first set and nothing changes. On the development double
            integrators 0.51 -> 0.27 of ``control::RRT``'s median propagations, CPU time 0.64 -> 0.58 of
            RRT's. False: every set propagated.
        lazy_validity: With ``extrapolate_sets`` (once the sets are extrapolated): an extrapolated set's
            states enter the nearest-neighbour index unchecked, and a state is checked for validity
            (with the states before it on its control's path) only when a sample chooses it or it lies in
            the goal; an invalid one is dropped with its control's later points and the sample decided
            again, so every decision and every tree is the one of checking each state when its set is
            built (see "Lazy validity" in the module docstring). Fewer validity checks, more index
            entries and searches: on the development double integrators (``benchmarks/rg_variants.py``,
            members 0-9, seeds 11-16) 1.97 checks per propagation instead of 3.16, the same trees, and 1.53
            times the CPU time, so it is off. False (the default): every state of a set checked when the
            set is built.
        lazy_reachable: Build a node's reachable set only when a sample first has the node as its
            nearest entry (the sample is then decided against the new points), instead of when the
            node is added. False (the default): see "Lazy reachable sets" in the module docstring.
        goal_refill: Random controls a node gets when a goal sample would be rejected by it
            (their reachable points are added to the node's set and the sample is decided again;
            once per goal sample; any sample's nearest node gets them in a tree with no unused valid
            reachable point). 0: goal samples are rejected like any other (the thesis's rule; the default
            before), and a tree without points stops. See "Goal samples" in the module docstring.
        batch_size: Samples drawn and tested per vectorised batch (the decisions do not depend
            on it; only the random stream's chunking does).
        record_samples: Keep every sample and its fate in :attr:`RGRRT.samples` (for tests and
            replays; costs memory).
        seed: Seed of the planner's random generator (None: from OMPL's seed).
    """

    goal_bias: float = 0.05
    grid_points: int = 0
    sampled_controls: int = 0
    extremes: bool = True
    corners: int = 0
    reachable_steps: int | None = None
    reachable_spread: float = 0.25
    max_extension_steps: int | None = None
    metric_weights: tuple[float, ...] | None = None
    normalize_metric: bool = False
    goal_check_reachable: bool = True
    path_points: bool = True
    extrapolate_sets: bool = True
    lazy_validity: bool = False
    lazy_reachable: bool = False
    goal_refill: int = 1
    batch_size: int = 64
    record_samples: bool = False
    seed: int | None = None

    def __post_init__(self) -> None:
        if not (isinstance(self.goal_bias, int | float) and not isinstance(self.goal_bias, bool)) or not (
            0.0 <= self.goal_bias <= 1.0
        ):
            raise InvalidValueError("goal_bias", self.goal_bias, "a probability in [0, 1]")
        # corners: up to the fixed-set cap (the automatic choice above m = 12 draws 4096 per node)
        for key, top in (
            ("grid_points", 1000),
            ("sampled_controls", 1000),
            ("goal_refill", 1000),
            ("corners", MAX_FIXED_CONTROLS),
        ):
            value = getattr(self, key)
            if not (isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= top):
                raise InvalidValueError(key, value, f"an integer in [0, {top}]")
        if not isinstance(self.normalize_metric, bool):
            raise InvalidValueError("normalize_metric", self.normalize_metric, "True or False")
        if not isinstance(self.path_points, bool):
            raise InvalidValueError("path_points", self.path_points, "True or False")
        if not isinstance(self.extrapolate_sets, bool):
            raise InvalidValueError("extrapolate_sets", self.extrapolate_sets, "True or False")
        if not isinstance(self.lazy_validity, bool):
            raise InvalidValueError("lazy_validity", self.lazy_validity, "True or False")
        if not isinstance(self.lazy_reachable, bool):
            raise InvalidValueError("lazy_reachable", self.lazy_reachable, "True or False")
        if not isinstance(self.extremes, bool):
            raise InvalidValueError("extremes", self.extremes, "True or False")
        if not isinstance(self.goal_check_reachable, bool):
            raise InvalidValueError("goal_check_reachable", self.goal_check_reachable, "True or False")
        if not isinstance(self.record_samples, bool):
            raise InvalidValueError("record_samples", self.record_samples, "True or False")
        if self.reachable_steps is not None and not (
            isinstance(self.reachable_steps, int)
            and not isinstance(self.reachable_steps, bool)
            and self.reachable_steps >= 1
        ):
            raise InvalidValueError("reachable_steps", self.reachable_steps, "an integer >= 1 or None")
        if not (
            isinstance(self.reachable_spread, int | float)
            and not isinstance(self.reachable_spread, bool)
            and math.isfinite(self.reachable_spread)
            and 0.0 <= self.reachable_spread <= 10.0
        ):
            raise InvalidValueError("reachable_spread", self.reachable_spread, "a number in [0, 10] (0: off)")
        if self.max_extension_steps is not None and not (
            isinstance(self.max_extension_steps, int)
            and not isinstance(self.max_extension_steps, bool)
            and self.max_extension_steps >= 1
        ):
            raise InvalidValueError("max_extension_steps", self.max_extension_steps, "an integer >= 1 or None")
        if self.metric_weights is not None:
            w = tuple(float(v) for v in self.metric_weights)
            if not w or any(not (math.isfinite(v) and v >= 0) for v in w) or not any(v > 0 for v in w):
                raise InvalidValueError(
                    "metric_weights", self.metric_weights, "finite non-negative weights, not all zero"
                )
            object.__setattr__(self, "metric_weights", w)
        if not (
            isinstance(self.batch_size, int) and not isinstance(self.batch_size, bool) and 1 <= self.batch_size <= 4096
        ):
            raise InvalidValueError("batch_size", self.batch_size, "an integer in [1, 4096]")
        if self.seed is not None and not (
            isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0
        ):
            raise InvalidValueError("seed", self.seed, "a non-negative integer or None")


class RGRRT(TreePlanner):
    """RG-RRT (Shkolnik, Walter & Tedrake, ICRA 2009): reachability-guided RRT.

    See the module docstring for the algorithm.

    Args:
        si: The ``oc.SpaceInformation`` (a ``RealVectorControlSpace`` with bounds; the
            propagation step set; a state space of SO2 / RealVector parts).
        options: :class:`RGRRTOptions`.
        dynamics: Optional batch dynamics computing exactly the setup's propagator (one
            propagation step = ``dynamics.propagate(x, u, step)``).
        validity: Optional ``x -> bool`` computing exactly the setup's validity checker.
        name: The planner's name.

    Attributes:
        timing: Seconds spent per category in the ``solve`` calls since the last ``clear``.
        duration_probe: With ``reachable_steps = None`` and ``reachable_spread``, the setup's
            measurement of the reachable sets' duration: ``{"steps": K, "one-step separation": s_1, "pair distance": D}`` (see
            :func:`~ompl_taskspace.planners.reachability.spread_duration`); None without it.
        samples: With ``record_samples``: one record per sample, ``(sample, reachable id or -1,
            nodes, entries)``: the sample, the reachable point it extended (-1: rejected), and
            the index sizes when it was tested.
    """

    solution_edges = "motions"
    counters = PLANNER_COUNTERS
    #: stop an extension without propagating when the next state is a stored path point no nearer
    #: to the sample (see :meth:`_extend`; False only to compare, in tests)
    _known_stops = True
    #: give a new node the step of its control an extension propagated past it and did not keep (see
    #: :meth:`_reuse_path`; False only to compare, in tests)
    _reuse_ahead = True

    def __init__(
        self,
        si: Any,
        options: RGRRTOptions | None = None,
        *,
        dynamics: Any | None = None,
        validity: Callable[[FloatArray], bool] | None = None,
        name: str = "RGRRT",
    ) -> None:
        options = RGRRTOptions() if options is None else options
        if not isinstance(options, RGRRTOptions):
            raise PlannerError(f"options must be an RGRRTOptions, not {type(options).__name__}")
        super().__init__(si, name, options, dynamics, validity)
        self._make_streams()
        self.timing: dict[str, float] = dict.fromkeys(TIMING_KEYS, 0.0)
        self.duration_probe: dict[str, Any] | None = None
        self.samples: list[tuple[FloatArray, int, int, int]] = []
        self._ptc: Any = None  # the termination condition of the solve under way
        self._reset_counters()

    # ----------------------------------------------------------------- lifecycle
    def set_seed(self, seed: int) -> None:
        super().set_seed(seed)
        self._make_streams()

    def _make_streams(self) -> None:
        """Independent random streams (from the seed) for samples, goal samples and controls.

        Samples take ``dim + 1`` uniform numbers each from their own stream, so the samples (and
        hence the tree) do not depend on ``batch_size``, nor on how many goal samples or random
        reachable-set controls were drawn in between.
        """
        samples, goal, controls = np.random.SeedSequence(self.seed).spawn(3)
        self.rng = np.random.default_rng(samples)
        self.goal_rng = np.random.default_rng(goal)
        self.control_rng = np.random.default_rng(controls)

    def _setup(self) -> None:
        sysm = self.system
        assert sysm is not None
        opts = self.options
        weights = None
        if opts.metric_weights is not None:
            if len(opts.metric_weights) != sysm.dim:
                raise PlannerError(
                    f"metric_weights has {len(opts.metric_weights)} values; the state has {sysm.dim} coordinates"
                )
            weights = np.asarray(opts.metric_weights)
        self.low, self.high, _ = space_bounds(sysm.space)
        if opts.normalize_metric:
            span = self.high - self.low
            scale = np.where(span > 0, 1.0 / np.where(span > 0, span, 1.0), 1.0)
            weights = scale if weights is None else weights * scale
        self.metric = StateMetric(sysm.space, weights)
        if not self.metric.exact:
            log.warning(
                "%s: the state space's distance (%s) is not the norm of its parts; nearest neighbours and the "
                "reachability rule use the norm of the space it extends (SE2StateSpace's for a car), and the goal "
                "is judged by OMPL's distance",
                self.getName(),
                self.metric.inexact,
            )
        self.controls = ControlSet(
            sysm.control_low, sysm.control_high, opts.grid_points, opts.sampled_controls, opts.extremes, opts.corners
        )
        if np.all(sysm.control_low == sysm.control_high):
            log.warning(
                "%s: the control space's bounds admit one control only (low == high = %s in every coordinate): "
                "were they set (RealVectorControlSpace.setBounds)?",
                self.getName(),
                sysm.control_low.tolist(),
            )
        if self.controls.auto_corners:
            log.info(
                "%s: the %d-D control box has 2^%d corners: each node's reachable set takes %d of them at random "
                "(corners; set it, or extremes = false with sampled_controls, to choose)",
                self.getName(),
                len(sysm.control_low),
                len(sysm.control_low),
                self.controls.corners,
            )
        # the fixed node controls (drawn as this very array when there are no random ones): row of each
        self._fixed_controls = self.controls.fixed
        self._fixed_rows: dict[tuple[float, ...], int] = {}
        for r, row in enumerate(self._fixed_controls.tolist()):
            self._fixed_rows.setdefault(tuple(row), r)
        self.duration_probe = None
        if opts.reachable_steps is None and opts.reachable_spread > 0:  # once per setup: the system's alone
            shortest = min(max(DEFAULT_REACHABLE_STEPS, sysm.min_steps), sysm.max_steps)
            K, first, extent = spread_duration(
                sysm, EmbeddedMetric(self.metric), self.controls, self.low, self.high, opts.reachable_spread, shortest
            )
            self.duration_probe = {"steps": K, "one-step separation": first, "pair distance": extent}
        self._reset_tree()

    def _durations(self) -> None:
        """The reachable sets' duration and the longest extension [propagation steps].

        Within the setup's control durations, so every stored edge is one control of min..max
        steps. With ``reachable_steps = None`` and ``reachable_spread`` the duration measured on the
        system at setup (:attr:`duration_probe`,
        :func:`~ompl_taskspace.planners.reachability.spread_duration`; its propagations count among
        the first tree's after the setup, and a tree after ``clear`` reuses it).
        """
        sysm = self.system
        assert sysm is not None
        opts = self.options
        if self.duration_probe is not None:
            K = int(self.duration_probe["steps"])
        else:
            steps = DEFAULT_REACHABLE_STEPS if opts.reachable_steps is None else opts.reachable_steps
            K = min(max(steps, sysm.min_steps), sysm.max_steps)
        self.reach_steps = K
        longest = sysm.max_steps if opts.max_extension_steps is None else opts.max_extension_steps
        self.max_steps = max(self.reach_steps, min(longest, sysm.max_steps))

    def _reset_tree(self) -> None:
        sysm = self.system
        assert sysm is not None
        self._durations()
        self.index = ReachabilityIndex(self.metric, sysm.control_dim)
        self.pending = PendingSamples(self.index)
        self._pending_goal = np.zeros(0, dtype=bool)  # which pending samples are goal samples
        self.tree = Tree(sysm.dim, sysm.control_dim, 1024)
        # path points: reachable id -> its control's slot in the owner's set; node -> its (steps, k) ids
        self._slot: list[int] = []
        self._paths: dict[int, NDArray[np.int64]] = {}
        # node -> (parent, the slot of the parent's control it was grown with, its duration) while its
        # set is not built: that control's later path points are the node's own (see _reuse_path)
        self._origin: dict[int, tuple[int, int, int]] = {}
        # node -> (its control's next state, whether that state is valid, the control): the step an
        # extension propagated past the node and did not keep, the node's first state of that control
        self._next_state: dict[int, tuple[FloatArray, bool, FloatArray]] = {}
        self._layouts: dict[int, tuple[NDArray[np.intp], NDArray[np.int64], NDArray[np.intp]]] = {}
        self._other_rows: dict[tuple[int, int], NDArray[np.intp]] = {}
        # extrapolated sets: None while the first sets are compared with their extrapolation, then on or off
        opts = self.options
        check = opts.extrapolate_sets and opts.path_points and self.reach_steps >= 3
        self._extrapolate: bool | None = None if check else False
        self._checked_sets = 0
        # node -> the states after two steps of each of its controls (a row per slot; NaN: the slot was propagated)
        self._step2: dict[int, FloatArray] = {}
        # lazy_validity: node -> (its set's states (K, slots, n), per slot the steps 1 .. c checked and valid,
        # per slot its first step known invalid (K + 1: none)) while some of its set's states are unchecked
        self._unchecked: dict[int, tuple[FloatArray, NDArray[np.int64], NDArray[np.int64]]] = {}
        self._lazy_checks = opts.lazy_validity
        # reachable id -> known valid (False: unchecked), kept with lazy_validity only
        self._known = GrowingArray((), 4096 if opts.lazy_validity else 1, dtype=np.bool_)
        j = np.arange(3, self.reach_steps + 1, dtype=float)[:, None, None]  # steps 3 .. K
        self._quadratic = (j, 0.5 * j * (j - 1.0))
        self._angle_cols = [slice(int(a), int(a) + 1) for a in np.flatnonzero(self.metric.angle_mask)]
        self.timing = dict.fromkeys(TIMING_KEYS, 0.0)
        self.samples = []
        self._goal_seen: Any = None

    def profile(self) -> dict[str, float]:
        """:attr:`timing` plus ``"other"``: the planner's own time outside the categories [s]."""
        out = dict(self.timing)
        out["other"] = max(0.0, out["total"] - sum(v for k, v in out.items() if k != "total"))
        return out

    # ----------------------------------------------------------------- tree access
    def reachable_points(self, active_only: bool = False) -> tuple[FloatArray, NDArray[np.int64]]:
        """The reachable points ``(k, dim)`` and their owner nodes (copies)."""
        idx = self.index
        states, owner = idx.states.view.copy(), idx.owner.view.copy()
        if active_only:
            keep = idx.nn.active[idx.entry.view]
            return states[keep], owner[keep]
        return states, owner

    def reachable_sets(self) -> FloatArray:
        """Each node's reachable set as an ``(n, k, dim)`` array (for drawing).

        ``k`` is the number of controls per node; points that were not kept (invalid, or equal
        to their node) or were not computed (the last node of a search) are the node itself.
        """
        n, k = self.tree_size, self.controls.size
        out = np.repeat(self.X.view[:, None, :], k, axis=1)
        idx = self.index
        owner = idx.owner.view
        if len(owner):
            # slot of each point within its owner's set, in insertion order
            order = np.argsort(owner, kind="stable")
            sorted_owner = owner[order]
            starts = np.searchsorted(sorted_owner, sorted_owner, side="left")
            slot = np.empty_like(order)
            slot[order] = np.arange(len(order)) - starts
            keep = slot < k
            out[owner[keep], slot[keep]] = idx.states.view[keep]
        return out[:n]

    # ----------------------------------------------------------------- goal
    def _prepare_goal(self, goal: Any) -> None:
        from ompl_taskspace.core.goals import StateRegionGoal

        if not isinstance(goal, ob.GoalRegion):
            raise PlannerError(
                f"{self.getName()}: the goal is a {type(goal).__name__}; RGRRT needs an ompl.base.GoalRegion "
                "(distanceGoal + threshold), e.g. ompl_taskspace.core.goals.StateRegionGoal"
            )
        self._threshold = float(goal.getThreshold())
        scalar = self.goal_distance_fn()
        if isinstance(goal, StateRegionGoal):  # plain-Python distance: a few us instead of a numpy round
            c = goal.center.tolist()
            w = goal.weights.tolist()
            ang = goal.layout.angle_mask.tolist()
            two_pi = 2 * math.pi

            def scalar(x: FloatArray) -> float:
                s = 0.0
                for xi, ci, wi, ai in zip(x.tolist(), c, w, ang, strict=True):
                    d = xi - ci
                    if ai:
                        d = (d + math.pi) % two_pi - math.pi
                    d *= wi
                    s += d * d
                return math.sqrt(s)

        self._goal_scalar = scalar
        self._goal_batch = goal_batch_distance(goal, scalar)
        self._goal_screen = self._screen_for(goal)
        self._goal_sampler: Callable[[], FloatArray] | None = None
        if self.options.goal_bias > 0 and isinstance(goal, ob.GoalSampleableRegion) and goal.maxSampleCount() > 0:
            if isinstance(goal, StateRegionGoal):
                self._goal_sampler = lambda: goal.sample(self.goal_rng)
            else:
                sysm = self.system
                assert sysm is not None
                scratch = sysm.space.allocState()

                def sample_goal() -> FloatArray:
                    goal.sampleGoal(scratch)
                    return sysm.read(scratch)

                self._goal_sampler = sample_goal

    def _screen_for(self, goal: Any) -> Callable[[FloatArray], FloatArray] | None:
        """For a plain ``ob.GoalState``: ``X (k, n) -> (k,)`` its distance in numpy, equal to OMPL's to rounding.

        ``ob.GoalState.distanceGoal(s)`` is ``si.distance(s, goal state)``: OMPL's distance of the
        state space (without the planner's own metric options), computed here on numpy states. :meth:`_goal_hit` uses it only to
        leave out the states that are certainly outside the goal; every distance it keeps is OMPL's.
        None for any other goal (a subclass may define its own distance).
        """
        from ompl_taskspace.core.goals import StateRegionGoal

        sysm = self.system
        assert sysm is not None
        if isinstance(goal, StateRegionGoal) or type(goal) is not ob.GoalState:
            return None
        metric = StateMetric(sysm.space)
        if not metric.exact:  # OMPL's distance of this space is not the parts' norms (a Dubins car): no screen
            return None
        center = sysm.read(goal.getState())
        angles = np.flatnonzero(metric.angle_mask)
        # d(x, c) = sum over the space's parts g of w_g ||x_g - c_g||, an SO2 part's |d| replaced by
        # 2 pi - |d| when it exceeds pi (OMPL's rule, min(|d|, 2 pi - |d|), negative for an angle
        # difference beyond 2 pi), as a few whole-array operations: |x - c|, angles folded, weights,
        # the one-coordinate parts summed as they are, the others' squares summed per part by a 0/1
        # matrix and square-rooted; only the order of the rounding differs from OMPL's
        scale = np.array([p.weight for p in metric.parts for _ in range(p.stop - p.start)])
        weighted = bool(np.any(scale != 1.0))
        singles = [p.start for p in metric.parts if p.stop - p.start == 1]
        multi = [p for p in metric.parts if p.stop - p.start > 1]
        parts = np.zeros((metric.dim, len(multi)))
        for g, p in enumerate(multi):
            parts[p.start : p.stop, g] = 1.0
        runs = [slice(int(a), int(a) + 1) for a in angles]  # one slice per angle (a view, no copy)
        two_pi = 2.0 * math.pi

        def screen(X: FloatArray) -> FloatArray:
            D = np.abs(X - center)
            for r in runs:
                A = D[:, r]
                np.minimum(A, two_pi - A, out=A)
            if weighted:
                D *= scale
            total = D[:, singles].sum(axis=1) if singles else np.zeros(len(D))
            if multi:
                total += np.sqrt((D * D) @ parts).sum(axis=1)
            return total

        return screen

    def _goal_hit(self, states: FloatArray) -> tuple[int, float]:
        """The row of ``states`` nearest to the goal and its goal distance, if it is within the threshold.

        Returns ``(row, distance)`` or ``(-1, inf)``: ties go to the lowest row, as ``argmin`` of
        every row's goal distance would. With a screen (:meth:`_screen_for`), only the rows whose
        numpy distance is within the threshold plus a rounding slack are measured by OMPL's goal,
        and the others are certainly farther than the threshold (so they cannot be the answer):
        on a plain ``ob.GoalState`` a reachable set costs one numpy call instead of one OMPL goal
        call per state.
        """
        t0 = time.perf_counter()
        screen = self._goal_screen
        if screen is None:
            gd = self._goal_batch(states)
            rows = None
        else:
            approx = screen(states)
            slack = 1e-9 * (1.0 + np.abs(approx))  # rounding
            if (approx - slack).min() > self._threshold:  # the usual case: no state near the goal
                self.timing["goal"] += time.perf_counter() - t0
                return -1, math.inf
            rows = np.flatnonzero(approx - slack <= self._threshold)
            gd = np.array([self._goal_scalar(states[r]) for r in rows.tolist()])
        hit, d = -1, math.inf
        if gd.size:
            i = int(gd.argmin())
            if gd[i] <= self._threshold:
                hit, d = (i if rows is None else int(rows[i])), float(gd[i])
        self.timing["goal"] += time.perf_counter() - t0
        return hit, d

    def _goal_distance(self, x: FloatArray) -> float:
        t0 = time.perf_counter()
        d = self._goal_scalar(x)
        self.timing["goal"] += time.perf_counter() - t0
        return d

    # ----------------------------------------------------------------- solve
    def _solve(self, ptc: Any) -> Any:
        self._ptc = ptc  # read between the chunks of a large reachable set (_expand)
        try:
            return self._plan(ptc)
        finally:
            self._ptc = None

    def _plan(self, ptc: Any) -> Any:
        t_start = time.perf_counter()
        sysm = self.system
        assert sysm is not None
        goal = self._start_solve()
        if goal is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        try:
            self._prepare_goal(goal)
        except PlannerError as exc:
            log.error("%s", exc)
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        # a tree grown before this solve is measured again: a new goal (ss.setGoal), or the same goal object changed
        # in place (GoalState.setState, GoalStates.addState, a user's own region), makes its distances stale; then
        # the pending samples are forgotten too
        changed = goal is not self._goal_seen
        self._goal_seen = goal
        if self.tree_size:
            fresh = np.asarray(self._goal_batch(self.X.view), dtype=float)
            if changed or not np.array_equal(fresh, self.goal_dist.view):
                self.goal_dist.view[:] = fresh
                changed = True
        if changed:
            self.pending.fill(np.zeros((0, sysm.dim)))
            self._pending_goal = np.zeros(0, dtype=bool)
        solution = -1
        for x0 in self.new_start_states():
            if not sysm.is_valid(x0):
                log.warning("%s: skipping an invalid start state %s", self.getName(), np.round(x0, 4).tolist())
                continue
            node = self._add_node(x0, -1, None, 0, self._goal_distance(x0))
            if self.goal_dist[node] <= self._threshold:
                found = node
            else:
                found = -1 if self.options.lazy_reachable else self._expand(node)
            solution = found if solution < 0 else solution
        if self.tree_size == 0:
            log.error("%s: there are no valid initial states", self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        log.info("%s: starting planning with %d states already in datastructure", self.getName(), self.tree_size)
        if solution < 0:
            hits = np.flatnonzero(self.goal_dist.view <= self._threshold)
            solution = int(hits[0]) if hits.size else -1
        pending = self.pending
        stats = self.stats
        timing = self.timing
        record = self.options.record_samples
        # with no unused valid reachable point in the tree the rule rejects every sample (the nearest entry of
        # each is a node): then every sample, not only the goal samples, gives its nearest node goal_refill new
        # random controls and is decided again, a random extension as control::RRT makes, until a node has
        # points again (a tree boxed in by walls stalled for a whole run without it)
        told = False
        while solution < 0 and not ptc():
            exhausted = self.index.active_reachable == 0 and self.index.unexpanded == 0
            if exhausted and not told:
                told = True
                if self.options.goal_refill == 0:
                    log.warning(
                        "%s: no tree node has an unused valid reachable point (every reachable-set control "
                        "leaves the valid states, or all were used), so every sample would be rejected; "
                        "stopping. Try shorter reachable_steps or more controls (grid_points, sampled_controls), "
                        "or goal_refill >= 1",
                        self.getName(),
                    )
                    break
                log.info(
                    "%s: no tree node has an unused valid reachable point; every sample gives its nearest node "
                    "new random controls (goal_refill) until one has. Shorter reachable_steps or more controls "
                    "(grid_points, sampled_controls) may help",
                    self.getName(),
                )
            if len(pending) == 0:
                batch, goal_picks = self._draw(self.options.batch_size)
                t0 = time.perf_counter()
                self._pending_goal = goal_picks  # which pending samples are goal samples (the refill counters)
                if self.options.goal_refill == 0:
                    pending.fill(batch, None)
                else:
                    pending.fill(batch, np.ones_like(goal_picks) if exhausted else goal_picks)
                timing["nearest neighbour"] += time.perf_counter() - t0
            if self._unchecked:
                self._confirm_pending()
            start = pending.pos
            j, reach, lazy = pending.next_decision()
            rejected = pending.rejected_last
            # lazy_validity: a chosen point not checked yet is checked now; an invalid one goes (with its
            # control's later points) and the sample is decided again against the index without it
            dropped = reach >= 0 and bool(self._unchecked) and not self._confirm(reach)
            if dropped:
                pending.revisit(j)
                j = reach = -1
            stats["rejected samples"] += rejected
            stats["iterations"] += rejected + (1 if reach >= 0 else 0)
            if record:
                n_nodes, n_entries = self.index.n_nodes, len(self.index)
                for i in range(start, start + rejected):
                    self.samples.append((pending.samples[i].copy(), -1, n_nodes, n_entries))
                if reach >= 0:
                    self.samples.append((pending.samples[j].copy(), reach, n_nodes, n_entries))
            if dropped:
                t0 = time.perf_counter()
                pending.sync()
                timing["nearest neighbour"] += time.perf_counter() - t0
                continue
            if j < 0:
                continue
            if lazy >= 0 and not self.index.expanded[lazy]:
                # the sample's nearest entry is a node without its set: build it, decide again
                solution = self._expand(lazy)
            elif lazy >= 0:
                # a goal sample the node would reject (any sample, in a tree without points): new random
                # controls for the node, decide again
                pending.retry[j] = False
                stats["goal refills" if self._pending_goal[j] else "exhausted refills"] += 1
                U = self.control_rng.uniform(
                    sysm.control_low, sysm.control_high, size=(self.options.goal_refill, sysm.control_dim)
                )
                solution = self._expand(lazy, U)
            else:
                solution = self._extend(reach, pending.samples[j])
            t0 = time.perf_counter()
            pending.sync()
            timing["nearest neighbour"] += time.perf_counter() - t0
        status = self._finish(solution)
        timing["total"] += time.perf_counter() - t_start
        self._sync_counters()
        log.info(
            "%s: created %d states (%d iterations, %d rejected samples)",
            self.getName(),
            self.tree_size,
            stats["iterations"],
            stats["rejected samples"],
        )
        return status

    def _draw(self, count: int) -> tuple[FloatArray, NDArray[np.bool_]]:
        """``count`` samples: uniform in the state bounds, goal samples with probability goal_bias;
        and the mask of the goal samples."""
        n = len(self.low)
        R = self.rng.random((count, n + 1))  # row i: sample i's coordinates and its goal-bias coin
        S = self.low + R[:, :n] * (self.high - self.low)
        mask = np.zeros(count, dtype=bool)
        if self._goal_sampler is not None:
            picks = np.flatnonzero(R[:, n] < self.options.goal_bias)
            for i in picks:
                S[i] = self._goal_sampler()
            mask[picks] = True
            self.stats["goal samples"] += int(picks.size)
        return S, mask

    def _sync_counters(self) -> None:
        sysm = self.system
        assert sysm is not None
        self.stats["propagations"] = sysm.propagations
        self.stats["collision checks"] = sysm.validity_checks
        self.stats["nearest-neighbour queries"] = self.index.nn.queries
        self.stats["reachable points"] = self.index.n_reachable

    # ----------------------------------------------------------------- growth
    def _add_node(self, x: FloatArray, parent: int, u: FloatArray | None, k: int, d: float) -> int:
        """Add a node to the tree and to the nearest-neighbour index (its reachable set comes later:
        at once, or with ``lazy_reachable`` when a sample first has the node as its nearest entry)."""
        self._grow(x, parent, u, k, d)
        return self.index.add_node(x, expanded=False)

    def _expand(self, node: int, U: FloatArray | None = None) -> int:
        """Compute node ``node``'s reachable set (or, with controls ``U``, add their points to it);
        return a goal node made from it, or -1.

        A set of more than :data:`SET_CHUNK` controls is built :data:`SET_CHUNK` controls at a time, in
        their order, the termination condition read between two chunks: a 13-D control box's 4096 corners
        are seconds of propagation through a Python propagator, and ``solve`` returns near its time limit.
        A set cut short keeps the points made (the node is not expanded again). Each chunk's points are
        added as a goal refill's are, so a large set's points are stored chunk by chunk and a goal hit is
        the nearest of its chunk; sets of at most :data:`SET_CHUNK` controls are built in one go, as before.
        A set that has propagated for more than :data:`SET_READ_AFTER` seconds also reads the condition
        before each of its propagation steps (a few controls of 200 steps through a slow propagator are
        seconds); a chunk it stops adds no points, and a node left without any is marked unexpanded again,
        so a later sample that meets it builds its set.
        """
        own = U is None
        if own:
            self.index.mark_expanded(node)
            self.stats["expanded nodes"] += 1
            U = self.controls.draw(self.control_rng)
        ptc = self._ptc
        sysm = self.system
        assert sysm is not None
        outer = sysm.interrupt
        if ptc is not None and outer is None:
            began = time.perf_counter()
            sysm.interrupt = lambda: time.perf_counter() - began > SET_READ_AFTER and bool(ptc())
        lo = 0
        try:
            for lo in range(0, len(U), SET_CHUNK):
                if lo and ptc is not None and ptc():
                    self._log_cut(node, lo, len(U))
                    break
                found = self._expand_controls(node, U[lo : lo + SET_CHUNK])
                if found >= 0:
                    return found
        except PropagationInterrupted:
            self._log_cut(node, lo, len(U))
            # no point of the node stored yet (with path points the table is written as they are added; without,
            # a set is only interrupted while it propagates, before its points are added)
            if own and lo == 0 and node not in self._paths:
                self.index.mark_unexpanded(node)
        finally:
            sysm.interrupt = outer
        return -1

    def _log_cut(self, node: int, done: int, size: int) -> None:
        log.info(
            "%s: node %d's reachable set cut by the termination condition after %d of its %d controls",
            self.getName(),
            node,
            done,
            size,
        )

    def _expand_controls(self, node: int, U: FloatArray) -> int:
        """Add the points of controls ``U`` to node ``node``'s reachable set; return a goal node made
        from them, or -1 (:meth:`_expand`)."""
        sysm = self.system
        assert sysm is not None
        x = self.tree.X.view[node]
        K = self.reach_steps
        n_u = len(U)
        old = self._paths.get(node)
        offset = 0 if old is None else old.shape[1]
        origin = self._origin.pop(node, None) if offset == 0 else None
        ahead = self._next_state.pop(node, None) if offset == 0 else None
        predicted = self._extrapolate is True
        lazy = predicted and self._lazy_checks
        p0, c0 = sysm.propagations, sysm.validity_checks
        if predicted:
            seq, ok = self._extrapolated_path(x, U, K, ahead, check=not lazy)
            if lazy:
                ok = self._check_outside(seq, ok)
        elif self.options.path_points:
            seq, ok = self._reuse_path(x, U, K, origin, ahead)
            if self._extrapolate is None:
                self._check_extrapolation(x, seq, ok)
        if self.options.path_points:
            self.stats["set propagations"] += sysm.propagations - p0
            self.stats["set checks"] += sysm.validity_checks - c0
            # the layout's points (path_layout) that are valid and differ from the node, gathered in one go
            # from the (steps, controls) rows: a point equal to its own node reaches nothing (and would tie
            # with it), so it is dropped
            flat, steps, slot = self._path_layout(n_u)
            S = seq.reshape(-1, sysm.dim)
            keep = (ok.reshape(-1) & (S != x).any(axis=1))[flat]
            if keep.all():
                states = S[flat]
            else:
                sel = np.flatnonzero(keep)
                if sel.size == 0:
                    return -1
                states, steps, slot = S[flat[sel]], steps[sel], slot[sel]
            controls = U[slot]
            if offset:
                slot = slot + offset
        else:
            states, valid = propagate_reachable(sysm, x, U, K, self.timing)
            steps = np.full(n_u, K, dtype=np.int64)
            slot = np.arange(offset, offset + n_u)
            controls = U
            self.stats["set propagations"] += sysm.propagations - p0
            self.stats["set checks"] += sysm.validity_checks - c0
            # a point equal to its own node reaches nothing (and would tie with it): drop it
            keep = valid & (states != x).any(axis=1)
            if not keep.all():
                if not keep.any():
                    return -1
                states, controls, steps, slot = states[keep], controls[keep], steps[keep], slot[keep]
        hit, hit_d = self._goal_hit(states) if self.options.goal_check_reachable else (-1, math.inf)
        ids = self.index.add_reachable(node, states, controls, steps)
        self._slot.extend(slot.tolist())
        if self._lazy_checks:
            self._known.extend(np.full(len(ids), not lazy))
        if self.options.path_points:
            table = np.full((K + 1, offset + n_u), -1, dtype=np.int64)
            if old is not None:
                table[:, :offset] = old
            table[steps, slot] = ids
            self._paths[node] = table
            if predicted or node in self._step2:  # the real states after two steps, a row per slot
                rows2 = seq[1] if predicted else np.full((n_u, sysm.dim), np.nan)
                before = self._step2.get(node)
                if before is None and offset:
                    before = np.full((offset, sysm.dim), np.nan)
                self._step2[node] = rows2.copy() if before is None or not len(before) else np.vstack((before, rows2))
            if lazy or node in self._unchecked:
                self._record_unchecked(node, offset, (seq, ok) if lazy else None, U, ahead)
            if hit >= 0 and node in self._unchecked:
                hit, hit_d = self._valid_goal_hit(states, ids, hit, hit_d)
        if hit >= 0:
            self.stats["chosen points"] += 1
            self._use(int(ids[hit]))
            u, k = controls[hit], int(steps[hit])
            row2 = self._step2_row(node, int(slot[hit])) if k > 2 else None
            if row2 is None:
                return self._add_node(states[hit], node, u, k, hit_d)
            # an extrapolated point in the goal: propagate to it; a node only if the real state is there too
            y, k_real, stop = self._realize(states[hit], row2, u, k)
            if k_real < sysm.min_steps:  # the real motion left the valid states before the shortest control
                self.stats["short realizations"] += 1
                return -1
            gd = self._goal_distance(y)
            child = self._add_node(y, node, u, k_real, gd)
            if gd <= self._threshold:
                return child
            if stop is not None and self._reuse_ahead:
                self._next_state[child] = (stop, False, u)
            return -1 if self.options.lazy_reachable else self._expand(child)
        return -1

    def _wrap(self, D: FloatArray) -> FloatArray:
        """``D`` with its angle coordinates wrapped into ``[-pi, pi)`` (in place; returned)."""
        for a in self._angle_cols:
            D[..., a] = np.remainder(D[..., a] + math.pi, 2 * math.pi) - math.pi
        return D

    def _extrapolate_from(self, x: FloatArray, first: FloatArray, second: FloatArray) -> FloatArray:
        """The states after steps ``3 .. K`` of each control, extrapolated from its first two ``(K - 2, k, n)``.

        With ``d1 = x_1 - x`` and ``d2 = x_2 - x_1`` (angle differences wrapped), the quadratic through
        the three states, ``x_j = x + j d1 + j (j - 1) / 2 (d2 - d1)``: exact when the motion under a
        constant control is a polynomial of degree two or less in time (``p_j = p + v j t + a (j t)^2 / 2``
        on a double integrator, ``q_j = q + j u t`` on a kinematic system), to rounding.
        """
        d1 = self._wrap(first - x)
        dd = self._wrap(second - first) - d1
        j, c = self._quadratic
        return self._wrap(x + j * d1 + c * dd)

    def _check_extrapolation(self, x: FloatArray, seq: FloatArray, ok: NDArray[np.bool_]) -> None:
        """Compare a set propagated step by step with its extrapolation from the first two steps.

        Every valid state after step 2 must equal its extrapolation to :data:`EXTRAPOLATION_TOLERANCE`
        (relative, per coordinate, angles the short way round); one that does not turns extrapolation
        off for this tree (a pendulum, a car, an acrobot: their first set already); after
        :data:`EXTRAPOLATION_CHECKS` sets that each compared at least one state and all agreed, it is on.
        """
        cols = np.flatnonzero(ok[2])  # the controls with a valid third state (and so valid first two)
        if cols.size == 0:
            return
        exact = seq[2:, cols]
        pred = self._extrapolate_from(x, seq[0, cols], seq[1, cols])
        mask = ok[2:, cols]
        err = np.abs(self._wrap(pred[mask] - exact[mask]))
        if not np.all(err <= EXTRAPOLATION_TOLERANCE * (1.0 + np.abs(exact[mask]))):
            self._extrapolate = False
            return
        self._checked_sets += 1
        if self._checked_sets >= EXTRAPOLATION_CHECKS:
            self._extrapolate = True

    def _extrapolated_path(
        self,
        x: FloatArray,
        U: FloatArray,
        K: int,
        ahead: tuple[FloatArray, bool, FloatArray] | None,
        check: bool = True,
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """:meth:`_reuse_path`'s ``(states (K, k, n), valid (K, k))`` with steps ``3 .. K`` extrapolated.

        Each control is propagated two steps (the first of the one in ``ahead``, the step an extension
        propagated past the node, taken over), the later states extrapolated (:meth:`_extrapolate_from`),
        and every state checked in *one* validity batch, a control's path valid up to its first invalid
        state: two propagations per control instead of ``K``, and one validity call per set instead of
        one per step (a few states past a path's first invalid one are checked for nothing). With
        ``check`` False (``lazy_validity``) nothing is checked: ``valid`` is then True but where a state
        is known invalid (the rows of an invalid ahead state).
        """
        sysm = self.system
        assert sysm is not None
        n_u, dim = len(U), sysm.dim
        i = -1
        if ahead is not None:
            y, y_ok, u_ahead = ahead
            i = self._row_of(U, u_ahead)
        seq = np.empty((K, n_u, dim))
        clock = time.perf_counter
        t0 = clock()
        stats = self.stats
        if i < 0:  # the usual case: every control two steps from the node, its states checked in step order
            seq[0] = sysm.propagate_batch(x, U)
            seq[1] = sysm.propagate_batch(seq[0], U)
            seq[2:] = self._extrapolate_from(x, seq[0], seq[1])
            stats["extrapolated points"] += (K - 2) * n_u
            t1 = clock()
            if check:
                v = np.asarray(sysm.is_valid_batch(seq.reshape(-1, dim)), dtype=bool)
                ok = np.logical_and.accumulate(v.reshape(K, n_u), axis=0)
            else:
                ok = np.ones((K, n_u), dtype=bool)
        else:  # row i's first state is the ahead state: the others propagated, row i from it when it is valid
            others = self._others(n_u, i)
            if n_u > 1:
                seq[0, others] = sysm.propagate_batch(x, U[others])
            seq[0, i] = y
            stats["reused path states"] += 1
            rows: Any = slice(None) if y_ok else others  # the controls propagated a second step
            n_rows = n_u if y_ok else n_u - 1
            if not y_ok:
                seq[1:, i] = np.nan  # not propagated (see _step2_row)
            if n_rows:
                seq[1, rows] = sysm.propagate_batch(seq[0, rows], U[rows])
                seq[2:, rows] = self._extrapolate_from(x, seq[0, rows], seq[1, rows])
                stats["extrapolated points"] += (K - 2) * n_rows
            t1 = clock()
            ok = np.zeros((K, n_u), dtype=bool)
            if not check:
                ok[:] = True
                ok[:, i] = y_ok
            elif n_rows:
                # the ahead state's validity is known: the others' first states, then steps 2 .. K of the rows
                flat = np.concatenate((seq[0, others], seq[1:, rows].reshape(-1, dim)))
                v = np.asarray(sysm.is_valid_batch(flat), dtype=bool)
                valid = np.zeros((K, n_u), dtype=bool)
                valid[0, i] = y_ok
                valid[0, others] = v[: n_u - 1]
                valid[1:, rows] = v[n_u - 1 :].reshape(K - 1, n_rows)
                ok = np.logical_and.accumulate(valid, axis=0)
        self.timing["propagation"] += t1 - t0
        self.timing["validity"] += clock() - t1
        return seq, ok

    def _record_unchecked(
        self,
        node: int,
        offset: int,
        lazy: tuple[FloatArray, NDArray[np.bool_]] | None,
        U: FloatArray,
        ahead: tuple[FloatArray, bool, FloatArray] | None,
    ) -> None:
        """Keep the states of node ``node``'s new slots ``offset ..`` for :meth:`_confirm` (``lazy_validity``).

        ``lazy``: the new slots' ``(K, controls, n)`` states and ``(K, controls)`` mask of the states not
        known invalid (:meth:`_check_outside`; an ahead state's validity is known: a valid one is step 1
        known valid); None: the new slots were checked when they were built (steps ``1 .. K`` known).
        """
        sysm = self.system
        assert sysm is not None
        K, n_u = self.reach_steps, len(U)
        checked = np.zeros(n_u, dtype=np.int64)
        if lazy is None:
            seq = np.full((K, n_u, sysm.dim), np.nan)
            checked[:] = K
            bad = np.full(n_u, K + 1, dtype=np.int64)
        else:
            seq, ok = lazy
            # the first step known invalid (K + 1: none)
            bad = np.where(ok.all(axis=0), K + 1, ok.argmin(axis=0) + 1).astype(np.int64)
            if ahead is not None and offset == 0 and ahead[1]:
                i = self._row_of(U, ahead[2])
                if i >= 0:
                    checked[i] = 1
        before = self._unchecked.get(node)
        if before is None and offset:  # the node's earlier slots were checked when they were built
            before = (
                np.full((K, offset, sysm.dim), np.nan),
                np.full(offset, K, dtype=np.int64),
                np.full(offset, K + 1),
            )
        if before is not None:
            seq = np.concatenate((before[0], seq), axis=1)
            checked = np.concatenate((before[1], checked))
            bad = np.concatenate((before[2], bad))
        self._unchecked[node] = (seq, checked, bad)

    def _check_outside(self, seq: FloatArray, ok: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """``lazy_validity``: check the states of an unchecked set that lie outside the state bounds, now.

        A set's states beyond the state space's bounds are checked when the set is built (in the
        package's checkers a bounds test, no collision call; on a user's checker a check as any other),
        and a control's path ends at its first invalid one (``ok`` False from there), so those points
        never enter the index; the states inside the bounds stay unchecked until a sample chooses them.
        Returns ``ok`` updated.
        """
        S = seq.reshape(-1, seq.shape[-1])
        outside = ((S < self.low) | (S > self.high)).any(axis=1) & ok.reshape(-1)
        if not outside.any():
            return ok
        sysm = self.system
        assert sysm is not None
        t0 = time.perf_counter()
        invalid = np.zeros(len(S), dtype=bool)
        invalid[outside] = ~np.asarray(sysm.is_valid_batch(S[outside]), dtype=bool)
        self.timing["validity"] += time.perf_counter() - t0
        return ok & ~np.logical_or.accumulate(invalid.reshape(ok.shape), axis=0)

    def _confirm(self, reach: int) -> bool:
        """Whether reachable point ``reach`` is valid (:meth:`_confirm_many` when it is not known yet)."""
        if not self._known.view[reach]:
            self._confirm_many(np.array([reach], dtype=np.int64))
        return bool(self._known.view[reach])

    def _confirm_many(self, reach: NDArray[np.int64]) -> bool:
        """Check reachable points ``reach`` whose validity is not known, in one validity batch; True if one was invalid.

        ``lazy_validity``: a point at step ``k`` of its control is valid when the control's states after
        steps ``1 .. k`` all are (the rule of a set checked when it is built: a path ends at its first
        invalid state). Per control, the states not checked yet up to the latest of its points asked
        (``c + 1 .. k`` after the ``c`` known valid) are checked; the points up to the last valid state
        are known valid from then on, and when a state is invalid (step ``f``) the control's points at
        steps ``f ..`` are deactivated: they were never valid points of the set.
        """
        idx = self.index
        known = self._known.view
        reach = reach[~known[reach]]
        if not reach.size:
            return False
        wanted: dict[tuple[int, int], int] = {}  # (owner, slot) -> the latest step asked
        slots = self._slot
        dropped = False
        for r, o, k in zip(reach.tolist(), idx.owner.view[reach].tolist(), idx.steps.view[reach].tolist(), strict=True):
            slot = slots[r]
            _, checked, bad = self._unchecked[o]
            if k <= checked[slot]:  # its path is known valid up to it (an ahead state)
                known[r] = True
            elif k >= bad[slot]:  # its path is known to end before it
                idx.use(r)
                dropped = True
            elif wanted.get((o, slot), 0) < k:
                wanted[(o, slot)] = k
        if not wanted:
            return dropped
        parts, jobs = [], []
        for (o, slot), k in wanted.items():
            seq, checked, _ = self._unchecked[o]
            c = int(checked[slot])
            parts.append(seq[c:k, slot])
            jobs.append((o, slot, c, k))
        sysm = self.system
        assert sysm is not None
        t0 = time.perf_counter()
        v = np.asarray(sysm.is_valid_batch(parts[0] if len(parts) == 1 else np.concatenate(parts)), dtype=bool)
        self.timing["validity"] += time.perf_counter() - t0
        self.stats["point checks"] += len(v)
        at = 0
        for o, slot, c, k in jobs:
            good = int(np.count_nonzero(np.logical_and.accumulate(v[at : at + k - c])))
            at += k - c
            _, checked, bad = self._unchecked[o]
            checked[slot] = c + good
            column = self._paths[o][:, slot]
            ok = column[c + 1 : c + good + 1]
            known[ok[ok >= 0]] = True
            if good < k - c:  # the control's path leaves the valid states at step f
                f = c + good + 1
                bad[slot] = f
                gone = column[f:]
                idx.use_many(gone[gone >= 0])
                self.stats["invalid chosen points"] += 1
                dropped = True
        return dropped

    def _confirm_pending(self) -> None:
        """Check the pending samples' nearest entries that are unchecked points (``lazy_validity``), together.

        Before a decision every pending sample's nearest entry is a node or a valid point: an invalid
        one is deactivated (:meth:`_confirm_many`), the samples that had it are searched again in one go
        (:meth:`PendingSamples.sync`), and their new nearest entries are checked in turn. Checking
        points that a later decision may not use changes no decision (it only removes entries that are
        no valid points); it spares a search of the index per invalid point.
        """
        pending = self.pending
        idx = self.index
        known = self._known.view
        while len(pending):
            best = pending.best[pending.pos :]
            if best.size and best.min() < 0:
                best = best[best >= 0]
            points = idx.ref.view[best[idx.kind.view[best] == ReachabilityIndex.REACHABLE]]
            points = points[~known[points]]
            if not points.size or not self._confirm_many(np.unique(points)):
                return
            t0 = time.perf_counter()
            pending.sync()
            self.timing["nearest neighbour"] += time.perf_counter() - t0

    def _valid_goal_hit(self, states: FloatArray, ids: NDArray[np.int64], hit: int, d: float) -> tuple[int, float]:
        """:meth:`_goal_hit`'s answer among a new set's valid points (``lazy_validity``): the hit confirmed
        (:meth:`_confirm`), or, when it is invalid, the goal's nearest of the points still active, again."""
        idx = self.index
        while hit >= 0 and not self._confirm(int(ids[hit])):
            live = np.flatnonzero(idx.nn.active[idx.entry.view[ids]])
            if live.size == 0:
                return -1, math.inf
            h, d = self._goal_hit(states[live])
            hit = int(live[h]) if h >= 0 else -1
        return hit, d

    def _step2_row(self, node: int, slot: int) -> FloatArray | None:
        """The real state after two steps of ``node``'s control ``slot`` when its later points were extrapolated."""
        rows = self._step2.get(node)
        if rows is None or slot >= len(rows) or math.isnan(rows[slot, 0]):
            return None
        return rows[slot]

    def _realize(
        self, point: FloatArray, second: FloatArray, u: FloatArray, k: int
    ) -> tuple[FloatArray, int, FloatArray | None]:
        """Propagate to the extrapolated reachable point ``point`` at step ``k > 2`` of control ``u``.

        From ``second``, the real state after two steps, ``k - 2`` steps are propagated and checked (in
        one validity batch).
        Returns the real state, its step (``k``, or the last valid step when the path left the
        valid states on the way) and the first invalid state (None when all were valid). A state
        that differs from the extrapolation (or an invalid one) is an extrapolation miss: the
        motion is not quadratic after all, and later sets are propagated again.
        """
        sysm = self.system
        assert sysm is not None
        t0 = time.perf_counter()
        path = sysm.propagate_steps(second, u[None], k - 2)[:, 0]  # (k - 2, n), then one validity batch
        t1 = time.perf_counter()
        checked = np.logical_and.accumulate(np.asarray(sysm.is_valid_batch(path), dtype=bool))
        self.timing["propagation"] += t1 - t0
        self.timing["validity"] += time.perf_counter() - t1
        valid = int(checked.sum())
        self.stats["realized steps"] += k - 2
        if valid == k - 2:
            y = path[-1].copy()
            if np.all(np.abs(self._wrap(y - point)) <= EXTRAPOLATION_TOLERANCE * (1.0 + np.abs(y))):
                return y, k, None
            stop = None
        else:
            y = path[valid - 1].copy() if valid else second.copy()
            stop = path[valid].copy()
        self.stats["extrapolation misses"] += 1
        self._extrapolate = False
        return y, (k if stop is None else 2 + valid), stop

    def _path_layout(self, n_u: int) -> tuple[NDArray[np.intp], NDArray[np.int64], NDArray[np.intp]]:
        """Where a node's path points come from, for ``n_u`` controls (cached per ``n_u``).

        The points are the states after ``K`` steps of every control first (so the first points
        of a node are its thesis set when valid), then after ``first .. K - 1`` steps (``first``:
        the setup's minimum control duration; shorter edges would break its bounds). Returns each
        point's row in :func:`propagate_reachable_path`'s ``(steps, controls)`` output flattened to
        ``(steps * controls, n)`` (step ``j``, control ``i``: row ``(j - 1) n_u + i``), in that order, its
        duration [steps] and its control's slot ``0 .. n_u - 1``.
        """
        layout = self._layouts.get(n_u)
        if layout is None:
            sysm = self.system
            assert sysm is not None
            K = self.reach_steps
            first = min(max(sysm.min_steps, 1), K)
            order = np.array([K, *range(first, K)], dtype=np.int64)
            flat = ((order - 1)[:, None] * n_u + np.arange(n_u)).reshape(-1).astype(np.intp)
            layout = (flat, np.repeat(order, n_u), np.tile(np.arange(n_u), len(order)))
            for a in layout:
                a.flags.writeable = False  # shared by every node with n_u controls
            self._layouts[n_u] = layout
        return layout

    def _paths_but(
        self, sysm: Any, x: FloatArray, U: FloatArray, i: int, K: int, tail_start: FloatArray, tail_steps: int
    ) -> tuple[FloatArray, NDArray[np.bool_], tuple[FloatArray, NDArray[np.bool_]] | None]:
        """The ``K``-step paths from ``x`` of every control of ``U`` but row ``i`` (propagated), and
        their validity, row ``i``'s column left for the caller to fill; and row ``i``'s ``tail_steps``-step
        path from ``tail_start`` (None when ``tail_steps`` is 0). The two propagate in turn and are checked in
        one validity batch (:func:`~ompl_taskspace.planners.reachability.propagate_reachable_paths`)."""
        n_u = len(U)
        seq = np.empty((K, n_u, sysm.dim))
        ok = np.zeros((K, n_u), dtype=bool)
        jobs = []
        rest: Any = None
        if n_u > 1:
            # the other rows as a slice when they are contiguous (row i first or last): no index arrays
            rest = slice(1, n_u) if i == 0 else slice(0, n_u - 1) if i == n_u - 1 else np.delete(np.arange(n_u), i)
            jobs.append((x, U[rest], K))
        if tail_steps > 0:
            jobs.append((tail_start, U[i : i + 1], tail_steps))
        paths = propagate_reachable_paths(sysm, jobs, self.timing) if jobs else []
        if rest is not None:
            seq[:, rest], ok[:, rest] = paths[0]
        return seq, ok, (paths[-1] if tail_steps > 0 else None)

    def _others(self, n_u: int, i: int) -> Any:
        """The rows ``0 .. n_u - 1`` but ``i``: a slice when ``i`` is the first or the last (a view, no index
        array), otherwise an index array cached per ``(n_u, i)``."""
        if i == 0:
            return slice(1, n_u)
        if i == n_u - 1:
            return slice(0, n_u - 1)
        key = (n_u, i)
        rows = self._other_rows.get(key)
        if rows is None:
            rows = self._other_rows[key] = np.delete(np.arange(n_u), i)
            rows.flags.writeable = False
        return rows

    def _row_of(self, U: FloatArray, u: FloatArray) -> int:
        """The first row of ``U`` equal to ``u`` (-1: none); the node controls' rows from a dictionary."""
        if U is self._fixed_controls:
            return self._fixed_rows.get(tuple(u.tolist()), -1)  # float keys: -0.0 == 0.0 as in numpy
        match = np.flatnonzero((U == u).all(axis=1))
        return int(match[0]) if match.size else -1

    def _reuse_path(
        self,
        x: FloatArray,
        U: FloatArray,
        K: int,
        origin: tuple[int, int, int] | None,
        ahead: tuple[FloatArray, bool, FloatArray] | None = None,
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """:func:`propagate_reachable_path` from ``x`` for controls ``U``, reusing states already propagated.

        A node grown from its parent's path point at step ``k`` of control ``u`` (no extension
        past it) starts where the parent's path of ``u`` was: when ``u`` is among the node's own
        controls, its first ``K - k`` states are the parent's states at steps ``k + 1 .. K``
        (the propagation is deterministic), so only the last ``k`` steps are propagated.
        Otherwise, when the extension that made the node propagated one more step of ``u`` and
        did not keep it (it came no nearer to the sample, or it was invalid), that state is the
        node's first state of ``u`` (``ahead``: the state and its validity): an invalid one ends
        the control's path at once, a valid one is propagated ``K - 1`` steps further. Same
        states and validity as propagating all ``K`` steps, fewer propagations.
        """
        sysm = self.system
        assert sysm is not None
        if origin is not None and origin[0] not in self._unchecked:  # (unchecked states are no path to take over)
            parent, slot, k = origin
            table = self._paths.get(parent)
            if table is not None and k < K and slot < table.shape[1]:
                ids = table[k + 1 : K + 1, slot]
                if ids.min() >= 0:  # every later state of that control was valid and stored
                    i = self._row_of(U, self.index.controls.view[ids[0]])
                    if i >= 0:
                        prefix = self.index.states.view[ids]
                        seq, ok, tail = self._paths_but(sysm, x, U, i, K, prefix[-1], k)
                        assert tail is not None  # k >= 1
                        seq[: K - k, i], ok[: K - k, i] = prefix, True
                        seq[K - k :, i], ok[K - k :, i] = tail[0][:, 0], tail[1][:, 0]
                        self.stats["reused path states"] += K - k
                        return seq, ok
        if ahead is not None:
            y, y_ok, u = ahead
            i = self._row_of(U, u)
            if i >= 0:
                seq, ok, tail = self._paths_but(sysm, x, U, i, K, y, K - 1 if y_ok else 0)
                seq[0, i], ok[0, i] = y, y_ok
                if tail is not None:
                    seq[1:, i], ok[1:, i] = tail[0][:, 0], tail[1][:, 0]
                self.stats["reused path states"] += 1
                return seq, ok
        return propagate_reachable_path(sysm, x, U, K, self.timing)

    def _use(self, reach: int) -> None:
        """Deactivate reachable point ``reach`` and, with path points, every point of its control.

        The owner's earlier points of the same control lie on the new edge, its later ones are
        the new node's own path points (the propagation is deterministic): a node grown from
        either would repeat states the tree has (a reachable point equal to a node, a tie the
        rejection rule must never see), so all of them go.
        """
        idx = self.index
        table = self._paths.get(int(idx.owner.view[reach]))
        if table is None:
            idx.use(reach)
            return
        column = table[:, self._slot[reach]]  # holds reach itself (its own step of its control)
        idx.use_many(column[column >= 0])

    def _extend(self, reach: int, sample: FloatArray) -> int:
        """Grow from reachable point ``reach`` toward ``sample``; return a goal node or -1."""
        sysm = self.system
        assert sysm is not None
        idx = self.index
        owner = int(idx.owner.view[reach])
        u = idx.controls.view[reach].copy()
        k = int(idx.steps.view[reach])
        x = idx.states.view[reach].copy()
        slot = self._slot[reach]
        self._use(reach)
        self.stats["chosen points"] += 1
        ahead: tuple[FloatArray, bool] | None = None  # a step of u past the new node, propagated and not kept
        row2 = self._step2_row(owner, slot) if k > 2 else None
        if row2 is not None:  # an extrapolated point: propagated now that it becomes a node
            x, k, stop = self._realize(x, row2, u, k)
            if k < sysm.min_steps:  # the real motion left the valid states before the shortest control: no edge
                self.stats["short realizations"] += 1
                return -1
            if stop is not None:
                ahead = (stop, False)
        k_reached = k
        timing = self.timing
        gd = self._goal_distance(x)
        if k < self.max_steps and gd > self._threshold and ahead is None:
            pair = idx.embedding.pair
            d = pair(x, sample)
            # one more step of u from a path point at step k < K is the owner's stored path point at
            # step k + 1 (the propagation is deterministic): when it is no nearer to the sample (the
            # usual case, the sample's nearest entry being this point), the extension stops at once
            table = self._paths.get(owner) if k < self.reach_steps and self._known_stops else None
            after = int(table[k + 1, slot]) if table is not None else -1
            if after >= 0 and not pair(idx.states.view[after], sample) < d:
                self.stats["known extension stops"] += 1
                k_stop = k
            else:
                k_stop = self.max_steps
            while k < k_stop:
                t0 = time.perf_counter()
                self.stats["extension propagations"] += 1
                x1 = sysm.propagate(x, u)
                t1 = time.perf_counter()
                ok = sysm.is_valid(x1)
                timing["propagation"] += t1 - t0
                timing["validity"] += time.perf_counter() - t1
                if not ok:
                    self.stats["invalid extension steps"] += 1
                    ahead = (x1, False)
                    break
                d1 = pair(x1, sample)
                if not d1 < d:
                    ahead = (x1, True)
                    break
                x, d, k = x1, d1, k + 1
                self.stats["extension steps"] += 1
                gd = self._goal_distance(x)
                if gd <= self._threshold:
                    break
        node = self._add_node(x, owner, u, k, gd)
        if gd <= self._threshold:
            return node
        if k == k_reached and row2 is None:
            # the node is the reachable point itself: its parent's later (propagated) states are its own
            self._origin[node] = (owner, slot, k)
        if ahead is not None and self._reuse_ahead:
            self._next_state[node] = (ahead[0], ahead[1], u)
        return -1 if self.options.lazy_reachable else self._expand(node)
