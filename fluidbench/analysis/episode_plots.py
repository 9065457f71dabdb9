"""Figures of a dynamic folder (``fluidbench plot DIR`` on a folder written by ``fluidbench dynamic``).

Every function writes PNG and PDF through :func:`fluidbench.analysis.plots.save_figure` (PDF without a creation
date: the same folder gives the same files) and returns the files it wrote. One panel per latency mode; one line
(or box) per configuration (preset, policy): its colour is the preset's (:func:`~fluidbench.analysis.style.preset_colors`
over the folder's sorted presets), its line style and marker the policy's (POLICY_STYLES), so both stay the same
from figure to figure and from folder to folder with the same presets. The figure style (fonts, legends below the
panels, log axes) is :mod:`fluidbench.analysis.style`'s.

- :func:`plot_success_vs_speed` -> ``dynamic-success-vs-speed``: the headline, success rate (reached / episodes,
  Wilson 95 % intervals) against the obstacle speed scale.
- :func:`plot_compute_vs_period` -> ``dynamic-compute-vs-period``: per configuration every episode's compute p99
  (dots) and slowest call (crosses), s on a log axis, against the control period dt (dashed line); the share of
  episodes with p99 <= dt under each.
- :func:`plot_time_to_goal` -> ``dynamic-time-to-goal-vs-speed``: median simulated time to goal over reached episodes
  (bootstrap 95 % intervals) against the speed scale, every reached episode as a faint dot.
- :func:`plot_episodes` writes all three for a folder into DIR/figures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from fluidbench.analysis.episode_report import (
    configuration_label,
    finished_episodes_dir,
    load_episodes,
    real_time_mask,
    summarise,
)
from fluidbench.analysis.plots import FORMATS, save_figure
from fluidbench.analysis.style import log_axis, new_figure, panel_grid, preset_colors, styled, suptitle

__all__ = ["POLICY_STYLES", "compute_figure", "plot_compute_vs_period", "plot_episodes", "plot_success_vs_speed",
           "plot_time_to_goal", "success_figure", "time_to_goal_figure"]

POLICY_STYLES: dict[str, tuple[str, str]] = {
    # policy: (line style, marker)
    "reactive": ("-", "o"),
    "on-invalid": ("--", "s"),
    "every-tick": (":", "^"),
}
_OTHER_STYLE = ("-.", "D")
DODGE = 0.07
"""Horizontal offset between configurations at one speed scale, as a fraction of a factor of 2 (log axis)."""


def _configurations(episodes: pd.DataFrame) -> list[tuple[str, str]]:
    """The (preset, policy) pairs of the table, sorted."""
    pairs = episodes[["preset", "policy"]].astype(str).drop_duplicates()
    return sorted(map(tuple, pairs.to_numpy()))


def _style(policy: str) -> tuple[str, str]:
    """(line style, marker) of a policy (POLICY_STYLES; another policy: dash-dot, diamond)."""
    return POLICY_STYLES.get(str(policy), _OTHER_STYLE)


def _latencies(episodes: pd.DataFrame) -> list[str]:
    """The latency modes of the table, sorted (one panel each)."""
    return sorted(episodes["latency"].astype(str).unique())


def _speed_axis(ax: Axes, scales: Sequence[float]) -> None:
    """A log2 axis of the speed scales with a tick at each one, labelled x0.5, x1, ..."""
    scales = sorted({float(s) for s in scales})
    ax.set_xscale("log", base=2)
    ax.set_xticks(scales, [f"x{s:g}" for s in scales])
    ax.minorticks_off()
    lo, hi = min(scales), max(scales)
    ax.set_xlim(lo / 2 ** 0.4, hi * 2 ** 0.4)
    ax.set_xlabel("obstacle speed scale")


def _legend(fig: Figure, handles: Sequence[object], labels: Sequence[str]) -> None:
    """The figure's legend, below the panels in up to three columns (clear of the panels and the title)."""
    fig.legend(handles, labels, loc="outside lower center", ncol=min(3, max(1, len(labels))))


def _dodge(i: int, count: int) -> float:
    """The factor that shifts configuration i of count at one speed scale (centred, log axis)."""
    return 2.0 ** (DODGE * (i - (count - 1) / 2.0))


def _panels(latencies: Sequence[str], entries: int, height: float = 3.0,
            width: float = 3.4) -> tuple[Figure, list[Axes]]:
    """A figure with one axes per latency mode (panels of `width` x `height` inches, wrapped to at most 3:1, room for
    a legend of `entries` below them: :func:`_legend`) and its axes."""
    rows, cols, size = panel_grid(len(latencies), (width, height), (0.4, 0.6 + 0.15 * math.ceil(entries / 3)))
    fig = new_figure(*size)
    grid = fig.subplots(rows, cols, squeeze=False)
    for ax in grid.flat[len(latencies):]:
        ax.remove()
    return fig, list(grid.flat[:len(latencies)])


@styled
def success_figure(episodes: pd.DataFrame) -> Figure | None:
    """Success rate with Wilson 95 % intervals against the speed scale, one line per (preset, policy), one panel per
    latency mode; the counts k/n beside the points when one scale is plotted. None without episodes."""
    if episodes.empty:
        return None
    colors = preset_colors(episodes["preset"].astype(str))
    configs = _configurations(episodes)
    latencies = _latencies(episodes)
    fig, axes = _panels(latencies, len(configs))
    for ax, latency in zip(axes, latencies):
        table = summarise(episodes[episodes["latency"].astype(str) == latency], ("preset", "policy", "speed_scale"))
        for i, (preset, policy) in enumerate(configs):
            rows = table[(table["preset"] == preset) & (table["policy"] == policy)].sort_values("speed_scale")
            if rows.empty:
                continue
            x = rows["speed_scale"].to_numpy(float) * _dodge(i, len(configs))
            y = rows["success_rate"].to_numpy(float)
            err = [np.maximum(0.0, y - rows["success_lo"].to_numpy(float)),
                   np.maximum(0.0, rows["success_hi"].to_numpy(float) - y)]
            ls, marker = _style(policy)
            ax.errorbar(x, y, yerr=err, color=colors[preset], ls=ls, marker=marker, ms=5, lw=1.4, capsize=2.5,
                        label=configuration_label(preset, policy))
            if len(rows) == 1 or table["speed_scale"].nunique() == 1:
                for xi, yi, k, n in zip(x, y, rows["reached"], rows["episodes"]):
                    ax.annotate(f"{k}/{n}", (xi, yi), textcoords="offset points", xytext=(6, -3), fontsize=6,
                                color=colors[preset])
        _speed_axis(ax, episodes["speed_scale"].astype(float))
        ax.set_ylim(-0.03, 1.05)
        ax.set_ylabel("success rate (reached / episodes)")
        ax.set_title(f"latency {latency}")
        ax.grid(alpha=0.3)
    _legend(fig, *axes[-1].get_legend_handles_labels())
    n = len(episodes)
    suptitle(fig, f"Closed-loop success against obstacle speed ({n} episodes; bars: Wilson 95 %)")
    return fig


def _save(fig: Figure | None, out_dir: Path, stem: str, formats: Sequence[str]) -> list[Path]:
    """out_dir/stem.<format> for a figure; [] for none (no data)."""
    return [] if fig is None else save_figure(fig, Path(out_dir) / stem, formats)


def plot_success_vs_speed(episodes: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """``dynamic-success-vs-speed`` (:func:`success_figure`) into out_dir; the files written ([] without episodes)."""
    return _save(success_figure(episodes), out_dir, "dynamic-success-vs-speed", formats)


@styled
def compute_figure(episodes: pd.DataFrame) -> Figure | None:
    """Per (preset, policy) every episode's compute p99 (dots, s) and slowest call
    (crosses), log y, with the control period dt as a dashed line (one per distinct dt), a box over the p99 values and
    the count of episodes with p99 <= dt under each box; speed scales pooled, one panel per latency mode. None when no
    episode has a compute time."""
    frame = episodes[np.isfinite(pd.to_numeric(episodes["compute_p99_s"], errors="coerce").to_numpy(float))]
    if frame.empty:
        return None
    colors = preset_colors(episodes["preset"].astype(str))
    configs = _configurations(episodes)
    latencies = _latencies(episodes)
    fig, axes = _panels(latencies, 3, height=3.4, width=max(3.4, 0.5 * len(configs)))
    rng = np.random.default_rng(0)  # jitter only; fixed so the figure is reproducible
    for ax, latency in zip(axes, latencies):
        mine = episodes[episodes["latency"].astype(str) == latency]
        for i, (preset, policy) in enumerate(configs):
            g = mine[(mine["preset"].astype(str) == preset) & (mine["policy"].astype(str) == policy)]
            p99 = pd.to_numeric(g["compute_p99_s"], errors="coerce").to_numpy(float)
            top = pd.to_numeric(g["compute_max_s"], errors="coerce").to_numpy(float)
            keep = np.isfinite(p99)
            x = i + rng.uniform(-0.15, 0.15, len(g))
            if keep.any():
                box = ax.boxplot([p99[keep]], positions=[i], widths=0.5, patch_artist=True, showfliers=False,
                                 medianprops={"color": "k"})
                box["boxes"][0].set_facecolor(colors[preset])
                box["boxes"][0].set_alpha(0.35)
            _, marker = _style(policy)
            ax.plot(x[keep], p99[keep], marker, ls="", color=colors[preset], ms=4, alpha=0.8)
            fine = np.isfinite(top)
            ax.plot(x[fine], top[fine], "x", ls="", color=colors[preset], ms=5, alpha=0.8)
            rt = int(real_time_mask(g).sum())
            ax.annotate(f"p99 <= dt\n{rt}/{len(g)}", (i, 0.0), xycoords=ax.get_xaxis_transform(), xytext=(0, -26),
                        textcoords="offset points", ha="center", va="top", fontsize=6)
        periods = sorted(set(pd.to_numeric(mine["period_s"], errors="coerce").dropna().astype(float)))
        for dt in periods:
            ax.axhline(dt, color="tab:red", ls="--", lw=1.0)
            ax.annotate(f"dt = {dt * 1e3:g} ms", (1.0, dt), xycoords=("axes fraction", "data"), xytext=(-3, 3),
                        textcoords="offset points", ha="right", va="bottom", fontsize=6, color="tab:red")
        ax.set_xticks(range(len(configs)), [f"{p}\n{q}" for p, q in configs], fontsize=6)
        ax.set_xlim(-0.6, len(configs) - 0.4)
        log_axis(ax, "y")
        ax.set_ylabel("policy call wall time per tick (s)")
        ax.set_title(f"latency {latency}")
        ax.grid(axis="y", alpha=0.3)
    handles = [Line2D([], [], ls="", marker="o", color="0.3", label="episode p99"),
               Line2D([], [], ls="", marker="x", color="0.3", label="episode max"),
               Line2D([], [], ls="--", color="tab:red", label="control period dt")]
    _legend(fig, handles, [h.get_label() for h in handles])
    suptitle(fig, "Compute per tick against the control period (speed scales pooled)")
    return fig


def plot_compute_vs_period(episodes: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """``dynamic-compute-vs-period`` (:func:`compute_figure`) into out_dir; the files written."""
    return _save(compute_figure(episodes), out_dir, "dynamic-compute-vs-period", formats)


@styled
def time_to_goal_figure(episodes: pd.DataFrame) -> Figure | None:
    """Median simulated time to goal (s) over reached episodes with bootstrap
    95 % intervals against the speed scale, one line per (preset, policy), each reached episode a faint dot; a
    configuration that reached nothing has no line (its name in the legend says 0 reached). None when no episode
    reached the goal."""
    reached = episodes[episodes["outcome"].astype(str) == "reached"]
    if reached.empty:
        return None
    colors = preset_colors(episodes["preset"].astype(str))
    configs = _configurations(episodes)
    latencies = _latencies(episodes)
    fig, axes = _panels(latencies, len(configs))
    for ax, latency in zip(axes, latencies):
        mine = episodes[episodes["latency"].astype(str) == latency]
        table = summarise(mine, ("preset", "policy", "speed_scale"))
        handles, labels = [], []  # in configuration order (a legend would put plain lines before error bars)
        for i, (preset, policy) in enumerate(configs):
            rows = table[(table["preset"] == preset) & (table["policy"] == policy)].sort_values("speed_scale")
            rows = rows[rows["reached"] > 0]
            ls, marker = _style(policy)
            label = configuration_label(preset, policy)
            if rows.empty:
                handles.append(ax.plot([], [], color=colors[preset], ls=ls, marker=marker)[0])
                labels.append(f"{label} (0 reached)")
                continue
            factor = _dodge(i, len(configs))
            x = rows["speed_scale"].to_numpy(float) * factor
            y = rows["time_to_goal_s_median"].to_numpy(float)
            err = [np.maximum(0.0, y - rows["time_to_goal_s_lo"].to_numpy(float)),
                   np.maximum(0.0, rows["time_to_goal_s_hi"].to_numpy(float) - y)]
            handles.append(ax.errorbar(x, y, yerr=err, color=colors[preset], ls=ls, marker=marker, ms=5, lw=1.4,
                                       capsize=2.5, label=label))
            labels.append(label)
            dots = mine[(mine["preset"].astype(str) == preset) & (mine["policy"].astype(str) == policy)
                        & (mine["outcome"].astype(str) == "reached")]
            ax.plot(dots["speed_scale"].to_numpy(float) * factor, dots["time_to_goal_s"].to_numpy(float), marker,
                    ls="", color=colors[preset], ms=3, alpha=0.25)
        _speed_axis(ax, episodes["speed_scale"].astype(float))
        ax.set_ylabel("time to goal (s, simulated; reached episodes)")
        ax.set_title(f"latency {latency}")
        ax.grid(alpha=0.3)
    _legend(fig, handles, labels)
    suptitle(fig, "Time to goal against obstacle speed (median, bootstrap 95 %; dots: episodes)")
    return fig


def plot_time_to_goal(episodes: pd.DataFrame, out_dir: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """``dynamic-time-to-goal-vs-speed`` (:func:`time_to_goal_figure`) into out_dir; the files written."""
    return _save(time_to_goal_figure(episodes), out_dir, "dynamic-time-to-goal-vs-speed", formats)


def plot_episodes(result_dir: str | Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Read DIR/episodes.parquet and write the three dynamic figures into DIR/figures; the files written, in a fixed
    order (success, compute, time to goal; a figure with nothing to show is left out)."""
    result_dir = finished_episodes_dir(result_dir)
    episodes = load_episodes(result_dir)
    out_dir = result_dir / "figures"
    written = plot_success_vs_speed(episodes, out_dir, formats)
    written += plot_compute_vs_period(episodes, out_dir, formats)
    written += plot_time_to_goal(episodes, out_dir, formats)
    return written
