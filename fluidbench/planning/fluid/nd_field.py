"""The fluid planner for n-link arms (n = 2..7), built from nd_flow, nd_maps and nd_pieces (fluid.nd_planner puts it
behind the planner contract; no recovery strategies).

Models (docs/design.md, "The flow in n dimensions"): for every wall, every joint j >= 2 that can reach the inflated
line k' = k - width/2 - margin gets the exact radial map of its set in (theta_1..theta_j) (nd_maps), one per 2 pi
image whose ball and cell meet the joint bounds (a set that wraps around an axis, L_j - 2 l_m >= k' for some
m <= j, is modelled cell by cell: nd_maps eq. W2); every joint-limit face is a plane (mirrored flow); every interval
of theta_1 in which link 1 comes within the margin of an obstacle is a slab (its face on q's side a plane). Boxes,
disks and polygons (each convex part) get ray-cast star pieces per solve, where the path first meets them
(nd_pieces; :func:`plan_among`): no lattice, so setup does not grow with the number of links.

Field (the paper's eq. 5 in C-space, as fluid.superposition): q_dot = sum_i alpha_i J_i(s_i) v_i(s_i) with
alpha_i = prod_{j != i} d_j^4 / (d_i^4 + d_j^4) scaled to a largest weight of 1, v_i the n_i-D flow of nd_flow about
model i's ball (sink at f_i^-1(goal), source OFFSET_RAD behind f_i^-1(start)), the angles past n_i "linearly
interpolated" (v_k = (goal_k - q_k) |v| / |goal - q| over the first n_i angles), and within GUARD_RAD of a model the
inward normal component removed (the joint limits' and slabs' exactly: see field). Integration: unit-speed midpoint steps of clamp(GAIN d_min, STEP_RAD, MAX_STEP_RAD).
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
from dataclasses import field as dataclass_field

import numba as nb
import numpy as np

from fluidbench.planning.fluid.nd_flow import obstacle_flow_nd, plane_flow_nd
from fluidbench.planning.fluid.nd_maps import (AUX_SCALARS, AUX_SLOTS, RadialWallMap, apply_wall_jacobian, aux_size,
                                                wall_sets, wall_state)
from fluidbench.planning.fluid.nd_pieces import piece_cap, piece_gap, piece_rho, piece_state
from fluidbench.planning.fluid.raycast import RayOptions, _table_block, convex_parts, link1_intervals
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, path_checks, state_free
from fluidbench.world.problem import Problem
from fluidbench.world.scene import Obstacle, Wall

WALL = 1
PLANE = 2
PIECE = 3
SLAB = 4
OFFSET_RAD = 0.1
GUARD_RAD = 0.02
GUARD_SWEEPS = 12  # the guard's cyclic projections: at most this many sweeps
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
PIECE_ROUNDS = 40  # a solve adds at most this many pieces (one each time its path meets a bounded obstacle)
PIECE_SCAN_RAD = 0.01  # the scan step of link m's interval of theta_m through a contact (a piece's centre)
RECOVERIES = 6  # stops (a stall, a vanished speed, an exit from the bounds, a model entered elsewhere than a piece)
SUBGOAL_RAD = 1.5  # from by a subgoal within this of where it stopped (the 3-link planner's subgoal_rad)
SUBGOAL_TRIES = 20
SUBGOAL_PICKS = 3  # valid draws a subgoal is chosen from (the one farthest from the earlier stops)
PIECE_MARGIN_M = 0.03  # m: a piece holds the states with a link this close to the part (rounder, fewer contacts)
PIECE_CAP_RAD = 1.6  # the longest piece radius (fluid.raycast's cap_rad)
REACHED, STALLED, STAGNATION, LEFT_BOUNDS, ENTERED_MODEL, MAX_STEPS = range(6)
MESSAGES = ("reached the goal tolerance", "stalled (no progress over the stall window)", "flow speed vanished",
            "left the joint bounds", "entered an obstacle model", "path-length limit reached")


def row_size(n: int) -> int:
    """Floats in one model row for an n-joint arm: [0:n] centre, [n:2n] links, then k (a piece: its table block's
    first row; a slab: its low end), R (a slab: its high end), R_out, axis, sign, value (a plane's: free where
    sign (q_axis - value) > 0)."""
    return 2 * n + 6


@dataclass(frozen=True)
class NdModels:
    """The models of one scene: kinds (m,) WALL, PLANE, PIECE or SLAB, rows (m, row_size(n)), dims (m,) angles each
    lives in, names; table: the pieces' fluid.linkset blocks (one dummy row first); parts: per convex part of a bounded
    obstacle its label and block that a solve's pieces copy (fluid.nd_pieces); links: the arm's link lengths (m)."""

    kinds: np.ndarray
    rows: np.ndarray
    dims: np.ndarray
    names: tuple[str, ...]
    table: np.ndarray = dataclass_field(default_factory=lambda: np.zeros((1, 4)))
    parts: tuple[tuple[str, np.ndarray], ...] = ()
    links: tuple[float, ...] = ()

    def with_piece(self, row: np.ndarray, dim: int, name: str, block: np.ndarray) -> NdModels:
        """These models and one more piece (its row's k slot set to where its block lands in the table)."""
        n = (len(row) - 6) // 2
        row = row.copy()
        row[2 * n] = len(self.table)
        return replace(self, kinds=np.append(self.kinds, PIECE), rows=np.vstack([self.rows, row]),
                       dims=np.append(self.dims, dim), names=(*self.names, name),
                       table=np.ascontiguousarray(np.vstack([self.table, block])))


    def with_cap(self, i: int, cap: float) -> NdModels:
        """These models with piece i's cap (rad) lowered to `cap` (and its R, R_out with it)."""
        n = len(self.links)
        rows, table = self.rows.copy(), self.table.copy()
        table[int(rows[i, 2 * n]) + 1, 3] = cap
        shell = rows[i, 2 * n + 2] - rows[i, 2 * n + 1]
        rows[i, 2 * n + 1] = cap + 1e-3  # rho <= cap
        rows[i, 2 * n + 2] = rows[i, 2 * n + 1] + shell
        return replace(self, rows=rows, table=table)


def build_models(links: tuple[float, ...], width: float, obstacles: list[Obstacle], lower: np.ndarray,
                 upper: np.ndarray, margin_m: float = 0.005, shell_rad: float = 1.0) -> NdModels:
    """Wall joint-set models with their periodic images, the joint-limit planes, a slab for every interval of
    theta_1 in which link 1 comes within the margin of an obstacle (fluid.raycast.link1_intervals), and the block of
    every convex part of a bounded obstacle (its pieces come per solve: :func:`plan_among`)."""
    n = len(links)
    arm = PlanarArm(tuple(links), width)
    kinds, rows, dims, names = [], [], [], []
    parts = []

    def slab(name: str, part: object) -> None:  # link 1's intervals of theta_1 within the margin of the part
        for low, high in link1_intervals(arm, part, float(lower[0]), float(upper[0]), margin_m, RayOptions()):
            row = np.zeros(row_size(n))
            row[2 * n], row[2 * n + 1], row[2 * n + 3] = low, high, 0
            kinds.append(SLAB)
            rows.append(row)
            dims.append(n)
            names.append(f"{name} link 1 slab [{low:.4g}, {high:.4g}] rad of theta_1")

    for w, obstacle in enumerate(obstacles):
        if not isinstance(obstacle, Wall):
            for label, part in convex_parts(obstacle):
                name = f"{obstacle.TYPE}[{w}]{label}"
                slab(name, part)
                parts.append((name, _table_block(arm, part, 2, n, margin_m, RayOptions())))
            continue
        wall = obstacle
        for wset in wall_sets(links, width, wall, margin_m):
            label = f"wall[{w}] joint {wset.joint}"
            if wset.joint == 1:
                slab(f"wall[{w}]", wall)
                continue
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
                    tuple(names), parts=tuple(parts), links=tuple(float(x) for x in links))


@nb.njit(cache=True)
def model_state(kind: int, row: np.ndarray, dim: int, n: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray,
                table: np.ndarray) -> float:
    """d_i(q) (rad) and s_i = f_i^-1(q) into s[:dim]; aux: nd_maps' work array (a plane: its normal at [2n:3n]);
    table: the pieces' blocks."""
    if kind == PLANE or kind == SLAB:
        axis = int(row[2 * n + 3])
        sign, value = face(kind, row, n, q)
        for k in range(n):
            s[k] = q[k]
            aux[2 * n + k] = 0.0
        aux[2 * n + axis] = sign
        return sign * (q[axis] - value)
    last = AUX_SLOTS * dim
    rho = aux[AUX_SLOTS * n + 3]  # the warm start lives at n's slot: the nd_maps layout is per dim
    aux[last + 3] = rho
    if kind == PIECE:
        d = piece_state(q, row[0:dim], row[n:2 * n], table, int(row[2 * n]), row[2 * n + 1], row[2 * n + 2], dim, s,
                        aux)
    else:
        d = wall_state(q, row[0:dim], row[n:n + dim], row[2 * n], row[2 * n + 1], row[2 * n + 2], dim, s, aux)
    aux[AUX_SLOTS * n + 3] = aux[last + 3]
    return d


@nb.njit(cache=True)
def face(kind: int, row: np.ndarray, n: int, q: np.ndarray) -> tuple[float, float]:
    """(sign, value) of the face an identity model (PLANE, SLAB) shows q: a plane's own; a slab low <= q_axis <= high
    (link 1 reaching an obstacle) shows the face on q's side, -1 at low (free below it) or +1 at high, so that
    d = sign (q_axis - value) = max(low - q_axis, q_axis - high) is its signed distance."""
    if kind == PLANE:
        return row[2 * n + 4], row[2 * n + 5]
    x = q[int(row[2 * n + 3])]
    if row[2 * n] - x >= x - row[2 * n + 1]:
        return -1.0, row[2 * n]
    return 1.0, row[2 * n + 1]


@nb.njit(cache=True)
def lower_bound(kind: int, row: np.ndarray, dim: int, n: int, q: np.ndarray) -> float:
    """A lower bound of d_i(q) without the radius solve (rad): |q - c| - R for a wall model or piece (rho <= R),
    the exact d of a plane or slab."""
    if kind == PLANE or kind == SLAB:
        sign, value = face(kind, row, n, q)
        return sign * (q[int(row[2 * n + 3])] - value)
    r2 = 0.0
    for k in range(dim):
        r2 += (q[k] - row[k]) ** 2
    return np.sqrt(r2) - row[2 * n + 1]


@nb.njit(cache=True)
def field(q: np.ndarray, goal: np.ndarray, kinds: np.ndarray, rows: np.ndarray, dims: np.ndarray,
          sources: np.ndarray, sinks: np.ndarray, images: np.ndarray, out: np.ndarray, dists: np.ndarray,
          weights: np.ndarray, d4: np.ndarray, skipped: np.ndarray, svals: np.ndarray, auxs: np.ndarray,
          work: np.ndarray, table: np.ndarray) -> float:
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
        if kinds[i] == PLANE or kinds[i] == SLAB:
            model_state(kinds[i], rows[i], dims[i], n, q, svals[i], auxs[i], table)
            reference = min(reference, dists[i])
        elif nearest < 0 or dists[i] < dists[nearest]:
            nearest = i
    if nearest >= 0:
        dists[nearest] = model_state(kinds[nearest], rows[nearest], dims[nearest], n, q, svals[nearest],
                                     auxs[nearest], table)
        reference = min(reference, dists[nearest])
    d_min = reference
    for i in range(m):
        skipped[i] = False
        if kinds[i] == PLANE or kinds[i] == SLAB or i == nearest:
            continue
        if dists[i] > FAR * max(reference, 0.0) and dists[i] > GUARD_RAD:
            skipped[i] = True
            continue
        dists[i] = model_state(kinds[i], rows[i], dims[i], n, q, svals[i], auxs[i], table)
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
        if kinds[i] == PLANE or kinds[i] == SLAB:
            plane_flow_nd(svals[i], int(rows[i, 2 * n + 3]), face(kinds[i], rows[i], n, q)[1], n, sources[i], 1.0,
                          sinks[i], 1.0, v, w)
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
    # The guard: within GUARD_RAD of a model drop the inward normal component (q_dot . n >= 0), by cyclic
    # projections until a sweep changes nothing. The faces of planes and slabs have coordinate normals: one whose
    # component points inward is set to 0 and that axis is held at 0 from then on (held[k] = 1), and the curved
    # models are projected with their normals' held components dropped. For v with v_held = 0 that normal n' gives
    # n' . v = n . v, so every projection keeps the faces' constraints exact and meets its own (an active set: at a
    # joint limit beside a model the projection is the exact one onto both, and the field never points out of the
    # bounds there).
    held = work[2]
    for k in range(n):
        held[k] = 0.0
    for _ in range(GUARD_SWEEPS):
        moved = False
        for i in range(m):  # the faces last in a sweep: at its end they hold whatever the curved ones did
            if not 0.0 <= dists[i] < GUARD_RAD or kinds[i] == PLANE or kinds[i] == SLAB:
                continue
            dim = dims[i]
            off = 2 * dim
            nn = 0.0
            dot = 0.0
            for k in range(dim):
                normal = auxs[i, off + k] * (1.0 - held[k])
                nn += normal ** 2
                dot += out[k] * normal
            if nn > 0.0 and dot < 0.0:
                moved = True
                for k in range(dim):
                    out[k] -= dot * auxs[i, off + k] * (1.0 - held[k]) / nn
        for i in range(m):
            if 0.0 <= dists[i] < GUARD_RAD and (kinds[i] == PLANE or kinds[i] == SLAB):
                axis = int(rows[i, 2 * n + 3])
                if out[axis] * auxs[i, 2 * n + axis] < 0.0:
                    out[axis] = 0.0
                    held[axis] = 1.0
                    moved = True
        if not moved:
            break
    return d_min


@nb.njit(cache=True)
def integrate(q0: np.ndarray, goal: np.ndarray, lower: np.ndarray, upper: np.ndarray, kinds: np.ndarray,
              rows: np.ndarray, dims: np.ndarray, sources: np.ndarray, sinks: np.ndarray, images: np.ndarray,
              path: np.ndarray, table: np.ndarray) -> tuple[int, int]:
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
                      work, table)
        h = min(max(GAIN * d_min, STEP_RAD), MAX_STEP_RAD, gap)
        speed = np.sqrt(np.sum(f ** 2))
        if not speed > 1e-14:
            return count, STAGNATION
        f0[:] = f / speed
        entered = True
        for _ in range(HALVINGS + 1):  # a step that enters a model is retried at half the length
            mid[:] = q + 0.5 * h * f0
            field(mid, goal, kinds, rows, dims, sources, sinks, images, f, dists, weights, d4, skipped, svals, auxs,
                  work, table)
            speed = np.sqrt(np.sum(f ** 2))
            if not speed > 1e-14:
                return count, STAGNATION
            new = q + h * f / speed
            if np.any(new < lower) or np.any(new > upper):
                return count, LEFT_BOUNDS
            entered = False
            for i in range(m):  # rho <= R: only a model whose bound is not positive can hold q
                if lower_bound(kinds[i], rows[i], dims[i], n, new) <= 0.0 and model_state(
                        kinds[i], rows[i], dims[i], n, new, svals[i], auxs[i], table) < 0.0:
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
            resolution_rad: float = RESOLUTION_RAD) -> tuple[np.ndarray, int]:
    """q itself if it lies outside every model, else the end of the radial hops (at most ESCAPE_RAD each, landing
    ESCAPE_PAD_RAD outside) that take a valid q out of the models whose inflation band holds it, each hop accepted
    by the exact checker at resolution_rad; ValueError "model not applicable" where none applies. Also the exact
    checker's state checks made."""
    n = len(q)
    aux, s = np.zeros(aux_size(n)), np.zeros(n)
    out = q
    checks = 0
    for _ in range(len(models.names)):
        for i in range(len(models.names)):
            kind, row, dim = int(models.kinds[i]), models.rows[i], int(models.dims[i])
            aux[:] = 0.0
            d = model_state(kind, row, dim, n, out, s, aux, models.table)
            if d < 0.0:
                break
        else:
            return out, checks
        hop = out.copy()
        hop[:dim] = row[:dim] + (aux[AUX_SLOTS * dim + 3] + ESCAPE_PAD_RAD) * aux[:dim]  # c + (rho + pad) u
        if kind == PLANE or kind == SLAB or -d + ESCAPE_PAD_RAD > ESCAPE_RAD:
            raise ValueError(f"model not applicable: the {label} lies inside {models.names[i]}")
        bad, k = path_checks(np.stack([out, hop]), resolution_rad, world)
        checks += 1 + k
        if not state_free(out, world) or bad >= 0:
            raise ValueError(f"model not applicable: the {label} lies inside {models.names[i]}")
        out = hop
    raise ValueError(f"model not applicable: the {label} lies inside the models' overlap")


@dataclass(frozen=True)
class NdResult:
    """One query: the path (rows, rad), the termination code and message, whether the exact checker accepts every
    motion at RESOLUTION_RAD, the models' count (pieces included), setup / solve times (s), the exact checker's
    state checks and the pieces added."""

    path: np.ndarray
    code: int
    message: str
    valid: bool
    models: int
    setup_s: float
    solve_s: float
    checks: int = 0
    pieces: int = 0

    @property
    def solved(self) -> bool:
        return self.code == REACHED and self.valid


def plan(arm: PlanarArm, obstacles: list[Obstacle], lower: np.ndarray, upper: np.ndarray, start: np.ndarray,
         goal: np.ndarray, resolution_rad: float = RESOLUTION_RAD) -> NdResult:
    """Plan start -> goal (rad) among obstacles for an n-link arm, motions certified at resolution_rad; raises
    ValueError where a model does not apply. Its setup_s counts the models' build (:func:`build_models`) too."""
    t0 = time.perf_counter()
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    models = build_models(arm.links, arm.width, obstacles, lower, upper)
    world = pack_world(arm, obstacles)
    built = time.perf_counter() - t0
    result = plan_among(models, world, lower, upper, start, goal, resolution_rad)
    return replace(result, setup_s=result.setup_s + built)


def _place(models: NdModels, first: np.ndarray, last: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each model's source (OFFSET_RAD behind f^-1(first), away from f^-1(last)) and sink (f^-1(last)), and whether
    each is imaged in its ball (module docstring)."""
    n = len(first)
    m = len(models.names)
    sources, sinks = np.zeros((m, n)), np.zeros((m, n))
    images = np.zeros((m, 2), dtype=np.bool_)
    aux = np.zeros(aux_size(n))
    s0, sg = np.zeros(n), np.zeros(n)
    for i in range(m):
        kind, row, dim = int(models.kinds[i]), models.rows[i], int(models.dims[i])
        model_state(kind, row, dim, n, first, s0, aux, models.table)
        aux[:] = 0.0
        model_state(kind, row, dim, n, last, sg, aux, models.table)
        aux[:] = 0.0
        direction = sg[:dim] - s0[:dim]
        sources[i, :dim] = s0[:dim] - OFFSET_RAD * direction / max(np.linalg.norm(direction), 1e-12)
        sinks[i, :dim] = sg[:dim]
        if kind == WALL or kind == PIECE:
            images[i] = np.linalg.norm(sources[i, :dim] - row[:dim]) > row[2 * n + 1], True
    return sources, sinks, images


def _first_collision(a: np.ndarray, b: np.ndarray, resolution_rad: float, world: np.ndarray
                     ) -> tuple[np.ndarray | None, int]:
    """The first state in collision on a -> b sampled every resolution_rad (or None), and the states checked."""
    steps = max(int(np.ceil(np.linalg.norm(b - a) / resolution_rad)), 1)
    for j in range(1, steps + 1):
        q = a + (b - a) * (j / steps)
        if not state_free(q, world):
            return q, j
    return None, steps


def _new_piece(models: NdModels, hit: np.ndarray, keep_out: tuple[np.ndarray, ...] = (), shell_rad: float = 1.0
               ) -> tuple[np.ndarray, int, str, np.ndarray] | None:
    """The piece (row, dim, name, table block) covering the contact `hit` (rad; fluid.nd_pieces): the lowest link m
    >= 2 that meets a bounded part there within PIECE_MARGIN_M, centred at the middle of link m's interval of
    theta_m through hit, its cap lowered below every point of keep_out it would hold (the start and goal: valid
    states the flow must start from or reach; where that uncovers hit, the piece of the models' own margin instead).
    None where no bounded part's link meets hit (a wall, whose models are exact, or the margin)."""
    n = len(hit)
    links = np.asarray(models.links, dtype=float)
    best = None
    grad = np.zeros(n)
    for name, template in models.parts:
        block = template.copy()
        for m in range(2, n + 1):
            block[1, 1] = block[1, 2] = m
            if piece_gap(hit, links, block, 0, grad) < 0.0:
                if best is None or m < best[0]:
                    best = (m, name, template)
                break
    if best is None:
        return None
    m, name, template = best
    for margin in (PIECE_MARGIN_M, float(template[0, 3])):  # the model's own margin where the wider one holds an end
        block = template.copy()
        block[0, 3] = margin
        block[1, 1] = block[1, 2] = m
        centre = hit[:m].copy()
        ends = []
        for sign in (-1.0, 1.0):  # link m's interval of theta_m through the contact, by the exact clearance
            t = 0.0
            probe = hit.copy()
            while t < np.pi:
                probe[m - 1] = hit[m - 1] + sign * (t + PIECE_SCAN_RAD)
                if piece_gap(probe, links, block, 0, grad) >= 0.0:
                    break
                t += PIECE_SCAN_RAD
            ends.append(hit[m - 1] + sign * t)
        centre[m - 1] = 0.5 * (ends[0] + ends[1])
        block[1, 1], block[1, 2], block[1, 3] = 2, m, PIECE_CAP_RAD
        block[1, 3] = piece_cap(centre, links, block, PIECE_CAP_RAD, seed=len(models.names))
        for point in keep_out:
            gap = float(np.linalg.norm(point[:m] - centre))
            if gap < block[1, 3] and piece_rho(centre, (point[:m] - centre) / gap, m, links, block, 0, 0.0,
                                               grad[:m]) > gap:
                block[1, 3] = 0.98 * gap
        if block[1, 3] > np.linalg.norm(hit[:m] - centre):
            row = np.zeros(row_size(n))
            row[:m] = centre
            row[n:2 * n] = links
            big_r = float(block[1, 3]) + 1e-3  # rho <= cap
            row[2 * n + 1], row[2 * n + 2] = big_r, big_r + shell_rad
            return row, m, f"{name} links 2-{m} piece at {np.round(centre, 3).tolist()} (ray)", block
    return None


def _subgoal(models: NdModels, world: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
             rng: np.random.Generator, stops: np.ndarray) -> tuple[np.ndarray | None, int]:
    """A random state in the ball of SUBGOAL_RAD about q (rad), in the bounds, valid and outside every model: the
    flow's next target (the 3-link planner's "subgoal" recovery), or None; and the states checked. Of the first
    SUBGOAL_PICKS such draws (of SUBGOAL_TRIES uniform ones) the one farthest from its nearest earlier stop
    (`stops`, rows: q and where earlier recoveries began), so that a flow that keeps falling into one basin is sent
    out of it rather than back in."""
    n = len(q)
    aux, s = np.zeros(aux_size(n)), np.zeros(n)
    checks = 0
    best, best_gap, picks = None, -1.0, 0
    for _ in range(SUBGOAL_TRIES):
        u = rng.normal(size=n)
        new = q + SUBGOAL_RAD * rng.uniform() ** (1.0 / n) * u / np.linalg.norm(u)
        if np.any(new < lower) or np.any(new > upper):
            continue
        checks += 1
        if not state_free(new, world):
            continue
        if all(model_state(int(models.kinds[i]), models.rows[i], int(models.dims[i]), n, new, s, aux, models.table)
               >= 0.0 for i in range(len(models.names))):
            gap = float(np.min(np.linalg.norm(stops - new, axis=1)))
            if gap > best_gap:
                best, best_gap = new, gap
            picks += 1
            if picks == SUBGOAL_PICKS:
                break
    return best, checks


def _last_outside(models: NdModels, kept: np.ndarray) -> int:
    """The index of the last row of the certified prefix `kept` (rad) outside every model, or 0 (the start, which
    :func:`_escape` takes out). Models are tested newest first: only a piece added after a row was
    integrated can hold it (pieces are only added, caps only lowered)."""
    n = kept.shape[1]
    aux, s = np.zeros(aux_size(n)), np.zeros(n)
    for j in range(len(kept) - 1, 0, -1):
        if all(model_state(int(models.kinds[i]), models.rows[i], int(models.dims[i]), n, kept[j], s, aux,
                           models.table) >= 0.0 for i in range(len(models.names) - 1, -1, -1)):
            return j
    return 0


def _entered_piece(models: NdModels, q: np.ndarray, prev: np.ndarray) -> tuple[int, float] | None:
    """The piece a stopped integration was about to enter from q (its last step prev -> q continued by up to
    MAX_STEP_RAD) across a jump of its radius, and the radius (rad) along q's direction, to cap it at; None if none."""
    n = len(q)
    step = q - prev
    norm = np.linalg.norm(step)
    if norm == 0.0:
        return None
    aux, s = np.zeros(aux_size(n)), np.zeros(n)
    for t in (0.25 * STEP_RAD, 0.5 * STEP_RAD, STEP_RAD, 2.0 * STEP_RAD, 0.5 * MAX_STEP_RAD, MAX_STEP_RAD):
        ahead = q + t * step / norm
        for i in np.flatnonzero(models.kinds == PIECE):
            dim = int(models.dims[i])
            aux[:] = 0.0
            if model_state(PIECE, models.rows[i], dim, n, ahead, s, aux, models.table) < 0.0:
                aux[:] = 0.0
                d = model_state(PIECE, models.rows[i], dim, n, q, s, aux, models.table)
                rho = aux[AUX_SLOTS * dim + 3]
                return (int(i), float(rho)) if d > 0.0 else None
    return None


def plan_among(models: NdModels, world: np.ndarray, lower: np.ndarray, upper: np.ndarray, start: np.ndarray,
               goal: np.ndarray, resolution_rad: float = RESOLUTION_RAD, rounds: int = PIECE_ROUNDS,
               deadline: float = np.inf) -> NdResult:
    """Plan start -> goal (rad) among built models (their world packed by exact_checker.pack_world), motions
    certified at resolution_rad; raises ValueError "model not applicable" where a start or goal lies inside a model
    no hop leaves. Where the path meets a bounded obstacle, a piece covering the first contact joins the models and
    the integration goes on (at most `rounds` pieces and recoveries, and none begun after `deadline`, a
    time.perf_counter() value). setup_s: placing the sources and sinks (s); solve_s: the integrations and their
    checks (s)."""
    # writable copies: a problem's read-only arrays would compile the kernels again for their type
    start, goal = np.array(start, dtype=float), np.array(goal, dtype=float)
    lower, upper = np.array(lower, dtype=float), np.array(upper, dtype=float)
    n = len(start)
    setup = 0.0
    checks = 0
    t1 = time.perf_counter()
    kept = start[None, :]  # the certified prefix: the next integration starts at its last row
    recoveries = 0
    stops = np.zeros((0, n))  # where the recoveries began (rad)
    target = goal  # or a recovery's subgoal
    for added in range(rounds + 1):
        t0 = time.perf_counter()
        try:
            first, k_first = _escape(models, kept[-1], world, "start", resolution_rad)
        except ValueError:
            if len(kept) == 1:
                raise
            kept = kept[:_last_outside(models, kept) + 1]  # it lies inside a new piece: back to the latest
            first, k_first = _escape(models, kept[-1], world, "start", resolution_rad)  # state outside the models
        last, k_last = _escape(models, target, world, "goal", resolution_rad)
        sources, sinks, images = _place(models, first, last)
        setup += time.perf_counter() - t0
        checks += k_first + k_last
        path = np.zeros((int(MAX_LENGTH_RAD / STEP_RAD) + 2, n))
        count, code = integrate(first, last, lower, upper, models.kinds, models.rows, models.dims, sources, sinks,
                                images, path, models.table)
        path = path[:count].copy()
        if code == STALLED and np.linalg.norm(path[-1] - last) < HOP_RAD:
            bad, k = path_checks(np.stack([path[-1], last]), resolution_rad, world)
            checks += k
            if bad < 0:
                path, code = np.vstack([path, last]), REACHED  # a stall next to the goal: the checked straight hop
        if first is not kept[-1]:
            path = np.vstack([kept[-1], path])
        if code == REACHED and last is not target:
            path = np.vstack([path, target])
        bad, k = path_checks(path, resolution_rad, world)  # the prefix before it is certified already
        checks += k + 1
        valid = bool(state_free(path[-1], world)) and bad < 0
        whole = np.vstack([kept[:-1], path])
        if target is not goal and code == REACHED:
            code = STALLED  # at a subgoal, not the goal
            if bad < 0:
                target, kept = goal, whole  # on toward the goal from the subgoal
                if added < rounds and time.perf_counter() <= deadline:
                    continue
        if added == rounds or not models.parts or time.perf_counter() > deadline:
            break
        if bad < 0:
            entered = _entered_piece(models, path[-1], path[-2]) if code == ENTERED_MODEL and len(path) > 1 else None
            if entered is not None:
                models = models.with_cap(*entered)  # below the radius jump the path met: on from where it stopped
                kept = whole
                continue
            if code in (STALLED, STAGNATION, LEFT_BOUNDS, ENTERED_MODEL) and recoveries < RECOVERIES:
                stops = np.vstack([stops, path[-1]])
                subgoal, k = _subgoal(models, world, path[-1], lower, upper, np.random.default_rng(recoveries),
                                      stops)
                checks += k
                if subgoal is not None:  # the flow to it, then on toward the goal
                    recoveries += 1
                    target, kept = subgoal, whole
                    continue
            break
        hit, k = _first_collision(path[bad], path[bad + 1], resolution_rad, world)
        checks += k
        piece = None if hit is None else _new_piece(models, hit, (start, goal))
        if piece is None:
            break
        models = models.with_piece(*piece)
        kept = np.vstack([kept[:-1], path[:bad + 1]])  # resume at the start of the motion that met the obstacle
    solve = time.perf_counter() - t1 - setup
    return NdResult(whole, code, MESSAGES[code], valid, len(models.names), setup, solve, checks,
                    int(np.sum(models.kinds == PIECE)))


def plan_problem(problem: Problem, start: np.ndarray, goal: np.ndarray) -> NdResult:
    """:func:`plan` on a loaded problem (any number of joints and obstacle kinds): bounded joints, else ValueError
    "model not applicable: ..."."""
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
