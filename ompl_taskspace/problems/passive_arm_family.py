"""``passive-arm-family``: seeded passive-base arms around the uniform chain, development and evaluation members.

The E3 swing-up (task-space PFL, thesis ch. 4) was tuned on the uniform ``passive-arm``; this
family asks whether its settings hold on arms they were not chosen on. Member ``K`` of the
``N``-link family is drawn from its own random stream ``numpy.random.default_rng((FAMILY_SEED,
N, K))``, so it is the same on every machine and no member depends on another:

* link ``k`` is a uniform rod (COM at mid-link, ``I = m l^2 / 12``) of mass
  ``m_k = (total_mass / N) U(0.7, 1.3)`` and length ``l_k = (total_length / N) U(0.7, 1.3)``:
  each link within 30 % of the uniform chain's;
* the torque bound of the actuated joints (one for all, as the uniform arm's) is
  ``r tau_hold`` with ``r = rho_N U(0.8, 1.2)`` and ``tau_hold = g sum_{k >= 2} m_k d_k`` the
  torque that holds the links beyond joint 2 straight out horizontally
  (:func:`~ompl_taskspace.robots.passive_arm.holding_torques`), where ``rho_N`` is 1 or, if larger,
  the ratio of the uniform E3 arm of N links (:data:`E3_TORQUE` = 3 N m per kg m of the arm's mass
  times its length, against its own ``tau_hold``): :func:`torque_floor`. **Feasibility bound**:
  ``r >= 0.8`` keeps every member above the smallest holding-torque ratio at which the uniform E3
  arm is swung up (``3 N m / 4.43 N m = 0.68`` at N = 20, ``benchmarks/pfl_swingup_n20.cfg``; 0.76
  at N = 10, 0.96 at N = 5: ``rho_N = 1`` there). A static hold is not the swing-up's need at small
  N: with N = 2 no link is held, the elbow alone pumps the swing through the COM-angle PFL, and the
  uniform 2-link E3 arm runs at 2.45 times its holding torque. At ``r`` in 0.8-1.2 (before
  ``rho_N``) development member 0 of N = 2 never left the start (best goal distance 2.94 of the
  start's 3.14 in 30000 planner calls, seed 5, ``pfl_swingup_n2.cfg``'s settings); at 2.5 times
  it the same run solved (16168 tree states). ``rho_2 = 2.45`` (N = 3: 1.38, N = 4: 1.09) draws
  the small arms around the torque authority of the uniform arm their settings were chosen on, as
  the masses and lengths are drawn around its links (with it, development members 0-4 of N = 2
  solved 13 of 20 runs and the uniform arm 3 of 4: seeds 11-14, 60000 planner calls,
  ``benchmarks/pfl_family_n2_seeds.py``). The test suite checks the ratio of every member of
  both sets at N = 2, 5, 10 and 20 against Pinocchio's gravity torques;
* ``torque_scale`` (default 1) multiplies the drawn bound (probes of torque authority);
* everything else is the ``passive-arm`` problem's (parameters of the same names: velocity
  bound, damping, goal, task space, integration with its stable default step, timing).

**The two sets.** :data:`DEVELOPMENT` (members 0-99) is where settings are chosen;
:data:`EVALUATION` (members 1000-1099) is where reported figures are measured, and no setting is
chosen there. Other members are refused, naming the two ranges.

In a ``.cfg`` file: ``name = passive-arm-family`` with ``member = 1004`` and ``n_links = 10``;
from Python: ``make_problem("passive-arm-family", {"member": 1004, "n_links": 10})``, or
:func:`family_arm` for the drawn parameters alone. A planned motion replays like the passive
arm's (the generic replay draws the chain's own links).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import PROBLEMS, Problem, register_problem
from ompl_taskspace.problems.passive_arm import build_passive_chain
from ompl_taskspace.robots.passive_arm import holding_torques, make_passive_chain

#: the family's fixed entropy: member K of the N-link family is drawn from default_rng((FAMILY_SEED, N, K))
FAMILY_SEED = 34_2008
#: the development members: settings are chosen here
DEVELOPMENT = range(0, 100)
#: the evaluation members: reported figures are measured here (disjoint from DEVELOPMENT)
EVALUATION = range(1000, 1100)
#: each link's mass and length: the uniform chain's times U(1 - SPREAD, 1 + SPREAD)
SPREAD = 0.3
#: the torque bound's range, as a multiple of the torque holding the links beyond joint 2 horizontal
#: (times :func:`torque_floor` where that is above 1)
TORQUE_RATIO = (0.8, 1.2)
#: the uniform E3 arms' torque bound per kg m of the arm's mass times its length [N m / (kg m)]
#: (``benchmarks/pfl_swingup_n<2|5|10|20>.cfg``: 3 N m on the 1 kg, 1 m arm)
E3_TORQUE = 3.0


@dataclass(frozen=True)
class FamilyArm:
    """The drawn parameters of one member.

    Attributes:
        member: The member number ``K``.
        masses: Link masses [kg], base link first.
        lengths: Link lengths [m].
        effort_limit: Torque bound of the actuated joints [N m].
        torque_ratio: ``effort_limit`` over the holding torque of joint 2 (in :data:`TORQUE_RATIO`
            times :func:`torque_floor`).
    """

    member: int
    masses: tuple[float, ...]
    lengths: tuple[float, ...]
    effort_limit: float
    torque_ratio: float


def member_set(member: int) -> str:
    """``"development"`` or ``"evaluation"``: the set ``member`` belongs to.

    Raises:
        InvalidValueError: ``member`` is in neither set (the message names both ranges).
    """
    if isinstance(member, (int, np.integer)) and not isinstance(member, bool):
        if member in DEVELOPMENT:
            return "development"
        if member in EVALUATION:
            return "evaluation"
    raise InvalidValueError(
        "member",
        member,
        f"a development member {DEVELOPMENT.start}-{DEVELOPMENT.stop - 1} or an evaluation member "
        f"{EVALUATION.start}-{EVALUATION.stop - 1}",
    )


def family_arm(n_links: int, member: int, total_length: float = 1.0, total_mass: float = 1.0) -> FamilyArm:
    """The parameters of member ``member`` of the ``n_links``-link family (see the module docstring).

    Raises:
        InvalidValueError: ``member`` is in neither set, or fewer than two links.
    """
    member_set(member)
    if not (isinstance(n_links, int) and n_links >= 2):
        raise InvalidValueError("n_links", n_links, "an integer >= 2 (one passive, one actuated)")
    rng = np.random.default_rng((FAMILY_SEED, n_links, int(member)))
    masses = total_mass / n_links * rng.uniform(1 - SPREAD, 1 + SPREAD, n_links)
    lengths = total_length / n_links * rng.uniform(1 - SPREAD, 1 + SPREAD, n_links)
    ratio = float(rng.uniform(*TORQUE_RATIO)) * torque_floor(n_links, total_length, total_mass)
    robot = make_passive_chain("probe", masses, lengths, 1.0)
    hold = float(holding_torques(robot.metadata["links"])[1])
    return FamilyArm(int(member), tuple(masses.tolist()), tuple(lengths.tolist()), ratio * hold, ratio)


def torque_floor(n_links: int, total_length: float = 1.0, total_mass: float = 1.0) -> float:
    """``rho_N``: 1, or the uniform E3 arm's torque over its holding torque of joint 2 where that is larger.

    The uniform ``n_links``-link arm of the same mass and length with the E3 torque bound
    ``E3_TORQUE total_mass total_length`` (the holding torque scales with mass times length):
    2.45 at N = 2, 1.38 at N = 3, 1.09 at N = 4, below 1 from N = 5 on (module docstring).
    """
    n = int(n_links)
    uniform = make_passive_chain("uniform", [total_mass / n] * n, [total_length / n] * n, 1.0)
    hold = float(holding_torques(uniform.metadata["links"])[1])
    return max(1.0, E3_TORQUE * total_mass * total_length / hold)


#: passive-arm parameters the family draws itself
_DRAWN = frozenset({"effort_limit"})


def _params() -> list[Param]:
    base = [p for p in PROBLEMS["passive-arm"].params if p.name not in _DRAWN]
    member = Param(
        "member",
        "int",
        0,
        f"member K (development {DEVELOPMENT.start}-{DEVELOPMENT.stop - 1}, evaluation "
        f"{EVALUATION.start}-{EVALUATION.stop - 1})",
        low=0,
    )
    scale = Param(
        "torque_scale",
        "float",
        1.0,
        "factor on the drawn torque bound (1: 0.8-1.2 of the holding torque of joint 2, times the uniform E3 "
        "arm's ratio where above 1)",
        low=1e-3,
        high=1e3,
    )
    return [member, scale, *base]


@register_problem(
    "passive-arm-family",
    "seeded passive-base arms: link masses and lengths within 30 % of the uniform chain's, drawn torque bound "
    "(development members 0-99, evaluation 1000-1099)",
    _params(),
)
def build(v: dict[str, Any]) -> Problem:
    """Member ``v["member"]`` of the ``v["n_links"]``-link family (see the registered schema)."""
    n, k = v["n_links"], v["member"]
    arm = family_arm(n, k, v["total_length"], v["total_mass"])
    effort = arm.effort_limit * v["torque_scale"]
    robot = make_passive_chain(
        f"passive_arm_family_{n}_{k}", arm.masses, arm.lengths, effort, v["velocity_limit"], v["damping"]
    )
    where = f"passive-arm-family member {k} ({member_set(k)} set)"
    return build_passive_chain(
        "passive-arm-family",
        robot,
        v,
        f"{where}: {n}-link passive-base arm swing-up, torque bound {effort:.3g} N m",
        family_member=k,
    )
