"""The bound primitive's parameters: its control vector, the box it is drawn from, and its tuning.

Following Shkolnik et al. (IJRR 2011, sec. 4) the bounding planner does not search over torque
signals but over the three parameters of a motion primitive, one *bound*
(:mod:`ompl_taskspace.locomotion.bounding.primitives`):

    u = (push speed [m/s], launch angle [rad], touchdown angle [rad])

* ``u[0]``: the body speed a double-stance launch drives to (from a single stance, the stance
  leg's extension speed);
* ``u[1]``: the direction of that launch velocity from the vertical, forward positive;
* ``u[2]``: the front leg's touchdown angle: the world angle of its hip-to-foot vector from the
  downward vertical, positive with the foot ahead (+x) of the hip (the hind leg's is the fixed
  :attr:`BoundOptions.back_angle`).

Every control is clipped to the box ``[control_low, control_high]`` of :class:`BoundOptions`
(``push_speed``, ``launch``, ``angle``) before it is simulated; the rest of the options tune the
phase controllers and the simulation of one bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

FloatArray = NDArray[np.float64]

#: names of the three primitive parameters, in the order of the control vector
CONTROL_NAMES = ("push_speed", "launch_angle", "touchdown_angle")


@dataclass(frozen=True)
class BoundOptions:
    """Parameters of the bound primitive and its simulation.

    Attributes:
        integration_step: Integration step [s] (the contact dynamics' step).
        control_every: The task-space controller and the phases' commands run every this many
            integration steps, and the torques they give are held in between (a zero-order hold):
            the control period is ``control_every * integration_step`` [s], as a legged robot's
            controller runs at its own fixed rate while the physics goes on. A contact event (a
            touchdown, a liftoff) has the controller run again at the next step whatever the count
            (torques computed for one contact mode are not held into another). 1 (the default):
            every step. Held over 8 or 12 ms the torques change the bounds' outcomes (more slips at
            touchdown, longer bounds ending with more pitch rate; docs/experiments.md E5, round 6).
        max_duration: Longest primitive [s]; a bound not over by then is invalid.
        collision_every: Terrain collision check every this many integration steps.
        r_lift: Stance-leg length at which the push ends [m] ...
        min_stroke: ... or this much longer than at the start of the push, if that is more [m].
        catch_speed: A leg that has landed first yields (shortens) at this speed [m/s] until the
            other lands: the body ends lower, with stroke for the next push (chaining bounds: reached
            with the leg's length decelerating at most ``g / 2``, so that the catch never pulls its foot off).
        r_retract: Length of a tucked leg [m].
        r_touchdown: Length of the swing leg when it reaches for the ground [m].
        tuck_angle: World angle of a tucked leg after its push [rad].
        back_angle: Touchdown angle of the hind leg [rad] (the front leg's is ``u[2]``).
        pitch_omega: Natural frequency of the stance pitch control [rad/s] (critically damped).
        friction_margin: The stance controller keeps its forces inside this fraction of the friction cone.
        joint_omega: Natural frequency of the joint-space and foot tracking [rad/s] (critically damped).
        joint_speed: Largest commanded joint rate of the tracking [rad/s].
        max_push: Longest push phase [s].
        launch_gain: Gain of the launch velocity tracking [1/s].
        launch_accel: Largest upward body acceleration of a launch [m/s^2].
        clearance: Height of a tucked foot above the terrain under and ahead of it, when the hip
            allows [m]; ``look_ahead``: how far ahead of the foot the terrain is looked at [m].
        r_min, r_max: Shortest and longest leg (hip to foot) a swing-foot target may ask for [m].
        reach_down: A landing foot of a hop-and-settle bound (``settle``) reaches for this far below
            the terrain surface [m].
        settle: How a bound ends once both feet are down. False (the default): the body's fall is
            absorbed, its velocity driven to the launch's forward speed ``u[0] sin u[1]`` and no
            vertical speed, and the bound ends with the body moving on: the next bound launches
            from the state this one left, so bounds chain without stopping. True: the body is
            brought to rest, every bound ends in a quasi-static double stance (the hop-and-settle
            primitive, kept as an option and an ablation).
        catch_pitch_weight: Chaining bounds (``settle`` false): in a single-stance catch the hip
            torque ``s`` minimises ``(x''(s) - x''_d)^2 + w^2 (pitch''(s) - pitch''_d)^2`` with
            ``x''_d = launch_gain (u[0] sin u[1] - x')`` (keep the launch's forward speed) and
            ``pitch''_d`` the pitch control's; ``w`` is this weight [m] (a pitch acceleration
            counts as the acceleration of a point this far from the pitch axis). Large: the
            catch holds the pitch level (and brakes the body); 0: forward speed only.
        touchdown_speed: Chaining bounds: a landing foot follows a straight line in the world into
            its touchdown point and meets the ground with the velocity ``v_td`` whose impact impulse
            is normal to the ground (inside every friction cone): ``v_td = -lambda G n``, ``G`` the
            foot's inverse inertia of the impact map, ``n`` the ground normal; ``lambda`` makes its
            speed into the ground ``-v_td . n`` this [m/s].
        stance_time, placement_gain: Chaining bounds: the front foot lands at the Raibert foothold
            ``x_hip + x' stance_time / 2 + placement_gain (x' - x'_d) + r_touchdown sin(u[2])`` of the
            hip at touchdown, ``x'_d = u[0] sin u[1]`` the bound's forward speed [s, s]: the stance
            leg sweeps about the vertical instead of braking (``u[2]`` shifts the foothold).
        ground_pitch: Chaining bounds: the body's pitch target is the ground's (``-atan`` of its median
            slope under and ahead of the body, :attr:`~ompl_taskspace.locomotion.bounding.bound_phases.BoundPhases.pitch`),
            so that on a ramp both hips stand as high above the ground as on level ground; False: level
            (0), as hop-and-settle bounds always are. On level ground, steps, gaps and boards the same.
        settle_speed, min_settle, max_settle: After both feet are down the bound ends once the
            body's vertical speed is below ``settle_speed`` [m/s] (with ``settle`` also its forward
            speed below twice that), at least ``min_settle``, at most ``max_settle`` [s] after the
            second touchdown. ``settle_gain``: the velocity gain then [1/s].
        end_clearance: A primitive that ends with a foot in the air (from a user's single-stance
            start) needs it this high above the terrain [m] (the next primitive swings it).
        lift_height, lift_time, lift_omega: A released stance foot first rises straight up, to this
            height above its anchor [m] (or for this long [s]), tracked at this natural frequency
            [rad/s], before it tucks.
        push_gain, push_accel: The push ``r'' = sat(push_gain (u[0] - r'), push_accel)`` [1/s, m/s^2]:
            a bounded leg acceleration keeps the push's pitching moment within what the stance
            hip can balance (the hips are 0.1 m from the COM).
        robust_landing: Robust plans (docs/experiments.md E5, round 8): a primitive is valid only if every
            touchdown's foot velocity lies at least this far [m/s] inside the set of velocities whose impact
            impulse is inside the friction cone
            (:func:`~ompl_taskspace.locomotion.bounding.bound_simulation.landing_margin`): an executed robot lands with another velocity than the plan's (other inertias, its feedback), and a
            planned landing at the cone's edge, or a gentle one near the set's apex, leaves it no room.
            0 (the default): no margin (the impulse's own friction check only).
        robust_clearance: Robust plans: a free foot must stay this much clear of every riser's top corner [m]
            (the foot sphere's distance to the corner, checked every integration step; the corners are those of
            :meth:`~ompl_taskspace.locomotion.bounding.terrain.Terrain.risers`, a step's or a gap's edge): a swing
            that passes a riser by a few millimetres, or a foothold at the very edge of a tread, stumbles when
            the executed foot is a little lower or later. 0 (the default): no margin (contact itself is checked).
        push_speed: ``(low, high)`` of ``u[0]``, the launch's body speed (a single stance leg's
            extension speed) [m/s].
        launch: ``(low, high)`` of ``u[1]``, the launch direction from the vertical [rad].
        angle: ``(low, high)`` of ``u[2]`` [rad].
    """

    integration_step: float = 0.004
    control_every: int = 1
    max_duration: float = 0.6
    collision_every: int = 3
    r_lift: float = 0.15
    min_stroke: float = 0.03
    catch_speed: float = 0.3
    r_retract: float = 0.08
    r_touchdown: float = 0.13
    tuck_angle: float = 0.0
    back_angle: float = 0.0
    pitch_omega: float = 10.0
    friction_margin: float = 0.9
    joint_omega: float = 25.0
    joint_speed: float = 20.0
    max_push: float = 0.3
    launch_gain: float = 25.0
    launch_accel: float = 25.0
    clearance: float = 0.045
    look_ahead: float = 0.1
    r_min: float = 0.06
    r_max: float = 0.165
    lift_height: float = 0.03
    end_clearance: float = 0.002
    settle: bool = False
    catch_pitch_weight: float = 0.25
    touchdown_speed: float = 0.3
    stance_time: float = 0.08
    placement_gain: float = 0.03
    ground_pitch: bool = True
    settle_speed: float = 0.08
    min_settle: float = 0.01
    max_settle: float = 0.15
    settle_gain: float = 25.0
    reach_down: float = 0.03
    lift_time: float = 0.08
    lift_omega: float = 60.0
    push_gain: float = 40.0
    push_accel: float = 12.0
    robust_landing: float = 0.0
    robust_clearance: float = 0.0
    push_speed: tuple[float, float] = (0.3, 1.2)
    launch: tuple[float, float] = (0.2, 0.8)
    angle: tuple[float, float] = (-0.15, 0.3)

    def __post_init__(self) -> None:
        for key in ("integration_step", "max_duration", "r_lift", "r_retract", "r_touchdown", "max_push"):
            if not getattr(self, key) > 0:
                raise InvalidValueError(key, getattr(self, key), "a positive number")
        if not self.touchdown_speed > 0:
            raise InvalidValueError("touchdown_speed", self.touchdown_speed, "a positive speed")
        for key in ("stance_time", "placement_gain"):
            if not getattr(self, key) >= 0:
                raise InvalidValueError(key, getattr(self, key), "a number >= 0")
        if not (self.robust_landing >= 0 and math.isfinite(self.robust_landing)):
            raise InvalidValueError("robust_landing", self.robust_landing, "a velocity margin >= 0 [m/s]")
        if not (self.robust_clearance >= 0 and math.isfinite(self.robust_clearance)):
            raise InvalidValueError("robust_clearance", self.robust_clearance, "a clearance >= 0 [m]")
        if not self.catch_pitch_weight >= 0:
            raise InvalidValueError("catch_pitch_weight", self.catch_pitch_weight, "a number >= 0")
        for key in ("settle", "ground_pitch"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidValueError(key, getattr(self, key), "true or false")
        if isinstance(self.control_every, bool) or not isinstance(self.control_every, int) or self.control_every < 1:
            raise InvalidValueError("control_every", self.control_every, "a positive whole number of integration steps")
        if self.collision_every < 1:
            raise InvalidValueError("collision_every", self.collision_every, "a positive number of steps")
        for key in ("push_speed", "launch", "angle"):
            lo, hi = getattr(self, key)
            if not lo < hi:
                raise InvalidValueError(key, (lo, hi), "low < high")

    @property
    def control_low(self) -> FloatArray:
        """Lower corner of the control box: ``(push_speed[0], launch[0], angle[0])``."""
        return np.array([self.push_speed[0], self.launch[0], self.angle[0]])

    @property
    def control_high(self) -> FloatArray:
        """Upper corner of the control box: ``(push_speed[1], launch[1], angle[1])``."""
        return np.array([self.push_speed[1], self.launch[1], self.angle[1]])
