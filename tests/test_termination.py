"""ompl_taskspace.core.termination: a termination condition counted in checks, not seconds."""

from __future__ import annotations

import pytest
from control_setups import double_integrator

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.termination import call_count_condition
from ompl_taskspace.planner_registry import make_planner


def test_false_for_the_allowed_checks_then_true() -> None:
    ptc = call_count_condition(3)
    assert [ptc() for _ in range(5)] == [False, False, False, True, True]
    assert call_count_condition(0)()


@pytest.mark.parametrize("bad", [-1, 2.5, True, "10"])
def test_bad_counts_are_refused_by_name(bad: object) -> None:
    with pytest.raises(InvalidValueError, match="calls"):
        call_count_condition(bad)  # type: ignore[arg-type]


def test_a_solve_limited_by_it_stops_and_is_repeatable() -> None:
    """The same seed and count give the same tree, whatever the machine's load (a Python planner: OMPL's
    own RNG cannot be re-seeded within a process)."""
    sizes = []
    for _ in range(2):
        ss, _goal = double_integrator()
        planner = make_planner("rgrrt", ss, {"seed": "7"})
        ss.setPlanner(planner)
        ss.solve(call_count_condition(200))
        sizes.append(planner.tree_size)
    assert sizes[0] == sizes[1] > 1
