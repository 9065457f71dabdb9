"""The dynamic benchmark's suite: problems x presets x policies x speed scales x runs of closed-loop episodes
(fluidbench.bench.dynamic), one row per episode, stored and resumed like ``run`` (fluidbench.bench.store), into a result folder.

Table (docs/dynamic.md): DIR/episodes.parquet and .csv with exactly :data:`EPISODE_COLUMNS`; DIR/trajectories.parquet
with the key columns, ``t`` (list of s) and ``q`` (list of per-tick states, rad); DIR/meta.json (provenance, as for
``run``). DIR/episodes.jsonl is the append-only store (a row also carries setup_s, wall_s and the fluid model update
times, kept there only).

Isolation (``executor="process"``, the default): every episode runs in a forked process of a worker server of the run
executor (fluidbench.bench.executor, :class:`EpisodeTask`), so a crash (segfault, abort) or a kill at
``DynamicConfig.episode_limit_s`` becomes that episode's ``error`` row and the suite goes on; ``jobs`` servers run
episodes at a time. ``executor="inline"`` runs them in this process (no isolation; exceptions still become
``error`` rows).
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fluidbench.bench.dynamic import (
    OMPL_POLICIES,
    REACTIVE,
    EpisodeOptions,
    FluidPolicy,
    Judge,
    Latency,
    OmplPolicy,
    Outcome,
    percentile,
    private_problem,
    simulate,
)
from fluidbench.bench.harness import seed_ompl, set_up
from fluidbench.bench.jobs import Row, SuiteConfig
from fluidbench.bench.store import RunStore
from fluidbench.bench.suite import folder_meta, session
from fluidbench.planning.contract import Reactive
from fluidbench.planning.registry import Preset
from fluidbench.world.errors import InputError
from fluidbench.world.motion import base_covered
from fluidbench.world.problem import Problem, Query

EPISODE_COLUMNS: tuple[str, ...] = (
    "suite", "family", "problem", "query", "preset", "planner", "policy", "checker", "latency", "period_s",
    "max_joint_speed", "speed_scale", "seed", "run", "outcome", "success", "message", "time_to_goal_s", "sim_time_s",
    "collision_time_s", "path_length", "clearance_min", "ticks", "replans", "compute_median_s", "compute_p99_s",
    "compute_max_s", "deadline_misses", "horizon_s",
)
EPISODE_KEY = ("suite", "problem", "query", "preset", "policy", "latency", "speed_scale", "run")
"""An episode's identity in the store and the tables (every episode exactly once)."""
_INT = ("seed", "run", "ticks", "replans", "deadline_misses")
_TEXT = ("suite", "family", "problem", "query", "preset", "planner", "policy", "checker", "latency", "outcome",
         "message")


@dataclass(frozen=True)
class DynamicConfig:
    """How the suite runs: `runs` per cell (run i seeded `seed + i`), latency, speed scales, suite name, the
    replanning budget of OMPL policies (None: the problem's period, s)."""

    runs: int = 1
    seed: int = 1
    latency: Latency = Latency.MEASURED
    speed_scales: tuple[float, ...] = (1.0,)
    policies: tuple[str, ...] = OMPL_POLICIES
    suite: str = "dynamic"
    replan_budget_s: float | None = None
    episode_limit_s: float = 3600.0
    """Wall time after which the process executor kills an episode (an ``error`` row), s."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "latency", Latency(self.latency))
        object.__setattr__(self, "speed_scales", tuple(float(s) for s in self.speed_scales))
        object.__setattr__(self, "policies", tuple(self.policies))
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError("runs must be an integer >= 1")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 1:
            raise ValueError("seed must be an integer >= 1 (OMPL replaces seed 0 by 1)")
        if not (math.isfinite(self.episode_limit_s) and self.episode_limit_s > 0):
            raise ValueError("episode_limit_s must be a finite number of seconds > 0")
        if not self.speed_scales or not all(math.isfinite(s) and s > 0 for s in self.speed_scales):
            raise ValueError("speed scales must be finite numbers > 0")
        unknown = [p for p in self.policies if p not in OMPL_POLICIES]
        if unknown or not self.policies:
            raise ValueError(f"policies must be among {', '.join(OMPL_POLICIES)}, got {', '.join(unknown) or 'none'}")


@dataclass(frozen=True)
class EpisodeJob:
    """One episode: a preset under a policy on one query at one speed scale."""

    problem: Problem
    query: Query
    preset: Preset
    policy: str
    speed_scale: float
    run: int
    seed: int

    def key(self, config: DynamicConfig) -> tuple:
        """The EPISODE_KEY values."""
        return (config.suite, self.problem.name, self.query.name, self.preset.name, self.policy,
                config.latency.value, float(self.speed_scale), self.run)


def episode_key(row: Row) -> tuple:
    """The EPISODE_KEY of a row."""
    return (str(row["suite"]), str(row["problem"]), str(row["query"]), str(row["preset"]), str(row["policy"]),
            str(row["latency"]), float(row["speed_scale"]), int(row["run"]))


def episode_jobs(problems: Sequence[Problem], presets: Sequence[Preset], config: DynamicConfig) -> Iterator[EpisodeJob]:
    """Every episode: problem, preset, policy (fluid presets: "reactive" only), speed scale, query, run."""
    for problem in problems:
        for preset in presets:
            for policy in (config.policies if preset.is_ompl else (REACTIVE,)):
                for scale in config.speed_scales:
                    for query in problem.queries:
                        for run in range(config.runs):
                            yield EpisodeJob(problem, query, preset, policy, scale, run, config.seed + run)


def check_scales(problems: Sequence[Problem], scales: Sequence[float]) -> None:
    """InputError if an obstacle covers the base within the horizon at one of the speed scales (the loader checks
    scale 1; docs/dynamic.md)."""
    for problem in problems:
        for scale in scales:
            for i, m in enumerate(problem.moving):
                when = base_covered(m, problem.dynamics.horizon, scale) if m.motion is not None else None
                if when is not None:
                    raise InputError(problem.source or problem.name, f"obstacles[{i}].motion",
                                     f"at --speed-scale {scale:g} the obstacle covers the base at t = {when:.4g} s")


# ------------------------------------------------------------------------------------------------- one episode
def _base_row(job: EpisodeJob, config: DynamicConfig) -> Row:
    dyn = job.problem.dynamics
    return {
        "suite": config.suite, "family": job.problem.family, "problem": job.problem.name, "query": job.query.name,
        "preset": job.preset.name, "planner": job.preset.algorithm, "policy": job.policy,
        "checker": job.preset.checker, "latency": config.latency.value, "period_s": dyn.period,
        "max_joint_speed": dyn.max_joint_speed, "speed_scale": float(job.speed_scale), "seed": job.seed,
        "run": job.run, "horizon_s": dyn.horizon,
    }


def _error_row(job: EpisodeJob, config: DynamicConfig, message: str, **extra: Any) -> Row:
    return {**_base_row(job, config), "outcome": Outcome.ERROR.value, "success": False, "message": message,
            "time_to_goal_s": math.nan, "sim_time_s": 0.0, "collision_time_s": math.nan, "path_length": math.nan,
            "clearance_min": math.nan, "ticks": 0, "replans": 0, "compute_median_s": math.nan,
            "compute_p99_s": math.nan, "compute_max_s": math.nan, "deadline_misses": 0, "t": [], "path": None,
            **extra}


def _clearance(problem: Problem, t: np.ndarray, q: np.ndarray, scale: float) -> float:
    """Minimum FCL distance (m) between arm and obstacles over the recorded states, obstacles posed at each time."""
    judge = Judge(problem, scale)
    best = math.inf
    for ti, qi in zip(t, q):
        judge.pose(float(ti))
        best = min(best, judge.scene.distance(qi))
    return best


def run_episode(job: EpisodeJob, config: DynamicConfig,
                phase: Callable[[str, dict[str, Any]], None] | None = None) -> Row:
    """One episode in this process -> its row (never raises: a failure is an ``error`` row with its text).
    ``phase("solve", {"setup_s": ...})`` is called once the planner is set up (the executor's watchdog then applies
    the episode's time limit)."""
    began = time.perf_counter()
    try:
        seed_ompl(job.seed)
        problem = private_problem(job.problem)  # the policy re-poses its own scene
        planner, setup_s, error = set_up(job.preset, problem)
        if planner is None:
            return _error_row(job, config, error, setup_s=setup_s)
        if phase is not None:
            phase("solve", {"setup_s": setup_s})
        if job.preset.is_ompl:
            policy: Any = OmplPolicy(planner, problem, job.query, job.policy, job.seed, config.replan_budget_s,
                                     delayed=config.latency == Latency.MEASURED)
        elif isinstance(planner, Reactive):
            policy = FluidPolicy(planner, problem, job.query, delayed=config.latency == Latency.MEASURED)
        else:
            return _error_row(job, config, f"model not applicable: preset {job.preset.name!r} has no reactive "
                                           "interface (set_obstacles, direction, distances: "
                                           "fluidbench.planning.contract.Reactive)", setup_s=setup_s)
        options = EpisodeOptions(latency=config.latency, speed_scale=job.speed_scale)
        gc.collect()
        gc.freeze()  # the heap so far is never scanned again: no multi-ms collections inside the control loop
        try:
            sim_began = time.perf_counter()
            ep = simulate(problem, job.query, policy, options)
            wall_s = time.perf_counter() - sim_began
        finally:
            gc.unfreeze()
        compute = list(ep.compute_s)
        dt = problem.dynamics.period
        update = list(getattr(policy, "update_s", []))
        return {
            **_base_row(job, config), "outcome": ep.outcome.value, "success": ep.outcome == Outcome.REACHED,
            "message": ep.message, "time_to_goal_s": ep.time_to_goal_s, "sim_time_s": ep.sim_time_s,
            "collision_time_s": ep.collision_time_s,
            "path_length": float(np.sum(np.linalg.norm(np.diff(ep.q, axis=0), axis=1))),
            "clearance_min": _clearance(job.problem, ep.t, ep.q, job.speed_scale),
            "ticks": len(ep.t) - 1, "replans": ep.replans if job.preset.is_ompl else math.nan,
            "compute_median_s": percentile(compute, 50), "compute_p99_s": percentile(compute, 99),
            "compute_max_s": max(compute, default=math.nan), "deadline_misses": sum(c > dt for c in compute),
            # store-only extensions
            "setup_s": setup_s, "wall_s": wall_s, "calls": len(compute),
            "update_median_s": percentile(update, 50), "update_p99_s": percentile(update, 99),
            "cpu_median_s": percentile(ep.compute_cpu_s, 50), "cpu_p99_s": percentile(ep.compute_cpu_s, 99),
            "t": ep.t.tolist(), "path": ep.q,
        }
    except Exception as error:  # noqa: BLE001 - one failing episode never stops the suite
        return _error_row(job, config, f"harness error: {type(error).__name__}: {error}",
                          wall_s=time.perf_counter() - began)


# --------------------------------------------------------------------------------------------------- the tables
def episodes_frame(rows: Sequence[Row]) -> pd.DataFrame:
    """Rows -> the episodes table: exactly EPISODE_COLUMNS, stable dtypes, NaN for missing numbers."""
    frame = pd.DataFrame(list(rows), columns=list(EPISODE_COLUMNS))
    frame["success"] = frame["success"].astype("boolean")
    for col in _INT:
        frame[col] = pd.to_numeric(frame[col]).astype("Int64")
    for col in _TEXT:
        frame[col] = frame[col].astype("string")
    for col in set(EPISODE_COLUMNS) - set(_INT) - set(_TEXT) - {"success"}:
        frame[col] = pd.to_numeric(frame[col]).astype(float)
    return frame


def trajectories_frame(rows: Sequence[Row]) -> pd.DataFrame:
    """The key columns + ``t`` (list of s) + ``q`` (list of states, rad) of every episode with a trajectory."""
    kept = [{**{k: row[k] for k in EPISODE_KEY}, "t": list(row["t"]), "q": [list(x) for x in row["path"]]}
            for row in rows if row.get("path") is not None]
    return pd.DataFrame(kept, columns=[*EPISODE_KEY, "t", "q"])


class EpisodeStore(RunStore):
    """The run store for episodes: DIR/episodes.jsonl, keyed by EPISODE_KEY; final tables episodes.parquet/.csv,
    trajectories.parquet and meta.json."""

    RUNS_FILE = "episodes.jsonl"
    OUTPUTS = ("episodes.parquet", "episodes.csv", "trajectories.parquet")
    RESULT_SETTINGS = ("seed", "replan_budget_s")

    @staticmethod
    def key(row: Row) -> tuple:
        return episode_key(row)

    def write_tables(self, rows: list[Row], meta: dict[str, Any]) -> tuple[pd.DataFrame, pd.DataFrame]:
        episodes, trajectories = episodes_frame(rows), trajectories_frame(rows)
        self.directory.mkdir(parents=True, exist_ok=True)
        episodes.to_parquet(self.directory / "episodes.parquet", index=False)
        episodes.to_csv(self.directory / "episodes.csv", index=False)
        trajectories.to_parquet(self.directory / "trajectories.parquet", index=False)
        self.write_meta(meta)
        return episodes, trajectories


# ------------------------------------------------------------------------------------------------ isolation
@dataclass(frozen=True)
class EpisodeTask:
    """One episode as a task of the run executor (fluidbench.bench.worker.Task): run in a forked process of a worker
    server, so a crash (segfault, abort) or a kill at the time limit costs that episode only, as an ``error`` row."""

    query: int
    preset: Preset
    policy: str
    speed_scale: float
    run_number: int
    seed: int
    config: DynamicConfig

    @classmethod
    def of(cls, job: EpisodeJob, config: DynamicConfig) -> EpisodeTask:
        return cls(job.problem.queries.index(job.query), job.preset, job.policy, job.speed_scale, job.run, job.seed,
                   config)

    def job(self, problem: Problem) -> EpisodeJob:
        return EpisodeJob(problem, problem.queries[self.query], self.preset, self.policy, self.speed_scale,
                          self.run_number, self.seed)

    def run(self, job: EpisodeJob, phase: Callable[[str, dict[str, Any]], None]) -> Row:
        return run_episode(job, self.config, phase)

    def failed(self, job: EpisodeJob, status: Any, message: str, timing: dict[str, Any]) -> Row:
        return _error_row(job, self.config, f"{status.name}: {message}",
                          **{k: v for k, v in timing.items() if k == "setup_s"})


def limits(config: DynamicConfig) -> SuiteConfig:
    """The executor's time limits for episodes: setup as for runs, an episode (its "solve" phase) at most
    ``config.episode_limit_s`` s of wall time."""
    return SuiteConfig(runs=1, budget_s=config.episode_limit_s, grace_s=0.0, share_setup=False)


EXECUTORS = ("process", "inline")


# ------------------------------------------------------------------------------------------------ into a folder

class DynamicRun:
    """A dynamic suite into a result folder, in two steps as :class:`fluidbench.bench.suite.SuiteRun`: ``prepare``
    checks inputs and the folder (InputError, nothing written), ``execute`` runs the missing episodes."""

    def __init__(self, problems: Sequence[Problem], presets: Sequence[Preset], config: DynamicConfig,
                 store: EpisodeStore, meta: dict[str, Any]) -> None:
        self.problems, self.presets, self.config, self.store, self.meta = list(problems), list(presets), config, store, meta
        self.jobs = list(episode_jobs(self.problems, self.presets, config))
        done = store.keys()
        self.todo = [job for job in self.jobs if job.key(config) not in done]

    @classmethod
    def prepare(cls, out: Any, problems: Sequence[Problem], presets: Sequence[Preset], config: DynamicConfig, *,
                resume: bool = False, force: bool = False, command: Sequence[str] | str | None = None) -> DynamicRun:
        """Check the speed scales against every motion and the folder (resume compatibility); nothing is written."""
        import dataclasses

        check_scales(problems, config.speed_scales)
        settings = {**dataclasses.asdict(config), "latency": config.latency.value}
        meta = folder_meta(problems, presets, settings, command)
        store = EpisodeStore.open(out, meta, resume=resume, force=force)
        return cls(problems, presets, config, store, meta)

    def execute(self, jobs: int = 1, on_row: Callable[[Row], None] | None = None,
                executor: str = "process") -> pd.DataFrame:
        """Run the missing episodes into the folder; the episodes table. ``executor``: "process" (each episode in
        a forked process of a worker server, fluidbench.bench.executor; ``jobs`` servers at a time) or "inline" (in this
        process, one after another; no isolation)."""
        if executor not in EXECUTORS:
            raise ValueError(f"unknown executor {executor!r} (known: {', '.join(EXECUTORS)})")
        if executor == "inline" and jobs != 1:
            raise ValueError("the inline executor runs one episode at a time (no --jobs)")
        with session(self.meta, self.store, count_column="outcome") as meta:
            meta["jobs"], meta["executor"] = jobs, executor
            for row in self._rows(jobs, executor):
                self.store.append(row)
                if on_row is not None:
                    on_row(row)
        episodes, _ = self.store.finish(meta, order=[job.key(self.config) for job in self.jobs])
        return episodes

    def _rows(self, jobs: int, executor: str) -> Iterator[Row]:
        if executor == "inline":
            for job in self.todo:
                yield run_episode(job, self.config)
            return
        from fluidbench.bench.executor import ProcessExecutor, make_task_specs

        specs = make_task_specs([(job.problem, EpisodeTask.of(job, self.config)) for job in self.todo],
                                limits(self.config))
        with ProcessExecutor(jobs) as pool:
            yield from pool.run_specs(self.todo, specs)


def run_dynamic(out: str | Path, problems: Sequence[Problem], presets: Sequence[Preset],
                config: DynamicConfig = DynamicConfig(), *, resume: bool = False, jobs: int = 1,
                executor: str = "process") -> pd.DataFrame:
    """Prepare and execute a dynamic suite into ``out``; returns the episodes table."""
    return DynamicRun.prepare(out, problems, presets, config, resume=resume).execute(jobs, executor=executor)
