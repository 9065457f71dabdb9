"""The worker server's processes and shared setups (:class:`SharedSetups`): a preset set up once per problem for
all its runs there where that cannot change a row (:mod:`~fluidbench.bench.worker.sharing`), in the preset's process
or in a *holder* that forks the runs (:class:`_Holder`)."""

from __future__ import annotations

import gc
import hashlib
import os
import pickle
import select
import sys
from dataclasses import replace
from typing import Any

from fluidbench.bench.framing import receive, send
from fluidbench.bench.jobs import Job, Row
from fluidbench.bench.worker.process import _kill, _RunProcess, _set_pdeathsig
from fluidbench.bench.worker.sharing import DRAWS_RNG, shared_setup
from fluidbench.bench.worker.spec import RunSpec, job_of
from fluidbench.planning.registry import Preset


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
