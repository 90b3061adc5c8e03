"""TSRRT with uniform task samples against samples where the hand can be, under call budgets (issue 33, round 5).

Grows TSRRT trees on OMPL's corridor or constricted problem (or the arm) for a fixed number of
termination checks (a call budget: the figures depend on the seed alone, not on the machine's
load), once per variant and development seed, paired by seed, and writes a Markdown table: exact
or not, the checks used, the best node's distance to the goal, the tree's size, and the counters
that tell the mechanisms apart (blocked commands, rejected samples, posture moves), with the CPU
time of each solve (informative only: the machine is shared). A variant is a set of problem
parameters (``task_sampler = uniform`` or ``free``, problems/free_space.py) and TSRRT
parameters (``null_space = clearance``, controllers/kinematic.py; round 6: ``task_visibility = true``, a
sample to the nearest node whose hand sees it, planners/ts_rrt.py step 3; the round-5 variants have it off; round 7:
``failure_radius``, failure regions, planners/ts_rrt.py step 3; ``fold_fraction``, fold moves in place of a share
of the posture moves, planners/ts_rrt.py step 4).

    python benchmarks/ts_rrt_sampler_probe.py --problem corridor --n-links 50 --seeds 1-6 --calls 8000 --variants 'uniform,free,uniform + clearance,free + clearance' --out benchmarks/results/ts_rrt_sampler_probe/corridor_50.md
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

import numpy as np
from results_md import emit, parse_seeds
from ts_rrt_detour_probe import solve

from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup

#: the variants compared: a name, the problem's parameters and TSRRT's parameters beside the seed
#: (the round-5 variants without task-space visibility, round 6's ``visibility`` with it)
VARIANTS: dict[str, tuple[dict[str, str], dict[str, str]]] = {
    "uniform": ({"task_sampler": "uniform"}, {"null_space": "none", "task_visibility": "false"}),
    "free": ({"task_sampler": "free"}, {"null_space": "none", "task_visibility": "false"}),
    "uniform + clearance": ({"task_sampler": "uniform"}, {"null_space": "clearance", "task_visibility": "false"}),
    "free + clearance": ({"task_sampler": "free"}, {"null_space": "clearance", "task_visibility": "false"}),
    "free + visibility": ({"task_sampler": "free"}, {"null_space": "none", "task_visibility": "true"}),
    "free + clearance + visibility": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "task_visibility": "true"},
    ),
    "free + clearance + goal visibility": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "goal_visibility": "true"},
    ),
    # round 7 (corridor): fold moves in place of a share of the posture moves (planners/ts_rrt.py, "Fold moves")
    "free + clearance + fold": ({"task_sampler": "free"}, {"null_space": "clearance", "fold_fraction": "0.5"}),
    "free + clearance + fold 1": ({"task_sampler": "free"}, {"null_space": "clearance", "fold_fraction": "1"}),
    "free + clearance + fold on block": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_on_block": "1"},
    ),
    "free + clearance + fold + follow": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "follow_fraction": "1"},
    ),
    # round 8 (corridor): a new tree after a stretch without progress (planners/ts_rrt.py, "Restarts")
    "free + clearance + fold + restarts 250": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "restart_patience": "250"},
    ),
    "free + clearance + fold + restarts 500": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "restart_patience": "500"},
    ),
    # round 7 (constricted): failure regions of radius rho (planners/ts_rrt.py step 3, "Failure regions")
    "free + clearance + regions 0.025": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "task_visibility": "false", "failure_radius": "0.025"},
    ),
    "free + clearance + regions 0.05": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "task_visibility": "false", "failure_radius": "0.05"},
    ),
    # round 8 (constricted): fold moves with the goal bias's samples to the nodes that see them
    "free + clearance + fold + goal visibility": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true"},
    ),
    # round 9 (constricted): the constricted defaults with the corridor's restarts
    "free + clearance + fold + goal visibility + restarts 500": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true", "restart_patience": "500"},
    ),
    "free + clearance + fold + goal visibility + hidden 200": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true", "hidden_patience": "200"},
    ),
    "free + clearance + fold + goal waypoints": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true", "goal_waypoints": "32"},
    ),
    "free + clearance + fold + goal waypoints + follow": (
        {"task_sampler": "free"},
        {
            "null_space": "clearance",
            "fold_fraction": "0.5",
            "goal_visibility": "true",
            "goal_waypoints": "32",
            "follow_fraction": "1",
        },
    ),
    # round 10 (constricted): trees grown in turn (planners/ts_rrt.py, "Restarts")
    "free + clearance + fold + goal visibility + 2 trees": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true", "trees": "2"},
    ),
    "free + clearance + fold + goal visibility + 3 trees": (
        {"task_sampler": "free"},
        {"null_space": "clearance", "fold_fraction": "0.5", "goal_visibility": "true", "trees": "3"},
    ),
}
#: TSRRT's parameters of every variant beneath its own: fold moves, restarts and goal visibility off unless the variant
#: names them (the corridor's TSRRT defaults since round 7 and 8 are fold_fraction = 0.5 and restart_patience = 500,
#: the constricted problem's since round 8 fold_fraction = 0.5 and goal_visibility = true, since round 10 trees = 2; the
#: earlier variants are the planners they were)
BENEATH: dict[str, str] = {"fold_fraction": "0", "restart_patience": "0", "goal_visibility": "false", "trees": "1"}
#: the counters written per run
COUNTERS = (
    "blocked commands",
    "rejected samples",
    "hidden samples",
    "posture moves",
    "region-held samples",
    "fold moves",
    "restarts",
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="corridor")
    ap.add_argument("--n-links", type=int, default=50)
    ap.add_argument("--seeds", type=parse_seeds, default="1-6", help="development seeds, e.g. 1-6 or 1,3,5")
    ap.add_argument("--calls", type=int, default=8000, help="termination checks per solve")
    ap.add_argument("--variants", default="uniform,free", help=f"comma-separated, of: {', '.join(VARIANTS)}")
    ap.add_argument("--problem-param", action="append", default=[], metavar="KEY=VALUE", help="for every variant")
    ap.add_argument("--planner-param", action="append", default=[], metavar="KEY=VALUE", help="for every variant")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    extra_problem = dict(kv.split("=", 1) for kv in args.problem_param)
    extra_planner = dict(kv.split("=", 1) for kv in args.planner_param)
    names = [v.strip() for v in args.variants.split(",")]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant(s) {', '.join(unknown)}; valid: {', '.join(VARIANTS)}")
    seeds = args.seeds
    command = shlex.join(
        ["python", "benchmarks/ts_rrt_sampler_probe.py", *(argv if argv is not None else sys.argv[1:])]
    )
    setups = {}
    for name in names:
        problem_params = {"n_links": str(args.n_links), **extra_problem, **VARIANTS[name][0]}
        key = tuple(sorted(problem_params.items()))
        if key not in setups:
            setups[key] = make_setup(make_problem(args.problem, problem_params))
    first = next(iter(setups.values())).problem
    tolerance = first.goal.radius
    own = first.extras.get("tsrrt_defaults", {})
    lines = [
        f"# Task-sampler probe: {args.problem}, N = {args.n_links}",
        "",
        "Generated by benchmarks/ts_rrt_sampler_probe.py. Do not edit: rerun the command to regenerate it.",
        "",
        "```bash",
        command,
        "```",
        "",
        f"TSRRT, {args.calls} termination checks per solve (the same figures on any machine; CPU time informative "
        f"only), goal tolerance {tolerance:g} m. Variants (problem parameters; TSRRT parameters): "
        + "; ".join(f"{n}: {VARIANTS[n][0]}; {VARIANTS[n][1]}" for n in names)
        + (f"; every variant: {extra_problem}; {extra_planner}" if extra_problem or extra_planner else "")
        + (f"; TSRRT's defaults on this problem: {own}" if own else "")
        + f"; beneath every variant's own TSRRT parameters: {BENEATH}"
        + ". With restarts (planners/ts_rrt.py, 'Restarts') the best distance is that of every tree grown, the nodes "
        + "those of the last.",
        "",
        "| variant | exact | seeds solved | median best [m] |",
        "|---|---:|---|---:|",
    ]
    rows = []
    summary = []
    for name in names:
        problem_params, planner_params = VARIANTS[name]
        setup = setups[tuple(sorted({"n_links": str(args.n_links), **extra_problem, **problem_params}.items()))]
        solved, bests = [], []
        for seed in seeds:
            r = solve(setup, {"seed": str(seed), **BENEATH, **extra_planner, **planner_params}, args.calls, COUNTERS)
            print(name, seed, r, flush=True)
            solved += [seed] if r["exact"] else []
            bests.append(r["best"])
            rows.append(
                f"| {name} | {seed} | {'yes' if r['exact'] else 'no'} | {r['checks']} | {r['best']:.4f} | {r['nodes']} "
                + "".join(f"| {r[k]} " for k in COUNTERS)
                + f"| {r['cpu']:.1f} |"
            )
        summary.append(
            f"| {name} | {len(solved)}/{len(seeds)} | {', '.join(map(str, solved)) or '-'} "
            f"| {float(np.median(bests)):.4f} |"
        )
    lines += summary
    lines += [
        "",
        "| variant | seed | exact | checks | best [m] | nodes | " + " | ".join(COUNTERS) + " | CPU [s] |",
        "|---|---:|---|---:|---:|---:|" + "---:|" * len(COUNTERS) + "---:|",
        *rows,
    ]
    emit("\n".join(lines) + "\n", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
