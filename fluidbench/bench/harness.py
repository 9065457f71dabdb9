"""One run, timed and graded the same way for every planner.

The harness, never the planner, measures: time_s (perf_counter around solve), cpu_s (process time), setup_s (the
preset's per-problem setup, timed in the process that solves), checks (the shared Scene's counter during solve), then
re-checks every returned path at resolution_rad / strict_factor (recheck_s; :func:`fluidbench.bench.grading.recheck`),
computes the path metrics with metrics.path_metrics, and applies the same OMPL PathSimplifier stage to every solved
path (simplify_s).

One run = :func:`execute`: seed OMPL's RNG with the run's seed (run i of a preset uses ``seed + i``), build the preset's
planner, set it up, solve, grade. :mod:`fluidbench.bench.worker` runs each :func:`execute` in a forked worker process
(isolation: ABORT / CRASH / TIMEOUT rows; OMPL seeded per run; ``process_s``); :mod:`fluidbench.bench.suite` ties the
runs of a suite together.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from fluidbench.bench.grading import recheck
from fluidbench.bench.jobs import Job, Row, SuiteConfig
from fluidbench.bench.metrics import path_length, path_metrics, smoothness
from fluidbench.planning.contract import Planner, PlanResult, Status
from fluidbench.planning.registry import Preset
from fluidbench.world.problem import Problem


def base_row(job: Job, config: SuiteConfig) -> Row:
    """The columns every row of a job has, whatever happened to it."""
    problem, query, preset = job.problem, job.query, job.preset
    return {
        "suite": config.suite, "family": problem.family, "problem": problem.name, "query": query.name,
        "solvable": query.solvable, "tier": None if query.tier is None else str(query.tier), "preset": preset.name,
        "planner": preset.algorithm, "params": preset.params_json(), "seed": job.seed, "run": job.run,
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
    from fluidbench.planning.ompl.space import simplify_path  # OMPL only where a path is graded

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

    from fluidbench.planning.ompl.space import set_ompl_log_level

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
