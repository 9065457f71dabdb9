"""The paper's claims, checked against a run (issue 5): ``fluidbench claims DIR``.

:func:`claims_table` turns a run table (DESIGN §8) — and, for the last claim, a scaling run
(:mod:`fluidbench.scaling`) — into one row per (claim, fluid preset) with the measured evidence (medians with
seeded bootstrap 95 % intervals, rates with Wilson 95 % intervals, the planners and problems compared), the rule
applied and a verdict: ``holds``, ``holds with caveats``, ``does not hold`` or ``not measured`` (a needed input is
missing: no scaling run, no anytime planner in the run, too few runs). :func:`render_claims` prints it.

The claims (ACRA 2012, quoted in CLAIMS) and the rules, all in code below:

- **A difference counts only where the intervals separate**: planner A is faster / smoother than B on a query only
  when the 95 % bootstrap interval of A's median lies entirely below B's (:func:`compare`); overlapping intervals
  are "indistinguishable". A comparison needs at least ``min_runs`` (MIN_RUNS = 5) values on each side; fewer is
  "too few runs" and does not count.
- Comparisons are per (problem, query), the fluid preset against every sampling planner (``og.*``) of the run,
  split into first-solution planners (RRTConnect, PRM) and anytime planners (RRT*, PRM*, BIT*), since an anytime
  planner's time_s is its budget by construction: against anytime planners the time compared is their
  ``first_solution_s`` (planner-reported time to their first solution; PRM* does not report it, so it drops out).
- A comparison claim **holds** when the fluid preset is better in every comparison; **does not hold** when it is
  better in none, or worse in at least as many comparisons as it is better in; **holds with caveats** otherwise
  (better more often than worse, the rest indistinguishable). A query the fluid preset did not solve validly
  counts as a comparison it lost ("no fluid value"); one where the other planner has no value does not count.
- **Collision-free** (an absolute property, not a comparison): does not hold if one solved fluid path fails the
  harness's strict FCL re-check; holds with caveats if every solved path passes but some runs were not solved
  (the trajectories that exist are collision-free, but the planner does not always produce one); holds if
  every run solved and every path passed. The Wilson interval of the valid share is shown.
- **Computationally efficient**: speed is time_s over runs whose path is valid (DESIGN §7); the verdict is
  computed on time_s and again on time_s + recheck_s (the fluid planner validates nothing while it plans, the
  sampling planners check every edge: the strict re-check is the fluid path's price of certainty). Holding on
  time_s but not on time_s + recheck_s makes it "holds with caveats".
- **Natural, smooth motion**: "natural" is operationalised as smoothness — OMPL's PathGeometric::smoothness formula
  on the path resampled every 0.05 rad (the ``smoothness`` column; lower is smoother), over solved runs.
- **Real time**: REAL_TIME_S = 10 ms: a plan is real-time when it fits one cycle of a 100 Hz loop, the rate at
  which manipulator servo / reactive replanning loops typically run (e.g. MoveIt Servo's default 100 Hz); the paper
  gives no number. A query passes when the 95 % upper bound of the median of time_s + recheck_s (valid runs: a path
  that has been verified) is below it, and fails when the lower bound of the median of time_s alone is above it or
  there is no valid path. Holds when every query passes and no single run exceeded 10 ms; does not hold when no
  query passes on time_s alone, or some query fails and at least as many fail as pass; holds with caveats
  otherwise (e.g. below 10 ms only without the re-check, or single runs above it).
- **Cost proportional to the number of obstacles**: from the scaling run, the log-log slopes (bootstrap 95 %
  intervals) of the fluid preset's median time per query (solved runs) and per velocity evaluation
  (time_s / info.field_evals) against the number of obstacles N. Slope 1 = the paper's "proportional". Does not
  hold when either interval lies above 1 (super-linear); holds when the per-query interval contains 1 (the
  algorithm's cost is linear; a per-evaluation slope below 1 then means part of each evaluation's cost does not
  grow with N, e.g. the joint-limit models); holds with caveats otherwise (per-query slope below 1, or not measured because the preset
  solved too few scaling runs, with a per-evaluation slope not above 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.report import bootstrap_median_ci, wilson_interval

__all__ = [
    "CAVEATS",
    "CLAIMS",
    "FAILS",
    "HOLDS",
    "MIN_RUNS",
    "NOT_MEASURED",
    "REAL_TIME_S",
    "Stat",
    "claims_table",
    "classify_presets",
    "compare",
    "render_claims",
    "write_claims",
]

HOLDS = "holds"
CAVEATS = "holds with caveats"
FAILS = "does not hold"
NOT_MEASURED = "not measured"
VERDICTS = (HOLDS, CAVEATS, FAILS, NOT_MEASURED)

REAL_TIME_S = 0.010
"""Real-time threshold, s: one cycle of a 100 Hz loop (see the module docstring)."""
MIN_RUNS = 5
"""Values needed on each side of a comparison (fewer: the bootstrap interval of a median means little)."""
LINEAR_SLOPE = 1.0
"""The log-log slope of 'proportional to the number of obstacles'."""
MAX_DETAILS = 6
"""Per-query evidence is listed for at most this many (problem, query) groups; beyond, counts only."""

CLAIMS: dict[str, tuple[str, str]] = {
    # key: (claim as tested, the paper's words)
    "collision_free": ("collision-free paths",
                       "\"generating collision free trajectories for rigid link manipulators\" (Sec. 5)"),
    "smooth_first": ("natural, smooth motion: vs first-solution planners",
                     "\"a natural and continuous trajectory in C-space\" (Sec. 5)"),
    "smooth_anytime": ("natural, smooth motion: vs anytime planners",
                       "\"a natural and continuous trajectory in C-space\" (Sec. 5)"),
    "efficient_first": ("computationally efficient: vs first-solution planners",
                        "\"preserves the high computational efficiency of fluid motion planning\" (Sec. 5)"),
    "efficient_anytime": ("computationally efficient: vs anytime planners (their time to first solution)",
                          "\"preserves the high computational efficiency of fluid motion planning\" (Sec. 5)"),
    "real_time": ("suitable for real time",
                  "\"designed to be computationally efficient for real-time implementation\" (Abstract)"),
    "scaling": ("cost proportional to the number of obstacles",
                "\"the computational cost of the algorithm is proportional to the number of obstacles\" (Sec. 5)"),
}

RULES: dict[str, str] = {
    "collision_free": "does not hold if any solved path fails the strict FCL re-check; caveats if some runs are "
                      "unsolved; holds if all runs solved and all paths pass",
    "smooth_first": "smoothness (OMPL's formula on the path resampled every 0.05 rad, lower = smoother; solved "
                    "runs) per query; smoother = the 95 % bootstrap intervals of the medians separate; holds if "
                    "smoother in every comparison, does not hold if in none or rougher at least as often",
    "smooth_anytime": "as above, against RRT*/PRM*/BIT*-like planners that run to the budget",
    "efficient_first": "median time_s of valid runs per query, intervals must separate; holds if faster in every "
                       "comparison, does not hold if in none or slower at least as often; caveat if it holds on "
                       "time_s but not on time_s + recheck_s",
    "efficient_anytime": "fluid time_s vs the anytime planner's first_solution_s (valid runs), and both "
                         "+ recheck_s; intervals must separate",
    "real_time": "per query: passes if the 95 % upper bound of median(time_s + recheck_s) < 10 ms (100 Hz), fails "
                 "if the lower bound of median(time_s) > 10 ms or no valid path; holds if every query passes and no "
                 "run exceeds 10 ms; does not hold if none passes on time_s alone, or some fail and fails >= passes",
    "scaling": "log-log slopes vs N (bootstrap 95 %) of time per query and per velocity evaluation: either above 1 "
               "= super-linear (does not hold); per query containing 1 = linear (holds); otherwise caveats",
}

COLUMNS = ("claim", "preset", "verdict", "evidence", "compared", "problems", "rule", "paper", "key")


# --------------------------------------------------------------------------------------------- statistics
@dataclass(frozen=True)
class Stat:
    """A median with its bootstrap 95 % interval over n finite values (NaN when n == 0)."""

    median: float
    lo: float
    hi: float
    n: int

    @classmethod
    def of(cls, values: Any, n_boot: int = 2000, seed: int = 0) -> Stat:
        x = pd.to_numeric(pd.Series(values, dtype=object) if not isinstance(values, pd.Series) else values,
                          errors="coerce").to_numpy(dtype=float, na_value=np.nan)
        x = x[np.isfinite(x)]
        if len(x) == 0:
            return cls(math.nan, math.nan, math.nan, 0)
        lo, hi = bootstrap_median_ci(x, n_boot=n_boot, seed=seed)
        return cls(float(np.median(x)), lo, hi, len(x))

    def text(self, scale: float = 1.0, unit: str = "") -> str:
        if self.n == 0:
            return "-"
        f = _fmt
        return f"{f(self.median * scale)} [{f(self.lo * scale)}, {f(self.hi * scale)}]{unit}"


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 100:
        return f"{v:.0f}"
    if a >= 1e-3:
        return f"{v:.3g}"
    return f"{v:.2e}"


def compare(a: Stat, b: Stat, min_runs: int = MIN_RUNS) -> str:
    """'lower' if a's interval lies entirely below b's, 'higher' if entirely above, 'same' if they overlap,
    'few' if either side has fewer than min_runs values."""
    if a.n < min_runs or b.n < min_runs:
        return "few"
    if a.hi < b.lo:
        return "lower"
    if a.lo > b.hi:
        return "higher"
    return "same"


# --------------------------------------------------------------------------------------------- inputs
def _load(source: str | Path | pd.DataFrame) -> pd.DataFrame:
    if isinstance(source, pd.DataFrame):
        return source
    path = Path(source)
    file = path / "runs.parquet" if path.is_dir() else path
    if not file.is_file():
        raise FileNotFoundError(f"{file}: no run table (run a suite first)")
    return pd.read_parquet(file) if file.suffix == ".parquet" else pd.read_csv(file)


def _flag(series: pd.Series) -> np.ndarray:
    return series.astype("boolean").fillna(False).to_numpy(dtype=bool)


def classify_presets(runs: pd.DataFrame) -> dict[str, str]:
    """preset -> 'fluid' (planner fluidbench.fluid:*), 'first' (an og.* planner that stops at its first solution),
    'anytime' (an og.* planner that runs to the budget) or 'other'.

    Anytime-ness comes from the preset file (planners/NAME.toml, ``anytime``) when one with the same algorithm
    exists; otherwise from the runs: solved runs whose median time_s is >= 90 % of budget_s ran to the budget.
    """
    from fluidbench.registry import available_presets, load_preset

    try:
        files = available_presets()
    except OSError:
        files = {}
    out: dict[str, str] = {}
    for preset, group in runs.groupby("preset", sort=True):
        planner = str(group["planner"].dropna().iloc[0]) if group["planner"].notna().any() else ""
        if planner.startswith("fluidbench.fluid"):
            out[str(preset)] = "fluid"
            continue
        if not planner.startswith("og."):
            out[str(preset)] = "other"
            continue
        anytime = None
        if str(preset) in files:
            try:
                p = load_preset(files[str(preset)])
                if p.algorithm == planner:
                    anytime = p.anytime
            except Exception:  # noqa: BLE001 - a broken preset file must not hide the run's own evidence
                anytime = None
        if anytime is None:
            solved = group[_flag(group["solved"])]
            ratio = (solved["time_s"] / solved["budget_s"]).median() if len(solved) and "budget_s" in solved else 0.0
            anytime = bool(ratio >= 0.9)
        out[str(preset)] = "anytime" if anytime else "first"
    return out


@dataclass
class _Ctx:
    runs: pd.DataFrame
    kinds: dict[str, str]
    n_boot: int
    seed: int
    min_runs: int

    def stat(self, values: Any) -> Stat:
        return Stat.of(values, self.n_boot, self.seed)

    def groups(self) -> list[tuple[str, str]]:
        keys = self.runs[["problem", "query"]].drop_duplicates().astype(str)
        return sorted(map(tuple, keys.to_numpy().tolist()))

    def of(self, preset: str, problem: str, query: str) -> pd.DataFrame:
        r = self.runs
        return r[(r["preset"] == preset) & (r["problem"] == problem) & (r["query"] == query)]


def _valid(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[_flag(frame["solved"]) & _flag(frame["valid"])]


def _solved(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[_flag(frame["solved"])]


# --------------------------------------------------------------------------------------------- rows
def _row(key: str, preset: str, verdict: str, evidence: str, compared: Sequence[str] = (),
         problems: Sequence[str] = ()) -> dict[str, Any]:
    claim, paper = CLAIMS[key]
    return {"claim": claim, "preset": preset, "verdict": verdict, "evidence": evidence,
            "compared": ", ".join(compared), "problems": ", ".join(problems), "rule": RULES[key], "paper": paper,
            "key": key}


def _collision_free(ctx: _Ctx, preset: str) -> dict[str, Any]:
    runs = ctx.runs[ctx.runs["preset"] == preset]
    solved = _flag(runs["solved"])
    valid = solved & _flag(runs["valid"])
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
        k = int(_flag(g["solved"]).sum())
        if k < len(g):
            why = g.loc[~_flag(g["solved"]), "message"].dropna().astype(str)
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
        os_, ov = int(_flag(others["solved"]).sum()), int((_flag(others["solved"]) & _flag(others["valid"])).sum())
        parts.append(f"sampling planners for reference: {ov}/{os_} solved paths pass")
    verdict = FAILS if v < s else (CAVEATS if s < n else HOLDS)
    return _row("collision_free", preset, verdict, "; ".join(parts), problems=problems)


@dataclass(frozen=True)
class _Cmp:
    problem: str
    query: str
    other: str
    mine: Stat
    theirs: Stat
    outcome: str  # better / worse / same / few / no_mine / no_theirs


def _comparisons(ctx: _Ctx, preset: str, others: Sequence[str], mine: Callable[[pd.DataFrame], Any],
                 theirs: Callable[[pd.DataFrame], Any]) -> list[_Cmp]:
    out = []
    for problem, query in ctx.groups():
        m_runs = ctx.of(preset, problem, query)
        if m_runs.empty:
            continue
        m = ctx.stat(mine(m_runs))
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
                    compare(m, o, ctx.min_runs)]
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


_COMMON = {"no_mine": "no fluid value", "no_theirs": "no value", "few": "too few runs"}
_WORDS = {"smooth": {"better": "smoother", "worse": "rougher", "same": "indistinguishable", **_COMMON},
          "time": {"better": "faster", "worse": "slower", "same": "indistinguishable", **_COMMON}}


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
            inner = ", ".join(f"{c.other} {c.theirs.text(scale)} ({words[c.outcome]})" for c in here)
            mine = f"{here[0].mine.text(scale)}{unit}" if here[0].mine.n else "no valid path"
            parts.append(f"{problem}/{query}: {preset} {mine} vs {inner}")
    return parts


def _smooth(ctx: _Ctx, preset: str, kind: str) -> dict[str, Any]:
    key = "smooth_first" if kind == "first" else "smooth_anytime"
    others = sorted(p for p, k in ctx.kinds.items() if k == kind)
    label = "first-solution" if kind == "first" else "anytime"
    if not others:
        return _row(key, preset, NOT_MEASURED, f"no {label} sampling planner in the run")
    pick = lambda f: _solved(f)["smoothness"]
    cmps = _comparisons(ctx, preset, others, pick, pick)
    verdict = _verdict(cmps)
    parts = _summary(cmps, preset, _WORDS["smooth"], 1.0, "")
    if verdict == NOT_MEASURED:
        parts.insert(0, f"no comparison with >= {ctx.min_runs} solved runs on both sides")
    return _row(key, preset, verdict, "; ".join(parts), others, sorted({f"{c.problem}/{c.query}" for c in cmps}))


def _efficient(ctx: _Ctx, preset: str, kind: str) -> dict[str, Any]:
    key = "efficient_first" if kind == "first" else "efficient_anytime"
    others = sorted(p for p, k in ctx.kinds.items() if k == kind)
    label = "first-solution" if kind == "first" else "anytime"
    if not others:
        return _row(key, preset, NOT_MEASURED, f"no {label} sampling planner in the run")
    theirs_col = "time_s" if kind == "first" else "first_solution_s"
    mine = lambda f: _valid(f)["time_s"]
    theirs = lambda f: _valid(f)[theirs_col]
    mine_v = lambda f: _valid(f)["time_s"] + _valid(f)["recheck_s"]
    theirs_v = lambda f: _valid(f)[theirs_col] + _valid(f)["recheck_s"]
    plain = _comparisons(ctx, preset, others, mine, theirs)
    verified = _comparisons(ctx, preset, others, mine_v, theirs_v)
    v_plain, v_verified = _verdict(plain), _verdict(verified)
    if v_plain == HOLDS and v_verified != HOLDS:
        verdict = CAVEATS
    else:
        verdict = v_plain
    what = "time_s" if kind == "first" else f"{preset} time_s vs their first_solution_s"
    parts = [f"on {what}: {v_plain}: " + "; ".join(_summary(plain, preset, _WORDS["time"], 1e3, " ms")),
             f"on + recheck_s: {v_verified}: "
             + "; ".join(_summary(verified, preset, _WORDS["time"], 1e3, " ms", details=False))]
    if v_plain == NOT_MEASURED:
        parts.insert(0, f"no comparison with >= {ctx.min_runs} valid runs on both sides")
    return _row(key, preset, verdict, " | ".join(parts), others, sorted({f"{c.problem}/{c.query}" for c in plain}))


def _real_time(ctx: _Ctx, preset: str, threshold_s: float) -> dict[str, Any]:
    runs = ctx.runs[ctx.runs["preset"] == preset]
    details, plan_pass, verified_pass, measured, total, over, failed = [], 0, 0, 0, 0, 0, 0
    worst = math.nan
    for (problem, query), g in runs.groupby(["problem", "query"], sort=True):
        total += 1
        v = _valid(g)
        if v.empty:
            details.append(f"{problem}/{query}: no valid path")
            failed += 1
            continue
        measured += 1
        plan = ctx.stat(v["time_s"])
        verified = ctx.stat(v["time_s"] + v["recheck_s"])
        top = float(np.nanmax((v["time_s"] + v["recheck_s"]).to_numpy(dtype=float)))
        worst = top if not np.isfinite(worst) else max(worst, top)
        over += int(((v["time_s"] + v["recheck_s"]) > threshold_s).sum())
        plan_pass += int(plan.n >= 1 and plan.hi < threshold_s)
        verified_pass += int(verified.n >= 1 and verified.hi < threshold_s)
        failed += int(plan.n >= 1 and plan.lo > threshold_s)
        details.append(f"{problem}/{query}: time_s {plan.text(1e3)} ms, + recheck_s {verified.text(1e3)} ms "
                       f"(max {_fmt(top * 1e3)} ms)")
    if measured == 0:
        return _row("real_time", preset, NOT_MEASURED, "no valid path to time" if total else "preset not in the run")
    if verified_pass == total and over == 0:
        verdict = HOLDS
    elif plan_pass == 0 or (failed > 0 and failed >= verified_pass):
        verdict = FAILS
    else:
        verdict = CAVEATS
    ms = threshold_s * 1e3
    head = [f"{verified_pass}/{total} queries below {ms:g} ms with the re-check, {plan_pass}/{total} without "
            f"(95 % upper bound of the median), {failed}/{total} above it or without a valid path; {over} valid "
            f"runs above {ms:g} ms; worst {_fmt(worst * 1e3)} ms"]
    shown = details if len(details) <= MAX_DETAILS else details[:MAX_DETAILS] + ["..."]
    problems = sorted(f"{p}/{q}" for p, q in runs[["problem", "query"]].drop_duplicates().astype(str).to_numpy())
    return _row("real_time", preset, verdict, "; ".join(head + shown), problems=problems)


def _scaling_frame(scaling: Any, n_boot: int, seed: int) -> pd.DataFrame | None:
    from fluidbench.scaling import scaling_runs, scaling_table

    if scaling is None:
        return None
    if isinstance(scaling, pd.DataFrame):
        if "eval_s_slope" in scaling.columns:
            return scaling
        return scaling_table(scaling_runs(scaling), n_boot=n_boot, seed=seed)
    return scaling_table(scaling_runs(Path(scaling)), n_boot=n_boot, seed=seed)


def _contains(lo: float, hi: float, x: float) -> bool:
    return lo <= x <= hi


def _scaling(table: pd.DataFrame | None, preset: str) -> dict[str, Any]:
    if table is None:
        return _row("scaling", preset, NOT_MEASURED, "no scaling run given (fluidbench.scaling.run_scaling)")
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
    for metric, what in (("eval_s", "per evaluation"), ("time_s", "per query")):
        col = f"{metric}_tail_slope"
        if col in mine and np.isfinite(mine[col].iloc[0]):
            parts.append(f"{what} over N >= 8 only: slope {mine[col].iloc[0]:.2f} [{mine[col + '_lo'].iloc[0]:.2f}, "
                         f"{mine[col + '_hi'].iloc[0]:.2f}]")
    if per_query:
        parts.insert(1, f"per query (solved runs): slope {t:.2f} [{t_lo:.2f}, {t_hi:.2f}]")
    else:
        parts.append("per query: not measured (no solved runs at two or more N)")
    solved = f"{int(mine['solved'].sum())}/{int(mine['runs'].sum())}"
    parts.append(f"{preset} solved {solved} scaling runs")
    compared = []
    for other, g in table[table["preset"] != preset].groupby("preset", sort=True):
        if str(other).startswith("fluid") or not np.isfinite(g["time_s_slope"].iloc[0]):
            continue
        compared.append(str(other))
        parts.append(f"{other} per query: slope {g['time_s_slope'].iloc[0]:.2f} [{g['time_s_slope_lo'].iloc[0]:.2f}, "
                     f"{g['time_s_slope_hi'].iloc[0]:.2f}]")
    evals = mine["field_evals_median"].to_numpy(dtype=float)
    if np.isfinite(evals[[0, -1]]).all():
        parts.append(f"field evaluations per query {_fmt(evals[0])} -> {_fmt(evals[-1])}")
    if e_lo > LINEAR_SLOPE or (per_query and t_lo > LINEAR_SLOPE):
        verdict = FAILS
        parts.insert(0, "grows faster than linearly" + (" per evaluation" if e_lo > LINEAR_SLOPE else " per query"))
    elif per_query and _contains(t_lo, t_hi, LINEAR_SLOPE):
        verdict = HOLDS
        if e_hi < LINEAR_SLOPE:
            parts.insert(0, "linear per query; per evaluation sub-linear in N (part of the cost does not grow with N: "
                            "joint-limit models, per-solve overhead; the number of evaluations grows instead)")
    else:
        verdict = CAVEATS
        if not per_query:
            parts.insert(0, "per query not measured; per evaluation "
                         + ("sub-linear (fixed costs per solve dominate)" if e_hi < LINEAR_SLOPE else "linear"))
        else:
            parts.insert(0, "grows slower than linearly per query over this range")
    problems = sorted(f"scaling_walls_{int(c):03d}" for c in mine["obstacles"])
    return _row("scaling", preset, verdict, "; ".join(parts), compared, problems)


# --------------------------------------------------------------------------------------------- the table
def claims_table(source: str | Path | pd.DataFrame, scaling: str | Path | pd.DataFrame | None = None, *,
                 fluid_presets: Sequence[str] | None = None, n_boot: int = 2000, seed: int = 0,
                 real_time_s: float = REAL_TIME_S, min_runs: int = MIN_RUNS) -> pd.DataFrame:
    """The claims table of a run: one row per (claim, fluid preset), columns COLUMNS.

    source: a result folder (DIR/runs.parquet), a runs.parquet/.csv file or the run DataFrame (DESIGN §8 columns).
    scaling: the scaling run (its folder, its run table, or the :func:`fluidbench.scaling.scaling_table`), or None
    (the last claim is then "not measured"). fluid_presets: the presets judged (default: every preset whose
    planner is fluidbench.fluid:*). Queries labelled unsolvable are left out. Bootstrap intervals are seeded
    (n_boot, seed), so the same input gives the same table.
    """
    runs = _load(source)
    if "solvable" in runs:
        runs = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    for col in ("problem", "query", "preset"):
        runs = runs.assign(**{col: runs[col].astype(str)})
    kinds = classify_presets(runs) if len(runs) else {}
    chosen = list(fluid_presets) if fluid_presets is not None else sorted(p for p, k in kinds.items() if k == "fluid")
    ctx = _Ctx(runs, kinds, n_boot, seed, min_runs)
    table = _scaling_frame(scaling, n_boot, seed)
    rows = []
    if not chosen:
        for key in CLAIMS:
            rows.append(_row(key, "-", NOT_MEASURED, "no fluid preset in the run"))
    for preset in chosen:
        if preset not in kinds:
            for key in CLAIMS:
                if key != "scaling":
                    rows.append(_row(key, preset, NOT_MEASURED, f"{preset} is not in the run"))
            rows.append(_scaling(table, preset))
            continue
        rows += [_collision_free(ctx, preset), _smooth(ctx, preset, "first"), _smooth(ctx, preset, "anytime"),
                 _efficient(ctx, preset, "first"), _efficient(ctx, preset, "anytime"),
                 _real_time(ctx, preset, real_time_s), _scaling(table, preset)]
    order = {k: i for i, k in enumerate(CLAIMS)}
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    frame["_o"] = frame["key"].map(order)
    return frame.sort_values(["_o", "preset"], kind="stable").drop(columns="_o").reset_index(drop=True)


# --------------------------------------------------------------------------------------------- rendering
def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_claims(table: pd.DataFrame, fmt: str = "md") -> str:
    """The claims table as text. md: a pipe table (claim, preset, verdict, evidence) followed by the rules and the
    paper's words per claim; latex: a booktabs longtable-free tabular with wrapped columns (needs booktabs); csv:
    every column."""
    if fmt == "csv":
        return table.to_csv(index=False)
    if fmt == "md":
        lines = ["| claim | preset | verdict | evidence |", "|:--|:--|:--|:--|"]
        for _, r in table.iterrows():
            verdict = f"**{r['verdict']}**"
            lines.append(f"| {_md_cell(r['claim'])} | {_md_cell(r['preset'])} | {verdict} | {_md_cell(r['evidence'])} |")
        lines += ["", "Rules (fluidbench/claims.py; a difference counts only where the 95 % intervals separate):", ""]
        seen = set()
        for _, r in table.iterrows():
            if r["key"] in seen:
                continue
            seen.add(r["key"])
            lines.append(f"- **{r['claim']}** — the paper: {r['paper']}. Rule: {r['rule']}.")
        return "\n".join(lines)
    if fmt == "latex":
        from fluidbench.report import latex_escape

        lines = [r"\begin{tabular}{p{3.2cm}p{1.8cm}p{2.2cm}p{8.5cm}}", r"\toprule",
                 r"claim & preset & verdict & evidence \\", r"\midrule"]
        for _, r in table.iterrows():
            lines.append(" & ".join(latex_escape(str(r[c])) for c in ("claim", "preset", "verdict", "evidence"))
                         + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    raise ValueError(f"unknown format {fmt!r}; use md, latex or csv")


def write_claims(result_dir: str | Path, scaling: str | Path | pd.DataFrame | None = None, fmt: str = "md",
                 **options: Any) -> str:
    """claims_table of DIR rendered in fmt; md is also written to DIR/claims.md (csv to DIR/claims.csv)."""
    result_dir = Path(result_dir)
    table = claims_table(result_dir, scaling, **options)
    text = render_claims(table, fmt)
    if fmt == "md":
        header = ("# The paper's claims, measured\n\nFrom the run in this folder"
                  + (f" and the scaling run {scaling}" if isinstance(scaling, (str, Path)) else "")
                  + ". Verdicts: holds / holds with caveats / does not hold / not measured.\n\n")
        (result_dir / "claims.md").write_text(header + text + "\n", encoding="utf-8")
        table.to_csv(result_dir / "claims.csv", index=False)
    return text
