"""Per-planner statistics of an experiment, computed from its OMPL log rows.

A run *succeeds* when it found an exact solution: OMPL's status ``Exact solution``, with the log's
``solved`` column 1 (a run that ended with an approximate solution has ``approximate solution = 1,
solved = 0`` and status ``Approximate solution``; ``success`` here is ``solved and not approximate
solution``, which is the same). Success rates carry Wilson's 95 % score interval
(:func:`wilson_interval`). Times are
over all runs, so a run that failed counts with the time it used (the time limit, usually):
the median time of a planner that solves fewer than half of the runs is the time limit.
Medians of tree size, counters and memory are over the runs that report them, crashed runs
excepted (a crash reports an empty tree, which is not a measurement of the planner).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: OMPL's status codes (``ompl.base.PlannerStatus``)
EXACT_SOLUTION = 6
CRASH = 7
#: OMPL's status names by code (the log's ``status`` enum)
STATUS_NAMES = (
    "Unknown status",
    "Invalid start",
    "Invalid goal",
    "Unrecognized goal type",
    "Timeout",
    "Approximate solution",
    "Exact solution",
    "Crash",
    "Abort",
)
#: the standard normal quantile of a two-sided 95 % interval
Z95 = 1.959963984540054


def wilson_interval(successes: int, runs: int, z: float = Z95) -> tuple[float, float]:
    """Wilson's score interval of a success probability from ``successes`` of ``runs`` trials.

    With ``p = k / n`` it is the set of probabilities ``pi`` that a two-sided score test at the
    normal quantile ``z`` accepts, ``|p - pi| <= z sqrt(pi (1 - pi) / n)``; solving the quadratic:

        centre = (p + z^2 / (2 n)) / (1 + z^2 / n),
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2)).

    Unlike the normal (Wald) interval it stays inside [0, 1] and is not empty at ``k = 0`` or
    ``k = n``: ``[0, z^2 / (n + z^2)]`` and ``[n / (n + z^2), 1]``.

    Args:
        successes: Number of successes ``k`` (0 <= k <= n).
        runs: Number of trials ``n``; with none the interval is ``(0, 1)``.
        z: Normal quantile (1.96 for 95 %).

    Returns:
        ``(low, high)``, probabilities in [0, 1].
    """
    if not 0 <= successes <= runs:
        raise ValueError(f"successes must be in [0, runs], got {successes} of {runs}")
    if runs == 0:
        return 0.0, 1.0
    n = float(runs)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(max(p * (1 - p) / n + z2 / (4 * n * n), 0.0))
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == runs else min(1.0, centre + half)
    return low, high


def format_rate(successes: int, runs: int) -> str:
    """``"90% [70%, 97%]"``: a success rate with its Wilson 95 % interval, in percent."""
    if runs == 0:
        return "–"
    low, high = wilson_interval(successes, runs)
    return f"{100 * successes / runs:.0f}% [{100 * low:.0f}%, {100 * high:.0f}%]"


def number(value: str | None) -> float | None:
    """A log value as a float (None for empty, ``nan`` or ``inf``, as ``ompl_benchmark_statistics`` does)."""
    if value is None or value == "" or value in ("nan", "inf", "-inf"):
        return None
    try:
        x = float(value)
    except ValueError:
        return None
    return x if math.isfinite(x) else None


def _median(values: Sequence[float]) -> float | None:
    return float(np.median(values)) if len(values) else None


@dataclass(frozen=True)
class PlannerStats:
    """Statistics of one planner on one experiment.

    Attributes:
        planner: Display name.
        runs: Number of runs.
        solved: Runs with an exact solution.
        approximate: Runs that ended with an approximate solution (``approximate solution = 1``).
        crashes: Runs with status Crash (an exception, a killed or dead process).
        memory_exceeded: Runs that went over the memory limit.
        times: Time of every run [s].
        solved_times: Time of every run with an exact solution [s].
        nodes: Graph states of every run that reports them (crashes excepted).
        propagations: Propagations of every run that reports them (crashes excepted).
        memory: Memory of every run that reports it [MB] (crashes excepted).
    """

    planner: str
    runs: int
    solved: int
    approximate: int
    crashes: int
    memory_exceeded: int
    times: tuple[float, ...]
    solved_times: tuple[float, ...]
    nodes: tuple[float, ...]
    propagations: tuple[float, ...]
    memory: tuple[float, ...]

    @property
    def success_rate(self) -> float:
        return self.solved / self.runs if self.runs else 0.0

    @property
    def success_interval(self) -> tuple[float, float]:
        """Wilson's 95 % interval of the success rate (:func:`wilson_interval`)."""
        return wilson_interval(self.solved, self.runs)

    @property
    def time_median(self) -> float | None:
        return _median(self.times)

    @property
    def time_solved_median(self) -> float | None:
        return _median(self.solved_times)

    @property
    def nodes_median(self) -> float | None:
        return _median(self.nodes)

    @property
    def propagations_median(self) -> float | None:
        return _median(self.propagations)

    @property
    def memory_median(self) -> float | None:
        return _median(self.memory)


def planner_stats(planner: str, runs: Sequence[Mapping[str, str]]) -> PlannerStats:
    """Statistics of a planner from its run rows (``"name TYPE" -> value``)."""
    solved = approximate = crashes = mem = 0
    times: list[float] = []
    solved_times: list[float] = []
    nodes: list[float] = []
    props: list[float] = []
    memory: list[float] = []
    for run in runs:
        status = number(run.get("status ENUM"))
        is_solved = number(run.get("solved BOOLEAN")) == 1
        is_approx = number(run.get("approximate solution BOOLEAN")) == 1
        exact = is_solved and not is_approx
        solved += exact
        approximate += is_approx and not exact  # OMPL logs approximate solutions with solved = 0
        crashes += status == CRASH
        mem += number(run.get("memory exceeded BOOLEAN")) == 1
        for key, out in (
            ("time REAL", times),
            ("graph states INTEGER", nodes),
            ("propagations INTEGER", props),
            ("memory REAL", memory),
        ):
            if status == CRASH and key != "time REAL":
                continue
            v = number(run.get(key))
            if v is not None:
                out.append(v)
        t = number(run.get("time REAL"))
        if exact and t is not None:
            solved_times.append(t)
    return PlannerStats(
        planner,
        len(runs),
        solved,
        approximate,
        crashes,
        mem,
        tuple(times),
        tuple(solved_times),
        tuple(nodes),
        tuple(props),
        tuple(memory),
    )
