"""Touchdowns of the bounding primitives: found in time order, on the terrain's surface to a stated tolerance.

Properties tested (issue 35): when both feet cross the terrain within one integration step the
one that crossed first lands first (:func:`find_touchdown`); a touchdown state's foot is within
``TOUCHDOWN_TOLERANCE`` of the surface along its normal, whatever the caller's record of the gap
at the step's start (:func:`touchdown_time`); along walks of chaining and hop-and-settle bounds up
the slope every touchdown, on the level and on the ramp, lands on the surface to that tolerance
and every bound ends with its stance feet read as contacts by ``contacts_of``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.locomotion.bounding.bound_simulation import TOUCHDOWN_TOLERANCE, find_touchdown, touchdown_time
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots.bounding_dog import LEGS

#: draws per bound of a walk before it stops
TRIES = 20
#: walks from the standing start, and the most bounds of each (reaching up the ramp)
WALKS, BOUNDS = 3, 10


def _pitched_flight(problem, drop: float, pitch: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The standing start lifted by ``drop`` [m], pitched by ``pitch`` [rad], falling at ``speed`` [m/s]."""
    q = problem.start[:7].copy()
    v = np.zeros(7)
    q[1] += drop
    q[2] = pitch
    v[1] = -speed
    return q, v


@pytest.mark.parametrize("pitch", [0.01, -0.01])
def test_when_both_feet_cross_in_one_step_the_first_to_cross_lands_first(pitch):
    """A falling body pitched nose down (up) brings its front (hind) foot down first, within one step."""
    problem = make_problem("bounding", {"terrain": "flat"})
    dyn = problem.dynamics
    cd = dyn.contact
    h = dyn.options.integration_step
    q, v = _pitched_flight(problem, 0.004, pitch, 1.5)
    cd.update_kinematics(q, v)
    gaps = {leg: cd.gap(leg)[0] for leg in LEGS}
    assert all(0.0 < g < 1.5 * h for g in gaps.values())  # both cross within the step (6 mm at 1.5 m/s)
    tau = np.zeros(4)
    q1, v1, _ = cd.step(q, v, tau, (), h)
    armed = dict.fromkeys(LEGS, True)
    hit, sunk = find_touchdown(cd, q1, v1, (), armed, dict(gaps))
    assert not sunk and hit is not None
    first = min(LEGS, key=lambda leg: gaps[leg])
    assert hit[0] == first
    # the foot that lands is on the ground there; the other is still above it
    q_td, v_td, frac, _ = touchdown_time(cd, h, q, v, tau, (), hit[0], gaps[hit[0]], hit[1])
    assert 0.0 < frac < 1.0
    cd.update_kinematics(q_td, v_td)
    assert abs(cd.gap(first)[0]) <= TOUCHDOWN_TOLERANCE
    other = next(leg for leg in LEGS if leg != first)
    assert cd.gap(other)[0] > 0.0


@pytest.mark.parametrize("stale", [0.0, 0.5, 3.0])
def test_a_touchdown_time_is_on_the_surface_whatever_the_callers_record_of_the_start_gap(stale):
    """A record of the start gap off by ``stale`` times the true one still gives a touchdown on the surface."""
    problem = make_problem("bounding", {"terrain": "slope"})
    dyn = problem.dynamics
    cd = dyn.contact
    h = dyn.options.integration_step
    q, v = _pitched_flight(problem, 0.0, 0.0, 1.0)
    q[0] += 0.4  # the front foot over the ramp (from x = 0.3), the hind one over the level
    for _ in range(3):  # the front foot 3 mm above the ramp along its normal
        cd.update_kinematics(q, v)
        q[1] += 0.003 - cd.gap("front")[0]
    cd.update_kinematics(q, v)
    g0, surface = cd.gap("front")
    assert surface.normal[1] < 0.99  # on the ramp
    tau = np.zeros(4)
    q1, v1, _ = cd.step(q, v, tau, (), h)
    cd.update_kinematics(q1, v1)
    g_hi = cd.gap("front")[0]
    assert g0 > 0.0 > g_hi
    q_td, v_td, frac, _ = touchdown_time(cd, h, q, v, tau, (), "front", stale * g0, g_hi)
    cd.update_kinematics(q_td, v_td)
    assert abs(cd.gap("front")[0]) <= TOUCHDOWN_TOLERANCE
    assert 0.0 < frac < 1.0


@pytest.mark.parametrize("settle", ["false", "true"])
def test_every_touchdown_of_walks_up_the_slope_lands_on_the_surface(settle):
    """Walks of valid bounds from the standing start up the ramp: every touchdown state on the surface.

    The touchdown samples of the recorded bounds (valid or not) hold the state at the impact; the
    landing foot's gap there is at most ``TOUCHDOWN_TOLERANCE`` along the surface's normal (a
    touchdown found a step late, or from a stale start gap, put it up to 3 mm inside the ramp,
    and the state then read as a single stance). Every valid bound's end state reads as the
    double stance it ended in.
    """
    problem = make_problem("bounding", {"terrain": "slope", "settle": settle})
    dyn = problem.dynamics
    cd = dyn.contact
    rng = np.random.default_rng(35)
    worst, ramp, touchdowns = 0.0, 0, 0
    for _ in range(WALKS):
        x = problem.start.copy()
        for _ in range(BOUNDS):
            for _ in range(TRIES):
                res = dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high), record=True)
                for t, kind, leg in res.events:
                    if kind != "touchdown":
                        continue
                    if t not in res.times:  # the bound failed at once (out of bounds): no sample
                        continue
                    s = res.states[res.times.index(t)]
                    cd.update_kinematics(s[:7], s[7:])
                    g, surface = cd.gap(leg)
                    worst = max(worst, abs(g))
                    touchdowns += 1
                    ramp += surface.normal[1] < 0.99
                if res.ok:
                    break
            if not res.ok:
                break
            assert len(cd.contacts_of(res.x[:7], res.x[7:])) == 2
            x = res.x
    assert touchdowns >= 40 and ramp >= 5
    assert worst <= TOUCHDOWN_TOLERANCE, f"a foot landed {worst * 1e3:.3f} mm off the surface"


def test_a_foot_far_behind_a_touchdown_due_at_once_swings_at_joint_rates_inside_their_bound():
    """A landing plan due at once (no root of the ballistic plan), the foot 15 cm from it: no whip.

    The front foot 9 cm behind and 8 cm below its hip, the touchdown point 5 cm ahead of the hip on
    the ground, the plan due now and held (as a frozen plan is): the foot reaches the ground near
    the point with its joint rates inside the state's bound (the time-to-go of the landing cubic
    at least ``1.5 D / (joint_speed r_touchdown)``; without it the hip turned at 41.5 rad/s).
    """
    problem = make_problem("bounding", {"terrain": "flat"})
    dyn = problem.dynamics
    cd, ctrl, ft = dyn.contact, dyn.controller, dyn.simulator.foot_targets
    h = dyn.options.integration_step
    q, v = problem.start[:7].copy(), np.zeros(7)
    cd.update_kinematics(q, v)
    q[1] += 0.13 + cd.foot_radius - cd.hip_position("front")[1]  # the hip 13 cm above a foot on the ground
    q[5], q[6] = ft.joint_targets("front", math.atan2(-0.09, 0.08), math.hypot(0.09, 0.08), 0.0)
    v[0], v[1] = 1.0, 0.3
    back = (float(q[3]), float(q[4]))
    cd.update_kinematics(q, v)
    x_td, z_td = float(cd.hip_position("front")[0]) + 0.05, cd.foot_radius
    p0 = cd.foot_position("front")
    distance = math.hypot(x_td - p0[0], z_td - p0[1])
    assert distance > 0.14
    bound = float(dyn.state_high[7 + 5])  # the front hip's rate bound (the knee's is the same)
    worst = 0.0
    for k in range(60):
        plan = {"front": (x_td, z_td, -k * h, (0.0, 1.0))}
        tau, _ = ctrl.torques(
            q, v, (), {"back": back}, {}, 0.0, frozenset({"front"}), (0.0, 0.0), frozenset(), None, plan
        )
        q, v, _ = cd.step(q, v, tau, (), h)
        worst = max(worst, abs(v[5]), abs(v[6]))
        cd.update_kinematics(q, v)
        if cd.gap("front")[0] < 0.0:
            break
    assert cd.gap("front")[0] < 0.0, "the foot did not reach the ground"
    assert abs(cd.foot_position("front")[0] - x_td) < 0.25 * distance
    assert worst < bound, f"a front joint turned at {worst:.1f} rad/s (bound {bound:g})"
