"""The paired comparison of ``benchmarks/pfl_family_passive_rate.py`` (no planning: given run outcomes).

The exact sign test is checked against the binomial it is defined by (and its symmetry), and the
report's counts against outcomes built here, so a swapped column or a lost pair fails.
"""

from __future__ import annotations

import math

import pytest
from conftest import benchmark_script

from ompl_taskspace.benchmark.stats import wilson_interval

script = benchmark_script("pfl_family_passive_rate")


def test_sign_test_is_the_two_sided_binomial_tail() -> None:
    assert script.sign_test(0, 0) == 1.0
    assert script.sign_test(3, 3) == 1.0
    assert script.sign_test(0, 5) == pytest.approx(2 / 32)
    assert script.sign_test(0, 6) == pytest.approx(2 / 64)
    assert script.sign_test(1, 7) == pytest.approx(2 * (1 + 8) / 256)
    for a in range(8):
        for b in range(8):
            p = script.sign_test(a, b)
            assert p == script.sign_test(b, a)
            assert 0.0 < p <= 1.0
            m, k = a + b, min(a, b)
            assert p == pytest.approx(min(1.0, 2 * sum(math.comb(m, i) for i in range(k + 1)) / 2**m))


def test_paired_lines_count_each_pair_once() -> None:
    seeds = [7, 8, 9]
    solved = {}
    # member 0: held alone solves seeds 7 and 8, both solve 9; member 1: the default alone at 7, neither after;
    # the uniform arm: both at every seed
    outcomes = {
        "0": {7: (False, True), 8: (False, True), 9: (True, True)},
        "1": {7: (True, False), 8: (False, False), 9: (False, False)},
        "uniform": {s: (True, True) for s in seeds},
    }
    for label, by_seed in outcomes.items():
        for seed, (default, held) in by_seed.items():
            solved[(label, "unsteered", seed)] = default
            solved[(label, "held", seed)] = held
    lines = script.paired_lines(10, solved, ["unsteered", "held"], seeds)
    text = "\n".join(lines)
    assert "seeds 7, 8, 9" in text
    rows: dict[str, list[str]] = {}
    for line in lines:  # the first table: the solved counts
        if "|" in line:
            rows.setdefault(line.split("|")[1].strip(), [c.strip() for c in line.split("|")[2:-1]])
    low, high = wilson_interval(2, 6)
    assert rows["members"][0].startswith("2 of 6, 33% ")
    assert f"[{100 * low:.0f}%, {100 * high:.0f}%]" in rows["members"][0]
    assert rows["members"][1].startswith("3 of 6")
    assert rows["all"][1].startswith("6 of 9")
    paired = [line for line in lines if line.startswith("| members |")][1]
    assert [c.strip() for c in paired.split("|")[2:-1]] == ["1", "2", "1", "2", f"{script.sign_test(1, 2):.3f}"]
    uniform = [line for line in lines if line.startswith("| uniform arm |")][1]
    assert [c.strip() for c in uniform.split("|")[2:-1]] == ["0", "0", "3", "0", "1.000"]


def test_paired_cells_count_each_pair_in_its_column() -> None:
    pairs = [(True, False), (False, True), (False, True), (True, True), (False, False)]
    assert script.paired_cells(pairs).split(" | ") == ["1", "2", "1", "1", f"{script.sign_test(1, 2):.3f}"]
    assert script.paired_cells([]) == "0 | 0 | 0 | 0 | 1.000"
