"""fluidbench.world.geometry against hand-computed cases and an independent edge-by-edge distance."""

import math

import numpy as np
import pytest

from fluidbench.world import geometry as G
from fluidbench.world.arm import PlanarArm
from fluidbench.world.scene import Box, Wall

ARM = PlanarArm((1.0, 1.0, 1.0), width=0.04)
PAPER = (Wall((1.25, 0.0), (-1.0, 0.0)), Wall((-1.25, 0.0), (1.0, 0.0)))
S2 = math.sqrt(2.0)


def test_link_frames_and_corners():
    c, u, half = G.link_frames(ARM, np.zeros(3))
    np.testing.assert_allclose(c, [[0.5, 0], [1.5, 0], [2.5, 0]], atol=1e-15)
    np.testing.assert_allclose(u, [[1, 0]] * 3, atol=1e-15)
    np.testing.assert_allclose(half, [[0.5, 0.02]] * 3)
    corners = G.link_corners(ARM, [math.pi / 2, 0.0, 0.0])
    assert corners.shape == (3, 4, 2)
    # link 0 points up: from (0,0) to (0,1), v = (-1, 0)
    np.testing.assert_allclose(corners[0], [[0.02, 0], [0.02, 1], [-0.02, 1], [-0.02, 0]], atol=1e-15)
    np.testing.assert_allclose(corners[2], [[1, 0.98], [2, 0.98], [2, 1.02], [1, 1.02]], atol=1e-15)


def test_paper_walls_clearance():
    right, left = PAPER
    np.testing.assert_allclose(G.wall_clearance(ARM, right, np.full(3, math.pi / 2)), [1.23] * 3, atol=1e-15)
    np.testing.assert_allclose(G.wall_clearance(ARM, right, np.zeros(3)), [0.25, -0.75, -1.75], atol=1e-15)
    np.testing.assert_allclose(G.wall_clearance(ARM, left, np.zeros(3)), [1.25, 2.25, 3.25], atol=1e-15)
    assert G.collides(ARM, PAPER, np.zeros(3))
    assert not G.collides(ARM, PAPER, np.full(3, -math.pi / 2))
    assert not G.collides(ARM, PAPER, np.full(3, math.pi / 2))


def test_floor_and_slanted_wall():
    floor = Wall((0.0, -0.5), (0.0, 1.0))  # obstacle y <= -0.5
    cl = G.wall_clearance(ARM, floor, [-math.pi / 2, 0.0, 0.0])  # down to (0,-1), then along +x
    np.testing.assert_allclose(cl, [-0.5, -0.52, -0.52], atol=1e-15)
    slanted = Wall((1.0, 1.0), (-1.0, -1.0))  # line x + y = 2, base on the free side, k = sqrt(2)
    assert slanted.offset == pytest.approx(S2)
    cl = G.wall_clearance(ARM, slanted, np.full(3, math.pi / 4))  # straight along the diagonal, v parallel to line
    np.testing.assert_allclose(cl, [S2 - 1, S2 - 2, S2 - 3], atol=1e-14)
    # the normal's length does not matter
    np.testing.assert_allclose(
        G.wall_clearance(ARM, Wall((1.0, 1.0), (-5.0, -5.0)), np.full(3, math.pi / 4)), cl, atol=1e-14
    )


def test_axis_aligned_box_clearance():
    box = Box((2.5, 0.5), (1.0, 0.4))  # x in [2, 3], y in [0.3, 0.7]
    cl = G.box_clearance(ARM, box, np.zeros(3))
    np.testing.assert_allclose(cl, [math.hypot(1.0, 0.28), 0.28, 0.28], atol=1e-14)
    assert not G.box_overlap(ARM, box, np.zeros(3)).any()


def test_yawed_box_penetration_and_clearance():
    diamond = Box((2.5, 0.0), (0.2, 0.2), yaw=math.pi / 4)  # vertices 0.1*sqrt(2) from the centre on the axes
    r = 0.1 * S2
    cl = G.box_clearance(ARM, diamond, np.zeros(3))
    assert cl[2] == pytest.approx(-(r + 0.02), abs=1e-14)  # lift link 2 by r + w/2 to clear the top vertex
    assert cl[1] == pytest.approx(2.5 - r - 2.0, abs=1e-14)  # link 1's end face x = 2 to the left vertex
    assert G.box_overlap(ARM, diamond, np.zeros(3)).tolist() == [False, False, True]
    above = Box((2.5, 0.5), (0.2, 0.2), yaw=math.pi / 4)
    assert G.box_clearance(ARM, above, np.zeros(3))[2] == pytest.approx(0.5 - r - 0.02, abs=1e-14)


def test_touching_counts_as_collision():
    wall = Wall((3.0, 0.0), (-1.0, 0.0))  # the tip's end face at x = 3 touches the line
    assert G.wall_clearance(ARM, wall, np.zeros(3))[2] == 0.0
    assert G.collides(ARM, [wall], np.zeros(3))
    box = Box((2.5, 0.22), (1.0, 0.4))  # bottom face y = 0.02 on link 2's top face
    assert G.box_overlap(ARM, box, np.zeros(3))[2]


def _segment_distance(p, q, a, b):
    """Distance between segments pq and ab, assumed not to cross (only used for disjoint rectangles)."""

    def point_seg(x, s0, s1):
        d = s1 - s0
        t = np.clip(np.dot(x - s0, d) / np.dot(d, d), 0.0, 1.0)
        return np.linalg.norm(x - (s0 + t * d))

    return min(point_seg(p, a, b), point_seg(q, a, b), point_seg(a, p, q), point_seg(b, p, q))


def _box_corners(box):
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    hx, hy = box.size[0] / 2, box.size[1] / 2
    loc = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return np.asarray(box.center) + loc @ np.array([[c, s], [-s, c]])


def test_box_clearance_against_edge_distances():
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(300):
        box = Box(tuple(rng.uniform(-2.5, 2.5, 2)), tuple(rng.uniform(0.05, 1.0, 2)), rng.uniform(-math.pi, math.pi))
        q = rng.uniform(-math.pi, math.pi, 3)
        cl = G.box_clearance(ARM, box, q)
        overl = G.box_overlap(ARM, box, q)
        corners = G.link_corners(ARM, q)
        bc = _box_corners(box)
        for i in range(3):
            assert overl[i] == (cl[i] <= 0.0)
            if cl[i] > 0:
                edges_l = [(corners[i, j], corners[i, (j + 1) % 4]) for j in range(4)]
                edges_b = [(bc[j], bc[(j + 1) % 4]) for j in range(4)]
                truth = min(_segment_distance(p, q_, a, b) for p, q_ in edges_l for a, b in edges_b)
                assert cl[i] == pytest.approx(truth, abs=1e-12)
                checked += 1
    assert checked > 300


def test_batched_shapes_and_consistency():
    rng = np.random.default_rng(22)
    obstacles = [*PAPER, Box((0.9, 1.6), (0.4, 0.4), 0.3)]
    Q = rng.uniform(-math.pi, math.pi, (2, 500, 3))
    hit = G.collides(ARM, obstacles, Q)
    cl = G.clearance(ARM, obstacles, Q)
    assert hit.shape == (2, 500) and cl.shape == (2, 500)
    np.testing.assert_array_equal(hit, cl <= 0.0)
    assert 0.2 < hit.mean() < 0.8
    # a batch gives the same answer as one configuration at a time
    assert all(G.collides(ARM, obstacles, q) == h for q, h in zip(Q[0, :50], hit[0, :50]))
    assert np.all(np.isinf(G.clearance(ARM, [], Q)))
    assert not G.collides(ARM, [], Q).any()


def test_bad_input():
    with pytest.raises(ValueError):
        G.collides(ARM, PAPER, np.zeros(2))
    with pytest.raises(ValueError):
        G.collides(ARM, ["wall"], np.zeros(3))
