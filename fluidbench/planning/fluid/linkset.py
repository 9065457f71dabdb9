"""Exact link-set geometry for ray-cast star models (maps.RAY_LINK; docs/design.md, item 8): no grid.

A RAY_LINK model is a piece of the C-obstacle {q : some link m in [lo, hi] has its FCL rectangle within `margin` of
an obstacle}, star-shaped about its own centre c; its radius rho(u) along the unit direction u is found by root
finding on the exact planar clearance of the link rectangles (fluidbench.world.geometry's model: length l_m from
joint to joint, half width h) along the ray c + t u (scan outward by `step` rad from a warm start or from 0, then a
safeguarded Newton on the bracket). A ray that does not leave the set within `cap` rad ends at the cap (the piece is
the set intersected with the ball of radius cap).

Piece parameters live in TABLE_ROWS rows (a convex piece: TABLE_ROWS + its vertex count) of the models' shared
(T, 4) table, from row `first`:
  [first + 0] = l_1, l_2, l_3, margin           (link lengths, m; clearance margin, m)
  [first + 1] = obstacle kind (0 box, 1 wall, 2 disk, 3 convex polygon), lo, hi (1-based links checked), cap (rad)
  [first + 2] = box: cx, cy, cos yaw, sin yaw;  wall: n_x, n_y, k (free where n . x + k > 0), 0;
                disk: cx, cy, radius, 0;  convex: bx, by (its bounding circle's centre), vertex count m, 0
  [first + 3] = box: half x, half y, step (rad, the shortest scan step), half diagonal;  wall: 0, 0, step, 0;
                disk and convex: 0, 0, step, bounding radius (m: the obstacle lies within it of (row 2's x, y))
  [first + 4] = h (the links' half width, m), 0, 0, 0
  [first + 5 + i] (convex, i < m) = x_i, y_i, n_x, n_y: vertex i (counter-clockwise) and the unit outward normal of
                the edge from vertex i to vertex i + 1 (the piece lies where n_i . x <= n_i . x_i for every i)
Angles are absolute link angles (fluidbench.arm), so link m's material point a_m + s u(q_m) + t u(q_m)^perp (a_m its
start joint, 0 <= s <= l_m, |t| <= h) has d / d q_i = l_i u(q_i)^perp for i < m and s u(q_m)^perp - t u(q_m) for
i = m: no point moves faster than hypot(l_i, h) per rad of q_i.
"""

from __future__ import annotations

import numba as nb
import numpy as np

BOX = 0
WALL = 1
DISK = 2
CONVEX = 3
TABLE_ROWS = 5
ROOT_TOL = 1e-12
WARM_STEP = 0.05  # rad: the longest Newton move of a warm start before the root is bracketed
FAR_M = 0.1  # m beyond the margin: a link this far from a box or convex piece (bounding circles) skips the exact one


@nb.njit(cache=True)
def _point_box(x: float, y: float, hx: float, hy: float) -> tuple[float, float, float]:
    """Distance from the point (x, y) to the box [-hx, hx] x [-hy, hy] (box frame, m; 0 inside) and the unit normal
    from the box's closest point to the point (0 inside)."""
    dx = x - min(max(x, -hx), hx)
    dy = y - min(max(y, -hy), hy)
    d = np.sqrt(dx * dx + dy * dy)
    if d == 0.0:
        return 0.0, 0.0, 0.0
    return d, dx / d, dy / d


@nb.njit(cache=True, inline='always')
def _point_link(kx: float, ky: float, ax: float, ay: float, ex: float, ey: float, px: float, py: float,
                length: float, h: float) -> tuple[float, float, float, float, float]:
    """The link rectangle's point nearest the point (kx, ky) (m; the link from (ax, ay) along the unit (ex, ey),
    its normal (px, py), length m, half width h m): (distance m, s, t: the nearest point's coordinates along and
    across the link, dx, dy: from the point to it)."""
    s = min(max((kx - ax) * ex + (ky - ay) * ey, 0.0), length)
    t = min(max((kx - ax) * px + (ky - ay) * py, -h), h)
    dx = ax + s * ex + t * px - kx
    dy = ay + s * ey + t * py - ky
    return np.sqrt(dx * dx + dy * dy), s, t, dx, dy


@nb.njit(cache=True)
def _rect_box(ax: float, ay: float, ex: float, ey: float, length: float, h: float, hx: float, hy: float
              ) -> tuple[float, float, float, float, float]:
    """Signed clearance between the link rectangle {a + s e + t e^perp : 0 <= s <= length, |t| <= h} and the box
    [-hx, hx] x [-hy, hy] (box frame, m): the distance when apart, minus the penetration depth (the smallest
    separating-axis overlap: exact for two convex polygons) when they meet. Apart, also the material coordinates
    (s, t) of the link's closest point and the unit normal (box -> link) there; (0, 0, 0, 0) when they meet.

    Two disjoint convex polygons are closest at a vertex of one of them: the link's 4 corners against the box and the
    box's 4 corners against the link (geometry.box_clearance, the independent numpy version)."""
    px, py = -ey, ex  # e^perp
    cx = ax + 0.5 * length * ex  # the link's centre
    cy = ay + 0.5 * length * ey
    depth = np.inf
    for axis in range(4):  # separating axes: box x, box y, e, e^perp
        if axis == 0:
            nx, ny = 1.0, 0.0
        elif axis == 1:
            nx, ny = 0.0, 1.0
        elif axis == 2:
            nx, ny = ex, ey
        else:
            nx, ny = px, py
        overlap = (0.5 * length * abs(ex * nx + ey * ny) + h * abs(px * nx + py * ny) + hx * abs(nx) + hy * abs(ny)
                   - abs(cx * nx + cy * ny))
        depth = min(depth, overlap)
    if depth >= 0.0:
        return -depth, 0.0, 0.0, 0.0, 0.0
    best = np.inf
    best_s = 0.0
    best_t = 0.0
    best_nx = 0.0
    best_ny = 0.0
    for corner in range(4):  # the link's corners against the box
        s = length if corner == 1 or corner == 2 else 0.0
        t = h if corner >= 2 else -h
        d, nx, ny = _point_box(ax + s * ex + t * px, ay + s * ey + t * py, hx, hy)
        if d < best:
            best, best_s, best_t, best_nx, best_ny = d, s, t, nx, ny
    for corner in range(4):  # the box's corners against the link
        kx = hx if corner == 0 or corner == 3 else -hx
        ky = hy if corner < 2 else -hy
        d, s, t, dx, dy = _point_link(kx, ky, ax, ay, ex, ey, px, py, length, h)
        if d < best:
            best, best_s, best_t, best_nx, best_ny = d, s, t, dx / d, dy / d
    return best, best_s, best_t, best_nx, best_ny


@nb.njit(cache=True)
def _rect_disk(ax: float, ay: float, ex: float, ey: float, length: float, h: float, cx: float, cy: float,
               radius: float) -> tuple[float, float, float, float, float]:
    """Signed clearance between the link rectangle {a + s e + t e^perp : 0 <= s <= length, |t| <= h} and the disc of
    centre (cx, cy) and radius (world frame, m): the signed distance of the centre from the rectangle minus the
    radius (geometry.disk_clearance, the independent numpy version: exact on both sides). With the centre outside
    the rectangle, also the material coordinates (s, t) of the link's closest point and the unit normal (disc ->
    link) there; (0, 0, 0, 0) with the centre inside."""
    dx, dy = cx - ax, cy - ay
    along = dx * ex + dy * ey  # the centre in the link frame
    across = -dx * ey + dy * ex
    s = min(max(along, 0.0), length)
    t = min(max(across, -h), h)
    if s == along and t == across:  # inside: minus the distance to the nearest side
        return max(-along, along - length, abs(across) - h) - radius, 0.0, 0.0, 0.0, 0.0
    px = ax + s * ex - t * ey - cx  # the link's closest point, from the centre
    py = ay + s * ey + t * ex - cy
    d = np.sqrt(px * px + py * py)
    return d - radius, s, t, px / d, py / d


@nb.njit(cache=True)
def _rect_convex(ax: float, ay: float, ex: float, ey: float, length: float, h: float, table: np.ndarray,
                 first: int) -> tuple[float, float, float, float, float]:
    """Signed clearance between the link rectangle and the convex piece of the table block (world frame, m): the
    distance when apart, minus the penetration depth when they meet, with (s, t) and the normal as _rect_box.

    Meeting: the smallest support of the Minkowski difference P - R on its edge normals (P's outward normals n_i:
    n_i . x_i - min_R n_i . x; the link's +-e, +-e^perp: max_P - min_R), exact for two convex polygons
    (geometry.convex_overlaps, the independent numpy version). Apart: attained at a vertex of one of them, the
    link's 4 corners against P (a point outside a convex polygon is nearest its boundary: the least point-edge
    distance) and P's vertices against the link."""
    m = int(table[first + 2, 2])
    v0 = first + TABLE_ROWS
    px, py = -ey, ex  # e^perp
    cx = ax + 0.5 * length * ex  # the link's centre
    cy = ay + 0.5 * length * ey
    depth = np.inf
    for i in range(m):  # P's edge normals: h_i - (c . n_i - the link's half extent along n_i)
        nx, ny = table[v0 + i, 2], table[v0 + i, 3]
        extent = 0.5 * length * abs(ex * nx + ey * ny) + h * abs(px * nx + py * ny)
        depth = min(depth, table[v0 + i, 0] * nx + table[v0 + i, 1] * ny - (cx * nx + cy * ny - extent))
    lo_e = np.inf
    hi_e = -np.inf
    lo_p = np.inf
    hi_p = -np.inf
    for i in range(m):  # the link's axes: P's vertices relative to the link centre
        rx, ry = table[v0 + i, 0] - cx, table[v0 + i, 1] - cy
        pe, pp = rx * ex + ry * ey, rx * px + ry * py
        lo_e, hi_e, lo_p, hi_p = min(lo_e, pe), max(hi_e, pe), min(lo_p, pp), max(hi_p, pp)
    depth = min(depth, hi_e + 0.5 * length, 0.5 * length - lo_e, hi_p + h, h - lo_p)
    if depth >= 0.0:
        return -depth, 0.0, 0.0, 0.0, 0.0
    best = np.inf
    best_s = 0.0
    best_t = 0.0
    best_nx = 0.0
    best_ny = 0.0
    for corner in range(4):  # the link's corners against P's edges
        s = length if corner == 1 or corner == 2 else 0.0
        t = h if corner >= 2 else -h
        kx, ky = ax + s * ex + t * px, ay + s * ey + t * py
        for i in range(m):
            j = i + 1 if i + 1 < m else 0
            x0, y0 = table[v0 + i, 0], table[v0 + i, 1]
            gx, gy = table[v0 + j, 0] - x0, table[v0 + j, 1] - y0
            f = min(max(((kx - x0) * gx + (ky - y0) * gy) / (gx * gx + gy * gy), 0.0), 1.0)
            dx, dy = kx - x0 - f * gx, ky - y0 - f * gy
            d = np.sqrt(dx * dx + dy * dy)
            if d < best:
                best, best_s, best_t, best_nx, best_ny = d, s, t, dx / d, dy / d
    for i in range(m):  # P's vertices against the link
        kx, ky = table[v0 + i, 0], table[v0 + i, 1]
        d, s, t, dx, dy = _point_link(kx, ky, ax, ay, ex, ey, px, py, length, h)
        if d < best:
            best, best_s, best_t, best_nx, best_ny = d, s, t, dx / d, dy / d
    return best, best_s, best_t, best_nx, best_ny


@nb.njit(cache=True)
def link_clearance(ax: float, ay: float, ex: float, ey: float, length: float, table: np.ndarray, first: int
                   ) -> tuple[float, float, float, float, float]:
    """Signed clearance (m) of one link rectangle (start joint (ax, ay), unit direction (ex, ey), length m) from the
    piece's obstacle, with the material coordinates (s, t) of its closest point and the unit normal there (world
    frame). A box or convex piece farther than FAR_M beyond the margin by the bounding-circle test gives that lower
    bound instead (outside either way); a wall is least at a corner (geometry.wall_clearance)."""
    h = table[first + 4, 0]
    kind = int(table[first + 1, 0])
    ox, oy, oc, osn = table[first + 2, 0], table[first + 2, 1], table[first + 2, 2], table[first + 2, 3]
    if kind == DISK:
        return _rect_disk(ax, ay, ex, ey, length, h, ox, oy, oc)
    if kind == BOX or kind == CONVEX:
        mx, my = ax + 0.5 * length * ex - ox, ay + 0.5 * length * ey - oy
        far = np.sqrt(mx * mx + my * my)
        bound = far - np.sqrt(0.25 * length * length + h * h) - table[first + 3, 3]  # <= the clearance
        if bound > table[first, 3] + FAR_M:
            return bound, 0.5 * length, 0.0, mx / far, my / far
        if kind == CONVEX:
            return _rect_convex(ax, ay, ex, ey, length, h, table, first)
        # into the box frame
        axl = (ax - ox) * oc + (ay - oy) * osn
        ayl = -(ax - ox) * osn + (ay - oy) * oc
        exl = ex * oc + ey * osn
        eyl = -ex * osn + ey * oc
        d, s, t, nxl, nyl = _rect_box(axl, ayl, exl, eyl, length, h, table[first + 3, 0], table[first + 3, 1])
        return d, s, t, nxl * oc - nyl * osn, nxl * osn + nyl * oc
    along = ox * ex + oy * ey
    across = -ox * ey + oy * ex  # n . e^perp
    s = length if along < 0.0 else 0.0
    t = -h if across > 0.0 else h
    return ox * ax + oy * ay + oc + s * along + t * across, s, t, ox, oy


@nb.njit(cache=True)
def link_start(q: np.ndarray, table: np.ndarray, first: int) -> tuple[float, float]:
    """The start joint (m) of the piece's first link lo at q: sum over i < lo of l_i (cos q_i, sin q_i), summed in
    link_gap's order (so a single-link piece's clearance from it is link_gap's value bit for bit)."""
    ax = 0.0
    ay = 0.0
    for i in range(int(table[first + 1, 1]) - 1):
        ax += table[first, i] * np.cos(q[i])
        ay += table[first, i] * np.sin(q[i])
    return ax, ay


@nb.njit(cache=True)
def link_gap(q: np.ndarray, table: np.ndarray, first: int, grad: np.ndarray) -> float:
    """G(q) = min over the piece's links of (signed clearance of the link rectangle from the obstacle) - margin, m:
    < 0 inside the set; grad[:3] receives grad_q G where it exists (0 where a link meets a box or convex piece,
    or holds a disc's centre)."""
    lo = int(table[first + 1, 1])
    hi = int(table[first + 1, 2])
    margin = table[first, 3]
    c1, s1 = np.cos(q[0]), np.sin(q[0])
    c2, s2 = (np.cos(q[1]), np.sin(q[1])) if hi >= 2 else (1.0, 0.0)
    c3, s3 = (np.cos(q[2]), np.sin(q[2])) if hi >= 3 else (1.0, 0.0)
    l1, l2, l3 = table[first, 0], table[first, 1], table[first, 2]
    best = np.inf
    best_m = 0
    best_s = 0.0
    best_t = 0.0
    best_nx = 0.0
    best_ny = 0.0
    ax = 0.0
    ay = 0.0
    for m in range(1, hi + 1):
        if m == 1:
            ex, ey, length = c1, s1, l1
        elif m == 2:
            ex, ey, length = c2, s2, l2
        else:
            ex, ey, length = c3, s3, l3
        if m >= lo:
            d, s, t, nx, ny = link_clearance(ax, ay, ex, ey, length, table, first)
            if d - margin < best:
                best, best_m, best_s, best_t, best_nx, best_ny = d - margin, m, s, t, nx, ny
        ax += length * ex
        ay += length * ey
    # d X / d q_i = l_i u(q_i)^perp for i < m; s u(q_m)^perp - t u(q_m) for i = m (module doc)
    grad[0] = _joint_slope(best_m, 1, l1, best_s, best_t, c1, s1, best_nx, best_ny)
    grad[1] = _joint_slope(best_m, 2, l2, best_s, best_t, c2, s2, best_nx, best_ny)
    grad[2] = _joint_slope(best_m, 3, l3, best_s, best_t, c3, s3, best_nx, best_ny)
    return best


@nb.njit(cache=True)
def _joint_slope(m: int, i: int, length: float, s: float, t: float, c: float, sn: float, nx: float, ny: float
                 ) -> float:
    """N . d X / d q_i for the material point (s, t) of link m with outward normal N (module doc); 0 for i > m."""
    if i > m:
        return 0.0
    if i < m:
        return length * (-sn * nx + c * ny)
    return s * (-sn * nx + c * ny) - t * (c * nx + sn * ny)


@nb.njit(cache=True)
def _speed(u: np.ndarray, dim: int, table: np.ndarray, first: int) -> float:
    """m per rad along the ray direction u: no point of the piece's link rectangles moves faster (module doc)."""
    h = table[first + 4, 0]
    speed = 0.0
    for i in range(min(int(table[first + 1, 2]), dim)):
        speed += np.sqrt(table[first, i] ** 2 + h * h) * abs(u[i])
    return max(speed, 1e-12)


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

    Cold (guess <= 0): scan outward from the centre by Lipschitz-safe steps, -G / speed with speed =
    sum_i hypot(l_i, h) |u_i| (m per rad: no point of the link rectangles moves faster along the ray) but at least
    `step`, until the ray leaves the set:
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
    speed = _speed(u, dim, table, first)  # m per rad along the ray: no point of the links moves faster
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
