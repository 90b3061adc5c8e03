"""Distance covered per terrain and planner, and the ablations' comparison, from bounding benchmarks.

``ompl-taskspace bench benchmarks/bounding.cfg`` writes one OMPL log per terrain (a sweep point);
this script reads them and writes ``DISTANCE.md`` next to them: for each terrain and planner the
runs, the exact solutions, the median time, and the distance the body covered along x (the
``distance covered mm`` counter of BoundingRRT: the largest body progress in the tree, so for an
approximate solution how far the planner got), over all runs and over the runs without an exact
solution.

    python benchmarks/bounding_report.py benchmarks/results/bounding_full_planner

``bounding.cfg`` with its three ablations is a run of many hours on 2 cores, so it can be run one
terrain at a time (each run still has its four planners side by side on the same seeds):

    ompl-taskspace bench benchmarks/bounding.cfg --set terrain=T --jobs 2 --out benchmarks/results/bounding/T

Given a folder whose subfolders hold such runs, the script writes ``BOUNDING_REPORT.md`` there:
per terrain and planner the task space it sampled in, its reachable sets and where a node's random primitives came from
(``control_sequence``), the success, the median time and its ratio
to the full planner's, every target the runs evaluated (from their ``summary.json``), the config's
terrains not run yet, how sure each ablation's time ratio is (:func:`ratio_interval`,
:func:`p_slower`), the search effort behind the times (primitives, time per primitive, invalid
primitives, rejected samples, refills) and the distance table over all of them.

    python benchmarks/bounding_report.py benchmarks/results/bounding
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from pathlib import Path

import numpy as np
from results_md import config_value, problem_parameter


def _key_values(lines: list[str]) -> dict[str, str]:
    """``key = value`` lines of an OMPL log as a dict (experiment and planner properties)."""
    out = {}
    for line in lines:
        key, _, value = line.partition("=")
        out[key.strip()] = value.strip()
    return out


def parse_ompl_log(path: Path) -> tuple[dict[str, str], dict[str, list[dict[str, str]]]]:
    """Experiment properties and ``planner -> runs`` (property name -> text value) of an OMPL log.

    A run's properties are its planner's common properties (its parameters) and its own.
    """
    lines = [line.rstrip("\n") for line in path.read_text(encoding="utf-8", errors="replace").splitlines()]
    experiment: dict[str, str] = {}
    planners: dict[str, list[dict[str, str]]] = {}
    i = 0
    n = len(lines)
    while i < n:
        m = re.fullmatch(r"(\d+) experiment properties", lines[i])
        if m:
            experiment.update(_key_values(lines[i + 1 : i + 1 + int(m.group(1))]))
            i += 1 + int(m.group(1))
            continue
        m = re.fullmatch(r"(\d+) planners", lines[i])
        if m:
            i += 1
            for _ in range(int(m.group(1))):
                name = lines[i]
                i += 1
                k = int(lines[i].split()[0])  # common properties: every run has them
                common = _key_values(lines[i + 1 : i + 1 + k])
                i += 1 + k
                k = int(lines[i].split()[0])  # properties for each run
                props = [" ".join(p.split()[:-1]) for p in lines[i + 1 : i + 1 + k]]
                i += 1 + k
                r = int(lines[i].split()[0])  # runs
                runs = []
                for row in lines[i + 1 : i + 1 + r]:
                    values = [v.strip() for v in row.split(";")]
                    runs.append({**common, **dict(zip(props, values, strict=False))})
                i += 1 + r
                while i < n and lines[i].strip() != ".":
                    i += 1  # progress properties, if any
                i += 1
                planners[name] = runs
            continue
        i += 1
    return experiment, planners


def _num(value: str | None) -> float | None:
    try:
        return float(value) if value not in (None, "") else None
    except ValueError:
        return None


def _median(values: list[float], spec: str = ".0f") -> str:
    return f"{statistics.median(values):{spec}}" if values else "-"


def _values(runs: list[dict[str, str]], key: str) -> list[float]:
    """The values of ``key`` of the runs that recorded it."""
    return [v for r in runs if (v := _num(r.get(key))) is not None]


def _min(values: list[float]) -> str:
    return f"{min(values):.0f}" if values else "-"


BASELINE = "BoundingRRT"


def _config_terrains(results: Path) -> list[str]:
    """The terrains of the config a run's RESULTS.md embeds (its ``[problem]`` ``terrain`` line)."""
    value = config_value(results, "terrain")
    return [t.strip() for t in value.split(",") if t.strip()] if value else []


#: ``(terrain, planner, runs)`` of one folder's OMPL logs (:func:`log_runs`)
LogRuns = list[tuple[str, str, list[dict[str, str]]]]


def log_runs(folder: Path) -> LogRuns:
    """``(terrain, planner, runs)`` for every planner of every OMPL log in ``folder``."""
    found = []
    for log in sorted(folder.glob("*.log")):
        experiment, planners = parse_ompl_log(log)
        terrain = next((v for k, v in experiment.items() if k.startswith("terrain")), None)
        terrain = terrain or problem_parameter(folder / "RESULTS.md", "terrain") or log.stem
        found += [(terrain, name.removeprefix("control_"), runs) for name, runs in planners.items()]
    return found


def distance_rows(found: LogRuns) -> list[str]:
    """One distance-table row per terrain and planner of a folder's :func:`log_runs`."""
    rows = []
    for terrain, name, runs in found:
        exact = [_num(r.get("solved")) == 1 and _num(r.get("approximate solution")) == 0 for r in runs]
        dist = [_num(r.get("distance covered mm")) for r in runs]
        unsolved = [d for d, e in zip(dist, exact, strict=True) if not e and d is not None]
        alld = [d for d in dist if d is not None]
        times = _values(runs, "time")
        t_med = statistics.median(times) if times else None
        rows.append(
            f"| {terrain} | {name} | {len(runs)} | {sum(exact)} "
            f"| {'-' if t_med is None else f'{t_med:.1f}'} | {_median(alld)} | {_min(alld)} "
            f"| {_median(unsolved)} | {_min(unsolved)} |"
        )
    return rows


def _per_run(runs: list[dict[str, str]], num: str, den: str, scale: float = 1.0) -> list[float]:
    """``scale * num / den`` of each run that recorded both (and a non-zero ``den``)."""
    out = []
    for r in runs:
        a, b = _num(r.get(num)), _num(r.get(den))
        if a is not None and b:
            out.append(scale * a / b)
    return out


def effort_rows(found: LogRuns, baseline: str = BASELINE) -> list[str]:
    """One search-effort row per terrain and planner of a folder's :func:`log_runs`."""
    base = {
        terrain: statistics.median(p)
        for terrain, name, runs in found
        if name == baseline and (p := _values(runs, "primitives"))
    }
    rows = []
    for terrain, name, runs in found:
        prims = _values(runs, "primitives")
        ratio = f"{statistics.median(prims) / base[terrain]:.2f}" if prims and base.get(terrain) else "-"
        rows.append(
            f"| {terrain} | {name} | {_median(prims)} | {ratio} "
            f"| {_median(_per_run(runs, 'time', 'primitives', 1000.0), '.1f')} "
            f"| {_median(_per_run(runs, 'invalid primitives', 'primitives'), '.0%')} "
            f"| {_median(_per_run(runs, 'rejected samples', 'iterations'), '.0%')} "
            f"| {_median(_values(runs, 'refills'))} "
            f"| {_median(_per_run(runs, 'reachable sets', 'graph states'), '.0%')} |"
        )
    return rows


#: bootstrap resamples behind each interval of the uncertainty table, and their seed (the report
#: regenerates to the same file)
RESAMPLES = 10_000
BOOTSTRAP_SEED = 2011


def ratio_interval(times: list[float], base: list[float], level: float = 0.95) -> tuple[float, float, float]:
    """The ratio of the medians of ``times`` and ``base`` and its percentile-bootstrap interval.

    Each of the two samples is resampled on its own (with replacement, :data:`RESAMPLES` times,
    seeded), the ratio of the two resampled medians taken each time, and the interval is the
    central ``level`` share of those ratios.
    """
    if not times or not base:
        raise ValueError("both samples need at least one run")
    a, b = np.asarray(times, dtype=float), np.asarray(base, dtype=float)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    ra = np.median(a[rng.integers(0, a.size, (RESAMPLES, a.size))], axis=1)
    rb = np.median(b[rng.integers(0, b.size, (RESAMPLES, b.size))], axis=1)
    lo, hi = np.quantile(ra / rb, [(1 - level) / 2, (1 + level) / 2])
    return float(np.median(a) / np.median(b)), float(lo), float(hi)


def p_slower(times: list[float], base: list[float]) -> float:
    """The chance that a run of ``times`` takes longer than a run of ``base`` (ties count half).

    The share of all pairs ``(t, b)`` with ``t > b``: the Mann-Whitney U statistic over the number
    of pairs (0.5: neither is slower).
    """
    a, b = np.asarray(times, dtype=float)[:, None], np.asarray(base, dtype=float)[None, :]
    return float(((a > b).sum() + 0.5 * (a == b).sum()) / (a.size * b.size))


def _reading(lo: float, hi: float) -> str:
    if lo > 1:
        return "slower"
    if hi < 1:
        return "faster"
    return "not distinguishable"


def uncertainty_rows(found: LogRuns, baseline: str = BASELINE) -> list[str]:
    """One row per terrain and other planner of a folder's :func:`log_runs`: how sure its time ratio is."""
    base = {terrain: _values(runs, "time") for terrain, name, runs in found if name == baseline}
    rows = []
    for terrain, name, runs in found:
        times, ref = _values(runs, "time"), base.get(terrain)
        if name == baseline or not times or not ref:
            continue
        ratio, lo, hi = ratio_interval(times, ref)
        rows.append(
            f"| {terrain} | {name} | {len(times)} | {ratio:.2f} | {lo:.2f} – {hi:.2f} "
            f"| {p_slower(times, ref):.2f} | {_reading(lo, hi)} |"
        )
    return rows


UNCERTAINTY_HEAD = (
    "How sure each planner's time ratio is, from the runs' times in the OMPL log (a failed run\n"
    "counting with the time it used, as above). The interval is a 95 % percentile-bootstrap interval\n"
    f"of the ratio of the medians ({RESAMPLES} resamples of each planner's runs, seeded); P(slower)\n"
    "is the chance that a run of the planner takes longer than a run of {baseline} (ties\n"
    "half; 0.5 means neither is). The reading says whether the interval lies above 1 (slower), below\n"
    "1 (faster) or holds 1 (not distinguishable with these runs). The targets above ask for a median\n"
    "ratio of at least 1.25; this table says how far the measured ratio can be trusted.\n\n"
    "| terrain | planner | runs | time / {baseline} | 95 % interval | P(slower) | reading |\n"
    "|---|---|---:|---:|---:|---:|---|\n"
)


EFFORT_HEAD = (
    "A run's time is its primitives times the time per primitive, so fewer primitives buy less time\n"
    "where each costs more. A primitive's cost is where its simulation ends: an invalid one stops at\n"
    "its first failure. With reachability guidance every new node simulates its whole reachable set\n"
    "(the primitive box's corners, grid and random primitives), used or not; with lazy reachable sets\n"
    "only the nodes a sample selects do. Medians over the runs; time per primitive is the run's time\n"
    "(search included) over its primitives; rejected samples are a share of the iterations\n"
    "(reachability guidance only); nodes with a set: the share of the tree's nodes whose reachable\n"
    "set was simulated (runs older than the `reachable sets` counter: -).\n\n"
    "| terrain | planner | median primitives | primitives / {baseline} | time per primitive [ms] "
    "| invalid primitives | rejected samples | refills | nodes with a set |\n"
    "|---|---|---:|---:|---:|---:|---:|---:|---:|\n"
)


DISTANCE_HEAD = (
    "Distance: the largest progress of the body along x in the planner's tree [mm] (the goal line is\n"
    "at 1200 mm); for runs without an exact solution it is how far the approximate solution got.\n\n"
    "| terrain | planner | runs | exact | median time [s] | distance, median [mm] | distance, min [mm] "
    "| unsolved runs: median [mm] | unsolved: min [mm] |\n|---|---|---|---|---|---|---|---|---|\n"
)


def report(folder: Path) -> str:
    head = (
        "# Bounding: distance covered\n\n"
        f"Generated by `python benchmarks/bounding_report.py {folder}` from the OMPL logs in this folder.\n"
    )
    return head + DISTANCE_HEAD + "\n".join(distance_rows(log_runs(folder))) + "\n"


#: what a log without the planner's ``task space`` property sampled in: such logs predate the
#: ``task_space`` parameter, when the body's (x, z, pitch) was the only task space
BODY_BEFORE_CHOICE = "body (x, z, pitch)*"
TASK_SPACE_NOTE = (
    "*: inferred; the log predates the planner's `task space` property, when the body's (x, z, pitch) "
    "was its only task space."
)


def task_space_of(runs: list[dict[str, str]]) -> str:
    """The task space a planner's runs sampled in (the ``task space`` property of BoundingRRT's log)."""
    if not runs:
        return "–"
    first = runs[0]
    if "task space" in first:
        return first["task space"]
    if "task_space_bias" not in first:
        return "–"  # not BoundingRRT
    return BODY_BEFORE_CHOICE if first["task_space_bias"] == "True" else "off (state space)"


def reachable_sets_of(runs: list[dict[str, str]]) -> str:
    """When and of what BoundingRRT's runs simulated reachable sets (from its parameters in the log).

    ``eager`` sets are simulated when a node is added, ``lazy`` ones when a sample first selects
    it; logs older than the ``lazy`` and ``extremes`` parameters had eager sets with the corners.
    With ``exhausted_refills``, how many times at most a used-up node's set is refilled on selection.
    """
    if not runs or "reachability" not in runs[0]:
        return "–"  # not BoundingRRT
    first = runs[0]
    if first["reachability"] != "True":
        return "off"
    parts = ["corners"] if first.get("extremes", "True") == "True" else []
    grid, sampled = (int(_num(first.get(k)) or 0) for k in ("grid_points", "sampled_controls"))
    parts += [f"grid {grid}"] * (grid > 0) + [f"{sampled} random"] * (sampled > 0)
    sets = f"{'lazy' if first.get('lazy') == 'True' else 'eager'}: {' + '.join(parts)}"
    refills = int(_num(first.get("exhausted_refills")) or 0)
    return f"{sets}; refills when used up: {refills}" if refills else sets


def control_sequence_of(runs: list[dict[str, str]]) -> str:
    """Where BoundingRRT's runs drew a node's random primitives from (``control_sequence`` in the log).

    Logs older than the parameter drew independent uniform primitives: ``random``.
    """
    if not runs or "reachability" not in runs[0]:
        return "–"  # not BoundingRRT
    return runs[0].get("control_sequence", "random")


def terrain_runs(root: Path) -> list[Path]:
    """The subfolders of ``root`` that hold a finished benchmark run (a ``summary.json``)."""
    return sorted(d for d in root.iterdir() if d.is_dir() and (d / "summary.json").exists())


def _fmt(value: float | None, digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}g}"


def _count(value: float | None) -> str:
    return "–" if value is None else f"{value:.0f}"


def combined_report(root: Path, baseline: str = BASELINE) -> str:
    """The per-terrain runs under ``root`` side by side: success, time ratios, targets, distance."""
    runs = terrain_runs(root)
    if not runs:
        raise SystemExit(f"{root}: no subfolder holds a benchmark run (summary.json)")
    planned: list[str] = []
    # (terrain, folder, experiment, its targets) per experiment: a one-terrain run has one, a whole
    # sweep run one per terrain
    found: list[tuple[str, Path, dict, list[dict]]] = []
    for folder in runs:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        fixed = problem_parameter(folder / "RESULTS.md", "terrain") or folder.name
        planned += [t for t in _config_terrains(folder / "RESULTS.md") if t not in planned]
        targets = summary.get("targets", [])
        for experiment in summary.get("experiments", []):
            terrain = experiment.get("values", {}).get("terrain") or fixed
            label = experiment.get("label")
            mine = [t for t in targets if t.get("experiment") in (label, None, "", "–")]
            found.append((terrain, folder, experiment, mine))
    have = {terrain for terrain, *_ in found}
    missing = [t for t in planned if t not in have]
    order = {t: k for k, t in enumerate(planned)}  # the config's terrain order
    found.sort(key=lambda item: order.get(item[0], len(order)))
    runs = list(dict.fromkeys(folder for _, folder, _, _ in found))
    names = list(dict.fromkeys(n for _, _, experiment, _ in found for n in experiment.get("planners", {})))
    if baseline not in names:
        raise SystemExit(f"{root}: no planner '{baseline}' in the runs; they have: {', '.join(names)}")
    option = "" if baseline == BASELINE else f" --baseline {baseline}"
    lines = [
        "# Bounding: the full planner and its ablations, terrain by terrain",
        "",
        f"Generated by `python benchmarks/bounding_report.py {root}{option}` from the runs in its subfolders.",
        "Each is one benchmark run with its planners side by side on the same seeds; its command is in its RESULTS.md.",
        "Median times are over all runs, a failed run counting with the time it used; ratios divide by "
        f"{baseline}'s median in the same run.",
        "",
        "| terrain | planner | task space | reachable sets | node primitives | runs | success | median time [s] | "
        f"median time, solved [s] | time / {baseline} "
        "| median propagations | crashes |",
        "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    parsed = {folder: log_runs(folder) for folder in runs}  # each OMPL log read once
    spaces = {(folder, t, n): task_space_of(r) for folder in runs for t, n, r in parsed[folder]}
    sets = {(folder, t, n): reachable_sets_of(r) for folder in runs for t, n, r in parsed[folder]}
    sequences = {(folder, t, n): control_sequence_of(r) for folder in runs for t, n, r in parsed[folder]}
    for terrain, folder, experiment, _ in found:
        planners = experiment.get("planners", {})
        base = planners.get(baseline, {}).get("time_median")
        for name, p in planners.items():
            t = p.get("time_median")
            ratio = "–" if t is None or not base else f"{t / base:.2f}"
            space = spaces.get((folder, terrain, name), "–")
            reach = sets.get((folder, terrain, name), "–")
            drawn = sequences.get((folder, terrain, name), "–")
            lines.append(
                f"| [{terrain}]({folder.name}/RESULTS.md) | {name} | {space} | {reach} | {drawn} | {p.get('runs', 0)} | "
                f"{p.get('solved', 0)}/{p.get('runs', 0)} ({p.get('success_rate', 0.0):.0%}) | {_fmt(t)} | "
                f"{_fmt(p.get('time_solved_median'))} | {ratio} | {_count(p.get('propagations_median'))} | "
                f"{p.get('crashes', 0)} |"
            )
    if BODY_BEFORE_CHOICE in spaces.values():
        lines += ["", TASK_SPACE_NOTE]
    targets = [(terrain, t) for terrain, _, _, mine in found for t in mine]
    met = sum(1 for _, t in targets if t["met"])
    lines += [
        "",
        "## Targets",
        "",
        f"{met} of {len(targets)} met" + (f"; **{len(targets) - met} MISSED**." if met < len(targets) else "."),
        "",
        "| terrain | target | measured | status |",
        "|---|---|---:|---|",
    ]
    for terrain, t in targets:
        ref = f" (reference {_fmt(t['reference'])} s)" if t.get("reference") is not None else ""
        rate = t["key"].endswith((".success", ".success_min", ".success_max")) and t["measured"] is not None
        measured = f"{t['measured']:.0%}" if rate else _fmt(t["measured"])
        lines.append(
            f"| {terrain} | `{t['key']} = {t['value']}` | {measured}{ref} | {'met' if t['met'] else '**MISSED**'} |"
        )
    if missing:
        lines += ["", f"Not run yet (terrains of the config without a subfolder here): {', '.join(missing)}."]
    lines += ["", "## How sure the ratios are", "", UNCERTAINTY_HEAD.rstrip("\n").format(baseline=baseline)]
    for folder in runs:
        lines += uncertainty_rows(parsed[folder], baseline)
    lines += ["", "## Search effort", "", EFFORT_HEAD.rstrip("\n").format(baseline=baseline)]
    for folder in runs:
        lines += effort_rows(parsed[folder], baseline)
    lines += ["", "## Distance covered", "", DISTANCE_HEAD.rstrip("\n")]
    for folder in runs:
        lines += distance_rows(parsed[folder])
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog=Path(argv[0]).name, description=__doc__.split("\n")[0])
    parser.add_argument(
        "folder", nargs="?", default="benchmarks/results/bounding", help="a run's folder, or a folder of runs"
    )
    parser.add_argument("--baseline", default=BASELINE, help=f"the planner the ratios divide by (default {BASELINE})")
    args = parser.parse_args(argv[1:])
    folder = Path(args.folder)
    if not folder.is_dir():
        print(f"{folder}: no such folder", file=sys.stderr)
        return 2
    # a run's own folder gets DISTANCE.md; a folder of runs (which may itself hold a whole run of
    # bounding.cfg, whose default output it is) gets BOUNDING_REPORT.md
    outputs = []
    if any(folder.glob("*.log")):
        outputs.append((report(folder), folder / "DISTANCE.md"))
    if terrain_runs(folder) or not outputs:
        outputs.append((combined_report(folder, args.baseline), folder / "BOUNDING_REPORT.md"))
    for text, out in outputs:
        out.write_text(text, encoding="utf-8")
        print(text)
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
