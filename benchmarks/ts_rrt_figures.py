"""TS-RRT figures and replays: the thesis's coverage picture (N = 20) and a 1500-link plan.

Generates into ``benchmarks/results/`` (never edit those files by hand)::

    python benchmarks/ts_rrt_figures.py            # about a minute

* ``ts_rrt_coverage.png``: the end-effector positions of every tree node of TS-RRT and of OMPL's
  joint-space ``control::RRT`` on the 20-link arm, both grown to the same number of nodes
  (``--nodes``, default 2000) with the goal tolerance shrunk to 1e-6 m so that neither stops
  early (the thesis's coverage figure: the joint-space tree's hand positions stay bunched near
  the start, the task-space tree's spread over the reachable disc);
* ``ts_rrt_coverage_tsrrt_n20.rrd``, ``ts_rrt_coverage_rrt_n20.rrd``: the same two trees as Rerun
  replays (``rerun FILE.rrd``), tree edges drawn in the end-effector plane;
* ``ts_rrt_plan_n1500.rrd`` and ``ts_rrt_plan_n1500.png``: one TS-RRT plan of the 1500-link arm
  (the benchmark's problem and defaults, seed 0) with its tree.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from ompl_taskspace.core.problem import Problem
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.replay import TreeSnapshot, write_rrd
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.trajectory import Trajectory

HERE = Path(__file__).resolve().parent
OUT = HERE / "results"


def grow_tsrrt(problem: Problem, nodes: int, seed: int, limit: float) -> tuple[TreeSnapshot, float]:
    setup = make_setup(problem)
    planner = make_planner("tsrrt", setup, {"seed": seed})
    setup.setPlanner(planner)
    setup.setup()
    deadline = time.perf_counter() + limit
    ptc = ob.PlannerTerminationCondition(lambda: planner.tree_size >= nodes or time.perf_counter() > deadline)
    t0 = time.perf_counter()
    planner.solve(ptc)
    elapsed = time.perf_counter() - t0
    tree = TreeSnapshot(planner.X.view.copy(), planner.parent.view.copy(), planner.tree_task_points())
    return tree, elapsed


def grow_rrt(problem: Problem, nodes: int, limit: float) -> tuple[TreeSnapshot, float]:
    setup = make_setup(problem)
    si = setup.getSpaceInformation()
    planner = oc.RRT(si)
    setup.setPlanner(planner)
    setup.setup()
    seen = {"calls": 0, "nodes": 1}
    deadline = time.perf_counter() + limit

    def stop() -> bool:
        seen["calls"] += 1
        if seen["calls"] % 50 == 0:  # the tree size, from OMPL's planner data
            pd = ob.PlannerData(si)
            planner.getPlannerData(pd)
            seen["nodes"] = pd.numVertices()
        return seen["nodes"] >= nodes or time.perf_counter() > deadline

    t0 = time.perf_counter()
    planner.solve(ob.PlannerTerminationCondition(stop))
    elapsed = time.perf_counter() - t0
    pd = ob.PlannerData(si)
    planner.getPlannerData(pd)
    buf = Buffer(si.getStateSpace())
    m = pd.numVertices()
    states = np.array([buf.read(pd.getVertex(i).getState()).copy() for i in range(m)])
    parents = np.array([(pd.getIncomingEdges(i) or [-1])[0] for i in range(m)], dtype=np.intp)
    task = problem.task_space.project_batch(states)
    return TreeSnapshot(states, parents, task), elapsed


def draw_scene(ax: Any, problem: Problem) -> None:
    import matplotlib.pyplot as plt

    for c in problem.world.circles:
        ax.add_patch(plt.Circle(c[:2], c[2], color="0.55", zorder=1))
    for u, w, hu, hw, yaw in problem.world.rects:
        cs, sn = np.cos(yaw), np.sin(yaw)
        corners = np.array([[-hu, -hw], [hu, -hw], [hu, hw], [-hu, hw]]) @ np.array([[cs, sn], [-sn, cs]]) + [u, w]
        ax.add_patch(plt.Polygon(corners, color="0.55", zorder=1))
    goal = problem.goal
    ax.add_patch(plt.Circle(goal.center, 0.05, fill=False, color="tab:green", lw=1.5, zorder=4))
    reach = problem.robot.chain.total_length
    ax.add_patch(plt.Circle((0, 0), reach, fill=False, color="0.8", ls="--", lw=0.8, zorder=0))
    ax.set_xlim(-1.08, 1.08)
    ax.set_ylim(-1.08, 1.08)
    ax.set_aspect("equal")
    ax.set_xticks([-1, 0, 1])
    ax.set_yticks([-1, 0, 1])


def draw_tree(ax: Any, tree: TreeSnapshot, color: str, start: Any) -> None:
    from matplotlib.collections import LineCollection

    parent, child = tree.edges()
    y = tree.task
    assert y is not None
    ax.add_collection(LineCollection(np.stack((y[parent], y[child]), axis=1), colors=color, linewidths=0.3, alpha=0.5))
    ax.plot(y[:, 0], y[:, 1], ".", ms=1.6, color=color, zorder=3)
    ax.plot(*start, "k*", ms=8, zorder=5)


def coverage(out: Path, n: int, nodes: int, seed: int, limit: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = make_problem("arm", {"n_links": n, "goal_radius": 1e-6})
    shown = make_problem("arm", {"n_links": n})  # the benchmark's goal disc, for drawing
    ts_tree, ts_time = grow_tsrrt(problem, nodes, seed, limit)
    rrt_tree, rrt_time = grow_rrt(problem, nodes, limit)
    fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.9), constrained_layout=True)
    for ax, tree, label, color, secs in (
        (axes[0], rrt_tree, "OMPL control::RRT (joint space)", "tab:red", rrt_time),
        (axes[1], ts_tree, "TS-RRT (task-space Voronoi bias)", "tab:blue", ts_time),
    ):
        draw_scene(ax, shown)
        draw_tree(ax, tree, color, shown.task_space.project(shown.start))
        ax.set_title(f"{label}\n{len(tree)} nodes in {secs:.1f} s", fontsize=10)
    fig.suptitle(
        f"End-effector positions of the tree nodes, {n}-link arm (start: straight up, *; goal disc: green)", fontsize=11
    )
    png = out / "ts_rrt_coverage.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    files = [png]
    for name, tree in (("tsrrt", ts_tree), ("rrt", rrt_tree)):
        files.append(
            write_rrd(
                out / f"ts_rrt_coverage_{name}_n{n}.rrd",
                shown,
                None,
                tree=tree,
                app_id="ts_rrt_coverage",
                extra={"planner": name, "nodes": len(tree), "note": "goal tolerance 1e-6 m while growing"},
            )
        )
    return files


def plan(out: Path, n: int, seed: int, limit: float) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problem = make_problem("arm", {"n_links": n})
    setup = make_setup(problem)
    planner = make_planner("tsrrt", setup, {"seed": seed})
    setup.setPlanner(planner)
    t0 = time.perf_counter()
    setup.solve(limit)
    elapsed = time.perf_counter() - t0
    if not setup.haveExactSolutionPath():
        raise SystemExit(f"TS-RRT found no exact plan for N = {n} in {limit} s (seed {seed})")
    traj = Trajectory.from_path(setup.getSolutionPath(), setup)
    tree = TreeSnapshot(planner.X.view.copy(), planner.parent.view.copy(), planner.tree_task_points())
    rrd = write_rrd(
        out / f"ts_rrt_plan_n{n}.rrd",
        problem,
        traj,
        tree=tree,
        app_id="ts_rrt_plan",
        extra={"planner": "TSRRT", "seed": seed, "planning time [s]": round(elapsed, 3), "nodes": len(tree)},
    )
    fig, ax = plt.subplots(figsize=(5.2, 5.2), constrained_layout=True)
    draw_scene(ax, problem)
    draw_tree(ax, tree, "tab:blue", problem.task_space.project(problem.start))
    chain = problem.robot.chain
    picks = np.unique(np.linspace(0, len(traj.states) - 1, 7).round().astype(int))
    for k, i in enumerate(picks):
        pts = chain.points(traj.states[i][:n])
        ax.plot(pts[:, 0], pts[:, 1], "-", color=plt.cm.viridis(k / max(1, len(picks) - 1)), lw=1.2, zorder=4)
    ax.set_title(f"TS-RRT, {n}-link arm: {len(tree)} nodes, {elapsed:.2f} s (postures along the plan)", fontsize=9)
    png = out / f"ts_rrt_plan_n{n}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [rrd, png]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", type=int, default=2000, help="tree size of the coverage picture")
    ap.add_argument("--coverage-n", type=int, default=20)
    ap.add_argument("--plan-n", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time", type=float, default=120.0, help="time limit of each tree [s]")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(args.seed + 1)
    args.out.mkdir(parents=True, exist_ok=True)
    files = coverage(args.out, args.coverage_n, args.nodes, args.seed, args.time)
    files += plan(args.out, args.plan_n, args.seed, args.time)
    for f in files:
        print(f"wrote {f} ({f.stat().st_size / 1e6:.2f} MB)")
    sys.stdout.flush()
    os._exit(0)  # skip nanobind's leak report at interpreter exit


if __name__ == "__main__":
    raise SystemExit(main())
