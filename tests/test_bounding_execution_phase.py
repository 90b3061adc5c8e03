"""The phase-indexed TVLQR reference (``tvlqr_phase``): the plan's segment chosen by the executed contact mode,
the step within it by the executed body's advance since the executed event, the body's lag at the event
not fed back."""

from __future__ import annotations

import numpy as np
import pytest
from test_bounding_execution import short_plan

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.locomotion.bounding import execution as ex


@pytest.fixture(scope="module")
def plan():
    problem, states, controls = short_plan()
    nominal = ex.record_nominal(problem, states, controls)
    return problem, nominal


def _contacts(legs):
    return tuple(ex.Contact(leg, (0.0, 0.0), (0.0, 1.0)) for leg in legs)


def _stance_after_flight(nominal):
    """The first flight segment and the first segment after it that advances the body by 2 cm or more."""
    f = next(i for i, (a, _) in enumerate(nominal.segments) if not nominal.steps[a].start)
    s = next(
        i for i in range(f + 1, len(nominal.segments)) if np.ptp(nominal.states[slice(*nominal.segments[i]), 0]) > 0.02
    )
    return f, s


def test_on_the_plans_own_states_the_phase_reference_is_the_time_index(plan):
    _, nominal = plan
    phase, clock = ex._PhaseTracker(nominal, 3, 0.01, 0.1), ex._ModeTracker(nominal, 3)
    for k, step in enumerate(nominal.steps):
        c = _contacts(step.start)
        t, y = nominal.times[k], nominal.states[k]
        assert phase.index(t, c, y) == clock.index(t, c) == (k, True)
        assert np.array_equal(phase.reference(k), nominal.states[k])
        assert phase.time_left(t) == pytest.approx(clock.time_left(t), abs=1e-4)  # within a step (the filter)


def test_a_delayed_touchdown_resynchronises_the_reference_and_a_slow_stance_holds_it(plan):
    """The flight lasts 40 ms longer than the plan's and the body lands 2 cm behind the plan; in the stance after
    it, the body advances at half the plan's rate. The clock-indexed tracker's reference runs on with the time
    since the event, a plan's step per step, and its body stays 2 cm and more ahead; the phase-indexed one
    (every segment by the advance: ``phase_advance = "always"``) starts at the stance's first step with the
    body where the executed one is and advances half as fast."""
    _, nominal = plan
    f, s = _stance_after_flight(nominal)
    a, b = nominal.segments[s]
    h = float(nominal.times[1] - nominal.times[0])
    phase, clock = ex._PhaseTracker(nominal, 3, 0.01, 0.1, "always"), ex._ModeTracker(nominal, 3)
    n = nominal.states.shape[1] // 2
    lag, delay = 0.02, 10

    def both(t, legs, y):
        i, same = phase.index(t, _contacts(legs), y)
        j, _ = clock.index(t, _contacts(legs))
        return i, j, same

    for k in range(nominal.segments[f][1]):  # on the plan up to the flight's planned end
        both(nominal.times[k], nominal.steps[k].start, nominal.states[k])
    late = nominal.segments[f][1] - 1
    y = nominal.states[late].copy()
    for m in range(delay):  # the flight goes on: both hold the flight's last step
        y[0] = nominal.states[late, 0] - lag * (m + 1) / delay
        i, j, _ = both(nominal.times[late] + (m + 1) * h, (), y)
        assert i == j == late
    t0 = nominal.times[late] + (delay + 1) * h
    for k in range(nominal.segments[f][1], a):  # the short segments between (the plan's own modes and states)
        y = nominal.states[k].copy()
        y[0] -= lag
        both(t0 + (k - nominal.segments[f][1]) * h, nominal.steps[k].start, y)
    t0 += (a - nominal.segments[f][1]) * h
    xe = nominal.states[a, 0] - lag
    steps = b - a
    for m in range(steps):  # the stance, half as fast
        k = a + m // 2
        y = nominal.states[k].copy()
        y[0] = xe + 0.5 * (nominal.states[a + m, 0] - nominal.states[a, 0])
        y[n] = 0.5 * nominal.states[a + m, n]
        t = t0 + m * h
        i, j, same = both(t, nominal.steps[a].start, y)
        assert same and phase.segment == clock.segment == s
        assert j == min(a + m, b - 1)  # the clock's
        if m == 0:
            assert i == a and phase.reference(i)[0] == pytest.approx(xe)  # re-synchronised at the touchdown
        c = phase.advance[s]
        half = 0.5 * (nominal.states[a + m, 0] - nominal.states[a, 0])
        assert abs(c[i - a] - half) <= 0.5 * np.max(np.diff(c)) + 1e-4  # the step at the executed advance
        assert abs(y[0] - phase.reference(i)[0]) < 1e-3  # the lag is not fed back
        assert y[0] - nominal.states[j, 0] <= -lag + 1e-12  # the clock's reference is the lag and more ahead
        if m > 4:
            assert i < j and phase.time_left(t) > clock.time_left(t)
    assert phase.step < a + 0.75 * steps


def test_a_flight_slower_than_the_plans_holds_the_reference_and_a_stance_keeps_the_clock(plan):
    """Default (``phase_advance = "flight"``): in a flight whose body moves at 60 % of the plan's speed the
    reference advances with the body, behind the clock; in the stance after it, the clock's step, with the
    body's lag at the touchdown not fed back."""
    _, nominal = plan
    f, s = _stance_after_flight(nominal)
    fa, fb = nominal.segments[f]
    n = nominal.states.shape[1] // 2
    phase, clock = ex._PhaseTracker(nominal, 3, 0.01, 0.1), ex._ModeTracker(nominal, 3)
    for k in range(fa):
        c = _contacts(nominal.steps[k].start)
        assert phase.index(nominal.times[k], c, nominal.states[k]) == clock.index(nominal.times[k], c)
    x0 = nominal.states[fa, 0]
    for k in range(fa, fb):
        y = nominal.states[k].copy()
        y[0] = x0 + 0.6 * (nominal.states[k, 0] - x0)
        y[n] = 0.6 * nominal.states[k, n]
        i, _ = phase.index(nominal.times[k], (), y)
        j, _ = clock.index(nominal.times[k], ())
        assert j == k and i <= j
        assert abs(phase.advance[f][i - fa] - 0.6 * (nominal.states[k, 0] - x0)) < 2e-3
    assert phase.step < fa + 0.8 * (fb - fa) and phase.time_left(nominal.times[fb - 1]) > 0.1 * (
        nominal.times[fb] - nominal.times[fa]
    )
    a = fb
    y = nominal.states[a].copy()
    y[0] -= 0.03
    t = nominal.times[a]
    legs = nominal.steps[a].start
    assert phase.index(t, _contacts(legs), y) == clock.index(t, _contacts(legs))
    assert phase.reference(a)[0] == pytest.approx(y[0]) and phase.offset == pytest.approx(-0.03)
    assert phase.lag == pytest.approx(0.03)


@pytest.mark.parametrize(
    ("key", "value"),
    [("phase_gain", 0.0), ("phase_gain", 1.5), ("phase_min_advance", -0.1), ("phase_advance", "sometimes")],
)
def test_the_phase_options_are_validated(key, value):
    with pytest.raises((InvalidValueError, UnknownNameError), match="phase"):
        ex.ExecutionOptions(**{key: value})


def test_a_phase_indexed_run_is_a_valid_simulation_and_reproducible(plan):
    problem, nominal = plan
    gains = ex.tracking_gains(problem, nominal)
    pert = ex.Perturbation()
    error = pert.draw(np.random.default_rng(4))
    runs = [ex.execute("tvlqr_phase", problem, nominal, error, pert, np.random.default_rng(5), gains) for _ in range(2)]
    run = runs[0]
    assert run.method == "tvlqr_phase" and run.servo_steps > 0 and run.releases >= 1
    assert np.array_equal(runs[1].states, run.states) and runs[1].status == run.status
    plant = ex.Plant(problem.dynamics, ex.perturbed_robot(problem.robot, error))
    for k, st in enumerate(run.steps):
        assert np.abs(plant.step_map(run.states[k], run.torques[k], st) - run.states[k + 1]).max() < 1e-12
        assert plant.state_ok(run.states[k + 1])


def test_the_benchmark_reads_execution_options_and_refuses_unknown_ones():
    from conftest import benchmark_script

    script = benchmark_script("bounding_execution")
    o = script.execution_options("phase_advance=always, phase_gain=0.5,landing_servo=true,lookahead=2")
    assert (o.phase_advance, o.phase_gain, o.landing_servo, o.lookahead) == ("always", 0.5, True, 2)
    assert script.execution_options("") == ex.ExecutionOptions()
    with pytest.raises(ValueError, match="unknown execution option 'phase'.*phase_advance"):
        script.execution_options("phase=1")
    with pytest.raises(ValueError, match="not KEY=VALUE"):
        script.execution_options("phase_gain")
    with pytest.raises(UnknownNameError, match="phase advance"):
        script.execution_options("phase_advance=sometimes")
    rows = [
        {"terrain": "flat", "settle": False, "method": "tvlqr_phase", "phase_steps": n, "phase_lag_m": lag}
        for n, lag in ((10, 0.002), (30, 0.004), (20, 0.010))
    ]
    table = script.phase_rows(rows)
    assert "| flat, chain | 3 | 20 (10-30) | 4.0 (10.0) |" in table
