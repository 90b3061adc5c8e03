"""Task samples where the hand can be, and the clearance objective in the J+ null space (issue 33, round 5).

Properties of the maths, invariants of the planner, with fixed seeds and call budgets:

* the free-hand sampler's points are admissible (in the bounds, within reach, clear of every
  obstacle by the link radius), its clearance is the exact point-to-obstacle distance (as the planar
  checker's segment distance of a degenerate segment), and most of OMPL's corridor is not admissible;
* the clearance potential's gradient is the derivative of the potential (central differences), the
  potential is zero on a chain clear of every obstacle by the influence distance and leaves the hand
  out;
* the controller's ``"clearance"`` objective leaves the task step unchanged to first order and
  descends the potential where the task step alone takes the chain, needs its callback (a clear
  error without it), and is bounded by the largest joint displacement of a command;
* TSRRT draws its uniform task samples from a given sampler (and refuses a malformed sample), is
  unchanged without one, and the planar-manipulator problems give both callbacks by default while
  the ``arm`` problem gives no sampler unless asked;
* on OMPL's constricted problem at N = 50 the two together solve a development seed within a call
  budget in which neither free samples without the clearance objective nor uniform samples with it
  do, and the solved tree re-propagates through OMPL.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_tree_replays, check_budget

from ompl_taskspace.controllers.kinematic import KinematicControllerOptions, KinematicTaskController
from ompl_taskspace.core.collision import segment_rect_distance
from ompl_taskspace.core.exceptions import ControllerError, InvalidValueError, OmplTaskspaceError
from ompl_taskspace.core.world import Obstacle, World
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planner_registry.ts_rrt import PROBLEM_DEFAULTS
from ompl_taskspace.planners import TSRRT, TSRRTOptions
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.free_space import ChainClearance, FreeHandSampler
from ompl_taskspace.problems.planar_manipulator import (
    CONSTRICTED_TSRRT_DEFAULTS,
    CORRIDOR_TSRRT_DEFAULTS,
    TSRRT_DEFAULTS,
    TSRRT_DEFAULTS_KEY,
)
from ompl_taskspace.setup import make_setup


@pytest.fixture(scope="module")
def corridor20():
    return make_problem("corridor", {"n_links": "20"})


def test_free_hand_samples_are_admissible_and_clearance_is_the_exact_distance(corridor20):
    sampler = corridor20.extras["task_sampler"]
    assert isinstance(sampler, FreeHandSampler)
    rng = np.random.default_rng(0)
    Y = np.array([sampler(rng) for _ in range(300)])
    low, high = corridor20.task_space.bounds
    assert np.all(Y >= low) and np.all(Y <= high)
    assert np.all(np.linalg.norm(Y - sampler.base, axis=1) <= sampler.reach)
    rects = corridor20.world.rects
    exact = segment_rect_distance(Y, Y, rects).min(axis=1)  # a point is a degenerate segment
    assert np.all(exact > sampler.margin)
    U = rng.uniform(low, high, size=(2000, 2))
    assert np.allclose(sampler.clearance(U), segment_rect_distance(U, U, rects).min(axis=1), atol=1e-12)
    # most of the reach square of the corridor is boxes and walls: the uniform draw's mistake
    assert sampler.admissible(U).mean() < 0.2 and sampler.samples == 300 and sampler.draws > 300 / 0.2


def test_free_hand_sampler_sees_discs_and_refuses_an_empty_set():
    world = World([Obstacle("circle", {"u": 0.5, "w": 0.0, "r": 0.2})])
    sampler = FreeHandSampler([-1, -1], [1, 1], [0, 0], 1.0, world, 0.01)
    Y = np.array([[0.5, 0.0], [0.5, 0.205], [0.5, 0.22], [0.0, 0.99], [0.8, -0.8], [0.0, -1.1]])
    assert sampler.admissible(Y).tolist() == [False, False, True, True, False, False]
    wall = World([Obstacle("rect", {"u": 0.0, "w": 0.0, "su": 4.0, "sw": 4.0, "yaw": 0.0})])
    with pytest.raises(InvalidValueError, match="task sampler"):
        FreeHandSampler([-1, -1], [1, 1], [0, 0], 1.0, wall, 0.0, max_rounds=3)(np.random.default_rng(0))


def test_clearance_gradient_is_the_potentials_derivative(corridor20):
    chain = corridor20.robot.chain
    potential = ChainClearance(chain, corridor20.world, 0.05)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(5):
        q = rng.normal(0.0, 0.25, chain.n_links)
        U, grad = potential(q)
        if U == 0:
            continue
        eps = 1e-6
        num = np.array(
            [(potential(q + eps * e)[0] - potential(q - eps * e)[0]) / (2 * eps) for e in np.eye(chain.n_links)]
        )
        assert np.allclose(grad, num, rtol=1e-5, atol=1e-9 * max(1.0, np.abs(num).max()))
        checked += 1
    assert checked >= 3
    world = World([Obstacle("circle", {"u": 0.5, "w": 0.9, "r": 0.1})])
    U, grad = ChainClearance(chain, world, 0.05)(np.zeros(chain.n_links))  # the straight chain, 0.8 m away
    assert U == 0.0 and not grad.any()
    # the hand (the task point, which no null-space motion moves) adds nothing: 0.02 m from a disc,
    # the last joint before it 0.07 m away
    world = World([Obstacle("circle", {"u": 1.03, "w": 0.0, "r": 0.01})])
    U, grad = ChainClearance(chain, world, 0.05)(np.zeros(chain.n_links))
    assert U == 0.0 and not grad.any()
    U, _ = ChainClearance(chain, world, 0.08)(np.zeros(chain.n_links))
    assert U == pytest.approx(0.5 * 0.01**2)


def _controller(problem, null_space, gain=1.0):
    ts = problem.task_space
    n = ts.n_q
    return KinematicTaskController(
        ts,
        -np.ones(n),
        np.ones(n),
        0.1,
        min_steps=1,
        max_steps=5,
        joint_low=-np.pi * np.ones(n),
        joint_high=np.pi * np.ones(n),
        options=KinematicControllerOptions(null_space, gain, 0.02),
        clearance=problem.extras["clearance"],
    )


def test_clearance_objective_keeps_the_task_step_and_descends_the_potential(corridor20):
    chain = corridor20.robot.chain
    none, clear = _controller(corridor20, "none"), _controller(corridor20, "clearance")
    potential = corridor20.extras["clearance"]
    rng = np.random.default_rng(5)
    moved = 0
    for _ in range(20):
        q = rng.normal(0.0, 0.15, chain.n_links)
        dy = rng.normal(0.0, 0.02, 2)
        task, both = none.joint_step(q, dy), clear.joint_step(q, dy)
        z = both - task
        J = corridor20.task_space.jacobian(q)
        assert np.allclose(J @ z, 0.0, atol=1e-9)  # the task step is the same to first order
        assert np.all(np.abs(z) <= clear.null_limit * (1 + 1e-12))
        U, grad = potential(q + task)
        if U > 0 and np.any(z):
            assert grad @ z < 0  # downhill where the task step alone takes the chain
            moved += 1
    assert moved >= 5


def test_clearance_objective_needs_its_callback(corridor20):
    ts = corridor20.task_space
    n = ts.n_q
    with pytest.raises(ControllerError, match="clearance callback"):
        KinematicTaskController(
            ts,
            -np.ones(n),
            np.ones(n),
            0.1,
            angle_mask=np.ones(n, bool),
            options=KinematicControllerOptions("clearance"),
        )
    setup = make_setup(make_problem("arm", {"n_links": "5", "obstacles": "box(0.5, 0.5, 0, 0.1, 0.1, 0.1)"}))
    assert "clearance" not in setup.problem.extras  # a 3-D obstacle: no planar potential
    planner = make_planner("tsrrt", setup, {"seed": "1", "null_space": "clearance"})
    setup.setPlanner(planner)
    with pytest.raises(OmplTaskspaceError, match="clearance callback"):
        setup.setup()


def test_problems_give_the_callbacks():
    corridor = make_setup(make_problem("corridor", {"n_links": "12"}))
    planner = make_planner("tsrrt", corridor, {"seed": "1"})
    assert isinstance(planner.task_sampler, FreeHandSampler) and isinstance(planner.clearance, ChainClearance)
    assert (planner.options.null_space, planner.options.null_gain) == ("clearance", 1.0)
    given = make_planner("tsrrt", corridor, {"seed": "1", "null_space": "none", "null_gain": "0.3"})
    assert (given.options.null_space, given.options.null_gain) == ("none", 0.3)  # the parameters given win
    assert PROBLEM_DEFAULTS == TSRRT_DEFAULTS_KEY
    assert corridor.problem.extras[PROBLEM_DEFAULTS] == CORRIDOR_TSRRT_DEFAULTS
    assert CORRIDOR_TSRRT_DEFAULTS == {**TSRRT_DEFAULTS, "fold_fraction": 0.5, "restart_patience": 500}
    assert planner.options.fold_fraction == 0.5 and planner.options.restart_patience == 500
    constricted = make_setup(make_problem("constricted", {"n_links": "12"}))
    assert constricted.problem.extras[PROBLEM_DEFAULTS] == CONSTRICTED_TSRRT_DEFAULTS
    assert CONSTRICTED_TSRRT_DEFAULTS == {**TSRRT_DEFAULTS, "fold_fraction": 0.5, "goal_visibility": True, "trees": 2}
    planner = make_planner("tsrrt", constricted, {"seed": "1"})
    assert planner.options.fold_fraction == 0.5 and planner.options.goal_visibility
    assert planner.options.goal_waypoints == 0 and planner.options.restart_patience == 0
    arm = make_setup(make_problem("arm", {"n_links": "12"}))
    planner = make_planner("tsrrt", arm, {"seed": "1"})
    assert planner.task_sampler is None and planner.options.null_space == "none"
    asked = make_setup(make_problem("arm", {"n_links": "12", "task_sampler": "free"}))
    assert isinstance(make_planner("tsrrt", asked, {"seed": "1"}).task_sampler, FreeHandSampler)
    uniform = make_setup(make_problem("corridor", {"n_links": "12", "task_sampler": "uniform"}))
    assert make_planner("tsrrt", uniform, {"seed": "1", "null_space": "none"}).task_sampler is None


def test_tsrrt_draws_its_task_samples_from_the_sampler_and_refuses_a_malformed_one(corridor20):
    setup = make_setup(corridor20)
    drawn = []

    def sampler(rng):
        y = corridor20.extras["task_sampler"](rng)
        drawn.append(y)
        return y

    si = setup.getSpaceInformation()
    options = TSRRTOptions(seed=4, config_fraction=0.0)
    planner = TSRRT(si, corridor20.task_space, None, options, task_sampler=sampler)
    seen = []
    sample = planner._sample_task

    def record():
        y = sample()
        if not planner._goal_sampled:
            seen.append(y)
        return y

    planner._sample_task = record
    setup.setPlanner(planner)
    setup.solve(check_budget(200))
    assert planner.last_error is None and len(seen) == len(drawn) > 50
    assert all(np.array_equal(a, b) for a, b in zip(seen, drawn, strict=True))
    bad = TSRRT(si, corridor20.task_space, None, options, task_sampler=lambda rng: [0.1, 0.2, 0.3])
    setup.setPlanner(bad)
    setup.clear()
    setup.solve(check_budget(50))
    assert "task sampler returned" in str(bad.last_error)
    with pytest.raises(OmplTaskspaceError, match="task_sampler must be callable"):
        TSRRT(si, corridor20.task_space, None, options, task_sampler=3)


def test_free_samples_and_clearance_solve_a_constricted_seed_that_neither_alone_does():
    """OMPL's constricted problem, N = 50, development seed 6 (benchmarks/ts_rrt_sampler_probe.py): 900 checks."""
    results = {}
    for sampler, null_space in (("free", "clearance"), ("free", "none"), ("uniform", "clearance")):
        setup = make_setup(make_problem("constricted", {"n_links": "50", "task_sampler": sampler}))
        params = {"seed": "6", "null_space": null_space, "fold_fraction": "0", "goal_visibility": "false", "trees": "1"}
        planner = make_planner("tsrrt", setup, params)  # round 5's planner (the constricted defaults since round 8 off)
        setup.setPlanner(planner)
        setup.solve(check_budget(900))
        assert planner.last_error is None
        results[sampler, null_space] = setup.haveExactSolutionPath()
        if results[sampler, null_space]:
            assert_tree_replays(setup, planner)
    assert results == {("free", "clearance"): True, ("free", "none"): False, ("uniform", "clearance"): False}
