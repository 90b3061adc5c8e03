"""The stall probe's chain descriptors (benchmarks/ts_rrt_stall_probe.py), by their definitions on built chains."""

from __future__ import annotations

import math

import numpy as np
from conftest import benchmark_script


def test_first_turn_tells_which_way_a_chain_turned_back():
    probe = benchmark_script("ts_rrt_stall_probe")
    n = 20
    straight = np.zeros(n)
    left = np.zeros(n)
    left[8:12] = math.pi / 4  # a U-turn to the left: the way back above the way out
    right = -left
    wiggle = np.zeros(n)
    wiggle[5], wiggle[6] = 1.2, -1.2  # turns, never back
    late = np.zeros(n)
    late[3], late[10:13] = 1.0, -(math.pi + 1.0) / 3  # left first, then back by turning right
    Q = np.stack([straight, left, right, wiggle, late])
    Q[:, 0] = 0.7  # the base joint's angle does not matter: headings are relative to the first link
    assert probe.first_turn(Q).tolist() == [0, 1, -1, 0, -1]
