"""The exact radial wall map for an n-link arm: joint j's wall set in (theta_1..theta_j), sent onto a j-ball.

A wall's C-obstacle is a union over joints (docs/design.md, "The flow in n dimensions"): joint j (the end of link j)
is beyond the wall when G_j(theta) = sum_{i<=j} l_i cos(theta_i - beta) >= k', beta the direction from the base
towards the wall, k' = k - width/2 - margin. The set is star-shaped about c = (beta, ..., beta), with radius

  rho(u): the root in (0, pi) of sum_i l_i cos(rho u_i) = k'   (fluid.maps.wall_rho, whose loop is dimension-free)
  d rho / d u_i = -rho l_i sin(rho u_i) / sum_j l_j u_j sin(rho u_j)            (implicit function theorem)

along the unit direction u. With x_i = u_i^2 on the simplex, cos(r sqrt(x)) is convex for r sqrt(x) in [0, pi]
(second derivative r^4 (sin y - y cos y) / (4 y^3) >= 0, y = r sqrt(x)), so max_u sum_i l_i cos(r u_i) is reached at
an axis u = e_m and (eq. W1)

  max_u rho(u) = max_m acos((k' - L + l_m) / l_m),   L = sum_i l_i,

exact, with no sampling. A root exists on every ray iff L - 2 l_m < k' for every m, else the set wraps around an
axis (fluid.maps.wall_wraps), and the set is non-empty iff k' < L. Wrapping sets are star-shaped too, cell by cell:
within the cell |q_i - c_i| <= pi every term l_i cos(t u_i) decreases along the ray c + t u (t |u_i| <= pi), so the
set's part in the cell is star-shaped about c with (eq. W2)

  rho(u) = the root in (0, t_cell), or t_cell = pi / max_i |u_i| (the cell's face) where there is none,

and the set is the union of its 2 pi images of that part. rho <= pi sqrt(n) bounds R where W1 does not apply.
The map is the shell map of fluid.maps with
n-vectors: r = |s - c|, u = (s - c) / r, beta(r) the smoothstep blend on [R, R_out] (1 inside, 0 outside),
q = c + h u with h = r + (rho(u) - R) beta(r), R >= max rho so h' >= 1, and
J v = h' (u.v) u + (h / r)(v - (u.v) u) + (beta / r)(g.v) u, det J = h' (h / r)^(n-1), g = grad_u rho tangential.

Work array (aux, AUX_SLOTS n + AUX_SCALARS floats) written by :func:`wall_state`: [0:n] u, [n:2n] g,
[2n:3n] grad_q d (the outward normal direction), then h', h / r, beta / r, rho (the next call's warm start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from fluidbench.planning.fluid.maps import RHO_TOL, _blend, wall_rho, wall_wraps
from fluidbench.world.scene import Wall

AUX_SLOTS = 3
AUX_SCALARS = 4
RADIUS_PAD_RAD = 1e-3  # R = max rho + this (as fluid.obstacles): h' >= 1 with room to spare


def aux_size(n: int) -> int:
    """Length of the work array :func:`wall_state` writes for a set in n angles."""
    return AUX_SLOTS * n + AUX_SCALARS


@nb.njit(cache=True)
def _ray_root(u: np.ndarray, links: np.ndarray, k: float, n: int, lo: float, hi: float) -> float:
    """The root of sum_i l_i cos(t u_i) = k in (lo, hi), where the sum is >= k at lo and < k at hi (decreasing on
    the cell): safeguarded Newton from the midpoint."""
    t = 0.5 * (lo + hi)
    for _ in range(200):
        g = -k
        dg = 0.0
        for i in range(n):
            g += links[i] * np.cos(t * u[i])
            dg -= links[i] * u[i] * np.sin(t * u[i])
        if abs(g) < RHO_TOL:
            return t
        if g > 0.0:
            lo = t
        else:
            hi = t
        new = t - g / dg if dg < 0.0 else 0.5 * (lo + hi)
        if new <= lo or new >= hi:
            new = 0.5 * (lo + hi)
        if abs(new - t) < RHO_TOL:
            return new
        t = new
    return t


@nb.njit(cache=True)
def wall_rho_grad(u: np.ndarray, links: np.ndarray, k: float, n: int, guess: float, grad: np.ndarray) -> float:
    """rho(u) of the set sum_i l_i cos(q_i - c_i) >= k within its cell |q_i - c_i| <= pi (rad; eq. W2) and, in
    grad[:n], the tangential part of grad_u rho (module docstring). On a ray along which the set reaches the cell's
    face (a wrapping set) rho is the face's distance t_cell = pi / max_i |u_i| and grad that of t_cell."""
    for i in range(n):
        grad[i] = 0.0
    rho = wall_rho(u, links, k, n, guess if 0.0 < guess < np.pi else 0.5 * np.pi)
    if rho < 0.0:  # the set reaches t = pi along u: up to the cell's face, or a root in (pi, t_cell)
        top = 0
        for i in range(n):
            if abs(u[i]) > abs(u[top]):
                top = i
        t_cell = np.pi / abs(u[top])
        g_cell = -k
        for i in range(n):
            g_cell += links[i] * np.cos(t_cell * u[i])
        if g_cell >= 0.0:
            grad[top] = -t_cell / u[top]  # d (pi / |u_m|) / d u_m
            radial = grad[top] * u[top]
            for i in range(n):
                grad[i] -= radial * u[i]
            return t_cell
        rho = _ray_root(u, links, k, n, np.pi, t_cell)
    den = 0.0
    for j in range(n):
        den += links[j] * u[j] * np.sin(rho * u[j])
    radial = 0.0
    for i in range(n):
        grad[i] = -rho * links[i] * np.sin(rho * u[i]) / den
        radial += grad[i] * u[i]
    for i in range(n):
        grad[i] -= radial * u[i]
    return rho


@nb.njit(cache=True)
def shell_radius(rq: float, rho: float, big_r: float, r_out: float) -> float:
    """The S-space radius r with h(r) = rq, h(r) = r + (rho - R) beta(r) (monotone, h' >= 1): safeguarded Newton."""
    if rq <= rho:
        return rq - rho + big_r
    if rq >= r_out:
        return rq
    lo = big_r
    hi = r_out
    r = big_r + (rq - rho) * (r_out - big_r) / (r_out - rho)
    for _ in range(60):
        beta, dbeta = _blend(r, big_r, r_out)
        res = r + (rho - big_r) * beta - rq
        if abs(res) < RHO_TOL:
            return r
        if res > 0.0:
            hi = r
        else:
            lo = r
        new = r - res / (1.0 + (rho - big_r) * dbeta)
        if new <= lo or new >= hi:
            new = 0.5 * (lo + hi)
        if abs(new - r) < RHO_TOL:
            return new
        r = new
    return r


@nb.njit(cache=True)
def wall_state(q: np.ndarray, c: np.ndarray, links: np.ndarray, k: float, big_r: float, r_out: float, n: int,
               s: np.ndarray, aux: np.ndarray) -> float:
    """Invert the map at q: s = f^-1(q) into s[:n], aux as in the module docstring; return d = |q - c| - rho(u)
    (rad; -inf at the centre)."""
    rq = 0.0
    for i in range(n):
        rq += (q[i] - c[i]) ** 2
    rq = np.sqrt(rq)
    if rq == 0.0:
        return -np.inf
    u = aux[0:n]
    for i in range(n):
        u[i] = (q[i] - c[i]) / rq
    rho = wall_rho_grad(u, links, k, n, aux[AUX_SLOTS * n + 3], aux[n:2 * n])
    return shell_state(rq, rho, c, big_r, r_out, n, s, aux)


@nb.njit(cache=True)
def shell_state(rq: float, rho: float, c: np.ndarray, big_r: float, r_out: float, n: int, s: np.ndarray,
                aux: np.ndarray) -> float:
    """The shell map's inverse at q = c + rq u for any star set (module docstring), given u in aux[0:n], rho(u) and
    its tangential gradient g in aux[n:2n]: s = f^-1(q) into s[:n], the rest of aux; returns d = rq - rho (rad)."""
    last = AUX_SLOTS * n
    aux[last + 3] = rho
    for i in range(n):
        aux[2 * n + i] = aux[i] - aux[n + i] / rq
    r = shell_radius(rq, rho, big_r, r_out)
    beta, dbeta = _blend(r, big_r, r_out)
    for i in range(n):
        s[i] = c[i] + r * aux[i]
    aux[last] = 1.0 + (rho - big_r) * dbeta
    aux[last + 1] = rq / r if r > 0.0 else 1.0
    aux[last + 2] = beta / r if r > 0.0 else 0.0
    return rq - rho


@nb.njit(cache=True)
def apply_wall_jacobian(aux: np.ndarray, n: int, v: np.ndarray, out: np.ndarray) -> None:
    """out[:n] = J v at the point :func:`wall_state` last inverted into aux."""
    last = AUX_SLOTS * n
    uv = 0.0
    gv = 0.0
    for i in range(n):
        uv += aux[i] * v[i]
        gv += aux[n + i] * v[i]
    for i in range(n):
        out[i] = aux[last] * uv * aux[i] + aux[last + 1] * (v[i] - uv * aux[i]) + aux[last + 2] * gv * aux[i]


@nb.njit(cache=True)
def wall_forward(s: np.ndarray, c: np.ndarray, links: np.ndarray, k: float, big_r: float, r_out: float, n: int,
                 q: np.ndarray, work: np.ndarray) -> None:
    """q = f(s) into q[:n]; work: a (2, n) work array (u and g)."""
    r = 0.0
    for i in range(n):
        r += (s[i] - c[i]) ** 2
    r = np.sqrt(r)
    u = work[0]
    for i in range(n):
        u[i] = (s[i] - c[i]) / r
    rho = wall_rho_grad(u, links, k, n, 0.0, work[1])
    beta, _ = _blend(r, big_r, r_out)
    h = r + (rho - big_r) * beta
    for i in range(n):
        q[i] = c[i] + h * u[i]


def wall_rho_bound(links: np.ndarray, k: float) -> float | None:
    """max_u rho(u) of the set sum_i l_i cos(q_i - c_i) >= k by eq. W1 (rad, exact), or None where the set wraps
    around an axis (no root on some ray) or is empty (k >= sum l)."""
    links = np.asarray(links, dtype=float)
    if k >= links.sum() or wall_wraps(links, k):
        return None
    return float(np.max(np.arccos((k - links.sum() + links) / links)))


def cell_rho_bound(links: np.ndarray, k: float) -> float:
    """An upper bound of eq. W2's rho (rad): eq. W1's exact maximum, or pi sqrt(n) for a wrapping set."""
    bound = wall_rho_bound(links, k)
    return np.pi * np.sqrt(len(links)) if bound is None else bound


@dataclass(frozen=True)
class WallSet:
    """Joint j's set of one wall: sum_{i<=j} l_i cos(theta_i - beta) >= k' (m), in the first j angles.

    joint: j (1-based). links: l_1..l_j (m). beta: direction from the base towards the wall (rad). k: the inflated
    offset k' (m). radius: max rho by eq. W1 (rad), None where the set wraps around an axis."""

    joint: int
    links: tuple[float, ...]
    beta: float
    k: float
    radius: float | None


def wall_sets(links: tuple[float, ...], width: float, wall: Wall, margin_m: float = 0.005) -> list[WallSet]:
    """Every joint's set of one wall for an arm of any number of links (width, margin_m: m): the joints that can
    reach the inflated line k' = k - width/2 - margin, link 1's (an interval of theta_1, not a ball) included."""
    k = wall.offset - width / 2.0 - margin_m
    if k <= 0.0:
        raise ValueError(f"nd_maps: wall offset {wall.offset} m is within width/2 + margin = "
                         f"{width / 2.0 + margin_m} m of the base")
    out = []
    for joint in range(1, len(links) + 1):
        chain = np.asarray(links[:joint], dtype=float)
        if chain.sum() <= k:
            continue
        out.append(WallSet(joint, tuple(chain), wall.beta, k, wall_rho_bound(chain, k)))
    return out


class RadialWallMap:
    """Python view of one joint set's exact radial map in n = j angles (tests, setup code).

    center: the centre (beta, ..., beta) or a 2 pi image of it (rad); links, k: the set (m); shell_rad: R_out - R.
    """

    def __init__(self, links: np.ndarray, k: float, center: np.ndarray, shell_rad: float = 1.0) -> None:
        self.links = np.ascontiguousarray(links, dtype=float)
        self.n = len(self.links)
        self.k = float(k)
        self.center = np.ascontiguousarray(center, dtype=float)
        if self.center.shape != (self.n,):
            raise ValueError(f"nd_maps: center has shape {self.center.shape}, expected ({self.n},)")
        if self.k >= self.links.sum():
            raise ValueError(f"nd_maps: the set sum l_i cos(q_i) >= {self.k} of links {self.links.tolist()} is empty")
        self.big_r = cell_rho_bound(self.links, self.k) + RADIUS_PAD_RAD
        self.r_out = self.big_r + float(shell_rad)

    def _state(self, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        s, aux = np.zeros(self.n), np.zeros(aux_size(self.n))
        d = wall_state(np.ascontiguousarray(q, dtype=float), self.center, self.links, self.k, self.big_r, self.r_out,
                       self.n, s, aux)
        return float(d), s, aux

    def rho(self, u: np.ndarray) -> float:
        """Radius of the set along the unit direction u (rad)."""
        return float(wall_rho_grad(np.ascontiguousarray(u, dtype=float), self.links, self.k, self.n, 0.0,
                                   np.zeros(self.n)))

    def forward(self, s: np.ndarray) -> np.ndarray:
        """q = f(s) (rad)."""
        q = np.zeros(self.n)
        wall_forward(np.ascontiguousarray(s, dtype=float), self.center, self.links, self.k, self.big_r, self.r_out,
                     self.n, q, np.zeros((2, self.n)))
        return q

    def inverse(self, q: np.ndarray) -> np.ndarray:
        """s = f^-1(q) (rad)."""
        return self._state(q)[1]

    def distance(self, q: np.ndarray) -> float:
        """d = |q - c| - rho(u) (rad; negative inside the set)."""
        return self._state(q)[0]

    def jacobian(self, s: np.ndarray) -> np.ndarray:
        """dq/ds at s, shape (n, n)."""
        _, _, aux = self._state(self.forward(s))
        out = np.zeros((self.n, self.n))
        for i, e in enumerate(np.eye(self.n)):
            apply_wall_jacobian(aux, self.n, e, out[:, i])
        return out


def joint_clearance(links: np.ndarray, beta: float, k: float, q: np.ndarray) -> np.ndarray:
    """k - G_j(q) for every joint j = 1..len(q) (m): each joint's distance from the line at offset k, positive on the
    base's side (the radial model's truth, for tests and setup)."""
    return k - np.cumsum(np.asarray(links, dtype=float) * np.cos(np.asarray(q, dtype=float) - beta))

