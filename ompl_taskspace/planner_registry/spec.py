"""What the registry knows of a planner: its name, its builder and its parameter schema."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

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
