"""The `fluidbench` command: a thin argparse layer over the library (every subcommand and flag: docs/cli.md).

Exit status: 0 success, 2 bad input (one line on stderr naming file, field and reason), 1 anything else.

The package, by command group, each module holding its commands' flags and handlers: :mod:`~fluidbench.cli.run`
(run, plan, check-planner), :mod:`~fluidbench.cli.problems` (list, problems generate|label),
:mod:`~fluidbench.cli.results` (report, plot, export, arena, animate), :mod:`~fluidbench.cli.claims` (claims),
:mod:`~fluidbench.cli.studies` (dynamic, bench, resolution, paper, scaling, dof), :mod:`~fluidbench.cli.common` (what
they share); here the parser, the checks of the numeric flags every command shares, and :func:`main`.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
from collections.abc import Sequence

from fluidbench import __version__
from fluidbench.cli import claims, problems, results, run, studies
from fluidbench.cli.claims import cmd_claims
from fluidbench.cli.common import DEFAULT_PROBLEMS
from fluidbench.cli.problems import cmd_list, cmd_problems_generate, cmd_problems_label, group_by_family
from fluidbench.cli.results import cmd_animate, cmd_arena, cmd_export, cmd_plot, cmd_report
from fluidbench.cli.run import cmd_check_planner, cmd_plan, cmd_run
from fluidbench.cli.studies import cmd_bench, cmd_dof, cmd_dynamic, cmd_paper, cmd_resolution, cmd_scaling
from fluidbench.world.errors import InputError

__all__ = [
    "BAD_PATH_ERRNOS",
    "DEFAULT_PROBLEMS",
    "NUMBER_FLAGS",
    "build_parser",
    "cmd_animate",
    "cmd_arena",
    "cmd_bench",
    "cmd_check_planner",
    "cmd_claims",
    "cmd_dof",
    "cmd_dynamic",
    "cmd_export",
    "cmd_list",
    "cmd_paper",
    "cmd_plan",
    "cmd_plot",
    "cmd_problems_generate",
    "cmd_problems_label",
    "cmd_report",
    "cmd_resolution",
    "cmd_run",
    "cmd_scaling",
    "group_by_family",
    "main",
]

BAD_PATH_ERRNOS = frozenset({errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOENT, errno.ENOTDIR, errno.EISDIR})
"""OSError numbers that mean a bad path given on the command line (exit 2); other OSErrors exit 1."""


COMMANDS = (run.add_run, studies.add_dynamic, run.add_plan, run.add_check_planner, problems.add_problems,
            problems.add_list, results.add_report, studies.add_bench, studies.add_resolution, studies.add_paper,
            claims.add_claims, studies.add_scaling, studies.add_dof, results.add_animate, results.add_plot,
            results.add_export, results.add_arena)
"""Each subcommand's parser, in the order `fluidbench --help` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (every subcommand has --help)."""
    parser = argparse.ArgumentParser(prog="fluidbench", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"fluidbench {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in COMMANDS:
        add(sub)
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
