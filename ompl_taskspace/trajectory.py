"""A planned motion as numpy arrays, extracted from an ``oc.PathControl`` and checked by replay.

A path of ``K`` segments has ``K + 1`` states: segment ``k`` applies ``controls[k]`` for
``durations[k]`` seconds from ``states[k]`` and ends in ``states[k + 1]``. OMPL integrates each
segment as ``durations[k] / propagation_step`` propagator calls of one step each, and
:meth:`Trajectory.repropagate` does exactly the same with the problem's dynamics, so a path that
came out of a planner re-propagates to its stored states to floating-point precision.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.spaces.conversions import Buffer

if TYPE_CHECKING:
    from ompl_taskspace.core.dynamics import Dynamics
    from ompl_taskspace.setup import TaskspaceSetup
    from ompl_taskspace.spaces.task_space import TaskSpace

FloatArray = NDArray[np.float64]


@dataclass
class Trajectory:
    """Times, states, controls and task-space values of a planned motion.

    Attributes:
        states: ``(K + 1, n)`` states at the segment boundaries.
        controls: ``(K, m)`` control of each segment.
        durations: ``(K,)`` duration of each segment [s].
        step: Propagation step size the path was made with [s].
        task: ``(K + 1, p)`` task-space values of the states (when a task space is given).
        names: State coordinate names.
    """

    states: FloatArray
    controls: FloatArray
    durations: FloatArray
    step: float
    task: FloatArray | None = None
    names: list[str] = field(default_factory=list)

    @property
    def times(self) -> FloatArray:
        """``(K + 1,)`` time of every state [s] (empty for a path without states)."""
        if len(self.states) == 0:
            return np.zeros(0)
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    def __len__(self) -> int:
        return int(self.controls.shape[0])

    @classmethod
    def from_path(cls, path: Any, setup: TaskspaceSetup | Any, task_space: TaskSpace | None = None) -> Trajectory:
        """Extract the arrays of an ``oc.PathControl`` made on ``setup``.

        ``setup`` is the package's :class:`TaskspaceSetup` (its layout names the coordinates, its problem's task
        space projects the states) or any ``oc.SimpleSetup`` (the coordinates unnamed; ``task_space`` if given).
        """
        layout = getattr(setup, "layout", None)
        si = setup.getSpaceInformation()
        sbuf = layout.buffer() if layout is not None else Buffer(si.getStateSpace())
        ubuf = Buffer(getattr(setup, "cspace", None) or si.getControlSpace())
        n_states = path.getStateCount()
        states = np.array([sbuf.read(path.getState(i)).copy() for i in range(n_states)]).reshape(n_states, sbuf.size)
        n_ctrl = path.getControlCount()
        controls = np.array([ubuf.read(path.getControl(i)).copy() for i in range(n_ctrl)]).reshape(n_ctrl, ubuf.size)
        durations = np.array([path.getControlDuration(i) for i in range(n_ctrl)], dtype=float)
        problem = getattr(setup, "problem", None)
        ts = task_space if task_space is not None else getattr(problem, "task_space", None)
        task = ts.project_batch(states) if ts is not None and n_states else None
        step = si.getPropagationStepSize()
        names = list(layout.names) if layout is not None else []
        return cls(states, controls, durations, float(step), task, names)

    def dense(self, dynamics: Dynamics) -> tuple[FloatArray, FloatArray]:
        """Every intermediate state at the propagation step: ``(times, states)``."""
        if len(self.states) == 0:
            return np.zeros(0), np.zeros((0, self.states.shape[1] if self.states.ndim == 2 else 0))
        times = [0.0]
        states = [self.states[0].copy()]
        t = 0.0
        for k in range(len(self)):
            x = self.states[k].copy()
            for _ in range(self.steps(k)):
                x = dynamics.propagate(x, self.controls[k], self.step)
                t += self.step
                times.append(t)
                states.append(x)
        return np.array(times), np.array(states)

    def steps(self, k: int) -> int:
        """Number of propagation steps of segment ``k``."""
        return max(1, int(round(self.durations[k] / self.step)))

    def repropagate(self, dynamics: Dynamics, angle_mask: NDArray[np.bool_] | None = None) -> FloatArray:
        """Re-integrate every segment from its stored start; return the end-state errors ``(K,)``.

        The error of segment ``k`` is the max-norm difference between the re-propagated end
        state and ``states[k + 1]`` (angles compared the short way round).
        """
        errors = np.zeros(len(self))
        mask = dynamics.angle_mask if angle_mask is None else angle_mask
        for k in range(len(self)):
            x = self.states[k].copy()
            for _ in range(self.steps(k)):
                x = dynamics.propagate(x, self.controls[k], self.step)
            d = x - self.states[k + 1]
            d[mask] = np.remainder(d[mask] + np.pi, 2 * np.pi) - np.pi
            errors[k] = float(np.max(np.abs(d))) if d.size else 0.0
        return errors

    def save(self, path: str | Path) -> Path:
        """Write the arrays to an ``.npz`` file at ``path`` as named (numpy adds no suffix); returns ``path``."""
        p = Path(path)
        arrays: dict[str, Any] = {
            "times": self.times,
            "states": self.states,
            "controls": self.controls,
            "durations": self.durations,
            "step": np.array(self.step),
            "names": np.array(self.names),
        }
        if self.task is not None:
            arrays["task"] = self.task
        with open(p, "wb") as f:  # a file object: np.savez would append ".npz" to a name without it
            np.savez(f, **arrays)
        return p
