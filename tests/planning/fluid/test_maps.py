"""Maps against independent truth: boundary onto the true wall set, inverse round trips, Jacobians vs finite
differences, identity outside the shell, and the sign of d against the arm's forward kinematics."""

import numpy as np
import pytest

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.obstacles import _exact_row, _paper_row
from fluidbench.world.arm import PlanarArm

RNG = np.random.default_rng(7)
LINKS = np.array([1.0, 1.0, 1.0])
K = 1.225  # the paper's wall at 1.25 m, inflated by width/2 + 5 mm


def _exact(dim: int, center: float = 0.3) -> maps.ModelMap:
    row, _ = _exact_row(LINKS[:dim], K, dim, 1.0, "test")
    row[:dim] = center
    return maps.ModelMap(maps.RADIAL_WALL, row, dim)


def _paper(dim: int, center: float = -0.4) -> maps.ModelMap:
    row, _ = _paper_row(LINKS[:dim], K, dim, "test")
    row[:dim] = center
    return maps.ModelMap(maps.ELLIPSOID, row, dim)


def _unit(dim: int) -> np.ndarray:
    u = RNG.normal(size=dim)
    return u / np.linalg.norm(u)


ALL_MAPS = [_exact(2), _exact(3), _paper(2), _paper(3)]


@pytest.mark.parametrize("view", ALL_MAPS, ids=["exact2", "exact3", "paper2", "paper3"])
def test_round_trips_and_jacobian(view):
    c, big_r = view.row[: view.dim], view.row[7]
    for _ in range(60):
        s = c + _unit(view.dim) * big_r * RNG.uniform(1.0, 2.5)
        q = view.forward(s)
        np.testing.assert_allclose(view.inverse(q), s, atol=1e-11)
        np.testing.assert_allclose(view.forward(view.inverse(q)), q, atol=1e-11)
        h = 1e-6
        fd = np.stack([(view.forward(s + h * e) - view.forward(s - h * e)) / (2 * h) for e in np.eye(view.dim)], 1)
        np.testing.assert_allclose(view.jacobian(s), fd, atol=1e-7)


@pytest.mark.parametrize("dim", [2, 3])
def test_exact_map_sends_the_sphere_onto_the_wall_set_boundary(dim):
    view = _exact(dim)
    c, big_r = view.row[:dim], view.row[7]
    for _ in range(100):
        q = view.forward(c + big_r * _unit(dim))
        assert abs(np.sum(LINKS[:dim] * np.cos(q - c)) - K) < 1e-11
        assert abs(view.distance(q)) < 1e-11


def test_exact_map_is_the_identity_outside_its_shell():
    view = _exact(3)
    c, r_out = view.row[:3], view.row[8]
    for _ in range(20):
        s = c + _unit(3) * r_out * RNG.uniform(1.0, 2.0)
        np.testing.assert_allclose(view.forward(s), s, atol=1e-14)


def test_paper_ellipsoid_matches_eq8_and_eq9():
    view = _paper(3, center=0.0)
    radii = np.arccos((K - 2.0) / 1.0)
    np.testing.assert_allclose(view.row[3:6], radii)
    np.testing.assert_allclose(view.jacobian(np.array([1.5, 0.2, -0.1])), np.eye(3) * radii)
    # tight on the axes: the tip touches the inflated wall when link 1 alone is turned by r_1
    q = np.array([radii, 0.0, 0.0])
    assert abs(np.sum(np.cos(q)) - K) < 1e-12 and abs(view.distance(q)) < 1e-12


def test_sign_of_d_agrees_with_forward_kinematics():
    """d < 0 exactly when the tip is beyond the (inflated) wall x = K, for the wall model centred at beta = 0."""
    arm = PlanarArm((1.0, 1.0, 1.0))
    view = _exact(3, center=0.0)
    q = RNG.uniform(-np.pi, np.pi, size=(3000, 3))
    tip_beyond = arm.end_effector(q)[:, 0] >= K
    d = np.array([view.distance(x) for x in q])
    # the model is the set of the ball of radius pi about c; far images are separate models
    near = np.linalg.norm(q, axis=1) < np.pi
    assert np.array_equal(d[near] < 0, tip_beyond[near])
    assert tip_beyond.sum() > 50


def test_wall_rho_reports_a_set_that_wraps_around():
    # a wall so close that links 2 and 3 alone reach it: the set contains the whole theta_1 circle
    assert maps.wall_rho(np.array([1.0, 0.0, 0.0]), LINKS, 0.5, 3) == -1.0
    assert maps.wall_rho(np.array([1.0, 0.0, 0.0]), LINKS, K, 3) == pytest.approx(np.arccos(K - 2.0))
