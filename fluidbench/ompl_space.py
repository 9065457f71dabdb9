"""OMPL's view of a Problem: the SpaceInformation, array <-> state conversion, paths, and the shared PathSimplifier.

Owns the one place where a Problem becomes an ``ompl.base.SpaceInformation`` (so every OMPL planner, and the harness's
simplification stage, sees the same space, validity checker and motion resolution).

State space (DESIGN §4):
- no continuous joint: ``RealVectorStateSpace(dof)`` with the problem's bounds; OMPL's distance is the Euclidean norm
  in radians, the same as :func:`fluidbench.metrics.path_length`.
- any continuous joint (``bounds.wrap``): a compound with one subspace per joint, ``SO2StateSpace`` for a wrapped
  joint and ``RealVectorStateSpace(1)`` for the others, weights 1. OMPL's compound distance is the weighted SUM of
  the subspace distances, so with a wrapped joint OMPL plans (and its objective measures) the L1 length
  sum_i |d theta_i| (shortest angular difference on wrapped joints), not the Euclidean length the metrics report.

Motion validity: OMPL's DiscreteMotionValidator checks a segment s1 -> s2 at the states s1 + (j/n)(s2 - s1),
j = 1..n (s1 is assumed valid), with n = validSegmentCount(s1, s2) = ceil(d(s1, s2) / L), L = the space's longest
valid segment = fraction * maximum extent. We set fraction = resolution / extent so L = resolution (rad):
- R^n: n = ceil(|dq|_2 / resolution): Euclidean spacing <= resolution, which is at least as dense as the Scene's
  own max-norm rule (``Scene.motion_valid``: n = ceil(|dq|_inf / resolution)); up to sqrt(dof) times more states.
- compound: each joint's subspace gets L = resolution and the compound's count is the max over subspaces, so
  n = ceil(|dq|_inf / resolution): exactly the Scene's rule.

Every validity check goes through ``problem.scene.is_valid`` (it counts the checks the harness reports).
OMPL's console output is silenced on import (``ompl.util.setLogLevel(LOG_NONE)``); see :func:`set_ompl_log_level`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

if TYPE_CHECKING:
    from fluidbench.problem import Problem, Query

__all__ = [
    "set_ompl_log_level",
    "make_space_information",
    "wrap_flags",
    "array_to_state",
    "state_to_array",
    "to_path_geometric",
    "from_path_geometric",
    "unwrap_path",
    "path_length_objective",
    "make_problem_definition",
    "simplify_path",
]

TWO_PI = 2.0 * math.pi


def set_ompl_log_level(level: ou.LogLevel = ou.LOG_NONE) -> None:
    """Set OMPL's console log level (default: silent). OMPL logs an ERROR on every re-seed, hence silent."""
    ou.setLogLevel(level)


set_ompl_log_level()


# ------------------------------------------------------------------------------------------------ the space
def _wrap_angle(x: float) -> float:
    """x mapped into [-pi, pi], rad (an OMPL SO2 state's range); values already in it are kept bit for bit."""
    return x if -math.pi <= x <= math.pi else (x + math.pi) % TWO_PI - math.pi


def make_space_information(problem: Problem, resolution_rad: float | None = None) -> ob.SpaceInformation:
    """The SpaceInformation of a problem, set up: bounds, ``problem.scene.is_valid`` as validity checker and the
    discrete motion validator at ``resolution_rad`` (default ``problem.resolution_rad``), see the module doc.
    """
    res = float(problem.resolution_rad if resolution_rad is None else resolution_rad)
    if not (math.isfinite(res) and res > 0.0):
        raise ValueError(f"resolution_rad must be finite and positive, got {resolution_rad!r}")
    bounds = problem.bounds
    dof = bounds.dof
    scene = problem.scene
    if not any(bounds.wrap):
        space = ob.RealVectorStateSpace(dof)
        rv = ob.RealVectorBounds(dof)
        for i in range(dof):
            rv.setLow(i, float(bounds.lower[i]))
            rv.setHigh(i, float(bounds.upper[i]))
        space.setBounds(rv)
        si = ob.SpaceInformation(space)
        # Scene.is_valid indexes q[0..dof-1]: an OMPL RealVectorStateType works as is (no conversion per check)
        si.setStateValidityChecker(scene.is_valid)
        space.setLongestValidSegmentFraction(res / space.getMaximumExtent())
    else:
        space = ob.CompoundStateSpace()
        subspaces = []
        for i in range(dof):
            if bounds.wrap[i]:
                sub = ob.SO2StateSpace()
            else:
                sub = ob.RealVectorStateSpace(1)
                sub.setBounds(float(bounds.lower[i]), float(bounds.upper[i]))
            space.addSubspace(sub, 1.0)
            subspaces.append(sub)
        si = ob.SpaceInformation(space)
        wrap = bounds.wrap
        is_valid = scene.is_valid

        def valid(state: ob.State) -> bool:
            return is_valid([state[i].value if wrap[i] else state[i][0] for i in range(dof)])

        si.setStateValidityChecker(valid)
        # the compound's setter copies one fraction to every subspace; then give each subspace L = res
        space.setLongestValidSegmentFraction(min(0.5, res / space.getMaximumExtent()))
        for sub in subspaces:
            sub.setLongestValidSegmentFraction(res / sub.getMaximumExtent())
    si.setup()
    return si


def wrap_flags(si: ob.SpaceInformation) -> tuple[bool, ...] | None:
    """Per-joint wrap flags of a space built by :func:`make_space_information`; None for a plain R^n space."""
    space = si.getStateSpace()
    if not space.isCompound():
        return None
    return tuple(isinstance(space.getSubspace(i), ob.SO2StateSpace) for i in range(space.getSubspaceCount()))


def _dof(si: ob.SpaceInformation) -> int:
    return int(si.getStateDimension())


def array_to_state(si: ob.SpaceInformation, q: Sequence[float], state: ob.State | None = None) -> ob.State:
    """An OMPL state holding configuration q (rad); wrapped joints are mapped into [-pi, pi]."""
    q = np.asarray(q, dtype=float)
    dof = _dof(si)
    if q.shape != (dof,):
        raise ValueError(f"a configuration must have shape ({dof},), got {q.shape}")
    s = si.allocState() if state is None else state
    wrap = wrap_flags(si)
    if wrap is None:
        s[0:dof] = q.tolist()
    else:
        for i, x in enumerate(q.tolist()):
            if wrap[i]:
                s[i].value = _wrap_angle(x)
            else:
                s[i][0] = x
    return s


def state_to_array(si: ob.SpaceInformation, state: ob.State) -> np.ndarray:
    """The configuration (rad, shape (dof,)) held by an OMPL state of ``si``'s space."""
    dof = _dof(si)
    wrap = wrap_flags(si)
    if wrap is None:
        return np.array(state[0:dof], dtype=float)
    return np.array([state[i].value if wrap[i] else state[i][0] for i in range(dof)], dtype=float)


# ------------------------------------------------------------------------------------------------ paths
def to_path_geometric(si: ob.SpaceInformation, path: np.ndarray) -> og.PathGeometric:
    """An og.PathGeometric through the (n, dof) waypoints of ``path`` (rad)."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != _dof(si) or len(p) == 0:
        raise ValueError(f"a path must have shape (n >= 1, {_dof(si)}), got {p.shape}")
    pg = og.PathGeometric(si)
    state = si.allocState()
    for q in p:
        pg.append(array_to_state(si, q, state))  # append copies the state
    return pg


def unwrap_path(path: np.ndarray, wrap: Sequence[bool] | None, start: np.ndarray | None = None) -> np.ndarray:
    """Make wrapped columns continuous: each step becomes the shortest angular difference (|d| <= pi), and the
    column is shifted by a multiple of 2 pi so that its first value is the one closest to ``start`` (rad).

    The straight segment between two unwrapped waypoints is then the motion OMPL's SO2 interpolation checked,
    so ``Scene.path_valid`` and the metrics see the same path. Non-wrapped columns are returned unchanged.
    """
    p = np.array(path, dtype=float)
    if wrap is None or not any(wrap) or len(p) == 0:
        return p
    cols = np.flatnonzero(np.asarray(wrap, dtype=bool))
    d = np.diff(p[:, cols], axis=0)
    d = (d + np.pi) % TWO_PI - np.pi  # shortest angular difference, in [-pi, pi)
    first = p[0, cols]
    if start is not None:
        s = np.asarray(start, dtype=float)[cols]
        first = s + (first - s + np.pi) % TWO_PI - np.pi  # the 2 pi-equivalent of p[0] nearest start
    p[:, cols] = first + np.concatenate([np.zeros((1, len(cols))), np.cumsum(d, axis=0)])
    return p


def from_path_geometric(pg: og.PathGeometric, si: ob.SpaceInformation, start: np.ndarray | None = None) -> np.ndarray:
    """The (n, dof) waypoints (rad) of an og.PathGeometric; wrapped joints are unwrapped (see :func:`unwrap_path`).

    ``si`` is needed because an OMPL RealVector state does not know its dimension. With ``start`` the first
    waypoint is set exactly to it when it is the same configuration (modulo 2 pi on wrapped joints).
    """
    n = pg.getStateCount()
    p = np.array([state_to_array(si, pg.getState(i)) for i in range(n)], dtype=float).reshape(n, _dof(si))
    wrap = wrap_flags(si)
    p = unwrap_path(p, wrap, start)
    if start is not None and n > 0:
        s = np.asarray(start, dtype=float)
        if np.max(np.abs(p[0] - s)) <= 1e-9:
            p[0] = s
    return p


# ------------------------------------------------------------------------------------------ objectives, queries
def path_length_objective(si: ob.SpaceInformation) -> ob.OptimizationObjective:
    """A PathLengthOptimizationObjective (cost = OMPL path length; cost threshold 0: never satisfied) created in C++.

    ``ob.PathLengthOptimizationObjective(si)`` made from Python is a nanobind trampoline: every motionCost call
    from C++ takes the GIL to look for a Python override. og.PRM evaluates path costs in a second thread while
    the planning thread holds the GIL (it calls the Python validity checker), so that thread stalls, and it can
    deadlock when the planning thread joins it. A C++-made objective has no trampoline: og.RRTstar.setup() makes
    one when its problem definition has none and stores it there; we take it from there.
    """
    pdef = ob.ProblemDefinition(si)
    scratch = og.RRTstar(si)
    scratch.setProblemDefinition(pdef)
    scratch.setup()
    objective = pdef.getOptimizationObjective()
    objective.setCostThreshold(ob.Cost(0.0))
    return objective


def make_problem_definition(
    si: ob.SpaceInformation,
    query: Query,
    objective: ob.OptimizationObjective | None = None,
    cost_threshold: float | None = None,
) -> ob.ProblemDefinition:
    """A ProblemDefinition for one query: start, goal state (exact: threshold ~ machine epsilon) and an explicit
    objective (default :func:`path_length_objective`); ``cost_threshold`` (rad of path length; +inf = any
    solution satisfies it) is set on the objective if given.
    """
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(array_to_state(si, query.start), array_to_state(si, query.goal))
    obj = path_length_objective(si) if objective is None else objective
    if cost_threshold is not None:
        obj.setCostThreshold(ob.Cost(float(cost_threshold)))
    pdef.setOptimizationObjective(obj)
    return pdef


# ------------------------------------------------------------------------------------------------ simplify
def simplify_path(
    problem: Problem,
    path: np.ndarray,
    time_s: float | None = 1.0,
    *,
    seed: int | None = None,
    si: ob.SpaceInformation | None = None,
) -> np.ndarray:
    """``path`` simplified by OMPL's PathSimplifier (shortcutting, B-spline smoothing, vertex reduction), rad.

    time_s: the simplifier's time limit, s (its loop also ends when nothing improves; one pass always runs);
    None runs ``simplifyMax`` (until nothing improves). The endpoints are kept. The simplifier draws random
    shortcuts from an OMPL RNG seeded when it is created: pass ``seed`` (>= 1) to re-seed OMPL's seed generator
    first (the same seed and path then give the same result whenever the loop converges within time_s).
    Motion checks use the problem's resolution and count in ``problem.scene.checks``. B-spline smoothing can
    leave sub-resolution penetrations (DESIGN §10): re-check the result.
    """
    p = np.asarray(path, dtype=float)
    if len(p) < 3:
        return p.copy()
    si = make_space_information(problem) if si is None else si
    if seed is not None:
        ou.RNG.setSeed(int(seed))
    pg = to_path_geometric(si, p)
    simplifier = og.PathSimplifier(si)
    if time_s is None:
        simplifier.simplifyMax(pg)
    else:
        simplifier.simplify(pg, float(time_s))
    return from_path_geometric(pg, si, start=p[0])
