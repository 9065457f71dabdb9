"""The README's "add your own planner" example (docs/examples/detour_planner.py, docs/examples/detour.toml): the copy in
the README is the file, and the class runs as written through make_planner, run_suite and `fluidbench run`."""

from __future__ import annotations

import sys

import pandas as pd
import pytest

import fluidbench
from fluidbench.cli import main
from fluidbench.planning.registry import Preset
from fluidbench.world.errors import InputError
from tests import ROOT

EXAMPLES = ROOT / "docs" / "examples"
PAPER = ROOT / "problems" / "paper_walls.toml"
FREE = ROOT / "problems" / "free_space.toml"


@pytest.fixture
def detour(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    from detour_planner import DetourPlanner

    return DetourPlanner


def test_a_planner_class_runs_in_a_suite_graded_like_any_preset(detour):
    runs = fluidbench.run_suite([str(PAPER), str(FREE)], [detour, "rrtconnect_exact"], runs=2, budget_s=0.3)
    mine = runs[runs["preset"] == "detour"]
    assert len(mine) == 2 * 3 and set(mine["planner"]) == {"detour_planner:DetourPlanner"}
    assert set(mine["checker"]) == {"fcl"}
    free = mine[mine["problem"] == "free_space"]
    assert free["solved"].all() and free["valid"].all() and (free["waypoints"] == 2).all()
    paper = mine[(mine["problem"] == "paper_walls") & (mine["query"] == "paper")]
    assert (paper["status"] == "TIMEOUT").all() and paper["time_s"].between(0.3, 0.6).all()  # respects its budget
    assert (mine["valid"].fillna(False) == mine["solved"]).all()  # every path it returns passes the re-check


def test_make_planner_takes_the_class_and_seeds_make_it_reproducible(detour):
    problem = fluidbench.load_problem(PAPER)
    one, two = fluidbench.make_planner(detour), fluidbench.make_planner(detour)
    one.setup(problem)
    two.setup(problem)
    a, b = (p.solve(problem.query("alt_goal"), 1.0, 7) for p in (one, two))
    assert a.solved and a.path.shape == (3, 3) and (a.path == b.path).all()


def test_the_preset_file_finds_its_module_beside_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p != str(EXAMPLES)])
    sys.modules.pop("detour_planner", None)
    out = tmp_path / "r"
    assert main(["run", "--problems", str(FREE), "--planners", str(EXAMPLES / "detour.toml"), "--runs", "1",
                 "--budget", "0.2", "--out", str(out)]) == 0
    runs = pd.read_parquet(out / "runs.parquet")
    assert set(runs["preset"]) == {"detour"} and runs["valid"].all()


def test_a_class_defined_in_a_function_is_refused_clearly():
    class Local:
        def setup(self, problem): ...

        def solve(self, query, budget_s, seed): ...

    with pytest.raises(InputError, match="defined inside a function"):
        Preset.from_class(Local)


def test_the_first_layouts_import_path_still_works():
    from fluidbench.planner import Planner, PlanResult, Status

    assert PlanResult is fluidbench.PlanResult and Status is fluidbench.Status and Planner is fluidbench.Planner
