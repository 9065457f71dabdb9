"""Exact link-set geometry for ray-cast star models (maps.RAY_LINK; docs/design.md, item 8): no grid.

A RAY_LINK model is a piece of the C-obstacle {q : some link m in [lo, hi] has its centre-line segment within r of an
obstacle}, star-shaped about its own centre c; its radius rho(u) along the unit direction u is found by root finding
on the exact planar clearance along the ray c + t u (scan outward by `step` rad from a warm start or from 0, then a
safeguarded Newton on the bracket). r = width / 2 + margin: the link's capsule of radius r contains its FCL rectangle,
so the set is conservative by construction along every ray. A ray that does not leave the set within `cap` rad ends
at the cap (the piece is the set intersected with the ball of radius cap).

Piece parameters live in 4 rows of the models' shared (T, 4) table, from row `first`:
  [first + 0] = l_1, l_2, l_3, r                (link lengths, m; capsule radius, m)
  [first + 1] = obstacle kind (0 box, 1 wall), lo, hi (1-based links checked), cap (rad)
  [first + 2] = box: cx, cy, cos yaw, sin yaw;  wall: n_x, n_y, k (free where n . x + k > 0), 0
  [first + 3] = box: half x, half y, step (rad, the shortest scan step), half diagonal;  wall: 0, 0, step, 0
Angles are absolute link angles (fluidbench.arm), so link m's segment runs from p_{m-1} = sum_{i<m} l_i u(q_i) to
p_m and d p / d q_i = l_i u(q_i)^perp.
"""

from __future__ import annotations

import numba as nb
import numpy as np

BOX = 0
WALL = 1
TABLE_ROWS = 4
ROOT_TOL = 1e-12
WARM_STEP = 0.05  # rad: the longest Newton move of a warm start before the root is bracketed
FAR_M = 0.1  # m beyond r: a link this far from the box (by a bounding-circle test) skips the exact distance


@nb.njit(cache=True)
def _seg_box(px: float, py: float, qx: float, qy: float, hx: float, hy: float) -> tuple[float, float, float, float]:
    """Signed distance from the segment P -> Q to the axis-aligned box [-hx, hx] x [-hy, hy] (box frame, m: minus
    the penetration depth when they meet), the segment parameter s of the closest point on the segment and the unit
    normal (box -> segment; 0 when they meet)."""
    # do they meet? Liang-Barsky clipping of the segment against the box
    dx = qx - px
    dy = qy - py
    t0 = 0.0
    t1 = 1.0
    meets = True
    for axis in range(4):
        if axis == 0:
            p, qv = -dx, px + hx
        elif axis == 1:
            p, qv = dx, hx - px
        elif axis == 2:
            p, qv = -dy, py + hy
        else:
            p, qv = dy, hy - py
        if p == 0.0:
            if qv < 0.0:
                meets = False
                break
        else:
            t = qv / p
            if p < 0.0:
                if t > t1:
                    meets = False
                    break
                t0 = max(t0, t)
            else:
                if t < t0:
                    meets = False
                    break
                t1 = min(t1, t)
    if meets:  # minus the penetration depth: the smallest overlap on the separating axes (box x, y, segment normal)
        length = np.sqrt(dx * dx + dy * dy)
        mx = 0.5 * (px + qx)
        my = 0.5 * (py + qy)
        depth = min(0.5 * abs(dx) + hx - abs(mx), 0.5 * abs(dy) + hy - abs(my))
        if length > 0.0:
            nx = -dy / length
            ny = dx / length
            depth = min(depth, hx * abs(nx) + hy * abs(ny) - abs(mx * nx + my * ny))
        return -max(depth, 0.0), 0.5 * (t0 + t1), 0.0, 0.0
    best = np.inf
    best_s = 0.0
    nx = 0.0
    ny = 0.0
    for end in range(2):  # segment ends against the box
        ex = px if end == 0 else qx
        ey = py if end == 0 else qy
        bx = min(max(ex, -hx), hx)
        by = min(max(ey, -hy), hy)
        d = np.sqrt((ex - bx) ** 2 + (ey - by) ** 2)
        if d < best:
            best, best_s = d, float(end)
            nx, ny = (ex - bx) / d, (ey - by) / d
    length2 = dx * dx + dy * dy
    for corner in range(4):  # box corners against the segment
        kx = hx if corner == 0 or corner == 3 else -hx
        ky = hy if corner < 2 else -hy
        s = ((kx - px) * dx + (ky - py) * dy) / length2 if length2 > 0.0 else 0.0
        s = min(max(s, 0.0), 1.0)
        ax = px + s * dx
        ay = py + s * dy
        d = np.sqrt((ax - kx) ** 2 + (ay - ky) ** 2)
        if d < best:
            best, best_s = d, s
            nx, ny = (ax - kx) / d, (ay - ky) / d
    return best, best_s, nx, ny


@nb.njit(cache=True)
def link_gap(q: np.ndarray, table: np.ndarray, first: int, grad: np.ndarray) -> float:
    """G(q) = min over the piece's links of (clearance of the link's centre line from the obstacle) - r, m: < 0
    inside the set; grad[:3] receives grad_q G where it exists (0 where a segment meets a box)."""
    lo = int(table[first + 1, 1])
    hi = int(table[first + 1, 2])
    r = table[first, 3]
    kind = int(table[first + 1, 0])
    ox, oy, oc, osn = table[first + 2, 0], table[first + 2, 1], table[first + 2, 2], table[first + 2, 3]
    hx, hy = table[first + 3, 0], table[first + 3, 1]
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    c2, s2 = (np.cos(q[1]), np.sin(q[1])) if hi >= 2 else (1.0, 0.0)
    c3, s3 = (np.cos(q[2]), np.sin(q[2])) if hi >= 3 else (1.0, 0.0)
    l1, l2, l3 = table[first, 0], table[first, 1], table[first, 2]
    best = np.inf
    best_m = 0
    best_s = 0.0
    best_nx = 0.0
    best_ny = 0.0
    ax = 0.0
    ay = 0.0
    for m in range(1, hi + 1):
        if m == 1:
            bx, by = l1 * c1, l1 * s1
        elif m == 2:
            bx, by = ax + l2 * c2, ay + l2 * s2
        else:
            bx, by = ax + l3 * c3, ay + l3 * s3
        if m >= lo:
            if kind == BOX:
                mx, my = 0.5 * (ax + bx) - ox, 0.5 * (ay + by) - oy
                far = np.sqrt(mx * mx + my * my)
                bound = far - 0.5 * table[first, m - 1] - table[first + 3, 3]  # <= the segment's distance
                if bound > r + FAR_M:  # far: the bound stands in for the distance (outside either way)
                    if bound - r < best:
                        best, best_m, best_s, best_nx, best_ny = bound - r, m, 0.5, mx / far, my / far
                    ax = bx
                    ay = by
                    continue
                # into the box frame
                pxl = (ax - ox) * oc + (ay - oy) * osn
                pyl = -(ax - ox) * osn + (ay - oy) * oc
                qxl = (bx - ox) * oc + (by - oy) * osn
                qyl = -(bx - ox) * osn + (by - oy) * oc
                d, s, nxl, nyl = _seg_box(pxl, pyl, qxl, qyl, hx, hy)
                nx = nxl * oc - nyl * osn
                ny = nxl * osn + nyl * oc
            else:
                sa = ox * ax + oy * ay + oc
                sb = ox * bx + oy * by + oc
                d, s = (sa, 0.0) if sa <= sb else (sb, 1.0)
                nx, ny = ox, oy
            if d - r < best:
                best, best_m, best_s, best_nx, best_ny = d - r, m, s, nx, ny
        ax = bx
        ay = by
    # d p / d q_i = l_i (-sin q_i, cos q_i) for i < m; s l_m (-sin q_m, cos q_m) for i = m
    w1 = l1 * (best_s if best_m == 1 else 1.0)
    w2 = l2 * (best_s if best_m == 2 else 1.0)
    w3 = l3 * best_s
    grad[0] = w1 * (-s1 * best_nx + c1 * best_ny)
    grad[1] = w2 * (-s2 * best_nx + c2 * best_ny) if best_m >= 2 else 0.0
    grad[2] = w3 * (-s3 * best_nx + c3 * best_ny) if best_m >= 3 else 0.0
    return best


@nb.njit(cache=True)
def _gap_at(c: np.ndarray, u: np.ndarray, t: float, dim: int, table: np.ndarray, first: int, q: np.ndarray,
            g: np.ndarray) -> float:
    """link_gap at c + t u (q, g: work arrays)."""
    for i in range(3):
        q[i] = c[i] + t * u[i] if i < dim else 0.0
    return link_gap(q, table, first, g)


@nb.njit(cache=True)
def _along(g: np.ndarray, u: np.ndarray, dim: int) -> float:
    """grad G . u over the first dim entries: dG/dt along the ray."""
    slope = 0.0
    for i in range(dim):
        slope += g[i] * u[i]
    return slope


@nb.njit(cache=True)
def ray_rho(c: np.ndarray, u: np.ndarray, dim: int, table: np.ndarray, first: int, guess: float,
            grad: np.ndarray) -> float:
    """rho(u) of a RAY_LINK piece (module doc) and, in grad[:dim], grad_u rho (implicit function theorem:
    d rho / d u_i = -rho dG/dq_i / (grad G . u); 0 at the cap).

    Cold (guess <= 0): scan outward from the centre by Lipschitz-safe steps, -G / speed with speed = sum_i l_i |u_i|
    (m per rad: no point of the links moves faster along the ray) but at least `step`, until the ray leaves the set:
    the first exit (a free gap thinner than `step` rad along the ray can be skipped). Warm (guess > 0, the last rho
    of this model, as the integrator moves little between calls): steps from the guess (Lipschitz-safe outward or a
    Newton step of at most WARM_STEP, Newton inward) until the root is bracketed. Then Newton safeguarded by
    bisection on the bracket G(lo) < 0 <= G(hi)."""
    cap = table[first + 1, 3]
    step = table[first + 3, 2]
    q = np.zeros(3)
    g = np.zeros(3)
    for i in range(dim):
        grad[i] = 0.0
    lo = -1.0
    hi = -1.0
    t = 0.0
    value = 0.0
    slope = 0.0
    speed = 0.0  # m per rad along the ray: the fastest point of the piece's links moves at most this fast
    for i in range(min(int(table[first + 1, 2]), dim)):
        speed += table[first, i] * abs(u[i])
    speed = max(speed, 1e-12)
    if guess > 0.0:
        t = min(guess, cap)
        for _ in range(64):
            value = _gap_at(c, u, t, dim, table, first, q, g)
            slope = _along(g, u, dim)
            if value < 0.0:
                lo = t
            else:
                hi = t
            if abs(value) < ROOT_TOL:  # converged from one side
                lo = hi = t
                break
            if lo >= 0.0 and hi >= 0.0:
                break
            if lo >= cap:
                return cap
            if value < 0.0:  # inside: outward by the Lipschitz-safe length, or a Newton step of <= WARM_STEP
                move = -value / slope if slope > 0.0 else WARM_STEP
                t = min(t + max(-value / speed, min(max(move, 1e-9), WARM_STEP)), cap)
            else:  # outside: inward by a Newton step (<= WARM_STEP)
                move = value / slope if slope > 0.0 else WARM_STEP
                t = max(t - min(max(move, 1e-9), WARM_STEP), 0.0)
                if t == 0.0:
                    lo = 0.0
                    break
    if lo < 0.0 or hi < 0.0:  # cold start (or a warm start that failed to bracket): scan from the centre
        lo = 0.0
        t = 0.0
        value = _gap_at(c, u, t, dim, table, first, q, g)
        while True:
            # G moves at most speed * dt along the ray: no exit is skipped by a step of -G / speed (at least `step`)
            t = min(t + max(-value / speed, step), cap)
            value = _gap_at(c, u, t, dim, table, first, q, g)
            if value >= 0.0:
                hi = t
                break
            lo = t
            if t >= cap:
                return cap
        slope = _along(g, u, dim)
    # Newton on [lo, hi] (G(lo) < 0 <= G(hi)) from the last evaluated point t, bisection when a step leaves it
    for _ in range(60):
        if abs(value) < ROOT_TOL or hi - lo < ROOT_TOL:
            break
        new = t - value / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not (lo < new < hi):
            new = 0.5 * (lo + hi)
        t = new
        value = _gap_at(c, u, t, dim, table, first, q, g)
        slope = _along(g, u, dim)
        if value < 0.0:
            lo = t
        else:
            hi = t
    if slope > 0.0:
        for i in range(dim):
            grad[i] = -t * g[i] / slope
    return t
