"""The absolute claims' judges on a run table: collision-free (:func:`_collision_free`: the strict re-check of
every solved path) and real time (:func:`_real_time`: the median's upper bound below a threshold per query)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fluidbench.analysis.claims.baselines import _Ctx, _valid
from fluidbench.analysis.claims.judges.rows import _row
from fluidbench.analysis.claims.registry import CAVEATS, FAILS, HOLDS, MAX_DETAILS, NOT_MEASURED
from fluidbench.analysis.stats import Stat, flag, wilson_interval
from fluidbench.analysis.stats import number_text as _fmt


def _collision_free(ctx: _Ctx, preset: str) -> dict[str, Any]:
    runs = ctx.runs[ctx.runs["preset"] == preset]
    solved = flag(runs["solved"])
    valid = solved & flag(runs["valid"])
    n, s, v = len(runs), int(solved.sum()), int(valid.sum())
    problems = sorted(f"{p}/{q}" for p, q in runs[["problem", "query"]].drop_duplicates().astype(str).to_numpy())
    if s == 0:
        return _row("collision_free", preset, NOT_MEASURED, f"no solved run in {n} runs: no path to check",
                    problems=problems)
    s_lo, s_hi = wilson_interval(s, n)
    v_lo, v_hi = wilson_interval(v, s)
    res = runs["strict_resolution_rad"].dropna()
    where = f" at {res.iloc[0]:g} rad" if len(res) else ""
    parts = [f"{v}/{s} solved paths pass the strict FCL re-check{where} (valid share {v / s:.2f} "
             f"[{v_lo:.2f}, {v_hi:.2f}])", f"{s}/{n} runs solved ({s / n:.2f} [{s_lo:.2f}, {s_hi:.2f}])"]
    unsolved = []
    for (p, q), g in runs.groupby(["problem", "query"], sort=True):
        k = int(flag(g["solved"]).sum())
        if k < len(g):
            why = g.loc[~flag(g["solved"]), "message"].dropna().astype(str)
            reason = f": {why.iloc[0][:80]}" if len(why) and why.iloc[0] else ""
            unsolved.append(f"{p}/{q} {k}/{len(g)} solved{reason}")
    if unsolved:
        parts.append("unsolved: " + "; ".join(unsolved[:MAX_DETAILS]) + (" ..." if len(unsolved) > MAX_DETAILS else ""))
    bad = runs[solved & ~valid]
    if len(bad):
        parts.append("failing: " + "; ".join(f"{r.problem}/{r.query} run {r.run}: {r.recheck_message}"
                                             for r in bad.head(MAX_DETAILS).itertuples()))
    others = ctx.runs[ctx.runs["preset"].map(ctx.kinds).isin(["first", "anytime"])]
    if len(others):
        os_, ov = int(flag(others["solved"]).sum()), int((flag(others["solved"]) & flag(others["valid"])).sum())
        parts.append(f"sampling planners for reference: {ov}/{os_} solved paths pass")
    verdict = FAILS if v < s else (CAVEATS if s < n else HOLDS)
    return _row("collision_free", preset, verdict, "; ".join(parts), problems=problems,
                counts=ctx.counts([preset], ctx.groups(preset)), minimum=ctx.min_evidence,
                headline=f"{v}/{s} solved paths valid, {s}/{n} runs solved")


def _real_time(ctx: _Ctx, preset: str, threshold_s: float) -> dict[str, Any]:
    runs = ctx.runs[ctx.runs["preset"] == preset]
    details, plan_pass, verified_pass, setup_pass, measured, total, over, failed = [], 0, 0, 0, 0, 0, 0, 0
    worst, setup_known = math.nan, False
    none = Stat(math.nan, math.nan, math.nan, 0)
    for (problem, query), g in runs.groupby(["problem", "query"], sort=True):
        total += 1
        v = _valid(g)
        if v.empty:
            details.append(f"{problem}/{query}: no valid path")
            failed += 1
            continue
        measured += 1
        verified_s = v["time_s"] + v["recheck_s"]
        plan = ctx.stat(v["time_s"])
        verified = ctx.stat(verified_s)
        with_setup = ctx.stat(verified_s + v["setup_s"]) if "setup_s" in v else none
        setup_known |= with_setup.n > 0
        top = float(np.nanmax(verified_s.to_numpy(dtype=float)))
        worst = top if not np.isfinite(worst) else max(worst, top)
        over += int((verified_s > threshold_s).sum())
        plan_pass += int(plan.n >= 1 and plan.hi < threshold_s)
        verified_pass += int(verified.n >= 1 and verified.hi < threshold_s)
        setup_pass += int(with_setup.n >= 1 and with_setup.hi < threshold_s)
        failed += int(plan.n >= 1 and plan.lo > threshold_s)
        details.append(f"{problem}/{query}: time_s {plan.text(1e3)} ms, + recheck_s {verified.text(1e3)} ms, "
                       f"+ setup_s {with_setup.text(1e3)} ms (slowest run {_fmt(top * 1e3)} ms)")
    if measured == 0:
        return _row("real_time", preset, NOT_MEASURED, "no valid path to time" if total else "preset not in the run")
    if verified_pass == total and (setup_pass == total or not setup_known):
        verdict = HOLDS
    elif plan_pass == 0 or failed >= plan_pass:
        verdict = FAILS
    else:
        verdict = CAVEATS
    ms = threshold_s * 1e3
    head = [f"95 % upper bound of the median below {ms:g} ms on {plan_pass}/{total} queries on time_s, "
            f"{verified_pass}/{total} with the re-check, "
            + (f"{setup_pass}/{total} also with setup_s" if setup_known else "setup_s not recorded")
            + f"; {failed}/{total} above it on time_s alone or without a valid path; for reference: {over} valid "
            f"runs above {ms:g} ms with the re-check, slowest {_fmt(worst * 1e3)} ms"]
    shown = details if len(details) <= MAX_DETAILS else details[:MAX_DETAILS] + ["..."]
    problems = sorted(f"{p}/{q}" for p, q in runs[["problem", "query"]].drop_duplicates().astype(str).to_numpy())
    return _row("real_time", preset, verdict, "; ".join(head + shown), problems=problems,
                counts=ctx.counts([preset], ctx.groups(preset)), minimum=ctx.min_evidence,
                headline=f"{verified_pass}/{total} queries below {ms:g} ms with the re-check"
                         + (f", {setup_pass}/{total} also with setup" if setup_known else "")
                         + f"; slowest run {_fmt(worst * 1e3)} ms")
