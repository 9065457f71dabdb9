"""The floor of an OMPL preset's solve: what of its time is the C++ -> Python crossing of its checks and what is a
fixed cost per query (``fluidbench bench`` prints it beside the ratios; docs/profile.md).

With the exact checker an OMPL planner checks states through the Python validity callback (one crossing per state:
its samples and the ends of its motions) and motions through :class:`~fluidbench.planning.ompl.space.
ExactMotionValidator` (one crossing per motion; the states inside it are checked in compiled code). The OMPL 2
bindings take a validity checker only as a Python callable or a Python subclass of ``ob.StateValidityChecker``
(``SpaceInformation.setStateValidityChecker``), so every check crosses into Python: there is no way to hand OMPL a
compiled checker. This module measures, in this process and warm:

- ``state_crossing_ns``: one state checked by OMPL's DiscreteMotionValidator through the exact callback (a long free
  motion, per state) minus the same state checked inside the compiled segment loop (``compiled_state_ns``);
- ``motion_crossing_ns``: one ExactMotionValidator call on a one-state motion minus its compiled check;
- per solve of the preset on the query (median over seeds): ``state_callbacks`` and ``motion_callbacks`` (the
  motion validator wrapped to count its calls and the states inside them; the other states checked are the
  callback's), the time they cost in crossings (``crossings_us``), and ``hop_us``: the solve of a
  trivial query (the start and a point 0.05 rad away) by the same planner, OMPL's and the harness's fixed cost per
  query; ``floor_us`` = the median solve - crossings_us (what a compiled checker would leave) and ``core_us`` =
  floor_us - hop_us (the planning itself).
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from fluidbench.planning.ompl import space
from fluidbench.planning.registry import Preset
from fluidbench.world.exact_checker import ExactChecker
from fluidbench.world.problem import Problem, Query

HOP_RAD = 0.05
REPEAT = 5


def _best_ns(call: Callable[[], Any], count: int, repeat: int = REPEAT) -> float:
    """Best-of-repeat time of one call, ns (call repeated `count` times per measurement)."""
    best = math.inf
    for _ in range(repeat):
        began = time.perf_counter()
        for _ in range(count):
            call()
        best = min(best, time.perf_counter() - began)
    return best / count * 1e9


def crossing_costs(problem: Problem, query: Query) -> dict[str, float]:
    """compiled_state_ns, state_crossing_ns and motion_crossing_ns (module doc) on a free motion from the start."""
    exact = ExactChecker(problem)
    start = np.asarray(query.start, float)
    end = start.copy()
    end[-1] += 0.5  # the last link swings by 0.5 rad: free on the paper's walls and kept short elsewhere
    fine = 1e-4  # rad: a long segment, so per-state times dominate
    a, b = exact.state(start.tolist()), exact.state(end.tolist())
    states = exact.segment(a, b, fine, 1, exact.world)
    if states <= 0:
        raise ValueError("crossing_costs: the probe motion collides; give a query whose last link can swing freely")
    compiled = _best_ns(lambda: exact.segment(a, b, fine, 1, exact.world), 20) / states
    si = space.make_space_information(problem, fine, checker="exact", compiled_motions=False)
    s1, s2 = space.array_to_state(si, start), space.array_to_state(si, end)
    per_state = _best_ns(lambda: si.checkMotion(s1, s2), 3) / states
    si = space.make_space_information(problem, fine, checker="exact")
    near = start.copy()
    near[-1] += 0.5 * fine  # one state: the motion's end
    s3 = space.array_to_state(si, near)
    one = exact.state(near.tolist())
    motion = _best_ns(lambda: si.checkMotion(s1, s3), 2000) - _best_ns(
        lambda: exact.segment(a, one, fine, 1, exact.world), 2000)
    return {"compiled_state_ns": compiled, "state_crossing_ns": per_state - compiled, "motion_crossing_ns": motion}


def _counted(planner: Any, problem: Problem, solve: Callable[[], Any]) -> tuple[int, int]:
    """(state callbacks, motion callbacks) of one solve: every check is counted in ``problem.scene.checks``, and
    ExactMotionValidator, wrapped for it (its class method, before the planner's set-up makes the validator),
    tells its calls and the states it checked inside; the rest are the validity callback's."""
    validator = space.ExactMotionValidator.checkMotion
    scene = problem.scene
    motions = [0, 0]  # calls, states checked in them

    def motion(self: Any, s1: Any, s2: Any) -> bool:
        before = scene.checks
        valid = validator(self, s1, s2)
        motions[0] += 1
        motions[1] += scene.checks - before
        return valid

    space.ExactMotionValidator.checkMotion = motion
    try:
        planner.setup(problem)
        scene.reset_checks()
        solve()
        total = scene.checks
    finally:
        space.ExactMotionValidator.checkMotion = validator
        planner.setup(problem)
    return total - motions[1], motions[0]


def ompl_floor(problem: Problem, query: Query, preset: Preset, costs: dict[str, float], seeds: int = 10,
               budget_s: float = 1.0) -> dict[str, float]:
    """The floor row of one OMPL preset with the exact checker (module doc), times in us."""
    from fluidbench.bench.harness import seed_ompl

    planner = preset.build()
    planner.setup(problem)
    hop = Query("hop", np.asarray(query.start, float), np.asarray(query.start, float) + HOP_RAD / math.sqrt(problem.dof))
    times, hops, states, motions = [], [], [], []
    for seed in range(1, seeds + 1):
        seed_ompl(seed)
        began = time.perf_counter()
        planner.solve(query, budget_s, seed)
        times.append(time.perf_counter() - began)
        began = time.perf_counter()
        planner.solve(hop, budget_s, seed)
        hops.append(time.perf_counter() - began)
        seed_ompl(seed)
        s, m = _counted(planner, problem, lambda: planner.solve(query, budget_s, seed))
        states.append(s)
        motions.append(m)
    solve_us = statistics.median(times) * 1e6
    crossings = (statistics.median(states) * costs["state_crossing_ns"]
                 + statistics.median(motions) * costs["motion_crossing_ns"]) * 1e-3
    hop_us = statistics.median(hops) * 1e6
    return {"preset": preset.name, "solve_us": solve_us, "state_callbacks": statistics.median(states),
            "motion_callbacks": statistics.median(motions), "crossings_us": crossings, "hop_us": hop_us,
            "floor_us": solve_us - crossings, "core_us": solve_us - crossings - hop_us}
