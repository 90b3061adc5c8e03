"""Where RG-RRT's propagations go: its counters on the hand-built acrobot and the rg-family's development members.

Each case runs RG-RRT with its default options once, under a call-count termination condition
(``--budget`` checks; the counts depend on the seed alone, not on the machine), and reads what the
planner counted: iterations, rejected samples, goal samples and goal refills, reachable points per
node, the share of them deactivated (the chosen control's points, on the new edge or taken over by
the new node), the share of nodes that were never extended (no child) and the share of the
reachable points those nodes own (propagated for the rejection rule alone), extension steps
taken, known extension stops (:mod:`ompl_taskspace.planners.rg_rrt`: a step that was not
propagated because the stored next path point is no nearer) and reused path states; and, of
the accepted samples, the share whose chosen reachable point belongs to a node that is *not*
the sample's nearest tree node (measured afterwards from the recorded samples against the
nodes the tree had when each was decided: the share of the growth that a rule looking only at
the nodes nearest to the samples, such as ``lazy_reachable``'s, cannot see). Where the propagations
go, per node: the reachable sets' (``set propagations``, node sets and goal refills), the
extensions' past the chosen point (``extension propagations``, of which ``invalid extension steps``
ended on an invalid state), the steps that made chosen extrapolated points real (``realized
steps``, with ``extrapolate_sets``) and the duration probe's 16; and the reachable-set points that
were extrapolated instead of propagated. Where the validity checks go, per node: the reachable sets'
when they are built (``set checks``), the checks of chosen points not checked yet (``point checks``,
with ``lazy_validity``; in brackets the chosen points found invalid, dropped and their samples decided
again), the rest (extensions, realized points, the start); and the reachable points that ever won a
sample (``chosen points``: one per node grown from a set) against the set states checked. On
``CLASS:MEMBER`` cases OMPL's ``control::RRT`` runs under the same budget beside it (``--rrt``): its
propagations and validity checks per node of its tree.

Options: ``--set KEY=VALUE`` gives RG-RRT an option (as in a benchmark config; repeatable).

Cases: ``hand:SEED`` (the tests' ``hand_acrobot``, ``tests/control_setups.py``: plain OMPL, its own
RK4 propagator and ``ob.GoalState``; the planner seeded with SEED) and ``CLASS:MEMBER``
(``rg-family`` development members, through the package's setup; planner seed 5).

Writes ``RESULTS.md`` and ``results.json`` to ``--out``. Nothing is typed by hand.

    python benchmarks/rg_counters.py
    python benchmarks/rg_counters.py --cases hand:1,car:0 --budget 3000
    python benchmarks/rg_counters.py --cases double_integrator:0 --budget 200000 --rrt --set extrapolate_sets=false
    python benchmarks/rg_counters.py --cases double_integrator:0 --budget 200000 --rrt --set lazy_validity=true
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ompl_taskspace.core.termination import call_count_condition

HERE = Path(__file__).resolve().parent
CASES = "hand:1,hand:2,pendulum:0,acrobot:0,acrobot:1,car:0,car:1,double_integrator:0,double_integrator:1"


def run_rrt(case: str, budget: int) -> dict[str, Any]:
    """OMPL's ``control::RRT`` on a ``CLASS:MEMBER`` case under the same budget: nodes and propagations."""
    from ompl import base as ob
    from ompl import control as oc

    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup

    name, arg = case.split(":")
    ss = make_setup(problem_spec("rg-family").make({"class": name, "member": arg}, where=case))
    planner = oc.RRT(ss.getSpaceInformation())
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(call_count_condition(budget))
    data = ob.PlannerData(ss.getSpaceInformation())
    planner.getPlannerData(data)
    nodes = int(data.numVertices())
    propagations = int(ss.counters.propagations)
    return {
        "rrt nodes": nodes,
        "rrt propagations": propagations,
        "rrt per node": propagations / max(1, nodes),
        "rrt checks": int(ss.counters.validity_checks),
    }


def run_case(case: str, budget: int, seed: int = 5, options: dict[str, str] | None = None) -> dict[str, Any]:
    """One case's counters."""
    import numpy as np

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.planners import RGRRT, RGRRTOptions
    from ompl_taskspace.problems import problem_spec
    from ompl_taskspace.setup import make_setup

    name, arg = case.split(":")
    if name == "hand":
        from control_setups import hand_acrobot

        ss, _ = hand_acrobot()
        from ompl_taskspace.planner_registry import planner_spec

        typed = planner_spec("rgrrt").parse(options or {}, where="--set")
        planner: Any = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=int(arg), record_samples=True, **typed))
    else:
        ss = make_setup(problem_spec("rg-family").make({"class": name, "member": arg}, where=case))
        planner = make_planner("rgrrt", ss, {"seed": str(seed), "record_samples": "true", **(options or {})})
    ss.setPlanner(planner)
    ss.setup()
    planner.solve(call_count_condition(budget))
    st = planner.progress()
    n = planner.tree_size
    parent = planner.parent.view
    extended = np.zeros(n, dtype=bool)
    extended[parent[parent >= 0]] = True
    owner = planner.index.owner.view
    used = ~planner.index.nn.active[planner.index.entry.view]
    points = max(1, len(owner))
    return {
        "case": case,
        "owner not nearest node": _owner_not_nearest(planner),
        "budget": budget,
        "solved": bool(ss.haveExactSolutionPath()),
        "nodes": n,
        "propagations": int(st["propagations"]),
        "iterations": int(st["iterations"]),
        "rejected share": st["rejected samples"] / max(1, st["iterations"]),
        "goal samples": int(st["goal samples"]),
        "goal refills": int(st["goal refills"]),
        "reachable points per node": len(owner) / max(1, n),
        "points deactivated": float(used.sum()) / points,
        "nodes never extended": float(np.count_nonzero(~extended)) / max(1, n),
        "points of nodes never extended": float(np.count_nonzero(~extended[owner])) / points,
        "extension steps": int(st["extension steps"]),
        "known extension stops": int(st["known extension stops"]),
        "reused path states": int(st["reused path states"]),
        "reachable steps": int(planner.reach_steps),
        "set propagations": int(st["set propagations"]),
        "extension propagations": int(st["extension propagations"]),
        "invalid extension steps": int(st["invalid extension steps"]),
        "realized steps": int(st["realized steps"]),
        "extrapolated points": int(st["extrapolated points"]),
        "extrapolation misses": int(st["extrapolation misses"]),
        "nodes extended": float(np.count_nonzero(extended)) / max(1, n),
        "validity checks": int(st["collision checks"]),
        "set checks": int(st["set checks"]),
        "point checks": int(st["point checks"]),
        "invalid chosen points": int(st["invalid chosen points"]),
        "chosen points": int(st["chosen points"]),
    }


def _owner_not_nearest(planner: Any) -> float:
    """Of the accepted samples, the share whose reachable point's owner is not the nearest node.

    Each recorded sample is compared with the nodes the tree had when it was decided (nodes are
    numbered in the order they were added and never removed), under the planner's own metric.
    """
    import numpy as np

    accepted = [(s, reach, n) for s, reach, n, _ in planner.samples if reach >= 0]
    if not accepted:
        return 0.0
    emb = planner.index.embedding
    W = emb.embed(planner.X.view)
    owner = planner.index.owner.view
    other = 0
    for lo in range(0, len(accepted), 256):
        part = accepted[lo : lo + 256]
        Q = emb.embed(np.array([s for s, _, _ in part]))
        D = emb.between(W[None, :, :], Q[:, None, :])  # (samples, nodes)
        D[np.arange(len(W))[None, :] >= np.array([n for _, _, n in part])[:, None]] = np.inf  # nodes added later
        nearest = np.argmin(D, axis=1)  # ties: the lowest index, as the index answers
        other += int(np.count_nonzero(nearest != owner[[r for _, r, _ in part]]))
    return other / len(accepted)


def seed_set(rows: list[dict[str, Any]]) -> str:
    """``development``, ``evaluation`` or ``mixed``: the rg-family members of the cases (``hand:SEED``: development)."""
    sets = {
        "evaluation" if not r["case"].startswith("hand:") and int(r["case"].split(":")[1]) >= 1000 else "development"
        for r in rows
    }
    return sets.pop() if len(sets) == 1 else "mixed"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=CASES, help="comma-separated hand:SEED or CLASS:MEMBER")
    ap.add_argument("--budget", type=int, default=3000, help="termination-condition checks per run")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_counters")
    ap.add_argument("--seed", type=int, default=5, help="RG-RRT's seed on CLASS:MEMBER cases")
    ap.add_argument("--rrt", action="store_true", help="run control::RRT beside it on CLASS:MEMBER cases")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="an RG-RRT option (repeatable)")
    args = ap.parse_args(argv)
    options = dict(item.split("=", 1) for item in args.set)
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    sys.path.insert(0, str(HERE.parent / "tests"))
    rows = []
    for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
        row = run_case(case, args.budget, args.seed, options)
        if args.rrt and not case.startswith("hand:"):
            row.update(run_rrt(case, args.budget))
        print(json.dumps(row), flush=True)
        rows.append(row)
    command = "python benchmarks/rg_counters.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [
        "# Where RG-RRT's propagations go (its counters)",
        "",
        f"Made by `{command.strip()}` (`benchmarks/rg_counters.py`); RG-RRT's default options,",
        f"{args.budget} termination-condition checks per case, planner seed {args.seed} on the rg-family cases"
        + (f", options {', '.join(args.set)}." if args.set else "."),
        f"Seed set: {seed_set(rows)} (rg-family members below 1000 are development members, 1000 and up",
        "evaluation ones; hand:SEED is the tests' own acrobot); one run per case, its counts fixed by the seed",
        "and the call budget (no interval).",
        "",
        "| case | nodes | propagations | per node | rejected share | goal samples / refills | "
        "points per node | deactivated | nodes never extended | their points | extension steps | "
        "known stops | reused states | accepted from a node not the nearest |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['nodes']} | {r['propagations']} | {r['propagations'] / max(1, r['nodes']):.2f} | "
            f"{r['rejected share']:.2f} | {r['goal samples']} / {r['goal refills']} | "
            f"{r['reachable points per node']:.1f} | {r['points deactivated']:.2f} | "
            f"{r['nodes never extended']:.2f} | {r['points of nodes never extended']:.2f} | "
            f"{r['extension steps']} | {r['known extension stops']} | {r['reused path states']} | "
            f"{r['owner not nearest node']:.2f} |"
        )
    lines += [
        "",
        "Where the propagations go, per node of RG-RRT's tree: the reachable sets' (node sets and goal",
        "refills), the steps that made chosen extrapolated points real, the extensions' past the chosen",
        "point (in brackets: how many extensions ended on an invalid state), the duration probe's 16 spread",
        "over the tree; the reachable-set points extrapolated instead of propagated (in brackets: the misses);",
        "and control::RRT's propagations per node of its own tree under the same budget.",
        "",
        "| case | K | nodes | per node | sets | realized | extensions (invalid) | probe | extrapolated points "
        "(misses) | RRT nodes | RRT per node |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        n = max(1, r["nodes"])
        probe = r["propagations"] - r["set propagations"] - r["realized steps"] - r["extension propagations"]
        rrt = f"{r['rrt nodes']} | {r['rrt per node']:.2f}" if "rrt nodes" in r else " | "
        lines.append(
            f"| {r['case']} | {r['reachable steps']} | {r['nodes']} | {r['propagations'] / n:.2f} | "
            f"{r['set propagations'] / n:.2f} | {r['realized steps'] / n:.2f} | "
            f"{r['extension propagations'] / n:.2f} ({r['invalid extension steps']}) | {probe / n:.2f} | "
            f"{r['extrapolated points']} ({r['extrapolation misses']}) | {rrt} |"
        )
    lines += [
        "",
        "Where the validity checks go, per node of RG-RRT's tree: all of them, the reachable sets' when they",
        "are built, the chosen points' checked when chosen (lazy_validity; in brackets: found invalid and",
        "dropped), the rest (extensions, realized points, the start); per propagation; the reachable points",
        "that ever won a sample (or lay in the goal) over the set states checked; control::RRT's checks per",
        "node and per propagation under the same budget.",
        "",
        "| case | checks per node | sets | when chosen (invalid) | rest | per propagation | "
        "chosen / set checks | RRT per node | RRT per propagation |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        n = max(1, r["nodes"])
        rest = r["validity checks"] - r["set checks"] - r["point checks"]
        rrt = (
            f"{r['rrt checks'] / max(1, r['rrt nodes']):.2f} | {r['rrt checks'] / max(1, r['rrt propagations']):.2f}"
            if "rrt checks" in r
            else " | "
        )
        lines.append(
            f"| {r['case']} | {r['validity checks'] / n:.2f} | {r['set checks'] / n:.2f} | "
            f"{r['point checks'] / n:.2f} ({r['invalid chosen points']}) | {rest / n:.2f} | "
            f"{r['validity checks'] / max(1, r['propagations']):.2f} | "
            f"{r['chosen points']} / {r['set checks']} = {r['chosen points'] / max(1, r['set checks']):.3f} | {rrt} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"command": command.strip(), "runs": rows}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
