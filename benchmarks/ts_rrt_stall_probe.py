"""Why TSRRT stalls on OMPL's corridor and constricted problems: where the hands are, what blocks (issue 33, round 6).

Grows one TSRRT tree on OMPL's corridor or constricted problem for a fixed number of termination
checks (a call budget: the same tree on any machine) and writes, in Markdown:

* what the iterations did: task-space extensions, configuration-space iterations, posture moves,
  rejected samples, and the nodes each kind of step added;
* where the tree's hands are, by region of the problem's geometry (for the corridor: the strip left
  of, under and right of the slot, the slot by height; for the constricted problem: the channel, the
  gap's column beside the plate, under, above and right of the plate);
* which link hit which obstacle in every blocked command (the problem's checker on the state of the
  command's first propagation step), by kind of step (an extension toward a goal sample or another
  sample, a posture move, a configuration-space step) and by the link's place in the chain
  (tenths of the chain from the base);
* how many of each kind of step were tried and how many added a node (the share of posture moves that
  succeed), the kinds of step that added the nodes on the path to the node nearest the goal (the
  solution's path when solved), and the shape of that node's chain: its total turning, how many links
  head back (toward the base's side, ``cos theta < 0``) and how often the heading reverses (U-turns)
  (issue 33, round 7: what a solved run does differently from an unsolved one);
* which way each node's chain first turned back (counterclockwise, clockwise, not at all), by region of its
  hand (issue 33, round 8: in OMPL's corridor the unsolved runs' hands came back along the floor, under the
  chain's own way out across the slot's entrance);
* the node nearest the goal: its chain drawn over the obstacles (a character map), and a *goal lift*
  from it: the default controller's commands toward the goal point, validity ignored, until the
  hand is within the goal's tolerance, and how many joints of the posture it ends in are inside an
  obstacle (the IK posture a configuration-space step toward the goal would aim at).

    python benchmarks/ts_rrt_stall_probe.py --problem constricted --n-links 100 --seed 1 --calls 8000 --out benchmarks/results/ts_rrt_stall_probe/constricted_100.md
"""

from __future__ import annotations

import argparse
import re
import shlex
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from results_md import emit

from ompl_taskspace.core.termination import call_count_condition
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.planar_manipulator import constricted_geometry, corridor_geometry
from ompl_taskspace.setup import make_setup

#: names of the problems' rectangles in the world's order (the boxes, then the four walls)
WALLS = ["left wall", "right wall", "floor", "ceiling"]
RECT_NAMES = {
    "corridor": ["left box", "right box", *WALLS],
    "constricted": ["lower channel wall", "upper channel wall", "plate", *WALLS],
}
#: the kinds of step a blocked command can belong to (a fold move is made in place of a posture move)
KINDS = ("goal extension", "extension", "posture move", "fold move", "configuration step")


def regions(problem: str, n: int) -> tuple[list[str], Any]:
    """The region names of ``problem`` and a function ``(Y (B, 2) base coordinates) -> region index (B,)``."""
    if problem == "corridor":
        boxes, base_y, _ = corridor_geometry(n)
        gap = boxes[0][2]
        x0, x1 = boxes[0][1], boxes[1][0]
        heights = [gap, 2 * gap, 3 * gap, 4 * gap, 6 * gap]
        names = ["strip left of the slot", "strip under the slot", "strip right of the slot"]
        names += [f"slot, y < {h:.3f} m" for h in heights] + ["slot, higher"]

        def which(Y: np.ndarray) -> np.ndarray:
            x, y = Y[:, 0], Y[:, 1] + base_y
            out = np.where(x < x0, 0, np.where(x <= x1, 1, 2))
            in_slot = (y >= gap) & (x >= x0) & (x <= x1)
            level = np.searchsorted(np.asarray(heights), y[in_slot], side="right")
            out[in_slot] = 3 + np.minimum(level - 1, len(heights))
            return out

        return names, which
    boxes, base_y, _ = constricted_geometry(n)
    end, plate = boxes[0][1], boxes[2]
    names = ["channel", "gap's column, below the plate", "gap's column, beside or above the plate"]
    names += ["under the plate", "above the plate", "right of the plate"]

    def which(Y: np.ndarray) -> np.ndarray:
        x, y = Y[:, 0], Y[:, 1] + base_y
        out = np.full(len(Y), 5)
        out[x > plate[1]] = 5
        under = (x >= plate[0]) & (x <= plate[1])
        out[under & (y < plate[2])] = 3
        out[under & (y > plate[3])] = 4
        column = (x >= end) & (x < plate[0])
        out[column & (y < plate[2])] = 1
        out[column & (y >= plate[2])] = 2
        out[x < end] = 0
        return out

    return names, which


class Recorder:
    """Wraps a TSRRT instance's steps to record what each blocked command hit and which steps added nodes."""

    def __init__(self, planner: Any, problem: Any) -> None:
        self.planner = planner
        self.problem = problem
        self.kind: list[str] = []
        self.blocked: Counter[tuple[str, int, str]] = Counter()
        self.added: Counter[str] = Counter()
        self.node_kind: list[str] = []  # the kind of step that added each node, by node index
        self.tried: Counter[str] = Counter()  # steps of each kind made
        self.grew: Counter[str] = Counter()  # ... of which added at least one node
        n = problem.robot.chain.n_links
        names = RECT_NAMES.get(problem.name, [])
        original_propagate = planner._propagate_while_valid
        original_add = planner._add_node

        def propagate(x: np.ndarray, u: np.ndarray, steps: int) -> tuple[np.ndarray, int]:
            x_new, k = original_propagate(x, u, steps)
            if k < planner.system.min_steps:
                q = planner.system.propagate(x, u)[:n]
                hit = problem.checker.first_contact(problem.robot.chain.points(q))
                kind = self.kind[-1] if self.kind else "extension"
                if hit is None:
                    self.blocked[(kind, -1, "joint bounds")] += 1
                else:
                    link, other = hit.split(" and ")
                    k_link = int(link[4:])
                    found = re.fullmatch(r"rect (\d+)", other)
                    if found and int(found.group(1)) < len(names):
                        other = names[int(found.group(1))]
                    elif other.startswith("link"):
                        other = "the chain itself"
                    self.blocked[(kind, min(9, 10 * k_link // n), other)] += 1
            return x_new, k

        def add_node(*args: Any) -> int:
            kind = self.kind[-1] if self.kind else "start"
            self.added[kind] += 1
            self.node_kind.append(kind)
            return original_add(*args)

        planner._propagate_while_valid = propagate
        planner._add_node = add_node
        if hasattr(planner, "_restart"):  # a restart grows a new tree: its node indices start again
            original_restart = planner._restart

            def restart() -> None:
                self.node_kind.clear()
                original_restart()

            planner._restart = restart
        steps = (
            ("_posture_move", "posture move"),
            ("_fold_move", "fold move"),
            ("_configuration_iteration", "configuration step"),
        )
        for name, kind in steps:
            if hasattr(planner, name):
                setattr(planner, name, self._wrap(getattr(planner, name), lambda kind=kind: kind))
        planner._extend = self._wrap(
            planner._extend, lambda: "goal extension" if planner._goal_sampled else "extension"
        )

    def _wrap(self, fn: Any, kind: Any) -> Any:
        def wrapped(*args: Any) -> Any:
            name = kind()
            self.kind.append(name)
            self.tried[name] += 1
            added = self.added[name]
            result = None
            try:
                result = fn(*args)
                return result
            finally:
                if result is None and name == "fold move":  # nothing to fold: the posture move was made
                    self.tried[name] -= 1
                self.kind.pop()
                self.grew[name] += self.added[name] > added  # nodes added by this step itself, not by one it made

        return wrapped

    def path_kinds(self, node: int) -> Counter[str]:
        """The kinds of step that added the nodes on the path from the root to ``node`` (the root left out)."""
        parent = self.planner.parent.view
        out: Counter[str] = Counter()
        while node >= 0 and parent[node] >= 0:
            out[self.node_kind[node]] += 1
            node = int(parent[node])
        return out


def chain_shape(points: np.ndarray, q: np.ndarray) -> dict[str, float]:
    """The shape of a planar chain: joints ``points`` ``(N + 1, 2)``, relative joint angles ``q`` ``(N,)`` [m, rad].

    ``turning``: the total turning ``sum_{j >= 1} |q_j|`` [rad] (the base joint left out); ``largest bend``:
    ``max_{j >= 1} |q_j|`` [rad]; ``links heading back``: the links whose direction has a negative component
    along the first link's; ``reversals``: how often that component changes sign along the chain (one per
    U-turn); ``reach``: the hand's distance from the base [m].
    """
    links = np.diff(points, axis=0)
    along = links @ links[0] / max(float(np.linalg.norm(links[0])), 1e-300)
    sign = np.sign(along[np.abs(along) > 1e-12])
    return {
        "turning": float(np.abs(q[1:]).sum()),
        "largest bend": float(np.abs(q[1:]).max(initial=0.0)),
        "links heading back": int((along < 0).sum()),
        "reversals": int((sign[1:] != sign[:-1]).sum()),
        "reach": float(np.linalg.norm(points[-1] - points[0])),
    }


def first_turn(Q: np.ndarray) -> np.ndarray:
    """Which way each chain first turns back: ``+1`` counterclockwise, ``-1`` clockwise, ``0`` never (``(B,)``).

    ``Q`` ``(B, N)``: relative joint angles [rad]. A link heads back where its heading relative to the first
    link's, ``theta_j - theta_0 = q_1 + ... + q_j`` (unwrapped), has a negative cosine; the sign of that heading at
    the first such link says which way the chain turned to get there (a U-turn to the left or to the right of
    its way out). In a strip a few links high the way back is then the upper or the lower layer.
    """
    heading = np.cumsum(Q, axis=1) - Q[:, :1]
    back = np.cos(heading) < 0
    first = np.argmax(back, axis=1)
    turn = np.sign(heading[np.arange(len(Q)), first])
    return np.where(back.any(axis=1), turn, 0).astype(int)


def char_map(problem: Any, points: np.ndarray, goal: np.ndarray, cols: int = 100, rows: int = 36) -> list[str]:
    """The chain's joints ``points`` (base coordinates) over the obstacles in the window around the chain's
    second half and the goal: ``#`` obstacle, ``0``-``9`` joints by tenth of the chain, ``H`` hand, ``G`` goal."""
    n = len(points) - 1
    pts = np.vstack([points[n // 2 :], goal[None]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * max(float((hi - lo).max()), 1e-3)
    lo, hi = lo - pad, hi + pad
    xs = lo[0] + (np.arange(cols) + 0.5) * (hi[0] - lo[0]) / cols
    ys = hi[1] - (np.arange(rows) + 0.5) * (hi[1] - lo[1]) / rows
    grid = np.full((rows, cols), " ", dtype="<U1")
    R = problem.world.rects
    Xg, Yg = np.meshgrid(xs, ys)
    for u, w, hu, hw, _ in R:
        grid[(np.abs(Xg - u) <= hu) & (np.abs(Yg - w) <= hw)] = "#"

    def cell(p: np.ndarray) -> tuple[int, int] | None:
        c = int((p[0] - lo[0]) / (hi[0] - lo[0]) * cols)
        r = int((hi[1] - p[1]) / (hi[1] - lo[1]) * rows)
        return (r, c) if 0 <= r < rows and 0 <= c < cols else None

    for j in range(n):  # each link sampled at a few points
        for t in np.linspace(0.0, 1.0, 4):
            rc = cell(points[j] * (1 - t) + points[j + 1] * t)
            if rc is not None:
                grid[rc] = str(min(9, 10 * j // n))
    for p, ch in ((points[-1], "H"), (goal, "G")):
        rc = cell(p)
        if rc is not None:
            grid[rc] = ch
    head = f"x {lo[0]:.3f} .. {hi[0]:.3f} m, y {lo[1]:.3f} .. {hi[1]:.3f} m (base coordinates), {cols} x {rows} cells"
    return [head, "", "```text", *("".join(r).rstrip() for r in grid), "```"]


def goal_lift(planner: Any, problem: Any, x: np.ndarray, goal: np.ndarray, commands: int = 300) -> dict[str, Any]:
    """The default controller's commands from ``x`` toward ``goal``, validity ignored: where they end."""
    sysm = planner.system
    chain = problem.robot.chain
    n = chain.n_links
    tol = float(problem.goal.radius)
    used = 0
    for used in range(1, commands + 1):  # noqa: B007 - the count is reported
        cmd = planner._command(x, goal)
        if cmd is None:
            break
        for _ in range(cmd.steps):
            x = sysm.propagate(x, cmd.control)
        if float(np.linalg.norm(planner._memo_task.project(x) - goal)) <= tol:
            break
    q = x[:n]
    pts = np.asarray(chain.points(q))
    R = problem.world.rects
    d = pts[:, None, :] - R[None, :, :2]
    within = np.all(np.abs(d) <= R[None, :, 2:4], axis=-1).any(axis=1)
    return {
        "commands": used,
        "distance": float(np.linalg.norm(planner._memo_task.project(x) - goal)),
        "valid": bool(sysm.is_valid(x)),
        "contact": problem.checker.first_contact(pts),
        "joints inside": int(within.sum()),
        "first inside": int(np.argmax(within)) if within.any() else -1,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default="constricted", choices=sorted(RECT_NAMES))
    ap.add_argument("--n-links", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1, help="a development seed")
    ap.add_argument("--calls", type=int, default=8000, help="termination checks per solve")
    ap.add_argument("--problem-param", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--planner-param", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument(
        "--draw-region",
        action="append",
        default=[],
        metavar="NAME",
        help="also draw the node nearest the goal among those whose hand is in this region (a row of the table)",
    )
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    n = args.n_links
    problem = make_problem(args.problem, {"n_links": str(n), **dict(kv.split("=", 1) for kv in args.problem_param)})
    setup = make_setup(problem)
    params = {"seed": str(args.seed), **dict(kv.split("=", 1) for kv in args.planner_param)}
    planner = make_planner("tsrrt", setup, params)
    rec = Recorder(planner, problem)
    setup.setPlanner(planner)
    setup.setup()
    setup.solve(call_count_condition(args.calls))
    if planner.last_error is not None:
        raise RuntimeError(planner.last_error)
    stats = planner.progress()
    goal = np.asarray(problem.goal.center, dtype=float)
    Y = planner.nn.points.view
    best = int(np.argmin(planner.goal_dist.view))
    command = shlex.join(["python", "benchmarks/ts_rrt_stall_probe.py", *(argv if argv is not None else sys.argv[1:])])
    lines = [
        f"# Stall probe: {args.problem}, N = {n}, seed {args.seed}",
        "",
        "Generated by benchmarks/ts_rrt_stall_probe.py. Do not edit: rerun the command to regenerate it.",
        "",
        "```bash",
        command,
        "```",
        "",
        f"TSRRT ({params}; the problem's TSRRT defaults {problem.extras.get('tsrrt_defaults', {})}), {args.calls} "
        f"termination checks: {'exact' if setup.haveExactSolutionPath() else 'not solved'}, {planner.tree_size} nodes, "
        f"the node nearest the goal {float(planner.goal_dist[best]):.4f} m from it (goal tolerance "
        f"{problem.goal.radius:g} m), hand at ({Y[best, 0]:.4f}, {Y[best, 1]:.4f}), goal at ({goal[0]:.4f}, "
        f"{goal[1]:.4f}) (base coordinates)."
        + (
            f" After {stats['restarts']} restarts (planners/ts_rrt.py, 'Restarts') the tables below are those of the "
            "last tree, the counters those of the whole solve."
            if stats.get("restarts", 0)
            else ""
        ),
        "",
        "## What the iterations did",
        "",
        "| counter | value |",
        "|---|---:|",
    ]
    for key in (
        "iterations",
        "task-space samples",
        "goal samples",
        "configuration-space samples",
        "rejected samples",
        "reassigned samples",
        "controller commands",
        "blocked commands",
        "stalled commands",
        "window retries",
        "posture moves",
        "detours",
        "follow extensions",
        "hidden samples",
        "region failures",
        "region-held samples",
        "fold moves",
        "restarts",
    ):
        lines.append(f"| {key} | {stats.get(key, 0)} |")
    path = rec.path_kinds(best)
    tried = Counter(rec.tried)
    grew = Counter(rec.grew)
    tried["posture move"] -= tried["fold move"]  # a fold move is made in place of a posture move
    lines += [
        "",
        "Steps made, those that added a node, the nodes they added, and those on the path to the node nearest the "
        + "goal (the solution's path when solved; a posture move that was a fold move counts as a fold move).",
        "",
        "| step | made | added a node | share | nodes added | nodes on the path |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for kind in ("goal extension", "extension", "posture move", "fold move", "configuration step"):
        made = tried[kind]
        share = f"{grew[kind] / made:.3f}" if made else "-"
        lines.append(f"| {kind} | {made} | {grew[kind]} | {share} | {rec.added[kind]} | {path[kind]} |")
    chain = problem.robot.chain
    shape = chain_shape(np.asarray(chain.points(planner.X[best][:n])), planner.X[best][:n])
    lines += [
        "",
        "The chain of the node nearest the goal: "
        + ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in shape.items())
        + " (turning and bends [rad], reach [m]; chain_shape in the script).",
    ]
    names, which = regions(args.problem, n)
    r = which(Y)
    turn = first_turn(np.asarray(planner.X.view)[:, :n])
    gd = planner.goal_dist.view

    def nearest(sel: np.ndarray) -> str:
        return f"{float(gd[sel].min()):.4f}" if sel.any() else "-"

    lines += [
        "",
        "## Where the hands are",
        "",
        "By region of the hand, and by which way the chain first turned back (first_turn in the script: "
        + "counterclockwise, clockwise, or not at all); the node nearest the goal first turned "
        + {1: "counterclockwise", -1: "clockwise", 0: "not at all"}[int(turn[best])]
        + ".",
        "",
        "| region | nodes | nearest to the goal [m] | counterclockwise | nearest [m] | clockwise | nearest [m] |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for i, name in enumerate(names):
        sel = r == i
        ccw, cw = sel & (turn > 0), sel & (turn < 0)
        lines.append(
            f"| {name} | {int(sel.sum())} | {nearest(sel)} | {int(ccw.sum())} | {nearest(ccw)} | {int(cw.sum())} "
            f"| {nearest(cw)} |"
        )
    lines += [
        "",
        "## What blocked the commands",
        "",
        "First contact of each blocked command (link tenth 0 = the tenth of the chain at the base, 9 = at the hand).",
        "",
        "| step | links (tenth) | obstacle | blocked |",
        "|---|---:|---|---:|",
    ]
    total = sum(rec.blocked.values())
    for (kind, tenth, other), count in sorted(rec.blocked.items(), key=lambda kv: (KINDS.index(kv[0][0]), -kv[1])):
        if count >= max(1, total // 200):
            lines.append(f"| {kind} | {tenth if tenth >= 0 else '-'} | {other} | {count} |")
    by_kind = Counter()
    for (kind, _, _), count in rec.blocked.items():
        by_kind[kind] += count
    lines += ["", "Blocked commands by step: " + ", ".join(f"{k} {by_kind[k]}" for k in KINDS) + f" (total {total})."]
    drawn = [(f"The node nearest the goal (node {best})", best)]
    for region in args.draw_region:
        if region not in names:
            ap.error(f"unknown region {region!r}; valid: {', '.join(names)}")
        sel = np.flatnonzero(r == names.index(region))
        if sel.size:
            j = int(sel[np.argmin(planner.goal_dist.view[sel])])
            drawn.append((f"The node nearest the goal with its hand {region} (node {j})", j))
    for title, j in drawn:
        pts = np.asarray(problem.robot.chain.points(planner.X[j][:n]))
        lines += [
            "",
            f"## {title}",
            "",
            f"{float(planner.goal_dist[j]):.4f} m from the goal, {planner.blocks[j]} blocked extensions from it.",
            "",
            *char_map(problem, pts, goal),
        ]
        lift = goal_lift(planner, problem, planner.X[j].copy(), goal)
        lines += [
            "",
            f"Goal lift from it (the default controller toward the goal, validity ignored): {lift['commands']} "
            f"commands, the hand {lift['distance']:.4f} m from the goal, the posture "
            f"{'valid' if lift['valid'] else 'invalid'} (first contact: {lift['contact'] or 'none'}), "
            f"{lift['joints inside']} joints inside an obstacle"
            + (f" (the first: joint {lift['first inside']})." if lift["first inside"] >= 0 else "."),
        ]
    emit("\n".join(lines) + "\n", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
