"""The box: a closed rectangle with a centre, full side lengths and a yaw (docs/problems.md, "Obstacles").

FCL: an fcl.Box far taller than the links (so every answer is planar), its 4 side faces as a mesh for distances.
Moves: the centre follows the motion law, yaw_rate turns it about its centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import fcl
import numpy as np

from fluidbench.world.geometry import _box_axes, box_clearance, box_overlap
from fluidbench.world.obstacles.base import Checker, Circle, FclPart, box_mesh, finite, pair

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fluidbench.world.arm import PlanarArm


@dataclass(frozen=True)
class Box:
    """A closed rectangle: centre (m), full side lengths ``size`` (m) along its own axes, rotated by ``yaw`` (rad)."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    TYPE: ClassVar[str] = "box"
    FIELDS: ClassVar[tuple[str, ...]] = ("center", "size", "yaw")
    KERNEL: ClassVar[str] = "boxes"
    GROWS_BY_MOVING: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", pair("Box", "center", self.center))
        object.__setattr__(self, "size", pair("Box", "size", self.size))
        object.__setattr__(self, "yaw", finite("Box", "yaw", self.yaw))
        if not (self.size[0] > 0.0 and self.size[1] > 0.0):
            raise ValueError(f"Box.size: side lengths must be positive, got {self.size}")

    @property
    def half_diagonal(self) -> float:
        """Half the diagonal, m: the box lies within this of its centre."""
        return 0.5 * math.hypot(*self.size)

    # ---------------------------------------------------------------------------------------------- the file
    @classmethod
    def parse(cls, ck: Checker, raw: dict, field: str) -> Box:
        """center (m), size (full sides, m, > 0), yaw (rad, default 0); the base must lie outside."""
        ck.table(raw, field, ("type", *cls.FIELDS, "motion"), required=("center", "size"))
        center = ck.vector(raw["center"], f"{field}.center", 2, "x, y in m")
        size = ck.vector(raw["size"], f"{field}.size", 2, "full side lengths in m", positive=True)
        yaw = ck.number(raw.get("yaw", 0.0), f"{field}.yaw")
        # origin in the box frame: R(-yaw) (0 - center)
        c, s = math.cos(yaw), math.sin(yaw)
        lx = -(c * center[0] + s * center[1])
        ly = -(-s * center[0] + c * center[1])
        if abs(lx) <= size[0] / 2 and abs(ly) <= size[1] / 2:
            ck.fail(field, "the base (origin) is inside or on the box")
        return cls(center=center, size=size, yaw=yaw)

    def to_toml(self) -> dict[str, Any]:
        return {"type": self.TYPE, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}

    # ------------------------------------------------------------------------------------------------ motion
    @property
    def anchor(self) -> tuple[float, float]:
        return self.center

    def moved(self, dx: float, dy: float, dyaw: float) -> Box:
        return Box(center=(self.center[0] + dx, self.center[1] + dy), size=self.size, yaw=self.yaw + dyaw)

    def turn_radius(self, reach: float, drift: float) -> float:
        """The half diagonal."""
        return self.half_diagonal

    def base_clearances(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        """The origin's distance from the moved rectangle (outside), minus its depth (inside)."""
        yaw = self.yaw + dyaw
        c, s = np.cos(yaw), np.sin(yaw)
        cx, cy = self.center[0] + dx, self.center[1] + dy
        lx = np.abs(c * cx + s * cy) - 0.5 * self.size[0]
        ly = np.abs(-s * cx + c * cy) - 0.5 * self.size[1]
        outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        return np.where((lx > 0.0) | (ly > 0.0), outside, np.maximum(lx, ly))

    def approach_speed(self, before: Box, span: float, reach: float) -> float:
        """The centre's speed plus the turn rate x the half diagonal."""
        turn = abs(math.remainder(self.yaw - before.yaw, 2.0 * math.pi)) / span
        return (math.hypot(self.center[0] - before.center[0], self.center[1] - before.center[1]) / span
                + turn * self.half_diagonal)

    def grown(self, amount: float) -> Box:
        """Each side moved out by ``amount`` m (a superset of the amount-neighbourhood: the corners reach further)."""
        return Box(center=self.center, size=(self.size[0] + 2 * amount, self.size[1] + 2 * amount), yaw=self.yaw)

    @property
    def trace_point(self) -> np.ndarray:
        return np.asarray(self.center, dtype=float)

    # --------------------------------------------------------------------------------------------------- FCL
    def fcl_frame(self) -> tuple[float, float, float, float, float]:
        return self.center[0], self.center[1], self.yaw, math.cos(self.yaw), math.sin(self.yaw)

    def fcl_parts(self, reach: float) -> list[FclPart]:
        """The box, 2 (reach + its longer side) + 1 m tall (deeper than any planar penetration: signed distance
        stays planar), and its side faces."""
        sx, sy = self.size
        sz = 2.0 * (reach + max(sx, sy)) + 1.0
        return [FclPart(fcl.Box(sx, sy, sz), box_mesh(sx, sy, sz, caps=False))]

    def broad_phase(self) -> list[Circle]:
        return [Circle(self.center[0], self.center[1], self.half_diagonal)]

    def repose_error(self, built: Box) -> str | None:
        return None if self.size == built.size else f"a box keeps its size {built.size}"

    # ---------------------------------------------------------------------------------------- exact geometry
    def kernel_rows(self, grow_m: float) -> list[list[float]]:
        """(c_x, c_y, e1_x, e1_y, h_1, h_2, r): centre, first axis, half extents + grow_m, half diagonal."""
        centre, axes, half = _box_axes(self)
        half = half + grow_m
        return [[*centre.tolist(), *axes[0].tolist(), *half.tolist(), float(math.hypot(*half))]]

    def clearance(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return box_clearance(arm, self, Q)

    def overlaps(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return box_overlap(arm, self, Q)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """In the box's frame: 0 where the separating-axis test (box axes, segment normal) finds the segment and
        box overlapping, else the distance between the two convex shapes, attained at a vertex of one of them
        (an endpoint to the box, a corner to the segment)."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        ra, rb = a - np.asarray(self.center), b - np.asarray(self.center)
        x0, y0 = ra[..., 0] * c + ra[..., 1] * s, ra[..., 1] * c - ra[..., 0] * s  # box frame
        x1, y1 = rb[..., 0] * c + rb[..., 1] * s, rb[..., 1] * c - rb[..., 0] * s
        hx, hy = 0.5 * self.size[0], 0.5 * self.size[1]

        def ends(x: np.ndarray, y: np.ndarray) -> np.ndarray:
            return np.maximum(np.abs(x) - hx, 0.0) ** 2 + np.maximum(np.abs(y) - hy, 0.0) ** 2

        d2 = np.minimum(ends(x0, y0), ends(x1, y1))
        ux, uy = x1 - x0, y1 - y0
        uu = np.maximum(ux * ux + uy * uy, 1e-300)
        for cx in (-hx, hx):
            for cy in (-hy, hy):
                t = np.clip(((cx - x0) * ux + (cy - y0) * uy) / uu, 0.0, 1.0)
                d2 = np.minimum(d2, (x0 + t * ux - cx) ** 2 + (y0 + t * uy - cy) ** 2)
        apart = ((np.minimum(x0, x1) > hx) | (np.maximum(x0, x1) < -hx) | (np.minimum(y0, y1) > hy)
                 | (np.maximum(y0, y1) < -hy) | (np.abs(ux * y0 - uy * x0) > hx * np.abs(uy) + hy * np.abs(ux)))
        return np.where(apart, np.sqrt(d2), 0.0)

    # ------------------------------------------------------------------------------------------------- plots
    def draw(self, ax: Axes, extent: float) -> None:
        """A grey rectangle."""
        from matplotlib.patches import Polygon as Patch

        c, (w, h), a = np.asarray(self.center), self.size, self.yaw
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
        ax.add_patch(Patch(c + local @ rot.T, closed=True, color="0.6", zorder=0))
