"""Obstacles (Wall, Box) and the Scene: the FCL collision world every planner checks validity against.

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
from dataclasses import dataclass
from typing import Union

import fcl
import numpy as np

from fluidbench.world.arm import PlanarArm

__all__ = ["Wall", "Box", "Obstacle", "Scene"]


def _finite(owner: str, field: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{field}: expected a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{owner}.{field}: must be finite, got {value!r}")
    return x


def _pair(owner: str, field: str, value: object) -> tuple[float, float]:
    try:
        items = list(value)  # type: ignore[call-overload]
    except TypeError:
        raise ValueError(f"{owner}.{field}: expected 2 numbers, got {value!r}") from None
    if len(items) != 2:
        raise ValueError(f"{owner}.{field}: expected 2 numbers, got {len(items)}")
    return (_finite(owner, field, items[0]), _finite(owner, field, items[1]))


@dataclass(frozen=True)
class Wall:
    """The closed half-plane behind a line: obstacle where ``n_hat . x + k <= 0``.

    point: a point on the line, m. normal: points into the free side (any non-zero length).
    """

    point: tuple[float, float]
    normal: tuple[float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _pair("Wall", "point", self.point))
        object.__setattr__(self, "normal", _pair("Wall", "normal", self.normal))
        if math.hypot(*self.normal) == 0.0:
            raise ValueError("Wall.normal: must be non-zero")

    @property
    def unit_normal(self) -> np.ndarray:
        """n_hat = normal / |normal| (points into the free side)."""
        return np.asarray(self.normal) / math.hypot(*self.normal)

    @property
    def offset(self) -> float:
        """k = -n_hat . point, m: the base's signed distance from the line (> 0 when the base is on the free side)."""
        n = self.unit_normal
        return float(-(n[0] * self.point[0] + n[1] * self.point[1]))

    @property
    def beta(self) -> float:
        """Direction from the base towards the wall, beta = atan2(-n_y, -n_x), rad."""
        return math.atan2(-self.normal[1], -self.normal[0])


@dataclass(frozen=True)
class Box:
    """A closed rectangle: centre (m), full side lengths ``size`` (m) along its own axes, rotated by ``yaw`` (rad)."""

    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _pair("Box", "center", self.center))
        object.__setattr__(self, "size", _pair("Box", "size", self.size))
        object.__setattr__(self, "yaw", _finite("Box", "yaw", self.yaw))
        if not (self.size[0] > 0.0 and self.size[1] > 0.0):
            raise ValueError(f"Box.size: side lengths must be positive, got {self.size}")


Obstacle = Union[Wall, Box]

# Broad-phase margin, m: a link/obstacle pair is handed to FCL unless their bounding circles are this far apart.
_MARGIN = 1e-6


def _quat_z(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +z."""
    return (math.cos(0.5 * angle), 0.0, 0.0, math.sin(0.5 * angle))


# Triangles of the 4 side faces (normals in the xy-plane) of a box whose 8 vertices are ordered by (x, y, z) signs:
# index = 4 * (x > 0) + 2 * (y > 0) + (z > 0).
_SIDE_TRIANGLES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6]]
)
_CAP_TRIANGLES = np.array([[0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])


def _box_mesh(sx: float, sy: float, sz: float, caps: bool = True) -> fcl.BVHModel:
    """A triangle mesh of an axis-aligned box centred at the origin (side lengths, m); side faces only if not caps."""
    v = np.array([[x, y, z] for x in (-sx / 2, sx / 2) for y in (-sy / 2, sy / 2) for z in (-sz / 2, sz / 2)])
    tris = np.vstack([_SIDE_TRIANGLES, _CAP_TRIANGLES]) if caps else _SIDE_TRIANGLES
    mesh = fcl.BVHModel()
    mesh.beginModel(len(tris), len(v))
    mesh.addSubModel(v, tris)
    mesh.endModel()
    return mesh


def _quad_mesh(length: float, height: float) -> fcl.BVHModel:
    """A rectangle in the local yz-plane (x = 0), centred at the origin: the boundary face of a wall."""
    y, z = 0.5 * length, 0.5 * height
    v = np.array([[0.0, -y, -z], [0.0, y, -z], [0.0, y, z], [0.0, -y, z]])
    mesh = fcl.BVHModel()
    mesh.beginModel(2, 4)
    mesh.addSubModel(v, np.array([[0, 1, 2], [0, 2, 3]]))
    mesh.endModel()
    return mesh


def _resolution(value: float) -> float:
    r = _finite("Scene", "resolution_rad", value)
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
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, (Wall, Box)):
                raise ValueError(f"Scene.obstacles[{i}]: expected a Wall or a Box, got {ob!r}")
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
        radius = [0.5 * math.hypot(l, w) for l in arm.links]

        # Obstacles' FCL objects and, per link, the broad-phase data with them:
        # walls (nx, ny, k, r + margin, box, face), boxes (bx, by, (r + r_box + margin)^2, box, face).
        self._radius = radius
        self._fcl_obstacles: list[fcl.CollisionObject] = []
        self._fcl_faces: list[fcl.CollisionObject] = []
        self._wall_depth: list[float] = []  # a wall box's depth (m): it covers the arm for any offset in (0, depth - reach]
        for ob in obstacles:
            obj, face = self._fcl_obstacle(ob)
            self._fcl_obstacles.append(obj)
            self._fcl_faces.append(face)
            self._wall_depth.append(self._wall_box_depth(ob) if isinstance(ob, Wall) else math.nan)
        self._broad_phase()
        self._creq = fcl.CollisionRequest()
        self._cres = fcl.CollisionResult()
        self._dreq = fcl.DistanceRequest()
        self._dreq_signed = fcl.DistanceRequest(enable_signed_distance=True)

    # ----------------------------------------------------------------------------------------------- FCL world
    def _broad_phase(self) -> None:
        """Per link, the broad-phase data of every obstacle at its current pose:
        walls (nx, ny, k, r + margin, box, face), boxes (bx, by, (r + r_box + margin)^2, box, face)."""
        walls: list[list[tuple]] = [[] for _ in self._radius]
        boxes: list[list[tuple]] = [[] for _ in self._radius]
        for ob, obj, face in zip(self.obstacles, self._fcl_obstacles, self._fcl_faces):
            if isinstance(ob, Wall):
                n = ob.unit_normal
                nx, ny, k = float(n[0]), float(n[1]), ob.offset
                for i, r in enumerate(self._radius):
                    walls[i].append((nx, ny, k, r + _MARGIN, obj, face))
            else:
                rb = 0.5 * math.hypot(*ob.size)
                for i, r in enumerate(self._radius):
                    boxes[i].append((ob.center[0], ob.center[1], (r + rb + _MARGIN) ** 2, obj, face))
        self._pairs = [(r, walls[i], boxes[i]) for i, r in enumerate(self._radius)]

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        """Re-pose the obstacles (moving obstacles, docs/dynamic.md) without rebuilding the FCL world.

        ``obstacles`` must match the scene's kinds in order, boxes with the same sizes (only poses change); a wall
        must keep the base on its free side (offset k > 0). Updates the FCL transforms of each obstacle's box and
        boundary mesh and the broad-phase data. Cost: ~3 us per obstacle (2-core CPU, python-fcl 0.7.0.11).
        A wall's FCL box is ``depth`` deep and ``2 depth`` wide (built for the first pose): for any offset k > 0 it
        still covers every arm point behind the line (those lie within ``reach`` of the base, so at most ``reach``
        deep and within ``reach`` of the base's foot point along the line; ``depth`` >= 2 reach + 1).
        """
        obstacles = tuple(obstacles)
        if len(obstacles) != len(self.obstacles):
            raise ValueError(f"Scene.set_obstacles: expected {len(self.obstacles)} obstacles, got {len(obstacles)}")
        for i, (old, new) in enumerate(zip(self.obstacles, obstacles)):
            if type(old) is not type(new):
                raise ValueError(f"Scene.set_obstacles: obstacles[{i}] is a {type(old).__name__}, not a "
                                 f"{type(new).__name__}")
            obj, face = self._fcl_obstacles[i], self._fcl_faces[i]
            if isinstance(new, Wall):
                n, k = new.unit_normal, new.offset
                if not k > 0.0:
                    raise ValueError(f"Scene.set_obstacles: obstacles[{i}]: the base is not on the wall's free side")
                depth = self._wall_depth[i]
                foot = -k * n
                quat = np.array(_quat_z(math.atan2(-n[1], -n[0])))
                obj.setTransform(fcl.Transform(quat, np.array([foot[0] - 0.5 * depth * n[0],
                                                               foot[1] - 0.5 * depth * n[1], 0.0])))
                face.setTransform(fcl.Transform(quat, np.array([foot[0], foot[1], 0.0])))
            else:
                if new.size != old.size:
                    raise ValueError(f"Scene.set_obstacles: obstacles[{i}]: a box keeps its size {old.size}")
                tf = fcl.Transform(np.array(_quat_z(new.yaw)), np.array([new.center[0], new.center[1], 0.0]))
                obj.setTransform(tf)
                face.setTransform(tf)
        self.obstacles = obstacles
        self._broad_phase()

    def _fcl_obstacle(self, ob: Obstacle) -> tuple[fcl.CollisionObject, fcl.CollisionObject]:
        """The FCL objects of an obstacle: (box for collision and penetration depth, mesh for distance).

        Sizes cover everything the arm can reach with a wide margin. The mesh is the obstacle's boundary facing
        the arm (a wall's line as a vertical rectangle; a box's 4 side faces), used only for separated pairs.
        """
        reach = self.arm.reach + self.arm.width  # every link point is within this distance of the base, m
        if isinstance(ob, Wall):
            n = ob.unit_normal
            k = ob.offset
            depth = self._wall_box_depth(ob)
            foot = -k * n  # the base's foot point on the line
            angle = math.atan2(-n[1], -n[0])  # local x along -n_hat (into the obstacle)
            quat = np.array(_quat_z(angle))
            box = fcl.CollisionObject(
                fcl.Box(depth, 2.0 * depth, 2.0 * depth),
                fcl.Transform(quat, np.array([foot[0] - 0.5 * depth * n[0], foot[1] - 0.5 * depth * n[1], 0.0])),
            )
            face = fcl.CollisionObject(
                _quad_mesh(2.0 * depth, 2.0 * depth), fcl.Transform(quat, np.array([foot[0], foot[1], 0.0]))
            )
            return box, face
        sx, sy = ob.size
        sz = 2.0 * (reach + max(sx, sy)) + 1.0  # deeper than any planar penetration: signed distance stays planar
        tf = fcl.Transform(np.array(_quat_z(ob.yaw)), np.array([ob.center[0], ob.center[1], 0.0]))
        return (
            fcl.CollisionObject(fcl.Box(sx, sy, sz), tf),
            fcl.CollisionObject(_box_mesh(sx, sy, sz, caps=False), tf),
        )

    def _wall_box_depth(self, wall: Wall) -> float:
        """Depth of a wall's FCL box, m: arm points have s(x) = n.x + k in [k - reach, k + reach], so a box
        2 (reach + |k|) + 1 deep and twice as long along the line covers every arm point on the obstacle side."""
        return 2.0 * (self.arm.reach + self.arm.width + abs(wall.offset)) + 1.0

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
                mesh.setQuatRotation(_quat_z(q[i]))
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
