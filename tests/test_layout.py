"""The package's layout: no import circle, layers that point one way (docs/architecture.md).

The imports are read from the source (every ``import`` and ``from ... import`` of the package,
at the top of a module or inside a function, except those under ``if TYPE_CHECKING:``, which
never run), so a lazy import that closes a circle or reaches up a layer fails here too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "ompl_taskspace"
#: folders installed as subpackages of ``ompl_taskspace`` (pyproject.toml's package-dir)
TOP_LEVEL = ("planners", "spaces", "robots")

#: each module's layer, by the longest matching name prefix; a module may import its own layer
#: (without a circle) and the layers below it, never one above
LAYERS: dict[str, int] = {
    "ompl_taskspace": 0,
    "ompl_taskspace.core": 0,
    "ompl_taskspace.robots": 1,
    "ompl_taskspace.spaces": 1,
    "ompl_taskspace.controllers": 2,
    "ompl_taskspace.planners": 3,
    "ompl_taskspace.locomotion": 4,
    "ompl_taskspace.problems": 4,
    "ompl_taskspace.setup": 5,
    "ompl_taskspace.planner_registry": 5,
    "ompl_taskspace.config": 5,
    "ompl_taskspace.plan": 5,
    "ompl_taskspace.trajectory": 5,
    "ompl_taskspace.replay": 6,
    "ompl_taskspace.benchmark": 6,
    "ompl_taskspace.cli": 7,
    "ompl_taskspace.__main__": 7,
}
LAYER_NAMES = [
    "core",
    "spaces/robots",
    "controllers",
    "planners",
    "locomotion/problems",
    "setup/registry",
    "replay/benchmark",
    "cli",
]


def _module_files() -> dict[str, Path]:
    files: dict[str, Path] = {}
    roots = [(ROOT / PACKAGE, [PACKAGE])] + [(ROOT / d, [PACKAGE, d]) for d in TOP_LEVEL]
    for base, prefix in roots:
        for path in base.rglob("*.py"):
            parts = prefix + list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            files[".".join(parts)] = path
    return files


MODULES = _module_files()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(name: str, path: Path, annotations: bool = False) -> set[str]:
    """The package modules ``name`` imports when it runs (and, with ``annotations``, for its type hints)."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node) and not annotations:
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name in MODULES)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            for alias in node.names:
                target = f"{base}.{alias.name}"
                if target in MODULES:
                    found.add(target)
                elif base in MODULES:
                    found.add(base)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    found.discard(name)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(name: str) -> int:
    best = max((p for p in LAYERS if name == p or name.startswith(p + ".")), key=len)
    return LAYERS[best]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def test_the_walker_sees_the_package() -> None:
    assert "ompl_taskspace.planners.ts_rrt" in MODULES and "ompl_taskspace.core.problem" in MODULES
    assert "ompl_taskspace.spaces.task_space" in GRAPH["ompl_taskspace.planners.ts_rrt"]
    assert all(_layer(m) >= 0 for m in MODULES)


def test_the_walker_finds_a_circle_and_an_upward_import(tmp_path: Path) -> None:
    """The checks below can fail: a made-up circle is found, including one closed by a lazy import."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    source = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import ompl_taskspace.cli\ndef f():\n    import ompl_taskspace.setup\n"
    path = tmp_path / "probe.py"
    path.write_text(source)
    assert _imports("ompl_taskspace.core.probe", path) == {"ompl_taskspace.setup"}


def test_no_import_circle() -> None:
    cycles = _cycles(GRAPH)
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_import_circle_even_in_type_hints() -> None:
    """Imports made only for type hints (``if TYPE_CHECKING:``) close no circle either.

    They may name a type of a layer above (core's dynamics and collision checkers are typed with
    the robot model they are given), but never one that imports them back."""
    graph = {name: _imports(name, path, annotations=True) for name, path in MODULES.items()}
    cycles = _cycles(graph)
    assert not cycles, "import circles through type hints:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_layers_point_one_way() -> None:
    upward = sorted(
        f"{m} ({LAYER_NAMES[_layer(m)]}) imports {t} ({LAYER_NAMES[_layer(t)]})"
        for m, targets in GRAPH.items()
        for t in targets
        if _layer(t) > _layer(m)
    )
    assert not upward, "imports that point up a layer:\n" + "\n".join(upward)


@pytest.mark.parametrize(
    "forbidden", ["problems", "benchmark", "replay", "cli", "planner_registry", "setup", "core.problem", "core.params"]
)
def test_planners_know_no_application(forbidden: str) -> None:
    target = f"{PACKAGE}.{forbidden}"
    bad = sorted(
        f"{m} imports {t}"
        for m, targets in GRAPH.items()
        if m.startswith(f"{PACKAGE}.planners")
        for t in targets
        if t == target or t.startswith(target + ".")
    )
    assert not bad, "\n".join(bad)


def test_every_module_has_a_layer() -> None:
    for name in MODULES:
        assert any(name == p or name.startswith(p + ".") for p in LAYERS), name


def test_the_public_api_is_where_the_docs_say() -> None:
    """One documented place each (README, docs/architecture.md): the imports a user writes."""
    import ompl_taskspace.planners as planners
    from ompl_taskspace.planners import (
        RGRRT,
        TSRRT,
        BoundingRRT,
        BoundingRRTOptions,
        KinodynamicTSRRT,
        RGRRTOptions,
        TSRRTOptions,
    )
    from ompl_taskspace.problems import make_problem, problem_spec
    from ompl_taskspace.setup import make_setup
    from ompl_taskspace.spaces.task_space import FunctionTaskSpace
    from ompl_taskspace.trajectory import Trajectory

    exported = (TSRRT, TSRRTOptions, RGRRT, RGRRTOptions, BoundingRRT, BoundingRRTOptions, KinodynamicTSRRT)
    assert {c.__name__ for c in exported} <= set(planners.__all__)  # (their names: test_planner_registry.py)
    assert all(c.__module__.startswith("ompl_taskspace.planners.") for c in exported)
    assert all(callable(f) for f in (make_problem, problem_spec, make_setup, FunctionTaskSpace, Trajectory))
