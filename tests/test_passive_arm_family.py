"""The ``passive-arm-family`` problems: seeded members, disjoint sets, valid starts, feasible torque bounds."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.problems import make_problem
from ompl_taskspace.problems.passive_arm_family import (
    DEVELOPMENT,
    EVALUATION,
    SPREAD,
    TORQUE_RATIO,
    family_arm,
    member_set,
    torque_floor,
)
from ompl_taskspace.robots.chain import rod
from ompl_taskspace.robots.passive_arm import holding_torques
from ompl_taskspace.setup import make_setup, numpy_validity


def test_members_are_deterministic_and_distinct():
    a = family_arm(5, 7)
    assert a == family_arm(5, 7)
    assert family_arm(5, 8).masses != a.masses
    assert family_arm(5, 1007).masses != a.masses
    assert family_arm(6, 7).masses[:5] != a.masses  # N is part of the stream: another arm
    p, q = make_problem("passive-arm-family", {"member": "7"}), make_problem("passive-arm-family", {"member": "7"})
    assert [lk.mass for lk in p.robot.metadata["links"]] == list(a.masses)
    assert p.dynamics.control_high.tolist() == q.dynamics.control_high.tolist() == [a.effort_limit] * 4


@pytest.mark.parametrize("n", [2, 5, 20])
def test_links_stay_within_the_spread_of_the_uniform_chain(n):
    for k in (*DEVELOPMENT[:20], *EVALUATION[:20]):
        arm = family_arm(n, k, total_length=2.0, total_mass=3.0)
        assert np.all(np.abs(np.array(arm.masses) * n / 3.0 - 1) <= SPREAD)
        assert np.all(np.abs(np.array(arm.lengths) * n / 2.0 - 1) <= SPREAD)


def test_development_and_evaluation_sets_are_disjoint():
    assert not set(DEVELOPMENT) & set(EVALUATION)
    assert len(DEVELOPMENT) == len(EVALUATION) == 100
    assert {member_set(k) for k in DEVELOPMENT} == {"development"}
    assert {member_set(k) for k in EVALUATION} == {"evaluation"}


@pytest.mark.parametrize("member", [100, 999, 1100, 5000])
def test_members_outside_both_sets_are_refused_naming_the_ranges(member):
    with pytest.raises(InvalidValueError, match=r"development member 0-99 or an evaluation member 1000-1099"):
        make_problem("passive-arm-family", {"member": str(member)})
    for bad in (member, -member, 3.0, True):
        with pytest.raises(InvalidValueError, match="0-99"):
            family_arm(5, bad)  # type: ignore[arg-type]


@pytest.mark.parametrize(("n", "member"), [(2, 0), (5, 99), (10, 1000), (20, 1099)])
def test_starts_are_valid_and_the_step_is_stable(n, member):
    problem = make_problem("passive-arm-family", {"member": str(member), "n_links": str(n), "task_space": "com_hip"})
    setup = make_setup(problem)
    assert numpy_validity(setup)(problem.start)
    assert problem.params["member"] == member
    x = problem.start.copy()
    x[0] = 0.8  # swung out
    for _ in range(20):  # 1 s of free fall: finite (the default step is stable)
        x = problem.dynamics.propagate(x, np.zeros(n - 1), 0.05)
    assert np.isfinite(x).all()


@pytest.mark.parametrize("n", [2, 5, 10, 20])
def test_every_member_has_the_torque_to_hold_its_outboard_chain_as_the_solved_uniform_arms(n):
    """Feasibility bound: every member's torque is 0.8-1.2 of the torque holding the links beyond joint 2
    horizontal (times the uniform E3 arm's ratio where above 1: N = 2), above the 0.68 at which the uniform
    20-link arm is swung up (3 N m against 4.43 N m)."""
    floor = torque_floor(n)
    for k in (*DEVELOPMENT, *EVALUATION):
        arm = family_arm(n, k)
        links = [rod(length, mass) for mass, length in zip(arm.masses, arm.lengths, strict=True)]
        ratio = arm.effort_limit / holding_torques(links)[1]
        assert TORQUE_RATIO[0] * floor <= ratio <= TORQUE_RATIO[1] * floor
        assert ratio == pytest.approx(arm.torque_ratio)
    uniform = [rod(0.05, 0.05)] * 20
    solved = 3.0 / holding_torques(uniform)[1]
    assert solved == pytest.approx(0.678, abs=1e-3)
    assert solved < TORQUE_RATIO[0]


def test_the_torque_floor_is_the_uniform_e3_arms_ratio_where_above_one():
    """rho_N: the uniform arm's 3 N m per kg m over its holding torque of joint 2, at least 1 (module docstring)."""
    for n in (2, 3, 4, 5, 10, 20):
        uniform = [rod(1.0 / n, 1.0 / n)] * n
        assert torque_floor(n) == pytest.approx(max(1.0, 3.0 / holding_torques(uniform)[1]))
    assert torque_floor(2) == pytest.approx(2.446, abs=1e-3)  # 3 N m / (g 0.5 kg 0.25 m)
    assert torque_floor(5) == torque_floor(20) == 1.0  # from N = 5 on the draw is 0.8-1.2 itself
    assert torque_floor(2, total_length=2.0, total_mass=3.0) == pytest.approx(torque_floor(2))  # scale-free


def test_the_holding_torque_is_pinocchios_gravity_torque_of_a_member():
    problem = make_problem("passive-arm-family", {"member": "1003", "n_links": "6"})
    robot = problem.robot
    q = np.zeros(6)
    q[0] = np.pi / 2
    g = np.abs(np.array(pin.computeGeneralizedGravity(robot.model, robot.new_data(), robot.q_from_x(q))))
    arm = family_arm(6, 1003)
    assert arm.effort_limit / g[1] == pytest.approx(arm.torque_ratio, rel=1e-9)


def test_a_member_replays_with_its_own_links(tmp_path):
    pytest.importorskip("rerun")
    from rrd_contents import read_rrd

    from ompl_taskspace.replay import write_problem_replay

    problem = make_problem("passive-arm-family", {"member": "1001", "n_links": "4"})
    c = read_rrd(write_problem_replay(tmp_path / "member.rrd", problem, None))
    _, strips = c.series("world/robot/links", "LineStrips2D:strips")
    points = np.array(strips[0][0])
    assert len(points) == 5
    # hanging straight down: the tip at the member's own total length below the pivot (w logged as -w)
    np.testing.assert_allclose(points[-1], [0.0, sum(family_arm(4, 1001).lengths)], atol=1e-6)


def test_torque_scale_multiplies_the_drawn_bound():
    arm = family_arm(2, 4)
    problem = make_problem("passive-arm-family", {"member": "4", "n_links": "2", "torque_scale": "2.5"})
    assert problem.dynamics.control_high.tolist() == pytest.approx([2.5 * arm.effort_limit])
    with pytest.raises(InvalidValueError, match="torque_scale"):
        make_problem("passive-arm-family", {"torque_scale": "0"})
