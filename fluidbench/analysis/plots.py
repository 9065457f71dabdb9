"""Figures of a result set (docs/cli.md `fluidbench plot DIR`): metrics, rates, anytime curves, arm frames, C-space.

Every function writes PNG and PDF (``formats``) with deterministic names and returns the files it wrote:

- :func:`plot_metrics` -> ``metrics-<problem>``: box plots per preset of solve time (s, log), path length and
  simplified path length (rad), smoothness and minimum clearance (m), pooled over the problem's queries and runs.
- :func:`plot_rates` -> ``rates``: success and valid rate per problem and preset (Wilson 95% intervals).
- :func:`plot_cost_vs_time` -> ``cost-vs-time-<problem>-<query>``: best cost (rad) against time (s) for presets that
  record progress, median and interquartile band over runs on a common time grid (as OMPL's Benchmark / Planner
  Arena do), plus the fraction of runs holding a solution.
- :func:`plot_paths` -> ``paths-<problem>-<query>``: one arm-frame panel per preset (its first solved run).
- :func:`plot_cspace` -> ``cspace-<problem>-<query>``: the 3-D C-space, C-obstacle boundary on a grid (exact planar
  geometry, which the FCL scene is tested against), optional S-space model surfaces and each preset's path.
- :func:`plot_all` reads a result directory and writes all of them into ``DIR/figures``.

Names in file names are reduced to ``[A-Za-z0-9._-]``. Preset colours are fixed by the sorted preset list.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from fluidbench.analysis.stats import flag, valid_mask, wilson_interval  # noqa: E402
from fluidbench.bench.metrics import resample  # noqa: E402
from fluidbench.world.geometry import collides  # noqa: E402
from fluidbench.world.problem import Problem, Query, load_problem  # noqa: E402
from fluidbench.world.scene import Box, Obstacle, Wall  # noqa: E402

__all__ = [
    "CSpaceGrid",
    "cspace_grid",
    "plot_all",
    "plot_arm_frames",
    "plot_cost_vs_time",
    "plot_cspace",
    "plot_metrics",
    "plot_paths",
    "plot_rates",
]

log = logging.getLogger(__name__)

FORMATS = ("png", "pdf")
DPI = 120
METRICS: tuple[tuple[str, str, str], ...] = (
    # (column, axis label with unit, the runs it is drawn over: "valid" (times: stats.VALID_TIME_RULE) or "solved")
    ("time_s", "solve time (s, valid runs)", "valid"),
    ("path_length", "path length (rad)", "solved"),
    ("path_length_simplified", "simplified path length (rad)", "solved"),
    ("smoothness", "smoothness (1/rad², lower = smoother)", "solved"),
    ("clearance_min", "min clearance (m)", "solved"),
)
_OBSTACLE_COLORS = ("dimgray", "sienna", "darkkhaki", "rosybrown", "slategray", "tan")  # not in tab10


# ----------------------------------------------------------------------------------------------------- helpers
def _safe(name: object) -> str:
    """A file-name-safe form of a problem / query name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_") or "unnamed"


def save_figure(fig: plt.Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Save fig as stem.<fmt> for each format (PDF without a creation date, so reruns are identical); close it."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        path = stem.parent / f"{stem.name}.{fmt}"
        metadata = {"CreationDate": None} if fmt == "pdf" else None
        fig.savefig(path, dpi=DPI, bbox_inches="tight", metadata=metadata)
        out.append(path)
    plt.close(fig)
    return out


def preset_colors(presets: Iterable[str]) -> dict[str, str]:
    names = sorted(set(str(p) for p in presets))
    cmap = plt.get_cmap("tab10")
    return {name: matplotlib.colors.to_hex(cmap(i % 10)) for i, name in enumerate(names)}


def _as_path(value: object) -> np.ndarray:
    """A stored path (list of waypoints, possibly numpy object arrays from parquet) as an (n, dof) float array."""
    return np.array([np.asarray(w, dtype=float) for w in value], dtype=float)


def _progress(text: object) -> np.ndarray:
    """The progress JSON ([[time_s, best_cost], ...]) as an (n, 2) array sorted by time; empty -> shape (0, 2)."""
    if text is None or (isinstance(text, float) and math.isnan(text)) or pd.isna(text) or not str(text).strip():
        return np.zeros((0, 2))
    try:
        samples = json.loads(str(text))
    except json.JSONDecodeError:
        return np.zeros((0, 2))
    rows = [(float(t), float(c) if c is not None else math.inf) for t, c in samples] if samples else []
    if not rows:
        return np.zeros((0, 2))
    a = np.array(rows, dtype=float)
    a[~np.isfinite(a[:, 1]), 1] = np.inf
    return a[np.argsort(a[:, 0], kind="stable")]


# ------------------------------------------------------------------------------------------------- arm frames
def draw_obstacles(ax: plt.Axes, obstacles: Sequence[Obstacle], extent: float) -> None:
    """Walls (grey half-planes, dashed line) and boxes (grey rectangles) within ``extent`` m of the base."""
    for obstacle in obstacles:
        if isinstance(obstacle, Wall):
            n = obstacle.unit_normal
            p = np.asarray(obstacle.point, float)
            t = np.array([-n[1], n[0]])
            far = 4.0 * extent
            corners = [p + far * t, p - far * t, p - far * t - far * n, p + far * t - far * n]
            ax.add_patch(Polygon(corners, closed=True, color="0.75", zorder=0))
            ax.plot(*np.stack([p + far * t, p - far * t]).T, "k--", lw=0.8)
        elif isinstance(obstacle, Box):
            c, (w, h), a = np.asarray(obstacle.center), obstacle.size, obstacle.yaw
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2.0
            ax.add_patch(Polygon(c + local @ rot.T, closed=True, color="0.6", zorder=0))


def _draw_arm_frames(ax: plt.Axes, problem: Problem, path: np.ndarray, frames: int, legend: bool = True) -> None:
    """Arm poses equally spaced in C-space arc length along the path (start light, goal dark), tip trace."""
    arm = problem.arm
    dense = resample(np.asarray(path, float), 0.01)
    picks = dense[np.linspace(0, len(dense) - 1, frames).round().astype(int)]
    extent = arm.reach * 1.1
    draw_obstacles(ax, problem.obstacles, extent)
    tips = arm.end_effector(dense)
    ax.plot(tips[:, 0], tips[:, 1], color="tab:orange", lw=1, label="end effector")
    for i, q in enumerate(picks):
        joints = arm.joint_positions(q)
        shade = 0.25 + 0.75 * i / max(frames - 1, 1)
        ax.plot(joints[:, 0], joints[:, 1], "-o", color=plt.cm.Blues(shade), lw=2.5, ms=3, label=f"t{i}")
    frame_axes(ax, extent)
    if legend:
        ax.legend(loc="lower right", fontsize=7)


def frame_axes(ax: plt.Axes, extent: float) -> None:
    """Square workspace axes of half-width ``extent`` m, labelled in m."""
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def plot_arm_frames(problem: Problem, path: np.ndarray, out: Path, frames: int = 6, title: str = "") -> Path:
    """Draw `frames` arm poses equally spaced in C-space arc length along the path (start light, goal dark)."""
    fig, ax = plt.subplots(figsize=(5, 5))
    _draw_arm_frames(ax, problem, path, frames)
    ax.set_title(title or problem.name)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return out


# ---------------------------------------------------------------------------------------------------- metrics
def metrics_grid(presets: int) -> int:
    """Columns of the metrics figure's panel grid: 3 for up to 3 presets, 2 up to 8, 1 beyond (each panel widens
    with its presets; the figure stays within about 14 inches)."""
    return 3 if presets <= 3 else 2 if presets <= 8 else 1


def plot_metrics(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """One figure per problem, `metrics-<problem>`: a box plot per METRICS column and preset, all queries pooled.

    The panels form a grid of metrics_grid(presets) columns, so many presets give a readable page, not a strip.

    Solve time is over valid runs only (a failed run has no time: stats.VALID_TIME_RULE), the path metrics over
    solved runs (a path failing the strict FCL re-check is a red x). Each box has its run count under the axis.
    """
    written: list[Path] = []
    colors = preset_colors(runs["preset"].dropna())
    for problem, group in runs.groupby("problem", sort=True):
        presets = sorted(group["preset"].dropna().unique())
        solved = flag(group["solved"])
        valid = flag(group["valid"])
        width = max(2.4, 0.75 * len(presets) + 1.2)
        ncols = metrics_grid(len(presets))
        nrows = math.ceil(len(METRICS) / ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, 3.8 * nrows), squeeze=False)
        for ax in axes.flat[len(METRICS):]:
            ax.set_visible(False)
        rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
        for ax, (column, label, over) in zip(axes.flat, METRICS):
            data, bad, counts = [], [], []
            for preset in presets:
                mask = (group["preset"] == preset).to_numpy() & (solved & valid if over == "valid" else solved)
                values = group.loc[mask, column].to_numpy(dtype=float)
                flags = ~valid[mask]
                keep = np.isfinite(values)
                data.append(values[keep])
                bad.append(flags[keep])
                counts.append(int(keep.sum()))
            positions = np.arange(1, len(presets) + 1)
            shown = [i for i, d in enumerate(data) if len(d)]
            if shown:
                parts = ax.boxplot([data[i] for i in shown], positions=positions[shown], widths=0.55,
                                   patch_artist=True, showfliers=False, medianprops={"color": "k"})
                for i, patch in zip(shown, parts["boxes"]):
                    patch.set_facecolor(colors[presets[i]])
                    patch.set_alpha(0.45)
            for i, (d, b) in enumerate(zip(data, bad)):
                x = positions[i] + rng.uniform(-0.12, 0.12, len(d))
                ax.plot(x[~b], d[~b], ".", color="k", ms=3, alpha=0.6)
                ax.plot(x[b], d[b], "x", color="tab:red", ms=5)
                if not len(d):
                    ax.text(positions[i], 0.5, "none", transform=ax.get_xaxis_transform(), ha="center",
                            va="center", color="0.4", fontsize=8)
            finite = np.concatenate(data) if data else np.zeros(0)
            if column == "time_s" and len(finite) and np.all(finite > 0):
                ax.set_yscale("log")
            if column == "clearance_min" and len(finite) and finite.min() <= 0.0:
                ax.axhline(0.0, color="tab:red", lw=0.8, ls=":")
            ax.set_xticks(positions, [f"{p}\n(n={c})" for p, c in zip(presets, counts)],
                          rotation=30 if len(presets) > 3 else 0, ha="right" if len(presets) > 3 else "center",
                          fontsize=8)
            ax.set_xlim(0.4, len(presets) + 0.6)
            ax.set_ylabel(label)
            ax.set_title(label.split(" (")[0], fontsize=10)
            ax.grid(axis="y", alpha=0.3)
        queries = group["query"].nunique()
        handles = [Line2D([], [], ls="", marker="x", color="tab:red", label="path failing the strict FCL re-check")]
        fig.legend(handles=handles, loc="upper right", fontsize=8, frameon=False)
        fig.suptitle(f"{problem}: {queries} quer{'y' if queries == 1 else 'ies'} pooled, "
                     f"{len(group)} runs", fontsize=11)
        fig.tight_layout()
        written += save_figure(fig, Path(out_dir) / f"metrics-{_safe(problem)}", formats)
    return written


# ------------------------------------------------------------------------------------------------------ rates
def plot_rates(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`rates`: success rate and valid rate (solved and passing the strict FCL re-check) per problem and preset.

    Rates are over runs on queries not labelled unsolvable (as report.report_table), with Wilson 95% intervals.
    """
    if runs.empty:
        return []
    eligible = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    problems = sorted(eligible["problem"].dropna().unique())
    presets = sorted(eligible["preset"].dropna().unique())
    if not problems or not presets:
        return []
    colors = preset_colors(runs["preset"].dropna())
    fig, axes = plt.subplots(1, 2, figsize=(max(4.5, 1.2 + len(problems) * (0.5 * len(presets) + 0.6)) * 2, 4.0),
                             squeeze=False)
    width = 0.8 / len(presets)
    for ax, (title, kind) in zip(axes[0], (("success rate", "solved"), ("valid rate", "valid"))):
        for j, preset in enumerate(presets):
            xs, ys, lo, hi, labels = [], [], [], [], []
            for i, problem in enumerate(problems):
                g = eligible[(eligible["problem"] == problem) & (eligible["preset"] == preset)]
                if g.empty:
                    continue
                hit = flag(g["solved"]) & (flag(g["valid"]) if kind == "valid" else True)
                k, n = int(hit.sum()), len(g)
                a, b = wilson_interval(int(k), int(n))
                xs.append(i - 0.4 + width * (j + 0.5))
                ys.append(k / n)
                lo.append(max(0.0, k / n - a))
                hi.append(max(0.0, b - k / n))
                labels.append(f"{k}/{n}")
            ax.bar(xs, ys, width * 0.92, color=colors[preset], label=preset, yerr=[lo, hi], capsize=2,
                   error_kw={"lw": 0.8})
            for x, text in zip(xs, labels):
                ax.text(x, 0.02, text, ha="center", va="bottom", fontsize=7, rotation=90 if len(presets) > 4 else 0,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7})
        ax.set_xticks(range(len(problems)), problems, rotation=20 if len(problems) > 2 else 0,
                      ha="right" if len(problems) > 2 else "center")
        ax.set_ylim(0, 1.15)
        ax.set_yticks(np.linspace(0, 1, 6))
        ax.set_ylabel(f"{title} (fraction of runs)")
        ax.set_title(title + (" (solved and strict FCL re-check passed)" if kind == "valid" else " (solved)"),
                     fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0][1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="preset")
    fig.suptitle("Runs on queries not labelled unsolvable; bars: Wilson 95% interval", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, Path(out_dir) / "rates", formats)


# ------------------------------------------------------------------------------------------------ cost v time
def _best_cost_on_grid(progress: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Best cost so far at each grid time (+inf before the first solution; held after the last sample)."""
    out = np.full(grid.shape, np.inf)
    if len(progress) == 0:
        return out
    best = np.minimum.accumulate(progress[:, 1])
    idx = np.searchsorted(progress[:, 0], grid, side="right") - 1
    have = idx >= 0
    out[have] = best[idx[have]]
    return out


def first_solutions(group: pd.DataFrame, presets: Sequence[str]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """preset -> (time_s, path_length) of its valid runs in ``group``: the one solution of a first-solution planner
    (the fluid planner, RRTConnect, PRM), which records no cost over time."""
    valid = valid_mask(group)
    out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for preset in presets:
        mask = valid & (group["preset"] == preset).to_numpy()
        t = group.loc[mask, "time_s"].to_numpy(dtype=float)
        c = group.loc[mask, "path_length"].to_numpy(dtype=float)
        keep = np.isfinite(t) & np.isfinite(c) & (t > 0)
        if keep.any():
            out[preset] = (t[keep], c[keep])
    return out


def cost_vs_time_figure(group: pd.DataFrame, anytime: Sequence[str], colors: Mapping[str, str],
                        grid_points: int = 400) -> plt.Figure:
    """The cost-vs-time figure of one (problem, query): anytime curves, first solutions as points, log time axis.

    Each anytime run's best cost is a step function of time on a log-spaced grid from the earliest solution (or
    budget / 1e4) to the longest budget / run; a run without a solution yet counts as +inf, so the median line starts
    once half the runs have one. Band: 25%-75% order statistics over runs. Presets without progress (first-solution
    planners) are drawn as one point per solved run at (time_s, path_length) with their median as a large marker.
    Lower panel: fraction of runs with a solution, for every preset.
    """
    progress = group["_progress"]
    ends = [group["budget_s"].max(), group["time_s"].max()] + [p[-1, 0] for p in progress if len(p)]
    t_end = max([e for e in ends if np.isfinite(e) and e > 0] or [1.0])
    others = sorted(set(group["preset"].dropna()) - set(anytime))
    points = first_solutions(group, others)
    starts = [p[0, 0] for p in progress if len(p) and p[0, 0] > 0] + [t.min() for t, _ in points.values()]
    t_start = min([t_end / 1e4, *starts]) / 1.5
    grid = np.geomspace(t_start, t_end, grid_points)
    fig, (ax, ax_n) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, height_ratios=[3, 1])
    show = lambda a: np.where(np.isfinite(a), a, np.nan)  # noqa: E731
    for preset in anytime:
        g = group[group["preset"] == preset]
        if g.empty:
            continue
        curves = np.stack([_best_cost_on_grid(p, grid) for p in g["_progress"]])
        color = colors[preset]
        median = np.median(curves, axis=0)
        low = np.quantile(curves, 0.25, axis=0, method="lower")
        high = np.quantile(curves, 0.75, axis=0, method="higher")
        if len(curves) <= 50:
            for c in curves:
                ax.plot(grid, show(c), color=color, lw=0.5, alpha=0.25, drawstyle="steps-post")
        ax.fill_between(grid, show(low), show(high), color=color, alpha=0.2, step="post", lw=0)
        ax.plot(grid, show(median), color=color, lw=2, drawstyle="steps-post",
                label=f"{preset} (median of {len(curves)} runs, band 25-75%)")
        ax_n.plot(grid, np.isfinite(curves).mean(axis=0), color=color, lw=1.5, drawstyle="steps-post")
    for preset in others:
        n = int((group["preset"] == preset).sum())
        color = colors[preset]
        times, costs = points.get(preset, (np.zeros(0), np.zeros(0)))
        if len(times):
            ax.plot(times, costs, "o", color=color, ms=3, alpha=0.5)
            ax.plot([np.median(times)], [np.median(costs)], "D", color=color, ms=8, mec="k",
                    label=f"{preset} (first solution: {len(times)} of {n} runs, median)")
        ax_n.plot(grid, np.searchsorted(np.sort(times), grid, side="right") / max(n, 1), color=color, lw=1.5,
                  ls="--", drawstyle="steps-post")
    problem, query = group["problem"].iloc[0], group["query"].iloc[0]
    ax.set_ylabel("path cost: C-space length (rad)")
    ax.set_title(f"{problem} / {query}: best cost against time", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax_n.set_xscale("log")
    ax_n.set_ylim(-0.05, 1.05)
    ax_n.set_ylabel("runs solved\n(fraction)")
    ax_n.set_xlabel("time since solve started (s, log scale)")
    ax_n.set_xlim(t_start, t_end)
    ax_n.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def plot_cost_vs_time(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS,
                      grid_points: int = 400) -> list[Path]:
    """`cost-vs-time-<problem>-<query>` (cost_vs_time_figure) for every (problem, query) on which some preset
    records progress (anytime planners); the first-solution presets of those runs are drawn beside them. None -> []."""
    if runs.empty:
        return []
    progress = runs["progress"].map(_progress)
    has = progress.map(len) > 0
    anytime = sorted(runs.loc[has.to_numpy(), "preset"].dropna().unique())
    if not anytime:
        log.info("no progress samples: no cost-vs-time figures")
        return []
    colors = preset_colors(runs["preset"].dropna())
    written: list[Path] = []
    frame = runs.assign(_progress=progress)
    for (problem, query), group in frame.groupby(["problem", "query"], sort=True):
        if not (group["_progress"].map(len) > 0).any():
            continue
        fig = cost_vs_time_figure(group, anytime, colors, grid_points)
        written += save_figure(fig, Path(out_dir) / f"cost-vs-time-{_safe(problem)}-{_safe(query)}", formats)
    return written


# ----------------------------------------------------------------------------------------------------- paths
def _first_solved_paths(runs: pd.DataFrame, paths: pd.DataFrame) -> dict[tuple[str, str, str], tuple[dict, np.ndarray]]:
    """(problem, query, preset) -> (the run row, its path) of the solved run with the lowest run number."""
    if paths is None or paths.empty:
        return {}
    keys = ["suite", "problem", "query", "preset", "run"]
    left = runs[flag(runs["solved"])].copy()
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


def plot_paths(runs: pd.DataFrame, paths: pd.DataFrame, out_dir: Path, problems: Mapping[str, Problem] | None = None,
               frames: int = 6, formats: Sequence[str] = FORMATS) -> list[Path]:
    """`paths-<problem>-<query>`: a grid of arm-frame panels, one per preset, from its first solved run.

    Problems come from `problems` (by name) or are loaded from the runs' `problem_file` column; a preset without a
    solved run gets an empty panel saying so.
    """
    if runs.empty:
        return []
    problems = dict(problems) if problems is not None else _load_run_problems(runs)
    first = _first_solved_paths(runs, paths)
    written: list[Path] = []
    for (name, query), group in runs.groupby(["problem", "query"], sort=True):
        problem = problems.get(str(name))
        if problem is None:
            continue
        presets = sorted(group["preset"].dropna().unique())
        cols = min(len(presets), 4)
        rows = math.ceil(len(presets) / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.7 * rows + 0.4), squeeze=False)
        extent = problem.arm.reach * 1.1
        for ax, preset in zip(axes.flat, presets):
            found = first.get((str(name), str(query), str(preset)))
            if found is None:
                draw_obstacles(ax, problem.obstacles, extent)
                frame_axes(ax, extent)
                ax.text(0, 0, "no solved run", ha="center", va="center", color="tab:red")
                ax.set_title(f"{preset}", fontsize=9)
                continue
            row, path = found
            _draw_arm_frames(ax, problem, path, frames, legend=False)
            valid = row.get("valid")
            verdict = "valid" if (valid is True or (valid is not None and not pd.isna(valid) and bool(valid))) \
                else "FAILS strict re-check"
            ax.set_title(f"{preset} (run {row['run']})\n{row['path_length']:.2f} rad, {verdict}", fontsize=9,
                         color="k" if verdict == "valid" else "tab:red")
        for ax in list(axes.flat)[len(presets):]:
            ax.set_visible(False)
        fig.suptitle(f"{name} / {query}: arm frames along each preset's first solved path "
                     f"(light = start, dark = goal; orange: end effector)", fontsize=10)
        fig.tight_layout()
        written += save_figure(fig, Path(out_dir) / f"paths-{_safe(name)}-{_safe(query)}", formats)
    return written


# ----------------------------------------------------------------------------------------------------- C-space
@dataclass(frozen=True)
class CSpaceGrid:
    """A regular grid over the joint bounds: `axes[i]` the grid angles of joint i (rad); `label[i, j, k]` the index
    of the first obstacle the arm touches at (axes[0][i], axes[1][j], axes[2][k]), -1 where it is free."""

    axes: tuple[np.ndarray, ...]
    label: np.ndarray

    @property
    def invalid(self) -> np.ndarray:
        """Bool grid: the configuration collides (the C-obstacle)."""
        return self.label >= 0

    def points(self) -> np.ndarray:
        """All grid configurations, shape (n0, n1, ..., dof), rad."""
        return np.stack(np.meshgrid(*self.axes, indexing="ij"), axis=-1)

    def boundary(self) -> np.ndarray:
        """Invalid grid points with a free 6-neighbour (the C-obstacle's surface on the grid)."""
        inv = self.invalid
        edge = np.zeros_like(inv)
        for axis in range(inv.ndim):
            for shift in (1, -1):
                neighbour = np.roll(inv, shift, axis=axis)
                index = [slice(None)] * inv.ndim
                index[axis] = 0 if shift == 1 else -1  # no wrap-around neighbour at the bounds
                neighbour[tuple(index)] = True
                edge |= ~neighbour
        return inv & edge


def cspace_grid(problem: Problem, n: int = 40, chunk: int = 20_000) -> CSpaceGrid:
    """Label an n^dof grid over the bounds by obstacle (vectorised exact planar geometry, as FCL decides it)."""
    axes = tuple(np.linspace(lo, hi, n) for lo, hi in zip(problem.bounds.lower, problem.bounds.upper))
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, problem.dof)
    label = np.full(len(q), -1, dtype=int)
    for start in range(0, len(q), chunk):
        block = q[start:start + chunk]
        out = label[start:start + chunk]
        for i in reversed(range(len(problem.obstacles))):  # reversed: the first obstacle wins where they overlap
            out[collides(problem.arm, [problem.obstacles[i]], block)] = i
    return CSpaceGrid(axes=axes, label=label.reshape((n,) * problem.dof))


def _surface_points(m: object, dim: int, centre: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Points c + rho(u) u of one model's surface on a direction grid (rad): (rows, cols, 3), NaN outside bounds."""
    if dim == 3:
        polar, azim = np.meshgrid(np.linspace(0, np.pi, 13), np.linspace(0, 2 * np.pi, 25), indexing="ij")
        u = np.stack([np.sin(polar) * np.cos(azim), np.sin(polar) * np.sin(azim), np.cos(polar)], axis=-1)
        rho = np.array([[m.rho(d) for d in row] for row in u])
        pts = centre + np.where(rho[..., None] > 0, rho[..., None], np.nan) * u
    else:  # a disc in (theta_1, theta_2) extruded along theta_3: rings at 5 heights
        a = np.linspace(0, 2 * np.pi, 49)
        u = np.stack([np.cos(a), np.sin(a)], axis=-1)
        rho = np.array([m.rho(d) for d in u])
        ring = centre + np.where(rho[:, None] > 0, rho[:, None], np.nan) * u
        t3 = np.linspace(lower[2], upper[2], 5)
        pts = np.stack([np.broadcast_to(ring[None, :, 0], (len(t3), len(a))),
                        np.broadcast_to(ring[None, :, 1], (len(t3), len(a))),
                        np.broadcast_to(t3[:, None], (len(t3), len(a)))], axis=-1).copy()
    outside = np.any((pts < lower - 1e-9) | (pts > upper + 1e-9), axis=-1)
    pts[outside] = np.nan
    return pts


def _model_surfaces(problem: Problem, models: object) -> tuple[list[np.ndarray], str]:
    """Surface point grids of each S-space model of the problem, and a note saying what they are (or why none)."""
    if models is None:
        return [], ""
    from fluidbench.planning.fluid.obstacles import ModelNotApplicable, ObstacleModels, build_models

    if isinstance(models, ObstacleModels):
        built, kind = models, "given"
    else:
        kind = str(models)
        try:
            built = build_models(problem, kind)
        except ModelNotApplicable as error:
            return [], f"no {kind} S-space model: {error}"
    lower, upper = problem.bounds.lower, problem.bounds.upper
    surfaces = []
    try:
        for i in range(len(built)):
            dim = int(built.dims[i])
            if built.names[i] == "free space":
                continue
            pts = _surface_points(built.map(i), dim, built.rows[i, :dim], lower, upper)
            if np.isfinite(pts).any():
                surfaces.append(pts)
    except Exception as error:  # noqa: BLE001 - an overlay must not cost the figure; say why it is missing
        log.warning("problem %s: S-space model surfaces failed (%s: %s)", problem.name, type(error).__name__, error)
        return [], f"{kind} S-space models not drawn ({type(error).__name__})"
    return surfaces, f"{kind} S-space obstacle models ({len(surfaces)} surfaces)"


@functools.lru_cache(maxsize=8)
def _cached_surfaces(problem: Problem, kind: str | None) -> tuple[list[np.ndarray], str]:
    return _model_surfaces(problem, kind)


def plot_cspace(problem: Problem, paths_by_preset: Mapping[str, np.ndarray], out: Path, models: object = "exact",
                query: Query | None = None, grid: CSpaceGrid | None = None, n: int = 40,
                colors: Mapping[str, str] | None = None, formats: Sequence[str] = FORMATS) -> list[Path]:
    """The 3-D C-space (rad) in two panels with the same view and every preset's path as a line: left, the
    C-obstacle as the surface points of an n^3 grid (exact planar geometry, which agrees with FCL; one colour per
    obstacle); right, the S-space model surfaces as wireframes (`models` "exact" | "paper" | an ObstacleModels;
    None, or a scene the model does not apply to: the grid again from another side, with a note).

    `out` is the file stem (a .png / .pdf suffix is dropped); returns the files written, [] unless dof == 3.
    """
    if problem.dof != 3:
        log.info("problem %s has %d joints: no 3-D C-space figure", problem.name, problem.dof)
        return []
    out = Path(out)
    if out.suffix.lower() in (".png", ".pdf"):
        out = out.with_suffix("")
    grid = grid if grid is not None else cspace_grid(problem, n)
    boundary = grid.boundary()
    points = grid.points()
    if models is None or isinstance(models, str):
        surfaces, note = _cached_surfaces(problem, models)
    else:
        surfaces, note = _model_surfaces(problem, models)
    colors = dict(colors) if colors is not None else preset_colors(paths_by_preset)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    fig = plt.figure(figsize=(13, 6.4))
    handles: list[Line2D] = []
    panels = [("grid", (24, -58)), ("models" if surfaces else "grid", (24, -58) if surfaces else (20, 32))]
    for k, (content, (elev, azim)) in enumerate(panels):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d", computed_zorder=False)
        if content == "grid":
            for i in range(len(problem.obstacles)):
                sel = boundary & (grid.label == i)
                if not sel.any():
                    continue
                p = points[sel]
                color = _OBSTACLE_COLORS[i % len(_OBSTACLE_COLORS)]
                ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=5, color=color, alpha=0.45, rasterized=True,
                           linewidths=0, depthshade=False)
                if k == 0:
                    kind = type(problem.obstacles[i]).__name__.lower()
                    handles.append(Line2D([], [], ls="", marker="o", color=color, alpha=0.6,
                                          label=f"C-obstacle of {kind} {i}"))
            ax.set_title(f"C-obstacle surface on a {grid.label.shape[0]}^3 grid (collision = FCL's)", fontsize=9)
        else:
            for pts in surfaces:
                ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="tab:purple", lw=0.4, alpha=0.45,
                                  rstride=1, cstride=2 if pts.shape[0] > 5 else 4)
            handles.append(Line2D([], [], color="tab:purple", lw=0.8, label=note))
            ax.set_title(note, fontsize=9)
        for preset in sorted(paths_by_preset):
            path = np.asarray(paths_by_preset[preset], dtype=float)
            if path.ndim != 2 or path.shape[1] != 3 or not len(path):
                continue
            ax.plot(path[:, 0], path[:, 1], path[:, 2], color=colors.get(preset, "k"), lw=2.0)
            if k == 0:
                handles.append(Line2D([], [], color=colors.get(preset, "k"), lw=2, label=f"path: {preset}"))
        ends = (query.start, query.goal) if query is not None else None
        if ends is None and paths_by_preset:
            first = np.asarray(paths_by_preset[sorted(paths_by_preset)[0]], dtype=float)
            ends = (first[0], first[-1]) if first.ndim == 2 and len(first) else None
        if ends is not None:
            ax.scatter(*np.asarray(ends[0])[:, None], s=50, color="tab:green", marker="o", depthshade=False)
            ax.scatter(*np.asarray(ends[1])[:, None], s=90, color="tab:red", marker="*", depthshade=False)
            if k == 0:
                handles += [Line2D([], [], ls="", marker="o", color="tab:green", label="start"),
                            Line2D([], [], ls="", marker="*", ms=10, color="tab:red", label="goal")]
        ax.set_xlim(lower[0], upper[0])
        ax.set_ylim(lower[1], upper[1])
        ax.set_zlim(lower[2], upper[2])
        ax.set_xlabel("θ1 (rad)")
        ax.set_ylabel("θ2 (rad)")
        ax.set_zlabel("θ3 (rad)")
        ax.view_init(elev=elev, azim=azim)
        ax.set_box_aspect((1, 1, 1), zoom=0.9)
    if not surfaces and note:
        handles.append(Line2D([], [], ls="", label=note))
    title = f"{problem.name}" + (f" / {query.name}" if query is not None else "") + \
        ": C-space of absolute link angles and the planners' paths"
    fig.suptitle(title, fontsize=11)
    fig.legend(handles=handles, loc="lower center", ncol=min(4, max(1, len(handles))), fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.0, right=0.97, top=0.9, bottom=0.1, wspace=0.02)
    return save_figure(fig, out, formats)


# ------------------------------------------------------------------------------------------------------- all
def plot_all(result_dir: Path, formats: Sequence[str] = FORMATS, models: object = "exact",
             queries_per_problem: int | None = None) -> list[Path]:
    """Read DIR/runs.parquet (+ DIR/paths.parquet and the problem files) and write every figure into DIR/figures.

    Per-query figures (paths, C-space) are made for the first `queries_per_problem` queries of each problem in
    sorted order (None = all). Returns the files written, in a deterministic order.
    """
    result_dir = Path(result_dir)
    runs = pd.read_parquet(result_dir / "runs.parquet")
    paths_file = result_dir / "paths.parquet"
    paths = pd.read_parquet(paths_file) if paths_file.is_file() else pd.DataFrame(columns=["suite", "problem",
                                                                                           "query", "preset",
                                                                                           "run", "path"])
    out_dir = result_dir / "figures"
    if queries_per_problem is not None:
        keep = runs.groupby("problem")["query"].transform(
            lambda s: s.isin(sorted(s.dropna().unique())[:queries_per_problem]))
        per_query = runs[keep.to_numpy(dtype=bool)]
    else:
        per_query = runs
    written = plot_metrics(runs, out_dir, formats)
    written += plot_rates(runs, out_dir, formats)
    written += plot_cost_vs_time(per_query, out_dir, formats)
    problems = _load_run_problems(runs, result_dir)
    written += plot_paths(per_query, paths, out_dir, problems=problems, formats=formats)
    first = _first_solved_paths(per_query, paths)
    colors = preset_colors(runs["preset"].dropna())
    for name, problem in problems.items():
        if problem.dof != 3:
            continue
        grid = cspace_grid(problem)
        for query_name in sorted(per_query.loc[per_query["problem"] == name, "query"].dropna().unique()):
            by_preset = {preset: path for (p, q, preset), (_row, path) in first.items()
                         if p == name and q == query_name}
            try:
                query = problem.query(str(query_name))
            except KeyError:
                query = None
            written += plot_cspace(problem, by_preset, out_dir / f"cspace-{_safe(name)}-{_safe(query_name)}",
                                   models=models, query=query, grid=grid, colors=colors, formats=formats)
    return written
