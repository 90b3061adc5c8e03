"""RG-RRT with default options against OMPL's ``control::RRT`` on an acrobot a user builds by hand.

The acrobot is the tests' ``hand_acrobot`` (``tests/control_setups.py``): plain OMPL, as a user
writes it (point masses 1.3 / 0.7 kg at the ends of links 0.8 / 1.3 m, elbow torque <= 4 N m,
damping 0.05 N m s/rad, an own RK4 propagator, OMPL's unweighted compound distance, goal upright
at rest within 0.5), a system no RG-RRT default was chosen on. Each planner solves it once per
seed until an exact solution or ``--time`` seconds, each run in its own process (OMPL's random
generator can be seeded only before its first use); the propagations are the propagator's calls
(one per propagation step, for every planner alike).

Planners: ``RGRRT`` (the defaults), ``RGRRT-no-refill`` (the defaults with ``goal_refill = 0``:
a goal sample whose nearest entry is a node is rejected like any other sample), ``RRT``
(``oc.RRT`` with its defaults).

Writes ``RESULTS.md`` and ``results.json`` to ``--out`` (default
``benchmarks/results/rg_hand_acrobot``). Nothing in the outputs is typed by hand.

    python benchmarks/rg_hand_acrobot.py                          # seeds 1-5, 90 s per run
    python benchmarks/rg_hand_acrobot.py --seeds 11,12,13 --time 60
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
PLANNERS = ("RGRRT", "RGRRT-no-refill", "RRT")


def run_one(planner: str, seed: int, limit: float) -> dict[str, Any]:
    """One run in this process: the planner on a fresh hand-built acrobot."""
    from ompl import util as ou

    ou.RNG.setSeed(seed)  # before any OMPL random generator exists
    ou.setLogLevel(ou.LOG_WARN)
    sys.path.insert(0, str(HERE.parent / "tests"))
    from control_setups import hand_acrobot
    from ompl import control as oc

    from ompl_taskspace.planners import RGRRT, RGRRTOptions

    ss, _ = hand_acrobot()
    si = ss.getSpaceInformation()
    if planner == "RRT":
        p: Any = oc.RRT(si)
    else:
        p = RGRRT(si, RGRRTOptions(seed=seed, goal_refill=0 if planner == "RGRRT-no-refill" else 1))
    ss.setPlanner(p)
    t0, c0 = time.perf_counter(), time.process_time()
    ss.solve(limit)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    out: dict[str, Any] = {
        "planner": planner,
        "seed": seed,
        "solved": bool(ss.haveExactSolutionPath()),
        "time": elapsed,
        "cpu time": cpu,
        "propagations": int(ss.propagator_calls[0]),
    }
    if planner != "RRT":
        stats = p.progress()
        out["nodes"] = int(stats["graph states"])
        out["rejected share"] = stats["rejected samples"] / max(1, stats["iterations"])
        out["goal refills"] = int(stats["goal refills"])
    return out


def report(runs: list[dict[str, Any]], limit: float, command: str) -> str:
    lines = [
        "# RG-RRT vs control::RRT on a hand-built acrobot",
        "",
        f"Made by `{command}` (`benchmarks/rg_hand_acrobot.py`; {limit:g} s per run, each run in its own",
        "process). Unsolved runs count with the time and propagations they used, so a median that",
        "includes them is a lower bound. The time limit is wall-clock time, as in any OMPL solve; the",
        "process CPU time of the solve is given beside it (it moves less with the machine's load).",
        "",
        "| planner | solved | median time [s] | median CPU time [s] | median propagations | "
        "runs (seed: time s / CPU s / propagations) |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for name in PLANNERS:
        rows = [r for r in runs if r["planner"] == name]
        if not rows:
            continue
        solved = sum(r["solved"] for r in rows)
        t = statistics.median(r["time"] for r in rows)
        cpu = statistics.median(r["cpu time"] for r in rows)
        n = statistics.median(r["propagations"] for r in rows)
        each = ", ".join(
            f"{r['seed']}: {r['time']:.1f} / {r['cpu time']:.1f} / {r['propagations']}"
            + ("" if r["solved"] else " (unsolved)")
            for r in rows
        )
        lines.append(f"| {name} | {solved}/{len(rows)} | {t:.1f} | {cpu:.1f} | {n:.0f} | {each} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1,2,3,4,5", help="comma-separated seeds")
    ap.add_argument("--time", type=float, default=90.0, help="time limit per run [s]")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_hand_acrobot")
    ap.add_argument("--planners", default=",".join(PLANNERS), help=f"comma-separated, of {', '.join(PLANNERS)}")
    ap.add_argument("--one", nargs=2, metavar=("PLANNER", "SEED"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(run_one(args.one[0], int(args.one[1]), args.time)))
        return 0
    seeds = [int(s) for s in args.seeds.split(",")]
    chosen = [name.strip() for name in args.planners.split(",") if name.strip()]
    unknown = [name for name in chosen if name not in PLANNERS]
    if unknown:
        ap.error(f"unknown planner {', '.join(unknown)}; choose from {', '.join(PLANNERS)}")
    runs = []
    for seed in seeds:
        for name in chosen:
            cmd = [sys.executable, __file__, "--time", str(args.time), "--one", name, str(seed)]
            done = subprocess.run(cmd, capture_output=True, text=True, check=True)
            row = json.loads(done.stdout.strip().splitlines()[-1])
            print(json.dumps(row), flush=True)
            runs.append(row)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/rg_hand_acrobot.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (args.out / "results.json").write_text(json.dumps({"time_limit": args.time, "runs": runs}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text(report(runs, args.time, command.strip()))
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
