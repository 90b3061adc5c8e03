"""N-link planar arm in the horizontal (x, y) plane, fixed total length, N from 2 to 1500.

The arm of the TS-RRT experiment (Shkolnik & Tedrake, ICRA 2009, "Path planning in 1000+
dimensions using a task-space Voronoi bias"; thesis ch. 2): N revolute joints, links of
length ``L / N`` so that the reach is the same for every N, base fixed at the origin.

Parameters (the paper gives the geometry, not the inertias; the values below are chosen and
recorded here):

* ``total_length L = 1 m``; link ``k`` has length ``L / N``;
* mass: uniform rods of total mass ``total_mass = 1 kg`` (``m / N`` per link, ``I = m_k l_k^2 / 12``);
* joints revolute with symmetric limits ``joint_limit`` (default pi: the full circle without
  wrap-around, so the state space is one bounded real vector even at N = 1500); pass
  ``joint_limit = inf`` for continuous (SO2) joints;
* joint velocity bound ``velocity_limit = 1 rad/s`` (the control bound in kinematic mode);
  torque bound ``effort_limit = 1 N m`` (dynamic mode); no damping unless ``damping`` is set;
* collision: capsules of radius ``link_radius`` (default ``min(0.01, 0.25 L / N)`` so that
  links two apart never touch when the arm is straight).

The horizontal plane means gravity (along -z) does no work: in dynamic mode the arm moves only
under its torques. Long chains use the closed-form kinematics; Pinocchio data is built only for
``N <= max_pinocchio_dofs`` (200 by default; docs/ompl_bindings.md, "Pinocchio on long chains", says why).
"""

from __future__ import annotations

import math

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import chain_robot, rod
from ompl_taskspace.robots.robot import DEFAULT_MAX_PINOCCHIO_DOFS, Robot

MAX_LINKS = 5000


def arm_links(
    n_links: int,
    total_length: float,
    total_mass: float,
    joint_limit: float,
    velocity_limit: float,
    effort_limit: float,
    damping: float,
    passive_base: bool = False,
) -> list:
    """Link parameters shared by :func:`make_planar_arm` and the passive arm."""
    if not (isinstance(n_links, int) and 1 <= n_links <= MAX_LINKS):
        raise InvalidValueError("n_links", n_links, f"an integer from 1 to {MAX_LINKS}")
    for key, value in (("total_length", total_length), ("total_mass", total_mass), ("velocity_limit", velocity_limit)):
        if not (value > 0 and math.isfinite(value)):
            raise InvalidValueError(key, value, "a positive finite number")
    if not joint_limit > 0:
        raise InvalidValueError("joint_limit", joint_limit, "a positive angle [rad] or inf")
    if not effort_limit > 0:
        raise InvalidValueError("effort_limit", effort_limit, "a positive torque [N m]")
    if damping < 0:
        raise InvalidValueError("damping", damping, "a non-negative number")
    length = total_length / n_links
    mass = total_mass / n_links
    continuous = not math.isfinite(joint_limit)
    links = []
    for k in range(n_links):
        links.append(
            rod(
                length,
                mass,
                continuous=continuous,
                limit=joint_limit if not continuous else math.pi,
                velocity=velocity_limit,
                effort=0.0 if (passive_base and k == 0) else effort_limit,
                damping=damping,
            )
        )
    return links


def make_planar_arm(
    n_links: int = 10,
    total_length: float = 1.0,
    total_mass: float = 1.0,
    joint_limit: float = math.pi,
    velocity_limit: float = 1.0,
    effort_limit: float = 1.0,
    damping: float = 0.0,
    link_radius: float | None = None,
    max_pinocchio_dofs: int = DEFAULT_MAX_PINOCCHIO_DOFS,
) -> Robot:
    """Build the N-link horizontal planar arm (see the module docstring for the parameters)."""
    links = arm_links(n_links, total_length, total_mass, joint_limit, velocity_limit, effort_limit, damping)
    radius = min(0.01, 0.25 * total_length / n_links) if link_radius is None else float(link_radius)
    if not radius > 0:
        raise InvalidValueError("link_radius", link_radius, "a positive radius [m]")
    return chain_robot(
        f"planar_arm_{n_links}",
        links,
        plane="xy",
        radius=radius,
        source="ompl_taskspace.robots.planar_arm",
        max_pinocchio_dofs=max_pinocchio_dofs,
    )
