"""The speed work of docs/profile.md against independent truth: the adaptive Bogacki-Shampine integrator vs a fine
midpoint reference, the fluid_paper path unchanged, the final hop still collision-checked, the exact wrap test and
max rho vs dense sampling, and the kernels that replaced Python loops vs the Python map views."""

import dataclasses

import numpy as np
import pytest

from fluidbench.bench.metrics import path_length
from fluidbench.planning.contract import Status
from fluidbench.planning.fluid import FluidOptions, FluidPlanner, maps
from fluidbench.planning.fluid.obstacles import build_models
from fluidbench.planning.fluid.superposition import model_distances, place_sources
from fluidbench.planning.fluid.synthesis import unit_directions
from fluidbench.planning.registry import load_preset
from tests import ROOT

STRICT = 0.001


def _preset(name: str) -> FluidPlanner:
    return load_preset(ROOT / "planners" / f"{name}.toml").build()


def _distance_to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Euclidean distance of each point to the polyline through the rows of `line`."""
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("pkj,kj->pk", points[:, None, :] - a[None], ab) / np.maximum((ab * ab).sum(1), 1e-300),
                0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


@pytest.mark.parametrize("query", ["alt_goal", "paper"])
def test_bs23_follows_a_fine_reference_streamline(walls, query):
    """Each accepted step has local error <= error_tol; the waypoints stay within steps x error_tol of a midpoint
    integration of the same field with 100x smaller steps (the streamline itself)."""
    base = FluidOptions(integrator="bs23", max_step_rad=0.5, error_tol_rad=1e-3)
    fine = dataclasses.replace(base, integrator="midpoint", step_rad=2e-4, max_step_rad=2e-4, max_path_rad=20.0)
    q = walls.query(query)
    q0 = q.start + np.array([1e-3, 0.0, 0.0])  # the planner's symmetry break
    paths = {}
    for name, opts in (("bs23", base), ("fine", fine)):
        planner = FluidPlanner(opts)
        planner.setup(walls)
        path, why, _ = planner._integrate(q0, q.goal, int(opts.max_path_rad / opts.step_rad))
        assert why.name == "REACHED"
        paths[name] = path
    steps = len(paths["bs23"]) - 1
    deviation = _distance_to_polyline(paths["bs23"], paths["fine"])
    assert deviation.max() <= steps * base.error_tol_rad
    assert steps < len(paths["fine"]) / 50  # and it takes far fewer steps


def test_fluid_preset_uses_fewer_field_evaluations(walls):
    """The fluid preset (bs23) against the same options with the midpoint scheme, on the paper query."""
    planner = _preset("fluid")
    planner.setup(walls)
    fast = planner.solve(walls.query("paper"), 5.0, 1)
    planner.options = dataclasses.replace(planner.options, integrator="midpoint", max_step_rad=0.1)
    slow = planner.solve(walls.query("paper"), 5.0, 1)
    assert fast.solved and slow.solved
    assert walls.scene.path_valid(fast.path, STRICT)
    assert fast.info["field_evals"] < slow.info["field_evals"] / 2


def test_fluid_paper_path_is_the_published_method_unchanged(walls):
    """The fluid_paper row must not move: waypoints, length and a midway waypoint as produced before the speed work
    (commit da52299, this repository), to 1e-9 rad."""
    result = _preset("fluid_paper")
    result.setup(walls)
    path = result.solve(walls.query("paper"), 5.0, 1).path
    assert len(path) == 804
    assert path_length(path) == pytest.approx(8.239950734464923, abs=1e-9)
    np.testing.assert_allclose(path[400], [1.979596562248522, -1.0297914251879507, -1.0297914251879507], atol=1e-9)


@pytest.mark.parametrize("preset", ["fluid", "fluid_paper"])
def test_final_hop_is_still_collision_checked(walls, preset, monkeypatch):
    """A final hop that the preset's checker rejects gives APPROXIMATE_SOLUTION, never an exact solution through it."""
    planner = _preset(preset)
    planner.setup(walls)
    goal = walls.query("paper").goal
    real = planner._motion_valid

    def hop_collides(a, b):  # every hop onto the goal from elsewhere "collides"
        if np.array_equal(np.asarray(b, float), goal) and not np.array_equal(np.asarray(a, float), goal):
            return False
        return real(a, b)

    monkeypatch.setattr(planner, "_motion_valid", hop_collides)
    result = planner.solve(walls.query("paper"), 5.0, 1)
    assert result.status == Status.APPROXIMATE_SOLUTION
    assert result.message == "final hop to the goal collides"


def test_wall_wraps_matches_dense_sampling():
    rng = np.random.default_rng(3)
    for _ in range(200):
        dim = int(rng.integers(2, 4))
        links = rng.uniform(0.3, 1.4, dim)
        k = rng.uniform(0.05, links.sum())
        directions = np.zeros((20000, 3))
        directions[:, :dim] = unit_directions(dim, 20000)
        sampled = bool(np.any(maps.wall_rho_many(directions, np.r_[links, np.zeros(3 - dim)], k, dim) < 0.0))
        if sampled:  # a sampled wrap is a wrap; the closed form may also find one between the samples
            assert maps.wall_wraps(links, k)
        axes = np.zeros((dim, 3))
        axes[:, :dim] = np.eye(dim)
        on_axis = bool(np.any(maps.wall_rho_many(axes, np.r_[links, np.zeros(3 - dim)], k, dim) < 0.0))
        assert maps.wall_wraps(links, k) == on_axis  # the maximum of G is on an axis


def test_wall_rho_max_is_at_least_the_dense_maximum():
    """R = max rho + 1e-3 must bound rho everywhere (h' >= 1, and |q - c| - R a lower bound on d)."""
    from fluidbench.planning.fluid.obstacles import _exact_row

    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(120):
        dim = int(rng.integers(2, 4))
        links = rng.uniform(0.3, 1.4, dim)
        k = rng.uniform(0.1, links.sum())
        if maps.wall_wraps(links, k):
            continue
        count = 100000 if dim == 3 else 20000
        directions = np.zeros((count, 3))
        directions[:, :dim] = unit_directions(dim, count)
        dense = maps.wall_rho_many(directions, np.r_[links, np.zeros(3 - dim)], k, dim).max()
        _, big_r = _exact_row(links, k, dim, 1.0, "test")
        assert big_r >= dense + 5e-4
        checked += 1
    assert checked > 50


def test_kernels_match_the_python_map_views(walls):
    models = build_models(walls, "exact", joint_limits=True)
    rng = np.random.default_rng(11)
    m = len(models)
    for _ in range(20):
        q0, goal = rng.uniform(-3.0, 3.0, 3), rng.uniform(-3.0, 3.0, 3)
        dists, grads = np.zeros(m), np.zeros((m, 3))
        model_distances(models.kinds, models.rows, models.dims, models.table, q0.copy(), dists, grads)
        sources, sinks = np.zeros((m, 3)), np.zeros((m, 3))
        source_images, sink_images = np.zeros(m, dtype=np.bool_), np.zeros(m, dtype=np.bool_)
        place_sources(models.kinds, models.rows, models.dims, models.table, q0.copy(), goal.copy(), 0.1, sources,
                      sinks, source_images, sink_images)
        for i in range(m):
            view = models.map(i)
            dim = view.dim
            assert dists[i] == view.distance(q0)
            np.testing.assert_array_equal(grads[i, :dim], view.gradient(q0))
            s0, sg = view.inverse(q0), view.inverse(goal)
            np.testing.assert_array_equal(sinks[i, :dim], sg)
            np.testing.assert_allclose(sources[i, :dim], s0 - 0.1 * (sg - s0) / np.linalg.norm(sg - s0), atol=1e-15)
