"""The difficulty table of a family sweep: for each preset and tier, the share of valid runs and the median solve
time of the valid runs, pooled over the families or one block per family (docs/results.md, "By difficulty").

What README.md and docs/findings.md show of `fluidbench run` on the committed families (`fluidbench report DIR
--format tiers [--by family]`). Rates and times follow the shared statistics (:mod:`fluidbench.analysis.stats`):
a run counts as valid only when the harness's strict re-check accepted its path, a time is a valid run's time, and a
cell without a valid run shows no time. Runs without a tier (queries labelled unsolvable, unlabelled queries) are
left out.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from fluidbench.analysis.stats import as_float, number_text, valid_mask
from fluidbench.world.difficulty import TIERS

__all__ = ["tier_table", "render_tier_table"]

MS_PER_S = 1e3


def tier_table(runs: pd.DataFrame, by_family: bool = False) -> pd.DataFrame:
    """One row per preset (per (family, preset) with by_family) and, for every tier present, the columns
    ``<tier>_runs``, ``<tier>_valid`` (share of runs, 0-1) and ``<tier>_time_ms`` (median solve time of the valid
    runs, milliseconds; NaN without one). Tiers in TIERS order; rows sorted by family, then preset."""
    missing = [c for c in ("tier", "preset", "time_s", "valid", "status") if c not in runs.columns]
    if by_family and "family" not in runs.columns:
        missing.append("family")
    if missing:
        raise ValueError(f"the run table has no {', '.join(missing)} column (a tier table needs it)")
    tiered = runs[runs["tier"].notna().to_numpy(dtype=bool)]
    if tiered.empty:
        raise ValueError("no run has a tier: label the problems first (fluidbench problems label)")
    valid = valid_mask(tiered)
    times = as_float(tiered["time_s"]) * MS_PER_S
    keys = ["family", "preset"] if by_family else ["preset"]
    tiers = [t for t in TIERS if (tiered["tier"] == t).any()]
    rows = []
    for key, group in tiered.groupby(keys, sort=True):
        row = dict(zip(keys, key if isinstance(key, tuple) else (key,)))
        positions = tiered.index.get_indexer(group.index)
        for tier in tiers:
            in_tier = positions[(group["tier"] == tier).to_numpy()]
            ok = valid[in_tier]
            row[f"{tier}_runs"] = len(in_tier)
            row[f"{tier}_valid"] = ok.mean() if len(in_tier) else np.nan
            row[f"{tier}_time_ms"] = float(np.median(times[in_tier][ok])) if ok.any() else np.nan
        rows.append(row)
    return pd.DataFrame(rows)


def _cell(runs: int, valid: float, time_ms: float) -> str:
    if not runs:
        return ""
    time = f"{number_text(time_ms)} ms" if np.isfinite(time_ms) else "-"
    return f"{100 * valid:.0f} % · {time}"


def render_tier_table(table: pd.DataFrame) -> str:
    """A tier table as markdown: per tier a cell "valid % · median ms" (valid share of runs; median solve time of
    the valid runs), the tier's run count in its header when every row has the same."""
    tiers = [c[: -len("_runs")] for c in table.columns if c.endswith("_runs")]
    keys = [c for c in ("family", "preset") if c in table.columns]
    headers = list(keys)
    for tier in tiers:
        counts = set(table[f"{tier}_runs"].astype(int))
        headers.append(f"{tier} (n = {counts.pop()})" if len(counts) == 1 else tier)
    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join([":--"] * len(keys) + ["--:"] * len(tiers)) + "|"]
    for _, row in table.iterrows():
        cells = [f"`{row[k]}`" if k == "preset" else str(row[k]) for k in keys]
        cells += [_cell(int(row[f"{t}_runs"]), row[f"{t}_valid"], row[f"{t}_time_ms"]) for t in tiers]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
