"""``rgrrt``: :class:`~ompl_taskspace.planners.rg_rrt.RGRRT` on any control setup.

On a package setup (:class:`~ompl_taskspace.setup.TaskspaceSetup`) the planner also gets the
problem's batch dynamics and numpy validity checker (its fast paths, computing exactly what the
OMPL propagator and checker compute); on any other ``oc.SimpleSetup`` it goes through OMPL alone.
The parameter schema is :class:`~ompl_taskspace.planners.rg_rrt.RGRRTOptions`'s fields.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec
from ompl_taskspace.planners.reachability import MAX_FIXED_CONTROLS
from ompl_taskspace.planners.rg_rrt import RGRRT, RGRRTOptions
from ompl_taskspace.setup import TaskspaceSetup, numpy_validity

#: every option: ``name -> (kind, doc, low, high)``
_DOCS: dict[str, tuple[str, str, float | None, float | None]] = {
    "goal_bias": ("float", "probability of sampling the goal region", 0.0, 1.0),
    "grid_points": ("int", "reachable-set controls: grid values per control axis besides the extremes", 0, 1000),
    "sampled_controls": ("int", "reachable-set controls: random controls per node", 0, 1000),
    "extremes": ("bool", "reachable-set controls: the 2^m corners of the control box", None, None),
    "corners": (
        "int",
        "reachable-set controls: random corners per node, in antipodal pairs (0: all 2^m up to m = 12, 4096 above)",
        0,
        MAX_FIXED_CONTROLS,
    ),
    "reachable_steps": (
        "int",
        "duration of the reachable-set controls [propagation steps] (default: 5, lengthened by reachable_spread)",
        1,
        None,
    ),
    "reachable_spread": (
        "float",
        "lengthen the default duration until its points lie this fraction of the space from their node (0: off)",
        0.0,
        10.0,
    ),
    "max_extension_steps": ("int", "longest extension [propagation steps] (default: max control duration)", 1, None),
    "metric_weights": ("floats", "extra per-coordinate weights of the state distance", None, None),
    "normalize_metric": ("bool", "divide each coordinate's difference by its sampling range", None, None),
    "goal_check_reachable": ("bool", "make a reachable point inside the goal a node at once", None, None),
    "path_points": ("bool", "reachable points at every step of the reachable-set controls", None, None),
    "extrapolate_sets": (
        "bool",
        "extrapolate reachable sets from two steps where the first sets are measured quadratic in time",
        None,
        None,
    ),
    "lazy_validity": (
        "bool",
        "check an extrapolated set's states for validity only when a sample chooses one (the same trees)",
        None,
        None,
    ),
    "lazy_reachable": ("bool", "build a node's reachable set when a sample first has the node nearest", None, None),
    "goal_refill": ("int", "random controls added to a node that would reject a goal sample", 0, 1000),
    "batch_size": ("int", "samples tested per vectorised batch", 1, 4096),
    "record_samples": ("bool", "record every sample and its fate (tests, replays)", None, None),
    "seed": ("int", "seed of the planner's random generator (default: from OMPL's seed)", 0, None),
}


def _params() -> tuple[Param, ...]:
    """One parameter per field of :class:`RGRRTOptions`, with the field's default."""
    defaults = RGRRTOptions()
    out = []
    for f in fields(RGRRTOptions):
        kind, doc, low, high = _DOCS[f.name]
        out.append(Param(f.name, kind, getattr(defaults, f.name), doc, low=low, high=high))
    return tuple(out)


def _build(setup: Any, values: dict[str, Any]) -> RGRRT:
    values = dict(values)
    if values.get("metric_weights") is not None:
        values["metric_weights"] = tuple(values["metric_weights"])
    options = RGRRTOptions(**values)
    si = setup.getSpaceInformation()
    if isinstance(setup, TaskspaceSetup):
        return RGRRT(si, options, dynamics=setup.problem.dynamics, validity=numpy_validity(setup))
    return RGRRT(si, options)


SPEC = PlannerSpec(
    "rgrrt",
    "RG-RRT (Shkolnik, Walter & Tedrake 2009): reachability-guided sampling, any control setup (Python)",
    _build,
    _params(),
    python=True,
)
