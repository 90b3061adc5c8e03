"""Where TSRRT's CPU time per iteration goes at small N: a CPU-time profile grouped by the code that spends it.

Issue 33 asks where a TSRRT iteration's millisecond goes at N <= 20 (a C++ TSRRT iteration costs 12-42 us there).
This script solves each case (``corridor:N`` or ``open:N``, as ``ts_rrt_iteration_cost.py`` builds them) on the
given seeds under a call budget, profiled by ``cProfile`` with the process's CPU time as its clock, and charges
every function's own time to a *part* of the package: a function of the package is its module's part (the table
below); numpy's Python wrappers, its builtins and the C++ calls (coal's ``computeCollisions``, the OMPL
termination condition) are charged to the package functions that called them, in proportion to the time each
caller spent in them (cProfile's caller table), so that, for example, the cosines of the forward kinematics count
as kinematics and a ``np.linalg.eigh`` of the controller as the controller. The profiler's own cost inflates small
calls more than large ones: the shares say where the time goes, the CPU time per iteration without the profiler
is measured beside them in separate solves. Writes ``PROFILE.md`` to ``--out`` (generated, not typed).

    python benchmarks/ts_rrt_cpu_profile.py --cases corridor:10,open:10 --seeds 1-6 --budget 3000
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path
from typing import Any

from results_md import emit, parse_seeds
from ts_rrt_iteration_cost import CASES, build_setup

HERE = Path(__file__).resolve().parent

#: (part, the path fragments of its modules), the first that matches a function's file wins
PARTS = (
    ("collision checking (coal or the planar checker)", ("core/collision.py",)),
    ("validity wrappers (bounds, counters)", ("ompl_taskspace/setup.py", "robots/robot.py")),
    ("clearance potential and free-hand task samples", ("problems/free_space.py",)),
    ("kinematic controller (J+, null space, command)", ("controllers/kinematic.py", "controllers/base.py")),
    ("forward kinematics, task projection, Jacobian", ("robots/planar_kinematics.py", "spaces/task_space.py")),
    ("propagation (q + u dt)", ("core/dynamics.py",)),
    ("tree storage and nearest neighbour", ("planners/tree.py",)),
    ("TSRRT's own loop (sampling, extensions, windows, posture moves)", ("planners/ts_rrt.py", "planners/base.py")),
)
OTHER = "other package code"


def part_of(filename: str) -> str | None:
    """The part of a package file, ``OTHER`` for the package's other files, None outside the package."""
    name = filename.replace(os.sep, "/")
    for part, fragments in PARTS:
        if any(f in name for f in fragments):
            return part
    return OTHER if "ompl_taskspace" in name or "/planners/" in name or "/robots/" in name else None


def charge(stats: dict[Any, Any]) -> dict[str, float]:
    """Every function's own time charged to a part (module docstring): ``part -> seconds``.

    A function outside the package passes its time on to its callers, each in proportion to the cumulative time
    it spent in the function when called from there (cProfile's caller table; the call counts when those are 0),
    down to package functions; a cycle of such functions, or a function without callers, counts as ``OTHER``.
    """
    shares: dict[Any, dict[str, float]] = {}  # function -> part -> fraction of its time

    def fractions(func: Any) -> dict[str, float]:
        if func in shares:
            return shares[func]
        own = part_of(func[0])
        if own is not None:
            shares[func] = {own: 1.0}
            return shares[func]
        shares[func] = {OTHER: 1.0}  # while its callers are looked at: a cycle stops here
        callers = {c: v for c, v in stats[func][4].items() if c in stats}
        weights = {c: v[3] for c, v in callers.items()}
        if not sum(weights.values()) > 0:
            weights = {c: float(v[1]) for c, v in callers.items()}
        total = sum(weights.values())
        if total > 0:
            out: dict[str, float] = {}
            for caller, w in weights.items():
                for part, f in fractions(caller).items():
                    out[part] = out.get(part, 0.0) + (w / total) * f
            shares[func] = out
        return shares[func]

    seconds: dict[str, float] = {}
    for func, entry in stats.items():
        for part, f in fractions(func).items():
            seconds[part] = seconds.get(part, 0.0) + f * entry[2]
    return seconds


def solve(setup: Any, seed: int, budget: int) -> Any:
    from ompl_taskspace.core.termination import call_count_condition
    from ompl_taskspace.planner_registry import make_planner

    planner = make_planner("tsrrt", setup, {"seed": str(seed)})
    setup.setPlanner(planner)
    setup.setup()
    planner.solve(call_count_condition(budget))
    if planner.last_error is not None:
        raise RuntimeError(planner.last_error)
    return planner


def profile_case(case: str, seeds: list[int], budget: int) -> dict[str, Any]:
    """The CPU time per iteration (no profiler) and the profile's parts of one case."""
    setup = build_setup(case)
    solve(setup, seeds[0], min(budget, 200))  # imports and caches first
    cpu = 0.0
    iterations = commands = checks = 0
    for seed in seeds:
        c0 = time.process_time()
        planner = solve(setup, seed, budget)
        cpu += time.process_time() - c0
        st = planner.progress()
        iterations += int(st["iterations"])
        commands += int(st["controller commands"])
        checks += int(st["collision checks"])
    profiler = cProfile.Profile(time.process_time)
    profiler.enable()
    for seed in seeds:
        solve(setup, seed, budget)
    profiler.disable()
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    parts = charge(stats)
    return {"cpu": cpu, "iterations": iterations, "commands": commands, "checks": checks, "parts": parts}


def report(results: dict[str, dict[str, Any]], command: str, budget: int, seeds: list[int]) -> str:
    load = os.getloadavg()
    cases = list(results)
    lines = [
        "# Where TSRRT's CPU time per iteration goes at small N",
        "",
        "Generated by benchmarks/ts_rrt_cpu_profile.py. Do not edit: rerun the command to regenerate it.",
        "",
        "```bash",
        command,
        "```",
        "",
        f"TSRRT with its defaults (on the corridor the problem's own), seeds {', '.join(map(str, seeds))}, "
        f"{budget} termination checks per solve. CPU time per iteration: the process CPU time of the solves "
        "without the profiler over their iterations. Shares: a CPU-time profile of the same solves, every "
        "function's own time charged to the part of the package that spent it (numpy and C++ calls to their "
        f"callers; the script's docstring). Load average at the end {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} "
        f"on {os.cpu_count()} cores.",
        "",
        "| | " + " | ".join(cases) + " |",
        "|---|" + "---:|" * len(cases),
        "| iterations (all solves) | " + " | ".join(str(results[c]["iterations"]) for c in cases) + " |",
        "| controller commands per iteration | "
        + " | ".join(f"{results[c]['commands'] / results[c]['iterations']:.2f}" for c in cases)
        + " |",
        "| collision checks per iteration | "
        + " | ".join(f"{results[c]['checks'] / results[c]['iterations']:.2f}" for c in cases)
        + " |",
        "| CPU per iteration [us] | "
        + " | ".join(f"{1e6 * results[c]['cpu'] / results[c]['iterations']:.0f}" for c in cases)
        + " |",
    ]
    names = [p for p, _ in PARTS] + [OTHER]
    for name in names:
        cells = []
        for c in cases:
            parts = results[c]["parts"]
            total = sum(parts.values())
            share = parts.get(name, 0.0) / total if total else 0.0
            per_it = share * 1e6 * results[c]["cpu"] / results[c]["iterations"]
            cells.append(f"{100 * share:.0f} % ({per_it:.0f} us)")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Each share's microseconds: the share times the CPU per iteration without the profiler.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=CASES, help=f"comma-separated corridor:N or open:N (default {CASES})")
    ap.add_argument("--seeds", type=parse_seeds, default="1-6", help="development seeds, e.g. 1-6 or 1,3,5")
    ap.add_argument("--budget", type=int, default=3000, help="termination-condition checks per solve")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "ts_rrt_iteration_cost" / "PROFILE.md")
    args = ap.parse_args(argv)
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    bad = [c for c in cases if c.partition(":")[0] not in ("corridor", "open") or not c.partition(":")[2].isdigit()]
    if bad or not cases:
        ap.error(f"--cases: {', '.join(bad) or 'none'}: give corridor:N or open:N, e.g. {CASES}")
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    results = {case: profile_case(case, args.seeds, args.budget) for case in cases}
    command = " ".join(["python", "benchmarks/ts_rrt_cpu_profile.py", *(argv if argv is not None else sys.argv[1:])])
    emit(report(results, command, args.budget, args.seeds), args.out)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # nanobind's leak report at exit is noise here
