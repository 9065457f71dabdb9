"""Grid synthesis of S-space models (`box_model="grid"`, kept for comparison with the ray-cast models): conservative occupancy, the log-sum-exp star hull (numba vs numpy), coverage of
every FCL collision, the shell map's round trip and Jacobian, and the wall fallback for sets that wrap around."""


import numpy as np
import pytest

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.obstacles import SetWrapsAround, _Blocks, _wall_models, build_models
from fluidbench.planning.fluid.synthesis import SynthesisOptions, envelope, occupancy, unit_directions
from fluidbench.world.geometry import box_clearance
from fluidbench.world.problem import load_problem, parse_problem
from tests import ROOT

RNG = np.random.default_rng(11)


@pytest.fixture(scope="module")
def box_problem():
    return load_problem(ROOT / "problems" / "examples" / "box_above.toml")


@pytest.fixture(scope="module")
def box_models(box_problem):
    return build_models(box_problem, "exact", box_model="grid")


def test_occupancy_is_conservative(box_problem):
    """Every configuration whose link 3 touches the box lies in an occupied cell (Lipschitz slack)."""
    arm, box = box_problem.arm, box_problem.obstacles[0]
    lower, upper = box_problem.bounds.lower, box_problem.bounds.upper
    occupied, axes, width = occupancy(arm, box, 3, lower, upper, 24, 0.005)
    q = RNG.uniform(lower, upper, size=(20000, 3))
    hits = box_clearance(arm, box, q)[:, 2] < 0.005
    cell = np.clip(((q - lower) / width).astype(int), 0, 23)
    assert hits.sum() > 100
    assert occupied[tuple(cell[hits].T)].all()


def test_star_table_rho_matches_numpy_envelope(box_models):
    opts = SynthesisOptions()
    for i in np.nonzero(box_models.kinds == maps.STAR_TABLE)[0][:4]:
        view = box_models.map(i)
        first, count = int(view.row[3]), int(view.row[4])
        dirs, hull = box_models.table[first:first + count, :view.dim], box_models.table[first:first + count, 3]
        u = unit_directions(view.dim, 50)
        reference = envelope(u, dirs, hull, opts)
        ours = np.array([view.rho(x) for x in u])
        np.testing.assert_allclose(ours, reference, rtol=1e-12, atol=1e-12)
        assert view.row[7] >= reference.max()  # R >= max rho keeps the shell map one-to-one


def test_box_models_cover_every_fcl_collision(box_problem, box_models):
    q = RNG.uniform(box_problem.bounds.lower, box_problem.bounds.upper, size=(1500, 3))
    invalid = np.array([not box_problem.scene.is_valid(x) for x in q])
    inside = np.array([min(box_models.map(i).distance(x) for i in range(len(box_models))) < 0 for x in q[invalid]])
    assert invalid.sum() > 20 and inside.all()


def test_star_table_map_round_trip_and_jacobian(box_models):
    view = box_models.map(int(np.nonzero(box_models.kinds == maps.STAR_TABLE)[0][0]))
    c, big_r = view.row[: view.dim], view.row[7]
    for _ in range(20):
        u = RNG.normal(size=view.dim)
        s = c + big_r * RNG.uniform(1.0, 2.0) * u / np.linalg.norm(u)
        np.testing.assert_allclose(view.inverse(view.forward(s)), s, atol=1e-10)
        h = 1e-6
        fd = np.stack([(view.forward(s + h * e) - view.forward(s - h * e)) / (2 * h) for e in np.eye(view.dim)], 1)
        np.testing.assert_allclose(view.jacobian(s), fd, atol=1e-6)
    # the ball's surface maps onto rho(u)
    u = unit_directions(view.dim, 30)
    for x in u:
        assert abs(view.distance(view.forward(c + big_r * x))) < 1e-10


def test_a_wall_whose_set_wraps_around_is_synthesised():
    """Links 2 + 3 reach this wall even with link 1 pointing away: no ball model, grid pieces instead."""
    import tomllib

    text = ('name = "close"\n[arm]\nlinks = [0.7, 1.2, 1.1]\n[[obstacles]]\ntype = "wall"\npoint = [1.0, 0.0]\n'
            'normal = [-1.0, 0.0]\n[[queries]]\nname = "q"\nstart = [3.0, 3.0, 3.0]\ngoal = [2.9, 3.0, 3.0]\n')
    problem = parse_problem(tomllib.loads(text))
    models = build_models(problem, "exact", box_model="grid")
    assert all("(grid)" in name for name in models.names)
    assert all("(ray)" in name for name in build_models(problem, "exact").names)
    for wall_rho in ("newton", "table"):
        with pytest.raises(SetWrapsAround):
            _wall_models(problem, problem.obstacles[0], 0, "exact", 0.005, 1.0, wall_rho, _Blocks())
