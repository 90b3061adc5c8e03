"""A planner's tree and samples in the replay (static).

``<canvas>/tree`` holds the tree's edges (one segment from each node's parent to it),
``<canvas>/tree/nodes`` its nodes, ``<canvas>/tree/reachable`` the states of its reachable sets
(RG-RRT), and ``<canvas>/samples`` the planner's task-space samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.replay.style import POINT, REACHABLE_COLOR, SAMPLE_COLOR, THIN, TREE_COLOR

if TYPE_CHECKING:
    from ompl_taskspace.replay.canvas import Canvas
    from ompl_taskspace.replay.recording import Recording

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TreeSnapshot:
    """A planner's tree, for drawing.

    Attributes:
        states: ``(M, n)`` states of the nodes.
        parents: ``(M,)`` index of each node's parent, ``-1`` for the root(s).
        task: Optional ``(M, p)`` task-space values of the nodes (computed with the problem's
            task space when omitted).
        reachable: Optional ``(M, k, n)`` states of each node's reachable set (RG-RRT).
    """

    states: FloatArray
    parents: NDArray[np.intp]
    task: FloatArray | None = None
    reachable: FloatArray | None = None

    def __post_init__(self) -> None:
        states = np.asarray(self.states, dtype=float)
        if states.ndim != 2 or states.shape[0] == 0:
            raise InvalidValueError("tree.states", states.shape, "an (M, n) array with M >= 1 nodes")
        m = states.shape[0]
        parents = np.asarray(self.parents)
        if parents.shape != (m,) or not np.issubdtype(parents.dtype, np.integer):
            raise InvalidValueError("tree.parents", parents.shape, f"({m},) integer parent indices")
        parents = parents.astype(np.intp)
        if np.any((parents < -1) | (parents >= m)) or np.any(parents == np.arange(m)):
            raise InvalidValueError("tree.parents", "out-of-range or self indices", f"-1 or a node index in [0, {m})")
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "parents", parents)
        if self.task is not None:
            task = np.asarray(self.task, dtype=float)
            if task.ndim != 2 or task.shape[0] != m:
                raise InvalidValueError("tree.task", task.shape, f"an ({m}, p) array")
            object.__setattr__(self, "task", task)
        if self.reachable is not None:
            reach = np.asarray(self.reachable, dtype=float)
            if reach.ndim != 3 or reach.shape[0] != m or reach.shape[2] != states.shape[1]:
                raise InvalidValueError("tree.reachable", reach.shape, f"an ({m}, k, {states.shape[1]}) array")
            object.__setattr__(self, "reachable", reach)

    def __len__(self) -> int:
        return int(self.states.shape[0])

    def edges(self) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """``(parent, child)`` node indices of every edge."""
        child = np.flatnonzero(self.parents >= 0)
        return self.parents[child], child


def log_tree(out: Recording, canvas: Canvas, tree: TreeSnapshot) -> None:
    """The tree's edges, nodes and reachable sets in ``canvas``."""
    values = canvas.values_of(out.problem, tree.states, tree.task)
    parent, child = tree.edges()
    if len(child):
        segs = canvas.segments(values[parent], values[child])
        out.log(f"{canvas.prefix}/tree", out.strips(canvas, segs, radii=THIN, colors=[TREE_COLOR]), static=True)
    nodes = canvas.embed(values)
    out.log(
        f"{canvas.prefix}/tree/nodes",
        out.points(canvas, nodes, radii=THIN * 2, colors=[TREE_COLOR]),
        static=True,
    )
    if tree.reachable is not None and tree.reachable.shape[1] > 0:
        flat = tree.reachable.reshape(-1, tree.reachable.shape[2])
        pts = canvas.embed(canvas.values_of(out.problem, flat))
        out.log(
            f"{canvas.prefix}/tree/reachable",
            out.points(canvas, pts, radii=THIN * 2, colors=[REACHABLE_COLOR]),
            static=True,
        )


def log_samples(out: Recording, canvas: Canvas, samples: FloatArray) -> None:
    """The planner's samples as points in ``canvas``."""
    pts = canvas.embed(samples)
    out.log(f"{canvas.prefix}/samples", out.points(canvas, pts, radii=POINT, colors=[SAMPLE_COLOR]), static=True)
