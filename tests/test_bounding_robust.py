"""Robust bounding plans: the landing and clearance margins of the primitive (``BoundOptions.robust_landing``,
``robust_clearance``), what they measure and where they refuse a primitive."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.locomotion.bounding import bound_simulation as bs
from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact, ContactDynamics
from ompl_taskspace.locomotion.bounding.terrain import steps
from ompl_taskspace.problems import make_problem


def _inside(imp, leg: str, mu: float) -> bool:
    lx, lz = imp.impulses[leg]
    return abs(lx) <= mu * lz  # level ground: normal (0, 1), tangent (1, 0)


def test_the_landing_margin_is_the_distance_to_the_velocities_whose_impulse_the_cone_admits():
    """A front foot touching level ground from flight (the other foot not in the impact) with foot velocities all
    around: the margin is >= 0 exactly when the impact map's impulse lies in the friction cone, and it is the
    smallest change of the foot's velocity that takes the impulse out of the cone (bisection along 72
    directions, each change made through the generalised velocity that gives the foot that velocity)."""
    import pinocchio as pin

    problem = make_problem("bounding", {})
    cd = problem.dynamics.contact
    mu = cd.friction
    q = problem.start[:7].copy()
    cd.update_kinematics(q, np.zeros(7))
    p = cd.foot_position("front")
    contact = (Contact("front", (float(p[0]), float(p[1])), (0.0, 1.0)),)
    data = cd.model.createData()
    pin.computeJointJacobians(cd.model, data, q)
    pin.updateFramePlacements(cd.model, data)
    Jf = pin.getFrameJacobian(cd.model, data, cd.foot_id["front"], pin.LOCAL_WORLD_ALIGNED)[[0, 2], :]
    lift = np.linalg.pinv(Jf)

    def impact(vf):
        v = lift @ np.asarray(vf, dtype=float)
        return v, cd.impact(q, v, contact, "front")

    work = cd.model.createData()
    seen = {True: 0, False: 0}
    for angle in np.linspace(-math.pi, math.pi, 25)[:-1]:  # all around (a foot moving up has a pulling impulse)
        vf = 0.8 * np.array((math.cos(angle), math.sin(angle)))
        v, imp = impact(vf)
        m = bs.landing_margin(cd, work, q, v, imp, "front")
        if abs(m) < 1e-6:
            continue
        assert (m > 0) == _inside(imp, "front", mu)
        seen[m > 0] += 1
        if m <= 0:
            continue
        exits = []
        for phi in np.linspace(0.0, 2 * math.pi, 72, endpoint=False):
            d = np.array((math.cos(phi), math.sin(phi)))
            lo, hi = 0.0, 2.0
            if _inside(impact(vf + hi * d)[1], "front", mu):
                continue
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _inside(impact(vf + mid * d)[1], "front", mu) else (lo, mid)
            exits.append(hi)
        assert min(exits) >= m * (1 - 1e-6)  # no smaller change leaves the cone
        assert min(exits) == pytest.approx(m, rel=0.01)  # and one about that size does (72 directions)
    assert seen[True] >= 2 and seen[False] >= 2  # both sides of the cone were tried


def _first_valid_bound(problem, seed: int = 35) -> tuple[np.ndarray, np.ndarray]:
    dyn = problem.dynamics
    rng = np.random.default_rng(seed)
    for _ in range(200):
        u = rng.uniform(dyn.control_low, dyn.control_high)
        if dyn.simulate(problem.start, u).ok:
            return problem.start.copy(), u
    raise AssertionError("no valid bound drawn")


def test_a_bound_below_its_landing_margin_is_refused_and_one_above_it_is_unchanged(monkeypatch):
    """The smallest landing margin of a valid bound, read through the simulator: asked for a little less, the bound
    is bit for bit the default's; a little more, it is refused ("landing margin"); a simulator without margins
    (:meth:`BoundingDynamics.simulator_for` ``margins=False``, the primitives re-run on an executed robot) ignores
    them."""
    x, u = _first_valid_bound(make_problem("bounding", {}))
    plain = make_problem("bounding", {}).dynamics.simulate(x, u)
    seen: list[float] = []
    real = bs.landing_margin
    monkeypatch.setattr(bs, "landing_margin", lambda *a: seen.append(real(*a)) or seen[-1])
    probe = make_problem("bounding", {"robust_landing": "1e-9"}).dynamics.simulate(x, u)
    assert probe.ok and np.array_equal(probe.x, plain.x) and len(seen) == 2  # two touchdowns, both measured
    least = min(seen)
    assert 0 < least < 1.0
    below = make_problem("bounding", {"robust_landing": f"{0.99 * least!r}"}).dynamics
    above = make_problem("bounding", {"robust_landing": f"{1.01 * least!r}"}).dynamics
    kept = below.simulate(x, u)
    assert kept.ok and np.array_equal(kept.x, plain.x)
    refused = above.simulate(x, u)
    assert refused.status == "landing margin" and not np.any(np.isfinite(refused.x))
    unchecked = above.simulator_for(above.controller, margins=False).run(x, u)
    assert unchecked.ok and np.array_equal(unchecked.x, plain.x)


def test_the_corner_clearance_is_the_free_foots_distance_to_a_risers_top_corner():
    """A front foot held 3 mm above a step's top corner (and 2 mm beside it): its clearance is that distance; a
    foot in contact is not free; a corner farther along x than the reach is not looked at."""
    problem = make_problem("bounding", {})
    terrain = steps([0.4], [0.03])
    cd = ContactDynamics(problem.robot, terrain, 1.0)
    r = cd.foot_radius
    x = problem.start.copy()
    cd.update_kinematics(x[:7], x[7:])
    p = cd.foot_position("front")
    for dx, dz in ((0.0, 0.003), (0.002 + r, 0.0)):
        q = x[:7].copy()
        q[0] += 0.4 + dx - p[0]
        q[1] += 0.03 + dz - p[1] + (r if dx == 0.0 else 0.0)
        cd.update_kinematics(q, np.zeros(7))
        expected = math.hypot(dx, dz + (r if dx == 0.0 else 0.0)) - r
        assert bs.corner_clearance(cd, (), 0.01) == pytest.approx(expected, abs=1e-12)
        assert expected == pytest.approx(0.003 if dx == 0.0 else 0.002, abs=1e-12)
        assert bs.corner_clearance(cd, (Contact("front", (0.0, 0.0), (0.0, 1.0)),), 0.01) == math.inf
        if dx > 0.0:  # 2 mm beside the corner: beyond a reach of 1 mm along x, not looked at
            assert bs.corner_clearance(cd, (), 0.001) == math.inf


def test_a_swing_closer_to_a_corner_than_the_clearance_margin_is_refused(monkeypatch):
    """On the steps board a valid bound whose free foot passes a riser's corner: with the clearance margin a
    little below its closest pass the bound is bit for bit the default's, a little above it is refused."""
    seen: list[float] = []
    real = bs.corner_clearance

    def spy(cd, contacts, reach):  # every step's clearance within 0.2 m, the simulator's answer for its own reach
        seen.append(real(cd, contacts, 0.2))
        return real(cd, contacts, reach)

    monkeypatch.setattr(bs, "corner_clearance", spy)
    problem = make_problem("bounding", {"terrain": "steps", "robust_clearance": "1e-9"})
    rng = np.random.default_rng(36)
    x = problem.start.copy()
    found = None
    plain_dyn = make_problem("bounding", {"terrain": "steps"}).dynamics
    for _ in range(60):  # chain bounds until one passes a corner within the 0.2 m looked at
        u = rng.uniform(plain_dyn.control_low, plain_dyn.control_high)
        res = plain_dyn.simulate(x, u)
        if not res.ok:
            continue
        seen.clear()
        assert problem.dynamics.simulate(x, u).ok  # no foot within 1e-9 m of a corner
        near = [c for c in seen if math.isfinite(c)]
        if near and 0.0 < min(near) < 0.2:
            found = (x.copy(), u, res, min(near))
            break
        x = res.x
    assert found is not None
    x, u, plain, least = found
    below = make_problem("bounding", {"terrain": "steps", "robust_clearance": f"{0.99 * least!r}"}).dynamics
    above = make_problem("bounding", {"terrain": "steps", "robust_clearance": f"{1.01 * least!r}"}).dynamics
    kept = below.simulate(x, u)
    assert kept.ok and np.array_equal(kept.x, plain.x)
    assert above.simulate(x, u).status == "clearance margin"


def test_the_margins_are_off_by_default_and_validated():
    o = BoundOptions()
    assert o.robust_landing == 0.0 and o.robust_clearance == 0.0
    dyn = make_problem("bounding", {"robust_landing": "0.1", "robust_clearance": "0.005"}).dynamics
    assert dyn.options.robust_landing == 0.1 and dyn.options.robust_clearance == 0.005
    assert dyn.simulator.robust_landing == 0.1 and dyn.simulator.robust_clearance == 0.005
    default = make_problem("bounding", {}).dynamics.simulator
    assert default.robust_landing is None and default.robust_clearance is None
    with pytest.raises(InvalidValueError, match="robust_landing"):
        BoundOptions(robust_landing=-0.1)
    with pytest.raises(InvalidValueError, match="robust_clearance"):
        BoundOptions(robust_clearance=math.nan)


def test_the_benchmark_names_its_robust_plans_and_refuses_a_malformed_problem_set(capsys):
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")
    extra = {"robust_landing": "0.1", "robust_clearance": "0.005"}
    assert script.plan_tag(extra) == "_robust_clearance0.005_robust_landing0.1"
    assert script.plan_tag({}) == ""
    overrides = script.problem_overrides("flat", False, 0, extra)
    assert overrides["robust_landing"] == "0.1" and overrides["terrain"] == "flat"
    assert script.main(["--problem-set", "robust_landing"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err
    assert script.main(["--problem-set", "terrain=rough"]) == 2
    assert "--terrains" in capsys.readouterr().err


def test_the_benchmark_pairs_a_run_with_an_earlier_one_on_the_same_seeds_and_draws():
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")

    def run(draw, status, seed=1, method="primitives"):
        return {"terrain": "flat", "settle": False, "seed": seed, "draw": draw, "method": method, "status": status}

    now = [run(0, "crossed"), run(1, "crossed"), run(2, "slip"), run(3, "crossed"), run(0, "crossed", seed=9)]
    before = [run(0, "crossed"), run(1, "slip"), run(2, "slip"), run(3, "slip"), run(4, "crossed")]
    lines = script.compared_rows(now, before, "`earlier`")
    row = next(line for line in lines if line.startswith("| all | primitives |"))
    # four pairs (seed 9 and draw 4 have no partner): both 1, this run only 2, the earlier only 0
    assert row == "| all | primitives | 3/4 | 1/4 | 1 | 2 | 0 | 0.500 |"
    assert script.sign_test(0, 0) == 1.0 and script.sign_test(5, 0) == pytest.approx(2 / 32)
    assert script.sign_test(3, 3) == 1.0
