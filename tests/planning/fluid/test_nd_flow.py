"""The n-D flow (fluid.nd_flow) against independent truth: no normal flux on the sphere, divergence and gradient by
finite differences, the 3-D (Weiss) and 2-D (circle theorem) kernels of fluid.flow, fluxes by quadrature, the line
integrals by closed form (n = 3) and scipy quadrature (n = 4..7)."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import gamma

from fluidbench.planning.fluid.flow import flow_velocity
from fluidbench.planning.fluid.nd_flow import (
    add_point_source_nd,
    flow_potential_nd,
    flow_state_nd,
    flow_velocity_nd,
    line_image_integrals,
    plane_flow_nd,
    sphere_area,
)

DIMS = list(range(2, 8))


def _rng(seed: int, n: int) -> np.random.Generator:
    return np.random.default_rng([20121203, seed, n])


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    u = rng.normal(size=n)
    return u / np.linalg.norm(u)


def _outside(rng: np.random.Generator, center: np.ndarray, radius: float, lo: float, hi: float) -> np.ndarray:
    return center + radius * rng.uniform(lo, hi) * _unit(rng, len(center))


@pytest.mark.parametrize("n", DIMS)
def test_no_normal_flux_on_the_sphere(n):
    """v . n = 0 on the sphere for sources and sinks from 1.001 R to 4 R (4000 points per n)."""
    rng = _rng(1, n)
    center, radius = rng.normal(size=n), 0.7
    worst = 0.0
    for _ in range(200):
        source, sink = _outside(rng, center, radius, 1.001, 4.0), _outside(rng, center, radius, 1.001, 4.0)
        for _ in range(20):
            normal = _unit(rng, n)
            v = flow_velocity_nd(center + radius * normal, center, radius, source, sink)
            worst = max(worst, abs(v @ normal) / max(np.linalg.norm(v), 1e-12))
    assert worst <= 1e-9


@pytest.mark.parametrize("n", DIMS)
@pytest.mark.parametrize("gap", [1e-6, 1e-3, 10.0, 100.0])
def test_no_normal_flux_from_sources_at_the_surface_to_far_away(n, gap):
    """Source and sink gap * R above the sphere; half the points within 1e-3 R of the source's foot, where the line
    image's end p* is nearest (the graded rule's hardest case)."""
    rng = _rng(10, n)
    center, radius = np.zeros(n), 1.0
    worst = 0.0
    for _ in range(20):
        foot, other = _unit(rng, n), _unit(rng, n)
        source, sink = (1.0 + gap) * foot, (1.0 + gap) * other
        for j in range(20):
            normal = foot + 1e-3 * rng.normal(size=n) if j % 2 else _unit(rng, n)
            normal /= np.linalg.norm(normal)
            v = flow_velocity_nd(center + radius * normal, center, radius, source, sink)
            worst = max(worst, abs(v @ normal) / np.linalg.norm(v))
    assert worst <= 1e-9


@pytest.mark.parametrize("n", DIMS[1:])
def test_only_the_line_density_of_eq_n2_closes_the_sphere(n):
    """Built here from point sources and the raw line integral: the Kelvin image alone, or with the line density
    scaled by 0.9 or 1.1, leaves a normal flux; lambda(l) = -(n - 2) m l^(n-3) / R^(n-2) (eq. N2) does not."""
    rng = _rng(2, n)
    center, radius, m = rng.normal(size=n), 0.8, 1.3
    p = _outside(rng, center, radius, 1.5, 2.5)
    f = np.linalg.norm(p - center)
    star = center + radius**2 * (p - center) / f**2
    kappa = m * (radius / f) ** (n - 2)
    leak = {}
    for scale in (0.0, 0.9, 1.0, 1.1):
        worst = 0.0
        for _ in range(50):
            normal = _unit(rng, n)
            x = center + radius * normal
            v = np.zeros(n)
            add_point_source_nd(x, p, m, n, v)
            add_point_source_nd(x, star, kappa, n, v)
            line, _ = line_image_integrals(x, center, star)
            # eq. N2 per unit length l = s |p* - c|: lambda dl = -(n - 2) m (s R^2 / f)^(n-3) / R^(n-2) (R^2 / f) ds
            density = -(n - 2) * m * (radius**2 / f) ** (n - 2) / radius ** (n - 2)
            v += scale * density * line / sphere_area(n)
            worst = max(worst, abs(v @ normal))
        leak[scale] = worst
    assert leak[1.0] <= 1e-12
    assert min(leak[0.0], leak[0.9], leak[1.1]) > 1e-3


@pytest.mark.parametrize("n", DIMS)
def test_no_images_crosses_the_sphere(n):
    """The free-space flow does cross it: the zero-flux test is not vacuous."""
    center, radius = np.zeros(n), 1.0
    source, sink = -3.0 * np.eye(n)[0], 3.0 * np.eye(n)[0]
    normal = -np.eye(n)[0]
    v = flow_velocity_nd(center + radius * normal, center, radius, source, sink, images=False)
    assert abs(v @ normal) > 0.5 * np.linalg.norm(v) > 0.0


def test_sphere_area_is_the_gamma_formula():
    assert [sphere_area(n) for n in (2, 3, 4)] == pytest.approx([2 * np.pi, 4 * np.pi, 2 * np.pi**2], rel=1e-15)
    for n in DIMS:
        assert sphere_area(n) == pytest.approx(2 * np.pi ** (n / 2) / gamma(n / 2), rel=1e-14)


@pytest.mark.parametrize("n", [2, 3])
def test_equals_the_3d_and_2d_kernels_of_flow_py(n):
    """n = 3: the Weiss image (closed-form line sink) of fluid.flow; n = 2: its circle theorem."""
    rng = _rng(3, n)
    worst = 0.0
    for _ in range(400):
        center, radius = rng.normal(size=n), rng.uniform(0.3, 1.5)
        source, sink = _outside(rng, center, radius, 1.01, 4.0), _outside(rng, center, radius, 1.01, 4.0)
        x = _outside(rng, center, radius, 1.0, 5.0)
        ours, theirs = flow_velocity_nd(x, center, radius, source, sink), flow_velocity(x, center, radius, source, sink)
        worst = max(worst, np.linalg.norm(ours - theirs) / np.linalg.norm(theirs))
    assert worst <= 1e-12


def _away(rng, center, radius, source, sink, lo=1.05, hi=3.0, clearance=0.3) -> np.ndarray:
    while True:
        x = _outside(rng, center, radius, lo, hi)
        if min(np.linalg.norm(x - source), np.linalg.norm(x - sink)) >= clearance:
            return x


@pytest.mark.parametrize("n", DIMS)
def test_divergence_free_outside_the_ball(n):
    rng = _rng(4, n)
    center, radius = rng.normal(size=n), 1.0
    source, sink = _outside(rng, center, radius, 1.5, 2.5), _outside(rng, center, radius, 1.5, 2.5)
    h = 1e-5
    for _ in range(20):
        x = _away(rng, center, radius, source, sink)
        div = sum(
            (flow_velocity_nd(x + h * e, center, radius, source, sink)[k]
             - flow_velocity_nd(x - h * e, center, radius, source, sink)[k]) / (2 * h)
            for k, e in enumerate(np.eye(n))
        )
        jac_scale = np.linalg.norm(flow_velocity_nd(x, center, radius, source, sink)) / np.linalg.norm(x - sink)
        assert abs(div) <= 1e-5 * max(jac_scale, 1e-3)


@pytest.mark.parametrize("n", DIMS)
def test_velocity_is_the_gradient_of_the_potential(n):
    rng = _rng(5, n)
    center, radius = rng.normal(size=n), 1.0
    source, sink = _outside(rng, center, radius, 1.1, 2.5), _outside(rng, center, radius, 1.1, 2.5)
    h = 1e-6
    for _ in range(20):
        x = _away(rng, center, radius, source, sink, lo=1.0)
        v, _ = flow_state_nd(x, center, radius, source, sink)
        grad = np.array([
            (flow_potential_nd(x + h * e, center, radius, source, sink)
             - flow_potential_nd(x - h * e, center, radius, source, sink)) / (2 * h)
            for e in np.eye(n)
        ])
        np.testing.assert_allclose(grad, v, rtol=1e-6, atol=1e-8 * np.linalg.norm(v))


def _flux(n, centre, axis, rho, velocity) -> float:
    """Flux of an axisymmetric field (axis through centre) through the sphere (centre, rho): the polar-angle
    quadrature omega_(n-1) rho^(n-1) int_0^pi v_r sin^(n-2) theta d theta, each node at a random azimuth."""
    rng = _rng(6, n)
    nodes, weights = np.polynomial.legendre.leggauss(96)
    theta, weights = 0.5 * np.pi * (nodes + 1), 0.5 * np.pi * weights
    total = 0.0
    for t, w in zip(theta, weights):
        side = rng.normal(size=n)
        side -= (side @ axis) * axis
        side /= np.linalg.norm(side)
        normal = np.cos(t) * axis + np.sin(t) * side
        total += w * (velocity(centre + rho * normal) @ normal) * np.sin(t) ** (n - 2)
    area = 2.0 if n == 2 else sphere_area(n - 1)
    return area * rho ** (n - 1) * total


@pytest.mark.parametrize("n", DIMS)
def test_fluxes_equal_the_strengths(n):
    """A source m with its image: flux m through a large sphere and a small one about it, 0 through a sphere that
    holds only the image; source Q_s and sink Q_d on a line through the centre: Q_s - Q_d through a large sphere."""
    center, radius, m = np.full(n, 0.3), 0.9, 1.7
    axis = np.eye(n)[0]
    p = center + 2.0 * radius * axis
    f = 2.0 * radius

    def source_only(x):
        return flow_velocity_nd(x, center, radius, p, p, q_source=m, q_sink=0.0)

    assert _flux(n, center, axis, 3.0 * f, source_only) == pytest.approx(m, rel=1e-10)
    assert _flux(n, p, axis, 0.5 * (f - radius), source_only) == pytest.approx(m, rel=1e-10)
    assert abs(_flux(n, center, axis, 0.5 * (f + radius), source_only)) <= 1e-10
    sink = center - 1.5 * radius * axis

    def both(x):
        return flow_velocity_nd(x, center, radius, p, sink, q_source=1.0, q_sink=1.2)

    assert _flux(n, center, axis, 3.0 * f, both) == pytest.approx(1.0 - 1.2, rel=1e-10)
    assert _flux(n, sink, axis, 0.2 * radius, both) == pytest.approx(-1.2, rel=1e-10)


def _line_reference_3d(x, a0, a1):
    """Closed form in n = 3 about the foot of the perpendicular (t = s - s0, D = squared distance to the line)."""
    a = a1 - a0
    big_a = a @ a
    s0 = (x - a0) @ a / big_a
    perp = x - a0 - s0 * a
    d = perp @ perp

    def antiderivative(t):
        q = np.sqrt(big_a * t * t + d)
        return perp * t / (d * q) + a / (big_a * q), np.arcsinh(t * np.sqrt(big_a / d)) / np.sqrt(big_a)

    (v1, p1), (v0, p0) = antiderivative(1.0 - s0), antiderivative(-s0)
    return v1 - v0, p1 - p0


@pytest.mark.parametrize("gap", [1.0, 1e-2, 1e-4])
def test_line_integrals_match_the_closed_form_in_3d(gap):
    """Near the segment too (gap: distance to it): the graded rule keeps up with the closed form, to the
    conditioning of x - y (~1e-16 / gap)."""
    rng = _rng(7, 3)
    for _ in range(100):
        a0, a1 = rng.normal(size=3), rng.normal(size=3)
        x = a0 + rng.uniform(-0.2, 1.2) * (a1 - a0) + gap * _unit(rng, 3)
        (vel, pot), (ref, ref_pot) = line_image_integrals(x, a0, a1), _line_reference_3d(x, a0, a1)
        tol = 1e-13 + 1e-15 / gap
        assert np.linalg.norm(vel - ref) <= tol * np.linalg.norm(ref)
        assert abs(pot - ref_pot) <= tol * abs(ref_pot)


@pytest.mark.parametrize("n", DIMS[2:])
def test_line_integrals_match_scipy_quadrature(n):
    rng = _rng(8, n)
    for _ in range(10):
        a0, a1 = rng.normal(size=n), rng.normal(size=n)
        x = a0 + rng.uniform(-0.2, 1.2) * (a1 - a0) + rng.uniform(0.05, 1.0) * _unit(rng, n)
        vel, pot = line_image_integrals(x, a0, a1)

        def integrand(s, k):
            r = x - a0 - s * (a1 - a0)
            return s ** (n - 3) * (r[k] / np.linalg.norm(r) ** n if k >= 0 else np.linalg.norm(r) ** (2.0 - n))

        ref = [quad(integrand, 0.0, 1.0, args=(k,), epsabs=0.0, epsrel=1e-12, limit=200)[0] for k in range(-1, n)]
        np.testing.assert_allclose(np.concatenate([[pot], vel]), ref, rtol=1e-9, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("n", DIMS)
def test_plane_flow_has_no_normal_velocity_on_the_plane(n):
    rng = _rng(9, n)
    axis, value = int(rng.integers(n)), 0.4
    source, sink = rng.normal(size=n), rng.normal(size=n)
    source[axis], sink[axis] = value + 0.5, value + 1.5
    for _ in range(20):
        x = rng.normal(size=n)
        x[axis] = value
        out = np.zeros(n)
        plane_flow_nd(x, axis, value, n, source, 1.0, sink, 1.0, out, np.zeros(n))
        assert abs(out[axis]) <= 1e-14 * max(np.linalg.norm(out), 1.0)
        assert np.linalg.norm(out) > 0.0


@pytest.mark.parametrize("n", [1, 8])
def test_dimensions_outside_2_to_7_are_refused(n):
    with pytest.raises(ValueError, match="nd_flow: x has"):
        flow_velocity_nd(np.ones(n), np.zeros(n), 0.5, np.ones(n), -np.ones(n))


def test_mismatched_shapes_are_refused():
    with pytest.raises(ValueError, match="nd_flow: sink has shape"):
        flow_velocity_nd(np.ones(4), np.zeros(4), 0.5, np.ones(4), -np.ones(3))
