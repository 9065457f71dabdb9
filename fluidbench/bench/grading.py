"""The strict re-check: every returned path is graded by the harness, never by the planner.

:func:`recheck`: the states FCL would check (every segment interpolated at the strict resolution, exactly
:meth:`fluidbench.world.scene.Scene.first_invalid`'s states) are screened with the exact planar clearance of
:mod:`fluidbench.world.geometry` (:func:`screen_clearance`: the same formulas, walls in a compiled loop); every state whose
clearance is below ``band_m`` (1e-4 m: 100x the band in which geometry and FCL are tested to agree) or not finite goes
to FCL, in path order, and FCL's verdict is final. Same states, verdicts and messages as :func:`recheck_fcl`, the plain
FCL-only re-check it is tested against, at ~1/20 of its cost (1.5 ms instead of 35 ms for an RRTConnect path of the
paper query: ~8600 states).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from fluidbench.bench.jobs import RECHECK_BAND_M
from fluidbench.world.geometry import box_clearance
from fluidbench.world.problem import Problem, Query
from fluidbench.world.scene import Wall

ENDPOINT_TOL_RAD = 1e-6
_RECHECK_CHUNK = 20_000


def _preconditions(problem: Problem, query: Query, path: np.ndarray | None) -> str:
    """Why the path fails the checks before collision (present, finite, endpoints, joint bounds), or ''."""
    if path is None or len(path) == 0:
        return "no path"
    if not np.all(np.isfinite(path)):  # before any comparison: NaN compares False with every tolerance
        return "path has a non-finite waypoint"
    if np.max(np.abs(path[0] - query.start)) > ENDPOINT_TOL_RAD:
        return "path does not start at the start"
    if np.max(np.abs(path[-1] - query.goal)) > ENDPOINT_TOL_RAD:
        return "path does not end at the goal"
    bounds = problem.bounds
    if np.any(path < bounds.lower - ENDPOINT_TOL_RAD) or np.any(path > bounds.upper + ENDPOINT_TOL_RAD):
        return "path leaves the joint bounds"
    return ""


def _collision_message(segment: int) -> str:
    return f"collision on segment {segment} at the strict resolution"


def recheck_fcl(problem: Problem, query: Query, path: np.ndarray, strict_factor: float) -> tuple[bool, str]:
    """Strict re-check with FCL on every state: endpoints, bounds, collisions every resolution_rad / strict_factor."""
    path = None if path is None else np.asarray(path, dtype=float)
    reason = _preconditions(problem, query, path)
    if reason:
        return False, reason
    bad = problem.scene.first_invalid(path, problem.resolution_rad / strict_factor)
    return (True, "") if bad is None else (False, _collision_message(bad))


def strict_states(path: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The states Scene.first_invalid checks at ``resolution`` (rad), in order, and the segment of each.

    path[0] first (segment 0), then for each segment i the states a + (j/n)(b - a), j = 1..n, n = ceil(|b - a|_inf /
    resolution), b exactly: bit for bit the states of :meth:`fluidbench.world.scene.Scene.first_invalid` (finite paths).
    """
    p = np.asarray(path, dtype=float)
    a, dq = p[:-1], np.diff(p, axis=0)
    n = np.ceil(np.max(np.abs(dq), axis=1) / resolution).astype(np.int64) if len(dq) else np.zeros(0, np.int64)
    total = int(n.sum())
    segment = np.repeat(np.arange(len(dq)), n)
    first = np.cumsum(n) - n  # index of each segment's first state
    j = (np.arange(total) - first[segment] + 1).astype(float)
    t = j / n[segment]
    states = a[segment] + t[:, None] * dq[segment]
    ends = np.cumsum(n)[n > 0] - 1
    states[ends] = p[1:][n > 0]
    return np.vstack([p[:1], states]), np.concatenate([[0], segment])


def recheck(
    problem: Problem, query: Query, path: np.ndarray, strict_factor: float, band_m: float = RECHECK_BAND_M
) -> tuple[bool, str]:
    """Strict re-check: endpoints, bounds, collisions every resolution_rad / strict_factor; FCL judges near contact.

    Same states, same verdicts and messages as :func:`recheck_fcl`; states whose exact planar clearance
    (:func:`screen_clearance` = :func:`fluidbench.world.geometry.clearance`) is >= band_m are not handed to FCL (geometry and FCL are tested to agree
    outside a 1e-6 m band). Non-finite paths are rejected by the preconditions.
    """
    path = None if path is None else np.asarray(path, dtype=float)
    reason = _preconditions(problem, query, path)
    if reason:
        return False, reason
    if not problem.obstacles:
        return True, ""
    states, segment = strict_states(path, problem.resolution_rad / strict_factor)
    scene = problem.scene
    for lo in range(0, len(states), _RECHECK_CHUNK):
        chunk = states[lo: lo + _RECHECK_CHUNK]
        near = np.flatnonzero(~(screen_clearance(problem, chunk) >= band_m))
        for i in near:
            if not scene.is_valid(chunk[i].tolist()):
                return False, _collision_message(int(segment[lo + i]))
    return True, ""


def screen_clearance(problem: Problem, Q: np.ndarray) -> np.ndarray:
    """Exact planar signed clearance of the arm (m) at states Q (n, dof): :func:`fluidbench.world.geometry.clearance`.

    Walls: the same formula as geometry.wall_clearance (min over a link's corners of the line's signed distance),
    in a compiled loop (~10x faster than numpy for the few thousand states of a path); boxes: geometry.box_clearance.
    +inf without obstacles.
    """
    arm = problem.arm
    Q = np.ascontiguousarray(Q, dtype=float)
    out = np.full(len(Q), np.inf)
    walls = [o for o in problem.obstacles if isinstance(o, Wall)]
    if walls:
        normals = np.array([w.unit_normal for w in walls], dtype=float)
        offsets = np.array([w.offset for w in walls], dtype=float)
        _wall_clearance_min(Q, np.asarray(arm.links, dtype=float), float(arm.width), normals, offsets, out)
    for box in problem.obstacles:
        if not isinstance(box, Wall):
            out = np.minimum(out, box_clearance(arm, box, Q).min(axis=-1))
    return out


@numba.njit(cache=True, nogil=True)
def _wall_clearance_min(Q, links, width, normals, offsets, out):  # pragma: no cover - compiled
    """out[i] = min(out[i], min over links j and walls w of wall w's clearance of link j at state Q[i]), m."""
    for i in range(Q.shape[0]):
        x = 0.0
        y = 0.0
        best = out[i]
        for j in range(Q.shape[1]):
            c = math.cos(Q[i, j])
            s = math.sin(Q[i, j])
            hx = 0.5 * links[j] * c
            hy = 0.5 * links[j] * s
            cx = x + hx  # link centre
            cy = y + hy
            x = cx + hx  # next joint
            y = cy + hy
            for w in range(normals.shape[0]):
                nx = normals[w, 0]
                ny = normals[w, 1]
                v = (nx * cx + ny * cy + offsets[w] - 0.5 * links[j] * abs(nx * c + ny * s)
                     - 0.5 * width * abs(ny * c - nx * s))
                if v < best:
                    best = v
        out[i] = best
