"""The Python API of fluidbench/__init__.py: the README example runs as it is, and each function does what its
docstring says (light import, presets by name, in-memory and folder suites, interrupted folders)."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

import fluidbench
from fluidbench.planning.contract import PlanResult, Status
from fluidbench.world.errors import InputError
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"


def test_the_readme_example_runs_as_is(monkeypatch, capsys):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- api-example[^>]*-->\n```python\n(.*?)```", readme, flags=re.DOTALL)
    assert block, "README.md has no api-example block"
    monkeypatch.chdir(ROOT)
    exec(compile(block.group(1), "README.md:api-example", "exec"), {})
    out = capsys.readouterr().out
    assert "paper_walls ['paper', 'alt_goal']" in out and "EXACT_SOLUTION (" in out
    assert "fluid" in out and "rrtconnect" in out


def test_import_is_light():
    code = "import sys, fluidbench; print(json.dumps(sorted(m for m in ('ompl', 'fcl', 'numba', 'pandas') if m in sys.modules)))"
    out = subprocess.run([sys.executable, "-c", "import json; " + code], capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == []


def test_status_and_result_print_readably():
    assert str(Status.EXACT_SOLUTION) == "EXACT_SOLUTION" and f"{Status.TIMEOUT}" == "TIMEOUT"
    assert f"{Status.TIMEOUT:d}" == "4" and Status.EXACT_SOLUTION == 6
    text = repr(PlanResult(Status.APPROXIMATE_SOLUTION, [[0.0, 0.0], [1.0, 1.0]], info={"steps": 3.0},
                           message="stalled"))
    assert text == "PlanResult(status=APPROXIMATE_SOLUTION, path=2x2 waypoints, info={steps: 3}, message='stalled')"
    assert fluidbench.Status is Status and fluidbench.PlanResult is PlanResult


def test_planner_by_name_and_variant():
    problem = fluidbench.load_problem(PAPER)
    p = fluidbench.make_planner("rrtconnect_exact@0.03")
    p.setup(problem)
    result = p.solve(problem.query("paper"), 1.0, 1)
    assert result.solved and result.path.shape[1] == 3
    with pytest.raises(InputError, match="unknown preset 'rrtconect'"):
        fluidbench.make_planner("rrtconect")


def test_run_suite_in_memory_inline():
    runs = fluidbench.run_suite(str(PAPER), "rrtconnect", runs=2, budget_s=0.5, executor="inline")
    assert len(runs) == 4 and set(runs["query"]) == {"paper", "alt_goal"} and list(runs["seed"]) == [1, 2, 1, 2]
    assert runs["solved"].all() and runs["valid"].all() and (runs["time_s"] > 0).all()
    with pytest.raises(InputError, match="run_suite: planners: expected preset names"):
        fluidbench.run_suite(str(PAPER), [], runs=1)


def test_run_suite_into_a_folder_and_load_results(tmp_path):
    problem = fluidbench.load_problem(PAPER)
    out = tmp_path / "res"
    runs = fluidbench.run_suite([problem], ["fluid_paper"], runs=1, budget_s=0.5, out=out, executor="inline")
    assert {"runs.parquet", "runs.jsonl", "meta.json", "summary.md", "paths.parquet"} <= {p.name for p in out.iterdir()}
    loaded = fluidbench.load_results(out)
    assert list(loaded["query"]) == list(runs["query"]) == ["paper", "alt_goal"]


def test_load_results_names_an_interrupted_folder(tmp_path):
    out = tmp_path / "cut"
    out.mkdir()
    (out / "runs.jsonl").write_text("")
    (out / "meta.json").write_text(json.dumps({"command": "fluidbench run --out cut --runs 3", "finished": None}))
    with pytest.raises(InputError) as error:
        fluidbench.load_results(out)
    assert str(error.value) == (f"{out}: DIR: interrupted: 0 runs stored, no final table; run "
                                "`fluidbench run --out cut --runs 3 --resume` to complete it")
    with pytest.raises(InputError, match="not a result folder"):
        fluidbench.load_results(tmp_path / "nothing")
