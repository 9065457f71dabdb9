"""fluidbench: the ACRA 2012 fluid S-space planner against OMPL's sampling planners on planar arms.

The Python API (the README's "Python API" section runs it). ``import fluidbench`` is light: OMPL, FCL, numba and
pandas are imported by the functions that need them.

- :func:`load_problem` / :func:`load_problems`: problem files (docs/problems.md) -> :class:`Problem` objects.
- :func:`make_planner`: a preset by name (or ``NAME@RES``, or a path to a preset .toml) -> a fresh planner object with
  ``setup(problem)`` and ``solve(query, budget_s, seed) -> PlanResult`` (docs/planners.md).
- :func:`run_suite`: problems x presets x queries x runs, timed, re-checked and graded like ``fluidbench run``
  -> the run table as a DataFrame (docs/results.md); into a result folder with ``out``.
- :func:`load_results`: the run table of a result folder.
- :class:`Planner`, :class:`Status`, :class:`PlanResult`: the contract a planner implements and what a solve
  returns (a status prints as its name); a planner class can be given to :func:`make_planner` and :func:`run_suite`
  directly (docs/planners.md, "Adding a planner"). :class:`Reposable`, :class:`Reactive`: optional abilities,
  tested with ``isinstance``.
- :func:`check_planner`: the conformance checks (``fluidbench check-planner``) on a preset, a preset file or a class.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    import pandas as pd

    from fluidbench.bench.conformance import Conformance
    from fluidbench.planning.contract import Planner, PlanResult, Reactive, Reposable, Status
    from fluidbench.planning.registry import Preset
    from fluidbench.world.problem import Problem, Query

__all__ = ["__version__", "load_problem", "load_problems", "make_planner", "run_suite", "load_results",
           "check_planner", "Planner", "Status", "PlanResult", "Reposable", "Reactive", "Problem", "Query"]

_LAZY = {"Planner": "fluidbench.planning.contract", "Status": "fluidbench.planning.contract",
         "PlanResult": "fluidbench.planning.contract", "Reposable": "fluidbench.planning.contract",
         "Reactive": "fluidbench.planning.contract",
         "Problem": "fluidbench.world.problem", "Query": "fluidbench.world.problem"}


def __getattr__(name: str) -> Any:
    """Planner, Status, PlanResult, Reposable, Reactive, Problem and Query, imported on first use."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fluidbench' has no attribute {name!r}")


def check_planner(planner: str | Path | type | Preset, *, budget_s: float = 0.3,
                  links: int | None = None) -> Conformance:
    """The conformance checks (fluidbench.bench.conformance, docs/planners.md "Checking a planner") on a preset name,
    NAME@RES, a preset file or a planner class (``links`` N: on the N-link scene): ``.passed``, ``.lines()`` (one per
    failed check), ``.results``."""
    from fluidbench.bench.conformance import check_planner as check

    return check(planner, budget_s=budget_s, links=links)


def load_problem(path: str | Path) -> Problem:
    """One problem file, validated (fluidbench.world.errors.InputError "FILE: FIELD: REASON" on bad input)."""
    from fluidbench.world.problem import load_problem as load

    return load(path)


def load_problems(paths: str | Path | Sequence[str | Path]) -> list[Problem]:
    """Problem files and folders (every *.toml below a folder, sorted); duplicate problem names are an error."""
    from fluidbench.world.problem import load_problems as load

    return load(paths)


def make_planner(name: str | type) -> Planner:
    """A fresh planner of the preset ``name``: a file stem of planners/, ``NAME@RES``, a path to a .toml, or a
    planner class (made by its ``from_params``, else by ``Class()``).

    Call ``setup(problem)`` once per problem, then ``solve(query, budget_s, seed)`` per query. This runs in the
    calling process; :func:`run_suite` adds the harness (isolated processes, seeds, strict re-check, metrics).
    """
    return _presets([name])[0].build()


def _presets(planners: str | type | Sequence[str | type | Preset] | None) -> list[Preset]:
    from fluidbench.planning.registry import Preset, resolve_presets
    from fluidbench.world.errors import InputError

    if isinstance(planners, str):
        planners = [n.strip() for n in planners.split(",")]
    if planners is None:
        return resolve_presets(None)
    if isinstance(planners, type):
        planners = [planners]
    if not planners or not all(isinstance(p, (Preset, type)) or (isinstance(p, str) and p) for p in planners):
        raise InputError("run_suite", "planners", f"expected preset names, Preset objects or planner classes, got "
                                                  f"{planners!r}")
    names = [p for p in planners if isinstance(p, str)]
    by_name = iter(resolve_presets(names)) if names else iter(())
    return [p if isinstance(p, Preset) else Preset.from_class(p) if isinstance(p, type) else next(by_name)
            for p in planners]


def run_suite(problems: Problem | str | Path | Sequence[Problem | str | Path],
              planners: str | type | Sequence[str | type | Preset] | None = None, *, runs: int = 10,
              budget_s: float = 1.0,
              seed: int = 1, suite: str = "default", out: str | Path | None = None, executor: str = "process",
              jobs: int = 1, resume: bool = False, force: bool = False, process_per: str = "preset") -> pd.DataFrame:
    """Run a suite and return its run table (one row per run; columns: docs/results.md).

    problems: Problem objects, problem files or folders. planners: preset names (a list or "a,b"), Preset objects,
    planner classes (docs/planners.md, "Adding a planner"), or None for every preset plus the default resolution
    variants. Run i uses seed ``seed + i``; ``budget_s``
    seconds per solve. executor: "process" (runs in forked worker processes: isolation and reproducible OMPL
    seeds; ``jobs`` at a time), "inline" (in this process) or "dask" (a local cluster of ``jobs`` workers).
    process_per: "preset" (a process per preset, replaced after a crash or kill) or "run" (a fresh one per run).

    out=None keeps everything in memory. With ``out`` the suite runs into that result folder exactly like
    ``fluidbench run --out``: runs.jsonl as it goes, then runs.parquet, runs.csv, paths.parquet, meta.json and
    summary.md; ``resume`` completes an interrupted suite there, ``force`` replaces what the folder holds.
    """
    from fluidbench.bench.executor import make_executor
    from fluidbench.bench.jobs import SuiteConfig
    from fluidbench.bench.results import to_frame
    from fluidbench.bench.suite import SuiteRun
    from fluidbench.bench.suite import run_suite as run_jobs
    from fluidbench.world.problem import Problem as ProblemType
    from fluidbench.world.problem import load_problems as load

    items = [problems] if isinstance(problems, (ProblemType, str, Path)) else list(problems)
    files = [p for p in items if not isinstance(p, ProblemType)]
    loaded = iter(load(files)) if files else iter(())
    chosen_problems = [p if isinstance(p, ProblemType) else next(loaded) for p in items]
    presets = _presets(planners)
    config = SuiteConfig(runs=runs, budget_s=budget_s, seed=seed, suite=suite, process_per=process_per)
    prepared = None
    if out is not None:
        command = (f"fluidbench.run_suite(problems={[str(p.source or p.name) for p in chosen_problems]}, "
                   f"planners={[p.name for p in presets]}, runs={runs}, budget_s={budget_s!r}, seed={seed}, "
                   f"suite={suite!r}, out={str(out)!r})")
        prepared = SuiteRun.prepare(Path(out), chosen_problems, presets, config, resume=resume, force=force,
                                    command=command)
    pool = make_executor(executor, jobs=jobs)
    try:
        if prepared is None:
            return to_frame(run_jobs(chosen_problems, presets, config, executor=pool))
        frame = prepared.execute(pool)
    finally:
        pool.close()
    from fluidbench.analysis.report import report_table, write_summary

    write_summary(Path(out), report_table(frame))
    return frame


def load_results(directory: str | Path) -> pd.DataFrame:
    """The run table (runs.parquet) of a finished result folder; InputError for an interrupted or other folder."""
    import pandas as pd

    from fluidbench.bench.store import finished_result_dir

    return pd.read_parquet(finished_result_dir(directory) / "runs.parquet")
