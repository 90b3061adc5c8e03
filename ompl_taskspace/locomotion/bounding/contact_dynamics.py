"""Hybrid contact dynamics of the planar bounding dog: flight, hind stance, front stance, double stance.

The continuous state is ``(q, v)`` of :mod:`ompl_taskspace.robots.bounding_dog` (7 + 7). The
discrete mode is the set of feet in contact: ``()`` flight, ``("back",)`` hind stance,
``("front",)`` front stance, ``("back", "front")`` double stance. A foot in contact is a point
(the centre of the foot sphere) held at its touchdown position, its *anchor*.

Continuous dynamics (:meth:`ContactDynamics.forward`), with ``S^T tau`` the leg torques and
``J_c`` the ``(x, z)`` rows of the contact feet's Jacobians::

    M(q) v' + h(q, v) = S^T tau + J_c^T lambda,
    J_c v' + J_c' v = -K_d J_c v - K_p (p_c(q) - p_anchor)        (Baumgarte-stabilised constraint)

solved by Pinocchio's constrained dynamics (``pinocchio.constraintDynamics`` with one 3D
``RigidConstraintModel`` per foot, anchored to the world at ``p_anchor``; the planar model has no
motion along y, so the y row is empty and the proximal solver returns a zero y force). With no
contact it is Pinocchio's ABA. ``lambda`` is the force the ground applies to the foot.

Contact conditions, with ``n`` the terrain normal at the anchor and ``t`` the tangent:

* **unilateral**: ``lambda . n >= 0``. A contact whose normal force would be negative (the ground
  would have to pull; beyond :data:`RELEASE_FORCE`, a round-off tolerance) is released (the foot
  lifts off) and the dynamics are solved again without it: a unilateral violation *ends* a
  stance phase. :class:`Forward` reports it.
* **friction cone**: ``|lambda . t| <= mu lambda . n``. A violation means the foot slips, which
  this model does not represent: it *invalidates* the motion (:attr:`Forward.slipping`).

Impact map at touchdown (:meth:`ContactDynamics.impact`): a perfectly inelastic impact of the
touching foot, with the feet already in contact kept in contact::

    M (v+ - v-) = J_c^T Lambda,   J_c v+ = 0

(``pinocchio.impulseDynamics``, restitution 0), so every contact foot is at rest after the
impact. Every impulse ``Lambda`` must lie in the friction cone (else that foot slips: invalid); an
old contact whose impulse would pull is unloaded by the impact: it is released and the impact
solved again.

Integration (:meth:`ContactDynamics.step`): semi-implicit Euler ``v+ = v + h v'``,
``q+ = q + h v+`` (all seven joints are one-dimensional, so ``q`` adds like a vector), and in
stance a projection of ``q+`` back onto the anchors (one Gauss-Newton step) and of ``v+`` onto
zero stance-foot velocities (``pinocchio.impulseDynamics`` with the stance contacts: the
least-energy correction). Without
torque, contact and damping it is symplectic: the energy error stays bounded in flight.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.linalg import _umath_linalg
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.bounding_dog import FOOT_FRAMES, FOOT_RADIUS, HIP_FRAMES, LEGS

if TYPE_CHECKING:
    from ompl_taskspace.locomotion.bounding.terrain import Terrain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]

_solve1 = _umath_linalg.solve1
_solve2 = _umath_linalg.solve

#: a contact is released once the ground would have to pull with more than this [N] (2 % of the
#: robot's weight); a foot whose normal force hovers at zero rests on the ground instead of
#: chattering between contact and flight from one integration step to the next (the discrete-time
#: stand-in for the complementarity condition); forces within it also pass the friction check
RELEASE_FORCE = 0.5
#: impulse outside the friction cone [N s] that an impact may carry without counting as a slip:
#: stopping a foot's effective mass (about 0.05 kg) from 0.2 m/s, which the stance friction that
#: follows (mu m g) would arrest within about a millimetre of sliding. Grazing touchdowns of a
#: rubber foot are like that; the model's sticking contact cannot represent the slide itself
IMPULSE_SLACK = 0.01
#: the contact modes, by their sets of feet in contact
MODES = {(): "flight", ("back",): "back stance", ("front",): "front stance", ("back", "front"): "double stance"}


def _singular(err: str, flag: int) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _linalg_error_state() -> tuple[ContextVar[Any], Any]:
    """numpy's error-state context variable and its value under ``np.linalg.solve``'s error state."""
    from numpy._core import umath

    var: ContextVar[Any] = umath._extobj_contextvar
    with np.errstate(call=_singular, invalid="call", over="ignore", divide="ignore", under="ignore"):
        return var, var.get()


_ERRSTATE, _LINALG_ERRSTATE = _linalg_error_state()


def solve(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.linalg.solve(a, b)`` for float arrays without its wrapper's argument checks: the same bits.

    The per-step solves of a primitive are 2 x 2 to 12 x 12, where ``np.linalg.solve``'s checks
    cost more than the factorisation. The same LAPACK ``gesv`` gufunc runs under the same error
    state: a singular ``a`` (LAPACK's invalid flag) raises ``np.linalg.LinAlgError``. The error
    state is numpy's context variable, set to the value ``np.errstate`` gives it (built once: an
    ``np.errstate`` per call costs more than a small solve) and reset after the solve.
    """
    token = _ERRSTATE.set(_LINALG_ERRSTATE)
    try:
        return (_solve1 if b.ndim == 1 else _solve2)(a, b, signature="dd->d")
    finally:
        _ERRSTATE.reset(token)


class Contact(NamedTuple):
    """A foot in contact: its leg, anchor ``(x, z)`` [m] and the terrain's unit normal there."""

    leg: str
    anchor: tuple[float, float]
    normal: tuple[float, float]


@dataclass
class Forward:
    """The result of :meth:`ContactDynamics.forward`.

    Attributes:
        a: Accelerations ``v'`` (7,).
        contacts: The contacts that remain (after releasing the ones that would pull).
        forces: Ground force on each remaining contact foot, ``leg -> (f_x, f_z)`` [N].
        released: Legs released because their normal force was negative (liftoff), with the
            normal force that was found ``leg -> lambda . n`` [N].
        slipping: The first leg whose force is outside the friction cone, or None.
    """

    a: FloatArray
    contacts: tuple[Contact, ...]
    forces: dict[str, tuple[float, float]] = field(default_factory=dict)
    released: dict[str, float] = field(default_factory=dict)
    slipping: str | None = None


@dataclass
class Impact:
    """The result of :meth:`ContactDynamics.impact`.

    Attributes:
        v: Velocities after the impact (7,).
        contacts: The contacts after the impact.
        impulses: Impulse on each contact foot ``leg -> (P_x, P_z)`` [N s].
        released: Old contacts released because their impulse would pull.
        slipping: The first leg whose impulse is outside the friction cone, or None.
    """

    v: FloatArray
    contacts: tuple[Contact, ...]
    impulses: dict[str, tuple[float, float]] = field(default_factory=dict)
    released: tuple[str, ...] = ()
    slipping: str | None = None


def _leg_order(c: Contact) -> int:
    return LEGS.index(c.leg)


def mode_name(contacts: Sequence[Contact] | Sequence[str]) -> str:
    """``"flight"``, ``"back stance"``, ``"front stance"`` or ``"double stance"``."""
    legs = tuple(sorted((c.leg if isinstance(c, Contact) else c) for c in contacts))
    return MODES[legs]


class ContactDynamics:
    """Constrained dynamics, contact checks and impact maps of the planar bounding dog.

    Args:
        robot: The :func:`~ompl_taskspace.robots.bounding_dog.make_bounding_dog` robot.
        terrain: The terrain (contact normals and gaps).
        friction: Friction coefficient ``mu`` of the feet on the terrain.
        baumgarte: ``(K_p [1/s^2], K_d [1/s])`` of the constraint stabilisation.
        max_slope: Steepest surface a foot can stand on [rad] (a touchdown on a steeper face, a
            step's riser, is a stumble: :meth:`touchdown_ok` says no).
    """

    def __init__(
        self,
        robot: Robot,
        terrain: Terrain,
        friction: float = 1.0,
        baumgarte: tuple[float, float] = (400.0, 40.0),
        max_slope: float = math.radians(50.0),
    ) -> None:
        import pinocchio as pin

        if not (friction > 0 and math.isfinite(friction)):
            raise InvalidValueError("friction", friction, "a positive friction coefficient")
        if not (0 < max_slope < math.pi / 2):
            raise InvalidValueError("max_slope", max_slope, "an angle in (0, pi/2) [rad]")
        self._pin = pin
        self.robot = robot
        self.terrain = terrain
        self.model = robot.model
        self.data = self.model.createData()
        self.friction = float(friction)
        self.baumgarte = (float(baumgarte[0]), float(baumgarte[1]))
        self.max_slope = float(max_slope)
        self.min_normal_z = math.cos(self.max_slope)
        self.foot_radius = float(robot.metadata.get("foot_radius", FOOT_RADIUS))
        self.foot_id = {leg: int(self.model.getFrameId(FOOT_FRAMES[leg])) for leg in LEGS}
        self.hip_id = {leg: int(self.model.getFrameId(HIP_FRAMES[leg])) for leg in LEGS}
        self.nv = int(self.model.nv)
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 1e-9, 20)
        self._tau = np.zeros(self.nv)
        self._zero = np.zeros(self.nv)
        self._sets: dict[tuple[str, ...], tuple[Any, Any, Any]] = {}
        self._last_set: tuple[Any, Any, Any] = (None, None, None)  # the contact set forward() solved last
        self._anchors: dict[tuple[str, ...], tuple[tuple[float, float], ...]] = {}
        self._eye3 = np.eye(3)
        # Pinocchio returns a frame placement's translation as a view of the data's storage, which
        # updateFramePlacements rewrites in place: taken once, they read every step's positions
        oMf = self.data.oMf
        self._foot_p = {leg: oMf[self.foot_id[leg]].translation for leg in LEGS}
        self._hip_p = {leg: oMf[self.hip_id[leg]].translation for leg in LEGS}
        self._lwa = pin.LOCAL_WORLD_ALIGNED
        for legs in (("back",), ("front",), ("back", "front")):
            models = pin.StdVec_RigidConstraintModel()
            datas = pin.StdVec_RigidConstraintData()
            for leg in legs:
                frame = self.model.frames[self.foot_id[leg]]
                cm = pin.RigidConstraintModel(
                    pin.ContactType.CONTACT_3D,
                    self.model,
                    frame.parentJoint,
                    frame.placement,
                    0,
                    pin.SE3.Identity(),
                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
                )
                cm.name = leg
                bp = cm.m_baumgarte_parameters
                bp.Kp, bp.Kd = self.baumgarte
                cm.m_baumgarte_parameters = bp
                models.append(cm)
            for cm in models:
                datas.append(cm.createData())
            data = self.model.createData()
            pin.initConstraintDynamics(self.model, data, models, datas)
            self._sets[legs] = (models, datas, data)

    # ----------------------------------------------------------------- kinematics
    def update_kinematics(self, q: FloatArray, v: FloatArray) -> None:
        """Forward kinematics with velocities (and zero accelerations) into :attr:`data`."""
        self._pin.forwardKinematics(self.model, self.data, q, v, self._zero)
        self._pin.updateFramePlacements(self.model, self.data)

    def foot_position(self, leg: str) -> FloatArray:
        """``(x, z)`` of a foot centre after :meth:`update_kinematics` [m]."""
        return self._foot_p[leg][0::2].copy()

    def hip_position(self, leg: str) -> FloatArray:
        """``(x, z)`` of a hip after :meth:`update_kinematics` [m]."""
        return self._hip_p[leg][0::2].copy()

    def foot_xz(self, leg: str) -> tuple[float, float]:
        """:meth:`foot_position` as two floats [m] (no array made)."""
        x, _, z = self._foot_p[leg].tolist()
        return x, z

    def hip_xz(self, leg: str) -> tuple[float, float]:
        """:meth:`hip_position` as two floats [m] (no array made)."""
        x, _, z = self._hip_p[leg].tolist()
        return x, z

    def frame_velocity_xz(self, frame_id: int) -> tuple[float, float]:
        """``(x', z')`` of a frame after :meth:`update_kinematics` as two floats [m/s] (no array made)."""
        x, _, z = self._pin.getFrameVelocity(self.model, self.data, frame_id, self._lwa).linear.tolist()
        return x, z

    def foot_velocity(self, leg: str) -> FloatArray:
        """``(x', z')`` of a foot centre after :meth:`update_kinematics` [m/s]."""
        pin = self._pin
        vel = pin.getFrameVelocity(self.model, self.data, self.foot_id[leg], pin.LOCAL_WORLD_ALIGNED).linear
        return np.array((vel[0], vel[2]))

    def feet(self, q: FloatArray, v: FloatArray | None = None) -> dict[str, tuple[FloatArray, FloatArray]]:
        """Position and velocity of both feet ``leg -> ((x, z), (x', z'))``."""
        self.update_kinematics(q, self._zero if v is None else v)
        return {leg: (self.foot_position(leg), self.foot_velocity(leg)) for leg in LEGS}

    def gap(self, leg: str) -> tuple[float, Any]:
        """Signed clearance of a foot sphere above the terrain [m] and the nearest surface point."""
        x, _, z = self._foot_p[leg].tolist()
        s = self.terrain.closest(x, z)
        return s.distance - self.foot_radius, s

    def contacts_of(
        self, q: FloatArray, v: FloatArray, gap_tol: float = 1e-3, speed_tol: float = 5e-3
    ) -> tuple[Contact, ...]:
        """The feet of a state that are in contact: touching the terrain and at rest.

        A state reached by a touchdown has its stance feet exactly at rest (impact map) and on
        the terrain (up to the constraint stabilisation's residual), so the mode of a planning
        state can be read from the state itself.
        """
        self.update_kinematics(q, v)
        out = []
        for leg in LEGS:
            g, s = self.gap(leg)
            if abs(g) <= gap_tol and float(np.linalg.norm(self.foot_velocity(leg))) <= speed_tol:
                p = self.foot_position(leg)
                out.append(Contact(leg, (float(p[0]), float(p[1])), s.normal))
        return tuple(out)

    def touchdown_ok(self, normal: tuple[float, float]) -> bool:
        """Whether a foot can stand on a surface of this normal (not steeper than ``max_slope``)."""
        return normal[1] >= self.min_normal_z

    # ----------------------------------------------------------------- dynamics
    def _contact_set(self, contacts: Sequence[Contact]) -> tuple[Any, Any, Any]:
        """The constraint models and datas of these contacts (in leg order), anchored at their anchors."""
        if len(contacts) == 1:
            c = contacts[0]
            legs: tuple[str, ...] = (c.leg,)
            anchors: tuple[tuple[float, float], ...] = (c.anchor,)
        elif len(contacts) == 2:
            c, d = contacts
            legs, anchors = (c.leg, d.leg), (c.anchor, d.anchor)
        else:
            legs = tuple(c.leg for c in contacts)
            anchors = tuple(c.anchor for c in contacts)
        models, datas, data = self._sets[legs]
        if self._anchors.get(legs) != anchors:  # the world anchors of the constraints
            for k, c in enumerate(contacts):
                models[k].joint2_placement = self._pin.SE3(self._eye3, np.array((c.anchor[0], 0.0, c.anchor[1])))
            self._anchors[legs] = anchors
        return models, datas, data

    def friction_ok(self, f: tuple[float, float], normal: tuple[float, float], slack: float = 1e-6) -> bool:
        """``|f . t| <= mu f . n + slack`` and ``f . n >= -slack`` (``slack`` absorbs solver round-off)."""
        fn = f[0] * normal[0] + f[1] * normal[1]
        ft = f[0] * normal[1] - f[1] * normal[0]
        return fn >= -slack and abs(ft) <= self.friction * max(fn, 0.0) + slack

    def forward(self, q: FloatArray, v: FloatArray, tau: FloatArray, contacts: Sequence[Contact]) -> Forward:
        """Accelerations and contact forces, releasing contacts that would pull (module docstring).

        Args:
            q, v: Positions and velocities (7,).
            tau: Leg torques (4,) [N m] (hind hip, hind knee, front hip, front knee).
            contacts: The contacts before the step.
        """
        pin = self._pin
        full = self._tau
        full[3:] = tau  # full[:3], the passive base joints, stay zero
        # Pinocchio's aba and constraintDynamics return a new array (not a view of the data)
        if not contacts:
            return Forward(pin.aba(self.model, self.data, q, v, full), (), {}, {}, None)
        if len(contacts) == 1:
            active = list(contacts)
        elif len(contacts) == 2 and contacts[0].leg == LEGS[0]:  # two distinct legs, already in leg order
            active = [contacts[0], contacts[1]]
        else:
            active = sorted(contacts, key=_leg_order)
        released: dict[str, float] = {}
        while True:
            if not active:
                return Forward(pin.aba(self.model, self.data, q, v, full), (), {}, released, None)
            models, datas, data = self._last_set = self._contact_set(active)
            a = pin.constraintDynamics(self.model, data, q, v, full, models, datas, self.prox)
            lam = data.lambda_c.tolist()
            forces = {}
            worst, worst_fn = -1, -RELEASE_FORCE
            for k, c in enumerate(active):
                f = (lam[3 * k], lam[3 * k + 2])
                forces[c.leg] = f
                fn = f[0] * c.normal[0] + f[1] * c.normal[1]
                if fn < worst_fn:
                    worst, worst_fn = k, fn
            if worst < 0:
                break
            released[active[worst].leg] = worst_fn
            del active[worst]
        slipping = None
        for c in active:
            if not self.friction_ok(forces[c.leg], c.normal, RELEASE_FORCE):
                slipping = c.leg
                break
        return Forward(a, tuple(active), forces, released, slipping)

    def step(
        self,
        q: FloatArray,
        v: FloatArray,
        tau: FloatArray,
        contacts: Sequence[Contact],
        h: float,
        forward: Forward | None = None,
    ) -> tuple[FloatArray, FloatArray, Forward]:
        """One semi-implicit Euler step of ``h`` [s]: ``(q+, v+, forward result)``.

        ``forward``: :meth:`forward` of ``(q, v, tau, contacts)`` if already computed (a step from the
        same state with the same torques and contacts, of another length ``h``: the touchdown search's
        part steps); its accelerations and contact set are used as they are.
        """
        fw = self.forward(q, v, tau, contacts) if forward is None else forward
        v1 = v + h * fw.a
        if not fw.contacts:
            return q + h * v1, v1, fw
        # projections onto the constraints: the positions (one Gauss-Newton step, the least-norm
        # dq with J dq = -(p_c(q+) - p_anchor)) and the velocities (the stance feet's velocities
        # made exactly zero, the least-kinetic-energy correction: a zero-restitution "impact" of
        # size O(h))
        pin = self._pin
        model, kin = self.model, self.data
        q1 = q + h * v1
        pin.computeJointJacobians(model, kin, q1)
        pin.updateFramePlacements(model, kin)
        contacts = fw.contacts
        if len(contacts) == 1:
            c = contacts[0]
            # the (x, z) rows, contiguous like the (2 k, n) matrix below: the products' BLAS calls and bits
            J = pin.getFrameJacobian(model, kin, self.foot_id[c.leg], self._lwa)[0:3:2].copy()
            x, _, z = self._foot_p[c.leg].tolist()
            e = np.array((x - c.anchor[0], z - c.anchor[1]))
        else:
            nc = len(contacts)
            J = np.empty((2 * nc, self.nv))
            el: list[float] = []
            for k, c in enumerate(contacts):
                J[2 * k : 2 * k + 2] = pin.getFrameJacobian(model, kin, self.foot_id[c.leg], self._lwa)[0:3:2]
                x, _, z = self._foot_p[c.leg].tolist()
                el += (x - c.anchor[0], z - c.anchor[1])
            e = np.array(el)
        q1 = q1 - J.T @ solve(J @ J.T, e)
        # forward's last contact set: these contacts, anchored (looked up again for a given forward result,
        # whose contact set another call may have re-anchored since)
        models, datas, data = self._last_set if forward is None else self._contact_set(contacts)
        # impulseDynamics returns a new array (not a view of the data)
        v1 = pin.impulseDynamics(model, data, q1, v1, models, datas, 0.0, self.prox)
        return q1, v1, fw

    def impact(self, q: FloatArray, v: FloatArray, contacts: Sequence[Contact], new: str) -> Impact:
        """The impact map when the foot ``new`` touches down (module docstring).

        Args:
            q, v: State just before the impact.
            contacts: All contacts after the touchdown (the new one included).
            new: The leg that touches down.
        """
        pin = self._pin
        active = sorted(contacts, key=_leg_order)
        released: list[str] = []
        while True:
            models, datas, data = self._contact_set(active)
            vp = np.array(pin.impulseDynamics(self.model, data, q, v, models, datas, 0.0, self.prox))
            imp = np.asarray(data.impulse_c)
            impulses = {c.leg: (float(imp[3 * k]), float(imp[3 * k + 2])) for k, c in enumerate(active)}
            # an old contact that would pull under the impact is released (it is unloaded)
            pulling = [
                k
                for k, c in enumerate(active)
                if c.leg != new and impulses[c.leg][0] * c.normal[0] + impulses[c.leg][1] * c.normal[1] < -IMPULSE_SLACK
            ]
            if not pulling:
                break
            released.append(active[pulling[0]].leg)
            del active[pulling[0]]
        slipping = next((c.leg for c in active if not self.friction_ok(impulses[c.leg], c.normal, IMPULSE_SLACK)), None)
        return Impact(vp, tuple(active), impulses, tuple(released), slipping)

    def energy(self, q: FloatArray, v: FloatArray) -> float:
        """Kinetic plus potential energy [J] (potential zero at ``z = 0``)."""
        pin = self._pin
        kin = pin.computeKineticEnergy(self.model, self.data, q, v)
        pot = pin.computePotentialEnergy(self.model, self.data, q)
        return float(kin + pot)
