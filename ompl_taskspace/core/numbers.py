"""Numbers and vectors written as text: the expressions of ``.cfg`` files and ``--set`` values.

A number is a decimal literal (``2``, ``-0.5``, ``1e-3``), a name (``pi``, ``tau``, ``e``,
``inf``) or an expression of them with ``+ - * / **`` and parentheses (``-3*pi/4``). The grammar
is read by a small recursive-descent parser instead of Python's ``ast``, so that every rule is
explicit:

* hexadecimal, octal and binary literals (``0x10``) and underscores in numbers (``1_000``) are
  refused with that reason (Python would accept them, a ``.cfg`` reader should not guess);
* the nesting depth (parentheses and unary signs) is at most :data:`MAX_DEPTH` and an
  expression at most :data:`MAX_EXPRESSION_CHARS` characters, so no input reaches Python's
  recursion limit;
* the result is a real number: ``(-1)**0.5`` (complex in Python), a division by zero and an
  overflow of finite operands to infinity (``1e308*10``) are refused; ``inf`` written as such
  stays allowed (the parameters that cannot be infinite say so).

A vector is a list of numbers separated by spaces or by one comma (``0 0.5``, ``0, 0.5``); an
empty entry (``0,,0``, a leading or trailing comma) is refused. ``repeat(v, n)`` stands for ``n``
copies of ``v``. :func:`parse_floats` reads the text in one pass (its time is linear in the
text's length) and checks the number of values against a bound *before* expanding any
``repeat``, so ``repeat(0, 1e7)`` fails at once instead of building the list.
"""

from __future__ import annotations

import math
import re

#: the names a number may use (case-insensitive)
NAMES: dict[str, float] = {"pi": math.pi, "inf": math.inf, "e": math.e, "tau": 2 * math.pi}
#: deepest nesting of parentheses and unary signs in one number
MAX_DEPTH = 64
#: longest text of one number expression [characters]
MAX_EXPRESSION_CHARS = 1000
#: most values a vector may have (a vector parameter of known length allows only that many)
MAX_VECTOR_LENGTH = 100_000

_TOKEN = re.compile(r"\s*(?:(\*\*|[-+*/()])|((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)|([A-Za-z_]\w*)|(\S))")
_PLAIN = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


class NumberError(ValueError):
    """A text that is not a number, with the reason.

    Attributes:
        text: The text.
        reason: Why it is not a number.
    """

    def __init__(self, text: str, reason: str) -> None:
        self.text = text
        self.reason = reason
        super().__init__(f"{_clip(text)!r}: {reason}")


def _clip(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


class _Parser:
    """Recursive descent over the tokens of one expression (``expr := term (+|- term)*`` ...)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = self._tokenize(text)
        self.pos = 0
        self.depth = 0

    def _tokenize(self, text: str) -> list[tuple[str, str]]:
        tokens: list[tuple[str, str]] = []
        end = len(text.rstrip())
        pos = 0
        while pos < end:
            m = _TOKEN.match(text, pos)
            if m is None:  # pragma: no cover - the last alternative matches any non-space character
                break
            op, num, name, other = m.groups()
            pos = m.end()
            if other is not None:
                raise NumberError(text, f"unexpected character {other!r}")
            if num is not None:
                nxt = text[pos] if pos < len(text) else ""
                if nxt and nxt in "xXoObB" and num == "0":
                    raise NumberError(text, "hexadecimal, octal and binary numbers are not accepted (write decimals)")
                if nxt == "_":
                    raise NumberError(text, "underscores in numbers are not accepted (write 1000, not 1_000)")
                if nxt and (nxt.isalnum() or nxt == "."):
                    raise NumberError(text, f"malformed number near {text[m.start(2) : pos + 1]!r}")
                tokens.append(("num", num))
            elif name is not None:
                if name.lower() == "nan":
                    raise NumberError(text, "NaN is not accepted")
                if name.lower() not in NAMES:
                    raise NumberError(text, f"unknown name {name!r} (known: {', '.join(sorted(NAMES))})")
                tokens.append(("name", name.lower()))
            else:
                tokens.append(("op", op))
        return tokens

    def peek(self) -> str | None:
        return self.tokens[self.pos][1] if self.pos < len(self.tokens) else None

    def take(self) -> tuple[str, str]:
        if self.pos >= len(self.tokens):
            raise NumberError(self.text, "the expression ends too early")
        tok = self.tokens[self.pos]
        self.pos += 1
        return tok

    def parse(self) -> float:
        if not self.tokens:
            raise NumberError(self.text, "empty")
        value = self.expr()
        if self.pos != len(self.tokens):
            raise NumberError(self.text, f"unexpected {self.tokens[self.pos][1]!r}")
        return value

    def _enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise NumberError(self.text, f"nested deeper than {MAX_DEPTH} levels")

    def expr(self) -> float:
        value = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[1]
            rhs = self.term()
            value = self._apply(op, value, rhs)
        return value

    def term(self) -> float:
        value = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take()[1]
            rhs = self.unary()
            value = self._apply(op, value, rhs)
        return value

    def unary(self) -> float:
        if self.peek() in ("+", "-"):
            op = self.take()[1]
            self._enter()
            v = self.unary()
            self.depth -= 1
            return -v if op == "-" else v
        return self.power()

    def power(self) -> float:
        base = self.atom()
        if self.peek() == "**":  # right-associative, binds tighter than a unary sign on its left
            self.take()
            self._enter()
            exponent = self.unary()
            self.depth -= 1
            return self._apply("**", base, exponent)
        return base

    def atom(self) -> float:
        kind, tok = self.take()
        if kind == "num":
            return _literal(tok)
        if kind == "name":
            return NAMES[tok]
        if tok == "(":
            self._enter()
            v = self.expr()
            self.depth -= 1
            if self.peek() != ")":
                raise NumberError(self.text, "a '(' is not closed")
            self.take()
            return v
        raise NumberError(self.text, f"unexpected {tok!r}")

    def _apply(self, op: str, a: float, b: float) -> float:
        try:
            if op == "+":
                r = a + b
            elif op == "-":
                r = a - b
            elif op == "*":
                r = a * b
            elif op == "/":
                r = a / b
            else:
                r = a**b
        except ZeroDivisionError:
            raise NumberError(self.text, "division by zero") from None
        except OverflowError:
            raise NumberError(self.text, "the result is too large for a floating-point number") from None
        if isinstance(r, complex):
            raise NumberError(self.text, "the result is not a real number")
        if math.isinf(r) and math.isfinite(a) and math.isfinite(b):
            raise NumberError(self.text, "the result is too large for a floating-point number")
        return r


def eval_number(text: str) -> float:
    """Evaluate a number expression (see the module docstring for the grammar and its limits).

    Raises:
        NumberError: The text is not a number; the reason says why.
    """
    if len(text) > MAX_EXPRESSION_CHARS:
        raise NumberError(text, f"longer than {MAX_EXPRESSION_CHARS} characters")
    if _PLAIN.fullmatch(text.strip()):  # the common case, without the parser
        return _literal(text)
    return _Parser(text).parse()


def _literal(text: str) -> float:
    value = float(text)
    if math.isinf(value):  # a literal beyond the largest double (1e400)
        raise NumberError(text, "the number is too large for a floating-point number")
    return value


_PIECE = re.compile(r"[(),]|\s+|[^\s(),]+")
_REPEAT = re.compile(r"repeat\s*\((.*)\)", re.S)


def _split_top(text: str) -> list[str]:
    """``text`` split at the commas outside parentheses."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return parts


def parse_floats(text: str, max_length: int = MAX_VECTOR_LENGTH) -> list[float]:
    """A list of numbers separated by spaces or one comma; ``repeat(v, n)`` expands to ``n`` copies of ``v``.

    Args:
        text: The vector's text.
        max_length: Most values the vector may have; checked before any ``repeat`` is expanded.

    Raises:
        NumberError: An entry is not a number, an entry is empty (``0,,0``), the parentheses do
            not match, a ``repeat`` is malformed, or the vector has more than ``max_length`` values.
    """
    items: list[str] = []
    cur: list[str] = []
    depth = 0
    commas = 0  # commas since the last entry

    def push() -> None:
        items.append("".join(cur).strip())
        cur.clear()
        if len(items) > max_length:
            raise NumberError(text, f"more than {max_length} values")

    for m in _PIECE.finditer(text):
        piece = m.group()
        if depth == 0 and (piece == "," or piece.isspace()):
            if cur:
                push()
                commas = 0
            if piece == ",":
                commas += 1
                if commas > 1 or not items:
                    raise NumberError(text, f"entry {len(items) + 1} is empty (two commas, or a leading comma)")
            continue
        if piece == "(":
            depth += 1
        elif piece == ")":
            depth -= 1
            if depth < 0:
                raise NumberError(text, "a ')' has no matching '('")
        cur.append(piece)
    if depth:
        raise NumberError(text, "a '(' is not closed")
    if cur:
        push()
    elif commas:
        raise NumberError(text, "the last entry is empty (a trailing comma)")
    out: list[float] = []
    for i, item in enumerate(items, start=1):
        rep = _REPEAT.fullmatch(item)
        if rep:
            args = _split_top(rep.group(1))
            if len(args) != 2:
                raise NumberError(item, "repeat takes two arguments: repeat(value, count)")
            value = _entry(args[0].strip(), i)
            count = _entry(args[1].strip(), i)
            if not (math.isfinite(count) and count >= 0 and count == int(count)):
                raise NumberError(item, "the count of repeat(value, count) must be a non-negative integer")
            if len(out) + count + (len(items) - i) > max_length:
                raise NumberError(text, f"more than {max_length} values (entry {i}: {_clip(item)})")
            out.extend([value] * int(count))
        else:
            out.append(_entry(item, i))
    return out


def _entry(item: str, index: int) -> float:
    if _PLAIN.fullmatch(item):
        return _literal(item)
    try:
        return eval_number(item)
    except NumberError as exc:
        raise NumberError(item, f"entry {index}: {exc.reason}") from None
