"""TSRRT's CPU time per iteration against an earlier commit's, side by side: the same trees, the cost of growing them.

For speed work that must not change TSRRT's trees (issue 33: at N <= 20 a C++ TSRRT iteration costs 12-42 us, the
package's 0.7-1.8 ms). The package at ``--baseline`` (a git revision of this checkout, checked out in a temporary
``git worktree``) and the working tree (uncommitted edits included) each run in a worker process of their own (the
revision's package first on ``PYTHONPATH``), started once and kept; every case and seed is solved by both in turn,
the order alternating, under a call budget (termination-condition checks), so the tree depends on the seed alone.
Each pair must give the same tree, bit for bit: a hash of every node's state, parent, control, duration, goal
distance and task value, the dynamic domains and the planner's counters (the script stops otherwise). Each solve's
time is the worker's process CPU time inside ``solve`` (other work on the machine does not inflate it as it
inflates wall-clock time); problem and setup are built before the clock starts, and each worker solves one case
once before the measured runs (imports, caches).

The report has, per case: the runs, the iterations, the CPU time per iteration of both, and the ratio of the summed
CPU times (current over baseline) with a bootstrap 95 % interval (the seeds' pairs resampled, 10 000 times,
seeded). Written to ``--out`` as ``RESULTS.md`` (generated, not typed) and ``runs.json``.

    python benchmarks/ts_rrt_iteration_cost.py --baseline 520d445 --cases corridor:10,corridor:20 --seeds 1-6

Cases: ``corridor:N`` (OMPL's corridor, the problem's defaults) and ``open:N`` (the open scene of
``benchmarks/ts_rrt_open_scene.cfg``); TSRRT with its defaults (on the corridor the problem's own) and the seed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from results_md import emit, parse_seeds

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CASES = "corridor:10,corridor:20,open:10,open:100"
OPEN_SCENE_CFG = HERE / "ts_rrt_open_scene.cfg"
#: the bootstrap's resamples
RESAMPLES = 10_000


# ------------------------------------------------------------------------------------------------ worker side
def build_setup(case: str) -> Any:
    """The setup of ``case`` (``corridor:N`` or ``open:N``) with the package on ``sys.path``."""
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup

    kind, _, n = case.partition(":")
    if kind == "corridor":
        return make_setup(make_problem("corridor", {"n_links": n}))
    if kind == "open":
        from ompl_taskspace.config import problem_overrides, read_config

        name, overrides, _ = problem_overrides(read_config(OPEN_SCENE_CFG))
        return make_setup(make_problem(name, {**overrides, "n_links": n}))
    raise ValueError(f"unknown case {case!r}: corridor:N or open:N")


def tree_hash(planner: Any) -> str:
    """A hash of everything the tree holds and the planner counted (not its timings)."""
    h = hashlib.sha256()
    tree = planner.tree
    for a in (tree.X.view, tree.parent.view, tree.U.view, tree.steps.view, tree.goal_dist.view):
        h.update(np.ascontiguousarray(a).tobytes())
    for a in (planner.nn.points.view, planner.domain.view, planner.blocks.view):
        h.update(np.ascontiguousarray(a).tobytes())
    counters = {k: v for k, v in planner.progress().items() if not k.endswith(" time us")}
    h.update(json.dumps(counters, sort_keys=True).encode())
    return h.hexdigest()[:16]


def solve_once(setups: dict[str, Any], case: str, seed: int, budget: int) -> dict[str, Any]:
    """One TSRRT solve of ``case`` (defaults, ``seed``) within ``budget`` termination checks."""
    from ompl_taskspace.core.termination import call_count_condition
    from ompl_taskspace.planner_registry import make_planner

    if case not in setups:
        setups[case] = build_setup(case)
    setup = setups[case]
    planner = make_planner("tsrrt", setup, {"seed": str(seed)})
    setup.setPlanner(planner)
    setup.setup()
    ptc = call_count_condition(budget)
    c0 = time.process_time()
    planner.solve(ptc)
    cpu = time.process_time() - c0
    if planner.last_error is not None:
        raise RuntimeError(planner.last_error)
    st = planner.progress()
    return {
        "cpu": cpu,
        "iterations": int(st["iterations"]),
        "nodes": int(st["graph states"]),
        "checks": int(st["collision checks"]),
        "commands": int(st["controller commands"]),
        "hash": tree_hash(planner),
    }


def worker() -> None:
    """Answer JSON jobs ``{"case", "seed", "budget"}`` from stdin, one JSON line each, until stdin closes."""
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    setups: dict[str, Any] = {}
    for line in sys.stdin:
        job = json.loads(line)
        try:
            out = solve_once(setups, job["case"], int(job["seed"]), int(job["budget"]))
        except Exception as exc:  # noqa: BLE001 - reported to the parent, which stops
            out = {"error": f"{type(exc).__name__}: {exc}"}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    sys.stdout.flush()
    os._exit(0)  # nanobind's leak report at exit is noise here


# ------------------------------------------------------------------------------------------------ parent side
def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True, text=True).stdout.strip()


class Worker:
    """A worker process running this script with the package of ``tree`` first on ``PYTHONPATH``."""

    def __init__(self, tree: Path) -> None:
        env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"],
            cwd=tree,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def run(self, case: str, seed: int, budget: int) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps({"case": case, "seed": seed, "budget": budget}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"ts_rrt_iteration_cost: a worker ended (exit status {self.proc.wait()})")
        out = json.loads(line)
        if "error" in out:
            raise SystemExit(f"ts_rrt_iteration_cost: {case} seed {seed}: {out['error']}")
        return out

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def ratio_interval(cur: list[float], base: list[float], seed: int = 0) -> tuple[float, float, float]:
    """``sum(cur) / sum(base)`` and its bootstrap 95 % interval (the pairs resampled together)."""
    a, b = np.asarray(cur), np.asarray(base)
    ratio = float(a.sum() / b.sum())
    if len(a) < 2:
        return ratio, float("nan"), float("nan")
    idx = np.random.default_rng(seed).integers(0, len(a), size=(RESAMPLES, len(a)))
    lo, hi = np.percentile(a[idx].sum(axis=1) / b[idx].sum(axis=1), [2.5, 97.5])
    return ratio, float(lo), float(hi)


def report(rows: list[dict[str, Any]], command: str, rev: str, head: str, budget: int) -> str:
    """The generated markdown report of the paired runs."""
    load = os.getloadavg()
    lines = [
        "# TSRRT's CPU time per iteration against an earlier commit's, same trees",
        "",
        "Generated by benchmarks/ts_rrt_iteration_cost.py. Do not edit: rerun the command to regenerate it.",
        "",
        "```bash",
        command,
        "```",
        "",
        f"The package at {rev} (baseline) and the working tree at {head} (current), each in a worker process of its "
        f"own, every case and seed solved by both in turn (the order alternating) within {budget} termination "
        "checks; the same tree, bit for bit, asserted pair by pair (nodes, controls, durations, goal distances, task "
        "values, domains, counters). CPU time: each worker's process CPU time inside `solve`. TSRRT with its "
        f"defaults (on the corridor the problem's own). Load average at the end {load[0]:.2f}, {load[1]:.2f}, "
        f"{load[2]:.2f} on {os.cpu_count()} cores.",
        "",
        "| case | runs | iterations (all runs) | baseline CPU [s] | current CPU [s] | baseline CPU per iteration [us] | "
        "current CPU per iteration [us] | current / baseline [95 % interval] |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    groups = {c: [r for r in rows if r["case"] == c] for c in dict.fromkeys(r["case"] for r in rows)}
    if len(groups) > 1:
        groups["all cases"] = rows
    for case, of in groups.items():
        base = [r["baseline"]["cpu"] for r in of]
        cur = [r["current"]["cpu"] for r in of]
        its = sum(r["current"]["iterations"] for r in of)
        ratio, lo, hi = ratio_interval(cur, base)
        lines.append(
            f"| {case} | {len(of)} | {its} | {sum(base):.3f} | {sum(cur):.3f} | {1e6 * sum(base) / its:.0f} | "
            f"{1e6 * sum(cur) / its:.0f} | {ratio:.3f} [{lo:.3f}, {hi:.3f}] |"
        )
    same = all(r["baseline"]["hash"] == r["current"]["hash"] for r in rows)
    lines += [
        "",
        f"Same trees in every pair: {'yes' if same else 'NO'}.",
        "",
        "| case | seed | nodes | iterations | collision checks | controller commands | baseline CPU [s] | "
        "current CPU [s] | tree hash |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        c = r["current"]
        lines.append(
            f"| {r['case']} | {r['seed']} | {c['nodes']} | {c['iterations']} | {c['checks']} | {c['commands']} | "
            f"{r['baseline']['cpu']:.4f} | {c['cpu']:.4f} | {c['hash']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="git revision of the baseline package (required unless --worker)")
    ap.add_argument("--cases", default=CASES, help=f"comma-separated corridor:N or open:N (default {CASES})")
    ap.add_argument("--seeds", type=parse_seeds, default="1-6", help="development seeds, e.g. 1-6 or 1,3,5")
    ap.add_argument("--budget", type=int, default=3000, help="termination-condition checks per solve")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "ts_rrt_iteration_cost")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker()
        return 0
    if not args.baseline:
        ap.error("--baseline is required")
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    bad = [c for c in cases if c.partition(":")[0] not in ("corridor", "open") or not c.partition(":")[2].isdigit()]
    if bad or not cases:
        ap.error(f"--cases: {', '.join(bad) or 'none'}: give corridor:N or open:N, e.g. {CASES}")
    rev = git("rev-parse", "--short", args.baseline)
    dirty = git("status", "--porcelain", "--", "planners", "spaces", "robots", "ompl_taskspace")
    head = git("rev-parse", "--short", "HEAD") + (" + uncommitted edits" if dirty else "")
    argv_text = argv if argv is not None else sys.argv[1:]
    command = " ".join(["python", "benchmarks/ts_rrt_iteration_cost.py", *argv_text])
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="ts_rrt_iteration_cost_") as tmp:
        tree = Path(tmp) / "baseline"
        git("worktree", "add", "--detach", str(tree), rev)
        workers: dict[str, Worker] = {}
        try:
            workers = {"baseline": Worker(tree), "current": Worker(REPO)}
            for w in workers.values():  # imports and caches before the measured runs
                w.run(cases[0], args.seeds[0], min(args.budget, 200))
            for k, (case, seed) in enumerate((c, s) for c in cases for s in args.seeds):
                order = ["baseline", "current"] if k % 2 == 0 else ["current", "baseline"]
                row: dict[str, Any] = {"case": case, "seed": seed}
                for side in order:
                    row[side] = workers[side].run(case, seed, args.budget)
                if row["baseline"]["hash"] != row["current"]["hash"]:
                    raise SystemExit(
                        f"ts_rrt_iteration_cost: {case} seed {seed}: the trees differ "
                        f"(baseline {row['baseline']}, current {row['current']})"
                    )
                print(json.dumps(row), flush=True)
                rows.append(row)
        finally:
            for w in workers.values():
                w.close()
            git("worktree", "remove", "--force", str(tree))
            git("worktree", "prune")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runs.json").write_text(json.dumps({"command": command, "rows": rows}, indent=1) + "\n")
    emit(report(rows, command, rev, head, args.budget), args.out / "RESULTS.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
