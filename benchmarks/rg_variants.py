"""RG-RRT's option variants against OMPL's ``control::RRT``, solved to the end under call budgets, CPU time side by side.

For each case and seed every variant runs once, in turn, in this process, until an exact solution
or ``--budget`` termination-condition checks (so the trees and counts depend on the seeds alone,
not on the machine's load); the process CPU time of each solve is recorded beside its
propagations and tree size (RG-RRT's propagations are its own count, as in the benchmark
runner's logs: with a problem's batch dynamics it does not call the setup's propagator; RRT's
are the setup's propagator calls). RG-RRT is seeded with
the seed; ``RRT`` (``oc.RRT``) draws from OMPL's generator, seeded once with the first seed
before any run (it can be seeded only before its first use), so its runs depend on the order of
the cases and seeds as well.

Variants (:data:`VARIANTS`): ``RGRRT`` (the defaults), ``lazy`` (``lazy_reachable``: a node's
set built only when a sample first has the node as its nearest entry), ``corners-2`` and
``corners-3`` (``corners``: 2 or 3 of the control box's corners per node, drawn in antipodal
pairs; the same as the defaults for a 1-D control space), ``steps-K`` (a fixed duration,
``reachable_steps = K``, K = 2, 3, 8, 10, and ``max``: the setup's longest control duration),
``lazy-validity`` (``lazy_validity``: an extrapolated set's states inside the bounds checked only
when a sample chooses one, the same trees), ``no-spread`` (``reachable_spread = 0``: 5 steps as they are, the defaults before issue 34's
round 5), ``no-extrapolation`` (``extrapolate_sets = False``: every reachable set propagated step by
step, the defaults before issue 34's round 6), ``spread-F`` (``reachable_spread = F``), ``RRT``.

The report has one row per case and variant and, below, one per class with every member and seed
pooled (as the evaluation's targets are judged), each variant paired run by run with the
defaults; with 95 % bootstrap intervals (2000 resamples, fixed seed): of a class's median over
RRT's median, resampling each member's runs of both planners (stratified by member, as
``rg_family_report.py`` does), and of the paired geometric mean, resampling the pairs. Each RG-RRT run records the reachable sets' duration it used (``reachable steps``) and,
with ``reachable_spread``, the setup's measured one-step separation over the state space's median
pair distance (``one-step separation``, in ``results.json``).

Cases: ``CLASS:MEMBER`` (``rg-family`` development members, through the package's setup) and
``hand:0`` (the tests' ``hand_acrobot``: plain OMPL, its own RK4 propagator; slow, about 15 s of
CPU time per RG-RRT run).

Writes ``RESULTS.md`` and ``results.json`` to ``--out``. Nothing is typed by hand.

    python benchmarks/rg_variants.py
    python benchmarks/rg_variants.py --cases double_integrator:0 --seeds 1,2 --variants RGRRT,lazy,RRT
    python benchmarks/rg_variants.py --cases pendulum:0,acrobot:0 --budget 30000 --variants RGRRT,no-spread,RRT
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ompl_taskspace.core.termination import call_count_condition

HERE = Path(__file__).resolve().parent
CASES = "double_integrator:0,double_integrator:1,double_integrator:2,car:0,car:1"
#: variant name -> RG-RRT options (strings, as in a benchmark config); RRT is OMPL's
VARIANTS: dict[str, dict[str, str]] = {
    "RGRRT": {},
    "lazy": {"lazy_reachable": "true"},
    "corners-2": {"corners": "2"},
    "corners-3": {"corners": "3"},
    "steps-2": {"reachable_steps": "2"},
    "steps-3": {"reachable_steps": "3"},
    "steps-8": {"reachable_steps": "8"},
    "steps-10": {"reachable_steps": "10"},
    "steps-max": {"reachable_steps": "1000"},
    "no-spread": {"reachable_spread": "0"},
    "no-extrapolation": {"extrapolate_sets": "false"},
    "lazy-validity": {"lazy_validity": "true"},
    "spread-0.25": {"reachable_spread": "0.25"},
    "spread-0.35": {"reachable_spread": "0.35"},
    "spread-0.5": {"reachable_spread": "0.5"},
}


def run(case: str, variant: str, seed: int, budget: int) -> dict[str, Any]:
    """One solve of ``case`` by ``variant``."""
    from ompl import control as oc

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup

    name, arg = case.split(":")
    if name == "hand":
        from control_setups import hand_acrobot

        ss, _ = hand_acrobot()
        count = lambda: int(ss.propagator_calls[0])  # noqa: E731
    else:
        ss = make_setup(problem_spec("rg-family").make({"class": name, "member": arg}, where=case))
        count = lambda: int(ss.counters.propagations)  # noqa: E731
        checks = lambda: int(ss.counters.validity_checks)  # noqa: E731
    if variant == "RRT":
        planner: Any = oc.RRT(ss.getSpaceInformation())
    else:
        planner = make_planner("rgrrt", ss, {"seed": str(seed), **VARIANTS[variant]})
    ss.setPlanner(planner)
    ss.setup()
    c0 = time.process_time()
    planner.solve(call_count_condition(budget))
    cpu = time.process_time() - c0
    out: dict[str, Any] = {
        "case": case,
        "variant": variant,
        "seed": seed,
        "solved": bool(ss.haveExactSolutionPath()),
        "cpu time": round(cpu, 4),
        "propagations": count(),
    }
    if variant == "RRT" and name != "hand":
        out["validity checks"] = checks()
    if variant != "RRT":
        st = planner.progress()
        out["propagations"] = int(st["propagations"])  # its own count: batch dynamics bypass the setup's propagator
        out["nodes"] = int(st["graph states"])
        out["expanded nodes"] = int(st["expanded nodes"])
        out["rejected share"] = round(st["rejected samples"] / max(1, st["iterations"]), 4)
        out["reachable steps"] = int(planner.reach_steps)
        out["extrapolated points"] = int(st["extrapolated points"])
        out["extrapolation misses"] = int(st["extrapolation misses"])
        out["validity checks"] = int(st["collision checks"])
        out["tree hash"] = _tree_hash(planner)
        probe = planner.duration_probe
        if probe is not None:  # one step's median separation over the space's median pair distance
            out["one-step separation"] = round(probe["one-step separation"] / probe["pair distance"], 4)
    return out


def _tree_hash(planner: Any) -> str:
    """A hash of an RG-RRT tree: its states, parents, controls and durations (the same tree, the same hash)."""
    import hashlib

    import numpy as np

    h = hashlib.sha256()
    for a in (planner.X.view, planner.parent.view, planner.U.view, planner.steps.view):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _class_variants(
    runs: list[dict[str, Any]], variants: list[str]
) -> Iterator[tuple[str, str, list[dict[str, Any]], list[dict[str, Any]], dict[tuple[str, int], dict[str, Any]]]]:
    """Per class (a case's name before ``:``, in the runs' order) and variant that ran in it: ``(class, variant,
    its runs, the class's RRT runs, the class's defaults' (RGRRT) runs by (case, seed))``."""
    for cls in dict.fromkeys(r["case"].split(":")[0] for r in runs):
        of = [r for r in runs if r["case"].split(":")[0] == cls]
        rrt = [r for r in of if r["variant"] == "RRT"]
        base = {(r["case"], r["seed"]): r for r in of if r["variant"] == "RGRRT"}
        for v in variants:
            rows = [r for r in of if r["variant"] == v]
            if rows:
                yield cls, v, rows, rrt, base


def checks_table(runs: list[dict[str, Any]], variants: list[str]) -> list[str]:
    """Per class and variant: the median validity checks per propagation, and for each RG-RRT variant how many
    of its runs grew the defaults' tree (same case and seed, the same tree hash)."""
    if not all("validity checks" in r for r in runs):
        return []
    lines = [
        "",
        "Validity checks (the setup's counter for RRT, the planner's own for RG-RRT), median per propagation over",
        "a class's runs, and the runs whose tree is the defaults' tree (same case and seed, states, parents,",
        "controls and durations hashed):",
        "",
        "| class | variant | runs | median checks per propagation | median checks / RRT's | same tree as RGRRT |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for cls, v, rows, rrt, base in _class_variants(runs, variants):
        per = statistics.median(r["validity checks"] / max(1, r["propagations"]) for r in rows)
        ratio = ""
        if rrt and v != "RRT":
            ratio = f"{statistics.median(r['validity checks'] for r in rows) / statistics.median(r['validity checks'] for r in rrt):.2f}"
        same = ""
        if v != "RRT" and "tree hash" in rows[0]:
            pairs = [(r, base.get((r["case"], r["seed"]))) for r in rows]
            same = f"{sum(b is not None and r['tree hash'] == b['tree hash'] for r, b in pairs)}/{len(rows)}"
        lines.append(f"| {cls} | {v} | {len(rows)} | {per:.2f} | {ratio} | {same} |")
    return lines


def report(runs: list[dict[str, Any]], command: str, budget: int) -> str:
    cases = list(dict.fromkeys(r["case"] for r in runs))
    variants = list(dict.fromkeys(r["variant"] for r in runs))
    seeds = sorted({r["seed"] for r in runs})
    lines = [
        "# RG-RRT variants vs control::RRT (solved to the end, call budgets)",
        "",
        f"Made by `{command}` (`benchmarks/rg_variants.py`): seeds {', '.join(map(str, seeds))}, at most",
        f"{budget} termination-condition checks per run, every run in one process, the variants in turn.",
        "Medians over the seeds; unsolved runs count with what they used. The ratios are to RRT's",
        "median in the same run (CPU time: process CPU time of the solves).",
        "",
        "| case | variant | solved | median propagations | / RRT | median CPU time [s] | / RRT | median nodes | "
        "median expanded nodes |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for case in cases:
        rrt = [r for r in runs if r["case"] == case and r["variant"] == "RRT"]
        rrt_p = statistics.median(r["propagations"] for r in rrt) if rrt else None
        rrt_c = statistics.median(r["cpu time"] for r in rrt) if rrt else None
        for v in variants:
            rows = [r for r in runs if r["case"] == case and r["variant"] == v]
            if not rows:
                continue
            p = statistics.median(r["propagations"] for r in rows)
            c = statistics.median(r["cpu time"] for r in rows)
            tree = "nodes" in rows[0]
            nodes = f"{statistics.median(r['nodes'] for r in rows):.0f}" if tree else ""
            expanded = f"{statistics.median(r['expanded nodes'] for r in rows):.0f}" if tree else ""
            p_ratio = f"{p / rrt_p:.2f}" if rrt_p else ""
            c_ratio = f"{c / rrt_c:.2f}" if rrt_c else ""
            lines.append(
                f"| {case} | {v} | {sum(r['solved'] for r in rows)}/{len(rows)} | {p:.0f} | {p_ratio} | {c:.3f} | "
                f"{c_ratio} | {nodes} | {expanded} |"
            )
    lines += class_table(runs, variants)
    lines += checks_table(runs, variants)
    return "\n".join(lines) + "\n"


#: bootstrap resamples of the class table's intervals (fixed seed: the same report from the same runs)
RESAMPLES = 2000


def _interval(values: list[float]) -> str:
    """The 95 % interval of bootstrap estimates, as text."""
    lo, hi = sorted(values)[int(0.025 * len(values))], sorted(values)[int(0.975 * len(values)) - 1]
    return f"[{lo:.2f}, {hi:.2f}]"


def median_ratio_interval(rows: list[dict[str, Any]], rrt: list[dict[str, Any]], key: str) -> str:
    """95 % interval of median(rows[key]) / median(rrt[key]), both pooled over the class's members,
    each member's runs resampled with replacement (stratified by member), the two planners independently."""
    import numpy as np

    rng = np.random.default_rng(0)

    def by_case(rs: list[dict[str, Any]]) -> list[Any]:
        return [
            np.array([r[key] for r in rs if r["case"] == c], dtype=float) for c in dict.fromkeys(r["case"] for r in rs)
        ]

    a, b = by_case(rows), by_case(rrt)
    est = []
    for _ in range(RESAMPLES):
        ma = np.median(np.concatenate([g[rng.integers(len(g), size=len(g))] for g in a]))
        mb = np.median(np.concatenate([g[rng.integers(len(g), size=len(g))] for g in b]))
        est.append(float(ma / mb))
    return _interval(est)


def paired_interval(ratios: list[float]) -> str:
    """95 % interval of the geometric mean of paired ratios, the pairs resampled with replacement."""
    import numpy as np

    rng = np.random.default_rng(0)
    logs = np.log(np.asarray(ratios, dtype=float))
    est = [float(np.exp(logs[rng.integers(len(logs), size=len(logs))].mean())) for _ in range(RESAMPLES)]
    return _interval(est)


def class_table(runs: list[dict[str, Any]], variants: list[str]) -> list[str]:
    """Per class (the case's name before ``:``), every member and seed pooled, as the evaluation's targets
    are judged: the median propagations and CPU time over the class's runs, each over RRT's, and each variant
    paired with the defaults (``RGRRT``) run by run: the geometric mean of the ratios and how many runs
    took fewer / more propagations."""
    lines = [
        "",
        "Per class, every member and seed pooled (as the evaluation's targets are judged); paired with the",
        "defaults (RGRRT) run by run (same case and seed): geometric mean of the ratios, runs with fewer / more",
        "propagations. In brackets 95 % bootstrap intervals: of the median ratio to RRT's, each member's runs",
        "resampled (both planners); of the paired geometric mean, the pairs resampled.",
        "",
        "| class | variant | runs | median propagations / RRT's | median CPU time / RRT's | "
        "paired propagations / defaults | paired CPU time / defaults | fewer / more propagations |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for cls, v, rows, rrt, base in _class_variants(runs, variants):
        p = statistics.median(r["propagations"] for r in rows)
        c = statistics.median(r["cpu time"] for r in rows)
        p_rrt = c_rrt = ""
        if rrt:
            p_rrt = f"{p / statistics.median(r['propagations'] for r in rrt):.2f}"
            c_rrt = f"{c / statistics.median(r['cpu time'] for r in rrt):.2f}"
            if v != "RRT":
                p_rrt += " " + median_ratio_interval(rows, rrt, "propagations")
                c_rrt += " " + median_ratio_interval(rows, rrt, "cpu time")
        pairs = [(r, base[(r["case"], r["seed"])]) for r in rows if (r["case"], r["seed"]) in base]
        paired_p = paired_c = counts = ""
        if pairs and v not in ("RGRRT", "RRT"):
            rp = [a["propagations"] / b["propagations"] for a, b in pairs]
            rc = [a["cpu time"] / b["cpu time"] for a, b in pairs]
            paired_p = f"{statistics.geometric_mean(rp):.2f} {paired_interval(rp)}"
            paired_c = f"{statistics.geometric_mean(rc):.2f} {paired_interval(rc)}"
            fewer = sum(a["propagations"] < b["propagations"] for a, b in pairs)
            more = sum(a["propagations"] > b["propagations"] for a, b in pairs)
            counts = f"{fewer} / {more}"
        lines.append(f"| {cls} | {v} | {len(rows)} | {p_rrt} | {c_rrt} | {paired_p} | {paired_c} | {counts} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=CASES, help="comma-separated CLASS:MEMBER or hand:0")
    ap.add_argument("--seeds", default="11,12,13,14,15,16", help="comma-separated seeds")
    ap.add_argument("--variants", default=",".join([*VARIANTS, "RRT"]), help=f"of {', '.join([*VARIANTS, 'RRT'])}")
    ap.add_argument("--budget", type=int, default=200000, help="termination-condition checks per run")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_variants")
    args = ap.parse_args(argv)
    chosen = [v.strip() for v in args.variants.split(",") if v.strip()]
    unknown = [v for v in chosen if v not in VARIANTS and v != "RRT"]
    if unknown:
        ap.error(f"unknown variant {', '.join(unknown)}; choose from {', '.join([*VARIANTS, 'RRT'])}")
    seeds = [int(s) for s in args.seeds.split(",")]
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(seeds[0])
    sys.path.insert(0, str(HERE.parent / "tests"))
    runs = []
    for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
        for seed in seeds:
            for v in chosen:
                row = run(case, v, seed, args.budget)
                print(json.dumps(row), flush=True)
                runs.append(row)
    command = "python benchmarks/rg_variants.py " + " ".join(argv if argv is not None else sys.argv[1:])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"command": command.strip(), "runs": runs}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text(report(runs, command.strip(), args.budget))
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
