"""``arm-scene``: a seeded suite of planar-arm scenes, with disjoint development and evaluation sets.

Scene ``K`` (any integer ``K >= 0``) is drawn from its own random stream
(``numpy.random.default_rng((SUITE_SEED, K))``), so it is the same on every machine and for every
``n_links``, and no scene depends on another. A scene is:

* **the arm**: the unit-length planar chain of the ``arm`` problem, base at the origin;
* **obstacles**: 2 to 8, each a disc (radius 0.04-0.15 m) or a rotated box (sides 0.05-0.35 m),
  placed uniformly in the disc of radius 1.15 m around the base, at least 0.1 m from the base;
* **a start posture** that is not straight: the chain follows a smooth curve of unit length from
  the base whose tangent direction is ``theta(s) = theta0 + c1 s + c2 sin(pi s) + c3 sin(2 pi s)``
  (arc length ``s`` in [0, 1], random ``theta0`` and ``c``, scaled so that the tangent turns by at
  most 1.3 rad either way from ``theta0`` and the curvature stays below 3 rad/m). Link ``k`` of an
  ``N``-link chain points along ``theta((k + 1/2) / N)``; since the tangent stays within 1.3 rad of
  ``theta0`` (< pi/2), the curve advances monotonically along ``theta0`` and the chain cannot
  cross itself. Every obstacle keeps :data:`CLEARANCE` from the chains of ``N = 1 .. 6`` links and
  from the curve itself (the chains of ``N >= 7`` links lie within 0.008 m of the curve at a
  curvature below 3 rad/m, and their capsule radius is at most 0.01 m): the start is collision
  free for every ``N``;
* **a goal point** in the reachable disc (0.25-0.95 m from the base, at least 0.25 m from the
  start's end effector), at least :data:`GOAL_CLEARANCE` from every obstacle, with a *witness*:
  the chain bent into a circular arc that ends exactly at the goal (equal joint angles ``beta``
  with ``sin(N beta / 2) / (N sin(beta / 2)) = |goal|``, :meth:`Scene.witness_posture`) keeps
  :data:`CLEARANCE` from every obstacle too, so a collision-free posture reaching the goal exists
  for every ``N >= 2`` (one link reaches only the unit circle);
* **hidden goals**: a scene is *hidden* when the segment from the start curve's end point (the
  start's end effector; for ``N`` links it lies within ``0.01 / N^2`` m of it) to the goal
  crosses an obstacle. Half of the scenes (a coin of the scene's stream) place their first
  obstacle across that segment (centred on it), so at least about half are hidden.

**The two sets.** :data:`DEVELOPMENT` (scenes 0-99) is where defaults are chosen;
:data:`EVALUATION` (scenes 1000-1099) is where reported figures are measured, and no default is
chosen there. The goal tolerances of the suite are :data:`TOLERANCES` (0.05, 0.01 and 0.001 m;
``goal_radius``, default 0.01).

In a ``.cfg`` file: ``problem = arm-scene`` with ``scene = 1004`` and ``n_links = 100``; from
Python: ``make_problem("arm-scene", {"scene": 1004, "n_links": 100})``, or :func:`make_scene`
for the scene's geometry alone. The generic replay draws the scene's obstacles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, register_problem
from ompl_taskspace.core.world import Obstacle
from ompl_taskspace.problems.arm import arm_params, build_arm

FloatArray = NDArray[np.float64]

#: the suite's fixed entropy: scene K is drawn from default_rng((SUITE_SEED, K))
SUITE_SEED = 33_2010
#: the development scenes: defaults are chosen here
DEVELOPMENT = range(0, 100)
#: the evaluation scenes: reported figures are measured here (disjoint from DEVELOPMENT)
EVALUATION = range(1000, 1100)
#: the goal tolerances of the suite [m]
TOLERANCES = (0.05, 0.01, 0.001)
#: least distance from every obstacle to the start chains and curve and to the witness arc [m]
CLEARANCE = 0.03
#: least distance from every obstacle to the goal point [m]
GOAL_CLEARANCE = 0.05
#: largest tangent deviation [rad] and curvature [rad/m] of the start curve
MAX_BEND, MAX_CURVATURE = 1.3, 3.0
#: the chains checked link by link (longer chains lie within 0.008 m of the curve)
_SHORT_CHAINS = (1, 2, 3, 4, 5, 6)
_CURVE_LINKS = 400  # the curve itself, as a fine chain


@dataclass(frozen=True)
class Scene:
    """One scene of the suite (see the module docstring).

    Attributes:
        index: The scene number ``K``.
        obstacles: The obstacles (discs and rotated boxes in the arm's plane).
        theta0: Start curve's direction at the base [rad].
        bend: The coefficients ``(c1, c2, c3)`` of the start curve's tangent [rad].
        goal: The goal point [m].
        witness_turn: +1 or -1: the side the witness arc bends to.
        hidden: Whether the segment from the start's end effector to the goal crosses an obstacle.
    """

    index: int
    obstacles: tuple[Obstacle, ...]
    theta0: float
    bend: tuple[float, float, float]
    goal: tuple[float, float]
    witness_turn: int
    hidden: bool

    def tangent(self, s: FloatArray) -> FloatArray:
        """The start curve's direction at arc lengths ``s`` in [0, 1] [rad]."""
        return _tangent(self.theta0, self.bend, s)

    def start_posture(self, n_links: int) -> FloatArray:
        """The joint angles of the start for ``n_links`` links (link ``k`` along ``theta((k + 1/2)/N)``) [rad]."""
        return _posture(self.tangent((np.arange(n_links) + 0.5) / n_links))

    def start_end_effector(self) -> FloatArray:
        """The start curve's end point (the start's end effector up to ``0.01 / N^2``) [m]."""
        return _chain_points(self.start_posture(_CURVE_LINKS * 10))[-1]

    def witness_posture(self, n_links: int) -> FloatArray:
        """Joint angles of the circular-arc posture whose end effector is exactly the goal (``n_links >= 2``) [rad].

        Raises:
            InvalidValueError: ``n_links < 2``.
        """
        return _witness(np.asarray(self.goal), n_links, self.witness_turn)

    def obstacle_spec(self) -> str:
        """The obstacles in the ``obstacles`` parameter's syntax."""
        return "; ".join(o.spec() for o in self.obstacles)


def _tangent(theta0: float, c: tuple[float, float, float], s: FloatArray) -> FloatArray:
    s = np.asarray(s, dtype=float)
    return theta0 + c[0] * s + c[1] * np.sin(math.pi * s) + c[2] * np.sin(2 * math.pi * s)


def _posture(phi: FloatArray) -> FloatArray:
    """Joint angles from absolute link directions: ``q_0 = phi_0`` (wrapped), ``q_k = phi_k - phi_{k-1}``."""
    q = np.diff(phi, prepend=0.0)
    q[0] = (q[0] + math.pi) % (2 * math.pi) - math.pi
    return q


def _chain_points(q: FloatArray) -> FloatArray:
    """Joint positions ``(N + 1, 2)`` of the unit-length chain with joint angles ``q``, base at the origin."""
    phi = np.cumsum(q)
    steps = np.stack([np.cos(phi), np.sin(phi)], axis=1) / len(q)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def _along(points: FloatArray, spacing: float = 0.005) -> FloatArray:
    """Points along the polyline ``points`` at most ``spacing`` apart [m]."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        k = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        out.append(a + (b - a) * (np.arange(1, k + 1)[:, None] / k))
    return np.vstack(out)


def _witness(goal: FloatArray, n: int, turn: int) -> FloatArray:
    """Equal joint angles ``turn * beta`` bending the chain into an arc that ends at ``goal``.

    The end point of ``sum_k (1/N) exp(i (phi0 + k beta))`` has length
    ``|sin(N beta / 2) / (N sin(beta / 2))|``, decreasing from 1 to 0 on ``beta`` in ``(0, 2 pi / N)``;
    bisection finds ``beta`` for ``|goal|``, and ``phi0 = atan2(goal) - turn (N - 1) beta / 2`` points it.
    """
    if n < 2:
        raise InvalidValueError("n_links", n, "at least 2 links for a witness posture (one link reaches only |y| = 1)")
    c = float(np.linalg.norm(goal))
    lo, hi = 0.0, 2 * math.pi / n
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if math.sin(n * mid / 2) / (n * math.sin(mid / 2)) > c:
            lo = mid
        else:
            hi = mid
    beta = 0.5 * (lo + hi)
    q = np.full(n, turn * beta)
    q[0] = math.atan2(goal[1], goal[0]) - turn * (n - 1) * beta / 2
    q[0] = (q[0] + math.pi) % (2 * math.pi) - math.pi
    return q


def signed_distance(obstacle: Obstacle, points: FloatArray) -> FloatArray:
    """Signed distance [m] from ``points`` ``(k, 2)`` to a disc or rotated box (negative inside)."""
    centre = np.array([obstacle["u"], obstacle["w"]])
    d = np.asarray(points, dtype=float) - centre
    if obstacle.kind == "circle":
        return np.linalg.norm(d, axis=1) - obstacle["r"]
    c, s = math.cos(obstacle["yaw"]), math.sin(obstacle["yaw"])
    local = np.abs(d @ np.array([[c, -s], [s, c]]))  # rows: (d . e_u, d . e_w)
    q = local - 0.5 * np.array([obstacle["su"], obstacle["sw"]])
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(np.max(q, axis=1), 0.0)


def segment_crosses(obstacle: Obstacle, a: FloatArray, b: FloatArray) -> bool:
    """Whether the segment ``a``-``b`` has a point inside (or on) the obstacle (exact).

    Disc: the segment's closest point to the centre is within ``r``. Box: the segment, in the
    box's frame, clipped to the box (Liang-Barsky) is not empty.
    """
    centre = np.array([obstacle["u"], obstacle["w"]])
    a, b = np.asarray(a, dtype=float) - centre, np.asarray(b, dtype=float) - centre
    if obstacle.kind == "circle":
        ab = b - a
        t = float(np.clip(-(a @ ab) / (ab @ ab), 0.0, 1.0)) if ab @ ab > 0 else 0.0
        return bool(np.linalg.norm(a + t * ab) <= obstacle["r"])
    c, s = math.cos(obstacle["yaw"]), math.sin(obstacle["yaw"])
    rot = np.array([[c, -s], [s, c]])
    a, b = a @ rot, b @ rot
    half = 0.5 * np.array([obstacle["su"], obstacle["sw"]])
    t0, t1 = 0.0, 1.0
    for i in range(2):
        da = b[i] - a[i]
        for p, q in ((-da, a[i] + half[i]), (da, half[i] - a[i])):
            if p == 0.0:
                if q < 0:
                    return False
                continue
            t = q / p
            if p < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
            if t0 > t1:
                return False
    return True


def _random_obstacle(rng: np.random.Generator, centre: FloatArray) -> Obstacle:
    u, w = float(centre[0]), float(centre[1])
    if rng.random() < 0.5:
        return Obstacle("circle", {"u": u, "w": w, "r": float(rng.uniform(0.04, 0.15))})
    su, sw = (float(v) for v in rng.uniform(0.05, 0.35, 2))
    return Obstacle("rect", {"u": u, "w": w, "su": su, "sw": sw, "yaw": float(rng.uniform(0.0, math.pi))})


def _in_disc(rng: np.random.Generator, radius: float) -> FloatArray:
    r, a = radius * math.sqrt(rng.random()), rng.uniform(-math.pi, math.pi)
    return np.array([r * math.cos(a), r * math.sin(a)])


def _start_curve(rng: np.random.Generator) -> tuple[float, tuple[float, float, float]]:
    theta0 = float(rng.uniform(-math.pi, math.pi))
    c = rng.uniform(-1.0, 1.0, 3) * np.array([1.2, 1.0, 0.5])
    s = np.linspace(0.0, 1.0, 1001)
    dev = np.abs(_tangent(0.0, tuple(c), s)).max()
    curv = np.abs(c[0] + c[1] * math.pi * np.cos(math.pi * s) + c[2] * 2 * math.pi * np.cos(2 * math.pi * s)).max()
    c = c * min(1.0, MAX_BEND / max(dev, 1e-12), MAX_CURVATURE / max(curv, 1e-12))
    return theta0, (float(c[0]), float(c[1]), float(c[2]))


@lru_cache(maxsize=4096)
def make_scene(index: int) -> Scene:
    """Scene ``index`` of the suite (deterministic; see the module docstring).

    Raises:
        InvalidValueError: ``index`` is negative.
    """
    if not (isinstance(index, int) and index >= 0):
        raise InvalidValueError("scene", index, "a scene number >= 0")
    rng = np.random.default_rng((SUITE_SEED, index))
    theta0, bend = _start_curve(rng)
    start = Scene(index, (), theta0, bend, (0.0, 0.0), 1, False)
    guarded = np.vstack([_along(_chain_points(start.start_posture(n))) for n in (*_SHORT_CHAINS, _CURVE_LINKS)])
    ee = start.start_end_effector()
    n_obstacles = int(rng.integers(2, 9))
    want_hidden = bool(rng.random() < 0.5)

    def fits(ob: Obstacle, goal: FloatArray) -> bool:
        if signed_distance(ob, np.zeros((1, 2)))[0] < 0.1:
            return False
        if signed_distance(ob, goal[None, :])[0] < GOAL_CLEARANCE:
            return False
        return bool(signed_distance(ob, guarded).min() >= CLEARANCE)

    while True:  # a goal, then obstacles around it; both again if no witness arc stays clear
        goal = _in_disc(rng, 0.95)
        if np.linalg.norm(goal) < 0.25 or np.linalg.norm(goal - ee) < 0.25:
            continue
        turn = 1 if rng.random() < 0.5 else -1
        obstacles: list[Obstacle] = []
        if want_hidden:
            for _ in range(50):
                ob = _random_obstacle(rng, ee + rng.uniform(0.35, 0.65) * (goal - ee))
                if fits(ob, goal):
                    obstacles.append(ob)
                    break
            if not obstacles:
                continue
        for _ in range(200 * n_obstacles):
            if len(obstacles) == n_obstacles:
                break
            ob = _random_obstacle(rng, _in_disc(rng, 1.15))
            if fits(ob, goal):
                obstacles.append(ob)
        if len(obstacles) < 2:
            continue
        clear = []
        for t in (turn, -turn):
            arc = _witness_points(goal, t)
            if all(signed_distance(ob, arc).min() >= CLEARANCE for ob in obstacles):
                clear.append(t)
        if not clear:
            continue
        hidden = any(segment_crosses(ob, ee, goal) for ob in obstacles)
        named = tuple(Obstacle(o.kind, o.params, f"obstacle{i}_{o.kind}") for i, o in enumerate(obstacles))
        return Scene(index, named, theta0, bend, (float(goal[0]), float(goal[1])), clear[0], hidden)


def _witness_points(goal: FloatArray, turn: int) -> FloatArray:
    return np.vstack([_along(_chain_points(_witness(goal, n, turn))) for n in (2, 3, 4, 5, 6, _CURVE_LINKS)])


#: parameters the scene sets itself
_SET_BY_SCENE = ("obstacles", "start", "start_angle", "goal_position", "total_length")


@register_problem(
    "arm-scene",
    "planar arm in scene K of the seeded suite (development 0-99, evaluation 1000-1099)",
    [
        Param(
            "scene",
            "int",
            0,
            "scene number K (development set 0-99, evaluation set 1000-1099; any K >= 0 is a scene)",
            low=0,
            high=10**9,
        ),
        *[
            Param(
                "n_links",
                "int",
                10,
                "number of links N of the unit-length chain (N >= 2: one link reaches only the unit circle)",
                low=2,
                high=5000,
            )
            if p.name == "n_links"
            else p
            for p in arm_params(_SET_BY_SCENE, goal_radius=0.01)
        ],
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The unit-length arm in scene ``v["scene"]``: its obstacles, start posture and goal point."""
    scene = make_scene(v["scene"])
    n = v["n_links"]
    q = scene.start_posture(n)
    values = dict(v)
    values["obstacles"] = list(scene.obstacles)
    values["total_length"] = 1.0
    values["start_angle"] = 0.0
    values["goal_position"] = list(scene.goal)
    values["start"] = list(q) + ([0.0] * n if v["mode"] == "dynamic" else [])
    hidden = "hidden" if scene.hidden else "visible"
    return build_arm(
        values,
        "arm-scene",
        f"{n}-link planar arm, scene {scene.index} ({len(scene.obstacles)} obstacles, goal {hidden})",
    )
