"""Best cost against time (``cost-vs-time-<problem>-<query>``, or a group's queries pooled): anytime planners'
curves on a common time grid, first-solution planners as points, as OMPL's Benchmark / Planner Arena draw them."""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from fluidbench.analysis.plots.layout import FORMATS, _group_key, _progress, _safe, save_figure
from fluidbench.analysis.stats import valid_mask
from fluidbench.analysis.style import PresetStyle, log_axis, new_figure, preset_styles, styled

__all__ = ["cost_vs_time_figure", "first_solutions", "plot_cost_vs_time", "relative_costs"]

log = logging.getLogger(__name__)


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
