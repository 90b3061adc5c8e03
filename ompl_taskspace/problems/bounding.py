"""The bounding problems (docs/experiments.md E5; thesis ch. 6): the planar LittleDog across a terrain.

``bounding``: the planar five-link LittleDog (:mod:`ompl_taskspace.robots.bounding_dog`) stands at
rest on flat ground at ``x = 0`` (both feet on the ground under the hips, legs 0.13 m hip to
foot) and must bring its body past ``goal_x`` (the body's ``x`` in ``[goal_x, goal_x + 1]``),
crossing a terrain of the suite (:func:`~ompl_taskspace.locomotion.bounding.terrain.make_terrain`: ``flat``,
``steps`` up to 40 % of the leg length, ``gaps``, a ``slope``, random ``rough`` boards) that
begins at ``course_start``. The default goal, 1.2 m, is five body lengths (0.23 m) ahead.

Dynamics: the hybrid contact dynamics with bound motion primitives
(:class:`~ompl_taskspace.locomotion.bounding.primitives.BoundingDynamics`): one OMPL control = one primitive
= one propagation step of "1" (``propagation_step = 1``, one step per control). The state is the
14-D ``(q, v)``; the contact mode is read from the state (touchdown states). By default bounds
chain: each ends in double stance with the body moving on, the state the next one launches from;
``settle = true`` brings the body to rest at the end of every bound (the hop-and-settle primitive,
an ablation). The problem's task
space is the body's ``(x, z, pitch)`` (:class:`~ompl_taskspace.spaces.bounding_task_space.BodyTaskSpace`),
what ``bounding_rrt`` samples in; the goal is a region of the body's ``x``.

Chosen values (no source gives them): friction coefficient 1.0 (LittleDog's rubber-coated feet on
its wooden terrain boards; the stance controllers keep 90 % of the cone as margin); the state's
velocity bounds (3 m/s, 15 rad/s, 40 rad/s), which close the planning space but do not bind; the
standing leg length 0.13 m (the 3D model's nominal stance height).

``extras["bounding"]`` holds what the planner and the replay need: the terrain, the goal point in
the task space, a goal state (the start, moved to the goal), the start state, the body's speed of a
state (:func:`body_speed`, for the planner's plan counters), and the task spaces
``bounding_rrt`` can sample in (its ``task_space`` parameter) with their goal points: ``body``
(the problem's task space) and ``body_feet``
(:class:`~ompl_taskspace.spaces.bounding_task_space.BodyFeetTaskSpace`: the body and each foot's
``x`` from it, within its hip's ``x`` plus or minus the leg's reach). Its ``replay_scene`` is
``"bounding"`` (``ompl-taskspace plan bounding --rrd FILE`` draws the terrain and the contact
phases); its ``motion_duration``, :func:`~ompl_taskspace.locomotion.bounding.plan_record.motion_duration`,
gives a plan's length in seconds (``plan``'s ``path_duration``: the primitives' simulated times,
not one second per propagation step).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ompl_taskspace.core.params import Param
from ompl_taskspace.core.problem import Problem, TaskGoal, register_problem
from ompl_taskspace.core.world import World
from ompl_taskspace.locomotion.bounding.bound_options import BoundOptions
from ompl_taskspace.locomotion.bounding.plan_record import motion_duration
from ompl_taskspace.locomotion.bounding.primitives import BoundingDynamics
from ompl_taskspace.locomotion.bounding.terrain import TERRAINS, make_terrain
from ompl_taskspace.locomotion.bounding.terrain_collision import TerrainChecker, foot_sphere_filter
from ompl_taskspace.robots.bounding_dog import FOOT_RADIUS, LEGS, leg_geometry, make_bounding_dog
from ompl_taskspace.spaces.bounding_task_space import BodyFeetTaskSpace, BodyTaskSpace, BodyXTaskSpace
from ompl_taskspace.spaces.state_space import StateLayout

#: standing leg length (hip to foot centre) of the start state [m]
STANCE_LEG = 0.13
#: half-length of the goal interval of the body's x [m]
GOAL_HALF_LENGTH = 0.5


def body_speed(x: np.ndarray) -> float:
    """The body's speed ``|(x', z')|`` of a state [m/s] (the state is ``(q, v)``, ``q`` and ``v`` 7 values each)."""
    return float(np.hypot(x[7], x[8]))


def standing_state(robot: Any, dynamics: BoundingDynamics, x: float = 0.0, ground: float = 0.0) -> np.ndarray:
    """The robot at rest on both feet, legs vertical and ``STANCE_LEG`` long, body level at ``x``."""
    q = np.zeros(robot.n_dofs)
    q[0] = x
    q[1] = ground + FOOT_RADIUS + STANCE_LEG
    for leg, (i, j) in zip(LEGS, ((3, 4), (5, 6)), strict=True):
        q[i], q[j] = dynamics.ik[leg].solve(0.0, STANCE_LEG)
    return np.concatenate([q, np.zeros(robot.n_dofs)])


@register_problem(
    "bounding",
    "planar LittleDog bounding across a terrain (flat, steps, gaps, slope, rough): stand at x = 0 -> body past goal_x",
    [
        Param("terrain", "choice", "flat", "terrain of the suite", choices=TERRAINS),
        Param("terrain_seed", "int", 0, "seed of the random rough boards", low=0),
        Param("course_start", "float", 0.3, "x where the terrain's obstacles begin [m]", low=0.2),
        Param("course_length", "float", 0.8, "length of the obstacle course [m]", low=0.1),
        Param("goal_x", "float", 1.2, "the body's x must pass this [m]", low=0.05),
        Param("friction", "float", 1.0, "friction coefficient of the feet on the terrain", low=1e-3),
        Param("torque_limit", "float", 6.0, "torque bound of each leg joint [N m]", low=1e-3),
        Param("integration_step", "float", 0.004, "integration step of the primitives [s]", low=1e-5),
        Param("max_duration", "float", 0.6, "longest primitive [s]", low=0.01),
        Param(
            "control_every",
            "int",
            BoundOptions.control_every,
            "integration steps per control step of the primitives (the torques held in between)",
            low=1,
        ),
        Param(
            "settle",
            "bool",
            False,
            "end each bound at rest (the hop-and-settle primitive); default: bounds chain, the body moving on",
        ),
        Param(
            "robust_landing",
            "float",
            BoundOptions.robust_landing,
            "robust plans: every touchdown's foot velocity this far inside the friction-admissible set [m/s] (0: none)",
            low=0.0,
        ),
        Param(
            "robust_clearance",
            "float",
            BoundOptions.robust_clearance,
            "robust plans: free feet this far clear of every riser's top corner [m] (0: no margin)",
            low=0.0,
        ),
        Param("body_speed", "float", 3.0, "bound on the body's x and z speeds in the state space [m/s]", low=1e-3),
        Param("pitch_rate", "float", 15.0, "bound on the pitch rate [rad/s]", low=1e-3),
        Param("joint_speed", "float", 40.0, "bound on the leg joint rates [rad/s]", low=1e-3),
        Param("velocity_weight", "float", 0.1, "weight of the velocities in OMPL's state distance", low=1e-9),
        Param("start", "floats", None, "start state (14 values; default standing at rest at x = 0)", length=14),
    ],
)
def _bounding(v: dict[str, Any]) -> Problem:
    robot = make_bounding_dog(v["torque_limit"], v["joint_speed"])
    # the terrain's last vertex is 0.5 m past the course (2.5 m unless the course ends later); it goes on flat
    terrain = make_terrain(
        v["terrain"], robot.metadata["leg_length"], v["course_start"], v["course_length"], v["terrain_seed"]
    )
    checker = TerrainChecker(robot, terrain, foot_sphere_filter(FOOT_RADIUS))
    goal_x = float(v["goal_x"])
    top = float(np.max(terrain.vertices[:, 1]))
    low_ground = float(np.min(terrain.vertices[:, 1]))
    vmax = [v["body_speed"], v["body_speed"], v["pitch_rate"], *([v["joint_speed"]] * 4)]
    layout = StateLayout(
        robot.dofs,
        velocities=True,
        velocity_limit=vmax,
        velocity_weight=v["velocity_weight"],
        position_bounds={"x": (-0.5, goal_x + 2 * GOAL_HALF_LENGTH + 0.5), "z": (low_ground - 0.1, top + 0.6)},
    )
    options = BoundOptions(
        integration_step=v["integration_step"],
        max_duration=v["max_duration"],
        settle=bool(v["settle"]),
        control_every=int(v["control_every"]),
        robust_landing=float(v["robust_landing"]),
        robust_clearance=float(v["robust_clearance"]),
    )
    dynamics = BoundingDynamics(
        robot, terrain, checker, options, v["friction"], state_low=layout.low, state_high=layout.high
    )
    start = standing_state(robot, dynamics) if v.get("start") is None else np.asarray(v["start"], dtype=float)
    nominal_z = start[1] - terrain.height(0.0)
    task_space = BodyTaskSpace([-0.2, low_ground + 0.11, -0.4], [goal_x + 0.1, top + 0.19, 0.4])
    goal_task = np.array([goal_x + 0.05, terrain.height(goal_x) + nominal_z, 0.0])
    # the body and its feet: each foot's x from the body within its hip's x plus or minus the leg's
    # reach; the goal's feet stand as the start's do
    reach = {leg: dynamics.ik[leg].L1 + dynamics.ik[leg].L2 for leg in LEGS}
    hips = {leg: leg_geometry(leg).hip_x for leg in LEGS}
    feet_space = BodyFeetTaskSpace(
        [*task_space.low, *(hips[leg] - reach[leg] for leg in LEGS)],
        [*task_space.high, *(hips[leg] + reach[leg] for leg in LEGS)],
    )
    goal_feet = np.concatenate([goal_task, feet_space.project(start)[3:]])
    goal_state = start.copy()
    goal_state[0], goal_state[1] = goal_task[0], goal_task[1]
    goal = TaskGoal(BodyXTaskSpace([-0.5], [goal_x + 1.0]), np.array([goal_x + GOAL_HALF_LENGTH]), GOAL_HALF_LENGTH)
    return Problem(
        name="bounding",
        robot=robot,
        dynamics=dynamics,
        layout=layout,
        world=World([], plane="xz"),
        checker=checker,
        start=start,
        goal=goal,
        task_space=task_space,
        propagation_step=1.0,
        min_control_steps=1,
        max_control_steps=1,
        description=f"planar LittleDog bounding over '{v['terrain']}' terrain to x = {goal_x:g} m",
        extras={
            "bounding": {
                "terrain": terrain,
                "goal_x": goal_x,
                "goal_task": goal_task,
                # the task spaces bounding_rrt can sample in (its task_space parameter), with their goal points
                "task_spaces": {"body": (task_space, goal_task), "body_feet": (feet_space, goal_feet)},
                "goal_state": goal_state,
                "start": start.copy(),
                "body_speed": body_speed,  # the planner's plan counters (slow nodes)
            }
        },
        replay_scene="bounding",  # terrain, contact phases, ground forces
        motion_duration=motion_duration,  # one propagation step is one primitive, not one second
    )
