"""Goal waypoints in TSRRT (issue 33, round 8, constricted).

Properties and invariants, with fixed seeds and call budgets:

* the option is validated and off by default (the registry's schema too); off, a goal sample no node sees is
  dropped as before (the goal-visibility tree of the planner before);
* on, every goal sample no node saw is replaced by a waypoint that sees the goal point, and the extension goes
  to the nearest node that sees the waypoint; the tree is valid, re-propagates through OMPL and repeats;
* on OMPL's constricted problem at N = 50 it solves a development seed that goal visibility alone leaves under
  the plate.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planner_registry import make_planner, planner_spec
from ompl_taskspace.planners import TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def constricted20():
    return make_problem("constricted", {"n_links": "20"})


def test_the_option_is_validated_and_off_by_default(constricted20):
    assert TSRRTOptions().goal_waypoints == 0
    for bad in (-1, 1.5, True, "8"):
        with pytest.raises(InvalidValueError, match="goal_waypoints"):
            TSRRTOptions(goal_waypoints=bad)  # type: ignore[arg-type]
    params = {p.name: p for p in planner_spec("tsrrt").params}
    assert params["goal_waypoints"].default == 0
    setup = make_setup(constricted20)
    assert make_planner("tsrrt", setup, {"seed": "1"}).options.goal_waypoints == 0


def _grow(setup, params, budget):
    planner = make_planner("tsrrt", setup, params)
    setup.setPlanner(planner)
    setup.clear()
    setup.solve(check_budget(budget))
    assert planner.last_error is None
    return planner


def test_off_a_hidden_goal_sample_is_dropped_as_before(constricted20):
    setup = make_setup(constricted20)
    base = {"seed": "4", "goal_visibility": "true", "goal_bias": "0.5"}
    trees = []
    for extra in ({}, {"goal_waypoints": "0"}):
        planner = _grow(setup, {**base, **extra}, 300)
        assert planner.stats["goal waypoints"] == 0 and planner.stats["hidden samples"] > 0
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()))
    assert all(np.array_equal(p, q) for p, q in zip(*trees, strict=True))


def test_a_hidden_goal_sample_goes_to_the_nearest_node_that_sees_a_waypoint_that_sees_the_goal(constricted20):
    setup = make_setup(constricted20)
    params = {"seed": "4", "goal_visibility": "true", "goal_bias": "0.5", "goal_waypoints": "16", "fold_fraction": "0"}
    planner = make_planner("tsrrt", setup, params)
    visible = planner.task_visible
    goal = np.asarray(constricted20.goal.center, dtype=float)
    made = []
    waypoint = planner._goal_waypoint

    def record(y_goal, *args):
        Y = planner.nn.points.view.copy()
        out = waypoint(y_goal, *args)
        if out[0] is not y_goal:
            made.append((Y, *out))
        return out

    planner._goal_waypoint = record
    setup.setPlanner(planner)
    setup.solve(check_budget(400))
    assert planner.last_error is None
    assert len(made) == planner.stats["goal waypoints"] > 3
    for Y, c, j, d, j_open, _ in made:
        assert visible(c[None], goal)[0]  # the waypoint sees the goal point
        seen = visible(Y, c)
        dist = np.linalg.norm(Y - c, axis=1)
        assert seen[j] and d == dist[j] == dist[seen].min()  # the nearest node that sees it
        assert j_open < 0 or seen[j_open]
    assert_tree_replays(setup, planner)
    again = _grow(setup, params, 400)
    assert again.stats["goal waypoints"] == planner.stats["goal waypoints"]
    assert np.array_equal(again.X.view, planner.X.view)


def test_goal_waypoints_solve_a_constricted_seed_that_goal_visibility_alone_does_not():
    """OMPL's constricted problem, N = 50, development seed 1 (benchmarks/ts_rrt_sampler_probe.py: solved in 3276
    checks with fold moves, goal visibility and 32 waypoints, constricted_50_goal_waypoints.md; unsolved in 8000
    without the waypoints, the hand under the plate 0.068 m from the goal, constricted_50_fold_goal_visibility.md):
    3400 checks."""
    setup = make_setup(make_problem("constricted", {"n_links": "50"}))
    solved = {}
    for k in ("32", "0"):
        params = {"seed": "1", "fold_fraction": "0.5", "goal_visibility": "true", "goal_waypoints": k, "trees": "1"}
        planner = _grow(setup, params, 3400)
        solved[k] = setup.haveExactSolutionPath()
        if k == "32":
            assert planner.stats["goal waypoints"] > 0
    assert solved == {"32": True, "0": False}
