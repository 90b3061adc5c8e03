"""A control setup built with OMPL alone and no module of the package (so a test can see what the package
imports on its own): ``single_integrator(n, m)``, an n-D single integrator with an m-D control box."""

from __future__ import annotations

from ompl import base as ob
from ompl import control as oc


def single_integrator(n: int, m: int):
    """A user's n-D single integrator with an m-D control box (m >= n: the extra controls do nothing), plain OMPL."""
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
    si = ss.getSpaceInformation()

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
