"""A termination condition that counts its checks, for solves that do not depend on the machine.

OMPL's C++ ``IterationTerminationCondition`` (stop after a number of evaluations) is not in the
Python bindings of ompl 2.0.1; :func:`call_count_condition` is the same thing built from a
Python callback. A solve limited by it grows the same tree on a loaded machine as on an idle
one (a wall-clock limit does not), which is what benchmarks of counters and tests of planners
need::

    ss.solve(call_count_condition(5000))

The planner decides how often it checks the condition (once per iteration for OMPL's planners
and this package's), so the count is a budget of iterations, not of time.
"""

from __future__ import annotations

from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError


def call_count_condition(calls: int) -> ob.PlannerTerminationCondition:
    """A termination condition that is false for its first ``calls`` evaluations and true after.

    Args:
        calls: Evaluations allowed (>= 0).

    Raises:
        InvalidValueError: ``calls`` negative or not an integer.
    """
    if isinstance(calls, bool) or not isinstance(calls, int) or calls < 0:
        raise InvalidValueError("calls", calls, "a non-negative integer")
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > calls

    return ob.PlannerTerminationCondition(stop)
