"""Task spaces: a low-dimensional map ``y = h(x)`` of the planning state, with its Jacobian.

A :class:`TaskSpace` is what TS-RRT samples and searches in, what a task-space controller
tracks, and (through :class:`TaskSpaceProjection`) what OMPL's KPIECE1/EST/Syclop project onto.

Conventions: ``project`` takes the full planning state ``x`` (positions first, then velocities
for dynamic robots); ``jacobian`` returns ``dy/dq``, the derivative with respect to the
*position* coordinates ``q = x[:n_q]`` (shape ``(p, n_q)``), so that ``y' = J(q) q'``.
``bounds`` are the task space's sampling bounds ``(low, high)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob

from ompl_taskspace.core.exceptions import InvalidValueError
from ompl_taskspace.spaces.conversions import Buffer

if TYPE_CHECKING:
    from ompl_taskspace.robots.planar_kinematics import PlanarChain
    from ompl_taskspace.robots.robot import Robot

FloatArray = NDArray[np.float64]


class TaskSpace(ABC):
    """Base class of task spaces.

    Attributes:
        name: Short name used in logs.
        low, high: Sampling bounds of the task space, shape ``(p,)``.
        n_q: Number of position coordinates of the planning state.
    """

    name: str = "task"
    low: FloatArray
    high: FloatArray
    n_q: int

    @property
    def dimension(self) -> int:
        return int(self.low.size)

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        return self.low, self.high

    @abstractmethod
    def project(self, x: FloatArray) -> FloatArray:
        """Task-space value ``y = h(x)``, shape ``(p,)``."""

    def jacobian(self, x: FloatArray) -> FloatArray:
        """``dy/dq`` at ``x``, shape ``(p, n_q)``; by central differences unless overridden."""
        return numerical_jacobian(self.project, np.asarray(x, dtype=float), self.n_q)

    def project_batch(self, X: FloatArray) -> FloatArray:
        """:meth:`project` of every row of ``X`` ``(B, n)``; shape ``(B, p)``."""
        X = np.atleast_2d(X)
        return np.stack([self.project(x) for x in X]) if len(X) else np.zeros((0, self.dimension))

    def _set_bounds(self, low: Sequence[float] | FloatArray, high: Sequence[float] | FloatArray) -> None:
        lo = np.asarray(low, dtype=float).reshape(-1)
        hi = np.asarray(high, dtype=float).reshape(-1)
        if lo.shape != hi.shape or lo.size == 0 or not np.all(np.isfinite(lo)) or not np.all(lo < hi):
            raise InvalidValueError("task-space bounds", (low, high), "finite low < high of the same length")
        self.low, self.high = lo, hi


def numerical_jacobian(
    fn: Callable[[FloatArray], FloatArray], x: FloatArray, n_q: int, eps: float = 1e-6
) -> FloatArray:
    """Central-difference ``d fn / d x[:n_q]``."""
    y0 = np.asarray(fn(x), dtype=float)
    J = np.empty((y0.size, n_q))
    xp = x.copy()
    for i in range(n_q):  # copies: a function may return a view of its argument (x[:2]), which xp then changes
        xp[i] = x[i] + eps
        yp = np.array(fn(xp), dtype=float)
        xp[i] = x[i] - eps
        ym = np.array(fn(xp), dtype=float)
        xp[i] = x[i]
        J[:, i] = (yp - ym) / (2 * eps)
    return J


class PlanarEndEffector(TaskSpace):
    """End-effector position ``(u, w)`` of a planar chain, in closed form (any N).

    Args:
        chain: The chain's closed-form kinematics.
        bounds: Sampling bounds ``(low, high)``; default the reach disc's bounding square.
    """

    name = "end_effector"

    def __init__(
        self,
        chain: PlanarChain,
        bounds: tuple[Sequence[float] | FloatArray, Sequence[float] | FloatArray] | None = None,
    ) -> None:
        self.chain = chain
        self.n_q = chain.n_links
        if bounds is None:
            r = chain.total_length
            b = np.asarray(chain.base, dtype=float)
            bounds = (b - r, b + r)
        self._set_bounds(*bounds)

    def project(self, x: FloatArray) -> FloatArray:
        return self.chain.end_effector(np.asarray(x)[: self.n_q])

    def project_batch(self, X: FloatArray) -> FloatArray:
        return self.chain.end_effector(np.atleast_2d(X)[:, : self.n_q])

    def jacobian(self, x: FloatArray) -> FloatArray:
        return self.chain.jacobian(np.asarray(x)[: self.n_q])


class FramePosition(TaskSpace):
    """Position of a robot frame (any URDF), from Pinocchio, on selected world axes.

    Args:
        robot: The robot.
        frame: Frame (link) name; an unknown name lists the valid frames.
        axes: World axes to keep, e.g. ``(0, 1)`` for x and y (default all three).
        bounds: Sampling bounds; default the frame's reach estimated from the chain length.
    """

    name = "frame_position"

    def __init__(
        self,
        robot: Robot,
        frame: str,
        axes: Sequence[int] = (0, 1, 2),
        bounds: tuple[Sequence[float] | FloatArray, Sequence[float] | FloatArray] | None = None,
    ) -> None:
        import pinocchio as pin

        self._pin = pin
        self.robot = robot
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.axes = np.asarray(axes, dtype=int)
        if self.axes.size == 0 or np.any((self.axes < 0) | (self.axes > 2)):
            raise InvalidValueError("axes", axes, "world axes among 0, 1, 2")
        self.model = robot.model
        self.data = robot.new_data()
        self.n_q = robot.n_dofs
        self.name = f"position of {frame}"
        if bounds is None:
            reach = _reach(robot)
            bounds = (np.full(self.axes.size, -reach), np.full(self.axes.size, reach))
        self._set_bounds(*bounds)
        self._planar_v = _planar_joint_velocity_indices(robot)

    def project(self, x: FloatArray) -> FloatArray:
        pin = self._pin
        q = self.robot.q_from_x(np.asarray(x)[: self.n_q])
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.frame_id].translation[self.axes])

    def jacobian(self, x: FloatArray) -> FloatArray:
        pin = self._pin
        q = self.robot.q_from_x(np.asarray(x)[: self.n_q])
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED)
        Jx = np.array(np.asarray(J).reshape(6, -1)[:3][self.axes])
        # Pinocchio's velocity of a revolute/prismatic/continuous joint is the minimal coordinate's
        # rate. A planar joint's is (v_x, v_y, omega) with (v_x, v_y) in the body frame, so
        # (x', y') = R(theta) (v_x, v_y) and dy/d(x, y) = J_v[:, (v_x, v_y)] R(theta)^T.
        xs = np.asarray(x, dtype=float)
        for iv in self._planar_v:
            c, s = np.cos(xs[iv + 2]), np.sin(xs[iv + 2])
            Jx[:, iv : iv + 2] = Jx[:, iv : iv + 2] @ np.array([[c, s], [-s, c]])
        return Jx


def _planar_joint_velocity_indices(robot: Robot) -> list[int]:
    # Minimal coordinates use Pinocchio's velocity indices (x, y, theta for a planar joint).
    return [int(j.idx_v) for j in list(robot.model.joints)[1:] if j.shortname() == "JointModelPlanar"]


def _reach(robot: Robot) -> float:
    if robot.chain is not None:
        return robot.chain.total_length
    import pinocchio as pin

    model = robot.model
    total = 0.0
    for jp in model.jointPlacements:
        total += float(np.linalg.norm(jp.translation))
    for f in model.frames:
        if f.type == pin.FrameType.FIXED_JOINT:
            total += float(np.linalg.norm(f.placement.translation))
    # the travel of the sliding degrees of freedom (a prismatic joint's stroke, a planar joint's x and y):
    # the joint placements alone leave it out, and a goal the slider brings in reach would be refused
    for dof in robot.dofs:
        if dof.kind == "linear" and math.isfinite(dof.lower) and math.isfinite(dof.upper):
            total += max(abs(dof.lower), abs(dof.upper))
    return max(total, 1e-3)


class FunctionTaskSpace(TaskSpace):
    """A task space given as plain functions (for setups built by hand).

    Args:
        project: ``x -> y``.
        low, high: Sampling bounds.
        n_q: Number of position coordinates of the state.
        jacobian: ``x -> dy/dq`` (``(p, n_q)``); central differences when omitted.
        name: Name used in logs.
    """

    def __init__(
        self,
        project: Callable[[FloatArray], FloatArray],
        low: Sequence[float],
        high: Sequence[float],
        n_q: int,
        jacobian: Callable[[FloatArray], FloatArray] | None = None,
        name: str = "function",
    ) -> None:
        self._project = project
        self._jacobian = jacobian
        self.n_q = int(n_q)
        self.name = name
        self._set_bounds(low, high)

    def project(self, x: FloatArray) -> FloatArray:
        # a copy: the user's function may return a view of x (x[:2]), which the caller may change later
        return np.array(self._project(np.asarray(x, dtype=float)), dtype=float).reshape(-1)

    def jacobian(self, x: FloatArray) -> FloatArray:
        if self._jacobian is None:
            return super().jacobian(x)
        return np.asarray(self._jacobian(np.asarray(x, dtype=float)), dtype=float).reshape(self.dimension, self.n_q)


class TaskSpaceProjection(ob.ProjectionEvaluator):
    """A :class:`TaskSpace` as an OMPL ``ProjectionEvaluator`` (for KPIECE1, EST, Syclop).

    Cell sizes are 1/``cells`` of the task-space bounds per axis (OMPL's own default for
    real-vector projections is 1/20), set at construction. They must be set as *user*
    cell sizes: OMPL re-registers its own default projection (e.g. a random linear one for a
    real-vector space) whenever the state space is set up again (``SimpleSetup.setup()``), and
    keeps a previously registered projection only if it is "user configured".

    Args:
        space: The OMPL state space the projection is for.
        task_space: The task space.
        cells: Number of grid cells per axis used for the default cell sizes.
    """

    def __init__(self, space: Any, task_space: TaskSpace, cells: int = 20) -> None:
        super().__init__(space)
        self.task_space = task_space
        self._buffer = Buffer(space)
        self._cells = int(cells)
        if self._cells < 1:
            raise InvalidValueError("cells", cells, "a positive number of grid cells per axis")
        # The bindings expose only setCellSizes(dim, size), which needs OMPL's cell-size vector
        # to exist; inferCellSizes() creates it, then every axis is set explicitly.
        self.inferCellSizes()
        low, high = task_space.bounds
        for k in range(task_space.dimension):
            self.setCellSizes(k, float(high[k] - low[k]) / self._cells)

    def getDimension(self) -> int:  # noqa: N802 (OMPL's name)
        return self.task_space.dimension

    def project(self, state: Any, projection: Any) -> None:
        projection[:] = self.task_space.project(self._buffer.read(state))

    def defaultCellSizes(self) -> None:  # noqa: N802 (OMPL's name)
        pass

    def setup(self) -> None:
        super().setup()
