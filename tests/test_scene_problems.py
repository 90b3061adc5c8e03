"""The scene suite (``arm-scene``) and OMPL's PlanarManipulator problems (``corridor``, ``constricted``).

* scene K is the same scene every time, independent of N and of the other scenes;
* the development and evaluation sets are disjoint;
* the start is collision free, and the witness posture reaches the goal exactly without
  collision, for several N (the problem's own collision checker, self collision included);
* at least a third of the development scenes hide the goal from the start's end effector (checked
  by points along the segment, independently of the suite's exact test);
* obstacles, start and goal follow the stated ranges;
* corridor and constricted: OMPL's geometry at several N (goal in the slot / above the plate,
  the straight start valid, tolerance 1e-3), usable from a ``.cfg`` file, TS-RRT's invariants on a
  small instance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget

from ompl_taskspace.config import problem_from_config, read_config
from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.arm_scene import (
    DEVELOPMENT,
    EVALUATION,
    TOLERANCES,
    make_scene,
    segment_crosses,
    signed_distance,
)
from ompl_taskspace.problems.planar_manipulator import constricted_geometry, corridor_geometry
from ompl_taskspace.setup import make_setup

#: scenes checked at every N (the whole development set is checked at N = 10)
SAMPLE = list(range(0, 100, 9)) + [1000, 1033, 1099]


def test_same_scene_every_time_and_for_every_n():
    a = make_scene.__wrapped__(17)  # not the cached one: generated again
    b = make_scene.__wrapped__(17)
    assert a == b
    p10 = make_problem("arm-scene", {"scene": 17, "n_links": 10})
    p50 = make_problem("arm-scene", {"scene": 17, "n_links": 50})
    assert (
        [o.spec() for o in p10.world.obstacles]
        == [o.spec() for o in p50.world.obstacles]
        == [o.spec() for o in a.obstacles]
    )
    np.testing.assert_array_equal(p10.goal.center, a.goal)
    np.testing.assert_array_equal(p10.start, a.start_posture(10))
    assert make_scene(18).obstacles != a.obstacles


def test_development_and_evaluation_sets_are_disjoint():
    assert set(DEVELOPMENT).isdisjoint(EVALUATION)
    assert len(DEVELOPMENT) == len(EVALUATION) == 100
    assert TOLERANCES == (0.05, 0.01, 0.001)


def test_scenes_follow_the_stated_ranges():
    for k in DEVELOPMENT:
        s = make_scene(k)
        assert 2 <= len(s.obstacles) <= 8
        assert 0.25 <= np.linalg.norm(s.goal) <= 0.95
        assert np.linalg.norm(np.asarray(s.goal) - s.start_end_effector()) >= 0.25
        for o in s.obstacles:
            assert signed_distance(o, np.asarray([s.goal]))[0] >= 0.05
            assert o.kind in ("circle", "rect")
        q = s.start_posture(50)
        assert np.max(np.abs(q[1:])) > 1e-3  # not straight


@pytest.mark.parametrize("n", [2, 3, 5, 10, 20, 50, 200])
def test_start_and_witness_are_collision_free(n):
    scenes = DEVELOPMENT if n == 10 else SAMPLE
    for k in scenes:
        problem = make_problem("arm-scene", {"scene": k, "n_links": n})
        free = problem.checker.is_free
        assert free(problem.start), f"scene {k}: start collides at N = {n}"
        w = make_scene(k).witness_posture(n)
        assert np.all(np.abs(w) <= math.pi)
        assert free(w), f"scene {k}: witness collides at N = {n}"
        y = problem.task_space.project(w)
        assert np.linalg.norm(y - problem.goal.center) < 1e-9
        make_setup(problem)  # the setup's own start check


def test_long_chains_start_collision_free():
    for k in SAMPLE[:5]:
        problem = make_problem("arm-scene", {"scene": k, "n_links": 1500})
        assert problem.checker.is_free(problem.start)
        assert problem.checker.is_free(make_scene(k).witness_posture(1500))


def test_at_least_a_third_of_the_development_goals_are_hidden():
    hidden = 0
    for k in DEVELOPMENT:
        s = make_scene(k)
        problem = make_problem("arm-scene", {"scene": k, "n_links": 10})
        a = problem.task_space.project(problem.start)
        b = np.asarray(s.goal)
        pts = a + np.linspace(0.0, 1.0, 4001)[:, None] * (b - a)
        inside = any(signed_distance(o, pts).min() < 0 for o in s.obstacles)
        assert inside == s.hidden, f"scene {k}"
        hidden += inside
    assert hidden >= len(DEVELOPMENT) / 3


def test_segment_crossing_is_exact_on_simple_cases():
    from ompl_taskspace.core.world import Obstacle

    box = Obstacle("rect", {"u": 0.0, "w": 0.0, "su": 0.2, "sw": 0.1, "yaw": math.pi / 4})
    disc = Obstacle("circle", {"u": 0.0, "w": 0.0, "r": 0.1})
    assert segment_crosses(box, np.array([-1.0, 0.0]), np.array([1.0, 0.0]))
    assert not segment_crosses(box, np.array([-1.0, 0.2]), np.array([1.0, 0.2]))
    assert segment_crosses(disc, np.array([-1.0, 0.099]), np.array([1.0, 0.099]))
    assert not segment_crosses(disc, np.array([0.2, 0.0]), np.array([1.0, 0.0]))
    rng = np.random.default_rng(3)
    for _ in range(200):  # against dense points on the segment
        a, b = rng.uniform(-0.3, 0.3, (2, 2))
        pts = a + np.linspace(0, 1, 2001)[:, None] * (b - a)
        for o in (box, disc):
            d = signed_distance(o, pts).min()
            if abs(d) > 1e-3:
                assert segment_crosses(o, a, b) == (d < 0)


def test_scene_errors_say_what_is_wrong():
    with pytest.raises(InvalidValueError, match="scene"):
        make_scene(-1)
    with pytest.raises(OmplTaskspaceError, match="scene"):
        make_problem("arm-scene", {"scene": "first"})
    with pytest.raises(InvalidValueError, match="2 links"):
        make_scene(0).witness_posture(1)


# ---------------------------------------------------------------------------- OMPL's problems
@pytest.mark.parametrize("n", [7, 10, 20, 50, 100])
def test_corridor_has_omlps_geometry(n):
    boxes, base_y, goal = corridor_geometry(n)
    gap = (1.1 * math.pi + math.log(n) / n) / n
    (l0, l1, ly0, ly1), (r0, r1, _, _) = boxes
    assert l0 == 0 and math.isclose(r0 - l1, gap) and r1 == 1.25 and math.isclose(ly0, gap)
    assert math.isclose(base_y, gap / 2)
    assert l1 < goal[0] < r0  # the goal is in the slot between the boxes
    problem = make_problem("corridor", {"n_links": n})
    assert problem.goal.radius == 1e-3
    np.testing.assert_array_equal(problem.start, np.zeros(n))
    np.testing.assert_allclose(problem.goal.center, [goal[0], goal[1] - base_y])
    assert problem.checker.is_free(problem.start)
    make_setup(problem)


@pytest.mark.parametrize("n", [3, 10, 20, 50, 100])
def test_constricted_has_ompls_geometry(n):
    boxes, base_y, goal = constricted_geometry(n)
    gap = 2 * math.log10(n) / n
    lower, upper, plate = boxes
    assert math.isclose(upper[2] - lower[3], 2.0 / n) and base_y == 0.5
    assert math.isclose(plate[0], 0.5 + gap) and math.isclose(plate[2], 0.5 + gap / 2)
    assert goal == (0.75, 0.5 + 1.5 * gap)
    problem = make_problem("constricted", {"n_links": n})
    assert problem.checker.is_free(problem.start)
    bent = np.zeros(n)
    bent[n // 2] = 0.5  # the first half cannot turn in the channel
    bent[1] = 0.5
    assert not problem.checker.is_free(bent)
    make_setup(problem)


def test_too_few_links_are_refused():
    with pytest.raises(OmplTaskspaceError, match="n_links"):
        make_problem("corridor", {"n_links": 6})
    with pytest.raises(OmplTaskspaceError, match="n_links"):
        make_problem("constricted", {"n_links": 2})
    with pytest.raises(OmplTaskspaceError, match="n_links"):
        make_problem("arm-scene", {"n_links": 1})  # one link reaches only the unit circle, the goals lie inside


def test_scene_and_corridor_from_a_cfg_file(tmp_path):
    cfg = tmp_path / "scene.cfg"
    cfg.write_text("[problem]\nname = arm-scene\nscene = 1004\nn_links = 30\ngoal_radius = 0.001\n")
    problem = problem_from_config(read_config(str(cfg)))
    assert problem.name == "arm-scene" and problem.goal.radius == 0.001
    assert [o.spec() for o in problem.world.obstacles] == [o.spec() for o in make_scene(1004).obstacles]
    cfg.write_text("[problem]\nname = corridor\nn_links = 12\n")
    assert problem_from_config(read_config(str(cfg))).name == "corridor"


def test_tsrrt_keeps_its_invariants_on_a_scene_and_the_corridor():
    from ompl_taskspace.planner_registry import make_planner

    for name, params in (("arm-scene", {"scene": 3, "n_links": 10, "goal_radius": 0.05}), ("corridor", {})):
        problem = make_problem(name, params)
        setup = make_setup(problem)
        planner = make_planner("tsrrt", setup, {"seed": 2})
        setup.setPlanner(planner)
        setup.solve(check_budget(3000))
        assert planner.last_error is None, planner.last_error
        assert planner.goal_point_source == "goal region"
        states = planner.tree_states()
        assert len(states) > 1
        assert all(problem.checker.is_free(x) for x in states)


def test_the_replay_draws_the_scene_and_the_corridor(tmp_path):
    from rrd_contents import read_rrd

    from ompl_taskspace.replay import write_problem_replay

    for name, params in (("arm-scene", {"scene": 5, "n_links": 10}), ("corridor", {"n_links": 10})):
        problem = make_problem(name, params)
        path = write_problem_replay(tmp_path / f"{name}.rrd", problem, None)
        drawn = read_rrd(path).under("world/obstacles")
        assert {f"world/obstacles/{o.name}" for o in problem.world.obstacles} <= drawn
