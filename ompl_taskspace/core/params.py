"""Typed parameters: the schema of every problem and planner key, and the text values they parse.

Values in ``.cfg`` files and on the command line are text; :meth:`Param.parse` reads them. Numbers
may be simple expressions without spaces (``pi/2``, ``-3*pi/4``, ``1e-3``, ``inf``); lists are
separated by spaces or commas, and ``repeat(v,n)`` stands for ``n`` copies of ``v``.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.core.world import parse_obstacles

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
