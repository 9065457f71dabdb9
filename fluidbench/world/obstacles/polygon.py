"""The polygon: any simple polygon, either orientation, convex or not (docs/problems.md, "Obstacles").

It is the union of the convex pieces of its decomposition (:func:`fluidbench.world.obstacles.convex.convex_pieces`,
computed once from the declared vertices and kept by every moved copy). FCL: one fcl.Convex prism per piece, far
taller than the links, its side faces as a mesh for distances. The exact checker and the planar geometry test each
piece by the separating-axis theorem. Moves: the centroid (area centroid) follows the motion law, yaw_rate turns the
vertices about it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from fluidbench.world.geometry import convex_clearance, convex_overlaps, segment_convex_distance
from fluidbench.world.obstacles.base import Checker, Circle, FclPart, pair, prism, prism_sides
from fluidbench.world.obstacles.convex import centroid, convex_pieces, simple_polygon_error

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fluidbench.world.arm import PlanarArm

SHAPE_TOL_M = 1e-9
"""A re-posed polygon keeps its shape: its vertices in its own frame within this of the built ones, m."""


@dataclass(frozen=True)
class Polygon:
    """A closed simple polygon: vertices (m, world frame, >= 3, either orientation, no repeated vertex, not all
    collinear, no self-intersection). ``pieces``: its convex decomposition as counter-clockwise index lists
    (computed when not given)."""

    vertices: tuple[tuple[float, float], ...]
    pieces: tuple[tuple[int, ...], ...] = field(default=(), compare=False, repr=False)

    TYPE: ClassVar[str] = "polygon"
    FIELDS: ClassVar[tuple[str, ...]] = ("vertices",)
    KERNEL: ClassVar[str] = "pieces"
    GROWS_BY_MOVING: ClassVar[bool] = False

    def __post_init__(self) -> None:
        try:
            items = list(self.vertices)
        except TypeError:
            raise ValueError(f"Polygon.vertices: expected an array of [x, y] points, got {self.vertices!r}") from None
        object.__setattr__(self, "vertices", tuple(pair("Polygon", f"vertices[{i}]", v) for i, v in enumerate(items)))
        error = simple_polygon_error(self.array)
        if error is not None:
            raise ValueError(f"Polygon.vertices{error[0]}: {error[1]}")
        if not self.pieces:
            object.__setattr__(self, "pieces", convex_pieces(self.array))

    @functools.cached_property
    def array(self) -> np.ndarray:
        """The vertices as an (n, 2) array, m."""
        return np.asarray(self.vertices, dtype=float).reshape(-1, 2)

    @functools.cached_property
    def rings(self) -> tuple[np.ndarray, ...]:
        """Each convex piece's vertices, counter-clockwise, (m_i, 2) arrays in m."""
        return tuple(self.array[list(p)] for p in self.pieces)

    @functools.cached_property
    def centroid(self) -> tuple[float, float]:
        """The area centroid, m."""
        return centroid(self.array)

    # ---------------------------------------------------------------------------------------------- the file
    @classmethod
    def parse(cls, ck: Checker, raw: dict, field: str) -> Polygon:
        """vertices (m, a simple polygon); the base must lie outside."""
        ck.table(raw, field, ("type", *cls.FIELDS, "motion"), required=cls.FIELDS)
        raw_v = raw["vertices"]
        if not isinstance(raw_v, list) or len(raw_v) < 3:
            got = f"{len(raw_v)}" if isinstance(raw_v, list) else f"a {type(raw_v).__name__} ({raw_v!r})"
            ck.fail(f"{field}.vertices", f"expected an array of 3 or more [x, y] points (m), got {got}")
        points = np.array([ck.vector(p, f"{field}.vertices[{i}]", 2, "x, y in m") for i, p in enumerate(raw_v)])
        error = simple_polygon_error(points)
        if error is not None:
            ck.fail(f"{field}.vertices{error[0]}", error[1])
        polygon = cls(vertices=tuple(map(tuple, points.tolist())))
        if polygon.base_clearances(np.zeros(1), np.zeros(1), np.zeros(1))[0] <= 0.0:
            ck.fail(field, "the base (origin) is inside or on the polygon")
        return polygon

    def to_toml(self) -> dict[str, Any]:
        return {"type": self.TYPE, "vertices": [list(v) for v in self.vertices]}

    # ------------------------------------------------------------------------------------------------ motion
    @property
    def anchor(self) -> tuple[float, float]:
        return self.centroid

    def moved(self, dx: float, dy: float, dyaw: float) -> Polygon:
        """Every vertex turned by dyaw about the centroid, then moved by (dx, dy); the same pieces."""
        cx, cy = self.centroid
        c, s = math.cos(dyaw), math.sin(dyaw)
        out = tuple((cx + dx + c * (x - cx) - s * (y - cy), cy + dy + s * (x - cx) + c * (y - cy))
                    for x, y in self.vertices)
        return Polygon(vertices=out, pieces=self.pieces)

    def turn_radius(self, reach: float, drift: float) -> float:
        """The farthest vertex from the centroid."""
        return float(np.max(np.hypot(*(self.array - self.centroid).T)))

    def base_clearances(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        """The origin in the declared frame (turned back about the centroid): its distance from the boundary,
        negative inside (crossing-number test)."""
        cx, cy = self.centroid
        rx, ry = -cx - np.asarray(dx, dtype=float), -cy - np.asarray(dy, dtype=float)
        c, s = np.cos(dyaw), np.sin(dyaw)
        p = np.stack([cx + c * rx + s * ry, cy - s * rx + c * ry], axis=-1)  # R(-dyaw) (0 - c - d) + c
        a = self.array
        e = np.roll(a, -1, axis=0) - a
        rel = p[..., None, :] - a
        t = np.clip(np.sum(rel * e, axis=-1) / np.sum(e * e, axis=-1), 0.0, 1.0)
        gap = np.hypot(*np.moveaxis(rel - t[..., None] * e, -1, 0)).min(axis=-1)
        ay, by = a[:, 1], a[:, 1] + e[:, 1]
        crosses = (ay > p[..., 1, None]) != (by > p[..., 1, None])
        with np.errstate(divide="ignore", invalid="ignore"):
            x_at = a[:, 0] + (p[..., 1, None] - ay) * e[:, 0] / e[:, 1]
        inside = np.sum(crosses & (p[..., 0, None] < x_at), axis=-1) % 2 == 1
        return np.where(inside, -gap, gap)

    def _frame_angle(self) -> float:
        e = self.array[1] - self.array[0]
        return math.atan2(e[1], e[0])

    def approach_speed(self, before: Polygon, span: float, reach: float) -> float:
        """The centroid's speed plus the turn rate x the farthest vertex's distance from it."""
        turn = abs(math.remainder(self._frame_angle() - before._frame_angle(), 2.0 * math.pi)) / span
        (x1, y1), (x0, y0) = self.centroid, before.centroid
        return math.hypot(x1 - x0, y1 - y0) / span + turn * self.turn_radius(reach, 0.0)

    def grown(self, amount: float) -> None:
        """None: a non-convex polygon has no simple grown copy here (it is taken as seen)."""
        return None

    @property
    def trace_point(self) -> np.ndarray:
        return np.asarray(self.centroid, dtype=float)

    # --------------------------------------------------------------------------------------------------- FCL
    def fcl_frame(self) -> tuple[float, float, float, float, float]:
        """The centroid, local x along the first edge."""
        e = self.array[1] - self.array[0]
        length = math.hypot(*e)
        return self.centroid[0], self.centroid[1], self._frame_angle(), float(e[0] / length), float(e[1] / length)

    def _local_rings(self) -> list[np.ndarray]:
        """The pieces in the polygon's frame (:meth:`fcl_frame`), m."""
        _, _, _, c, s = self.fcl_frame()
        rot = np.array([[c, s], [-s, c]])  # R(-angle)
        return [(ring - self.centroid) @ rot.T for ring in self.rings]

    def fcl_parts(self, reach: float) -> list[FclPart]:
        """One convex prism per piece, 2 (reach + the polygon's diameter) + 1 m tall, and its side faces."""
        height = 2.0 * (reach + 2.0 * self.turn_radius(reach, 0.0)) + 1.0
        return [FclPart(prism(ring, height), prism_sides(ring, height)) for ring in self._local_rings()]

    def broad_phase(self) -> list[Circle]:
        """Per piece: the circle about its vertex mean through its farthest vertex."""
        out = []
        for ring in self.rings:
            mid = ring.mean(axis=0)
            out.append(Circle(float(mid[0]), float(mid[1]), float(np.max(np.hypot(*(ring - mid).T)))))
        return out

    def repose_error(self, built: Polygon) -> str | None:
        same = self.pieces == built.pieces and all(
            a.shape == b.shape and np.max(np.abs(a - b)) <= SHAPE_TOL_M
            for a, b in zip(self._local_rings(), built._local_rings()))
        return None if same else "a polygon keeps its shape (only its pose may change)"

    # ---------------------------------------------------------------------------------------- exact geometry
    def kernel_rows(self, grow_m: float) -> list[list[float]]:
        """Per piece: (m, b_x, b_y, b_r + grow_m, grow_m, x_0, y_0, .., x_{m-1}, y_{m-1}, n_x0, n_y0, h_0 + grow_m, ..):
        vertex count, bounding circle, growth, vertices, and each edge's unit outward normal with its support
        h_i = n_i . x_i (the piece lies where n_i . x <= h_i). Grown: every separating-axis interval widened by
        grow_m (a superset of the grow_m-neighbourhood)."""
        rows = []
        for ring, bound in zip(self.rings, self.broad_phase()):
            e = np.roll(ring, -1, axis=0) - ring
            n = np.stack([e[:, 1], -e[:, 0]], axis=-1) / np.hypot(e[:, 0], e[:, 1])[:, None]
            h = np.sum(n * ring, axis=-1) + grow_m
            rows.append([float(len(ring)), bound.cx, bound.cy, bound.radius + grow_m, grow_m, *ring.ravel().tolist(),
                         *np.column_stack([n, h]).ravel().tolist()])
        return rows

    def clearance(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        """The least over the pieces (overlapping: minus the deepest penetration into one piece)."""
        return np.min([convex_clearance(arm, ring, Q) for ring in self.rings], axis=0)

    def overlaps(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return np.any([np.all(convex_overlaps(arm, ring, Q) >= 0.0, axis=-1) for ring in self.rings], axis=0)

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.min([segment_convex_distance(a, b, ring) for ring in self.rings], axis=0)

    # ------------------------------------------------------------------------------------------------- plots
    def draw(self, ax: Axes, extent: float) -> None:
        """A grey polygon."""
        from matplotlib.patches import Polygon as Patch

        ax.add_patch(Patch(self.array, closed=True, color="0.6", zorder=0))
