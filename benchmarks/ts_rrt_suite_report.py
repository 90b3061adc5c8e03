"""The TS-RRT report of issue 33 (docs/experiments.md), generated from benchmark results.

Reads what ``ompl-taskspace bench`` wrote for ``ts_rrt_scene_suite.cfg`` (TSRRT on the 100
evaluation scenes of the ``arm-scene`` suite), ``ts_rrt_scene_suite_baselines.cfg`` (TSRRT, RRT,
KPIECE1, EST on 20 of them), ``ts_rrt_corridor.cfg``, ``ts_rrt_corridor_confirm.cfg`` (the corridor's TSRRT
once more on fresh run seeds), ``ts_rrt_constricted.cfg`` and ``ts_rrt_constricted_confirm.cfg`` (likewise; OMPL's
PlanarManipulator problems): each benchmark's ``summary.json`` (the experiments and their swept
values) and the OMPL log of every experiment (one row per run, with the planner's counters). It
writes ``benchmarks/results/ts_rrt_suite_report.md``:

* per benchmark, planner, N and goal tolerance: exact solutions ``k/n`` with the 95 % Wilson
  score interval, the median time over all runs (a failure counts with the time it used) and the
  median tree size;
* issue 33's targets, each met or MISSED with the numbers it was judged on (the point estimate;
  the interval is shown beside it);
* every failed TSRRT run with its counters (iterations, nodes, the share of rejected samples,
  reassigned samples, posture moves, blocked and stalled commands per controller command, the
  distance left to the goal) and the mechanism the counters point at.

Missing inputs are listed, never invented; the figures are never typed in. Never edit the output
by hand::

    python benchmarks/ts_rrt_suite_report.py [--results benchmarks/results] [--suite NAME ...] [--out FILE]

``--suite`` reads other benchmarks of the same form instead (e.g. ``ts_rrt_scene_suite_smoke``).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from results_md import fixed_values

from ompl_taskspace.benchmark.stats import wilson_interval as wilson

HERE = Path(__file__).resolve().parent
#: the benchmarks of issue 33, in report order
SUITES = (
    "ts_rrt_scene_suite",
    "ts_rrt_scene_suite_baselines",
    "ts_rrt_corridor",
    "ts_rrt_corridor_confirm",
    "ts_rrt_constricted",
    "ts_rrt_constricted_confirm",
)
#: OMPL's status enum index of an exact solution (the log's ``status|...`` line)
EXACT_STATUS = 6
#: a failed run with more than this share of rejected samples is "confined" (mode 2 of the issue)
CONFINED_SHARE = 0.5


class Run:
    """One run of one planner on one experiment: its swept values and its logged properties.

    (A plain class: the tests load this script as a module without registering it, which a
    dataclass needs.)
    """

    def __init__(self, planner: str, values: dict[str, Any], props: dict[str, str]) -> None:
        self.planner = planner
        self.values = values
        self.props = props

    def num(self, key: str) -> float | None:
        raw = self.props.get(key, "")
        try:
            return float(raw)
        except ValueError:
            return None

    @property
    def exact(self) -> bool:
        status = self.num("status")
        if status is not None:
            return int(status) == EXACT_STATUS
        return self.num("solved") == 1 and self.num("approximate solution") == 0


def parse_log(path: Path) -> dict[str, list[dict[str, str]]]:
    """The runs of every planner of an OMPL benchmark log: ``{planner: [{property: value}]}``.

    The format (OMPL's ``Benchmark::saveResultsToStream``): after the header, ``<k> planners``;
    per planner its name, ``<c> common properties`` and their lines, ``<p> properties for each
    run`` and their names (``name TYPE``), ``<r> runs`` and one line per run of ``; ``-separated
    values, then optionally progress properties, and a line ``.``.
    """
    lines = path.read_text().splitlines()
    out: dict[str, list[dict[str, str]]] = {}
    i = next((k for k, line in enumerate(lines) if line.endswith(" planners") and line.split()[0].isdigit()), None)
    if i is None:
        raise ValueError(f"{path}: no '<k> planners' line (not an OMPL benchmark log)")
    count = int(lines[i].split()[0])
    i += 1
    for _ in range(count):
        name = lines[i].strip()
        i += 1
        common = int(lines[i].split()[0])
        i += 1 + common
        nprops = int(lines[i].split()[0])
        names = [" ".join(line.split()[:-1]) for line in lines[i + 1 : i + 1 + nprops]]
        i += 1 + nprops
        nruns = int(lines[i].split()[0])
        rows = []
        for line in lines[i + 1 : i + 1 + nruns]:
            vals = [v.strip() for v in line.split(";")]
            rows.append(dict(zip(names, vals, strict=False)))
        i += 1 + nruns
        while i < len(lines) and lines[i].strip() != ".":  # progress properties, if any
            i += 1
        i += 1
        out[name.removeprefix("control_").removeprefix("geometric_")] = rows
    return out


def load(results: Path, name: str) -> tuple[dict[str, Any], list[Run]] | None:
    """A benchmark's ``summary.json`` and all its runs, or None when it has not been run."""
    summary_path = results / name / "summary.json"
    if not summary_path.exists():
        return None
    summary = json.loads(summary_path.read_text())
    runs: list[Run] = []
    for exp in summary["experiments"]:
        log = Path(exp["log"])
        if not log.exists():  # the results folder moved: the log beside the summary
            log = summary_path.parent / log.name
        values = {**fixed_values(summary), **(exp.get("problem_params") or {}), **(exp.get("values") or {})}
        for planner, rows in parse_log(log).items():
            runs.extend(Run(planner, values, row) for row in rows)
    return summary, runs


def _key(values: dict[str, Any], name: str) -> float | None:
    v = values.get(name)
    try:
        return None if v is None else float(v)
    except (TypeError, ValueError):
        return None


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _fmt(v: float | None, digits: int = 3) -> str:
    return "–" if v is None else f"{v:.{digits}g}"


def groups(runs: list[Run]) -> dict[tuple[str, float, float], list[Run]]:
    """Runs by ``(planner, N, tolerance)`` (tolerance = ``goal_radius``; NaN when not recorded)."""
    out: dict[tuple[str, float, float], list[Run]] = {}
    for r in runs:
        n = _key(r.values, "n_links")
        tol = _key(r.values, "goal_radius")
        out.setdefault((r.planner, n if n is not None else math.nan, tol if tol is not None else math.nan), []).append(
            r
        )
    return out


def success_table(runs: list[Run]) -> list[str]:
    """The success table of one benchmark (see the module docstring)."""
    lines = [
        "| planner | N | tolerance [m] | exact | rate | 95 % interval | median time [s] | median nodes |",
        "|---|---:|---:|---:|---:|---|---:|---:|",
    ]
    for (planner, n, tol), rs in sorted(groups(runs).items(), key=lambda kv: (kv[0][0], kv[0][1], -kv[0][2])):
        k = sum(r.exact for r in rs)
        lo, hi = wilson(k, len(rs))
        t = _median([v for r in rs if (v := r.num("time")) is not None])
        nodes = _median([v for r in rs if (v := r.num("graph states")) is not None])
        lines.append(
            f"| {planner} | {n:g} | {tol:g} | {k}/{len(rs)} | {100 * k / len(rs):.0f}% | "
            f"[{100 * lo:.0f}%, {100 * hi:.0f}%] | {_fmt(t)} | {_fmt(nodes, 4)} |"
        )
    return lines


def mechanism(run: Run) -> str:
    """What the counters of a failed TSRRT run point at (the issue's modes 1-3)."""
    it = run.num("iterations") or 0.0
    rejected = (run.num("rejected samples") or 0.0) / it if it else 0.0
    tol = _key(run.values, "goal_radius") or 0.0
    left = run.num("solution difference")
    cmds = run.num("controller commands") or 0.0
    blocked = (run.num("blocked commands") or 0.0) / cmds if cmds else 0.0
    if rejected > CONFINED_SHARE:
        return "confined: most samples in no dynamic domain (mode 2)"
    if left is not None and tol > 0 and left < max(5 * tol, 0.05):
        return "stuck next to the goal (mode 1)" if blocked > 0.2 else "next to the goal, commands stall (mode 3)"
    return "far from the goal: no posture found around the obstacles (mode 3)"


def failure_table(runs: list[Run]) -> list[str]:
    """Every failed TSRRT run with its counters."""
    failed = [r for r in runs if r.planner == "TSRRT" and not r.exact]
    if not failed:
        return ["No TSRRT run failed."]
    lines = [
        "| scene | N | tolerance [m] | left [m] | nodes | iterations | rejected | reassigned | posture moves | "
        "blocked / commands | stalled / commands | counters point at |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]

    def share(a: str, b: str, r: Run) -> str:
        den = r.num(b) or 0.0
        return "–" if not den else f"{100 * (r.num(a) or 0.0) / den:.0f}%"

    for r in sorted(failed, key=lambda r: (_key(r.values, "scene") or -1, _key(r.values, "n_links") or 0)):
        scene = r.values.get("scene", "–")
        lines.append(
            f"| {scene} | {r.values.get('n_links', '–')} | {r.values.get('goal_radius', '–')} | "
            f"{_fmt(r.num('solution difference'))} | {_fmt(r.num('graph states'), 6)} | "
            f"{_fmt(r.num('iterations'), 7)} | {share('rejected samples', 'iterations', r)} | "
            f"{_fmt(r.num('reassigned samples'), 6)} | {_fmt(r.num('posture moves'), 6)} | "
            f"{share('blocked commands', 'controller commands', r)} | "
            f"{share('stalled commands', 'controller commands', r)} | {mechanism(r)} |"
        )
    kinds: dict[str, int] = {}
    for r in failed:
        kinds[mechanism(r)] = kinds.get(mechanism(r), 0) + 1
    lines += [
        "",
        "Failures by what their counters point at: " + "; ".join(f"{v} {k}" for k, v in sorted(kinds.items())),
    ]
    return lines


def targets(loaded: dict[str, tuple[dict[str, Any], list[Run]]]) -> list[str]:
    """Issue 33's targets, judged where their benchmark has been run."""
    rows: list[tuple[str, str, bool | None]] = []

    def rate(rs: list[Run]) -> tuple[float, str]:
        k = sum(r.exact for r in rs)
        lo, hi = wilson(k, len(rs))
        return k / len(rs), f"{k}/{len(rs)} = {100 * k / len(rs):.0f}% [{100 * lo:.0f}%, {100 * hi:.0f}%]"

    suite = loaded.get("ts_rrt_scene_suite")
    if suite is not None:
        g = groups(suite[1])
        for tol, need in ((0.01, 0.95), (0.001, 0.90)):
            cells = {n: rs for (p, n, t), rs in g.items() if p == "TSRRT" and t == tol}
            if cells:
                judged = [(n, *rate(rs)) for n, rs in sorted(cells.items())]
                ok = all(r >= need for _, r, _ in judged)
                rows.append(
                    (
                        f"suite: TSRRT >= {100 * need:.0f}% exact at every N, tolerance {tol:g}",
                        "; ".join(f"N = {n:g}: {txt}" for n, _, txt in judged),
                        ok,
                    )
                )
        big = [r for (p, n, _), rs in g.items() if p == "TSRRT" and n == 1500 for r in rs]
        small = [r for (p, n, _), rs in g.items() if p == "TSRRT" and n == 10 for r in rs]
        if big:
            t = _median([v for r in big if (v := r.num("time")) is not None])
            rows.append(("suite: TSRRT median time at N = 1500 <= 10 s", f"{_fmt(t)} s ({len(big)} runs)", t <= 10))
        if big and small:
            nb = _median([v for r in big if (v := r.num("graph states")) is not None])
            ns = _median([v for r in small if (v := r.num("graph states")) is not None])
            rows.append(
                ("suite: median nodes(1500) <= 2 x nodes(10)", f"{_fmt(nb, 5)} vs 2 x {_fmt(ns, 5)}", nb <= 2 * ns)
            )
    for name in ("ts_rrt_corridor", "ts_rrt_corridor_confirm", "ts_rrt_constricted", "ts_rrt_constricted_confirm"):
        if name in loaded:
            cells = {n: rs for (p, n, _), rs in groups(loaded[name][1]).items() if p == "TSRRT"}
            judged = [(n, *rate(rs)) for n, rs in sorted(cells.items())]
            rows.append(
                (
                    f"{name.removeprefix('ts_rrt_')}: TSRRT >= 90% exact at every N",
                    "; ".join(f"N = {n:g}: {txt}" for n, _, txt in judged),
                    all(r >= 0.9 for _, r, _ in judged) if judged else None,
                )
            )
    if not rows:
        return ["No benchmark of the targets has been run yet."]
    lines = ["| target | judged on | |", "|---|---|---|"]
    lines += [f"| {t} | {on} | {'met' if ok else ('MISSED' if ok is not None else '–')} |" for t, on, ok in rows]
    return lines


def write(results: Path, names: tuple[str, ...], out: Path, command: str) -> Path:
    loaded: dict[str, tuple[dict[str, Any], list[Run]]] = {}
    missing = []
    for name in names:
        got = load(results, name)
        if got is None:
            missing.append(f"{name}/summary.json")
        else:
            loaded[name] = got
    lines = [
        "# TS-RRT on scenes it was not tuned on (issue 33, docs/experiments.md)",
        "",
        f"Generated by `{command}` on {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())} from the "
        "benchmark results below. Do not edit: rerun the benchmarks and this script.",
        "",
        "Success = an exact solution. Intervals: 95 % Wilson score intervals over the runs of a cell "
        "(one run per scene on the suite). TSRRT's defaults were chosen on the suite's development "
        "scenes (0-99); the suite's figures are measured on its evaluation scenes (1000-1099).",
        "",
    ]
    if missing:
        lines += ["**Missing inputs** (not run yet; their tables and targets are not evaluated):", ""]
        lines += [f"* `{results.name}/{m}`" for m in missing] + [""]
    for name, (summary, _) in loaded.items():
        lines.append(f"* {name}: `{summary.get('command', '?')}` ({summary.get('elapsed', 0):.0f} s)")
    machine = next((s.get("machine") for s, _ in loaded.values() if s.get("machine")), None)
    if machine:
        lines += ["", f"Machine: {machine.get('host')}, {machine.get('cores')} cores, {machine.get('cpu')}."]
    lines += ["", "## Targets", "", *targets(loaded), ""]
    for name, (_, runs) in loaded.items():
        lines += [f"## {name}", "", *success_table(runs), "", "### Failed TSRRT runs", "", *failure_table(runs), ""]
    out.write_text("\n".join(lines).rstrip() + "\n")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=HERE / "results", help="the benchmarks' results folder")
    parser.add_argument(
        "--suite", nargs="+", default=list(SUITES), help="benchmark names to read (default: issue 33's)"
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output file (default: <results>/ts_rrt_suite_report.md)"
    )
    args = parser.parse_args(argv)
    out = args.out or args.results / "ts_rrt_suite_report.md"
    command = "python benchmarks/ts_rrt_suite_report.py" + (
        " " + " ".join(sys.argv[1:]) if argv is None and sys.argv[1:] else ""
    )
    path = write(args.results, tuple(args.suite), out, command)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
