"""RG-RRT's own cost per iteration (outside propagation and validity checking) next to OMPL's C++ RRT.

For each problem of ``benchmarks/{pendulum,acrobot,car}.cfg`` (the pendulum at its tightest
torque limit), with the configs' problem parameters and RG-RRT options, this script solves it
``--runs`` times with each planner (seeded, until an exact solution or ``--time`` seconds) and
splits each run's wall time into

* **propagation**: time inside the problem's dynamics. OMPL's ``control::RRT`` calls the setup's
  Python propagator, wrapped here with a timer (the timed part includes the state conversions of
  the callback and a 4-value comparison that counts RRT's iterations); RG-RRT calls the same
  dynamics object through :class:`~ompl_taskspace.planners.base.System` (single steps and
  batches), timed by the planner itself (``RGRRT.profile()``);
* **validity**: time inside the validity checker (same wrapping / same own timing);
* **overhead**: the rest: the planner's own loop (sampling, nearest neighbours, tree bookkeeping,
  goal tests) and, for OMPL's planner, the C++ -> Python crossings of its callbacks.

Iterations: RG-RRT's are the samples it tested (accepted or rejected); RRT's are its
extensions, counted as the propagation sequences its propagator sees (a call whose start state
is not the previous call's result starts one, as ``propagateWhileValid`` does).

Writes ``OVERHEAD.md`` and ``overhead.json`` to ``--out`` (default ``benchmarks/results/overhead``)
and prints where they went. Nothing in the outputs is typed by hand.

``--dynamics closed_form,pinocchio`` adds, for the pendulum and the acrobot, the same
measurement with Pinocchio's ABA as the propagator (``dynamics_model = pinocchio``, about 10x
slower per step than the closed form the configs use): how the planner's own cost compares with
propagation depends on how expensive a propagation is.

    python benchmarks/rgrrt_overhead.py                      # 5 runs x 30 s per planner and problem
    python benchmarks/rgrrt_overhead.py --runs 20 --time 60 --dynamics closed_form,pinocchio   # full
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
from ompl import control as oc
from ompl import util as ou

HERE = Path(__file__).resolve().parent

#: problem -> (config file, overrides of swept parameters)
PROBLEMS = {
    "pendulum": ("pendulum.cfg", {"torque_limit": "0.5"}),
    "acrobot": ("acrobot.cfg", {}),
    "car": ("car.cfg", {}),
}


def read_scene(cfg_name: str, overrides: dict[str, str]) -> tuple[str, dict[str, str], dict[str, str]]:
    """The problem name, its parameters and RG-RRT's parameters as a benchmark config gives them."""
    from ompl_taskspace.config import read_config

    cfg = read_config(HERE / cfg_name)
    problem: dict[str, str] = {}
    name = ""
    for e in cfg.section("problem"):
        if e.key == "name":
            name = e.value
        else:
            problem[e.key] = e.value
    problem.update(overrides)
    rgrrt = {e.key.split(".", 1)[1]: e.value for e in cfg.section("planner") if e.key.startswith("rgrrt.")}
    return name, problem, rgrrt


def timed_setup(name: str, params: dict[str, str]) -> tuple[Any, dict[str, float]]:
    """A setup whose propagator and validity checker are timed (and count RRT's extensions)."""
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_propagator, make_setup, make_validity_checker

    problem = make_problem(name, params)
    ss = make_setup(problem)
    base_prop = make_propagator(problem, problem.layout, ss.cspace, ss.counters)
    base_valid = make_validity_checker(ss)
    buf = problem.layout.buffer()
    last = np.full(problem.layout.dim, np.nan)
    t: dict[str, float] = {"propagation": 0.0, "validity": 0.0, "propagations": 0, "checks": 0, "iterations": 0}
    clock = time.perf_counter

    def propagate(start: Any, control: Any, duration: float, result: Any) -> None:
        t0 = clock()
        if not np.array_equal(buf.read(start), last):
            t["iterations"] += 1
        base_prop(start, control, duration, result)
        last[:] = buf.read(result)
        t["propagation"] += clock() - t0
        t["propagations"] += 1

    def is_valid(state: Any) -> bool:
        t0 = clock()
        ok = base_valid(state)
        t["validity"] += clock() - t0
        t["checks"] += 1
        return ok

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(is_valid)
    ss._keep += [propagate, is_valid]
    return ss, t


def run_rrt(name: str, params: dict[str, str], seconds: float, seed: int) -> dict[str, float]:
    ss, t = timed_setup(name, params)
    planner = oc.RRT(ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.setup()
    t0 = time.perf_counter()
    ss.solve(seconds)
    total = time.perf_counter() - t0
    from ompl import base as ob

    data = ob.PlannerData(ss.getSpaceInformation())
    ss.getPlannerData(data)
    return {
        "solved": float(ss.haveExactSolutionPath()),
        "total": total,
        "propagation": t["propagation"],
        "validity": t["validity"],
        "iterations": t["iterations"],
        "propagations": t["propagations"],
        "checks": t["checks"],
        "nodes": data.numVertices(),
    }


def run_rgrrt(
    name: str, params: dict[str, str], options: dict[str, str], seconds: float, seed: int
) -> dict[str, float]:
    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup

    ss = make_setup(make_problem(name, params))
    planner = make_planner("rgrrt", ss, {**options, "seed": str(seed)})
    ss.setPlanner(planner)
    ss.setup()
    t0 = time.perf_counter()
    ss.solve(seconds)
    total = time.perf_counter() - t0
    prof = planner.profile()
    st = planner.progress()
    return {
        "solved": float(ss.haveExactSolutionPath()),
        "total": total,
        "propagation": prof["propagation"],
        "validity": prof["validity"],
        "iterations": st["iterations"],
        "propagations": st["propagations"],
        "checks": st["collision checks"],
        "nodes": planner.tree_size,
        "nearest neighbour": prof["nearest neighbour"],
        "goal": prof["goal"],
        "rejected": st["rejected samples"],
    }


def summarise(runs: list[dict[str, float]]) -> dict[str, float]:
    def tot(k: str) -> float:
        return float(sum(r[k] for r in runs))

    total, prop, valid = tot("total"), tot("propagation"), tot("validity")
    overhead = total - prop - valid
    iterations, props = tot("iterations"), tot("propagations")
    out = {
        "runs": len(runs),
        "solved": tot("solved"),
        "median time [s]": statistics.median(r["total"] for r in runs),
        "median nodes": statistics.median(r["nodes"] for r in runs),
        "iterations": iterations,
        "propagations": props,
        "time per propagation [us]": 1e6 * prop / max(props, 1),
        "time per validity check [us]": 1e6 * valid / max(tot("checks"), 1),
        "propagation + validity [s]": prop + valid,
        "overhead [s]": overhead,
        "overhead per iteration [us]": 1e6 * overhead / max(iterations, 1),
        "overhead per propagation [us]": 1e6 * overhead / max(props, 1),
        "overhead / (propagation + validity)": overhead / max(prop + valid, 1e-12),
        "total [s]": total,
    }
    for k in ("nearest neighbour", "goal", "rejected"):
        if k in runs[0]:
            out[k] = tot(k)
    return out


COLUMNS = [
    ("runs", "{:.0f}"),
    ("solved", "{:.0f}"),
    ("median time [s]", "{:.2f}"),
    ("median nodes", "{:.0f}"),
    ("iterations", "{:.0f}"),
    ("propagations", "{:.0f}"),
    ("time per propagation [us]", "{:.1f}"),
    ("propagation + validity [s]", "{:.2f}"),
    ("overhead [s]", "{:.2f}"),
    ("overhead per iteration [us]", "{:.1f}"),
    ("overhead per propagation [us]", "{:.1f}"),
    ("overhead / (propagation + validity)", "{:.2f}"),
]


#: the goal: RG-RRT's own overhead at most this many times its propagation + validity time
GOAL_RATIO = 1.0


def goal_line(rg: dict[str, float]) -> str:
    """The goal's verdict on one problem: met or MISSED, with the measured ratio."""
    ratio = rg["overhead / (propagation + validity)"]
    status = "met" if ratio <= GOAL_RATIO else "**MISSED**"
    return f"Goal (RG-RRT's overhead <= {GOAL_RATIO:g} x its propagation + validity time): {status} ({ratio:.2f})."


def solved_line(per_planner: dict[str, dict[str, float]]) -> str:
    """Each planner's solved runs with Wilson's 95 % interval."""
    from ompl_taskspace.benchmark.stats import format_rate

    parts = [
        f"{planner} {s['solved']:.0f}/{s['runs']:.0f}: {format_rate(round(s['solved']), round(s['runs']))}"
        for planner, s in per_planner.items()
    ]
    return "Solved (exact solutions, Wilson 95 % interval): " + "; ".join(parts) + "."


def report(results: dict[str, dict[str, dict[str, float]]], scenes: dict[str, Any], args: argparse.Namespace) -> str:
    verdicts = {
        name: per["rgrrt"]["overhead / (propagation + validity)"] <= GOAL_RATIO
        for name, per in results.items()
        if "rgrrt" in per
    }
    missed = [name for name, ok in verdicts.items() if not ok]
    lines = [
        "# RG-RRT's own cost per iteration next to OMPL's C++ control::RRT",
        "",
        "Generated by `benchmarks/rgrrt_overhead.py` (do not edit). Command: `" + " ".join(sys.argv) + "`",
        "",
        "Wall time of each run split into propagation (time inside the dynamics), validity (time",
        "inside the validity checker) and overhead (everything else: the planner's own loop, and for",
        "OMPL's RRT the C++ -> Python crossings of its callbacks). RRT's propagation time is measured",
        "around the setup's Python propagator (state conversions and RRT's iteration counting",
        "included); RG-RRT's around its calls of the same dynamics object. Iterations: RG-RRT's tested",
        "samples (accepted or rejected), RRT's extensions (propagation sequences). Sums over all runs.",
        "The goal is overhead / (propagation + validity) <= 1 for RG-RRT.",
        "",
        f"Goal met on {len(verdicts) - len(missed)} of {len(verdicts)} problems"
        + (f"; **MISSED** on {', '.join(missed)}." if missed else "."),
        "",
    ]
    for name, per_planner in results.items():
        prob, params, opts = scenes[name]
        lines += [
            f"## {name}",
            "",
            f"problem `{prob}` with {', '.join(f'{k} = {v}' for k, v in params.items()) or 'its defaults'}; "
            f"RG-RRT options {', '.join(f'{k} = {v}' for k, v in opts.items()) or 'defaults'}",
            "",
            "| planner | " + " | ".join(c for c, _ in COLUMNS) + " |",
            "|---|" + "---|" * len(COLUMNS),
        ]
        for planner, s in per_planner.items():
            lines.append(f"| {planner} | " + " | ".join(f.format(s[c]) for c, f in COLUMNS) + " |")
        rg = per_planner.get("rgrrt")
        if rg is not None:
            lines += [
                "",
                f"RG-RRT's overhead: nearest neighbours {rg['nearest neighbour']:.2f} s, goal tests "
                f"{rg['goal']:.2f} s, the rest {rg['overhead [s]'] - rg['nearest neighbour'] - rg['goal']:.2f} s; "
                f"{rg['rejected']:.0f} of {rg['iterations']:.0f} samples rejected.",
                "",
                goal_line(rg),
            ]
        lines += ["", solved_line(per_planner), ""]
    load = os.getloadavg()
    lines += [
        "## Machine",
        "",
        f"{platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} CPUs, "
        f"load average at the end {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} (1 / 5 / 15 min); "
        f"runs: {args.runs} per planner and problem, at most {args.time:g} s each; RG-RRT seeds {args.seed}..{args.seed + args.runs - 1}, OMPL's RNG seeded once with {args.seed}.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="runs per planner and problem (default 5)")
    ap.add_argument("--time", type=float, default=30.0, help="time limit per run [s] (default 30)")
    ap.add_argument("--seed", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--problems", default=",".join(PROBLEMS), help="comma-separated subset of " + ", ".join(PROBLEMS))
    ap.add_argument(
        "--dynamics",
        default="closed_form",
        help="comma-separated dynamics models of the pendulum and acrobot: closed_form (the configs'), pinocchio",
    )
    ap.add_argument("--out", type=Path, default=HERE / "results" / "overhead", help="output folder")
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(args.seed)  # before any OMPL RNG exists: RRT's runs are repeatable in sequence
    results: dict[str, dict[str, dict[str, float]]] = {}
    scenes: dict[str, Any] = {}
    models = [m.strip() for m in args.dynamics.split(",") if m.strip()]
    for problem_name in args.problems.split(","):
        cfg, overrides = PROBLEMS[problem_name]
        for model in models:
            if model != "closed_form" and problem_name == "car":
                continue  # kinematic: one model only
            name = problem_name if model == "closed_form" else f"{problem_name}, {model} dynamics"
            extra = {} if model == "closed_form" else {"dynamics_model": model}
            prob, params, opts = read_scene(cfg, {**overrides, **extra})
            scenes[name] = (prob, params, opts)
            per: dict[str, list[dict[str, float]]] = {"rgrrt": [], "rrt": []}
            for r in range(args.runs):
                seed = args.seed + r
                per["rgrrt"].append(run_rgrrt(prob, params, opts, args.time, seed))
                per["rrt"].append(run_rrt(prob, params, args.time, seed))
                print(
                    f"{name} run {r + 1}/{args.runs}: rgrrt {per['rgrrt'][-1]['total']:.2f} s, "
                    f"rrt {per['rrt'][-1]['total']:.2f} s",
                    flush=True,
                )
            results[name] = {k: summarise(v) for k, v in per.items()}
    args.out.mkdir(parents=True, exist_ok=True)
    text = report(results, scenes, args)
    (args.out / "OVERHEAD.md").write_text(text)
    (args.out / "overhead.json").write_text(json.dumps({"results": results, "scenes": scenes}, indent=2))
    print(text)
    print(f"wrote {args.out / 'OVERHEAD.md'} and {args.out / 'overhead.json'}")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
