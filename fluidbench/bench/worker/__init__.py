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

from fluidbench.bench.worker.server import PRELOAD, server_main
from fluidbench.bench.worker.setups import SharedSetups
from fluidbench.bench.worker.sharing import DRAWS_RNG, draws_ompl_seeds, shared_setup
from fluidbench.bench.worker.spec import RunSpec, Task, failed_run, job_of

__all__ = ["DRAWS_RNG", "PRELOAD", "RunSpec", "SharedSetups", "Task", "draws_ompl_seeds", "failed_run", "job_of",
           "server_main", "shared_setup"]
