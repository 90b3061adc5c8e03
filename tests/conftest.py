"""Test-session settings shared by every test module."""

from __future__ import annotations

import importlib.util
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from ompl import base as ob
from ompl import util as ou

from ompl_taskspace.core.exit_noise import silence_exit_noise
from ompl_taskspace.core.termination import call_count_condition

# OMPL's informational messages would drown pytest's output; warnings and errors still show.
ou.setLogLevel(ou.LOG_WARN)


@pytest.fixture(autouse=True)
def _reachable_sets_read_the_condition_by_count_only(monkeypatch: pytest.MonkeyPatch) -> None:
    """RG-RRT also reads the termination condition inside a reachable set once the set has propagated for
    ``SET_READ_AFTER`` seconds of wall clock: under the tests' call budgets (``check_budget``) the number of
    reads, and so the trees, would then depend on the machine's speed. Off in the tests; the tests of that
    read set it themselves."""
    from ompl_taskspace.planners import rg_rrt

    monkeypatch.setattr(rg_rrt, "SET_READ_AFTER", math.inf)


@pytest.fixture(autouse=True)
def _ompl_log_level_restored() -> Iterator[None]:
    """OMPL's log level is the process's: a test that runs the CLI in process (``--log-level``) would otherwise
    leave it for the next, whose OMPL warnings then never reach the log (tests that read them failed by order)."""
    level = ou.getLogLevel()
    yield
    ou.setLogLevel(level)


def check_budget(calls: int) -> ob.PlannerTerminationCondition:
    """A termination condition that allows ``calls`` checks: a solve limited by it does not depend on
    the machine's load, as a wall-clock limit would (``from conftest import check_budget``)."""
    return call_count_condition(calls)


def assert_tree_replays(setup: object, planner: object) -> None:
    """Every edge of a TSRRT-like planner's tree re-propagates through OMPL to its stored state and every
    state is valid (``from conftest import assert_tree_replays``; the planner's ``system``, ``X``,
    ``parent``, ``U``, ``steps`` and ``tree_size``)."""
    si = setup.getSpaceInformation()  # type: ignore[attr-defined]
    space, cspace = si.getStateSpace(), si.getControlSpace()
    a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
    sysm = planner.system  # type: ignore[attr-defined]
    X, parent = planner.X.view, planner.parent.view  # type: ignore[attr-defined]
    for k in range(1, planner.tree_size):  # type: ignore[attr-defined]
        sysm.write(X[parent[k]], a)
        sysm.write_control(planner.U[k], u)  # type: ignore[attr-defined]
        si.propagate(a, u, int(planner.steps[k]), b)  # type: ignore[attr-defined]
        np.testing.assert_allclose(sysm.read(b), X[k], rtol=0, atol=1e-12)
        assert si.isValid(b)


def tsrrt_planner(setup: object, params: dict[str, object]) -> object:
    """A TSRRT made by the planner registry from ``params`` (its parameter names and values), set on the
    OMPL ``setup`` and the setup cleared, not yet solved (``from conftest import tsrrt_planner``)."""
    from ompl_taskspace.planner_registry import make_planner

    planner = make_planner("tsrrt", setup, params)  # type: ignore[arg-type]
    setup.setPlanner(planner)  # type: ignore[attr-defined]
    setup.clear()  # type: ignore[attr-defined]
    return planner


def solve_tsrrt(setup: object, params: dict[str, object], budget: int) -> object:
    """:func:`tsrrt_planner` solved within ``budget`` termination checks (:func:`check_budget`), asserted to
    have ended without an error (``from conftest import solve_tsrrt``)."""
    planner = tsrrt_planner(setup, params)
    setup.solve(check_budget(budget))  # type: ignore[attr-defined]
    assert planner.last_error is None  # type: ignore[attr-defined]
    return planner


def passive_arm_settings(**overrides: object) -> dict[str, object]:
    """The TSRRT+PFL tests' ``passive-arm`` problem keys: a 3-link arm at a 10 ms control step (the benchmark's
    physical settings: 3 N m, semi-implicit Euler at 2 ms), with ``overrides`` added after them, a fresh dict each
    call (``from conftest import passive_arm_settings``)."""
    return {
        "n_links": 3,
        "effort_limit": 3.0,
        "damping": 0.005,
        "integrator": "semi_implicit_euler",
        "integration_step": 0.002,
        "propagation_step": 0.01,
        **overrides,
    }


def near_upright_settings() -> dict[str, object]:
    """:func:`passive_arm_settings` in the ``com_hip`` task space started near the upright, the goal at its default
    radius 0.5: the first extensions end near the goal, not in it (the capture rollouts' case)."""
    return passive_arm_settings(task_space="com_hip", start="2.75 0.3 -0.25 1.0 -2.0 2.5")


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def benchmark_script(name: str) -> ModuleType:
    """The script ``benchmarks/<name>.py`` loaded as a module (``from conftest import benchmark_script``);
    the benchmarks folder is on ``sys.path`` while it loads, for the scripts' imports of each other, and the
    module is registered in ``sys.modules`` under ``name`` (a script's dataclasses look their module up there)."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(BENCHMARKS))


def pytest_unconfigure(config: object) -> None:
    # nanobind's leak report at exit (docs/ompl_bindings.md) would follow pytest's summary; the
    # package's own filter drops it and keeps anything else written to stderr
    silence_exit_noise()
