"""OMPL's own control planners by name, as bound in ompl 2.0.1.

* ``rrt`` (``oc.RRT``): parameters ``goal_bias``, ``intermediate_states``;
* ``kpiece`` (``oc.KPIECE1``) and ``est`` (``oc.EST``): use the setup's default projection
  (the problem's task space); the bindings expose none of their parameter setters (``params()``
  cannot be converted either). What can be set is the grid they discretise the projection into:
  ``cell_scale`` multiplies the default projection's cell sizes as the setup registered them
  (1, the default, keeps them; the package's task-space projection has 1/20 of the task-space
  bounds per axis). KPIECE1 keeps one exterior/interior cell list on that grid and EST picks a
  cell, then a motion in it, so the cell size sets how finely each separates the tree's states.
* ``est``'s ``range``: OMPL's control EST grows its tree toward a valid state that the space
  information's valid-state sampler draws near a tree state (``sampleNear(state, near, range)``),
  with a range of a fifth of the state space's extent (12.6 rad for 100 joints in [-pi, pi]),
  and ``setRange`` is not bound. Hardly any such state of a long arm is valid, and each failed
  draw costs the sampler's attempts in validity checks: on the development scene 0 of
  ``arm-scene`` at N = 100, EST made 1 node and 0 propagations in 5 s. With ``range > 0`` the
  builder installs :class:`NearValidStateSampler` on the setup's space information, which draws
  ``sampleNear`` states uniformly in the ball of radius ``min(range, distance)`` around the tree
  state (in the state coordinates; angles wrapped by the space), so EST's range is ``range``.

``oc.SST`` and ``oc.PDST`` cannot be constructed from Python in ompl 2.0.1, so they are not here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from ompl import base as ob
from ompl import control as oc
from ompl import util as ou

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec
from ompl_taskspace.spaces.conversions import Buffer

#: attempts of one ``sampleNear`` call of :class:`NearValidStateSampler` (OMPL's uniform sampler makes 100)
NEAR_ATTEMPTS = 10
#: EST's default range [state distance; rad for a joint-space arm], chosen on development scenes
EST_RANGE = 0.5


def scale_cell_sizes(setup: Any, scale: float) -> None:
    """Set the default projection's cell sizes to ``scale`` times those the setup registered it with.

    The cell sizes found on the first call are kept on the setup (``_base_cell_sizes``), so a
    planner built again on the same setup scales the registered sizes, not the last scaled ones.
    ``scale = 1`` on a setup never scaled touches nothing (a hand-built setup without a default
    projection gets one from OMPL's setup as before).

    Args:
        setup: The ``oc.SimpleSetup`` whose state space has a default projection.
        scale: Factor on every axis's cell size [-], > 0.

    Raises:
        InvalidValueError: ``scale != 1`` and the state space has no default projection.
    """
    base = getattr(setup, "_base_cell_sizes", None)
    if base is None and scale == 1.0:
        return
    space = setup.getStateSpace()
    if not space.hasDefaultProjection():
        raise InvalidValueError(
            "cell_scale", scale, "1 on this setup: its state space has no default projection whose cells to scale"
        )
    projection = space.getDefaultProjection()
    if base is None:
        base = [float(c) for c in projection.getCellSizes()]
        setup._base_cell_sizes = base
    for k, size in enumerate(base):
        projection.setCellSizes(k, size * scale)


def _cell_scale_param() -> Param:
    return Param(
        "cell_scale",
        "float",
        1.0,
        "factor on the default projection's cell sizes (1: the projection's own grid)",
        low=1e-6,
    )


class NearValidStateSampler(ob.ValidStateSampler):
    """A valid-state sampler whose ``sampleNear`` stays within ``radius`` of the given state.

    ``sample`` is OMPL's uniform valid-state sampler. ``sampleNear(state, near, distance)`` draws
    up to :data:`NEAR_ATTEMPTS` states uniformly in the ball of radius ``min(radius, distance)``
    around ``near`` in the state's coordinates (direction uniform on the sphere, radius
    ``r u^(1/n)``), lets the space enforce its bounds (angles wrap), and returns the first valid
    one. The random numbers come from a generator seeded by OMPL's RNG, so one
    ``RNG.setSeed`` repeats the draws.

    Args:
        si: The space information (its validity checker decides).
        radius: The largest distance of a near sample [state coordinates], > 0.
    """

    def __init__(self, si: Any, radius: float) -> None:
        super().__init__(si)
        self._si = si
        self._space = si.getStateSpace()
        self._uniform = ob.UniformValidStateSampler(si)
        self._buf = Buffer(self._space)
        self._near = Buffer(self._space)
        self._dim = int(self._buf.size)
        self.radius = float(radius)
        self._rng = np.random.default_rng(int(ou.RNG().uniformInt(0, 2**31 - 1)))

    def sample(self, state: Any) -> bool:  # noqa: D102 (OMPL's method)
        return bool(self._uniform.sample(state))

    def sampleNear(self, state: Any, near: Any, distance: float) -> bool:  # noqa: D102, N802 (OMPL's method)
        r = min(self.radius, float(distance))
        centre = self._near.read(near).copy()
        rng = self._rng
        for _ in range(NEAR_ATTEMPTS):
            step = rng.normal(size=self._dim)
            step *= r * rng.random() ** (1.0 / self._dim) / (np.linalg.norm(step) or 1.0)
            self._buf.write(centre + step, state)
            self._space.enforceBounds(state)
            if self._si.isValid(state):
                return True
        return False


def _rrt(setup: Any, v: dict[str, Any]) -> Any:
    planner = oc.RRT(setup.getSpaceInformation())
    if "goal_bias" in v:
        planner.setGoalBias(v["goal_bias"])
    if "intermediate_states" in v:
        planner.setIntermediateStates(v["intermediate_states"])
    return planner


RRT = PlannerSpec(
    "rrt",
    "OMPL control::RRT (C++), in the full state space",
    _rrt,
    (
        Param("goal_bias", "float", 0.05, "probability of sampling the goal", low=0.0, high=1.0),
        Param("intermediate_states", "bool", False, "add the intermediate states of each motion to the tree"),
    ),
)


def _kpiece(setup: Any, v: dict[str, Any]) -> Any:
    scale_cell_sizes(setup, v.get("cell_scale", 1.0))
    return oc.KPIECE1(setup.getSpaceInformation())


KPIECE = PlannerSpec(
    "kpiece",
    "OMPL control::KPIECE1 (C++), on the task-space projection",
    _kpiece,
    (_cell_scale_param(),),
)


def _est(setup: Any, v: dict[str, Any]) -> Any:
    si = setup.getSpaceInformation()
    radius = v.get("range", EST_RANGE)
    if radius > 0:
        samplers: list[NearValidStateSampler] = []  # kept alive with the setup

        def allocate(si_: Any) -> NearValidStateSampler:
            sampler = NearValidStateSampler(si_, radius)
            samplers.append(sampler)
            return sampler

        si.setValidStateSamplerAllocator(allocate)
        setup._near_samplers = samplers
    scale_cell_sizes(setup, v.get("cell_scale", 1.0))
    return oc.EST(si)


EST = PlannerSpec(
    "est",
    "OMPL control::EST (C++), on the task-space projection",
    _est,
    (
        Param(
            "range",
            "float",
            EST_RANGE,
            "largest state distance of the states EST grows toward, near a tree state [rad] (0: OMPL's own)",
            low=0.0,
        ),
        _cell_scale_param(),
    ),
)
#: OMPL's planners, in the order they are registered
SPECS = (RRT, KPIECE, EST)
