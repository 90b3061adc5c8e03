"""Polar centre of mass of a planar chain: ``y = (theta_com, r_com)`` or ``theta_com`` alone.

The task space of thesis contribution 4 (A. Shkolnik, PhD thesis, MIT 2010, ch. 4; Shkolnik &
Tedrake, "High-dimensional underactuated motion planning via task space control", IROS 2008):
an N-link arm on a passive pivot is controlled and planned through the angle and the distance of
its centre of mass seen from the pivot, whatever N.

Closed form, O(N), batch-vectorised (no Pinocchio, so any N). With absolute link angles
``phi_k = phi0 + sum_{i<=k} q_i``, unit vectors ``e_k = (cos phi_k, sin phi_k)``, joint points
``p_k`` (``p_0`` the pivot, see :mod:`~ompl_taskspace.robots.planar_kinematics`), link masses
``m_k``, COM offsets ``c_k`` along each link and ``M = sum m_k``:

    g_k   = p_k + c_k e_k                               (COM of link k)
    c     = sum_k m_k g_k / M - p_0 = (u, w)            (COM relative to the pivot)
    J_c[:, i] = R90 sum_{k>=i} m_k (g_k - p_i) / M      (joint i turns everything beyond it about p_i;
                                                         R90 (a, b) = (-b, a))
    a0    = J_c' q' = sum_k m_k a_k / M,  a_k = -sum_{j<k} l_j w_j^2 e_j - c_k w_k^2 e_k
                                                        (COM acceleration at q'' = 0, w = phi')

and in polar form (``theta`` measured from the chain's rest direction ``phi0``, counter-clockwise,
so ``theta = 0`` hanging straight down for the vertical-plane robots, ``+-pi`` upright):

    theta = atan2(w, u) - phi0 (wrapped to [-pi, pi)),     r = |c|
    H_theta = (u J_w - w J_u) / r^2,                        H_r = (u J_u + w J_w) / r
    H_theta' q' = (c x a0) / r^2 - 2 theta' r' / r,         H_r' q' = (c . a0) / r + r theta'^2

(``x`` the planar cross product, ``theta' = H_theta q'``, ``r' = H_r q'``), from differentiating
``theta' = (c x c') / r^2`` and ``r' = (c . c') / r`` once more. The map is singular where
``r = 0`` (the COM on the pivot); the Jacobian there is not finite.

``tests/test_com_task_space.py`` checks ``J`` and ``H' q'`` against central differences and
against Pinocchio's ``centerOfMass`` / ``jacobianCenterOfMass`` (COM drift ``data.acom``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.task_space import TaskSpace

if TYPE_CHECKING:
    from ompl_taskspace.robots.planar_kinematics import PlanarChain
    from ompl_taskspace.robots.robot import Robot
    from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace

FloatArray = NDArray[np.float64]

#: the coordinate selections :class:`PolarCom` accepts
COMPONENTS = (("theta", "r"), ("theta",), ("r",))


def _wrap(a: FloatArray) -> FloatArray:
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


class PolarCom(TaskSpace):
    """Polar centre of mass ``(theta_com, r_com)`` (or ``theta_com`` alone) of a planar chain.

    Args:
        chain: The chain's closed-form kinematics (lengths, pivot, rest direction ``phi0``).
        masses: Link masses ``m_k`` [kg].
        coms: Distance of each link's COM from its joint along the link ``c_k`` [m].
        components: Which coordinates to keep, in order: ``("theta", "r")`` (default),
            ``("theta",)`` (the COM angle alone) or ``("r",)`` (the COM radius alone, e.g. a
            lower-priority task).
        bounds: Sampling bounds; default ``theta`` in ``[-pi, pi]``, ``r`` in ``[0, r_max]``
            (``r_max`` the straight chain's COM distance).

    Attributes:
        angle_mask: Which task coordinates are angles (``theta_com``).
        r_max: COM distance of the straight chain [m].
    """

    def __init__(
        self,
        chain: PlanarChain,
        masses: Sequence[float] | FloatArray,
        coms: Sequence[float] | FloatArray,
        *,
        components: Sequence[str] = ("theta", "r"),
        bounds: tuple[Sequence[float] | FloatArray, Sequence[float] | FloatArray] | None = None,
    ) -> None:
        n = chain.n_links
        m = np.asarray(masses, dtype=float).reshape(-1)
        c = np.asarray(coms, dtype=float).reshape(-1)
        if m.size != n or c.size != n:
            raise InvalidValueError("masses, coms", (m.size, c.size), f"{n} values each (one per link)")
        if np.any(m < 0) or not m.sum() > 0:
            raise InvalidValueError("masses", m.tolist(), "non-negative link masses with a positive total")
        self.chain = chain
        self.n_q = n
        self.masses = m
        self.coms = c
        self.total_mass = float(m.sum())
        comps = tuple(components)
        if comps not in COMPONENTS:
            raise InvalidValueError("components", list(components), f"one of {[list(c) for c in COMPONENTS]}")
        self.components = comps
        self._rows = [("theta", "r").index(k) for k in comps]
        self.name = {("theta", "r"): "polar_com", ("theta",): "com_angle", ("r",): "com_radius"}[comps]
        self._mass_beyond = np.cumsum(m[::-1])[::-1]  # sum_{k>=i} m_k
        cumlen = np.concatenate([[0.0], np.cumsum(chain.lengths)[:-1]])
        self.r_max = float((m * (cumlen + c)).sum() / self.total_mass)
        self.angle_mask = np.array([k == "theta" for k in comps])
        if bounds is None:
            full_low, full_high = np.array([-math.pi, 0.0]), np.array([math.pi, self.r_max])
            bounds = (full_low[self._rows], full_high[self._rows])
        self._set_bounds(*bounds)
        self._cache: dict[str, object] = {}  # one-state cache, shared with select() siblings

    def select(self, components: Sequence[str]) -> PolarCom:
        """The same chain's polar COM with other ``components`` (sharing this one's one-state cache,
        so that a ``theta`` task and an ``r`` task of one controller evaluate the chain once)."""
        other = PolarCom(self.chain, self.masses, self.coms, components=components)
        other._cache = self._cache
        return other

    @classmethod
    def from_robot(cls, robot: Robot, components: Sequence[str] = ("theta", "r")) -> PolarCom:
        """The polar COM of a planar chain robot (``robot.chain`` and its ``ChainLink`` parameters)."""
        links = robot.metadata.get("links")
        if robot.chain is None or not links:
            raise InvalidValueError(
                "robot", robot.name, "a planar chain robot (pendulum, acrobot, planar_arm, passive_arm)"
            )
        return cls(robot.chain, [lk.mass for lk in links], [lk.com for lk in links], components=components)

    # ----------------------------------------------------------------- COM in the plane
    def _geometry(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Unit vectors ``e (..., N, 2)``, joint points ``p (..., N+1, 2)``, link COMs ``g (..., N, 2)``, ``c``."""
        ch = self.chain
        phi = ch.absolute_angles(q)
        e = np.stack((np.cos(phi), np.sin(phi)), axis=-1)
        p = np.empty(q.shape[:-1] + (ch.n_links + 1, 2))
        p[..., 0, :] = ch.base
        np.cumsum(e * ch.lengths[:, None], axis=-2, out=p[..., 1:, :])
        p[..., 1:, :] += np.asarray(ch.base)
        g = p[..., :-1, :] + self.coms[:, None] * e
        c = np.einsum("k,...kd->...d", self.masses, g) / self.total_mass - np.asarray(ch.base)
        return e, p, g, c

    def com(self, q: FloatArray) -> FloatArray:
        """COM relative to the pivot ``c = (u, w)`` [m], shape ``(..., 2)``."""
        return self._geometry(np.asarray(q, dtype=float))[3]

    def com_jacobian(self, q: FloatArray) -> FloatArray:
        """``J_c = dc/dq`` ``(..., 2, N)`` (see the module docstring)."""
        q = np.asarray(q, dtype=float)
        _, p, g, _ = self._geometry(q)
        return self._com_jacobian(p, g)

    def _com_jacobian(self, p: FloatArray, g: FloatArray) -> FloatArray:
        mg = self.masses[:, None] * g
        s = np.flip(np.cumsum(np.flip(mg, axis=-2), axis=-2), axis=-2)  # sum_{k>=i} m_k g_k
        d = (s - self._mass_beyond[:, None] * p[..., :-1, :]) / self.total_mass
        return np.stack((-d[..., 1], d[..., 0]), axis=-2)

    def com_drift(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """COM acceleration at zero joint acceleration ``J_c' q'`` [m/s^2], shape ``(..., 2)``."""
        q = np.asarray(q, dtype=float)
        e, _, _, _ = self._geometry(q)
        return self._drift(e, np.asarray(v, dtype=float))

    def _drift(self, e: FloatArray, v: FloatArray) -> FloatArray:
        w2 = np.cumsum(v, axis=-1) ** 2
        seg = -(self.chain.lengths * w2)[..., None] * e  # acceleration of p_{k+1} - p_k
        acc_p = np.cumsum(seg, axis=-2) - seg  # exclusive prefix sum: acceleration of p_k
        acc_g = acc_p - (self.coms * w2)[..., None] * e
        return np.einsum("k,...kd->...d", self.masses, acc_g) / self.total_mass

    # ----------------------------------------------------------------- one state, fast path
    def _state_terms(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, H, H' q')`` of both coordinates ``(theta, r)`` at one state (cached)."""
        n = self.n_q
        if x.size < 2 * n:
            x = np.concatenate([x[:n], np.zeros(n)])
        key = x[: 2 * n].tobytes()
        cache = self._cache
        if cache.get("key") == key:
            return cache["value"]  # type: ignore[return-value]
        ch = self.chain
        q, v = x[:n], x[n : 2 * n]
        m, cm, L, mt = self.masses, self.coms, ch.lengths, self.total_mass
        phi = ch.base_angle + np.cumsum(q)
        e = np.array([np.cos(phi), np.sin(phi)])  # (2, N): rows x, z
        p = np.empty((2, n + 1))  # joint points relative to the pivot
        p[:, 0] = 0.0
        np.cumsum(L * e, axis=1, out=p[:, 1:])
        g = p[:, :-1] + cm * e  # link COMs
        c = g @ m / mt  # (u, w)
        sg = np.cumsum((m * g)[:, ::-1], axis=1)[:, ::-1]  # sum_{k>=i} m_k g_k
        d = (sg - self._mass_beyond * p[:, :-1]) / mt
        Jx, Jz = -d[1], d[0]  # J_c = R90 d
        w2 = np.cumsum(v) ** 2
        seg = -(L * w2) * e
        a0 = (np.cumsum(seg, axis=1) - seg - (cm * w2) * e) @ m / mt
        cx, cz = float(c[0]), float(c[1])
        a0x, a0z = float(a0[0]), float(a0[1])
        cdx, cdz = float(Jx @ v), float(Jz @ v)
        r2 = cx * cx + cz * cz
        r = math.sqrt(r2)
        H = np.empty((2, n))
        if r > 0:
            np.divide(cx * Jz - cz * Jx, r2, out=H[0])
            np.divide(cx * Jx + cz * Jz, r, out=H[1])
            thd = (cx * cdz - cz * cdx) / r2
            rd = (cx * cdx + cz * cdz) / r
            d_theta = (cx * a0z - cz * a0x) / r2 - 2.0 * thd * rd / r
            d_r = (cx * a0x + cz * a0z) / r + r * thd * thd
        else:  # the COM on the pivot: the polar coordinates are undefined
            H.fill(math.nan)
            thd = rd = d_theta = d_r = math.nan
        theta = (math.atan2(cz, cx) - ch.base_angle + math.pi) % (2 * math.pi) - math.pi
        value = (np.array([theta, r]), H, np.array([d_theta, d_r]))
        cache["key"] = key
        cache["value"] = value
        return value

    def task_terms(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(y, H, H' q')`` at one state ``x = (q, q')`` in one pass (what a PFL task needs)."""
        y, H, d = self._state_terms(np.asarray(x, dtype=float))
        rows = self._rows
        return y[rows], H[rows], d[rows]

    # ----------------------------------------------------------------- polar task space
    def _polar(self, c: FloatArray) -> tuple[FloatArray, FloatArray]:
        theta = _wrap(np.arctan2(c[..., 1], c[..., 0]) - self.chain.base_angle)
        return theta, np.hypot(c[..., 0], c[..., 1])

    def project(self, x: FloatArray) -> FloatArray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return self._state_terms(x)[0][self._rows]
        theta, r = self._polar(self.com(x[..., : self.n_q]))
        return np.stack((theta, r), axis=-1)[..., self._rows]

    def project_batch(self, X: FloatArray) -> FloatArray:
        theta, r = self._polar(self.com(np.atleast_2d(np.asarray(X, dtype=float))[:, : self.n_q]))
        return np.stack((theta, r), axis=1)[:, self._rows]

    def _polar_jacobian(self, c: FloatArray, Jc: FloatArray) -> FloatArray:
        u, w = c[..., 0, None], c[..., 1, None]
        r2 = u * u + w * w
        with np.errstate(divide="ignore", invalid="ignore"):
            h_theta = (u * Jc[..., 1, :] - w * Jc[..., 0, :]) / r2
            h_r = (u * Jc[..., 0, :] + w * Jc[..., 1, :]) / np.sqrt(r2)
        return np.stack((h_theta, h_r), axis=-2)[..., self._rows, :]

    def jacobian(self, x: FloatArray) -> FloatArray:
        """``H = dy/dq`` ``(p, N)``."""
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return self._state_terms(x)[1][self._rows]
        _, p, g, c = self._geometry(x[..., : self.n_q])
        return self._polar_jacobian(c, self._com_jacobian(p, g))

    def jacobian_and_drift(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(H, H' q')`` at the state ``x = (q, q')`` (one forward pass for both)."""
        x = np.asarray(x, dtype=float)
        n = self.n_q
        if x.shape[-1] < 2 * n:
            raise InvalidValueError("x", x.shape, f"a state with {n} positions and {n} velocities")
        if x.ndim == 1:
            _, H1, d1 = self.task_terms(x)
            return H1, d1
        q, v = x[..., :n], x[..., n : 2 * n]
        e, p, g, c = self._geometry(q)
        Jc = self._com_jacobian(p, g)
        H = self._polar_jacobian(c, Jc)
        a0 = self._drift(e, v)
        cdot = np.einsum("...dn,...n->...d", Jc, v)
        u, w = c[..., 0], c[..., 1]
        r2 = u * u + w * w
        r = np.sqrt(r2)
        with np.errstate(divide="ignore", invalid="ignore"):
            theta_dot = (u * cdot[..., 1] - w * cdot[..., 0]) / r2
            r_dot = (u * cdot[..., 0] + w * cdot[..., 1]) / r
            d_theta = (u * a0[..., 1] - w * a0[..., 0]) / r2 - 2.0 * theta_dot * r_dot / r
            d_r = (u * a0[..., 0] + w * a0[..., 1]) / r + r * theta_dot**2
        return H, np.stack((d_theta, d_r), axis=-1)[..., self._rows]

    def jacobian_dot_times_v(self, x: FloatArray) -> FloatArray:
        """``H'(q, q') q'`` ``(p,)``: the task acceleration at zero joint acceleration."""
        return self.jacobian_and_drift(x)[1]

    def velocity(self, x: FloatArray) -> FloatArray:
        """Task velocity ``y' = H q'`` ``(p,)``."""
        x = np.asarray(x, dtype=float)
        return self.jacobian(x) @ x[self.n_q : 2 * self.n_q]


def nearest_actuated_joint(actuated: NDArray[np.bool_], fraction: float, n_joints: int | None = None) -> int:
    """The actuated joint nearest to ``fraction`` of an ``n_joints`` chain (ties: nearer the base)."""
    idx = np.flatnonzero(actuated)
    n = len(actuated) if n_joints is None else n_joints
    return int(idx[np.argmin(np.abs(idx - fraction * n))])


def com_phase_space(
    robot: Robot,
    *,
    hip: float | None = None,
    angular_speed: float = 8.0,
    velocity_scale: float = 0.3,
    radial_speed: float = 0.5,
    radius_band: float = 0.9,
    radius_weight: float = 5.0,
    hip_range: float = 0.5,
    hip_speed: float = 3.0,
) -> PhaseTaskSpace:
    """The planning space of the swing-up: the phase of the COM angle and one more coordinate.

    ``z = (theta, w c, s theta', s w c')``
    (:class:`~ompl_taskspace.spaces.phase_task_space.PhaseTaskSpace`, ``s = velocity_scale`` [s])
    with ``theta`` in [-pi, pi] and ``theta'`` in ``+-angular_speed`` [rad/s], and ``c``

    * ``hip = None``: the COM radius ``r`` (the polar COM ``(theta_com, r_com)``), sampled in
      ``[radius_band r_max, r_max]`` (near the straight chain, so that folded chains are far from
      every sample) with ``r'`` in ``+-radial_speed`` [m/s], ``w = radius_weight`` [1/m];
    * ``hip`` a fraction of the chain: the angle of the actuated joint nearest to it (see
      :func:`~ompl_taskspace.planners.ts_rrt_pfl.hip_joint`), sampled in ``+-hip_range`` [rad] with
      its rate in ``+-hip_speed`` [rad/s], ``w = 1``: with the other joints held straight this is
      the whole state of the "virtual acrobot" the swing-up controller makes of the chain.

    Both are also sensible KPIECE/EST projections.
    """
    from ompl_taskspace.spaces.phase_task_space import PhaseTaskSpace

    if not 0.0 <= radius_band < 1.0:
        raise InvalidValueError("radius_band", radius_band, "a fraction in [0, 1)")
    polar = PolarCom.from_robot(robot)
    if hip is None:
        return PhaseTaskSpace(
            polar,
            [-angular_speed, -radial_speed],
            [angular_speed, radial_speed],
            velocity_scale,
            weights=[1.0, radius_weight],
            position_low=[-math.pi, radius_band * polar.r_max],
            position_high=[math.pi, polar.r_max],
        )
    from ompl_taskspace.spaces.joint_task_space import JointTaskSpace
    from ompl_taskspace.spaces.stacked_task_space import StackedTaskSpace

    if not np.any(robot.actuated):
        raise InvalidValueError("robot", robot.name, "a robot with an actuated joint")
    joint = nearest_actuated_joint(robot.actuated, hip, robot.n_dofs)
    wraps = np.array([d.wraps for d in robot.dofs], dtype=bool)
    hip_space = JointTaskSpace(robot.n_dofs, [joint], angle_mask=wraps, name="hip")
    task = StackedTaskSpace([polar.select(("theta",)), hip_space], name="com_angle + hip")
    return PhaseTaskSpace(
        task,
        [-angular_speed, -hip_speed],
        [angular_speed, hip_speed],
        velocity_scale,
        position_low=[-math.pi, -hip_range],
        position_high=[math.pi, hip_range],
    )
