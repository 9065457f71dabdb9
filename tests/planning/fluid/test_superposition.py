"""fluid.superposition.field: the eq. 5 weights against a direct evaluation of the formula, their two-model limits
and scaling, and the far-model cull (culled weights below the documented 1e-4; the culled field's direction equals
the full field's, evaluated here term by term)."""

from __future__ import annotations

import numpy as np
import pytest

from fluidbench.planning.fluid import maps
from fluidbench.planning.fluid.obstacles import ObstacleModels, build_models
from fluidbench.planning.fluid.superposition import CULL, D_CEIL, D_FLOOR, Models, Placement, field, field_work
from fluidbench.world.problem import load_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")
MODELS = build_models(PAPER, "exact", 0.005, 1.0, joint_limits=True)
QUERY = PAPER.query("paper")
DOCUMENTED_CULL = 1e-4  # the module docstring's relative weight below which a term is skipped


def eq5(d: np.ndarray) -> np.ndarray:
    """alpha_i = prod_{j != i} d_j^4 / (d_i^4 + d_j^4) with d clamped to [D_FLOOR, D_CEIL], scaled to a max of 1."""
    c = np.clip(d, D_FLOOR, D_CEIL) ** 4
    alpha = np.array([np.prod([c[j] / (c[i] + c[j]) for j in range(len(c)) if j != i]) for i in range(len(c))])
    return alpha / alpha.max()


def flow_ends(models: ObstacleModels, start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, ...]:
    """Source (0.1 rad behind the start) and sink (at the goal) per model in its S-space, as FluidPlanner places them."""
    m = len(models)
    sources, sinks = np.zeros((m, 3)), np.zeros((m, 3))
    source_images, sink_images = np.zeros(m, dtype=np.bool_), np.zeros(m, dtype=np.bool_)
    for i in range(m):
        view = models.map(i)
        s0, sg = view.inverse(start), view.inverse(goal)
        source = s0 - 0.1 * (sg - s0) / max(np.linalg.norm(sg - s0), 1e-12)
        sources[i, : view.dim], sinks[i, : view.dim] = source, sg
        ball = models.kinds[i] != maps.FREE
        source_images[i] = ball and np.linalg.norm(source - models.rows[i, : view.dim]) > models.rows[i, 7]
        sink_images[i] = ball
    return sources, source_images, sinks, sink_images


def evaluate(models: ObstacleModels, q: np.ndarray, keep: slice | None = None) -> tuple[np.ndarray, ...]:
    """field() at q for the paper query (guard off): (velocity, d, alpha, skipped); ``keep`` = a subset of models."""
    keep = keep or slice(None)
    kinds, rows, dims = models.kinds[keep], models.rows[keep], models.dims[keep]
    ends = [a[keep] for a in flow_ends(models, QUERY.start, QUERY.goal)]
    out, work = np.zeros(len(q)), field_work(len(kinds))
    field(np.array(q, dtype=float), np.array(QUERY.goal, dtype=float), Models(kinds, rows, dims, models.table),
          Placement(*ends, 1.0, 1.0, 0.0), 0.0, out, work)
    return out, work.dists, work.alphas, work.skipped


def planes(b: tuple[float, ...]) -> ObstacleModels:
    """Lower-limit planes theta_i = b_i (one per entry): model i's distance is exactly q_i - b_i."""
    rows = np.zeros((len(b), maps.ROW))
    for i, value in enumerate(b):
        rows[i, 3], rows[i, 4], rows[i, 5] = i, 1.0, value
    return ObstacleModels(kinds=np.full(len(b), maps.PLANE, dtype=np.int64), rows=rows,
                          dims=np.full(len(b), 3, dtype=np.int64), names=tuple(f"p{i}" for i in range(len(b))),
                          table=np.zeros((1, 4)))


def free_states(count: int, seed: int) -> list[np.ndarray]:
    """Uniform states in the bounds outside every model, with the exact distance to each model."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        q = rng.uniform(PAPER.bounds.lower, PAPER.bounds.upper)
        if min(MODELS.map(i).distance(q) for i in range(len(MODELS))) >= 0.0:
            out.append(q)
    return out


# --- eq. 5 --------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("q", free_states(10, seed=4), ids=lambda q: np.round(q, 2).tolist().__str__())
def test_weights_are_eq5_of_the_distances_scaled_to_a_largest_of_one(q: np.ndarray) -> None:
    _, dists, alphas, skipped = evaluate(MODELS, q)
    exact = np.array([MODELS.map(i).distance(q) for i in range(len(MODELS))])
    np.testing.assert_allclose(dists[~skipped], exact[~skipped], rtol=0, atol=1e-9)  # d_i exact where evaluated
    assert (dists[skipped] <= exact[skipped] + 1e-12).all()  # a culled model keeps a lower bound of d_i
    weights = eq5(dists)
    kept = ~skipped & (alphas >= CULL)
    np.testing.assert_allclose(alphas[kept], weights[kept], rtol=1e-12, atol=1e-300)
    culled = ~skipped & ~kept  # culled by a single factor of eq. 5: an upper bound of the weight, below CULL
    assert (weights[culled] <= alphas[culled] * (1 + 1e-12)).all() and (alphas[culled] < CULL).all()
    assert (weights[culled] < CULL).all()
    assert (alphas[skipped] == 0.0).all() and (weights[skipped] <= CULL).all()  # culled: weight not computed
    assert alphas.max() == 1.0 and alphas[np.argmin(dists)] == 1.0  # the nearest model has the largest weight


def test_two_models_nearest_weight_tends_to_one() -> None:
    for d1 in (1e-1, 1e-2, 1e-3, 0.0):
        _, dists, alphas, _ = evaluate(planes((0.0, 0.0)), np.array([d1, 0.5, 0.3]))
        assert dists.tolist() == [d1, 0.5]
        assert alphas[0] == 1.0
        assert alphas[1] == pytest.approx(max(d1, D_FLOOR) ** 4 / 0.5**4, rel=1e-12)  # d1^4/(d1^4+d2^4) / (...)
    assert alphas[1] < 1e-30


def test_equal_distances_give_equal_weights() -> None:
    for d in (1e-12, 0.3, 2.0):
        for count in (2, 3):
            _, _, alphas, _ = evaluate(planes((0.0,) * count), np.full(3, d))
            assert alphas[:count].tolist() == [1.0] * count  # 2^-(m-1) each before scaling


def test_unscaled_two_model_weights_follow_eq5() -> None:
    """The ratio alpha_2 / alpha_1 = d_1^4 / d_2^4 is what scaling keeps; distances enter as the 4th power."""
    _, _, alphas, _ = evaluate(planes((0.0, -0.2)), np.array([0.3, 0.4, 0.0]))  # d = (0.3, 0.6)
    assert alphas.tolist() == pytest.approx([1.0, (0.3 / 0.6) ** 4], rel=1e-12)


def test_velocity_is_the_weighted_sum_of_the_model_terms() -> None:
    models = planes((-1.0, -1.2))
    q = np.array([-0.6, -0.9, 0.2])
    out, _, alphas, _ = evaluate(models, q)
    terms = [evaluate(models, q, slice(i, i + 1))[0] for i in range(2)]
    np.testing.assert_allclose(out, alphas[0] * terms[0] + alphas[1] * terms[1], rtol=1e-12, atol=1e-15)
    assert np.linalg.norm(terms[0] - terms[1]) > 1e-3  # the terms differ: the weights matter


# --- the far-model cull -----------------------------------------------------------------------------------------

def test_culled_models_weigh_below_the_threshold_and_do_not_change_the_direction() -> None:
    culled = 0
    for q in free_states(40, seed=5):
        out, _, _, skipped = evaluate(MODELS, q)
        exact = eq5(np.array([MODELS.map(i).distance(q) for i in range(len(MODELS))]))
        assert (exact[skipped] <= DOCUMENTED_CULL).all(), exact[skipped]
        terms = np.array([evaluate(MODELS, q, slice(i, i + 1))[0] for i in range(len(MODELS))])
        full = exact @ terms  # every model's term, with its exact eq. 5 weight
        error = np.linalg.norm(out / np.linalg.norm(out) - full / np.linalg.norm(full))
        assert error <= 10 * DOCUMENTED_CULL, error  # ~1e-4 per culled model, a few culled
        culled += skipped.sum()
    assert culled >= 40  # the cull did skip models
