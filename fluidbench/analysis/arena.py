"""`fluidbench arena DIR`: Planner Arena (the `plannerarena` Shiny app, a test dependency) on a result's database.

DIR/arena.db is written by :func:`fluidbench.analysis.export.write_arena_db` when it is missing or older than DIR/runs.parquet;
the app is served by ``python -m shiny run plannerarena.app:app`` in a child process with ``DATABASE`` pointing at it
(the app reads its default database from that variable at import), on loopback unless told otherwise.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from fluidbench.bench.store import finished_result_dir
from fluidbench.world.errors import InputError

DATABASE = "arena.db"
START_TIMEOUT_S = 60.0


def arena_database(result_dir: str | Path) -> Path:
    """DIR/arena.db, (re)written from DIR/runs.parquet when it is missing or older than the run table."""
    from fluidbench.analysis.export import read_runs, write_arena_db

    directory = finished_result_dir(result_dir)
    database = directory / DATABASE
    if not database.is_file() or database.stat().st_mtime < (directory / "runs.parquet").stat().st_mtime:
        runs, meta = read_runs(directory)
        write_arena_db(runs, database, meta=meta)
    return database


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nothing listens on now (the kernel's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind((host, 0))
        return int(probe.getsockname()[1])


@dataclass
class ArenaServer:
    """A running Planner Arena: its URL, child process and the file its log goes to (stop() ends it)."""

    url: str
    database: Path
    process: subprocess.Popen
    log: IO[bytes] | None = None

    def stop(self, timeout_s: float = 10.0) -> None:
        """Terminate the app (SIGTERM, then SIGKILL after timeout_s) and reap it."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.log is not None:
            self.log.close()


def start_arena(result_dir: str | Path, host: str = "127.0.0.1", port: int | None = None,
                timeout_s: float = START_TIMEOUT_S) -> ArenaServer:
    """Serve Planner Arena on DIR's database at http://HOST:PORT/ (port None: a free one) and return once the page
    answers; InputError if plannerarena is not installed, RuntimeError if the app does not come up in timeout_s."""
    try:
        import plannerarena  # noqa: F401 - presence check; the app itself runs in the child
    except ImportError:
        raise InputError("arena", "plannerarena", "not installed: pip install plannerarena (or '.[test]')") from None
    database = arena_database(result_dir)
    port = free_port(host) if port is None else port
    url = f"http://{host}:{port}/"
    env = {**os.environ, "DATABASE": str(database.resolve())}
    log = tempfile.TemporaryFile()  # the app's log, never a pipe: an unread pipe fills up and stalls the app
    process = subprocess.Popen([sys.executable, "-m", "shiny", "run", "--host", host, "--port", str(port),
                                "plannerarena.app:app"], env=env, stdout=subprocess.DEVNULL, stderr=log)
    server = ArenaServer(url, database, process, log)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            log.seek(0)
            error = log.read().decode(errors="replace").strip().splitlines()
            raise RuntimeError(f"Planner Arena exited ({process.returncode}): {error[-1] if error else 'no output'}")
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return server
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            time.sleep(0.2)
    server.stop()
    raise RuntimeError(f"Planner Arena did not answer at {url} within {timeout_s:g} s")
