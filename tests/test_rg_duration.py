"""RG-RRT's reachable-set duration measured per system (``reachable_spread``)."""

from __future__ import annotations

import math

import pytest
from conftest import check_budget
from control_setups import check_path, double_integrator, hand_acrobot, real_vector_setup
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.planners import RGRRT, RGRRTOptions
from ompl_taskspace.planners.base import System
from ompl_taskspace.planners.nearest import EmbeddedMetric
from ompl_taskspace.planners.reachability import ControlSet, space_bounds, spread_duration
from ompl_taskspace.planners.tree import StateMetric


def _kinematic_point(step=0.1, durations=(1, 40)):
    """A point in the unit square moved by its velocity ``u in [-1, 1]^2``: ``x' = u`` (no drift, no clipping)."""
    ss, space, cspace = real_vector_setup([(0.0, 1.0), (0.0, 1.0)], 2)
    si = ss.getSpaceInformation()

    def propagate(start, control, duration, result):
        for i in range(2):
            result[i] = start[i] + duration * control[i]

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda state: si.satisfiesBounds(state))
    si.setPropagationStepSize(step)
    si.setMinMaxControlDuration(*durations)
    ss._keep = [propagate, space, cspace]  # the spaces must outlive the setup's use of them
    return ss


def _probe(ss, fraction, **kw):
    si = ss.getSpaceInformation()
    si.setup()
    system = System(si)
    low, high, _ = space_bounds(si.getStateSpace())
    controls = ControlSet(system.control_low, system.control_high)
    embedding = EmbeddedMetric(StateMetric(si.getStateSpace()))
    return system, spread_duration(system, embedding, controls, low, high, fraction, **kw)


@pytest.mark.parametrize("fraction", [0.05, 0.2, 0.5, 0.9])
def test_the_duration_is_the_shortest_whose_separation_reaches_the_fraction(fraction):
    """x' = u: every corner control moves a state dt sqrt(2) per step, so K = ceil(f * extent / (dt sqrt 2))."""
    ss = _kinematic_point()
    system, (K, first, extent) = _probe(ss, fraction)
    # the unit square's median pair distance (about 0.51), from the probe's own 256 pairs
    assert 0.4 < extent < 0.6
    assert first == pytest.approx(0.1 * math.sqrt(2), rel=1e-9)
    assert K == math.ceil(fraction * extent / (0.1 * math.sqrt(2)) - 1e-9)
    assert K * first >= fraction * extent * (1 - 1e-9) and (K == 1 or (K - 1) * first < fraction * extent)
    # one step of each of 16 probe states, no validity checks
    assert system.propagations == 16 and system.validity_checks == 0


def test_the_duration_stays_within_the_setups_control_durations():
    """Not reachable within the longest duration: the longest; one below the shortest asked for (or the setup's
    shortest control duration): that one."""
    system, (K, _, _) = _probe(_kinematic_point(durations=(1, 3)), 0.9)
    assert K == 3
    system, (K, _, _) = _probe(_kinematic_point(durations=(4, 40)), 0.05)
    assert K == 4  # 0.05 of the extent is reached after one step
    system, (K, _, _) = _probe(_kinematic_point(), 0.05, shortest=6)
    assert K == 6  # never shorter than asked
    with pytest.raises(InvalidValueError):
        _probe(_kinematic_point(), 0.0)


def test_a_propagator_that_gives_no_finite_state_leaves_the_duration_unlengthened():
    ss, space, cspace = real_vector_setup([(0.0, 1.0), (0.0, 1.0)], 2)

    def propagate(start, control, duration, result):
        result[0], result[1] = math.nan, math.nan

    ss.setStatePropagator(propagate)
    ss.getSpaceInformation().setPropagationStepSize(0.1)
    ss.getSpaceInformation().setMinMaxControlDuration(1, 40)
    ss._keep = [propagate, space, cspace]
    _, (K, first, _) = _probe(ss, 0.25, shortest=5)
    assert K == 5 and math.isnan(first)


def test_the_duration_is_the_systems_not_the_seeds():
    """The probe draws from its own generator: any planner seed gets the same duration."""
    durations = set()
    for seed in (1, 2, 3):
        ss, _ = double_integrator()
        planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(reachable_spread=0.35, seed=seed))
        ss.setPlanner(planner)
        ss.setup()
        durations.add(planner.reach_steps)
    assert len(durations) == 1


def test_a_finer_propagation_step_gets_more_steps_for_the_same_duration_in_seconds():
    """The mechanism: a fixed step count gives the point of ``x' = u`` a 10x shorter reachable set when its
    propagation step is 10x finer; the measured duration is about the same in seconds."""
    seconds = {}
    for step in (0.1, 0.01):
        ss = _kinematic_point(step=step, durations=(1, 100))
        planner = RGRRT(ss.getSpaceInformation(), RGRRTOptions(reachable_spread=2.0))
        ss.setPlanner(planner)
        planner.setup()
        probe = planner.duration_probe
        assert probe is not None and probe["steps"] == planner.reach_steps
        seconds[step] = planner.reach_steps * step
    assert planner.reach_steps > 10  # the step count a fixed default (5) would not reach
    assert abs(seconds[0.1] - seconds[0.01]) <= 0.1 + 1e-12


def test_the_default_duration_is_lengthened_and_an_explicit_one_is_kept():
    """With a 0.01 s step the default's 5 steps move the point of ``x' = u`` about 0.07 of its 0.51 pair
    distance: lengthened to ceil(0.25 * D / (0.01 sqrt 2)) steps; ``reachable_steps = 5`` given: 5."""
    for options, lengthened in ((RGRRTOptions(), True), (RGRRTOptions(reachable_steps=5), False)):
        ss = _kinematic_point(step=0.01, durations=(1, 100))
        planner = RGRRT(ss.getSpaceInformation(), options)
        ss.setPlanner(planner)
        planner.setup()
        if lengthened:
            probe = planner.duration_probe
            assert probe is not None
            assert planner.reach_steps == math.ceil(0.25 * probe["pair distance"] / (0.01 * math.sqrt(2)) - 1e-9) > 5
        else:
            assert planner.duration_probe is None and planner.reach_steps == 5


def test_measured_durations_keep_the_invariants_and_the_probe_is_counted():
    """On the hand-built acrobot: every propagator call is among the planner's propagations (the probe's
    among the first tree's), and the solution path re-propagates through the setup's own propagator."""
    ss, goal = hand_acrobot()
    si = ss.getSpaceInformation()
    planner = RGRRT(si, RGRRTOptions(reachable_spread=0.35, seed=3))
    ss.setPlanner(planner)
    ss.setup()
    probe_calls = int(ss.propagator_calls[0])
    assert probe_calls > 0
    planner.solve(check_budget(400))
    assert int(planner.progress()["propagations"]) == int(ss.propagator_calls[0])
    before = int(ss.propagator_calls[0])
    planner.clear()
    assert int(ss.propagator_calls[0]) == before  # measured once per setup: the new tree knows it
    planner.solve(check_budget(400))
    assert int(planner.progress()["propagations"]) == int(ss.propagator_calls[0]) - before
    from control_setups import read_acrobot

    path = ss.getProblemDefinition().getSolutionPath()
    assert path is not None
    check_path(si, goal, path, read_acrobot, exact_in_goal=False)
    assert isinstance(goal, ob.GoalState)


@pytest.mark.parametrize("kw", [{"reachable_spread": -0.1}, {"reachable_spread": math.inf}, {"reachable_steps": 0}])
def test_duration_options_are_validated(kw):
    with pytest.raises(InvalidValueError):
        RGRRTOptions(**kw)
