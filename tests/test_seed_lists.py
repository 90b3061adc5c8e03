"""The benchmark scripts' one seed-list parser (``benchmarks/results_md.py``, ``parse_seeds``) and its one error.

The scripts that take ``--seeds`` (the detour and sampler probes, the arm-speed comparison, the comparison with
OMPL's C++ TSRRT) read it with this parser: a bad list ends the script before any work with argparse's usage line
and the parser's message, exit status 2.
"""

from __future__ import annotations

import argparse

import pytest
from conftest import benchmark_script

results_md = benchmark_script("results_md")


def test_ranges_lists_and_spaces() -> None:
    parse = results_md.parse_seeds
    assert parse("1-4,7") == [1, 2, 3, 4, 7]
    assert parse(" 1-2, 7 ") == [1, 2, 7]
    assert parse("5") == [5]
    assert parse("3,1,") == [3, 1]  # the order given; an empty item is skipped
    assert parse("2-2") == [2]


@pytest.mark.parametrize("bad", ["", " , ", "a", "0", "-1", "5-1", "1-x", "1--3", "2-", "1.5"])
def test_anything_else_is_one_clear_error(bad: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="is not a seed list: positive integers and ascending"):
        results_md.parse_seeds(bad)


@pytest.mark.parametrize(
    ("script", "extra"),
    [
        ("ts_rrt_detour_probe", []),
        ("ts_rrt_sampler_probe", []),
        ("ts_rrt_arm_speed", ["--against", "HEAD"]),
        ("ts_rrt_vs_ompl_cpp", []),
    ],
)
def test_every_script_refuses_a_bad_list_before_any_work(script: str, extra: list[str], capsys) -> None:
    module = benchmark_script(script)
    assert module.parse_seeds.__module__ == "results_md"
    with pytest.raises(SystemExit) as exit_info:
        module.main([*extra, "--seeds", "3-1"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].endswith(
        "argument --seeds: '3-1' is not a seed list: positive integers and ascending ranges, e.g. 1-5 or 1,3,7 or 1-4,9"
    )
