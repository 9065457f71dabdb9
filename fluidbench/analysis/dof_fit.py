"""Reading a DoF run (:mod:`fluidbench.studies.dof`): per (preset, n links) the valid share with its Wilson interval
and the median time of valid runs with its bootstrap interval, the fitted growth of that time with n (the slope of
log median time against n: an exponential's rate per link, :func:`fluidbench.analysis.scaling_fit.fit_log_slope`),
the markdown table and the figure. The claims report judges "extends to higher DoF" from these.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from fluidbench.analysis.scaling_fit import _count_ticks, fit_log_slope
from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import bootstrap_median_ci, interval_text, valid_mask, wilson_interval

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_FAMILY_RE = re.compile(r"^(?P<family>[a-z]+)(?:-dof(?P<dof>\d+))?$")
DEFAULT_DOF = 3
"""The generators' family name carries -dofN except for the 3-link arm (fluidbench.studies.families)."""
COLUMNS = ("preset", "planner", "dof", "runs", "valid", "valid_share", "valid_lo", "valid_hi", "time_s_median",
           "time_s_lo", "time_s_hi", "growth_rate", "growth_lo", "growth_hi", "growth_dofs")
"""The columns of :func:`dof_table` (docs/cli.md, fluidbench dof)."""


def dof_of_family(family: str) -> int | None:
    """The number of links of a generated family's arm: FAMILY-dofN -> N, FAMILY -> 3; None for another name."""
    match = _FAMILY_RE.match(str(family))
    if match is None:
        return None
    return int(match["dof"]) if match["dof"] else DEFAULT_DOF


def dof_runs(source: str | Path | pd.DataFrame) -> pd.DataFrame:
    """The runs of a DoF suite (a folder with runs.parquet, or its run table) with a ``dof`` column (from the
    ``family`` column, :func:`dof_of_family`); runs of other families are dropped, and queries labelled unsolvable."""
    runs = pd.read_parquet(Path(source) / "runs.parquet") if not isinstance(source, pd.DataFrame) else source.copy()
    dofs = [dof_of_family(f) for f in runs["family"].astype(str)]
    runs = runs.assign(dof=pd.array(dofs, dtype="Int64"))
    runs = runs[runs["dof"].notna().to_numpy()]
    if "solvable" in runs:
        runs = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    return runs.assign(dof=runs["dof"].astype(int)).reset_index(drop=True)


def _valid_times(group: pd.DataFrame) -> np.ndarray:
    """time_s of the valid runs (fluidbench.analysis.stats.VALID_TIME_RULE), finite only."""
    v = group.loc[valid_mask(group), "time_s"].to_numpy(dtype=float)
    return v[np.isfinite(v)]


def dof_table(runs: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """One row per (preset, dof) of :func:`dof_runs` output, columns COLUMNS: runs, valid (solved and passing the
    strict re-check), valid_share with its Wilson 95 % interval (valid_lo, valid_hi), the median time_s of the
    valid runs with its seeded bootstrap 95 % interval (NaN without valid runs), and per preset (repeated on each of
    its rows) growth_rate [growth_lo, growth_hi]: the slope of log median time against n (1 / link; exp(rate) is
    the factor per added link) over the n with valid runs (growth_dofs), with its stratified bootstrap interval."""
    rows = []
    for (preset, dof), group in runs.groupby(["preset", "dof"], sort=True):
        valid = int(valid_mask(group).sum())
        lo, hi = wilson_interval(valid, len(group))
        times = _valid_times(group)
        t_lo, t_hi = bootstrap_median_ci(times, n_boot=n_boot, seed=seed)
        rows.append({"preset": str(preset), "planner": str(group["planner"].iloc[0]), "dof": int(dof),
                     "runs": len(group), "valid": valid, "valid_share": valid / len(group), "valid_lo": lo,
                     "valid_hi": hi, "time_s_median": float(np.median(times)) if len(times) else math.nan,
                     "time_s_lo": t_lo, "time_s_hi": t_hi})
    table = pd.DataFrame(rows, columns=list(COLUMNS)).astype({"growth_dofs": object})
    for preset, group in runs.groupby("preset", sort=True):
        dofs = sorted(int(d) for d in group["dof"].unique())
        samples = [_valid_times(group[group["dof"] == d]) for d in dofs]
        rate, lo, hi = fit_log_slope(dofs, samples, n_boot=n_boot, seed=seed, log_x=False)
        mask = table["preset"] == str(preset)
        table.loc[mask, ["growth_rate", "growth_lo", "growth_hi"]] = (rate, lo, hi)
        table.loc[mask, "growth_dofs"] = ",".join(str(d) for d, s in zip(dofs, samples) if len(s))
    return table.sort_values(["preset", "dof"]).reset_index(drop=True)


def render_dof(table: pd.DataFrame) -> str:
    """The DoF table as markdown: valid runs and share [Wilson 95 %], median time of valid runs in ms [bootstrap
    95 %]; then the fitted growth per preset (rate per link and the factor per link)."""
    rows = [[r["preset"], r["dof"], f"{r['valid']}/{r['runs']}",
             f"{r['valid_share']:.2f} [{r['valid_lo']:.2f}, {r['valid_hi']:.2f}]",
             interval_text(r["time_s_median"], r["time_s_lo"], r["time_s_hi"], 1e3)]
            for _, r in table.iterrows()]
    growth = []
    for preset, g in table.groupby("preset", sort=True):
        r = g.iloc[0]
        growth.append([preset, f"{r['growth_rate']:.2f} [{r['growth_lo']:.2f}, {r['growth_hi']:.2f}]",
                       f"{math.exp(r['growth_rate']):.2f}", r["growth_dofs"]] if np.isfinite(r["growth_rate"])
                      else [preset, "-", "-", r["growth_dofs"] or "-"])
    return "\n".join([
        render_table(pd.DataFrame(rows, columns=["preset", "links", "valid", "valid share [95 %]",
                                                 "median time, valid runs (ms) [95 %]"]), "md", "lrrrr"),
        "", "Growth of the median time with the number of links n (numpy.polyfit of log median on n; stratified "
            "bootstrap 95 % interval; factor per link = exp(rate)):", "",
        render_table(pd.DataFrame(growth, columns=["preset", "rate per link [95 %]", "factor per link",
                                                   "links fitted"]), "md", "lrrl")])


# ------------------------------------------------------------------------------------------------ figure
def plot_dof(table: pd.DataFrame, out: str | Path, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Two panels against the number of links n, their legends right of them: median time of valid runs (ms, log
    axis; bootstrap 95 % intervals, the fitted exponential dashed, its rate in the legend) and the valid share
    (Wilson 95 %). ``out`` is the file stem; returns the files written. In the style of
    :mod:`fluidbench.analysis.style` (no pyplot)."""
    from fluidbench.analysis.plots import save_figure
    from fluidbench.analysis.style import styled

    out = Path(out)
    if out.suffix.lower() in (".png", ".pdf"):
        out = out.with_suffix("")
    return save_figure(styled(_dof_figure)(table), out, formats)


def _dof_figure(table: pd.DataFrame) -> Figure:
    """The figure of :func:`plot_dof` (matplotlib is imported only when a figure is drawn)."""
    from fluidbench.analysis.style import log_axis, new_figure, preset_colors, suptitle

    colors = preset_colors(table["preset"]) if not table.empty else {}
    fig = new_figure(7.0, 5.2)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for k, (preset, g) in enumerate(table.groupby("preset", sort=True)):
        color = colors.get(str(preset), "k")
        have = g["time_s_median"].notna().to_numpy()
        if have.any():
            n = g["dof"].to_numpy(dtype=float)[have]
            med, lo, hi = (g[c].to_numpy(dtype=float)[have] * 1e3 for c in ("time_s_median", "time_s_lo", "time_s_hi"))
            rate = float(g["growth_rate"].iloc[0])
            text = str(preset) + (f": rate {rate:.2f} [{g['growth_lo'].iloc[0]:.2f}, {g['growth_hi'].iloc[0]:.2f}] "
                                  "per link" if np.isfinite(rate) else "")
            top.errorbar(n, med, yerr=[med - lo, hi - med], fmt="o-", color=color, capsize=3, lw=1.5, ms=4,
                         label=text)
            if np.isfinite(rate):  # log t = a + rate n, a from the medians' mean residual
                intercept = float(np.mean(np.log(med) - rate * n))
                grid = np.linspace(n.min(), n.max(), 50)
                top.plot(grid, np.exp(intercept + rate * grid), "--", color=color, lw=0.9)
        shift = 0.04 * (k - 1)  # side by side where shares coincide
        share = g["valid_share"].to_numpy(dtype=float)
        bottom.errorbar(g["dof"].to_numpy(dtype=float) + shift, share,
                        yerr=[share - g["valid_lo"].to_numpy(dtype=float), g["valid_hi"].to_numpy(dtype=float) - share],
                        fmt="o-", color=color, capsize=3, ms=4, label=str(preset))
    log_axis(top, "y")
    top.set_ylabel("median time,\nvalid runs (ms)")
    bottom.set_ylim(-0.05, 1.1)
    bottom.set_ylabel("valid share (Wilson 95 %)")
    bottom.set_xlabel("number of links n (total reach fixed)")
    for ax in (top, bottom):
        _count_ticks(ax, table, "dof")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    suptitle(fig, "Planning with more joints: the same kind of walls scene with n links "
                  "(medians, bootstrap 95 % intervals; dashed: exponential fit)")
    return fig
