"""The metric registry (fluidbench.bench.metrics.METRIC_REGISTRY): the run columns, the report's tables and the OMPL
export derived from it are what they were as literal tables (written out below), and a metric added to a registry
is computed by path_metrics with nothing else to change."""

from __future__ import annotations

import numpy as np
import pytest

from fluidbench.analysis import export as E
from fluidbench.analysis import report as R
from fluidbench.bench import results
from fluidbench.bench.metrics import METRIC_REGISTRY, SMOOTHNESS_FLOOR, Metric, metric, path_metrics
from fluidbench.world.problem import load_problem
from tests import ROOT

PAPER = load_problem(ROOT / "problems" / "paper_walls.toml")


def test_the_report_tables_are_the_literal_ones_they_replace():
    assert R.METRICS == ("time_s", "time_censored_s", "first_solution_s", "setup_s", "path_length",
                         "path_length_simplified", "ee_path_length", "smoothness", "clearance_min", "checks",
                         "field_evals", "models")
    assert R.VALID_RUN_METRICS == {"time_s", "first_solution_s", "setup_s"}
    assert R.ALL_RUN_METRICS == {"time_censored_s", "checks", "field_evals", "models"}
    assert R.CENSORED == {"time_censored_s": "time_s"}
    assert R.HIGHER_IS_BETTER == {"success_rate", "valid_rate", "clearance_min_median"}
    assert R.MARKED_COLUMNS == ("success_rate", "valid_rate") + tuple(
        f"{m}_median" for m in R.METRICS if m not in ("field_evals", "models"))
    assert R.PER_CHECKER == {"checks_median"}
    assert R.ABS_TOL == {"smoothness_median": SMOOTHNESS_FLOOR}
    assert R._SCALE == {"time_s": 1e3, "time_censored_s": 1e3, "first_solution_s": 1e3, "setup_s": 1e3}
    assert R.HEADERS == {
        "success_rate": "success", "valid_rate": "valid", "time_s": "time (ms)",
        "time_censored_s": "time to valid (ms, fail = budget)", "first_solution_s": "first solution (ms)",
        "setup_s": "setup (ms)", "path_length": "path length (rad)", "path_length_simplified": "simplified length (rad)",
        "ee_path_length": "EE path length (m)", "smoothness": "smoothness", "clearance_min": "min clearance (m)",
        "checks": "checks", "field_evals": "field evals", "models": "models"}


def test_the_run_schema_and_its_dtypes_are_the_literal_ones():
    assert results.COLUMNS == (
        "suite", "family", "problem", "query", "solvable", "tier", "preset", "planner", "params", "seed", "run",
        "status", "solved", "valid", "message", "time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s",
        "first_solution_s", "path_length", "path_length_simplified", "ee_path_length", "smoothness", "smoothness_raw",
        "smoothness_simplified", "valid_simplified", "clearance_min", "checks", "waypoints", "resolution_rad",
        "checker", "field_evals", "models", "budget_s", "strict_resolution_rad", "recheck_message", "info",
        "progress", "problem_file", "process_s", "setup_shared", "process_runs_before")
    assert set(results.BOOL_COLUMNS) == {"solvable", "solved", "valid", "valid_simplified", "setup_shared"}
    assert set(results.INT_COLUMNS) == {"seed", "run", "checks", "waypoints", "process_runs_before"}
    assert {m.name for m in METRIC_REGISTRY if not m.derived} <= set(results.COLUMNS)
    assert all(results.COLUMN_DOCS[m.name] == m.description for m in METRIC_REGISTRY if not m.derived)


def test_the_ompl_run_properties_are_the_literal_ones():
    by_name = {name: sql for name, sql, _ in E.RUN_PROPERTIES}
    assert by_name == {
        "time": "REAL", "cpu time": "REAL", "setup time": "REAL", "status": "ENUM", "solved": "BOOLEAN",
        "approximate solution": "BOOLEAN", "valid": "BOOLEAN", "solution length": "REAL",
        "solution segments": "INTEGER", "solution smoothness": "REAL", "solution smoothness resampled": "REAL",
        "solution clearance": "REAL", "end effector path length": "REAL", "first solution time": "REAL",
        "checks": "INTEGER", "recheck time": "REAL", "simplification time": "REAL",
        "simplified solution length": "REAL", "simplified solution smoothness": "REAL",
        "simplified valid": "BOOLEAN", "seed": "INTEGER", "run": "INTEGER"}
    assert [name for name, _, _ in E.RUN_PROPERTIES] == sorted(by_name)
    row = {"smoothness_raw": 3.0, "smoothness": 2.0, "path_length": 5.0, "waypoints": 4}
    value = {name: get(row) for name, _, get in E.RUN_PROPERTIES}
    assert (value["solution smoothness"], value["solution smoothness resampled"], value["solution length"],
            value["solution segments"]) == (3.0, 2.0, 5.0, 3)


def test_path_metrics_are_the_registry_metrics_with_a_compute():
    q = PAPER.query("paper")
    path = np.vstack([q.start, [0.0, -1.0, -1.0], q.goal])
    assert list(path_metrics(PAPER, path)) == [m.name for m in METRIC_REGISTRY if m.compute is not None] == [
        "path_length", "ee_path_length", "smoothness", "clearance_min", "smoothness_raw", "waypoints"]


def test_a_metric_added_to_a_registry_is_computed_with_the_others():
    """A joint-travel metric (the largest total rotation of any one joint, rad) as one more entry: path_metrics computes
    it beside the built-in ones, and its value is the closed form for a two-segment path."""
    travel = Metric("max_joint_travel", "rad", "max joint travel (rad)",
                    "largest total rotation of one joint along the returned path, rad",
                    lambda p: float(np.max(np.sum(np.abs(np.diff(p.path, axis=0)), axis=0))), summary="solved")
    q = PAPER.query("paper")
    middle = np.array([0.0, -1.0, -1.0])
    path = np.vstack([q.start, middle, q.goal])
    values = path_metrics(PAPER, path, registry=(*METRIC_REGISTRY, travel))
    expected = np.max(np.abs(middle - q.start) + np.abs(q.goal - middle))
    assert values["max_joint_travel"] == expected
    assert {k: v for k, v in values.items() if k != "max_joint_travel"} == path_metrics(PAPER, path)


def test_a_metric_is_found_by_name():
    assert metric("smoothness").tolerance == SMOOTHNESS_FLOOR and metric("clearance_min").higher_is_better
    with pytest.raises(KeyError, match="unknown metric 'nope' \\(known: time_s, "):
        metric("nope")
