"""``ompl-taskspace arena FILE.db``: the database checked, Planner Arena pointed at it (its ``DATABASE``)."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import pytest

from ompl_taskspace.benchmark.arena import ARENA_TABLES, arena_hint, check_database, open_arena
from ompl_taskspace.cli import main
from ompl_taskspace.core.exceptions import OmplTaskspaceError


def _database(path: Path, tables: tuple[str, ...] = ARENA_TABLES) -> Path:
    with sqlite3.connect(path) as con:
        for t in tables:
            con.execute(f"CREATE TABLE {t} (id INTEGER PRIMARY KEY)")
    return path


def test_bad_databases_are_refused_with_the_reason(tmp_path: Path) -> None:
    with pytest.raises(OmplTaskspaceError, match="no such database file"):
        check_database(tmp_path / "missing.db")
    text = tmp_path / "text.db"
    text.write_text("not a database")
    with pytest.raises(OmplTaskspaceError, match="not an SQLite database"):
        check_database(text)
    with pytest.raises(OmplTaskspaceError, match="no table plannerConfigs, runs"):
        check_database(_database(tmp_path / "other.db", ("experiments",)))
    assert check_database(_database(tmp_path / "ok.db")) == (tmp_path / "ok.db").resolve()


def test_open_arena_points_planner_arena_at_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    arena = pytest.importorskip("plannerarena.app")
    db = _database(tmp_path / "bench.db")
    monkeypatch.setattr(arena, "DATABASE", arena.DATABASE)
    monkeypatch.setenv("DATABASE", "elsewhere.db")
    seen: list[str] = []
    assert open_arena(db, serve=lambda: seen.append(str(arena.DATABASE))) == db.resolve()
    assert seen == [str(db.resolve())] and os.environ["DATABASE"] == str(db.resolve())


def test_the_hint_is_the_command_and_the_command_fails_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert arena_hint("out/bench run.db") == "ompl-taskspace arena 'out/bench run.db'"
    code = main(["arena", str(tmp_path / "missing.db")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "no such database file" in err
