"""Planning problems: a robot, its dynamics, a world, a start, a goal, a task space, time steps.

A :class:`Problem` is everything :func:`~ompl_taskspace.setup.make_setup` needs to build an
``ompl.control.SimpleSetup``. Problems come from a registry of named builders
(:func:`register_problem`); the built-in ones live in :mod:`ompl_taskspace.problems`, which also
holds the catalogue (:func:`~ompl_taskspace.problems.make_problem`,
:func:`~ompl_taskspace.problems.problem_spec`). Each builder has a typed parameter schema
(:class:`~ompl_taskspace.core.params.Param`) so that ``.cfg`` files and the CLI's ``--set
key=value`` are validated the same way, and an unknown key or a bad value says which keys and
values exist.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import UnknownNameError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.world import World

if TYPE_CHECKING:
    from ompl_taskspace.core.collision import CollisionChecker
    from ompl_taskspace.core.dynamics import Dynamics
    from ompl_taskspace.robots.robot import Robot
    from ompl_taskspace.spaces.state_space import StateLayout
    from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------- goals
@dataclass(frozen=True)
class StateGoal:
    """Goal: weighted ball of radius ``radius`` around the state ``center``."""

    center: FloatArray
    radius: float
    weights: FloatArray | None = None


@dataclass(frozen=True)
class TaskGoal:
    """Goal: ball of radius ``radius`` around ``center`` in ``task_space`` (optional speed bound)."""

    task_space: TaskSpace
    center: FloatArray
    radius: float
    max_speed: float | None = None


# ---------------------------------------------------------------------------- problem
@dataclass
class Problem:
    """A planning problem, ready for :func:`~ompl_taskspace.setup.make_setup`.

    Attributes:
        name: Problem name.
        robot: The robot model.
        dynamics: Propagation model (kinematic or Pinocchio dynamics).
        layout: State space layout (OMPL space and numpy view).
        world: Obstacles.
        checker: Collision checker of robot vs world (and self).
        start: Start state.
        goal: :class:`StateGoal` or :class:`TaskGoal`.
        task_space: The problem's task space (used by TS-RRT, KPIECE/EST projections), if any.
        propagation_step: OMPL propagation step size [s].
        min_control_steps, max_control_steps: Control duration bounds, in steps.
        params: The resolved parameter values (logged with every run).
        description: One-line description.
        extras: What a problem's own planners and replays need besides the above.
        replay_scene: The scene a planned motion of this problem is replayed in (``ompl-taskspace
            plan --rrd``): ``"generic"`` (robot, world, goal, path, controls) or ``"bounding"``
            (the primitives over the terrain, with the contact phases). A name, not a writer: the
            replay layer, above the problems, picks the writer by it
            (:func:`~ompl_taskspace.replay.write_problem_replay`).
        motion_duration: ``(problem, states, controls) -> seconds``: how long a planned motion lasts,
            where a propagation step is not a time (the bounding problem's step is one motion
            primitive of its own length); None: the trajectory's duration.
    """

    name: str
    robot: Robot
    dynamics: Dynamics
    layout: StateLayout
    world: World
    checker: CollisionChecker
    start: FloatArray
    goal: StateGoal | TaskGoal
    task_space: TaskSpace | None = None
    propagation_step: float = 0.05
    min_control_steps: int = 1
    max_control_steps: int = 10
    params: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    extras: dict[str, Any] = field(default_factory=dict)
    replay_scene: str = "generic"
    motion_duration: Callable[[Problem, FloatArray, FloatArray], float] | None = None

    def summary(self) -> str:
        """Short human-readable description (CLI ``list`` and logs)."""
        return (
            f"{self.name}: robot {self.robot.name} ({self.layout.dim}-D state, "
            f"{self.dynamics.control_dim}-D control), {len(self.world.obstacles)} obstacles, "
            f"{self.dynamics.describe()}"
        )


@dataclass(frozen=True)
class ProblemSpec:
    """A named problem builder with its parameter schema."""

    name: str
    description: str
    params: tuple[Param, ...]
    build: Callable[[dict[str, Any]], Problem]

    def param(self, key: str, where: str = "") -> Param:
        for p in self.params:
            if p.name == key:
                return p
        raise UnknownNameError(
            "parameter", key, [p.name for p in self.params], f"{where + ': ' if where else ''}problem '{self.name}'"
        )

    def resolve(self, overrides: Mapping[str, Any], where: str = "") -> dict[str, Any]:
        """Defaults updated with validated ``overrides``."""
        values = {
            p.name: (None if p.default is None else p.parse(p.default, f"default of {self.name}")) for p in self.params
        }
        for key, raw in overrides.items():
            values[key] = self.param(key, where).parse(raw, where)
        return values

    def make(self, overrides: Mapping[str, Any] | None = None, where: str = "", base_dir: str | None = None) -> Problem:
        """Build the problem with the given parameter overrides.

        Args:
            overrides: Parameter values (text as in a ``.cfg`` file, or typed values).
            where: Where the overrides come from (a file name), for error messages.
            base_dir: Directory that relative file paths (URDF, meshes) are resolved from.
        """
        values = self.resolve(overrides or {}, where)
        values["_base_dir"] = base_dir
        problem = self.build(values)
        problem.params = {k: _loggable(v) for k, v in values.items() if not k.startswith("_")}
        return problem


def _loggable(value: Any) -> Any:
    if isinstance(value, list) and value and not isinstance(value[0], int | float):
        return "; ".join(getattr(v, "spec", lambda v=v: str(v))() for v in value)
    return value


PROBLEMS: dict[str, ProblemSpec] = {}


def register_problem(
    name: str, description: str, params: Sequence[Param]
) -> Callable[[Callable[[dict[str, Any]], Problem]], Callable[[dict[str, Any]], Problem]]:
    """Decorator registering a problem builder ``build(values) -> Problem`` under ``name``.

    A problem's numbers are physical quantities: every number or vector parameter that does not
    say otherwise (``Param(finite=False)`` allows ``inf``) is made ``finite`` (finite and within
    :data:`~ompl_taskspace.core.params.MAX_MAGNITUDE`), so ``torque_limit = inf`` or ``1e308`` is
    refused with the key's name instead of failing in the URDF writer or the control sampler.
    """

    def deco(fn: Callable[[dict[str, Any]], Problem]) -> Callable[[dict[str, Any]], Problem]:
        names = [p.name for p in params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"problem '{name}' declares parameters twice: {dup}")
        checked = tuple(
            replace(p, finite=True) if p.finite is None and p.kind in ("float", "int", "floats") else p for p in params
        )
        PROBLEMS[name] = ProblemSpec(name, description, checked, fn)
        return fn

    return deco
