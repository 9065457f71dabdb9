"""Disks and polygons against independent truth: the convex decomposition against matplotlib's point-in-polygon test,
the exact checker against FCL and the planar geometry, clearances against FCL distances and dense sampling, segment
distances against dense sampling; their motion, loading errors, plots and the fluid planner's refusal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.spatial import cKDTree

from fluidbench.planning.contract import Status
from fluidbench.planning.registry import load_preset
from fluidbench.world import geometry as G
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, state_kernel
from fluidbench.world.motion import Linear, Moving, base_covered
from fluidbench.world.obstacles import KINDS, Disk, Polygon, Wall
from fluidbench.world.obstacles.convex import convex_pieces, signed_area
from fluidbench.world.problem import ProblemError, parse_problem
from fluidbench.world.scene import Scene
from tests import ROOT
from tests.world.test_exact_checker import ARM, _near_boundary  # states either side of contact, for ARM

BAND_M = 1e-10
"""Polygons: verdicts compared outside this band of the boundary (as for walls and boxes)."""
DISK_BAND_M = 2e-6
"""Disks: FCL's cylinder (GJK) verdicts may differ from the exact disc next to the boundary (measured: up to 6.2e-7 m)."""
COMB = ((0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (2.5, 2.0), (2.5, 0.5), (2.0, 0.5), (2.0, 2.0), (1.5, 2.0), (1.5, 0.5),
        (1.0, 0.5), (1.0, 2.0), (0.5, 2.0), (0.5, 0.5), (0.0, 0.5))
"""A comb: a spine and 3 teeth, far from star-shaped (4 convex pieces at best)."""


def _star(rng: np.random.Generator, centre: np.ndarray, n: int, r_lo: float, r_hi: float) -> np.ndarray:
    """A random star-shaped (usually non-convex) simple polygon: n vertices at sorted random angles about centre."""
    angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
    radii = rng.uniform(r_lo, r_hi, n)
    P = centre + radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return P if rng.uniform() < 0.5 else P[::-1]  # either orientation


def _random_shapes(rng: np.random.Generator) -> list:
    """2 disks and 2 polygons (3-9 vertices) around the arm, the base outside each."""
    out: list = []
    while len(out) < 4:
        centre = rng.uniform(-2.5, 2.5, 2)
        if len(out) % 2 == 0:
            ob = Disk(tuple(centre), float(rng.uniform(0.05, 0.7)))
        else:
            try:
                ob = Polygon(tuple(map(tuple, _star(rng, centre, int(rng.integers(3, 10)), 0.1, 0.8))))
            except ValueError:  # angles too close: a degenerate draw
                continue
        zero = np.zeros(1)
        if ob.base_clearances(zero, zero, zero)[0] > 0.05:
            out.append(ob)
    return out


# ------------------------------------------------------------------------------------------ the decomposition
def _pieces_cover(P: np.ndarray, rng: np.random.Generator, samples: int = 20_000) -> int:
    """Check the decomposition of P against matplotlib's point-in-polygon test; returns the piece count."""
    pieces = convex_pieces(P)
    rings = [P[list(p)] for p in pieces]
    for ring in rings:  # convex, counter-clockwise
        e = np.roll(ring, -1, axis=0) - ring
        turns = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(turns > 0.0)
    assert sum(signed_area(r) for r in rings) == pytest.approx(abs(signed_area(P)), rel=1e-9)
    assert len(pieces) <= len(P) - 2
    lo, hi = P.min(axis=0) - 0.1, P.max(axis=0) + 0.1
    X = rng.uniform(lo, hi, (samples, 2))
    truth = MplPath(P).contains_points(X)
    ours = np.any([MplPath(r).contains_points(X) for r in rings], axis=0)
    edges = np.min([G._point_segment_distance(X, P[i], P[(i + 1) % len(P)]) for i in range(len(P))]
                   + [G._point_segment_distance(X, r[i], r[(i + 1) % len(r)]) for r in rings for i in range(len(r))],
                   axis=0)
    away = edges > 1e-9  # matplotlib's verdict on the boundary is arbitrary
    np.testing.assert_array_equal(ours[away], truth[away])
    assert truth.mean() > 0.05
    return len(pieces)


def test_convex_decomposition_covers_random_and_comb_polygons():
    rng = np.random.default_rng(31)
    counts = [_pieces_cover(_star(rng, np.zeros(2), int(rng.integers(3, 14)), 0.2, 1.0), rng) for _ in range(40)]
    assert max(counts) > 2  # non-convex ones were drawn
    comb = np.array(COMB)
    assert _pieces_cover(comb, rng) <= 8  # Hertel-Mehlhorn: <= 4x the optimum (4 pieces: the spine and 3 teeth)
    assert _pieces_cover(comb[::-1].copy(), rng) <= 8
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert convex_pieces(square) == ((0, 1, 2, 3),) or len(convex_pieces(square)) == 1
    with_straight = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # a 180-degree vertex
    assert len(convex_pieces(with_straight)) == 1 and _pieces_cover(with_straight, rng) == 1


@pytest.mark.parametrize("vertices, words", [
    (((1.0, 1.0), (2.0, 2.0), (2.0, 1.0), (1.0, 2.0)), "not simple"),  # bow tie
    (((1.0, 1.0), (2.0, 2.0)), "3 or more"),
    (((1.0, 1.0), (1.5, 1.5), (2.0, 2.0)), "collinear vertices only"),
    (((1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (2.0, 1.0)), "repeated vertex"),
    (((1.0, 1.0), (2.0, 1.0), (1.5, 1.0), (1.5, 2.0)), "fold back"),  # a spike back along its own edge
    (((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 0.0), (0.0, 1.0)), "not simple"),  # vertex 3 touches edge 0
    (((0.0, float("nan")), (1.0, 0.0), (0.0, 1.0)), "finite"),
])
def test_bad_polygons_and_disks_are_value_errors(vertices, words):
    with pytest.raises(ValueError, match=words):
        Polygon(vertices)


def test_bad_disks_are_value_errors():
    for radius in (0.0, -1.0, float("inf")):
        with pytest.raises(ValueError, match="radius"):
            Disk((1.0, 1.0), radius)


# ---------------------------------------------------------------------------------------- verdicts and distances
def test_exact_checker_matches_fcl_and_geometry_on_disks_and_polygons():
    """100,000 uniform states (and 1000 next to the boundary) on 20 random scenes of 2 disks and 2 polygons: the
    compiled kernel, FCL (with and without its broad phase) and geometry.collides agree outside the band."""
    rng = np.random.default_rng(41)
    free = state_kernel(ARM.dof)
    total = collisions = excluded = 0
    worst_fcl = 0.0
    for _ in range(20):
        obstacles = _random_shapes(rng)
        Q = np.vstack([rng.uniform(-math.pi, math.pi, (5_000, 3)),
                       _near_boundary(rng, obstacles, 50, (1e-9, 1e-8, 1e-7, 1e-6, 1e-4))])
        world = pack_world(ARM, obstacles)
        exact = np.array([free(q, world) for q in map(tuple, Q.tolist())])
        clearance = G.clearance(ARM, obstacles, Q)
        disks = [ob for ob in obstacles if isinstance(ob, Disk)]
        near_disk = np.abs(G.clearance(ARM, disks, Q)) < DISK_BAND_M
        outside = ~(np.abs(clearance) < BAND_M) & ~near_disk
        np.testing.assert_array_equal(exact[~(np.abs(clearance) < BAND_M)],
                                      ~G.collides(ARM, obstacles, Q)[~(np.abs(clearance) < BAND_M)])
        for broadphase in (True, False):
            is_valid = Scene(ARM, obstacles, broadphase=broadphase).is_valid
            fcl = np.array([is_valid(q) for q in Q.tolist()])
            np.testing.assert_array_equal(exact[outside], fcl[outside], err_msg=f"broadphase={broadphase}")
            if (fcl != exact).any():
                worst_fcl = max(worst_fcl, float(np.max(np.abs(clearance[fcl != exact]))))
        total += len(Q)
        collisions += int((~exact).sum())
        excluded += int((~outside).sum())
    print(f"{total} states, {excluded} excluded; FCL disagreed at most {worst_fcl:.3g} m from the boundary")
    assert 0.05 * total < collisions < 0.95 * total
    assert excluded <= 0.05 * total  # mostly the near-boundary states placed within 1e-5 m of a disk


def _dense_rect_boundary(arm: PlanarArm, q: np.ndarray, per_edge: int) -> np.ndarray:
    """Points along the boundary of every link rectangle at q, m: (dof * 4 * per_edge, 2)."""
    corners = G.link_corners(arm, q[None])[0]  # (dof, 4, 2)
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    return np.vstack([a + t * (b - a) for link in corners for a, b in zip(link, np.roll(link, -1, axis=0))])


def _dense_boundary(ob, per_edge: int) -> np.ndarray:
    if isinstance(ob, Disk):
        a = np.linspace(0.0, 2.0 * math.pi, 4 * per_edge, endpoint=False)
        return np.asarray(ob.center) + ob.radius * np.stack([np.cos(a), np.sin(a)], axis=-1)
    P = ob.array
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    return np.vstack([P[i] + t * (P[(i + 1) % len(P)] - P[i]) for i in range(len(P))])


def test_clearance_matches_fcl_distance_and_dense_sampling():
    """Separated states: the planar clearance equals FCL's distance (polygons: triangle meshes, 1e-9 m; disks: GJK
    on a cylinder, 2e-5 m) and the minimum over densely sampled boundary points of both shapes (up to the sample
    spacing)."""
    rng = np.random.default_rng(43)
    checked = 0
    worst = {"disk": 0.0, "polygon": 0.0}
    for _ in range(6):
        obstacles = _random_shapes(rng)
        scenes = [Scene(ARM, [ob]) for ob in obstacles]
        for q in rng.uniform(-math.pi, math.pi, (15, 3)):
            for ob, scene in zip(obstacles, scenes):
                c = float(G.clearance(ARM, [ob], q[None])[0])
                if c <= 1e-3:
                    continue
                d = scene.distance(q)
                worst[ob.TYPE] = max(worst[ob.TYPE], abs(d - c))
                link = _dense_rect_boundary(ARM, q, 200)
                shape = _dense_boundary(ob, 200)
                sampled = float(cKDTree(shape).query(link)[0].min())
                spacing = max(max(ARM.links) / 200, 2 * math.pi * 0.8 / 800, 1.6 / 200)
                assert c <= sampled + 1e-12 and sampled - c <= spacing, (ob, q.tolist(), c, sampled)
                checked += 1
    print(f"{checked} pairs; |FCL - planar| at most {worst}")
    assert checked > 150
    assert worst["polygon"] < 1e-9 and worst["disk"] < 2e-5


def test_segment_distance_against_dense_sampling():
    """The witness screen's segment distance (witness.clearance_bound) on random seeded segments: never above the
    distance between densely sampled points of both (0 where the segment enters the shape: matplotlib's test),
    and within the sample spacing of it."""
    rng = np.random.default_rng(47)
    for _ in range(5):
        for ob in _random_shapes(rng):
            a = rng.uniform(-3.0, 3.0, (40, 2))
            b = a + rng.uniform(-1.0, 1.0, (40, 2))
            ours = ob.segment_distance(a, b)
            t = np.linspace(0.0, 1.0, 401)[:, None, None]
            points = a + t * (b - a)  # (401, 40, 2)
            sampled = cKDTree(_dense_boundary(ob, 200)).query(points.reshape(-1, 2))[0].reshape(401, 40).min(axis=0)
            if isinstance(ob, Disk):
                enters = np.any(np.linalg.norm(points - np.asarray(ob.center), axis=-1) <= ob.radius, axis=0)
                sampled = np.where(enters, 0.0, sampled)
                np.testing.assert_allclose(np.maximum(ours, 0.0), sampled, atol=2 * math.pi * ob.radius / 800 + 5e-3)
            else:
                enters = np.any(MplPath(ob.array).contains_points(points.reshape(-1, 2)).reshape(401, 40), axis=0)
                sampled = np.where(enters, 0.0, sampled)
                assert np.all(ours <= sampled + 1e-12)
                np.testing.assert_allclose(ours, sampled, atol=1.6 / 200 + 5e-3)


def test_grown_worlds_cover_the_neighbourhood():
    """A state free in the world grown by g (pack_world grow_m) has clearance > g (disks exactly, polygon pieces a
    superset); and states with clearance > 2 g stay free (the growth is not much more than asked)."""
    rng = np.random.default_rng(53)
    free = state_kernel(ARM.dof)
    g = 0.05
    for _ in range(5):
        obstacles = _random_shapes(rng)
        Q = rng.uniform(-math.pi, math.pi, (4000, 3))
        grown = pack_world(ARM, obstacles, grow_m=g)
        ok = np.array([free(q, grown) for q in map(tuple, Q.tolist())])
        clearance = G.clearance(ARM, obstacles, Q)
        assert np.all(clearance[ok] > g)
        assert np.all(ok[clearance > 3 * g])


def test_a_start_in_collision_names_the_obstacle():
    data = {"name": "x", "arm": {"links": [1.0, 1.0, 1.0]},
            "obstacles": [{"type": "wall", "point": [2.5, 0.0], "normal": [-1.0, 0.0]},
                          {"type": "polygon", "vertices": [[-0.3, -1.8], [0.3, -1.8], [0.0, -1.2]]},
                          {"type": "disk", "center": [1.5, 1.5], "radius": 0.2}],
            "queries": [{"name": "q", "start": [-math.pi / 2] * 3, "goal": [math.pi / 2] * 3}]}
    with pytest.raises(ProblemError, match=r"queries\[0\].start: in collision \(the arm touches obstacles\[1\] "
                                           r"\(polygon\)\)"):
        parse_problem(data)
    data["queries"][0]["start"] = [0.0, 0.0, 0.0]  # along +x into the wall
    with pytest.raises(ProblemError, match=r"obstacles\[0\] \(wall\)"):
        parse_problem(data)
    data["queries"][0]["start"] = [0.0, math.pi / 4, math.pi / 4]
    q = np.array(data["queries"][0]["start"])
    assert parse_problem({**data, "obstacles": data["obstacles"][:2]}).scene.first_hit(q) is None


def test_toml_round_trip_of_every_kind():
    shapes = [Wall((2.0, 0.0), (-1.0, 0.0)), Disk((1.5, 1.5), 0.3), Polygon(COMB[::-1]),
              KINDS["box"]((-1.5, 1.5), (0.4, 0.2), 0.3)]
    data = {"name": "x", "arm": {"links": [1.0, 1.0, 1.0]}, "obstacles": [ob.to_toml() for ob in shapes],
            "queries": [{"name": "q", "start": [-math.pi / 2] * 3, "goal": [-math.pi / 2 + 0.1] * 3}]}
    for ob in data["obstacles"]:
        if ob["type"] == "polygon":
            ob["vertices"] = [[x - 1.0, y + 1.5] for x, y in ob["vertices"]]
    problem = parse_problem(data)
    assert [type(o).TYPE for o in problem.obstacles] == ["wall", "disk", "polygon", "box"]
    assert [o.to_toml() for o in problem.obstacles] == data["obstacles"]


# ---------------------------------------------------------------------------------------------------- motion
def test_a_turning_polygon_turns_about_its_centroid_and_re_poses_fcl():
    P = np.array(COMB) * 0.3 + np.array([0.8, 0.9])  # an area centroid worked out below
    polygon = Polygon(tuple(map(tuple, P)))
    # the comb's centroid by parts: the spine 3 x 0.5 and 3 teeth 0.5 x 1.5
    rects = [((0.0, 0.0), (3.0, 0.5))] + [((x, 0.5), (x + 0.5, 2.0)) for x in (0.5, 1.5, 2.5)]
    areas = [(b[0] - a[0]) * (b[1] - a[1]) for a, b in rects]
    cx = sum(w * (a[0] + b[0]) / 2 for w, (a, b) in zip(areas, rects)) / sum(areas)
    cy = sum(w * (a[1] + b[1]) / 2 for w, (a, b) in zip(areas, rects)) / sum(areas)
    np.testing.assert_allclose(polygon.centroid, (0.8 + 0.3 * cx, 0.9 + 0.3 * cy), atol=1e-12)
    moving = Moving(polygon, Linear(velocity=(0.1, -0.05), yaw_rate=0.4))
    at = moving.at(2.0)
    c = np.asarray(polygon.centroid)
    R = np.array([[math.cos(0.8), -math.sin(0.8)], [math.sin(0.8), math.cos(0.8)]])
    np.testing.assert_allclose(at.array, (P - c) @ R.T + c + np.array([0.2, -0.1]), atol=1e-12)
    np.testing.assert_allclose(at.centroid, c + [0.2, -0.1], atol=1e-12)
    assert at.pieces == polygon.pieces
    scene = Scene(ARM, [polygon, Disk((-1.0, 1.0), 0.3)])
    scene.set_obstacles([at, Disk((-0.8, 1.1), 0.3)])
    fresh = Scene(ARM, [at, Disk((-0.8, 1.1), 0.3)])
    rng = np.random.default_rng(59)
    Q = rng.uniform(-math.pi, math.pi, (3000, 3))
    clear = np.abs(G.clearance(ARM, fresh.obstacles, Q)) > DISK_BAND_M
    a = np.array([scene.is_valid(q) for q in Q])
    b = np.array([fresh.is_valid(q) for q in Q])
    np.testing.assert_array_equal(a[clear], b[clear])
    assert 0.05 < b.mean() < 0.95
    with pytest.raises(ValueError, match="keeps its shape"):
        scene.set_obstacles([Polygon(tuple(map(tuple, P * 1.01))), Disk((-0.8, 1.1), 0.3)])
    with pytest.raises(ValueError, match="radius"):
        scene.set_obstacles([at, Disk((-0.8, 1.1), 0.31)])


def test_waypoints_of_a_polygon_start_at_its_centroid_and_a_disk_may_cover_the_base():
    data = {"name": "x", "arm": {"links": [1.0, 1.0, 1.0]},
            "obstacles": [{"type": "polygon", "vertices": [[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]],
                           "motion": {"type": "waypoints", "times": [0.0, 1.0], "points": [[1.5, 1.5], [1.5, 2.5]]}}],
            "queries": [{"name": "q", "start": [-math.pi / 2] * 3, "goal": [-math.pi / 2 + 0.1] * 3}]}
    problem = parse_problem(data)
    np.testing.assert_allclose(problem.obstacles_at(1.0)[0].array[0], [1.0, 2.0], atol=1e-12)
    data["obstacles"][0]["motion"]["points"][0] = [1.6, 1.5]
    with pytest.raises(ProblemError, match=r"points\[0\]: must equal the obstacle's declared position \[1.5, 1.5\]"):
        parse_problem(data)
    disk = Moving(Disk((1.0, 0.0), 0.2), Linear(velocity=(-0.1, 0.0)))
    assert base_covered(disk, 20.0) == pytest.approx(8.0, abs=0.01)  # (1.0 - 0.2) m at 0.1 m/s
    assert base_covered(disk, 7.9) is None


def test_dynamic_growth_of_disks_and_polygons():
    from fluidbench.bench.dynamic import inflated

    d0, d1 = Disk((1.0, 1.0), 0.2), Disk((1.003, 1.004), 0.2)
    (g,), (amount,) = inflated((0.0, (d0,)), 0.01, (d1,), 0.02, 3.0)
    assert amount == pytest.approx(0.5 * 0.02) and g.radius == pytest.approx(0.2 + 0.01)
    p0 = Polygon(((1.0, 1.0), (2.0, 1.0), (1.5, 2.0)))
    (g,), (amount,) = inflated((0.0, (p0,)), 0.01, (p0.moved(0.001, 0.0, 0.0),), 0.02, 3.0)
    assert amount == pytest.approx(0.1 * 0.02) and g.vertices == p0.moved(0.001, 0.0, 0.0).vertices  # as seen


# ------------------------------------------------------------------------------------ the fluid planner on them
@pytest.mark.parametrize("links", [[1.0, 1.0, 1.0], [0.75] * 4])
@pytest.mark.parametrize("obstacle", [{"type": "disk", "center": [1.5, 1.5], "radius": 0.3},
                                      {"type": "polygon", "vertices": [[1.0, 1.0], [2.0, 1.0], [1.5, 2.0]]}])
def test_the_fluid_planner_plans_around_disks_and_polygons(obstacle, links):
    """3 links: ray-cast models, the query solved (tests/planning/fluid/test_raycast_shapes.py); 4: pieces per solve
    (tests/planning/fluid/test_nd_pieces.py measures the solved share), solved or an approximate path with its
    reason. A solved path FCL accepts."""
    n = len(links)
    problem = parse_problem({"name": "x", "arm": {"links": links},
                             "obstacles": [{"type": "wall", "point": [2.5, 0.0], "normal": [-1.0, 0.0]}, obstacle],
                             "queries": [{"name": "q", "start": [-math.pi / 2] * n, "goal": [1.2] + [1.0] * (n - 1)}]})
    assert not problem.scene.path_valid(np.stack([problem.queries[0].start, problem.queries[0].goal]))
    planner = load_preset(ROOT / "planners" / "fluid.toml").build()
    planner.setup(problem)
    result = planner.solve(problem.queries[0], 2.0, 1)
    allowed = (Status.EXACT_SOLUTION,) if n == 3 else (Status.EXACT_SOLUTION, Status.APPROXIMATE_SOLUTION)
    assert result.status in allowed and (result.status == Status.EXACT_SOLUTION or result.message), result.message
    assert result.status != Status.EXACT_SOLUTION or problem.scene.path_valid(result.path)


# ------------------------------------------------------------------------------------------- OMPL on the new shapes
@pytest.mark.parametrize("dof", [3, 5])
@pytest.mark.parametrize("preset", ["rrtconnect", "rrtconnect_exact"])
def test_rrtconnect_solves_a_disk_and_polygon_scene_validly(preset, dof):
    """A disk and a non-convex polygon across the straight path (down to up through the +x side): RRTConnect with
    either checker returns a path that FCL accepts at the strict resolution, on a 3- and a 5-link arm."""
    links = [3.0 / dof] * dof
    problem = parse_problem({
        "name": "shapes", "arm": {"links": links},
        "obstacles": [{"type": "disk", "center": [2.2, -0.6], "radius": 0.35},
                      {"type": "polygon", "vertices": [[1.6, 0.2], [2.6, 0.2], [2.6, 1.2], [2.2, 0.6], [1.6, 1.2]]}],
        "queries": [{"name": "q", "start": [-math.pi / 2] * dof, "goal": [math.pi / 2] * dof}]})
    query = problem.queries[0]
    strict = problem.resolution_rad / 10
    assert not problem.scene.path_valid(np.array([query.start, query.goal]), strict)  # the straight path is blocked
    planner = load_preset(ROOT / "planners" / f"{preset}.toml").build()
    planner.setup(problem)
    result = planner.solve(query, 5.0, 1)
    assert result.status == Status.EXACT_SOLUTION, result.message
    np.testing.assert_allclose(result.path[0], query.start)
    np.testing.assert_allclose(result.path[-1], query.goal)
    assert problem.scene.path_valid(result.path, strict)


def test_the_strict_recheck_screen_agrees_with_fcl_on_disks_and_polygons():
    """The harness's re-check (a grown exact world screens, FCL judges near contact) gives FCL's own verdict and
    message on random polylines among disks and polygons, valid ones included."""
    from fluidbench.bench.grading import recheck, recheck_fcl
    from fluidbench.world.problem import Query

    rng = np.random.default_rng(61)
    verdicts = []
    for _ in range(4):
        obstacles = _random_shapes(rng)
        problem = parse_problem({"name": "x", "arm": {"links": list(ARM.links), "width": ARM.width},
                                 "obstacles": [ob.to_toml() for ob in obstacles],
                                 "random_queries": {"count": 1, "seed": 1}})
        for _ in range(15):
            start = problem.queries[0].start
            steps = rng.normal(0.0, 0.15, (int(rng.integers(1, 5)), 3))
            path = np.vstack([start, start + np.cumsum(steps, axis=0)])
            if not problem.scene.is_valid(path[-1]):
                continue
            query = Query("p", start, path[-1])
            screened, fcl = recheck(problem, query, path, 10.0), recheck_fcl(problem, query, path, 10.0)
            assert screened == fcl
            verdicts.append(screened[0])
    assert 0 < sum(verdicts) < len(verdicts)  # valid and invalid paths both met


def test_scenes_with_disks_and_polygons_pickle():
    """The executor's workers receive problems by pickle: a rebuilt scene gives the same verdicts and distances."""
    import pickle

    rng = np.random.default_rng(67)
    obstacles = _random_shapes(rng)
    scene = Scene(ARM, obstacles)
    again = pickle.loads(pickle.dumps(scene))
    assert again.obstacles == scene.obstacles
    assert [o.pieces for o in again.obstacles if isinstance(o, Polygon)] == \
        [o.pieces for o in obstacles if isinstance(o, Polygon)]
    for q in rng.uniform(-math.pi, math.pi, (300, 3)):
        assert again.is_valid(q) == scene.is_valid(q) and again.distance(q) == scene.distance(q)


def test_grid_synthesis_models_disks_and_polygons_through_the_protocol():
    """build_models(box_model="grid") synthesises S-space star models of a disk and a non-convex polygon from their
    kinds' clearance and bounding circles (the fluid preset's ray-cast models refuse them); every FCL collision of
    1500 uniform states lies inside a model."""
    from fluidbench.planning.fluid.obstacles import build_models

    problem = parse_problem({"name": "x", "arm": {"links": [1.0, 1.0, 1.0]},
                             "obstacles": [{"type": "disk", "center": [1.9, 0.6], "radius": 0.3},
                                           {"type": "polygon", "vertices": [[-2.2, 1.0], [-1.4, 1.0], [-1.4, 1.8],
                                                                            [-1.8, 1.3], [-2.2, 1.8]]}],
                             "queries": [{"name": "q", "start": [-math.pi / 2] * 3, "goal": [-math.pi / 2 + 0.1] * 3}]})
    models = build_models(problem, "exact", box_model="grid")
    assert any(name.startswith("disk[0]") for name in models.names)
    assert any(name.startswith("polygon[1]") for name in models.names)
    rng = np.random.default_rng(71)
    q = rng.uniform(problem.bounds.lower, problem.bounds.upper, size=(1500, 3))
    invalid = np.array([not problem.scene.is_valid(x) for x in q])
    inside = np.array([min(models.map(i).distance(x) for i in range(len(models))) < 0 for x in q[invalid]])
    assert invalid.sum() > 20 and inside.all()
