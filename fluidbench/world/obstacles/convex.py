"""Simple polygons: validation, area, centroid and a convex decomposition (ear clipping, then Hertel-Mehlhorn).

Vertices are (n, 2) arrays in m. A polygon is simple when it has >= 3 vertices, no two equal, not all on one line,
and no two edges meet except consecutive ones at their shared vertex (tested exactly with orientation predicates).
The decomposition triangulates by ear clipping (O(n^3), n is small) and then removes diagonals while the merged
piece stays convex (Hertel & Mehlhorn 1983: at most 4x the minimum number of convex pieces).
"""

from __future__ import annotations

import numpy as np

__all__ = ["simple_polygon_error", "signed_area", "centroid", "convex_pieces"]

_TOL = 1e-12
"""Relative tolerance (times the squared size of the polygon) below which a cross product counts as zero."""


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """(a - o) x (b - o): > 0 when o -> a -> b turns left."""
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _on_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    """p (collinear with a, b) lies within the segment's bounding box."""
    return bool(min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1]))


def _segments_meet(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Whether the closed segments a-b and c-d share a point."""
    d1, d2, d3, d4 = _cross(c, d, a), _cross(c, d, b), _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return ((d1 == 0 and _on_segment(a, c, d)) or (d2 == 0 and _on_segment(b, c, d))
            or (d3 == 0 and _on_segment(c, a, b)) or (d4 == 0 and _on_segment(d, a, b)))


def simple_polygon_error(P: np.ndarray) -> tuple[str, str] | None:
    """Why the vertices P (n, 2) are not a simple polygon, as (where, reason) with where "" or "[i]", else None."""
    n = len(P)
    if n < 3:
        return "", f"a polygon needs 3 or more vertices, got {n}"
    for i in range(n):
        for j in range(i + 1, n):
            if P[i][0] == P[j][0] and P[i][1] == P[j][1]:
                return f"[{j}]", f"repeated vertex: equals vertices[{i}] {P[i].tolist()}"
    far = P[int(np.argmax(np.hypot(*(P - P[0]).T)))]
    scale = float(np.max(np.ptp(P, axis=0))) ** 2
    if all(abs(_cross(P[0], far, p)) <= _TOL * scale for p in P):
        return "", "collinear vertices only (the polygon has no area)"
    for i in range(n):
        a, b, c = P[i], P[(i + 1) % n], P[(i + 2) % n]
        if _cross(a, b, c) == 0.0 and float(np.dot(b - a, c - b)) < 0.0:
            return "", f"edges {i} and {(i + 1) % n} fold back on each other at vertices[{(i + 1) % n}]"
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:  # consecutive through vertex 0
                continue
            if _segments_meet(P[i], P[(i + 1) % n], P[j], P[(j + 1) % n]):
                return "", (f"edges {i} (vertices {i}-{(i + 1) % n}) and {j} (vertices {j}-{(j + 1) % n}) meet: "
                            f"the polygon is not simple (self-intersecting)")
    return None


def signed_area(P: np.ndarray) -> float:
    """Shoelace area, m^2: > 0 for counter-clockwise vertices."""
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def centroid(P: np.ndarray) -> tuple[float, float]:
    """The area centroid of a simple polygon, m (either orientation)."""
    x, y = P[:, 0] - P[0, 0], P[:, 1] - P[0, 1]  # about vertex 0: less cancellation
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    w = x * yn - xn * y
    a = 0.5 * float(np.sum(w))
    return (float(P[0, 0] + np.sum((x + xn) * w) / (6.0 * a)), float(P[0, 1] + np.sum((y + yn) * w) / (6.0 * a)))


def _in_triangle(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """p in the closed counter-clockwise triangle a, b, c."""
    return _cross(a, b, p) >= 0.0 and _cross(b, c, p) >= 0.0 and _cross(c, a, p) >= 0.0


def _triangulate(P: np.ndarray, ring: list[int], tol: float) -> list[list[int]]:
    """Ear clipping of the counter-clockwise simple polygon P[ring]: triangles as index lists."""
    ring = list(ring)
    triangles = []
    while len(ring) > 3:
        m = len(ring)
        for k in range(m):
            i0, i1, i2 = ring[k - 1], ring[k], ring[(k + 1) % m]
            turn = _cross(P[i0], P[i1], P[i2])
            if abs(turn) <= tol:  # collinear with its neighbours: drop it, the region is unchanged
                ring.pop(k)
                break
            if turn < 0.0:  # reflex
                continue
            if any(_in_triangle(P[j], P[i0], P[i1], P[i2]) for j in ring if j not in (i0, i1, i2)):
                continue
            triangles.append([i0, i1, i2])
            ring.pop(k)
            break
        else:  # pragma: no cover - a simple polygon always has an ear (Meisters' two-ears theorem)
            raise ValueError("ear clipping found no ear: the polygon is not simple")
    if abs(_cross(P[ring[0]], P[ring[1]], P[ring[2]])) > tol:
        triangles.append(ring)
    return triangles


def _merged(a: list[int], b: list[int]) -> list[int] | None:
    """The union of two pieces sharing an edge (i -> j in a, j -> i in b), or None if they share none."""
    for k in range(len(a)):
        i, j = a[k], a[(k + 1) % len(a)]
        for m in range(len(b)):
            if b[m] == j and b[(m + 1) % len(b)] == i:
                ra = a[k + 1:] + a[:k + 1]  # j ... i
                rb = b[m + 1:] + b[:m + 1]  # i ... j
                return ra + rb[1:-1]
    return None


def _convex(P: np.ndarray, ring: list[int], tol: float) -> list[int] | None:
    """ring without its straight vertices if it is convex (no right turn), else None."""
    m = len(ring)
    turns = [_cross(P[ring[k - 1]], P[ring[k]], P[ring[(k + 1) % m]]) for k in range(m)]
    if min(turns) < -tol:
        return None
    return [v for v, t in zip(ring, turns) if t > tol]


def convex_pieces(P: np.ndarray) -> tuple[tuple[int, ...], ...]:
    """Convex pieces of the simple polygon P (n, 2), as counter-clockwise index lists into P, whose union is the
    polygon: ear clipping, then Hertel-Mehlhorn (drop a diagonal whenever the two pieces it separates merge into a
    convex one)."""
    ring = list(range(len(P))) if signed_area(P) > 0.0 else list(range(len(P) - 1, -1, -1))
    tol = _TOL * float(np.max(np.ptp(P, axis=0))) ** 2
    pieces = _triangulate(P, ring, tol)
    merged = True
    while merged:
        merged = False
        for a in range(len(pieces)):
            for b in range(a + 1, len(pieces)):
                union = _merged(pieces[a], pieces[b])
                convex = _convex(P, union, tol) if union is not None else None
                if convex is not None:
                    pieces[a] = convex
                    del pieces[b]
                    merged = True
                    break
            if merged:
                break
    return tuple(tuple(p) for p in pieces)
