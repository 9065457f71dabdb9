"""Tidy result tables: the §8 run schema (one row per run), summaries, and the files a run writes.

Units are in the column names (_s seconds, _rad radians) or in COLUMN_DOCS; a value that does not exist is NaN (NA for
the boolean columns), never 0.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

COLUMNS: tuple[str, ...] = (
    "suite", "family", "problem", "query", "solvable", "preset", "planner", "params", "seed", "run", "status",
    "solved", "valid", "message", "time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s", "first_solution_s",
    "path_length", "path_length_simplified", "ee_path_length", "smoothness", "smoothness_raw",
    "smoothness_simplified", "valid_simplified", "clearance_min", "checks", "waypoints", "resolution_rad",
    # extensions beyond DESIGN §8
    "budget_s", "strict_resolution_rad", "recheck_message", "info", "progress", "problem_file", "process_s",
)
PATH_KEYS = ("suite", "problem", "query", "preset", "run")

COLUMN_DOCS: dict[str, str] = {
    "path_length": "C-space length of the returned path, rad",
    "path_length_simplified": "C-space length after the shared OMPL PathSimplifier stage, rad",
    "ee_path_length": "end-effector path length on the path resampled every 0.05 rad, m",
    "smoothness": "OMPL's PathGeometric::smoothness formula on the resampled path (lower is smoother)",
    "smoothness_raw": "the same formula on the returned waypoints, as OMPL reports it",
    "clearance_min": "minimum FCL distance between arm and obstacles along the resampled path, m",
    "checks": "validity-checker calls made by the planner during solve",
    "valid": "the path passed the harness's strict FCL re-check (resolution_rad / 10 between waypoints)",
    "info": "planner counters as JSON (iterations, graph states, integration steps)",
    "progress": "JSON list of [time_s, best_cost_rad] samples recorded during solve (anytime planners)",
    "process_s": "the run's own worker process: fork to first statement + last statement to reaped, s (not in time_s)",
}

BOOL_COLUMNS = ("solvable", "solved", "valid", "valid_simplified")
INT_COLUMNS = ("seed", "run", "checks", "waypoints")
TEXT_COLUMNS = ("suite", "family", "problem", "query", "preset", "planner", "params", "status", "message",
                "recheck_message", "info", "progress", "problem_file")


def to_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """Rows (dicts with the COLUMNS keys; missing keys become NA) -> a DataFrame with stable dtypes."""
    frame = pd.DataFrame(list(rows), columns=list(COLUMNS))
    for col in BOOL_COLUMNS:
        frame[col] = frame[col].astype("boolean")
    for col in INT_COLUMNS:
        frame[col] = pd.to_numeric(frame[col]).astype("Int64")
    for col in TEXT_COLUMNS:
        frame[col] = frame[col].astype("string")
    for col in set(COLUMNS) - set(BOOL_COLUMNS) - set(INT_COLUMNS) - set(TEXT_COLUMNS):
        frame[col] = pd.to_numeric(frame[col]).astype(float)
    return frame


def _rate(mask: pd.Series) -> float:
    return float(mask.fillna(False).astype(bool).mean()) if len(mask) else float("nan")


def summarize(runs: pd.DataFrame, by_query: bool = False) -> pd.DataFrame:
    """Per (family, problem, preset) over its queries and runs (or per query): rates and medians.

    success_rate = solved runs / runs on queries not labelled unsolvable; valid_rate = runs solved AND passing the
    strict FCL re-check / the same runs; time_s_median over all those runs; path medians over solved runs.
    """
    keys = ["family", "problem", "preset"] + (["query"] if by_query else [])
    eligible = runs[runs["solvable"].fillna(True).astype(bool)]
    out = []
    for key, group in eligible.groupby(keys, sort=True, dropna=False):
        solved = group[group["solved"].fillna(False).astype(bool)]
        out.append({
            **dict(zip(keys, key)),
            "runs": len(group),
            "success_rate": _rate(group["solved"]),
            "valid_rate": _rate(group["solved"].fillna(False) & group["valid"].fillna(False)),
            "time_s_median": group["time_s"].median(),
            "path_length_median": solved["path_length"].median(),
            "path_length_simplified_median": solved["path_length_simplified"].median(),
            "smoothness_median": solved["smoothness"].median(),
            "ee_path_length_median": solved["ee_path_length"].median(),
        })
    return pd.DataFrame(out)


def summary_markdown(summary: pd.DataFrame) -> str:
    """The summary as a markdown table (times in ms for reading, the column says so)."""
    shown = summary.copy()
    shown["time_ms_median"] = shown.pop("time_s_median") * 1e3
    order = [c for c in shown.columns if c not in ("time_ms_median",)]
    order.insert(order.index("valid_rate") + 1, "time_ms_median")
    return shown[order].to_markdown(index=False, floatfmt=".3g")


def paths_frame(rows: Sequence[dict[str, Any]]) -> pd.DataFrame:
    """The returned paths (waypoints in rad, as lists), keyed by PATH_KEYS; runs without a path are left out."""
    kept = [{**{k: row[k] for k in PATH_KEYS}, "path": row["path"]} for row in rows if row.get("path") is not None]
    return pd.DataFrame(kept, columns=[*PATH_KEYS, "path"])


def write_results(runs: pd.DataFrame, out_dir: Path, meta: dict[str, Any], paths: pd.DataFrame | None = None) -> None:
    """Write runs.parquet, runs.csv, meta.json (and paths.parquet) into out_dir; summary.md is report.write_report's."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if paths is not None:
        paths.to_parquet(out_dir / "paths.parquet", index=False)
    runs.to_parquet(out_dir / "runs.parquet", index=False)
    runs.to_csv(out_dir / "runs.csv", index=False)
    (out_dir / "meta.json").write_text(json.dumps(meta, indent=2, default=_json_default) + "\n", encoding="utf-8")


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
