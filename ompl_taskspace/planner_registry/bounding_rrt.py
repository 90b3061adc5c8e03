"""``bounding_rrt``: :class:`~ompl_taskspace.planners.bounding_rrt.BoundingRRT` on a bounding problem.

The planner needs what only the bounding problems provide, in ``problem.extras["bounding"]``:
the goal state, and the task spaces to sample in with the goal's task value in each
(``task_spaces``: ``name -> (task space, goal task value)``; a problem without that entry offers
``body`` alone, its own task space with ``goal_task``). The ``task_space`` parameter picks one;
the other parameters are :class:`~ompl_taskspace.planners.bounding_rrt.BoundingRRTOptions`'s fields.
The planner measures its plans with the problem's ``motion_duration`` and ``extras["bounding"]["body_speed"]``.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec
from ompl_taskspace.planners.bounding_rrt import BoundingRRT, BoundingRRTOptions
from ompl_taskspace.planners.reachability import CONTROL_SEQUENCES
from ompl_taskspace.setup import numpy_validity

#: every option: ``name -> (kind, doc, low, high)``
_DOCS: dict[str, tuple[str, str, float | None, float | None]] = {
    "reachability": ("bool", "reachability guidance over the primitives' outcomes (off: ablation)", None, None),
    "task_space_bias": ("bool", "sample and measure in the task space (off: the state space)", None, None),
    "extremes": ("bool", "reachable-set primitives: the 2^m corners of the primitive-parameter box", None, None),
    "grid_points": ("int", "reachable-set primitives: grid values per parameter axis besides the corners", 0, 1000),
    "sampled_controls": ("int", "reachable-set primitives: random parameters per node and per refill", 0, 1000),
    "extend_controls": ("int", "without reachability guidance: random primitives tried per extension", 1, 1000),
    "refill_after": ("int", "rejected samples in a row after which the nearest node gets new primitives", 1, None),
    "exhausted_refills": ("int", "refills at once for a node whose reachable set is used up, per node", 0, 1000),
    "lazy": ("bool", "simulate a node's reachable set when a sample first selects it (off: when added)", None, None),
    "control_sequence": (
        "choice",
        "a node's random primitives: independent draws (random) or the node's own shifted Halton sequence",
        None,
        None,
    ),
    "goal_bias": ("float", "probability of sampling the goal point", 0.0, 1.0),
    "pitch_weight": ("float", "weight of the pitch in the task-space distance [m/rad]", 0.0, None),
    "seed": ("int", "seed of the planner's random generator (default: from OMPL's seed)", 0, None),
}


#: the bounding problems' task spaces ``bounding_rrt`` can sample in (``extras["bounding"]["task_spaces"]``)
TASK_SPACES = ("body", "body_feet")
#: ``bounding_rrt``'s task space unless one is set: faster than ``body`` on the steps and gaps of
#: ``benchmarks/bounding_feet.cfg``, not distinguishable from it on the flat, slope and rough
DEFAULT_TASK_SPACE = "body_feet"


def _params() -> tuple[Param, ...]:
    """``task_space``, then one parameter per field of :class:`BoundingRRTOptions`."""
    defaults = BoundingRRTOptions()
    task_space = Param(
        "task_space",
        "choice",
        DEFAULT_TASK_SPACE,
        "the bounding problem's task space to sample in: body_feet (the body's x, z, pitch and each foot's x), or body",
        choices=TASK_SPACES,
    )
    return (task_space,) + tuple(
        Param(
            f.name,
            _DOCS[f.name][0],
            getattr(defaults, f.name),
            _DOCS[f.name][1],
            low=_DOCS[f.name][2],
            high=_DOCS[f.name][3],
            choices=CONTROL_SEQUENCES if f.name == "control_sequence" else (),
        )
        for f in fields(BoundingRRTOptions)
    )


def _build(setup: Any, values: dict[str, Any]) -> BoundingRRT:
    problem: Any = getattr(setup, "problem", None)
    info = getattr(problem, "extras", {}).get("bounding") if problem is not None else None
    if info is None:
        raise PlannerError(
            "bounding_rrt plans over the bounding problems' motion primitives; use the 'bounding' problem, "
            "or build BoundingRRT(si, task_space, goal_task, goal_state) on your own setup"
        )
    values = dict(values)
    name = values.pop("task_space", DEFAULT_TASK_SPACE)
    spaces = info.get("task_spaces", {"body": (problem.task_space, info["goal_task"])})
    if name not in spaces:
        raise PlannerError(
            f"this bounding problem has no task space '{name}'; it has: {', '.join(spaces)} (set task_space)"
        )
    task_space, goal_task = spaces[name]
    return BoundingRRT(
        setup.getSpaceInformation(),
        task_space,
        goal_task,
        info["goal_state"],
        BoundingRRTOptions(**values),
        dynamics=problem.dynamics,
        validity=numpy_validity(setup),
        # the plan counters: a plan's length in seconds (its primitives' simulated times) and the body's speed
        motion_time=(lambda S, U: problem.motion_duration(problem, S, U)) if problem.motion_duration else None,
        speed=info.get("body_speed"),
    )


SPEC = PlannerSpec(
    "bounding_rrt",
    "BoundingRRT (Shkolnik et al. 2011): reachability guidance over motion primitives + task-space bias (Python)",
    _build,
    _params(),
    python=True,
)
