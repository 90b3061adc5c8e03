"""E3 on development members: TSRRT+PFL's swing bounded by its energy instead of its rate (issue 34, round 6).

``tsrrt_pfl``'s rate bound (``max_state_rate = 12`` in the E3 configs) holds the passive base by default
(``rate_joints = unsteered``), and the base's rate is the swing itself: on development members with torque to
spare it ends the swing at the bottom; without it (``held``) those runs leave the bottom but do not solve more
(docs/experiments.md E3, rounds 4 and 4b). This script plans DEVELOPMENT members of ``passive-arm-family`` (and,
with ``--uniform``, the uniform ``passive-arm`` of the same N at its 3 N m) with the problem and TSRRT+PFL
settings of ``pfl_family_dev_n<N>.cfg``, once per variant and seed, each run limited by a count of
termination-condition calls (not a clock: the figures depend on the seed alone):

* ``unsteered``: the 12 rad/s bound on the held joints and the passive base (the default);
* ``held``: on the held joints alone;
* ``energy``: on the held joints, and the swing bounded by its energy, ``energy_margin = M`` (``--margin``):
  an extension ends before a state whose mechanical energy (Pinocchio's kinetic plus potential) exceeds the
  upright's by more than ``M`` times the energy of the swing-up (upright at rest minus hanging at rest).

Each run's counters: solved, tree states, the best goal distance; *where extensions ended* (at the rate bound,
the energy bound, an invalid state, a controller refusal, the step budget, or within the arrival tolerance of
their sample); the tree's energy ``e = (E - E_start) / (E_upright - E_start)`` (0 hanging at rest, 1 upright at
rest): its median, 90th percentile and largest value, and the share of tree states above ``1 + M``; the best
node's ``e``, its base angle from the upright, its hip angle, its largest held-joint angle and its largest joint
rate. Runs are appended to ``runs.jsonl`` in the output folder as they finish (``--resume`` skips the runs it
holds); the report ends with the solved counts per variant with Wilson's 95 % interval and the runs paired by
member and seed against ``energy`` (solved by one variant only, by both, by neither; the exact sign test).

With ``--counter-seeds`` the variants other than ``energy`` are planned at those seeds alone (for their
counters), and their outcomes at the other seeds are read from the reports of
``pfl_family_passive_rate.py`` given with ``--earlier`` (the same problem, settings, seeds and call budget:
the same seed grows the same tree, which the script checks on every run it has from both).

    python benchmarks/pfl_family_energy.py --n 5 --uniform --seeds 5 6 7 8 9 10 --counter-seeds 5 \\
        --earlier benchmarks/results/pfl_family_passive_rate/n5/PASSIVE_RATE.md \\
        benchmarks/results/pfl_family_passive_rate/n5_seeds7-10/PASSIVE_RATE.md \\
        --out benchmarks/results/pfl_family_energy/n5
    python benchmarks/pfl_family_energy.py --n 10 --uniform --seeds 5 --counter-seeds 5 \\
        --earlier benchmarks/results/pfl_family_passive_rate/n10/PASSIVE_RATE.md \\
        --out benchmarks/results/pfl_family_energy/n10
    python benchmarks/pfl_family_energy.py --n 5 --seeds 5 6 7 8 9 10 --margin 0.5 --counter-seeds \\
        --earlier benchmarks/results/pfl_family_passive_rate/n5/PASSIVE_RATE.md \\
        benchmarks/results/pfl_family_passive_rate/n5_seeds7-10/PASSIVE_RATE.md \\
        --out benchmarks/results/pfl_family_energy/n5_margin0.5
    python benchmarks/pfl_family_energy.py --n 10 --margin 0.5 --counter-seeds \\
        --earlier benchmarks/results/pfl_family_passive_rate/n10/PASSIVE_RATE.md \\
        --out benchmarks/results/pfl_family_energy/n10_margin0.5
    python benchmarks/pfl_family_energy.py --n 20 --members 0 1 2 --seeds 5 --counter-seeds \\
        --earlier benchmarks/results/pfl_family_passive_rate/n20/PASSIVE_RATE.md \\
        --out benchmarks/results/pfl_family_energy/n20
"""

from __future__ import annotations

import argparse
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from pfl_family_dev import (
    changed_options,
    development_member,
    journal_run,
    plan_member,
    plan_uniform,
    read_journal,
    write_report,
)
from pfl_family_passive_rate import paired_cells

from ompl_taskspace.benchmark.stats import format_rate
from ompl_taskspace.planners.ts_rrt import TSRRT
from ompl_taskspace.planners.ts_rrt_pfl import KinodynamicTSRRT
from ompl_taskspace.problems.passive_arm_family import family_arm

HERE = Path(__file__).resolve().parent
NS = (5, 10, 20)
MEMBERS = (0, 1, 2, 3, 4)
SEEDS = (5, 6)
RATE = 12.0
CALLS = 30000
MARGIN = 0.25
VARIANTS = ("unsteered", "held", "energy")
#: where an extension ended, in the report's column order
ENDS = ("goal", "rate bound", "energy bound", "validity", "refusal", "step budget", "arrived")


def variant_params(which: str, margin: float) -> dict[str, Any]:
    """The TSRRT+PFL parameters of a variant on top of the development config's."""
    if which == "unsteered":
        return {"max_state_rate": RATE, "rate_joints": "unsteered"}
    if which == "held":
        return {"max_state_rate": RATE, "rate_joints": "held"}
    if which == "energy":
        return {"max_state_rate": RATE, "rate_joints": "held", "energy_margin": margin}
    raise ValueError(f"unknown variant {which!r}: one of {', '.join(VARIANTS)}")


class _Ends:
    """Counts where each extension ended (wraps ``TSRRT._extend`` and ``KinodynamicTSRRT._state_ok``)."""

    def __init__(self) -> None:
        self.ends = dict.fromkeys(ENDS, 0)
        self.invalid = 0
        self._extend = TSRRT._extend
        self._state_ok = KinodynamicTSRRT._state_ok

    def __enter__(self) -> _Ends:
        counter, extend, state_ok = self, self._extend, self._state_ok

        def checked(planner: KinodynamicTSRRT, x: Any) -> bool:
            before = planner.stats["rate-bound stops"] + planner.stats["energy-bound stops"]
            ok = state_ok(planner, x)
            if not ok and planner.stats["rate-bound stops"] + planner.stats["energy-bound stops"] == before:
                counter.invalid += 1
            return ok

        def extended(planner: KinodynamicTSRRT, i_near: int, y_rand: Any, ptc: Any) -> int:
            s = planner.stats
            before = (s["rate-bound stops"], s["energy-bound stops"], counter.invalid, s["controller refusals"])
            size = planner.tree_size
            out = extend(planner, i_near, y_rand, ptc)
            after = (s["rate-bound stops"], s["energy-bound stops"], counter.invalid, s["controller refusals"])
            if out >= 0:
                end = "goal"
            elif after[0] > before[0]:
                end = "rate bound"
            elif after[1] > before[1]:
                end = "energy bound"
            elif after[2] > before[2]:
                end = "validity"
            elif after[3] > before[3]:
                end = "refusal"
            elif planner.tree_size - size >= planner.options.max_extension_steps:
                end = "step budget"
            else:
                end = "arrived"
            counter.ends[end] += 1
            return out

        KinodynamicTSRRT._state_ok = checked  # type: ignore[method-assign]
        TSRRT._extend = extended  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        KinodynamicTSRRT._state_ok = self._state_ok  # type: ignore[method-assign]
        TSRRT._extend = self._extend  # type: ignore[method-assign]


def run(n: int, member: int | None, which: str, seed: int, calls: int, margin: float) -> dict[str, Any]:
    """One run of TSRRT+PFL on ``member`` (None: the uniform arm) with variant ``which``; its counters."""
    params = {"seed": seed, **variant_params(which, margin)}
    with _Ends() as ends:
        if member is None:
            problem, setup, planner = plan_uniform(n, calls, params)
        else:
            problem, setup, planner = plan_member(n, member, calls, params)
    energy = planner.controller.pfl.model.energy
    upright = np.asarray(problem.goal.center, dtype=float)
    e_goal, e_start = sum(energy(upright)), sum(energy(np.asarray(problem.start, dtype=float)))
    X = planner.X.view
    e = (np.array([sum(energy(x)) for x in X]) - e_start) / (e_goal - e_start)
    best = int(np.argmin(planner.goal_dist.view))
    xb = X[best]
    solved = bool(setup.haveExactSolutionPath())
    # the largest energy along the plan (solved runs): what the swing-up that worked carried
    plan_e = max(float(e[i]) for i in _path_nodes(planner, best)) if solved else None
    held = [int(j) for j in planner.controller.pfl.tasks[0].space.indices]
    hip = int(problem.task_space.task.parts[1].indices[0])
    return {
        "solved": solved,
        "plan e max": plan_e,
        "states": int(planner.tree_size),
        "best": float(planner.goal_dist.view[best]),
        "ends": ends.ends,
        "rate stops": int(planner.progress()["rate-bound stops"]),
        "energy stops": int(planner.progress()["energy-bound stops"]),
        "e median": float(np.median(e)),
        "e p90": float(np.quantile(e, 0.9)),
        "e max": float(np.max(e)),
        "above": float(np.mean(e > 1.0 + margin)),
        "best e": float(e[best]),
        "best base": float(abs(math.remainder(float(xb[0]) - math.pi, 2 * math.pi))),
        "best held": float(np.max(np.abs(np.remainder(xb[held] + math.pi, 2 * math.pi) - math.pi))),
        "best hip": float(abs(math.remainder(float(xb[hip]), 2 * math.pi))),
        "best rate": float(np.max(np.abs(xb[n:]))),
    }


def _path_nodes(planner: Any, node: int) -> list[int]:
    """The tree nodes from the root to ``node``."""
    parent = planner.tree.parent.view
    out = [node]
    while parent[out[-1]] >= 0:
        out.append(int(parent[out[-1]]))
    return out[::-1]


def _plan_e(run: dict[str, Any]) -> str:
    if "plan e max" not in run:
        return "n/r"  # a journal row written before the column existed
    value = run["plan e max"]
    return "-" if value is None else f"{value:.2f}"


def _key(label: str, which: str, seed: int) -> str:
    return f"{label}/{which}/{seed}"


def earlier_outcomes(paths: list[Path]) -> dict[str, dict[str, Any]]:
    """``{label/variant/seed: {"solved", "states", "best"}}`` from reports of ``pfl_family_passive_rate.py``.

    Reads the rows of their run table (``| member | drawn ratio | rate_joints | seed | solved | tree states |
    best goal distance | ...``).

    Raises:
        SystemExit: A file that cannot be read or holds no run row (one line, exit code 2).
    """
    out: dict[str, dict[str, Any]] = {}
    for path in paths:
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise SystemExit(f"error: cannot read {path} ({exc.strerror or exc})") from None
        rows = 0
        for line in text.splitlines():
            cells = [c.strip() for c in line.split("|")[1:-1]]
            if len(cells) < 7 or cells[2] not in VARIANTS or not cells[3].isdigit():
                continue
            out[_key(cells[0], cells[2], int(cells[3]))] = {
                "solved": cells[4] == "yes",
                "states": int(cells[5]),
                "best": float(cells[6]),
            }
            rows += 1
        if rows == 0:
            raise SystemExit(f"error: {path} holds no run row of pfl_family_passive_rate.py")
    return out


def summary_lines(
    n: int, runs: dict[str, dict[str, Any]], labels: list[str], variants: list[str], seeds: list[int]
) -> list[str]:
    """Solved counts with Wilson 95 % intervals, and each variant paired with ``energy`` by (member, seed).

    Args:
        n: Chain length (for the labels).
        runs: The runs by ``label/variant/seed``.
        labels: The member labels (``"uniform"``: the uniform arm).
        variants: The variants run, in order.
        seeds: The planner seeds.

    Returns:
        Markdown lines.
    """
    groups = {"members": [x for x in labels if x != "uniform"], "uniform arm": [x for x in labels if x == "uniform"]}
    groups = {k: v for k, v in groups.items() if v}

    def solved(label: str, which: str, seed: int) -> bool:
        return bool(runs[_key(label, which, seed)]["solved"])

    lines = [
        f"Solved runs at N = {n} (seeds {', '.join(map(str, seeds))}), with Wilson's 95 % interval:",
        "",
        "| group | " + " | ".join(variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for name, group in groups.items():
        cells = []
        for c in variants:
            k = sum(solved(x, c, s) for x in group for s in seeds)
            cells.append(f"{k} of {len(group) * len(seeds)}, {format_rate(k, len(group) * len(seeds))}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    others = [c for c in variants if c != "energy"]
    if "energy" not in variants or not others:
        return lines
    lines += [
        "",
        "Paired by (member, seed) with `energy`: runs solved by `energy` only, by the other variant only, by both "
        "and by neither; *p*: the exact two-sided sign (McNemar) test of the discordant pairs.",
        "",
        "| group | against | energy only | other only | both | neither | p |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, group in groups.items():
        for other in others:
            pairs = [(solved(x, "energy", s), solved(x, other, s)) for x in group for s in seeds]
            lines.append(f"| {name} | {other} | {paired_cells(pairs)} |")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results" / "pfl_family_energy")
    parser.add_argument("--calls", type=int, default=CALLS, help="termination-condition calls per run")
    parser.add_argument("--n", type=int, default=10, choices=NS, help="chain length (5, 10, 20)")
    parser.add_argument("--members", type=development_member, nargs="*", default=list(MEMBERS))
    parser.add_argument("--uniform", action="store_true", help="also the uniform passive-arm (3 N m)")
    parser.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS), help="planner seeds (development)")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--margin", type=float, default=MARGIN, help="energy_margin of the energy variant")
    parser.add_argument("--resume", action="store_true", help="skip the runs the output folder's runs.jsonl holds")
    parser.add_argument(
        "--counter-seeds", type=int, nargs="*", default=None, help="plan the variants but energy at these seeds alone"
    )
    parser.add_argument(
        "--earlier", type=Path, nargs="*", default=[], help="PASSIVE_RATE.md reports: the other variants' outcomes"
    )
    args = parser.parse_args()
    n = args.n
    command = f"--n {n}" + changed_options(parser, args, "members", "uniform", "seeds", "variants", "margin", "calls")
    if args.counter_seeds is not None:
        command += " --counter-seeds" + "".join(f" {seed}" for seed in args.counter_seeds)
    if args.earlier:
        command += " --earlier " + " ".join(
            str(p.relative_to(HERE.parent)) if p.is_absolute() else str(p) for p in args.earlier
        )
    earlier = earlier_outcomes(args.earlier)
    setting = {"n": n, "calls": args.calls, "margin": args.margin}
    journal = args.out / "runs.jsonl"
    runs = read_journal(journal, setting, args.resume)
    args.out.mkdir(parents=True, exist_ok=True)
    members: list[int | None] = [*args.members, *([None] if args.uniform else [])]
    labels = ["uniform" if m is None else str(m) for m in members]
    for seed in args.seeds:  # seed by seed: a run cut short leaves whole (member, seed) pairs
        for member, label in zip(members, labels, strict=True):
            for which in args.variants:
                key = _key(label, which, seed)
                counted = args.counter_seeds is None or seed in args.counter_seeds or which == "energy"
                if key in runs or not counted:
                    continue
                runs[key] = run(n, member, which, seed, args.calls, args.margin)
                journal_run(journal, key, setting, runs[key])
    mismatches = [
        k
        for k, r in runs.items()
        if k in earlier and (r["solved"], r["states"]) != tuple(earlier[k][f] for f in ("solved", "states"))
    ]
    if mismatches:
        raise SystemExit(
            f"error: the earlier reports disagree with this script's runs {mismatches}: not the same trees"
        )
    outcomes = {**{k: v for k, v in earlier.items() if k.split("/")[2].isdigit()}, **runs}
    m = args.margin
    lines = [
        f"# E3 development members, N = {n}: TSRRT+PFL's swing bounded by its rate or by its energy",
        "",
        f"Generated by `python benchmarks/pfl_family_energy.py {command}` on {datetime.now(UTC):%Y-%m-%d} "
        "(never edit by hand).",
        "",
        "DEVELOPMENT members of `passive-arm-family`"
        + (" and the uniform `passive-arm` (member *uniform*, its 3 N m)" if args.uniform else "")
        + f", the problem and TSRRT+PFL settings of `pfl_family_dev_n{n}.cfg`, `max_state_rate = {RATE:g}`, seeds "
        f"{', '.join(map(str, args.seeds))}, {args.calls} termination-condition calls per run. Variants: "
        "*unsteered* (the rate bound on the held joints and the passive base, the default), *held* (on the held "
        f"joints alone), *energy* (on the held joints, and `energy_margin = {m:g}`). *e*: a state's mechanical "
        "energy as a fraction of the swing-up's, (E - E_start) / (E_upright - E_start): 0 hanging at rest, 1 "
        f"upright at rest; *above*: share of tree states with e > {1 + m:g}; *plan e max*: the largest e along the plan "
        "(solved runs; n/r: not recorded, the run was planned before the column existed). *Ends*: where the extensions ended: "
        "goal / rate bound / energy bound / invalid state / controller refusal / step budget / within the arrival "
        "tolerance of the sample. *Best node*: the tree node nearest the goal: its e, its base angle from the "
        "upright [rad], its hip angle [rad], its largest held-joint angle [rad], its largest joint rate [rad/s].",
        "",
        "| member | drawn ratio | variant | seed | solved | tree states | best goal distance | ends "
        "| e median / p90 / max | above | plan e max | best node: e, base, hip, held, rate |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for member, label in zip(members, labels, strict=True):
        drawn = "-" if member is None else f"{family_arm(n, member).torque_ratio:.2f}"
        for which in args.variants:
            for seed in args.seeds:
                r = runs.get(_key(label, which, seed))
                if r is None:
                    continue
                ends = " / ".join(str(r["ends"][k]) for k in ENDS)
                lines.append(
                    f"| {label} | {drawn} | {which} | {seed} | {'yes' if r['solved'] else 'no'} | {r['states']} | "
                    f"{r['best']:.3f} | {ends} | {r['e median']:.2f} / {r['e p90']:.2f} / {r['e max']:.2f} | "
                    f"{r['above']:.2f} | {_plan_e(r)} | {r['best e']:.2f}, {r['best base']:.2f}, {r['best hip']:.2f}, {r['best held']:.2f}, "
                    f"{r['best rate']:.1f} |"
                )
    if earlier:
        where = (
            "every seed"
            if args.counter_seeds is None
            else ("no seed" if not args.counter_seeds else "seeds " + ", ".join(map(str, args.counter_seeds)))
        )
        lines += [
            "",
            f"The variants but energy were planned here at {where}; at the other seeds their outcomes are those of "
            f"the earlier reports {', '.join(f'`{p.parent.name}/{p.name}`' for p in args.earlier)} (same problem, "
            "settings, seeds and calls); "
            + (
                f"the {both} runs planned both here and there agree in solved and tree states."
                if (both := len([k for k in runs if k in earlier]))
                else "no run was planned both here and there."
            ),
        ]
    lines += ["", *summary_lines(n, outcomes, labels, args.variants, args.seeds), ""]
    write_report(args.out, "ENERGY.md", lines)
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
