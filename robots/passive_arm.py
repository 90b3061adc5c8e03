"""N-link arm in the vertical (x, z) plane with a passive (unactuated) base joint.

The multi-link arm of thesis ch. 4 (Shkolnik & Tedrake, "High-dimensional underactuated motion
planning via task space control", IROS 2008): the same chain as
:mod:`~ompl_taskspace.robots.planar_arm` (N uniform rods, total length ``L``, total mass ``m``)
hanging under gravity from a passive pivot; joints 2..N carry torque-limited actuators. N = 2
is acrobot-like (with uniform rods instead of Spong's parameters).

Parameters (chosen, as the paper scales one arm over N; recorded here):

* ``total_length = 1 m``, ``total_mass = 1 kg`` split evenly over the links;
* all joints continuous (SO2 coordinates), ``q = 0`` hanging straight down;
* torque bound ``effort_limit = 1 N m`` on every actuated joint (``m g L / 2 = 4.9 N m`` is the
  arm's gravity torque when horizontal, so swing-up needs pumping); the base has effort 0;
* velocity bounds ``velocity_limit = 12 rad/s``; damping ``damping = 0.01 N m s/rad``;
* capsule radius as for the planar arm.

:func:`make_passive_chain` builds the same arm from per-link masses and lengths (the rods of the
seeded ``passive-arm-family``). :func:`holding_torques` and :func:`damping_step_bound` are two
properties of such a chain the problems use: the torque each joint needs to hold its outboard
links out horizontally, and the largest explicit integration step that is stable on the joint
damping.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import ChainLink, chain_robot, rod
from ompl_taskspace.robots.planar_arm import arm_links
from ompl_taskspace.robots.robot import DEFAULT_MAX_PINOCCHIO_DOFS, Robot

#: gravity [m/s^2]
G = 9.81
#: stability limits of ``h * lambda`` on the negative real axis: ``|R(-h lambda)| <= 1`` for the
#: decay ``v' = -lambda v`` (semi-implicit Euler: ``R(z) = 1 + z``; RK4: ``R(z) = 1 + z + z^2/2 +
#: z^3/6 + z^4/24``, whose real root of ``R(z) = 1`` is ``z = -2.785``)
STABILITY_LIMITS = {"semi_implicit_euler": 2.0, "rk4": 2.785}


def make_passive_arm(
    n_links: int = 5,
    total_length: float = 1.0,
    total_mass: float = 1.0,
    velocity_limit: float = 12.0,
    effort_limit: float = 1.0,
    damping: float = 0.01,
    link_radius: float | None = None,
    max_pinocchio_dofs: int = DEFAULT_MAX_PINOCCHIO_DOFS,
) -> Robot:
    """Build the passive-base arm (see the module docstring for the parameters)."""
    if isinstance(n_links, int) and n_links < 2:
        raise InvalidValueError("n_links", n_links, "at least 2 links (one passive, one actuated)")
    links = arm_links(
        n_links, total_length, total_mass, math.inf, velocity_limit, effort_limit, damping, passive_base=True
    )
    radius = min(0.02, 0.25 * total_length / n_links) if link_radius is None else float(link_radius)
    if not radius > 0:
        raise InvalidValueError("link_radius", link_radius, "a positive radius [m]")
    return chain_robot(
        f"passive_arm_{n_links}",
        links,
        plane="xz",
        radius=radius,
        source="ompl_taskspace.robots.passive_arm",
        max_pinocchio_dofs=max_pinocchio_dofs,
    )


def make_passive_chain(
    name: str,
    masses: Sequence[float],
    lengths: Sequence[float],
    effort_limit: float,
    velocity_limit: float = 12.0,
    damping: float = 0.01,
    max_pinocchio_dofs: int = DEFAULT_MAX_PINOCCHIO_DOFS,
) -> Robot:
    """A passive-base arm of uniform rods with per-link masses [kg] and lengths [m].

    Link ``k`` is a uniform rod of mass ``masses[k]`` and length ``lengths[k]`` (COM at mid-link,
    ``I = m l^2 / 12``); joint 1 is passive, joints 2..N are bounded by ``effort_limit`` [N m];
    every joint is continuous, bounded by ``velocity_limit`` [rad/s] and damped by ``damping``
    [N m s/rad]. The capsule radius is the arm's: ``min(0.02, l_min / 4)``.

    Raises:
        InvalidValueError: Fewer than two links, lists of different lengths, or a bad link value.
    """
    if len(masses) != len(lengths) or len(masses) < 2:
        raise InvalidValueError(
            "masses",
            list(masses),
            f"as many masses as lengths ({len(lengths)}), at least 2 (one passive, one actuated)",
        )
    links = [
        rod(
            float(length),
            float(mass),
            velocity=velocity_limit,
            effort=0.0 if k == 0 else effort_limit,
            damping=damping,
        )
        for k, (mass, length) in enumerate(zip(masses, lengths, strict=True))
    ]
    radius = min(0.02, 0.25 * min(float(x) for x in lengths))
    return chain_robot(
        name,
        links,
        plane="xz",
        radius=radius,
        source="ompl_taskspace.robots.passive_arm",
        max_pinocchio_dofs=max_pinocchio_dofs,
    )


def holding_torques(links: Sequence[ChainLink], gravity: float = G) -> np.ndarray:
    """The torque [N m] each joint needs to hold its outboard links straight out horizontally.

    ``tau_j = g sum_{k >= j} m_k d_jk``, with ``d_jk`` the distance of link ``k``'s COM from joint
    ``j`` along the straight chain: the largest static gravity torque on joint ``j`` while the
    links beyond it stay straight (it is the generalised gravity force of joint ``j`` with the
    chain straight and horizontal).
    """
    out = np.zeros(len(links))
    for j in range(len(links)):
        reach, torque = 0.0, 0.0
        for lk in links[j:]:
            torque += lk.mass * (reach + lk.com)
            reach += lk.length
        out[j] = gravity * torque
    return out


def _mass_matrix(links: Sequence[ChainLink], q: np.ndarray) -> np.ndarray:
    """The joint-space inertia ``M(q) = T^T A(phi) T`` of a planar chain of these links.

    ``A_jk = a_jk cos(phi_j - phi_k)`` in the absolute link angles ``phi = T q`` (``T`` lower
    triangular of ones), with ``a_jj = I_j + m_j c_j^2 + l_j^2 s_j`` and ``a_jk = l_j (m_k c_k +
    l_k s_k)`` for ``j < k`` (``s_k`` the mass beyond link ``k``), as in
    :mod:`~ompl_taskspace.robots.planar_dynamics`.
    """
    m = np.array([lk.mass for lk in links])
    length = np.array([lk.length for lk in links])
    c = np.array([lk.com for lk in links])
    inertia = np.array([lk.inertia for lk in links])
    beyond = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])
    coupling = m * c + length * beyond
    a = np.triu(length[:, None] * coupling[None, :], 1)
    a = a + a.T
    a[np.diag_indices(len(links))] = inertia + m * c**2 + length**2 * beyond
    phi = np.cumsum(q)
    T = np.tril(np.ones((len(links), len(links))))
    return T.T @ (a * np.cos(phi[:, None] - phi[None, :])) @ T


def damping_rate(links: Sequence[ChainLink], q: Sequence[float] | None = None) -> float:
    """``lambda_max(M(q)^-1 B)`` [1/s]: the fastest decay rate of the joint damping ``B`` at ``q``.

    The generalised eigenvalues of ``B x = lambda M x`` are those of ``L^-1 B L^-T`` with ``M =
    L L^T`` (symmetric, so ``eigvalsh``). ``q`` defaults to the straight chain (all joints 0), the
    configuration where the rate is largest: the light tip links are then least loaded by the
    rest of the chain (``tests/test_passive_arm_stability.py`` checks 300 random configurations each of
    chains of 3, 10 and 20 links with link masses and lengths varied by 30 %: none exceeds it).
    """
    n = len(links)
    qv = np.zeros(n) if q is None else np.asarray(q, dtype=float).reshape(n)
    B = np.diag([lk.damping for lk in links])
    if not B.any():
        return 0.0
    try:
        L_inv = np.linalg.inv(np.linalg.cholesky(_mass_matrix(links, qv)))
    except np.linalg.LinAlgError:
        raise InvalidValueError(
            "links", [lk.mass for lk in links], "links with positive masses (the inertia matrix is singular)"
        ) from None
    return float(np.linalg.eigvalsh(L_inv @ B @ L_inv.T).max())


def damping_step_bound(links: Sequence[ChainLink], integrator: str, q: Sequence[float] | None = None) -> float:
    """The largest integration step [s] at which ``integrator`` is stable on the joint damping.

    Explicit integration of ``M v' = -B v`` multiplies the fastest damped mode by ``R(-h lambda)``
    per step (``lambda`` from :func:`damping_rate`), which stays within ``[-1, 1]`` only for
    ``h <= c / lambda`` (``c`` from :data:`STABILITY_LIMITS`); above it the mode grows every step
    and the state diverges. The bound is the smaller of those at the straight chain and at ``q``.
    ``inf`` without damping.

    Raises:
        InvalidValueError: An unknown integrator.
    """
    if integrator not in STABILITY_LIMITS:
        raise InvalidValueError("integrator", integrator, f"one of {list(STABILITY_LIMITS)}")
    rate = damping_rate(links)
    if q is not None:
        rate = max(rate, damping_rate(links, q))
    return math.inf if rate <= 0 else STABILITY_LIMITS[integrator] / rate
