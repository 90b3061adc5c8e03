"""Values a benchmark run's ``RESULTS.md`` records, for the report scripts next to this file.

``ompl-taskspace bench`` writes every problem parameter the run was built with into RESULTS.md's
problem-parameter table, and the config's text into its ``## Config`` block; ``summary.json``
holds neither. The scripts import this module as ``results_md`` (run as ``python benchmarks/X.py``,
the folder is on ``sys.path``). It also holds the one parser of the scripts' seed lists
(:func:`parse_seeds`, an ``argparse`` type).
"""

from __future__ import annotations

import argparse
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


def parse_seeds(text: str) -> list[int]:
    """A seed list: ``"1-4,7"`` -> ``[1, 2, 3, 4, 7]`` (positive integers and ascending ranges, spaces allowed).

    For ``argparse`` (``type=parse_seeds``) and direct calls alike: anything else (an empty list, a word, a zero
    or negative seed, a descending range) raises :class:`argparse.ArgumentTypeError` with one message that
    names the text and the form expected (argparse prints it as the option's error and exits with status 2).
    """
    error = argparse.ArgumentTypeError(
        f"{text!r} is not a seed list: positive integers and ascending ranges, e.g. 1-5 or 1,3,7 or 1-4,9"
    )
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        lo, dash, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi if dash else lo)
        except ValueError:
            raise error from None
        if a < 1 or b < a:
            raise error
        seeds.extend(range(a, b + 1))
    if not seeds:
        raise error
    return seeds
