"""Rules the package keeps because of ompl 2.0.1's Python bindings (docs/ompl_bindings.md).

Each test fails if a workaround is undone, or if the bindings change so that the rule is no
longer needed (then the docs and the workaround need a look).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from ompl import base as ob
from ompl import control as oc

import ompl_taskspace.planners as planners

ROOT = Path(__file__).resolve().parents[1]
SOURCES = sorted(
    p for d in ("ompl_taskspace", "planners", "spaces", "robots") for p in (ROOT / d).rglob("*.py") if p.is_file()
)


def _planner_classes() -> list[type]:
    found = {c for c in vars(planners).values() if isinstance(c, type) and issubclass(c, ob.Planner)}
    return sorted(found, key=lambda c: c.__qualname__)


def test_no_package_planner_overrides_get_planner_data() -> None:
    """C++ calling a Python ``getPlannerData`` override aborts the process (``Benchmark`` calls it
    after every run): no class between a package planner and ``ob.Planner`` defines it."""
    classes = _planner_classes()
    assert {c.__name__ for c in classes} >= {"TSRRT", "RGRRT", "BoundingRRT", "KinodynamicTSRRT", "PlannerBase"}
    for cls in classes:
        for base in cls.__mro__:
            if base is ob.Planner:
                break
            assert "getPlannerData" not in vars(base), f"{base.__qualname__} overrides getPlannerData"


def _calls(tree: ast.AST, name: str) -> list[tuple[ast.Call, bool]]:
    """Calls of a method ``name`` in ``tree``, each with whether it sits inside a loop."""
    out: list[tuple[ast.Call, bool]] = []

    def visit(node: ast.AST, in_loop: bool) -> None:
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == name:
            out.append((node, in_loop))
        loop = in_loop or isinstance(node, ast.For | ast.While | ast.comprehension)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            loop = False  # a function body runs when called, not once per iteration of the loop around it
        for child in ast.iter_child_nodes(node):
            visit(child, loop)

    visit(tree, False)
    return out


def test_controls_are_never_freed_and_never_allocated_per_iteration() -> None:
    """``allocControl`` leaks its value array and ``freeControl`` on it double-frees: the package
    allocates a few scratch controls outside loops and reuses them, and never frees one."""
    freed, in_loops, allocated = [], [], 0
    for path in SOURCES:
        tree = ast.parse(path.read_text(), str(path))
        freed += [f"{path.relative_to(ROOT)}:{c.lineno}" for c, _ in _calls(tree, "freeControl")]
        allocs = _calls(tree, "allocControl")
        allocated += len(allocs)
        in_loops += [f"{path.relative_to(ROOT)}:{c.lineno}" for c, loop in allocs if loop]
    assert allocated > 0, "the scan found no allocControl call at all: is it reading the package?"
    assert not freed, f"freeControl called at {freed}"
    assert not in_loops, f"allocControl called inside a loop at {in_loops}"


def test_the_scan_sees_a_call_inside_a_loop() -> None:
    tree = ast.parse("for i in r:\n    c = si.allocControl()\ndef f():\n    si.allocControl()\nsi.freeControl(c)\n")
    assert [loop for _, loop in _calls(tree, "allocControl")] == [True, False]
    assert len(_calls(tree, "freeControl")) == 1


@pytest.mark.parametrize("name", ["SST", "PDST"])
def test_sst_and_pdst_cannot_be_constructed(name: str) -> None:
    """Why the registry offers neither: the bindings define no constructor for them."""
    space = ob.RealVectorStateSpace(1)
    bounds = ob.RealVectorBounds(1)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    cspace = oc.RealVectorControlSpace(space, 1)
    cspace.setBounds(bounds)
    si = oc.SpaceInformation(space, cspace)
    with pytest.raises(TypeError, match="no constructor"):
        getattr(oc, name)(si)


@pytest.mark.parametrize("name", ["KPIECE1", "EST"])
def test_kpiece_and_est_parameters_cannot_be_reached(name: str) -> None:
    """Why the registry's ``kpiece`` and ``est`` set only their projection grid (and EST's range
    through the valid-state sampler): no setter is bound and ``params()`` cannot be converted."""
    space = ob.RealVectorStateSpace(1)
    bounds = ob.RealVectorBounds(1)
    bounds.setLow(-1.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    cspace = oc.RealVectorControlSpace(space, 1)
    cspace.setBounds(bounds)
    planner = getattr(oc, name)(oc.SpaceInformation(space, cspace))
    own = ("setName", "setProblemDefinition", "setup")
    assert not [m for m in dir(planner) if m.startswith("set") and m not in own]
    with pytest.raises(TypeError, match="ParamSet"):
        planner.params()
