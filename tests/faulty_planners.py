"""Deliberately faulty planners for the harness's isolation tests (used by presets written to tmp dirs as
``impl = "tests.faulty_planners:Class"``). Each follows the Planner contract except for its one fault."""

from __future__ import annotations

import ctypes
import os
import sys
import time

import numpy as np

from fluidbench.planning.contract import PlanResult, Status


class _Base:
    """Straight line from start to goal (valid on free space) unless a subclass misbehaves."""

    def __init__(self, name: str, params: dict) -> None:
        self.name = name
        self.params = params
        self.problem = None

    @classmethod
    def from_params(cls, name: str, params: dict):
        unknown = sorted(set(params) - {"note"})
        if unknown:
            raise ValueError(f"unknown param {unknown[0]!r}")
        return cls(name, params)

    def setup(self, problem) -> None:
        self.problem = problem

    def solve(self, query, budget_s: float, seed: int) -> PlanResult:
        path = np.vstack([query.start, query.goal])
        return PlanResult(Status.EXACT_SOLUTION, path, first_solution_s=0.0, info={"seed": float(seed)})


class Straight(_Base):
    """Not faulty: the straight line."""


class RaisesInSolve(_Base):
    def solve(self, query, budget_s, seed):
        raise RuntimeError("deliberate failure in solve")


class RaisesInSetup(_Base):
    def setup(self, problem):
        raise ValueError("deliberate failure in setup")


class Aborts(_Base):
    def solve(self, query, budget_s, seed):
        os.abort()


class Segfaults(_Base):
    def solve(self, query, budget_s, seed):
        ctypes.string_at(0)  # reads address 0: SIGSEGV
        return super().solve(query, budget_s, seed)


class ExitsQuietly(_Base):
    def solve(self, query, budget_s, seed):
        os._exit(0)


class SleepsForever(_Base):
    def solve(self, query, budget_s, seed):
        while True:
            time.sleep(0.05)


class SpinsIgnoringSignals(_Base):
    """A busy loop that holds the GIL and ignores SIGTERM/SIGINT: only SIGKILL ends it."""

    def solve(self, query, budget_s, seed):
        import signal

        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        x = 0
        while True:
            x += 1


class Noisy(_Base):
    """Prints to stdout and stderr (must not disturb the harness), then solves."""

    def solve(self, query, budget_s, seed):
        print("noise on stdout " * 100)
        print("noise on stderr", file=sys.stderr)
        sys.stdout.flush()
        os.write(1, b"\x00\x00\x00\x00\x00\x00\x00\x10 raw bytes on fd 1\n")
        return super().solve(query, budget_s, seed)


class WrongReturn(_Base):
    def solve(self, query, budget_s, seed):
        return "not a PlanResult"


class HangsInSetup(_Base):
    def setup(self, problem):
        while True:
            time.sleep(0.05)


# --- wrong paths claimed as EXACT_SOLUTION: the harness must grade them invalid (tests/bench/test_grading.py) ---------
class WrongStart(_Base):
    """Starts 1e-3 rad off the query's start on the last joint."""

    def solve(self, query, budget_s, seed):
        start = np.array(query.start, dtype=float)
        start[-1] += 1e-3
        return PlanResult(Status.EXACT_SOLUTION, np.vstack([start, query.goal]), first_solution_s=0.0)


class StopsShort(_Base):
    """Stops halfway along the straight line."""

    def solve(self, query, budget_s, seed):
        path = np.vstack([query.start, 0.5 * (query.start + query.goal)])
        return PlanResult(Status.EXACT_SOLUTION, path, first_solution_s=0.0)


class NanWaypoint(_Base):
    """The straight line with a NaN in its middle waypoint."""

    def solve(self, query, budget_s, seed):
        middle = 0.5 * (query.start + query.goal)
        middle[0] = np.nan
        return PlanResult(Status.EXACT_SOLUTION, np.vstack([query.start, middle, query.goal]), first_solution_s=0.0)


class LeavesBounds(_Base):
    """Swings the last joint 0.1 rad below its lower bound on the way to the goal."""

    def solve(self, query, budget_s, seed):
        low = np.array(query.start, dtype=float)
        low[-1] = self.problem.bounds.lower[-1] - 0.1
        return PlanResult(Status.EXACT_SOLUTION, np.vstack([query.start, low, query.goal]), first_solution_s=0.0)


class CountsChecks(_Base):
    """Calls the validity checker CHECKS times in solve (and once in setup, which must not count)."""

    CHECKS = 7

    def setup(self, problem):
        super().setup(problem)
        problem.scene.is_valid(np.asarray(problem.queries[0].start))

    def solve(self, query, budget_s, seed):
        for _ in range(self.CHECKS):
            self.problem.scene.is_valid(query.start)
        return super().solve(query, budget_s, seed)


# --- what the harness records from a result (tests/bench/test_grading.py) ---------------------------------------------
class Reports(_Base):
    """The straight line after SPIN_S of CPU time and SLEEP_S of sleep, with info, progress and a first-solution
    time the harness must copy into the row (info deliberately unsorted and with a numpy integer)."""

    SPIN_S = 0.1
    SLEEP_S = 0.1

    def solve(self, query, budget_s, seed):
        began = time.process_time()
        while time.process_time() - began < self.SPIN_S:
            pass
        time.sleep(self.SLEEP_S)
        info = {"seed": seed, "models": 3, "field_evals": np.int64(12), "budget_s": budget_s}
        return PlanResult(Status.EXACT_SOLUTION, np.vstack([query.start, query.goal]), first_solution_s=0.05,
                          progress=[(0.01, 2.0), (0.02, 1.5)], info=info, message="reported")


class Approximate(_Base):
    """The straight line, honestly reported as an approximate solution (not graded)."""

    def solve(self, query, budget_s, seed):
        return PlanResult(Status.APPROXIMATE_SOLUTION, np.vstack([query.start, query.goal]), message="approximate")


class ExactWithoutPath(_Base):
    """Claims an exact solution but returns no path."""

    def solve(self, query, budget_s, seed):
        return PlanResult(Status.EXACT_SOLUTION, None)


class Detour(_Base):
    """start -> params["detour"] -> goal."""

    @classmethod
    def from_params(cls, name: str, params: dict):
        if set(params) != {"detour"}:
            raise ValueError("Detour takes exactly the param 'detour'")
        return cls(name, params)

    def solve(self, query, budget_s, seed):
        path = np.vstack([query.start, self.params["detour"], query.goal])
        return PlanResult(Status.EXACT_SOLUTION, path, first_solution_s=0.0)


class IntegerPath(_Base):
    """The straight line as a list of Python ints (the query's start and goal must be whole radians)."""

    def solve(self, query, budget_s, seed):
        path = [[int(x) for x in query.start], [int(x) for x in query.goal]]
        return PlanResult(Status.EXACT_SOLUTION, path, first_solution_s=0.0)


# --- shared setups (tests/bench/test_executor.py) ------------------------------------------------------------------
class LogsProcesses(_Base):
    """The straight line; appends "setup PID" / "solve PID" to the file params["note"] names."""

    def _log(self, what: str) -> None:
        with open(self.params["note"], "a", encoding="utf-8") as log:
            log.write(f"{what} {os.getpid()}\n")

    def setup(self, problem):
        super().setup(problem)
        self._log("setup")

    def solve(self, query, budget_s, seed):
        self._log("solve")
        return super().solve(query, budget_s, seed)


class DrawsOmplRngInSetup(_Base):
    """Draws from OMPL's RNG in setup (a process forked after it could not be seeded any more), appends "setup PID"
    to the file params["note"] if given, and reports the solve's first draw in info["draw"]."""

    def setup(self, problem):
        from ompl import util as ou

        super().setup(problem)
        ou.RNG().uniform01()
        if "note" in self.params:
            with open(self.params["note"], "a", encoding="utf-8") as log:
                log.write(f"setup {os.getpid()}\n")

    def solve(self, query, budget_s, seed):
        from ompl import util as ou

        result = super().solve(query, budget_s, seed)
        return PlanResult(result.status, result.path, 0.0, info={"draw": ou.RNG().uniform01()})


# --- reactive planners that fail in the middle of a closed-loop episode (tests/bench/test_episodes.py) -----------------
from fluidbench.planning.fluid import FluidPlanner  # noqa: E402


class _FaultsMidEpisode(FluidPlanner):
    """The fluid planner, until its ``after``-th field evaluation of the episode."""

    after = 5

    def setup(self, problem):
        super().setup(problem)
        self.calls = 0

    def direction(self, q, goal, origin=None):
        self.calls += 1
        if self.calls > self.after:
            self.fault()
        return super().direction(q, goal, origin)


class SegfaultsMidEpisode(_FaultsMidEpisode):
    def fault(self):
        ctypes.string_at(0)  # reads address 0: SIGSEGV


class HangsMidEpisode(_FaultsMidEpisode):
    def fault(self):
        while True:
            time.sleep(0.05)


class FaultsOnSeeds(_Base):
    """The straight line (its process id in info["pid"]), except: segfaults in the run seeded 2 and spins past any
    budget in the run seeded 4 (runs of one group: a crash and a kill in the middle of it)."""

    def solve(self, query, budget_s, seed):
        if seed == 2:
            ctypes.string_at(0)
        while seed == 4:
            time.sleep(0.05)
        result = super().solve(query, budget_s, seed)
        result.info["pid"] = float(os.getpid())
        return result


class ReportsCpus(_Base):
    """The CPUs its process may run on, as a JSON list in the message (an INFEASIBLE result)."""

    def solve(self, query, budget_s, seed):
        import json

        return PlanResult(Status.INFEASIBLE, message=json.dumps(sorted(os.sched_getaffinity(0))))
