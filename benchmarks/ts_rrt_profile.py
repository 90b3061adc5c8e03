"""Where TS-RRT's time goes on the 1500-link arm, and its own overhead next to OMPL's C++ RRT at N = 20.

Generates ``benchmarks/results/ts_rrt_profile.md`` (and ``.json``); never edit those by hand::

    python benchmarks/ts_rrt_profile.py                  # 10 TS-RRT runs at N = 1500, 10 + 5 runs at N = 20
    python benchmarks/ts_rrt_profile.py --runs 3 --rrt-runs 2 --rrt-time 5   # quicker

**N = 1500.** Each run plans the arm problem of ``benchmarks/ts_rrt_arm*.cfg`` with TS-RRT's
defaults, with timers wrapped around the pieces (timer cost: about 0.1 µs per call, against tens
of µs per piece): *kinematics* = the forward kinematics inside every validity check plus every
task-space projection and Jacobian (in the planner and in its controller); *collision* = the
capsule checker on the joint points; *controller algebra* = the controller minus its kinematics
(the ``2 x 2`` damped pseudo-inverse and the null-space projection, O(N)); *nearest neighbour*;
*propagation* (``q + u dt``); *goal test*; *Python overhead* = the rest of the planner's time
(its loop, bookkeeping, counters, the tree's arrays).

**N = 20.** The planner's own overhead per iteration = its time outside propagation and validity
checking, divided by its iterations. TS-RRT: from its profile. OMPL's ``control::RRT`` (C++): the
solve time minus the time inside the setup's Python propagator and validity checker (timed
inside the callbacks), per iteration, counting iterations with a termination condition written
in Python (``RRT::solve`` evaluates it once per iteration; its own cost is subtracted too). What
remains for RRT is its C++ work (state sampling, GNAT nearest neighbour in the 20-D joint
space, control sampling, tree insertion) plus the C++ -> Python crossing of each callback (about
1 µs each, docs/ompl_bindings.md, "The cost of crossing from C++ to Python").
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_propagator, make_setup, make_validity_checker

HERE = Path(__file__).resolve().parent
OUT = HERE / "results"


class Clock:
    """Accumulated seconds and calls of one category."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.calls = 0

    def wrap(self, fn: Any) -> Any:
        def timed(*args: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                self.seconds += time.perf_counter() - t0
                self.calls += 1

        return timed


def profile_tsrrt(n: int, seed: int, limit: float) -> dict[str, Any]:
    """One instrumented TS-RRT run on the ``n``-link arm."""
    problem = make_problem("arm", {"n_links": n})
    setup = make_setup(problem)
    chain = problem.robot.chain
    checker = problem.checker
    fk, collision = Clock(), Clock()
    points, first_contact = chain.points, checker.first_contact

    def is_free(q: Any) -> bool:  # what the checker's is_free does, with its two halves timed
        checker.checks += 1
        t0 = time.perf_counter()
        pts = points(np.asarray(q, dtype=float)[: chain.n_links])
        t1 = time.perf_counter()
        hit = first_contact(pts)
        t2 = time.perf_counter()
        fk.seconds += t1 - t0
        collision.seconds += t2 - t1
        fk.calls += 1
        collision.calls += 1
        return hit is None

    checker.is_free = is_free  # before the planner is built: its numpy validity binds is_free
    ts = problem.task_space
    projection, jacobian = Clock(), Clock()
    ts.project = projection.wrap(ts.project)
    ts.jacobian = jacobian.wrap(ts.jacobian)
    planner = make_planner("tsrrt", setup, {"seed": seed})
    setup.setPlanner(planner)
    t0 = time.perf_counter()
    setup.solve(limit)
    wall = time.perf_counter() - t0
    prof = planner.profile()
    # the controller's kinematics: its Jacobians and its projections (every projection that is not
    # the planner's own one per tree node, which the planner times under "task projection")
    commands = planner.stats["controller commands"]
    per_project = projection.seconds / max(1, projection.calls)
    controller_kinematics = jacobian.seconds + max(0, projection.calls - planner.tree_size) * per_project
    kinematics = fk.seconds + projection.seconds + jacobian.seconds
    parts = {
        "kinematics": kinematics,
        "collision": collision.seconds,
        "controller algebra": max(0.0, prof["controller"] - controller_kinematics),
        "nearest neighbour": prof["nearest neighbour"],
        "propagation": prof["propagation"],
        "goal test": prof["goal"],
    }
    parts["Python overhead"] = max(0.0, prof["total"] - sum(parts.values()))
    return {
        "solved": bool(setup.haveExactSolutionPath()),
        "wall": wall,
        "total": prof["total"],
        "parts": parts,
        "iterations": planner.stats["iterations"],
        "commands": commands,
        "propagations": planner.stats["propagations"],
        "validity checks": planner.stats["collision checks"],
        "nodes": planner.tree_size,
        "per call us": {
            "forward kinematics (joint points)": 1e6 * fk.seconds / max(1, fk.calls),
            "collision (capsules vs obstacles)": 1e6 * collision.seconds / max(1, collision.calls),
            "task projection (end effector)": 1e6 * per_project,
            "Jacobian": 1e6 * jacobian.seconds / max(1, jacobian.calls),
        },
    }


def overhead_tsrrt(n: int, seed: int, limit: float) -> dict[str, Any]:
    problem = make_problem("arm", {"n_links": n})
    setup = make_setup(problem)
    planner = make_planner("tsrrt", setup, {"seed": seed})
    setup.setPlanner(planner)
    setup.solve(limit)
    prof = planner.profile()
    own = prof["total"] - prof["propagation"] - prof["validity"]
    it = max(1, planner.stats["iterations"])
    return {
        "solved": bool(setup.haveExactSolutionPath()),
        "nodes": planner.tree_size,
        "total": prof["total"],
        "own": own,
        "iterations": planner.stats["iterations"],
        "propagations": planner.stats["propagations"],
        "own per iteration us": 1e6 * own / it,
        "own per propagation us": 1e6 * own / max(1, planner.stats["propagations"]),
        "nearest neighbour per iteration us": 1e6 * prof["nearest neighbour"] / it,
        "controller per iteration us": 1e6 * prof["controller"] / it,
        "projection + goal per iteration us": 1e6 * (prof["task projection"] + prof["goal"]) / it,
        "loop per iteration us": 1e6 * prof["other"] / it,
        "propagation + validity per iteration us": 1e6 * (prof["propagation"] + prof["validity"]) / it,
    }


def overhead_rrt(n: int, seed: int, limit: float) -> dict[str, Any]:
    ou.RNG.setSeed(seed)  # only effective before the first OMPL RNG exists (the first call)
    problem = make_problem("arm", {"n_links": n})
    setup = make_setup(problem)
    prop_clock, valid_clock, ptc_clock = Clock(), Clock(), Clock()
    propagate = prop_clock.wrap(make_propagator(problem, problem.layout, setup.cspace, setup.counters))
    is_valid = valid_clock.wrap(make_validity_checker(setup))
    setup.setStatePropagator(propagate)
    setup.setStateValidityChecker(is_valid)
    setup._keep += [propagate, is_valid]
    planner = oc.RRT(setup.getSpaceInformation())
    setup.setPlanner(planner)
    setup.setup()
    deadline = [0.0]

    def stop() -> bool:
        t = time.perf_counter()
        ptc_clock.calls += 1
        done = t > deadline[0]
        ptc_clock.seconds += time.perf_counter() - t
        return done

    ptc = ob.PlannerTerminationCondition(stop)
    t0 = time.perf_counter()
    deadline[0] = t0 + limit
    planner.solve(ptc)
    total = time.perf_counter() - t0
    pd = ob.PlannerData(setup.getSpaceInformation())
    planner.getPlannerData(pd)
    iterations = max(1, ptc_clock.calls - 1)
    own = total - prop_clock.seconds - valid_clock.seconds - ptc_clock.seconds
    return {
        "solved": bool(setup.getProblemDefinition().hasExactSolution()),
        "total": total,
        "own": own,
        "iterations": iterations,
        "propagations": prop_clock.calls,
        "own per iteration us": 1e6 * own / iterations,
        "own per propagation us": 1e6 * own / max(1, prop_clock.calls),
        "nodes": int(pd.numVertices()),
        "propagation + validity per iteration us": 1e6 * (prop_clock.seconds + valid_clock.seconds) / iterations,
        "callbacks": prop_clock.calls + valid_clock.calls,
    }


def med(rows: list[dict[str, Any]], key: str) -> float:
    return float(statistics.median(r[key] for r in rows))


def write(out: Path, data: dict[str, Any]) -> tuple[Path, Path]:
    out.mkdir(parents=True, exist_ok=True)
    js = out / "ts_rrt_profile.json"
    js.write_text(json.dumps(data, indent=1))
    p = data["profile"]
    rows = p["runs"]
    totals = {k: sum(r["parts"][k] for r in rows) for k in rows[0]["parts"]}
    grand = sum(totals.values())
    lines = [
        "# TS-RRT: where the time goes (N = 1500) and the planner's own overhead (N = 20)",
        "",
        f"Generated by `{data['command']}` on {data['date']}. Do not edit: rerun the command.",
        "",
        f"Machine: {data['machine']}; load average at start {data['load']} (other work on the machine inflates every figure alike).",
        "",
        f"## N = {p['n']}: {len(rows)} TS-RRT runs (seeds {rows[0]['seed']}..{rows[-1]['seed']}), problem defaults",
        "",
        f"Solved {sum(r['solved'] for r in rows)}/{len(rows)}; median planning time {med(rows, 'total'):.3g} s; "
        f"median {med(rows, 'iterations'):.0f} iterations, {med(rows, 'commands'):.0f} controller commands, "
        f"{med(rows, 'propagations'):.0f} propagation steps (= validity checks), {med(rows, 'nodes'):.0f} tree nodes.",
        "",
        "| where | share of planning time | seconds (all runs) | per validity check [µs] |",
        "|---|---:|---:|---:|",
    ]
    checks = sum(r["validity checks"] for r in rows)
    for key, value in sorted(totals.items(), key=lambda kv: -kv[1]):
        lines.append(f"| {key} | {100 * value / grand:.1f}% | {value:.3f} | {1e6 * value / max(1, checks):.1f} |")
    lines += [
        "",
        "Cost of one call (medians over the runs):",
        "",
        "| piece | µs per call |",
        "|---|---:|",
    ]
    for key in rows[0]["per call us"]:
        lines.append(f"| {key} | {statistics.median(r['per call us'][key] for r in rows):.1f} |")
    o = data["overhead"]
    ts, rrt = o["tsrrt"], o["rrt"]
    lines += [
        "",
        f"## N = {o['n']}: the planner's own overhead (time outside propagation and validity checking)",
        "",
        f"TS-RRT: {len(ts)} runs (solved {sum(r['solved'] for r in ts)}); OMPL `control::RRT` (C++): {len(rrt)} runs "
        f"of at most {o['rrt_time']:g} s (solved {sum(r['solved'] for r in rrt)}). Medians over runs.",
        "",
        "| planner | own overhead per iteration [µs] | propagation + validity per iteration [µs] | own overhead per propagation step [µs] | iterations | propagations | tree nodes |",
        "|---|---:|---:|---:|---:|---:|---:|",
        f"| TSRRT (Python) | {med(ts, 'own per iteration us'):.1f} | {med(ts, 'propagation + validity per iteration us'):.1f} "
        f"| {med(ts, 'own per propagation us'):.1f} | {med(ts, 'iterations'):.0f} | {med(ts, 'propagations'):.0f} "
        f"| {med(ts, 'nodes'):.0f} |",
        f"| RRT (OMPL, C++) | {med(rrt, 'own per iteration us'):.1f} | {med(rrt, 'propagation + validity per iteration us'):.1f} "
        f"| {med(rrt, 'own per propagation us'):.1f} | {med(rrt, 'iterations'):.0f} | {med(rrt, 'propagations'):.0f} "
        f"| {med(rrt, 'nodes'):.0f} |",
        "",
        "TS-RRT's own overhead per iteration, by part (medians, µs): "
        + ", ".join(
            f"{k.replace(' per iteration us', '')} {med(ts, k):.1f}"
            for k in (
                "nearest neighbour per iteration us",
                "controller per iteration us",
                "projection + goal per iteration us",
                "loop per iteration us",
            )
        )
        + ". A TS-RRT iteration runs up to `max_extension_steps` controller commands (each with a Jacobian and a "
        "2 x 2 solve); an RRT iteration is one random control, so per propagation step the two compare like for "
        "like. RRT's nearest-neighbour search (GNAT) grows with its tree: TS-RRT stops after a few hundred nodes, "
        "RRT runs to its time limit with thousands.",
        "",
    ]
    md = out / "ts_rrt_profile.md"
    md.write_text("\n".join(lines))
    return md, js


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=1500, help="links of the profiled arm")
    ap.add_argument("--runs", type=int, default=10, help="TS-RRT runs per measurement")
    ap.add_argument("--time", type=float, default=60.0, help="TS-RRT time limit [s]")
    ap.add_argument("--overhead-n", type=int, default=20, help="links of the overhead comparison")
    ap.add_argument("--rrt-runs", type=int, default=5, help="OMPL RRT runs")
    ap.add_argument("--rrt-time", type=float, default=10.0, help="OMPL RRT time per run [s]")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    prof_runs = []
    for s in range(args.runs):
        r = profile_tsrrt(args.n, s, args.time)
        r["seed"] = s
        prof_runs.append(r)
        print(f"profile N={args.n} seed {s}: {r['total']:.2f} s, solved {r['solved']}", flush=True)
    ts_runs = [overhead_tsrrt(args.overhead_n, s, args.time) for s in range(args.runs)]
    rrt_runs = []
    for s in range(args.rrt_runs):
        rrt_runs.append(overhead_rrt(args.overhead_n, 1000 + s, args.rrt_time))
        print(f"rrt N={args.overhead_n} run {s}: {rrt_runs[-1]['iterations']} iterations", flush=True)
    cmd = "python benchmarks/ts_rrt_profile.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
    data = {
        "command": cmd,
        "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "machine": f"{platform.node()}: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, Python {platform.python_version()}",
        "load": load,
        "profile": {"n": args.n, "runs": prof_runs},
        "overhead": {"n": args.overhead_n, "tsrrt": ts_runs, "rrt": rrt_runs, "rrt_time": args.rrt_time},
    }
    md, js = write(args.out, data)
    print(f"report: {md}\ndata:   {js}")
    sys.stdout.flush()
    os._exit(0)  # skip nanobind's leak report at interpreter exit


if __name__ == "__main__":
    raise SystemExit(main())
