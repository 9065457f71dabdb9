"""Tidy result tables: the §8 run schema (one row per run) and the files a run writes (summaries: report.py).

Units are in the column names (_s seconds, _rad radians) or in COLUMN_DOCS; a value that does not exist is NaN (NA for
the boolean columns), never 0. The measured columns (their dtypes and docs) come from the metric registry
(fluidbench.bench.metrics.METRIC_REGISTRY): a metric added there is a column here, after the columns below.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.bench.metrics import METRIC_REGISTRY

_SCHEMA: tuple[str, ...] = (
    "suite", "family", "problem", "query", "solvable", "tier", "preset", "planner", "params", "seed", "run", "status",
    "solved", "valid", "message", "time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s", "first_solution_s",
    "path_length", "path_length_simplified", "ee_path_length", "smoothness", "smoothness_raw",
    "smoothness_simplified", "valid_simplified", "clearance_min", "checks", "waypoints", "resolution_rad",
    "checker", "field_evals", "models",
    # beyond the original run schema (all documented in docs/results.md)
    "budget_s", "strict_resolution_rad", "recheck_message", "info", "progress", "problem_file", "process_s",
    "setup_shared", "process_runs_before",
)
_RUN_METRICS = tuple(m for m in METRIC_REGISTRY if not m.derived)
COLUMNS: tuple[str, ...] = _SCHEMA + tuple(m.name for m in _RUN_METRICS if m.name not in _SCHEMA)
"""The run table's columns, in order: the run schema, then any registry metric beyond it."""
PATH_KEYS = ("suite", "problem", "query", "preset", "run")

COLUMN_DOCS: dict[str, str] = {
    "tier": "the query's difficulty tier from its problem file: trivial, easy, medium or hard (NA: none given)",
    **{m.name: m.description for m in _RUN_METRICS},
    "checker": "the validity checker the planner used while planning: fcl, exact (compiled planar geometry) or none",
    "resolution_rad": "motion-check resolution the planner used, rad (the strict re-check: strict_resolution_rad)",
    "valid": "the path passed the harness's strict FCL re-check (resolution_rad / 10 between waypoints)",
    "info": "planner counters as JSON (iterations, graph states, integration steps)",
    "progress": "JSON list of [time_s, best_cost_rad] samples recorded during solve (anytime planners)",
    "process_s": "the process costs on the run's way, s (not in time_s): fork to the process's first statement if it "
                 "was forked for this run, and the run's last statement to reaped if it ended with it; 0 for a run in a "
                 "process that had served others and lives on",
    "process_runs_before": "runs its process had served before this one (0: a fresh process; inline: this process's "
                           "count)",
    "setup_shared": "the run was forked from (or, inline, reused) a setup done once per (problem, preset): setup_s is "
                    "that setup's time, not paid by this run alone",
}

BOOL_COLUMNS = ("solvable", "solved", "valid", "setup_shared") + tuple(m.name for m in _RUN_METRICS if m.dtype == "bool")
INT_COLUMNS = ("seed", "run", "process_runs_before") + tuple(m.name for m in _RUN_METRICS if m.dtype == "int")
TEXT_COLUMNS = ("suite", "family", "problem", "query", "tier", "preset", "planner", "params", "status", "message",
                "checker", "recheck_message", "info", "progress", "problem_file")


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


def read_table(source: str | Path | pd.DataFrame, table: str, missing: str) -> pd.DataFrame:
    """A result table: ``source`` itself (a DataFrame), DIR/``table`` for a folder, or a .parquet / .csv file;
    FileNotFoundError "FILE: ``missing``" when there is none."""
    if isinstance(source, pd.DataFrame):
        return source
    path = Path(source)
    file = path / table if path.is_dir() else path
    if not file.is_file():
        raise FileNotFoundError(f"{file}: {missing}")
    return pd.read_parquet(file) if file.suffix == ".parquet" else pd.read_csv(file)


def _json_default(value: Any) -> Any:
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
