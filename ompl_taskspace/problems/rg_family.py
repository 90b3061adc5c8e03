"""``rg-family``: a seeded family of swing-up and steering problems, development and evaluation members.

A reachability-guided planner's defaults (reachable-set duration, rejection rule, metric) must
hold on systems they were not chosen on. This family draws such systems: member ``K`` of class
``C`` is built from its own random stream ``numpy.random.default_rng((FAMILY_SEED, c, K))``
(``c`` the class's index in :data:`CLASSES`), so it is the same on every machine and no member
depends on another. The classes:

* ``pendulum``: a point-mass pendulum, hanging at rest -> upright at rest. Mass 0.5-2 kg, length
  0.5-1.5 m, damping 0-0.2 N m s/rad, torque bound 0.3-0.7 of ``m g l`` (below it: the
  pendulum cannot be lifted quasi-statically and must pump energy; above 0.3 the bang-bang
  pump ``u = u_max sign(omega)`` gains energy faster than the damping takes it, which the tests
  check by simulation), velocity bound 1.5 times the upright-at-rest energy's bottom speed
  ``2 sqrt(g / l)``.
* ``acrobot``: two uniform rods (shoulder passive, elbow actuated), hanging at rest -> both
  upright at rest. Masses 0.6-1.5 kg, lengths 0.6-1.4 m (shoulder link) and 0.8-1.8 m (elbow
  link), centres of mass at mid-link, inertias ``m l^2 / 12`` about them; damping 0.02-0.12 N m
  s/rad; elbow torque bound 0.25-0.5 of the elbow link's gravity torque ``m2 g lc2`` (the
  package's Spong acrobot is solved at 0.2 of it; below 1 it cannot hold the elbow link
  out horizontally: hard, but feasible); velocity bounds Spong's (10, 15) rad/s scaled by
  ``sqrt(3 m / (l1 + l2))`` (shorter chains swing faster).
* ``car``: the kinematic car of the ``car`` problem (0.4 m x 0.2 m) in a 10 m x 10 m world
  with 2 or 3 walls (0.3 m thick) across it at about even spacing, each with one gap 0.5-0.9 m
  wide at a random height; start ``(1, y0, theta0)``, goal position ``(9, y1)`` within 0.3 m.
* ``double_integrator``: a point mass (a disc of radius 0.1 m) with bounded acceleration in the
  plane, state ``(x, y, vx, vy)`` (:mod:`~ompl_taskspace.robots.point_mass`), in a walled world
  drawn as the car's (2 or 3 walls, one gap 0.5-0.9 m wide each); acceleration bound 0.5-1.5
  m/s^2 and speed bound 1-2 m/s per axis; start ``(1, y0)`` at rest, goal ``(9, y1)`` at rest
  within 0.3 in the distance ``sqrt(dx^2 + dy^2 + 0.04 (dvx^2 + dvy^2))`` (so it must brake: at
  the goal point the speed is below 1.5 m/s, and below 0.3 m/s from 0.25 m away).

**The two sets.** :data:`DEVELOPMENT` (members 0-99) is where a planner's defaults are chosen;
:data:`EVALUATION` (members 1000-1099) is where reported figures are measured, and no default is
chosen there. Any other ``member >= 0`` is a valid problem of neither set.

In a ``.cfg`` file: ``problem = rg-family`` with ``class = acrobot`` and ``member = 1004``; from
Python: ``make_problem("rg-family", {"class": "acrobot", "member": 1004})``, or
:func:`family_member` for the drawn parameters alone. The chains use the closed-form dynamics
with RK4 by default (``integrator``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import PROBLEMS, Problem, StateGoal, register_problem
from ompl_taskspace.problems.common import chain_dynamics, finish_problem
from ompl_taskspace.robots import make_acrobot, make_pendulum
from ompl_taskspace.spaces.state_space import StateLayout

#: the family's fixed entropy: member K of class c is drawn from default_rng((FAMILY_SEED, c, K))
FAMILY_SEED = 34_2009
#: the classes, in the order of their stream index
CLASSES = ("pendulum", "acrobot", "car", "double_integrator")
#: the development members: defaults are chosen here
DEVELOPMENT = range(0, 100)
#: the evaluation members: reported figures are measured here (disjoint from DEVELOPMENT)
EVALUATION = range(1000, 1100)
#: gravity [m/s^2]
G = 9.81


@dataclass(frozen=True)
class Member:
    """The drawn parameters of one family member.

    Attributes:
        kind: The class (one of :data:`CLASSES`).
        member: The member number ``K``.
        values: The drawn physical parameters by name (SI units: kg, m, N m, N m s/rad, rad/s).
        obstacles: The car's walls in the ``obstacles`` parameter's text form ("" for the chains).
        start: The start state.
    """

    kind: str
    member: int
    values: dict[str, float]
    obstacles: str
    start: tuple[float, ...]


def family_member(kind: str, member: int) -> Member:
    """The parameters of member ``member`` of class ``kind`` (see the module docstring for the ranges).

    Raises:
        InvalidValueError: An unknown class or a negative member.
    """
    from ompl_taskspace.core.exceptions import InvalidValueError

    if kind not in CLASSES:
        raise InvalidValueError("class", kind, f"one of {', '.join(CLASSES)}")
    if not (isinstance(member, int) and not isinstance(member, bool) and member >= 0):
        raise InvalidValueError("member", member, "an integer >= 0")
    rng = np.random.default_rng((FAMILY_SEED, CLASSES.index(kind), member))
    if kind == "pendulum":
        m, length = rng.uniform(0.5, 2.0), rng.uniform(0.5, 1.5)
        v = {
            "mass": m,
            "length": length,
            "damping": rng.uniform(0.0, 0.2),
            "torque_limit": rng.uniform(0.3, 0.7) * m * G * length,
            "velocity_limit": 1.5 * 2.0 * math.sqrt(G / length),
        }
        return Member(kind, member, v, "", (0.0, 0.0))
    if kind == "acrobot":
        m1, m2 = rng.uniform(0.6, 1.5), rng.uniform(0.6, 1.5)
        l1, l2 = rng.uniform(0.6, 1.4), rng.uniform(0.8, 1.8)
        scale = math.sqrt(3.0 / (l1 + l2))
        v = {
            "m1": m1,
            "m2": m2,
            "l1": l1,
            "l2": l2,
            "lc1": l1 / 2,
            "lc2": l2 / 2,
            "I1": m1 * l1 * l1 / 12,
            "I2": m2 * l2 * l2 / 12,
            "damping": rng.uniform(0.02, 0.12),
            "torque_limit": rng.uniform(0.25, 0.5) * m2 * G * l2 / 2,
            "velocity_limit_1": 10.0 * scale,
            "velocity_limit_2": 15.0 * scale,
        }
        return Member(kind, member, v, "", (0.0, 0.0, 0.0, 0.0))
    # car and double integrator: walls across x at about even spacing, one gap each
    values, rects = _walls(rng)
    if kind == "double_integrator":
        y0, y1 = rng.uniform(1.0, 9.0), rng.uniform(1.0, 9.0)
        values["goal_y"] = y1
        values["accel_limit"] = rng.uniform(0.5, 1.5)
        values["velocity_limit"] = rng.uniform(1.0, 2.0)
        return Member(kind, member, values, "; ".join(rects), (1.0, y0, 0.0, 0.0))
    y0, theta0, y1 = rng.uniform(1.0, 9.0), rng.uniform(-math.pi, math.pi), rng.uniform(1.0, 9.0)
    values["goal_y"] = y1
    return Member(kind, member, values, "; ".join(rects), (1.0, y0, theta0))


def _walls(rng: np.random.Generator) -> tuple[dict[str, float], list[str]]:
    """2 or 3 walls (0.3 m thick) across a 10 m x 10 m world, one gap each: the drawn values and the rects."""
    n_walls = int(rng.integers(2, 4))
    rects = []
    values: dict[str, float] = {"walls": float(n_walls)}
    for i in range(n_walls):
        x = 10.0 * (i + 1) / (n_walls + 1) + rng.uniform(-0.4, 0.4)
        width = rng.uniform(0.5, 0.9)
        centre = rng.uniform(1.0, 9.0)
        lo, hi = centre - width / 2, centre + width / 2
        values[f"wall{i}_x"], values[f"wall{i}_gap"], values[f"wall{i}_width"] = x, centre, width
        rects.append(f"rect({x:.6g}, {lo / 2:.6g}, 0.3, {lo:.6g})")
        rects.append(f"rect({x:.6g}, {(hi + 10.0) / 2:.6g}, 0.3, {10.0 - hi:.6g})")
    return values, rects


@register_problem(
    "rg-family",
    "seeded swing-up/steering family: random pendulums, acrobots, cars and double integrators in walled worlds "
    "(development members 0-99, evaluation 1000-1099)",
    [
        Param("class", "choice", "acrobot", "the system class", choices=CLASSES),
        Param("member", "int", 0, "member K (development 0-99, evaluation 1000-1099)", low=0),
        Param(
            "integrator",
            "choice",
            "rk4",
            "integrator of the chains' dynamics",
            choices=("semi_implicit_euler", "rk4"),
        ),
        Param("integration_step", "float", 0.005, "largest integration sub-step of the chains [s]", low=1e-6),
        Param("propagation_step", "float", None, "OMPL propagation step [s] (default: the class's, 0.05 or 0.1)"),
        Param("min_control_steps", "int", 1, "shortest control duration, in propagation steps", low=1),
        Param("max_control_steps", "int", None, "longest control duration, in propagation steps (default 10 or 20)"),
    ],
)
def build(v: dict[str, Any]) -> Problem:
    """The family member from its parameter values (see the registered schema)."""
    member = family_member(v["class"], v["member"])
    p = member.values
    timing = {
        "propagation_step": v["propagation_step"] or (0.05 if member.kind in ("pendulum", "acrobot") else 0.1),
        "min_control_steps": v["min_control_steps"],
        "max_control_steps": v["max_control_steps"] or (20 if member.kind == "car" else 10),
    }
    where = f"rg-family {member.kind} member {member.member}"
    if member.kind == "car":
        car = PROBLEMS["car"].make(
            {
                "obstacles": member.obstacles,
                "start": list(member.start),
                "goal": [9.0, p["goal_y"], 0.0],
                **timing,
            },
            where,
        )
        car.name, car.description = "rg-family", f"{where}: kinematic car through {int(p['walls'])} gapped walls"
        return car
    if member.kind == "double_integrator":
        return _double_integrator(member, timing, v, where)
    values = {
        **timing,
        "dynamics_model": "closed_form",
        "integrator": v["integrator"],
        "integration_step": v["integration_step"],
        "obstacles": [],
        "self_collision": False,
        "collision_checker": "auto",
        "_base_dir": v.get("_base_dir"),
    }
    if member.kind == "pendulum":
        robot = make_pendulum(p["mass"], p["length"], p["damping"], p["torque_limit"], p["velocity_limit"], "point")
        goal = StateGoal(np.array([math.pi, 0.0]), 0.15, np.array([1.0, 0.25]))
    else:
        shape = {k: p[k] for k in ("m1", "m2", "l1", "l2", "lc1", "lc2", "I1", "I2")}
        robot = make_acrobot(p["torque_limit"], p["velocity_limit_1"], p["velocity_limit_2"], p["damping"], **shape)
        goal = StateGoal(np.array([math.pi, 0.0, 0.0, 0.0]), 0.3, np.array([1.0, 1.0, 0.2, 0.2]))
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=0.5)
    return finish_problem(
        "rg-family", robot, chain_dynamics(robot, values), layout, values, np.array(member.start), goal, None, where
    )


def _double_integrator(member: Member, timing: dict[str, Any], v: dict[str, Any], where: str) -> Problem:
    """The double-integrator member: a point mass through the member's walls, from rest to rest."""
    from ompl_taskspace.core.world import parse_obstacles
    from ompl_taskspace.robots.point_mass import DoubleIntegrator, make_point_mass

    p = member.values
    robot = make_point_mass((0.0, 10.0, 0.0, 10.0), 0.1, p["velocity_limit"], p["accel_limit"])
    values = {
        **timing,
        "obstacles": parse_obstacles(member.obstacles),
        "self_collision": False,
        "collision_checker": "auto",
        "_base_dir": v.get("_base_dir"),
    }
    layout = StateLayout(robot.dofs, velocities=True, velocity_weight=0.5)
    goal = StateGoal(np.array([9.0, p["goal_y"], 0.0, 0.0]), 0.3, np.array([1.0, 1.0, 0.2, 0.2]))
    description = f"{where}: point mass through {int(p['walls'])} gapped walls, rest to rest"
    return finish_problem(
        "rg-family",
        robot,
        DoubleIntegrator(p["accel_limit"]),
        layout,
        values,
        np.array(member.start),
        goal,
        None,
        description,
    )
