"""Planner Arena on a benchmark database: ``ompl-taskspace arena FILE.db``.

Planner Arena 1.0.1 (``pip install ompl-taskspace[arena]``) takes no command-line argument: its
console script ``plannerarena`` serves the app at http://127.0.0.1:8888 and reads the database
from the ``DATABASE`` environment variable, once, when its module is imported (``plannerarena
FILE.db`` ignores the file and shows its own example). :func:`open_arena` checks the file,
points the app at it (the variable, and the module's value when it was imported before) and
serves it; :func:`arena_hint` is the line the benchmark prints.
"""

from __future__ import annotations

import os
import shlex
import sqlite3
from collections.abc import Callable
from pathlib import Path

from ompl_taskspace.core.exceptions import OmplTaskspaceError

#: where Planner Arena 1.0.1 serves (fixed in its ``run()``)
ARENA_URL = "http://127.0.0.1:8888"
#: tables OMPL's benchmark database has (``ompl_benchmark_statistics``), which Planner Arena reads
ARENA_TABLES = ("experiments", "plannerConfigs", "runs")


def arena_hint(database: str | Path) -> str:
    """The command that opens ``database`` in Planner Arena: ``ompl-taskspace arena FILE.db``."""
    return f"ompl-taskspace arena {shlex.quote(str(database))}"


def check_database(database: str | Path) -> Path:
    """The absolute path of ``database`` when it is an OMPL benchmark database.

    Raises:
        OmplTaskspaceError: No such file, not an SQLite database, or without the tables of OMPL's
            benchmark database (naming the missing ones).
    """
    path = Path(database).expanduser().resolve()
    if not path.is_file():
        raise OmplTaskspaceError(f"{database}: no such database file")
    with path.open("rb") as f:
        if f.read(16) != b"SQLite format 3\x00":
            raise OmplTaskspaceError(f"{database}: not an SQLite database (ompl-taskspace bench writes NAME.db)")
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True) as con:
            tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    except sqlite3.Error as exc:
        raise OmplTaskspaceError(f"{database}: cannot read the database: {exc}") from None
    missing = [t for t in ARENA_TABLES if t not in tables]
    if missing:
        raise OmplTaskspaceError(f"{database}: not an OMPL benchmark database (no table {', '.join(missing)})")
    return path


def open_arena(database: str | Path, serve: Callable[[], object] | None = None) -> Path:
    """Serve ``database`` in Planner Arena at :data:`ARENA_URL` until interrupted.

    Args:
        database: An OMPL benchmark database (``ompl-taskspace bench`` writes ``NAME.db``).
        serve: What serves the app (default: Planner Arena's own ``run``); for tests.

    Returns:
        The database's absolute path (after the server stops).

    Raises:
        OmplTaskspaceError: The database is not one (:func:`check_database`), or Planner Arena is
            not installed.
    """
    path = check_database(database)
    os.environ["DATABASE"] = str(path)
    try:
        import plannerarena.app as arena
    except ImportError:
        raise OmplTaskspaceError(
            "Planner Arena is not installed: pip install 'ompl-taskspace[arena]' (or upload the database "
            "to plannerarena.org)"
        ) from None
    arena.DATABASE = str(path)  # read at import: set it too when the module was imported before
    print(f"Planner Arena on {path}: {ARENA_URL} (Ctrl-C stops it)", flush=True)
    (serve or arena.run)()
    return path
