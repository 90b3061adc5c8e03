"""The run journal of the E3 scripts (``benchmarks/pfl_family_dev.py``): what ``--resume`` keeps and what it drops."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import benchmark_script

script = benchmark_script("pfl_family_dev")


def test_the_journal_keeps_the_runs_of_this_setting_and_is_deleted_without_resume(tmp_path: Path) -> None:
    journal = tmp_path / "runs.jsonl"
    assert script.read_journal(journal, {"calls": 5}, True) == {}  # no journal yet
    script.journal_run(journal, "0/held/5", {"calls": 5}, {"solved": True})
    script.journal_run(journal, "0/held/6", {"calls": 9}, {"solved": False})  # another setting: dropped
    script.journal_run(journal, "0/wide/5", {"calls": 5, "radius": 3}, {"solved": False})
    script.journal_run(journal, "0/held/5", {"calls": 5}, {"solved": False})  # a later record replaces
    records = [json.loads(line) for line in journal.read_text(encoding="utf-8").splitlines()]
    assert [r["key"] for r in records] == ["0/held/5", "0/held/6", "0/wide/5", "0/held/5"]
    assert script.read_journal(journal, {"calls": 5}, True) == {"0/held/5": {"solved": False}}

    def setting_of(key: str) -> dict[str, int]:  # a setting that depends on the record's variant
        return {"calls": 5, "radius": 3} if key.split("/")[1] == "wide" else {"calls": 5}

    assert script.read_journal(journal, setting_of, True) == {
        "0/held/5": {"solved": False},
        "0/wide/5": {"solved": False},
    }
    assert script.read_journal(journal, {"calls": 5}, False) == {}
    assert not journal.exists()


def test_changed_options_types_only_what_differs_from_the_defaults() -> None:
    """The reproducing command of a report: the options off their defaults, in the order asked, as typed."""
    import argparse

    parser = argparse.ArgumentParser()
    parser.add_argument("--members", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--uniform", action="store_true")
    parser.add_argument("--variants", nargs="*", default=["held", "capture-held"])
    parser.add_argument("--capture-time", type=float, default=0.1)
    parser.add_argument("--calls", type=int, default=30000)
    order = ("members", "uniform", "variants", "capture_time", "calls")
    assert script.changed_options(parser, parser.parse_args([]), *order) == ""
    args = parser.parse_args(["--calls", "500", "--uniform", "--capture-time", "0.25", "--members", "3", "4"])
    assert script.changed_options(parser, args, *order) == " --members 3 4 --uniform --capture-time 0.25 --calls 500"
    args = parser.parse_args(["--variants", "held", "--capture-time", "0.1"])  # a default typed again: not repeated
    assert script.changed_options(parser, args, *order) == " --variants held"
