"""One piece of a fluid solve in one compiled call: escape, inside tests, source placement, integration, certification.

:func:`trace` is the planner's only kernel call per piece (a solve without a recovery is one piece). On the first
piece (``prepare``) it pushes the start and the goal out of every (conservative) model that contains them to
``escape_rad`` beyond its surface and tells which model still contains either (FluidPlanner's INFEASIBLE "start /
goal inside ..."); then it places the sink at the target and the source behind q0 in every model's S-space (eq. 1 of
the paper, docs/design.md "The fluid planner"), integrates the blended field (:func:`~fluidbench.planning.fluid.
integrate.integrate_bs23` or the midpoint :func:`~fluidbench.planning.fluid.integrate.integrate`) and, given the
packed exact world, certifies every step with OMPL's discrete motion check at the settings' resolution
(:func:`fluidbench.world.exact_checker.path_checks`), cutting the piece before the first rejected step.

Every model is inverted once per end point: the escape's pass over the models at a point that does not move is also
that point's inside test and its placement inversion (cold, as ``maps.ModelMap.inverse``), so the arithmetic is the
same as inverting three times.

Array layouts (numba-friendly, one array per role):
- ``settings`` (float64, fluid.settings.SIZE): the options, by the slots of fluid.settings.
- ``ends`` (float64, (ENDS, n)): rows Q0 (the integration start; escaped in place when preparing), TARGET (the flow's
  sink; escaped in place when preparing: the goal's approach point) and PREV (the last certified point, read only
  when ``has_prev``).
- ``path`` (float64, (max_steps + 2, n)): row 0 receives PREV, the piece's waypoints start at row 1.
- ``stats`` (int64, STATS): what the call did, by the slot constants below.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from fluidbench.planning.fluid import settings as S
from fluidbench.planning.fluid.integrate import integrate, integrate_bs23, workspace
from fluidbench.planning.fluid.maps import AUX
from fluidbench.planning.fluid.superposition import Models, Placement, invert_all, invert_one, place
from fluidbench.world.exact_checker import path_checks

# ends rows
Q0, TARGET, PREV = range(3)
ENDS = 3
# stats slots: waypoints integrated, the kept piece (first buffer row, rows), termination code, field evaluations,
# model inversions and flow terms, states checked by the certification, rejected step (1) or not (0), the model
# containing Q0 / TARGET after the escape (-1: none)
RAW, KEEP_FROM, COUNT, CODE, EVALS, STATES, FLOWS, CHECKS, REJECTED, INSIDE_Q0, INSIDE_TARGET = range(11)
STATS = 11
NOT_INTEGRATED = -1  # stats[CODE] when preparing found a point inside a model (or escaped to a non-finite one)
CROSSED_OBSTACLE = 7  # integrate.Termination.CROSSED_OBSTACLE: the certification rejected a step
ESCAPE_PASSES = 4


@nb.njit(cache=True)
def escape(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q: np.ndarray, gap: float,
           dists: np.ndarray, grads: np.ndarray, svals: np.ndarray, aux: np.ndarray) -> int:
    """Push q (in place) along grad d_i out of every model i that contains it, to ``gap`` rad beyond the surface: up
    to ESCAPE_PASSES passes, each model in turn at the point the previous ones moved. Returns the first model that
    still contains q (-1: none); dists, grads and svals then hold every model's inversion at q."""
    x = np.zeros(3)
    for _ in range(ESCAPE_PASSES):
        invert_all(kinds, rows, dims, table, q, dists, grads, svals, aux)
        if not np.any(dists < 0.0):
            return -1
        moved = False
        for i in range(kinds.shape[0]):
            invert_one(kinds, rows, dims, table, q, i, dists, grads, svals, aux, x)
            if dists[i] < 0.0:
                dim = dims[i]
                g = grads[i, :dim].copy()
                norm2 = max(np.dot(g, g), 1e-12)  # np.dot: numpy's, bit for bit
                for k in range(dim):
                    q[k] += (gap - dists[i]) * g[k] / norm2
                moved = True
        if not moved:
            break
    invert_all(kinds, rows, dims, table, q, dists, grads, svals, aux)
    for i in range(kinds.shape[0]):
        if dists[i] < 0.0:
            return i
    return -1


@nb.njit(cache=True)
def trace(scene: tuple, settings: np.ndarray, ends: np.ndarray, world: np.ndarray, prepare: bool, has_prev: bool,
          cut_from: int, max_steps: int, path: np.ndarray, stats: np.ndarray) -> None:
    """One piece of a solve (module doc): ends[Q0] -> ends[TARGET], waypoints into path[1:], counters into stats.

    scene: the scene's models, a superposition.Models or a plain tuple in its field order (FluidPlanner passes the
    plain tuple: numba's dispatcher types a plain tuple passed from Python in C, ~0.2 us, and a named tuple field by
    field in Python, ~1.4 us). prepare: escape ends[Q0] and ends[TARGET]
    first (settings[S.ESCAPE] > 0) and stop before integrating if a model still contains either (stats[CODE] =
    NOT_INTEGRATED); ends[PREV] is then the query's start, and has_prev and cut_from are whether the (escaped)
    ends[Q0] differs from it. world: the packed exact world (exact_checker.pack_world) to certify with at
    settings[S.RESOLUTION] rad, or an empty array (no certification here). has_prev: ends[PREV] is the last
    certified point, prepended to the piece for the certification; cut_from: the piece a rejected step leaves is the
    certified polyline's rows cut_from .. the rejected step's start (FluidPlanner: 1 after an earlier piece, so the
    polyline's first row is not kept twice, else 0). The piece's own arguments stay plain for the same reason.
    """
    kinds, rows, dims, table = scene
    models = Models(kinds, rows, dims, table)
    n = ends.shape[1]
    m = kinds.shape[0]
    for k in range(STATS):
        stats[k] = 0
    stats[INSIDE_Q0] = -1
    stats[INSIDE_TARGET] = -1
    aux = np.zeros(AUX)
    dists = np.zeros(m)
    grads = np.zeros((m, 3))
    s0 = np.zeros((m, 3))
    sg = np.zeros((m, 3))
    q0 = ends[Q0]
    target = ends[TARGET]
    if prepare and settings[S.ESCAPE] > 0.0:
        stats[INSIDE_Q0] = escape(kinds, rows, dims, table, q0, settings[S.ESCAPE], dists, grads, s0, aux)
        stats[INSIDE_TARGET] = escape(kinds, rows, dims, table, target, settings[S.ESCAPE], dists, grads, sg, aux)
    else:
        invert_all(kinds, rows, dims, table, q0, dists, grads, s0, aux)
        if prepare:
            stats[INSIDE_Q0] = _first_inside(dists)
        invert_all(kinds, rows, dims, table, target, dists, grads, sg, aux)
        if prepare:
            stats[INSIDE_TARGET] = _first_inside(dists)
    if stats[INSIDE_Q0] >= 0 or stats[INSIDE_TARGET] >= 0 or not (np.isfinite(q0).all() and np.isfinite(target).all()):
        stats[CODE] = NOT_INTEGRATED  # (an escape from a model's very centre has no direction: NaN, no valid hop)
        return
    if prepare:
        has_prev = np.any(q0 != ends[PREV])
        cut_from = 1 if has_prev else 0
    placement = Placement(np.zeros((m, 3)), np.zeros(m, dtype=np.bool_), np.zeros((m, 3)), np.zeros(m, dtype=np.bool_),
                          settings[S.Q_SOURCE], settings[S.Q_SINK], settings[S.MOVING])
    place(kinds, rows, dims, s0, sg, settings[S.OFFSET], placement.sources, placement.sinks, placement.source_images,
          placement.sink_images)
    ws = workspace(m, n)
    if settings[S.BS23] > 0.0:
        count, code, evals, states, flows = integrate_bs23(q0, target, models, placement, settings, max_steps,
                                                           path[1:], ws)
    else:
        count, code, evals, states, flows = integrate(q0, target, models, placement, settings, max_steps, path[1:], ws)
    stats[RAW] = count
    stats[KEEP_FROM] = 1
    stats[COUNT] = count
    stats[CODE] = code
    stats[EVALS] = evals
    stats[STATES] = states
    stats[FLOWS] = flows
    if world.shape[0] == 0:
        return
    first = 0 if has_prev else 1  # the certified polyline: path[first : 1 + count]
    if has_prev:
        for k in range(n):
            path[0, k] = ends[PREV, k]
    bad, checks = path_checks(path[first : 1 + count], settings[S.RESOLUTION], world)
    stats[CHECKS] = checks
    if bad >= 0:  # keep the polyline's rows cut_from .. bad (the rejected step's start)
        stats[KEEP_FROM] = first + cut_from
        stats[COUNT] = max(bad + 1 - cut_from, 0)
        stats[CODE] = CROSSED_OBSTACLE
        stats[REJECTED] = 1


@nb.njit(cache=True)
def _first_inside(dists: np.ndarray) -> int:
    for i in range(dists.shape[0]):
        if dists[i] < 0.0:
            return i
    return -1
