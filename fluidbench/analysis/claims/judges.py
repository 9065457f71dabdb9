"""The per-claim judges: each turns the runs (episodes, a scaling fit) of one subject configuration into one claims
row (:func:`_row`: claim, preset, verdict, evidence, ...) by its rule (registry.RULES)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.claims.baselines import (
    _Ctx,
    _valid,
    episode_kinds,
    strongest_baseline,
    strongest_fluid,
)
from fluidbench.analysis.claims.registry import (
    CAVEATS,
    CLAIMS,
    COMPARISONS,
    DYNAMIC_REAL_TIME_FAILS,
    DYNAMIC_REAL_TIME_HOLDS,
    FAILS,
    HOLDS,
    LINEAR_SLOPE,
    MAX_DETAILS,
    MIN_RATIO,
    MIN_RUNS,
    NOT_MEASURED,
    RULES,
    Claim,
    Comparison,
    _kind_label,
)
from fluidbench.analysis.stats import EVIDENCE_RULE, MIN_EVIDENCE, Stat, evidence_verdict, flag, wilson_interval
from fluidbench.analysis.stats import number_text as _fmt
from fluidbench.world.difficulty import TIERS


# --------------------------------------------------------------------------------------------- statistics
def compare(a: Stat, b: Stat, min_runs: int = MIN_RUNS, min_ratio: float = MIN_RATIO, floor: float = 0.0) -> str:
    """'lower' / 'higher' if a's median is below / above b's by separated intervals, a ratio of medians of at
    least min_ratio and a difference above floor; 'same' otherwise; 'few' if either side has fewer than min_runs
    values. Symmetric: compare(b, a) swaps 'lower' and 'higher'. Values are non-negative (times, smoothness)."""
    if a.n < min_runs or b.n < min_runs:
        return "few"
    if abs(a.median - b.median) <= floor:
        return "same"
    if a.hi < b.lo and b.median >= min_ratio * a.median:
        return "lower"
    if b.hi < a.lo and a.median >= min_ratio * b.median:
        return "higher"
    return "same"


def _as_configured(ctx: _Ctx, preset: str, configs: Sequence[str], value: Callable[[pd.DataFrame], Any],
                   floor: float, judge: Callable[[str], dict[str, Any]]) -> dict[str, Any]:
    """judge(configuration) for the strongest configuration of a fluid preset (:func:`strongest_fluid`) on a claim's
    metric, as the preset's row: the evidence and the headline name the configuration beside the baseline."""
    if len(configs) == 1:
        return judge(configs[0])
    pick = strongest_fluid(ctx, configs, value, floor)
    if pick.preset is None:
        return _row(judge(configs[0])["key"], preset, NOT_MEASURED, pick.note, configs)
    row = judge(pick.preset)
    row.update(preset=preset, evidence=f"{pick.note} | {row['evidence']}",
               headline=f"{pick.preset}: {row['headline']}" if row["headline"] else pick.preset)
    return row


def _worst_of(rows: Sequence[dict[str, Any]], preset: str) -> dict[str, Any]:
    """One row for every configuration of a fluid preset on an absolute claim (collision-free): the worst verdict
    (does not hold < holds with caveats < holds; not measured only if every one is), each configuration's
    evidence."""
    if len(rows) == 1:
        return rows[0]
    rank = {FAILS: 0, CAVEATS: 1, HOLDS: 2}
    measured = [r for r in rows if r["verdict"] in rank] or list(rows)
    worst = min(measured, key=lambda r: rank.get(r["verdict"], 3))
    evidence = " || ".join(f"{r['preset']}: {r['evidence']}" for r in rows)
    return {**worst, "preset": preset, "evidence": evidence,
            "headline": f"worst of {len(rows)} configurations, {worst['preset']}: {worst['headline']}"}


# --------------------------------------------------------------------------------------------- rows
def _row(key: str, preset: str, verdict: str, evidence: str, compared: Sequence[str] = (),
         problems: Sequence[str] = (), counts: Sequence[int] = (), minimum: int = MIN_EVIDENCE,
         headline: str = "") -> dict[str, Any]:
    """One claims row; ``counts`` = the runs (episodes) of each compared configuration on each query judged: with
    one below ``minimum`` the verdict is 'inconclusive (n = K)' (stats.evidence_verdict). ``headline``: the evidence
    in a few words (the summary format)."""
    judged = evidence_verdict(counts, verdict, minimum)
    if judged != verdict:
        evidence = (f"too little evidence ({EVIDENCE_RULE})"
                    + (f"; on these numbers alone the verdict would read '{verdict}'" if verdict != NOT_MEASURED
                       else "") + "; " + evidence)
        verdict = judged
    claim, paper = CLAIMS[key]
    return {"claim": claim, "preset": preset, "verdict": verdict, "evidence": evidence,
            "compared": ", ".join(compared), "problems": ", ".join(problems), "rule": RULES[key], "paper": paper,
            "key": key, "headline": headline}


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


@dataclass(frozen=True)
class _Cmp:
    problem: str
    query: str
    other: str
    mine: Stat
    theirs: Stat
    outcome: str  # better / worse / same / few / no_mine / no_theirs


def _comparisons(ctx: _Ctx, preset: str, others: Sequence[str], mine: Callable[[pd.DataFrame], Any],
                 theirs: Callable[[pd.DataFrame], Any], floor: float = 0.0) -> list[_Cmp]:
    out = []
    for problem, query in ctx.groups(preset):
        m = ctx.stat(mine(ctx.of(preset, problem, query)))
        for other in others:
            o_runs = ctx.of(other, problem, query)
            if o_runs.empty:
                continue
            o = ctx.stat(theirs(o_runs))
            if o.n == 0:
                outcome = "no_theirs"
            elif m.n == 0:
                outcome = "no_mine"
            else:
                outcome = {"lower": "better", "higher": "worse", "same": "same", "few": "few"}[
                    compare(m, o, ctx.min_runs, floor=floor)]
            out.append(_Cmp(problem, query, other, m, o, outcome))
    return out


def _verdict(cmps: Sequence[_Cmp]) -> str:
    """HOLDS if better in every counted comparison; FAILS if better in none, or worse (a query without a fluid
    value counts as worse) in at least as many as better; CAVEATS otherwise; NOT_MEASURED if nothing counted."""
    counted = [c for c in cmps if c.outcome in ("better", "worse", "same", "no_mine")]
    if not counted:
        return NOT_MEASURED
    wins = sum(c.outcome == "better" for c in counted)
    losses = sum(c.outcome in ("worse", "no_mine") for c in counted)
    if wins == len(counted):
        return HOLDS
    if wins == 0 or losses >= wins:
        return FAILS
    return CAVEATS




def _summary(cmps: Sequence[_Cmp], preset: str, words: dict[str, str], scale: float, unit: str,
             details: bool = True) -> list[str]:
    parts = []
    for other in sorted({c.other for c in cmps}):
        mine = [c for c in cmps if c.other == other]
        counted = [c for c in mine if c.outcome in ("better", "worse", "same", "no_mine")]
        tally = ", ".join(f"{words.get(k, k)} on {sum(c.outcome == k for c in counted)}"
                          for k in ("better", "worse", "same") if any(c.outcome == k for c in counted))
        extra = []
        if any(c.outcome == "no_mine" for c in mine):
            extra.append(f"no valid {preset} path on {sum(c.outcome == 'no_mine' for c in mine)}")
        if any(c.outcome == "few" for c in mine):
            extra.append(f"too few runs on {sum(c.outcome == 'few' for c in mine)}")
        if any(c.outcome == "no_theirs" for c in mine):
            extra.append(f"{other} without a value on {sum(c.outcome == 'no_theirs' for c in mine)}")
        parts.append(f"vs {other}: " + "; ".join([t for t in [tally] if t] + extra) + f" of {len(mine)} queries")
    groups = sorted({(c.problem, c.query) for c in cmps})
    if details and len(groups) <= MAX_DETAILS:
        for problem, query in groups:
            here = [c for c in cmps if (c.problem, c.query) == (problem, query)]
            inner = ", ".join(f"{c.other} {c.theirs.text(scale)} ({words[c.outcome]}"
                              + (f", {ratio}" if (ratio := _ratio_words(c, words)) else "") + ")"
                              for c in here)
            mine = f"{here[0].mine.text(scale)}{unit}" if here[0].mine.n else "no valid path"
            parts.append(f"{problem}/{query}: {preset} {mine} vs {inner}")
    return parts


def _headline(cmps: Sequence[_Cmp], words: dict[str, str]) -> str:
    """'2.4-3.9x slower on 3/3 queries' / 'smoother on 1/3 (1.9x), indistinguishable on 2/3': the tally of the
    counted comparisons with the range of the ratios of medians where a difference was found."""
    counted = [c for c in cmps if c.outcome in ("better", "worse", "same", "no_mine")]
    if not counted:
        return "too few runs to compare"
    n = len(counted)
    parts = []
    for outcome in ("better", "worse"):
        hits = [c for c in counted if c.outcome == outcome]
        ratios = sorted(max(c.mine.median, c.theirs.median) / min(c.mine.median, c.theirs.median)
                        for c in hits if c.mine.median > 0 and c.theirs.median > 0)
        if hits:
            span = "" if not ratios else (f"{ratios[0]:.2g}x " if ratios[0] == ratios[-1] or len(ratios) == 1
                                          else f"{ratios[0]:.2g}-{ratios[-1]:.2g}x ")
            parts.append(f"{span}{words[outcome]} on {len(hits)}/{n} quer{'y' if n == 1 else 'ies'}")
    same = sum(c.outcome == "same" for c in counted)
    if same:
        parts.append(f"{words['same']} on {same}/{n}")
    lost = sum(c.outcome == "no_mine" for c in counted)
    if lost:
        parts.append(f"no valid path on {lost}/{n}")
    return ", ".join(parts)


def _ratio_words(c: _Cmp, words: dict[str, str]) -> str:
    """'4.1x slower' (how many times the larger median is the smaller) for a comparison that found a difference,
    else ''."""
    if c.outcome not in ("better", "worse") or c.mine.median <= 0 or c.theirs.median <= 0:
        return ""
    ratio = max(c.mine.median, c.theirs.median) / min(c.mine.median, c.theirs.median)
    return f"{ratio:.2f}x {words[c.outcome]}"


def _smooth(ctx: _Ctx, preset: str, claim: Claim) -> dict[str, Any]:
    """A smoothness comparison claim: the ``smoothness`` of valid runs against the smoothest eligible baseline of
    the claim's rival kind."""
    key, kind, how = claim.key, claim.rival, COMPARISONS["smoothness"]
    others = sorted(p for p, k in ctx.kinds.items() if k == kind)
    if not others:
        return _row(key, preset, NOT_MEASURED, f"no {_kind_label(kind)} sampling planner in the run")
    pick = lambda f: _valid(f)["smoothness"]  # metrics of paths that passed the strict re-check
    baseline = strongest_baseline(ctx, preset, others, pick, floor=how.floor)
    if baseline.preset is None:
        return _row(key, preset, NOT_MEASURED, baseline.note, others)
    cmps = _comparisons(ctx, preset, [baseline.preset], pick, pick, floor=how.floor)
    verdict = _verdict(cmps)
    parts = [baseline.note] + _summary(cmps, preset, how.words, how.scale, how.unit) + _by_tier(ctx, cmps, preset, how)
    if verdict == NOT_MEASURED:
        parts.insert(0, f"no comparison with >= {ctx.min_runs} solved runs on both sides")
    return _row(key, preset, verdict, "; ".join(parts), [baseline.preset],
                sorted({f"{c.problem}/{c.query}" for c in cmps}),
                counts=ctx.counts([preset, baseline.preset], ctx.groups(preset)), minimum=ctx.min_evidence,
                headline=_headline(cmps, how.words))


def _by_tier(ctx: _Ctx, cmps: Sequence[_Cmp], preset: str, how: Comparison) -> list[str]:
    """The comparisons regrouped by the queries' difficulty tier (the run table's ``tier`` column), easiest first:
    ["by tier: easy: vs X: faster on 2 of 3 queries; hard: ..."], or [] when no compared query has a tier."""
    if "tier" not in ctx.runs or not len(cmps):
        return []
    tiers = ctx.runs.dropna(subset=["tier"]).groupby(["problem", "query"], sort=False)["tier"].first().to_dict()
    groups = []
    for tier in TIERS:
        here = [c for c in cmps if tiers.get((c.problem, c.query)) == tier]
        if here:
            groups.append(f"{tier}: " + "; ".join(_summary(here, preset, how.words, how.scale, how.unit,
                                                           details=False)))
    return ["by tier: " + " / ".join(groups)] if groups else []


def _with_setup(frame: pd.DataFrame, column: str, queries: int | None) -> pd.Series:
    """column of the valid runs, plus setup_s / queries (None: planning time only), s."""
    v = _valid(frame)
    if queries is None:
        return v[column]
    setup = v["setup_s"] if "setup_s" in v else pd.Series(math.nan, index=v.index)
    return v[column] + setup / queries


def _efficient(ctx: _Ctx, preset: str, claim: Claim) -> dict[str, Any]:
    """A time comparison claim: time_s (+ setup_s / share) of valid runs against the fastest eligible baseline of the
    claim's rival kind (an anytime one by its first_solution_s); on planning time alone, also with recheck_s."""
    key, kind, queries, how = claim.key, claim.rival, claim.setup_share, COMPARISONS["time_s"]
    others = sorted(p for p, k in ctx.kinds.items() if k == kind)
    if not others:
        return _row(key, preset, NOT_MEASURED, f"no {_kind_label(kind)} sampling planner in the run")
    theirs_col = "time_s" if kind == "first" else "first_solution_s"
    mine = lambda f: _with_setup(f, "time_s", queries)
    theirs = lambda f: _with_setup(f, theirs_col, queries)
    baseline = strongest_baseline(ctx, preset, others, theirs, how.floor)
    if baseline.preset is None:
        return _row(key, preset, NOT_MEASURED, baseline.note, others)
    plain = _comparisons(ctx, preset, [baseline.preset], mine, theirs)
    verdict = _verdict(plain)
    what = {None: "time_s", 10: "time_s + setup_s / 10", 1: "time_s + setup_s"}.get(queries, f"setup / {queries}")
    if kind == "anytime":
        what = f"{preset} {what} vs their {what.replace('time_s', 'first_solution_s')}"
    parts = [baseline.note, f"on {what}: " + "; ".join(_summary(plain, preset, how.words, how.scale, how.unit)
                                                       + _by_tier(ctx, plain, preset, how))]
    if queries is None:
        mine_v = lambda f: _valid(f)["time_s"] + _valid(f)["recheck_s"]
        theirs_v = lambda f: _valid(f)[theirs_col] + _valid(f)["recheck_s"]
        verified = _comparisons(ctx, preset, [baseline.preset], mine_v, theirs_v)
        v_verified = _verdict(verified)
        if verdict == HOLDS and v_verified != HOLDS:
            verdict = CAVEATS
        parts.append(f"on + recheck_s: {v_verified}: "
                     + "; ".join(_summary(verified, preset, how.words, how.scale, how.unit, details=False)))
    if verdict == NOT_MEASURED:
        parts.insert(0, f"no comparison with >= {ctx.min_runs} valid runs on both sides")
    return _row(key, preset, verdict, " | ".join(parts), [baseline.preset],
                sorted({f"{c.problem}/{c.query}" for c in plain}),
                counts=ctx.counts([preset, baseline.preset], ctx.groups(preset)), minimum=ctx.min_evidence,
                headline=_headline(plain, how.words))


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


# --------------------------------------------------------------------------------------------- dynamic environments
def _rate_text(row: Any) -> str:
    """'k/n = rate [lo, hi]' of a summarise() row."""
    return (f"{int(row['reached'])}/{int(row['episodes'])} = {row['success_rate']:.2f} "
            f"[{row['success_lo']:.2f}, {row['success_hi']:.2f}]")


def _outcomes_text(row: Any) -> str:
    """'2 collisions, 1 timeout, 0 errors' of a summarise() row."""
    return ", ".join(f"{int(row[o])} {o}{'' if int(row[o]) == 1 else 's'}" for o in ("collision", "timeout", "error"))


def dynamic_verdict(fluid: tuple[int, int], baseline: tuple[int, int] | None, real_time: tuple[int, int],
                    holds_share: float = DYNAMIC_REAL_TIME_HOLDS, fails_share: float = DYNAMIC_REAL_TIME_FAILS) -> str:
    """The dynamic claim's verdict from (reached, episodes) of the fluid preset and of the strongest baseline and the
    fluid preset's (real-time episodes, episodes), real time = compute p99 <= dt: NOT_MEASURED without episodes or
    without a baseline; FAILS when the fluid rate's Wilson interval lies entirely below the baseline's, or the
    real-time share's upper bound is below fails_share (or nothing was timed); HOLDS when not separated-worse and the
    share's lower bound is at least holds_share; CAVEATS otherwise."""
    if fluid[1] == 0 or baseline is None or baseline[1] == 0:
        return NOT_MEASURED
    _, fluid_hi = wilson_interval(*fluid)
    base_lo, _ = wilson_interval(*baseline)
    worse = fluid_hi < base_lo
    if real_time[1] == 0:
        return FAILS
    rt_lo, rt_hi = wilson_interval(*real_time)
    if worse or rt_hi < fails_share:
        return FAILS
    return HOLDS if rt_lo >= holds_share else CAVEATS


def _dynamic(episodes: pd.DataFrame | None, preset: str, n_boot: int = 2000, seed: int = 0,
             min_evidence: int = MIN_EVIDENCE, kinds: dict[str, str] | None = None) -> dict[str, Any]:
    """The "dynamic environments" row of one fluid preset from an episodes table (None: not measured)."""
    from fluidbench.analysis.episode_report import configuration_label, real_time_mask, summarise

    if episodes is None:
        return _row("dynamic", preset, NOT_MEASURED, "no dynamic folder given (fluidbench dynamic; claims DIR "
                                                     "--dynamic DYNDIR)")
    mine = episodes[episodes["preset"].astype(str) == preset]
    if mine.empty:
        return _row("dynamic", preset, NOT_MEASURED, f"{preset} has no episodes in the dynamic folder")
    kinds = episode_kinds(episodes) if kinds is None else kinds
    configs = summarise(episodes, ("preset", "policy"), n_boot=n_boot, seed=seed)
    configs["label"] = [configuration_label(p, q) for p, q in zip(configs["preset"], configs["policy"])]
    fluid = summarise(mine, ("preset",), n_boot=n_boot, seed=seed).iloc[0]
    ompl = configs[configs["preset"].map(kinds).eq("baseline").to_numpy(dtype=bool)]
    ompl = ompl.sort_values(["success_rate", "collision", "label"], ascending=[False, True, True], kind="stable")
    real_time = (int(real_time_mask(mine).sum()), len(mine))  # (episodes with compute p99 <= dt, episodes)
    policies = ",".join(sorted(mine["policy"].astype(str).unique()))
    parts = [f"{preset} ({policies}): reached {_rate_text(fluid)}, {_outcomes_text(fluid)}"]
    baseline = ompl.iloc[0] if len(ompl) else None
    if baseline is not None:
        checker = episodes.loc[episodes["preset"].astype(str) == baseline["preset"], "checker"].dropna()
        parts.append(f"strongest OMPL configuration {baseline['label']}"
                     + (f" ({checker.iloc[0]} checker)" if len(checker) else "")
                     + f": reached {_rate_text(baseline)}, {_outcomes_text(baseline)}")
        if fluid["success_hi"] < baseline["success_lo"]:
            parts.append("intervals separated: the fluid preset is worse")
        elif baseline["success_hi"] < fluid["success_lo"]:
            parts.append("intervals separated: the fluid preset is better")
        else:
            parts.append("intervals overlap: no difference shown")
    else:
        parts.append("no OMPL configuration in the folder to compare with")
    def ms(v: float) -> str:
        return _fmt(v * 1e3)

    periods = sorted(set(pd.to_numeric(mine["period_s"], errors="coerce").dropna().astype(float)))
    rt_lo, rt_hi = wilson_interval(*real_time)
    parts.append(f"real time: compute p99 <= dt in {real_time[0]}/{real_time[1]} episodes "
                 f"({100 * real_time[0] / real_time[1]:.0f} % [{100 * rt_lo:.0f}, {100 * rt_hi:.0f}]; "
                 f"holds needs the lower bound >= "
                 f"{100 * DYNAMIC_REAL_TIME_HOLDS:.0f} %); "
                 f"median p99 {ms(fluid['compute_p99_s_median'])} ms [{ms(fluid['compute_p99_s_lo'])}, "
                 f"{ms(fluid['compute_p99_s_hi'])}], slowest call {ms(fluid['compute_max_s_max'])} ms, dt "
                 + ", ".join(f"{ms(p)}" for p in periods) + " ms")
    if baseline is not None:
        parts.append(f"{baseline['label']}: p99 <= dt in {int(baseline['real_time'])}/{int(baseline['episodes'])}, "
                     f"median p99 {ms(baseline['compute_p99_s_median'])} ms")
    others = ompl.iloc[1:]
    if len(others):
        parts.append("other OMPL configurations: " + "; ".join(f"{r['label']} {_rate_text(r)}"
                                                               for _, r in others.iterrows()))
    scales = sorted(mine["speed_scale"].astype(float).unique())
    if len(scales) > 1:
        per = summarise(episodes, ("preset", "policy", "speed_scale"), n_boot=n_boot, seed=seed)
        cells = []
        for scale in scales:
            at = per[per["speed_scale"] == scale]
            f = at[at["preset"] == preset]
            b = at[(at["preset"] == baseline["preset"]) & (at["policy"] == baseline["policy"])] \
                if baseline is not None else at.iloc[0:0]
            cells.append(f"x{scale:g} {int(f['reached'].sum())}/{int(f['episodes'].sum())}"
                         + (f" vs {int(b['reached'].sum())}/{int(b['episodes'].sum())}" if len(b) else ""))
        parts.append("reached per speed scale (fluid vs baseline): " + "; ".join(cells))
    latencies = sorted(mine["latency"].astype(str).unique())
    problems = sorted({f"{p}/{q}" for p, q in mine[["problem", "query"]].astype(str).to_numpy()})
    parts.append(f"{len(mine)} episodes of {preset} on {len(problems)} queries, latency {','.join(latencies)}, "
                 f"speed scales {','.join(f'{s:g}' for s in scales)}")
    if "none" in latencies:
        parts.append("latency none: commands act at once whatever their compute time, so success there does not "
                     "depend on it")
    verdict = dynamic_verdict((int(fluid["reached"]), int(fluid["episodes"])),
                              None if baseline is None else (int(baseline["reached"]), int(baseline["episodes"])),
                              real_time)
    counts = [int(fluid["episodes"])] + ([] if baseline is None else [int(baseline["episodes"])])
    headline = (f"reached {int(fluid['reached'])}/{int(fluid['episodes'])}"
                + ("" if baseline is None else f" vs {int(baseline['reached'])}/{int(baseline['episodes'])}")
                + f"; compute p99 <= dt in {real_time[0]}/{real_time[1]} episodes")
    return _row("dynamic", preset, verdict, "; ".join(parts), [] if baseline is None else [baseline["label"]],
                problems, counts=counts, minimum=min_evidence, headline=headline)
