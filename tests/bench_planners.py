"""A test-only Python planner for the benchmark tests, loaded as a config plugin.

``testtree`` grows a random tree (a uniformly chosen node, a random control, a random duration)
on any ``oc.SpaceInformation`` through :class:`~ompl_taskspace.planners.base.PlannerBase`, and
misbehaves on request, for the run whose seed is given:

* ``crash_seed``: raises inside ``solve`` (the base class turns it into status Crash);
* ``abort_seed``: ``os.abort()`` (the process dies with SIGABRT);
* ``hog_seed`` + ``hog_mb``: allocates ``hog_mb`` MB at once (over the memory limit);
* ``spike_seed`` + ``spike_mb``: allocates ``spike_mb`` MB, waits until the termination condition
  says stop (OMPL's benchmark stops a planner whose memory grew beyond the limit), frees it and
  returns a timeout: a run over the memory limit that looks like a timeout when it returns;
* ``hang_seed``: ignores its termination condition and never returns (the runner's ``kill_after``
  watchdog, or the worker's own guards, must end it).

It stops at its first exact solution, so with a fixed seed its tree is the same every time.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob

from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry import PlannerSpec, register_planner
from ompl_taskspace.planners.base import PlannerBase


@dataclass(frozen=True)
class TreeOptions:
    goal_bias: float = 0.0
    crash_seed: int = -1
    abort_seed: int = -1
    hog_seed: int = -1
    hog_mb: float = 0.0
    spike_seed: int = -1
    spike_mb: float = 0.0
    hang_seed: int = -1


class RandomTree(PlannerBase):
    """Random tree: extend a uniformly chosen node with a random control for a random duration."""

    def __init__(self, si: Any, options: TreeOptions | None = None) -> None:
        super().__init__(si, "RandomTree", options or TreeOptions())

    def _setup(self) -> None:
        self._clear()

    def _clear(self) -> None:
        self.states: list[np.ndarray] = []
        self.parents: list[int] = []
        self.controls: list[np.ndarray] = []
        self.steps: list[int] = []

    def _solve(self, ptc: Any) -> Any:
        o = self.options
        if self.seed == o.crash_seed:
            raise RuntimeError("testtree: crash requested for this seed")
        if self.seed == o.abort_seed:
            os.abort()
        if self.seed == o.hog_seed:
            self._hog = np.ones(int(o.hog_mb * 2**20 / 8))
        if self.seed == o.hang_seed:
            while True:
                time.sleep(0.01)
        if self.seed == o.spike_seed:
            spike = np.ones(int(o.spike_mb * 2**20 / 8))
            while not ptc():
                spike[::512] += 1.0
            del spike
            return ob.PlannerStatus(ob.PlannerStatus.TIMEOUT)
        sysm = self.system
        assert sysm is not None
        for x in self.new_start_states():
            self.states.append(x)
            self.parents.append(-1)
            self.controls.append(np.zeros(sysm.control_dim))
            self.steps.append(0)
        if not self.states:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        dist = self.goal_distance_fn()
        threshold = self.getProblemDefinition().getGoal().getThreshold()
        best, best_d = 0, dist(self.states[0])
        while not ptc():
            self.stats["iterations"] += 1
            i = int(self.rng.integers(len(self.states)))
            u = sysm.sample_control(self.rng)
            k = int(self.rng.integers(sysm.min_steps, sysm.max_steps + 1))
            x = self.states[i]
            ok = True
            for _ in range(k):
                x = sysm.propagate(x, u)
                if not sysm.is_valid(x):
                    ok = False
                    break
            if not ok:
                continue
            self.states.append(x)
            self.parents.append(i)
            self.controls.append(u)
            self.steps.append(k)
            self.stats["graph states"] = len(self.states)
            self.stats["graph motions"] = len(self.states) - 1
            d = dist(x)
            if d < best_d:
                best, best_d = len(self.states) - 1, d
            if d <= threshold:
                self._add_path(best, False, 0.0)
                return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
        self._add_path(best, True, best_d)
        return ob.PlannerStatus(ob.PlannerStatus.APPROXIMATE_SOLUTION)

    def _add_path(self, node: int, approximate: bool, difference: float) -> None:
        chain = []
        while node >= 0:
            chain.append(node)
            node = self.parents[node]
        chain.reverse()
        states = [self.states[n] for n in chain]
        self.add_solution(
            states, [self.controls[n] for n in chain[1:]], [self.steps[n] for n in chain[1:]], approximate, difference
        )


SPEC = register_planner(
    PlannerSpec(
        "testtree",
        "test-only random tree (Python), with requested crashes",
        lambda setup, v: RandomTree(setup.getSpaceInformation(), TreeOptions(**v)),
        (
            Param("goal_bias", "float", 0.0, "unused", low=0.0, high=1.0),
            Param("crash_seed", "int", -1, "raise in solve on the run with this seed"),
            Param("abort_seed", "int", -1, "os.abort() on the run with this seed"),
            Param("hog_seed", "int", -1, "allocate hog_mb MB on the run with this seed"),
            Param("hog_mb", "float", 0.0, "MB to allocate", low=0.0),
            Param("spike_seed", "int", -1, "allocate spike_mb MB until told to stop, free it, time out"),
            Param("spike_mb", "float", 0.0, "MB to allocate for the spike", low=0.0),
            Param("hang_seed", "int", -1, "never return on the run with this seed"),
        ),
        python=True,
    )
)
