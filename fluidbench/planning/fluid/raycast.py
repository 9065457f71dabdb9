"""Ray-cast star models of an obstacle built from its pose (docs/design.md, item 8): no C-space grid hull.

For a convex obstacle part -- a box, a disk, a convex piece of a polygon (a polygon is the union of the pieces of its
convex decomposition, each modelled on its own: world.obstacles.convex), or a wall no radial wall map applies to --
and a planar arm with absolute link angles:
- link 1: the set of theta_1 whose link-1 rectangle comes within the margin of the obstacle is one interval of
  directions (a convex set seen from the base) -> a SLAB model (maps.SLAB), endpoints found by bisection on the
  exact rectangle clearance after a Lipschitz-safe scan (an interval narrower than the scan step is still found);
- link 2: in (theta_1, theta_2), for fixed theta_1 the set of theta_2 is an interval (directions from the elbow to a
  convex set within reach) -> 2-D RAY_LINK pieces (extruded along theta_3), centred at the middle of those
  intervals;
- link 3: in (theta_1, theta_2, theta_3) the set of link 2 or link 3 (the union fills the hole the link-3 set
  winds around: link 3's interval of theta_3 turns with the bearing from the elbow to the box) -> 3-D RAY_LINK
  pieces centred at the middle of link 3's theta_3 intervals.
Centres are chosen greedily on a coarse lattice of those interval midpoints: the deepest (longest interval) first,
a candidate becomes a new piece only if no earlier piece already sees its check points (CHECKS; docs/design.md
item 8). Every piece's radius is the exact first exit of the ray from the set where a link rectangle comes within
the margin of the obstacle (planning.fluid.linkset), so a piece holds no free configuration beyond that margin;
coverage of the whole set by the union of pieces is what tests/planning/fluid/test_raycast.py checks against FCL (it
is not a proof: a point no lattice centre sees is not covered).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Union

import numba as nb
import numpy as np

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.linkset import (
    BOX,
    CONVEX,
    DISK,
    TABLE_ROWS,
    WALL,
    _gap_at,
    _speed,
    link_clearance,
    link_gap,
    link_start,
    ray_rho,
)
from fluidbench.world.arm import PlanarArm
from fluidbench.world.scene import Box, Disk, Obstacle, Polygon, Wall

Part = Union[Wall, Box, Disk, np.ndarray]
"""A convex obstacle part one table block describes: a wall, a box, a disk, or a convex polygon piece (its vertices
counter-clockwise, (m, 2) in m)."""

# fractions of a lattice interval whose points an earlier piece must see for the interval to add no piece, besides
# its exact ends END_INSET inside (an end at a joint limit is checked at the limit itself; the ends proper are not:
# they made ~10x more pieces on narrow scenes; points at 0.03 and 0.97, next to the inset ends, added no coverage in
# `python -m fluidbench.studies.fluid_tightness`)
CHECKS = (0.5, 0.1, 0.9)
END_INSET = 0.01  # rad: the exact ends of an interval are checked this far inside it
SLAB_SIDE = (1e-3, 0.01, 0.03, 0.06, 0.1)  # rad beside a link-1 slab's edge: extra theta_1 lattice points


@dataclass(frozen=True)
class RayOptions:
    """Lattice and piece settings: theta_1 scan cells for the link-1 slab, the (theta_1, theta_2) lattice of link
    2's centres and of link 3's columns, theta_3 samples per column, the ray scan step (rad) and cap (rad)."""

    slab_cells: int = 720
    lattice_2d: int = 48
    lattice_3d: int = 48
    samples_q3: int = 48
    step_rad: float = 0.002
    cap_rad: float = 1.6
    cap_slack_rad: float = 0.15
    cap_directions: tuple[int, int] = (24, 40)
    extra_margin_m: float = 0.0


@dataclass(frozen=True)
class RayPiece:
    """One RAY_LINK model: params row (row[3] relative to its own table block), dim, name, its 4 table rows."""

    row: np.ndarray
    dim: int
    name: str
    table: np.ndarray


def convex_parts(obstacle: Obstacle) -> list[tuple[str, Part]]:
    """The obstacle's convex parts with their labels ("" for a single part, else " piece k/n"): a polygon's pieces
    of its convex decomposition (Polygon.rings, as the FCL scene and the exact checker use), any other kind itself."""
    if isinstance(obstacle, Polygon):
        rings = obstacle.rings
        return [("" if len(rings) == 1 else f" piece {k + 1}/{len(rings)}", ring) for k, ring in enumerate(rings)]
    return [("", obstacle)]


def _table_block(arm: PlanarArm, part: Part, lo: int, hi: int, margin: float, opts: RayOptions) -> np.ndarray:
    """The piece parameters of fluid.linkset for links lo..hi of one convex part, clearance margin (m)."""
    ring = np.asarray(part, dtype=float) if isinstance(part, np.ndarray) else None
    block = np.zeros((TABLE_ROWS + (0 if ring is None else len(ring)), 4))
    block[0, : min(arm.dof, 3)] = arm.links[:3]  # (fluid.nd_pieces reads more links from its model rows)
    block[0, 3] = margin
    block[4, 0] = 0.5 * arm.width
    if isinstance(part, Box):
        block[1, 0] = BOX
        block[2] = [part.center[0], part.center[1], np.cos(part.yaw), np.sin(part.yaw)]
        block[3, :2] = 0.5 * np.asarray(part.size, dtype=float)
        block[3, 3] = float(np.hypot(*block[3, :2]))
    elif isinstance(part, Disk):
        block[1, 0] = DISK
        block[2, :3] = [part.center[0], part.center[1], part.radius]
        block[3, 3] = part.radius
    elif ring is not None:  # a convex piece: the bounding circle about the vertex mean (Polygon.broad_phase's)
        mid = ring.mean(axis=0)
        edge = np.roll(ring, -1, axis=0) - ring
        normal = np.stack([edge[:, 1], -edge[:, 0]], axis=-1) / np.hypot(edge[:, 0], edge[:, 1])[:, None]
        block[1, 0] = CONVEX
        block[2, :3] = [mid[0], mid[1], len(ring)]
        block[3, 3] = float(np.max(np.hypot(*(ring - mid).T)))
        block[TABLE_ROWS:] = np.column_stack([ring, normal])
    else:
        n = part.unit_normal
        block[1, 0] = WALL
        block[2, :3] = [n[0], n[1], part.offset]
    block[1, 1], block[1, 2], block[1, 3] = lo, hi, opts.cap_rad
    block[3, 2] = opts.step_rad
    return block


def _near(points: np.ndarray, table: np.ndarray, reach: float) -> np.ndarray:
    """Whether a link of ``reach`` m (its length + half width + margin) from each joint position (..., 2) can reach
    the table block's part: a wall within reach of its line, any other part by its bounding circle (table rows 2-3)."""
    if int(table[1, 0]) == WALL:
        return points @ table[2, :2] + table[2, 2] <= reach
    return np.hypot(points[..., 0] - table[2, 0], points[..., 1] - table[2, 1]) <= reach + table[3, 3]


@nb.njit(cache=True)
def _gaps(points: np.ndarray, table: np.ndarray) -> np.ndarray:
    """link_gap (m) at every row of points (count, 3)."""
    out = np.empty(points.shape[0])
    g = np.zeros(3)
    for k in range(points.shape[0]):
        out[k] = link_gap(points[k], table, 0, g)
    return out


@nb.njit(cache=True)
def _row_gaps(base: np.ndarray, samples: np.ndarray, table: np.ndarray) -> np.ndarray:
    """link_gap (m) of a single-link table (lo = hi = m) at base[k] with angle m - 1 set to samples[j], for every row
    k and sample j: link m's start joint once per row (linkset.link_start) and each sample's cos/sin once, the same
    values as link_gap's."""
    m = int(table[1, 1])
    if int(table[1, 2]) != m:
        raise ValueError("_row_gaps needs a single-link table (lo == hi)")
    out = np.empty((base.shape[0], samples.shape[0]))
    c, sn = np.cos(samples), np.sin(samples)
    length, margin = table[0, m - 1], table[0, 3]
    for k in range(base.shape[0]):
        ax, ay = link_start(base[k], table, 0)
        for j in range(samples.shape[0]):
            out[k, j] = link_clearance(ax, ay, c[j], sn[j], length, table, 0)[0] - margin
    return out


@nb.njit(cache=True)
def _sees(c: np.ndarray, gap_c: float, x: np.ndarray, dim: int, table: np.ndarray) -> bool:
    """Whether x (a point of the set) lies inside the piece centred at c (table block 0; gap_c = link_gap at c): |x - c|
    < cap and the Lipschitz-safe scan of ray_rho's cold start stays inside the set from c up to x (it stops at x, not
    at the exit: the same verdict as |x - c| < rho(u) up to gaps thinner than the scan's shortest step)."""
    cap = table[1, 3]
    step = table[3, 2]
    dist = 0.0
    for i in range(dim):
        dist += (x[i] - c[i]) ** 2
    dist = np.sqrt(dist)
    if dist >= cap:
        return False
    if dist == 0.0:
        return True
    u = np.zeros(3)
    q = np.zeros(3)
    g = np.zeros(3)
    for i in range(dim):
        u[i] = (x[i] - c[i]) / dist
    speed = _speed(u, dim, table, 0)
    t = 0.0
    value = gap_c
    while True:
        t = min(t + max(-value / speed, step), dist)
        value = _gap_at(c, u, t, dim, table, 0, q, g)
        if value >= 0.0:
            return False
        if t >= dist:
            return True


@nb.njit(cache=True)
def _greedy(candidates: np.ndarray, checks: np.ndarray, dim: int, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Greedy centres (module doc): candidates (deepest first) each with check points checks[k] (K, 3); a
    candidate becomes a centre unless every one of its check points lies inside an earlier piece (nearest first;
    a centre at least the cap away cannot see it and is not tried). Also returns, per centre, the farthest check
    point it was credited with (its cap may not shrink below it)."""
    cap2 = table[1, 3] ** 2
    centres = np.zeros((candidates.shape[0], 3))
    gaps = np.zeros(candidates.shape[0])  # link_gap at each centre: every scan from it starts there
    reach = np.zeros(candidates.shape[0])
    count = 0
    dist = np.zeros(candidates.shape[0])
    near = np.zeros(candidates.shape[0], dtype=np.int64)
    g = np.zeros(3)
    for k in range(candidates.shape[0]):
        covered = count > 0
        for p in range(checks.shape[1]):
            if not covered:
                break
            x = checks[k, p]
            m = 0
            for j in range(count):
                r = 0.0
                for i in range(dim):
                    r += (x[i] - centres[j, i]) ** 2
                if r < cap2:
                    dist[m] = r
                    near[m] = j
                    m += 1
            seen = False
            for s in range(m):  # the next nearest by selection: the first one tried nearly always sees x
                b = s
                for t in range(s + 1, m):
                    if dist[t] < dist[b]:
                        b = t
                dist[s], dist[b] = dist[b], dist[s]
                near[s], near[b] = near[b], near[s]
                if _sees(centres[near[s]], gaps[near[s]], x, dim, table):
                    seen = True
                    reach[near[s]] = max(reach[near[s]], np.sqrt(dist[s]))
                    break
            covered = seen
        if not covered:
            centres[count] = candidates[k]
            gaps[count] = link_gap(centres[count], table, 0, g)
            for p in range(checks.shape[1]):  # its own interval, seen along the vertical ray
                r = 0.0
                for i in range(dim):
                    r += (checks[k, p, i] - candidates[k, i]) ** 2
                reach[count] = max(reach[count], np.sqrt(r))
            count += 1
    return centres[:count], reach[:count]


@nb.njit(cache=True)
def _max_rho(c: np.ndarray, directions: np.ndarray, dim: int, table: np.ndarray, enough: float) -> float:
    """The largest rho over the directions, or the first one >= enough (rad: the caller's answer is the same from
    there on)."""
    g = np.zeros(3)
    best = 0.0
    for k in range(directions.shape[0]):
        best = max(best, ray_rho(c, directions[k], dim, table, 0, 0.0, g))
        if best >= enough:
            break
    return best


@nb.njit(cache=True)
def _run_candidates(inside: np.ndarray, base: np.ndarray, axis: int, samples: np.ndarray, fractions: np.ndarray,
                    table: np.ndarray, inset: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For every run of True along each row of inside (rows: lattice points base[k], columns: samples of the angle
    `axis`, the set of `table`): the run's midpoint (a candidate centre), its check points at `fractions` of the run
    and at its two exact ends (bisection on the exact gap between the last sample in and the first out) moved
    `inset` rad inwards, and its length; sorted longest first. `table` is a single-link table whose link's angle is
    `axis` (lo = hi = axis + 1): the bisection evaluates that link from its start joint, once per row."""
    m = int(table[1, 1])
    if int(table[1, 2]) != m or axis != m - 1:
        raise ValueError("_run_candidates needs a single-link table whose link's angle is the axis")
    link_length, margin = table[0, m - 1], table[0, 3]
    count = 0
    for k in range(inside.shape[0]):
        for j in range(inside.shape[1]):
            if inside[k, j] and (j == 0 or not inside[k, j - 1]):
                count += 1
    cands = np.zeros((count, 3))
    nf = fractions.shape[0]
    checks = np.zeros((count, nf + 2, 3))
    length = np.zeros(count)
    n = 0
    for k in range(inside.shape[0]):
        ax, ay = link_start(base[k], table, 0)
        j = 0
        while j < inside.shape[1]:
            if not inside[k, j]:
                j += 1
                continue
            a = j
            while j + 1 < inside.shape[1] and inside[k, j + 1]:
                j += 1
            b = j
            for i in range(3):
                cands[n, i] = base[k, i]
            cands[n, axis] = 0.5 * (samples[a] + samples[b])
            for f in range(fractions.shape[0]):
                for i in range(3):
                    checks[n, f, i] = base[k, i]
                frac = fractions[f]
                if (frac < 0.5 and a == 0) or (frac > 0.5 and b == inside.shape[1] - 1):
                    frac = 0.0 if frac < 0.5 else 1.0  # a run into a joint limit: check the limit itself
                checks[n, f, axis] = samples[a] + frac * (samples[b] - samples[a])
            for e in range(2):  # the exact ends, moved inset inwards (at a joint limit: the limit)
                for i in range(3):
                    checks[n, nf + e, i] = base[k, i]
                j_in = a if e == 0 else b
                j_out = j_in - 1 if e == 0 else j_in + 1
                if j_out < 0 or j_out >= inside.shape[1]:
                    checks[n, nf + e, axis] = samples[j_in]
                    continue
                t_in, t_out = samples[j_in], samples[j_out]
                for _ in range(14):  # 0.13 rad / 2^14: ~1e-5 rad
                    mid = 0.5 * (t_in + t_out)
                    if link_clearance(ax, ay, np.cos(mid), np.sin(mid), link_length, table, 0)[0] - margin < 0.0:
                        t_in = mid
                    else:
                        t_out = mid
                end = t_in + (inset if e == 0 else -inset)
                checks[n, nf + e, axis] = min(max(end, min(samples[a], samples[b])), max(samples[a], samples[b])) \
                    if (end - samples[a]) * (end - samples[b]) > 0.0 else end
            length[n] = samples[b] - samples[a]
            n += 1
            j += 1
    order = np.argsort(-length, kind="mergesort")
    return cands[order], checks[order], length[order]


def _runs(inside: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index of every run of True in a 1-D bool array (not wrapping)."""
    edges = np.diff(np.concatenate([[0], inside.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def link1_intervals(arm: PlanarArm, part: Part, lower: float, upper: float, margin: float,
                    opts: RayOptions) -> list[tuple[float, float]]:
    """Intervals [a, b] of theta_1 (within [lower, upper]) in which link 1's FCL rectangle comes within `margin` (m)
    of the part (the exact rectangle clearance, linkset.link_gap of link 1): cells
    flagged with the Lipschitz slack l_1 * a cell (none is missed), endpoints refined by bisection."""
    q1 = np.linspace(lower, upper, opts.slab_cells + 1)
    table = _table_block(arm, part, 1, 1, margin, opts)

    def gaps(t: np.ndarray) -> np.ndarray:
        q = np.zeros((len(t), 3))
        q[:, 0] = t
        return _gaps(q, table)

    gap = gaps(q1)
    slack = arm.links[0] * (q1[1] - q1[0])
    flagged = gap < slack
    out = []

    def exact(t: float) -> float:
        return float(gaps(np.array([t]))[0])

    def bisect(a: float, b: float) -> float:  # exact(a) >= 0 > exact(b) or the reverse: the crossing
        fa = exact(a) < 0
        for _ in range(50):
            mid = 0.5 * (a + b)
            if (exact(mid) < 0) == fa:
                a = mid
            else:
                b = mid
        return 0.5 * (a + b)

    for first, last in _runs(flagged):
        lo_i, hi_i = max(first - 1, 0), min(last + 1, len(q1) - 1)
        segment = np.linspace(q1[lo_i], q1[hi_i], 64 * (hi_i - lo_i) + 1)
        inside = gaps(segment) < 0.0
        if not inside.any():
            continue
        for a_i, b_i in _runs(inside):
            a = lower if a_i == 0 and segment[0] == lower else bisect(segment[a_i - 1], segment[a_i])
            b = upper if b_i == len(segment) - 1 and segment[-1] == upper else bisect(segment[b_i], segment[b_i + 1])
            out.append((a - 1e-9, b + 1e-9))
    return out


def _split_long(cands: np.ndarray, checks: np.ndarray, length: np.ndarray, axis: int, cap: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Intervals longer than the cap allows one piece to see (the elbow beside the obstacle: link 2's whole circle of
    theta_2) split into equal parts, each a candidate with checks at the same fractions of its part (the outer
    parts keep the interval's exact ends)."""
    long = np.flatnonzero(length > 1.5 * cap)
    if not len(long):
        return cands, checks
    extra_c, extra_k = [], []
    nf = checks.shape[1] - 2
    for k in long:
        lo, hi = checks[k, nf, axis], checks[k, nf + 1, axis]
        parts = int(np.ceil((hi - lo) / (1.2 * cap)))
        edges = np.linspace(lo, hi, parts + 1)
        for p in range(parts):
            c = cands[k].copy()
            c[axis] = 0.5 * (edges[p] + edges[p + 1])
            pts = np.repeat(cands[k][None, :], nf + 2, axis=0)
            pts[:, axis] = np.concatenate([edges[p] + np.asarray(CHECKS) * (edges[p + 1] - edges[p]),
                                           [edges[p], edges[p + 1]]])
            extra_c.append(c)
            extra_k.append(pts)
    keep = np.setdiff1d(np.arange(len(cands)), long)
    return (np.concatenate([np.asarray(extra_c), cands[keep]]), np.concatenate([np.asarray(extra_k), checks[keep]]))


def _choose_centres(candidates: np.ndarray, checks: np.ndarray, dim: int, table: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    return _greedy(np.ascontiguousarray(candidates, dtype=float), np.ascontiguousarray(checks, dtype=float), dim,
                   table)


def _fibonacci(dim: int, count: int) -> np.ndarray:
    out = np.zeros((count, 3))
    if dim == 2:
        a = np.linspace(0.0, 2.0 * np.pi, count, endpoint=False)
        out[:, 0], out[:, 1] = np.cos(a), np.sin(a)
        return out
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    phi = np.pi * (1.0 + 5.0**0.5) * i
    rr = np.sqrt(1.0 - z * z)
    out[:, 0], out[:, 1], out[:, 2] = rr * np.cos(phi), rr * np.sin(phi), z
    return out


def _pieces_2d(arm: PlanarArm, part: Part, lower: np.ndarray, upper: np.ndarray, margin: float,
               opts: RayOptions, slabs: Sequence[tuple[float, float]] = ()
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of link 2's pieces, their credited reach and the table block (link 2 alone, in (theta_1, theta_2)).
    Beside a link-1 slab (its edges in `slabs`) link 2's set changes fastest, the elbow being next to the obstacle:
    the theta_1 lattice gets extra points just outside each edge."""
    table = _table_block(arm, part, 2, 2, margin, opts)
    n = opts.lattice_2d
    q1 = np.linspace(lower[0], upper[0], n)  # bounds included: the set often runs into a joint limit
    beside = [edge + side * gap for a, b in slabs for edge, side in ((a, -1.0), (b, 1.0)) for gap in SLAB_SIDE]
    q1 = np.unique(np.clip(np.concatenate([q1, beside]), lower[0], upper[0]))
    links = np.asarray(arm.links, dtype=float)
    p1 = links[0] * np.stack([np.cos(q1), np.sin(q1)], -1)
    q1 = q1[_near(p1, table, links[1] + 0.5 * arm.width + margin)]
    n = len(q1)
    q2 = np.linspace(lower[1], upper[1], 4 * opts.lattice_2d + 1)
    rows = np.zeros((n, 3))
    rows[:, 0] = q1
    rows[:, 1] = q2[0]
    inside = _row_gaps(rows, q2, table) < 0.0
    cands, checks, length = _run_candidates(inside, rows, 1, q2, np.asarray(CHECKS), table, END_INSET)
    cands, checks = _split_long(cands, checks, length, 1, opts.cap_rad)
    if not len(cands):
        return np.zeros((0, 3)), np.zeros(0), table
    return (*_choose_centres(cands, checks, 2, table), table)


def _pieces_3d(arm: PlanarArm, part: Part, lower: np.ndarray, upper: np.ndarray, margin: float,
               opts: RayOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres of link 3's pieces (the set of links 2 or 3 in (theta_1..theta_3)), their credited reach (_greedy)
    and the table block."""
    table = _table_block(arm, part, 2, 3, margin, opts)
    link3 = _table_block(arm, part, 3, 3, margin, opts)
    n = opts.lattice_3d
    q1 = np.linspace(lower[0], upper[0], n)  # bounds included: the set often runs into a joint limit
    q2 = np.linspace(lower[1], upper[1], n)
    q3 = np.linspace(lower[2], upper[2], opts.samples_q3 + 1)
    base = np.zeros((n, n, 3))
    base[:, :, 0] = q1[:, None]
    base[:, :, 1] = q2[None, :]
    links = np.asarray(arm.links, dtype=float)
    p2 = links[0] * np.stack([np.cos(base[:, :, 0]), np.sin(base[:, :, 0])], -1) + links[1] * np.stack(
        [np.cos(base[:, :, 1]), np.sin(base[:, :, 1])], -1)
    near = _near(p2, table, links[2] + 0.5 * arm.width + margin)
    # columns where link 2 is clear, or in link 2's set but next to a clear one (its pieces' edge)
    link2 = _table_block(arm, part, 2, 2, margin, opts)
    clear2 = _row_gaps(np.ascontiguousarray(base[:, 0, :]), q2, link2) >= 0.0
    padded = np.pad(clear2, 1, mode="edge")
    edge = np.zeros_like(clear2)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            edge |= padded[1 + di: 1 + di + n, 1 + dj: 1 + dj + n]
    cols = np.argwhere(near & edge)
    columns = np.zeros((len(cols), 3))
    columns[:, 0] = q1[cols[:, 0]]
    columns[:, 1] = q2[cols[:, 1]]
    columns[:, 2] = q3[0]
    # runs of link 3's own interval of theta_3 (inside the piece's set, links 2 or 3, in every column, also where
    # link 2 already meets the obstacle: the link-3 set continues there, and its pieces must see past link 2's)
    inside = _row_gaps(columns, q3, link3) < 0.0
    inside[inside.all(axis=1)] = False  # the elbow in the box: link 3's set is every theta_3, link 2's model covers it
    cands, checks, length = _run_candidates(inside, columns, 2, q3, np.asarray(CHECKS), link3, END_INSET)
    cands, checks = _split_long(cands, checks, length, 2, opts.cap_rad)
    if not len(cands):
        return np.zeros((0, 3)), np.zeros(0), table
    return (*_choose_centres(cands, checks, 3, table), table)


_DIRS = {2: None, 3: None}


def _piece(centre: np.ndarray, reach: float, dim: int, table: np.ndarray, shell_rad: float, name: str,
           opts: RayOptions) -> RayPiece:
    """A piece's row and table block; its cap shrinks to the largest rho over sample directions, or the farthest
    check point the greedy credited it with, + cap_slack_rad (a tighter R for the far-model cull and the shell map,
    which never uncovers a check point)."""
    table = table.copy()
    if _DIRS[dim] is None:
        axes = np.zeros((2 * dim, 3))
        for i in range(dim):
            axes[2 * i, i], axes[2 * i + 1, i] = 1.0, -1.0
        _DIRS[dim] = np.concatenate([_fibonacci(dim, opts.cap_directions[dim - 2]), axes])
    enough = opts.cap_rad - opts.cap_slack_rad  # a rho this long already gives the full cap
    table[1, 3] = min(opts.cap_rad, max(_max_rho(centre, _DIRS[dim], dim, table, enough), reach) + opts.cap_slack_rad)
    big_r = float(table[1, 3]) + 1e-3  # rho <= cap
    row = np.zeros(maps.ROW)
    row[:dim] = centre[:dim]
    row[7], row[8] = big_r, big_r + shell_rad
    return RayPiece(row, dim, name, table)


def obstacle_pieces(arm: PlanarArm, obstacle: Obstacle, index: int, lower: np.ndarray, upper: np.ndarray,
                    margin_m: float, shell_rad: float, opts: RayOptions = RayOptions()
                    ) -> tuple[list[tuple[float, float]], list[RayPiece]]:
    """The link-1 slabs (theta_1 intervals) and the RAY_LINK pieces of links 2 (and 3) of one obstacle, part by
    convex part (:func:`convex_parts`)."""
    margin = margin_m + opts.extra_margin_m
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    slabs, pieces = [], []
    for label, part in convex_parts(obstacle):
        kind = f"{obstacle.TYPE}[{index}]{label}"
        own = link1_intervals(arm, part, float(lower[0]), float(upper[0]), margin, opts)
        slabs += own
        centres, reach, table = _pieces_2d(arm, part, lower, upper, margin, opts, own)
        for p, (c, far) in enumerate(zip(centres, reach)):
            pieces.append(_piece(c, far, 2, table, shell_rad, f"{kind} link 2 piece {p + 1}/{len(centres)} (ray)",
                                 opts))
        if arm.dof == 3:
            centres, reach, table = _pieces_3d(arm, part, lower, upper, margin, opts)
            for p, (c, far) in enumerate(zip(centres, reach)):
                pieces.append(_piece(c, far, 3, table, shell_rad,
                                     f"{kind} links 2-3 piece {p + 1}/{len(centres)} (ray)", opts))
    return slabs, pieces
