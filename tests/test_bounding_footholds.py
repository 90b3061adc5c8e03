"""Footholds of chaining bounds kept clear of the terrain (``FootTargets.clear_foothold``).

Properties: on flat ground and on an even ramp every foothold is returned unchanged; beside a riser
(the shank's side of a hind foot, the rim of either foot) and inside a gap a foothold moves, no
farther than its bound allows, to one whose window rises at most a foot radius above the ground
line; footholds already clear of the terrain stay where they are. The terrains are built from the
terrain module's constructors only, so the rule is checked as a user's terrain would meet it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.locomotion.bounding.foot_targets import FOOTHOLD_STEP, MAX_FOOTHOLD_SHIFT, FootTargets
from ompl_taskspace.locomotion.bounding.terrain import Terrain, flat, gaps, slope, steps
from ompl_taskspace.problems import make_problem


@pytest.fixture(scope="module")
def base() -> FootTargets:
    return make_problem("bounding", {"terrain": "flat"}).dynamics.foot_targets


def targets_on(base: FootTargets, terrain: Terrain) -> FootTargets:
    return FootTargets(base.options, terrain, base.contact, base.ik, base.q_low, base.q_high)


def window(ft: FootTargets, leg: str) -> tuple[float, float]:
    rf = ft.contact.foot_radius
    ik = ft.ik[leg]
    return (-2.0 * rf, ik.L2) if ik.sign > 0 else (-ik.L2, 2.0 * rf)


def test_flat_ground_and_an_even_ramp_keep_every_foothold(base: FootTargets) -> None:
    even = np.concatenate([np.linspace(-0.2, 0.18, 20), np.linspace(0.42, 0.58, 20), np.linspace(0.82, 1.2, 20)])
    for terrain in (flat(), slope(0.3, 0.4, math.radians(15.0)), slope(0.3, 0.4, math.radians(-10.0))):
        ft = targets_on(base, terrain)
        for leg in ("back", "front"):
            for x in even:  # windows (at most 0.11 m either side) on the flat parts or the ramp alone
                assert ft.clear_foothold(leg, float(x), float(x)) == float(x)


@pytest.mark.parametrize("leg", ["back", "front"])
@pytest.mark.parametrize("terrain", [steps([0.5], [0.04]), steps([0.5], [-0.04]), gaps([0.5], [0.05])])
def test_a_foothold_near_a_riser_or_in_a_gap_moves_clear(base: FootTargets, terrain: Terrain, leg: str) -> None:
    ft = targets_on(base, terrain)
    rf = ft.contact.foot_radius
    lo, hi = window(ft, leg)
    r = ft.options.r_touchdown
    moved = 0
    for x in np.arange(0.3, 0.7, 0.0025):
        x = float(x)
        c = ft.clear_foothold(leg, x, x)
        assert abs(c - x) <= MAX_FOOTHOLD_SHIFT * r + 1e-12
        assert abs(c - x) <= 0.8 * r + 1e-12
        if ft._excess(x, lo, hi) <= rf:
            assert c == x  # already clear: unchanged
            continue
        moved += 1
        if any(
            ft._excess(x + s * k * FOOTHOLD_STEP, lo, hi) <= rf
            for k in range(int(MAX_FOOTHOLD_SHIFT * r / FOOTHOLD_STEP) + 1)
            for s in (-1, 1)
        ):
            assert ft._excess(c, lo, hi) <= rf
            assert c != x
    assert moved > 0  # the face (and the gap) flag some footholds


def test_a_hind_foot_behind_a_riser_keeps_its_shank_off_the_step(base: FootTargets) -> None:
    ft = targets_on(base, steps([0.3], [0.0374]))
    L2 = ft.ik["back"].L2
    x = 0.3 - 0.7 * L2  # the riser under the shank's reach
    c = ft.clear_foothold("back", x, x)
    assert c <= 0.3 - L2 + 1e-9 or c >= 0.3 + 2 * ft.contact.foot_radius - 1e-9
    # the front foot there has its knee behind it: clear, unchanged
    assert ft.clear_foothold("front", x, x) == x


def test_a_landing_foot_approaches_flat_ground_and_an_even_ramp_on_the_straight_line(base: FootTargets) -> None:
    """Nothing rises above the ground line under the foot: the foot is steered to the touchdown point itself."""
    rf = base.contact.foot_radius
    for terrain in (flat(), slope(0.3, 0.4, math.radians(15.0)), slope(0.3, 0.4, math.radians(-10.0))):
        ft = targets_on(base, terrain)
        for px, x_td in ((-0.1, 0.1), (0.35, 0.5), (0.55, 0.4), (0.8, 1.0)):  # forward and back, on one face
            for lift in (0.002, 0.02, 0.08):
                foot = np.array([px, terrain.height(px) + rf + lift])
                z_td = terrain.height(x_td) + rf
                assert ft.approach_height(foot, x_td, z_td) == z_td


@pytest.mark.parametrize("rise", [0.0374, 0.06])
def test_a_landing_foot_low_behind_a_riser_is_steered_over_its_corner(base: FootTargets, rise: float) -> None:
    """A foot below a riser's top, its touchdown point just past the edge: steered above the corner first."""
    ft = targets_on(base, steps([0.3], [rise]))
    rf = base.contact.foot_radius
    margin = 0.5 * ft.options.clearance
    z_td = rise + rf
    for x_td in (0.301, 0.32, 0.36):
        for px, lift in ((0.2, 0.025), (0.25, rise - 0.01), (0.28, rise + 0.5 * margin)):
            foot = np.array([px, lift + rf])
            assert ft.approach_height(foot, x_td, z_td) == pytest.approx(rise + rf + margin)
        # a foot already higher than the corner by the margin goes straight for the point
        assert ft.approach_height(np.array([0.25, rise + margin + rf + 1e-3]), x_td, z_td) == z_td
    # landing on the tread before the riser, or coming down a step: nothing to pass over
    assert ft.approach_height(np.array([0.2, 0.03]), 0.28, rf) == rf
    down = targets_on(base, steps([0.3], [-rise]))
    assert down.approach_height(np.array([0.25, rf + 0.01]), 0.35, -rise + rf) == -rise + rf
