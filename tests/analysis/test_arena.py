"""fluidbench arena: Planner Arena really starts on a result folder's database, answers, and stops."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from fluidbench.cli import main
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"

pytest.importorskip("plannerarena", reason="plannerarena (PyPI, in '.[test]') is not installed")


@pytest.fixture(scope="module")
def result_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("arena") / "res"
    assert main(["run", "--problems", str(PAPER), "--planners", "rrtconnect,rrtstar", "--runs", "2", "--budget",
                 "0.2", "--executor", "inline", "--out", str(out)]) == 0
    return out


def test_start_arena_serves_the_page_on_the_results_database(result_dir):
    from fluidbench.analysis.arena import free_port, start_arena

    port = free_port()
    server = start_arena(result_dir, port=port)
    try:
        assert server.url == f"http://127.0.0.1:{port}/" and server.database == result_dir / "arena.db"
        with urllib.request.urlopen(server.url, timeout=10) as response:
            page = response.read().decode()
        assert response.status == 200 and "Planner Arena" in page
        server.log.seek(0)
        assert b"127.0.0.1" in server.log.read()  # the app's log goes to a file, not to a pipe nobody reads
    finally:
        server.stop()
    assert server.process.returncode is not None and server.log.closed  # stopped and reaped
    assert (result_dir / "arena.db").stat().st_size > 0


def test_the_command_prints_its_url_and_stops_on_ctrl_c(result_dir):
    # SIGINT's default action restored in the child: a test run started in the background (`cmd &` in a
    # non-interactive shell) inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler
    proc = subprocess.Popen([sys.executable, "-m", "fluidbench.cli", "arena", str(result_dir)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,  # an unread pipe could fill
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = proc.stdout.readline()
        assert line.startswith(f"Planner Arena on {result_dir / 'arena.db'}: http://127.0.0.1:"), line
        url = line.split(": ", 1)[1].split()[0]
        with urllib.request.urlopen(url, timeout=10) as response:
            assert response.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    time.sleep(0.2)
    with pytest.raises(OSError):
        urllib.request.urlopen(url, timeout=2)


def test_arena_on_a_missing_folder_is_one_line(capsys, tmp_path):
    assert main(["arena", str(tmp_path / "none")]) == 2
    assert capsys.readouterr().err.startswith(f"fluidbench: {tmp_path / 'none'}: DIR: not a result folder")


def test_a_taken_port_is_one_line_exit_1(result_dir, capsys):
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["arena", str(result_dir), "--port", str(port)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fluidbench: Planner Arena exited (") and err.count("\n") == 1, err
