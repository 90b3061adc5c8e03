"""The crawl of :mod:`~ompl_taskspace.locomotion.quadruped.crawl` on any quadruped (:mod:`.quadrupeds`).

:func:`crawl_terrain` makes a terrain scaled to the robot and :func:`run_crawl` executes the
crawl on it and summarises it (:class:`CrawlSummary`): the ``ompl-taskspace crawl`` command and
``benchmarks/quadruped_redundancy.py`` both call it.

Scaling with ``s = L / 0.187 m`` (the robot's leg length over LittleDog's): the gait by
:meth:`~ompl_taskspace.locomotion.quadruped.crawl.CrawlOptions.for_robot`; the terrain is
``1.0 s x 0.5 s`` m of blocks of side ``0.05 s`` starting ``0.3 s`` behind and ``0.25 s`` to the
right of the standing COM; ``rough`` blocks are :meth:`BlockTerrain.random` with heights up to
``0.4 L`` (the thesis's tallest blocks, 40 % of the leg length), two smoothing passes, and flat
ground up to ``0.15 s`` ahead of the COM (where the robot stands at the start). For LittleDog
(``s = 1``) these are the terrains of the ch. 3 experiment.

A fall is a result, not an error: the crawl *succeeds* when it ran every cycle, the ZMP stayed
inside the support polygon (margin > 0) and no collision was found; otherwise
:attr:`CrawlSummary.failure` says which of these failed first.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_taskspace.controllers.quadruped import QuadrupedController
from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.locomotion.quadruped.block_terrain import BlockTerrain
from ompl_taskspace.locomotion.quadruped.crawl import CrawlOptions, CrawlResult, execute_crawl
from ompl_taskspace.locomotion.quadruped.quadrupeds import Quadruped
from ompl_taskspace.robots.littledog import LEG_LENGTH as LITTLEDOG_LEG_LENGTH

#: The terrain kinds of :func:`crawl_terrain`.
TERRAINS = ("flat", "rough")
#: Rough terrain: tallest block over the leg length, and smoothing passes.
ROUGH_HEIGHT, SMOOTHING = 0.4, 2


def scale(quadruped: Quadruped) -> float:
    """``s = L / L_LittleDog``."""
    return quadruped.leg_length / LITTLEDOG_LEG_LENGTH


def crawl_terrain(quadruped: Quadruped, kind: str, seed: int = 0) -> BlockTerrain:
    """A ``flat`` or ``rough`` block terrain scaled to the robot (module docstring).

    Raises:
        UnknownNameError: ``kind`` is not one of :data:`TERRAINS`.
    """
    if kind not in TERRAINS:
        raise UnknownNameError("terrain", kind, TERRAINS, where="crawl")
    s = scale(quadruped)
    ctl = QuadrupedController(quadruped.robot, quadruped.foot_frames, joint_guess=quadruped.joint_guess)
    cx, cy = (float(v) for v in ctl.com(quadruped.standing)[:2])
    size, block = (1.0 * s, 0.5 * s), 0.05 * s
    origin = (cx - 0.3 * s, cy - 0.25 * s)
    if kind == "flat":
        return BlockTerrain.flat(size, origin, block)
    return BlockTerrain.random(
        np.random.default_rng(seed),
        size=size,
        block_size=block,
        max_height=ROUGH_HEIGHT * quadruped.leg_length,
        origin=origin,
        smoothing=SMOOTHING,
        flat_until=cx + 0.15 * s,
    )


@dataclass(frozen=True)
class CrawlSummary:
    """What one crawl did (lengths [m], times [s]).

    Attributes:
        robot: Robot name; terrain: ``flat`` or ``rough``; seed: the rough terrain's seed.
        success: Every cycle ran, ZMP margin > 0 throughout, no collision.
        failure: The first failed condition (empty on success).
        cycles: Cycles asked for; distance: COM advance along x.
        min_zmp_margin: Smallest ZMP margin in the support polygon (negative: the ZMP left it).
        max_tracking_error: Largest COM or swing-foot tracking error.
        collisions, checks: Samples with a robot-terrain contact, samples checked.
        motion_time: Duration of the executed motion; seconds: wall time of the computation.
        collision_ms: Mean wall time of one robot-terrain check [ms].
        max_block: Tallest block of the terrain.
    """

    robot: str
    terrain: str
    seed: int
    success: bool
    failure: str
    cycles: int
    distance: float
    min_zmp_margin: float
    max_tracking_error: float
    collisions: int
    checks: int
    motion_time: float
    seconds: float
    collision_ms: float
    max_block: float

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def text(self) -> str:
        """A few lines for the command line."""
        status = "yes" if self.success else f"no ({self.failure})"
        where = "flat" if self.terrain == "flat" else f"rough (seed {self.seed}, blocks up to {self.max_block:.3f} m)"
        return "\n".join(
            [
                f"robot: {self.robot}   terrain: {where}   cycles: {self.cycles}",
                f"success: {status}",
                f"distance walked: {self.distance:.3f} m in {self.motion_time:.2f} s of motion",
                f"min ZMP margin: {1e3 * self.min_zmp_margin:.1f} mm",
                f"max tracking error: {1e3 * self.max_tracking_error:.2f} mm",
                f"collisions: {self.collisions} of {self.checks} checked samples "
                f"({self.collision_ms:.2f} ms per check)",
                f"time: {self.seconds:.1f} s",
            ]
        )


def run_crawl(
    quadruped: Quadruped,
    terrain: BlockTerrain,
    *,
    kind: str = "flat",
    seed: int = 0,
    cycles: int = 2,
    options: CrawlOptions | None = None,
) -> tuple[CrawlSummary, CrawlResult]:
    """Execute the scaled crawl on ``terrain`` from the robot's standing posture; a fall is reported.

    The standing posture stands on flat ground at ``z = 0``: the terrain must be flat under the
    start footholds (as the start area of :func:`crawl_terrain` is).

    Args:
        quadruped: The robot.
        terrain: The terrain (e.g. from :func:`crawl_terrain`).
        kind, seed: What the terrain is (for the summary).
        cycles: Gait cycles (ignored when ``options`` is given).
        options: Gait parameters (default: :meth:`CrawlOptions.for_robot` with ``cycles``).

    Raises:
        InvalidValueError: ``cycles`` below 1.
    """
    if options is None:
        if not isinstance(cycles, int) or cycles < 1:
            raise InvalidValueError("cycles", cycles, "a positive integer", where="crawl")
        ctl = QuadrupedController(quadruped.robot, quadruped.foot_frames, joint_guess=quadruped.joint_guess)
        h0 = float(ctl.com(quadruped.standing)[2])
        options = CrawlOptions.for_robot(quadruped.leg_length, h0, cycles=cycles)
    q0 = quadruped.standing.copy()
    t0 = time.perf_counter()
    res = execute_crawl(
        quadruped.robot,
        quadruped.foot_frames,
        terrain,
        q0,
        options,
        foot_radius=quadruped.foot_radius,
        joint_guess=quadruped.joint_guess,
        stop_on_loss=True,
    )
    seconds = time.perf_counter() - t0
    margin = float(res.margin.min()) if len(res.margin) else -math.inf
    if res.failure:
        failure = res.failure.removeprefix("crawl: ")
    elif margin <= 0:
        k = int(np.argmin(res.margin))
        if math.isfinite(margin):
            failure = f"the ZMP left the support polygon at t = {res.times[k]:.2f} s (margin {1e3 * margin:.1f} mm)"
        else:  # no vertical support force there: the ZMP is not defined
            failure = f"the feet bore no weight at t = {res.times[k]:.2f} s: the ZMP is not defined (the robot fell)"
    elif res.collisions:
        failure = f"collision with the terrain at {res.collisions} of {res.checks} checked samples"
    else:
        failure = ""
    summary = CrawlSummary(
        robot=quadruped.name,
        terrain=kind,
        seed=int(seed),
        success=not failure,
        failure=failure,
        cycles=options.cycles,
        distance=float(res.com[-1, 0] - res.com[0, 0]) if len(res.com) else 0.0,
        min_zmp_margin=margin,
        max_tracking_error=res.max_tracking_error,
        collisions=res.collisions,
        checks=res.checks,
        motion_time=float(res.times[-1]) if len(res.times) else 0.0,
        seconds=seconds,
        collision_ms=1e3 * res.collision_seconds / max(1, res.collision_calls),
        max_block=float(terrain.heights.max()),
    )
    return summary, res
