"""Fast conversion between OMPL states/controls and numpy arrays.

OMPL 2.0.1's Python bindings give element access only (``state[i]``, ``state[k].value``), which
costs one Python-to-C++ crossing per coordinate. Every OMPL state and control space can however
*serialize* itself into a flat buffer of doubles (``space.serialize(buffer, state)``) and read
itself back (``space.deserialize(state, buffer)``); the bindings take the buffer as a raw
pointer wrapped in a capsule. Pointing such a capsule at a numpy array turns a conversion into
one ``memcpy``, whatever the dimension (a 1500-dimensional state costs the same as a 2D one).

The layout is OMPL's serialization layout: a compound space writes its subspaces in order, an
SO2 subspace writes its angle, a real-vector subspace its values, SO3 a quaternion (x, y, z, w).
For the spaces this package builds (SO2 and real-vector parts) the layout is exactly the state's
coordinates in order.

Safety: the buffer is a numpy array owned by the :class:`Buffer` and at least as long as the
space's serialization length, checked at construction; the capsule never outlives the buffer.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
from numpy.typing import NDArray
from ompl import base as ob
from ompl import control as oc

from ompl_taskspace.core.exceptions import InvalidValueError, OmplTaskspaceError

# nanobind accepts a ``void*`` argument as a capsule named "nb_handle"; the name must stay alive.
_CAPSULE_NAME = ctypes.create_string_buffer(b"nb_handle")
_PyCapsule_New = ctypes.pythonapi.PyCapsule_New
_PyCapsule_New.restype = ctypes.py_object
_PyCapsule_New.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]


def _capsule(array: NDArray[np.float64]) -> Any:
    if not (array.flags.c_contiguous and array.dtype == np.float64):
        raise OmplTaskspaceError("internal: conversion buffers must be contiguous float64 arrays")
    return _PyCapsule_New(array.ctypes.data, ctypes.addressof(_CAPSULE_NAME), None)


class Buffer:
    """A reusable numpy buffer bound to one OMPL state or control space.

    ``read(x)`` copies an OMPL state (or control) into the buffer and returns the buffer
    (a view: copy it if you keep it); ``write(values, x)`` copies values into an OMPL object.

    Args:
        space: An OMPL ``StateSpace`` or ``ControlSpace`` (anything with ``serialize``,
            ``deserialize`` and ``getSerializationLength``). The space must be set up or
            otherwise have a final serialization length.
    """

    __slots__ = ("space", "size", "array", "_capsule")

    def __init__(self, space: Any) -> None:
        nbytes = int(space.getSerializationLength())
        if nbytes % 8 != 0 or nbytes == 0:
            raise OmplTaskspaceError(
                f"space '{getattr(space, 'getName', lambda: '?')()}' serializes to {nbytes} bytes, "
                "not a whole number of doubles; it cannot be converted to numpy"
            )
        integer = _integer_part(space)
        if integer is not None:
            raise OmplTaskspaceError(
                f"space '{getattr(space, 'getName', lambda: '?')()}' has a part of integers ({integer}): its "
                "serialization is not doubles, so it cannot be converted to numpy"
            )
        self.space = space
        self.size = nbytes // 8
        self.array: NDArray[np.float64] = np.zeros(self.size)
        self._capsule = _capsule(self.array)

    def read(self, obj: Any) -> NDArray[np.float64]:
        """Copy the OMPL state/control ``obj`` into the buffer and return the buffer."""
        self.space.serialize(self._capsule, obj)
        return self.array

    def write(self, values: NDArray[np.float64] | Any, obj: Any) -> None:
        """Copy ``values`` (length ``size``) into the OMPL state/control ``obj``.

        ``obj`` must be a state (control) of this buffer's space: OMPL cannot tell, and one of a smaller
        space is written past its end.

        Raises:
            InvalidValueError: ``values`` does not have ``size`` values (a scalar is not spread over them).
        """
        count = getattr(values, "size", None)
        if count != self.size:
            count = np.size(values)
            if count != self.size:
                raise InvalidValueError(
                    f"values for space '{self.space.getName()}'",
                    np.asarray(values).tolist(),
                    f"{self.size} values",
                )
        self.array[:] = values
        self.space.deserialize(obj, self._capsule)


def _integer_part(space: Any) -> str | None:
    """The name of a part of ``space`` that serializes integers (OMPL's discrete spaces), or None."""
    discrete = tuple(
        t for t in (getattr(ob, "DiscreteStateSpace", None), getattr(oc, "DiscreteControlSpace", None)) if t
    )
    if discrete and isinstance(space, discrete):
        return f"{type(space).__name__} '{space.getName()}'"
    is_compound = getattr(space, "isCompound", None)
    if callable(is_compound) and is_compound() and hasattr(space, "getSubspaceCount"):
        for i in range(space.getSubspaceCount()):
            found = _integer_part(space.getSubspace(i))
            if found is not None:
                return found
    return None


def to_numpy(space: Any, obj: Any) -> NDArray[np.float64]:
    """Return a new array with the values of an OMPL state or control of ``space``."""
    return Buffer(space).read(obj).copy()


def from_numpy(space: Any, values: NDArray[np.float64] | Any, obj: Any) -> None:
    """Write ``values`` into the OMPL state or control ``obj`` of ``space``."""
    Buffer(space).write(np.asarray(values, dtype=float), obj)
