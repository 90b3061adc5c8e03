"""Test-session settings shared by every test module."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from ompl import base as ob
from ompl import util as ou

from ompl_taskspace.core.exit_noise import silence_exit_noise
from ompl_taskspace.core.termination import call_count_condition

# OMPL's informational messages would drown pytest's output; warnings and errors still show.
ou.setLogLevel(ou.LOG_WARN)


def check_budget(calls: int) -> ob.PlannerTerminationCondition:
    """A termination condition that allows ``calls`` checks: a solve limited by it does not depend on
    the machine's load, as a wall-clock limit would (``from conftest import check_budget``)."""
    return call_count_condition(calls)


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
