"""The disk: a closed disc of a centre and a radius (docs/problems.md, "Obstacles").

FCL: an fcl.Cylinder far taller than the links (so every answer is planar); FCL's GJK distance to a cylinder is
good to ~1e-5 m (measured against the analytic distance, tests/world/test_shapes.py), the planar geometry
(:func:`fluidbench.world.geometry.disk_clearance`) is exact. Moves: the centre follows the motion law (a turn
changes nothing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import fcl
import numpy as np

from fluidbench.world.geometry import _point_segment_distance, disk_clearance
from fluidbench.world.obstacles.base import Checker, Circle, FclPart, finite, pair

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from fluidbench.world.arm import PlanarArm


@dataclass(frozen=True)
class Disk:
    """A closed disc: centre (m) and radius (m, > 0)."""

    center: tuple[float, float]
    radius: float

    TYPE: ClassVar[str] = "disk"
    FIELDS: ClassVar[tuple[str, ...]] = ("center", "radius")
    KERNEL: ClassVar[str] = "disks"
    GROWS_BY_MOVING: ClassVar[bool] = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", pair("Disk", "center", self.center))
        object.__setattr__(self, "radius", finite("Disk", "radius", self.radius))
        if not self.radius > 0.0:
            raise ValueError(f"Disk.radius: must be positive, got {self.radius}")

    # ---------------------------------------------------------------------------------------------- the file
    @classmethod
    def parse(cls, ck: Checker, raw: dict, field: str) -> Disk:
        """center (m) and radius (m, > 0); the base must lie outside."""
        ck.table(raw, field, ("type", *cls.FIELDS, "motion"), required=cls.FIELDS)
        center = ck.vector(raw["center"], f"{field}.center", 2, "x, y in m")
        radius = ck.number(raw["radius"], f"{field}.radius", positive=True)
        if math.hypot(*center) <= radius:
            ck.fail(field, f"the base (origin) is inside or on the disk (|center| = {math.hypot(*center):g} m "
                           f"<= radius {radius:g} m)")
        return cls(center=center, radius=radius)

    def to_toml(self) -> dict[str, Any]:
        return {"type": self.TYPE, "center": list(self.center), "radius": self.radius}

    # ------------------------------------------------------------------------------------------------ motion
    @property
    def anchor(self) -> tuple[float, float]:
        return self.center

    def moved(self, dx: float, dy: float, dyaw: float) -> Disk:
        return Disk(center=(self.center[0] + dx, self.center[1] + dy), radius=self.radius)

    def turn_radius(self, reach: float, drift: float) -> float:
        """The radius (a bound; a turn leaves the disc where it is)."""
        return self.radius

    def base_clearances(self, dx: np.ndarray, dy: np.ndarray, dyaw: np.ndarray) -> np.ndarray:
        return np.hypot(self.center[0] + dx, self.center[1] + dy) - self.radius

    def approach_speed(self, before: Disk, span: float, reach: float) -> float:
        """The centre's speed."""
        return math.hypot(self.center[0] - before.center[0], self.center[1] - before.center[1]) / span

    def grown(self, amount: float) -> Disk:
        """The radius + amount (exactly the amount-neighbourhood)."""
        return Disk(center=self.center, radius=self.radius + amount)

    @property
    def trace_point(self) -> np.ndarray:
        return np.asarray(self.center, dtype=float)

    # --------------------------------------------------------------------------------------------------- FCL
    def fcl_frame(self) -> tuple[float, float, float, float, float]:
        return self.center[0], self.center[1], 0.0, 1.0, 0.0

    def fcl_parts(self, reach: float) -> list[FclPart]:
        """A cylinder 2 (reach + radius) + 1 m tall (deeper than any planar penetration)."""
        cylinder = fcl.Cylinder(self.radius, 2.0 * (reach + self.radius) + 1.0)
        return [FclPart(cylinder, cylinder)]

    def broad_phase(self) -> list[Circle]:
        return [Circle(self.center[0], self.center[1], self.radius)]

    def repose_error(self, built: Disk) -> str | None:
        return None if self.radius == built.radius else f"a disk keeps its radius {built.radius}"

    # ---------------------------------------------------------------------------------------- exact geometry
    def kernel_rows(self, grow_m: float) -> list[list[float]]:
        """(c_x, c_y, radius + grow_m): exactly the grow_m-neighbourhood."""
        return [[self.center[0], self.center[1], self.radius + grow_m]]

    def clearance(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return disk_clearance(arm, self.center, self.radius, Q)

    def overlaps(self, arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
        return disk_clearance(arm, self.center, self.radius, Q) <= 0.0

    def segment_distance(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The centre's distance from the segment minus the radius."""
        return _point_segment_distance(np.asarray(self.center, dtype=float), a, b) - self.radius

    # ------------------------------------------------------------------------------------------------- plots
    def draw(self, ax: Axes, extent: float) -> None:
        """A grey disc."""
        from matplotlib.patches import Circle as Patch

        ax.add_patch(Patch(self.center, self.radius, color="0.6", zorder=0))
