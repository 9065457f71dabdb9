"""Exact, vectorised planar geometry of the arm's links against walls, boxes, disks and convex polygons (numpy, no FCL).

This module owns the *independent truth* the FCL scene is tested against, and the fast batched checks used where
calling FCL state by state would be too slow (C-space grids, box synthesis).

Model (the planar footprint of the FCL world in :mod:`fluidbench.world.scene`):

- Link i is the closed rectangle ``{a_i + s u_i + t v_i : 0 <= s <= l_i, |t| <= w/2}`` with a_i its start joint,
  ``u_i = (cos q_i, sin q_i)`` (absolute angle, rad), ``v_i = (-sin q_i, cos q_i)``, length l_i exactly from joint
  to joint and width w (m). Centre ``c_i = a_i + (l_i/2) u_i``, half extents ``(l_i/2, w/2)``.
- A :class:`~fluidbench.world.scene.Wall` is the closed half-plane ``{x : s(x) <= 0}`` with ``s(x) = n_hat . x + k``,
  ``k = -n_hat . point`` (n_hat points into the free side).
- A :class:`~fluidbench.world.scene.Box` is the closed rectangle with centre c, half extents ``size/2`` and axes
  ``e1 = (cos yaw, sin yaw)``, ``e2 = (-sin yaw, cos yaw)``.
- A disk is the closed disc of a centre and a radius; a convex piece is the closed convex polygon of its vertices,
  counter-clockwise (a polygon obstacle is the union of the convex pieces of its decomposition).

Signed clearance (m) = Euclidean distance between the link rectangle and the obstacle when they are apart, minus the
penetration depth (the shortest translation that separates them) when they overlap; 0 when they touch. Touching
counts as a collision (closed sets), as in FCL.

All functions take configurations ``Q`` of shape ``(..., dof)`` (rad) and broadcast over the leading axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fluidbench.world.arm import PlanarArm

__all__ = [
    "link_frames",
    "link_corners",
    "wall_clearance",
    "box_overlap",
    "box_clearance",
    "disk_clearance",
    "convex_overlaps",
    "convex_clearance",
    "point_convex_distance",
    "segment_convex_distance",
    "clearance",
    "collides",
]
# Obstacles are duck-typed here (Any): the kinds (fluidbench.world.obstacles) import this module, not the reverse.


def _check_q(arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
    Q = np.asarray(Q, dtype=float)
    if Q.ndim == 0 or Q.shape[-1] != arm.dof:
        raise ValueError(f"configurations must have shape (..., {arm.dof}), got {Q.shape}")
    return Q


def link_frames(arm: PlanarArm, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres c_i (m), unit directions u_i and half extents of each link rectangle.

    Returns ``(centres, u, half)`` with shapes ``(..., dof, 2)``, ``(..., dof, 2)`` and ``(dof, 2)``;
    ``half[i] = (l_i/2, w/2)``. The normal is ``v_i = (-u_iy, u_ix)``.
    """
    Q = _check_q(arm, Q)
    links = np.asarray(arm.links)
    u = np.stack([np.cos(Q), np.sin(Q)], axis=-1)  # (..., dof, 2)
    steps = u * links[:, None]
    ends = np.cumsum(steps, axis=-2)  # joint positions after each link
    centres = ends - 0.5 * steps  # c_i = a_i + (l_i/2) u_i = b_i - (l_i/2) u_i
    half = np.stack([0.5 * links, np.full_like(links, 0.5 * arm.width)], axis=-1)
    return centres, u, half


def _perp(u: np.ndarray) -> np.ndarray:
    """Rotate vectors by +90 degrees: (x, y) -> (-y, x)."""
    return np.stack([-u[..., 1], u[..., 0]], axis=-1)


# Corner signs in the local (u, v) frame, counter-clockwise starting at the start joint's right-hand side.
_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def link_corners(arm: PlanarArm, Q: np.ndarray) -> np.ndarray:
    """The 4 corners of each link rectangle, m: shape ``(..., dof, 4, 2)``, counter-clockwise.

    Corner order: a - (w/2) v, b - (w/2) v, b + (w/2) v, a + (w/2) v (a = start joint, b = end joint).
    """
    c, u, half = link_frames(arm, Q)
    v = _perp(u)
    su = _SIGNS[:, 0, None] * half[:, None, 0, None]  # (dof, 4, 1)
    sv = _SIGNS[:, 1, None] * half[:, None, 1, None]
    return c[..., None, :] + su * u[..., None, :] + sv * v[..., None, :]


def wall_clearance(arm: PlanarArm, wall: Any, Q: np.ndarray) -> np.ndarray:
    """Signed clearance of each link from a wall, m: shape ``(..., dof)``.

    A linear function attains its minimum over a convex polygon at a corner, so the clearance is
    ``min_corners s(x) = s(c_i) - (l_i/2)|n_hat . u_i| - (w/2)|n_hat . v_i|``; the link crosses the line iff this is
    <= 0. For a half-plane this is exact on both sides: the distance when positive, minus the penetration depth
    (the depth of the deepest corner) when negative.
    """
    c, u, half = link_frames(arm, Q)
    n = np.asarray(wall.unit_normal, dtype=float)
    nu = u @ n  # n . u_i
    nv = u[..., 0] * n[1] - u[..., 1] * n[0]  # n . v_i with v = (-u_y, u_x)
    return c @ n + wall.offset - half[:, 0] * np.abs(nu) - half[:, 1] * np.abs(nv)


def _box_axes(box: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centre, axes (rows e1, e2) and half extents of a Box."""
    cy, sy = np.cos(box.yaw), np.sin(box.yaw)
    axes = np.array([[cy, sy], [-sy, cy]])
    return np.asarray(box.center, dtype=float), axes, 0.5 * np.asarray(box.size, dtype=float)


def _sat_overlaps(arm: PlanarArm, box: Any, Q: np.ndarray) -> np.ndarray:
    """Per-axis overlap ``r_link + r_box - |d . a|`` on the 4 separating axes, m: shape ``(..., dof, 4)``.

    Separating-axis theorem for two rectangles: they are disjoint iff some edge normal (u, v of the link, e1, e2 of
    the box) has a negative overlap; when all are >= 0, the smallest is the penetration depth.
    """
    c, u, half = link_frames(arm, Q)
    v = _perp(u)
    bc, be, bh = _box_axes(box)
    d = c - bc  # (..., dof, 2)
    axes = np.stack([u, v, np.broadcast_to(be[0], u.shape), np.broadcast_to(be[1], u.shape)], axis=-2)  # (...,dof,4,2)
    # projection radii: link (l/2)|u.a| + (w/2)|v.a|, box hx|e1.a| + hy|e2.a|
    r_link = half[:, 0, None] * np.abs(np.einsum("...k,...ak->...a", u, axes)) + half[:, 1, None] * np.abs(
        np.einsum("...k,...ak->...a", v, axes)
    )
    r_box = bh[0] * np.abs(axes @ be[0]) + bh[1] * np.abs(axes @ be[1])
    return r_link + r_box - np.abs(np.einsum("...k,...ak->...a", d, axes))


def box_overlap(arm: PlanarArm, box: Any, Q: np.ndarray) -> np.ndarray:
    """Whether each link rectangle touches or overlaps a box (separating-axis test): bool ``(..., dof)``."""
    return np.all(_sat_overlaps(arm, box, Q) >= 0.0, axis=-1)


def _point_rect_distance(p: np.ndarray, centre: np.ndarray, ex: np.ndarray, ey: np.ndarray, half: np.ndarray):
    """Distance from points p to a rectangle (centre, unit axes ex, ey, half extents), 0 inside; broadcasts."""
    d = p - centre
    lx = np.abs(np.sum(d * ex, axis=-1)) - half[..., 0]
    ly = np.abs(np.sum(d * ey, axis=-1)) - half[..., 1]
    return np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))


def box_clearance(arm: PlanarArm, box: Any, Q: np.ndarray) -> np.ndarray:
    """Signed clearance of each link from a box, m: shape ``(..., dof)``.

    Apart: the distance between two disjoint convex polygons is attained at a vertex of one of them, so it is the
    minimum of the link corners' distances to the box and the box corners' distances to the link. Overlapping:
    minus the penetration depth, the smallest SAT overlap (exact for convex polygons in 2-D: the edge normals of
    both are the edge normals of their Minkowski difference).
    """
    overlaps = _sat_overlaps(arm, box, Q)
    depth = overlaps.min(axis=-1)
    c, u, half = link_frames(arm, Q)
    v = _perp(u)
    bc, be, bh = _box_axes(box)
    corners = link_corners(arm, Q)  # (..., dof, 4, 2)
    d_link = _point_rect_distance(corners, bc, be[0], be[1], bh).min(axis=-1)
    box_corners = bc + (_SIGNS * bh) @ be  # (4, 2)
    d_box = _point_rect_distance(
        box_corners, c[..., None, :], u[..., None, :], v[..., None, :], half[:, None, :]
    ).min(axis=-1)
    return np.where(depth >= 0.0, -depth, np.minimum(d_link, d_box))


def _point_rect_signed(p: np.ndarray, centre: np.ndarray, ex: np.ndarray, ey: np.ndarray, half: np.ndarray):
    """Signed distance from points p to a rectangle (centre, unit axes ex, ey, half extents): the distance outside,
    minus the distance to the boundary inside; broadcasts."""
    d = p - centre
    lx = np.abs(np.sum(d * ex, axis=-1)) - half[..., 0]
    ly = np.abs(np.sum(d * ey, axis=-1)) - half[..., 1]
    outside = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
    return np.where((lx > 0.0) | (ly > 0.0), outside, np.maximum(lx, ly))


def disk_clearance(arm: PlanarArm, center: Sequence[float], radius: float, Q: np.ndarray) -> np.ndarray:
    """Signed clearance of each link from a disk, m: shape ``(..., dof)``.

    The signed distance of the disk's centre from the link rectangle minus the radius: exact on both sides (apart:
    the distance; overlapping: minus the penetration depth, the shortest translation moving the centre to r beyond
    the rectangle's boundary, for the centre outside or inside the rectangle).
    """
    c, u, half = link_frames(arm, Q)
    return _point_rect_signed(np.asarray(center, dtype=float), c, u, _perp(u), half) - radius


def _edges(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (m, 2) of a counter-clockwise convex polygon's edges P[i] -> P[i+1], and the support
    h_i = n_i . P[i] of each (the polygon lies where n_i . x <= h_i for every i)."""
    e = np.roll(P, -1, axis=0) - P
    n = np.stack([e[:, 1], -e[:, 0]], axis=-1) / np.hypot(e[:, 0], e[:, 1])[:, None]
    return n, np.sum(n * P, axis=-1)


def convex_overlaps(arm: PlanarArm, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The one-sided overlaps of each link rectangle and the convex polygon P (m, 2; counter-clockwise), m: shape
    ``(..., dof, m + 4)``. They are the supports h(N) of the Minkowski difference P - R on its edge normals N (the
    polygon's outward normals n_i: h_i - min_R n_i . x; the link's +-u, +-v: max_P - min_R along them), so the two
    are disjoint iff one is negative (0 outside P - R), and when none is, the smallest is the penetration depth."""
    P = np.asarray(P, dtype=float)
    c, u, half = link_frames(arm, Q)
    v = _perp(u)
    n, h = _edges(P)
    r_link = half[:, 0, None] * np.abs(u @ n.T) + half[:, 1, None] * np.abs(v @ n.T)  # (..., dof, m)
    edge = h - (c @ n.T - r_link)
    d = P - c[..., None, :]  # (..., dof, m, 2): vertices relative to the link centre
    pu = np.einsum("...mk,...k->...m", d, u)
    pv = np.einsum("...mk,...k->...m", d, v)
    sides = np.stack([pu.max(-1) + half[:, 0], half[:, 0] - pu.min(-1), pv.max(-1) + half[:, 1],
                      half[:, 1] - pv.min(-1)], axis=-1)
    return np.concatenate([edge, sides], axis=-1)


def point_convex_distance(p: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to the convex polygon P (m, 2; counter-clockwise), 0 inside; m."""
    P = np.asarray(P, dtype=float)
    a = P
    e = np.roll(P, -1, axis=0) - P
    rel = p[..., None, :] - a  # (..., m, 2)
    t = np.clip(np.sum(rel * e, axis=-1) / np.sum(e * e, axis=-1), 0.0, 1.0)
    gap = np.hypot(*np.moveaxis(rel - t[..., None] * e, -1, 0)).min(axis=-1)
    inside = np.all(e[:, 0] * rel[..., 1] - e[:, 1] * rel[..., 0] >= 0.0, axis=-1)
    return np.where(inside, 0.0, gap)


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a -> b (all broadcasting (..., 2)), m."""
    e = b - a
    t = np.clip(np.sum((p - a) * e, axis=-1) / np.maximum(np.sum(e * e, axis=-1), 1e-300), 0.0, 1.0)
    return np.hypot(*np.moveaxis(p - a - t[..., None] * e, -1, 0))


def convex_clearance(arm: PlanarArm, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Signed clearance of each link from the convex polygon P (m, 2; counter-clockwise), m: shape ``(..., dof)``.

    Overlapping: minus the penetration depth (:func:`convex_overlaps`). Apart: the distance between two disjoint
    convex polygons is attained at a vertex of one of them: the least of the link corners' distances to P and of
    P's vertices' distances to the link rectangle."""
    P = np.asarray(P, dtype=float)
    depth = convex_overlaps(arm, P, Q).min(axis=-1)
    c, u, half = link_frames(arm, Q)
    v = _perp(u)
    d_link = point_convex_distance(link_corners(arm, Q), P).min(axis=-1)
    d_poly = _point_rect_distance(P, c[..., None, :], u[..., None, :], v[..., None, :], half[:, None, :]).min(axis=-1)
    return np.where(depth >= 0.0, -depth, np.minimum(d_link, d_poly))


def segment_convex_distance(a: np.ndarray, b: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Distance between segments a -> b (..., 2) and the convex polygon P (m, 2; counter-clockwise), 0 where they
    meet, m. Meeting: no separating axis among P's edge normals and the segment's normal (separating-axis theorem,
    the segment being a degenerate polygon). Apart: attained at a vertex of one of them."""
    P = np.asarray(P, dtype=float)
    n, h = _edges(P)
    apart = np.any(np.minimum(a @ n.T, b @ n.T) > h, axis=-1)
    e = b - a
    normal = np.stack([-e[..., 1], e[..., 0]], axis=-1)
    proj = np.einsum("...k,mk->...m", normal, P) - np.sum(normal * a, axis=-1)[..., None]
    apart |= (proj.min(-1) > 0.0) | (proj.max(-1) < 0.0)
    ends = np.minimum(point_convex_distance(a, P), point_convex_distance(b, P))
    corners = _point_segment_distance(P, a[..., None, :], b[..., None, :]).min(axis=-1)
    return np.where(apart, np.minimum(ends, corners), 0.0)


def _obstacle(ob: Any) -> Any:
    """ob if it is an obstacle kind (it has the protocol's planar geometry), else ValueError."""
    if not (callable(getattr(ob, "clearance", None)) and callable(getattr(ob, "overlaps", None))):
        raise ValueError(f"not an obstacle (a kind of fluidbench.world.obstacles): {ob!r}")
    return ob


def clearance(arm: PlanarArm, obstacles: Sequence[Any], Q: np.ndarray) -> np.ndarray:
    """Signed clearance of the arm, m: min over links and obstacles (each kind's ``clearance``), shape ``(...,)``;
    +inf without obstacles."""
    Q = _check_q(arm, Q)
    out = np.full(Q.shape[:-1], np.inf)
    for ob in map(_obstacle, obstacles):
        out = np.minimum(out, ob.clearance(arm, Q).min(axis=-1))
    return out


def collides(arm: PlanarArm, obstacles: Sequence[Any], Q: np.ndarray) -> np.ndarray:
    """Whether any link touches or overlaps any obstacle: bool, shape ``(...,)`` for Q of shape ``(..., dof)``.

    Walls: the min-corner test of :func:`wall_clearance` (<= 0). Boxes: the separating-axis test. Disks: the
    centre within the radius of the rectangle. Polygons: the separating-axis test on each convex piece. Memory is
    O(size(Q) * 16) floats (more for polygons with many vertices): chunk very large grids.
    """
    Q = _check_q(arm, Q)
    out = np.zeros(Q.shape[:-1], dtype=bool)
    for ob in map(_obstacle, obstacles):
        out |= ob.overlaps(arm, Q).any(axis=-1)
    return out
