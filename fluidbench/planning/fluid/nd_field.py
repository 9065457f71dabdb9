"""A walls-only fluid planner for n-link arms (n = 2..7), built from nd_flow and nd_maps: a measured prototype of
what the `fluid` preset needs for more joints (not a preset: no boxes, no recovery).

Models (docs/design.md, "The flow in n dimensions"): for every wall, every joint j >= 2 that can reach the inflated
line k' = k - width/2 - margin gets the exact radial map of its set in (theta_1..theta_j) (nd_maps), one per 2 pi
image whose ball and cell meet the joint bounds (a set that wraps around an axis, L_j - 2 l_m >= k' for some
m <= j, is modelled cell by cell: nd_maps eq. W2); every joint-limit face is a plane (mirrored flow). Refused
(ValueError, "model not applicable"): link 1 reaching a wall (a slab, not a ball).

Field (the paper's eq. 5 in C-space, as fluid.superposition): q_dot = sum_i alpha_i J_i(s_i) v_i(s_i) with
alpha_i = prod_{j != i} d_j^4 / (d_i^4 + d_j^4) scaled to a largest weight of 1, v_i the n_i-D flow of nd_flow about
model i's ball (sink at f_i^-1(goal), source OFFSET_RAD behind f_i^-1(start)), the angles past n_i "linearly
interpolated" (v_k = (goal_k - q_k) |v| / |goal - q| over the first n_i angles), and within GUARD_RAD of a model the
inward normal component removed. Integration: unit-speed midpoint steps of clamp(GAIN d_min, STEP_RAD, MAX_STEP_RAD).
It stops within TOL_RAD of the goal (then a straight hop); on a stall (the best goal distance not improved by
STALL_GAIN_RAD over STALL_STEPS steps; within HOP_RAD of the goal a straight hop the exact checker accepts ends it);
on entering a model (after HALVINGS retries at half the step); on leaving the bounds; or after MAX_LENGTH_RAD.
A valid start or goal inside a model's inflation band leaves it by a radial hop of at most ESCAPE_RAD.
Every path is checked by the exact checker at RESOLUTION_RAD before it counts (`plan` reports it).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, replace

import numba as nb
import numpy as np

from fluidbench.planning.fluid.nd_flow import obstacle_flow_nd, plane_flow_nd
from fluidbench.planning.fluid.nd_maps import (AUX_SCALARS, AUX_SLOTS, RadialWallMap, apply_wall_jacobian, aux_size,
                                                wall_sets, wall_state)
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, path_checks, state_free
from fluidbench.world.problem import Problem
from fluidbench.world.scene import Wall

WALL = 1
PLANE = 2
OFFSET_RAD = 0.1
GUARD_RAD = 0.02
D_FLOOR = 1e-9
D_CEIL = 1e6
CULL = 1e-4
FAR = CULL ** -0.25  # a model this many times farther than the nearest has alpha <= CULL (eq. 5)
GAIN = 0.5
STEP_RAD = 0.01
MAX_STEP_RAD = 0.1
TOL_RAD = 0.02
HOP_RAD = 0.1
HALVINGS = 6  # a step entering a model is retried this many times, each at half the length
ESCAPE_RAD = 0.2  # the longest radial hop out of a model for a valid start or goal inside its inflation band
ESCAPE_PAD_RAD = 1e-3  # how far outside the model's surface the hop lands
STALL_STEPS = 400
STALL_GAIN_RAD = 1e-3
MAX_LENGTH_RAD = 200.0
RESOLUTION_RAD = 0.01
REACHED, STALLED, STAGNATION, LEFT_BOUNDS, ENTERED_MODEL, MAX_STEPS = range(6)
MESSAGES = ("reached the goal tolerance", "stalled (no progress over the stall window)", "flow speed vanished",
            "left the joint bounds", "entered an obstacle model", "path-length limit reached")


def row_size(n: int) -> int:
    """Floats in one model row for an n-joint arm: [0:n] centre, [n:2n] links, then k, R, R_out, axis, sign, value."""
    return 2 * n + 6


@dataclass(frozen=True)
class NdModels:
    """The models of one scene: kinds (m,) WALL or PLANE, rows (m, row_size(n)), dims (m,) angles each lives in."""

    kinds: np.ndarray
    rows: np.ndarray
    dims: np.ndarray
    names: tuple[str, ...]


def build_models(links: tuple[float, ...], width: float, walls: list[Wall], lower: np.ndarray, upper: np.ndarray,
                 margin_m: float = 0.005, shell_rad: float = 1.0) -> NdModels:
    """Wall joint-set models with their periodic images, and the joint-limit planes (module docstring)."""
    n = len(links)
    kinds, rows, dims, names = [], [], [], []
    for w, wall in enumerate(walls):
        for wset in wall_sets(links, width, wall, margin_m):
            label = f"wall[{w}] joint {wset.joint}"
            if wset.joint == 1:
                raise ValueError(f"model not applicable: {label}: link 1 reaches the wall (a slab, not a ball)")
            j = wset.joint
            proto = RadialWallMap(np.asarray(wset.links), wset.k, np.full(j, wset.beta), shell_rad)
            for shift in itertools.product((-1, 0, 1), repeat=j):
                centre = wset.beta + 2.0 * np.pi * np.asarray(shift, dtype=float)
                gap = np.maximum(0.0, np.maximum(lower[:j] - centre, centre - upper[:j]))
                if np.sqrt(gap @ gap) >= proto.big_r or np.any(gap >= np.pi):  # the ball, or the cell (eq. W2),
                    continue  # misses the bounds
                row = np.zeros(row_size(n))
                row[:j], row[n:n + j] = centre, wset.links
                row[2 * n:2 * n + 3] = wset.k, proto.big_r, proto.r_out
                kinds.append(WALL)
                rows.append(row)
                dims.append(j)
                names.append(f"{label} at {np.round(centre, 3).tolist()}")
    for axis in range(n):
        for sign, value in ((1.0, lower[axis]), (-1.0, upper[axis])):
            row = np.zeros(row_size(n))
            row[2 * n + 3:2 * n + 6] = axis, sign, value
            kinds.append(PLANE)
            rows.append(row)
            dims.append(n)
            names.append(f"joint {axis + 1} {'lower' if sign > 0 else 'upper'} limit")
    return NdModels(np.asarray(kinds, dtype=np.int64), np.asarray(rows, dtype=float), np.asarray(dims, dtype=np.int64),
                    tuple(names))


@nb.njit(cache=True)
def model_state(kind: int, row: np.ndarray, dim: int, n: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray) -> float:
    """d_i(q) (rad) and s_i = f_i^-1(q) into s[:dim]; aux: nd_maps' work array (a plane: its normal at [2n:3n])."""
    if kind == PLANE:
        axis = int(row[2 * n + 3])
        for k in range(n):
            s[k] = q[k]
            aux[2 * n + k] = 0.0
        aux[2 * n + axis] = row[2 * n + 4]
        return row[2 * n + 4] * (q[axis] - row[2 * n + 5])
    last = AUX_SLOTS * dim
    rho = aux[AUX_SLOTS * n + 3]  # the warm start lives at n's slot: the nd_maps layout is per dim
    aux[last + 3] = rho
    d = wall_state(q, row[0:dim], row[n:n + dim], row[2 * n], row[2 * n + 1], row[2 * n + 2], dim, s, aux)
    aux[AUX_SLOTS * n + 3] = aux[last + 3]
    return d


@nb.njit(cache=True)
def lower_bound(kind: int, row: np.ndarray, dim: int, n: int, q: np.ndarray) -> float:
    """A lower bound of d_i(q) without the radius solve (rad): |q - c| - R for a wall model (rho <= R), the exact d
    of a plane."""
    if kind == PLANE:
        return row[2 * n + 4] * (q[int(row[2 * n + 3])] - row[2 * n + 5])
    r2 = 0.0
    for k in range(dim):
        r2 += (q[k] - row[k]) ** 2
    return np.sqrt(r2) - row[2 * n + 1]


@nb.njit(cache=True)
def field(q: np.ndarray, goal: np.ndarray, kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray,
          sources: np.ndarray, sinks: np.ndarray, images: np.ndarray, out: np.ndarray, dists: np.ndarray,
          weights: np.ndarray, d4: np.ndarray, skipped: np.ndarray, svals: np.ndarray, auxs: np.ndarray,
          work: np.ndarray) -> float:
    """C-space direction field at q into out[:n] (eq. 5, module docstring); returns min_i d_i (rad).
    images (m, 2) bool: source and sink imaged; dists, weights, d4 (m,), skipped (m,) bool, svals (m, n),
    auxs (m, aux_size(n)) and work (4, n): work arrays. A model whose lower bound exceeds FAR times the nearest
    exact distance (and the guard band) has alpha <= CULL: it keeps the bound as its d_i and gets no flow."""
    n = q.shape[0]
    m = kinds.shape[0]
    v = work[0]
    w = work[1]
    for k in range(n):
        out[k] = 0.0
    reference = np.inf
    nearest = -1
    for i in range(m):
        dists[i] = lower_bound(kinds[i], rows[i], dims[i], n, q)
        if kinds[i] == PLANE:
            model_state(kinds[i], rows[i], dims[i], n, q, svals[i], auxs[i])
            reference = min(reference, dists[i])
        elif nearest < 0 or dists[i] < dists[nearest]:
            nearest = i
    if nearest >= 0:
        dists[nearest] = model_state(kinds[nearest], rows[nearest], dims[nearest], n, q, svals[nearest],
                                     auxs[nearest])
        reference = min(reference, dists[nearest])
    d_min = reference
    for i in range(m):
        skipped[i] = False
        if kinds[i] == PLANE or i == nearest:
            continue
        if dists[i] > FAR * max(reference, 0.0) and dists[i] > GUARD_RAD:
            skipped[i] = True
            continue
        dists[i] = model_state(kinds[i], rows[i], dims[i], n, q, svals[i], auxs[i])
        d_min = min(d_min, dists[i])
    for i in range(m):  # d_i^4 of eq. 5, clamped
        d4[i] = min(max(dists[i], D_FLOOR), D_CEIL) ** 4
    top = 0.0
    for i in range(m):
        weights[i] = 0.0
        if skipped[i]:
            continue
        alpha = 1.0
        for j in range(m):
            if j != i:
                alpha *= d4[j] / (d4[i] + d4[j])
        weights[i] = alpha
        top = max(top, alpha)
    for i in range(m):
        weight = weights[i] / top
        if weight < CULL:
            continue
        dim = dims[i]
        if kinds[i] == PLANE:
            plane_flow_nd(svals[i], int(rows[i, 2 * n + 3]), rows[i, 2 * n + 5], n, sources[i], 1.0, sinks[i], 1.0,
                          v, w)
            for k in range(n):
                w[k] = v[k]
        else:
            obstacle_flow_nd(svals[i], rows[i, 0:dim], rows[i, 2 * n + 1], dim, sources[i], 1.0, images[i, 0],
                             sinks[i], 1.0, images[i, 1], v, work[2:4])
            apply_wall_jacobian(auxs[i], dim, v, w)  # w[:dim] = J_i v (the map's Jacobian at s_i)
        speed = 0.0
        gap = 0.0
        for k in range(dim):
            out[k] += weight * w[k]
            speed += w[k] ** 2
            gap += (goal[k] - q[k]) ** 2
        speed = np.sqrt(speed)
        gap = max(np.sqrt(gap), D_FLOOR)
        for k in range(dim, n):
            out[k] += weight * (goal[k] - q[k]) * speed / gap
    for _ in range(3):  # the guard: drop the inward normal component near a surface (cyclic projections)
        for i in range(m):
            if 0.0 <= dists[i] < GUARD_RAD:
                dim = dims[i]
                off = 2 * dim if kinds[i] == WALL else 2 * n
                nn = 0.0
                dot = 0.0
                for k in range(dim):
                    nn += auxs[i, off + k] ** 2
                    dot += out[k] * auxs[i, off + k]
                if nn > 0.0 and dot < 0.0:
                    for k in range(dim):
                        out[k] -= dot * auxs[i, off + k] / nn
    return d_min


@nb.njit(cache=True)
def integrate(q0: np.ndarray, goal: np.ndarray, lower: np.ndarray, upper: np.ndarray, kinds: np.ndarray,
              rows: np.ndarray, dims: np.ndarray, sources: np.ndarray, sinks: np.ndarray, images: np.ndarray,
              path: np.ndarray) -> tuple[int, int]:
    """Unit-speed midpoint steps from q0 (module docstring) into the rows of path; returns (rows written, code)."""
    n = q0.shape[0]
    m = kinds.shape[0]
    dists = np.zeros(m)
    weights = np.zeros(m)
    d4 = np.zeros(m)
    skipped = np.zeros(m, dtype=np.bool_)
    svals = np.zeros((m, n))
    auxs = np.zeros((m, AUX_SLOTS * n + AUX_SCALARS))
    work = np.zeros((4, n))
    f = np.zeros(n)
    f0 = np.zeros(n)
    mid = np.zeros(n)
    q = q0.copy()
    path[0] = q
    count = 1
    length = 0.0
    best = np.inf
    since = 0
    while True:
        gap = np.sqrt(np.sum((goal - q) ** 2))
        if gap < TOL_RAD:
            path[count] = goal
            return count + 1, REACHED
        if gap < best - STALL_GAIN_RAD:
            best = gap
            since = 0
        else:
            since += 1
            if since > STALL_STEPS:
                return count, STALLED
        if length > MAX_LENGTH_RAD or count >= path.shape[0] - 1:
            return count, MAX_STEPS
        d_min = field(q, goal, kinds, rows, dims, sources, sinks, images, f, dists, weights, d4, skipped, svals, auxs,
                      work)
        h = min(max(GAIN * d_min, STEP_RAD), MAX_STEP_RAD, gap)
        speed = np.sqrt(np.sum(f ** 2))
        if not speed > 1e-14:
            return count, STAGNATION
        f0[:] = f / speed
        entered = True
        for _ in range(HALVINGS + 1):  # a step that enters a model is retried at half the length
            mid[:] = q + 0.5 * h * f0
            field(mid, goal, kinds, rows, dims, sources, sinks, images, f, dists, weights, d4, skipped, svals, auxs,
                  work)
            speed = np.sqrt(np.sum(f ** 2))
            if not speed > 1e-14:
                return count, STAGNATION
            new = q + h * f / speed
            if np.any(new < lower) or np.any(new > upper):
                return count, LEFT_BOUNDS
            entered = False
            for i in range(m):  # rho <= R: only a model whose bound is not positive can hold q
                if lower_bound(kinds[i], rows[i], dims[i], n, new) <= 0.0 and model_state(
                        kinds[i], rows[i], dims[i], n, new, svals[i], auxs[i]) < 0.0:
                    entered = True
                    break
            if not entered:
                break
            h *= 0.5
        if entered:
            return count, ENTERED_MODEL
        q = new
        length += h
        path[count] = q
        count += 1


def _escape(models: NdModels, q: np.ndarray, world: np.ndarray, label: str,
            resolution_rad: float = RESOLUTION_RAD) -> np.ndarray:
    """q itself if it lies outside every model, else the end of the radial hops (at most ESCAPE_RAD each, landing
    ESCAPE_PAD_RAD outside) that take a valid q out of the models whose inflation band holds it, each hop accepted
    by the exact checker at resolution_rad; ValueError "model not applicable" where none applies."""
    n = len(q)
    aux, s = np.zeros(aux_size(n)), np.zeros(n)
    out = q
    for _ in range(len(models.names)):
        for i in range(len(models.names)):
            kind, row, dim = int(models.kinds[i]), models.rows[i], int(models.dims[i])
            aux[:] = 0.0
            d = model_state(kind, row, dim, n, out, s, aux)
            if d < 0.0:
                break
        else:
            return out
        hop = out.copy()
        hop[:dim] = row[:dim] + (aux[AUX_SLOTS * dim + 3] + ESCAPE_PAD_RAD) * aux[:dim]  # c + (rho + pad) u
        if kind != WALL or -d + ESCAPE_PAD_RAD > ESCAPE_RAD or not state_free(out, world) or path_checks(
                np.stack([out, hop]), resolution_rad, world)[0] >= 0:
            raise ValueError(f"model not applicable: the {label} lies inside {models.names[i]}")
        out = hop
    raise ValueError(f"model not applicable: the {label} lies inside the models' overlap")


@dataclass(frozen=True)
class NdResult:
    """One query: the path (rows, rad), the termination code and message, whether the exact checker accepts every
    motion at RESOLUTION_RAD, the models' count, and setup / solve times (s)."""

    path: np.ndarray
    code: int
    message: str
    valid: bool
    models: int
    setup_s: float
    solve_s: float

    @property
    def solved(self) -> bool:
        return self.code == REACHED and self.valid


def plan(arm: PlanarArm, walls: list[Wall], lower: np.ndarray, upper: np.ndarray, start: np.ndarray,
         goal: np.ndarray, resolution_rad: float = RESOLUTION_RAD) -> NdResult:
    """Plan start -> goal (rad) among walls for an n-link arm, motions certified at resolution_rad; raises ValueError
    where a model does not apply. Its setup_s counts the models' build (:func:`build_models`) too."""
    t0 = time.perf_counter()
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    models = build_models(arm.links, arm.width, walls, lower, upper)
    world = pack_world(arm, walls)
    built = time.perf_counter() - t0
    result = plan_among(models, world, lower, upper, start, goal, resolution_rad)
    return replace(result, setup_s=result.setup_s + built)


def plan_among(models: NdModels, world: np.ndarray, lower: np.ndarray, upper: np.ndarray, start: np.ndarray,
               goal: np.ndarray, resolution_rad: float = RESOLUTION_RAD) -> NdResult:
    """Plan start -> goal (rad) among built models (their world packed by exact_checker.pack_world), motions
    certified at resolution_rad; raises ValueError "model not applicable" where a start or goal lies inside a model
    no hop leaves. setup_s: placing the sources and sinks (s); solve_s: the integration and its checks (s)."""
    t0 = time.perf_counter()
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    n = len(start)
    m = len(models.names)
    sources, sinks = np.zeros((m, n)), np.zeros((m, n))
    images = np.zeros((m, 2), dtype=np.bool_)
    first = _escape(models, start, world, "start", resolution_rad)
    last = _escape(models, goal, world, "goal", resolution_rad)
    aux = np.zeros(aux_size(n))
    s0, sg = np.zeros(n), np.zeros(n)
    for i in range(m):
        kind, row, dim = int(models.kinds[i]), models.rows[i], int(models.dims[i])
        model_state(kind, row, dim, n, first, s0, aux)
        aux[:] = 0.0
        model_state(kind, row, dim, n, last, sg, aux)
        aux[:] = 0.0
        direction = sg[:dim] - s0[:dim]
        sources[i, :dim] = s0[:dim] - OFFSET_RAD * direction / max(np.linalg.norm(direction), 1e-12)
        sinks[i, :dim] = sg[:dim]
        if kind == WALL:
            images[i] = np.linalg.norm(sources[i, :dim] - row[:dim]) > row[2 * n + 1], True
    setup = time.perf_counter() - t0
    t1 = time.perf_counter()
    path = np.zeros((int(MAX_LENGTH_RAD / STEP_RAD) + 2, n))
    count, code = integrate(first, last, lower, upper, models.kinds, models.rows, models.dims, sources, sinks, images,
                            path)
    path = path[:count].copy()
    if code == STALLED and np.linalg.norm(path[-1] - last) < HOP_RAD and path_checks(
            np.stack([path[-1], last]), resolution_rad, world)[0] < 0:
        path, code = np.vstack([path, last]), REACHED  # a stall next to the goal: the checked straight hop
    if first is not start:
        path = np.vstack([start, path])
    if code == REACHED and last is not goal:
        path = np.vstack([path, goal])
    valid = bool(state_free(path[-1], world)) and path_checks(path, resolution_rad, world)[0] < 0
    return NdResult(path, code, MESSAGES[code], valid, m, setup, time.perf_counter() - t1)


def plan_problem(problem: Problem, start: np.ndarray, goal: np.ndarray) -> NdResult:
    """:func:`plan` on a loaded problem (any number of joints): walls only and bounded joints, else ValueError
    "model not applicable: ..."."""
    for i, obstacle in enumerate(problem.obstacles):
        if not isinstance(obstacle, Wall):
            raise ValueError(f"model not applicable: obstacles[{i}] is a {type(obstacle).__name__}: nd_field models "
                             "walls only")
    if any(problem.bounds.wrap):
        raise ValueError("model not applicable: continuous (wrap) joints")
    return plan(problem.arm, list(problem.obstacles), problem.bounds.lower, problem.bounds.upper, start, goal)


def two_walls(n: int, offset_m: float | None = None, reach_m: float = 3.0,
              width_m: float = 0.04) -> tuple[PlanarArm, list[Wall]]:
    """The study's scenes: n equal links of total reach_m between walls at x = +-offset_m. offset_m None: where
    every joint set has an eq. W1 model (no set wraps), k' = reach max(n - 1.5, 1.25) / n; the paper's walls are
    offset_m = 1.25 (its links are 1 m: reach 3 m)."""
    arm = PlanarArm(tuple([reach_m / n] * n), width_m)
    k = reach_m * max(n - 1.5, 1.25) / n + width_m / 2 + 0.005 if offset_m is None else offset_m
    return arm, [Wall((k, 0.0), (-1.0, 0.0)), Wall((-k, 0.0), (1.0, 0.0))]


def study(dims: range = range(2, 8), offset_m: float | None = None, queries: int = 40, seed: int = 0) -> list[dict]:
    """Per n: `queries` random valid start/goal pairs in [-pi, pi]^n whose straight line the exact checker rejects
    (pairs whose start or goal no escape hop takes out of a model are counted and skipped), planned on
    :func:`two_walls`; each path re-checked with FCL (Scene.path_valid). Returns one summary row per n."""
    from fluidbench.world.scene import Scene

    out = []
    for n in dims:
        arm, walls = two_walls(n, offset_m)
        lower, upper = np.full(n, -np.pi), np.full(n, np.pi)
        rng = np.random.default_rng([seed, n])
        world, scene = pack_world(arm, walls), Scene(arm, walls)
        solved, inside, steps, solve_ms, ratio, models = 0, 0, [], [], [], 0
        done = 0
        while done < queries:
            a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
            if not (state_free(a, world) and state_free(b, world)):
                continue
            if path_checks(np.stack([a, b]), RESOLUTION_RAD, world)[0] < 0:
                continue  # the straight line is free: a trivial query
            try:
                result = plan(arm, walls, lower, upper, a, b)
            except ValueError:
                inside += 1
                continue
            done += 1
            models = result.models
            solve_ms.append(1e3 * result.solve_s)
            steps.append(len(result.path))
            if result.solved and scene.path_valid(result.path):
                solved += 1
                ratio.append(np.linalg.norm(np.diff(result.path, axis=0), axis=1).sum() / np.linalg.norm(b - a))
        out.append({"n": n, "models": models, "solved": solved, "queries": queries, "inside_band": inside,
                    "median_solve_ms": float(np.median(solve_ms)),
                    "us_per_step": float(np.median(np.asarray(solve_ms) * 1e3 / np.asarray(steps))),
                    "median_length_ratio": float(np.median(ratio)) if ratio else float("nan")})
    return out


if __name__ == "__main__":
    for title, dims, offset in (("walls where no set wraps (eq. W1)", range(2, 8), None),
                                ("the paper's walls at x = +-1.25 m (wrapping sets: eq. W2)", range(3, 8), 1.25)):
        print(f"\n{title}\n")
        print("| n | models | solved (FCL-valid) | start/goal refused | median solve ms | us a step | "
              "length / straight |")
        print("|--:|--:|--:|--:|--:|--:|--:|")
        for r in study(dims, offset):
            print(f"| {r['n']} | {r['models']} | {r['solved']}/{r['queries']} | {r['inside_band']} | "
                  f"{r['median_solve_ms']:.1f} | {r['us_per_step']:.0f} | {r['median_length_ratio']:.2f} |")
