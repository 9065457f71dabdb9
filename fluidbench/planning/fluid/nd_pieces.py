"""Ray-cast star pieces of a bounded obstacle for an n-link arm (boxes, disks, polygons: docs/design.md, "The flow in
n dimensions"), placed where a path meets the obstacle instead of on a lattice.

Link m's set of one convex part (fluid.raycast.convex_parts) lives in (theta_1..theta_m): {q : link m's rectangle
within the margin of the part}. A piece is the star-shaped subset of the set of links lo..m (lo = 2: the union
fills the hole link m's set winds around where link m - 1 passes the part) seen from its centre c: its radius along
the unit direction u is the first exit of the ray c + t u, the root of

  G(q) = min_{lo <= j <= m} clearance_j(q) - margin      (fluid.linkset.link_clearance, exact for every kind)

found as fluid.linkset.ray_rho finds it (a Lipschitz-safe scan, -G / speed with speed = sum_i hypot(l_i, h) |u_i|
m per rad, at least `step`, then Newton safeguarded by bisection), capped at the block's cap; its tangential
gradient by the implicit function theorem, d rho / d u = -rho grad G / (grad G . u) projected off u. The map is
nd_maps' shell map (nd_maps.shell_state). Table blocks are fluid.linkset's layout (its link lengths unused: the
lengths come from the model row, so any number of links).

A 3-link lattice of pieces (fluid.raycast) would need lattice^(m - 1) candidate centres for link m; here a piece
is centred only where a solve's path first meets a part (nd_field.plan_among): the middle of link m's interval of
theta_m through the contact, m the lowest link that meets it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from fluidbench.planning.fluid.linkset import ROOT_TOL, WARM_STEP, link_clearance
from fluidbench.planning.fluid.nd_maps import AUX_SLOTS, shell_state

CAP_DIRECTIONS = 48  # random unit directions (besides the 2 m axis ones) whose largest rho shrinks a piece's cap
CAP_SLACK_RAD = 0.15  # added to that largest rho (as fluid.raycast's cap_slack_rad)


@nb.njit(cache=True)
def piece_gap(q: np.ndarray, links: np.ndarray, table: np.ndarray, first: int, grad: np.ndarray) -> float:
    """G(q) (m; module doc) of the block's links lo..hi for the arm of link lengths `links`, and grad_q G into
    grad[:hi] (0 where a link meets the part)."""
    lo = int(table[first + 1, 1])
    hi = int(table[first + 1, 2])
    margin = table[first, 3]
    best = np.inf
    best_m = 0
    best_s = 0.0
    best_t = 0.0
    best_nx = 0.0
    best_ny = 0.0
    ax = 0.0
    ay = 0.0
    for m in range(1, hi + 1):
        ex, ey = np.cos(q[m - 1]), np.sin(q[m - 1])
        if m >= lo:
            d, s, t, nx, ny = link_clearance(ax, ay, ex, ey, links[m - 1], table, first)
            if d - margin < best:
                best, best_m, best_s, best_t, best_nx, best_ny = d - margin, m, s, t, nx, ny
        ax += links[m - 1] * ex
        ay += links[m - 1] * ey
    # d X / d q_i = l_i u(q_i)^perp for i < m; s u(q_m)^perp - t u(q_m) for i = m (fluid.linkset's module doc)
    for i in range(hi):
        c, sn = np.cos(q[i]), np.sin(q[i])
        if i + 1 < best_m:
            grad[i] = links[i] * (-sn * best_nx + c * best_ny)
        elif i + 1 == best_m:
            grad[i] = best_s * (-sn * best_nx + c * best_ny) - best_t * (c * best_nx + sn * best_ny)
        else:
            grad[i] = 0.0
    return best


@nb.njit(cache=True)
def _gap_at(c: np.ndarray, u: np.ndarray, t: float, dim: int, links: np.ndarray, table: np.ndarray, first: int,
            q: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """piece_gap at c + t u and its slope along u (q, g: work arrays of dim entries)."""
    for i in range(dim):
        q[i] = c[i] + t * u[i]
    value = piece_gap(q, links, table, first, g)
    slope = 0.0
    for i in range(dim):
        slope += g[i] * u[i]
    return value, slope


@nb.njit(cache=True)
def piece_rho(c: np.ndarray, u: np.ndarray, dim: int, links: np.ndarray, table: np.ndarray, first: int,
              guess: float, grad: np.ndarray) -> float:
    """rho(u) of the piece centred at c (rad; module doc) and its tangential gradient into grad[:dim] (0 at the cap).
    guess > 0 (the last rho of this model: the integrator moves little between calls) warm-starts it as
    fluid.linkset.ray_rho does: inside there, the scan goes on from the guess; outside, a point WARM_STEP rad
    nearer the centre that is inside brackets the root; else the cold scan from the centre."""
    cap = table[first + 1, 3]
    step = table[first + 3, 2]
    h = table[first + 4, 0]
    q = np.zeros(dim)
    g = np.zeros(dim)
    for i in range(dim):
        grad[i] = 0.0
    speed = 0.0  # m per rad along u: no point of the links' rectangles moves faster
    for i in range(dim):
        speed += np.sqrt(links[i] ** 2 + h * h) * abs(u[i])
    speed = max(speed, 1e-12)
    lo = 0.0
    hi = -1.0
    t = 0.0
    if guess > 0.0:
        t = min(guess, cap)
        value, slope = _gap_at(c, u, t, dim, links, table, first, q, g)
        if value < 0.0:
            lo = t
        else:
            back = max(t - WARM_STEP, 0.0)
            inner, _ = _gap_at(c, u, back, dim, links, table, first, q, g)
            if inner < 0.0:
                lo, hi = back, t
            else:
                t = 0.0
    if hi < 0.0:
        if t == 0.0:
            value, slope = _gap_at(c, u, t, dim, links, table, first, q, g)
        if t >= cap and value < 0.0:
            return cap
        while True:
            t = min(t + max(-value / speed, step), cap)
            value, slope = _gap_at(c, u, t, dim, links, table, first, q, g)
            if value >= 0.0:
                hi = t
                break
            lo = t
            if t >= cap:
                return cap
    else:
        value, slope = _gap_at(c, u, t, dim, links, table, first, q, g)
    for _ in range(60):  # Newton on [lo, hi] (G(lo) < 0 <= G(hi)), bisection when a step leaves it
        if abs(value) < ROOT_TOL or hi - lo < ROOT_TOL:
            break
        new = t - value / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not (lo < new < hi):
            new = 0.5 * (lo + hi)
        t = new
        value, slope = _gap_at(c, u, t, dim, links, table, first, q, g)
        if value < 0.0:
            lo = t
        else:
            hi = t
    if slope > 0.0:
        radial = 0.0
        for i in range(dim):
            grad[i] = -t * g[i] / slope
            radial += grad[i] * u[i]
        for i in range(dim):
            grad[i] -= radial * u[i]
    return t


@nb.njit(cache=True)
def piece_state(q: np.ndarray, c: np.ndarray, links: np.ndarray, table: np.ndarray, first: int, big_r: float,
                r_out: float, n: int, s: np.ndarray, aux: np.ndarray) -> float:
    """Invert the piece's shell map at q (its first n angles): s = f^-1(q) into s[:n], aux as nd_maps.wall_state
    writes it (its rho slot, the last rho, warm-starts the radius); returns d = |q - c| - rho(u) (rad; -inf at the
    centre)."""
    rq = 0.0
    for i in range(n):
        rq += (q[i] - c[i]) ** 2
    rq = np.sqrt(rq)
    if rq == 0.0:
        return -np.inf
    for i in range(n):
        aux[i] = (q[i] - c[i]) / rq
    rho = piece_rho(c, aux[0:n], n, links, table, first, aux[AUX_SLOTS * n + 3], aux[n:2 * n])
    return shell_state(rq, rho, c, big_r, r_out, n, s, aux)


def piece_cap(centre: np.ndarray, links: np.ndarray, table: np.ndarray, cap_rad: float, seed: int) -> float:
    """The cap (rad) a piece centred at `centre` keeps: the largest rho over the 2 m axis directions and
    CAP_DIRECTIONS seeded random ones, + CAP_SLACK_RAD, at most cap_rad (a tighter R for culling and the shell)."""
    dim = len(centre)
    rng = np.random.default_rng(seed)
    directions = np.concatenate([np.eye(dim), -np.eye(dim), rng.normal(size=(CAP_DIRECTIONS, dim))])
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    grad = np.zeros(dim)
    best = max(piece_rho(centre, u, dim, links, table, 0, 0.0, grad) for u in directions)
    return float(min(cap_rad, best + CAP_SLACK_RAD))


__all__ = ["piece_gap", "piece_rho", "piece_state", "piece_cap"]

