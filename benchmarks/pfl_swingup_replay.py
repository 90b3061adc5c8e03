"""Rerun replay of a TS-RRT+PFL swing-up with the centre-of-mass path (docs/experiments.md E3).

Plans one swing-up with ``tsrrt_pfl`` on the problem and planner settings of a benchmark config
(default ``pfl_swingup_n10.cfg``: the 10-link arm), and writes into ``benchmarks/results/replays/``
(never edit those files by hand)::

    python benchmarks/pfl_swingup_replay.py                      # 10 links, seed 1, up to 120 s
    python benchmarks/pfl_swingup_replay.py --config benchmarks/pfl_swingup_n5.cfg --seed 3
    rerun benchmarks/results/replays/pfl_swingup_n10.rrd

The ``.rrd`` shows the arm swinging up (every propagation step re-propagated through the
problem's dynamics), the centre of mass along the plan (``world/com_path``, a line in the arm's
plane), the COM of every search node of the tree
(``world/com_tree``), the planning-space tree (``task_space``: COM angle, hip angle, scaled COM
rate) and the torques; the ``info`` document lists the run (seed, time, nodes, rank margins).
If no exact plan is found within the time limit, the approximate one is replayed and the info
says so.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from ompl import util as ou

from ompl_taskspace.benchmark.spec import read_benchmark
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.replay import TreeSnapshot, write_rrd
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.com_task_space import PolarCom
from ompl_taskspace.trajectory import Trajectory

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "replays"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--config", default=str(HERE / "pfl_swingup_n10.cfg"), help="benchmark config to take settings from"
    )
    parser.add_argument("--seed", type=int, default=1, help="planner and OMPL seed")
    parser.add_argument("--time", type=float, default=120.0, help="time limit [s]")
    parser.add_argument("--out", default=None, help="output .rrd (default results/replays/<config name>.rrd)")
    args = parser.parse_args(argv)
    ou.RNG.setSeed(args.seed)
    ou.setLogLevel(ou.LOG_WARN)
    import rerun as rr

    spec = read_benchmark(args.config)
    overrides = dict(spec.experiments[0].overrides)
    problem = make_problem(spec.problem, overrides)
    entry = next(p for p in spec.planners if p.kind == "tsrrt_pfl")
    setup = make_setup(problem)
    planner = make_planner("tsrrt_pfl", setup, {**dict(entry.params), "seed": str(args.seed)})
    setup.setPlanner(planner)
    t0 = time.perf_counter()
    status = setup.solve(args.time)
    elapsed = time.perf_counter() - t0
    exact = setup.haveExactSolutionPath()
    if not setup.haveSolutionPath():
        print(f"no plan at all after {elapsed:.1f} s ({status})", file=sys.stderr)
        return 1
    trajectory = Trajectory.from_path(setup.getSolutionPath(), setup)
    times, states = trajectory.dense(problem.dynamics)
    polar = PolarCom.from_robot(problem.robot)
    n = problem.robot.n_dofs
    com = polar.com(states[:, :n])  # (u, w) in the arm's plane, pivot at the origin
    flip = np.array([1.0, -1.0])  # the replay's 2D world has its second axis pointing down
    mask = planner.search_node_mask()
    nodes = planner.X.view[mask]
    tree = TreeSnapshot(planner.X.view, planner.parent.view.astype(np.intp), task=planner.tree_task_points())
    stats = planner.progress()
    name = Path(args.config).stem
    out = Path(args.out) if args.out else OUT / f"{name}.rrd"
    path = write_rrd(
        out,
        problem,
        trajectory,
        tree=tree,
        extra={
            "world/com_path": rr.LineStrips2D([com * flip], radii=0.006, colors=[(230, 120, 20)]),
            "world/com_tree": rr.Points2D(polar.com(nodes[:, :n]) * flip, radii=0.004, colors=[(120, 120, 240)]),
            "run": {
                "config": str(Path(args.config).name),
                "seed": args.seed,
                "status": str(status),
                "exact": exact,
                "planning time [s]": round(elapsed, 2),
                "graph states": int(stats["graph states"]),
                "search nodes": int(stats["search nodes"]),
                "plan duration [s]": round(float(times[-1]), 3),
                "plan rank margin min": round(float(stats["plan rank margin min"]), 4),
                "plan rank margin median": round(float(stats["plan rank margin median"]), 4),
                "plan hbar margin min": round(float(stats["plan hbar margin min"]), 4),
                "plan saturated fraction": round(float(stats["plan saturated fraction"]), 3),
            },
        },
    )
    print(
        f"{'exact' if exact else 'APPROXIMATE'} plan after {elapsed:.1f} s ({int(stats['graph states'])} states, "
        f"{int(stats['search nodes'])} search nodes, {times[-1]:.2f} s of motion)"
    )
    print(f"replay: {path}  (rerun {path})")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise
    raise SystemExit(main())
