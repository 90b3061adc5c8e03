"""Bounding motion primitives of the planar bounding dog as OMPL dynamics, each one OMPL control step.

Following Shkolnik et al. (IJRR 2011, sec. 4) the planner does not search over torque signals
but over a few parameters of a motion primitive: three numbers instead of a torque trajectory,
and every planning edge ends in the natural state to plan from. A primitive here is one
*bound* of LittleDog's sagittal model, from one double stance to the next: a launch in double
stance, flight, a catch on the first foot down (front or back stance), and, with both feet down,
the body's fall absorbed while it moves on at the launch's forward speed. That end state (both
feet at rest on the ground, the body moving, its vertical speed small) is the boundary the next
bound starts from, so bounds chain without stopping and the tree's nodes carry the full state
with velocities. The option ``settle`` (:class:`~ompl_taskspace.locomotion.bounding.bound_options.BoundOptions`)
brings the body to rest instead, so that every bound starts and ends in a quasi-static double
stance (the hop-and-settle primitive, kept as an ablation). Controls ``u = (push speed [m/s], launch angle [rad],
touchdown angle [rad])``. Every touchdown is an impact, every contact change is reported in
:attr:`~ompl_taskspace.locomotion.bounding.bound_simulation.PrimitiveResult.events`, and a
primitive that slips, stumbles, scuffs, collides or leaves the bounds gives a NaN state (which
every validity checker rejects).

:class:`BoundingDynamics` composes the parts, each in its module:

* :mod:`~ompl_taskspace.locomotion.bounding.bound_options`: the control vector, its box and the
  primitive's tuning (:class:`~ompl_taskspace.locomotion.bounding.bound_options.BoundOptions`);
* :mod:`~ompl_taskspace.locomotion.bounding.bound_phases`: what each leg does in each phase of a bound;
* :mod:`~ompl_taskspace.locomotion.bounding.foot_targets`: where the feet not in stance go (tuck,
  lift, foothold), through the leg IK of :class:`~ompl_taskspace.robots.bounding_dog.LegIK`;
* :mod:`~ompl_taskspace.locomotion.bounding.task_space_control`: the torques, from the
  constrained task-space system solved with the prescribed stance-hip torque;
* :mod:`~ompl_taskspace.locomotion.bounding.bound_simulation`: the integration through the contact
  phases, touchdown location, impact map and the validity checks;
* :mod:`~ompl_taskspace.locomotion.bounding.contact_dynamics`: the hybrid contact dynamics themselves.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.dynamics import Dynamics
from ompl_taskspace.locomotion.bounding.bound_options import CONTROL_NAMES, BoundOptions
from ompl_taskspace.locomotion.bounding.bound_simulation import BoundSimulator, PrimitiveResult
from ompl_taskspace.locomotion.bounding.contact_dynamics import ContactDynamics
from ompl_taskspace.locomotion.bounding.foot_targets import FootTargets
from ompl_taskspace.locomotion.bounding.task_space_control import TaskSpaceController
from ompl_taskspace.robots.bounding_dog import LEGS, LegIK

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


class BoundingDynamics(Dynamics):
    """Hybrid bounding dynamics with bound primitives as controls (module docstring).

    ``propagate(x, u, duration)`` runs ``round(duration / step)`` primitives (one per OMPL
    propagation step; the problems use one step of "1" per control), each from the state the
    previous one ended in; an invalid primitive gives a NaN state. The batch entry point is the
    row-wise :meth:`~ompl_taskspace.core.dynamics.Dynamics.propagate_batch`.

    Args:
        robot: The planar bounding dog.
        terrain: The terrain.
        checker: Terrain collision checker (body and legs; the feet are the dynamics' own).
        options: Primitive options.
        friction: Friction coefficient of the feet.
        state_low, state_high: Planning-state bounds (14,): a primitive passing outside is invalid.
        propagation_step: The OMPL propagation step that stands for one primitive.

    Attributes:
        contact: The hybrid contact dynamics.
        controller: The task-space controller (:meth:`torques`).
        foot_targets: Targets of the feet not in stance.
        simulator: The simulation of one primitive (:meth:`simulate`).
        ik: Leg IK per leg.
        primitives: Primitives simulated so far; ``outcomes``: results of :meth:`propagate` by status.
    """

    def __init__(
        self,
        robot: Robot,
        terrain: Terrain,
        checker: TerrainChecker | None = None,
        options: BoundOptions | None = None,
        friction: float = 1.0,
        state_low: FloatArray | None = None,
        state_high: FloatArray | None = None,
        propagation_step: float = 1.0,
    ) -> None:
        self.options = options or BoundOptions()
        self.robot = robot
        self.terrain = terrain
        self.contact = ContactDynamics(robot, terrain, friction)
        self.checker = checker
        n = robot.n_dofs
        self.nq = n
        self.state_dim = 2 * n
        self.control_low = self.options.control_low
        self.control_high = self.options.control_high
        self.control_names = list(CONTROL_NAMES)
        self.angle_mask = np.zeros(2 * n, dtype=bool)
        self.q_low = np.array([d.lower for d in robot.dofs])
        self.q_high = np.array([d.upper for d in robot.dofs])
        vmax = np.array([d.velocity for d in robot.dofs])
        self.state_low = np.concatenate([self.q_low, -vmax]) if state_low is None else np.asarray(state_low, float)
        self.state_high = np.concatenate([self.q_high, vmax]) if state_high is None else np.asarray(state_high, float)
        self.propagation_step = float(propagation_step)
        self.ik = {leg: LegIK(leg) for leg in LEGS}
        self.controller = TaskSpaceController(robot, self.contact, self.options)
        self.tau_max = self.controller.tau_max
        self.foot_targets = FootTargets(self.options, terrain, self.contact, self.ik, self.q_low, self.q_high)
        self.simulator = self.simulator_for(self.controller)
        self.primitives = 0
        self.outcomes: dict[str, int] = {}  # primitive results by status (diagnostics)

    def simulator_for(
        self,
        controller: TaskSpaceController,
        contact: ContactDynamics | None = None,
        foot_targets: FootTargets | None = None,
        margins: bool = True,
    ) -> BoundSimulator:
        """A primitive simulator with these dynamics' options, checker and bounds around ``controller``.

        Args:
            controller: The controller the simulator asks for torques (this one's, or a wrapper of it that
                records or perturbs them).
            contact: The contact dynamics to integrate (None: these dynamics' own).
            foot_targets: The footholds' search (None: these dynamics' own).
            margins: Apply the robust plans' margins of the options (``robust_landing``, ``robust_clearance``);
                False: the physical checks only (:class:`BoundSimulator`).
        """
        return BoundSimulator(
            self.options,
            self.contact if contact is None else contact,
            controller,
            self.foot_targets if foot_targets is None else foot_targets,
            self.checker,
            self.state_low,
            self.state_high,
            self.control_low,
            self.control_high,
            margins,
        )

    # ----------------------------------------------------------------- Dynamics API
    def propagate(self, x: FloatArray, u: FloatArray, duration: float) -> FloatArray:
        count = max(1, round(duration / self.propagation_step))
        x = np.asarray(x, dtype=float)
        for _ in range(count):
            res = self.simulate(x, u)
            self.outcomes[res.status] = self.outcomes.get(res.status, 0) + 1
            x = res.x
            if not res.ok:
                break
        return x

    def describe(self) -> str:
        o = self.options
        return (
            "planar bounding dog, hybrid contact dynamics (Pinocchio constraintDynamics + impulseDynamics, "
            f"semi-implicit Euler h = {o.integration_step:g} s, friction {self.contact.friction:g}), one bound "
            "primitive per control step"
        )

    # ----------------------------------------------------------------- one primitive
    def simulate(self, x: FloatArray, u: FloatArray, record: bool = False) -> PrimitiveResult:
        """Run one primitive from ``x`` with parameters ``u`` (:meth:`BoundSimulator.run`).

        Args:
            x: Start state (14,); it needs a foot in contact.
            u: Primitive parameters (3,), clipped to the control box.
            record: Keep the trajectory (times, states, modes, forces) in the result.
        """
        self.primitives += 1
        return self.simulator.run(x, u, record)

    def torques(
        self,
        q: FloatArray,
        v: FloatArray,
        stance: tuple[Contact, ...],
        targets: dict[str, tuple[float, float]],
        push: dict[str, float],
        pitch_target: float,
        fixed: frozenset[str] = frozenset(),
        launch: tuple[float, float] = (0.0, 0.0),
        fast: frozenset[str] = frozenset(),
    ) -> tuple[FloatArray, dict[str, float]]:
        """The task-space controller's clipped leg torques and stance-leg lengths
        (:meth:`~ompl_taskspace.locomotion.bounding.task_space_control.TaskSpaceController.torques`)."""
        return self.controller.torques(q, v, stance, targets, push, pitch_target, fixed, launch, fast)
