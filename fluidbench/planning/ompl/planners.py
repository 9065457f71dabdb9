"""OmplPlanner: any ompl.geometric planner, by name, behind the fluidbench Planner contract (docs/planners.md).

Every run gets a fresh og planner on the problem's shared SpaceInformation (:mod:`fluidbench.planning.ompl.space`: validity =
``problem.scene.is_valid`` or, with ``checker="exact"``, the compiled exact checker; motion checks at
``resolution_rad``, default ``problem.resolution_rad``, "ompl" for OMPL's default) and an explicit path-length
objective.

Anytime or not (docs/planners.md, the preset's ``anytime``):
- ``anytime=False`` (feasibility): the objective's cost threshold is +inf, so any solution satisfies it, and the
  termination condition also fires on the first exact solution in the problem definition. That is how OMPL
  itself runs og.PRM without an objective. (With an explicit objective and OMPL's default threshold 0, og.PRM
  would keep growing its roadmap to the budget, returning the best path it saw: it would be an anytime planner.)
- ``anytime=True``: the threshold is 0 (never satisfied): the planner runs to the budget, unless the params set
  ``cost_threshold`` (rad of path length): then it stops once its best cost is below that.

Progress: ``ProblemDefinition.setIntermediateSolutionCallback`` cannot be given a Python function in the 2.x
nanobind bindings (TypeError: the std::function type is not bound), and ``getPlannerProgressProperties`` raises
TypeError. So for planners that expose ``bestCost()`` (og.RRTstar and its informed variants, og.BITstar, og.AORRTC)
the termination condition is a Python function that also samples ``bestCost()`` each time the planner polls it
(every iteration): progress = (time since solve() began, best cost) at every improvement, first_solution_s = the
first sample. The last improvement before termination may be seen only in the final path, which is appended.
Planners without ``bestCost()`` get OMPL's C++ timed condition; for them progress has one point, at the end
of solve, and first_solution_s is that time for feasibility planners and None (not observable) for anytime ones
(og.PRMstar). A Python termination condition must never be used with og.PRM/og.PRMstar: they evaluate it in a
second thread, which then waits for the GIL while the planning thread holds it and joins it: a deadlock.

Seeding: ``solve`` calls ``ompl.util.RNG.setSeed(seed)`` before creating the planner. OMPL draws each RNG's seed
from one global seed generator; setSeed re-seeds it even after RNGs were made (OMPL then logs "Random number
generation already started", silenced here), so the RNGs the new planner creates are reproducible in-process too.
Limits: seed 0 is replaced by 1 (OMPL); RNGs created before the call (another live planner, a PathSimplifier) are
not re-seeded; multithreaded planners (og.PRM's solution thread) and every time-bounded planner depend on timing.
For strict determinism the harness runs each seeded run in a fresh process.

Checks are counted by the harness through ``problem.scene.checks``; nothing here counts.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from fluidbench.planning.contract import PlanResult, Status
from fluidbench.planning.ompl.space import (
    CHECKERS,
    array_to_state,
    from_path_geometric,
    make_problem_definition,
    make_space_information,
    motion_resolution,
    path_length_objective,
    set_ompl_log_level,
    state_to_array,
    to_path_geometric,
)
from fluidbench.world.exact_checker import ExactChecker, pack_world

if TYPE_CHECKING:
    from fluidbench.world.problem import Problem, Query
    from fluidbench.world.scene import Obstacle

__all__ = ["FluidOmplPlanner", "OmplPlanner", "available_planners", "planner_class", "settable_params"]

COST_THRESHOLD = "cost_threshold"
"""The one param that is not a planner setter: the objective's cost threshold, rad of path length."""

# OMPL ParamSet names whose setter is not simply set<CamelCase name> (the ParamSet itself is not bound in 2.x).
_ALIASES: dict[str, tuple[str, ...]] = {
    "delay_collision_checking": ("setDelayCC",),
    "use_k_nearest": ("setUseKNearest", "setKNearest"),
    "use_admissible_heuristic": ("setAdmissibleCostToCome",),
    "ordering_batch_size": ("setBatchSize",),
    "number_sampling_attempts": ("setNumSamplingAttempts",),
    "use_graph_pruning": ("setPruning",),
    "use_graphPtr_pruning": ("setPruning",),
    "prune_threshold_as_fractional_cost_change": ("setPruneThresholdFraction",),
    "delay_rewiring_to_first_solution": ("setDelayRewiringUntilInitialSolution",),
    "use_just_in_time_sampling": ("setJustInTimeSampling",),
    "drop_unconnected_samples_on_prune": ("setDropSamplesOnPrune",),
    "stop_on_each_solution_improvement": ("setStopOnSolnImprovement",),
    "find_approximate_solutions": ("setConsiderApproximateSolutions",),
}
# Planners that call MotionValidator::checkMotion(s1, s2, lastValid) in OMPL 2.0.1 (og.PRM via
# SpaceInformation::randomBounceMotion in its roadmap expansion; PRMstar inherits it). The bindings' trampoline does
# not pass that call to Python, so they keep OMPL's DiscreteMotionValidator (see ompl_space.ExactMotionValidator).
_LAST_VALID_PLANNERS: tuple[type, ...] = tuple(
    getattr(og, n) for n in ("PRM", "KPIECE1", "BKPIECE1", "LBKPIECE1", "PDST", "RLRT", "BiRLRT", "STRIDE")
    if hasattr(og, n)
)
_NOT_PARAMS = {"setProblemDefinition", "setName", "setDefaultConnectionStrategy", "setProjectionEvaluator"}


def available_planners() -> list[str]:
    """Names of every planner in ompl.geometric, as "og.Name", sorted."""
    return sorted(
        f"og.{n}" for n in dir(og) if isinstance(getattr(og, n), type) and issubclass(getattr(og, n), ob.Planner)
    )


def planner_class(name: str) -> type:
    """The og planner class for "og.RRTConnect", "RRTConnect" or "ompl.geometric.RRTConnect"; ValueError (listing
    the available ones) otherwise."""
    short = re.sub(r"^(ompl\.geometric\.|og\.)", "", str(name).strip())
    cls = getattr(og, short, None)
    if not (isinstance(cls, type) and issubclass(cls, ob.Planner)):
        raise ValueError(f"unknown OMPL planner {name!r}; available: {', '.join(available_planners())}")
    return cls


def _snake(setter: str) -> str:
    """setGoalBias -> goal_bias; setDelayCC -> delay_cc."""
    body = setter[3:]
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", "_", body).lower()


def _setters(cls: type) -> list[str]:
    return sorted(
        n for n in dir(cls) if n.startswith("set") and len(n) > 3 and n[3].isupper() and n not in _NOT_PARAMS
    )


def settable_params(planner: str) -> list[str]:
    """The params an og planner accepts (snake_case setter names), plus ``cost_threshold``."""
    return sorted({_snake(s) for s in _setters(planner_class(planner))} | {COST_THRESHOLD})


def _setter_for(cls: type, key: str) -> str | None:
    """The setter of param ``key``: OMPL's ParamSet name (alias table), snake_case or camelCase, case-insensitive."""
    setters = _setters(cls)
    for alias in _ALIASES.get(key, ()):
        if alias in setters:
            return alias
    norm = key.replace("_", "").lower()
    for s in setters:
        if s[3:].lower() == norm:
            return s
    return None


_DUMMY: dict[str, Any] = {}


def _dummy_si() -> ob.SpaceInformation:
    """A tiny all-valid 2-D space to build planners on for param validation (made once)."""
    if "si" not in _DUMMY:
        space = ob.RealVectorStateSpace(2)
        space.setBounds(0.0, 1.0)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(lambda state: True)
        si.setup()
        _DUMMY["si"] = si
    return _DUMMY["si"]


def _scratch_planner(cls: type) -> ob.Planner:
    """A planner of class cls on the tiny all-valid space, set up (to validate params on).

    Set up because og.AORRTC (OMPL 2.0) crashes in its destructor when setup() never ran (it frees members that
    setup() allocates): every planner this module creates is set up before it can be dropped.
    """
    planner = cls(_dummy_si())
    planner.setProblemDefinition(ob.ProblemDefinition(_dummy_si()))
    planner.setup()
    return planner


def _apply_params(planner: ob.Planner, name: str, setters: Mapping[str, tuple[str, Any]]) -> None:
    for key, (setter, value) in setters.items():
        try:
            getattr(planner, setter)(value)
        except TypeError as error:
            raise ValueError(f"param {key!r} of {name}: bad value {value!r} for {setter}(): {error}") from None


class OmplPlanner:
    """An og planner by name on a problem's shared Scene (see the module doc for anytime, progress and seeds).

    planner: "og.RRTConnect", "RRTConnect", ... (unknown name -> ValueError listing the available ones).
    params: planner setters by name (``range``, ``goal_bias``, ``rewire_factor``, OMPL ParamSet names such as
    ``delay_collision_checking`` or camelCase) plus ``cost_threshold`` (rad); unknown -> ValueError naming it.
    anytime: run to the budget (True) or stop at the first exact solution (False). name: the preset name.
    checker: "fcl" or "exact" (ValueError otherwise); resolution_rad: the motion resolution argument of
    :func:`~fluidbench.planning.ompl.space.make_space_information`. After ``setup``, ``resolution_rad`` is the effective
    spacing, rad (:func:`~fluidbench.planning.ompl.space.motion_resolution`).
    """

    def __init__(self, planner: str, params: Mapping[str, Any] | None = None, anytime: bool = False,
                 name: str | None = None, checker: str = "fcl", resolution_rad: float | str | None = None) -> None:
        self._cls = planner_class(planner)
        if checker not in CHECKERS:
            raise ValueError(f"unknown checker {checker!r}; allowed: {', '.join(map(repr, CHECKERS))}")
        self.checker = checker
        self._resolution_arg = resolution_rad
        self.resolution_rad: float | None = None  # the effective motion resolution (rad), known after setup
        self.algorithm = f"og.{self._cls.__name__}"
        self.params = dict(params or {})
        self.anytime = bool(anytime)
        self.name = str(name) if name is not None else self._cls.__name__.lower()
        self.cost_threshold: float | None = None
        self._setters: dict[str, tuple[str, Any]] = {}
        for key, value in self.params.items():
            if key == COST_THRESHOLD:
                try:
                    thr = float(value)
                except (TypeError, ValueError):
                    thr = math.nan
                if isinstance(value, bool) or not thr > 0.0:
                    raise ValueError(f"param {COST_THRESHOLD!r} of {self.algorithm}: expected a positive number "
                                     f"(rad of path length), got {value!r}")
                self.cost_threshold = thr
                continue
            setter = _setter_for(self._cls, key)
            if setter is None:
                raise ValueError(f"unknown param {key!r} for {self.algorithm}; settable: "
                                 f"{', '.join(settable_params(self.algorithm))}")
            self._setters[key] = (setter, value)
        _apply_params(_scratch_planner(self._cls), self.algorithm, self._setters)  # bad values fail now, not mid-suite
        # polled progress (Python termination condition) only for single-threaded planners with bestCost()
        self._polls = hasattr(self._cls, "bestCost") and not issubclass(self._cls, og.PRM)
        self._problem: Problem | None = None
        self._si: ob.SpaceInformation | None = None
        self._exact: ExactChecker | None = None
        self._objective: ob.OptimizationObjective | None = None

    def __repr__(self) -> str:
        return (f"OmplPlanner(planner={self.algorithm!r}, params={self.params!r}, anytime={self.anytime!r}, "
                f"name={self.name!r}, checker={self.checker!r}, resolution_rad={self._resolution_arg!r})")

    # ------------------------------------------------------------------------------------------- contract
    def setup(self, problem: Problem) -> None:
        """Build the problem's SpaceInformation (with the checker and resolution) and objective (once per problem)."""
        set_ompl_log_level()
        self._problem = problem
        self._exact = ExactChecker(problem) if self.checker == "exact" else None
        self._si = make_space_information(problem, self._resolution_arg, self.checker,
                                          compiled_motions=not issubclass(self._cls, _LAST_VALID_PLANNERS),
                                          exact_checker=self._exact)
        self.resolution_rad = motion_resolution(problem, self._resolution_arg)
        self._objective = path_length_objective(self._si)
        if not self.anytime:
            threshold = math.inf  # any solution satisfies the objective: stop at the first one
        elif self.cost_threshold is not None:
            threshold = self.cost_threshold
        else:
            threshold = 0.0  # never satisfied: run to the budget
        self._objective.setCostThreshold(ob.Cost(threshold))

    def solve(self, query: Query, budget_s: float, seed: int) -> PlanResult:
        """Plan one query within ``budget_s`` seconds with OMPL's RNG seeded by ``seed`` (>= 1; 0 acts as 1)."""
        began = time.perf_counter()
        if self._si is None or self._problem is None:
            raise RuntimeError("OmplPlanner.solve called before setup(problem)")
        if not (budget_s > 0 and math.isfinite(budget_s)):
            raise ValueError(f"budget_s must be finite and positive, got {budget_s!r}")
        si, objective = self._si, self._objective
        pdef = make_problem_definition(si, query, objective)
        ou.RNG.setSeed(int(seed))
        planner = self._cls(si)
        _apply_params(planner, self.algorithm, self._setters)
        planner.setProblemDefinition(pdef)
        planner.setup()

        deadline = began + float(budget_s)
        progress: list[tuple[float, float]] = []
        if self._polls:
            best_cost = planner.bestCost
            threshold = self.cost_threshold if self.anytime else math.inf
            stop_first = not self.anytime

            def done() -> bool:
                now = time.perf_counter()
                cost = best_cost().value()
                if math.isfinite(cost) and (not progress or cost < progress[-1][1]):
                    progress.append((now - began, cost))
                if progress and (stop_first or (threshold is not None and progress[-1][1] < threshold)):
                    return True
                return now >= deadline

            ptc = ob.PlannerTerminationCondition(done)
        else:
            ptc = ob.timedPlannerTerminationCondition(max(0.0, deadline - time.perf_counter()))
            if not self.anytime:
                ptc = ob.plannerOrTerminationCondition(ptc, ob.exactSolnPlannerTerminationCondition(pdef))
        ompl_status = planner.solve(ptc)
        elapsed = time.perf_counter() - began

        try:
            status = Status(int(ompl_status))
        except ValueError:
            status = Status.UNKNOWN
        exact = pdef.hasExactSolution()
        path = None
        cost = math.nan
        if pdef.hasSolution():
            solution = pdef.getSolutionPath()
            path = from_path_geometric(solution, si, start=query.start)
            cost = solution.cost(objective).value()
        if exact:
            status = Status.EXACT_SOLUTION
        elif status == Status.EXACT_SOLUTION:  # never claim an exact solution OMPL does not hold
            status = Status.APPROXIMATE_SOLUTION if pdef.hasApproximateSolution() else Status.UNKNOWN
        reason = ""
        if not exact:  # OMPL is not consistent here (og.BITstar: TIMEOUT for a start in collision): say why
            reason = self._endpoint_problem(query.start, "start") or self._endpoint_problem(query.goal, "goal")
            if reason:
                status = Status.INVALID_START if reason.startswith("start") else Status.INVALID_GOAL

        first_solution_s: float | None = None
        if exact:
            if not progress or cost < progress[-1][1] - 1e-12:
                progress.append((elapsed, cost))
            if self._polls or not self.anytime:
                first_solution_s = progress[0][0]

        return PlanResult(
            status=status,
            path=path,
            first_solution_s=first_solution_s,
            progress=progress,
            info=self._info(planner, pdef, elapsed),
            message=reason or self._message(status, ompl_status, pdef),
        )

    # ---------------------------------------------------------------------------------- moving scenes
    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> float:
        """Re-pose the obstacles this planner checks against (a moving scene's snapshot, docs/dynamic.md): the
        problem's Scene (:meth:`fluidbench.world.scene.Scene.set_obstacles`) and, with the exact checker, its packed
        world, updated in place (the validity callbacks read it by reference). Returns the time taken, s
        (:class:`fluidbench.planning.contract.Reposable`)."""
        if self._problem is None:
            raise RuntimeError("OmplPlanner.set_obstacles called before setup(problem)")
        began = time.perf_counter()
        self._problem.scene.set_obstacles(obstacles)
        if self._exact is not None:
            self._exact.world[:] = pack_world(self._problem.arm, obstacles)
        return time.perf_counter() - began

    def path_valid(self, path: np.ndarray) -> bool:
        """Whether a path (n, dof), rad, passes this planner's own checks: its first state, then every segment with
        the SpaceInformation's motion validator (the preset's checker and resolution), counted in scene.checks."""
        if self._si is None:
            raise RuntimeError("OmplPlanner.path_valid called before setup(problem)")
        si = self._si
        states = [array_to_state(si, q) for q in np.asarray(path, dtype=float)]  # owned (and freed) by Python
        if not si.isValid(states[0]):
            return False
        return all(si.checkMotion(a, b) for a, b in zip(states, states[1:]))

    def simplify(self, path: np.ndarray, time_s: float) -> np.ndarray:
        """``path`` (n, dof), rad, shortened by OMPL's PathSimplifier (``simplify``: vertex reduction, shortcuts,
        B-spline smoothing, ...) on this planner's own SpaceInformation (its checker, resolution and current
        obstacles), stopped by a timed termination condition of ``time_s`` s (nothing when time_s <= 0); endpoints
        kept. The simplifier's RNG is drawn from OMPL's seed generator (seeded by the preceding solve)."""
        if self._si is None:
            raise RuntimeError("OmplPlanner.simplify called before setup(problem)")
        p = np.asarray(path, dtype=float)
        if len(p) < 3 or not time_s > 0.0:
            return p
        pg = to_path_geometric(self._si, p)
        og.PathSimplifier(self._si).simplify(pg, ob.timedPlannerTerminationCondition(float(time_s)), False)
        return from_path_geometric(pg, self._si, start=p[0])

    # -------------------------------------------------------------------------------------------- helpers
    def _endpoint_problem(self, q: np.ndarray, what: str) -> str:
        """Why a start/goal is unusable ("start outside the joint bounds", "start in collision"), or "".

        Called only after a failed solve (one check, counted like the planner's own).
        """
        problem = self._problem
        bounds = problem.bounds
        q = np.asarray(q, dtype=float)
        bounded = ~np.asarray(bounds.wrap, dtype=bool)
        if q.shape != (bounds.dof,) or not np.all(np.isfinite(q)):
            return f"{what} is not a finite configuration of {bounds.dof} joint angles"
        if np.any((q < bounds.lower)[bounded]) or np.any((q > bounds.upper)[bounded]):
            return f"{what} outside the joint bounds"
        if not problem.scene.is_valid(q):
            return f"{what} in collision"
        return ""

    @staticmethod
    def _info(planner: ob.Planner, pdef: ob.ProblemDefinition, elapsed: float) -> dict[str, float]:
        """Cheap planner counters: graph states (roadmap / tree vertices), iterations, batches, edges."""
        info: dict[str, float] = {}
        if hasattr(planner, "milestoneCount"):
            info["graph_states"] = float(planner.milestoneCount())
            info["graph_edges"] = float(planner.edgeCount())
        if hasattr(planner, "numIterations"):
            info["iterations"] = float(planner.numIterations())
        if hasattr(planner, "numBatches"):
            info["batches"] = float(planner.numBatches())
        if not info:  # trees of planners without counters (RRTConnect, RRT, KPIECE, FMT): copy the planner data
            data = ob.PlannerData(planner.getSpaceInformation())
            planner.getPlannerData(data)
            info["graph_states"] = float(data.numVertices())
        if pdef.hasApproximateSolution():
            info["approximate_difference"] = float(pdef.getSolutionDifference())
        return info

    @staticmethod
    def _message(status: Status, ompl_status: ob.PlannerStatus, pdef: ob.ProblemDefinition) -> str:
        if status == Status.EXACT_SOLUTION:
            return ""
        text = ompl_status.asString()
        if status == Status.APPROXIMATE_SOLUTION:
            return f"OMPL: {text}; the path ends {pdef.getSolutionDifference():.3g} rad from the goal"
        return f"OMPL: {text}"


class FluidOmplPlanner(ob.Planner):
    """The fluid planner as a real ``ompl.base.Planner``: it runs inside ``ompl.tools.Benchmark`` next to og.RRTstar.

    OMPL gives a planner only its SpaceInformation, but the fluid planner's S-space models come from the scene's
    obstacles, so the Problem is passed in too (its SpaceInformation is the one from make_space_information).
    solve(ptc) reads the start from the planner input states and the goal from the GoalState, runs the
    FluidPlanner, and adds the path (exact, or approximate with its distance to the goal) to the problem definition.
    The fluid planner needs no time budget of its own: it stops when it reaches the goal, stalls or leaves the
    path-length limit; a termination condition that fires during solve turns the result into TIMEOUT.
    """

    def __init__(self, si: ob.SpaceInformation, problem: Problem, options: Any = None, name: str = "FluidPlanner",
                 seed: int = 1) -> None:
        from fluidbench.planning.fluid import FluidOptions, FluidPlanner

        super().__init__(si, name)
        self._si = si
        self._fluid = FluidPlanner(options or FluidOptions(), name=name)
        self._fluid.setup(problem)
        self._seed = seed
        self.last_result: PlanResult | None = None

    def solve(self, ptc: ob.PlannerTerminationCondition) -> ob.PlannerStatus:
        from fluidbench.world.problem import Query

        pdef = self.getProblemDefinition()
        start = self.getPlannerInputStates().nextStart()
        goal = pdef.getGoal()
        if start is None:
            return ob.PlannerStatus(ob.PlannerStatus.INVALID_START)
        if not hasattr(goal, "getState"):
            return ob.PlannerStatus(ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE)
        query = Query("ompl", state_to_array(self._si, start), state_to_array(self._si, goal.getState()))
        result = self._fluid.solve(query, math.inf, self._seed)
        self.last_result = result
        status = result.status
        if status == Status.EXACT_SOLUTION and ptc():
            status = Status.TIMEOUT
        if result.path is not None and len(result.path) > 1 and status in (
                Status.EXACT_SOLUTION, Status.APPROXIMATE_SOLUTION):
            gap = float(np.linalg.norm(result.path[-1] - query.goal))
            pdef.addSolutionPath(to_path_geometric(self._si, result.path), status != Status.EXACT_SOLUTION, gap,
                                 self.getName())
        return ob.PlannerStatus(getattr(ob.PlannerStatus, status.name))
