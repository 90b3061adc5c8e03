"""Targets: declared expectations that ``RESULTS.md`` reports as met or MISSED.

A target is a ``[benchmark]`` line ``target.<planner>.<metric> = <value> [vs <planners>] [@ <where>]``:

* ``<planner>``: a planner's display name, or its kind (``tsrrt``) when there is one of that kind;
* ``<metric>``: ``<quantity>_<kind>`` with quantity ``success`` (fraction of runs with an exact
  solution), ``time_median`` [s] (all runs; an unsolved run counts with the time it used),
  ``nodes_median`` (graph states), ``propagations_median`` or ``memory_median`` [MB], and kind
  ``min`` / ``max`` (bounds on the value) or ``ratio_min`` / ``ratio_max`` (bounds on the value
  divided by the reference planners' best value); ``success`` alone means ``success_min``;
* ``<value>``: a number (``0.95`` or ``95%``);
* ``vs <planners>``: the reference of a ratio target, one planner or several
  (``vs rrt, kpiece, est``: the best of them); default: the ``baseline``;
* ``@ <where>``: only the experiments with these problem parameter values (``@ n_links=1500``,
  usually swept values); default: every experiment. A target no experiment matches (a sweep
  narrowed by ``--set``) is listed as not evaluated.

Examples::

    target.tsrrt.success = 1.0
    target.tsrrt.time_median_max = 10 @ n_links=1500
    target.rgrrt.nodes_median_ratio_max = 0.2 vs rrt @ torque_limit=1
    target.rgrrt.time_median_ratio_max = 0.5 vs rrt, kpiece, est

A target with no data (say, no solved run to take a median from) is MISSED.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ompl_taskspace.benchmark.stats import PlannerStats
from ompl_taskspace.core.exceptions import OmplTaskspaceError
from ompl_taskspace.core.params import Param, eval_number

#: quantity -> (description, unit, higher is better)
QUANTITIES: dict[str, tuple[str, str, bool]] = {
    "success": ("success rate", "", True),
    "time_median": ("median time", "s", False),
    "nodes_median": ("median tree size", "states", False),
    "propagations_median": ("median propagations", "", False),
    "memory_median": ("median memory", "MB", False),
}
KINDS = ("ratio_min", "ratio_max", "min", "max")


class TargetError(OmplTaskspaceError, ValueError):
    """A target line that cannot be read."""


@dataclass(frozen=True)
class Target:
    """One declared target.

    Attributes:
        key: The key as written (``target.tsrrt.success``).
        planner: Display name of the planner it is about.
        quantity: A key of :data:`QUANTITIES`.
        kind: One of :data:`KINDS`.
        value: The bound.
        versus: Reference planners of a ratio target (display names).
        where: Swept values selecting the experiments, ``(name, typed value)``.
        text: The value as written.
        line: Line in the config file (0: from ``--set``).
    """

    key: str
    planner: str
    quantity: str
    kind: str
    value: float
    versus: tuple[str, ...] = ()
    where: tuple[tuple[str, Any], ...] = ()
    text: str = ""
    line: int = 0

    @property
    def is_ratio(self) -> bool:
        return self.kind.startswith("ratio")

    def requirement(self) -> str:
        """``"≥ 0.95"``, ``"≤ 10 s"``, ``"≤ 0.2 × best of RRT, KPIECE1"``."""
        op = "≥" if self.kind.endswith("min") else "≤"
        if self.is_ratio:
            ref = self.versus[0] if len(self.versus) == 1 else "best of " + ", ".join(self.versus)
            return f"{op} {self.value:g} × {ref}"
        unit = QUANTITIES[self.quantity][1]
        return f"{op} {self.value:g}" + (f" {unit}" if unit and unit != "states" else "")

    def applies_to(self, values: Mapping[str, Any]) -> bool:
        """Whether an experiment with these problem parameter values is selected by ``@``."""
        return all(_same(values.get(name), want) for name, want in self.where)


def _same(have: Any, want: Any) -> bool:
    if isinstance(want, int | float) and not isinstance(want, bool) and isinstance(have, int | float):
        return math.isclose(float(have), float(want), rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(want, list) and isinstance(have, list | tuple):
        return len(want) == len(have) and all(_same(h, w) for h, w in zip(have, want, strict=True))
    return bool(have == want)


@dataclass(frozen=True)
class TargetResult:
    """A target evaluated on one experiment.

    Attributes:
        target: The target.
        experiment: The experiment's label (its swept values, ``""`` without a sweep).
        actual: The planner's value (the ratio, for ratio targets), None without data.
        reference: The reference value of a ratio target.
        met: Whether the bound holds (on a development set that is not a met target: see :attr:`status`).
        note: Why there is no value, when there is none.
        counts: Whether the run was on an evaluation set, where a bound that holds is a met target.
    """

    target: Target
    experiment: str
    actual: float | None
    reference: float | None
    met: bool
    note: str = ""
    counts: bool = True

    @property
    def status(self) -> str:
        """``met`` or ``MISSED`` on an evaluation set; on a development set ``holds (...)`` or ``MISSED``."""
        if not self.met:
            return "MISSED"
        return "met" if self.counts else "holds (development set: not evaluated as met)"


def parse_metric(metric: str) -> tuple[str, str]:
    """``"time_median_max"`` -> ``("time_median", "max")``; ``"success"`` -> ``("success", "min")``."""
    if metric in QUANTITIES:
        return metric, "min" if QUANTITIES[metric][2] else "max"
    for kind in KINDS:
        if metric.endswith("_" + kind) and metric[: -len(kind) - 1] in QUANTITIES:
            return metric[: -len(kind) - 1], kind
    valid = [f"{q}_{k}" for q in QUANTITIES for k in KINDS]
    raise TargetError(f"unknown target metric '{metric}'; valid metrics are: success, {', '.join(valid)}")


def parse_target(
    key: str,
    text: str,
    resolve: Callable[[str], str],
    params: Mapping[str, Param],
    baseline: str,
    line: int = 0,
) -> Target:
    """Read ``target.<planner>.<metric> = <value> [vs <planners>] [@ <where>]``.

    Args:
        key: The key (``target.tsrrt.success``).
        text: The value.
        resolve: Planner reference (display name or kind) -> display name; raises on unknown names.
        params: The problem's parameters by name (those ``@`` may name).
        baseline: Display name of the default reference of ratio targets.
        line: Line in the config file.

    Raises:
        TargetError: Anything malformed, with what was expected.
    """
    parts = key.split(".")
    if len(parts) < 3 or parts[0] != "target" or not parts[-1] or not all(parts[1:-1]):
        raise TargetError("a target key is target.<planner>.<metric>, e.g. target.tsrrt.success")
    planner = resolve(".".join(parts[1:-1]))
    quantity, kind = parse_metric(parts[-1])
    left, _, where_text = text.partition("@")
    number_text, *vs = re.split(r"\s+vs\s+", " " + left.strip() + " ", maxsplit=1)
    number_text = number_text.strip()
    if not number_text:
        raise TargetError("a target needs a value, e.g. 0.95 or 95%")
    try:
        value = eval_number(number_text[:-1]) / 100.0 if number_text.endswith("%") else eval_number(number_text)
    except ValueError:
        raise TargetError(f"'{number_text}' is not a number (a target value is like 0.95, 95% or 10)") from None
    if math.isnan(value):
        raise TargetError("a target value cannot be NaN")
    if not math.isfinite(value):
        raise TargetError(f"'{number_text}': a target value must be finite (an infinite one is met or missed always)")
    if quantity == "success" and not kind.startswith("ratio") and not 0.0 <= value <= 1.0:
        raise TargetError(f"'{number_text}': a success rate is in [0, 1] (0% to 100%)")
    if kind.startswith("ratio") and not value > 0:
        raise TargetError(f"'{number_text}': a ratio target is positive")
    if value < 0:
        raise TargetError(f"'{number_text}': a {quantity.replace('_', ' ')} is not negative")
    versus: tuple[str, ...] = ()
    if vs:
        if not kind.startswith("ratio"):
            raise TargetError(f"'vs' is only for ratio targets ({quantity}_ratio_min, {quantity}_ratio_max)")
        refs = vs[0].strip()
        m = re.fullmatch(r"best\s*\((.*)\)", refs)
        names = [r.strip() for r in (m.group(1) if m else refs).split(",")]
        if not all(names):
            raise TargetError(f"'vs {refs}': expected planner names separated by commas")
        versus = tuple(resolve(n) for n in names)
    elif kind.startswith("ratio"):
        versus = (baseline,)
    where: list[tuple[str, Any]] = []
    if where_text.strip():
        for item in where_text.split(","):
            name, eq, raw = item.partition("=")
            name, raw = name.strip(), raw.strip()
            if not eq or not name or not raw:
                raise TargetError(f"'@ {where_text.strip()}': expected swept values like @ n_links=1500")
            if name not in params:
                raise TargetError(
                    f"'@ {name}': not a parameter of the problem; its parameters are: {', '.join(params)}"
                )
            where.append((name, params[name].parse(raw)))
    return Target(key, planner, quantity, kind, float(value), versus, tuple(where), text.strip(), line)


def quantity_of(stats: PlannerStats, quantity: str) -> float | None:
    """The value of ``quantity`` in a planner's statistics (None without data)."""
    return {
        "success": stats.success_rate if stats.runs else None,
        "time_median": stats.time_median,
        "nodes_median": stats.nodes_median,
        "propagations_median": stats.propagations_median,
        "memory_median": stats.memory_median,
    }[quantity]


def evaluate_targets(
    targets: Sequence[Target],
    experiments: Sequence[tuple[str, Mapping[str, Any], Mapping[str, PlannerStats]]],
    counts: bool = True,
) -> list[TargetResult]:
    """Evaluate every target on every experiment it applies to.

    Args:
        targets: The targets.
        experiments: ``(label, swept values, statistics by planner display name)`` per experiment.
        counts: Whether the runs are on an evaluation set (a bound that holds is then a met target).
    """
    out = []
    for target in targets:
        higher_better = QUANTITIES[target.quantity][2]
        for label, values, stats in experiments:
            if not target.applies_to(values):
                continue
            actual = quantity_of(stats[target.planner], target.quantity) if target.planner in stats else None
            reference = None
            note = ""
            if actual is None:
                note = "no data"
            elif target.is_ratio:
                found = [quantity_of(stats[r], target.quantity) for r in target.versus if r in stats]
                refs = [r for r in found if r is not None]
                if not refs:
                    actual, note = None, "no reference data"
                else:
                    reference = max(refs) if higher_better else min(refs)
                    if reference == 0:
                        actual = math.inf if actual > 0 else 1.0
                    else:
                        actual = actual / reference
            if actual is None:
                met = False
            elif target.kind.endswith("min"):
                met = actual >= target.value
            else:
                met = actual <= target.value
            out.append(TargetResult(target, label, actual, reference, met, note, counts))
    return out
