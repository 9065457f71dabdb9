"""Ray-cast obstacle models (fluid.raycast, fluid.linkset, maps.RAY_LINK / maps.SLAB) against independent truth:
FCL on >= 10 000 uniform states per scene (boxes, walls, disks, polygons) (every collision inside a model, little free space inside), the exact
rectangle clearance of fluidbench.world.geometry, finite differences of the radius and of the map, and link 1's slab
endpoints."""

import numpy as np
import pytest

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.linkset import TABLE_ROWS, link_gap, ray_rho
from fluidbench.planning.fluid.obstacles import build_models
from fluidbench.planning.fluid.raycast import (
    _DIRS,
    RayOptions,
    _gaps,
    _max_rho,
    _row_gaps,
    _table_block,
    link1_intervals,
    obstacle_pieces,
)
from fluidbench.planning.fluid.superposition import model_distances
from fluidbench.world.geometry import box_clearance, wall_clearance
from fluidbench.world.problem import load_problem, parse_problem
from fluidbench.world.scene import Box, Wall
from tests import ROOT

MARGIN = 0.005


def _problem(obstacles: str, links: str = "[1.0, 1.0, 1.0]", start: float = -1.5):
    import tomllib

    text = (f'name = "t"\n[arm]\nlinks = {links}\n{obstacles}\n[[queries]]\nname = "q"\n'
            f'start = [{start}, {start}, {start}]\ngoal = [{start + 0.1}, {start}, {start}]\n')
    return parse_problem(tomllib.loads(text))


SCENES = {
    "boxes-1-000": lambda: load_problem(ROOT / "problems" / "boxes" / "boxes-1-000.toml"),
    "boxes-1-001": lambda: load_problem(ROOT / "problems" / "boxes" / "boxes-1-001.toml"),
    "narrow-1-000": lambda: load_problem(ROOT / "problems" / "narrow" / "narrow-1-000.toml"),
    # link 1 reaches the box (a slab of theta_1) and a floor every link can reach
    "slab-box-and-floor": lambda: _problem(
        '[[obstacles]]\ntype = "box"\ncenter = [0.75, 0.3]\nsize = [0.3, 0.3]\nyaw = 0.4\n'
        '[[obstacles]]\ntype = "wall"\npoint = [0.0, -0.6]\nnormal = [0.0, 1.0]\n', start=1.6),
    # a wall whose joint sets wrap around an axis (no radial wall model), with a box
    "wrapping-wall-and-box": lambda: _problem(
        '[[obstacles]]\ntype = "wall"\npoint = [1.0, 0.0]\nnormal = [-1.0, 0.0]\n'
        '[[obstacles]]\ntype = "box"\ncenter = [-1.2, 1.4]\nsize = [0.5, 0.2]\nyaw = -0.3\n',
        links="[0.7, 1.2, 1.1]"),
    # disks: one link 1 reaches (a slab), one only links 2-3 reach
    "disks": lambda: _problem(
        '[[obstacles]]\ntype = "disk"\ncenter = [0.7, -0.6]\nradius = 0.2\n'
        '[[obstacles]]\ntype = "disk"\ncenter = [-1.1, 1.5]\nradius = 0.35\n', start=1.6),
    # a non-convex L (2 convex pieces, each its own models) and a triangle link 1 reaches
    "polygons": lambda: _problem(
        '[[obstacles]]\ntype = "polygon"\nvertices = [[1.0, 0.8], [2.0, 0.8], [2.0, 1.8], [1.6, 1.8], [1.6, 1.2], '
        '[1.0, 1.2]]\n[[obstacles]]\ntype = "polygon"\nvertices = [[-0.5, -0.9], [-1.2, -0.7], [-0.8, -0.3]]\n',
        start=0.0),
}


def _inside_any(models, q: np.ndarray) -> np.ndarray:
    """Whether each row of q lies inside some obstacle model (joint-limit planes excluded)."""
    keep = models.kinds != maps.PLANE
    d, g = np.zeros(len(models)), np.zeros((len(models), 3))
    out = np.zeros(len(q), dtype=bool)
    for k, x in enumerate(q):
        padded = np.zeros(3)
        padded[: len(x)] = x
        model_distances(models.kinds, models.rows, models.dims, models.table, padded, d, g)
        out[k] = bool(np.any(d[keep] < 0.0))
    return out


@pytest.fixture(scope="module", params=sorted(SCENES))
def scene(request):
    problem = SCENES[request.param]()
    models = build_models(problem, "exact", MARGIN, 1.0, joint_limits=True)
    q = np.random.default_rng(5).uniform(problem.bounds.lower, problem.bounds.upper, size=(10_000, problem.arm.dof))
    valid = np.array([problem.scene.is_valid(x) for x in q])  # FCL
    return request.param, problem, models, q, valid, _inside_any(models, q)


def test_every_fcl_collision_is_inside_a_model(scene):
    name, _, _, q, valid, inside = scene
    assert (~valid).sum() > 200, name
    missed = q[~valid & ~inside]
    assert len(missed) == 0, f"{name}: {len(missed)} of {(~valid).sum()} FCL collisions outside every model"


def test_models_swallow_little_free_space(scene):
    """The issue's target: at most 2 % of FCL-free uniform states inside a model (the capsule margin band)."""
    name, _, _, _, valid, inside = scene
    swallowed = (inside & valid).sum() / valid.sum()
    assert swallowed <= 0.02, f"{name}: {100 * swallowed:.2f} % of free states inside a model"


def _block(problem, obstacle, lo: int, hi: int) -> np.ndarray:
    _, pieces = obstacle_pieces(problem.arm, obstacle, 0, problem.bounds.lower, problem.bounds.upper, MARGIN, 1.0)
    block = next(p.table for p in pieces if int(p.table[1, 1]) == lo and int(p.table[1, 2]) == hi).copy()
    assert block.shape == (TABLE_ROWS, 4)
    return block


@pytest.mark.parametrize("name, index", [("boxes-1-000", 0), ("slab-box-and-floor", 1)])
def test_link_gap_is_the_exact_rectangle_clearance_and_its_gradient(name, index):
    """Against fluidbench.world.geometry (the numpy truth FCL is tested against): the signed clearance of links 2-3's
    rectangles minus the margin, from a box and from a wall; the gradient against central differences."""
    problem = SCENES[name]()
    obstacle = problem.obstacles[index]
    block = _block(problem, obstacle, 2, 3)
    assert block[0, 3] == MARGIN and block[4, 0] == 0.5 * problem.arm.width
    clearance = box_clearance if isinstance(obstacle, Box) else wall_clearance
    rng = np.random.default_rng(2)
    grad, other = np.zeros(3), np.zeros(3)
    draws = rng.uniform(-np.pi, np.pi, size=(20000, 3))
    truth = clearance(problem.arm, obstacle, draws)[:, 1:].min(axis=1) - MARGIN
    chosen = np.concatenate([np.flatnonzero(truth < -MARGIN)[:60], np.flatnonzero(np.abs(truth) < 0.1)[:200],
                             np.flatnonzero(truth >= 0.1)[:50]])  # meeting, near and far, chosen by the truth
    checked = 0
    for q, expected in zip(draws[chosen], truth[chosen]):
        value = link_gap(q, block, 0, grad)
        if expected < 0.1 or isinstance(obstacle, Wall):  # exact (farther from a box a lower bound stands in)
            assert value == pytest.approx(expected, abs=1e-9)
            checked += 1
            if expected > 1e-3:
                fd = np.array([(link_gap(q + 1e-7 * e, block, 0, other) - link_gap(q - 1e-7 * e, block, 0, other))
                               / 2e-7 for e in np.eye(3)])
                np.testing.assert_allclose(grad, fd, atol=1e-5)
        else:
            assert value <= expected + 1e-9
    assert checked > 200


@pytest.mark.parametrize("name, index, link", [("slab-box-and-floor", 0, 2), ("slab-box-and-floor", 1, 2),
                                               ("boxes-1-000", 0, 3), ("slab-box-and-floor", 1, 3)])
def test_the_row_scan_of_one_link_gives_link_gap_exactly(name, index, link):
    """The lattice's per-row kernel (the link's start joint once per row, cos/sin of each angle once) returns
    link_gap's values bit for bit, box and wall, near and far (the far bound included), for link 2 over theta_2 and
    link 3 over theta_3; a table of two links is refused."""
    problem = SCENES[name]()
    block = _table_block(problem.arm, problem.obstacles[index], link, link, MARGIN, RayOptions())
    rng = np.random.default_rng(5)
    rows = np.zeros((300, 3))
    rows[:, :2] = rng.uniform(-np.pi, np.pi, size=(300, 2))
    angles = np.linspace(-np.pi, np.pi, 49)
    points = np.repeat(rows, len(angles), axis=0)
    points[:, link - 1] = np.tile(angles, len(rows))
    expected = _gaps(points, block).reshape(len(rows), len(angles))
    got = _row_gaps(rows, angles, block)
    assert np.array_equal(got, expected)
    assert (got < 0.0).any() and (got > 0.1).any()  # both inside and far rows were scanned
    with pytest.raises(ValueError, match="single-link"):
        _row_gaps(rows, angles, _table_block(problem.arm, problem.obstacles[index], 2, 3, MARGIN, RayOptions()))


def test_the_cap_scan_stops_only_where_the_cap_is_decided():
    """_max_rho may stop at the first rho >= cap - slack: every piece of a narrow scene gets the cap the full scan
    over all directions gives, and the scan did stop early for some (their rays reach the cap)."""
    problem = SCENES["narrow-1-000"]()
    opts = RayOptions()
    _, pieces = obstacle_pieces(problem.arm, problem.obstacles[0], 0, problem.bounds.lower, problem.bounds.upper,
                                MARGIN, 1.0)
    enough, stopped = opts.cap_rad - opts.cap_slack_rad, 0
    for piece in pieces:
        table = piece.table.copy()
        table[1, 3] = opts.cap_rad  # the cap the scan ran with
        centre = np.zeros(3)
        centre[: piece.dim] = piece.row[: piece.dim]
        full = _max_rho(centre, _DIRS[piece.dim], piece.dim, table, np.inf)
        early = _max_rho(centre, _DIRS[piece.dim], piece.dim, table, enough)
        assert early <= full and (early == full or early >= enough)
        stopped += early < full
        assert min(opts.cap_rad, full + opts.cap_slack_rad) <= piece.table[1, 3] + 1e-15
        if full < enough:  # not decided by the cap: the piece's cap is the full scan's (or the greedy's reach)
            assert piece.table[1, 3] >= full + opts.cap_slack_rad - 1e-15
    assert stopped > 0


def test_ray_rho_is_the_first_exit_and_its_gradient_matches_finite_differences():
    problem = SCENES["narrow-1-000"]()
    models = build_models(problem, "exact", MARGIN, 1.0)
    rng = np.random.default_rng(4)
    tested = 0
    for i in np.flatnonzero(models.kinds == maps.RAY_LINK):
        view = models.map(i)
        c, first, dim = view.row[:3].copy(), int(view.row[3]), view.dim
        step = models.table[first + 3, 2]
        for _ in range(10):
            u = np.zeros(3)
            u[:dim] = rng.normal(size=dim)
            u /= np.linalg.norm(u)
            g = np.zeros(3)
            rho = ray_rho(c, u, dim, models.table, first, 0.0, g)
            if rho >= models.table[first + 1, 3]:
                continue  # capped
            work = np.zeros(3)
            assert link_gap(c + rho * u, models.table, first, work) == pytest.approx(0.0, abs=1e-9)
            # every scan sample before the exit is inside (first exit up to the scan step)
            for t in np.arange(step, rho - 1e-9, step):
                assert link_gap(c + t * u, models.table, first, work) < 0.0
            # warm starts from either side find the same root where the ray leaves the set cleanly (a ray that
            # grazes the surface, leaving and re-entering within a scan step, has no well-defined first exit)
            if min(link_gap(c + (rho + e) * u, models.table, first, work) for e in (0.01, 0.03)) < 0.0:
                continue
            for guess in (0.7 * rho, rho + 0.03):
                assert ray_rho(c, u, dim, models.table, first, guess, np.zeros(3)) == pytest.approx(rho, abs=1e-9)
            # d rho / d u (tangential part, as model_rho returns it) against central differences on the sphere
            tangent = np.zeros(3)
            tangent[:dim] = rng.normal(size=dim)
            tangent -= tangent.dot(u) * u
            tangent /= np.linalg.norm(tangent)
            h = 1e-6
            up, down = u + h * tangent, u - h * tangent
            fd = (ray_rho(c, up / np.linalg.norm(up), dim, models.table, first, rho, np.zeros(3))
                  - ray_rho(c, down / np.linalg.norm(down), dim, models.table, first, rho, np.zeros(3))) / (2 * h)
            assert view.rho(u[:dim]) == pytest.approx(rho, abs=1e-9)
            grad = np.zeros(3)
            maps.model_rho(maps.RAY_LINK, view.row, dim, u, grad, models.table, 0.0)
            assert grad[:dim] @ tangent[:dim] == pytest.approx(fd, abs=1e-4 * max(1.0, abs(fd)))
            tested += 1
    assert tested > 30


def test_ray_link_map_round_trip_and_jacobian():
    problem = SCENES["boxes-1-000"]()
    models = build_models(problem, "exact", MARGIN, 1.0)
    rng = np.random.default_rng(8)
    for i in np.flatnonzero(models.kinds == maps.RAY_LINK)[::5]:
        view = models.map(i)
        c, big_r = view.row[: view.dim], view.row[7]
        for _ in range(5):
            u = rng.normal(size=view.dim)
            s = c + big_r * rng.uniform(1.0, 1.9) * u / np.linalg.norm(u)
            np.testing.assert_allclose(view.inverse(view.forward(s)), s, atol=1e-9)
            h = 1e-6
            fd = np.stack([(view.forward(s + h * e) - view.forward(s - h * e)) / (2 * h) for e in np.eye(view.dim)], 1)
            np.testing.assert_allclose(view.jacobian(s), fd, atol=1e-5)


def _link1_clearance(arm, obstacle, t: float) -> float:
    """Independent truth: the clearance of link 1's rectangle (angle t) from the obstacle, m (< 0: they overlap,
    its value then unused): walls by the deepest corner, boxes by the vertex distances of two disjoint convex
    polygons, each written out here."""
    u, v = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
    l1, w = arm.links[0], arm.width
    corners = [s * l1 * u + h * 0.5 * w * v for s in (0.0, 1.0) for h in (-1.0, 1.0)]
    if isinstance(obstacle, Wall):
        return min(float(c @ obstacle.unit_normal + obstacle.offset) for c in corners)
    c, sn = np.cos(obstacle.yaw), np.sin(obstacle.yaw)
    e1, e2, half = np.array([c, sn]), np.array([-sn, c]), 0.5 * np.asarray(obstacle.size)

    def to_rect(p, centre, a1, a2, h):
        d = p - centre
        return float(np.hypot(max(abs(d @ a1) - h[0], 0.0), max(abs(d @ a2) - h[1], 0.0)))

    box_corners = [np.asarray(obstacle.center) + s1 * half[0] * e1 + s2 * half[1] * e2
                   for s1 in (-1, 1) for s2 in (-1, 1)]
    link = (0.5 * l1 * u, u, v, np.array([0.5 * l1, 0.5 * w]))
    return min(min(to_rect(p, np.asarray(obstacle.center), e1, e2, half) for p in corners),
               min(to_rect(p, *link) for p in box_corners))


def test_slab_endpoints_are_where_link_1_meets_the_obstacle():
    problem = SCENES["slab-box-and-floor"]()
    arm = problem.arm
    for obstacle in problem.obstacles:
        intervals = link1_intervals(arm, obstacle, -np.pi, np.pi, MARGIN, RayOptions())
        assert len(intervals) >= 1
        for a, b in intervals:
            for edge, outward in ((a, -1.0), (b, 1.0)):
                if abs(edge) >= np.pi - 1e-6:
                    continue  # the interval runs into a joint bound
                for t, inside in ((edge - outward * 1e-5, True), (edge + outward * 1e-5, False)):
                    clear = _link1_clearance(arm, obstacle, t)
                    assert (clear < MARGIN) == inside, (obstacle, edge, t, clear)
    # the slab model's distance is signed from either side and its normal points away from the slab
    models = build_models(problem, "exact", MARGIN, 1.0)
    for i in np.flatnonzero(models.kinds == maps.SLAB):
        view = models.map(i)
        low, high = view.row[5], view.row[6]
        assert view.distance(np.array([low - 0.1, 0.0, 0.0])) == pytest.approx(0.1)
        assert view.distance(np.array([high + 0.2, 0.0, 0.0])) == pytest.approx(0.2)
        assert view.distance(np.array([0.5 * (low + high), 0.0, 0.0])) < 0.0
        assert view.gradient(np.array([low - 0.1, 0.0, 0.0]))[0] == -1.0


def test_ray_models_are_built_in_milliseconds():
    """Setup from the pose: a few ms per box (median of 5 warm builds; generous bound for a loaded machine)."""
    import time

    problem = SCENES["boxes-1-000"]()
    build_models(problem, "exact", MARGIN, 1.0)
    times = []
    for _ in range(5):
        began = time.process_time()
        build_models(problem, "exact", MARGIN, 1.0)
        times.append(time.process_time() - began)
    assert np.median(times) / len(problem.obstacles) < 0.05


def test_a_wall_model_of_link_1_alone_is_a_slab_and_walls_on_any_line_are_modelled():
    floor = _problem('[[obstacles]]\ntype = "wall"\npoint = [0.0, -0.5]\nnormal = [0.0, 1.0]\n', start=1.6)
    models = build_models(floor)
    assert (models.kinds == maps.SLAB).sum() == 1
    low, high = models.rows[models.kinds == maps.SLAB][0, 5:7]
    # link 1's rectangle (1 m x 4 cm) comes within 5 mm of the floor 0.5 m below where its lower corner at the tip,
    # sin(t) - 0.02 |cos(t)|, reaches -0.495: the slab's edges solve that equation
    for edge in (low, high):
        assert np.sin(edge) - 0.02 * abs(np.cos(edge)) == pytest.approx(-0.495, abs=1e-8)
    assert isinstance(floor.obstacles[0], Wall)
