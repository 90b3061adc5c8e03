"""Robot models: URDF descriptions, Pinocchio models, coal collision geometry.

Built-in robots (each module states the source of every parameter):

========================  =====================================================================
``pendulum``              torque-limited simple pendulum (:func:`make_pendulum`)
``acrobot``               Spong's acrobot, passive shoulder (:func:`make_acrobot`)
``planar_arm``            N-link horizontal arm, N = 2..1500 (:func:`make_planar_arm`)
``passive_arm``           N-link vertical arm with a passive base joint (:func:`make_passive_arm`)
``car``                   kinematic car (:func:`make_car`, :class:`KinematicCar`)
========================  =====================================================================

Any URDF file loads with :func:`load_urdf`.
"""

from __future__ import annotations

import importlib
from typing import Any

# The names below load on first use (PEP 562), so importing one light module of this package (for
# example ``ompl_taskspace.robots.robot`` for ``Dof``, which the state spaces and the planners use)
# does not import every robot model, yourdfpy, trimesh and scipy with it: a planner on a plain-OMPL
# setup would otherwise spend its first solve's time limit on imports.
_EXPORTS = {
    "make_acrobot": "acrobot",
    "KinematicCar": "car",
    "make_car": "car",
    "make_passive_arm": "passive_arm",
    "make_pendulum": "pendulum",
    "make_planar_arm": "planar_arm",
    "PlanarChain": "planar_kinematics",
    "CollisionShape": "robot",
    "Dof": "robot",
    "Robot": "robot",
    "load_urdf": "urdf",
}
_ROBOT_MAKERS = {
    "pendulum": "make_pendulum",
    "acrobot": "make_acrobot",
    "planar_arm": "make_planar_arm",
    "passive_arm": "make_passive_arm",
    "car": "make_car",
}


def __getattr__(name: str) -> Any:
    if name == "ROBOTS":
        robots = {key: __getattr__(maker) for key, maker in _ROBOT_MAKERS.items()}
        globals()["ROBOTS"] = robots
        return robots
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "ROBOTS",
    "CollisionShape",
    "Dof",
    "KinematicCar",
    "PlanarChain",
    "Robot",
    "load_urdf",
    "make_acrobot",
    "make_car",
    "make_passive_arm",
    "make_pendulum",
    "make_planar_arm",
]
