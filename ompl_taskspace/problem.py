"""Planning problems: a robot, its dynamics, a world, a start, a goal, a task space, time steps.

A :class:`Problem` is everything :func:`~ompl_taskspace.simple_setup.make_setup` needs to build an
``ompl.control.SimpleSetup``. Problems come from a registry of named builders
(:func:`register_problem`, see :mod:`ompl_taskspace.problems` for the built-in ones), each with a
typed parameter schema (:class:`Param`) so that ``.cfg`` files and the CLI's ``--set key=value``
are validated the same way, and an unknown key or a bad value says which keys and values exist.

Values in files and on the command line are text; :func:`parse_value` reads them. Numbers may be
simple expressions without spaces (``pi/2``, ``-3*pi/4``, ``1e-3``, ``inf``); lists are separated
by spaces or commas, and ``repeat(v,n)`` stands for ``n`` copies of ``v``.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.exceptions import InvalidValueError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.world import World, parse_obstacles

if TYPE_CHECKING:
    from pathlib import Path

    from ompl_taskspace.collision import CollisionChecker
    from ompl_taskspace.dynamics import Dynamics
    from ompl_taskspace.robots.robot import Robot
    from ompl_taskspace.spaces.state_space import StateLayout
    from ompl_taskspace.spaces.task_space import TaskSpace
    from ompl_taskspace.trajectory import Trajectory

FloatArray = NDArray[np.float64]

# ---------------------------------------------------------------------------- values
_BINOPS: dict[type, Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_NAMES = {"pi": math.pi, "inf": math.inf, "e": math.e, "tau": 2 * math.pi}


def eval_number(text: str) -> float:
    """Evaluate a numeric expression: numbers, ``pi``, ``inf``, ``+ - * / **``, parentheses."""

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id.lower() in _NAMES:
            return _NAMES[node.id.lower()]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(text)

    try:
        return ev(ast.parse(text.strip(), mode="eval"))
    except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, TypeError):
        raise ValueError(text) from None


_REPEAT = re.compile(r"repeat\(([^,()]+),([^,()]+)\)")


def parse_floats(text: str) -> list[float]:
    """A list of numbers separated by spaces or commas; ``repeat(v,n)`` expands."""
    out: list[float] = []
    compact = re.sub(r"repeat\s*\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)", r"repeat(\1,\2)", text)
    for tok in [t for t in re.split(r"[\s,]+(?![^()]*\))", compact.strip()) if t]:
        m = _REPEAT.fullmatch(tok)
        if m:
            value = eval_number(m.group(1))
            count = eval_number(m.group(2))
            if count != int(count) or count < 0:
                raise ValueError(tok)
            out += [value] * int(count)
        else:
            out.append(eval_number(tok))
    return out


_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Param:
    """One parameter of a problem.

    Attributes:
        name: Key in ``.cfg`` files and ``--set``.
        kind: ``"float"``, ``"int"``, ``"bool"``, ``"str"``, ``"floats"`` (a vector),
            ``"obstacles"``, ``"choice"`` or ``"path"``.
        default: Default value (None: unset, the builder decides).
        doc: One-line description with units.
        choices: Valid values of a ``"choice"``.
        low, high: Inclusive range of numeric values.
        length: Required length of a ``"floats"`` value (None: any).
    """

    name: str
    kind: str
    default: Any
    doc: str
    choices: tuple[str, ...] = ()
    low: float | None = None
    high: float | None = None
    length: int | None = None

    def parse(self, value: Any, where: str = "") -> Any:
        """Validate ``value`` (text or an already typed value) and return the typed value."""
        try:
            typed = self._convert(value)
        except OmplTaskspaceError as exc:  # a nested parser (obstacles) already says what is wrong
            raise InvalidValueError(self.name, value, f"{self.expected()} ({exc})", where) from None
        except (ValueError, TypeError):
            raise InvalidValueError(self.name, value, self.expected(), where) from None
        self._check(typed, value, where)
        return typed

    def expected(self) -> str:
        rng = ""
        if self.low is not None or self.high is not None:
            rng = (
                f" in [{self.low if self.low is not None else '-inf'}, {self.high if self.high is not None else 'inf'}]"
            )
        return {
            "float": f"a number{rng}",
            "int": f"an integer{rng}",
            "bool": "true or false",
            "str": "a text",
            "path": "a file path",
            "floats": f"{self.length if self.length else 'a list of'} numbers separated by spaces",
            "obstacles": "obstacles like circle(0.5, 0.2, 0.1); rect(0, 1, 0.2, 0.4)",
            "choice": f"one of {', '.join(self.choices)}",
        }[self.kind]

    def _convert(self, value: Any) -> Any:
        text = value if isinstance(value, str) else None
        if self.kind == "float":
            return eval_number(text) if text is not None else float(value)
        if self.kind == "int":
            v = eval_number(text) if text is not None else value
            if isinstance(v, bool) or float(v) != int(v):
                raise ValueError(value)
            return int(v)
        if self.kind == "bool":
            if isinstance(value, bool):
                return value
            if text is not None and text.strip().lower() in _TRUE | _FALSE:
                return text.strip().lower() in _TRUE
            raise ValueError(value)
        if self.kind in ("str", "path"):
            if text is None:
                raise TypeError(value)
            return text.strip()
        if self.kind == "choice":
            v = str(value).strip()
            if v not in self.choices:
                raise ValueError(value)
            return v
        if self.kind == "floats":
            return (
                parse_floats(text)
                if text is not None
                else [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]
            )
        if self.kind == "obstacles":
            return parse_obstacles(text) if text is not None else list(value)
        raise ValueError(self.kind)

    def _check(self, typed: Any, raw: Any, where: str) -> None:
        if self.kind in ("float", "int"):
            if (
                math.isnan(typed)
                or (self.low is not None and typed < self.low)
                or (self.high is not None and typed > self.high)
            ):
                raise InvalidValueError(self.name, raw, self.expected(), where)
        if self.kind == "floats":
            if self.length is not None and len(typed) != self.length:
                raise InvalidValueError(self.name, raw, self.expected(), where)
            if any(math.isnan(v) for v in typed):
                raise InvalidValueError(self.name, raw, "numbers, not NaN", where)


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
    """A planning problem, ready for :func:`~ompl_taskspace.simple_setup.make_setup`.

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
        write_replay: ``(path, problem, trajectory) -> Path``: the problem's own Rerun replay of a
            planned motion (``ompl-taskspace plan --rrd``); None: the generic
            :func:`~ompl_taskspace.replay.write_rrd`.
        motion_duration: ``(problem, trajectory) -> seconds``: how long a planned motion lasts,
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
    write_replay: Callable[[str | Path, Problem, Trajectory], Path] | None = None
    motion_duration: Callable[[Problem, Trajectory], float] | None = None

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
    """Decorator registering a problem builder ``build(values) -> Problem`` under ``name``."""

    def deco(fn: Callable[[dict[str, Any]], Problem]) -> Callable[[dict[str, Any]], Problem]:
        names = [p.name for p in params]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"problem '{name}' declares parameters twice: {dup}")
        PROBLEMS[name] = ProblemSpec(name, description, tuple(params), fn)
        return fn

    return deco


def problem_spec(name: str, where: str = "") -> ProblemSpec:
    """The registered problem ``name``; an unknown name lists the registered ones."""
    import ompl_taskspace.problems  # noqa: F401  (registers the built-in problems)

    if name not in PROBLEMS:
        raise UnknownNameError("problem", name, PROBLEMS, where)
    return PROBLEMS[name]


def make_problem(
    name: str, overrides: Mapping[str, Any] | None = None, where: str = "", base_dir: str | None = None
) -> Problem:
    """Build the named problem with parameter overrides (text or typed values)."""
    return problem_spec(name, where).make(overrides or {}, where, base_dir)
