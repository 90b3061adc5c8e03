"""``RESULTS.md`` and ``summary.json``: the generated summary of a benchmark.

The report says what ran (the exact command, the config text, the ``--set`` overrides, every
problem parameter, the seeds), where (machine, versions), and what came out: per experiment a
table of success rates (each with Wilson's 95 % interval), medians and ratios to the baseline
planner; for sweeps a table per planner against the swept values; the seed set and the targets,
each met or MISSED on the evaluation set (on the development set a target that holds is not
counted as met); the plots; every crashed run with what happened, and every unsolved run with its
status. ``summary.json`` has the same numbers for scripts.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.outdir import atomic_write_text
from ompl_taskspace.benchmark.results import BenchmarkResult, ExperimentResult
from ompl_taskspace.benchmark.stats import STATUS_NAMES, PlannerStats, format_rate, number
from ompl_taskspace.benchmark.targets import QUANTITIES, TargetResult


def _f(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, float) and math.isinf(value):
        return "∞"
    return f"{value:.{digits}g}"


def _n(value: float | None) -> str:
    return "–" if value is None else f"{value:.0f}"


def _ratio(a: float | None, b: float | None) -> str:
    if a is None or b is None:
        return "–"
    if b == 0:
        return "–" if a == 0 else "∞"
    return f"{a / b:.2f}"


def _rel(path: Path, base: Path) -> str:
    try:
        return os.path.relpath(path, base)
    except ValueError:
        return str(path)


def _planner_rows(e: ExperimentResult, baseline: str) -> list[str]:
    base = e.stats.get(baseline)
    rows = [
        f"| planner | runs | exact solutions | success [95% interval] | median time [s] | median time, solved [s] "
        f"| median tree size | median propagations | crashes | time / {baseline} | tree size / {baseline} |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, s in e.stats.items():
        rows.append(
            f"| {label} | {s.runs} | {s.solved} | {format_rate(s.solved, s.runs)} | {_f(s.time_median)} "
            f"| {_f(s.time_solved_median)} | {_n(s.nodes_median)} | {_n(s.propagations_median)} | {s.crashes} "
            f"| {_ratio(s.time_median, base.time_median if base else None)} "
            f"| {_ratio(s.nodes_median, base.nodes_median if base else None)} |"
        )
    return rows


def _sweep_rows(results: Sequence[ExperimentResult], sweep: Sequence[str], planner: str) -> list[str]:
    head = " | ".join(sweep)
    rows = [
        f"| {head} | success [95% interval] | median time [s] | median tree size | median propagations |",
        "|" + "---:|" * (len(sweep) + 4),
    ]
    for r in results:
        s: PlannerStats | None = r.stats.get(planner)
        if s is None:
            continue
        vals = " | ".join(str(r.values[p]) for p in sweep)
        rows.append(
            f"| {vals} | {s.solved}/{s.runs}: {format_rate(s.solved, s.runs)} | {_f(s.time_median)} "
            f"| {_n(s.nodes_median)} | {_n(s.propagations_median)} |"
        )
    return rows


def _quantity(quantity: str, value: float | None) -> str:
    if value is None:
        return "–"
    if quantity == "success":
        return f"{100 * value:.0f}%"
    unit = QUANTITIES[quantity][1]
    shown = _n(value) if quantity in ("nodes_median", "propagations_median") else _f(value)
    return shown + (f" {unit}" if unit else "")


def _target_value(t: TargetResult, result: BenchmarkResult) -> str:
    if t.actual is None:
        return t.note or "no data"
    if t.target.is_ratio:
        return f"{t.actual:.3g} (reference {_quantity(t.target.quantity, t.reference)})"
    if t.target.quantity == "success":  # the rate with its Wilson interval, from the experiment's counts
        for e in result.experiments:
            s = e.stats.get(t.target.planner)
            if e.experiment.label == t.experiment and s is not None:
                return f"{s.solved}/{s.runs}: {format_rate(s.solved, s.runs)}"
    return _quantity(t.target.quantity, t.actual)


def _seed_set_text(seed_set: str) -> str:
    if seed_set == "evaluation":
        return "evaluation (no default or setting was chosen on it: targets count)"
    return "development (defaults and settings are chosen on it: targets are not evaluated as met)"


def target_status(holds: bool, counts: bool) -> str:
    """A target's status in a report: met / **MISSED** on the evaluation set; on the development set a bound
    that holds is not counted as met."""
    if not holds:
        return "**MISSED**"
    return "met" if counts else "holds (development set: not evaluated as met)"


def _exact(run: dict[str, str]) -> bool:
    return number(run.get("solved BOOLEAN")) == 1 and number(run.get("approximate solution BOOLEAN")) != 1


def _status(run: dict[str, str]) -> str:
    code = number(run.get("status ENUM"))
    name = STATUS_NAMES[int(code)] if code is not None and 0 <= int(code) < len(STATUS_NAMES) else "no status"
    if number(run.get("approximate solution BOOLEAN")) == 1:
        diff = number(run.get("solution difference REAL"))
        return name + (f" (goal distance {diff:.3g})" if diff is not None else "")
    return name


def _experiment_title(name: str, e: ExperimentResult) -> str:
    return e.experiment.label or name


def write_report(result: BenchmarkResult, machine: dict[str, str], path: Path | None = None) -> Path:
    """Write ``RESULTS.md`` into the output folder (or its text to ``path``, e.g. a temporary name)."""
    spec = result.spec
    out = result.out_dir
    lines: list[str] = []
    w = lines.append
    now = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M:%S %Z")
    w(f"# Benchmark: {spec.name}")
    w("")
    w(f"Generated by ompl-taskspace on {now}. Do not edit: rerun the command to regenerate it.")
    w("")
    w("```bash")
    w(result.command)
    w("```")
    w("")
    planners = []
    for p in spec.planners:
        params = ", ".join(f"{k}={v}" for k, v in p.params)
        planners.append(f"{p.label} (`{p.kind}`{': ' + params if params else ''})")
    total_runs = len(result.records)
    w("| | |")
    w("|---|---|")
    w(f"| problem | `{spec.problem}` |")
    if spec.sweep:
        w(f"| sweep | {', '.join(spec.sweep)}: {len(spec.experiments)} experiments |")
    w(f"| planners | {'; '.join(planners)} |")
    w(
        f"| runs | {spec.run_count} per planner and experiment ({total_runs} in all), "
        f"{spec.time_limit:g} s and {spec.mem_limit:g} MB per run |"
    )
    w(f"| seed | {spec.seed} (every run's seed is derived from it: table below) |")
    w(f"| seed set | {_seed_set_text(spec.seed_set)} |")
    w(f"| baseline | {spec.baseline} |")
    w(f"| isolation | one process per run; {result.jobs} |")
    w(f"| machine | {machine['host']}: {machine['cores']} cores, {machine['cpu']}, {machine['memory']} |")
    w(
        f"| software | {machine['os']}, Python {machine['python']}, ompl {machine['ompl']}, "
        f"ompl-taskspace {machine['ompl-taskspace']}, numpy {machine['numpy']}, pin {machine['pin']}, "
        f"coal {machine['coal']} |"
    )
    if "source" in machine:  # summaries written before the revision was recorded have none
        w(f"| source | ompl-taskspace revision {machine['source']} |")
    w(f"| wall time | {result.elapsed:.1f} s |")
    if result.interrupted:
        w("| **interrupted** | the benchmark was stopped: only the finished runs are reported |")
    w("")
    w(
        "*Success* is an exact solution within the time limit (status *Exact solution*, logged as "
        "`solved = 1, approximate solution = 0`; a run that ended with an approximate solution is logged as "
        "`approximate solution = 1, solved = 0`, status *Approximate solution*, and is not a success), given "
        "with Wilson's 95 % score interval in brackets. "
        "Median times are over all runs, an unsolved run counting with the time it used; "
        "*time, solved* only over solved runs. Tree size is OMPL's `graph states`. Ratios are a planner's "
        f"median divided by {spec.baseline}'s."
    )
    w("")

    # ------------------------------------------------------------------ results
    w("## Results")
    w("")
    for e in result.experiments:
        if len(result.experiments) > 1:
            w(f"### {_experiment_title(spec.name, e)}")
            w("")
        lines.extend(_planner_rows(e, spec.baseline))
        w("")
    if spec.sweep and len(result.experiments) > 1:
        w("## Sweep")
        w("")
        for p in spec.planners:
            w(f"### {p.label}")
            w("")
            lines.extend(_sweep_rows(result.experiments, spec.sweep, p.label))
            w("")

    # ------------------------------------------------------------------ targets
    if spec.targets:
        holds = sum(t.met for t in result.targets)
        w("## Targets")
        w("")
        if spec.targets_count:
            w(
                f"Evaluation set: {holds} of {len(result.targets)} met"
                + (f"; **{len(result.targets) - holds} MISSED**." if holds < len(result.targets) else ".")
            )
        else:
            w(
                f"Development set: targets not evaluated as met (a target counts as met only on the evaluation set); "
                f"{holds} of {len(result.targets)} hold on these seeds"
                + (f", **{len(result.targets) - holds} MISSED**." if holds < len(result.targets) else ".")
            )
        w("")
        w("| target | experiment | required | measured | status |")
        w("|---|---|---|---|---|")
        for t in result.targets:
            status = target_status(t.met, spec.targets_count)
            w(
                f"| `{t.target.key} = {t.target.text}` | {t.experiment or '–'} | {t.target.planner} "
                f"{QUANTITIES[t.target.quantity][0]} {t.target.requirement()} | {_target_value(t, result)} | {status} |"
            )
        evaluated = {id(t.target) for t in result.targets}
        for target in spec.targets:
            if id(target) not in evaluated:
                w(
                    f"| `{target.key} = {target.text}` | no experiment matches | {target.planner} "
                    f"{QUANTITIES[target.quantity][0]} {target.requirement()} | – | not evaluated |"
                )
        w("")

    # ------------------------------------------------------------------ plots
    if result.plots:
        w("## Plots")
        w("")
        for png in result.plots:
            w(f"![{png.stem}]({_rel(png, out)})")
            w("")

    # ------------------------------------------------------------------ failures
    failures = result.failures
    w("## Crashed runs")
    w("")
    w("Runs that crashed (an exception, a killed or dead process) or exceeded the memory limit.")
    w("")
    if not failures:
        w("None: no run crashed or exceeded the memory limit.")
    else:
        w("| experiment | planner | run | seed | what happened |")
        w("|---|---|---:|---:|---|")
        for r in sorted(failures, key=lambda r: r.task.key):
            label = spec.experiments[r.task.experiment].label or spec.name
            what = r.failure.replace("|", "\\|").replace("\n", " ")
            w(f"| {label} | {r.task.label} | {r.task.run + 1} | {r.task.seed} | {what} |")
    w("")
    unsolved = [r for r in result.records if not r.failed and not _exact(r.run)]
    w("## Unsolved runs")
    w("")
    w("Runs that ended without an exact solution (and did not crash), with OMPL's status.")
    w("")
    if not unsolved:
        w("None: every run that did not crash found an exact solution.")
    else:
        w("| experiment | planner | run | seed | status | time [s] |")
        w("|---|---|---:|---:|---|---:|")
        for r in sorted(unsolved, key=lambda r: r.task.key):
            label = spec.experiments[r.task.experiment].label or spec.name
            w(
                f"| {label} | {r.task.label} | {r.task.run + 1} | {r.task.seed} | {_status(r.run)} "
                f"| {_f(number(r.run.get('time REAL')))} |"
            )
    w("")

    # ------------------------------------------------------------------ inputs
    w("## Problem parameters")
    w("")
    w("Every value the problem was built with (defaults included); swept parameters vary per experiment.")
    w("")
    if result.experiments and result.experiments[0].problem_params:
        w("| parameter | value |")
        w("|---|---|")
        for k, v in result.experiments[0].problem_params.items():
            shown = ", ".join(str(r.problem_params.get(k)) for r in result.experiments) if k in spec.sweep else v
            w(f"| {k} | {shown} |")
        w("")
    w("## Seeds")
    w("")
    w("| experiment | run | seed |")
    w("|---|---:|---:|")
    seen = set()
    for r in sorted(result.records, key=lambda r: r.task.key):
        key = (r.task.experiment, r.task.run)
        if key not in seen:
            seen.add(key)
            label = spec.experiments[r.task.experiment].label or spec.name
            w(f"| {label} | {r.task.run + 1} | {r.task.seed} |")
    w("")
    w("## Files")
    w("")
    for log in result.logs:
        w(f"- OMPL log: [{_rel(log, out)}]({_rel(log, out)})")
    if result.database:
        from ompl_taskspace.benchmark.arena import arena_hint

        db = _rel(result.database, out)
        w(f"- Planner Arena database: [{db}]({db}) (`{arena_hint(db)}`, or upload it to plannerarena.org)")
    w(f"- numbers for scripts: [{_rel(result.summary, out)}]({_rel(result.summary, out)})")
    if result.journal is not None:
        j = _rel(result.journal, out)
        w(
            f"- journal of the finished runs (one JSON line per run; `bench --resume` continues it): `{j}`, beside "
            "this report where the benchmark ran (not a result to commit: it records the checkout's path)"
        )
    w("")
    w("## Config")
    w("")
    w(f"`{spec.path}`" + (" with --set " + " ".join(f"`{k}={v}`" for k, v in spec.sets) if spec.sets else "") + ":")
    w("")
    w("```ini")
    lines.extend(spec.text.rstrip("\n").splitlines())
    w("```")
    return atomic_write_text(path or result.report, "\n".join(lines) + "\n")


def _stats_json(s: PlannerStats) -> dict[str, Any]:
    return {
        "runs": s.runs,
        "solved": s.solved,
        "approximate": s.approximate,
        "crashes": s.crashes,
        "memory_exceeded": s.memory_exceeded,
        "success_rate": s.success_rate,
        # Wilson's 95 % score interval of the success rate
        "success_interval": list(s.success_interval),
        "time_median": s.time_median,
        "time_solved_median": s.time_solved_median,
        "nodes_median": s.nodes_median,
        "propagations_median": s.propagations_median,
        "memory_median": s.memory_median,
    }


def _relative_to(file: str | Path, folder: Path) -> str:
    """``file`` relative to ``folder`` when it lies inside it, else as given."""
    try:
        return Path(file).resolve().relative_to(folder.resolve()).as_posix()
    except ValueError:
        return str(file)


def write_summary(result: BenchmarkResult, machine: dict[str, str], path: Path) -> Path:
    """Write ``summary.json``: the report's numbers."""
    spec = result.spec
    data = {
        "name": spec.name,
        "command": result.command,
        "config": str(spec.path),
        "seed": spec.seed,
        "seed_set": spec.seed_set,
        "baseline": spec.baseline,
        "machine": machine,
        "elapsed": result.elapsed,
        "interrupted": result.interrupted,
        # every file the benchmark wrote, relative to the output folder: the next run of the same
        # benchmark removes, by these exact names, those it does not write again
        "files": result.files(),
        "experiments": [
            {
                "label": e.experiment.label,
                "values": {k: v for k, v in e.experiment.values},
                # every value the problem was built with (defaults included), as in RESULTS.md
                "problem_params": dict(e.problem_params),
                # relative to the summary's folder when the log is inside it: no machine path in a result file
                "log": _relative_to(e.log, path.parent),
                "planners": {label: _stats_json(s) for label, s in e.stats.items()},
            }
            for e in result.experiments
        ],
        "targets": [
            {
                "key": t.target.key,
                "value": t.target.text,
                "experiment": t.experiment,
                "measured": t.actual,
                "reference": t.reference,
                # the bound holds on this run's seeds; it counts as met on the evaluation set only
                "holds": t.met,
                "met": t.met and spec.targets_count,
                "note": t.note,
            }
            for t in result.targets
        ],
        "failures": [
            {
                "experiment": r.task.experiment,
                "planner": r.task.label,
                "run": r.task.run,
                "seed": r.task.seed,
                "failure": r.failure,
            }
            for r in result.failures
        ],
    }
    return atomic_write_text(path, json.dumps(data, indent=2, default=str) + "\n")
