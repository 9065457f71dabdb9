"""`fluidbench claims`: the paper's claims with their evidence and verdicts, the rules, two runs compared."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from fluidbench.cli.common import _result_dir
from fluidbench.world.errors import InputError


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
    from fluidbench.bench.store import finished_result_dir

    result_dir = _result_dir(args.dir)
    dynamic = _flag_folder(args.dynamic, "--dynamic", finished_episodes_dir)
    scaling = _flag_folder(args.scaling, "--scaling", finished_result_dir, "fluidbench scaling")
    dof = _flag_folder(args.dof, "--dof", finished_result_dir, "fluidbench dof")
    if args.compare:
        both = compare_verdicts(claims_table(result_dir, scaling, dynamic=dynamic, dof=dof),
                                claims_table(_result_dir(args.compare), scaling, dynamic=dynamic, dof=dof))
        return _print_compared(both)
    print(write_claims(result_dir, scaling=scaling, fmt=args.format, dynamic=dynamic, dof=dof))
    return 0


def _flag_folder(value: str | None, flag: str, opener: Callable[[str], Path],
                 writer: str | None = None) -> Path | None:
    """The finished folder given by ``flag`` (None if not given), opened by ``opener``; its bad input names the flag,
    and ``writer`` (the command that writes such a folder) where the reason names `fluidbench run`."""
    if not value:
        return None
    try:
        return opener(value)
    except InputError as error:
        reason = error.reason if writer is None else error.reason.replace("fluidbench run", writer)
        raise InputError(error.file, flag, reason) from None


def _claims_rules_help() -> str:
    """The verdict rules for `claims --help`: the text of `claims --rules`, wrapped."""
    import textwrap

    from fluidbench.analysis.claims import rules_markdown

    items = [textwrap.fill(line.replace("**", ""), 100, subsequent_indent="  ") for line in rules_markdown().splitlines()]
    return "verdict rules:\n" + "\n".join(items)


def _print_compared(both) -> int:
    """Print two claims tables' verdicts side by side; 1 if any differs."""
    from fluidbench.analysis.render import render_table

    print(render_table(both, "md", padded=True, floatfmt="g"))
    differ = int((~both["same"]).sum())
    print(f"\n{len(both) - differ} of {len(both)} verdicts identical" + (f"; {differ} differ" if differ else ""))
    return 1 if differ else 0


def add_claims(sub: argparse._SubParsersAction) -> None:
    """`fluidbench claims` and its flags."""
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
