"""Unit-speed integration of the fluid field with an honest termination code (numba kernel, no FCL inside).

Only the direction of q_dot is used (DESIGN §5): midpoint (RK2) steps along q_dot / |q_dot| of adaptive length
h = clamp(gain * d_min, step, max_step) rad, d_min the C-space distance to the nearest model surface or to the start
(long steps far from every obstacle, `step` near one and near the source), the last step shortened so it does not overshoot the goal. The loop stops when the goal is within `tol`, and reports a
stall (the last `window` steps stayed within a ball of 0.1 * window * h: oscillation at a stagnation point), a
vanishing speed, leaving the joint bounds, entering a model (d_i < 0, after projection failed) or running out of
steps.
"""

from __future__ import annotations

import enum

import numba as nb
import numpy as np

from fluidbench.fluid.maps import AUX
from fluidbench.fluid.superposition import field


REACHED, STALLED, STAGNATION, LEFT_BOUNDS, ENTERED_MODEL, MAX_STEPS, NUMERICAL = range(7)  # kernel codes


class Termination(enum.IntEnum):
    """Why the integration loop stopped (the kernel returns these codes as plain ints)."""

    REACHED = REACHED
    STALLED = STALLED
    STAGNATION = STAGNATION
    LEFT_BOUNDS = LEFT_BOUNDS
    ENTERED_MODEL = ENTERED_MODEL
    MAX_STEPS = MAX_STEPS
    NUMERICAL = NUMERICAL


MESSAGES = {
    Termination.REACHED: "reached the goal tolerance",
    Termination.STALLED: "stalled at a stagnation point (no progress over the stall window)",
    Termination.STAGNATION: "stalled at a stagnation point (flow speed vanished)",
    Termination.LEFT_BOUNDS: "left the joint bounds",
    Termination.ENTERED_MODEL: "entered an obstacle model",
    Termination.MAX_STEPS: "path-length limit reached without reaching the goal",
    Termination.NUMERICAL: "non-finite flow velocity",
}

SPEED_FLOOR = 1e-14
PROJECT_RAD = 1e-3  # rad outside the surface a projected step lands


@nb.njit(cache=True)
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


@nb.njit(cache=True)
def integrate(
    start: np.ndarray,
    goal: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    kinds: np.ndarray,
    rows: np.ndarray,
    dims: np.ndarray,
    table: np.ndarray,
    sources: np.ndarray,
    source_images: np.ndarray,
    sinks: np.ndarray,
    sink_images: np.ndarray,
    q_source: float,
    q_sink: float,
    moving_offset: float,
    band: float,
    step: float,
    max_step: float,
    gain: float,
    tol: float,
    max_steps: int,
    window: int,
    max_projections: int,
    path: np.ndarray,
) -> tuple[int, int, int, int, int]:
    """Integrate from start; waypoints go to path[0:count]. Returns (count, Termination code, field evaluations,
    model inversions, model flow terms): the last two summed over the field evaluations (superposition.field).

    A step that ends inside a model (d_i < 0: the blend of several models is not tangent to their union) is
    projected back along grad d_i to PROJECT_RAD outside, at most max_projections times per step; past that (or
    with max_projections = 0) the run ends with ENTERED_MODEL and the inside point is dropped.
    """
    n = start.shape[0]
    m = kinds.shape[0]
    dists = np.zeros(m)
    alphas = np.zeros(m)
    svals = np.zeros((m, 3))
    auxs = np.zeros((m, AUX))
    bounds = np.zeros(m)
    skipped = np.zeros(m, dtype=np.bool_)
    work = np.zeros((5, 3))
    f = np.zeros(n)
    mid = np.zeros(n)
    q = start.copy()
    for k in range(n):
        path[0, k] = q[k]
    count = 1
    evals = 0
    states = 0
    flows = 0
    projections = 0
    for _ in range(max_steps):
        used = field(q, goal, kinds, rows, dims, sources, source_images, sinks, sink_images, q_source, q_sink,
                     moving_offset, band, f, dists, alphas, svals, auxs, table, bounds, skipped, work)
        evals += 1
        states += used[0]
        flows += used[1]
        inside = False
        for i in range(m):
            if dists[i] < 0.0:
                inside = True
                if projections < max_projections and count > 1:
                    nn = 0.0
                    for k in range(dims[i]):
                        nn += auxs[i, 9 + k] ** 2
                    for k in range(dims[i]):
                        q[k] += (PROJECT_RAD - dists[i]) * auxs[i, 9 + k] / max(nn, 1e-12)
        if inside:
            if projections >= max_projections or count == 1:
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
        used = field(mid, goal, kinds, rows, dims, sources, source_images, sinks, sink_images, q_source, q_sink,
                     moving_offset, band, f, dists, alphas, svals, auxs, table, bounds, skipped, work)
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
