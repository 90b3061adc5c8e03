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
the nodes nearest to the samples, such as ``lazy_reachable``'s, cannot see).

Cases: ``hand:SEED`` (the tests' ``hand_acrobot``, ``tests/control_setups.py``: plain OMPL, its own
RK4 propagator and ``ob.GoalState``; the planner seeded with SEED) and ``CLASS:MEMBER``
(``rg-family`` development members, through the package's setup; planner seed 5).

Writes ``RESULTS.md`` and ``results.json`` to ``--out``. Nothing is typed by hand.

    python benchmarks/rg_counters.py
    python benchmarks/rg_counters.py --cases hand:1,car:0 --budget 3000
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


def run_case(case: str, budget: int) -> dict[str, Any]:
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
        planner: Any = RGRRT(ss.getSpaceInformation(), RGRRTOptions(seed=int(arg), record_samples=True))
    else:
        ss = make_setup(problem_spec("rg-family").make({"class": name, "member": arg}, where=case))
        planner = make_planner("rgrrt", ss, {"seed": "5", "record_samples": "true"})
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default=CASES, help="comma-separated hand:SEED or CLASS:MEMBER")
    ap.add_argument("--budget", type=int, default=3000, help="termination-condition checks per run")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "rg_counters")
    args = ap.parse_args(argv)
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    sys.path.insert(0, str(HERE.parent / "tests"))
    rows = []
    for case in [c.strip() for c in args.cases.split(",") if c.strip()]:
        row = run_case(case, args.budget)
        print(json.dumps(row), flush=True)
        rows.append(row)
    command = "python benchmarks/rg_counters.py " + " ".join(argv if argv is not None else sys.argv[1:])
    lines = [
        "# Where RG-RRT's propagations go (its counters)",
        "",
        f"Made by `{command.strip()}` (`benchmarks/rg_counters.py`); RG-RRT's default options,",
        f"{args.budget} termination-condition checks per case.",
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
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"command": command.strip(), "runs": rows}, indent=1) + "\n")
    (args.out / "RESULTS.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out / 'RESULTS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
