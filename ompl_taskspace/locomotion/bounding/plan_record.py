"""A bounding plan re-simulated primitive by primitive: its contact phases and its length in seconds.

A bounding plan stores, for each edge, the start state, the control (one bound primitive of
:class:`~ompl_taskspace.locomotion.bounding.primitives.BoundingDynamics`) and the end state. One
propagation step is one primitive, of whatever length the primitive simulates, so a plan's
duration in seconds is the sum of its primitives' simulated times, not its number of steps.
:func:`record_plan` re-simulates each edge from its start state (the integration is
deterministic, so each must end exactly at its stored state); :func:`motion_duration` adds up the
primitives' times (the bounding problem's ``motion_duration``); the bounding replay
(:mod:`ompl_taskspace.replay.bounding`) draws the recorded trajectories.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.locomotion.bounding.bound_simulation import PrimitiveResult
    from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics

FloatArray = NDArray[np.float64]


def record_plan(
    problem: Problem, states: Sequence[FloatArray], controls: Sequence[FloatArray], record: bool = True
) -> list[PrimitiveResult]:
    """Re-simulate each edge ``states[k] --controls[k]--> states[k+1]`` of a bounding plan.

    Args:
        problem: The bounding problem (its dynamics simulate the primitives).
        states: The plan's ``K + 1`` states.
        controls: Its ``K`` controls, one primitive each.
        record: Keep each primitive's trajectory (times, states, contact modes, ground forces),
            as a replay needs; without it only the end state, status, duration, starting and
            landing modes and contact events.

    Returns:
        One result per edge, in order.

    Raises:
        ValueError: An edge does not re-propagate to its stored end state.
    """
    dyn = cast("BoundingDynamics", problem.dynamics)  # a bounding problem's dynamics
    out = []
    for k, u in enumerate(controls):
        res = dyn.simulate(np.asarray(states[k], dtype=float), np.asarray(u, dtype=float), record=record)
        if not np.array_equal(res.x, np.asarray(states[k + 1], dtype=float)):
            raise ValueError(f"edge {k} does not re-propagate to its stored state ({res.status})")
        out.append(res)
    return out


def motion_duration(problem: Problem, states: FloatArray, controls: FloatArray) -> float:
    """How long a planned bound lasts [s]: its primitives' simulated times (the bounding problem's
    ``motion_duration``; a trajectory counts one propagation step per primitive).

    Args:
        problem: The bounding problem the plan was made on.
        states: The plan's states, (n + 1, 14).
        controls: Its primitives' parameters, (n, 3).

    Raises:
        ValueError: An edge does not re-propagate to its stored end state.
    """
    results = record_plan(problem, list(states), list(controls), record=False)
    return float(sum(r.duration for r in results))
