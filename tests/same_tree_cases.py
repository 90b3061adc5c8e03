"""Fixed-seed plans of every built-in problem with every package planner (the layout-invariance cases).

Each case builds the problem with its defaults (plus the overrides below), makes the planner
through the registry, seeds it and runs ``solve`` with a termination condition that counts its
own calls (not a clock), so the result depends on the seed alone. The numbers it returns (tree
nodes, goal distance, propagations) were stored in ``tests/data/same_tree.json`` before the
package was reorganised; ``test_same_tree.py`` asserts that they have not changed.

Regenerate (only when a change of behaviour is intended)::

    python tests/same_tree_cases.py tests/data/same_tree.json              # every entry
    python tests/same_tree_cases.py tests/data/same_tree.json '*/tsrrt'    # only the entries matching a pattern
"""

from __future__ import annotations

import fnmatch
import json
import math
import sys
from pathlib import Path
from typing import Any

from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import problem_spec
from ompl_taskspace.setup import make_setup

PACKAGE_PLANNERS = ("tsrrt", "rgrrt", "tsrrt_pfl", "bounding_rrt")

URDF = str(Path(__file__).resolve().parents[1] / "benchmarks" / "problems" / "two_link.urdf")

# case -> (problem, overrides, termination budget in ptc calls: one number, or one per planner)
CASES: dict[str, tuple[str, dict[str, str], int | dict[str, int]]] = {
    "pendulum": ("pendulum", {}, 400),
    "acrobot": ("acrobot", {"task_space": "com"}, 300),
    "arm": ("arm", {}, {"tsrrt": 400, "rgrrt": 40}),
    "passive-arm": ("passive-arm", {"task_space": "com"}, 200),
    "car": ("car", {}, 300),
    "urdf": (
        "urdf",
        {
            "robot": URDF,
            "frame": "hand",
            "task_axes": "xy",
            "start": "0 0",
            "goal_position": "-0.2 0.7",
            "obstacles": "sphere(0.45, 0.45, 0, 0.12)",
        },
        300,
    ),
    # the hop-and-settle primitive (settle = true): the trees stored before bounds could chain
    "bounding": ("bounding", {"settle": "true"}, {"rgrrt": 12, "bounding_rrt": 60}),
    # the default primitive, bounds that chain without settling
    "bounding-chain": ("bounding", {}, {"rgrrt": 12, "bounding_rrt": 60}),
}

SEED = 7


class CallBudget:
    """A planner termination condition that is true from its ``budget``-th call on."""

    def __init__(self, budget: int) -> None:
        self.budget = budget
        self.calls = 0

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls > self.budget


def run_case(case: str, planner: str) -> dict[str, Any]:
    """Plan ``case``'s problem with ``planner`` on the fixed seed; the numbers that must not change."""
    problem, overrides, budgets = CASES[case]
    budget = budgets if isinstance(budgets, int) else budgets.get(planner, 1)
    try:
        setup = make_setup(problem_spec(problem).make(dict(overrides), where="case"))
        p = make_planner(planner, setup, {"seed": str(SEED)})
    except Exception as exc:  # a combination the planner refuses: its refusal must not change either
        return {"refused": type(exc).__name__}
    setup.setPlanner(p)
    setup.setup()
    p.solve(CallBudget(budget))
    pdef = setup.getProblemDefinition()
    progress = p.progress()
    distance = float(pdef.getSolutionDifference()) if pdef.hasSolution() else math.inf
    return {
        "nodes": int(progress.get("graph states", 0)),
        "propagations": int(progress.get("propagations", 0)),
        "solved": bool(pdef.hasSolution()),
        "exact": bool(pdef.hasExactSolution()),
        "goal_distance": None if not math.isfinite(distance) else round(distance, 9),
    }


def all_cases(pattern: str = "*") -> dict[str, dict[str, Any]]:
    """The entries whose ``case/planner`` name matches ``pattern`` (shell-style, :func:`fnmatch.fnmatch`)."""
    names = [f"{case}/{planner}" for case in CASES for planner in PACKAGE_PLANNERS]
    return {name: run_case(*name.split("/")) for name in names if fnmatch.fnmatch(name, pattern)}


if __name__ == "__main__":
    from ompl_taskspace.planners import rg_rrt

    rg_rrt.SET_READ_AFTER = math.inf  # as in the tests (conftest.py): reads by count only, not by the clock
    out = Path(sys.argv[1])
    pattern = sys.argv[2] if len(sys.argv) > 2 else "*"
    stored = json.loads(out.read_text()) if pattern != "*" and out.exists() else {}
    stored.update(all_cases(pattern))  # the other entries stay as they were stored
    # a file, not stdout: OMPL's log handler writes to stdout
    out.write_text(json.dumps(stored, indent=1, sort_keys=True) + "\n")
