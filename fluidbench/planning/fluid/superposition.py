"""The C-space velocity field: every model's S-space flow pushed through its map, blended by the paper's eq. 5.

q_dot = sum_i alpha_i J_i(s_i) v_i(s_i), s_i = f_i^-1(q), alpha_i = prod_{j != i} d_j^4 / (d_i^4 + d_j^4), with d_i the
C-space distance to model i's surface (docs/design.md: combine in C-space, since every model has its own map). Only the
direction of q_dot is used, so the weights are scaled to a largest weight of 1: the nearest model's weight is at
least 2^-(m-1), which with a hundred synthesised pieces would otherwise drive |q_dot| below any stagnation test. A model
living in the first `dim` < n angles (the paper's elliptic column) gets the remaining angles "linearly interpolated":
v_k = (q_goal,k - q_k) |v_1..dim| / |q_goal,1..dim - q_1..dim| (the paper, after eq. 10).
Joint limits are models too (maps.PLANE, mirrored flow), so the blended flow stays inside the bounds.
Optional no-penetration guard: within `band` of a model's surface the inward normal component is removed.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from fluidbench.planning.fluid.flow import obstacle_flow, plane_flow
from fluidbench.planning.fluid.maps import (
    AUX,
    AUX_DH,
    AUX_NORMAL,
    ROW_AXIS,
    ROW_HIGH,
    ROW_RADIUS,
    ROW_VALUE,
    FREE,
    PLANE,
    RADIAL_WALL,
    RAY_LINK,
    SLAB,
    STAR_TABLE,
    WALL_TABLE,
    apply_jacobian,
    identity_distance,
    identity_state,
    model_distance,
    model_shell,
    model_state,
    table_distance,
)

D_FLOOR = 1e-9  # rad: keeps alpha defined where two models touch (both weights -> 1/2)
D_CEIL = 1e6  # rad: the identity model's infinite distance stays finite in eq. 5
CULL = 1e-4  # relative weight below which a model's term is not evaluated (direction error <= ~1e-4)
FAR = CULL ** -0.25  # a model this many times farther than the nearest has alpha <= CULL
GUARD_SWEEPS = 3  # passes of the guard over the models within the band (one pass is exact for a single model)


class Models(NamedTuple):
    """The scene's models as the kernels take them, fixed at setup (maps module docstring: one row per model)."""

    kinds: np.ndarray  # (m,) int64 maps kind codes
    rows: np.ndarray  # (m, maps.ROW) float64 parameters, by the maps.ROW_* slots
    dims: np.ndarray  # (m,) int64 S-space dimension of each model
    table: np.ndarray  # the STAR_TABLE / WALL_TABLE / RAY_LINK rows the models index


class Placement(NamedTuple):
    """A query's flow in every model's S-space (eq. 1): fixed for one piece of a solve."""

    sources: np.ndarray  # (m, 3) source positions, rad
    source_images: np.ndarray  # (m,) bool: the source gets its image system
    sinks: np.ndarray  # (m, 3) sink positions, rad
    sink_images: np.ndarray  # (m,) bool
    q_source: float  # source strength
    q_sink: float  # sink strength (the flow kernels apply its sign)
    moving_offset: float  # rad; > 0: the source sits that far behind the current point instead of at sources


class FieldWork(NamedTuple):
    """The field's work arrays for m models, kept between calls (svals, auxs carry each model's warm start for rho)."""

    dists: np.ndarray  # (m,) receives d_i, rad
    alphas: np.ndarray  # (m,) receives the eq. 5 weights
    svals: np.ndarray  # (m, 3) s_i = f_i^-1(q)
    auxs: np.ndarray  # (m, maps.AUX) the maps.AUX_* slots of each inversion
    bounds: np.ndarray  # (m,) the far-model cull's lower bounds, then the clamped d_i^4 of eq. 5
    skipped: np.ndarray  # (m,) bool: the cull skipped model i
    work: np.ndarray  # (5, 3) scratch 3-vectors


@nb.njit(cache=True)
def field_work(m: int) -> FieldWork:
    """Zeroed :class:`FieldWork` for m models."""
    return FieldWork(np.zeros(m), np.zeros(m), np.zeros((m, 3)), np.zeros((m, AUX)), np.zeros(m),
                     np.zeros(m, dtype=np.bool_), np.zeros((5, 3)))


@nb.njit(cache=True, inline='always')
def _distance(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, i: int, q: np.ndarray, svals: np.ndarray,
              auxs: np.ndarray, table: np.ndarray) -> float:
    """model_distance of model i, a tabulated wall set's from rows and an index (no array view: each view made in
    the field's loop costs a reference-count increment and decrement, docs/profile.md)."""
    if kinds[i] == WALL_TABLE:
        return table_distance(rows, i, dims[i], q, auxs, table)
    return model_distance(kinds[i], rows[i], dims[i], q, svals[i], auxs[i], table)


@nb.njit(cache=True, _nrt=False)
def field(q: np.ndarray, goal: np.ndarray, models: Models, placement: Placement, band: float, out: np.ndarray,
          fw: FieldWork) -> tuple[int, int]:
    """C-space velocity at q into out[:n]; fw.dists[i] receives d_i (rad) and fw.alphas[i] the eq. 5 weight (scaled to
    a largest of 1; where it is below CULL, an upper bound of it below CULL).
    Returns (models whose map was inverted for an exact d_i, models whose flow term was evaluated): the cost counters.

    placement: the query's sources and sinks per model (images flagged per model); its moving_offset > 0 places the
    source that far behind the current point instead (the "moving source" variant). band: the guard band, rad (0:
    no guard). fw: the work arrays (:class:`FieldWork`), so a call allocates nothing.
    Models whose weight is below CULL times the largest are skipped: their term cannot change the direction.
    """
    kinds, rows, dims, table = models
    sources, source_images, sinks, sink_images, q_source, q_sink, moving_offset = placement
    dists, alphas, svals, auxs, bounds, skipped, work = fw
    n = q.shape[0]
    m = kinds.shape[0]
    v = work[0]
    w = work[1]
    src = work[2]
    qq = work[3]
    scratch = work[4]
    for k in range(3):
        qq[k] = q[k] if k < n else 0.0
    for k in range(n):
        out[k] = 0.0
    # d_i exactly only where it can matter: a ball model with |q - c| - R > FAR * d_ref (d_ref: an exact distance
    # to the nearest candidate) has alpha_i <= FAR^-4 = CULL and is skipped, with the lower bound as its d_i
    reference = np.inf
    nearest = -1
    states = 0
    flows = 0
    for i in range(m):
        bound = -np.inf
        if kinds[i] == RADIAL_WALL or kinds[i] == STAR_TABLE or kinds[i] == RAY_LINK or kinds[i] == WALL_TABLE:
            r2 = 0.0
            for k in range(dims[i]):
                r2 += (qq[k] - rows[i, k]) ** 2
            bound = np.sqrt(r2) - rows[i, ROW_RADIUS]
        bounds[i] = bound
        skipped[i] = False
        if bound == -np.inf:
            if kinds[i] == PLANE or kinds[i] == FREE or kinds[i] == SLAB:  # aux's constants: on the first call
                if auxs[i, AUX_DH] == 0.0:
                    identity_state(kinds[i], rows[i], dims[i], qq, svals[i], auxs[i])
                dists[i] = identity_distance(kinds[i], rows, i, qq, auxs)
                states += 1
                reference = min(reference, dists[i])
        elif nearest < 0 or bound < bounds[nearest]:
            nearest = i
    # the exact d_i (one call site: model_distance is inlined once): first the models without a bound and the
    # nearest ball model (the reference), then the other ball models the cull keeps
    for sweep in range(2):
        for i in range(m):
            if kinds[i] == PLANE or kinds[i] == FREE or kinds[i] == SLAB:
                continue
            first = bounds[i] == -np.inf or i == nearest
            if first != (sweep == 0):
                continue
            if sweep == 1 and bounds[i] > FAR * max(reference, 0.0) and bounds[i] > band:
                skipped[i] = True
                dists[i] = bounds[i]
                continue
            dists[i] = _distance(kinds, rows, dims, i, qq, svals, auxs, table)
            states += 1
            if sweep == 0:
                reference = min(reference, dists[i])
    for i in range(m):  # d_i^4 of eq. 5, clamped
        bounds[i] = min(max(dists[i], D_FLOOR), D_CEIL) ** 4
    # eq. 5; a skipped model's own weight is never used (nor the largest: the nearest model's). The weight of the
    # nearest model kept, `near`, first: every factor b_j / (b_i + b_j) is <= 1 (also in floating point, where a
    # product of such factors never grows either), so a weight is at most any one of its factors and any partial
    # product. Where b_near / (b_i + b_near) or the partial product falls below cut = CULL / 2 times alpha_near (<=
    # the largest weight), model i is culled whatever its other factors are, and its product is not completed
    # (alphas[i] holds the bound). The weights kept and the largest are the same products as without it.
    near = -1
    for i in range(m):
        if not skipped[i] and (near < 0 or bounds[i] < bounds[near]):
            near = i
    alpha_near = 1.0
    for j in range(m):
        if j != near:
            alpha_near *= bounds[j] / (bounds[near] + bounds[j])
    cut = 0.5 * CULL * alpha_near
    top = 0.0
    for i in range(m):
        if skipped[i]:
            alphas[i] = 0.0
            continue
        di4 = bounds[i]
        if i == near:
            alpha = alpha_near
        else:
            alpha = bounds[near] / (di4 + bounds[near])
            if alpha >= cut:
                alpha = 1.0
                for j in range(m):
                    if j != i:
                        alpha *= bounds[j] / (di4 + bounds[j])
                        if alpha < cut:
                            break
            if alpha < cut:
                alphas[i] = alpha
                continue
        alphas[i] = alpha
        top = max(top, alpha)
    for i in range(m):  # scale so the largest weight is 1: with m models every weight can be ~2^-(m-1)
        alphas[i] /= top
    for i in range(m):
        if skipped[i] or alphas[i] < CULL:
            continue
        flows += 1
        dim = dims[i]
        row = rows[i]
        s = svals[i]
        if dists[i] != -np.inf:  # s (the shell's inversion), only for the models whose flow is evaluated
            model_shell(kinds[i], row, dim, qq, s, auxs[i])
        image = source_images[i]
        if moving_offset > 0.0:
            gap = 0.0
            for k in range(dim):
                gap += (sinks[i, k] - s[k]) ** 2
            gap = np.sqrt(gap)
            r2 = 0.0
            for k in range(dim):
                src[k] = s[k] - moving_offset * (sinks[i, k] - s[k]) / gap
                r2 += (src[k] - row[k]) ** 2
            image = kinds[i] != FREE and r2 > row[ROW_RADIUS] ** 2
        else:
            for k in range(dim):
                src[k] = sources[i, k]
        if kinds[i] == PLANE:
            plane_flow(s, int(row[ROW_AXIS]), row[ROW_VALUE], dim, src, q_source, sinks[i], q_sink, v, scratch)
        elif kinds[i] == SLAB:  # the face on q's side of the slab
            axis = int(row[ROW_AXIS])
            face = row[ROW_VALUE] if row[ROW_VALUE] - qq[axis] >= qq[axis] - row[ROW_HIGH] else row[ROW_HIGH]
            plane_flow(s, axis, face, dim, src, q_source, sinks[i], q_sink, v, scratch)
        else:
            obstacle_flow(s, row[0:3], row[ROW_RADIUS], dim, src, q_source, image, sinks[i], q_sink, sink_images[i], v,
                          scratch)
        apply_jacobian(kinds[i], row, dim, auxs[i], v, w)
        speed = 0.0
        gap = 0.0
        for k in range(dim):
            out[k] += alphas[i] * w[k]
            speed += w[k] ** 2
            gap += (goal[k] - q[k]) ** 2
        speed = np.sqrt(speed)
        gap = max(np.sqrt(gap), D_FLOOR)
        for k in range(dim, n):  # the paper's interpolated angles for a model of fewer dimensions
            out[k] += alphas[i] * (goal[k] - q[k]) * speed / gap
    if band > 0.0:  # no-penetration guard: drop the inward normal component near a surface
        for _ in range(GUARD_SWEEPS):  # cyclic projections: in a crease of several models one pass is not enough
            for i in range(m):
                if not skipped[i] and 0.0 <= dists[i] < band:
                    nn = 0.0
                    for k in range(dims[i]):
                        nn += auxs[i, AUX_NORMAL + k] ** 2
                    nn = np.sqrt(nn)
                    if nn == 0.0:
                        continue
                    dot = 0.0
                    for k in range(dims[i]):
                        dot += out[k] * auxs[i, AUX_NORMAL + k] / nn
                    if dot < 0.0:
                        for k in range(dims[i]):
                            out[k] -= dot * auxs[i, AUX_NORMAL + k] / nn
    return states, flows


@nb.njit(cache=True)
def field_from_python(q: np.ndarray, goal: np.ndarray, models: tuple, placement: tuple, band: float, out: np.ndarray,
                      fw: tuple) -> tuple[int, int]:
    """:func:`field` for a caller in Python, with models, placement and fw as plain tuples in the structs' field
    order: numba's dispatcher types a plain tuple in C, a named tuple field by field in Python (~12 us a call for the
    three). The same compiled field as the integrators' (the structs are rebuilt here)."""
    return field(q, goal, Models(models[0], models[1], models[2], models[3]),
                 Placement(placement[0], placement[1], placement[2], placement[3], placement[4], placement[5],
                           placement[6]),
                 band, out, FieldWork(fw[0], fw[1], fw[2], fw[3], fw[4], fw[5], fw[6]))


@nb.njit(cache=True, _nrt=False)
def invert_one(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q: np.ndarray, i: int,
               dists: np.ndarray, grads: np.ndarray, svals: np.ndarray, aux: np.ndarray, x: np.ndarray) -> None:
    """Model i's d_i(q), grad_q d_i and s_i = f_i^-1(q) into row i of dists, grads, svals (zero past its dims),
    inverted cold (aux zeroed: no warm start for rho), as ``maps.ModelMap``'s views; x: a 3-vector work array."""
    for k in range(3):
        x[k] = q[k] if k < dims[i] and k < q.shape[0] else 0.0
        svals[i, k] = 0.0
    for k in range(AUX):
        aux[k] = 0.0
    dists[i] = model_state(kinds[i], rows[i], dims[i], x, svals[i], aux, table)
    for k in range(3):
        grads[i, k] = aux[AUX_NORMAL + k] if k < dims[i] else 0.0


@nb.njit(cache=True)
def invert_all(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q: np.ndarray,
               dists: np.ndarray, grads: np.ndarray, svals: np.ndarray, aux: np.ndarray) -> None:
    """:func:`invert_one` for every model (aux: a maps.AUX work array)."""
    x = np.zeros(3)
    for i in range(kinds.shape[0]):
        invert_one(kinds, rows, dims, table, q, i, dists, grads, svals, aux, x)


@nb.njit(cache=True)
def place(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, s0: np.ndarray, sg: np.ndarray, offset: float,
          sources: np.ndarray, sinks: np.ndarray, source_images: np.ndarray, sink_images: np.ndarray) -> None:
    """Eq. 1 in every model's S-space from the inversions s0 = f^-1(q0) and sg = f^-1(goal) (rows): the sink at sg,
    the source ``offset`` behind s0 on the line sg -> s0; a model with a ball images both, the source only if it lies
    outside the ball (flow.py)."""
    for i in range(kinds.shape[0]):
        dim = dims[i]
        direction = sg[i, :dim] - s0[i, :dim]
        norm = max(np.sqrt(np.dot(direction, direction)), 1e-12)  # np.dot: numpy's norm, bit for bit
        for k in range(dim):
            sources[i, k] = s0[i, k] - offset * direction[k] / norm
            sinks[i, k] = sg[i, k]
        outside = sources[i, :dim] - rows[i, :dim]
        has_ball = kinds[i] != FREE
        source_images[i] = has_ball and np.sqrt(np.dot(outside, outside)) > rows[i, ROW_RADIUS]
        sink_images[i] = has_ball


@nb.njit(cache=True)
def place_sources(
    kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q0: np.ndarray, goal: np.ndarray,
    offset: float, sources: np.ndarray, sinks: np.ndarray, source_images: np.ndarray, sink_images: np.ndarray,
) -> None:
    """:func:`place` from cold inversions at q0 and goal (every model's, as maps.ModelMap.inverse)."""
    m = kinds.shape[0]
    aux = np.zeros(AUX)
    dists = np.zeros(m)
    grads = np.zeros((m, 3))
    s0 = np.zeros((m, 3))
    sg = np.zeros((m, 3))
    invert_all(kinds, rows, dims, table, q0, dists, grads, s0, aux)
    invert_all(kinds, rows, dims, table, goal, dists, grads, sg, aux)
    place(kinds, rows, dims, s0, sg, offset, sources, sinks, source_images, sink_images)


@nb.njit(cache=True)
def model_distances(kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray, table: np.ndarray, q: np.ndarray,
                    dists: np.ndarray, grads: np.ndarray) -> None:
    """d_i(q) and grad_q d_i (rows of grads) of every model, each inversion cold (:func:`invert_all`)."""
    invert_all(kinds, rows, dims, table, q, dists, grads, np.zeros((kinds.shape[0], 3)), np.zeros(AUX))
