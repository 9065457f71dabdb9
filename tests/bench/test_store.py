"""fluidbench.bench.store: runs.jsonl is appended run by run; a killed suite resumes (every run exactly once); a torn last
line is ignored; resuming with changed inputs or settings is refused unless forced."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from fluidbench.bench.jobs import KEY_COLUMNS, row_key
from fluidbench.bench.store import RUNS, RunStore, decode_row, encode_row, read_rows
from fluidbench.cli import main
from fluidbench.world.errors import InputError
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"
FREE = ROOT / "problems" / "free_space.toml"


def _row(run: int, **extra) -> dict:
    return {"suite": "s", "problem": "p", "query": "q", "preset": "x", "run": run, "status": "EXACT_SOLUTION",
            "time_s": 0.1 * run, "path": [[0.0, 1.0], [float("nan"), float("inf")]], **extra}


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines(keepends=True)


def test_rows_round_trip_exactly(tmp_path):
    store = RunStore.open(tmp_path / "out", {})
    store.start({"files": {}})
    rows = [_row(i, time_s=0.1 + 1e-17 * i, clearance_min=float("inf")) for i in range(3)]
    for row in rows:
        store.append(row)
    store.close()
    back, good = read_rows(tmp_path / "out" / RUNS)
    assert good == (tmp_path / "out" / RUNS).stat().st_size
    assert [b["time_s"] for b in back] == [r["time_s"] for r in rows]
    assert back[0]["clearance_min"] == float("inf") and back[0]["path"][1][1] == float("inf")
    assert back[0]["path"][0] == [0.0, 1.0] and math.isnan(back[0]["path"][1][0])
    ragged = {**_row(5), "path": [[0.0], [1.0, 2.0]]}
    assert decode_row(encode_row(ragged))["path"] == [[0.0], [1.0, 2.0]]
    assert decode_row(encode_row({**_row(6), "path": None}))["path"] is None


def test_torn_last_line_is_ignored_and_cut_off(tmp_path):
    out = tmp_path / "out"
    store = RunStore.open(out, {})
    store.start({"files": {}, "finished": None})
    for i in range(3):
        store.append(_row(i))
    store.close()
    whole = encode_row(_row(3))
    with open(out / RUNS, "a", encoding="utf-8") as handle:
        handle.write(whole[: len(whole) // 2])  # killed mid-write
    resumed = RunStore.open(out, {"files": {}}, resume=True)
    assert resumed.keys() == {("s", "p", "q", "x", i) for i in range(3)}
    resumed.start({"files": {}})
    resumed.append(_row(3))
    resumed.close()
    lines = _lines(out / RUNS)
    assert len(lines) == 4 and all(json.loads(line)["run"] == i for i, line in enumerate(lines))


def test_garbled_middle_line_is_skipped_and_duplicates_count_once(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / RUNS).write_text(encode_row(_row(0)) + "{not json}\n" + encode_row(_row(1)) + encode_row(_row(0, time_s=9)))
    (out / "meta.json").write_text(json.dumps({"files": {}, "finished": None}))
    store = RunStore.open(out, {"files": {}}, resume=True)
    assert len(store) == 2
    assert [r["time_s"] for r in store.rows()] == [0.0, 0.1]  # the first row of a key wins


def test_fresh_start_refuses_an_unfinished_suite(tmp_path):
    out = tmp_path / "out"
    store = RunStore.open(out, {})
    store.start({"files": {}, "finished": None})
    store.append(_row(0))
    store.close()
    with pytest.raises(InputError, match="holds an unfinished suite .1 runs stored.: pass --resume"):
        RunStore.open(out, {"files": {}})
    RunStore.open(out, {"files": {}}, force=True).start({"files": {}})
    assert (out / RUNS).read_text() == ""


# --- through the command line (inline executor: no worker processes needed) ------------------------------------


def _run(args: list[str], capsys) -> tuple[int, str]:
    code = main(["run", *args])
    return code, capsys.readouterr().err


def test_resume_refuses_changed_inputs_and_settings(tmp_path, capsys):
    problem = tmp_path / "free.toml"
    problem.write_text(FREE.read_text(encoding="utf-8"), encoding="utf-8")
    preset = tmp_path / "straight.toml"
    preset.write_text('impl = "tests.faulty_planners:Straight"\n', encoding="utf-8")
    out = tmp_path / "out"
    base = ["--problems", str(problem), "--planners", str(preset), "--budget", "0.2", "--out", str(out),
            "--executor", "inline"]
    assert _run([*base, "--runs", "2"], capsys)[0] == 0
    meta = json.loads((out / "meta.json").read_text())
    assert meta["finished"] and meta["files"][str(problem.resolve())] and len(meta["sessions"]) == 1
    assert meta["problems"]["free_space"]["sha256"] == meta["files"][str(problem.resolve())]

    # more runs: only the missing ones run
    assert _run([*base, "--runs", "3", "--resume"], capsys)[0] == 0
    assert len(_lines(out / RUNS)) == 3
    frame = pd.read_parquet(out / "runs.parquet")
    assert sorted(frame["run"]) == [0, 1, 2] and len(json.loads((out / "meta.json").read_text())["sessions"]) == 2

    before = (out / RUNS).read_bytes()
    code, err = _run([*base, "--runs", "3", "--resume", "--budget", "0.3"], capsys)
    assert code == 2 and "settings.budget_s: the stored runs used 0.2, this command 0.3" in err, err
    problem.write_text(problem.read_text(encoding="utf-8") + "\n# changed\n", encoding="utf-8")
    code, err = _run([*base, "--runs", "3", "--resume"], capsys)
    assert code == 2, err
    assert f"meta.json: files[{problem.resolve()}]: changed since the stored runs" in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert (out / RUNS).read_bytes() == before  # nothing ran, nothing written
    assert _run([*base, "--runs", "3", "--resume", "--force"], capsys)[0] == 0
    assert len(_lines(out / RUNS)) == 3


def test_a_finished_folder_is_replaced_only_by_the_same_suite_or_with_force(tmp_path, capsys):
    preset = tmp_path / "straight.toml"
    preset.write_text('impl = "tests.faulty_planners:Straight"\n', encoding="utf-8")
    out = tmp_path / "out"
    base = ["--problems", str(FREE), "--planners", str(preset), "--budget", "0.2", "--out", str(out),
            "--executor", "inline", "--runs", "2"]
    assert _run(base, capsys)[0] == 0
    for name in ("figures/metrics.png", "arena.db", "bench.paper.log", "summary_by_query.md", "claims.md",
                 "claims.csv", "notes.txt"):
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_text("old")
    before = (out / "runs.parquet").read_bytes()

    code, err = _run([*base[:-1], "3"], capsys)  # other settings: refused, nothing touched
    assert code == 2 and err == (f"fluidbench: {out}: --out: holds a finished suite with other settings (runs 2 -> "
                                 "3): use another --out, or --force to replace it (its figures, summaries and "
                                 "exports are deleted)\n")
    assert (out / "runs.parquet").read_bytes() == before and (out / "figures" / "metrics.png").is_file()
    code, err = _run([base[0], str(PAPER), *base[2:]], capsys)
    assert code == 2 and "(problems free_space -> paper_walls)" in err

    assert _run([*base[:-1], "3", "--force"], capsys)[0] == 0
    assert len(pd.read_parquet(out / "runs.parquet")) == 3
    left = sorted(p.name for p in out.iterdir())
    assert left == ["meta.json", "notes.txt", "paths.parquet", "runs.csv", "runs.jsonl", "runs.parquet", "summary.md"]

    (out / "figures").mkdir()
    assert _run([*base[:-1], "3"], capsys)[0] == 0  # the same suite again: a repeat, replaced; stale figures go
    assert not (out / "figures").exists()


def test_an_unwritable_out_is_refused_before_anything_runs(tmp_path, capsys):
    base = ["--problems", str(FREE), "--planners", "rrtconnect", "--runs", "1", "--executor", "inline"]
    code, err = _run([*base, "--out", "/proc/fluidbench-out"], capsys)
    assert code == 2 and err.startswith("fluidbench: /proc/fluidbench-out: --out: cannot write in /proc: ")
    assert err.count("\n") == 1
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, err = _run([*base, "--out", str(blocker / "sub")], capsys)
    assert code == 2 and f"--out: cannot write in {blocker}: Not a directory" in err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]  # the probe left nothing behind


def test_kill_minus_9_then_resume_runs_every_run_exactly_once(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["run", "--problems", str(PAPER), "--planners", "rrtconnect", "--runs", "8", "--budget", "0.5",
            "--out", str(out)]
    total = 2 * 8
    proc = subprocess.Popen([sys.executable, "-m", "fluidbench.cli", *args], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = out / RUNS
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if runs.exists() and len(_lines(runs)) >= 3:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the suite finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    gone = time.monotonic() + 10
    while time.monotonic() < gone:  # the worker server and the run's process die with the group (and are reaped)
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)
    stored = len(_lines(runs))
    assert 3 <= stored < total
    assert json.loads((out / "meta.json").read_text())["finished"] is None
    assert not (out / "runs.parquet").exists()
    with open(runs, "a", encoding="utf-8") as handle:  # as if the kill had come mid-write
        handle.write('{"suite":"default","problem":"paper_walls","query":"paper","preset":"rrtc')

    assert main(args) == 2  # an unfinished suite is not silently replaced
    assert "pass --resume" in capsys.readouterr().err
    assert main([*args, "--resume"]) == 0
    err = capsys.readouterr().err
    assert f"{stored} of {total} runs stored, {total - stored} to run" in err
    lines = _lines(runs)
    assert len(lines) == total and all(line.endswith("\n") for line in lines)
    frame = pd.read_parquet(out / "runs.parquet")
    assert len(frame) == total and not frame.duplicated(list(KEY_COLUMNS)).any()
    assert sorted(zip(frame["query"], frame["run"])) == sorted((q, r) for q in ("paper", "alt_goal") for r in range(8))
    assert (frame["status"] == "EXACT_SOLUTION").all() and frame["valid"].all()
    assert len({row_key(json.loads(line)) for line in lines}) == total
    meta = json.loads((out / "meta.json").read_text())
    assert len(meta["sessions"]) == 2 and meta["finished"] and meta["runs_stored"] == total
    assert len(pd.read_parquet(out / "paths.parquet")) == total


def test_a_read_only_mount_is_refused(tmp_path, capsys):
    """A real read-only file system (a read-only bind mount; skipped where mounting is not allowed)."""
    source, target = tmp_path / "src", tmp_path / "ro"
    source.mkdir()
    target.mkdir()
    mounted = subprocess.run(["mount", "--bind", str(source), str(target)], capture_output=True).returncode == 0
    try:
        if not mounted or subprocess.run(["mount", "-o", "remount,ro,bind", str(target)],
                                         capture_output=True).returncode != 0:
            pytest.skip("cannot make a read-only bind mount here")
        code, err = _run(["--problems", str(FREE), "--planners", "rrtconnect", "--runs", "1", "--executor", "inline",
                          "--out", str(target / "out")], capsys)
        assert code == 2 and err == (f"fluidbench: {target / 'out'}: --out: cannot write in {target}: "
                                     "Read-only file system\n")
    finally:
        if mounted:
            subprocess.run(["umount", str(target)], check=True)
