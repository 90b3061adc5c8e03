"""RG-RRT's wall time per propagation next to OMPL's ``control::RRT`` on a hand-built acrobot.

The acrobot is the tests' ``hand_acrobot`` (``tests/control_setups.py``): plain OMPL, its own
Python RK4 propagator and ``si.isValid``, no numpy fast path, so RG-RRT propagates its reachable
sets through ``si.propagate``. In one process, per seed and in turn: ``RRT`` (``oc.RRT``),
``RGRRT-before`` (the planner with two of its mechanisms switched back to the forms before
issue 34's round 2: reachable sets in the batch form, one ``System.propagate_batch`` and one
``System.is_valid_batch`` per step, and the nearest-neighbour index rebuilt by the ``"sqrt"``
rule), ``RGRRT-chain`` (reachable sets through OMPL states chained control by control,
:func:`ompl_taskspace.planners.reachability.propagate_reachable_path`, the ``"sqrt"`` rule still)
and ``RGRRT`` (the defaults: both, the index rebuilt by the ``"work"`` rule of
:mod:`ompl_taskspace.planners.nearest`). Everything else is the current planner in all three
(round 3's cuts of the per-node bookkeeping and its known extension stops included), so the
rows of one run compare those two mechanisms; the ratio to RRT compares runs of different
rounds. Each run stops
after ``--budget`` termination-condition checks (RRT: ``--rrt-budget``), so the runs do not depend
on the machine's load; the time per propagation does (wall and process CPU time are both
written; CPU time moves less with other processes), which is why the planners alternate and
the ratios are what to read. The RG-RRT runs of a seed grow the same tree (the same counts).

Writes ``RESULTS.md`` and ``results.json`` to ``--out``. Nothing is typed by hand.

    python benchmarks/rg_propagation_cost.py                 # seeds 1, 2; 20000 / 60000 checks
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from ompl_taskspace.core.termination import call_count_condition

HERE = Path(__file__).resolve().parent
PLANNERS = ("RRT", "RGRRT-before", "RGRRT-chain", "RGRRT")


def run(planner: str, seed: int, calls: int, rrt_calls: int) -> dict[str, Any]:
    """One run on a fresh hand-built acrobot."""
    from control_setups import hand_acrobot
    from ompl import control as oc

    from ompl_taskspace.planners import RGRRT, RGRRTOptions, reachability

    ss, _ = hand_acrobot()
    si = ss.getSpaceInformation()
    p: Any = oc.RRT(si) if planner == "RRT" else RGRRT(si, RGRRTOptions(seed=seed))
    ss.setPlanner(p)
    ss.setup()
    chain = reachability._through_ompl
    if planner == "RGRRT-before":
        reachability._through_ompl = lambda system: False  # the batch form, as before
    if planner in ("RGRRT-before", "RGRRT-chain"):
        p.index.nn.rebuild_rule = "sqrt"  # the rebuild rule before
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        p.solve(call_count_condition(rrt_calls if planner == "RRT" else calls))
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        reachability._through_ompl = chain
    props = int(ss.propagator_calls[0])
    out: dict[str, Any] = {"planner": planner, "seed": seed, "time": elapsed, "propagations": props}
    out["us per propagation"] = 1e6 * elapsed / max(1, props)
    out["cpu time"] = cpu
    out["cpu us per propagation"] = 1e6 * cpu / max(1, props)
    if planner != "RRT":
        out["nodes"] = int(p.progress()["graph states"])
        out["rebuilds"] = int(p.index.nn.rebuilds)
        out["timing"] = {k: round(v, 4) for k, v in p.timing.items()}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--budget", type=int, default=20000, help="RG-RRT's termination-condition checks")
    ap.add_argument("--rrt-budget", type=int, default=60000, help="RRT's termination-condition checks")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_propagation_cost")
    args = ap.parse_args(argv)
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    sys.path.insert(0, str(HERE.parent / "tests"))
    runs = []
    seeds = [int(s) for s in args.seeds.split(",")]
    ou.RNG.setSeed(seeds[0])  # once: OMPL's generator (RRT's samples) can be seeded only before its first use
    for seed in seeds:
        for name in PLANNERS:
            row = run(name, seed, args.budget, args.rrt_budget)
            print(json.dumps(row), flush=True)
            runs.append(row)
    command = "python benchmarks/rg_propagation_cost.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [
        "# RG-RRT's wall time per propagation vs control::RRT (hand-built acrobot)",
        "",
        f"Made by `{command.strip()}` (`benchmarks/rg_propagation_cost.py`), all runs in one process, in turn.",
        "",
        "| seed | planner | nodes | propagations | index rebuilds | nearest neighbour [s] | validity [s] | time [s] | "
        "us / propagation | ratio to RRT | CPU us / propagation | CPU ratio to RRT |",
        "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in runs:
        rrt = next(x for x in runs if x["seed"] == r["seed"] and x["planner"] == "RRT")
        ratio = r["us per propagation"] / rrt["us per propagation"]
        cpu_ratio = r["cpu us per propagation"] / rrt["cpu us per propagation"]
        timing = r.get("timing", {})
        lines.append(
            f"| {r['seed']} | {r['planner']} | {r.get('nodes', '')} | {r['propagations']} | {r.get('rebuilds', '')} | "
            f"{timing.get('nearest neighbour', '')} | {timing.get('validity', '')} | {r['time']:.2f} | "
            f"{r['us per propagation']:.1f} | {ratio:.2f} | {r['cpu us per propagation']:.1f} | {cpu_ratio:.2f} |"
        )
    lines += ["", "| planner | median ratio to RRT (wall) | median ratio to RRT (CPU) |", "|---|---:|---:|"]
    for name in PLANNERS[1:]:
        med = []
        for key in ("us per propagation", "cpu us per propagation"):
            ratios = [
                r[key] / next(x for x in runs if x["seed"] == r["seed"] and x["planner"] == "RRT")[key]
                for r in runs
                if r["planner"] == name
            ]
            med.append(statistics.median(ratios))
        lines.append(f"| {name} | {med[0]:.2f} | {med[1]:.2f} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"command": command.strip(), "runs": runs}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
