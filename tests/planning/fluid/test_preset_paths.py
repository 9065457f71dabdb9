"""The fluid preset's paths as they are (tabulated wall radius, the preset's step options, certification at 0.01 rad
and at OMPL's resolution) pinned on wall queries: a change to the kernels that leaves the math unchanged (layouts,
named slots, reference counting, skipped work) must reproduce them to 1e-12 rad with the same status and counters.

The pinned file is data/preset_paths.json; a deliberate change of the math rewrites it with
``.venv/bin/python -m tests.planning.fluid.test_preset_paths`` (and says why in its commit)."""

import json

import numpy as np
import pytest

from fluidbench.planning.registry import resolve_presets
from fluidbench.world.problem import load_problem
from tests import ROOT

PINNED = ROOT / "tests" / "planning" / "fluid" / "data" / "preset_paths.json"
CASES = [("fluid", "problems/paper_walls.toml", "paper"), ("fluid", "problems/paper_walls.toml", "alt_goal"),
         ("fluid@ompl", "problems/paper_walls.toml", "paper"),
         ("fluid@ompl", "problems/walls/walls-1-000.toml", "random-000"),
         ("fluid@ompl", "problems/walls/walls-1-025.toml", "random-001"),
         ("fluid", "problems/walls/walls-1-045.toml", "random-003")]
INFO = ("steps", "field_evals", "model_states", "model_flows", "recoveries", "rejected_steps")


def _solve(preset: str, problem_file: str, query: str) -> dict:
    """The case's result as the pinned file holds it (seed 1, budget 30 s)."""
    problem = load_problem(ROOT / problem_file)
    (resolved,) = resolve_presets([preset])
    planner = resolved.build()
    planner.setup(problem)
    result = planner.solve(problem.query(query), 30.0, 1)
    return {"preset": preset, "problem": problem_file, "query": query, "status": result.status.name,
            "info": {k: result.info[k] for k in INFO}, "path": np.asarray(result.path).tolist()}


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}:{c[1].split('/')[-1]}:{c[2]}")
def test_the_preset_paths_are_reproduced(case):
    pinned = {(c["preset"], c["problem"], c["query"]): c for c in json.loads(PINNED.read_text())["cases"]}[case]
    mine = _solve(*case)
    assert (mine["status"], mine["info"]) == (pinned["status"], pinned["info"])
    assert np.shape(mine["path"]) == np.shape(pinned["path"])
    np.testing.assert_allclose(mine["path"], pinned["path"], rtol=0.0, atol=1e-12)


if __name__ == "__main__":
    PINNED.write_text(json.dumps({"about": "fluid preset paths (tests/planning/fluid/test_preset_paths.py)",
                                  "cases": [_solve(*case) for case in CASES]}, indent=1) + "\n")
