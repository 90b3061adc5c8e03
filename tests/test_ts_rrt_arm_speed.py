"""The arm-speed comparison script's arithmetic: seed lists, the paired ratio's interval, its report.

The comparison itself (two revisions' TS-RRT on the ``arm`` problem at N = 1500) is run by
``benchmarks/ts_rrt_arm_speed.py``, never here: it checks out worktrees and takes minutes.
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from conftest import benchmark_script

speed = benchmark_script("ts_rrt_arm_speed")


def test_seed_lists_are_the_shared_parser_s() -> None:
    assert speed.parse_seeds.__module__ == "results_md"  # the scripts' one parser (tests/test_seed_lists.py)
    assert speed.parse_seeds("1000-1003") == [1000, 1001, 1002, 1003]


def test_ratio_interval_brackets_the_ratio_of_medians() -> None:
    rng = np.random.default_rng(3)
    old = list(rng.lognormal(0.0, 0.8, size=40))
    new = [1.3 * t for t in old]  # every seed 1.3x slower: the ratio is 1.3 whatever the resample
    lo, hi = speed.ratio_interval(new, old)
    assert lo == pytest.approx(1.3) and hi == pytest.approx(1.3)
    noisy = [t * float(rng.lognormal(0.0, 0.5)) for t in old]
    lo, hi = speed.ratio_interval(noisy, old)
    assert lo < float(np.median(noisy) / np.median(old)) < hi


def _row(seed: int, t: float) -> dict[str, object]:
    return {"seed": seed, "exact": True, "time": t, "nodes": 100}


def test_report_judges_by_the_interval() -> None:
    args = argparse.Namespace(
        against="old", rev="HEAD", n_links=1500, seeds="1-20", time=60.0, seed_set="evaluation", out="x"
    )
    labels = {"old": "old", "new": "new"}
    old = [_row(s, 0.3 + 0.01 * s) for s in range(1, 21)]
    fast = {"old": old, "new": [_row(s, 0.9 * float(r["time"])) for s, r in zip(range(1, 21), old, strict=True)]}
    assert "**met**" in speed.report(fast, labels, args)
    slow = {"old": old, "new": [_row(s, 2.0 * float(r["time"])) for s, r in zip(range(1, 21), old, strict=True)]}
    assert "**MISSED**" in speed.report(slow, labels, args)
    crashed = {"old": old, "new": [{"seed": 1, "crash": ["boom"]}] + fast["new"][1:]}
    text = speed.report(crashed, labels, args)
    assert "crash: boom" in text and "(19 paired seeds)" in text
