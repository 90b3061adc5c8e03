"""Generated documentation: the problem and planner parameter tables of the README.

``python -m ompl_taskspace.cli.docs`` rewrites the README's sections between
``<!-- generated:NAME -->`` and ``<!-- /generated:NAME -->`` markers from the registries, so the
documented keys are always the keys the code accepts (a test fails when the README is stale).
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _fmt_default(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, list):
        return " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    text = str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def problem_keys() -> str:
    """Markdown tables of every problem's parameters."""
    from ompl_taskspace.problems import PROBLEMS

    lines: list[str] = []
    # sorted by name: a user's own registered problems sit among the built-in ones
    for name, spec in sorted(PROBLEMS.items()):
        lines += [f"**`{name}`**: {spec.description}.", "", "| key | default | meaning |", "|---|---|---|"]
        for p in spec.params:
            default = _fmt_default(p.default).replace("|", "\\|")
            doc = p.doc + (f" ({', '.join(p.choices)})" if p.choices else "")
            lines.append(f"| `{p.name}` | `{default}` | {doc} |" if default else f"| `{p.name}` | | {doc} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def planner_keys() -> str:
    """Markdown table of every planner and its parameters."""
    from ompl_taskspace.planner_registry import PLANNERS

    lines = ["| planner | what | parameters (default) |", "|---|---|---|"]
    # OMPL's planners first, then the package's, each sorted by name
    for name, spec in sorted(PLANNERS.items(), key=lambda item: (item[1].python, item[0])):
        params = (
            ", ".join(f"`{p.name}` ({_fmt_default(p.default)})" for p in spec.params) or "none exposed by the bindings"
        )
        lines.append(f"| `{name}` | {spec.description} | {params} |")
    return "\n".join(lines) + "\n"


SECTIONS: dict[str, Callable[[], str]] = {"problem-keys": problem_keys, "planner-keys": planner_keys}


def render(text: str) -> str:
    """``text`` with every generated section replaced by its current content."""
    for name, fn in SECTIONS.items():
        pattern = re.compile(rf"(<!-- generated:{name} -->\n).*?(<!-- /generated:{name} -->)", re.S)
        if pattern.search(text):
            body = fn()

            def _replace(m: re.Match[str], body: str = body) -> str:
                return m.group(1) + body + m.group(2)

            text = pattern.sub(_replace, text)
    return text


def main() -> int:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else README
    old = path.read_text(encoding="utf-8")
    new = render(old)
    if new != old:
        path.write_text(new, encoding="utf-8")
        print(f"updated {path}")
    else:
        print(f"{path} is up to date")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
