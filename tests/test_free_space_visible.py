"""The free-hand sampler's visibility hook with its broad phase (issue 33, round 8).

``FreeHandSampler.visible`` computes exact segment-rectangle distances only for the (segment, rectangle) pairs
whose bounding boxes overlap; its answers must equal the exact distances of every pair: on OMPL's problems, on
rotated rectangles and discs, and for segments grazing a face within and beyond the margin.
"""

from __future__ import annotations

import numpy as np
import pytest

from ompl_taskspace.core.collision import point_segment_distance, segment_rect_distance
from ompl_taskspace.core.world import Obstacle, World
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.free_space import FreeHandSampler


def _exact_visible(world: World, margin: float, Y: np.ndarray, y: np.ndarray) -> np.ndarray:
    ok = np.ones(len(Y), dtype=bool)
    if len(world.rects):
        ok &= segment_rect_distance(Y, np.broadcast_to(y, Y.shape), world.rects).min(axis=1) > margin
    if len(world.circles):
        d = point_segment_distance(world.circles[None, :, :2], Y[:, None, :], y[None]) - world.circles[None, :, 2]
        ok &= d.min(axis=1) > margin
    return ok


@pytest.mark.parametrize("name, n", [("constricted", 100), ("corridor", 20)])
def test_visible_equals_the_exact_distances_of_every_pair(name, n):
    problem = make_problem(name, {"n_links": str(n)})
    sampler = problem.extras["task_sampler"]
    rng = np.random.default_rng(7)
    Y = np.vstack([np.array([sampler(rng) for _ in range(600)]), rng.uniform(-1, 1, (200, 2))])
    for j in range(24):
        y = Y[rng.integers(len(Y))] if j % 2 else rng.uniform(-1, 1, 2)
        seen = sampler.visible(Y, y)
        assert np.array_equal(seen, _exact_visible(problem.world, sampler.margin, Y, y))
    assert 0 < seen.sum() < len(Y)


def test_visible_equals_the_exact_distances_on_rotated_rectangles_discs_and_grazing_segments():
    world = World(
        [
            Obstacle("rect", {"u": 0.3, "w": 0.2, "su": 0.2, "sw": 0.05, "yaw": 0.7}),
            Obstacle("rect", {"u": -0.4, "w": -0.5, "su": 0.1, "sw": 0.3, "yaw": -2.0}),
            Obstacle("circle", {"u": -0.3, "w": 0.1, "r": 0.1}),
        ]
    )
    margin = 0.02
    sampler = FreeHandSampler([-1, -1], [1, 1], [0, 0], 1.0, world, margin)
    rng = np.random.default_rng(1)
    Y = rng.uniform(-1, 1, (3000, 2))
    for _ in range(30):
        y = rng.uniform(-1, 1, 2)
        assert np.array_equal(sampler.visible(Y, y), _exact_visible(world, margin, Y, y))
    # horizontal segments past an axis-aligned box's top face: inside the margin hidden, beyond it seen
    box = World([Obstacle("rect", {"u": 0.0, "w": 0.0, "su": 0.2, "sw": 0.2, "yaw": 0.0})])
    grazing = FreeHandSampler([-1, -1], [1, 1], [0, 0], 1.0, box, margin)
    for h, seen in ((0.1 + 0.5 * margin, False), (0.1 + 1.5 * margin, True), (-0.1 - 0.99 * margin, False)):
        assert grazing.visible(np.array([[-0.5, h]]), np.array([0.5, h])).tolist() == [seen], h
