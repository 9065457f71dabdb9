"""The obstacle protocol (what one kind of obstacle provides) and the helpers the kinds share.

A kind is one module of this package holding one frozen dataclass that satisfies :class:`ObstacleKind`; the
registry (:data:`fluidbench.world.obstacles.KINDS`) maps its TOML ``type`` to it. Everything else in the suite -- the
loader, the FCL scene, the exact checker, the planar geometry, the motion laws, the plots and the generators' writer
-- talks to obstacles only through this protocol. Lengths m, angles rad, times s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

import fcl
import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fluidbench.world.arm import PlanarArm

__all__ = ["ObstacleKind", "FclPart", "Plane", "Circle", "Checker", "finite", "pair", "quat_z", "rotate",
           "box_mesh", "quad_mesh", "prism", "prism_sides"]


@dataclass(frozen=True)
class FclPart:
    """One FCL body of an obstacle, in the obstacle's local frame (:meth:`ObstacleKind.fcl_frame`).

    collision: the solid the validity checks and the penetration depth use; boundary: the surface facing the arm
    that the distance of separated pairs uses (a triangle mesh where FCL's GJK distance is not exact);
    local, boundary_local: the two bodies' poses in the obstacle frame, (x m, y m, yaw rad)."""

    collision: Any
    boundary: Any
    local: tuple[float, float, float] = (0.0, 0.0, 0.0)
    boundary_local: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Plane:
    """Broad-phase bound of an unbounded part: the obstacle lies where n . x + k <= 0 (n unit, m)."""

    nx: float
    ny: float
    k: float


@dataclass(frozen=True)
class Circle:
    """Broad-phase bound of a bounded part: it lies within radius (m) of (cx, cy)."""

    cx: float
    cy: float
    radius: float


class Checker(Protocol):
    """The loader's validator (fluidbench.world.problem): each method raises the file's one-line ProblemError."""

    def fail(self, field: str, reason: str) -> None: ...
    def table(self, v: Any, field: str, allowed: Sequence[str], required: Sequence[str] = ()) -> dict: ...
    def number(self, v: Any, field: str, positive: bool = False) -> float: ...
    def vector(self, v: Any, field: str, n: int | None, what: str, positive: bool = False) -> tuple[float, ...]: ...


@runtime_checkable
class ObstacleKind(Protocol):
    """What every obstacle kind provides (docs/problems.md, "Obstacles"; docs/design.md shows how to add one).

    Class attributes: TYPE (the TOML ``type``), FIELDS (the TOML fields besides ``motion``), KERNEL (its section
    of the exact checker's packed world), GROWS_BY_MOVING (growing it is a pose change, so the scene can re-pose it
    grown instead of rebuilding it: true for walls only).
    """

    TYPE: ClassVar[str]
    FIELDS: ClassVar[tuple[str, ...]]
    KERNEL: ClassVar[str]
    GROWS_BY_MOVING: ClassVar[bool]

    # ---- the problem file
    @classmethod
    def parse(cls, ck: Checker, raw: dict, field: str) -> ObstacleKind:
        """The obstacle of a TOML table (``type`` already read), every bad input a one-line error through ck,
        the base (origin) inside or on it included."""

    def to_toml(self) -> dict[str, Any]:
        """The TOML table of the obstacle (``type`` first): what the generators write, parse() reads back."""

    # ---- motion (fluidbench.world.motion)
    @property
    def anchor(self) -> tuple[float, float]:
        """The point a motion law moves, m (box and disk: centre, wall: its point, polygon: its centroid)."""

    def moved(self, dx: float, dy: float, dyaw: float) -> ObstacleKind:
        """The obstacle with its anchor moved by (dx, dy) m and turned by dyaw rad about the anchor."""

    def turn_radius(self, reach: float, drift: float) -> float:
        """Bound on |x - anchor| (m) over the obstacle points x the arm can touch (points within ``reach`` m of the
        base), the anchor having moved up to ``drift`` m: what a turn at rate omega moves them by, x omega."""

    def base_clearances(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        """Signed distance (m; > 0 outside, <= 0 covered) of the base from the obstacle moved by each (dx, dy, dyaw)."""

    def approach_speed(self, before: ObstacleKind, span: float, reach: float) -> float:
        """How fast (m/s) the obstacle may come towards the arm, estimated from its pose ``span`` s before."""

    def grown(self, amount: float) -> ObstacleKind | None:
        """The obstacle grown so that it covers every point within ``amount`` m of it (a superset), or None when
        the kind has no such growth (the obstacle is then taken as seen)."""

    @property
    def trace_point(self) -> np.ndarray:
        """The point a plot of a moving obstacle follows, m."""

    # ---- FCL (fluidbench.world.scene)
    def fcl_frame(self) -> tuple[float, float, float, float, float]:
        """The pose of the obstacle's local frame in the world: (x m, y m, yaw rad, cos yaw, sin yaw), the unit
        direction given by the kind itself (a wall's is exactly -n_hat)."""

    def fcl_parts(self, reach: float) -> list[FclPart]:
        """The FCL bodies (local frame), sized to cover whatever an arm of ``reach`` m can touch."""

    def broad_phase(self) -> list[Plane | Circle]:
        """A bound of each FCL part at the current pose (world frame), in the order of fcl_parts."""

    def repose_error(self, built: ObstacleKind) -> str | None:
        """Why the FCL parts built for ``built`` cannot take this pose (a different shape), or None."""

    # ---- the exact planar geometry (fluidbench.world.geometry, .exact_checker, .witness)
    def kernel_rows(self, grow_m: float) -> list[list[float]]:
        """The obstacle's rows of the exact checker's packed world (its KERNEL section), grown by grow_m m."""

    def clearance(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        """Signed clearance of each link rectangle, m, shape (..., dof) for Q (..., dof): the distance when apart,
        minus a penetration depth when overlapping (docs/problems.md)."""

    def overlaps(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        """Whether each link rectangle touches or overlaps the obstacle: bool (..., dof)."""

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A lower bound on the distance (m; <= 0 if they meet) between segments a -> b (arrays (..., 2)) and the
        obstacle, shape (...)."""

    # ---- plots
    def draw(self, ax: Axes, extent: float) -> None:
        """Draw the obstacle (what lies within ``extent`` m of the base) on matplotlib axes."""


# --------------------------------------------------------------------------------------------- shared helpers
def finite(owner: str, field: str, value: object) -> float:
    """value as a finite float, else ValueError naming owner.field."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{field}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{owner}.{field}: must be finite, got {value!r}")
    return x


def pair(owner: str, field: str, value: object) -> tuple[float, float]:
    """value as 2 finite floats, else ValueError naming owner.field."""
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise ValueError(f"{owner}.{field}: expected 2 numbers, got {value!r}") from None
    if len(items) != 2:
        raise ValueError(f"{owner}.{field}: expected 2 numbers, got {len(items)}")
    return (finite(owner, field, items[0]), finite(owner, field, items[1]))


def quat_z(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +z."""
    return (math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle))


def rotate(x: float, y: float, angle: float) -> tuple[float, float]:
    """(x, y) turned by angle (rad) about the origin."""
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


# Triangles of the 4 side faces (normals in the xy-plane) of a box whose 8 vertices are ordered by (x, y, z) signs:
# index = 4 * (x > 0) + 2 * (y > 0) + (z > 0).
_SIDE_TRIANGLES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6]]
)
_CAP_TRIANGLES = np.array([[0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])


def _mesh(vertices: np.ndarray, triangles: np.ndarray) -> fcl.BVHModel:
    mesh = fcl.BVHModel()
    mesh.beginModel(len(triangles), len(vertices))
    mesh.addSubModel(vertices, triangles)
    mesh.endModel()
    return mesh


def box_mesh(sx: float, sy: float, sz: float, caps: bool = True) -> fcl.BVHModel:
    """A triangle mesh of an axis-aligned box centred at the origin (side lengths, m); side faces only if not caps."""
    v = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (-sz / 2, sz / 2)])
    return _mesh(v, np.vstack([_SIDE_TRIANGLES, _CAP_TRIANGLES]) if caps else _SIDE_TRIANGLES)


def quad_mesh(length: float, height: float) -> fcl.BVHModel:
    """A rectangle in the local yz-plane (x = 0), centred at the origin: the boundary face of a wall."""
    y, z = 0.5 * length, 0.5 * height
    v = np.array([[0.0, -y, -z], [0.0, y, -z], [0.0, y, z], [0.0, -y, z]])
    return _mesh(v, np.array([[0, 1, 2], [0, 2, 3]]))


def _prism_vertices(ring: np.ndarray, height: float) -> np.ndarray:
    m = len(ring)
    return np.vstack([np.c_[ring, np.full(m, -0.5 * height)], np.c_[ring, np.full(m, 0.5 * height)]])


def prism(ring: np.ndarray, height: float) -> fcl.Convex:
    """The fcl.Convex prism over a convex counter-clockwise ring of points (m, shape (m, 2)), ``height`` m tall,
    centred on z = 0: vertices bottom ring then top ring; faces as FCL wants them (count, indices...) with
    outward normals by the right-hand rule."""
    m = len(ring)
    faces = [m, *range(m - 1, -1, -1), m, *range(m, 2 * m)]  # bottom (seen from below: clockwise), top
    for i in range(m):
        j = (i + 1) % m
        faces += [4, i, j, m + j, m + i]
    return fcl.Convex(_prism_vertices(ring, height), m + 2, np.asarray(faces, dtype=np.int64))


def prism_sides(ring: np.ndarray, height: float) -> fcl.BVHModel:
    """A triangle mesh of the side faces of the prism of :func:`prism` (its boundary facing a planar arm)."""
    m = len(ring)
    tris = []
    for i in range(m):
        j = (i + 1) % m
        tris += [[i, j, m + j], [i, m + j, m + i]]
    return _mesh(_prism_vertices(ring, height), np.asarray(tris))
