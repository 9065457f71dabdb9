"""The compiled streamline (planning/fluid/streamline.py) against the solve it replaced: the same paths, statuses and
counters as the Python-orchestrated solve of commit 14e833f (data/reference_paths.json), and its escape against the
Python escape it replaced, on points inside the paper scene's models."""

import dataclasses
import json

import numpy as np
import pytest

from fluidbench.planning.fluid import maps, streamline
from fluidbench.planning.fluid.obstacles import build_models
from fluidbench.planning.registry import load_preset
from fluidbench.world.problem import load_problem
from tests import ROOT

REFERENCE = json.loads((ROOT / "tests" / "planning" / "fluid" / "data" / "reference_paths.json").read_text())
REFERENCE_OPTIONS = {"wall_rho": "newton", "error_tol_rad": 1e-3, "sag_fraction": 0.5}
"""The preset's options when the reference was made, under which the math is unchanged since."""


@pytest.fixture(scope="module")
def planners():
    """One set-up planner per (preset, problem) of the reference cases."""
    out = {}
    for case in REFERENCE["cases"]:
        key = (case["preset"], case["problem"])
        if key not in out:
            problem = load_problem(ROOT / case["problem"])
            planner = load_preset(ROOT / "planners" / f"{case['preset']}.toml").build()
            planner.options = dataclasses.replace(planner.options, **REFERENCE_OPTIONS)
            planner.setup(problem)
            out[key] = (planner, problem)
    return out


@pytest.mark.parametrize("case", REFERENCE["cases"], ids=lambda c: f"{c['problem'].split('/')[-1]}:{c['query']}")
def test_the_reference_paths_are_reproduced(planners, case):
    """Identical paths to 1e-12 rad (bit for bit in practice), the same status, message and counters, on the paper
    queries, walls, boxes with subgoal recoveries and a query whose certification rejects steps."""
    planner, problem = planners[(case["preset"], case["problem"])]
    result = planner.solve(problem.query(case["query"]), 30.0, 1)
    assert (result.status.name, result.message) == (case["status"], case["message"])
    assert {k: result.info[k] for k in case["info"]} == case["info"]
    reference = np.asarray(case["path"])
    assert result.path.shape == reference.shape
    np.testing.assert_allclose(result.path, reference, rtol=0.0, atol=1e-12)


def _escape_reference(models, q: np.ndarray, gap: float) -> np.ndarray:
    """The planner's escape before the compiled streamline, on the Python map views."""
    out = np.array(q, float)
    for _ in range(streamline.ESCAPE_PASSES):
        if all(models.map(i).distance(out) >= 0.0 for i in range(len(models))):
            break
        moved = False
        for i in range(len(models)):
            view = models.map(i)
            d = view.distance(out)
            if d < 0.0:
                grad = view.gradient(out)
                out[: view.dim] += (gap - d) * grad / max(grad @ grad, 1e-12)
                moved = True
        if not moved:
            break
    return out


def test_escape_matches_the_python_escape():
    problem = load_problem(ROOT / "problems" / "paper_walls.toml")
    models = build_models(problem, "exact", joint_limits=True)
    m = len(models)
    rng = np.random.default_rng(4)
    escaped = 0
    for q in rng.uniform(-3.0, 3.0, (400, 3)):
        dists, grads, svals = np.zeros(m), np.zeros((m, 3)), np.zeros((m, 3))
        if all(models.map(i).distance(q) >= 0.0 for i in range(m)):
            continue
        mine = q.copy()
        inside = streamline.escape(models.kinds, models.rows, models.dims, models.table, mine, 0.01, dists, grads,
                                   svals, np.zeros(maps.AUX))
        np.testing.assert_array_equal(mine, _escape_reference(models, q, 0.01))
        still = [i for i in range(m) if models.map(i).distance(mine) < 0.0]
        assert inside == (still[0] if still else -1)
        for i in range(m):  # what it returns at the escaped point: every model's cold inversion there
            view = models.map(i)
            assert dists[i] == view.distance(mine)
            np.testing.assert_array_equal(svals[i, : view.dim], view.inverse(mine))
        escaped += 1
    assert escaped > 50
