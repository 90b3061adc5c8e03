"""OMPL.app-style ``.cfg`` files: ``[problem]``, ``[benchmark]`` and ``[planner]`` sections.

The format is OMPL.app's INI dialect (``key = value`` lines under ``[section]`` headers;
``#`` or ``;`` at the start of a line begins a comment; an indented line continues the previous
value). Unlike Python's ``configparser`` this reader keeps every entry's line number, so every
error names the file, the line and the key, and it allows repeated keys where OMPL.app does
(``rrt =`` twice in ``[planner]`` adds two planners). A UTF-8 byte-order mark at the start of
the file is ignored.

``[problem]`` either names a built-in problem (``name = pendulum``), every other key overriding
one of its parameters, or describes one from parts (``robot = path/to/robot.urdf`` plus world,
start, goal and task-space keys; the ``urdf`` problem's parameters). Relative paths are
resolved from the file's folder.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ompl_taskspace.core.exceptions import ConfigError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.core.problem import Problem
from ompl_taskspace.problems import problem_spec

SECTIONS = ("problem", "benchmark", "planner")
#: largest config file read [bytes]
MAX_CONFIG_BYTES = 16 * 1024 * 1024
_HEADER = re.compile(r"^\[\s*([^\]]*?)\s*\]\s*$")
_ENTRY = re.compile(r"^([^=:]+?)\s*[=:]\s*(.*)$")


@dataclass
class Entry:
    """One ``key = value`` line."""

    section: str
    key: str
    value: str
    line: int


@dataclass
class Config:
    """A parsed ``.cfg`` file: entries in file order, with line numbers."""

    path: Path
    entries: list[Entry] = field(default_factory=list)

    def section(self, name: str) -> list[Entry]:
        return [e for e in self.entries if e.section == name]

    def has_section(self, name: str) -> bool:
        return any(e.section == name for e in self.entries) or name in self._headers

    _headers: set[str] = field(default_factory=set)

    def error(self, entry: Entry | None, message: str) -> ConfigError:
        return ConfigError(message, self.path, entry.line if entry else None, entry.key if entry else None)

    def __iter__(self) -> Iterator[Entry]:
        return iter(self.entries)


def read_config(path: str | Path, sections: tuple[str, ...] = SECTIONS) -> Config:
    """Read a ``.cfg`` file; an unknown section or a malformed line is a :class:`ConfigError`."""
    p = Path(path)
    if not p.exists():
        raise ConfigError("no such file", p)
    if not p.is_file():
        raise ConfigError("not a file", p)
    try:
        size = p.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(f"the file has {size} bytes, more than the {MAX_CONFIG_BYTES} a config may have", p)
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read the file: {exc}", p) from None
    return parse_config(text, p, sections)


def parse_config(text: str, path: str | Path = "<config>", sections: tuple[str, ...] = SECTIONS) -> Config:
    """Parse ``.cfg`` text (see :func:`read_config`)."""
    cfg = Config(Path(path))
    # a byte-order mark (written by some Windows editors) is not part of the first line
    text = text.removeprefix("\ufeff")
    current: str | None = None
    last: Entry | None = None
    seen_headers: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if not stripped or stripped[0] in "#;":
            continue
        if raw[0] in " \t" and last is not None and not _HEADER.match(stripped):
            last.value = f"{last.value} {stripped}".strip() if last.value else stripped
            continue
        header = _HEADER.match(stripped)
        if header:
            current = header.group(1).lower()
            if current not in sections:
                raise ConfigError(
                    f"unknown section [{header.group(1)}]; valid sections are: {', '.join(sections)}", cfg.path, lineno
                )
            if current in seen_headers:  # merged silently before: a pasted section's keys mixed into the first
                raise ConfigError(
                    f"section [{current}] appears twice (first at line {seen_headers[current]}); give its keys once",
                    cfg.path,
                    lineno,
                )
            seen_headers[current] = lineno
            cfg._headers.add(current)
            last = None
            continue
        m = _ENTRY.match(stripped)
        if not m:
            raise ConfigError(
                f"cannot read '{stripped}': expected 'key = value' or a [section] header", cfg.path, lineno
            )
        if current is None:
            raise ConfigError(
                f"'{m.group(1).strip()}' comes before any [section] header", cfg.path, lineno, m.group(1).strip()
            )
        last = Entry(current, m.group(1).strip(), m.group(2).strip(), lineno)
        cfg.entries.append(last)
    return cfg


def problem_overrides(cfg: Config, allow_sweeps: bool = False) -> tuple[str, dict[str, str], dict[str, Entry]]:
    """The problem name and its raw overrides from ``[problem]``, with each key's entry."""
    entries = cfg.section("problem")
    if not entries and not cfg.has_section("problem"):
        raise ConfigError("there is no [problem] section", cfg.path)
    seen: dict[str, Entry] = {}
    for e in entries:
        if e.key in seen:
            raise cfg.error(e, f"given twice in [problem] (first at line {seen[e.key].line})")
        seen[e.key] = e
    if "name" in seen:
        name = seen["name"].value
        if "robot" in seen and name != "urdf":
            raise cfg.error(
                seen["robot"], f"'robot' describes a problem from parts; it cannot be combined with name = {name}"
            )
    elif "robot" in seen:
        name = "urdf"
    else:
        raise ConfigError("[problem] needs 'name = <problem>' or 'robot = <file.urdf>'", cfg.path)
    try:
        spec = problem_spec(name)
    except UnknownNameError as exc:
        raise cfg.error(seen.get("name"), str(exc)) from None
    overrides: dict[str, str] = {}
    where: dict[str, Entry] = {}
    for key, e in seen.items():
        if key == "name":
            continue
        try:
            spec.param(key)
        except UnknownNameError as exc:
            raise cfg.error(e, str(exc)) from None
        overrides[key] = e.value
        where[key] = e
    return name, overrides, where


def problem_from_config(cfg: Config, extra: dict[str, str] | None = None) -> Problem:
    """Build the problem of ``[problem]`` (plus ``extra`` overrides, e.g. the CLI's ``--set``)."""
    name, overrides, where = problem_overrides(cfg)
    spec = problem_spec(name)
    for key, value in overrides.items():
        try:
            spec.param(key).parse(value)
        except OmplTaskspaceError as exc:
            raise cfg.error(where[key], str(exc)) from None
    extra = dict(extra or {})
    for key, value in extra.items():  # a bad --set value is the command line's, not a line of the file
        spec.param(key, "--set").parse(value, "--set")
    overrides.update(extra)
    try:
        return spec.make(overrides, base_dir=str(cfg.path.parent.resolve()))
    except ConfigError:
        raise
    except OmplTaskspaceError as exc:
        exc_key = getattr(exc, "key", None)
        if isinstance(exc_key, str) and exc_key in extra:
            raise OmplTaskspaceError(f"--set: {exc} (with [problem] of {cfg.path})") from None
        if isinstance(exc_key, str) and exc_key in where:
            raise cfg.error(where[exc_key], str(exc)) from None
        raise ConfigError(str(exc), cfg.path) from None
