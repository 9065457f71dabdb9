"""Compact tables of a sweep: for each preset and level of one axis (a difficulty tier, or the arm's number of links),
the share of valid runs and the median solve time of the valid runs (docs/results.md, "By difficulty").

What README.md and docs/findings.md show of `fluidbench run` on the committed families (`fluidbench report DIR
--format tiers [--by family]`) and of `fluidbench dof` (`fluidbench report DIR --format links`). Rates and times
follow the shared statistics (:mod:`fluidbench.analysis.stats`): a run counts as valid only when the harness's strict
re-check accepted its path, a time is a valid run's time, and a cell without a valid run shows no time. Runs without
a level (queries labelled unsolvable, unlabelled queries) are left out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from fluidbench.analysis.render import render_table
from fluidbench.analysis.stats import as_float, number_text, valid_mask
from fluidbench.world.difficulty import TIERS

__all__ = ["level_table", "links_table", "render_level_table", "render_tier_table", "tier_table"]

MS_PER_S = 1e3


def level_table(runs: pd.DataFrame, column: str, levels: Sequence[object], by_family: bool = False) -> pd.DataFrame:
    """One row per preset (per (family, preset) with by_family) and, for every level of ``column`` that some run
    has (in the order of ``levels``), the columns ``<level>_runs``, ``<level>_valid`` (share of runs, 0-1) and
    ``<level>_time_ms`` (median solve time of the valid runs, milliseconds; NaN without one). Rows sorted by
    family, then preset; ``table.attrs["levels"]`` holds the levels shown."""
    missing = [c for c in (column, "preset", "time_s", "valid", "status") if c not in runs.columns]
    if by_family and "family" not in runs.columns:
        missing.append("family")
    if missing:
        raise ValueError(f"the run table has no {', '.join(missing)} column (a {column} table needs it)")
    leveled = runs[runs[column].notna().to_numpy(dtype=bool)]
    if leveled.empty:
        raise ValueError(f"no run has a {column}")
    valid = valid_mask(leveled)
    times = as_float(leveled["time_s"]) * MS_PER_S
    keys = ["family", "preset"] if by_family else ["preset"]
    shown = [level for level in levels if (leveled[column] == level).any()]
    rows = []
    for key, group in leveled.groupby(keys, sort=True):
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        positions = leveled.index.get_indexer(group.index)
        for level in shown:
            at = positions[(group[column] == level).to_numpy()]
            ok = valid[at]
            row[f"{level}_runs"] = len(at)
            row[f"{level}_valid"] = ok.mean() if len(at) else np.nan
            row[f"{level}_time_ms"] = float(np.median(times[at][ok])) if ok.any() else np.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    table.attrs["levels"] = shown
    return table


def tier_table(runs: pd.DataFrame, by_family: bool = False) -> pd.DataFrame:
    """:func:`level_table` over the difficulty tiers (the ``tier`` column), easiest first."""
    try:
        return level_table(runs, "tier", TIERS, by_family)
    except ValueError as error:
        if str(error) == "no run has a tier":
            raise ValueError("no run has a tier: label the problems first (fluidbench problems label)") from None
        raise


def links_table(runs: pd.DataFrame) -> pd.DataFrame:
    """:func:`level_table` over the arm's number of links (the ``dof`` column of
    :func:`fluidbench.analysis.dof_fit.dof_runs`), fewest first."""
    if "dof" not in runs.columns:
        raise ValueError("the run table has no dof column (a links table needs it)")
    return level_table(runs, "dof", sorted(int(n) for n in runs["dof"].dropna().unique()))


def _cell(runs: int, valid: float, time_ms: float) -> str:
    if not runs:
        return ""
    time = f"{number_text(time_ms)} ms" if np.isfinite(time_ms) else "-"
    return f"{100 * valid:.0f} % · {time}"


def render_level_table(table: pd.DataFrame, label: Callable[[object], str] = str) -> str:
    """A level table as markdown: per level a cell "valid % · median ms" (valid share of runs; median solve time of
    the valid runs), headed by ``label(level)`` and the level's run count when every row has the same."""
    levels = table.attrs["levels"]
    keys = [c for c in ("family", "preset") if c in table.columns]
    headers = list(keys)
    for level in levels:
        counts = set(table[f"{level}_runs"].astype(int))
        headers.append(f"{label(level)} (n = {counts.pop()})" if len(counts) == 1 else label(level))
    cells = [[f"`{row[k]}`" if k == "preset" else str(row[k]) for k in keys]
             + [_cell(int(row[f"{v}_runs"]), row[f"{v}_valid"], row[f"{v}_time_ms"]) for v in levels]
             for _, row in table.iterrows()]
    return render_table(pd.DataFrame(cells, columns=headers), "md", "l" * len(keys) + "r" * len(levels))


def render_tier_table(table: pd.DataFrame) -> str:
    """:func:`render_level_table` of a tier table (headed by the tier names)."""
    return render_level_table(table)
