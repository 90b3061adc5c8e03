"""Test-session settings shared by every test module."""

from __future__ import annotations

import atexit
import importlib.util
import os
import sys
from pathlib import Path
from types import ModuleType

from ompl import base as ob
from ompl import util as ou

# OMPL's informational messages would drown pytest's output; warnings and errors still show.
ou.setLogLevel(ou.LOG_WARN)


def check_budget(calls: int) -> ob.PlannerTerminationCondition:
    """A termination condition that allows ``calls`` checks: a solve limited by it does not depend on
    the machine's load, as a wall-clock limit would (``from conftest import check_budget``)."""
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > calls

    return ob.PlannerTerminationCondition(stop)


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def benchmark_script(name: str) -> ModuleType:
    """The script ``benchmarks/<name>.py`` loaded as a module (``from conftest import benchmark_script``);
    the benchmarks folder is on ``sys.path`` while it loads, for the scripts' imports of each other."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module
    finally:
        sys.path.remove(str(BENCHMARKS))


def _silence_nanobind_exit_report() -> None:
    # nanobind lists "leaked instances" on stderr when the interpreter exits (cosmetic, see
    # docs/ompl_bindings.md, "The leak report at interpreter exit"); pytest's own report has been printed by then.
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)


def pytest_unconfigure(config: object) -> None:
    atexit.register(_silence_nanobind_exit_report)
