"""The growth claims' judges: cost proportional to the number of obstacles (:func:`_scaling`, from a scaling
run's log-log slopes) and extends to higher DoF (:func:`_dof`, from a DoF run's valid shares and growth rates)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.claims.judges.rows import _row
from fluidbench.analysis.claims.registry import CAVEATS, FAILS, HOLDS, LINEAR_SLOPE, NOT_MEASURED
from fluidbench.analysis.stats import MIN_EVIDENCE
from fluidbench.analysis.stats import number_text as _fmt


def _scaling_frame(scaling: Any, n_boot: int, seed: int) -> pd.DataFrame | None:
    from fluidbench.analysis.scaling_fit import scaling_runs, scaling_table

    if scaling is None:
        return None
    if isinstance(scaling, pd.DataFrame):
        if "eval_s_slope" in scaling.columns:
            return scaling
        return scaling_table(scaling_runs(scaling), n_boot=n_boot, seed=seed)
    return scaling_table(scaling_runs(Path(scaling)), n_boot=n_boot, seed=seed)


def _contains(lo: float, hi: float, x: float) -> bool:
    return lo <= x <= hi


def _scaling(table: pd.DataFrame | None, preset: str, min_evidence: int = MIN_EVIDENCE,
             roles: dict[str, str] | None = None) -> dict[str, Any]:
    if table is None:
        return _row("scaling", preset, NOT_MEASURED, "no scaling run given (fluidbench.studies.scaling.run_scaling)")
    mine = table[table["preset"] == preset]
    if mine.empty or not np.isfinite(mine["eval_s_slope"].iloc[0]):
        return _row("scaling", preset, NOT_MEASURED, f"{preset} has no per-evaluation timings in the scaling run")
    counts = mine.loc[mine["eval_s_median"].notna(), "obstacles"].astype(int).tolist()
    e, e_lo, e_hi = (float(mine[c].iloc[0]) for c in ("eval_s_slope", "eval_s_slope_lo", "eval_s_slope_hi"))
    t, t_lo, t_hi = (float(mine[c].iloc[0]) for c in ("time_s_slope", "time_s_slope_lo", "time_s_slope_hi"))
    first, last = mine[mine["obstacles"] == counts[0]].iloc[0], mine[mine["obstacles"] == counts[-1]].iloc[0]
    parts = [f"per velocity evaluation: slope {e:.2f} [{e_lo:.2f}, {e_hi:.2f}] over N = "
             f"{','.join(map(str, counts))} ({_fmt(first['eval_s_median'] * 1e6)} us at N = {counts[0]}, "
             f"{_fmt(last['eval_s_median'] * 1e6)} us at N = {counts[-1]}; models {_fmt(first['models_median'])} -> "
             f"{_fmt(last['models_median'])})"]
    per_query = np.isfinite(t)
    tails: dict[str, tuple[float, float, float]] = {}
    for metric, what in (("eval_s", "per evaluation"), ("time_s", "per query")):
        col = f"{metric}_tail_slope"
        if col in mine and np.isfinite(mine[col].iloc[0]):
            tails[metric] = tuple(float(mine[c].iloc[0]) for c in (col, col + "_lo", col + "_hi"))
            parts.append(f"{what} over N >= 8 only: slope {tails[metric][0]:.2f} [{tails[metric][1]:.2f}, "
                         f"{tails[metric][2]:.2f}]")
    if per_query:
        parts.insert(1, f"per query (valid runs): slope {t:.2f} [{t_lo:.2f}, {t_hi:.2f}]")
    else:
        parts.append("per query: not measured (no valid runs at two or more N)")
    solved = f"{int(mine['solved'].sum())}/{int(mine['runs'].sum())}"
    parts.append(f"{preset} solved {solved} scaling runs")
    compared = []
    for other, g in table[table["preset"] != preset].groupby("preset", sort=True):
        if (roles or {}).get(str(other), "baseline") != "baseline" or not np.isfinite(g["time_s_slope"].iloc[0]):
            continue
        compared.append(str(other))
        parts.append(f"{other} per query: slope {g['time_s_slope'].iloc[0]:.2f} [{g['time_s_slope_lo'].iloc[0]:.2f}, "
                     f"{g['time_s_slope_hi'].iloc[0]:.2f}]")
    evals = mine["field_evals_median"].to_numpy(dtype=float)
    if np.isfinite(evals[[0, -1]]).all():
        parts.append(f"field evaluations per query {_fmt(evals[0])} -> {_fmt(evals[-1])}")
    fits = {"per evaluation": (e, e_lo, e_hi)}
    if per_query:
        fits["per query"] = (t, t_lo, t_hi)
    fits.update({f"{'per evaluation' if m == 'eval_s' else 'per query'} over N >= 8": v for m, v in tails.items()})
    super_linear = [what for what, (_, lo, _) in fits.items() if lo > LINEAR_SLOPE]
    linear_fit = tails.get("time_s") or ((t, t_lo, t_hi) if per_query else None)
    if super_linear:
        verdict = FAILS
        parts.insert(0, "grows faster than linearly " + ", ".join(super_linear))
    elif linear_fit is not None and _contains(linear_fit[1], linear_fit[2], LINEAR_SLOPE):
        verdict = HOLDS
        parts.insert(0, "linear per query" + (" over N >= 8" if "time_s" in tails else "")
                     + ("; per evaluation sub-linear in N (part of the cost does not grow with N: joint-limit "
                        "models, per-solve overhead; the number of evaluations grows instead)"
                        if e_hi < LINEAR_SLOPE else ""))
    else:
        verdict = CAVEATS
        if linear_fit is None:
            parts.insert(0, "per query not measured; per evaluation "
                         + ("sub-linear (fixed costs per solve dominate)" if e_hi < LINEAR_SLOPE else "linear"))
        else:
            parts.insert(0, "grows slower than linearly per query over this range")
    problems = sorted(f"scaling_walls_{int(c):03d}" for c in mine["obstacles"])
    headline = (f"per query slope {t:.2f} [{t_lo:.2f}, {t_hi:.2f}]" if per_query else "per query not measured") + (
        f", over N >= 8 {tails['time_s'][0]:.2f} [{tails['time_s'][1]:.2f}, {tails['time_s'][2]:.2f}]"
        if "time_s" in tails else "")
    return _row("scaling", preset, verdict, "; ".join(parts), compared, problems,
                counts=mine["runs"].astype(int).tolist(), minimum=min_evidence, headline=headline)


# --------------------------------------------------------------------------------------------- more joints
def _dof_frame(dof: Any, n_boot: int, seed: int) -> pd.DataFrame | None:
    """The :func:`fluidbench.analysis.dof_fit.dof_table` of a DoF run (its folder, its run table, or the table
    itself), or None."""
    from fluidbench.analysis.dof_fit import dof_runs, dof_table

    if dof is None:
        return None
    if isinstance(dof, pd.DataFrame) and "growth_rate" in dof.columns:
        return dof
    return dof_table(dof_runs(dof), n_boot=n_boot, seed=seed)


def _strongest_by_share(table: pd.DataFrame, presets: Sequence[str]) -> str:
    """The preset with the highest valid share pooled over every n (ties: lower median of the per-n median times
    of valid runs, then name)."""
    def key(preset: str) -> tuple[float, float, str]:
        g = table[table["preset"] == preset]
        times = g["time_s_median"].dropna()
        return (-g["valid"].sum() / g["runs"].sum(), float(times.median()) if len(times) else math.inf, preset)

    return min(presets, key=key)


def _share_text(r: Any) -> str:
    return f"{int(r['valid'])}/{int(r['runs'])} [{r['valid_lo']:.2f}, {r['valid_hi']:.2f}]"


def _rate_of(g: pd.DataFrame) -> tuple[float, float, float]:
    return tuple(float(g[c].iloc[0]) for c in ("growth_rate", "growth_lo", "growth_hi"))  # type: ignore[return-value]


def _dof(table: pd.DataFrame | None, preset: str, min_evidence: int = MIN_EVIDENCE,
         roles: dict[str, str] | None = None) -> dict[str, Any]:
    """The "extends to higher DoF" row of ``preset`` from a :func:`fluidbench.analysis.dof_fit.dof_table` (rule:
    registry, key "dof")."""
    if table is None:
        return _row("dof", preset, NOT_MEASURED, "no DoF run given (fluidbench dof)")
    mine = table[table["preset"] == preset]
    if mine.empty:
        return _row("dof", preset, NOT_MEASURED, f"{preset} is not in the DoF run")
    baselines = sorted(str(p) for p in table["preset"].unique()
                       if p != preset and (roles or {}).get(str(p), "baseline") == "baseline")
    if not baselines:
        return _row("dof", preset, NOT_MEASURED, "no baseline in the DoF run")
    base = _strongest_by_share(table, baselines)
    theirs = table[table["preset"] == base]
    dofs = sorted(set(mine["dof"]) & set(theirs["dof"]))
    worse, shares = [], []
    for n in dofs:
        a, b = mine[mine["dof"] == n].iloc[0], theirs[theirs["dof"] == n].iloc[0]
        shares.append(f"n = {n}: {_share_text(a)} vs {_share_text(b)}")
        if a["valid_hi"] < b["valid_lo"]:
            worse.append(n)
    rate, rate_lo, rate_hi = _rate_of(mine)
    b_rate, b_lo, b_hi = _rate_of(theirs)
    rates = (f"growth of the median time per link: {preset} "
             + (f"{rate:.2f} [{rate_lo:.2f}, {rate_hi:.2f}] over n = {mine['growth_dofs'].iloc[0]}"
                if np.isfinite(rate) else "not measured (valid runs at fewer than two n)")
             + f", {base} " + (f"{b_rate:.2f} [{b_lo:.2f}, {b_hi:.2f}]" if np.isfinite(b_rate) else "not measured"))
    if worse:
        verdict, lead = FAILS, f"less valid than {base} at n = {','.join(map(str, worse))}"
    elif not np.isfinite(rate):
        verdict, lead = CAVEATS, f"as valid as {base} at every n, growth not measured"
    elif np.isfinite(b_rate) and rate_lo > b_hi:
        verdict, lead = CAVEATS, f"as valid as {base} at every n, time grows faster with n"
    else:
        verdict, lead = HOLDS, f"as valid as {base} at every n" + (
            ", time grows no faster with n" if np.isfinite(b_rate) else "")
    parts = [lead, f"valid {preset} vs {base} (Wilson 95 %): " + "; ".join(shares), rates]
    problems = sorted({f"links {n}" for n in dofs})
    counts = [int(g["runs"]) for _, g in pd.concat([mine, theirs]).iterrows() if g["dof"] in dofs]
    def valid(g: pd.DataFrame) -> str:
        return ", ".join(f"{int(g.loc[g['dof'] == n, 'valid'].iloc[0])}/{int(g.loc[g['dof'] == n, 'runs'].iloc[0])}"
                         for n in dofs)

    headline = f"valid at n = {','.join(map(str, dofs))}: {valid(mine)} ({base}: {valid(theirs)})" if dofs else ""
    if headline and np.isfinite(rate) and np.isfinite(b_rate):  # exp(rate): the median time's factor per link
        headline += f"; time x{math.exp(rate):.2f} per link ({base}: x{math.exp(b_rate):.2f})"
    return _row("dof", preset, verdict, "; ".join(parts), [base], problems, counts=counts, minimum=min_evidence,
                headline=headline)
