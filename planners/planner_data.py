"""A package planner's tree as an OMPL ``PlannerData``, and any ``PlannerData`` tree back as arrays.

OMPL's tools that take a ``PlannerData`` (``PlannerDataStorage`` to save and load a graph,
``printGraphviz``, ``printGraphML``) see nothing of a Python planner through
``ss.getPlannerData()``: a Python planner cannot override ``getPlannerData`` (the override aborts
the process when C++ calls it, docs/ompl_bindings.md, "``getPlannerData`` must not be
overridden"), so OMPL's default fills nothing. :func:`fill_planner_data` fills one from the
planner's tree instead, from Python, with the bound ``PlannerData`` API:

* **vertices**: one per tree node, vertex ``i`` = node ``i`` (the node order, so a parent always
  has a smaller index); roots are start vertices (``addStartVertex``), nodes that satisfy the
  problem definition's goal are goal vertices (``addGoalVertex``); the vertex tag is 0;
* **edges**: one per motion, parent to child; the edge weight (``ob.Cost``) is the motion's
  duration [s] (its propagation steps times the propagation step);
* **controls**: not stored. ompl 2.0.1's bindings cannot construct an ``oc.PlannerDataEdgeControl``
  (nor an ``oc.PlannerData``): "no constructor defined". The edge into node ``i`` was driven by
  ``planner.tree_controls()[i]``; the vertex and node numbering are the same, so the two line up.

The states are copied into the ``PlannerData`` (``decoupleFromPlanner``), so it stays valid
after the planner is cleared or gone. :func:`tree_from_planner_data` reads any tree-shaped
``PlannerData`` (OMPL's own ``control::RRT``, ``KPIECE1``, ``EST`` fill one) back as node states
and parent indices, the form the replay draws.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.spaces.conversions import Buffer

FloatArray = NDArray[np.float64]


def fill_planner_data(planner: Any, data: Any | None = None) -> Any:
    """Fill an ``ob.PlannerData`` with a package planner's tree (see the module docstring).

    Args:
        planner: A planner with a tree: any :class:`~ompl_taskspace.planners.tree.TreePlanner`
            (TS-RRT, RG-RRT, BoundingRRT), set up and usually solved.
        data: The ``ob.PlannerData`` to fill (built on the planner's space information). It is
            cleared first. None: a new one on ``planner.getSpaceInformation()``.

    Returns:
        ``data``: ``len(tree)`` vertices and one edge per motion, durations [s] as edge weights.

    Raises:
        PlannerError: The planner has no tree (not a tree planner, or not set up yet).
    """
    tree = getattr(planner, "tree", None)
    system = getattr(planner, "system", None)
    if tree is None or system is None:
        raise PlannerError(
            f"{type(planner).__name__} has no tree to export: fill_planner_data takes a package tree planner "
            "(TSRRT, RGRRT, BoundingRRT) after setup(); OMPL's own planners fill a PlannerData with getPlannerData"
        )
    si = planner.getSpaceInformation()
    if data is None:
        data = ob.PlannerData(si)
    data.clear()
    states = tree.X.view
    parents = tree.parent.view
    steps = tree.steps.view
    pdef = planner.getProblemDefinition()
    goal = pdef.getGoal() if pdef is not None else None
    space = si.getStateSpace()
    buf = Buffer(space)
    # PlannerData keeps pointers to these states until decoupleFromPlanner copies them: keep them alive
    alive = []
    for i in range(len(states)):
        st = space.allocState()
        alive.append(st)
        buf.write(states[i], st)
        vertex = ob.PlannerDataVertex(st, 0)
        if parents[i] < 0:
            index = data.addStartVertex(vertex)
        elif goal is not None and goal.isSatisfied(st):
            index = data.addGoalVertex(vertex)
        else:
            index = data.addVertex(vertex)
        if index != i:
            raise PlannerError(f"PlannerData numbered tree node {i} as vertex {index} (two equal states?)")
    step = float(system.step)
    edge = ob.PlannerDataEdge()
    for child in np.flatnonzero(parents >= 0):
        data.addEdge(int(parents[child]), int(child), edge, ob.Cost(float(steps[child]) * step))
    data.decoupleFromPlanner()
    del alive
    return data


def tree_from_planner_data(data: Any) -> tuple[FloatArray, NDArray[np.intp]]:
    """Node states ``(M, n)`` and parents ``(M,)`` (-1 for a vertex without incoming edge) of a ``PlannerData``.

    A vertex with several incoming edges (a graph, not a tree) keeps the first as its parent.

    Raises:
        PlannerError: The ``PlannerData`` has no vertex.
    """
    m = int(data.numVertices())
    if m == 0:
        raise PlannerError("the PlannerData has no vertex")
    buf = Buffer(data.getSpaceInformation().getStateSpace())
    states = np.empty((m, buf.size))
    parents = np.full(m, -1, dtype=np.intp)
    for v in range(m):
        states[v] = buf.read(data.getVertex(v).getState())
        incoming = data.getIncomingEdges(v)
        if len(incoming):
            parents[v] = int(incoming[0])
    return states, parents
