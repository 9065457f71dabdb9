"""Figures: plot_all on a synthetic result directory, the C-space grid against FCL, the anytime curve helper."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fluidbench.analysis import plots
from fluidbench.bench.results import paths_frame, to_frame
from fluidbench.world.problem import load_problem
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"
PRESETS = ("rrtconnect", "rrtstar")


def _path(start, goal, bend) -> list[list[float]]:
    start, goal = np.asarray(start), np.asarray(goal)
    mid = 0.5 * (start + goal) + np.asarray(bend)
    return np.stack([start, mid, goal]).tolist()


def _rows(problem) -> list[dict]:
    rows = []
    for qi, query in enumerate(problem.queries):
        for pi, preset in enumerate(PRESETS):
            for run in range(3):
                failed = preset == "rrtconnect" and query.name == "paper" and run == 1
                path = None if failed else _path(query.start, query.goal, [0.2 * run + 0.8 * pi, -0.1 - 0.6 * pi, 0.3 * qi])
                length = float("nan") if failed else float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
                progress = []
                if preset == "rrtstar":
                    progress = [[0.01 * (run + 1), length + 2.0], [0.05, length + 0.5], [0.2, length]]
                rows.append({
                    "suite": "test", "family": "paper", "problem": problem.name, "query": query.name,
                    "solvable": None, "preset": preset, "planner": preset, "params": "{}", "seed": run + 1,
                    "run": run, "status": "TIMEOUT" if failed else "EXACT_SOLUTION", "solved": not failed,
                    "valid": None if failed else run != 2, "time_s": 0.3 if failed else 0.002 * (run + 1),
                    "path_length": length, "path_length_simplified": length * 0.8, "smoothness": 0.1 * run,
                    "clearance_min": float("nan") if failed else 0.05 - 0.03 * run, "checks": 100,
                    "budget_s": 0.3, "progress": json.dumps(progress), "problem_file": str(PAPER), "path": path,
                })
    return rows


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("result")
    rows = _rows(load_problem(PAPER))
    to_frame(rows).to_parquet(out / "runs.parquet", index=False)
    paths_frame(rows).to_parquet(out / "paths.parquet", index=False)
    return out


def test_plot_all_writes_every_figure(result_dir):
    written = plots.plot_all(result_dir)
    figures = result_dir / "figures"
    stems = ["metrics-paper_walls", "rates"]
    for query in ("paper", "alt_goal"):
        stems += [f"cost-vs-time-paper_walls-{query}", f"paths-paper_walls-{query}", f"cspace-paper_walls-{query}"]
    expected = {figures / f"{stem}.{fmt}" for stem in stems for fmt in ("png", "pdf")}
    assert set(written) == expected
    assert len(written) == len(expected)  # no file written twice
    for f in expected:
        assert f.stat().st_size > 1000, f
        head = f.read_bytes()[:8]
        assert head.startswith(b"\x89PNG") if f.suffix == ".png" else head.startswith(b"%PDF")


def test_cost_vs_time_skips_without_progress(result_dir, tmp_path):
    import pandas as pd

    runs = pd.read_parquet(result_dir / "runs.parquet")
    runs["progress"] = "[]"
    assert plots.plot_cost_vs_time(runs, tmp_path) == []
    assert not list(tmp_path.iterdir())


def test_best_cost_on_grid_is_a_held_step_function():
    progress = np.array([[0.1, 5.0], [0.3, 4.0], [0.2, math.inf]])[[0, 2, 1]]
    grid = np.array([0.0, 0.1, 0.15, 0.3, 1.0])
    assert plots._best_cost_on_grid(progress, grid).tolist() == [math.inf, 5.0, 5.0, 4.0, 4.0]
    assert np.all(np.isinf(plots._best_cost_on_grid(np.zeros((0, 2)), grid)))


def test_cspace_grid_agrees_with_fcl():
    problem = load_problem(PAPER)
    grid = plots.cspace_grid(problem, n=15)
    assert grid.label.shape == (15, 15, 15)
    invalid = grid.invalid
    assert 0.05 < invalid.mean() < 0.95  # both walls cut the paper's C-space
    assert set(np.unique(grid.label)) == {-1, 0, 1}
    points = grid.points()
    rng = np.random.default_rng(3)
    idx = rng.integers(0, 15, size=(300, 3))
    for i, j, k in idx:
        q = points[i, j, k]
        assert invalid[i, j, k] == (not problem.scene.is_valid(q)), q
    # every boundary point is invalid, and it has a free neighbour
    assert np.all(invalid[grid.boundary()])
    assert 0 < grid.boundary().sum() < invalid.sum()


def test_plot_cspace_files_and_dof_skip(tmp_path):
    problem = load_problem(PAPER)
    query = problem.query("paper")
    paths = {"a": np.asarray(_path(query.start, query.goal, [0.0, 0.5, 0.0]))}
    written = plots.plot_cspace(problem, paths, tmp_path / "c.png", models="paper", query=query, n=12,
                                formats=("png",))
    assert written == [tmp_path / "c.png"] and written[0].stat().st_size > 1000
    two = tmp_path / "two.toml"
    two.write_text('name = "two"\n[arm]\nlinks = [1.0, 1.0]\n[[queries]]\nname = "q"\nstart = [0.0, 0.0]\n'
                   'goal = [1.0, 1.0]\n', encoding="utf-8")
    assert plots.plot_cspace(load_problem(two), {}, tmp_path / "two") == []


def test_cost_vs_time_has_a_log_axis_and_the_first_solution_planners(result_dir):
    import pandas as pd

    runs = pd.read_parquet(result_dir / "runs.parquet")
    group = runs[runs["query"] == "paper"].assign(_progress=runs["progress"].map(plots._progress))
    firsts = plots.first_solutions(group, ["rrtconnect"])
    # rrtconnect records no progress: its valid runs are points at (time_s, path_length): run 0 only (run 1 failed,
    # run 2's path fails the strict re-check: a time is the time of a valid path)
    assert firsts["rrtconnect"][0].tolist() == [0.002]
    fig = plots.cost_vs_time_figure(group, ["rrtstar"], plots.preset_colors(["rrtconnect", "rrtstar"]))
    ax, ax_n = fig.axes
    assert ax_n.get_xscale() == "log" and ax_n.get_xlim()[0] < 0.002 and ax_n.get_xlim()[1] == pytest.approx(0.3)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["rrtstar (median of 3 runs, band 25-75%)", "rrtconnect (first solution: 1 of 3 runs, median)"]
    plots.plt.close(fig)


@pytest.mark.parametrize("presets, columns", [(2, 3), (7, 2), (19, 1)])
def test_metrics_figure_is_a_grid(presets, columns):
    assert plots.metrics_grid(presets) == columns


def test_metrics_figure_with_many_presets_is_not_a_strip(tmp_path):
    import matplotlib.image

    rows = _rows(load_problem(PAPER))
    many = [{**row, "preset": f"{row['preset']}_{k}"} for row in rows for k in range(4)]  # 8 presets
    written = plots.plot_metrics(to_frame(many), tmp_path, formats=("png",))
    height, width = matplotlib.image.imread(written[0]).shape[:2]
    assert width / height < 2.5, (width, height)
