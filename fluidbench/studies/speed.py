"""``fluidbench bench``: speed ratios of the fluid planner against the strongest OMPL configurations, measured
interleaved in one process (docs/design.md, "Ratios you can trust").

Every preset is built and set up once in this process (setup timed twice: ``setup_cold_s`` the first time, with
numba's cache loads and OMPL's first allocations, and ``setup_s`` the median of SETUP_REPEATS fresh set-ups after
it: the per-scene cost a planner pays for each new or changed scene), gets one untimed warm-up solve, then the
runs interleave: round i solves every preset once with seed + i, in the preset order on even rounds and reversed on
odd ones, so drift in the machine's speed (frequency scaling, other load) hits every preset alike. Each solve is
timed by the harness's own :func:`fluidbench.bench.harness.solve_timed` and graded by its strict re-check
(:func:`fluidbench.bench.grading.recheck`); only valid runs count: ``time_us_median`` is over valid runs
(``valid`` of ``runs``), ``to_valid_us_median`` over every run with a failure counted as the budget
(fluidbench.analysis.stats.CENSORED_RULE).

Ratios: for each baseline B, median(time_B) / median(time_fluid) over valid runs, with a paired percentile
bootstrap interval (rounds are resampled, so a slow round slows both sides), plus the same with setup counted
(time + setup_s / k for k = 10 and 1 queries per scene). A ratio > 1 means the fluid planner is faster. The
strongest baseline is the OMPL preset with the lowest median time among those whose valid rate is at least the
fluid planner's. The machine's load average (before and after) and CPU are kept in meta.json: these ratios hold for
that machine class. Beside them, the floor of every OMPL preset with the exact checker
(:mod:`fluidbench.studies.ompl_floor`): how much of its time is the C++ -> Python crossing of its checks and how
much a fixed cost per query.
"""

from __future__ import annotations

import json
import math
import statistics
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.analysis.claims import MIN_RATIO
from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import censored_times
from fluidbench.bench.grading import recheck
from fluidbench.bench.harness import seed_ompl, solve_timed
from fluidbench.bench.jobs import Job
from fluidbench.bench.provenance import load_average, now, provenance
from fluidbench.planning.registry import PROJECT_ROOT, Preset, resolve_presets
from fluidbench.studies.ompl_floor import HOP_RAD, crossing_costs, ompl_floor
from fluidbench.world.problem import Problem, load_problems

SPEED_PROBLEM = PROJECT_ROOT / "problems" / "paper_walls.toml"
DEFAULT_PRESETS = ("fluid", "rrtconnect", "rrtconnect_exact", "rrtconnect_exact@0.03", "rrtconnect_exact@ompl")
SETUP_REPEATS = 5
SETUP_QUERIES = (10, 1)
STRICT_FACTOR = 10.0
FLOOR_SEEDS = 10

__all__ = ["BenchResult", "DEFAULT_PRESETS", "interleaved_runs", "ratio_interval", "render",
           "speed_bench", "write_bench"]


@dataclass(frozen=True)
class BenchResult:
    """runs: one row per (round, preset); presets: medians per preset; ratios: one row per (baseline, setup k);
    floor: one row per OMPL preset with the exact checker, its solve split into Python crossings, fixed cost and
    the rest (:mod:`fluidbench.studies.ompl_floor`)."""

    runs: pd.DataFrame
    presets: pd.DataFrame
    ratios: pd.DataFrame
    meta: dict[str, Any]
    floor: pd.DataFrame = field(default_factory=pd.DataFrame)


def _set_up(preset: Preset, problem: Problem) -> tuple[Any, float]:
    began = time.perf_counter()
    planner = preset.build()
    planner.setup(problem)
    return planner, time.perf_counter() - began


def interleaved_runs(problem: Problem, query_name: str, presets: Sequence[Preset], runs: int, seed: int = 1,
                     budget_s: float = 1.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Set every preset up, then solve ``runs`` interleaved rounds; (per-run table, per-preset setup table).

    Per run: round, preset, seed, status, valid (strict re-check), time_s, recheck_s, checks. Per preset:
    setup_cold_s (first set-up in this process) and setup_s (median of SETUP_REPEATS further set-ups), s.
    """
    query = problem.query(query_name)
    planners, setups = {}, []
    for preset in presets:
        seed_ompl(seed)
        planner, cold = _set_up(preset, problem)
        warm = [_set_up(preset, problem)[1] for _ in range(SETUP_REPEATS)]
        planners[preset.name] = planner
        setups.append({"preset": preset.name, "planner": preset.algorithm, "checker": preset.checker,
                       "resolution_rad": preset.motion_resolution(problem), "setup_cold_s": cold,
                       "setup_s": statistics.median(warm)})
    jobs = {p.name: Job(problem, query, p, 0, seed) for p in presets}
    for preset in presets:  # one untimed warm-up solve each (first-call costs are not the planner's speed)
        solve_timed(planners[preset.name], jobs[preset.name], budget_s)
    rows = []
    for i in range(runs):
        order = list(presets) if i % 2 == 0 else list(reversed(presets))
        for preset in order:
            job = Job(problem, query, preset, i, seed + i)
            result, timing = solve_timed(planners[preset.name], job, budget_s)
            began = time.perf_counter()
            valid = bool(result.solved and recheck(problem, query, result.path, STRICT_FACTOR)[0])
            rows.append({"round": i, "preset": preset.name, "seed": seed + i, "status": result.status.name,
                         "valid": valid, "time_s": timing["time_s"], "recheck_s": time.perf_counter() - began,
                         "checks": timing["checks"], "field_evals": result.info.get("field_evals", math.nan)})
    return pd.DataFrame(rows), pd.DataFrame(setups)


def ratio_interval(base: np.ndarray, mine: np.ndarray, n_boot: int = 2000, seed: int = 0,
                   level: float = 0.95) -> tuple[float, float, float]:
    """median(base) / median(mine) and its paired percentile-bootstrap interval (rounds resampled together).

    base, mine: (rounds,) arrays, NaN where that round's run was not valid (dropped inside each resample).
    """
    base, mine = np.asarray(base, dtype=float), np.asarray(mine, dtype=float)
    point = float(np.nanmedian(base) / np.nanmedian(mine))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(base), size=(n_boot, len(base)))
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a resample may hold no valid run: an all-NaN median
        ratios = np.nanmedian(base[idx], axis=1) / np.nanmedian(mine[idx], axis=1)
    ratios = ratios[np.isfinite(ratios)]
    if not len(ratios):
        return point, math.nan, math.nan
    alpha = (1.0 - level) / 2.0
    lo, hi = np.percentile(ratios, [100 * alpha, 100 * (1 - alpha)])
    return point, float(lo), float(hi)


def _per_round(runs: pd.DataFrame, preset: str, rounds: int, setup_s: float, queries: int | None) -> np.ndarray:
    """time_s (+ setup_s / queries) of the preset's valid runs by round; NaN where not valid."""
    out = np.full(rounds, np.nan)
    mine = runs[(runs["preset"] == preset) & runs["valid"]]
    out[mine["round"].to_numpy(dtype=int)] = mine["time_s"].to_numpy(dtype=float) + (
        setup_s / queries if queries else 0.0)
    return out


def speed_bench(problem_file: str | Path = SPEED_PROBLEM, query: str = "paper",
                presets: Sequence[str] = DEFAULT_PRESETS, fluid: str = "fluid", runs: int = 30, seed: int = 1,
                budget_s: float = 1.0, n_boot: int = 2000) -> BenchResult:
    """Interleaved speed runs of ``presets`` on one query and the fluid preset's ratios to each other preset."""
    names = list(dict.fromkeys([fluid, *presets]))
    chosen = resolve_presets(names)
    problem = load_problems([Path(problem_file)])[0]
    meta = provenance([problem.source, *[p.path for p in chosen]])
    meta.update(load_average_before=load_average(), runs=runs, seed=seed, budget_s=budget_s, query=query,
                presets=names, fluid=fluid)
    table, setups = interleaved_runs(problem, query, chosen, runs, seed, budget_s)
    meta.update(load_average_after=load_average(), finished=now())

    summary = []
    for row in setups.to_dict("records"):
        mine = table[table["preset"] == row["preset"]]
        ok = mine[mine["valid"]]
        to_valid = censored_times(mine["time_s"], mine["valid"].to_numpy(dtype=bool), budget_s)
        summary.append({**row, "runs": len(mine), "valid": int(len(ok)),
                        "time_us_median": float(ok["time_s"].median()) * 1e6 if len(ok) else math.nan,
                        "to_valid_us_median": float(np.median(to_valid)) * 1e6 if len(to_valid) else math.nan,
                        "recheck_us_median": float(ok["recheck_s"].median()) * 1e6 if len(ok) else math.nan,
                        "checks_median": float(ok["checks"].median()) if len(ok) else math.nan})
    summary = pd.DataFrame(summary)
    setup_of = dict(zip(setups["preset"], setups["setup_s"]))
    fluid_rate = float(summary.loc[summary["preset"] == fluid, "valid"].iloc[0]) / runs
    eligible = summary[(summary["preset"] != fluid) & (summary["valid"] / runs >= fluid_rate - 1e-12)]
    strongest = (str(eligible.sort_values("time_us_median")["preset"].iloc[0])
                 if len(eligible) and eligible["time_us_median"].notna().any() else None)
    ratios = []
    for base in [n for n in names if n != fluid]:
        for queries in (None, *SETUP_QUERIES):
            b = _per_round(table, base, runs, setup_of[base], queries)
            m = _per_round(table, fluid, runs, setup_of[fluid], queries)
            point, lo, hi = (ratio_interval(b, m, n_boot=n_boot, seed=seed) if np.isfinite(b).any()
                             and np.isfinite(m).any() else (math.nan,) * 3)
            ratios.append({"baseline": base, "setup": "none" if queries is None else f"setup_s / {queries}",
                           "ratio": point, "ratio_lo": lo, "ratio_hi": hi, "strongest": base == strongest,
                           "verdict": _words(point, lo, hi)})
    meta["strongest_baseline"] = strongest
    exact = [p for p in chosen if p.is_ompl and p.checker == "exact"]
    floor = pd.DataFrame()
    if exact:
        costs = crossing_costs(problem, problem.query(query))
        meta.update(costs)
        floor = pd.DataFrame([ompl_floor(problem, problem.query(query), p, costs, FLOOR_SEEDS, budget_s) for p in exact])
    return BenchResult(table, summary, pd.DataFrame(ratios), meta, floor)


def _words(point: float, lo: float, hi: float) -> str:
    """'3.10x faster' / '4.02x slower' when the interval excludes 1 and the ratio is at least MIN_RATIO (the same
    rule both ways, as in the claims), else 'indistinguishable'."""
    if not np.isfinite(point) or not (np.isfinite(lo) and np.isfinite(hi)):
        return "not measured"
    if lo > 1.0 and point >= MIN_RATIO:
        return f"{point:.2f}x faster"
    if hi < 1.0 and 1.0 / point >= MIN_RATIO:
        return f"{1 / point:.2f}x slower"
    return "indistinguishable"


def render(result: BenchResult) -> str:
    """The per-preset table and the ratio table as markdown, with the machine line."""
    meta = result.meta
    presets = result.presets.drop(columns=["planner"]).copy()
    presets["setup_cold_ms"] = presets.pop("setup_cold_s") * 1e3
    presets["setup_ms"] = presets.pop("setup_s") * 1e3
    ratios = result.ratios.copy()
    ratios["ratio [95 %]"] = [f"{r:.3g} [{lo:.3g}, {hi:.3g}]" for r, lo, hi in
                              zip(ratios.pop("ratio"), ratios.pop("ratio_lo"), ratios.pop("ratio_hi"))]
    machine = (f"{meta.get('cpu')} ({meta.get('cpu_count')} CPUs), load average before "
               f"{meta.get('load_average_before')}, after {meta.get('load_average_after')}")
    text = (f"query {meta['query']}, {meta['runs']} interleaved rounds, seed {meta['seed']}; {machine}\n\n"
            + render_table(presets, "md", padded=True, floatfmt=".4g")
            + f"\n\nratio = baseline median / {meta['fluid']} median (> 1: {meta['fluid']} faster), paired bootstrap "
              f"95 %; strongest baseline: {meta['strongest_baseline']}\n\n"
            + render_table(ratios, "md", padded=True, floatfmt="g"))
    if len(result.floor):
        text += (f"\n\nthe OMPL presets' floor (exact checker; fluidbench/studies/ompl_floor.py): a check crosses "
                 f"from C++ into Python ({meta['state_crossing_ns']:.0f} ns a state callback, "
                 f"{meta['motion_crossing_ns']:.0f} ns a motion call, against {meta['compiled_state_ns']:.0f} ns a "
                 f"state in compiled code; the bindings take no compiled checker); hop = a {HOP_RAD} rad query "
                 f"(the fixed cost); floor = solve - crossings; times in us, medians of {FLOOR_SEEDS} seeds\n\n"
                 + render_table(result.floor, "md", padded=True, floatfmt=".4g"))
    return text


def write_bench(out: Path | None, result: BenchResult) -> None:
    """Keep the tables beside a result folder: runs.csv, speed.csv, ratios.csv, meta.json."""
    if out is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    result.runs.to_csv(out / "runs.csv", index=False)
    result.presets.to_csv(out / "speed.csv", index=False)
    result.ratios.to_csv(out / "ratios.csv", index=False)
    result.floor.to_csv(out / "floor.csv", index=False)
    (out / "meta.json").write_text(json.dumps(result.meta, indent=2, default=str) + "\n", encoding="utf-8")
