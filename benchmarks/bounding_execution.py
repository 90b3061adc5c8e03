"""Bounding plans run under model error and sensor noise: open loop, TVLQR (+ touchdown servo, + stance solve,
+ foot placement, + landing correction, + swing clearance), primitives.

Issue 35's execution target (docs/experiments.md E5): plans of BoundingRRT, each executed on ``--draws``
perturbed robots (body mass +-10 %, each leg link's inertia +-20 %, measurement noise; the
defaults of :class:`~ompl_taskspace.locomotion.bounding.execution.Perturbation`) in each way of
:data:`~ompl_taskspace.locomotion.bounding.execution.METHODS`, on the same draws and the same noise:
the plan's torques open loop, the torques with time-varying LQR feedback along the plan, the same
with the stance feet kept and the landing foot servoed into an impact inside the friction cone,
the same with the stance torques solved again on the executed state (``tvlqr_stance``) and with the
first foot down from a flight placed clear of risers at the executed flight's touchdown time
(``tvlqr_placement``), the same with the servo replaced by the landing's velocity at contact predicted and
corrected into the friction cone (``tvlqr_landing``) and with the swing feet lifted over the risers before
their treads as well (``tvlqr_clearance``), the placement's method with the reference indexed by the plan's contact
phase and the executed progress within it (``tvlqr_phase``), and the plan's primitives re-run by their own task-space controller
(:mod:`ompl_taskspace.locomotion.bounding.execution`). A run crosses when the body reaches the
goal and nothing failed until the plan's duration was over.

Plans: the bounding problem on each ``--terrains`` board (terrain seed ``--terrain-seed``), with each
``--settle`` primitive, planned by BoundingRRT with each of ``--seeds`` for at most ``--time``
seconds; only exact plans are executed. Each plan is saved in ``<out>/plans/`` and reused when the
script runs again (so the executions of a committed result can be repeated without planning); a
saved plan whose edges no longer re-propagate (the primitives changed since) is planned again with
the same seed and time limit, and the report says so. Written to ``<out>/EXECUTION.md`` and
``<out>/execution.json``, with a Rerun replay of the first plan of each terrain and primitive beside
its executions of the first draw in ``<out>/replays/``
(:func:`~ompl_taskspace.replay.bounding_execution.write_execution_rrd`):

    python benchmarks/bounding_execution.py --terrains flat,rough --settle false,true --seeds 1,2 --draws 10

``--methods`` runs some of the methods only (a reduced development run; the default is all of them).
``--problem-set KEY=VALUE,...`` plans and executes on the bounding problem with these parameters as well, for
example the robust plans' margins (``robust_landing=0.1,robust_clearance=0.003``: docs/experiments.md E5, round
8); its plans are saved under names that carry the parameters, beside the default problem's. ``--compare
FILE`` pairs each method with the same method of an earlier run (its ``execution.json``) on the same terrain,
primitive, seed and draw: the same perturbation and noise, each run on its own plans. ``--options KEY=VALUE,...``
sets fields of :class:`~ompl_taskspace.locomotion.bounding.execution.ExecutionOptions` for every method (e.g.
``phase_advance=always``).

Development seeds only (planner seeds 1-9, terrain seed 0, draw seeds from ``--draw-seed``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ompl_taskspace.benchmark.stats import wilson_interval
from ompl_taskspace.core.exceptions import OmplTaskspaceError
from ompl_taskspace.locomotion.bounding import execution as ex
from ompl_taskspace.problems import make_problem

HERE = Path(__file__).resolve().parent
DEFAULT_OUT = HERE / "results" / "bounding_execution"


def problem_overrides(
    terrain: str, settle: bool, terrain_seed: int, extra: dict[str, str] | None = None
) -> dict[str, str]:
    """The bounding problem's parameters of one plan: the terrain, the primitive, and ``extra`` (``--problem-set``)."""
    return {
        "terrain": terrain,
        "settle": "true" if settle else "false",
        "terrain_seed": str(terrain_seed),
        **(extra or {}),
    }


def plan_tag(extra: dict[str, str] | None) -> str:
    """The part of a saved plan's file name that names ``extra``'s parameters ("" for none)."""
    return "".join(f"_{key}{value}" for key, value in sorted((extra or {}).items()))


def plan_once(
    terrain: str, settle: bool, terrain_seed: int, seed: int, time_limit: float, extra: dict[str, str] | None = None
) -> dict[str, object]:
    """One BoundingRRT plan: ``{"exact", "states", "controls", "plan_time"}``."""
    from ompl import base as ob

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.setup import make_setup
    from ompl_taskspace.trajectory import Trajectory

    problem = make_problem("bounding", problem_overrides(terrain, settle, terrain_seed, extra))
    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {"seed": str(seed)})
    ss.setPlanner(planner)
    start = time.perf_counter()
    status = ss.solve(time_limit)
    elapsed = time.perf_counter() - start
    exact = ss.haveSolutionPath() and status == ob.PlannerStatus.EXACT_SOLUTION
    if not exact:
        return {"exact": False, "states": None, "controls": None, "plan_time": elapsed}
    traj = Trajectory.from_path(ss.getSolutionPath(), ss)
    return {"exact": True, "states": traj.states, "controls": traj.controls, "plan_time": elapsed}


def load_or_plan(
    out: Path,
    terrain: str,
    settle: bool,
    terrain_seed: int,
    seed: int,
    time_limit: float,
    replan: bool = False,
    extra: dict[str, str] | None = None,
) -> dict[str, object]:
    """The plan saved in ``out/plans`` for this problem and seed, or a new one (saved); ``replan``: a new
    one in any case (it replaces the saved one); ``extra``: the problem's further parameters (``--problem-set``)."""
    name = f"{terrain}_ts{terrain_seed}_{'settle' if settle else 'chain'}_seed{seed}{plan_tag(extra)}.npz"
    path = out / "plans" / name
    if path.exists() and not replan:
        data = np.load(path)
        exact = bool(data["exact"])
        return {
            "exact": exact,
            "states": data["states"] if exact else None,
            "controls": data["controls"] if exact else None,
            "plan_time": float(data["plan_time"]),
            "time_limit": float(data["time_limit"]),
            "file": path,
            "source": "saved",
        }
    plan = plan_once(terrain, settle, terrain_seed, seed, time_limit, extra)
    path.parent.mkdir(parents=True, exist_ok=True)
    empty = np.zeros((0, 0))
    np.savez(
        path,
        exact=plan["exact"],
        states=plan["states"] if plan["exact"] else empty,
        controls=plan["controls"] if plan["exact"] else empty,
        plan_time=plan["plan_time"],
        time_limit=time_limit,
    )
    plan["file"] = path
    plan["time_limit"] = time_limit
    plan["source"] = "replanned" if replan else "new"
    return plan


def nominal_of(
    out: Path,
    terrain: str,
    settle: bool,
    terrain_seed: int,
    seed: int,
    time_limit: float,
    problem: object,
    extra: dict[str, str] | None = None,
) -> tuple[dict[str, object], ex.NominalTrajectory | None]:
    """The saved (or new) plan and its nominal trajectory (None for no exact plan).

    A saved plan whose edges no longer re-propagate (the primitives changed since it was planned:
    :class:`~ompl_taskspace.locomotion.bounding.execution.ExecutionError`) is planned again with the
    same seed and time limit, and replaces the saved one (``plan["source"] == "replanned"``).
    """
    plan = load_or_plan(out, terrain, settle, terrain_seed, seed, time_limit, extra=extra)
    for again in (False, True):
        if not plan["exact"]:
            return plan, None
        try:
            nominal = ex.record_nominal(problem, list(plan["states"]), list(plan["controls"]))  # type: ignore[arg-type, call-overload]
        except ex.ExecutionError as exc:
            if again or plan["source"] != "saved":
                raise
            print(f"  the saved plan no longer re-propagates ({exc}): planning again", flush=True)
            plan = load_or_plan(out, terrain, settle, terrain_seed, seed, time_limit, replan=True, extra=extra)
            continue
        return plan, nominal
    raise AssertionError("unreachable")


def execute_plan(
    problem: object,
    nominal: ex.NominalTrajectory,
    draws: int,
    draw_seed: int,
    key: tuple[int, ...],
    replay: Path | None = None,
    methods: tuple[str, ...] = ex.METHODS,
    options: ex.ExecutionOptions | None = None,
) -> tuple[list[dict[str, object]], dict[str, float]]:
    """Each of ``methods`` on ``draws`` perturbations of one plan (same draw and noise seeds for each method),
    with ``options`` (default :class:`~ompl_taskspace.locomotion.bounding.execution.ExecutionOptions`);
    ``replay``: write the plan and its executions of the first draw there."""
    pert = ex.Perturbation()
    t0 = time.process_time()
    states, controls = nominal.states, nominal.controls
    gains = ex.tracking_gains(problem, nominal)  # type: ignore[arg-type]
    info = {
        "duration": nominal.duration,
        "steps": len(nominal),
        "primitives": len(controls),
        "distance": float(states[-1][0] - states[0][0]),
        "work_j": float(
            np.sum(np.abs(np.sum(nominal.torques * nominal.states[:-1, 10:], axis=1)) * np.diff(nominal.times))
        ),
        "gains_cpu_s": time.process_time() - t0,
    }
    rows = []
    for i in range(draws):
        error = pert.draw(np.random.default_rng([draw_seed, *key, i]))
        runs = []
        for method in methods:
            c0 = time.process_time()
            run = ex.execute(
                method,
                problem,
                nominal,
                error,
                pert,
                np.random.default_rng([draw_seed, *key, i, 1]),
                gains,  # type: ignore[arg-type]
                options,
            )
            runs.append(run)
            rows.append(
                {
                    "draw": i,
                    "method": method,
                    "status": run.status,
                    "body_mass": error.body_mass,
                    "leg_inertia": list(error.leg_inertia),
                    "simulated_s": float(run.times[-1]),
                    "x_end": float(run.states[-1][0]),
                    "work_j": run.work,
                    "tracking_rms_m": run.tracking_rms,
                    "tracking_max_m": run.tracking_max,
                    "scaled_steps": run.scaled_steps,
                    "servo_steps": run.servo_steps,
                    "releases": run.releases,
                    "kept_releases": run.kept_releases,
                    "unsolved_steps": run.unsolved_steps,
                    "placed_steps": run.placed_steps,
                    "landing_steps": run.landing_steps,
                    "lifted_steps": run.lifted_steps,
                    "phase_steps": run.phase_steps,
                    "phase_lag_m": run.phase_lag,
                    "fail_leg": run.failure_leg,
                    "fail_time_s": run.failure_time,
                    "fail_bound": failure_bound(nominal, run.failure_time),
                    "fail_mode": run.modes[-1] if run.modes else "",
                    "cpu_s": time.process_time() - c0,
                }
            )
        if replay is not None and i == 0:
            from ompl_taskspace.replay.bounding_execution import write_execution_rrd

            factors = ", ".join(f"{f:.3f}" for f in error.leg_inertia)
            title = f"{replay.stem}: draw 0 (body mass x {error.body_mass:.3f}, leg inertia x {factors})"
            write_execution_rrd(replay, problem, nominal, runs, every=3, title=title)  # type: ignore[arg-type]
    return rows, info


def failure_bound(nominal: ex.NominalTrajectory, t: float) -> int:
    """The plan's bound (0-based primitive index) running at time ``t`` [s] on the plan's clock, or -1 (NaN)."""
    if not math.isfinite(t):
        return -1
    return int(np.searchsorted(nominal.boundary_times, t + 1e-12, side="right")) - 1


def failure_rows(rows: list[dict[str, object]]) -> list[str]:
    """The failures of every method by kind and foot: how many, in which bound of the plan, in which mode."""
    lines = [
        "| method | failure | foot | runs | in bound (median, range) | median time [s] | contact mode at the end |",
        "|---|---|---|---|---|---|---|",
    ]
    for method in ex.METHODS:
        mine = [r for r in rows if r["method"] == method and r["status"] != "crossed"]
        kinds = Counter((str(r["status"]), str(r.get("fail_leg", ""))) for r in mine)
        for (status, leg), count in kinds.most_common():
            same = [r for r in mine if r["status"] == status and str(r.get("fail_leg", "")) == leg]
            bounds = [int(r["fail_bound"]) for r in same if int(r.get("fail_bound", -1)) >= 0]  # type: ignore[call-overload]
            where = f"{int(np.median(bounds))} ({min(bounds)}-{max(bounds)})" if bounds else "-"
            when = median([float(r["fail_time_s"]) for r in same])  # type: ignore[arg-type]
            modes = Counter(str(r.get("fail_mode", "")) for r in same)
            lines.append(
                f"| {method} | {status} | {leg or '-'} | {count} | {where} "
                f"| {'-' if not math.isfinite(when) else format(when, '.2f')} "
                f"| {', '.join(f'{m} {n}' for m, n in modes.most_common())} |"
            )
    return lines


#: short names of the outcomes in the per-run table
SHORT = {
    "crossed": "ok",
    "slip": "slip",
    "slip at touchdown": "slip-td",
    "slip at liftoff": "slip-lo",
    "stumble": "stumble",
    "collision": "coll",
    "out of bounds": "bounds",
    "contact chatter": "chatter",
    "foot penetration": "sink",
    "lost footing": "footing",
    "short of the goal": "short",
    "scuff": "scuff",
}


def run_rows(rows: list[dict[str, object]]) -> list[str]:
    """Every run's outcome, one row per plan and method, one column per draw: what failed, which foot
    (B back, F front), when [s]."""
    draws = sorted({int(r["draw"]) for r in rows})  # type: ignore[call-overload]
    lines = [
        "| plan | method | " + " | ".join(f"draw {d}" for d in draws) + " |",
        "|---|---|" + "---|" * len(draws),
    ]
    plans = list(dict.fromkeys((r["terrain"], r["settle"], r["seed"]) for r in rows))
    for terrain, settle, seed in plans:
        for method in [m for m in ex.METHODS if any(r["method"] == m for r in rows)]:
            cells = {}
            for r in rows:
                if (r["terrain"], r["settle"], r["seed"], r["method"]) != (terrain, settle, seed, method):
                    continue
                status = str(r["status"])
                text = SHORT.get(status, status)
                if status != "crossed":
                    leg = str(r.get("fail_leg", ""))
                    when = float(r.get("fail_time_s", math.nan))  # type: ignore[arg-type]
                    text += f" {leg[:1].upper()}" if leg else ""
                    text += f" {when:.2f}" if math.isfinite(when) else ""
                cells[int(r["draw"])] = text  # type: ignore[call-overload]
            label = f"{terrain}, {'settle' if settle else 'chain'}, seed {seed}"
            lines.append(f"| {label} | {method} | " + " | ".join(cells.get(d, "") for d in draws) + " |")
    return lines


def paired_rows(rows: list[dict[str, object]], base: str = "tvlqr") -> list[str]:
    """Each method against ``base`` on the same plans and draws: runs crossed by both, by one only, and the sign
    test of the two one-sided counts (:func:`sign_test`)."""
    lines = [
        f"| method | crossed by both | by the method only | by {base} only | by neither | sign test p |",
        "|---|---|---|---|---|---|",
    ]
    outcome = {(r["terrain"], r["settle"], r["seed"], r["draw"], r["method"]): r["status"] == "crossed" for r in rows}
    keys = sorted({k[:4] for k in outcome}, key=str)
    for method in ex.METHODS:
        if method == base:
            continue
        pairs = [
            (outcome[(*k, method)], outcome[(*k, base)])
            for k in keys
            if (*k, method) in outcome and (*k, base) in outcome
        ]
        if not pairs:
            continue
        both = sum(a and b for a, b in pairs)
        mine = sum(a and not b for a, b in pairs)
        theirs = sum(b and not a for a, b in pairs)
        lines.append(
            f"| {method} | {both} | {mine} | {theirs} | {len(pairs) - both - mine - theirs} "
            f"| {sign_test(mine, theirs):.3f} |"
        )
    return lines


def phase_rows(rows: list[dict[str, object]]) -> list[str]:
    """``tvlqr_phase``'s counters per group of plans: the steps whose reference was not the clock's, and the body's
    largest distance along x from the plan's at the start of a segment, ``|x_e - x*_a|`` (medians over the runs,
    and the largest)."""
    mine = [r for r in rows if r["method"] == "tvlqr_phase"]
    if not mine:
        return []
    lines = [
        "`tvlqr_phase`: steps whose reference was not the clock's (median over the runs, range), the body's largest "
        "distance along x from the plan's at an executed event, |x_e - x*_a| (median, largest):",
        "",
        "| plans | runs | steps off the clock | body x off the plan at an event [mm] |",
        "|---|---|---|---|",
    ]
    groups: dict[str, list[dict[str, object]]] = {}
    for r in mine:
        groups.setdefault(f"{r['terrain']}, {'settle' if r['settle'] else 'chain'}", []).append(r)
    for label, rs in groups.items():
        steps = [int(r["phase_steps"]) for r in rs]  # type: ignore[call-overload]
        lags = [1000.0 * float(r["phase_lag_m"]) for r in rs]  # type: ignore[arg-type]
        lines.append(
            f"| {label} | {len(rs)} | {int(np.median(steps))} ({min(steps)}-{max(steps)}) "
            f"| {np.median(lags):.1f} ({max(lags):.1f}) |"
        )
    return [*lines, ""]


def sign_test(a: int, b: int) -> float:
    """Exact two-sided sign test of ``a`` against ``b`` discordant pairs (each side 1/2 under the null): the
    probability of a split at least this uneven, ``min(1, 2 sum_{k <= min(a, b)} C(a + b, k) / 2^(a + b))``."""
    n = a + b
    if n == 0:
        return 1.0
    return min(1.0, 2.0 * sum(math.comb(n, k) for k in range(min(a, b) + 1)) / 2.0**n)


def compared_rows(rows: list[dict[str, object]], earlier: list[dict[str, object]], label: str) -> list[str]:
    """Each method of this run against the same method of an earlier run (``--compare``), paired on the same
    terrain, primitive, planner seed and draw (the same perturbation and noise; the plans are the earlier run's
    own), per group of plans and in all: crossed by both, by this run only, by the earlier only, and the sign
    test of the two one-sided counts."""

    def key(r: dict[str, object]) -> tuple[object, ...]:
        seed, draw = int(r["seed"]), int(r["draw"])  # type: ignore[call-overload]
        return (r["terrain"], bool(r["settle"]), seed, draw, r["method"])

    theirs = {key(r): r["status"] == "crossed" for r in earlier}
    pairs: dict[tuple[str, str], list[tuple[bool, bool]]] = {}
    for r in rows:
        k = key(r)
        if k not in theirs:
            continue
        group = f"{r['terrain']}, {'settle' if r['settle'] else 'chain'}"
        for g in (group, "all"):
            pairs.setdefault((g, str(r["method"])), []).append((r["status"] == "crossed", theirs[k]))
    lines = [
        f"Against {label}, the same method on the same terrain, primitive, seed and draw (its own plans):",
        "",
        "| plans | method | this run | earlier | crossed by both | this run only | earlier only | sign test p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups = sorted({g for g, _ in pairs}, key=lambda g: (g == "all", g))
    for g in groups:
        for method in ex.METHODS:
            got = pairs.get((g, method))
            if not got:
                continue
            n = len(got)
            mine, old = sum(a for a, _ in got), sum(b for _, b in got)
            both = sum(a and b for a, b in got)
            only_mine, only_old = mine - both, old - both
            lines.append(
                f"| {g} | {method} | {mine}/{n} | {old}/{n} | {both} | {only_mine} | {only_old} "
                f"| {sign_test(only_mine, only_old):.3f} |"
            )
    return [*lines, ""]


def median(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else math.nan


def summary_rows(groups: dict[str, list[dict[str, object]]]) -> list[str]:
    lines = [
        "| plans | method | crossed [95 %] | work, crossed runs [J] | tracking RMS, all runs [mm] "
        "| tracking RMS, crossed runs [mm] | failures |",
        "|---|---|---|---|---|---|---|",
    ]

    def med(rows: list[dict[str, object]], key: str, scale: float, fmt: str) -> str:
        value = median([scale * float(r[key]) for r in rows])  # type: ignore[arg-type]
        return "-" if not math.isfinite(value) else format(value, fmt)

    for label, rows in groups.items():
        for method in ex.METHODS:
            mine = [r for r in rows if r["method"] == method]
            if not mine:
                continue
            crossed = [r for r in mine if r["status"] == "crossed"]
            k = len(crossed)
            lo, hi = wilson_interval(k, len(mine))
            fails = Counter(str(r["status"]) for r in mine if r["status"] != "crossed")
            lines.append(
                f"| {label} | {method} | {k}/{len(mine)} = {k / len(mine):.0%} [{lo:.0%}, {hi:.0%}] "
                f"| {med(crossed, 'work_j', 1.0, '.2f')} | {med(mine, 'tracking_rms_m', 1000.0, '.1f')} "
                f"| {med(crossed, 'tracking_rms_m', 1000.0, '.1f')} "
                f"| {', '.join(f'{s} {n}' for s, n in fails.most_common()) or '-'} |"
            )
    return lines


def execution_options(text: str) -> ex.ExecutionOptions:
    """:class:`~ompl_taskspace.locomotion.bounding.execution.ExecutionOptions` with the ``KEY=VALUE,...`` of
    ``text`` (each value converted to its field's type; ``ValueError`` naming a bad item or unknown key)."""
    fields = {f.name: f for f in dataclasses.fields(ex.ExecutionOptions)}
    values: dict[str, object] = {}
    for item in (i.strip() for i in text.split(",")):
        if not item:
            continue
        key, eq, value = (part.strip() for part in item.partition("="))
        if not eq or not key or not value:
            raise ValueError(f"item {item!r} is not KEY=VALUE")
        if key not in fields:
            raise ValueError(f"unknown execution option {key!r} (valid: {', '.join(fields)})")
        default = fields[key].default
        if isinstance(default, bool):
            if value.lower() not in ("true", "false"):
                raise ValueError(f"{key} = {value!r} is not true or false")
            values[key] = value.lower() == "true"
        elif isinstance(default, int):
            values[key] = int(value)
        elif isinstance(default, float) or default is None:
            values[key] = float(value)
        else:
            values[key] = value
    return ex.ExecutionOptions(**values)  # type: ignore[arg-type]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--terrains", default="flat,rough")
    parser.add_argument("--settle", default="false,true", help="primitives: false (chaining), true (hop and settle)")
    parser.add_argument("--seeds", default="1,2", help="BoundingRRT seeds (development)")
    parser.add_argument("--terrain-seed", type=int, default=0)
    parser.add_argument("--time", type=float, default=60.0, help="planning time limit per plan [s]")
    parser.add_argument("--draws", type=int, default=10, help="perturbation draws per plan")
    parser.add_argument("--draw-seed", type=int, default=35)
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    parser.add_argument(
        "--no-replays", dest="replays", action="store_false", help="no Rerun replay of each group's first plan"
    )
    parser.add_argument("--methods", default=",".join(ex.METHODS), help="execution methods (all by default)")
    parser.add_argument(
        "--compare",
        default=None,
        help="an earlier run's execution.json: each method paired with its runs on the same seeds and draws",
    )
    parser.add_argument(
        "--problem-set",
        default="",
        help="further bounding problem parameters KEY=VALUE,... for planning and execution "
        "(e.g. robust_landing=0.1,robust_clearance=0.003)",
    )
    parser.add_argument(
        "--options",
        default="",
        help="execution options KEY=VALUE,... (fields of ExecutionOptions, for every method; "
        "e.g. phase_advance=always)",
    )
    args = parser.parse_args(argv)
    try:
        terrains = [t.strip() for t in args.terrains.split(",") if t.strip()]
        settles = [{"false": False, "true": True}[s.strip().lower()] for s in args.settle.split(",")]
        seeds = [int(s) for s in args.seeds.split(",")]
    except (KeyError, ValueError) as exc:
        print(f"bounding_execution.py: error: bad list argument ({exc})", file=sys.stderr)
        return 2
    extra: dict[str, str] = {}
    for item in (i.strip() for i in args.problem_set.split(",")):
        if not item:
            continue
        key, eq, value = item.partition("=")
        if not eq or not key.strip() or not value.strip():
            print(f"bounding_execution.py: error: --problem-set item {item!r} is not KEY=VALUE", file=sys.stderr)
            return 2
        extra[key.strip()] = value.strip()
    if any(key in extra for key in ("terrain", "settle", "terrain_seed")):
        print(
            "bounding_execution.py: error: --problem-set cannot set terrain, settle or terrain_seed "
            "(use --terrains, --settle, --terrain-seed)",
            file=sys.stderr,
        )
        return 2
    try:
        options = execution_options(args.options)
    except (ValueError, OmplTaskspaceError) as exc:
        print(f"bounding_execution.py: error: --options: {exc}", file=sys.stderr)
        return 2
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    unknown = [m for m in methods if m not in ex.METHODS]
    if unknown or not methods:
        print(
            f"bounding_execution.py: error: unknown execution method {', '.join(unknown) or '(none given)'} "
            f"(valid: {', '.join(ex.METHODS)})",
            file=sys.stderr,
        )
        return 2
    if args.draws < 1 or not (args.time > 0):
        print("bounding_execution.py: error: --draws must be >= 1 and --time > 0", file=sys.stderr)
        return 2
    earlier = None
    if args.compare is not None:
        try:
            earlier = json.loads(Path(args.compare).read_text())["runs"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            print(
                f"bounding_execution.py: error: --compare {args.compare}: not an execution.json ({exc})",
                file=sys.stderr,
            )
            return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/bounding_execution.py " + " ".join(argv if argv is not None else sys.argv[1:])
    all_rows: list[dict[str, object]] = []
    plans: list[dict[str, object]] = []
    groups: dict[str, list[dict[str, object]]] = {}
    try:
        for ti, terrain in enumerate(terrains):
            for settle in settles:
                for seed in seeds:
                    overrides = problem_overrides(terrain, settle, args.terrain_seed, extra)
                    problem = make_problem("bounding", overrides)
                    plan, nominal = nominal_of(out, terrain, settle, args.terrain_seed, seed, args.time, problem, extra)
                    label = f"{terrain}, {'settle' if settle else 'chain'}"
                    entry: dict[str, object] = {
                        "terrain": terrain,
                        "settle": settle,
                        "seed": seed,
                        "exact": plan["exact"],
                        "plan_time_s": plan["plan_time"],
                        "time_limit_s": plan["time_limit"],
                        "file": Path(str(plan["file"])).name,
                        "source": plan["source"],
                    }
                    plans.append(entry)
                    print(f"{label}, seed {seed}: {'exact plan' if plan['exact'] else 'no exact plan'}", flush=True)
                    if nominal is None:
                        continue
                    key = (ti, int(settle), seed)
                    first = label not in groups
                    name = f"{terrain}_{'settle' if settle else 'chain'}_seed{seed}.rrd"
                    rows, info = execute_plan(
                        problem,
                        nominal,
                        args.draws,
                        args.draw_seed,
                        key,
                        out / "replays" / name if first and args.replays else None,
                        methods,
                        options,
                    )
                    entry.update(info)
                    for r in rows:
                        r.update(terrain=terrain, settle=settle, seed=seed)
                    all_rows.extend(rows)
                    groups.setdefault(label, []).extend(rows)
                    for m in methods:
                        k = sum(r["status"] == "crossed" for r in rows if r["method"] == m)
                        print(f"  {m}: crossed {k}/{args.draws}", flush=True)
    except OmplTaskspaceError as exc:
        print(f"bounding_execution.py: error: {exc}", file=sys.stderr)
        return 2
    groups_all = dict(groups)
    if len(groups) > 1:
        groups_all["all"] = [r for rows in groups.values() for r in rows]
    pert = ex.Perturbation()
    compared = [] if earlier is None else compared_rows(all_rows, earlier, f"`{args.compare}`")
    lines = [
        "# Bounding plans executed under model error and sensor noise",
        "",
        f"Generated by `{command}` on {platform.node() or 'this machine'} ({platform.processor() or platform.machine()}), "
        f"{time.strftime('%Y-%m-%d %H:%M')}. Development set: planner seeds {', '.join(map(str, seeds))}, "
        f"terrain seed {args.terrain_seed}, draw seed {args.draw_seed}."
        + (
            " Bounding problem parameters: " + ", ".join(f"`{k} = {v}`" for k, v in sorted(extra.items())) + "."
            if extra
            else ""
        ),
        "",
        f"Perturbation per draw: body mass x (1 +- U({pert.body_mass:g})), each leg link's inertia about its joint "
        f"x (1 +- U({pert.leg_inertia:g})); measured state noise {pert.position_noise:g} m or rad (positions), "
        f"{pert.velocity_noise:g} m/s or rad/s (velocities), every 4 ms step. The methods run on the same "
        "draws and the same noise. A run crosses when the body reaches the goal and nothing failed until the "
        "plan's duration was over (or up to 0.5 s later, until the goal is reached).",
        "",
        "Crossing share with Wilson's 95 % interval; medians over the runs that crossed or over all runs of the "
        "row (work: the leg joints' mechanical work, |u . q'| integrated over the run, the plan's own in the "
        "table of plans; tracking: RMS distance of the body's (x, z) from the plan's at the same time, up to "
        "where the run ended, so a run that fails early has little time to drift).",
        "",
        *summary_rows(groups_all),
        "",
        *([f"Execution options: {args.options}.", ""] if args.options.strip() else []),
        "Paired on the same plans and draws:",
        "",
        *([] if "tvlqr" not in methods else [*paired_rows(all_rows), ""]),
        *([] if "tvlqr_touchdown" not in methods else [*paired_rows(all_rows, "tvlqr_touchdown"), ""]),
        *([] if "tvlqr_placement" not in methods else [*paired_rows(all_rows, "tvlqr_placement"), ""]),
        *([] if earlier is None else compared),
        *phase_rows(all_rows),
        "## Failures",
        "",
        "Every failed run by what failed and which foot (none for collisions and bounds; the primitives re-run "
        "do not report the foot), the plan's bound (0-based) running at the failure's time and the run's contact "
        "mode then. A slip at liftoff: the contact dynamics released a stance foot whose normal force would pull, "
        "and the freed foot accelerates into the ground (it would slide).",
        "",
        *failure_rows(all_rows),
        "",
        "Every run (" + ", ".join(f"{v}: {k}" for k, v in SHORT.items()) + "; the foot B or F, the time [s]):",
        "",
        *run_rows(all_rows),
        "",
        "## Plans",
        "",
        "Plan: `saved` (reused from `plans/`), `new`, or `replanned` (the saved plan's edges no longer "
        "re-propagated on the current primitives: planned again with the same seed and time limit).",
        "",
        "| terrain | primitive | seed | plan | exact | planning [s] (limit) | primitives | motion [s] | distance [m] "
        "| work [J] | gains CPU [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in plans:
        lines.append(
            f"| {p['terrain']} | {'settle' if p['settle'] else 'chain'} | {p['seed']} | {p['source']} | {p['exact']} "
            f"| {float(p['plan_time_s']):.1f} ({float(p['time_limit_s']):g}) | {p.get('primitives', '-')} "
            f"| {float(p.get('duration', math.nan)):.2f} | {float(p.get('distance', math.nan)):.2f} "
            f"| {float(p.get('work_j', math.nan)):.2f} "
            f"| {float(p.get('gains_cpu_s', math.nan)):.1f} |"
        )
    lines += ["", "## Per plan", ""]
    per_plan: dict[str, list[dict[str, object]]] = {}
    for r in all_rows:
        per_plan.setdefault(f"{r['terrain']}, {'settle' if r['settle'] else 'chain'}, seed {r['seed']}", []).append(r)
    lines += summary_rows(per_plan)
    (out / "EXECUTION.md").write_text("\n".join(lines) + "\n")
    (out / "execution.json").write_text(
        json.dumps({"command": command, "problem": extra, "plans": plans, "runs": all_rows}, indent=1, default=str)
        + "\n"
    )
    print(f"wrote {out / 'EXECUTION.md'}")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()
    raise SystemExit(main())
