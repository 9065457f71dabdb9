"""The judges' shared parts: the comparison of two medians (:func:`compare`), one claims row with the
minimum-evidence rule applied (:func:`_row`), and a fluid preset's configurations judged as one row."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import pandas as pd

from fluidbench.analysis.claims.baselines import _Ctx, strongest_fluid
from fluidbench.analysis.claims.registry import CAVEATS, CLAIMS, FAILS, HOLDS, MIN_RATIO, MIN_RUNS, NOT_MEASURED, RULES
from fluidbench.analysis.stats import EVIDENCE_RULE, MIN_EVIDENCE, Stat, evidence_verdict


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
