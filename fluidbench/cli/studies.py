"""The studies that run suites of their own: `dynamic`, `bench`, `resolution`, `paper`, `scaling`, `dof`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fluidbench.bench.jobs import SuiteConfig
from fluidbench.bench.progress import progress_bar
from fluidbench.cli.common import _default_problem_paths, _names, _numbers
from fluidbench.planning.registry import PROJECT_ROOT, resolve_presets
from fluidbench.studies.speed import DEFAULT_PRESETS as DEFAULT_BENCH_PRESETS
from fluidbench.studies.speed import SPEED_PROBLEM
from fluidbench.world.errors import InputError
from fluidbench.world.problem import load_problems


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
    resolutions = _numbers(args.resolutions, "--resolutions", words=("ompl",))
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


def cmd_dof(args: argparse.Namespace) -> int:
    """fluidbench dof: valid share and median time of every planner against the number of links (2-7)."""
    from fluidbench.studies.dof import run_dof
    from fluidbench.studies.families import DOFS

    dofs = _numbers(args.dofs, "--dofs", int)
    if any(n not in DOFS for n in dofs):
        raise InputError("command line", "--dofs", f"links must be in {DOFS.start}..{DOFS.stop - 1}, got {args.dofs}")
    if args.queries < 1:  # --runs: main's numeric-flag checks
        raise InputError("command line", "--queries", f"must be >= 1, got {args.queries}")
    table = run_dof(Path(args.out), dofs=dofs, queries=args.queries, runs=args.runs,
                    presets=_names(args.planners, "--planners"), budget_s=args.budget, seed=args.seed,
                    scene_seed=args.scene_seed, resume=args.resume, force=args.force)
    from fluidbench.analysis.dof_fit import render_dof

    print(render_dof(table))
    print(f"written to {args.out}/")
    return 0


def cmd_scaling(args: argparse.Namespace) -> int:
    """fluidbench scaling: fluid and RRTConnect time against the number of obstacles (1..64), with log-log slopes."""
    from fluidbench.analysis.render import render_table
    from fluidbench.studies.scaling import run_scaling

    counts = tuple(_numbers(args.counts, "--counts", int))
    if any(c < 1 for c in counts):
        raise InputError("command line", "--counts", f"every count must be >= 1, got {args.counts!r}")
    table = run_scaling(Path(args.out), counts=counts, runs=args.runs, seed=args.seed, resume=args.resume,
                        force=args.force)
    print(render_table(table, "md", padded=True, floatfmt=".4g"))
    print(f"written to {args.out}/")
    return 0


def _scales(text: str) -> tuple[float, ...]:
    """--speed-scale: comma-separated numbers > 0."""
    scales = tuple(_numbers(text, "--speed-scale"))
    if not all(0 < s < float("inf") for s in scales):
        raise InputError("command line", "--speed-scale", f"every scale must be a finite number > 0, got {text!r}")
    return scales


def cmd_dynamic(args: argparse.Namespace) -> int:
    """fluidbench dynamic: closed-loop episodes in moving scenes into --out (docs/dynamic.md)."""
    import shlex

    from fluidbench.analysis.episode_report import console_summary
    from fluidbench.bench.dynamic import OMPL_POLICIES
    from fluidbench.bench.episodes import DynamicConfig, DynamicRun

    where = "command line"  # --runs, --seed, --jobs: main's numeric-flag checks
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
    print(console_summary(episodes))
    print(f"\n{len(episodes)} episodes in {args.out}/ (episodes.parquet, episodes.csv, trajectories.parquet, "
          "episodes.jsonl, meta.json)")
    return 0


def _add_study_flags(parser: argparse.ArgumentParser, unit: str) -> None:
    """--runs, --seed, --resume, --force of the studies that run suites of their own (paper, scaling)."""
    parser.add_argument("--runs", type=int, default=10, help=f"runs per {unit} and planner (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="run i uses seed + i (default 1)")
    parser.add_argument("--resume", action="store_true", help="complete an interrupted study in --out")
    parser.add_argument("--force", action="store_true", help="replace a study in --out (unfinished, or finished "
                                                              "with other settings)")


def add_dynamic(sub: argparse._SubParsersAction) -> None:
    """`fluidbench dynamic` and its flags."""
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


def add_bench(sub: argparse._SubParsersAction) -> None:
    """`fluidbench bench` and its flags."""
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


def add_resolution(sub: argparse._SubParsersAction) -> None:
    """`fluidbench resolution` and its flags."""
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


def add_paper(sub: argparse._SubParsersAction) -> None:
    """`fluidbench paper` and its flags."""
    paper = sub.add_parser("paper", help="reproduce the paper's cases (figures + table) into results/paper")
    paper.add_argument("--out", default="results/paper",
                       help="output folder (default results/paper; the committed reference: --out results/reference)")
    _add_study_flags(paper, "case")
    paper.add_argument("--budget", type=float, default=1.0, help="seconds per solve (default 1)")
    paper.set_defaults(func=cmd_paper)


def add_scaling(sub: argparse._SubParsersAction) -> None:
    """`fluidbench scaling` and its flags."""
    scaling = sub.add_parser("scaling", help="time against the number of obstacles (1..64), log-log slopes")
    scaling.add_argument("--out", default="results/scaling", help="output folder (default results/scaling)")
    scaling.add_argument("--counts", default="1,2,4,8,16,32,64", help="obstacle counts (default 1,2,4,...,64)")
    _add_study_flags(scaling, "obstacle count")
    scaling.set_defaults(func=cmd_scaling)


def add_dof(sub: argparse._SubParsersAction) -> None:
    """`fluidbench dof` and its flags."""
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
