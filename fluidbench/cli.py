"""The `fluidbench` command: a thin argparse layer over the library (every subcommand and flag: docs/cli.md).

Exit status: 0 success, 2 bad input (one line on stderr naming file, field and reason), 1 anything else.
"""

from __future__ import annotations

import argparse
import errno
import json
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from fluidbench import __version__
from fluidbench.analysis.export import export_results
from fluidbench.analysis.report import GROUPINGS, METRICS, render_compact, report_table, write_report, write_summary
from fluidbench.bench.harness import evaluate, solve_timed
from fluidbench.bench.jobs import PROCESS_PER, Job, SuiteConfig
from fluidbench.bench.progress import progress_bar
from fluidbench.bench.results import to_frame
from fluidbench.planning.registry import PROJECT_ROOT, available_presets, load_preset, resolve_presets
from fluidbench.studies.families import FAMILIES
from fluidbench.studies.labels import Reference, label_file, needs_labels
from fluidbench.studies.speed import DEFAULT_PRESETS as DEFAULT_BENCH_PRESETS
from fluidbench.studies.speed import SPEED_PROBLEM
from fluidbench.world.difficulty import TIERS
from fluidbench.world.errors import InputError
from fluidbench.world.problem import Problem, load_problems

DEFAULT_PROBLEMS = ("problems/paper_walls.toml", "problems/free_space.toml")
BAD_PATH_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOENT, errno.ENOTDIR, errno.EISDIR})
"""OSError numbers that mean a bad path given on the command line (exit 2); other OSErrors exit 1."""


def _names(text: str, flag: str) -> list[str]:
    """A comma-separated list of names; an empty list or an empty name is bad input naming the flag."""
    names = [n.strip() for n in str(text).split(",")]
    if not any(names) or not all(names):
        raise InputError("command line", flag, f"expected comma-separated names, got {text!r}")
    return names


def _default_problem_paths() -> list[Path]:
    """The default suite's problems, from the current directory if it has them, else from the project."""
    local = [Path(p) for p in DEFAULT_PROBLEMS]
    return local if all(p.is_file() for p in local) else [PROJECT_ROOT / p for p in DEFAULT_PROBLEMS]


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

    result = check_planner(args.preset_or_toml, budget_s=args.budget)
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
    planner = preset.build()
    began = time.perf_counter()
    planner.setup(problem)
    setup_s = time.perf_counter() - began
    job = Job(problem, query, preset, 0, args.seed)
    result, timing = solve_timed(planner, job, config.budget_s)
    row = evaluate(job, result, {**timing, "setup_s": setup_s}, config)
    if args.plot and result.path is not None:
        from fluidbench.analysis.plots import plot_arm_frames

        plot_arm_frames(problem, result.path, Path(args.plot), title=f"{problem.name} / {query.name} / {preset.name}")
    if args.json:
        print(json.dumps(row, default=lambda v: None if v is None else str(v)))
    else:
        frame = to_frame([row])
        shown = ["status", "message", "valid", "time_s", "setup_s", "path_length", "path_length_simplified",
                 "ee_path_length", "smoothness", "clearance_min", "checks", "waypoints"]
        print(f"{problem.name} / {query.name} / {preset.name} ({preset.algorithm})")
        for col in shown:
            print(f"  {col:24s} {frame.at[0, col]}")
        if args.plot and result.path is not None:
            print(f"  plot written to {args.plot}")
    return 0 if result.solved else 1


def cmd_list(args: argparse.Namespace) -> int:
    """fluidbench list: presets, and problems grouped by family (--problems: one line per problem)."""
    print("presets (planners/*.toml):")
    for name, path in available_presets().items():
        preset = load_preset(path)
        kind = "anytime" if preset.anytime else "first solution"
        print(f"  {name:16s} {preset.algorithm:32s} {kind:15s} checker={preset.checker:6s} role={preset.role}")
    root = Path("problems") if Path("problems").is_dir() else PROJECT_ROOT / "problems"
    problems = load_problems([root])
    if args.problems:
        print("problems:")
        for problem in problems:
            print(f"  {problem.name:20s} family={problem.family:10s} queries={len(problem.queries):<4d} "
                  f"obstacles={len(problem.obstacles)}  {problem.source}")
        return 0
    print(f"problems ({root}/, by family; `fluidbench list --problems` lists each):")
    for family, members in group_by_family(problems).items():
        queries = sum(len(p.queries) for p in members)
        folders = sorted({str(Path(p.source).parent) for p in members if p.source})
        shown = ", ".join(p.name for p in members[:3]) + (", ..." if len(members) > 3 else "")
        print(f"  {family or '(none)':10s} {len(members):4d} problems {queries:5d} queries  {', '.join(folders)}  "
              f"({shown})")
    return 0


def group_by_family(problems: Sequence[Problem]) -> dict[str, list[Problem]]:
    """Problems by family, families in order of first appearance."""
    groups: dict[str, list[Problem]] = {}
    for problem in problems:
        groups.setdefault(problem.family, []).append(problem)
    return groups


def cmd_report(args: argparse.Namespace) -> int:
    """fluidbench report DIR: result tables with intervals (md also into DIR/summary*.md); on a folder written by
    `fluidbench dynamic`, the episode summary (fluidbench.analysis.episode_report)."""
    from fluidbench.analysis.episode_report import GROUPINGS as EPISODE_GROUPINGS
    from fluidbench.analysis.episode_report import result_kind, write_episode_report

    if result_kind(args.dir) == "episodes":
        if args.metrics is not None:
            raise InputError("command line", "--metrics", "applies to a folder written by `fluidbench run`; "
                                                          f"{args.dir} holds episodes")
        if (args.by or "all") not in EPISODE_GROUPINGS:
            raise InputError("command line", "--by", f"a folder of episodes is grouped by one of "
                                                     f"{', '.join(EPISODE_GROUPINGS)}, not {args.by!r}")
        print(write_episode_report(Path(args.dir), args.format, by=args.by or "all"))
        return 0
    if args.format in ("tiers", "links"):
        return _print_level_table(args)
    metrics = None
    if args.metrics is not None:
        metrics = tuple(_names(args.metrics, "--metrics"))
        unknown = [m for m in metrics if m not in METRICS]
        if unknown:
            raise InputError("command line", "--metrics", f"unknown metric {unknown[0]!r} (known: {', '.join(METRICS)})")
    print(write_report(_result_dir(args.dir), args.format, by=args.by or "problem", metrics=metrics))
    return 0


def _print_level_table(args: argparse.Namespace) -> int:
    """report --format tiers|links: valid share and median time per preset and difficulty tier (--by family: per
    family) or number of links (a `fluidbench dof` folder)."""
    import pandas as pd

    from fluidbench.analysis import tier_table as T

    grouping = "--by family" if args.format == "tiers" else "no --by"
    if args.by not in ((None, "family", "tier") if args.format == "tiers" else (None,)):
        raise InputError("command line", "--by", f"--format {args.format} takes {grouping}, not --by {args.by}")
    if args.metrics is not None:
        raise InputError("command line", "--metrics", f"--format {args.format} shows valid share and median time only")
    path = _result_dir(args.dir) / "runs.parquet"
    runs = pd.read_parquet(path)
    if args.format == "links":
        from fluidbench.analysis.dof_fit import dof_runs

        runs = dof_runs(runs)
        if runs.empty:
            raise InputError(str(path), "family", "no run of a generated family (FAMILY or FAMILY-dofN): a folder "
                                                  "written by `fluidbench dof`")
        print(T.render_level_table(T.links_table(runs), label=lambda n: f"{n} links"))
        return 0
    if "tier" not in runs.columns or not runs["tier"].notna().any():
        raise InputError(str(path), "tier", "no run has a difficulty tier (label the problems: fluidbench problems "
                                            "label)")
    print(T.render_tier_table(T.tier_table(runs, by_family=args.by == "family")))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """fluidbench export DIR: OMPL benchmark .log and/or Planner Arena database."""
    if not (args.ompl_log or args.arena_db):
        raise InputError(args.dir, "export", "give --ompl-log FILE and/or --arena-db FILE")
    for path in export_results(_result_dir(args.dir), args.ompl_log, args.arena_db):
        print(path)
    return 0


def cmd_arena(args: argparse.Namespace) -> int:
    """fluidbench arena DIR: Planner Arena on DIR's database (DIR/arena.db), served until Ctrl-C."""
    from fluidbench.analysis.arena import start_arena

    if args.port is not None and not 0 < args.port < 65536:
        raise InputError("command line", "--port", f"must be a TCP port 1..65535, got {args.port}")
    try:
        server = start_arena(_result_dir(args.dir), host=args.host, port=args.port)
    except RuntimeError as error:  # the app did not come up (port taken, shiny failed): not bad input
        print(f"fluidbench: {error}", file=sys.stderr)
        return 1
    try:  # Ctrl-C may come as soon as the URL is out, before print() returns
        print(f"Planner Arena on {server.database}: {server.url} (Ctrl-C stops it)", flush=True)
        return server.process.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        server.stop()


def cmd_bench(args: argparse.Namespace) -> int:
    """fluidbench bench: fluid vs the strongest OMPL configurations, ratios measured interleaved in one process."""
    from fluidbench.studies.speed import render, speed_bench, write_bench

    presets = _names(args.planners, "--planners") if args.planners is not None else DEFAULT_BENCH_PRESETS
    result = speed_bench(args.problem, query=args.query, presets=presets, fluid=args.fluid, runs=args.runs,
                         seed=args.seed, budget_s=args.budget)
    write_bench(Path(args.out) if args.out else None, result)
    print(render(result))
    return 0


def cmd_resolution(args: argparse.Namespace) -> int:
    """fluidbench resolution: OMPL presets at several motion resolutions, strict-re-check valid rates and times."""
    import shlex

    from fluidbench.studies.resolution import DEFAULT_PRESETS, render_resolution, run_resolution

    config = SuiteConfig(runs=args.runs, budget_s=args.budget, seed=args.seed, suite="resolution")
    problems = load_problems(args.problems or _default_problem_paths())
    presets = resolve_presets(_names(args.planners, "--planners") if args.planners is not None
                              else list(DEFAULT_PRESETS))
    resolutions = [r if r == "ompl" else float(r) for r in _names(args.resolutions, "--resolutions")]
    command = shlex.join(["fluidbench", "resolution", "--problems", *[str(p.source) for p in problems],
                          "--planners", ",".join(p.name for p in presets), "--resolutions", args.resolutions,
                          "--runs", str(args.runs), "--budget", repr(args.budget), "--seed", str(args.seed),
                          "--out", args.out])
    table = run_resolution(Path(args.out), problems, presets, resolutions, config, resume=args.resume,
                           force=args.force, command=command)
    print(render_resolution(table))
    print(f"written to {args.out}/ (resolution.md, resolution.csv, runs.parquet)")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    """fluidbench paper: the paper's cases (figures + one table) into --out (default results/paper)."""
    from fluidbench.studies.paper import reproduce_paper

    out = reproduce_paper(Path(args.out), runs=args.runs, budget_s=args.budget, seed=args.seed,
                          resume=args.resume, force=args.force)
    print((out / "table.md").read_text(encoding="utf-8"))
    print(f"written to {out}/")
    return 0


def cmd_claims(args: argparse.Namespace) -> int:
    """fluidbench claims DIR: the paper's claims with their measured evidence and verdicts; with --compare DIR2,
    the verdicts of two runs side by side (exit 1 if any differs)."""
    from fluidbench.analysis.claims import (
        claims_table,
        compare_verdicts,
        dynamic_claims_table,
        rules_markdown,
        write_claims,
    )
    from fluidbench.analysis.episode_report import finished_episodes_dir, result_kind

    if args.rules:
        print(rules_markdown())
        return 0
    if args.dir is None:
        raise InputError("command line", "DIR", "give a result folder (or --rules)")
    if result_kind(args.dir) == "episodes":  # a dynamic folder alone: the dynamic claim only
        for flag, value in (("--scaling", args.scaling), ("--dynamic", args.dynamic), ("--dof", args.dof)):
            if value:
                raise InputError("command line", flag, f"{args.dir} is a dynamic folder; give a folder written by "
                                                       f"`fluidbench run` as DIR and this one as --dynamic")
        result_dir = finished_episodes_dir(args.dir)
        if args.compare:
            both = compare_verdicts(dynamic_claims_table(result_dir),
                                    dynamic_claims_table(finished_episodes_dir(args.compare)))
            return _print_compared(both)
        print(write_claims(result_dir, fmt=args.format))
        return 0
    result_dir = _result_dir(args.dir)
    dynamic = None
    if args.dynamic:
        try:
            dynamic = finished_episodes_dir(args.dynamic)
        except InputError as error:
            raise InputError(error.file, "--dynamic", error.reason) from None
    scaling = None
    if args.scaling:
        from fluidbench.bench.store import finished_result_dir

        try:
            scaling = finished_result_dir(args.scaling)
        except InputError as error:
            raise InputError(error.file, "--scaling", f"{error.reason.replace('fluidbench run', 'fluidbench scaling')}") \
                from None
    dof = None
    if args.dof:
        from fluidbench.bench.store import finished_result_dir

        try:
            dof = finished_result_dir(args.dof)
        except InputError as error:
            raise InputError(error.file, "--dof", error.reason.replace("fluidbench run", "fluidbench dof")) from None
    if args.compare:
        both = compare_verdicts(claims_table(result_dir, scaling, dynamic=dynamic, dof=dof),
                                claims_table(_result_dir(args.compare), scaling, dynamic=dynamic, dof=dof))
        return _print_compared(both)
    print(write_claims(result_dir, scaling=scaling, fmt=args.format, dynamic=dynamic, dof=dof))
    return 0


def _claims_rules_help() -> str:
    """The verdict rules for `claims --help`: the text of `claims --rules`, wrapped."""
    import textwrap

    from fluidbench.analysis.claims import rules_markdown

    items = [textwrap.fill(line.replace("**", ""), 100, subsequent_indent="  ") for line in rules_markdown().splitlines()]
    return "verdict rules:\n" + "\n".join(items)


def _print_compared(both) -> int:
    """Print two claims tables' verdicts side by side; 1 if any differs."""
    print(both.to_markdown(index=False))
    differ = int((~both["same"]).sum())
    print(f"\n{len(both) - differ} of {len(both)} verdicts identical" + (f"; {differ} differ" if differ else ""))
    return 1 if differ else 0


def cmd_dof(args: argparse.Namespace) -> int:
    """fluidbench dof: valid share and median time of every planner against the number of links (2-7)."""
    from fluidbench.studies.dof import run_dof
    from fluidbench.studies.families import DOFS

    try:
        dofs = [int(n) for n in _names(args.dofs, "--dofs")]
    except ValueError:
        raise InputError("command line", "--dofs", f"expected comma-separated integers, got {args.dofs!r}") from None
    if any(n not in DOFS for n in dofs):
        raise InputError("command line", "--dofs", f"links must be in {DOFS.start}..{DOFS.stop - 1}, got {args.dofs}")
    for flag, value in (("--queries", args.queries), ("--runs", args.runs)):
        if value < 1:
            raise InputError("command line", flag, f"must be >= 1, got {value}")
    table = run_dof(Path(args.out), dofs=dofs, queries=args.queries, runs=args.runs,
                    presets=_names(args.planners, "--planners"), budget_s=args.budget, seed=args.seed,
                    scene_seed=args.scene_seed, resume=args.resume, force=args.force)
    from fluidbench.analysis.dof_fit import render_dof

    print(render_dof(table))
    print(f"written to {args.out}/")
    return 0


def cmd_scaling(args: argparse.Namespace) -> int:
    """fluidbench scaling: fluid and RRTConnect time against the number of obstacles (1..64), with log-log slopes."""
    from fluidbench.studies.scaling import run_scaling

    counts = tuple(int(c) for c in args.counts.split(","))
    table = run_scaling(Path(args.out), counts=counts, runs=args.runs, seed=args.seed, resume=args.resume,
                        force=args.force)
    print(table.to_markdown(index=False, floatfmt=".4g"))
    print(f"written to {args.out}/")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    """fluidbench animate DIR: a GIF of one episode of `fluidbench dynamic` (arm, moving obstacles and their traces,
    goal, clock)."""
    from fluidbench.analysis.animate import animate_episode

    print(animate_episode(Path(args.dir), args.episode, args.out, args.every, fps=args.fps, dpi=args.dpi))
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    """fluidbench plot DIR: figures into DIR/figures, chosen by --kinds, --by, --queries, --formats (a dynamic
    folder: the episode figures, --formats only)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from fluidbench.analysis.episode_report import result_kind
    from fluidbench.analysis.plots import GROUPINGS, KINDS

    formats = _names(args.formats, "--formats")
    supported = FigureCanvasAgg.get_supported_filetypes()
    for fmt in formats:
        if fmt not in supported:
            raise InputError("command line", "--formats", f"unknown format {fmt!r} (known: {', '.join(supported)})")
    if result_kind(args.dir) == "episodes":
        for flag, value in (("--kinds", args.kinds), ("--by", args.by), ("--queries", args.queries)):
            if value is not None:
                raise InputError("command line", flag, f"applies to a folder written by `fluidbench run`; {args.dir} "
                                                       "holds episodes")
        from fluidbench.analysis.episode_plots import plot_episodes

        written = plot_episodes(Path(args.dir), formats)
    else:
        from fluidbench.analysis.plots import plot_all

        by = args.by or "family"
        if by not in GROUPINGS:
            raise InputError("command line", "--by", f"expected one of {', '.join(GROUPINGS)}, got {by!r}")
        kinds = _names(args.kinds, "--kinds") if args.kinds is not None else ["all"]
        unknown = [k for k in kinds if k not in (*KINDS, "all")]
        if unknown:
            raise InputError("command line", "--kinds", f"unknown kind {unknown[0]!r} (known: {', '.join(KINDS)}, all)")
        queries = _names(args.queries, "--queries") if args.queries is not None else None
        try:
            written = plot_all(_result_dir(args.dir), formats, by=by, kinds=None if "all" in kinds else kinds,
                               queries=queries)
        except KeyError as error:  # plots.select_queries: a --queries name no run has
            if not str(error.args[0]).startswith("--queries: "):
                raise
            raise InputError("command line", "--queries", error.args[0].removeprefix("--queries: ")) from None
    for path in written:
        print(path)
    return 0


def _scales(text: str) -> tuple[float, ...]:
    """--speed-scale: comma-separated numbers > 0."""
    try:
        scales = tuple(float(x) for x in _names(text, "--speed-scale"))
    except ValueError:
        raise InputError("command line", "--speed-scale", f"expected comma-separated numbers, got {text!r}") from None
    if not all(0 < s < float("inf") for s in scales):
        raise InputError("command line", "--speed-scale", f"every scale must be a finite number > 0, got {text!r}")
    return scales


def cmd_dynamic(args: argparse.Namespace) -> int:
    """fluidbench dynamic: closed-loop episodes in moving scenes into --out (docs/dynamic.md)."""
    import shlex

    from fluidbench.bench.dynamic import OMPL_POLICIES
    from fluidbench.bench.episodes import DynamicConfig, DynamicRun

    where = "command line"
    for flag, value, ok, need in (("--runs", args.runs, args.runs >= 1, "an integer >= 1"),
                                  ("--seed", args.seed, args.seed >= 1, "an integer >= 1"),
                                  ("--jobs", args.jobs, args.jobs >= 1, "an integer >= 1")):
        if not ok:
            raise InputError(where, flag, f"must be {need}, got {value!r}")
    if args.executor == "inline" and args.jobs != 1:
        raise InputError(where, "--jobs", "the inline executor runs one episode at a time (no --jobs)")
    policies = _names(args.policies, "--policies")
    for policy in policies:
        if policy not in OMPL_POLICIES:
            raise InputError(where, "--policies", f"unknown policy {policy!r} (known: {', '.join(OMPL_POLICIES)})")
    config = DynamicConfig(runs=args.runs, seed=args.seed, latency=args.latency, speed_scales=_scales(args.speed_scale),
                           policies=tuple(policies), suite=args.suite)
    problems = load_problems(args.problems or [PROJECT_ROOT / "problems" / "dynamic"])
    presets = resolve_presets(_names(args.planners, "--planners"))
    command = ["fluidbench", "dynamic", "--problems", *[str(p.source) for p in problems], "--planners", args.planners,
               "--policies", ",".join(policies), "--runs", str(args.runs), "--seed", str(args.seed),
               "--latency", args.latency, "--speed-scale", args.speed_scale, "--suite", args.suite,
               "--out", args.out, "--jobs", str(args.jobs), "--executor", args.executor]
    suite = DynamicRun.prepare(Path(args.out), problems, presets, config, resume=args.resume, force=args.force,
                               command=shlex.join(command))
    total, todo = len(suite.jobs), len(suite.todo)
    if total > todo:
        print(f"fluidbench: resuming {args.out}: {total - todo} of {total} episodes stored, {todo} to run",
              file=sys.stderr)
    bar = progress_bar(total, initial=total - todo, unit="episode")
    try:
        episodes = suite.execute(args.jobs, on_row=lambda row: bar.update(), executor=args.executor)
    except KeyboardInterrupt:
        print(f"\nfluidbench: interrupted; {len(suite.store)} episodes are stored in {args.out}/episodes.jsonl: "
              "the same command with --resume completes the suite", file=sys.stderr)
        return 130
    finally:
        bar.close()
    summary = (episodes.groupby(["preset", "policy", "speed_scale"], dropna=False)
               .agg(episodes=("outcome", "size"), success=("success", "mean"),
                    compute_p99_ms=("compute_p99_s", lambda x: 1e3 * x.median()))
               .reset_index())
    print(summary.to_markdown(index=False, floatfmt=".3g"))
    print(f"\n{len(episodes)} episodes in {args.out}/ (episodes.parquet, episodes.csv, trajectories.parquet, "
          "episodes.jsonl, meta.json)")
    return 0


def _reference(args: argparse.Namespace) -> Reference:
    """The reference planner of --label-iterations, --label-seeds (and --seed for `problems label`)."""
    return Reference(iterations=args.label_iterations, seeds=args.label_seeds, seed=getattr(args, "reference_seed", 1))


def cmd_problems_generate(args: argparse.Namespace) -> int:
    """fluidbench problems generate FAMILY: seeded scene files with non-trivial, labelled queries."""
    from fluidbench.studies.families import generate_family

    if args.queries < 1:
        raise InputError("command line", "--queries", f"must be an integer >= 1, got {args.queries!r}")
    from fluidbench.studies.families import check_shapes

    try:
        shapes = check_shapes(args.family, tuple(args.shapes.split(",")))
    except ValueError as error:
        raise InputError("command line", "--shapes", str(error)) from None
    tag = (f"-dof{args.dof}" if args.dof != 3 else "") + ("-" + "-".join(shapes[1:]) if shapes != ("wall", "box") else "")
    out = Path(args.out) if args.out else Path("problems") / f"{args.family}{tag}"
    bar = progress_bar(args.count, unit="scene")
    paths = generate_family(args.family, args.count, args.seed, out, queries=args.queries, reference=_reference(args),
                            dof=args.dof, shapes=shapes,
                            keep_trivial=args.keep_trivial, progress=lambda _: bar.update())
    bar.close()
    problems = load_problems(paths)
    tiers = Counter(str(q.tier) for p in problems for q in p.queries if q.tier is not None)
    total = sum(len(p.queries) for p in problems)
    unsolvable = sum(q.solvable is False for p in problems for q in p.queries)
    counts = ", ".join([f"{tiers[t]} {t}" for t in TIERS if tiers[t]] + [f"{unsolvable} unsolvable"])
    labels = f"{total} queries: {counts}" if args.family != "dynamic" else f"{total} queries, unlabelled"
    print(f"{len(paths)} {args.family} scenes written to {out}/ ({labels})")
    return 0


def cmd_problems_label(args: argparse.Namespace) -> int:
    """fluidbench problems label FILE_OR_DIR...: add solvable, witness and tier where queries lack them."""
    problems = load_problems(args.file_or_dir)  # every file loads before any is written
    reference = _reference(args)
    bar = progress_bar(sum(needs_labels(q) for p in problems for q in p.queries), unit="query label")
    for problem in problems:
        done = label_file(problem, reference, progress=bar.update)
        count = f"{done.labelled} quer{'y' if done.labelled == 1 else 'ies'} labelled"
        line = f"{done.path}: {count}" if done.labelled else f"{done.path}: nothing to label"
        if done.no_witness:
            line += f"; no witness found for {', '.join(done.no_witness)} (labelled solvable by the file)"
        print(line)
    bar.close()
    return 0


def _result_dir(text: str) -> Path:
    """A finished result folder written by `fluidbench run` (bad input otherwise; an interrupted one says so)."""
    from fluidbench.bench.store import finished_result_dir

    return finished_result_dir(text)


def _add_study_flags(parser: argparse.ArgumentParser, unit: str) -> None:
    """--runs, --seed, --resume, --force of the studies that run suites of their own (paper, scaling)."""
    parser.add_argument("--runs", type=int, default=10, help=f"runs per {unit} and planner (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="run i uses seed + i (default 1)")
    parser.add_argument("--resume", action="store_true", help="complete an interrupted study in --out")
    parser.add_argument("--force", action="store_true", help="replace a study in --out (unfinished, or finished "
                                                              "with other settings)")


def _add_reference_flags(parser: argparse.ArgumentParser) -> None:
    """--label-iterations and --label-seeds: the reference planner that labels queries (docs/problems.md)."""
    parser.add_argument("--label-iterations", type=int, default=100_000, metavar="N",
                        help="reference planner (RRTConnect) iterations per solve, ~10 s (default 100000)")
    parser.add_argument("--label-seeds", type=int, default=10, metavar="K",
                        help="reference solves per solvable query; the shortest simplified path is the witness "
                             "(default 10)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (every subcommand has --help)."""
    parser = argparse.ArgumentParser(prog="fluidbench", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"fluidbench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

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

    dyn = sub.add_parser("dynamic", help="closed-loop episodes in moving scenes: fluid vs OMPL replanning")
    dyn.add_argument("--problems", nargs="+", metavar="FILE_OR_DIR",
                     help="problem files or folders (default: the project's problems/dynamic)")
    dyn.add_argument("--planners", default="fluid,rrtconnect_exact", metavar="a,b,...",
                     help="comma-separated preset names (default fluid,rrtconnect_exact)")
    dyn.add_argument("--policies", default="every-tick,on-invalid", metavar="a,b",
                     help="replanning policies of OMPL presets (default every-tick,on-invalid); fluid presets "
                          "always run reactively")
    dyn.add_argument("--runs", type=int, default=1, help="runs per episode cell (default 1)")
    dyn.add_argument("--seed", type=int, default=1, help="run i uses seed + i (default 1)")
    dyn.add_argument("--latency", choices=("measured", "none"), default="measured",
                     help="measured: a call taking c s acts ceil(c/dt) ticks late (default); none: at once")
    dyn.add_argument("--speed-scale", default="1", metavar="0.5,1,2,4",
                     help="comma-separated multipliers of every obstacle's speed (default 1)")
    dyn.add_argument("--suite", default="dynamic", help="suite name (the `suite` column)")
    dyn.add_argument("--out", default="results/dynamic", help="output folder (default results/dynamic)")
    dyn.add_argument("--resume", action="store_true", help="complete the episodes stored in --out")
    dyn.add_argument("--force", action="store_true",
                     help="with --resume: mix results although inputs changed; without: discard unfinished work")
    dyn.add_argument("--jobs", type=int, default=1, metavar="N",
                     help="episodes at a time (worker servers; default 1: sequential, honest timings)")
    dyn.add_argument("--executor", choices=("process", "inline"), default="process",
                     help="process: each episode in a forked process of a worker server, a crash is an error row "
                          "(default); inline: in this process, no isolation (debugging)")
    dyn.set_defaults(func=cmd_dynamic)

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

    check = sub.add_parser("check-planner", help="the conformance checks on one planner (docs/planners.md): one line "
                                                 "per failed check; exit 0 pass, 1 fail, 2 bad input")
    check.add_argument("preset_or_toml", metavar="PRESET_OR_TOML", help="a preset name, NAME@RES or a preset file")
    check.add_argument("--budget", type=float, default=0.3, help="seconds per solve (default 0.3)")
    check.set_defaults(func=cmd_check_planner)

    problems = sub.add_parser("problems", help="problem families")
    problems_sub = problems.add_subparsers(dest="problems_command", required=True)
    generate = problems_sub.add_parser("generate", help="write N seeded scenes of a family with non-trivial labelled "
                                                        "queries")
    generate.add_argument("family", choices=FAMILIES, help="problem family")
    generate.add_argument("--count", type=int, default=50, help="number of scenes (default 50)")
    generate.add_argument("--seed", type=int, default=1, help="scene i uses seed + i (default 1)")
    generate.add_argument("--dof", type=int, default=3, choices=range(2, 8), metavar="N",
                          help="links of the arm, 2-7, total reach as the 3-link arms' (default 3; docs/problems.md)")
    generate.add_argument("--shapes", default="wall,box",
                          help="obstacle kinds of the mixed family: wall and any of box, disk, polygon, comma-separated "
                               "(default wall,box)")
    generate.add_argument("--out", help="output folder (default problems/FAMILY)")
    generate.add_argument("--queries", type=int, default=10,
                          help="non-trivial solvable random queries per scene (default 10)")
    generate.add_argument("--keep-trivial", action="store_true",
                          help="also write the trivial queries drawn (tier trivial; not counted in --queries)")
    _add_reference_flags(generate)
    generate.set_defaults(func=cmd_problems_generate)
    label = problems_sub.add_parser("label", help="add solvable, witness and tier to queries that lack them "
                                                  "(files rewritten in place)")
    label.add_argument("file_or_dir", nargs="+", metavar="FILE_OR_DIR", help="problem files or folders")
    label.add_argument("--seed", dest="reference_seed", metavar="N", type=int, default=1,
                       help="the reference planner's first seed (default 1)")
    _add_reference_flags(label)
    label.set_defaults(func=cmd_problems_label)

    lst = sub.add_parser("list", help="list planner presets and problems (grouped by family)")
    lst.add_argument("--problems", action="store_true", help="one line per problem instead of one per family")
    lst.set_defaults(func=cmd_list)

    report = sub.add_parser("report", help="result tables: rates with Wilson intervals, medians with bootstrap CIs")
    report.add_argument("dir", help="a folder written by `fluidbench run` or `fluidbench dynamic`")
    report.add_argument("--format", choices=("md", "latex", "csv", "tiers", "links"), default="md",
                        help="output format (default md); tiers: valid share and median time per preset and "
                             "difficulty tier, pooled over families (per family with --by family); links: the same "
                             "per number of links (a `fluidbench dof` folder)")
    report.add_argument("--by", choices=tuple(GROUPINGS), default=None,
                        help="one row per family, problem (default for runs), query or (family, difficulty tier), and "
                             "preset; a dynamic folder pools its problems by default")
    report.add_argument("--metrics", metavar="a,b,...",
                        help=f"metric columns to show, comma-separated, of {','.join(METRICS)} (default: all for md; "
                             "time_s,time_censored_s,path_length,smoothness for latex)")
    report.set_defaults(func=cmd_report)

    bench = sub.add_parser("bench", help="speed ratios: fluid vs the strongest OMPL configurations, interleaved")
    bench.add_argument("--problem", type=Path, default=SPEED_PROBLEM, help="problem file (default the paper's walls)")
    bench.add_argument("--query", default="paper", help="query name (default paper)")
    bench.add_argument("--fluid", default="fluid", help="the preset whose ratios are reported (default fluid)")
    bench.add_argument("--planners", help="baselines, comma-separated; NAME@RES for a resolution variant "
                                          f"(default {','.join(DEFAULT_BENCH_PRESETS[1:])})")
    bench.add_argument("--runs", type=int, default=30, help="interleaved rounds (default 30)")
    bench.add_argument("--seed", type=int, default=1, help="run i uses seed + i (default 1)")
    bench.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    bench.add_argument("--out", help="also write runs.csv, speed.csv, ratios.csv and meta.json into this folder")
    bench.set_defaults(func=cmd_bench)

    resolution = sub.add_parser("resolution", help="OMPL presets at several motion resolutions: valid rates, times")
    resolution.add_argument("--problems", nargs="+", metavar="FILE_OR_DIR", help="problem files or folders "
                                                                              "(default: the default suite's)")
    resolution.add_argument("--planners", metavar="a,b,...", help="OMPL presets (default rrtconnect,rrtconnect_exact,"
                                                                  "prm,prm_exact)")
    resolution.add_argument("--resolutions", default="0.01,0.03,ompl",
                            help="rad, comma-separated; ompl = OMPL's default, 1%% of the space's extent "
                                 "(default 0.01,0.03,ompl)")
    resolution.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    resolution.add_argument("--out", default="results/resolution", help="output folder (default results/resolution)")
    _add_study_flags(resolution, "query, configuration")
    resolution.set_defaults(func=cmd_resolution)

    paper = sub.add_parser("paper", help="reproduce the paper's cases (figures + table) into results/paper")
    paper.add_argument("--out", default="results/paper",
                       help="output folder (default results/paper; the committed reference: --out results/reference)")
    _add_study_flags(paper, "case")
    paper.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    paper.set_defaults(func=cmd_paper)

    claims = sub.add_parser("claims", help="the paper's claims: evidence and verdicts from a result folder",
                            formatter_class=argparse.RawDescriptionHelpFormatter, epilog=_claims_rules_help())
    claims.add_argument("dir", nargs="?", help="a folder written by `fluidbench run` (or by `fluidbench dynamic`: the "
                                               "dynamic claim alone)")
    claims.add_argument("--rules", action="store_true", help="print the verdict rules (markdown) and exit")
    claims.add_argument("--scaling", metavar="DIR", help="a folder written by `fluidbench scaling`")
    claims.add_argument("--dof", metavar="DOFDIR", help="a folder written by `fluidbench dof` (for the "
                                                        "extends-to-higher-DoF claim)")
    claims.add_argument("--dynamic", metavar="DYNDIR", help="a folder written by `fluidbench dynamic` (for the "
                                                            "dynamic-environments claim)")
    claims.add_argument("--format", choices=("md", "summary", "latex", "csv"), default="md",
                        help="output format (default md; summary: one row per claim, the README's table)")
    claims.add_argument("--compare", metavar="DIR2", help="print the verdicts of DIR and DIR2 side by side (a second "
                                                         "run of the same command); exit 1 if any differs")
    claims.set_defaults(func=cmd_claims)

    scaling = sub.add_parser("scaling", help="time against the number of obstacles (1..64), log-log slopes")
    scaling.add_argument("--out", default="results/scaling", help="output folder (default results/scaling)")
    scaling.add_argument("--counts", default="1,2,4,8,16,32,64", help="obstacle counts (default 1,2,4,...,64)")
    _add_study_flags(scaling, "obstacle count")
    scaling.set_defaults(func=cmd_scaling)

    dof = sub.add_parser("dof", help="valid share and time of every planner against the number of links (2-7)")
    dof.add_argument("--out", default="results/dof", help="output folder (default results/dof)")
    dof.add_argument("--dofs", default="2,3,4,5,6,7", help="numbers of links, 2-7 (default 2,3,4,5,6,7)")
    dof.add_argument("--queries", type=int, default=5, help="labelled queries per scene (default 5)")
    dof.add_argument("--planners", "--planner", default="fluid,rrtconnect_exact,rrtconnect_exact@ompl,prm_exact",
                     metavar="a,b,...", help="presets (default fluid,rrtconnect_exact,rrtconnect_exact@ompl,prm_exact)")
    dof.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    dof.add_argument("--scene-seed", type=int, default=1, help="seed of the walls scenes and queries (default 1)")
    _add_study_flags(dof, "query")
    dof.set_defaults(func=cmd_dof)

    animate = sub.add_parser("animate", help="a GIF of one episode of `fluidbench dynamic`")
    animate.add_argument("dir", help="a folder written by `fluidbench dynamic`")
    animate.add_argument("--episode", metavar="problem/query/preset/policy/run",
                         help="which episode (default: the first; the lowest speed scale if several)")
    animate.add_argument("--out", metavar="FILE.gif", help="output file (default DIR/figures/<episode>.gif)")
    animate.add_argument("--every", type=int, metavar="K",
                         help="a frame every K ticks (default 1, thinned to at most 300 frames)")
    animate.add_argument("--fps", type=float, metavar="F",
                         help="frames per second (default: real time, at most 50)")
    animate.add_argument("--dpi", type=float, default=100.0, metavar="N",
                         help="dots per inch of the 5.6 x 4.2 inch frames (default 100: 560 x 420 pixels)")
    animate.set_defaults(func=cmd_animate)

    plot = sub.add_parser("plot", help="figures (PNG + PDF) into DIR/figures: per-family summaries by default")
    plot.add_argument("dir", help="a folder written by `fluidbench run` or `fluidbench dynamic`")
    plot.add_argument("--kinds", metavar="a,b,...",
                      help="figure kinds, comma-separated: rates, metrics, cost-vs-time, arm-frames, cspace, or all "
                           "(default all; arm-frames, cspace and a query's own cost-vs-time are drawn only for the "
                           "queries of --by query or --queries)")
    plot.add_argument("--by", metavar="family|problem|query",
                      help="summary figures per family (default) or per problem; query: per problem, plus every "
                           "query's own figures (what `plot` wrote before it had options)")
    plot.add_argument("--queries", metavar="NAME,...",
                      help="also the per-query figures of these queries: QUERY (in every problem that has it) or "
                           "PROBLEM/QUERY")
    plot.add_argument("--formats", default="png,pdf", metavar="png,pdf",
                      help="file formats, comma-separated (default png,pdf; svg and others matplotlib writes)")
    plot.set_defaults(func=cmd_plot)

    export = sub.add_parser("export", help="OMPL benchmark .log and Planner Arena database")
    export.add_argument("dir", help="a folder written by `fluidbench run`")
    export.add_argument("--ompl-log", type=Path, metavar="FILE", help="OMPL benchmark log (one per problem/query)")
    export.add_argument("--arena-db", type=Path, metavar="FILE", help="Planner Arena SQLite database")
    export.set_defaults(func=cmd_export)

    arena = sub.add_parser("arena", help="Planner Arena (plannerarena) on a result folder's database, until Ctrl-C")
    arena.add_argument("dir", help="a folder written by `fluidbench run` (DIR/arena.db is written if missing or old)")
    arena.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    arena.add_argument("--port", type=int, help="TCP port (default: a free one)")
    arena.set_defaults(func=cmd_arena)
    return parser


NUMBER_FLAGS: tuple[tuple[str, str, str], ...] = (
    # (argument, flag, what it must be): checked alike on every command that has the flag
    ("runs", "--runs", "an integer >= 1"),
    ("budget", "--budget", "a finite number of seconds > 0"),
    ("label_iterations", "--label-iterations", "an integer >= 1"),
    ("label_seeds", "--label-seeds", "an integer >= 1"),
    ("reference_seed", "--seed", "an integer >= 1 (OMPL replaces seed 0 by 1)"),
    ("seed", "--seed", "an integer >= 1 (OMPL replaces seed 0 by 1)"),
    ("jobs", "--jobs", "an integer >= 1"),
    ("count", "--count", "an integer >= 1"),
    ("grace", "--grace", "a finite number of seconds >= 0"),
)


def _check_numbers(args: argparse.Namespace) -> None:
    """The numeric flags of any command, one rule and one error format each (NUMBER_FLAGS): InputError
    "command line: FLAG: must be ..., got VALUE"."""
    for name, flag, need in NUMBER_FLAGS:
        value = getattr(args, name, None)
        if value is None:
            continue
        if name == "budget":
            ok = math.isfinite(value) and value > 0
        elif name == "grace":
            ok = math.isfinite(value) and value >= 0
        else:
            ok = value >= 1
        if not ok:
            raise InputError("command line", flag, f"must be {need}, got {value!r}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    args = build_parser().parse_args(argv)
    try:
        _check_numbers(args)
        return args.func(args)
    except InputError as error:  # the project's bad-input error only: any other exception is a bug and shows
        print(f"fluidbench: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as error:  # a path that cannot be read or written: one line, bad input for a bad path
        where = f"{error.filename}: " if error.filename else ""
        print(f"fluidbench: {where}{error.strerror or error}", file=sys.stderr)
        return 2 if error.errno in BAD_PATH_ERRNOS else 1


if __name__ == "__main__":
    sys.exit(main())
