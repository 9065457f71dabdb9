"""C-space <-> S-space maps q = f(s): identity, scaling (the paper's ellipsoid, eq. 9) and the exact radial wall map.

Every map sends the S-space ball |s - c| = R onto the boundary of one C-space obstacle model, is one-to-one outside it,
and gives d = |q - c| - rho(u) (radians), the C-space distance to the model's surface along the ray from its centre.

Model kinds (one row of `params` per model, numba-friendly):
- FREE: the identity, no obstacle (used when a scene has no obstacle model at all).
- ELLIPSOID: q = c + (r / R) * (s - c) elementwise (paper eq. 9), radii r (eq. 8/10), R = 1.
  rho(u) = 1 / sqrt(sum u_i^2 / r_i^2), d rho / d u_i = -rho^3 u_i / r_i^2.
- RADIAL_WALL: the exact set sum_i l_i cos(q_i - c_i) >= k of a joint crossing a wall, star-shaped about c.
  rho(u) is the root in (0, pi) of g(rho) = sum_i l_i cos(rho u_i) - k (g is strictly decreasing there since
  |rho u_i| <= pi); implicit function theorem: d rho / d u_i = -rho l_i sin(rho u_i) / sum_j l_j u_j sin(rho u_j).
  Map (docs/design.md; identity outside a shell [R, R_out]): r = |s - c|, u = (s - c) / r,
  t = clamp((r - R)/(R_out - R)), beta(t) = 1 - (6t^5 - 15t^4 + 10t^3), q = c + h u with h = r + (rho(u) - R) beta;
  R = max rho so h' >= 1.
  J v = h' (u.v) u + (h / r)(v - (u.v) u) + (beta / r)(g.v) u, g = tangential part of grad_u rho.

- STAR_TABLE: a synthesised star-shaped set (fluid.synthesis) with the same shell map as RADIAL_WALL. Its radius is
  a smooth upper envelope of spherical caps over sampled hull radii (u_k, h_k) in a shared `table`:
  rho(u) = (1/b) log sum_k exp(b a_k), a_k = h_k - kappa (1 - u . u_k)  (log-sum-exp >= max_k a_k, C-infinity),
  d rho / d u = sum_k softmax_k kappa u_k.

- PLANE: a joint limit theta_a = b seen from the side `sign` (+1: the lower limit, free where theta_a > b; -1:
  the upper limit). The map is the identity and d = sign (q_a - b); the flow mirrors source and sink (flow.py).
- RAY_LINK: a piece of a link's exact C-obstacle (a box, or a wall no radial wall map applies to), star-shaped about
  its own centre: rho(u) is the root of the exact planar clearance along the ray (fluid.linkset, parameters in the
  shared `table` from row [3]), with the shell map of RADIAL_WALL; R = the piece's cap + 1e-3 >= rho. Its d is
  the radial distance divided by |grad d| when that exceeds 1 (a first-order Euclidean distance: pieces are often
  met obliquely), and aux[9:12] the unit normal.
- SLAB: an interval row[5] <= theta_a <= row[6] (link 1 reaching an obstacle: a slab across C-space). The map is
  the identity, d = max(row[5] - q_a, q_a - row[6]) (signed distance from the side q is on), and the flow mirrors
  source and sink in the face on that side, as for a joint limit.
- WALL_TABLE: the set of RADIAL_WALL with a tabulated radius (fluid.tables: a table lookup and one Newton step,
  inflated by a proved bound on the step's error, so rho >= the exact root by at most twice that bound); the table
  block starts at row[9] of the shared `table`, one block for every image of the set. Same shell map.

Row layout of params: [0:3] centre c, [3:6] link lengths l (RADIAL_WALL, WALL_TABLE) or radii r (ELLIPSOID), [6] k,
[7] R, [8] R_out, [9] first table row (WALL_TABLE). STAR_TABLE: [3] first table row, [4] table row count, [5] kappa, [6] b. PLANE: [3] axis a, [4] sign,
[5] b. RAY_LINK: [3] first table row. SLAB: [3] axis a, [5] low, [6] high. Unused entries are 0.
The `table` argument is an (T, 4) array of rows (u_x, u_y, u_z, h); kinds other than STAR_TABLE ignore it.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from fluidbench.planning.fluid.layout import (  # noqa: F401 - the row layout, also read as maps.ROW_* / AUX_*
    AUX, AUX_BR, AUX_DH, AUX_G, AUX_HR, AUX_NORMAL, AUX_RHO, AUX_U, ROW, ROW_AXIS, ROW_BLOCK, ROW_HIGH, ROW_K,
    ROW_LINKS, ROW_OUTER, ROW_RADIUS, ROW_SIGN, ROW_TABLE, ROW_VALUE)
from fluidbench.planning.fluid.linkset import ray_rho
from fluidbench.planning.fluid.tables import table_rho

FREE = 0
ELLIPSOID = 1
RADIAL_WALL = 2
STAR_TABLE = 3
PLANE = 4
RAY_LINK = 5
SLAB = 6
WALL_TABLE = 7
RHO_TOL = 1e-13
LSE_CUT = 30.0


@nb.njit(cache=True)
def wall_rho(u: np.ndarray, links: np.ndarray, k: float, dim: int, guess: float = 0.5 * np.pi) -> float:
    """Root in (0, pi) of sum_i l_i cos(rho u_i) = k by safeguarded Newton from `guess`; -1.0 if there is none."""
    lo = 0.0
    hi = np.pi
    g_hi = -k
    for i in range(dim):
        g_hi += links[i] * np.cos(np.pi * u[i])
    if g_hi >= 0.0:
        return -1.0  # the set wraps around: no boundary along this ray within pi
    rho = guess if 0.0 < guess < np.pi else 0.5 * np.pi
    for _ in range(100):
        g = -k
        dg = 0.0
        for i in range(dim):
            g += links[i] * np.cos(rho * u[i])
            dg -= links[i] * u[i] * np.sin(rho * u[i])
        if abs(g) < RHO_TOL:
            return rho
        if g > 0.0:
            lo = rho
        else:
            hi = rho
        step = g / dg if dg < 0.0 else 0.0
        new = rho - step
        if dg >= 0.0 or new <= lo or new >= hi:
            new = 0.5 * (lo + hi)
        if abs(new - rho) < RHO_TOL:
            return new
        rho = new
    return rho


@nb.njit(cache=True)
def wall_rho_many(directions: np.ndarray, links: np.ndarray, k: float, dim: int) -> np.ndarray:
    """wall_rho for every row of a (count, 3) array of unit directions (zero-padded past dim)."""
    out = np.empty(directions.shape[0])
    guess = 0.5 * np.pi
    for j in range(directions.shape[0]):
        out[j] = wall_rho(directions[j], links, k, dim, guess)
        if out[j] > 0.0:
            guess = out[j]
    return out


def wall_wraps(links: np.ndarray, k: float) -> bool:
    """Whether the set sum_i l_i cos(q_i) >= k reaches pi along some ray (wall_rho has no root): exactly when
    max over unit u of G(u) = sum_i l_i cos(pi u_i) >= k. With x_i = u_i^2 on the simplex, cos(pi sqrt(x)) is convex
    (second derivative pi (sin y - y cos y) / (4 s^3) >= 0, y = pi s), so the maximum is at an axis u = e_j:
    G = L - 2 l_j. No sampling: a wrap confined to a small cap of directions is not missed."""
    links = np.asarray(links, dtype=float)
    return bool(np.any(links.sum() - 2.0 * links >= k))


@nb.njit(cache=True)
def wall_rho_max(directions: np.ndarray, links: np.ndarray, k: float, dim: int, starts: int, iters: int) -> float:
    """max over unit u of wall_rho(u) (a set that does not wrap, see wall_wraps): rho on the given directions, then
    projected gradient ascent on the sphere (u <- normalise(u + t g), g = tangential grad_u rho of model_rho's
    implicit-function formula, t halved on a failed step) from the `starts` best samples, `iters` steps each."""
    count = directions.shape[0]
    rhos = wall_rho_many(directions, links, k, dim)
    order = np.argsort(-rhos)
    best = rhos[order[0]]
    row = np.zeros(ROW)
    for i in range(dim):
        row[ROW_LINKS + i] = links[i]
    row[ROW_K] = k
    u = np.zeros(3)
    trial = np.zeros(3)
    g = np.zeros(3)
    g_trial = np.zeros(3)
    for s in range(min(starts, count)):
        for i in range(3):
            u[i] = directions[order[s], i]
        rho = model_rho(RADIAL_WALL, row, dim, u, g, row.reshape(1, ROW)[:, :4], rhos[order[s]])
        t = 0.5
        for _ in range(iters):
            norm = 0.0
            for i in range(dim):
                trial[i] = u[i] + t * g[i]
                norm += trial[i] ** 2
            norm = np.sqrt(norm)
            for i in range(dim):
                trial[i] /= norm
            rho_trial = model_rho(RADIAL_WALL, row, dim, trial, g_trial, row.reshape(1, ROW)[:, :4], rho)
            if rho_trial > rho:
                rho = rho_trial
                for i in range(dim):
                    u[i] = trial[i]
                    g[i] = g_trial[i]
            else:
                t *= 0.5
                if t < 1e-9:
                    break
        best = max(best, rho)
    return best


@nb.njit(cache=True, _nrt=True)
def _ray_rho(c: np.ndarray, u: np.ndarray, dim: int, table: np.ndarray, first: int, guess: float,
             grad: np.ndarray) -> float:
    """linkset.ray_rho, compiled with numba's runtime (it allocates). A kernel compiled without it
    (superposition.field, ``_nrt=False``) passes that setting on to every callee compiled within its own compile that
    does not set its own, so a callee that allocates must set it: calling ray_rho from model_rho directly would fail
    to compile whenever the field is the first kernel of a process with an empty cache."""
    return ray_rho(c, u, dim, table, first, guess, grad)


@nb.njit(cache=True, inline='always')
def model_rho(
    kind: int, row: np.ndarray, dim: int, u: np.ndarray, grad: np.ndarray, table: np.ndarray, guess: float = 0.0
) -> float:
    """rho(u) of a model and, in grad[:dim], the tangential part g of grad_u rho (guess: a warm start, 0 = none)."""
    for i in range(dim):
        grad[i] = 0.0
    if kind == FREE:
        return 0.0
    if kind == RAY_LINK:
        rho = _ray_rho(row[0:3], u, dim, table, int(row[ROW_BLOCK]), guess, grad)
    elif kind == WALL_TABLE:
        rho = _table_rho_one(row, dim, u, grad, table)
    elif kind == STAR_TABLE:
        first, count, kappa, b = int(row[3]), int(row[4]), row[5], row[6]
        top = -np.inf
        for k in range(first, first + count):
            a = table[k, 3] - kappa
            for i in range(dim):
                a += kappa * u[i] * table[k, i]
            top = max(top, a)
        total = 0.0
        for k in range(first, first + count):
            a = table[k, 3] - kappa
            for i in range(dim):
                a += kappa * u[i] * table[k, i]
            if b * (top - a) > LSE_CUT:  # exp(-LSE_CUT) ~ 1e-13 of the largest term: skipped
                continue
            e = np.exp(b * (a - top))
            total += e
            for i in range(dim):
                grad[i] += e * kappa * table[k, i]
        for i in range(dim):
            grad[i] /= total
        rho = top + np.log(total) / b
    elif kind == ELLIPSOID:
        acc = 0.0
        for i in range(dim):
            acc += u[i] ** 2 / row[ROW_LINKS + i] ** 2
        rho = 1.0 / np.sqrt(acc)
        for i in range(dim):
            grad[i] = -(rho**3) * u[i] / row[ROW_LINKS + i] ** 2
    else:
        rho = wall_rho(u, row[ROW_LINKS : ROW_LINKS + 3], row[ROW_K], dim, guess if guess > 0.0 else 0.5 * np.pi)
        if rho < 0.0:
            return rho
        den = 0.0
        for j in range(dim):
            den += row[ROW_LINKS + j] * u[j] * np.sin(rho * u[j])
        for i in range(dim):
            grad[i] = -rho * row[ROW_LINKS + i] * np.sin(rho * u[i]) / den
    radial = 0.0
    for i in range(dim):
        radial += grad[i] * u[i]
    for i in range(dim):
        grad[i] -= radial * u[i]
    return rho


@nb.njit(cache=True, inline='always')
def _blend(r: float, big_r: float, r_out: float) -> tuple[float, float]:
    """beta(r) and beta'(r) of the smoothstep blend on the shell [R, R_out] (1 inside, 0 outside)."""
    if r <= big_r:
        return 1.0, 0.0
    if r >= r_out:
        return 0.0, 0.0
    w = r_out - big_r
    t = (r - big_r) / w
    beta = 1.0 - t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    dbeta = -30.0 * t * t * (1.0 - t) * (1.0 - t) / w
    return beta, dbeta


@nb.njit(cache=True)
def identity_state(kind: int, row: np.ndarray, dim: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray) -> float:
    """model_state of the identity maps (FREE, PLANE, SLAB): s = q, J = I, d = inf, sign (q_a - b) or the slab's
    signed distance. The superposition kernel calls it once per model and work array, then identity_distance."""
    for i in range(dim):
        s[i] = q[i]
    aux[AUX_DH] = 1.0
    aux[AUX_HR] = 1.0
    aux[AUX_BR] = 0.0
    for i in range(AUX_RHO):
        if i < AUX_DH or i >= AUX_NORMAL:
            aux[i] = 0.0
    if kind == FREE:
        return np.inf
    axis = int(row[ROW_AXIS])
    if kind == SLAB:  # signed distance to the slab row[5] <= q_a <= row[6], from the side q is on
        below = row[ROW_VALUE] - q[axis]
        above = q[axis] - row[ROW_HIGH]
        aux[AUX_NORMAL + axis] = -1.0 if below >= above else 1.0
        return max(below, above)
    aux[AUX_NORMAL + axis] = row[ROW_SIGN]
    return row[ROW_SIGN] * (q[axis] - row[ROW_VALUE])


@nb.njit(cache=True, inline='always')
def identity_distance(kind: int, rows: np.ndarray, i: int, q: np.ndarray, auxs: np.ndarray) -> float:
    """identity_state's d and normal (auxs[i, AUX_NORMAL + axis]) of model i alone, for an auxs[i] that identity_state filled
    once for this model (every other entry it writes is a constant of the model): the superposition kernel's
    per-evaluation plane (rows and an index, not row views: the field's loop makes no array view)."""
    if kind == FREE:
        return np.inf
    axis = int(rows[i, ROW_AXIS])
    if kind == SLAB:
        below = rows[i, ROW_VALUE] - q[axis]
        above = q[axis] - rows[i, ROW_HIGH]
        auxs[i, AUX_NORMAL + axis] = -1.0 if below >= above else 1.0
        return max(below, above)
    return rows[i, ROW_SIGN] * (q[axis] - rows[i, ROW_VALUE])


@nb.njit(cache=True, inline='always')
def table_distance(rows: np.ndarray, i: int, dim: int, q: np.ndarray, auxs: np.ndarray, table: np.ndarray) -> float:
    """:func:`model_distance` of a WALL_TABLE model i: d, and auxs[i] (u, g, the normal, rho), from rows and an index
    (the field's loop makes no array view; model_distance calls it on one-row views)."""
    rq = 0.0
    for k in range(dim):
        rq += (q[k] - rows[i, k]) ** 2
    rq = np.sqrt(rq)
    if rq == 0.0:
        return -np.inf
    for k in range(dim):
        auxs[i, AUX_U + k] = (q[k] - rows[i, k]) / rq
    rho = table_rho(rows, i, dim, auxs, table)
    radial = 0.0  # the tangential part of grad_u rho, as model_rho gives it
    for k in range(dim):
        radial += auxs[i, AUX_G + k] * auxs[i, AUX_U + k]
    for k in range(dim):
        auxs[i, AUX_G + k] -= radial * auxs[i, AUX_U + k]
    auxs[i, AUX_RHO] = rho
    for k in range(dim):
        auxs[i, AUX_NORMAL + k] = auxs[i, AUX_U + k] - auxs[i, AUX_G + k] / rq
    return rq - rho


@nb.njit(cache=True, _nrt=False)
def _table_distance_one(row: np.ndarray, dim: int, q: np.ndarray, aux: np.ndarray, table: np.ndarray) -> float:
    """:func:`table_distance` on one model's row and aux (model_distance's WALL_TABLE case, off the field's loop).
    Not inlined: the field and model_state share this one compile of it (the field calls table_distance itself)."""
    return table_distance(row.reshape(1, row.shape[0]), 0, dim, q, aux.reshape(1, aux.shape[0]), table)


@nb.njit(cache=True, _nrt=True)
def _table_rho_one(row: np.ndarray, dim: int, u: np.ndarray, grad: np.ndarray, table: np.ndarray) -> float:
    """table_rho on one model's row, u and grad (model_rho's WALL_TABLE case: the Python views, the setup code),
    through a one-model copy of aux. Not inlined, like :func:`_table_distance_one`. It allocates, so it is compiled
    with numba's runtime whoever calls it first (see :func:`_ray_rho`)."""
    one = np.zeros((1, AUX))
    for i in range(dim):
        one[0, i] = u[i]
    rho = table_rho(row.reshape(1, row.shape[0]), 0, dim, one, table)
    for i in range(dim):
        grad[i] = one[0, AUX_G + i]
    return rho


@nb.njit(cache=True, _nrt=False)
def model_state(
    kind: int, row: np.ndarray, dim: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray, table: np.ndarray
) -> float:
    """Invert the map at q: s = f^-1(q) into s[:dim]; return d = |q - c| - rho(u) (rad, -inf if not applicable).

    aux receives what J v needs: aux[0:3] = u, aux[3:6] = g, aux[6] = h', aux[7] = h / r, aux[8] = beta / r,
    aux[9:12] = grad_q d = u - g / |q - c| (the outward surface normal direction in C-space), and aux[12] = rho,
    which the next call on the same aux uses as a warm start (the integrator moves little between calls).
    It is :func:`model_distance` (d, u, g, the normal, rho) then :func:`model_shell` (s, h', h / r, beta / r).
    Compiled without numba's reference counting (it allocates nothing), like the field (docs/profile.md).
    """
    d = model_distance(kind, row, dim, q, s, aux, table)
    if d != -np.inf:
        model_shell(kind, row, dim, q, s, aux)
    return d


@nb.njit(cache=True, inline='always')
def model_distance(
    kind: int, row: np.ndarray, dim: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray, table: np.ndarray
) -> float:
    """The first half of :func:`model_state`: d = |q - c| - rho(u) (rad, -inf if not applicable) and aux[0:6], aux[9:13]
    (u, g, the normal, rho); the identity kinds also get s and the rest of aux. What eq. 5's weights, the guard and
    the projection read: the shell's inversion (:func:`model_shell`) is needed only where the model's flow is."""
    if kind == FREE or kind == PLANE or kind == SLAB:
        return identity_state(kind, row, dim, q, s, aux)
    if kind == WALL_TABLE:
        return _table_distance_one(row, dim, q, aux, table)
    rq = 0.0
    for i in range(dim):
        rq += (q[i] - row[i]) ** 2
    rq = np.sqrt(rq)
    u = aux[AUX_U : AUX_U + 3]
    g = aux[AUX_G : AUX_G + 3]
    if rq == 0.0:
        return -np.inf
    for i in range(dim):
        u[i] = (q[i] - row[i]) / rq
    rho = model_rho(kind, row, dim, u, g, table, aux[AUX_RHO])
    if rho < 0.0:
        return -np.inf
    aux[AUX_RHO] = rho
    for i in range(dim):
        aux[AUX_NORMAL + i] = u[i] - g[i] / rq
    d = rq - rho
    if kind == RAY_LINK:  # the radial distance over |grad d|: a first-order Euclidean distance to the surface
        nn = 0.0  # (a ray-cast piece is often met obliquely, where |q - c| - rho overstates the clearance)
        for i in range(dim):
            nn += aux[AUX_NORMAL + i] ** 2
        nn = np.sqrt(nn)
        if nn > 1.0:
            d /= nn
            for i in range(dim):
                aux[AUX_NORMAL + i] /= nn
    return d


@nb.njit(cache=True, inline='always')
def model_shell(kind: int, row: np.ndarray, dim: int, q: np.ndarray, s: np.ndarray, aux: np.ndarray) -> None:
    """The second half of :func:`model_state`, after :func:`model_distance` at the same q with the same aux (a finite
    d): s = f^-1(q) into s[:dim] and aux[6:9] (h', h / r, beta / r) of the shell map; the identity kinds: s = q."""
    if kind == FREE or kind == PLANE or kind == SLAB:
        for i in range(dim):
            s[i] = q[i]
        return
    rq = 0.0
    for i in range(dim):
        rq += (q[i] - row[i]) ** 2
    rq = np.sqrt(rq)
    rho = aux[AUX_RHO]
    u = aux[AUX_U : AUX_U + 3]
    big_r = row[ROW_RADIUS]
    if kind == ELLIPSOID:
        for i in range(dim):
            s[i] = row[i] + big_r * (q[i] - row[i]) / row[ROW_LINKS + i]
        return
    r_out = row[ROW_OUTER]
    # solve h(r) = rq for r, h(r) = r + (rho - R) beta(r), monotone with h' >= 1
    if rq <= rho:
        r = rq - rho + big_r
    elif rq >= r_out:
        r = rq
    else:
        lo = big_r
        hi = r_out
        r = big_r + (rq - rho) * (r_out - big_r) / (r_out - rho)
        for _ in range(60):
            beta, dbeta = _blend(r, big_r, r_out)
            res = r + (rho - big_r) * beta - rq
            if abs(res) < RHO_TOL:
                break
            if res > 0.0:
                hi = r
            else:
                lo = r
            new = r - res / (1.0 + (rho - big_r) * dbeta)
            if new <= lo or new >= hi:
                new = 0.5 * (lo + hi)
            if abs(new - r) < RHO_TOL:
                r = new
                break
            r = new
    beta, dbeta = _blend(r, big_r, r_out)
    for i in range(dim):
        s[i] = row[i] + r * u[i]
    aux[AUX_DH] = 1.0 + (rho - big_r) * dbeta
    aux[AUX_HR] = rq / r if r > 0.0 else 1.0
    aux[AUX_BR] = beta / r if r > 0.0 else 0.0


@nb.njit(cache=True, inline='always')
def apply_jacobian(kind: int, row: np.ndarray, dim: int, aux: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """out[:dim] = J(s) v, J = dq/ds at the point model_state last inverted (its aux)."""
    if kind == FREE or kind == PLANE or kind == SLAB:
        for i in range(dim):
            out[i] = v[i]
        return
    if kind == ELLIPSOID:
        for i in range(dim):
            out[i] = row[ROW_LINKS + i] / row[ROW_RADIUS] * v[i]
        return
    uv = 0.0
    gv = 0.0
    for i in range(dim):
        uv += aux[AUX_U + i] * v[i]
        gv += aux[AUX_G + i] * v[i]
    for i in range(dim):
        out[i] = (aux[AUX_DH] * uv * aux[AUX_U + i] + aux[AUX_HR] * (v[i] - uv * aux[AUX_U + i])
                  + aux[AUX_BR] * gv * aux[AUX_U + i])


@nb.njit(cache=True)
def forward(kind: int, row: np.ndarray, dim: int, s: np.ndarray, q: np.ndarray, table: np.ndarray) -> None:
    """q = f(s) into q[:dim]."""
    if kind == FREE or kind == PLANE or kind == SLAB:
        for i in range(dim):
            q[i] = s[i]
        return
    if kind == ELLIPSOID:
        for i in range(dim):
            q[i] = row[i] + row[ROW_LINKS + i] / row[ROW_RADIUS] * (s[i] - row[i])
        return
    r = 0.0
    for i in range(dim):
        r += (s[i] - row[i]) ** 2
    r = np.sqrt(r)
    u = np.zeros(3)
    g = np.zeros(3)
    for i in range(dim):
        u[i] = (s[i] - row[i]) / r
    rho = model_rho(kind, row, dim, u, g, table)
    beta, _ = _blend(r, row[ROW_RADIUS], row[ROW_OUTER])
    h = r + (rho - row[ROW_RADIUS]) * beta
    for i in range(dim):
        q[i] = row[i] + h * u[i]


class ModelMap:
    """Python view of one model's map (for tests, plots and setup code; the planner uses the kernels directly)."""

    def __init__(self, kind: int, row: np.ndarray, dim: int, table: np.ndarray | None = None) -> None:
        self.kind, self.row, self.dim = int(kind), np.asarray(row, dtype=float), int(dim)
        self.table = np.zeros((1, 4)) if table is None else np.ascontiguousarray(table, dtype=float)

    def _pad(self, x: np.ndarray) -> np.ndarray:
        out = np.zeros(3)
        out[: self.dim] = np.asarray(x, dtype=float)[: self.dim]
        return out

    def forward(self, s: np.ndarray) -> np.ndarray:
        """q = f(s), radians."""
        q = np.zeros(3)
        forward(self.kind, self.row, self.dim, self._pad(s), q, self.table)
        return q[: self.dim]

    def inverse(self, q: np.ndarray) -> np.ndarray:
        """s = f^-1(q), radians."""
        s, aux = np.zeros(3), np.zeros(AUX)
        model_state(self.kind, self.row, self.dim, self._pad(q), s, aux, self.table)
        return s[: self.dim]

    def distance(self, q: np.ndarray) -> float:
        """d = |q - c| - rho(u), radians (negative inside the model)."""
        s, aux = np.zeros(3), np.zeros(AUX)
        return float(model_state(self.kind, self.row, self.dim, self._pad(q), s, aux, self.table))

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """grad_q d: the outward normal direction of the model's level sets at q (not unit length in general)."""
        s, aux = np.zeros(3), np.zeros(AUX)
        model_state(self.kind, self.row, self.dim, self._pad(q), s, aux, self.table)
        return aux[AUX_NORMAL : AUX_NORMAL + self.dim].copy()

    def rho(self, u: np.ndarray) -> float:
        """Radius of the model's surface along the unit direction u, radians (-1 if the ray never leaves it)."""
        return float(model_rho(self.kind, self.row, self.dim, self._pad(u), np.zeros(3), self.table))

    def jacobian(self, s: np.ndarray) -> np.ndarray:
        """dq/ds at s, shape (dim, dim)."""
        s_back, aux = np.zeros(3), np.zeros(AUX)
        model_state(self.kind, self.row, self.dim, self._pad(self.forward(s)), s_back, aux, self.table)
        cols = []
        for i in range(self.dim):
            e, out = np.zeros(3), np.zeros(3)
            e[i] = 1.0
            apply_jacobian(self.kind, self.row, self.dim, aux, e, out)
            cols.append(out[: self.dim])
        return np.stack(cols, axis=1)
