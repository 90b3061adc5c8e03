"""Collision checking: the vectorised planar checker vs coal, analytic distances vs brute force.

Both checkers describe the same geometry: every link is a capsule (URDF: cylinder + two end
spheres), planar obstacles are extruded along the plane normal. A configuration is in contact
when some analytic clearance (obstacle or self) is ``<= 0``; samples whose smallest clearance is
within ``KNIFE_EDGE`` of zero are not compared (either answer is right there, up to rounding and
coal's GJK tolerance), every other sample must agree.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.core.collision import (
    CoalCollisionChecker,
    NoCollision,
    PlanarChainChecker,
    make_checker,
    point_segment_distance,
    segment_rect_distance,
    segment_rect_pair_distance,
    segment_segment_distance,
)
from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.core.world import Obstacle, World, parse_obstacles
from ompl_taskspace.robots import make_car, make_passive_arm, make_pendulum, make_planar_arm

SEED = 2009
KNIFE_EDGE = 1e-6


# ---------------------------------------------------------------------------- helpers
def random_world(rng, plane, n_circles=3, n_rects=3):
    """Random discs and rectangles in the arm's reach (0.15 .. 0.95 m from the base)."""
    obstacles = []
    for kind, count in (("circle", n_circles), ("rect", n_rects)):
        for _ in range(count):
            rad, ang = rng.uniform(0.15, 0.95), rng.uniform(-math.pi, math.pi)
            u, w = rad * math.cos(ang), rad * math.sin(ang)
            if kind == "circle":
                obstacles.append(Obstacle("circle", {"u": u, "w": w, "r": rng.uniform(0.02, 0.12)}))
            else:
                size = {"su": rng.uniform(0.02, 0.25), "sw": rng.uniform(0.02, 0.25)}
                obstacles.append(Obstacle("rect", {"u": u, "w": w, **size, "yaw": rng.uniform(-math.pi, math.pi)}))
    return World(obstacles, plane=plane)


def clearances(chain, radius, world, q, self_collision):
    """All analytic clearances (distance minus contact threshold) of configuration ``q``."""
    pts = chain.points(q)
    a, b = pts[:-1], pts[1:]
    out = []
    c = world.circles
    if len(c):
        out.append((point_segment_distance(c[None, :, :2], a[:, None], b[:, None]) - c[None, :, 2] - radius).ravel())
    if len(world.rects):
        out.append((segment_rect_distance(a, b, world.rects) - radius).ravel())
    if self_collision:
        n = len(a)
        i, j = np.triu_indices(n, k=2)
        if len(i):
            out.append(segment_segment_distance(a[i], b[i], a[j], b[j]) - 2 * radius)
    return np.concatenate(out) if out else np.array([np.inf])


def random_configurations(rng, n, count):
    """A mix of gentle and wild postures (so that both free and colliding samples occur)."""
    scale = rng.choice([0.15, 0.4, 1.0], size=(count, 1))
    return rng.uniform(-math.pi, math.pi, (count, n)) * scale


# ---------------------------------------------------------------------------- planar vs coal
CASES = [
    ("arm5", lambda: make_planar_arm(5)),
    ("arm20", lambda: make_planar_arm(20)),
    ("passive_arm5_xz", lambda: make_passive_arm(5)),
]


@pytest.mark.parametrize("self_collision", [False, True], ids=["world", "world+self"])
@pytest.mark.parametrize(("name", "build"), CASES, ids=[c[0] for c in CASES])
def test_planar_checker_agrees_with_coal(name, build, self_collision):
    robot = build()
    rng = np.random.default_rng(SEED + len(name) + 7 * self_collision)
    compared = free = 0
    disagreements = []
    for _world in range(6):
        world = random_world(rng, robot.plane)
        coal_checker = CoalCollisionChecker(robot, world, self_collision)
        planar = PlanarChainChecker(robot.chain, robot.link_radius, world, self_collision)
        for q in random_configurations(rng, robot.n_dofs, 60):
            margin = clearances(robot.chain, robot.link_radius, world, q, self_collision)
            if np.abs(margin).min() < KNIFE_EDGE:
                continue
            expected_free = bool(margin.min() > 0)
            got_planar, got_coal = planar.is_free(q), coal_checker.is_free(q)
            compared += 1
            free += expected_free
            if not (got_planar == got_coal == expected_free):
                disagreements.append((q.tolist(), expected_free, got_planar, got_coal, float(margin.min())))
    assert disagreements == []
    assert compared >= 300
    # both outcomes are well represented, so agreement means something
    assert 0.15 * compared < free < 0.85 * compared, (free, compared)


def test_coal_checker_answer_does_not_depend_on_previous_queries():
    """Crossing links (an X) are in collision whatever was checked before (no stale GJK guess)."""
    robot = make_planar_arm(5)
    # seed 1: sample 11 crosses links 0 and 2 (and 1 and 3); with coal's cached GJK guess left
    # on, a checker that had seen samples 0..10 answered "free" there
    qs = np.random.default_rng(1).uniform(-math.pi, math.pi, (400, 5))
    used = CoalCollisionChecker(robot, World([]), self_collision=True)
    answers_used = [used.is_free(q) for q in qs]
    assert answers_used[11] is False
    picks = list(range(0, 400, 20)) + [11]
    answers_fresh = [CoalCollisionChecker(robot, World([]), self_collision=True).is_free(qs[k]) for k in picks]
    assert [answers_used[k] for k in picks] == answers_fresh
    planar = PlanarChainChecker(robot.chain, robot.link_radius, World([]), self_collision=True)
    assert answers_used == [planar.is_free(q) for q in qs]


def test_coal_checker_vs_analytic_3d_obstacles():
    """Spheres, z-cylinders and yawed boxes around the horizontal arm (plane z = 0)."""
    robot = make_planar_arm(5)
    chain, r = robot.chain, robot.link_radius
    rng = np.random.default_rng(SEED + 1)
    checked = hits = 0
    for _ in range(40):
        x, y = rng.uniform(-0.9, 0.9, 2)
        obstacles = [
            Obstacle("sphere", {"x": x, "y": y, "z": rng.uniform(-0.1, 0.1), "r": rng.uniform(0.03, 0.15)}),
            Obstacle("cylinder", {"x": -x, "y": y, "z": rng.uniform(-0.3, 0.3), "r": 0.08, "h": 0.4}),
            Obstacle(
                "box",
                {"x": x, "y": -y, "z": 0.0, "sx": 0.2, "sy": 0.1, "sz": 0.3, "roll": 0.0, "pitch": 0.0, "yaw": 0.7},
            ),
        ]
        checker = CoalCollisionChecker(robot, World(obstacles))
        for q in random_configurations(rng, 5, 10):
            pts = chain.points(q)
            a, b = pts[:-1], pts[1:]
            sph, cyl, box = obstacles
            # sphere: distance from its centre to each capsule axis, in 3D (the arm lies in z = 0)
            d2 = point_segment_distance(np.array([sph["x"], sph["y"]]), a, b)
            m_sphere = np.sqrt(d2**2 + sph["z"] ** 2) - sph["r"] - r
            # z-cylinder: a disc in the plane when its height covers z in [-r, r]
            if abs(cyl["z"]) + r <= cyl["h"] / 2 - KNIFE_EDGE:
                m_cyl = point_segment_distance(np.array([cyl["x"], cyl["y"]]), a, b) - cyl["r"] - r
            elif abs(cyl["z"]) - r >= cyl["h"] / 2 + KNIFE_EDGE:
                m_cyl = np.array([np.inf])
            else:
                continue  # the cylinder's cap cuts the capsule: not a planar question
            rect = np.array([[box["x"], box["y"], box["sx"] / 2, box["sy"] / 2, box["yaw"]]])
            m_box = segment_rect_distance(a, b, rect)[:, 0] - r
            margin = np.concatenate([m_sphere, m_cyl, m_box])
            if np.abs(margin).min() < KNIFE_EDGE:
                continue
            checked += 1
            hits += margin.min() <= 0
            assert checker.is_free(q) == (margin.min() > 0), (q, margin)
    assert checked > 300 and 0.1 * checked < hits < 0.9 * checked


def test_vertical_plane_obstacles_are_placed_in_the_xz_plane():
    """A disc at (u, w) = (0, -0.5) blocks the hanging pendulum; the same disc at (0.8, 0) does not."""
    robot = make_pendulum()
    below = World([Obstacle("circle", {"u": 0.0, "w": -0.5, "r": 0.05})], plane="xz")
    aside = World([Obstacle("circle", {"u": 0.8, "w": 0.0, "r": 0.05})], plane="xz")
    for world, free_down, free_horizontal in ((below, False, True), (aside, True, False)):
        for checker in (CoalCollisionChecker(robot, world), PlanarChainChecker(robot.chain, 0.03, world)):
            assert checker.is_free(np.array([0.0])) is free_down
            assert checker.is_free(np.array([math.pi / 2])) is free_horizontal


def test_checkers_count_checks():
    robot = make_planar_arm(5)
    world = random_world(np.random.default_rng(0), "xy")
    for checker in (
        CoalCollisionChecker(robot, world),
        PlanarChainChecker(robot.chain, robot.link_radius, world),
        NoCollision(),
    ):
        for _ in range(7):
            checker.is_free(np.zeros(5))
        assert checker.checks == 7


def test_colliding_pairs_name_the_link_and_the_obstacle():
    robot = make_planar_arm(5)
    world = World([Obstacle("circle", {"u": 0.5, "w": 0.0, "r": 0.05}, name="pillar")])
    checker = CoalCollisionChecker(robot, world)
    pairs = checker.colliding_pairs(np.zeros(5))
    assert pairs and all(b == "pillar" for _, b in pairs)
    assert {a.split("_")[0] for a, _ in pairs} <= {"link1", "link2"}
    planar = PlanarChainChecker(robot.chain, robot.link_radius, world)
    assert planar.first_contact(robot.chain.points(np.zeros(5))).startswith("link")


# ---------------------------------------------------------------------------- analytic distances
def _sample_segment(a, b, n):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + t * (b - a)


def test_point_segment_distance_vs_brute_force():
    rng = np.random.default_rng(SEED + 2)
    n = 20001
    for k in range(60):
        p, a, b = rng.uniform(-1, 1, (3, 2))
        if k == 0:
            b = a.copy()  # a degenerate segment is a point
        brute = np.sqrt(((_sample_segment(a, b, n) - p) ** 2).sum(-1)).min()
        d = point_segment_distance(p, a, b)
        assert d <= brute + 1e-12
        assert brute - d <= np.linalg.norm(b - a) / (n - 1) + 1e-12


def _segment_cases(rng):
    cases = [tuple(rng.uniform(-1, 1, (4, 2))) for _ in range(40)]
    cases.append((np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.5, 0.0]), np.array([2.0, 0.0])))  # collinear
    cases.append((np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, 0.3]), np.array([1.0, 0.3])))  # parallel
    cases.append((np.array([-1.0, 0.0]), np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([0.0, 1.0])))  # X
    cases.append((np.array([0.0, 0.0]), np.array([1.0, 0.0]), np.array([0.5, 0.0]), np.array([0.5, 1.0])))  # T
    cases.append((np.array([0.0, 0.0]), np.array([0.0, 0.0]), np.array([0.5, 0.5]), np.array([0.5, -1.0])))  # point
    return cases


def test_segment_segment_distance_vs_brute_force():
    rng = np.random.default_rng(SEED + 3)
    n = 801
    crossings = 0
    for a, b, c, d in _segment_cases(rng):
        s1, s2 = _sample_segment(a, b, n), _sample_segment(c, d, n)
        brute = np.sqrt(((s1[:, None, :] - s2[None, :, :]) ** 2).sum(-1)).min()
        dist = segment_segment_distance(a, b, c, d)
        assert dist <= brute + 1e-12
        tol = (np.linalg.norm(b - a) + np.linalg.norm(d - c)) / (2 * (n - 1)) + 1e-12
        assert brute - dist <= tol, (a, b, c, d, dist, brute)
        assert dist == pytest.approx(segment_segment_distance(c, d, a, b), abs=1e-15)  # symmetric
        crossings += dist == 0.0
    assert crossings >= 5  # random crossings plus the X, T and collinear cases were exercised


def _rect_boundary(rect, n):
    u, w, hu, hw, yaw = rect
    corners = np.array([[-hu, -hw], [hu, -hw], [hu, hw], [-hu, hw]])
    edges = [_sample_segment(corners[k], corners[(k + 1) % 4], n) for k in range(4)]
    local = np.concatenate(edges)
    c, s = math.cos(yaw), math.sin(yaw)
    return local @ np.array([[c, s], [-s, c]]) + np.array([u, w])


def _inside_rect(points, rect):
    u, w, hu, hw, yaw = rect
    c, s = math.cos(yaw), math.sin(yaw)
    d = points - np.array([u, w])
    lu, lw = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    return (np.abs(lu) <= hu) & (np.abs(lw) <= hw)


def test_segment_rect_distance_vs_brute_force():
    rng = np.random.default_rng(SEED + 4)
    n_seg, n_edge = 400, 300
    rects = np.c_[rng.uniform(-0.5, 0.5, (6, 2)), rng.uniform(0.05, 0.4, (6, 2)), rng.uniform(-math.pi, math.pi, 6)]
    rects[0, 4] = 0.0  # axis-aligned
    A = rng.uniform(-1, 1, (15, 2))
    B = rng.uniform(-1, 1, (15, 2))
    A[0], B[0] = rects[1, :2] - 0.01, rects[1, :2] + 0.01  # entirely inside a rectangle
    B[1] = A[1]  # a point
    B[2] = A[2] + np.array([1e-3, 0.0])  # very short
    D = segment_rect_distance(A, B, rects)
    assert D.shape == (15, 6)
    hits = 0
    for i in range(15):
        seg = _sample_segment(A[i], B[i], n_seg)
        for j in range(6):
            if _inside_rect(seg, rects[j]).any():
                brute = 0.0
            else:
                edge = _rect_boundary(rects[j], n_edge)
                brute = np.sqrt(((seg[:, None, :] - edge[None, :, :]) ** 2).sum(-1)).min()
            hu, hw = rects[j, 2:4]
            tol = np.linalg.norm(B[i] - A[i]) / (2 * (n_seg - 1)) + 2 * max(hu, hw) / (2 * (n_edge - 1)) + 1e-12
            assert D[i, j] <= brute + 1e-12, (i, j)
            assert brute - D[i, j] <= tol, (i, j, D[i, j], brute)
            hits += D[i, j] == 0.0
    assert hits >= 3
    # the pairwise form (the checker's narrow phase) is the same numbers, element by element
    i, j = np.meshgrid(np.arange(15), np.arange(6), indexing="ij")
    pairs = segment_rect_pair_distance(A[i.ravel()], B[i.ravel()], rects[j.ravel()])
    assert np.array_equal(pairs, D.ravel())


def test_batched_narrow_phases_equal_the_distances_taken_one_by_one_bit_for_bit():
    """The pairs' four endpoint distances and a box's four corners are evaluated in one batch: the same
    numbers as the four separate evaluations (crossings, touching, zero-length and collinear segments too)."""
    rng = np.random.default_rng(SEED + 9)
    k = 400
    a, b, c, d = (rng.uniform(-1, 1, (k, 2)) for _ in range(4))
    b[:20] = a[:20]  # points
    c[20:40], d[20:40] = a[20:40], b[20:40]  # the same segment
    c[40:60] = b[40:60]  # touching at an end
    d[60:80] = a[60:80] + 2.0 * (b[60:80] - a[60:80])  # collinear, overlapping
    one_by_one = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    crossing = segment_segment_distance(a, b, c, d) == 0.0
    assert np.array_equal(segment_segment_distance(a, b, c, d)[~crossing], one_by_one[~crossing])
    assert crossing.sum() >= 20
    rects = np.c_[rng.uniform(-0.5, 0.5, (5, 2)), rng.uniform(0.05, 0.4, (5, 2)), rng.uniform(-math.pi, math.pi, 5)]
    rects[0, 4] = 0.0
    cos, sin = np.cos(rects[:, 4]), np.sin(rects[:, 4])

    def local(p):
        q = p[:, None, :] - rects[None, :, :2]
        return np.stack((cos * q[..., 0] + sin * q[..., 1], -sin * q[..., 0] + cos * q[..., 1]), axis=-1)

    la, lb = local(a), local(b)
    half = np.broadcast_to(rects[None, :, 2:4], la.shape)
    corners = np.full(la.shape[:-1], np.inf)
    for sign in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        corners = np.minimum(corners, point_segment_distance(np.asarray(sign) * half, la, lb))
    dist = segment_rect_distance(a, b, rects)
    inside = dist == 0.0
    ends = np.minimum(*(np.sqrt((np.maximum(np.abs(p) - half, 0.0) ** 2).sum(-1)) for p in (la, lb)))
    assert np.array_equal(dist[~inside], np.minimum(ends, corners)[~inside])
    i, j = np.meshgrid(np.arange(k), np.arange(5), indexing="ij")
    assert np.array_equal(segment_rect_pair_distance(a[i.ravel()], b[i.ravel()], rects[j.ravel()]), dist.ravel())


# ---------------------------------------------------------------------------- broad phase
def _true_self_pairs(a, b, radius):
    n = len(a)
    i, j = np.triu_indices(n, k=2)
    d = segment_segment_distance(a[i], b[i], a[j], b[j])
    hit = d <= 2 * radius
    return set(zip(i[hit].tolist(), j[hit].tolist(), strict=True))


def _curled_chain(rng, n):
    """A random walk of joint angles: long chains that cross themselves many times."""
    return rng.normal(0.0, rng.uniform(0.05, 0.6), n)


@pytest.mark.parametrize("n", [50, 300, 1500])
def test_candidate_pairs_contain_every_colliding_pair(n):
    robot = make_planar_arm(n)
    checker = PlanarChainChecker(robot.chain, robot.link_radius, World([]), self_collision=True)
    rng = np.random.default_rng(SEED + n)
    total_true = 0
    for k in range(6 if n < 1500 else 2):
        q = _curled_chain(rng, n) if k else rng.uniform(-math.pi, math.pi, n)
        pts = robot.chain.points(q)
        a, b = pts[:-1], pts[1:]
        cand = checker.candidate_pairs(a, b)
        assert cand.ndim == 2 and cand.shape[1] == 2
        assert np.all(cand[:, 1] - cand[:, 0] >= 2)
        assert len({tuple(p) for p in cand.tolist()}) == len(cand)  # no duplicates
        truth = _true_self_pairs(a, b, robot.link_radius)
        assert truth <= {tuple(p) for p in cand.tolist()}
        total_true += len(truth)
        # the narrow phase then decides exactly as the O(N^2) reference does
        assert (checker._self_contact(a, b) is None) == (not truth)
        assert checker.is_free(q) == (not truth)
    assert total_true > 0


def test_candidate_pairs_stay_few_for_a_straight_chain():
    """The broad phase is not O(N^2): a straight 1500-link arm has O(N) candidate pairs."""
    robot = make_planar_arm(1500)
    checker = PlanarChainChecker(robot.chain, robot.link_radius, World([]), self_collision=True)
    pts = robot.chain.points(np.zeros(1500))
    cand = checker.candidate_pairs(pts[:-1], pts[1:])
    assert len(cand) <= 10 * 1500
    assert checker.is_free(np.zeros(1500))


# ---------------------------------------------------------------------------- make_checker
def test_make_checker_picks_the_right_checker():
    planar_world = World([Obstacle("circle", {"u": 0.5, "w": 0.5, "r": 0.1})])
    assert isinstance(make_checker(make_planar_arm(5), planar_world), CoalCollisionChecker)
    assert isinstance(make_checker(make_planar_arm(60), planar_world), PlanarChainChecker)
    assert isinstance(make_checker(make_planar_arm(5), planar_world, prefer="planar"), PlanarChainChecker)
    assert isinstance(make_checker(make_planar_arm(5), World([])), NoCollision)
    assert isinstance(make_checker(make_planar_arm(5), World([]), self_collision=True), CoalCollisionChecker)
    with pytest.raises(InvalidValueError, match="collision_checker"):
        make_checker(make_planar_arm(5), planar_world, prefer="fcl")
    with pytest.raises(InvalidValueError, match="planar chain"):
        make_checker(make_car(), planar_world, prefer="planar")
    sphere_world = World([Obstacle("sphere", {"x": 0.5, "y": 0.0, "z": 0.0, "r": 0.1})])
    assert isinstance(make_checker(make_planar_arm(60), sphere_world), CoalCollisionChecker)
    with pytest.raises(InvalidValueError, match="planar obstacles"):
        PlanarChainChecker(make_planar_arm(5).chain, 0.01, sphere_world)


# ---------------------------------------------------------------------------- obstacle parsing
def test_parse_obstacles_good_specs():
    obs = parse_obstacles("circle(0.5, 0.3, 0.1); rect(0.2, -0.5, 0.1, 0.4, yaw=0.3)\nsphere(1, 2, 3, r=0.5)")
    assert [o.kind for o in obs] == ["circle", "rect", "sphere"]
    assert obs[0].params == {"u": 0.5, "w": 0.3, "r": 0.1}
    assert obs[1].params == {"u": 0.2, "w": -0.5, "su": 0.1, "sw": 0.4, "yaw": 0.3}
    assert obs[2]["r"] == 0.5
    assert parse_obstacles("rect(0, 0, 1, 2)")[0]["yaw"] == 0.0  # default
    assert parse_obstacles("box(0,0,0,1,1,1)")[0].params["roll"] == 0.0
    assert parse_obstacles("") == [] and parse_obstacles("none") == [] and parse_obstacles("  ;  ") == []
    mesh = parse_obstacles("mesh('rock.stl', z=0.5, scale=2)")[0]
    assert mesh["file"] == "rock.stl" and mesh["z"] == 0.5 and mesh["scale"] == 2.0
    world = World(obs)
    again = parse_obstacles(world.spec())
    assert [(o.kind, o.params) for o in again] == [(o.kind, o.params) for o in obs]
    np.testing.assert_allclose(world.circles, [[0.5, 0.3, 0.1]])
    np.testing.assert_allclose(world.rects, [[0.2, -0.5, 0.05, 0.2, 0.3]])  # half sizes


@pytest.mark.parametrize(
    ("text", "error", "words"),
    [
        ("triangle(1, 2, 3)", UnknownNameError, ["triangle", "circle", "rect", "sphere"]),
        ("circle(1, 2)", InvalidValueError, ["'r' is missing", "circle(u, w, r)"]),
        ("circle(1, 2, 3, 4)", InvalidValueError, ["at most 3 arguments"]),
        ("circle(a, 1, 1)", InvalidValueError, ["circle.u", "a number"]),
        ("circle(0, 0, -1)", InvalidValueError, ["circle.r", "positive"]),
        ("rect(0, 0, 0, 1)", InvalidValueError, ["rect.su", "positive"]),
        ("rect(0, 0, 1, 1, angle=2)", UnknownNameError, ["angle", "yaw"]),
        ("circle 1 2 3", InvalidValueError, ["kind(arg, ...)"]),
        ("circle(0, 0, inf)", InvalidValueError, ["positive finite"]),
    ],
)
def test_parse_obstacles_bad_specs_say_why(text, error, words):
    with pytest.raises(error) as info:
        parse_obstacles(text)
    message = str(info.value)
    for word in words:
        assert word in message, (word, message)


def test_obstacle_and_world_validation():
    with pytest.raises(UnknownNameError, match="obstacle kind"):
        Obstacle("cone", {})
    with pytest.raises(InvalidValueError, match="plane"):
        World([], plane="yz")
    world = World([Obstacle("mesh", {"file": "missing.stl", "x": 0.0, "y": 0.0, "z": 0.0, "scale": 1.0})])
    with pytest.raises(InvalidValueError, match="existing mesh file"):
        world.coal_objects()
