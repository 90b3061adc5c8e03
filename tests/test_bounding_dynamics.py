"""The planar bounding dog's hybrid dynamics: energy in flight, stance constraints, impacts, contact checks.

Properties tested (issue 8): the hybrid dynamics conserve energy in flight (semi-implicit Euler:
a bounded, first-order error) and satisfy the contact constraint in stance; the impact map leaves
the touching foot at rest; a primitive re-propagates to its stored end state (directly and
through OMPL's propagator); pulling on the ground and slipping outside the friction cone are
detected. Also: the leg IK, the task-space controller's output tracking, and the robot's
parameters against the 3D LittleDog's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
from ompl_taskspace.locomotion.bounding.contact_dynamics import IMPULSE_SLACK, RELEASE_FORCE, Contact, ContactDynamics
from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
from ompl_taskspace.locomotion.bounding.task_space_control import GRAVITY, launch_force_bounds
from ompl_taskspace.locomotion.bounding.terrain import flat
from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker, foot_sphere_filter
from ompl_taskspace.problems.bounding import standing_state
from ompl_taskspace.robots.bounding_dog import (
    BODY_MASS,
    FOOT_RADIUS,
    LEG_LENGTH,
    LEGS,
    THIGH,
    TOTAL_MASS,
    LegIK,
    make_bounding_dog,
)

#: a launch that ends (from the standing start) in a valid bound
GOOD_LAUNCH = np.array([0.9, 0.6, 0.1])


@pytest.fixture(scope="module")
def robot():
    return make_bounding_dog()


@pytest.fixture(scope="module")
def terrain():
    return flat()


@pytest.fixture(scope="module")
def contact(robot, terrain):
    return ContactDynamics(robot, terrain, friction=1.0)


@pytest.fixture(scope="module")
def dynamics(robot, terrain):
    checker = TerrainChecker(robot, terrain, foot_sphere_filter(FOOT_RADIUS))
    return BoundingDynamics(robot, terrain, checker, friction=1.0)


@pytest.fixture(scope="module")
def standing(robot, dynamics):
    return standing_state(robot, dynamics)


def _flight_state(standing: np.ndarray) -> np.ndarray:
    x = standing.copy()
    x[1] += 0.5
    x[7:] = [0.5, 0.8, 1.0, 2.0, -3.0, -1.5, 2.5]
    return x


# ---------------------------------------------------------------------------- flight
def test_energy_is_conserved_in_flight_up_to_a_bounded_first_order_error(contact, standing):
    x = _flight_state(standing)
    errors = []
    for h in (2e-3, 1e-3):
        q, v = x[:7].copy(), x[7:].copy()
        e0 = contact.energy(q, v)
        err = 0.0
        for _ in range(round(0.3 / h)):
            q, v, fw = contact.step(q, v, np.zeros(4), (), h)
            assert fw.contacts == ()
            err = max(err, abs(contact.energy(q, v) - e0))
        errors.append(err)
    assert errors[0] < 0.01 * e0  # 0.4 % at 2 ms
    assert 1.6 < errors[0] / errors[1] < 2.4  # first order: halving the step halves the error
    # bounded, not drifting (symplectic): without gravity the legs flail for 3 s with the same error
    robot = make_bounding_dog()
    robot.model.gravity.linear = np.zeros(3)
    free = ContactDynamics(robot, flat())
    q, v = x[:7].copy(), x[7:].copy()
    e0 = free.energy(q, v)
    early = late = 0.0
    for k in range(1500):
        q, v, _ = free.step(q, v, np.zeros(4), (), 2e-3)
        err = abs(free.energy(q, v) - e0)
        if k < 150:
            early = max(early, err)
        elif k > 1350:
            late = max(late, err)
    assert early < 0.01 * e0 and late < 2.0 * early + 1e-3 * e0


def test_flight_conserves_horizontal_momentum(robot, terrain, standing):
    """No contact: the total horizontal momentum is constant (to the integrator's O(h) error)."""
    import pinocchio as pin

    cd = ContactDynamics(robot, terrain)
    x = _flight_state(standing)
    q, v = x[:7].copy(), x[7:].copy()
    data = robot.model.createData()

    def px(q, v):
        pin.computeCentroidalMomentum(robot.model, data, q, v)
        return float(data.hg.linear[0])

    p0 = px(q, v)
    for _ in range(100):
        q, v, _ = cd.step(q, v, np.zeros(4), (), 1e-3)
    assert abs(px(q, v) - p0) < 1e-4 * abs(p0)


# ---------------------------------------------------------------------------- stance
def test_contact_constraint_holds_in_stance(dynamics, contact, standing):
    res = dynamics.simulate(standing, GOOD_LAUNCH, record=True)
    assert res.ok, res.status
    start = contact.contacts_of(standing[:7], standing[7:])
    anchors = {c.leg: np.array(c.anchor) for c in start}
    checked = 0
    for x, mode in zip(res.states, res.modes, strict=True):
        if mode != "double stance" or res.events and res.times[checked] > res.events[0][0]:
            break
        feet = contact.feet(x[:7], x[7:])
        for leg in LEGS:
            assert np.linalg.norm(feet[leg][0] - anchors[leg]) < 1e-6  # projected onto the anchors
            assert np.linalg.norm(feet[leg][1]) < 1e-8  # projected onto the constraint every step
        checked += 1
    assert checked > 10  # the launch's double stance lasts several steps
    # the end state: both feet on the ground and at rest (the next primitive's stance)
    end = contact.contacts_of(res.x[:7], res.x[7:])
    assert sorted(c.leg for c in end) == ["back", "front"]


def test_task_space_controller_tracks_its_outputs_in_single_stance(dynamics, contact, standing):
    """Unsaturated torques realise the commanded leg-length and swing-joint accelerations exactly."""
    q, v = standing[:7].copy(), np.zeros(7)
    feet = contact.feet(q, v)
    back = Contact("back", tuple(feet["back"][0]), (0.0, 1.0))
    targets = {"front": (q[5] + 0.05, q[6] - 0.05)}
    tau, lengths = dynamics.torques(q, v, (back,), targets, {"back": 0.1}, 0.0)
    assert np.all(np.abs(tau) < dynamics.tau_max - 1e-6)
    fw = contact.forward(q, v, tau, (back,))
    o = dynamics.options
    w = o.joint_omega
    for idx, tgt in zip((5, 6), targets["front"], strict=True):
        want = min(max(0.5 * w * (tgt - q[idx]), -o.joint_speed), o.joint_speed)
        assert fw.a[idx] == pytest.approx(2 * w * want, rel=1e-6, abs=1e-6)
    # leg length r'' from finite differences of the simulated motion
    h = 1e-5
    q1 = q + h * v + 0.5 * h * h * fw.a
    r0 = lengths["back"]
    feet1 = contact.feet(q1, v + h * fw.a)
    d1 = feet1["back"][0] - contact.hip_position("back")
    r_dd = 2 * (np.linalg.norm(d1) - r0) / h**2
    want = min(max(o.push_gain * (0.1 - 0.0), -o.push_accel), o.push_accel)
    assert r_dd == pytest.approx(want, rel=1e-3, abs=1e-2)


# ---------------------------------------------------------------------------- impacts
def test_impact_map_stops_the_touching_foot_and_loses_energy(contact, standing):
    x = standing.copy()
    x[7:] = [0.3, -0.8, 0.5, 1.0, -2.0, 0.5, 1.0]  # falling onto the front foot
    q, v = x[:7], x[7:]
    feet = contact.feet(q, v)
    new = Contact("front", tuple(feet["front"][0]), (0.0, 1.0))
    imp = contact.impact(q, v, (new,), "front")
    after = contact.feet(q, imp.v)
    assert np.linalg.norm(after["front"][1]) < 1e-8
    assert imp.impulses["front"][1] > 0  # the ground pushes
    assert contact.energy(q, imp.v) < contact.energy(q, v)  # perfectly inelastic
    # with the hind foot already down, both are at rest after the impact
    old = Contact("back", tuple(feet["back"][0]), (0.0, 1.0))
    v2 = v.copy()
    v2[:3] = [0.0, -0.5, 0.0]
    imp2 = contact.impact(q, v2, (old, new), "front")
    after2 = contact.feet(q, imp2.v)
    for leg in LEGS:
        if leg not in imp2.released:
            assert np.linalg.norm(after2[leg][1]) < 1e-8


def test_a_primitive_reports_touchdowns_with_feet_at_rest(dynamics, contact, standing):
    res = dynamics.simulate(standing, GOOD_LAUNCH, record=True)
    assert res.ok
    kinds = [k for _, k, _ in res.events]
    assert kinds.count("touchdown") == 2 and kinds.count("liftoff") == 2
    assert "flight" in res.modes and res.landing == "double stance"
    for t, kind, leg in res.events:
        if kind == "touchdown":
            i = res.times.index(t)
            x = res.states[i]
            assert np.linalg.norm(contact.feet(x[:7], x[7:])[leg][1]) < 1e-6


# ---------------------------------------------------------------------------- re-propagation
def test_a_primitive_repropagates_to_its_stored_end_state(dynamics, standing):
    x1 = dynamics.propagate(standing, GOOD_LAUNCH, 1.0)
    assert np.all(np.isfinite(x1))
    x1b = dynamics.propagate(standing.copy(), GOOD_LAUNCH.copy(), 1.0)
    assert np.array_equal(x1, x1b)  # a pure function of (x, u)
    rng = np.random.default_rng(1)
    chained = 0
    for _ in range(6):
        u2 = rng.uniform(dynamics.control_low, dynamics.control_high)
        x2 = dynamics.propagate(x1, u2, 1.0)
        assert np.array_equal(x2, dynamics.simulate(x1, u2).x, equal_nan=True)
        chained += bool(np.all(np.isfinite(x2)))
    assert chained > 0


def test_a_primitive_repropagates_through_ompl(standing):
    from ompl import control as oc  # noqa: F401

    from ompl_taskspace.problems import make_problem
    from ompl_taskspace.setup import make_setup

    problem = make_problem("bounding", {"terrain": "flat"})
    ss = make_setup(problem)
    si = ss.getSpaceInformation()
    layout = problem.layout
    start = layout.alloc_state(problem.start)
    out = layout.alloc_state()
    control = ss.cspace.allocControl()
    from ompl_taskspace.spaces.conversions import Buffer

    Buffer(ss.cspace).write(GOOD_LAUNCH, control)
    si.propagate(start, control, 1, out)
    assert np.array_equal(layout.to_numpy(out), problem.dynamics.propagate(problem.start, GOOD_LAUNCH, 1.0))
    assert si.isValid(out)


# ---------------------------------------------------------------------------- invalid contact
def test_pulling_on_the_ground_is_detected_and_ends_the_stance(contact, standing):
    q, v = standing[:7], standing[7:]
    stance = contact.contacts_of(q, v)
    assert len(stance) == 2
    pull = np.array([0.0, 3.0, 0.0, -3.0])  # both knees fold: the feet would be pulled up
    fw = contact.forward(q, v, pull, stance)
    assert set(fw.released) == {"back", "front"}
    assert all(fn < 0 for fn in fw.released.values())
    assert fw.contacts == () and fw.slipping is None
    # a stance that pushes keeps its contacts, with positive normal forces
    fw = contact.forward(q, v, np.zeros(4), stance)
    assert len(fw.contacts) == 2
    assert all(f[1] > 0 for f in fw.forces.values())


@pytest.mark.parametrize("degrees", [-25.0, -15.0, 0.0, 5.0, 15.0, 25.0])
def test_launch_force_bounds_put_the_net_force_on_the_cone_about_the_ground_normal(degrees):
    """The launch's horizontal acceleration bounds: at each bound the net ground force per unit
    mass ``(ax, g + az)`` is on the edge of the friction cone about the sloped ground's normal, and
    inside it between them; level ground gives ``|ax| <= mu (g + az)``."""
    mu, az = 0.64, 1.5
    th = math.radians(degrees)
    n, t = (-math.sin(th), math.cos(th)), (math.cos(th), math.sin(th))
    lo, hi = launch_force_bounds(az, mu, [n])

    def ratio(ax: float) -> float:
        f = (ax, GRAVITY + az)
        return abs(f[0] * t[0] + f[1] * t[1]) / (f[0] * n[0] + f[1] * n[1])

    assert ratio(lo) == pytest.approx(mu) and ratio(hi) == pytest.approx(mu)
    assert ratio(0.5 * (lo + hi)) < mu
    if degrees == 0.0:
        assert (lo, hi) == (-mu * (GRAVITY + az), mu * (GRAVITY + az))
    if degrees > 0:  # uphill: less forward push than on level ground, more braking
        assert hi < mu * (GRAVITY + az) < -lo
    # two feet on different grounds: both cones hold
    lo2, hi2 = launch_force_bounds(az, mu, [n, (0.0, 1.0)])
    assert (lo2, hi2) == (max(lo, -mu * (GRAVITY + az)), min(hi, mu * (GRAVITY + az)))


def test_launch_force_bounds_on_a_slope_steeper_than_the_friction_angle():
    th = math.atan(0.5) + 0.1
    lo, hi = launch_force_bounds(0.0, 0.5, [(-math.sin(th), math.cos(th))])
    assert lo < hi < 0.0  # standing still (ax = 0) is outside the cone: the body must accelerate downhill


def test_slipping_outside_the_friction_cone_is_detected(robot, terrain, standing):
    slippery = ContactDynamics(robot, terrain, friction=0.05)
    q, v = standing[:7], standing[7:]
    stance = slippery.contacts_of(q, v)
    fw = slippery.forward(q, v, np.array([4.0, 0.0, 4.0, 0.0]), stance)  # hips sweep the feet
    assert fw.slipping in ("back", "front")
    f = fw.forces[fw.slipping]
    assert abs(f[0]) > 0.05 * f[1]
    grippy = ContactDynamics(robot, terrain, friction=5.0)
    assert grippy.forward(q, v, np.array([4.0, 0.0, 4.0, 0.0]), stance).slipping is None
    # a whole hop-and-settle primitive on ice: invalid (its feet land skidding)
    ice = BoundingDynamics(robot, terrain, options=BoundOptions(settle=True), friction=0.05)
    res = ice.simulate(standing, GOOD_LAUNCH)
    assert not res.ok and res.status.startswith("slip")
    assert np.all(np.isnan(res.x))


def test_a_chaining_bound_keeps_every_ground_force_inside_the_cone(robot, terrain, standing):
    """On ice a chaining bound's feet land with impulses normal to the ground and its stance forces are
    kept inside the cone: valid or not, no force or impulse it applied lies outside the cone (up to
    the contact dynamics' slack, ``IMPULSE_SLACK`` [N s] for an impulse, ``RELEASE_FORCE`` [N] for a force)."""
    mu = 0.05
    ice = BoundingDynamics(robot, terrain, friction=mu)
    for u in (GOOD_LAUNCH, np.array([0.5, 0.3, 0.0]), np.array([1.2, 0.8, 0.3])):
        res = ice.simulate(standing, u, record=True)
        assert res.status != "slip at touchdown"
        touchdowns = {t for t, kind, _ in res.events if kind == "touchdown"}
        assert len(res.forces) > 10 and touchdowns  # the launch's double stance at least, and a landing
        for t, sample in zip(res.times, res.forces, strict=True):
            slack = IMPULSE_SLACK if t in touchdowns else RELEASE_FORCE  # the samples at touchdowns: impulses
            for fx, fz in sample.values():
                assert fz >= -slack and abs(fx) <= mu * max(fz, 0.0) + slack


def test_invalid_primitives_give_nan_states(dynamics, standing):
    flying = standing.copy()
    flying[1] += 0.2  # no foot on the ground: no primitive starts
    assert dynamics.simulate(flying, GOOD_LAUNCH).status == "no stance foot"
    assert np.all(np.isnan(dynamics.propagate(flying, GOOD_LAUNCH, 1.0)))


# ---------------------------------------------------------------------------- model
@pytest.mark.parametrize("leg", LEGS)
def test_leg_ik_round_trip(leg):
    ik = LegIK(leg)
    for phi in np.linspace(-0.6, 0.6, 7):
        for rho in (0.07, 0.1, 0.13, 0.16):
            hip, knee = ik.solve(phi, rho)
            fx, fz = ik.foot(hip, knee)
            assert fx == pytest.approx(rho * math.sin(phi), abs=1e-9)
            assert fz == pytest.approx(-rho * math.cos(phi), abs=1e-9)


def test_leg_ik_matches_pinocchio(robot, contact, standing):
    q = standing[:7].copy()
    q[2] = 0.2
    for leg, (i, j) in zip(LEGS, ((3, 4), (5, 6)), strict=True):
        hip, knee = LegIK(leg).solve(0.1 + q[2], 0.12)  # body-frame angle = world angle + pitch
        q[i], q[j] = hip, knee
    feet = contact.feet(q)
    for leg in LEGS:
        d = feet[leg][0] - contact.hip_position(leg)
        assert d == pytest.approx([0.12 * math.sin(0.1), -0.12 * math.cos(0.1)], abs=1e-9)


def test_robot_parameters_match_the_3d_littledog(robot):
    import pinocchio as pin

    assert pin.computeTotalMass(robot.model) == pytest.approx(TOTAL_MASS)
    assert TOTAL_MASS == pytest.approx(2.7464, abs=1e-4)
    assert LEG_LENGTH == pytest.approx(0.187, abs=1e-3)
    try:
        from ompl_taskspace.robots import littledog as ld
    except ImportError:  # pragma: no cover - the 3D model is another issue's
        pytest.skip("the 3D LittleDog module is not available")
    assert ld.LEG_LENGTH == pytest.approx(LEG_LENGTH)
    assert ld.FOOT_RADIUS == pytest.approx(FOOT_RADIUS)
    assert ld.HIP_X == pytest.approx(0.101)
    assert ld.THIGH_LENGTH == pytest.approx(0.0751)
    threed = ld.make_littledog()
    assert pin.computeTotalMass(threed.model) == pytest.approx(TOTAL_MASS, abs=1e-9)
    assert BODY_MASS == pytest.approx(1.8 + 4 * 0.0623)
    assert THIGH[0] == pytest.approx(2 * 0.1279)


def test_options_are_validated():
    from ompl_taskspace.core.exceptions import InvalidValueError

    with pytest.raises(InvalidValueError):
        BoundOptions(integration_step=0.0)
    with pytest.raises(InvalidValueError):
        BoundOptions(push_speed=(1.0, 0.5))
    with pytest.raises(InvalidValueError):
        ContactDynamics(make_bounding_dog(), flat(), friction=-1.0)
