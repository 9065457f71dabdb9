"""Where runs execute: in processes forked by worker servers (:mod:`fluidbench.bench.worker`: a process per preset,
or per run), sequentially, on ``--jobs N`` or on a Dask cluster; this module is the caller's side: starting worker
servers and handing them runs.

Executors (all yield finished rows as they complete; order is the job order only for one local worker):
:class:`ProcessExecutor` (default: one worker = sequential, honest timings; ``workers=N`` for ``--jobs N``),
:class:`DaskExecutor` (an existing ``dask.distributed`` scheduler, or a LocalCluster; every Dask task runs its run
through a worker server inside the Dask worker, so isolation and seeding are the same) and :class:`InlineExecutor`
(in this process, no isolation: for debugging and for measuring the harness's own overhead).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pickle
import queue
import select
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import replace
from typing import Any, Protocol

from fluidbench.bench.framing import receive, send
from fluidbench.bench.harness import execute, failed_row, set_up
from fluidbench.bench.jobs import Job, Row, SuiteConfig
from fluidbench.bench.worker import RunSpec, Task, failed_run, job_of
from fluidbench.planning.contract import Status

PIN_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "PYTHONHASHSEED": "0",
}
"""Set in every worker server's environment before its first import (threads pinned: --jobs timings stay honest)."""

SERVER_START_TIMEOUT_S = 1800.0
"""How long a worker server may take to preload, s: on a fresh checkout it compiles every numba kernel (~50 s of CPU
for the fluid planner's, docs/profile.md, several times that in wall time on a loaded machine); after that numba's
cache makes it ~1 s."""
_BOOT = ("import json, os, sys; sys.path[:] = json.loads(os.environ['FLUIDBENCH_SYS_PATH']); "
         "from fluidbench.bench.worker import server_main; server_main()")


# ----------------------------------------------------------------------------------------------- run specs
def _sys_path() -> tuple[str, ...]:
    return tuple(os.path.abspath(p) if p else os.getcwd() for p in sys.path)


def _packer() -> Callable[[Any], tuple[str, bytes]]:
    """(token, pickled problem) of a problem, each distinct problem object pickled once (token = name + content
    hash)."""
    packed: dict[int, tuple[str, bytes]] = {}

    def pack(problem: Any) -> tuple[str, bytes]:
        if id(problem) not in packed:
            data = pickle.dumps(problem, protocol=pickle.HIGHEST_PROTOCOL)
            packed[id(problem)] = (f"{problem.name}:{hashlib.sha256(data).hexdigest()[:16]}", data)
        return packed[id(problem)]

    return pack


def make_specs(jobs: Sequence[Job], config: SuiteConfig) -> list[RunSpec]:
    """One RunSpec per job; each distinct problem is pickled once (its token = name + content hash)."""
    pack, path = _packer(), _sys_path()
    return [RunSpec(*pack(job.problem), job.preset, job.problem.queries.index(job.query), job.run, job.seed, config,
                    path) for job in jobs]


def make_task_specs(items: Sequence[tuple[Any, Task]], config: SuiteConfig) -> list[RunSpec]:
    """One RunSpec per (problem, task) with the time limits of ``config``; each distinct problem is pickled once."""
    pack, path = _packer(), _sys_path()
    return [RunSpec(*pack(problem), getattr(task, "preset", None), 0, 0, 0, config, path, task)
            for problem, task in items]


# ----------------------------------------------------------------------------------------------- the caller's side
def cpu_plan(workers: int) -> tuple[list[int], set[int] | None]:
    """Where ``workers`` worker servers and their caller run: one CPU per server (the last of the CPUs this thread
    may use) and the rest for the caller; ([], None) (nothing pinned) where there are fewer CPUs than servers or no
    CPU affinity (not Linux). A server's processes inherit its CPU, so a run never migrates mid-run and every hop
    (caller, server, run process) finds its caches warm (docs/design.md, "CPU pinning")."""
    if not hasattr(os, "sched_getaffinity"):
        return [], None
    allowed = sorted(os.sched_getaffinity(0))
    if workers > len(allowed):
        return [], None
    servers = allowed[len(allowed) - workers:][::-1]
    rest = set(allowed[:len(allowed) - workers])
    return servers, rest or None


@contextlib.contextmanager
def pinned(cpus: set[int] | None) -> Iterator[None]:
    """Run the calling thread (and the threads it starts) on ``cpus`` for the block, then restore its affinity;
    None: leave it as it is."""
    if cpus is None:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


class WorkerServer:
    """The caller's handle on one worker server (started on first use, restarted after it dies), on ``cpu`` if given
    (its processes inherit it)."""

    def __init__(self, cpu: int | None = None) -> None:
        self.cpu = cpu
        self._proc: subprocess.Popen | None = None
        self._sent: set[str] = set()
        self._problems: dict[str, Any] = {}
        self.start_s = float("nan")

    def start(self) -> None:
        """Start the server and wait until it has preloaded everything."""
        env = {**os.environ, **PIN_ENV, "FLUIDBENCH_SYS_PATH": json.dumps(list(_sys_path()))}
        began = time.perf_counter()
        self._proc = subprocess.Popen([sys.executable, "-c", _BOOT], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      env=env, close_fds=True, bufsize=0)
        if self.cpu is not None:  # before it forks anything: its run processes inherit the CPU
            with contextlib.suppress(OSError):  # (best effort: a server that is already gone is reported below)
                os.sched_setaffinity(self._proc.pid, {self.cpu})
        self._sent = set()
        ready = self._receive(SERVER_START_TIMEOUT_S)
        if not (isinstance(ready, tuple) and ready[0] == "ready"):
            code = self._stop()
            raise RuntimeError(f"the worker server did not start (exit status {code})")
        self.start_s = time.perf_counter() - began

    @property
    def pid(self) -> int | None:
        """The server's process id (None before it starts)."""
        return None if self._proc is None else self._proc.pid

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def run(self, spec: RunSpec) -> Row:
        """One run through the server: its row (a CRASH row if the server itself dies)."""
        if not self.alive:
            self.start()
        assert self._proc is not None
        outgoing = spec if spec.token not in self._sent else replace(spec, problem=None)
        limit = spec.config.setup_timeout_s + spec.config.solve_limit_s + spec.config.evaluate_timeout_s + 60.0
        try:
            send(self._proc.stdin.fileno(), ("run", outgoing))
            self._sent.add(spec.token)
            reply = self._receive(limit)
        except (BrokenPipeError, OSError):
            reply = None
        if isinstance(reply, tuple) and reply[0] == "row":
            return reply[1]
        if isinstance(reply, tuple) and reply[0] == "error":
            return failed_run(spec.task, self._spec_job(spec), spec.config, Status.ABORT, reply[1])
        code = self._stop()
        return failed_run(spec.task, self._spec_job(spec), spec.config, Status.CRASH,
                       f"worker server died or stopped answering (exit status {code}); restarted for the next run")

    def _spec_job(self, spec: RunSpec) -> Any:
        if spec.token not in self._problems:
            self._problems[spec.token] = pickle.loads(spec.problem)
        return job_of(spec, self._problems[spec.token])

    def _receive(self, timeout: float) -> Any:
        assert self._proc is not None
        fd = self._proc.stdout.fileno()
        if not select.select([fd], [], [], timeout)[0]:
            return None
        return receive(fd)

    def _stop(self) -> int | None:
        proc, self._proc = self._proc, None
        if proc is None:
            return None
        if proc.poll() is None:
            proc.kill()
        code = proc.wait()
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except OSError:
                pass
        return code

    def close(self) -> None:
        """Ask the server to exit (it ends a run in progress), then make sure it has."""
        proc = self._proc
        if proc is None:
            return
        try:
            if proc.poll() is None:
                send(proc.stdin.fileno(), ("close",))
                proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self._stop()


# ----------------------------------------------------------------------------------------------- executors
class Executor(Protocol):
    """Runs jobs, yielding each finished row as it completes."""

    def run(self, jobs: Sequence[Job], config: SuiteConfig,
            on_start: Callable[[Job], None] | None = None) -> Iterator[Row]: ...

    def close(self) -> None: ...

    def describe(self) -> dict[str, Any]: ...


class ProcessExecutor:
    """Local worker servers: ``workers=1`` (default) runs sequentially, ``workers=N`` runs N runs at a time.

    ``pin``: each server (with its processes) on a CPU of its own and the caller, while runs execute, on the others
    (:func:`cpu_plan`; the caller's affinity is restored after). Servers are kept between calls to run() until
    close(); usable as a context manager.
    """

    def __init__(self, workers: int = 1, pin: bool = True) -> None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError("workers must be an integer >= 1")
        self.workers = workers
        self._cpus, self._caller_cpus = cpu_plan(workers) if pin else ([], None)
        self._servers: list[WorkerServer] = []
        self._idle: queue.SimpleQueue[WorkerServer] = queue.SimpleQueue()

    def __enter__(self) -> ProcessExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _take(self) -> WorkerServer:
        try:
            return self._idle.get_nowait()
        except queue.Empty:
            cpus = self._cpus
            server = WorkerServer(cpus[len(self._servers)] if len(self._servers) < len(cpus) else None)
            self._servers.append(server)
            return server

    def _one(self, job: Any, spec: RunSpec, on_start: Callable[[Any], None] | None) -> Row:
        server = self._take()
        try:
            if on_start is not None:
                on_start(job)
            return server.run(spec)
        finally:
            self._idle.put(server)

    def run(self, jobs: Sequence[Job], config: SuiteConfig,
            on_start: Callable[[Job], None] | None = None) -> Iterator[Row]:
        jobs = list(jobs)
        yield from self.run_specs(jobs, make_specs(jobs, config), on_start)

    def run_specs(self, jobs: Sequence[Any], specs: Sequence[RunSpec],
                  on_start: Callable[[Any], None] | None = None) -> Iterator[Row]:
        """Run prepared specs (one per job, e.g. :func:`make_task_specs`), yielding rows as they complete."""
        with pinned(self._caller_cpus):
            if self.workers == 1 or len(jobs) <= 1:
                for job, spec in zip(jobs, specs):
                    yield self._one(job, spec, on_start)
                return
            pool = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="fluidbench-worker")
            try:
                futures = [pool.submit(self._one, job, spec, on_start) for job, spec in zip(jobs, specs)]
                for future in as_completed(futures):
                    yield future.result()
            finally:
                pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        for server in self._servers:
            server.close()
        self._servers.clear()
        self._idle = queue.SimpleQueue()

    def describe(self) -> dict[str, Any]:
        return {"executor": "process", "workers": self.workers, "server_cpus": list(self._cpus),
                "caller_cpus": sorted(self._caller_cpus) if self._caller_cpus else None,
                "isolation": "forked processes per worker: one per preset (a fresh one after a crash or kill; "
                             "process_per=\"run\": one per run), setups shared per (problem, preset)",
                "worker_env": dict(PIN_ENV)}


class InlineExecutor:
    """Every run in this process, sequentially: no isolation, no time limit, OMPL seeds reproducible only per fresh
    process. Planners are set up once per (problem, preset). For debugging and for measuring the harness itself."""

    def __init__(self) -> None:
        self._planners: dict[tuple[int, str], tuple] = {}
        self._served = 0

    def run(self, jobs: Sequence[Job], config: SuiteConfig,
            on_start: Callable[[Job], None] | None = None) -> Iterator[Row]:
        for job in jobs:
            if on_start is not None:
                on_start(job)
            key = (id(job.problem), job.preset.name)
            if key not in self._planners:
                self._planners[key] = set_up(job.preset, job.problem)
            row = execute(job, config, planner=self._planners[key])
            row["process_s"], row["setup_shared"], row["process_runs_before"] = 0.0, True, self._served
            self._served += 1
            yield row

    def close(self) -> None:
        self._planners.clear()

    def describe(self) -> dict[str, Any]:
        return {"executor": "inline", "workers": 1, "isolation": "none (in the calling process)"}


# Dask: every task runs through a worker server owned by the Dask worker's thread (started on its first task).
_local = threading.local()


def _dask_run(spec: RunSpec, problem: bytes) -> Row:
    """The Dask task: one run through this worker thread's server."""
    server = getattr(_local, "server", None)
    if server is None:
        server = _local.server = WorkerServer()
    return server.run(replace(spec, problem=problem))


class DaskExecutor:
    """Runs on a dask.distributed cluster: ``scheduler`` = an address (tcp://host:8786), or None for a LocalCluster of
    ``workers`` processes (default: the CPU count), one thread each. Rows stream back as they complete."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, *, timeout_s: float = 10.0) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ImportError("the dask executor needs dask.distributed: pip install 'fluidbench[dask]'") from None
        self.scheduler = scheduler
        self._cluster = None
        if scheduler:
            self.client = Client(scheduler, timeout=timeout_s)
        else:
            self._cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                         processes=True, dashboard_address=None)
            self.client = Client(self._cluster, timeout=timeout_s)

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def run(self, jobs: Sequence[Job], config: SuiteConfig,
            on_start: Callable[[Job], None] | None = None) -> Iterator[Row]:
        from distributed import as_completed as dask_completed

        jobs = list(jobs)
        if not jobs:
            return
        specs = make_specs(jobs, config)
        scattered: dict[str, Any] = {}
        futures = {}
        batch = uuid.uuid4().hex[:8]
        for i, (job, spec) in enumerate(zip(jobs, specs)):
            if spec.token not in scattered:
                scattered[spec.token] = self.client.scatter(spec.problem, hash=False)
            future = self.client.submit(_dask_run, replace(spec, problem=None), scattered[spec.token], pure=False,
                                        key=f"fluidbench-{batch}-{i}")
            futures[future] = job
        try:
            for future in dask_completed(list(futures)):
                job = futures[future]
                try:
                    row = future.result()
                except Exception as error:  # noqa: BLE001 - a lost task is a CRASH row, not the end of the suite
                    row = failed_row(job, config, Status.CRASH, f"dask task failed: {type(error).__name__}: {error}")
                yield row
        finally:
            self.client.cancel(list(futures))

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def describe(self) -> dict[str, Any]:
        info = self.client.scheduler_info()
        workers = {addr: {"host": w.get("host"), "nthreads": w.get("nthreads")}
                   for addr, w in info.get("workers", {}).items()}
        return {"executor": "dask", "scheduler": self.scheduler or "LocalCluster",
                "scheduler_address": info.get("address"), "workers": workers,
                "isolation": "forked processes as with the process executor (a worker server per Dask worker "
                             "thread)",
                "worker_env": dict(PIN_ENV)}


EXECUTORS = ("process", "dask", "inline")


def make_executor(kind: str = "process", jobs: int = 1, scheduler: str | None = None) -> Executor:
    """An executor by name: "process" (``jobs`` local workers), "dask" (``scheduler`` address, or a LocalCluster of
    ``jobs`` workers, default one per CPU) or "inline". A scheduler address implies "dask"."""
    if scheduler and kind == "process":
        kind = "dask"
    if kind == "process":
        return ProcessExecutor(jobs)
    if kind == "inline":
        if jobs != 1:
            raise ValueError("the inline executor runs one run at a time (no --jobs)")
        return InlineExecutor()
    if kind == "dask":
        return DaskExecutor(scheduler, workers=jobs if jobs > 1 else None)
    raise ValueError(f"unknown executor {kind!r} (known: {', '.join(EXECUTORS)})")
