"""Figures in the workspace: obstacles, arm frames along a path (``paths-<problem>-<query>``: one panel per
preset, its first solved run) and the problem files a run folder names."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from fluidbench.analysis.plots.layout import FORMATS, _as_path, _panels, _presets, _safe, save_figure
from fluidbench.analysis.stats import solved_mask
from fluidbench.analysis.style import new_figure, panel_grid, styled, suptitle
from fluidbench.bench.metrics import resample
from fluidbench.world.obstacles import Obstacle
from fluidbench.world.problem import Problem, load_problem

__all__ = ["draw_obstacles", "frame_axes", "paths_figure", "plot_arm_frames", "plot_paths"]

log = logging.getLogger(__name__)


def draw_obstacles(ax: Axes, obstacles: Sequence[Obstacle], extent: float) -> None:
    """Each obstacle's patch (its kind's ``draw``: walls grey half-planes with their line dashed, boxes, disks and
    polygons grey shapes) within ``extent`` m of the base."""
    for obstacle in obstacles:
        obstacle.draw(ax, extent)


def _draw_arm_frames(ax: Axes, problem: Problem, path: np.ndarray, frames: int) -> None:
    """Arm poses equally spaced in C-space arc length along the path (start light, goal dark), tip trace."""
    arm = problem.arm
    dense = resample(np.asarray(path, float), 0.01)
    picks = dense[np.linspace(0, len(dense) - 1, frames).round().astype(int)]
    extent = arm.reach * 1.1
    draw_obstacles(ax, problem.obstacles, extent)
    tips = arm.end_effector(dense)
    ax.plot(tips[:, 0], tips[:, 1], color="tab:orange", lw=1, label="end effector")
    blues = matplotlib.colormaps["Blues"]
    for i, q in enumerate(picks):
        joints = arm.joint_positions(q)
        shade = 0.25 + 0.75 * i / max(frames - 1, 1)
        ax.plot(joints[:, 0], joints[:, 1], "-o", color=blues(shade), lw=2.0, ms=2.5, label=f"t{i}")
    frame_axes(ax, extent)


def frame_axes(ax: Axes, extent: float) -> None:
    """Square workspace axes of half-width ``extent`` m, labelled in m."""
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal", anchor="N")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


@styled
def plot_arm_frames(problem: Problem, path: np.ndarray, out: Path, frames: int = 6, title: str = "") -> Path:
    """Draw `frames` arm poses equally spaced in C-space arc length along the path (start light, goal dark) into
    the file `out` (its suffix names the format)."""
    fig = new_figure(4.6, 3.4)
    ax = fig.add_subplot()
    _draw_arm_frames(ax, problem, path, frames)
    ax.set_title(title or problem.name)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside right upper")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    return out


def _first_solved_paths(runs: pd.DataFrame, paths: pd.DataFrame) -> dict[tuple[str, str, str], tuple[dict, np.ndarray]]:
    """(problem, query, preset) -> (the run row, its path) of the solved run with the lowest run number."""
    if paths is None or paths.empty:
        return {}
    keys = ["suite", "problem", "query", "preset", "run"]
    left = runs[solved_mask(runs)].copy()
    right = paths.copy()
    for col in keys:  # parquet / to_frame dtypes differ (string vs object, Int64 vs int): align them
        if col == "run":
            left[col] = pd.to_numeric(left[col]).astype("int64")
            right[col] = pd.to_numeric(right[col]).astype("int64")
        else:
            left[col] = left[col].astype(str)
            right[col] = right[col].astype(str)
    merged = left.merge(right, on=keys, how="inner").sort_values(["problem", "query", "preset", "run", "suite"])
    out: dict[tuple[str, str, str], tuple[dict, np.ndarray]] = {}
    for row in merged.to_dict("records"):
        key = (row["problem"], row["query"], row["preset"])
        if key not in out and row["path"] is not None and len(row["path"]):
            out[key] = (row, _as_path(row["path"]))
    return out


def _resolve_file(name: object, result_dir: Path | None) -> Path | None:
    if name is None or pd.isna(name) or not str(name):
        return None
    path = Path(str(name))
    candidates = [path] if path.is_absolute() else [path, *([result_dir / path] if result_dir else [])]
    return next((c for c in candidates if c.is_file()), None)


def _load_run_problems(runs: pd.DataFrame, result_dir: Path | None = None) -> dict[str, Problem]:
    """The problems named by the runs' `problem_file` column (relative paths: from cwd, then result_dir)."""
    out: dict[str, Problem] = {}
    for name, group in runs.groupby("problem", sort=True):
        files = [f for f in group["problem_file"].dropna().unique()]
        path = next((p for p in (_resolve_file(f, result_dir) for f in files) if p is not None), None)
        if path is None:
            log.warning("problem %s: no readable problem file (%s); skipping its path figures", name, files)
            continue
        try:
            problem = load_problem(path)
        except (ValueError, OSError) as error:
            log.warning("problem %s: cannot load %s (%s); skipping its path figures", name, path, error)
            continue
        if problem.name != name:
            log.warning("problem %s: %s now defines %r; skipping its path figures", name, path, problem.name)
            continue
        out[str(name)] = problem
    return out


@styled
def paths_figure(problem: Problem, group: pd.DataFrame, first: Mapping[tuple[str, str, str], tuple[dict, np.ndarray]],
                 frames: int = 6) -> Figure:
    """The arm-frame panels of one query (group: its runs), one per preset in name order, from its first solved run
    (`first`: :func:`_first_solved_paths`); a preset without a solved run gets an empty panel saying so."""
    name, query = str(group["problem"].iloc[0]), str(group["query"].iloc[0])
    presets = _presets(group)
    rows, cols, size = panel_grid(len(presets), (2.1, 2.25), (0.3, 0.7), target=1.3)
    fig = new_figure(*size)
    axes = _panels(fig, len(presets), rows, cols)
    extent = problem.arm.reach * 1.1
    for ax, preset in zip(axes, presets):
        found = first.get((name, query, preset))
        if found is None:
            draw_obstacles(ax, problem.obstacles, extent)
            frame_axes(ax, extent)
            ax.text(0, 0, "no solved run", ha="center", va="center", color="tab:red")
            ax.set_title(preset)
            continue
        row, path = found
        _draw_arm_frames(ax, problem, path, frames)
        valid = row.get("valid")
        verdict = "valid" if (valid is True or (valid is not None and not pd.isna(valid) and bool(valid))) \
            else "FAILS strict re-check"
        ax.set_title(f"{preset} (run {row['run']})\n{row['path_length']:.2f} rad, {verdict}",
                     color="k" if verdict == "valid" else "tab:red")
    for k, ax in enumerate(axes):  # the panels show the same workspace: ticks labelled on the outer ones only
        left, bottom = k % cols == 0, k + cols >= len(axes)
        ax.tick_params(labelleft=left, labelbottom=bottom)
        ax.set_ylabel(ax.get_ylabel() if left else "")
        ax.set_xlabel(ax.get_xlabel() if bottom else "")
    suptitle(fig, f"{name} / {query}: arm frames along each preset's first solved path "
                   f"(light = start, dark = goal; orange: end effector)")
    return fig


def plot_paths(runs: pd.DataFrame, paths: pd.DataFrame, out_dir: Path, problems: Mapping[str, Problem] | None = None,
               frames: int = 6, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`paths-<problem>-<query>` (:func:`paths_figure`) for every query of the runs.

    Problems come from `problems` (by name) or are loaded from the runs' `problem_file` column.
    """
    if runs.empty:
        return []
    problems = dict(problems) if problems is not None else _load_run_problems(runs)
    first = _first_solved_paths(runs, paths)
    written: list[Path] = []
    for (name, query), group in runs.groupby(["problem", "query"], sort=True):
        problem = problems.get(str(name))
        if problem is not None:
            written += save_figure(paths_figure(problem, group, first, frames),
                                   Path(out_dir) / f"paths-{_safe(name)}-{_safe(query)}", formats)
    return written
