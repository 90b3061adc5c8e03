"""One planning query end to end: problem -> setup -> planner -> solve -> result and trajectory.

This is what ``ompl-taskspace plan`` and ``ompl-taskspace demo`` run, and a convenient entry
point from Python::

    from ompl_taskspace.plan import plan
    result = plan("pendulum", {"torque_limit": "3"}, planner="rrt", time=10.0, seed=1)
    print(result.summary())
"""

from __future__ import annotations

import numbers
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import util as ou

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.problem import Problem
from ompl_taskspace.problems import problem_spec
from ompl_taskspace.setup import TaskspaceSetup, make_setup
from ompl_taskspace.trajectory import Trajectory


@dataclass
class PlanResult:
    """The outcome of :func:`plan` (the fields of ``plan --json``)."""

    planner: str
    problem: str
    seed: int | None
    solved: bool
    exact: bool
    time: float
    nodes: int
    propagations: int
    goal_distance: float
    path_duration: float
    path_controls: int
    status: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    trajectory: Trajectory | None = None
    setup: TaskspaceSetup | None = None
    planner_object: Any = None

    def as_json(self) -> dict[str, Any]:
        """The JSON object printed by ``plan --json``."""
        return {
            "planner": self.planner,
            "problem": self.problem,
            "seed": self.seed,
            "solved": self.solved,
            "exact": self.exact,
            "time": round(self.time, 6),
            "nodes": self.nodes,
            "propagations": self.propagations,
            "goal_distance": None if not np.isfinite(self.goal_distance) else float(self.goal_distance),
            "path_duration": self.path_duration,
            "path_controls": self.path_controls,
        }

    def summary(self) -> str:
        kind = "exact" if self.exact else ("approximate" if self.solved else "no")
        return (
            f"{self.planner} on {self.problem}: {kind} solution in {self.time:.3f} s, "
            f"{self.nodes} tree nodes, {self.propagations} propagations, goal distance {self.goal_distance:.4g}, "
            f"path of {self.path_controls} controls lasting {self.path_duration:.3f} s"
        )


def load_problem(ref: str, overrides: Mapping[str, str] | None = None) -> Problem:
    """A problem by name, or from a ``.cfg`` file's ``[problem]`` section, with overrides."""
    if ref.endswith(".cfg") or Path(ref).is_file():
        from ompl_taskspace.config import problem_from_config, read_config

        return problem_from_config(read_config(ref), dict(overrides or {}))
    return problem_spec(ref).make(dict(overrides or {}), where="--set")


#: longest time limit of one query [s] (a week)
MAX_TIME = 7 * 24 * 3600.0
#: the seeds OMPL's generator takes (its seed type is 64-bit; OMPL ignores 0, so seeds 0 and 1 would be the same run)
SEED_RANGE = (1, 2**64 - 1)


def check_seed(seed: object) -> int:
    """``seed`` when OMPL uses it as given: an integer in :data:`SEED_RANGE`.

    Raises:
        InvalidValueError: Not an integer, or outside the range (0 included: OMPL would silently
            keep its previous or default seed, so a result would not be the run its seed names).
    """
    low, high = SEED_RANGE
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not low <= int(seed) <= high:
        raise InvalidValueError(
            "seed", seed, f"an integer in [{low}, 2^64 - 1 = {high}] (OMPL's seed range; OMPL ignores a seed of 0)"
        )
    return int(seed)


def planner_tree(setup: TaskspaceSetup, planner: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """The planner's tree as node states ``(M, n)`` and parent indices ``(M,)`` (-1: a root), or None.

    A package planner gives its own arrays (``tree_states``, ``tree_parents``); OMPL's own planners
    (``rrt``, ``kpiece``, ``est``) fill an ``ob.PlannerData``, read back by
    :func:`~ompl_taskspace.planners.planner_data.tree_from_planner_data`. None when the planner
    has no node.
    """
    from ompl_taskspace.planners.planner_data import tree_from_planner_data

    if callable(getattr(planner, "tree_states", None)):
        if getattr(planner, "tree", None) is None or planner.tree_size == 0:
            return None
        return planner.tree_states(), planner.tree_parents().astype(np.intp)
    pd = ob.PlannerData(setup.getSpaceInformation())
    planner.getPlannerData(pd)
    if pd.numVertices() == 0:
        return None
    return tree_from_planner_data(pd)


def tree_size(setup: TaskspaceSetup, planner: Any) -> int:
    """Number of tree states of the last solve (Python planners report their own count)."""
    progress = getattr(planner, "progress", None)
    if callable(progress):
        return int(progress().get("graph states", 0))
    pd = ob.PlannerData(setup.getSpaceInformation())
    planner.getPlannerData(pd)
    return int(pd.numVertices())


def plan(
    problem: str | Problem,
    overrides: Mapping[str, str] | None = None,
    *,
    planner: str = "rrt",
    planner_params: Mapping[str, str] | None = None,
    time: float = 10.0,
    seed: int | None = None,
) -> PlanResult:
    """Solve one query and return a :class:`PlanResult` (with the trajectory when solved).

    Args:
        problem: A problem name, a ``.cfg`` path, or a built :class:`Problem`.
        overrides: Problem parameter overrides (``--set``), text values.
        planner: Planner name (``rrt``, ``kpiece``, ``est``, ``tsrrt``, ``rgrrt``).
        planner_params: Planner parameters, text values.
        time: Time limit [s].
        seed: Seed of OMPL's RNG and of the Python planners, in :data:`SEED_RANGE` (None: OMPL's default). OMPL's
            generator takes a seed only before its first draw, and building some problems draws (a URDF robot's
            state space samples when it is set up): with a ``Problem`` built beforehand, call
            ``ompl.util.RNG.setSeed(seed)`` before building it to get the run a problem name and ``seed`` (the
            command line's ``--seed``) give; a planner parameter ``seed`` must agree with this one.

    Raises:
        InvalidValueError: A time limit outside ``(0, MAX_TIME]``, a seed outside :data:`SEED_RANGE`, or a seed
            beside a different planner parameter ``seed``.
        InvalidProblemError: The start is invalid or the goal cannot be reached (see :func:`make_setup`).
    """
    from ompl_taskspace.planner_registry import make_planner, planner_spec

    if isinstance(time, bool) or not isinstance(time, numbers.Real) or not 0 < time <= MAX_TIME:
        # (OMPL's clock overflows long before 1e308 s: it stopped at once)
        raise InvalidValueError("time", time, f"a positive time limit [s] of at most {MAX_TIME:g} s (a week)")
    if seed is not None:
        check_seed(seed)
        ou.RNG.setSeed(int(seed))  # before any OMPL sampler or planner exists
    spec = planner_spec(planner)  # unknown planner names fail before any work
    if seed is not None and "seed" in (planner_params or {}) and str((planner_params or {})["seed"]) != str(seed):
        # the run's seed would replace the planner's own silently: one of them is the user's mistake
        raise InvalidValueError(
            "seed", seed, f"one seed: the planner parameter seed = {(planner_params or {})['seed']} differs"
        )
    prob = problem if isinstance(problem, Problem) else load_problem(problem, overrides)
    setup = make_setup(prob)
    planner_obj = make_planner(spec.name, setup, planner_params or {})
    if seed is not None and hasattr(planner_obj, "set_seed"):
        planner_obj.set_seed(int(seed))
    setup.setPlanner(planner_obj)
    setup.setup()
    setup.reset_counters()
    t0 = _time.perf_counter()
    status = setup.solve(float(time))
    elapsed = _time.perf_counter() - t0
    pdef = setup.getProblemDefinition()
    solved = bool(pdef.hasSolution())
    exact = bool(solved and pdef.hasExactSolution())
    traj = None
    goal_distance = float("inf")
    duration = 0.0
    n_controls = 0
    if solved:
        path = setup.getSolutionPath()
        traj = Trajectory.from_path(path, setup)
        goal_distance = float(setup.goal.distance(traj.states[-1]))
        duration = prob.motion_duration(prob, traj.states, traj.controls) if prob.motion_duration else traj.duration
        n_controls = len(traj)
    # the package's planners count their own (batch) propagations; OMPL's go through the setup
    propagations = int(planner_obj.progress().get("propagations", 0)) if spec.python else setup.counters.propagations
    return PlanResult(
        planner=spec.name,
        problem=prob.name,
        seed=seed,
        solved=solved,
        exact=exact,
        time=elapsed,
        nodes=tree_size(setup, planner_obj),
        propagations=int(propagations),
        goal_distance=goal_distance,
        path_duration=duration,
        path_controls=n_controls,
        status=str(status),
        params=dict(prob.params),
        trajectory=traj,
        setup=setup,
        planner_object=planner_obj,
    )
