"""Reachability guidance, the pieces: control sets, reachable points, and the rejection rule in batch.

Shkolnik, Walter & Tedrake, "Reachability-guided sampling for planning under differential
constraints", ICRA 2009 (thesis ch. 5): every tree node ``x`` keeps an approximation of its
reachable set ``R(x)``, the states reached from ``x`` by a fixed set of controls applied for a
short duration. A random sample ``s`` is used only when some reachable point is nearer to it than
every node, and then the tree grows from the owner of the nearest reachable point with the
control that reached it. This module holds the parts a planner needs, separately, so that other
planners (motion primitives over hybrid dynamics, issue 8) reuse them with their own "controls":

* :class:`ControlSet`: the controls of one node's reachable set (the corners of the control box,
  an optional grid, optionally a few random controls drawn per node).
* :class:`NodeControls`: a node's controls drawn one after another from its own low-discrepancy
  sequence (or independently), for sets grown a primitive at a time.
* :func:`propagate_reachable`: one node's reachable points, in one batch propagation per step
  (``System.propagate_batch``: the problem's vectorised dynamics, or ``si.propagate``), each
  point valid only when every intermediate state is; :func:`propagate_reachable_path` keeps the
  intermediate states too (reachable points at every duration, for the same propagations).
* :class:`ReachabilityIndex`: nodes and reachable points of the whole tree in *one* searchable
  set (a :class:`~ompl_taskspace.planners.nearest.KDNearestNeighbors`), so the rule above is
  a single nearest-neighbour query: the nearest entry is a reachable point (use it) or a node
  (reject). Used reachable points are deactivated.
* :class:`PendingSamples`: the rule for a whole batch of samples at once, kept exact while the
  tree grows: after each extension only the pending samples' distances to the *new* entries are
  computed (and samples whose nearest entry was just used are searched again), so a batch gives
  exactly the decisions of drawing and testing the samples one at a time.

Ties: a reachable point at exactly the distance of the nearest node is not "closer"; the only
ties that occur with probability > 0 are reachable points equal to their own node (e.g. zero
torque at an equilibrium), and those are not stored.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planners.base import PropagationInterrupted, System
from ompl_taskspace.planners.nearest import EmbeddedMetric, KDNearestNeighbors
from ompl_taskspace.planners.tree import GrowingArray, StateMetric

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


# ---------------------------------------------------------------------------- controls
#: Largest fixed control set of a node (each is propagated for every new node): 2^20 corners are
#: already seconds per node; high-dimensional control spaces use sampled controls instead.
MAX_FIXED_CONTROLS = 1 << 20
#: the most corners a node's reachable set takes by default (``corners = 0``): all ``2^m`` up to ``m = 12``; above,
#: this many drawn per node (a 19-D control space has 524288 corners, minutes of propagation for one node)
MAX_ALL_CORNERS = 1 << 12


class ControlSet:
    """The controls that make up one node's reachable set.

    ``fixed`` = the ``2^m`` corners of the box ``[low, high]`` (the extremes) united with the
    tensor grid of ``grid_points`` evenly spaced values per control axis (``grid_points = 1``:
    the centre; ``0``: no grid), duplicates removed; plus ``sampled`` controls drawn uniformly
    for every node.

    Args:
        low, high: Control bounds ``(m,)``.
        grid_points: Grid values per control axis (0 for none).
        sampled: Random controls per node.
        extremes: Include the corners of the box.
        corners: With ``extremes`` and ``0 < corners < 2^m``: instead of all the corners, each node
            draws ``corners`` distinct ones at random (:meth:`draw`), ``corners // 2`` antipodal
            pairs ``(c, low + high - c)`` and one more when odd; the ``2^m`` corners are not listed.
            0: all of them while ``2^m <= MAX_ALL_CORNERS`` (4096), else ``MAX_ALL_CORNERS`` drawn per node
            (``auto_corners`` says so).
    """

    def __init__(
        self,
        low: FloatArray,
        high: FloatArray,
        grid_points: int = 0,
        sampled: int = 0,
        extremes: bool = True,
        corners: int = 0,
    ) -> None:
        self.low = np.asarray(low, dtype=float).reshape(-1)
        self.high = np.asarray(high, dtype=float).reshape(-1)
        if self.low.shape != self.high.shape or self.low.size == 0 or np.any(~(self.low <= self.high)):
            raise InvalidValueError("control bounds", (self.low, self.high), "1-D arrays with low <= high")
        if not np.all(np.isfinite(self.low)) or not np.all(np.isfinite(self.high)):
            raise InvalidValueError("control bounds", (self.low, self.high), "finite bounds")
        if grid_points < 0 or sampled < 0 or corners < 0:
            raise InvalidValueError(
                "grid_points/sampled/corners", (grid_points, sampled, corners), "non-negative counts"
            )
        m = self.low.size
        # corners < 2^m: a random subset of the corners per node, drawn in antipodal pairs (see draw); by default
        # all of them up to MAX_ALL_CORNERS, a subset of that size above
        self.auto_corners = bool(extremes and corners == 0 and 2**m > MAX_ALL_CORNERS)
        if self.auto_corners:
            corners = MAX_ALL_CORNERS
        self.corners = corners if extremes and 0 < corners < 2**m else 0
        count = (2**m if extremes and not self.corners else 0) + (grid_points**m if grid_points > 0 else 0)
        if count > MAX_FIXED_CONTROLS:
            terms = " + ".join(
                t
                for t, on in (("2^m corners", extremes and not self.corners), ("grid_points^m", grid_points > 0))
                if on
            )
            raise InvalidValueError(
                "reachable-set controls",
                count,
                f"at most {MAX_FIXED_CONTROLS} fixed controls per node ({terms} for a {m}-D control space); "
                "use extremes = False and sampled_controls",
            )
        rows: list[tuple[float, ...]] = []
        if extremes and not self.corners:
            rows += list(itertools.product(*[(lo, hi) for lo, hi in zip(self.low, self.high, strict=True)]))
        if grid_points > 0:
            axes = [
                np.linspace(lo, hi, grid_points) if grid_points > 1 else np.array([0.5 * (lo + hi)])
                for lo, hi in zip(self.low, self.high, strict=True)
            ]
            rows += list(itertools.product(*[a.tolist() for a in axes]))
        seen: dict[tuple[float, ...], None] = {}
        for r in rows:
            seen.setdefault(tuple(float(v) for v in r), None)
        self.fixed = np.array(list(seen), dtype=float).reshape(-1, m)
        self.sampled = int(sampled)
        if len(self.fixed) + self.sampled + self.corners == 0:
            raise InvalidValueError("reachable-set controls", 0, "at least one control (extremes, grid or sampled)")

    @property
    def size(self) -> int:
        """Controls per node."""
        return self.corners + len(self.fixed) + self.sampled

    def draw(self, rng: np.random.Generator) -> FloatArray:
        """The controls of one new node ``(size, m)``: its corners (with ``corners``), the fixed ones, the sampled ones."""
        if self.sampled == 0 and not self.corners:
            return self.fixed
        parts = [self._draw_corners(rng)] if self.corners else []
        parts.append(self.fixed)
        if self.sampled:
            parts.append(rng.uniform(self.low, self.high, size=(self.sampled, self.low.size)))
        return np.vstack(parts)

    def _draw_corners(self, rng: np.random.Generator) -> FloatArray:
        """``corners`` distinct corners of the box: ``corners // 2`` random antipodal pairs ``(c, -c)``
        (so each pair spans the box through its centre), and one more random corner when odd."""
        m = self.low.size
        pairs = self.corners // 2
        n_pairs = 1 << (m - 1)  # corner bits b (first axis 0) and their complements ~b
        if m <= 20:
            first = rng.choice(n_pairs, size=pairs + self.corners % 2, replace=False)
            bits = ((first[:, None] >> np.arange(m - 1, -1, -1)) & 1).astype(bool)
        else:  # 2^(m-1) pairs: repeats are negligible
            bits = rng.integers(0, 2, size=(pairs + self.corners % 2, m)).astype(bool)
            bits[:, 0] = False
        chosen = np.vstack((bits[:pairs], ~bits[:pairs], bits[pairs:]))
        if self.corners % 2:  # the odd corner: the chosen one or its complement, at random
            if rng.random() < 0.5:
                chosen[-1] = ~chosen[-1]
        return np.where(chosen, self.high, self.low)


def _primes(count: int) -> list[int]:
    """The first ``count`` primes."""
    primes: list[int] = []
    k = 2
    while len(primes) < count:
        if all(k % p for p in primes if p * p <= k):
            primes.append(k)
        k += 1
    return primes


def radical_inverse(k: int, base: int) -> float:
    """The ``k``-th term of the van der Corput sequence in ``base``: ``k``'s digits mirrored about the point."""
    if k < 0 or base < 2:
        raise InvalidValueError("radical inverse", (k, base), "k >= 0 and base >= 2")
    value, scale = 0.0, 1.0
    while k > 0:
        k, digit = divmod(k, base)
        scale /= base
        value += digit * scale
    return value


#: how :class:`NodeControls` draws a node's successive controls
CONTROL_SEQUENCES = ("halton", "random")


class NodeControls:
    """Each node's controls, drawn one after another.

    ``"halton"``: node ``n``'s ``k``-th control (``k = 0, 1, ...`` over all the draws for ``n``) is
    the ``k``-th point of the ``m``-D Halton sequence (bases: the first ``m`` primes), shifted by
    the node's own uniform random offset modulo 1 (a Cranley-Patterson rotation) and scaled into
    the box ``[low, high]``. Each control alone is uniform in the box, as an independent draw is,
    but a node's controls together spread over it: along the axis of base ``b`` the first ``b^j``
    fall one into each of ``b^j`` equal slices (of the rotated axis), where independent draws
    clump and leave holes. A node whose primitives come one at a time (lazy reachable sets grown
    on selection, refills, an RRT extending the same node again) tries parameters away from the
    ones it already tried. ``"random"``: independent uniform draws, no state per node.

    Args:
        low, high: Control bounds ``(m,)``.
        kind: One of :data:`CONTROL_SEQUENCES`.
    """

    def __init__(self, low: FloatArray, high: FloatArray, kind: str = "halton") -> None:
        if kind not in CONTROL_SEQUENCES:
            raise InvalidValueError("control_sequence", kind, f"one of {', '.join(CONTROL_SEQUENCES)}")
        self.low = np.asarray(low, dtype=float).reshape(-1)
        self.high = np.asarray(high, dtype=float).reshape(-1)
        if self.low.shape != self.high.shape or self.low.size == 0 or np.any(~(self.low <= self.high)):
            raise InvalidValueError("control bounds", (self.low, self.high), "1-D arrays with low <= high")
        self.kind = kind
        self.bases = _primes(self.low.size)
        self._next: dict[int, tuple[FloatArray, int]] = {}  # node -> (its offset, its next index)

    def draw(self, node: int, count: int, rng: np.random.Generator) -> FloatArray:
        """Node ``node``'s next ``count`` controls ``(count, m)``; a new node's offset is drawn from ``rng``."""
        m = self.low.size
        if count <= 0:
            return np.empty((0, m))
        if self.kind == "random":
            return rng.uniform(self.low, self.high, size=(count, m))
        offset, k0 = self._next.get(node) or (rng.random(m), 0)
        self._next[node] = (offset, k0 + count)
        return self._points(offset, k0, k0 + count)

    def _points(self, offset: FloatArray, start: int, stop: int) -> FloatArray:
        points = np.array([[radical_inverse(k, b) for b in self.bases] for k in range(start, stop)])
        return self.low + np.mod(points.reshape(stop - start, self.low.size) + offset, 1.0) * (self.high - self.low)

    def drawn(self, node: int) -> int:
        """How many controls node ``node`` has been given (0 with ``"random"``: nothing is kept)."""
        entry = self._next.get(node)
        return 0 if entry is None else entry[1]

    def given(self, node: int) -> FloatArray:
        """The controls node ``node`` has been given so far, in order (``"halton"``; none with ``"random"``)."""
        entry = self._next.get(node)
        if entry is None:
            return np.empty((0, self.low.size))
        return self._points(entry[0], 0, entry[1])

    def clear(self) -> None:
        self._next.clear()


def propagate_reachable(
    system: Any,
    x: FloatArray,
    controls: FloatArray,
    steps: int,
    timing: dict[str, float] | None = None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The states reached from ``x`` by each control held for ``steps`` propagation steps.

    With dynamics that offer ``propagate_steps`` (the closed-form pendulum and acrobot): one call
    for all steps of all controls and one validity batch for all the states. Otherwise one batch
    propagation per step over the controls still valid (``system.propagate_batch``) and a
    validity check of every intermediate state (``system.is_valid_batch`` when the system has
    it, else ``system.is_valid`` per state). Either way the states are those of ``steps``
    single OMPL propagation steps: the last states of :func:`propagate_reachable_path`.

    Args:
        system: A :class:`~ompl_taskspace.planners.base.System`.
        x: The node's state.
        controls: ``(k, m)`` controls.
        steps: Propagation steps per control (``>= 1``).
        timing: Optional ``{"propagation": s, "validity": s}`` accumulators [s].

    Returns:
        ``(k, n)`` end states (a control that left the valid states: its first invalid state)
        and a ``(k,)`` mask of the ones whose every state was valid.
    """
    seq, ok = propagate_reachable_path(system, x, controls, steps, timing)
    # a control's last computed state: its end state, or its first invalid one
    last = np.minimum(ok.sum(axis=0), steps - 1)
    return seq[last, np.arange(len(controls))].copy(), ok[-1].copy()


def propagate_reachable_path(
    system: Any,
    x: FloatArray,
    controls: FloatArray,
    steps: int,
    timing: dict[str, float] | None = None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Every intermediate state of each control held for ``1 .. steps`` propagation steps.

    The states :func:`propagate_reachable` passes through on the way, kept: ``states[j - 1, i]``
    is the state after ``j`` steps of control ``i`` and ``valid[j - 1, i]`` says whether it and
    every state before it are valid (after the first invalid state of a control its later rows
    are not computed and are False). Same propagation count as :func:`propagate_reachable`.

    Returns:
        ``(states (steps, k, n), valid (steps, k))``.
    """
    k = len(controls)
    if getattr(getattr(system, "dynamics", None), "propagate_steps", None) is not None and hasattr(
        system, "propagate_steps"
    ):
        clock = time.perf_counter
        t0 = clock()
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        seq = system.propagate_steps(x, controls, steps)
        if type(seq) is not np.ndarray or seq.dtype != np.float64:
            seq = np.asarray(seq, dtype=float)
        t1 = clock()
        flat = seq.reshape(-1, system.dim)
        v = system.is_valid_batch(flat) if hasattr(system, "is_valid_batch") else [system.is_valid(r) for r in flat]
        # valid: the state and every one before it on its path (a cumulative "and" down the steps)
        ok = np.logical_and.accumulate(np.asarray(v, dtype=bool).reshape(steps, k), axis=0)
        if timing is not None:
            timing["propagation"] += t1 - t0
            timing["validity"] += clock() - t1
        return seq, ok
    out = np.empty((steps, k, system.dim))
    ok = np.zeros((steps, k), dtype=bool)
    if _through_ompl(system):
        return _path_through_ompl(system, x, controls, steps, out, ok, timing)
    current = np.broadcast_to(np.asarray(x, dtype=float), (k, system.dim))
    U = controls
    rows = np.arange(k)
    batch_valid = getattr(system, "is_valid_batch", None)
    t_prop = t_valid = 0.0
    clock = time.perf_counter
    for j in range(steps):
        t0 = clock()
        current = system.propagate_batch(current, U)
        t1 = clock()
        mask = batch_valid(current) if batch_valid is not None else np.array([system.is_valid(r) for r in current])
        mask = np.asarray(mask, dtype=bool)
        t_valid += clock() - t1
        t_prop += t1 - t0
        out[j, rows] = current
        ok[j, rows[mask]] = True
        if not mask.all():
            rows, current, U = rows[mask], current[mask], U[mask]
            if rows.size == 0:
                break
    if timing is not None:
        timing["propagation"] += t_prop
        timing["validity"] += t_valid
    return out, ok


def propagate_reachable_paths(
    system: Any,
    jobs: list[tuple[FloatArray, FloatArray, int]],
    timing: dict[str, float] | None = None,
) -> list[tuple[FloatArray, NDArray[np.bool_]]]:
    """:func:`propagate_reachable_path` for each ``(x, controls, steps)`` of ``jobs``, in order.

    With dynamics that offer ``propagate_steps`` and a system with ``is_valid_batch``, the paths are
    propagated job by job and their states checked in *one* validity batch (job by job, in the same
    order), instead of one batch per job: the same states, validity and counts as the separate
    calls, one round of call overhead fewer per job. Otherwise the separate calls.
    """
    if not (
        getattr(getattr(system, "dynamics", None), "propagate_steps", None) is not None
        and hasattr(system, "propagate_steps")
        and hasattr(system, "is_valid_batch")
    ):
        return [propagate_reachable_path(system, x, U, steps, timing) for x, U, steps in jobs]
    clock = time.perf_counter
    t0 = clock()
    paths = []
    for x, U, steps in jobs:
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.asarray(x, dtype=float)
        seq = system.propagate_steps(x, U, steps)
        if type(seq) is not np.ndarray or seq.dtype != np.float64:
            seq = np.asarray(seq, dtype=float)
        paths.append(seq)
    t1 = clock()
    dim = system.dim
    flat = paths[0].reshape(-1, dim) if len(paths) == 1 else np.concatenate([q.reshape(-1, dim) for q in paths])
    v = np.asarray(system.is_valid_batch(flat), dtype=bool)
    out = []
    start = 0
    for seq, (_, U, steps) in zip(paths, jobs, strict=True):
        size = steps * len(U)
        out.append((seq, np.logical_and.accumulate(v[start : start + size].reshape(steps, len(U)), axis=0)))
        start += size
    if timing is not None:
        timing["propagation"] += t1 - t0
        timing["validity"] += clock() - t1
    return out


def _through_ompl(system: Any) -> bool:
    """Whether ``system`` is a plain :class:`~ompl_taskspace.planners.base.System` that
    propagates through the user's ``si.propagate`` (no numpy dynamics) with its methods not
    overridden: then :func:`_path_through_ompl` computes exactly what its batch calls would."""
    cls = type(system)
    return (
        isinstance(system, System)
        and system.dynamics is None
        and cls.propagate_batch is System.propagate_batch
        and cls.is_valid_batch is System.is_valid_batch
        and cls.is_valid is System.is_valid
    )


def _path_through_ompl(
    system: System,
    x: FloatArray,
    controls: FloatArray,
    steps: int,
    out: FloatArray,
    ok: NDArray[np.bool_],
    timing: dict[str, float] | None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """:func:`propagate_reachable_path` through OMPL's propagator, one control at a time.

    The batch form (``System.propagate_batch`` then ``System.is_valid_batch`` per step) writes
    every state and control from numpy into an OMPL state before each call and every state
    again before its validity check. Here the start state and each control are written once, each
    step propagates from the OMPL state the previous step wrote (two scratch states used in turn
    beside the start's), and, when the
    setup's own checker decides validity, ``si.isValid`` checks that same OMPL state (after the
    finiteness test :meth:`System.is_valid` makes). Writing a read state back is exact
    (serialisation copies the doubles), so the states, the validity answers and the counts of
    propagations and checks equal the batch form's; only the order of the propagator's calls
    differs (control by control instead of step by step), and :attr:`System.interrupt` is read
    before each control instead of before each step.
    """
    scratch = system.__dict__.get("_path_scratch")
    if scratch is None:
        space = system.space
        scratch = (space.allocState(), space.allocState(), space.allocState(), system.cspace.allocControl())
        system.__dict__["_path_scratch"] = scratch  # one allocation per system (allocControl leaks)
    s_x, s_a, s_b, u_state = scratch
    si = system.si
    propagate, is_valid = si.propagate, si.isValid
    read, write_u = system.rbuf.read, system.ubuf.write
    own_check = system.validity is None
    small = system.dim <= 32  # a short state is tested for finiteness in plain Python (0.5 us, numpy: 2 us)
    isfinite = math.isfinite
    system.xbuf.write(np.asarray(x, dtype=float), s_x)  # the start, once for all the controls
    # step j propagates from the state step j - 1 wrote: s_x -> s_a -> s_b -> s_a ...
    chain = [(s_x, s_a)] + [(s_a, s_b) if j % 2 else (s_b, s_a) for j in range(1, steps)]
    clock = time.perf_counter
    t_prop = t_valid = 0.0
    n_prop = n_check = 0
    interrupt = system.interrupt
    for i in range(len(controls)):
        if interrupt is not None and interrupt():  # as propagate_batch before each of its steps
            system.propagations += n_prop
            system.validity_checks += n_check
            raise PropagationInterrupted
        write_u(controls[i], u_state)
        for j in range(steps):
            src, dst = chain[j]
            t0 = clock()
            propagate(src, u_state, 1, dst)
            y = read(dst)
            out[j, i] = y
            t1 = clock()
            n_prop += 1
            if own_check:
                n_check += 1
                finite = all(map(isfinite, y.tolist())) if small else bool(np.isfinite(y).all())
                valid = finite and bool(is_valid(dst))
            else:
                valid = system.is_valid(out[j, i])
            t_valid += clock() - t1
            t_prop += t1 - t0
            if not valid:
                break
            ok[j, i] = True
    system.propagations += n_prop
    system.validity_checks += n_check
    if timing is not None:
        timing["propagation"] += t_prop
        timing["validity"] += t_valid
    return out, ok


def _probe(system: Any, x: FloatArray, u: FloatArray) -> FloatArray:
    """One probe propagation of :func:`spread_duration`; NaN where the propagator raises."""
    try:
        return np.asarray(system.propagate_batch(x, u[None, :]), dtype=float).reshape(-1)
    except Exception:
        return np.full(len(x), np.nan)


def spread_duration(
    system: Any,
    embedding: EmbeddedMetric,
    controls: ControlSet,
    low: FloatArray,
    high: FloatArray,
    fraction: float,
    shortest: int = 1,
    probes: int = 16,
    seed: int = 0,
) -> tuple[int, float, float]:
    """The reachable-set duration at which a set's points separate from their node by ``fraction`` of the space.

    A reachable set guides the rejection rule by its points lying away from their node (a sample is
    accepted where a point is nearer to it than the node), and how far a fixed number of propagation
    steps takes a state differs between systems by an order of magnitude: on the ``rg-family``
    development members one step separates a state from itself by a median 0.02-0.04 of the state
    space's median pair distance on a double integrator, 0.05 on a car, 0.06-0.08 on a pendulum,
    0.20-0.25 on an acrobot. So the duration is extended where a set would stay close to its node:

        s_1 = median_{p, u} d(x_p, x_p(1; u)),    D = median_{a, b} d(a, b),
        K = clamp(ceil(fraction * D / s_1), k_0, k_max)

    over ``probes`` states ``x_p`` drawn uniformly in the state bounds, each with one of its node
    controls ``u`` drawn at random (``controls.draw``), and 256 uniform pairs ``a, b``; ``k_0`` is
    ``shortest`` (raised to the setup's shortest control duration), ``k_max`` the setup's longest.
    The separation is measured after one step and taken as growing linearly with the duration
    (``x(t) - x = f(x, u) t`` to first order): nearly so over the first steps of a double
    integrator, a car or a pendulum, less than linearly where the motion turns back within a few
    steps (an acrobot), where the rule then keeps ``k_0``. So the probe costs ``probes``
    propagations whatever the number of controls (counted like any other; no validity checks: a
    state's motion does not depend on whether it is valid; a propagation that raises, as a user's
    propagator defined on the valid states only may there, counts as one that reached no finite
    state, and the others are measured). It draws from its own generator seeded
    with ``seed``, so ``K`` depends on the system alone.

    Args:
        system: A :class:`~ompl_taskspace.planners.base.System`.
        embedding: The planner's metric.
        controls: The node controls.
        low, high: Sampling bounds of the state coordinates.
        fraction: The separation to reach, as a fraction of the median pair distance (> 0).
        shortest: The shortest duration to return [propagation steps].
        probes: Probe states (>= 1).
        seed: Seed of the probe's generator.

    Returns:
        ``(K, s_1, D)``; ``(k_0, nan, D)`` when no probe state propagates to a finite state.
    """
    if not (math.isfinite(fraction) and fraction > 0) or probes < 1:
        raise InvalidValueError("spread probe", (fraction, probes), "fraction > 0 and probes >= 1")
    rng = np.random.default_rng(seed)
    span = high - low
    A = low + rng.random((256, len(low))) * span
    B = low + rng.random((256, len(low))) * span
    extent = float(np.median(embedding.distance(A, B)))
    X = low + rng.random((probes, len(low))) * span
    U = np.array([u[rng.integers(len(u))] for u in (controls.draw(rng) for _ in range(probes))])
    counted = getattr(system, "propagations", None)
    try:
        Y = system.propagate_batch(X, U)
    except Exception:  # a propagator defined on the valid states only: probe the states one by one
        if counted is not None:  # the batch that raised counted its rows already; each is counted again below
            system.propagations = counted
        Y = np.stack([_probe(system, x, u) for x, u in zip(X, U, strict=True)])
    d = embedding.distance(Y, X)
    d = d[np.isfinite(d)]
    k_0 = min(max(system.min_steps, shortest, 1), system.max_steps)
    if d.size == 0:  # no probe state propagated to a finite state: nothing measured, nothing lengthened
        return k_0, math.nan, extent
    first = float(np.median(d))
    if not first > 0:  # the states do not move: no duration separates them
        return system.max_steps, first, extent
    K = math.ceil(fraction * extent / first * (1.0 - 1e-12))
    return min(max(K, k_0), system.max_steps), first, extent


# ---------------------------------------------------------------------------- index
class ReachabilityIndex:
    """Nodes and reachable points of a tree, searchable together (see the module docstring).

    Entries are numbered in insertion order; each is a node or a reachable point. Reachable
    points carry their owner node, the control that reaches them and its duration [steps].

    Args:
        metric: The state metric (a :class:`StateMetric`).
        control_dim: Control dimension ``m``.
        capacity: Initial capacity.
        use_tree: Use the k-d tree (False: brute force, for tests).
    """

    NODE = 0
    REACHABLE = 1

    def __init__(self, metric: StateMetric, control_dim: int, capacity: int = 4096, use_tree: bool = True) -> None:
        self.embedding = EmbeddedMetric(metric)
        self.nn = KDNearestNeighbors(self.embedding, capacity, use_tree=use_tree)
        self.kind = GrowingArray((), capacity, dtype=np.int8)
        self.ref = GrowingArray((), capacity, dtype=np.int64)  # node id, or reachable-point id
        # reachable points
        self.states = GrowingArray(metric.dim, capacity)
        self.owner = GrowingArray((), capacity, dtype=np.int64)
        self.controls = GrowingArray(control_dim, capacity)
        self.steps = GrowingArray((), capacity, dtype=np.int64)
        self.entry = GrowingArray((), capacity, dtype=np.int64)  # reachable id -> entry
        self.node_entry = GrowingArray((), capacity, dtype=np.int64)  # node id -> entry
        self.expanded = GrowingArray((), capacity, dtype=np.bool_)  # node id -> its reachable set is built
        self.deactivated: list[int] = []  # entries deactivated since the last PendingSamples sync
        self.active_reachable = 0  # reachable points not used yet (0: every sample is rejected)
        self.unexpanded = 0  # nodes whose reachable set is not built yet (lazy sets)
        self._kinds: dict[int, NDArray[np.int8]] = {}
        self._dim = metric.dim

    def __len__(self) -> int:
        return len(self.nn)

    @property
    def n_nodes(self) -> int:
        return len(self.node_entry)

    @property
    def n_reachable(self) -> int:
        return len(self.states)

    def add_node(self, x: FloatArray, expanded: bool = True) -> int:
        """Add a node's state; return the node id.

        Args:
            x: The node's state.
            expanded: False for a node whose reachable set is built later (:meth:`mark_expanded`):
                until then a sample whose nearest entry is this node is not rejected but stops
                :meth:`PendingSamples.next_decision` (the caller builds the set and decides again).
        """
        e = self.nn.add(x)
        self.kind.append(self.NODE)
        node = self.node_entry.append(e)
        self.ref.append(node)
        self.expanded.append(bool(expanded))
        self.unexpanded += 0 if expanded else 1
        return node

    def mark_expanded(self, node: int) -> None:
        """Record that node ``node``'s reachable set has been built (whatever it holds)."""
        if not self.expanded[node]:
            self.expanded.view[node] = True
            self.unexpanded -= 1

    def mark_unexpanded(self, node: int) -> None:
        """Record that node ``node``'s reachable set is still to be built (its building was cut off)."""
        if self.expanded[node]:
            self.expanded.view[node] = False
            self.unexpanded += 1

    def add_reachable(self, owner: int, states: FloatArray, controls: FloatArray, steps: IntArray | int) -> IntArray:
        """Add reachable points of node ``owner``; return their reachable ids."""
        if type(states) is not np.ndarray or states.dtype != np.float64 or states.shape[1:] != (self._dim,):
            states = np.asarray(states, dtype=float).reshape(-1, self._dim)
        k = len(states)
        if k == 0:
            return np.zeros(0, dtype=np.intp)
        ids = self.states.extend(states)
        self.owner.extend(np.full(k, owner))
        self.controls.extend(controls)
        self.steps.extend(np.full(k, steps, dtype=np.int64) if np.ndim(steps) == 0 else steps)
        entries = self.nn.extend(states)
        self.entry.extend(entries)
        kinds = self._kinds.get(k)
        if kinds is None:  # k entries of kind REACHABLE, one read-only array per k
            kinds = self._kinds[k] = np.full(k, self.REACHABLE, dtype=np.int8)
            kinds.flags.writeable = False
        self.kind.extend(kinds)
        self.ref.extend(ids)
        self.active_reachable += k
        return ids

    def use(self, reachable: int) -> None:
        """Deactivate reachable point ``reachable`` (it will never be chosen again)."""
        e = int(self.entry[reachable])
        if self.nn.active[e]:
            self.nn.deactivate(e)
            self.deactivated.append(e)
            self.active_reachable -= 1

    def use_many(self, reachable: IntArray) -> None:
        """Deactivate reachable points ``reachable`` (:meth:`use` for each, in one go)."""
        entries = self.entry.view[reachable]
        live = entries[self.nn.active[entries]]
        if live.size:
            self.nn.deactivate_many(live)
            self.deactivated.extend(live.tolist())
            self.active_reachable -= int(live.size)

    def is_active(self, reachable: int) -> bool:
        return bool(self.nn.active[int(self.entry[reachable])])

    def nearest(self, samples: FloatArray) -> tuple[IntArray, FloatArray]:
        """Nearest active entry of each sample (entry ids, distances)."""
        return self.nn.nearest_many(samples)

    def clear(self) -> None:
        for g in (
            self.kind,
            self.ref,
            self.states,
            self.owner,
            self.controls,
            self.steps,
            self.entry,
            self.node_entry,
            self.expanded,
        ):
            g.clear()
        self.nn.clear()
        self.deactivated.clear()
        self.active_reachable = 0
        self.unexpanded = 0


class PendingSamples:
    """A batch of samples tested against a growing :class:`ReachabilityIndex`, exactly.

    Usage: :meth:`fill` with new samples, then repeatedly :meth:`next_accepted` (which skips and
    counts rejected samples) and, after growing the tree, :meth:`sync`.

    Args:
        index: The tree's index.
    """

    def __init__(self, index: ReachabilityIndex) -> None:
        self.index = index
        self.samples = np.zeros((0, index.nn.dim))
        self._w = np.zeros((0, index.nn.dim))
        self.best = np.zeros(0, dtype=np.intp)
        self._missing = False
        self.dist = np.zeros(0)
        self.retry = np.zeros(0, dtype=bool)
        self.pos = 0
        self._seen = 0
        self.queries = 0

    def __len__(self) -> int:
        return len(self.samples) - self.pos

    def fill(self, samples: FloatArray, retry: NDArray[np.bool_] | None = None) -> None:
        """Replace the pending samples by ``samples`` and find their nearest entries.

        Args:
            samples: ``(k, n)`` samples.
            retry: Optional ``(k,)`` mask of samples that a node does not reject at once:
                :meth:`next_decision` stops at them (e.g. goal samples, for which the planner
                gives the node new controls; the mask entry is cleared when it does).
        """
        self.samples = np.asarray(samples, dtype=float)
        self.retry = np.zeros(len(self.samples), dtype=bool) if retry is None else np.asarray(retry, dtype=bool).copy()
        self._w = self.index.embedding.embed(self.samples)
        self.best, self.dist = self.index.nn.nearest_many(self._w, embedded=True)
        # whether a sample may have no entry (-1: nothing was active); set again by a search that finds none
        self._missing = bool(self.best.size) and int(self.best.min()) < 0
        self.queries += len(self.samples)
        self.pos = 0
        self._seen = len(self.index)
        self.index.deactivated.clear()

    def next_accepted(self) -> tuple[int, int]:
        """The next pending sample whose nearest entry is a reachable point.

        Returns:
            ``(sample position, reachable id)``, or ``(-1, -1)`` when every pending sample is
            rejected. The samples skipped are consumed (:attr:`rejected_last` counts them).
        """
        j, reach, _ = self.next_decision()
        return j, reach

    def next_decision(self) -> tuple[int, int, int]:
        """The next pending sample that is not rejected by a node with a built reachable set.

        Returns:
            ``(sample position, reachable id, -1)`` for a sample whose nearest entry is a reachable
            point (consumed); ``(sample position, -1, node)`` for one whose nearest entry is a node
            whose reachable set is not built yet, or a node and the sample is marked in
            :attr:`retry` (not consumed: build the set or add to it, :meth:`sync`, and call again
            to decide it); ``(-1, -1, -1)`` when every pending sample is rejected. The samples
            skipped are consumed (:attr:`rejected_last` counts them).
        """
        idx = self.index
        best = self.best[self.pos :]
        if best.size and (not self._missing or best.min() >= 0):  # the usual case: every sample has an entry
            ok = None
            kinds = idx.kind.view[best]
        else:
            ok = best >= 0
            kinds = np.full(best.shape, ReachabilityIndex.NODE, dtype=np.int8)
            kinds[ok] = idx.kind.view[best[ok]]
        stop = kinds == ReachabilityIndex.REACHABLE
        if idx.unexpanded:
            nodes = np.flatnonzero(~stop if ok is None else ok & ~stop)
            stop[nodes] = ~idx.expanded.view[idx.ref.view[best[nodes]]]
        stop |= self.retry[self.pos :] if ok is None else ok & self.retry[self.pos :]
        first = int(stop.argmax()) if stop.size else 0  # the first True (0 when there is none)
        if not (stop.size and stop[first]):
            self.rejected_last = len(best)
            self.pos = len(self.samples)
            return -1, -1, -1
        j = self.pos + first
        self.rejected_last = first
        ref = int(idx.ref.view[self.best[j]])
        if kinds[first] == ReachabilityIndex.REACHABLE:
            self.pos = j + 1
            return j, ref, -1
        self.pos = j
        return j, -1, ref

    def revisit(self, j: int) -> None:
        """Put back sample ``j``, returned by :meth:`next_decision` with a reachable point and consumed: it is
        decided again (after :meth:`sync`), e.g. when that point turned out to be no valid entry and was
        deactivated. The samples before it stay decided."""
        if not self.pos - 1 == j:
            raise ValueError(f"sample {j} is not the last one decided ({self.pos - 1})")
        self.pos = j

    def sync(self) -> None:
        """Bring the pending samples' nearest entries up to date after the index changed.

        New entries: one distance evaluation against the pending samples. A sample whose nearest
        entry was just deactivated takes a new entry at the same distance if there is one (the
        new node sitting on the used reachable point, the usual case); otherwise it is searched
        again.
        """
        idx = self.index
        n = len(idx)
        lo = self.pos
        if lo < len(self.samples):
            best, dist = self.best[lo:], self.dist[lo:]  # views
            active = idx.nn.active
            # a pending sample's entry was active when it was found, so it is stale iff it is inactive now
            stale = ~active[best] if idx.deactivated else None
            if stale is not None and self._missing and best.min() < 0:
                stale &= best >= 0  # -1: no entry at all (nothing to be stale)
            if n > self._seen:
                new = idx.nn.embedded[self._seen : n]
                D = idx.embedding.between(new[None, :, :], self._w[lo:, None, :])  # (pending, new)
                fresh = active[self._seen : n]
                if not fresh.all():
                    D[:, ~fresh] = np.inf
                j = D.argmin(axis=1)
                dj = D[np.arange(len(D)), j]  # = D.min(axis=1), one gather instead of a second reduction
                better = dj < dist
                if stale is not None:
                    take = stale & (dj <= dist)  # everything else is at least dist away
                    better |= take
                    stale &= ~take
                dist[better] = dj[better]
                best[better] = j[better] + self._seen
            if stale is not None and stale.any():
                rows = lo + np.flatnonzero(stale)
                b, d = idx.nn.nearest_many(self._w[rows], embedded=True)
                if b.min() < 0:
                    self._missing = True
                self.queries += rows.size
                self.best[rows] = b
                self.dist[rows] = d
        self._seen = n
        idx.deactivated.clear()


# ---------------------------------------------------------------------------- sampling
def space_bounds(space: Any) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Per-coordinate sampling bounds and angle mask of a space of SO2 / RealVector parts.

    Raises:
        PlannerError: A subspace of another kind, or an unbounded real-vector part.
    """
    lows: list[float] = []
    highs: list[float] = []
    angle: list[bool] = []

    def walk(s: Any) -> None:
        if isinstance(s, ob.SO2StateSpace):
            lows.append(-math.pi)
            highs.append(math.pi)
            angle.append(True)
        elif isinstance(s, ob.RealVectorStateSpace):
            b = s.getBounds()
            lows.extend(float(v) for v in b.low)
            highs.extend(float(v) for v in b.high)
            angle.extend([False] * int(s.getDimension()))
        elif s.isCompound():
            for i in range(s.getSubspaceCount()):
                walk(s.getSubspace(i))
        else:
            raise PlannerError(
                f"state space '{s.getName()}' ({type(s).__name__}) cannot be sampled in numpy; supported: "
                "SO2StateSpace, RealVectorStateSpace and compound spaces of them (e.g. SE2StateSpace)"
            )

    walk(space)
    low, high = np.array(lows), np.array(highs)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
        raise PlannerError(f"the state space has unset or infinite bounds: low {low.tolist()}, high {high.tolist()}")
    return low, high, np.array(angle, dtype=bool)


def goal_batch_distance(goal: Any, scalar: Callable[[FloatArray], float]) -> Callable[[FloatArray], FloatArray]:
    """``X (k, n) -> (k,)`` goal distances: vectorised for the package's state goals, else row by row."""
    from ompl_taskspace.core.goals import StateRegionGoal
    from ompl_taskspace.spaces.state_space import StateLayout

    if isinstance(goal, StateRegionGoal):
        layout, center, weights = goal.layout, goal.center, goal.weights
        if type(layout).difference is not StateLayout.difference:  # a layout of its own: its own difference

            def batch(X: FloatArray) -> FloatArray:
                d = layout.difference(X, center) * weights
                return np.sqrt(np.einsum("ij,ij->i", d, d))

            return batch
        # StateLayout.difference's arithmetic, x - c with each angle's difference wrapped into [-pi, pi) as
        # remainder(d + pi, 2 pi) - pi, an angle column at a time (a slice: no boolean-mask gather and scatter)
        angles = [slice(int(c), int(c) + 1) for c in np.flatnonzero(layout.angle_mask)]
        two_pi = 2 * math.pi

        def batch(X: FloatArray) -> FloatArray:
            d = np.asarray(X, dtype=float) - center
            for a in angles:
                d[:, a] = np.remainder(d[:, a] + math.pi, two_pi) - math.pi
            d *= weights
            return np.sqrt(np.einsum("ij,ij->i", d, d))

        return batch
    return lambda X: np.array([scalar(x) for x in X], dtype=float)
