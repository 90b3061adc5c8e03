"""The E3 swing-up report: evaluation figures with 95 % intervals beside the development figures.

Reads the outputs of the E3 benchmarks (each config's ``summary.json`` and its SQLite database) and
writes ``PFL_SWINGUP_REPORT.md`` (generated: never edit it by hand)::

    python benchmarks/pfl_swingup_report.py
    python benchmarks/pfl_swingup_report.py --eval benchmarks/results/pfl_swingup_eval_smoke \
        --out benchmarks/results/pfl_swingup_eval_smoke/PFL_SWINGUP_REPORT.md

Three sets of runs, each in its own folder:

* **evaluation** (``--eval``, default ``results/pfl_swingup_eval/<case>``, made by
  ``pfl_swingup_eval_<case>.cfg``): evaluation members 1000-1039 of ``passive-arm-family`` at
  N = 2, 5, 10, 20 and Spong's acrobot, run seeds no setting was chosen on. The headline figures
  and the targets are these;
* **development, uniform arm** (``--root``, default ``results/pfl_swingup_<case>``, made by
  ``pfl_swingup_<case>.cfg``, seed 2008): where TSRRT+PFL's per-N settings were chosen;
* **development, family** (``--family-dev``, default ``results/pfl_family_dev/<case>``, made by
  ``pfl_family_dev_<case>.cfg``): development members 0-2, where the fair baselines' velocity bound
  and RRT's setting were chosen.

The report has, per problem and planner: runs, success with its Wilson 95 % interval, median
time and tree size (``graph states``), the runs that never left the start (a tree of the start
alone: no control the planner tried from it kept the state valid) and, for TSRRT+PFL, median
search nodes (one per ``node_every`` steps of an extension) and the median goal distance of the
unsolved runs (OMPL's ``solution difference``: how close the best approximate solution came); the
family development runs in the same form; the development success beside the
evaluation success; the targets of issue 34 on the evaluation runs (TSRRT+PFL >= 95 % at N = 5,
>= 90 % at N = 10 and 20, and its tree roughly flat in N: median search nodes at N = 20 within
2x of N = 5); the energy drift of the integration setting, read from
``results/energy/ENERGY_DRIFT.md`` (``chain_energy_drift.py``); and the rank-condition margin along
every plan TSRRT+PFL returned.
"""

from __future__ import annotations

import argparse
import json
import re
import sqlite3
import statistics
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from results_md import problem_parameter

from ompl_taskspace.benchmark.stats import wilson_interval

HERE = Path(__file__).resolve().parent
CASES = ("n2", "n5", "n10", "n20", "acrobot", "acrobot_2nm")
#: the evaluation cases (pfl_swingup_eval_<case>.cfg)
EVAL_CASES = ("n2", "n5", "n10", "n20", "acrobot")
PLANNER = "TSRRT+PFL"
FLAT_RATIO = 2.0
#: issue 34's success targets of TSRRT+PFL on the evaluation runs (pooled over the members)
SUCCESS_TARGETS = {"n5": 0.95, "n10": 0.9, "n20": 0.9}


def _label(case: str, folder: Path | None = None) -> str:
    """``N = n``, or for the acrobot its torque bound as the run's RESULTS.md records it."""
    if not case.startswith("acrobot"):
        return f"N = {case[1:]}"
    found = problem_parameter(folder / "RESULTS.md", "torque_limit") if folder is not None else None
    return f"acrobot, {float(found):g} N m" if found else "acrobot"


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _count(value: float | None) -> str:
    return "–" if value is None else f"{value:.0f}"


def _runs(db: Path) -> list[dict[str, Any]]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    cols = {r[1] for r in con.execute("pragma table_info(runs)")}
    wanted = [
        c
        for c in (
            "seed",
            "time",
            "status",
            "solved",
            "approximate_solution",
            "graph_states",
            "solution_difference",
            "search_nodes",
            "plan_states",
            "plan_rank_margin_min",
            "plan_rank_margin_median",
            "plan_hbar_margin_min",
            "plan_saturated_fraction",
        )
        if c in cols
    ]
    rows = con.execute(
        f"select p.name as planner, {', '.join('r.' + c for c in wanted)} from runs r "
        "join plannerConfigs p on p.id = r.plannerid order by r.id"
    ).fetchall()
    con.close()
    out = []
    for row in rows:
        d = dict(row)
        d["planner"] = re.sub(r"^control_", "", d["planner"])
        d["exact"] = bool(d.get("solved")) and not bool(d.get("approximate_solution"))
        out.append(d)
    return out


def collect(root: Path, layout: str, cases: tuple[str, ...] = CASES) -> dict[str, dict[str, Any]]:
    """The runs of each case found under ``root`` (``full``: ``<root>/pfl_swingup_<case>``; ``short``: ``<root>/<case>``)."""
    found: dict[str, dict[str, Any]] = {}
    for case in cases:
        folder = root / (case if layout == "short" else f"pfl_swingup_{case}")
        summary = folder / "summary.json"
        if not summary.exists():
            continue
        data = json.loads(summary.read_text())
        dbs = sorted(folder.glob("*.db"))
        found[case] = {"summary": data, "runs": _runs(dbs[0]) if dbs else [], "folder": folder}
    return found


def _success(runs: list[dict[str, Any]]) -> str:
    """``k/n = p [low, high]``: exact solutions with the Wilson 95 % interval."""
    k, n = sum(1 for r in runs if r["exact"]), len(runs)
    if n == 0:
        return "–"
    low, high = wilson_interval(k, n)
    return f"{k}/{n} = {k / n:.0%} [{low:.0%}, {high:.0%}]"


def _planners(item: dict[str, Any]) -> list[str]:
    return list(dict.fromkeys(r["planner"] for r in item["runs"]))


def _mine(item: dict[str, Any] | None, name: str) -> list[dict[str, Any]]:
    return [r for r in item["runs"] if r["planner"] == name] if item else []


def _seed_sets(found: dict[str, dict[str, Any]]) -> str:
    sets = sorted({str(i["summary"].get("seed_set", "development")) for i in found.values()})
    return ", ".join(sets) if sets else "–"


def _energy_rows(path: Path) -> dict[str, dict[str, str]]:
    """``{N: row}`` of ENERGY_DRIFT.md (``chain_energy_drift.py``'s table) at the evaluation configs' setting.

    The row ``E3 evaluation`` where the table has one (a sub-step other than the development configs'), else ``E3``.
    """
    if not path.exists():
        return {}
    lines = [ln for ln in path.read_text(encoding="utf-8").splitlines() if ln.startswith("|")]
    if len(lines) < 3:
        return {}
    keys = [c.strip() for c in lines[0].strip("|").split("|")]
    rows: dict[str, dict[str, str]] = {}
    for ln in lines[2:]:
        row = dict(zip(keys, (c.strip() for c in ln.strip("|").split("|")), strict=False))
        n = row.get("N", "")
        if row.get("setting") == "E3 evaluation" or (row.get("setting") == "E3" and n not in rows):
            rows[n] = row  # the evaluation configs' sub-step where it differs from the E3 configs' (N = 20)
    return rows


def _run_table(found: dict[str, dict[str, Any]]) -> tuple[list[str], dict[str, float | None]]:
    lines = [
        "| problem | planner | runs | success [95 % interval] | median time [s] | median tree size "
        "| runs that never left the start | median goal distance, unsolved | median search nodes (solved) |",
        "|---|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    search_medians: dict[str, float | None] = {}
    for case, item in found.items():
        for name in _planners(item):
            mine = _mine(item, name)
            ok = [r for r in mine if r["exact"]]
            search = (
                _median([float(r["search_nodes"]) for r in ok if r.get("search_nodes")]) if name == PLANNER else None
            )
            if name == PLANNER:
                search_medians[case] = search
            gaps = [float(r["solution_difference"]) for r in mine if not r["exact"] and r.get("solution_difference")]
            lines.append(
                f"| {_label(case, item['folder'])} | {name} | {len(mine)} | {_success(mine)} | "
                f"{_fmt(_median([float(r['time']) for r in mine]))} | "
                f"{_count(_median([float(r['graph_states']) for r in mine if r.get('graph_states') is not None]))} | "
                f"{sum(1 for r in mine if r.get('graph_states') is not None and r['graph_states'] <= 1)} | "
                f"{_fmt(_median(gaps))} | {_count(search)} |"
            )
    return lines, search_medians


def report(
    evaluation: dict[str, dict[str, Any]],
    development: dict[str, dict[str, Any]],
    family_dev: dict[str, dict[str, Any]],
    energy: dict[str, dict[str, str]],
    roots: dict[str, Path],
) -> str:
    lines = [
        "# E3: swing-up of arms with a passive base joint by TS-RRT + task-space PFL",
        "",
        f"Generated by `benchmarks/pfl_swingup_report.py` on {datetime.now(UTC):%Y-%m-%d %H:%M} UTC. Do not edit: "
        "rerun the benchmarks and this script.",
        "",
        f"* **Evaluation** (`{roots['eval']}`; seed set: {_seed_sets(evaluation)}): members of `passive-arm-family`'s "
        "evaluation set (1000-1099) and run seeds no setting was chosen on; the headline figures and the targets.",
        f"* **Development, uniform arm** (`{roots['dev']}`; seed set: {_seed_sets(development)}): the uniform "
        "`passive-arm` and the seed on which TSRRT+PFL's per-N settings were chosen (run before issue 34 with "
        "semi-implicit Euler at 1 ms sub-steps and the 12 rad/s velocity bound; see each config's comment).",
        f"* **Development, family** (`{roots['family']}`; seed set: {_seed_sets(family_dev)}): development members, "
        "where the fair baselines' velocity bound and RRT's setting were chosen (short runs: a choice, not a report).",
        "",
        "Success is an exact solution (the problem's state goal: upright at rest) within the time limit, with "
        "its Wilson 95 % interval. Median time over all runs (a failed run counts with the time it used); tree "
        "size = OMPL's `graph states` (for TSRRT+PFL every propagation step of a plan is a state); search nodes = "
        "TSRRT+PFL's nearest-neighbour candidates. A run that never left the start ended with the start alone in "
        "its tree (graph states <= 1): no control the planner tried from the start (hanging at rest) kept the "
        "state valid, so its failure says nothing about its search.",
        "",
        "## Commands",
        "",
        "```bash",
    ]
    for group in (evaluation, development, family_dev):
        for item in group.values():
            lines.append(item["summary"]["command"])
    lines += ["```", "", "## Evaluation: success, time and tree size vs N", ""]
    if evaluation:
        table, search_medians = _run_table(evaluation)
        lines += table
    else:
        search_medians = {}
        lines.append(f"No evaluation results under `{roots['eval']}`: run the `pfl_swingup_eval_*.cfg` benchmarks.")
    if family_dev:
        lines += [
            "",
            "## Development, family: where the fair baselines' settings were chosen",
            "",
            "Short runs on development members (the configs `pfl_family_dev_<case>.cfg`). *Goal distance, "
            "unsolved* is the weighted state distance to the goal of the best approximate solution of a run "
            "without an exact one (OMPL's `solution difference`): RRT's setting is the one with the smallest "
            "median of it.",
            "",
        ]
        lines += _run_table(family_dev)[0]
    lines += ["", "## Evaluation beside development: success [95 % interval]", ""]
    lines += [
        "| problem | planner | evaluation | development, uniform arm | development, family |",
        "|---|---|---|---|---|",
    ]
    for case in dict.fromkeys([*evaluation, *development, *family_dev]):
        items = [g.get(case) for g in (evaluation, development, family_dev)]
        folder = next(i["folder"] for i in items if i is not None)
        names = list(dict.fromkeys(n for i in items if i is not None for n in _planners(i)))
        for name in names:
            cells = [_success(_mine(i, name)) for i in items]
            lines.append(f"| {_label(case, folder)} | {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Targets (issue 34, on the evaluation runs)",
        "",
        "| problem | target | measured [95 % interval] | status |",
        "|---|---|---|---|",
    ]
    for case, goal in SUCCESS_TARGETS.items():
        mine = _mine(evaluation.get(case), PLANNER)
        if not mine:
            lines.append(f"| N = {case[1:]} | TSRRT+PFL success ≥ {goal:.0%} | – | not evaluated (no runs) |")
            continue
        rate = sum(1 for r in mine if r["exact"]) / len(mine)
        status = "met" if rate >= goal else "**MISSED**"
        lines.append(f"| N = {case[1:]} | TSRRT+PFL success ≥ {goal:.0%} | {_success(mine)} | {status} |")
    a, b = search_medians.get("n5"), search_medians.get("n20")
    if a is None or b is None:
        status, measured = "not evaluated (no solved runs at N = 5 and N = 20)", "–"
    else:
        ratio = b / a
        status, measured = ("met" if ratio <= FLAT_RATIO else "**MISSED**"), f"{ratio:.2f}"
    lines.append(
        f"| N = 5 vs 20 | TSRRT+PFL tree roughly flat in N: median search nodes (solved) at N = 20 "
        f"≤ {FLAT_RATIO:g} x at N = 5 | {measured} | {status} |"
    )
    lines += ["", "## Energy drift of the integration setting", ""]
    if energy:
        lines += [
            f"From `{roots['energy']}` (`python benchmarks/chain_energy_drift.py`): the uniform arm released at "
            "rest from 1 rad, 5 s of free motion, at the evaluation configs' integrator and sub-step.",
            "",
            "| N | integrator | sub-step [s] | undamped energy drift [%] | damped change [%] | reference damped "
            "change [%] |",
            "|---|---|---:|---:|---:|---:|",
        ]
        for n, row in energy.items():
            lines.append(
                f"| {n} | {row.get('integrator', '–')} | {row.get('sub-step [s]', '–')} | "
                f"{row.get('undamped drift [%]', '–')} | {row.get('damped change [%]', '–')} | "
                f"{row.get('reference damped change [%]', '–')} |"
            )
        lines += ["", "N = 2 and the acrobot are not in that table."]
    else:
        lines.append(f"No energy-drift table at `{roots['energy']}`: run `python benchmarks/chain_energy_drift.py`.")
    lines += [
        "",
        "## Rank-condition margin along every returned TSRRT+PFL plan (evaluation)",
        "",
        "`sigma_min` of the COM-angle task in the PFL hierarchy (after the shape task: the hip's column of Hbar), "
        "its `sigma_min(Hbar)` alone, at every search-node spacing of the plan; saturated = share of the plan's "
        "controls at a torque limit.",
        "",
        "| problem | seed | plan | states | margin min | margin median | sigma_min(Hbar) min | saturated |",
        "|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for case, item in evaluation.items():
        for r in item["runs"]:
            if r["planner"] != PLANNER or not r.get("plan_states"):
                continue
            lines.append(
                f"| {_label(case, item['folder'])} | {r['seed']} | {'exact' if r['exact'] else 'approximate'} | "
                f"{r['plan_states']} | {_fmt(r.get('plan_rank_margin_min'))} | "
                f"{_fmt(r.get('plan_rank_margin_median'))} | {_fmt(r.get('plan_hbar_margin_min'))} | "
                f"{_fmt(r.get('plan_saturated_fraction'), 2)} |"
            )
    return "\n".join(lines) + "\n"


def _shown(path: Path, base: Path) -> Path:
    """``path`` relative to ``base`` when it is below it (no machine path in a committed report)."""
    try:
        return path.resolve().relative_to(base.resolve())
    except ValueError:
        return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    results = HERE / "results"
    parser.add_argument("--eval", default=str(results / "pfl_swingup_eval"), help="evaluation outputs, <DIR>/<case>")
    parser.add_argument("--root", default=str(results), help="development outputs (the uniform arm)")
    parser.add_argument(
        "--layout",
        choices=("full", "short"),
        default="full",
        help="of --root: full: <root>/pfl_swingup_<case>; short: <root>/<case>",
    )
    parser.add_argument("--family-dev", default=str(results / "pfl_family_dev"), help="family development outputs")
    parser.add_argument("--energy", default=str(results / "energy" / "ENERGY_DRIFT.md"), help="energy-drift table")
    parser.add_argument("--out", default=None, help="report file (default <results>/PFL_SWINGUP_REPORT.md)")
    args = parser.parse_args(argv)
    evaluation = collect(Path(args.eval), "short", EVAL_CASES)
    development = collect(Path(args.root), args.layout)
    family_dev = collect(Path(args.family_dev), "short", EVAL_CASES)
    if not (evaluation or development or family_dev):
        print(f"no E3 results under {args.eval}, {args.root} or {args.family_dev}")
        return 1
    out = Path(args.out) if args.out else results / "PFL_SWINGUP_REPORT.md"
    roots = {
        "eval": _shown(Path(args.eval), HERE.parent),
        "dev": _shown(Path(args.root), HERE.parent),
        "family": _shown(Path(args.family_dev), HERE.parent),
        "energy": _shown(Path(args.energy), HERE.parent),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(report(evaluation, development, family_dev, _energy_rows(Path(args.energy)), roots))
    print(
        f"report: {out} (evaluation: {', '.join(evaluation) or 'none'}; development: {', '.join(development)}; "
        f"family development: {', '.join(family_dev) or 'none'})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
