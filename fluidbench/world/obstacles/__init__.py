"""Obstacle kinds: one module each, one registry (docs/problems.md, "Obstacles"; docs/design.md, adding a kind).

Every kind satisfies :class:`~fluidbench.world.obstacles.base.ObstacleKind` (parsing with one-line errors, FCL
geometry, the exact checker's kernel data, the planar geometry, the motion laws' pose, the plot patch, the
generators' writer); :data:`KINDS` maps a problem file's ``type`` to it. Adding a kind: a module here, its entry in
KINDS, its section in :mod:`fluidbench.world.exact_checker`'s kernel, and a row in docs/problems.md.
"""

from __future__ import annotations

from typing import Union

from fluidbench.world.obstacles.base import ObstacleKind
from fluidbench.world.obstacles.box import Box
from fluidbench.world.obstacles.disk import Disk
from fluidbench.world.obstacles.polygon import Polygon
from fluidbench.world.obstacles.wall import Wall

__all__ = ["Wall", "Box", "Disk", "Polygon", "Obstacle", "ObstacleKind", "KINDS", "kind_names", "describe"]

Obstacle = Union[Wall, Box, Disk, Polygon]
KINDS: dict[str, type] = {kind.TYPE: kind for kind in (Wall, Box, Disk, Polygon)}
"""TOML ``type`` -> the kind's class."""


def kind_names() -> str:
    """The known types for messages: "wall", "box", "disk" or "polygon"."""
    names = [f'"{name}"' for name in KINDS]
    return ", ".join(names[:-1]) + f" or {names[-1]}"


def describe(obstacles: tuple, index: int) -> str:
    """``obstacles[i] (kind)`` for messages."""
    return f"obstacles[{index}] ({obstacles[index].TYPE})"
