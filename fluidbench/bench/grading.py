"""The strict re-check: every returned path is graded by the harness, never by the planner.

:func:`recheck`: the states FCL would check (every segment interpolated at the strict resolution, exactly
:meth:`fluidbench.world.scene.Scene.first_invalid`'s states) are screened in one compiled call: a state that is free
with every obstacle grown by ``band_m`` (1e-4 m: 100x the band in which the exact planar geometry and FCL are tested
to agree) is clear by more than band_m and skips FCL; every other state goes to FCL, in path order, and FCL's
verdict is final. Same states, verdicts and messages as :func:`recheck_fcl`, the plain FCL-only re-check it is tested
against, at a fraction of its cost (``python -m fluidbench.studies.overhead``).
"""

from __future__ import annotations

import numpy as np

from fluidbench.bench.jobs import RECHECK_BAND_M
from fluidbench.world.exact_checker import pack_world, states_free
from fluidbench.world.problem import Problem, Query

ENDPOINT_TOL_RAD = 1e-6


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

    Same states, same verdicts and messages as :func:`recheck_fcl`. The screen: a state free in the world with every
    obstacle grown by band_m (:func:`fluidbench.world.exact_checker.states_free`, compiled) has exact planar
    clearance > band_m and is not handed to FCL (geometry and FCL are tested to agree outside a 1e-6 m band); every
    other state is, in path order, and FCL's verdict is final. Non-finite paths are rejected by the preconditions.
    """
    path = None if path is None else np.asarray(path, dtype=float)
    reason = _preconditions(problem, query, path)
    if reason:
        return False, reason
    if not problem.obstacles:
        return True, ""
    states, segment = strict_states(path, problem.resolution_rad / strict_factor)
    scene = problem.scene
    grown = pack_world(problem.arm, problem.obstacles, grow_m=band_m)
    free = np.empty(len(states), dtype=np.bool_)
    states_free(states, grown, free)
    for i in np.flatnonzero(~free):
        if not scene.is_valid(states[i].tolist()):
            return False, _collision_message(int(segment[i]))
    return True, ""
