"""Seeded problem families (`fluidbench problems generate FAMILY`): walls, boxes, narrow, mixed, dynamic.

Each static file is one scene with explicit random queries labelled by the reference planner
(:mod:`fluidbench.studies.labels`: `solvable`, and for a solvable query its `witness` and `tier`). A file holds
`queries` non-trivial solvable queries: pairs are drawn until that many are neither unsolvable nor `trivial` (the
straight segment valid at the strict resolution); trivial pairs are left out (``keep_trivial``: kept, tier
`trivial`, not counted), unsolvable ones are kept labelled false, at most `queries` of them. A scene that does not
fill (within MAX_DRAWS_PER_QUERY x `queries` pairs, of which at most MAX_UNSOLVABLE_PER_QUERY x `queries`
unsolvable) is replaced by the next scene drawn from the same generator. Everything is drawn from numpy's
default_rng(seed + i) for file i, the scene first, then the queries, so a (family, seed, count, queries, reference)
tuple always gives the same files, byte for byte. Lengths in metres, angles in radians.
- walls: 3 random links in [0.6, 1.2] m; one or two walls on random lines, each at a distance from the base between
  link 1's reach + 0.1 m and 90 % of the arm's reach (so link 1 never touches it).
- boxes: the same random arms; 1-4 boxes (sides 0.2-0.6 m, random yaw) placed beyond link 1's reach.
- narrow: the paper's arm (links 1 m) and a barrier across its way up: two boxes 3.5 m long and 0.1 m thick whose
  gap is the arm's width + 6-14 cm, the barrier 1.2-1.8 m from the base (its centre within 0.4 m of the way up,
  turned by up to 0.3 rad); its ends lie beyond the arm's reach, so the gap is the only way through. Each query joins a state with the whole arm on the base's side of the barrier to
  one with the tip beyond it (either way round): every path passes the gap.
- mixed: any scene a user might write: 3 random links in [0.5, 1.3] m; 0-2 walls on random lines at
  0.2 m to 90 % of the arm's reach from the base (floors, ceilings, side walls; link 1 may reach them) and 0-4 boxes
  (sides 0.1-0.6 m, random yaw, centre 0.3 m + half the diagonal to 95 % of the reach from the base, so the base is
  never inside; link 1 may reach them), at least one obstacle; kind i mod 3 of file i: walls only, boxes only, both.
  Link 1 reaching an obstacle splits C-space (a slab of theta_1): queries across it are labelled unsolvable.
  ``--shapes wall,box,disk,polygon`` (any of box, disk, polygon beside wall): each bounded obstacle is of a kind
  drawn among those: a box as above, a disk of radius 0.05-0.3 m, or a polygon star-shaped about its centre (3-8
  vertices 0.1-0.4 m from it at angle gaps of 0.2 rad to pi, convex or not, either orientation), each centred
  0.3 m + its half size to 95 % of the reach from the base (family FAMILY-box-disk-polygon ...). The default shapes
  (wall, box) draw exactly what the committed files hold.
- ``--dof N`` (2-7) for every family: the arm's reach is the 3-link arm's (random families: the 3 lengths drawn as
  above, their sum shared among N links in proportion to weights drawn in the same range; narrow and dynamic: 3 m
  over N equal links), queries and witnesses in N joints; the family and its files are named FAMILY-dofN. N = 3 is
  the committed families' draw, byte for byte.
- dynamic: moving scenes for `fluidbench dynamic` (docs/dynamic.md), the paper's arm (links 1 m), scene i of kind
  i mod 5: a box crossing the way up (0.1-0.3 m/s, at height 1.3-2.2 m); a side wall sliding back and forth along
  its normal (amplitude 0.1-0.2 m, period 2-6 s) opposite the paper's static wall; two side walls closing in from
  +-1.7 m to +-1.15-1.3 m over 3-8 s, then held; a floor oscillating 1.5-2.0 m below the base (amplitude 0.2-0.4 m,
  period 2-6 s); a box orbiting the base at 2.0-2.5 m (8 waypoints per turn, one turn in 10-20 s). Walls keep
  more than link 1's reach from the base (so the fluid preset's wall models exist at all times). One query: the
  paper's (straight down to straight up), or for the floor scenes along +x to straight up; no `solvable` label (a
  moving scene's solvability is what the episodes measure).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from fluidbench.studies.labels import Labeller, Reference
from fluidbench.world.difficulty import Tier
from fluidbench.world.geometry import collides
from fluidbench.world.problem import Problem, parse_problem, write_problem
from fluidbench.world.scene import Box

FAMILIES = ("walls", "boxes", "narrow", "mixed", "dynamic")
WIDTH = 0.04
NARROW_LENGTH = 3.5
"""Length of each narrow box, m: from any centre offset the barrier's ends lie beyond the paper arm's 3 m reach."""
NARROW_THICKNESS = 0.1
"""Thickness of the narrow barrier, m (a thicker one makes the passage a long slot that RRTConnect rarely threads
within 10 s)."""
MAX_DRAWS_PER_QUERY = 200
"""A scene must fill its file within this many drawn pairs per asked query ..."""
MAX_UNSOLVABLE_PER_QUERY = 2
"""... and before this many pairs per asked query turn out unsolvable; else the next scene is drawn."""
MAX_SCENE_DRAWS = 20
"""Scenes drawn for one file before the family gives up."""
DRAW_BATCH = 4096
"""States drawn at once when a valid state is sought (screened by the planar geometry, confirmed by FCL)."""
MAX_DRAW_BATCHES = 1000
"""Batches tried for one valid state before the scene is declared empty."""
Accept = Callable[[np.ndarray], np.ndarray]
"""Which of the states Q (n, dof; rad) a query end may be: bool (n,)."""


DOFS = range(2, 8)
"""Links a generated arm may have (``--dof``; default 3)."""
DEFAULT_DOF = 3
SHAPES = ("wall", "box", "disk", "polygon")
"""Obstacle kinds the mixed family may draw (``--shapes``)."""
DEFAULT_SHAPES = ("wall", "box")
"""The committed families' kinds: with these the mixed family draws exactly as it always has."""


def _links(rng: np.random.Generator, low: float, high: float, dof: int) -> list[float]:
    """Link lengths (m, 3 decimals): 3 drawn uniformly in [low, high] as the committed families' arms; for another
    dof, that arm's total reach shared among ``dof`` links in proportion to weights drawn in [low, high] (the
    reach, and so the scene's scale, is the 3-link arm's; the 3-link draw is unchanged)."""
    links = [round(float(x), 3) for x in rng.uniform(low, high, size=3)]
    if dof == DEFAULT_DOF:
        return links
    weights = rng.uniform(low, high, size=dof)
    return [round(float(w), 3) for w in weights / weights.sum() * sum(links)]


def _arm(rng: np.random.Generator, dof: int = DEFAULT_DOF) -> list[float]:
    return _links(rng, 0.6, 1.2, dof)


def _walls(rng: np.random.Generator, dof: int = DEFAULT_DOF) -> tuple[list[float], list[dict[str, Any]]]:
    links = _arm(rng, dof)
    obstacles = []
    for _ in range(int(rng.integers(1, 3))):
        angle = float(rng.uniform(-np.pi, np.pi))
        offset = float(rng.uniform(links[0] + 0.1, 0.9 * sum(links)))
        towards = np.array([np.cos(angle), np.sin(angle)])  # from the base towards the wall
        point = offset * towards
        obstacles.append({"type": "wall", "point": [round(float(v), 4) for v in point],
                          "normal": [round(float(v), 6) for v in -towards]})
    return links, obstacles


def _boxes(rng: np.random.Generator, dof: int = DEFAULT_DOF) -> tuple[list[float], list[dict[str, Any]]]:
    links = _arm(rng, dof)
    obstacles = []
    for _ in range(int(rng.integers(1, 5))):
        size = rng.uniform(0.2, 0.6, size=2)
        near = links[0] + 0.5 * float(np.hypot(*size)) + 0.05  # link 1 never reaches it
        radius = float(rng.uniform(near, max(near + 0.1, 0.95 * sum(links))))
        angle = float(rng.uniform(-np.pi, np.pi))
        obstacles.append({"type": "box", "center": [round(radius * np.cos(angle), 4), round(radius * np.sin(angle), 4)],
                          "size": [round(float(s), 4) for s in size], "yaw": round(float(rng.uniform(-np.pi, np.pi)), 4)})
    return links, obstacles


def _narrow(rng: np.random.Generator, dof: int = DEFAULT_DOF) -> tuple[list[float], list[dict[str, Any]]]:
    links = _paper_links(dof)
    gap = WIDTH + float(rng.uniform(0.06, 0.14))
    height = float(rng.uniform(1.2, 1.8))  # the passage lies across the way up, at this distance from the base
    centre = float(rng.uniform(-0.4, 0.4))
    angle = float(rng.uniform(-0.3, 0.3))
    along = np.array([np.cos(angle), np.sin(angle)])
    mid = height * np.array([-np.sin(angle), np.cos(angle)]) + centre * along
    obstacles = []
    for side in (-1.0, 1.0):
        c = mid + side * (gap / 2 + NARROW_LENGTH / 2) * along
        obstacles.append({"type": "box", "center": [round(float(v), 4) for v in c],
                          "size": [NARROW_LENGTH, NARROW_THICKNESS], "yaw": round(angle, 4)})
    return links, obstacles


def _narrow_sides(problem: Problem) -> tuple[Accept, Accept]:
    """(the whole arm on the base's side of the barrier, the tip beyond it): the ends of a narrow query."""
    box = problem.obstacles[0]
    assert isinstance(box, Box)
    across = np.array([-np.sin(box.yaw), np.cos(box.yaw)])  # away from the base, across the barrier
    height = float(np.dot(box.center, across))

    def below(Q: np.ndarray) -> np.ndarray:
        return np.all(problem.arm.joint_positions(Q)[..., 1:, :] @ across < height - box.size[1] / 2, axis=-1)

    def beyond(Q: np.ndarray) -> np.ndarray:
        return problem.arm.end_effector(Q) @ across > height + box.size[1] / 2

    return below, beyond


def _paper_links(dof: int) -> list[float]:
    """The paper's arm (3 links of 1 m) for dof links: 3 m of reach shared equally."""
    return [1.0] * 3 if dof == DEFAULT_DOF else [round(3.0 / dof, 6)] * dof


def _mixed(rng: np.random.Generator, kind: int = 2, dof: int = DEFAULT_DOF,
           shapes: tuple[str, ...] = DEFAULT_SHAPES) -> tuple[list[float], list[dict[str, Any]]]:
    """kind 0: 1-2 walls; 1: 1-4 bounded obstacles; 2: 1-2 walls and 1-3 bounded obstacles (module doc). The
    bounded ones are boxes, or with disks or polygons among ``shapes`` each of a kind drawn among those bounded
    kinds (the default shapes draw nothing more: the committed files' draws)."""
    links = _links(rng, 0.5, 1.3, dof)
    reach = sum(links)
    walls = int(rng.integers(1, 3)) if kind in (0, 2) else 0
    boxes = int(rng.integers(1, 5 if kind == 1 else 4)) if kind in (1, 2) else 0
    obstacles: list[dict[str, Any]] = []
    for _ in range(walls):
        angle = float(rng.uniform(-np.pi, np.pi))
        towards = np.array([np.cos(angle), np.sin(angle)])
        point = float(rng.uniform(0.2, 0.9 * reach)) * towards
        obstacles.append({"type": "wall", "point": [round(float(v), 4) for v in point],
                          "normal": [round(float(v), 6) for v in -towards]})
    bounded = [kind for kind in shapes if kind != "wall"] if shapes != DEFAULT_SHAPES else ["box"]
    for _ in range(boxes):
        shape = bounded[0] if len(bounded) == 1 else str(rng.choice(bounded))
        obstacles.append(_BOUNDED[shape](rng, reach))
    return links, obstacles


def _place(rng: np.random.Generator, half: float, reach: float) -> tuple[float, float]:
    """A centre 0.3 m + half (m: the shape's half diagonal or radius) to 95 % of the reach from the base."""
    near = 0.3 + half
    radius = float(rng.uniform(near, max(near + 0.1, 0.95 * reach)))
    angle = float(rng.uniform(-np.pi, np.pi))
    return radius * np.cos(angle), radius * np.sin(angle)


def _mixed_box(rng: np.random.Generator, reach: float) -> dict[str, Any]:
    """A box of sides 0.1-0.6 m, random yaw."""
    size = rng.uniform(0.1, 0.6, size=2)
    cx, cy = _place(rng, 0.5 * float(np.hypot(*size)), reach)
    return {"type": "box", "center": [round(cx, 4), round(cy, 4)], "size": [round(float(v), 4) for v in size],
            "yaw": round(float(rng.uniform(-np.pi, np.pi)), 4)}


def _mixed_disk(rng: np.random.Generator, reach: float) -> dict[str, Any]:
    """A disk of radius 0.05-0.3 m."""
    radius = round(float(rng.uniform(0.05, 0.3)), 4)
    cx, cy = _place(rng, radius, reach)
    return {"type": "disk", "center": [round(cx, 4), round(cy, 4)], "radius": radius}


def _mixed_polygon(rng: np.random.Generator, reach: float) -> dict[str, Any]:
    """A polygon star-shaped about its centre (convex or not) of 3-8 vertices at sorted angles (gaps of 0.2 rad to
    pi, so it is simple) and 0.1-0.4 m from the centre; either orientation."""
    count = int(rng.integers(3, 9))
    while True:
        angles = np.sort(rng.uniform(-np.pi, np.pi, count))
        gaps = np.diff(np.append(angles, angles[0] + 2 * np.pi))
        if gaps.min() >= 0.2 and gaps.max() < np.pi:
            break
    radii = rng.uniform(0.1, 0.4, count)
    cx, cy = _place(rng, 0.4, reach)
    ring = [[round(cx + r * np.cos(a), 4), round(cy + r * np.sin(a), 4)] for a, r in zip(angles, radii)]
    return {"type": "polygon", "vertices": ring if rng.uniform() < 0.5 else ring[::-1]}


_BOUNDED = {"box": _mixed_box, "disk": _mixed_disk, "polygon": _mixed_polygon}


SCENES: dict[str, Callable[[np.random.Generator, int], tuple[list[float], list[dict[str, Any]]]]] = {
    "walls": _walls, "boxes": _boxes, "narrow": _narrow,
}


def _draw_state(problem: Problem, rng: np.random.Generator, accept: Accept | None = None) -> np.ndarray:
    """A valid configuration drawn uniformly in the bounds among those ``accept`` takes (rad): batches of
    DRAW_BATCH states, screened by the planar geometry, the first that FCL also finds free."""
    bounds = problem.bounds
    for _ in range(MAX_DRAW_BATCHES):
        Q = rng.uniform(bounds.lower, bounds.upper, size=(DRAW_BATCH, bounds.dof))
        keep = ~collides(problem.arm, problem.obstacles, Q)
        if accept is not None:
            keep &= accept(Q)
        for q in Q[keep]:
            if problem.scene.is_valid(q):
                return q
    raise RuntimeError(f"{problem.name}: no valid state in {MAX_DRAW_BATCHES * DRAW_BATCH} uniform draws")


def _draw_query(family: str, problem: Problem, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(start, goal) of a random query, rad: uniform valid states, or for narrow one on each side (module doc)."""
    if family != "narrow":
        return _draw_state(problem, rng), _draw_state(problem, rng)
    below, beyond = _narrow_sides(problem)
    ends = _draw_state(problem, rng, below), _draw_state(problem, rng, beyond)
    return ends if rng.uniform() < 0.5 else ends[::-1]


def _labelled_queries(family: str, problem: Problem, rng: np.random.Generator, queries: int, reference: Reference,
                      keep_trivial: bool) -> list[dict[str, Any]] | None:
    """The queries of one scene file (module doc), drawn until `queries` are non-trivial and solvable; None when
    the scene does not fill: MAX_DRAWS_PER_QUERY x `queries` pairs drawn, or MAX_UNSOLVABLE_PER_QUERY x `queries`
    of them unsolvable."""
    labeller = Labeller(problem, reference)
    kept: list[dict[str, Any]] = []
    solved = unsolvable = 0
    for _ in range(MAX_DRAWS_PER_QUERY * queries):
        start, goal = _draw_query(family, problem, rng)
        label = labeller.label(start, goal)
        if label.tier == Tier.TRIVIAL and not keep_trivial:
            continue
        if not label.solvable:
            unsolvable += 1
            if unsolvable > MAX_UNSOLVABLE_PER_QUERY * queries:
                return None
            if unsolvable > queries:  # kept: the first `queries` of them
                continue
        if label.solvable and label.tier != Tier.TRIVIAL:
            solved += 1
        kept.append({"name": f"random-{len(kept):03d}", "start": [float(v) for v in start],
                     "goal": [float(v) for v in goal], **label.fields()})
        if solved == queries:
            return kept
    return None


HALF_PI = float(np.pi / 2)
DYNAMIC_KINDS = ("crossing-box", "sliding-wall", "closing-walls", "oscillating-floor", "orbiting-box")


def _round(values: Any, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def _dynamic_scene(kind: str, rng: np.random.Generator, dof: int = DEFAULT_DOF
                   ) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(obstacles with motions, the query) of one moving scene of `kind` (module doc), for an arm of dof links."""
    up = [HALF_PI] * dof
    query = {"name": "paper", "start": [-HALF_PI] * dof, "goal": up}
    static_left = {"type": "wall", "point": [-1.25, 0.0], "normal": [1.0, 0.0]}
    if kind == "crossing-box":
        side = float(rng.choice([-1.0, 1.0]))
        height, speed = float(rng.uniform(1.3, 2.2)), float(rng.uniform(0.1, 0.3))
        box = {"type": "box", "center": _round([side * 2.6, height]), "size": [0.3, 0.3], "yaw": 0.0,
               "motion": {"type": "linear", "velocity": _round([-side * speed, 0.0])}}
        return [box], query
    if kind == "sliding-wall":
        wall = {"type": "wall", "point": _round([float(rng.uniform(1.4, 1.6)), 0.0]), "normal": [-1.0, 0.0],
                "motion": {"type": "oscillate", "axis": [1.0, 0.0], "amplitude": round(float(rng.uniform(0.1, 0.2)), 4),
                           "period": round(float(rng.uniform(2.0, 6.0)), 3)}}
        return [wall, static_left], query
    if kind == "closing-walls":
        end, duration = float(rng.uniform(1.15, 1.3)), round(float(rng.uniform(3.0, 8.0)), 3)
        walls = [{"type": "wall", "point": [side * 1.7, 0.0], "normal": [-side, 0.0],
                  "motion": {"type": "waypoints", "times": [0.0, duration],
                             "points": [[side * 1.7, 0.0], _round([side * end, 0.0])]}} for side in (1.0, -1.0)]
        return walls, query
    if kind == "oscillating-floor":
        floor = {"type": "wall", "point": _round([0.0, -float(rng.uniform(1.5, 2.0))]), "normal": [0.0, 1.0],
                 "motion": {"type": "oscillate", "axis": [0.0, 1.0], "amplitude": round(float(rng.uniform(0.2, 0.4)), 4),
                            "period": round(float(rng.uniform(2.0, 6.0)), 3)}}
        return [floor], {"name": "along-x-to-up", "start": [0.0] * dof, "goal": up}
    radius, turn = float(rng.uniform(2.0, 2.5)), float(rng.uniform(10.0, 20.0))
    phase = float(rng.uniform(-np.pi, np.pi))
    angles = phase + np.linspace(0.0, 2.0 * np.pi, 9)
    points = [_round(radius * np.array([np.cos(a), np.sin(a)])) for a in angles]
    box = {"type": "box", "center": points[0], "size": [0.3, 0.3], "yaw": 0.0,
           "motion": {"type": "waypoints", "times": _round(np.linspace(0.0, turn, 9), 3), "points": points}}
    return [box], query


def _check_dof(dof: int) -> None:
    if dof not in DOFS:
        raise ValueError(f"dof must be an integer in {DOFS.start}..{DOFS.stop - 1}, got {dof!r}")


def _dof_tag(dof: int) -> str:
    """"" for the committed 3-link arms, else "-dofN": in file, problem and family names."""
    return "" if dof == DEFAULT_DOF else f"-dof{dof}"


def family_name(family: str, dof: int = DEFAULT_DOF, shapes: tuple[str, ...] = DEFAULT_SHAPES) -> str:
    """The name of a generated family, its files' prefix and default folder (problems/NAME): FAMILY, then -dofN for
    another dof than 3, then the bounded kinds (-box-disk, ...) for other shapes than the default."""
    return f"{family}{_dof_tag(dof)}" + ("" if shapes == DEFAULT_SHAPES else "-" + "-".join(shapes[1:]))


def generate_dynamic(count: int, seed: int, out: Path, progress: Callable[[str], None] | None = None,
                     dof: int = DEFAULT_DOF) -> list[Path]:
    """Write `count` moving scenes (module doc) into out/: scene i of kind DYNAMIC_KINDS[i % 5], drawn from
    default_rng(seed + i) (redrawn, at most 100 times, until the loader accepts it); the paper's arm with its 3 m
    of reach over ``dof`` equal links."""
    _check_dof(dof)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    family = f"dynamic{_dof_tag(dof)}"
    for i in range(count):
        rng = np.random.default_rng(seed + i)
        kind = DYNAMIC_KINDS[i % len(DYNAMIC_KINDS)]
        name = f"{family}-{seed}-{i:03d}-{kind}"
        path = out / f"{name}.toml"
        for _ in range(100):
            obstacles, query = _dynamic_scene(kind, rng, dof)
            data: dict[str, Any] = {
                "name": name, "family": family,
                "description": f"fluidbench {family} family, seed {seed}, scene {i}: {kind}",
                "arm": {"links": _paper_links(dof), "width": WIDTH}, "obstacles": obstacles, "queries": [query],
            }
            try:
                parse_problem(data, source=path)
                break
            except ValueError:
                continue
        else:
            raise RuntimeError(f"{name}: no valid {kind} scene in 100 draws")
        _write(path, data, f"dynamic --count {count} --seed {seed}" + (f" --dof {dof}" if dof != DEFAULT_DOF else ""),
               written, progress)
    return written


def check_shapes(family: str, shapes: tuple[str, ...]) -> tuple[str, ...]:
    """The obstacle kinds of a generated family: "wall" and one or more of "box", "disk", "polygon", in the order of
    SHAPES; other than the default for the mixed family only. ValueError naming the reason otherwise."""
    shapes = tuple(shapes)
    if shapes != tuple(k for k in SHAPES if k in shapes) or shapes[:1] != ("wall",) or len(shapes) < 2:
        raise ValueError(f"shapes must be wall and one or more of box, disk, polygon, in the order {','.join(SHAPES)}; "
                         f"got {','.join(shapes)}")
    if shapes != DEFAULT_SHAPES and family != "mixed":
        raise ValueError(f"shapes are chosen for the mixed family only, not {family!r}")
    return shapes


def generate_family(family: str, count: int, seed: int, out: Path, queries: int = 10,
                    reference: Reference = Reference(), keep_trivial: bool = False,
                    progress: Callable[[str], None] | None = None, dof: int = DEFAULT_DOF,
                    shapes: tuple[str, ...] = DEFAULT_SHAPES) -> list[Path]:
    """Write `count` problem files of a family into out/, one scene each, with random queries drawn until `queries`
    of them are non-trivial and solvable (module doc), labelled by the reference planner. The dynamic family has
    its own fixed queries (:func:`generate_dynamic`). ``dof``: links of the arm (2-7; another dof than 3 names the
    family and its files FAMILY-dofN). ``shapes``: the obstacle kinds the mixed family draws (a wall and one
    bounded kind at least; the default, walls and boxes, draws the committed files)."""
    _check_dof(dof)
    if family == "dynamic":
        return generate_dynamic(count, seed, out, progress, dof)
    if family not in SCENES and family != "mixed":
        raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    shapes = check_shapes(family, shapes)
    out.mkdir(parents=True, exist_ok=True)
    arguments = (f"{family} --count {count} --seed {seed} --queries {queries} --label-iterations {reference.iterations} "
                 f"--label-seeds {reference.seeds}" + (" --keep-trivial" if keep_trivial else "")
                 + (f" --dof {dof}" if dof != DEFAULT_DOF else "")
                 + (f" --shapes {','.join(shapes)}" if shapes != DEFAULT_SHAPES else ""))
    tagged = family_name(family, dof, shapes)
    written: list[Path] = []
    for i in range(count):
        rng = np.random.default_rng(seed + i)
        name = f"{tagged}-{seed}-{i:03d}"
        path = out / f"{name}.toml"
        for _ in range(MAX_SCENE_DRAWS):
            links, obstacles = (_mixed(rng, i % 3, dof, shapes) if family == "mixed" else SCENES[family](rng, dof))
            data: dict[str, Any] = {
                "name": name, "family": tagged,
                "description": f"fluidbench {tagged} family, seed {seed}, scene {i}; random queries that a straight "
                               f"segment does not solve, labelled by og.RRTConnect ({reference.iterations} iterations, "
                               f"witness: the shortest of {reference.seeds} seeds simplified)",
                "arm": {"links": links, "width": WIDTH}, "obstacles": obstacles,
            }
            # the scene validated by the loader (one throw-away random query, as the loader needs a query)
            scene_only = parse_problem({**data, "random_queries": {"count": 1, "seed": seed + i}}, source=path)
            labelled = _labelled_queries(family, scene_only, rng, queries, reference, keep_trivial)
            if labelled is not None:
                break
        else:
            raise RuntimeError(f"{name}: no scene out of {MAX_SCENE_DRAWS} drawn holds {queries} non-trivial "
                               f"solvable queries")
        data["queries"] = labelled
        _write(path, data, arguments, written, progress)
    return written


def _write(path: Path, data: dict[str, Any], arguments: str, written: list[Path],
           progress: Callable[[str], None] | None) -> None:
    """Write one generated problem file (with the command that made it), check that it loads, record it."""
    write_problem(path, data, f"# generated by `fluidbench problems generate {arguments}`\n")
    written.append(path)
    if progress is not None:
        progress(str(path))
