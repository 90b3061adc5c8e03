"""The output folder of a benchmark: checked before the first run, written atomically, cleaned by exact name.

* :func:`check_output_dir` runs before any run starts: the folder is created if needed and must be
  a writable folder (a test file as long as the benchmark's longest file name, named like none of
  its outputs, is created and removed, which also catches a name too long for the file system and
  read-only or pseudo file systems), with
  enough free space for the journal and the outputs (:func:`space_needed`), and must not hold
  another benchmark's outputs (:func:`owner_of`): one folder holds one benchmark, so two
  benchmarks never touch each other's files.
* :func:`atomic_write_text` and :func:`atomic_replace` write a file under a temporary name in the
  same folder, flush and fsync it, and rename it over the final name: a reader (or a benchmark
  killed half-way) sees the old complete file or the new complete file, never a part.
* :func:`remove_exact` removes files the benchmark itself listed, by exact name, and only inside
  the output folder: no glob is ever expanded over a folder.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from ompl_taskspace.core.exceptions import OmplTaskspaceError

#: free space a benchmark needs besides its runs [bytes]
BASE_SPACE = 16 * 2**20
#: free space a benchmark needs per run (its journal line, log row, database row) [bytes]
SPACE_PER_RUN = 32 * 2**10
#: the journal's suffix (``NAME.journal.jsonl``)
JOURNAL_SUFFIX = ".journal.jsonl"
#: the longest suffix a benchmark adds to its name (temporary names included)
_LONGEST_SUFFIX = ".journal.jsonl.tmp-4194304"


class OutputError(OmplTaskspaceError):
    """The output folder cannot take the benchmark's outputs (not a folder, not writable, full, taken)."""


def space_needed(runs: int) -> int:
    """Free space the outputs of ``runs`` runs need [bytes] (a generous estimate)."""
    return BASE_SPACE + SPACE_PER_RUN * max(0, runs)


def owner_of(folder: Path) -> str | None:
    """Name of the benchmark whose outputs are in ``folder`` (its ``summary.json``), or ``None``."""
    try:
        data = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    name = data.get("name") if isinstance(data, dict) else None
    return name if isinstance(name, str) else None


def journal_names(folder: Path) -> list[str]:
    """Names of the benchmarks with a journal in ``folder`` (read only: nothing is removed)."""
    try:
        entries = os.listdir(folder)
    except OSError:
        return []
    return sorted(e[: -len(JOURNAL_SUFFIX)] for e in entries if e.endswith(JOURNAL_SUFFIX))


def _write_probe(folder: Path, name: str, width: int, where: str) -> None:
    """Create, write, fsync and remove a file ``name`` + a suffix of ``width`` characters in ``folder``.

    The suffix is ``.write-probe-K`` padded to ``width`` (no output of a benchmark has such a
    name): a file the folder already holds is never opened nor removed, whatever its name (a
    probe named like a real output, e.g. a sweep point's log, would otherwise collide with it on
    a re-run and be deleted). K counts up past probes a killed check left behind.

    Raises:
        OutputError: The file cannot be created or written.
    """
    for k in range(1000):
        tag = f".write-probe-{k}"
        probe = folder / (name + tag + "x" * max(0, width - len(tag)))
        try:
            fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"{where}: cannot write {probe.name} there ({exc.strerror or exc})") from None
        try:
            try:
                os.write(fd, b"ompl-taskspace write test\n")
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError as exc:
            raise OutputError(f"{where}: cannot write {probe.name} there ({exc.strerror or exc})") from None
        finally:
            try:
                probe.unlink()
            except OSError:
                pass
        return
    raise OutputError(f"{where}: cannot write there (1000 leftover write-probe files named {name}.write-probe-*)")


def check_output_dir(folder: Path, name: str, runs: int, longest: str = "") -> None:
    """Fail now, before any run, if ``folder`` cannot take the outputs of the benchmark ``name``.

    Args:
        folder: The output folder (created if missing).
        name: The benchmark's name (already checked to be a plain file name).
        runs: How many runs it will write.
        longest: The longest file name part it adds to ``name`` (a sweep point's ``_slug.log``).

    Raises:
        OutputError: The folder is a file, cannot be created or written, lacks space, or holds
            another benchmark's outputs.
    """
    where = f"--out {folder}"
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{where}: not a folder (a file of that name exists)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{where}: cannot create the folder ({exc.strerror or exc})") from None
    others = [n for n in journal_names(folder) if n != name]
    owner = owner_of(folder)
    if owner is not None and owner != name:
        others = [owner, *[n for n in others if n != owner]]
    if others:
        raise OutputError(
            f"{where}: the folder holds the outputs of the benchmark '{others[0]}'; one folder holds one "
            "benchmark (its RESULTS.md, summary.json and plots/): give this one its own --out"
        )
    _write_probe(folder, name, len(max(longest, _LONGEST_SUFFIX, key=len)), where)
    need = space_needed(runs)
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    if free < need:
        raise OutputError(
            f"{where}: {free / 2**20:.1f} MB free, the benchmark's {runs} runs need about {need / 2**20:.0f} MB"
        )


def fsync_dir(folder: Path) -> None:
    """Make a rename or a new file in ``folder`` durable (where the platform allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temporary_name(path: Path) -> Path:
    """A temporary name next to ``path`` for this process (``NAME.tmp-PID``)."""
    return path.with_name(f"{path.name}.tmp-{os.getpid()}")


def atomic_replace(path: Path, make: Callable[[Path], Any]) -> Path:
    """Build ``path`` by ``make(temporary path)`` and rename it over ``path`` once complete."""
    tmp = temporary_name(path)
    if tmp.exists():
        tmp.unlink()
    try:
        make(tmp)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise
    fsync_dir(path.parent)
    return path


def atomic_write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    return atomic_replace(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def inside(folder: Path, path: Path) -> bool:
    """Whether ``path`` is in ``folder`` or below it (symbolic links resolved)."""
    try:
        path.resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def remove_exact(folder: Path, names: Iterable[str]) -> list[Path]:
    """Remove the files of ``folder`` with exactly these names (relative paths), never outside it.

    A name that is absolute, climbs out (``..``), resolves outside ``folder`` or is not a regular
    file is left alone.
    """
    removed = []
    for name in names:
        rel = Path(name)
        if rel.is_absolute() or ".." in rel.parts or not rel.parts:
            continue
        path = folder / rel
        if not inside(folder, path) or path.is_symlink() or not path.is_file():
            continue
        try:
            path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed
