"""The Scene: the FCL collision world every planner checks validity against (obstacle kinds: fluidbench.world.obstacles).

The Scene owns validity (``is_valid``), motion validity at a fixed joint-space resolution (``motion_valid``,
``path_valid``, ``first_invalid``), FCL clearance (``distance``) and the check counter the harness reports.

FCL model (design §4): link i is an ``fcl.Box(l_i, w, w)`` centred on its segment's midpoint and rotated by its
absolute angle about z; a wall is a thick ``fcl.Box`` on the far side of its line (not ``fcl.Halfspace``:
``fcl.distance(Box, Halfspace)`` segfaults in python-fcl 0.7.0.11); a box is an ``fcl.Box`` with its yaw. Obstacles
have a z-extent far larger than the links', so every FCL answer equals the planar one. ``distance`` of separated
pairs uses FCL triangle meshes of the same shapes (exact; FCL's GJK box-box distance is not, see there). The exact
planar truth the FCL world is tested against lives in :mod:`fluidbench.world.geometry`.

Cost (2-core CPU, 3 links, python-fcl 0.7.0.11): is_valid ~4 us for a valid state, ~14 us for an invalid one
(python-fcl builds Python contact objects for every hit, ~6 us); distance ~60-80 us.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import fcl
import numpy as np

from fluidbench.world.arm import PlanarArm
from fluidbench.world.obstacles import KINDS, Box, Disk, Obstacle, Polygon, Wall
from fluidbench.world.obstacles.base import Plane, box_mesh, finite, quat_z

__all__ = ["Wall", "Box", "Disk", "Polygon", "Obstacle", "Scene"]

# Broad-phase margin, m: a link/obstacle pair is handed to FCL unless their bounding circles are this far apart.
_MARGIN = 1e-6
_box_mesh = box_mesh  # the links' meshes (and the tests' old spelling)


def _resolution(value: float) -> float:
    r = finite("Scene", "resolution_rad", value)
    if r <= 0.0:
        raise ValueError(f"Scene.resolution_rad: must be positive, got {value!r}")
    return r


class Scene:
    """The collision world of one problem: an arm and its obstacles, checked with FCL.

    ``is_valid`` and the motion checks count one check per state in ``checks`` (``distance`` does not).
    ``broadphase`` (default on) skips the FCL call for a link/obstacle pair whose bounding circles are provably
    apart by more than 1e-6 m (link: radius hypot(l, w)/2 about its centre; box: its half diagonal; wall: the
    centre's distance to the line), and in ``distance`` skips pairs whose bound cannot beat the best so far. It
    changes no answer, only the cost; every possibly colliding pair is decided by FCL.

    Not thread-safe (checks move shared FCL objects); picklable (rebuilt from arm, obstacles and settings).
    """

    def __init__(
        self,
        arm: PlanarArm,
        obstacles: Sequence[Obstacle],
        resolution_rad: float = 0.01,
        *,
        broadphase: bool = True,
    ) -> None:
        if not isinstance(arm, PlanarArm):
            raise ValueError(f"Scene.arm: expected a PlanarArm, got {arm!r}")
        obstacles = tuple(obstacles)
        kinds = tuple(KINDS.values())
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, kinds):
                raise ValueError(f"Scene.obstacles[{i}]: expected an obstacle (a Wall or a Box, a Disk, a Polygon), "
                                 f"got {ob!r}")
        self.arm = arm
        self.obstacles: tuple[Obstacle, ...] = obstacles
        self.resolution_rad = _resolution(resolution_rad)
        self.broadphase = bool(broadphase)
        self.checks = 0

        w = arm.width
        self._dof = arm.dof
        self._half = tuple(0.5 * l for l in arm.links)
        self._links = [fcl.CollisionObject(fcl.Box(l, w, w), fcl.Transform()) for l in arm.links]
        self._link_meshes = [fcl.CollisionObject(_box_mesh(l, w, w), fcl.Transform()) for l in arm.links]
        self._tr = [np.zeros(3) for _ in arm.links]  # per-link translation buffers (no allocation per check)
        self._radius = [0.5 * math.hypot(l, w) for l in arm.links]

        # Per obstacle, its FCL parts (kind.fcl_parts, in the obstacle's frame) as (solid, boundary mesh) objects:
        # every link point is within reach = arm.reach + width of the base, and the parts are sized for it
        reach = arm.reach + arm.width
        self._parts: list[list] = []
        self._objects: list[list[tuple[fcl.CollisionObject, fcl.CollisionObject]]] = []
        for ob in obstacles:
            parts = ob.fcl_parts(reach)
            self._parts.append(parts)
            self._objects.append([(fcl.CollisionObject(p.collision, fcl.Transform()),
                                   fcl.CollisionObject(p.boundary, fcl.Transform())) for p in parts])
            self._place(ob, parts, self._objects[-1])
        self._broad_phase()
        self._creq = fcl.CollisionRequest()
        self._cres = fcl.CollisionResult()
        self._dreq = fcl.DistanceRequest()
        self._dreq_signed = fcl.DistanceRequest(enable_signed_distance=True)

    # ----------------------------------------------------------------------------------------------- FCL world
    @staticmethod
    def _place(ob: Obstacle, parts: list, objects: list) -> None:
        """Pose each FCL part of ``ob`` at the obstacle's frame composed with the part's local pose:
        translation = frame origin + R(frame) local offset, rotation = frame yaw + local yaw."""
        x, y, yaw, ux, uy = ob.fcl_frame()
        for part, objs in zip(parts, objects):
            for obj, (lx, ly, lyaw) in zip(objs, (part.local, part.boundary_local)):
                obj.setTransform(fcl.Transform(np.array(quat_z(yaw + lyaw)),
                                               np.array([x + (ux * lx - uy * ly), y + (uy * lx + ux * ly), 0.0])))

    def _broad_phase(self) -> None:
        """Per link, the broad-phase data of every obstacle part at its current pose: half-plane parts (nx, ny, k,
        r + margin, solid, boundary), bounded parts (bx, by, (r + r_part + margin)^2, solid, boundary)."""
        planes: list[list[tuple]] = [[] for _ in self._radius]
        circles: list[list[tuple]] = [[] for _ in self._radius]
        for ob, objects in zip(self.obstacles, self._objects):
            for bound, (obj, face) in zip(ob.broad_phase(), objects):
                if isinstance(bound, Plane):
                    for i, r in enumerate(self._radius):
                        planes[i].append((bound.nx, bound.ny, bound.k, r + _MARGIN, obj, face))
                else:
                    for i, r in enumerate(self._radius):
                        circles[i].append((bound.cx, bound.cy, (r + bound.radius + _MARGIN) ** 2, obj, face))
        self._pairs = [(r, planes[i], circles[i]) for i, r in enumerate(self._radius)]

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Re-pose the obstacles (moving obstacles, docs/dynamic.md) without rebuilding the FCL world.

        ``obstacles`` must match the scene's kinds in order, each with the shape it was built with (a box its size,
        a disk its radius, a polygon its vertices in its own frame: only poses change); a wall must keep the base on
        its free side (offset k > 0). Updates the FCL transforms of each obstacle's parts and the broad-phase data.
        Cost: ~3 us per obstacle (2-core CPU, python-fcl 0.7.0.11). A wall's FCL box is ``depth`` deep and
        ``2 depth`` wide (built for the first pose): for any offset k > 0 it still covers every arm point behind the
        line (those lie within ``reach`` of the base, so at most ``reach`` deep and within ``reach`` of the base's
        foot point along the line; ``depth`` >= 2 reach + 1).
        """
        obstacles = tuple(obstacles)
        if len(obstacles) != len(self.obstacles):
            raise ValueError(f"Scene.set_obstacles: expected {len(self.obstacles)} obstacles, got {len(obstacles)}")
        for i, (old, new) in enumerate(zip(self.obstacles, obstacles)):
            if type(old) is not type(new):
                raise ValueError(f"Scene.set_obstacles: obstacles[{i}] is a {type(old).__name__}, not a "
                                 f"{type(new).__name__}")
            error = new.repose_error(old)
            if error is not None:
                raise ValueError(f"Scene.set_obstacles: obstacles[{i}]: {error}")
            self._place(new, self._parts[i], self._objects[i])
        self.obstacles = obstacles
        self._broad_phase()

    def first_hit(self, q: Sequence[float]) -> int | None:
        """The index of the first obstacle that configuration q (rad) touches, or None when q is free (FCL, no
        broad phase; not counted as a check; a non-finite q raises ValueError)."""
        a = self._as_state(q)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"a configuration must be finite, got {a.tolist()}")
        hits = set()
        x = y = 0.0
        for i in range(self._dof):
            ux, uy = self._half[i] * math.cos(a[i]), self._half[i] * math.sin(a[i])
            link = self._pose(i, x + ux, y + uy, float(a[i]))
            x, y = x + 2.0 * ux, y + 2.0 * uy
            hits |= {index for index, objects in enumerate(self._objects)
                     if any(fcl.collide(link, obj, self._creq, fcl.CollisionResult()) for obj, _ in objects)}
        return min(hits) if hits else None

    def _pose(self, i: int, cx: float, cy: float, angle: float) -> fcl.CollisionObject:
        """Place link i's FCL box at centre (cx, cy), m, rotated by ``angle`` (rad); returns it."""
        obj = self._links[i]
        obj.setQuatRotation((math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle)))
        t = self._tr[i]
        t[0] = cx
        t[1] = cy
        obj.setTranslation(t)
        return obj

    def _free(self, q: Sequence[float]) -> bool:
        """FCL verdict for one state (no counting): True iff no link touches any obstacle; non-finite -> False.

        Forward kinematics and the broad phase run in plain Python floats (q may be a list, a numpy array or an
        OMPL state); only pairs the broad phase cannot rule out reach fcl.collide, and a link is posed at most once.
        """
        x = y = 0.0
        broad = self.broadphase
        collide = fcl.collide
        for i, (_, walls, boxes) in enumerate(self._pairs):
            th = q[i]
            if not -1e300 < th < 1e300:  # NaN or infinite angle: not a valid state
                return False
            h = self._half[i]
            ux = h * math.cos(th)
            uy = h * math.sin(th)
            cx = x + ux  # link centre c_i = a_i + (l_i/2) u_i
            cy = y + uy
            x = cx + ux  # next joint b_i = a_i + l_i u_i
            y = cy + uy
            link = None
            for nx, ny, k, thr, obj, _ in walls:
                if broad and nx * cx + ny * cy + k > thr:  # s(c_i) > bounding radius: the link is clear
                    continue
                if link is None:
                    link = self._pose(i, cx, cy, th)
                if collide(link, obj, self._creq, self._cres):
                    self._cres = fcl.CollisionResult()  # it accumulates contacts: start afresh
                    return False
            for bx, by, thr2, obj, _ in boxes:
                if broad and (cx - bx) ** 2 + (cy - by) ** 2 > thr2:  # bounding circles apart
                    continue
                if link is None:
                    link = self._pose(i, cx, cy, th)
                if collide(link, obj, self._creq, self._cres):
                    self._cres = fcl.CollisionResult()
                    return False
        return True

    # ------------------------------------------------------------------------------------------------ public
    def is_valid(self, q: Sequence[float]) -> bool:
        """Whether configuration q (absolute link angles, rad; any indexable of ``dof`` numbers) is collision-free.

        Counts one check. A non-finite angle is invalid. q is not copied or shape-checked (hot path).
        """
        self.checks += 1
        return self._free(q)

    def reset_checks(self) -> None:
        """Set the check counter to 0."""
        self.checks = 0

    def distance(self, q: Sequence[float]) -> float:
        """Minimum FCL signed distance between any link and any obstacle, m (+inf without obstacles).

        Positive: the clearance; <= 0: in collision (minus the penetration depth). Not counted as a check;
        NaN for a non-finite q. Per pair: fcl.collide on the boxes; if they collide, FCL's signed box-box
        distance (penetration depth, good to ~1e-6 m); else the FCL distance between triangle meshes of the link
        and of the obstacle's boundary, exact to ~1e-15 m. (FCL's box-box distance runs GJK, which stops up to
        ~1e-3 m too far when faces are nearly parallel, e.g. a link end facing a wall.) With the broad phase,
        pairs are visited by a lower bound (bounding circles) and the search stops once no remaining pair can beat
        the best; that changes no result.
        """
        a = self._as_state(q)
        if not np.all(np.isfinite(a)):
            return math.nan
        q = a.tolist()
        x = y = 0.0
        pairs = []  # (lower bound of the pair's signed distance, link, centre, FCL box, FCL boundary mesh)
        for i, (r, walls, boxes) in enumerate(self._pairs):
            h = self._half[i]
            ux = h * math.cos(q[i])
            uy = h * math.sin(q[i])
            cx = x + ux
            cy = y + uy
            x = cx + ux
            y = cy + uy
            # signed distance >= s(c) - r for a wall, >= |c - b| - r - r_b for a box: shifting the link that far
            # separates the bounding circles (thr, thr2 include the tiny margin, which only lowers the bounds)
            pairs += [(nx * cx + ny * cy + k - thr, i, cx, cy, obj, face) for nx, ny, k, thr, obj, face in walls]
            pairs += [
                (math.sqrt((cx - bx) ** 2 + (cy - by) ** 2) - math.sqrt(thr2), i, cx, cy, obj, face)
                for bx, by, thr2, obj, face in boxes
            ]
        if self.broadphase:
            pairs.sort(key=lambda p: p[0])
        best = math.inf
        posed = [False] * self._dof
        for lb, i, cx, cy, obj, face in pairs:
            if self.broadphase and lb >= best:
                break
            if not posed[i]:
                self._pose(i, cx, cy, q[i])
                mesh = self._link_meshes[i]
                mesh.setQuatRotation(quat_z(q[i]))
                mesh.setTranslation(self._tr[i])
                posed[i] = True
            link = self._links[i]
            if fcl.collide(link, obj, self._creq, fcl.CollisionResult()):
                d = min(0.0, fcl.distance(link, obj, self._dreq_signed, fcl.DistanceResult()))
            else:
                d = max(0.0, fcl.distance(self._link_meshes[i], face, self._dreq, fcl.DistanceResult()))
            best = min(best, d)
        return float(best)

    def motion_valid(self, q0: Sequence[float], q1: Sequence[float], resolution_rad: float | None = None) -> bool:
        """Whether the straight joint-space segment q0 -> q1 is collision-free at the given resolution (rad).

        States ``q0 + (j/n)(q1 - q0)``, j = 0..n, with ``n = ceil(max_i |q1_i - q0_i| / resolution)``: max-norm
        spacing <= resolution, both ends included (n + 1 states; 1 when q0 == q1). Checked in order from q0,
        stopping at the first invalid state; each state counts one check. Angles are interpolated as plain reals
        (no wrap-around: pass the wrapped goal for continuous joints).
        """
        a = self._as_state(q0)
        b = self._as_state(q1)
        for state in self._segment(a, b, self._res(resolution_rad), include_start=True):
            self.checks += 1
            if not self._free(state):
                return False
        return True

    def first_invalid(self, path: np.ndarray, resolution_rad: float | None = None) -> int | None:
        """Index i of the first invalid segment ``path[i] -> path[i+1]`` (0 also for an invalid start), else None.

        Checks the states of :meth:`motion_valid` along every segment, each waypoint once, in order; counts checks.
        A one-waypoint path is checked as a single state (0 if invalid).
        """
        p = self._as_path(path)
        res = self._res(resolution_rad)
        self.checks += 1
        if not self._free(p[0]):
            return 0
        for i in range(len(p) - 1):
            for state in self._segment(p[i], p[i + 1], res, include_start=False):
                self.checks += 1
                if not self._free(state):
                    return i
        return None

    def path_valid(self, path: np.ndarray, resolution_rad: float | None = None) -> bool:
        """Whether every segment of an (n, dof) path is collision-free (see :meth:`first_invalid`)."""
        return self.first_invalid(path, resolution_rad) is None

    def __reduce__(self):  # FCL objects do not pickle: rebuild from the definition (keeps the counter)
        return (_restore, (self.arm, self.obstacles, self.resolution_rad, self.broadphase, self.checks))

    def __repr__(self) -> str:
        return f"Scene(arm={self.arm!r}, obstacles={self.obstacles!r}, resolution_rad={self.resolution_rad!r})"

    # ----------------------------------------------------------------------------------------------- helpers
    def _res(self, resolution_rad: float | None) -> float:
        return self.resolution_rad if resolution_rad is None else _resolution(resolution_rad)

    def _as_state(self, q: Sequence[float]) -> np.ndarray:
        a = np.asarray(q, dtype=float)
        if a.shape != (self._dof,):
            raise ValueError(f"a configuration must have shape ({self._dof},), got {a.shape}")
        return a

    def _as_path(self, path: np.ndarray) -> np.ndarray:
        p = np.asarray(path, dtype=float)
        if p.ndim != 2 or p.shape[1] != self._dof or len(p) == 0:
            raise ValueError(f"a path must have shape (n >= 1, {self._dof}), got {p.shape}")
        return p

    @staticmethod
    def _segment(a: np.ndarray, b: np.ndarray, res: float, include_start: bool) -> list[list[float]]:
        """States along a -> b at max-norm spacing <= res, b included exactly (a only if include_start)."""
        dq = b - a
        span = float(np.max(np.abs(dq)))
        if not math.isfinite(span):  # a non-finite end: its own check fails
            return [a.tolist(), b.tolist()] if include_start else [b.tolist()]
        n = math.ceil(span / res)
        if n == 0:
            return [a.tolist()] if include_start else []
        t = np.arange(0 if include_start else 1, n + 1) / n
        states = a + t[:, None] * dq
        states[-1] = b
        return states.tolist()


def _restore(arm: PlanarArm, obstacles: tuple, resolution_rad: float, broadphase: bool, checks: int) -> Scene:
    scene = Scene(arm, obstacles, resolution_rad, broadphase=broadphase)
    scene.checks = checks
    return scene
