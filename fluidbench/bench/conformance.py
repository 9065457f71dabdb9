"""The planner conformance checks (scikit-learn's check-suite idea): does a planner keep the contract of
:mod:`fluidbench.planning.contract`? ``fluidbench check-planner PRESET_OR_TOML`` and :func:`check_planner` run them on
any preset, resolution variant, preset file or planner class; the test suite runs the same checks over every
committed preset (tests/planning/test_conformance.py). docs/planners.md, "Checking a planner", lists them.

Every check runs the planner in this process on one fixed problem (problems/paper_walls.toml: a 3R arm between two
walls; with ``links`` N in 2..7, :func:`link_scene`: N equal links between two walls, with a disk, a box and a
non-convex polygon in reach), with the budget given (default 0.3 s) and seed 1. A solve that claims ``EXACT_SOLUTION`` must return a path
the harness's strict re-check accepts (:func:`fluidbench.bench.grading.recheck`: start and goal, joint bounds, no
collision at resolution_rad / 10); any other status must say why in its message. A planner that ignores its budget
makes the checks wait for it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fluidbench.bench.grading import recheck
from fluidbench.planning.contract import Planner, PlanResult, Status
from fluidbench.planning.registry import PROJECT_ROOT, Preset, PresetError, resolve_presets
from fluidbench.world.problem import Problem, Query, load_problem, parse_problem

PROBLEM = PROJECT_ROOT / "problems" / "paper_walls.toml"
"""The problem every check runs on (its straight start -> goal segment crosses a wall: the query needs planning)."""
BUDGET_S = 0.3
SEED = 1
STRICT_FACTOR = 10.0
"""The re-check's resolution is the problem's resolution_rad / STRICT_FACTOR, as in ``fluidbench run``."""
LINKS = range(2, 8)
"""The numbers of links :func:`link_scene` builds a problem for."""
REACH_M = 3.0
"""The n-link scenes' total reach (the paper arm's), m."""


def link_scene(links: int) -> Problem:
    """The n-link check problem: `links` equal links of REACH_M in all, two walls at x = +-k' (every joint set a
    ball: k' = REACH_M max(n - 1.5, 1.25) / n + 2.5 cm, as nd_field.two_walls), a disk, a box and an L-shaped
    polygon 2.1-2.6 m from the base (beyond link 1 for every n), and two queries found by seeded search with FCL:
    "hard" (its straight segment collides) and "straight" (free at a tenth of the resolution)."""
    if links not in LINKS:
        raise ValueError(f"links: must be one of {LINKS.start}..{LINKS.stop - 1}, not {links!r}")
    k = REACH_M * max(links - 1.5, 1.25) / links + 0.025
    data = {"name": f"check-links{links}", "arm": {"links": [REACH_M / links] * links},
            "obstacles": [{"type": "wall", "point": [k, 0.0], "normal": [-1.0, 0.0]},
                          {"type": "wall", "point": [-k, 0.0], "normal": [1.0, 0.0]},
                          {"type": "disk", "center": [0.0, 2.4], "radius": 0.2},
                          {"type": "box", "center": [-0.6, -2.35], "size": [0.3, 0.25], "yaw": 0.3},
                          {"type": "polygon", "vertices": [[0.3, -2.6], [0.9, -2.6], [0.9, -2.1], [0.7, -2.1],
                                                           [0.7, -2.4], [0.3, -2.4]]}],
            "queries": [{"name": "straight", "start": [-np.pi / 2] * links,
                         "goal": [-np.pi / 2 + 0.1] * links}]}
    problem = parse_problem(data)
    rng = np.random.default_rng(links)
    found: dict[str, np.ndarray] = {}
    while len(found) < 2:
        a, b = rng.uniform(-np.pi, np.pi, links), rng.uniform(-np.pi, np.pi, links)
        if not (problem.scene.is_valid(a) and problem.scene.is_valid(b)):
            continue
        free = problem.scene.motion_valid(a, b, problem.resolution_rad / STRICT_FACTOR)
        name = "straight" if free else "hard"
        if name not in found and (free or not problem.scene.motion_valid(a, b, problem.resolution_rad)):
            found[name] = np.stack([a, b])
    data["queries"] = [{"name": name, "start": ends[0].tolist(), "goal": ends[1].tolist()}
                       for name, ends in sorted(found.items())]
    return parse_problem(data)


@dataclass(frozen=True)
class CheckResult:
    """One check's outcome: its name, whether it passed, and why not (one line)."""

    name: str
    passed: bool
    reason: str = ""
    status: Status | None = None
    """The status the check's solve returned (None: no solve returned)."""

    def __str__(self) -> str:
        return f"{self.name}: {'ok' if self.passed else self.reason}"


@dataclass(frozen=True)
class Conformance:
    """The checks of one planner (``preset``: its preset name), in the order of :data:`CHECKS`."""

    preset: str
    results: tuple[CheckResult, ...]

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def failures(self) -> tuple[CheckResult, ...]:
        return tuple(r for r in self.results if not r.passed)

    def lines(self) -> list[str]:
        """One line per failed check (``PRESET: check: reason``), or one line saying every check passed."""
        if self.passed:
            return [f"{self.preset}: all {len(self.results)} checks pass"]
        return [f"{self.preset}: {r.name}: {r.reason}" for r in self.failures]


class CheckFailed(Exception):
    """A check's verdict: the planner broke the contract (the message says how, in one line)."""


# ------------------------------------------------------------------------------------------------ the checks
def well_formed(result: Any) -> None:
    """A PlanResult: a Status, a str message, info of float values, (time_s, cost) progress pairs, a
    first_solution_s that is None or >= 0 s."""
    if not isinstance(result, PlanResult):
        raise CheckFailed(f"solve returned {type(result).__name__}, not a PlanResult")
    if not isinstance(result.status, Status):
        raise CheckFailed(f"status is {result.status!r}, not a Status")
    if not isinstance(result.message, str):
        raise CheckFailed(f"message is {type(result.message).__name__}, not a str")
    if not isinstance(result.info, dict):
        raise CheckFailed(f"info is {type(result.info).__name__}, not a dict")
    for key, value in result.info.items():
        if not isinstance(value, float):
            raise CheckFailed(f"info[{key!r}] is {type(value).__name__}, not a float")
    for sample in result.progress:
        if len(sample) != 2 or not all(isinstance(x, numbers.Real) for x in sample):
            raise CheckFailed(f"progress sample {sample!r} is not a (time_s, cost) pair")
    first = result.first_solution_s
    if first is not None and not (isinstance(first, numbers.Real) and first >= 0):
        raise CheckFailed(f"first_solution_s is {first!r}, not None or a number of s >= 0")


def honest(result: PlanResult, problem: Problem, query: Query) -> None:
    """An EXACT_SOLUTION's path passes the strict re-check; any other status says why in its message."""
    if result.status == Status.EXACT_SOLUTION:
        path = None if result.path is None else np.asarray(result.path, dtype=float)
        if path is not None and (path.ndim != 2 or path.shape[1] != problem.dof):
            raise CheckFailed(f"EXACT_SOLUTION with a path of shape {path.shape}, not (n, {problem.dof})")
        ok, why = recheck(problem, query, path, STRICT_FACTOR)
        if not ok:
            raise CheckFailed(f"EXACT_SOLUTION with an invalid path: {why}")
    elif not result.message:
        raise CheckFailed(f"{result.status.name} without a message saying why")


def _hard(problem: Problem) -> Query:
    """The paper query (its straight segment crosses a wall), or an n-link scene's "hard" query."""
    return next(q for q in problem.queries if q.name in ("paper", "hard"))


def _straight(problem: Problem) -> Query:
    """A query whose straight segment is free (FCL at a tenth of the resolution: tests/planning/test_conformance.py),
    or an n-link scene's "straight" query."""
    named = [q for q in problem.queries if q.name == "straight"]
    return named[0] if named else Query("small", np.full(3, -1.5), np.array([-1.2, -1.5, -1.7]))


def _start_in_collision(problem: Problem) -> Query:
    """The arm stretched along +x (reaching x = 3 m, through the wall at x = 1.25 m; in an n-link scene at x = k'
    < 3 m) as the start."""
    return Query("bad_start", np.zeros(problem.dof), _hard(problem).goal)


def _goal_in_collision(problem: Problem) -> Query:
    return Query("bad_goal", _hard(problem).start, np.zeros(problem.dof))


def _solves(status: Status | None) -> Callable[[PlanResult, Problem, Query], None]:
    """The check of a query with an answer: well formed, honest, and with the expected status (None: any)."""
    def check(result: PlanResult, problem: Problem, query: Query) -> None:
        well_formed(result)
        honest(result, problem, query)
        if status is not None and result.status != status:
            raise CheckFailed(f"status {result.status.name}, expected {status.name}"
                              + (f" ({result.message})" if result.message else ""))
    return check


def _refuses(result: PlanResult, problem: Problem, query: Query) -> None:
    """The check of a query no path solves: well formed, honest, and not solved (any failure status with a message;
    OMPL's planners and the fluid one say INVALID_START / INVALID_GOAL, which the ``status`` of the check shows)."""
    well_formed(result)
    honest(result, problem, query)  # an EXACT_SOLUTION here cannot pass the re-check


@dataclass(frozen=True)
class Check:
    """One conformance check: a query on the problem and what a solve of it must return."""

    name: str
    description: str
    query: Callable[[Problem], Query]
    judge: Callable[[PlanResult, Problem, Query], None]


CHECKS: tuple[Check, ...] = (
    Check("hard_query", "the paper query (its straight segment crosses a wall; with --links, one whose segment "
                        "collides): a well-formed result; solved with a valid path, or a failure with a message",
          _hard, _solves(None)),
    Check("straight_query", "a query whose straight segment is free: EXACT_SOLUTION with a valid path", _straight,
          _solves(Status.EXACT_SOLUTION)),
    Check("invalid_start", "a start in collision: not solved, a failure with a message (INVALID_START by OMPL's "
                           "convention)", _start_in_collision, _refuses),
    Check("invalid_goal", "a goal in collision: not solved, a failure with a message (INVALID_GOAL by OMPL's "
                          "convention)", _goal_in_collision, _refuses),
    Check("independent_solves", "the paper query again on the same planner after the other checks: honest, and "
                                "the same status as the first time (solves are independent)", _hard, _solves(None)),
)
"""Every check, in the order they run; ``setup`` (building the planner and its setup on the problem) comes first."""


# ------------------------------------------------------------------------------------------------ running them
def _preset(planner: str | Path | type | Preset) -> Preset:
    """The preset to check: a Preset, a planner class, a preset name / NAME@RES / .toml path (PresetError if bad)."""
    if isinstance(planner, Preset):
        return planner
    if isinstance(planner, type):
        return Preset.from_class(planner)
    try:
        return resolve_presets([str(planner)])[0]
    except PresetError as error:
        if error.field != "--planners":
            raise
        raise PresetError(error.file, "PRESET_OR_TOML", error.reason) from None


def check_planner(planner: str | Path | type | Preset, *, budget_s: float = BUDGET_S,
                  links: int | None = None) -> Conformance:
    """Run :data:`CHECKS` on a planner (a preset name, NAME@RES, a preset file, a planner class or a Preset): the
    planner is built, set up once on :data:`PROBLEM` (``links`` N: on :func:`link_scene`) and solves every check's
    query with ``budget_s`` seconds and seed 1. A bad preset raises its PresetError (bad input); an exception in
    setup or solve fails that check. ``budget_s``: s, > 0; ``links``: None or 2..7."""
    if not (isinstance(budget_s, numbers.Real) and math.isfinite(budget_s) and budget_s > 0):
        raise ValueError(f"budget_s must be a finite number of seconds > 0, not {budget_s!r}")
    from fluidbench.bench.harness import seed_ompl

    problem = load_problem(PROBLEM) if links is None else link_scene(links)
    preset = _preset(planner)
    seed_ompl(SEED)
    results: list[CheckResult] = []
    try:
        built: Planner = preset.build()
        built.setup(problem)
    except Exception as error:  # noqa: BLE001 - the planner's own failure is the check's verdict
        return Conformance(preset.name, (CheckResult("setup", False, f"{type(error).__name__}: {error}"),))
    results.append(CheckResult("setup", True))
    first: Status | None = None
    for check in CHECKS:
        query = check.query(problem)
        status = None
        try:
            result = built.solve(query, float(budget_s), SEED)
            status = getattr(result, "status", None)
            check.judge(result, problem, query)
            if check.name == "hard_query":
                first = result.status
            elif check.name == "independent_solves" and first is not None and result.status != first:
                raise CheckFailed(f"status {result.status.name} on a repeated solve, {first.name} the first time")
            results.append(CheckResult(check.name, True, status=status))
        except CheckFailed as failure:
            results.append(CheckResult(check.name, False, str(failure), status if isinstance(status, Status) else None))
        except Exception as error:  # noqa: BLE001 - an exception in solve breaks the contract
            results.append(CheckResult(check.name, False, f"solve raised {type(error).__name__}: {error}"))
    return Conformance(preset.name, tuple(results))
