"""Speed of the exact checker against FCL on the paper query: ``python -m fluidbench.studies.exact_speed [seeds]``.

Prints (all in this process, after a warm-up): the cost of one state check (inside the compiled segment loop, through
the Python entry point, and as OMPL's validity callback with either checker), the cost of a motion check with the
compiled ExactMotionValidator vs OMPL's DiscreteMotionValidator calling the exact state callback, and the median over
seeds 1..N of og.RRTConnect's solve time (OmplPlanner.solve, s) and checks per solve, fcl vs exact, at 0.01 rad and
at OMPL's default resolution.
"""

from __future__ import annotations

import math
import statistics
import sys
import time

import numpy as np

from fluidbench.planning.ompl.planners import OmplPlanner
from fluidbench.planning.ompl.space import array_to_state, make_space_information
from fluidbench.planning.registry import PROJECT_ROOT
from fluidbench.world.exact_checker import ExactChecker
from fluidbench.world.problem import load_problem

PAPER = PROJECT_ROOT / "problems" / "paper_walls.toml"


def _per_call_ns(fn, args: list, repeat: int = 5) -> float:
    """Best-of-``repeat`` time per call of fn(*a) over the list of argument tuples, ns."""
    best = math.inf
    for _ in range(repeat):
        began = time.perf_counter()
        for a in args:
            fn(*a)
        best = min(best, time.perf_counter() - began)
    return best / len(args) * 1e9


def main(seeds: int = 30) -> None:
    """Print the measurements described in the module doc."""
    problem = load_problem(PAPER)
    query = problem.query("paper")
    rng = np.random.default_rng(1)
    Q = rng.uniform(-math.pi, math.pi, (20_000, 3))
    exact = ExactChecker(problem)

    # one state: in the compiled loop (a long valid segment: straight down, swinging link 3 under the base)
    q1, q2 = (-math.pi / 2,) * 3, (-math.pi / 2, -math.pi / 2, -math.pi / 2 + 1.0)
    k = exact.segment(q1, q2, 1e-6, 1, exact.world)
    began = time.perf_counter()
    exact.segment(q1, q2, 1e-6, 1, exact.world)
    print(f"exact state check in the compiled loop: {(time.perf_counter() - began) / k * 1e9:.0f} ns ({k} states)")
    states = [(tuple(q),) for q in Q.tolist()]
    print(f"exact state check via its Python entry point: "
          f"{_per_call_ns(lambda q: exact.free(q, exact.world), states):.0f} ns")
    for checker in ("fcl", "exact"):
        si = make_space_information(problem, checker=checker)
        ompl_states = [(array_to_state(si, q),) for q in Q[:5000]]
        print(f"si.isValid (OMPL -> Python callback), {checker}: {_per_call_ns(si.isValid, ompl_states):.0f} ns")

    # one motion: compiled validator vs OMPL's validator calling the exact state callback
    pairs = rng.uniform(-math.pi, math.pi, (2000, 2, 3)) * 0.3 + np.array([-math.pi / 2] * 3)
    for compiled in (True, False):
        si = make_space_information(problem, checker="exact", compiled_motions=compiled)
        motions = [(array_to_state(si, a), array_to_state(si, b)) for a, b in pairs]
        problem.scene.reset_checks()
        for m in motions:
            si.checkMotion(*m)
        per_motion = problem.scene.checks / len(motions)
        ns = _per_call_ns(si.checkMotion, motions, repeat=3)
        label = "ExactMotionValidator" if compiled else "DiscreteMotionValidator + exact callback"
        print(f"checkMotion, {label}: {ns / 1e3:.1f} us a motion, {per_motion:.1f} states, "
              f"{ns / per_motion:.0f} ns a state")

    for resolution in (None, "ompl"):
        for checker in ("fcl", "exact"):
            planner = OmplPlanner("og.RRTConnect", checker=checker, resolution_rad=resolution)
            planner.setup(problem)
            planner.solve(query, 10.0, 1)  # warm-up
            times, checks = [], []
            for seed in range(1, seeds + 1):
                problem.scene.reset_checks()
                began = time.perf_counter()
                result = planner.solve(query, 10.0, seed)
                times.append(time.perf_counter() - began)
                checks.append(problem.scene.checks)
                assert result.path is not None
            print(f"RRTConnect paper, {checker:5s} at {planner.resolution_rad:.4f} rad: median "
                  f"{statistics.median(times) * 1e3:.2f} ms, {statistics.median(checks):.0f} checks "
                  f"({len(times)} seeds)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
