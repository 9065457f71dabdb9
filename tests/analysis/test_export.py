"""fluidbench.analysis.export against the real parsers: OMPL's ompl_benchmark_statistics (in the ompl wheel) and plannerarena."""

from __future__ import annotations

import json
import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from fluidbench.analysis.export import (
    PLANNER_PREFIX,
    STATUS_LABELS,
    export_results,
    write_arena_db,
    write_ompl_log,
)
from fluidbench.bench.results import to_frame
from fluidbench.planning.contract import Status

NAN = float("nan")
META = {"host": "bench host", "started": "2026-12-13T10:00:00+00:00", "cpu": "Test CPU @ 2 GHz\n2 cores",
        "versions": {"fluidbench": "0.1.0", "ompl": "2.0.1"}}


def _row(query: str, preset: str, run: int, status: Status, **metrics) -> dict:
    solved = status == Status.EXACT_SOLUTION
    row = {
        "suite": "test", "family": "walls", "problem": "two walls", "query": query, "solvable": True,
        "preset": preset, "seed": 1 + run, "run": run, "status": status.name, "solved": solved,
        "budget_s": 0.5, "resolution_rad": 0.01, "time_s": 0.1 * (run + 1), "cpu_s": 0.09 * (run + 1),
        "setup_s": 0.002, "info": "{}", "progress": "[]", "message": "", "valid": solved if solved else None,
    }
    if preset == "rrtstar":
        row.update(planner="og.RRTstar", params=json.dumps({"range": 0.3, "goal_bias": 0.05}))
    else:
        row.update(planner="fluidbench.planning.fluid:FluidPlanner", params=json.dumps({"model": "exact", "recoveries": 3}))
    if solved:
        row.update(path_length=2.0 + run, smoothness=0.1 * run, smoothness_raw=0.2 + run, clearance_min=0.05,
                   checks=100 + run, waypoints=5 + run, path_length_simplified=1.5 + run,
                   smoothness_simplified=0.01, valid_simplified=True, simplify_s=0.003, recheck_s=0.004,
                   ee_path_length=1.25, first_solution_s=0.01)
    row.update(metrics)
    return row


def _runs() -> pd.DataFrame:
    rows = []
    for query in ("q1", "q2"):
        rows += [
            _row(query, "fluid", 0, Status.EXACT_SOLUTION, info=json.dumps({"steps": 120, "field_evals": 3.5})),
            _row(query, "fluid", 1, Status.EXACT_SOLUTION, info=json.dumps({"steps": 80, "field_evals": 2.0})),
            _row(query, "rrtstar", 0, Status.EXACT_SOLUTION, info=json.dumps({"graph_states": 42, "time": 7}),
                 progress=json.dumps([[0.1, math.inf], [0.2, 3.5], [0.3, 3.0], [0.3, 2.9]])),
            # a failed run: TIMEOUT, every metric missing, no progress samples
            _row(query, "rrtstar", 1, Status.TIMEOUT, checks=None, info=json.dumps({"graph_states": 99})),
            _row(query, "rrtstar", 2, Status.APPROXIMATE_SOLUTION, progress=json.dumps([[0.05, 4.0]])),
        ]
    return to_frame(rows)


def _parse_with_ompl_script(logs: list[Path], db: Path) -> sqlite3.Connection:
    """The real `ompl_benchmark_statistics -d DB LOG...` (OMPL's script, installed with the ompl wheel)."""
    done = subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(db),
                           *map(str, logs)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    conn = sqlite3.connect(db)
    conn.row_factory = sqlite3.Row
    return conn


def test_log_files_one_experiment_per_problem_query(tmp_path):
    logs = write_ompl_log(_runs(), tmp_path / "logs", meta=META)
    assert [p.name for p in logs] == ["two_walls.q1.log", "two_walls.q2.log"]
    text = logs[0].read_text()
    assert text.startswith("fluidbench version ")
    assert "Experiment two_walls.q1\n" in text and "Running on bench_host\n" in text
    assert "status|" + "|".join(STATUS_LABELS) + "\n" in text
    # a missing value is an empty field, as OMPL writes it
    assert "; ; " in text


def test_log_file_path_single_and_several(tmp_path):
    runs = _runs()
    one = runs[runs["query"] == "q1"]
    assert write_ompl_log(one, tmp_path / "a.log", experiment="mine") == [tmp_path / "a.log"]
    assert "Experiment mine\n" in (tmp_path / "a.log").read_text()
    several = write_ompl_log(runs, tmp_path / "b.log", experiment="mine")
    assert [p.name for p in several] == ["b.two_walls.q1.log", "b.two_walls.q2.log"]
    assert "Experiment mine.two_walls.q2\n" in several[1].read_text()
    with pytest.raises(ValueError, match="no runs"):
        write_ompl_log(runs.iloc[:0], tmp_path / "c.log")


def test_ompl_benchmark_statistics_parses_the_logs(tmp_path):
    logs = write_ompl_log(_runs(), tmp_path / "logs", meta=META)
    conn = _parse_with_ompl_script(logs, tmp_path / "bench.db")

    exps = conn.execute("SELECT * FROM experiments ORDER BY id").fetchall()
    assert [e["name"] for e in exps] == ["two_walls.q1", "two_walls.q2"]
    e = exps[0]
    assert e["version"] == "fluidbench 0.1.0" and e["hostname"] == "bench_host"
    assert e["timelimit"] == 0.5 and e["memorylimit"] is None and e["runcount"] == 3 and e["seed"] == "1"
    assert e["date"] == "2026-12-13T10:00:00+00:00" and e["cpuinfo"].startswith("Test CPU")
    assert "problem: two walls" in e["setup"] and "rrtstar: og.RRTstar" in e["setup"]
    assert e["totaltime"] == pytest.approx((0.1 + 0.2) + (0.1 + 0.2 + 0.3))  # one experiment's runs

    planners = conn.execute("SELECT * FROM plannerConfigs ORDER BY id").fetchall()
    assert [p["name"] for p in planners] == [PLANNER_PREFIX + "fluid", PLANNER_PREFIX + "rrtstar"]
    assert "algorithm = og.RRTstar" in planners[1]["settings"] and "range = 0.3" in planners[1]["settings"]

    enums = conn.execute("SELECT value, description FROM enums WHERE name = 'status' ORDER BY value").fetchall()
    assert [tuple(r) for r in enums] == [(s.value, STATUS_LABELS[s.value]) for s in Status]
    assert enums[Status.TIMEOUT.value]["description"] == "Timeout"

    runs = conn.execute(
        "SELECT runs.*, plannerConfigs.name AS planner FROM runs JOIN plannerConfigs ON plannerid = plannerConfigs.id "
        "WHERE experimentid = ? ORDER BY runs.id", (e["id"],)).fetchall()
    assert len(runs) == 5 and len(conn.execute("SELECT * FROM runs").fetchall()) == 10
    cols = runs[0].keys()
    for name in ("time", "solved", "status", "approximate_solution", "solution_length", "solution_smoothness",
                 "solution_clearance", "valid", "checks", "solution_segments", "simplified_solution_length",
                 "graph_states", "steps", "field_evals", "info_time", "seed", "run"):
        assert name in cols, name
    ok = runs[0]
    assert ok["planner"] == "geometric_fluid" and ok["status"] == Status.EXACT_SOLUTION.value
    assert ok["solved"] == 1 and ok["valid"] == 1 and ok["approximate_solution"] == 0
    assert ok["time"] == pytest.approx(0.1) and ok["solution_length"] == 2.0 and ok["solution_smoothness"] == 0.2
    assert ok["solution_segments"] == 4 and ok["checks"] == 100 and ok["steps"] == 120 and ok["field_evals"] == 3.5
    assert ok["graph_states"] is None  # only the rrtstar preset reports graph states
    timeout = runs[3]
    assert timeout["planner"] == "geometric_rrtstar" and timeout["status"] == Status.TIMEOUT.value
    assert timeout["solved"] == 0 and timeout["approximate_solution"] == 0 and timeout["time"] == pytest.approx(0.2)
    for name in ("valid", "solution_length", "solution_smoothness", "solution_clearance", "checks",
                 "solution_segments", "simplification_time"):
        assert timeout[name] is None, name
    assert timeout["graph_states"] == 99
    approx = runs[4]
    assert approx["status"] == Status.APPROXIMATE_SOLUTION.value and approx["approximate_solution"] == 1
    assert approx["solved"] == 0

    progress = conn.execute("SELECT * FROM progress WHERE runid = ? ORDER BY time", (runs[2]["id"],)).fetchall()
    assert [(p["time"], p["best_cost"]) for p in progress] == [(0.1, None), (0.2, 3.5), (0.3, 2.9)]
    assert conn.execute("SELECT COUNT(*) FROM progress WHERE runid = ?", (timeout["id"],)).fetchone()[0] == 0
    rows = conn.execute("SELECT time, best_cost FROM progress WHERE runid = ?", (approx["id"],)).fetchall()
    assert [tuple(r) for r in rows] == [(0.05, 4.0)]
    assert conn.execute("SELECT COUNT(*) FROM progress").fetchone()[0] == 2 * 4
    conn.close()


def test_missing_columns_do_not_break_the_log(tmp_path):
    runs = _runs().drop(columns=["progress", "info", "valid", "waypoints", "budget_s", "seed"])
    conn = _parse_with_ompl_script(write_ompl_log(runs, tmp_path / "logs"), tmp_path / "bench.db")
    row = conn.execute("SELECT * FROM runs LIMIT 1").fetchone()
    assert row["valid"] is None and row["solution_segments"] is None and row["solved"] == 1
    e = conn.execute("SELECT * FROM experiments LIMIT 1").fetchone()
    assert e["hostname"] == "UNKNOWN" and e["cpuinfo"] is None and e["timelimit"] is None
    assert conn.execute("SELECT COUNT(*) FROM progress").fetchone()[0] == 0
    conn.close()


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # shiny (a plannerarena dependency) warns on import
def test_planner_arena_loads_the_database(tmp_path):
    database = pytest.importorskip("plannerarena.database", reason="plannerarena (PyPI) is not installed")
    db = write_arena_db(_runs(), tmp_path / "arena.db", meta=META)
    data = database.load_database(db)

    assert data["problem_names"] == ["two_walls.q1", "two_walls.q2"]
    assert set(data["planner_configs"]["planner"].cast(str).to_list()) == {"fluid", "rrtstar"}
    runs = data["runs"]
    assert runs.height == 10
    assert set(runs["planner"].cast(str).to_list()) == {"fluid", "rrtstar"}
    for attr in ("time", "solved", "status", "approximate solution", "valid", "solution length", "checks",
                 "graph states"):
        assert attr in data["attributes"], attr
    assert sorted(runs["status"].to_list()) == sorted(
        [Status.EXACT_SOLUTION.value] * 6 + [Status.TIMEOUT.value, Status.APPROXIMATE_SOLUTION.value] * 2)

    enums = data["enums"].filter(data["enums"]["name"].cast(str) == "status").sort("value")
    assert enums["value"].to_list() == list(range(len(Status)))
    assert enums["description"].to_list() == list(STATUS_LABELS)

    progress = data["progress"]
    assert {"runid", "time", "best cost"} <= set(progress.columns)
    assert progress.height == 8
    joined = progress.join(runs.select("id", "planner", "experiment"), left_on="runid", right_on="id")
    assert set(joined["planner"].cast(str).to_list()) == {"rrtstar"}
    assert sorted(joined["best cost"].drop_nulls().to_list()) == [2.9, 2.9, 3.5, 3.5, 4.0, 4.0]

    # the views ompl_benchmark_statistics computes are there too; a second write replaces the file
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT COUNT(*) FROM bestPlannerConfigs").fetchone()[0] == 2
    write_arena_db(_runs(), db)
    assert database.load_database(db)["runs"].height == 10
    write_arena_db(_runs(), db, append=True)
    assert database.load_database(db)["runs"].height == 20


def test_export_results_folder(tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    _runs().to_parquet(out / "runs.parquet", index=False)
    (out / "meta.json").write_text(json.dumps(META))
    written = export_results(out, ompl_log=tmp_path / "x.log", arena_db=tmp_path / "x.db")
    assert [p.name for p in written] == ["x.two_walls.q1.log", "x.two_walls.q2.log", "x.db"]
    with sqlite3.connect(tmp_path / "x.db") as conn:
        assert conn.execute("SELECT hostname FROM experiments").fetchall() == [("bench_host",)] * 2
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 10
