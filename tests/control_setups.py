"""Helpers of the planner tests: a hand-built OMPL control setup, and a path checker for any setup.

``double_integrator``: a 2-D double integrator built with ``oc.SimpleSetup`` alone (a Python
propagator, a validity checker with a disc obstacle; no package robot or problem), to show a planner
working on any user's setup; ``read_double_integrator`` reads its states. ``hand_acrobot``: an
acrobot of other masses and lengths than Spong's, built the same way (own RK4 propagator);
``read_acrobot`` reads its states. ``three_link_arm``: a 3-link arm with joint-velocity controls, a disc
obstacle and the hand as a ``FunctionTaskSpace`` (``arm_fk``), with ``EndEffectorDisc``, a user's own
goal region on it. ``check_path``: the invariants of an ``oc.PathControl`` through
the setup's own ``si.propagate`` and ``si.isValid``.
"""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob
from ompl import control as oc

from ompl_taskspace.spaces.conversions import Buffer
from ompl_taskspace.spaces.task_space import FunctionTaskSpace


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


def hand_acrobot(m=(1.3, 0.7), lengths=(0.8, 1.3), torque=4.0, damping=0.05, step=0.05, substeps=5, durations=(1, 10)):
    """An acrobot built with ``oc.SimpleSetup`` alone, as a user would: point masses at the link ends
    (not Spong's masses and lengths), elbow torque ``<= torque`` [N m], viscous ``damping`` [N m s/rad],
    an own RK4 propagator (``substeps`` per propagation step); state ``(q1, q2, v1, v2)`` on
    SO2 x SO2 x R^2 with q = 0 hanging, goal upright at rest, OMPL's unweighted compound distance.

    Returns ``(setup, goal)``; ``setup.propagator_calls[0]`` counts the propagator's calls (OMPL
    propagates a control one step per call); ``read_acrobot`` reads its states.
    """
    g = 9.81
    m1, m2 = m
    l1, l2 = lengths
    space = ob.CompoundStateSpace()
    space.addSubspace(ob.SO2StateSpace(), 1.0)
    space.addSubspace(ob.SO2StateSpace(), 1.0)
    vel = ob.RealVectorStateSpace(2)
    vb = ob.RealVectorBounds(2)
    vb.setLow(0, -8.0)
    vb.setHigh(0, 8.0)
    vb.setLow(1, -12.0)
    vb.setHigh(1, 12.0)
    vel.setBounds(vb)
    space.addSubspace(vel, 1.0)
    cspace = oc.RealVectorControlSpace(space, 1)
    cb = ob.RealVectorBounds(1)
    cb.setLow(-torque)
    cb.setHigh(torque)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()

    def accel(q1, q2, v1, v2, u):
        c2, s2 = math.cos(q2), math.sin(q2)
        a = m1 * l1 * l1 + m2 * (l1 * l1 + l2 * l2 + 2 * l1 * l2 * c2)
        b = m2 * (l2 * l2 + l1 * l2 * c2)
        d = m2 * l2 * l2
        h = m2 * l1 * l2 * s2
        g1 = (m1 + m2) * g * l1 * math.sin(q1) + m2 * g * l2 * math.sin(q1 + q2)
        g2 = m2 * g * l2 * math.sin(q1 + q2)
        r1 = h * (2 * v1 * v2 + v2 * v2) - g1 - damping * v1
        r2 = -h * v1 * v1 - g2 - damping * v2 + u
        det = a * d - b * b
        return (d * r1 - b * r2) / det, (a * r2 - b * r1) / det

    calls = [0]

    def propagate(start, control, duration, result):
        calls[0] += 1
        x = [start[0].value, start[1].value, start[2][0], start[2][1]]
        u = control[0]
        n = max(1, round(duration / step * substeps))
        h = duration / n
        for _ in range(n):
            k1 = (x[2], x[3], *accel(*x, u))
            y = [x[i] + 0.5 * h * k1[i] for i in range(4)]
            k2 = (y[2], y[3], *accel(*y, u))
            y = [x[i] + 0.5 * h * k2[i] for i in range(4)]
            k3 = (y[2], y[3], *accel(*y, u))
            y = [x[i] + h * k3[i] for i in range(4)]
            k4 = (y[2], y[3], *accel(*y, u))
            x = [x[i] + h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(4)]
        result[0].value = (x[0] + math.pi) % (2 * math.pi) - math.pi
        result[1].value = (x[1] + math.pi) % (2 * math.pi) - math.pi
        result[2][0] = x[2]
        result[2][1] = x[3]

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda state: si.satisfiesBounds(state))
    si.setPropagationStepSize(step)
    si.setMinMaxControlDuration(*durations)
    start = space.allocState()
    goal_state = space.allocState()
    for s, values in ((start, (0.0, 0.0, 0.0, 0.0)), (goal_state, (math.pi, 0.0, 0.0, 0.0))):
        s[0].value, s[1].value = values[0], values[1]
        s[2][0], s[2][1] = values[2], values[3]
    goal = ob.GoalState(si)
    goal.setState(goal_state)
    goal.setThreshold(0.5)
    ss.setStartState(start)
    ss.setGoal(goal)
    ss._keep = [propagate, accel, start, goal_state, goal, space, cspace, vel]
    ss.propagator_calls = calls  # [calls of the propagator] (one per propagation step)
    return ss, goal


def read_acrobot(state):
    """The hand-built acrobot's state ``(q1, q2, v1, v2)`` as an array."""
    return np.array([state[0].value, state[1].value, state[2][0], state[2][1]])


# ---------------------------------------------------------------------------- a 3-link arm built by hand
#: link lengths of :func:`three_link_arm` [m]
ARM_LENGTHS = np.array([0.4, 0.3, 0.3])


def arm_fk(x):
    """The end effector of :func:`three_link_arm` in the plane [m]."""
    phi = np.cumsum(x[:3])
    return np.array([(ARM_LENGTHS * np.cos(phi)).sum(), (ARM_LENGTHS * np.sin(phi)).sum()])


class EndEffectorDisc(ob.GoalRegion):
    """A user's own goal: the end effector within ``radius`` of ``point``; no package goal class,
    nothing a planner could read a goal point from."""

    def __init__(self, si, fk, point, radius):
        super().__init__(si)
        self.fk, self.point = fk, np.asarray(point, dtype=float)
        self.buf = Buffer(si.getStateSpace())
        self.setThreshold(radius)

    def distanceGoal(self, state):  # noqa: N802 (OMPL's name)
        return float(np.linalg.norm(self.fk(self.buf.read(state)) - self.point))


def three_link_arm():
    """``(setup, si, task space)``: a 3-link arm built with plain OMPL as a user would (joint
    velocities in [-1, 1], its own propagator, a disc obstacle at (0, 0.75) of radius 0.15, 0.1 s
    steps, 1-4 steps per control, start (0.2, 0, 0)) and the hand as a ``FunctionTaskSpace``
    (Jacobian by differences); no goal is set."""
    ss, space, cspace = real_vector_setup([(-math.pi, math.pi)] * 3, 3)
    sbuf, rbuf, cbuf, vbuf = Buffer(space), Buffer(space), Buffer(cspace), Buffer(space)
    obstacle, obstacle_r = np.array([0.0, 0.75]), 0.15

    def propagate(start, control, duration, result):
        rbuf.write(sbuf.read(start) + duration * cbuf.read(control), result)

    def is_valid(state):
        if not space.satisfiesBounds(state):
            return False
        phi = np.cumsum(vbuf.read(state))
        pts = np.cumsum(np.stack([ARM_LENGTHS * np.cos(phi), ARM_LENGTHS * np.sin(phi)], 1), 0)
        joints = np.vstack([np.zeros(2), pts])
        samples = np.concatenate([np.linspace(joints[i], joints[i + 1], 8) for i in range(3)])
        return bool(np.min(np.linalg.norm(samples - obstacle, axis=1)) > obstacle_r)

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(is_valid)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(0.1)
    si.setMinMaxControlDuration(1, 4)
    start = space.allocState()
    sbuf.write(np.array([0.2, 0.0, 0.0]), start)
    ss.setStartState(start)
    task = FunctionTaskSpace(arm_fk, [-1.0, -1.0], [1.0, 1.0], n_q=3, name="hand")
    ss._keep = [propagate, is_valid, start, space, cspace]  # the bindings keep no references
    return ss, si, task
