"""E3 on Spong's acrobot: TSRRT+PFL with and without the goal capture rollouts, by a count of planner calls.

``capture_time = 0.1`` (with ``rate_joints = held``) is ``tsrrt_pfl``'s default since issue 34's round 7, chosen on
development members of ``passive-arm-family`` (docs/experiments.md E3). This script plans the problem and the
TSRRT+PFL settings of the acrobot's development config ``pfl_swingup_acrobot.cfg`` (read from the config itself:
its ``[problem]`` keys and its ``tsrrt_pfl`` entry) once per variant and planner seed, each run limited by a count
of termination-condition calls, not a clock (the figures depend on the seed alone, not on a shared machine's
load): *held* (the capture off, ``capture_time = 0``: the default before round 7 on this config, which bounds no
joint rate, so ``rate_joints`` changes nothing here) and *capture-held* (the default). The seeds are development
seeds: the acrobot's evaluation is ``pfl_swingup_eval_acrobot.cfg``'s run seeds, never planned here.

Per run: solved, tree states, the best goal distance and where its best node misses the goal (the passive
shoulder's and the elbow's angle [rad], the largest joint rate [rad/s], the share of the squared goal distance in
the rates), the tree states within twice the goal radius, the capture rollouts (rollouts / propagation steps /
states kept / rollouts that ended in the goal) and how they ended, and the solve's CPU time [s]. Runs are appended
to ``runs.jsonl`` in the output folder as they finish (``--resume`` skips the runs it holds). The report ends with
the solved counts with Wilson's 95 % interval and the two variants paired seed by seed (the exact two-sided sign
test of the discordant pairs).

The report in ``benchmarks/results/pfl_acrobot_capture/`` (round 8)::

    python benchmarks/pfl_acrobot_capture.py
"""

from __future__ import annotations

import argparse
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pfl_family_capture import _Rollouts, capture_counters, rollout_ends, summary_lines, variant_params
from pfl_family_dev import _solve, changed_options, journal_run, read_journal, write_report

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.problems import make_problem

HERE = Path(__file__).resolve().parent
CONFIG = HERE / "pfl_swingup_acrobot.cfg"
SEEDS = (5, 6, 7, 8, 9, 10, 11, 12)
CALLS = 60000
VARIANTS = ("held", "capture-held")
LABEL = "acrobot"


def acrobot_settings() -> tuple[dict[str, str], dict[str, str]]:
    """``(problem keys, TSRRT+PFL parameters)`` of ``pfl_swingup_acrobot.cfg``, as the config's text."""
    spec = read_benchmark(CONFIG)
    problem = dict(spec.experiments[0].overrides)
    entry = next(p for p in spec.planners if p.kind == "tsrrt_pfl")
    return problem, dict(entry.params)


def run(which: str, seed: int, calls: int) -> dict[str, Any]:
    """One run of TSRRT+PFL on the config's acrobot with variant ``which``; its counters."""
    problem_settings, planner_settings = acrobot_settings()
    problem = make_problem("acrobot", problem_settings)
    # the variants' capture_time and rate_joints; the config bounds no rate, and the acrobot holds no joint
    params = {k: v for k, v in variant_params(which, 0.1).items() if k != "max_state_rate"}
    with _Rollouts() as rollouts:
        t0 = time.process_time()
        problem, setup, planner = _solve(problem, planner_settings, calls, {"seed": seed, **params})
        cpu = time.process_time() - t0
    goal = setup.goal
    radius = float(goal.radius)
    d = planner.goal_dist.view
    best = int(np.argmin(d))
    xb = planner.X.view[best]
    diff = goal.layout.difference(xb, goal.center) * goal.weights
    n = xb.size // 2
    return {
        "solved": bool(setup.haveExactSolutionPath()),
        "states": int(planner.tree_size),
        "best": float(d[best]),
        "best shoulder": float(abs(diff[0])),
        "best elbow": float(abs(diff[1])),
        "best rate": float(np.max(np.abs(xb[n:]))),
        "rate share": float(diff[n:] @ diff[n:] / max(diff @ diff, 1e-300)),
        "near states": int(np.sum(d <= 2 * radius)),
        **capture_counters(planner, rollouts),
        "cpu": cpu,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results" / "pfl_acrobot_capture")
    parser.add_argument("--calls", type=int, default=CALLS, help="termination-condition calls per run")
    parser.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS), help="planner seeds (development)")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--resume", action="store_true", help="skip the runs the output folder's runs.jsonl holds")
    args = parser.parse_args()
    if args.calls < 1:
        parser.error(f"--calls must be at least 1, not {args.calls}")
    command = changed_options(parser, args, "seeds", "variants", "calls")
    setting = {"config": CONFIG.name, "calls": args.calls}
    journal = args.out / "runs.jsonl"
    runs = read_journal(journal, setting, args.resume)
    args.out.mkdir(parents=True, exist_ok=True)
    for seed in args.seeds:
        for which in args.variants:
            key = f"{LABEL}/{which}/{seed}"
            if key in runs:
                continue
            runs[key] = run(which, seed, args.calls)
            journal_run(journal, key, setting, runs[key])
    lines = [
        "# E3 on the acrobot: TSRRT+PFL with and without the goal capture rollouts",
        "",
        f"Generated by `python benchmarks/pfl_acrobot_capture.py{command}` on {datetime.now(UTC):%Y-%m-%d} "
        "(never edit by hand).",
        "",
        "DEVELOPMENT runs: the problem and TSRRT+PFL settings of `pfl_swingup_acrobot.cfg` (Spong's acrobot, elbow "
        f"bound 10 N m, goal radius 0.3), planner seeds {', '.join(map(str, args.seeds))}, {args.calls} "
        "termination-condition calls per run. Variants: *held* (`capture_time = 0`, the default before round 7) and "
        "*capture-held* (`capture_time = 0.1`, the default since). *Best node*: the tree node nearest the goal: its "
        "weighted miss in the shoulder (passive) and the elbow [rad], its largest joint rate [rad/s], the share of "
        "its squared goal distance in the rates. *Near*: tree states within twice the goal radius. *Rollouts*: "
        "capture rollouts / their propagation steps / states kept / rollouts that ended in the goal; *ends*: how "
        "they ended (*left*: beyond twice the capture radius) and the share of their commands the torque bound cut. "
        "*CPU*: the solve's process time [s] (a machine shared with other jobs makes it noisy).",
        "",
        "| variant | seed | solved | tree states | best goal distance | best node: shoulder, elbow, rate, rate share "
        "| near states | rollouts | ends | CPU [s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for which in args.variants:
        for seed in args.seeds:
            r = runs.get(f"{LABEL}/{which}/{seed}")
            if r is None:
                continue
            lines.append(
                f"| {which} | {seed} | {'yes' if r['solved'] else 'no'} | {r['states']} | {r['best']:.3f} | "
                f"{r['best shoulder']:.2f}, {r['best elbow']:.2f}, {r['best rate']:.1f}, {r['rate share']:.2f} | "
                f"{r['near states']} | {r['rollouts']} / {r['capture steps']} / {r['capture states']} / "
                f"{r['capture goals']} | {rollout_ends(r)} | {r['cpu']:.1f} |"
            )
    lines += [
        "",
        *summary_lines("the acrobot", runs, [LABEL], args.variants, args.seeds, groups={"acrobot": [LABEL]}),
        "",
    ]
    write_report(args.out, "CAPTURE.md", lines)
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
