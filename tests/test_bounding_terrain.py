"""Terrain height profiles and their coal collision geometry (bounding problems, issue 8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.locomotion.bounding.terrain import TERRAINS, Terrain, gaps, make_terrain, slope, steps
from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker, foot_sphere_filter
from ompl_taskspace.robots.bounding_dog import FOOT_RADIUS, LEG_LENGTH, make_bounding_dog


@pytest.fixture(scope="module")
def robot():
    return make_bounding_dog()


def test_suite_dimensions_follow_the_leg_length():
    s = make_terrain("steps", LEG_LENGTH)
    assert s.vertices[:, 1].max() == pytest.approx(0.4 * LEG_LENGTH, abs=1e-4)  # LittleDog's tallest boards
    g = make_terrain("gaps", LEG_LENGTH)
    widths = np.diff(g.vertices[g.vertices[:, 1] < -0.1][:, 0])[::2]
    assert widths == pytest.approx([0.35 * LEG_LENGTH, 0.5 * LEG_LENGTH], abs=1e-4)
    r = make_terrain("rough", seed=3)
    assert r.vertices[:, 1].max() <= 0.2 * 0.187 + 1e-9
    assert np.array_equal(r.vertices, make_terrain("rough", seed=3).vertices)  # repeatable
    assert not np.array_equal(r.vertices, make_terrain("rough", seed=4).vertices)
    sl = make_terrain("slope")
    rise = np.diff(sl.vertices[:, 1])
    run = np.diff(sl.vertices[:, 0])
    assert max(rise / run) == pytest.approx(math.tan(math.radians(15)))
    with pytest.raises(UnknownNameError):
        make_terrain("lava")
    assert set(TERRAINS) == {"flat", "steps", "gaps", "slope", "rough"}


def test_height_and_signed_distance():
    t = steps([0.3], [0.05])
    assert t.height(0.0) == 0.0 and t.height(0.5) == 0.05
    assert t.height(0.3) == 0.05  # the higher side on the vertical face
    assert t.height(-5.0) == 0.0 and t.height(9.0) == 0.05  # flat continuations
    above = t.closest(0.5, 0.08)
    assert above.distance == pytest.approx(0.03) and above.normal == pytest.approx((0.0, 1.0))
    below = t.closest(0.5, 0.04)
    assert below.distance == pytest.approx(-0.01)
    riser = t.closest(0.29, 0.02)  # facing the step's vertical face
    assert riser.distance == pytest.approx(0.01) and riser.normal == pytest.approx((-1.0, 0.0))
    corner = t.closest(0.29, 0.06)  # above-left of the step's edge
    assert corner.distance == pytest.approx(math.hypot(0.01, 0.01))
    assert np.hypot(*corner.normal) == pytest.approx(1.0)
    ramp = slope(0.2, 0.4, 0.3)
    s = ramp.closest(0.4, 0.3)
    assert s.normal == pytest.approx((-math.sin(0.3), math.cos(0.3)))


@pytest.mark.parametrize("kind", TERRAINS)
def test_closest_is_the_nearest_point_of_the_whole_surface(kind):
    """Within ``reach`` of the surface, closest() is the nearest point of every segment and both
    continuations (brute force over all of them), on the surface, with a unit normal pointing
    from it to the query point (into the solid for a point inside)."""
    t = make_terrain(kind, seed=5)
    out = t.outline()
    a, b = out[:-1], out[1:]
    rng = np.random.default_rng(11)
    xs = np.concatenate([rng.uniform(-2.6, 5.0, 300), t.vertices[:, 0] + rng.uniform(-0.02, 0.02, len(t.vertices))])
    for x in xs.tolist():
        z = t.height(x) + float(rng.uniform(-0.04, 0.08))
        s = t.closest(x, z)
        u = b - a
        tt = np.clip(((x - a[:, 0]) * u[:, 0] + (z - a[:, 1]) * u[:, 1]) / np.maximum((u * u).sum(1), 1e-300), 0, 1)
        near = a + tt[:, None] * u
        brute = float(np.min(np.hypot(near[:, 0] - x, near[:, 1] - z)))
        if brute > 0.09:  # beyond the segments examined (reach 0.1 along x)
            continue
        assert abs(s.distance) == pytest.approx(brute, abs=1e-12)
        assert (s.distance < 0) == (z < t.height(x))
        px, pz = s.point
        tp = np.clip(((px - a[:, 0]) * u[:, 0] + (pz - a[:, 1]) * u[:, 1]) / np.maximum((u * u).sum(1), 1e-300), 0, 1)
        on = a + tp[:, None] * u
        assert float(np.min(np.hypot(on[:, 0] - px, on[:, 1] - pz))) < 1e-12  # on the surface
        assert math.hypot(*s.normal) == pytest.approx(1.0)
        if abs(s.distance) > 1e-9:
            sign = 1.0 if s.distance > 0 else -1.0
            assert (x - px, z - pz) == pytest.approx(
                (sign * s.normal[0] * abs(s.distance), sign * s.normal[1] * abs(s.distance))
            )


def test_bad_profiles_are_refused():
    with pytest.raises(InvalidValueError):
        Terrain(np.array([[0.0, 0.0], [-1.0, 0.0]]))  # x decreasing
    with pytest.raises(InvalidValueError):
        Terrain(np.array([[0.0, 0.0]]))
    with pytest.raises(InvalidValueError):
        gaps([0.5], [0.0])


def test_coal_pieces_tile_the_solid(robot):
    t = make_terrain("rough", seed=1)
    ext = t.piece_extents()
    assert len(ext) == len(t.coal_pieces())
    assert np.all(np.diff(ext[:, 0]) >= 0) and np.allclose(ext[1:, 0], ext[:-1, 1])  # contiguous along x


@pytest.mark.parametrize("kind", TERRAINS)
def test_fast_checker_equals_coal_over_every_pair(robot, kind):
    t = make_terrain(kind, seed=2)
    checker = TerrainChecker(robot, t, foot_sphere_filter(FOOT_RADIUS))
    assert not any("foot" in n for n in checker.names) and len(checker.names) == len(checker.shapes)
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(150):
        q = np.array([rng.uniform(-0.2, 1.3), rng.uniform(-0.05, 0.25), rng.uniform(-0.6, 0.6), *rng.uniform(-2, 2, 4)])
        free = checker.is_free(q)
        assert free == checker.is_free_reference(q)
        hits += not free
    assert 10 < hits < 140  # both outcomes were exercised


def test_feet_are_not_collisions_but_the_body_is(robot):
    from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
    from ompl_taskspace.problems.bounding import standing_state

    t = make_terrain("flat")
    checker = TerrainChecker(robot, t, foot_sphere_filter(FOOT_RADIUS))
    x = standing_state(robot, BoundingDynamics(robot, t))
    assert checker.is_free(x[:7])  # standing: feet touch, nothing else does
    low = x[:7].copy()
    low[1] = 0.02  # the body box in the ground
    assert not checker.is_free(low)
    assert any(name.startswith("body") for name, _ in checker.colliding(low))


@pytest.mark.parametrize("kind", TERRAINS)
def test_a_course_past_the_default_end_lengthens_the_terrain(kind):
    """A course that ends past 2.5 m (the default terrain's end) gets a terrain that reaches 0.5 m past it (before:
    an error about 'terrain vertices', naming no key); the default course's terrain is unchanged."""
    far = make_terrain(kind, begin=3.0, length=1.0)
    assert far.vertices[-1, 0] == pytest.approx(4.5)
    assert np.all(np.diff(far.vertices[:, 0]) >= 0)
    assert make_terrain(kind).vertices[-1, 0] == 2.5
    with pytest.raises(InvalidValueError, match="'end'"):
        make_terrain(kind, begin=0.3, length=0.8, end=1.0)
