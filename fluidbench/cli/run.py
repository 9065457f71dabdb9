"""`fluidbench run`, `plan` and `check-planner`: a suite, one query, one planner's conformance checks."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fluidbench.analysis.report import render_compact, report_table, write_summary
from fluidbench.bench.harness import execute
from fluidbench.bench.jobs import PROCESS_PER, Job, SuiteConfig
from fluidbench.bench.progress import progress_bar
from fluidbench.bench.results import to_frame
from fluidbench.cli.common import _default_problem_paths, _names
from fluidbench.planning.registry import resolve_presets
from fluidbench.world.errors import InputError
from fluidbench.world.problem import Problem, load_problems


def cmd_run(args: argparse.Namespace) -> int:
    """fluidbench run: the suite into --out (runs.jsonl appended run by run; --resume completes a killed suite).

    Everything is checked before anything is written: problems, presets, numbers, the folder (resume compatibility).
    """
    import shlex

    from fluidbench.bench.executor import make_executor
    from fluidbench.bench.suite import SuiteRun

    where = "command line"
    if args.executor == "inline" and args.jobs != 1:
        raise InputError(where, "--jobs", "the inline executor runs one run at a time")
    if args.scheduler and args.executor not in ("process", "dask"):
        raise InputError(where, "--scheduler", f"needs --executor dask, not {args.executor}")
    config = SuiteConfig(runs=args.runs, budget_s=args.budget, seed=args.seed, suite=args.suite, grace_s=args.grace,
                         share_setup=not args.setup_per_run, process_per=args.process_per)
    problems = load_problems(args.problems or _default_problem_paths())
    presets = resolve_presets(_names(args.planners, "--planners") if args.planners is not None else None)
    command = ["fluidbench", "run", "--problems", *[str(p.source) for p in problems],
               "--planners", args.planners or ",".join(p.name for p in presets),
               "--runs", str(args.runs), "--budget", repr(args.budget), "--seed", str(args.seed),
               "--suite", args.suite, "--out", args.out, "--executor", args.executor, "--jobs", str(args.jobs)]
    command += (["--scheduler", args.scheduler] if args.scheduler else []) + (
        ["--grace", repr(args.grace)] if args.grace is not None else []) + (
        ["--setup-per-run"] if args.setup_per_run else []) + (
        ["--process-per", args.process_per] if args.process_per != "preset" else [])
    suite = SuiteRun.prepare(Path(args.out), problems, presets, config, resume=args.resume, force=args.force,
                             command=shlex.join(command))
    try:
        executor = make_executor(args.executor, jobs=args.jobs, scheduler=args.scheduler)
    except ImportError as error:
        raise InputError(where, "--executor", str(error)) from None
    except (OSError, TimeoutError) as error:
        print(f"fluidbench: cannot reach the Dask scheduler {args.scheduler}: {error}", file=sys.stderr)
        return 1
    if suite.stored:
        print(f"fluidbench: resuming {args.out}: {suite.stored} of {suite.total} runs stored, "
              f"{suite.total - suite.stored} to run", file=sys.stderr)
    bar = progress_bar(suite.total, initial=suite.stored, unit="run")

    def started(job: Job) -> None:
        bar.set_postfix_str(f"{job.problem.name} / {job.query.name} / {job.preset.name}")

    try:
        runs = suite.execute(executor, on_row=lambda row: bar.update(), on_start=started)
    except KeyboardInterrupt:
        bar.close()
        print(f"\nfluidbench: interrupted; {len(suite.store)} runs are stored in {args.out}/runs.jsonl: "
              f"the same command with --resume completes the suite", file=sys.stderr)
        return 130
    finally:
        bar.close()
        executor.close()
    out = Path(args.out)
    table = report_table(runs)
    write_summary(out, table)
    print(render_compact(table))
    print(f"\n{len(runs)} runs in {out}/ (runs.parquet, runs.csv, paths.parquet, runs.jsonl, meta.json); the full "
          "table with intervals: summary.md")
    return 0


def cmd_check_planner(args: argparse.Namespace) -> int:
    """fluidbench check-planner: the conformance checks (fluidbench.bench.conformance) on one planner; one line per
    failed check, exit 1 if any failed."""
    from fluidbench.bench.conformance import check_planner

    result = check_planner(args.preset_or_toml, budget_s=args.budget, links=args.links)
    print("\n".join(result.lines()))
    return 0 if result.passed else 1


def cmd_plan(args: argparse.Namespace) -> int:
    """fluidbench plan: one query with one preset, printed (and optionally plotted)."""
    problem: Problem = load_problems([args.problem])[0]
    names = _names(args.planner, "--planner")
    if len(names) != 1:
        raise InputError("command line", "--planner", f"plan runs one preset, got {len(names)}: {args.planner!r}")
    preset = resolve_presets(names)[0]
    try:
        query = problem.query(args.query) if args.query else problem.queries[0]
    except KeyError as error:
        raise InputError("command line", "--query", error.args[0]) from None
    config = SuiteConfig(runs=1, budget_s=args.budget, seed=args.seed, suite="plan")
    row = execute(Job(problem, query, preset, 0, args.seed), config)  # seeded, set up, solved and graded as in a suite
    path = row["path"]
    if args.plot and path is not None:
        from fluidbench.analysis.plots import plot_arm_frames

        plot_arm_frames(problem, path, Path(args.plot), title=f"{problem.name} / {query.name} / {preset.name}")
    if args.json:
        print(json.dumps(row, default=lambda v: None if v is None else str(v)))
    else:
        frame = to_frame([row])
        shown = ["status", "message", "valid", "time_s", "setup_s", "path_length", "path_length_simplified",
                 "ee_path_length", "smoothness", "clearance_min", "checks", "waypoints"]
        print(f"{problem.name} / {query.name} / {preset.name} ({preset.algorithm})")
        for col in shown:
            print(f"  {col:24s} {frame.at[0, col]}")
        if args.plot and path is not None:
            print(f"  plot written to {args.plot}")
    return 0 if row["solved"] else 1


def add_run(sub: argparse._SubParsersAction) -> None:
    """`fluidbench run` and its flags."""
    run = sub.add_parser("run", help="run a benchmark suite (default: the default suite)")
    run.add_argument("--problems", nargs="+", metavar="FILE_OR_DIR", help="problem files or folders")
    run.add_argument("--planners", "--planner", dest="planners", metavar="a,b,...",
                     help="comma-separated preset names or NAME@RES variants (default: every preset and the default "
                          "variants; docs/planners.md)")
    run.add_argument("--runs", type=int, default=10, help="runs per query and preset (default 10)")
    run.add_argument("--budget", type=float, default=1.0, help="time budget per solve, seconds (default 1)")
    run.add_argument("--seed", type=int, default=1, help="run i uses seed + i (default 1)")
    run.add_argument("--suite", default="default", help="suite name (the `suite` column)")
    run.add_argument("--out", default="results/default", help="output folder (default results/default)")
    run.add_argument("--resume", action="store_true",
                     help="complete the suite stored in --out (after a kill): only missing runs are run")
    run.add_argument("--force", action="store_true",
                     help="with --resume: mix results although inputs or settings changed; without: replace an "
                          "unfinished suite in --out, or a finished one with other settings (deleting its figures, "
                          "summaries and exports)")
    run.add_argument("--jobs", type=int, default=1, metavar="N",
                     help="runs at a time (default 1: sequential, honest timings); with --executor dask and "
                          "no --scheduler: the local cluster's worker processes")
    run.add_argument("--executor", choices=("process", "dask", "inline"), default="process",
                     help="process: runs in forked worker processes, after the preset's setup shared per problem "
                          "(default); dask: the same on a Dask cluster; inline: in this process, no isolation")
    run.add_argument("--process-per", choices=PROCESS_PER, default="preset",
                     help="process/dask: preset (default): each preset's runs run one after another in one forked "
                          "process per worker, OMPL re-seeded per run, a fresh process after a crash or kill; "
                          "run: a fresh forked process for every run (forked after the shared setup)")
    run.add_argument("--setup-per-run", action="store_true",
                     help="process/dask: set the planner up in every run's own process instead of once per "
                          "(problem, preset) (setup_s is then each run's own)")
    run.add_argument("--scheduler", metavar="ADDRESS",
                     help="Dask scheduler address, e.g. tcp://host:8786 (implies --executor dask; without it "
                          "--executor dask starts a local cluster)")
    run.add_argument("--grace", type=float, metavar="S",
                     help="a solve still running at budget + S seconds is killed: TIMEOUT (default max(2, budget))")
    run.set_defaults(func=cmd_run)


def add_plan(sub: argparse._SubParsersAction) -> None:
    """`fluidbench plan` and its flags."""
    plan = sub.add_parser("plan", help="plan one query with one preset")
    plan.add_argument("problem", help="problem file")
    plan.add_argument("--planner", "--planners", dest="planner", required=True, metavar="NAME",
                      help="one preset name or NAME@RES variant (docs/planners.md)")
    plan.add_argument("--query", help="query name (default: the first)")
    plan.add_argument("--budget", type=float, default=1.0, help="seconds (default 1)")
    plan.add_argument("--seed", type=int, default=1, help="seed (default 1)")
    plan.add_argument("--plot", metavar="FILE", help="write a PNG of arm frames along the path")
    plan.add_argument("--json", action="store_true", help="print the result row (and path) as JSON")
    plan.set_defaults(func=cmd_plan)


def add_check_planner(sub: argparse._SubParsersAction) -> None:
    """`fluidbench check-planner` and its flags."""
    check = sub.add_parser("check-planner", help="the conformance checks on one planner (docs/planners.md): one line "
                                                 "per failed check; exit 0 pass, 1 fail, 2 bad input")
    check.add_argument("preset_or_toml", metavar="PRESET_OR_TOML", help="a preset name, NAME@RES or a preset file")
    check.add_argument("--budget", type=float, default=0.3, help="seconds per solve (default 0.3)")
    check.add_argument("--links", type=int, choices=range(2, 8), metavar="N",
                       help="run the checks on the N-link scene (2-7: walls, a disk, a box, a polygon) instead of "
                            "the paper's 3-link one")
    check.set_defaults(func=cmd_check_planner)
