"""Task-space visibility in TSRRT's choice of the node a sample extends (issue 33, round 6).

Properties and invariants, with fixed seeds and call budgets:

* the free-hand sampler's ``visible`` says whether a segment keeps the margin from every obstacle:
  a visible segment's points all do, an invisible one comes within the margin somewhere (dense points);
* with a ``task_visible`` hook every sample TSRRT extends goes to a node that sees it, and to the
  nearest such node whose domain holds it; samples no node sees are dropped and counted; the tree is
  valid, re-propagates through OMPL and repeats with the seed;
* with ``goal_visibility`` only the goal bias's samples are filtered so;
* with ``task_visibility = False``, or without a hook, the tree is the one of the planner before (the
  same arrays); a malformed hook is a clear error; the planar-manipulator problems give the hook;
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget

from ompl_taskspace.core.collision import segment_rect_distance
from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners import TSRRT, TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def constricted20():
    return make_problem("constricted", {"n_links": "20"})


def test_visible_segments_keep_the_margin_and_hidden_ones_do_not(constricted20):
    sampler = constricted20.extras["task_sampler"]
    assert constricted20.extras["task_visible"] == sampler.visible
    rng = np.random.default_rng(3)
    Y = np.array([sampler(rng) for _ in range(120)])
    y = sampler(rng)
    seen = sampler.visible(Y, y)
    assert seen.shape == (120,) and 0 < seen.sum() < 120  # the plate and the channel hide some, not all
    t = np.linspace(0.0, 1.0, 401)[None, :, None]
    P = Y[:, None, :] * (1 - t) + y[None, None, :] * t  # 401 points along each segment
    flat = P.reshape(-1, 2)
    clear = segment_rect_distance(flat, flat, constricted20.world.rects).min(axis=1).reshape(120, 401)
    spacing = np.linalg.norm(Y - y, axis=1) / 400
    assert np.all(clear[seen].min(axis=1) > sampler.margin)
    assert np.all(clear[~seen].min(axis=1) <= sampler.margin + spacing[~seen])


def _tree(setup, planner):
    return planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()


def test_every_extended_sample_goes_to_the_nearest_node_that_sees_it(constricted20):
    setup = make_setup(constricted20)
    assert not make_planner("tsrrt", setup, {"seed": "2"}).options.task_visibility  # off by default
    planner = make_planner("tsrrt", setup, {"seed": "2", "task_visibility": "true"})
    assert planner.task_visible is not None and planner.options.task_visibility
    visible = planner.task_visible
    chosen = []
    extend = planner._extend

    def record(i, y, ptc):
        if not planner._detouring:
            chosen.append((i, y.copy(), planner.nn.points.view.copy(), planner.domain.view.copy()))
        return extend(i, y, ptc)

    planner._extend = record
    setup.setPlanner(planner)
    setup.solve(check_budget(300))
    assert planner.last_error is None and len(chosen) > 20
    for i, y, Y, domain in chosen:
        seen = visible(Y, y)
        assert seen[i]
        d = np.linalg.norm(Y - y, axis=1)
        held = seen & (d <= domain)
        assert held[i] and d[i] == d[held].min()  # the nearest seeing node whose domain holds the sample
    assert planner.stats["hidden samples"] > 0
    assert_tree_replays(setup, planner)
    again = make_planner("tsrrt", setup, {"seed": "2", "task_visibility": "true"})
    setup.setPlanner(again)
    setup.clear()
    setup.solve(check_budget(300))
    first = (planner.X.view, planner.parent.view)
    assert all(np.array_equal(p, q) for p, q in zip(first, (again.X.view, again.parent.view), strict=True))


def test_without_the_hook_or_switched_off_the_tree_is_the_planner_before(constricted20):
    setup = make_setup(constricted20)
    si = setup.getSpaceInformation()
    trees = []
    for hook, on in ((None, True), (constricted20.extras["task_visible"], False)):
        options = TSRRTOptions(seed=5, task_visibility=on, null_space="clearance", null_gain=1.0)
        planner = TSRRT(
            si,
            constricted20.task_space,
            None,
            options,
            task_sampler=constricted20.extras["task_sampler"],
            clearance=constricted20.extras["clearance"],
            task_visible=hook,
        )
        setup.setPlanner(planner)
        setup.clear()
        setup.solve(check_budget(400))
        assert planner.last_error is None and planner.stats["hidden samples"] == 0
        trees.append(_tree(setup, planner))
    assert all(np.array_equal(p, q) for p, q in zip(*trees, strict=True))


def test_a_malformed_hook_and_option_are_clear_errors(constricted20):
    setup = make_setup(constricted20)
    si = setup.getSpaceInformation()
    options = TSRRTOptions(seed=1, task_visibility=True)
    bad = TSRRT(si, constricted20.task_space, None, options, task_visible=lambda Y, y: [True])
    setup.setPlanner(bad)
    setup.solve(check_budget(50))
    assert "task_visible hook returned" in str(bad.last_error)
    with pytest.raises(OmplTaskspaceError, match="task_visible must be callable"):
        TSRRT(si, constricted20.task_space, None, TSRRTOptions(seed=1), task_visible=3)
    with pytest.raises(InvalidValueError, match="task_visibility"):
        TSRRTOptions(task_visibility="yes")  # type: ignore[arg-type]
    with pytest.raises(InvalidValueError, match="goal_visibility"):
        TSRRTOptions(goal_visibility=1)  # type: ignore[arg-type]
    arm = make_setup(make_problem("arm", {"n_links": "12"}))
    assert make_planner("tsrrt", arm, {"seed": "1"}).task_visible is None


def test_a_disc_hides_the_segments_that_pass_within_its_radius_and_the_margin():
    from ompl_taskspace.core.world import Obstacle, World
    from ompl_taskspace.problems.free_space import FreeHandSampler

    world = World([Obstacle("circle", {"u": 0.5, "w": 0.0, "r": 0.2})])
    sampler = FreeHandSampler([-1, -1], [1, 1], [0, 0], 1.0, world, 0.01)
    # horizontal segments from x = 0 to x = 1 at heights h: through the disc, within the margin, clear
    for h, seen in ((0.0, False), (0.205, False), (0.215, True), (-0.5, True)):
        assert sampler.visible(np.array([[0.0, h]]), np.array([1.0, h])).tolist() == [seen], h
    Y = np.array([[0.0, 0.3], [0.5, 0.3], [0.9, -0.25]])
    assert sampler.visible(Y, np.array([1.0, 0.3])).tolist() == [True, True, True]
    assert sampler.visible(Y, np.array([0.5, -0.3])).tolist() == [False, False, True]  # down through the disc


def test_goal_visibility_filters_the_goal_samples_alone(constricted20):
    setup = make_setup(constricted20)
    params = {"seed": "3", "goal_visibility": "true", "goal_bias": "0.5", "trees": "1"}  # one tree (round 10's 2 off)
    planner = make_planner("tsrrt", setup, params)
    visible = planner.task_visible
    chosen = []
    extend = planner._extend

    def record(i, y, ptc):
        if not planner._detouring:
            chosen.append((planner._goal_sampled, i, y.copy(), planner.nn.points.view.copy()))
        return extend(i, y, ptc)

    planner._extend = record
    setup.setPlanner(planner)
    setup.solve(check_budget(300))
    assert planner.last_error is None
    goal = [(i, y, Y) for g, i, y, Y in chosen if g]
    other = [(i, y, Y) for g, i, y, Y in chosen if not g]
    assert len(goal) > 5 and len(other) > 5
    assert all(visible(Y, y)[i] for i, y, Y in goal)  # every goal sample to a node that sees it
    assert not all(visible(Y, y)[i] for i, y, Y in other)  # the other samples are not filtered
    assert_tree_replays(setup, planner)


def test_goal_visibility_solves_a_corridor_seed_the_planner_without_it_does_not():
    """OMPL's corridor, N = 50, development seed 2 (benchmarks/ts_rrt_sampler_probe.py: solved in 3397 checks with
    goal visibility, unsolved in 8000 without; fold moves and restarts off, the corridor's defaults since rounds 7
    and 8): 3600 checks."""
    setup = make_setup(make_problem("corridor", {"n_links": "50"}))
    solved = {}
    for on in ("true", "false"):
        planner = make_planner(
            "tsrrt", setup, {"seed": "2", "goal_visibility": on, "fold_fraction": "0", "restart_patience": "0"}
        )
        setup.setPlanner(planner)
        setup.clear()
        setup.solve(check_budget(3600))
        assert planner.last_error is None
        solved[on] = setup.haveExactSolutionPath()
        if on == "true":
            assert_tree_replays(setup, planner)
    assert solved == {"true": True, "false": False}
