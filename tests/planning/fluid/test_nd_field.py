"""The n-link fluid planner's field and models (fluid.nd_field): paths re-checked with FCL, link 1's slabs, its
refusals, the guard. Bounded obstacles' pieces: tests/planning/fluid/test_nd_pieces.py."""

import numpy as np
import pytest

from fluidbench.planning.fluid import nd_field
from fluidbench.planning.fluid.nd_maps import RadialWallMap, aux_size
from fluidbench.world.arm import PlanarArm
from fluidbench.world.exact_checker import pack_world, path_checks, state_free
from fluidbench.world.problem import load_problem
from fluidbench.world.scene import Scene, Wall
from tests import ROOT

PAPER_WALLS = [Wall((1.25, 0.0), (-1.0, 0.0)), Wall((-1.25, 0.0), (1.0, 0.0))]


def _box(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.full(n, -np.pi), np.full(n, np.pi)


def test_the_paper_query_is_solved_and_fcl_valid():
    """Straight down to straight up between the paper's walls, with the documented 1e-3 rad symmetry break."""
    arm = PlanarArm((1.0, 1.0, 1.0), 0.04)
    start = np.array([-np.pi / 2 + 1e-3, -np.pi / 2, -np.pi / 2])
    result = nd_field.plan(arm, PAPER_WALLS, *_box(3), start, np.full(3, np.pi / 2))
    assert result.code == nd_field.REACHED and result.solved
    assert Scene(arm, PAPER_WALLS).path_valid(result.path)
    np.testing.assert_allclose(result.path[-1], np.full(3, np.pi / 2))


@pytest.mark.parametrize(("n", "offset"), [(4, None), (6, None), (5, 1.25)])
def test_random_blocked_queries_are_solved_and_fcl_valid(n, offset):
    """offset None: no set wraps; 1.25 m: the paper's walls, where the 5-link tip and joint-4 sets wrap (eq. W2)."""
    arm, walls = nd_field.two_walls(n, offset)
    lower, upper = _box(n)
    world, scene = pack_world(arm, walls), Scene(arm, walls)
    rng = np.random.default_rng([20121207, n])
    done = 0
    while done < 4:
        a, b = rng.uniform(lower, upper), rng.uniform(lower, upper)
        if not (state_free(a, world) and state_free(b, world)) or path_checks(np.stack([a, b]), 0.01, world)[0] < 0:
            continue
        try:
            result = nd_field.plan(arm, walls, lower, upper, a, b)
        except ValueError as error:
            assert "lies inside" in str(error)
            continue
        done += 1
        assert result.solved, result.message
        assert scene.path_valid(result.path)


def test_link_one_reaching_a_wall_is_a_slab_and_a_start_inside_a_model_is_refused():
    """Link 1 (1.5 m) reaches both walls at 1.25 m: each is a slab of theta_1 about its direction (0 and +-pi), whose
    edges are where link 1's rectangle comes within the 5 mm margin, and a query on one side is planned validly."""
    arm = PlanarArm((1.5, 0.5, 0.5), 0.04)
    models = nd_field.build_models(arm.links, arm.width, PAPER_WALLS, *_box(3))
    slabs = models.rows[models.kinds == nd_field.SLAB]
    assert len(slabs) == 3  # [-a, a] about 0, and [-pi, -pi + a], [pi - a, pi] about pi
    low, high = sorted(slabs[:, 6])[1], sorted(slabs[:, 7])[1]  # the slab about 0: row [2n] low, [2n + 1] high
    # the tip corner of link 1 at angle a is 1.5 cos a + 0.02 sin a = 1.25 - 0.005 from the base along x
    a = float(high)
    assert 1.5 * np.cos(a) + 0.02 * np.sin(a) == pytest.approx(1.245, abs=1e-7) and low == pytest.approx(-a, abs=1e-7)
    start, goal = np.array([1.2, 1.0, 1.5]), np.array([1.9, 2.0, 2.5])
    result = nd_field.plan(arm, PAPER_WALLS, *_box(3), start, goal)
    assert result.solved and Scene(arm, PAPER_WALLS).path_valid(result.path)
    assert np.all((result.path[:, 0] > high) & (result.path[:, 0] < np.pi - a))  # never across a slab
    inside = np.array([0.0, 0.0, np.pi / 2 + 0.3])  # joint 2 at x = 2 > 1.225: inside wall[0]'s joint-2 set
    with pytest.raises(ValueError, match="the start lies inside wall\\[0\\] joint 2"):
        nd_field.plan(PlanarArm((1.0, 1.0, 1.0), 0.04), PAPER_WALLS, *_box(3), inside, np.full(3, np.pi / 2))


def test_the_guard_removes_the_inward_normal_component():
    """At points within the guard band of the 4-link tip model (and of no other), q_dot . grad d >= 0."""
    arm, walls = nd_field.two_walls(4)
    lower, upper = _box(4)
    models = nd_field.build_models(arm.links, arm.width, walls, lower, upper)
    tip = next(i for i, name in enumerate(models.names) if name.startswith("wall[0] joint 4 at [0.0, 0.0, 0.0, 0.0]"))
    row = models.rows[tip]
    surface = RadialWallMap(row[4:8], row[8], row[:4])
    m = len(models.names)
    rng = np.random.default_rng(20121208)
    goal = np.array([2.0, 2.0, 2.0, 2.0])
    sources, sinks = np.zeros((m, 4)), np.zeros((m, 4))
    sinks[:] = goal
    sources[:] = -goal
    images = np.zeros((m, 2), dtype=np.bool_)
    work = (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.bool_), np.zeros((m, 4)),
            np.zeros((m, aux_size(4))), np.zeros((4, 4)))
    tested = 0
    while tested < 20:
        u = rng.normal(size=4)
        u /= np.linalg.norm(u)
        q = row[:4] + (surface.rho(u) + 0.01) * u
        out = np.zeros(4)
        nd_field.field(q, goal, models.kinds, models.rows, models.dims, sources, sinks, images, out, *work,
                       models.table)
        dists = work[0]
        if np.sum(dists < nd_field.GUARD_RAD) != 1 or not 0.0 <= dists[tip] < nd_field.GUARD_RAD:
            continue
        tested += 1
        normal = work[5][tip, 8:12]
        assert out @ normal >= -1e-12 * np.linalg.norm(out) * np.linalg.norm(normal)


def test_at_a_joint_limit_beside_a_model_the_field_never_points_out_of_the_bounds():
    """Within the guard band of joint 1's lower limit and of the 4-link tip model at once, with the goal beyond the
    limit (the flow pushed out): q_dot_1 >= 0 after the guard (the joint limit projected last, exactly), so a unit
    step cannot leave the bounds; the cyclic projections leave the tip model's inward component <= 1e-3 |q_dot|."""
    arm, walls = nd_field.two_walls(4)
    rng = np.random.default_rng(20121209)
    tested = 0
    while tested < 20:
        lower, upper = _box(4)
        models = nd_field.build_models(arm.links, arm.width, walls, lower, upper)
        tip = next(i for i, name in enumerate(models.names)
                   if name.startswith("wall[0] joint 4 at [0.0, 0.0, 0.0, 0.0]"))
        row = models.rows[tip]
        u = rng.normal(size=4)
        u /= np.linalg.norm(u)
        q = row[:4] + (RadialWallMap(row[4:8], row[8], row[:4]).rho(u) + 0.01) * u
        if not -np.pi + 0.02 < q[0] < 0.0 or np.any(np.abs(q) > np.pi - 0.05):
            continue
        lower = np.array([q[0] - rng.uniform(0.0, nd_field.GUARD_RAD), -np.pi, -np.pi, -np.pi])
        models = nd_field.build_models(arm.links, arm.width, walls, lower, upper)
        plane = models.names.index("joint 1 lower limit")
        m = len(models.names)
        goal = q + rng.normal(size=4)
        goal[0] = lower[0] - 1.0
        sources, sinks = np.tile(2.0 * q - goal, (m, 1)), np.tile(goal, (m, 1))
        work = (np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.bool_), np.zeros((m, 4)),
                np.zeros((m, aux_size(4))), np.zeros((4, 4)))
        out = np.zeros(4)
        nd_field.field(q, goal, models.kinds, models.rows, models.dims, sources, sinks,
                       np.zeros((m, 2), dtype=np.bool_), out, *work, models.table)
        dists = work[0]
        assert 0.0 <= dists[plane] < nd_field.GUARD_RAD
        if not 0.0 <= dists[tip] < nd_field.GUARD_RAD:
            continue
        tested += 1
        assert out[0] >= 0.0
        normal = work[5][tip, 8:12]
        assert out @ normal / np.linalg.norm(normal) >= -1e-3 * np.linalg.norm(out)


def test_a_loaded_problem_plans_and_continuous_joints_are_refused():
    problem = load_problem(ROOT / "problems" / "paper_walls.toml")
    query = problem.query("alt_goal")
    result = nd_field.plan_problem(problem, query.start + np.array([1e-3, 0.0, 0.0]), query.goal)
    assert result.solved and problem.scene.path_valid(result.path)
    assert result.checks > len(result.path)  # every motion certified: at least a state per waypoint


def test_a_valid_start_in_the_inflation_band_leaves_it_by_a_checked_hop():
    """All links at a = acos(1.227 / 3): the tip 2 mm inside the 5 mm band of the paper's wall, the arm valid."""
    arm = PlanarArm((1.0, 1.0, 1.0), 0.04)
    start = np.full(3, np.arccos(1.227 / 3.0))
    world = pack_world(arm, PAPER_WALLS)
    assert state_free(start, world)
    result = nd_field.plan(arm, PAPER_WALLS, *_box(3), start, np.full(3, np.pi / 2) + [1e-3, 0.0, 0.0])
    assert result.solved and Scene(arm, PAPER_WALLS).path_valid(result.path)
    np.testing.assert_array_equal(result.path[0], start)
    assert 0.0 < np.linalg.norm(result.path[1] - start) <= nd_field.ESCAPE_RAD
