"""A bounding plan executed on a perturbed robot: open-loop torques, time-varying LQR (with or without a
touchdown servo, stance torques solved on the executed state, foot placement, a landing correction and swing
clearance), or the primitives re-run.

Shkolnik, Levashov, Manchester & Tedrake (IJRR 2011, sec. 7) stabilise planned bounds with a
feedback controller, since a plan made on a model is executed on a robot that differs from it.
This module measures how a plan of BoundingRRT
(:class:`~ompl_taskspace.locomotion.bounding.primitives.BoundingDynamics` primitives) survives
that, in simulation:

**Nominal trajectory.** :func:`record_nominal` re-simulates every primitive of the plan with a
recorder around the primitive's task-space controller, so each integration step ``k`` of the
whole plan has its state ``x*_k`` (14: ``q``, ``v``) and the leg torques ``u*_k`` (4) that the
controller applied over it. The torques are then replayed through :class:`Plant` (the same hybrid
contact dynamics, touchdown search and impact maps as
:class:`~ompl_taskspace.locomotion.bounding.bound_simulation.BoundSimulator`, without the
primitive's controller), which must give the re-simulated primitives' states bit for bit; that
run also gives each step's contact set, duration (``h``, or the fraction of it before a
touchdown) and impact.

**Model error and noise.** :class:`Perturbation` draws a :class:`ModelError`: the body's mass
scaled by ``1 + U(-body_mass, body_mass)`` (its centre of mass and rotational inertia kept), and
each leg link's inertia about its joint axis scaled by ``1 + U(-leg_inertia, leg_inertia)``
(its mass and centre of mass kept: the inertia about the centre of mass becomes
``f I_j - m c^2``, with ``I_j = I_com + m c^2``); :func:`perturbed_robot` copies the Pinocchio
model with those inertias. The controllers measure ``y = x + n`` with Gaussian noise ``n``
(``position_noise`` on the seven positions, ``velocity_noise`` on the seven velocities) drawn
anew every integration step; contact events (touchdowns, liftoffs) are sensed exactly.

**Nine ways to execute a plan** on the perturbed plant, each from the plan's start state:

* **open loop** (:func:`execute_open_loop`): ``u(t) = u*_k`` with ``t_k <= t < t_{k+1}`` on the
  nominal time grid (no measurement at all);
* **time-varying LQR** (:func:`execute_tvlqr`): ``u = sat(u*_k - K_k (y - x*_k))``. The gains come
  from the linearisation of each nominal step, ``x_{k+1} = F_k(x_k, u_k)`` with its discrete
  choices held (the contact set, the step's duration, the impact of a touchdown step: the jump
  through the impact is part of ``F_k``, so it is linearised with the step; the touchdown time is
  held, there is no saltation term), by central differences (:func:`linearize`), and the
  Riccati recursion backwards along the plan (:func:`tvlqr`):

      S_k = R + B_k^T P_{k+1} B_k,   K_k = S_k^-1 B_k^T P_{k+1} A_k,
      P_k = Q + A_k^T P_{k+1} (A_k - B_k K_k),   P_N = Q_f.

  The executed robot does not touch down when the plan did, so the nominal step ``k`` is indexed
  by the contact mode and the time since its last contact event: at each event of the execution
  the tracker moves to the next nominal segment (a maximal run of steps with one contact set) of
  the same mode, at most ``lookahead`` segments on, and counts the time from there; a segment
  that lasts longer than the plan's holds its last step. A mode the plan has not got next falls
  back to the time index, without feedback while the modes differ;
* **TVLQR with the touchdown servo** (:func:`execute_tvlqr_touchdown`): the same, with two changes
  at the contact events, where the executed robot leaves the plan's timing. A stance foot the
  feedforward keeps on the ground is not released by the feedback (:func:`stance_safe_torque`), and
  the predicted ground forces are kept ``force_margin`` inside the friction cone.
  And the foot due to land first, once its touchdown is less than ``touchdown_window`` away (on
  the tracker's clock, or predicted from the foot's own gap and speed: the phase read from the
  state), has its leg's torques replaced by a servo of its velocity onto the nearest one whose
  impact impulse lies inside the friction cone (:class:`TouchdownServo`,
  :func:`impact_cone_velocity`): an early or late touchdown is made admissible instead of fought,
  the body's feedback left to the other leg;
* **TVLQR with the stance torques solved** (:func:`execute_tvlqr_stance`): the touchdown servo's method,
  with the stance legs' torques of every stance step solved again on the executed state
  (:class:`StanceSolver`) instead of the feedforward with a projected or scaled feedback: the
  accelerations nearest (in the kinetic metric) those TVLQR's torques command, with the ground
  forces of the contact-consistent floating-base dynamics ``force_margin`` inside the cone; no stance
  foot is let go unless the plan's step lets it go, and then only when it is pulled off and its
  freed acceleration leaves the ground;
* **with foot placement as well** (:func:`execute_tvlqr_placement`): the first foot down from a flight
  aimed at the plan's foothold moved clear of risers, at the touchdown time the executed body's
  ballistic flight predicts (:class:`FootPlacement`), until the touchdown servo takes over;
* **with the landing made admissible** (:func:`execute_tvlqr_landing`): the placement's method with the
  touchdown servo replaced: the landing foot's velocity at contact, predicted from its gap, speed and
  acceleration under the present torques, is moved into the friction cone over the time left to contact,
  and a landing already admissible is left alone (:class:`AdmissibleLanding`);
* **with swing clearance as well** (:func:`execute_tvlqr_clearance`): a swing foot whose path at its present
  speed would pass the next riser's corner before its landing tread less than a margin clear is lifted
  over it (:class:`SwingClearance`);
* **phase-indexed TVLQR** (:func:`execute_tvlqr_phase`): the placement's method with the reference indexed by the
  plan's contact phase and the executed progress within it instead of the time since the phase began
  (:class:`_PhaseTracker`): the executed contact mode selects the segment as above, and within it the reference
  is the step whose body advance since the segment's start, ``x*_k - x*_a``, reaches the executed body's advance
  since the executed event, ``x - x_e``; the reference's body ``x`` is shifted by the executed lag at that event,
  ``x_e - x*_a``, so a robot that touched down late is neither pulled along the plan's clock nor towards the
  plan's absolute position, and the TVLQR gains of that step are used;
* **primitives re-run** (:func:`execute_primitives`): each primitive of the plan, with its
  parameters, run by its own task-space controller (on the nominal model, from noisy
  measurements) on the perturbed plant from the state the last one left: the primitive's own
  feedback, the baseline (a run short of the goal after them repeats the last one, within
  ``extra_time``).

A run **crosses** when the body reaches the problem's goal (its task-space region) and nothing
failed until the run ends: the plan's duration, or up to ``extra_time`` later if the goal is not
reached by then. It fails on a slip (in stance, at an impact, or at a liftoff: a released stance
foot that would accelerate into the ground, :meth:`Plant.falls_in`), a stumble (a touchdown on a face
steeper than the contact model allows), a foot sinking into the terrain, body or legs touching
the terrain (a fall; coal, every ``collision_every`` steps), leaving the planning bounds, contact
chatter (touchdowns without time passing, or more than six within 10 ms), or not reaching the
goal. Unlike a primitive in planning, a run may touch down a foot that has not cleared the
terrain since it lifted (a scuff is one more impact here), and need not
keep both feet down at the end of a bound. :class:`Execution` holds the states, the torques,
the mechanical work ``sum |u . q'_legs| dt`` [J] and the body's tracking error
``|(x, z)(t) - (x*, z*)(t)|`` [m] against the plan at the same time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import combinations
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError, UnknownNameError
from ompl_taskspace.locomotion.bounding.bound_simulation import (
    ARM_CLEARANCE,
    find_touchdown,
    land,
    touchdown_time,
)
from ompl_taskspace.locomotion.bounding.contact_dynamics import RELEASE_FORCE, Contact, ContactDynamics, mode_name
from ompl_taskspace.locomotion.bounding.foot_targets import FootTargets
from ompl_taskspace.robots.bounding_dog import LEG_JOINTS, LEGS

if TYPE_CHECKING:
    from ompl_taskspace.core.problem import Problem
    from ompl_taskspace.locomotion.bounding.bound_simulation import PrimitiveResult
    from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

#: the leg links whose inertia :class:`ModelError` scales, in the order of its ``leg_inertia``
LEG_LINKS = ("back_hip", "back_knee", "front_hip", "front_knee")
#: where :class:`FootPlacement` aims a landing foot before clearing it of risers
PLACEMENT_TARGETS = ("hip", "plan")
#: the TVLQR methods, by name: (touchdown servo or landing correction, stance solve, placement, landing
#: correction instead of the servo, swing clearance, phase-indexed reference)
TRACKERS = {
    "tvlqr": (False, False, False, False, False, False),
    "tvlqr_touchdown": (True, False, False, False, False, False),
    "tvlqr_stance": (True, True, False, False, False, False),
    "tvlqr_placement": (True, True, True, False, False, False),
    "tvlqr_landing": (True, True, True, True, False, False),
    "tvlqr_clearance": (True, True, True, True, True, False),
    "tvlqr_phase": (True, True, True, False, False, True),
}
#: the execution methods, by name: the open loop, the TVLQR trackers, the primitives re-run
METHODS = ("open_loop", *TRACKERS, "primitives")
#: how far a re-simulated edge may end from the plan's stored state [m, rad, m/s, rad/s]: the
#: simulation is deterministic, but a plan made in another process can differ in the last bits
REPROPAGATION_TOLERANCE = 1e-8
#: more than this many touchdowns within CHATTER_WINDOW [s] is contact chatter (a foot bouncing on
#: the ground in ever shorter steps would otherwise keep a run going without time passing)
CHATTER_TOUCHDOWNS, CHATTER_WINDOW = 6, 0.01
#: which plan segments :class:`_PhaseTracker` indexes by the body's advance (the others by the clock since
#: their event): the flights, every segment, none
PHASE_ADVANCE = ("flight", "always", "never")
#: :class:`_PhaseTracker`: steps of the plan whose body advances differ by less than this are a flat stretch [m]
PHASE_TOLERANCE = 1e-9


class ExecutionError(OmplTaskspaceError):
    """A plan that cannot be executed: its edges do not re-propagate, or the replay lost the plan."""


# ---------------------------------------------------------------------------- model error and noise
@dataclass(frozen=True)
class ModelError:
    """One draw of model error: scale factors of the robot's inertias (1 = the nominal model).

    Attributes:
        body_mass: Factor on the body's mass (centre of mass and rotational inertia kept).
        leg_inertia: Factors on each leg link's inertia about its joint axis, in the order of
            :data:`LEG_LINKS` (mass and centre of mass kept).
    """

    body_mass: float = 1.0
    leg_inertia: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if not (self.body_mass > 0 and math.isfinite(self.body_mass)):
            raise InvalidValueError("body_mass", self.body_mass, "a positive factor")
        if len(self.leg_inertia) != len(LEG_LINKS) or not all(f > 0 and math.isfinite(f) for f in self.leg_inertia):
            raise InvalidValueError("leg_inertia", self.leg_inertia, f"{len(LEG_LINKS)} positive factors")


@dataclass(frozen=True)
class Perturbation:
    """How the executed robot and its sensors differ from the planning model (module docstring).

    Attributes:
        body_mass: Half-width of the body mass's relative error (0.1: +-10 %).
        leg_inertia: Half-width of each leg link's relative inertia error (0.2: +-20 %). A draw must leave every
            link an inertia about its centre of mass: for the planar dog a factor above ``m c^2 / I_joint`` of each
            link, which :func:`perturbed_robot` checks (the error names the largest half-width that allows).
        position_noise: Standard deviation of the measured positions [m, rad].
        velocity_noise: Standard deviation of the measured velocities [m/s, rad/s].
    """

    body_mass: float = 0.1
    leg_inertia: float = 0.2
    position_noise: float = 0.001
    velocity_noise: float = 0.02

    def __post_init__(self) -> None:
        for key in ("body_mass", "leg_inertia"):
            value = getattr(self, key)
            if not 0 <= value < 1:
                raise InvalidValueError(key, value, "a relative error in [0, 1)")
        for key in ("position_noise", "velocity_noise"):
            value = getattr(self, key)
            if not (value >= 0 and math.isfinite(value)):
                raise InvalidValueError(key, value, "a standard deviation >= 0")

    def draw(self, rng: np.random.Generator) -> ModelError:
        """A model error with uniformly drawn factors (body mass first, then the four leg links)."""
        body = 1.0 + rng.uniform(-self.body_mass, self.body_mass)
        legs = 1.0 + rng.uniform(-self.leg_inertia, self.leg_inertia, size=len(LEG_LINKS))
        return ModelError(float(body), cast("tuple[float, float, float, float]", tuple(float(f) for f in legs)))

    def noise(self, rng: np.random.Generator, nq: int) -> FloatArray:
        """One measurement's noise ``n`` (``2 nq``)."""
        if self.position_noise == 0 and self.velocity_noise == 0:
            return np.zeros(2 * nq)
        scale = np.concatenate([np.full(nq, self.position_noise), np.full(nq, self.velocity_noise)])
        return rng.standard_normal(2 * nq) * scale


@dataclass
class ExecutionRobot:
    """The robot as :class:`ContactDynamics` and the controllers read it, with its own (perturbed) model."""

    name: str
    model: Any
    dofs: list[Any]
    metadata: dict[str, Any]

    @property
    def n_dofs(self) -> int:
        return len(self.dofs)


def perturbed_robot(robot: Robot, error: ModelError) -> ExecutionRobot:
    """A copy of the planar bounding dog's model with the inertias of ``error`` (module docstring)."""
    import pinocchio as pin

    model = pin.Model(robot.model)
    body = model.getJointId("pitch")
    inertia = model.inertias[body]
    model.inertias[body] = pin.Inertia(inertia.mass * error.body_mass, inertia.lever.copy(), inertia.inertia.copy())
    for name, factor in zip(LEG_LINKS, error.leg_inertia, strict=True):
        jid = model.getJointId(name)
        link = model.inertias[jid]
        c = link.lever.copy()
        m = link.mass
        inertia_c = link.inertia.copy()
        # about the joint axis (y): I_j = I_com + m (c_x^2 + c_z^2); scaled, mass and COM kept
        parallel = m * (c[0] ** 2 + c[2] ** 2)
        inertia_c[1, 1] = factor * (inertia_c[1, 1] + parallel) - parallel
        if not inertia_c[1, 1] > 0:
            least = parallel / (link.inertia[1, 1] + parallel)  # the point mass at its COM alone
            raise InvalidValueError(
                "leg_inertia",
                factor,
                f"a factor above {least:.3g} for {name} (below it the link's inertia about its centre of mass would "
                f"be negative: a Perturbation's leg_inertia may be at most {1 - least:.3g} for this robot)",
            )
        model.inertias[jid] = pin.Inertia(m, c, inertia_c)
    return ExecutionRobot(robot.name, model, list(robot.dofs), dict(robot.metadata))


# ---------------------------------------------------------------------------- the nominal trajectory
class _TorqueRecorder:
    """The primitive's task-space controller, recording every torque it returns (and noisy, optionally)."""

    def __init__(
        self,
        controller: Any,
        noise: Callable[[], FloatArray] | None = None,
    ) -> None:
        self._controller = controller
        self._noise = noise
        self.taus: list[FloatArray] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self._controller, name)

    def torques(self, q: FloatArray, v: FloatArray, *args: Any, **kwargs: Any) -> tuple[FloatArray, dict[str, float]]:
        if self._noise is not None:
            n = self._noise()
            q, v = q + n[: len(q)], v + n[len(q) :]
        tau, lengths = self._controller.torques(q, v, *args, **kwargs)
        self.taus.append(np.array(tau, dtype=float))
        return tau, lengths


@dataclass
class Step:
    """One integration step of an execution, with its discrete choices (what :func:`linearize` holds).

    Attributes:
        contacts: The contacts the dynamics step ran with, after the liftoffs it found.
        dt: Its duration [s] (the step, or the part of it before a touchdown).
        reanchor: The contacts were anchored anew where the feet are (a primitive's start).
        landing: The leg that touched down at the step's end, or "".
        after: The contacts after the impact (the new one included), when a foot touched down.
        start: The legs in contact at the step's start (the contact mode a controller sees then).
    """

    contacts: tuple[Contact, ...]
    dt: float
    reanchor: bool = False
    landing: str = ""
    after: tuple[Contact, ...] = ()
    start: tuple[str, ...] = ()


@dataclass
class Execution:
    """One execution of a plan (module docstring).

    Attributes:
        method: ``"open_loop"``, ``"tvlqr"``, ``"primitives"`` or ``"nominal"`` (the plan's replay).
        status: ``"crossed"`` or why not (``"slip"``, ``"collision"``, ``"short of the goal"``, ...).
        times: Sample times [s] (``k + 1`` for ``k`` steps); ``states``: ``(k + 1, 14)``.
        torques: The torques of each step ``(k, 4)`` [N m].
        modes: Contact mode name per sample.
        steps: Each step's discrete choices (:class:`Step`; the plan's replay and the plant's runs).
        events: ``(time [s], kind, leg)``, kind ``touchdown`` or ``liftoff``.
        goal_time: When the body first reached the goal [s], or None.
        work: Mechanical work of the leg joints ``sum |u . q'_legs| dt`` [J].
        tracking_rms, tracking_max: RMS and largest distance of the body's ``(x, z)`` from the plan's
            at the same time [m] (over the plan's duration).
        scaled_steps: TVLQR: steps whose feedback was scaled down to keep the predicted ground forces
            inside the friction cone (:func:`friction_safe_share`).
        servo_steps: TVLQR with the touchdown servo: steps with a servoed landing foot (:class:`TouchdownServo`).
        releases, kept_releases, unsolved_steps: ``tvlqr_stance``: push-offs solved, push-offs refused (the
            feet kept that step), steps without a torque inside the cone (:class:`StanceSolver`).
        placed_steps: ``tvlqr_placement``: steps with a placed landing foot (:class:`FootPlacement`).
        landing_steps: ``tvlqr_landing``: steps whose landing foot's velocity at contact was corrected
            (:class:`AdmissibleLanding`); ``lifted_steps``: ``tvlqr_clearance``: steps with a swing foot lifted
            over a riser (:class:`SwingClearance`).
        phase_steps: ``tvlqr_phase``: steps whose reference step is not the clock's (:class:`_PhaseTracker`);
            ``phase_lag``: the body's largest distance along x from the plan's at an executed event (the
            segment's start), ``|x_e - x*_a|`` [m], ahead or behind.
        failure_leg: The foot a failure came from (a slip, a landing, chatter, a foot sinking in), or ""
            (collision, bounds, a crossing; the primitives re-run do not report the foot).
        failure_time: When the failure happened [s] (NaN for a run that did not fail).
    """

    method: str
    status: str
    times: FloatArray
    states: FloatArray
    torques: FloatArray
    modes: list[str]
    steps: list[Step] = field(default_factory=list)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    goal_time: float | None = None
    work: float = 0.0
    tracking_rms: float = math.nan
    tracking_max: float = math.nan
    scaled_steps: int = 0
    servo_steps: int = 0
    releases: int = 0
    kept_releases: int = 0
    unsolved_steps: int = 0
    placed_steps: int = 0
    landing_steps: int = 0
    lifted_steps: int = 0
    phase_steps: int = 0
    phase_lag: float = 0.0
    failure_leg: str = ""
    failure_time: float = math.nan

    @property
    def crossed(self) -> bool:
        return self.status == "crossed"


@dataclass
class NominalTrajectory:
    """The plan as a torque trajectory (:func:`record_nominal`).

    Attributes:
        times: Sample times of the whole plan [s] ``(N + 1,)``; ``states``: ``(N + 1, 14)``.
        torques: ``u*_k`` of each step ``(N, 4)`` [N m].
        steps: Each step's discrete choices (:class:`Step`).
        modes: Contact mode name at each step's start (``N``).
        boundaries: The first step of each primitive (``K``), and ``boundary_times`` their start times [s].
        segments: ``(first step, end step)`` of each maximal run of steps with one contact mode.
        primitives: The plan's primitives as simulated (their records), ``controls``: their parameters.
        tau_max: The torque bounds (4,) [N m].
    """

    times: FloatArray
    states: FloatArray
    torques: FloatArray
    steps: list[Step]
    modes: list[str]
    boundaries: list[int]
    boundary_times: list[float]
    segments: list[tuple[int, int]]
    primitives: list[PrimitiveResult]
    controls: FloatArray
    tau_max: FloatArray

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def __len__(self) -> int:
        return len(self.torques)

    def time_index(self, t: float) -> int:
        """The step ``k`` with ``t_k <= t < t_{k+1}`` (the last step after the plan's end)."""
        k = int(np.searchsorted(self.times, t + 1e-12, side="right")) - 1
        return min(max(k, 0), len(self.torques) - 1)


# ---------------------------------------------------------------------------- the plant
class Plant:
    """The hybrid contact dynamics of a (perturbed) bounding dog on a terrain, driven by any torque law.

    The event logic is :class:`~ompl_taskspace.locomotion.bounding.bound_simulation.BoundSimulator`'s
    (the same steps, the touchdown time by four steps of regula falsi on the foot's gap, the
    impact map and its friction checks, the same order of operations: a plan replayed with its
    recorded torques on the nominal model gives its states bit for bit), without the primitive's
    phases and with the execution's failures (module docstring).

    Args:
        dynamics: The bounding problem's dynamics (terrain, checker, options, bounds).
        robot: The robot to simulate: the problem's, or :func:`perturbed_robot`'s.
    """

    def __init__(self, dynamics: BoundingDynamics, robot: Robot | ExecutionRobot) -> None:
        self.dynamics = dynamics
        self.options = dynamics.options
        self.contact = ContactDynamics(
            cast("Robot", robot),
            dynamics.terrain,
            dynamics.contact.friction,
            dynamics.contact.baumgarte,
            dynamics.contact.max_slope,
        )
        self.checker = dynamics.checker
        self.nq = self.contact.nv
        self.state_low = np.asarray(dynamics.state_low, dtype=float)
        self.state_high = np.asarray(dynamics.state_high, dtype=float)
        self.tau_max = np.asarray(dynamics.tau_max, dtype=float)
        self._kin = self.contact.model.createData()  # kinematics of a released foot (:meth:`falls_in`)

    def state_ok(self, x: FloatArray) -> bool:
        return bool(np.all(x >= self.state_low) and np.all(x <= self.state_high))

    def anchored(self, legs: Sequence[str]) -> tuple[Contact, ...]:
        """Contacts of ``legs`` anchored where their feet are now (kinematics updated), in leg order."""
        cd = self.contact
        out = []
        for leg in LEGS:
            if leg in legs:
                _, s = cd.gap(leg)
                p = cd.foot_position(leg)
                out.append(Contact(leg, (float(p[0]), float(p[1])), s.normal))
        return tuple(out)

    def run(
        self,
        x0: FloatArray,
        torque: Callable[[int, float, FloatArray, tuple[Contact, ...]], FloatArray],
        *,
        reanchor: Callable[[int, float], bool],
        stop: Callable[[int, float, FloatArray], bool],
        method: str,
    ) -> Execution:
        """Simulate from ``x0`` until ``stop(step, t, x)`` or a failure.

        Args:
            x0: Start state (14,); its contacts are the feet touching the terrain at rest.
            torque: ``(step, t, x, contacts) -> u`` (4,) [N m]: the torque law (clipped to the bounds).
            reanchor: ``(step, t) -> bool``: anchor the contacts anew where the feet are before this
                step (a primitive's start, as each primitive's simulation does).
            stop: ``(step, t, x) -> bool``, asked before each step: end the run here (status "stopped").
            method: The execution's name.
        """
        cd = self.contact
        o = self.options
        h = o.integration_step
        n = self.nq
        x0 = np.asarray(x0, dtype=float)
        q, v = x0[:n].copy(), x0[n:].copy()
        contacts = cd.contacts_of(q, v)
        times, states, modes = [0.0], [x0.copy()], [mode_name(contacts)]
        taus: list[FloatArray] = []
        steps: list[Step] = []
        events: list[tuple[float, str, str]] = []
        t = 0.0
        k = 0
        gaps = {leg: cd.gap(leg)[0] for leg in LEGS}
        in_contact = {c.leg for c in contacts}
        armed = {leg: leg not in in_contact and gaps[leg] > ARM_CLEARANCE for leg in LEGS}
        events_now = 0
        recent: list[float] = []  # touchdown times within CHATTER_WINDOW
        free_steps = 0

        def done(status: str, leg: str = "", when: float | None = None) -> Execution:
            run = Execution(
                method,
                status,
                np.array(times),
                np.array(states),
                np.array(taus[: len(states) - 1]).reshape(-1, 4),  # a failing step has no sample
                modes,
                steps,
                events,
            )
            if status != "stopped":
                run.failure_leg = leg
                run.failure_time = t if when is None else when
            return run

        if not contacts:
            return done("no stance foot")
        while True:
            x = np.concatenate([q, v])
            if stop(k, t, x):
                return done("stopped")
            fresh = k > 0 and reanchor(k, t)
            if fresh:  # a primitive's start: the contacts and gaps as BoundSimulator.run finds them
                cd.update_kinematics(q, v)
                contacts = self.anchored([c.leg for c in contacts])
                gaps = {leg: cd.gap(leg)[0] for leg in LEGS}
                in_contact = {c.leg for c in contacts}
                armed = {leg: leg not in in_contact and gaps[leg] > ARM_CLEARANCE for leg in LEGS}
            tau = np.clip(np.asarray(torque(k, t, x, contacts), dtype=float), -self.tau_max, self.tau_max)
            before = contacts
            q1, v1, fw = cd.step(q, v, tau, before, h)
            if fw.slipping is not None:
                return done("slip", fw.slipping, t + h)
            for leg in fw.released:
                if self.falls_in(q, v, fw.a, next(c for c in before if c.leg == leg)):
                    return done("slip at liftoff", leg, t)
            contacts = fw.contacts
            hit, sunk = find_touchdown(cd, q1, v1, contacts, armed, gaps)
            if sunk:
                return done("foot penetration", self._sunk_leg(contacts), t + h)
            if hit is not None and hit[0] in fw.released:  # released, back in the ground within the step
                return done("slip at liftoff", hit[0], t)  # it never lifted off (falls_in)
            events.extend((t + h, "liftoff", leg) for leg in fw.released)
            taus.append(tau)
            if hit is None:
                q, v = q1, v1
                t += h
                k += 1
                free_steps += 1
                steps.append(Step(contacts, h, fresh, start=tuple(c.leg for c in before)))
                x = np.concatenate([q, v])
                times.append(t)
                states.append(x)
                modes.append(mode_name(contacts))
                if not self.state_ok(x):
                    return done("out of bounds")
                if self.checker is not None and free_steps % o.collision_every == 0 and not self.checker.is_free(q):
                    return done("collision")
                continue
            leg, g_hi = hit
            q_td, v_td, frac, td_fw = touchdown_time(cd, h, q, v, tau, before, leg, max(gaps[leg], 0.0), g_hi)
            td_contacts = td_fw.contacts
            t += h * frac
            status, imp = land(cd, q_td, v_td, before, contacts, leg)
            if imp is None:
                return done(status, leg)
            new_set = tuple(imp.contacts)
            q, v = q_td, imp.v
            contacts = imp.contacts
            k += 1
            steps.append(Step(td_contacts, h * frac, fresh, leg, new_set, tuple(c.leg for c in before)))
            events.append((t, "touchdown", leg))
            armed[leg] = False
            for rel in imp.released:
                events.append((t, "liftoff", rel))
                armed[rel] = False
            events_now = events_now + 1 if frac * h < 1e-9 else 0
            recent = [te for te in recent if te > t - CHATTER_WINDOW] + [t]
            x = np.concatenate([q, v])
            times.append(t)
            states.append(x)
            modes.append(mode_name(contacts))
            if events_now > 4 or len(recent) > CHATTER_TOUCHDOWNS:
                return done("contact chatter", leg)  # touchdowns without time passing, or a foot bouncing
            if not self.state_ok(x):
                return done("out of bounds")

    def falls_in(self, q: FloatArray, v: FloatArray, a: FloatArray, contact: Contact) -> bool:
        """Whether the foot of ``contact``, released by the forward dynamics at ``(q, v)`` with the
        accelerations ``a`` of the remaining contacts, accelerates into the ground.

        The contact dynamics release a contact whose normal force would pull (the unilateral
        condition), but with the foot's tangential force released with it, the freed foot can move
        into the ground: ``n . p''_f < 0`` (``p''_f = J_f a + J_f' v``, the classical acceleration)
        at a foot at rest on it. Then neither sticking (a pulling force) nor flight (the foot
        sinks) is consistent; the foot stays on the ground sliding, a slip the model does not
        represent. Treated as a liftoff, such a foot touched down again at once in the same state,
        the next step released it again, and the run ended in touchdowns without time passing
        (contact chatter), its steps and events growing (docs/experiments.md E5, round 5).
        :meth:`run` also counts a released foot that is back in the terrain at the end of the
        same step as a slip at liftoff (a foot that lifts off rises at least ``h^2 n . p''_f``
        within the step; one that does not, on a face next to its contact's, slides along it).
        """
        pin = self.contact._pin
        model, data = self.contact.model, self._kin
        pin.forwardKinematics(model, data, q, v, a)
        acc = pin.getFrameClassicalAcceleration(model, data, self.contact.foot_id[contact.leg], pin.LOCAL_WORLD_ALIGNED)
        return float(acc.linear[0] * contact.normal[0] + acc.linear[2] * contact.normal[1]) < 0.0

    def _sunk_leg(self, contacts: tuple[Contact, ...]) -> str:
        """The free foot deepest in the terrain (the kinematics as :func:`find_touchdown` left them)."""
        down = {c.leg for c in contacts}
        free = [(self.contact.gap(leg)[0], leg) for leg in LEGS if leg not in down]
        return min(free)[1] if free else ""

    # ------------------------------------------------------------------ one step with its choices held
    def step_map(self, x: FloatArray, u: FloatArray, step: Step) -> FloatArray:
        """``F_k(x, u)``: one step with the discrete choices of ``step`` held (module docstring).

        The contact set and the duration are the step's; a re-anchored step anchors its contacts
        where the feet of ``x`` are; a touchdown step ends with the impact of its landing leg,
        anchored where that foot is at the step's end, the contact set the plan's.
        """
        cd = self.contact
        n = self.nq
        q, v = x[:n], x[n:]
        contacts = step.contacts
        if step.reanchor:
            cd.update_kinematics(q, v)
            contacts = self.anchored([c.leg for c in contacts])
        q1, v1, _ = cd.step(q, v, u, contacts, step.dt)
        if step.landing:
            cd.update_kinematics(q1, v1)
            anchored = self.anchored([step.landing])[0]
            after = tuple(anchored if c.leg == step.landing else c for c in step.after)
            v1 = cd.impact(q1, v1, after, step.landing).v
        return np.concatenate([q1, v1])


# ---------------------------------------------------------------------------- recording the plan
def _dynamics(problem: Problem) -> BoundingDynamics:
    dyn = problem.dynamics
    if not hasattr(dyn, "simulator") or not hasattr(dyn, "contact"):
        raise InvalidValueError("problem", problem.name, "a bounding problem (its dynamics simulate bound primitives)")
    return cast("BoundingDynamics", dyn)


def record_nominal(problem: Problem, states: Sequence[FloatArray], controls: Sequence[FloatArray]) -> NominalTrajectory:
    """The plan ``states[k] --controls[k]--> states[k+1]`` as a torque trajectory (module docstring).

    Each edge is simulated from the end of the one before (the first from ``states[0]``) and must
    end within :data:`REPROPAGATION_TOLERANCE` of its stored state; the nominal trajectory is the
    re-simulation.

    Raises:
        ExecutionError: An edge does not re-propagate to its stored state, or the torques replayed
            through :class:`Plant` do not give the primitives' states bit for bit.
    """
    dyn = _dynamics(problem)
    if len(states) != len(controls) + 1 or not len(controls):
        raise InvalidValueError(
            "plan", f"{len(states)} states, {len(controls)} controls", "K + 1 states, K >= 1 controls"
        )
    width = int(np.size(dyn.control_low))
    for k, u in enumerate(controls):
        if np.size(u) != width:
            raise InvalidValueError(f"control {k} of the plan", np.asarray(u).tolist(), f"{width} primitive parameters")
    recorder = _TorqueRecorder(dyn.controller)
    sim = dyn.simulator_for(recorder)  # type: ignore[arg-type]
    primitives: list[PrimitiveResult] = []
    torques: list[FloatArray] = []
    boundaries: list[int] = []
    samples = [np.asarray(states[0], dtype=float)]
    x = samples[0]
    for k, u in enumerate(controls):
        start = len(recorder.taus)
        res = sim.run(x, np.asarray(u, dtype=float), record=True)
        gap = float(np.max(np.abs(res.x - np.asarray(states[k + 1], dtype=float)))) if res.ok else math.inf
        if not gap <= REPROPAGATION_TOLERANCE:
            raise ExecutionError(f"edge {k} does not re-propagate to its stored state ({res.status}, off by {gap:.3g})")
        x = res.x
        taus = recorder.taus[start:]
        if len(taus) != len(res.times) - 1:
            raise ExecutionError(f"edge {k}: {len(taus)} torques for {len(res.times) - 1} steps")
        boundaries.append(len(torques))
        torques.extend(taus)
        samples.extend(res.states[1:])
        primitives.append(res)
    U = np.array(torques)
    X = np.array(samples)
    plant = Plant(dyn, problem.robot)
    first = set(boundaries[1:])
    replay = plant.run(
        X[0],
        lambda k, t, x, c: U[k],
        reanchor=lambda k, t: k in first,
        stop=lambda k, t, x: k == len(U),
        method="nominal",
    )
    if replay.status != "stopped" or len(replay.states) != len(X) or not np.array_equal(replay.states, X):
        raise ExecutionError(
            f"the plan's torques replayed on its model do not give its primitives' states ({replay.status}, "
            f"{len(replay.states)} of {len(X)} samples)"
        )
    modes = [mode_name(s.start) for s in replay.steps]
    segments = []
    a = 0
    for k in range(1, len(modes) + 1):
        if k == len(modes) or modes[k] != modes[a]:
            segments.append((a, k))
            a = k
    times = replay.times
    return NominalTrajectory(
        times,
        X,
        U,
        replay.steps,
        modes,
        boundaries,
        [float(times[b]) for b in boundaries],
        segments,
        primitives,
        np.array([np.asarray(u, dtype=float) for u in controls]),
        np.asarray(dyn.tau_max, dtype=float),
    )


# ---------------------------------------------------------------------------- linearisation and LQR
def linearize(
    plant: Plant, x: FloatArray, u: FloatArray, step: Step, eps_x: float = 1e-6, eps_u: float = 1e-5
) -> tuple[FloatArray, FloatArray]:
    """``A = dF/dx`` (14 x 14) and ``B = dF/du`` (14 x 4) of :meth:`Plant.step_map` by central differences."""
    nx, nu = len(x), len(u)
    A = np.empty((nx, nx))
    B = np.empty((nx, nu))
    for i in range(nx):
        d = np.zeros(nx)
        d[i] = eps_x
        A[:, i] = (plant.step_map(x + d, u, step) - plant.step_map(x - d, u, step)) / (2 * eps_x)
    for j in range(nu):
        d = np.zeros(nu)
        d[j] = eps_u
        B[:, j] = (plant.step_map(x, u + d, step) - plant.step_map(x, u - d, step)) / (2 * eps_u)
    return A, B


def tvlqr(
    A: Sequence[FloatArray], B: Sequence[FloatArray], Q: FloatArray, R: FloatArray, Qf: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The discrete Riccati recursion backwards along ``x_{k+1} = A_k x_k + B_k u_k`` (module docstring).

    Minimises ``x_N^T Q_f x_N + sum_k (x_k^T Q x_k + u_k^T R u_k)`` with ``u_k = -K_k x_k``.

    Returns:
        The gains ``K`` ``(N, m, n)`` and the cost-to-go matrices ``P`` ``(N + 1, n, n)``.
    """
    N = len(A)
    n, m = B[0].shape if N else (Q.shape[0], R.shape[0])
    K = np.zeros((N, m, n))
    P = np.zeros((N + 1, n, n))
    P[N] = Qf
    for k in range(N - 1, -1, -1):
        Pn = P[k + 1]
        BtP = B[k].T @ Pn
        S = R + BtP @ B[k]
        K[k] = np.linalg.solve(S, BtP @ A[k])
        Pk = Q + A[k].T @ Pn @ (A[k] - B[k] @ K[k])
        P[k] = 0.5 * (Pk + Pk.T)
    return K, P


@dataclass(frozen=True)
class LQRWeights:
    """Costs of the tracking LQR per integration step (module docstring).

    Attributes:
        base: Weight of the base's position errors ``(x, z, pitch)`` [1/m^2, 1/rad^2].
        joints: Weight of the leg joints' angle errors [1/rad^2].
        base_rate: Weight of the base's velocity errors [s^2/m^2, s^2/rad^2].
        joint_rate: Weight of the joint rate errors [s^2/rad^2].
        torque: Weight of the torque corrections [1/(N m)^2].
        final: The terminal cost is ``final`` times the running cost of the state.
    """

    base: float = 200.0
    joints: float = 20.0
    base_rate: float = 2.0
    joint_rate: float = 0.05
    torque: float = 0.5
    final: float = 10.0

    def __post_init__(self) -> None:
        for key in ("base", "joints", "base_rate", "joint_rate", "final"):
            if not (getattr(self, key) >= 0 and math.isfinite(getattr(self, key))):
                raise InvalidValueError(key, getattr(self, key), "a weight >= 0")
        if not (self.torque > 0 and math.isfinite(self.torque)):
            raise InvalidValueError("torque", self.torque, "a positive weight")

    def matrices(self, nq: int = 7) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Q, R, Q_f)`` for the state ``(q, v)`` of ``nq`` positions (3 base, then the legs)."""
        legs = nq - 3
        q = np.concatenate([[self.base] * 3, [self.joints] * legs, [self.base_rate] * 3, [self.joint_rate] * legs])
        Q = np.diag(q)
        return Q, np.eye(legs) * self.torque, self.final * Q


@dataclass
class TrackingGains:
    """The TVLQR gains of a plan (:func:`tracking_gains`): ``K`` ``(N, 4, 14)`` and the weights."""

    K: FloatArray
    weights: LQRWeights


def tracking_gains(problem: Problem, nominal: NominalTrajectory, weights: LQRWeights | None = None) -> TrackingGains:
    """The TVLQR gains along ``nominal`` on the planning model (:func:`linearize`, :func:`tvlqr`)."""
    w = weights or LQRWeights()
    plant = Plant(_dynamics(problem), problem.robot)
    A, B = [], []
    for k, step in enumerate(nominal.steps):
        a, b = linearize(plant, nominal.states[k], nominal.torques[k], step)
        A.append(a)
        B.append(b)
    Q, R, Qf = w.matrices(plant.nq)
    K, _ = tvlqr(A, B, Q, R, Qf)
    return TrackingGains(K, w)


# ---------------------------------------------------------------------------- executions
@dataclass(frozen=True)
class ExecutionOptions:
    """How long a run may go on and how the tracker follows the plan's modes.

    Attributes:
        extra_time: How long after the plan's duration a run that has not reached the goal may go on [s].
        lookahead: How many nominal segments on the tracker looks for the mode of a contact event.
        friction_margin: TVLQR: the share of the friction coefficient whose cone the predicted
            ground forces are kept in (:func:`friction_safe_torque`); None: the primitive's own
            ``friction_margin``.
        touchdown_window: TVLQR with the touchdown servo: a free foot is servoed once its touchdown is
            less than this far ahead, on the tracker's clock or predicted from its gap and speed [s].
        touchdown_gain: The servo's velocity gain ``k`` of ``p'' = k (v* - p')`` [1/s].
        touchdown_accel: The largest foot acceleration the servo commands [m/s^2].
        impact_cone: The share of the friction coefficient whose cone the landing impulse is aimed into.
        force_margin: TVLQR with the touchdown servo: how far inside the friction cone the predicted
            ground forces are kept, ``|f . t| <= mu f . n - force_margin`` [N] (:func:`friction_safe_torque`,
            :class:`StanceSolver`).
        riser_margin: ``tvlqr_placement``: how far a landing foot's sphere is kept from a riser [m]
            (:class:`FootPlacement`).
        placement_window: How long before its predicted touchdown a landing foot is placed [s].
        placement_timing: A foot is placed once its predicted touchdown and the plan's differ by more than
            this [s] (or its target moved off a riser).
        placement_accel: The largest foot acceleration the placement commands [m/s^2].
        placement_target: ``"hip"`` (the plan's foothold relative to its hip, at the executed hip) or ``"plan"``
            (the plan's foothold itself), before it is cleared of risers (:class:`FootPlacement`).
        landing_window: ``tvlqr_landing``: a free foot's velocity at contact is predicted and corrected once its
            contact, predicted from its gap, speed and acceleration, is less than this far ahead [s]
            (:class:`AdmissibleLanding`; the cone is ``impact_cone``'s, the acceleration at most ``touchdown_accel``).
        landing_servo: ``tvlqr_landing``: keep the touchdown servo as well, the correction made on its torques
            (where the landing it leaves is predicted outside the cone); False: the correction instead of it.
        landing_feet: How many of the feet due are corrected at once (1: the first due; 2: both, the second
            with the first one's impact and the first foot held: :class:`AdmissibleLanding`).
        clearance_window: ``tvlqr_clearance``: a swing foot is checked against the next riser's corner once it is
            less than this far ahead at the foot's present speed [s] (:class:`SwingClearance`).
        clearance_margin: How far the foot's sphere is to clear the corner [m].
        phase_min_advance: ``tvlqr_phase``: a plan segment whose body advances less than this is followed by
            the time since its event, as the other trackers do (its body's ``x`` says nothing of its phase) [m].
        phase_advance: ``tvlqr_phase``: which segments are indexed by the body's advance (:data:`PHASE_ADVANCE`):
            ``"flight"`` the flights (the stances by the clock since their event), ``"always"`` every segment,
            ``"never"`` none (the clock's index, the lag at the events still not fed back).
        phase_gain: ``tvlqr_phase``: the gain in (0, 1] of the measured position in the filter of the body's
            advance (:class:`_PhaseTracker`; 1: the measured position alone).
    """

    extra_time: float = 0.5
    lookahead: int = 3
    friction_margin: float | None = None
    touchdown_window: float = 0.02
    touchdown_gain: float = 50.0
    touchdown_accel: float = 100.0
    impact_cone: float = 0.5
    force_margin: float = 1.0
    riser_margin: float = 0.01
    placement_window: float = 0.1
    placement_timing: float = 0.005
    placement_accel: float = 200.0
    placement_target: str = "hip"
    landing_window: float = 0.04
    landing_servo: bool = False
    landing_feet: int = 1
    clearance_window: float = 0.15
    clearance_margin: float = 0.01
    phase_min_advance: float = 0.01
    phase_advance: str = "flight"
    phase_gain: float = 0.1

    def __post_init__(self) -> None:
        if not (self.extra_time >= 0 and math.isfinite(self.extra_time)):
            raise InvalidValueError("extra_time", self.extra_time, "a time >= 0 [s]")
        if self.lookahead < 1:
            raise InvalidValueError("lookahead", self.lookahead, "a number of segments >= 1")
        if self.friction_margin is not None and not 0 < self.friction_margin <= 1:
            raise InvalidValueError("friction_margin", self.friction_margin, "a share in (0, 1]")
        for key in (
            "touchdown_window",
            "touchdown_gain",
            "touchdown_accel",
            "placement_window",
            "placement_accel",
            "landing_window",
            "clearance_window",
        ):
            value = getattr(self, key)
            if not (value > 0 and math.isfinite(value)):
                raise InvalidValueError(key, value, "a positive number")
        if not (self.force_margin >= 0 and math.isfinite(self.force_margin)):
            raise InvalidValueError("force_margin", self.force_margin, "a force >= 0 [N]")
        if self.landing_feet not in (1, 2):
            raise InvalidValueError("landing_feet", self.landing_feet, "1 or 2 feet")
        if self.placement_target not in PLACEMENT_TARGETS:
            raise UnknownNameError("placement target", self.placement_target, PLACEMENT_TARGETS)
        for key in ("riser_margin", "placement_timing", "clearance_margin", "phase_min_advance"):
            if not (getattr(self, key) >= 0 and math.isfinite(getattr(self, key))):
                raise InvalidValueError(key, getattr(self, key), "a number >= 0 [m or s]")
        if self.phase_advance not in PHASE_ADVANCE:
            raise UnknownNameError("phase advance", self.phase_advance, PHASE_ADVANCE)
        if not 0 < self.phase_gain <= 1:
            raise InvalidValueError("phase_gain", self.phase_gain, "a filter gain in (0, 1]")
        if not 0 < self.impact_cone <= 1:
            raise InvalidValueError("impact_cone", self.impact_cone, "a share of the friction coefficient in (0, 1]")


def _goal_test(problem: Problem) -> Callable[[FloatArray], bool]:
    goal = problem.goal
    space = getattr(goal, "task_space", None)
    if space is None:
        raise InvalidValueError("problem", problem.name, "a problem with a task-space goal (the bounding problem's)")
    center = np.asarray(goal.center, dtype=float)  # type: ignore[union-attr]
    radius = float(goal.radius)  # type: ignore[union-attr]
    return lambda x: bool(np.linalg.norm(np.asarray(space.project(x), dtype=float) - center) <= radius)


class _Stop:
    """The end of a run: the plan's duration, or up to ``extra_time`` later until the goal is reached."""

    def __init__(self, problem: Problem, duration: float, extra: float) -> None:
        self.reached = _goal_test(problem)
        self.duration = duration
        self.extra = extra
        self.goal_time: float | None = None

    def __call__(self, k: int, t: float, x: FloatArray) -> bool:
        if self.goal_time is None and self.reached(x):
            self.goal_time = t
        if t >= self.duration - 1e-12 and self.goal_time is not None:
            return True
        return t >= self.duration + self.extra - 1e-12


def _finish(run: Execution, stop: _Stop, nominal: NominalTrajectory) -> Execution:
    run.goal_time = stop.goal_time
    if run.status == "stopped":
        run.status = "crossed" if stop.goal_time is not None else "short of the goal"
    n = nominal.states.shape[1] // 2
    if len(run.torques):
        dt = np.diff(run.times)
        legs = run.states[:-1, n + 3 :]
        run.work = float(np.sum(np.abs(np.sum(run.torques * legs, axis=1)) * dt))
    within = run.times <= nominal.duration + 1e-12
    idx = np.clip(
        np.searchsorted(nominal.times, run.times[within] + 1e-12, side="right") - 1, 0, len(nominal.times) - 1
    )
    err = np.linalg.norm(run.states[within, :2] - nominal.states[idx, :2], axis=1)
    if len(err):
        run.tracking_rms = float(np.sqrt(np.mean(err**2)))
        run.tracking_max = float(np.max(err))
    return run


def _noise_source(perturbation: Perturbation, rng: np.random.Generator, nq: int) -> Callable[[], FloatArray]:
    return lambda: perturbation.noise(rng, nq)


def execute_open_loop(
    problem: Problem,
    nominal: NominalTrajectory,
    robot: Robot | ExecutionRobot,
    options: ExecutionOptions | None = None,
) -> Execution:
    """The plan's torques ``u*(t)`` on ``robot``, no feedback (module docstring)."""
    o = options or ExecutionOptions()
    plant = Plant(_dynamics(problem), robot)
    stop = _Stop(problem, nominal.duration, o.extra_time)
    starts = nominal.boundary_times[1:]
    run = plant.run(
        nominal.states[0],
        lambda k, t, x, c: nominal.torques[nominal.time_index(t)],
        reanchor=_time_boundaries(starts),
        stop=stop,
        method="open_loop",
    )
    return _finish(run, stop, nominal)


def _time_boundaries(starts: Sequence[float]) -> Callable[[int, float], bool]:
    """``reanchor`` at the first step at or after each of ``starts`` [s] (the primitives' starts)."""
    pending = list(starts)

    def at(k: int, t: float) -> bool:
        hit = False
        while pending and t >= pending[0] - 1e-12:
            pending.pop(0)
            hit = True
        return hit

    return at


class _ModeTracker:
    """The nominal step the executed robot is at: indexed by contact mode and the time since its event."""

    def __init__(self, nominal: NominalTrajectory, lookahead: int) -> None:
        self.nominal = nominal
        self.lookahead = lookahead
        self.segment = 0
        self.since = 0.0  # the execution's time of the event that started the current segment [s]
        self.legs = nominal.steps[0].start
        self.matched = True

    def index(self, t: float, contacts: tuple[Contact, ...], y: FloatArray | None = None) -> tuple[int, bool]:
        """``(nominal step, whether the execution's mode is that step's)`` at time ``t`` [s] (the measured
        state ``y`` is not used: :class:`_PhaseTracker` reads it)."""
        nom = self.nominal
        legs = tuple(c.leg for c in contacts)
        if legs != self.legs:  # a contact event
            self.legs = legs
            name = mode_name(legs)
            last = min(self.segment + self.lookahead, len(nom.segments) - 1)
            found = next((s for s in range(self.segment + 1, last + 1) if nom.modes[nom.segments[s][0]] == name), None)
            self.matched = found is not None
            if found is not None:
                self.segment = found
                self.since = t
        if not self.matched:
            k = nom.time_index(t)
            return k, nom.modes[k] == mode_name(legs)
        a, b = nom.segments[self.segment]
        target = nom.times[a] + (t - self.since)
        k = int(np.searchsorted(nom.times[a:b], target + 1e-12, side="right")) - 1 + a
        return min(max(k, a), b - 1), True

    def time_left(self, t: float) -> float:
        """How long until the current segment's end on this clock [s] (negative: overdue; inf: no matched segment)."""
        nom = self.nominal
        if not self.matched:
            return math.inf
        a, b = nom.segments[self.segment]
        return float(nom.times[b] - (nom.times[a] + (t - self.since)))

    def landing(self, t: float) -> tuple[str, float]:
        """The leg whose touchdown ends the current segment, and how long until it on this clock [s]
        (negative: overdue), or ``("", inf)`` (no matched segment, or one that does not end in a touchdown)."""
        nom = self.nominal
        if not self.matched:
            return "", math.inf
        leg = nom.steps[nom.segments[self.segment][1] - 1].landing
        return (leg, self.time_left(t)) if leg else ("", math.inf)

    def reference(self, i: int) -> FloatArray:
        """The state the feedback tracks at nominal step ``i``: the plan's."""
        return self.nominal.states[i]


class _PhaseTracker(_ModeTracker):
    """The nominal step indexed by the plan's contact phase and the executed progress within it.

    The segment is :class:`_ModeTracker`'s (the executed contact mode selects the next plan segment of that
    mode, at most ``lookahead`` on; a mode the plan has not got next falls back to the time index, without
    feedback). Within the segment ``[a, b)`` the progress is the body's advance, not the clock: at the event
    that started it (and at the run's start) the measured body ``x_e`` is recorded and the advance ``s`` set
    to 0, then estimated by a complementary filter of the measured body velocity and position,
    ``s <- s + x' dt``, ``s <- s + g ((x - x_e) - s)`` with the gain ``g`` (``phase_gain``): a step's position
    noise, 1 mm, is as large as the body's advance over one step in stance, 0.1-1 mm, and the filter leaves
    ``sqrt(g / (2 - g))`` of it (0.23 for 0.1), while the velocity alone drifts from the position where the
    stance constraints project the positions (0.1-1 % of the advance). At every step the reference is the
    step ``k`` whose ``c_k`` is nearest ``s``, where ``c_k = max_{a <= j <= k} (x*_j - x*_a)`` is the plan's
    body advance since the segment began (made monotone). Where ``c`` is flat (the plan's body not
    advancing: equal ``c_k`` over a stretch of steps) the clock since the event picks the step within the
    stretch; the reference never moves back within a segment, and holds the segment's last step once the executed advance
    passes the plan's. A segment whose body advances less than ``min_advance`` [m] in all is indexed by the
    clock (:class:`_ModeTracker`). The reference state's body ``x`` is the plan's shifted by the lag at the
    event, ``d = x_e - x*_a``, so the feedback does not pull the body towards the plan's absolute position
    either: a late touchdown re-synchronises the reference instead of leaving it a phase ahead. The time
    left in the segment (:meth:`time_left`, the placement's and the servo's clock) is the plan's from the
    reference on, ``t*_b - t_ref``, with ``t_ref`` interpolated in the reference step by the advance.
    """

    def __init__(
        self, nominal: NominalTrajectory, lookahead: int, min_advance: float, gain: float, advance: str = "flight"
    ) -> None:
        super().__init__(nominal, lookahead)
        x = nominal.states[:, 0]
        #: ``c`` of each segment over its states ``a .. b`` (the end state included)
        self.advance = [np.maximum.accumulate(x[a : b + 1] - x[a]) for a, b in nominal.segments]
        self.min_advance = float(min_advance)
        self.gain = float(gain)
        self.which = advance
        self.synced = -1  # the segment whose event the origin was recorded at
        self.origin = 0.0  # the measured body x at that event [m]
        self.offset = 0.0  # x_e - x*_a [m]
        self.progress = 0.0  # s, the body's advance since that event, integrated from its measured velocity [m]
        self.last = 0.0  # the time of the last call [s]
        self.step = 0  # the reference step
        self.ref_time = 0.0  # the reference's time on the plan's clock [s]
        self.by_clock = False
        self.off_clock = 0  # steps whose reference is not the clock's (a counter)
        self.lag = 0.0  # the largest |offset| [m]

    def index(self, t: float, contacts: tuple[Contact, ...], y: FloatArray | None = None) -> tuple[int, bool]:
        k, same = super().index(t, contacts)
        if not self.matched or y is None:
            return k, same
        nom = self.nominal
        a, b = nom.segments[self.segment]
        c = self.advance[self.segment]
        if self.synced != self.segment:  # an executed event (or the start): re-synchronise
            self.synced = self.segment
            self.origin = float(y[0])
            self.offset = self.origin - float(nom.states[a, 0])
            self.lag = max(self.lag, abs(self.offset))
            self.progress, self.last = 0.0, t
            self.step = a
            flight = not nom.steps[a].start
            by_advance = self.which == "always" or (self.which == "flight" and flight)
            self.by_clock = not by_advance or bool(c[-1] < self.min_advance)
        if self.by_clock:
            self.step, self.ref_time = k, nom.times[a] + (t - self.since)
            return k, True
        n = len(y) // 2
        s = self.progress + float(y[n]) * (t - self.last)
        s += self.gain * (float(y[0]) - self.origin - s)
        self.progress, self.last = s, t
        last = b - 1 - a
        j = min(max(int(np.searchsorted(c, s, side="right")) - 1, 0), last)  # c_j <= s, or the first
        if j < last and c[j + 1] - s < s - c[j]:
            j += 1  # the nearest
        # a flat stretch of c (the plan's body not advancing): the clock picks the step within it
        lo = int(np.searchsorted(c, c[j] - PHASE_TOLERANCE, side="left"))
        hi = min(int(np.searchsorted(c, c[j] + PHASE_TOLERANCE, side="right")) - 1, last)
        j = min(max(k - a, lo), hi)
        j = max(j, self.step - a)
        self.off_clock += a + j != k
        self.step = a + j
        t0, t1 = float(nom.times[a + j]), float(nom.times[a + j + 1])
        dc = float(c[j + 1] - c[j])
        frac = min(max((s - float(c[j])) / dc, 0.0), 1.0) if dc > 0.0 else 0.0
        self.ref_time = t0 + frac * (t1 - t0)
        return self.step, True

    def time_left(self, t: float) -> float:
        """How long the plan goes on in the current segment from the reference [s] (inf: no matched segment)."""
        if not self.matched:
            return math.inf
        return float(self.nominal.times[self.nominal.segments[self.segment][1]] - self.ref_time)

    def reference(self, i: int) -> FloatArray:
        """The plan's state at step ``i`` with its body ``x`` shifted by the lag at the segment's event."""
        if not self.matched or self.offset == 0.0:
            return self.nominal.states[i]
        ref = self.nominal.states[i].copy()
        ref[0] += self.offset
        return ref


class TrackingMethod:
    """A TVLQR execution method (:data:`TRACKERS`), called as a function: ``execute_<name>(problem, nominal,
    gains, robot, perturbation, rng, options=None)``, :func:`_track` with the method's flags.

    Attributes:
        name: The method's name (a key of :data:`TRACKERS`).
        flags: Its flags there (touchdown servo, stance solve, placement, landing correction, swing clearance,
            phase-indexed reference).
    """

    def __init__(self, name: str, doc: str) -> None:
        self.name = name
        self.flags = TRACKERS[name]
        self.__name__ = self.__qualname__ = f"execute_{name}"
        self.__doc__ = doc

    def __call__(
        self,
        problem: Problem,
        nominal: NominalTrajectory,
        gains: TrackingGains,
        robot: Robot | ExecutionRobot,
        perturbation: Perturbation,
        rng: np.random.Generator,
        options: ExecutionOptions | None = None,
    ) -> Execution:
        """One run of ``nominal`` with the TVLQR ``gains`` on ``robot`` under ``perturbation``'s sensor noise
        (drawn from ``rng``), with ``options`` (default :class:`ExecutionOptions`)."""
        return _track(problem, nominal, gains, robot, perturbation, rng, options or ExecutionOptions(), *self.flags)


execute_tvlqr = TrackingMethod(
    "tvlqr", "The plan's torques with TVLQR feedback on noisy measurements, on ``robot`` (module docstring)."
)
execute_tvlqr_touchdown = TrackingMethod(
    "tvlqr_touchdown",
    "TVLQR with the stance feet kept and the landing feet servoed into an in-cone impact (module docstring).",
)
execute_tvlqr_stance = TrackingMethod(
    "tvlqr_stance",
    "TVLQR with the touchdown servo and the stance torques solved on the executed state (:class:`StanceSolver`).",
)
execute_tvlqr_placement = TrackingMethod(
    "tvlqr_placement",
    ":func:`execute_tvlqr_stance` with the first foot down from a flight placed (:class:`FootPlacement`).",
)
execute_tvlqr_landing = TrackingMethod(
    "tvlqr_landing",
    """:func:`execute_tvlqr_placement` with the touchdown servo replaced by the landing's velocity at contact
    predicted and corrected into the cone (:class:`AdmissibleLanding`).""",
)
execute_tvlqr_clearance = TrackingMethod(
    "tvlqr_clearance",
    """:func:`execute_tvlqr_landing` with the swing feet lifted over the risers before their treads
    (:class:`SwingClearance`).""",
)
execute_tvlqr_phase = TrackingMethod(
    "tvlqr_phase",
    """:func:`execute_tvlqr_placement` with the reference indexed by the plan's contact phase and the executed
    body's advance within it, re-synchronised at each executed contact event (:class:`_PhaseTracker`).""",
)
#: the TVLQR execution methods by name (as :data:`TRACKERS`)
TRACKING_METHODS: dict[str, TrackingMethod] = {
    m.name: m
    for m in (
        execute_tvlqr,
        execute_tvlqr_touchdown,
        execute_tvlqr_stance,
        execute_tvlqr_placement,
        execute_tvlqr_landing,
        execute_tvlqr_clearance,
        execute_tvlqr_phase,
    )
}


def _track(
    problem: Problem,
    nominal: NominalTrajectory,
    gains: TrackingGains,
    robot: Robot | ExecutionRobot,
    perturbation: Perturbation,
    rng: np.random.Generator,
    o: ExecutionOptions,
    touchdown: bool,
    stance: bool = False,
    placement: bool = False,
    landing: bool = False,
    clearance: bool = False,
    phase: bool = False,
) -> Execution:
    """TVLQR along ``nominal``; ``touchdown``: with :class:`TouchdownServo` and the stance feet kept;
    ``stance``: the stance torques from :class:`StanceSolver` (after the servo), :func:`stance_safe_torque`
    only where it finds none; ``placement``: with :class:`FootPlacement` (before the servo); ``landing``:
    :class:`AdmissibleLanding` instead of the servo; ``clearance``: :class:`SwingClearance` (after the
    placement, before the landing); ``phase``: the reference indexed by the executed progress within the
    plan's contact phase (:class:`_PhaseTracker`) instead of the time since its event."""
    flags = (touchdown, stance, placement, landing, clearance, phase)
    method = next(name for name, f in TRACKERS.items() if f == flags)
    plant = Plant(_dynamics(problem), robot)
    stop = _Stop(problem, nominal.duration, o.extra_time)
    tracker = (
        _PhaseTracker(nominal, o.lookahead, o.phase_min_advance, o.phase_gain, o.phase_advance)
        if phase
        else _ModeTracker(nominal, o.lookahead)
    )
    noise = _noise_source(perturbation, rng, plant.nq)
    starts = nominal.boundary_times[1:]

    model = Plant(_dynamics(problem), problem.robot).contact  # the controller's (nominal) model
    margin = o.friction_margin if o.friction_margin is not None else problem.dynamics.options.friction_margin  # type: ignore[attr-defined]
    mu = margin * model.friction
    n = plant.nq
    scaled = [0]
    speed = problem.dynamics.options.touchdown_speed  # type: ignore[attr-defined]
    servo = TouchdownServo(model, o, speed, mu) if touchdown and (o.landing_servo or not landing) else None
    lander = AdmissibleLanding(model, o, speed, plant.options.integration_step) if landing else None
    solver = StanceSolver(model, mu, o.force_margin, plant.tau_max) if stance else None
    placer = FootPlacement(model, nominal, o) if placement else None
    lifter = SwingClearance(model, nominal, o) if clearance else None

    def torque(k: int, t: float, x: FloatArray, contacts: tuple[Contact, ...]) -> FloatArray:
        y = x + noise()
        i, same = tracker.index(t, contacts, y)
        u0 = np.clip(nominal.torques[i], -plant.tau_max, plant.tau_max)
        if not same:
            return u0
        u1 = np.clip(u0 - gains.K[i] @ (y - tracker.reference(i)), -plant.tau_max, plant.tau_max)
        u, changed = u1, False
        if contacts and solver is None:
            if servo is not None:
                u, changed = stance_safe_torque(
                    model, y[:n], y[n:], u0, u1, contacts, mu, plant.tau_max, o.force_margin
                )
            else:
                u, changed = friction_safe_torque(model, y[:n], y[n:], u0, u1, contacts, mu, plant.tau_max)
        scaled[0] += changed
        if placer is not None and tracker.matched:
            placed = placer.torques(y, u, contacts, tracker.segment, tracker.time_left(t))
            if placed is not None:
                u = np.clip(placed, -plant.tau_max, plant.tau_max)
        if lifter is not None and tracker.matched:
            lifted = lifter.torques(y, u, contacts, tracker.segment)
            if lifted is not None:
                u = np.clip(lifted, -plant.tau_max, plant.tau_max)
        if servo is not None:
            leg = servo.landing_leg(y, contacts, *tracker.landing(t))
            if leg:
                u = np.clip(servo.torques(y, u, contacts, leg), -plant.tau_max, plant.tau_max)
        if lander is not None:
            landed = lander.torques(y, u, contacts)
            if landed is not None:
                u = np.clip(landed, -plant.tau_max, plant.tau_max)
        if contacts and solver is not None:
            step = nominal.steps[i]
            held = {c.leg for c in step.contacts}
            solved = solver.torques(y[:n], y[n:], u, contacts, [leg for leg in step.start if leg not in held])
            if solved is None:
                solved, _ = stance_safe_torque(model, y[:n], y[n:], u0, u, contacts, mu, plant.tau_max, o.force_margin)
            scaled[0] += not np.array_equal(solved, u)
            u = np.clip(solved, -plant.tau_max, plant.tau_max)
        return u

    run = plant.run(
        nominal.states[0],
        torque,
        reanchor=_time_boundaries(starts),
        stop=stop,
        method=method,
    )
    run.scaled_steps = scaled[0]
    if servo is not None:
        run.servo_steps = servo.steps
    if solver is not None:
        run.releases, run.kept_releases, run.unsolved_steps = solver.releases, solver.kept, solver.failures
    if placer is not None:
        run.placed_steps = placer.steps
    if lander is not None:
        run.landing_steps = lander.steps
    if lifter is not None:
        run.lifted_steps = lifter.steps
    if isinstance(tracker, _PhaseTracker):
        run.phase_steps, run.phase_lag = tracker.off_clock, tracker.lag
    return _finish(run, stop, nominal)


def stance_safe_torque(
    model: ContactDynamics,
    q: FloatArray,
    v: FloatArray,
    u0: FloatArray,
    u1: FloatArray,
    contacts: tuple[Contact, ...],
    mu: float,
    tau_max: FloatArray,
    margin: float = 0.0,
) -> tuple[FloatArray, bool]:
    """:func:`friction_safe_torque`, and a stance foot that the feedforward ``u0`` keeps on the ground is not
    released by the feedback: when the model releases a contact under ``u1`` (its normal force would pull)
    but keeps every contact under ``u0``, the feedback is scaled to the largest share that keeps them all
    inside the cone (:func:`friction_safe_share`, which counts a release as unsafe).

    A foot released by the feedback alone is not a liftoff of the plan: it leaves the ground with the
    leg's full torque on it and, on the next step, falls back moving along the ground, an impact no
    friction cone holds (the slips at touchdown in double stance of round 3's development run).

    ``margin`` [N]: as in :func:`friction_safe_torque`.
    """
    f1 = model.forward(q, v, u1, contacts)
    if len(f1.contacts) < len(contacts) and len(model.forward(q, v, u0, contacts).contacts) == len(contacts):
        share = friction_safe_share(model, q, v, u0, u1, contacts, mu, margin)
        return u0 + share * (u1 - u0), True
    return friction_safe_torque(model, q, v, u0, u1, contacts, mu, tau_max, margin)


@dataclass
class _HeldSet:
    """The constrained dynamics of one held contact set, affine in the torques: ``a = a0 + A u``,
    ``f = f0 + F u`` (``f`` the ground forces ``(f_x, f_z)`` of each held foot, in leg order)."""

    legs: tuple[str, ...]
    a0: FloatArray
    A: FloatArray
    f0: FloatArray
    F: FloatArray


class StanceSolver:
    """Stance torques solved on the executed state: the nearest accelerations to the commanded ones whose
    ground forces lie inside the friction cone, all stance feet kept unless the plan lets one go.

    **The held dynamics.** On the controller's (nominal) model at the measured state ``(q, v)``, with the
    stance feet ``C`` held at rest where they are, the floating-base dynamics and the contact constraint

        M a - J_c^T f = S^T u - h,      J_c a = -J_c' v

    (``M`` the mass matrix, ``h`` gravity and velocity terms, ``S^T u`` the leg torques on the four leg
    joints, ``J_c`` the ``(x, z)`` rows of the stance feet's Jacobians, ``J_c' v`` their classical
    acceleration at ``a = 0``) form a linear system in ``(a, f)``: the accelerations and the forces are
    affine in the torques, ``a = a0 + A u`` and ``f = f0 + F u``, from one solve of the KKT matrix
    ``[[M, -J_c^T], [J_c, 0]]`` with five right-hand sides. Unlike the plant, the solve does not
    stabilise the constraint (Baumgarte): the contacts are sensed exactly and the plant keeps its stance
    feet on their anchors, so the position and velocity errors a noisy measurement shows at the feet
    are noise, and as accelerations (``K_p e + K_d J_c v``: about 1 m/s^2 for 1 mm and 0.02 m/s) they
    would shift the predicted forces by about the margin.

    **The solve.** The commanded accelerations are those of the reference torques ``u_r`` (TVLQR's:
    the plan's torques with the feedback, possibly with a landing leg servoed) with ``C`` held,
    ``a* = a0 + A u_r``: the plan's acceleration plus the response to the state error plus the
    feedback, what the LQR expects. The torques of the stance legs' joints (the free leg keeps its
    reference torques) are the least change ``du`` whose accelerations are nearest ``a*`` in the
    kinetic metric (Gauss's principle of least constraint),

        min  du^T (A_s^T M A_s + eps I) du   s.t.  |f_i . t_i| <= mu f_i . n_i - margin   for every held foot,

    and within the torque bounds (a bound is a side once the solve without it crosses it)
    (``A_s`` the columns of ``A`` of those joints; ``eps`` 1e-6 of the metric's mean diagonal picks,
    in double stance, the internal force between the feet that changes the torques least: the
    accelerations do not see it). Where the reference's forces are inside, ``du = 0``: the torques
    are TVLQR's. The cone sides are half-spaces of ``du``; the strictly convex problem's optimum is
    the KKT point of the first active set (at most four sides) whose multipliers are non-negative and
    whose point is feasible. The normal forces are then at least ``margin / mu`` > 0: no stance foot
    is released, whatever the feedforward or the feedback does (they are not projected, they are
    solved again).

    **A push-off.** When the plan's step at the tracker releases stance feet ``R`` (its contacts after
    the step lack them), the solve is made with ``C' = C \\ R`` held instead, ``a*`` the reference's with
    ``C'``, and two more kinds of sides: each foot of ``R``, held alone with ``C'``, would have to be
    pulled by at least ``RELEASE_FORCE + margin`` (so the plant releases it), and each freed foot's
    acceleration along its normal, ``n . (J_r a + J_r' v)``, points away from the ground (it lifts off,
    it does not slide: :meth:`Plant.falls_in`). The result is checked with the plant's release rule on
    the held dynamics (with ``C`` held, release the foot that pulls most, solve again, until none
    pulls) ending at ``C'``; otherwise, and when no torque meets every side, the feet are kept this
    step (the keeping solve above) and the release is tried again at the next.

    Args:
        model: The controller's (nominal) contact dynamics.
        mu: The friction coefficient of the cone the forces are kept in.
        margin: How far inside it [N].
        tau_max: The torque bounds (4,) [N m] (none: unbounded).

    Attributes:
        solves: Steps whose torques the solve changed (a counter); ``releases``: push-offs solved;
            ``kept``: push-offs refused (the feet kept that step); ``failures``: no feasible torque
            (:meth:`torques` returns None; the caller falls back).
    """

    def __init__(self, model: ContactDynamics, mu: float, margin: float, tau_max: FloatArray | None = None) -> None:
        import pinocchio as pin

        self._pin = pin
        self.model = model
        self.mu = float(mu)
        self.margin = float(margin)
        self.tau_max = np.full(model.nv - 3, np.inf) if tau_max is None else np.asarray(tau_max, dtype=float)
        self.data = model.model.createData()
        self._zero = np.zeros(model.nv)
        self.solves = self.releases = self.kept = self.failures = 0
        self._M = np.zeros((0, 0))
        self._h = np.zeros(0)
        self._J: dict[str, FloatArray] = {}
        self._drift: dict[str, FloatArray] = {}

    def kinematics(self, q: FloatArray, v: FloatArray) -> None:
        """``M``, ``h``, each foot's Jacobian rows and classical acceleration at ``a = 0``, at ``(q, v)``."""
        pin = self._pin
        model, data = self.model.model, self.data
        M = pin.crba(model, data, q)
        self._M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        self._h = np.array(pin.nonLinearEffects(model, data, q, v))
        pin.forwardKinematics(model, data, q, v, self._zero)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        rf = pin.LOCAL_WORLD_ALIGNED
        for leg in LEGS:
            fid = self.model.foot_id[leg]
            self._J[leg] = np.array(pin.getFrameJacobian(model, data, fid, rf)[0:3:2])
            self._drift[leg] = np.array(pin.getFrameClassicalAcceleration(model, data, fid, rf).linear[0:3:2])

    def held(self, legs: Sequence[str]) -> _HeldSet:
        """The held dynamics of ``legs`` (class docstring) at the state of the last :meth:`kinematics`."""
        M, h = self._M, self._h
        n = len(h)
        nu = n - 3
        rhs = np.zeros((n, nu + 1))
        rhs[:n, 0] = -h
        rhs[3:n, 1:] = np.eye(nu)
        legs = tuple(leg for leg in LEGS if leg in legs)
        if not legs:
            X = np.asarray(np.linalg.solve(M, rhs), dtype=np.float64)
            return _HeldSet(legs, X[:, 0], X[:, 1:], np.zeros(0), np.zeros((0, nu)))
        Jc = np.vstack([self._J[leg] for leg in legs])
        m = Jc.shape[0]
        K = np.zeros((n + m, n + m))
        K[:n, :n] = M
        K[:n, n:] = -Jc.T
        K[n:, :n] = Jc
        full = np.zeros((n + m, nu + 1))
        full[:n] = rhs
        full[n:, 0] = -np.concatenate([self._drift[leg] for leg in legs])
        X = np.asarray(np.linalg.solve(K, full), dtype=np.float64)
        return _HeldSet(legs, X[:n, 0], X[:n, 1:], X[n:, 0], X[n:, 1:])

    def _cone(self, hs: _HeldSet, contacts: Sequence[Contact]) -> tuple[FloatArray, FloatArray]:
        """The friction cone's sides ``c + G u <= 0`` of the held forces (``margin`` inside; with no margin,
        ``f . n >= 0`` too)."""
        normal = {c.leg: c.normal for c in contacts}
        rows_c, rows_g = [], []
        mu, margin = self.mu, self.margin
        for k, leg in enumerate(hs.legs):
            nx, nz = normal[leg]
            cn = hs.f0[2 * k] * nx + hs.f0[2 * k + 1] * nz
            gn = hs.F[2 * k] * nx + hs.F[2 * k + 1] * nz
            ct = hs.f0[2 * k] * nz - hs.f0[2 * k + 1] * nx
            gt = hs.F[2 * k] * nz - hs.F[2 * k + 1] * nx
            rows_c += [ct - mu * cn + margin, -ct - mu * cn + margin]
            rows_g += [gt - mu * gn, -gt - mu * gn]
            if margin <= 0.0:  # (else implied: f . n >= margin / mu)
                rows_c.append(-cn)
                rows_g.append(-gn)
        return np.array(rows_c), np.array(rows_g).reshape(-1, hs.A.shape[1])

    def torques(
        self,
        q: FloatArray,
        v: FloatArray,
        u_ref: FloatArray,
        contacts: tuple[Contact, ...],
        release: Sequence[str] = (),
    ) -> FloatArray | None:
        """The stance torques at the measured ``(q, v)`` (class docstring), or None: no torque keeps the
        forces of ``contacts`` inside the cone. ``release``: the stance feet the plan's step lets go."""
        self.kinematics(q, v)
        legs = tuple(c.leg for c in contacts)
        R = tuple(leg for leg in legs if leg in release)
        if R:
            u = self._release(u_ref, contacts, R)
            if u is not None:
                self.releases += 1
                self.solves += not np.array_equal(u, u_ref)
                return u
            self.kept += 1
        hs = self.held(legs)
        c, G = self._cone(hs, contacts)
        du = self._solve(hs, legs, c + G @ u_ref, G, u_ref)
        if du is None:
            self.failures += 1
            return None
        if np.any(du):
            self.solves += 1
        return u_ref + du

    def _columns(self, legs: Sequence[str]) -> list[int]:
        return [j - 3 for leg in legs for j in LEG_JOINTS[leg]]

    def _solve(
        self, hs: _HeldSet, legs: Sequence[str], c: FloatArray, G: FloatArray, u_ref: FloatArray
    ) -> FloatArray | None:
        """The least change ``du`` (4,) of the stance legs' joints (``legs``) in the kinetic metric with
        ``c + G du <= 0`` and ``u_ref + du`` within the torque bounds, or None. A bound is a side of the
        problem once the solve without it crosses it (at most three rounds)."""
        du = np.zeros(hs.A.shape[1])
        if c.max(initial=-1.0) <= 0.0:
            return du
        cols = self._columns(legs)
        As = hs.A[:, cols]
        H = As.T @ self._M @ As
        H += 1e-6 * max(float(np.trace(H)) / len(cols), 1e-12) * np.eye(len(cols))
        Gs = G[:, cols]
        lim = self.tau_max[cols]
        bounds: list[tuple[int, float]] = []  # (column, +1 upper / -1 lower)
        for _ in range(3):
            cb = np.array([sign * float(u_ref[cols[j]]) - float(lim[j]) for j, sign in bounds])
            Gb = np.zeros((len(bounds), len(cols)))
            for r, (j, sign) in enumerate(bounds):
                Gb[r, j] = sign
            step = _least_change(H, np.concatenate([c, cb]), np.vstack([Gs, Gb]))
            if step is None:
                return None
            out = u_ref[cols] + step
            over = [(j, 1.0 if out[j] > 0 else -1.0) for j in range(len(cols)) if abs(out[j]) > lim[j] + 1e-9]
            if not over or len(bounds) + len(over) > len(cols):
                break
            bounds += [b for b in over if b not in bounds]
        du[cols] = step
        return du

    def _release(self, u_ref: FloatArray, contacts: tuple[Contact, ...], R: tuple[str, ...]) -> FloatArray | None:
        """A push-off of the feet ``R`` (class docstring), or None."""
        legs = tuple(c.leg for c in contacts)
        kept = tuple(leg for leg in legs if leg not in R)
        normal = {c.leg: c.normal for c in contacts}
        hs = self.held(kept)
        rows_c, rows_g = [], []
        if kept:
            c, G = self._cone(hs, contacts)
            rows_c.append(c)
            rows_g.append(G)
        pull = RELEASE_FORCE + self.margin
        for r in R:
            nx, nz = normal[r]
            one = self.held((*kept, r))
            k = one.legs.index(r)
            # held alone with the kept feet, r's normal force pulls: f_n <= -pull
            rows_c.append(np.array([one.f0[2 * k] * nx + one.f0[2 * k + 1] * nz + pull]))
            rows_g.append((one.F[2 * k] * nx + one.F[2 * k + 1] * nz)[None, :])
            # freed, it accelerates away from the ground: -n . (J_r a + J_r' v) <= 0
            J, d = self._J[r], self._drift[r]
            acc0 = J @ hs.a0 + d
            accG = J @ hs.A
            rows_c.append(np.array([-(acc0[0] * nx + acc0[1] * nz)]))
            rows_g.append(-(accG[0] * nx + accG[1] * nz)[None, :])
        c = np.concatenate(rows_c)
        G = np.vstack(rows_g)
        du = self._solve(hs, legs, c + G @ u_ref, G, u_ref)
        if du is None:
            return None
        u = u_ref + du
        if self._released(u, contacts) != kept:
            return None
        return u

    def _released(self, u: FloatArray, contacts: tuple[Contact, ...]) -> tuple[str, ...]:
        """The feet the plant's release rule keeps under ``u`` on the held dynamics (class docstring)."""
        normal = {c.leg: c.normal for c in contacts}
        legs = [c.leg for c in contacts]
        while legs:
            hs = self.held(legs)
            f = hs.f0 + hs.F @ u
            fn = [f[2 * k] * normal[leg][0] + f[2 * k + 1] * normal[leg][1] for k, leg in enumerate(hs.legs)]
            worst = int(np.argmin(fn))
            if fn[worst] >= -RELEASE_FORCE:
                break
            legs.remove(hs.legs[worst])
        return tuple(leg for leg in LEGS if leg in legs)


def _least_change(H: FloatArray, c: FloatArray, G: FloatArray) -> FloatArray | None:
    """The ``du`` of least ``du^T H du`` (``H`` symmetric positive definite) with ``c + G du <= 0``, or None:
    the KKT point ``du = -H^-1 G_S^T lam`` of the first active set ``S`` (at most ``du``'s size sides,
    ``G_S H^-1 G_S^T lam = c_S``) whose multipliers are >= 0 and whose point satisfies every side."""
    Hi = np.linalg.inv(H)
    violated = [i for i in range(len(c)) if c[i] > 0.0]
    order = violated + [i for i in range(len(c)) if c[i] <= 0.0]
    for size in range(1, min(len(c), G.shape[1]) + 1):
        for S in combinations(order, size):
            GS = G[list(S)]
            try:
                lam = np.linalg.solve(GS @ Hi @ GS.T, c[list(S)])
            except np.linalg.LinAlgError:
                continue
            du = -Hi @ GS.T @ lam
            if np.all(lam >= -1e-12) and np.all(c + G @ du <= 1e-9):
                return du
    return None


def impact_cone_velocity(
    G: FloatArray, normal: tuple[float, float], vf: FloatArray, mu: float, speed: float
) -> FloatArray:
    """The landing foot velocity nearest ``vf`` whose impact impulse lies in the friction cone ``mu`` [m/s].

    The perfectly inelastic impact stops the foot with the impulse ``Lambda = -G^-1 v_f`` (``G`` the
    foot's inverse inertia, the stance feet held: :func:`inverse_inertia`). ``Lambda`` is in the cone
    spanned by ``n + mu t`` and ``n - mu t`` (``n`` the ground normal, ``t`` its tangent) exactly when
    ``v_f`` is in the cone spanned by ``w+ = -G (n + mu t)`` and ``w- = -G (n - mu t)`` (a linear map of a
    cone): ``vf`` itself when ``vf = a w+ + b w-`` with ``a, b >= 0``, else its Euclidean projection onto the
    nearer edge ray. A speed into the ground ``-v . n`` below ``speed`` is raised to it along the same ray
    (the foot must still arrive), along ``-G n`` (the impact-free direction) if the projection is 0.
    """
    n = np.array(normal, dtype=float)
    tg = np.array((n[1], -n[0]))
    wp, wm = -G @ (n + mu * tg), -G @ (n - mu * tg)
    ab = np.linalg.solve(np.column_stack((wp, wm)), vf)
    if ab.min() >= 0.0:
        v = np.array(vf, dtype=float)
    else:
        cands = [max(float(vf @ w) / float(w @ w), 0.0) * w for w in (wp, wm)]
        v = min(cands, key=lambda c: float(np.linalg.norm(vf - c)))
    vn = -float(v @ n)
    if vn < speed:
        v = v * (speed / vn) if vn > 1e-9 else -G @ n * (speed / float(n @ G @ n))
    return v


def inverse_inertia(M: FloatArray, Jf: FloatArray, Jc: FloatArray | None) -> FloatArray:
    """A landing foot's inverse inertia of the impact map, ``G = Jf M^-1 Jf^T``, or with stance feet (rows
    ``Jc``) held the Schur complement ``K_ff - K_fs K_ss^-1 K_sf`` of ``K = [Jc; Jf] M^-1 [Jc; Jf]^T``
    (as :func:`~ompl_taskspace.locomotion.bounding.task_space_control.impact_free_velocity`)."""
    if Jc is None:
        return Jf @ np.linalg.solve(M, Jf.T)
    J = np.vstack((Jc, Jf))
    K = J @ np.linalg.solve(M, J.T)
    k = Jc.shape[0]
    return K[k:, k:] - K[k:, :k] @ np.linalg.solve(K[:k, :k], K[:k, k:])


class TouchdownServo:
    """A landing foot's velocity servoed onto one whose impact impulse is inside the friction cone.

    **Which feet.** A free foot lands soon when the plan's touchdown that ends the tracked segment is
    less than ``touchdown_window`` ahead on the tracker's clock (or overdue: the executed robot lands
    late), or when its own gap ``g`` and speed into the ground ``v_n`` predict the impact sooner,
    ``g / v_n < touchdown_window`` (the phase read from the state: the robot lands early). Once the
    planned touchdown is overdue, the clock no longer says when it comes and the planned foot is due
    by its own gap and speed too, so the foot that does land first is the one servoed (an overdue
    planned foot otherwise held the servo while the other landed unservoed: docs/experiments.md E5,
    round 5).

    **Where to.** Its velocity target ``v*`` is :func:`impact_cone_velocity` of its present velocity
    (cone ``impact_cone * friction``, speed into the ground at least the primitive's ``touchdown_speed``),
    on the controller's (nominal) model and the measured state.

    **How.** With the contact set held, the foot's acceleration ``p'' = J_f v' + a_f`` is affine in the
    torques (the constrained dynamics are), ``p''(u + du) = p''(u) + D du_L`` for the landing leg's two
    joints ``L`` (``D`` 2 x 2, from one forward solve per joint, 1e-3 N m apart), and its joints' torques
    become ``u_L + D^-1 (a* - p''(u))``, ``a* = k (v* - p')`` with at most ``touchdown_accel``. The other
    leg keeps the TVLQR torques: the body's feedback is the stance legs' (the paper's transverse idea:
    the impact time is not fought, the impact is made admissible whenever it comes). On the development
    plans most of :func:`execute_tvlqr_touchdown`'s gain over TVLQR comes from :func:`stance_safe_torque`;
    the servo's share is within the noise, and without the kept stance it does worse (docs/experiments.md E5).

    Attributes:
        steps: Steps with a servoed foot so far (a counter).
    """

    def __init__(
        self, model: ContactDynamics, options: ExecutionOptions, speed: float, mu: float | None = None
    ) -> None:
        import pinocchio as pin

        self._pin = pin
        self.model = model
        self.options = options
        self.speed = float(speed)
        self.mu = mu  # the controller's friction cone: a landing inside it is left alone (None: always servoed)
        self.data = model.model.createData()
        self.steps = 0

    def landing_leg(self, y: FloatArray, contacts: tuple[Contact, ...], planned: str, t_left: float) -> str:
        """The free leg to servo at the measured state ``y`` (class docstring), or "".

        Of the free legs whose touchdown is due within ``touchdown_window`` (the planned one by
        ``t_left`` [s] on the tracker's clock until it is overdue, any by its gap over its speed into
        the ground), the one due first: the other's impact comes after that one has changed the velocities, with a
        different inverse inertia (the first foot then held), so it is servoed once the first is down.
        """
        cd = self.model
        n = cd.nv
        w = self.options.touchdown_window
        down = {c.leg for c in contacts}
        cd.update_kinematics(y[:n], y[n:])
        best, due = "", w
        for leg in LEGS:
            if leg in down:
                continue
            g, s = cd.gap(leg)
            fv = cd.foot_velocity(leg)
            vn = -(fv[0] * s.normal[0] + fv[1] * s.normal[1])
            t_hit = t_left if leg == planned else math.inf
            if vn > 0.0:
                own = max(g, 0.0) / vn
                # overdue on the tracker's clock, the planned foot lands when its own gap says
                t_hit = own if t_hit < 0.0 else min(t_hit, own)
            if t_hit < due:
                best, due = leg, t_hit
        return best

    def torques(self, y: FloatArray, u: FloatArray, contacts: tuple[Contact, ...], leg: str) -> FloatArray:
        """``u`` with the joints of ``leg`` servoing its foot (class docstring); ``u`` when the contact set
        would change within the finite differences or ``D`` is singular."""
        pin = self._pin
        cd = self.model
        o = self.options
        model, data = cd.model, self.data
        n = cd.nv
        q, v = y[:n], y[n:]
        fw0 = _foot_state(cd, data, q, v, u, contacts)
        rf = pin.LOCAL_WORLD_ALIGNED
        M = _mass_matrix(cd, data, q)
        Jc = None
        if fw0.contacts:
            Jc = np.vstack([pin.getFrameJacobian(model, data, cd.foot_id[c.leg], rf)[0:3:2] for c in fw0.contacts])
        cd.update_kinematics(q, v)
        fid = cd.foot_id[leg]
        Jf = pin.getFrameJacobian(model, data, fid, rf)[0:3:2]
        acc = pin.getFrameClassicalAcceleration(model, data, fid, rf).linear[0:3:2]
        vf = pin.getFrameVelocity(model, data, fid, rf).linear[0:3:2]
        _, s = cd.gap(leg)
        G = inverse_inertia(M, Jf, Jc)
        # do no harm: a landing whose impulse is inside the controller's friction cone as it comes (the plan's own
        # landing on the nominal model) keeps the torques it has; servoing it onto the narrower impact cone and
        # the primitive's touchdown speed made the unperturbed robot slip at its first landing
        if self.mu is not None and np.array_equal(impact_cone_velocity(G, s.normal, vf, self.mu, 0.0), vf):
            return u
        target = impact_cone_velocity(G, s.normal, vf, o.impact_cone * cd.friction, self.speed)
        # a correction of the foot's acceleration under u (not a replacement: a* = k (v* - p') alone stopped the
        # plan's own acceleration of the foot into the ground)
        a_star = acc + _at_most(o.touchdown_gain * (target - vf), o.touchdown_accel)
        out = _feet_acceleration_torques(cd, q, v, u, contacts, fw0, [leg], [Jf], [acc], [a_star])
        if out is None:
            return u
        self.steps += 1
        return out


def _tread_faces(terrain: Terrain, x: float, reach: float) -> tuple[float, float]:
    """``(left, right)`` [m]: the nearest vertical faces of ``terrain`` (:meth:`Terrain.risers` within ``reach``
    [m]; a face below 1 mm is none) at or behind ``x`` [m] and ahead of it, -inf / inf where there is none."""
    faces = [f[0] for f in terrain.risers(x - reach, x + reach) if f[2] - f[1] > 1e-3]
    return max((f for f in faces if f <= x), default=-math.inf), min((f for f in faces if f > x), default=math.inf)


def riser_clear_foothold(
    terrain: Terrain, x: float, radius: float, margin: float, around: float | None = None, reach: float = 0.2
) -> float:
    """The point of a tread nearest ``x`` [m] whose foot (a sphere of ``radius`` [m]) is ``margin`` [m] clear of
    the tread's risers.

    The tread is the stretch around ``around`` (default ``x``: a plan's foothold) between the nearest
    vertical faces (:meth:`Terrain.risers`, within ``reach`` [m]) behind it and ahead of it (a face
    below 1 mm is not one). ``x`` is moved into the part of it at least ``radius + margin`` from both
    faces (a tread too short to have one gives its middle). A foothold that clears is returned
    unchanged (every foothold on flat ground).
    """
    left, right = _tread_faces(terrain, x if around is None else around, reach)
    d = radius + margin
    lo, hi = left + d, right - d
    if lo > hi:
        return 0.5 * (left + right)
    return min(max(x, lo), hi)


class FootPlacement:
    """The first foot down from a flight, placed on its planned tread clear of risers and timed to the
    executed flight.

    A plan's touchdown is where and when the plan's body put the foot down; the executed body, perturbed,
    flies a different flight and lands earlier or later, and the plan's swing (tracked on its clock)
    brings the foot down elsewhere, on the rough boards onto a riser's edge (the stumbles of
    docs/experiments.md E5). Here, in flight, for the plan's landing foot of the tracked segment:

    * **when**: the executed touchdown is predicted from the measured body's ballistic flight: the leg's
      hip ``(x_h, z_h)`` moving at ``(x_h', z_h')`` falls until it is as high above the ground at the
      plan's foothold ``(x*, z*)`` as the plan's hip was above its foot at its touchdown (``-dz``): the
      later root ``T`` of ``z_h + z_h' T - g T^2 / 2 = z* - dz``;
    * **where**: ``placement_target`` ``"hip"``: the plan's foothold relative to its hip, where the executed
      hip will be then, ``x_h + x_h' T + dx`` (the plan's leg angle at touchdown kept); ``"plan"``: the
      plan's foothold ``x*`` itself. Either is moved along the plan's tread (the one under ``x*``) to the
      nearest point ``riser_margin`` clear of its risers (:func:`riser_clear_foothold`; the terrain read
      through :meth:`Terrain.risers` and :meth:`Terrain.height`), on the ground there;
    * **how**: once ``T`` is below ``placement_window`` and differs from the plan's time left on the
      tracker's clock by more than ``placement_timing`` (or the target was moved off a riser), until the
      touchdown servo takes over (``T`` below ``touchdown_window``), the foot's acceleration is the start
      of the cubic from its measured position and velocity to the target at ``T``, arriving straight
      down at the plan's landing speed ``v_t = (0, z_f')`` (``z_f'`` the foot's vertical velocity one
      step before the plan's touchdown; a foot arriving with the plan's velocity along the ground, up to
      0.9 m/s, went on over the servo's last 20 ms into the riser it had been placed clear of:
      docs/experiments.md E5, round 6): ``p'' = (6 (p_t - p) - T (4 p' + 2 v_t)) / T^2`` (at most
      ``placement_accel``), recomputed every step; its leg's joint torques are set to it
      (:func:`_feet_acceleration_torques`), the other leg's kept. A segment once placed stays placed.

    Attributes:
        steps: Steps with a placed foot (a counter); ``moved``: steps whose target was moved off a riser.
    """

    def __init__(self, model: ContactDynamics, nominal: NominalTrajectory, options: ExecutionOptions) -> None:
        import pinocchio as pin

        self._pin = pin
        self.model = model
        self.nominal = nominal
        self.options = options
        self.data = model.model.createData()
        self.gravity = -float(model.model.gravity.linear[2])
        self._plans: dict[int, tuple[str, FloatArray, float, float, FloatArray] | None] = {}
        self._placed: set[int] = set()
        self.steps = 0
        self.moved = 0

    def planned(self, segment: int) -> tuple[str, FloatArray, float, float, FloatArray] | None:
        """``(leg, foothold (x*, z*) [m], dx [m], dz [m], v_t [m/s])`` of the plan's touchdown that ends
        ``segment`` (``(dx, dz)`` the foot from its hip then, ``v_t`` the arrival velocity), or None."""
        if segment in self._plans:
            return self._plans[segment]
        nom, cd = self.nominal, self.model
        a, b = nom.segments[segment]
        leg = nom.steps[b - 1].landing
        out = None
        if leg:
            n = cd.nv
            cd.update_kinematics(nom.states[b][:n], nom.states[b][n:])
            foot, hip = cd.foot_position(leg), cd.hip_position(leg)
            cd.update_kinematics(nom.states[b - 1][:n], nom.states[b - 1][n:])
            v_t = np.array((0.0, cd.foot_velocity(leg)[1]))  # the plan's speed down, none along the ground
            out = (leg, foot, float(foot[0] - hip[0]), float(foot[1] - hip[1]), v_t)
        self._plans[segment] = out
        return out

    def target(self, leg: str, foothold: FloatArray, dx: float, dz: float) -> tuple[float, FloatArray, bool]:
        """``(T [s], target (x, z) [m], moved off a riser)`` (class docstring) at the state of the last
        ``update_kinematics`` (``T`` 0: no later root)."""
        cd = self.model
        o = self.options
        xh, zh = cd.hip_xz(leg)
        vx, vz = cd.frame_velocity_xz(cd.hip_id[leg])
        g = self.gravity
        disc = vz * vz + 2.0 * g * (zh - (float(foothold[1]) - dz))
        T = max((vz + math.sqrt(disc)) / g, 0.0) if disc >= 0.0 else 0.0
        x0 = float(foothold[0])
        x = xh + vx * T + dx if o.placement_target == "hip" else x0
        r = cd.foot_radius
        xt = riser_clear_foothold(cd.terrain, x, r, o.riser_margin, around=x0)
        return T, np.array((xt, cd.terrain.height(xt) + r)), xt != x

    def torques(
        self, y: FloatArray, u: FloatArray, contacts: tuple[Contact, ...], segment: int, t_left: float
    ) -> FloatArray | None:
        """``u`` with the landing leg placing its foot (class docstring), or None (not now)."""
        if contacts:
            return None
        plan = self.planned(segment)
        if plan is None:
            return None
        leg, foothold, dx, dz, v_t = plan
        pin = self._pin
        cd = self.model
        o = self.options
        n = cd.nv
        q, v = y[:n], y[n:]
        cd.update_kinematics(q, v)
        T, target, moved = self.target(leg, foothold, dx, dz)
        if not o.touchdown_window < T <= o.placement_window:
            return None
        if segment not in self._placed:
            if not moved and abs(T - t_left) <= o.placement_timing:
                return None
            self._placed.add(segment)
        self.moved += moved
        p, pv = cd.foot_position(leg), cd.foot_velocity(leg)
        a_star = _at_most((6.0 * (target - p) - T * (4.0 * pv + 2.0 * v_t)) / (T * T), o.placement_accel)
        model, data = cd.model, self.data
        fw0 = _foot_state(cd, data, q, v, u, contacts)
        rf = pin.LOCAL_WORLD_ALIGNED
        fid = cd.foot_id[leg]
        Jf = pin.getFrameJacobian(model, data, fid, rf)[0:3:2]
        acc = pin.getFrameClassicalAcceleration(model, data, fid, rf).linear[0:3:2]
        out = _feet_acceleration_torques(cd, q, v, u, contacts, fw0, [leg], [Jf], [acc], [a_star])
        if out is not None:
            self.steps += 1
        return out


def contact_time(gap: float, speed: float, accel: float) -> float:
    """The first time ``t > 0`` [s] at which a foot ``gap`` [m] above the ground, moving into it at ``speed``
    [m/s] and accelerating into it at ``accel`` [m/s^2], reaches it: the smaller positive root of
    ``gap = speed t + accel t^2 / 2``, written ``t = 2 gap / (speed + sqrt(speed^2 + 2 accel gap))`` (no
    cancellation for either sign of ``accel``); inf when it does not reach it (``speed^2 + 2 accel gap < 0``, or
    moving away without accelerating back). A foot at or in the ground (``gap <= 0``) reaches it at once when it
    moves into it, and when it moves out (a foot lifting off) when it is back, ``-2 speed / accel`` later."""
    if gap <= 0.0:
        if speed > 0.0:
            return 0.0
        return -2.0 * speed / accel if accel > 0.0 else math.inf
    disc = speed * speed + 2.0 * accel * gap
    if disc < 0.0:
        return math.inf
    den = speed + math.sqrt(disc)
    return 2.0 * gap / den if den > 0.0 else math.inf


def _foot_state(
    cd: ContactDynamics, data: Any, q: FloatArray, v: FloatArray, u: FloatArray, contacts: tuple[Contact, ...]
) -> Any:
    """The forward dynamics of ``u`` with ``contacts`` held, and the kinematics of ``data`` at ``(q, v)`` with their
    accelerations (frame Jacobians, placements): the feet's classical accelerations under ``u``."""
    pin = cd._pin
    fw0 = cd.forward(q, v, u, contacts)
    pin.forwardKinematics(cd.model, data, q, v, fw0.a)
    pin.computeJointJacobians(cd.model, data, q)
    pin.updateFramePlacements(cd.model, data)
    return fw0


def _mass_matrix(cd: ContactDynamics, data: Any, q: FloatArray) -> FloatArray:
    """The joint-space inertia ``M(q)`` of ``cd``'s model, symmetric (Pinocchio's ``crba`` fills ``data``'s upper
    triangle only)."""
    M = cd._pin.crba(cd.model, data, q)
    return np.triu(M) + np.triu(M, 1).T


def _at_most(a: FloatArray, limit: float) -> FloatArray:
    """``a`` scaled down, in place, to the Euclidean norm ``limit`` where it is longer (its direction kept)."""
    norm = float(np.linalg.norm(a))
    if norm > limit:
        a *= limit / norm
    return a


class AdmissibleLanding:
    """Landing feet's velocities at contact predicted under the present torques and moved into the friction
    cone, on their tread, over the time left to contact (the primitive's landing,
    :meth:`TaskSpaceController._touchdown_rows`, on the executed robot).

    **When.** Each free foot's contact is predicted from its own state: with its clearance ``g`` above the
    terrain (:meth:`Terrain.closest` at the foot, the normal ``n`` there), its speed into the ground
    ``s = -p_f' . n`` and its acceleration into it under the present torques ``a = -p_f'' . n``, the contact
    time ``t_c`` is the first root of ``g = s t + a t^2 / 2`` (:func:`contact_time`); the feet due within
    ``landing_window`` are corrected (the first due, or ``landing_feet`` of them in the order they land).

    **What.** A foot's velocity at contact under the present torques is ``w = p_f' + p_f'' t_c`` (``t_c`` at
    least one integration step, over which the torques are held), and the impact impulse it would get is
    ``Lambda = -G^-1 w`` (``G`` the foot's inverse inertia on the controller's nominal model at the measured
    state, the stance feet held: :func:`inverse_inertia`), where it lands ``x_f + (x_f' + w_x) t_c / 2``. A
    landing whose impulse lies in the cone of ``impact_cone`` times the friction coefficient, on the part of
    its tread ``riser_margin`` clear of the risers (:meth:`tread`), is left alone. Otherwise ``w`` is replaced
    by the nearest velocity that meets both, at least ``min(touchdown_speed, s_w)`` into the ground (``s_w``
    the speed of ``w``; :meth:`target`), and the foot's acceleration becomes ``p_f'' + (w* - w) / t_c`` (at
    most ``touchdown_accel``): the correction reaches ``w*`` at the predicted contact, recomputed every step
    (a time-to-go law). The legs' joints take it (:func:`_feet_acceleration_torques`; a foot not corrected
    keeps its acceleration).

    **Two feet due** (``landing_feet`` 2). The second foot lands after the first foot's impact has changed the velocities and with
    that foot held: its ``w`` gets the jump ``J_2 dv`` of the first impact (``dv = -M^-1 J^T K^-1 (0, w_1*)``,
    the feet before it held) and its ``G`` the first foot held.

    Unlike :class:`TouchdownServo`, which drives the foot's present velocity toward the cone at a fixed gain
    (and to a standstill of its acceleration when it is admissible), the prediction includes the acceleration
    the torques give until contact (the body's rotation and the leg's swing both move the foot), and what is
    left of the correction is spread over the time that is left. With ``landing_servo`` the servo runs first
    and the correction is made on its torques.

    Attributes:
        steps: Steps whose torques the correction changed (a counter); ``admissible``: steps with a foot due
            whose predicted landing was left alone.
    """

    def __init__(self, model: ContactDynamics, options: ExecutionOptions, speed: float, step: float) -> None:
        self.model = model
        self.options = options
        self.speed = float(speed)
        self.step = float(step)
        self.data = model.model.createData()
        self.steps = 0
        self.admissible = 0

    def due(self, contacts: tuple[Contact, ...]) -> list[tuple[float, str, Any]]:
        """``(t_c [s], leg, surface point)`` of each free foot that reaches the ground (class docstring), the
        first first; the kinematics of :attr:`data` (with the accelerations) and of the model as the last
        :func:`_foot_state` and ``update_kinematics`` left them."""
        cd, data = self.model, self.data
        pin = cd._pin
        down = {c.leg for c in contacts}
        out = []
        for leg in LEGS:
            if leg in down:
                continue
            g, s = cd.gap(leg)
            fid = cd.foot_id[leg]
            vf = pin.getFrameVelocity(cd.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear[0:3:2]
            acc = pin.getFrameClassicalAcceleration(cd.model, data, fid, pin.LOCAL_WORLD_ALIGNED).linear[0:3:2]
            nx, nz = s.normal
            tc = contact_time(g, -(vf[0] * nx + vf[1] * nz), -(acc[0] * nx + acc[1] * nz))
            if tc < math.inf:
                out.append((tc, leg, s))
        return sorted(out, key=lambda e: e[0])

    def tread(self, x: float) -> tuple[float, float]:
        """``(lo, hi)`` [m]: where on the tread under ``x`` [m] a foot's centre is ``riser_margin`` clear of its
        risers (:meth:`Terrain.risers` within 0.2 m, faces below 1 mm none; the sphere's radius and the margin
        from each face); ``(-inf, inf)`` without risers near."""
        cd = self.model
        left, right = _tread_faces(cd.terrain, x, 0.2)
        d = cd.foot_radius + self.options.riser_margin
        return left + d, right - d

    def target(
        self,
        G: FloatArray,
        normal: tuple[float, float],
        w: FloatArray,
        where: tuple[float, float, float, float, float] | None = None,
    ) -> FloatArray | None:
        """The velocity at contact to aim at instead of ``w`` (class docstring), or None: ``w``'s impulse
        ``-G^-1 w`` is inside the cone already (and the foot lands inside ``where``'s bounds).

        ``where``: ``(x_f, x_f', t_c, lo, hi)``, the foot's position and speed along x now, the time to contact
        and where its centre may land (:meth:`tread`): under a constant acceleration the foot lands at
        ``x_f + (x_f' + w_x) t_c / 2``, a half-plane of ``w`` on each side. The target is then the nearest
        velocity inside the cone, at least the minimum speed into the ground and landing within the bounds
        (a least-distance problem in the plane: :func:`_project` over those half-planes), or the cone's alone
        (:func:`impact_cone_velocity`) when they have no common point.
        """
        mu = self.options.impact_cone * self.model.friction
        Gi = np.linalg.inv(G)
        lam = -Gi @ w
        n = np.array(normal, dtype=float)
        tg = np.array((n[1], -n[0]))
        landing = math.nan if where is None else where[0] + 0.5 * (where[1] + float(w[0])) * where[2]
        on_tread = where is None or not (landing < where[3] or landing > where[4])
        if abs(float(lam @ tg)) <= mu * float(lam @ n) and on_tread:
            return None
        into = -float(w @ n)
        speed = min(self.speed, into) if into > 0.0 else self.speed
        if where is not None:
            # half-planes a + g . dw <= 0 of the change dw = w* - w
            rows_a, rows_g = [], []
            for side in (tg - mu * n, -tg - mu * n):  # side . Lambda <= 0, Lambda = -G^-1 (w + dw)
                rows_a.append(float(side @ lam))
                rows_g.append(-(side @ Gi))
            rows_a.append(float(w @ n) + speed)  # -(w + dw) . n >= speed
            rows_g.append(n)
            half = 0.5 * where[2]
            for bound, sign in ((where[3], -1.0), (where[4], 1.0)):
                if math.isfinite(bound):
                    rows_a.append(sign * (landing - bound))
                    rows_g.append(np.array((sign * half, 0.0)))
            dw = _project(np.array(rows_a), np.array(rows_g))
            if dw is not None:
                return w + dw
        return impact_cone_velocity(G, normal, w, mu, speed)

    def torques(self, y: FloatArray, u: FloatArray, contacts: tuple[Contact, ...]) -> FloatArray | None:
        """``u`` with the landing legs' joints correcting their feet's velocities at contact (class docstring),
        or None (no foot due, every landing due admissible, or the contact set would change within the
        differences)."""
        cd, data, o = self.model, self.data, self.options
        pin = cd._pin
        n = cd.nv
        q, v = y[:n], y[n:]
        fw0 = _foot_state(cd, data, q, v, u, contacts)
        cd.update_kinematics(q, v)
        due = [e for e in self.due(contacts) if e[0] < o.landing_window][: o.landing_feet]
        if not due:
            return None
        rf = pin.LOCAL_WORLD_ALIGNED
        M = _mass_matrix(cd, data, q)
        held = [np.asarray(pin.getFrameJacobian(cd.model, data, cd.foot_id[c.leg], rf)[0:3:2]) for c in fw0.contacts]
        legs, accels, targets, rows = [], [], [], []
        jump = np.zeros(n)  # the velocity change of the impacts before (the first foot's, for the second)
        changed = False
        for tc, leg, surface in due:
            fid = cd.foot_id[leg]
            Jf = np.asarray(pin.getFrameJacobian(cd.model, data, fid, rf)[0:3:2])
            acc = pin.getFrameClassicalAcceleration(cd.model, data, fid, rf).linear[0:3:2]
            vf = pin.getFrameVelocity(cd.model, data, fid, rf).linear[0:3:2]
            pf = data.oMf[fid].translation[0:3:2]
            tc = max(tc, self.step)
            w = vf + acc * tc + Jf @ jump
            G = inverse_inertia(M, Jf, np.vstack(held) if held else None)
            lo, hi = self.tread(float(pf[0]))
            w_star = self.target(G, surface.normal, w, (float(pf[0]), float(vf[0]), tc, lo, hi))
            a_star = np.array(acc, dtype=float)
            if w_star is not None:
                changed = True
                a_star = _at_most(a_star + (w_star - w) / tc, o.touchdown_accel)
            else:
                w_star = w
            legs.append(leg)
            accels.append(np.array(acc, dtype=float))
            targets.append(a_star)
            rows.append(Jf)
            # the impact of this foot, at w*, with the feet before it held: v+ = v- + M^-1 J^T Lambda
            J = np.vstack([*held, Jf])
            K = J @ np.linalg.solve(M, J.T)
            rhs = np.concatenate([np.zeros(2 * len(held)), w_star])
            jump = jump - np.linalg.solve(M, J.T @ np.linalg.solve(K, rhs))
            held.append(Jf)
        if not changed:
            self.admissible += 1
            return None
        out = _feet_acceleration_torques(cd, q, v, u, contacts, fw0, legs, rows, accels, targets)
        if out is not None:
            self.steps += 1
        return out


def _feet_acceleration_torques(
    cd: ContactDynamics,
    q: FloatArray,
    v: FloatArray,
    u: FloatArray,
    contacts: tuple[Contact, ...],
    fw0: Any,
    legs: Sequence[str],
    Jf: Sequence[FloatArray],
    accels: Sequence[FloatArray],
    a_star: Sequence[FloatArray],
) -> FloatArray | None:
    """``u`` with the two joints ``L`` of each leg of ``legs`` changed so that their feet's accelerations are
    ``a_star`` (one target [m/s^2] per leg; a single foot is the list of one leg).

    With the contact set held the constrained dynamics are affine in the torques, and so is a foot's
    acceleration ``J_f v' + a_f``: ``acc + D du_L`` (``acc`` the stacked ``accels`` under ``u``, rows ``Jf`` the
    feet's Jacobians, ``fw0`` the forward dynamics under ``u``; ``D`` square, ``2 len(legs)`` on a side, from
    one forward solve per joint, 1e-3 N m apart), and ``du_L = D^-1 (a* - acc)``. None when the contact set
    would change within the differences or ``D`` is singular."""
    acc = np.concatenate(accels)
    J = np.vstack(Jf)
    cols = [j - 3 for leg in legs for j in LEG_JOINTS[leg]]
    D = np.empty((len(cols), len(cols)))
    step = 1e-3  # [N m]: the accelerations are affine in the torques for a held contact set
    for c, j in enumerate(cols):
        e = np.zeros(len(u))
        e[j] = step
        fw = cd.forward(q, v, u + e, contacts)
        if fw.contacts != fw0.contacts:
            return None
        D[:, c] = J @ (fw.a - fw0.a) / step
    try:
        du = np.linalg.solve(D, np.concatenate(a_star) - acc)
    except np.linalg.LinAlgError:
        return None
    out = np.array(u, dtype=float)
    out[cols] += du
    return out


def next_foothold(
    nominal: NominalTrajectory, model: ContactDynamics, leg: str, segment: int, lookahead: int
) -> float | None:
    """The x [m] of the plan's next touchdown of ``leg`` that ends ``segment`` or one of the ``lookahead``
    segments after it (the foot's centre at the touchdown), or None."""
    n = model.nv
    for s in range(segment, min(segment + lookahead, len(nominal.segments) - 1) + 1):
        b = nominal.segments[s][1]
        if nominal.steps[b - 1].landing == leg:
            model.update_kinematics(nominal.states[b][:n], nominal.states[b][n:])
            return float(model.foot_position(leg)[0])
    return None


class SwingClearance:
    """A swing foot lifted over the next riser's corner between it and its landing tread.

    The plan's swing clears the terrain on the plan's clock; the executed foot, tracked on that clock from
    a body that flies a different flight, passes a riser lower or sooner and clips its top corner (the
    front feet's stumbles in flight on the rough boards: docs/experiments.md E5, round 6). Here, for every
    free foot, through the terrain's own queries only (:meth:`Terrain.risers`, :meth:`Terrain.height`):

    * **which riser**: the foot's landing tread is the one of the plan's next touchdown of that leg
      (:func:`next_foothold`, moved along its tread clear of risers by :func:`riser_clear_foothold`, as
      :class:`FootPlacement` aims it); the riser is the first vertical face (taller than 1 mm) strictly
      between the foot's centre ``x_f`` and that tread, in the direction the foot moves toward it. A foot that
      does not move toward its tread, or has no riser before it, is left alone;
    * **the check**: at its present horizontal speed ``x_f'`` and acceleration ``x_f''`` (under the present
      torques) the foot reaches the corner ``(x_r, z_r)`` (``z_r`` the face's top) after ``T``, the first root of
      ``x_r - x_f = x_f' T + x_f'' T^2 / 2`` (:func:`contact_time`); its sphere (radius ``r``) clears the corner by
      ``clearance_margin`` ``d`` when its centre passes above the circle of radius ``r + d`` about the corner:
      at the three points of it ``x_r - (r + d)``, ``x_r - (r + d) / sqrt 2`` and ``x_r`` the centre must be at
      least ``z_r``, ``z_r + (r + d) / sqrt 2`` and ``z_r + r + d`` high. With its present vertical velocity and
      acceleration the centre is at ``z_f + z_f' T_i + z_f'' T_i^2 / 2`` at each point's time ``T_i``;
    * **the lift**: once the corner is less than ``clearance_window`` ahead at the present speed (its distance
      over ``x_f'``), when a point ahead is
      missed, the foot's vertical acceleration is raised to the least one that meets every point ahead,
      ``max_i 2 (z_i - z_f - z_f' T_i) / T_i^2``, its horizontal acceleration kept (at most
      ``placement_accel`` in all); the leg's joints take it (:func:`_feet_acceleration_torques`), the other
      leg keeps its torques. A foot that clears is left alone.

    Attributes:
        steps: Steps with a lifted foot (a counter).
    """

    def __init__(self, model: ContactDynamics, nominal: NominalTrajectory, options: ExecutionOptions) -> None:
        self.model = model
        self.nominal = nominal
        self.options = options
        self.data = model.model.createData()
        self.steps = 0
        self._treads: dict[tuple[str, int], float | None] = {}

    def tread(self, leg: str, segment: int) -> float | None:
        """The x [m] of ``leg``'s landing target on its next planned tread (class docstring), or None."""
        key = (leg, segment)
        if key not in self._treads:
            cd = self.model
            x = next_foothold(self.nominal, cd, leg, segment, self.options.lookahead)
            self._treads[key] = (
                None if x is None else riser_clear_foothold(cd.terrain, x, cd.foot_radius, self.options.riser_margin)
            )
        return self._treads[key]

    def corner(self, x_f: float, x_t: float) -> tuple[float, float] | None:
        """``(x_r, z_r)`` of the first riser strictly between ``x_f`` and ``x_t`` [m] in the direction from one
        to the other (its top), or None."""
        faces = [f for f in self.model.terrain.risers(min(x_f, x_t), max(x_f, x_t)) if f[2] - f[1] > 1e-3]
        faces = [f for f in faces if min(x_f, x_t) < f[0] < max(x_f, x_t)]
        if not faces:
            return None
        f = faces[0] if x_t > x_f else faces[-1]
        return float(f[0]), float(f[2])

    def lift(self, p: FloatArray, pv: FloatArray, acc: FloatArray, x_t: float) -> float | None:
        """The vertical acceleration [m/s^2] that clears the next corner (class docstring), or None (clear, or
        nothing to clear within ``clearance_window``)."""
        o = self.options
        c = self.corner(float(p[0]), x_t)
        if c is None:
            return None
        x_r, z_r = c
        sgn = 1.0 if x_t > p[0] else -1.0
        speed = sgn * float(pv[0])
        if speed <= 0.0 or sgn * (x_r - float(p[0])) > o.clearance_window * speed:
            return None
        d = self.model.foot_radius + o.clearance_margin
        s2 = d / math.sqrt(2.0)
        need = -math.inf
        for ahead, height in ((d, z_r), (s2, z_r + s2), (0.0, z_r + d)):
            T = contact_time(sgn * (x_r - sgn * ahead - float(p[0])), speed, sgn * float(acc[0]))
            if not 0.0 < T < math.inf:
                continue
            if float(p[1]) + float(pv[1]) * T + 0.5 * float(acc[1]) * T * T >= height:
                continue
            need = max(need, 2.0 * (height - float(p[1]) - float(pv[1]) * T) / (T * T))
        return None if need == -math.inf else need

    def torques(self, y: FloatArray, u: FloatArray, contacts: tuple[Contact, ...], segment: int) -> FloatArray | None:
        """``u`` with a swing foot lifted over its next riser (class docstring), or None (no foot to lift)."""
        cd, data, o = self.model, self.data, self.options
        pin = cd._pin
        n = cd.nv
        q, v = y[:n], y[n:]
        down = {c.leg for c in contacts}
        free = [leg for leg in LEGS if leg not in down]
        targets = {leg: self.tread(leg, segment) for leg in free}
        if all(x is None for x in targets.values()):
            return None
        fw0 = None
        out = None
        rf = pin.LOCAL_WORLD_ALIGNED
        for leg in free:
            x_t = targets[leg]
            if x_t is None:
                continue
            if fw0 is None:
                fw0 = _foot_state(cd, data, q, v, u, contacts)
            fid = cd.foot_id[leg]
            p = data.oMf[fid].translation[0:3:2]
            pv = pin.getFrameVelocity(cd.model, data, fid, rf).linear[0:3:2]
            acc = pin.getFrameClassicalAcceleration(cd.model, data, fid, rf).linear[0:3:2]
            az = self.lift(p, pv, acc, x_t)
            if az is None:
                continue
            a_star = _at_most(np.array((float(acc[0]), az)), o.placement_accel)
            Jf = pin.getFrameJacobian(cd.model, data, fid, rf)[0:3:2]
            lifted = _feet_acceleration_torques(cd, q, v, u, contacts, fw0, [leg], [Jf], [acc], [a_star])
            if lifted is not None:
                u, out = lifted, lifted
                fw0 = None  # the other foot's accelerations under the new torques
                self.steps += 1
        return out


def friction_safe_share(
    model: ContactDynamics,
    q: FloatArray,
    v: FloatArray,
    u0: FloatArray,
    u1: FloatArray,
    contacts: tuple[Contact, ...],
    mu: float,
    margin: float = 0.0,
) -> float:
    """The largest ``s`` in ``[0, 1]`` whose torques ``u0 + s (u1 - u0)`` keep the predicted ground forces
    of ``contacts`` inside the friction cone of coefficient ``mu`` (``margin`` [N] inside it:
    ``|f . t| <= mu f . n - margin``, :func:`friction_safe_torque`).

    With the contact set held, the constrained dynamics' forces are affine in the torques,
    ``f(s) = f_0 + s (f_1 - f_0)``; each cone side ``+-f . t - mu f . n <= 0`` (and ``f . n >= 0``)
    is a linear condition ``a + s b <= 0`` on ``s``. When the model releases a contact at one end
    only (its normal force would pull there) the forces are not affine in ``s``, and ``s`` is found
    by bisection, a release counting as unsafe. ``s = 0`` when ``u0`` alone already leaves the cone.
    """
    f0 = model.forward(q, v, u0, contacts)
    f1 = model.forward(q, v, u1, contacts)
    if f0.contacts != f1.contacts:
        # a contact released at one end only: the forces are affine in s on neither piece; the
        # largest safe s by bisection (a release counts as unsafe)
        if not _inside(f0, contacts, mu, margin):
            return 0.0
        lo, hi = 0.0, 1.0
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            if _inside(model.forward(q, v, u0 + mid * (u1 - u0), contacts), contacts, mu, margin):
                lo = mid
            else:
                hi = mid
        return lo
    share = 1.0
    for c in f0.contacts:
        nx, nz = c.normal
        a_n = f0.forces[c.leg][0] * nx + f0.forces[c.leg][1] * nz
        b_n = f1.forces[c.leg][0] * nx + f1.forces[c.leg][1] * nz - a_n
        a_t = f0.forces[c.leg][0] * nz - f0.forces[c.leg][1] * nx
        b_t = f1.forces[c.leg][0] * nz - f1.forces[c.leg][1] * nx - a_t
        sides = ((a_t - mu * a_n + margin, b_t - mu * b_n), (-a_t - mu * a_n + margin, -b_t - mu * b_n), (-a_n, -b_n))
        for a, b in sides:
            if a > 0:
                return 0.0
            if b > 0:
                share = min(share, -a / b)
    return max(share, 0.0)


#: how far outside the friction cone's side [N] predicted forces still count as inside it in
#: :func:`friction_safe_torque`: a plan's torques put its forces on the side of the cone it was planned in (the
#: primitive's own margin), and whether the forward solve's rounding then lands them 1e-15 N in or out differs
#: between machines' linear-algebra kernels; a nanonewton is far below what the model resolves
CONE_ROUNDING = 1e-9


def friction_safe_torque(
    model: ContactDynamics,
    q: FloatArray,
    v: FloatArray,
    u0: FloatArray,
    u1: FloatArray,
    contacts: tuple[Contact, ...],
    mu: float,
    tau_max: FloatArray,
    margin: float = 0.0,
) -> tuple[FloatArray, bool]:
    """The torques closest to ``u1`` whose predicted ground forces stay inside the friction cone.

    ``u1`` (the LQR's torques) is kept when the model's forces under it lie inside the cone of
    coefficient ``mu``, up to :data:`CONE_ROUNDING` (a contact the model releases has no force and cannot slip). Otherwise,
    with the contact set the model keeps under ``u1``, the forces are affine in the torques,
    ``f(u) = f(u1) + L (u - u1)`` (``L`` from one forward solve per joint, 1e-3 N m apart), each cone side is a
    half-space ``g_i . (u - u1) <= -a_i`` of the torques, and ``u`` is the Euclidean projection of
    ``u1`` onto their intersection: the least-distance point over the active sets of at most four
    sides (the KKT point with ``u = u1 - G_S^T (G_S G_S^T)^-1 (a_S)``, non-negative multipliers,
    feasible), then clipped to ``[-tau_max, tau_max]``. When such a change of a torque changes the
    contact set, the model is not affine there, and the feedback is scaled instead
    (:func:`friction_safe_share` between ``u0`` and ``u1``).

    ``margin`` [N] keeps the forces that much inside the cone, ``|f . t| <= mu f . n - margin``
    (the sides stay affine in the torques): the forces are predicted on the planning model from a
    noisy measurement, and their error is about the same in newtons whatever the load, so a
    relative margin alone (``mu`` below the friction coefficient) leaves a lightly loaded foot, one
    just landed or about to lift, no room at all (docs/experiments.md E5, round 5).

    Returns:
        The torques and whether they differ from ``u1``.
    """
    f1 = model.forward(q, v, u1, contacts)
    if _cone_rows(f1, mu, margin).max(initial=-1.0) <= CONE_ROUNDING:
        return u1, False
    kept = f1.contacts
    a = _cone_rows(f1, mu, margin)
    G = np.empty((len(a), len(u1)))
    step = 1e-3  # [N m]: the forces are affine in the torques, any step gives L (a small one keeps the set)
    for j in range(len(u1)):
        e = np.zeros(len(u1))
        e[j] = step
        fj = model.forward(q, v, u1 + e, contacts)
        if fj.contacts != kept:
            share = friction_safe_share(model, q, v, u0, u1, contacts, mu, margin)
            return u0 + share * (u1 - u0), True
        G[:, j] = (_cone_rows(fj, mu, margin) - a) / step
    du = _project(a, G)
    if du is not None:
        return np.clip(u1 + du, -tau_max, tau_max), True
    share = friction_safe_share(model, q, v, u0, u1, contacts, mu, margin)
    return u0 + share * (u1 - u0), True


def _project(a: FloatArray, G: FloatArray) -> FloatArray | None:
    """The least ``|du|`` with ``a + G du <= 0``, or None: the unique KKT point of the projection, the
    first active set (of at most ``G``'s column count sides) whose multipliers are >= 0 and whose point
    satisfies every side (a strictly convex problem)."""
    for size in range(1, min(len(a), G.shape[1]) + 1):
        for S in combinations(range(len(a)), size):
            GS = G[list(S)]
            try:
                lam = np.linalg.solve(GS @ GS.T, a[list(S)])
            except np.linalg.LinAlgError:
                continue
            du = -GS.T @ lam
            if np.all(lam >= -1e-12) and np.all(a + G @ du <= 1e-9):
                return du
    return None


def _cone_rows(fw: Any, mu: float, margin: float = 0.0) -> FloatArray:
    """The cone sides ``+-f . t - mu f . n + margin`` of each contact the forward dynamics ``fw`` kept (<= 0 inside)."""
    vals = []
    for c in fw.contacts:
        fx, fz = fw.forces[c.leg]
        fn = fx * c.normal[0] + fz * c.normal[1]
        ft = fx * c.normal[1] - fz * c.normal[0]
        vals += [ft - mu * fn + margin, -ft - mu * fn + margin]
    return np.array(vals)


def _inside(fw: Any, contacts: tuple[Contact, ...], mu: float, margin: float = 0.0) -> bool:
    """Every contact of ``contacts`` kept by the forward dynamics ``fw``, its force ``margin`` [N] inside the cone."""
    if len(fw.contacts) != len(contacts):
        return False
    for c in fw.contacts:
        fx, fz = fw.forces[c.leg]
        fn = fx * c.normal[0] + fz * c.normal[1]
        if abs(fx * c.normal[1] - fz * c.normal[0]) > mu * fn - margin or fn < 0:
            return False
    return True


def execute_primitives(
    problem: Problem,
    nominal: NominalTrajectory,
    robot: Robot | ExecutionRobot,
    perturbation: Perturbation,
    rng: np.random.Generator,
    options: ExecutionOptions | None = None,
) -> Execution:
    """Each primitive of the plan run by its own controller (nominal model, noisy state) on ``robot``.

    A run still short of the goal after the plan's primitives repeats the last one while it started
    within ``extra_time`` of the plan's duration (as the torque runs go on for up to ``extra_time``).
    """
    o = options or ExecutionOptions()
    dyn = _dynamics(problem)
    plant = Plant(dyn, robot)
    recorder = _TorqueRecorder(dyn.controller, _noise_source(perturbation, rng, plant.nq))
    targets = FootTargets(dyn.options, dyn.terrain, plant.contact, dyn.ik, dyn.q_low, dyn.q_high)
    # the physical checks only: a re-run primitive fails where the executed robot does, not at a plan's margin
    sim = dyn.simulator_for(recorder, plant.contact, targets, margins=False)  # type: ignore[arg-type]
    reached = _goal_test(problem)
    x = np.asarray(nominal.states[0], dtype=float)
    times, states, modes = [0.0], [x.copy()], [nominal.primitives[0].modes[0]]
    events: list[tuple[float, str, str]] = []
    t0 = 0.0
    status = "stopped"
    goal_time = 0.0 if reached(x) else None
    k = 0
    while True:
        if k < len(nominal.controls):
            u = nominal.controls[k]
        elif goal_time is None and t0 < nominal.duration + o.extra_time - 1e-12:
            u = nominal.controls[-1]  # short of the goal after the plan: the last bound once more
        else:
            break
        k += 1
        res = sim.run(x, u, record=True)
        times.extend(t0 + np.asarray(res.times[1:]))
        states.extend(res.states[1:])
        modes.extend(res.modes[1:])
        events.extend((t0 + te, kind, leg) for te, kind, leg in res.events)
        if goal_time is None:
            hit = next((i for i, s in enumerate(res.states) if reached(s)), None)
            if hit is not None:
                goal_time = t0 + res.times[hit]
        t0 += res.duration
        if not res.ok:
            status = res.status
            break
        x = res.x
    taus = np.array(recorder.taus).reshape(-1, 4)[: len(states) - 1]
    run = Execution("primitives", status, np.array(times), np.array(states), taus, modes, [], events)
    if status != "stopped":
        run.failure_time = t0
    stop = _Stop(problem, nominal.duration, o.extra_time)
    stop.goal_time = goal_time
    return _finish(run, stop, nominal)


def execute(
    method: str,
    problem: Problem,
    nominal: NominalTrajectory,
    error: ModelError,
    perturbation: Perturbation,
    rng: np.random.Generator,
    gains: TrackingGains | None = None,
    options: ExecutionOptions | None = None,
) -> Execution:
    """One execution of ``nominal`` by ``method`` (:data:`METHODS`) on the robot of ``error``."""
    robot = perturbed_robot(problem.robot, error)
    if method == "open_loop":
        return execute_open_loop(problem, nominal, robot, options)
    if method in TRACKERS:
        if gains is None:
            raise InvalidValueError("gains", None, "the plan's TVLQR gains (tracking_gains)")
        return TRACKING_METHODS[method](problem, nominal, gains, robot, perturbation, rng, options)
    if method == "primitives":
        return execute_primitives(problem, nominal, robot, perturbation, rng, options)
    raise UnknownNameError("execution method", method, METHODS)
