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
steering's commands whose linearizing torques left the PFL's bounds (*saturated*). The report ends with
the solved counts per ``rate_joints`` choice with Wilson's 95 % interval and the runs paired by member
and seed: solved by one choice only, by both, by neither, and the exact sign test of the discordant pairs.

    python benchmarks/pfl_family_passive_rate.py --n 5 --out benchmarks/results/pfl_family_passive_rate/n5
    python benchmarks/pfl_family_passive_rate.py --n 10 --out benchmarks/results/pfl_family_passive_rate/n10
    python benchmarks/pfl_family_passive_rate.py --n 20 --members 0 1 2 --seeds 5 \
        --out benchmarks/results/pfl_family_passive_rate/n20
    python benchmarks/pfl_family_passive_rate.py --n 5 --seeds 7 8 9 10 \
        --out benchmarks/results/pfl_family_passive_rate/n5_seeds7-10
    python benchmarks/pfl_family_passive_rate.py --n 10 --seeds 7 8 9 10 \
        --out benchmarks/results/pfl_family_passive_rate/n10_seeds7-10
    python benchmarks/pfl_family_passive_rate.py --n 20 --members 0 1 2 --seeds 7 8 9 10 \
        --out benchmarks/results/pfl_family_passive_rate/n20_seeds7-10
"""

from __future__ import annotations

import argparse
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pfl_family_dev import changed_options, development_member, plan_member, plan_uniform, write_report

from ompl_taskspace.benchmark.stats import format_rate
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


def sign_test(only_a: int, only_b: int) -> float:
    """Exact two-sided sign (McNemar) test of paired runs solved by one variant only.

    Under the null hypothesis that the variants solve equally often, each of the ``m = only_a + only_b``
    discordant pairs (one variant solved, the other not) falls to either side with probability 1/2, so
    ``only_a ~ Bin(m, 1/2)``; the p-value is ``min(1, 2 P[Bin(m, 1/2) <= min(only_a, only_b)])``.
    The concordant pairs (both or neither solved) carry no information on the difference.

    Args:
        only_a: Pairs solved by the first variant alone.
        only_b: Pairs solved by the second variant alone.

    Returns:
        The p-value in [0, 1] (1 with no discordant pair).
    """
    m = only_a + only_b
    k = min(only_a, only_b)
    tail = sum(math.comb(m, i) for i in range(k + 1)) / 2.0**m
    return min(1.0, 2.0 * tail)


def paired_cells(pairs: list[tuple[bool, bool]]) -> str:
    """A paired table's counting cells: ``first only | second only | both | neither | p``.

    Args:
        pairs: Whether the first and the second variant solved, one pair per (member, seed).

    Returns:
        The five cells joined by `` | `` (no outer bars); *p* is :func:`sign_test` of the discordant pairs.
    """
    only_a = sum(1 for u, v in pairs if u and not v)
    only_b = sum(1 for u, v in pairs if v and not u)
    both = sum(1 for u, v in pairs if u and v)
    neither = len(pairs) - only_a - only_b - both
    return f"{only_a} | {only_b} | {both} | {neither} | {sign_test(only_a, only_b):.3f}"


def paired_lines(n: int, solved: dict[tuple[str, str, int], bool], choices: list[str], seeds: list[int]) -> list[str]:
    """The summary: solved counts with Wilson 95 % intervals and the paired comparison of the first two choices.

    Args:
        n: Chain length (for the labels).
        solved: Whether each run solved, by (member label, rate_joints, seed).
        choices: The rate_joints choices run, in order.
        seeds: The planner seeds run.

    Returns:
        Markdown lines.
    """
    labels = sorted({k[0] for k in solved}, key=lambda x: (x == "uniform", x))
    groups = {
        "members": [x for x in labels if x != "uniform"],
        "uniform arm": [x for x in labels if x == "uniform"],
        "all": labels,
    }
    lines = [
        f"Solved runs at N = {n} (seeds {', '.join(map(str, seeds))}), with Wilson's 95 % interval:",
        "",
        "| group | " + " | ".join(f"rate_joints = {c}" for c in choices) + " |",
        "|---|" + "---|" * len(choices),
    ]
    for name, group in groups.items():
        if not group:
            continue
        cells = []
        for c in choices:
            k = sum(solved[(x, c, s)] for x in group for s in seeds)
            cells.append(f"{k} of {len(group) * len(seeds)}, {format_rate(k, len(group) * len(seeds))}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    if len(choices) < 2:
        return lines
    a, b = choices[0], choices[1]
    lines += [
        "",
        f"Paired by (member, seed): runs solved by `{a}` only, by `{b}` only, by both and by neither; *p*: the exact "
        "two-sided sign (McNemar) test of the discordant pairs.",
        "",
        f"| group | {a} only | {b} only | both | neither | p |",
        "|---|---|---|---|---|---|",
    ]
    for name, group in groups.items():
        if not group:
            continue
        pairs = [(solved[(x, a, s)], solved[(x, b, s)]) for x in group for s in seeds]
        lines.append(f"| {name} | {paired_cells(pairs)} |")
    return lines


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
    command = f"--n {n}" + changed_options(parser, args, "members", "seeds", "rate_joints", "calls")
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
    solved: dict[tuple[str, str, int], bool] = {}
    for member in (*args.members, None):
        label = "uniform" if member is None else str(member)
        drawn = "-" if member is None else f"{family_arm(n, member).torque_ratio:.2f}"
        for which in args.rate_joints:
            for seed in args.seeds:
                r = run(n, member, which, seed, args.calls)
                solved[(label, which, seed)] = r["solved"]
                row = (
                    f"| {label} | {drawn} | {which} | {seed} | {'yes' if r['solved'] else 'no'} | {r['states']} | "
                    f"{r['best']:.3f} | {r['stops']} | {r['base stops']} | {r['saturated']:.2f} |"
                )
                print(row, flush=True)
                lines.append(row)
    lines += ["", *paired_lines(n, solved, args.rate_joints, args.seeds), ""]
    write_report(args.out, "PASSIVE_RATE.md", lines)
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
