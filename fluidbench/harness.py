"""The suite: problems x presets x queries x runs, timed and graded the same way for every planner.

The harness, never the planner, measures: time_s (perf_counter around solve), cpu_s (process time), setup_s (the
preset's per-problem setup, timed in the process that solves), checks (the shared Scene's counter during solve), then
re-checks every returned path at resolution_rad / strict_factor (recheck_s; :func:`recheck`), computes the path
metrics with metrics.path_metrics, and applies the same OMPL PathSimplifier stage to every solved path (simplify_s).

One run = :func:`execute`: seed OMPL's RNG with the run's seed (run i of a preset uses ``seed + i``), build the preset's
planner, set it up, solve, grade. :mod:`fluidbench.executor` runs each :func:`execute` in a fresh forked worker process
(isolation: ABORT / CRASH / TIMEOUT rows; reproducible OMPL seeds; ``process_s``), sequentially by default, on
``--jobs N`` local workers or on a Dask cluster; :mod:`fluidbench.store` appends every finished row to DIR/runs.jsonl
so a killed suite resumes. :func:`run_suite` ties them together.

Strict re-check (:func:`recheck`): the states FCL would check (every segment interpolated at the strict resolution,
exactly :meth:`fluidbench.scene.Scene.first_invalid`'s states) are screened with the exact planar clearance of
:mod:`fluidbench.geometry` (:func:`screen_clearance`: the same formulas, walls in a compiled loop); every state whose
clearance is below ``band_m`` (1e-4 m: 100x the band in which geometry and FCL are tested to agree) or not finite goes
to FCL, in path order, and FCL's verdict is final. Same states, verdicts and messages as :func:`recheck_fcl`, the plain
FCL-only re-check it is tested against, at ~1/20 of its cost (1.5 ms instead of 35 ms for an RRTConnect path of the
paper query: ~8600 states).
"""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numba
import numpy as np

from fluidbench.geometry import box_clearance
from fluidbench.metrics import path_length, path_metrics, smoothness
from fluidbench.planner import Planner, PlanResult, Status
from fluidbench.problem import Problem, Query
from fluidbench.registry import Preset
from fluidbench.scene import Wall

if TYPE_CHECKING:
    from fluidbench.executor import Executor
    from fluidbench.store import RunStore

ENDPOINT_TOL_RAD = 1e-6
RECHECK_BAND_M = 1e-4
"""States whose exact planar clearance is below this (m) are judged by FCL in the strict re-check."""
_RECHECK_CHUNK = 20_000

Row = dict[str, Any]
Key = tuple[str, str, str, str, int]
KEY_COLUMNS = ("suite", "problem", "query", "preset", "run")
"""A run's identity in the store and the final table (every run exactly once)."""
TIMING_COLUMNS = ("time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s", "first_solution_s", "process_s", "progress")
"""Columns that depend on timing; everything else in a row is reproducible for planners that stop at their first
solution (same seed, same table)."""


@dataclass(frozen=True)
class SuiteConfig:
    """How a suite runs: `runs` per (problem, query, preset), run i seeded `seed + i`, `budget_s` seconds per solve.

    grace_s: a solve still running at budget_s + grace_s is killed (TIMEOUT row); None = max(2 s, budget_s).
    setup_timeout_s / evaluate_timeout_s: the same limit for a planner's setup and for the harness's grading.
    strict_factor: the re-check runs at resolution_rad / strict_factor. recheck_band_m: see :func:`recheck`.
    """

    runs: int = 10
    budget_s: float = 1.0
    seed: int = 1
    suite: str = "default"
    strict_factor: float = 10.0
    simplify_time_s: float = 1.0
    metric_step_rad: float = 0.05
    grace_s: float | None = None
    setup_timeout_s: float = 300.0
    evaluate_timeout_s: float = 300.0
    recheck_band_m: float = RECHECK_BAND_M

    def __post_init__(self) -> None:
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError("runs must be an integer >= 1")
        if not (self.budget_s > 0 and math.isfinite(self.budget_s)):
            raise ValueError("budget must be a finite number of seconds > 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 1:
            raise ValueError("seed must be an integer >= 1 (OMPL replaces seed 0 by 1)")
        if self.grace_s is not None and not (self.grace_s >= 0 and math.isfinite(self.grace_s)):
            raise ValueError("grace must be a finite number of seconds >= 0")
        for name in ("setup_timeout_s", "evaluate_timeout_s", "strict_factor", "simplify_time_s", "metric_step_rad"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")
        if not self.recheck_band_m >= 0:
            raise ValueError("recheck_band_m must be >= 0")

    @property
    def grace(self) -> float:
        """Seconds a solve may overrun its budget before it is killed: grace_s, or max(2 s, budget_s)."""
        return max(2.0, self.budget_s) if self.grace_s is None else float(self.grace_s)

    @property
    def solve_limit_s(self) -> float:
        """budget_s + grace: the wall time after which a solve is killed."""
        return self.budget_s + self.grace


@dataclass(frozen=True)
class Job:
    """One run of one preset on one query."""

    problem: Problem
    query: Query
    preset: Preset
    run: int
    seed: int

    def key(self, suite: str) -> Key:
        """(suite, problem, query, preset, run): the run's identity (KEY_COLUMNS)."""
        return (suite, self.problem.name, self.query.name, self.preset.name, self.run)


def jobs(problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig) -> Iterator[Job]:
    """Every run of the suite, problem-major, then query and run, the presets interleaved innermost (in their order
    for even runs, reversed for odd ones): whatever drifts while a suite runs (load, clock speed, caches) then falls
    on every preset alike instead of on whichever preset's block of runs it happened to coincide with."""
    for problem in problems:
        for query in problem.queries:
            for run in range(config.runs):
                for preset in (presets if run % 2 == 0 else list(reversed(presets))):
                    yield Job(problem, query, preset, run, config.seed + run)


def row_key(row: Row) -> Key:
    """The KEY_COLUMNS of a row."""
    return (str(row["suite"]), str(row["problem"]), str(row["query"]), str(row["preset"]), int(row["run"]))


# ------------------------------------------------------------------------------------------------ re-check
def _preconditions(problem: Problem, query: Query, path: np.ndarray | None) -> str:
    """Why the path fails the checks before collision (present, finite, endpoints, joint bounds), or ''."""
    if path is None or len(path) == 0:
        return "no path"
    if not np.all(np.isfinite(path)):  # before any comparison: NaN compares False with every tolerance
        return "path has a non-finite waypoint"
    if np.max(np.abs(path[0] - query.start)) > ENDPOINT_TOL_RAD:
        return "path does not start at the start"
    if np.max(np.abs(path[-1] - query.goal)) > ENDPOINT_TOL_RAD:
        return "path does not end at the goal"
    bounds = problem.bounds
    if np.any(path < bounds.lower - ENDPOINT_TOL_RAD) or np.any(path > bounds.upper + ENDPOINT_TOL_RAD):
        return "path leaves the joint bounds"
    return ""


def _collision_message(segment: int) -> str:
    return f"collision on segment {segment} at the strict resolution"


def recheck_fcl(problem: Problem, query: Query, path: np.ndarray, strict_factor: float) -> tuple[bool, str]:
    """Strict re-check with FCL on every state: endpoints, bounds, collisions every resolution_rad / strict_factor."""
    path = None if path is None else np.asarray(path, dtype=float)
    reason = _preconditions(problem, query, path)
    if reason:
        return False, reason
    bad = problem.scene.first_invalid(path, problem.resolution_rad / strict_factor)
    return (True, "") if bad is None else (False, _collision_message(bad))


def strict_states(path: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """The states Scene.first_invalid checks at ``resolution`` (rad), in order, and the segment of each.

    path[0] first (segment 0), then for each segment i the states a + (j/n)(b - a), j = 1..n, n = ceil(|b - a|_inf /
    resolution), b exactly: bit for bit the states of :meth:`fluidbench.scene.Scene.first_invalid` (finite paths).
    """
    p = np.asarray(path, dtype=float)
    a, dq = p[:-1], np.diff(p, axis=0)
    n = np.ceil(np.max(np.abs(dq), axis=1) / resolution).astype(np.int64) if len(dq) else np.zeros(0, np.int64)
    total = int(n.sum())
    segment = np.repeat(np.arange(len(dq)), n)
    first = np.cumsum(n) - n  # index of each segment's first state
    j = (np.arange(total) - first[segment] + 1).astype(float)
    t = j / n[segment]
    states = a[segment] + t[:, None] * dq[segment]
    ends = np.cumsum(n)[n > 0] - 1
    states[ends] = p[1:][n > 0]
    return np.vstack([p[:1], states]), np.concatenate([[0], segment])


def recheck(
    problem: Problem, query: Query, path: np.ndarray, strict_factor: float, band_m: float = RECHECK_BAND_M
) -> tuple[bool, str]:
    """Strict re-check: endpoints, bounds, collisions every resolution_rad / strict_factor; FCL judges near contact.

    Same states, same verdicts and messages as :func:`recheck_fcl`; states whose exact planar clearance
    (:func:`screen_clearance` = :func:`fluidbench.geometry.clearance`) is >= band_m are not handed to FCL (geometry and FCL are tested to agree
    outside a 1e-6 m band). Non-finite paths are rejected by the preconditions.
    """
    path = None if path is None else np.asarray(path, dtype=float)
    reason = _preconditions(problem, query, path)
    if reason:
        return False, reason
    if not problem.obstacles:
        return True, ""
    states, segment = strict_states(path, problem.resolution_rad / strict_factor)
    scene = problem.scene
    for lo in range(0, len(states), _RECHECK_CHUNK):
        chunk = states[lo: lo + _RECHECK_CHUNK]
        near = np.flatnonzero(~(screen_clearance(problem, chunk) >= band_m))
        for i in near:
            if not scene.is_valid(chunk[i].tolist()):
                return False, _collision_message(int(segment[lo + i]))
    return True, ""


def screen_clearance(problem: Problem, Q: np.ndarray) -> np.ndarray:
    """Exact planar signed clearance of the arm (m) at states Q (n, dof): :func:`fluidbench.geometry.clearance`.

    Walls: the same formula as geometry.wall_clearance (min over a link's corners of the line's signed distance),
    in a compiled loop (~10x faster than numpy for the few thousand states of a path); boxes: geometry.box_clearance.
    +inf without obstacles.
    """
    arm = problem.arm
    Q = np.ascontiguousarray(Q, dtype=float)
    out = np.full(len(Q), np.inf)
    walls = [o for o in problem.obstacles if isinstance(o, Wall)]
    if walls:
        normals = np.array([w.unit_normal for w in walls], dtype=float)
        offsets = np.array([w.offset for w in walls], dtype=float)
        _wall_clearance_min(Q, np.asarray(arm.links, dtype=float), float(arm.width), normals, offsets, out)
    for box in problem.obstacles:
        if not isinstance(box, Wall):
            out = np.minimum(out, box_clearance(arm, box, Q).min(axis=-1))
    return out


@numba.njit(cache=True, nogil=True)
def _wall_clearance_min(Q, links, width, normals, offsets, out):  # pragma: no cover - compiled
    """out[i] = min(out[i], min over links j and walls w of wall w's clearance of link j at state Q[i]), m."""
    for i in range(Q.shape[0]):
        x = 0.0
        y = 0.0
        best = out[i]
        for j in range(Q.shape[1]):
            c = math.cos(Q[i, j])
            s = math.sin(Q[i, j])
            hx = 0.5 * links[j] * c
            hy = 0.5 * links[j] * s
            cx = x + hx  # link centre
            cy = y + hy
            x = cx + hx  # next joint
            y = cy + hy
            for w in range(normals.shape[0]):
                nx = normals[w, 0]
                ny = normals[w, 1]
                v = (nx * cx + ny * cy + offsets[w] - 0.5 * links[j] * abs(nx * c + ny * s)
                     - 0.5 * width * abs(ny * c - nx * s))
                if v < best:
                    best = v
        out[i] = best


# ------------------------------------------------------------------------------------------------ one run
def base_row(job: Job, config: SuiteConfig) -> Row:
    """The columns every row of a job has, whatever happened to it."""
    problem, query, preset = job.problem, job.query, job.preset
    return {
        "suite": config.suite, "family": problem.family, "problem": problem.name, "query": query.name,
        "solvable": query.solvable, "preset": preset.name, "planner": preset.algorithm,
        "params": preset.params_json(), "seed": job.seed, "run": job.run,
        "resolution_rad": preset.motion_resolution(problem), "checker": preset.checker, "budget_s": config.budget_s,
        "strict_resolution_rad": problem.resolution_rad / config.strict_factor,
        "problem_file": str(problem.source) if problem.source else None,
    }


def evaluate(job: Job, result: PlanResult, timing: dict[str, float], config: SuiteConfig) -> Row:
    """One §8 row from a planner's result: strict re-check, shared metrics and the shared simplification stage."""
    row: Row = {
        **base_row(job, config), "status": result.status.name, "solved": result.solved, "message": result.message,
        "first_solution_s": result.first_solution_s,
        "info": json.dumps(result.info, sort_keys=True, default=float),
        "field_evals": result.info.get("field_evals"), "models": result.info.get("models"),
        "progress": json.dumps([[float(t), float(c)] for t, c in result.progress]),
        **timing,
        "path": None if result.path is None else np.asarray(result.path, dtype=float).tolist(),
    }
    if not result.solved or result.path is None:
        return row
    from fluidbench.ompl_space import simplify_path  # OMPL only where a path is graded

    problem, query = job.problem, job.query
    path = np.asarray(result.path, dtype=float)
    began = time.perf_counter()
    row["valid"], row["recheck_message"] = recheck(problem, query, path, config.strict_factor, config.recheck_band_m)
    row["recheck_s"] = time.perf_counter() - began
    if not np.all(np.isfinite(path)):  # graded invalid; nothing to measure or simplify (metrics stay NaN)
        return row
    row.update(path_metrics(problem, path, step=config.metric_step_rad))
    began = time.perf_counter()
    simplified = simplify_path(problem, path, config.simplify_time_s, seed=job.seed)
    row["simplify_s"] = time.perf_counter() - began
    row["path_length_simplified"] = path_length(simplified)
    row["smoothness_simplified"] = smoothness(simplified)
    row["valid_simplified"] = recheck(problem, query, simplified, config.strict_factor, config.recheck_band_m)[0]
    return row


def failed_row(job: Job, config: SuiteConfig, status: Status, message: str, timing: dict[str, float] | None = None) -> Row:
    """The row of a run that produced no result (setup failed, crashed, killed): metrics NaN, booleans NA."""
    return evaluate(job, PlanResult(status, message=message), dict(timing or {}), config)


def solve_timed(planner: Planner, job: Job, budget_s: float) -> tuple[PlanResult, dict[str, float]]:
    """Run one solve, timed by the harness; an exception becomes an ABORT result with its text."""
    scene = job.problem.scene
    scene.reset_checks()
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        result = planner.solve(job.query, budget_s, job.seed)
        if not isinstance(result, PlanResult):
            raise TypeError(f"solve returned {type(result).__name__}, not a PlanResult")
    except Exception as error:  # noqa: BLE001 - one failing run must not stop the suite
        result = PlanResult(Status.ABORT, message=f"{type(error).__name__}: {error}")
    timing = {"time_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
              "checks": scene.checks}
    return result, timing


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global seed generator (before the run's first RNG use; harmless for non-OMPL planners)."""
    from ompl import util as ou

    from fluidbench.ompl_space import set_ompl_log_level

    set_ompl_log_level()
    ou.RNG.setSeed(int(seed))


def set_up(preset: Preset, problem: Problem) -> tuple[Planner | None, float, str]:
    """Build the preset's planner and run its per-problem setup, timed (setup_s); (None, s, error) on failure."""
    began = time.perf_counter()
    try:
        planner = preset.build()
        planner.setup(problem)
    except Exception as error:  # noqa: BLE001 - recorded as an ABORT row
        return None, time.perf_counter() - began, f"setup failed: {type(error).__name__}: {error}"
    return planner, time.perf_counter() - began, ""


def execute(job: Job, config: SuiteConfig, phase: Callable[[str, dict[str, Any]], None] | None = None,
            planner: tuple[Planner | None, float, str] | None = None) -> Row:
    """One run in this process: seed OMPL, build + set up the planner (unless given), solve, grade -> its row.

    ``phase(name, data)`` is told "solve" (data: setup_s) before solve and "evaluate" (data: the timing) after it:
    the executor's watchdog uses it to apply the right time limit and to fill the row of a killed run.
    """
    seed_ompl(job.seed)
    planner_, setup_s, error = planner if planner is not None else set_up(job.preset, job.problem)
    if planner_ is None:
        return failed_row(job, config, Status.ABORT, error, {"setup_s": setup_s})
    if phase is not None:
        phase("solve", {"setup_s": setup_s})
    result, timing = solve_timed(planner_, job, config.budget_s)
    timing["setup_s"] = setup_s
    if phase is not None:
        phase("evaluate", timing)
    try:
        return evaluate(job, result, timing, config)
    except Exception as error:  # noqa: BLE001 - a grading failure is recorded, not fatal
        return failed_row(job, config, Status.ABORT,
                          f"harness evaluation failed after {result.status.name}: {type(error).__name__}: {error}",
                          timing)


# ------------------------------------------------------------------------------------------------ the suite
def run_suite(
    problems: Sequence[Problem],
    presets: Sequence[Preset],
    config: SuiteConfig = SuiteConfig(),
    on_row: Callable[[Row], None] | None = None,
    *,
    executor: Executor | None = None,
    store: RunStore | None = None,
    on_start: Callable[[Job], None] | None = None,
) -> list[Row]:
    """Run the suite's jobs (those not already in ``store``) and return their rows (with paths) in job order.

    executor: how runs execute (default: :class:`fluidbench.executor.ProcessExecutor` with one worker: each run in a
    fresh forked process, sequentially). store: each finished row is appended (flushed, fsynced) before on_row sees
    it; jobs whose key the store already holds are skipped.
    """
    from fluidbench.executor import ProcessExecutor

    todo = list(jobs(problems, presets, config))
    if store is not None:
        done = store.keys()
        todo = [job for job in todo if job.key(config.suite) not in done]
    own = executor is None
    executor = ProcessExecutor() if own else executor
    order = {job.key(config.suite): i for i, job in enumerate(todo)}
    rows: list[Row] = []
    try:
        for row in executor.run(todo, config, on_start=on_start):
            if store is not None:
                store.append(row)
            rows.append(row)
            if on_row is not None:
                on_row(row)
    finally:
        if own:
            executor.close()
    rows.sort(key=lambda r: order.get(row_key(r), len(order)))
    return rows


def non_timing(rows: Iterable[Row]) -> list[Row]:
    """Rows without the TIMING_COLUMNS (what must be identical between two runs of the same command)."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in rows]



# ------------------------------------------------------------------------------------------------ into a folder
class SuiteRun:
    """A suite run into a result folder (what ``fluidbench run`` does), in two steps so that bad input is found
    before anything is written:

    ``prepare(out, problems, presets, config, resume=..., force=..., command=...)`` checks the folder (RunStore.open:
    resume compatibility, unfinished suites) and raises InputError; nothing is created. ``execute(executor)`` then
    writes meta.json, runs the missing jobs (each row appended to runs.jsonl), and writes the final tables.
    """

    def __init__(self, out: Any, problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig,
                 store: RunStore, meta: dict[str, Any]) -> None:
        self.out, self.problems, self.presets, self.config = out, list(problems), list(presets), config
        self.store, self.meta = store, meta
        self.keys = [job.key(config.suite) for job in jobs(self.problems, self.presets, config)]
        done = store.keys()
        self.stored = sum(1 for key in self.keys if key in done)

    @classmethod
    def prepare(cls, out: Any, problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig, *,
                resume: bool = False, force: bool = False, command: Sequence[str] | str | None = None) -> SuiteRun:
        """Check inputs and the folder; InputError (nothing written) if they do not fit together."""
        import dataclasses

        from fluidbench.store import RunStore

        meta = folder_meta(problems, presets, {**dataclasses.asdict(config), "grace_s": config.grace}, command)
        store = RunStore.open(out, meta, resume=resume, force=force)
        return cls(out, problems, presets, config, store, meta)

    @property
    def total(self) -> int:
        """Runs in this suite."""
        return len(self.keys)

    def execute(self, executor: Executor | None = None, on_row: Callable[[Row], None] | None = None,
                on_start: Callable[[Job], None] | None = None) -> Any:
        """Run the missing jobs into the folder; returns the final runs DataFrame (every stored run once)."""
        with session(self.meta, self.store, executor, count_column="status") as meta:
            run_suite(self.problems, self.presets, self.config, on_row, executor=executor, store=self.store,
                      on_start=on_start)
        runs, _ = self.store.finish(meta, order=self.keys)
        return runs


def folder_meta(problems: Sequence[Problem], presets: Sequence[Preset], settings: dict[str, Any],
                command: Sequence[str] | str | None) -> dict[str, Any]:
    """The provenance of a result folder: versions, host, file hashes, ``settings``, and the file of every problem
    and preset by name (what RunStore.open checks on resume)."""
    from fluidbench.provenance import provenance

    files = [p.source for p in problems if p.source] + [p.path for p in presets]
    meta = provenance(files, command=command)
    meta["settings"] = settings
    hashes = meta["files"]

    def entry(path: Any) -> dict[str, Any]:
        path = str(Path(path).resolve()) if path else None
        return {"file": path, "sha256": hashes.get(path)}

    meta["problems"] = {p.name: entry(p.source) for p in problems}
    meta["presets"] = {p.name: entry(p.path) for p in presets}
    return meta


@contextlib.contextmanager
def session(meta: dict[str, Any], store: RunStore, executor: Any = None,
            count_column: str = "status") -> Iterator[dict[str, Any]]:
    """One session of work into a result folder: merges the stored provenance (resume), records the session
    (start, executor, load), starts the store, and on exit records its end (meta.json keeps ``finished`` null while
    the work may be incomplete). After a normal exit ``meta`` holds ``finished``, ``runs_stored`` and the counts of
    ``count_column``: pass it to ``store.finish``."""
    from fluidbench.provenance import load_average, now
    from fluidbench.store import merged_files

    old = store.old_meta if store.resume else None
    record = {k: meta.get(k) for k in ("started", "command", "git_sha", "git_dirty", "host", "cpu", "load_average")}
    if executor is not None and hasattr(executor, "describe"):
        meta["executor"] = record["executor"] = executor.describe()
    if old is not None:
        meta["files"] = merged_files(old, meta)
        for kind in ("problems", "presets"):
            meta[kind] = {**old.get(kind, {}), **meta.get(kind, {})}
        meta["sessions"] = list(old.get("sessions", [])) + [record]
    else:
        meta["sessions"] = [record]
    store.start(meta)
    try:
        yield meta
    finally:
        record["finished"] = now()
        record["load_average_after"] = load_average()
        record["runs_stored"] = len(store)
        store.write_meta(meta)  # "finished" stays null: the suite may be incomplete
    meta["finished"] = record["finished"]
    counts: dict[str, int] = {}
    for row in store.rows():
        counts[str(row.get(count_column))] = counts.get(str(row.get(count_column)), 0) + 1
    meta["runs_stored"], meta[f"{count_column}_counts"] = len(store), dict(sorted(counts.items()))
