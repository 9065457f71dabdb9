"""Reports over an episodes table (``fluidbench dynamic``, docs/dynamic.md): ``fluidbench report DIR`` on a dynamic folder.

:func:`episode_table` turns the one-row-per-episode table (fluidbench.bench.episodes.EPISODE_COLUMNS) into a tidy
summary, one row per (preset, policy, checker, latency, speed_scale), optionally split by family, problem or query
(``by``: GROUPINGS). Per row: outcome counts, the success rate with its Wilson 95 % interval, the median time to goal
over reached episodes with a seeded bootstrap 95 % interval, the compute per tick (median over episodes of each
episode's p99 with its bootstrap interval, and the slowest call of the group), the real-time share (episodes whose
p99 is within their control period dt), deadline misses as a share of the ticks, and dt. :func:`render_episodes`
prints it as markdown, LaTeX or CSV; :func:`write_episode_report` does all of it for a folder and writes the markdown
to DIR/summary.md (DIR/summary_by_family.md, ...: the same file names as ``report`` on a run folder).

The statistics (:func:`summarise`) are also what the "dynamic environments" claim (fluidbench.analysis.claims) and
the dynamic figures (fluidbench.analysis.episode_plots) are computed from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fluidbench.analysis.render import fixed_text as _num
from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import bootstrap_median_ci, censored_times, wilson_interval
from fluidbench.bench.results import read_table
from fluidbench.bench.store import resume_hint
from fluidbench.world.errors import InputError

__all__ = [
    "COLUMNS",
    "GROUPINGS",
    "GROUP_KEYS",
    "OUTCOMES",
    "SUMMARY_FILES",
    "configuration_label",
    "console_summary",
    "episode_table",
    "finished_episodes_dir",
    "load_episodes",
    "real_time_mask",
    "render_episodes",
    "result_kind",
    "summarise",
    "write_episode_report",
]

OUTCOMES: tuple[str, ...] = ("reached", "collision", "timeout", "error")
"""Episode outcomes (docs/dynamic.md), in table order."""
GROUP_KEYS: tuple[str, ...] = ("preset", "policy", "checker", "latency", "speed_scale")
"""The keys of one summary row (a configuration under one latency mode and speed scale)."""
GROUPINGS: dict[str, tuple[str, ...]] = {
    "all": (), "family": ("family",), "problem": ("family", "problem"), "query": ("family", "problem", "query")}
"""``by`` -> the key columns before GROUP_KEYS ("all": every problem of the folder pooled)."""
SUMMARY_FILES: dict[str, str] = {
    "all": "summary.md", "family": "summary_by_family.md", "problem": "summary_by_problem.md",
    "query": "summary_by_query.md"}
"""The markdown summary each grouping writes into a dynamic folder."""
STATS: tuple[str, ...] = (
    "episodes", *OUTCOMES, "success_rate", "success_lo", "success_hi",
    "time_to_goal_s_median", "time_to_goal_s_lo", "time_to_goal_s_hi",
    "time_to_goal_censored_s_median", "time_to_goal_censored_s_lo", "time_to_goal_censored_s_hi",
    "compute_p99_s_median", "compute_p99_s_lo", "compute_p99_s_hi", "compute_max_s_max",
    "real_time", "real_time_rate", "deadline_misses", "ticks", "deadline_miss_rate", "period_s",
)
"""The statistics of one summary row, after its keys (units in the names: s)."""
COLUMNS: tuple[str, ...] = (*GROUPINGS["query"], *GROUP_KEYS, *STATS)
"""Every column an episode summary table can have (``by="all"`` has no family/problem/query; docs/results.md)."""
_INT = ("episodes", *OUTCOMES, "real_time", "deadline_misses", "ticks")


# ------------------------------------------------------------------------------------------------ the folder
def load_episodes(source: str | Path | pd.DataFrame) -> pd.DataFrame:
    """The episodes table of a dynamic folder (DIR/episodes.parquet), of an episodes .parquet/.csv file, or the
    DataFrame itself."""
    return read_table(source, "episodes.parquet", "no episodes table (run `fluidbench dynamic --out DIR` first)")


def finished_episodes_dir(directory: str | Path) -> Path:
    """A dynamic folder whose suite has finished (it has episodes.parquet); InputError (exit 2) otherwise, naming an
    interrupted one (episodes.jsonl but no table) with the command that completes it."""
    directory = Path(directory)
    if (directory / "episodes.parquet").is_file():
        return directory
    store = directory / "episodes.jsonl"
    if store.is_file():
        lines = sum(1 for line in store.read_bytes().splitlines() if line.strip())
        how = resume_hint(directory, f"`fluidbench dynamic ... --out {directory} --resume`")
        raise InputError(directory, "DIR", f"interrupted: {lines} episodes stored, no final table; run {how} to "
                                           "complete it")
    raise InputError(directory, "DIR", "not a dynamic folder (no episodes.parquet; run `fluidbench dynamic --out "
                                       "DIR` first)")


def result_kind(directory: str | Path) -> str:
    """'runs' for a folder written by ``fluidbench run`` (runs.parquet), 'episodes' for one written by
    ``fluidbench dynamic`` (episodes.parquet); InputError for anything else (an interrupted folder says how to
    complete it)."""
    from fluidbench.bench.store import finished_result_dir

    directory = Path(directory)
    if (directory / "runs.parquet").is_file():
        return "runs"
    if (directory / "episodes.parquet").is_file() or (directory / "episodes.jsonl").is_file():
        finished_episodes_dir(directory)
        return "episodes"
    if (directory / "runs.jsonl").is_file():
        finished_result_dir(directory)  # raises: an interrupted run folder, with the command that completes it
    raise InputError(directory, "DIR", "not a result folder (no runs.parquet or episodes.parquet; run `fluidbench run "
                                       "--out DIR` or `fluidbench dynamic --out DIR` first)")


# ------------------------------------------------------------------------------------------------ statistics
def configuration_label(preset: object, policy: object) -> str:
    """'preset/policy': how a configuration is named in figures and evidence."""
    return f"{preset}/{policy}"


def real_time_mask(episodes: pd.DataFrame) -> np.ndarray:
    """Per episode: its compute p99 (s) is at most its control period dt (s); False where either is missing (an
    episode without a policy call is not shown to be real time)."""
    p99 = pd.to_numeric(episodes["compute_p99_s"], errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    dt = pd.to_numeric(episodes["period_s"], errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    with np.errstate(invalid="ignore"):
        return np.isfinite(p99) & np.isfinite(dt) & (p99 <= dt)


def _values(series: pd.Series) -> np.ndarray:
    """The finite values of a column as floats (NaN / NA dropped)."""
    x = pd.to_numeric(series, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    return x[np.isfinite(x)]


def group_stats(group: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """The STATS of one group of episodes.

    ``episodes`` = rows; one count per outcome; ``success_rate`` = reached / episodes with its Wilson 95 % interval
    (``success_lo``/``success_hi``); ``time_to_goal_s_*`` = median simulated time to goal (s) over reached episodes
    with a seeded bootstrap 95 % interval (stats.VALID_TIME_RULE: an episode that did not reach the goal has no time
    to goal); ``time_to_goal_censored_s_*`` = the same over every episode, one that did not reach the goal counted as
    its horizon (s; stats.CENSORED_RULE; NaN for tables without ``horizon_s``); ``compute_p99_s_*`` = median over episodes of the episode's 99th percentile
    of policy-call wall time (s) with its bootstrap interval; ``compute_max_s_max`` = the slowest call of the group
    (s); ``real_time`` / ``real_time_rate`` = episodes with compute p99 <= dt (count, share of the episodes);
    ``deadline_misses`` / ``ticks`` = sums over the episodes, ``deadline_miss_rate`` their ratio (calls longer than dt
    per tick executed; with latency none every tick is a call); ``period_s`` = the control period dt (s), NaN when
    the group mixes periods.
    """
    outcome = group["outcome"].astype("string").fillna("error")
    n = len(group)
    counts = {o: int((outcome == o).sum()) for o in OUTCOMES}
    lo, hi = wilson_interval(counts["reached"], n)
    reached = group[(outcome == "reached").to_numpy(dtype=bool)]
    ttg = _values(reached["time_to_goal_s"])
    horizon = group["horizon_s"] if "horizon_s" in group else pd.Series(math.nan, index=group.index)
    censored = censored_times(group["time_to_goal_s"], (outcome == "reached").to_numpy(dtype=bool), horizon)
    censored = censored[np.isfinite(censored)]
    k_lo, k_hi = bootstrap_median_ci(censored, n_boot=n_boot, seed=seed)
    p99 = _values(group["compute_p99_s"])
    worst = _values(group["compute_max_s"])
    misses = int(_values(group["deadline_misses"]).sum())
    ticks = int(_values(group["ticks"]).sum())
    periods = np.unique(_values(group["period_s"]))
    rt = int(real_time_mask(group).sum())
    t_lo, t_hi = bootstrap_median_ci(ttg, n_boot=n_boot, seed=seed)
    c_lo, c_hi = bootstrap_median_ci(p99, n_boot=n_boot, seed=seed)
    return {
        "episodes": n, **counts,
        "success_rate": counts["reached"] / n if n else math.nan, "success_lo": lo, "success_hi": hi,
        "time_to_goal_s_median": float(np.median(ttg)) if ttg.size else math.nan,
        "time_to_goal_s_lo": t_lo, "time_to_goal_s_hi": t_hi,
        "time_to_goal_censored_s_median": float(np.median(censored)) if censored.size else math.nan,
        "time_to_goal_censored_s_lo": k_lo, "time_to_goal_censored_s_hi": k_hi,
        "compute_p99_s_median": float(np.median(p99)) if p99.size else math.nan,
        "compute_p99_s_lo": c_lo, "compute_p99_s_hi": c_hi,
        "compute_max_s_max": float(worst.max()) if worst.size else math.nan,
        "real_time": rt, "real_time_rate": rt / n if n else math.nan,
        "deadline_misses": misses, "ticks": ticks, "deadline_miss_rate": misses / ticks if ticks else math.nan,
        "period_s": float(periods[0]) if periods.size == 1 else math.nan,
    }


def summarise(episodes: pd.DataFrame, keys: Sequence[str] = GROUP_KEYS, n_boot: int = 2000,
              seed: int = 0) -> pd.DataFrame:
    """One row per distinct value of ``keys`` (sorted; speed_scale numerically) with :func:`group_stats`; columns
    keys + STATS. An empty table gives no row."""
    keys = list(keys)
    missing = [k for k in keys if k not in episodes]
    if missing:
        raise KeyError(f"episodes table lacks key columns {missing}")
    frame = episodes.copy()
    for k in keys:
        frame[k] = frame[k].astype(float) if k == "speed_scale" else frame[k].astype("string")
    rows = [{**dict(zip(keys, key if isinstance(key, tuple) else (key,))), **group_stats(g, n_boot, seed)}
            for key, g in frame.groupby(keys, sort=True, dropna=False)] if len(frame) else []
    table = pd.DataFrame(rows, columns=[*keys, *STATS])
    for k in keys:
        table[k] = table[k].astype(float) if k == "speed_scale" else table[k].astype("string")
    for c in STATS:
        table[c] = table[c].astype("int64" if c in _INT else float)
    return table.reset_index(drop=True)


def episode_table(source: str | Path | pd.DataFrame, by: str = "all", n_boot: int = 2000,
                  seed: int = 0) -> pd.DataFrame:
    """The summary of an episodes table (a folder, a file or the DataFrame): one row per GROUPINGS[by] + GROUP_KEYS
    (by="all": the folder's problems pooled), columns those keys + STATS (:func:`group_stats`). Bootstrap intervals
    are seeded (n_boot, seed): the same input gives the same table."""
    if by not in GROUPINGS:
        raise ValueError(f"unknown grouping {by!r}; use {', '.join(GROUPINGS)}")
    return summarise(load_episodes(source), (*GROUPINGS[by], *GROUP_KEYS), n_boot=n_boot, seed=seed)


# ------------------------------------------------------------------------------------------------ rendering
HEADERS: dict[str, str] = {
    "episodes": "episodes", "reached": "reached", "collision": "collision", "timeout": "timeout", "error": "error",
    "success": "success [Wilson 95 %]", "time_to_goal": "time to goal (s, reached)",
    "time_to_goal_censored": "time to goal (s, miss = horizon)", "compute_p99": "compute p99 (ms)",
    "compute_max": "compute max (ms)", "real_time": "p99 <= dt", "deadline": "deadline misses (% of ticks)",
    "period": "dt (ms)",
}


def _interval(point: float, lo: float, hi: float, scale: float = 1.0, missing: str = "-") -> str:
    """'point [lo, hi]', each number to 3 significant digits (compute intervals can span decades); missing without
    a point."""
    text = _num(point * scale)
    if not text:
        return missing
    a, b = _num(lo * scale), _num(hi * scale)
    return f"{text} [{a}, {b}]" if a and b else text


def _rate_cell(k: int, n: int, lo: float, hi: float) -> str:
    """'k/n = rate [lo, hi]' (two decimals), '-' for no episodes."""
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]" if n else "-"


def _display(table: pd.DataFrame, missing: str = "-") -> pd.DataFrame:
    """The table's cells as text, one column per HEADERS entry after the keys."""
    keys = [c for c in (*GROUPINGS["query"], *GROUP_KEYS) if c in table.columns]
    out = pd.DataFrame(index=table.index)
    for k in keys:
        out[k] = [missing if pd.isna(v) else (f"{v:g}" if k == "speed_scale" else str(v)) for v in table[k]]
    for c in ("episodes", *OUTCOMES):
        out[HEADERS[c]] = table[c].astype(str)
    out[HEADERS["success"]] = [_rate_cell(int(r.reached), int(r.episodes), r.success_lo, r.success_hi)
                               for r in table.itertuples()]
    out[HEADERS["time_to_goal"]] = [_interval(r.time_to_goal_s_median, r.time_to_goal_s_lo, r.time_to_goal_s_hi,
                                              missing=missing) for r in table.itertuples()]
    out[HEADERS["time_to_goal_censored"]] = [
        _interval(r.time_to_goal_censored_s_median, r.time_to_goal_censored_s_lo, r.time_to_goal_censored_s_hi,
                  missing=missing) for r in table.itertuples()]
    out[HEADERS["compute_p99"]] = [_interval(r.compute_p99_s_median, r.compute_p99_s_lo, r.compute_p99_s_hi, 1e3,
                                             missing) for r in table.itertuples()]
    out[HEADERS["compute_max"]] = [_num(v * 1e3) or missing for v in table["compute_max_s_max"]]
    out[HEADERS["real_time"]] = [f"{int(r.real_time)}/{int(r.episodes)}" for r in table.itertuples()]
    out[HEADERS["deadline"]] = [_num(100 * v) or missing for v in table["deadline_miss_rate"]]
    out[HEADERS["period"]] = [_num(v * 1e3) or missing for v in table["period_s"]]
    return out


def render_episodes(table: pd.DataFrame, fmt: str = "md") -> str:
    """The episode summary as text. md: a pipe table, cells ``point [lo, hi]`` (success k/n = rate with its Wilson
    95 % interval; medians with bootstrap 95 % intervals), time to goal in s, compute and dt in ms, '-' where there is
    no value; latex: the same cells as a booktabs tabular in a \\resizebox (needs booktabs and graphicx), a \\midrule
    between presets; csv: the tidy table at full precision (seconds)."""
    if fmt not in ("md", "latex"):
        return render_table(table, fmt)  # csv (another format: the renderer's ValueError)
    shown = _display(table, "-" if fmt == "md" else "--")
    n_keys = sum(c in table.columns for c in (*GROUPINGS["query"], *GROUP_KEYS))
    align = "l" * n_keys + "r" * (shown.shape[1] - n_keys)
    if fmt == "md":
        return render_table(shown, "md", align, padded=True) if not shown.empty else "(no episodes)"
    return render_table(shown, "latex", align, resize=True,
                        groups=list(table["preset"].astype(str)) if "preset" in table else None)


SUMMARY_HEADER = """\
# fluidbench report: closed-loop episodes

One row per {rows}preset, policy, checker, latency mode and obstacle speed scale (`fluidbench dynamic`,
docs/dynamic.md). `episodes` = episodes in the group, then how many ended reached / in collision / at the horizon
(timeout) / in an error. `success` = reached / episodes with its Wilson 95 % interval. `time to goal` = median simulated
time to the goal tolerance over reached episodes, with a seeded bootstrap 95 % interval. `compute p99` = median over
the episodes of each episode's 99th percentile of policy-call wall time (fluid: model update included), with its
bootstrap interval; `compute max` = the slowest call of the group. `p99 <= dt` = episodes whose p99 is within their
control period dt. `deadline misses` = calls longer than dt as a share of the ticks executed (with latency none
every tick is a call). `dt` = the control period. '-' = no value. Columns: docs/results.md.

"""
_SUMMARY_ROWS = {"all": "", "family": "family, ", "problem": "family, problem, ", "query": "family, problem, query, "}


def write_episode_summary(directory: str | Path, table: pd.DataFrame, by: str = "all") -> str:
    """Render an episode summary as markdown into DIR/SUMMARY_FILES[by] (with a header explaining the columns);
    return the table text."""
    text = render_episodes(table, "md")
    (Path(directory) / SUMMARY_FILES[by]).write_text(SUMMARY_HEADER.format(rows=_SUMMARY_ROWS[by]) + text + "\n",
                                                     encoding="utf-8")
    return text


def write_episode_report(directory: str | Path, fmt: str = "md", by: str = "all") -> str:
    """Read DIR/episodes.parquet, build the summary (grouped ``by``) and render it in fmt; md is also written to
    DIR/SUMMARY_FILES[by]. Returns the text."""
    directory = finished_episodes_dir(directory)
    table = episode_table(directory, by=by)
    if fmt == "md":
        return write_episode_summary(directory, table, by)
    return render_episodes(table, fmt)


def console_summary(episodes: pd.DataFrame) -> str:
    """What ``fluidbench dynamic`` prints when it ends: per preset, policy and speed scale the episodes, the share
    that succeeded and the median over episodes of the compute p99 per tick (ms), as a padded markdown table."""
    summary = (episodes.groupby(["preset", "policy", "speed_scale"], dropna=False)
               .agg(episodes=("outcome", "size"), success=("success", "mean"),
                    compute_p99_ms=("compute_p99_s", lambda x: 1e3 * x.median()))
               .reset_index())
    return render_table(summary, "md", padded=True, floatfmt=".3g")
