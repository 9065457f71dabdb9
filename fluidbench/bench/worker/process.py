"""A process forked to execute runs (:class:`_RunProcess`) and the forking process's record of one run in it
(:class:`_Watch`: phase, deadline, messages, exit status -> the row, CRASH and TIMEOUT rows included)."""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import time
import traceback
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

from fluidbench.bench.framing import frames, receive, send, write_all
from fluidbench.bench.harness import execute
from fluidbench.bench.jobs import Row, SuiteConfig
from fluidbench.bench.worker.sharing import shared_setup
from fluidbench.bench.worker.spec import RunSpec, Task, failed_run, job_of
from fluidbench.planning.contract import Status

_TAIL_BYTES = 8192


def _set_pdeathsig() -> None:
    """Linux: this process gets SIGKILL when its parent dies."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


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
