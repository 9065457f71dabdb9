"""What the executor sends a worker server for one run (:class:`RunSpec`), the other kinds of run it can carry
(:class:`Task`), and what such a run executes and reports when it produced no row (:func:`job_of`, :func:`failed_run`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from fluidbench.bench.harness import failed_row
from fluidbench.bench.jobs import Job, Row, SuiteConfig
from fluidbench.planning.contract import Status
from fluidbench.planning.registry import Preset


@dataclass(frozen=True)
class RunSpec:
    """What a worker needs for one run: the problem (pickled, sent once per server), preset, query, run, seed."""

    token: str
    problem: bytes | None
    preset: Preset
    query: int
    run: int
    seed: int
    config: SuiteConfig
    sys_path: tuple[str, ...]
    task: Task | None = None
    """None: a planning run (harness.execute). Otherwise another kind of run through the same machinery (e.g.
    an episode of fluidbench.bench.episodes); ``config`` then only sets the time limits ("solve" = the task's main
    phase)."""


class Task(Protocol):
    """Another kind of run through the worker servers: a picklable object that builds its job from the problem,
    runs it in the forked process (calling ``phase`` as :func:`fluidbench.bench.harness.execute` does) and makes the row of
    a run that produced none (crash, kill, server failure)."""

    def job(self, problem: Any) -> Any: ...

    def run(self, job: Any, phase: Callable[[str, dict[str, Any]], None]) -> Row: ...

    def failed(self, job: Any, status: Status, message: str, timing: dict[str, Any]) -> Row: ...


def failed_run(spec_task: Task | None, job: Any, config: SuiteConfig, status: Status, message: str,
               timing: dict[str, Any] | None = None) -> Row:
    """The row of a run that produced none (crash, kill, a server that died): the task's, or harness.failed_row."""
    if spec_task is not None:
        return spec_task.failed(job, status, message, dict(timing or {}))
    return failed_row(job, config, status, message, timing)


def job_of(spec: RunSpec, problem: Any) -> Any:
    """What the run of ``spec`` executes on ``problem``: the task's job, or the planning Job of its query."""
    if spec.task is not None:
        return spec.task.job(problem)
    return Job(problem, problem.queries[spec.query], spec.preset, spec.run, spec.seed)
