"""Typed parameters: the schema of every problem and planner key, and the text values they parse.

Values in ``.cfg`` files and on the command line are text; :meth:`Param.parse` reads them. Numbers
may be simple expressions (``pi/2``, ``-3*pi/4``, ``1e-3``, ``inf``); lists are separated by
spaces or one comma, and ``repeat(v,n)`` stands for ``n`` copies of ``v`` (the grammar, its
limits and what it refuses: :mod:`ompl_taskspace.core.numbers`). An integer parameter refuses a
non-integer or non-finite value; a vector of known ``length`` refuses more values before it
expands any ``repeat``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.core.numbers import MAX_VECTOR_LENGTH, NumberError, eval_number, parse_floats
from ompl_taskspace.core.world import parse_obstacles

# ---------------------------------------------------------------------------- values
# the number and vector grammar lives in core/numbers.py (re-exported here)
__all__ = ["NumberError", "Param", "eval_number", "parse_floats"]


#: largest magnitude of a number of a ``finite`` parameter: beyond it products of a few
#: quantities (mass x length^2, a bound's span high - low) overflow double precision, and
#: no robot, scene or duration needs it in its unit (m, kg, N m, s, rad/s)
MAX_MAGNITUDE = 1e9
#: largest magnitude of an integer of a ``finite`` parameter (OMPL's counts are 32-bit)
MAX_INT = 2**31 - 1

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
        finite: For numbers and vectors: True, every value is finite and within
            ``[-MAX_MAGNITUDE, MAX_MAGNITUDE]`` (an integer within ``+-MAX_INT``) unless ``low``/``high``
            say otherwise; False, the same but ``inf`` (or ``-inf``) is allowed too; None (the
            default of a bare ``Param``), any number but NaN. A registered problem's parameters are
            made ``finite = True`` unless they declare ``finite = False``
            (:func:`~ompl_taskspace.core.problem.register_problem`).
    """

    name: str
    kind: str
    default: Any
    doc: str
    choices: tuple[str, ...] = ()
    low: float | None = None
    high: float | None = None
    length: int | None = None
    finite: bool | None = None

    def parse(self, value: Any, where: str = "") -> Any:
        """Validate ``value`` (text or an already typed value) and return the typed value."""
        try:
            typed = self._convert(value)
        except OmplTaskspaceError as exc:  # a nested parser (obstacles) already says what is wrong
            raise InvalidValueError(self.name, value, f"{self.expected()} ({exc})", where) from None
        except NumberError as exc:
            raise InvalidValueError(self.name, value, f"{self.expected()} ({exc.reason})", where) from None
        except (ValueError, TypeError, OverflowError):
            raise InvalidValueError(self.name, value, self.expected(), where) from None
        self._check(typed, value, where)
        return typed

    def bounds(self) -> tuple[float, float]:
        """The inclusive range of a number (of each entry of a vector) this parameter accepts."""
        if self.finite is None:
            big = math.inf
        else:
            big = MAX_INT if self.kind == "int" else MAX_MAGNITUDE
        low = self.low if self.low is not None else -big
        high = self.high if self.high is not None else big
        return low, high

    def expected(self) -> str:
        rng = ""
        low, high = self.bounds()
        if (low, high) != (-math.inf, math.inf):
            rng = f" in [{low}, {high}]"
        orinf = " or inf" if self.finite is False else ""
        return {
            "float": f"a number{rng}{orinf}",
            "int": f"an integer{rng}",
            "bool": "true or false",
            "str": "a text",
            "path": "a file path",
            "floats": f"{self.length if self.length else 'a list of'} numbers separated by spaces"
            + (f", each{rng}" if rng else ""),
            "obstacles": "obstacles like circle(0.5, 0.2, 0.1); rect(0, 1, 0.2, 0.4)",
            "choice": f"one of {', '.join(self.choices)}",
        }[self.kind]

    def _convert(self, value: Any) -> Any:
        text = value if isinstance(value, str) else None
        if self.kind == "float":
            return eval_number(text) if text is not None else float(value)
        if self.kind == "int":
            v = eval_number(text) if text is not None else value
            if isinstance(v, bool) or not math.isfinite(float(v)):
                raise NumberError(str(value), "not a finite integer")
            if float(v) != int(v):
                raise NumberError(str(value), "not an integer")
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
            limit = self.length if self.length is not None else MAX_VECTOR_LENGTH
            if text is not None:
                return parse_floats(text, limit)
            arr = np.asarray(value, dtype=float).reshape(-1)
            if arr.size > limit:
                raise NumberError(f"{arr.size} values", f"more than {limit} values")
            return [float(v) for v in arr]
        if self.kind == "obstacles":
            return parse_obstacles(text) if text is not None else list(value)
        raise ValueError(self.kind)

    def _in_range(self, v: float) -> bool:
        if math.isnan(v):
            return False
        if math.isinf(v) and self.finite is False:  # inf allowed; the explicit bounds still apply
            low = self.low if self.low is not None else -math.inf
            high = self.high if self.high is not None else math.inf
            return low <= v <= high
        low, high = self.bounds()
        return low <= v <= high

    def _check(self, typed: Any, raw: Any, where: str) -> None:
        if self.kind in ("float", "int"):
            if not self._in_range(typed):
                raise InvalidValueError(self.name, raw, self.expected(), where)
        if self.kind == "floats":
            if self.length is not None and len(typed) != self.length:
                raise InvalidValueError(self.name, raw, self.expected(), where)
            if any(math.isnan(v) for v in typed):
                raise InvalidValueError(self.name, raw, "numbers, not NaN", where)
            if not all(self._in_range(v) for v in typed):
                raise InvalidValueError(self.name, raw, self.expected(), where)
