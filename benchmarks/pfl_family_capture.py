"""E3 on development members: TSRRT+PFL's step from near the goal into it, the goal capture rollouts (issue 34, round 7).

The runs TSRRT+PFL leaves unsolved on development members of ``passive-arm-family`` end near the upright's
energy, their best nodes off the goal in the coordinates the COM-angle steering does not steer: the passive
base, the hip, the rates of the light joints (docs/experiments.md E3, round 6). ``capture_time`` (off by
default) makes the step into the goal from the problem's own propagator: after each extension, its node within
``capture_radius`` goal radii of the goal with the least LQR cost starts a rollout of the finite-horizon LQR
that minimises the goal distance ``capture_time`` ahead (``planners/ts_rrt_pfl.py``, "Goal capture rollouts").

This script plans DEVELOPMENT members (and, with ``--uniform``, the uniform ``passive-arm`` of the same N at its
3 N m) with the problem and TSRRT+PFL settings of ``pfl_family_dev_n<N>.cfg`` (``max_state_rate = 12``), once per
variant and seed, each run limited by a count of termination-condition calls (not a clock: the figures depend on
the seed alone; a rollout's steps call it as an extension's do):

* ``unsteered``: the defaults before round 7 (the rate bound on the held joints and the passive base, no capture);
* ``held``: the rate bound on the held joints alone;
* ``capture``: the default with ``capture_time = T`` (``--capture-time``);
* ``capture-held``: ``held`` with it (``tsrrt_pfl``'s defaults since round 7);
* ``capture-wide``: ``capture-held`` with ``capture_radius = R`` (``--wide-radius``; the default's is 2 goal radii):
  rollouts may start from nodes farther from the goal (round 8: at N = 20 some trees end just outside 2 radii
  with nodes from which the rollouts reach the goal);
* ``capture-rate``: ``capture-held`` with ``capture_rate_weight = c`` (``--rate-weight``): the rollouts' LQR also pays
  for the rates the planner bounds on the way (round 10: at N = 20 most rollouts ended at the rate bound);
* ``capture-chain``: ``capture-rate`` with ``capture_segments = k`` (``--segments``): a rollout that reached its
  horizon nearer the goal runs the law again from there, up to ``k`` horizons (round 10: the base far off the
  upright at low rates, which one 0.1 s horizon does not bring in).

Each run's counters: solved, tree states, the best goal distance and where its best node misses the goal (the
passive base's angle from the upright, the hip's angle, the largest held-joint angle [rad], the largest joint
rate [rad/s], and the share of the squared goal distance in the rates), the tree states within twice the goal
radius, the extensions that started within it and how many of them came nearer the goal than where they started,
the capture rollouts (rollouts, propagation steps, states kept, rollouts that ended in the goal), and the solve's
CPU time [s] (the process's, in this one process; a machine shared with other jobs makes it noisy). Runs are
appended to ``runs.jsonl`` in the output folder as they finish (``--resume`` skips the runs it holds). With
``--earlier`` the outcomes of ``unsteered`` and ``held`` at runs not planned here are read from reports of
``pfl_family_passive_rate.py`` (same problem, settings, seeds and calls: the same seed grows the same tree,
which the script checks on every run it has from both). The report ends with the solved counts per variant with
Wilson's 95 % interval and the capture variants paired run by run (member and seed) with the others: solved by
one only, by both, by neither, and the exact two-sided sign test of the discordant pairs.

The reports in ``benchmarks/results/pfl_family_capture/`` (each planned by its command without ``--report-only``,
in parts with ``--resume``; ``R`` = ``benchmarks/results/pfl_family_passive_rate``,
``O`` = ``benchmarks/results/pfl_family_capture``)::

    python benchmarks/pfl_family_capture.py --n 5 --seeds 5 6 --variants unsteered held capture capture-held \
        --report-only --earlier R/n5/PASSIVE_RATE.md --out O/n5
    python benchmarks/pfl_family_capture.py --n 5 --seeds 7 8 9 10 --variants unsteered held capture-held \
        --verify 0 --report-only --earlier R/n5_seeds7-10/PASSIVE_RATE.md --out O/n5_seeds7-10_held
    python benchmarks/pfl_family_capture.py --n 5 --seeds 7 8 9 10 --variants unsteered held capture \
        --verify 0 --report-only --earlier R/n5_seeds7-10/PASSIVE_RATE.md --out O/n5_seeds7-10
    python benchmarks/pfl_family_capture.py --n 10 --seeds 5 6 --variants unsteered held capture \
        --report-only --earlier R/n10/PASSIVE_RATE.md --out O/n10
    python benchmarks/pfl_family_capture.py --n 10 --seeds 5 6 --variants unsteered held capture-held \
        --verify 0 --report-only --earlier R/n10/PASSIVE_RATE.md --out O/n10_held
    python benchmarks/pfl_family_capture.py --n 10 --seeds 7 8 9 10 --variants unsteered held capture-held \
        --verify 0 --report-only --earlier R/n10_seeds7-10/PASSIVE_RATE.md --out O/n10_seeds7-10_held
    python benchmarks/pfl_family_capture.py --n 20 --members 0 1 2 --seeds 5 --variants unsteered held capture-held \
        --verify 0 --earlier R/n20/PASSIVE_RATE.md --out O/n20

Round 8 (the new defaults at N = 2 and 20, and ``capture-wide``; ``--resume`` on a folder into which the journal
named in brackets was copied, so that only the new variant is planned and the pairs are of the same trees)::

    python benchmarks/pfl_family_capture.py --n 2 --variants held capture-held --out O/n2
    python benchmarks/pfl_family_capture.py --n 20 --variants capture-held --out O/n20_r8
    python benchmarks/pfl_family_capture.py --n 2 --variants held capture-held capture-wide --resume \
        --out O/n2_wide                                                                   # [O/n2]
    python benchmarks/pfl_family_capture.py --n 20 --variants capture-held capture-wide --resume \
        --out O/n20_r8_wide                                                               # [O/n20_r8]
    python benchmarks/pfl_family_capture.py --n 5 --variants capture-held capture-wide --resume \
        --out O/n5_wide                                                   # [O/n5, its capture-held runs]
    python benchmarks/pfl_family_capture.py --n 10 --variants capture-held capture-wide --resume \
        --out O/n10_wide                                                  # [O/n10_held]
    python benchmarks/pfl_family_capture.py --n 5 --seeds 7 8 9 10 --variants capture-held capture-wide --resume \
        --out O/n5_seeds7-10_wide                                         # [O/n5_seeds7-10_held]
    python benchmarks/pfl_family_capture.py --n 10 --seeds 7 8 9 10 --variants capture-held capture-wide --resume \
        --out O/n10_seeds7-10_wide                                        # [O/n10_seeds7-10_held]
    python benchmarks/pfl_family_capture.py --n 20 --seeds 7 --variants capture-held capture-wide \
        --out O/n20_seed7_wide
    python benchmarks/pfl_family_capture.py --n 20 --variants capture-held capture-wide --report-only \
        --out O/n20_r8_wide                                               # (its report, after the run above)

Round 10 (``capture-rate``, the rollouts' running cost on the bounded rates, ``--rate-weight 1``; ``--resume`` on a
copy of the journal in brackets, so that only ``capture-rate`` is planned)::

    python benchmarks/pfl_family_capture.py --n 20 --members 0 4 --variants capture-held capture-rate --resume \
        --out O/n20_r8_rate                                                              # [O/n20_r8]
    python benchmarks/pfl_family_capture.py --n 20 --members 1 2 3 --seeds 5 6 --variants capture-held \
        capture-rate --calls 150000 --verify 0 --resume --out O/n20_150k_rate            # [O/n20_150k]
    python benchmarks/pfl_family_capture.py --n 20 --seeds 7 --variants capture-held capture-rate --calls 150000 \
        --out O/n20_seed7_150k_rate
    python benchmarks/pfl_family_capture.py --n 10 --variants capture-held capture-rate --resume \
        --out O/n10_rate                                                                 # [O/n10_wide]
    python benchmarks/pfl_family_capture.py --n 10 --seeds 7 8 9 10 --variants capture-held capture-rate --resume \
        --out O/n10_seeds7-10_rate                                          # [O/n10_seeds7-10_wide]
    python benchmarks/pfl_family_capture.py --n 5 --variants capture-held capture-rate --resume \
        --out O/n5_rate                                                                  # [O/n5_wide]
    python benchmarks/pfl_family_capture.py --n 5 --seeds 7 8 9 10 --variants capture-held capture-rate --resume \
        --out O/n5_seeds7-10_rate                                           # [O/n5_seeds7-10_wide]
    python benchmarks/pfl_family_capture.py --n 2 --variants capture-held capture-rate --resume \
        --out O/n2_rate                                                                  # [O/n2_wide]
    python benchmarks/pfl_family_capture.py --n 20 --members 1 2 3 --seeds 5 6 --variants capture-rate \
        capture-chain --calls 150000 --verify 0 --resume --out O/n20_150k_chain          # [O/n20_150k_rate]
    python benchmarks/pfl_family_capture.py --n 20 --seeds 7 --variants capture-rate capture-chain --calls 150000 \
        --resume --out O/n20_seed7_150k_chain                                   # [O/n20_seed7_150k_rate]
"""

from __future__ import annotations

import argparse
import math
import time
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
from pfl_family_energy import earlier_outcomes
from pfl_family_passive_rate import paired_cells

from ompl_taskspace.benchmark.stats import format_rate
from ompl_taskspace.planners.ts_rrt import TSRRT
from ompl_taskspace.planners.ts_rrt_pfl import KinodynamicTSRRT
from ompl_taskspace.problems.passive_arm_family import family_arm

HERE = Path(__file__).resolve().parent
NS = (2, 5, 10, 20)
MEMBERS = (0, 1, 2, 3, 4)
SEEDS = (5, 6)
RATE = 12.0
CALLS = 30000
CAPTURE_TIME = 0.1
WIDE_RADIUS = 3.0
RATE_WEIGHT = 1.0
SEGMENTS = 4
VARIANTS = ("unsteered", "held", "capture", "capture-held", "capture-wide", "capture-rate", "capture-chain")
#: the variants whose outcomes earlier reports of pfl_family_passive_rate.py hold
EARLIER = ("unsteered", "held")


def variant_params(
    which: str,
    capture_time: float,
    wide_radius: float = WIDE_RADIUS,
    rate_weight: float = RATE_WEIGHT,
    segments: int = SEGMENTS,
) -> dict[str, Any]:
    """The TSRRT+PFL parameters of a variant on top of the development config's.

    Args:
        which: The variant (one of :data:`VARIANTS`).
        capture_time: ``capture_time`` of the capture variants [s].
        wide_radius: ``capture_radius`` of ``capture-wide`` [goal radii].
        rate_weight: ``capture_rate_weight`` of ``capture-rate`` and ``capture-chain``.
        segments: ``capture_segments`` of ``capture-chain``.
    """
    joints = {
        "unsteered": "unsteered",
        "held": "held",
        "capture": "unsteered",
        "capture-held": "held",
        "capture-wide": "held",
        "capture-rate": "held",
        "capture-chain": "held",
    }
    if which not in joints:
        raise ValueError(f"unknown variant {which!r}: one of {', '.join(VARIANTS)}")
    params: dict[str, Any] = {
        "max_state_rate": RATE,
        "rate_joints": joints[which],
        "capture_time": capture_time if which.startswith("capture") else 0.0,
    }
    if which == "capture-wide":
        params["capture_radius"] = wide_radius
    if which in ("capture-rate", "capture-chain"):
        params["capture_rate_weight"] = rate_weight
    if which == "capture-chain":
        params["capture_segments"] = segments
    return params


#: how a capture rollout ended (the order of the report's column)
ENDS = ("goal", "horizon", "left", "rate bound", "invalid", "budget")


class _Rollouts:
    """Records how every capture rollout ended and how many of its commands the control bounds cut (wraps
    ``KinodynamicTSRRT._capture_rollout``).

    A rollout ends in the goal, at its horizon, once its goal distance is above twice the capture radius (*left*),
    at a state the planner's rate bound stops (*rate bound*) or that is otherwise invalid (*invalid*), or when the
    termination condition ends it (*budget*). *Saturated*: commands whose linear law ``u_g - K_t dx`` left the
    control bounds before the clip.
    """

    def __init__(self) -> None:
        self.ends = dict.fromkeys(ENDS, 0)
        self.commands = 0
        self.saturated = 0
        self._rollout = KinodynamicTSRRT._capture_rollout

    def __enter__(self) -> _Rollouts:
        record, inner = self, self._rollout

        def rollout(planner: Any, law: Any, node: int, ptc: Any) -> int:
            steps: list[tuple[bool, bool]] = []  # per command: cut short, by the rate bound
            dists: list[float] = []
            propagate, dist = planner._propagate_while_valid, planner._dist

            def propagated(x: Any, u: Any, k: int) -> Any:
                stops = planner.stats["rate-bound stops"]
                out = propagate(x, u, k)
                raw = law.u_goal - law.gains[len(steps) % len(law.gains)] @ law.error(x)
                steps.append((out[1] < k, planner.stats["rate-bound stops"] > stops))
                record.commands += 1
                record.saturated += int(np.any((raw < law.low) | (raw > law.high)))
                return out

            def measured(x: Any, y: Any) -> float:
                dists.append(float(dist(x, y)))
                return dists[-1]

            planner._propagate_while_valid, planner._dist = propagated, measured
            try:
                out = inner(planner, law, node, ptc)
            finally:
                del planner._propagate_while_valid  # the class's method again
                planner._dist = dist
            threshold = planner._threshold
            if steps and steps[-1][0]:
                end = "rate bound" if steps[-1][1] else "invalid"
            elif dists and dists[-1] <= threshold:
                end = "goal"
            elif dists and dists[-1] > 2.0 * planner.capture_radius * threshold:
                end = "left"
            elif dists and len(dists) % len(law.gains) == 0:  # a horizon's end (with capture_segments: the last's)
                end = "horizon"
            else:
                end = "budget"
            record.ends[end] += 1
            return out

        KinodynamicTSRRT._capture_rollout = rollout  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        KinodynamicTSRRT._capture_rollout = self._rollout  # type: ignore[method-assign]


class _Extensions:
    """Records, for every extension, its start node's goal distance and the least goal distance of the nodes it
    added (inf: none) (wraps ``TSRRT._extend``, below the capture's own override)."""

    def __init__(self) -> None:
        self.record: list[tuple[float, float]] = []
        self._extend = TSRRT._extend

    def __enter__(self) -> _Extensions:
        record, extend = self.record, self._extend

        def extended(planner: Any, i_near: int, y_rand: Any, ptc: Any) -> int:
            d0 = float(planner.goal_dist[i_near])
            size = planner.tree_size
            out = extend(planner, i_near, y_rand, ptc)
            new = planner.goal_dist.view[size:]
            record.append((d0, float(new.min()) if new.size else math.inf))
            return out

        TSRRT._extend = extended  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        TSRRT._extend = self._extend  # type: ignore[method-assign]


def run(
    n: int,
    member: int | None,
    which: str,
    seed: int,
    calls: int,
    capture_time: float,
    wide_radius: float = WIDE_RADIUS,
    rate_weight: float = RATE_WEIGHT,
    segments: int = SEGMENTS,
) -> dict[str, Any]:
    """One run of TSRRT+PFL on ``member`` (None: the uniform arm) with variant ``which``; its counters."""
    params = {"seed": seed, **variant_params(which, capture_time, wide_radius, rate_weight, segments)}
    with _Extensions() as extensions, _Rollouts() as rollouts:
        t0 = time.process_time()
        if member is None:
            problem, setup, planner = plan_uniform(n, calls, params)
        else:
            problem, setup, planner = plan_member(n, member, calls, params)
        cpu = time.process_time() - t0
    goal = setup.goal
    radius = float(goal.radius)
    near = [(d0, d1) for d0, d1 in extensions.record if d0 <= 2 * radius]
    d = planner.goal_dist.view
    best = int(np.argmin(d))
    xb = planner.X.view[best]
    diff = goal.layout.difference(xb, goal.center) * goal.weights
    # the joints the shape task holds straight (none at N = 2: the hip is the only actuated joint)
    shape = [t for t in planner.controller.pfl.tasks if t.name == "shape"]
    held = [int(j) for j in shape[0].space.indices] if shape else []
    hip = int(problem.task_space.task.parts[1].indices[0])
    return {
        "solved": bool(setup.haveExactSolutionPath()),
        "states": int(planner.tree_size),
        "best": float(d[best]),
        "best base": float(abs(diff[0])),
        "best hip": float(abs(diff[hip])),
        "best held": float(np.max(np.abs(diff[held]))) if held else 0.0,
        "best rate": float(np.max(np.abs(xb[n:]))),
        "rate share": float(diff[n:] @ diff[n:] / max(diff @ diff, 1e-300)),
        "near states": int(np.sum(d <= 2 * radius)),
        "near extensions": len(near),
        "nearer": sum(1 for d0, d1 in near if d1 < d0),
        **capture_counters(planner, rollouts),
        "cpu": cpu,
    }


def capture_counters(planner: KinodynamicTSRRT, rollouts: _Rollouts) -> dict[str, Any]:
    """A run's capture counters: the planner's (rollouts, propagation steps, states kept, rollouts that ended in the
    goal) and the recorder's (how the rollouts ended, commands the control bounds cut, commands)."""
    stats = planner.progress()
    return {
        "rollouts": int(stats["capture rollouts"]),
        "capture steps": int(stats["capture steps"]),
        "capture states": int(stats["capture states"]),
        "capture goals": int(stats["capture goals"]),
        "rollout ends": rollouts.ends,
        "rollout saturated": rollouts.saturated,
        "rollout commands": rollouts.commands,
    }


def rollout_ends(r: dict[str, Any]) -> str:
    """The report's *ends* cell of run ``r``: the rollouts' ends that occurred, and the saturated share."""
    ends = r.get("rollout ends")
    if ends is None:
        return "-"
    if not r.get("rollout commands"):
        return "none"
    counts = ", ".join(f"{k} {ends[k]}" for k in ENDS if ends.get(k))
    return f"{counts}; saturated {r['rollout saturated'] / r['rollout commands']:.2f}"


def _key(label: str, which: str, seed: int) -> str:
    return f"{label}/{which}/{seed}"


def summary_lines(
    n: int | str,
    outcomes: dict[str, dict[str, Any]],
    labels: list[str],
    variants: list[str],
    seeds: list[int],
    groups: dict[str, list[str]] | None = None,
) -> list[str]:
    """Solved counts with Wilson 95 % intervals, and each capture variant paired with every other variant.

    Args:
        n: Chain length (for the labels), or the problem's name.
        outcomes: The runs by ``label/variant/seed`` (at least ``solved``); runs missing from it are left out of
            the counts and pairs they would enter.
        labels: The member labels (``"uniform"``: the uniform arm).
        variants: The variants, in order.
        seeds: The planner seeds.
        groups: The report's groups of labels (default: *members*, and *uniform arm* for ``"uniform"``).

    Returns:
        Markdown lines.
    """
    if groups is None:
        groups = {
            "members": [x for x in labels if x != "uniform"],
            "uniform arm": [x for x in labels if x == "uniform"],
        }
    groups = {k: v for k, v in groups.items() if v}
    lines = [
        f"Solved runs {f'at N = {n}' if isinstance(n, int) else f'on {n}'} (seeds {', '.join(map(str, seeds))}), "
        "with Wilson's 95 % interval:",
        "",
        "| group | " + " | ".join(variants) + " |",
        "|---|" + "---|" * len(variants),
    ]
    for name, group in groups.items():
        cells = []
        for v in variants:
            runs = [outcomes[k] for x in group for s in seeds if (k := _key(x, v, s)) in outcomes]
            k = sum(bool(r["solved"]) for r in runs)
            cells.append(f"{k} of {len(runs)}, {format_rate(k, len(runs))}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    pairs_of = [(a, b) for a in variants if a.startswith("capture") for b in variants if b != a]
    if not pairs_of:
        return lines
    lines += [
        "",
        "Paired by (member, seed): runs solved by the first variant only, by the second only, by both and by "
        "neither; *p*: the exact two-sided sign (McNemar) test of the discordant pairs.",
        "",
        "| group | variant | against | first only | second only | both | neither | p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, group in groups.items():
        for a, b in pairs_of:
            pairs = [
                (bool(outcomes[ka]["solved"]), bool(outcomes[kb]["solved"]))
                for x in group
                for s in seeds
                if (ka := _key(x, a, s)) in outcomes and (kb := _key(x, b, s)) in outcomes
            ]
            if not pairs:
                continue
            lines.append(f"| {name} | {a} | {b} | {paired_cells(pairs)} |")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results" / "pfl_family_capture")
    parser.add_argument("--calls", type=int, default=CALLS, help="termination-condition calls per run")
    parser.add_argument("--n", type=int, default=5, choices=NS, help="chain length (2, 5, 10, 20)")
    parser.add_argument("--members", type=development_member, nargs="*", default=list(MEMBERS))
    parser.add_argument("--uniform", action="store_true", help="also the uniform passive-arm (3 N m)")
    parser.add_argument("--seeds", type=int, nargs="*", default=list(SEEDS), help="planner seeds (development)")
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--capture-time", type=float, default=CAPTURE_TIME, help="capture_time of the capture variants")
    parser.add_argument(
        "--wide-radius", type=float, default=WIDE_RADIUS, help="capture_radius of capture-wide [goal radii]"
    )
    parser.add_argument(
        "--rate-weight", type=float, default=RATE_WEIGHT, help="capture_rate_weight of capture-rate and capture-chain"
    )
    parser.add_argument("--segments", type=int, default=SEGMENTS, help="capture_segments of capture-chain")
    parser.add_argument("--resume", action="store_true", help="skip the runs the output folder's runs.jsonl holds")
    parser.add_argument(
        "--verify", type=int, default=1, help="plan this many of the runs --earlier holds, to check they agree"
    )
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="plan nothing: the report of the runs the output folder's runs.jsonl holds (with --resume's journal)",
    )
    parser.add_argument(
        "--earlier",
        type=Path,
        nargs="*",
        default=[],
        help="PASSIVE_RATE.md reports: the outcomes of unsteered and held where they hold the run (not planned here)",
    )
    args = parser.parse_args()
    n = args.n
    command = f"--n {n}" + changed_options(
        parser,
        args,
        "members",
        "uniform",
        "seeds",
        "variants",
        "capture_time",
        "wide_radius",
        "rate_weight",
        "segments",
        "calls",
        "verify",
    )
    planned = ""  # with --report-only: which runs the journal held
    if args.report_only:
        command += " --report-only"
    if args.earlier:
        command += " --earlier " + " ".join(
            str(p.relative_to(HERE.parent)) if p.is_absolute() else str(p) for p in args.earlier
        )
    earlier = {k: v for k, v in earlier_outcomes(args.earlier).items() if k.split("/")[1] in EARLIER}
    setting = {"n": n, "calls": args.calls, "capture_time": args.capture_time}

    def setting_of(which: str) -> dict[str, Any]:
        # capture-wide's runs also depend on its radius, capture-rate's on its weight (the other variants'
        # journals stay as they were)
        if which == "capture-wide":
            return {**setting, "capture_radius": args.wide_radius}
        if which == "capture-rate":
            return {**setting, "capture_rate_weight": args.rate_weight}
        if which == "capture-chain":
            return {**setting, "capture_rate_weight": args.rate_weight, "capture_segments": args.segments}
        return setting

    journal = args.out / "runs.jsonl"
    runs = read_journal(journal, lambda key: setting_of(key.split("/")[1]), args.resume or args.report_only)
    args.out.mkdir(parents=True, exist_ok=True)
    members: list[int | None] = [*args.members, *([None] if args.uniform else [])]
    labels = ["uniform" if m is None else str(m) for m in members]
    wanted = [
        (seed, member, label, which)
        for seed in args.seeds  # seed by seed: a run cut short leaves whole (member, seed) pairs
        for member, label in zip(members, labels, strict=True)
        for which in args.variants
    ]
    verify = {_key(label, which, seed) for seed, _, label, which in wanted if _key(label, which, seed) in earlier}
    verify = set(sorted(verify)[: max(0, args.verify)])
    for seed, member, label, which in wanted:
        key = _key(label, which, seed)
        if key in runs or (key in earlier and key not in verify) or args.report_only:
            continue
        runs[key] = run(
            n, member, which, seed, args.calls, args.capture_time, args.wide_radius, args.rate_weight, args.segments
        )
        journal_run(journal, key, setting_of(which), runs[key])
    mismatches = [
        k
        for k, r in runs.items()
        if k in earlier and (r["solved"], r["states"]) != (earlier[k]["solved"], earlier[k]["states"])
    ]
    if mismatches:
        raise SystemExit(
            f"error: the earlier reports disagree with this script's runs {mismatches}: not the same trees"
        )
    outcomes = {**earlier, **runs}
    if args.report_only:
        missing = [_key(label, which, seed) for seed, _, label, which in wanted]
        missing = [k for k in missing if k not in outcomes]
        planned = (
            f" Report of the runs planned before (`--report-only`); not planned, and left out of every count and "
            f"pair below: {', '.join(missing) if missing else 'none'}."
        )
    lines = [
        f"# E3 development members, N = {n}: TSRRT+PFL's goal capture rollouts",
        "",
        f"Generated by `python benchmarks/pfl_family_capture.py {command}` on {datetime.now(UTC):%Y-%m-%d} "
        "(never edit by hand).",
        "",
        "DEVELOPMENT members of `passive-arm-family`"
        + (" and the uniform `passive-arm` (member *uniform*, its 3 N m)" if args.uniform else "")
        + f", the problem and TSRRT+PFL settings of `pfl_family_dev_n{n}.cfg`, `max_state_rate = {RATE:g}`, seeds "
        f"{', '.join(map(str, args.seeds))}, {args.calls} termination-condition calls per run. Variants: *unsteered* "
        "(the rate bound on the held joints and the passive base, no capture: the default before round 7), *held* (on "
        f"the held joints alone), *capture* and *capture-held* (those with `capture_time = {args.capture_time:g}`; "
        "capture-held: the default since round 7), *capture-wide* (capture-held with `capture_radius = "
        f"{args.wide_radius:g}`, the default's 2), *capture-rate* (capture-held with `capture_rate_weight = "
        f"{args.rate_weight:g}`: the rollouts' LQR also charged for the bounded rates on the way), *capture-chain* "
        f"(capture-rate with `capture_segments = {args.segments}`: a rollout that came nearer runs further horizons). "
        "*Best node*: the tree "
        "node nearest the goal: its weighted miss in the passive base, the hip and the largest held joint [rad], its "
        "largest joint rate [rad/s], and the share of its squared goal distance in the rates. *Near*: tree states "
        "within twice the goal radius; extensions that started within it / those that came nearer the goal. "
        "*Rollouts*: capture rollouts / their propagation steps / states kept / rollouts that ended in the goal. "
        "*Ends*: how the rollouts ended (" + ", ".join(ENDS) + "; *left*: beyond twice the capture radius, *budget*: "
        "the termination condition), and the share of their commands the control bounds cut (-: not recorded, "
        "runs journaled before round 8). *CPU*: the solve's process time [s]." + planned,
        "",
        "| member | drawn ratio | variant | seed | solved | tree states | best goal distance "
        "| best node: base, hip, held, rate, rate share | near states | near extensions | rollouts | ends | CPU [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for member, label in zip(members, labels, strict=True):
        drawn = "-" if member is None else f"{family_arm(n, member).torque_ratio:.2f}"
        for which in args.variants:
            for seed in args.seeds:
                r = runs.get(_key(label, which, seed))
                if r is None:
                    continue
                lines.append(
                    f"| {label} | {drawn} | {which} | {seed} | {'yes' if r['solved'] else 'no'} | {r['states']} | "
                    f"{r['best']:.3f} | {r['best base']:.2f}, {r['best hip']:.2f}, {r['best held']:.2f}, "
                    f"{r['best rate']:.1f}, {r['rate share']:.2f} | {r['near states']} | "
                    f"{r['near extensions']} / {r['nearer']} | {r['rollouts']} / {r['capture steps']} / "
                    f"{r['capture states']} / {r['capture goals']} | {rollout_ends(r)} | {r['cpu']:.1f} |"
                )
    if earlier:
        used = sorted(k for k in earlier if k not in runs)
        lines += [
            "",
            f"Outcomes read from the earlier reports {', '.join(f'`{p.parent.name}/{p.name}`' for p in args.earlier)} "
            f"(same problem, settings, seeds and calls; not planned here, so not in the table above): {len(used)} runs"
            + (
                f"; the {both} runs planned both here and there agree in solved and tree states."
                if (both := len([k for k in runs if k in earlier]))
                else "."
            ),
        ]
    lines += ["", *summary_lines(n, outcomes, labels, args.variants, args.seeds), ""]
    write_report(args.out, "CAPTURE.md", lines)
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
