"""benchmarks/results_index.py: seed sets, intervals and stale configs in the index of benchmark results."""

from __future__ import annotations

import json
from pathlib import Path

from conftest import benchmark_script

index = benchmark_script("results_index")

CONFIG = "[problem]\nname = pendulum\n\n[benchmark]\nseed = 7\n{extra}\n[planner]\nrrt =\n"


def _run(folder: Path, config: str, embedded: str, seed_set: str | None, solved: int, runs: int) -> None:
    folder.mkdir(parents=True)
    summary = {
        "command": f"ompl-taskspace bench {config}",
        "config": config,
        "seed": 7,
        "experiments": [{"label": "", "values": {"n": 5}, "planners": {"RRT": {"runs": runs, "solved": solved}}}],
    }
    if seed_set is not None:
        summary["seed_set"] = seed_set
        summary["machine"] = {"source": "0123abcd4567"}  # runs that record a seed set here also record their code
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "RESULTS.md").write_text(f"# x\n\n## Config\n\n`{config}`:\n\n```ini\n{embedded}```\n")


def test_index_states_seed_set_interval_and_staleness(tmp_path: Path) -> None:
    root = tmp_path / "repo"
    (root / "benchmarks").mkdir(parents=True)
    now = CONFIG.format(extra="seed_set = evaluation\n# a comment added later\n")
    (root / "benchmarks" / "a.cfg").write_text(now)
    (root / "benchmarks" / "b.cfg").write_text(CONFIG.format(extra="time_limit = 30\n"))
    results = tmp_path / "results"
    # a: ran before seed sets; comments and the seed_set label are not settings, so it is unchanged
    _run(results / "a", "benchmarks/a.cfg", CONFIG.format(extra=""), None, 9, 10)
    # b: recorded its set, but the config's time limit changed since: stale
    _run(results / "b" / "n5", "benchmarks/b.cfg", CONFIG.format(extra="time_limit = 60\n"), "development", 0, 4)
    # c: its config is gone
    _run(results / "c", "benchmarks/c.cfg", CONFIG.format(extra=""), "evaluation", 4, 4)
    text = index.build_index(results, roots=(root,))
    assert "| [a](a/RESULTS.md) | evaluation (not recorded) | unchanged |" in text
    assert "| [b/n5](b/n5/RESULTS.md) | development | stale |" in text
    assert "| [c](c/RESULTS.md) | evaluation | config file missing |" in text
    assert "| n=5 | RRT | 9/10 | 90% [60%, 98%] |" in text  # Wilson's interval of 9 of 10
    assert "| n=5 | RRT | 0/4 | 0% [0%, 49%] |" in text
    assert "3 benchmark runs; 1 recorded no seed set" in text and "1 are stale" in text
    # the code a run measured, where it recorded it
    a, b = text.split("### [a](a/RESULTS.md)")[1], text.split("### [b/n5](b/n5/RESULTS.md)")[1]
    assert a.split("###")[0].count("- source revision: not recorded") == 1
    assert "- source revision: 0123abcd4567" in b.split("###")[0]


def test_unreadable_summary_is_listed_not_fatal(tmp_path: Path) -> None:
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "summary.json").write_text("{not json")
    text = index.build_index(tmp_path, roots=(tmp_path,))
    assert "unreadable summary" in text


def test_missing_results_folder_is_a_clear_error(tmp_path: Path, capsys) -> None:
    assert index.main(["--results", str(tmp_path / "nope")]) == 2
    assert "is not a folder" in capsys.readouterr().err
