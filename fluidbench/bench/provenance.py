"""Provenance of a result set (meta.json): versions, git state, host, CPU, times, command and input file hashes."""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import platform
import shlex
import socket
import subprocess
import sys
from collections.abc import Iterable, Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

PACKAGES = ("fluidbench", "ompl", "python-fcl", "numpy", "scipy", "pandas", "pyarrow", "matplotlib", "numba", "tqdm",
            "dask", "distributed")


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def now() -> str:
    """The current UTC time, ISO 8601 to the millisecond."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _git(*args: str) -> str | None:
    """Output of a read-only git command in the project's folder, or None (no git, not a checkout).

    --no-optional-locks: `git status` must not take the index lock (a commit running meanwhile would fail).
    """
    root = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(["git", "--no-optional-locks", *args], cwd=root, capture_output=True, text=True,
                              timeout=10, env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"})
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (os.getloadavg), or None where the OS has none: timings taken on a
    loaded machine are slower, so every result records the load it was measured under."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


def versions() -> dict[str, str | None]:
    """Installed versions of the packages that produce the numbers (None if absent)."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def file_hashes(files: Iterable[str | Path]) -> dict[str, str]:
    """{absolute path: SHA-256} for each distinct input file."""
    return {p: file_sha256(Path(p)) for p in sorted({str(Path(f).resolve()) for f in files})}


def provenance(files: Iterable[str | Path], command: Sequence[str] | str | None = None) -> dict[str, Any]:
    """What produced a result set; call at the start of a run (``started`` is set) and add ``finished`` at the end.

    command: the command that reproduces the run (default: this process's argv).
    """
    sha = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain") if sha else None
    argv = list(sys.argv)
    if command is None:
        command = argv
    return {
        "started": now(),
        "finished": None,
        "command": command if isinstance(command, str) else shlex.join(command),
        "argv": argv,
        "cwd": os.getcwd(),
        "versions": versions(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git_sha": sha,
        "git_dirty": None if status is None else bool(status),
        "host": socket.gethostname(),
        "cpu": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "load_average": load_average(),
        "files": file_hashes(files),
    }
