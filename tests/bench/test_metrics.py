"""Metrics against independent truth: OMPL's own PathGeometric length/smoothness, quadrature of the tip speed,
closed-form wall clearance, and the resampling invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import base as ob
from ompl import geometric as og
from scipy.integrate import quad

from fluidbench.bench.metrics import (
    clearance_min,
    ee_path_length,
    path_length,
    path_metrics,
    resample,
    smoothness,
)
from fluidbench.world.arm import PlanarArm
from fluidbench.world.problem import Problem, load_problem, parse_problem
from fluidbench.world.scene import Scene, Wall
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")


def _ompl_path(path: np.ndarray) -> og.PathGeometric:
    """An og.PathGeometric in an R^dof space (OMPL's distance: Euclidean)."""
    dof = path.shape[1]
    space = ob.RealVectorStateSpace(dof)
    space.setBounds(-100.0, 100.0)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: True)
    si.setup()
    pg = og.PathGeometric(si)
    state = si.allocState()
    for q in path:
        state[0:dof] = q.tolist()
        pg.append(state)
    return pg


def _random_paths(seed: int = 7, count: int = 40) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    paths = []
    for k in range(count):
        n = int(rng.integers(1, 30))
        dof = int(rng.integers(2, 7))
        p = rng.uniform(-3.0, 3.0, size=(n, dof))
        if n >= 4 and k % 3 == 0:  # a collinear triple and a repeated waypoint: OMPL's skipped cases
            p[2] = 0.5 * (p[1] + p[3])
            p[-1] = p[-2]
        paths.append(p)
    return paths


@pytest.mark.parametrize("path", _random_paths(), ids=lambda p: f"n{len(p)}x{p.shape[1]}")
def test_length_and_smoothness_match_ompl(path: np.ndarray) -> None:
    pg = _ompl_path(path)
    assert path_length(path) == pytest.approx(pg.length(), abs=1e-9)
    assert smoothness(path) == pytest.approx(pg.smoothness(), abs=1e-9, rel=1e-12)


def test_smoothness_known_values() -> None:
    # a right angle between unit segments: theta = pi/2, k = 2 theta / (a + b) = pi/2, k^2 = pi^2/4
    corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert smoothness(corner) == pytest.approx(math.pi**2 / 4, rel=1e-12)
    straight = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [5.0, 0.0]])
    assert smoothness(straight) == 0.0


def test_resample_invariants() -> None:
    rng = np.random.default_rng(3)
    for _ in range(30):
        path = rng.uniform(-2.0, 2.0, size=(int(rng.integers(2, 12)), 3))
        step = float(rng.uniform(0.01, 0.3))
        fine = resample(path, step)
        length = path_length(path)
        m = math.ceil(length / step - 1e-9)
        assert len(fine) == m + 1
        np.testing.assert_array_equal(fine[0], path[0])
        np.testing.assert_array_equal(fine[-1], path[-1])
        chords = np.linalg.norm(np.diff(fine, axis=0), axis=1)
        assert np.all(chords <= step + 1e-12)
        # corners are cut by at most two chords of length h each: 0 <= L - L_resampled <= 2 h (corners)
        h = length / m
        assert -1e-12 <= length - path_length(fine) <= 2.0 * h * (len(path) - 2) + 1e-12
        # every sample lies on the original polyline
        for q in fine[1:-1]:
            assert _distance_to_polyline(q, path) < 1e-12
        # and at equal arc length: the arc position of sample k is k h
        np.testing.assert_allclose(_arc_positions(fine, path), h * np.arange(m + 1), atol=1e-9)


def test_resample_keeps_length_without_corners() -> None:
    # collinear waypoints with uneven spacing and a repeated waypoint: nothing to cut, length kept exactly
    direction = np.array([0.3, -0.4, 1.2])
    path = np.array([0.0, 0.7, 0.7, 1.0, 2.9]).reshape(-1, 1) * direction + np.array([0.1, 0.2, -0.3])
    fine = resample(path, 0.05)
    assert path_length(fine) == pytest.approx(path_length(path), abs=1e-12)
    assert np.max(np.linalg.norm(np.diff(fine, axis=0), axis=1)) <= 0.05 + 1e-12


def test_resample_converges_to_length() -> None:
    # the corner cut shrinks with the step: at most 2 h per inner waypoint
    path = np.random.default_rng(11).uniform(-2, 2, size=(8, 3))
    for step in (1e-2, 1e-3, 1e-4):
        assert 0.0 <= path_length(path) - path_length(resample(path, step)) <= 2.0 * step * 6


def test_resample_degenerate_paths() -> None:
    one = np.array([[0.1, 0.2]])
    np.testing.assert_array_equal(resample(one), one)
    still = np.array([[0.1, 0.2], [0.1, 0.2]])
    np.testing.assert_array_equal(resample(still), still)
    for bad in (0.0, -0.1, math.inf, math.nan):
        with pytest.raises(ValueError, match="step must be finite and positive, got "):
            resample(one, bad)


def test_wrap_uses_shortest_angular_difference() -> None:
    # joint 0 is continuous and crosses +-pi: 3.1 -> -3.1 is a step of 2 pi - 6.2 = 0.0832 rad
    path = np.array([[3.1, 0.0], [-3.1, 0.05]])
    wrap = (True, False)
    expected = math.hypot(2 * math.pi - 6.2, 0.05)
    assert path_length(path, wrap) == pytest.approx(expected, rel=1e-12)
    assert path_length(path) == pytest.approx(math.hypot(6.2, 0.05))  # as reals: the long way round
    fine = resample(path, 0.01, wrap)
    assert path_length(fine) == pytest.approx(expected, rel=1e-12)
    assert np.max(np.linalg.norm(np.diff(fine, axis=0), axis=1)) <= 0.01 + 1e-12
    assert fine[-1, 0] == pytest.approx(-3.1 + 2 * math.pi)  # the unwrapped equivalent of the goal


def test_ee_path_length_matches_quadrature_on_a_straight_segment() -> None:
    arm = PlanarArm((1.0, 0.7, 0.4))
    q0 = np.array([-1.2, 0.4, 2.0])
    q1 = np.array([1.3, -0.9, 0.2])
    dq = q1 - q0
    lengths = np.asarray(arm.links)

    def tip_speed(t: float) -> float:  # |d tip / dt| = |sum_i l_i (-sin th_i, cos th_i) dth_i|
        th = q0 + t * dq
        return math.hypot(np.sum(-lengths * np.sin(th) * dq), np.sum(lengths * np.cos(th) * dq))

    truth, _ = quad(tip_speed, 0.0, 1.0, epsabs=1e-13, epsrel=1e-13, limit=200)
    segment = np.vstack([q0, q1])
    assert ee_path_length(arm, segment, step=0.05) == pytest.approx(truth, rel=2e-3)
    assert ee_path_length(arm, segment, step=0.001) == pytest.approx(truth, rel=1e-6)
    # chords of the two waypoints alone flatter the path: the resampled value is longer
    assert ee_path_length(arm, segment, step=0.05) > np.linalg.norm(arm.end_effector(q1) - arm.end_effector(q0))


def test_clearance_min_is_min_distance_over_resampled_states() -> None:
    scene = PAPER.scene
    path = np.array([[-1.5708, -1.5708, -1.5708], [0.0, 1.0, 2.0], [1.5708, 1.5708, 1.5708]])
    expected = min(scene.distance(q) for q in resample(path, 0.05))
    assert clearance_min(scene, path) == expected


def test_clearance_min_closed_form() -> None:
    # links 1 and 2 straight up; link 3 turns from up (pi/2) towards the wall x = 1.25 down to theta3 = 0.5 rad.
    # Link 3's box reaches x = cos th3 + (w/2) sin th3, so the clearance 1.25 - cos th3 - 0.02 sin th3 falls
    # monotonically and its minimum is at the end.
    arm = PlanarArm((1.0, 1.0, 1.0), width=0.04)
    scene = Scene(arm, [Wall((1.25, 0.0), (-1.0, 0.0))])
    path = np.array([[math.pi / 2, math.pi / 2, math.pi / 2], [math.pi / 2, math.pi / 2, 0.5]])
    truth = 1.25 - math.cos(0.5) - 0.02 * math.sin(0.5)
    assert clearance_min(scene, path) == pytest.approx(truth, abs=1e-9)
    assert scene.checks == 0  # clearance is not a validity check


def test_path_metrics_uses_the_shared_functions() -> None:
    path = np.array([[-1.5708, -1.5708, -1.5708], [-0.5, 0.3, 2.2], [0.0, 1.0, 2.0], [1.5708, 1.5708, 1.5708]])
    m = path_metrics(PAPER, path, step=0.05)
    fine = resample(path, 0.05)
    assert m["path_length"] == path_length(path)
    assert m["ee_path_length"] == pytest.approx(ee_path_length(PAPER.arm, path, 0.05), rel=1e-15)
    assert m["smoothness"] == smoothness(fine)
    assert m["smoothness_raw"] == smoothness(path)
    assert m["clearance_min"] == clearance_min(PAPER.scene, path, 0.05)
    assert m["waypoints"] == 4


def _two_link(wrap: list[bool] | None) -> Problem:
    """A 2R arm without obstacles, joint 0 continuous when wrap says so."""
    bounds = {"lower": [-math.pi, -math.pi], "upper": [math.pi, math.pi]}
    return parse_problem({"name": "two_link", "arm": {"links": [1.0, 1.0], "width": 0.04},
                          "bounds": {**bounds, **({"wrap": wrap} if wrap else {})},
                          "queries": [{"name": "q", "start": [3.1, 0.0], "goal": [-3.1, 0.1]}]})


def test_path_metrics_of_a_continuous_joint_are_those_of_the_unwrapped_path() -> None:
    """Joint 0 crosses +-pi the short way (3.1 -> -3.1 is 2 pi - 6.2 = 0.0832 rad), then joint 1 turns 0.1 rad: a
    right angle. Every metric equals that of the same path unwrapped by hand on a problem without continuous joints;
    read as reals, the same waypoints go the long way round."""
    wrapped, plain = _two_link([True, False]), _two_link(None)
    path = np.array([[3.1, 0.0], [-3.1, 0.0], [-3.1, 0.1]])
    unwrapped = np.array([[3.1, 0.0], [2 * math.pi - 3.1, 0.0], [2 * math.pi - 3.1, 0.1]])
    m = path_metrics(wrapped, path)
    a, b = 2 * math.pi - 6.2, 0.1
    assert m["path_length"] == pytest.approx(a + b, rel=1e-12)
    assert m["smoothness_raw"] == pytest.approx((math.pi / (a + b)) ** 2, rel=1e-9)  # k = 2 (pi / 2) / (a + b)
    assert m["clearance_min"] == math.inf and m["waypoints"] == 3  # no obstacles
    truth = path_metrics(plain, unwrapped)
    assert m.keys() == truth.keys()
    for key in truth:
        assert m[key] == pytest.approx(truth[key], rel=1e-12), key
    as_reals = path_metrics(plain, path)
    assert as_reals["path_length"] > 6.2 and as_reals["ee_path_length"] > 2 * m["ee_path_length"]


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((0, 3)), np.zeros((2, 3, 1))], ids=["1d", "empty", "3d"])
def test_a_path_is_a_non_empty_2d_array(bad: np.ndarray) -> None:
    for metric in (path_length, smoothness, resample):
        with pytest.raises(ValueError, match=r"a path must have shape \(n >= 1, dof\), got "):
            metric(bad)


def test_resample_sample_count_at_the_edges() -> None:
    """m = ceil(L / step) chords: a unit path at step 0.25 has exactly 4 (L / step = 4.0, no extra sample, and a
    length of exactly 1 is not mistaken for zero), a path shorter than the step only its two endpoints."""
    unit = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert resample(unit, 0.25).tolist() == [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0], [0.75, 0.0], [1.0, 0.0]]
    short = np.array([[0.0, 0.0], [0.01, 0.02]])
    assert resample(short, 0.05).tolist() == short.tolist()


def test_only_wrapped_joints_take_the_short_way_also_for_integer_waypoints() -> None:
    """Joint 0 (wrapped) steps 3 -> -3, i.e. 2 pi - 6 the short way; joint 1 (not wrapped) steps 4 rad, more than pi,
    and keeps it. Integer waypoints give the same as floats."""
    path = np.array([[3, 0], [-3, 4]])
    truth = math.hypot(2 * math.pi - 6, 4.0)
    assert path_length(path, (True, False)) == pytest.approx(truth, rel=1e-12)
    assert path_length(path.astype(float), (True, False)) == pytest.approx(truth, rel=1e-12)


def test_smoothness_of_an_exact_reversal_is_ompls() -> None:
    """cos = 1 exactly (there and back): OMPL adds nothing for it; the right angle after it adds pi^2 / 4."""
    path = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    assert _ompl_path(path).smoothness() == pytest.approx(math.pi**2 / 4, rel=1e-12)
    assert smoothness(path) == pytest.approx(math.pi**2 / 4, rel=1e-12)


@pytest.mark.filterwarnings("error")
def test_repeated_waypoints_raise_no_numpy_warnings() -> None:
    """Three equal waypoints (0/0 and x/0 in the law of cosines), and a zero-length last segment (0/0 in the
    resampling): values as OMPL's, no RuntimeWarning."""
    path = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    assert smoothness(path) == pytest.approx(_ompl_path(path).smoothness(), rel=1e-12)
    assert smoothness(path) == pytest.approx(math.pi**2 / 4, rel=1e-12)
    fine = resample(path, 0.5)
    assert fine.tolist() == [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]


def test_ee_length_and_clearance_follow_the_wrapped_path() -> None:
    """A 2R arm pointing left turns link 0 across +-pi the short way, far from a wall at x = 1.5; as reals link 0
    would swing round through +x, joint 1 to x = 1. With wrap both metrics are those of the path unwrapped by hand."""
    arm = PlanarArm((1.0, 1.0), width=0.04)
    scene = Scene(arm, [Wall((1.5, 0.0), (-1.0, 0.0))])
    path = np.array([[3.1, 3.0], [-3.1, 3.0]])
    unwrapped = np.array([[3.1, 3.0], [2 * math.pi - 3.1, 3.0]])
    wrap = (True, False)
    assert ee_path_length(arm, path, 0.01, wrap) == pytest.approx(ee_path_length(arm, unwrapped, 0.01), rel=1e-12)
    assert ee_path_length(arm, path, 0.01, wrap) < 0.1 < ee_path_length(arm, path, 0.01)
    assert clearance_min(scene, path, 0.01, wrap) == pytest.approx(clearance_min(scene, unwrapped, 0.01), abs=1e-12)
    assert clearance_min(scene, path, 0.01, wrap) > 1.4  # the base, 1.5 m from the wall, is the nearest
    # as reals, at theta_0 = 0: link 1's box (angle 3.0) reaches x = 1 + (w / 2) sin 3.0 next to joint 1
    assert clearance_min(scene, path, 0.01) == pytest.approx(0.5 - 0.02 * math.sin(3.0), abs=1e-4)


def _distance_to_polyline(q: np.ndarray, path: np.ndarray) -> float:
    best = math.inf
    for a, b in zip(path[:-1], path[1:]):
        d = b - a
        t = 0.0 if not d.any() else float(np.clip(np.dot(q - a, d) / np.dot(d, d), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(a + t * d - q)))
    return best


def _arc_positions(samples: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Arc-length position along ``path`` of each sample (samples are in path order)."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    out, j = [], 0
    for q in samples:
        while True:
            a, b = path[j], path[j + 1]
            d = b - a
            t = 0.0 if seg[j] == 0 else float(np.dot(q - a, d) / np.dot(d, d))
            if np.linalg.norm(a + t * d - q) < 1e-9 and -1e-9 <= t <= 1 + 1e-9:
                out.append(cum[j] + t * seg[j])
                break
            j += 1
    return np.array(out)
