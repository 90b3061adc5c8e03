"""TS-RRT with task-space PFL extensions (``tsrrt_pfl``), tested by invariants with fixed seeds:
plans start at the start, re-propagate segment by segment through ``si.propagate``, are valid
and within the torque bounds; the same seed grows the same tree; search nodes, plan margins."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import check_budget, passive_arm_settings

from ompl_taskspace.core.exceptions import InvalidValueError, PlannerError
from ompl_taskspace.planner_registry import make_planner
from ompl_taskspace.planners.ts_rrt_pfl import KinodynamicTSRRT, hip_joint
from ompl_taskspace.problems import make_problem
from ompl_taskspace.setup import make_setup
from ompl_taskspace.spaces.conversions import Buffer

#: a 3-link passive arm at a 10 ms control step (the benchmark's physical settings), with a goal
#: loose enough to be reached in a few extensions: invariants, not performance
PROBLEM = passive_arm_settings(goal_radius=2.4)


def _solve(setup, params: dict, calls: int):
    """Solve with a termination condition that allows ``calls`` checks (deterministic)."""
    planner = make_planner("tsrrt_pfl", setup, params)
    return planner, _run(setup, planner, calls)


def _run(setup, planner, calls: int):
    setup.clear()
    setup.setPlanner(planner)
    planner.setProblemDefinition(setup.getProblemDefinition())
    planner.setup()
    return planner.solve(check_budget(calls))


def _path_arrays(si, path):
    sbuf, cbuf = Buffer(si.getStateSpace()), Buffer(si.getControlSpace())
    step = si.getPropagationStepSize()
    states = np.array([sbuf.read(path.getState(i)).copy() for i in range(path.getStateCount())])
    controls = np.array([cbuf.read(path.getControl(i)).copy() for i in range(path.getControlCount())])
    steps = np.array([round(path.getControlDuration(i) / step) for i in range(path.getControlCount())])
    return states, controls, steps


def _assert_re_propagates(si, states, controls, steps) -> None:
    """Every segment of the plan, propagated through ``si.propagate``, ends at the plan's next state, a valid one."""
    space, cspace = si.getStateSpace(), si.getControlSpace()
    sbuf, cbuf = Buffer(space), Buffer(cspace)
    a, b, u = space.allocState(), space.allocState(), cspace.allocControl()
    for k in range(len(controls)):
        sbuf.write(states[k], a)
        cbuf.write(controls[k], u)
        si.propagate(a, u, int(steps[k]), b)
        assert si.isValid(b)
        np.testing.assert_allclose(sbuf.read(b), states[k + 1], rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def arm3():
    problem = make_problem("passive-arm", {**PROBLEM, "task_space": "com_hip"})
    return problem, make_setup(problem)


def test_plan_satisfies_the_invariants(arm3):
    problem, setup = arm3
    planner, status = _solve(setup, {"seed": 3, "max_extension_steps": 100, "node_every": 4}, 400)
    assert planner.last_error is None, planner.last_error
    pdef = setup.getProblemDefinition()
    assert pdef.hasExactSolution(), str(status)
    si = setup.getSpaceInformation()
    states, controls, steps = _path_arrays(si, pdef.getSolutionPath())
    np.testing.assert_array_equal(states[0], problem.start)
    assert setup.goal.distance(states[-1]) <= problem.goal.radius
    low, high = problem.dynamics.control_low, problem.dynamics.control_high
    assert np.all(controls >= low) and np.all(controls <= high)
    assert np.all(steps == 1)  # the torques are recomputed at every propagation step
    _assert_re_propagates(si, states, controls, steps)
    stats = planner.progress()
    assert stats["graph states"] == planner.tree_size >= len(states)
    assert 1 <= stats["search nodes"] == int(planner.search_node_mask().sum()) < stats["graph states"]
    assert stats["plan states"] == len(states)
    assert 0 < stats["plan rank margin min"] <= stats["plan rank margin median"]
    assert stats["plan hbar margin min"] > 0 and 0 <= stats["plan saturated fraction"] <= 1
    assert planner.last_plan_margins.shape == (len(range(0, len(states), 4)) + ((len(states) - 1) % 4 != 0), 2)
    assert np.all(np.isfinite(planner.tree_task_points()))
    assert planner.parameters()["node_every"] == "4"
    # column types stay the same in every run of a benchmark: floats even before any plan exists
    planner.clear()
    assert all(isinstance(planner.stats[k], float) for k in ("plan rank margin min", "plan saturated fraction"))
    assert isinstance(planner.stats["search nodes"], int)


def test_same_seed_grows_the_same_tree(arm3):
    _, setup = arm3
    trees = []
    for seed in (5, 5, 6):
        planner, _ = _solve(setup, {"seed": seed, "max_extension_steps": 60, "node_every": 4}, 60)
        trees.append((planner.X.view.copy(), planner.parent.view.copy(), planner.U.view.copy()))
    for part in range(3):
        np.testing.assert_array_equal(trees[0][part], trees[1][part])
    assert trees[2][0].shape != trees[0][0].shape or not np.array_equal(trees[2][0], trees[0][0])


def test_nearest_search_node_is_the_nearest_node_of_the_whole_tree(arm3):
    """Queries scan the search nodes alone; the answer is the node (and distance) a scan of every
    node gives, where states between search nodes are infinitely far, including its tie rule."""
    _, setup = arm3
    planner, _ = _solve(setup, {"seed": 4, "max_extension_steps": 60, "node_every": 4}, 80)
    mask = planner.search_node_mask()
    assert 1 < int(mask.sum()) < planner.tree_size  # both kinds of node are there
    Y = planner.tree_task_points()
    rng = np.random.default_rng(0)
    queries = [*rng.uniform(Y[mask].min(axis=0) - 1, Y[mask].max(axis=0) + 1, size=(50, Y.shape[1])), *Y[mask][:5]]
    for y in queries:
        node, dist = planner._nearest(y)
        every = np.where(mask, np.linalg.norm(Y - y, axis=1), np.inf)  # the states between search nodes: unseen
        assert mask[node] and node == int(np.argmin(every)) and dist == pytest.approx(float(every.min()), abs=1e-12)


def test_goal_approach_commands_within_its_distance_and_the_plan_re_propagates(arm3):
    """``approach_distance``: every extension step from a node within that goal distance (and only
    those) is the approach controller's, toward the extension's own target; the plan still
    re-propagates step by step; the same seed grows the same tree, and with the approach off the
    tree of the default planner."""
    problem, _ = arm3
    params = {"seed": 3, "max_extension_steps": 100, "node_every": 4}
    reach = 2.8  # goal radius 2.4, start 3.14 away: the tree passes through the band before the goal

    def solve(extra: dict, calls: int):
        setup = make_setup(problem)  # a new goal too: its sampler's stream starts again
        planner = make_planner("tsrrt_pfl", setup, {**params, **extra})
        log: list[tuple[np.ndarray, np.ndarray, str]] = []
        planner.given = {"controller": planner.controller, "approach": planner.approach}
        for role, given in planner.given.items():
            if given is None:
                continue

            def record(x, target, given=given, role=role):
                log.append((np.array(x, copy=True), np.array(target, copy=True), role))
                return given(x, target)

            setattr(planner, role, record)
        _run(setup, planner, calls)
        assert planner.last_error is None, planner.last_error
        return planner, log, setup

    planner, log, setup = solve({"approach_distance": reach}, 400)
    assert planner.given["approach"].options.lead_time == pytest.approx(0.5 * problem.propagation_step)
    assert planner.given["controller"].options.lead_time == 0.0
    assert planner.parameters()["approach_distance"] == str(reach)
    logged = make_planner("tsrrt_pfl", make_setup(problem), {**params, "approach_distance": reach}).parameters()
    assert float(logged["approach lead_time"]) == pytest.approx(0.5 * problem.propagation_step)
    inside = [setup.goal.distance(x) <= reach for x, _, _ in log]
    roles = [role for _, _, role in log]
    assert roles == ["approach" if i else "controller" for i in inside]
    assert 0 < planner.stats["approach commands"] == roles.count("approach") < len(roles)
    pdef = setup.getProblemDefinition()
    assert pdef.hasExactSolution()
    si = setup.getSpaceInformation()
    states, controls, steps = _path_arrays(si, pdef.getSolutionPath())
    _assert_re_propagates(si, states, controls, steps)
    # the approach keeps the extension's target: the targets are the same sequence of samples
    # as long as the two trees agree (up to the first approach command)
    again, _, _ = solve({"approach_distance": reach}, 400)
    np.testing.assert_array_equal(again.X.view, planner.X.view)
    off, log_off, _ = solve({"approach_distance": 0.0}, 400)
    default, _, _ = solve({}, 400)
    np.testing.assert_array_equal(off.X.view, default.X.view)
    assert off.given["approach"] is None and off.stats["approach commands"] == 0
    first = roles.index("approach")
    for (_, t1, _), (_, t2, _) in zip(log[: first + 1], log_off[: first + 1], strict=True):
        np.testing.assert_array_equal(t1, t2)
    with pytest.raises(Exception, match="approach_distance"):
        KinodynamicTSRRT(si, problem.task_space, planner.given["controller"], approach_distance=-1.0)


def test_polar_com_planning_space_and_the_acrobot():
    problem = make_problem("acrobot", {"task_space": "com", "goal_radius": 2.5, "propagation_step": 0.02})
    setup = make_setup(problem)
    planner, _ = _solve(setup, {"seed": 1, "max_extension_steps": 50}, 200)
    assert planner.last_error is None, planner.last_error
    assert isinstance(planner, KinodynamicTSRRT) and planner.tree_size > 1
    assert planner.controller.pfl.tasks[-1].name == "com_angle" and len(planner.controller.pfl.tasks) == 1


def test_joint_rate_bound_reaches_the_steering_and_the_tree_stays_within_it(arm3):
    """``max_joint_rate`` goes to the steering; with it below the state's rate bound the hip the
    steering drives keeps to it (the swing-up's extensions then rarely end on the rate bound)."""
    _, setup = arm3
    planner, _ = _solve(setup, {"seed": 3, "max_extension_steps": 60, "max_joint_rate": 6.0, "rate_horizon": 0.05}, 80)
    assert planner.last_error is None, planner.last_error
    options = planner.controller.options
    assert (options.max_joint_rate, options.rate_horizon) == (6.0, 0.05)
    assert planner.parameters()["controller max_joint_rate"] == "6.0"
    hip = planner.controller.pfl.tasks[0].space.indices  # the shape task holds every joint but the hip
    n = planner.controller.pfl.n
    free = sorted(set(range(1, n)) - {int(i) for i in hip})
    assert planner.tree_size > 1
    assert np.max(np.abs(planner.X.view[:, n + free[0]])) <= 6.0 + 0.5  # the bound, plus one step's overshoot


def test_problems_without_the_com_task_space_are_refused():
    setup = make_setup(make_problem("passive-arm", {"n_links": 3}))
    with pytest.raises(PlannerError, match="task_space = com"):
        make_planner("tsrrt_pfl", setup, {})
    setup = make_setup(make_problem("arm", {"n_links": 3}))
    with pytest.raises(PlannerError, match="polar centre of mass"):
        make_planner("tsrrt_pfl", setup, {})


def test_hip_joint_is_the_actuated_joint_nearest_the_fraction():
    assert hip_joint(20, np.r_[False, np.ones(19, bool)], 0.5) == 10
    assert hip_joint(2, np.array([False, True]), 0.5) == 1
    assert hip_joint(5, np.r_[False, np.ones(4, bool)], 0.0) == 1


@pytest.mark.parametrize(("hip", "joint"), [(0.4, 4), (0.5, 5), (1.0, 9)])
def test_passive_arm_hip_parameter_picks_the_planning_space_joint(hip, joint):
    """task_space = com_hip: the planning space's second coordinate is the joint at the fraction hip."""
    problem = make_problem("passive-arm", {"n_links": 10, "task_space": "com_hip", "hip": hip})
    x = np.zeros(20)
    x[joint] = 0.3
    y = problem.task_space.project(x)
    assert y[1] == pytest.approx(0.3)
    x[joint] = 0.0
    x[joint - 1 if joint > 1 else joint + 1] = 0.3  # a neighbour moves the COM, not the hip coordinate
    assert problem.task_space.project(x)[1] == pytest.approx(0.0)


def test_com_phase_sampling_bounds_are_problem_parameters():
    """task_com_speed, task_hip_range and task_hip_speed set the phase space's sampling box (z = (theta, q_hip,
    s theta', s q_hip')); the acrobot's default hip range is the elbow's whole turn, the passive arm's the
    straight chain's neighbourhood."""
    acro = make_problem("acrobot", {"task_space": "com_hip"}).task_space
    s = acro.velocity_scale
    np.testing.assert_allclose(acro.high, [np.pi, np.pi, s * 20.0, s * 15.0])
    np.testing.assert_allclose(acro.low, -acro.high)
    arm = make_problem("passive-arm", {"n_links": 5, "task_space": "com_hip"}).task_space
    np.testing.assert_allclose(arm.high, [np.pi, 0.5, s * 8.0, s * 3.0])
    given = {"task_space": "com_hip", "task_com_speed": 4.0, "task_hip_range": 1.0, "task_hip_speed": 2.0}
    custom = make_problem("passive-arm", {"n_links": 5, **given}).task_space
    np.testing.assert_allclose(custom.high, [np.pi, 1.0, s * 4.0, s * 2.0])
    polar = make_problem("acrobot", {"task_space": "com", "task_com_speed": 5.0}).task_space
    assert polar.high[2] == pytest.approx(s * 5.0)  # (theta, w r, s theta', s w r')
    for bad in (-1.0, 4.0):  # an angle's sampling bound lies in (0, pi]
        with pytest.raises(InvalidValueError, match="task_hip_range"):
            make_problem("acrobot", {"task_space": "com_hip", "task_hip_range": bad})


def test_state_rate_bound_keeps_every_tree_state_within_it_and_inf_changes_nothing(arm3):
    """``max_state_rate``: no tree state has a joint rate above it; inf (the default) grows the default's tree."""
    _, setup = arm3
    params = {"seed": 4, "max_extension_steps": 60}
    plain = _solve(setup, params, 120)[0].X.view.copy()  # a copy: the next solve clears the setup's planner
    n = plain.shape[1] // 2
    assert np.max(np.abs(plain[:, n:])) > 3.0  # without the bound the tree goes faster than 3 rad/s
    bounded, _ = _solve(setup, {**params, "max_state_rate": 3.0, "rate_joints": "all"}, 120)
    assert bounded.last_error is None, bounded.last_error
    assert bounded.tree_size > 1
    assert np.max(np.abs(bounded.X.view[:, n:])) <= 3.0
    assert bounded.parameters()["max_state_rate"] == "3.0"
    assert bounded.parameters()["rate_joints"] == "all"
    assert bounded.progress()["rate-bound stops"] > 0
    same, _ = _solve(setup, {**params, "max_state_rate": math.inf}, 120)
    np.testing.assert_array_equal(same.X.view, plain)
    assert same.progress()["rate-bound stops"] == 0


@pytest.mark.parametrize(("which", "bounded"), [("unsteered", [0, 2]), ("held", [2]), (None, [2])])
def test_state_rate_bound_leaves_the_hip_free_by_default(arm3, which, bounded):
    """``rate_joints``: the bound holds on the joints it names (unsteered: every joint but the hip, joint 1
    of the 3-link arm; held, the default: the held joint 2 alone), and the hip, whose rate the COM-angle
    steering sets, passes it."""
    _, setup = arm3
    params = {"seed": 4, "max_extension_steps": 60, "max_state_rate": 3.0}
    planner, _ = _solve(setup, params if which is None else {**params, "rate_joints": which}, 240)
    assert planner.last_error is None, planner.last_error
    assert planner.parameters()["rate_joints"] == " ".join(map(str, bounded))
    rates = np.abs(planner.X.view[:, 3:])
    assert np.max(rates[:, bounded]) <= 3.0
    assert np.max(rates[:, 1]) > 3.0  # the hip is not bounded


def test_state_rate_bound_joints_are_checked():
    problem = make_problem("passive-arm", {**PROBLEM, "task_space": "com_hip"})
    setup = make_setup(problem)
    planner = make_planner("tsrrt_pfl", setup, {"seed": 1})
    with pytest.raises(InvalidValueError, match="rate_joints"):
        KinodynamicTSRRT(setup.getSpaceInformation(), problem.task_space, planner.controller, rate_joints=[-1])
    # refused when built (the state's size is known then), not at setup, where the error would escape
    # ompl.tools.Benchmark and end the whole benchmark
    with pytest.raises(PlannerError, match=r"rate_joints \[3\]: the state has 3 joint rates"):
        KinodynamicTSRRT(setup.getSpaceInformation(), problem.task_space, planner.controller, rate_joints=[3])
    with pytest.raises(PlannerError, match="needs a task-space controller of the dynamics"):
        KinodynamicTSRRT(setup.getSpaceInformation(), problem.task_space, None)  # type: ignore[arg-type]


#: pfl_family_dev_n5.cfg's problem (a development member is added per test)
_FAMILY_N5 = {
    "n_links": 5,
    "damping": 0.005,
    "velocity_limit": 70,
    "integrator": "rk4",
    "integration_step": 0.01,
    "propagation_step": 0.01,
    "min_control_steps": 1,
    "max_control_steps": 10,
    "task_space": "com_hip",
}


def test_a_development_family_member_the_bound_on_every_joint_stopped_now_swings_up():
    """passive-arm-family development member 0 at N = 5, pfl_family_dev_n5.cfg's problem and TSRRT+PFL
    settings, seed 5: with the 12 rad/s bound on every joint it was unsolved after 30000 planner calls
    (solved after 49154); with the hip free (rate_joints = unsteered, the default) it solves within 8000,
    and the plan's hip passes the bound the other joints keep (docs/experiments.md E3)."""
    problem = make_problem("passive-arm-family", {"member": 0, **_FAMILY_N5})
    setup = make_setup(problem)
    # the mechanism of round 2 alone: the bound on every joint but the hip, no goal capture
    params = {
        "seed": 5,
        "max_extension_steps": 150,
        "node_every": 2,
        "max_state_rate": 12.0,
        "rate_joints": "unsteered",
        "capture_time": 0.0,
    }
    planner, status = _solve(setup, params, 8000)
    assert planner.last_error is None, planner.last_error
    assert setup.getProblemDefinition().hasExactSolution(), planner.progress()
    rates = np.abs(planner.X.view[:, 5:])
    assert np.max(rates[:, [0, 1, 3, 4]]) <= 12.0
    assert np.max(rates[:, 2]) > 12.0  # the hip (joint 2 of 5) used the freedom
    states, controls, steps = _path_arrays(setup.getSpaceInformation(), setup.getProblemDefinition().getSolutionPath())
    _assert_re_propagates(setup.getSpaceInformation(), states, controls, steps)
    every, _ = _solve(setup, {**params, "rate_joints": "all"}, 8000)  # the bound on every joint: no plan
    assert not setup.getProblemDefinition().hasExactSolution()
    assert every.progress()["rate-bound stops"] > 0


@pytest.mark.parametrize("n, member", [(3, 0), (5, 1), (10, 2)])
def test_torque_budget_is_the_ratio_of_the_chains_own_holding_torque(n, member):
    """``torque_ratio``: the steering's PFL bounds are the robot's cut to ``ratio tau_hold``, with
    ``tau_hold`` the model's gravity torque of joint 2 with the straight chain horizontal (checked
    against the closed-form sum over the links); a budget above the robot's bound leaves the bound."""
    from ompl_taskspace.robots.passive_arm import holding_torques

    problem = make_problem("passive-arm-family", {"n_links": n, "member": member, "task_space": "com_hip"})
    setup = make_setup(problem)
    hold = float(holding_torques(problem.robot.metadata["links"])[1])
    effort = float(problem.dynamics.control_high[0])
    cut = make_planner("tsrrt_pfl", setup, {"torque_ratio": 0.5}).controller.pfl
    np.testing.assert_allclose(cut.control_high, 0.5 * hold, rtol=1e-12)
    np.testing.assert_allclose(cut.control_low, -0.5 * hold, rtol=1e-12)
    loose = make_planner("tsrrt_pfl", setup, {"torque_ratio": 10.0 * effort / hold}).controller.pfl
    np.testing.assert_allclose(loose.control_high, effort)
    assert make_planner("tsrrt_pfl", setup, {}).controller.pfl.control_high[0] == effort  # inf: the robot's
    with pytest.raises(InvalidValueError, match="torque_ratio"):
        make_planner("tsrrt_pfl", setup, {"torque_ratio": 0.0})


def test_torque_above_the_budget_changes_nothing():
    """With the budget below the drawn torque, a development member at 1.5 times its drawn torque grows
    the same tree, node for node, as at its drawn torque (same seed); without the budget the two differ."""
    trees = {}
    for scale in (1.0, 1.5):
        for ratio in (0.8, math.inf):
            problem = make_problem("passive-arm-family", {**_FAMILY_N5, "member": 1, "torque_scale": scale})
            setup = make_setup(problem)
            params = {"seed": 5, "max_extension_steps": 150, "node_every": 2, "torque_ratio": ratio}
            planner, _ = _solve(setup, params, 800)
            assert planner.last_error is None, planner.last_error
            trees[scale, ratio] = planner.X.view.copy()
    np.testing.assert_array_equal(trees[1.0, 0.8], trees[1.5, 0.8])
    a, b = trees[1.0, math.inf], trees[1.5, math.inf]
    assert a.shape != b.shape or not np.array_equal(a, b)


def test_a_development_member_with_torque_to_spare_swings_up_within_the_budget():
    """passive-arm-family development member 1 at N = 10 (torque 0.92 of its holding torque, the uniform
    10-link arm's settings were chosen at 0.76), pfl_family_dev_n10.cfg's problem and TSRRT+PFL settings,
    seed 5: with the robot's torque bound it was still 2.22 from the goal after 30000 planner calls; with the
    steering's budget at the uniform arm's ratio it solves within 10000, and the plan re-propagates."""
    problem = make_problem(
        "passive-arm-family",
        {
            "member": 1,
            "n_links": 10,
            "damping": 0.005,
            "velocity_limit": 230,
            "integrator": "rk4",
            "integration_step": 0.005,
            "propagation_step": 0.005,
            "min_control_steps": 1,
            "max_control_steps": 20,
            "task_space": "com_hip",
        },
    )
    setup = make_setup(problem)
    params = {"seed": 5, "max_extension_steps": 300, "node_every": 4, "max_state_rate": 12.0, "torque_ratio": 0.76}
    planner, _ = _solve(setup, params, 10000)
    assert planner.last_error is None, planner.last_error
    assert setup.getProblemDefinition().hasExactSolution(), planner.progress()
    states, controls, steps = _path_arrays(setup.getSpaceInformation(), setup.getProblemDefinition().getSolutionPath())
    _assert_re_propagates(setup.getSpaceInformation(), states, controls, steps)
    from ompl_taskspace.robots.passive_arm import holding_torques

    budget = 0.76 * float(holding_torques(problem.robot.metadata["links"])[1])
    assert budget < problem.dynamics.control_high[0]  # the budget binds: the member has torque to spare
    assert np.max(np.abs(controls)) <= budget * (1 + 1e-12)


def test_unsteered_weight_reaches_the_steering_and_changes_the_tree(arm3):
    """``unsteered_weight`` goes to the steering (and into the planner's parameters); off (0) is the default,
    and on it steers the COM angle with the hip in view, so the same seed grows another tree."""
    _, setup = arm3
    trees = {}
    for weight in (0.0, 0.5):
        planner, _ = _solve(setup, {"seed": 5, "max_extension_steps": 60, "unsteered_weight": weight}, 60)
        assert planner.last_error is None, planner.last_error
        assert planner.controller.options.unsteered_weight == weight
        assert planner.parameters()["controller unsteered_weight"] == str(weight)
        trees[weight] = planner.X.view.copy()
    assert trees[0.0].shape != trees[0.5].shape or not np.array_equal(trees[0.0], trees[0.5])
    assert make_planner("tsrrt_pfl", setup, {}).controller.options.unsteered_weight == 0.0
    with pytest.raises(InvalidValueError, match="unsteered_weight"):
        make_planner("tsrrt_pfl", setup, {"unsteered_weight": -1})


def test_a_member_the_bound_on_the_passive_base_held_at_the_bottom_swings_up_with_the_base_free():
    """passive-arm-family development member 3 at N = 10 (drawn 1.10 of its holding torque),
    pfl_family_dev_n10.cfg's problem and TSRRT+PFL settings, seed 5: with the 12 rad/s bound on the held joints
    and the passive base (the default) it stayed 2.578 from the goal after 30000 planner calls; with the bound
    on the held joints alone (rate_joints = held) it solves within 9500, the plan re-propagates and the base
    passes the rate the held joints keep (docs/experiments.md E3, round 4)."""
    problem = make_problem(
        "passive-arm-family",
        {
            "member": 3,
            "n_links": 10,
            "damping": 0.005,
            "velocity_limit": 230,
            "integrator": "rk4",
            "integration_step": 0.005,
            "propagation_step": 0.005,
            "min_control_steps": 1,
            "max_control_steps": 20,
            "task_space": "com_hip",
        },
    )
    setup = make_setup(problem)
    params = {"seed": 5, "max_extension_steps": 300, "node_every": 4, "max_state_rate": 12.0, "capture_time": 0.0}
    planner, _ = _solve(setup, {**params, "rate_joints": "held"}, 9500)
    assert planner.last_error is None, planner.last_error
    assert setup.getProblemDefinition().hasExactSolution(), planner.progress()
    states, controls, steps = _path_arrays(setup.getSpaceInformation(), setup.getProblemDefinition().getSolutionPath())
    _assert_re_propagates(setup.getSpaceInformation(), states, controls, steps)
    held = [int(j) for j in planner.controller.pfl.tasks[0].space.indices]
    rates = np.abs(planner.X.view[:, 10:])
    assert np.max(rates[:, held]) <= 12.0 < np.max(rates[:, 0])  # the passive base used the freedom
    default, _ = _solve(setup, {**params, "rate_joints": "unsteered"}, 9500)  # the base bounded too: no plan
    assert not setup.getProblemDefinition().hasExactSolution()
    assert default.progress()["rate-bound stops"] > 0


def test_energy_bound_stops_an_extension_exactly_at_the_first_state_above_it(arm3):
    """``max_energy``: a propagated state is refused for its energy exactly when Pinocchio's ``T + V`` of it is
    above the bound (counted as ``energy-bound stops``), every tree state stays at or below it, and the tree
    grows as the unbounded one up to the first state above it; ``max_energy = inf`` grows the unbounded tree."""
    problem, setup = arm3
    params = {"seed": 4, "max_extension_steps": 60}
    base = make_planner("tsrrt_pfl", setup, params)
    energy = base.controller.pfl.model.energy
    si = setup.getSpaceInformation()

    def planner(max_energy: float) -> KinodynamicTSRRT:
        return KinodynamicTSRRT(
            si,
            problem.task_space,
            base.controller,
            base.options,
            node_every=base.node_every,
            dynamics=problem.dynamics,
            validity=base.validity,
            energy=energy,
            max_energy=max_energy,
        )

    plain = planner(math.inf)
    _run(setup, plain, 120)
    tree = plain.X.view.copy()
    e = np.array([sum(energy(x)) for x in tree])
    e_start = sum(energy(np.asarray(problem.start, dtype=float)))
    cap = e_start + 0.5 * (e.max() - e_start)  # half the energy the unbounded tree gained
    first = int(np.argmax(e > cap))  # the first node of the unbounded tree above the bound
    assert first > 1
    bounded = planner(cap)
    seen: list[tuple[float, bool]] = []
    inner = bounded._state_ok

    def state_ok(x):
        before = bounded.stats["energy-bound stops"]
        ok = inner(x)
        seen.append((sum(energy(x)), bounded.stats["energy-bound stops"] > before))
        assert not (ok and seen[-1][1])
        return ok

    bounded._state_ok = state_ok
    _run(setup, bounded, 120)
    assert bounded.last_error is None, bounded.last_error
    assert bounded.progress()["energy-bound stops"] > 0
    assert bounded.progress()["energy-bound stops"] == sum(stop for _, stop in seen)
    for value, stop in seen:
        assert stop == (value > cap)
    kept = np.array([sum(energy(x)) for x in bounded.X.view])
    assert np.all(kept <= cap)
    np.testing.assert_array_equal(bounded.X.view[:first], tree[:first])
    assert bounded.parameters()["max_energy"] == str(cap)
    assert plain.progress()["energy-bound stops"] == 0
    same = make_planner("tsrrt_pfl", setup, {**params, "energy_margin": math.inf, "capture_time": 0.0})
    assert same.max_energy == math.inf
    _run(setup, same, 120)
    np.testing.assert_array_equal(same.X.view, tree)
    with pytest.raises(InvalidValueError, match="energy"):
        KinodynamicTSRRT(si, problem.task_space, base.controller, max_energy=1.0)


def test_energy_margin_is_a_fraction_of_the_swing_ups_energy_above_the_upright():
    """``energy_margin``: the bound is the upright's energy plus the margin times the swing-up's energy, which for
    the uniform 1 kg, 1 m arm is its weight times twice the COM's distance from the pivot: 9.81 J."""
    from ompl_taskspace.planners.ts_rrt_pfl import energy_cap

    problem = make_problem("passive-arm", {**PROBLEM, "task_space": "com_hip"})
    setup = make_setup(problem)
    planner = make_planner("tsrrt_pfl", setup, {"seed": 1, "energy_margin": 0.25})
    energy = planner.controller.pfl.model.energy
    upright = np.asarray(problem.goal.center, dtype=float)
    assert sum(energy(upright)) - sum(energy(np.zeros(6))) == pytest.approx(2 * 9.81 * 0.5, rel=1e-12)
    assert planner.max_energy == pytest.approx(sum(energy(upright)) + 0.25 * 9.81, rel=1e-12)
    assert energy_cap(energy, np.zeros(6), upright, 0.0) == pytest.approx(sum(energy(upright)), rel=1e-12)
    assert make_planner("tsrrt_pfl", setup, {"seed": 1}).max_energy == math.inf
    with pytest.raises(InvalidValueError, match="energy_margin"):
        make_planner("tsrrt_pfl", setup, {"energy_margin": -0.1})
    with pytest.raises(InvalidValueError, match="energy_margin"):
        energy_cap(energy, np.zeros(6), upright, -1.0)
