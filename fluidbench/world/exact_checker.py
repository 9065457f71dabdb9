"""The compiled exact validity checker for OMPL planners: state checks and OMPL-ordered segment checks (numba).

Owns the packed obstacle description (:func:`pack_world`), two numba kernels over it and :class:`ExactChecker`,
the Python face that counts every state it checks in ``problem.scene.checks`` (the one counter the harness reads).

- :func:`state_free` (q rad, world m) -> bool: True iff no link rectangle touches or overlaps any obstacle, the
  verdict of :func:`fluidbench.world.geometry.collides` (closed sets: touching collides). Walls: the min-corner
  clearance of :func:`fluidbench.world.geometry.wall_clearance` <= 0 collides. Boxes: a bounding-circle pre-test (as in
  ``Scene._free``), then the separating-axis test of :func:`fluidbench.world.geometry.box_overlap` (all 4 overlaps >= 0
  collides). Disks: the disc's centre within its radius of the link rectangle. Polygons: per convex piece a
  bounding-circle pre-test, then the separating-axis test in supporting-line form (:func:`_hits_piece`). A
  non-finite angle is invalid. No allocation; it stops at the first hit.
- :func:`states_free`: :func:`state_free` over the rows of an array (the harness's re-check screen, on a world
  grown by the screen's band: :func:`pack_world` ``grow_m``).
- :func:`segment_checks`: OMPL's 2-argument ``DiscreteMotionValidator::checkMotion`` (OMPL 2.0.1
  src/ompl/base/src/DiscreteMotionValidator.cpp) for a ``RealVectorStateSpace``, bit for bit: s2 first, then
  n = factor * ceil(|s2 - s1|_2 / L) (``StateSpace::validSegmentCount``; OMPL's summation order), then the
  interior states j = 1..n-1 in OMPL's bisection order (a FIFO queue of index intervals, each checked at its
  midpoint), each at ``s1 + (s2 - s1) * (j / n)`` (``RealVectorStateSpace::interpolate``). It returns the number
  of states checked, negated when the motion is invalid, so counts equal a per-state callback's under OMPL.
- :func:`path_checks`: :func:`segment_checks` over the consecutive waypoints of a path in one compiled call (the
  fluid planner's check of its own streamline).

World layout (float64, m): ``[dof, n_walls, n_boxes, width, n_disks, n_pieces, l_0 .. l_{dof-1}]``, then the
sections of :data:`SECTIONS`, each obstacle contributing the rows of its kind's ``kernel_rows``: per wall
``(n_x, n_y, k)`` (unit normal into the free side, k = -n . point: obstacle where n . x + k <= 0), per box
``(c_x, c_y, e1_x, e1_y, h_1, h_2, r)`` (centre, first axis (cos yaw, sin yaw), half extents, half diagonal), per
disk ``(c_x, c_y, radius)``, per convex piece of a polygon ``(m, b_x, b_y, b_r, g, m vertices, m (n_x, n_y, h))``
(:meth:`~fluidbench.world.obstacles.polygon.Polygon.kernel_rows`). One array keeps numba's dispatch to one array
argument.

Measured (2-core CPU, paper_walls: 3 links, 2 walls, numba 0.61, OMPL 2.0.1; ``python -m fluidbench.studies.exact_speed``):
one state 54 ns inside the compiled segment loop, 280 ns through the Python entry point; OMPL's validity callback
520 ns (FCL Scene: 3.2 us). A motion (77 states on average): 5.6 us with :class:`~fluidbench.planning.ompl.space.ExactMotionValidator`, 36 us with
OMPL's DiscreteMotionValidator calling the exact callback. og.RRTConnect on the paper query, median of 30 seeds:
2.80 ms (fcl) vs 0.18 ms (exact) at 0.01 rad, 1608 checks either way; 0.41 vs 0.09 ms at OMPL's default 0.109 rad,
174 checks. Verdicts equal FCL's except within ~2e-15 m of the boundary (tests/world/test_exact_checker.py).
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numba
import numpy as np

from fluidbench.world.arm import PlanarArm
from fluidbench.world.obstacles import KINDS, Obstacle

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem

__all__ = ["pack_world", "state_free", "states_free", "segment_checks", "path_checks", "ExactChecker"]

HEADER = 6
"""Leading fields of a packed world: dof, n_walls, n_boxes, width (m), n_disks, n_pieces."""
WALL_FIELDS = 3
BOX_FIELDS = 7
DISK_FIELDS = 3
SECTIONS = ("walls", "boxes", "disks", "pieces")
"""The kernel's sections, in the packed order (each kind's KERNEL names one)."""
BROAD_MARGIN_M = 1e-6
"""A link/box pair goes to the separating-axis test unless their bounding circles are this far apart, m."""


def pack_world(arm: PlanarArm, obstacles: Sequence[Obstacle], grow_m: float = 0.0) -> np.ndarray:
    """The packed float64 description of an arm and its obstacles (layout in the module doc), m.

    grow_m >= 0: every obstacle grown by this much (a wall's line moved grow_m towards the free side, a box's half
    extents enlarged by grow_m, a disk's radius, a convex piece's separating-axis intervals widened by grow_m), so
    that the grown obstacle covers every point within grow_m of the obstacle: a state free in the grown world has
    clearance > grow_m (corners of a grown box or piece reach a little further: it is a superset, never a subset,
    of the grow_m neighbourhood). Each obstacle gives its rows (its kind's ``kernel_rows``), grouped by section."""
    if not grow_m >= 0.0:
        raise ValueError(f"grow_m must be >= 0 (m), got {grow_m!r}")
    kinds = tuple(KINDS.values())
    sections: dict[str, list[list[float]]] = {name: [] for name in SECTIONS}
    for ob in obstacles:
        if not isinstance(ob, kinds):
            raise ValueError(f"obstacles must be of the kinds {', '.join(KINDS)}, got {ob!r}")
        sections[ob.KERNEL] += ob.kernel_rows(grow_m)
    out = [float(arm.dof), float(len(sections["walls"])), float(len(sections["boxes"])), arm.width,
           float(len(sections["disks"])), float(len(sections["pieces"])), *arm.links]
    for name in SECTIONS:
        for row in sections[name]:
            out += row
    return np.asarray(out, dtype=np.float64)


@numba.njit(cache=True, nogil=True)
def state_free(q, world):  # pragma: no cover - compiled
    """Whether configuration q (absolute link angles, rad; a tuple or an array) is collision-free in ``world``."""
    dof = int(world[0])
    n_walls = int(world[1])
    n_boxes = int(world[2])
    hw = 0.5 * world[3]
    n_disks = int(world[4])
    n_pieces = int(world[5])
    walls = HEADER + dof
    boxes = walls + WALL_FIELDS * n_walls
    disks = boxes + BOX_FIELDS * n_boxes
    pieces = disks + DISK_FIELDS * n_disks
    x = 0.0
    y = 0.0
    for i in range(dof):
        th = q[i]
        if not math.isfinite(th):
            return False
        hl = 0.5 * world[HEADER + i]
        c = math.cos(th)  # u = (c, s), v = (-s, c)
        s = math.sin(th)
        cx = x + hl * c  # link centre a_i + (l_i/2) u_i
        cy = y + hl * s
        x = cx + hl * c  # next joint
        y = cy + hl * s
        for w in range(walls, boxes, WALL_FIELDS):
            nx = world[w]
            ny = world[w + 1]
            # min-corner clearance: s(c) - (l/2)|n.u| - (w/2)|n.v| (a linear function is least at a corner)
            if nx * cx + ny * cy + world[w + 2] - hl * abs(nx * c + ny * s) - hw * abs(ny * c - nx * s) <= 0.0:
                return False
        if n_boxes:
            r = math.sqrt(hl * hl + hw * hw)  # the link's bounding circle about its centre
            for b in range(boxes, disks, BOX_FIELDS):
                dx = cx - world[b]
                dy = cy - world[b + 1]
                lim = r + world[b + 6] + BROAD_MARGIN_M
                if dx * dx + dy * dy > lim * lim:  # bounding circles apart
                    continue
                # SAT on the edge normals u, v (link) and e1, e2 (box): overlap(a) = r_link(a) + r_box(a) - |d.a|;
                # disjoint iff some overlap < 0. With e1 = (ex, ey), e2 = (-ey, ex): p = u.e1 = v.e2, m = v.e1 = -u.e2.
                ex = world[b + 2]
                ey = world[b + 3]
                h1 = world[b + 4]
                h2 = world[b + 5]
                p = abs(c * ex + s * ey)
                m = abs(c * ey - s * ex)
                if hl + h1 * p + h2 * m - abs(dx * c + dy * s) < 0.0:  # axis u
                    continue
                if hw + h1 * m + h2 * p - abs(dy * c - dx * s) < 0.0:  # axis v
                    continue
                if hl * p + hw * m + h1 - abs(dx * ex + dy * ey) < 0.0:  # axis e1
                    continue
                if hl * m + hw * p + h2 - abs(dy * ex - dx * ey) < 0.0:  # axis e2
                    continue
                return False
        if n_disks:
            for d in range(disks, pieces, DISK_FIELDS):
                # the disc's centre in the link frame: outside distance (0 inside) <= radius collides
                dx = world[d] - cx
                dy = world[d + 1] - cy
                lx = max(abs(dx * c + dy * s) - hl, 0.0)
                ly = max(abs(dy * c - dx * s) - hw, 0.0)
                if lx * lx + ly * ly <= world[d + 2] * world[d + 2]:
                    return False
    if n_pieces:  # a second pass (kept out of the loop above: a call there slowed wall scenes by ~15 %)
        return _pieces_free(q, world, pieces, n_pieces)
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _pieces_free(q, world, pieces, n_pieces):  # pragma: no cover - compiled
    """Whether no link rectangle at q (finite, rad) touches a convex piece of ``world`` (:func:`_hits_piece`)."""
    dof = int(world[0])
    hw = 0.5 * world[3]
    x = 0.0
    y = 0.0
    for i in range(dof):
        hl = 0.5 * world[HEADER + i]
        c = math.cos(q[i])
        s = math.sin(q[i])
        cx = x + hl * c
        cy = y + hl * s
        x = cx + hl * c
        y = cy + hl * s
        if _hits_piece(world, pieces, n_pieces, cx, cy, c, s, hl, hw):
            return False
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def _hits_piece(world, at, count, cx, cy, c, s, hl, hw):  # pragma: no cover - compiled
    """Whether the link rectangle (centre cx, cy m; direction (c, s); half extents hl, hw m) touches any of the
    ``count`` convex pieces packed from world[at] (rows of Polygon.kernel_rows): a bounding-circle pre-test, then the
    separating-axis test in supporting-line form (disjoint iff the piece lies beyond one of the link's 4 edge lines,
    or the link beyond one of the piece's edge lines: the edges of their Minkowski difference), each interval widened
    by the piece's growth."""
    r = math.sqrt(hl * hl + hw * hw)
    p = at
    for _ in range(count):
        m = int(world[p])
        g = world[p + 4]
        verts = p + 5
        edges = verts + 2 * m
        nxt = edges + 3 * m
        dx = world[p + 1] - cx
        dy = world[p + 2] - cy
        lim = r + world[p + 3] + BROAD_MARGIN_M
        p = nxt
        if dx * dx + dy * dy > lim * lim:  # bounding circles apart
            continue
        umin = vmin = math.inf
        umax = vmax = -math.inf
        for k in range(m):  # the piece's extent along the link's axes u = (c, s), v = (-s, c)
            px = world[verts + 2 * k] - cx
            py = world[verts + 2 * k + 1] - cy
            pu = px * c + py * s
            pv = py * c - px * s
            umin = min(umin, pu)
            umax = max(umax, pu)
            vmin = min(vmin, pv)
            vmax = max(vmax, pv)
        if umin > hl + g or umax < -hl - g or vmin > hw + g or vmax < -hw - g:
            continue
        apart = False
        for k in range(m):  # the link beyond the piece's edge k: n . c - r_link(n) > h
            nx = world[edges + 3 * k]
            ny = world[edges + 3 * k + 1]
            if nx * cx + ny * cy - hl * abs(nx * c + ny * s) - hw * abs(ny * c - nx * s) > world[edges + 3 * k + 2]:
                apart = True
                break
        if not apart:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def states_free(Q, world, out):  # pragma: no cover - compiled
    """out[i] = state_free(Q[i], world) for the rows of Q (n, dof), rad: a batch in one compiled call."""
    for i in range(Q.shape[0]):
        out[i] = state_free(Q[i], world)


@numba.njit(cache=True, nogil=True)
def segment_checks(q1, q2, longest, factor, world):  # pragma: no cover - compiled
    """OMPL's 2-argument discrete motion check of q1 -> q2 (rad; q1 assumed valid, not checked), see the module doc.

    longest: the space's longest valid segment L, rad; factor: its valid-segment count factor (OMPL default 1).
    Returns k > 0 (valid) or -k (invalid), k = states checked (>= 1: q2 is always checked, first).
    """
    if not state_free(q2, world):
        return -1
    dof = len(q1)
    dist = 0.0
    for i in range(dof):  # RealVectorStateSpace::distance, same summation order
        diff = q1[i] - q2[i]
        dist += diff * diff
    dist = math.sqrt(dist)
    if not math.isfinite(dist):  # a non-finite q1 (OMPL's count would be undefined): invalid
        return -1
    nd = factor * int(math.ceil(dist / longest))
    if nd < 2:
        return 1
    # FIFO of index intervals [lo, hi]: every interval yields one checked midpoint, so <= nd - 1 are ever queued
    lo = np.empty(nd, np.int64)
    hi = np.empty(nd, np.int64)
    lo[0] = 1
    hi[0] = nd - 1
    head = 0
    tail = 1
    state = np.empty(dof)
    checks = 1
    while head < tail:
        a = lo[head]
        b = hi[head]
        mid = (a + b) // 2
        t = mid / nd
        for i in range(dof):
            state[i] = q1[i] + (q2[i] - q1[i]) * t
        checks += 1
        if not state_free(state, world):
            return -checks
        head += 1
        if a < mid:
            lo[tail] = a
            hi[tail] = mid - 1
            tail += 1
        if b > mid:
            lo[tail] = mid + 1
            hi[tail] = b
            tail += 1
    return checks


@numba.njit(cache=True, nogil=True)
def path_checks(path, longest, world):  # pragma: no cover - compiled
    """:func:`segment_checks` (factor 1) on path[i] -> path[i + 1] for i = 0, 1, ... (rows of path (n, dof), rad;
    path[0] assumed valid, not checked), stopping at the first invalid motion.

    Returns (i, checks): i = the index of the first invalid segment (-1: every motion is valid), checks = states
    checked in all.
    """
    checks = 0
    for i in range(path.shape[0] - 1):
        k = segment_checks(path[i], path[i + 1], longest, 1, world)
        if k < 0:
            return i, checks - k
        checks += k
    return -1, checks


@functools.cache
def state_kernel(dof: int) -> Callable[[tuple, np.ndarray], bool]:
    """The compiled :func:`state_free` for a ``dof``-tuple of floats, called without numba's type dispatch.

    (``Dispatcher.compile`` returns the specialisation's entry point; calling it skips the ~110 ns per call that
    resolving argument types costs, a third of an OMPL validity callback. Cached per dof: ``compile`` parses its
    signature string on every call, ~0.2 ms, which every checker's construction, i.e. every setup, paid.)
    """
    return state_free.compile(f"(UniTuple(float64, {dof}), float64[::1])")


@functools.cache
def segment_kernel(dof: int) -> Callable[[tuple, tuple, float, int, np.ndarray], int]:
    """The compiled :func:`segment_checks` for ``dof``-tuples of floats (no type dispatch, see :func:`state_kernel`)."""
    return segment_checks.compile(f"(UniTuple(float64, {dof}), UniTuple(float64, {dof}), float64, int64, float64[::1])")


class ExactChecker:
    """Exact validity of a problem's states and OMPL-ordered segments, counted in ``problem.scene.checks``.

    ``is_valid(q)``: one check; q is any indexable of dof angles (rad): a list, a numpy array, an OMPL
    RealVector state. ``motion_valid(q0, q1, resolution)``: OMPL's 2-argument DiscreteMotionValidator on R^n with
    longest valid segment ``resolution`` (rad, Euclidean; q0 not checked), counting each state it checks. This is
    not ``Scene.motion_valid`` (max-norm spacing, q0 checked, in order from q0).

    Attributes for callers that count themselves (the OMPL callbacks): ``world`` (packed), ``state`` (q -> tuple
    of its dof entries), ``free`` (:func:`state_kernel`) and ``segment`` (:func:`segment_kernel`).
    """

    def __init__(self, problem: Problem) -> None:
        self.scene = problem.scene
        self.dof = problem.arm.dof
        self.world = pack_world(problem.arm, problem.obstacles)
        self.state = operator.itemgetter(*range(self.dof))  # q -> the tuple (q[0], ..., q[dof-1])
        self.free = state_kernel(self.dof)
        self.segment = segment_kernel(self.dof)

    def is_valid(self, q: Sequence[float]) -> bool:
        """Whether q (rad) is collision-free; counts one check."""
        self.scene.checks += 1
        return self.free(self._floats(q), self.world)

    def motion_valid(self, q0: Sequence[float], q1: Sequence[float], resolution: float, factor: int = 1) -> bool:
        """Whether q0 -> q1 passes OMPL's discrete motion check at longest valid segment ``resolution`` (rad)."""
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be finite and positive (rad), got {resolution!r}")
        k = self.segment(self._floats(q0), self._floats(q1), float(resolution), int(factor), self.world)
        self.scene.checks += abs(k)
        return k > 0

    def first_invalid_segment(self, path: np.ndarray, resolution: float) -> int:
        """Index i of the first segment path[i] -> path[i + 1] (rows rad; path[0] not checked) that fails
        :meth:`motion_valid` at ``resolution`` (rad), or -1 when every one passes; counts every state checked."""
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be finite and positive (rad), got {resolution!r}")
        path = np.ascontiguousarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != self.dof:
            raise ValueError(f"a path must have shape (n, {self.dof}), got {path.shape}")
        index, checks = path_checks(path, float(resolution), self.world)
        self.scene.checks += checks
        return int(index)

    def _floats(self, q: Sequence[float]) -> tuple[float, ...]:
        if isinstance(q, (list, tuple, np.ndarray)) and np.shape(q) != (self.dof,):
            raise ValueError(f"a configuration must have shape ({self.dof},), got {np.shape(q)}")
        return tuple(map(float, self.state(q)))
