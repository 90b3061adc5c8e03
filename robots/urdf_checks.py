"""The numbers of a URDF file, checked before Pinocchio reads them.

urdfdom (Pinocchio's URDF parser) rejects a non-finite limit with a few lines on stderr and
"does not contain a valid URDF model", and accepts other nonsense silently: a negative mass, a
joint axis ``0 0 0`` (normalised to NaN), a NaN inertia. :func:`check_urdf_numbers` reads every
number of the elements that carry them and names the link or joint, the element and the
attribute of the first that is wrong:

* ``<origin xyz rpy>``, ``<axis xyz>``, ``<inertia>``, ``<limit>``, ``<dynamics>``,
  ``<mimic>`` and geometry sizes: finite numbers, the right count of them;
* ``<mass value>``: not negative (a zero mass is a valid massless link; a model that moves no
  mass is refused where the dynamics are built, :class:`~ompl_taskspace.core.dynamics.ArticulatedDynamics`);
* ``<axis xyz>``: not the zero vector;
* ``<limit>``: ``effort`` and ``velocity`` not negative, ``lower <= upper``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ompl_taskspace.core.exceptions import RobotModelError

#: attributes that hold vectors, with their length
_VECTORS = {("origin", "xyz"): 3, ("origin", "rpy"): 3, ("axis", "xyz"): 3, ("box", "size"): 3, ("mesh", "scale"): 3}
#: attributes that hold one number, with the smallest value that makes sense (None: any)
_SCALARS: dict[tuple[str, str], float | None] = {
    ("mass", "value"): 0.0,
    **{("inertia", k): None for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    ("limit", "lower"): None,
    ("limit", "upper"): None,
    ("limit", "effort"): 0.0,
    ("limit", "velocity"): 0.0,
    ("dynamics", "damping"): None,
    ("dynamics", "friction"): None,
    ("mimic", "multiplier"): None,
    ("mimic", "offset"): None,
    ("cylinder", "radius"): 0.0,
    ("cylinder", "length"): 0.0,
    ("sphere", "radius"): 0.0,
}


def _numbers(text: str) -> list[float] | None:
    try:
        return [float(t) for t in text.split()]
    except ValueError:
        return None


def check_urdf_numbers(root: ET.Element, source: str) -> None:
    """Check every number of the URDF tree ``root`` (see the module docstring).

    Raises:
        RobotModelError: The first wrong number, naming the link or joint, the element and the attribute.
    """
    for owner in [*root.findall("link"), *root.findall("joint")]:
        what = f"{owner.tag} '{owner.get('name')}'"
        for el in owner.iter():
            for attr, text in el.attrib.items():
                key = (el.tag, attr)
                where = f'{what}: <{el.tag} {attr}="{text}">'
                if key in _VECTORS:
                    values = _numbers(text)
                    if values is None or len(values) != _VECTORS[key] or not all(map(math.isfinite, values)):
                        raise RobotModelError(f"{where} must be {_VECTORS[key]} finite numbers", source)
                    if key == ("axis", "xyz") and not any(values):
                        raise RobotModelError(f"{where}: a joint axis cannot be the zero vector", source)
                elif key in _SCALARS:
                    values = _numbers(text)
                    if values is None or len(values) != 1 or not math.isfinite(values[0]):
                        raise RobotModelError(f"{where} must be a finite number", source)
                    low = _SCALARS[key]
                    if low is not None and values[0] < low:
                        raise RobotModelError(f"{where} cannot be negative", source)
        lim = owner.find("limit") if owner.tag == "joint" else None
        if lim is not None and lim.get("lower") is not None and lim.get("upper") is not None:
            if float(lim.get("lower", "0")) > float(lim.get("upper", "0")):
                raise RobotModelError(f"{what}: <limit> has lower > upper", source)
