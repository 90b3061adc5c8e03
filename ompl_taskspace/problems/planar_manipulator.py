"""``corridor`` and ``constricted``: OMPL's PlanarManipulator problems for the unit-length N-link arm.

The geometry, start and goal tolerance are those of OMPL's demo ``demos/PlanarManipulator``
(``createCorridorProblem`` and ``createConstrictedProblem`` in ``PlanarManipulatorPolyWorld.h``;
the start, joint bounds and tolerance in ``PlanarManipulatorDemo.cpp``), re-expressed here in the
``arm`` problem's terms. In OMPL's world coordinates, a box ``[0, 1.25]^2`` that every joint must
stay in, with link length ``l = 1/N``:

* **corridor**: ``gap = l (1.1 pi + ln(N) / N)``, ``w = 0.625 - gap``; two boxes
  ``[0, w] x [gap, 1.25 - gap]`` and ``[w + gap, 1.25] x [gap, 1.25 - gap]`` leave a horizontal
  strip of height ``gap`` at the bottom, where the arm lies (base at ``(0, gap / 2)``), and a
  vertical slot of width ``gap`` between them; the goal is ``(0.95 (w + gap), min(4 gap, 0.5))``,
  inside the slot. ``N >= 7`` (below, ``w <= 0``: the boxes vanish).
* **constricted**: ``gap = 2 log10(N) / N``; the first half of the arm lies in a channel of
  half-width ``1/N`` around ``y = 0.5`` between ``[0, 0.5] x [0, 0.5 - 1/N]`` and
  ``[0, 0.5] x [0.5 + 1/N, 1.25]`` (base at ``(0, 0.5)``); a thin plate
  ``[0.5 + gap, 1] x [0.5 + gap/2, 0.5 + gap]`` separates the straight start from the goal
  ``(0.75, 0.5 + 1.5 gap)`` above it. ``N >= 3`` (below, the channel's walls vanish).

As in the demo the start is straight along ``+x`` (all joints 0; the demo uses ``1e-7``, "zero is
dangerous for numerical reasons" there, not here), the joints are bounded to ``[-pi, pi]``, the
goal is the end effector's position within ``goal_radius = 1e-3`` of the goal point (orientation
free), and self collision is checked. The controls are the joint velocities in ``[-1, 1]`` rad/s
with 0.1 s propagation steps (OMPL's demo is geometric; this is the kinematic arm of the ``arm``
problem).

Differences, each stated: coordinates are relative to the arm's base (OMPL's world shifted by the
base position, so the base is the origin); the links are capsules of radius ``link_radius``
(default ``1e-4`` m; OMPL's links are segments); the world's bounds are four walls outside the box
(rectangles 1 m thick), the left one ``2 link_radius`` left of the box's edge, on which the base
sits (a wall at the edge would touch the first link's capsule); OMPL checks the joints against the
bounds, the walls check the whole links.

TSRRT on these problems. Both give the planner, through ``Problem.extras`` (the planner registry
passes them on; :mod:`ompl_taskspace.problems.free_space`), the joints' clearance potential with the
influence distance ``clearance_distance`` (default half the passage's half-width: a quarter of the
corridor strip's height, ``1/(2N)`` in the constricted channel, so that the joints may zigzag in the
middle half of the passage), and with ``task_sampler = free`` (the default here; ``uniform`` in the
``arm`` problem) task samples only where the hand can be, and TSRRT defaults of their own
(:data:`TSRRT_DEFAULTS`, which the parameters given override): ``null_space = clearance`` with
``null_gain = 1`` (the null-space step removes, to first order, the whole clearance potential the
task step alone would leave). Chosen on development seeds by call-budget runs
(``benchmarks/ts_rrt_sampler_probe.py``, docs/experiments.md E1, round 5). The corridor adds
``fold_fraction = 0.5`` (:data:`CORRIDOR_TSRRT_DEFAULTS`: a fold move, a link taken out of the chain and one
added straight at the hand, in place of half of the posture moves; planners/ts_rrt.py, "Fold moves"), chosen
the same way (docs/experiments.md E1, round 7: corridor N = 100 solved on 10 of 12 development seeds in
8000 checks, none without), and ``restart_patience = 500`` (a new tree from the start after at least 500
iterations without progress toward the goal; planners/ts_rrt.py, "Restarts"): the corridor's chain must turn
back on itself, and a tree whose chain turned back clockwise comes back along the floor, its hand under its own
links across the slot's entrance, and never gets there (docs/experiments.md E1, round 8: over 24 development
seeds in 8000 checks N = 50 solved 23 times against 20, N = 100 19 against 17, over 12 N = 10 12 against 11 and
N = 20 the same trees; N = 100 in 24000 checks 12 of 12 against 10). The constricted problem adds fold moves
and ``goal_visibility = True`` (:data:`CONSTRICTED_TSRRT_DEFAULTS`: a goal sample goes to the nearest node whose
hand sees the goal and is dropped while none does, so that the goal bias stops feeding the hands pressed under the
plate, none of which can reach it; planners/ts_rrt.py step 3, "Visibility"), chosen the same way
(docs/experiments.md E1, round 8: over 12 development seeds in 8000 checks N = 100 solved 6 times against once
with the round-5 defaults and 4 times with fold moves alone, N = 50 9 times against 7, N = 20 10 against 9, N = 10
12 against 12), and ``trees = 2``: two trees grown in turn (planners/ts_rrt.py, "Restarts"), so that a tree whose
chain turned down under the plate on leaving the channel, a trap more checks do not leave, is not the run's only
one (docs/experiments.md E1, round 10: over the same 12 development seeds N = 100 and 50 solved 12 times each within
40000 checks against 11, N = 20 11 times in 8000 against 10, N = 10 12 against 12).
"""

from __future__ import annotations

import math
from typing import Any

from ompl_taskspace.core.exceptions import InvalidProblemError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import PROBLEMS, Problem, register_problem
from ompl_taskspace.core.world import Obstacle
from ompl_taskspace.problems.arm import arm_params, build_arm
from ompl_taskspace.problems.free_space import FreeHandSampler

#: the side of OMPL's world box [m]
WORLD = 1.25
#: OMPL's goal tolerance of the demo [m]
GOAL_TOLERANCE = 1e-3
#: the capsule radius standing for OMPL's segment links [m]
LINK_RADIUS = 1e-4


def _box(x0: float, x1: float, y0: float, y1: float, base_y: float) -> Obstacle:
    """The axis-aligned box ``[x0, x1] x [y0, y1]`` of OMPL's world, relative to a base at ``(0, base_y)``."""
    return Obstacle(
        "rect",
        {"u": 0.5 * (x0 + x1), "w": 0.5 * (y0 + y1) - base_y, "su": float(x1 - x0), "sw": float(y1 - y0), "yaw": 0.0},
    )


def _walls(base_y: float, link_radius: float) -> list[Obstacle]:
    """The world box's bounds as four walls 1 m thick (the left one ``2 link_radius`` off the edge)."""
    t = 1.0
    return [
        _box(-t - 2 * link_radius, -2 * link_radius, -t, WORLD + t, base_y),
        _box(WORLD, WORLD + t, -t, WORLD + t, base_y),
        _box(0.0, WORLD, -t, 0.0, base_y),
        _box(0.0, WORLD, WORLD, WORLD + t, base_y),
    ]


def corridor_geometry(n: int) -> tuple[list[tuple[float, float, float, float]], float, tuple[float, float]]:
    """OMPL's corridor for ``n`` links: boxes ``(x0, x1, y0, y1)``, the base's ``y``, the goal (world coordinates)."""
    gap = (1.0 / n) * (1.1 * math.pi + math.log(n) / n)
    w = WORLD * 0.5 - gap
    h1, h2 = gap, WORLD - gap
    boxes = [(0.0, w, h1, h2), (w + gap, WORLD, h1, h2)]
    return boxes, gap / 2.0, ((w + gap) * 0.95, min(4.0 * gap, 0.5))


def constricted_geometry(n: int) -> tuple[list[tuple[float, float, float, float]], float, tuple[float, float]]:
    """OMPL's constricted problem for ``n`` links: boxes, the base's ``y``, the goal (world coordinates)."""
    gap = (math.log10(n) / n) * 2.0
    inner = 1.0 / n
    y = 0.5
    boxes = [
        (0.0, 0.5, 0.0, y - inner),
        (0.0, 0.5, y + inner, WORLD),
        (0.5 + gap, 1.0, 0.5 + gap / 2.0, 0.5 + gap),
    ]
    return boxes, y, (0.75, 0.5 + 1.5 * gap)


#: TSRRT's defaults on these problems (the planner registry applies them beneath the parameters given; module
#: docstring, "TSRRT on these problems")
TSRRT_DEFAULTS: dict[str, Any] = {"null_space": "clearance", "null_gain": 1.0}
#: the corridor's TSRRT defaults: those of both problems, fold moves in place of half of the posture moves and
#: restarts after 500 iterations without progress (module docstring, "TSRRT on these problems")
CORRIDOR_TSRRT_DEFAULTS: dict[str, Any] = {**TSRRT_DEFAULTS, "fold_fraction": 0.5, "restart_patience": 500}
#: the constricted problem's TSRRT defaults: those of both problems, fold moves in place of half of the posture moves,
#: and the goal bias's samples to the nodes that see the goal (module docstring, "TSRRT on these problems")
CONSTRICTED_TSRRT_DEFAULTS: dict[str, Any] = {
    **TSRRT_DEFAULTS,
    "fold_fraction": 0.5,
    "goal_visibility": True,
    "trees": 2,
}
#: the key of ``Problem.extras`` the registry reads them from (``planner_registry.ts_rrt.PROBLEM_DEFAULTS``)
TSRRT_DEFAULTS_KEY = "tsrrt_defaults"

#: what these problems fix (OMPL's chain, start and tolerance) or do not use (dynamics)
_FIXED = (
    "obstacles",
    "start",
    "start_angle",
    "goal_position",
    "total_length",
    "joint_limit",
    "mode",
    "total_mass",
    "effort_limit",
    "damping",
    "integrator",
    "integration_step",
    "dynamics_model",
    "max_pinocchio_dofs",
    "velocity_weight",
)


def _params(low: int, why: str) -> list[Param]:
    params = []
    for p in arm_params(_FIXED, goal_radius=GOAL_TOLERANCE, link_radius=LINK_RADIUS, task_sampler="free"):
        if p.name == "n_links":
            p = Param(
                "n_links",
                "int",
                10,
                f"number of links N of the unit-length chain (N >= {low}: {why})",
                low=low,
                high=5000,
            )
        elif p.name == "link_radius":
            p = Param("link_radius", "float", LINK_RADIUS, "capsule radius [m] (OMPL's links are segments)", low=1e-9)
        elif p.name == "clearance_distance":
            p = Param(
                "clearance_distance",
                "float",
                None,
                "influence distance d_0 of the joints' clearance potential, TSRRT's null_space = clearance [m] "
                "(default half the passage's half-width: the corridor strip's height / 4, the channel's 1/(2N))",
                low=1e-9,
            )
        elif p.name == "self_collision":
            p = Param("self_collision", "bool", True, "check links against each other (OMPL's demo does)")
        params.append(p)
    return params


def corridor_half_width(n: int) -> float:
    """Half the height of the corridor's bottom strip (and half the slot's width) for ``n`` links [m]."""
    return 0.5 * (1.0 / n) * (1.1 * math.pi + math.log(n) / n)


def constricted_half_width(n: int) -> float:
    """The half-width ``1/N`` of the constricted problem's channel for ``n`` links [m]."""
    return 1.0 / n


def _build(name: str, v: dict[str, Any], geometry: Any, half_width: Any) -> Problem:
    n = v["n_links"]
    boxes, base_y, goal = geometry(n)
    for x0, x1, y0, y1 in boxes:
        if not (x1 > x0 and y1 > y0):
            raise InvalidProblemError(f"{name}: N = {n} links leaves an empty obstacle {(x0, x1, y0, y1)}")
    values = {**PROBLEMS["arm"].resolve({}), **v}
    values["obstacles"] = [_box(x0, x1, y0, y1, base_y) for x0, x1, y0, y1 in boxes] + _walls(base_y, v["link_radius"])
    values["mode"] = "kinematic"
    values["total_length"] = 1.0
    values["joint_limit"] = math.pi
    values["start"] = [0.0] * n
    values["goal_position"] = [goal[0], goal[1] - base_y]
    if values.get("clearance_distance") is None:  # the joints keep to the middle half of the passage
        values["clearance_distance"] = 0.5 * half_width(n)
    problem = build_arm(values, name, f"OMPL's PlanarManipulator {name} problem, {n} links")
    problem.extras[TSRRT_DEFAULTS_KEY] = dict(TSRRT_DEFAULTS)
    sampler = problem.extras.get("task_sampler")
    if isinstance(sampler, FreeHandSampler):  # which hands see a task sample (TSRRT's task_visible)
        problem.extras["task_visible"] = sampler.visible
    return problem


@register_problem(
    "corridor",
    "OMPL's PlanarManipulator corridor: the unit-length N-link arm up a slot of width ~3.5/N",
    _params(7, "the boxes vanish below"),
)
def build_corridor(v: dict[str, Any]) -> Problem:
    """OMPL's corridor problem (module docstring) for ``v["n_links"]`` links."""
    problem = _build("corridor", v, corridor_geometry, corridor_half_width)
    problem.extras[TSRRT_DEFAULTS_KEY] = dict(CORRIDOR_TSRRT_DEFAULTS)
    return problem


@register_problem(
    "constricted",
    "OMPL's PlanarManipulator constricted: the N-link arm's first half in a channel, the goal behind a plate",
    _params(3, "the channel's walls vanish below"),
)
def build_constricted(v: dict[str, Any]) -> Problem:
    """OMPL's constricted problem (module docstring) for ``v["n_links"]`` links."""
    problem = _build("constricted", v, constricted_geometry, constricted_half_width)
    problem.extras[TSRRT_DEFAULTS_KEY] = dict(CONSTRICTED_TSRRT_DEFAULTS)
    return problem
