"""``fluidbench plot DIR``: the chosen figure kinds of a result folder written into DIR/figures."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fluidbench.analysis.plots.cost import plot_cost_vs_time
from fluidbench.analysis.plots.cspace import cspace_grid, plot_cspace
from fluidbench.analysis.plots.layout import FORMATS, _group_key, _safe
from fluidbench.analysis.plots.summary import plot_metrics, plot_rates
from fluidbench.analysis.plots.workspace import _first_solved_paths, _load_run_problems, plot_paths
from fluidbench.analysis.style import preset_colors

__all__ = ["KINDS", "plot_all", "select_queries"]

KINDS = ("rates", "metrics", "cost-vs-time", "arm-frames", "cspace")
"""The figure kinds of ``fluidbench plot --kinds`` (``all``: every one)."""


def select_queries(runs: pd.DataFrame, by: str = "family", queries: Sequence[str] | None = None) -> pd.DataFrame:
    """The runs of the queries that get per-query figures: `queries` (each QUERY, in every problem that has it, or
    PROBLEM/QUERY), else every query with ``by="query"`` and none otherwise. KeyError for a name no run has."""
    _group_key(by)
    if queries is None:
        return runs if by == "query" else runs.iloc[0:0]
    query = runs["query"].astype(str)
    full = runs["problem"].astype(str) + "/" + query
    chosen = np.zeros(len(runs), dtype=bool)
    for name in queries:
        hit = (full if "/" in name else query).eq(str(name)).to_numpy(dtype=bool)
        if not hit.any():
            known = ", ".join(sorted(full.unique())[:4])
            raise KeyError(f"--queries: no query {name!r} in the runs (QUERY or PROBLEM/QUERY, e.g. {known})")
        chosen |= hit
    return runs[chosen]


def plot_all(result_dir: Path, formats: Sequence[str] = FORMATS, models: object = "exact", by: str = "family",
             kinds: Iterable[str] | None = None, queries: Sequence[str] | None = None) -> list[Path]:
    """Read DIR/runs.parquet (+ DIR/paths.parquet and the problem files) and write figures into DIR/figures.

    kinds: of KINDS (None: all). Summary figures (rates, metrics, pooled cost-vs-time) per family (``by="family"``)
    or problem (``"problem"``, ``"query"``); per-query figures (cost-vs-time, arm-frames, cspace) for the queries of
    :func:`select_queries` (``by="query"``: every query, as `fluidbench plot` did before it had options). Returns the
    files written, in a deterministic order.
    """
    kinds = tuple(KINDS if kinds is None else kinds)
    unknown = sorted(set(kinds) - set(KINDS))
    if unknown:
        raise ValueError(f"unknown figure kind {unknown[0]!r} (known: {', '.join(KINDS)})")
    result_dir = Path(result_dir)
    runs = pd.read_parquet(result_dir / "runs.parquet")
    per_query = select_queries(runs, by, queries)
    summary = "problem" if by == "query" else by
    out_dir = result_dir / "figures"
    written: list[Path] = []
    if "metrics" in kinds:
        written += plot_metrics(runs, out_dir, formats, by=summary)
    if "rates" in kinds:
        written += plot_rates(runs, out_dir, formats, by=summary)
    if "cost-vs-time" in kinds:
        written += [] if by == "query" else plot_cost_vs_time(runs, out_dir, formats, by=by)
        written += plot_cost_vs_time(per_query, out_dir, formats, by="query")
    if per_query.empty or not {"arm-frames", "cspace"} & set(kinds):
        return written
    paths_file = result_dir / "paths.parquet"
    paths = pd.read_parquet(paths_file) if paths_file.is_file() else pd.DataFrame(columns=["suite", "problem",
                                                                                           "query", "preset",
                                                                                           "run", "path"])
    problems = _load_run_problems(per_query, result_dir)
    if "arm-frames" in kinds:
        written += plot_paths(per_query, paths, out_dir, problems=problems, formats=formats)
    if "cspace" not in kinds:
        return written
    first = _first_solved_paths(per_query, paths)
    colors = preset_colors(runs["preset"].dropna())
    for name, problem in problems.items():
        if problem.dof != 3:
            continue
        grid = cspace_grid(problem)
        for query_name in sorted(per_query.loc[per_query["problem"] == name, "query"].dropna().unique()):
            by_preset = {preset: path for (p, q, preset), (_row, path) in first.items()
                         if p == name and q == query_name}
            try:
                query = problem.query(str(query_name))
            except KeyError:
                query = None
            written += plot_cspace(problem, by_preset, out_dir / f"cspace-{_safe(name)}-{_safe(query_name)}",
                                   models=models, query=query, grid=grid, colors=colors, formats=formats)
    return written
