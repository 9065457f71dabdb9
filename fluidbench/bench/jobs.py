"""A suite's units of work and the shapes every layer above shares: the suite settings, one job (one run of one preset
on one query), a row (one run's result, the §8 columns), its key, and the order of jobs.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from fluidbench.planning.registry import Preset
from fluidbench.world.problem import Problem, Query

RECHECK_BAND_M = 1e-4
"""States whose exact planar clearance is below this (m) are judged by FCL in the strict re-check."""

Row = dict[str, Any]
Key = tuple[str, str, str, str, int]
KEY_COLUMNS = ("suite", "problem", "query", "preset", "run")
"""A run's identity in the store and the final table (every run exactly once)."""
TIMING_COLUMNS = ("time_s", "cpu_s", "setup_s", "recheck_s", "simplify_s", "first_solution_s", "process_s", "progress",
                  "process_runs_before")
"""Columns that depend on timing (or, process_runs_before, on which worker ran what); everything else in a row is
reproducible for planners that stop at their first solution (same seed, same table)."""
PROCESS_PER = ("preset", "run")
"""What one forked process serves in the process executor: a preset's runs (on a worker), or one run."""


@dataclass(frozen=True)
class SuiteConfig:
    """How a suite runs: `runs` per (problem, query, preset), run i seeded `seed + i`, `budget_s` seconds per solve.

    grace_s: a solve still running at budget_s + grace_s is killed (TIMEOUT row); None = max(2 s, budget_s).
    setup_timeout_s / evaluate_timeout_s: the same limit for a planner's setup and for the harness's grading.
    strict_factor: the re-check runs at resolution_rad / strict_factor. recheck_band_m: see
    :func:`fluidbench.bench.grading.recheck`. share_setup: the process executor sets a preset up once per problem
    and forks that group's runs from the set-up state (:class:`fluidbench.bench.worker.SharedSetups`); False:
    every run sets its planner up in its own process. process_per: "preset" (the process executor runs a preset's
    runs one after another in one forked process per worker, each seeded as in a fresh one; a run that crashes or
    is killed ends it, and the next run gets a fresh process) or "run" (a fresh forked process for every run).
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
    share_setup: bool = True
    process_per: str = "preset"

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
        if self.process_per not in PROCESS_PER:
            raise ValueError(f"process_per must be one of {', '.join(PROCESS_PER)}, got {self.process_per!r}")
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

