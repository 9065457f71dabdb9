"""The wall: the closed half-plane behind a line (docs/problems.md, "Obstacles").

Obstacle where ``s(x) = n_hat . x + k <= 0``, ``k = -n_hat . point`` (n_hat points into the free side). FCL: a thick
fcl.Box on the far side of the line (not fcl.Halfspace: ``fcl.distance(Box, Halfspace)`` segfaults in python-fcl
0.7.0.11), deep enough to cover every arm point behind the line; its boundary mesh is the line as a vertical
rectangle. Moves: the point follows the motion law, the normal turns about the point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import fcl
import numpy as np

from fluidbench.world.geometry import wall_clearance
from fluidbench.world.obstacles.base import Checker, FclPart, Plane, pair, quad_mesh, rotate

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fluidbench.world.arm import PlanarArm


@dataclass(frozen=True)
class Wall:
    """The closed half-plane behind a line: obstacle where ``n_hat . x + k <= 0``.

    point: a point on the line, m. normal: points into the free side (any non-zero length).
    """

    point: tuple[float, float]
    normal: tuple[float, float]

    TYPE: ClassVar[str] = "wall"
    FIELDS: ClassVar[tuple[str, ...]] = ("point", "normal")
    KERNEL: ClassVar[str] = "walls"
    GROWS_BY_MOVING: ClassVar[bool] = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", pair("Wall", "point", self.point))
        object.__setattr__(self, "normal", pair("Wall", "normal", self.normal))
        if math.hypot(*self.normal) == 0.0:
            raise ValueError("Wall.normal: must be non-zero")

    @property
    def unit_normal(self) -> np.ndarray:
        """n_hat = normal / |normal| (points into the free side)."""
        return np.asarray(self.normal) / math.hypot(*self.normal)

    @property
    def offset(self) -> float:
        """k = -n_hat . point, m: the base's signed distance from the line (> 0 when the base is on the free side)."""
        n = self.unit_normal
        return float(-(n[0] * self.point[0] + n[1] * self.point[1]))

    @property
    def beta(self) -> float:
        """Direction from the base towards the wall, beta = atan2(-n_y, -n_x), rad."""
        return math.atan2(-self.normal[1], -self.normal[0])

    # ---------------------------------------------------------------------------------------------- the file
    @classmethod
    def parse(cls, ck: Checker, raw: dict, field: str) -> Wall:
        """point (m) and normal (non-zero); the base must lie strictly on the free side."""
        ck.table(raw, field, ("type", *cls.FIELDS, "motion"), required=cls.FIELDS)
        point = ck.vector(raw["point"], f"{field}.point", 2, "x, y in m")
        normal = ck.vector(raw["normal"], f"{field}.normal", 2, "x, y")
        if math.hypot(*normal) < 1e-12:
            ck.fail(f"{field}.normal", "zero normal (it must point into the free side)")
        wall = cls(point=point, normal=normal)
        k = wall.offset + 0.0  # k = -n_hat . point, m: the base's signed distance from the line (+0.0: no -0)
        if k <= 0:
            ck.fail(field, f"the base (origin) is on the obstacle side of the wall or on its line "
                           f"(offset k = -n.point = {k:g} m, must be > 0)")
        return wall

    def to_toml(self) -> dict[str, Any]:
        return {"type": self.TYPE, "point": list(self.point), "normal": list(self.normal)}

    # ------------------------------------------------------------------------------------------------ motion
    @property
    def anchor(self) -> tuple[float, float]:
        return self.point

    def moved(self, dx: float, dy: float, dyaw: float) -> Wall:
        return Wall(point=(self.point[0] + dx, self.point[1] + dy), normal=rotate(*self.normal, dyaw))

    def turn_radius(self, reach: float, drift: float) -> float:
        """|x - p| <= |p| + drift + reach for the points x within reach of the base."""
        return math.hypot(*self.point) + drift + reach

    def base_clearances(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        """-(n(dyaw) . (p + d)): the base's signed distance from the moved line."""
        n = self.unit_normal
        c, s = np.cos(dyaw), np.sin(dyaw)
        nx, ny = c * n[0] - s * n[1], s * n[0] + c * n[1]
        return -(nx * (self.point[0] + dx) + ny * (self.point[1] + dy))

    def approach_speed(self, before: Wall, span: float, reach: float) -> float:
        """The closing speed (the rate at which the offset shrinks, 0 for a receding or sliding wall) plus the
        turn rate x (|p| + reach)."""
        n0, n1 = before.unit_normal, self.unit_normal
        turn = abs(math.atan2(n0[0] * n1[1] - n0[1] * n1[0], float(n0 @ n1))) / span
        return max(0.0, (before.offset - self.offset) / span) + turn * (math.hypot(*self.point) + reach)

    def grown(self, amount: float) -> Wall:
        """The line moved ``amount`` m into the free side."""
        n = self.unit_normal
        return Wall(point=(self.point[0] + amount * n[0], self.point[1] + amount * n[1]), normal=self.normal)

    @property
    def trace_point(self) -> np.ndarray:
        """The line's point nearest the base."""
        n = np.asarray(self.unit_normal, dtype=float)
        p = np.asarray(self.point, dtype=float)
        return p - float(n @ p) * n

    # --------------------------------------------------------------------------------------------------- FCL
    def fcl_frame(self) -> tuple[float, float, float, float, float]:
        """The base's foot point on the line, local x along -n_hat (into the obstacle)."""
        n = self.unit_normal
        foot = -self.offset * n
        return float(foot[0]), float(foot[1]), math.atan2(-n[1], -n[0]), float(-n[0]), float(-n[1])

    def fcl_parts(self, reach: float) -> list[FclPart]:
        """A box ``depth`` deep and ``2 depth`` wide behind the line, depth = 2 (reach + |k|) + 1: arm points have
        s(x) in [k - reach, k + reach], so it covers each of them behind the line for any later offset in
        (0, depth - reach] (docs: Scene.set_obstacles); the line as a vertical rectangle for distances."""
        depth = 2.0 * (reach + abs(self.offset)) + 1.0
        return [FclPart(fcl.Box(depth, 2.0 * depth, 2.0 * depth), quad_mesh(2.0 * depth, 2.0 * depth),
                        local=(0.5 * depth, 0.0, 0.0))]

    def broad_phase(self) -> list[Plane]:
        n = self.unit_normal
        return [Plane(float(n[0]), float(n[1]), self.offset)]

    def repose_error(self, built: Wall) -> str | None:
        return None if self.offset > 0.0 else "the base is not on the wall's free side"

    # ---------------------------------------------------------------------------------------- exact geometry
    def kernel_rows(self, grow_m: float) -> list[list[float]]:
        """(n_x, n_y, k - grow_m): obstacle where n . x + k <= grow_m."""
        n = self.unit_normal
        return [[float(n[0]), float(n[1]), self.offset - grow_m]]

    def clearance(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return wall_clearance(arm, self, Q)

    def overlaps(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return wall_clearance(arm, self, Q) <= 0.0

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The nearer endpoint's signed distance from the line."""
        n = self.unit_normal
        return np.minimum(a @ n + self.offset, b @ n + self.offset)

    # ------------------------------------------------------------------------------------------------- plots
    def draw(self, ax: Axes, extent: float) -> None:
        """A grey half-plane and its line dashed."""
        from matplotlib.patches import Polygon as Patch

        n = self.unit_normal
        p = np.asarray(self.point, float)
        t = np.array([-n[1], n[0]])
        far = 4.0 * extent
        corners = [p + far * t, p - far * t, p - far * t - far * n, p + far * t - far * n]
        ax.add_patch(Patch(corners, closed=True, color="0.75", zorder=0))
        ax.plot(*np.stack([p + far * t, p - far * t]).T, "k--", lw=0.8)
