"""Whole-body quadruped control: Jacobians, stance constraint, priorities, ZMP, support polygon, crawl.

Configurations of the floating base are perturbed with ``pinocchio.integrate`` (the base twist
is in the base frame), never by adding to ``q``. A second quadruped, written here by hand with
other link/joint/frame names, another joint order (hip flexion before abduction) and other
dimensions and masses, checks that nothing depends on LittleDog.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ompl_taskspace.controllers.quadruped import (
    QuadrupedController,
    QuadrupedControllerOptions,
    TaskTargets,
)
from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.crawl import (
    CrawlOptions,
    choose_foothold,
    com_goal_height,
    execute_crawl,
    leg_singular_values,
    swing_point,
    write_crawl_rrd,
)
from ompl_taskspace.locomotion.quadruped.zmp import compute_zmp, polygon_margin, support_polygon, zmp_from_wrench
from ompl_taskspace.robots.floating_base import FloatingBaseRobot
from ompl_taskspace.robots.littledog import (
    FOOT_FRAMES,
    FOOT_RADIUS,
    JOINT_GUESS,
    LEG_LENGTH,
    LEGS,
    NOMINAL_BODY_HEIGHT,
    NOMINAL_FOOTHOLDS,
    URDF_PATH,
    littledog_urdf,
    make_littledog,
)

SEED = 20070410
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


# ----------------------------------------------------------------------------- robots
def _spider_urdf() -> str:
    """A quadruped unlike LittleDog: 'trunk', legs lf/rf/lh/rh, flexion joint before abduction,
    0.16 m thigh, 0.18 m shank, feet as frames 'toe_*' one fixed joint below a 'foot' link."""

    def inertial(m: float, z: float = 0.0, i: float = 1e-4) -> str:
        return (
            f'<inertial><origin xyz="0 0 {z}"/><mass value="{m}"/>'
            f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>'
        )

    parts = [
        '<robot name="spider"><link name="trunk">',
        inertial(5.0, 0.01, 0.05),
        '<collision><geometry><box size="0.4 0.2 0.08"/></geometry></collision></link>',
    ]
    for name, sx, sy in (("lf", 1, 1), ("rf", 1, -1), ("lh", -1, 1), ("rh", -1, -1)):
        parts += [
            f'<link name="{name}_flex_link">{inertial(0.3, 0.0, 2e-4)}</link>',
            f'<link name="{name}_thigh">{inertial(0.6, -0.08, 1e-3)}'
            '<collision><origin xyz="0 0 -0.08"/><geometry><cylinder radius="0.02" length="0.16"/></geometry>'
            "</collision></link>",
            f'<link name="{name}_shank">{inertial(0.2, -0.09, 5e-4)}</link>',
            f'<link name="{name}_foot">{inertial(0.05, 0.0, 1e-5)}</link>',
            f'<link name="toe_{name}"/>',
            f'<joint name="{name}_hfe" type="revolute"><parent link="trunk"/><child link="{name}_flex_link"/>'
            f'<origin xyz="{0.18 * sx} {0.1 * sy} 0"/><axis xyz="0 1 0"/>'
            '<limit lower="-2" upper="2" effort="20" velocity="10"/></joint>',
            f'<joint name="{name}_haa" type="revolute"><parent link="{name}_flex_link"/><child link="{name}_thigh"/>'
            '<origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="20" velocity="10"/></joint>',
            f'<joint name="{name}_kfe" type="revolute"><parent link="{name}_thigh"/><child link="{name}_shank"/>'
            f'<origin xyz="0 0 -0.16"/><axis xyz="0 1 0"/><limit lower="-2.6" upper="2.6" effort="20" velocity="10"/>'
            "</joint>",
            f'<joint name="{name}_ankle" type="fixed"><parent link="{name}_shank"/><child link="{name}_foot"/>'
            '<origin xyz="0 0 -0.17"/></joint>',
            f'<joint name="{name}_toe_joint" type="fixed"><parent link="{name}_foot"/><child link="toe_{name}"/>'
            '<origin xyz="0 0 -0.01"/></joint>',
        ]
    parts.append("</robot>")
    return "".join(parts)


SPIDER_FEET = ("toe_lf", "toe_rf", "toe_lh", "toe_rh")


def _littledog_setup(strategy: str = "single_leg") -> tuple[FloatingBaseRobot, QuadrupedController, np.ndarray]:
    robot = make_littledog()
    guess = {f"{leg}_foot": JOINT_GUESS[leg] for leg in LEGS}
    ctl = QuadrupedController(robot, FOOT_FRAMES, QuadrupedControllerOptions(strategy=strategy), joint_guess=guess)
    q0 = ctl.standing_configuration(np.array([0.0, 0.0, NOMINAL_BODY_HEIGHT]), np.eye(3), NOMINAL_FOOTHOLDS)
    ctl.center = q0.copy()
    return robot, ctl, q0


def _spider_setup(strategy: str = "single_leg") -> tuple[FloatingBaseRobot, QuadrupedController, np.ndarray]:
    robot = FloatingBaseRobot("spider", _spider_urdf())
    guess = {foot: (0.5, 0.0, -1.0) if "f" in foot[-1] else (-0.5, 0.0, 1.0) for foot in SPIDER_FEET}
    ctl = QuadrupedController(robot, SPIDER_FEET, QuadrupedControllerOptions(strategy=strategy), joint_guess=guess)
    feet = np.array([[0.18 * sx, 0.1 * sy, 0.0] for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))])
    q0 = ctl.standing_configuration(np.array([0.0, 0.0, 0.28]), np.eye(3), feet)
    ctl.center = q0.copy()
    return robot, ctl, q0


SETUPS = {"littledog": _littledog_setup, "spider": _spider_setup}


def _perturbed(model, q0: np.ndarray, rng: np.random.Generator, scale: float = 0.1) -> np.ndarray:
    return pin.integrate(model, q0, scale * rng.standard_normal(model.nv))


# ----------------------------------------------------------------------------- robot model
def test_shipped_urdf_is_the_generated_one():
    assert URDF_PATH.read_text() == littledog_urdf()


def test_littledog_model():
    robot = make_littledog()
    model = robot.model
    assert model.joints[1].shortname() == "JointModelFreeFlyer"
    assert (model.nq, model.nv) == (19, 18)
    assert len(robot.joint_names) == 12
    assert robot.mass == pytest.approx(1.8 + 4 * (0.0623 + 0.1279 + 0.0464))
    assert LEG_LENGTH == pytest.approx(0.19, abs=0.005)
    for foot in FOOT_FRAMES:
        robot.frame_id(foot)
    kinds = {type(g.geometry).__name__ for g in robot.collision_model.geometryObjects}
    assert kinds == {"Box", "Cylinder", "Sphere"}
    assert len(robot.collision_model.geometryObjects) == 1 + 4 * 7


def test_standing_configuration_puts_feet_on_footholds():
    _, ctl, q0 = _littledog_setup()
    np.testing.assert_allclose(ctl.foot_positions(q0), NOMINAL_FOOTHOLDS, atol=1e-8)
    np.testing.assert_allclose(ctl.base_rotation(q0), np.eye(3), atol=1e-12)


def test_unknown_foot_frame_lists_frames():
    robot = make_littledog()
    with pytest.raises(UnknownNameError) as err:
        QuadrupedController(robot, ("front_left_foot", "front_right_foot", "back_left_foot", "hind_right_toe"))
    assert "hind_right_toe" in str(err.value)
    assert "back_right_foot" in str(err.value)  # the valid frames are listed
    with pytest.raises(InvalidValueError):
        QuadrupedController(robot, FOOT_FRAMES[:3])
    with pytest.raises(UnknownNameError):
        QuadrupedControllerOptions(strategy="magic")


def test_second_quadruped_legs_found():
    _, ctl, q0 = _spider_setup()
    model = ctl.model
    for leg in ctl.legs:
        names = [model.names[j] for j in leg.joints]
        prefix = leg.foot.split("_")[1]
        assert names == [f"{prefix}_hfe", f"{prefix}_haa", f"{prefix}_kfe"]
    feet = ctl.foot_positions(q0)
    np.testing.assert_allclose(feet[:, 2], 0.0, atol=1e-8)


# ----------------------------------------------------------------------------- Jacobians
@pytest.mark.parametrize("name", sorted(SETUPS))
def test_jacobians_match_finite_differences(name: str):
    robot, ctl, q0 = SETUPS[name]()
    model = ctl.model
    rng = np.random.default_rng(SEED)
    ctl.set_contacts(q0, [ctl.foot_frames[i] for i in (0, 1, 2)])
    h = 1e-6
    for _ in range(2):
        q = _perturbed(model, q0, rng)
        J = ctl.jacobians(q)
        assert J.swing is not None
        fd_feet = np.zeros((12, model.nv))
        fd_com = np.zeros((3, model.nv))
        for i in range(model.nv):
            e = np.zeros(model.nv)
            e[i] = h
            qp, qm = pin.integrate(model, q, e), pin.integrate(model, q, -e)
            fd_feet[:, i] = (ctl.foot_positions(qp) - ctl.foot_positions(qm)).reshape(-1) / (2 * h)
            fd_com[:, i] = (ctl.com(qp) - ctl.com(qm)) / (2 * h)
        np.testing.assert_allclose(J.stance, fd_feet[:9], atol=1e-7)
        np.testing.assert_allclose(J.swing, fd_feet[9:], atol=1e-7)
        np.testing.assert_allclose(J.com, fd_com, atol=1e-7)


def test_drift_terms_match_finite_differences():
    """``J_dot v`` = second derivative of the feet/COM along ``q(t) = integrate(q, t v)`` (constant v)."""
    _, ctl, q0 = _littledog_setup()
    model = ctl.model
    rng = np.random.default_rng(SEED + 1)
    q = _perturbed(model, q0, rng)
    v = rng.standard_normal(model.nv)
    feet_drift, com_drift = ctl.drift(q, v)
    h = 1e-4
    qp, qm = pin.integrate(model, q, h * v), pin.integrate(model, q, -h * v)
    fd_feet = (ctl.foot_positions(qp) - 2 * ctl.foot_positions(q) + ctl.foot_positions(qm)) / h**2
    fd_com = (ctl.com(qp) - 2 * ctl.com(q) + ctl.com(qm)) / h**2
    np.testing.assert_allclose(feet_drift, fd_feet, atol=1e-4)
    np.testing.assert_allclose(com_drift, fd_com, atol=1e-4)


# ----------------------------------------------------------------------------- resolution
def _targets(ctl: QuadrupedController, q: np.ndarray, rng: np.random.Generator) -> TaskTargets:
    swing = ctl.foot_positions(q)[ctl.swing] if ctl.swing is not None else None
    return TaskTargets(
        com=ctl.com(q) + 0.01 * rng.standard_normal(3),
        com_velocity=0.05 * rng.standard_normal(3),
        swing=None if swing is None else swing + 0.01 * rng.standard_normal(3),
        swing_velocity=0.1 * rng.standard_normal(3),
    )


@pytest.mark.parametrize("name", sorted(SETUPS))
@pytest.mark.parametrize("n_stance", [3, 4])
def test_stance_feet_do_not_move(name: str, n_stance: int):
    robot, ctl, q0 = SETUPS[name]()
    model = ctl.model
    rng = np.random.default_rng(SEED + n_stance)
    q = _perturbed(model, q0, rng, 0.02)
    ctl.set_contacts(q, list(ctl.foot_frames[:n_stance]))
    targets = _targets(ctl, q, rng)
    st = list(ctl.stance)
    for strategy in ("pinv", "centering", "single_leg"):
        ctl.options = QuadrupedControllerOptions(strategy=strategy)
        v = ctl.resolve_velocity(q, targets).command
        J = ctl.jacobians(q)
        assert np.abs(J.stance @ v).max() < 1e-10
        # first order: the feet move O(h^2) along the resolved motion
        feet0 = ctl.foot_positions(q)[st]
        moves = [np.abs(ctl.foot_positions(pin.integrate(model, q, h * v))[st] - feet0).max() for h in (1e-2, 5e-3)]
        assert moves[0] < 1e-2 * 1e-2 * np.linalg.norm(v)  # far below the first-order size h |v|
        assert moves[1] < 0.3 * moves[0]  # and shrinking like h^2
        # acceleration level: the feet's accelerations J a + J_dot v vanish
        vv = ctl.resolve_velocity(q, targets).command
        a = ctl.resolve_acceleration(q, vv, targets).command
        feet_drift, _ = ctl.drift(q, vv)
        J = ctl.jacobians(q)
        assert np.abs(J.stance @ a + feet_drift[st].reshape(-1)).max() < 1e-8


@pytest.mark.parametrize("name", sorted(SETUPS))
def test_tasks_met_in_priority_order(name: str):
    """Feasible tasks are met exactly; the strategies differ only in the null space of all tasks."""
    robot, ctl, q0 = SETUPS[name]()
    rng = np.random.default_rng(SEED + 7)
    q = _perturbed(ctl.model, q0, rng, 0.02)
    ctl.set_contacts(q, list(ctl.foot_frames[1:]))
    targets = _targets(ctl, q, rng)
    commands = {}
    for strategy in ("pinv", "centering", "single_leg"):
        ctl.options = QuadrupedControllerOptions(strategy=strategy)
        res = ctl.resolve_velocity(q, targets)
        assert max(res.residuals) < 1e-9
        assert res.ranks == (9, 3, 3)
        commands[strategy] = res.command
    J = ctl.jacobians(q)
    assert J.swing is not None
    A = np.vstack([J.stance, J.com, J.swing])
    for strategy in ("centering", "single_leg"):
        assert np.abs(A @ (commands[strategy] - commands["pinv"])).max() < 1e-9
        assert np.linalg.norm(commands[strategy] - commands["pinv"]) > 1e-6  # the reference did act


def test_single_leg_strategy_rotates_the_body_less():
    """A quick swing with three feet held: the thesis's strategy keeps the body from rotating."""
    robot, _, q0 = _littledog_setup()
    rotations = {}
    for strategy in ("centering", "single_leg"):
        _, ctl, _ = _littledog_setup(strategy)
        q, v = q0.copy(), np.zeros(ctl.nv)
        ctl.set_contacts(q, list(FOOT_FRAMES[:3]))
        c0, p0 = ctl.com(q), ctl.foot_positions(q)[3]
        T, dt, worst = 0.3, 0.004, 0.0
        for k in range(int(T / dt) + 10):
            p, dp, ddp = swing_point(k * dt, T, p0, p0 + np.array([0.05, 0.0, 0.0]), p0[2] + 0.03)
            res = ctl.resolve_acceleration(
                q, v, TaskTargets(com=c0, swing=p, swing_velocity=dp, swing_acceleration=ddp)
            )
            v = v + res.command * dt
            q = pin.integrate(ctl.model, q, v * dt)
            worst = max(worst, float(np.linalg.norm(pin.log3(ctl.base_rotation(q)))))
        rotations[strategy] = worst
    assert rotations["single_leg"] < 0.25 * rotations["centering"]


# ----------------------------------------------------------------------------- ZMP
@pytest.mark.parametrize("name", sorted(SETUPS))
def test_zmp_of_static_robot_is_com_projection(name: str):
    robot, ctl, q0 = SETUPS[name]()
    model = ctl.model
    q = _perturbed(model, q0, np.random.default_rng(SEED), 0.05)
    z = compute_zmp(model, model.createData(), q, np.zeros(model.nv), np.zeros(model.nv), ground_height=-0.3)
    np.testing.assert_allclose(z.point, ctl.com(q)[:2], atol=1e-12)
    np.testing.assert_allclose(z.force, [0.0, 0.0, robot.mass * 9.81], rtol=1e-12)


def test_zmp_matches_the_inverse_dynamics_wrench():
    """General form: the base wrench of RNEA (the ground wrench needed for the motion) gives the same ZMP."""
    robot, ctl, q0 = _littledog_setup()
    model, data = ctl.model, ctl.model.createData()
    rng = np.random.default_rng(SEED + 5)
    q = _perturbed(model, q0, rng, 0.05)
    v, a = 0.5 * rng.standard_normal(model.nv), 0.5 * rng.standard_normal(model.nv)
    z = compute_zmp(model, data, q, v, a, ground_height=0.01)
    tau = pin.rnea(model, model.createData(), q, v, a)
    R, p_b = ctl.base_rotation(q), q[:3]
    f = R @ tau[:3]
    n_b = R @ tau[3:6]
    c = ctl.com(q)
    n_c = n_b + np.cross(p_b - c, f)  # moment about the COM
    np.testing.assert_allclose(f, z.force, atol=1e-9)
    np.testing.assert_allclose(n_c, z.moment, atol=1e-9)
    np.testing.assert_allclose(zmp_from_wrench(c, f, n_c, 0.01), z.point, atol=1e-12)
    # on the ZMP the horizontal moment of the wrench vanishes
    p = np.r_[z.point, 0.01]
    n_p = n_c + np.cross(c - p, f)
    np.testing.assert_allclose(n_p[:2], 0.0, atol=1e-9)


def test_zmp_undefined_when_falling():
    point = zmp_from_wrench(np.array([0.0, 0.0, 0.2]), np.array([1.0, 0.0, -1.0]), np.zeros(3))
    assert np.all(np.isnan(point))
    assert polygon_margin(support_polygon([[0, 0], [1, 0], [0, 1]]), point) == -np.inf


# ----------------------------------------------------------------------------- support polygon
def test_support_polygon_and_margin():
    square = support_polygon([[0, 0, 0.1], [1, 0, 0.0], [1, 1, 0.2], [0, 1, 0.0], [0.5, 0.5, 0.0]])
    assert len(square) == 4  # the interior point is dropped
    area = 0.5 * np.sum(square[:, 0] * np.roll(square[:, 1], -1) - np.roll(square[:, 0], -1) * square[:, 1])
    assert area == pytest.approx(1.0)  # counter-clockwise
    assert polygon_margin(square, [0.5, 0.5]) == pytest.approx(0.5)
    assert polygon_margin(square, [0.5, 0.1]) == pytest.approx(0.1)
    assert polygon_margin(square, [1.0, 0.3]) == pytest.approx(0.0)
    assert polygon_margin(square, [2.0, 0.5]) == pytest.approx(-1.0)
    assert polygon_margin(square, [2.0, 2.0]) == pytest.approx(-np.sqrt(2))
    tri = support_polygon([[0, 0], [4, 0], [0, 3]])
    assert polygon_margin(tri, [1, 1]) == pytest.approx(1.0)  # the incentre of the 3-4-5 triangle
    assert polygon_margin(tri, [2, 2]) == pytest.approx(-(2 * 3 + 2 * 4 - 12) / 5)  # beyond the hypotenuse
    segment = support_polygon([[0, 0], [1, 0], [2, 0]])
    assert len(segment) == 2
    assert polygon_margin(segment, [0.5, 0.2]) == pytest.approx(-0.2)
    assert polygon_margin(support_polygon([[1, 1]]), [1, 2]) == pytest.approx(-1.0)
    with pytest.raises(InvalidValueError):
        support_polygon(np.zeros((0, 2)))


# ----------------------------------------------------------------------------- terrain and crawl
def test_block_terrain_heights_and_coal():
    import coal

    terrain = BlockTerrain(np.array([[0.0, 0.05], [0.02, 0.0]]), block_size=0.1, origin=(0.0, 0.0))
    assert terrain.height(0.15, 0.05) == pytest.approx(0.05)  # column 1, row 0
    assert terrain.height(0.05, 0.15) == pytest.approx(0.02)  # column 0, row 1
    assert terrain.height(-1.0, 0.0) == 0.0
    hf, T = terrain.coal_object()

    def touches(p: tuple[float, float, float]) -> bool:
        Ts = coal.Transform3s()
        Ts.setTranslation(np.array(p))
        return bool(coal.collide(coal.Sphere(0.01), Ts, hf, T, coal.CollisionRequest(), coal.CollisionResult()))

    assert touches((0.15, 0.05, 0.055)) and not touches((0.15, 0.05, 0.065))
    assert touches((0.05, 0.15, 0.025)) and not touches((0.05, 0.15, 0.035))
    assert not touches((0.05, 0.05, 0.015))
    rough = BlockTerrain.random(np.random.default_rng(SEED), max_height=0.075, flat_until=0.1)
    assert rough.heights.max() == pytest.approx(0.075)
    assert rough.height(0.0, 0.0) == 0.0


def test_crawl_on_flat_ground_is_statically_stable(tmp_path):
    robot, ctl, _ = _littledog_setup()
    q0 = ctl.standing_configuration(np.array([0.0, 0.0, 0.12]), np.eye(3), NOMINAL_FOOTHOLDS)
    terrain = BlockTerrain.flat()
    options = CrawlOptions(cycles=1, shift_time=0.4, swing_time=0.4, dt=0.008, collision_every=4)
    guess = {f"{leg}_foot": JOINT_GUESS[leg] for leg in LEGS}
    result = execute_crawl(robot, FOOT_FRAMES, terrain, q0, options, foot_radius=FOOT_RADIUS, joint_guess=guess)
    assert result.margin.min() > 0.01
    assert result.collisions == 0 and result.checks > 0
    assert result.max_tracking_error < 0.005
    assert len(result.footholds) == 8
    advance = result.footholds[4:, 0] - result.footholds[:4, 0][list(options.order)]
    np.testing.assert_allclose(advance, options.stride, atol=options.search_radius)
    assert result.com[-1, 0] > result.com[0, 0]
    out = write_crawl_rrd(tmp_path / "crawl.rrd", robot, terrain, result, every=20)
    assert out.stat().st_size > 1000


def test_com_goal_height_keeps_the_swing_legs_old_foothold_in_reach():
    # three feet on a 60 mm step, the swinging foot still on the ground below, stepping up onto it:
    # during the COM shift it still stands on the ground, so the COM may rise at most
    # max_com_height above the ground, not above the step
    options = CrawlOptions()
    standing = NOMINAL_FOOTHOLDS.copy()
    standing[[0, 1, 3], 2] += 0.06
    future = standing.copy()
    future[2, 2] += 0.06
    z = com_goal_height(standing, future, 0.11, options, FOOT_RADIUS)
    assert z == pytest.approx(options.max_com_height)
    # nothing below the future footholds: the nominal height above them
    z_up = com_goal_height(future, future, 0.11, options, FOOT_RADIUS)
    assert z_up == pytest.approx(0.06 + 0.11)


def test_crawl_keeps_every_stance_leg_away_from_full_stretch():
    # a 55 mm plateau with low ground in the back-left quarter: the back-left foot starts low and
    # steps up after the other three; the COM shift before that step must not raise the body out
    # of the reach of the back-left leg still standing below (a stretched leg flips its IK branch
    # and the motion diverges)
    robot, ctl, _ = _littledog_setup()
    heights = np.full((10, 20), 0.055)
    heights[5:, :6] = 0.0
    terrain = BlockTerrain(heights, block_size=0.05, origin=(-0.32, -0.25))
    feet = NOMINAL_FOOTHOLDS.copy()
    feet[:, 2] = [terrain.height(x, y) + FOOT_RADIUS for x, y in feet[:, :2]]
    assert feet[2, 2] == pytest.approx(FOOT_RADIUS) and np.all(feet[[0, 1, 3], 2] > 0.06)
    q0 = ctl.standing_configuration(np.array([0.0, 0.0, 0.16]), np.eye(3), feet)
    options = CrawlOptions(cycles=1, shift_time=0.4, swing_time=0.4, dt=0.008, collision_every=4)
    guess = {f"{leg}_foot": JOINT_GUESS[leg] for leg in LEGS}
    result = execute_crawl(robot, FOOT_FRAMES, terrain, q0, options, foot_radius=FOOT_RADIUS, joint_guess=guess)
    assert result.footholds[6, 2] > 0.06  # the back-left foot stepped up
    stance_sv = [leg_singular_values(ctl, q)[list(st)].min() for q, st in zip(result.q, result.stance, strict=True)]
    assert min(stance_sv) > 0.5 * options.min_leg_singular_value
    assert result.margin.min() > 0.01
    assert result.collisions == 0


def test_choose_foothold_falls_back_to_the_next_weaker_test():
    terrain = BlockTerrain.flat()
    options = CrawlOptions()
    nominal = np.array([0.1, 0.05])
    best, _ = choose_foothold(terrain, nominal, 0.0, options, FOOT_RADIUS)
    np.testing.assert_allclose(best, [0.1, 0.05, FOOT_RADIUS])
    # nothing passes the strict test, so the cheapest candidate passing the weaker one
    ahead = choose_foothold(terrain, nominal, 0.0, options, FOOT_RADIUS, [lambda p: False, lambda p: p[0] > 0.12])[0]
    step = 2 * options.search_radius / (options.search_grid - 1)
    np.testing.assert_allclose(ahead, [0.1 + 2 * step, 0.05, FOOT_RADIUS])  # the nearest one beyond x = 0.12
    # a single test still works as before; the cheapest candidate if nothing passes
    np.testing.assert_allclose(choose_foothold(terrain, nominal, 0.0, options, FOOT_RADIUS, lambda p: False)[0], best)
