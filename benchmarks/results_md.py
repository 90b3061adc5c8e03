"""Values a benchmark run's ``RESULTS.md`` records, for the report scripts next to this file.

``ompl-taskspace bench`` writes every problem parameter the run was built with into RESULTS.md's
problem-parameter table, and the config's text into its ``## Config`` block; ``summary.json``
holds neither. The scripts import this module as ``results_md`` (run as ``python benchmarks/X.py``,
the folder is on ``sys.path``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any


def _text(results: Path) -> str | None:
    return results.read_text(encoding="utf-8") if results.exists() else None


def problem_parameter(results: Path, key: str) -> str | None:
    """The value of problem parameter ``key`` in RESULTS.md's table (None: no file or no row)."""
    text = _text(results)
    found = re.search(rf"^\| {re.escape(key)} \| ([^|]+?) \|", text, re.M) if text else None
    return found.group(1).strip() if found else None


def config_value(results: Path, key: str) -> str | None:
    """The value of ``key = value`` in the config text RESULTS.md embeds (None: no file or no line)."""
    text = _text(results)
    block = re.search(r"^```ini\n(.*?)^```", text, re.M | re.S) if text else None
    found = re.search(rf"^{re.escape(key)}\s*=\s*(.+?)\s*$", block.group(1), re.M) if block else None
    return found.group(1) if found else None


def fixed_values(summary: dict[str, Any]) -> dict[str, str]:
    """Problem values that no experiment of a ``summary.json`` carries because they were not swept:
    a single value in the config's ``[problem]`` or a ``--set key=value`` of the command (a
    narrowed sweep), as text."""
    fixed: dict[str, str] = {}
    section = ""
    for line in summary.get("config", "").splitlines():
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[]").strip()
        elif section == "problem" and "=" in line and not line.startswith(("#", ";")):
            key, value = (t.strip() for t in line.split("=", 1))
            if "," not in value and "|" not in value:
                fixed[key] = value
    for m in re.finditer(r"--set\s+['\"]?(?:problem\.)?(\w+)=([^\s'\"]+)", summary.get("command", "")):
        if "," not in m.group(2):
            fixed[m.group(1)] = m.group(2)
    return fixed


def emit(text: str, out: Path | None) -> None:
    """Print a generated report and, when ``out`` is given, write it there (parent folders made)."""
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
    print(text)
