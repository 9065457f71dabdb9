"""The worker server: the process that forks every run (started by :class:`fluidbench.bench.executor.WorkerServer`).

Isolation (docs/design.md). A *worker server* is a Python process started with ``subprocess.Popen`` (so it can be started
from anywhere, including a daemonic Dask worker, where multiprocessing may not have children) with BLAS, OpenMP and
numba pinned to one thread and PYTHONHASHSEED fixed, set in its environment before anything is imported. It imports
the heavy modules once (numpy, FCL, OMPL, every fluidbench module) and loads the fluid planner's compiled numba kernels,
without ever touching OMPL's random number generator, then freezes its heap (``gc.freeze``) and waits for requests.
Each run is an ``os.fork()`` of that server: the run's process seeds OMPL (``RNG.setSeed(seed)``; OMPL can be seeded
reproducibly only before its first use in a process), builds the preset's planner, sets it up (setup_s, timed in
the run's process), solves (time_s) and grades the path (recheck_s, metrics, simplify_s), sends its row back through
a pipe and exits. Where a preset's setup can be shared, the run is forked instead from a *holder* (a fork of the
server that set that preset up on that problem once: :class:`SharedSetups`), and skips the setup. The forking
process watches it:

- an exception in setup or solve becomes an ABORT row with its text (caught inside the run, by the harness);
- a process that dies (segfault, abort, ``os._exit``) becomes a CRASH row naming the signal or exit status and,
  from ``faulthandler``'s report on the run's stderr, the Python line it died on;
- a solve still running at budget_s + grace (SuiteConfig.grace_s, default max(2 s, budget)) is killed (SIGKILL) and
  becomes a TIMEOUT row; so are a setup and a grading stage that exceed setup_timeout_s / evaluate_timeout_s.

``process_s`` = the run's process cost, kept out of every other column: from ``fork()`` to the run's first
statement plus from its last statement (row sent) to ``waitpid`` returning. The server's start (imports, kernel
load: ~1 s) is paid once per worker, not per run.

The run's stdout and stderr go through the server to the caller's stderr. A server that dies itself (or stops
answering) yields a CRASH row for the run it was serving and is restarted for the next. A server exits when its
caller goes away (EOF on its request pipe: it kills a run in progress first); a run's process dies with its
server (PR_SET_PDEATHSIG on Linux).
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
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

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
    problems: dict[str, Any] = {}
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
                problems[spec.token] = pickle.loads(spec.problem)
            job = job_of(spec, problems[spec.token])
        except Exception as error:  # noqa: BLE001
            send(proto_out, ("error", f"worker server cannot read the run: {type(error).__name__}: {error}"))
            continue
        send(proto_out, ("row", setups.run(job, spec)))


def _fork_run(job: Job, spec: RunSpec, proto_in: int, proto_out: int,
              planner: tuple[Any, float, str] | None = None) -> Row:
    """Fork one run, watch it (limits, crash), return its row with process_s. ``planner``: (planner, setup_s, "")
    set up before the fork (the run then only solves and is graded); None: the run sets its planner up itself."""
    config = spec.config
    msg_r, msg_w = os.pipe()
    err_r, err_w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    server = os.getpid()
    t_fork = time.perf_counter()
    pid = os.fork()
    if pid == 0:  # ------------------------------------------------------------- the run's own process
        code = 0
        try:
            started = time.perf_counter()
            for fd in (proto_in, proto_out, msg_r, err_r):
                os.close(fd)
            os.dup2(err_w, 1)
            os.dup2(err_w, 2)
            os.close(err_w)
            _set_pdeathsig()
            if os.getppid() != server:  # the server died before PR_SET_PDEATHSIG took effect
                os._exit(1)
            send(msg_w, ("started", started))
            import faulthandler

            faulthandler.enable(all_threads=False)
            sys.path.extend(p for p in spec.sys_path if p not in sys.path)
            phase = lambda name, data: send(msg_w, ("phase", name, data))  # noqa: E731
            row = (spec.task.run(job, phase) if spec.task is not None
                   else execute(job, config, phase=phase, planner=planner))
            sys.stdout.flush()
            sys.stderr.flush()
            send(msg_w, ("row", row, time.perf_counter()))
        except BaseException as error:  # noqa: BLE001 - reported as an ABORT row
            try:
                text = "".join(traceback.format_exception_only(type(error), error)).strip()
                send(msg_w, ("error", f"harness error in the run's process: {text}"))
            except BaseException:  # noqa: BLE001
                pass
            code = 70
        finally:
            os._exit(code)
    # ------------------------------------------------------------------------------ the server watches it
    os.close(msg_w)
    os.close(err_w)
    watch = _Watch(job, config, pid, t_fork, spec.task)
    buffer = bytearray()
    open_fds = [msg_r, err_r, proto_in]
    try:
        while msg_r in open_fds:
            timeout = watch.deadline - time.perf_counter()
            if timeout <= 0:
                watch.kill()
                break
            ready = select.select(open_fds, [], [], timeout)[0]
            if proto_in in ready:  # the caller went away (EOF) or asks us to close: end the run and exit
                watch.kill()
                os._exit(0)
            if err_r in ready:
                data = os.read(err_r, 65536)
                if data:
                    watch.output(data)
                else:
                    open_fds.remove(err_r)
            if msg_r in ready:
                data = os.read(msg_r, 1 << 20)
                if not data:
                    open_fds.remove(msg_r)
                buffer += data
                for message in frames(buffer):
                    watch.message(message)
        watch.reap()
        while err_r in open_fds and select.select([err_r], [], [], 0.05)[0]:
            data = os.read(err_r, 65536)
            if not data:
                break
            watch.output(data)
    finally:
        os.close(msg_r)
        os.close(err_r)
    return watch.row()


class _Watch:
    """The server's record of one run's process: phase, deadline, messages, exit status -> the row."""

    def __init__(self, job: Any, config: SuiteConfig, pid: int, t_fork: float, task: Task | None = None) -> None:
        self.job, self.config, self.pid, self.t_fork, self.task = job, config, pid, t_fork, task
        self.phase = "setup"
        self.deadline = t_fork + config.setup_timeout_s
        self.phase_began = t_fork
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

    def output(self, data: bytes) -> None:
        write_all(2, data)
        self.tail += data
        del self.tail[:-_TAIL_BYTES]

    def message(self, message: tuple) -> None:
        now = time.perf_counter()
        kind = message[0]
        if kind == "started":
            self.t_started = message[1]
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
        """(fork -> the run's first statement, its last statement -> reaped), s."""
        spawn = (self.t_started - self.t_fork) if self.t_started is not None else float("nan")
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
def ompl_rng_unused() -> bool:
    """True if nothing in this process has drawn a seed from OMPL's seed generator yet, so that a process forked from
    it can still seed OMPL reproducibly: RNG.setSeed only takes effect before the first seed is drawn
    (ompl/util/src/RandomNumbers.cpp), which getSeed() then shows."""
    from ompl import util as ou

    probe = ou.RNG.getSeed() % 2_147_483_646 + 1  # != the current seed
    ou.RNG.setSeed(probe)
    return ou.RNG.getSeed() == probe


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

    def close(self) -> None:
        for fd in self.fds():
            try:
                os.close(fd)  # EOF: the holder exits
            except OSError:
                pass
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        os.waitpid(self.pid, 0)


def _holder_main(job: Job, spec: RunSpec, requests: int, replies: int) -> None:
    """A holder's life: set the preset up (timed: setup_s), tell the server whether runs can be forked from here
    (set up, and OMPL's RNG still unseeded), then fork one run per request with the set-up planner until EOF."""
    _set_pdeathsig()
    sys.path.extend(p for p in spec.sys_path if p not in sys.path)
    planner = set_up(job.preset, job.problem)
    if planner[0] is None:
        send(replies, ("ready", "setup failed"))
        return
    if not ompl_rng_unused():
        send(replies, ("ready", "draws from OMPL's RNG"))
        return
    gc.collect()
    gc.freeze()  # as the server does: the set-up state is then not traversed (and copied) by a run's collections
    send(replies, ("ready", ""))
    while True:
        message = receive(requests)
        if message is None or message[0] != "run":
            return
        run_spec: RunSpec = message[1]
        row = _fork_run(job_of(run_spec, job.problem), run_spec, requests, replies, planner=planner)
        send(replies, ("row", row))


class SharedSetups:
    """The worker server's set-up planners: runs of one (problem, preset) are forked from one holder process that
    did the preset's setup once, so setup_s is paid once per problem and preset, and every run is still a fresh
    process (its own OMPL seed, crash and time limits as before). Holders live while their problem is being run (the
    jobs are problem-major) and are closed when the next problem comes. A setup that fails, crashes or exceeds
    setup_timeout_s makes its group run the old way (setup in every run's own process, which reports the failure in
    its row). So does a preset whose setup draws from OMPL's RNG (every OMPL preset: SpaceInformation.setup samples
    states), on every problem: a process forked after that could not be seeded per run. Rows say which way they
    ran (``setup_shared``)."""

    def __init__(self, proto_in: int, proto_out: int) -> None:
        self.proto_in, self.proto_out = proto_in, proto_out
        self.holders: dict[tuple[str, str], _Holder] = {}
        self.unshared: set[tuple[str, str]] = set()  # (problem token, preset key) whose setup failed
        self.draws_rng: set[str] = set()  # preset keys
        self.token: str | None = None

    def run(self, job: Job, spec: RunSpec) -> Row:
        """One run of ``job``: forked from its group's holder (started on first use) or, unshared, on its own."""
        preset = _preset_key(spec.preset)
        key = (spec.token, preset)
        if spec.task is None and spec.config.share_setup and key not in self.unshared and preset not in self.draws_rng:
            if spec.token != self.token:
                self.close()
                self.token = spec.token
            if key not in self.holders:
                holder, why = self._start(job, spec)
                if holder is not None:
                    self.holders[key] = holder
                elif why == "draws from OMPL's RNG":
                    self.draws_rng.add(preset)
                else:
                    self.unshared.add(key)
            holder = self.holders.get(key)
            if holder is not None:
                row = holder.run(spec, self.proto_in)
                if row is not None:
                    row["setup_shared"] = True
                    return row
                self.holders.pop(key).close()  # the holder itself failed: this group runs unshared from now on
                self.unshared.add(key)
        row = _fork_run(job, spec, self.proto_in, self.proto_out)
        row["setup_shared"] = False
        return row

    def _start(self, job: Job, spec: RunSpec) -> tuple[_Holder | None, str]:
        """A holder set up for ``job``'s group, or (None, why not)."""
        requests_r, requests_w = os.pipe()
        replies_r, replies_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        server = os.getpid()
        pid = os.fork()
        if pid == 0:  # ------------------------------------------------------------- the holder
            try:
                for fd in (self.proto_in, self.proto_out, requests_w, replies_r,
                           *(fd for h in self.holders.values() for fd in h.fds())):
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
            return None, reply[1] if isinstance(reply, tuple) else "no answer within setup_timeout_s"
        return holder, ""

    def close(self) -> None:
        """End every holder (their problem is done)."""
        for holder in self.holders.values():
            holder.close()
        self.holders.clear()
