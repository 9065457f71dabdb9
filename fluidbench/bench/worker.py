"""The worker server: the process that forks the processes runs execute in (started by
:class:`fluidbench.bench.executor.WorkerServer`).

Isolation (docs/design.md). A *worker server* is a Python process started with ``subprocess.Popen`` (so it can be started
from anywhere, including a daemonic Dask worker, where multiprocessing may not have children) with BLAS, OpenMP and
numba pinned to one thread and PYTHONHASHSEED fixed, set in its environment before anything is imported. It imports
the heavy modules once (numpy, FCL, OMPL, every fluidbench module) and loads the fluid planner's compiled numba kernels,
then freezes its heap (``gc.freeze``) and waits for requests. Runs execute in processes forked from it
(:class:`SharedSetups`):

- ``process_per = "preset"`` (default): one process per preset serves that preset's runs one after another, on every
  problem. Each run seeds OMPL first (``RNG.setSeed(seed)`` restarts OMPL's seed generator, so every RNG the run
  makes gets the seed it would get in a fresh process: the same rows, tested), then builds the preset's planner and
  sets it up (setup_s), unless the process set the preset up once for the problem's runs (shared setup), solves
  (time_s) and grades the path (recheck_s, metrics, simplify_s), and sends its row back through a pipe.
- ``process_per = "run"``: every run in a fresh process, forked from a *holder* (a fork of the server that did the
  shared setup) or from the server; it exits after its row.

The forking process watches every run:

- an exception in setup or solve becomes an ABORT row with its text (caught inside the run, by the harness);
- a process that dies (segfault, abort, ``os._exit``) becomes a CRASH row naming the signal or exit status and,
  from ``faulthandler``'s report on the process's stderr, the Python line it died on;
- a solve still running at budget_s + grace (SuiteConfig.grace_s, default max(2 s, budget)) is killed (SIGKILL) and
  becomes a TIMEOUT row; so are a setup and a grading stage that exceed setup_timeout_s / evaluate_timeout_s.

A killed or dead process is replaced by a fresh one for the next run. ``process_s`` = the process costs on a run's
way, kept out of every other column: from ``fork()`` to the process's first statement (if it was forked for this run)
plus from the run's last statement (row sent) to ``waitpid`` returning (if the process ended with it);
``process_runs_before`` = the runs the process served before. The server's start (imports, kernel load: ~1 s) is
paid once per worker, not per run.

The processes' stdout and stderr go through the server to the caller's stderr. A server that dies itself (or stops
answering) yields a CRASH row for the run it was serving and is restarted for the next. A server exits when its
caller goes away (EOF on its request pipe: it kills a run in progress first); its processes die with it
(PR_SET_PDEATHSIG on Linux).
"""

from __future__ import annotations

import gc
import hashlib
import os
import pickle
import select
import signal
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, TypeVar

from fluidbench.bench.framing import frames, receive, send, write_all
from fluidbench.bench.harness import execute, failed_row, set_up
from fluidbench.bench.jobs import Job, Row, SuiteConfig
from fluidbench.planning.contract import Status
from fluidbench.planning.registry import Preset

PRELOAD = (
    "numpy", "fcl", "ompl.base", "ompl.geometric", "ompl.util", "fluidbench.world.arm", "fluidbench.world.scene",
    "fluidbench.world.geometry", "fluidbench.world.problem", "fluidbench.world.exact_checker",
    "fluidbench.planning.contract", "fluidbench.planning.registry", "fluidbench.planning.ompl.space",
    "fluidbench.planning.ompl.planners", "fluidbench.planning.fluid", "fluidbench.bench.metrics",
    "fluidbench.bench.grading", "fluidbench.bench.harness",
)
"""Modules every worker server imports before it forks its first run."""

_TAIL_BYTES = 8192
T = TypeVar("T")


# ----------------------------------------------------------------------------------------------- run specs
@dataclass(frozen=True)
class RunSpec:
    """What a worker needs for one run: the problem (pickled, sent once per server), preset, query, run, seed."""

    token: str
    problem: bytes | None
    preset: Preset
    query: int
    run: int
    seed: int
    config: SuiteConfig
    sys_path: tuple[str, ...]
    task: Task | None = None
    """None: a planning run (harness.execute). Otherwise another kind of run through the same machinery (e.g.
    an episode of fluidbench.bench.episodes); ``config`` then only sets the time limits ("solve" = the task's main
    phase)."""


class Task(Protocol):
    """Another kind of run through the worker servers: a picklable object that builds its job from the problem,
    runs it in the forked process (calling ``phase`` as :func:`fluidbench.bench.harness.execute` does) and makes the row of
    a run that produced none (crash, kill, server failure)."""

    def job(self, problem: Any) -> Any: ...

    def run(self, job: Any, phase: Callable[[str, dict[str, Any]], None]) -> Row: ...

    def failed(self, job: Any, status: Status, message: str, timing: dict[str, Any]) -> Row: ...


def failed_run(spec_task: Task | None, job: Any, config: SuiteConfig, status: Status, message: str,
               timing: dict[str, Any] | None = None) -> Row:
    """The row of a run that produced none (crash, kill, a server that died): the task's, or harness.failed_row."""
    if spec_task is not None:
        return spec_task.failed(job, status, message, dict(timing or {}))
    return failed_row(job, config, status, message, timing)


def job_of(spec: RunSpec, problem: Any) -> Any:
    """What the run of ``spec`` executes on ``problem``: the task's job, or the planning Job of its query."""
    if spec.task is not None:
        return spec.task.job(problem)
    return Job(problem, problem.queries[spec.query], spec.preset, spec.run, spec.seed)


# ----------------------------------------------------------------------------------------------- the server
def _warm_kernels() -> None:
    """Load the compiled numba kernels (fluid planner, exact checker for 3-link arms, re-check screen) into this
    process, so that no run pays a one-time kernel load in its setup_s; never uses OMPL's RNG."""
    import numpy as np

    from fluidbench.planning.fluid import FluidPlanner
    from fluidbench.world.problem import parse_problem

    half_pi = 1.5707963267948966
    walls = [{"type": "wall", "point": [1.25, 0.0], "normal": [-1.0, 0.0]},
             {"type": "wall", "point": [-1.25, 0.0], "normal": [1.0, 0.0]}]
    query = {"name": "q", "start": [-half_pi] * 3, "goal": [half_pi] * 3}
    problem = parse_problem({"name": "warm_up", "arm": {"links": [1.0, 1.0, 1.0]}, "obstacles": walls,
                             "queries": [query]}, source="<warm-up>", family="warm-up")
    # a box link 1 reaches and a floor only link 3 reaches: the ray-cast kernels (slab scan, lattice, greedy,
    # RAY_LINK pieces of a box and of a wall), which a box scene's setup would otherwise load in every holder
    boxes = parse_problem({"name": "warm_up_boxes", "arm": {"links": [1.0, 1.0, 1.0]}, "obstacles": [
        {"type": "box", "center": [0.8, 0.6], "size": [0.3, 0.3], "yaw": 0.3},
        {"type": "wall", "point": [0.0, -2.5], "normal": [0.0, 1.0]}],
        "queries": [{"name": "q", "start": [0.0, 0.0, 0.0], "goal": [-half_pi, 0.0, 0.0]}]},
        source="<warm-up>", family="warm-up")
    for model, scene in (("paper", problem), ("exact", problem), ("exact", boxes)):  # every preset's kernels
        planner = FluidPlanner.from_params("warm-up", {"model": model})
        planner.setup(scene)
        planner.solve(scene.queries[0], 1.0, 1)
    from fluidbench.bench.grading import recheck
    from fluidbench.world.exact_checker import ExactChecker

    exact = ExactChecker(problem)
    exact.motion_valid([-half_pi] * 3, [half_pi] * 3, 0.01)
    exact.first_invalid_segment(np.array([[-half_pi] * 3, [half_pi] * 3]), 0.01)  # the fluid planner's certify
    query = problem.queries[0]
    recheck(problem, query, np.array([query.start, query.goal]), 10.0)  # the screen's batch kernel


def _set_pdeathsig() -> None:
    """Linux: this process gets SIGKILL when its parent dies."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def server_main() -> None:
    """The worker server's main loop (started by :class:`WorkerServer`; not for direct use)."""
    began = time.perf_counter()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's to handle: it closes us
    proto_in, proto_out = os.dup(0), os.dup(1)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    os.dup2(2, 1)  # anything printed goes to stderr, never into the protocol
    warm_error = ""
    for name in PRELOAD:
        __import__(name)
    try:
        _warm_kernels()
    except Exception as error:  # noqa: BLE001 - a run then pays the kernel load itself, in its setup_s
        warm_error = f"{type(error).__name__}: {error}"
    from fluidbench.planning.ompl.space import set_ompl_log_level

    set_ompl_log_level()
    gc.collect()
    gc.freeze()  # forked runs then touch (copy) fewer pages
    send(proto_out, ("ready", {"pid": os.getpid(), "start_s": time.perf_counter() - began,
                                "warm_error": warm_error}))
    problems: dict[str, tuple[Any, bytes]] = {}  # token -> (problem, pickled)
    setups = SharedSetups(proto_in, proto_out)
    while True:
        message = receive(proto_in)
        if message is None or message[0] == "close":
            setups.close()
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(0)  # no interpreter teardown: nothing to clean up, and it is quiet and fast
        spec: RunSpec = message[1]
        try:
            if spec.problem is not None and spec.token not in problems:
                problems[spec.token] = (pickle.loads(spec.problem), spec.problem)
            job = job_of(spec, problems[spec.token][0])
        except Exception as error:  # noqa: BLE001
            send(proto_out, ("error", f"worker server cannot read the run: {type(error).__name__}: {error}"))
            continue
        send(proto_out, ("row", setups.run(job, spec, *problems[spec.token])))


class _RunProcess:
    """A process forked to execute runs, and the forking process's handle on it. It serves the runs it is sent one
    after another, each seeded, timed and graded by :func:`fluidbench.bench.harness.execute` as in a fresh process,
    until it is closed, or after its first row if ``once`` (a fresh process per run). A run that
    kills it (crash, TIMEOUT) ends it, and the next run starts a fresh one.

    The process holds one problem at a time: ``problem`` (with its ``token``) and ``planner`` ((planner, setup_s,
    "") set up on it) are inherited at the fork if given; otherwise the first run of each problem sends it the
    problem, and ``run(share=True)`` has it set the run's preset up on it for all its runs on that problem (see
    ``share_why``). Without a planner, each run sets its planner up itself."""

    def __init__(self, once: bool, planner: tuple[Any, float, str] | None = None, problem: Any = None,
                 token: str | None = None) -> None:
        self.once = once
        self._inherited = (planner, problem, token)
        self.planner, self.problem, self.token = self._inherited
        self.pid: int | None = None
        self.served = 0
        self.requests = self.messages = self.errors = -1
        self.buffer = bytearray()
        self.share_why: str | None = "not asked"
        """The shared setup of the problem it holds: "" (its runs share it), why not (:func:`shared_setup`), or None
        (the process ended before it said)."""

    @property
    def shared(self) -> bool:
        """The process's runs on its problem use a planner it set up once for them."""
        return self.share_why == ""

    def fds(self) -> tuple[int, ...]:
        return (self.requests, self.messages, self.errors) if self.pid is not None else ()

    def _start(self, spec: RunSpec, close: Sequence[int]) -> float:
        """Fork the process; returns the time of the fork (perf_counter, s)."""
        requests_r, requests_w = os.pipe()
        msg_r, msg_w = os.pipe()
        err_r, err_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        parent = os.getpid()
        t_fork = time.perf_counter()
        pid = os.fork()
        if pid == 0:  # ------------------------------------------------------------- the run process
            code = 0
            try:
                started = time.perf_counter()
                for fd in (*close, requests_w, msg_r, err_r):
                    os.close(fd)
                os.dup2(err_w, 1)
                os.dup2(err_w, 2)
                os.close(err_w)
                _set_pdeathsig()
                if os.getppid() != parent:  # the parent died before PR_SET_PDEATHSIG took effect
                    os._exit(1)
                send(msg_w, ("started", started))
                import faulthandler

                faulthandler.enable(all_threads=False)
                sys.path.extend(p for p in spec.sys_path if p not in sys.path)
                self._serve(requests_r, msg_w)
            except BaseException as error:  # noqa: BLE001 - reported as an ABORT row
                try:
                    text = "".join(traceback.format_exception_only(type(error), error)).strip()
                    send(msg_w, ("error", f"harness error in the run's process: {text}"))
                except BaseException:  # noqa: BLE001
                    pass
                code = 70
            finally:
                os._exit(code)
        for fd in (requests_r, msg_w, err_w):
            os.close(fd)
        self.pid, self.served, self.buffer = pid, 0, bytearray()
        self.requests, self.messages, self.errors = requests_w, msg_r, err_r
        return t_fork

    def _serve(self, requests: int, messages: int) -> None:
        """The run process's loop: take each problem it is sent (setting its preset up if asked: "ready"), execute
        each run, send its row; return at EOF, or after the first row if ``once``."""
        phase = lambda name, data: send(messages, ("phase", name, data))
        while True:
            message = receive(requests)
            if message is None:
                return
            if message[0] == "problem":
                _, data, preset = message
                self.problem = self.planner = None  # the last problem's planner goes before the next is set up
                self.problem = pickle.loads(data)
                if preset is not None:
                    self.planner, why = shared_setup(preset, self.problem)
                    send(messages, ("ready", why))
                continue
            spec: RunSpec = message[1]
            job = job_of(spec, self.problem)
            row = (spec.task.run(job, phase) if spec.task is not None
                   else execute(job, spec.config, phase=phase, planner=self.planner))
            sys.stdout.flush()
            sys.stderr.flush()
            send(messages, ("row", row, time.perf_counter()))
            if self.once:
                return

    def run(self, problem: bytes | None, job: Any, spec: RunSpec, proto_in: int, close: Sequence[int],
            share: bool = False) -> Row:
        """One run of ``job`` in this process, forked first if it is not running, and watched (limits, crash): its
        row, with process_s and process_runs_before. ``problem``: the job's problem, pickled (sent if the process does
        not hold it; with ``share``, the process then sets the job's preset up on it for all its runs on it).
        ``proto_in``: the forking process's request pipe (EOF: the caller went away, so end the run and exit);
        ``close``: the descriptors a forked process must not keep (proto_in among them)."""
        t_begin = time.perf_counter()
        fresh = self.pid is None
        if fresh:
            t_begin = self._start(spec, close)
        requests: list[tuple] = []
        asked = spec.token != self.token
        if asked:
            requests.append(("problem", problem, spec.preset if share else None))
            self.token, self.share_why = spec.token, "not asked"  # (if asked, the process's answer follows)
        requests.append(("run", replace(spec, problem=None)))
        try:
            for request in requests:
                send(self.requests, request)
        except OSError:
            if not fresh:  # it died between two runs: this run gets a fresh one
                self.close()
                return self.run(problem, job, spec, proto_in, close, share)
            # (a fresh one already gone: its watch sees the EOF and makes the CRASH row)
        before, self.served = self.served, self.served + 1
        watch = _Watch(job, spec.config, self.pid, t_begin, spec.task, fresh)
        open_fds = [self.messages, self.errors, proto_in]
        ended = False
        while not (watch.result is not None and not self.once):  # (once: it exits after the row; wait for that)
            timeout = watch.deadline - time.perf_counter()
            if timeout <= 0:
                watch.kill()
                ended = True
                break
            ready = select.select(open_fds, [], [], timeout)[0]
            if proto_in in ready:  # the caller went away (EOF) or asks us to close: end the run and exit
                watch.kill()
                os._exit(0)
            if self.errors in ready:
                data = os.read(self.errors, 65536)
                if data:
                    watch.output(data)
                else:
                    open_fds.remove(self.errors)
            if self.messages in ready:
                data = os.read(self.messages, 1 << 20)
                self.buffer += data
                for message in frames(self.buffer):
                    watch.message(message)
                if not data:
                    ended = True
                    break
        while self.errors in open_fds and select.select([self.errors], [], [], 0.05 if ended else 0.0)[0]:
            data = os.read(self.errors, 65536)
            if not data:
                break
            watch.output(data)
        if asked and share:
            self.share_why = watch.ready
        if ended or self.once:
            watch.reap()
            self._forget()
        row = watch.row()
        row["process_runs_before"] = before
        return row

    def _forget(self) -> None:
        """The process is gone: close its pipes; the next one starts from the inherited state again."""
        for fd in self.fds():
            os.close(fd)
        self.pid = None
        self.planner, self.problem, self.token = self._inherited

    def end(self) -> int | None:
        """Kill the process (if running) without reaping it; its pid, for the caller to reap."""
        pid = self.pid
        if pid is not None:
            self._forget()
            _kill(pid)
        return pid

    def close(self) -> None:
        """End the process (if running) and reap it."""
        pid = self.end()
        if pid is not None:
            os.waitpid(pid, 0)


def _kill(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


class _Watch:
    """The forking process's record of one run in its process: phase, deadline, messages, exit status -> the row.
    ``t_begin``: the fork (``fresh``: the process was forked for this run) or the moment the run was sent."""

    def __init__(self, job: Any, config: SuiteConfig, pid: int, t_begin: float, task: Task | None = None,
                 fresh: bool = True) -> None:
        self.job, self.config, self.pid, self.t_fork, self.task, self.fresh = job, config, pid, t_begin, task, fresh
        self.phase = "setup"
        self.deadline = t_begin + config.setup_timeout_s
        self.phase_began = t_begin
        self.t_started: float | None = None
        self.t_end: float | None = None
        self.t_gone: float | None = None
        self.t_reaped: float | None = None
        self.timing: dict[str, Any] = {}
        self.result: Row | None = None
        self.error = ""
        self.killed = False
        self.status: int | None = None
        self.tail = bytearray()
        self.ready: str | None = None

    def output(self, data: bytes) -> None:
        write_all(2, data)
        self.tail += data
        del self.tail[:-_TAIL_BYTES]

    def message(self, message: tuple) -> None:
        now = time.perf_counter()
        kind = message[0]
        if kind == "started":
            self.t_started = message[1]
        elif kind == "ready":  # the process's shared setup is done: the run's own setup (if any) starts now
            self.ready, self.phase_began = message[1], now
            self.deadline = now + self.config.setup_timeout_s
        elif kind == "phase":
            self.phase, self.phase_began = message[1], now
            self.timing.update(message[2])
            limit = self.config.solve_limit_s if self.phase == "solve" else self.config.evaluate_timeout_s
            self.deadline = now + limit
        elif kind == "row":
            self.result, self.t_end = message[1], message[2]
            self.deadline = now + 30.0  # it only has to exit now
        elif kind == "error":
            self.error = message[1]

    def kill(self) -> None:
        self.t_gone = time.perf_counter()
        self.killed = True
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.reap()

    def reap(self) -> None:
        if self.status is None:
            if self.t_gone is None:
                self.t_gone = time.perf_counter()
            self.status = os.waitpid(self.pid, 0)[1]
            self.t_reaped = time.perf_counter()

    def process_parts(self) -> tuple[float, float]:
        """(fork -> the process's first statement, the run's last statement -> reaped), s: the process costs on this
        run's way; 0 for a fork or an exit that happened for another run (a process that serves several)."""
        if not self.fresh:
            spawn = 0.0
        else:
            spawn = (self.t_started - self.t_fork) if self.t_started is not None else float("nan")
        if self.t_reaped is None:
            return spawn, 0.0
        end = self.t_end if self.t_end is not None else self.t_gone
        return spawn, self.t_reaped - end

    def row(self) -> Row:
        if self.result is not None:  # (if it then had to be killed on its way out, the result still stands)
            row = self.result
        else:
            timing = {k: v for k, v in self.timing.items() if k in ("setup_s", "time_s", "cpu_s", "checks")}
            if self.phase == "solve":
                timing["time_s"] = self.t_gone - self.phase_began  # solve ran this long before it was ended
            if self.killed:
                status, message = Status.TIMEOUT, self._timeout_message()
            elif self.error:
                status, message = Status.ABORT, self.error
            else:
                status, message = Status.CRASH, self._crash_message()
            row = failed_run(self.task, self.job, self.config, status, message, timing)
        spawn, exit_ = self.process_parts()
        row["process_s"] = spawn + exit_
        row["process_spawn_s"], row["process_exit_s"] = spawn, exit_  # kept in runs.jsonl only
        return row

    def _timeout_message(self) -> str:
        c = self.config
        if self.phase == "solve":
            return (f"killed after {self.t_gone - self.phase_began:.3g} s: solve exceeded budget {c.budget_s:g} s "
                    f"+ grace {c.grace:g} s")
        if self.phase == "setup":
            return f"killed: setup exceeded setup_timeout_s = {c.setup_timeout_s:g} s"
        return f"killed: harness evaluation (re-check, metrics, simplification) exceeded {c.evaluate_timeout_s:g} s"

    def _crash_message(self) -> str:
        status = self.status or 0
        if os.WIFSIGNALED(status):
            number = os.WTERMSIG(status)
            try:
                name = signal.Signals(number).name
            except ValueError:
                name = f"signal {number}"
            how = f"killed by {name} ({signal.strsignal(number) or number})"
        else:
            how = f"exited with status {os.WEXITSTATUS(status)} without a result"
        where = _fault_location(self.tail.decode("utf-8", "replace"))
        return f"worker process crashed in {self.phase}: {how}" + (f" at {where}" if where else "")


def _fault_location(text: str) -> str:
    """Where a faulthandler report says the process died: the innermost frame outside Python's standard library
    ('file:line in function'), with the innermost frame's function if that one is in the standard library; or ''."""
    import sysconfig

    stdlib = os.path.realpath(sysconfig.get_paths()["stdlib"]) + os.sep
    lines = text.splitlines()
    stack = []
    for i, line in enumerate(lines):
        if line.startswith("Fatal Python error"):
            for frame in lines[i + 1:]:
                frame = frame.strip()
                if frame.startswith("File "):
                    path, _, rest = frame[len("File "):].partition(", line ")
                    number, _, func = rest.partition(" in ")
                    stack.append((path.strip('"'), number, func))
                elif stack and not frame:
                    break
            break
    if not stack:
        return ""
    inner = stack[0]
    own = next((f for f in stack if not os.path.realpath(f[0]).startswith(stdlib)), inner)
    where = f"{own[0]}:{own[1]} in {own[2]}"
    return where if own is inner else f"{where} (inside {inner[2]} at {os.path.basename(inner[0])}:{inner[1]})"


# ----------------------------------------------------------------------------------------------- shared setups
_PROBE_SEED = 271828


def draws_ompl_seeds(action: Callable[[], T]) -> tuple[T, bool]:
    """``action()``, and whether it drew from OMPL's seed generator (made an RNG), in any process: RNG.setSeed restarts
    the generator's sequence even after seeds were drawn (ompl/util/src/RandomNumbers.cpp: sGen_.seed(seed)), so
    the first RNG made after the action starts the sequence exactly when the action made none."""
    from ompl import util as ou

    ou.RNG.setSeed(_PROBE_SEED)
    result = action()
    after = ou.RNG().uniform01()
    ou.RNG.setSeed(_PROBE_SEED)
    return result, after != ou.RNG().uniform01()


def _preset_key(preset: Preset) -> str:
    return hashlib.sha256(pickle.dumps(preset, protocol=pickle.HIGHEST_PROTOCOL)).hexdigest()


class _Holder:
    """A process forked from the server that has set one preset up on one problem and forks that group's runs
    (:func:`_holder_main`); the server talks to it through two pipes."""

    def __init__(self, pid: int, to_holder: int, from_holder: int) -> None:
        self.pid, self.to_holder, self.from_holder = pid, to_holder, from_holder

    def fds(self) -> tuple[int, int]:
        return self.to_holder, self.from_holder

    def run(self, spec: RunSpec, proto_in: int) -> Row | None:
        """The row of one run forked from this holder; None if the holder died or stopped answering. Exits the
        server (the caller went away) if proto_in becomes readable meanwhile."""
        c = spec.config
        try:
            send(self.to_holder, ("run", replace(spec, problem=None)))
        except OSError:
            return None
        ready = select.select([self.from_holder, proto_in], [], [],
                              c.setup_timeout_s + c.solve_limit_s + c.evaluate_timeout_s + 60.0)[0]
        if proto_in in ready:  # EOF or close from the caller: the holder's run dies with it (PR_SET_PDEATHSIG)
            os._exit(0)
        reply = receive(self.from_holder) if ready else None
        return reply[1] if isinstance(reply, tuple) and reply[0] == "row" else None

    def end(self) -> int:
        """Kill the holder without reaping it; its pid, for the caller to reap."""
        for fd in self.fds():
            try:
                os.close(fd)  # EOF: the holder exits
            except OSError:
                pass
        _kill(self.pid)
        return self.pid

    def close(self) -> None:
        """Kill the holder and reap it."""
        os.waitpid(self.end(), 0)


DRAWS_RNG = "draws from OMPL's RNG"


def shared_setup(preset: Preset, problem: Any) -> tuple[tuple[Any, float, str] | None, str]:
    """The preset set up on the problem for a group of runs to share, timed (setup_s), or (None, why not): "setup
    failed", or "draws from OMPL's RNG" (the runs could then not be seeded as each in a fresh process). Call before
    the group's first run is seeded."""
    planner, drew = draws_ompl_seeds(lambda: set_up(preset, problem))
    if planner[0] is None:
        return None, "setup failed"
    if drew:
        return None, DRAWS_RNG
    return planner, ""


def _holder_main(job: Job, spec: RunSpec, requests: int, replies: int) -> None:
    """A holder's life (``process_per = "run"``): set the preset up (:func:`shared_setup`), tell the server whether
    runs can be forked from here, then fork one process per requested run from the set-up state until EOF."""
    _set_pdeathsig()
    sys.path.extend(p for p in spec.sys_path if p not in sys.path)
    planner, why = shared_setup(job.preset, job.problem)
    if planner is None:
        send(replies, ("ready", why))
        return
    gc.collect()
    gc.freeze()  # as the server does: the set-up state is then not traversed (and copied) by a run's collections
    send(replies, ("ready", ""))
    runner = _RunProcess(True, planner, job.problem, spec.token)  # each run forked from this set-up state
    while True:
        message = receive(requests)
        if message is None or message[0] != "run":
            runner.close()
            return
        run_spec: RunSpec = message[1]
        row = runner.run(None, job_of(run_spec, job.problem), run_spec, requests, (requests, replies))
        send(replies, ("row", row))


class SharedSetups:
    """The worker server's processes and shared setups. A preset's setup is done once per problem where it can be,
    for all the preset's runs on that problem (setup_s is then that one setup's, in every row).

    ``process_per = "preset"`` (default): each preset's runs run one after another in one process forked from the
    server, on every problem; it sets the preset up on each problem before that problem's first run. A run that
    crashes or is killed ends the process, and the next run gets a fresh one (which sets up again).
    ``process_per = "run"`` (and every task): every run in a fresh process, forked from a *holder* (a process that
    did the problem's shared setup: holders are closed when the next problem comes, the jobs being problem-major)
    or, unshared, from the server.

    A setup that fails, crashes or exceeds setup_timeout_s makes its (problem, preset) unshared (setup in every run,
    which reports the failure in its row). So does a preset whose setup draws from OMPL's RNG (every OMPL preset:
    SpaceInformation.setup samples states), on every problem: its runs could not then be seeded each as in a
    fresh process. Rows say which way they ran (``setup_shared``, ``process_runs_before``)."""

    def __init__(self, proto_in: int, proto_out: int) -> None:
        self.proto_in, self.proto_out = proto_in, proto_out
        self.holders: dict[tuple[str, str], _Holder] = {}
        self.processes: dict[str, _RunProcess] = {}  # preset key -> its process
        self.unshared: set[tuple[str, str]] = set()  # (problem token, preset key) whose setup failed
        self.draws_rng: set[str] = set()  # preset keys
        self.token: str | None = None
        self.ending: list[int] = []  # killed, reaped later: their teardown overlaps the next runs

    def _fds(self) -> tuple[int, ...]:
        """Every descriptor a process forked from the server must close."""
        return (self.proto_in, self.proto_out, *(fd for h in self.holders.values() for fd in h.fds()),
                *(fd for p in self.processes.values() for fd in p.fds()))

    def run(self, job: Job, spec: RunSpec, problem: Any, pickled: bytes) -> Row:
        """One run of ``job`` on ``problem`` (``pickled``), in its preset's process or in a process of its own."""
        preset = _preset_key(spec.preset)
        key = (spec.token, preset)
        if spec.token != self.token:
            self._end_holders()
            self.token = spec.token
        share = (spec.task is None and spec.config.share_setup and key not in self.unshared
                 and preset not in self.draws_rng)
        if spec.task is not None or spec.config.process_per == "run":
            return self._run_alone(job, spec, pickled, key, share)
        process = self.processes.setdefault(preset, _RunProcess(False))
        row = process.run(pickled, job, spec, self.proto_in, self._fds(), share=share)
        row["setup_shared"] = process.shared
        if share:
            self._learn(key, process.share_why)
        return row

    def _run_alone(self, job: Job, spec: RunSpec, pickled: bytes, key: tuple[str, str], share: bool) -> Row:
        """A run in a fresh process: forked from the problem's holder for the preset (started on first use), or
        from the server."""
        if share and key not in self.holders:
            holder, why = self._start(job, spec)
            if holder is not None:
                self.holders[key] = holder
            self._learn(key, why)
        holder = self.holders.get(key)
        if holder is not None:
            row = holder.run(spec, self.proto_in)
            if row is not None:
                row["setup_shared"] = True
                return row
            self.holders.pop(key).close()  # the holder itself failed: this group runs unshared from now on
            self.unshared.add(key)
        row = _RunProcess(True).run(pickled, job, spec, self.proto_in, self._fds())
        row["setup_shared"] = False
        return row

    def _learn(self, key: tuple[str, str], why: str | None) -> None:
        """Remember a shared setup that could not be shared (None: its process ended before it said)."""
        if why == DRAWS_RNG:
            self.draws_rng.add(key[1])
        elif why != "":
            self.unshared.add(key)

    def _start(self, job: Job, spec: RunSpec) -> tuple[_Holder | None, str | None]:
        """A holder set up for ``job``'s group, or (None, why not)."""
        requests_r, requests_w = os.pipe()
        replies_r, replies_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        server = os.getpid()
        pid = os.fork()
        if pid == 0:  # ------------------------------------------------------------- the holder
            try:
                for fd in (*self._fds(), requests_w, replies_r):
                    os.close(fd)
                if os.getppid() == server:
                    _holder_main(job, spec, requests_r, replies_w)
            except BaseException:  # noqa: BLE001 - the server sees EOF and runs the group unshared
                pass
            finally:
                os._exit(0)
        os.close(requests_r)
        os.close(replies_w)
        holder = _Holder(pid, requests_w, replies_r)
        ready = select.select([replies_r, self.proto_in], [], [], spec.config.setup_timeout_s)[0]
        if self.proto_in in ready:
            holder.close()
            os._exit(0)
        reply = receive(replies_r) if ready else None
        if not (isinstance(reply, tuple) and reply[0] == "ready" and reply[1] == ""):
            holder.close()
            return None, reply[1] if isinstance(reply, tuple) else None
        return holder, ""

    def _end_holders(self) -> None:
        """End every holder (their problem is done), reaped later; reap those ended before that have exited."""
        self.ending = [pid for pid in self.ending if os.waitpid(pid, os.WNOHANG)[0] == 0]
        self.ending += [holder.end() for holder in self.holders.values()]
        self.holders.clear()

    def close(self) -> None:
        """End every holder and process."""
        self._end_holders()
        for process in self.processes.values():
            process.close()
        self.processes.clear()
