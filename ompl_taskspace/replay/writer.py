"""The generic replay file: a problem, a planned motion and a planner's tree in one ``.rrd``.

:func:`write_rrd` writes the file with no viewer running, through a ``rerun.RecordingStream``
of its own (never Rerun's global recording), so that one process can write many files without
one leaking into the next.

What is drawn (entity paths in the file):

==============================  ===============================================================
``world/obstacles/<name>``      the world's obstacles (static; :mod:`~ompl_taskspace.replay.obstacles`)
``world/goal``                  a task-space goal: disc (2D) or sphere (3D) of ``goal.radius``
                                around ``goal.center``; a state goal of a drawable robot: the goal
                                configuration, ghosted, under ``world/goal/robot``
                                (:mod:`~ompl_taskspace.replay.goal`)
``world/robot/...``             the robot over the timeline ``time`` [s]
                                (:mod:`~ompl_taskspace.replay.robot`)
``<canvas>/path``, ``/point``   the path in the task space (end-effector trace) when the problem
                                has one, else in the first two state coordinates, and the current
                                point over time (:mod:`~ompl_taskspace.replay.motion`)
``<canvas>/tree``               the planner's tree edges (:class:`~ompl_taskspace.replay.tree.TreeSnapshot`),
                                with its reachable sets as points under ``<canvas>/tree/reachable``
``<canvas>/samples``            the planner's task-space samples
``controls``                    the controls, one scalar series per input (piecewise constant)
``info``                        a text document: problem, parameters, trajectory, extras
==============================  ===============================================================

``<canvas>`` is where task-space (or state-space) values are drawn
(:mod:`~ompl_taskspace.replay.canvas`): ``world/task``, ``world/trace``, ``state_space`` or
``task_space``. Every 2D point ``(u, w)`` is logged as ``(u, -w)``
(:func:`~ompl_taskspace.replay.geometry.flip`): the values the viewer shows when hovering have
the sign of their second coordinate flipped.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.problem import TaskGoal
from ompl_taskspace.replay.canvas import Canvas, generic_canvas, is_planar, state_canvas, task_canvas
from ompl_taskspace.replay.goal import log_goal, log_state_bounds
from ompl_taskspace.replay.motion import log_controls, log_path
from ompl_taskspace.replay.obstacles import log_world
from ompl_taskspace.replay.recording import Recording
from ompl_taskspace.replay.robot import log_robot_motion
from ompl_taskspace.replay.tree import TreeSnapshot, log_samples, log_tree

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.trajectory import Trajectory

FloatArray = NDArray[np.float64]
log = logging.getLogger("ompl_taskspace")


def write_rrd(
    path: str | Path,
    problem: Problem,
    trajectory: Trajectory | None = None,
    *,
    tree: TreeSnapshot | None = None,
    samples: FloatArray | None = None,
    dense: bool = True,
    app_id: str = "ompl_taskspace",
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write a Rerun ``.rrd`` replay file of a problem and (optionally) a motion, tree and samples.

    No viewer is needed: the data go through a ``rerun.RecordingStream`` created here (not Rerun's
    global recording) into the file, which is complete when the function returns. See the module
    docstring for what is drawn and under which entity paths.

    Args:
        path: The ``.rrd`` file to write (parent directories are created; an existing file is replaced).
        problem: The problem (robot, world, goal, task space).
        trajectory: The motion to replay; without it the robot is drawn at the start state.
        tree: The planner's tree (node states, parents, optional task values and reachable sets).
        samples: ``(S, p)`` task-space samples of the planner (or ``(S, n)`` states when the
            problem has no task space: their first two coordinates are drawn).
        dense: Replay every propagation step (re-propagating each segment with
            ``problem.dynamics``) instead of the segment end states only.
        app_id: Rerun application id (the viewer groups recordings by it).
        extra: More to log: a Rerun archetype value is logged statically at its key (an entity
            path); any other value (text, numbers, dicts) is listed in the ``info`` document.

    Returns:
        The absolute path of the written file.

    Raises:
        InvalidValueError: A trajectory, tree or samples array of the wrong shape.
    """
    import rerun as rr

    p = Path(path).expanduser().resolve()
    _check_states(problem, trajectory, tree)
    samples_arr = None if samples is None else np.atleast_2d(np.asarray(samples, dtype=float))
    canvases = _choose_canvases(problem, tree, samples_arr)
    extra = dict(extra or {})
    archetypes = {k: v for k, v in extra.items() if hasattr(v, "as_component_batches")}
    plain = {k: v for k, v in extra.items() if k not in archetypes}
    times, states, task_values = _motion(problem, trajectory, dense)
    has_controls = trajectory is not None and len(trajectory) > 0

    rec = rr.RecordingStream(app_id, make_default=False, make_thread_default=False)
    p.parent.mkdir(parents=True, exist_ok=True)
    rec.save(p, default_blueprint=_blueprint(problem, canvases.drawn(tree is not None), has_controls))
    try:
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(problem.name)
        out = Recording(rec, problem)
        info = _info_text(problem, trajectory, tree, samples_arr, plain)
        out.log("info", rr.TextDocument(info, media_type=rr.MediaType.MARKDOWN), static=True)
        _log_scene(out, canvases, times, states, task_values)
        if tree is not None:
            if canvases.tree.root == "state_space" and canvases.path.root != "state_space":
                log_state_bounds(out, canvases.tree)
            log_tree(out, canvases.tree, tree)
        if canvases.samples is not None and samples_arr is not None:
            log_samples(out, canvases.samples, samples_arr)
        if trajectory is not None:
            log_controls(out, trajectory)
        for key, value in archetypes.items():
            out.log(key, value, static=True)
        rec.flush()
    finally:
        rec.disconnect()
    log.info("replay: wrote %s (%d time steps)", p, len(times))
    return p


@dataclass(frozen=True)
class _Canvases:
    """The canvases of one file.

    Attributes:
        task: The task space's canvas (None: the problem has no task space).
        state: The states' canvas (the car's trace, or the phase portrait).
        path: Where the motion's path is drawn (the task space's canvas if any, else the states').
        tree: Where the tree is drawn (the path's canvas, or a task-space canvas for a tree that
            brings task values of its own to a problem without a task space).
        samples: Where the samples are drawn (the tree's canvas; None without samples).
    """

    task: Canvas | None
    state: Canvas
    path: Canvas
    tree: Canvas
    samples: Canvas | None

    def drawn(self, with_tree: bool) -> list[Canvas]:
        """The canvases something is drawn in (the blueprint gives each its view)."""
        return [c for c in (self.path, self.tree if with_tree else None, self.samples) if c is not None]


def _check_states(problem: Problem, trajectory: Trajectory | None, tree: TreeSnapshot | None) -> None:
    """Refuse a trajectory or tree whose states are not the problem's."""
    layout = problem.layout
    if trajectory is not None and (trajectory.states.ndim != 2 or trajectory.states.shape[1] != layout.dim):
        raise InvalidValueError(
            "trajectory.states", trajectory.states.shape, f"(K + 1, {layout.dim}) states of problem '{problem.name}'"
        )
    if tree is not None and tree.states.shape[1] != layout.dim:
        raise InvalidValueError(
            "tree.states", tree.states.shape, f"(M, {layout.dim}) states of problem '{problem.name}'"
        )


def _choose_canvases(problem: Problem, tree: TreeSnapshot | None, samples: FloatArray | None) -> _Canvases:
    """The canvases of the path, tree and samples; refuses task values or samples of the wrong width."""
    task = task_canvas(problem)
    state = state_canvas(problem)
    tree_canvas = task if task is not None else state
    if tree is not None and tree.task is not None and task is None:
        tree_canvas = generic_canvas(tree.task.shape[1])
    if tree is not None and tree_canvas.values == "task" and tree.task is not None:
        if tree_canvas.width is not None and tree.task.shape[1] != tree_canvas.width:
            raise InvalidValueError("tree.task", tree.task.shape, f"(M, {tree_canvas.width}) task-space values")
    samples_canvas = None
    if samples is not None:
        samples_canvas = tree_canvas
        width = samples_canvas.width
        if samples_canvas.values == "task" and width is not None and samples.shape[1] != width:
            raise InvalidValueError("samples", samples.shape, f"(S, {width}) task-space points")
        if samples_canvas.values == "state" and samples.shape[1] < min(2, problem.layout.dim):
            raise InvalidValueError("samples", samples.shape, "(S, 2) points of the first two state coordinates")
    path = task if task is not None else state
    return _Canvases(task, state, path, tree_canvas, samples_canvas)


def _motion(
    problem: Problem, trajectory: Trajectory | None, dense: bool
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Times [s], states and (when known) task values of the robot's motion in the file.

    Without a trajectory: the start state at time 0. With ``dense``: every propagation step,
    each segment re-propagated with the problem's dynamics. Otherwise the segment end states.
    """
    if trajectory is None:
        return np.zeros(1), np.asarray(problem.start, dtype=float)[None], None
    if dense and len(trajectory):
        times, states = trajectory.dense(problem.dynamics)
        return times, states, None
    return trajectory.times, trajectory.states, trajectory.task


def _log_scene(
    out: Recording, canvases: _Canvases, times: FloatArray, states: FloatArray, task_values: FloatArray | None
) -> None:
    """The world, the goal, the state bounds of a phase portrait, the robot's motion and its path."""
    log_world(out)
    log_goal(out, canvases.task, canvases.state)
    path = canvases.path
    if path.root == "state_space":
        log_state_bounds(out, path)
    log_robot_motion(out, times, states)
    values = path.values_of(out.problem, states, task_values if path.values == "task" else None)
    log_path(out, path, times, values)


def _info_text(
    problem: Problem,
    trajectory: Trajectory | None,
    tree: TreeSnapshot | None,
    samples: FloatArray | None,
    plain: Mapping[str, Any],
) -> str:
    """The ``info`` document (Markdown): the problem, its goal, what the file holds, the parameters, the extras."""
    lines = [f"# {problem.name}", "", problem.description or "", "", problem.summary(), ""]
    goal = problem.goal
    space = f"task space {type(goal.task_space).__name__}" if isinstance(goal, TaskGoal) else "state space"
    lines.append(f"goal: within {goal.radius:g} of {np.round(goal.center, 4).tolist()} in the {space}")
    if trajectory is not None:
        lines.append(
            f"trajectory: {len(trajectory)} segments, {trajectory.duration:g} s, propagation step {trajectory.step:g} s"
        )
    if tree is not None:
        lines.append(f"tree: {len(tree)} nodes")
    if samples is not None:
        lines.append(f"samples: {len(samples)}")
    if problem.params:
        lines += ["", "## parameters", "", "| key | value |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in sorted(problem.params.items())]
    if plain:
        lines += ["", "## extra", "", "```json", json.dumps(dict(plain), indent=2, default=str), "```"]
    return "\n".join(lines) + "\n"


def _blueprint(problem: Problem, canvases: list[Canvas], has_controls: bool) -> Any:
    """The viewer's layout: the world on the left; the other canvases, the controls and the info on the right."""
    import rerun.blueprint as rrb

    world_view = rrb.Spatial2DView if is_planar(problem.robot) else rrb.Spatial3DView
    side: list[Any] = []
    seen: set[str] = set()
    for c in canvases:
        if c.in_world or c.root in seen:
            continue
        seen.add(c.root)
        view = rrb.Spatial2DView if c.dim == 2 else rrb.Spatial3DView
        name = "state space (first two coordinates)" if c.root == "state_space" else "task space"
        side.append(view(origin=c.root, name=name))
    if has_controls:
        side.append(rrb.TimeSeriesView(origin="controls", name="controls"))
    side.append(rrb.TextDocumentView(origin="info", name="info"))
    return rrb.Blueprint(
        rrb.Horizontal(world_view(origin="world", name="world"), rrb.Vertical(*side), column_shares=[2, 1]),
        collapse_panels=False,
    )
