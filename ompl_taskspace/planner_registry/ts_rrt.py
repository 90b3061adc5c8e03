"""``tsrrt``: :class:`~ompl_taskspace.planners.ts_rrt.TSRRT` on a package problem with a task space.

The builder reads the problem behind the setup: its task space (the search space), its dynamics
(which must be kinematic: the default controller commands joint velocities, ``q' = u``) and its
numpy validity checker (the planner's fast paths). The parameter schema is
:class:`~ompl_taskspace.planners.ts_rrt.TSRRTOptions`'s fields, with the bounds below.

From the problem's ``extras`` it also takes, when the problem has them: ``"task_sampler"`` (where
TSRRT draws its task samples instead of uniformly in the task space's bounds, ``fn(rng) -> y``),
``"clearance"`` (the potential of ``null_space = clearance``, ``fn(q) -> (U, dU/dq)``),
``"task_visible"`` (whether task-space segments are free, ``fn(Y, y) -> mask``: a sample goes to the
nearest node that sees it) and
``"tsrrt_defaults"`` (:data:`PROBLEM_DEFAULTS`: the problem's own defaults of some options, which
the parameters given override). Only OMPL's corridor and constricted problems set defaults
(problems/planar_manipulator.py); every other problem's TSRRT is the one of the schema's defaults.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from ompl_taskspace.controllers.kinematic import NULL_SPACE_OBJECTIVES
from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec
from ompl_taskspace.planners.ts_rrt import TSRRT, TSRRTOptions
from ompl_taskspace.setup import numpy_validity

#: the key of ``Problem.extras`` under which a problem gives TSRRT defaults of its own (option name -> value),
#: which the parameters given to the planner override (OMPL's corridor and constricted problems:
#: ``null_space = clearance``, ``null_gain = 1``; problems/planar_manipulator.py)
PROBLEM_DEFAULTS = "tsrrt_defaults"

#: the documented options: ``name -> (kind, doc, low, high)``
_DOCS = {
    "goal_bias": ("float", "probability of sampling the goal region", 0.0, 1.0),
    "task_step": ("float", "largest task-space displacement per controller command [m]", 1e-9, None),
    "max_extension_steps": ("int", "most controller commands per extension", 1, None),
    "config_fraction": (
        "float",
        "probability of a configuration-space iteration (default p / (n_q - p), <= 0.9)",
        0.0,
        1.0,
    ),
    "config_step": ("float", "largest step toward a configuration-space sample (state distance) [rad]", 1e-9, None),
    "domain_radius": (
        "float",
        "dynamic-domain radius at a node's first block [m], halved per further block, doubled per success (0: off)",
        0.0,
        None,
    ),
    "posture_step": (
        "float",
        "null-space posture move after a blocked or stalled command (state distance) [rad] (0: off)",
        0.0,
        None,
    ),
    "fold_fraction": (
        "float",
        "probability that a posture move is a fold move: a link taken out of the chain at a random joint of a "
        "window of the last joints and added straight at the hand (planar chains; 0: off)",
        0.0,
        1.0,
    ),
    "fold_on_block": (
        "float",
        "probability that a posture move blocked at its first step is followed by a fold move (planar chains; 0: off)",
        0.0,
        1.0,
    ),
    "restart_patience": (
        "int",
        "least iterations without progress toward the goal after which a new tree is grown from the start "
        "(doubled per restart; 0: off)",
        0,
        None,
    ),
    "hidden_patience": (
        "int",
        "least goal samples in a row that no node sees (goal or task visibility) after which a new tree is grown "
        "from the start (doubled per restart; 0: off)",
        0,
        None,
    ),
    "trees": (
        "int",
        "trees grown in turn from the start states, one iteration each; the first to reach the goal ends the solve "
        "(1: one tree)",
        1,
        None,
    ),
    "window_fraction": (
        "float",
        "probability that an extension moves only a random window of the last joints (others held)",
        0.0,
        1.0,
    ),
    "window_retries": (
        "int",
        "most retries of an extension's blocked command, each with the last half of the joints it moved (0: off)",
        0,
        None,
    ),
    "follow_fraction": (
        "float",
        "probability that a blocked command toward a goal sample is retried following the leader: each joint "
        "of a window of the last joints moves along the link ahead of it (planar chains; 0: off)",
        0.0,
        1.0,
    ),
    "follow_joints": ("int", "most joints a follow-the-leader command moves", 2, None),
    "detour_fraction": (
        "float",
        "probability that an extension failing at the node its sample chose is followed by a detour from it, "
        "an extension one task step in a random task-space direction, instead of a posture move (0: off)",
        0.0,
        1.0,
    ),
    "task_visibility": (
        "bool",
        "a task sample goes to the nearest node whose task value sees it (with the problem's task_visible hook)",
        None,
        None,
    ),
    "goal_visibility": (
        "bool",
        "a goal sample goes to the nearest node whose task value sees it (with the problem's task_visible hook)",
        None,
        None,
    ),
    "goal_waypoints": (
        "int",
        "with goal_visibility: candidates a goal sample no node sees is replaced by a waypoint from, a point that "
        "sees the goal and that some node sees (0: the sample is dropped)",
        0,
        None,
    ),
    "failure_radius": (
        "float",
        "radius of the failure regions [m]: a failed extension also shrinks the domains of the nodes within it "
        "of the failed node for the samples within it of the failed sample (0: off)",
        0.0,
        None,
    ),
    "min_progress": ("float", "least task progress of a kept command, as a fraction of the step", 0.0, 0.999),
    "null_space": (
        "choice",
        "null-space objective of the kinematic controller (clearance: descend the problem's clearance potential)",
        None,
        None,
    ),
    "null_gain": ("float", "null-space gain (fraction of the objective's error per command)", 0.0, 1.0),
    "damping": ("float", "singularity damping eps (damping starts at condition number 1/eps)", 0.0, 0.999),
    "goal_point": (
        "floats",
        "task-space point of the goal bias [m] (default: from the goal, e.g. the problem's task-space goal)",
        None,
        None,
    ),
    "seed": ("int", "seed of the planner's random generator (default: from OMPL's seed)", 0, None),
}


def _params() -> tuple[Param, ...]:
    """One parameter per documented field of :class:`TSRRTOptions`, with the field's default."""
    defaults = TSRRTOptions()
    out = []
    for f in fields(TSRRTOptions):
        if f.name not in _DOCS:  # set by other builders only (e.g. tsrrt_pfl's arrival_tolerance)
            continue
        kind, doc, low, high = _DOCS[f.name]
        choices = NULL_SPACE_OBJECTIVES if kind == "choice" else ()
        out.append(Param(f.name, kind, getattr(defaults, f.name), doc, choices=choices, low=low, high=high))
    return tuple(out)


def _build(setup: Any, values: dict[str, Any]) -> TSRRT:
    problem = getattr(setup, "problem", None)
    task_space = getattr(problem, "task_space", None)
    if problem is None or task_space is None:
        what = f"the problem '{problem.name}' has none" if problem is not None else "this setup has no package problem"
        raise PlannerError(
            f"tsrrt needs a task space and {what}: use a problem with a task space (e.g. 'arm', or 'urdf' with "
            "frame = <link>), or build TSRRT(si, task_space, controller) on your own SimpleSetup"
        )
    if not getattr(problem.dynamics, "kinematic", False):
        raise PlannerError(
            f"tsrrt's kinematic controller commands joint velocities, but the problem '{problem.name}' is dynamic "
            f"({problem.dynamics.describe()}); use mode = kinematic, or pass a dynamic task-space controller "
            "to TSRRT(si, task_space, controller)"
        )
    options = TSRRTOptions(**{**problem.extras.get(PROBLEM_DEFAULTS, {}), **values})
    return TSRRT(
        setup.getSpaceInformation(),
        task_space,
        None,
        options,
        dynamics=problem.dynamics,
        validity=numpy_validity(setup),
        task_sampler=problem.extras.get("task_sampler"),
        clearance=problem.extras.get("clearance"),
        task_visible=problem.extras.get("task_visible"),
    )


SPEC = PlannerSpec(
    "tsrrt",
    "TS-RRT (Shkolnik & Tedrake 2009): task-space Voronoi bias, J+ controller extensions (Python)",
    _build,
    _params(),
    python=True,
)
