"""Where a bound's forward speed goes: the body's forward velocity and the ground forces per contact phase.

A chain of bounds from the bounding problem's standing start, each bound's parameters the first
valid draw of a seeded uniform sequence over the primitive box (development seed 35, the flat
board unless ``--terrain``), simulated with the chaining primitive (``settle = false``) and with
the hop-and-settle one (``settle = true``) from the same draws. For every bound and each of its
contact phases (double stance, flight, front or back stance): how long it lasts, the body's
forward velocity ``x'`` when it begins and ends, and the mean ground force of each foot in
stance; for every touchdown, the landing foot's velocity one integration step before it. Then
how often a bound from a boundary state is valid, for boundary states whose body moves forward
slower and faster than ``--fast`` (the ends of valid bounds from the standing start), with why
the others fail. With ``--walk K`` the boundary states are instead the ends of valid bounds along
random walks of up to K chaining bounds from the start, those more than 0.3 m from it (on the
obstacles of the steps, the gaps, the slope), ``--per-group`` per group spread along the order they
were found. Written to ``PHASES.md`` in the output folder (``PHASES_<terrain>.md`` off the flat board):

    python benchmarks/bounding_chain_phases.py --out benchmarks/results/bounding_chain_dev
    for T in steps gaps slope; do
      python benchmarks/bounding_chain_phases.py --terrain $T --walk 6 --starts 20 --per-group 12 \
        --out benchmarks/results/bounding_chain_dev_terrains
    done
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

from ompl_taskspace.problems import make_problem


def chain_rows(terrain: str, settle: bool, bounds: int, seed: int, tries: int = 20) -> list[str]:
    """Table rows, one per contact phase of each bound of the chain."""
    problem = make_problem("bounding", {"terrain": terrain, "settle": "true" if settle else "false"})
    dyn = problem.dynamics
    rng = np.random.default_rng(seed)
    x = problem.start.copy()
    rows = []
    for k in range(bounds):
        for _ in range(tries):
            u = rng.uniform(dyn.control_low, dyn.control_high)
            res = dyn.simulate(x, u, record=True)
            if res.ok:
                break
        else:
            rows.append(f"| {settle} | {k} | no valid bound in {tries} draws | | | | |")
            break
        i = 0
        for mode, group in itertools.groupby(res.modes):
            n = len(list(group))
            a, b = res.states[i], res.states[i + n - 1]
            forces = {}
            for leg in ("back", "front"):
                f = [res.forces[j][leg] for j in range(i, i + n) if leg in res.forces[j]]
                if f:
                    fx, fz = np.mean(np.array(f), axis=0)
                    forces[leg] = f"{leg} ({fx:+.1f}, {fz:+.1f})"
            rows.append(
                f"| {settle} | {k} | {', '.join(f'{v:.2f}' for v in u)} | {mode} | {res.times[i + n - 1] - res.times[i]:.3f} "
                f"| {a[7]:+.2f} -> {b[7]:+.2f} | {'; '.join(forces.values()) or '-'} |"
            )
            i += n
        for t, kind, leg in res.events:
            if kind == "touchdown":
                j = max(i for i, tj in enumerate(res.times) if tj < t - 1e-12)  # the last sample before it
                dyn.contact.update_kinematics(res.states[j][:7], res.states[j][7:])
                fv = dyn.contact.foot_velocity(leg)
                rows.append(
                    f"| {settle} | {k} | {leg} touchdown at {t:.3f} s, foot velocity ({fv[0]:+.2f}, {fv[1]:+.2f}) m/s | | | | |"
                )
        rows.append(
            f"| {settle} | {k} | bound: {res.x[0] - x[0]:+.3f} m in {res.duration:.3f} s, "
            f"ends x' = {res.x[7]:+.2f} m/s, z' = {res.x[8]:+.2f} m/s | | | | |"
        )
        x = res.x
    return rows


def walk_ends(dyn, start: np.ndarray, rng: np.random.Generator, walks: int, length: int, tries: int = 20) -> list:
    """The ends of valid chaining bounds along ``walks`` random walks of up to ``length`` bounds from ``start``.

    Each walk chains bounds whose parameters are the first valid one of ``tries`` uniform draws, so
    the walk's boundary states spread along the course (over steps, gaps, slopes) instead of
    staying within one bound of the start.
    """
    ends = []
    for _ in range(walks):
        x = start
        for _ in range(length):
            for _ in range(tries):
                res = dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high))
                if res.ok:
                    break
            else:
                break
            ends.append(res)
            x = res.x
    return ends


def survival_rows(
    terrain: str, fast: float, starts: int, draws: int, seed: int, walk: int = 1, per_group: int = 8
) -> list[str]:
    """Valid share of bounds from slow and fast boundary states (chaining primitive), and the failures.

    ``walk`` = 1: the boundary states are the ends of ``starts`` random bounds from the standing
    start (valid or not); ``walk`` > 1: the ends of :func:`walk_ends` (``starts`` walks of up to
    ``walk`` bounds), of which those beyond the terrain's first 0.3 m are kept, ``per_group`` per
    group drawn evenly along the order they were found.
    """
    from collections import Counter

    problem = make_problem("bounding", {"terrain": terrain})
    dyn = problem.dynamics
    rng = np.random.default_rng(seed)
    if walk <= 1:
        ends = [dyn.simulate(problem.start, rng.uniform(dyn.control_low, dyn.control_high)) for _ in range(starts)]
    else:
        ends = [r for r in walk_ends(dyn, problem.start, rng, starts, walk) if r.x[0] - problem.start[0] > 0.3]
    groups = {
        f"x' <= {fast:g} m/s": [r.x for r in ends if r.ok and r.x[7] <= fast],
        f"x' > {fast:g} m/s": [r.x for r in ends if r.ok and r.x[7] > fast],
    }
    rows = []
    for name, xs in groups.items():
        if walk <= 1:
            xs = xs[:per_group]
        else:
            xs = [xs[i] for i in np.linspace(0, len(xs) - 1, min(per_group, len(xs))).round().astype(int)] if xs else []
        results = [dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high)) for x in xs for _ in range(draws)]
        valid = sum(r.ok for r in results)
        why = Counter(r.status for r in results if not r.ok)
        rows.append(
            f"| {name} | {len(xs)} | {len(results)} | {valid} ({100 * valid / max(len(results), 1):.0f} %) "
            f"| {', '.join(f'{k} {n}' for k, n in why.most_common()) or '-'} |"
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--bounds", type=int, default=4, help="bounds in the chain")
    parser.add_argument("--seed", type=int, default=35, help="seed of the parameter draws (development)")
    parser.add_argument("--fast", type=float, default=0.3, help="forward speed splitting the boundary states [m/s]")
    parser.add_argument(
        "--walk", type=int, default=1, help="boundary states from random walks of up to this many bounds (1: one bound)"
    )
    parser.add_argument("--starts", type=int, default=60, help="bounds (or walks) from the standing start")
    parser.add_argument("--per-group", type=int, default=8, help="boundary states per speed group")
    parser.add_argument("--out", type=Path, required=True, help="folder for PHASES.md (PHASES_<terrain>.md off flat)")
    args = parser.parse_args(argv)
    extra = "" if args.walk <= 1 else f" --walk {args.walk} --starts {args.starts} --per-group {args.per_group}"
    origin = (
        "the ends of valid chaining bounds from the standing start"
        if args.walk <= 1
        else f"the ends of valid chaining bounds along {args.starts} random walks of up to {args.walk} bounds from"
        " the standing start, more than 0.3 m from it, spread along the order found"
    )
    name = "PHASES.md" if args.terrain == "flat" else f"PHASES_{args.terrain}.md"
    lines = [
        "# Forward speed and ground forces per contact phase of a chain of bounds",
        "",
        f"Made by `python benchmarks/bounding_chain_phases.py --terrain {args.terrain} --bounds {args.bounds} "
        f"--seed {args.seed} --fast {args.fast:g}{extra} --out {args.out.as_posix()}`.",
        "Each bound's parameters u = (push speed [m/s], launch angle [rad], touchdown angle [rad]) are the first",
        "valid draw of the seeded sequence; forces: the mean ground force on the robot (f_x, f_z) [N] of",
        "each foot in stance during the phase (impulses at touchdown samples included).",
        "",
        "| settle | bound | u | phase | duration [s] | x' [m/s] | ground forces [N] |",
        "|---|---|---|---|---|---|---|",
    ]
    for settle in (False, True):
        lines += chain_rows(args.terrain, settle, args.bounds, args.seed)
    lines += [
        "",
        f"Bounds from boundary states ({origin}, at most {args.per_group}",
        "per group), 6 random parameter draws each, chaining primitive:",
        "",
        "| boundary states | states | bounds | valid | invalid: why |",
        "|---|---|---|---|---|",
        *survival_rows(args.terrain, args.fast, args.starts, 6, args.seed, args.walk, args.per_group),
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / name).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
