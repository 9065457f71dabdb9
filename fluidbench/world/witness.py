"""Paths judged at the strict resolution, as the harness judges a planner's path: the check of a query's `witness`
(docs/problems.md, "Witnesses and tiers") and of its straight segment.

:func:`first_collision` gives the verdict of :meth:`fluidbench.world.scene.Scene.first_invalid` (FCL on the states
every ``resolution`` rad, max-norm, along each segment) at a fraction of its cost: a state whose planar clearance is
certainly above SCREEN_BAND_M (:func:`clearance_bound`, a vectorised lower bound) skips FCL; every other state goes to
FCL, whose verdict is final. Loading a family file checks every witness this way. Angles rad, lengths m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fluidbench.world.arm import PlanarArm
from fluidbench.world.obstacles import Obstacle
from fluidbench.world.scene import Scene

STRICT_FACTOR = 10
"""The strict resolution is the problem's resolution_rad / STRICT_FACTOR (the harness's default re-check)."""
SCREEN_BAND_M = 1e-4
"""States certainly clear of every obstacle by more than this (m, 100x the band in which the planar geometry and FCL
are tested to agree) are not handed to FCL."""
SCREEN_BLOCK = 16
"""States cleared together by their middle one (:func:`_near_states`)."""
ENDPOINT_TOL_RAD = 1e-9
"""A witness starts at the start and ends at the goal within this, rad (max-norm; modulo 2 pi on wrapped joints)."""


def wrapped_difference(a: np.ndarray, b: np.ndarray, wrap: Sequence[bool]) -> np.ndarray:
    """b - a, rad, with the shortest angular difference, in [-pi, pi), on wrapped (continuous) joints."""
    d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
    cols = np.flatnonzero(np.asarray(wrap, dtype=bool))
    d[..., cols] = (d[..., cols] + math.pi) % (2.0 * math.pi) - math.pi
    return d


def segment_states(path: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The states Scene.first_invalid checks along ``path`` (n, dof) at ``resolution`` (rad), in order, and the
    segment of each: path[0] (segment 0), then per segment i the states a + (j/m)(b - a), j = 1..m,
    m = ceil(|b - a|_inf / resolution), b exactly."""
    p = np.asarray(path, dtype=float)
    a, dq = p[:-1], np.diff(p, axis=0)
    m = np.ceil(np.max(np.abs(dq), axis=1) / resolution).astype(np.int64) if len(dq) else np.zeros(0, np.int64)
    segment = np.repeat(np.arange(len(dq)), m)
    first = np.cumsum(m) - m
    t = (np.arange(int(m.sum())) - first[segment] + 1) / m[segment]
    states = a[segment] + t[:, None] * dq[segment]
    states[np.cumsum(m)[m > 0] - 1] = p[1:][m > 0]
    return np.vstack([p[:1], states]), np.concatenate([[0], segment])


def clearance_bound(arm: PlanarArm, obstacles: Sequence[Obstacle], states: np.ndarray) -> np.ndarray:
    """A lower bound on the arm's clearance (m) at each of ``states`` (n, dof; rad), shape (n,), for positive
    clearances (<= 0 where the arm touches an obstacle): per link, the distance of its centre segment to each
    obstacle (its kind's ``segment_distance``) minus half the link width (the link rectangle lies within that
    distance of its segment). Walls: the nearer endpoint's signed distance. Boxes and convex pieces: 0 where the
    separating-axis test finds the segment and the shape overlapping, else the distance between the two convex
    shapes, attained at a vertex of one of them. Disks: the centre's distance minus the radius. +inf without
    obstacles."""
    joints = arm.joint_positions(states)  # (n, dof + 1, 2)
    out = np.full(len(states), np.inf)
    for ob in obstacles:
        d = ob.segment_distance(joints[:, :-1], joints[:, 1:])
        out = np.minimum(out, d.min(axis=-1) - 0.5 * arm.width)
    return out


def _near_states(scene: Scene, states: np.ndarray, resolution: float) -> np.ndarray:
    """Indices of the states (consecutive ones at most ``resolution`` rad apart, max-norm) that the screen does not
    clear. Blocks of SCREEN_BLOCK states are cleared by their middle state first: clearance is Lipschitz in the
    joint angles, no point of the arm moving more than (reach + width / 2) x the max-norm change, so a block whose
    middle state's bound exceeds SCREEN_BAND_M by that much over half a block is clear; the states of the other
    blocks are screened one by one."""
    block = np.arange(len(states)) // SCREEN_BLOCK
    middles = np.minimum(np.arange(block[-1] + 1) * SCREEN_BLOCK + SCREEN_BLOCK // 2, len(states) - 1)
    margin = (scene.arm.reach + scene.arm.width / 2) * (SCREEN_BLOCK // 2 + 1) * resolution
    open_blocks = clearance_bound(scene.arm, scene.obstacles, states[middles]) <= SCREEN_BAND_M + margin
    candidates = np.flatnonzero(open_blocks[block])
    return candidates[clearance_bound(scene.arm, scene.obstacles, states[candidates]) <= SCREEN_BAND_M]


def first_collision(scene: Scene, path: np.ndarray, resolution: float) -> int | None:
    """The first segment of ``path`` (n, dof; rad) with a state in collision at ``resolution`` (rad), 0 also for a
    start in collision, else None: Scene.first_invalid's verdict, FCL judging every state the screen
    (:func:`clearance_bound` > SCREEN_BAND_M) does not clear. Counts no checks."""
    states, segment = segment_states(path, resolution)
    near = _near_states(scene, states, resolution)
    checks = scene.checks
    try:
        bad = next((int(segment[i]) for i in near if not scene.is_valid(states[i])), None)
    finally:
        scene.checks = checks
    return bad


def witness_error(path: np.ndarray, start: np.ndarray, goal: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  wrap: Sequence[bool], scene: Scene, resolution: float) -> tuple[str, str] | None:
    """Why ``path`` (n >= 2, dof; rad) is not a witness of the query start -> goal, as (where, reason) with where
    "" (the whole path) or "[i][j]" (waypoint i, joint j), else None: every waypoint inside the bounds on joints
    that do not wrap, start and end within ENDPOINT_TOL_RAD of start and goal (modulo 2 pi on wrapped joints), and
    collision-free at ``resolution`` (rad; FCL's verdict, :func:`first_collision`)."""
    for i, q in enumerate(path):
        for j, x in enumerate(q):
            if not wrap[j] and not lower[j] <= x <= upper[j]:
                return f"[{i}][{j}]", f"{x} rad is outside the bounds [{lower[j]}, {upper[j]}]"
    for verb, index, target, name in (("start", 0, start, "the start"), ("end", -1, goal, "the goal")):
        off = float(np.max(np.abs(wrapped_difference(target, path[index], wrap))))
        if not off <= ENDPOINT_TOL_RAD:
            return "", f"does not {verb} at {name} (off by {off:.3g} rad)"
    bad = first_collision(scene, path, resolution)
    if bad is not None:
        return "", (f"collides with an obstacle on segment {bad} (waypoints {bad} -> {bad + 1}) at the strict "
                    f"resolution {resolution:g} rad")
    return None
