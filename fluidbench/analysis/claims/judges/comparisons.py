"""The comparison claims' judges (registry.comparison_claim: a metric, a rival kind, a setup share): the
subject's valid runs against the strongest eligible baseline per query, tallied into a verdict, a summary and a
headline; smoothness (:func:`_smooth`) and time (:func:`_efficient`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from fluidbench.analysis.claims.baselines import _Ctx, _valid, strongest_baseline
from fluidbench.analysis.claims.judges.rows import _row, compare
from fluidbench.analysis.claims.registry import (
    CAVEATS,
    COMPARISONS,
    FAILS,
    HOLDS,
    MAX_DETAILS,
    NOT_MEASURED,
    Claim,
    Comparison,
    _kind_label,
)
from fluidbench.analysis.stats import Stat
from fluidbench.world.difficulty import TIERS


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
