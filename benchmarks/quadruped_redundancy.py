"""E4: whole-body task-space control of LittleDog, redundancy resolution compared by the ZMP.

Shkolnik's thesis ch. 3 (Shkolnik & Tedrake, ICRA 2007): "The ZMP is shown to more closely
follow the COM projection when minimizing body rotations through the null space, allowing the
robot to execute COM and swing-leg movements more precisely and more quickly without falling
over." This script measures that claim on the LittleDog model of
:mod:`ompl_taskspace.robots.littledog` with the three strategies of
:class:`~ompl_taskspace.controllers.quadruped.QuadrupedController`:

* ``pinv`` (minimum norm), ``centering`` (workspace-centering PD toward the nominal posture, the
  centre of each leg's workspace), ``single_leg`` (null-space projection of single-leg IK
  solutions, the thesis's method).

Motions (flat ground, acceleration-level control integrated with semi-implicit Euler at
``DT``; each motion of duration ``T`` is followed by ``HOLD`` seconds of holding still):

* ``com_shift``: four feet down, the COM moves from the standing position to the incentre of
  the triangle (front left, front right, back left) with a minimum-jerk profile;
* ``swing_hind``: three feet down (the COM at that triangle's incentre), the back-right foot
  steps ``STEP`` forward with ``APEX`` of lift (vertical lift-off and touch-down);
* ``swing_fore``: the same for the front-left foot, COM at the incentre of (FR, BL, BR).

Per trial: largest body rotation, largest and RMS |ZMP - COM projection|, the largest part of
that offset due to the angular-momentum rate (``|L_dot_xy| / f_z``), the smallest ZMP margin in
the support polygon, and the largest task tracking error. A trial is *stable* when the ZMP stays
inside the support polygon throughout (margin > 0) and the tasks are tracked within
``TRACK_TOL``. The fastest stable motion is found by bisection on ``T`` (log scale).

A statically stable crawl (:mod:`ompl_taskspace.locomotion.quadruped.crawl`) is executed with the ``single_leg``
strategy on flat ground and on rough block terrain (heights up to 40 % of the leg length) and
replayed in 3D (``.rrd``, open with ``rerun FILE``).

Run::

    python benchmarks/quadruped_redundancy.py            # a few minutes on 2 cores
    python benchmarks/quadruped_redundancy.py --quick    # smoke run (CI), about a minute

Outputs (generated, never hand-edited) go to ``benchmarks/results/quadruped/``: ``README.md``
(tables), ``results.json``, ``speed_sweep.png``, ``zmp_traces.png``, ``crawl.png``,
``crawl_flat.rrd``, ``crawl_rough.rrd``.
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

from ompl_taskspace.controllers.quadruped import (
    STRATEGIES,
    QuadrupedController,
    QuadrupedControllerOptions,
    TaskTargets,
)
from ompl_taskspace.core.exceptions import ControllerError
from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.crawl import (
    CrawlOptions,
    execute_crawl,
    incenter,
    swing_point,
    write_crawl_rrd,
)
from ompl_taskspace.locomotion.quadruped.zmp import compute_zmp, polygon_margin, support_polygon
from ompl_taskspace.robots.littledog import (
    FOOT_FRAMES,
    FOOT_RADIUS,
    JOINT_GUESS,
    LEG_LENGTH,
    LEGS,
    NOMINAL_BODY_HEIGHT,
    NOMINAL_FOOTHOLDS,
    make_littledog,
)

#: Control and integration step [s].
DT = 0.002
#: Holding time after each motion [s].
HOLD = 0.3
#: Swing step length and lift [m].
STEP, APEX = 0.05, 0.04
#: Tracking error above which a trial counts as not executed [m].
TRACK_TOL = 0.005
#: Durations of the speed sweep [s].
DURATIONS = (1.0, 0.6, 0.4, 0.3, 0.25, 0.2, 0.16, 0.13, 0.1, 0.08, 0.06)
QUICK_DURATIONS = (0.6, 0.3, 0.2, 0.13, 0.08)
#: Bisection bounds [s] and iterations for the fastest stable duration.
T_MIN, T_MAX, BISECTIONS = 0.03, 2.0, 7
MOTIONS = ("com_shift", "swing_hind", "swing_fore")
#: Rough terrain: block size [m], tallest block (40 % of the leg length) [m], smoothing passes.
BLOCK, MAX_BLOCK, SMOOTHING = 0.05, 0.4 * LEG_LENGTH, 2
CRAWL_BODY_HEIGHT = 0.12
OUT = Path(__file__).resolve().parent / "results" / "quadruped"

GUESS = {f"{leg}_foot": JOINT_GUESS[leg] for leg in LEGS}
SWING_FOOT = {"swing_hind": 3, "swing_fore": 0}


@dataclass
class Trial:
    """Metrics of one motion with one strategy (lengths [mm], angles [deg], time [s])."""

    motion: str
    strategy: str
    duration: float
    rotation_deg: float
    zmp_offset_max_mm: float
    zmp_offset_rms_mm: float
    angular_part_max_mm: float
    margin_min_mm: float
    tracking_error_mm: float
    stable: bool


class Scene:
    """The robot, its standing posture, and the start posture of every motion."""

    def __init__(self) -> None:
        self.robot = make_littledog()
        ctl = QuadrupedController(self.robot, FOOT_FRAMES, joint_guess=GUESS)
        self.q_stand = ctl.standing_configuration(
            np.array([0.0, 0.0, NOMINAL_BODY_HEIGHT]), np.eye(3), NOMINAL_FOOTHOLDS
        )
        self.starts = {"com_shift": self.q_stand}
        for motion, swing in SWING_FOOT.items():
            stance = [i for i in range(4) if i != swing]
            goal = incenter(NOMINAL_FOOTHOLDS[stance])
            base = np.array([0.0, 0.0, NOMINAL_BODY_HEIGHT])
            q = self.q_stand
            for _ in range(20):  # move the body until the COM is over the incentre
                base[:2] += goal - ctl.com(q)[:2]
                q = ctl.standing_configuration(base, np.eye(3), NOMINAL_FOOTHOLDS)
            self.starts[motion] = q

    def controller(self, strategy: str, motion: str) -> QuadrupedController:
        return QuadrupedController(
            self.robot,
            FOOT_FRAMES,
            QuadrupedControllerOptions(strategy=strategy),
            center=self.starts[motion],
            joint_guess=GUESS,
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
    ctl.set_contacts(q, [FOOT_FRAMES[i] for i in stance])
    poly = support_polygon(ctl.anchors[stance])
    c0 = ctl.com(q)
    p0 = ctl.foot_positions(q)[swing] if swing is not None else None
    if motion == "com_shift":
        d = np.r_[incenter(NOMINAL_FOOTHOLDS[[0, 1, 2]]) - c0[:2], 0.0]
    R0 = ctl.base_rotation(q)
    rows = []
    diverged = False
    n = int(round((T + HOLD) / DT))
    for k in range(n):
        t = k * DT
        if motion == "com_shift":
            s = min(t / T, 1.0)
            inside = t < T
            p = 10 * s**3 - 15 * s**4 + 6 * s**5
            dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / T if inside else 0.0
            ddp = (60 * s - 180 * s**2 + 120 * s**3) / T**2 if inside else 0.0
            targets = TaskTargets(com=c0 + p * d, com_velocity=dp * d, com_acceleration=ddp * d)
        else:
            assert p0 is not None  # a swing motion has a swing foot
            end = p0 + np.array([STEP, 0.0, 0.0])
            pos, vel, acc = swing_point(t, T, p0, end, p0[2] + APEX)
            targets = TaskTargets(com=c0, swing=pos, swing_velocity=vel, swing_acceleration=acc)
        try:
            a = ctl.resolve_acceleration(q, v, targets).command
        except (ControllerError, np.linalg.LinAlgError):
            diverged = True
            break
        z = compute_zmp(model, data, q, v, a, ground_height=0.0)
        err = float(np.linalg.norm(z.com - targets.com))
        if swing is not None:
            err = max(err, float(np.linalg.norm(ctl.foot_positions(q)[swing] - targets.swing)))
        rot = float(np.linalg.norm(pin.log3(R0.T @ ctl.base_rotation(q))))
        angular = float(np.linalg.norm(z.moment[:2]) / z.force[2]) if z.force[2] > 0 else math.inf
        rows.append((t, *z.point, *z.com[:2], polygon_margin(poly, z.point), rot, angular, err))
        v = v + a * DT
        q = pin.integrate(model, q, v * DT)
        if err > 0.05:  # lost: the legs went through a singularity; stop before the state diverges
            diverged = True
            break
    if diverged:
        rows.append((np.nan,) * 5 + (-np.inf, np.inf, np.inf, np.inf))
    R = np.array(rows)
    offset = np.hypot(R[:, 1] - R[:, 3], R[:, 2] - R[:, 4])
    margin = R[:, 5]
    trial = Trial(
        motion=motion,
        strategy=strategy,
        duration=T,
        rotation_deg=float(np.degrees(np.nanmax(R[:, 6]))),
        zmp_offset_max_mm=float(1e3 * np.nanmax(offset)) if np.isfinite(offset).any() else math.inf,
        zmp_offset_rms_mm=float(1e3 * np.sqrt(np.nanmean(offset**2))) if np.isfinite(offset).any() else math.inf,
        angular_part_max_mm=float(1e3 * R[:, 7].max()),
        margin_min_mm=float(1e3 * margin.min()),
        tracking_error_mm=float(1e3 * R[:, 8].max()),
        stable=bool(not diverged and margin.min() > 0 and R[:, 8].max() < TRACK_TOL),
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
        hi = T_MIN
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
def run_crawls(out: Path, seeds: list[int], cycles_rough: int) -> list[dict[str, Any]]:
    robot = make_littledog()
    ctl = QuadrupedController(robot, FOOT_FRAMES, joint_guess=GUESS)
    results = []
    cases: list[tuple[str, BlockTerrain, int]] = [("flat", BlockTerrain.flat(), 2)]
    for seed in seeds:
        terrain = BlockTerrain.random(
            np.random.default_rng(seed),
            block_size=BLOCK,
            max_height=MAX_BLOCK,
            smoothing=SMOOTHING,
            flat_until=0.15,
        )
        cases.append((f"rough (seed {seed})", terrain, cycles_rough))
    written_rough = False
    for name, terrain, cycles in cases:
        options = CrawlOptions(cycles=cycles)
        q0 = ctl.standing_configuration(np.array([0.0, 0.0, CRAWL_BODY_HEIGHT]), np.eye(3), NOMINAL_FOOTHOLDS)
        t0 = time.perf_counter()
        entry: dict[str, Any] = {"terrain": name, "cycles": cycles, "max_block_mm": 1e3 * float(terrain.heights.max())}
        try:
            res = execute_crawl(robot, FOOT_FRAMES, terrain, q0, options, foot_radius=FOOT_RADIUS, joint_guess=GUESS)
        except ControllerError as exc:
            entry.update(ok=False, error=str(exc), seconds=time.perf_counter() - t0)
            results.append(entry)
            continue
        entry.update(
            ok=bool(res.margin.min() > 0 and res.collisions == 0),
            error="",
            seconds=time.perf_counter() - t0,
            duration_s=float(res.times[-1]),
            advance_mm=1e3 * float(res.com[-1, 0] - res.com[0, 0]),
            margin_min_mm=1e3 * float(res.margin.min()),
            zmp_offset_max_mm=1e3 * float(np.nanmax(np.linalg.norm(res.zmp - res.com[:, :2], axis=1))),
            collisions=res.collisions,
            checks=res.checks,
            swing_clearance_min_mm=1e3 * res.min_swing_clearance,
            tracking_error_mm=1e3 * res.max_tracking_error,
            footholds=res.footholds.round(4).tolist(),
        )
        kind = "flat" if name == "flat" else "rough"
        if kind == "flat" or (not written_rough and entry["ok"]):
            path = write_crawl_rrd(out / f"crawl_{kind}.rrd", robot, terrain, res, every=10)
            entry["rrd"] = path.name
            entry["_result"] = res
            entry["_terrain"] = terrain
            written_rough = written_rough or kind == "rough"
        results.append(entry)
    return results


# ----------------------------------------------------------------------------- report
def _fmt(x: float, nd: int = 1) -> str:
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def plots(out: Path, sweep: list[Trial], traces: dict, crawls: list[dict]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    colors = {"pinv": "tab:gray", "centering": "tab:orange", "single_leg": "tab:blue"}
    fig, axes = plt.subplots(3, len(MOTIONS), figsize=(4.2 * len(MOTIONS), 9), sharex=True)
    for j, motion in enumerate(MOTIONS):
        for strategy in STRATEGIES:
            ts = sorted((t for t in sweep if t.motion == motion and t.strategy == strategy), key=lambda t: t.duration)
            x = [1 / t.duration for t in ts]
            axes[0, j].plot(x, [t.zmp_offset_max_mm for t in ts], "o-", color=colors[strategy], label=strategy)
            axes[1, j].plot(x, [t.margin_min_mm for t in ts], "o-", color=colors[strategy])
            axes[2, j].plot(x, [t.rotation_deg for t in ts], "o-", color=colors[strategy])
        axes[0, j].set_title(motion)
        axes[1, j].axhline(0.0, color="k", lw=0.8)
        axes[2, j].set_xlabel("speed 1/T [1/s]")
    axes[0, 0].set_ylabel("max |ZMP − COM proj.| [mm]")
    axes[1, 0].set_ylabel("min ZMP margin [mm]")
    axes[2, 0].set_ylabel("max body rotation [deg]")
    for ax in axes[0]:
        ax.set_yscale("log")
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(out / "speed_sweep.png", dpi=110)
    plt.close(fig)
    files.append("speed_sweep.png")

    if traces:
        fig, axes = plt.subplots(1, len(traces), figsize=(4.5 * len(traces), 4.2))
        axes = np.atleast_1d(axes)
        for ax, (title, per_strategy) in zip(axes, traces.items(), strict=True):
            poly = next(iter(per_strategy.values()))["polygon"]
            for strategy, extra in per_strategy.items():
                R = extra["rows"]
                ax.plot(1e3 * R[:, 1], 1e3 * R[:, 2], "-", color=colors[strategy], lw=1.2, label=f"ZMP {strategy}")
            ax.plot(1e3 * R[:, 3], 1e3 * R[:, 4], "k--", lw=1.0, label="COM projection")
            loop = np.vstack([poly, poly[:1]])
            ax.plot(1e3 * loop[:, 0], 1e3 * loop[:, 1], "g-", lw=1.5, label="support polygon")
            ax.set_aspect("equal")
            ax.set_title(title)
            ax.set_xlabel("x [mm]")
        axes[0].set_ylabel("y [mm]")
        axes[0].legend(fontsize=7, loc="lower left")
        fig.tight_layout()
        fig.savefig(out / "zmp_traces.png", dpi=110)
        plt.close(fig)
        files.append("zmp_traces.png")

    shown = [c for c in crawls if "_result" in c]
    if shown:
        fig, axes = plt.subplots(2, len(shown), figsize=(6 * len(shown), 7), squeeze=False)
        for j, c in enumerate(shown):
            res, terrain = c["_result"], c["_terrain"]
            ax = axes[0, j]
            x0, x1, y0, y1 = terrain.extent
            ax.imshow(
                1e3 * terrain.heights,
                origin="lower",
                extent=(x0, x1, y0, y1),
                cmap="copper",
                vmin=0,
                vmax=1e3 * MAX_BLOCK,
            )
            ax.plot(res.com[:, 0], res.com[:, 1], "r-", lw=1, label="COM")
            ax.plot(res.zmp[:, 0], res.zmp[:, 1], "b-", lw=0.6, alpha=0.7, label="ZMP")
            ax.plot(res.footholds[:, 0], res.footholds[:, 1], "g^", ms=5, label="footholds")
            ax.set_xlim(-0.2, 0.45)
            ax.set_ylim(-0.15, 0.15)
            ax.set_title(f"crawl, {c['terrain']} (block heights in mm)")
            ax.legend(fontsize=7)
            axes[1, j].plot(res.times, 1e3 * res.margin, "b-", lw=0.8)
            axes[1, j].axhline(0, color="k", lw=0.8)
            axes[1, j].set_xlabel("time [s]")
            axes[1, j].set_ylabel("ZMP margin [mm]")
        fig.tight_layout()
        fig.savefig(out / "crawl.png", dpi=110)
        plt.close(fig)
        files.append("crawl.png")
    return files


def report(
    out: Path,
    sweep: list[Trial],
    fastest: dict,
    crawls: list[dict],
    files: list[str],
    args: argparse.Namespace,
    secs: float,
) -> str:
    lines = [
        "# E4: LittleDog whole-body control — redundancy resolution and the ZMP",
        "",
        "Generated by `python benchmarks/quadruped_redundancy.py"
        + (" --quick" if args.quick else "")
        + f"` in {secs:.0f} s (Python {platform.python_version()}, pinocchio {pin.__version__}). Do not edit.",
        "",
        f"Settings: control step {DT * 1e3:.0f} ms (acceleration level, semi-implicit Euler), {HOLD} s hold after each "
        f"motion, swing step {STEP * 1e3:.0f} mm with {APEX * 1e3:.0f} mm lift, stable = ZMP inside the support "
        f"polygon throughout and tracking error < {TRACK_TOL * 1e3:.0f} mm; gains "
        f"{json.dumps({k: v for k, v in asdict(QuadrupedControllerOptions()).items() if k != 'strategy'})}.",
        "",
        "## Fastest stable motion (shortest duration T [s], by bisection)",
        "",
        "| motion | " + " | ".join(STRATEGIES) + " |",
        "|---|" + "---|" * len(STRATEGIES),
    ]
    for motion in MOTIONS:
        lines.append(f"| {motion} | " + " | ".join(_fmt(fastest[motion][s], 3) for s in STRATEGIES) + " |")
    lines += [
        "",
        "## Speed sweep",
        "",
        "rot = largest body rotation [deg]; ZMP off = largest / RMS |ZMP − COM projection| [mm]; "
        "L part = largest part of that offset due to the angular-momentum rate [mm]; margin = smallest ZMP margin in "
        "the support polygon [mm] (negative: outside, the robot tips); err = largest task tracking error [mm]; — = the motion diverged "
        "(a leg was driven through a singular, stretched configuration).",
        "",
        "| motion | T [s] | strategy | rot | ZMP off max | ZMP off RMS | L part | margin | err | stable |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in sorted(sweep, key=lambda t: (MOTIONS.index(t.motion), -t.duration, STRATEGIES.index(t.strategy))):
        lines.append(
            f"| {t.motion} | {t.duration:.2f} | {t.strategy} | {_fmt(t.rotation_deg, 2)} | {_fmt(t.zmp_offset_max_mm)} | "
            f"{_fmt(t.zmp_offset_rms_mm)} | {_fmt(t.angular_part_max_mm)} | {_fmt(t.margin_min_mm)} | "
            f"{_fmt(t.tracking_error_mm, 2)} | {'yes' if t.stable else 'no'} |"
        )
    # the thesis's claim, checked on the swing motions and on the COM shift separately
    verdicts = []
    for motion in MOTIONS:
        pairs = [
            (a, b)
            for a in sweep
            for b in sweep
            if a.motion == b.motion == motion
            and a.duration == b.duration
            and a.strategy == "single_leg"
            and b.strategy == "centering"
            and a.tracking_error_mm < TRACK_TOL * 1e3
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
        verdicts.append((motion, closer, len(pairs), f_s, f_c, ratio, holds))
    lines += ["", "## The thesis's claim", ""]
    lines.append(
        "Claim (thesis ch. 3): with the single-leg null-space method the ZMP follows the COM projection more "
        "closely than with workspace centering, and faster motions stay stable."
    )
    lines.append("")
    lines.append(
        "| motion | single_leg ZMP closer at | fastest single_leg [s] | fastest centering [s] | speed-up | holds |"
    )
    lines.append("|---|---|---|---|---|---|")
    for motion, closer, n, f_s, f_c, ratio, holds in verdicts:
        lines.append(
            f"| {motion} | {closer}/{n} speeds | {_fmt(f_s, 3)} | {_fmt(f_c, 3)} | {_fmt(ratio, 2)}x | {holds} |"
        )
    swing_holds = all(v[-1] == "yes" for v in verdicts if v[0] != "com_shift")
    lines += [
        "",
        f"**Swing-leg motions: the claim {'holds' if swing_holds else 'does not hold'}.** "
        + f"COM shift (four feet down): {verdicts[0][-1]}. There the ZMP offset is dominated by the COM's own "
        "acceleration, `(z_c / g) c_ddot`, which is the same for every strategy because the COM task has priority; "
        "the strategies differ only in the small angular-momentum part (the L part column), so the advantage of the "
        "single-leg method shows in the swing-leg motions, where the other strategies rotate the body to help the "
        "swing foot (whole-body involvement) and that rotation's angular-momentum rate moves the ZMP.",
        "",
        "## Crawl gait (single_leg strategy)",
        "",
        f"Statically stable crawl ({CrawlOptions().stride * 1e3:.0f} mm stride per cycle, "
        f"{CrawlOptions().shift_time} s COM shifts, {CrawlOptions().swing_time} s swings, body height "
        f"{CRAWL_BODY_HEIGHT * 1e3:.0f} mm); rough terrain: {BLOCK * 1e3:.0f} mm blocks up to "
        f"{MAX_BLOCK * 1e3:.0f} mm (40 % of the {LEG_LENGTH * 1e3:.0f} mm leg), {SMOOTHING} smoothing passes, flat "
        "before x = 0.15 m; footholds by the terrain cost of `ompl_taskspace.locomotion.quadruped.crawl`; coal collision checks of the "
        "robot against the terrain height field every 5 control steps.",
        "",
        "| terrain | cycles | ok | advance [mm] | min ZMP margin [mm] | max ZMP−COM [mm] | collisions / checks | "
        "min swing clearance [mm] | track err [mm] | replay |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in crawls:
        if c.get("error"):
            lines.append(f"| {c['terrain']} | {c['cycles']} | no: {c['error']} | | | | | | | |")
            continue
        lines.append(
            f"| {c['terrain']} | {c['cycles']} | {'yes' if c['ok'] else 'no'} | {c['advance_mm']:.0f} | "
            f"{c['margin_min_mm']:.1f} | {c['zmp_offset_max_mm']:.1f} | {c['collisions']} / {c['checks']} | "
            f"{c['swing_clearance_min_mm']:.1f} | {c['tracking_error_mm']:.2f} | {c.get('rrd', '')} |"
        )
    lines += ["", "Figures: " + ", ".join(f"[{f}]({f})" for f in files), ""]
    text = "\n".join(lines)
    (out / "README.md").write_text(text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer speeds, one rough terrain, short crawls")
    parser.add_argument("--out", type=Path, default=OUT, help="output directory")
    parser.add_argument("--seeds", type=int, nargs="*", default=None, help="rough-terrain seeds")
    parser.add_argument("--no-crawl", action="store_true", help="skip the crawl gait")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scene = Scene()
    durations = QUICK_DURATIONS if args.quick else DURATIONS
    sweep = [run_trial(scene, m, s, T)[0] for m in MOTIONS for s in STRATEGIES for T in durations]
    print(f"speed sweep: {len(sweep)} trials in {time.perf_counter() - t0:.0f} s", flush=True)
    fastest = {m: {s: fastest_stable(scene, m, s, sweep) for s in STRATEGIES} for m in MOTIONS}
    print(f"fastest stable motions found after {time.perf_counter() - t0:.0f} s", flush=True)
    traces = {}
    for motion in ("swing_hind", "com_shift"):
        T = 0.13 if motion != "com_shift" else 0.25
        traces[f"{motion}, T = {T} s"] = {s: run_trial(scene, motion, s, T, trace=True)[1] for s in STRATEGIES}
    crawls: list[dict[str, Any]] = []
    if not args.no_crawl:
        seeds = args.seeds if args.seeds is not None else ([7] if args.quick else [7, 8, 9, 10, 11])
        crawls = run_crawls(out, seeds, cycles_rough=2 if args.quick else 4)
        print(f"crawls done after {time.perf_counter() - t0:.0f} s", flush=True)
    files = plots(out, sweep, traces, crawls)
    secs = time.perf_counter() - t0
    text = report(out, sweep, fastest, crawls, files, args, secs)
    raw = {
        "settings": {"dt": DT, "hold": HOLD, "step": STEP, "apex": APEX, "track_tol": TRACK_TOL, "quick": args.quick},
        "sweep": [asdict(t) for t in sweep],
        "fastest": fastest,
        "crawls": [{k: v for k, v in c.items() if not k.startswith("_")} for c in crawls],
    }
    (out / "results.json").write_text(json.dumps(raw, indent=1))
    print(text.split("## Speed sweep")[0])
    print(text[text.index("## The thesis's claim") :])
    print(f"wrote {out / 'README.md'}, {out / 'results.json'} and {', '.join(files)} in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
