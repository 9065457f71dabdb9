"""Potential flow of a source and a sink about an n-ball in R^n (n = 2..7): the sphere theorem in n dimensions.

Conventions as fluid.flow (docs/design.md, "The flow in n dimensions"): velocity = grad(phi), a source has strength
m > 0 (its flux), a sink m < 0, S-space coordinates are radians. omega_n = 2 pi^(n/2) / Gamma(n/2) is the area of the
unit sphere S^(n-1) (2 pi, 4 pi, 2 pi^2, ...).

- Point source m at p (n >= 3): phi = -m / ((n - 2) omega_n |x - p|^(n-2)), v = m (x - p) / (omega_n |x - p|^n).
  n = 2: phi = m ln|x - p| / (2 pi), v as above.
- Image system of a ball (c, R) for a source m at p, f = |p - c| > R (Neumann: no normal velocity on the sphere).
  With the interior expansion |x - p|^(2-n) = sum_l H_l (H_l homogeneous harmonic of degree l about c), the image is
  sum_l l / (l + n - 2) K[H_l] (K: Kelvin transform in the sphere), i.e. (eq. N1)
    phi_img(x) = kappa [ G(x - p*) - (n - 2) int_0^1 s^(n-3) G(x - c - s (p* - c)) ds ],  kappa = (R / f)^(n-2),
  G the point-source potential of strength m and p* = c + R^2 (p - c) / f^2 the inverse point: a Kelvin image
  m (R / f)^(n-2) at p* plus a line sink on the segment c -> p* of density (per unit length l from c)
    lambda(l) = -(n - 2) m l^(n-3) / R^(n-2)                                                       (eq. N2)
  whose total -m (R / f)^(n-2) cancels the Kelvin image (net image strength 0). n = 3: image m R / f and a uniform
  line sink -m / R (Weiss, fluid.flow). n = 2: the n -> 2 limit puts the line's mass at c: the circle theorem,
  +m at p* and -m at c (Milne-Thomson).
- The line integral (n >= 3) by composite Gauss-Legendre (GL_NODES per panel) on panels graded geometrically (ratio
  GRADING) away from the parameter s* in [0, 1] of the segment point nearest x, the first panel no longer than the
  distance eta (in units of the segment) from s* to the integrand's nearest complex singularity: every panel then
  has its singularity at least one half-length away and the rule converges geometrically (error < 1e-14 relative).
A source or sink inside (or on) the ball gets no image (as in fluid.flow).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

MIN_DIM = 2
MAX_DIM = 7
GL_NODES = 12
GRADING = 3.0
_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_NODES)
_SPHERE_AREA = np.array([0.0] + [2.0 * math.pi ** (n / 2.0) / math.gamma(n / 2.0) for n in range(1, MAX_DIM + 2)])


def sphere_area(n: int) -> float:
    """omega_n, the area of the unit sphere S^(n-1) in R^n."""
    return float(_SPHERE_AREA[n])


@nb.njit(cache=True)
def add_point_source_nd(x: np.ndarray, p: np.ndarray, m: float, n: int, out: np.ndarray) -> float:
    """Add the velocity of a point source m at p in R^n to out[:n]; return its potential (0 at x = p, skipped)."""
    r2 = 0.0
    for k in range(n):
        r2 += (x[k] - p[k]) ** 2
    if r2 == 0.0:
        return 0.0
    area = _SPHERE_AREA[n]
    scale = m / (area * r2 ** (0.5 * n))
    for k in range(n):
        out[k] += scale * (x[k] - p[k])
    if n == 2:
        return m * 0.5 * np.log(r2) / area
    return -m / ((n - 2) * area * r2 ** (0.5 * (n - 2)))


@nb.njit(cache=True)
def _line_panel(x: np.ndarray, c: np.ndarray, a: np.ndarray, n: int, lo: float, hi: float, out: np.ndarray) -> float:
    """GL on [lo, hi] of int s^(n-3) (x - y) / |x - y|^n ds (added to out) and of s^(n-3) / |x - y|^(n-2) (returned),
    y = c + s a."""
    half = 0.5 * (hi - lo)
    mid = 0.5 * (hi + lo)
    pot = 0.0
    for j in range(GL_NODES):
        s = mid + half * _GL_X[j]
        r2 = 0.0
        for k in range(n):
            r2 += (x[k] - c[k] - s * a[k]) ** 2
        inv_r = 1.0 / np.sqrt(r2)
        inv = half * _GL_W[j]
        for _ in range(n - 3):  # s^(n-3) / r^(n-3), by products (pow is the rule's cost)
            inv *= s * inv_r
        inv *= inv_r
        pot += inv
        inv *= inv_r * inv_r
        for k in range(n):
            out[k] += inv * (x[k] - c[k] - s * a[k])
    return pot


@nb.njit(cache=True)
def line_integrals(x: np.ndarray, c: np.ndarray, a: np.ndarray, n: int, out: np.ndarray) -> float:
    """The line integrals of eq. N1 on the segment y(s) = c + s a, s in [0, 1] (n >= 3):
    out[:n] += int_0^1 s^(n-3) (x - y) / |x - y|^n ds; returns int_0^1 s^(n-3) / |x - y|^(n-2) ds.
    Graded composite Gauss-Legendre about the nearest point (module docstring); 0 if x lies on the segment."""
    aa = 0.0
    ax = 0.0
    for k in range(n):
        aa += a[k] * a[k]
        ax += a[k] * (x[k] - c[k])
    if aa == 0.0:
        return 0.0
    s_near = min(max(ax / aa, 0.0), 1.0)
    e2 = 0.0
    for k in range(n):
        e2 += (x[k] - c[k] - s_near * a[k]) ** 2
    eta = np.sqrt(e2 / aa)  # distance from s* to the nearest complex root of |x - y(s)|^2, in units of |a|
    if eta == 0.0:
        return 0.0
    pot = 0.0
    for side in (1.0, -1.0):
        end = 1.0 if side > 0.0 else 0.0
        room = abs(end - s_near)
        inner = 0.0
        step = eta
        while inner < room:
            outer = min(inner + step, room)
            if side > 0.0:
                pot += _line_panel(x, c, a, n, s_near + inner, s_near + outer, out)
            else:
                pot += _line_panel(x, c, a, n, s_near - outer, s_near - inner, out)
            inner = outer
            step = (GRADING - 1.0) * inner
    return pot


@nb.njit(cache=True)
def add_source_with_image_nd(
    x: np.ndarray, p: np.ndarray, m: float, c: np.ndarray, radius: float, n: int, with_image: bool,
    out: np.ndarray, work: np.ndarray,
) -> float:
    """Add the velocity of a source m at p and, if with_image and p is outside the ball (c, radius), its image system
    (eq. N1; n = 2: the circle theorem) to out[:n]; return the potential. work: two n-vectors, (2, n) or wider."""
    phi = add_point_source_nd(x, p, m, n, out)
    if not with_image:
        return phi
    f2 = 0.0
    for k in range(n):
        f2 += (p[k] - c[k]) ** 2
    if f2 <= radius * radius:
        return phi
    star = work[0]
    for k in range(n):
        star[k] = c[k] + radius * radius * (p[k] - c[k]) / f2
    if n == 2:
        phi += add_point_source_nd(x, star, m, 2, out)
        return phi + add_point_source_nd(x, c, -m, 2, out)
    kappa = m * (radius * radius / f2) ** (0.5 * (n - 2))  # m (R / f)^(n-2)
    phi += add_point_source_nd(x, star, kappa, n, out)
    line = work[1]
    for k in range(n):
        line[k] = 0.0
        star[k] -= c[k]  # the segment's direction a = p* - c
    pot = line_integrals(x, c, star, n, line)
    area = _SPHERE_AREA[n]
    for k in range(n):  # -(n - 2) kappa int s^(n-3) v_G(x - y(s)) ds, unit v_G = (x - y) / (omega |x - y|^n)
        out[k] -= (n - 2) * kappa * line[k] / area
    return phi + kappa * pot / area  # -(n - 2) kappa int s^(n-3) G ds, G = -1 / ((n - 2) omega r^(n-2))


@nb.njit(cache=True)
def obstacle_flow_nd(
    x: np.ndarray, c: np.ndarray, radius: float, n: int, source: np.ndarray, q_source: float, source_image: bool,
    sink: np.ndarray, q_sink: float, sink_image: bool, out: np.ndarray, work: np.ndarray,
) -> float:
    """S-space velocity (out[:n]) and potential (returned) of a source Q_s and a sink Q_d about one n-ball
    (fluid.flow.obstacle_flow in n dimensions); work: a (2, n) or wider work array, so nothing is allocated."""
    for k in range(n):
        out[k] = 0.0
    phi = add_source_with_image_nd(x, source, q_source, c, radius, n, source_image, out, work)
    return phi + add_source_with_image_nd(x, sink, -q_sink, c, radius, n, sink_image, out, work)


@nb.njit(cache=True)
def plane_flow_nd(
    x: np.ndarray, axis: int, value: float, n: int, source: np.ndarray, q_source: float, sink: np.ndarray,
    q_sink: float, out: np.ndarray, mirror: np.ndarray,
) -> float:
    """Velocity (out[:n]) and potential of a source and a sink beside the plane x[axis] = value, each with its mirror
    image of the same strength (fluid.flow.plane_flow in n dimensions); mirror: an n-vector work array."""
    for k in range(n):
        out[k] = 0.0
    phi = 0.0
    for p, m in ((source, q_source), (sink, -q_sink)):
        phi += add_point_source_nd(x, p, m, n, out)
        for k in range(n):
            mirror[k] = p[k]
        mirror[axis] = 2.0 * value - p[axis]
        phi += add_point_source_nd(x, mirror, m, n, out)
    return phi


def _vector(v: np.ndarray, n: int, name: str) -> np.ndarray:
    out = np.ascontiguousarray(v, dtype=float)
    if out.shape != (n,):
        raise ValueError(f"nd_flow: {name} has shape {out.shape}, expected ({n},)")
    return out


def _dimension(x: np.ndarray) -> int:
    n = len(x)
    if not MIN_DIM <= n <= MAX_DIM:
        raise ValueError(f"nd_flow: x has {n} coordinates, expected {MIN_DIM}..{MAX_DIM}")
    return n


def flow_state_nd(
    x: np.ndarray, center: np.ndarray, radius: float, source: np.ndarray, sink: np.ndarray,
    q_source: float = 1.0, q_sink: float = 1.0, images: bool = True,
) -> tuple[np.ndarray, float]:
    """Python entry point: (velocity, potential) at x of a source and a sink about the ball (center, radius) in R^n,
    n = len(x) in 2..7; images=False drops both image systems (the free-space flow)."""
    n = _dimension(x)
    out = np.zeros(n)
    phi = obstacle_flow_nd(_vector(x, n, "x"), _vector(center, n, "center"), float(radius), n,
                           _vector(source, n, "source"), float(q_source), images, _vector(sink, n, "sink"),
                           float(q_sink), images, out, np.zeros((2, n)))
    return out, float(phi)


def flow_velocity_nd(x: np.ndarray, center: np.ndarray, radius: float, source: np.ndarray, sink: np.ndarray,
                     q_source: float = 1.0, q_sink: float = 1.0, images: bool = True) -> np.ndarray:
    """The velocity of :func:`flow_state_nd` (rad per unit time)."""
    return flow_state_nd(x, center, radius, source, sink, q_source, q_sink, images)[0]


def flow_potential_nd(x: np.ndarray, center: np.ndarray, radius: float, source: np.ndarray, sink: np.ndarray,
                      q_source: float = 1.0, q_sink: float = 1.0, images: bool = True) -> float:
    """The potential phi of :func:`flow_state_nd` (its gradient is the velocity)."""
    return flow_state_nd(x, center, radius, source, sink, q_source, q_sink, images)[1]


def line_image_integrals(x: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, float]:
    """Python entry point of :func:`line_integrals` on the segment start -> end in R^n (n = len(x) >= 3):
    (int_0^1 s^(n-3) (x - y) / |x - y|^n ds, int_0^1 s^(n-3) / |x - y|^(n-2) ds), y = start + s (end - start)."""
    n = _dimension(x)
    if n < 3:
        raise ValueError("nd_flow: the line integrals of the image exist for n >= 3 (n = 2 is the circle theorem)")
    start = _vector(start, n, "start")
    out = np.zeros(n)
    pot = line_integrals(_vector(x, n, "x"), start, _vector(end, n, "end") - start, n, out)
    return out, float(pot)
