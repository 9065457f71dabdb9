"""How much planning a query takes: its tier (docs/problems.md, "Witnesses and tiers"), computed, never hand-set.

`trivial`: the straight C-space segment start -> goal (the shortest arc on wrapped joints) is collision-free at
the strict resolution, so a planner that only tries the straight line solves it. Otherwise the tier follows from
the query's witness (a valid path found by a reference planner and shortened, docs/problems.md) by one rule,
:func:`tier_of`, on its detour ratio = witness length / straight distance (C-space, rad / rad): how far a
planner must leave the straight line. Angles rad.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import numpy as np

from fluidbench.world.scene import Scene
from fluidbench.world.witness import first_collision, wrapped_difference


class Tier(enum.StrEnum):
    """A query's difficulty tier (the `tier` field and column)."""

    TRIVIAL = "trivial"
    EASY = "easy"
    MEDIUM = "medium"
    HARD = "hard"


TIERS: tuple[str, ...] = tuple(t.value for t in Tier)
"""The tier names, easiest first."""

EASY_MAX_DETOUR = 1.03
"""A non-trivial query whose witness is at most this many times the straight distance is `easy`."""
MEDIUM_MAX_DETOUR = 1.11
"""... at most this many times: `medium`; longer: `hard`. Both thresholds are the terciles of the detour ratios of
the non-trivial queries of the committed walls, boxes, narrow and mixed families pooled (1.0285 and 1.1110 over 780
queries), rounded (docs/problems.md)."""


def tier_of(straight_valid: bool, detour: float) -> Tier:
    """The tier rule: `trivial` when the straight segment is valid at the strict resolution; else by the witness's
    detour ratio (>= 1): `easy` up to EASY_MAX_DETOUR, `medium` up to MEDIUM_MAX_DETOUR, `hard` beyond."""
    if straight_valid:
        return Tier.TRIVIAL
    if detour <= EASY_MAX_DETOUR:
        return Tier.EASY
    if detour <= MEDIUM_MAX_DETOUR:
        return Tier.MEDIUM
    return Tier.HARD


def straight_end(start: np.ndarray, goal: np.ndarray, wrap: Sequence[bool]) -> np.ndarray:
    """The end of the straight segment from start to goal, rad: the goal, or on wrapped joints its 2 pi-equivalent
    nearest the start (the shortest arc, as OMPL's SO(2) interpolates)."""
    end = np.array(goal, dtype=float)
    cols = np.flatnonzero(np.asarray(wrap, dtype=bool))
    end[cols] = np.asarray(start, dtype=float)[cols] + wrapped_difference(start, goal, wrap)[cols]
    return end


def straight_valid(scene: Scene, start: np.ndarray, goal: np.ndarray, wrap: Sequence[bool], resolution: float) -> bool:
    """Whether the straight segment start -> goal is collision-free at ``resolution`` (rad; FCL's verdict)."""
    return first_collision(scene, np.array([start, straight_end(start, goal, wrap)]), resolution) is None


def detour_ratio(witness: np.ndarray, start: np.ndarray, goal: np.ndarray, wrap: Sequence[bool]) -> float:
    """Length of the witness (sum of its segments, rad) / the straight distance |goal - start| (rad, shortest
    differences on wrapped joints); 1.0 when start and goal coincide."""
    length = float(np.sum(np.linalg.norm(np.diff(np.asarray(witness, dtype=float), axis=0), axis=1)))
    distance = float(np.linalg.norm(wrapped_difference(start, goal, wrap)))
    return length / distance if distance > 0 else 1.0


def query_tier(scene: Scene, start: np.ndarray, goal: np.ndarray, witness: np.ndarray, wrap: Sequence[bool],
               resolution: float) -> Tier:
    """The tier of a query with a valid witness, the straight segment checked at ``resolution`` (rad: the strict
    resolution)."""
    return tier_of(straight_valid(scene, start, goal, wrap, resolution), detour_ratio(witness, start, goal, wrap))
