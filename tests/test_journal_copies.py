"""benchmarks/journals/ keeps the journals of evaluations that did not finish in one sitting: its README's
table and the files agree, and each file is a whole journal of the config the table names, holding the
runs it says (``bench --resume`` on a checkout of the listed commit continues it)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from ompl_taskspace.benchmark.journal import read_journal

ROOT = Path(__file__).resolve().parents[1]
JOURNALS = ROOT / "benchmarks" / "journals"
#: a row of the README's table: file, config, commit, output folder, runs
ROW = re.compile(
    r"^\| `([^`]+\.journal\.jsonl)` \| `([^`]+\.cfg)` \| ([0-9a-f]{7,40}) \| `([^`]+)` \| (\d+) / (\d+) \|$"
)


def table() -> list[tuple[str, str, str, str, int, int]]:
    rows = []
    for line in (JOURNALS / "README.md").read_text().splitlines():
        m = ROW.match(line)
        if m:
            f, cfg, commit, out, held, total = m.groups()
            rows.append((f, cfg, commit, out, int(held), int(total)))
    return rows


def test_the_table_lists_every_journal_and_only_those() -> None:
    listed = {r[0] for r in table()}
    present = {p.name for p in JOURNALS.glob("*.journal.jsonl")}
    assert listed == present


@pytest.mark.parametrize("row", table(), ids=lambda r: r[0])
def test_each_journal_reads_and_holds_the_runs_the_table_says(row: tuple[str, str, str, str, int, int]) -> None:
    name, cfg, _commit, out, held, total = row
    contents = read_journal(JOURNALS / name)
    assert 0 < held <= total
    assert len({(*r.task.key, r.task.seed) for r in contents.records}) == held
    assert contents.header["name"] == name.removesuffix(".journal.jsonl")
    assert contents.header["config"] == cfg
    assert (ROOT / cfg).is_file()
