"""fluidbench.bench.executor and the worker server it starts (fluidbench.bench.worker), through real suites: every run
in a fresh forked worker process; faults become rows; shared setups; --jobs and Dask give the same table as the
sequential executor apart from timings."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fluidbench.bench.executor import (
    PIN_ENV,
    DaskExecutor,
    InlineExecutor,
    ProcessExecutor,
    WorkerServer,
    cpu_plan,
    make_executor,
    make_specs,
)
from fluidbench.bench.jobs import TIMING_COLUMNS, SuiteConfig, jobs
from fluidbench.bench.results import to_frame
from fluidbench.bench.suite import run_suite
from fluidbench.planning.registry import load_preset, resolve_presets
from fluidbench.world.problem import load_problems
from tests import ROOT

PAPER = ROOT / "problems" / "paper_walls.toml"
FREE = ROOT / "problems" / "free_space.toml"
FAULTY = ("Straight", "RaisesInSolve", "RaisesInSetup", "Aborts", "Segfaults", "ExitsQuietly", "SleepsForever",
          "SpinsIgnoringSignals", "Noisy", "WrongReturn", "HangsInSetup")


def write_preset(directory: Path, cls: str, name: str | None = None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{(name or cls).lower()}.toml"
    path.write_text(f'description = "faulty test planner {cls}"\nimpl = "tests.faulty_planners:{cls}"\n',
                    encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def executor():
    with ProcessExecutor() as ex:
        yield ex


@pytest.fixture(scope="module")
def fault_rows(tmp_path_factory, executor):
    presets_dir = tmp_path_factory.mktemp("presets")
    presets = [load_preset(write_preset(presets_dir, cls)) for cls in FAULTY] + [
        load_preset(write_preset(presets_dir, "Straight", "straight_again"))]
    problems = load_problems([FREE])
    config = SuiteConfig(runs=1, budget_s=0.2, grace_s=0.3, setup_timeout_s=1.0)
    rows = run_suite(problems, presets, config, executor=executor)
    return {row["preset"]: row for row in rows}, config


def test_every_fault_becomes_a_row_and_the_suite_goes_on(fault_rows):
    rows, _ = fault_rows
    assert len(rows) == len(FAULTY) + 1
    for name in ("straight", "noisy", "straight_again"):
        assert rows[name]["status"] == "EXACT_SOLUTION", rows[name]
        assert rows[name]["valid"] is True
        assert rows[name]["path_length"] == pytest.approx(math.sqrt(3) * math.pi)
    for row in rows.values():
        assert row["process_s"] > 0 and math.isfinite(row["process_s"])


def test_exceptions_are_abort_rows(fault_rows):
    rows, _ = fault_rows
    assert rows["raisesinsolve"]["status"] == "ABORT"
    assert rows["raisesinsolve"]["message"] == "RuntimeError: deliberate failure in solve"
    assert rows["raisesinsetup"]["status"] == "ABORT"
    assert rows["raisesinsetup"]["message"] == "setup failed: ValueError: deliberate failure in setup"
    assert rows["wrongreturn"]["status"] == "ABORT"
    assert "TypeError: solve returned str, not a PlanResult" in rows["wrongreturn"]["message"]
    for name in ("raisesinsolve", "raisesinsetup", "wrongreturn"):
        row = rows[name]
        assert row["solved"] is False and row["path"] is None and "valid" not in row and "path_length" not in row


def test_crashes_are_crash_rows_naming_signal_and_line(fault_rows):
    rows, _ = fault_rows
    seg, abort, quiet = rows["segfaults"], rows["aborts"], rows["exitsquietly"]
    assert seg["status"] == "CRASH" and abort["status"] == "CRASH" and quiet["status"] == "CRASH"
    assert seg["message"].startswith("worker process crashed in solve: killed by SIGSEGV"), seg["message"]
    assert "faulty_planners.py:" in seg["message"] and "in solve" in seg["message"]
    assert abort["message"].startswith("worker process crashed in solve: killed by SIGABRT"), abort["message"]
    assert quiet["message"] == "worker process crashed in solve: exited with status 0 without a result"
    assert seg["time_s"] >= 0 and seg["setup_s"] >= 0


def test_hangs_are_killed_at_budget_plus_grace(fault_rows):
    rows, config = fault_rows
    for name in ("sleepsforever", "spinsignoringsignals"):
        row = rows[name]
        assert row["status"] == "TIMEOUT", row
        assert row["message"].startswith("killed after ") and "solve exceeded budget 0.2 s + grace 0.3 s" in row["message"]
        assert config.solve_limit_s <= row["time_s"] < config.solve_limit_s + 0.5
    hang = rows["hangsinsetup"]
    assert hang["status"] == "TIMEOUT" and hang["message"] == "killed: setup exceeded setup_timeout_s = 1 s"


def test_grace_default():
    assert SuiteConfig(budget_s=0.5).grace == 2.0
    assert SuiteConfig(budget_s=5.0).grace == 5.0
    assert SuiteConfig(budget_s=5.0, grace_s=0.0).solve_limit_s == 5.0


@pytest.mark.parametrize("process_per", ["preset", "run"])
def test_worker_env_is_pinned_and_runs_get_their_processes(tmp_path, executor, process_per):
    """The run's process sees the pinned environment (set before imports in the server)."""
    code = ("import os, json\nfrom fluidbench.planning.contract import PlanResult, Status\n"
            "class EnvReport:\n"
            "    name = 'env'\n"
            "    @classmethod\n"
            "    def from_params(cls, name, params): return cls()\n"
            "    def setup(self, problem): pass\n"
            "    def solve(self, query, budget_s, seed):\n"
            "        keys = " + repr(sorted(PIN_ENV)) + "\n"
            "        import numba\n"
            "        return PlanResult(Status.INFEASIBLE, message=json.dumps([os.environ.get(k) for k in keys] + "
            "[numba.config.NUMBA_NUM_THREADS, os.getpid()]))\n")
    module = tmp_path / "envreport_mod.py"
    module.write_text(code, encoding="utf-8")
    preset = tmp_path / "envreport.toml"
    preset.write_text('impl = "envreport_mod:EnvReport"\n', encoding="utf-8")

    sys.path.insert(0, str(tmp_path))
    try:
        rows = run_suite(load_problems([FREE]), [load_preset(preset)],
                         SuiteConfig(runs=2, budget_s=0.2, process_per=process_per), executor=executor)
    finally:
        sys.path.remove(str(tmp_path))
    reports = [json.loads(r["message"]) for r in rows]
    for report in reports:
        assert report[:-2] == [PIN_ENV[k] for k in sorted(PIN_ENV)]
        assert report[-2] == 1
    pids = [report[-1] for report in reports]
    assert os.getpid() not in pids
    if process_per == "run":
        assert pids[0] != pids[1] and [r["process_runs_before"] for r in rows] == [0, 0]
    else:  # one process for the preset's two runs
        assert pids[0] == pids[1] and [r["process_runs_before"] for r in rows] == [0, 1]
        assert rows[0]["process_s"] > 0 and rows[1]["process_s"] == 0.0


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="CPU affinity is Linux's")
def test_each_server_and_its_runs_are_pinned_and_the_caller_is_restored(tmp_path):
    before = os.sched_getaffinity(0)
    servers, caller = cpu_plan(1)
    assert len(servers) == 1 and servers[0] in before and (caller is None or servers[0] not in caller)
    assert cpu_plan(len(before) + 1) == ([], None)  # more servers than CPUs: nothing pinned
    preset = load_preset(write_preset(tmp_path, "ReportsCpus"))
    with ProcessExecutor() as ex:
        during: list[set[int]] = []
        rows = run_suite(load_problems([FREE]), [preset], SuiteConfig(runs=2, budget_s=0.5), executor=ex,
                         on_row=lambda row: during.append(os.sched_getaffinity(0)))
        assert [json.loads(r["message"]) for r in rows] == [servers, servers]  # the run's process inherits its CPU
        assert os.sched_getaffinity(ex._servers[0].pid) == set(servers)
        assert during == [caller or before] * 2 and ex.describe()["server_cpus"] == servers
    assert os.sched_getaffinity(0) == before
    with ProcessExecutor(pin=False) as ex:
        rows = run_suite(load_problems([FREE]), [preset], SuiteConfig(runs=1, budget_s=0.5), executor=ex)
        assert json.loads(rows[0]["message"]) == sorted(before)


def test_a_dead_server_is_a_crash_row_and_is_restarted(tmp_path):
    import threading

    problems = load_problems([FREE])
    presets = [load_preset(write_preset(tmp_path, "SleepsForever")), load_preset(write_preset(tmp_path, "Straight"))]
    config = SuiteConfig(runs=1, budget_s=30.0)
    hang, straight = make_specs(list(jobs(problems, presets, config)), config)
    server = WorkerServer()
    try:
        server.start()
        first = server._proc.pid
        threading.Timer(0.5, server._proc.kill).start()
        row = server.run(hang)
        assert row["status"] == "CRASH" and "worker server died" in row["message"], row
        row = server.run(straight)
        assert row["status"] == "EXACT_SOLUTION" and server._proc.pid != first
    finally:
        server.close()


def test_make_executor():
    assert isinstance(make_executor("process", 2), ProcessExecutor)
    assert isinstance(make_executor("inline"), InlineExecutor)
    with pytest.raises(ValueError):
        make_executor("inline", 2)
    with pytest.raises(ValueError):
        make_executor("nope")
    with pytest.raises(ValueError):
        ProcessExecutor(0)


# --- same table everywhere ----------------------------------------------------------------------------------------


def _comparable(rows) -> pd.DataFrame:
    frame = to_frame(rows).drop(columns=[c for c in TIMING_COLUMNS if c in to_frame(rows).columns])
    return frame.sort_values(["problem", "preset", "query", "run"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def reference(executor):
    problems, presets = load_problems([PAPER]), resolve_presets(["rrtconnect", "fluid"])
    config = SuiteConfig(runs=2, budget_s=0.5)
    return problems, presets, config, run_suite(problems, presets, config, executor=executor)


def test_reference_rows_are_solved_and_seeded(reference):
    _, _, config, rows = reference
    assert len(rows) == 8
    assert [r["seed"] for r in rows] == [config.seed + r["run"] for r in rows]
    assert all(r["status"] == "EXACT_SOLUTION" and r["valid"] for r in rows)
    rrt = [r for r in rows if r["preset"] == "rrtconnect" and r["query"] == "paper"]
    assert rrt[0]["path"] != rrt[1]["path"]  # different seeds, different trees


def test_jobs_2_gives_the_same_table(reference):
    problems, presets, config, rows = reference
    with ProcessExecutor(workers=2) as ex:
        parallel = run_suite(problems, presets, config, executor=ex)
        assert len(ex._servers) == 2
    pd.testing.assert_frame_equal(_comparable(parallel), _comparable(rows))
    assert [r["path"] for r in parallel] == [r["path"] for r in rows]


def test_dask_local_cluster_gives_the_same_table(reference):
    pytest.importorskip("distributed")
    problems, presets, config, rows = reference
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            described = ex.describe()
            streamed = []
            out = run_suite(problems, presets, config, on_row=streamed.append, executor=ex)
    assert described["executor"] == "dask" and len(described["workers"]) == 2
    assert len(streamed) == len(out) == len(rows)
    pd.testing.assert_frame_equal(_comparable(out), _comparable(rows))
    assert all((r["process_s"] > 0) == (r["process_runs_before"] == 0) for r in out)


def test_inline_executor_runs_in_this_process():
    problems, presets = load_problems([FREE]), resolve_presets(["rrtconnect"])
    rows = run_suite(problems, presets, SuiteConfig(runs=2, budget_s=0.2), executor=InlineExecutor())
    assert [r["status"] for r in rows] == ["EXACT_SOLUTION"] * 2
    assert np.allclose(rows[0]["path"][0], problems[0].queries[0].start)


# --- setup shared per (problem, preset) ---------------------------------------------------------------------------
def _logged_suite(tmp_path, share_setup: bool, runs: int = 3, process_per: str = "preset"):
    log = tmp_path / f"log_{share_setup}_{process_per}.txt"
    preset = tmp_path / "logs.toml"
    preset.write_text(f'impl = "tests.faulty_planners:LogsProcesses"\n[params]\nnote = "{log}"\n', encoding="utf-8")
    problems = load_problems([FREE, PAPER])
    rows = run_suite(problems, [load_preset(preset)],
                     SuiteConfig(runs=runs, budget_s=0.5, share_setup=share_setup, process_per=process_per))
    lines = [line.split() for line in log.read_text().splitlines()]
    return rows, [int(p) for w, p in lines if w == "setup"], [int(p) for w, p in lines if w == "solve"]


@pytest.mark.parametrize("process_per", ["preset", "run"])
def test_the_setup_is_done_once_per_problem_and_preset(tmp_path, process_per):
    rows, setups, solves = _logged_suite(tmp_path, share_setup=True, process_per=process_per)
    queries = sum(len(p.queries) for p in load_problems([FREE, PAPER]))
    assert len(rows) == len(solves) == 3 * queries
    assert len(setups) == 2  # one per problem
    assert os.getpid() not in solves
    if process_per == "run":  # every run its own process, forked from the holder that did the setup
        assert len(set(solves)) == len(solves) and not set(solves) & set(setups)
    else:  # one process for the preset's runs, which did each problem's setup itself
        assert len(set(solves)) == 1 and setups == [solves[0]] * 2
    assert all(r["setup_shared"] is True and r["status"] == "EXACT_SOLUTION" for r in rows)
    per_problem = {p: {r["setup_s"] for r in rows if r["problem"] == p} for p in ("free_space", "paper_walls")}
    assert all(len(s) == 1 for s in per_problem.values())  # every run reports its problem's one setup


@pytest.mark.parametrize("process_per", ["preset", "run"])
def test_setup_per_run_sets_up_in_every_run(tmp_path, process_per):
    rows, setups, solves = _logged_suite(tmp_path, share_setup=False, runs=2, process_per=process_per)
    assert setups == solves and len(setups) == len(rows)  # each run set up and solved in its process
    assert len(set(setups)) == (len(rows) if process_per == "run" else 1)  # (preset: one process for all)
    assert all(r["setup_shared"] is False for r in rows)


def test_shared_setup_gives_the_same_rows_as_setup_per_run():
    """The fluid planner's models set up once and OMPL's seeding per run process are the same either way: every
    non-timing column agrees, path for path."""
    problems, presets = load_problems([PAPER]), resolve_presets(["rrtconnect_exact", "fluid"])
    tables = [_comparable(run_suite(problems, presets, SuiteConfig(runs=2, budget_s=0.5, share_setup=share)))
              for share in (True, False)]
    fluid = tables[0]["preset"] == "fluid"
    assert tables[0]["setup_shared"].eq(fluid).all()  # OMPL's setup draws from its RNG: never shared
    assert not tables[1]["setup_shared"].any()
    pd.testing.assert_frame_equal(tables[0].drop(columns="setup_shared"), tables[1].drop(columns="setup_shared"))


def test_runs_in_a_shared_process_give_the_rows_of_fresh_processes():
    """The k-th run of a preset's process is seeded, set up (or handed the shared setup) and graded as in a process
    of its own: every non-timing column agrees, path for path, with OMPL's own seeding and the fluid planner."""
    problems, presets = load_problems([PAPER]), resolve_presets(["rrtconnect", "rrtconnect_exact", "fluid"])
    rows = {per: run_suite(problems, presets, SuiteConfig(runs=3, budget_s=0.5, process_per=per))
            for per in ("preset", "run")}
    assert [r["process_runs_before"] for r in rows["run"]] == [0] * len(rows["run"])
    assert max(r["process_runs_before"] for r in rows["preset"]) == 3 * len(problems[0].queries) - 1
    pd.testing.assert_frame_equal(_comparable(rows["preset"]), _comparable(rows["run"]))
    assert [r["path"] for r in rows["preset"]] == [r["path"] for r in rows["run"]]
    rrt = [r["path"] for r in rows["preset"] if r["preset"] == "rrtconnect"]
    assert len({json.dumps(p) for p in rrt}) == len(rrt)  # (every seed its own tree)


@pytest.mark.parametrize("share_setup", [True, False])
def test_a_crash_or_kill_ends_the_presets_process_and_the_next_run_gets_a_fresh_one(tmp_path, share_setup):
    preset = load_preset(write_preset(tmp_path, "FaultsOnSeeds"))
    config = SuiteConfig(runs=6, budget_s=0.2, grace_s=0.3, share_setup=share_setup)
    rows = sorted(run_suite(load_problems([FREE]), [preset], config), key=lambda r: r["run"])
    assert [r["seed"] for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [r["status"] for r in rows] == ["EXACT_SOLUTION", "CRASH", "EXACT_SOLUTION", "TIMEOUT",
                                           "EXACT_SOLUTION", "EXACT_SOLUTION"]
    assert "SIGSEGV" in rows[1]["message"] and "budget" in rows[3]["message"]
    assert [r["process_runs_before"] for r in rows] == [0, 1, 0, 1, 0, 1]
    pids = [json.loads(r["info"]).get("pid") for r in rows]
    assert pids[2] != pids[0] and pids[4] not in (pids[0], pids[2]) and pids[5] == pids[4]
    # process_s = fork -> first statement (fresh processes) + last statement -> reaped (the process ended with the run)
    assert [r["process_spawn_s"] > 0 for r in rows] == [True, False, True, False, True, False]
    assert [r["process_exit_s"] > 0 for r in rows] == [False, True, False, True, False, False]
    for r in rows:
        assert 0 <= r["process_spawn_s"] < 1 and 0 <= r["process_exit_s"] < 1
        assert r["process_s"] == r["process_spawn_s"] + r["process_exit_s"]
    assert all(r["setup_shared"] is share_setup for r in rows)


def test_a_setup_that_draws_from_ompls_rng_is_not_shared_and_stays_seeded(tmp_path):
    preset = load_preset(write_preset(tmp_path, "DrawsOmplRngInSetup"))
    problems = load_problems([FREE])
    config = SuiteConfig(runs=2, budget_s=0.5)
    first, again = (run_suite(problems, [preset], config) for _ in range(2))
    assert all(r["setup_shared"] is False for r in first + again)
    draws = [[json.loads(r["info"])["draw"] for r in rows] for rows in (first, again)]
    assert draws[0] == draws[1] and draws[0][0] != draws[0][1]  # seeded per run, reproducibly


def test_a_setup_that_draws_from_ompls_rng_is_tried_as_shared_once_per_worker(tmp_path):
    """The first problem's shared setup finds the draw; every later run of the preset, on any problem, sets up
    itself without another try."""
    log = tmp_path / "setups.txt"
    preset = tmp_path / "draws.toml"
    preset.write_text(f'impl = "tests.faulty_planners:DrawsOmplRngInSetup"\n[params]\nnote = "{log}"\n',
                      encoding="utf-8")
    problems = load_problems([FREE, PAPER])
    rows = run_suite(problems, [load_preset(preset)], SuiteConfig(runs=2, budget_s=0.5))
    assert len(rows) == 2 * sum(len(p.queries) for p in problems) and not any(r["setup_shared"] for r in rows)
    assert len(log.read_text().splitlines()) == len(rows) + 1  # each run's own setup, and the one shared try


def test_failures_in_a_shared_group_are_each_runs_own_rows(tmp_path):
    """A run that crashes leaves its group's holder alive for the next run; a setup that raises makes its group
    run unshared, each row carrying the setup's error."""
    presets = [load_preset(write_preset(tmp_path, cls)) for cls in ("Segfaults", "RaisesInSetup", "Straight")]
    rows = run_suite(load_problems([FREE]), presets, SuiteConfig(runs=2, budget_s=0.5))
    by = {p: [r for r in rows if r["preset"] == p] for p in ("segfaults", "raisesinsetup", "straight")}
    assert [r["status"] for r in by["segfaults"]] == ["CRASH", "CRASH"]
    assert all(r["setup_shared"] is True for r in by["segfaults"] + by["straight"])
    assert all(r["status"] == "ABORT" and "setup failed" in r["message"] and r["setup_shared"] is False
               for r in by["raisesinsetup"])
    assert all(r["status"] == "EXACT_SOLUTION" for r in by["straight"])


def test_the_rng_probe_sees_a_drawn_seed_in_any_process():
    """draws_ompl_seeds tells an action that makes an OMPL RNG from one that does not, before and after the process
    drew seeds itself, and seeding still works after it (the same seed, the same first draw)."""
    code = ("from ompl import util as ou\nfrom fluidbench.bench.worker import draws_ompl_seeds\n"
            "probe = lambda: [all(draws_ompl_seeds(lambda: [ou.RNG() for _ in range(k)])[1] for k in range(1, 9)),\n"
            "                 draws_ompl_seeds(lambda: None)[1]]\n"
            "fresh = probe(); ou.RNG.setSeed(42); x = ou.RNG().uniform01(); later = probe()\n"
            "ou.RNG.setSeed(42); print(*fresh, *later, x == ou.RNG().uniform01())")
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
        assert out == ["True", "False", "True", "False", "True"]
