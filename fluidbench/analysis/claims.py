"""The paper's claims, checked against a run: ``fluidbench claims DIR`` (docs/cli.md, "fluidbench claims").

:func:`claims_table` turns a run table (docs/results.md columns) — and, for the last claims, a scaling run
(:mod:`fluidbench.studies.scaling`) and a dynamic folder — into one row per (claim, subject preset) with the measured
evidence (medians with seeded bootstrap 95 % intervals, rates with Wilson 95 % intervals, the baseline it was judged
against), the rule applied and a verdict: ``holds``, ``holds with caveats``, ``does not hold``, ``not measured`` (a
needed input is missing) or ``inconclusive (n = K)`` (too few runs). :func:`render_claims` prints it.

Who is judged: every preset whose role is ``subject`` (:func:`preset_roles`; docs/planners.md, "Roles"), against the
strongest ``baseline`` of each kind (:func:`strongest_baseline`); a subject's resolution variants NAME@RES are its
configurations (:func:`strongest_fluid`).

The claims are data: :data:`CLAIM_REGISTRY` holds one :class:`Claim` per claim (key, words, the paper's words, rule
text); the comparison claims are generated from (metric, rival kind, setup share) by :func:`comparison_claim`, their
rule texts rendered from the same fields. The rules' texts — those and :data:`GENERAL_RULES` — are printed from that
one source by :func:`rules_markdown` (``fluidbench claims --rules``, ``--help``, docs/cli.md and the claims output);
why each rule is what it is: docs/design.md, "Verdicts".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.stats import (
    CENSORED_RULE,
    EVIDENCE_RULE,
    MIN_EVIDENCE,
    VALID_TIME_RULE,
    Stat,
    evidence_verdict,
    flag,
    valid_mask,
    wilson_interval,
)
from fluidbench.analysis.stats import number_text as _fmt
from fluidbench.bench.metrics import SMOOTHNESS_FLOOR
from fluidbench.bench.results import read_table

__all__ = [
    "CAVEATS",
    "CLAIMS",
    "CLAIM_REGISTRY",
    "COMPARISONS",
    "Claim",
    "DYNAMIC_REAL_TIME_FAILS",
    "DYNAMIC_REAL_TIME_HOLDS",
    "FAILS",
    "HOLDS",
    "MIN_RUNS",
    "NOT_MEASURED",
    "REAL_TIME_S",
    "Stat",
    "claims_table",
    "classify_presets",
    "compare",
    "compare_verdicts",
    "comparison_claim",
    "dynamic_claims_table",
    "dynamic_verdict",
    "episode_kinds",
    "preset_roles",
    "render_claims",
    "rules_markdown",
    "write_claims",
]

HOLDS = "holds"
CAVEATS = "holds with caveats"
FAILS = "does not hold"
NOT_MEASURED = "not measured"

REAL_TIME_S = 0.010
"""Real-time threshold, s: one cycle of a 100 Hz loop (see the module docstring)."""
MIN_RUNS = 5
"""Values needed on each side of a comparison (fewer: the bootstrap interval of a median means little)."""
MIN_RATIO = 1.1
"""Effect size: a difference counts only when the larger median is at least this many times the smaller one."""
TIME_FLOOR_S = 1e-6
"""Times below 1 us are not told apart when a baseline is scored (perf_counter around a Python call)."""
SETUP_QUERIES = (10, 1)
"""Queries per scene over which setup_s is shared in the setup-counted efficiency claims."""
DYNAMIC_REAL_TIME_HOLDS = 0.95
"""Dynamic claim: "holds" needs the Wilson lower bound of the share of real-time episodes (compute p99 <= dt) here."""
DYNAMIC_REAL_TIME_FAILS = 0.5
"""Dynamic claim: with the share's Wilson upper bound below this the claim does not hold."""
LINEAR_SLOPE = 1.0
"""The log-log slope of 'proportional to the number of obstacles'."""
MAX_DETAILS = 6
"""Per-query evidence is listed for at most this many (problem, query) groups; beyond, counts only."""

@dataclass(frozen=True)
class Claim:
    """One claim of the paper as tested: ``key`` (the ``key`` column), ``claim`` (as tested), ``paper`` (the paper's
    words), ``rule`` (the rule applied, in words). A *comparison claim* also has ``metric`` (COMPARISONS: what is
    compared), ``rival`` (the baseline kind: "first" or "anytime") and ``setup_share`` (setup_s shared by that many
    queries per scene; None: planning time only); its texts are rendered from those fields (:func:`comparison_claim`)."""

    key: str
    claim: str
    paper: str
    rule: str
    metric: str | None = None
    rival: str | None = None
    setup_share: int | None = None


@dataclass(frozen=True)
class Comparison:
    """How a comparison claim of one metric reads and is judged: the key's stem ("smooth" -> smooth_first, ...), the
    claim's words and the paper's, the per-query outcome words, the floor below which medians tie (and the lowest
    value a baseline's score takes), and the evidence's display scale and unit."""

    stem: str
    claim: str
    paper: str
    words: dict[str, str]
    floor: float
    scale: float
    unit: str


_AGAINST = ("against the strongest baseline of its kind (best on the metric among the configurations, over "
            "checkers and resolutions, whose valid rate is not below the fluid preset's with separated Wilson 95 % "
            "intervals); per query a difference needs "
            "separated 95 % bootstrap intervals of the medians and a >= 10 % ratio of medians; holds if better on "
            "every query, does not hold if better on none or worse at least as often")
_COMMON = {"no_mine": "no fluid value", "no_theirs": "no value", "few": "too few runs"}
COMPARISONS: dict[str, Comparison] = {
    "smoothness": Comparison("smooth", "natural, smooth motion", "\"a natural and continuous trajectory in C-space\" "
                             "(Sec. 5)", {"better": "smoother", "worse": "rougher", "same": "indistinguishable",
                                          **_COMMON}, SMOOTHNESS_FLOOR, 1.0, ""),
    "time_s": Comparison("efficient", "computationally efficient", "\"preserves the high computational efficiency "
                         "of fluid motion planning\" (Sec. 5)", {"better": "faster", "worse": "slower",
                                                                 "same": "indistinguishable", **_COMMON},
                         TIME_FLOOR_S, 1e3, " ms"),
}
"""metric -> how its comparison claims read and are judged (smoothness: the ``smoothness`` column of valid runs;
time_s: time_s of valid runs, the anytime rival's first_solution_s)."""
RIVALS = ("first", "anytime")
"""The baseline kinds a comparison claim is judged against: first-solution planners, anytime planners."""


def _comparison_rule(metric: str, rival: str, share: int | None) -> str:
    """The rule text of a comparison claim, from its fields ("as above" after the claim it follows)."""
    if metric == "smoothness":
        return (f"smoothness (OMPL's formula on the path resampled every 0.05 rad, lower = smoother; valid runs; "
                f"differences <= {SMOOTHNESS_FLOOR:g} do not count) " + _AGAINST if rival == "first"
                else "as above, against planners that run to the budget")
    setup = "" if share is None else (" + setup_s" if share == 1 else f" + setup_s / {share}")
    if rival == "first":
        return ("median time_s of valid runs " + _AGAINST + "; caveat if it holds on time_s but not on "
                "time_s + recheck_s" if share is None else f"time_s{setup} of valid runs, on both sides, " + _AGAINST)
    return ("fluid time_s vs the anytime planner's first_solution_s (valid runs) " + _AGAINST if share is None
            else f"as above,{setup} on both sides")


def comparison_claim(metric: str, rival: str, share: int | None = None) -> Claim:
    """The comparison claim of ``metric`` (COMPARISONS) against the strongest ``rival`` (RIVALS) baseline, setup_s
    shared by ``share`` queries per scene (None: planning time only), its key and texts rendered from the fields."""
    c = COMPARISONS[metric]
    versus = f"vs {_kind_label(rival)} planners"
    if share is None:
        detail = "" if metric != "time_s" else (" (planning time)" if rival == "first"
                                                else " (their time to first solution)")
    else:
        detail = ", setup per query" if share == 1 else f", setup shared by {share} queries"
    key = f"{c.stem}_{rival}" + ("" if share is None else f"_setup{share}")
    return Claim(key, f"{c.claim}: {versus}{detail}", c.paper, _comparison_rule(metric, rival, share), metric,
                 rival, share)


def _kind_label(kind: str) -> str:
    return "first-solution" if kind == "first" else "anytime"


CLAIM_REGISTRY: tuple[Claim, ...] = (
    Claim("collision_free",
          "collision-free paths",
          "\"generating collision free trajectories for rigid link manipulators\" (Sec. 5)",
          "does not hold if any solved path fails the strict FCL re-check; caveats if some runs are unsolved; holds"
          " if all runs solved and all paths pass"),
    *(comparison_claim("smoothness", rival) for rival in RIVALS),
    *(comparison_claim("time_s", rival, share) for rival in RIVALS for share in (None, *SETUP_QUERIES)),
    Claim("real_time",
          "suitable for real time",
          "\"designed to be computationally efficient for real-time implementation\" (Abstract)",
          "per query, on the 95 % bootstrap interval of the median vs 10 ms (100 Hz): holds if every query's upper "
          "bound of time_s + recheck_s, and of time_s + recheck_s + setup_s, is below; does not hold if no query's "
          "upper bound of time_s is below, or queries above (lower bound of time_s, or no valid path) are at least "
          "as many; caveats otherwise; medians only, never a single run"),
    Claim("dynamic",
          "dynamic environments",
          "\"designed to be computationally efficient for real-time implementation and dynamic environments\" "
          "(Abstract)",
          "closed-loop episodes (fluidbench dynamic): the fluid preset's success rate (reached / episodes, Wilson "
          "95 %) against the strongest OMPL (preset, policy) configuration of the same folder (the highest success "
          "rate; ties: fewer collisions, then name); a difference needs separated intervals; real time = share of "
          "the fluid episodes whose compute p99 <= the control period dt (Wilson 95 %); holds if not "
          "separated-worse and the share's lower bound is >= 95 %; does not hold if separated-worse or its upper "
          "bound is < 50 %; caveats otherwise; not measured without episodes or without an OMPL configuration"),
    Claim("scaling",
          "cost proportional to the number of obstacles",
          "\"the computational cost of the algorithm is proportional to the number of obstacles\" (Sec. 5)",
          "log-log slopes vs N (bootstrap 95 %) of time per query and per velocity evaluation, over all N and over "
          "N >= 8: any interval above 1 = super-linear (does not hold); the per-query interval over N >= 8 (else "
          "over all N) containing 1 = linear (holds); otherwise caveats"),
)
"""Every claim, in table order: the absolute claims and the comparison claims generated from (metric, rival kind,
setup share)."""
CLAIMS: dict[str, tuple[str, str]] = {c.key: (c.claim, c.paper) for c in CLAIM_REGISTRY}
"""key -> (claim as tested, the paper's words), from CLAIM_REGISTRY."""
RULES: dict[str, str] = {c.key: c.rule for c in CLAIM_REGISTRY}
"""key -> the rule text, from CLAIM_REGISTRY."""

COLUMNS = ("claim", "preset", "verdict", "evidence", "compared", "problems", "rule", "paper", "key", "headline")
GENERAL_RULES: tuple[tuple[str, str], ...] = (
    ("evidence", EVIDENCE_RULE),
    ("times", VALID_TIME_RULE),
    ("time to valid", CENSORED_RULE),
    ("configurations", "a fluid preset's resolution variants NAME@RES in the run are its configurations, as a "
                       "baseline's checkers and resolutions are: each comparison claim and the real-time claim judge "
                       "its strongest one by the baseline's rule (best on the claim's metric among those whose valid "
                       "rate is not below the most valid one's, separated Wilson 95 % intervals), the collision-free "
                       "claim every one; the evidence names the configuration and the baseline"),
    ("differences", f"a difference needs separated 95 % intervals and a >= {round((MIN_RATIO - 1) * 100)} % ratio of "
                    f"medians, and at least {MIN_RUNS} valid values on each side of a query (fewer: that query is "
                    "not counted)"),
)
"""The rules every claim follows, (name, text): printed by ``claims`` output, ``claims --help`` and docs/cli.md."""


def rules_markdown() -> str:
    """Every rule as a markdown list: the general rules, then one item per claim (its RULES text). The one source of
    the rule texts in the claims output, ``fluidbench claims --help`` and docs/cli.md (tests/test_docs.py)."""
    lines = [f"- **{name}**: {text}." for name, text in GENERAL_RULES]
    lines += [f"- **{c.claim}**: {c.rule}." for c in CLAIM_REGISTRY]
    return "\n".join(lines)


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


# --------------------------------------------------------------------------------------------- inputs
def _load(source: str | Path | pd.DataFrame) -> pd.DataFrame:
    return read_table(source, "runs.parquet", "no run table (run a suite first)")


def _preset_files(preset: str, presets_meta: dict[str, Any] | None) -> list[Path]:
    """The preset files that may describe a preset column value: the one the result folder's meta.json names for
    it, then planners/BASE.toml of its base name (a resolution variant NAME@RES is NAME's)."""
    from fluidbench.planning.registry import available_presets, split_variant

    files = []
    entry = (presets_meta or {}).get(preset) or {}
    if isinstance(entry, dict) and entry.get("file"):
        files.append(Path(entry["file"]))
    try:
        known = available_presets()
    except OSError:
        known = {}
    base = split_variant(preset)[0]
    if base in known:
        files.append(known[base])
    return files


def preset_roles(runs: pd.DataFrame, presets_meta: dict[str, Any] | None = None) -> dict[str, str]:
    """preset -> role (subject, baseline or reference: docs/planners.md) for every preset of a run or episodes
    table: the ``role`` of its preset file (the one the folder's meta.json ``presets`` names, else planners/NAME.toml)
    when that file's algorithm is the run's ``planner``; otherwise by the algorithm (og.* baseline, a Python class
    subject). Old module paths (fluidbench.fluid:FluidPlanner) count as today's."""
    from fluidbench.planning.registry import PresetError, current_impl, default_role, preset_role

    out: dict[str, str] = {}
    for preset, group in runs.groupby(runs["preset"].astype(str), sort=True):
        known = "planner" in group and group["planner"].notna().any()
        planner = current_impl(str(group["planner"].dropna().iloc[0])) if known else ""
        role = default_role(planner) if planner else "reference"
        for path in _preset_files(str(preset), presets_meta):
            try:
                algorithm, file_role = preset_role(path)
            except PresetError:  # a moved or broken preset file must not hide the run's own evidence
                continue
            if algorithm == planner or not planner:
                role = file_role
                break
        out[str(preset)] = role
    return out


def _folder_presets(source: Any) -> dict[str, Any] | None:
    """The ``presets`` entry of a result folder's meta.json (preset -> its file), or None."""
    import json

    if isinstance(source, pd.DataFrame):
        return None
    path = Path(source)
    meta = (path if path.is_dir() else path.parent) / "meta.json"
    try:
        presets = json.loads(meta.read_text(encoding="utf-8")).get("presets")
    except (OSError, ValueError, AttributeError):
        return None
    return presets if isinstance(presets, dict) else None


def classify_presets(runs: pd.DataFrame, roles: dict[str, str] | None = None) -> dict[str, str]:
    """preset -> 'subject' (role subject: judged), 'first' (a baseline that stops at its first solution),
    'anytime' (a baseline that runs to the budget) or 'other' (role reference). ``roles``: preset -> role
    (default :func:`preset_roles`).

    Anytime-ness comes from the preset file (planners/NAME.toml, ``anytime``; a resolution variant NAME@RES is its
    preset's) when one with the same algorithm exists; otherwise from the runs: solved runs whose median time_s is
    >= 90 % of budget_s ran to the budget.
    """
    from fluidbench.planning.registry import available_presets, load_preset, split_variant

    roles = preset_roles(runs) if roles is None else roles
    try:
        files = available_presets()
    except OSError:
        files = {}
    out: dict[str, str] = {}
    for preset, group in runs.groupby("preset", sort=True):
        planner = str(group["planner"].dropna().iloc[0]) if group["planner"].notna().any() else ""
        role = roles.get(str(preset), "reference")
        if role != "baseline":
            out[str(preset)] = "subject" if role == "subject" else "other"
            continue
        anytime = None
        base = split_variant(str(preset))[0]
        if base in files:
            try:
                p = load_preset(files[base])
                if p.algorithm == planner:
                    anytime = p.anytime
            except Exception:  # noqa: BLE001 - a broken preset file must not hide the run's own evidence
                anytime = None
        if anytime is None:
            solved = group[flag(group["solved"])]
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
    min_evidence: int = MIN_EVIDENCE

    def stat(self, values: Any) -> Stat:
        return Stat.of(values, self.n_boot, self.seed)

    def groups(self, preset: str | None = None) -> list[tuple[str, str]]:
        """The (problem, query) pairs of the run, or those the preset ran."""
        r = self.runs if preset is None else self.runs[self.runs["preset"] == preset]
        keys = r[["problem", "query"]].drop_duplicates().astype(str)
        return sorted(map(tuple, keys.to_numpy().tolist()))

    def of(self, preset: str, problem: str, query: str) -> pd.DataFrame:
        r = self.runs
        return r[(r["preset"] == preset) & (r["problem"] == problem) & (r["query"] == query)]

    def on(self, preset: str, groups: Sequence[tuple[str, str]]) -> pd.DataFrame:
        """The preset's runs on the given (problem, query) pairs."""
        r = self.runs[self.runs["preset"] == preset]
        pairs = set(groups)
        return r[[(p, q) in pairs for p, q in zip(r["problem"], r["query"])]]

    def counts(self, presets: Sequence[str], groups: Sequence[tuple[str, str]]) -> list[int]:
        """Runs of each preset on each (problem, query): the evidence a row is judged on."""
        return [len(self.of(p, problem, query)) for p in presets for problem, query in groups]

    def describe(self, preset: str) -> str:
        """'og.RRTConnect, exact checker, 0.109 rad' from the run's planner, checker and resolution_rad columns."""
        r = self.runs[self.runs["preset"] == preset]
        parts = [str(r["planner"].dropna().iloc[0])] if r["planner"].notna().any() else []
        if "checker" in r and r["checker"].notna().any():
            parts.append(f"{r['checker'].dropna().iloc[0]} checker")
        if "resolution_rad" in r and r["resolution_rad"].notna().any():
            parts.append(f"{float(r['resolution_rad'].dropna().iloc[0]):.3g} rad")
        return ", ".join(parts)


def _valid(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[valid_mask(frame)]


def _valid_rate(frame: pd.DataFrame) -> tuple[int, int]:
    """(solved and valid runs, runs)."""
    return int(valid_mask(frame).sum()), len(frame)


# --------------------------------------------------------------------------------------------- baselines
def _less_valid(candidate: tuple[int, int], fluid: tuple[int, int]) -> bool:
    """Whether a candidate's valid rate (valid, runs) is below the fluid preset's with separated Wilson 95 %
    intervals (the candidate's upper bound below the fluid preset's lower bound): the dynamic claim's rule."""
    _, hi = wilson_interval(*candidate)
    lo, _ = wilson_interval(*fluid)
    return hi < lo


@dataclass(frozen=True)
class Baseline:
    """The configuration a comparison claim was judged against, and why it was chosen."""

    preset: str | None
    note: str


def strongest_baseline(ctx: _Ctx, preset: str, candidates: Sequence[str],
                       value: Callable[[pd.DataFrame], Any], floor: float = TIME_FLOOR_S,
                       role: str = "baseline") -> Baseline:
    """The candidate with the lowest score — the geometric mean, over the fluid preset's queries, of its per-query
    medians of ``value`` (lower is better; each median raised to at least ``floor``, so that values below what the
    metric can tell apart, such as the smoothness 1e-12 of a straight line, cannot dominate the mean) — among the
    candidates with a value on every one of those queries whose valid rate there is not below the fluid preset's
    (:func:`_less_valid`: separated Wilson intervals, not a point estimate that one run more or less moves).

    When no candidate is eligible, the most valid candidate with any value is taken (scored over the queries where
    it has values) and the note says so; a candidate that solved nothing validly is never chosen. ``role`` names
    what is chosen in the note (the same rule picks a fluid preset's configuration: :func:`strongest_fluid`).
    """
    groups = ctx.groups(preset)
    mine_ok, mine_n = _valid_rate(ctx.on(preset, groups))
    scored = []  # (eligible, valid rate, score, name, valid, runs, queries with a value)
    for name in candidates:
        ok, n = _valid_rate(ctx.on(name, groups))
        medians = []
        for problem, query in groups:
            x = pd.to_numeric(pd.Series(value(ctx.of(name, problem, query))), errors="coerce").dropna()
            medians.append(float(np.median(x)) if len(x) else math.nan)
        medians = np.asarray(medians, dtype=float)
        have = np.isfinite(medians)
        if not n or not have.any():
            continue
        score = float(np.exp(np.mean(np.log(np.maximum(medians[have], floor)))))
        rate = ok / n
        scored.append((bool(have.all()) and not _less_valid((ok, n), (mine_ok, mine_n)), rate, score, name, ok, n,
                       int(have.sum())))
    if not scored:
        return Baseline(None, f"no {'sampling' if role == 'baseline' else 'fluid'} configuration has a value on any "
                              "query")
    eligible = [s for s in scored if s[0]]
    pick = (min(eligible, key=lambda s: (s[2], s[3])) if eligible
            else min(scored, key=lambda s: (-s[1], -s[6], s[2], s[3])))
    _, _, score, name, ok, n, have = pick
    others = ", ".join(f"{s[3]} {_fmt(s[2])}" + ("" if s[0] else " (less valid or incomplete)")
                       for s in sorted(scored, key=lambda s: s[2]) if s[3] != name)
    how = (f"the best of {len(eligible)} configurations not less valid than {preset} ({mine_ok}/{mine_n})"
           if eligible else f"no configuration is as valid as {preset} ({mine_ok}/{mine_n}) with a value on all "
                            f"{len(groups)} queries: the most valid one ({have} queries with a value)")
    note = (f"{role} {name} ({ctx.describe(name)}; valid {ok}/{n}; score {_fmt(score)}): "
            f"{how}" + (f"; others: {others}" if others else ""))
    return Baseline(name, note)


def fluid_families(kinds: dict[str, str]) -> dict[str, list[str]]:
    """Subject preset -> its configurations in the run: the preset and its resolution variants NAME@RES (preset
    column values; the preset itself first), for every subject of ``kinds`` (classify_presets)."""
    from fluidbench.planning.registry import split_variant

    out: dict[str, list[str]] = {}
    for preset in sorted(p for p, k in kinds.items() if k == "subject"):
        out.setdefault(split_variant(preset)[0], []).append(preset)
    for base, configs in out.items():
        configs.sort(key=lambda p: (p != base, p))
    return out


def strongest_fluid(ctx: _Ctx, configs: Sequence[str], value: Callable[[pd.DataFrame], Any],
                    floor: float = TIME_FLOOR_S) -> Baseline:
    """The configuration of a fluid preset a claim judges (its resolution variants are configurations, as a
    baseline's are): by the rule of :func:`strongest_baseline`, the best on the claim's metric among those not less
    valid than the most valid configuration (ties: the preset itself first)."""
    rates = [_valid_rate(ctx.on(c, ctx.groups(c))) for c in configs]
    reference = max(zip(configs, rates), key=lambda cr: cr[1][0] / max(cr[1][1], 1))[0]
    return strongest_baseline(ctx, reference, configs, value, floor, role="fluid configuration")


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
    parts = [baseline.note] + _summary(cmps, preset, how.words, how.scale, how.unit)
    if verdict == NOT_MEASURED:
        parts.insert(0, f"no comparison with >= {ctx.min_runs} solved runs on both sides")
    return _row(key, preset, verdict, "; ".join(parts), [baseline.preset],
                sorted({f"{c.problem}/{c.query}" for c in cmps}),
                counts=ctx.counts([preset, baseline.preset], ctx.groups(preset)), minimum=ctx.min_evidence,
                headline=_headline(cmps, how.words))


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
    parts = [baseline.note, f"on {what}: " + "; ".join(_summary(plain, preset, how.words, how.scale, how.unit))]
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


# --------------------------------------------------------------------------------------------- dynamic environments
def _rate_text(row: Any) -> str:
    """'k/n = rate [lo, hi]' of a summarise() row."""
    return (f"{int(row['reached'])}/{int(row['episodes'])} = {row['success_rate']:.2f} "
            f"[{row['success_lo']:.2f}, {row['success_hi']:.2f}]")


def _outcomes_text(row: Any) -> str:
    """'2 collisions, 1 timeout, 0 errors' of a summarise() row."""
    return ", ".join(f"{int(row[o])} {o}{'' if int(row[o]) == 1 else 's'}" for o in ("collision", "timeout", "error"))


def episode_kinds(episodes: pd.DataFrame, roles: dict[str, str] | None = None) -> dict[str, str]:
    """preset -> 'subject' (judged), 'baseline' (a candidate for the strongest configuration) or 'other' (role
    reference) of an episodes table; ``roles``: preset -> role (default :func:`preset_roles`)."""
    roles = preset_roles(episodes) if roles is None else roles
    return {p: {"subject": "subject", "baseline": "baseline"}.get(r, "other") for p, r in roles.items()}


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


def dynamic_claims_table(dynamic: str | Path | pd.DataFrame, *, fluid_presets: Sequence[str] | None = None,
                         n_boot: int = 2000, seed: int = 0, min_evidence: int = MIN_EVIDENCE) -> pd.DataFrame:
    """The claims table of a dynamic folder alone: one "dynamic environments" row per fluid preset of its episodes
    (or per given preset), columns COLUMNS; the static claims need a run folder (``claims_table``)."""
    from fluidbench.analysis.episode_report import load_episodes

    episodes = load_episodes(dynamic)
    kinds = episode_kinds(episodes, preset_roles(episodes, _folder_presets(dynamic))) if len(episodes) else {}
    chosen = list(fluid_presets) if fluid_presets is not None else sorted(p for p, k in kinds.items() if k == "subject")
    rows = [_dynamic(episodes, preset, n_boot, seed, min_evidence, kinds) for preset in chosen] or [
        _row("dynamic", "-", NOT_MEASURED, "no fluid preset in the episodes")]
    return pd.DataFrame(rows, columns=list(COLUMNS))


# --------------------------------------------------------------------------------------------- the table
def claims_table(source: str | Path | pd.DataFrame, scaling: str | Path | pd.DataFrame | None = None, *,
                 dynamic: str | Path | pd.DataFrame | None = None, fluid_presets: Sequence[str] | None = None,
                 n_boot: int = 2000, seed: int = 0, real_time_s: float = REAL_TIME_S,
                 min_runs: int = MIN_RUNS, min_evidence: int = MIN_EVIDENCE,
                 roles: dict[str, str] | None = None) -> pd.DataFrame:
    """The claims table of a run: one row per (claim, subject preset), columns COLUMNS.

    source: a result folder (DIR/runs.parquet), a runs.parquet/.csv file or the run DataFrame (docs/results.md columns).
    scaling: the scaling run (its folder, its run table, or the :func:`fluidbench.analysis.scaling_fit.scaling_table`), or None
    (the last claim is then "not measured"). dynamic: a dynamic folder (``fluidbench dynamic``), its episodes table
    or None (the "dynamic environments" claim is then "not measured"). fluid_presets: the presets judged, each as
    it is (default: every subject of the run, role = "subject" (:func:`preset_roles`: the fluid presets and any
    other Python planner that does not say otherwise), with its resolution variants NAME@RES as configurations:
    each comparison claim and the real-time claim judge the strongest configuration on the claim's metric,
    :func:`strongest_fluid`, the collision-free claim every configuration). Every subject is judged against the
    strongest baseline (role = "baseline") of each kind. roles: preset -> role, over what the preset files say.
    Queries labelled unsolvable are left out. Bootstrap intervals are seeded (n_boot, seed), so the same input gives
    the same table.
    """
    runs = _load(source)
    if "solvable" in runs:
        runs = runs[runs["solvable"].astype("boolean").fillna(True).to_numpy(dtype=bool)]
    for col in ("problem", "query", "preset"):
        runs = runs.assign(**{col: runs[col].astype(str)})
    given = dict(roles or {})
    kinds = classify_presets(runs, {**preset_roles(runs, _folder_presets(source)), **given}) if len(runs) else {}
    families = ({p: [p] for p in fluid_presets} if fluid_presets is not None else fluid_families(kinds))
    chosen = list(families)
    ctx = _Ctx(runs, kinds, n_boot, seed, min_runs, min_evidence)
    table = _scaling_frame(scaling, n_boot, seed)
    scaling_roles = None if table is None else {**preset_roles(table, _folder_presets(scaling)), **given}
    episodes, episode_roles = None, None
    if dynamic is not None:
        from fluidbench.analysis.episode_report import load_episodes

        episodes = load_episodes(dynamic)
        episode_roles = episode_kinds(episodes, {**preset_roles(episodes, _folder_presets(dynamic)), **given}) \
            if len(episodes) else {}
    rows = []
    if not chosen:
        for key in CLAIMS:
            rows.append(_row(key, "-", NOT_MEASURED, "no fluid preset in the run"))
    smooth = lambda f: _valid(f)["smoothness"]  # noqa: E731 - the claims' metrics, to pick a fluid configuration
    for preset in chosen:
        configs = [c for c in families[preset] if c in kinds]
        if not configs:
            for key in CLAIMS:
                if key not in ("scaling", "dynamic"):
                    rows.append(_row(key, preset, NOT_MEASURED, f"{preset} is not in the run"))
            rows += [_dynamic(episodes, preset, n_boot, seed, min_evidence, episode_roles),
                 _scaling(table, preset, min_evidence, scaling_roles)]
            continue
        rows.append(_worst_of([_collision_free(ctx, c) for c in configs], preset))
        for claim in CLAIM_REGISTRY:  # the comparison claims, each on its strongest configuration
            if claim.metric == "smoothness":
                rows.append(_as_configured(ctx, preset, configs, smooth, COMPARISONS["smoothness"].floor,
                                           lambda c, cl=claim: _smooth(ctx, c, cl)))
            elif claim.metric == "time_s":
                rows.append(_as_configured(ctx, preset, configs,
                                           lambda f, q=claim.setup_share: _with_setup(f, "time_s", q),
                                           COMPARISONS["time_s"].floor, lambda c, cl=claim: _efficient(ctx, c, cl)))
        rows += [_as_configured(ctx, preset, configs, lambda f: _with_setup(f, "time_s", None), TIME_FLOOR_S,
                                lambda c: _real_time(ctx, c, real_time_s)),
                 _dynamic(episodes, preset, n_boot, seed, min_evidence, episode_roles),
                 _scaling(table, preset, min_evidence, scaling_roles)]
    order = {k: i for i, k in enumerate(CLAIMS)}
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    frame["_o"] = frame["key"].map(order)
    return frame.sort_values(["_o", "preset"], kind="stable").drop(columns="_o").reset_index(drop=True)


# --------------------------------------------------------------------------------------------- rendering
def _md_cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render_claims(table: pd.DataFrame, fmt: str = "md") -> str:
    """The claims table as text. md: a pipe table (claim, preset, verdict, evidence) followed by the rules and the
    paper's words per claim; summary: one row per claim, a column per preset with its verdict and headline;
    latex: a booktabs longtable-free tabular with wrapped columns (needs booktabs); csv: every column."""
    if fmt == "csv":
        return table.to_csv(index=False)
    if fmt == "summary":
        return _render_summary(table)
    if fmt == "md":
        lines = ["| claim | preset | verdict | evidence |", "|:--|:--|:--|:--|"]
        for _, r in table.iterrows():
            verdict = f"**{r['verdict']}**"
            lines.append(f"| {_md_cell(r['claim'])} | {_md_cell(r['preset'])} | {verdict} | {_md_cell(r['evidence'])} |")
        lines += ["", "Rules (each comparison is against the strongest baseline named in the evidence):", ""]
        lines += [f"- **{name}**: {text}." for name, text in GENERAL_RULES if name in ("evidence", "times")
                  or not set(table["key"]) <= {"dynamic"}]
        seen = set()
        for _, r in table.iterrows():
            if r["key"] in seen:
                continue
            seen.add(r["key"])
            lines.append(f"- **{r['claim']}** — the paper: {r['paper']}. Rule: {r['rule']}.")
        return "\n".join(lines)
    if fmt == "latex":
        from fluidbench.analysis.report import latex_escape

        lines = [r"\begin{tabular}{p{3.2cm}p{1.8cm}p{2.2cm}p{8.5cm}}", r"\toprule",
                 r"claim & preset & verdict & evidence \\", r"\midrule"]
        for _, r in table.iterrows():
            lines.append(" & ".join(latex_escape(str(r[c])) for c in ("claim", "preset", "verdict", "evidence"))
                         + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    raise ValueError(f"unknown format {fmt!r}; use md, summary, latex or csv")


def _render_summary(table: pd.DataFrame) -> str:
    """One markdown row per claim, one column per judged preset (``**verdict**: headline``) and the baselines
    the first preset was judged against: the claims at a glance (the README's table)."""
    presets = list(dict.fromkeys(table["preset"].astype(str)))
    lines = ["| claim of the paper | " + " | ".join(f"`{p}`" for p in presets) + " | judged against |",
             "|:--|" + ":--|" * len(presets) + ":--|"]
    for key in dict.fromkeys(table["key"]):
        rows = table[table["key"] == key].set_index("preset")
        cells = []
        for p in presets:
            if p not in rows.index:
                cells.append("-")
                continue
            r = rows.loc[p]
            cells.append(f"**{r['verdict']}**" + (f": {r['headline']}" if r["headline"] else ""))
        against = next((rows.loc[p, "compared"] for p in presets if p in rows.index and rows.loc[p, "compared"]), "")
        lines.append(f"| {_md_cell(rows['claim'].iloc[0])} | " + " | ".join(_md_cell(c) for c in cells)
                     + f" | {_md_cell(against) or '-'} |")
    return "\n".join(lines)


def compare_verdicts(first: pd.DataFrame, second: pd.DataFrame) -> pd.DataFrame:
    """Two claims tables side by side: claim, preset, verdict_first, verdict_second, same (bool), and the baselines
    each was judged against. A verdict that differs between two identical runs is not a verdict."""
    cols = ["key", "claim", "preset", "verdict", "compared"]
    both = first[cols].assign(_order=range(len(first))).merge(
        second[cols], on=["key", "claim", "preset"], how="outer", suffixes=("_first", "_second"))
    both = both.sort_values("_order", kind="stable", na_position="last").reset_index(drop=True)
    both["same"] = both["verdict_first"] == both["verdict_second"]
    return both[["claim", "preset", "verdict_first", "verdict_second", "same", "compared_first", "compared_second"]]


def write_claims(result_dir: str | Path, scaling: str | Path | pd.DataFrame | None = None, fmt: str = "md",
                 dynamic: str | Path | pd.DataFrame | None = None, **options: Any) -> str:
    """claims_table of DIR rendered in fmt; md is also written to DIR/claims.md (csv to DIR/claims.csv).

    DIR may be a dynamic folder (episodes.parquet, no runs.parquet): its table is :func:`dynamic_claims_table`
    (the dynamic claim only; scaling and dynamic must then be None)."""
    result_dir = Path(result_dir)
    alone = (result_dir / "episodes.parquet").is_file() and not (result_dir / "runs.parquet").is_file()
    if alone:
        if scaling is not None or dynamic is not None:
            raise ValueError(f"{result_dir} is a dynamic folder: give a run folder as DIR to add a scaling or "
                             "dynamic run")
        table = dynamic_claims_table(result_dir, **{k: v for k, v in options.items()
                                                    if k in ("fluid_presets", "n_boot", "seed", "min_evidence")})
    else:
        table = claims_table(result_dir, scaling, dynamic=dynamic, **options)
    text = render_claims(table, fmt)
    if fmt == "md":
        header = ("# The paper's claims, measured\n\nFrom the " + ("episodes" if alone else "run") + " in this folder"
                  + (f" and the scaling run {scaling}" if isinstance(scaling, (str, Path)) else "")
                  + (f" and the dynamic run {dynamic}" if isinstance(dynamic, (str, Path)) else "")
                  + ". Verdicts: holds / holds with caveats / does not hold / not measured.\n\n")
        (result_dir / "claims.md").write_text(header + text + "\n", encoding="utf-8")
        table.to_csv(result_dir / "claims.csv", index=False)
    return text
