"""The simulation of one bound through its contact phases, with touchdowns, impacts and validity checks.

:meth:`BoundSimulator.run` integrates one primitive from a state with contacts
(:mod:`ompl_taskspace.locomotion.bounding.primitives`): every control step (every
``control_every`` integration steps, and the step after a contact event) the phases
(:class:`~ompl_taskspace.locomotion.bounding.bound_phases.BoundPhases`) give the task-space
controller's commands and the controller
(:class:`~ompl_taskspace.locomotion.bounding.task_space_control.TaskSpaceController`) the torques,
held until the next control step; every integration step ``h`` the contact dynamics
(:class:`~ompl_taskspace.locomotion.bounding.contact_dynamics.ContactDynamics`) take one
semi-implicit Euler step of the constrained dynamics

    M v' + h = S^T tau + J_c^T lambda,    J_c v' + J_c' v = -K_d J_c v - K_p (p_c - p_a),

in which a contact whose normal force would pull is released (a **liftoff**) and a force outside
the friction cone is a slip. A free foot that ends a step inside the terrain while moving into it
**touches down**: the touchdown time within the step is found by regula falsi on the foot's gap
(four steps of the dynamics from the step's start over a fraction of ``h``), and at that instant the
perfectly inelastic impact map

    M (v+ - v-) = J_c^T Lambda,    J_c v+ = 0

(with the feet already down kept in contact) stops the landing foot; its impulse ``Lambda`` must
push (``Lambda . n > 0``) and lie in the friction cone, else the foot would skid. A foot must have
been clear of the terrain (``ARM_CLEARANCE``, *armed*) to land: one just released that falls back
scuffs.

The primitive is invalid (:attr:`PrimitiveResult.x` NaN) when a foot slips (in stance or at an
impact), lands on a face steeper than the contact model allows (a step's riser: a stumble),
scuffs, sinks into the terrain (``PENETRATION``) without moving into it, when body or legs touch
the terrain (coal, checked every ``collision_every`` integration steps and at the end), a joint
leaves its limits or the state leaves the planning bounds, contacts change without time passing
(chatter), a foot loses its footing while the body settles, a foot ends lower than
``end_clearance``, or the bound does not end within ``max_duration``. Robust plans (the options
``robust_landing`` and ``robust_clearance``, off by default) also need every touchdown's foot velocity a margin
inside the velocities whose impulse the friction cone admits (``"landing margin"``, :func:`landing_margin`) and
every free foot clear of the risers' top corners by a margin (``"clearance margin"``,
:func:`corner_clearance`). It ends (``"ok"``) in double stance once the body's fall is absorbed (vertical speed
below ``settle_speed``; the body moving on at the launch's forward speed: the state the next bound launches from, so bounds
chain), or with the option ``settle`` once the body is still; at the latest ``max_settle`` after
the second foot landed.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.locomotion.bounding.bound_phases import BoundPhases
from ompl_taskspace.locomotion.bounding.contact_dynamics import IMPULSE_SLACK, Contact, mode_name
from ompl_taskspace.locomotion.bounding.task_space_control import landing_inertia
from ompl_taskspace.robots.bounding_dog import LEGS

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
    from ompl_taskspace.locomotion.bounding.contact_dynamics import ContactDynamics, Forward, Impact
    from ompl_taskspace.locomotion.bounding.foot_targets import FootTargets
    from ompl_taskspace.locomotion.bounding.task_space_control import TaskSpaceController
    from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker

FloatArray = NDArray[np.float64]

#: a lifted foot can touch down again once it has been this high above the terrain [m]
ARM_CLEARANCE = 1e-3
#: a free foot this deep in the terrain makes the motion invalid [m]
PENETRATION = 5e-3
#: a touchdown state's foot is within this distance of the terrain surface, along its normal [m]
#: (:func:`touchdown_time`; but for a gap that does not cross zero continuously within the step)
TOUCHDOWN_TOLERANCE = 1e-6
#: most regula falsi steps of a touchdown time (:func:`touchdown_time`)
TOUCHDOWN_STEPS = 40


@dataclass
class PrimitiveResult:
    """What one primitive did.

    Attributes:
        status: ``"ok"`` or why the primitive is invalid (``"slip"``, ``"collision"``, ...).
        x: End state (14,), NaN when invalid.
        duration: Simulated time [s].
        stance: The contact mode it started from; ``landing``: the mode it ended in.
        events: ``(time [s], kind, leg)``, kind in ``liftoff``, ``touchdown``.
        times, states, modes, forces: The trajectory, when recorded: sample times, states
            ``(k, 14)``, contact mode names and ground forces ``leg -> (f_x, f_z)`` per sample.
    """

    status: str
    x: FloatArray
    duration: float
    stance: str = ""
    landing: str = ""
    events: list[tuple[float, str, str]] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    states: list[FloatArray] = field(default_factory=list)
    modes: list[str] = field(default_factory=list)
    forces: list[dict[str, tuple[float, float]]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


class BoundSimulator:
    """One bound primitive simulated through its contact phases (module docstring).

    Args:
        options: Primitive options.
        contact: The contact dynamics.
        controller: The task-space controller.
        foot_targets: Foot and joint targets of the legs not in stance.
        checker: Terrain collision checker (body and legs), or None.
        state_low, state_high: Planning-state bounds (14,): a primitive passing outside is invalid.
        control_low, control_high: The box the primitive parameters are clipped to.
        margins: Apply the robust plans' margins of ``options`` (``robust_landing``, ``robust_clearance``); False:
            only the physical checks (a primitive re-run on an executed robot fails where the robot does, not
            where a plan would have been refused).

    Attributes:
        debug: Print the coordinates that leave the state bounds.
        integration_steps: Integration steps taken so far, over every primitive (a counter);
            ``control_steps``: the steps among them at which the controller ran.
    """

    def __init__(
        self,
        options: BoundOptions,
        contact: ContactDynamics,
        controller: TaskSpaceController,
        foot_targets: FootTargets,
        checker: TerrainChecker | None,
        state_low: FloatArray,
        state_high: FloatArray,
        control_low: FloatArray,
        control_high: FloatArray,
        margins: bool = True,
    ) -> None:
        self.options = options
        self.contact = contact
        self.controller = controller
        self.foot_targets = foot_targets
        self.checker = checker
        self.state_low = state_low
        self.state_high = state_high
        self.control_low = control_low
        self.control_high = control_high
        self.nq = contact.nv
        self.robust_landing = options.robust_landing if margins and options.robust_landing > 0.0 else None
        self._margin_data = contact.model.createData() if self.robust_landing is not None else None
        self.robust_clearance = options.robust_clearance if margins and options.robust_clearance > 0.0 else None
        self.debug = False
        self.integration_steps = 0
        self.control_steps = 0
        n = self.nq
        # the bounds as lists: a state is checked on its list of floats (NaN fails every comparison)
        self._q_low, self._q_high = state_low[:n].tolist(), state_high[:n].tolist()
        self._v_low, self._v_high = state_low[n:].tolist(), state_high[n:].tolist()

    def _state_ok(self, q: FloatArray, v: FloatArray) -> bool:
        ql, vl = q.tolist(), v.tolist()
        ok = (
            all(map(operator.ge, ql, self._q_low))
            and all(map(operator.le, ql, self._q_high))
            and all(map(operator.ge, vl, self._v_low))
            and all(map(operator.le, vl, self._v_high))
        )
        if not ok and self.debug:
            lo, hi = self.state_low, self.state_high
            x = np.concatenate([q, v])
            bad = np.flatnonzero((x < lo) | (x > hi))
            print("out of bounds", [(int(i), round(float(x[i]), 3)) for i in bad])
        return ok

    def _fail(self, res: PrimitiveResult, status: str, t: float) -> PrimitiveResult:
        """Mark ``res`` invalid (NaN end state) for ``status`` after ``t`` [s] of simulated time."""
        res.status = status
        res.x = np.full(2 * self.nq, np.nan)
        res.duration = t
        return res

    @staticmethod
    def _sample(
        res: PrimitiveResult,
        t: float,
        q: FloatArray,
        v: FloatArray,
        contacts: tuple[Contact, ...],
        forces: dict[str, tuple[float, float]],
    ) -> None:
        res.times.append(t)
        res.states.append(np.concatenate([q, v]))
        res.modes.append(mode_name(contacts))
        res.forces.append(dict(forces))

    def run(self, x: FloatArray, u: FloatArray, record: bool = False) -> PrimitiveResult:
        """Run one primitive from ``x`` with parameters ``u`` (clipped to their box); ``record``: keep the trajectory."""
        o = self.options
        n = self.nq
        x = np.asarray(x, dtype=float)
        u = np.clip(np.asarray(u, dtype=float), self.control_low, self.control_high)
        nan = np.full(2 * n, np.nan)
        q = x[:n].copy()
        v = x[n:].copy()
        cd = self.contact
        if not np.all(np.isfinite(x)):
            return PrimitiveResult("non-finite start", nan, 0.0)
        contacts = cd.contacts_of(q, v)
        if not contacts:
            return PrimitiveResult("no stance foot", nan, 0.0)
        res = PrimitiveResult("running", nan, 0.0, stance=mode_name(contacts))
        h = o.integration_step
        t = 0.0
        steps = 0
        events_now = 0  # touchdowns in a row that took no time (a guard against chattering)
        gaps = {leg: cd.gap(leg)[0] for leg in LEGS}  # kinematics updated by contacts_of
        in_contact = {c.leg for c in contacts}
        armed = {leg: leg not in in_contact and gaps[leg] > ARM_CLEARANCE for leg in LEGS}
        phases = BoundPhases(o, cd, self.foot_targets, u, contacts, gaps)
        if record:
            self._sample(res, t, q, v, contacts, {})
        current = True  # the contact dynamics' kinematics are at (q, v) (contacts_of, then find_touchdown)
        every = o.control_every
        hold = 0  # integration steps the last torques are still held for (the control period's zero-order hold)
        controller = self.controller
        while True:
            if t >= o.max_duration - 1e-12:
                return self._fail(res, "timeout", t)
            if hold == 0:  # a control step: the phases' commands and the controller's torques
                c = phases.command(q, v, contacts, t, current)
                tau, lengths = controller.torques(
                    q, v, c.stance, c.targets, c.push, c.pitch, c.fixed, c.body, c.fast, c.forward, c.touchdown
                )
                phases.end_push(lengths, contacts, v, t)
                hold = every
                self.control_steps += 1
            else:  # the torques of the last control step, held
                tau, _ = controller.torques(q, v, (), {}, {}, 0.0, hold=True)
            hold -= 1
            before = contacts
            self.integration_steps += 1
            q1, v1, fw = cd.step(q, v, tau, before, h)
            if fw.slipping is not None:
                return self._fail(res, "slip", t + h)
            if fw.released:
                hold = 0  # a liftoff: the controller runs again at the next step
            for leg in fw.released:
                res.events.append((t + h, "liftoff", leg))
                phases.lifted_off(leg)
            contacts = fw.contacts
            if len(contacts) == len(LEGS):  # every foot down: no touchdown to look for, no kinematics needed
                hit, sunk, current = None, False, False
            else:
                hit, sunk = find_touchdown(cd, q1, v1, contacts, armed, gaps)
                current = hit is None
            if sunk:
                return self._fail(res, "foot penetration", t + h)
            if hit is None:
                q, v = q1, v1
                t += h
                steps += 1
                if not self._state_ok(q, v):
                    return self._fail(res, "out of bounds", t)
                if (
                    self.robust_clearance is not None
                    and current
                    and corner_clearance(cd, contacts, self.robust_clearance) < self.robust_clearance
                ):
                    return self._fail(res, "clearance margin", t)
                if self.checker is not None and steps % o.collision_every == 0 and not self.checker.is_free(q):
                    return self._fail(res, "collision", t)
                if record:
                    self._sample(res, t, q, v, contacts, fw.forces)
                if phases.settle is not None:
                    if len(contacts) < len(LEGS):
                        return self._fail(res, "lost footing", t)
                    # settled: at rest; absorbed (chaining bounds): no vertical speed, moving on
                    still = abs(v[1]) < o.settle_speed and (not o.settle or abs(v[0]) < 2 * o.settle_speed)
                    if (still and t - phases.settle[0] >= o.min_settle) or t - phases.settle[0] >= o.max_settle:
                        return self._finish(res, q, v, t, contacts)
                continue
            leg, g_hi = hit
            q_td, v_td, frac, _ = touchdown_time(cd, h, q, v, tau, before, leg, max(gaps[leg], 0.0), g_hi, fw)
            t += h * frac
            if not armed[leg]:
                return self._fail(res, "scuff", t)  # a lifted foot fell back before it cleared the terrain
            status, imp = land(cd, q_td, v_td, before, contacts, leg)
            if imp is None:
                return self._fail(res, status, t)
            if (
                self.robust_landing is not None
                and landing_margin(cd, self._margin_data, q_td, v_td, imp, leg) < self.robust_landing
            ):
                return self._fail(res, "landing margin", t)
            q, v = q_td, imp.v
            contacts = imp.contacts
            res.events.append((t, "touchdown", leg))
            armed[leg] = False  # a foot must clear the terrain again before it can land again
            for rel in imp.released:
                res.events.append((t, "liftoff", rel))
                armed[rel] = False
            events_now = events_now + 1 if frac * h < 1e-9 else 0
            if events_now > 4:
                return self._fail(res, "contact chatter", t)  # contact events without time passing
            if not self._state_ok(q, v):
                return self._fail(res, "out of bounds", t)
            if record:
                self._sample(res, t, q, v, contacts, imp.impulses)
            phases.touched_down(leg, imp.released, contacts, t, v)
            hold = 0  # a touchdown: the controller runs again at the next step

    def _finish(
        self, res: PrimitiveResult, q: FloatArray, v: FloatArray, t: float, contacts: tuple[Contact, ...]
    ) -> PrimitiveResult:
        """End a bound in ``(q, v)``: valid unless body or legs touch the terrain, or a free foot is too low."""
        nan = np.full(2 * self.nq, np.nan)
        res.duration = t
        if self.checker is not None and not self.checker.is_free(q):
            res.status = "collision"
            res.x = nan
            return res
        # a foot in the air is swung forward by the next primitive: it must be clear of the terrain
        self.contact.update_kinematics(q, v)
        for other in LEGS:
            if all(c.leg != other for c in contacts) and self.contact.gap(other)[0] < self.options.end_clearance:
                res.status = "low swing foot"
                res.x = nan
                return res
        leg = mode_name(contacts)
        res.status = "ok"
        res.x = np.concatenate([q, v])
        res.duration = t
        res.landing = leg
        return res


# ---------------------------------------------------------------- the robust plans' margins


def landing_margin(cd: ContactDynamics, data: Any, q: FloatArray, v: FloatArray, imp: Impact, leg: str) -> float:
    """How far [m/s] the landing foot's velocity lies inside the velocities whose impact impulse is admissible.

    The perfectly inelastic impact stops the foot of ``leg`` (its velocity ``v_f = J_f v`` at ``(q, v)``, just
    before the impact) with the impulse ``Lambda = -G^-1 v_f``, ``G`` its inverse inertia with the impact's other
    contacts held (:func:`~ompl_taskspace.locomotion.bounding.task_space_control.landing_inertia`). ``Lambda``
    lies in the friction cone spanned by ``n + mu t`` and ``n - mu t`` exactly when ``v_f`` lies in the cone
    spanned by ``w+ = -G (n + mu t)`` and ``w- = -G (n - mu t)`` (the image of a cone under a linear map). The
    margin is the Euclidean distance from ``v_f`` to that cone's boundary (its two edge rays, or the apex where
    ``v_f`` projects behind one): the largest error of the landing velocity that keeps the impulse admissible.
    Outside the cone it is minus the distance to it. ``mu`` is the contact dynamics' friction coefficient;
    ``data``: a Pinocchio ``Data`` of ``cd``'s model to compute in (not ``cd.data``, whose kinematics the
    simulation keeps).
    """
    pin = cd._pin
    model = cd.model
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    rows = {}
    for c in imp.contacts:
        J = pin.getFrameJacobian(model, data, cd.foot_id[c.leg], pin.LOCAL_WORLD_ALIGNED)
        rows[c.leg] = J[[0, 2], :]
    Jf = rows.pop(leg)
    Jc = np.vstack(list(rows.values())) if rows else None
    G = landing_inertia(M, Jf, Jc)
    vf = Jf @ v
    n = np.array(next(c.normal for c in imp.contacts if c.leg == leg), dtype=float)
    tg = np.array((n[1], -n[0]))
    mu = cd.friction
    edges = [-G @ (n + mu * tg), -G @ (n - mu * tg)]

    def to_ray(w: FloatArray) -> float:
        k = float(vf @ w) / float(w @ w)
        return float(np.linalg.norm(vf - max(k, 0.0) * w))

    ab = np.linalg.solve(np.column_stack(edges), vf)
    distance = min(to_ray(w) for w in edges)
    return distance if ab.min() >= 0.0 else -distance


def corner_clearance(cd: ContactDynamics, contacts: tuple[Contact, ...], reach: float) -> float:
    """The smallest distance [m] of a free foot's sphere to a riser's top corner near it (inf: none within reach).

    A corner is ``(x, z_high)`` of a vertical face of the terrain
    (:meth:`~ompl_taskspace.locomotion.bounding.terrain.Terrain.risers`: a step's riser, a gap's wall); the
    foot's distance to it is ``|p_f - corner| - r``, ``r`` the foot's radius. Only corners within ``r + reach``
    of a foot along ``x`` are looked at (any other is farther than ``reach``). The feet of ``contacts`` are not
    free. The kinematics of ``cd`` must be at the state (as :func:`find_touchdown` leaves them).
    """
    down = [c.leg for c in contacts]
    r = cd.foot_radius
    best = math.inf
    for leg in LEGS:
        if leg in down:
            continue
        px, pz = cd.foot_xz(leg)
        for x, _, z in cd.terrain.risers(px - r - reach, px + r + reach):
            best = min(best, math.hypot(px - x, pz - z) - r)
    return best


# ---------------------------------------------------------------- the events of a step, shared with the execution


def find_touchdown(
    cd: ContactDynamics,
    q1: FloatArray,
    v1: FloatArray,
    contacts: tuple[Contact, ...],
    armed: dict[str, bool],
    gaps: dict[str, float],
) -> tuple[tuple[str, float] | None, bool]:
    """The free foot that hit the terrain first in the step to ``(q1, v1)``, if any, and whether one sank.

    A free foot inside the terrain (gap < 0) moving into it (velocity . normal < 0) touches
    down; one inside but moving out may be at most ``PENETRATION`` deep. A foot higher than
    ``ARM_CLEARANCE`` is armed. When both feet hit within the step, the one whose gap, taken as
    linear in time from ``gaps`` (its gap at the step's start) to its gap at the end, crossed zero
    sooner lands first: the step is cut at its touchdown, and the other foot, still above the
    terrain there (to the step's second order), is found by the next step. ``gaps`` gets each free
    foot's gap up to the first one that hits (the hitting ones keep their start gaps). The
    kinematics of ``cd`` are left at ``(q1, v1)``.

    Returns:
        ``((leg, gap), False)`` for a touchdown, ``(None, True)`` when a foot sank, else ``(None, False)``.
    """
    cd.update_kinematics(q1, v1)
    down = [c.leg for c in contacts]
    hit: tuple[str, float] | None = None
    first = math.inf  # the fraction of the step at which ``hit`` crossed zero (linear estimate)
    for leg in LEGS:
        if leg in down:
            continue
        g1, s1 = cd.gap(leg)
        if g1 < 0.0:
            fvx, fvz = cd.frame_velocity_xz(cd.foot_id[leg])
            if fvx * s1.normal[0] + fvz * s1.normal[1] < 0.0:
                g0 = max(gaps[leg], 0.0)
                frac = g0 / (g0 - g1)
                if frac < first:
                    hit, first = (leg, g1), frac
                continue
            if g1 < -PENETRATION and hit is None:
                return None, True
        elif g1 > ARM_CLEARANCE and hit is None:
            armed[leg] = True
        if hit is None:
            gaps[leg] = g1
    return hit, False


def touchdown_time(
    cd: ContactDynamics,
    h: float,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    before: tuple[Contact, ...],
    leg: str,
    g_lo: float,
    g_hi: float,
    forward: Forward | None = None,
) -> tuple[FloatArray, FloatArray, float, Forward]:
    """The state at touchdown of ``leg`` within the step of length ``h`` from ``(q, v)``: its gap's root.

    The gap ``g(frac)`` of the foot after the part step ``h frac`` (torques ``tau``, contacts
    ``before``, simulated again from the start) is the signed distance of the foot sphere to the
    terrain, measured along the surface's normal at the nearest point whatever the terrain's shape.
    It is ``g(0) >= 0`` at the step's start and ``g_hi = g(1) < 0`` at its end. Regula falsi:
    ``frac = lo + (hi - lo) g_lo / (g_lo - g_hi)``, the bracket ``[lo, hi]`` narrowed to the side of
    the sign change, done once ``|g| < 1e-8``. After four such steps, while ``|g| >
    TOUCHDOWN_TOLERANCE``, the Illinois variant goes on (the end point kept twice in a row has its
    gap halved, so a convex gap cannot hold one end of the bracket fixed and the bracket shrinks
    superlinearly), at most ``TOUCHDOWN_STEPS`` steps in all; the touchdown state has ``|g| <=
    TOUCHDOWN_TOLERANCE`` but for a gap that does not change sign continuously within the step.

    ``g(0)`` is measured at ``(q, v)``: the caller's ``g_lo``, its record of the gap at the step's
    start, is the same number but after another foot's touchdown cut the last step short (a record
    made at the uncut step's end, or before it, is stale; a stale one put the foot's touchdown
    millimetres inside the terrain). A foot already in the terrain at ``(q, v)`` (``g(0) <= 0``)
    touches down there (``frac = 0``).

    Every part step starts from ``(q, v)`` with the same torques and contacts, so the contact
    dynamics' accelerations and forces (:meth:`ContactDynamics.forward`) are the same for every
    ``frac``: they are computed once (or taken from ``forward``, the caller's full step's answer),
    and each part step only integrates and projects.

    Returns:
        ``(q, v)`` at touchdown, the fraction of the step it took, and the contact dynamics' answer
        for that part step (its contact set is the one the part step ran with).
    """
    fw0 = cd.forward(q, v, tau, before) if forward is None else forward
    cd.update_kinematics(q, v)
    g_lo = max(cd.gap(leg)[0], 0.0)  # the caller's record may be stale (docstring)
    lo, hi = 0.0, 1.0
    q_td, v_td, frac, fw = q, v, 1.0, None
    kept = 0  # +k: the low end kept k steps in a row, -k: the high end
    for k in range(TOUCHDOWN_STEPS):
        frac = lo + (hi - lo) * g_lo / (g_lo - g_hi) if g_lo != g_hi else hi
        q_td, v_td, fw = cd.step(q, v, tau, before, h * frac, fw0)
        cd.update_kinematics(q_td, v_td)
        g = cd.gap(leg)[0]
        if abs(g) < 1e-8 or (k >= 3 and abs(g) <= TOUCHDOWN_TOLERANCE) or g_lo == 0.0:
            break
        if g > 0.0:
            lo, g_lo = frac, g
            kept = min(kept, 0) - 1  # the high end kept once more
            if k >= 3 and kept <= -2:
                g_hi /= 2
        else:
            hi, g_hi = frac, g
            kept = max(kept, 0) + 1
            if k >= 3 and kept >= 2:
                g_lo /= 2
    assert fw is not None  # the loop runs at least once
    return q_td, v_td, frac, fw


def land(
    cd: ContactDynamics,
    q_td: FloatArray,
    v_td: FloatArray,
    before: tuple[Contact, ...],
    contacts: tuple[Contact, ...],
    leg: str,
) -> tuple[str, Impact | None]:
    """The impact of ``leg`` touching down at ``(q_td, v_td)`` (module docstring), or why it fails.

    The feet of ``before`` still in ``contacts`` stay down; the new contact is anchored where
    the foot touched. A surface steeper than the contact model allows is a stumble; an impulse
    that would pull, or lies outside the friction cone (beyond ``IMPULSE_SLACK``), a slip.

    Returns:
        ``("ok", impact)``, or the failure status and None.
    """
    cd.update_kinematics(q_td, v_td)
    _, s_td = cd.gap(leg)
    if not cd.touchdown_ok(s_td.normal):
        return "stumble", None
    p_td = cd.foot_position(leg)
    new = Contact(leg, (float(p_td[0]), float(p_td[1])), s_td.normal)
    kept = tuple(c for c in before if any(k.leg == c.leg for k in contacts))
    imp = cd.impact(q_td, v_td, (*kept, new), leg)
    pn = imp.impulses[leg][0] * new.normal[0] + imp.impulses[leg][1] * new.normal[1]
    if imp.slipping is not None or (pn <= 0.0 and math.hypot(*imp.impulses[leg]) > IMPULSE_SLACK):
        # sticking would need a pulling or out-of-cone impulse: the foot would skid
        return "slip at touchdown", None
    return "ok", imp
