"""The worker server's life: import the heavy modules (:data:`PRELOAD`), load the compiled kernels, freeze the heap,
then serve runs (:func:`server_main`) through :class:`~fluidbench.bench.worker.setups.SharedSetups`."""

from __future__ import annotations

import gc
import os
import pickle
import signal
import sys
import time
from typing import Any

from fluidbench.bench.framing import receive, send
from fluidbench.bench.worker.setups import SharedSetups
from fluidbench.bench.worker.spec import RunSpec, job_of

PRELOAD = (
    "numpy", "fcl", "ompl.base", "ompl.geometric", "ompl.util", "fluidbench.world.arm", "fluidbench.world.scene",
    "fluidbench.world.geometry", "fluidbench.world.problem", "fluidbench.world.exact_checker",
    "fluidbench.planning.contract", "fluidbench.planning.registry", "fluidbench.planning.ompl.space",
    "fluidbench.planning.ompl.planners", "fluidbench.planning.fluid", "fluidbench.bench.metrics",
    "fluidbench.bench.grading", "fluidbench.bench.harness",
)
"""Modules every worker server imports before it forks its first run."""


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
