"""The rg-family class report's arithmetic: the pooled ratio, its stratified interval, the verdicts.

The report itself is made by ``benchmarks/rg_family_report.py`` from the benchmark databases, never here.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import benchmark_script

report = benchmark_script("rg_family_report")


def test_stratified_ratio_of_a_constant_factor_is_that_factor() -> None:
    rng = np.random.default_rng(1)
    den = {m: list(rng.lognormal(m * 0.3, 0.5, size=10)) for m in range(5)}
    num = {m: [0.6 * t for t in v] for m, v in den.items()}
    point, lo, hi = report.stratified_ratio(num, den, resamples=500)
    assert point == pytest.approx(0.6)
    assert lo <= point <= hi


def test_stratified_ratio_interval_holds_the_point_and_members_missing_on_one_side_are_left_out() -> None:
    rng = np.random.default_rng(2)
    den = {m: list(rng.lognormal(0.0, 0.8, size=10)) for m in range(6)}
    num = {m: list(rng.lognormal(-0.5, 0.8, size=10)) for m in range(5)}  # member 5: no RG-RRT runs
    point, lo, hi = report.stratified_ratio(num, den, resamples=500)
    pooled = np.median(np.concatenate([num[m] for m in range(5)])) / np.median(
        np.concatenate([den[m] for m in range(5)])
    )
    assert point == pytest.approx(float(pooled))
    assert lo < point < hi


@pytest.mark.parametrize(
    ("lo", "hi", "expected"),
    [(0.2, 0.9, "met"), (0.2, 1.0, "met"), (1.01, 2.0, "**MISSED**"), (0.8, 1.2, "undecided")],
)
def test_verdict(lo: float, hi: float, expected: str) -> None:
    assert report.verdict(lo, hi, 1.0).startswith(expected)
