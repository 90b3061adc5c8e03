"""Block terrain in 3D: a grid of flat-topped blocks as a height field, with a coal collision object.

LittleDog's terrain boards were rough surfaces of blocks and rocks with steps of up to about
40 % of the leg length (thesis ch. 6). :class:`BlockTerrain` is a grid of square blocks of
side ``block_size`` with heights ``heights[j, i]`` (row ``j`` along y, column ``i`` along x)
over the rectangle starting at ``origin``; outside it the ground is flat at height 0. (The
planar bounding model's 1-D height profiles live in :mod:`ompl_taskspace.locomotion.bounding.terrain`.)

For collision checking the terrain is a set of coal boxes (:meth:`BlockTerrain.coal_boxes`):
the ground, a slab from ``z = -0.05`` to 0 over the blocks and ``margin`` around them, and one
box per run of equal-height blocks along a row (neighbouring blocks of a row with the same
height merged; flat ground is the slab alone), each from ``z = -0.05`` up to its top. coal tests
boxes against every geometry a URDF gives (primitives and meshes); it does not implement mesh
(``BV_OBBRSS``) against height field (``HF_OBB``) collision, so the height field of
:meth:`BlockTerrain.coal_object` (sampled every ``resolution`` metres; coal's grid is centred on
its frame, with x increasing along columns and y *decreasing* along rows) is kept only for
primitive-geometry robots and the comparison in ``benchmarks/quadruped_redundancy.py``, which
measures the time per robot-terrain check with both on LittleDog.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_taskspace.core.exceptions import InvalidValueError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BlockTerrain:
    """A rectangle of square blocks (heights in metres) on flat ground.

    Attributes:
        heights: Block heights [m], shape ``(ny, nx)``, row ``j`` at ``y = origin_y + (j + 1/2) block_size``.
        block_size: Side of a block [m].
        origin: ``(x, y)`` of the rectangle's lower-left corner [m].
        resolution: Sampling step of the coal height field [m].
        margin: Flat ground added around the blocks in the coal height field [m].
    """

    heights: FloatArray
    block_size: float = 0.05
    origin: tuple[float, float] = (0.0, 0.0)
    resolution: float = 0.0025
    margin: float = 0.3
    _coal: list[Any] = field(default_factory=list, repr=False, compare=False)

    def __post_init__(self) -> None:
        h = np.asarray(self.heights, dtype=float)
        if h.ndim != 2 or h.size == 0 or not np.all(np.isfinite(h)) or np.any(h < 0):
            raise InvalidValueError("heights", self.heights, "a non-empty 2D array of non-negative heights")
        object.__setattr__(self, "heights", h)
        for key in ("block_size", "resolution"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0):
                raise InvalidValueError(key, value, "a positive length [m]")
        if self.resolution > self.block_size / 4:
            raise InvalidValueError("resolution", self.resolution, f"at most block_size / 4 = {self.block_size / 4}")

    @classmethod
    def flat(
        cls,
        size: tuple[float, float] = (1.0, 0.5),
        origin: tuple[float, float] = (-0.3, -0.25),
        block_size: float = 0.05,
    ) -> BlockTerrain:
        """Flat ground (all blocks of height 0)."""
        return cls(np.zeros((int(round(size[1] / block_size)), int(round(size[0] / block_size)))), block_size, origin)

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        size: tuple[float, float] = (1.0, 0.5),
        block_size: float = 0.05,
        max_height: float = 0.075,
        origin: tuple[float, float] = (-0.3, -0.25),
        smoothing: int = 1,
        flat_until: float = -np.inf,
    ) -> BlockTerrain:
        """Random blocks with heights spanning ``[0, max_height]``.

        Heights are drawn uniformly, averaged ``smoothing`` times with their four neighbours
        (a terrain board's undulation rather than independent pillars: neighbouring blocks
        then differ by a fraction of ``max_height``), and rescaled to ``[0, max_height]``.
        Blocks whose centre lies before ``x = flat_until`` are flat (height 0): a start area.
        """
        ny, nx = int(round(size[1] / block_size)), int(round(size[0] / block_size))
        h = rng.uniform(0.0, 1.0, size=(ny, nx))
        for _ in range(max(0, smoothing)):
            p = np.pad(h, 1, mode="edge")
            h = (p[1:-1, 1:-1] + p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:]) / 5.0
        span = float(h.max() - h.min())
        h = (h - h.min()) / span if span > 0 else np.zeros_like(h)
        h = h * max_height
        centers_x = origin[0] + (np.arange(nx) + 0.5) * block_size
        h[:, centers_x < flat_until] = 0.0
        return cls(h, block_size, origin)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the blocks [m]."""
        ny, nx = self.heights.shape
        x0, y0 = self.origin
        return x0, x0 + nx * self.block_size, y0, y0 + ny * self.block_size

    def _cell(self, x: FloatArray, y: FloatArray) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
        ny, nx = self.heights.shape
        i = np.floor((np.asarray(x) - self.origin[0]) / self.block_size).astype(np.intp)
        j = np.floor((np.asarray(y) - self.origin[1]) / self.block_size).astype(np.intp)
        inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
        return np.clip(i, 0, nx - 1), np.clip(j, 0, ny - 1), inside

    def height(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Terrain height [m] at ``(x, y)`` (0 outside the blocks)."""
        i, j, inside = self._cell(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        return np.where(inside, self.heights[j, i], 0.0)

    def edge_distance(self, x: float, y: float) -> float:
        """Distance [m] from ``(x, y)`` to the nearest neighbouring block of another height (inf if none)."""
        i, j, _ = self._cell(np.asarray(x), np.asarray(y))
        h0 = float(self.height(x, y))
        best = np.inf
        bs = self.block_size
        x0, y0 = self.origin
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di == dj == 0:
                    continue
                cx = x0 + (int(i) + di + 0.5) * bs
                cy = y0 + (int(j) + dj + 0.5) * bs
                if abs(float(self.height(cx, cy)) - h0) < 1e-9:
                    continue
                dx = max(abs(x - cx) - bs / 2, 0.0)
                dy = max(abs(y - cy) - bs / 2, 0.0)
                best = min(best, float(np.hypot(dx, dy)))
        return best

    def max_height_along(self, a: FloatArray, b: FloatArray, samples: int = 50) -> float:
        """Highest terrain point under the segment from ``a`` to ``b`` (xy) [m]."""
        t = np.linspace(0.0, 1.0, samples)
        pa, pb = np.asarray(a, dtype=float)[:2], np.asarray(b, dtype=float)[:2]
        pts = pa[None, :] + t[:, None] * (pb - pa)[None, :]
        return float(self.height(pts[:, 0], pts[:, 1]).max())

    def coal_object(self) -> tuple[Any, Any]:
        """``(coal.HeightFieldOBBRSS, coal.Transform3s)`` of the terrain (built once, cached)."""
        if self._coal and self._coal[0] is not None:
            return self._coal[0], self._coal[1]
        import coal

        x_min, x_max, y_min, y_max = self.extent
        x_min, x_max, y_min, y_max = x_min - self.margin, x_max + self.margin, y_min - self.margin, y_max + self.margin
        nx = int(np.ceil((x_max - x_min) / self.resolution)) + 1
        ny = int(np.ceil((y_max - y_min) / self.resolution)) + 1
        x_dim, y_dim = (nx - 1) * self.resolution, (ny - 1) * self.resolution
        xs = x_min + np.arange(nx) * self.resolution
        ys = y_min + y_dim - np.arange(ny) * self.resolution  # coal's rows run from +y to -y
        H = self.height(xs[None, :], ys[:, None])
        hf = coal.HeightFieldOBBRSS(x_dim, y_dim, np.ascontiguousarray(H), -0.05)
        T = coal.Transform3s()
        T.setTranslation(np.array([x_min + x_dim / 2, y_min + y_dim / 2, 0.0]))
        if self._coal:
            self._coal[0], self._coal[1] = hf, T
        else:
            self._coal.extend([hf, T])
        return hf, T

    def coal_boxes(self) -> tuple[list[Any], FloatArray, FloatArray]:
        """The terrain as coal boxes (module docstring), built once and cached.

        Returns:
            ``(objects, lower, upper)``: ``(coal.Box, coal.Transform3s)`` pairs, and their
            axis-aligned bounds ``(k, 3)`` [m] (for a broad phase).
        """
        if len(self._coal) > 2:
            return self._coal[2], self._coal[3], self._coal[4]
        if not self._coal:
            self._coal.extend([None, None])
        import coal

        bottom = -0.05
        x_min, x_max, y_min, y_max = self.extent
        boxes = [
            (
                (x_min - self.margin, y_min - self.margin, bottom),
                (x_max + self.margin, y_max + self.margin, 0.0),
            )
        ]
        ny, nx = self.heights.shape
        bs = self.block_size
        for j in range(ny):
            i = 0
            while i < nx:
                h = self.heights[j, i]
                k = i + 1
                while k < nx and self.heights[j, k] == h:
                    k += 1
                if h > 0:
                    lo = (x_min + i * bs, y_min + j * bs, bottom)
                    boxes.append((lo, (x_min + k * bs, y_min + (j + 1) * bs, float(h))))
                i = k
        lower = np.array([b[0] for b in boxes], dtype=float)
        upper = np.array([b[1] for b in boxes], dtype=float)
        objects = []
        for lo, hi in zip(lower, upper, strict=True):
            T = coal.Transform3s()
            T.setTranslation((lo + hi) / 2)
            objects.append((coal.Box(*(hi - lo)), T))
        self._coal.extend([objects, lower, upper])
        return objects, lower, upper

    def block_boxes(self) -> tuple[FloatArray, FloatArray]:
        """Centres and full sizes ``(k, 3)`` of the blocks taller than 1 mm (for drawing)."""
        ny, nx = self.heights.shape
        centers, sizes = [], []
        for j in range(ny):
            for i in range(nx):
                h = self.heights[j, i]
                if h > 1e-3:
                    cx = self.origin[0] + (i + 0.5) * self.block_size
                    cy = self.origin[1] + (j + 0.5) * self.block_size
                    centers.append((cx, cy, h / 2))
                    sizes.append((self.block_size, self.block_size, h))
        return np.array(centers).reshape(-1, 3), np.array(sizes).reshape(-1, 3)
