"""The package's OMPL planners (``ompl_taskspace.planners``): algorithms on an ``oc.SpaceInformation``.

TS-RRT (:class:`TSRRT`, and :class:`KinodynamicTSRRT` with task-space PFL extensions), RG-RRT
(:class:`RGRRT`) and BoundingRRT (:class:`BoundingRRT`), with what they share
(:class:`PlannerBase`, :class:`System`, the tree arrays). They know nothing of the package's
problems: :mod:`ompl_taskspace.planner_registry` builds them by name from a problem's setup for
the CLI and the benchmark configs; on your own ``oc.SimpleSetup`` construct them directly.
"""

from ompl_taskspace.planners.base import STANDARD_COUNTERS, PlannerBase, System
from ompl_taskspace.planners.bounding_rrt import BoundingRRT, BoundingRRTOptions
from ompl_taskspace.planners.rg_rrt import RGRRT, RGRRTOptions
from ompl_taskspace.planners.tree import GrowingArray, NearestNeighbors, StateMetric, Tree, TreePlanner
from ompl_taskspace.planners.ts_rrt import TSRRT, TSRRTOptions
from ompl_taskspace.planners.ts_rrt_pfl import KinodynamicTSRRT

__all__ = [
    "RGRRT",
    "STANDARD_COUNTERS",
    "TSRRT",
    "BoundingRRT",
    "BoundingRRTOptions",
    "GrowingArray",
    "KinodynamicTSRRT",
    "NearestNeighbors",
    "PlannerBase",
    "RGRRTOptions",
    "StateMetric",
    "System",
    "TSRRTOptions",
    "Tree",
    "TreePlanner",
]
