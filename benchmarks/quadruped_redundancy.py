"""E4: whole-body task-space control of quadrupeds, redundancy resolution compared by the ZMP.

Shkolnik's thesis ch. 3 (Shkolnik & Tedrake, ICRA 2007): "The ZMP is shown to more closely
follow the COM projection when minimizing body rotations through the null space, allowing the
robot to execute COM and swing-leg movements more precisely and more quickly without falling
over." This script measures that claim on the LittleDog model of
:mod:`ompl_taskspace.robots.littledog` and on quadrupeds of ``example-robot-data`` (Solo12 and
Go1 by default; any name of :func:`~ompl_taskspace.locomotion.quadruped.quadrupeds.known_names`
with ``--robots``), each loaded by the rules of
:mod:`~ompl_taskspace.locomotion.quadruped.quadrupeds` (feet, leg length ``L``, the SRDF's
standing posture), with the three strategies of
:class:`~ompl_taskspace.controllers.quadruped.QuadrupedController`:

* ``pinv`` (minimum norm), ``centering`` (workspace-centering PD toward the standing posture, the
  centre of each leg's workspace), ``single_leg`` (null-space projection of single-leg IK
  solutions, the thesis's method).

Motions (flat ground, acceleration-level control integrated with semi-implicit Euler at
``DT``; each motion of duration ``T`` is followed by ``HOLD`` seconds of holding still), scaled
to the robot by ``s = L / 0.187 m`` (LittleDog: ``s = 1``): lengths times ``s``, durations
times ``sqrt(s)`` (the same motion relative to gravity):

* ``com_shift``: four feet down, the COM moves from the standing position to the incentre of
  the triangle (front left, front right, hind left) with a minimum-jerk profile;
* ``swing_hind``: three feet down (the COM at that triangle's incentre), the hind-right foot
  steps ``STEP s`` forward with ``APEX s`` of lift (vertical lift-off and touch-down);
* ``swing_fore``: the same for the front-left foot, COM at the incentre of (FR, HL, HR).

Per trial: largest body rotation, largest and RMS |ZMP - COM projection|, the largest part of
that offset due to the angular-momentum rate (``|L_dot_xy| / f_z``), the smallest ZMP margin in
the support polygon, and the largest task tracking error. A trial is *stable* when the ZMP stays
inside the support polygon throughout (margin > 0) and the tasks are tracked within
``TRACK_TOL s``. The fastest stable motion is found by bisection on ``T`` (log scale).

A statically stable crawl (:mod:`ompl_taskspace.locomotion.quadruped.crawl`, scaled by
:mod:`ompl_taskspace.locomotion.quadruped.crawl_robot`) is executed with the ``single_leg``
strategy on flat ground and on rough block terrain (heights up to 40 % of the leg length) per
robot and replayed in 3D (``.rrd``, open with ``rerun FILE``). Rough terrains: the development
seeds ``DEV_SEEDS`` are where the gait settings were chosen (LittleDog's defaults, and the
scaling rule checked on Solo12); the report's figures are measured on the disjoint evaluation
seeds ``EVAL_SEEDS`` (success with Wilson's 95 % interval). The terrain's coal representation is
measured on LittleDog: the time per robot-terrain check with the height field and with the
boxes on the configurations of a rough crawl, and whether the two agree.

Run::

    python benchmarks/quadruped_redundancy.py            # all robots, tens of minutes on 2 busy cores
    python benchmarks/quadruped_redundancy.py --quick    # smoke run, fewer speeds, one terrain
    python benchmarks/quadruped_redundancy.py --dev      # the crawls on the development terrains only

Outputs (generated, never hand-edited) go to ``benchmarks/results/quadruped/``: ``README.md``
(tables), ``results.json``, ``speed_sweep_<robot>.png``, ``zmp_traces.png`` (LittleDog),
``crawl_<robot>.png``, ``crawl_<robot>_flat.rrd``, ``crawl_<robot>_rough.rrd``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ompl_taskspace.benchmark.machine import machine_info
from ompl_taskspace.benchmark.stats import wilson_interval
from ompl_taskspace.controllers.quadruped import (
    STRATEGIES,
    QuadrupedController,
    QuadrupedControllerOptions,
    TaskTargets,
)
from ompl_taskspace.core.exceptions import ControllerError
from ompl_taskspace.locomotion.quadruped.crawl import (
    CrawlOptions,
    TerrainChecker,
    incenter,
    leg_singular_values,
    swing_point,
    write_crawl_rrd,
)
from ompl_taskspace.locomotion.quadruped.crawl_robot import ROUGH_HEIGHT, SMOOTHING, crawl_terrain, run_crawl, scale
from ompl_taskspace.locomotion.quadruped.quadrupeds import Quadruped, littledog_quadruped, load_quadruped
from ompl_taskspace.locomotion.quadruped.zmp import compute_zmp, polygon_margin, support_polygon
from ompl_taskspace.replay.crawl import robot_drawer
from ompl_taskspace.robots.littledog import NOMINAL_BODY_HEIGHT

#: Control and integration step [s].
DT = 0.002
#: Holding time after each motion [s].
HOLD = 0.3
#: Swing step length and lift for LittleDog [m] (times s).
STEP, APEX = 0.05, 0.04
#: Tracking error above which a trial counts as not executed [m] (times s).
TRACK_TOL = 0.005
#: Durations of the speed sweep for LittleDog [s] (times sqrt(s)).
DURATIONS = (1.0, 0.6, 0.4, 0.3, 0.25, 0.2, 0.16, 0.13, 0.1, 0.08, 0.06)
QUICK_DURATIONS = (0.6, 0.3, 0.2, 0.13, 0.08)
#: Bisection bounds [s] (times sqrt(s)) and iterations for the fastest stable duration.
T_MIN, T_MAX, BISECTIONS = 0.03, 2.0, 7
MOTIONS = ("com_shift", "swing_hind", "swing_fore")
#: The robots by default (LittleDog and two example-robot-data quadrupeds).
ROBOTS = ("littledog", "solo12", "go1")
#: Rough terrains: where the gait settings were chosen, and where the report's figures are measured.
DEV_SEEDS = (7, 8, 9, 10, 11)
EVAL_SEEDS = (1000, 1001, 1002, 1003, 1004)
#: Cycles of the flat and rough crawls.
FLAT_CYCLES, ROUGH_CYCLES = 2, 4
#: Configurations of the LittleDog rough crawl timed per terrain representation, and repetitions.
TIMING_SAMPLES, TIMING_REPEATS = 300, 3
#: Replays draw visual meshes up to this many triangles in all, else the collision shapes (file size).
MAX_TRIANGLES = 200_000
OUT = Path(__file__).resolve().parent / "results" / "quadruped"

SWING_FOOT = {"swing_hind": 3, "swing_fore": 0}


@dataclass
class Trial:
    """Metrics of one motion with one strategy (lengths [mm], angles [deg], time [s])."""

    robot: str
    motion: str
    strategy: str
    duration: float
    rotation_deg: float
    zmp_offset_max_mm: float
    zmp_offset_rms_mm: float
    angular_part_max_mm: float
    margin_min_mm: float
    tracking_error_mm: float
    min_leg_sv_mm: float
    stable: bool


class Scene:
    """A robot, its standing posture, and the start posture of every motion (scaled by ``s``)."""

    def __init__(self, quadruped: Quadruped) -> None:
        self.quadruped = quadruped
        self.name = quadruped.name
        self.robot = quadruped.robot
        self.feet = quadruped.foot_frames
        self.guess = quadruped.joint_guess
        self.s = scale(quadruped)
        ctl = QuadrupedController(self.robot, self.feet, joint_guess=self.guess)
        self.q_stand = quadruped.standing
        self.footholds = ctl.foot_positions(self.q_stand)
        R = ctl.base_rotation(self.q_stand)
        self.starts = {"com_shift": self.q_stand}
        for motion, swing in SWING_FOOT.items():
            stance = [i for i in range(4) if i != swing]
            goal = incenter(self.footholds[stance])
            base = np.array(self.q_stand[:3], dtype=float)
            q = self.q_stand
            for _ in range(20):  # move the body until the COM is over the incentre
                base[:2] += goal - ctl.com(q)[:2]
                q = ctl.standing_configuration(base, R, self.footholds)
            self.starts[motion] = q

    def controller(self, strategy: str, motion: str) -> QuadrupedController:
        return QuadrupedController(
            self.robot,
            self.feet,
            QuadrupedControllerOptions(strategy=strategy),
            center=self.starts[motion],
            joint_guess=self.guess,
        )


def run_trial(scene: Scene, motion: str, strategy: str, T: float, trace: bool = False) -> tuple[Trial, dict]:
    """Execute one motion of duration ``T`` and measure it (see the module docstring)."""
    ctl = scene.controller(strategy, motion)
    model = ctl.model
    data = model.createData()
    q = scene.starts[motion].copy()
    v = np.zeros(ctl.nv)
    swing = SWING_FOOT.get(motion)
    stance = [i for i in range(4) if i != swing]
    ctl.set_contacts(q, [scene.feet[i] for i in stance])
    poly = support_polygon(ctl.anchors[stance])
    ground = float(np.mean(ctl.anchors[stance, 2])) - scene.quadruped.foot_radius
    c0 = ctl.com(q)
    p0 = ctl.foot_positions(q)[swing] if swing is not None else None
    if motion == "com_shift":
        d = np.r_[incenter(scene.footholds[[0, 1, 2]]) - c0[:2], 0.0]
    R0 = ctl.base_rotation(q)
    rows = []
    diverged = False
    min_sv = math.inf
    n = int(round((T + HOLD * math.sqrt(scene.s)) / DT))
    for k in range(n):
        t = k * DT
        if motion == "com_shift":
            sig = min(t / T, 1.0)
            inside = t < T
            p = 10 * sig**3 - 15 * sig**4 + 6 * sig**5
            dp = (30 * sig**2 - 60 * sig**3 + 30 * sig**4) / T if inside else 0.0
            ddp = (60 * sig - 180 * sig**2 + 120 * sig**3) / T**2 if inside else 0.0
            targets = TaskTargets(com=c0 + p * d, com_velocity=dp * d, com_acceleration=ddp * d)
        else:
            assert p0 is not None  # a swing motion has a swing foot
            end = p0 + np.array([STEP * scene.s, 0.0, 0.0])
            pos, vel, acc = swing_point(t, T, p0, end, p0[2] + APEX * scene.s)
            targets = TaskTargets(com=c0, swing=pos, swing_velocity=vel, swing_acceleration=acc)
        try:
            a = ctl.resolve_acceleration(q, v, targets).command
        except (ControllerError, np.linalg.LinAlgError):
            diverged = True
            break
        z = compute_zmp(model, data, q, v, a, ground_height=ground)
        err = float(np.linalg.norm(z.com - targets.com))
        if swing is not None:
            err = max(err, float(np.linalg.norm(ctl.foot_positions(q)[swing] - targets.swing)))
        rot = float(np.linalg.norm(pin.log3(R0.T @ ctl.base_rotation(q))))
        angular = float(np.linalg.norm(z.moment[:2]) / z.force[2]) if z.force[2] > 0 else math.inf
        rows.append((t, *z.point, *z.com[:2], polygon_margin(poly, z.point), rot, angular, err))
        if k % 10 == 0:
            min_sv = min(min_sv, float(leg_singular_values(ctl, q).min()))
        v = v + a * DT
        q = pin.integrate(model, q, v * DT)
        if err > 0.05 * scene.s:  # lost: the legs went through a singularity; stop before the state diverges
            diverged = True
            break
    if diverged:
        rows.append((np.nan,) * 5 + (-np.inf, np.inf, np.inf, np.inf))
    R = np.array(rows)
    offset = np.hypot(R[:, 1] - R[:, 3], R[:, 2] - R[:, 4])
    margin = R[:, 5]
    trial = Trial(
        robot=scene.name,
        motion=motion,
        strategy=strategy,
        duration=T,
        rotation_deg=float(np.degrees(np.nanmax(R[:, 6]))),
        zmp_offset_max_mm=float(1e3 * np.nanmax(offset)) if np.isfinite(offset).any() else math.inf,
        zmp_offset_rms_mm=float(1e3 * np.sqrt(np.nanmean(offset**2))) if np.isfinite(offset).any() else math.inf,
        angular_part_max_mm=float(1e3 * R[:, 7].max()),
        margin_min_mm=float(1e3 * margin.min()),
        tracking_error_mm=float(1e3 * R[:, 8].max()),
        min_leg_sv_mm=1e3 * min_sv,
        stable=bool(not diverged and margin.min() > 0 and R[:, 8].max() < TRACK_TOL * scene.s),
    )
    extra = {"rows": R, "polygon": poly} if trace else {}
    return trial, extra


def fastest_stable(scene: Scene, motion: str, strategy: str, sweep: list[Trial]) -> float:
    """Shortest stable duration: bracket from the sweep, then bisect on log T."""
    mine = sorted((t for t in sweep if t.motion == motion and t.strategy == strategy), key=lambda t: -t.duration)
    hi = None  # slowest known-unstable below a stable one
    lo_stable = None
    for t in mine:
        if t.stable:
            lo_stable = t.duration
        else:
            hi = t.duration
            break
    if lo_stable is None:
        return math.nan
    if hi is None:
        hi = T_MIN * math.sqrt(scene.s)
        if run_trial(scene, motion, strategy, hi)[0].stable:
            return hi
    good, bad = lo_stable, hi
    for _ in range(BISECTIONS):
        mid = math.sqrt(good * bad)
        if run_trial(scene, motion, strategy, mid)[0].stable:
            good = mid
        else:
            bad = mid
    return good


# ----------------------------------------------------------------------------- crawl
def crawl_quadruped(name: str) -> Quadruped:
    """The robot of the crawls (LittleDog at its crawl body height)."""
    return littledog_quadruped() if name == "littledog" else load_quadruped(name)


def run_crawls(out: Path, quad: Quadruped, seeds: list[int], cycles_rough: int, draw: bool) -> list[dict[str, Any]]:
    """The flat crawl and one rough crawl per seed; the replays of the flat and the first successful rough one."""
    results = []
    cases: list[tuple[str, int, int]] = [("flat", 0, FLAT_CYCLES)] + [("rough", seed, cycles_rough) for seed in seeds]
    written_rough = False
    drawer = robot_drawer(quad.robot, MAX_TRIANGLES) if draw else None
    for kind, seed, cycles in cases:
        terrain = crawl_terrain(quad, kind, seed)
        summary, res = run_crawl(quad, terrain, kind=kind, seed=seed, cycles=cycles)
        entry: dict[str, Any] = summary.as_dict()
        entry.update(
            zmp_offset_max_mm=1e3 * float(np.nanmax(np.linalg.norm(res.zmp - res.com[:, :2], axis=1)))
            if len(res.zmp)
            else math.nan,
            swing_clearance_min_mm=1e3 * res.min_swing_clearance,
            footholds=res.footholds.round(4).tolist(),
        )
        if kind == "flat" or (not written_rough and summary.success):
            path = write_crawl_rrd(
                out / f"crawl_{quad.name}_{kind}.rrd", quad.robot, terrain, res, every=10, robot_drawer=drawer
            )
            entry["rrd"] = path.name
            entry["_result"] = res
            entry["_terrain"] = terrain
            written_rough = written_rough or kind == "rough"
        results.append(entry)
        print(f"  crawl {quad.name} {kind} {seed}: {'ok' if summary.success else summary.failure}", flush=True)
    return results


def terrain_timing(quad: Quadruped, seed: int) -> dict[str, Any]:
    """Time per robot-terrain check, height field vs boxes, on the configurations of a rough crawl (LittleDog)."""
    terrain = crawl_terrain(quad, "rough", seed)
    _, res = run_crawl(quad, terrain, kind="rough", seed=seed, cycles=2)
    ctl = QuadrupedController(quad.robot, quad.foot_frames, joint_guess=quad.joint_guess)
    picks = np.linspace(0, len(res.q) - 1, TIMING_SAMPLES).astype(int)
    qs = res.q[picks]
    zone = CrawlOptions.for_robot(quad.leg_length, float(ctl.com(quad.standing)[2])).foot_zone
    out: dict[str, Any] = {"robot": quad.name, "seed": seed, "samples": len(qs)}
    answers = {}
    reps = ("heightfield", "boxes")
    checkers = {rep: TerrainChecker(quad.robot, ctl, terrain, zone, rep) for rep in reps}
    best = dict.fromkeys(reps, math.inf)
    for rep in reps:
        checkers[rep].collides(qs[0], None)  # build the coal objects before timing
        raw = TerrainChecker(quad.robot, ctl, terrain, 0.0, rep)
        answers[rep] = [raw.collides(q, None) for q in qs]
    for _ in range(TIMING_REPEATS):  # interleaved, so that a change of load hits both
        for rep in reps:
            t0 = time.perf_counter()
            for q in qs:
                checkers[rep].collides(q, None)
            best[rep] = min(best[rep], time.perf_counter() - t0)
    for rep in reps:
        out[f"{rep}_ms"] = 1e3 * best[rep] / len(qs)
    out["raw_contacts"] = {rep: int(sum(a)) for rep, a in answers.items()}
    out["disagree"] = int(sum(a != b for a, b in zip(answers["heightfield"], answers["boxes"], strict=True)))
    nboxes = len(terrain.coal_boxes()[0])
    out["boxes"] = nboxes
    out["blocks"] = int(terrain.heights.size)
    return out


# ----------------------------------------------------------------------------- report
def _fmt(x: float | None, nd: int = 1) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


COLORS = {"pinv": "tab:gray", "centering": "tab:orange", "single_leg": "tab:blue"}


def plots(out: Path, robot: str, sweep: list[Trial], traces: dict, crawls: list[dict]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    fig, axes = plt.subplots(3, len(MOTIONS), figsize=(4.2 * len(MOTIONS), 9), sharex=True)
    for j, motion in enumerate(MOTIONS):
        for strategy in STRATEGIES:
            ts = sorted((t for t in sweep if t.motion == motion and t.strategy == strategy), key=lambda t: t.duration)
            x = [1 / t.duration for t in ts]
            axes[0, j].plot(x, [t.zmp_offset_max_mm for t in ts], "o-", color=COLORS[strategy], label=strategy)
            axes[1, j].plot(x, [t.margin_min_mm for t in ts], "o-", color=COLORS[strategy])
            axes[2, j].plot(x, [t.rotation_deg for t in ts], "o-", color=COLORS[strategy])
        axes[0, j].set_title(f"{robot}: {motion}")
        axes[1, j].axhline(0.0, color="k", lw=0.8)
        axes[2, j].set_xlabel("speed 1/T [1/s]")
    axes[0, 0].set_ylabel("max |ZMP − COM proj.| [mm]")
    axes[1, 0].set_ylabel("min ZMP margin [mm]")
    axes[2, 0].set_ylabel("max body rotation [deg]")
    for ax in axes[0]:
        ax.set_yscale("log")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / f"speed_sweep_{robot}.png", dpi=100)
    plt.close(fig)
    files.append(f"speed_sweep_{robot}.png")

    if traces:
        fig, axes = plt.subplots(1, len(traces), figsize=(4.5 * len(traces), 4.2))
        axes = np.atleast_1d(axes)
        for ax, (title, per_strategy) in zip(axes, traces.items(), strict=True):
            poly = next(iter(per_strategy.values()))["polygon"]
            for strategy, extra in per_strategy.items():
                R = extra["rows"]
                ax.plot(1e3 * R[:, 1], 1e3 * R[:, 2], "-", color=COLORS[strategy], lw=1.2, label=f"ZMP {strategy}")
            ax.plot(1e3 * R[:, 3], 1e3 * R[:, 4], "k--", lw=1.0, label="COM projection")
            loop = np.vstack([poly, poly[:1]])
            ax.plot(1e3 * loop[:, 0], 1e3 * loop[:, 1], "g-", lw=1.5, label="support polygon")
            ax.set_aspect("equal")
            ax.set_title(title)
            ax.set_xlabel("x [mm]")
        axes[0].set_ylabel("y [mm]")
        axes[0].legend(fontsize=7, loc="lower left")
        fig.tight_layout()
        fig.savefig(out / "zmp_traces.png", dpi=100)
        plt.close(fig)
        files.append("zmp_traces.png")

    shown = [c for c in crawls if "_result" in c]
    if shown:
        fig, axes = plt.subplots(2, len(shown), figsize=(6 * len(shown), 7), squeeze=False)
        for j, c in enumerate(shown):
            res, terrain = c["_result"], c["_terrain"]
            ax = axes[0, j]
            x0, x1, y0, y1 = terrain.extent
            ax.imshow(1e3 * terrain.heights, origin="lower", extent=(x0, x1, y0, y1), cmap="copper", vmin=0)
            ax.plot(res.com[:, 0], res.com[:, 1], "r-", lw=1, label="COM")
            ax.plot(res.zmp[:, 0], res.zmp[:, 1], "b-", lw=0.6, alpha=0.7, label="ZMP")
            ax.plot(res.footholds[:, 0], res.footholds[:, 1], "g^", ms=5, label="footholds")
            ax.set_title(f"{robot}: crawl, {c['terrain']} {c['seed'] if c['terrain'] == 'rough' else ''} (mm)")
            ax.legend(fontsize=7)
            axes[1, j].plot(res.times, 1e3 * res.margin, "b-", lw=0.8)
            axes[1, j].axhline(0, color="k", lw=0.8)
            axes[1, j].set_xlabel("time [s]")
            axes[1, j].set_ylabel("ZMP margin [mm]")
        fig.tight_layout()
        fig.savefig(out / f"crawl_{robot}.png", dpi=100)
        plt.close(fig)
        files.append(f"crawl_{robot}.png")
    return files


def verdicts(sweep: list[Trial], fastest: dict, s: float) -> list[tuple]:
    """The thesis's claim per motion: single_leg's ZMP closer than centering's, and its fastest stable T shorter."""
    out = []
    for motion in MOTIONS:
        pairs = [
            (a, b)
            for a in sweep
            for b in sweep
            if a.motion == b.motion == motion
            and a.duration == b.duration
            and a.strategy == "single_leg"
            and b.strategy == "centering"
            and a.tracking_error_mm < TRACK_TOL * s * 1e3
        ]
        closer = sum(a.zmp_offset_max_mm < b.zmp_offset_max_mm for a, b in pairs)
        f_s, f_c = fastest[motion]["single_leg"], fastest[motion]["centering"]
        faster = math.isfinite(f_s) and (not math.isfinite(f_c) or f_s < f_c)
        ratio = f_c / f_s if math.isfinite(f_s) and math.isfinite(f_c) else math.nan
        if closer == len(pairs) and faster and ratio > 1.05:
            holds = "yes"
        elif closer == len(pairs) and (faster or ratio >= 0.95):
            holds = "marginal (within 5 %)"
        else:
            holds = "no"
        out.append((motion, closer, len(pairs), f_s, f_c, ratio, holds))
    return out


def report(out: Path, per_robot: dict[str, dict], timing: dict | None, files: list[str], args: Any, secs: float) -> str:
    machine = machine_info()
    cmd = "python benchmarks/quadruped_redundancy.py" + (" --quick" if args.quick else "")
    if args.robots != list(ROBOTS):
        cmd += " --robots " + " ".join(args.robots)
    if args.dev:
        cmd += " --dev"
    lines = [
        "# E4: quadruped whole-body control — redundancy resolution and the ZMP, per robot",
        "",
        f"Generated by `{cmd}` in {secs:.0f} s on {machine['host']} ({machine['cpu']}, {machine['cores']} cores, "
        f"{machine['memory']}; {machine['os']}; Python {platform.python_version()}, pin {machine['pin']}, "
        f"coal {machine['coal']}). Do not edit.",
        "",
        "Robots (loaded by the rules of `ompl_taskspace.locomotion.quadruped.quadrupeds`; s = L / 0.187 m scales "
        "every length of the motions and the gait, sqrt(s) every duration):",
        "",
        "| robot | feet | foot radius [mm] | leg length L [mm] | s | mass [kg] | standing posture |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in per_robot.items():
        q = r["quadruped"]
        lines.append(
            f"| {name} | {', '.join(q.foot_frames)} | {1e3 * q.foot_radius:.1f} | {1e3 * q.leg_length:.0f} | "
            f"{r['s']:.2f} | {r['mass']:.2f} | {q.posture_source} |"
        )
    lines += [
        "",
        f"Settings: control step {DT * 1e3:.0f} ms (acceleration level, semi-implicit Euler), {HOLD}·sqrt(s) s hold "
        f"after each motion, swing step {STEP * 1e3:.0f}·s mm with {APEX * 1e3:.0f}·s mm lift, stable = ZMP inside the "
        f"support polygon throughout and tracking error < {TRACK_TOL * 1e3:.0f}·s mm; gains "
        f"{json.dumps({k: v for k, v in asdict(QuadrupedControllerOptions()).items() if k != 'strategy'})} "
        "(the same for every robot).",
        "",
        "## Fastest stable motion per robot (shortest duration T [s], by bisection; T / sqrt(s) in brackets)",
        "",
        "| robot | motion | " + " | ".join(STRATEGIES) + " |",
        "|---|---|" + "---|" * len(STRATEGIES),
    ]
    for name, r in per_robot.items():
        for motion in MOTIONS:
            cells = [
                f"{_fmt(r['fastest'][motion][st], 3)} ({_fmt(r['fastest'][motion][st] / math.sqrt(r['s']), 3)})"
                for st in STRATEGIES
            ]
            lines.append(f"| {name} | {motion} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## The thesis's claim, per robot",
        "",
        "Claim (thesis ch. 3): with the single-leg null-space method the ZMP follows the COM projection more "
        "closely than with workspace centering, and faster motions stay stable. 'closer at' counts the sweep "
        "speeds where single_leg's largest ZMP offset is below centering's (single_leg tracked); speed-up = "
        "fastest centering T / fastest single_leg T.",
        "",
        "| robot | motion | single_leg ZMP closer at | fastest single_leg [s] | fastest centering [s] | speed-up | holds |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in per_robot.items():
        for motion, closer, n, f_s, f_c, ratio, holds in r["verdicts"]:
            lines.append(
                f"| {name} | {motion} | {closer}/{n} speeds | {_fmt(f_s, 3)} | {_fmt(f_c, 3)} | {_fmt(ratio, 2)}x | "
                f"{holds} |"
            )
    lines += [
        "",
        "Where a strategy has no stable motion (—), the speed sweep below shows why: 'leg sv' is the smallest "
        "singular value of any leg's foot Jacobian during the motion (near 0: a leg stretched straight, where the "
        "leg cannot move its foot further and the motion diverges).",
        "",
        "COM shift (four feet down): the ZMP offset is dominated by the COM's own acceleration, "
        "`(z_c / g) c_ddot`, the same for every strategy because the COM task has priority; the strategies differ "
        "only in the small angular-momentum part (the L part column of the sweep), so the single-leg method's "
        "advantage, where there is one, shows in the swing-leg motions, where the other strategies rotate the body "
        "to help the swing foot.",
        "",
        "## Crawl gait per robot (single_leg strategy)",
        "",
        f"Statically stable crawl, gait of `CrawlOptions.for_robot` (LittleDog: "
        f"{CrawlOptions().stride * 1e3:.0f} mm stride per cycle, {CrawlOptions().shift_time} s COM shifts, "
        f"{CrawlOptions().swing_time} s swings; lengths times s, times times sqrt(s)); terrain of `crawl_terrain`: "
        f"50·s mm blocks, rough ones up to {ROUGH_HEIGHT:.0%} of the leg length, {SMOOTHING} smoothing passes, flat "
        "until 0.15·s m ahead of the COM; coal collision checks of the robot against the terrain boxes every 5 "
        f"control steps; the replays draw the robot's visual meshes (its collision shapes when the visual "
        f"meshes have more than {MAX_TRIANGLES} triangles in all, for the file's size). Flat: {FLAT_CYCLES} cycles; rough: {args.rough_cycles} cycles on the "
        + ("**development**" if args.dev else "evaluation")
        + f" terrains, seeds {', '.join(map(str, args.seeds))} "
        + (
            "(the terrains where the gait settings were chosen: not the reported figures)."
            if args.dev
            else f"(disjoint from the development seeds {', '.join(map(str, DEV_SEEDS))}, where LittleDog's gait "
            "settings were chosen and the scaling rule was checked on Solo12)."
        ),
        "",
        "| robot | terrain | success on rough [95 % interval] |",
        "|---|---|---|",
    ]
    for name, r in per_robot.items():
        rough = [c for c in r["crawls"] if c["terrain"] == "rough"]
        k = sum(c["success"] for c in rough)
        lo, hi = wilson_interval(k, len(rough)) if rough else (math.nan, math.nan)
        flat = next((c for c in r["crawls"] if c["terrain"] == "flat"), None)
        lines.append(f"| {name} | flat | {'yes' if flat and flat['success'] else 'no'} |")
        if rough:
            lines.append(f"| {name} | rough | {k}/{len(rough)} [{lo:.2f}, {hi:.2f}] |")
    lines += [
        "",
        "| robot | terrain | seed | cycles | success | distance [mm] | min ZMP margin [mm] | max ZMP−COM [mm] | "
        "collisions / checks | min swing clearance [mm] | track err [mm] | check [ms] | time [s] | replay |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in per_robot.items():
        for c in r["crawls"]:
            ok = "yes" if c["success"] else f"no: {c['failure']}"
            lines.append(
                f"| {name} | {c['terrain']} | {c['seed'] if c['terrain'] == 'rough' else ''} | {c['cycles']} | {ok} | "
                f"{1e3 * c['distance']:.0f} | {_fmt(1e3 * c['min_zmp_margin'])} | {_fmt(c['zmp_offset_max_mm'])} | "
                f"{c['collisions']} / {c['checks']} | {_fmt(c['swing_clearance_min_mm'])} | "
                f"{1e3 * c['max_tracking_error']:.2f} | {c['collision_ms']:.2f} | {c['seconds']:.1f} | "
                f"{c.get('rrd', '')} |"
            )
    lines += [
        "",
        "## Speed sweep per robot",
        "",
        "rot = largest body rotation [deg]; ZMP off = largest / RMS |ZMP − COM projection| [mm]; L part = largest "
        "part of that offset due to the angular-momentum rate [mm]; margin = smallest ZMP margin in the support "
        "polygon [mm] (negative: outside, the robot tips); err = largest task tracking error [mm]; leg sv = smallest "
        "leg singular value [mm/rad]; — = the motion diverged.",
        "",
        "| robot | motion | T [s] | strategy | rot | ZMP off max | ZMP off RMS | L part | margin | err | leg sv | stable |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in per_robot.items():
        for t in sorted(r["sweep"], key=lambda t: (MOTIONS.index(t.motion), -t.duration, STRATEGIES.index(t.strategy))):
            lines.append(
                f"| {name} | {t.motion} | {t.duration:.3f} | {t.strategy} | {_fmt(t.rotation_deg, 2)} | "
                f"{_fmt(t.zmp_offset_max_mm)} | {_fmt(t.zmp_offset_rms_mm)} | {_fmt(t.angular_part_max_mm)} | "
                f"{_fmt(t.margin_min_mm)} | {_fmt(t.tracking_error_mm, 2)} | {_fmt(t.min_leg_sv_mm)} | "
                f"{'yes' if t.stable else 'no'} |"
            )
    if timing:
        ratio = timing["heightfield_ms"] / timing["boxes_ms"]
        lines += [
            "",
            "## Terrain representation: height field vs boxes (LittleDog)",
            "",
            "coal does not collide meshes (`BV_OBBRSS`) with height fields (`HF_OBB`), so the terrain is given to coal "
            "as boxes (a ground slab and one box per run of equal blocks along a row, with an AABB broad phase); "
            f"LittleDog (primitive geometry) can use both. Time per robot-terrain check (best of {TIMING_REPEATS} "
            f"passes over {timing['samples']} configurations of a 2-cycle rough crawl, seed {timing['seed']}, feet "
            "filtered as in the crawl), both measured in this run:",
            "",
            "| representation | coal objects | time per check [ms] |",
            "|---|---|---|",
            f"| height field (2.5 mm samples) | 1 | {timing['heightfield_ms']:.3f} |",
            f"| boxes | {timing['boxes']} (for {timing['blocks']} blocks) | {timing['boxes_ms']:.3f} |",
            "",
            f"Height field / boxes: {ratio:.2f}x. Configurations in contact with the terrain when every contact counts "
            f"(no foot filter): height field {timing['raw_contacts']['heightfield']}, boxes "
            f"{timing['raw_contacts']['boxes']}; they disagree on {timing['disagree']} of {timing['samples']} (the "
            "height field's block edges are ramps one sample wide). coal 3.0 reports the height field's contact "
            "points in the height field's frame, some far from both geometries, so the crawl's foot filter is "
            "reliable on the boxes only.",
        ]
    lines += ["", "Figures: " + ", ".join(f"[{f}]({f})" for f in files), ""]
    text = "\n".join(lines)
    (out / "README.md").write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer speeds, one rough terrain, short crawls")
    parser.add_argument("--out", type=Path, default=OUT, help="output directory (--dev: its development/ folder)")
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), help=f"robots (default {' '.join(ROBOTS)})")
    parser.add_argument("--seeds", type=int, nargs="*", default=None, help="rough-terrain seeds (default EVAL_SEEDS)")
    parser.add_argument("--dev", action="store_true", help="crawl on the development terrains DEV_SEEDS")
    parser.add_argument("--no-crawl", action="store_true", help="skip the crawl gait")
    args = parser.parse_args(argv)
    if args.seeds is None:
        chosen = DEV_SEEDS if args.dev else EVAL_SEEDS
        args.seeds = list(chosen[:1] if args.quick else chosen)
    args.rough_cycles = 2 if args.quick else ROUGH_CYCLES
    out: Path = args.out if args.out != OUT or not args.dev else OUT / "development"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    per_robot: dict[str, dict] = {}
    files: list[str] = []
    timing = None
    for name in args.robots:
        quad = littledog_quadruped(NOMINAL_BODY_HEIGHT) if name == "littledog" else load_quadruped(name)
        scene = Scene(quad)
        durations = [T * math.sqrt(scene.s) for T in (QUICK_DURATIONS if args.quick else DURATIONS)]
        sweep = [run_trial(scene, m, st, T)[0] for m in MOTIONS for st in STRATEGIES for T in durations]
        print(f"{name}: speed sweep, {len(sweep)} trials, after {time.perf_counter() - t0:.0f} s", flush=True)
        fastest = {m: {st: fastest_stable(scene, m, st, sweep) for st in STRATEGIES} for m in MOTIONS}
        print(f"{name}: fastest stable motions after {time.perf_counter() - t0:.0f} s", flush=True)
        traces = {}
        if name == "littledog":
            for motion in ("swing_hind", "com_shift"):
                T = 0.13 if motion != "com_shift" else 0.25
                traces[f"{motion}, T = {T} s"] = {
                    st: run_trial(scene, motion, st, T, trace=True)[1] for st in STRATEGIES
                }
        crawls: list[dict[str, Any]] = []
        if not args.no_crawl:
            cq = crawl_quadruped(name)
            crawls = run_crawls(out, cq, args.seeds, args.rough_cycles, draw=name != "littledog")
            if name == "littledog" and not args.dev:
                timing = terrain_timing(cq, DEV_SEEDS[0])
            print(f"{name}: crawls done after {time.perf_counter() - t0:.0f} s", flush=True)
        files += plots(out, name, sweep, traces, crawls)
        mass = float(pin.computeTotalMass(quad.robot.model))
        per_robot[name] = {
            "quadruped": quad,
            "s": scene.s,
            "mass": mass,
            "sweep": sweep,
            "fastest": fastest,
            "crawls": crawls,
            "verdicts": verdicts(sweep, fastest, scene.s),
        }
    secs = time.perf_counter() - t0
    text = report(out, per_robot, timing, files, args, secs)
    raw = {
        "settings": {"dt": DT, "hold": HOLD, "step": STEP, "apex": APEX, "track_tol": TRACK_TOL, "quick": args.quick},
        "machine": machine_info(),
        "seeds": {"rough": args.seeds, "development": list(DEV_SEEDS), "evaluation": list(EVAL_SEEDS)},
        "robots": {
            name: {
                "foot_frames": list(r["quadruped"].foot_frames),
                "foot_radius": r["quadruped"].foot_radius,
                "leg_length": r["quadruped"].leg_length,
                "scale": r["s"],
                "posture": r["quadruped"].posture_source,
                "sweep": [asdict(t) for t in r["sweep"]],
                "fastest": r["fastest"],
                "crawls": [{k: v for k, v in c.items() if not k.startswith("_")} for c in r["crawls"]],
            }
            for name, r in per_robot.items()
        },
        "terrain_timing": timing,
    }
    (out / "results.json").write_text(json.dumps(raw, indent=1))
    print(text[: text.index("## Crawl gait")] if "## Crawl gait" in text else text)
    print(f"wrote {out / 'README.md'}, {out / 'results.json'} and {', '.join(files)} in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
