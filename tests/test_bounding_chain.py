"""Bounds that chain (issue 35): each primitive starts from the moving state the last one left.

Properties tested: a chaining bound (the default, ``settle = false``) started from its boundary
state (double stance, both feet at rest on the ground, the body's fall absorbed) ends at a
boundary state of the same kind, with the body still moving; its flight is ballistic (the
centre of mass's horizontal velocity constant, its vertical acceleration ``-g``; without torques
the energy is constant up to the integrator's bounded first-order error); chaining ``k``
primitives in one ``propagate`` call equals simulating them one by one; a primitive is a pure
function of its start state and parameters; ``settle = true`` still ends every bound at rest.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact
from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
from ompl_taskspace.locomotion.bounding.task_space_control import GRAVITY, impact_free_velocity
from ompl_taskspace.problems import make_problem
from ompl_taskspace.robots.bounding_dog import LEGS

#: bounds tried from each boundary state before the chain is given up (the tests' call budget)
TRIES = 12
#: bounds in the chain
CHAIN = 3


@pytest.fixture(scope="module")
def problem():
    return make_problem("bounding", {"terrain": "flat"})


@pytest.fixture(scope="module")
def chain(problem):
    """A chain of ``CHAIN`` valid bounds from the standing start: ``[(x_start, u, result), ...]``.

    Each bound's parameters are the first valid ones of a fixed random sequence (same seed, same chain).
    """
    dyn = problem.dynamics
    rng = np.random.default_rng(35)
    x = problem.start.copy()
    out = []
    for _ in range(CHAIN):
        for _ in range(TRIES):
            u = rng.uniform(dyn.control_low, dyn.control_high)
            res = dyn.simulate(x, u, record=True)
            if res.ok:
                break
        assert res.ok, f"no valid bound in {TRIES} tries from {np.round(x, 3).tolist()}"
        out.append((x, u, res))
        x = res.x
    return out


def _boundary_kind(dyn: BoundingDynamics, x: np.ndarray) -> tuple[str, ...]:
    """The feet a state has on the ground at rest (the contact mode read from the state)."""
    return tuple(c.leg for c in dyn.contact.contacts_of(x[:7], x[7:]))


def test_the_default_primitive_chains_and_settle_is_an_option(problem):
    assert problem.dynamics.options.settle is False
    assert make_problem("bounding", {"settle": "true"}).dynamics.options.settle is True
    with pytest.raises(InvalidValueError, match="settle"):
        BoundOptions(settle=1)  # type: ignore[arg-type]


def test_a_bound_from_a_boundary_state_ends_at_a_boundary_state_of_the_same_kind(problem, chain):
    dyn = problem.dynamics
    o = dyn.options
    assert _boundary_kind(dyn, problem.start) == LEGS
    for x0, _, res in chain:
        assert _boundary_kind(dyn, x0) == LEGS and res.stance == "double stance"
        assert res.landing == "double stance" and _boundary_kind(dyn, res.x) == LEGS
        touchdowns = [t for t, kind, _ in res.events if kind == "touchdown"]
        assert len(touchdowns) >= 2 and "flight" in res.modes  # a bound: launch, flight, landing
        # the bound ended once the fall was absorbed (or at the latest max_settle after the last touchdown)
        absorbed = abs(res.x[8]) < o.settle_speed
        assert absorbed or res.duration >= touchdowns[-1] + o.max_settle - 1e-9
    # not every bound ends at rest (the settling primitive's end condition): the body moves on
    assert max(abs(res.x[7]) for _, _, res in chain) > 2 * o.settle_speed


def test_flight_in_a_chaining_bound_is_ballistic(problem, chain):
    """In flight the leg torques are internal: the centre of mass moves as a thrown point mass."""
    import pinocchio as pin

    model = problem.robot.model
    data = model.createData()
    for _, _, res in chain:
        times, vcom = [], []
        for t, s, mode in zip(res.times, res.states, res.modes, strict=True):
            if mode == "flight":
                pin.centerOfMass(model, data, s[:7], s[7:])
                times.append(t)
                vcom.append(data.vcom[0][[0, 2]].copy())
        assert len(times) >= 5
        vcom = np.array(vcom)
        dt = times[-1] - times[0]
        # horizontal momentum constant, vertical velocity falling at g (semi-implicit Euler: O(h) error)
        assert np.ptp(vcom[:, 0]) < 0.02 * max(1.0, abs(vcom[0, 0]))
        assert abs((vcom[-1, 1] - vcom[0, 1]) / dt + GRAVITY) < 0.05 * GRAVITY


def test_passive_flight_from_a_chaining_bound_keeps_its_energy(problem, chain):
    """From a moving mid-flight state, without torques the energy stays within 1 % for 0.1 s."""
    cd = problem.dynamics.contact
    _, _, res = chain[-1]
    k = res.modes.index("flight") + 2
    q, v = res.states[k][:7].copy(), res.states[k][7:].copy()
    e0 = cd.energy(q, v)
    for _ in range(50):
        q, v, fw = cd.step(q, v, np.zeros(4), (), 2e-3)
        if fw.contacts:
            break
        assert abs(cd.energy(q, v) - e0) < 0.01 * abs(e0)


def test_chaining_k_bounds_in_one_call_equals_simulating_them_one_by_one(problem, chain):
    dyn = problem.dynamics
    x0, u, res = chain[1]
    one_by_one = [res.x]
    for _ in range(2):
        one_by_one.append(dyn.simulate(one_by_one[-1], u).x)
    for k in (1, 2, 3):
        assert np.array_equal(dyn.propagate(x0, u, float(k)), one_by_one[k - 1], equal_nan=True)


def test_a_chaining_bound_is_a_pure_function_of_its_start_and_parameters(problem, chain):
    dyn = problem.dynamics
    fresh = make_problem("bounding", {"terrain": "flat"}).dynamics
    for x0, u, res in chain:
        assert np.array_equal(dyn.simulate(x0.copy(), u.copy()).x, res.x)
        assert np.array_equal(fresh.simulate(x0, u).x, res.x)  # another instance, same numbers


def test_settle_true_ends_every_bound_at_rest(problem, chain):
    o = dataclasses.replace(problem.dynamics.options, settle=True)
    d = problem.dynamics
    settling = BoundingDynamics(d.robot, d.terrain, d.checker, o, d.contact.friction, d.state_low, d.state_high)
    x0, u, _ = chain[0]
    res = settling.simulate(x0, u)
    assert res.ok
    touchdown = max(t for t, kind, _ in res.events if kind == "touchdown")
    at_rest = abs(res.x[8]) < o.settle_speed and abs(res.x[7]) < 2 * o.settle_speed
    assert at_rest or res.duration >= touchdown + o.max_settle - 1e-9


def _phase_speed_change(res, mode: str) -> float:
    """Change of the body's forward velocity over the first ``mode`` phase of a recorded bound [m/s]."""
    k = [i for i, m in enumerate(res.modes) if m == mode]
    assert k, f"no {mode} in {sorted(set(res.modes))}"
    end = k[0]
    while end + 1 < len(res.modes) and res.modes[end + 1] == mode:
        end += 1
    return float(res.states[end][7] - res.states[k[0]][7])


def test_the_catch_of_a_chaining_bound_keeps_more_forward_speed_than_a_level_catch(problem, chain):
    """The catch trades pitch for forward speed: a catch that holds the pitch level brakes the body more."""
    d = problem.dynamics
    o = dataclasses.replace(d.options, catch_pitch_weight=1e3)  # practically the pitch alone
    level = BoundingDynamics(d.robot, d.terrain, d.checker, o, d.contact.friction, d.state_low, d.state_high)
    compared = 0
    for x0, u, res in chain:
        other = level.simulate(x0, u, record=True)
        # a front stance of one sample (the hind foot down within the same integration step) has no speed change
        if res.modes.count("front stance") < 2 or other.modes.count("front stance") < 2:
            continue
        assert _phase_speed_change(res, "front stance") > _phase_speed_change(other, "front stance")
        compared += 1
    assert compared >= 1


def test_the_catch_servo_is_the_least_squares_compromise_of_forward_speed_and_pitch(problem):
    """``s`` minimises ``(x''(s) - x''_d)^2 + w^2 (pitch''(s) - pitch''_d)^2`` (accelerations affine in ``s``)."""
    from ompl_taskspace.locomotion.bounding.task_space_control import TaskSpaceController
    from ompl_taskspace.robots.bounding_dog import PITCH

    d = problem.dynamics
    rng = np.random.default_rng(3)
    for w in (0.0, 0.25, 2.0):
        o = dataclasses.replace(d.options, catch_pitch_weight=w)
        ctl = TaskSpaceController(d.robot, d.contact, o)
        for _ in range(5):
            sol = rng.normal(size=(20, 2))
            forward, vx, pitch_acc = rng.normal(size=3)
            s = ctl._catch_servo(sol, forward, vx, pitch_acc)
            ax = o.launch_gain * (forward - vx)

            def cost(t: float, sol=sol, ax=ax, pitch_acc=pitch_acc, w=w) -> float:
                x_acc = sol[0, 0] + t * sol[0, 1]
                p_acc = sol[PITCH, 0] + t * sol[PITCH, 1]
                return (x_acc - ax) ** 2 + w * w * (p_acc - pitch_acc) ** 2

            assert cost(s) <= min(cost(s - 1e-3), cost(s + 1e-3)) + 1e-12
            if w == 0.0:  # forward speed only: the desired forward acceleration exactly
                assert sol[0, 0] + s * sol[0, 1] == pytest.approx(ax)


def test_catch_pitch_weight_is_validated():
    with pytest.raises(InvalidValueError, match="catch_pitch_weight"):
        BoundOptions(catch_pitch_weight=-1.0)


@pytest.mark.parametrize("stance", [(), ("back",)], ids=["flight", "back stance"])
@pytest.mark.parametrize("slope", [0.0, 0.3])
def test_a_foot_landing_at_the_impact_free_velocity_gets_a_normal_impulse(problem, chain, stance, slope):
    """``impact_free_velocity`` against the contact dynamics' own impact map: a front foot meeting
    ground of normal ``n`` at ``v_td`` (in flight, or with the hind foot at rest in stance) gets an
    impulse along ``n``, and ``v_td`` goes into the ground at the speed asked for."""
    import pinocchio as pin

    cd = problem.dynamics.contact
    model = cd.model
    data = model.createData()
    _, _, res = chain[0]
    x = res.states[[i for i, m in enumerate(res.modes) if m == "flight"][5]]
    q, v = x[:7], x[7:]
    normal = (-math.sin(slope), math.cos(slope))
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)

    def rows(leg: str) -> np.ndarray:
        return pin.getFrameJacobian(model, data, cd.foot_id[leg], pin.LOCAL_WORLD_ALIGNED)[0:3:2]

    Jf = rows("front")
    Jc = np.vstack([rows(leg) for leg in stance]) if stance else None
    v_td = np.array(impact_free_velocity(M, Jf, Jc, normal, 0.3))
    assert v_td @ np.array(normal) == pytest.approx(-0.3)
    # the state's velocity changed (least kinetic energy) so that the stance feet rest, the front foot moves at v_td
    J = Jf if Jc is None else np.vstack((Jc, Jf))
    want = np.concatenate((np.zeros(2 * len(stance)), v_td))
    v1 = v + np.linalg.solve(M, J.T @ np.linalg.solve(J @ np.linalg.solve(M, J.T), want - J @ v))
    cd.update_kinematics(q, v1)
    assert cd.foot_velocity("front") == pytest.approx(v_td, abs=1e-9)
    contacts = [Contact(leg, tuple(float(c) for c in cd.foot_position(leg)), normal) for leg in (*stance, "front")]
    imp = cd.impact(q, v1, contacts, "front")
    assert imp.released == () and imp.slipping is None
    px, pz = imp.impulses["front"]
    along = px * normal[0] + pz * normal[1]
    across = px * normal[1] - pz * normal[0]
    assert along > 0.01 and abs(across) < 1e-6 * along


def test_a_chaining_catch_does_not_pull_its_foot_off_the_ground():
    """The first foot down carries the body: its yield does not shorten the leg faster than the body falls.

    Low bounds up the slope land a foot while the body barely falls; a catch yielding at
    ``catch_speed`` at once pulled that foot off (released the next step, then scuffing: about a
    quarter of the catches from boundary states on the ramp). Bounds from boundary states along
    walks up the slope: at most 5 % of the first feet down are released within two integration
    steps of their touchdown while the only foot down.
    """
    problem = make_problem("bounding", {"terrain": "slope"})
    dyn = problem.dynamics
    h = dyn.options.integration_step
    rng = np.random.default_rng(35)
    starts = []
    for _ in range(4):  # walks of valid bounds from the standing start; their ends on the ramp
        x = problem.start.copy()
        for _ in range(6):
            for _ in range(TRIES):
                res = dyn.simulate(x, rng.uniform(dyn.control_low, dyn.control_high))
                if res.ok:
                    break
            if not res.ok:
                break
            x = res.x
            if x[0] - problem.start[0] > 0.3:
                starts.append(x)
    assert len(starts) >= 4
    catches = released = 0
    for x0 in starts:
        for _ in range(6):
            res = dyn.simulate(x0, rng.uniform(dyn.control_low, dyn.control_high))
            down: set[str] = {leg for leg in LEGS if leg in res.stance}
            landed: dict[str, float] = {}
            for t, kind, leg in res.events:
                if kind == "touchdown":
                    if not down:
                        landed[leg] = t
                        catches += 1
                    down.add(leg)
                else:
                    released += leg in landed and t - landed[leg] < 2.5 * h and down == {leg}
                    down.discard(leg)
    assert catches >= 10
    assert released <= 0.05 * catches, f"{released} of {catches} catches released at once"
