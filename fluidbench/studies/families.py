"""Seeded problem families (`fluidbench problems generate FAMILY`): walls, boxes, narrow.

Each generated file is one scene with explicit random queries labelled `solvable` by a long-budget reference planner
(OMPL RRTConnect, 10 s by default: a query it cannot solve in that time is labelled unsolvable, so the success rates
of the suite are measured on queries known to be solvable). Everything is drawn from numpy's default_rng(seed + i)
for file i, so a (family, seed, count) triple always gives the same files. Lengths in metres, angles in radians.
- walls: 3 random links in [0.6, 1.2] m; one or two walls on random lines, each at a distance from the base between
  link 1's reach + 0.1 m and 90 % of the arm's reach (so link 1 never touches it).
- boxes: the same random arms; 1-4 boxes (sides 0.2-0.6 m, random yaw) placed beyond link 1's reach.
- narrow: the paper's arm between two boxes whose gap is the arm's width + 4-12 cm, across the arm's way up.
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
import tomli_w

from fluidbench.world.problem import Problem, load_problem, parse_problem

FAMILIES = ("walls", "boxes", "narrow", "dynamic")
WIDTH = 0.04


def _arm(rng: np.random.Generator) -> list[float]:
    return [round(float(x), 3) for x in rng.uniform(0.6, 1.2, size=3)]


def _walls(rng: np.random.Generator) -> tuple[list[float], list[dict[str, Any]]]:
    links = _arm(rng)
    obstacles = []
    for _ in range(int(rng.integers(1, 3))):
        angle = float(rng.uniform(-np.pi, np.pi))
        offset = float(rng.uniform(links[0] + 0.1, 0.9 * sum(links)))
        towards = np.array([np.cos(angle), np.sin(angle)])  # from the base towards the wall
        point = offset * towards
        obstacles.append({"type": "wall", "point": [round(float(v), 4) for v in point],
                          "normal": [round(float(v), 6) for v in -towards]})
    return links, obstacles


def _boxes(rng: np.random.Generator) -> tuple[list[float], list[dict[str, Any]]]:
    links = _arm(rng)
    obstacles = []
    for _ in range(int(rng.integers(1, 5))):
        size = rng.uniform(0.2, 0.6, size=2)
        near = links[0] + 0.5 * float(np.hypot(*size)) + 0.05  # link 1 never reaches it
        radius = float(rng.uniform(near, max(near + 0.1, 0.95 * sum(links))))
        angle = float(rng.uniform(-np.pi, np.pi))
        obstacles.append({"type": "box", "center": [round(radius * np.cos(angle), 4), round(radius * np.sin(angle), 4)],
                          "size": [round(float(s), 4) for s in size], "yaw": round(float(rng.uniform(-np.pi, np.pi)), 4)})
    return links, obstacles


def _narrow(rng: np.random.Generator) -> tuple[list[float], list[dict[str, Any]]]:
    links = [1.0, 1.0, 1.0]
    gap = WIDTH + float(rng.uniform(0.04, 0.12))
    height = float(rng.uniform(1.2, 1.8))  # the passage lies across the way up, at this distance from the base
    centre = float(rng.uniform(-0.4, 0.4))
    angle = float(rng.uniform(-0.3, 0.3))
    along = np.array([np.cos(angle), np.sin(angle)])
    mid = height * np.array([-np.sin(angle), np.cos(angle)]) + centre * along
    obstacles = []
    for side in (-1.0, 1.0):
        length = 1.5
        c = mid + side * (gap / 2 + length / 2) * along
        obstacles.append({"type": "box", "center": [round(float(v), 4) for v in c], "size": [length, 0.3],
                          "yaw": round(angle, 4)})
    return links, obstacles


SCENES: dict[str, Callable[[np.random.Generator], tuple[list[float], list[dict[str, Any]]]]] = {
    "walls": _walls, "boxes": _boxes, "narrow": _narrow,
}


def _random_state(problem: Problem, rng: np.random.Generator) -> np.ndarray:
    """A valid configuration drawn uniformly in the bounds (bounded number of draws)."""
    for _ in range(10_000):
        q = rng.uniform(problem.bounds.lower, problem.bounds.upper)
        if problem.scene.is_valid(q):
            return q
    raise RuntimeError(f"{problem.name}: no valid state in 10000 uniform draws")


def label_solvable(problem: Problem, start: np.ndarray, goal: np.ndarray, budget_s: float, seed: int) -> bool:
    """Whether the reference planner (OMPL RRTConnect) solves the query within budget_s seconds."""
    from fluidbench.planning.ompl.planners import OmplPlanner
    from fluidbench.world.problem import Query

    planner = OmplPlanner(planner="og.RRTConnect", params={}, anytime=False, name="reference")
    planner.setup(problem)
    result = planner.solve(Query("label", start, goal), budget_s, seed)
    return bool(result.solved and problem.scene.path_valid(result.path, problem.resolution_rad / 10))


HALF_PI = float(np.pi / 2)
DYNAMIC_KINDS = ("crossing-box", "sliding-wall", "closing-walls", "oscillating-floor", "orbiting-box")


def _round(values: Any, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in values]


def _dynamic_scene(kind: str, rng: np.random.Generator) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """(obstacles with motions, the query) of one moving scene of `kind` (module doc)."""
    up = [HALF_PI] * 3
    query = {"name": "paper", "start": [-HALF_PI] * 3, "goal": up}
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
        return [floor], {"name": "along-x-to-up", "start": [0.0, 0.0, 0.0], "goal": up}
    radius, turn = float(rng.uniform(2.0, 2.5)), float(rng.uniform(10.0, 20.0))
    phase = float(rng.uniform(-np.pi, np.pi))
    angles = phase + np.linspace(0.0, 2.0 * np.pi, 9)
    points = [_round(radius * np.array([np.cos(a), np.sin(a)])) for a in angles]
    box = {"type": "box", "center": points[0], "size": [0.3, 0.3], "yaw": 0.0,
           "motion": {"type": "waypoints", "times": _round(np.linspace(0.0, turn, 9), 3), "points": points}}
    return [box], query


def generate_dynamic(count: int, seed: int, out: Path, progress: Callable[[str], None] | None = None) -> list[Path]:
    """Write `count` moving scenes (module doc) into out/: scene i of kind DYNAMIC_KINDS[i % 5], drawn from
    default_rng(seed + i) (redrawn, at most 100 times, until the loader accepts it)."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for i in range(count):
        rng = np.random.default_rng(seed + i)
        kind = DYNAMIC_KINDS[i % len(DYNAMIC_KINDS)]
        name = f"dynamic-{seed}-{i:03d}-{kind}"
        path = out / f"{name}.toml"
        for _ in range(100):
            obstacles, query = _dynamic_scene(kind, rng)
            data: dict[str, Any] = {
                "name": name, "family": "dynamic",
                "description": f"fluidbench dynamic family, seed {seed}, scene {i}: {kind}",
                "arm": {"links": [1.0, 1.0, 1.0], "width": WIDTH}, "obstacles": obstacles, "queries": [query],
            }
            try:
                parse_problem(data, source=path)
                break
            except ValueError:
                continue
        else:
            raise RuntimeError(f"{name}: no valid {kind} scene in 100 draws")
        _write(path, data, f"dynamic --count {count} --seed {seed}", written, progress)
    return written


def generate_family(family: str, count: int, seed: int, out: Path, queries: int = 10,
                    label_budget_s: float = 10.0, progress: Callable[[str], None] | None = None) -> list[Path]:
    """Write `count` problem files of a family into out/, one scene each, with random queries drawn until
    `queries` of them are solvable (at most 3 x `queries` drawn; the unsolvable ones are kept, labelled false).
    The dynamic family has its own fixed queries (:func:`generate_dynamic`)."""
    if family == "dynamic":
        return generate_dynamic(count, seed, out, progress)
    if family not in SCENES:
        raise ValueError(f"unknown family {family!r} (known: {', '.join(FAMILIES)})")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for i in range(count):
        rng = np.random.default_rng(seed + i)
        links, obstacles = SCENES[family](rng)
        name = f"{family}-{seed}-{i:03d}"
        path = out / f"{name}.toml"
        data: dict[str, Any] = {
            "name": name, "family": family,
            "description": f"fluidbench {family} family, seed {seed}, scene {i}; queries labelled solvable by "
                           f"og.RRTConnect within {label_budget_s:g} s",
            "arm": {"links": links, "width": WIDTH}, "obstacles": obstacles,
        }
        # the scene validated by the loader (one throw-away random query, as the loader needs a query)
        scene_only = parse_problem({**data, "random_queries": {"count": 1, "seed": seed + i}}, source=path)
        labelled: list[dict[str, Any]] = []
        while sum(q["solvable"] for q in labelled) < queries and len(labelled) < 3 * queries:
            start, goal = _random_state(scene_only, rng), _random_state(scene_only, rng)
            labelled.append({"name": f"random-{len(labelled):03d}", "start": [float(v) for v in start],
                             "goal": [float(v) for v in goal],
                             "solvable": label_solvable(scene_only, start, goal, label_budget_s, seed + i)})
        data["queries"] = labelled
        _write(path, data, f"{family} --count {count} --seed {seed}", written, progress)
    return written


def _write(path: Path, data: dict[str, Any], arguments: str, written: list[Path],
           progress: Callable[[str], None] | None) -> None:
    """Write one generated problem file (with the command that made it), check that it loads, record it."""
    path.write_text(f"# generated by `fluidbench problems generate {arguments}`\n" + tomli_w.dumps(data),
                    encoding="utf-8")
    load_problem(path)  # what we wrote must load
    written.append(path)
    if progress is not None:
        progress(str(path))
