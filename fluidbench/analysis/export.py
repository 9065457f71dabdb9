"""Export a run table (results.COLUMNS, one row per run) as OMPL benchmark logs and a Planner Arena database.

`write_ompl_log` writes the text format OMPL's `Benchmark::saveResultsToStream` writes and `ompl_benchmark_statistics`
(`ompl.tools.readBenchmarkLog`, shipped in every ompl>=2.0 wheel) parses; `write_arena_db` runs exactly that parser
over those logs, so the database is the one Planner Arena (`plannerarena.database.load_database`) expects.

One experiment per file
    The parser reads one experiment per file (one header, then the planners, then it closes the file), so every
    (problem, query) pair becomes its own experiment and its own .log file:
    - `path` ending in ".log" and the runs hold one (problem, query) pair: that file;
    - `path` ending in ".log" and several pairs: sibling files "<stem>.<problem>.<query>.log";
    - any other `path`: a directory (created) holding "<problem>.<query>.log" files.
    Characters other than letters, digits, ".", "_" and "-" become "_" in file names. The experiment name is
    "<problem>.<query>" (or `experiment`, or "<experiment>.<problem>.<query>" when there are several pairs) with
    whitespace replaced by "_": the parser keeps only the last word of the "Experiment" line.

What goes where (per experiment)
    header        "fluidbench version X" (meta["versions"], else the installed one); "Experiment NAME";
                  "0 experiment properties"; "Running on HOST" and "Starting at DATE" (meta["host"],
                  meta["started"]; "UNKNOWN" without meta); the setup block (suite, family, problem, query,
                  solvable, resolution_rad, budget_s, every preset's planner and params, package versions from
                  meta); the CPU block (meta["cpu"], omitted without it); the smallest seed as "random seed"; the largest budget_s as "seconds per run"; "nan MB per run" (no memory limit
                  is enforced: NULL in the database); the most runs of any preset as "runs per planner"; the sum of
                  time_s as "seconds spent to collect the data".
    enum          "status|Unknown status|Invalid start|...|Infeasible": Status values 0-9 in order. The labels are
                  PlannerStatus::asString's for 0-7; OMPL writes "Unknown status" for ABORT and INFEASIBLE too, here
                  they are "Abort" and "Infeasible".
    planners      one per preset, in order of first appearance, named "geometric_<preset>" (OMPL's convention;
                  Planner Arena strips the prefix). Common properties: "algorithm = <planner column>" and one
                  "<param> = <value>" line per key of the params JSON (the first run's, sorted by key).
    run properties (OMPL's names where OMPL has the quantity; a missing value is an empty field -> NULL)
                  time REAL <- time_s                    cpu time REAL <- cpu_s
                  setup time REAL <- setup_s             status ENUM <- Status[status].value
                  solved BOOLEAN <- solved (exact solution only, like OMPL's haveExactSolutionPath)
                  approximate solution BOOLEAN <- status == APPROXIMATE_SOLUTION
                  valid BOOLEAN <- valid (fluidbench's strict FCL re-check; OMPL's closest is "correct solution
                                  strict")
                  solution length REAL <- path_length    solution segments INTEGER <- waypoints - 1
                  solution smoothness REAL <- smoothness_raw (OMPL's formula on the returned waypoints, as OMPL
                                  reports it)
                  solution smoothness resampled REAL <- smoothness (fluidbench's headline smoothness)
                  solution clearance REAL <- clearance_min
                  end effector path length REAL <- ee_path_length
                  first solution time REAL <- first_solution_s
                  checks INTEGER <- checks               recheck time REAL <- recheck_s
                  simplification time REAL <- simplify_s
                  simplified solution length REAL <- path_length_simplified
                  simplified solution smoothness REAL <- smoothness_simplified
                  simplified valid BOOLEAN <- valid_simplified
                  seed INTEGER <- seed                   run INTEGER <- run
                  plus every numeric key of the info JSON seen in that preset's runs, lower-cased with "_" and
                  other separators as spaces ("graph_states" -> "graph states"), INTEGER when every value is
                  integral, else REAL; a name that clashes with the above, starts with a digit or is an SQL keyword
                  gets an "info " prefix. Text values are not exported (the parser splits rows on "; ").
    progress      only for presets with at least one progress sample: "best cost REAL" and "time REAL" (sorted,
                  as OMPL sorts them) from the progress JSON [time_s, best_cost], one line per run (empty for a run
                  without samples); a repeated time keeps its last sample (the database keys progress on
                  (run, time)); a non-finite cost is an empty field, a non-finite time drops the sample.

Numbers are written with repr (round-trip exact); NaN, NA and +-inf are empty fields, which the parser stores as NULL.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import sqlite3
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from fluidbench.bench.metrics import METRIC_REGISTRY
from fluidbench.bench.provenance import versions
from fluidbench.planning.contract import Status

PLANNER_PREFIX = "geometric_"

#: Status labels in value order: OMPL's PlannerStatus::asString for 0-7, then distinct labels for ABORT, INFEASIBLE.
STATUS_LABELS: tuple[str, ...] = (
    "Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout", "Approximate solution",
    "Exact solution", "Crash", "Abort", "Infeasible",
)
assert len(STATUS_LABELS) == len(Status) and all(s.value == i for i, s in enumerate(Status))

PROGRESS_PROPERTIES = ("best cost REAL", "time REAL")


def _status_value(value: Any) -> int | None:
    if _missing(value):
        return None
    try:
        return Status[str(value)].value
    except KeyError:
        try:
            return Status(int(str(value))).value
        except ValueError:
            return None


def _approximate(row: Mapping[str, Any]) -> bool | None:
    value = _status_value(row.get("status"))
    return None if value is None else value == Status.APPROXIMATE_SOLUTION.value


def _segments(row: Mapping[str, Any]) -> int | None:
    n = row.get("waypoints")
    return None if _missing(n) else int(n) - 1


def _col(name: str) -> Callable[[Mapping[str, Any]], Any]:
    return lambda row: row.get(name)


#: (property name, SQL type, value from a row) in OMPL's order (sorted by name): the outcome and key columns here,
#: every metric with an ``ompl_property`` from the metric registry (fluidbench.bench.metrics.METRIC_REGISTRY).
RUN_PROPERTIES: tuple[tuple[str, str, Callable[[Mapping[str, Any]], Any]], ...] = tuple(sorted((
    ("status", "ENUM", lambda row: _status_value(row.get("status"))),
    ("solved", "BOOLEAN", _col("solved")),
    ("approximate solution", "BOOLEAN", _approximate),
    ("valid", "BOOLEAN", _col("valid")),
    ("solution segments", "INTEGER", _segments),
    ("seed", "INTEGER", _col("seed")),
    ("run", "INTEGER", _col("run")),
    *((m.ompl_property[0], m.ompl_property[1], _col(m.name)) for m in METRIC_REGISTRY if m.ompl_property),
), key=lambda p: p[0]))

_RESERVED = {name for name, _, _ in RUN_PROPERTIES} | {"id", "experimentid", "plannerid"}


# ----------------------------------------------------------------------------------------------------------- values

def _missing(value: Any) -> bool:
    if value is None or value is pd.NA:
        return True
    try:
        return bool(pd.isna(value))
    except (TypeError, ValueError):
        return False


def _field(value: Any, sql_type: str) -> str:
    """One value as the log writes it; empty for missing or non-finite values."""
    if _missing(value):
        return ""
    if sql_type == "BOOLEAN":
        return "1" if bool(value) else "0"
    if sql_type in ("INTEGER", "ENUM"):
        return str(int(value))
    number = float(value)
    return repr(number) if math.isfinite(number) else ""


def _one_line(text: Any) -> str:
    return " ".join(str(text).split())


def _word(text: Any) -> str:
    """Text the parser reads as the last whitespace-separated token."""
    return "_".join(str(text).split()) or "UNKNOWN"


def _file_part(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]", "_", text) or "_"


def _block(text: str) -> str:
    """Text for a <<<| ... |>>> block: ends with a newline, no line starts with the closing token."""
    lines = [(" " + line if line.startswith("|>>>") else line) for line in str(text).splitlines()]
    return "".join(line + "\n" for line in lines)


def _json(text: Any, default: Any) -> Any:
    if _missing(text) or not str(text).strip():
        return default
    try:
        return json.loads(str(text))
    except ValueError:
        return default


def _sql_identifier_ok(name: str) -> bool:
    if not re.fullmatch(r"[a-z_][a-z0-9_]*", name):
        return False
    with contextlib.closing(sqlite3.connect(":memory:")) as conn:
        try:
            conn.execute(f"CREATE TABLE t (x INTEGER, {name} REAL)")
        except sqlite3.Error:
            return False
    return True


def _info_property(key: str) -> str:
    name = " ".join(re.sub(r"[^a-z0-9]+", " ", str(key).lower()).split()) or "unnamed"
    if name in _RESERVED or not _sql_identifier_ok(name.replace(" ", "_")):
        name = "info " + name
    return name


def _info_properties(infos: list[dict[str, Any]]) -> list[tuple[str, str, str]]:
    """(property name, SQL type, info key) for every numeric info key seen; sorted by property name."""
    keys: dict[str, list[float]] = {}
    for info in infos:
        for key, value in info.items():
            if isinstance(value, bool):
                value = int(value)
            if isinstance(value, (int, float)):
                keys.setdefault(str(key), []).append(float(value))
    out = {}
    for key, values in keys.items():
        name = _info_property(key)
        while name in out:
            name = "info " + name
        integral = all(math.isfinite(v) and v == int(v) for v in values)
        out[name] = ("INTEGER" if integral else "REAL", key)
    return [(name, t, key) for name, (t, key) in sorted(out.items())]


def _progress(text: Any) -> list[tuple[float, float]]:
    """[(time_s, best_cost)] with a repeated time keeping its last sample and non-finite times dropped."""
    by_time: dict[float, float] = {}
    for sample in _json(text, []) or []:
        try:
            t, c = float(sample[0]), float(sample[1])
        except (TypeError, ValueError, IndexError):
            continue
        if math.isfinite(t):
            by_time.pop(t, None)
            by_time[t] = c
    return list(by_time.items())


# ---------------------------------------------------------------------------------------------------------- the log

def _records(runs: pd.DataFrame) -> list[dict[str, Any]]:
    return [{k: (None if _missing(v) else v) for k, v in row.items()} for row in runs.to_dict("records")]


def _unique(values: list[Any]) -> list[Any]:
    return list(dict.fromkeys(v for v in values if not _missing(v)))


def _setup_text(rows: list[dict[str, Any]], presets: list[str], meta: Mapping[str, Any]) -> str:
    def show(name: str) -> str:
        return ", ".join(_one_line(v) for v in _unique([r.get(name) for r in rows])) or "unknown"

    lines = ["fluidbench run table exported as one OMPL benchmark experiment per (problem, query) pair"]
    for name in ("suite", "family", "problem", "query", "solvable", "resolution_rad", "budget_s"):
        lines.append(f"{name}: {show(name)}")
    lines.append("presets (preset: planner params):")
    for preset in presets:
        first = next(r for r in rows if r.get("preset") == preset)
        lines.append(f"  {_one_line(preset)}: {_one_line(first.get('planner') or '')} "
                     f"{_one_line(first.get('params') or '{}')}")
    versions = meta.get("versions")
    if isinstance(versions, Mapping) and versions:
        lines.append("versions: " + ", ".join(f"{k} {v}" for k, v in versions.items()))
    for name in ("git_sha", "runs", "seed", "started", "finished"):
        if meta.get(name) is not None:
            lines.append(f"meta {name}: {_one_line(meta[name])}")
    return "\n".join(lines)


def _common_properties(first: dict[str, Any]) -> list[str]:
    lines = [f"algorithm = {_one_line(first.get('planner') or '')}"]
    params = _json(first.get("params"), {})
    if isinstance(params, Mapping):
        for key in sorted(params):
            value = params[key]
            shown = value if isinstance(value, str) else json.dumps(value)
            lines.append(f"{_one_line(key)} = {_one_line(shown)}")
    return lines


def _experiment_text(name: str, rows: list[dict[str, Any]], meta: Mapping[str, Any]) -> str:
    presets = _unique([r.get("preset") for r in rows])
    seeds = [int(r["seed"]) for r in rows if not _missing(r.get("seed"))]
    budgets = [float(r["budget_s"]) for r in rows
               if not _missing(r.get("budget_s")) and math.isfinite(float(r["budget_s"]))]
    times = [float(r["time_s"]) for r in rows
             if not _missing(r.get("time_s")) and math.isfinite(float(r["time_s"]))]
    by_preset = {p: [r for r in rows if r.get("preset") == p] for p in presets}
    for group in by_preset.values():
        group.sort(key=lambda r: (_sortable(r.get("run")), _sortable(r.get("seed"))))

    recorded = meta.get("versions")  # the version that produced the runs, else the one installed
    version = (recorded.get("fluidbench") if isinstance(recorded, Mapping) else None) or versions()["fluidbench"]
    out = [f"fluidbench version {version}", f"Experiment {_word(name)}", "0 experiment properties",
           f"Running on {_word(meta.get('host') or 'UNKNOWN')}",
           f"Starting at {_one_line(meta.get('started') or 'UNKNOWN')}",
           "<<<|", _block(_setup_text(rows, presets, meta)) + "|>>>"]
    if meta.get("cpu"):
        out += ["<<<|", _block(str(meta["cpu"])) + "|>>>"]
    out += [f"{min(seeds) if seeds else 0} is the random seed",
            f"{repr(max(budgets)) if budgets else 'nan'} seconds per run",
            "nan MB per run",
            f"{max(len(g) for g in by_preset.values())} runs per planner",
            f"{repr(math.fsum(times))} seconds spent to collect the data",
            "1 enum type",
            "status|" + "|".join(STATUS_LABELS),
            f"{len(presets)} planners"]
    for preset, group in by_preset.items():
        out.append(_one_line(PLANNER_PREFIX + str(preset)))
        common = _common_properties(group[0])
        out.append(f"{len(common)} common properties")
        out += common
        infos = [i if isinstance(i := _json(r.get("info"), {}), dict) else {} for r in group]
        extra = _info_properties(infos)
        props = sorted([(n, t, fn) for n, t, fn in RUN_PROPERTIES]
                       + [(n, t, (lambda info, k=k: info.get(k))) for n, t, k in extra], key=lambda p: p[0])
        extra_names = {n for n, _, _ in extra}
        out.append(f"{len(props)} properties for each run")
        out += [f"{n} {t}" for n, t, _ in props]
        out.append(f"{len(group)} runs")
        for row, info in zip(group, infos):
            fields = [_field(fn(info) if n in extra_names else fn(row), t) for n, t, fn in props]
            out.append("".join(f + "; " for f in fields))
        progress = [_progress(r.get("progress")) for r in group]
        if any(progress):
            out.append(f"{len(PROGRESS_PROPERTIES)} progress properties for each run")
            out += list(PROGRESS_PROPERTIES)
            out.append(f"{len(group)} runs")
            for samples in progress:  # values in PROGRESS_PROPERTIES order: best cost, time
                out.append("".join(f"{_field(c, 'REAL')},{_field(t, 'REAL')},;" for t, c in samples))
        out.append(".")
    return "\n".join(out) + "\n"


def _sortable(value: Any) -> tuple[int, Any]:
    return (1, 0) if _missing(value) else (0, value)


def _experiments(runs: pd.DataFrame) -> list[tuple[str, str, list[dict[str, Any]]]]:
    """[(problem, query, rows)] in order of first appearance."""
    rows = _records(runs)
    if not rows:
        raise ValueError("no runs to export")
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((str(row.get("problem")), str(row.get("query"))), []).append(row)
    return [(p, q, g) for (p, q), g in groups.items()]


def write_ompl_log(runs: pd.DataFrame, path: Path, experiment: str | None = None, *,
                   meta: Mapping[str, Any] | None = None) -> list[Path]:
    """Write the runs as OMPL benchmark logs, one experiment per (problem, query) pair; return the files written.

    `path` is a .log file (one pair; several pairs: sibling "<stem>.<problem>.<query>.log" files) or a directory
    (created; "<problem>.<query>.log" files). `experiment` names the experiment (a prefix when there are several).
    `meta` is the run's meta.json (host, started, cpu, versions), optional. See the module docstring for the format.
    """
    path = Path(path)
    meta = meta or {}
    groups = _experiments(runs)
    single = len(groups) == 1
    if path.suffix == ".log":
        path.parent.mkdir(parents=True, exist_ok=True)
    else:
        path.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for problem, query, rows in groups:
        pair = f"{problem}.{query}"
        name = experiment if (experiment and single) else (f"{experiment}.{pair}" if experiment else pair)
        if path.suffix == ".log":
            target = path if single else path.with_name(f"{path.stem}.{_file_part(pair)}.log")
        else:
            target = path / f"{_file_part(pair)}.log"
        stem, n = target.stem, 1
        while target in written:
            n += 1
            target = target.with_name(f"{stem}-{n}.log")
        target.write_text(_experiment_text(name, rows, meta), encoding="utf-8", newline="\n")
        written.append(target)
    return written


# ------------------------------------------------------------------------------------------------------ the database

def _parser() -> tuple[Callable[..., None], Callable[..., None]]:
    try:
        from ompl.tools import computeViews, readBenchmarkLog
    except ImportError:
        try:
            from ompl._benchmark_statistics import computeViews, readBenchmarkLog
        except ImportError as exc:
            raise RuntimeError("the installed ompl has no benchmark log parser (ompl.tools.readBenchmarkLog, "
                               "shipped with ompl>=2.0)") from exc
    return readBenchmarkLog, computeViews


def write_arena_db(runs: pd.DataFrame, path: Path, *, meta: Mapping[str, Any] | None = None,
                   append: bool = False) -> Path:
    """Write a Planner Arena SQLite database of the runs; return its path.

    The runs go through write_ompl_log into a temporary directory, then through OMPL's own parser
    (ompl.tools.readBenchmarkLog, then computeViews, as `ompl_benchmark_statistics -d path *.log` does), so the
    schema is exactly the one Planner Arena reads. An existing file is replaced unless `append`.
    """
    path = Path(path)
    read_log, compute_views = _parser()
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.exists() and not append:
        path.unlink()
    with tempfile.TemporaryDirectory(prefix="fluidbench-export-") as tmp:
        logs = write_ompl_log(runs, Path(tmp), meta=meta)
        with contextlib.redirect_stdout(io.StringIO()):  # the parser prints a line per file and planner
            read_log(str(path), [str(p) for p in logs], False)
            compute_views(str(path), False)
    return path


# ------------------------------------------------------------------------------------------------- a results folder

def read_runs(results_dir: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """The run table (runs.parquet, else runs.csv) and meta.json ({} if absent) of a results folder."""
    from fluidbench.bench.results import to_frame

    results_dir = Path(results_dir)
    if (results_dir / "runs.parquet").is_file():
        runs = pd.read_parquet(results_dir / "runs.parquet")
    elif (results_dir / "runs.csv").is_file():
        raw = pd.read_csv(results_dir / "runs.csv", keep_default_na=True)
        runs = to_frame([{k: (None if _missing(v) else v) for k, v in r.items()} for r in raw.to_dict("records")])
    else:
        raise FileNotFoundError(f"{results_dir}: no runs.parquet or runs.csv")
    meta_file = results_dir / "meta.json"
    meta = json.loads(meta_file.read_text(encoding="utf-8")) if meta_file.is_file() else {}
    return runs, meta


def export_results(results_dir: Path, ompl_log: Path | None = None, arena_db: Path | None = None) -> list[Path]:
    """`fluidbench export DIR --ompl-log FILE --arena-db FILE`: write what is asked for; return the files written."""
    runs, meta = read_runs(results_dir)
    written: list[Path] = []
    if ompl_log is not None:
        written += write_ompl_log(runs, Path(ompl_log), meta=meta)
    if arena_db is not None:
        written.append(write_arena_db(runs, Path(arena_db), meta=meta))
    return written
