"""The SQLite database of a benchmark, made by OMPL's own ``ompl_benchmark_statistics`` code.

:func:`make_database` calls ``ompl.tools.readBenchmarkLog`` and ``ompl.tools.computeViews``
from the ompl wheel (what the ``ompl_benchmark_statistics`` console script runs), so the
database is exactly the one Planner Arena (``plannerarena``, or plannerarena.org) expects.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from pathlib import Path

from ompl_taskspace.benchmark.outdir import atomic_replace


def make_database(logs: Sequence[str | Path], database: str | Path) -> Path:
    """(Re)create ``database`` from OMPL benchmark logs.

    The database is built under a temporary name in the same folder and renamed over
    ``database`` once complete, so ``database`` is always either the old complete database or
    the new one, never half-written (a benchmark killed while it builds leaves the old one).
    """
    from ompl.tools import computeViews, readBenchmarkLog

    db = Path(database)
    db.parent.mkdir(parents=True, exist_ok=True)

    def build(tmp: Path) -> None:
        with contextlib.redirect_stdout(io.StringIO()):  # it prints "Processing <file>" per log
            readBenchmarkLog(str(tmp), [str(p) for p in logs], False)
            computeViews(str(tmp), False)

    return atomic_replace(db, build)
