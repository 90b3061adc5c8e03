"""Rerun replays of RG-RRT swing-ups: the pendulum (phase portrait of the tree with its reachable
sets and samples, and the pendulum moving) and the acrobot.

The scenes and RG-RRT options are those of ``benchmarks/pendulum.cfg`` (at its tightest torque
limit, 0.5 N m) and ``benchmarks/acrobot.cfg``. Each replay shows, in the Rerun viewer:

* ``world/robot``: the robot following the plan (every propagation step), with the goal pose;
* ``state_space``: the phase portrait of the first two state coordinates ((theta, omega) for the
  pendulum, (q1, q2) for the acrobot): the tree's edges, every node's reachable points
  (``state_space/tree/reachable``), the samples RG-RRT tested, the path and the current state;
* ``controls``: the torque over time; ``info``: the problem, the options and the search's counters.

    python benchmarks/rgrrt_replays.py            # writes benchmarks/results/replays/*.rrd
    rerun benchmarks/results/replays/pendulum_rgrrt.rrd
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from ompl import util as ou

HERE = Path(__file__).resolve().parent
SCENES = {
    "pendulum": ("pendulum.cfg", {"torque_limit": "0.5"}, 7),
    "acrobot": ("acrobot.cfg", {}, 3),
}


def swings(omega: np.ndarray) -> int:
    """Half swings: sign changes of the angular velocity along the motion."""
    s = np.sign(omega[np.abs(omega) > 1e-9])
    return int(np.count_nonzero(s[1:] != s[:-1]))


def make_replay(name: str, out: Path, seed: int, seconds: float) -> Path:
    from rgrrt_overhead import read_scene  # type: ignore[import-not-found]  (same folder)

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.replay import TreeSnapshot, write_rrd
    from ompl_taskspace.setup import make_setup
    from ompl_taskspace.trajectory import Trajectory

    cfg, overrides, _ = SCENES[name]
    prob, params, options = read_scene(cfg, overrides)
    problem = make_problem(prob, params)
    ss = make_setup(problem)
    planner = make_planner("rgrrt", ss, {**options, "seed": str(seed), "record_samples": "true"})
    ss.setPlanner(planner)
    ss.setup()
    ss.solve(seconds)
    if not ss.haveExactSolutionPath():
        print(f"{name}: no exact solution in {seconds:g} s (seed {seed}); replaying the approximate one")
    traj = Trajectory.from_path(ss.getSolutionPath(), ss)
    times, dense = traj.dense(problem.dynamics)
    n = problem.layout.n_positions
    half_swings = swings(dense[:, n])
    tree = TreeSnapshot(planner.tree_states(), planner.tree_parents(), reachable=planner.reachable_sets())
    samples = np.array([s for s, *_ in planner.samples])
    st = planner.progress()
    extra = {
        "planner": "RGRRT (Shkolnik, Walter & Tedrake, ICRA 2009)",
        "options": ", ".join(f"{k} = {v}" for k, v in planner.parameters().items()),
        "seed": seed,
        "nodes": planner.tree_size,
        "samples tested": st["iterations"],
        "rejected samples": st["rejected samples"],
        "propagations": st["propagations"],
        "motion": f"{traj.duration:.2f} s, {len(traj)} controls, {half_swings} half swings of the first joint",
    }
    path = write_rrd(out / f"{name}_rgrrt.rrd", problem, traj, tree=tree, samples=samples, extra=extra)
    print(
        f"{name}: {planner.tree_size} nodes, {st['iterations']} samples ({st['rejected samples']} rejected), "
        f"motion {traj.duration:.2f} s with {half_swings} half swings -> {path}"
    )
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=HERE / "results" / "replays", help="output folder")
    ap.add_argument("--time", type=float, default=120.0, help="time limit per search [s]")
    ap.add_argument("--problems", default=",".join(SCENES), help="comma-separated subset of " + ", ".join(SCENES))
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)
    import sys

    sys.path.insert(0, str(HERE))
    for name in args.problems.split(","):
        make_replay(name, args.out, SCENES[name][2], args.time)
    print(f"open with: rerun {args.out}/<name>_rgrrt.rrd")
    return 0 if math.isfinite(args.time) else 1


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
