"""Problems: an arm, its obstacles (one shared Scene), joint bounds and queries; TOML loading and validation.

The TOML schema is docs/problems.md. Every bad input raises `ProblemError`, whose one-line message is
"FILE: FIELD: REASON", FIELD being a dotted path such as `obstacles[1].normal` or `queries[0].start[2]`.
Angles are radians (absolute link angles from +x), lengths metres.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from fluidbench.world.arm import PlanarArm
from fluidbench.world.difficulty import Tier, query_tier
from fluidbench.world.errors import InputError
from fluidbench.world.motion import MOTION_TYPES, Dynamics, Linear, Motion, Moving, Oscillate, Waypoints, base_covered
from fluidbench.world.obstacles import KINDS, Obstacle, describe, kind_names
from fluidbench.world.scene import Scene
from fluidbench.world.witness import STRICT_FACTOR, witness_error

DEFAULT_RESOLUTION_RAD = 0.01
"""Default motion-check resolution, rad (docs/problems.md)."""
DEFAULT_WIDTH = 0.04
"""Default link width, m."""
MAX_RANDOM_QUERIES = 10_000
"""Upper limit on `random_queries.count` (a typo such as 1e9 must not hang the loader)."""
RANDOM_TRIES_PER_STATE = 10_000
"""Uniform draws allowed for each random start or goal before the loader gives up."""
WRAP_SPAN_TOL = 1e-3
"""A wrapped (continuous) joint needs upper - lower = 2 pi within this tolerance, rad."""

_TOP_FIELDS = ("name", "family", "description", "resolution_rad", "arm", "bounds", "obstacles", "queries",
               "random_queries", "dynamics")
_ARM_FIELDS = ("links", "width")
_BOUNDS_FIELDS = ("lower", "upper", "wrap")
_KIND_FIELDS = {name: ("type", *kind.FIELDS, "motion") for name, kind in KINDS.items()}
"""Each obstacle type's fields (its kind's FIELDS, with type and motion)."""
_WALL_FIELDS, _BOX_FIELDS = _KIND_FIELDS["wall"], _KIND_FIELDS["box"]  # the old spellings
_MOTION_FIELDS = {  # motion type -> (allowed fields, required fields); docs/dynamic.md "Moving obstacles"
    "linear": (("type", "velocity", "yaw_rate"), ("velocity",)),
    "oscillate": (("type", "axis", "amplitude", "period", "phase"), ("axis", "amplitude", "period")),
    "waypoints": (("type", "times", "points"), ("times", "points")),
}
_DYNAMICS_FIELDS = ("period", "max_joint_speed", "horizon", "goal_tolerance")
_QUERY_FIELDS = ("name", "start", "goal", "solvable", "tier", "witness")
_RANDOM_FIELDS = ("count", "seed")


class ProblemError(InputError):
    """A bad problem file: `file`, `field` (dotted path) and `reason`; str() is "FILE: FIELD: REASON" (one line)."""


def _frozen_array(values: Any) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Query:
    """One planning query: start and goal configurations (rad, shape (dof,)); `solvable` if known; its difficulty
    `tier` and `witness` (a valid path start -> goal, shape (n >= 2, dof), rad) if known (docs/problems.md)."""

    name: str
    start: np.ndarray
    goal: np.ndarray
    solvable: bool | None = None
    tier: Tier | None = None
    witness: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _frozen_array(self.start))
        object.__setattr__(self, "goal", _frozen_array(self.goal))
        if self.start.ndim != 1 or self.start.shape != self.goal.shape:
            raise ValueError("start and goal must be 1-D arrays of the same length")
        if self.tier is not None:
            object.__setattr__(self, "tier", Tier(self.tier))
        if self.witness is not None:
            object.__setattr__(self, "witness", _frozen_array(self.witness))
            if self.witness.ndim != 2 or len(self.witness) < 2 or self.witness.shape[1] != len(self.start):
                raise ValueError("a witness must have shape (n >= 2, dof)")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Query):
            return NotImplemented
        same_witness = (self.witness is None) == (other.witness is None) and (
            self.witness is None or np.array_equal(self.witness, other.witness))
        return (self.name == other.name and self.solvable == other.solvable and self.tier == other.tier
                and np.array_equal(self.start, other.start) and np.array_equal(self.goal, other.goal) and same_witness)

    def __hash__(self) -> int:
        return hash((self.name, self.start.tobytes(), self.goal.tobytes(), self.solvable, self.tier))


@dataclass(frozen=True, eq=False)
class Bounds:
    """Joint bounds, rad (shape (dof,) each); `wrap[i]` = joint i is continuous (period 2 pi)."""

    lower: np.ndarray
    upper: np.ndarray
    wrap: tuple[bool, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", _frozen_array(self.lower))
        object.__setattr__(self, "upper", _frozen_array(self.upper))
        object.__setattr__(self, "wrap", tuple(bool(w) for w in self.wrap))
        if not (self.lower.ndim == 1 and self.lower.shape == self.upper.shape
                and len(self.wrap) == self.lower.shape[0]):
            raise ValueError("lower, upper and wrap must have one entry per joint")

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.lower.shape[0])

    def contains(self, q: np.ndarray) -> bool:
        """True when lower <= q <= upper for every joint (closed box)."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Bounds):
            return NotImplemented
        return (self.wrap == other.wrap and np.array_equal(self.lower, other.lower)
                and np.array_equal(self.upper, other.upper))

    def __hash__(self) -> int:
        return hash((self.lower.tobytes(), self.upper.tobytes(), self.wrap))


@dataclass(frozen=True, eq=False)
class Problem:
    """A planning problem. `scene` is THE validity checker every planner uses (it has a mutable check counter)."""

    name: str
    family: str
    description: str
    arm: PlanarArm
    obstacles: tuple[Obstacle, ...]
    bounds: Bounds
    queries: tuple[Query, ...]
    scene: Scene
    source: Path | None
    resolution_rad: float
    moving: tuple[Moving, ...] = ()
    dynamics: Dynamics = Dynamics()

    @property
    def dof(self) -> int:
        """Number of joints."""
        return self.arm.dof

    @property
    def is_dynamic(self) -> bool:
        """True when any obstacle has a motion (`obstacles` then holds the poses at t = 0)."""
        return any(m.motion is not None for m in self.moving)

    def obstacles_at(self, t: float, scale: float = 1.0) -> tuple[Obstacle, ...]:
        """Every obstacle's pose at time t (s) with speed scale `scale` (static ones as declared)."""
        if not self.moving:
            return self.obstacles
        return tuple(m.at(t, scale) for m in self.moving)

    def query(self, name: str) -> Query:
        """The query called `name`; KeyError listing the names otherwise."""
        for q in self.queries:
            if q.name == name:
                return q
        names = ", ".join(q.name for q in self.queries)
        raise KeyError(f"problem {self.name!r} has no query {name!r} (queries: {names})")


# ---------------------------------------------------------------------------------------------------------------
# Validation helpers: each takes the raw TOML value and the dotted field path, and raises ProblemError.


def _kind(v: Any) -> str:
    """A TOML-ish name for the type of v, for messages."""
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, int):
        return f"an integer ({v})"
    if isinstance(v, float):
        return f"a float ({v})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, dict):
        return "a table"
    return f"a {type(v).__name__} ({v})"


class _Checker:
    """Raises ProblemError for one file."""

    def __init__(self, file: str | Path) -> None:
        self.file = file

    def fail(self, field: str, reason: str) -> None:
        raise ProblemError(self.file, field, reason)

    def table(self, v: Any, field: str, allowed: Sequence[str], required: Sequence[str] = ()) -> dict:
        """v must be a table with only `allowed` keys and all `required` keys."""
        if not isinstance(v, dict):
            self.fail(field, f"expected a table, got {_kind(v)}")
        prefix = f"{field}." if field else ""
        for key in v:
            if key not in allowed:
                self.fail(f"{prefix}{key}", f"unknown field (allowed: {', '.join(allowed)})")
        for key in required:
            if key not in v:
                self.fail(f"{prefix}{key}", "missing required field")
        return v

    def array_of_tables(self, v: Any, field: str) -> list:
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            self.fail(field, f"expected an array of tables ([[{field}]]), got {_kind(v)}")
        return v

    def string(self, v: Any, field: str, nonempty: bool = True) -> str:
        if not isinstance(v, str):
            self.fail(field, f"expected a string, got {_kind(v)}")
        if nonempty and not v.strip():
            self.fail(field, "must not be empty")
        return v

    def boolean(self, v: Any, field: str) -> bool:
        if not isinstance(v, bool):
            self.fail(field, f"expected a boolean, got {_kind(v)}")
        return v

    def integer(self, v: Any, field: str, minimum: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(field, f"expected an integer, got {_kind(v)}")
        if minimum is not None and v < minimum:
            self.fail(field, f"must be >= {minimum}, got {v}")
        return v

    def number(self, v: Any, field: str, positive: bool = False) -> float:
        """A finite number (TOML integer or float, not a boolean); `positive` demands > 0."""
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.fail(field, f"expected a number, got {_kind(v)}")
        x = float(v)
        if not math.isfinite(x):
            self.fail(field, f"not a finite number ({v})")
        if positive and not x > 0:
            self.fail(field, f"must be > 0, got {v}")
        return x

    def vector(self, v: Any, field: str, n: int | None, what: str, positive: bool = False) -> tuple[float, ...]:
        """An array of n finite numbers (n=None: any length)."""
        if not isinstance(v, list):
            count = f"{n} " if n is not None else ""
            self.fail(field, f"expected an array of {count}numbers ({what}), got {_kind(v)}")
        if n is not None and len(v) != n:
            self.fail(field, f"expected {n} numbers ({what}), got {len(v)}")
        return tuple(self.number(x, f"{field}[{i}]", positive=positive) for i, x in enumerate(v))


# ---------------------------------------------------------------------------------------------------------------
# The schema, section by section.


def _parse_arm(ck: _Checker, data: dict) -> PlanarArm:
    arm = ck.table(data["arm"], "arm", _ARM_FIELDS, required=("links",))
    links = arm["links"]
    if not isinstance(links, list):
        ck.fail("arm.links", f"expected an array of link lengths, got {_kind(links)}")
    if len(links) < 2:
        ck.fail("arm.links", f"an arm needs 2 or more links, got {len(links)}")
    lengths = ck.vector(links, "arm.links", None, "link lengths, m", positive=True)
    width = ck.number(arm.get("width", DEFAULT_WIDTH), "arm.width", positive=True)
    return PlanarArm(links=lengths, width=width)


def _parse_bounds(ck: _Checker, data: dict, dof: int) -> Bounds:
    raw = ck.table(data.get("bounds", {}), "bounds", _BOUNDS_FIELDS)
    per = "one per link"
    lower = ck.vector(raw["lower"], "bounds.lower", dof, per) if "lower" in raw else (-math.pi,) * dof
    upper = ck.vector(raw["upper"], "bounds.upper", dof, per) if "upper" in raw else (math.pi,) * dof
    wrap: tuple[bool, ...] = (False,) * dof
    if "wrap" in raw:
        w = raw["wrap"]
        if not isinstance(w, list):
            ck.fail("bounds.wrap", f"expected an array of {dof} booleans, got {_kind(w)}")
        if len(w) != dof:
            ck.fail("bounds.wrap", f"expected {dof} booleans ({per}), got {len(w)}")
        wrap = tuple(ck.boolean(x, f"bounds.wrap[{i}]") for i, x in enumerate(w))
    for i in range(dof):
        if not lower[i] < upper[i]:
            ck.fail(f"bounds.lower[{i}]", f"inverted bounds: lower {lower[i]} >= upper {upper[i]}")
        if wrap[i] and abs((upper[i] - lower[i]) - 2 * math.pi) > WRAP_SPAN_TOL:
            ck.fail(f"bounds.wrap[{i}]", f"a wrapped (continuous) joint needs upper - lower = 2 pi, "
                                         f"got {upper[i] - lower[i]}")
    return Bounds(lower=lower, upper=upper, wrap=wrap)


WAYPOINT_ANCHOR_TOL_M = 1e-6
"""A waypoints motion's first point equals the obstacle's anchor within this, m (a polygon's centroid is rarely
typed to the last digit)."""


def _parse_motion(ck: _Checker, raw: Any, field: str, anchor: tuple[float, float]) -> Motion:
    """One `motion` table; `anchor` is the obstacle's declared anchor (its kind's ``anchor``: a box's or disk's
    centre, a wall's point, a polygon's centroid), m."""
    if not isinstance(raw, dict):
        ck.fail(field, f"expected a table, got {_kind(raw)}")
    if "type" not in raw:
        ck.fail(f"{field}.type", f"missing required field ({' | '.join(map(repr, MOTION_TYPES))})")
    kind = ck.string(raw["type"], f"{field}.type")
    if kind not in _MOTION_FIELDS:
        ck.fail(f"{field}.type", f"unknown motion type {kind!r} (expected {', '.join(map(repr, MOTION_TYPES))})")
    allowed, required = _MOTION_FIELDS[kind]
    ck.table(raw, field, allowed, required=required)
    if kind == "linear":
        return Linear(velocity=ck.vector(raw["velocity"], f"{field}.velocity", 2, "vx, vy in m/s"),
                      yaw_rate=ck.number(raw.get("yaw_rate", 0.0), f"{field}.yaw_rate"))
    if kind == "oscillate":
        axis = ck.vector(raw["axis"], f"{field}.axis", 2, "x, y")
        if math.hypot(*axis) < 1e-12:
            ck.fail(f"{field}.axis", "zero axis (it gives the direction of the oscillation)")
        return Oscillate(axis=axis, amplitude=ck.number(raw["amplitude"], f"{field}.amplitude", positive=True),
                         period=ck.number(raw["period"], f"{field}.period", positive=True),
                         phase=ck.number(raw.get("phase", 0.0), f"{field}.phase"))
    times, points = raw["times"], raw["points"]
    if not isinstance(times, list) or len(times) < 2:
        ck.fail(f"{field}.times", f"expected an array of 2 or more times in s, got "
                                  f"{_kind(times) if not isinstance(times, list) else f'{len(times)}'}")
    t = ck.vector(times, f"{field}.times", None, "times in s")
    if t[0] != 0.0:
        ck.fail(f"{field}.times[0]", f"the first time must be 0, got {t[0]}")
    for i in range(1, len(t)):
        if not t[i] > t[i - 1]:
            ck.fail(f"{field}.times[{i}]", f"times must be strictly increasing ({t[i - 1]} then {t[i]})")
    if not isinstance(points, list):
        ck.fail(f"{field}.points", f"expected an array of {len(t)} [x, y] points, got {_kind(points)}")
    if len(points) != len(t):
        ck.fail(f"{field}.points", f"expected {len(t)} points (one per time), got {len(points)}")
    pts = tuple(ck.vector(p, f"{field}.points[{i}]", 2, "x, y in m") for i, p in enumerate(points))
    if math.dist(pts[0], anchor) > WAYPOINT_ANCHOR_TOL_M:
        ck.fail(f"{field}.points[0]", f"must equal the obstacle's declared position {list(anchor)}, got {list(pts[0])}")
    return Waypoints(times=t, points=pts)


def _parse_moving(ck: _Checker, raw: dict, field: str) -> Moving:
    """One obstacle and its optional motion."""
    obstacle = _parse_obstacle(ck, raw, field)
    if "motion" not in raw:
        return Moving(obstacle)
    return Moving(obstacle, _parse_motion(ck, raw["motion"], f"{field}.motion", obstacle.anchor))


def _parse_dynamics(ck: _Checker, data: dict) -> Dynamics:
    raw = ck.table(data.get("dynamics", {}), "dynamics", _DYNAMICS_FIELDS)
    defaults = Dynamics()
    return Dynamics(**{name: ck.number(raw.get(name, getattr(defaults, name)), f"dynamics.{name}", positive=True)
                       for name in _DYNAMICS_FIELDS})


def _parse_obstacle(ck: _Checker, raw: dict, field: str) -> Obstacle:
    """One obstacle table, parsed by its kind (fluidbench.world.obstacles.KINDS)."""
    if "type" not in raw:
        ck.fail(f"{field}.type", f"missing required field ({kind_names()})")
    kind = ck.string(raw["type"], f"{field}.type")
    if kind not in KINDS:
        ck.fail(f"{field}.type", f"unknown obstacle type {kind!r} (expected {kind_names()})")
    return KINDS[kind].parse(ck, raw, field)


def _check_state(ck: _Checker, q: tuple[float, ...], field: str, bounds: Bounds, scene: Scene) -> None:
    for i, x in enumerate(q):
        if not bounds.lower[i] <= x <= bounds.upper[i]:
            ck.fail(f"{field}[{i}]", f"{x} rad is outside the bounds [{bounds.lower[i]}, {bounds.upper[i]}]")
    if not scene.is_valid(np.asarray(q, dtype=float)):
        hit = scene.first_hit(q)
        what = f"{describe(scene.obstacles, hit)}" if hit is not None else "an obstacle"
        ck.fail(field, f"in collision (the arm touches {what})")


def _parse_witness(ck: _Checker, raw: Any, field: str, start: tuple[float, ...], goal: tuple[float, ...],
                   bounds: Bounds, scene: Scene, strict: float) -> np.ndarray:
    """A query's witness: 2 or more states of dof angles (rad), a valid path from start to goal
    (:func:`fluidbench.world.witness.witness_error`)."""
    if not isinstance(raw, list) or len(raw) < 2:
        got = _kind(raw) if not isinstance(raw, list) else f"{len(raw)} state{'s' * (len(raw) != 1)}"
        ck.fail(field, f"expected an array of 2 or more states (a path from start to goal), got {got}")
    witness = np.array([ck.vector(q, f"{field}[{i}]", bounds.dof, "one per link") for i, q in enumerate(raw)])
    error = witness_error(witness, np.asarray(start), np.asarray(goal), bounds.lower, bounds.upper, bounds.wrap,
                          scene, strict)
    if error is not None:
        ck.fail(field + error[0], error[1])
    return witness


def _parse_tier(ck: _Checker, rq: dict, field: str, query: Query, bounds: Bounds, scene: Scene,
                strict: float) -> Tier:
    """A query's tier: one of Tier, with a witness, and the tier the rule gives for that witness."""
    text = ck.string(rq["tier"], f"{field}.tier")
    if text not in tuple(Tier):
        ck.fail(f"{field}.tier", f"unknown tier {text!r} (expected {', '.join(repr(t.value) for t in Tier)})")
    if query.witness is None:
        ck.fail(f"{field}.tier", "a tier needs the witness it is computed from (`fluidbench problems label` adds both)")
    rule = query_tier(scene, query.start, query.goal, query.witness, bounds.wrap, strict)
    if rule != text:
        ck.fail(f"{field}.tier", f"{text!r} does not follow from the witness: the rule gives {rule.value!r} "
                                 f"(docs/problems.md; `fluidbench problems label` computes it)")
    return rule


def _random_queries(ck: _Checker, raw: Any, bounds: Bounds, scene: Scene) -> list[Query]:
    """count valid (start, goal) pairs drawn uniformly in the bounds with default_rng(seed), named random-000 ..."""
    rq = ck.table(raw, "random_queries", _RANDOM_FIELDS, required=("count", "seed"))
    count = ck.integer(rq["count"], "random_queries.count", minimum=1)
    if count > MAX_RANDOM_QUERIES:
        ck.fail("random_queries.count", f"at most {MAX_RANDOM_QUERIES}, got {count}")
    seed = ck.integer(rq["seed"], "random_queries.seed", minimum=0)
    rng = np.random.default_rng(seed)
    digits = max(3, len(str(count - 1)))

    def draw(what: str) -> np.ndarray:
        for _ in range(RANDOM_TRIES_PER_STATE):
            q = rng.uniform(bounds.lower, bounds.upper)
            if scene.is_valid(q):
                return q
        ck.fail("random_queries", f"no valid {what} found in {RANDOM_TRIES_PER_STATE} uniform draws "
                                  f"(is the free space empty?)")
        raise AssertionError  # unreachable

    out = []
    for i in range(count):
        start = draw("start")
        goal = draw("goal")
        out.append(Query(name=f"random-{i:0{digits}d}", start=start, goal=goal))
    return out


def parse_problem(data: Mapping[str, Any], source: str | Path = "<problem>", family: str | None = None) -> Problem:
    """Validate a parsed problem table (the TOML's contents) and build the Problem.

    `source` names the file in errors (and becomes `Problem.source` when it is a Path); `family` is the default
    family when the table has none (load_problem passes the parent folder's name).
    """
    ck = _Checker(source)
    data = ck.table(dict(data), "", _TOP_FIELDS, required=("name", "arm"))
    name = ck.string(data["name"], "name")
    fam = ck.string(data["family"], "family") if "family" in data else (family or "")
    description = ck.string(data.get("description", ""), "description", nonempty=False)
    resolution = ck.number(data.get("resolution_rad", DEFAULT_RESOLUTION_RAD), "resolution_rad", positive=True)

    arm = _parse_arm(ck, data)
    bounds = _parse_bounds(ck, data, arm.dof)
    raw_obs = ck.array_of_tables(data.get("obstacles", []), "obstacles")
    moving = tuple(_parse_moving(ck, o, f"obstacles[{i}]") for i, o in enumerate(raw_obs))
    dynamics = _parse_dynamics(ck, data)
    for i, m in enumerate(moving):  # docs/dynamic.md: an obstacle covering the base at any time is bad input
        when = base_covered(m, dynamics.horizon) if m.motion is not None else None
        if when is not None:
            ck.fail(f"obstacles[{i}].motion", f"the obstacle covers the base (origin) at t = {when:.4g} s "
                                              f"(within [0, horizon = {dynamics.horizon:g} s])")
    obstacles = tuple(m.at(0.0) for m in moving)  # the poses at t = 0 (an oscillation's phase moves them)
    try:
        scene = Scene(arm, obstacles, resolution_rad=resolution)
    except (ValueError, TypeError) as e:  # defensive: the scene rejected what we accepted
        ck.fail("obstacles", f"cannot build the scene: {e}")

    queries: list[Query] = []
    seen: dict[str, int] = {}
    strict = resolution / STRICT_FACTOR
    raw_q = ck.array_of_tables(data.get("queries", []), "queries")
    per = "one per link"
    for i, rq in enumerate(raw_q):
        field = f"queries[{i}]"
        ck.table(rq, field, _QUERY_FIELDS, required=("name", "start", "goal"))
        qname = ck.string(rq["name"], f"{field}.name")
        if qname in seen:
            ck.fail(f"{field}.name", f"duplicate query name {qname!r} (also queries[{seen[qname]}])")
        seen[qname] = i
        start = ck.vector(rq["start"], f"{field}.start", arm.dof, per)
        goal = ck.vector(rq["goal"], f"{field}.goal", arm.dof, per)
        solvable = ck.boolean(rq["solvable"], f"{field}.solvable") if "solvable" in rq else None
        _check_state(ck, start, f"{field}.start", bounds, scene)
        _check_state(ck, goal, f"{field}.goal", bounds, scene)
        query = Query(name=qname, start=start, goal=goal, solvable=solvable)
        if "witness" in rq:
            if solvable is False:
                ck.fail(f"{field}.witness", "a witness proves the query solvable, but solvable = false")
            witness = _parse_witness(ck, rq["witness"], f"{field}.witness", start, goal, bounds, scene, strict)
            query = replace(query, witness=witness)
        if "tier" in rq:
            query = replace(query, tier=_parse_tier(ck, rq, field, query, bounds, scene, strict))
        queries.append(query)

    if "random_queries" in data:
        for q in _random_queries(ck, data["random_queries"], bounds, scene):
            if q.name in seen:
                ck.fail(f"queries[{seen[q.name]}].name",
                        f"duplicate query name {q.name!r} (also generated by [random_queries])")
            queries.append(q)
    if not queries:
        ck.fail("queries", "no queries: give at least one [[queries]] or a [random_queries] table")

    scene.reset_checks()  # loading is not planning: the counter starts at 0
    return Problem(name=name, family=fam, description=description, arm=arm, obstacles=obstacles, bounds=bounds,
                   queries=tuple(queries), scene=scene, source=Path(source) if isinstance(source, Path) else None,
                   resolution_rad=resolution, moving=moving, dynamics=dynamics)


def load_problem(path: str | Path) -> Problem:
    """Load and validate one problem file (TOML, docs/problems.md); ProblemError on any bad input."""
    path = Path(path)
    if not path.exists():
        raise ProblemError(path, "file", "no such file")
    if not path.is_file():
        raise ProblemError(path, "file", "not a regular file")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ProblemError(path, "file", f"cannot read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise ProblemError(path, "encoding", f"not valid UTF-8: byte 0x{raw[e.start]:02x} at line {line}") from None
    text = text.removeprefix("\ufeff")  # tolerate a UTF-8 byte-order mark
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ProblemError(path, "toml", f"invalid TOML syntax: {e}") from None
    return parse_problem(data, source=path, family=path.resolve().parent.name)


def write_problem(path: str | Path, data: Mapping[str, Any], header: str = "") -> Problem:
    """Write a problem table (the TOML's contents) to ``path`` with tomli_w after ``header`` (comment lines, each
    ending in a newline), and load it back: what is written must load (ProblemError otherwise)."""
    path = Path(path)
    path.write_text(header + tomli_w.dumps(dict(data)), encoding="utf-8")
    return load_problem(path)


def _expand(paths: Sequence[str | Path]) -> list[Path]:
    files: list[Path] = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(f for f in p.rglob("*.toml") if f.is_file())
            if not found:
                raise ProblemError(p, "file", "directory holds no *.toml problem files")
            files.extend(found)
        else:
            files.append(p)
    unique: dict[Path, Path] = {}
    for f in files:
        unique.setdefault(f.resolve(), f)
    return list(unique.values())


def load_problems(paths: Sequence[str | Path] | str | Path) -> list[Problem]:
    """Load problem files and directories (every *.toml below, sorted); duplicate problem names are an error."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    problems: list[Problem] = []
    owner: dict[str, Path] = {}
    for f in _expand(paths):
        prob = load_problem(f)
        if prob.name in owner:
            raise ProblemError(f, "name", f"duplicate problem name {prob.name!r} (also in {owner[prob.name]})")
        owner[prob.name] = f
        problems.append(prob)
    return problems
