"""exact_checker against independent truth: FCL (the Scene, with and without its broad phase) and geometry.collides
on random walls, rotated boxes and mixed scenes; the segment kernel against OMPL's own DiscreteMotionValidator
(verdict and check count); OMPL planners give the same path and count with either checker.

Disagreement band: on states placed 1e-14 .. 1e-6 m from the boundary (bisection on geometry.clearance) the exact
kernel and FCL disagreed only where |clearance| <= 2.2e-15 m (geometry.collides: <= 6e-16 m), rounding of the
3-link forward kinematics. BAND_M = 1e-10 m leaves a wide margin; outside it every verdict must be identical.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fluidbench.planning.ompl.planners import OmplPlanner
from fluidbench.planning.ompl.space import (
    ExactMotionValidator,
    array_to_state,
    make_space_information,
    motion_resolution,
)
from fluidbench.world import geometry as G
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import ExactChecker, pack_world, segment_kernel, state_kernel
from fluidbench.world.problem import load_problem, parse_problem
from fluidbench.world.scene import Box, Scene, Wall
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
ARM = PlanarArm((1.0, 0.8, 0.6), width=0.04)
BAND_M = 1e-10
SCENES = 20
STATES = 5_000  # per scene: 100,000 per obstacle kind


def _random_obstacles(rng: np.random.Generator, kind: str) -> list:
    """2 walls on arbitrary lines (any normal direction and length; base free: 0.05 m <= k <= 2.5 m), 2 rotated
    boxes (centre in [-2.5, 2.5]^2 m, sides 0.05 .. 1.2 m, any yaw), or 2 of each."""
    obstacles = []
    for _ in range(2):
        if kind in ("walls", "mixed"):
            a = rng.uniform(-math.pi, math.pi)
            n = np.array([math.cos(a), math.sin(a)])
            k = rng.uniform(0.05, 2.5)
            obstacles.append(Wall(tuple(-k * n), tuple(n * rng.uniform(0.5, 3.0))))
        if kind in ("boxes", "mixed"):
            obstacles.append(Box(tuple(rng.uniform(-2.5, 2.5, 2)), tuple(rng.uniform(0.05, 1.2, 2)),
                                 rng.uniform(-math.pi, math.pi)))
    return obstacles


def _near_boundary(rng: np.random.Generator, obstacles: list, n: int,
                   offsets: tuple[float, ...] = (1e-9, 1e-8, 1e-7, 1e-6)) -> np.ndarray:
    """States `offsets` (1e-9 .. 1e-6 m by default; in clearance, roughly) either side of the boundary of ARM's
    C-obstacles: bisect the clearance's sign change on segments from a free to a colliding state, then step off
    along the segment."""
    Q = rng.uniform(-math.pi, math.pi, (20 * n, 3))
    c = G.clearance(ARM, obstacles, Q)
    a, b = Q[c > 0][:n], Q[c <= 0][:n]
    m = min(len(a), len(b))
    a, b = a[:m], b[:m]
    lo, hi = np.zeros(m), np.ones(m)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        free = G.clearance(ARM, obstacles, a + mid[:, None] * (b - a)) > 0
        lo, hi = np.where(free, mid, lo), np.where(free, hi, mid)
    d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    edge = a + lo[:, None] * (b - a)
    return np.vstack([edge + s * eps * d for eps in offsets for s in (-1.0, 1.0)])


@pytest.mark.parametrize("kind", ["walls", "boxes", "mixed"])
def test_exact_state_check_matches_fcl_and_geometry(kind: str) -> None:
    rng = np.random.default_rng({"walls": 11, "boxes": 12, "mixed": 13}[kind])
    free = state_kernel(ARM.dof)
    total = excluded = near_total = collisions = 0
    for _ in range(SCENES):
        obstacles = _random_obstacles(rng, kind)
        world = pack_world(ARM, obstacles)
        Q = np.vstack([rng.uniform(-math.pi, math.pi, (STATES, 3)), _near_boundary(rng, obstacles, 50)])
        exact = np.array([free(q, world) for q in map(tuple, Q.tolist())])
        clearance = G.clearance(ARM, obstacles, Q)
        outside = ~(np.abs(clearance) < BAND_M)
        for broadphase in (True, False):
            is_valid = Scene(ARM, obstacles, broadphase=broadphase).is_valid
            fcl = np.array([is_valid(q) for q in Q.tolist()])
            np.testing.assert_array_equal(exact[outside], fcl[outside], err_msg=f"{kind}, broadphase={broadphase}")
        np.testing.assert_array_equal(exact[outside], ~G.collides(ARM, obstacles, Q)[outside])
        total += len(Q)
        excluded += int((~outside).sum())
        near_total += len(Q) - STATES
        collisions += int((~exact).sum())
    print(f"{kind}: {total} states ({near_total} near the boundary), {excluded} within {BAND_M:g} m excluded")
    assert total - near_total >= 100_000
    assert 0.05 * total < collisions < 0.95 * total  # both verdicts are well represented
    assert excluded <= 0.001 * total


def test_checkers_share_one_compiled_entry_point_per_dof() -> None:
    """Building a checker (every setup does) reuses the specialisation compiled for its dof instead of parsing
    the signature again, and both dofs stay distinct specialisations."""
    a, b = ExactChecker(load_problem(ROOT / "problems" / "paper_walls.toml")), ExactChecker(
        load_problem(ROOT / "problems" / "paper_walls.toml"))
    assert a.free is b.free is state_kernel(3) and a.segment is b.segment is segment_kernel(3)
    assert state_kernel(2) is not state_kernel(3)
    assert state_kernel(2)((0.0, 0.0), pack_world(PlanarArm((1.0, 1.0), 0.04), [])) is True


def test_corner_to_corner_contacts_reach_the_separating_axis_test() -> None:
    """A box whose corner faces a link's corner along the link's diagonal, 1 mm into or out of it: the two centres
    are then within a millimetre of the bounding-circle limit r_link + r_box, where the broad phase must still hand
    the pair to the separating-axis test (a tighter pre-test would call the overlapping ones free)."""
    rng = np.random.default_rng(21)
    free = state_kernel(ARM.dof)
    verdicts = []
    for _ in range(400):
        q = rng.uniform(-math.pi, math.pi, 3)
        link = int(rng.integers(0, 3))
        centre = G.link_frames(ARM, q[None])[0][0, link]
        corner = G.link_corners(ARM, q[None])[0, link, int(rng.integers(0, 4))]
        d = (corner - centre) / np.linalg.norm(corner - centre)  # outwards along the link's diagonal
        size = rng.uniform(0.05, 0.6, 2)
        gap = float(rng.choice([-1e-3, 1e-3]))
        yaw = math.atan2(-d[1], -d[0]) - math.atan2(size[1], size[0])  # the box corner (+h1, +h2) faces the link
        box = Box(tuple(corner + d * (gap + 0.5 * math.hypot(*size))), tuple(size), yaw)
        if np.min(np.abs(G.clearance(ARM, [box], q[None]))) < BAND_M:
            continue
        exact = free(tuple(q), pack_world(ARM, [box]))
        assert exact == (not G.collides(ARM, [box], q[None])[0]), (q.tolist(), link, box)
        verdicts.append((gap, exact))
    assert sum(1 for gap, ok in verdicts if gap < 0 and not ok) > 100  # overlapping corners found colliding
    assert sum(1 for gap, ok in verdicts if gap > 0 and ok) > 50  # and separated ones free


def test_non_finite_and_counting() -> None:
    checker = ExactChecker(PAPER)
    PAPER.scene.reset_checks()
    down = [-math.pi / 2] * 3
    assert checker.is_valid(down) and checker.is_valid(np.array(down))
    assert not checker.is_valid([0.0, 0.0, 0.0])  # straight along +x through the wall at x = 1.25 m
    assert not checker.is_valid([math.nan, -math.pi / 2, -math.pi / 2])
    assert not checker.is_valid([-math.pi / 2, math.inf, -math.pi / 2])
    assert PAPER.scene.checks == 5
    with pytest.raises(ValueError):
        checker.is_valid([0.0, 0.0])


def _segment_problem(rng: np.random.Generator, specks: bool = False):
    """The test arm among random walls and boxes (or, with ``specks``, 6 boxes of 1-3 cm, so that a motion's
    invalid states are a few consecutive ones and the count pins the order they are checked in), as a Problem."""
    if specks:
        obstacles = [Box(tuple(rng.uniform(-2.0, 2.0, 2)), tuple(rng.uniform(0.01, 0.03, 2)), rng.uniform(-3, 3))
                     for _ in range(6)]
    else:
        obstacles = _random_obstacles(rng, "mixed")
    Q = rng.uniform(-math.pi, math.pi, (100, 3))
    q = Q[~G.collides(ARM, obstacles, Q)][0].tolist()  # a problem needs a query: one free state, twice
    data = {"name": "segments", "arm": {"links": list(ARM.links), "width": ARM.width},
            "obstacles": [{"type": "wall", "point": list(o.point), "normal": list(o.normal)} if isinstance(o, Wall)
                          else {"type": "box", "center": list(o.center), "size": list(o.size), "yaw": o.yaw}
                          for o in obstacles],
            "queries": [{"name": "q", "start": q, "goal": q}]}
    return parse_problem(data)


@pytest.mark.parametrize("factor", [1, 3])
def test_segment_kernel_matches_ompl_discrete_motion_validator(factor: int) -> None:
    """OMPL's DiscreteMotionValidator with a counting Python state checker vs the compiled segment: same verdict and
    the same number of states checked (which pins OMPL's order: the count is that of the first invalid state)."""
    rng = np.random.default_rng(20 + factor)
    verdicts, interior_hits = [], 0
    for trial in range(10):
        problem = _segment_problem(rng, specks=trial % 2 == 1)
        checker = ExactChecker(problem)
        scene = problem.scene
        si = make_space_information(problem, 0.01, "exact", compiled_motions=False)  # OMPL's own validator
        space = si.getStateSpace()
        space.setValidSegmentCountFactor(factor)
        si.setup()
        assert not isinstance(si.getMotionValidator(), ExactMotionValidator)
        longest = space.getLongestValidSegmentLength()
        s1, s2 = si.allocState(), si.allocState()
        for _ in range(200):
            q1 = rng.uniform(-math.pi, math.pi, 3)
            q2 = q1 + rng.normal(0.0, rng.choice([0.003, 0.05, 0.5, 2.0]), 3) * rng.integers(0, 2)
            q2 = np.clip(q2, -math.pi, math.pi)
            array_to_state(si, q1, s1)
            array_to_state(si, q2, s2)
            scene.reset_checks()
            ompl_valid = si.checkMotion(s1, s2)
            ompl_checks = scene.checks
            scene.reset_checks()
            assert checker.motion_valid(q1, q2, longest, factor) == ompl_valid
            assert scene.checks == ompl_checks
            verdicts.append(ompl_valid)
            interior_hits += not ompl_valid and ompl_checks > 2
    assert 0.1 < np.mean(verdicts) < 0.9
    assert interior_hits >= 20  # invalid motions found past the first midpoint: they depend on the order


def test_motion_validator_matches_ompl_validator_in_the_space() -> None:
    """The installed ExactMotionValidator vs OMPL's validator (same exact state checker) through si.checkMotion."""
    rng = np.random.default_rng(31)
    problem = _segment_problem(rng, specks=True)
    scene = problem.scene
    compiled = make_space_information(problem, 0.02, "exact")
    reference = make_space_information(problem, 0.02, "exact", compiled_motions=False)
    assert isinstance(compiled.getMotionValidator(), ExactMotionValidator)
    for _ in range(300):
        q1, q2 = rng.uniform(-math.pi, math.pi, (2, 3))
        counts, verdicts = [], []
        for si in (compiled, reference):
            scene.reset_checks()
            verdicts.append(si.checkMotion(array_to_state(si, q1), array_to_state(si, q2)))
            counts.append(scene.checks)
        assert verdicts[0] == verdicts[1] and counts[0] == counts[1]


@pytest.mark.parametrize("resolution", [None, "ompl"])
def test_rrtconnect_same_tree_with_either_checker(resolution) -> None:
    query = PAPER.query("paper")
    runs = []
    for checker in ("fcl", "exact"):
        planner = OmplPlanner("og.RRTConnect", {}, False, "rrtconnect", checker=checker, resolution_rad=resolution)
        planner.setup(PAPER)
        assert planner.checker == checker
        PAPER.scene.reset_checks()
        result = planner.solve(query, 10.0, 7)
        assert result.path is not None
        runs.append((result.path, PAPER.scene.checks, result.info["graph_states"], planner.resolution_rad))
    (p_fcl, c_fcl, n_fcl, r_fcl), (p_ex, c_ex, n_ex, r_ex) = runs
    np.testing.assert_array_equal(p_fcl, p_ex)
    assert c_fcl == c_ex > 0 and n_fcl == n_ex
    assert r_fcl == r_ex == (0.01 if resolution is None else pytest.approx(0.01 * 2 * math.pi * math.sqrt(3)))


def _wrap_problem():
    return parse_problem({
        "name": "wrap_walls",
        "arm": {"links": [1.0, 1.0, 1.0]},
        "bounds": {"lower": [-math.pi] * 3, "upper": [math.pi] * 3, "wrap": [True, False, True]},
        "obstacles": [{"type": "wall", "point": [1.25, 0.0], "normal": [-1.0, 0.0]},
                      {"type": "box", "center": [-1.6, 0.3], "size": [0.4, 0.5], "yaw": 0.3}],
        "queries": [{"name": "q", "start": [-1.5708, -1.5708, -1.5708], "goal": [1.5708, 1.5708, 1.5708]}],
    })


def test_compound_wrapped_space_with_the_exact_checker() -> None:
    problem = _wrap_problem()
    si = make_space_information(problem, checker="exact")
    assert si.getStateSpace().isCompound() and not isinstance(si.getMotionValidator(), ExactMotionValidator)
    runs = []
    for checker in ("fcl", "exact"):
        planner = OmplPlanner("og.RRTConnect", checker=checker)
        planner.setup(problem)
        problem.scene.reset_checks()
        result = planner.solve(problem.query("q"), 10.0, 3)
        runs.append((result.path, problem.scene.checks))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1] > 0
    # OMPL's default on a compound: each subspace 0.01 of its own extent (SO2: pi; R^1 [-pi, pi]: 2 pi)
    assert motion_resolution(problem, "ompl") == pytest.approx(0.01 * 2 * math.pi)


def test_last_valid_planners_keep_ompls_validator() -> None:
    """og.PRM calls checkMotion(s1, s2, lastValid), which the bindings never pass to Python: OMPL's validator."""
    for name, compiled in (("og.PRM", False), ("og.PRMstar", False), ("og.RRTstar", True), ("og.BITstar", True)):
        planner = OmplPlanner(name, checker="exact")
        planner.setup(PAPER)
        assert isinstance(planner._si.getMotionValidator(), ExactMotionValidator) == compiled, name


def test_bad_checker_and_resolution_are_refused() -> None:
    with pytest.raises(ValueError, match="allowed: 'fcl', 'exact'"):
        make_space_information(PAPER, checker="Exact")
    with pytest.raises(ValueError, match="allowed"):
        OmplPlanner("og.RRTConnect", checker="fcl2")
    for bad in ("omp", 0.0, -1.0, math.nan, True):
        with pytest.raises(ValueError, match="resolution_rad"):
            make_space_information(PAPER, bad)
    assert motion_resolution(PAPER, 0.05) == 0.05 and motion_resolution(PAPER) == PAPER.resolution_rad
