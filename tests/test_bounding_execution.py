"""Executing bounding plans under perturbation: the nominal torques, the plant, the linearisation and the TVLQR."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.locomotion.bounding import execution as ex
from ompl_taskspace.problems import make_problem


def short_plan(bounds: int = 2, seed: int = 35, goal_x: float | None = None) -> tuple[object, list, list]:
    """A chain of the first valid bounds of a seeded draw from the standing start (a plan without planning).

    With ``goal_x`` None the goal is put at 80 % of the chain's progress, so the plan reaches it.
    """
    problem = make_problem("bounding", {})
    dyn = problem.dynamics
    rng = np.random.default_rng(seed)
    x = problem.start.copy()
    states, controls = [x], []
    for _ in range(200):
        u = rng.uniform(dyn.control_low, dyn.control_high)
        res = dyn.simulate(x, u)
        if res.ok:
            controls.append(u)
            x = res.x
            states.append(x)
            if len(controls) == bounds:
                break
    assert len(controls) == bounds
    goal = 0.8 * (states[-1][0] - states[0][0]) if goal_x is None else goal_x
    problem = make_problem("bounding", {"goal_x": f"{goal:.6f}"})
    return problem, states, controls


@pytest.fixture(scope="module")
def plan():
    problem, states, controls = short_plan()
    nominal = ex.record_nominal(problem, states, controls)
    return problem, states, controls, nominal


@pytest.fixture(scope="module")
def gains(plan):
    problem, _, _, nominal = plan
    return ex.tracking_gains(problem, nominal)


def test_riccati_recursion_of_an_lti_system_converges_to_the_discrete_are():
    """A long horizon's P_0 solves the discrete algebraic Riccati equation, found here independently
    from the stable eigenvectors of the symplectic matrix (no scipy)."""
    rng = np.random.default_rng(3)
    n, m = 4, 2
    A = np.eye(n) + 0.1 * rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    Q = np.diag(rng.uniform(0.5, 2.0, n))
    R = np.diag(rng.uniform(0.5, 2.0, m))
    K, P = ex.tvlqr([A] * 400, [B] * 400, Q, R, np.zeros((n, n)))
    # symplectic pencil of the DARE: Z = [[A + G A^-T Q, -G A^-T], [-A^-T Q, A^-T]], G = B R^-1 B^T
    Ait = np.linalg.inv(A).T
    G = B @ np.linalg.solve(R, B.T)
    Z = np.block([[A + G @ Ait @ Q, -G @ Ait], [-Ait @ Q, Ait]])
    w, V = np.linalg.eig(Z)
    stable = V[:, np.abs(w) < 1]
    assert stable.shape[1] == n
    P_are = np.real(stable[n:] @ np.linalg.inv(stable[:n]))
    assert np.allclose(P[0], P_are, rtol=1e-8, atol=1e-8)
    residual = A.T @ P_are @ A - P_are + Q - A.T @ P_are @ B @ np.linalg.solve(R + B.T @ P_are @ B, B.T @ P_are @ A)
    assert np.abs(residual).max() < 1e-8
    assert np.allclose(K[0], np.linalg.solve(R + B.T @ P_are @ B, B.T @ P_are @ A), atol=1e-8)
    # the closed loop of the stationary gain is stable
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K[0]))) < 1


def test_the_plans_torques_replayed_give_its_states_bit_for_bit(plan):
    problem, states, controls, nominal = plan
    assert len(nominal.torques) == len(nominal.states) - 1 == len(nominal.steps)
    assert np.array_equal(nominal.states[0], states[0]) and np.array_equal(nominal.states[-1], states[-1])
    # each primitive's end is a sample of the nominal trajectory, at its boundary step
    for k, b in enumerate(nominal.boundaries[1:]):
        assert np.array_equal(nominal.states[b], states[k + 1])
    assert np.all(np.abs(nominal.torques) <= nominal.tau_max + 1e-12)
    assert nominal.modes[0] == "double stance" and "flight" in nominal.modes
    assert sum(1 for s in nominal.steps if s.landing) == 2 * len(controls)  # both feet land in every bound


def test_each_step_map_reproduces_its_step(plan):
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    worst = max(
        np.abs(plant.step_map(nominal.states[k], nominal.torques[k], s) - nominal.states[k + 1]).max()
        for k, s in enumerate(nominal.steps)
    )
    assert worst < 1e-12


def test_no_perturbation_and_no_noise_reproduce_the_plan_exactly(plan, gains):
    problem, _, _, nominal = plan
    none = ex.Perturbation(0.0, 0.0, 0.0, 0.0)
    n = len(nominal.states)
    for method in ex.METHODS:
        run = ex.execute(method, problem, nominal, ex.ModelError(), none, np.random.default_rng(1), gains)
        assert run.crossed, (method, run.status)
        assert run.work > 0
        if method in ("tvlqr_touchdown", "tvlqr_stance", "tvlqr_placement", "tvlqr_phase"):
            # the plan's landings are inside the controller's friction cone: the servo leaves them alone (before it
            # replaced the plan's leg torques and, on planner-made plans, made the unperturbed robot slip); the
            # stance torques kept inside the cone's margin leave the run near the plan, not on it
            first = next(k for k, s in enumerate(nominal.steps) if s.landing) - 6  # 24 ms before the first landing
            assert run.servo_steps == 0 and np.array_equal(run.states[:first], nominal.states[:first])
            assert 0.0 <= run.tracking_max < 0.01
            continue
        if method in ("tvlqr_landing", "tvlqr_clearance"):
            # the plan's first landing is outside impact_cone's cone: corrected in the 40 ms before it
            first = next(k for k, s in enumerate(nominal.steps) if s.landing) - 11
            assert run.landing_steps > 0 and np.array_equal(run.states[:first], nominal.states[:first])
            assert 0.0 < run.tracking_max < 0.01
            continue
        assert len(run.states) >= n and np.array_equal(run.states[:n], nominal.states), method
        assert run.tracking_max == 0.0


def test_linearization_matches_finite_differences_to_second_order(plan):
    """For steps of every mode (and touchdown steps), F(x + d, u + e) - F(x, u) - A d - B e shrinks
    quadratically with the size of (d, e)."""
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    rng = np.random.default_rng(0)
    picks = {}
    for k, s in enumerate(nominal.steps):
        picks.setdefault((nominal.modes[k], bool(s.landing)), k)
    assert len(picks) >= 4
    for k in picks.values():
        x, u, s = nominal.states[k], nominal.torques[k], nominal.steps[k]
        A, B = ex.linearize(plant, x, u, s)
        f0 = plant.step_map(x, u, s)
        d = rng.standard_normal(14) * np.r_[np.full(7, 1e-3), np.full(7, 1e-2)]
        e = rng.standard_normal(4) * 0.05
        errs = []
        for scale in (1.0, 0.25):
            f = plant.step_map(x + scale * d, u + scale * e, s)
            errs.append(np.abs(f - f0 - A @ (scale * d) - B @ (scale * e)).max())
        linear = np.abs(A @ d + B @ e).max()
        assert errs[0] < 0.05 * linear, k
        assert errs[1] < errs[0] / 8 or errs[1] < 1e-11, (k, errs)


def test_flight_input_matrix_is_the_inverse_mass_matrix(plan):
    """In flight a step is ``v+ = v + dt M^-1 (S^T u - h)``, ``q+ = q + dt v+``: ``B = (dt^2, dt) M^-1 S^T``."""
    import pinocchio as pin

    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    k = next(k for k, m in enumerate(nominal.modes) if m == "flight" and not nominal.steps[k].contacts)
    x, s = nominal.states[k], nominal.steps[k]
    _, B = ex.linearize(plant, x, nominal.torques[k], s)
    model = problem.robot.model
    M = pin.crba(model, model.createData(), x[:7])
    M = np.triu(M) + np.triu(M, 1).T
    MinvS = np.linalg.inv(M)[:, 3:]
    assert np.allclose(B[7:], s.dt * MinvS, rtol=1e-6, atol=1e-9)
    assert np.allclose(B[:7], s.dt**2 * MinvS, rtol=1e-6, atol=1e-11)


def test_perturbed_robot_scales_the_body_mass_and_the_legs_inertia_about_their_joints():
    problem = make_problem("bounding", {})
    robot = problem.robot
    error = ex.ModelError(1.1, (0.8, 1.2, 1.0, 0.9))
    pert = ex.perturbed_robot(robot, error)
    m0, m1 = robot.model, pert.model
    body = m0.getJointId("pitch")
    assert m1.inertias[body].mass == pytest.approx(1.1 * m0.inertias[body].mass)
    for name, f in zip(ex.LEG_LINKS, error.leg_inertia, strict=True):
        j = m0.getJointId(name)
        a, b = m0.inertias[j], m1.inertias[j]

        def about_joint(i):
            c = i.lever
            return i.inertia[1, 1] + i.mass * (c[0] ** 2 + c[2] ** 2)

        assert b.mass == a.mass and np.array_equal(b.lever, a.lever)
        assert about_joint(b) == pytest.approx(f * about_joint(a))
    assert np.array_equal(m1.armature, m0.armature)
    assert robot.model.inertias[body].mass == m0.inertias[body].mass  # the problem's model is untouched
    same = ex.perturbed_robot(robot, ex.ModelError())
    for j in range(m0.njoints):
        assert np.allclose(same.model.inertias[j].matrix(), m0.inertias[j].matrix())
    draws = [ex.Perturbation().draw(np.random.default_rng(i)) for i in range(50)]
    assert all(0.9 <= d.body_mass <= 1.1 and all(0.8 <= f <= 1.2 for f in d.leg_inertia) for d in draws)
    assert ex.Perturbation().draw(np.random.default_rng(7)) == ex.Perturbation().draw(np.random.default_rng(7))


def test_a_perturbed_run_is_a_valid_simulation_of_its_own_plant(plan, gains):
    """Every step of a perturbed TVLQR run re-propagates on the perturbed plant with its torques, and
    every state is in bounds; the same seeds give the same run."""
    problem, _, _, nominal = plan
    pert = ex.Perturbation()
    error = pert.draw(np.random.default_rng(4))
    runs = [ex.execute("tvlqr", problem, nominal, error, pert, np.random.default_rng(5), gains) for _ in range(2)]
    run = runs[0]
    assert np.array_equal(runs[1].states, run.states) and runs[1].status == run.status
    plant = ex.Plant(problem.dynamics, ex.perturbed_robot(problem.robot, error))
    for k, s in enumerate(run.steps):
        assert np.abs(plant.step_map(run.states[k], run.torques[k], s) - run.states[k + 1]).max() < 1e-12
        assert plant.state_ok(run.states[k + 1])
    assert not np.array_equal(run.states[: len(nominal.states)], nominal.states[: len(run.states)])


def test_bad_input_is_refused_by_name(plan):
    problem, states, controls, nominal = plan
    with pytest.raises(UnknownNameError, match="tvlqr"):
        ex.execute("closed", problem, nominal, ex.ModelError(), ex.Perturbation(), np.random.default_rng(0))
    with pytest.raises(InvalidValueError, match="gains"):
        ex.execute("tvlqr", problem, nominal, ex.ModelError(), ex.Perturbation(), np.random.default_rng(0))
    with pytest.raises(InvalidValueError, match="body_mass"):
        ex.Perturbation(body_mass=1.5)
    with pytest.raises(InvalidValueError, match="velocity_noise"):
        ex.Perturbation(velocity_noise=-1.0)
    with pytest.raises(InvalidValueError, match="leg_inertia"):
        ex.ModelError(1.0, (1.0, 1.0, 1.0))
    with pytest.raises(InvalidValueError, match="torque"):
        ex.LQRWeights(torque=0.0)
    bad = [s.copy() for s in states]
    bad[1][0] += 1e-3
    with pytest.raises(ex.ExecutionError, match="edge 0"):
        ex.record_nominal(problem, bad, controls)
    with pytest.raises(InvalidValueError, match="plan"):
        ex.record_nominal(problem, states[:1], controls)
    with pytest.raises(InvalidValueError, match="bounding problem"):
        ex.record_nominal(make_problem("pendulum", {}), states, controls)


def test_friction_safe_share_keeps_the_forces_in_the_cone_and_is_the_largest_that_does(plan):
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    mu = 0.9 * plant.contact.friction
    rng = np.random.default_rng(2)
    tight = 0
    for k in [k for k, s in enumerate(nominal.steps) if s.start][::15]:
        x, u0 = nominal.states[k], nominal.torques[k]
        # the contacts at the step's start, anchored where the feet are
        plant.contact.update_kinematics(x[:7], x[7:])
        stance = plant.anchored(nominal.steps[k].start)
        u1 = u0 + rng.uniform(-4.0, 4.0, 4)
        s = ex.friction_safe_share(plant.contact, x[:7], x[7:], u0, u1, stance, mu)
        assert 0.0 <= s <= 1.0

        def inside(share: float, slack: float = 1e-7, x=x, u0=u0, u1=u1, stance=stance) -> bool:
            fw = plant.contact.forward(x[:7], x[7:], u0 + share * (u1 - u0), stance)
            return all(
                abs(f[0] * c.normal[1] - f[1] * c.normal[0]) <= mu * (f[0] * c.normal[0] + f[1] * c.normal[1]) + slack
                for c in stance
                if (f := fw.forces.get(c.leg)) is not None
            )

        if inside(0.0):
            assert inside(s)
        if 0.0 < s < 1.0:
            tight += 1
            assert not inside(min(1.0, s + 0.02), slack=0.0)
    assert tight >= 1  # some random corrections had to be scaled


def test_the_execution_replay_is_written(plan, gains, tmp_path):
    from ompl_taskspace.replay.bounding_execution import write_execution_rrd

    problem, _, _, nominal = plan
    pert = ex.Perturbation()
    error = pert.draw(np.random.default_rng(0))
    runs = [ex.execute(m, problem, nominal, error, pert, np.random.default_rng(1), gains) for m in ex.METHODS]
    out = write_execution_rrd(tmp_path / "exec.rrd", problem, nominal, runs, every=5)
    assert out.exists() and out.stat().st_size > 1000


def test_friction_safe_torque_is_the_closest_torque_whose_forces_stay_in_the_cone(plan):
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    mu = 0.9 * cd.friction
    big = np.full(4, 1e3)  # no torque bound in the way: the projection itself is tested
    rng = np.random.default_rng(8)
    projected = 0
    for k in [k for k, s in enumerate(nominal.steps) if s.start][::10]:
        x, u0 = nominal.states[k], nominal.torques[k]
        cd.update_kinematics(x[:7], x[7:])
        stance = plant.anchored(nominal.steps[k].start)
        u1 = u0 + rng.uniform(-3.0, 3.0, 4)
        u, changed = ex.friction_safe_torque(cd, x[:7], x[7:], u0, u1, stance, mu, big)

        def inside(w: np.ndarray, x=x, stance=stance, kept=None) -> bool:
            fw = cd.forward(x[:7], x[7:], w, stance)
            if kept is not None and fw.contacts != kept:
                return False  # the projection holds the contact set the model keeps under u1
            return all(
                abs(f[0] * c.normal[1] - f[1] * c.normal[0]) <= mu * (f[0] * c.normal[0] + f[1] * c.normal[1]) + 1e-7
                for c in fw.contacts
                if (f := fw.forces[c.leg]) is not None
            )

        assert inside(u)
        if not changed:
            assert np.array_equal(u, u1)
            continue
        projected += 1
        kept = cd.forward(x[:7], x[7:], u1, stance).contacts
        d = np.linalg.norm(u - u1)
        for _ in range(40):  # no torque closer to u1 keeps the forces inside
            w = u1 + (u - u1) * rng.uniform(0.0, 0.98) + rng.normal(0.0, 0.05 * d + 1e-9, 4) * 0.1
            if np.linalg.norm(w - u1) < 0.99 * d:
                assert not inside(w, kept=kept)
    assert projected >= 1


def test_the_benchmark_summary_counts_crossings_with_wilson_intervals_and_refuses_bad_lists(capsys):
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")
    rows = [
        {"method": "tvlqr", "status": "crossed", "work_j": 2.0, "tracking_rms_m": 0.01},
        {"method": "tvlqr", "status": "slip", "work_j": 1.0, "tracking_rms_m": 0.03},
        {"method": "open_loop", "status": "out of bounds", "work_j": 0.5, "tracking_rms_m": 0.02},
    ]
    lines = script.summary_rows({"flat, chain": rows})
    tvlqr = next(line for line in lines if "| tvlqr |" in line)
    assert "1/2 = 50% [9%, 91%]" in tvlqr and "| 2.00 |" in tvlqr and "slip 1" in tvlqr
    open_loop = next(line for line in lines if "| open_loop |" in line)
    assert "0/1 = 0%" in open_loop and "| - |" in open_loop  # no crossed run: no work of crossed runs
    assert script.main(["--settle", "maybe"]) == 2
    assert "error" in capsys.readouterr().err
    assert script.main(["--methods", "tvlqr,lqr"]) == 2
    err = capsys.readouterr().err
    assert "unknown execution method lqr" in err and "tvlqr_placement" in err  # the valid choices listed


def test_impact_cone_velocity_is_the_nearest_velocity_whose_impulse_is_inside_the_cone():
    """For random inverse inertias G (SPD), ground normals and foot velocities: the impulse -G^-1 v of the
    result lies in the cone, its speed into the ground is at least the minimum, a velocity already
    admissible is kept, and no admissible velocity sampled near the input is closer to it."""
    rng = np.random.default_rng(7)
    mu, speed = 0.5, 0.3
    kept = moved = 0
    for _ in range(200):
        L = rng.normal(size=(2, 2))
        G = L @ L.T + 0.05 * np.eye(2)
        th = rng.uniform(-0.4, 0.4)
        n = np.array((-np.sin(th), np.cos(th)))
        t = np.array((n[1], -n[0]))
        vf = rng.normal(0.0, 1.0, 2) - 0.5 * n

        def admissible(v: np.ndarray, slack: float = 1e-9, G=G, n=n, t=t) -> bool:
            lam = -np.linalg.solve(G, v)
            return abs(lam @ t) <= mu * (lam @ n) + slack and -(v @ n) >= speed - slack

        v = ex.impact_cone_velocity(G, (float(n[0]), float(n[1])), vf, mu, speed)
        assert admissible(v)
        if admissible(vf, slack=0.0):
            kept += 1
            assert np.allclose(v, vf)
            continue
        moved += 1
        if -(v @ n) > speed + 1e-9:  # the projection itself (not raised to the minimum speed)
            for _ in range(50):
                w = vf + rng.normal(0.0, 1.0, 2) * np.linalg.norm(vf - v)
                if admissible(w, slack=0.0):
                    assert np.linalg.norm(w - vf) >= np.linalg.norm(v - vf) - 1e-9
    assert kept >= 10 and moved >= 10


def test_inverse_inertia_gives_the_impulse_of_the_impact_map(plan):
    """The contact dynamics' impact of a landing foot (in flight, and with the other foot in stance) has the
    impulse -G^-1 v_f of inverse_inertia's G, v_f the foot's velocity before it."""
    import pinocchio as pin

    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    model, data = cd.model, cd.model.createData()
    rf = pin.LOCAL_WORLD_ALIGNED
    checked = 0
    for k, s in enumerate(nominal.steps):
        if not s.landing:
            continue
        q1 = plant.step_map(nominal.states[k], nominal.torques[k], ex.Step(s.contacts, s.dt))
        q, v = q1[:7], q1[7:]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        Jf = pin.getFrameJacobian(model, data, cd.foot_id[s.landing], rf)[0:3:2]
        stance = [c for c in s.after if c.leg != s.landing]
        Jc = (
            np.vstack([pin.getFrameJacobian(model, data, cd.foot_id[c.leg], rf)[0:3:2] for c in stance])
            if stance
            else None
        )
        cd.update_kinematics(q, v)
        anchored = plant.anchored([c.leg for c in s.after])
        imp = cd.impact(q, v, anchored, s.landing)
        if len(imp.contacts) != len(anchored):
            continue  # a stance foot released by the impact: another contact set
        G = ex.inverse_inertia(M, Jf, Jc)
        vf = cd.foot_velocity(s.landing)
        assert np.allclose(imp.impulses[s.landing], -np.linalg.solve(G, vf), rtol=1e-6, atol=1e-8)
        checked += 1
    assert checked >= 2


def test_the_touchdown_servo_sets_the_landing_foots_acceleration_and_keeps_the_other_legs_torques(plan):
    import pinocchio as pin

    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    o = ex.ExecutionOptions()
    servo = ex.TouchdownServo(cd, o, problem.dynamics.options.touchdown_speed)  # no cone: every landing servoed
    kept = ex.TouchdownServo(cd, o, problem.dynamics.options.touchdown_speed, 0.9 * cd.friction)
    data = cd.model.createData()
    rf = pin.LOCAL_WORLD_ALIGNED
    checked = kept_alone = 0
    for k, s in enumerate(nominal.steps):
        if not s.landing or s.reanchor:
            continue
        x, u = nominal.states[k], nominal.torques[k]
        cd.update_kinematics(x[:7], x[7:])
        contacts = plant.anchored(s.start)
        assert servo.landing_leg(x, contacts, s.landing, 0.0) == s.landing  # due now on the plan's clock
        out = servo.torques(x, u, contacts, s.landing)
        other = [j - 3 for leg in ("back", "front") if leg != s.landing for j in ex.LEG_JOINTS[leg]]
        assert np.array_equal(out[other], u[other])
        # the foot's acceleration under the plan's torques, which the servo corrects (adds to, not replaces)
        fw_u = cd.forward(x[:7], x[7:], u, contacts)
        pin.forwardKinematics(cd.model, data, x[:7], x[7:], fw_u.a)
        pin.updateFramePlacements(cd.model, data)
        acc_u = pin.getFrameClassicalAcceleration(cd.model, data, cd.foot_id[s.landing], rf).linear[0:3:2].copy()
        fw = cd.forward(x[:7], x[7:], out, contacts)
        pin.forwardKinematics(cd.model, data, x[:7], x[7:], fw.a)
        pin.updateFramePlacements(cd.model, data)
        fid = cd.foot_id[s.landing]
        acc = pin.getFrameClassicalAcceleration(cd.model, data, fid, rf).linear[0:3:2]
        assert np.linalg.norm(acc - acc_u) <= o.touchdown_accel + 1e-6
        vf = pin.getFrameVelocity(cd.model, data, fid, rf).linear[0:3:2]
        # the commanded acceleration points from the foot's velocity toward an admissible one
        pin.computeJointJacobians(cd.model, data, x[:7])
        M = pin.crba(cd.model, data, x[:7])
        M = np.triu(M) + np.triu(M, 1).T
        Jf = pin.getFrameJacobian(cd.model, data, fid, rf)[0:3:2]
        Jc = (
            np.vstack([pin.getFrameJacobian(cd.model, data, cd.foot_id[c.leg], rf)[0:3:2] for c in fw.contacts])
            if fw.contacts
            else None
        )
        _, surf = cd.gap(s.landing)
        G = ex.inverse_inertia(M, Jf, Jc)
        target = ex.impact_cone_velocity(G, surf.normal, vf, o.impact_cone * cd.friction, servo.speed)
        a_corr = o.touchdown_gain * (target - vf)
        a_corr *= min(1.0, o.touchdown_accel / max(np.linalg.norm(a_corr), 1e-12))
        a_star = acc_u + a_corr
        assert np.allclose(acc, a_star, atol=1e-6 * max(1.0, np.linalg.norm(a_star)))
        # with the controller's cone: a landing whose impulse is inside it keeps the plan's torques
        inside = np.array_equal(ex.impact_cone_velocity(G, surf.normal, vf, 0.9 * cd.friction, 0.0), vf)
        if inside:
            assert np.array_equal(kept.torques(x, u, contacts, s.landing), u)
            kept_alone += 1
        checked += 1
    assert checked >= 2 and servo.steps == checked
    assert kept_alone >= 1  # (the plan's landings are inside the cone: the do-no-harm branch is exercised)


def test_stance_safe_torque_keeps_a_stance_foot_the_feedforward_keeps(plan):
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    mu = 0.9 * cd.friction
    rng = np.random.default_rng(11)
    released = 0
    for k in [k for k, s in enumerate(nominal.steps) if len(s.start) == 2][::4]:
        x, u0 = nominal.states[k], nominal.torques[k]
        cd.update_kinematics(x[:7], x[7:])
        stance = plant.anchored(nominal.steps[k].start)
        if len(cd.forward(x[:7], x[7:], u0, stance).contacts) < 2:
            continue
        for _ in range(5):
            u1 = u0 + rng.uniform(-6.0, 6.0, 4)
            u, _ = ex.stance_safe_torque(cd, x[:7], x[7:], u0, u1, stance, mu, plant.tau_max)
            if len(cd.forward(x[:7], x[7:], u1, stance).contacts) < 2:
                released += 1
                assert len(cd.forward(x[:7], x[7:], u, stance).contacts) == 2
                share = ex.friction_safe_share(cd, x[:7], x[7:], u0, u1, stance, mu)
                assert np.allclose(u, u0 + share * (u1 - u0))
    assert released >= 1


@pytest.mark.parametrize(
    "method", ["tvlqr_touchdown", "tvlqr_stance", "tvlqr_placement", "tvlqr_landing", "tvlqr_clearance"]
)
def test_tvlqr_touchdown_runs_are_valid_simulations_and_reproducible(plan, gains, method):
    problem, _, _, nominal = plan
    pert = ex.Perturbation()
    error = pert.draw(np.random.default_rng(4))
    runs = [ex.execute(method, problem, nominal, error, pert, np.random.default_rng(5), gains) for _ in range(2)]
    run = runs[0]
    assert run.method == method
    assert np.array_equal(runs[1].states, run.states) and runs[1].status == run.status
    if method in ("tvlqr_landing", "tvlqr_clearance"):  # (the servo acts only on landings outside the cone)
        assert run.landing_steps > 0
    if method != "tvlqr_touchdown":
        assert run.releases >= 1  # the plan's push-offs, solved
    plant = ex.Plant(problem.dynamics, ex.perturbed_robot(problem.robot, error))
    for k, s in enumerate(run.steps):
        assert np.abs(plant.step_map(run.states[k], run.torques[k], s) - run.states[k + 1]).max() < 1e-12
        assert plant.state_ok(run.states[k + 1])
    with pytest.raises(InvalidValueError, match="touchdown_window"):
        ex.ExecutionOptions(touchdown_window=0.0)
    with pytest.raises(InvalidValueError, match="impact_cone"):
        ex.ExecutionOptions(impact_cone=1.5)


def test_a_saved_plan_that_no_longer_repropagates_is_planned_again(plan, monkeypatch, tmp_path):
    """The benchmark's plans are reused from disk; one whose edges no longer re-propagate (the primitives
    changed since) is planned again, and only once."""
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")
    problem, states, controls, _ = plan
    stale = [s.copy() for s in states]
    stale[1][0] += 1e-3
    calls = []

    def fake(out, terrain, settle, terrain_seed, seed, time_limit, replan=False, extra=None):
        calls.append(replan)
        return {
            "exact": True,
            "states": states if replan else stale,
            "controls": controls,
            "plan_time": 0.0,
            "time_limit": time_limit,
            "file": tmp_path / "plan.npz",
            "source": "replanned" if replan else "saved",
        }

    monkeypatch.setattr(script, "load_or_plan", fake)
    got, nominal = script.nominal_of(tmp_path, "flat", False, 0, 1, 1.0, problem)
    assert calls == [False, True] and got["source"] == "replanned"
    assert nominal is not None and np.array_equal(nominal.states[-1], states[-1])
    calls.clear()
    monkeypatch.setattr(script, "load_or_plan", lambda *a, **k: {**fake(*a, **k), "states": stale})
    with pytest.raises(ex.ExecutionError, match="edge 0"):
        script.nominal_of(tmp_path, "flat", False, 0, 1, 1.0, problem)
    assert calls == [False, True]


def _inconsistent_releases(problem, nominal, rng, tries=6):
    """(step, torques, stance, released leg, falls in) of random torques at the plan's stance steps that release a foot."""
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    out = []
    for k in [k for k, s in enumerate(nominal.steps) if s.start][::3]:
        x = nominal.states[k]
        cd.update_kinematics(x[:7], x[7:])
        stance = plant.anchored(nominal.steps[k].start)
        for _ in range(tries):
            u = rng.uniform(-plant.tau_max, plant.tau_max)
            fw = cd.forward(x[:7], x[7:], u, stance)
            for leg in fw.released:
                c = next(c for c in stance if c.leg == leg)
                out.append((k, u, stance, c, fw, plant.falls_in(x[:7], x[7:], fw.a, c)))
    return plant, out


def test_falls_in_is_the_sign_of_the_released_foots_acceleration_into_the_ground(plan):
    """The classical acceleration of the released foot, by finite differences of its velocity along the
    free motion (q + dt v, v + dt a), points into the ground exactly when falls_in says so."""
    problem, _, _, nominal = plan
    plant, cases = _inconsistent_releases(problem, nominal, np.random.default_rng(7))
    cd = plant.contact
    assert sum(c[-1] for c in cases) >= 3 and sum(not c[-1] for c in cases) >= 3
    dt = 1e-7
    for k, _, _, contact, fw, falls in cases:
        x = nominal.states[k]
        q, v = x[:7], x[7:]
        cd.update_kinematics(q, v)
        v0 = cd.foot_velocity(contact.leg)
        cd.update_kinematics(q + dt * v, v + dt * fw.a)
        acc = (cd.foot_velocity(contact.leg) - v0) / dt
        an = acc @ np.array(contact.normal)
        if abs(an) > 1e-3 * np.linalg.norm(acc):  # the sign is well defined
            assert falls == (an < 0.0), (k, an)


def test_a_released_foot_that_falls_into_the_ground_is_a_slip_not_chatter(plan):
    """Torques under which the contact dynamics release a stance foot whose freed motion goes into the
    ground: held, the ground would pull; freed, the foot sinks; it would slide. The plant ends the run
    there as a slip at liftoff of that foot, in the state it started from (treated as a liftoff, the foot
    touched down again at once, the next step released it again: touchdowns without time passing)."""
    problem, _, _, nominal = plan
    plant, cases = _inconsistent_releases(problem, nominal, np.random.default_rng(7))
    k, u, stance, contact, _, _ = next(c for c in cases if c[-1] and len(c[2]) == 2)
    x0 = nominal.states[k]
    run = plant.run(x0, lambda i, t, x, c: u, reanchor=lambda i, t: False, stop=lambda i, t, x: t > 0.05, method="u")
    assert run.status == "slip at liftoff" and run.failure_leg == contact.leg
    assert run.failure_time == 0.0 and len(run.states) == 1 and not run.events


def test_the_force_margin_keeps_the_predicted_forces_that_far_inside_the_cone(plan):
    """With ``margin`` m [N], friction_safe_torque's and friction_safe_share's torques keep |f . t| <= mu f . n - m
    on every contact the model keeps; without it the same corrections leave some forces closer to the cone's side."""
    problem, _, _, nominal = plan
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    mu, m = 0.9 * cd.friction, 1.0
    big = np.full(4, 1e3)
    rng = np.random.default_rng(8)

    def slack(w, x, stance) -> float:  # the least mu f.n - |f.t| over the kept contacts [N]
        fw = cd.forward(x[:7], x[7:], w, stance)
        return (
            min(
                (mu * (f[0] * c.normal[0] + f[1] * c.normal[1]) - abs(f[0] * c.normal[1] - f[1] * c.normal[0]))
                for c in fw.contacts
                if (f := fw.forces[c.leg]) is not None
            )
            if fw.contacts
            else np.inf
        )

    binding = 0
    for k in [k for k, s in enumerate(nominal.steps) if s.start][::10]:
        x, u0 = nominal.states[k], nominal.torques[k]
        cd.update_kinematics(x[:7], x[7:])
        stance = plant.anchored(nominal.steps[k].start)
        if slack(u0, x, stance) < m:
            continue  # the feedforward itself is within the margin: no share is safe
        u1 = u0 + rng.uniform(-3.0, 3.0, 4)
        u, _ = ex.friction_safe_torque(cd, x[:7], x[7:], u0, u1, stance, mu, big, m)
        assert slack(u, x, stance) >= m - 1e-6
        s = ex.friction_safe_share(cd, x[:7], x[7:], u0, u1, stance, mu, m)
        assert slack(u0 + s * (u1 - u0), x, stance) >= m - 1e-6
        u_plain, _ = ex.friction_safe_torque(cd, x[:7], x[7:], u0, u1, stance, mu, big)
        binding += slack(u_plain, x, stance) < m - 1e-3
    assert binding >= 1
    with pytest.raises(InvalidValueError, match="force_margin"):
        ex.ExecutionOptions(force_margin=-1.0)


def test_a_released_foot_back_in_the_ground_within_its_step_is_a_slip_at_liftoff(plan, monkeypatch):
    """Without the acceleration check the plant still does not take a release for a liftoff when the freed
    foot is back in the terrain at the end of the same step (it re-touched in ~1e-9 s steps: chatter)."""
    problem, _, _, nominal = plan
    plant, cases = _inconsistent_releases(problem, nominal, np.random.default_rng(7))
    k, u, stance, contact, _, _ = next(c for c in cases if c[-1] and len(c[2]) == 2)
    monkeypatch.setattr(ex.Plant, "falls_in", lambda self, *a: False)
    x0 = nominal.states[k]
    run = plant.run(x0, lambda i, t, x, c: u, reanchor=lambda i, t: False, stop=lambda i, t, x: t > 0.05, method="u")
    assert run.status == "slip at liftoff" and run.failure_leg == contact.leg and not run.events


def test_an_overdue_planned_landing_does_not_keep_the_servo_from_the_foot_that_lands_first(plan):
    """landing_leg: before the planned touchdown is due, the planned foot's clock counts; once it is overdue,
    the foot due first by its own gap over its speed into the ground is servoed, whichever was planned."""
    problem, _, _, nominal = plan
    model = ex.Plant(problem.dynamics, problem.robot).contact
    servo = ex.TouchdownServo(model, ex.ExecutionOptions(), 0.3)
    checked = 0
    for k in [k for k, s in enumerate(nominal.steps) if not s.start]:
        y = nominal.states[k].copy()
        y[8] -= 1.0  # the body falling 1 m/s faster: both feet descend
        model.update_kinematics(y[:7], y[7:])
        own = {}
        for leg in ("back", "front"):
            g, s = model.gap(leg)
            fv = model.foot_velocity(leg)
            vn = -(fv[0] * s.normal[0] + fv[1] * s.normal[1])
            own[leg] = max(g, 0.0) / vn if vn > 0 else np.inf
        first = min(own, key=own.get)
        other = "front" if first == "back" else "back"
        if not own[first] < own[other] < servo.options.touchdown_window:
            continue
        checked += 1
        assert servo.landing_leg(y, (), other, -0.001) == first  # overdue: the foot's own prediction
        assert servo.landing_leg(y, (), other, 0.5 * own[first]) == other  # due sooner on the clock
    assert checked >= 1


def test_the_benchmark_tables_pair_the_methods_and_list_every_run_by_failure_foot_and_time():
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")
    base = {"terrain": "flat", "settle": False, "seed": 1}
    outcomes = {  # draw -> status, leg, time of tvlqr and tvlqr_touchdown
        0: (("crossed", "", float("nan")), ("crossed", "", float("nan"))),
        1: (("slip at liftoff", "back", 0.36), ("crossed", "", float("nan"))),
        2: (("crossed", "", float("nan")), ("stumble", "front", 0.874)),
        3: (("slip", "front", 1.2), ("slip", "back", 1.5)),
    }
    rows = []
    for draw, runs in outcomes.items():
        for method, (status, leg, t) in zip(("tvlqr", "tvlqr_touchdown"), runs, strict=True):
            rows.append(
                {**base, "draw": draw, "method": method, "status": status, "fail_leg": leg, "fail_time_s": t}
                | {"fail_bound": -1 if status == "crossed" else 2, "fail_mode": "flight"}
            )
    paired = next(line for line in script.paired_rows(rows) if line.startswith("| tvlqr_touchdown |"))
    assert paired == "| tvlqr_touchdown | 1 | 1 | 1 | 1 | 1.000 |"  # both, the method only, tvlqr only, neither, p
    table = script.run_rows(rows)
    mine = next(line for line in table if "| tvlqr_touchdown |" in line)
    assert mine == "| flat, chain, seed 1 | tvlqr_touchdown | ok | ok | stumble F 0.87 | slip B 1.50 |"
    fails = script.failure_rows(rows)
    assert any(line.startswith("| tvlqr | slip at liftoff | back | 1 | 2 (2-2) | 0.36 |") for line in fails)


def _stance_solver(problem, margin: float = 1.0):
    plant = ex.Plant(problem.dynamics, problem.robot)
    cd = plant.contact
    return plant, cd, ex.StanceSolver(cd, 0.9 * cd.friction, margin)


def test_the_held_dynamics_are_the_contact_dynamics_affine_in_the_torques(plan):
    """a0 + A u and f0 + F u of the KKT solve are ContactDynamics.forward's accelerations and forces on the
    plan's stance states (feet on their anchors at rest: the Baumgarte terms vanish), for any torques the
    contact dynamics keep every foot under."""
    problem, _, _, nominal = plan
    plant, cd, solver = _stance_solver(problem)
    rng = np.random.default_rng(12)
    checked = {1: 0, 2: 0}
    for k in [k for k, s in enumerate(nominal.steps) if s.start and s.contacts and not s.landing]:
        x, s = nominal.states[k], nominal.steps[k]
        if {c.leg for c in s.contacts} != set(s.start) or (len(s.start) == 2 and k % 7):
            continue
        solver.kinematics(x[:7], x[7:])
        hs = solver.held(s.start)
        for u in (nominal.torques[k], nominal.torques[k] + rng.uniform(-1.0, 1.0, 4)):
            fw = cd.forward(x[:7], x[7:], u, s.contacts)
            if len(fw.contacts) != len(s.contacts):
                continue
            scale = max(1.0, np.abs(fw.a).max())
            assert np.allclose(hs.a0 + hs.A @ u, fw.a, atol=2e-3 * scale), k
            f = np.concatenate([fw.forces[c.leg] for c in fw.contacts])
            assert np.allclose(hs.f0 + hs.F @ u, f, atol=2e-3 * max(1.0, np.abs(f).max())), k
            checked[len(s.contacts)] += 1
    assert checked[1] >= 2 and checked[2] >= 4, checked


def test_the_stance_solve_moves_the_forces_into_the_cone_and_keeps_the_commanded_body_acceleration(plan):
    """Closed form on the standing start (double stance at rest, flat ground): torques that hold the body
    still with a large internal force between the feet (outside the cone) are solved again into torques
    that still hold it still on the nominal model (the internal force changes no acceleration), with the
    forces 1 N inside the cone: sum f_z = m g, sum f_x = 0, and the weight shared by the lever rule
    f_z,back = m g (x_front - x_com) / (x_front - x_back)."""
    import pinocchio as pin

    problem, _, _, nominal = plan
    plant, cd, solver = _stance_solver(problem)
    x = nominal.states[0]
    q, v = x[:7], x[7:]
    assert np.abs(v).max() < 1e-9
    cd.update_kinematics(q, v)
    stance = plant.anchored(("back", "front"))
    solver.kinematics(q, v)
    hs = solver.held(("back", "front"))
    u_still = np.linalg.lstsq(hs.A, -hs.a0, rcond=None)[0]  # the held accelerations zero
    null = np.linalg.svd(hs.A)[2][-1]  # torques that change the internal force only
    assert np.abs(hs.A @ null).max() < 1e-8 * np.abs(hs.A).max()
    f_null = hs.F @ null
    u_ref = u_still + 60.0 / abs(f_null[0]) * null  # 60 N of internal force
    f_ref = hs.f0 + hs.F @ u_ref
    mu = solver.mu
    assert abs(f_ref[0]) > mu * f_ref[1]  # outside the cone
    u = solver.torques(q, v, u_ref, stance)
    assert u is not None and solver.solves == 1
    fw = cd.forward(q, v, u, stance)
    assert fw.slipping is None and len(fw.contacts) == 2
    # the commanded (zero) body acceleration, reproduced (up to the plant's constraint stabilisation of a
    # foot a fraction of a micrometre off its anchor)
    assert np.abs(fw.a[:3]).max() < 1e-3
    fb, ff = np.array(fw.forces["back"]), np.array(fw.forces["front"])
    for f in (fb, ff):
        assert abs(f[0]) <= mu * f[1] - 1.0 + 1e-3
    mass = pin.computeTotalMass(cd.model)
    com = pin.centerOfMass(cd.model, cd.model.createData(), q)
    xb, xf = stance[0].anchor[0], stance[1].anchor[0]
    g = 9.81
    assert abs(fb[0] + ff[0]) < 1e-4 * mass * g and abs(fb[1] + ff[1] - mass * g) < 1e-4 * mass * g
    assert abs(fb[1] - mass * g * (xf - com[0]) / (xf - xb)) < 1e-4 * mass * g


def test_the_stance_solve_releases_a_foot_only_where_the_plan_does_and_then_it_leaves_the_ground(plan):
    """On the plan's own states: at the plan's liftoff steps the solve's torques release the plan's feet on
    the nominal model, each freed foot accelerating away from the ground (or the feet are kept that step,
    counted); at its other stance steps, kicked torques keep every foot, inside the cone."""
    problem, _, _, nominal = plan
    plant, cd, solver = _stance_solver(problem)
    rng = np.random.default_rng(13)
    released = kept = 0
    for k, s in enumerate(nominal.steps):
        if not s.start or s.landing:
            continue
        x, u0 = nominal.states[k], nominal.torques[k]
        q, v = x[:7], x[7:]
        cd.update_kinematics(q, v)
        stance = plant.anchored(s.start)
        free = [leg for leg in s.start if leg not in {c.leg for c in s.contacts}]
        if free:
            before = solver.releases
            u = solver.torques(q, v, u0, stance, free)
            assert u is not None
            fw = cd.forward(q, v, u, stance)
            if solver.releases > before:
                released += 1
                assert sorted(fw.released) == sorted(free), k
                assert not any(plant.falls_in(q, v, fw.a, c) for c in stance if c.leg in free), k
            else:
                kept += 1
                assert len(fw.contacts) == len(stance)
        elif k % 9 == 0:
            u = solver.torques(q, v, u0 + rng.uniform(-4.0, 4.0, 4), stance)
            if u is None:
                continue
            fw = cd.forward(q, v, u, stance)
            assert len(fw.contacts) == len(stance) and fw.slipping is None, k
    assert released >= 2, (released, kept)


def test_a_foothold_next_to_a_riser_is_moved_along_its_tread_clear_of_it():
    """Hand-built steps: a 3.3 cm riser at x = 0.5 and a down-step at 0.56 (a 6 cm tread between them)."""
    from ompl_taskspace.locomotion.bounding.terrain import flat, steps

    terrain = steps([0.5, 0.56, 0.9], [0.033, 0.0, 0.0005])
    assert terrain.risers(0.0, 1.0) == [(0.5, 0.0, 0.033), (0.56, 0.0, 0.033), (0.9, 0.0, 0.0005)]
    assert terrain.risers(0.51, 0.55) == []
    r, m = 0.0103, 0.01
    x = ex.riser_clear_foothold(terrain, 0.5 - 0.017, r, m)  # 1.7 cm before the riser: moved back
    assert x == pytest.approx(0.5 - r - m) and terrain.height(x) == 0.0
    x = ex.riser_clear_foothold(terrain, 0.503, r, m)  # on the tread just past it: moved forward, on the tread
    assert x == pytest.approx(0.5 + r + m) and terrain.height(x) == 0.033
    x = ex.riser_clear_foothold(terrain, 0.555, r, m)  # near the down-step: back along the tread
    assert x == pytest.approx(0.56 - r - m)
    assert ex.riser_clear_foothold(terrain, 0.3, r, m) == 0.3  # clear: unchanged
    assert ex.riser_clear_foothold(terrain, 0.895, r, m) == 0.895  # a 0.5 mm face is no riser
    assert ex.riser_clear_foothold(terrain, 0.53, r, 0.03) == pytest.approx(0.53)  # too short a tread: its middle
    assert ex.riser_clear_foothold(flat(), 0.7, r, m) == 0.7


def test_the_placed_foot_lands_clear_of_a_riser_at_the_predicted_flight_time(plan):
    """A riser put 1.7 cm ahead of the plan's first foothold from a flight (a hand-built terrain): the
    target is moved back along the tread clear of it; the predicted touchdown is the ballistic fall of the
    hip to the plan's hip height over the foothold; the placed leg's torques give the foot the cubic's
    acceleration on the model, the other leg's torques kept."""
    import pinocchio as pin

    from ompl_taskspace.locomotion.bounding.contact_dynamics import ContactDynamics
    from ompl_taskspace.locomotion.bounding.terrain import steps

    problem, _, _, nominal = plan
    seg = next(
        i for i, (a, b) in enumerate(nominal.segments) if not nominal.steps[a].start and nominal.steps[b - 1].landing
    )
    a, b = nominal.segments[seg]
    leg = nominal.steps[b - 1].landing
    cd0 = ex.Plant(problem.dynamics, problem.robot).contact
    cd0.update_kinematics(nominal.states[b][:7], nominal.states[b][7:])
    foot = cd0.foot_position(leg)
    riser = float(foot[0]) + 0.017
    terrain = steps([riser - 0.2, riser], [0.0005, 0.033])  # (a 0.5 mm face 20 cm before it: no riser)
    cd = ContactDynamics(problem.robot, terrain, cd0.friction)
    data = cd.model.createData()
    for where in ex.PLACEMENT_TARGETS:
        o = ex.ExecutionOptions(placement_target=where)
        placer = ex.FootPlacement(cd, nominal, o)
        got_leg, foothold, dx, dz, v_t = placer.planned(seg)
        assert got_leg == leg and np.array_equal(foothold, foot)
        assert dz < 0 and v_t[1] < 0  # the hip above the foot, the foot coming down
        checked = 0
        for k in range(a, b):
            y = nominal.states[k].copy()
            y[7] += 0.2  # flying 0.2 m/s faster
            y[8] -= 0.3  # and falling 0.3 m/s faster than planned: an early touchdown, ahead
            cd.update_kinematics(y[:7], y[7:])
            T, target, moved = placer.target(leg, foothold, dx, dz)
            xh, zh = cd.hip_xz(leg)
            vx, vz = cd.frame_velocity_xz(cd.hip_id[leg])
            if T > 0:
                assert zh + vz * T - 0.5 * placer.gravity * T * T == pytest.approx(foothold[1] - dz, abs=1e-9)
            aim = xh + vx * T + dx if where == "hip" else float(foot[0])
            assert moved == (aim > riser - cd.foot_radius - o.riser_margin)
            assert target[0] == pytest.approx(min(aim, riser - cd.foot_radius - o.riser_margin))  # on the tread
            assert target[1] == pytest.approx(0.0005 + cd.foot_radius)
            u = nominal.torques[k]
            out = placer.torques(y, u, (), seg, 1.0)  # the plan's touchdown a second away: timing off
            if not o.touchdown_window < T <= o.placement_window:
                assert out is None
                continue
            assert out is not None
            other = [j - 3 for j in ex.LEG_JOINTS["back" if leg == "front" else "front"]]
            assert np.array_equal(out[other], u[other])
            cd.update_kinematics(y[:7], y[7:])
            p, pv = cd.foot_position(leg), cd.foot_velocity(leg)
            a_star = (6.0 * (target - p) - T * (4.0 * pv + 2.0 * v_t)) / T**2
            a_star *= min(1.0, o.placement_accel / np.linalg.norm(a_star))
            fw = cd.forward(y[:7], y[7:], out, ())
            pin.forwardKinematics(cd.model, data, y[:7], y[7:], fw.a)
            pin.updateFramePlacements(cd.model, data)
            fid = cd.foot_id[leg]
            acc = pin.getFrameClassicalAcceleration(cd.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear[0::2]
            assert np.allclose(acc, a_star, atol=1e-6 * max(1.0, np.linalg.norm(a_star)))
            checked += 1
        assert checked >= 2 and placer.steps == checked
        assert where == "hip" or placer.moved == checked  # the plan's foothold is always too near the riser
    with pytest.raises(UnknownNameError, match="placement target"):
        ex.ExecutionOptions(placement_target="foot")


def _fly(cd, x, torque, k0, steps=60):
    """A flight of the hybrid dynamics from ``x`` (no stance foot) under ``torque(k, x)``, the plant's touchdown
    search and impact: ``(leg, status, impact, states)`` of the first touchdown (None, ...) if none within ``steps``."""
    from ompl_taskspace.locomotion.bounding.bound_simulation import ARM_CLEARANCE, find_touchdown, land, touchdown_time

    h = 0.004
    q, v = x[:7].copy(), x[7:].copy()
    cd.update_kinematics(q, v)
    gaps = {leg: cd.gap(leg)[0] for leg in ("back", "front")}
    armed = {leg: g > ARM_CLEARANCE for leg, g in gaps.items()}
    states = [np.concatenate([q, v])]
    for k in range(k0, k0 + steps):
        u = torque(k, states[-1])
        q1, v1, _ = cd.step(q, v, u, (), h)
        hit, sunk = find_touchdown(cd, q1, v1, (), armed, gaps)
        assert not sunk
        if hit is not None:
            leg, g_hi = hit
            q_td, v_td, _, _ = touchdown_time(cd, h, q, v, u, (), leg, max(gaps[leg], 0.0), g_hi)
            status, imp = land(cd, q_td, v_td, (), (), leg)
            return leg, status, imp, states
        q, v = q1, v1
        states.append(np.concatenate([q, v]))
    return None, "", None, states


def _impulse_share(imp, leg, normal, mu):
    """``|Lambda . t| / (mu Lambda . n)`` of a landing's impulse (1: on the friction cone's side)."""
    lx, lz = imp.impulses[leg]
    ln, lt = lx * normal[0] + lz * normal[1], lx * normal[1] - lz * normal[0]
    return abs(lt) / (mu * ln)


def test_contact_time_is_the_first_root_of_the_gap():
    for g, s, a in ((0.02, 0.5, 0.0), (0.02, 0.5, 9.81), (0.02, 0.5, -4.0), (0.01, -0.3, 30.0)):
        t = ex.contact_time(g, s, a)
        assert s * t + 0.5 * a * t * t == pytest.approx(g, abs=1e-12)
        earlier = np.linspace(0.0, t, 50, endpoint=False)
        assert np.all(s * earlier + 0.5 * a * earlier**2 < g)
    assert ex.contact_time(0.02, 0.1, -1.0) == np.inf  # braking before the ground
    assert ex.contact_time(0.02, -0.1, 0.0) == np.inf  # rising
    assert ex.contact_time(-0.001, 0.1, 0.0) == 0.0  # in the ground, moving in
    assert ex.contact_time(0.0, -0.3, 10.0) == pytest.approx(0.06)  # lifting off: back 2 * 0.3 / 10 s later
    assert ex.contact_time(0.0, -0.3, -1.0) == np.inf


def test_the_landing_correction_puts_a_landings_impulse_in_the_cone_and_leaves_an_admissible_one_alone(plan):
    """The plan's first landing from a flight, flown from 40 ms before it (a hand-built landing). With the body
    0.5 m/s slower, the plan's torques land the foot moving back along the ground and the impulse would pull (a
    slip at touchdown); with the correction it is inside the friction cone, near the half of it aimed at. The plan's own
    landing, inside a cone of 0.9 of the friction coefficient, is left alone by a correction into that cone:
    every step's torques are the plan's."""
    problem, _, _, nominal = plan
    cd = ex.Plant(problem.dynamics, problem.robot).contact
    k_td = next(k for k, s in enumerate(nominal.steps) if s.landing and not s.start)
    leg = nominal.steps[k_td].landing
    k0 = k_td - 10
    assert not nominal.steps[k0].start  # in flight
    mu = cd.friction
    feed = lambda k, x: nominal.torques[k]  # noqa: E731
    runs = {}
    for slower, cone in ((0.5, 0.5), (0.0, 0.9)):
        o = ex.ExecutionOptions(impact_cone=cone)
        x = nominal.states[k0].copy()
        x[7] -= slower
        lander = ex.AdmissibleLanding(cd, o, problem.dynamics.options.touchdown_speed, 0.004)
        calls = []

        def corrected(k, y, lander=lander, calls=calls):
            u = feed(k, y)
            out = lander.torques(y, u, ())
            calls.append(out is not None)
            return u if out is None else np.clip(out, -nominal.tau_max, nominal.tau_max)

        runs[slower] = (_fly(cd, x, feed, k0), _fly(cd, x, corrected, k0), lander, calls)
    got, fixed, lander, calls = runs[0.5]
    assert got[0] == leg and got[1] == "slip at touchdown"
    assert fixed[0] == leg and fixed[1] == "ok" and lander.steps > 0
    # inside the friction cone, near the half aimed at (the prediction holds the torques' acceleration to contact)
    assert _impulse_share(fixed[2], leg, (0.0, 1.0), mu) < 0.7
    got, fixed, lander, calls = runs[0.0]
    assert got[0] == leg and got[1] == "ok" and _impulse_share(got[2], leg, (0.0, 1.0), mu) < 0.9
    assert lander.steps == 0 and lander.admissible > 0 and not any(calls)  # due, admissible, left alone
    assert len(got[3]) == len(fixed[3]) and all(np.array_equal(a, b) for a, b in zip(got[3], fixed[3], strict=True))
    with pytest.raises(InvalidValueError, match="landing_window"):
        ex.ExecutionOptions(landing_window=0.0)


def test_the_swing_clearance_lifts_a_foot_over_a_riser_it_would_clip(plan):
    """A riser put under the path of the plan's first flight's landing foot, between the foot and its planned
    foothold (a hand-built terrain), 1 cm into the foot's sphere where it passes: flown with the plan's torques
    the foot meets the riser's face or corner (a stumble); with the swing lifted it passes over the riser's
    corner about ``clearance_margin`` clear of it (the plan's torques alone do not bring it down again: the
    other foot lands first)."""
    from ompl_taskspace.locomotion.bounding.contact_dynamics import ContactDynamics
    from ompl_taskspace.locomotion.bounding.terrain import steps

    problem, _, _, nominal = plan
    cd0 = ex.Plant(problem.dynamics, problem.robot).contact
    seg = next(
        i for i, (a, b) in enumerate(nominal.segments) if not nominal.steps[a].start and nominal.steps[b - 1].landing
    )
    a, b = nominal.segments[seg]
    leg = nominal.steps[b - 1].landing
    x_star = ex.next_foothold(nominal, cd0, leg, seg, 3)
    path = []
    for k in range(a, b):
        cd0.update_kinematics(nominal.states[k][:7], nominal.states[k][7:])
        path.append(cd0.foot_position(leg))
    path = np.array(path)
    r = cd0.foot_radius
    # the riser where the foot is half way through the flight, its top 1 cm into the foot's sphere there
    k_r = len(path) // 2
    x_r = float(path[k_r, 0])
    z_r = float(path[k_r, 1]) - r + 0.01
    assert z_r > 0.005 and x_r < x_star - r - 0.02
    terrain = steps([x_r], [z_r])
    cd = ContactDynamics(problem.robot, terrain, cd0.friction)
    o = ex.ExecutionOptions()
    lifter = ex.SwingClearance(cd, nominal, o)
    assert lifter.tread(leg, seg) == pytest.approx(x_star)  # clear of the riser: the plan's foothold
    assert lifter.corner(float(path[0, 0]), x_star) == (x_r, z_r)
    feed = lambda k, x: nominal.torques[k]  # noqa: E731

    def lifted(k, y):
        u = feed(k, y)
        out = lifter.torques(y, u, (), seg)
        return u if out is None else np.clip(out, -nominal.tau_max, nominal.tau_max)

    got = _fly(cd, nominal.states[a], feed, a, b - a + 5)
    assert got[0] == leg and got[1] == "stumble"
    fixed = _fly(cd, nominal.states[a], lifted, a, b - a + 25)
    assert lifter.steps > 0 and fixed[1] == "ok"  # the flight ends in a landing (the other foot's, first)
    clear = []
    for y in fixed[3]:
        cd.update_kinematics(y[:7], y[7:])
        clear.append((float(cd.foot_position(leg)[0]), cd.gap(leg)[0]))
    assert max(x for x, _ in clear) > x_r + r  # over the riser
    assert min(g for x, g in clear if x > x_r - r - o.clearance_margin) > 0.5 * o.clearance_margin  # clear of it
    with pytest.raises(InvalidValueError, match="clearance_margin"):
        ex.ExecutionOptions(clearance_margin=-0.01)


def test_the_landing_target_is_the_nearest_admissible_velocity_that_lands_on_the_tread(plan):
    """For random inverse inertias, velocities at contact and treads ahead of or behind the foot: the target's
    impulse is inside the cone, its speed into the ground at least the minimum, the foot lands within the
    tread's bounds, and no sampled velocity meeting all three is nearer; a landing meeting them is kept (None)."""
    problem, _, _, _ = plan
    cd = ex.Plant(problem.dynamics, problem.robot).contact
    o = ex.ExecutionOptions()
    lander = ex.AdmissibleLanding(cd, o, 0.3, 0.004)
    mu = o.impact_cone * cd.friction
    rng = np.random.default_rng(12)
    kept = moved = 0
    for _ in range(200):
        L = rng.normal(size=(2, 2))
        G = L @ L.T + 0.05 * np.eye(2)
        w = np.array((rng.normal(0.0, 1.0), -abs(rng.normal(0.5, 0.3))))
        x_f, v_x, tc = 0.0, float(rng.normal(0.0, 0.5)), float(rng.uniform(0.004, 0.04))
        lo, hi = sorted(rng.uniform(-0.03, 0.03, 2))
        where = (x_f, v_x, tc, float(lo), float(hi))

        def ok(v, slack=1e-9, G=G, where=where, w=w):
            lam = -np.linalg.solve(G, v)
            land = where[0] + 0.5 * (where[1] + v[0]) * where[2]
            return (
                abs(lam[0]) <= mu * lam[1] + slack
                and -v[1] >= min(0.3, -w[1]) - slack
                and where[3] - slack <= land <= where[4] + slack
            )

        got = lander.target(G, (0.0, 1.0), w, where)
        if ok(w, 0.0):
            kept += 1
            assert got is None
            continue
        assert got is not None
        if not ok(got):  # no common point: the cone's alone
            assert np.allclose(got, ex.impact_cone_velocity(G, (0.0, 1.0), w, mu, min(0.3, -w[1])))
            continue
        moved += 1
        for _ in range(50):
            c = w + rng.normal(0.0, 1.0, 2) * np.linalg.norm(got - w)
            if ok(c, 0.0):
                assert np.linalg.norm(c - w) >= np.linalg.norm(got - w) - 1e-9
    assert kept >= 5 and moved >= 20


def test_every_tvlqr_tracker_is_an_execution_method_by_its_own_name() -> None:
    assert set(ex.TRACKING_METHODS) == set(ex.TRACKERS)
    assert all(m.name == name for name, m in ex.TRACKING_METHODS.items())
    assert ex.METHODS == ("open_loop", *ex.TRACKERS, "primitives")


def test_a_plan_control_or_leg_inertia_the_robot_cannot_take_is_named(plan):
    problem, states, _, _ = plan
    with pytest.raises(InvalidValueError, match="control 0 of the plan.*3 primitive parameters"):
        ex.record_nominal(problem, [states[0], states[1]], [np.zeros(2)])
    # a factor that leaves a leg link no inertia about its centre of mass: the least factor and the largest
    # Perturbation half-width are named (a Perturbation(leg_inertia=0.9) passed its own check and failed later)
    with pytest.raises(InvalidValueError, match="a factor above 0.3.* may be at most 0.6"):
        ex.perturbed_robot(problem.robot, ex.ModelError(1.0, (0.3, 0.3, 0.3, 0.3)))
