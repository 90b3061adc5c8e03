"""E3 on development members: TSRRT+PFL's rate bound with and without the passive base (issue 34, round 4).

``tsrrt_pfl``'s rate bound (``max_state_rate = 12`` in the E3 configs) holds every joint but the hip by
default (``rate_joints = unsteered``): the held joints and the passive base. The base's rate is the
swing itself: the straight chain passes the bottom with the upright's energy at ``sqrt(2 dV / I)``,
and a chain swinging up bent at the hip passes it faster, by how much depending on each arm's masses
and lengths. This script plans DEVELOPMENT members of ``passive-arm-family`` and the uniform
``passive-arm`` of the same N (at its 3 N m, the arm the settings were chosen on) with the problem and
TSRRT+PFL settings of ``pfl_family_dev_n<N>.cfg``, once per ``rate_joints`` choice and seed, each run
limited by a count of termination-condition calls (not a clock: the figures depend on the seed
alone), and reads the counters: solved, tree states, the best goal distance, ``rate-bound stops``, the
stops at which the passive base carried the largest rate (*base stops*), and the share of the
steering's commands whose linearizing torques left the PFL's bounds (*saturated*).

    python benchmarks/pfl_family_passive_rate.py --n 5 --out benchmarks/results/pfl_family_passive_rate/n5
    python benchmarks/pfl_family_passive_rate.py --n 10 --out benchmarks/results/pfl_family_passive_rate/n10
    python benchmarks/pfl_family_passive_rate.py --n 20 --members 0 1 2 --seeds 5 \
        --out benchmarks/results/pfl_family_passive_rate/n20
"""

from __future__ import annotations

import argparse
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pfl_family_dev import development_member, plan_member, plan_uniform, write_report

from ompl_taskspace.planner_registry.ts_rrt_pfl import RATE_JOINTS
from ompl_taskspace.planners.ts_rrt_pfl import KinodynamicTSRRT
from ompl_taskspace.problems.passive_arm_family import family_arm

HERE = Path(__file__).resolve().parent
#: the chain lengths with a development config pfl_family_dev_n<N>.cfg
NS = (2, 5, 10, 20)
MEMBERS = (0, 1, 2, 3, 4)
SEEDS = (5, 6)
RATE = 12.0
CALLS = 30000


class _StopCounter:
    """Counts a planner's rate-bound stops by the joint with the largest rate (wraps ``_state_ok``)."""

    def __init__(self) -> None:
        self.by_joint: dict[int, int] = {}
        self._inner = KinodynamicTSRRT._state_ok

    def __enter__(self) -> _StopCounter:
        counter, inner = self, self._inner

        def state_ok(planner: KinodynamicTSRRT, x: Any) -> bool:
            before = planner.stats["rate-bound stops"]
            ok = inner(planner, x)
            if planner.stats["rate-bound stops"] > before:
                half = planner.system.dim // 2  # type: ignore[union-attr]
                j = int(np.argmax(np.abs(np.asarray(x)[half:])))
                counter.by_joint[j] = counter.by_joint.get(j, 0) + 1
            return ok

        KinodynamicTSRRT._state_ok = state_ok  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        KinodynamicTSRRT._state_ok = self._inner  # type: ignore[method-assign]


def run(n: int, member: int | None, which: str, seed: int, calls: int) -> dict[str, Any]:
    """One run of TSRRT+PFL on ``member`` (None: the uniform arm) with the rate bound on ``which`` joints."""
    params = {"seed": seed, "max_state_rate": RATE, "rate_joints": which}
    with _StopCounter() as stops:
        if member is None:
            _, setup, planner = plan_uniform(n, calls, params)
        else:
            _, setup, planner = plan_member(n, member, calls, params)
    steer = planner.controller
    return {
        "solved": bool(setup.haveExactSolutionPath()),
        "states": int(planner.tree_size),
        "best": float(np.min(planner.goal_dist.view)),
        "stops": int(planner.progress()["rate-bound stops"]),
        "base stops": stops.by_joint.get(0, 0),
        "saturated": steer.saturated / max(1, steer.commands),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results" / "pfl_family_passive_rate")
    parser.add_argument("--calls", type=int, default=CALLS, help="termination-condition calls per run")
    parser.add_argument("--n", type=int, default=10, choices=NS, help="chain length (2, 5, 10, 20)")
    parser.add_argument("--members", type=development_member, nargs="*", default=list(MEMBERS))
    parser.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS), help="planner seeds (development)")
    parser.add_argument(
        "--rate-joints", nargs="*", default=["unsteered", "held"], choices=RATE_JOINTS, help="rate_joints choices"
    )
    args = parser.parse_args()
    n = args.n
    command = f"--n {n}"
    if args.members != list(MEMBERS):
        command += " --members " + " ".join(map(str, args.members))
    if args.seeds != list(SEEDS):
        command += " --seeds " + " ".join(map(str, args.seeds))
    if args.rate_joints != ["unsteered", "held"]:
        command += " --rate-joints " + " ".join(args.rate_joints)
    if args.calls != CALLS:
        command += f" --calls {args.calls}"
    lines = [
        f"# E3 development members, N = {n}: TSRRT+PFL's rate bound with and without the passive base",
        "",
        f"Generated by `python benchmarks/pfl_family_passive_rate.py {command}` on {datetime.now(UTC):%Y-%m-%d} "
        "(never edit by hand).",
        "",
        f"DEVELOPMENT members of `passive-arm-family` and the uniform `passive-arm` (member *uniform*, its 3 N m), "
        f"the problem and TSRRT+PFL settings of `pfl_family_dev_n{n}.cfg`, `max_state_rate = {RATE:g}` on the "
        f"joints `rate_joints` names (*unsteered*: all but the hip; *held*: the joints the shape task holds, "
        f"not the passive base), seeds {', '.join(map(str, args.seeds))}, {args.calls} termination-condition calls "
        "per run. *base stops*: rate-bound stops at which the passive base had the largest rate; *saturated*: "
        "share of the steering's commands whose linearizing torques left the PFL's bounds.",
        "",
        "| member | drawn ratio | rate_joints | seed | solved | tree states | best goal distance | rate-bound stops "
        "| base stops | saturated |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    solved: dict[tuple[str, str], int] = {}
    runs: dict[tuple[str, str], int] = {}
    for member in (*args.members, None):
        label = "uniform" if member is None else str(member)
        drawn = "-" if member is None else f"{family_arm(n, member).torque_ratio:.2f}"
        group = "uniform" if member is None else "members"
        for which in args.rate_joints:
            for seed in args.seeds:
                r = run(n, member, which, seed, args.calls)
                solved[(group, which)] = solved.get((group, which), 0) + int(r["solved"])
                runs[(group, which)] = runs.get((group, which), 0) + 1
                row = (
                    f"| {label} | {drawn} | {which} | {seed} | {'yes' if r['solved'] else 'no'} | {r['states']} | "
                    f"{r['best']:.3f} | {r['stops']} | {r['base stops']} | {r['saturated']:.2f} |"
                )
                print(row, flush=True)
                lines.append(row)
    lines += [""]
    for which in args.rate_joints:
        lines.append(
            f"N = {n}, rate_joints = {which}: members solved {solved.get(('members', which), 0)} of "
            f"{runs.get(('members', which), 0)} runs, the uniform arm {solved.get(('uniform', which), 0)} of "
            f"{runs.get(('uniform', which), 0)}."
        )
    lines.append("")
    write_report(args.out, "PASSIVE_RATE.md", lines)
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
