"""Disks and polygons in the ray-cast models of the 3-link fluid planner (fluid.linkset's disk and convex-piece
clearances, fluid.raycast's parts): the link clearance against the planar geometry (fluidbench.world.geometry, the
numpy truth tests/world/test_shapes.py tests against FCL) and against FCL itself on random seeded configurations, its
gradient against central differences, and the planner end to end on a disk scene and a polygon scene (every path
passing the harness's strict re-check)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fluidbench.bench.grading import recheck
from fluidbench.planning.contract import Status
from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.linkset import CONVEX, DISK, TABLE_ROWS, link_gap
from fluidbench.planning.fluid.obstacles import build_models
from fluidbench.planning.fluid.raycast import RayOptions, _table_block, convex_parts
from fluidbench.planning.registry import load_preset
from fluidbench.world.geometry import convex_clearance, disk_clearance
from fluidbench.world.obstacles import Disk, Polygon
from fluidbench.world.problem import Query, parse_problem
from fluidbench.world.scene import Scene
from tests import ROOT

MARGIN = 0.005
L_SHAPE = ((1.0, 0.8), (2.0, 0.8), (2.0, 1.8), (1.6, 1.8), (1.6, 1.2), (1.0, 1.2))
"""A non-convex L (2 convex pieces), clockwise-free: counter-clockwise as written."""
SHAPES = {
    "disk": Disk((1.5, 1.2), 0.3),
    "disk-link1": Disk((0.7, -0.6), 0.2),  # link 1 (1 m) reaches it: a slab of theta_1
    "triangle": Polygon(((1.0, 1.0), (2.0, 1.0), (1.5, 2.0))),
    "L": Polygon(L_SHAPE),
    "L-clockwise": Polygon(tuple(reversed(L_SHAPE))),
}


def _arm():
    return parse_problem({"name": "a", "arm": {"links": [1.0, 0.9, 0.8]},
                          "queries": [{"name": "q", "start": [0.0] * 3, "goal": [0.1] * 3}]}).arm


def _truth(arm, part, Q: np.ndarray) -> np.ndarray:
    """The planar geometry's signed clearance of each link from one convex part, m (..., dof)."""
    if isinstance(part, Disk):
        return disk_clearance(arm, part.center, part.radius, Q)
    return convex_clearance(arm, part, Q)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_link_gap_of_a_disk_or_convex_piece_is_the_exact_clearance_and_its_gradient(name):
    """link_gap of links 1-3 (one table block per convex part) equals the planar geometry's least link clearance minus
    the margin to 1e-9 m where it is exact (a far part's bounding-circle bound may stand in below it), on random
    seeded configurations chosen meeting, near and far by the truth; its gradient matches central differences."""
    arm = _arm()
    rng = np.random.default_rng(11)
    draws = rng.uniform(-np.pi, np.pi, size=(20000, 3))
    grad, other = np.zeros(3), np.zeros(3)
    parts = convex_parts(SHAPES[name])
    assert len(parts) == len(SHAPES[name].rings) if isinstance(SHAPES[name], Polygon) else 1
    for _, part in parts:
        block = _table_block(arm, part, 1, 3, MARGIN, RayOptions())
        kind = DISK if isinstance(part, Disk) else CONVEX
        assert int(block[1, 0]) == kind and block.shape[0] == TABLE_ROWS + (0 if kind == DISK else len(part))
        truth = _truth(arm, part, draws).min(axis=1) - MARGIN
        chosen = np.concatenate([np.flatnonzero(truth < -MARGIN)[:80], np.flatnonzero(np.abs(truth) < 0.1)[:200],
                                 np.flatnonzero(truth >= 0.1)[:60]])
        assert (truth[chosen] < 0).sum() >= 50 and (truth[chosen] >= 0.1).sum() >= 50
        exact = 0
        for q, expected in zip(draws[chosen], truth[chosen]):
            value = link_gap(q, block, 0, grad)
            if expected < 0.1 or kind == DISK:
                assert value == pytest.approx(expected, abs=1e-9), (name, q)
                exact += 1
                if expected > 1e-3:  # apart: the gradient exists
                    fd = np.array([(link_gap(q + 1e-7 * e, block, 0, other) - link_gap(q - 1e-7 * e, block, 0, other))
                                   / 2e-7 for e in np.eye(3)])
                    np.testing.assert_allclose(grad, fd, atol=1e-5)
            else:
                assert value <= expected + 1e-9
        assert exact > 200


@pytest.mark.parametrize("name", ["disk", "L", "L-clockwise"])
def test_link_gap_agrees_with_fcl_on_collision(name):
    """With no margin, link_gap over the parts is negative exactly where FCL finds the arm in collision (outside a
    2e-6 m band of contact, where FCL's cylinder may differ: tests/world/test_shapes.py)."""
    arm = _arm()
    obstacle = SHAPES[name]
    scene = Scene(arm, [obstacle])
    blocks = [_table_block(arm, part, 1, 3, 0.0, RayOptions()) for _, part in convex_parts(obstacle)]
    rng = np.random.default_rng(3)
    g = np.zeros(3)
    hits = compared = 0
    for q in rng.uniform(-np.pi, np.pi, size=(4000, 3)):
        gap = min(link_gap(q, block, 0, g) for block in blocks)
        if abs(gap) < 2e-6:
            continue
        assert (gap < 0.0) == (not scene.is_valid(q)), (name, q, gap)
        hits += gap < 0.0
        compared += 1
    assert hits > 100 and compared - hits > 1000


def _scene(obstacle: dict) -> dict:
    return {"name": "shapes", "arm": {"links": [1.0, 1.0, 1.0]},
            "obstacles": [{"type": "wall", "point": [2.5, 0.0], "normal": [-1.0, 0.0]}, obstacle],
            "queries": [{"name": "around", "start": [-math.pi / 2] * 3, "goal": [1.2, 1.0, 1.0]}]}


@pytest.mark.parametrize("obstacle", [
    {"type": "disk", "center": [1.5, 1.2], "radius": 0.3},
    {"type": "polygon", "vertices": [list(v) for v in L_SHAPE]},
], ids=["disk", "polygon"])
def test_the_fluid_planner_solves_a_disk_and_a_polygon_scene_with_valid_paths(obstacle):
    """The `fluid` preset models the disk (or each convex piece of the L) with ray-cast pieces and solves the file's
    query and 12 seeded random ones whose straight segment the shape itself blocks (FCL), each path passing the
    harness's strict re-check (FCL at a tenth of the resolution)."""
    problem = parse_problem(_scene(obstacle))
    planner = load_preset(ROOT / "planners" / "fluid.toml").build()
    planner.setup(problem)
    names = planner.models.names
    assert any(n.startswith(f"{obstacle['type']}[1]") for n in names)
    if obstacle["type"] == "polygon":
        assert any("piece 1/2 link" in n for n in names) and any("piece 2/2 link" in n for n in names)
    assert (planner.models.kinds == maps.RAY_LINK).sum() > 0
    shape_alone = Scene(problem.arm, [problem.obstacles[1]])
    rng = np.random.default_rng(0)
    queries = list(problem.queries)
    while len(queries) < 13:
        a, b = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-np.pi, np.pi, 3)
        if problem.scene.is_valid(a) and problem.scene.is_valid(b) and not shape_alone.path_valid(np.stack([a, b])):
            queries.append(Query(f"random-{len(queries)}", a, b))
    for query in queries:
        result = planner.solve(query, 1.0, 1)
        assert result.status == Status.EXACT_SOLUTION, (query.name, result.message)
        ok, why = recheck(problem, query, result.path, 10.0)
        assert ok, (query.name, why)


def test_the_paper_model_refuses_a_disk_with_a_reason():
    problem = parse_problem(_scene({"type": "disk", "center": [1.5, 1.2], "radius": 0.3}))
    with pytest.raises(ValueError, match=r"obstacles\[1\] is a disk: the paper has no disk model"):
        build_models(problem, "paper")
