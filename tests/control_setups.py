"""Helpers of the planner tests: a hand-built OMPL control setup, and a path checker for any setup.

``double_integrator``: a 2-D double integrator built with ``oc.SimpleSetup`` alone (a Python
propagator, a validity checker with a disc obstacle; no package robot or problem), to show a planner
working on any user's setup; ``read_double_integrator`` reads its states. ``check_path``: the
invariants of an ``oc.PathControl`` through the setup's own ``si.propagate`` and ``si.isValid``.
"""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob
from ompl import control as oc


def check_path(si, goal, path, read, exact_in_goal=True):
    """Goal, re-propagation, validity and control bounds of an ``oc.PathControl`` (``read``: state -> array)."""
    cs = si.getControlSpace()
    low, high = np.asarray(cs.getBounds().low), np.asarray(cs.getBounds().high)
    step = si.getPropagationStepSize()
    result = si.allocState()
    tmp_a, tmp_b = si.allocState(), si.allocState()
    m = cs.getDimension()
    for i in range(path.getControlCount()):
        control = path.getControl(i)
        u = np.array([control[k] for k in range(m)])
        assert np.all(u >= low) and np.all(u <= high), u
        steps = path.getControlDuration(i) / step
        k = round(steps)
        assert abs(steps - k) < 1e-9 and si.getMinControlDuration() <= k <= si.getMaxControlDuration()
        si.propagate(path.getState(i), control, k, result)
        assert np.array_equal(read(result), read(path.getState(i + 1))), f"segment {i} does not re-propagate"
        # every intermediate state is valid
        si.copyState(tmp_a, path.getState(i))
        for _ in range(k):
            si.propagate(tmp_a, control, 1, tmp_b)
            assert si.isValid(tmp_b)
            si.copyState(tmp_a, tmp_b)
    for i in range(path.getStateCount()):
        assert si.isValid(path.getState(i))
    if exact_in_goal:
        last = path.getState(path.getStateCount() - 1)
        assert goal.distanceGoal(last) <= goal.getThreshold() + 1e-12


def real_vector_setup(state_bounds, control_dim, control_bound=1.0):
    """``(setup, state space, control space)``: an ``oc.SimpleSetup`` on a bounded real-vector
    state space, controls in ``[-control_bound, control_bound]^control_dim``."""
    space = ob.RealVectorStateSpace(len(state_bounds))
    b = ob.RealVectorBounds(len(state_bounds))
    for i, (lo, hi) in enumerate(state_bounds):
        b.setLow(i, lo)
        b.setHigh(i, hi)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, control_dim)
    cb = ob.RealVectorBounds(control_dim)
    cb.setLow(-control_bound)
    cb.setHigh(control_bound)
    cspace.setBounds(cb)
    return oc.SimpleSetup(cspace), space, cspace


def read_double_integrator(state):
    """The double integrator's state ``(x, y, vx, vy)`` as an array."""
    return np.array([state[i] for i in range(4)])


def double_integrator(speed_limit=math.inf):
    """A 2-D double integrator (x, y, vx, vy) with a Python propagator and a disc obstacle."""
    ss, space, cspace = real_vector_setup([(0.0, 1.0), (0.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)], 2)
    si = ss.getSpaceInformation()

    def propagate(start, control, duration, result):
        ax, ay = control[0], control[1]
        for i, a in ((0, ax), (1, ay)):
            p, v = start[i], start[i + 2]
            result[i] = p + v * duration + 0.5 * a * duration * duration
            result[i + 2] = v + a * duration

    def valid(state):
        x, y = state[0], state[1]
        speed_ok = abs(state[2]) <= speed_limit and abs(state[3]) <= speed_limit
        return si.satisfiesBounds(state) and speed_ok and (x - 0.5) ** 2 + (y - 0.5) ** 2 > 0.2**2

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(valid)
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 5)
    start = space.allocState()
    for i, v in enumerate([0.1, 0.1, 0.0, 0.0]):
        start[i] = v
    goal_state = space.allocState()
    for i, v in enumerate([0.9, 0.9, 0.0, 0.0]):
        goal_state[i] = v
    goal = ob.GoalState(si)
    goal.setState(goal_state)
    goal.setThreshold(0.1)
    ss.setStartState(start)
    ss.setGoal(goal)
    ss._keep = [propagate, valid, start, goal_state, goal, space, cspace]  # the bindings keep no references
    return ss, goal
