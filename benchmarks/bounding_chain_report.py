"""Chaining bounds beside hop-and-settle bounds: success, time, plan speed and slow nodes per experiment.

``ompl-taskspace bench`` on a config that sweeps the bounding problem's ``settle`` (for example
``benchmarks/bounding_chain_dev.cfg``) writes one OMPL log per sweep point; this script reads them
and writes ``CHAIN_REPORT.md`` next to them: per experiment (its swept values, e.g. terrain and
settle) and planner the runs, the exact solutions with Wilson's 95 % interval, the median time,
and over the exact solutions the plans' forward speed (BoundingRRT's ``plan speed mm per s``
counter: body progress along x per second of the plan's motion, the primitives' simulated times),
their motion time (``plan motion ms``), their share of nodes slower than 0.05 m/s
(``plan slow nodes pct``, the start excluded) and those nodes' median body speed
(``plan node speed mm per s``), then per terrain the ratio of the chaining plans'
median speed to the settling plans' with issue 35's targets (met on an evaluation set, else
*holds*). Several folders (runs of the chaining and the settling primitive made apart on the same
seeds) are read together; the report goes into the first.

    python benchmarks/bounding_chain_report.py benchmarks/results/bounding_chain_dev
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from bounding_report import parse_ompl_log, ratio_interval
from results_md import problem_parameter

from ompl_taskspace.benchmark.stats import wilson_interval

#: the planner whose plans the targets are on
BASELINE = "BoundingRRT"
#: issue 35's targets: median plan speed [m/s], its ratio to the hop-and-settle plans', slow nodes [%]
MIN_SPEED, MIN_RATIO, MAX_SLOW = 0.3, 3.0, 10.0


def _num(value: str | None) -> float | None:
    try:
        return float(value) if value not in (None, "") else None
    except ValueError:
        return None


def _exact(run: dict[str, str]) -> bool:
    return _num(run.get("solved")) == 1 and _num(run.get("approximate solution")) == 0


def _median(values: list[float], spec: str = ".0f") -> str:
    return format(statistics.median(values), spec) if values else "-"


def _truth(text: str) -> str:
    return "true" if text.strip().lower() in ("1", "true") else "false"


def experiment_rows(
    folders: list[Path],
) -> tuple[list[str], dict[tuple[str, str], list[float]], dict[str, list[float]], str]:
    """Rows per (experiment, planner); the plan speeds [m/s] per (course, settle); slow-node shares; the seed set.

    An experiment's course is its swept values but ``settle`` (the terrain, a rough board's seed);
    values a run did not sweep come from its folder's ``RESULTS.md`` problem table.
    """
    rows = []
    speeds: dict[tuple[str, str], list[float]] = {}
    slow_chain: dict[str, list[float]] = {}
    seed_sets = set()
    for folder in folders:
        for log in sorted(folder.glob("*.log")):
            experiment, planners = parse_ompl_log(log)
            values = {k.split()[0]: v for k, v in experiment.items()}
            seed_sets.add(values.pop("seed_set", "development"))
            settle = _truth(values.pop("settle", None) or problem_parameter(folder / "RESULTS.md", "settle") or "false")
            if "terrain" not in values:
                values = {"terrain": problem_parameter(folder / "RESULTS.md", "terrain") or "?", **values}
            course = ", ".join(f"{k} = {v}" for k, v in values.items())
            for label, runs in planners.items():
                name = label.removeprefix("control_")  # OMPL's log names a control planner control_<name>
                exact = [r for r in runs if _exact(r)]
                lo, hi = wilson_interval(len(exact), len(runs)) if runs else (0.0, 0.0)
                times = [t for t in (_num(r.get("time")) for r in runs) if t is not None]
                # a plan of no motion was not measured, not a plan speed of 0 (BoundingRRT measured the
                # plans of reachability-guided runs only until it kept the ablation's goal node too)
                measured = [r for r in exact if (_num(r.get("plan motion ms")) or 0) > 0]
                speed = [v for v in (_num(r.get("plan speed mm per s")) for r in measured) if v is not None]
                motion = [v for v in (_num(r.get("plan motion ms")) for r in measured) if v is not None]
                slow = [v for v in (_num(r.get("plan slow nodes pct")) for r in measured) if v is not None]
                node = [v for v in (_num(r.get("plan node speed mm per s")) for r in measured) if v is not None]
                if speed and name == BASELINE:
                    speeds[(course, settle)] = [v / 1000.0 for v in speed]
                if settle == "false" and name == BASELINE:
                    slow_chain.setdefault(course, []).extend(slow)
                rows.append(
                    f"| {course} | {settle} | {name} | {len(runs)} | {len(exact)} [{lo:.2f}, {hi:.2f}] "
                    f"| {_median(times, '.1f')} | {_median([v / 1000 for v in speed], '.3f')} "
                    f"({', '.join(f'{v / 1000:.3f}' for v in speed) or '-'}) "
                    f"| {_median([v / 1000 for v in motion], '.2f')} | {_median(slow)} "
                    f"({', '.join(f'{v:.0f}' for v in slow) or '-'}) "
                    f"| {_median([v / 1000 for v in node], '.3f')} "
                    f"({', '.join(f'{v / 1000:.3f}' for v in node) or '-'}) |"
                )
    seed_set = "evaluation" if seed_sets == {"evaluation"} else "development"
    return rows, speeds, slow_chain, seed_set


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=Path, nargs="+", help="bench output folders (their OMPL logs)")
    args = parser.parse_args(argv)
    folders: list[Path] = args.folders
    missing = [f for f in folders if not any(f.glob("*.log"))]
    if missing:
        print(f"bounding_chain_report: no OMPL logs in {', '.join(map(str, missing))}", file=sys.stderr)
        return 2
    rows, speeds, slow_chain, seed_set = experiment_rows(folders)
    met = "met" if seed_set == "evaluation" else "holds"
    where = " ".join(f.as_posix() for f in folders)
    lines = [
        "# Chaining bounds beside hop-and-settle bounds",
        "",
        f"Made by `python benchmarks/bounding_chain_report.py {where}` from the OMPL logs there",
        f"({seed_set} set{'' if seed_set == 'evaluation' else ': targets not evaluated as met'}).",
        "Success: exact solutions of all runs, Wilson 95 % interval. Time: median over all runs [s].",
        "Plan speed: body progress along x per second of the plan's motion [m/s], median (each plan);",
        "motion: the plan's length in time [s], median; slow nodes: share of the plan's nodes after the",
        "start with body speed below 0.05 m/s [%], median (each plan); node speed: the median body speed",
        "of those nodes [m/s], median (each plan). Plan figures over exact solutions.",
        "",
        "| course | settle | planner | runs | exact [95 %] | time [s] | plan speed [m/s] | motion [s] "
        "| slow nodes [%] | node speed [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Targets ({BASELINE}; issue 35): median plan speed >= {MIN_SPEED} m/s and >= {MIN_RATIO} x the"
        f" hop-and-settle plans'; median share of slow nodes < {MAX_SLOW} % (in brackets the 95 % percentile-"
        "bootstrap intervals of the median speed and of the ratio of the medians: a target is met by the"
        " median, the interval says how sure it is):",
        "",
    ]
    for course in sorted({c for c, _ in speeds} | set(slow_chain)):
        fast, slowed = speeds.get((course, "false")), speeds.get((course, "true"))
        chain = statistics.median(fast) if fast else None
        settle = statistics.median(slowed) if slowed else None
        ratio = chain / settle if chain is not None and settle else None
        slow = statistics.median(slow_chain[course]) if slow_chain.get(course) else None
        if fast:  # the median speed's own bootstrap interval: its ratio to the constant 1
            _, s_lo, s_hi = ratio_interval(fast, [1.0])
        if ratio is not None and fast and slowed:
            _, r_lo, r_hi = ratio_interval(fast, slowed)
        verdict = [
            f"speed {chain:.3f} m/s [{s_lo:.3f}, {s_hi:.3f}]: {met if chain >= MIN_SPEED else 'MISSED'}"
            if chain is not None
            else "speed: -",
            f"ratio {chain:.3f} / {settle:.3f} = {ratio:.2f} [{r_lo:.2f}, {r_hi:.2f}]: "
            f"{met if ratio >= MIN_RATIO else 'MISSED'}"
            if ratio is not None and chain is not None and settle is not None
            else "ratio: -",
            f"slow nodes {slow:.0f} %: {met if slow < MAX_SLOW else 'MISSED'}" if slow is not None else "slow nodes: -",
        ]
        lines.append(f"- {course}: " + "; ".join(verdict))
    out = folders[0] / "CHAIN_REPORT.md"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
