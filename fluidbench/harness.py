"""The suite: problems x presets x queries x runs, timed and graded the same way for every planner.

The harness, never the planner, measures: time_s (perf_counter around solve), cpu_s (process time), setup_s (per
problem), checks (the shared Scene's counter during solve), then re-checks every returned path with FCL at
resolution_rad / strict_factor (recheck_s), computes the DESIGN §6 metrics with metrics.path_metrics, and applies the
same OMPL PathSimplifier stage to every solved path (simplify_s). A planner that raises becomes an ABORT row.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from fluidbench.metrics import path_metrics, path_length, smoothness
from fluidbench.ompl_space import simplify_path
from fluidbench.planner import Planner, PlanResult, Status
from fluidbench.problem import Problem, Query
from fluidbench.registry import Preset

ENDPOINT_TOL_RAD = 1e-6


@dataclass(frozen=True)
class SuiteConfig:
    """How a suite runs: `runs` per (problem, query, preset), run i seeded `seed + i`, `budget_s` seconds per solve."""

    runs: int = 10
    budget_s: float = 1.0
    seed: int = 1
    suite: str = "default"
    strict_factor: float = 10.0
    simplify_time_s: float = 1.0
    metric_step_rad: float = 0.05

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError("runs must be >= 1")
        if not self.budget_s > 0:
            raise ValueError("budget must be > 0 seconds")
        if self.seed < 1:
            raise ValueError("seed must be >= 1 (OMPL replaces seed 0 by 1)")


@dataclass(frozen=True)
class Job:
    """One run of one preset on one query."""

    problem: Problem
    query: Query
    preset: Preset
    run: int
    seed: int


def jobs(problems: Sequence[Problem], presets: Sequence[Preset], config: SuiteConfig) -> Iterator[Job]:
    """Every run of the suite, problem-major (so each planner is set up once per problem)."""
    for problem in problems:
        for preset in presets:
            for query in problem.queries:
                for run in range(config.runs):
                    yield Job(problem, query, preset, run, config.seed + run)


def recheck(problem: Problem, query: Query, path: np.ndarray, strict_factor: float) -> tuple[bool, str]:
    """Strict FCL re-check of a path: endpoints, bounds, and collisions every resolution_rad / strict_factor."""
    if path is None or len(path) == 0:
        return False, "no path"
    if np.max(np.abs(path[0] - query.start)) > ENDPOINT_TOL_RAD:
        return False, "path does not start at the start"
    if np.max(np.abs(path[-1] - query.goal)) > ENDPOINT_TOL_RAD:
        return False, "path does not end at the goal"
    bounds = problem.bounds
    if np.any(path < bounds.lower - ENDPOINT_TOL_RAD) or np.any(path > bounds.upper + ENDPOINT_TOL_RAD):
        return False, "path leaves the joint bounds"
    bad = problem.scene.first_invalid(path, problem.resolution_rad / strict_factor)
    if bad is not None:
        return False, f"collision on segment {bad} at the strict resolution"
    return True, ""


def evaluate(job: Job, result: PlanResult, timing: dict[str, float], config: SuiteConfig) -> dict[str, Any]:
    """One §8 row from a planner's result: strict re-check, shared metrics and the shared simplification stage."""
    problem, query, preset = job.problem, job.query, job.preset
    row: dict[str, Any] = {
        "suite": config.suite, "family": problem.family, "problem": problem.name, "query": query.name,
        "solvable": query.solvable, "preset": preset.name, "planner": preset.algorithm,
        "params": preset.params_json(), "seed": job.seed, "run": job.run, "status": result.status.name,
        "solved": result.solved, "message": result.message, "first_solution_s": result.first_solution_s,
        "resolution_rad": problem.resolution_rad, "budget_s": config.budget_s,
        "strict_resolution_rad": problem.resolution_rad / config.strict_factor,
        "info": json.dumps(result.info, sort_keys=True),
        "progress": json.dumps([[float(t), float(c)] for t, c in result.progress]),
        "problem_file": str(problem.source) if problem.source else None, **timing,
        "path": None if result.path is None else np.asarray(result.path, dtype=float).tolist(),
    }
    if not result.solved or result.path is None:
        return row
    path = np.asarray(result.path, dtype=float)
    began = time.perf_counter()
    row["valid"], row["recheck_message"] = recheck(problem, query, path, config.strict_factor)
    row["recheck_s"] = time.perf_counter() - began
    row.update(path_metrics(problem, path, step=config.metric_step_rad))
    began = time.perf_counter()
    simplified = simplify_path(problem, path, config.simplify_time_s)
    row["simplify_s"] = time.perf_counter() - began
    row["path_length_simplified"] = path_length(simplified)
    row["smoothness_simplified"] = smoothness(simplified)
    row["valid_simplified"] = recheck(problem, query, simplified, config.strict_factor)[0]
    return row


def solve_timed(planner: Planner, job: Job, budget_s: float) -> tuple[PlanResult, dict[str, float]]:
    """Run one solve, timed by the harness; an exception becomes an ABORT result with its text."""
    scene = job.problem.scene
    scene.reset_checks()
    wall, cpu = time.perf_counter(), time.process_time()
    try:
        result = planner.solve(job.query, budget_s, job.seed)
    except Exception as error:  # noqa: BLE001 - one failing run must not stop the suite
        result = PlanResult(Status.ABORT, message=f"{type(error).__name__}: {error}")
    timing = {"time_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
              "checks": scene.checks}
    return result, timing


def run_suite(
    problems: Sequence[Problem],
    presets: Sequence[Preset],
    config: SuiteConfig = SuiteConfig(),
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every job of the suite in this process, sequentially; returns the rows (one per run, with its path)."""
    rows: list[dict[str, Any]] = []
    planners: dict[tuple[str, str], tuple[Planner | None, float, str]] = {}
    for job in jobs(problems, presets, config):
        key = (job.problem.name, job.preset.name)
        if key not in planners:
            planners[key] = _set_up(job.preset, job.problem)
        planner, setup_s, error = planners[key]
        if planner is None:
            result, timing = PlanResult(Status.ABORT, message=error), {}
        else:
            result, timing = solve_timed(planner, job, config.budget_s)
        timing["setup_s"] = setup_s
        row = evaluate(job, result, timing, config)
        rows.append(row)
        if on_row is not None:
            on_row(row)
    return rows


def _set_up(preset: Preset, problem: Problem) -> tuple[Planner | None, float, str]:
    """Build the preset's planner and run its per-problem setup, timed (setup_s)."""
    began = time.perf_counter()
    try:
        planner = preset.build()
        planner.setup(problem)
    except Exception as error:  # noqa: BLE001 - recorded as ABORT rows for this problem
        return None, time.perf_counter() - began, f"setup failed: {type(error).__name__}: {error}"
    return planner, time.perf_counter() - began, ""
