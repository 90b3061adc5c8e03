"""TS-RRT: the RRT with a task-space Voronoi bias, as an OMPL control planner.

Shkolnik, A. and Tedrake, R., "Path planning in 1000+ dimensions using a task-space Voronoi
bias", IEEE ICRA 2009; A. Shkolnik, *Sample-Based Motion Planning in High-Dimensional and
Differentially-Constrained Systems*, PhD thesis, MIT, 2010, ch. 2.

A configuration-space RRT is pulled toward the large Voronoi regions of its tree in the
configuration space, which for a 1500-link arm are almost all "fold the arm into a new
shape", not "move the hand somewhere new". TS-RRT keeps the tree of configurations but
searches in a low-dimensional task space ``y = h(x)`` (here: the end-effector position): it
samples task points, finds the nearest node *by task value*, and extends with a task-space
controller, so the Voronoi bias acts where the goal is posed and the number of nodes needed no
longer grows with the number of joints.

One iteration (``ptc`` is checked before every controller command):

1. With probability ``config_fraction`` (default ``p / (n_q - p)``: 0.67 for a 5-link arm,
   0.0013 for 1500 links): a configuration-space RRT iteration (uniform state sample, nearest
   node in OMPL's state metric, a step of at most ``config_step`` toward it by the controller's
   ``configuration_command`` or a random control; when the goal can be sampled, an
   ``ob.GoalSampleableRegion`` such as ``ob.GoalState``, the sample is a goal state with probability
   ``goal_bias``, as in OMPL's ``control::RRT``: counter ``configuration-space goal samples``). It keeps the search probabilistically
   complete without relying on the task space alone, and it is what solves short arms, whose
   few redundant joints make the task value a poor guide (the 5-link arm must fold its links
   to pass the obstacle field of the benchmark).
2. Otherwise sample ``y_rand``: with probability ``goal_bias`` a goal point (see "Goals"
   below), else uniformly in the task space's bounds, or, when the planner is given a *task
   sampler* (``TSRRT(..., task_sampler=fn)``, ``fn(rng) -> y`` with the planner's
   ``numpy.random.Generator``), ``fn``'s point instead. A task sampler says where the task value
   can be: for an end effector among obstacles most of the bounds' square is inside them, and the
   node nearest such an unreachable sample is pulled straight into the wall between them (in
   OMPL's corridor at N = 50, 96 % of the square). The planner knows no geometry; the package's
   planar problems give one (``problems/free_space.py``: points within reach and clear of every
   obstacle, by rejection) and any user's task space works without one, exactly as before.
3. ``i = argmin_k ||y_k - y_rand||`` over the tree's task values (vectorised, see below). With
   a dynamic domain (``domain_radius > 0``; Yershova, Jaillet, Simeon & LaValle, "Dynamic-domain
   RRTs", ICRA 2005), a node whose extension was blocked by a collision only accepts samples
   within its domain: ``domain_radius`` after the first block, halved at every further block,
   doubled at every extension from it that adds a node (open again above ``16 domain_radius``).
   A sample outside its nearest node's domain goes to the nearest node whose domain holds it
   (counter ``reassigned samples``); only a sample that no domain holds is rejected, and it
   makes a posture move from its nearest node (step 4). So a node stuck at an obstacle (or in a
   posture that cannot follow the task-space direction) neither claims the task-space Voronoi
   region behind it, nor, by shrinking, takes that region out of the search: the node nearest
   the goal that keeps failing toward it stops winning the goal samples after a few blocks and
   other nodes and postures get them, and in a confined scene the tree keeps growing.

   *Visibility.* The task-space Voronoi bias measures straight through obstacles: in OMPL's
   constricted problem the hands pressed under the thin plate are nearer to every point just above
   it, the goal included, than the hands that went around the plate, so the samples there go to the
   nodes under the plate (at N = 100, 4403 of 5314 nodes after 8000 checks, each taking a few goal
   samples before its domain shuts), and the node above the plate 0.088 m from the goal was never
   extended (``benchmarks/ts_rrt_stall_probe.py``). Given a ``task_visible`` hook (``fn(Y, y)``:
   whether the straight task-space segment from each task value to ``y`` is free; the planar
   problems give one, ``problems/free_space.py``) and with ``task_visibility`` (default off), a sample
   goes to the nearest node that *sees* it, and the dynamic-domain rule above runs among those
   nodes; a sample that no node sees is dropped (counter ``hidden samples``). The nodes are tested
   nearest first, a batch at a time, so a sample that its nearest node sees costs one call. Without
   a hook, or with the option off, nothing changes. It is off by default: in call-budget runs on
   development seeds it solved more of the corridor's seeds at N = 50 and fewer of the constricted
   problem's (docs/experiments.md E1, round 6). ``goal_visibility`` (default off) applies it to the
   goal bias's samples alone, the target the shadowing took from the nodes around the plate.

   *Goal waypoints.* With goal visibility a goal sample that no node sees is dropped, and in OMPL's constricted
   problem no node sees the goal until a hand is above the plate: the goal bias then says nothing about the
   way there, up the narrow gap between the channel's end and the plate, which almost no uniform sample
   asks for (the hands pressed under the plate are nearer to the samples above it). With ``goal_waypoints =
   K > 0`` (default 0: off) such a goal sample is replaced by a *waypoint*: of ``K`` candidates drawn as the
   non-goal samples are (the task sampler, else uniformly), the first that sees the goal point and that some
   node sees (:meth:`TSRRT._goal_waypoint`; one hook call for the ``K`` candidates, at most two of them tried
   against the nodes), and the sample goes to the nearest node that sees the waypoint (counter ``goal
   waypoints``). A waypoint is one visibility step from the goal and one from the tree: in the constricted
   problem, a point above the plate in the cone the gap opens to the hands below it, so the hands in the gap
   are asked to rise through it. Only the task space and the ``task_visible`` hook are used.

   *Failure regions.* A dynamic domain is a node's own: in OMPL's constricted problem thousands of
   hands are pressed under the plate, each nearer to the goal than the hands that went around it,
   and each must fail toward the goal a few times before its domain stops holding the goal samples;
   the goal bias runs out of samples long before (benchmarks/ts_rrt_stall_probe.py). With
   ``failure_radius = rho > 0`` a failure is also remembered for a *region*: an extension that
   failed at the node ``i`` its sample ``y`` chose (blocked after its retries, or stalled, as for the
   node's own domain) is recorded as a pair of balls of radius ``rho``, the *source* around ``y_i``
   and the *target* around ``y`` (merged into the recorded pair whose source and target centres are
   both within ``rho`` of ``y_i`` and ``y``, the nearest by the larger of the two distances, if
   there is one), with a domain radius that follows the node domain's rule: ``domain_radius`` at the
   first failure, halved at every further one, doubled at every extension from a node of the source
   toward a sample of the target that ends at a node holding the sample (open again above
   ``16 domain_radius``); an extension that adds nodes but ends where the regions shut the sample out
   (a hand sliding along the obstacle it is pressed against) is a failure of its start. A node
   ``j`` then holds a sample ``y'`` only if ``||y_j - y'||`` is within its own domain and within the
   radius of every record whose source holds ``y_j`` and whose target holds ``y'`` (with a
   ``task_visible`` hook a source holds only the nodes that see its centre: a ball wider than a thin
   obstacle does not reach behind it): a few failures
   of the nodes of one neighbourhood toward one region shut the whole neighbourhood's domains for
   samples there (nodes nearer to the sample than the record's radius keep it), and the samples go
   to the nearest node outside it (counter ``region-held samples``: samples whose nearest node's own
   domain held them and a record did not; ``region failures``: the failures recorded). The radius
   rule is the dynamic domain's, so it cannot shut out a region for good: a record's radius only
   ever excludes nodes farther from the sample than it, and a success from its source opens it
   again. Detours do not record.
4. Extend from node ``i`` with up to ``max_extension_steps`` controller commands: each asks
   the controller for ``Command(u, steps) = controller(x, y_target)`` with
   ``y_target = y + min(1, task_step / ||y_rand - y||) (y_rand - y)`` (``y_rand`` itself
   without a ``task_step``), propagates ``u`` step by step through the system (the
   SpaceInformation's propagator, or the problem's batch dynamics computing the same), checks
   every step's state and keeps the valid prefix as a new node (as OMPL's
   ``propagateWhileValid``). The extension stops at a blocked or truncated command, at
   ``y_rand`` (within ``arrival_tolerance``), or at a command that brings the task value less
   than ``min_progress`` of its step closer to ``y_rand`` (that state is not kept: at the arm's
   reach limit it would duplicate its parent). Only collisions shrink a node's dynamic domain: a
   stalled command often just meets the second-order drift of the null-space term, and the
   node stays useful for other directions (shrinking it there made the 1500-link arm up to 50x
   slower in our runs). A command blocked or stalled at the node the sample chose is followed by a
   *posture move* from that node: a ``posture_step`` toward a random configuration projected
   into the task's null space (the task value stays put to first order), kept as a new node with
   an open domain (counter ``posture moves``). Blocked commands thus change posture in a share
   of the iterations that does not vanish with the number of joints.

   *Joint windows.* The controller's J⁺ step is the minimum-norm joint motion: every joint
   turns a little, so the whole chain sweeps sideways, and in a corridor barely wider than a
   link (OMPL's PlanarManipulator ``corridor`` and ``constricted`` problems) nearly every such
   command collides (at N = 20: 58 % of the commands blocked, the best node stuck 0.19-0.33 m
   from the goal after 20 s). So an extension, with probability ``window_fraction``, moves only
   a random window of the last ``L`` joints (``L`` uniform in ``p + 1 .. n_q``, the other joints
   held, counter ``window extensions``): ``dq_w = J_w^T (J_w J_w^T + lam^2 I)^-1 dy`` with the
   Jacobian's window columns ``J_w``; and every posture move changes only such a window, in
   the window's null space. For a chain ordered from its base, the last joints are those
   nearest the end effector: the chain is reshaped near the task point (it can coil, or turn
   into a slot) while the rest of it stays where it is. ``L = n_q`` is the all-joint step, and
   the share of windowed extensions does not depend on the number of joints.

   *Window retries.* A command blocked on its first step is (up to ``window_retries`` times per
   extension, default once) tried again from the same state with the last half of the joints it
   moved (the window ``first + (n_q - first) // 2 .. n_q``, ``first = 0`` for an all-joint
   command; only while more than ``p + 1`` joints move; counter ``window retries``). Holding the
   front half keeps the links it carries where they were (valid), so a chain blocked by its own
   base links sweeping along a wall still moves its hand. In OMPL's corridor at N = 50 the links
   that collided were spread along the whole chain (the floor and the boxes' lower faces), so a
   window of the last joints, drawn without regard to them, was blocked as often as the
   all-joint step. Only a block at the node the sample chose that the retries do not remove
   counts as the node's failure (its domain shrinks, a posture move follows). More retries
   (``None``: until the window cannot halve) pushed the corridor's best nodes closer to the goal
   on development runs but made the default 1500-link arm slower, whose blocks are mostly at the
   hand, where holding the base joints does not help (docs/experiments.md E1).
   *Follow the leader.* Entering a slot one or two links wide, the chain must follow its hand:
   the links behind the hand must pass where the hand passed. Neither the minimum-norm J⁺ step
   nor a window of it does that; both turn the joints at the slot's entrance, which swings the
   links there into the slot's walls. In OMPL's corridor at N = 50, from the node nearest the goal
   of a tree grown without the mechanism below (0.145 m from the goal, its hand in the slot), no
   J⁺ window of 3 to 50 joints made one valid step of progress toward the goal: the links at the
   slot's entrance hit the box beside it (``benchmarks/ts_rrt_follow_probe.py``). So in an
   extension toward a goal sample a blocked command is, with probability ``follow_fraction``
   (default 0: off, see below), retried as a *follow-the-leader* command, and the extension goes
   on with such commands (over a random window of the last ``L <= follow_joints`` joints; counter
   ``follow extensions``; the window retries apply to them as to any command): among the joint
   motions that move the hand by the step (to first order), the least-squares one that
   moves every joint of the window by the same distance along the link ahead of it
   (:meth:`TSRRT._follow_command`). For a planar chain of revolute joints the joint positions and
   link vectors are in the task Jacobian's columns (``J_j = perp(y - p_j)``), so the command needs
   nothing but the task space; the planner checks at setup that the Jacobian is such a chain's and
   leaves the commands off otherwise. From the same corridor node, follow-the-leader windows of 20
   and 25 joints reached the goal. Only a blocked approach to the goal follows: that is where the
   Voronoi bias keeps pulling the node nearest the goal into the passage, while in open space
   sliding the chain along itself is a detour (a step is at most a link long); following in half
   of all extensions made TSRRT slower on the development scenes of the scene suite. The default
   is off: in the tree the commands did not yet raise the development runs' success (the corridor's
   nodes nearest the goal are mostly not in the slot but under the boxes, 0.2-0.45 m away, where a
   straight step toward the goal meets a box's lower face), and with them the development scene 6
   at N = 100 went unsolved in 20 s (docs/experiments.md E1).

   *Detours.* The Voronoi bias asks a node for one direction only, toward the sample whose nearest
   node it is, and the goal bias asks the node nearest the goal always for the same one. In OMPL's
   corridor that node's hand is mostly under a box, where the step toward the goal meets the box's
   lower face, whatever the joints do: the commands are blocked by their direction, not by their
   length (scaling a blocked command's velocities down by 2, 4 and 8 before giving it up left
   nearly all of them blocked, docs/experiments.md E1), and the posture move that follows keeps the
   hand where it is. So, with probability ``detour_fraction`` (default 0: off), the failure is
   followed by a *detour* instead: an extension from the same node toward a task point
   ``task_step`` away in a uniformly random direction (counter ``detours``; :meth:`TSRRT._failed_at`),
   the local exploration a dynamic domain stands for but does not itself sample (in a task space
   much larger than a domain, almost no uniform sample falls in it). It is off by default: with
   follow-the-leader commands it solved more of the corridor's call-budget development runs at N = 20
   and 50 (5 of 6 and 4 of 10, against 2 of 6 and 2 of 10 with follow-the-leader alone), but it did
   not solve the development configs' runs at N = 50 or 100, nor change the constricted problem,
   whose hand near the plate's gap lies under the chain's own links (docs/experiments.md E1).

   *Fold moves.* In OMPL's corridor at N = 100 the chain must fold about 0.4 m of its length into the strip
   under the slot, 3.5 links high, for its hand to come back to the slot; every hand of the tree stayed in
   the strip right of the slot and four of five posture moves were blocked (a random null-space posture in a
   strip that narrow sweeps links into its floor and ceiling; ``benchmarks/ts_rrt_stall_probe.py``). A
   *fold move* (with probability ``fold_fraction`` instead of a posture move; default 0: off;
   :meth:`TSRRT._fold_move`) takes one link out of the chain at a random joint ``a`` of a window of the last
   joints and adds one straight at the hand: the chain beyond ``a`` keeps its shape and slides back by link
   ``a``, the hand advances one link along its own heading. A fold the chain has made behind its hand (a
   U-turn in the strip) thus travels toward the base as the hand advances, the links behind the hand
   following its path, and nothing in the chain's shape sweeps sideways; where the chain is straight from
   ``a`` to the hand the move would change nothing, and the posture move is made. With ``fold_on_block``
   (default 0: off) a fold move follows, instead, a posture move blocked at its first step: the fold where the
   null space has no room for another posture. It needs only the joint order of a planar revolute chain
   (read from the task Jacobian as for follow-the-leader commands; else off), no geometry. Off in TSRRT's own
   defaults; OMPL's corridor problem gives ``fold_fraction = 0.5`` as its default: in call-budget runs on 12
   development seeds it solved the corridor at N = 100 ten times, the planner without it never
   (docs/experiments.md E1, round 7).
5. *Restarts* (Wedge & Branicky, "On heavy-tailed runtimes and restarts in rapidly-exploring random trees",
   AAAI workshop 2008). A tree commits early to a way around an obstacle that its task-space Voronoi bias cannot
   tell from another: in OMPL's corridor the straight start must turn back on itself to bring its hand to the
   slot, counterclockwise (the way back above the way out) or clockwise (the way back below it, under its own
   links across the slot's entrance); every later node descends from the first such turn, and in the unsolved
   development runs every node that had turned back had turned clockwise (docs/experiments.md E1, round 8).
   Such a run ends in a long stretch without progress, a heavy tail of the run time that no local step
   removes. With ``restart_patience = m > 0`` (default 0: off) the planner notes the iteration of the tree's
   last progress (a node whose goal distance is below :data:`RESTART_GAIN` times the tree's best at the last
   progress) and, once ``max(m 2^k, t)`` iterations have passed without one (``t`` the iterations the tree
   took to that progress, ``k`` the restarts made so far), sets the tree aside and grows a new one from the
   same start states, with the same random stream going on (counter ``restarts``). A tree is thus given at
   least as long again as it took to get where it is, and the least patience doubles with every restart, so
   that no run length is cut off for good. The path nearest the goal of the trees set aside is kept and
   returned as the approximate solution when it ends nearer the goal than the last tree's. Off in TSRRT's own
   defaults; OMPL's corridor problem gives ``restart_patience = 500`` as its default (in call-budget runs on
   development seeds it solved 65 of 72 corridor runs at N = 10 to 100 against 59 without; docs/experiments.md
   E1, round 8).
   A tree can also go round the wrong way without stalling in goal distance: in OMPL's constricted problem
   a tree whose chain turned down on leaving the channel grows under the plate for good, its hands never in
   sight of the goal, while the trees that find the way up the gap make no progress in goal distance either
   until a hand is over the plate (the way round leads away from the goal first), so the stall rule cannot
   tell the two apart. With goal visibility the planner can: ``hidden_patience = h > 0`` (default 0: off)
   sets the tree aside, as above, once ``h 2^k`` goal samples in a row were seen by no node of it (the
   counter ``hidden samples`` counts them), and a goal sample that some node sees starts the count again.
   A restart throws the tree's work away, and neither rule tells a trapped tree from one that is slow on the
   right way. With ``trees = k > 1`` (default 1) the planner grows ``k`` trees from the same start states *in
   turn* instead, one iteration each (iteration ``i`` grows tree ``i mod k``; each with its own dynamic
   domains, failure regions and restart rule), and stops when any of them reaches the goal: a portfolio of
   ``k`` runs on one random stream. A run trapped with probability ``q`` leaves all ``k`` trapped with about
   ``q^k`` at ``k`` times the cost of one tree's iterations, which pays where the trap, not the budget, is
   what is left (OMPL's constricted problem at N = 100: docs/experiments.md E1, round 10). The planner's
   :attr:`tree` (its arrays, ``PlannerData``, the replay) is the tree that solved or, unsolved, the one
   holding the node nearest the goal; :attr:`forest` holds all of them.
6. A node inside the goal region ends the search with an exact solution; on timeout the node
   nearest the goal is returned as an approximate one.

Goals. The goal is any ``ob.GoalRegion``: the search ends at a node with
``goal.distanceGoal(x) <= goal.getThreshold()``. The goal bias needs a point of the task space,
taken from the first of these that applies (and from nowhere else):

a. ``TSRRTOptions.goal_point``: that point itself, for any goal;
b. a :class:`~ompl_taskspace.core.goals.TaskRegionGoal` (e.g.
   :class:`~ompl_taskspace.spaces.task_goal.TaskSpaceGoal`, which needs only the task space and
   a point) whose task space is the planner's task space object: uniformly in its ball
   (``center``, ``radius``);
c. an ``ob.GoalSampleableRegion`` that can be sampled (``maxSampleCount() > 0``): the task value
   ``h(x)`` of a goal sample ``x`` (``sampleGoal``, e.g. an IK goal sampler).

When none applies (a plain ``ob.GoalRegion``) the goal bias is off: TSRRT says so once per goal in
OMPL's log (a warning prefixed with the planner's name) and samples the task space only.
``ss.setGoal(new)`` after a solve is noticed at the next ``solve``: the tree is re-measured
against the new goal (every node's goal distance), so a node is reported in the goal only if it is
in the goal that is set.

Cost per controller command, for ``n`` tree nodes, task dimension ``p``, ``N`` joints:
nearest neighbour ``O(n p)`` numpy arithmetic (one vectorised distance evaluation over the
preallocated task-value array, once per extension), controller ``O(N p^2)`` (Jacobian and the
``p x p`` system of the damped pseudo-inverse), propagation ``O(N)`` per step, and the
validity check (for the planar arm: ``O(N M)`` capsule/obstacle tests for ``M`` obstacles plus
an ``O(N log N)`` grid broad phase for self collision). No per-joint Python loops, no OMPL
round trips inside the loop when the problem's numpy fast paths are given; the
``oc.PathControl`` is built only for the solution.

Usage, on any ``oc.SimpleSetup`` with a task space (and, by default, joint-velocity controls)::

    from ompl_taskspace.planners import TSRRT, TSRRTOptions
    from ompl_taskspace.spaces.task_goal import TaskSpaceGoal
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace

    task = FunctionTaskSpace(fk, low=[-1, -1], high=[1, 1], n_q=3)   # fk(x) -> end-effector (x, y)
    ss.setGoal(TaskSpaceGoal(ss.getSpaceInformation(), task, [0.4, 0.6], 0.01))  # the goal bias's point
    planner = TSRRT(ss.getSpaceInformation(), task, None, TSRRTOptions(seed=1))
    ss.setPlanner(planner)
    ss.solve(10.0)

(with a goal of your own, give the point as ``TSRRTOptions(goal_point=...)``; see "Goals").

``controller=None`` builds the kinematic J⁺ controller from the SpaceInformation; any
``controller(x, target) -> Command(control, steps)`` works instead (e.g. a PFL controller for an
underactuated robot, :mod:`ompl_taskspace.controllers`).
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
from ompl import util as ou

from ompl_taskspace.controllers.base import Command, as_command
from ompl_taskspace.controllers.kinematic import (
    KinematicControllerOptions,
    KinematicTaskController,
    state_bounds,
)
from ompl_taskspace.core.exceptions import (
    ControllerError,
    InvalidValueError,
    MalformedCommandError,
    PlannerError,
    checked_options,
)
from ompl_taskspace.planners.tree import GrowingArray, NearestNeighbors, StateMetric, Tree, TreePlanner
from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace.planners")

#: fields of :class:`TSRRTOptions` that configure the default kinematic controller
CONTROLLER_FIELDS = ("null_space", "null_gain", "damping")
#: TSRRT's own counters in :attr:`TSRRT.stats` (next to the standard ones)
PLANNER_COUNTERS = (
    "task-space samples",
    "goal samples",
    "configuration-space samples",
    "configuration-space goal samples",
    "controller commands",
    "blocked commands",
    "stalled commands",
    "rejected samples",
    "reassigned samples",
    "posture moves",
    "fold moves",
    "restarts",
    "window extensions",
    "window retries",
    "follow extensions",
    "detours",
    "hidden samples",
    "goal waypoints",
    "region failures",
    "region-held samples",
    "controller refusals",
)
#: a node's shrunk dynamic domain is divided by this at each further failed extension from it and
#: multiplied by it at each extension from it that adds a node (open again above 16
#: ``domain_radius``) [-]
DOMAIN_FACTOR = 2.0
#: a tree's best goal distance has progressed when it falls below this fraction of its value at the last progress
#: (``restart_patience``, module docstring, "Restarts") [-]
RESTART_GAIN = 0.9
#: how many nodes, nearest first, one call of the ``task_visible`` hook tests (TSRRT._nearest_visible) [-]
VISIBILITY_BATCH = 256
#: the profile categories of :attr:`TSRRT.timing` [s]
TIMING_KEYS = ("nearest neighbour", "controller", "propagation", "validity", "task projection", "goal", "total")

# numpy.linalg's eigvalsh and solve are LAPACK gufuncs (numpy.linalg._umath_linalg) behind argument checks (stacked,
# square, common type, result casts, an errstate): on a 2 x 2 system the call takes four to five times as long as
# the gufunc (measured 10-13 us against 2-3 us). For finite float64 arrays the gufunc alone computes the same numbers
# bit for bit; a non-finite input or result is computed again by numpy.linalg, which then raises or returns exactly
# what it always did (numpy's RuntimeWarning of the failed gufunc may come first). TSRRT's systems never fail: each
# is J J^T (positive semi-definite) plus a positive multiple of the identity. Without the private module,
# numpy.linalg's functions are used.
try:
    from numpy.linalg import _umath_linalg as _LAPACK
except ImportError:  # pragma: no cover - every numpy 1.x and 2.x has it
    _LAPACK = None  # type: ignore[assignment]
_EYES: dict[int, FloatArray] = {}


def _eigvalsh(A: FloatArray) -> FloatArray:
    """``np.linalg.eigvalsh(A)`` of a float64 symmetric ``(p, p)`` matrix (ascending eigenvalues)."""
    if _LAPACK is not None and np.isfinite(A).all():
        w = _LAPACK.eigvalsh_lo(A, signature="d->d")
        if np.isfinite(w).all():
            return w
    return np.linalg.eigvalsh(A)  # type: ignore[return-value]


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """``np.linalg.solve(A, b)`` of a float64 ``(p, p)`` matrix and a ``(p,)`` vector."""
    if _LAPACK is not None and np.isfinite(A).all() and np.isfinite(b).all():
        x = _LAPACK.solve1(A, b, signature="dd->d")
        if np.isfinite(x).all():
            return x
    return np.linalg.solve(A, b)  # type: ignore[return-value]


def _eye(p: int) -> FloatArray:
    """The ``(p, p)`` identity (one read-only array per size)."""
    eye = _EYES.get(p)
    if eye is None:
        eye = _EYES[p] = np.eye(p)
        eye.setflags(write=False)
    return eye


def state_size(si: Any) -> int | None:
    """The number of reals in a state of ``si``'s state space (None when the space cannot say yet)."""
    try:
        from ompl_taskspace.spaces.conversions import Buffer

        return int(Buffer(si.getStateSpace()).size)
    except Exception:  # a space the buffer cannot walk (yet): the check at setup decides
        return None


@checked_options
@dataclass(frozen=True)
class TSRRTOptions:
    """Options of :class:`TSRRT` (all recorded in benchmark logs).

    Attributes:
        goal_bias: Probability of sampling the goal region instead of the task space [-].
        task_step: Largest task-space displacement asked of one controller command
            [task-space units, m for an end effector]; None: every command is asked for the
            sample itself (for a steering controller whose own horizon sets how far it goes).
        arrival_tolerance: Task-space distance to the sample at which an extension has reached
            it and ends [task-space units]; None: ``1e-9 task_step`` (0 without a task step).
        max_extension_steps: Most controller commands per extension toward one sample.
        config_fraction: Probability of a configuration-space RRT iteration [-]; None: the
            ratio ``p / (n_q - p)`` of the task dimension to the null-space dimension, at most
            0.9 (0.67 for a 5-link arm with a 2-D task, 0.11 for 20 links, 0.0013 for 1500: the
            fewer redundant joints, the less a task value says about the configuration and the
            more the configuration-space search matters).
        config_step: Largest step toward a configuration-space sample, in OMPL's state
            distance [rad for a joint-space arm].
        domain_radius: Dynamic-domain radius a node gets at its first blocked extension
            [task-space units]; halved at every further block, doubled at every extension from
            it that adds a node; 0 turns the dynamic domain off.
        posture_step: Length of the null-space posture move made from a node whose task-space
            command was blocked (and from the node nearest a sample that no domain accepts),
            in OMPL's state distance [rad for a joint-space arm]; 0 turns posture moves off.
            Each move changes only a random window of the last joints (see ``window_fraction``).
        fold_fraction: Probability that a posture move is a *fold move* instead: a link taken out of the
            chain at a random joint ``a`` of a window of the last joints and added straight at the hand (the
            relative joint angles behind ``a`` shifted one joint toward the base; module docstring, "Fold
            moves") [-]. Needs a controller with ``configuration_command`` and a task Jacobian of a planar
            chain of revolute joints ordered from its base (checked at setup; else off); 0 turns it off.
        fold_on_block: Probability that a posture move blocked at its first step is followed by a fold move from
            the same node (the posture's null space has no room there: a random posture in a passage a few links
            wide sweeps links into its walls) [-]; the same needs as ``fold_fraction``; 0 turns it off.
        restart_patience: Least number of iterations without progress after which the tree is set aside and a
            new one grown from the start states (module docstring, "Restarts"): the tree's best goal distance not
            :data:`RESTART_GAIN` times closer for ``max(restart_patience * 2^k, t)`` iterations, ``t`` the
            iterations the tree took to reach its best and ``k`` the restarts made; 0 turns it off (the default).
        hidden_patience: Least number of goal samples in a row that no node sees (with ``goal_visibility`` or
            ``task_visibility`` and a ``task_visible`` hook) after which the tree is set aside and a new one grown
            from the start states, ``hidden_patience * 2^k`` with ``k`` the restarts made (module docstring,
            "Restarts": a tree none of whose hands ever came in sight of the goal went round the obstacles the
            wrong way); 0 turns it off (the default).
        trees: Number of trees grown in turn from the start states, one iteration each (module docstring,
            "Restarts": a portfolio against a tree trapped on the wrong way round); 1 (the default) grows one.
        window_fraction: Probability that an extension moves only a random *joint window*, the
            last ``L`` of the ``n_q`` joint coordinates with ``L`` uniform in ``p + 1 .. n_q``
            (the others held), instead of the controller's all-joint command [-]; needs a
            controller with ``configuration_command`` (the default kinematic one), else 0.
            For a chain ordered from its base the last joints are those nearest the end
            effector: a window reshapes the chain near the task point and leaves the rest where
            it is, which is how a chain passes a corridor its all-joint (minimum-norm) motion
            sweeps into (module docstring, step 4).
        window_retries: Most retries, per extension, of a command blocked on its first step,
            each moving only the last half of the joints the blocked command moved (module
            docstring, "Window retries"); needs a controller with ``configuration_command``;
            0 turns them off; None: until the window cannot halve (about ``log2(n_q)`` retries).
        follow_fraction: Probability that a command blocked in an extension toward a goal sample (the
            goal bias) is retried as a *follow-the-leader* command, the extension going on with
            them, over a random window of the last ``L`` joints (``L`` uniform in
            ``p + 1 .. min(n_q, follow_joints)``): the hand moves toward the target while every
            joint of the window moves along the link ahead of it (module docstring, "Follow the
            leader") [-]. Needs a controller with ``configuration_command`` and a task Jacobian
            of a planar chain of revolute joints ordered from its base (checked at setup; else
            off); 0 turns it off.
        follow_joints: Most joints a follow-the-leader command moves (its least-squares system
            has one unknown per joint: ``O(L^3)`` per command) [-].
        detour_fraction: Probability that an extension that failed at the node its sample chose
            (blocked after its window retries, or stalled) is followed by a *detour*, an extension
            from that node toward a task point ``task_step`` away in a uniformly random direction,
            instead of the null-space posture move (module docstring, "Detours") [-]; 0 turns it off.
        task_visibility: Whether a task sample goes to the nearest node whose task value *sees* it, when the
            planner is given a ``task_visible`` hook (module docstring, step 3, "Visibility"); without a hook
            it changes nothing (a warning in OMPL's log says so at setup). Default off: on development seeds it solved more of OMPL's corridor at N = 50
            and fewer of the constricted problem (docs/experiments.md E1, round 6).
        goal_visibility: The same for the goal bias's samples alone (the other samples go to their nearest
            node as without a hook); ``task_visibility`` includes it. Default off.
        goal_waypoints: With ``goal_visibility`` (or ``task_visibility``) and a ``task_visible`` hook: how many
            candidate points a goal sample that no node sees is replaced by a *waypoint* from, a candidate
            (drawn as the non-goal task samples are) that sees the goal point and that some node sees, the sample
            then going to the nearest node that sees the waypoint (module docstring, step 3, "Goal waypoints");
            0 (the default): such a goal sample is dropped.
        failure_radius: Radius ``rho`` of the *failure regions* [task-space units]: a failed extension from a
            node toward a sample shrinks, beside the node's own dynamic domain, the domain of every node whose
            task value is within ``rho`` of the failed node's (and sees it, with a ``task_visible`` hook) for the
            samples within ``rho`` of the failed sample (module docstring, step 3, "Failure regions"); needs
            ``domain_radius > 0``; 0 turns it off (the default: the trees of the planner without it). Off by
            default: on OMPL's constricted problem it solved no more development seeds (docs/experiments.md E1,
            round 7).
        goal_point: The task-space point sampled by the goal bias [task-space units]; None: from
            the goal (see the module docstring, "Goals").
        min_progress: A command that brings the task value closer to the sample by less than
            this fraction of the requested step adds no node and ends the extension (it would
            duplicate its parent, as at the arm's reach limit) [-]; 0 keeps every valid command
            (for dynamic systems, whose state can change while the task value barely moves).
        null_space: Secondary objective of the default kinematic controller
            (``"none"``, ``"posture"``, ``"joint_limits"``, ``"clearance"``; the last descends the
            clearance potential given as ``TSRRT(..., clearance=fn)`` in the null space of every
            task-space command, all-joint and joint-window ones,
            :mod:`ompl_taskspace.controllers.kinematic`). Default ``"none"``: on the
            development scenes of the scene suite ``"posture"`` (pull toward the straight arm)
            drove curled arms into second-order drift that stalled the hand next to the goal
            (a node 0.058 m from the goal stalled at every goal sample at N = 1500), and
            bent arms back into the obstacles they had to bend around.
        null_gain: Its gain: fraction of the objective's error removed per command [-].
        damping: Its singularity damping ``eps`` (damping starts at condition number ``1/eps``) [-].
        seed: Seed of the planner's random generator (None: from OMPL's seed).
    """

    goal_bias: float = 0.05
    task_step: float | None = 0.05
    arrival_tolerance: float | None = None
    max_extension_steps: int = 10
    config_fraction: float | None = None
    config_step: float = 0.5
    domain_radius: float = 0.1
    posture_step: float = 0.5
    fold_fraction: float = 0.0
    fold_on_block: float = 0.0
    restart_patience: int = 0
    hidden_patience: int = 0
    trees: int = 1
    window_fraction: float = 0.5
    window_retries: int | None = 1
    follow_fraction: float = 0.0
    follow_joints: int = 64
    detour_fraction: float = 0.0
    task_visibility: bool = False
    goal_visibility: bool = False
    goal_waypoints: int = 0
    failure_radius: float = 0.0
    goal_point: tuple[float, ...] | None = None
    min_progress: float = 0.1
    null_space: str = "none"
    null_gain: float = 0.1
    damping: float = 0.02
    seed: int | None = None

    def __post_init__(self) -> None:
        if not (0.0 <= self.goal_bias <= 1.0):
            raise InvalidValueError("goal_bias", self.goal_bias, "a probability in [0, 1]")
        if self.task_step is not None and not (self.task_step > 0 and math.isfinite(self.task_step)):
            raise InvalidValueError("task_step", self.task_step, "a positive finite task-space distance")
        if self.arrival_tolerance is not None and not (
            self.arrival_tolerance >= 0 and math.isfinite(self.arrival_tolerance)
        ):
            raise InvalidValueError(
                "arrival_tolerance", self.arrival_tolerance, "a finite task-space distance >= 0 or None"
            )
        if not (isinstance(self.max_extension_steps, int) and self.max_extension_steps >= 1):
            raise InvalidValueError("max_extension_steps", self.max_extension_steps, "an integer >= 1")
        if self.config_fraction is not None and not (0.0 <= self.config_fraction <= 1.0):
            raise InvalidValueError("config_fraction", self.config_fraction, "a probability in [0, 1]")
        if not (self.config_step > 0 and math.isfinite(self.config_step)):
            raise InvalidValueError("config_step", self.config_step, "a positive finite state distance")
        if not (self.domain_radius >= 0 and math.isfinite(self.domain_radius)):
            raise InvalidValueError("domain_radius", self.domain_radius, "a finite radius >= 0 (0: off)")
        if not (self.posture_step >= 0 and math.isfinite(self.posture_step)):
            raise InvalidValueError("posture_step", self.posture_step, "a finite state distance >= 0 (0: off)")
        if not (0.0 <= self.fold_fraction <= 1.0):
            raise InvalidValueError("fold_fraction", self.fold_fraction, "a probability in [0, 1]")
        if not (0.0 <= self.fold_on_block <= 1.0):
            raise InvalidValueError("fold_on_block", self.fold_on_block, "a probability in [0, 1]")
        if not (
            isinstance(self.restart_patience, int)
            and not isinstance(self.restart_patience, bool)
            and self.restart_patience >= 0
        ):
            raise InvalidValueError("restart_patience", self.restart_patience, "an integer >= 0 (0: off)")
        if not (
            isinstance(self.hidden_patience, int)
            and not isinstance(self.hidden_patience, bool)
            and self.hidden_patience >= 0
        ):
            raise InvalidValueError("hidden_patience", self.hidden_patience, "an integer >= 0 (0: off)")
        if not (isinstance(self.trees, int) and not isinstance(self.trees, bool) and self.trees >= 1):
            raise InvalidValueError("trees", self.trees, "an integer >= 1 (1: one tree)")
        if not (0.0 <= self.window_fraction <= 1.0):
            raise InvalidValueError("window_fraction", self.window_fraction, "a probability in [0, 1]")
        if self.window_retries is not None and not (
            isinstance(self.window_retries, int)
            and not isinstance(self.window_retries, bool)
            and self.window_retries >= 0
        ):
            raise InvalidValueError(
                "window_retries", self.window_retries, "an integer >= 0 (0: off) or None (until p + 2 joints are left)"
            )
        if not (0.0 <= self.follow_fraction <= 1.0):
            raise InvalidValueError("follow_fraction", self.follow_fraction, "a probability in [0, 1]")
        if not (
            isinstance(self.follow_joints, int) and not isinstance(self.follow_joints, bool) and self.follow_joints >= 2
        ):
            raise InvalidValueError("follow_joints", self.follow_joints, "an integer >= 2")
        if not (0.0 <= self.detour_fraction <= 1.0):
            raise InvalidValueError("detour_fraction", self.detour_fraction, "a probability in [0, 1]")
        if not (
            isinstance(self.goal_waypoints, int)
            and not isinstance(self.goal_waypoints, bool)
            and self.goal_waypoints >= 0
        ):
            raise InvalidValueError("goal_waypoints", self.goal_waypoints, "an integer >= 0 (0: off)")
        for key in ("task_visibility", "goal_visibility"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidValueError(key, getattr(self, key), "True or False")
        if not (
            isinstance(self.failure_radius, (int, float))
            and not isinstance(self.failure_radius, bool)
            and self.failure_radius >= 0
            and math.isfinite(self.failure_radius)
        ):
            raise InvalidValueError("failure_radius", self.failure_radius, "a finite task-space radius >= 0 (0: off)")
        if self.goal_point is not None:
            try:
                point = tuple(float(v) for v in self.goal_point)
            except (TypeError, ValueError):
                raise InvalidValueError("goal_point", self.goal_point, "a sequence of finite numbers") from None
            if not point or not all(math.isfinite(v) for v in point):
                raise InvalidValueError("goal_point", self.goal_point, "a non-empty sequence of finite numbers")
            object.__setattr__(self, "goal_point", point)
        if not (0.0 <= self.min_progress < 1.0):
            raise InvalidValueError("min_progress", self.min_progress, "a fraction in [0, 1)")
        if self.seed is not None and not (isinstance(self.seed, int) and self.seed >= 0):
            raise InvalidValueError("seed", self.seed, "a non-negative integer or None")
        self.controller_options()  # validates null_space, null_gain, damping

    def controller_options(self) -> KinematicControllerOptions:
        """The options of the default kinematic controller."""
        return KinematicControllerOptions(self.null_space, self.null_gain, self.damping)

    def arrival_distance(self) -> float:
        """The distance to its sample at which an extension ends (``arrival_tolerance``, resolved)."""
        if self.arrival_tolerance is not None:
            return self.arrival_tolerance
        return 0.0 if self.task_step is None else 1e-9 * self.task_step


class TSRRT(TreePlanner):
    """TS-RRT (Shkolnik & Tedrake, ICRA 2009): an RRT searching in a task space.

    See the module docstring for the algorithm and its cost per iteration.

    Args:
        si: The ``oc.SpaceInformation`` (a ``RealVectorControlSpace``; the propagation step set).
        task_space: The task space (``project``, ``jacobian``, ``bounds``, ``n_q``).
        controller: ``controller(x, target) -> Command(control, steps)`` (see
            :mod:`ompl_taskspace.controllers`); None builds the kinematic
            :class:`~ompl_taskspace.controllers.KinematicTaskController` from ``si`` and the
            options' ``null_space``, ``null_gain`` and ``damping`` (control = joint velocities).
        options: :class:`TSRRTOptions`.
        dynamics: Optional batch dynamics computing exactly the setup's propagator.
        validity: Optional ``x -> bool`` computing exactly the setup's validity checker.
        task_sampler: Optional ``fn(rng) -> y``: where the task-space samples that are not goal
            samples are drawn (module docstring, step 2); None: uniformly in the task space's bounds.
        clearance: Optional ``fn(q) -> (U, dU/dq)``: the clearance potential [m^2] and its gradient
            [m^2/rad] of ``null_space = "clearance"`` (given to the default kinematic controller;
            required by that objective).
        task_visible: Optional ``fn(Y, y) -> mask``: for task values ``Y`` ``(B, p)`` and a task sample ``y``
            ``(p,)``, whether the straight task-space segment from each to ``y`` is free (``(B,)`` booleans);
            with it (and ``task_visibility``) a sample goes to the nearest node that sees it (module
            docstring, step 3).
        name: The planner's name.

    Attributes:
        timing: Seconds spent per category in the last ``solve`` calls (:data:`TIMING_KEYS`).
    """

    counters = PLANNER_COUNTERS

    def __init__(
        self,
        si: Any,
        task_space: TaskSpace,
        controller: Callable[[FloatArray, FloatArray], Any] | None = None,
        options: TSRRTOptions | None = None,
        *,
        dynamics: Any | None = None,
        validity: Callable[[FloatArray], bool] | None = None,
        task_sampler: Callable[[np.random.Generator], Any] | None = None,
        clearance: Callable[[FloatArray], Any] | None = None,
        task_visible: Callable[[FloatArray, FloatArray], Any] | None = None,
        name: str = "TSRRT",
    ) -> None:
        options = TSRRTOptions() if options is None else options
        if not isinstance(options, TSRRTOptions):
            raise PlannerError(f"options must be a TSRRTOptions, not {type(options).__name__}")
        missing = [a for a in ("project", "jacobian", "bounds", "n_q") if not hasattr(task_space, a)]
        if missing:
            raise PlannerError(
                f"the task space {task_space!r} lacks {', '.join(missing)} (see spaces.task_space.TaskSpace)"
            )
        if controller is not None and not callable(controller):
            raise PlannerError(
                f"the controller must be callable as controller(x, target); got {type(controller).__name__}"
            )
        for what, fn, call in (
            ("task_sampler", task_sampler, "fn(rng) -> y"),
            ("clearance", clearance, "fn(q)"),
            ("task_visible", task_visible, "fn(Y, y) -> mask"),
        ):
            if fn is not None and not callable(fn):
                raise PlannerError(f"the {what} must be callable as {call}; got {type(fn).__name__}")
        super().__init__(si, name, options, dynamics, validity)
        self.task_space = task_space
        self._memo_task = _MemoTaskSpace(task_space)  # shared by the planner and its default controller
        self._given_controller = controller
        self.task_sampler = task_sampler
        self.clearance = clearance
        self.task_visible = task_visible
        self.controller: Any = controller
        self._own_controller: Any = None  # the default controller, once _setup has built it
        low, high = task_space.bounds
        self.task_low = np.asarray(low, dtype=float).reshape(-1)
        self.task_high = np.asarray(high, dtype=float).reshape(-1)
        self.task_dim = int(self.task_low.size)
        if options.goal_point is not None and len(options.goal_point) != self.task_dim:
            raise PlannerError(
                f"{name}: goal_point has {len(options.goal_point)} values; the task space "
                f"'{getattr(task_space, 'name', 'task')}' has {self.task_dim}"
            )
        # the state's size is known now: a task space of more position coordinates than the state has is refused
        # here, not at setup (an error at setup escapes ompl.tools.Benchmark and ends the whole benchmark)
        self._check_state_size(state_size(si))
        self._goal_seen: Any = None  # the goal the tree's goal distances were measured against
        self._goal_warned: Any = None  # the last goal the "goal bias is off" warning was given for
        self.goal_point_source = "none"  # where the goal bias's point comes from (option, goal region, ...)
        self.timing: dict[str, float] = dict.fromkeys(TIMING_KEYS, 0.0)
        self._reset_counters()

    def _check_state_size(self, size: int | None) -> None:
        """Refuse a task space with more position coordinates than a state of ``size`` reals (None: not known)."""
        if size is not None and int(self.task_space.n_q) > size:
            raise PlannerError(
                f"the task space '{getattr(self.task_space, 'name', 'task')}' has n_q = {self.task_space.n_q} position "
                f"coordinates but the state has only {size}"
            )

    # ----------------------------------------------------------------- registry
    def parameters(self) -> dict[str, str]:
        out = super().parameters()
        if self.options.config_fraction is None:
            resolved = getattr(self, "config_fraction", None)
            out["config_fraction"] = "auto: p/(n_q-p)" if resolved is None else f"{resolved:g} (auto: p/(n_q-p))"
        if self._given_controller is not None:
            given = getattr(self._given_controller, "parameters", None)
            theirs = given() if callable(given) else {}
            for key in CONTROLLER_FIELDS:
                out[key] = str(theirs.get(key, "n/a (custom controller)"))
        return out

    def progress(self) -> dict[str, float]:
        """The counters (see :class:`PlannerBase`) plus :meth:`profile` as ``"<category> time us"`` [µs]."""
        out = super().progress()
        out.update({f"{key} time us": int(round(value * 1e6)) for key, value in self.profile().items()})
        return out

    def profile(self) -> dict[str, float]:
        """:attr:`timing` plus ``"other"``: the planner's own time outside the categories [s]."""
        out = dict(self.timing)
        out["other"] = max(0.0, out["total"] - sum(v for k, v in out.items() if k != "total"))
        return out

    # ----------------------------------------------------------------- lifecycle
    def _setup(self) -> None:
        sysm = self.system
        assert sysm is not None
        self._check_state_size(sysm.dim)  # (a space whose size was not known when the planner was made)
        if self.options.trees > 1 and not self._trees_supported:
            raise PlannerError(
                f"{self.getName()}: trees = {self.options.trees} is not supported by {type(self).__name__} "
                "(its search nodes are indexed beside the tree); use trees = 1"
            )
        if self.controller is None:
            self.controller = KinematicTaskController.from_space_information(
                self.si, self._memo_task, self.options.controller_options(), clearance=self.clearance
            )
        # the controller built here from the SpaceInformation: its commands are already within the control
        # bounds and durations (:meth:`_as_command`)
        self._own_controller = self.controller if self._given_controller is None else None
        self._configuration_command = getattr(self.controller, "configuration_command", None)
        self._window_null_step = getattr(self.controller, "window_null_step", None)
        self._visibility = self.task_visible is not None and self.options.task_visibility
        self._goal_visibility = self.task_visible is not None and (self._visibility or self.options.goal_visibility)
        if self.task_visible is None and (self.options.task_visibility or self.options.goal_visibility):
            ou.OMPL_WARN(
                f"{self.getName()}: task_visibility/goal_visibility is on but the planner has no task_visible "
                "hook (TSRRT(..., task_visible=fn)): every sample goes to its nearest node"
            )
        self._regions = self.options.failure_radius > 0 and self.options.domain_radius > 0
        if self.options.failure_radius > 0 and not self._regions:
            ou.OMPL_WARN(
                f"{self.getName()}: failure_radius is on but domain_radius is 0 (no dynamic domains): failures "
                "are not remembered"
            )
        self._follow_ok = self._follow_applies()
        self._fold_ok = self._fold_applies()
        self._restart_on = self.options.restart_patience > 0
        self._goal_sampled = False  # whether the last task-space sample was a goal point
        self._detouring = False  # whether the running extension is a detour (module docstring, step 4)
        self._metric: StateMetric | None = None
        cf = self.options.config_fraction
        redundancy = max(1, self.task_space.n_q - self.task_dim)
        self.config_fraction = min(0.9, self.task_dim / redundancy) if cf is None else cf
        if self.config_fraction > 0 or self.options.posture_step > 0:
            self._metric = StateMetric(sysm.space)
            low, high, angle = state_bounds(sysm.space)
            self._state_low, self._state_high = low, np.where(angle, math.pi, high)
        self._reset_tree()

    def _reset_tree(self) -> None:
        sysm = self.system
        assert sysm is not None
        self.tree = Tree(sysm.dim, sysm.control_dim, 1024)
        self._first_refusal: str | None = None  # the first refusal's message (a warning when all are)
        self.nn = NearestNeighbors(self.task_dim, None, 1024)
        self.domain = GrowingArray((), 1024)
        self.blocks = GrowingArray((), 1024, dtype=np.int64)  # blocked extensions per node
        # failure regions (module docstring, step 3): source and target centres, and each record's domain radius
        self._fail_from = GrowingArray(self.task_dim, 64)
        self._fail_to = GrowingArray(self.task_dim, 64)
        self._fail_radius = GrowingArray((), 64)
        self.timing = dict.fromkeys(TIMING_KEYS, 0.0)
        self._goal_seen = None
        self._set_aside: tuple[float, Any, Any, Any] | None = None  # the best path of the trees set aside (restarts)
        self._tree_best = math.inf  # the tree's best goal distance at its last progress (restarts)
        self._tree_start = self._progress_at = int(self.stats.get("iterations", 0))
        self._hidden_run = 0  # goal samples in a row that no node of this tree saw (hidden_patience)
        self._forest: list[dict[str, Any] | None] = []  # trees grown in turn (``trees``): None at the active one
        self._active = 0

    # ----------------------------------------------------------------- trees in turn
    #: What each tree of :attr:`forest` has of its own (module docstring, "Restarts"); the rest is the planner's.
    _TREE_ATTRS = (
        "tree",
        "nn",
        "domain",
        "blocks",
        "_fail_from",
        "_fail_to",
        "_fail_radius",
        "_tree_best",
        "_progress_at",
        "_tree_start",
        "_hidden_run",
    )
    #: Whether a subclass keeps no per-node state beyond :data:`_TREE_ATTRS` (``trees > 1`` allowed).
    _trees_supported = True

    @property
    def forest(self) -> list[Tree]:
        """Every tree grown (``trees``; the active one, :attr:`tree`, among them in its place)."""
        if not self._forest:
            return [] if self.tree is None else [self.tree]
        return [self.tree if saved is None else saved["tree"] for saved in self._forest]

    def _switch_tree(self, j: int) -> None:
        """Make tree ``j`` of the forest the active one (its arrays become the planner's; no forest: nothing)."""
        if not self._forest or j == self._active:
            return
        self._forest[self._active] = {a: getattr(self, a) for a in self._TREE_ATTRS}
        saved = self._forest[j]
        assert saved is not None
        for a, value in saved.items():
            setattr(self, a, value)
        self._forest[j] = None
        self._active = j

    def _fresh_tree(self) -> None:
        """Replace the active tree by a new one holding only its roots; the rest of the planner's state stays."""
        roots = np.flatnonzero(self.parent.view < 0)
        starts = [(self.X[i].copy(), self.nn.points[i].copy(), float(self.goal_dist[i])) for i in roots]
        shared = (self.timing, self._goal_seen, self._set_aside, self._first_refusal, self._forest, self._active)
        self._reset_tree()
        self.timing, self._goal_seen, self._set_aside, self._first_refusal, self._forest, self._active = shared
        for x, y, d in starts:
            self._add_node(x, y, -1, None, 0, d)

    def _plant_forest(self) -> None:
        """Grow the other ``trees - 1`` trees from the active tree's roots (the first solve after a clear)."""
        keep = {a: getattr(self, a) for a in self._TREE_ATTRS}
        forest: list[dict[str, Any] | None] = [None]
        for _ in range(self.options.trees - 1):
            self._fresh_tree()
            forest.append({a: getattr(self, a) for a in self._TREE_ATTRS})
        for a, value in keep.items():
            setattr(self, a, value)
        self._forest, self._active = forest, 0

    def _each_tree(self) -> range:
        """The forest's tree indices (``range(1)`` with one tree); :meth:`_switch_tree` to visit each."""
        return range(len(self._forest) or 1)

    # ----------------------------------------------------------------- tree
    def tree_task_points(self) -> FloatArray:
        """The task values of every node ``(n, p)`` (a copy)."""
        return self.nn.points.view.copy()

    def _add_node(self, x: FloatArray, y: FloatArray, parent: int, u: FloatArray | None, k: int, d: float) -> int:
        """Add a node with task value ``y`` (indexed for the task-space search) and an open dynamic domain."""
        node = self._grow(x, parent, u, k, d)
        self.nn.add(y)
        self.domain.append(math.inf)
        self.blocks.append(0)
        if d < RESTART_GAIN * self._tree_best:  # the tree's progress toward the goal (restarts)
            self._tree_best = d
            self._progress_at = int(self.stats["iterations"])
        return node

    # ----------------------------------------------------------------- restarts
    def _stalled(self) -> bool:
        """Whether the tree has made no progress for ``max(restart_patience * 2^k, t)`` iterations (restarts)."""
        since = int(self.stats["iterations"]) - self._progress_at
        least = self.options.restart_patience * 2 ** int(self.stats["restarts"])  # (restarts since the last clear)
        return since > max(least, self._progress_at - self._tree_start)

    def _hidden_stalled(self) -> bool:
        """Count a goal sample that no node saw; whether ``hidden_patience * 2^k`` of them came in a row."""
        self._hidden_run += 1
        patience = self.options.hidden_patience
        return patience > 0 and self._hidden_run >= patience * 2 ** int(self.stats["restarts"])

    def _restart(self) -> None:
        """Set the tree aside (its path nearest the goal kept, if nearer than the kept one) and grow a new one from
        the old tree's roots (module docstring, "Restarts"); the counters and timing go on."""
        tree = self._the_tree()
        node = tree.nearest_to_goal()
        aside = self._set_aside
        if node >= 0 and (aside is None or float(tree.goal_dist[node]) < aside[0]):
            aside = (float(tree.goal_dist[node]), *tree.path_to(node))
        self._fresh_tree()
        self._set_aside = aside
        self.stats["restarts"] += 1

    def _finish_best(self, solution: int) -> Any:
        """:meth:`_finish`, with the path of a tree set aside by a restart when no tree reached the goal and that
        path ends nearer the goal than the current tree's nearest node."""
        aside = self._set_aside
        if solution < 0 and aside is not None:
            node = self._the_tree().nearest_to_goal()
            if node < 0 or float(self.goal_dist[node]) > aside[0]:
                difference, states, controls, steps = aside
                self.add_solution(states, controls, steps, True, difference)
                log.info("%s: approximate solution of a tree set aside, %.4g from the goal", self.getName(), difference)
                return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)
        return self._finish(solution)

    def _nearest(self, y: FloatArray) -> tuple[int, float]:
        """The node nearest to the task value ``y`` and its distance."""
        return self.nn.nearest(y)

    def _nearest_visible(self, y: FloatArray, domain: FloatArray | None = None) -> tuple[int, float, int]:
        """The nearest node whose task value sees ``y``, its distance, and the nearest such node whose
        dynamic domain holds ``y`` (-1 when none; the first -1 when no node sees ``y``).

        The nodes are tested in order of task distance, :data:`VISIBILITY_BATCH` at a time, through the
        ``task_visible`` hook, until a seeing node with a domain holding ``y`` is found (module docstring,
        step 3, "Visibility"); ``domain``: the nodes' domain radii for ``y`` (default their own domains).
        """
        assert self.task_visible is not None
        d = self.nn.distances(y)
        order = np.argsort(d, kind="stable")
        points = self.nn.points.view
        if domain is None:
            domain = self.domain.view
        i_near = i_open = -1
        for start in range(0, len(order), VISIBILITY_BATCH):
            idx = order[start : start + VISIBILITY_BATCH]
            seen = np.asarray(self.task_visible(points[idx], y), dtype=bool).reshape(-1)
            if seen.shape != idx.shape:
                raise PlannerError(
                    f"{self.getName()}: the task_visible hook returned {seen.size} values for {idx.size} task values"
                )
            vis = idx[seen]
            if vis.size:
                if i_near < 0:
                    i_near = int(vis[0])
                held = vis[d[vis] <= domain[vis]]
                if held.size:
                    i_open = int(held[0])
                    break
        return i_near, (float(d[i_near]) if i_near >= 0 else math.inf), i_open

    def _goal_waypoint(
        self, y_goal: FloatArray, i_near: int, d_near: float, i_open: int
    ) -> tuple[FloatArray, int, float, int, FloatArray | None]:
        """A waypoint for the goal sample ``y_goal`` that no node sees (module docstring, step 3, "Goal waypoints").

        Draws ``goal_waypoints`` candidates as the non-goal task samples are drawn (the task sampler, else
        uniformly in the bounds), keeps those that see ``y_goal`` (one call of the hook), and takes the first
        of them that some node sees (:meth:`_nearest_visible`, at most two candidates tried). Returns the
        sample to extend toward, the nearest node that sees it, its distance, the nearest seeing node whose
        domain holds it, and the domains to apply (failure regions), or the arguments unchanged (and the
        goal sample's domains) when no candidate qualifies.
        """
        assert self.task_visible is not None
        rng, k = self.rng, self.options.goal_waypoints
        if self.task_sampler is None:
            C = rng.uniform(self.task_low, self.task_high, size=(k, self.task_dim))
        else:
            C = np.array([np.asarray(self.task_sampler(rng), dtype=float).reshape(-1) for _ in range(k)])
        seen = np.asarray(self.task_visible(C, y_goal), dtype=bool).reshape(-1)
        for c in C[seen][:2]:
            domains = self._domains_for(c) if self._regions else None
            j, d, j_open = self._nearest_visible(c, domains)
            if j >= 0:
                self.stats["goal waypoints"] += 1
                self._goal_sampled = False  # an extension toward a waypoint, not toward the goal
                return c, j, d, j_open, domains
        return y_goal, i_near, d_near, i_open, self._domains_for(y_goal) if self._regions else None

    def _nearest_open(self, y: FloatArray, domain: FloatArray | None = None) -> int:
        """The nearest node whose dynamic domain holds ``y``; -1 if no domain does.

        Asked only for a sample outside the domain of its nearest node (one more vectorised pass
        over the task values): the sample goes to the nearest node that accepts it, so a blocked
        node hands its Voronoi region on instead of taking it out of the search. ``domain``: the
        nodes' domain radii for ``y`` (default their own domains; :meth:`_domains_for`).
        """
        d = self.nn.distances(y)
        d[d > (self.domain.view if domain is None else domain)] = math.inf
        i = int(np.argmin(d))
        return i if math.isfinite(d[i]) else -1

    def _blocked(self, node: int) -> None:
        """A failed extension from ``node``: an open domain becomes ``domain_radius``, a shrunk one halves."""
        self.blocks.view[node] += 1
        radius = self.options.domain_radius
        if radius > 0:
            r = float(self.domain.view[node])
            self.domain.view[node] = radius if math.isinf(r) else r / DOMAIN_FACTOR

    def _extended(self, node: int) -> None:
        """An extension from ``node`` added a node: its shrunk domain doubles (open again above 16 radii)."""
        r = float(self.domain.view[node])
        if math.isfinite(r):
            r *= DOMAIN_FACTOR
            self.domain.view[node] = math.inf if r > 16 * self.options.domain_radius else r

    def _domains_for(self, y: FloatArray) -> FloatArray | None:
        """The nodes' domain radii for the sample ``y`` with the failure regions (module docstring, step 3).

        ``min(domain_j, r_k)`` over the records ``k`` whose target holds ``y`` (``||y - b_k|| <= rho``)
        and whose source holds node ``j``'s task value (``||y_j - a_k|| <= rho`` and, with a ``task_visible``
        hook, the segment from ``y_j`` to ``a_k`` free); None when no record's target holds ``y`` (the nodes'
        own domains apply).
        """
        if not (self._regions and self._fail_to.size):
            return None
        rho2 = self.options.failure_radius**2
        to = self._fail_to.view - y
        near = np.flatnonzero((np.einsum("ij,ij->i", to, to) <= rho2) & np.isfinite(self._fail_radius.view))
        if not near.size:  # (an open record bounds nothing)
            return None
        Y = self.nn.points.view
        centres = self._fail_from.view[near]
        src = Y[:, None, :] - centres[None, :, :]  # (n, m, p)
        inside = np.einsum("ijk,ijk->ij", src, src) <= rho2
        if self.task_visible is not None:  # a source holds only the nodes that see its centre
            for k in range(len(near)):
                idx = np.flatnonzero(inside[:, k])
                if idx.size:
                    seen = np.asarray(self.task_visible(Y[idx], centres[k]), dtype=bool).reshape(-1)
                    if seen.shape != idx.shape:
                        raise PlannerError(
                            f"{self.getName()}: the task_visible hook returned {seen.size} values for {idx.size} "
                            "task values"
                        )
                    inside[idx[~seen], k] = False
        radii = np.where(inside, self._fail_radius.view[near][None, :], math.inf).min(axis=1)
        return np.minimum(self.domain.view, radii)

    def _region_records(self, a: FloatArray, b: FloatArray) -> NDArray[np.intp]:
        """The records whose source holds ``a`` and whose target holds ``b``, the nearest (larger distance) first."""
        rho2 = self.options.failure_radius**2
        da, db = self._fail_from.view - a, self._fail_to.view - b
        worst = np.maximum(np.einsum("ij,ij->i", da, da), np.einsum("ij,ij->i", db, db))
        hits = np.flatnonzero(worst <= rho2)
        return hits[np.argsort(worst[hits], kind="stable")]

    def _region_failed(self, node: int, y: FloatArray) -> None:
        """An extension from ``node`` toward ``y`` failed: its failure region's radius shrinks (or a record starts)."""
        a = self.nn.points[node]
        self.stats["region failures"] += 1
        hits = self._region_records(a, y)
        if not hits.size:
            self._fail_from.append(a)
            self._fail_to.append(y)
            self._fail_radius.append(self.options.domain_radius)
            return
        k = int(hits[0])
        r = float(self._fail_radius.view[k])
        self._fail_radius.view[k] = self.options.domain_radius if math.isinf(r) else r / DOMAIN_FACTOR

    def _region_judged(self, start: int, end: int, y: FloatArray) -> None:
        """An extension from ``start`` toward ``y`` added nodes and ended at ``end``: a success of the start's
        regions if ``end`` holds ``y`` (its own domain and the failure regions), else a failure.

        An extension that slides a hand along the obstacle it is pressed against adds a node (its first steps
        are valid) and ends among the nodes whose regions are shut for ``y``: for the region it failed, and a
        node that keeps doing so must stop winning ``y``'s region as a node whose extensions are blocked does.
        """
        domains = self._domains_for(y)
        held = float(self.domain[end]) if domains is None else float(domains[end])
        gap = self.nn.points[end] - y
        if math.sqrt(float(gap @ gap)) <= held:
            self._region_extended(start, y)
        else:
            self._region_failed(start, y)

    def _region_extended(self, node: int, y: FloatArray) -> None:
        """An extension from ``node`` toward ``y`` added a node: the records holding both double their radii."""
        hits = self._region_records(self.nn.points[node], y)
        if hits.size:
            r = self._fail_radius.view[hits] * DOMAIN_FACTOR
            r[r > 16 * self.options.domain_radius] = math.inf
            self._fail_radius.view[hits] = r

    # ----------------------------------------------------------------- goal
    def _goal_functions(self, goal: Any) -> tuple[Callable[[FloatArray, FloatArray], float], float]:
        """``dist(x, y)`` to the goal and its threshold; also chooses the goal point's source.

        The source is the first of the module docstring's "Goals" (a) ``options.goal_point``, (b) a
        ``TaskRegionGoal`` on the planner's task space, (c) a sampleable goal's samples projected
        by the task space; with none of them (and ``goal_bias > 0``) a warning goes to OMPL's log,
        once per goal.
        """
        from ompl_taskspace.core.goals import TaskRegionGoal

        if not isinstance(goal, ob.GoalRegion):
            raise PlannerError(
                f"{self.getName()}: the goal is a {type(goal).__name__}; TSRRT needs an ompl.base.GoalRegion "
                "(distanceGoal + threshold), e.g. ompl_taskspace.spaces.task_goal.TaskSpaceGoal or "
                "ompl_taskspace.core.goals.StateRegionGoal"
            )
        threshold = float(goal.getThreshold())
        self._goal_center: FloatArray | None = None
        self._goal_radius = 0.0
        self._goal_state_sampler: Any = None
        # the goal states the configuration-space steps are biased toward (module docstring, step 1)
        sampleable = isinstance(goal, ob.GoalSampleableRegion) and goal.maxSampleCount() > 0
        self._config_goal_sampler: Any = goal if sampleable else None
        same_space = isinstance(goal, TaskRegionGoal) and goal.task_space is self.task_space
        self.goal_point_source = "none"
        if self.options.goal_point is not None:
            self._goal_center = np.asarray(self.options.goal_point, dtype=float)
            self.goal_point_source = "option"
        elif same_space:
            self._goal_center = np.asarray(goal.center, dtype=float).reshape(-1)
            self._goal_radius = float(goal.radius)
            self.goal_point_source = "goal region"
        elif isinstance(goal, ob.GoalSampleableRegion) and goal.maxSampleCount() > 0:
            self._goal_state_sampler = goal
            self.goal_point_source = "goal samples"
        elif self.options.goal_bias > 0 and goal is not self._goal_warned:
            self._goal_warned = goal
            why = (
                "its TaskRegionGoal is on another task space than the planner's"
                if isinstance(goal, TaskRegionGoal)
                else f"a {type(goal).__name__} gives no task-space point and cannot be sampled"
            )
            ou.OMPL_WARN(
                f"{self.getName()}: the goal bias is off: {why}; give the goal point with "
                "TSRRTOptions(goal_point=...), or use a TaskSpaceGoal on the planner's task space or a "
                "sampleable goal (ob.GoalSampleableRegion)"
            )
        if same_space and goal.max_speed is None:
            center_y = goal.center

            def task_dist(x: FloatArray, y: FloatArray) -> float:
                d = y - center_y
                return math.sqrt(float(d @ d))

            return task_dist, threshold
        by_state = self.goal_distance_fn()
        return (lambda x, y: by_state(x)), threshold

    def _remeasure(self) -> bool:
        """Every node's goal distance against the goal as it is now (at each solve); whether any changed."""
        dist = self._dist
        X, Y = self.X.view, self.nn.points.view
        fresh = np.array([dist(X[i], Y[i]) for i in range(len(X))], dtype=float)
        changed = not np.array_equal(fresh, self.goal_dist.view)
        if changed:
            self.goal_dist.view[:] = fresh
        return changed

    def _sample_task(self) -> FloatArray:
        """A task-space sample: a goal point with probability ``goal_bias``, else uniform in the bounds.

        Sets :attr:`_goal_sampled` (whether the sample is a goal point: only an extension toward one
        may follow the leader).
        """
        rng = self.rng
        self._goal_sampled = True
        if self.options.goal_bias > 0 and rng.random() < self.options.goal_bias:
            if self._goal_center is not None:
                self.stats["goal samples"] += 1
                direction = rng.normal(size=self.task_dim)
                direction /= np.linalg.norm(direction) or 1.0
                return self._goal_center + direction * self._goal_radius * rng.random() ** (1.0 / self.task_dim)
            if self._goal_state_sampler is not None:
                self.stats["goal samples"] += 1
                sysm = self.system
                assert sysm is not None
                self._goal_state_sampler.sampleGoal(self._scratch)
                return np.asarray(self._memo_task.project(sysm.read(self._scratch)), dtype=float)
        self._goal_sampled = False
        self.stats["task-space samples"] += 1
        if self.task_sampler is None:
            return rng.uniform(self.task_low, self.task_high)
        y = np.asarray(self.task_sampler(rng), dtype=float).reshape(-1)
        if y.shape != (self.task_dim,) or not np.all(np.isfinite(y)):
            raise PlannerError(
                f"{self.getName()}: the task sampler returned {y.tolist()}; it must return {self.task_dim} finite "
                "task-space values"
            )
        return y

    # ----------------------------------------------------------------- solve
    def _solve(self, ptc: Any) -> Any:
        t_start = time.perf_counter()
        sysm = self.system
        assert sysm is not None
        goal = self._start_solve()
        if goal is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_GOAL)
        self._scratch = sysm.space.allocState()
        dist, threshold = self._goal_functions(goal)
        self._dist, self._threshold = dist, threshold
        # a tree grown before this solve is measured again: a new goal (ss.setGoal), or the same goal object
        # changed in place (GoalState.setState, GoalStates.addState, a user's own region), makes its distances stale
        new_goal, self._goal_seen = goal is not self._goal_seen, goal
        for j in self._each_tree():
            self._switch_tree(j)
            changed = self._remeasure() if self.tree_size else False
            if changed or new_goal:
                self._set_aside, self._tree_best = None, math.inf  # (measured against the old goal)
        project = self._memo_task.project
        new_starts = [(x0, np.asarray(project(x0), dtype=float)) for x0 in self.new_start_states()]
        for j in self._each_tree():  # every tree grows from every start
            self._switch_tree(j)
            for x0, y0 in new_starts:
                self._add_node(x0, y0, -1, None, 0, dist(x0, y0))
        if self.tree_size == 0:
            log.error("%s: there are no valid initial states", self.getName())
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        if self.options.trees > 1 and not self._forest:
            self._plant_forest()
        log.info("%s: starting planning with %d states already in the tree", self.getName(), self.tree_size)
        solution = self._first_in_goal()
        rng = self.rng
        timing = self.timing
        turns = len(self._forest)
        while solution < 0 and not ptc():
            self.stats["iterations"] += 1
            if turns:  # trees in turn (module docstring, "Restarts")
                self._switch_tree(self.stats["iterations"] % turns)
            if self._restart_on and self._stalled():  # no progress for long: a new tree (module docstring)
                self._restart()
            if self.config_fraction > 0 and rng.random() < self.config_fraction:
                solution = self._configuration_iteration()
                continue
            y_rand = self._sample_task()
            t0 = time.perf_counter()
            i_open = None
            domains = self._domains_for(y_rand) if self._regions else None  # None: the nodes' own domains
            if self._visibility or (self._goal_visibility and self._goal_sampled):  # the nearest node that sees it
                i_near, d_near, i_open = self._nearest_visible(y_rand, domains)
                if i_near < 0 and self._goal_sampled and self.options.goal_waypoints > 0:  # a point that sees it
                    y_rand, i_near, d_near, i_open, domains = self._goal_waypoint(y_rand, i_near, d_near, i_open)
                if i_near < 0:  # no node sees it: the sample is dropped
                    timing["nearest neighbour"] += time.perf_counter() - t0
                    self.stats["hidden samples"] += 1
                    if self._goal_sampled and self._hidden_stalled():  # the goal long out of every hand's sight
                        self._restart()
                    continue
                if self._goal_sampled:
                    self._hidden_run = 0
            else:
                i_near, d_near = self._nearest(y_rand)
            timing["nearest neighbour"] += time.perf_counter() - t0
            self.stats["nearest-neighbour queries"] += 1
            if d_near > (self.domain[i_near] if domains is None else domains[i_near]):
                t0 = time.perf_counter()
                if domains is not None and d_near <= self.domain[i_near]:  # its own domain holds it, a region not
                    self.stats["region-held samples"] += 1
                if i_open is None:
                    i_open = self._nearest_open(y_rand, domains)
                timing["nearest neighbour"] += time.perf_counter() - t0
                if i_open < 0:  # no domain holds the sample: another posture for the nearest node
                    self.stats["rejected samples"] += 1
                    solution = self._posture_move(i_near)
                    continue
                self.stats["reassigned samples"] += 1
                i_near = i_open
            solution = self._extend(i_near, y_rand, ptc)
        if solution < 0 and self._forest:
            self._nearest_tree()
        status = self._finish_best(solution)
        timing["total"] += time.perf_counter() - t_start
        self._sync_counters()
        commands = self.stats["controller commands"]
        if commands and self.stats["controller refusals"] >= commands:
            log.warning(
                "%s: the controller refused all %d of its commands%s",
                self.getName(),
                commands,
                f" (the first: {self._first_refusal})" if self._first_refusal else "",
            )
        if self._forest:
            log.info(
                "%s: created %d states in %d trees (%d iterations)",
                self.getName(),
                sum(len(t) for t in self.forest),
                len(self._forest),
                self.stats["iterations"],
            )
        else:
            log.info("%s: created %d states (%d iterations)", self.getName(), self.tree_size, self.stats["iterations"])
        return status

    def _first_in_goal(self) -> int:
        """The first node in the goal (of the first tree holding one, made the active tree), or -1."""
        for j in self._each_tree():
            self._switch_tree(j)
            hits = np.flatnonzero(self.goal_dist.view <= self._threshold)
            if hits.size:
                return int(hits[0])
        return -1

    def _nearest_tree(self) -> None:
        """Make the tree whose motions end nearest the goal the active one (an unsolved forest's answer)."""
        best, best_j = math.inf, self._active
        for j in self._each_tree():
            self._switch_tree(j)
            node = self._the_tree().nearest_to_goal()
            if node >= 0 and float(self.goal_dist[node]) < best:
                best, best_j = float(self.goal_dist[node]), j
        self._switch_tree(best_j)

    def _sync_counters(self) -> None:
        assert self.system is not None
        self.stats["propagations"] = self.system.propagations
        self.stats["collision checks"] = self.system.validity_checks

    def _command(self, x: FloatArray, target: FloatArray, controller: Any = None) -> Command | None:
        """The command of ``controller`` (default the planner's) at ``x`` toward ``target``; None if refused."""
        sysm = self.system
        assert sysm is not None
        t0 = time.perf_counter()
        self.stats["controller commands"] += 1
        try:
            given = self.controller if controller is None else controller
            cmd = self._as_command(given(x, target), given)
        except ControllerError as exc:  # the controller refuses (e.g. a rank condition fails)
            self.stats["controller refusals"] += 1
            if self._first_refusal is None:
                self._first_refusal = str(exc)
                log.info("%s: the controller refused a command: %s", self.getName(), exc)
            cmd = None
        self.timing["controller"] += time.perf_counter() - t0
        return cmd  # finite: _as_command returns no other

    def _as_command(self, result: Any, controller: Any) -> Command:
        """What ``controller`` returned as a command clipped to the control bounds and durations.

        A finite :class:`Command` of the planner's own kinematic controller is returned as it is: that
        controller was built from the SpaceInformation's control bounds and durations and clips its commands
        to them itself (``command_for_step``), so :func:`as_command` would return the same values.
        """
        if controller is self._own_controller and type(result) is Command and np.isfinite(result.control).all():
            return result
        sysm = self.system
        assert sysm is not None
        try:
            return as_command(
                result,
                sysm.min_steps,
                sysm.control_dim,
                sysm.control_low,
                sysm.control_high,
                sysm.min_steps,
                sysm.max_steps,
                f"{self.getName()}'s controller {type(controller).__name__}",
            )
        except MalformedCommandError as exc:  # no command at all: the controller's defect, not a refusal
            raise PlannerError(f"{exc} (no command at all: the planner stops)") from exc

    def _extension_command(self, node: int, x: FloatArray, target: FloatArray) -> Command | None:
        """The command an extension applies at its node ``node`` (state ``x``) toward ``target``."""
        return self._command(x, target)

    def _window_start(self) -> int:
        """The first joint of a random joint window: the last ``L`` joints, ``L`` uniform in ``p+1 .. n_q``."""
        n_q = self.task_space.n_q
        if n_q <= self.task_dim + 1:
            return 0
        return n_q - int(self.rng.integers(self.task_dim + 1, n_q + 1))

    def _extension_window(self) -> int | None:
        """The first joint of an extension's joint window, or None (the controller's commands)."""
        if self._configuration_command is None or self.options.window_fraction <= 0:
            return None
        if self.rng.random() >= self.options.window_fraction:
            return None
        self.stats["window extensions"] += 1
        return self._window_start()

    def _follow_applies(self) -> bool:
        """Whether follow-the-leader commands run: the option, ``configuration_command`` and a planar chain's Jacobian."""
        if self.options.follow_fraction <= 0 or self._configuration_command is None:
            return False
        ok = self._planar_chain_jacobian()
        if not ok:
            log.info(
                "%s: follow-the-leader commands are off: the task Jacobian is not a planar revolute chain's",
                self.getName(),
            )
        return ok

    def _planar_chain_jacobian(self) -> bool:
        """Whether the task Jacobian is that of a planar chain of revolute joints ordered from its base.

        A planar position task (``p = 2``) of a chain of revolute joints ordered from its base has the
        Jacobian columns ``J_j = perp(y - p_j)`` (``perp`` the rotation by +90 degrees, ``p_j`` joint
        ``j``'s position): the joint positions ``p_j = y - perp^-1(J_j)`` and the link vectors
        ``p_{j+1} - p_j = perp^-1(J_j - J_{j+1})`` (``J_{n_q} = 0``) are in the Jacobian. Checked at two
        fixed states of the joint bounds: the base ``p_0`` and every link length must be the same at both
        (relative ``1e-6`` of the chain's length); with another task space or robot the commands are off.
        """
        n_q = self.task_space.n_q
        if self.task_dim != 2 or n_q < 3:
            return False
        sysm = self.system
        assert sysm is not None
        try:
            low, high, angle = state_bounds(sysm.space)
        except ControllerError:
            return False
        low, high = np.where(angle, -math.pi, low), np.where(angle, math.pi, high)
        local = np.random.default_rng(0)  # fixed states; the planner's own stream is not touched
        found = []
        for _ in range(2):
            x = local.uniform(np.maximum(low, -math.pi), np.minimum(high, math.pi))
            try:
                J = np.asarray(self.task_space.jacobian(x), dtype=float)
                y = np.asarray(self.task_space.project(x), dtype=float).reshape(-1)
            except Exception:  # noqa: BLE001 - a task space that cannot evaluate there: no check, no commands
                return False
            if J.shape != (2, n_q) or not (np.all(np.isfinite(J)) and np.all(np.isfinite(y))):
                return False
            links = np.linalg.norm(J - np.concatenate([J[:, 1:], np.zeros((2, 1))], axis=1), axis=0)
            found.append((y - np.array([J[1, 0], -J[0, 0]]), links))
        scale = float(found[0][1].sum())
        ok = scale > 0 and bool(np.all(found[0][1] > 1e-9 * scale))
        return ok and all(np.allclose(a, b, rtol=0.0, atol=1e-6 * scale) for a, b in zip(*found, strict=True))

    def _follow_window(self) -> int | None:
        """The first joint of the follow-the-leader window a blocked command is retried with, or None.

        Only in an extension toward a goal sample, with probability ``follow_fraction`` (no random
        draw at 1); the window is the last ``L`` joints, ``L`` uniform in
        ``p + 1 .. min(n_q, follow_joints)``.
        """
        fraction = self.options.follow_fraction
        if not (self._follow_ok and self._goal_sampled) or (fraction < 1 and self.rng.random() >= fraction):
            return None
        self.stats["follow extensions"] += 1
        n_q = self.task_space.n_q
        top = min(n_q, self.options.follow_joints)
        return n_q - int(self.rng.integers(self.task_dim + 1, top + 1))

    def _follow_command(self, x: FloatArray, target: FloatArray, first: int) -> Command | None:
        """A follow-the-leader command: the joints ``first ..`` move, the hand toward ``target``, each
        joint of the window along the link ahead of it; None if the controller refuses.

        With the window's Jacobian columns ``K_a = J_{first + a}`` (``a = 0 .. L-1``) the link vectors
        are ``c_a = K_a - K_{a+1}`` rotated by -90 degrees (``K_L = 0``; :meth:`_planar_chain_jacobian`),
        ``u_a`` their directions, and a joint motion ``dq`` moves the window's joint ``b`` by
        ``V_b dq`` with ``V_b[:, a] = K_a - K_b`` for ``a < b`` (0 else), the hand by ``K dq``.
        ``dq`` minimises ``sum_b |V_b dq - s u_b|^2 + mu |dq|^2`` (``b = 1 .. L-1``) subject to
        ``K dq = dy``, with ``dy = target - h(x)`` shortened to ``s = min(|dy|, mean link length)``
        and ``mu = 1e-6`` of the normal matrix's mean diagonal: the hand moves by ``dy`` (to first
        order, as the J⁺ step moves it) and, among the joint motions that do so, every joint behind
        it advances ``s`` along its own link, the path of the link ahead, as well as it can (follow
        the leader). With the window's first joint held the chain cannot follow exactly (its length
        is fixed); the least squares shares the error out, which bends the chain where it has room
        and slides it along itself near the hand. The constraint is solved with the multipliers
        ``lam`` of the system ``[[A, K^T], [K, -d I]] [dq; lam] = [M^T r; dy]`` (``A = M^T M + mu I``,
        ``M`` and ``r`` the stacked ``V_b`` and ``s u_b``), ``d`` the kinematic controller's
        singularity damping ``max(0, (eps s_max)^2 - s_min^2)`` of ``K K^T``.
        """
        assert self._configuration_command is not None
        t0 = time.perf_counter()
        self.stats["controller commands"] += 1
        cmd: Command | None = None
        try:
            n_q = self.task_space.n_q
            K = np.asarray(self._memo_task.jacobian(x), dtype=float)[:, first:n_q]
            L = K.shape[1]
            dy = np.asarray(target, dtype=float) - self._memo_task.project(x)
            c = K - np.concatenate([K[:, 1:], np.zeros((2, 1))], axis=1)
            lengths = np.linalg.norm(c, axis=0)
            s_req = float(np.linalg.norm(dy))
            s = min(s_req, float(lengths.mean()))
            if s_req > 0 and np.all(lengths > 0):
                dy = dy * (s / s_req)
                u = np.stack([c[1], -c[0]]) / lengths  # link directions (2, L)
                # V[:, b, a] = K_a - K_b for a < b: the window joints' motion, rows b = 1 .. L-1
                V = (K[:, None, :] - K[:, :, None]) * np.tri(L, L, -1)[None]
                M = V[:, 1:, :].transpose(1, 0, 2).reshape(2 * (L - 1), L)
                rhs = (s * u[:, 1:]).T.reshape(-1)
                A = M.T @ M
                A[np.diag_indices(L)] += 1e-6 * float(np.trace(A)) / L + 1e-300
                w = np.linalg.eigvalsh(K @ K.T)
                eps = self.options.damping
                damp = max(0.0, eps * eps * float(w[-1]) - float(w[0])) + 1e-12 * float(w[-1]) + 1e-300
                kkt = np.block([[A, K.T], [K, -damp * np.eye(2)]])
                dq = np.linalg.solve(kkt, np.concatenate([M.T @ rhs, dy]))[:L]
                x_target = np.array(x, dtype=float)
                x_target[first:n_q] += dq
                if np.all(np.isfinite(x_target)):
                    cmd = self._as_command(self._configuration_command(x, x_target), self.controller)
        except (ControllerError, np.linalg.LinAlgError):
            cmd = None
        if cmd is None:
            self.stats["controller refusals"] += 1
        self.timing["controller"] += time.perf_counter() - t0
        return cmd

    def _fold_applies(self) -> bool:
        """Whether fold moves run: the option, ``configuration_command`` and a planar chain's Jacobian."""
        if max(self.options.fold_fraction, self.options.fold_on_block) <= 0 or self._configuration_command is None:
            return False
        ok = self._planar_chain_jacobian()
        if not ok:
            log.info("%s: fold moves are off: the task Jacobian is not a planar revolute chain's", self.getName())
        else:
            self._fold_angle = state_bounds(self.system.space)[2]  # type: ignore[union-attr]
        return ok

    def _fold_move(self, node: int) -> int | None:
        """A fold move from ``node``: link ``a`` taken out of the chain, a link added straight at the hand.

        ``a`` is the first joint of a random joint window (:meth:`_window_start`), at most ``n_q - 3``.
        With the relative joint angles ``q`` the target posture is
        ``q'_a = q_a + q_{a+1}``, ``q'_j = q_{j+1}`` (``a < j < n_q - 1``), ``q'_{n_q-1} = 0``: in absolute
        link angles ``theta'_j = theta_{j+1}`` for ``a <= j < n_q - 1`` and ``theta'_{n_q-1} = theta_{n_q-1}``.
        So the chain beyond joint ``a`` keeps its shape and is translated back by link ``a``'s vector
        ``-l_a e(theta_a)`` (exactly, for equal link lengths), and the hand, after it, advances one link
        along its own heading: it moves by ``l (e(theta_{n_q-1}) - e(theta_a))``, twice a link's length
        along its heading where the chain has turned back (a U-turn between ``a`` and the hand), nothing
        where the chain is straight. A step toward that posture is taken as a configuration-space step
        (:meth:`_configuration_step`, the controller's ``configuration_command``: the joints straight
        toward ``q'``, its valid prefix kept); a bounded joint is clipped to its bounds, a wrapping one
        wrapped. Blocked at its first step, the node's domain shrinks as after a blocked posture move.
        Returns the index of a goal node or -1; None, and no step, where the target is the node's own
        posture (to within 1e-9 rad: the chain straight from ``a`` to the hand), for the posture move
        to be made instead.
        """
        size = self.tree_size
        x = self.X[node].copy()
        n_q = self.task_space.n_q
        a = min(self._window_start(), n_q - 3)
        q = x[:n_q]
        target = x.copy()
        target[a] = q[a] + q[a + 1]
        target[a + 1 : n_q - 1] = q[a + 2 : n_q]
        target[n_q - 1] = 0.0
        angle = self._fold_angle[:n_q]
        tq = target[:n_q]
        tq[angle] = np.remainder(tq[angle] + math.pi, 2 * math.pi) - math.pi
        np.clip(tq, self._state_low[:n_q], self._state_high[:n_q], out=tq)
        if not float(np.max(np.abs(tq - q))) > 1e-9:
            return None
        self.stats["fold moves"] += 1
        new = self._configuration_step(node, x, target)
        if new < 0 and self.tree_size == size:  # blocked: a failure of the node
            self._blocked(node)
        return new

    def _narrower_window(self, first: int | None) -> int | None:
        """The window a blocked command is retried with: the last half of the joints it moved; None: none.

        A command of the window ``first .. n_q`` (``None``: every joint) is retried with the window
        ``first + (n_q - first) // 2 .. n_q`` while that keeps more than ``p + 1`` joints (and only
        with a controller that has ``configuration_command``).
        """
        if self._configuration_command is None:
            return None
        n_q = self.task_space.n_q
        start = 0 if first is None else first
        narrower = start + (n_q - start) // 2
        return narrower if n_q - narrower > self.task_dim + 1 else None

    def _window_command(self, x: FloatArray, target: FloatArray, first: int) -> Command | None:
        """A command moving only the joints ``first ..`` so that the task value goes to ``target``.

        ``dq_w = J_w^T (J_w J_w^T + lam^2 I)^-1 (target - h(x))`` with ``J_w`` the task Jacobian's
        columns ``first ..`` (the other joints held), damped as the kinematic controller damps
        (``lam^2 = max(0, (eps s_max)^2 - s_min^2)``, ``eps = damping``), plus, for a controller
        with ``window_null_step(x_pred, J_w, first)`` (the kinematic one with ``null_space =
        "clearance"``; None for its other objectives), that null-space step of the window taken at
        ``x_pred = x + dq_w``; executed by the controller's ``configuration_command`` (its velocity
        bounds and durations); None if the controller refuses.
        """
        assert self._configuration_command is not None
        t0 = time.perf_counter()
        self.stats["controller commands"] += 1
        try:
            n_q = self.task_space.n_q
            J = np.asarray(self._memo_task.jacobian(x), dtype=float)[:, first:n_q]
            dy = np.asarray(target, dtype=float) - self._memo_task.project(x)
            A = J @ J.T
            w = _eigvalsh(A)
            eps = self.options.damping
            lam2 = max(0.0, eps * eps * float(w[-1]) - float(w[0]))
            x_target = np.array(x, dtype=float)
            x_target[first:n_q] += J.T @ _solve(A + (lam2 + 1e-300) * _eye(len(A)), dy)
            if self._window_null_step is not None:  # the controller's null-space objective over the window
                z = self._window_null_step(x_target, J, first)  # at where the window's task step leads
                if z is not None:
                    x_target[first:n_q] += z
            cmd: Command | None = None
            if np.all(np.isfinite(x_target)):
                cmd = self._as_command(self._configuration_command(x, x_target), self.controller)
        except ControllerError:
            cmd = None
        if cmd is None:
            self.stats["controller refusals"] += 1
        self.timing["controller"] += time.perf_counter() - t0
        return cmd

    def _state_ok(self, x: FloatArray) -> bool:
        """Whether a propagated state may join the tree: the system's validity (subclasses add their own bounds)."""
        return bool(self.system.is_valid(x))  # type: ignore[union-attr]

    def _propagate_while_valid(self, x: FloatArray, u: FloatArray, steps: int) -> tuple[FloatArray, int]:
        """The last valid state of ``steps`` propagation steps under ``u`` and how many were valid."""
        sysm = self.system
        assert sysm is not None
        propagate, state_ok, clock = sysm.propagate, self._state_ok, time.perf_counter
        t_prop = t_valid = 0.0
        k = 0
        while k < steps:
            t0 = clock()
            x1 = propagate(x, u)
            t1 = clock()
            ok = state_ok(x1)
            t_prop += t1 - t0
            t_valid += clock() - t1
            if not ok:
                break
            x = x1
            k += 1
        timing = self.timing
        timing["propagation"] += t_prop
        timing["validity"] += t_valid
        return x, k

    def _extend(self, i_near: int, y_rand: FloatArray, ptc: Any) -> int:
        """Extend node ``i_near`` toward the task value ``y_rand``; the index of a goal node or -1."""
        sysm = self.system
        assert sysm is not None
        opts = self.options
        timing = self.timing
        project = self._memo_task.project
        x = self.X[i_near].copy()
        y = self.nn.points[i_near].copy()
        node = i_near
        step = math.inf if opts.task_step is None else opts.task_step  # inf: toward y_rand itself
        arrived = opts.arrival_distance()
        first = self._extension_window()  # None: the controller's own (all-joint) commands
        follow = False  # whether the commands follow the leader (after a block toward the goal)
        retries = 0
        for c in range(opts.max_extension_steps):
            if c > 0 and ptc():
                break
            delta = y_rand - y
            gap = math.sqrt(float(delta @ delta))
            if gap <= arrived:
                break
            target = y + delta * min(1.0, step / gap) if gap > step else y_rand
            if follow and first is not None:
                cmd = self._follow_command(x, target, first)
            elif first is None:
                cmd = self._extension_command(node, x, target)
            else:
                cmd = self._window_command(x, target, first)
            if cmd is None:
                break
            x_new, k = self._propagate_while_valid(x, cmd.control, cmd.steps)
            if k < sysm.min_steps:
                self.stats["blocked commands"] += 1
                if not follow:
                    window = self._follow_window()
                    if window is not None:  # toward the goal: the same step, the chain following its hand
                        follow, first = True, window
                        continue
                limit = opts.window_retries
                narrower = self._narrower_window(first) if limit is None or retries < limit else None
                if narrower is not None:  # hold the front half of the moved joints, try again
                    self.stats["window retries"] += 1
                    retries += 1
                    first = narrower
                    continue
                self._blocked(node)
                if node == i_near:  # blocked where the sample chose: a detour or another posture there
                    if self._regions and not self._detouring:
                        self._region_failed(node, y_rand)
                    return self._failed_at(node, ptc)
                break
            t0 = time.perf_counter()
            y_new = np.asarray(project(x_new), dtype=float)
            t1 = time.perf_counter()
            d = self._dist(x_new, y_new)
            timing["task projection"] += t1 - t0
            timing["goal"] += time.perf_counter() - t1
            if d > self._threshold and opts.min_progress > 0:
                rest = y_rand - y_new
                if gap - math.sqrt(float(rest @ rest)) < opts.min_progress * min(step, gap):
                    # no progress toward the sample (a reach limit, a singular posture): a node
                    # here would duplicate its parent (the parent's domain is left alone)
                    self.stats["stalled commands"] += 1
                    if node == i_near:  # stalled where the sample chose: a failure there, a detour or posture
                        self._blocked(node)
                        if self._regions and not self._detouring:
                            self._region_failed(node, y_rand)
                        return self._failed_at(node, ptc)
                    break
            parent, node = node, self._add_node(x_new, y_new, node, cmd.control, k, d)
            if parent == i_near:
                self._extended(parent)
            if d <= self._threshold:
                return node
            if k < cmd.steps:
                break  # truncated by an obstacle
            x, y = x_new, y_new
        if node != i_near and self._regions and not self._detouring:
            self._region_judged(i_near, node, y_rand)
        return -1

    def _failed_at(self, node: int, ptc: Any) -> int:
        """What follows an extension that failed at the node its sample chose: a detour or a posture move.

        With probability ``detour_fraction`` (no random draw at 0) a *detour*: an extension from
        ``node`` toward ``y_node + l u``, ``u`` a uniformly random unit vector of the task space and
        ``l`` the detour length (``task_step``; ``domain_radius`` without a task step), made with the
        same commands as any extension (joint windows, window retries; never following the leader,
        the target not being a goal sample). A detour that fails in its turn makes the posture move
        (no detour of a detour). Else, and always when the detour length is 0, the posture move
        (:meth:`_posture_move`). Returns the index of a goal node or -1.
        """
        opts = self.options
        length = opts.domain_radius if opts.task_step is None else opts.task_step
        if opts.detour_fraction <= 0 or self._detouring or not length > 0:
            return self._posture_move(node)
        if opts.detour_fraction < 1 and self.rng.random() >= opts.detour_fraction:
            return self._posture_move(node)
        self.stats["detours"] += 1
        u = self.rng.normal(size=self.task_dim)
        u /= np.linalg.norm(u) or 1.0
        target = self.nn.points[node] + length * u
        self._detouring, goal_sampled, self._goal_sampled = True, self._goal_sampled, False
        try:
            return self._extend(node, target, ptc)
        finally:
            self._detouring, self._goal_sampled = False, goal_sampled

    def _configuration_iteration(self) -> int:
        """One configuration-space RRT step (see the module docstring); a goal node or -1."""
        sysm = self.system
        assert sysm is not None and self._metric is not None
        rng = self.rng
        self.stats["configuration-space samples"] += 1
        sampler = self._config_goal_sampler
        if sampler is not None and rng.random() < self.options.goal_bias:  # a goal state, as control::RRT's bias
            sampler.sampleGoal(self._scratch)
            x_rand = np.asarray(sysm.read(self._scratch), dtype=float)
            self.stats["configuration-space goal samples"] += 1
        else:
            x_rand = rng.uniform(self._state_low, self._state_high)
        t0 = time.perf_counter()
        d_all = self._metric.distance(self.X.view, x_rand)
        i_near = int(np.argmin(d_all))
        self.timing["nearest neighbour"] += time.perf_counter() - t0
        self.stats["nearest-neighbour queries"] += 1
        x = self.X[i_near].copy()
        gap = float(d_all[i_near])
        if gap > self.options.config_step:  # step toward x_rand by config_step (angles the short way)
            x_rand = x + self._metric.difference(x_rand, x) * (self.options.config_step / gap)
        return self._configuration_step(i_near, x, x_rand)

    def _configuration_step(self, parent: int, x: FloatArray, x_target: FloatArray) -> int:
        """A step from node ``parent`` (state ``x``) toward ``x_target`` by the controller's
        ``configuration_command`` (a random control without one), kept as a node if its first
        propagation step is valid; the index of a goal node or -1."""
        sysm = self.system
        assert sysm is not None
        rng = self.rng
        cmd: Command
        if self._configuration_command is not None:
            t0 = time.perf_counter()
            self.stats["controller commands"] += 1
            try:
                cmd = self._as_command(self._configuration_command(x, x_target), self.controller)
            except ControllerError:
                self.stats["controller refusals"] += 1
                return -1
            finally:
                self.timing["controller"] += time.perf_counter() - t0
        else:
            cmd = Command(sysm.sample_control(rng), int(rng.integers(sysm.min_steps, sysm.max_steps + 1)))
        x_new, k = self._propagate_while_valid(x, cmd.control, cmd.steps)
        if k < sysm.min_steps:
            self.stats["blocked commands"] += 1
            return -1
        y_new = np.asarray(self._memo_task.project(x_new), dtype=float)
        d = self._dist(x_new, y_new)
        node = self._add_node(x_new, y_new, parent, cmd.control, k, d)
        return node if d <= self._threshold else -1

    def _posture_move(self, node: int) -> int:
        """A step of ``posture_step`` from ``node`` toward a random posture, in the task's null space.

        ``dq = P (q_rand - q)`` over a random joint window (the last ``L`` joints, ``L`` uniform in
        ``p + 1 .. n_q``; the other joints held), scaled to ``posture_step`` in the state metric,
        with the window's null-space projector ``P = I - J_w^T (J_w J_w^T + lam^2 I)^-1 J_w``
        (``J_w`` the task Jacobian's window columns, ``lam^2 = 1e-6 trace(J_w J_w^T)``): to first
        order the task value stays where it is and the configuration changes, so that the next
        sample there is tried from another posture. Made after a blocked or stalled task-space command and
        for a sample that no dynamic domain accepts: its share of the iterations is the share of
        blocked ones, whatever the number of joints (``p/(n_q-p)`` of ``config_fraction`` is not).
        Returns the index of a goal node or -1.
        """
        if self.options.posture_step <= 0 or self._metric is None:
            return -1
        self.stats["posture moves"] += 1
        fold = self.options.fold_fraction
        if self._fold_ok and (fold >= 1 or self.rng.random() < fold):  # no random draw at 0
            new = self._fold_move(node)
            if new is not None:
                return new
        size = self.tree_size
        x = self.X[node].copy()
        n_q = self.task_space.n_q
        dx = self._metric.difference(self.rng.uniform(self._state_low, self._state_high), x)
        first = self._window_start()
        dx[:first] = 0.0
        dx[n_q:] = 0.0
        t0 = time.perf_counter()
        J = np.asarray(self._memo_task.jacobian(x), dtype=float)
        if J.ndim == 2 and J.shape[1] == n_q and np.all(np.isfinite(J)):  # else: the step unprojected
            J = J[:, first:n_q]
            A = J @ J.T
            dq = dx[first:n_q]
            dq -= J.T @ _solve(A + (1e-6 * float(A.trace()) + 1e-300) * _eye(len(A)), J @ dq)
        self.timing["controller"] += time.perf_counter() - t0
        norm = float(self._metric.distance(x + dx, x))
        if not norm > 0:
            return -1
        new = self._configuration_step(node, x, x + dx * (self.options.posture_step / norm))
        if new < 0 and self.tree_size == size:  # blocked too: a failure of the node
            after = self.options.fold_on_block
            if self._fold_ok and after > 0 and (after >= 1 or self.rng.random() < after):  # a fold move instead
                folded = self._fold_move(node)
                if folded is not None:
                    return folded
            self._blocked(node)
        return new


class _MemoTaskSpace(TaskSpace):
    """A task space whose ``project`` remembers its last state (planner and controller share it).

    Each new node's task value is computed by the planner and asked for again by the controller's
    next command from that node; the memo returns it without another forward kinematics pass
    (equal states give the identical value, so results do not depend on the call history).
    """

    def __init__(self, base: TaskSpace) -> None:
        self.base = base
        self.name = getattr(base, "name", "task")
        self.n_q = int(base.n_q)
        low, high = base.bounds
        self.low, self.high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        self._x: FloatArray | None = None
        self._y: FloatArray | None = None

    def project(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=float)
        seen = self._x
        # np.array_equal without its checks, the last coordinates first (they differ between nearly all states)
        if seen is not None and seen.shape == x.shape and seen[-1] == x[-1] and (seen == x).all():
            return self._y.copy()  # type: ignore[union-attr]
        y = np.asarray(self.base.project(x), dtype=float).reshape(-1)
        if y.size != self.low.size:
            raise PlannerError(
                f"the task space '{self.name}' returned {y.size} values from project; its bounds have {self.low.size}"
            )
        self._x, self._y = x.copy(), y
        return y.copy()

    def jacobian(self, x: FloatArray) -> FloatArray:
        J = np.asarray(self.base.jacobian(x), dtype=float)
        if J.ndim != 2 or J.shape[0] != self.low.size or J.shape[1] < self.n_q:
            raise PlannerError(
                f"the task space '{self.name}' returned a Jacobian of shape {J.shape}; expected "
                f"({self.low.size}, {self.n_q}): one row per task coordinate, one column per position coordinate"
            )
        return J

    def project_batch(self, X: FloatArray) -> FloatArray:
        return self.base.project_batch(X)
