"""The dynamic-environments claim's judge: closed-loop episodes of a subject preset against the strongest OMPL
(preset, policy) configuration, and the share of its episodes in real time (:func:`dynamic_verdict`,
:func:`_dynamic`)."""

from __future__ import annotations

from typing import Any

import pandas as pd

from fluidbench.analysis.claims.baselines import episode_kinds
from fluidbench.analysis.claims.judges.rows import _row
from fluidbench.analysis.claims.registry import (
    CAVEATS,
    DYNAMIC_REAL_TIME_FAILS,
    DYNAMIC_REAL_TIME_HOLDS,
    FAILS,
    HOLDS,
    NOT_MEASURED,
)
from fluidbench.analysis.stats import MIN_EVIDENCE, wilson_interval
from fluidbench.analysis.stats import number_text as _fmt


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
