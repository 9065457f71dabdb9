"""The summary figures of a group of runs: ``rates`` (success and valid rates, Wilson intervals) and
``metrics-<group>`` (a box per preset for every metric of the registry with a plot label)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from fluidbench.analysis.plots.layout import FORMATS, _group_key, _panels, _presets, _safe, save_figure
from fluidbench.analysis.stats import solved_mask, valid_mask, wilson_interval
from fluidbench.analysis.style import (
    PAGE_WIDTH_IN,
    PresetStyle,
    log_axis,
    new_figure,
    panel_grid,
    preset_styles,
    styled,
    suptitle,
)
from fluidbench.bench.metrics import METRIC_REGISTRY

__all__ = ["METRICS", "metrics_figure", "plot_metrics", "plot_rates", "rates_figure"]

METRICS: tuple[tuple[str, str, str], ...] = tuple(
    (m.name, m.plot_label, m.summary) for m in METRIC_REGISTRY if m.plot_label is not None)
"""The metrics figure's panels, from the metric registry (a ``Metric`` with a ``plot_label``): (column, axis label
with unit, the runs it is drawn over: "valid" (times: stats.VALID_TIME_RULE) or "solved")."""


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
