"""RG-RRT against OMPL's ``control::RRT`` per class of the rg-family, pooled over its members, with intervals.

Issue 34's target is per *class*: RG-RRT with default options at least as fast as ``control::RRT``
in median time on every class of the evaluation family, with at most half its propagations. The
benchmark runner judges its configs' targets per member (10 runs each); this script pools a
class's members. It reads the Planner Arena databases that ``ompl-taskspace bench
benchmarks/rg_family_<class>.cfg`` wrote (``benchmarks/results/rg_family_<class>/*.db``) and
reports per class and planner: exact runs with Wilson's 95 % interval, the median time over all
runs (a failed run counts with the time it used) and the median propagations; and for RG-RRT
over RRT the ratio of the medians with a 95 % bootstrap interval, resampling the runs within each
member (stratified by member, 10 000 resamples, seeded), so a class's ratio is not carried by one
member. A class meets a target when the interval's upper end is at most the bound; it misses it
when the lower end is above; otherwise it is undecided. The table beside it counts the members
that meet each target on their own (the runner's verdicts, from ``summary.json``).

Run after the benchmarks::

    python benchmarks/rg_family_report.py --classes pendulum,car,double_integrator,acrobot
"""

from __future__ import annotations

import argparse
import json
import sqlite3
from pathlib import Path

import numpy as np
from results_md import emit

from ompl_taskspace.benchmark.stats import format_rate

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
CLASSES = ("pendulum", "acrobot", "car", "double_integrator")
PLANNERS = ("RGRRT", "RRT", "KPIECE1", "EST")
TIME_MAX = 1.0
PROPAGATIONS_MAX = 0.5


def runs_of(db: Path) -> dict[str, dict[int, list[tuple[bool, float, float]]]]:
    """``planner -> experiment id -> [(exact, time, propagations)]`` from a benchmark database."""
    con = sqlite3.connect(db)
    try:
        names = {pid: name.removeprefix("control_") for pid, name in con.execute("SELECT id, name FROM plannerConfigs")}
        out: dict[str, dict[int, list[tuple[bool, float, float]]]] = {}
        rows = con.execute("SELECT plannerid, experimentid, solved, approximate_solution, time, propagations FROM runs")
        for pid, eid, solved, approx, t, props in rows:
            exact = bool(solved) and not bool(approx)
            out.setdefault(names[pid], {}).setdefault(int(eid), []).append(
                (exact, float(t), float("nan") if props is None else float(props))
            )
        return out
    finally:
        con.close()


def stratified_ratio(
    num: dict[int, list[float]], den: dict[int, list[float]], resamples: int = 10000, seed: int = 0
) -> tuple[float, float, float]:
    """``median(num) / median(den)`` over all runs, and its bootstrap 95 % interval resampling within each member."""
    rng = np.random.default_rng(seed)
    keys = sorted(set(num) & set(den))
    a = np.concatenate([np.asarray(num[k]) for k in keys])
    b = np.concatenate([np.asarray(den[k]) for k in keys])
    point = float(np.median(a) / np.median(b))
    ratios = np.empty(resamples)
    groups_a = [np.asarray(num[k]) for k in keys]
    groups_b = [np.asarray(den[k]) for k in keys]
    for i in range(resamples):
        ra = np.concatenate([g[rng.integers(0, len(g), len(g))] for g in groups_a])
        rb = np.concatenate([g[rng.integers(0, len(g), len(g))] for g in groups_b])
        ratios[i] = np.median(ra) / np.median(rb)
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    return point, float(lo), float(hi)


def verdict(lo: float, hi: float, bound: float) -> str:
    """met / MISSED / undecided for a ratio interval against an upper bound."""
    if hi <= bound:
        return "met"
    if lo > bound:
        return "**MISSED**"
    return "undecided (the interval holds the bound)"


def class_section(name: str, folder: Path) -> list[str]:
    """The markdown lines of one class."""
    summary = json.loads((folder / "summary.json").read_text())
    db = folder / f"rg_family_{name}.db"
    if not db.is_file():  # a folder given with --folder: its benchmark's own database
        found = sorted(folder.glob("*.db"))
        if len(found) != 1:
            raise SystemExit(f"{folder}: expected one benchmark database (*.db), found {len(found)}")
        db = found[0]
    runs = runs_of(db)
    lines = [
        f"## {name}",
        "",
        f"`{summary['command']}`: seed {summary['seed']}, seed set `{summary['seed_set']}`, "
        f"{len(summary['experiments'])} members, {summary['elapsed']:.0f} s of wall time.",
        "",
        "| planner | exact runs [95 % interval] | median time [s] | median propagations |",
        "|---|---|---:|---:|",
    ]
    for p in PLANNERS:
        if p not in runs:
            continue
        flat = [r for member in runs[p].values() for r in member]
        exact = sum(r[0] for r in flat)
        lines.append(
            f"| {p} | {exact}/{len(flat)}: {format_rate(exact, len(flat))} | {np.median([r[1] for r in flat]):.3g} | "
            f"{np.median([r[2] for r in flat]):.0f} |"
        )
    lines.append("")
    if "RGRRT" in runs and "RRT" in runs:
        rows = []
        for label, col, bound, key in (
            ("time", 1, TIME_MAX, "target.rgrrt.time_median_ratio_max"),
            ("propagations", 2, PROPAGATIONS_MAX, "target.rgrrt.propagations_median_ratio_max"),
        ):
            num = {e: [r[col] for r in v] for e, v in runs["RGRRT"].items()}
            den = {e: [r[col] for r in v] for e, v in runs["RRT"].items()}
            point, lo, hi = stratified_ratio(num, den)
            members = [t for t in summary["targets"] if t["key"] == key]
            met = sum(1 for t in members if t["met"])
            rows.append(
                f"| median {label}, RGRRT / RRT | <= {bound:g} | {point:.2f} [{lo:.2f}, {hi:.2f}] | "
                f"{verdict(lo, hi, bound)} | {met} of {len(members)} |"
            )
        lines += [
            "| target (pooled over the members) | bound | ratio [95 % interval] | class | members meeting it alone |",
            "|---|---:|---|---|---:|",
            *rows,
            "",
        ]
    return lines


def main(argv: list[str] | None = None) -> None:
    """Parse the arguments and write the report."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--classes", default=",".join(CLASSES), help=f"comma-separated, of: {', '.join(CLASSES)}")
    ap.add_argument("--out", type=Path, default=RESULTS / "rg_family_report.md")
    ap.add_argument(
        "--folder",
        action="append",
        default=[],
        metavar="CLASS=DIR",
        help="read CLASS from DIR instead of results/rg_family_CLASS (repeatable)",
    )
    args = ap.parse_args(argv)
    classes = [c.strip() for c in args.classes.split(",") if c.strip()]
    unknown = [c for c in classes if c not in CLASSES]
    if unknown:
        raise SystemExit(f"--classes: unknown {', '.join(unknown)}; valid: {', '.join(CLASSES)}")
    folders = {c: RESULTS / f"rg_family_{c}" for c in classes}
    for given in args.folder:
        c, sep, where = given.partition("=")
        if not sep or c not in folders:
            raise SystemExit(f"--folder {given!r}: CLASS=DIR with CLASS one of --classes ({', '.join(classes)})")
        folders[c] = Path(where)
    given_text = "".join(f" --folder {g}" for g in args.folder)
    lines = [
        "# RG-RRT against control::RRT per class of the rg-family",
        "",
        f"Generated by `python benchmarks/rg_family_report.py --classes {','.join(classes)}{given_text}` from the "
        "benchmark "
        "databases. Do not edit: rerun the benchmarks and this script.",
        "",
        "Ratios pool a class's members: the median over all its runs, the interval a bootstrap that resamples the "
        "runs within each member (10 000 resamples). Times are wall-clock solve times of the benchmark runs.",
        "",
    ]
    missing = []
    for c in classes:
        folder = folders[c]
        if not (folder / "summary.json").exists():
            missing.append(c)
            continue
        lines += class_section(c, folder)
    if missing:
        lines += [f"Not run yet: {', '.join(missing)} (no `summary.json` in its results folder).", ""]
    emit("\n".join(lines), args.out)


if __name__ == "__main__":
    main()
