"""Landing feet of chaining bounds: their impact velocity kept inside the friction cone where they land.

Properties tested (issue 35): :func:`impact_cone_velocity` returns a velocity whose impact impulse
``-G^-1 v`` lies in the friction cone, at least the asked speed into the ground, the velocity
itself when it is admissible and otherwise no farther from it than any admissible velocity of a
dense sample; bounds whose landing foot slipped at touchdown before the landing correction
(:meth:`TaskSpaceController._touchdown_rows`) are valid: a hind foot landing in flight on the
rising ramp, overdue and swinging forward at 2 m/s onto it, and a front foot on the flat board.
A chaining bound's body keeps the ground's pitch (``BoundPhases.pitch``): the ground's median slope
(``FootTargets.ground_slope``) is an even ramp's and 0 beside a riser or a gap; a bound from the
ramp whose front hip passed its 2.4 rad bound with the body held level is valid.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
from ompl_taskspace.locomotion.bounding.bound_phases import BoundPhases
from ompl_taskspace.locomotion.bounding.foot_targets import FootTargets
from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
from ompl_taskspace.locomotion.bounding.task_space_control import impact_cone_velocity
from ompl_taskspace.locomotion.bounding.terrain import gaps, slope, steps
from ompl_taskspace.problems import make_problem


def _random_inertia(rng: np.random.Generator) -> np.ndarray:
    """A random symmetric positive definite 2 x 2 inverse inertia [1/kg] (anisotropic, like a leg's)."""
    a = rng.normal(size=(2, 2))
    return a @ a.T + 0.05 * np.eye(2)


def _impulse_in_cone(G: np.ndarray, normal: np.ndarray, v: np.ndarray, mu: float) -> bool:
    """Whether the impact impulse ``-G^-1 v`` pushes and lies in the cone ``|L . t| <= mu L . n`` (to rounding)."""
    lam = -np.linalg.solve(G, v)
    ln = float(lam @ normal)
    lt = float(lam @ np.array((normal[1], -normal[0])))
    return ln > 0.0 and abs(lt) <= mu * ln * (1.0 + 1e-9) + 1e-12


def test_cone_velocity_is_admissible_and_nearest():
    rng = np.random.default_rng(5)
    for _ in range(300):
        G = _random_inertia(rng)
        th = rng.uniform(-0.5, 0.5)
        n = np.array((-math.sin(th), math.cos(th)))
        mu = rng.uniform(0.1, 1.0)
        speed = rng.uniform(0.05, 0.5)
        v = rng.normal(scale=1.5, size=2)
        out = np.array(impact_cone_velocity(G, (float(n[0]), float(n[1])), (float(v[0]), float(v[1])), mu, speed))
        assert _impulse_in_cone(G, n, out, mu)
        assert -float(out @ n) >= speed * (1.0 - 1e-9)
        if _impulse_in_cone(G, n, v, mu) and -float(v @ n) >= speed:
            np.testing.assert_allclose(out, v, rtol=0, atol=1e-12)  # admissible: unchanged
        elif -float(out @ n) > speed * (1.0 + 1e-9):  # not raised to the speed: the nearest admissible one
            t = np.array((n[1], -n[0]))
            wp, wm = -G @ (n + mu * t), -G @ (n - mu * t)
            ab = rng.uniform(0.0, 3.0, size=(400, 2)) / max(np.linalg.norm(wp), np.linalg.norm(wm))
            samples = ab[:, :1] * wp + ab[:, 1:] * wm
            assert np.linalg.norm(out - v) <= np.linalg.norm(samples - v, axis=1).min() + 1e-9


#: boundary states (ends of valid chaining bounds on the development walks) and parameters whose bound
#: slipped at touchdown before the landing correction: (terrain, state (14,), u (3,))
SLIPPED = [
    (
        "slope",  # the hind foot in flight, overdue, at (+2.03, -0.85) m/s onto the ramp
        [0.38787506118728615, 0.11728115703923592, -0.0007533468991199714, -1.0526340085064028, 2.1339164352429387,
         1.9673515438539735, -2.6858405001092143, 0.16966518649014561, -0.0760047788542121, -0.08382851644383403,
         1.0041221383152068, 1.021920667416179, 2.8225893835624327, -0.019702767824871643],
        [0.5780781078846473, 0.7930454454923297, -0.14997287525896866],
    ),
    (
        "flat",  # the front foot in flight at (+1.59, -0.74) m/s
        [0.45649222895426833, 0.1148108349691886, 0.037580444001197, -0.9129731140413679, 2.0778469689758086,
         1.507739808696305, -2.0592552548219714, 0.6669294201565845, -0.07759213093488895, -0.25250536139292734,
         6.796192436433197, -0.7102006548489421, 3.209447742528042, 3.7455915662796633],
        [0.9681654997709084, 0.6051339579089792, 0.2947490576973065],
    ),
]  # fmt: skip


def _level_body(dyn: BoundingDynamics) -> BoundingDynamics:
    """The same dynamics with the body's pitch target level (``ground_pitch`` false), as before the ground's pitch."""
    return BoundingDynamics(
        dyn.robot,
        dyn.terrain,
        dyn.checker,
        dataclasses.replace(dyn.options, ground_pitch=False),
        friction=dyn.contact.friction,
        state_low=dyn.state_low,
        state_high=dyn.state_high,
    )


@pytest.mark.parametrize(("terrain", "state", "u"), SLIPPED, ids=[c[0] for c in SLIPPED])
def test_fast_landings_that_slipped_are_valid(terrain, state, u):
    """The bound is valid: every touchdown's impulse inside the friction cone (the simulation's check).

    With the body level, as the states were reached (the slope's hind foot lands from a level start; with
    the ground's pitch the body pitching up by the ramp's 0.26 rad in the launch lands it again too fast).
    """
    dyn = _level_body(make_problem("bounding", {"terrain": terrain}).dynamics)
    x = np.array(state)
    assert dyn.contact.contacts_of(x[:7], x[7:]), "the state is a boundary state (feet on the ground)"
    res = dyn.simulate(x, np.array(u))
    assert res.status == "ok", res.status
    assert sum(kind == "touchdown" for _, kind, _ in res.events) == 2


@pytest.mark.parametrize("angle", [-0.2, 0.1, math.radians(15.0), 0.4])
def test_ground_slope_is_an_even_ramps_and_level_beside_a_riser_or_a_gap(angle):
    base = make_problem("bounding", {"terrain": "flat"}).dynamics.foot_targets
    ft = FootTargets(base.options, slope(0.2, 0.6, angle), base.contact, base.ik, base.q_low, base.q_high)
    rng = np.random.default_rng(7)
    for x0 in rng.uniform(0.2, 0.45, 20):  # windows on the ramp alone, 0.1-0.35 m long
        assert ft.ground_slope(float(x0), float(x0) + rng.uniform(0.1, 0.35)) == pytest.approx(
            math.tan(angle), abs=1e-9
        )
    assert ft.ground_slope(-0.4, 0.1) == 0.0  # the flat before the ramp
    for terrain in (steps([0.5], [0.06]), steps([0.5], [-0.04]), gaps([0.5], [0.05])):
        ft = FootTargets(base.options, terrain, base.contact, base.ik, base.q_low, base.q_high)
        for x0 in np.arange(0.2, 0.5, 0.01):  # windows of 0.3 m with the riser or the gap inside
            assert ft.ground_slope(float(x0), float(x0) + 0.3) == 0.0


def _phases_pitch(terrain: str, state: list[float], settle: bool) -> float:
    dyn = make_problem("bounding", {"terrain": terrain, "settle": "true" if settle else "false"}).dynamics
    x = np.array(state)
    contacts = dyn.contact.contacts_of(x[:7], x[7:])  # (updates the kinematics)
    gaps_ = {leg: dyn.contact.gap(leg)[0] for leg in ("back", "front")}
    phases = BoundPhases(dyn.options, dyn.contact, dyn.foot_targets, np.array((0.5, 0.5, 0.0)), contacts, gaps_)
    return phases.pitch


#: a boundary state on the ramp (the end of a valid chaining bound of a development walk, the body held level,
#: its front hip at 1.73 rad 0.05 m lower above the ground than the hind one) and the parameters of a bound
#: from it whose front hip passed its 2.4 rad bound in the double stance after the landing, the body held level
FOLDED = (
    [0.38779918003872155, 0.13141979434767484, -0.08477346468754555, -0.9069688751386794, 2.0490053881770893,
     1.7333112942626838, -2.04329574825708, 0.2693569637744896, -0.0721453310103556, 0.035789015835551774,
     1.9261269041575069, 0.6744308506703669, 1.4694346384530235, 1.2484723263694895],
    [0.4279325413670974, 0.39717256115903754, 0.03382270165426024],
)  # fmt: skip


def test_a_chaining_bound_keeps_the_grounds_pitch():
    state = FOLDED[0]
    assert _phases_pitch("slope", state, settle=False) == pytest.approx(-math.radians(15.0), abs=1e-9)
    assert _phases_pitch("slope", state, settle=True) == 0.0  # hop-and-settle bounds: level
    flat_state = [0.0, state[1] - 0.0721, *state[2:]]  # (any state on level ground: level)
    assert _phases_pitch("flat", flat_state, settle=False) == 0.0


def test_a_bound_from_the_ramp_whose_front_hip_left_its_bound_is_valid():
    """Valid with the ground's pitch; with the body level over the ramp the front hip passes its 2.4 rad bound."""
    dyn = make_problem("bounding", {"terrain": "slope"}).dynamics
    x, u = np.array(FOLDED[0]), np.array(FOLDED[1])
    res = dyn.simulate(x, u, record=True)
    assert res.status == "ok", res.status
    assert max(s[5] for s in res.states) < dyn.q_high[5]
    assert res.x[2] < -0.1  # the body pitched up toward the ramp's -0.26 rad
    level = _level_body(dyn)
    assert level.simulate(x, u).status == "out of bounds"


def test_ground_pitch_is_validated():
    with pytest.raises(InvalidValueError, match="ground_pitch"):
        BoundOptions(ground_pitch=1)
