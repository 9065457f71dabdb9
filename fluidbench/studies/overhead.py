"""``python -m fluidbench.studies.overhead``: what the harness costs per run beyond the planner's own solve.

Prints the medians of :func:`fluidbench.studies.overhead.measure_overhead` (bookkeeping, metrics, strict re-check screened and
FCL-only, simplification, worker process cost, round trip, server start) for one preset on one problem's first query,
the shared simplification stage on the paths planners return (:func:`simplify_costs`: straight lines of 2 and 50
waypoints, real rrtconnect_exact and fluid paths; against OMPL's validator calling Python once per state), the fork +
exit floor (:func:`fork_floor`: what the kernel charges to fork and reap a process, by its anonymous memory) and the
marginal cost of one run of a whole suite (:func:`marginal_cost`), with a 2- and a 50-waypoint path.
"""

from __future__ import annotations

import argparse
import collections
import functools
import json
import math
import os
import subprocess
import sys
import time
import types
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from fluidbench.bench.executor import ProcessExecutor
from fluidbench.bench.harness import set_up
from fluidbench.bench.jobs import Job, SuiteConfig
from fluidbench.planning.contract import Status
from fluidbench.planning.registry import Preset


class NullPlanner:
    """A planner that does nothing (INFEASIBLE at once): measures what a run costs beyond its planner."""

    algorithm = "fluidbench.studies.overhead:NullPlanner"

    def __init__(self, name: str = "null") -> None:
        self.name = name

    @classmethod
    def from_params(cls, name: str, params: dict[str, Any]) -> NullPlanner:
        if params:
            raise ValueError(f"unknown param {sorted(params)[0]!r} (NullPlanner has none)")
        return cls(name)

    def setup(self, problem: Any) -> None:
        pass

    def solve(self, query: Any, budget_s: float, seed: int) -> Any:
        from fluidbench.planning.contract import PlanResult

        return PlanResult(Status.INFEASIBLE, message="null planner")


class StraightLine:
    """The trivial planner of the marginal-cost measurement: the straight C-space line from start to goal (valid on
    free space) through ``waypoints`` evenly spaced waypoints (>= 2), so every stage of a run (re-check, metrics,
    simplification, storage) runs on a real path. Two waypoints leave the simplifier nothing to do (it returns a
    path of < 3 states at once); sampling and fluid planners return tens, which it works on (:func:`simplify_costs`)."""

    algorithm = "fluidbench.studies.overhead:StraightLine"

    def __init__(self, name: str = "straight", waypoints: int = 2) -> None:
        if isinstance(waypoints, bool) or not isinstance(waypoints, int) or waypoints < 2:
            raise ValueError(f"waypoints must be an integer >= 2, got {waypoints!r}")
        self.name = name
        self.waypoints = waypoints

    @classmethod
    def from_params(cls, name: str, params: dict[str, Any]) -> StraightLine:
        unknown = sorted(set(params) - {"waypoints"})
        if unknown:
            raise ValueError(f"unknown param {unknown[0]!r} (StraightLine has: waypoints)")
        return cls(name, **params)

    def setup(self, problem: Any) -> None:
        pass

    def solve(self, query: Any, budget_s: float, seed: int) -> Any:
        import numpy as np

        from fluidbench.planning.contract import PlanResult

        path = np.linspace(query.start, query.goal, self.waypoints)
        return PlanResult(Status.EXACT_SOLUTION, path, first_solution_s=0.0)


MARGINAL_RUNS = (100, 300)
MARGINAL_WAYPOINTS = (2, 50)
"""Waypoints of the marginal-cost paths: 2 (nothing to simplify) and 50 (what sampling and fluid planners return)."""

_FORK_PROBE = """
import json, mmap, os, statistics, sys, time
size = int(float(sys.argv[1]) * 2**20)
if size:  # private anonymous memory, every page written: what the copy-on-write page tables of a fork must cover
    memory = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    memory.write(b"x" * size)
spawn, exit_ = [], []
for _ in range(int(sys.argv[2])):
    r, w = os.pipe()
    began = time.perf_counter()
    pid = os.fork()
    if pid == 0:
        os.write(w, repr(time.perf_counter()).encode().ljust(32))
        os.write(w, repr(time.perf_counter()).encode().ljust(32))
        os._exit(0)
    first, last = float(os.read(r, 32)), float(os.read(r, 32))
    os.waitpid(pid, 0)
    spawn.append(first - began)
    exit_.append(time.perf_counter() - last)
    os.close(r)
    os.close(w)
anon = float("nan")
if os.path.exists("/proc/self/smaps_rollup"):
    with open("/proc/self/smaps_rollup") as f:
        anon = next((int(l.split()[1]) / 1024 for l in f if l.startswith("Anonymous:")), anon)
print(json.dumps({"anon_mb": anon, "spawn_s": statistics.median(spawn), "exit_s": statistics.median(exit_)}))
"""


def anonymous_mb(pid: int | str = "self") -> float:
    """Anonymous (private, written) memory of a process, MB (/proc/PID/smaps_rollup; NaN where there is none)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup", encoding="ascii") as f:
            return next((int(line.split()[1]) / 1024 for line in f if line.startswith("Anonymous:")), float("nan"))
    except OSError:
        return float("nan")


def fork_floor(extra_mb: Sequence[float] = (0.0, 80.0), forks: int = 30) -> list[dict[str, float]]:
    """The kernel's price of a fresh process, by footprint: a bare interpreter (``python -S``, no imports but
    os, mmap, time) holding ``extra_mb`` MB of written private anonymous memory forks ``forks`` children that do
    nothing. Per footprint: ``anon_mb`` (its anonymous memory, MB), ``spawn_s`` (fork() to the child's first
    statement) and ``exit_s`` (the child's last statement to waitpid() returning), medians, s. Fork copies the page
    tables of every private mapping and exit tears them down, so both grow with anonymous memory, not with what the
    child does."""
    if forks < 1:
        raise ValueError(f"forks must be >= 1, got {forks!r}")
    out = []
    for mb in extra_mb:
        if not mb >= 0.0:
            raise ValueError(f"extra_mb must be >= 0 (MB), got {mb!r}")
        done = subprocess.run([sys.executable, "-S", "-c", _FORK_PROBE, repr(float(mb)), str(forks)],
                              capture_output=True, text=True, check=True)
        out.append({"extra_mb": float(mb), **json.loads(done.stdout)})
    return out


def marginal_cost(executor: str = "process", runs: tuple[int, int] = MARGINAL_RUNS,
                  store_dir: str | os.PathLike | None = None, process_per: str = "preset",
                  waypoints: int = 2) -> dict[str, Any]:
    """What one more run costs a whole ``fluidbench run``-style suite: :class:`StraightLine` with ``waypoints``
    waypoints on free space, SuiteRun into a fresh result folder (every stage: process, re-check, metrics,
    simplification, runs.jsonl, final tables), wall time T(n) for n = runs[0] and runs[1];
    marginal_s = (T(runs[1]) - T(runs[0])) / (runs[1] - runs[0]), s. Fixed costs (worker start, setup, the folder's
    files) cancel in the difference. ``process_per``: the process executor's SuiteConfig.process_per ("preset": the
    runs share the preset's process; "run": a fresh one each). The result also gives the last suite's medians of
    the rows' ``waypoints`` and ``simplify_s`` (s), read from its table: what was run, not what was asked."""
    import tempfile

    from fluidbench.bench.executor import make_executor
    from fluidbench.bench.suite import SuiteRun
    from fluidbench.planning.registry import PROJECT_ROOT, load_preset
    from fluidbench.world.problem import load_problems

    low, high = runs
    if not 1 <= low < high:
        raise ValueError(f"runs must be two counts 1 <= a < b, got {runs!r}")
    problems = load_problems([PROJECT_ROOT / "problems" / "free_space.toml"])
    times = {}
    with tempfile.TemporaryDirectory(dir=store_dir) as tmp:
        preset_file = Path(tmp) / "straight.toml"
        preset_file.write_text(f'impl = "{StraightLine.algorithm}"\n[params]\nwaypoints = {int(waypoints)}\n',
                               encoding="utf-8")
        preset = load_preset(preset_file)
        for n in (low, *runs):  # the first suite warms this process (imports, caches) and is not counted
            config = SuiteConfig(runs=n, budget_s=1.0, suite="overhead", process_per=process_per)
            ex = make_executor(executor)
            try:
                began = time.perf_counter()
                table = SuiteRun.prepare(Path(tmp) / f"out_{n}", problems, [preset], config, force=True).execute(ex)
                times[n] = time.perf_counter() - began
            finally:
                ex.close()
    return {"executor": executor, "process_per": process_per, "runs": runs, "total_s": times,
            "marginal_s": (times[high] - times[low]) / (high - low),
            "waypoints": float(table["waypoints"].median()), "simplify_s": float(table["simplify_s"].median())}


def python_callbacks(action: Callable[[], Any]) -> tuple[Any, int]:
    """``action()`` and the number of calls OMPL made into Python meanwhile to check validity: calls of the exact
    checker's state callback (the ``valid`` closures of ``make_space_information``) and of
    ``ExactMotionValidator.checkMotion``, counted with ``sys.setprofile`` (a count, not a timing: the hook slows
    every Python call). Checkers other than "exact" are not counted."""
    from fluidbench.planning.ompl import space

    codes = {space.ExactMotionValidator.checkMotion.__code__}
    codes.update(c for c in space.make_space_information.__code__.co_consts
                 if isinstance(c, types.CodeType) and c.co_name == "valid")
    count = 0

    def hook(frame: types.FrameType, event: str, arg: Any) -> None:
        nonlocal count
        if event == "call" and frame.f_code in codes:
            count += 1

    previous = sys.getprofile()
    sys.setprofile(hook)
    try:
        result = action()
    finally:
        sys.setprofile(previous)
    return result, count


SIMPLIFY_SOURCES = (
    ("straight, 2 waypoints", "free_space.toml", 2),
    ("straight, 50 waypoints", "free_space.toml", 50),
    ("rrtconnect_exact", "paper_walls.toml", "rrtconnect_exact"),
    ("fluid", "paper_walls.toml", "fluid"),
)
"""Paths of :func:`simplify_costs`: (label, problem file, a StraightLine's waypoints or a committed preset)."""


def simplify_costs(runs: int = 10, seed: int = 1,
                   sources: Sequence[tuple[str, str, int | str]] = SIMPLIFY_SOURCES) -> list[dict[str, Any]]:
    """The shared simplification stage on the paths planners return, per source (problem's first query; path i
    planned and simplified with seed + i, as run i of a suite; medians over the ``runs`` paths, s).

    Per source: ``waypoints`` (of the planner's paths), ``simplified_waypoints``, ``simplify_s`` (the harness's
    stage, :func:`~fluidbench.planning.ompl.space.simplify_path` as ``harness.evaluate`` calls it), ``per_state_s``
    (the same simplifier on OMPL's DiscreteMotionValidator calling the Python state callback once per state:
    ``compiled_motions=False``, its SpaceInformation built inside the timing as the stage builds its own),
    ``checks`` and ``per_state_checks`` (states checked, ``problem.scene.checks``), ``callbacks`` and
    ``per_state_callbacks`` (calls from OMPL into Python, :func:`python_callbacks`), ``same`` (the fraction of
    paths that both gave exactly the same simplified waypoints) and ``paths`` (how many paths were solved)."""
    import numpy as np

    from fluidbench.bench.harness import seed_ompl
    from fluidbench.planning.ompl.space import make_space_information, simplify_path
    from fluidbench.planning.registry import PROJECT_ROOT, resolve_presets
    from fluidbench.world.problem import load_problems

    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs!r}")
    time_s = SuiteConfig(runs=1).simplify_time_s
    out = []
    for label, problem_file, source in sources:
        problem = load_problems([PROJECT_ROOT / "problems" / problem_file])[0]
        query, scene = problem.queries[0], problem.scene
        if isinstance(source, int):
            planner = StraightLine(label, source)
            planner.setup(problem)
        else:
            planner, _, error = set_up(resolve_presets([source])[0], problem)
            if planner is None:
                raise ValueError(error)
        stages = {  # time key -> (prefix of its counts, the stage)
            "simplify_s": ("", lambda path, s: simplify_path(problem, path, time_s, seed=s)),
            "per_state_s": ("per_state_", lambda path, s: simplify_path(
                problem, path, time_s, seed=s,
                si=make_space_information(problem, checker="exact", compiled_motions=False))),
        }
        record: dict[str, list[float]] = {k: [] for k in (
            "waypoints", "simplified_waypoints", "same", *stages,
            *(f"{prefix}{count}" for prefix, _ in stages.values() for count in ("checks", "callbacks")))}
        for i in range(-1, runs):  # path -1 warms every stage up (kernel loads) and is not recorded
            s = seed + max(i, 0)
            seed_ompl(s)
            result = planner.solve(query, 1.0, s)
            if not result.solved or result.path is None:
                continue
            path = np.asarray(result.path, dtype=float)
            got: dict[str, float] = {}
            simplified = {}
            for key in sorted(stages, reverse=i % 2 == 1):  # alternate which stage runs first
                prefix, stage = stages[key]
                scene.reset_checks()
                began = time.perf_counter()
                simplified[key] = stage(path, s)
                got[key] = time.perf_counter() - began
                got[f"{prefix}checks"] = scene.checks
                got[f"{prefix}callbacks"] = python_callbacks(functools.partial(stage, path, s))[1]
            got["waypoints"] = len(path)
            got["simplified_waypoints"] = len(simplified["simplify_s"])
            got["same"] = float(np.array_equal(simplified["simplify_s"], simplified["per_state_s"]))
            if i >= 0:
                for key, value in got.items():
                    record[key].append(value)
        row: dict[str, Any] = {"source": label, "problem": problem.name, "query": query.name,
                               "paths": len(record["same"])}
        row.update({key: float(np.mean(values)) if key == "same" and values else _median(values)
                    for key, values in record.items()})
        out.append(row)
    return out


def _median(values: Sequence[float]) -> float:
    import statistics

    values = [v for v in values if v == v]
    return statistics.median(values) if values else float("nan")


def measure_overhead(problem_file: str | os.PathLike | None = None, preset_name: str = "rrtconnect", runs: int = 20,
                     store_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """What the harness costs per run beyond the planner's own solve (medians over ``runs`` runs, seconds).

    In this process, on the preset's paths for the problem's first query: ``bookkeeping_s`` = timing wrapper
    (``timing_s``) + row assembly incl. the path (``row_s``) + appending the row to a runs.jsonl (``append_s``,
    RunStore.append: the write, and an fsync once a second; ``encode_s`` is the JSON encoding; in ``store_dir``, default
    a temporary folder); ``metrics_s`` (metrics.path_metrics, of which
    ``clearance_min_s`` is the FCL distance part), ``recheck_s`` (screened strict re-check) against
    ``recheck_fcl_s`` (FCL on every state), ``simplify_s``. Through a worker server with a planner that does
    nothing: ``round_trip_s`` (a run's wall time in the caller beyond its solve: request, pipes, row pickling; in
    the preset's process, the default), ``process_s`` (fork + reap of a fresh process per run, process_per "run")
    and ``round_trip_fresh_s`` (the rest of such a run's wall time), ``server_start_s`` (once per worker).
    ``fresh_process_time_s`` / ``in_process_time_s``: the preset's time_s in a fresh forked process and in a warm
    long-lived one.
    """
    import tempfile

    from fluidbench.bench.grading import recheck, recheck_fcl
    from fluidbench.bench.harness import evaluate, solve_timed
    from fluidbench.bench.metrics import clearance_min, path_metrics
    from fluidbench.bench.store import RunStore, encode_row
    from fluidbench.planning.contract import PlanResult
    from fluidbench.planning.ompl.space import simplify_path
    from fluidbench.planning.registry import PROJECT_ROOT, resolve_presets
    from fluidbench.world.problem import load_problems

    problem = load_problems([problem_file or PROJECT_ROOT / "problems" / "paper_walls.toml"])[0]
    preset = resolve_presets([preset_name])[0]
    query = problem.queries[0]
    config = SuiteConfig(runs=runs, budget_s=1.0)
    planner, setup_s, error = set_up(preset, problem)
    if planner is None:
        raise ValueError(error)
    out: dict[str, list[float]] = {k: [] for k in (
        "timing_s", "row_s", "encode_s", "append_s", "metrics_s", "clearance_min_s", "recheck_s", "recheck_fcl_s", "simplify_s",
        "in_process_time_s", "states")}
    wrap = problem.bounds.wrap if any(problem.bounds.wrap) else None
    with tempfile.TemporaryDirectory(dir=store_dir) as tmp:
        store = RunStore.open(Path(tmp) / "store", {})
        store.start({"files": {}})
        for i in range(-1, runs):  # run -1 warms every stage up (kernel loads) and is not recorded
            record = out if i >= 0 else collections.defaultdict(list)
            job = Job(problem, query, preset, max(i, 0), config.seed + max(i, 0))
            began = time.perf_counter()
            result, timing = solve_timed(planner, job, config.budget_s)
            record["timing_s"].append(time.perf_counter() - began - timing["time_s"])
            record["in_process_time_s"].append(timing["time_s"])
            if result.path is None:
                continue
            path = result.path
            began = time.perf_counter()
            row = evaluate(job, PlanResult(Status.APPROXIMATE_SOLUTION, path, result.first_solution_s,
                                           result.progress, result.info), {**timing, "setup_s": setup_s}, config)
            record["row_s"].append(time.perf_counter() - began)
            began = time.perf_counter()
            row.update(path_metrics(problem, path, step=config.metric_step_rad))
            record["metrics_s"].append(time.perf_counter() - began)
            began = time.perf_counter()
            clearance_min(problem.scene, path, config.metric_step_rad, wrap)
            record["clearance_min_s"].append(time.perf_counter() - began)
            for name, check in (("recheck_s", recheck), ("recheck_fcl_s", recheck_fcl)):
                began = time.perf_counter()
                check(problem, query, path, config.strict_factor)
                out[name].append(time.perf_counter() - began)
            from fluidbench.bench.grading import strict_states

            record["states"].append(float(len(strict_states(path, problem.resolution_rad / config.strict_factor)[0])))
            began = time.perf_counter()
            simplify_path(problem, path, config.simplify_time_s, seed=job.seed)
            record["simplify_s"].append(time.perf_counter() - began)
            began = time.perf_counter()
            encode_row(row)
            record["encode_s"].append(time.perf_counter() - began)
            began = time.perf_counter()
            store.append(row)
            record["append_s"].append(time.perf_counter() - began)
        store.close()
    result_: dict[str, Any] = {k: _median(v) for k, v in out.items()}
    result_["bookkeeping_s"] = result_["timing_s"] + result_["row_s"] + result_["append_s"]

    null = Preset("null", Path("<overhead>"), "does nothing", NullPlanner.algorithm, False, {})
    per_run = replace(config, process_per="run")
    process, spawn, exit_ = [], [], []
    trips: dict[str, list[float]] = {"preset": [], "run": []}
    with ProcessExecutor() as executor:
        jobs_ = [Job(problem, query, null, i, config.seed + i) for i in range(runs)]
        list(executor.run(jobs_[:1], config))  # start the server and the preset's process
        result_["server_start_s"] = executor._servers[0].start_s
        result_["server_anon_mb"] = anonymous_mb(executor._servers[0].pid)
        for per, config_ in (("preset", config), ("run", per_run)):
            began = time.perf_counter()
            for row in executor.run(jobs_, config_):
                now = time.perf_counter()
                if per == "run":
                    process.append(row["process_s"])
                    spawn.append(row["process_spawn_s"])
                    exit_.append(row["process_exit_s"])
                trips[per].append(now - began - row["process_s"] - row["time_s"]
                                  - (0.0 if row["setup_shared"] else row["setup_s"]))
                began = now
        fresh = [row["time_s"] for row in executor.run(
            [Job(problem, query, preset, i, config.seed + i) for i in range(runs)], per_run)]
    result_.update(process_s=_median(process), process_spawn_s=_median(spawn), process_exit_s=_median(exit_),
                   round_trip_s=_median(trips["preset"]), round_trip_fresh_s=_median(trips["run"]),
                   fresh_process_time_s=_median(fresh))
    result_.update(problem=problem.name, query=query.name, preset=preset.name, runs=runs)
    return result_

ROWS = (
    ("bookkeeping_s", "bookkeeping: timing + row + JSON-lines append"),
    ("timing_s", "  timing wrapper (perf_counter, process_time, check counter)"),
    ("row_s", "  row assembly (incl. the path as a list)"),
    ("append_s", "  append to runs.jsonl (encode, write; fsync once a second)"),
    ("encode_s", "    of which encoding the row as JSON"),
    ("metrics_s", "path metrics (metrics.path_metrics)"),
    ("clearance_min_s", "  of which clearance_min (FCL distance on the resampled path)"),
    ("recheck_s", "strict re-check, screened (recheck_s)"),
    ("recheck_fcl_s", "strict re-check with FCL on every state (for comparison)"),
    ("simplify_s", "shared simplification stage (simplify_s)"),
    ("round_trip_s", "caller <-> worker <-> the preset's process, round trip"),
    ("process_s", "--process-per run: fork + reap (process_s)"),
    ("process_spawn_s", "  fork() to the run's first statement"),
    ("process_exit_s", "  the run's last statement to waitpid() returning"),
    ("round_trip_fresh_s", "  round trip beyond process_s"),
    ("server_start_s", "worker server start, once per worker (imports, kernels)"),
    ("in_process_time_s", "planner time_s in a warm long-lived process"),
    ("fresh_process_time_s", "planner time_s in a fresh forked process"),
)


def simplify_table(costs: Sequence[dict[str, Any]]) -> str:
    """The rows of :func:`simplify_costs` as a text table (times in ms), one line per source under a header."""
    lines = [f"  {'path':24s} {'problem':12s} {'waypoints':>13s} {'simplify_s':>11s} {'per state':>11s} "
             f"{'checks':>7s} {'callbacks':>9s} {'per state':>9s} {'same':>5s}"]
    lines += [f"  {c['source']:24s} {c['problem']:12s} {c['waypoints']:6.0f} -> {c['simplified_waypoints']:3.0f} "
              f"{c['simplify_s'] * 1e3:8.3f} ms {c['per_state_s'] * 1e3:8.3f} ms {c['checks']:7.0f} "
              f"{c['callbacks']:9.0f} {c['per_state_callbacks']:9.0f} {c['same']:5.0%}" for c in costs]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fluidbench.studies.overhead", description=__doc__.splitlines()[0])
    parser.add_argument("--problem", help="problem file (default problems/paper_walls.toml)")
    parser.add_argument("--planner", default="rrtconnect", help="preset (default rrtconnect)")
    parser.add_argument("--runs", type=int, default=20, help="runs measured (default 20)")
    parser.add_argument("--store-dir", help="folder for the append measurement (its file system matters; "
                        "default: the system's temporary folder)")
    parser.add_argument("--marginal-runs", default=",".join(map(str, MARGINAL_RUNS)), metavar="A,B",
                        help="suite sizes of the marginal-cost measurement (default 100,300)")
    parser.add_argument("--marginal-waypoints", default=",".join(map(str, MARGINAL_WAYPOINTS)), metavar="N,...",
                        help="waypoints of the marginal-cost paths, one measurement each (default 2,50)")
    parser.add_argument("--simplify-runs", type=int, default=10,
                        help="paths per source of the simplification measurement (default 10)")
    args = parser.parse_args(argv)
    marginal_runs = tuple(int(n) for n in args.marginal_runs.split(","))
    marginal_waypoints = tuple(int(n) for n in args.marginal_waypoints.split(","))
    m = measure_overhead(args.problem, args.planner, args.runs, args.store_dir)
    print(f"harness overhead per run: {m['preset']} on {m['problem']} / {m['query']}, median of {m['runs']} runs "
          f"({m['states']:.0f} strict re-check states per path)")
    for key, label in ROWS:
        print(f"  {label:62s} {m[key] * 1e3:9.3f} ms")
    server_mb = m["server_anon_mb"]
    print(f"fork + exit floor: a bare interpreter forking children that do nothing, by its anonymous memory "
          f"(the worker server holds {server_mb:.0f} MB):")
    floor = fork_floor((0.0, server_mb if math.isfinite(server_mb) else 80.0))  # no /proc: a typical server's size
    for probe in floor:
        print(f"  {probe['anon_mb']:6.0f} MB anonymous: fork to first statement {probe['spawn_s'] * 1e3:6.3f} ms, "
              f"last statement to reaped {probe['exit_s'] * 1e3:6.3f} ms")
    bare, heavy = floor[0], floor[-1]
    slope = ((heavy["spawn_s"] + heavy["exit_s"]) - (bare["spawn_s"] + bare["exit_s"])) / max(
        heavy["anon_mb"] - bare["anon_mb"], 1e-9)
    print(f"  {slope * 1e6:6.1f} us of fork + exit per MB of anonymous memory; the worker server itself: "
          f"{m['process_s'] * 1e3:.3f} ms (above)")
    print(f"shared simplification stage by path (medians of {args.simplify_runs} paths, seeds 1, 2, ...; "
          f"'per state': OMPL's DiscreteMotionValidator calling Python once per state, for comparison):")
    print(simplify_table(simplify_costs(args.simplify_runs)))
    print(f"marginal cost of one run of a whole suite (straight line on free space, every stage; "
          f"(T({marginal_runs[1]}) - T({marginal_runs[0]})) / {marginal_runs[1] - marginal_runs[0]}):")
    for waypoints in marginal_waypoints:
        for executor, per, label in (("inline", "preset", "--executor inline"), ("process", "preset", "default"),
                                     ("process", "run", "--process-per run")):
            cost = marginal_cost(executor, marginal_runs, args.store_dir, per, waypoints)
            totals = ", ".join(f"T({n}) = {t:.2f} s" for n, t in cost["total_s"].items())
            print(f"  {cost['waypoints']:3.0f} waypoints {label:18s} {cost['marginal_s'] * 1e3:7.3f} ms per run "
                  f"(simplify_s {cost['simplify_s'] * 1e3:6.3f} ms; {totals})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
