"""The phases of one bound and what each leg does in them: push, lift, tuck, swing, catch, absorb or settle.

A bound runs from a quasi-static double stance to the next (:mod:`ompl_taskspace.locomotion.bounding.primitives`),
with the parameters ``u = (push speed, launch angle, touchdown angle)``
(:mod:`ompl_taskspace.locomotion.bounding.bound_options`). :class:`BoundPhases` keeps which leg is in
which role and gives, every control step, the commands of the task-space controller
(:class:`~ompl_taskspace.locomotion.bounding.task_space_control.TaskSpaceController`):

1. **launch** (both feet on the ground, fully actuated): the body velocity is driven to ``u[0]``
   along the direction ``u[1]`` from the vertical (forward positive) and the pitch to the ground's
   (:attr:`BoundPhases.pitch`: chaining bounds keep the body parallel to the ground under and
   ahead of it, hop-and-settle bounds level), with body accelerations bounded so that the net ground force stays inside the friction cone. When a
   leg has extended (to ``r_lift``, or ``min_stroke`` beyond its start length) and the body rises,
   or after ``max_push``, the push ends (:meth:`BoundPhases.end_push`): each foot first lifts
   straight up (``lift_height``, fast tracking, high enough to clear what is ahead of it; for
   chaining bounds it moves on with the hip meanwhile, so that a fast body does not leave it
   behind on a stretched leg), then tucks; the ground would have to pull, and the unilateral
   check of the contact dynamics releases the contacts: the robot is in **flight**;
2. the landing. Chaining bounds (the default): once a foot has lifted, both feet land on a
   touchdown plan (:meth:`~ompl_taskspace.locomotion.bounding.foot_targets.FootTargets.touchdown`,
   re-planned every step until it is due in less than ``REPLAN_UNTIL``): the front foot at the
   Raibert foothold ``x_hip + x' stance_time / 2 + placement_gain (x' - x'_d) + r sin u[2]`` of
   the hip when it is ``r_touchdown`` above the ground after a ballistic fall (``x'_d = u[0] sin
   u[1]``, the bound's forward speed), the hind foot the same with ``back_angle``; a foot planned
   once the other is down closes its gap at ``touchdown_speed``. The controller steers each foot in the world into
   its touchdown point with the velocity whose impact impulse is normal to the ground
   (:meth:`~ompl_taskspace.locomotion.bounding.task_space_control.TaskSpaceController._touchdown_rows`):
   the impact map then needs no friction, and a foot that lands at the planned place and time
   lands at the hip's stance sweep, neither braking nor skidding; a foot below a riser between it
   and its point is steered over the riser's corner first
   (:meth:`~ompl_taskspace.locomotion.bounding.foot_targets.FootTargets.approach_height`).
   Hop-and-settle bounds (option ``settle``): in flight the hind leg stays tucked; the front leg
   stays tucked at the touchdown angle ``u[2]`` while the body rises, and once it falls goes to a
   foothold chosen then (where the leg meets the ground at that angle after a ballistic fall,
   :meth:`~ompl_taskspace.locomotion.bounding.foot_targets.FootTargets.foothold`), fixed in the
   world: its joint-rate commands get the feedforward that holds the foot still along the ground;
   the second foot comes straight down where it is;
3. the first foot down (**front stance**, or **back stance** when the hind one lands first)
   catches the body: its length yields at ``catch_speed`` while its hip torque controls the pitch
   (option ``settle``) or, for chaining bounds, the body's forward speed ``u[0] sin u[1]`` traded
   against the pitch by ``catch_pitch_weight``, within the friction-safe interval: the body
   rotates over the stance leg instead of being braked by it; a chaining catch's yield is reached
   with the leg's length decelerating at most ``g / 2`` (:meth:`BoundPhases._catch_speed`), so
   that a foot landing while the body barely falls (a low bound up a slope) is not pulled off;
4. with both feet down (**double stance**, :attr:`BoundPhases.settle` is set) the body's fall is
   absorbed: its velocity is driven to ``(u[0] sin u[1], 0)``, the launch's forward speed and no
   vertical speed, and the simulation ends the bound once the vertical speed is small. The body
   moves on and the next bound launches from there (its step 1 from a moving double stance), so
   bounds chain without stopping. With the option ``settle`` the body is brought to rest instead
   (velocity ``(0, 0)``; the bound ends once the body is still): every bound then starts and ends
   in a quasi-static double stance.

From a single stance (a user's start state) the stance leg pushes with its length rate tracking
``u[0]``, the other leg swinging as above; a foot that starts close to the terrain first lifts.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.locomotion.bounding.task_space_control import GRAVITY
from ompl_taskspace.robots.bounding_dog import LEGS, PITCH

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
    from ompl_taskspace.locomotion.bounding.contact_dynamics import Contact, ContactDynamics
    from ompl_taskspace.locomotion.bounding.foot_targets import FootTargets

FloatArray = NDArray[np.float64]

#: a landing foot's touchdown plan is re-planned every step until it is due in less than this [s]
REPLAN_UNTIL = 0.04


class Command(NamedTuple):
    """One control step's commands to the task-space controller.

    Attributes:
        stance: The contacts that push or carry the body (the controller's stance outputs).
        targets: Joint targets ``leg -> (hip, knee)`` of the other legs.
        push: Desired extension speed of each stance leg [m/s] (negative: a catching leg yields).
        body: ``(speed [m/s], direction from the vertical [rad])`` of a double stance's body
            velocity: the launch, then the absorption's ``(u[0] sin u[1], pi / 2)`` (forward at
            the launch's forward speed), or ``(0, 0)`` while the body settles (option ``settle``).
        fixed: Legs whose foot target is fixed in the world (landing and lifting feet).
        fast: Legs tracked at ``lift_omega`` (lifting feet).
        forward: Forward body speed [m/s] a single-stance catch regulates (chaining bounds), or
            None: the catch's hip torque controls the pitch alone.
        touchdown: Chaining bounds: landing feet tracked in the world along a line into their
            touchdown point, ``leg -> (x [m], z [m], time left [s], ground normal)``
            (:meth:`~ompl_taskspace.locomotion.bounding.task_space_control.TaskSpaceController.torques`).
        pitch: The body pitch the stance outputs track [rad] (:attr:`BoundPhases.pitch`).
    """

    stance: tuple[Contact, ...]
    targets: dict[str, tuple[float, float]]
    push: dict[str, float]
    body: tuple[float, float]
    fixed: frozenset[str]
    fast: frozenset[str]
    forward: float | None = None
    touchdown: dict[str, tuple[float, float, float, tuple[float, float]]] | None = None
    pitch: float = 0.0


class BoundPhases:
    """The legs' roles through one bound (module docstring).

    Args:
        options: Primitive options.
        contact: The contact dynamics (kinematics of the feet and hips).
        foot_targets: Foot and joint targets of the legs not in stance.
        u: The primitive's parameters, already clipped to their box.
        contacts: The contacts at the start (kinematics updated for the start state).
        gaps: Each foot's clearance above the terrain at the start [m].

    Attributes:
        pushing: Legs pushing off (every foot on the ground at the start).
        catching: Legs carrying the body after a touchdown.
        lifting: Released legs lifting their foot straight up: ``leg -> (x, z)`` of where it lifted from.
        lift_start: When each lifting leg began to lift [s].
        footholds: ``x`` of the foothold a landing leg reaches for [m].
        touchdowns: Chaining bounds: ``leg -> (time [s], x [m], z [m], ground normal)`` of a landing
            foot's planned touchdown (:meth:`~ompl_taskspace.locomotion.bounding.foot_targets.FootTargets.touchdown`).
        lift_length: Leg length at which the push ends [m] (set at the first control step).
        settle: ``(time, forward speed)`` when both feet were down, or None before.
        pitch: The body pitch the bound's stances track [rad] (positive nose down). Hop-and-settle
            bounds (and ``ground_pitch`` false): 0 (level). Chaining bounds: the ground's, ``-atan(s)`` with ``s`` the ground's
            median slope (:meth:`~ompl_taskspace.locomotion.bounding.foot_targets.FootTargets.ground_slope`)
            from the hind hip to one hip spacing ahead of the front hip at the start (the ground the
            bound stands and lands on), so that both hips stand as high above the ground as on level
            ground. With the body level over a ramp rising at ``s`` the front hip stood ``2 a s`` lower
            than the hind one (``2 a`` the hips' spacing: 0.054 m on a 15 degree ramp) and its leg
            was folded: the front hip of the slope's boundary states was 0.05-0.09 m above the ground
            at 1.6-2.2 rad (flat board: 0.08-0.12 m at 1.1-1.9 rad), the lift raised the foot behind it
            to 2.2-2.3 rad, and the landing foot, swung forward under the falling hip, passed the
            joint's 2.4 rad bound. On level ground, steps, gaps and boards (the median of a window's
            rises is 0 beside a riser) ``s`` is 0 and the pitch 0 as before.
    """

    def __init__(
        self,
        options: BoundOptions,
        contact: ContactDynamics,
        foot_targets: FootTargets,
        u: FloatArray,
        contacts: tuple[Contact, ...],
        gaps: dict[str, float],
    ) -> None:
        o = options
        self.options = options
        self.contact = contact
        self.foot_targets = foot_targets
        self.push_speed, self.launch_angle, front_angle = float(u[0]), float(u[1]), float(u[2])
        self.angles = {"front": front_angle, "back": o.back_angle}
        # legs pushing off (every foot on the ground at the start), legs catching the body after a
        # touchdown (holding their length), legs lifting their foot after the push
        self.pushing = {c.leg for c in contacts}
        self.catching: set[str] = set()
        self.lifting: dict[str, tuple[float, float]] = {}
        self.lift_start: dict[str, float] = {}
        self.lift_hip: dict[str, float] = {}
        self.footholds: dict[str, float] = {}
        self.touchdowns: dict[str, tuple[float, float, float, tuple[float, float]]] = {}
        self.lift_length: float | None = None
        self.settle: tuple[float, float] | None = None
        self.pitch = 0.0
        if not o.settle and o.ground_pitch:
            # the ground's pitch (attribute docstring): both hips as high above the ground as on level ground
            x_back, x_front = contact.hip_xz("back")[0], contact.hip_xz("front")[0]
            slope = foot_targets.ground_slope(x_back, x_front + (x_front - x_back))
            self.pitch = -math.atan(slope) + 0.0  # (+ 0.0: a level ground's pitch 0.0, not -0.0)
        in_contact = {c.leg for c in contacts}
        for leg in LEGS:  # a foot that starts close to the terrain first lifts straight up
            if leg not in in_contact and gaps[leg] < o.lift_height:
                p = contact.foot_position(leg)
                self.lifting[leg] = (float(p[0]), float(p[1]) - gaps[leg])
                self.lift_start[leg] = 0.0

    def command(
        self, q: FloatArray, v: FloatArray, contacts: tuple[Contact, ...], t: float, current: bool = False
    ) -> Command:
        """The controller's commands at time ``t`` [s] of the bound, in state ``(q, v)`` with ``contacts``.

        ``current``: the contact dynamics' kinematics are already those of ``(q, v)`` (the
        simulation's last call updated them), so they are not computed again.
        """
        o = self.options
        cd = self.contact
        ft = self.foot_targets
        pushing, catching, lifting, footholds = self.pushing, self.catching, self.lifting, self.footholds
        on_ground = {c.leg for c in contacts}
        pushing &= on_ground  # a foot that left the ground pushes and catches no more
        catching &= on_ground
        stance = tuple(c for c in contacts if c.leg in pushing or c.leg in catching)
        pitch = float(q[PITCH])
        targets: dict[str, tuple[float, float]] = {}
        feet: dict[str, tuple[float, float]] = {}  # hip-relative foot targets (tucks)
        direct: dict[str, tuple[float, float]] = {}  # world-fixed foot targets
        if not current:
            cd.update_kinematics(q, v)
        hips = {leg: cd.hip_xz(leg) for leg in LEGS}
        landing = set()
        touchdown: dict[str, tuple[float, float, float, tuple[float, float]]] = {}
        for leg in LEGS:
            if leg in pushing or leg in catching or leg in lifting:
                continue
            hip = hips[leg]
            if pushing or (o.settle and not catching and (v[1] >= 0.0 or leg != "front")):
                # while a leg pushes (settling bounds: also while the body rises, and the hind leg
                # in all of the flight): tucked at the touchdown angle
                feet[leg] = ft.tuck(hip, self.angles[leg])
                continue
            if not o.settle:
                # chaining bounds: the foot follows a line in the world into its touchdown point
                # (the Raibert foothold of the hip at touchdown; the second foot: straight down),
                # meeting the ground with the velocity whose impact impulse is normal to it
                # re-planned every step from the body's present motion until it is near
                if leg not in self.touchdowns or self.touchdowns[leg][0] - t > REPLAN_UNTIL:
                    target = self.push_speed * math.sin(self.launch_angle)
                    T, x_td, z_td, normal = ft.touchdown(q, v, leg, self.angles[leg], target, not catching, True)
                    self.touchdowns[leg] = (t + T, x_td, z_td, normal)
                t_td, x_td, z_td, normal = self.touchdowns[leg]
                # over a riser between the foot and the point first (FootTargets.approach_height)
                touchdown[leg] = (x_td, ft.approach_height(cd.foot_xz(leg), x_td, z_td), t_td - t, normal)
                landing.add(leg)
                continue
            # once the body falls (or the other leg has landed): a foothold fixed in the world,
            # chosen then (where the leg meets the ground at its touchdown angle after a
            # ballistic fall; the second foot down: right below it); the foot holds still along
            # the ground (swing-leg retraction), so that its impact does not skid
            if leg not in footholds:
                if catching:  # the second foot comes straight down where it is
                    footholds[leg] = cd.foot_xz(leg)[0]
                else:
                    footholds[leg] = ft.foothold(q, v, leg, self.angles[leg])[0]
            z_cmd = ft.terrain.height(footholds[leg]) + cd.foot_radius - o.reach_down
            direct[leg] = ft.reachable(hip, footholds[leg], z_cmd)
            landing.add(leg)
        for leg, (x_lift, z_lift) in list(lifting.items()):
            # a released leg first lifts its foot straight up off the ground, high enough to
            # clear what is ahead of it (a step's edge), then tucks
            ahead = ft.terrain.max_height(x_lift - 0.01, x_lift + o.look_ahead) + cd.foot_radius
            z_goal = max(z_lift + o.lift_height, ahead + 0.5 * o.clearance)
            risen = cd.foot_xz(leg)[1] > z_lift + 0.8 * (z_goal - z_lift)
            if t - self.lift_start[leg] > o.lift_time or risen:
                del lifting[leg]
                self.lift_hip.pop(leg, None)
                feet[leg] = ft.tuck(hips[leg], o.tuck_angle)
                continue
            if o.settle:
                direct[leg] = (x_lift, z_goal)
            else:  # chaining bounds: the rising foot moves on with the hip, not left behind
                x0 = self.lift_hip.setdefault(leg, float(hips[leg][0]))
                direct[leg] = (x_lift + float(hips[leg][0]) - x0, z_goal)
        for goals in (feet, direct):  # world foot targets -> joint targets (closed-form IK)
            for leg, (fx, fz) in goals.items():
                dx, dz = fx - float(hips[leg][0]), fz - float(hips[leg][1])
                rho = min(max(math.hypot(dx, dz), o.r_min), o.r_max)
                targets[leg] = ft.joint_targets(leg, math.atan2(dx, -dz), rho, pitch)
        push = {c.leg: (self.push_speed if c.leg in pushing else -o.catch_speed) for c in stance}
        if not o.settle:
            for c in stance:
                if c.leg not in pushing:
                    push[c.leg] = self._catch_speed(c.leg, hips[c.leg])
        # a launch tracks the push speed along the launch direction; a settling double stance
        # brings the body to rest, an absorbing one to the launch's forward speed
        if self.settle is None:
            body = (self.push_speed, self.launch_angle)
        elif o.settle:
            body = (0.0, 0.0)
        else:
            body = (self.push_speed * math.sin(self.launch_angle), 0.5 * math.pi)
        forward = None
        if not o.settle and catching and not pushing and len(stance) == 1:
            forward = self.push_speed * math.sin(self.launch_angle)
        fast = set(lifting)
        # the feet held still in the world: landing and lifting (chaining bounds: landing) feet
        fixed = landing | set(lifting) if o.settle else landing
        return Command(
            stance, targets, push, body, frozenset(fixed), frozenset(fast), forward, touchdown or None, self.pitch
        )

    def _catch_speed(self, leg: str, hip: tuple[float, float]) -> float:
        """Chaining bounds: the extension speed a catching leg tracks [m/s] (negative: it yields).

        The leg yields at ``catch_speed``, but its length's acceleration toward it (``push_gain``
        times the speed error) is kept above ``-g / 2``: a leg that landed while the body barely
        falls (a low bound up a slope) would otherwise be shortened faster than the body falls,
        its foot pulled off the ground (released, then scuffing). The length rate is
        ``u . (p_h' - p_f')``, ``u`` the unit vector from foot to hip.
        """
        o = self.options
        cd = self.contact
        pf = cd.foot_xz(leg)
        d0, d1 = hip[0] - pf[0], hip[1] - pf[1]
        length = math.hypot(d0, d1)
        vh = cd.frame_velocity_xz(cd.hip_id[leg])
        vf = cd.frame_velocity_xz(cd.foot_id[leg])
        rate = (d0 * (vh[0] - vf[0]) + d1 * (vh[1] - vf[1])) / length
        return max(-o.catch_speed, rate - 0.5 * GRAVITY / o.push_gain)

    def end_push(self, lengths: dict[str, float], contacts: tuple[Contact, ...], v: FloatArray, t: float) -> None:
        """End the push when a stance leg is extended and the body rises, or after ``max_push``.

        A foot released while the body still falls would only scuff; every pushing leg is released
        together and starts lifting from its anchor.

        Args:
            lengths: The stance legs' lengths this step [m].
            contacts: The contacts this step.
            v: Velocities.
            t: Time of the bound [s].
        """
        o = self.options
        pushed = [lengths[leg] for leg in self.pushing if leg in lengths]
        if not pushed:
            return
        longest = max(pushed)
        if self.lift_length is None:  # a leg that starts long still pushes over min_stroke
            self.lift_length = min(max(o.r_lift, longest + o.min_stroke), o.r_max)
        if (longest >= self.lift_length and v[1] > 0.0) or t >= o.max_push:
            for leg in [g for g in LEGS if g in self.pushing]:  # in leg order, not the set's (hash) order
                self.pushing.discard(leg)
                anchor = next((c.anchor for c in contacts if c.leg == leg), None)
                if anchor is not None:
                    self.lifting[leg] = anchor
                    self.lift_start[leg] = t

    def lifted_off(self, leg: str) -> None:
        """A foot left the ground (its contact released): it pushes and catches no more."""
        self.pushing.discard(leg)
        self.catching.discard(leg)

    def touched_down(
        self, leg: str, released: tuple[str, ...], contacts: tuple[Contact, ...], t: float, v: FloatArray
    ) -> None:
        """A foot landed at ``t`` [s] (``released``: the feet its impact lifted off; ``contacts`` after it).

        The first foot down holds the body until the other lands; with both feet down the body's
        fall is absorbed (or, with ``options.settle``, the body settles) in double stance
        (:attr:`settle`) before the bound ends.
        """
        for rel in released:
            self.catching.discard(rel)
        self.lifting.pop(leg, None)
        self.footholds.pop(leg, None)
        self.touchdowns.pop(leg, None)
        if len(contacts) == len(LEGS):
            # both feet down: the body's fall is absorbed in double stance before the end
            self.settle = (t, float(v[0]))
            self.catching.update(LEGS)
            self.pushing.clear()
            for other in LEGS:  # a lifting foot the ground never released is down: it carries the body too
                self.lifting.pop(other, None)
                self.lift_hip.pop(other, None)
            return
        self.catching.add(leg)  # the first foot down holds the body until the other lands
