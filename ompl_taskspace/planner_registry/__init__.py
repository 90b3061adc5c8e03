"""Planners by name, for the CLI and the benchmark configs: OMPL's own and the package's.

``make_planner("rrt", setup, {"goal_bias": "0.1"})`` returns a configured planner on the
setup's SpaceInformation. Parameters are validated against each planner's schema; an unknown
planner or parameter lists the valid ones.

This is the only layer that knows both the problems and the planners: the planners in
:mod:`ompl_taskspace.planners` are algorithms on an ``oc.SpaceInformation`` and know nothing of
the problems, so each builder here reads what its planner needs from the problem behind a
:class:`~ompl_taskspace.setup.TaskspaceSetup` (its task space, dynamics, validity checker,
extras) and hands it to the planner's constructor. One module per builder family:

* :mod:`.ompl`: OMPL's control planners ``rrt``, ``kpiece``, ``est``;
* :mod:`.ts_rrt`: ``tsrrt``; :mod:`.ts_rrt_pfl`: ``tsrrt_pfl``;
* :mod:`.rg_rrt`: ``rgrrt``; :mod:`.bounding_rrt`: ``bounding_rrt``.

All of them are registered when this module is imported; a plug-in adds its own with
:func:`register_planner`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from ompl_taskspace.core.exceptions import UnknownNameError
from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry import bounding_rrt, ompl, rg_rrt, ts_rrt, ts_rrt_pfl
from ompl_taskspace.planner_registry.spec import PlannerSpec

__all__ = ["PLANNERS", "PlannerSpec", "make_planner", "planner_spec", "register_planner"]

#: the registered planners by name, in the order they were registered
PLANNERS: dict[str, PlannerSpec] = {}
#: largest seed of a planner's ``seed`` parameter (numpy's generators take any non-negative integer;
#: OMPL's and the benchmark's seeds are 64-bit)
MAX_SEED = 2**64 - 1


def _checked(p: Param) -> Param:
    if p.name == "seed" and p.kind == "int":
        return replace(p, low=0 if p.low is None else p.low, high=MAX_SEED if p.high is None else p.high)
    if p.finite is not None or p.kind not in ("float", "int", "floats"):
        return p
    return replace(p, finite=not (isinstance(p.default, float) and math.isinf(p.default)))


def register_planner(spec: PlannerSpec) -> PlannerSpec:
    """Register ``spec`` under its name (a later registration of the name replaces it); returns it.

    As a problem's, a planner's number and vector parameters that do not say otherwise are made
    ``finite`` (finite and within :data:`~ompl_taskspace.core.params.MAX_MAGNITUDE`), so
    ``max_extension_steps = 1e308`` is refused with the key's name; a parameter whose default is
    ``inf`` (no bound) keeps ``inf`` as a value, and ``seed`` is an integer in [0, 2^64 - 1].
    """
    checked = tuple(_checked(p) for p in spec.params)
    spec = replace(spec, params=checked)
    PLANNERS[spec.name] = spec
    return spec


def planner_spec(name: str, where: str = "") -> PlannerSpec:
    """The registered planner ``name``; an unknown name lists the registered ones."""
    if name not in PLANNERS:
        raise UnknownNameError("planner", name, PLANNERS, where)
    return PLANNERS[name]


def make_planner(name: str, setup: Any, params: Mapping[str, Any] | None = None, where: str = "") -> Any:
    """A planner ``name`` on ``setup``'s SpaceInformation, with validated parameters."""
    spec = planner_spec(name, where)
    return spec.build(setup, spec.parse(params or {}, where))


for _spec in (*ompl.SPECS, bounding_rrt.SPEC, rg_rrt.SPEC, ts_rrt.SPEC, ts_rrt_pfl.SPEC):
    register_planner(_spec)
del _spec
