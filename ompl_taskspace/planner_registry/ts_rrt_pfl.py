"""``tsrrt_pfl``: :class:`~ompl_taskspace.planners.ts_rrt_pfl.KinodynamicTSRRT` with the swing-up controller.

The builder reads the problem behind the setup: its task space (the phase of the polar centre of
mass, :class:`~ompl_taskspace.spaces.phase_task_space.PhaseTaskSpace`), its robot (a chain with a
passive joint), its torque-controlled dynamics and torque bounds, its propagation step and, for
the LQR capture, its state goal. From them it makes the PFL steering controller
(:func:`~ompl_taskspace.planners.ts_rrt_pfl.make_swingup_controller`), the optional approach
controller and capture, and the plan-margin function.

The extensions are TS-RRT's with four of its options fixed: no task-space step
(``task_step = None``: the steering's horizon, not a step length, sets how far a command goes
toward the sample), no dynamic domain, no progress test (a dynamic state changes while its
task value barely moves) and no posture moves (``posture_step = 0``: a kinematic null-space step
means nothing to a swinging chain). An extension ends within ``arrival_tolerance = 1`` of its sample, in the
phase's units, or after ``max_extension_steps`` propagation steps.

**Rate bound** (``max_state_rate``, off by default): by default (``rate_joints = held``, since issue 34's
round 7; ``unsteered`` before) it bounds the joints the shape task holds straight. ``unsteered`` bounds every
joint but the hip, the joint through which the PFL steers the COM angle: the hip's
rate is what the steering asks of it, about the COM rate over ``Hbar``, which follows from each
arm's masses and lengths and not from the bound a setting was chosen at. On
``passive-arm-family`` development member 1 at N = 5 (docs/experiments.md E3) a bound of 12 rad/s
on every joint held the hip at the bound: of the 2551 tree states with a joint above 11 rad/s, 2430
had the hip's as their largest rate, and the best goal distance after 30000 planner calls was 2.874
(``benchmarks/pfl_family_rate_joints.py``). ``held`` bounds the held joints alone (not the passive base),
``all`` every joint. The passive base's rate is the swing's: on development members at N = 10 with torque
to spare, the default's bound on it ended most extensions near the bottom, and ``held`` let those runs leave
it (``benchmarks/pfl_family_passive_rate.py``; docs/experiments.md E3, round 4). Alone it was no clear win: on
development seeds 7-10 at 30000 planner calls it solved more member runs than ``unsteered`` at N = 5 and 10 but
not clearly (paired, runs solved by one choice only: 7 against 3 and 5 against 3), and the uniform arm fewer
(E3, round 4b). With the goal capture it is the default: the runs it takes away from the bottom are the ones
the capture then brings into the goal (E3, round 7).

**Energy bound** (``energy_margin``, off by default): an extension ends before a state whose mechanical energy
(the PFL model's: Pinocchio's kinetic plus potential energy) exceeds the goal state's by more than
``energy_margin`` times the energy the swing-up gains from the start (``planners/ts_rrt_pfl.py``, "Energy
bound"): a bound on the swing by the energy it carries, not by the rate of its passive base. Not the default,
no clear win: on development members at N = 5, 30000 planner calls, it solved 12 and 14 of 30 runs at margins
0.25 and 0.5 against the default's 11 and ``held``'s 15 (``benchmarks/pfl_family_energy.py``;
docs/experiments.md E3, round 6).

**Goal capture rollouts** (``capture_time``, default 0.1 s; 0: off; ``capture_radius``): after each extension, the
node it added within ``capture_radius`` goal radii of the goal with the least LQR cost starts a rollout of
the saturated finite-horizon discrete LQR that minimises the goal distance ``capture_time`` ahead, linearized
about the goal state by finite differences of the problem's own propagator, kept in the tree as ordinary
edges up to its state nearest the goal
(``planners/ts_rrt_pfl.py``, "Goal capture rollouts"): the step from near the goal into it, in the coordinates
the task-space steering leaves alone. Unlike ``capture_cost`` (the steering's own LQR takeover within its
basin, toward any sample) it is the planner's, from the propagator alone. The default since issue 34's round 7:
on development members of ``passive-arm-family`` (30000 planner calls, seeds 5-10, paired run by run) with
``rate_joints = held`` it solved 28 of 30 runs at N = 5 and 25 of 30 at N = 10, against 11 and 8 with the
defaults before it (``benchmarks/pfl_family_capture.py``; docs/experiments.md E3, round 7). ``capture_rate_weight``
(off by default) makes the rollouts' LQR pay for the rates ``max_state_rate`` bounds on the way: on development
members at N = 20 the rollouts that ended at the rate bound went from 33 to 0 (round 10; the N = 20 evaluation
config sets it).

**Torque budget** (``torque_ratio``, off by default): the steering's PFL computes its torques within
``torque_ratio`` times the chain's own holding torque (the largest static torque that holds the
straight chain out horizontally, from the model's gravity torques), cut from the robot's bounds:
the settings of a swing-up are chosen at some torque authority relative to the arm's weight, and
the exact PFL of an arm with torque to spare pumps the swing less than the saturated PFL the
settings were chosen with (``planners/ts_rrt_pfl.py``, "Torque budget"; docs/experiments.md E3).
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

from ompl_taskspace.controllers.lqr import EquilibriumLQR
from ompl_taskspace.controllers.pfl import RANK_POLICIES, SATURATION_POLICIES
from ompl_taskspace.core.exceptions import PlannerError
from ompl_taskspace.core.params import Param
from ompl_taskspace.planner_registry.spec import PlannerSpec
from ompl_taskspace.planners.ts_rrt import TSRRTOptions
from ompl_taskspace.planners.ts_rrt_pfl import (
    KinodynamicTSRRT,
    SwingUpOptions,
    energy_cap,
    make_swingup_controller,
    plan_margins,
)
from ompl_taskspace.setup import numpy_validity
from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace

#: which joints ``max_state_rate`` bounds (module docstring)
RATE_JOINTS = ("unsteered", "held", "all")
#: planner parameters: TS-RRT's that apply, then the swing-up controller's
_TSRRT_PARAMS = ("goal_bias", "max_extension_steps", "config_fraction", "seed")
#: the fixed TS-RRT options of the extensions (module docstring)
_EXTENSION_OPTIONS: dict[str, Any] = {
    "task_step": None,
    "arrival_tolerance": 1.0,
    "domain_radius": 0.0,
    "min_progress": 0.0,
    "posture_step": 0.0,
}
_PARAMS: tuple[Param, ...] = (
    Param("goal_bias", "float", 0.1, "probability of sampling the goal", low=0.0, high=1.0),
    Param("max_extension_steps", "int", 750, "most propagation steps per extension", low=1),
    Param("node_every", "int", 10, "propagation steps between search nodes of an extension", low=1),
    Param("config_fraction", "float", 0.0, "probability of a random-control state-space iteration", low=0.0, high=1.0),
    Param("hip", "float", 0.5, "position of the free joint as a fraction of the chain", low=0.0, high=1.0),
    Param("hold_kp", "float", 100.0, "stiffness of the shape task [1/s^2]", low=0.0),
    Param("hold_kd", "float", 20.0, "damping of the shape task [1/s]", low=0.0),
    Param("horizon", "float", 0.5, "steering horizon [s]", low=1e-6),
    Param("max_task_deviation", "float", 2.0, "bound on |theta_com'' - drift| [rad/s^2]", low=1e-9, finite=False),
    Param("max_task_acceleration", "float", 30.0, "bound on |theta_com''| [rad/s^2]", low=1e-9, finite=False),
    Param(
        "max_joint_rate",
        "float",
        math.inf,
        "joint rate bound the steering keeps the joints it drives within [rad/s] (inf: none)",
        low=1e-9,
    ),
    Param("rate_horizon", "float", 0.05, "look-ahead of max_joint_rate [s]", low=1e-6),
    Param(
        "torque_ratio",
        "float",
        math.inf,
        "the steering's torque budget as a multiple of the chain's holding torque (the largest static torque that "
        "holds the straight chain out horizontally); the robot's torque bounds are cut to it (inf: the robot's)",
        low=1e-9,
    ),
    Param(
        "unsteered_weight",
        "float",
        0.0,
        "weight of the planning coordinates the steering does not steer (com_hip: the hip) in its choice of the "
        "COM angle's acceleration, relative to the planning metric (0: ignored)",
        low=0.0,
    ),
    Param(
        "max_state_rate",
        "float",
        math.inf,
        "an extension ends before a state with a joint rate above this [rad/s] (inf: only the problem's bound)",
        low=1e-9,
    ),
    Param(
        "rate_joints",
        "choice",
        "held",
        "the joints max_state_rate bounds: held (the joints the shape task holds straight), unsteered (those and the "
        "passive joints: every joint but the hip, through which the COM angle is steered) or all",
        choices=RATE_JOINTS,
    ),
    Param(
        "energy_margin",
        "float",
        math.inf,
        "an extension ends before a state whose mechanical energy (Pinocchio's kinetic plus potential) exceeds the "
        "goal state's by more than this fraction of the energy the swing-up gains from the start (inf: off)",
        low=0.0,
    ),
    Param("rank_policy", "choice", "damp", "on a rank-condition failure: damp or refuse", choices=RANK_POLICIES),
    Param("min_margin", "float", 0.01, "rank-condition threshold on sigma_min", low=1e-12),
    Param("saturation", "choice", "scale", "torque saturation: scale or clip", choices=SATURATION_POLICIES),
    Param("scale_shape", "bool", True, "under saturation scale the shape task (else the COM task)"),
    Param(
        "approach_distance",
        "float",
        0.0,
        "goal distance within which extensions use the approach controller (0: off)",
        low=0.0,
    ),
    Param(
        "approach_lead",
        "float",
        0.5,
        "the approach controller's lead, in propagation steps (0: the steering itself)",
        low=0.0,
    ),
    Param(
        "capture_cost",
        "float",
        0.0,
        "LQR capture about the goal state where its cost-to-go is below this (0: off)",
        low=0.0,
    ),
    Param(
        "capture_time",
        "float",
        0.1,
        "horizon of the goal-capture rollouts [s]: after each extension, its node within capture_radius of the goal "
        "with the least LQR cost runs the saturated finite-horizon LQR toward the goal state (linearized by finite "
        "differences of the propagator) as tree edges (0: off)",
        low=0.0,
    ),
    Param(
        "capture_radius",
        "float",
        2.0,
        "goal distance within which an extension's nodes may start a goal-capture rollout, in goal radii",
        low=1e-9,
    ),
    Param(
        "capture_rate_weight",
        "float",
        0.0,
        "running cost of the goal-capture rollouts on the rates max_state_rate bounds: holding one of them at the "
        "bound for the whole horizon costs as much as ending this many goal radii away (0: none; needs a finite "
        "max_state_rate)",
        low=0.0,
    ),
    Param(
        "capture_segments",
        "int",
        1,
        "most horizons a goal-capture rollout runs: the law started again from where a horizon ended, as long as "
        "each came nearer the goal (1: one horizon)",
        low=1,
    ),
    Param("seed", "int", None, "seed of the planner's random generator (default: from OMPL's seed)", low=0),
)


def _build(setup: Any, values: dict[str, Any]) -> KinodynamicTSRRT:
    problem = getattr(setup, "problem", None)
    phase = getattr(problem, "task_space", None)
    if problem is None or not isinstance(phase, PhaseTaskSpace):
        name = getattr(problem, "name", "this setup")
        raise PlannerError(
            f"tsrrt_pfl needs the phase of the polar centre of mass as the problem's task space, and {name} has "
            f"{type(phase).__name__ if phase is not None else 'none'}: set task_space = com (passive-arm, acrobot), "
            "or build KinodynamicTSRRT(si, phase, make_swingup_controller(...)[0]) on your own SimpleSetup"
        )
    if getattr(problem.dynamics, "kinematic", False):
        raise PlannerError(f"tsrrt_pfl commands torques; the problem '{problem.name}' is kinematic")
    names = {f.name for f in fields(SwingUpOptions)}
    swing = SwingUpOptions(**{k: v for k, v in values.items() if k in names})
    steer, pfl = make_swingup_controller(
        problem.robot,
        phase,
        swing,
        control_low=problem.dynamics.control_low,
        control_high=problem.dynamics.control_high,
    )
    capture = float(values.get("capture_cost", 0.0))
    if capture > 0:
        center = getattr(problem.goal, "center", None)
        if center is None or np.size(center) != problem.layout.dim:
            raise PlannerError("capture_cost needs a state goal (the LQR is built about the goal state)")
        steer.capture = EquilibriumLQR(
            pfl.model,
            problem.robot.actuated,
            np.asarray(center, dtype=float),
            problem.propagation_step,
            problem.dynamics.control_low,
            problem.dynamics.control_high,
            angle_mask=[d.wraps for d in problem.robot.dofs],
        )
        steer.capture_cost = capture
    margin = float(values.get("energy_margin", math.inf))
    max_energy = math.inf
    if math.isfinite(margin):
        center = getattr(problem.goal, "center", None)
        if center is None or np.size(center) != problem.layout.dim:
            raise PlannerError(
                "energy_margin needs a state goal (the bound is the goal state's energy plus the margin)"
            )
        max_energy = energy_cap(pfl.model.energy, np.asarray(problem.start, dtype=float), center, margin)
    approach_distance = float(values.get("approach_distance", 0.0))
    approach = None
    if approach_distance > 0:
        approach = steer.with_options(lead_time=float(values.get("approach_lead", 0.5)) * problem.propagation_step)
    tsrrt = TSRRTOptions(
        **_EXTENSION_OPTIONS,
        **{k: values.get(k, p.default) for k, p in ((p.name, p) for p in _PARAMS) if k in _TSRRT_PARAMS},
    )
    return KinodynamicTSRRT(
        setup.getSpaceInformation(),
        phase,
        steer,
        tsrrt,
        node_every=int(values.get("node_every", 10)),
        margins=plan_margins(pfl, len(pfl.tasks) - 1),
        dynamics=problem.dynamics,
        validity=numpy_validity(setup),
        approach=approach,
        approach_distance=approach_distance,
        max_state_rate=float(values.get("max_state_rate", math.inf)),
        rate_joints=rate_joints(pfl, problem.robot.actuated, str(values.get("rate_joints", "held"))),
        energy=pfl.model.energy if math.isfinite(max_energy) else None,
        max_energy=max_energy,
        capture_time=float(values.get("capture_time", 0.1)),
        capture_radius=float(values.get("capture_radius", 2.0)),
        capture_rate_weight=float(values.get("capture_rate_weight", 0.0)),
        capture_segments=int(values.get("capture_segments", 1)),
    )


def rate_joints(pfl: Any, actuated: Any, which: str) -> list[int] | None:
    """The joints ``max_state_rate`` bounds (a :data:`RATE_JOINTS` choice; None: all).

    ``held``: the joints the swing-up controller's shape task holds straight (none when the hip is
    the only actuated joint); ``unsteered``: those and the passive joints, i.e. all but the hip.
    """
    if which == "all":
        return None
    first = pfl.tasks[0]
    held = [int(j) for j in first.space.indices] if first.name == "shape" else []
    if which == "held":
        return held
    passive = [int(j) for j in np.flatnonzero(~np.asarray(actuated, dtype=bool))]
    return sorted({*passive, *held})


SPEC = PlannerSpec(
    "tsrrt_pfl",
    "TS-RRT with task-space PFL extensions (Shkolnik & Tedrake 2008): swing-up of chains with a passive joint (Python)",
    _build,
    _PARAMS,
    python=True,
)
