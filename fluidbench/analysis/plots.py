"""Figures of a result set (docs/cli.md `fluidbench plot DIR`): rates, metrics, anytime curves, arm frames, C-space.

Every function writes PNG and PDF (``formats``) with deterministic names and returns the files it wrote. Summary
figures are made per *group* (a family, or a problem); per-query figures for chosen queries:

- :func:`plot_rates` -> ``rates``: success and valid rate per group and preset (Wilson 95 % intervals), a panel per
  group.
- :func:`plot_metrics` -> ``metrics-<group>``: box plots per preset of solve time (s, log; valid runs), path length and
  simplified path length (rad), smoothness and minimum clearance (m), pooled over the group's queries and runs.
- :func:`plot_cost_vs_time` -> ``cost-vs-time-<group>`` (cost relative to the best found on each query, queries
  pooled) or ``cost-vs-time-<problem>-<query>``: best cost against time (s) for presets that record progress, median
  and interquartile band over runs on a common time grid (as OMPL's Benchmark / Planner Arena do), first solutions as
  points, and the fraction of runs holding a solution.
- :func:`plot_paths` -> ``paths-<problem>-<query>`` (kind ``arm-frames``): one arm-frame panel per preset (its first
  solved run).
- :func:`plot_cspace` -> ``cspace-<problem>-<query>``: the 3-D C-space, C-obstacle boundary on a grid (exact planar
  geometry, which the FCL scene is tested against), optional S-space model surfaces and each preset's path.
- :func:`plot_all` reads a result directory and writes the chosen kinds into ``DIR/figures``.

Names in file names are reduced to ``[A-Za-z0-9._-]``. Preset colours and markers: :mod:`fluidbench.analysis.style`
(fixed by the sorted preset list; no pyplot, no backend switch).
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
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.lines import Line2D

from fluidbench.analysis.stats import solved_mask, valid_mask, wilson_interval
from fluidbench.analysis.style import (
    PAGE_WIDTH_IN,
    RC,
    PresetStyle,
    log_axis,
    new_figure,
    panel_grid,
    preset_colors,
    preset_styles,
    styled,
    suptitle,
)
from fluidbench.bench.metrics import METRIC_REGISTRY, resample
from fluidbench.world.geometry import collides
from fluidbench.world.problem import Problem, Query, load_problem
from fluidbench.world.obstacles import Obstacle

__all__ = [
    "GROUPINGS",
    "KINDS",
    "METRICS",
    "CSpaceGrid",
    "cost_vs_time_figure",
    "cspace_figure",
    "cspace_grid",
    "draw_obstacles",
    "first_solutions",
    "frame_axes",
    "metrics_figure",
    "paths_figure",
    "plot_all",
    "plot_arm_frames",
    "plot_cost_vs_time",
    "plot_cspace",
    "plot_metrics",
    "plot_paths",
    "plot_rates",
    "preset_colors",
    "rates_figure",
    "relative_costs",
    "save_figure",
    "select_queries",
]

log = logging.getLogger(__name__)

FORMATS = ("png", "pdf")
KINDS = ("rates", "metrics", "cost-vs-time", "arm-frames", "cspace")
"""The figure kinds of ``fluidbench plot --kinds`` (``all``: every one)."""
GROUPINGS = ("family", "problem", "query")
"""``--by``: summary figures per family, per problem, or per problem plus the per-query figures of every query."""
METRICS: tuple[tuple[str, str, str], ...] = tuple(
    (m.name, m.plot_label, m.summary) for m in METRIC_REGISTRY if m.plot_label is not None)
"""The metrics figure's panels, from the metric registry (a ``Metric`` with a ``plot_label``): (column, axis label
with unit, the runs it is drawn over: "valid" (times: stats.VALID_TIME_RULE) or "solved")."""
_OBSTACLE_COLORS = ("dimgray", "sienna", "darkkhaki", "rosybrown", "slategray", "tan")  # not preset colours


# ----------------------------------------------------------------------------------------------------- helpers
def _safe(name: object) -> str:
    """A file-name-safe form of a problem / query name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).strip("_") or "unnamed"


def save_figure(fig: Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Save fig as stem.<fmt> for each format (PNG at RC's dpi; PDF without a creation date, so reruns are
    identical) and release it; the files written."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    with matplotlib.rc_context(RC):
        engine = fig.get_layout_engine()
        if isinstance(engine, ConstrainedLayoutEngine):  # laid out once, for every format
            engine.execute(fig)
            fig.set_layout_engine("none")
        for fmt in formats:
            path = stem.parent / f"{stem.name}.{fmt}"
            metadata = {"CreationDate": None} if fmt == "pdf" else None
            fig.savefig(path, bbox_inches="tight", metadata=metadata)
            out.append(path)
    if fig.canvas.manager is not None:  # a pyplot figure (made by a caller): pyplot holds it until closed
        import matplotlib.pyplot as plt

        plt.close(fig)
    return out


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


def _group_key(by: str) -> str:
    """The run column a summary figure is made per: family for ``family``, else problem."""
    if by not in GROUPINGS:
        raise ValueError(f"unknown grouping {by!r} (known: {', '.join(GROUPINGS)})")
    return "family" if by == "family" else "problem"


def _presets(frame: pd.DataFrame) -> list[str]:
    return sorted(frame["preset"].dropna().astype(str).unique())


# ------------------------------------------------------------------------------------------------- arm frames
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


def _panels(fig: Figure, count: int, rows: int, cols: int, sharex: bool = False, sharey: bool = False,
            xlabel: str | None = None) -> list[Axes]:
    """The first `count` axes of a rows x cols grid in reading order (the rest removed). Shared axes label their
    ticks on the outer panels only: x at the last panel of each column (with xlabel), y in the first column."""
    grid = fig.subplots(rows, cols, squeeze=False, sharex=sharex, sharey=sharey)
    for ax in grid.flat[count:]:
        ax.remove()
    used = list(grid.flat[:count])
    for k, ax in enumerate(used):
        bottom = k + cols >= count
        ax.tick_params(labelbottom=bottom or not sharex, labelleft=k % cols == 0 or not sharey)
        if xlabel and (bottom or not sharex):
            ax.set_xlabel(xlabel)
    return used


# ---------------------------------------------------------------------------------------------------- metrics
@styled
def metrics_figure(group: pd.DataFrame, title: str, styles: Mapping[str, PresetStyle]) -> Figure:
    """A panel per METRICS column with a horizontal box per preset (presets top to bottom in name order) and every
    run as a dot, over the runs its registry entry's ``summary`` names. Solve time is over valid runs only (a failed
    run has no time: stats.VALID_TIME_RULE), log scale; the path metrics over solved runs (a path failing the strict FCL re-check is a red x). Each box's run count is
    right of its panel."""
    presets = _presets(group)
    solved, valid = solved_mask(group), valid_mask(group)
    names = group["preset"].astype(str).to_numpy()
    rows, cols, size = panel_grid(len(METRICS), (1.8, 0.17 * len(presets) + 0.6), (1.5, 0.9),
                                  max_width_in=1.1 * PAGE_WIDTH_IN)
    fig = new_figure(*size)
    axes = _panels(fig, len(METRICS), rows, cols, sharey=True)
    runs_of = {"valid": valid, "solved": solved, "all": np.ones(len(group), dtype=bool)}  # a Metric's summary
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    positions = np.arange(len(presets))
    for ax, (column, label, over) in zip(axes, METRICS):
        values = pd.to_numeric(group[column], errors="coerce").to_numpy(dtype=float)
        drawn = runs_of[over] & np.isfinite(values)
        counts = []
        for i, preset in enumerate(presets):
            mask = drawn & (names == preset)
            v, bad = values[mask], ~valid[mask]
            counts.append(len(v))
            if not len(v):
                ax.text(0.5, i, "none", transform=ax.get_yaxis_transform(), ha="center", va="center", color="0.4",
                        fontsize=6)
                continue
            box = ax.boxplot([v], positions=[i], widths=0.6, orientation="horizontal", patch_artist=True,
                             showfliers=False, medianprops={"color": "k", "lw": 1.0}, boxprops={"lw": 0.6},
                             whiskerprops={"lw": 0.6}, capprops={"lw": 0.6})
            box["boxes"][0].set_facecolor(styles[preset].color)
            box["boxes"][0].set_alpha(0.5)
            y = i + rng.uniform(-0.18, 0.18, len(v))
            ax.plot(v[~bad], y[~bad], ".", color="k", ms=2, alpha=0.5)
            ax.plot(v[bad], y[bad], "x", color="tab:red", ms=4)
        finite = values[drawn]
        if column == "time_s" and len(finite) and np.all(finite > 0):
            log_axis(ax, "x")
        if column == "clearance_min" and len(finite) and finite.min() <= 0.0:
            ax.axvline(0.0, color="tab:red", lw=0.8, ls=":")
        ax.set_xlabel(label)
        ax.grid(axis="x", alpha=0.3, which="major")
        counts_axis = ax.secondary_yaxis("right")
        counts_axis.set_yticks(positions, [str(c) for c in counts])
        counts_axis.tick_params(length=0, labelsize=6, labelcolor="0.35")
    axes[0].set_yticks(positions, presets)
    axes[0].set_ylim(len(presets) - 0.5, -0.5)
    handles = [Line2D([], [], ls="", marker=".", color="k", label="a run"),
               Line2D([], [], ls="", marker="x", color="tab:red", label="path failing the strict FCL re-check"),
               Line2D([], [], ls="", label="box: quartiles and median; numbers: runs drawn")]
    fig.legend(handles=handles, loc="outside lower center", ncol=3)
    suptitle(fig, title)
    return fig


def plot_metrics(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS,
                 by: str = "problem") -> list[Path]:
    """One figure per family (``by="family"``) or problem (else), `metrics-<family or problem>`:
    :func:`metrics_figure` over all its queries."""
    key = _group_key(by)
    styles = preset_styles(runs["preset"].dropna())
    written: list[Path] = []
    for name, group in runs.groupby(key, sort=True):
        queries = group[["problem", "query"]].drop_duplicates()
        where = f"family {name}: {group['problem'].nunique()} problems, " if key == "family" else f"{name}: "
        title = (f"{where}{len(queries)} quer{'y' if len(queries) == 1 else 'ies'} pooled, {len(group)} runs")
        written += save_figure(metrics_figure(group, title, styles), Path(out_dir) / f"metrics-{_safe(name)}",
                               formats)
    return written


# ------------------------------------------------------------------------------------------------------ rates
@styled
def rates_figure(runs: pd.DataFrame, by: str = "problem") -> Figure | None:
    """Success rate (hollow) and valid rate (solved and passing the strict FCL re-check; filled) per preset with
    Wilson 95 % intervals, a panel per family (``by="family"``) or problem; valid runs / runs right of each panel.
    Rates are over runs on queries not labelled unsolvable (as report.report_table). None without such runs."""
    key = _group_key(by)
    eligible = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    groups = sorted(eligible[key].dropna().astype(str).unique())
    presets = _presets(eligible)
    if not groups or not presets:
        return None
    styles = preset_styles(runs["preset"].dropna())
    names, keys = eligible["preset"].astype(str).to_numpy(), eligible[key].astype(str).to_numpy()
    solved, valid = solved_mask(eligible), valid_mask(eligible)
    rows, cols, size = panel_grid(len(groups), (2.1, 0.19 * len(presets) + 0.45), (1.5, 1.0))
    fig = new_figure(*size)
    axes = _panels(fig, len(groups), rows, cols, sharex=True, sharey=True, xlabel="fraction of runs")
    for ax, group in zip(axes, groups):
        for i, preset in enumerate(presets):
            mask = (keys == group) & (names == preset)
            n = int(mask.sum())
            if not n:
                continue
            style = styles[preset]
            for offset, hits, face in ((-0.17, solved, "white"), (0.17, valid, style.color)):
                k = int(hits[mask].sum())
                ax.plot(wilson_interval(k, n), [i + offset] * 2, color=style.color, lw=1.0, zorder=style.zorder)
                ax.plot([k / n], [i + offset], ls="", marker=style.marker, ms=style.size * 0.8, color=style.color,
                        mfc=face, zorder=style.zorder)
            ax.annotate(f"{int(valid[mask].sum())}/{n}", (1.0, i), xycoords=ax.get_yaxis_transform(), xytext=(3, 0),
                        textcoords="offset points", ha="left", va="center", fontsize=6, color="0.35")
        ax.set_title(group)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(len(presets)), presets)
    axes[0].set_ylim(len(presets) - 0.5, -0.5)
    axes[0].set_xlim(-0.03, 1.03)
    axes[0].set_xticks([0.0, 0.5, 1.0])
    handles = [Line2D([], [], ls="", marker="o", color="0.3", mfc="white", label="success rate (solved)"),
               Line2D([], [], ls="", marker="o", color="0.3", label="valid rate (and strict FCL re-check passed)"),
               Line2D([], [], color="0.3", label="Wilson 95 % interval"),
               Line2D([], [], ls="", label="k/n: valid runs / runs")]
    fig.legend(handles=handles, loc="outside lower center", ncol=2)
    suptitle(fig, f"Success and valid rates per {key} (runs on queries not labelled unsolvable)")
    return fig


def plot_rates(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS, by: str = "problem") -> list[Path]:
    """`rates` (:func:`rates_figure`) into out_dir; [] without runs on solvable-or-unlabelled queries."""
    fig = rates_figure(runs, by) if not runs.empty else None
    return [] if fig is None else save_figure(fig, Path(out_dir) / "rates", formats)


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


def relative_costs(frame: pd.DataFrame) -> pd.DataFrame:
    """A copy of frame (with its parsed ``_progress``) whose path lengths and progress costs are divided by the best
    cost found on the run's query (the shortest valid path or lowest progress cost of any run), so that queries pool:
    1 is the best found."""
    lengths = pd.to_numeric(frame["path_length"], errors="coerce").where(valid_mask(frame))
    lowest = frame["_progress"].map(lambda p: float(p[:, 1].min()) if len(p) else math.inf)
    best = pd.concat([lengths, lowest], axis=1).min(axis=1)
    ref = best.groupby([frame["problem"], frame["query"]]).transform("min").to_numpy(dtype=float)
    ref = np.where(np.isfinite(ref) & (ref > 0), ref, np.nan)
    return frame.assign(path_length=pd.to_numeric(frame["path_length"], errors="coerce") / ref,
                        _progress=[p / np.array([1.0, r]) for p, r in zip(frame["_progress"], ref)])


@styled
def cost_vs_time_figure(group: pd.DataFrame, anytime: Sequence[str], styles: Mapping[str, PresetStyle],
                        grid_points: int = 400, title: str | None = None,
                        cost_label: str = "path cost: C-space length (rad)") -> Figure:
    """The cost-vs-time figure of a group of runs (one query, or queries pooled by :func:`relative_costs`):
    anytime curves, first solutions as points, log time axis, the legend right of the panels.

    Each anytime run's best cost is a step function of time on a log-spaced grid from the earliest solution (or
    budget / 1e4) to the longest budget / run; a run without a solution yet counts as +inf, so the median line starts
    once half the runs have one. Band: 25%-75% order statistics over runs. Presets without progress (first-solution
    planners) are drawn as one point per valid run at (time_s, path_length) with their median as a large marker,
    over the curves. Lower panel: fraction of runs with a solution, for every preset.
    """
    progress = group["_progress"]
    ends = [group["budget_s"].max(), group["time_s"].max()] + [p[-1, 0] for p in progress if len(p)]
    t_end = max([e for e in ends if np.isfinite(e) and e > 0] or [1.0])
    others = sorted(set(group["preset"].dropna().astype(str)) - set(anytime))
    points = first_solutions(group, others)
    starts = [p[0, 0] for p in progress if len(p) and p[0, 0] > 0] + [t.min() for t, _ in points.values()]
    t_start = min([t_end / 1e4, *starts]) / 1.5
    grid = np.geomspace(t_start, t_end, grid_points)
    fig = new_figure(7.0, 4.3)
    ax, ax_n = fig.subplots(2, 1, sharex=True, height_ratios=[3, 1])
    show = lambda a: np.where(np.isfinite(a), a, np.nan)  # noqa: E731
    handles: list[Line2D] = []
    for preset in anytime:
        g = group[group["preset"] == preset]
        if g.empty:
            continue
        curves = np.stack([_best_cost_on_grid(p, grid) for p in g["_progress"]])
        style = styles[preset]
        median = np.median(curves, axis=0)
        low = np.quantile(curves, 0.25, axis=0, method="lower")
        high = np.quantile(curves, 0.75, axis=0, method="higher")
        if len(anytime) <= 3 and len(curves) <= 50:  # single runs only where they stay readable
            for c in curves:
                ax.plot(grid, show(c), color=style.color, lw=0.5, alpha=0.25, drawstyle="steps-post")
        ax.fill_between(grid, show(low), show(high), color=style.color, alpha=0.15, step="post", lw=0)
        handles += ax.plot(grid, show(median), color=style.color, lw=1.6, drawstyle="steps-post",
                           zorder=style.zorder, label=f"{preset} ({len(curves)} runs)")
        ax_n.plot(grid, np.isfinite(curves).mean(axis=0), color=style.color, lw=1.2, drawstyle="steps-post")
    for preset in others:
        n = int((group["preset"] == preset).sum())
        style = styles[preset]
        times, costs = points.get(preset, (np.zeros(0), np.zeros(0)))
        if len(times):
            ax.plot(times, costs, ls="", marker=style.marker, color=style.color, ms=style.size * 0.5, alpha=0.45,
                    zorder=style.zorder + 2)
            handles += ax.plot([np.median(times)], [np.median(costs)], ls="", marker=style.marker, color=style.color,
                               ms=style.size * 1.5, mec="k", mew=0.6, zorder=style.zorder + 3,
                               label=f"{preset} ({len(times)} of {n} runs valid)")
        ax_n.plot(grid, np.searchsorted(np.sort(times), grid, side="right") / max(n, 1), color=style.color, lw=1.2,
                  ls="--", drawstyle="steps-post")
    if title is None:
        title = f"{group['problem'].iloc[0]} / {group['query'].iloc[0]}: best cost against time"
    ax.set_ylabel(cost_label)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax_n.set_ylim(-0.05, 1.05)
    ax_n.set_ylabel("runs solved\n(fraction)")
    ax_n.set_xlabel("time since solve started (s, log scale)")
    ax_n.set_xlim(t_start, t_end)
    log_axis(ax_n, "x")
    ax_n.grid(alpha=0.3)
    fig.legend(handles=handles, loc="outside right upper", alignment="left",
               title="lines: anytime, median over runs,\nband 25-75 %; markers: first\nsolution, median (small: runs)")
    return fig


def plot_cost_vs_time(runs: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS, grid_points: int = 400,
                      by: str = "query") -> list[Path]:
    """`cost-vs-time-<problem>-<query>` (``by="query"``) for every query on which some preset records progress
    (anytime planners), or `cost-vs-time-<family or problem>` with its queries pooled (costs relative to each query's
    best, :func:`relative_costs`); the first-solution presets of those runs are drawn beside them. None -> []."""
    if runs.empty:
        return []
    progress = runs["progress"].map(_progress)
    has = progress.map(len) > 0
    anytime = sorted(runs.loc[has.to_numpy(), "preset"].dropna().astype(str).unique())
    if not anytime:
        log.info("no progress samples: no cost-vs-time figures")
        return []
    styles = preset_styles(runs["preset"].dropna())
    frame = runs.assign(_progress=progress)
    keys = ["problem", "query"] if by == "query" else [_group_key(by)]
    if by != "query":
        frame = relative_costs(frame)
    written: list[Path] = []
    for name, group in frame.groupby(keys, sort=True):
        if not (group["_progress"].map(len) > 0).any():
            continue
        if by == "query":
            fig = cost_vs_time_figure(group, anytime, styles, grid_points)
        else:
            queries = len(group[["problem", "query"]].drop_duplicates())
            fig = cost_vs_time_figure(group, anytime, styles, grid_points, cost_label="cost / best found on its query",
                                      title=f"{keys[0]} {name[0]}: best cost against time, {queries} queries pooled")
        written += save_figure(fig, Path(out_dir) / "-".join(["cost-vs-time", *map(_safe, name)]), formats)
    return written


# ----------------------------------------------------------------------------------------------------- paths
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
    """:func:`cspace_figure` written to the file stem `out` (a .png / .pdf suffix is dropped); returns the files
    written, [] unless dof == 3."""
    if problem.dof != 3:
        log.info("problem %s has %d joints: no 3-D C-space figure", problem.name, problem.dof)
        return []
    out = Path(out)
    if out.suffix.lower() in (".png", ".pdf"):
        out = out.with_suffix("")
    return save_figure(cspace_figure(problem, paths_by_preset, models, query, grid, n, colors), out, formats)


@styled
def cspace_figure(problem: Problem, paths_by_preset: Mapping[str, np.ndarray], models: object = "exact",
                  query: Query | None = None, grid: CSpaceGrid | None = None, n: int = 40,
                  colors: Mapping[str, str] | None = None) -> Figure:
    """The 3-D C-space (rad) of a 3-joint problem in two panels with the same view and every preset's path as a
    line: left, the C-obstacle as the surface points of an n^3 grid (exact planar geometry, which agrees with FCL;
    one colour per obstacle); right, the S-space model surfaces as wireframes (`models` "exact" | "paper" | an
    ObstacleModels; None, or a scene the model does not apply to: the grid again from another side, with a note).
    The legend is below the panels."""
    grid = grid if grid is not None else cspace_grid(problem, n)
    boundary = grid.boundary()
    points = grid.points()
    if models is None or isinstance(models, str):
        surfaces, note = _cached_surfaces(problem, models)
    else:
        surfaces, note = _model_surfaces(problem, models)
    colors = dict(colors) if colors is not None else preset_colors(paths_by_preset)
    lower, upper = problem.bounds.lower, problem.bounds.upper
    fig = new_figure(7.2, 4.2 + 0.13 * math.ceil((len(paths_by_preset) + len(problem.obstacles) + 3) / 3))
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
            ax.set_title(f"C-obstacle surface on a {grid.label.shape[0]}^3 grid (collision = FCL's)")
        else:
            for pts in surfaces:
                ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="tab:purple", lw=0.4, alpha=0.45,
                                  rstride=1, cstride=2 if pts.shape[0] > 5 else 4)
            handles.append(Line2D([], [], color="tab:purple", lw=0.8, label=note))
            ax.set_title(note)
        for preset in sorted(paths_by_preset):
            path = np.asarray(paths_by_preset[preset], dtype=float)
            if path.ndim != 2 or path.shape[1] != 3 or not len(path):
                continue
            ax.plot(path[:, 0], path[:, 1], path[:, 2], color=colors.get(preset, "k"), lw=1.6)
            if k == 0:
                handles.append(Line2D([], [], color=colors.get(preset, "k"), lw=1.6, label=f"path: {preset}"))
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
        ax.set_box_aspect((1, 1, 1), zoom=0.85)
    if not surfaces and note:
        handles.append(Line2D([], [], ls="", label=note))
    title = f"{problem.name}" + (f" / {query.name}" if query is not None else "") + \
        ": C-space of absolute link angles and the planners' paths"
    suptitle(fig, title)
    fig.legend(handles=handles, loc="outside lower center", ncol=min(3, max(1, len(handles))))
    return fig


# ------------------------------------------------------------------------------------------------------- all
def select_queries(runs: pd.DataFrame, by: str = "family", queries: Sequence[str] | None = None) -> pd.DataFrame:
    """The runs of the queries that get per-query figures: `queries` (each QUERY, in every problem that has it, or
    PROBLEM/QUERY), else every query with ``by="query"`` and none otherwise. KeyError for a name no run has."""
    _group_key(by)
    if queries is None:
        return runs if by == "query" else runs.iloc[0:0]
    query = runs["query"].astype(str)
    full = runs["problem"].astype(str) + "/" + query
    chosen = np.zeros(len(runs), dtype=bool)
    for name in queries:
        hit = (full if "/" in name else query).eq(str(name)).to_numpy(dtype=bool)
        if not hit.any():
            known = ", ".join(sorted(full.unique())[:4])
            raise KeyError(f"--queries: no query {name!r} in the runs (QUERY or PROBLEM/QUERY, e.g. {known})")
        chosen |= hit
    return runs[chosen]


def plot_all(result_dir: Path, formats: Sequence[str] = FORMATS, models: object = "exact", by: str = "family",
             kinds: Iterable[str] | None = None, queries: Sequence[str] | None = None) -> list[Path]:
    """Read DIR/runs.parquet (+ DIR/paths.parquet and the problem files) and write figures into DIR/figures.

    kinds: of KINDS (None: all). Summary figures (rates, metrics, pooled cost-vs-time) per family (``by="family"``)
    or problem (``"problem"``, ``"query"``); per-query figures (cost-vs-time, arm-frames, cspace) for the queries of
    :func:`select_queries` (``by="query"``: every query, as `fluidbench plot` did before it had options). Returns the
    files written, in a deterministic order.
    """
    kinds = tuple(KINDS if kinds is None else kinds)
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown:
        raise ValueError(f"unknown figure kind {unknown[0]!r} (known: {', '.join(KINDS)})")
    result_dir = Path(result_dir)
    runs = pd.read_parquet(result_dir / "runs.parquet")
    per_query = select_queries(runs, by, queries)
    summary = "problem" if by == "query" else by
    out_dir = result_dir / "figures"
    written: list[Path] = []
    if "metrics" in kinds:
        written += plot_metrics(runs, out_dir, formats, by=summary)
    if "rates" in kinds:
        written += plot_rates(runs, out_dir, formats, by=summary)
    if "cost-vs-time" in kinds:
        written += [] if by == "query" else plot_cost_vs_time(runs, out_dir, formats, by=by)
        written += plot_cost_vs_time(per_query, out_dir, formats, by="query")
    if per_query.empty or not {"arm-frames", "cspace"} & set(kinds):
        return written
    paths_file = result_dir / "paths.parquet"
    paths = pd.read_parquet(paths_file) if paths_file.is_file() else pd.DataFrame(columns=["suite", "problem",
                                                                                           "query", "preset",
                                                                                           "run", "path"])
    problems = _load_run_problems(per_query, result_dir)
    if "arm-frames" in kinds:
        written += plot_paths(per_query, paths, out_dir, problems=problems, formats=formats)
    if "cspace" not in kinds:
        return written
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
