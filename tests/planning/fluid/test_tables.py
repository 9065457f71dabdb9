"""The tabulated wall radius (planning/fluid/tables.py, maps.WALL_TABLE) against the exact root: the proved bound
holds on dense random directions (the model radius is never below the exact one, and never above it by more than
twice the inflation), R bounds it, the gradient is the exact model's, one table serves every image, and the planner
with tabulated radii solves what the Newton solve does, validly."""

import dataclasses

import numba as nb
import numpy as np
import pytest

from fluidbench.planning.fluid import maps, tables
from fluidbench.planning.fluid.obstacles import TABLE_K_MAX_RAD, _exact_row, _table_row, _Blocks, build_models
from fluidbench.planning.fluid.synthesis import unit_directions
from fluidbench.planning.registry import load_preset
from fluidbench.world.problem import load_problem
from tests import ROOT

STRICT = 0.001


@nb.njit
def _rhos(directions: np.ndarray, row: np.ndarray, dim: int, table: np.ndarray) -> np.ndarray:
    """The tabulated model's rho at every row of directions (unit, zero-padded to 3)."""
    out = np.empty(directions.shape[0])
    grad = np.zeros(3)
    for j in range(directions.shape[0]):
        out[j] = maps.model_rho(maps.WALL_TABLE, row, dim, directions[j], grad, table)
    return out


def _sets(count: int, seed: int):
    """Random wall joint sets (links, k, dim) that do not wrap around an axis."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        dim = int(rng.integers(2, 4))
        links = rng.uniform(0.3, 1.4, dim)
        k = rng.uniform(0.1, links.sum())
        if not maps.wall_wraps(links, k):
            out.append((links, k, dim))
    return out


def _models(links: np.ndarray, k: float, dim: int) -> tuple[maps.ModelMap, maps.ModelMap, float] | None:
    """(tabulated, exact) maps of one set about the origin and the table's proved inflation, or None: no table."""
    blocks = _Blocks()
    row, big_r, code = _table_row(links, k, dim, 1.0, "test", blocks)
    if code != maps.WALL_TABLE:
        return None
    table = blocks.table()
    exact, _ = _exact_row(links, k, dim, 1.0, "test")
    first = int(row[9])
    n1 = int(table[first, 0]) + 1
    values = table[first + 1 :].ravel()[: 2 * dim * n1 ** (dim - 1)]
    return maps.ModelMap(maps.WALL_TABLE, row, dim, table), maps.ModelMap(maps.RADIAL_WALL, exact, dim), values[1::2].max()


@pytest.mark.parametrize("seed", [1, 2])
def test_the_tabulated_radius_is_within_its_proved_bound(seed):
    """0 <= rho_table(u) - rho(u) <= 2 K on dense directions (20 000 random ones per set), rho the exact root
    (safeguarded Newton to 1e-13), K the table's largest inflation; and R >= every radius."""
    checked = 0
    worst = 0.0
    rng = np.random.default_rng(seed)
    for links, k, dim in _sets(12, seed):
        found = _models(links, k, dim)
        if found is None:  # near-wrap sets keep the Newton solve (their bound exceeds TABLE_K_MAX_RAD)
            continue
        table, exact, inflation = found
        assert 0.0 < inflation <= TABLE_K_MAX_RAD
        directions = np.zeros((20000 + dim + 200, 3))
        directions[:20000, :dim] = rng.normal(size=(20000, dim))
        directions[20000:, :dim] = np.vstack([np.eye(dim), unit_directions(dim, 200)])  # the axes, and regularly
        directions /= np.linalg.norm(directions, axis=1)[:, None]
        mine = _rhos(directions, table.row, dim, table.table)
        truth = maps.wall_rho_many(directions, exact.row[3:6].copy(), float(exact.row[6]), dim)
        excess = mine - truth
        assert excess.min() >= 0.0, (links, k, dim)
        assert excess.max() <= 2.0 * inflation + 1e-12, (links, k, dim)
        assert table.row[7] >= mine.max()
        worst = max(worst, float(excess.max()))
        checked += 1
    assert checked >= 8
    assert worst < 2 * TABLE_K_MAX_RAD


def test_the_gradient_is_the_exact_models():
    """The tangential gradient of rho from the Newton step's sines agrees with the exact model's to the table's
    accuracy (the same implicit-function formula, at sines within ~1e-6 of those at the root)."""
    links, k, dim = np.array([1.0, 1.0, 1.0]), 1.225, 3
    table, exact, _ = _models(links, k, dim)
    rng = np.random.default_rng(3)
    for u in rng.normal(size=(200, 3)):
        q = 2.0 * u / np.linalg.norm(u)
        np.testing.assert_allclose(table.gradient(q), exact.gradient(q), atol=1e-4)


def test_one_table_serves_every_image_of_a_set():
    """paper_walls: 14 wall models (tips and columns with their 2 pi images, two walls at the same distance) read
    two tables: one of the tip's set, one of the column's."""
    models = build_models(load_problem(ROOT / "problems" / "paper_walls.toml"), "exact", wall_rho="table")
    walls = models.kinds == maps.WALL_TABLE
    assert walls.sum() == 14
    assert len(set(models.rows[walls, 9].tolist())) == 2


@pytest.mark.parametrize("query", ["paper", "alt_goal"])
def test_tabulated_and_newton_radii_plan_alike(query):
    """The fluid preset with either radius solves the paper queries with strictly valid paths and about the same
    number of field evaluations."""
    walls = load_problem(ROOT / "problems" / "paper_walls.toml")
    evals = {}
    for wall_rho in ("table", "newton"):
        planner = load_preset(ROOT / "planners" / "fluid.toml").build()
        planner.options = dataclasses.replace(planner.options, wall_rho=wall_rho)
        planner.setup(walls)
        result = planner.solve(walls.query(query), 5.0, 1)
        assert result.solved and walls.scene.path_valid(result.path, STRICT)
        evals[wall_rho] = result.info["field_evals"]
    assert abs(evals["table"] - evals["newton"]) <= 0.2 * evals["newton"]


def test_block_rows_hold_the_node_values():
    for dim, cells in ((2, 16), (3, 16), (3, 24)):
        assert 4 * (tables.block_rows(dim, cells) - 1) >= 2 * dim * (cells + 1) ** (dim - 1)
