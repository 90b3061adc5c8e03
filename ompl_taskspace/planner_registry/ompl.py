"""OMPL's own control planners by name, as bound in ompl 2.0.1.

* ``rrt`` (``oc.RRT``): parameters ``goal_bias``, ``intermediate_states``;
* ``kpiece`` (``oc.KPIECE1``) and ``est`` (``oc.EST``): use the setup's default projection
  (the problem's task space); the bindings expose none of their parameter setters.

``oc.SST`` and ``oc.PDST`` cannot be constructed from Python in ompl 2.0.1, so they are not here.
"""

from __future__ import annotations

from typing import Any

from ompl import control as oc

from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec


def _rrt(setup: Any, v: dict[str, Any]) -> Any:
    planner = oc.RRT(setup.getSpaceInformation())
    if "goal_bias" in v:
        planner.setGoalBias(v["goal_bias"])
    if "intermediate_states" in v:
        planner.setIntermediateStates(v["intermediate_states"])
    return planner


RRT = PlannerSpec(
    "rrt",
    "OMPL control::RRT (C++), in the full state space",
    _rrt,
    (
        Param("goal_bias", "float", 0.05, "probability of sampling the goal", low=0.0, high=1.0),
        Param("intermediate_states", "bool", False, "add the intermediate states of each motion to the tree"),
    ),
)
KPIECE = PlannerSpec(
    "kpiece",
    "OMPL control::KPIECE1 (C++), on the task-space projection",
    lambda s, v: oc.KPIECE1(s.getSpaceInformation()),
)
EST = PlannerSpec(
    "est", "OMPL control::EST (C++), on the task-space projection", lambda s, v: oc.EST(s.getSpaceInformation())
)
#: OMPL's planners, in the order they are registered
SPECS = (RRT, KPIECE, EST)
