"""Tabulated radius of a wall joint set (maps.WALL_TABLE): a table lookup and one Newton step instead of a Newton solve.

The set {q : sum_m l_m cos(q_m - c_m) >= k} of maps.RADIAL_WALL has the radius rho(u), the root in (0, pi) of
g(rho) = sum_m l_m cos(rho u_m) - k along the unit direction u. It depends on (l, k) only, so one table serves every
periodic image of a set (and every wall at the same distance).

**Parameterisation (cube faces).** Let i = argmax_m |u_m|, U = |u_i| >= 1/sqrt(dim), and a, b = |u_j| / U, |u_k| / U
in [0, 1] (j < k the other axes; b absent in 2-D). With w = u / U the boundary point is c + t w, t = rho U, and t is
the root of F(t) = l_i cos t + l_j cos(t a) + l_k cos(t b) - k (cos is even: the signs of u do not matter). On
0 < t <= pi every angle t, t a, t b lies in [0, pi], so F_t = -(l_i sin t + l_j a sin(t a) + l_k b sin(t b)) < 0 and
F_a = -l_j t sin(t a) <= 0, F_b <= 0: the root T(a, b) is unique and *decreasing in a and in b*, so on a cell
[a0, a1] x [b0, b1] it lies in [T(a1, b1), T(a0, b0)], the values at two corners.

**Table.** T at the (N + 1)^(dim - 1) nodes of a uniform grid on each of the dim faces (exact roots), interpolated
bilinearly (linearly in 2-D): t0.

**Error bound (proved, per cell).** Bilinear interpolation of T errs by at most E_C = h^2/8 (M_aa + M_bb) (linear in
a, then in b: each pass errs by h^2/8 max |second derivative| and the second averages), where by the implicit
function theorem T_a = -F_a / F_t and T_aa = -(F_aa + 2 F_ta T_a + F_tt T_a^2) / F_t, bounded on the cell with
t in [T11, T00]: |F_t| >= m = l_i min(sin T11, sin T00) + l_j a0 min(sin(T11 a0), sin(T00 a1)) + (same for b)
(sin is concave on [0, pi]), |F_a| <= l_j T00 S_a (S_a = max sin on [T11 a0, T00 a1]), |F_aa| <= l_j T00^2,
|F_ta| <= l_j (S_a + T00 a1), |F_tt| <= l_i + l_j a1^2 + l_k b1^2; M_aa = (l_j T00^2 + 2 l_j (S_a + T00 a1) A
+ |F_tt| A^2) / m with A = l_j T00 S_a / m (and the same with b, l_k).

**One Newton step.** rho0 = t0 / U errs by e0 <= E_C / U; one Newton step on g from rho0, rho1 = rho0 - g(rho0) /
g'(rho0), errs by |rho1 - rho| = |g''(xi)| e0^2 / (2 |g'(rho0)|) (Taylor with Lagrange remainder), with |g''| <=
sum_m l_m u_m^2 <= l_max and |g'(rho0)| = U |F_t(t0)| >= U m', m' the bound m above over the widened range
t in [T11 - E_C, T00 + E_C] (which must stay in (0, pi]); with 1/U <= |w(a1, b1)|:
K_C = l_max E_C^2 |w(a1, b1)|^3 / (2 m') + 1e-12 (rounding) >= |rho1 - rho| on the cell.

**The model's radius** is rho1 + K with K interpolated like t from per-node values (each node: the largest K_C of
the cells around it, so the interpolated K >= K_C on every cell): rho <= rho1 + K <= rho + 2 K. Its tangential
gradient is the implicit-function formula of maps.RADIAL_WALL with the sines at rho1 to first order from rho0
(sin(rho1 u) ~ sin(rho0 u) + (rho1 - rho0) u cos(rho0 u), from the step's own sines and cosines). R (the
ball's radius, >= every model radius) = max over cells of T00 |w(a1, b1)| (>= rho on the cell: T decreasing, |w|
increasing) + 2 max K. A set whose bound cannot be established (m' <= 0) gets no table (:func:`build` returns a negative R): maps.RADIAL_WALL's Newton solve is used instead.

Table block in the models' shared (T, 4) table from row ``first``: row ``first`` = (N, dim, 0, 0), then the node
values, two per node (t, K), face after face, node index ia (N + 1) + ib (2-D: ia), packed row-major four to a row.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from fluidbench.planning.fluid.layout import AUX_G, AUX_U, ROW_K, ROW_LINKS, ROW_TABLE

SQRT3 = math.sqrt(3.0)
ROUNDING = 1e-12  # rad added to every E_C and K: the node roots' and the step's floating point
STEP_TOL = 1e-8  # rad: a node's Newton solve stops after a step this small (quadratic convergence: error ~1e-16)


def block_rows(dim: int, cells: int) -> int:
    """Rows of the (T, 4) table one wall table takes (header included)."""
    values = 2 * dim * (cells + 1) ** (dim - 1)
    return 1 + (values + 3) // 4


@nb.njit(cache=True, inline='always')
def _others(i: int, dim: int) -> tuple[int, int]:
    """The axes other than i, in order (the second -1 in 2-D)."""
    if dim == 2:
        return (1, -1) if i == 0 else (0, -1)
    if i == 0:
        return 1, 2
    if i == 1:
        return 0, 2
    return 0, 1


@nb.njit(cache=True, inline='always')
def _get(table: np.ndarray, first: int, v: int) -> float:
    p = 4 * (first + 1) + v
    return table[p >> 2, p & 3]


@nb.njit(cache=True)
def _set(table: np.ndarray, first: int, v: int, value: float) -> None:
    p = 4 * (first + 1) + v
    table[p >> 2, p & 3] = value


@nb.njit(cache=True)
def _root(li: float, lj: float, lk: float, k: float, a: float, b: float, guess: float) -> float:
    """T(a, b): the root of F on (0, pi / |w|) (it exists: the set does not wrap, maps.wall_wraps) by Newton from
    guess, safeguarded by bisection; stops when a step is below STEP_TOL (the next error is then ~1e-16)."""
    lo = 0.0
    hi = np.pi / np.sqrt(1.0 + a * a + b * b)
    t = guess if 0.0 < guess < hi else 0.5 * hi
    for _ in range(100):
        f = li * np.cos(t) + lj * np.cos(t * a) + lk * np.cos(t * b) - k
        if f == 0.0:
            return t
        df = -(li * np.sin(t) + lj * a * np.sin(t * a) + lk * b * np.sin(t * b))
        if f > 0.0:
            lo = t
        else:
            hi = t
        new = t - f / df if df < 0.0 else 0.5 * (lo + hi)
        if not (lo < new < hi):
            new = 0.5 * (lo + hi)
        if abs(new - t) < STEP_TOL:
            return new
        t = new
    return t


@nb.njit(cache=True)
def _sin_range(x: float, y: float) -> tuple[float, float]:
    """(min, max) of sin on [x, y] within [0, pi] (concave: the min at an end)."""
    sx, sy = np.sin(x), np.sin(y)
    return min(sx, sy), (1.0 if x <= 0.5 * np.pi <= y else max(sx, sy))


@nb.njit(cache=True)
def _slope_bound(l_own: float, t_hi: float, c1: float, s_max: float, f_tt: float, m: float) -> float:
    """M_aa of the module doc for one parameter (own link l_own, its upper end c1, S = s_max)."""
    if l_own == 0.0:
        return 0.0
    slope = l_own * t_hi * s_max / m
    return (l_own * t_hi * t_hi + 2.0 * l_own * (s_max + t_hi * c1) * slope + f_tt * slope * slope) / m


@nb.njit(cache=True)
def _face(li: float, lj: float, lk: float, k: float, dim: int, cells: int, t: np.ndarray, node_k: np.ndarray,
          sin_t: np.ndarray, l_max: float) -> float:
    """One face: the roots T at its nodes into t (sin_t: a work array), the largest K_C of the cells around each node
    into node_k; returns the largest T00 |w(a1, b1)| over its cells (rad), or -1 (no bound)."""
    n1 = cells + 1
    h = 1.0 / cells
    rows_b = n1 if dim == 3 else 1
    for ia in range(n1):
        for ib in range(rows_b):  # warm start: the parabola through the last three roots of the row (or column)
            if ib >= 3:
                guess = 3.0 * (t[ia, ib - 1] - t[ia, ib - 2]) + t[ia, ib - 3]
            elif ib >= 1:
                guess = 2.0 * t[ia, ib - 1] - t[ia, ib - 2] if ib == 2 else t[ia, 0]
            elif ia >= 3:
                guess = 3.0 * (t[ia - 1, 0] - t[ia - 2, 0]) + t[ia - 3, 0]
            else:
                guess = t[ia - 1, 0] if ia >= 1 else 0.0
            t[ia, ib] = _root(li, lj, lk, k, ia * h, ib * h, guess)
            sin_t[ia, ib] = np.sin(t[ia, ib])
            node_k[ia, ib] = 0.0
    big_r = 0.0
    for ia in range(cells):
        a0, a1 = ia * h, (ia + 1) * h
        for ib in range(max(rows_b - 1, 1)):
            b0, b1 = (ib * h, (ib + 1) * h) if dim == 3 else (0.0, 0.0)
            ib1 = ib + 1 if dim == 3 else 0
            t_hi, t_lo = t[ia, ib], t[ia + 1, ib1]  # T is decreasing in a and b: its range on the cell
            sa_min, sa_max = _sin_range(t_lo * a0, t_hi * a1)
            sb_min, sb_max = _sin_range(t_lo * b0, t_hi * b1)
            m = li * min(sin_t[ia + 1, ib1], sin_t[ia, ib]) + lj * a0 * sa_min + lk * b0 * sb_min
            if m <= 0.0:
                return -1.0
            f_tt = li + lj * a1 * a1 + lk * b1 * b1  # >= |F_tt|
            e_cell = h * h / 8.0 * (_slope_bound(lj, t_hi, a1, sa_max, f_tt, m)
                                    + _slope_bound(lk, t_hi, b1, sb_max, f_tt, m)) + ROUNDING
            m_wide = m - f_tt * e_cell  # |F_t| within e_cell of the roots (F_t is f_tt-Lipschitz in t)
            if m_wide <= 0.0:
                return -1.0
            w11 = np.sqrt(1.0 + a1 * a1 + b1 * b1)
            k_cell = l_max * e_cell * e_cell * w11 ** 3 / (2.0 * m_wide) + ROUNDING
            big_r = max(big_r, t_hi * w11)
            for da in range(2):
                for db in range(2 if dim == 3 else 1):
                    node_k[ia + da, ib + db] = max(node_k[ia + da, ib + db], k_cell)
    return big_r


@nb.njit(cache=True)
def build(links: np.ndarray, k: float, dim: int, cells: int, table: np.ndarray, first: int) -> tuple[float, float]:
    """Fill the table block from row ``first`` (module doc) for the set sum l_m cos(q_m) >= k (links: 3 entries,
    zero past dim), which must not wrap around an axis (maps.wall_wraps false); returns (R, K_max), rad: R a bound
    on the model's radius, K_max the largest inflation. R < 0: no table (the bound cannot be established)."""
    n1 = cells + 1
    nodes = n1 ** (dim - 1)
    table[first, 0] = cells
    table[first, 1] = dim
    table[first, 2] = 0.0
    table[first, 3] = 0.0
    l_max = 0.0
    for m in range(dim):
        l_max = max(l_max, links[m])
    big_r = 0.0
    k_max = 0.0
    t = np.zeros((n1, n1))
    node_k = np.zeros((n1, n1))
    sin_t = np.zeros((n1, n1))
    for i in range(dim):
        j, kk = _others(i, dim)
        face_r = _face(links[i], links[j], links[kk] if dim == 3 else 0.0, k, dim, cells, t, node_k, sin_t, l_max)
        if face_r < 0.0:
            return -1.0, -1.0
        big_r = max(big_r, face_r)
        for ia in range(n1):
            for ib in range(n1 if dim == 3 else 1):
                v = 2 * (i * nodes + ia * (n1 if dim == 3 else 1) + ib)
                _set(table, first, v, t[ia, ib])
                _set(table, first, v + 1, node_k[ia, ib])
                k_max = max(k_max, node_k[ia, ib])
    return big_r + 2.0 * k_max, k_max


@nb.njit(cache=True, inline='always')
def table_rho(rows: np.ndarray, i: int, dim: int, auxs: np.ndarray, table: np.ndarray) -> float:
    """rho of model i's tabulated set (its params row rows[i], its table block from row rows[i, ROW_TABLE]) along the
    unit direction u = auxs[i, AUX_U:AUX_U + 3] (the table lookup, one Newton step, + K; module doc) and, into
    auxs[i, AUX_G:AUX_G + 3], the implicit-function gradient of maps.RADIAL_WALL (not yet projected) with the sines
    at the step's end taken to first order from those at its start. Rows and an index, not row views: the field's
    loop makes no array view (slots: fluid.layout)."""
    first = int(rows[i, ROW_TABLE])
    cells = int(table[first, 0])
    n1 = cells + 1
    face = 0
    big_u = abs(auxs[i, AUX_U])
    for m in range(1, dim):
        if abs(auxs[i, AUX_U + m]) > big_u:
            big_u = abs(auxs[i, AUX_U + m])
            face = m
    inv = 1.0 / big_u
    j, kk = _others(face, dim)
    fa = abs(auxs[i, AUX_U + j]) * inv * cells
    ia = min(int(fa), cells - 1)
    fa -= ia
    if dim == 3:
        nodes = n1 * n1
        fb = abs(auxs[i, AUX_U + kk]) * inv * cells
        ib = min(int(fb), cells - 1)
        fb -= ib
        v00 = 2 * (face * nodes + ia * n1 + ib)
        v10 = v00 + 2 * n1
        w00, w10, w01, w11 = (1.0 - fa) * (1.0 - fb), fa * (1.0 - fb), (1.0 - fa) * fb, fa * fb
        t0 = (w00 * _get(table, first, v00) + w10 * _get(table, first, v10) + w01 * _get(table, first, v00 + 2)
              + w11 * _get(table, first, v10 + 2))
        inflate = (w00 * _get(table, first, v00 + 1) + w10 * _get(table, first, v10 + 1)
                   + w01 * _get(table, first, v00 + 3) + w11 * _get(table, first, v10 + 3))
    else:
        v0 = 2 * (face * n1 + ia)
        t0 = (1.0 - fa) * _get(table, first, v0) + fa * _get(table, first, v0 + 2)
        inflate = (1.0 - fa) * _get(table, first, v0 + 1) + fa * _get(table, first, v0 + 3)
    rho0 = t0 * inv
    g = -rows[i, ROW_K]
    den = 0.0
    c0 = c1 = c2 = 0.0  # the cosines, in scalars
    for m in range(dim):
        x = rho0 * auxs[i, AUX_U + m]
        c = np.cos(x)
        if m == 0:
            c0 = c
        elif m == 1:
            c1 = c
        else:
            c2 = c
        g += rows[i, ROW_LINKS + m] * c
        auxs[i, AUX_G + m] = rows[i, ROW_LINKS + m] * np.sin(x)
        den += auxs[i, AUX_G + m] * auxs[i, AUX_U + m]
    step = g / den  # Newton: rho0 - g / g', g' = -den
    rho = rho0 + step + inflate
    den = 0.0
    for m in range(dim):  # l_m sin(rho1 u_m) to first order from rho0 (its error ~ step^2)
        cos_m = c0 if m == 0 else (c1 if m == 1 else c2)
        auxs[i, AUX_G + m] += step * auxs[i, AUX_U + m] * rows[i, ROW_LINKS + m] * cos_m
        den += auxs[i, AUX_G + m] * auxs[i, AUX_U + m]
    for m in range(dim):
        auxs[i, AUX_G + m] *= -rho / den
    return rho
