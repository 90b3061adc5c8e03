"""Parameter sweeps: one experiment per value (or per combination of values) of problem parameters.

In ``[problem]``, a scalar parameter (number, boolean, choice) with comma-separated values
(``n_links = 10, 100, 1000``) and any parameter with ``|``-separated values
(``goal = 3.14 0 | 3.0 0``; vectors are space-separated, so commas cannot separate their sweep
values) is swept. Several swept parameters give their Cartesian product, the first one varying
slowest. Each experiment is tagged with its swept values (``Benchmark.addExperimentParameter``),
which Planner Arena shows as benchmark parameters.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ompl_taskspace.core.params import Param

#: most experiments a sweep may make (the product of the swept parameters' numbers of values)
MAX_EXPERIMENTS = 10_000
#: parameter kinds whose sweep values may be separated by commas
COMMA_SWEEPABLE = frozenset({"float", "int", "bool", "choice"})


def split_sweep(param: Param, raw: str) -> list[str]:
    """The sweep values in ``raw`` (a single value is a one-element list).

    Raises:
        ValueError: An empty sweep value (``1, , 2``).
    """
    if "|" in raw:
        parts = raw.split("|")
    elif param.kind in COMMA_SWEEPABLE and "," in raw:
        parts = raw.split(",")
    else:
        return [raw.strip()]
    parts = [p.strip() for p in parts]
    if any(not p for p in parts):
        raise ValueError(f"'{raw}' has an empty sweep value")
    return parts


def sql_type(param: Param) -> str:
    """The SQL type of an experiment parameter in the OMPL log (and the Planner Arena database)."""
    return {"int": "INTEGER", "float": "REAL", "bool": "BOOLEAN"}.get(param.kind, "TEXT")


def log_value(param: Param, typed: Any, raw: str) -> str:
    """An experiment parameter's value as written into the log."""
    if param.kind == "bool":
        return "1" if typed else "0"
    if param.kind == "int":
        return str(int(typed))
    if param.kind == "float":
        return f"{typed:.15g}"
    if param.kind == "floats":
        return " ".join(f"{v:.15g}" for v in typed)
    return " ".join(raw.split())


@dataclass(frozen=True)
class SweepPoint:
    """One combination of swept values.

    Attributes:
        overrides: ``(key, raw text)`` for every swept parameter.
        parameters: ``(key, sql type, logged value)`` for ``addExperimentParameter``.
        values: ``(key, typed value)``.
    """

    overrides: tuple[tuple[str, str], ...]
    parameters: tuple[tuple[str, str, str], ...]
    values: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        """``"n_links=10, torque_limit=2"``, or ``""`` without a sweep."""
        return ", ".join(f"{name}={value}" for name, _, value in self.parameters)

    @property
    def slug(self) -> str:
        """The label as a file-name part (``n_links_10``)."""
        return re.sub(r"[^A-Za-z0-9.+-]+", "_", "_".join(f"{n}_{v}" for n, _, v in self.parameters)).strip("_")


def sweep_size(swept: Sequence[tuple[Param, Sequence[str]]]) -> int:
    """The number of experiments of a sweep (the product of its numbers of values), nothing expanded."""
    return math.prod(len(values) for _, values in swept)


def sweep_points(swept: Sequence[tuple[Param, Sequence[str]]]) -> list[SweepPoint]:
    """All combinations of the swept parameters' values (already validated), first slowest.

    Raises:
        ValueError: The sweep makes more than :data:`MAX_EXPERIMENTS` experiments (checked before
            any combination is built).
    """
    size = sweep_size(swept)
    if size > MAX_EXPERIMENTS:
        sizes = " x ".join(f"{len(values)} ({param.name})" for param, values in swept)
        raise ValueError(f"the sweep makes {sizes} = {size} experiments, more than the {MAX_EXPERIMENTS} allowed")
    if not swept:
        return [SweepPoint((), (), ())]
    points = []
    for combo in itertools.product(*[values for _, values in swept]):
        overrides, parameters, values = [], [], []
        for (param, _), raw in zip(swept, combo, strict=True):
            typed = param.parse(raw)
            overrides.append((param.name, raw))
            parameters.append((param.name, sql_type(param), log_value(param, typed, raw)))
            values.append((param.name, typed))
        points.append(SweepPoint(tuple(overrides), tuple(parameters), tuple(values)))
    return points
