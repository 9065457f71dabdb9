"""The commands that read a result folder: `report`, `plot`, `export`, `arena`, `animate`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fluidbench.analysis.export import export_results
from fluidbench.analysis.report import GROUPINGS, METRICS, write_report
from fluidbench.cli.common import _names, _result_dir
from fluidbench.world.errors import InputError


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


def add_report(sub: argparse._SubParsersAction) -> None:
    """`fluidbench report` and its flags."""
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


def add_animate(sub: argparse._SubParsersAction) -> None:
    """`fluidbench animate` and its flags."""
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


def add_plot(sub: argparse._SubParsersAction) -> None:
    """`fluidbench plot` and its flags."""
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


def add_export(sub: argparse._SubParsersAction) -> None:
    """`fluidbench export` and its flags."""
    export = sub.add_parser("export", help="OMPL benchmark .log and Planner Arena database")
    export.add_argument("dir", help="a folder written by `fluidbench run`")
    export.add_argument("--ompl-log", type=Path, metavar="FILE", help="OMPL benchmark log (one per problem/query)")
    export.add_argument("--arena-db", type=Path, metavar="FILE", help="Planner Arena SQLite database")
    export.set_defaults(func=cmd_export)


def add_arena(sub: argparse._SubParsersAction) -> None:
    """`fluidbench arena` and its flags."""
    arena = sub.add_parser("arena", help="Planner Arena (plannerarena) on a result folder's database, until Ctrl-C")
    arena.add_argument("dir", help="a folder written by `fluidbench run` (DIR/arena.db is written if missing or old)")
    arena.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    arena.add_argument("--port", type=int, help="TCP port (default: a free one)")
    arena.set_defaults(func=cmd_arena)
