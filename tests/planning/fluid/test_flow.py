"""Flow kernels against independent truth: no normal velocity on the sphere/circle, quadrature, divergence."""

import numpy as np
import pytest
from scipy.integrate import quad

from fluidbench.planning.fluid.flow import flow_velocity, line_source_velocity

RNG = np.random.default_rng(20121203)


def _outside(center: np.ndarray, radius: float, dim: int, lo: float = 1.2, hi: float = 4.0) -> np.ndarray:
    u = RNG.normal(size=dim)
    return center + radius * RNG.uniform(lo, hi) * u / np.linalg.norm(u)


@pytest.mark.parametrize("dim", [2, 3])
def test_no_normal_velocity_on_the_ball(dim):
    center, radius = RNG.normal(size=dim), 0.7
    worst = 0.0
    for _ in range(50):
        source, sink = _outside(center, radius, dim), _outside(center, radius, dim)
        for _ in range(40):
            n = RNG.normal(size=dim)
            n /= np.linalg.norm(n)
            v = flow_velocity(center + radius * n, center, radius, source, sink)
            worst = max(worst, abs(v @ n) / max(np.linalg.norm(v), 1e-12))
    assert worst <= 1e-9


def test_point_image_alone_is_not_enough():
    """Without images the flow crosses the sphere: the test above is not vacuous."""
    center, radius = np.zeros(3), 1.0
    source, sink = np.array([-3.0, 0.2, 0.0]), np.array([3.0, -0.1, 0.3])
    n = np.array([-1.0, 0.0, 0.0])
    v = flow_velocity(center + radius * n, center, radius, source, sink, images=False)
    assert abs(v @ n) > 1e-3


def test_line_source_closed_form_matches_quadrature():
    for _ in range(20):
        a, b = RNG.normal(size=3), RNG.normal(size=3)
        x = RNG.normal(size=3) * 2.0
        lam = RNG.uniform(-2, 2)
        length = np.linalg.norm(b - a)

        def element(t: float, k: int) -> float:  # a point source lam dl at a + t (b - a)
            y = a + t * (b - a)
            r = x - y
            return lam * length * r[k] / (4 * np.pi * np.linalg.norm(r) ** 3)

        reference = np.array([quad(element, 0.0, 1.0, args=(k,), epsabs=1e-13, epsrel=1e-12)[0] for k in range(3)])
        np.testing.assert_allclose(line_source_velocity(x, a, b, lam), reference, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_field_is_divergence_free_outside_the_ball(dim):
    center, radius = np.zeros(dim), 1.0
    source, sink = _outside(center, radius, dim, 2.0, 2.5), _outside(center, radius, dim, 2.0, 2.5)
    h = 1e-5
    for _ in range(20):
        x = _outside(center, radius, dim, 1.1, 3.0)
        if min(np.linalg.norm(x - source), np.linalg.norm(x - sink)) < 0.3:
            continue
        div = sum(
            (flow_velocity(x + h * e, center, radius, source, sink)[k]
             - flow_velocity(x - h * e, center, radius, source, sink)[k]) / (2 * h)
            for k, e in enumerate(np.eye(dim))
        )
        scale = np.linalg.norm(flow_velocity(x, center, radius, source, sink)) / np.linalg.norm(x)
        assert abs(div) <= 1e-5 * max(scale, 1e-3)
