"""What the command modules share: the default suite's problems, comma-separated names, finished result folders."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from fluidbench.planning.registry import PROJECT_ROOT
from fluidbench.world.errors import InputError

DEFAULT_PROBLEMS = ("problems/paper_walls.toml", "problems/free_space.toml")


def _names(text: str, flag: str) -> list[str]:
    """A comma-separated list of names; an empty list or an empty name is bad input naming the flag."""
    names = [n.strip() for n in str(text).split(",")]
    if not any(names) or not all(names):
        raise InputError("command line", flag, f"expected comma-separated names, got {text!r}")
    return names


def _numbers(text: str, flag: str, kind: type[int] | type[float] = float,
             words: Sequence[str] = ()) -> list[int | float | str]:
    """A comma-separated list of numbers of one kind (int or float), any of ``words`` kept as it is; anything else is
    bad input naming the flag."""
    try:
        return [n if n in words else kind(n) for n in _names(text, flag)]
    except ValueError:
        what = ("integers" if kind is int else "numbers") + "".join(f" or {w}" for w in words)
        raise InputError("command line", flag, f"expected comma-separated {what}, got {text!r}") from None


def _default_problem_paths() -> list[Path]:
    """The default suite's problems, from the current directory if it has them, else from the project."""
    local = [Path(p) for p in DEFAULT_PROBLEMS]
    return local if all(p.is_file() for p in local) else [PROJECT_ROOT / p for p in DEFAULT_PROBLEMS]


def _result_dir(text: str) -> Path:
    """A finished result folder written by `fluidbench run` (bad input otherwise; an interrupted one says so)."""
    from fluidbench.bench.store import finished_result_dir

    return finished_result_dir(text)
