"""Planners by name, for the CLI and the benchmark configs: OMPL's own and the package's.

``make_planner("rrt", setup, {"goal_bias": "0.1"})`` returns a configured planner on the
setup's SpaceInformation. Parameters are validated against each planner's schema; an unknown
planner or parameter lists the valid ones. OMPL's control planners as bound in ompl 2.0.1:

* ``rrt`` (``oc.RRT``): parameters ``goal_bias``, ``intermediate_states``;
* ``kpiece`` (``oc.KPIECE1``) and ``est`` (``oc.EST``): use the setup's default projection
  (the problem's task space); the bindings expose none of their parameter setters.

``oc.SST`` and ``oc.PDST`` cannot be constructed from Python in ompl 2.0.1 (STACK_NOTES.md).
The package's planners (``tsrrt``, ``rgrrt``) register themselves here when their modules load.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from ompl import control as oc

from ompl_taskspace.core.exceptions import UnknownNameError
from ompl_taskspace.core.params import Param


@dataclass(frozen=True)
class PlannerSpec:
    """A planner by name: how to build it and which parameters it takes.

    Attributes:
        name: Name in configs and on the command line.
        description: One line.
        build: ``build(setup, values) -> planner`` with validated parameter values.
        params: Parameter schema.
        python: Whether the planner is written in Python (its runs are isolated in a process
            by the benchmark runner, and its counters come from its own record).
    """

    name: str
    description: str
    build: Callable[[Any, dict[str, Any]], Any]
    params: tuple[Param, ...] = ()
    python: bool = False
    defaults: dict[str, Any] = field(default_factory=dict)

    def param(self, key: str, where: str = "") -> Param:
        for p in self.params:
            if p.name == key:
                return p
        raise UnknownNameError(
            "parameter", key, [p.name for p in self.params], f"{where + ': ' if where else ''}planner '{self.name}'"
        )

    def parse(self, values: Mapping[str, Any], where: str = "") -> dict[str, Any]:
        return {k: self.param(k, where).parse(v, where) for k, v in values.items()}


PLANNERS: dict[str, PlannerSpec] = {}


def register_planner(spec: PlannerSpec) -> PlannerSpec:
    PLANNERS[spec.name] = spec
    return spec


def _load_package_planners() -> None:
    try:  # the package's planners register themselves on import
        import ompl_taskspace.planners  # noqa: F401
    except ImportError:  # pragma: no cover - a broken install; OMPL's planners still work
        pass


def planner_spec(name: str, where: str = "") -> PlannerSpec:
    """The registered planner ``name``; an unknown name lists the registered ones."""
    _load_package_planners()
    if name not in PLANNERS:
        raise UnknownNameError("planner", name, PLANNERS, where)
    return PLANNERS[name]


def make_planner(name: str, setup: Any, params: Mapping[str, Any] | None = None, where: str = "") -> Any:
    """A planner ``name`` on ``setup``'s SpaceInformation, with validated parameters."""
    spec = planner_spec(name, where)
    return spec.build(setup, spec.parse(params or {}, where))


def _rrt(setup: Any, v: dict[str, Any]) -> Any:
    planner = oc.RRT(setup.getSpaceInformation())
    if "goal_bias" in v:
        planner.setGoalBias(v["goal_bias"])
    if "intermediate_states" in v:
        planner.setIntermediateStates(v["intermediate_states"])
    return planner


register_planner(
    PlannerSpec(
        "rrt",
        "OMPL control::RRT (C++), in the full state space",
        _rrt,
        (
            Param("goal_bias", "float", 0.05, "probability of sampling the goal", low=0.0, high=1.0),
            Param("intermediate_states", "bool", False, "add the intermediate states of each motion to the tree"),
        ),
    )
)
register_planner(
    PlannerSpec(
        "kpiece",
        "OMPL control::KPIECE1 (C++), on the task-space projection",
        lambda s, v: oc.KPIECE1(s.getSpaceInformation()),
    )
)
register_planner(
    PlannerSpec(
        "est", "OMPL control::EST (C++), on the task-space projection", lambda s, v: oc.EST(s.getSpaceInformation())
    )
)
