"""Potential flow in S-space: point sources and sinks, image systems, closed-form velocities.

Conventions (docs/design.md, the paper's eq. 2 and 3): velocity = grad(phi), a source has strength m > 0, a sink m < 0.
S-space coordinates are radians. All kernels are numba-compiled scalar loops over 2- or 3-vectors so that the
planner's integration loop calls them without Python overhead.

- 3-D point source: v(x) = m (x - p) / (4 pi |x - p|^3).          2-D: v(x) = m (x - p) / (2 pi |x - p|^2).
- Sphere theorem (Weiss 1944), sphere (c, R), source m at p, f = |p - c| > R: an image point source m R / f at the
  inverse point p* = c + R^2 (p - c) / f^2, plus a uniform line sink of density -m / R on the segment c -> p*.
- Uniform line source of density lam on A -> B (L = |B - A|, r1 = |x - A|, r2 = |x - B|):
  v(x) = lam L (e1 + e2) / (2 pi ((r1 + r2)^2 - L^2)), e1 = (x - A) / r1, e2 = (x - B) / r2.
- Circle theorem (Milne-Thomson), circle (c, R), source m at p: image +m at the inverse point and -m at c.
- Plane (a joint limit): the mirror image of a source is a source of the same strength.
A source or sink inside the obstacle's ball gets no image (its flow is then not tangent, and it is reported).
"""

from __future__ import annotations

import numba as nb
import numpy as np

FOUR_PI = 4.0 * np.pi
TWO_PI = 2.0 * np.pi


@nb.njit(cache=True, inline='always')
def add_point_source(x: np.ndarray, p: np.ndarray, m: float, dim: int, out: np.ndarray) -> None:
    """Add the velocity of a point source of strength m at p (2-D or 3-D free-space Green's function) to out."""
    r2 = 0.0
    for k in range(dim):
        r2 += (x[k] - p[k]) ** 2
    if r2 == 0.0:
        return
    if dim == 3:
        scale = m / (FOUR_PI * r2 * np.sqrt(r2))
    else:
        scale = m / (TWO_PI * r2)
    for k in range(dim):
        out[k] += scale * (x[k] - p[k])


@nb.njit(cache=True, inline='always')
def add_line_source(x: np.ndarray, a: np.ndarray, b: np.ndarray, lam: float, out: np.ndarray) -> None:
    """Add the velocity of a uniform 3-D line source of density lam on the segment a -> b to out (closed form)."""
    r1 = 0.0
    r2 = 0.0
    length = 0.0
    for k in range(3):
        r1 += (x[k] - a[k]) ** 2
        r2 += (x[k] - b[k]) ** 2
        length += (b[k] - a[k]) ** 2
    r1 = np.sqrt(r1)
    r2 = np.sqrt(r2)
    length = np.sqrt(length)
    if length == 0.0 or r1 == 0.0 or r2 == 0.0:
        return
    denom = (r1 + r2) ** 2 - length**2
    if denom <= 0.0:  # x on the segment: singular (only happens inside the sphere)
        return
    scale = lam * length / (TWO_PI * denom)
    for k in range(3):
        out[k] += scale * ((x[k] - a[k]) / r1 + (x[k] - b[k]) / r2)


@nb.njit(cache=True, inline='always')
def add_source_with_image(
    x: np.ndarray, p: np.ndarray, m: float, c: np.ndarray, radius: float, dim: int, with_image: bool, out: np.ndarray,
    star: np.ndarray,
) -> None:
    """Add a source m at p and, if with_image, its image system for the ball (c, radius) (sphere/circle theorem).
    star: a 3-vector work array (the inverse point), so the kernel allocates nothing."""
    add_point_source(x, p, m, dim, out)
    if not with_image:
        return
    f2 = 0.0
    for k in range(dim):
        f2 += (p[k] - c[k]) ** 2
    if f2 <= radius * radius:
        return
    for k in range(dim):
        star[k] = c[k] + radius * radius * (p[k] - c[k]) / f2
    if dim == 3:
        f = np.sqrt(f2)
        add_point_source(x, star, m * radius / f, 3, out)
        add_line_source(x, c, star, -m / radius, out)
    else:
        add_point_source(x, star, m, 2, out)
        add_point_source(x, c, -m, 2, out)


@nb.njit(cache=True, inline='always')
def obstacle_flow(
    x: np.ndarray,
    c: np.ndarray,
    radius: float,
    dim: int,
    source: np.ndarray,
    q_source: float,
    source_image: bool,
    sink: np.ndarray,
    q_sink: float,
    sink_image: bool,
    out: np.ndarray,
    work: np.ndarray,
) -> None:
    """S-space velocity (written to out[:dim]) of a source Q_s and a sink Q_d about one ball (c, radius).
    work: a 3-vector work array."""
    for k in range(dim):
        out[k] = 0.0
    add_source_with_image(x, source, q_source, c, radius, dim, source_image, out, work)
    add_source_with_image(x, sink, -q_sink, c, radius, dim, sink_image, out, work)


@nb.njit(cache=True, inline='always')
def plane_flow(
    x: np.ndarray,
    axis: int,
    value: float,
    dim: int,
    source: np.ndarray,
    q_source: float,
    sink: np.ndarray,
    q_sink: float,
    out: np.ndarray,
    mirror: np.ndarray,
) -> None:
    """S-space velocity of a source and a sink beside the plane x[axis] = value: each with its mirror image of the
    same strength (method of images), so the plane carries no normal velocity. mirror: a 3-vector work array."""
    for k in range(dim):
        out[k] = 0.0
    for p, m in ((source, q_source), (sink, -q_sink)):
        add_point_source(x, p, m, dim, out)
        for k in range(dim):
            mirror[k] = p[k]
        mirror[axis] = 2.0 * value - p[axis]
        add_point_source(x, mirror, m, dim, out)


def flow_velocity(
    x: np.ndarray,
    center: np.ndarray,
    radius: float,
    source: np.ndarray,
    sink: np.ndarray,
    q_source: float = 1.0,
    q_sink: float = 1.0,
    images: bool = True,
) -> np.ndarray:
    """Python entry point: velocity at x of a source and sink about a ball (dimension = len(x), 2 or 3)."""
    dim = len(x)
    pad = lambda v: np.concatenate([np.asarray(v, float), np.zeros(3 - dim)])  # noqa: E731
    out = np.zeros(3)
    obstacle_flow(pad(x), pad(center), float(radius), dim, pad(source), q_source, images, pad(sink), q_sink, images, out,
                  np.zeros(3))
    return out[:dim]


def line_source_velocity(x: np.ndarray, a: np.ndarray, b: np.ndarray, lam: float) -> np.ndarray:
    """Python entry point: closed-form velocity at x of a uniform line source (density lam) on a -> b (3-D)."""
    out = np.zeros(3)
    add_line_source(np.asarray(x, float), np.asarray(a, float), np.asarray(b, float), float(lam), out)
    return out
