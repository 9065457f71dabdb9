"""Paths judged at the strict resolution, as the harness judges a planner's path: the check of a query's `witness`
(docs/problems.md, "Witnesses and tiers") and of its straight segment.

:func:`first_collision` gives the verdict of :meth:`fluidbench.world.scene.Scene.first_invalid` (FCL on the states
every ``resolution`` rad, max-norm, along each segment) at a fraction of its cost: a state that is free with every
obstacle grown by SCREEN_BAND_M (the compiled planar geometry, :mod:`fluidbench.world.exact_checker`) is clear by
more than that band and skips FCL; every other state goes to FCL, whose verdict is final. Loading a family file
checks every witness this way (~1 ms a witness instead of ~25 ms). Angles rad, lengths m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fluidbench.world.scene import Scene

STRICT_FACTOR = 10
"""The strict resolution is the problem's resolution_rad / STRICT_FACTOR (the harness's default re-check)."""
SCREEN_BAND_M = 1e-4
"""States clear of every obstacle by more than this (m, 100x the band in which the planar geometry and FCL are
tested to agree) are not handed to FCL."""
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


def first_collision(scene: Scene, path: np.ndarray, resolution: float) -> int | None:
    """The first segment of ``path`` (n, dof; rad) with a state in collision at ``resolution`` (rad), 0 also for a
    start in collision, else None: Scene.first_invalid's verdict, FCL judging every state near contact.
    Obstacles the compiled geometry does not know are judged by FCL on every state. Counts no checks."""
    from fluidbench.world.exact_checker import pack_world, states_free  # numba: loaded only where a path is judged

    states, segment = segment_states(path, resolution)
    try:
        grown = pack_world(scene.arm, scene.obstacles, grow_m=SCREEN_BAND_M)
    except ValueError:  # an obstacle kind without compiled geometry: FCL judges every state
        near = np.arange(len(states))
    else:
        free = np.empty(len(states), dtype=np.bool_)
        states_free(states, grown, free)
        near = np.flatnonzero(~free)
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
