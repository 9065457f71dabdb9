"""The n-link exact radial wall map (fluid.nd_maps) against independent truth: the wall equation, finite
differences, sampled maxima, fluid.maps at n = 3, and FCL and the exact checker at the map's boundary."""

import numpy as np
import pytest

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.nd_maps import (
    RadialWallMap,
    joint_clearance,
    wall_rho_bound,
    wall_rho_grad,
    wall_sets,
)
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, state_free
from fluidbench.world.scene import Scene, Wall

DIMS = list(range(2, 8))


def _rng(seed: int, n: int) -> np.random.Generator:
    return np.random.default_rng([20121205, seed, n])


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    u = rng.normal(size=n)
    return u / np.linalg.norm(u)


def _set(rng: np.random.Generator, n: int) -> tuple[np.ndarray, float]:
    """Random links (m) and an offset k between L - 2 min l (the set would wrap) and L (it would be empty)."""
    links = rng.uniform(0.3, 1.0, size=n)
    total = links.sum()
    return links, rng.uniform(total - 2.0 * links.min() + 0.05, total - 0.05)


@pytest.mark.parametrize("n", DIMS)
def test_rho_solves_the_wall_equation_and_its_gradient_is_the_derivative(n):
    rng = _rng(1, n)
    for _ in range(10):
        links, k = _set(rng, n)
        m = RadialWallMap(links, k, np.zeros(n))
        for _ in range(10):
            u = _unit(rng, n)
            rho = m.rho(u)
            assert 0.0 < rho < np.pi
            assert abs(links @ np.cos(rho * u) - k) <= 1e-12
            grad = np.zeros(n)
            wall_rho_grad(u, links, k, n, 0.0, grad)
            t = _unit(rng, n)
            t -= (t @ u) * u  # a tangent direction
            h = 1e-6
            up, down = (u + h * t) / np.linalg.norm(u + h * t), (u - h * t) / np.linalg.norm(u - h * t)
            fd = (m.rho(up) - m.rho(down)) / (2 * h)
            assert fd == pytest.approx(grad @ t, rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("n", DIMS[1:])
def test_rho_gradient_of_a_wrapping_set_is_the_derivative(n):
    """Eq. W2's rho (the root, or the cell's face) against central differences on the sphere, wrapping sets."""
    rng = _rng(9, n)
    links = np.full(n, 0.5)
    k = 0.5 * (n - 2) * 0.5 + 0.1  # below L - 2 l = 0.5 (n - 2): wraps
    m = RadialWallMap(links, k, np.zeros(n))
    capped = 0
    for _ in range(200):
        u = _unit(rng, n)
        grad = np.zeros(n)
        rho = wall_rho_grad(u, links, k, n, 0.0, grad)
        capped += abs(rho - np.pi / np.abs(u).max()) < 1e-12
        t = _unit(rng, n)
        t -= (t @ u) * u
        h = 1e-7
        fd = (m.rho((u + h * t) / np.linalg.norm(u + h * t)) - m.rho((u - h * t) / np.linalg.norm(u - h * t))) / (2 * h)
        assert fd == pytest.approx(grad @ t, rel=1e-5, abs=1e-6)
    assert 0 < capped < 200  # both branches were tested


@pytest.mark.parametrize("n", DIMS)
def test_radius_bound_is_the_largest_rho(n):
    """Eq. W1 bounds rho on 3000 random directions and their best one refined by projected ascent, and is reached
    on an axis."""
    rng = _rng(2, n)
    for _ in range(5):
        links, k = _set(rng, n)
        bound = wall_rho_bound(links, k)
        m = RadialWallMap(links, k, np.zeros(n))
        directions = [_unit(rng, n) for _ in range(3000)]
        rhos = np.array([m.rho(u) for u in directions])
        assert rhos.max() <= bound + 1e-12
        u, best = directions[int(rhos.argmax())], rhos.max()
        for _ in range(200):  # random local search from the best sample
            trial = u + 0.05 * rng.normal(size=n)
            trial /= np.linalg.norm(trial)
            if m.rho(trial) > best:
                u, best = trial, m.rho(trial)
        assert best <= bound + 1e-12
        assert max(m.rho(e) for e in np.eye(n)) == pytest.approx(bound, abs=1e-12)


def test_radius_bound_equals_the_3d_ascent_of_maps():
    rng = _rng(3, 3)
    directions = np.array([_unit(rng, 3) for _ in range(64)])
    for _ in range(20):
        links, k = _set(rng, 3)
        ascent = maps.wall_rho_max(directions, links, k, 3, 8, 60)
        assert ascent - 1e-13 <= wall_rho_bound(links, k) <= ascent + 1e-5  # the ascent can stop short


@pytest.mark.parametrize("n", DIMS)
def test_map_sends_the_sphere_onto_the_set_and_is_a_diffeomorphism_outside(n):
    rng = _rng(4, n)
    links, k = _set(rng, n)
    center = rng.uniform(-1.0, 1.0, size=n)
    m = RadialWallMap(links, k, center, shell_rad=1.0)
    for _ in range(30):
        u = _unit(rng, n)
        q = m.forward(center + m.big_r * u)
        assert abs(links @ np.cos(q - center) - k) <= 1e-12  # on the wall's boundary
        assert abs(m.distance(q)) <= 1e-12
        s = center + rng.uniform(m.big_r, m.r_out + 0.5) * u
        np.testing.assert_allclose(m.inverse(m.forward(s)), s, atol=1e-12)
        jac = m.jacobian(s)
        h = 1e-6
        fd = np.stack([(m.forward(s + h * e) - m.forward(s - h * e)) / (2 * h) for e in np.eye(n)], axis=1)
        np.testing.assert_allclose(jac, fd, atol=1e-7 * max(1.0, np.abs(fd).max()))
        assert np.linalg.det(jac) > 0.0
        far = center + (m.r_out + 0.1) * u
        np.testing.assert_allclose(m.forward(far), far, atol=1e-15)  # the identity past the shell


def test_equals_the_3d_radial_wall_map_of_maps():
    rng = _rng(5, 3)
    worst = 0.0
    for _ in range(10):
        links, k = _set(rng, 3)
        center = rng.uniform(-1.0, 1.0, size=3)
        ours = RadialWallMap(links, k, center)
        row = np.zeros(maps.ROW)
        row[:3], row[3:6], row[6], row[7], row[8] = center, links, k, ours.big_r, ours.r_out
        theirs = maps.ModelMap(maps.RADIAL_WALL, row, 3)
        for _ in range(20):
            s = center + rng.uniform(ours.big_r, ours.r_out + 0.3) * _unit(rng, 3)
            worst = max(worst, np.abs(ours.forward(s) - theirs.forward(s)).max(),
                        np.abs(ours.inverse(s) - theirs.inverse(s)).max(),
                        np.abs(ours.jacobian(s) - theirs.jacobian(s)).max(),
                        abs(ours.distance(s) - theirs.distance(s)))
    assert worst <= 1e-12


def _boundary_cases(n: int, width: float, margin: float, seed: int):
    """(arm, wall, q on the model's surface along a random ray, the ray) for joint j's sets of n-link arms (wrapping
    sets included), the angles after j pointing away from the wall; only states where the joints before j are
    clear."""
    rng = _rng(seed, n)
    while True:
        links = tuple(rng.uniform(0.3, 1.0, size=n))
        beta = rng.uniform(-np.pi, np.pi)
        arm = PlanarArm(links, width=width)
        joint = int(rng.integers(2, n + 1))
        chain = np.asarray(links[:joint])
        k = rng.uniform(0.3 * chain.sum(), chain.sum() - 0.05) + width / 2 + margin  # wrapping sets too
        wall = Wall(point=(k * np.cos(beta), k * np.sin(beta)), normal=(-np.cos(beta), -np.sin(beta)))
        found = [s for s in wall_sets(links, width, wall, margin) if s.joint == joint]
        if not found:
            continue
        wset = found[0]
        m = RadialWallMap(np.asarray(wset.links), wset.k, np.full(joint, wset.beta))
        u = _unit(rng, joint)
        q = np.full(n, beta + np.pi)
        if abs(m.rho(u) - np.pi / np.abs(u).max()) < 1e-9:
            continue  # the ray meets the cell's face (eq. W2), not the set's boundary
        q[:joint] = m.center + m.rho(u) * u
        if joint > 1 and joint_clearance(links[: joint - 1], beta, wset.k, q[: joint - 1]).min() < 0.05:
            continue
        yield arm, wall, q, np.concatenate([u, np.zeros(n - joint)])


@pytest.mark.parametrize("n", DIMS)
def test_map_boundary_is_the_wall_obstacle_boundary(n):
    """A thin arm (width 1e-7 m, no margin): 1e-5 rad inside the model along the ray FCL and the exact checker find a
    collision, 1e-5 rad outside both find none."""
    cases = _boundary_cases(n, 1e-7, 0.0, 6)
    for _ in range(25):
        arm, wall, q, ray = next(cases)
        scene, world = Scene(arm, [wall]), pack_world(arm, [wall])
        inside, outside = q - 1e-5 * ray, q + 1e-5 * ray
        assert not scene.is_valid(inside) and not state_free(inside, world)
        assert scene.is_valid(outside) and state_free(outside, world)


@pytest.mark.parametrize("n", DIMS)
def test_inflated_model_keeps_the_arm_clear(n):
    """The planner's inflation (width 0.04 m, margin 5 mm): just outside the model the FCL arm is free."""
    cases = _boundary_cases(n, 0.04, 0.005, 7)
    for _ in range(25):
        arm, wall, q, ray = next(cases)
        assert Scene(arm, [wall]).is_valid(q + 1e-9 * ray)


def test_wrapping_sets_have_no_w1_radius():
    """L - 2 l_m >= k': along the axis e_m the joint never leaves the set (rho(e_m) has no root): eq. W1 does not
    apply, eq. W2 gives the cell's face pi."""
    links = np.array([0.5, 0.5, 0.5, 0.5])
    k = 1.0  # L - 2 l = 1.0 >= k
    assert maps.wall_wraps(links, k) and wall_rho_bound(links, k) is None
    assert all(links @ np.cos(t * e) >= k for e in np.eye(4) for t in np.linspace(0.0, np.pi, 50))
    m = RadialWallMap(links, k, np.zeros(4))
    assert [m.rho(e) for e in np.eye(4)] == pytest.approx([np.pi] * 4, abs=1e-15)
    assert m.big_r == pytest.approx(2.0 * np.pi + 1e-3)
    assert wall_rho_bound(links, 1.01) is not None


@pytest.mark.parametrize("n", DIMS)
@pytest.mark.parametrize("wraps", [False, True])
def test_the_set_in_its_cell_is_the_star_of_rho(n, wraps):
    """Eq. W2: a uniform state of the cell |q - c|_inf <= pi is in the set (sum l_i cos(q_i - c_i) >= k) exactly when
    |q - c| <= rho(u); wrapping sets (k below L - 2 min l) included."""
    rng = _rng(8, n)
    for _ in range(3):
        links, k = _set(rng, n)
        if wraps:
            k = rng.uniform(max(links.sum() - 2.0 * links.max(), 0.0) + 0.05, links.sum() - 2.0 * links.min())
            assert maps.wall_wraps(links, k)
        m = RadialWallMap(links, k, np.zeros(n))
        near = (rng.uniform(0.0, 1.2 * m.big_r, size=(1000, 1))
                * np.array([_unit(rng, n) for _ in range(1000)]))  # about the centre, kept in the cell below
        q = np.concatenate([rng.uniform(-np.pi, np.pi, size=(1000, n)), np.clip(near, -np.pi, np.pi)])
        radius = np.linalg.norm(q, axis=1)
        star = np.array([r <= m.rho(x / r) for x, r in zip(q, radius)])
        inside = q @ np.zeros(n) + np.cos(q) @ links >= k
        margin = np.abs(np.cos(q) @ links - k) > 1e-9  # away from the boundary itself
        assert np.array_equal(star[margin], inside[margin])
        assert inside.any() and (~inside).any()


def test_wall_sets_list_the_joints_that_reach():
    wall = Wall(point=(1.5, 0.0), normal=(-1.0, 0.0))
    sets = wall_sets((0.5,) * 6, 0.04, wall)
    k = 1.5 - 0.02 - 0.005
    assert [s.joint for s in sets] == [3, 4, 5, 6]  # 3 x 0.5 > k' = 1.475
    assert all(s.k == pytest.approx(k) and s.beta == pytest.approx(0.0) for s in sets)
    assert [s.radius is None for s in sets] == [False, False, True, True]  # L - 1.0 >= k' from joint 5 on
    with pytest.raises(ValueError, match="within width/2 \\+ margin"):
        wall_sets((0.5,) * 6, 0.04, Wall(point=(0.02, 0.0), normal=(-1.0, 0.0)))
