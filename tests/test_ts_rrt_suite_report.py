"""benchmarks/ts_rrt_suite_report.py: Wilson intervals, OMPL log parsing, and a report built from results.

The report is written from a results folder made here (a ``summary.json`` and the OMPL log of
each experiment, in the form ``ompl-taskspace bench`` writes them), so every figure in it can be
checked against the runs it was given.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import benchmark_script

report = benchmark_script("ts_rrt_suite_report")

PROPS = [
    "approximate solution BOOLEAN",
    "blocked commands INTEGER",
    "controller commands INTEGER",
    "graph states INTEGER",
    "iterations INTEGER",
    "posture moves INTEGER",
    "reassigned samples INTEGER",
    "rejected samples INTEGER",
    "solution difference REAL",
    "solved BOOLEAN",
    "stalled commands INTEGER",
    "status ENUM",
    "time REAL",
]


def _log(planners: dict[str, list[list[float]]]) -> str:
    head = [
        "OMPL version 2.0.1",
        "Experiment x",
        "<<<|",
        "setup",
        "|>>>",
        "<<<|",
        "cpu",
        "|>>>",
        "1 is the random seed",
    ]
    head += [
        "60 seconds per run",
        "1 enum type",
        "status|Unknown status|a|b|c|Timeout|Approximate solution|Exact solution",
    ]
    head.append(f"{len(planners)} planners")
    for name, rows in planners.items():
        head += [f"control_{name}", "1 common properties", "seed = ", f"{len(PROPS)} properties for each run", *PROPS]
        head.append(f"{len(rows)} runs")
        head += ["; ".join(f"{v:g}" for v in row) + "; " for row in rows]
        head += ["0 progress properties for each run", "0 runs", "."]
    return "\n".join(head) + "\n"


def _row(exact: bool, time: float, nodes: int, left: float, rejected: int = 0, iterations: int = 100) -> list[float]:
    # approximate, blocked, commands, nodes, iterations, posture, reassigned, rejected, left, solved, stalled, status, time
    return [
        0 if exact else 1,
        40,
        100,
        nodes,
        iterations,
        5,
        7,
        rejected,
        0 if exact else left,
        1,
        3,
        6 if exact else 5,
        time,
    ]


def _results(tmp_path: Path) -> Path:
    results = tmp_path / "results"
    folder = results / "ts_rrt_scene_suite"
    folder.mkdir(parents=True)
    experiments = []
    cells = {
        (1000, 10): [_row(True, 0.5, 100, 0)],
        (1001, 10): [_row(False, 60, 900, 0.02)],
        (1000, 1500): [_row(True, 2.0, 150, 0)],
        (1001, 1500): [_row(False, 60, 300, 0.4, rejected=90)],
    }
    for k, ((scene, n), rows) in enumerate(cells.items()):
        log = folder / f"e{k}.log"
        log.write_text(_log({"TSRRT": rows}))
        experiments.append({"label": "", "values": {"scene": scene, "n_links": n}, "log": str(log)})
    summary = {
        "command": "ompl-taskspace bench x.cfg",
        "elapsed": 12.0,
        "config": "[problem]\nname = arm-scene\nscene = 1000, 1001\nn_links = 10, 1500\ngoal_radius = 0.01\n",
        "experiments": experiments,
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    return results


def test_wilson_interval_properties() -> None:
    lo, hi = report.wilson(30, 30)
    assert hi == pytest.approx(1.0) and lo == pytest.approx(0.8865, abs=1e-3)
    for n in (1, 7, 40):
        for k in range(n + 1):
            lo, hi = report.wilson(k, n)
            assert 0.0 <= lo <= k / n + 1e-12 and k / n <= hi + 1e-12 and hi <= 1.0
            mlo, mhi = report.wilson(n - k, n)
            assert lo == pytest.approx(1 - mhi) and hi == pytest.approx(1 - mlo)
    assert report.wilson(0, 0) == (0.0, 1.0)


def test_log_parsing_reads_every_run_of_every_planner(tmp_path: Path) -> None:
    path = tmp_path / "x.log"
    path.write_text(_log({"TSRRT": [_row(True, 1.5, 10, 0), _row(False, 60, 20, 0.3)], "RRT": [_row(False, 60, 5, 1)]}))
    runs = report.parse_log(path)
    assert set(runs) == {"TSRRT", "RRT"} and len(runs["TSRRT"]) == 2 and len(runs["RRT"]) == 1
    assert runs["TSRRT"][0]["time"] == "1.5" and runs["TSRRT"][1]["graph states"] == "20"
    bad = tmp_path / "bad.log"
    bad.write_text("not a log\n")
    with pytest.raises(ValueError, match="bad.log"):
        report.parse_log(bad)


def test_report_counts_intervals_targets_and_failures_from_the_runs(tmp_path: Path) -> None:
    results = _results(tmp_path)
    out = report.write(results, report.SUITES, tmp_path / "report.txt", "cmd")
    text = out.read_text()
    # two runs per N at tolerance 0.01 (from the config's fixed goal_radius): 1 of 2 exact each
    lo, hi = report.wilson(1, 2)
    assert f"| TSRRT | 10 | 0.01 | 1/2 | 50% | [{100 * lo:.0f}%, {100 * hi:.0f}%] |" in text
    assert "| TSRRT | 1500 | 0.01 | 1/2 |" in text
    # targets: the 95 % one is missed, the time and node ones judged on medians of all runs
    assert "suite: TSRRT >= 95% exact at every N, tolerance 0.01" in text and "MISSED" in text
    assert "31 s" in text  # median time at N = 1500: (2 + 60) / 2
    # failures: one next to the goal (0.02 m left, 40 % blocked), one confined (90 % rejected)
    assert "stuck next to the goal (mode 1)" in text and "confined" in text
    assert "ts_rrt_corridor/summary.json" in text  # listed as missing, not invented
