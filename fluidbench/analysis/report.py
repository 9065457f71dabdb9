"""Reports over a run table (docs/results.md, issue 5): rates with Wilson intervals, medians with bootstrap intervals.

``report_table`` turns the one-row-per-run table (fluidbench.bench.results) into a tidy summary, one row per
(family[, problem[, query]], preset) (``by``: GROUPINGS); ``best_marks`` finds the best preset per column; ``render`` prints it as
markdown, LaTeX (booktabs) or CSV; ``write_report`` does all of it for a results directory.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fluidbench.analysis.render import decimals as _decimals
from fluidbench.analysis.render import fixed_text as _num
from fluidbench.analysis.render import latex_escape, render_table
from fluidbench.analysis.stats import as_float as _as_float
from fluidbench.analysis.stats import CENSORED_RULE, VALID_TIME_RULE, bootstrap_median_ci, censored_times, solved_mask, valid_mask, wilson_interval
from fluidbench.bench.metrics import METRIC_REGISTRY
from fluidbench.world.errors import InputError

__all__ = ["GROUPINGS", "METRICS", "best_marks", "render_compact", "bootstrap_median_ci", "latex_escape", "render", "report_table",
           "wilson_interval", "write_report", "write_summary"]

# The report's tables, derived from the metric registry (fluidbench.bench.metrics.METRIC_REGISTRY): a metric is
# added there, never here.
_SUMMARISED = tuple(m for m in METRIC_REGISTRY if m.summary is not None)
#: Metrics summarised by median, IQR and a bootstrap interval of the median, in table order.
METRICS: tuple[str, ...] = tuple(m.name for m in _SUMMARISED)
#: Times: over valid runs only (fluidbench.analysis.stats.VALID_TIME_RULE): a failed run has no time.
VALID_RUN_METRICS: frozenset[str] = frozenset(m.name for m in _SUMMARISED if m.summary == "valid")
#: Work counters over every eligible run (a failed run still made its checks and field evaluations).
ALL_RUN_METRICS: frozenset[str] = frozenset(m.name for m in _SUMMARISED if m.summary == "all")
#: Derived metrics: name -> the run column it is computed from, failures censored at budget_s (stats.CENSORED_RULE).
CENSORED: dict[str, str] = {m.name: m.censored_from for m in _SUMMARISED if m.censored_from is not None}
#: The metric columns of a LaTeX table by default (with the keys and rates it fits a column once scaled).
LATEX_METRICS: tuple[str, ...] = ("time_s", "time_censored_s", "path_length", "smoothness")
#: Columns where larger is better; every other marked column is better when smaller.
HIGHER_IS_BETTER: frozenset[str] = frozenset({"success_rate", "valid_rate"}) | frozenset(
    f"{m.name}_median" for m in _SUMMARISED if m.higher_is_better)
#: The columns ``best_marks`` compares (field_evals and models describe the fluid planner's work: not compared).
MARKED_COLUMNS: tuple[str, ...] = ("success_rate", "valid_rate") + tuple(
    f"{m.name}_median" for m in _SUMMARISED if m.marked)
#: Marked columns compared only between presets with the same checker (a check costs what its checker costs).
PER_CHECKER: frozenset[str] = frozenset(f"{m.name}_median" for m in _SUMMARISED if m.per_checker)
#: Absolute tolerances of marked columns: values this close to the best are tied with it.
ABS_TOL: dict[str, float] = {f"{m.name}_median": m.tolerance for m in _SUMMARISED if m.tolerance}

#: Human headers (unit included) for the rendered tables; time is shown in ms.
HEADERS: dict[str, str] = {"success_rate": "success", "valid_rate": "valid", **{m.name: m.header for m in _SUMMARISED}}
_SCALE = {m.name: m.scale for m in _SUMMARISED if m.scale != 1.0}
#: ``by`` of report_table -> the key columns of a row before ``preset`` (a query is keyed by its problem too).
GROUPINGS: dict[str, tuple[str, ...]] = {
    "family": ("family",), "problem": ("family", "problem"), "query": ("family", "problem", "query"),
    "tier": ("family", "tier")}


# --------------------------------------------------------------------------------------------- statistics


def _median_iqr(x: np.ndarray) -> tuple[float, float]:
    if x.size == 0:
        return (math.nan, math.nan)
    q25, q50, q75 = np.percentile(x, [25, 50, 75])
    return (float(q50), float(q75 - q25))


# --------------------------------------------------------------------------------------------- the table


def _key_columns(by: str) -> list[str]:
    if by not in GROUPINGS:
        raise ValueError(f"unknown grouping {by!r}; use {', '.join(GROUPINGS)}")
    return [*GROUPINGS[by], "preset"]


def _bool(series: pd.Series, default: bool) -> np.ndarray:
    return series.astype("boolean").fillna(default).to_numpy(dtype=bool)


def _finite(values) -> np.ndarray:
    arr = _as_float(values)
    return arr[np.isfinite(arr)]


def report_table(runs: pd.DataFrame, by: str = "problem", n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """Tidy summary: one row per (family, problem, preset) (by="problem"), per (family, problem, query, preset)
    (by="query"), per (family, preset) (by="family", pooling the family's problems and queries) or per
    (family, tier, preset) (by="tier", the queries' difficulty tiers; runs without a tier are left out).

    Eligible runs are those on queries labelled solvable or unlabelled (solvable NA counts as solvable); queries
    labelled solvable=False are left out entirely, and a group with no eligible run gets no row.

    Columns: the keys; ``runs`` (eligible runs); ``valid_runs`` (solved AND passing the strict FCL re-check);
    ``success_rate`` = solved runs / runs with its Wilson 95 % interval ``success_lo``/``success_hi``;
    ``valid_rate`` = valid_runs / runs, with ``valid_lo``/``valid_hi``; for each metric M in METRICS: ``M_median``,
    ``M_iqr`` (q75 - q25) and the bootstrap 95 % interval of the median ``M_lo``/``M_hi`` (seeded, so reproducible).
    Times (time_s, first_solution_s, setup_s) are taken over valid runs only, so a group without a valid run has
    none (stats.VALID_TIME_RULE); ``time_censored_s`` is time_s over every run with a failed or invalid run counted
    as its budget_s (stats.CENSORED_RULE), its median equal to ``budget_s`` (the group's largest budget) when more
    than half the runs failed; checks, field_evals and models over every run (work spent); the path metrics
    (path_length, path_length_simplified, ee_path_length, smoothness, clearance_min) over solved runs. NaN values
    are dropped before every statistic; a statistic over no value is NaN. Rows are sorted by the keys (query before
    preset, so the presets compared for one query are adjacent).
    """
    keys = _key_columns(by)
    missing = [k for k in keys if k not in runs]
    if missing:
        raise InputError("command line", "--by", f"the run table has no {', '.join(missing)} column "
                                                 f"(report --by {by} needs it)")
    eligible = runs[_bool(runs["solvable"], True)] if "solvable" in runs else runs
    if by == "tier":
        eligible = eligible[eligible["tier"].notna().to_numpy(dtype=bool)]
    # whole columns converted once; each group then takes its rows by position (pandas per group is ~100x slower)
    solved_all = solved_mask(eligible)
    valid_all = valid_mask(eligible)
    budget_all = _as_float(eligible["budget_s"]) if "budget_s" in eligible else np.full(len(eligible), np.nan)
    values = {m: _as_float(eligible[m]) for m in METRICS if m in eligible}
    values.update({m: censored_times(values[col], valid_all, budget_all)
                   for m, col in CENSORED.items() if col in values})
    checker_all = eligible["checker"].to_numpy(dtype=object) if "checker" in eligible else None
    rows = []
    key_values = eligible[keys].to_numpy(dtype=object)
    for positions in _positions(eligible.groupby(keys, sort=True, dropna=False).ngroup().to_numpy()):
        key = key_values[positions[0]]
        solved = solved_all[positions]
        valid = valid_all[positions]
        n = len(positions)
        row: dict = dict(zip(keys, key))
        row["runs"] = n
        row["valid_runs"] = int(valid.sum())
        checkers = pd.Series(checker_all[positions]).dropna().astype(str).unique() if checker_all is not None else []
        row["checker"] = ",".join(sorted(checkers)) if len(checkers) else pd.NA
        s_lo, s_hi = wilson_interval(int(solved.sum()), n)
        v_lo, v_hi = wilson_interval(int(valid.sum()), n)
        budgets = budget_all[positions]
        row.update(success_rate=solved.mean(), success_lo=s_lo, success_hi=s_hi,
                   valid_rate=valid.mean(), valid_lo=v_lo, valid_hi=v_hi,
                   budget_s=float(np.nanmax(budgets)) if np.isfinite(budgets).any() else math.nan)
        for metric in METRICS:
            if metric not in values:
                x = np.empty(0)
            else:
                col = values[metric][positions]
                x = _finite(col if metric in ALL_RUN_METRICS else col[valid] if metric in VALID_RUN_METRICS
                            else col[solved])
            med, iqr = _median_iqr(x)
            lo, hi = bootstrap_median_ci(x, n_boot=n_boot, seed=seed)
            row.update({f"{metric}_median": med, f"{metric}_iqr": iqr, f"{metric}_lo": lo, f"{metric}_hi": hi})
        rows.append(row)
    columns = keys + ["runs", "valid_runs", "checker", "success_rate", "success_lo", "success_hi", "valid_rate",
                      "valid_lo", "valid_hi", "budget_s"] + [
        f"{m}_{s}" for m in METRICS for s in ("median", "iqr", "lo", "hi")]
    table = pd.DataFrame(rows, columns=columns)
    for k in keys:
        table[k] = table[k].astype("string")
    table["runs"] = table["runs"].astype("int64")
    table["valid_runs"] = table["valid_runs"].astype("int64")
    table["checker"] = table["checker"].astype("string")
    for c in columns[len(keys) + 3:]:
        table[c] = table[c].astype(float)
    return table.reset_index(drop=True)


def _positions(codes: np.ndarray) -> list[np.ndarray]:
    """Row positions of each group, in group order, from each row's group number (``GroupBy.ngroup``: the order
    in which iterating the groupby meets the groups)."""
    order = np.argsort(codes, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(codes[order])) + 1) if len(codes) else []


def _group_keys(table: pd.DataFrame) -> list[str]:
    """The columns whose values form one comparison group of a report table (its keys without preset)."""
    return [c for c in ("family", "tier", "problem", "query") if c in table.columns]


def best_marks(table: pd.DataFrame, rtol: float = 1e-9) -> pd.DataFrame:
    """Boolean frame (table's index x MARKED_COLUMNS): True where a row holds the best value of its group.

    Groups are the table's keys without preset: (family, problem), (family, problem, query) or (family). Best = highest
    success_rate / valid_rate / clearance_min_median, lowest of the other medians; ties (within rtol, or within
    ABS_TOL for smoothness) are all marked; NaN is never best; a preset that solved nothing is never best (its
    time is not the time of a solution); checks are compared only among presets with the same checker; a group
    with a single candidate has nothing to compare and gets no mark.
    ``marks.loc[row, column]`` answers one cell (``marks.stack().to_dict()`` gives a {(row, column): bool} dict).
    """
    cols = [c for c in MARKED_COLUMNS if c in table.columns]
    marks = pd.DataFrame(False, index=table.index, columns=cols)
    if table.empty:
        return marks
    group = table.groupby(_group_keys(table), sort=False, dropna=False).ngroup().to_numpy()
    solved = (table["success_rate"].to_numpy(dtype=float, na_value=np.nan) > 0 if "success_rate" in table
              else np.ones(len(table), dtype=bool))
    checker = (table["checker"].astype("string").fillna("").to_numpy(dtype=object) if "checker" in table
               else np.full(len(table), "", dtype=object))
    for col in cols:
        v = table[col].to_numpy(dtype=float, na_value=np.nan)
        ok = np.isfinite(v) & (True if col in ("success_rate", "valid_rate") else solved)
        by = [group, checker] if col in PER_CHECKER else [group]  # a row's comparison group
        candidates = pd.Series(np.where(ok, v, np.nan)).groupby(by, sort=False)
        size = candidates.transform("size").to_numpy()  # rows in the group, candidates or not
        best = candidates.transform("max" if col in HIGHER_IS_BETTER else "min").to_numpy(dtype=float)
        marks[col] = ok & (size >= 2) & np.isclose(v, best, rtol=rtol, atol=ABS_TOL.get(col, 0.0))
    return marks


# --------------------------------------------------------------------------------------------- rendering


def _rate(v: float) -> str:
    return f"{v:.2f}" if np.isfinite(v) else ""


def _cell(point: str, lo: str, hi: str, bold, missing: str) -> str:
    if not point:
        return missing
    point = bold(point)
    return f"{point} [{lo}, {hi}]" if lo and hi else point


def _display(table: pd.DataFrame, marks: pd.DataFrame, bold, missing: str, metrics: Sequence[str], iqr: bool,
             escape=lambda s: s) -> pd.DataFrame:
    keys = [c for c in ("family", "tier", "problem", "query", "preset") if c in table.columns]
    out = pd.DataFrame(index=table.index)
    for k in keys:
        out[escape(k)] = [escape(str(v)) if not pd.isna(v) else missing for v in table[k]]
    out[escape("runs")] = table["runs"].astype(str)
    if "checker" in table.columns:
        out[escape("checker")] = [escape(str(v)) if not pd.isna(v) else missing for v in table["checker"]]
    plain = lambda s: s  # noqa: E731
    column = lambda name: table[name].to_numpy(dtype=float, na_value=np.nan)  # noqa: E731
    marked = lambda name: (marks[name].to_numpy(dtype=bool) if name in marks.columns  # noqa: E731
                           else np.zeros(len(table), dtype=bool))
    for rate, stem in (("success_rate", "success"), ("valid_rate", "valid")):
        out[escape(HEADERS[rate])] = [
            _cell(_rate(r), _rate(lo), _rate(hi), bold if best else plain, missing)
            for r, lo, hi, best in zip(column(rate), column(f"{stem}_lo"), column(f"{stem}_hi"), marked(rate))]
    if "valid_runs" in table.columns:  # the n of every time column (times are over valid runs only)
        out[escape("valid n")] = table["valid_runs"].astype(str)
    budget = column("budget_s") if "budget_s" in table.columns else np.full(len(table), np.nan)
    for m in metrics:
        scale = _SCALE.get(m, 1.0)
        col = f"{m}_median"
        cells = []
        for v, lo, hi, best, b in zip(column(col) * scale, column(f"{m}_lo") * scale, column(f"{m}_hi") * scale,
                                      marked(col), budget * scale):
            d = _decimals(v)  # the interval is printed to the median's precision
            point = _num(v, d)
            if m in CENSORED and point and np.isfinite(b) and v >= b:  # more than half the runs failed
                point = f">= {_num(b)}"
            cells.append(_cell(point, _num(lo, d), _num(hi, d), bold if best else plain, missing))
        out[escape(HEADERS[m])] = cells
        if iqr:
            out[escape(HEADERS[m].replace(" (", " IQR (", 1) if "(" in HEADERS[m] else HEADERS[m] + " IQR")] = [
                _num(v * scale) or missing for v in table[f"{m}_iqr"]]
    return out


def render(table: pd.DataFrame, fmt: str = "md", metrics: Sequence[str] | None = None, iqr: bool | None = None) -> str:
    """The report table as text.

    md: a pipe table (DataFrame.to_markdown); cells are ``point [lo, hi]`` (rate with its Wilson interval, median
    with its bootstrap interval), the best value per group in **bold**, IQR columns beside each metric (``iqr``),
    time in ms, '-' where there is no value. latex: the same cells as a booktabs tabular (needs \\usepackage{booktabs}
    and graphicx), best in \\textbf{}, a \\midrule between comparison groups, scaled to \\linewidth by \\resizebox so
    it fits the column (or page) it is put in. csv: the raw tidy table, full precision, seconds.
    ``metrics`` picks the metric columns shown in md/latex (default: every METRICS column for md, LATEX_METRICS for
    latex); ``iqr`` the IQR columns (default: md yes, latex no).
    """
    if fmt not in ("md", "latex"):
        return render_table(table, fmt)  # csv (another format: the renderer's ValueError)
    metrics = (LATEX_METRICS if fmt == "latex" else METRICS) if metrics is None else metrics
    iqr = fmt != "latex" if iqr is None else iqr
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise ValueError(f"unknown metrics {unknown}; known: {list(METRICS)}")
    marks = best_marks(table)
    n_keys = sum(c in table.columns for c in ("family", "tier", "problem", "query", "preset"))
    if fmt == "md":
        shown = _display(table, marks, lambda s: f"**{s}**", "-", metrics, iqr)
        return render_table(shown, "md", "l" * n_keys + "r" * (shown.shape[1] - n_keys), padded=True)
    shown = _display(table, marks, lambda s: rf"\textbf{{{s}}}", "--", metrics, iqr, escape=latex_escape)
    return render_table(shown, "latex", "l" * n_keys + "r" * (shown.shape[1] - n_keys), escape=False, resize=True,
                        groups=list(table[_group_keys(table)].itertuples(index=False, name=None)))


SUMMARY_HEADER = """\
# fluidbench report

One row per {rows} and preset, over queries labelled solvable or unlabelled (queries labelled
unsolvable are left out). `runs` = those runs. `success` = solved (EXACT_SOLUTION) / runs and `valid` = solved AND
passing the harness's strict FCL re-check / runs, each with its Wilson 95 % interval `[lo, hi]`; `valid n` = the
valid runs, the n of every time column. Metric cells are `median [lo, hi]` with a seeded bootstrap 95 % interval of
the median, and the IQR column beside it. {valid_time}. Time to valid: {censored}. Checks, field evals and models
over all runs; the path metrics (lengths in rad, end-effector length and clearance in m, smoothness unitless, lower
is smoother) over solved runs. `checker` = the validity checker used while planning (fcl, exact, none). **Bold** =
best preset of its {group} (highest rates and clearance, lowest of the rest; ties all bold; smoothness within 1
counts as a tie; checks only among presets with the same checker; a preset that solved nothing is never bold; field
evals and models describe the fluid planner's work and are not marked). '-' = no value. Columns: docs/results.md.

"""
SUMMARY_FILES: dict[str, str] = {
    "problem": "summary.md", "query": "summary_by_query.md", "family": "summary_by_family.md",
    "tier": "summary_by_tier.md"}
"""The markdown summary each grouping writes into a result folder."""
_SUMMARY_ROWS = {"problem": "family, problem", "query": "family, problem, query", "family": "family",
                 "tier": "family, difficulty tier"}
#: What the compact summary (``render_compact``: what ``fluidbench run`` prints) shows per preset.
COMPACT_METRICS: tuple[str, ...] = ("time_s", "time_censored_s", "path_length_simplified", "smoothness")
_COMPACT_HEADERS = {"time_s": "time ms", "time_censored_s": "to valid ms", "path_length_simplified": "length rad",
                    "smoothness": "smooth"}


def render_compact(table: pd.DataFrame) -> str:
    """A report table (by="problem") as short text blocks, one per problem, at most 100 columns wide: preset, valid
    runs / runs, and the medians of COMPACT_METRICS (no intervals: the full table is summary.md)."""
    blocks = []
    for (family, problem), rows in table.groupby(["family", "problem"], sort=True, dropna=False):
        shown = pd.DataFrame({"preset": rows["preset"].astype(str).str.slice(0, 28),
                              "valid": [f"{v}/{n}" for v, n in zip(rows["valid_runs"], rows["runs"])]})
        for m in COMPACT_METRICS:
            scale = _SCALE.get(m, 1.0)
            cells = []
            for v, b in zip(rows[f"{m}_median"].to_numpy(float) * scale, rows["budget_s"].to_numpy(float) * scale):
                cell = _num(v) or "-"
                cells.append(f">= {_num(b)}" if m in CENSORED and np.isfinite(b) and np.isfinite(v) and v >= b
                             else cell)
            shown[_COMPACT_HEADERS[m]] = cells
        text = shown.to_string(index=False)
        blocks.append(f"{problem} ({family})\n{text}")
    return "\n\n".join(blocks)


def write_report(dir: Path, fmt: str = "md", by: str = "problem", metrics: Sequence[str] | None = None) -> str:
    """Read DIR/runs.parquet, build the report table (grouped ``by``) and render it in fmt; return the text.

    ``metrics`` picks the metric columns of md and LaTeX (None: render's defaults). For md the full table (every metric,
    with a short header explaining the columns) is also written to DIR/SUMMARY_FILES[by], so that the per-query and
    per-family views do not replace the main summary.md.
    """
    dir = Path(dir)
    path = dir / "runs.parquet"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no run table (run a suite first)")
    table = report_table(pd.read_parquet(path), by=by)
    if fmt == "md":
        full = write_summary(dir, table, by)
        return full if metrics is None else render(table, "md", metrics=metrics)
    return render(table, fmt, metrics=metrics)


def write_summary(dir: Path, table: pd.DataFrame, by: str = "problem") -> str:
    """Render a report table as markdown into DIR/SUMMARY_FILES[by]; return the table text."""
    text = render(table, "md")
    header = SUMMARY_HEADER.format(rows=_SUMMARY_ROWS[by], group=GROUPINGS[by][-1],
                                   valid_time=VALID_TIME_RULE[0].upper() + VALID_TIME_RULE[1:], censored=CENSORED_RULE)
    (Path(dir) / SUMMARY_FILES[by]).write_text(header + text + "\n", encoding="utf-8")
    return text
