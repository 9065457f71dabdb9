"""Figures: plot_all on a synthetic result directory (which files each kind, grouping and query choice writes), the
figure style at the default suite's configurations and at two (sizes, legends outside the data, titles apart, clean
log axes), preset styles, no backend switch at import, the C-space grid against FCL, the anytime curve helper."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fluidbench.analysis import plots, style
from fluidbench.analysis.stats import valid_mask
from fluidbench.bench.metrics import METRIC_REGISTRY
from fluidbench.bench.results import paths_frame, to_frame
from fluidbench.world.problem import load_problem
from tests import ROOT
from tests.analysis.figure_layout import layout_problems

PAPER = ROOT / "problems" / "paper_walls.toml"
FREE = ROOT / "problems" / "free_space.toml"
PRESETS = ("rrtconnect", "rrtstar")
DEFAULT_SUITE = ("fluid", "fluid_paper", "rrtconnect", "rrtconnect@0.03", "rrtconnect@ompl", "rrtconnect_exact",
                 "rrtconnect_exact@0.03", "rrtconnect_exact@ompl", "prm", "prm_exact", "prm_exact@0.03",
                 "prm_exact@ompl", "rrtstar", "rrtstar_exact", "prmstar", "bitstar", "bitstar_exact", "aorrtc",
                 "aorrtc_exact")
"""The presets of the default suite (`fluidbench run` without --planners); `straight` may join them."""
ANYTIME = ("rrtstar", "prmstar", "bitstar", "aorrtc")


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


def suite_rows(presets, runs: int = 4) -> list[dict]:
    """Synthetic runs of the default suite's problems (paper_walls, free_space: 3 queries, one family) for presets:
    seeded random times (s, log-uniform), lengths, failures and strict re-check failures; anytime presets record
    progress."""
    rng = np.random.default_rng(1)
    rows = []
    for file in (PAPER, FREE):
        problem = load_problem(file)
        for query in problem.queries:
            direct = float(np.linalg.norm(np.subtract(query.goal, query.start)))
            for p, preset in enumerate(presets):
                anytime = preset.split("@")[0].split("_")[0] in ANYTIME
                for run in range(runs):
                    solved = bool(rng.random() > 0.15 * (p % 3))
                    valid = solved and bool(rng.random() > 0.1 * (p % 4))
                    t = float(10 ** rng.uniform(-3.5, -0.5)) if solved else 1.0
                    length = direct * (1 + rng.gamma(2, 0.2)) if solved else math.nan
                    path = _path(query.start, query.goal, rng.normal(0, 0.5, 3)) if solved else None
                    progress = [[t, 1.5 * length], [min(1.0, 3 * t), 1.1 * length]] if anytime and solved else []
                    rows.append({
                        "suite": "default", "family": problem.family, "problem": problem.name, "query": query.name,
                        "solvable": None, "preset": preset, "planner": preset, "params": "{}", "seed": run + 1,
                        "run": run, "status": "EXACT_SOLUTION" if solved else "TIMEOUT", "solved": solved,
                        "valid": valid if solved else None, "time_s": t, "path_length": length,
                        "path_length_simplified": 0.9 * length, "smoothness": float(rng.gamma(2, 1)),
                        "clearance_min": float(rng.uniform(-0.01, 0.3)) if solved else math.nan, "checks": 100,
                        "budget_s": 1.0, "progress": json.dumps(progress), "problem_file": str(file), "path": path})
    return rows


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("result")
    rows = _rows(load_problem(PAPER))
    to_frame(rows).to_parquet(out / "runs.parquet", index=False)
    paths_frame(rows).to_parquet(out / "paths.parquet", index=False)
    return out


def _stems(written) -> set[str]:
    return {Path(p).name for p in written}


def _files(stems, formats=("png", "pdf")) -> set[str]:
    return {f"{stem}.{fmt}" for stem in stems for fmt in formats}


def test_by_query_writes_every_figure_of_every_query(result_dir):
    """`fluidbench plot --by query` (all kinds): what `plot` wrote before it had options, the same names."""
    written = plots.plot_all(result_dir, by="query")
    stems = ["metrics-paper_walls", "rates"]
    for query in ("paper", "alt_goal"):
        stems += [f"cost-vs-time-paper_walls-{query}", f"paths-paper_walls-{query}", f"cspace-paper_walls-{query}"]
    assert _stems(written) == _files(stems)
    assert len(written) == len(set(written))  # no file written twice
    for f in written:
        assert f.parent == result_dir / "figures" and f.stat().st_size > 1000, f
        head = f.read_bytes()[:8]
        assert head.startswith(b"\x89PNG") if f.suffix == ".png" else head.startswith(b"%PDF")


def test_the_default_is_a_summary_per_family(result_dir):
    assert _stems(plots.plot_all(result_dir)) == _files(["metrics-paper", "rates", "cost-vs-time-paper"])
    written = plots.plot_all(result_dir, by="problem", formats=("png",), kinds=["metrics", "cost-vs-time"])
    assert _stems(written) == {"metrics-paper_walls.png", "cost-vs-time-paper_walls.png"}


def test_kinds_queries_and_formats_choose_the_files(result_dir):
    written = plots.plot_all(result_dir, formats=("png",), kinds=["rates", "arm-frames"], queries=["alt_goal"])
    assert _stems(written) == {"rates.png", "paths-paper_walls-alt_goal.png"}
    written = plots.plot_all(result_dir, formats=("svg",), kinds=["cost-vs-time"], queries=["paper_walls/paper"])
    assert _stems(written) == {"cost-vs-time-paper.svg", "cost-vs-time-paper_walls-paper.svg"}
    assert plots.plot_all(result_dir, kinds=["cspace"]) == []  # per-query kinds without chosen queries: nothing
    with pytest.raises(KeyError, match="no query 'nope'"):
        plots.plot_all(result_dir, queries=["nope"])
    with pytest.raises(ValueError, match="unknown figure kind 'bars'"):
        plots.plot_all(result_dir, kinds=["bars"])


def test_cost_vs_time_skips_without_progress(result_dir, tmp_path):
    runs = pd.read_parquet(result_dir / "runs.parquet")
    runs["progress"] = "[]"
    assert plots.plot_cost_vs_time(runs, tmp_path) == []
    assert plots.plot_cost_vs_time(runs, tmp_path, by="family") == []
    assert not list(tmp_path.iterdir())


def test_best_cost_on_grid_is_a_held_step_function():
    progress = np.array([[0.1, 5.0], [0.3, 4.0], [0.2, math.inf]])[[0, 2, 1]]
    grid = np.array([0.0, 0.1, 0.15, 0.3, 1.0])
    assert plots._best_cost_on_grid(progress, grid).tolist() == [math.inf, 5.0, 5.0, 4.0, 4.0]
    assert np.all(np.isinf(plots._best_cost_on_grid(np.zeros((0, 2)), grid)))


def test_cost_vs_time_has_a_log_axis_and_the_first_solution_planners(result_dir):
    runs = pd.read_parquet(result_dir / "runs.parquet")
    group = runs[runs["query"] == "paper"].assign(_progress=runs["progress"].map(plots._progress))
    firsts = plots.first_solutions(group, ["rrtconnect"])
    # rrtconnect records no progress: its valid runs are points at (time_s, path_length): run 0 only (run 1 failed,
    # run 2's path fails the strict re-check: a time is the time of a valid path)
    assert firsts["rrtconnect"][0].tolist() == [0.002]
    fig = plots.cost_vs_time_figure(group, ["rrtstar"], style.preset_styles(["rrtconnect", "rrtstar"]))
    ax, ax_n = fig.axes
    assert ax_n.get_xscale() == "log" and ax_n.get_xlim()[0] < 0.002 and ax_n.get_xlim()[1] == pytest.approx(0.3)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["rrtstar (3 runs)", "rrtconnect (1 of 3 runs valid)"]


def test_relative_costs_divide_by_the_best_found_on_each_query(result_dir):
    runs = pd.read_parquet(result_dir / "runs.parquet")
    frame = runs.assign(_progress=runs["progress"].map(plots._progress))
    out = plots.relative_costs(frame)
    for _, group in out.groupby("query"):
        costs = np.concatenate([group["path_length"].dropna().to_numpy(float)]
                               + [p[:, 1] for p in group["_progress"] if len(p)])
        assert costs.min() >= 1.0 - 1e-12
    paper = out[out["query"] == "paper"]
    original = frame[frame["query"] == "paper"]
    best = original["path_length"][valid_mask(original)].min()
    assert paper["path_length"].to_numpy(float) == pytest.approx(original["path_length"].to_numpy(float) / best,
                                                                 nan_ok=True)


def test_metric_panels_come_from_the_registry_and_draw_its_runs(result_dir):
    """One panel per registry metric with a plot label, labelled with it, in registry order, its run counts those of
    the metric's summary (time: valid runs; path metrics: solved runs, NaN clearances dropped)."""
    labelled = [m for m in METRIC_REGISTRY if m.plot_label is not None]
    assert [c for c, _, _ in plots.METRICS] == [m.name for m in labelled]
    runs = pd.read_parquet(result_dir / "runs.parquet")
    group = runs[runs["query"] == "paper"]
    fig = plots.metrics_figure(group, "t", style.preset_styles(runs["preset"]))
    axes = [ax for ax in fig.axes if ax.get_xlabel()]
    assert [ax.get_xlabel() for ax in axes] == [m.plot_label for m in labelled]
    # by hand from _rows: on query paper rrtconnect run 1 failed and run 2 is invalid; rrtstar runs 0, 1 valid
    expected = {"valid": ["1", "2"], "solved": ["2", "3"]}
    for ax, m in zip(axes, labelled):
        counts = [t.get_text() for t in ax.child_axes[0].get_yticklabels()]
        assert counts == expected[m.summary], m.name


# -------------------------------------------------------------------------------------------- the figure style
def suite_figures(presets):
    """(name, figure) of every run-folder figure kind on the synthetic default-suite runs of `presets`."""
    rows = suite_rows(presets)
    runs, paths = to_frame(rows), paths_frame(rows)
    styles = style.preset_styles(presets)
    frame = runs.assign(_progress=runs["progress"].map(plots._progress))
    anytime = sorted({p for p, g in frame.groupby("preset") if (g["_progress"].map(len) > 0).any()})
    walls = runs[runs["problem"] == "paper_walls"]
    query = frame[(frame["problem"] == "paper_walls") & (frame["query"] == "paper")]
    problem = load_problem(PAPER)
    first = plots._first_solved_paths(walls, paths)
    return [
        ("rates by problem", plots.rates_figure(runs, "problem")),
        ("rates by family", plots.rates_figure(runs, "family")),
        ("metrics", plots.metrics_figure(walls, "paper_walls", styles)),
        ("cost vs time, one query", plots.cost_vs_time_figure(query, anytime, styles)),
        ("cost vs time, pooled", plots.cost_vs_time_figure(plots.relative_costs(frame), anytime, styles,
                                                           title="pooled")),
        ("arm frames", plots.paths_figure(problem, walls[walls["query"] == "paper"], first)),
        ("cspace", plots.cspace_figure(problem, {p: path for (_, q, p), (_, path) in first.items() if q == "paper"},
                                       models=None, query=problem.query("paper"), n=10,
                                       colors=style.preset_colors(presets))),
    ]


@pytest.mark.parametrize("presets", [(*DEFAULT_SUITE, "straight"), ("fluid", "rrtconnect_exact")],
                         ids=["the default suite's 19 and straight", "2"])
def test_figures_hold_from_two_to_twenty_configurations(presets):
    """Every kind at 20 configurations and at 2: nothing over the data (layout_problems), no figure wider than 3:1 in
    pixels as saved (the tight bounding box savefig crops to, at the PNG's dpi), the summary figures about a page
    wide (fonts print at size), none more than two pages wide."""
    dpi = float(style.RC["savefig.dpi"])
    for k, (name, fig) in enumerate(suite_figures(presets)):
        assert layout_problems(fig) == [], name
        box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(0.1)  # savefig's bbox_inches="tight", pad 0.1 in
        width, height = round(box.width * dpi), round(box.height * dpi)
        assert width / height <= style.MAX_ASPECT, (name, width, height)
        assert fig.get_figwidth() <= (1.1 * style.PAGE_WIDTH_IN if k < 5 else 14.0), name


def test_preset_styles_are_distinct_and_fixed_by_the_names():
    names = [*DEFAULT_SUITE, "straight", "a", "b", "c", "d", "e"]
    styles = style.preset_styles(names)
    assert len(styles) == 25
    assert len({(s.color, s.marker) for s in styles.values()}) == 25
    suite = style.preset_styles([*DEFAULT_SUITE, "straight"])
    assert len({s.color for s in suite.values()}) == 20  # every default-suite preset has a colour of its own
    assert suite["aorrtc"].color != suite["prmstar"].color
    assert {n for n, s in suite.items() if s.fluid} == {"fluid", "fluid_paper"}
    assert all((s.marker in style.FLUID_MARKERS) == s.fluid for s in styles.values())
    assert style.preset_styles(reversed(names)) == styles  # the order given does not matter
    assert style.preset_colors(names) == {n: s.color for n, s in styles.items()}
    fluids = style.preset_styles([f"fluid@{k}" for k in range(25)])
    assert len({(s.color, s.marker) for s in fluids.values()}) == 25


@pytest.mark.parametrize("count", [1, 2, 5, 19, 50])
def test_panel_grids_stay_within_three_to_one(count):
    rows, cols, (width, height) = style.panel_grid(count, (2.0, 1.0), (1.5, 0.5))
    assert rows * cols >= count > (rows - 1) * cols
    assert 1 / style.MAX_ASPECT <= width / height <= style.MAX_ASPECT


def test_importing_the_figure_modules_keeps_the_backend(tmp_path):
    code = (
        "import sys, matplotlib\n"
        "from fluidbench.analysis import animate, episode_plots, plots, scaling_fit, style\n"
        "fig = style.new_figure(2, 2)\n"
        "fig.add_subplot().plot([1, 2])\n"
        f"plots.save_figure(fig, __import__('pathlib').Path({str(tmp_path)!r}) / 'f', ('png',))\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert dict.__getitem__(matplotlib.rcParams, 'backend') == 'svg'\n"
    )
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, "MPLBACKEND": "svg"}, cwd=ROOT,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "f.png").stat().st_size > 100


# ----------------------------------------------------------------------------------------------------- C-space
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


def test_every_obstacle_kind_draws_its_patch(tmp_path):
    """Walls (a half-plane and its dashed line), boxes, disks and polygons: each kind's patch covers the obstacle's
    points and not points outside it (matplotlib's own containment test on the drawn patches)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from fluidbench.world.obstacles import Box, Disk, Polygon, Wall

    obstacles = [Wall((2.0, 0.0), (-1.0, 0.0)), Box((-1.5, 1.5), (0.4, 0.2), 0.3), Disk((1.0, 1.5), 0.3),
                 Polygon(((-1.0, -1.0), (-0.2, -1.0), (-0.2, -1.8), (-0.5, -1.3), (-1.0, -1.8)))]
    inside = [(2.5, 0.3), (-1.5, 1.5), (1.1, 1.6), (-0.8, -1.1)]
    outside = [(1.9, 0.3), (-1.5, 1.75), (1.0, 1.85), (-0.5, -1.5)]  # the last: in the polygon's notch
    fig, ax = plt.subplots()
    plots.draw_obstacles(ax, obstacles, 3.3)
    fig.canvas.draw()
    assert len(ax.patches) == 4 and len(ax.lines) == 1
    for patch, p, q in zip(ax.patches, inside, outside):
        to_display = ax.transData.transform
        assert patch.contains_point(to_display(p)) and not patch.contains_point(to_display(q)), patch
    plt.close(fig)


def test_arm_frames_of_a_six_link_arm_among_disks_and_polygons(tmp_path, monkeypatch):
    """plot_arm_frames for n = 6 links: every frame drawn with its 7 joint markers, every obstacle's patch."""
    from fluidbench.world.problem import parse_problem

    problem = parse_problem({"name": "six", "arm": {"links": [0.5] * 6},
                             "obstacles": [{"type": "disk", "center": [1.6, 0.4], "radius": 0.3},
                                           {"type": "polygon", "vertices": [[-1.8, 0.8], [-0.9, 0.8], [-0.9, 1.6],
                                                                            [-1.3, 1.1], [-1.8, 1.6]]}],
                             "queries": [{"name": "q", "start": [-math.pi / 2] * 6, "goal": [math.pi / 2] * 6}]})
    path = np.array([[-math.pi / 2] * 6, [0.0, 0.3, 0.6, 0.9, 1.2, 1.5], [math.pi / 2] * 6])
    drawn = {}
    real_savefig = plots.Figure.savefig

    def spy(fig, *args, **kwargs):
        ax = fig.axes[0]
        drawn["patches"] = len(ax.patches)
        drawn["arms"] = [len(line.get_xdata()) for line in ax.get_lines() if str(line.get_label()).startswith("t")]
        return real_savefig(fig, *args, **kwargs)

    monkeypatch.setattr(plots.Figure, "savefig", spy)
    out = plots.plot_arm_frames(problem, path, tmp_path / "six.png", frames=5)
    assert out.stat().st_size > 0
    assert drawn["patches"] == 2 and drawn["arms"] == [7] * 5
