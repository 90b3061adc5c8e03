"""The journal of a benchmark: every finished run on disk the moment it finishes.

``NAME.journal.jsonl`` in the output folder is append-only JSON lines: a header with the
benchmark's fingerprint (:func:`fingerprint`: what decides its runs' results), then one line per
finished run (a :class:`~ompl_taskspace.benchmark.task.RunRecord`), each written with one
``write`` and made durable with ``fsync`` before the runner goes on. The OMPL logs, the database
and the report are built from the journal read back from disk, so however the runner ends
(Ctrl-C, SIGTERM, SIGHUP, SIGKILL, the OOM killer) every run that finished is in the journal, and
``bench --resume`` builds the rest on it.

A line cut short by a kill in the middle of a write (the last one only) is ignored on reading; a
damaged line elsewhere is an error naming the file and the line.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import json
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ompl_taskspace.benchmark.outdir import JOURNAL_SUFFIX, atomic_write_text, fsync_dir
from ompl_taskspace.benchmark.spec import BenchmarkSpec
from ompl_taskspace.benchmark.task import RunRecord, RunTask
from ompl_taskspace.core.exceptions import OmplTaskspaceError

#: the header's format tag
FORMAT = "ompl-taskspace journal 1"


class JournalError(OmplTaskspaceError):
    """A journal that cannot be used: damaged, of another benchmark, or of a changed config."""


def journal_path(spec: BenchmarkSpec) -> Path:
    """Where the journal of ``spec`` is: ``<output>/<name>.journal.jsonl``."""
    return spec.output / f"{spec.name}{JOURNAL_SUFFIX}"


def _text(value: Any) -> Any:
    """A value as JSON can hold it, the same for the same value (numpy arrays and paths as text)."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_text(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _text(v) for k, v in value.items()}
    tolist = getattr(value, "tolist", None)
    return _text(tolist()) if callable(tolist) else str(value)


def fingerprint(spec: BenchmarkSpec) -> dict[str, Any]:
    """What decides the results of a benchmark's runs: problem and its resolved parameters per
    experiment, planners and their parameters, seed, limits, plugins (not ``run_count``: the
    first N runs of a benchmark are the same whatever the number of runs, so a resumed benchmark
    may have more or fewer runs)."""
    return {
        "name": spec.name,
        "problem": spec.problem,
        "experiments": [
            {"label": e.label, "overrides": _text(e.overrides), "resolved": _text(e.resolved)} for e in spec.experiments
        ],
        "planners": [{"kind": p.kind, "label": p.label, "params": _text(p.params)} for p in spec.planners],
        "seed": spec.seed,
        "time_limit": spec.time_limit,
        "mem_limit": spec.mem_limit,
        "kill_after": spec.kill_after,
        "plugins": list(spec.plugins),
    }


def digest(fp: dict[str, Any]) -> str:
    """The SHA-256 of a fingerprint (its canonical JSON)."""
    return hashlib.sha256(json.dumps(fp, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _short(value: Any, width: int = 70) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= width else text[: width - 3] + "..."


def _pair_changes(old: Any, new: Any, form: str, show: Callable[[Any], str]) -> list[str]:
    """The keys whose values differ between two lists of ``(key, value)`` pairs, one phrase each."""
    a, b = dict(map(tuple, old or [])), dict(map(tuple, new or []))
    return [
        form.format(k=k, a=show(a.get(k)), b=show(b.get(k))) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)
    ]


def changes(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """What differs between two fingerprints, one phrase per key (``time_limit: 3 -> 5``)."""
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if a == b:
            continue
        if key == "experiments" and isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                for part in ("label", "overrides", "resolved"):
                    if x.get(part) != y.get(part):
                        if part == "resolved":
                            diff = _pair_changes(x.get(part), y.get(part), "{k}: {a} -> {b}", _short)
                            out.append(f"experiment {i + 1} problem parameters ({'; '.join(diff[:4])})")
                        else:
                            out.append(f"experiment {i + 1} {part}: {_short(x.get(part))} -> {_short(y.get(part))}")
            continue
        if key == "planners" and isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for x, y in zip(a, b, strict=True):
                for part in ("kind", "label", "params"):
                    if x.get(part) != y.get(part):
                        if part == "params":
                            diff = _pair_changes(x.get(part), y.get(part), "{k} {a} -> {b}", str)
                            out.append(f"planner {y.get('label')} parameters ({'; '.join(diff[:4])})")
                        else:
                            out.append(f"planner {part}: {_short(x.get(part))} -> {_short(y.get(part))}")
            continue
        out.append(f"{key}: {_short(a)} -> {_short(b)}")
    return out


# ---------------------------------------------------------------------------- records as JSON
def record_to_json(record: RunRecord) -> dict[str, Any]:
    return _text(dataclasses.asdict(record))


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def record_from_json(data: dict[str, Any]) -> RunRecord:
    task_fields = {f.name for f in dataclasses.fields(RunTask)}
    task = RunTask(**{k: _tuples(v) for k, v in data["task"].items() if k in task_fields})
    record_fields = {f.name for f in dataclasses.fields(RunRecord)} - {"task"}
    values = {k: v for k, v in data.items() if k in record_fields}
    if "enum_lines" in values:
        values["enum_lines"] = tuple(values["enum_lines"])
    return RunRecord(task=task, **values)


# ---------------------------------------------------------------------------- the file
@dataclasses.dataclass
class JournalContents:
    """A journal read back: its header and its runs (file order)."""

    path: Path
    header: dict[str, Any]
    records: list[RunRecord]


def read_journal(path: Path) -> JournalContents:
    """Read a journal; a last line cut short by a kill is dropped.

    Raises:
        JournalError: Not a journal, or a damaged line before the last.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise JournalError(f"{path}: cannot read the journal ({exc.strerror or exc})") from None
    lines = raw.split(b"\n")
    # every line is written whole, newline last: bytes after the last newline are a write cut
    # short by a kill, not a finished run
    complete = lines[:-1]
    if not complete:
        raise JournalError(f"{path}: not a benchmark journal (no header line)")
    try:
        header = json.loads(complete[0])
    except ValueError:
        raise JournalError(f"{path}:1: not a benchmark journal (the header is not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise JournalError(f"{path}:1: not a benchmark journal (expected the format '{FORMAT}')")
    records = []
    for i, line in enumerate(complete[1:], start=2):
        if not line.strip():
            continue
        try:
            records.append(record_from_json(json.loads(line)["record"]))
        except (ValueError, KeyError, TypeError) as exc:
            raise JournalError(f"{path}:{i}: damaged journal line ({type(exc).__name__}: {exc})") from None
    return JournalContents(path, header, records)


def read_resumable(path: Path, spec: BenchmarkSpec) -> JournalContents:
    """The journal at ``path`` if ``spec`` may resume it (what ``--resume`` and ``--dry-run --resume`` read).

    Raises:
        JournalError: The journal is damaged, or was written for another config (the message says what changed).
    """
    contents = read_journal(path)
    fp = fingerprint(spec)
    old = contents.header.get("fingerprint")
    if contents.header.get("digest") != digest(fp) or not isinstance(old, dict):
        what = "; ".join(changes(old, fp)) if isinstance(old, dict) else "the journal has no fingerprint"
        raise JournalError(
            f"cannot resume {spec.name}: the config changed since {path} was written ({what}); "
            "run without --resume to start again"
        )
    return contents


class Journal:
    """An open journal: :meth:`append` makes one finished run durable."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND)
        self.appended = 0

    @classmethod
    def create(cls, path: Path, spec: BenchmarkSpec) -> Journal:
        """A new journal for ``spec`` (replacing an older one at once and atomically)."""
        fp = fingerprint(spec)
        header = {
            "format": FORMAT,
            "name": spec.name,
            "config": str(spec.path),
            "created": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "digest": digest(fp),
            "fingerprint": fp,
        }
        atomic_write_text(path, json.dumps(header, sort_keys=True) + "\n")
        return cls(path)

    @classmethod
    def resume(cls, path: Path, spec: BenchmarkSpec) -> tuple[Journal, list[RunRecord]]:
        """Open the journal of an earlier run of ``spec`` for appending, with its runs.

        Raises:
            JournalError: The journal is damaged, or was written for another config (the message
                says what changed).
        """
        contents = read_resumable(path, spec)
        raw = path.read_bytes()
        if raw and not raw.endswith(b"\n"):  # drop a line cut short by a kill before appending
            with open(path, "r+b") as f:
                f.truncate(raw.rfind(b"\n") + 1)
                f.flush()
                os.fsync(f.fileno())
        return cls(path), contents.records

    def append(self, record: RunRecord) -> None:
        """Write ``record`` as one line and fsync it."""
        line = json.dumps({"record": record_to_json(record)}, sort_keys=True, separators=(",", ":")) + "\n"
        data = line.encode("utf-8")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)
        if self.appended == 0:
            fsync_dir(self.path.parent)
        self.appended += 1

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def latest(records: list[RunRecord], tasks: list[RunTask]) -> Iterator[RunRecord]:
    """The journal's record of each task (the last one written for its key and seed), task order."""
    by_key: dict[tuple[int, int, int, int], RunRecord] = {}
    for r in records:
        by_key[(*r.task.key, r.task.seed)] = r
    for t in tasks:
        found = by_key.get((*t.key, t.seed))
        if found is not None:
            yield found
