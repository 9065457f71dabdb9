"""OMPL's view of a Problem: the SpaceInformation, array <-> state conversion, paths, and the shared PathSimplifier.

Owns the one place where a Problem becomes an ``ompl.base.SpaceInformation`` (so every OMPL planner, and the harness's
simplification stage, sees the same space, validity checker and motion resolution).

State space (docs/problems.md):
- no continuous joint: ``RealVectorStateSpace(dof)`` with the problem's bounds; OMPL's distance is the Euclidean norm
  in radians, the same as :func:`fluidbench.bench.metrics.path_length`.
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

Resolution: ``resolution_rad`` (rad) sets L as above; None means ``problem.resolution_rad``; "ompl" keeps OMPL's
default fraction 0.01 of each space's extent (R^n [-pi, pi]^3: L = 0.109 rad). :func:`motion_resolution` gives
the effective spacing a result should report.

Checkers: "fcl" (``problem.scene.is_valid``) or "exact" (:mod:`fluidbench.world.exact_checker`, compiled; on R^n its
segments run in one compiled call, :class:`ExactMotionValidator`). Either way every state checked counts once in
``problem.scene.checks`` (the counter the harness reports), and OMPL sees the same states in the same order.
OMPL's console output is silenced on import (``ompl.util.setLogLevel(LOG_NONE)``); see :func:`set_ompl_log_level`.
"""

from __future__ import annotations

import atexit
import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from fluidbench.world.exact_checker import ExactChecker

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem, Query

__all__ = [
    "set_ompl_log_level",
    "CHECKERS",
    "ExactMotionValidator",
    "make_space_information",
    "motion_resolution",
    "wrap_flags",
    "array_to_state",
    "state_to_array",
    "to_path_geometric",
    "from_path_geometric",
    "unwrap_path",
    "path_length_objective",
    "simplifier_space",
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


CHECKERS = ("fcl", "exact")
"""Validity checkers :func:`make_space_information` can install: the FCL Scene, or the compiled exact checker."""
OMPL_DEFAULT = "ompl"
"""``resolution_rad`` value that keeps OMPL's default longest valid segment (0.01 of each space's extent)."""


def _resolution(problem: Problem, resolution_rad: float | str | None) -> float | None:
    """The longest valid segment to set, rad, or None to keep OMPL's default ("ompl"); None -> the problem's."""
    if resolution_rad == OMPL_DEFAULT:
        return None
    value = problem.resolution_rad if resolution_rad is None else resolution_rad
    try:
        res = float(value)
    except (TypeError, ValueError):
        res = math.nan
    if isinstance(value, bool) or not (math.isfinite(res) and res > 0.0):
        raise ValueError(f"resolution_rad must be finite and positive (rad), None or {OMPL_DEFAULT!r}, "
                         f"got {resolution_rad!r}")
    return res


def _state_space(problem: Problem, res: float | None) -> tuple[ob.StateSpace, list[ob.StateSpace] | None]:
    """The problem's state space (R^n, or a compound with SO2 wrapped joints) and its compound subspaces (or None),
    with longest valid segment ``res`` (rad; None keeps OMPL's default), see the module doc."""
    bounds = problem.bounds
    dof = bounds.dof
    if not any(bounds.wrap):
        space = ob.RealVectorStateSpace(dof)
        rv = ob.RealVectorBounds(dof)
        for i in range(dof):
            rv.setLow(i, float(bounds.lower[i]))
            rv.setHigh(i, float(bounds.upper[i]))
        space.setBounds(rv)
        if res is not None:
            space.setLongestValidSegmentFraction(res / space.getMaximumExtent())
        return space, None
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
    if res is not None:
        # the compound's setter copies one fraction to every subspace; then give each subspace L = res
        space.setLongestValidSegmentFraction(min(0.5, res / space.getMaximumExtent()))
        for sub in subspaces:
            sub.setLongestValidSegmentFraction(res / sub.getMaximumExtent())
    return space, subspaces


class ExactMotionValidator(ob.MotionValidator):
    """OMPL's 2-argument discrete motion check on R^n in one compiled call per segment (:mod:`fluidbench.world.exact_checker`).

    Checks the states OMPL's DiscreteMotionValidator would, in its order, and adds their number to
    ``problem.scene.checks``. Limits of the OMPL 2.0.1 bindings: the trampoline answers the 3-argument
    ``checkMotion(s1, s2, lastValid)`` with this 2-argument check and never fills ``lastValid`` (Python never sees
    that call), so planners that use it (og.PRM's roadmap expansion, KPIECE, STRIDE, PDST, RLRT) must keep OMPL's
    own validator (``compiled_motions=False``); and the motion counters (``getValidMotionCount``...) stay 0.
    OMPL's PathSimplifier only makes 2-argument calls (see :func:`simplify_path`), so it can use this validator.
    """

    def __init__(self, si: ob.SpaceInformation, checker: ExactChecker) -> None:
        super().__init__(si)
        space = si.getStateSpace()
        self._segment = checker.segment
        self._state = checker.state
        self._world = checker.world
        self._scene = checker.scene
        self._longest = float(space.getLongestValidSegmentLength())
        self._factor = int(space.getValidSegmentCountFactor())

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 - OMPL's name
        """Whether s1 -> s2 is valid (s1 assumed valid); counts the states checked."""
        k = self._segment(self._state(s1), self._state(s2), self._longest, self._factor, self._world)
        self._scene.checks += k if k > 0 else -k
        return k > 0


def make_space_information(
    problem: Problem,
    resolution_rad: float | str | None = None,
    checker: str = "fcl",
    *,
    compiled_motions: bool = True,
    exact_checker: ExactChecker | None = None,
) -> ob.SpaceInformation:
    """The SpaceInformation of a problem, set up: bounds, a validity checker and the motion validator.

    resolution_rad: the longest valid segment, rad (None: ``problem.resolution_rad``; "ompl": OMPL's default,
    0.01 of the space's extent; see :func:`motion_resolution`). checker: "fcl" (``problem.scene.is_valid``) or
    "exact" (the compiled :class:`~fluidbench.world.exact_checker.ExactChecker`: FCL's verdicts except within ~2e-15 m
    of the boundary, tests/world/test_exact_checker.py; counted in the same ``problem.scene.checks``). With "exact" on an R^n space, motions are
    checked by :class:`ExactMotionValidator` unless ``compiled_motions`` is False; otherwise (and on compound
    spaces) by OMPL's DiscreteMotionValidator calling the state checker. Verdicts and counts are the same.
    exact_checker: the ExactChecker to use with "exact" (default: a new one); its ``world`` array is read by
    reference, so updating it in place re-poses the obstacles (moving scenes).
    """
    if checker not in CHECKERS:
        raise ValueError(f"unknown checker {checker!r}; allowed: {', '.join(map(repr, CHECKERS))}")
    res = _resolution(problem, resolution_rad)
    space, subspaces = _state_space(problem, res)
    si = ob.SpaceInformation(space)
    dof = problem.bounds.dof
    scene = problem.scene
    exact = (exact_checker or ExactChecker(problem)) if checker == "exact" else None
    if subspaces is None:
        if exact is None:
            # Scene.is_valid indexes q[0..dof-1]: an OMPL RealVectorStateType works as is (no conversion per check)
            si.setStateValidityChecker(scene.is_valid)
        else:
            free, world, state = exact.free, exact.world, exact.state

            def valid(s: ob.State) -> bool:
                scene.checks += 1
                return free(state(s), world)

            si.setStateValidityChecker(valid)
    else:
        wrap = problem.bounds.wrap
        is_valid = scene.is_valid if exact is None else exact.is_valid

        def valid(s: ob.State) -> bool:
            return is_valid([s[i].value if wrap[i] else s[i][0] for i in range(dof)])

        si.setStateValidityChecker(valid)
    si.setup()
    if exact is not None and subspaces is None and compiled_motions:
        validator = ExactMotionValidator(si, exact)  # reads the longest valid segment, known after setup
        si.setMotionValidator(validator)
        si.setup()
    return si


def motion_resolution(problem: Problem, resolution_rad: float | str | None = None) -> float:
    """The largest spacing (rad) of the states OMPL checks along a motion, as a result row should report it.

    R^n: the longest valid segment L (Euclidean spacing <= L). Compound: each joint's subspace has its own L_i and
    the count is the max over joints, so the spacing on joint i is <= L_i: the largest L_i. For a number that is
    the number; for None, ``problem.resolution_rad``; for "ompl", OMPL's default: 0.01 * the space's maximum
    extent (R^n [-pi, pi]^3: 0.01 * 2 pi sqrt(3) = 0.1088 rad).
    """
    space, subspaces = _state_space(problem, _resolution(problem, resolution_rad))
    ob.SpaceInformation(space).setup()  # computes the longest valid segments
    spaces = [space] if subspaces is None else subspaces
    return max(float(s.getLongestValidSegmentLength()) for s in spaces)


def wrap_flags(si: ob.SpaceInformation) -> tuple[bool, ...] | None:
    """Per-joint wrap flags of a space built by :func:`make_space_information`; None for a plain R^n space."""
    space = si.getStateSpace()
    if not space.isCompound():
        return None
    return tuple(isinstance(space.getSubspace(i), ob.SO2StateSpace) for i in range(space.getSubspaceCount()))


def _dof(si: ob.SpaceInformation) -> int:
    return int(si.getStateDimension())


# Element by element: a nanobind slice assignment or read of a RealVector state costs ~1.5 us, three single items
# ~0.5 us (and a path is converted state by state).
def _write_state(state: ob.State, q: list[float], wrap: tuple[bool, ...] | None) -> ob.State:
    """``state`` set to configuration q (rad, a list of floats); wrapped joints are mapped into [-pi, pi]."""
    if wrap is None:
        for i, x in enumerate(q):
            state[i] = x
    else:
        for i, x in enumerate(q):
            if wrap[i]:
                state[i].value = _wrap_angle(x)
            else:
                state[i][0] = x
    return state


def _read_state(state: ob.State, dof: int, wrap: tuple[bool, ...] | None) -> list[float]:
    """The configuration (rad) held by ``state``, as a list of ``dof`` floats."""
    if wrap is None:
        return [state[i] for i in range(dof)]
    return [state[i].value if wrap[i] else state[i][0] for i in range(dof)]


def array_to_state(si: ob.SpaceInformation, q: Sequence[float], state: ob.State | None = None) -> ob.State:
    """An OMPL state holding configuration q (rad); wrapped joints are mapped into [-pi, pi]."""
    q = np.asarray(q, dtype=float)
    dof = _dof(si)
    if q.shape != (dof,):
        raise ValueError(f"a configuration must have shape ({dof},), got {q.shape}")
    return _write_state(si.allocState() if state is None else state, q.tolist(), wrap_flags(si))


def state_to_array(si: ob.SpaceInformation, state: ob.State) -> np.ndarray:
    """The configuration (rad, shape (dof,)) held by an OMPL state of ``si``'s space."""
    return np.array(_read_state(state, _dof(si), wrap_flags(si)), dtype=float)


# ------------------------------------------------------------------------------------------------ paths
def to_path_geometric(si: ob.SpaceInformation, path: np.ndarray) -> og.PathGeometric:
    """An og.PathGeometric through the (n, dof) waypoints of ``path`` (rad)."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != _dof(si) or len(p) == 0:
        raise ValueError(f"a path must have shape (n >= 1, {_dof(si)}), got {p.shape}")
    pg = og.PathGeometric(si)
    state = si.allocState()
    wrap = wrap_flags(si)
    for q in p.tolist():
        pg.append(_write_state(state, q, wrap))  # append copies the state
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
    n, dof, wrap = pg.getStateCount(), _dof(si), wrap_flags(si)
    p = np.array([_read_state(pg.getState(i), dof, wrap) for i in range(n)], dtype=float).reshape(n, dof)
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
SIMPLIFIER_SPACES_KEPT = 8
"""How many problems' simplifier spaces :func:`simplifier_space` keeps per process (the least recently used goes)."""

_simplifier_spaces: OrderedDict[tuple[int, str], tuple[Problem, ob.SpaceInformation]] = OrderedDict()
atexit.register(_simplifier_spaces.clear)  # freed before the interpreter tears nanobind down (else it reports leaks)


def simplifier_space(problem: Problem, checker: str = "exact") -> ob.SpaceInformation:
    """The SpaceInformation :func:`simplify_path` works in for ``problem`` (``make_space_information(problem,
    checker=checker)``), built once per problem and checker in this process and reused: a suite simplifies every
    run's path of a problem in the same space, so building it per run (~0.06 ms) is waste.

    Reuse changes no result: the space holds no random state (the simplifier and its samplers draw their seeds when
    they are created, after :func:`simplify_path` re-seeds OMPL), and its checker reads what a space built for the
    call would read (the exact checker the problem's obstacles, packed once; "fcl" the scene, live). The entry holds
    the problem, so its id cannot be reused while it is kept."""
    key = (id(problem), checker)
    entry = _simplifier_spaces.get(key)
    if entry is None:
        entry = (problem, make_space_information(problem, checker=checker))
        _simplifier_spaces[key] = entry
        while len(_simplifier_spaces) > SIMPLIFIER_SPACES_KEPT:
            _simplifier_spaces.popitem(last=False)
    else:
        _simplifier_spaces.move_to_end(key)
    return entry[1]


def simplify_path(
    problem: Problem,
    path: np.ndarray,
    time_s: float | None = 1.0,
    *,
    seed: int | None = None,
    si: ob.SpaceInformation | None = None,
    checker: str = "exact",
) -> np.ndarray:
    """``path`` simplified by OMPL's PathSimplifier (shortcutting, B-spline smoothing, vertex reduction), rad.

    checker: the validity checker of the simplifier's space (default "exact": the compiled planar checker, FCL's
    verdict outside a 1e-10 m band; "fcl": the Scene, ~20x dearer a state), in the problem's
    :func:`simplifier_space`. Ignored when ``si`` is given.
    With "exact" on R^n, motions are checked by :class:`ExactMotionValidator`: one compiled call per motion
    instead of one Python validity callback per state (a 50-waypoint line, seeds 1-3: ~11 000 callbacks -> ~200
    motion calls and 30-200 state callbacks; ``python -m fluidbench.studies.overhead``), with the states, order,
    verdicts and counts of OMPL's DiscreteMotionValidator, so the seeded result is the same waypoints
    (tests/planning/ompl/test_space.py). That validator answers only the 2-argument ``checkMotion``, which is all
    ``PathSimplifier::simplify`` calls (OMPL 2.0.1 src/ompl/geometric/src/PathSimplifier.cpp: partialShortcutPath,
    smoothBSpline, reduceVertices, collapseCloseVertices; PathGeometric.cpp: checkAndRepair); its other checks are
    ``si->isValid`` of single states (smoothBSpline, checkAndRepair and its UniformValidStateSampler::sampleNear),
    which stay Python callbacks. findBetterGoal runs only with a goal given to the simplifier (none here);
    perturbPath and ropeShortcutPath are not part of simplify. Compound spaces (wrapped joints) keep OMPL's
    validator and a callback per state.

    time_s: the simplifier's time limit, s (its loop also ends when nothing improves; one pass always runs);
    None runs ``simplifyMax`` (until nothing improves). The endpoints are kept. The simplifier draws random
    shortcuts from an OMPL RNG seeded when it is created: pass ``seed`` (>= 1) to re-seed OMPL's seed generator
    first (the same seed and path then give the same result whenever the loop converges within time_s).
    Motion checks use the problem's resolution and count in ``problem.scene.checks``. B-spline smoothing can
    leave sub-resolution penetrations (docs/design.md): re-check the result.
    """
    p = np.asarray(path, dtype=float)
    if len(p) < 3:
        return p.copy()
    si = simplifier_space(problem, checker) if si is None else si
    if seed is not None:
        ou.RNG.setSeed(int(seed))
    pg = to_path_geometric(si, p)
    simplifier = og.PathSimplifier(si)
    if time_s is None:
        simplifier.simplifyMax(pg)
    else:
        simplifier.simplify(pg, float(time_s))
    return from_path_geometric(pg, si, start=p[0])
