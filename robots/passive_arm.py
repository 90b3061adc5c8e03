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
"""

from __future__ import annotations

import math

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.robots.chain import chain_robot
from ompl_taskspace.robots.planar_arm import arm_links
from ompl_taskspace.robots.robot import DEFAULT_MAX_PINOCCHIO_DOFS, Robot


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
