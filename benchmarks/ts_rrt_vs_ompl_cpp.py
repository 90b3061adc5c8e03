"""The package's TSRRT beside OMPL's own C++ geometric TSRRT, on the scenes where the C++ one solves (issue 33).

Issue 33's target: "Everywhere OMPL's C++ TSRRT solves (the open scene, the corridor at N <= 20), at least its
success rate, in a median time no more than 3x its own on this machine." OMPL's Python wheel has no TSRRT binding,
so the C++ planner runs in a small program of its own, ``benchmarks/ompl_cpp/`` (built here with CMake against
OMPL's C++ library, e.g. Debian's ``libompl-dev``; an optional benchmark tool, never needed by the package). This
script

* exports each scene from the package's problem as JSON (:func:`scene_of`: the chain's link lengths, base, joint
  bounds, capsule radius, start, obstacles as boxes and discs, the goal point and tolerance, self collision, the
  seed and time limit), the C++ program's input;
* runs, per scene, N and seed, the C++ TSRRT (``tsrrt_planar SCENE.json``) and the package's TSRRT (this script
  with ``--python-run``, one process per run: OMPL's RNG can be seeded only before it is first used), alternating
  which goes first from one seed to the next so that the machine's load falls on both;
* writes every run as one JSON line (``runs.jsonl``) and a generated report (``REPORT.md``): per scene and N the
  success of each planner with its Wilson 95 % interval, the median time (unsolved runs counted with the time they
  used) and the median CPU time, the ratio of the medians where both solve, and the target met or MISSED.

The scenes: OMPL's PlanarManipulator ``corridor`` (the package's built-in problem) at N = 10, 20, and the open
scene of ``benchmarks/ts_rrt_open_scene.cfg`` (the ``arm`` problem with two boxes, the goal behind one of them,
tolerance 0.01) at N = 10, 100, 500, 1500. Seeds 1-5 are a development set: the figures say where the planners
stand, they are not an evaluation; ``--seed-set evaluation`` marks a run on seeds no choice was made on (the report
says which).

    python benchmarks/ts_rrt_vs_ompl_cpp.py --seeds 1-5 --time 60 --out-dir benchmarks/results/ts_rrt_vs_ompl_cpp
    python benchmarks/ts_rrt_vs_ompl_cpp.py --report-only --out-dir benchmarks/results/ts_rrt_vs_ompl_cpp
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from results_md import emit, parse_seeds

from ompl_taskspace.benchmark.stats import format_rate
from ompl_taskspace.config import problem_overrides, read_config
from ompl_taskspace.core.exceptions import OmplTaskspaceError
from ompl_taskspace.core.problem import Problem
from ompl_taskspace.core.world import Obstacle, World

HERE = Path(__file__).resolve().parent
CPP_SOURCE = HERE / "ompl_cpp"
CPP_BUILD = CPP_SOURCE / "build"
CPP_BINARY = CPP_BUILD / "tsrrt_planar"
OPEN_SCENE_CFG = HERE / "ts_rrt_open_scene.cfg"
SCENE_FORMAT = "planar-chain-scene/1"
#: the target's largest ratio of the package's median time to the C++ TSRRT's
TIME_RATIO_TARGET = 3.0


class ToolError(OmplTaskspaceError):
    """The C++ tool cannot be built or run (the message names what is missing)."""


@dataclass(frozen=True)
class Scene:
    """One scene of the comparison: a problem name, its overrides (text values) and N.

    Args:
        label: The report's name of the scene.
        problem: The package's problem name.
        overrides: Problem parameter overrides, text values (``n_links`` excluded).
        n_links: The number of links N.
        world_box: OMPL's world box ``((x0, y0), (x1, y1))`` in the problem's base coordinates [m], clipping
            where task points are sampled (as OMPL's PlanarManipulator demo clips its reachable box); None: no box.
    """

    label: str
    problem: str
    overrides: tuple[tuple[str, str], ...]
    n_links: int
    world_box: tuple[tuple[float, float], tuple[float, float]] | None = None

    def __post_init__(self) -> None:
        if self.n_links < 1:
            raise ValueError(f"n_links must be >= 1, got {self.n_links}")

    def values(self) -> dict[str, str]:
        return {**dict(self.overrides), "n_links": str(self.n_links)}

    def build(self) -> Problem:
        from ompl_taskspace.problems import make_problem

        return make_problem(self.problem, self.values())


def open_scene_overrides(path: Path = OPEN_SCENE_CFG) -> tuple[str, tuple[tuple[str, str], ...]]:
    """The open scene's problem name and overrides from its config's ``[problem]`` (``n_links`` excluded)."""
    name, overrides, _ = problem_overrides(read_config(path))
    return name, tuple(sorted((k, v) for k, v in overrides.items() if k != "n_links"))


def corridor_world_box(n_links: int) -> tuple[tuple[float, float], tuple[float, float]]:
    """OMPL's world box ``[0, 1.25]^2`` of the corridor in the problem's base coordinates [m]."""
    from ompl_taskspace.problems.planar_manipulator import WORLD, corridor_geometry

    _, base_y, _ = corridor_geometry(n_links)
    return (0.0, -base_y), (WORLD, WORLD - base_y)


def default_scenes(open_ns: Sequence[int] = (10, 100, 500, 1500), corridor_ns: Sequence[int] = (10, 20)) -> list[Scene]:
    """The comparison's scenes: OMPL's corridor at ``corridor_ns`` and the open scene at ``open_ns``."""
    scenes = [Scene("corridor", "corridor", (), n, corridor_world_box(n)) for n in corridor_ns]
    name, overrides = open_scene_overrides()
    scenes += [Scene("open scene", name, overrides, n) for n in open_ns]
    return scenes


def scene_of(problem: Problem, seed: int, time_limit: float, world_box: Any = None) -> dict[str, Any]:
    """The C++ program's JSON scene (``benchmarks/ompl_cpp/tsrrt_planar.cpp``) of a planar-chain problem.

    Coordinates are the problem's (its chain's base frame). The task points are sampled in the chain's
    reachable box, base +- L, clipped by ``world_box`` when given.

    Raises:
        ToolError: The problem is not a kinematic planar chain with planar obstacles, bounded joints and an
            end-effector point goal.
    """
    chain = problem.robot.chain
    if chain is None or chain.plane != "xy" or not problem.world.all_planar:
        raise ToolError(f"{problem.name}: the C++ tool takes a planar chain in the xy plane with circle/rect obstacles")
    n = chain.n_links
    if problem.layout.dim != n or problem.layout.has_velocities:
        raise ToolError(f"{problem.name}: the C++ tool takes kinematic problems (the state is the joint angles)")
    goal = problem.goal
    center = getattr(goal, "center", None)
    radius = getattr(goal, "radius", None)
    if center is None or radius is None or len(center) != 2:
        raise ToolError(f"{problem.name}: the C++ tool takes an end-effector point goal with a radius")
    low = [float(v) for v in problem.layout.low[:n]]
    high = [float(v) for v in problem.layout.high[:n]]
    if problem.layout.angle_mask[:n].any() or not all(math.isfinite(v) for v in low + high):
        raise ToolError(f"{problem.name}: the C++ tool takes bounded joints, not continuous ones (joint_limit = inf)")
    obstacles: list[dict[str, Any]] = []
    for o in problem.world.obstacles:
        if o.kind == "rect":
            size = [float(o["su"]), float(o["sw"])]
            obstacles.append({"kind": "box", "centre": [float(o["u"]), float(o["w"])], "size": size, "yaw": o["yaw"]})
        else:
            obstacles.append({"kind": "disc", "centre": [float(o["u"]), float(o["w"])], "radius": float(o["r"])})
    base = [float(chain.base[0]), float(chain.base[1])]
    reach = chain.total_length
    t_low = [base[0] - reach, base[1] - reach]
    t_high = [base[0] + reach, base[1] + reach]
    if world_box is not None:
        (x0, y0), (x1, y1) = world_box
        t_low = [max(t_low[0], x0), max(t_low[1], y0)]
        t_high = [min(t_high[0], x1), min(t_high[1], y1)]
    return {
        "format": SCENE_FORMAT,
        "name": problem.name,
        "n_links": n,
        "link_lengths": [float(v) for v in chain.lengths],
        "base": base,
        "base_angle": float(chain.base_angle),
        "joint_lower": low,
        "joint_upper": high,
        "link_radius": float(problem.robot.link_radius),
        "start": [float(v) for v in problem.start[:n]],
        "obstacles": obstacles,
        "world_bounds": None,
        "task_bounds": {"low": t_low, "high": t_high},
        "goal": [float(center[0]), float(center[1])],
        "tolerance": float(radius),
        "self_collision": checks_self_collision(problem),
        "seed": int(seed),
        "time_limit": float(time_limit),
    }


def checks_self_collision(problem: Problem) -> bool:
    """Whether the problem's checker tests links against each other (what it does, not a parameter's default:
    ``self_collision`` left unset means on for N <= 200 in the arm problems).

    Raises:
        ToolError: The checker is of a kind this function does not know.
    """
    from ompl_taskspace.core.collision import CoalCollisionChecker, NoCollision, PlanarChainChecker

    checker = problem.checker
    if isinstance(checker, PlanarChainChecker):
        return bool(checker.self_collision)
    if isinstance(checker, CoalCollisionChecker):
        return checker.self_pairs > 0
    if isinstance(checker, NoCollision):
        return False
    raise ToolError(f"{problem.name}: cannot tell whether its checker {type(checker).__name__} tests self collision")


def scene_world(scene: dict[str, Any]) -> World:
    """The obstacles of a JSON scene as the package's :class:`World` (the inverse of :func:`scene_of`'s)."""
    obstacles = []
    for o in scene["obstacles"]:
        (u, w) = o["centre"]
        if o["kind"] == "box":
            su, sw = o["size"]
            params = {"u": float(u), "w": float(w), "su": float(su), "sw": float(sw), "yaw": float(o["yaw"])}
            obstacles.append(Obstacle("rect", params))
        else:
            obstacles.append(Obstacle("circle", {"u": float(u), "w": float(w), "r": float(o["radius"])}))
    return World(obstacles)


# ------------------------------------------------------------------------------------------------ the C++ tool
#: what a failed CMake configuration mentions -> what to install
_MISSING = (
    ("CMAKE_CXX_COMPILER", "no C++ compiler: install g++ (Debian/Ubuntu: build-essential)"),
    ("ompl", "CMake found no OMPL C++ library: install libompl-dev (Debian/Ubuntu) or build OMPL from source"),
    ("eigen3", "CMake found no Eigen 3: install libeigen3-dev"),
    ("boost", "CMake found no Boost: install libboost-dev"),
)


def build_cpp(source: Path = CPP_SOURCE, build: Path = CPP_BUILD) -> Path:
    """Configure (once) and build ``tsrrt_planar`` with CMake, one job, and return its path.

    The build step runs every time (a no-op when nothing changed), so an edited source is never run stale.

    Raises:
        ToolError: CMake, a C++ compiler, OMPL's C++ library, Eigen or Boost is missing (the message names what to
            install), or the build failed.
    """
    binary = build / "tsrrt_planar"
    if shutil.which("cmake") is None:
        raise ToolError("cmake is not installed: the C++ TSRRT needs cmake, a C++ compiler, libompl-dev, libeigen3-dev")
    steps = [["cmake", "--build", str(build), "-j1"]]
    if not (build / "CMakeCache.txt").exists():
        steps.insert(0, ["cmake", "-S", str(source), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release"])
    for cmd in steps:
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            text = f"{done.stdout}\n{done.stderr}"
            if cmd[1] == "-S":
                shutil.rmtree(build / "CMakeFiles", ignore_errors=True)
                (build / "CMakeCache.txt").unlink(missing_ok=True)  # configure again next time
                for key, advice in _MISSING:
                    if key.lower() in text.lower():
                        raise ToolError(f"{advice}, then rerun ('{' '.join(cmd)}' failed)")
            last = [ln for ln in text.strip().splitlines() if ln.strip()][-3:]
            raise ToolError(f"'{' '.join(cmd)}' failed: {' | '.join(last)}")
    if not binary.exists():
        raise ToolError(f"the build made no {binary}")
    return binary


def run_cpp(binary: Path, scene: dict[str, Any], timeout: float) -> dict[str, Any]:
    """One C++ TSRRT run on a JSON scene: its printed JSON object."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.json"
        path.write_text(json.dumps(scene))
        done = subprocess.run([str(binary), str(path)], capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0 or not done.stdout.strip():
        raise ToolError(f"tsrrt_planar exited {done.returncode}: {done.stderr.strip() or done.stdout.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def check_cpp(binary: Path, scene: dict[str, Any], states: list[list[float]]) -> dict[str, Any]:
    """The C++ program's validity and end effector of each state (``tsrrt_planar SCENE --check STATES``)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.json"
        path.write_text(json.dumps(scene))
        spath = Path(tmp) / "states.json"
        spath.write_text(json.dumps({"states": states}))
        done = subprocess.run([str(binary), str(path), "--check", str(spath)], capture_output=True, text=True)
    if done.returncode != 0:
        raise ToolError(f"tsrrt_planar --check exited {done.returncode}: {done.stderr.strip()}")
    return json.loads(done.stdout)


# ------------------------------------------------------------------------------------------- the package's side
def python_run(problem: str, values: dict[str, str], seed: int, time_limit: float) -> dict[str, Any]:
    """One run of the package's TSRRT (defaults) in this process, as :func:`ompl_taskspace.plan.plan` runs it,
    with the solve's wall-clock and CPU time. Call it once per process (OMPL's RNG is seeded here)."""
    from ompl import util as ou

    from ompl_taskspace.plan import tree_size
    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup

    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(int(seed))
    prob = make_problem(problem, values)
    setup = make_setup(prob)
    planner = make_planner("tsrrt", setup, {"seed": str(seed)})
    setup.setPlanner(planner)
    setup.setup()
    c0, t0 = time.process_time(), time.perf_counter()
    setup.solve(float(time_limit))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    counters = planner.progress()
    pdef = setup.getProblemDefinition()
    solved = bool(pdef.hasSolution())
    goal_distance = -1.0
    if solved:
        from ompl_taskspace.trajectory import Trajectory

        traj = Trajectory.from_path(setup.getSolutionPath(), setup)
        goal_distance = float(setup.goal.distance(traj.states[-1]))
    return {
        "planner": "tsrrt",
        "n_links": int(values["n_links"]),
        "seed": int(seed),
        "time_limit": float(time_limit),
        "solved": solved,
        "exact": bool(solved and pdef.hasExactSolution()),
        "time": wall,
        "cpu_time": cpu,
        "nodes": int(tree_size(setup, planner)),
        "goal_distance": goal_distance,
        "iterations": int(counters.get("iterations", 0)),
        "validity_checks": int(counters.get("collision checks", 0)),
        "controller_commands": int(counters.get("controller commands", 0)),
        "blocked_commands": int(counters.get("blocked commands", 0)),
    }


def run_python(scene: Scene, seed: int, time_limit: float, timeout: float) -> dict[str, Any]:
    """One run of the package's TSRRT in a process of its own (this script with ``--python-run``)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--python-run", scene.problem, json.dumps(scene.values())]
    cmd += ["--seed", str(seed), "--time", str(time_limit)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    if done.returncode != 0 or not lines:
        raise ToolError(f"the package's run exited {done.returncode}: {done.stderr.strip()[-400:]}")
    return json.loads(lines[-1])


# ------------------------------------------------------------------------------------------------------ report
def ratio_interval(a: Sequence[float], b: Sequence[float], resamples: int = 10000) -> tuple[float, float]:
    """Bootstrap 95 % interval of ``median(a) / median(b)``, each sample resampled on its own.

    Not paired: the same seed gives the two programs unrelated random streams, so a seed couples nothing. The
    percentiles 2.5 and 97.5 of the ratio over ``resamples`` resamplings (a fixed generator seed: the same runs
    give the same interval).
    """
    import numpy as np

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rng = np.random.default_rng(0)
    mx = np.median(x[rng.integers(0, len(x), (resamples, len(x)))], axis=1)
    my = np.median(y[rng.integers(0, len(y), (resamples, len(y)))], axis=1)
    lo, hi = np.percentile(mx / my, [2.5, 97.5])
    return float(lo), float(hi)


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def _fmt(x: float | None) -> str:
    if x is None:
        return "–"
    return f"{x:.0f}" if abs(x) >= 1000 else f"{x:.3g}"


def _seed_text(seeds: Sequence[int]) -> str:
    seeds = sorted(set(seeds))
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def report(runs: list[dict[str, Any]], command: str, seed_set: str = "development") -> str:
    """The generated report of ``runs`` (the lines of ``runs.jsonl``)."""
    keys: list[tuple[str, int]] = []
    for r in runs:
        if (r["scene"], r["n_links"]) not in keys:
            keys.append((r["scene"], r["n_links"]))
    loads = [r["load"] for r in runs if "load" in r]
    limits = sorted({r["time_limit"] for r in runs})
    lines = [
        "# The package's TSRRT beside OMPL's C++ TSRRT (issue 33)",
        "",
        "Generated by benchmarks/ts_rrt_vs_ompl_cpp.py from runs.jsonl. Do not edit: rerun the command to "
        "regenerate it.",
        "",
        "```bash",
        command,
        "```",
        "",
        "Target (issue 33): everywhere OMPL's C++ TSRRT solves, the package's TSRRT has at least its success rate, "
        f"in a median time no more than {TIME_RATIO_TARGET:g}x its own. Success is an exact solution within the "
        f"time limit ({', '.join(f'{t:g}' for t in limits)} s per run). Times are those of the solve alone, medians "
        "over all runs of a row, an unsolved run counted with the time it used. The machine is shared, so the "
        "verdict takes the CPU time of the solve (the process's CPU time, which the other work on the machine "
        "does not inflate); the wall-clock medians and their ratio are beside it. The ratio is the package's "
        "median over the C++ one's, where both solve at least once, with a bootstrap 95 % interval (each "
        "planner's runs resampled on its own, 10 000 times; a seed couples nothing between the two programs): "
        "the time part is met when the interval's upper end is at most "
        f"{TIME_RATIO_TARGET:g}, missed when its lower end is above, undecided when the interval holds "
        f"{TIME_RATIO_TARGET:g} (these seeds cannot tell). The success part compares the rates themselves. "
        "The C++ side is "
        "`benchmarks/ompl_cpp/tsrrt_planar` (OMPL "
        f"{', '.join(sorted({str(r.get('ompl_version')) for r in runs if r['planner'] == 'cpp'})) or '–'}"
        ", geometric TSRRT, default range and goal bias, its own task-space configuration and IK goal sampler); "
        "the package's is `tsrrt` with its defaults, one process per run, the two alternating.",
        "",
        f"Seeds {_seed_text([r['seed'] for r in runs])}: "
        + (
            "an EVALUATION seed set (no default or setting was chosen on it: the verdicts count). "
            if seed_set == "evaluation"
            else "a DEVELOPMENT seed set; these figures are not an evaluation. "
        )
        + "The machine (2 cores) was shared with other work: load average (1 min) over the runs "
        + (f"{min(loads):.1f}-{max(loads):.1f}" if loads else "not recorded")
        + ".",
        "",
        "| scene | N | C++ TSRRT exact | package TSRRT exact | C++ median CPU [s] | package median CPU [s] "
        "| ratio (CPU) [95 % interval] | C++ median wall [s] | package median wall [s] | ratio (wall) "
        "| C++ median nodes | package median nodes | target |",
        "|---|---:|---|---|---:|---:|---|---:|---:|---:|---:|---:|---|",
    ]
    verdicts = []
    for scene, n in keys:
        row = {
            p: [r for r in runs if r["scene"] == scene and r["n_links"] == n and r["planner"] == p]
            for p in ("cpp", "py")
        }
        c, p = row["cpp"], row["py"]
        cs, ps = sum(r["exact"] for r in c), sum(r["exact"] for r in p)
        cc, pc = _median([r["cpu_time"] for r in c]), _median([r["cpu_time"] for r in p])
        ct, pt = _median([r["time"] for r in c]), _median([r["time"] for r in p])
        ratio = pc / cc if (cs and ps and cc and pc is not None) else None
        wall_ratio = pt / ct if (cs and ps and ct and pt is not None) else None
        interval = None
        ratio_text = _fmt(ratio)
        if ratio is not None:
            interval = ratio_interval([r["cpu_time"] for r in p], [r["cpu_time"] for r in c])
            ratio_text = f"{_fmt(ratio)} [{_fmt(interval[0])}, {_fmt(interval[1])}]"
        if not c or not p:
            verdict = "incomplete"
        elif cs == 0:
            verdict = "n/a (C++ solves none)"
        elif ps / len(p) < cs / len(c):
            verdict = "MISSED (success)"
        elif interval is None or interval[0] > TIME_RATIO_TARGET:
            verdict = "MISSED (time)"
        elif interval[1] <= TIME_RATIO_TARGET:
            verdict = "met"
        else:
            verdict = f"undecided (the interval holds {TIME_RATIO_TARGET:g})"
        verdicts.append(verdict)
        lines.append(
            f"| {scene} | {n} | {cs}/{len(c)} {format_rate(cs, len(c))} | {ps}/{len(p)} {format_rate(ps, len(p))} "
            f"| {_fmt(cc)} | {_fmt(pc)} | {ratio_text} | {_fmt(ct)} | {_fmt(pt)} | {_fmt(wall_ratio)} "
            f"| {_fmt(_median([float(r['nodes']) for r in c]))} | {_fmt(_median([float(r['nodes']) for r in p]))} "
            f"| {verdict} |"
        )
    lines += [
        "",
        "Where the time goes (medians over a row's runs): TSRRT iterations (C++: one lift of a task-space sample "
        "or one goal sample each; the package: one sample each), CPU time per iteration, validity checks per "
        "iteration (C++: the states of each straight motion at OMPL's resolution and the goal sampler's; the "
        "package: one per propagation step).",
        "",
        "| scene | N | C++ iterations | package iterations | C++ CPU per iteration [us] "
        "| package CPU per iteration [us] | C++ checks per iteration | package checks per iteration |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for scene, n in keys:
        cells = []
        per_it, checks, its = {}, {}, {}
        for planner in ("cpp", "py"):
            rows = [r for r in runs if r["scene"] == scene and r["n_links"] == n and r["planner"] == planner]
            rows = [r for r in rows if r.get("iterations")]
            its[planner] = _median([float(r["iterations"]) for r in rows])
            per_it[planner] = _median([1e6 * r["cpu_time"] / r["iterations"] for r in rows])
            checks[planner] = _median([r["validity_checks"] / r["iterations"] for r in rows])
        cells = [its["cpp"], its["py"], per_it["cpp"], per_it["py"], checks["cpp"], checks["py"]]
        lines.append(f"| {scene} | {n} | " + " | ".join(_fmt(c) for c in cells) + " |")
    failed_py = [r for r in runs if r["planner"] == "py" and not r["exact"]]
    failed_cpp = [r for r in runs if r["planner"] == "cpp" and not r["exact"]]
    lines += [
        "",
        "Unsolved runs of the package's TSRRT, with its counters (blocked: controller commands whose first step "
        "was invalid, a share of all commands):",
        "",
        "| scene | N | seed | goal distance [m] | nodes | iterations | commands | blocked |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in failed_py:
        commands = r.get("controller_commands", 0)
        blocked = f"{100 * r.get('blocked_commands', 0) / commands:.0f}%" if commands else "–"
        lines.append(
            f"| {r['scene']} | {r['n_links']} | {r['seed']} | {r['goal_distance']:.3g} | {r['nodes']} "
            f"| {r.get('iterations', '–')} | {commands} | {blocked} |"
        )
    lines += [
        "",
        "Unsolved runs of the C++ TSRRT, with its counters (lifts that failed, a share of all lifts; goal samples "
        "without a valid lift in 200 tries):",
        "",
        "| scene | N | seed | goal distance [m] | nodes | iterations | failed lifts | failed goal samples |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in failed_cpp:
        lifts = r.get("lifts", 0)
        failed = f"{100 * r.get('lift_failures', 0) / lifts:.0f}%" if lifts else "–"
        lines.append(
            f"| {r['scene']} | {r['n_links']} | {r['seed']} | {r['goal_distance']:.3g} | {r['nodes']} "
            f"| {r.get('iterations', '–')} | {failed} | {r.get('goal_sample_failures', '–')} "
            f"of {r.get('goal_samples', '–')} |"
        )
    applicable = [v for v in verdicts if v != "incomplete" and not v.startswith("n/a")]
    lines += [
        "",
        f"Of the {len(applicable)} rows where the C++ TSRRT solves: target met in {verdicts.count('met')}, "
        f"missed in {sum(v.startswith('MISSED') for v in applicable)}, undecided in "
        f"{sum(v.startswith('undecided') for v in applicable)}.",
        "",
        "Every run (seed: exact, CPU time [s], nodes, goal distance [m]; `*` a path that failed its re-check):",
        "",
        "| scene | N | planner | runs |",
        "|---|---:|---|---|",
    ]
    for scene, n in keys:
        for planner, name in (("cpp", "C++ TSRRT"), ("py", "package TSRRT")):
            cells = []
            for r in sorted(
                (r for r in runs if r["scene"] == scene and r["n_links"] == n and r["planner"] == planner),
                key=lambda r: r["seed"],
            ):
                flag = "" if r.get("path_valid", True) or not r["solved"] else "*"
                cells.append(
                    f"{r['seed']}: {'yes' if r['exact'] else 'no'}{flag}, {r['cpu_time']:.3g}, {r['nodes']}, "
                    f"{r['goal_distance']:.3g}"
                )
            lines.append(f"| {scene} | {n} | {name} | {'; '.join(cells)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=parse_seeds, default=parse_seeds("1-5"), help="run seeds (default 1-5)")
    ap.add_argument("--large-seeds", type=parse_seeds, default=None, help="seeds at N = 1500 (default: --seeds)")
    ap.add_argument("--time", type=float, default=60.0, help="time limit per run [s]")
    ap.add_argument("--open-n", default="10,100,500,1500", help="N of the open scene")
    ap.add_argument("--corridor-n", default="10,20", help="N of the corridor")
    ap.add_argument("--out-dir", type=Path, default=HERE / "results" / "ts_rrt_vs_ompl_cpp")
    ap.add_argument("--report-only", action="store_true", help="regenerate REPORT.md from runs.jsonl")
    ap.add_argument(
        "--seed-set",
        choices=("development", "evaluation"),
        default="development",
        help="which set the seeds are (the report says it; default development)",
    )
    ap.add_argument("--python-run", nargs=2, metavar=("PROBLEM", "VALUES_JSON"), help=argparse.SUPPRESS)
    ap.add_argument("--seed", type=int, default=1, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.python_run:
        print(json.dumps(python_run(args.python_run[0], json.loads(args.python_run[1]), args.seed, args.time)))
        sys.stdout.flush()
        os._exit(0)  # nanobind's leak report at exit is noise here
    runs_path = args.out_dir / "runs.jsonl"
    argv_text = argv if argv is not None else sys.argv[1:]
    command = " ".join(["python", "benchmarks/ts_rrt_vs_ompl_cpp.py", *argv_text])
    if args.report_only:
        if not runs_path.exists():
            print(f"ts_rrt_vs_ompl_cpp: {runs_path}: no such file (run without --report-only first)", file=sys.stderr)
            return 1
        runs = [json.loads(ln) for ln in runs_path.read_text().splitlines() if ln.strip()]
        command = runs[0].get("command", command) if runs else command
        emit(report(runs, command, args.seed_set), args.out_dir / "REPORT.md")
        return 0
    try:
        binary = build_cpp()
        scenes = default_scenes(
            [int(v) for v in args.open_n.split(",") if v], [int(v) for v in args.corridor_n.split(",") if v]
        )
    except (ToolError, OmplTaskspaceError, ValueError) as exc:
        print(f"ts_rrt_vs_ompl_cpp: {exc}", file=sys.stderr)
        return 1
    args.out_dir.mkdir(parents=True, exist_ok=True)
    runs: list[dict[str, Any]] = []
    timeout = args.time * 3 + 120
    with runs_path.open("w") as log:
        for scene in scenes:
            problem = scene.build()
            seeds = args.large_seeds if (args.large_seeds and scene.n_links >= 1500) else args.seeds
            for k, seed in enumerate(seeds):
                order = ("cpp", "py") if k % 2 == 0 else ("py", "cpp")
                for planner in order:
                    load = os.getloadavg()[0]
                    try:
                        if planner == "cpp":
                            out = run_cpp(binary, scene_of(problem, seed, args.time, scene.world_box), timeout)
                        else:
                            out = run_python(scene, seed, args.time, timeout)
                    except (ToolError, subprocess.TimeoutExpired) as exc:
                        print(
                            f"ts_rrt_vs_ompl_cpp: {scene.label} N = {scene.n_links} seed {seed}: {exc}", file=sys.stderr
                        )
                        return 1
                    row = {**out, "scene": scene.label, "planner": planner, "load": load, "command": command}
                    row["n_links"], row["seed"], row["time_limit"] = scene.n_links, seed, args.time
                    runs.append(row)
                    log.write(json.dumps(row) + "\n")
                    log.flush()
                    print(
                        f"{scene.label} N={scene.n_links} seed={seed} {planner}: exact={out['exact']} "
                        f"time={out['time']:.3f} nodes={out['nodes']}",
                        file=sys.stderr,
                    )
    emit(report(runs, command, args.seed_set), args.out_dir / "REPORT.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
