"""Worlds: obstacles as coal collision objects, in the plane or in 3D.

Obstacle kinds (positional arguments in this order, or ``name=value``; lengths in metres,
angles in radians):

=============  ===========================================  ===========================================
kind           arguments                                    meaning
=============  ===========================================  ===========================================
``circle``     ``u, w, r``                                  disc in the robot's plane (a cylinder, extruded)
``rect``       ``u, w, su, sw, yaw=0``                      rectangle in the plane, full sizes, rotated by yaw
``sphere``     ``x, y, z, r``                               sphere
``box``        ``x, y, z, sx, sy, sz, roll=0, pitch=0, yaw=0``  box, full sizes
``cylinder``   ``x, y, z, r, h``                            cylinder along z, height h
``mesh``       ``file, x=0, y=0, z=0, scale=1``             triangle mesh file (STL/OBJ/DAE/...), BVH in coal
=============  ===========================================  ===========================================

Planar kinds use the in-plane coordinates ``(u, w)`` of the robot's plane (``"xy"`` or
``"xz"``) and are extruded along the plane's normal by ``extrusion`` metres (default 4 m,
centred on the plane), so the same obstacle is one shape for the vectorised 2D checker and a
coal ``Cylinder``/``Box`` for the 3D checker. In a ``.cfg`` file, obstacles are written
``obstacles = circle(0.5, 0.3, 0.1); rect(0.2, -0.5, 0.1, 0.4, yaw=0.3)``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ompl_taskspace.core.exceptions import InvalidValueError, UnknownNameError
from ompl_taskspace.core.numbers import NumberError, eval_number

FloatArray = NDArray[np.float64]

#: parameter names and defaults (None: required) of every obstacle kind
KINDS: dict[str, list[tuple[str, float | str | None]]] = {
    "circle": [("u", None), ("w", None), ("r", None)],
    "rect": [("u", None), ("w", None), ("su", None), ("sw", None), ("yaw", 0.0)],
    "sphere": [("x", None), ("y", None), ("z", None), ("r", None)],
    "box": [
        ("x", None),
        ("y", None),
        ("z", None),
        ("sx", None),
        ("sy", None),
        ("sz", None),
        ("roll", 0.0),
        ("pitch", 0.0),
        ("yaw", 0.0),
    ],
    "cylinder": [("x", None), ("y", None), ("z", None), ("r", None), ("h", None)],
    "mesh": [("file", None), ("x", 0.0), ("y", 0.0), ("z", 0.0), ("scale", 1.0)],
}
PLANAR_KINDS = ("circle", "rect")
_SIZES = {"r", "su", "sw", "sx", "sy", "sz", "h", "scale"}


@dataclass(frozen=True)
class Obstacle:
    """One obstacle: a kind and its named parameters (see the module docstring)."""

    kind: str
    params: dict[str, Any]
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise UnknownNameError("obstacle kind", self.kind, KINDS)
        for key, value in self.params.items():
            if key in _SIZES and not (isinstance(value, float) and value > 0 and math.isfinite(value)):
                raise InvalidValueError(f"{self.kind}.{key}", value, "a positive finite size")
            if key != "file" and not (isinstance(value, int | float) and math.isfinite(value)):
                raise InvalidValueError(f"{self.kind}.{key}", value, "a finite number")

    @property
    def planar(self) -> bool:
        return self.kind in PLANAR_KINDS

    def __getitem__(self, key: str) -> Any:
        return self.params[key]

    def spec(self) -> str:
        """The obstacle in the ``.cfg`` syntax."""
        args = ", ".join(str(self.params[k]) if k == "file" else f"{self.params[k]:g}" for k, _ in KINDS[self.kind])
        return f"{self.kind}({args})"


@dataclass
class World:
    """A set of obstacles.

    Args:
        obstacles: The obstacles.
        plane: The plane planar obstacles live in (``"xy"``/``"xz"``), normally the robot's.
        extrusion: Height [m] of planar obstacles along the plane's normal, centred on it.
    """

    obstacles: list[Obstacle] = field(default_factory=list)
    plane: str = "xy"
    extrusion: float = 4.0
    base_dir: str | None = None

    def __post_init__(self) -> None:
        if self.plane not in ("xy", "xz"):
            raise InvalidValueError("plane", self.plane, "'xy' or 'xz'")
        for i, ob in enumerate(self.obstacles):
            if not ob.name:
                object.__setattr__(ob, "name", f"obstacle{i}_{ob.kind}")

    @property
    def circles(self) -> FloatArray:
        """Planar discs as rows ``(u, w, r)``."""
        rows = [(o["u"], o["w"], o["r"]) for o in self.obstacles if o.kind == "circle"]
        return np.array(rows, dtype=float).reshape(-1, 3)

    @property
    def rects(self) -> FloatArray:
        """Planar rectangles as rows ``(u, w, half_u, half_w, yaw)``."""
        rows = [(o["u"], o["w"], o["su"] / 2, o["sw"] / 2, o["yaw"]) for o in self.obstacles if o.kind == "rect"]
        return np.array(rows, dtype=float).reshape(-1, 5)

    @property
    def all_planar(self) -> bool:
        return all(o.planar for o in self.obstacles)

    def spec(self) -> str:
        return "; ".join(o.spec() for o in self.obstacles)

    def coal_objects(self) -> list[tuple[str, Any, Any]]:
        """``(name, coal geometry, pinocchio SE3 placement)`` of every obstacle."""
        import coal
        import pinocchio as pin

        out = []
        for o in self.obstacles:
            R = np.eye(3)
            if o.kind == "circle":
                geom = coal.Cylinder(o["r"], self.extrusion)
                p, R = self._plane_pose(o["u"], o["w"], 0.0)
            elif o.kind == "rect":
                geom = coal.Box(o["su"], o["sw"], self.extrusion)
                p, R = self._plane_pose(o["u"], o["w"], o["yaw"])
            elif o.kind == "sphere":
                geom = coal.Sphere(o["r"])
                p = np.array([o["x"], o["y"], o["z"]])
            elif o.kind == "box":
                geom = coal.Box(o["sx"], o["sy"], o["sz"])
                p = np.array([o["x"], o["y"], o["z"]])
                R = pin.rpy.rpyToMatrix(o["roll"], o["pitch"], o["yaw"])
            elif o.kind == "cylinder":
                geom = coal.Cylinder(o["r"], o["h"])
                p = np.array([o["x"], o["y"], o["z"]])
            else:  # mesh
                geom = load_mesh(o["file"], o["scale"], self.base_dir)
                p = np.array([o["x"], o["y"], o["z"]])
            out.append((o.name, geom, pin.SE3(np.asarray(R, dtype=float), np.asarray(p, dtype=float))))
        return out

    def _plane_pose(self, u: float, w: float, yaw: float) -> tuple[FloatArray, FloatArray]:
        c, s = math.cos(yaw), math.sin(yaw)
        if self.plane == "xy":
            return np.array([u, w, 0.0]), np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        # plane xz: local x -> world x, local y -> world z, local z (extrusion) -> world -y
        rot = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
        in_plane = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return np.array([u, 0.0, w]), rot @ in_plane


def load_mesh(path: str, scale: float, base_dir: str | None) -> Any:
    """A coal BVH model of a mesh file (read with trimesh, which yourdfpy depends on)."""
    import coal
    import trimesh

    p = Path(path)
    if not p.is_absolute() and base_dir:
        p = Path(base_dir) / p
    if not p.exists():
        raise InvalidValueError("mesh.file", str(p), "an existing mesh file")
    try:
        # trimesh types load() as returning Geometry; with force="mesh" it returns a Trimesh
        mesh: trimesh.Trimesh = trimesh.load(str(p), force="mesh")  # type: ignore[assignment]
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InvalidValueError("mesh.file", str(p), f"a readable triangle mesh ({exc})") from None
    verts = np.asarray(mesh.vertices, dtype=float) * scale
    faces = np.asarray(mesh.faces, dtype=int)
    if len(faces) == 0:
        raise InvalidValueError("mesh.file", str(p), "a mesh with at least one triangle")
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(faces), len(verts))
    bvh.addVertices(verts)
    bvh.addTriangles(faces)
    bvh.endModel()
    return bvh


_CALL = re.compile(r"^\s*([A-Za-z_]\w*)\s*\((.*)\)\s*$", re.S)
#: most obstacles one ``obstacles`` value may list
MAX_OBSTACLES = 10_000


def _items(text: str, where: str) -> list[str]:
    """The obstacle texts: ``;`` or newlines between them, one ``;`` may end a line; an empty one is an error."""
    items: list[str] = []
    for line in text.splitlines():
        line = line.strip()
        if not line:
            continue
        if line.endswith(";"):
            line = line[:-1].strip()
            if not line:  # a lone ';': no obstacle, like an empty value
                continue
        for item in line.split(";"):
            if not item.strip():
                raise InvalidValueError(
                    where, text.strip(), "obstacles separated by one ';' (there is an empty one between two ';')"
                )
            items.append(item)
            if len(items) > MAX_OBSTACLES:
                raise InvalidValueError(where, text.strip(), f"at most {MAX_OBSTACLES} obstacles")
    return items


def parse_obstacles(text: str, where: str = "obstacles") -> list[Obstacle]:
    """Parse ``kind(args); kind(args) ...`` (``;`` or newlines between obstacles).

    Arguments are positional (in the order of :data:`KINDS`) or ``name=value``, positional ones
    first, each parameter once; values are numbers as :func:`~ompl_taskspace.core.numbers.eval_number`
    reads them (``pi/4``), finite. An empty obstacle (``;;``), an empty argument (``circle(0,,1)``),
    a repeated parameter (``circle(r=0.1, u=0, w=2, r=5)``) and a non-finite value are refused.
    """
    obstacles: list[Obstacle] = []
    if not text.strip() or text.strip().lower() == "none":
        return obstacles
    for item in _items(text, where):
        m = _CALL.match(item)
        if not m:
            raise InvalidValueError(
                where, item.strip(), "obstacles written as kind(arg, ...), e.g. circle(0.5, 0.2, 0.1)"
            )
        kind, argtext = m.group(1).lower(), m.group(2)
        if kind not in KINDS:
            raise UnknownNameError("obstacle kind", kind, KINDS, where=where)
        spec = KINDS[kind]
        names = [n for n, _ in spec]
        values: dict[str, Any] = {}
        args = [a.strip() for a in argtext.split(",")]
        if args == [""]:
            args = []
        keyword_seen = False
        for pos, arg in enumerate(args):
            if not arg:
                raise InvalidValueError(where, item.strip(), f"{kind}(...): argument {pos + 1} is empty")
            if "=" in arg:
                key, val = (s.strip() for s in arg.split("=", 1))
                if key not in names:
                    raise UnknownNameError(f"{kind} parameter", key, names, where=where)
                keyword_seen = True
            else:
                if keyword_seen:
                    raise InvalidValueError(
                        where, item.strip(), f"{kind}(...): a positional argument ({arg}) after a name=value one"
                    )
                if pos >= len(names):
                    raise InvalidValueError(
                        where, item.strip(), f"at most {len(names)} arguments for {kind}({', '.join(names)})"
                    )
                key, val = names[pos], arg
            if key in values:
                raise InvalidValueError(f"{kind}.{key}", item.strip(), f"each parameter once ('{key}' is given twice)")
            if key == "file":
                values[key] = val.strip("'\"")
            else:
                try:
                    number = eval_number(val)
                except NumberError as exc:
                    raise InvalidValueError(f"{kind}.{key}", val, f"a number ({exc.reason})") from None
                if not math.isfinite(number):
                    what = "a positive finite size" if key in _SIZES else "a finite number"
                    raise InvalidValueError(f"{kind}.{key}", val, what)
                values[key] = number
        for key, default in spec:
            if key not in values:
                if default is None:
                    raise InvalidValueError(where, item.strip(), f"{kind}({', '.join(names)}): '{key}' is missing")
                values[key] = default
        obstacles.append(Obstacle(kind, values))
    return obstacles
