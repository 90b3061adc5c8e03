"""Rerun replays of bounding plans, with the contact phases marked.

:func:`~ompl_taskspace.locomotion.bounding.plan_record.record_plan` re-simulates every edge of a
plan (each a bound primitive of :class:`~ompl_taskspace.locomotion.bounding.primitives.BoundingDynamics`)
with the trajectory recorded; the replay is therefore the motion the plan's controls produce,
re-propagated from its start. :func:`write_bounding_rrd` writes an ``.rrd`` for the Rerun viewer
(its own ``rerun.RecordingStream``; no viewer needed):

==========================  =====================================================================
``world/terrain``           the terrain's surface (static)
``world/goal``              the goal line ``x = goal_x`` (static)
``world/robot/body``        the body (its collision box outline), coloured by the contact mode
``world/robot/legs``        thighs and shanks of both legs, same colour
``world/robot/feet``        the feet: red in contact, grey in the air
``world/robot/forces``      ground forces on the stance feet (0.002 m/N)
``world/trace``             the body's path so far
``world/tree``              the planner's tree: body positions of its nodes (optional, static)
``mode``                    text log: each contact-mode change and each touchdown and liftoff
``contact/back``, ``/front``  1 while that foot is on the ground (scalar plots)
``info``                    a text document: problem, controls, the phases of each primitive
==========================  =====================================================================

Timeline ``time`` [s]. Rerun's 2D views have their y axis pointing down, so every point
``(x, z)`` is logged as ``(x, -z)`` (the convention of :mod:`ompl_taskspace.replay.geometry`).

Mode colours: flight blue, back stance orange, front stance green, double stance purple.

``python -m ompl_taskspace.replay.bounding --terrain steps --seed 1 --time 300`` plans (the full
BoundingRRT) and writes ``bounding_<terrain>.rrd`` (``benchmarks/results/replays`` has the steps
and the gaps). ``ompl-taskspace plan bounding --rrd FILE`` writes the same kind of replay
(:func:`write_trajectory_rrd`, the ``"bounding"`` scene of
:func:`~ompl_taskspace.replay.write_problem_replay`: the bounding problem's ``replay_scene``).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import OmplTaskspaceError
from ompl_taskspace.locomotion.bounding.plan_record import record_plan

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.locomotion.bounding.bound_simulation import PrimitiveResult
    from ompl_taskspace.trajectory import Trajectory

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")

MODE_COLORS = {
    "flight": (60, 120, 220),
    "back stance": (240, 140, 40),
    "front stance": (40, 170, 80),
    "double stance": (150, 70, 190),
}
TERRAIN_COLOR = (90, 90, 90)
FORCE_SCALE = 0.002  # m per N


def _flip(points: Any) -> FloatArray:
    p = np.asarray(points, dtype=float).reshape(-1, 2).copy()
    p[:, 1] = -p[:, 1]
    return p


def _robot_lines(
    problem: Problem, data: Any, x: FloatArray
) -> tuple[FloatArray, list[FloatArray], dict[str, FloatArray]]:
    """Body box outline, leg polylines (hip, knee, foot) and foot positions in the plane."""
    import pinocchio as pin

    robot = problem.robot
    model = robot.model
    pin.framesForwardKinematics(model, data, np.asarray(x[:7], dtype=float))

    def p(name: str) -> FloatArray:
        t = data.oMf[model.getFrameId(name)].translation
        return np.array([t[0], t[2]])

    bx, _, bz = robot.metadata["body_box"]
    c, s = math.cos(x[2]), math.sin(x[2])
    corners = np.array([[-bx / 2, -bz / 2], [bx / 2, -bz / 2], [bx / 2, bz / 2], [-bx / 2, bz / 2], [-bx / 2, -bz / 2]])
    # rotation about +y in the (x, z) plane: x' = x cos + z sin, z' = -x sin + z cos
    body = np.column_stack([x[0] + corners[:, 0] * c + corners[:, 1] * s, x[1] - corners[:, 0] * s + corners[:, 1] * c])
    legs = []
    feet = {}
    for leg in ("back", "front"):
        legs.append(np.array([p(f"{leg}_thigh"), p(f"{leg}_shank"), p(f"{leg}_foot")]))
        feet[leg] = p(f"{leg}_foot")
    return body, legs, feet


def terrain_recording(problem: Problem, out: Path, application: str) -> tuple[Any, dict[str, Any]]:
    """A Rerun recording saved to ``out`` (its folder made) with the bounding problem's terrain and goal line.

    Returns:
        ``(recording stream, the problem's bounding extras)``.
    """
    import rerun as rr

    out.parent.mkdir(parents=True, exist_ok=True)
    info = problem.extras["bounding"]
    rec = rr.RecordingStream(application)
    rec.save(str(out))
    outline = info["terrain"].outline()
    rec.log("world/terrain", rr.LineStrips2D([_flip(outline)], colors=[TERRAIN_COLOR], radii=0.002), static=True)
    gx = float(info["goal_x"])
    top = float(np.max(outline[:, 1]))
    rec.log(
        "world/goal",
        rr.LineStrips2D([_flip([[gx, top - 0.05], [gx, top + 0.35]])], colors=[(220, 40, 40)], radii=0.002),
        static=True,
    )
    return rec, info


def write_bounding_rrd(
    path: str | Path,
    problem: Problem,
    results: Sequence[PrimitiveResult],
    tree: FloatArray | None = None,
    every: int = 2,
    title: str = "",
) -> Path:
    """Write the replay of recorded primitives to ``path``.

    Args:
        path: Output ``.rrd`` file.
        problem: The bounding problem.
        results: The primitives, in order, each recorded
            (:func:`~ompl_taskspace.locomotion.bounding.plan_record.record_plan`).
        tree: Optional tree states ``(n, 14)`` (their body positions are drawn).
        every: Log every ``every``-th integration sample (and every contact event).
        title: First line of the info document.
    """
    import pinocchio as pin
    import rerun as rr

    out = Path(path)
    rec, info = terrain_recording(problem, out, "ompl_taskspace_bounding")
    terrain = info["terrain"]
    if tree is not None and len(tree):
        rec.log(
            "world/tree",
            rr.Points2D(_flip(np.asarray(tree)[:, :2]), radii=0.003, colors=[(170, 170, 170)]),
            static=True,
        )
    data = problem.robot.model.createData()
    lines = [title or f"bounding plan on '{terrain.name}' terrain", "", f"terrain: {terrain.spec()}", ""]
    t0 = 0.0
    trace: list[FloatArray] = []
    last_mode = ""
    for k, res in enumerate(results):
        lines.append(
            f"primitive {k + 1}: {res.stance} -> {res.landing}, {res.duration:.3f} s; "
            + ", ".join(f"{kind} {leg} at {t0 + t:.3f} s" for t, kind, leg in res.events)
        )
        event_times = {round(t, 9) for t, _, _ in res.events}
        for i, (t, x, mode, forces) in enumerate(zip(res.times, res.states, res.modes, res.forces, strict=True)):
            is_event = round(t, 9) in event_times
            if i % every and not is_event and i != len(res.times) - 1:
                continue
            rec.set_time("time", duration=t0 + t)
            body, legs, feet = _robot_lines(problem, data, x)
            color = MODE_COLORS.get(mode, (0, 0, 0))
            rec.log("world/robot/body", rr.LineStrips2D([_flip(body)], colors=[color], radii=0.003))
            rec.log("world/robot/legs", rr.LineStrips2D([_flip(seg) for seg in legs], colors=[color], radii=0.004))
            in_contact = {leg: leg in forces or mode == "double stance" or mode.startswith(leg) for leg in feet}
            rec.log(
                "world/robot/feet",
                rr.Points2D(
                    _flip([feet["back"], feet["front"]]),
                    radii=0.0103,
                    colors=[(220, 40, 40) if in_contact[leg] else (150, 150, 150) for leg in ("back", "front")],
                ),
            )
            origins = [feet[leg] for leg in forces]
            vectors = [np.array(f) * FORCE_SCALE for f in forces.values()]
            if origins and mode != "flight":
                rec.log("world/robot/forces", rr.Arrows2D(origins=_flip(origins), vectors=_flip(vectors)))
            else:
                rec.log("world/robot/forces", rr.Clear(recursive=False))
            trace.append(np.array([x[0], x[1]]))
            rec.log("world/trace", rr.LineStrips2D([_flip(trace)], colors=[(0, 0, 0)], radii=0.001))
            for leg in ("back", "front"):
                rec.log(f"contact/{leg}", rr.Scalars(1.0 if in_contact[leg] else 0.0))
            if mode != last_mode:
                rec.log("mode", rr.TextLog(f"{mode} (primitive {k + 1})", level="INFO"))
                last_mode = mode
        for t, kind, leg in res.events:
            rec.set_time("time", duration=t0 + t)
            rec.log("mode", rr.TextLog(f"{kind} {leg}", level="DEBUG"))
        t0 += res.duration
    rec.reset_time()
    lines += ["", f"total: {len(results)} primitives, {t0:.3f} s of motion", "", "problem parameters:"]
    lines += [f"  {k} = {v}" for k, v in problem.params.items()]
    rec.log("info", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), static=True)
    del pin
    rec.flush()
    return out


def write_trajectory_rrd(
    path: str | Path, problem: Problem, trajectory: Trajectory, *, tree: FloatArray | None = None, title: str = ""
) -> Path:
    """The bounding replay of a planned motion (the ``"bounding"`` scene of ``write_problem_replay``).

    What ``ompl-taskspace plan bounding --rrd FILE`` writes: each control of ``trajectory`` (one
    primitive) re-simulated from its start state with the contact phases recorded, then
    :func:`write_bounding_rrd` (``tree`` and ``title`` as there; the default title counts the
    primitives and the seconds of motion).

    Returns:
        The absolute path of the written file.

    Raises:
        ValueError: An edge does not re-propagate to its stored end state.
    """
    results = record_plan(problem, list(trajectory.states), list(trajectory.controls))
    terrain = problem.extras["bounding"]["terrain"]
    motion = sum(r.duration for r in results)
    title = title or f"plan on '{terrain.name}' terrain: {len(results)} primitives, {motion:.2f} s of motion"
    return write_bounding_rrd(path, problem, results, tree, title=title).resolve()


def plan_and_write(
    terrain: str,
    seed: int,
    time_limit: float,
    out: str | Path,
    options: dict[str, str] | None = None,
    settle: bool = False,
) -> tuple[Path, bool, int]:
    """Plan on ``terrain`` with the full BoundingRRT and write the replay (the best plan found).

    ``settle``: the hop-and-settle primitive (every bound ends at rest) instead of bounds that chain.

    Returns:
        The file, whether the plan reaches the goal, and the number of primitives.
    """
    from ompl import base as ob
    from ompl import util as ou

    from ompl_taskspace.planner_registry import make_planner
    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup
    from ompl_taskspace.trajectory import Trajectory

    ou.RNG.setSeed(seed)
    problem = make_problem("bounding", {"terrain": terrain, "settle": "true" if settle else "false"})
    ss = make_setup(problem)
    planner = make_planner("bounding_rrt", ss, {"seed": str(seed), **(options or {})})
    ss.setPlanner(planner)
    status = ss.solve(time_limit)
    if not ss.haveSolutionPath():
        raise OmplTaskspaceError(f"BoundingRRT found no path on '{terrain}' in {time_limit:g} s: nothing to replay")
    traj = Trajectory.from_path(ss.getSolutionPath(), ss)
    exact = status == ob.PlannerStatus.EXACT_SOLUTION
    title = (
        f"BoundingRRT on '{terrain}' (seed {seed}, {'settling' if settle else 'chaining'} bounds): "
        f"{'reaches the goal' if exact else 'approximate'}, "
        f"{len(traj)} primitives, planned in {planner.timing['total']:.1f} s, {planner.tree_size} nodes"
    )
    file = write_trajectory_rrd(out, problem, traj, tree=planner.tree_states(), title=title)
    return file, exact, len(traj)


def main(argv: Sequence[str] | None = None) -> int:
    from ompl_taskspace.locomotion.bounding.terrain import TERRAINS

    parser = argparse.ArgumentParser(
        prog="python -m ompl_taskspace.replay.bounding",
        description="Plan a bound with BoundingRRT and write a Rerun replay.",
    )
    parser.add_argument("--terrain", default="steps", choices=TERRAINS, help="terrain of the suite (default: steps)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--time", type=float, default=300.0, help="planning time limit [s]")
    parser.add_argument("--out", default=None, help="output .rrd (default: bounding_<terrain>.rrd)")
    parser.add_argument(
        "--settle",
        action="store_true",
        help="the hop-and-settle primitive (every bound ends at rest); default: chaining",
    )
    args = parser.parse_args(argv)
    if not (args.time > 0 and math.isfinite(args.time)):
        parser.error(f"argument --time: expected a positive time limit [s], got {args.time:g}")
    if args.seed < 0:
        parser.error(f"argument --seed: expected a non-negative integer, got {args.seed}")
    out = args.out or f"bounding_{args.terrain}.rrd"
    try:
        file, exact, n = plan_and_write(args.terrain, args.seed, args.time, out, settle=args.settle)
    except (OmplTaskspaceError, OSError) as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {file} ({'exact' if exact else 'approximate'} plan, {n} primitives); open it with: rerun {file}")
    return 0


if __name__ == "__main__":
    from ompl_taskspace.core.exit_noise import silence_exit_noise

    silence_exit_noise()  # nanobind's leak report at exit is noise  # pragma: no cover
    raise SystemExit(main())
