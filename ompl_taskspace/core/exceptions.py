"""The package's exceptions: one root class, subclasses that say what was valid.

Every error a user can cause (a wrong name, a malformed file, an invalid start state) is an
:class:`OmplTaskspaceError`. The CLI prints its message and exits non-zero; Python callers can
catch the root class or a specific subclass and read its structured fields.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any


class OmplTaskspaceError(Exception):
    """Root of every error raised by ompl-taskspace for bad input or an impossible request."""


def _choices(valid: Iterable[str]) -> str:
    items = sorted(set(valid))
    return ", ".join(items) if items else "(none)"


class UnknownNameError(OmplTaskspaceError, KeyError):
    """A name (problem, planner, robot, frame, parameter, ...) that is not known.

    Attributes:
        kind: What kind of name it is ("problem", "frame", ...).
        name: The name that was asked for.
        valid: The names that would have been accepted.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str], where: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(set(valid))
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}unknown {kind} '{name}' (valid: {_choices(self.valid)})")

    def __str__(self) -> str:  # KeyError would add quotes around the message
        return str(self.args[0])


class UnknownOptionError(UnknownNameError, TypeError):
    """An options class given a keyword it has no field for (a TypeError, as Python's own for a keyword argument)."""


def checked_options(cls: Any) -> Any:
    """Make a dataclass of options refuse an unknown keyword with its valid field names (a class decorator, above
    ``@dataclass``): Python's own error names the keyword but not the options there are."""
    import dataclasses
    import functools

    names = [f.name for f in dataclasses.fields(cls)]
    init = cls.__init__

    @functools.wraps(init)
    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        for key in kwargs:
            if key not in names:
                raise UnknownOptionError(f"{cls.__name__} option", key, names)
        init(self, *args, **kwargs)

    cls.__init__ = __init__
    return cls


class InvalidValueError(OmplTaskspaceError, ValueError):
    """A value that has the wrong type or is out of range.

    Attributes:
        key: The parameter or field the value was given for.
        value: The offending value (as given).
        expected: What would have been accepted.
    """

    def __init__(self, key: str, value: object, expected: str, where: str = "") -> None:
        self.key = key
        self.value = value
        self.expected = expected
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}invalid value {_clip(value)} for '{key}': expected {expected}")


def _clip(value: object, limit: int = 120) -> str:
    """``repr(value)``, its head and length when long (a message stays one readable line)."""
    if isinstance(value, list | tuple) and len(value) > 16:  # no repr of a huge list just to cut it
        head = ", ".join(repr(v) for v in value[:8])
        return f"[{head}, ... ({len(value)} values)]"
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class ConfigError(OmplTaskspaceError, ValueError):
    """A malformed configuration file (`.cfg`), with the file, line and key it concerns."""

    def __init__(
        self, message: str, path: str | Path | None = None, line: int | None = None, key: str | None = None
    ) -> None:
        self.path = str(path) if path is not None else None
        self.line = line
        self.key = key
        where = ""
        if self.path is not None:
            where = self.path
            if line is not None:
                where += f":{line}"
            where += ": "
        keypart = f"key '{key}': " if key else ""
        super().__init__(f"{where}{keypart}{message}")


class RobotModelError(OmplTaskspaceError):
    """A robot description that cannot be loaded (missing file, malformed URDF, unsupported joint)."""

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = str(path) if path is not None else None
        super().__init__(f"{self.path}: {message}" if self.path else message)


class InvalidProblemError(OmplTaskspaceError, ValueError):
    """A planning problem that cannot be solved as posed (start in collision, goal out of reach...)."""


class PlannerError(OmplTaskspaceError):
    """A planner that cannot run on the given setup (missing task space, wrong control space...)."""


class ControllerError(OmplTaskspaceError):
    """A task-space controller that cannot produce a command (rank condition failed, ...)."""


class MalformedCommandError(ControllerError):
    """A controller returned something that is no command at all (a control of the wrong size, not a
    vector, a duration below one step): a defect of the controller, not a refusal."""


class RankConditionError(ControllerError):
    """Partial feedback linearization refused: the task is not controllable through the actuators.

    Attributes:
        task: Name of the task whose rank condition ``rank Hbar = p`` failed.
        margin: Smallest singular value of ``Hbar`` at the state [-].
        threshold: The smallest margin the controller accepts [-].
        dimension: Task dimension ``p``.
        actuated: Number of actuated joints ``m``.
    """

    def __init__(self, task: str, margin: float, threshold: float, dimension: int, actuated: int) -> None:
        self.task = task
        self.margin = float(margin)
        self.threshold = float(threshold)
        self.dimension = int(dimension)
        self.actuated = int(actuated)
        super().__init__(
            f"rank condition failed for task '{task}': smallest singular value of Hbar = H2 - H1 M11^-1 M12 is "
            f"{margin:.3g} < {threshold:.3g} (p = {dimension} task coordinates, m = {actuated} actuated joints"
            f"{'; p > m can never hold' if dimension > actuated else ''}); the task is not controllable through "
            "the actuators at this state"
        )
