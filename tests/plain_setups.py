"""A control setup built with OMPL alone and no module of the package (so a test can see what the package
imports on its own): ``single_integrator(n, m)``, an n-D single integrator with an m-D control box, and
``unit_disc()``, a system whose propagator is defined on the valid states only."""

from __future__ import annotations

import math

from ompl import base as ob
from ompl import control as oc


def _unit_box(n: int, m: int):
    """A SimpleSetup on the state box [-1, 1]^n with the control box [-1, 1]^m; its space and information."""
    space = ob.RealVectorStateSpace(n)
    b = ob.RealVectorBounds(n)
    b.setLow(-1.0)
    b.setHigh(1.0)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, m)
    cb = ob.RealVectorBounds(m)
    cb.setLow(-1.0)
    cb.setHigh(1.0)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    return ss, space, ss.getSpaceInformation()


def single_integrator(n: int, m: int):
    """A user's n-D single integrator with an m-D control box (m >= n: the extra controls do nothing), plain OMPL."""
    ss, space, si = _unit_box(n, m)

    def propagate(s, c, d, r):
        for i in range(n):
            r[i] = s[i] + c[i] * d

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda s: si.satisfiesBounds(s))
    si.setPropagationStepSize(0.05)
    si.setMinMaxControlDuration(1, 10)
    start, goal = space.allocState(), space.allocState()
    for i in range(n):
        start[i], goal[i] = -0.8, 0.8
    ss.setStartAndGoalStates(start, goal, 0.05)
    return ss


def unit_disc():
    """A user's 2-D system whose propagator is defined on the valid states only (the unit disc): the speed
    field sqrt(1 - |x|^2) raises a math domain error outside it."""
    ss, space, si = _unit_box(2, 2)

    def propagate(s, c, d, r):
        speed = math.sqrt(1.0 - s[0] * s[0] - s[1] * s[1])
        r[0] = s[0] + speed * c[0] * d
        r[1] = s[1] + speed * c[1] * d

    ss.setStatePropagator(propagate)
    ss.setStateValidityChecker(lambda s: si.satisfiesBounds(s) and s[0] ** 2 + s[1] ** 2 < 0.95)
    si.setPropagationStepSize(0.05)
    si.setMinMaxControlDuration(1, 10)
    start, goal = space.allocState(), space.allocState()
    start[0], start[1], goal[0], goal[1] = -0.5, 0.0, 0.5, 0.3
    ss.setStartAndGoalStates(start, goal, 0.05)
    return ss
