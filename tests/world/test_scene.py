"""The FCL Scene against the exact planar geometry, the paper's scene, motion checks and the check counter."""

import math
import pickle

import numpy as np
import pytest

from fluidbench.world import geometry as G
from fluidbench.world.arm import PlanarArm
from fluidbench.world.scene import Box, Scene, Wall

ARM = PlanarArm((1.0, 1.0, 1.0), width=0.04)
PAPER = (Wall((1.25, 0.0), (-1.0, 0.0)), Wall((-1.25, 0.0), (1.0, 0.0)))
DOWN = np.full(3, -math.pi / 2)
UP = np.full(3, math.pi / 2)
BAND = 1e-6  # configurations this close to contact are not compared


def _random_wall(rng) -> Wall:
    """A wall on an arbitrary line with the base on its free side (distance 0.3-2.5 m)."""
    a = rng.uniform(-math.pi, math.pi)
    n = np.array([math.cos(a), math.sin(a)])
    k = rng.uniform(0.3, 2.5)
    along = rng.uniform(-2, 2) * np.array([-n[1], n[0]])  # any point of the line will do
    return Wall(tuple(-k * n + along), tuple(n * rng.uniform(0.2, 5.0)))


def _random_box(rng) -> Box:
    return Box(tuple(rng.uniform(-2.5, 2.5, 2)), tuple(rng.uniform(0.05, 1.2, 2)), rng.uniform(-math.pi, math.pi))


def _random_scenes(rng, count):
    for j in range(count):
        kind = j % 4
        if kind == 0:
            obstacles = [_random_wall(rng) for _ in range(rng.integers(1, 3))]
        elif kind == 1:
            obstacles = [_random_box(rng) for _ in range(rng.integers(1, 4))]
        elif kind == 2:
            obstacles = [Wall((0.0, -rng.uniform(0.2, 1.5)), (0.0, 1.0)), _random_box(rng)]  # a floor and a box
        else:
            obstacles = [_random_wall(rng), _random_box(rng), _random_box(rng)]
        yield obstacles


# ------------------------------------------------------------------------------------------------- obstacles
def test_wall_properties():
    right, left = PAPER
    np.testing.assert_allclose(right.unit_normal, [-1.0, 0.0])
    assert right.offset == pytest.approx(1.25) and left.offset == pytest.approx(1.25)
    assert right.beta == pytest.approx(0.0) and abs(left.beta) == pytest.approx(math.pi)
    w = Wall([0.0, 2.0], [0.0, -3.0])  # ceiling y = 2, normal of any length, lists accepted
    np.testing.assert_allclose(w.unit_normal, [0.0, -1.0])
    assert w.offset == pytest.approx(2.0) and w.beta == pytest.approx(math.pi / 2)
    assert w.point == (0.0, 2.0) and isinstance(w.normal, tuple)
    assert Wall((1.0, 1.0), (1.0, 1.0)).offset == pytest.approx(-math.sqrt(2))  # base on the obstacle side: k < 0


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: Wall((1.0, 0.0), (0.0, 0.0)), "non-zero"),
        (lambda: Wall((float("nan"), 0.0), (1.0, 0.0)), "finite"),
        (lambda: Wall((1.0, 0.0), (float("inf"), 0.0)), "finite"),
        (lambda: Wall((1.0, 0.0, 0.0), (1.0, 0.0)), "2 numbers"),
        (lambda: Wall(1.0, (1.0, 0.0)), "2 numbers"),
        (lambda: Wall(("a", 0.0), (1.0, 0.0)), "number"),
        (lambda: Box((0.0, 0.0), (0.0, 1.0)), "positive"),
        (lambda: Box((0.0, 0.0), (-1.0, 1.0)), "positive"),
        (lambda: Box((0.0, 0.0), (1.0, 1.0), float("nan")), "finite"),
        (lambda: Box((0.0, float("inf")), (1.0, 1.0)), "finite"),
        (lambda: Scene(ARM, PAPER, resolution_rad=0.0), "positive"),
        (lambda: Scene(ARM, PAPER, resolution_rad=float("nan")), "finite"),
        (lambda: Scene(ARM, ["wall"]), "Wall or a Box"),
        (lambda: Scene((1.0, 1.0), PAPER), "PlanarArm"),
    ],
)
def test_bad_input_is_a_clear_value_error(make, words):
    with pytest.raises(ValueError, match=words):
        make()


# ---------------------------------------------------------------------------------------- FCL vs geometry
@pytest.mark.parametrize("broadphase", [True, False])
def test_fcl_agrees_with_exact_geometry(broadphase):
    rng = np.random.default_rng(31)
    compared = hits = 0
    for obstacles in _random_scenes(rng, 24):
        scene = Scene(ARM, obstacles, broadphase=broadphase)
        Q = rng.uniform(-math.pi, math.pi, (120, 3))
        truth = G.collides(ARM, obstacles, Q)
        clear = G.clearance(ARM, obstacles, Q)
        for q, hit, c in zip(Q, truth, clear):
            if abs(c) > BAND:
                assert scene.is_valid(q) == (not hit), (obstacles, q.tolist(), c)
                compared += 1
                hits += hit
    assert compared >= 2000 and 0.2 * compared < hits < 0.8 * compared


def test_fcl_agrees_near_contact_and_parallel_faces():
    """Configurations a hair (1e-5 m) from touching, with link faces parallel or perpendicular to the wall."""
    rng = np.random.default_rng(32)
    for _ in range(200):
        wall = _random_wall(rng)
        scene = Scene(ARM, [wall])
        q = wall.beta + rng.choice([0.0, math.pi / 2, -math.pi / 2], 3) + rng.normal(0, 1e-7, 3)
        q[0] = rng.uniform(-math.pi, math.pi)
        # shift the wall so that the arm is exactly +-1e-5 m from it
        c = G.wall_clearance(ARM, wall, q).min()
        for gap in (1e-5, -1e-5):
            moved = Wall(tuple(np.asarray(wall.point) + (c - gap) * wall.unit_normal), wall.normal)
            assert G.clearance(ARM, [moved], q) == pytest.approx(gap, abs=1e-12)
            assert Scene(ARM, [moved]).is_valid(q) == (gap > 0)
        # separated: exact (FCL mesh distance); penetrating: FCL's signed distance (EPA) is good to ~1e-6 m
        assert scene.distance(q) == pytest.approx(c, abs=1e-9 if c > 0 else 1e-6)


def test_distance_matches_exact_clearance():
    rng = np.random.default_rng(33)
    n = 0
    for obstacles in _random_scenes(rng, 16):
        scene = Scene(ARM, obstacles)
        plain = Scene(ARM, obstacles, broadphase=False)
        Q = rng.uniform(-math.pi, math.pi, (40, 3))
        for q, c in zip(Q, G.clearance(ARM, obstacles, Q)):
            d = scene.distance(q)
            assert d == pytest.approx(c, abs=1e-9 if c > 0 else 1e-6), (obstacles, q.tolist())
            assert plain.distance(q) == pytest.approx(d, abs=1e-12)  # pruning changes nothing
            assert (d <= 0) == (not scene.is_valid(q)) or abs(c) < BAND
            n += 1
    assert n == 640


def test_distance_to_a_wall_is_the_min_over_link_corners():
    rng = np.random.default_rng(34)
    wall = Wall((1.0, -0.3), (-2.0, 1.0))  # slanted
    scene = Scene(ARM, [wall])
    n_hat = wall.unit_normal
    for q in rng.uniform(-math.pi, math.pi, (300, 3)):
        corners = G.link_corners(ARM, q).reshape(-1, 2)
        assert scene.distance(q) == pytest.approx((corners @ n_hat + wall.offset).min(), abs=1e-6)
    # link ends facing the wall (GJK's weak case: FCL box-box distance was 1e-3 m off here)
    q = np.array([wall.beta + math.pi + 1e-4, wall.beta + 1e-6, wall.beta - 1e-5])
    corners = G.link_corners(ARM, q).reshape(-1, 2)
    assert scene.distance(q) == pytest.approx((corners @ n_hat + wall.offset).min(), abs=1e-9)


# ------------------------------------------------------------------------------------------- paper scene
def test_paper_scene():
    scene = Scene(ARM, PAPER)
    assert scene.is_valid(DOWN) and scene.is_valid(UP)
    assert scene.is_valid(DOWN.tolist()) and scene.is_valid(tuple(UP))
    assert not scene.is_valid(np.zeros(3))  # tip at x = 3 is past the wall at x = 1.25
    assert not scene.is_valid(np.full(3, math.pi))
    assert scene.distance(UP) == pytest.approx(1.25 - 0.02, abs=1e-12)
    assert scene.distance(np.zeros(3)) == pytest.approx(-(3.0 - 1.25), abs=1e-9)
    assert scene.checks == 6  # distance does not count


def test_wall_positions_the_fcl_box_must_cover():
    behind = Scene(ARM, [Wall((0.5, 0.0), (1.0, 0.0))])  # base on the obstacle side (k = -0.5)
    far = Scene(ARM, [Wall((0.0, 10.0), (0.0, -1.0))])  # out of reach
    rng = np.random.default_rng(35)
    for q in rng.uniform(-math.pi, math.pi, (50, 3)):
        assert not behind.is_valid(q)
        assert far.is_valid(q)
        assert far.distance(q) == pytest.approx(10.0 - G.link_corners(ARM, q)[..., 1].max(), abs=1e-9)


def test_no_obstacles_and_non_finite():
    scene = Scene(ARM, [])
    assert scene.is_valid(np.zeros(3)) and scene.distance(np.zeros(3)) == math.inf
    paper = Scene(ARM, PAPER)
    assert not paper.is_valid([math.nan, -1.5, -1.5])
    assert not paper.is_valid([-1.5, math.inf, -1.5])
    assert math.isnan(paper.distance([math.nan, 0.0, 0.0]))
    assert not paper.motion_valid(DOWN, [math.nan, 0.0, 0.0])
    with pytest.raises(ValueError):
        paper.distance([0.0, 0.0])


# ------------------------------------------------------------------------------------------ motion checks
def test_motion_crossing_a_wall_between_valid_ends():
    scene = Scene(ARM, PAPER)
    assert scene.is_valid(DOWN) and scene.is_valid(UP)
    scene.reset_checks()
    assert not scene.motion_valid(DOWN, UP)  # passes through q = 0 (arm along +x)
    n = math.ceil(math.pi / 0.01)
    assert 1 < scene.checks < n + 1  # stopped at the first invalid state
    # a small box that only intermediate states hit (max |dq| = 0.3 rad)
    box = Box((1.0, -2.3), (0.05, 0.05))
    thin = Scene(ARM, [box], resolution_rad=0.01)
    a, b = np.array([-1.2, -1.2, -1.2]), np.array([-0.9, -0.9, -0.9])
    assert thin.is_valid(a) and thin.is_valid(b)
    assert not G.collides(ARM, [box], np.stack([a, b])).any()
    ts = np.linspace(0, 1, 301)[:, None]
    assert G.collides(ARM, [box], a + ts * (b - a)).any()
    assert not thin.motion_valid(a, b)
    assert thin.motion_valid(a, b, resolution_rad=0.5)  # too coarse to see it (ends only): resolution is honoured


@pytest.mark.parametrize("res", [0.01, 0.007, 0.05])
def test_check_count_follows_resolution(res):
    scene = Scene(ARM, PAPER, resolution_rad=0.01)
    q1 = DOWN + np.array([0.3, 0.1, -0.2])
    scene.reset_checks()
    assert scene.motion_valid(DOWN, q1, resolution_rad=res)
    assert scene.checks == math.ceil(np.abs(q1 - DOWN).max() / res) + 1
    scene.reset_checks()
    assert scene.motion_valid(DOWN, DOWN)
    assert scene.checks == 1


def test_motion_states_are_spaced_by_the_max_norm(monkeypatch):
    scene = Scene(ARM, PAPER, resolution_rad=0.02)
    seen = []
    monkeypatch.setattr(scene, "_free", lambda q: seen.append(list(q)) or True)
    q1 = DOWN + np.array([0.25, -0.1, 0.05])
    assert scene.motion_valid(DOWN, q1)
    seen = np.array(seen)
    np.testing.assert_array_equal(seen[0], DOWN)
    np.testing.assert_array_equal(seen[-1], q1)
    steps = np.abs(np.diff(seen, axis=0)).max(axis=1)
    assert len(seen) == math.ceil(0.25 / 0.02) + 1 and steps.max() <= 0.02 + 1e-15


def test_path_valid_and_first_invalid():
    scene = Scene(ARM, PAPER)
    side = np.array([-math.pi / 2, -math.pi / 2, -math.pi / 2 + 0.4])
    assert scene.path_valid([DOWN, side, DOWN])
    assert scene.first_invalid(np.stack([DOWN, side, DOWN])) is None
    assert scene.first_invalid([DOWN, UP, DOWN]) == 0
    assert scene.first_invalid([DOWN, side, UP]) == 1
    assert scene.first_invalid([np.zeros(3), DOWN]) == 0  # invalid start
    assert scene.first_invalid([DOWN]) is None and scene.first_invalid([np.zeros(3)]) == 0
    assert not scene.path_valid([DOWN, UP])
    # each waypoint is checked once: same states as the motions, shared ends not repeated
    scene.reset_checks()
    assert scene.path_valid([DOWN, side, DOWN], resolution_rad=0.1)
    assert scene.checks == 1 + 4 + 4
    with pytest.raises(ValueError):
        scene.path_valid(np.zeros((0, 3)))
    with pytest.raises(ValueError):
        scene.path_valid(np.zeros((2, 2)))


def test_counter_and_pickle():
    scene = Scene(ARM, PAPER)
    for _ in range(5):
        scene.is_valid(DOWN)
    assert scene.checks == 5
    copy = pickle.loads(pickle.dumps(scene))
    assert copy.checks == 5 and copy.obstacles == scene.obstacles and copy.resolution_rad == 0.01
    assert copy.is_valid(DOWN) and not copy.is_valid(np.zeros(3)) and copy.checks == 7
    scene.reset_checks()
    assert scene.checks == 0
