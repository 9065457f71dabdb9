"""Reading a scaling run (:mod:`fluidbench.studies.scaling`): per (preset, N) medians with bootstrap intervals, the log-log
slopes of cost against the number of obstacles N (over all N and over the tail N >= TAIL_MIN), the markdown table and
the figure. The claims report judges the paper's "cost proportional to the number of obstacles" from these.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import bootstrap_median_ci, interval_text, number_text, valid_mask, wilson_interval

if TYPE_CHECKING:
    from matplotlib.figure import Figure

NAME = "scaling_walls_{:03d}"
"""The problem name of the scaling scene with N walls."""
_NAME_RE = re.compile(r"^scaling_walls_(\d+)$")
TAIL_MIN = 8
"""The tail slope is fitted over N >= TAIL_MIN: a cost a + b N has a log-log slope below 1 wherever a matters."""


# ------------------------------------------------------------------------------------------------ tables
def _info(text: Any, key: str) -> float:
    if text is None or (isinstance(text, float) and math.isnan(text)) or pd.isna(text):
        return math.nan
    try:
        value = json.loads(str(text)).get(key)
    except (ValueError, AttributeError):
        return math.nan
    return float(value) if value is not None else math.nan


def scaling_runs(source: str | Path | pd.DataFrame) -> pd.DataFrame:
    """The runs of a scaling suite (a folder with runs.parquet, or its run table) with derived columns:
    obstacles (N, from the problem name scaling_walls_NNN), field_evals and models (from info), eval_s =
    time_s / field_evals (s per velocity evaluation, NaN without evaluations), check_s = time_s / checks (s per
    FCL check; only for planners that report no field evaluations: the fluid planner checks a handful of states).
    Runs of other problems are dropped."""
    runs = pd.read_parquet(Path(source) / "runs.parquet") if not isinstance(source, pd.DataFrame) else source.copy()
    match = runs["problem"].astype(str).str.extract(_NAME_RE)[0]
    runs = runs[match.notna().to_numpy()].copy()
    runs["obstacles"] = match.dropna().astype(int).to_numpy()
    runs["field_evals"] = [_info(t, "field_evals") for t in runs["info"]]
    runs["models"] = [_info(t, "models") for t in runs["info"]]
    evals = runs["field_evals"].to_numpy(dtype=float)
    time_s = runs["time_s"].to_numpy(dtype=float)
    checks = pd.to_numeric(runs["checks"]).to_numpy(dtype=float, na_value=np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        runs["eval_s"] = np.where(evals > 0, time_s / evals, np.nan)
        runs["check_s"] = np.where((checks > 0) & ~np.isfinite(evals), time_s / checks, np.nan)
    return runs.reset_index(drop=True)


def fit_log_slope(xs: Sequence[float], samples: Sequence[Sequence[float]], n_boot: int = 2000, seed: int = 0,
                  level: float = 0.95, log_x: bool = True) -> tuple[float, float, float]:
    """Slope of log(median) against log(x) (``log_x``, a power law's exponent) or against x itself (an exponential's
    rate per unit of x), fitted by numpy.polyfit (degree 1), and its percentile-bootstrap interval.

    samples[i] holds the measured values (> 0) at xs[i]; non-finite or non-positive values are dropped and
    xs left without values are not fitted (with ``log_x``, xs <= 0 too). The bootstrap resamples each x's values
    with replacement (stratified), recomputes the medians and refits, n_boot times (numpy default_rng(seed):
    reproducible). (nan, nan, nan) with fewer than two usable xs.
    """
    fitted, groups = [], []
    for x_value, values in zip(xs, samples):
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v) & (v > 0)]
        if len(v) and (x_value > 0 or not log_x):
            fitted.append(math.log(x_value) if log_x else float(x_value))
            groups.append(v)
    if len(fitted) < 2:
        return (math.nan, math.nan, math.nan)
    x = np.asarray(fitted)
    slope = float(np.polyfit(x, np.log([np.median(g) for g in groups]), 1)[0])
    rng = np.random.default_rng(seed)
    medians = np.empty((n_boot, len(groups)))
    for j, g in enumerate(groups):
        medians[:, j] = np.median(g[rng.integers(0, len(g), size=(n_boot, len(g)))], axis=1)
    # polyfit on many y columns at once: slope of each bootstrap replicate
    boot = np.polyfit(x, np.log(medians).T, 1)[0]
    alpha = (1.0 - level) / 2.0
    lo, hi = np.percentile(boot, [100 * alpha, 100 * (1 - alpha)])
    return (slope, float(lo), float(hi))


def fit_loglog_slope(counts: Sequence[float], samples: Sequence[Sequence[float]], n_boot: int = 2000, seed: int = 0,
                     level: float = 0.95) -> tuple[float, float, float]:
    """Slope of log(median) against log(count) and its bootstrap interval: :func:`fit_log_slope` with log_x."""
    return fit_log_slope(counts, samples, n_boot, seed, level, log_x=True)


METRICS = {"time_s": "time per query (s; valid runs)", "eval_s": "time per velocity evaluation (s)",
           "check_s": "time per FCL check (s)"}


def _values(group: pd.DataFrame, metric: str) -> np.ndarray:
    if metric == "time_s":  # a time is the time of a valid run (fluidbench.analysis.stats.VALID_TIME_RULE)
        return group.loc[valid_mask(group), "time_s"].to_numpy(dtype=float)
    return group[metric].to_numpy(dtype=float)


def scaling_table(runs: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """One row per (preset, obstacles) of :func:`scaling_runs` output.

    Columns: preset, planner, obstacles, runs, solved, success_rate (+ Wilson success_lo/hi), models_median,
    field_evals_median, and for each metric M in time_s (valid runs), eval_s (fluid: runs with evaluations),
    check_s (runs with checks): M_median, M_lo, M_hi (bootstrap 95 % interval of the median, NaN without data);
    and per preset (repeated on each of its rows) the log-log slopes M_slope, M_slope_lo, M_slope_hi over all its
    counts (:func:`fit_loglog_slope`) and M_tail_slope, M_tail_slope_lo, M_tail_slope_hi over the counts >= TAIL_MIN
    (NaN with fewer than three such counts).
    """
    rows = []
    for (preset, count), group in runs.groupby(["preset", "obstacles"], sort=True):
        solved = group["solved"].astype("boolean").fillna(False).to_numpy(dtype=bool)
        lo, hi = wilson_interval(int(solved.sum()), len(group))
        row: dict[str, Any] = {"preset": str(preset), "planner": str(group["planner"].iloc[0]), "obstacles": int(count),
                               "runs": len(group), "solved": int(solved.sum()), "success_rate": float(solved.mean()),
                               "success_lo": lo, "success_hi": hi,
                               "models_median": float(np.nanmedian(group["models"])) if group["models"].notna().any()
                               else math.nan,
                               "field_evals_median": float(np.nanmedian(group["field_evals"]))
                               if group["field_evals"].notna().any() else math.nan}
        for metric in METRICS:
            v = _values(group, metric)
            v = v[np.isfinite(v)]
            row[f"{metric}_median"] = float(np.median(v)) if len(v) else math.nan
            row[f"{metric}_lo"], row[f"{metric}_hi"] = bootstrap_median_ci(v, n_boot=n_boot, seed=seed)
        rows.append(row)
    table = pd.DataFrame(rows)
    if table.empty:
        return table
    for preset, group in runs.groupby("preset", sort=True):
        counts = sorted(group["obstacles"].unique())
        tail = [c for c in counts if c >= TAIL_MIN]
        for metric in METRICS:
            samples = [_values(group[group["obstacles"] == c], metric) for c in counts]
            mask = table["preset"] == str(preset)
            fits = {"": fit_loglog_slope(counts, samples, n_boot=n_boot, seed=seed),
                    "_tail": fit_loglog_slope(tail, samples[len(counts) - len(tail):], n_boot=n_boot, seed=seed)
                    if len(tail) >= 3 else (math.nan,) * 3}
            for suffix, (s, lo, hi) in fits.items():
                table.loc[mask, f"{metric}{suffix}_slope"] = s
                table.loc[mask, f"{metric}{suffix}_slope_lo"] = lo
                table.loc[mask, f"{metric}{suffix}_slope_hi"] = hi
    return table.sort_values(["preset", "obstacles"]).reset_index(drop=True)


def slopes(table: pd.DataFrame) -> pd.DataFrame:
    """The fitted slopes of a :func:`scaling_table`: one row per (preset, metric) with slope, lo, hi, counts."""
    out = []
    for preset, group in table.groupby("preset", sort=True):
        for metric in METRICS:
            col = f"{metric}_slope"
            if col not in group or not np.isfinite(group[col].iloc[0]):
                continue
            have = group[f"{metric}_median"].notna()
            tail = f"{metric}_tail_slope"
            out.append({"preset": preset, "metric": metric, "slope": group[col].iloc[0],
                        "lo": group[f"{col}_lo"].iloc[0], "hi": group[f"{col}_hi"].iloc[0],
                        "counts": ",".join(str(c) for c in group.loc[have, "obstacles"]),
                        "tail_slope": group[tail].iloc[0] if tail in group else math.nan,
                        "tail_lo": group[f"{tail}_lo"].iloc[0] if tail in group else math.nan,
                        "tail_hi": group[f"{tail}_hi"].iloc[0] if tail in group else math.nan})
    return pd.DataFrame(out, columns=["preset", "metric", "slope", "lo", "hi", "counts", "tail_slope", "tail_lo",
                                      "tail_hi"])


def render_scaling(table: pd.DataFrame) -> str:
    """The scaling table as markdown: medians with intervals (time per query ms, per evaluation / check us),
    then the fitted slopes."""
    rows = [[r["preset"], r["obstacles"], number_text(r["models_median"]), f"{r['solved']}/{r['runs']}",
             *(interval_text(r[f"{metric}_median"], r[f"{metric}_lo"], r[f"{metric}_hi"], scale)
               for metric, scale in (("time_s", 1e3), ("eval_s", 1e6), ("check_s", 1e6)))]
            for _, r in table.iterrows()]
    text = render_table(pd.DataFrame(rows, columns=["preset", "obstacles", "models", "solved", "time per query (ms)",
                                                    "per velocity evaluation (us)", "per FCL check (us)"]),
                        "md", "lrrrrrr")
    fits = slopes(table)
    if fits.empty:
        return text
    shown = pd.DataFrame({
        "preset": fits["preset"], "metric": fits["metric"].map(METRICS),
        "slope [95 % interval]": [f"{s:.2f} [{lo:.2f}, {hi:.2f}]" for s, lo, hi in zip(fits["slope"], fits["lo"],
                                                                                         fits["hi"])],
        "counts fitted": fits["counts"],
        f"slope over N >= {TAIL_MIN}": [f"{s:.2f} [{lo:.2f}, {hi:.2f}]" if np.isfinite(s) else "-"
                                        for s, lo, hi in zip(fits["tail_slope"], fits["tail_lo"], fits["tail_hi"])]})
    return "\n".join([text, "", "Log-log slopes (numpy.polyfit of log median on log N; stratified bootstrap 95 % "
                                 "interval):", "", render_table(shown, "md", "llrlr")])


# ------------------------------------------------------------------------------------------------ figure
def _count_ticks(ax: Any, table: pd.DataFrame, column: str = "obstacles") -> None:
    """The measured values of ``column`` as the x ticks (no minor ticks)."""
    from matplotlib.ticker import NullLocator

    counts = sorted(int(c) for c in table[column].unique()) if not table.empty else []
    if counts:
        ax.set_xticks(counts, [str(c) for c in counts])
        ax.xaxis.set_minor_locator(NullLocator())


def plot_scaling(table: pd.DataFrame, out: str | Path, formats: Sequence[str] = ("png", "pdf")) -> list[Path]:
    """Three panels against the number of obstacles N (log-log), one above the other with their legends right of
    them: time per query (ms, valid runs) of every preset; time per velocity evaluation (fluid presets) and per FCL
    check (others), us; success rate (Wilson interval). Medians with their bootstrap 95 % intervals, the fitted power
    law as a dashed line (slope in the legend) and a slope-1 reference. ``out`` is the file stem; returns the files
    written. Drawn in the style of :mod:`fluidbench.analysis.style` (no pyplot)."""
    from fluidbench.analysis.plots import save_figure
    from fluidbench.analysis.style import styled

    out = Path(out)
    if out.suffix.lower() in (".png", ".pdf"):
        out = out.with_suffix("")
    return save_figure(styled(_scaling_figure)(table), out, formats)


def _scaling_figure(table: pd.DataFrame) -> Figure:
    """The figure of :func:`plot_scaling` (matplotlib is imported only when a figure is drawn)."""
    from fluidbench.analysis.style import log_axis, new_figure, preset_colors, suptitle

    colors = preset_colors(table["preset"]) if not table.empty else {}
    fig = new_figure(7.0, 7.2)
    axes = fig.subplots(3, 1, sharex=True)
    panels = ((axes[0], "time per query (ms)", lambda p: "time_s", 1e3),
              (axes[1], "time per evaluation\n/ per FCL check (us)",
               lambda p: "eval_s" if p.startswith("fluid") else "check_s", 1e6))
    for ax, label, pick, scale in panels:
        ref_drawn = False
        for preset, g in table.groupby("preset", sort=True):
            metric = pick(str(preset))
            if metric == "eval_s" and not g["eval_s_median"].notna().any():
                metric = "check_s"
            have = g[f"{metric}_median"].notna().to_numpy()
            if not have.any():
                continue
            n = g["obstacles"].to_numpy(dtype=float)[have]
            med = g[f"{metric}_median"].to_numpy(dtype=float)[have] * scale
            lo = g[f"{metric}_lo"].to_numpy(dtype=float)[have] * scale
            hi = g[f"{metric}_hi"].to_numpy(dtype=float)[have] * scale
            slope, s_lo, s_hi = (g[f"{metric}_slope"].iloc[0], g[f"{metric}_slope_lo"].iloc[0],
                                 g[f"{metric}_slope_hi"].iloc[0]) if f"{metric}_slope" in g else (math.nan,) * 3
            what = {"time_s": "per query", "eval_s": "per evaluation", "check_s": "per FCL check"}[metric]
            tail = g[f"{metric}_tail_slope"].iloc[0] if f"{metric}_tail_slope" in g else math.nan
            text = f"{preset} ({what})" + (f": slope {slope:.2f} [{s_lo:.2f}, {s_hi:.2f}]" if np.isfinite(slope) else "")
            text += f"; N >= {TAIL_MIN}: {tail:.2f}" if np.isfinite(tail) else ""
            color = colors.get(str(preset), "k")
            ax.errorbar(n, med, yerr=[med - lo, hi - med], fmt="o-", color=color, capsize=3, lw=1.5, ms=4, label=text)
            if np.isfinite(slope) and len(n) >= 2:
                x = np.log(n)
                intercept = float(np.mean(np.log(med) - slope * x))
                grid = np.linspace(x.min(), x.max(), 50)
                ax.plot(np.exp(grid), np.exp(intercept + slope * grid), "--", color=color, lw=0.9)
                if not ref_drawn:
                    ax.plot(np.exp(grid), med[0] * np.exp(grid - x[0]), ":", color="0.5", lw=1.0,
                            label="slope 1 (linear) reference")
                    ref_drawn = True
        ax.set_xscale("log", base=2)
        _count_ticks(ax, table)
        log_axis(ax, "y")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax = axes[2]
    for k, (preset, g) in enumerate(table.groupby("preset", sort=True)):
        n = g["obstacles"].to_numpy(dtype=float) * 1.04 ** (k - 1)  # side by side where rates coincide
        rate = g["success_rate"].to_numpy(dtype=float)
        ax.errorbar(n, rate, yerr=[rate - g["success_lo"].to_numpy(dtype=float), g["success_hi"].to_numpy(dtype=float)
                                   - rate], fmt="o-", color=colors.get(str(preset), "k"), capsize=3, ms=4,
                    label=str(preset))
    ax.set_xscale("log", base=2)
    _count_ticks(ax, table)
    ax.set_ylim(-0.05, 1.1)
    ax.set_xlabel("number of obstacles N (walls)")
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    suptitle(fig, "Cost against the number of obstacles: the same 3R query among N seeded walls "
                  "(medians, bootstrap 95 % intervals; dashed: log-log fit)")
    return fig
