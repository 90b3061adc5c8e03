"""RG-RRT's CPU time against an earlier commit's, in one process: the same trees, side by side.

For speed work that must not change the trees: RG-RRT's three modules (``planners/rg_rrt.py``,
``planners/reachability.py``, ``planners/nearest.py``) are read from ``--baseline`` (a git revision
of this checkout) and imported beside the working tree's under a private package name; the rest of
the package (``planners/base.py``, ``planners/tree.py``, the problems, the dynamics) is shared, and
must be the same at both (checked: the script stops otherwise). Each case and seed is solved by both
in turn (the order alternating), under a call budget (termination-condition checks), so the trees
depend on the seeds alone; each pair must give the same nodes, propagations and reachable points
(a hash of the tree and of the index), and the process CPU time of each solve is recorded.

With ``--set KEY=VALUE`` the working tree's planner runs with that option (an option the baseline may
not have, e.g. one that must grow the same trees by other means): then the pairs must give the same
tree (states, parents, controls, durations), and the index may differ.

The report has, per class (members and seeds pooled), the CPU time summed over the runs for both,
their ratio, the geometric mean of the paired per-run ratios with a 95 % interval (normal
approximation over the log-ratios) and the CPU time per propagation. Writes ``RESULTS.md`` and
``results.json`` to ``--out``; nothing is typed by hand.

    python benchmarks/rg_cpu_ab.py --baseline 4a15aa1
    python benchmarks/rg_cpu_ab.py --baseline 4a15aa1 --cases double_integrator:0,car:0 --repeats 1
    python benchmarks/rg_cpu_ab.py --baseline HEAD --cases double_integrator:0 --set lazy_validity=true
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import math
import statistics
import subprocess
import sys
import time
import types
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CASES = ",".join(f"pendulum:{m}" for m in range(6))
#: RG-RRT's own modules, read from the baseline revision
MODULES = ("nearest", "reachability", "rg_rrt")
#: modules both must share unchanged (the baseline's RG-RRT runs on the current ones)
SHARED = ("planners/base.py", "planners/tree.py")
PRIVATE = "_rg_baseline"


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout


def load_baseline(rev: str) -> Any:
    """RG-RRT's modules at ``rev`` as the package ``_rg_baseline``; returns its ``rg_rrt`` module."""
    changed = git("diff", "--stat", rev, "--", *SHARED).strip()
    if changed:
        raise SystemExit(f"rg_cpu_ab: {', '.join(SHARED)} differ between {rev} and the working tree:\n{changed}")
    package = types.ModuleType(PRIVATE)
    package.__path__ = []
    sys.modules[PRIVATE] = package
    module = None
    for name in MODULES:
        source = git("show", f"{rev}:planners/{name}.py")
        for other in MODULES:
            source = source.replace(f"ompl_taskspace.planners.{other}", f"{PRIVATE}.{other}")
        spec = importlib.util.spec_from_loader(f"{PRIVATE}.{name}", loader=None, origin=f"{rev}:planners/{name}.py")
        assert spec is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        exec(compile(source, spec.origin or name, "exec"), module.__dict__)  # noqa: S102 - the checkout's own code
    return module


def solve(module: Any, case: str, seed: int, budget: int, options: dict[str, Any] | None = None) -> dict[str, Any]:
    """One RG-RRT solve (defaults and ``options``, seeded) of an rg-family member with ``module``'s planner."""
    from ompl_taskspace.core.termination import call_count_condition
    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup, numpy_validity

    name, member = case.split(":")
    ss = make_setup(problem_spec("rg-family").make({"class": name, "member": member}, where=case))
    planner = module.RGRRT(
        ss.getSpaceInformation(),
        module.RGRRTOptions(seed=seed, **(options or {})),
        dynamics=ss.problem.dynamics,
        validity=numpy_validity(ss),
    )
    ss.setPlanner(planner)
    ss.setup()
    c0 = time.process_time()
    planner.solve(call_count_condition(budget))
    cpu = time.process_time() - c0
    h = hashlib.sha256()
    for a in (planner.X.view, planner.parent.view, planner.U.view, planner.steps.view):
        h.update(np.ascontiguousarray(a).tobytes())
    tree = h.hexdigest()[:16]
    for a in (planner.index.states.view, planner.index.nn.active):
        h.update(np.ascontiguousarray(a).tobytes())
    st = planner.progress()
    return {
        "cpu time": cpu,
        "propagations": int(st["propagations"]),
        "nodes": int(st["graph states"]),
        "validity checks": int(st["collision checks"]),
        "hash": h.hexdigest()[:16],
        "tree hash": tree,
    }


def interval(ratios: list[float]) -> tuple[float, float, float]:
    """Geometric mean of ``ratios`` and its 95 % interval (normal approximation over the log-ratios)."""
    from ompl_taskspace.benchmark.stats import Z95

    logs = [math.log(r) for r in ratios]
    mean = statistics.fmean(logs)
    if len(logs) < 2:
        return math.exp(mean), math.nan, math.nan
    half = Z95 * statistics.stdev(logs) / math.sqrt(len(logs))
    return math.exp(mean), math.exp(mean - half), math.exp(mean + half)


def seed_set(rows: list[dict[str, Any]]) -> str:
    """``development``, ``evaluation`` or ``mixed``: the rg-family members of the runs."""
    sets = {"evaluation" if int(r["case"].split(":")[1]) >= 1000 else "development" for r in rows}
    return sets.pop() if len(sets) == 1 else "mixed"


def _by_class(rows: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The runs by class (a case's name before ``:``), classes and runs in the runs' order."""
    classes: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        classes.setdefault(r["case"].split(":")[0], []).append(r)
    return classes


def _total(rows: list[dict[str, Any]], side: str, key: str) -> float:
    """The sum of counter ``key`` of one ``side`` (``baseline`` or ``current``) over ``rows``."""
    return sum(r[side][key] for r in rows)


def report(rows: list[dict[str, Any]], command: str, rev: str, head: str) -> str:
    lines = [
        "# RG-RRT's CPU time against an earlier commit's, same trees, one process",
        "",
        f"Made by `{command}` (`benchmarks/rg_cpu_ab.py`): RG-RRT's modules at {rev} (baseline) beside the",
        f"working tree's at {head} (current), each case and seed solved by both in turn, the same trees",
        "(a hash) asserted run by run. CPU time: process CPU time of the solves.",
        f"Seed set: {seed_set(rows)} (rg-family members below 1000 are development members, 1000 and up",
        "evaluation ones).",
        "",
        "| class | runs | baseline CPU [s] | current CPU [s] | current / baseline (sums) | paired geometric mean "
        "[95 % interval] | baseline / current CPU per propagation [us] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for cls, of in _by_class(rows).items():
        base, cur = _total(of, "baseline", "cpu time"), _total(of, "current", "cpu time")
        props = _total(of, "current", "propagations")
        g, lo, hi = interval([r["current"]["cpu time"] / r["baseline"]["cpu time"] for r in of])
        lines.append(
            f"| {cls} | {len(of)} | {base:.3f} | {cur:.3f} | {cur / base:.3f} | {g:.3f} [{lo:.3f}, {hi:.3f}] | "
            f"{1e6 * base / props:.1f} / {1e6 * cur / props:.1f} |"
        )
    key = "tree hash" if any(r.get("options") for r in rows) else "hash"
    same = all(r["baseline"][key] == r["current"][key] for r in rows)
    lines += ["", f"Same trees in every pair: {'yes' if same else 'NO'}.", ""]
    if key == "tree hash":
        lines[-2] = (
            f"Same trees in every pair: {'yes' if same else 'NO'} (states, parents, controls, durations; the current"
            f" side with {', '.join(f'{k}={v}' for k, v in rows[0]['options'].items())}, so its index may differ)."
        )
    if all("validity checks" in r["current"] for r in rows):
        lines += [
            "| class | baseline / current validity checks | per propagation, baseline / current |",
            "|---|---:|---:|",
        ]
        for cls, of in _by_class(rows).items():
            cb, cc = _total(of, "baseline", "validity checks"), _total(of, "current", "validity checks")
            pb, pc = _total(of, "baseline", "propagations"), _total(of, "current", "propagations")
            lines.append(f"| {cls} | {cb} / {cc} | {cb / max(1, pb):.2f} / {cc / max(1, pc):.2f} |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", required=True, help="git revision of the baseline's RG-RRT modules")
    ap.add_argument("--cases", default=CASES, help="comma-separated rg-family CLASS:MEMBER")
    ap.add_argument("--seeds", default="11,12,13,14,15,16", help="comma-separated seeds")
    ap.add_argument("--repeats", type=int, default=2, help="solves of each case and seed per side (default 2)")
    ap.add_argument("--budget", type=int, default=200000, help="termination-condition checks per run")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_cpu_ab")
    ap.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="an option of the current side (repeatable)"
    )
    args = ap.parse_args(argv)
    from ompl import util as ou

    from ompl_taskspace.planners import rg_rrt as current

    ou.setLogLevel(ou.LOG_WARN)
    baseline = load_baseline(args.baseline)
    rev = git("rev-parse", "--short", args.baseline).strip()
    own = [f"planners/{name}.py" for name in MODULES]  # uncommitted edits of other planners are not RG-RRT's
    head = git("rev-parse", "--short", "HEAD").strip() + (
        " + edits" if git("status", "--porcelain", *own).strip() else ""
    )
    seeds = [int(s) for s in args.seeds.split(",")]
    from ompl_taskspace.planner_registry import planner_spec

    given = dict(item.split("=", 1) for item in args.set)
    options = {k: v for k, v in planner_spec("rgrrt").parse(given, where="--set").items() if k in given}
    key = "tree hash" if options else "hash"
    rows = []
    for r in range(args.repeats):
        for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
            for seed in seeds:
                order = [("baseline", baseline), ("current", current)]
                if (r + seed) % 2:
                    order.reverse()
                row: dict[str, Any] = {"case": case, "seed": seed, "repeat": r, "options": given}
                for side, module in order:
                    row[side] = solve(module, case, seed, args.budget, options if side == "current" else None)
                if row["baseline"][key] != row["current"][key]:
                    raise SystemExit(
                        f"rg_cpu_ab: {case} seed {seed}: the trees differ ({row['baseline']} / {row['current']})"
                    )
                print(json.dumps(row), flush=True)
                rows.append(row)
    command = "python benchmarks/rg_cpu_ab.py " + " ".join(argv if argv is not None else sys.argv[1:])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"command": command.strip(), "runs": rows}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text(report(rows, command.strip(), rev, head))
    print((args.out / "RESULTS.md").read_text())
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()
    sys.exit(main())
