"""Unit-speed integration of the fluid field with an honest termination code (numba kernel, no FCL inside).

Only the direction of q_dot is used (docs/design.md, "The fluid planner"): midpoint (RK2) steps along q_dot / |q_dot|
of adaptive length h = clamp(gain * d_min, step, max_step) rad, d_min the C-space distance to the nearest model
surface or to the start (long steps far from every obstacle, `step` near one and near the source), the last step
shortened so it does not overshoot the goal. The loop stops when the goal is within `tol`, and reports a
stall (the last `window` steps stayed within a ball of 0.1 * window * h: oscillation at a stagnation point), a
vanishing speed, leaving the joint bounds, entering a model (d_i < 0, after projection failed) or running out of
steps.
"""

from __future__ import annotations

import enum
from typing import NamedTuple

import numba as nb
import numpy as np

from fluidbench.planning.fluid import settings as S
from fluidbench.planning.fluid.maps import AUX_NORMAL
from fluidbench.planning.fluid.superposition import FieldWork, Models, Placement, field, field_work

REACHED, STALLED, STAGNATION, LEFT_BOUNDS, ENTERED_MODEL, MAX_STEPS, NUMERICAL = range(7)  # kernel codes
CROSSED_OBSTACLE = 7  # never returned by the kernel: the planner's own check of the streamline rejected a step


class Termination(enum.IntEnum):
    """Why the integration loop stopped (the kernel returns these codes as plain ints; CROSSED_OBSTACLE is the
    planner's: a step the models allowed that its collision checker rejects, i.e. a sliver no model covers)."""

    REACHED = REACHED
    STALLED = STALLED
    STAGNATION = STAGNATION
    LEFT_BOUNDS = LEFT_BOUNDS
    ENTERED_MODEL = ENTERED_MODEL
    MAX_STEPS = MAX_STEPS
    NUMERICAL = NUMERICAL
    CROSSED_OBSTACLE = CROSSED_OBSTACLE


MESSAGES = {
    Termination.REACHED: "reached the goal tolerance",
    Termination.STALLED: "stalled at a stagnation point (no progress over the stall window)",
    Termination.STAGNATION: "stalled at a stagnation point (flow speed vanished)",
    Termination.LEFT_BOUNDS: "left the joint bounds",
    Termination.ENTERED_MODEL: "entered an obstacle model",
    Termination.MAX_STEPS: "path-length limit reached without reaching the goal",
    Termination.NUMERICAL: "non-finite flow velocity",
    Termination.CROSSED_OBSTACLE: "crossed an obstacle its models miss (its collision checker rejected a step)",
}

SPEED_FLOOR = 1e-14
PROJECT_RAD = 1e-3  # rad outside the surface a projected step lands
MAX_PROJECT_RAD = 0.1  # rad: a longer projection is refused (ENTERED_MODEL), it would jump through the model
VECTORS = 6  # the integrators' n-vectors in a workspace: k1, k2, k3, k4, x (bs23; integrate uses the first two)
# and q


class Workspace(NamedTuple):
    """An integration's work arrays (one piece's; numba types it as a named tuple)."""

    field: FieldWork  # superposition.field's
    vectors: np.ndarray  # (VECTORS, n) the integrator's n-vectors
    counters: np.ndarray  # (3,) int64: field evaluations, model inversions, model flow terms


@nb.njit(cache=True)
def workspace(m: int, n: int) -> Workspace:
    """Zeroed work arrays of an integration over m models in n joints. The caller allocates them once per piece: the
    integrators and the field run without numba's reference counting (``_nrt=False``: no allocation inside, and no
    atomic reference-count update for every array passed or viewed in their loops, a quarter of a solve's time
    before, docs/profile.md)."""
    return Workspace(field_work(m), np.zeros((VECTORS, n)), np.zeros(3, dtype=np.int64))


@nb.njit(cache=True, inline='always')
def _speed(f: np.ndarray, n: int) -> tuple[float, int]:
    """|f| and -1, or the termination code when the speed is not finite or vanishes."""
    speed = 0.0
    for k in range(n):
        speed += f[k] ** 2
    speed = np.sqrt(speed)
    if not np.isfinite(speed):
        return speed, NUMERICAL
    if speed < SPEED_FLOOR:
        return speed, STAGNATION
    return speed, -1


@nb.njit(cache=True, inline='always')
def _smallest(a: np.ndarray) -> float:
    """a.min() of a non-empty float array, NaN if any entry is (numpy's and numba's rule), without numba's
    array reduction (which needs its reference counting)."""
    out = a[0]
    if np.isnan(out):
        return out
    for i in range(1, a.shape[0]):
        if np.isnan(a[i]):
            return a[i]
        if a[i] < out:
            out = a[i]
    return out


@nb.njit(cache=True, _nrt=False)
def _project(q: np.ndarray, dists: np.ndarray, auxs: np.ndarray, dims: np.ndarray, move: bool) -> int:
    """0 if q is outside every model, else 1; with move, q is pushed along grad d_i of each model it is inside to
    PROJECT_RAD outside its surface (first order: d + (PROJECT_RAD - d) = PROJECT_RAD), unless that push would be
    longer than MAX_PROJECT_RAD (a step that landed deep inside, e.g. across a ray-cast piece's shadow boundary,
    where d jumps): then q stays and 2 is returned, and the run ends ENTERED_MODEL rather than jump."""
    inside = 0
    total = 0.0
    for i in range(dists.shape[0]):
        if dists[i] < 0.0:
            inside = 1
            nn = 0.0
            for k in range(dims[i]):
                nn += auxs[i, AUX_NORMAL + k] ** 2
            total += (PROJECT_RAD - dists[i]) / np.sqrt(max(nn, 1e-12))
    if inside == 0 or not move:
        return inside
    if total > MAX_PROJECT_RAD:
        return 2
    for i in range(dists.shape[0]):
        if dists[i] < 0.0:
            nn = 0.0
            for k in range(dims[i]):
                nn += auxs[i, AUX_NORMAL + k] ** 2
            for k in range(dims[i]):
                q[k] += (PROJECT_RAD - dists[i]) * auxs[i, AUX_NORMAL + k] / max(nn, 1e-12)
    return inside


@nb.njit(cache=True, _nrt=False)
def integrate(start: np.ndarray, goal: np.ndarray, models: Models, placement: Placement, settings: np.ndarray,
              max_steps: int, path: np.ndarray, ws: Workspace) -> tuple[int, int, int, int, int]:
    """Integrate from start; waypoints go to path[0:count]. Returns (count, Termination code, field evaluations,
    model inversions, model flow terms): the last two summed over the field evaluations (superposition.field).
    models, placement: the field's (superposition.field); settings: the fluid.settings slots (its STEP, MAX_STEP,
    GAIN, TOL, WINDOW, MAX_PROJECTIONS, BAND, bounds); ws: a fresh :func:`workspace` (start itself is not modified).

    A step that ends inside a model (d_i < 0: the blend of several models is not tangent to their union) is
    projected back along grad d_i to PROJECT_RAD outside, at most max_projections times per step; past that (or
    with max_projections = 0) the run ends with ENTERED_MODEL and the inside point is dropped.
    """
    n = start.shape[0]
    m = models.kinds.shape[0]
    lower, upper = settings[S.LOWER : S.LOWER + n], settings[S.UPPER : S.UPPER + n]
    band = settings[S.BAND]
    step, max_step, gain, tol = settings[S.STEP], settings[S.MAX_STEP], settings[S.GAIN], settings[S.TOL]
    window, max_projections = int(settings[S.WINDOW]), int(settings[S.MAX_PROJECTIONS])
    fw, vectors = ws.field, ws.vectors
    dists, auxs, dims = fw.dists, fw.auxs, models.dims
    f = vectors[0]
    mid = vectors[1]
    q = vectors[VECTORS - 1]
    for k in range(n):
        q[k] = start[k]
        path[0, k] = q[k]
    count = 1
    evals = 0
    states = 0
    flows = 0
    projections = 0
    for _ in range(max_steps):
        used = field(q, goal, models, placement, band, f, fw)
        evals += 1
        states += used[0]
        flows += used[1]
        inside = _project(q, dists, auxs, dims, projections < max_projections and count > 1)
        if inside:
            if projections >= max_projections or count == 1 or inside == 2:
                return count - 1 if count > 1 else count, ENTERED_MODEL, evals, states, flows
            projections += 1
            for k in range(n):
                path[count - 1, k] = q[k]
            continue
        projections = 0
        gap = 0.0
        for k in range(n):
            gap += (goal[k] - q[k]) ** 2
        gap = np.sqrt(gap)
        if gap <= tol:
            return count, REACHED, evals, states, flows
        speed, code = _speed(f, n)
        if code >= 0:
            return count, code, evals, states, flows
        nearest = 0.0  # distance from the start, near which the source curves the streamlines
        for k in range(n):
            nearest += (q[k] - start[k]) ** 2
        nearest = np.sqrt(nearest)
        for i in range(m):
            nearest = min(nearest, dists[i])
        h = min(max(step, gain * nearest), max_step, gap)
        for k in range(n):
            mid[k] = q[k] + 0.5 * h * f[k] / speed
        used = field(mid, goal, models, placement, band, f, fw)
        evals += 1
        states += used[0]
        flows += used[1]
        speed, code = _speed(f, n)
        if code >= 0:
            return count, code, evals, states, flows
        for k in range(n):
            q[k] += h * f[k] / speed
            if q[k] < lower[k] or q[k] > upper[k]:
                return count, LEFT_BOUNDS, evals, states, flows
            path[count, k] = q[k]
        count += 1
        if count > window:
            moved = 0.0
            for k in range(n):
                moved += (path[count - 1, k] - path[count - 1 - window, k]) ** 2
            if np.sqrt(moved) < 0.1 * window * step:
                return count, STALLED, evals, states, flows
    return count, MAX_STEPS, evals, states, flows


# Bogacki-Shampine 3(2) (Bogacki & Shampine 1989): stages at c = 0, 1/2, 3/4, 1; the third-order solution
# q1 = q + h (2/9 k1 + 1/3 k2 + 4/9 k3); the fourth stage k4 = f(q1) is the next step's k1 (FSAL) and gives the
# embedded second-order solution q + h (7/24 k1 + 1/4 k2 + 1/3 k3 + 1/8 k4), so the error estimate is
# h |E . k|, E = b - b_hat = (-5/72, 1/12, 1/9, -1/8). Three field evaluations per accepted step.
BS_E1, BS_E2, BS_E3, BS_E4 = -5.0 / 72.0, 1.0 / 12.0, 1.0 / 9.0, -1.0 / 8.0
SAFETY = 0.9  # step-size controller: h_new = h * clamp(SAFETY (tol / err)^(1/3), SHRINK, GROW)
SHRINK = 0.2
GROW = 1.5


@nb.njit(cache=True, inline='always')
def _unit_field(x: np.ndarray, goal: np.ndarray, models: Models, placement: Placement, band: float, out: np.ndarray,
                ws: Workspace) -> int:
    """out = q_dot / |q_dot| at x (superposition.field); ws.counters += (evaluations, inversions, flow terms).
    Returns -1, or the termination code of a non-finite or vanishing speed (out is then left unnormalised)."""
    used = field(x, goal, models, placement, band, out, ws.field)
    counters = ws.counters
    counters[0] += 1
    counters[1] += used[0]
    counters[2] += used[1]
    speed, code = _speed(out, x.shape[0])
    if code < 0:
        for k in range(x.shape[0]):
            out[k] /= speed
    return code


@nb.njit(cache=True, _nrt=False)
def integrate_bs23(start: np.ndarray, goal: np.ndarray, models: Models, placement: Placement, settings: np.ndarray,
                   max_steps: int, path: np.ndarray, ws: Workspace) -> tuple[int, int, int, int, int]:
    """integrate() with adaptive Bogacki-Shampine 3(2) steps on the unit-speed field; same arguments, outputs and codes.

    A step of length h from q is accepted when (a) its local error estimate is <= settings[ERROR_TOL] rad, (b) its
    end q1 is outside every model and (c) the chord q -> q1 stays within the clearance: its sag from the arc,
    ~ h |k4 - k1| / 8 (k1, k4 the unit tangents at its ends), is <= settings[SAG] (0.5: half) times the smaller
    model distance at its ends;
    otherwise h shrinks and the step is retried. A step of h <= `step` (the floor) is always accepted, and one that
    ends inside a model is then projected back out as in integrate() (at most max_projections times in a row).
    h <= max_step, and the last step is shortened onto the goal. At most max_steps attempts (accepted, rejected or
    projected) and max_length rad of path, else MAX_STEPS.
    """
    n = start.shape[0]
    lower, upper = settings[S.LOWER : S.LOWER + n], settings[S.UPPER : S.UPPER + n]
    band = settings[S.BAND]
    step, max_step, error_tol, tol = settings[S.STEP], settings[S.MAX_STEP], settings[S.ERROR_TOL], settings[S.TOL]
    max_length, sag_fraction = settings[S.MAX_LENGTH], settings[S.SAG]
    window, max_projections = int(settings[S.WINDOW]), int(settings[S.MAX_PROJECTIONS])
    fw, vectors, counters = ws
    dists, auxs, dims = fw.dists, fw.auxs, models.dims
    k1 = vectors[0]
    k2 = vectors[1]
    k3 = vectors[2]
    k4 = vectors[3]
    x = vectors[4]
    q = vectors[VECTORS - 1]
    for k in range(n):
        q[k] = start[k]
        path[0, k] = q[k]
    count = 1
    projections = 0
    length = 0.0
    h = step
    fresh = False  # k1 and d0 hold the field at q (FSAL)
    d0 = 0.0
    for _ in range(max_steps):
        if not fresh:
            code = _unit_field(q, goal, models, placement, band, k1, ws)
            inside = _project(q, dists, auxs, dims, projections < max_projections and count > 1)
            if inside:
                if projections >= max_projections or count == 1 or inside == 2:
                    return count - 1 if count > 1 else count, ENTERED_MODEL, counters[0], counters[1], counters[2]
                projections += 1
                for k in range(n):
                    path[count - 1, k] = q[k]
                continue
            projections = 0
            if code >= 0:
                return count, code, counters[0], counters[1], counters[2]
            d0 = _smallest(dists)
            fresh = True
        gap = 0.0
        for k in range(n):
            gap += (goal[k] - q[k]) ** 2
        gap = np.sqrt(gap)
        if gap <= tol:
            return count, REACHED, counters[0], counters[1], counters[2]
        if length >= max_length:
            return count, MAX_STEPS, counters[0], counters[1], counters[2]
        hh = min(h, max_step, gap)
        floor = hh <= step
        for k in range(n):
            x[k] = q[k] + 0.5 * hh * k1[k]
        code = _unit_field(x, goal, models, placement, band, k2, ws)
        if code >= 0:
            return count, code, counters[0], counters[1], counters[2]
        for k in range(n):
            x[k] = q[k] + 0.75 * hh * k2[k]
        code = _unit_field(x, goal, models, placement, band, k3, ws)
        if code >= 0:
            return count, code, counters[0], counters[1], counters[2]
        for k in range(n):
            x[k] = q[k] + hh * (2.0 / 9.0 * k1[k] + 1.0 / 3.0 * k2[k] + 4.0 / 9.0 * k3[k])
        code = _unit_field(x, goal, models, placement, band, k4, ws)
        d1 = _smallest(dists)
        err = 0.0
        turn = 0.0
        for k in range(n):
            err += (BS_E1 * k1[k] + BS_E2 * k2[k] + BS_E3 * k3[k] + BS_E4 * k4[k]) ** 2
            turn += (k4[k] - k1[k]) ** 2
        err = hh * np.sqrt(err)
        sag = hh * np.sqrt(turn) / 8.0
        good = code < 0 and err <= error_tol and d1 >= 0.0 and sag <= sag_fraction * min(d0, d1)
        factor = SAFETY * (error_tol / max(err, 1e-300)) ** (1.0 / 3.0) if code < 0 else SHRINK
        if not (good or floor):
            h = max(step, hh * max(SHRINK, min(factor, 0.5)))  # a rejected step always shrinks
            continue
        for k in range(n):
            if x[k] < lower[k] or x[k] > upper[k]:
                return count, LEFT_BOUNDS, counters[0], counters[1], counters[2]
            q[k] = x[k]
            path[count, k] = q[k]
        count += 1
        length += hh
        if code >= 0:
            return count, code, counters[0], counters[1], counters[2]
        h = hh * min(GROW, max(SHRINK, factor))
        fresh = d1 >= 0.0  # else re-evaluate at q to project it out
        if fresh:
            d0 = d1
            for k in range(n):
                k1[k] = k4[k]
        if count > window:
            moved = 0.0
            for k in range(n):
                moved += (path[count - 1, k] - path[count - 1 - window, k]) ** 2
            if np.sqrt(moved) < 0.1 * window * step:
                return count, STALLED, counters[0], counters[1], counters[2]
    return count, MAX_STEPS, counters[0], counters[1], counters[2]
