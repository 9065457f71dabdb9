"""Who is judged and against whom: the presets' roles and kinds (subject, first-solution or anytime baseline), the
run a claim reads (:class:`_Ctx`), and the strongest configuration of a kind (:func:`strongest_baseline`, and a
subject's own resolution variants, :func:`strongest_fluid`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.claims.registry import TIME_FLOOR_S
from fluidbench.analysis.stats import MIN_EVIDENCE, Stat, flag, valid_mask, wilson_interval
from fluidbench.analysis.stats import number_text as _fmt
from fluidbench.bench.results import read_table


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


def episode_kinds(episodes: pd.DataFrame, roles: dict[str, str] | None = None) -> dict[str, str]:
    """preset -> 'subject' (judged), 'baseline' (a candidate for the strongest configuration) or 'other' (role
    reference) of an episodes table; ``roles``: preset -> role (default :func:`preset_roles`)."""
    roles = preset_roles(episodes) if roles is None else roles
    return {p: {"subject": "subject", "baseline": "baseline"}.get(r, "other") for p, r in roles.items()}
